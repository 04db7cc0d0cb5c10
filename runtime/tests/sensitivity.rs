//! Sensitivities of cone-program optima (runtime::sensitivity): envelope theorem and the
//! differentiated KKT system against closed forms on small LPs, QPs and SOCPs, and against
//! finite differences of re-solves on a Fig.-7-sized powered-descent SOCP (≤ 2 %).
#![cfg(feature = "closed-loop")]
// Component loops over small vectors read as the math does.
#![allow(clippy::needless_range_loop)]

#[path = "support/fig7.rs"]
mod fig7;

use fig7::{descent, var, Descent, FIG7, R};
use runtime::sensitivity::{Linearization, ProgramDerivative, Sensitivity, SensitivityError};
use runtime::TripletBuilder;
use runtime::{solve_once, Cone, ConeProgram, CscMatrix, RowOrigin, Settings, Solution, Status};

fn csc(m: usize, n: usize, t: &[(usize, usize, f64)]) -> CscMatrix {
    let mut b = TripletBuilder::new(m, n);
    for &(i, j, v) in t {
        b.push(i, j, v);
    }
    b.build().unwrap().0
}

fn program(
    n: usize,
    p: &[(usize, usize, f64)],
    q: Vec<f64>,
    a: &[(usize, usize, f64)],
    b: Vec<f64>,
    cones: Vec<Cone>,
) -> ConeProgram {
    let m = b.len();
    ConeProgram {
        n,
        p: csc(n, n, p),
        q,
        a: csc(m, n, a),
        b,
        cones,
        row_origin: vec![
            RowOrigin {
                tag: runtime::RowTag::Constraint(0),
                node: RowOrigin::NO_NODE
            };
            m
        ],
    }
}

fn tight() -> Settings {
    Settings {
        tol_gap_abs: 1e-11,
        tol_gap_rel: 1e-11,
        tol_feas: 1e-11,
        ..Settings::default()
    }
}

fn solve(p: &ConeProgram) -> Solution {
    let s = solve_once(p, &tight()).unwrap();
    assert_eq!(s.status, Status::Optimal, "{:?}", s.status);
    s
}

/// A parameter: its name, the program at θ + t, and closed-form answers.
type Case<'a, T> = (&'a str, &'a dyn Fn(f64) -> ConeProgram, f64, T);

/// Per parameter: name, whether the envelope rests on degenerate rows, and (envelope, KKT
/// objective derivative, finite difference, KKT d r₃₀.x, finite difference of r₃₀.x).
type Comparison = (&'static str, bool, [f64; 5]);

/// Both linearizations of one solution (they agree at these strictly complementary optima).
fn both(p: &ConeProgram, s: &Solution) -> [Sensitivity; 2] {
    [Linearization::Interior, Linearization::Projection]
        .map(|l| Sensitivity::with(p, s, l).unwrap())
}

fn close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want.abs().max(1e-12) + 1e-9,
        "{what}: {got} vs {want}"
    );
}

/// min x₁ + 2x₂ s.t. a·x₁ + x₂ ≥ β, 0 ≤ x₁ ≤ γ, x₂ ≥ 0 with a = 1, β = 5, γ = 2:
/// x = (γ, β − aγ), p* = γ + 2(β − aγ) = 8. Closed forms: ∂p/∂β = 2, ∂p/∂γ = 1 − 2a = −1,
/// ∂p/∂a = −2γ = −4, ∂p/∂c₂ = x₂ = 3; dx/dβ = (0, 1), dx/dγ = (1, −a).
fn lp(a: f64, beta: f64, gamma: f64, c2: f64) -> ConeProgram {
    program(
        2,
        &[],
        vec![1.0, c2],
        &[
            (0, 0, -a),
            (0, 1, -1.0),
            (1, 0, 1.0),
            (2, 0, -1.0),
            (3, 1, -1.0),
        ],
        vec![-beta, gamma, 0.0, 0.0],
        vec![Cone::Nonnegative(4)],
    )
}

#[test]
fn lp_closed_forms() {
    let base = lp(1.0, 5.0, 2.0, 2.0);
    let sol = solve(&base);
    close(sol.objective, 8.0, 1e-9, "p*");
    for sens in both(&base, &sol) {
        assert!(sens.degenerate_rows().is_empty());
        let h = 1e-3;
        let cases: [Case<[f64; 2]>; 4] = [
            ("beta", &|t| lp(1.0, 5.0 + t, 2.0, 2.0), 2.0, [0.0, 1.0]),
            ("gamma", &|t| lp(1.0, 5.0, 2.0 + t, 2.0), -1.0, [1.0, -1.0]),
            ("a", &|t| lp(1.0 + t, 5.0, 2.0, 2.0), -4.0, [0.0, -2.0]),
            ("c2", &|t| lp(1.0, 5.0, 2.0, 2.0 + t), 3.0, [0.0, 0.0]),
        ];
        for (name, build, dp, dx) in cases {
            let d = ProgramDerivative::central_difference(&build(h), &build(-h), h).unwrap();
            close(sens.envelope(&d).unwrap(), dp, 1e-6, name);
            let k = sens.differentiate(&d).unwrap();
            close(k.objective, dp, 1e-6, name);
            close(k.dx[0], dx[0], 1e-6, name);
            close(k.dx[1], dx[1], 1e-6, name);
            assert!(k.residual < 1e-10, "{name} residual {}", k.residual);
        }
        // The derivative built by hand: db = −e₀ for β (the row holds −β).
        let d = ProgramDerivative {
            b: vec![-1.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        close(sens.envelope(&d).unwrap(), 2.0, 1e-6, "beta by hand");
    }
}

/// min ½κ‖x‖² − cᵀx s.t. 1ᵀx = β (n = 3): x = (c + λ1)/κ with λ = (κβ − Σc)/n, and
/// p* = ½κ‖x‖² − cᵀx. ∂p/∂β = λ, ∂p/∂cᵢ = −xᵢ, ∂p/∂κ = ½‖x‖², dx/dβ = 1/n.
#[test]
fn qp_closed_forms() {
    let c = [1.0, -2.0, 0.5];
    let build = |kappa: f64, beta: f64, c0: f64| {
        program(
            3,
            &[(0, 0, kappa), (1, 1, kappa), (2, 2, kappa)],
            vec![-c0, -c[1], -c[2]],
            &[(0, 0, 1.0), (0, 1, 1.0), (0, 2, 1.0)],
            vec![beta],
            vec![Cone::Zero(1)],
        )
    };
    let (kappa, beta) = (2.0, 4.0);
    let base = build(kappa, beta, c[0]);
    let sol = solve(&base);
    let lambda = (kappa * beta - c.iter().sum::<f64>()) / 3.0;
    let x: Vec<f64> = c.iter().map(|ci| (ci + lambda) / kappa).collect();
    for i in 0..3 {
        close(sol.x[i], x[i], 1e-8, "x");
    }
    for sens in both(&base, &sol) {
        let h = 1e-4;
        let norm2: f64 = x.iter().map(|v| v * v).sum();
        let cases: [Case<f64>; 3] = [
            ("beta", &|t| build(kappa, beta + t, c[0]), lambda, 1.0 / 3.0),
            (
                "c0",
                &|t| build(kappa, beta, c[0] + t),
                -x[0],
                2.0 / (3.0 * kappa),
            ),
            (
                "kappa",
                &|t| build(kappa + t, beta, c[0]),
                0.5 * norm2,
                f64::NAN,
            ),
        ];
        for (name, build, dp, dx0) in cases {
            let d = ProgramDerivative::central_difference(&build(h), &build(-h), h).unwrap();
            close(sens.envelope(&d).unwrap(), dp, 1e-6, name);
            let k = sens.differentiate(&d).unwrap();
            close(k.objective, dp, 1e-6, name);
            if dx0.is_finite() {
                close(k.dx[0], dx0, 1e-6, name);
            }
        }
    }
}

/// min qᵀx s.t. ‖x‖ ≤ r (x ∈ ℝ³): x = −r q/‖q‖, p* = −r‖q‖, with q = (3, −4, 12), r = 2.
/// ∂p/∂r = −‖q‖ = −13, ∂p/∂qⱼ = xⱼ; dx/dr = −q/‖q‖, dx/dq₀ = −r(e₀ − q̂₀q̂)/‖q‖.
#[test]
fn socp_closed_forms() {
    let q = [3.0, -4.0, 12.0];
    let build = |r: f64, q0: f64| {
        program(
            3,
            &[],
            vec![q0, q[1], q[2]],
            &[(1, 0, -1.0), (2, 1, -1.0), (3, 2, -1.0)],
            vec![r, 0.0, 0.0, 0.0],
            vec![Cone::SecondOrder(4)],
        )
    };
    let r = 2.0;
    let base = build(r, q[0]);
    let sol = solve(&base);
    close(sol.objective, -26.0, 1e-8, "p*");
    for sens in both(&base, &sol) {
        assert!(sens.degenerate_rows().is_empty());
        let nq = 13.0;
        let qhat: Vec<f64> = q.iter().map(|v| v / nq).collect();
        let h = 1e-4;
        let d = ProgramDerivative::central_difference(&build(r + h, q[0]), &build(r - h, q[0]), h)
            .unwrap();
        close(sens.envelope(&d).unwrap(), -nq, 1e-6, "dp/dr envelope");
        let k = sens.differentiate(&d).unwrap();
        close(k.objective, -nq, 1e-6, "dp/dr kkt");
        for j in 0..3 {
            close(k.dx[j], -qhat[j], 1e-6, "dx/dr");
        }
        let d = ProgramDerivative::central_difference(&build(r, q[0] + h), &build(r, q[0] - h), h)
            .unwrap();
        close(sens.envelope(&d).unwrap(), -r * qhat[0], 1e-6, "dp/dq0");
        let k = sens.differentiate(&d).unwrap();
        for j in 0..3 {
            let e = if j == 0 { 1.0 } else { 0.0 };
            close(k.dx[j], -r * (e - qhat[0] * qhat[j]) / nq, 1e-5, "dx/dq0");
        }
    }
}

#[test]
fn no_optimum_unsupported_cones_and_degenerate_duals_are_typed_errors() {
    // Infeasible: x ≥ 1 and x ≤ 0.
    let infeasible = program(
        1,
        &[],
        vec![1.0],
        &[(0, 0, -1.0), (1, 0, 1.0)],
        vec![-1.0, 0.0],
        vec![Cone::Nonnegative(2)],
    );
    let sol = solve_once(&infeasible, &tight()).unwrap();
    assert!(matches!(
        Sensitivity::new(&infeasible, &sol),
        Err(SensitivityError::NoSolution { .. })
    ));
    // An exponential cone (a made-up optimum: the projection derivative is what is missing).
    let exp = program(
        3,
        &[],
        vec![1.0, 0.0, 0.0],
        &[(0, 0, -1.0), (1, 1, -1.0), (2, 2, -1.0)],
        vec![0.0, 0.0, 0.0],
        vec![Cone::Exponential],
    );
    let fake = Solution {
        status: Status::Optimal,
        x: vec![0.0; 3],
        s: vec![0.0; 3],
        z: vec![0.0; 3],
        objective: 0.0,
        objective_dual: 0.0,
        iterations: 0,
        solve_time: 0.0,
        primal_residual: 0.0,
        dual_residual: 0.0,
    };
    assert_eq!(
        Sensitivity::new(&exp, &fake).unwrap_err(),
        SensitivityError::Unsupported {
            cone: "exponential",
            row: 0
        }
    );
    // The same constraint twice: the duals are not unique and the KKT derivative is
    // singular. min x s.t. x ≥ 0 (twice), x ≤ 1.
    let twice = program(
        1,
        &[],
        vec![1.0],
        &[(0, 0, -1.0), (1, 0, -1.0), (2, 0, 1.0)],
        vec![0.0, 0.0, 1.0],
        vec![Cone::Nonnegative(3)],
    );
    let sol = solve(&twice);
    assert!(matches!(
        Sensitivity::new(&twice, &sol).and_then(|s| s.differentiate(&ProgramDerivative {
            b: vec![1.0, 0.0, 0.0],
            ..Default::default()
        })),
        Err(SensitivityError::Singular { .. })
    ));
    // Wrong lengths and steps.
    let base = lp(1.0, 5.0, 2.0, 2.0);
    let sol = solve(&base);
    let sens = Sensitivity::new(&base, &sol).unwrap();
    // An empty cone in the list is no row: same derivatives.
    let mut padded = base.clone();
    padded.cones.insert(0, Cone::SecondOrder(0));
    let d = ProgramDerivative {
        b: vec![-1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let with_empty = Sensitivity::new(&padded, &sol).unwrap();
    close(
        with_empty.differentiate(&d).unwrap().objective,
        2.0,
        1e-6,
        "empty cone",
    );
    assert!(matches!(
        sens.envelope(&ProgramDerivative {
            b: vec![1.0],
            ..Default::default()
        }),
        Err(SensitivityError::Dimension { what: "db", .. })
    ));
    assert_eq!(
        ProgramDerivative::central_difference(&base, &base, 0.0),
        Err(SensitivityError::BadStep { h: 0.0 })
    );
    assert!(matches!(
        ProgramDerivative::central_difference(&base, &infeasible, 1.0),
        Err(SensitivityError::PatternChanged { .. })
    ));
}

type Edit = fn(&mut Descent, f64);

/// The thesis's Table 7.3 parameters (r0, v0, mass, T_max, glide slope) and the lower thrust
/// bound, with their central-difference steps.
const PARAMETERS: [(&str, Edit, f64); 8] = [
    ("r0.x", |d, t| d.r0[0] += t, 1.0),
    ("r0.z", |d, t| d.r0[2] += t, 1.0),
    ("v0.x", |d, t| d.v0[0] += t, 0.05),
    ("v0.z", |d, t| d.v0[2] += t, 0.05),
    ("m_wet", |d, t| d.m_wet += t, 0.5),
    ("rho2", |d, t| d.rho2 += t, 2.0),
    ("rho1", |d, t| d.rho1 += t, 2.0),
    ("glide", |d, t| d.glide_deg += t, 0.01),
];

/// Sensitivities of a descent along every parameter against central differences of
/// re-solves: returns, per parameter, (more than 1 % of the envelope value rests on
/// degenerate rows, envelope, KKT objective
/// derivative, finite difference, KKT d r₃₀.x, finite difference of r₃₀.x).
fn against_finite_differences(
    problem: &Descent,
    linearization: Linearization,
) -> (Sensitivity, Vec<Comparison>) {
    let base = descent(problem);
    let sol = solve(&base);
    let sens = Sensitivity::with(&base, &sol, linearization).unwrap();
    let mid = var(30, R);
    let mut out = Vec::new();
    for (name, edit, h) in PARAMETERS {
        let at = |t: f64| {
            let mut d = *problem;
            edit(&mut d, t);
            descent(&d)
        };
        let (plus, minus) = (at(h), at(-h));
        let d = ProgramDerivative::central_difference(&plus, &minus, h).unwrap();
        let env = sens.envelope(&d).unwrap();
        let kkt = sens.differentiate(&d).unwrap();
        assert!(kkt.residual < 1e-10, "{name}: residual {}", kkt.residual);
        let (sp, sm) = (solve(&plus), solve(&minus));
        let fd = (sp.objective - sm.objective) / (2.0 * h);
        let fd_mid = (sp.x[mid] - sm.x[mid]) / (2.0 * h);
        println!(
            "{name:6}: share {:.2e} envelope {env:.6e}  kkt {:.6e}  fd {fd:.6e}  | d r30.x: kkt {:.6e} \
             fd {fd_mid:.6e}",
            sens.degenerate_share(&d).unwrap(), kkt.objective, kkt.dx[mid]
        );
        out.push((
            name,
            sens.degenerate_share(&d).unwrap() > 0.01 * env.abs(),
            [env, kkt.objective, fd, kkt.dx[mid], fd_mid],
        ));
    }
    (sens, out)
}

fn within(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}

/// Fig. 7 with its glide slope and mass bounds. Along the minimum-thrust arc the lower thrust
/// bound is weakly active (dual ≈ 2·10⁻⁶ below its slack ≈ 2·10⁻⁵ at the solver's μ), so
/// those rows are reported degenerate, and so are some weakly active glide-slope cones. The
/// lower thrust bound ρ₁ and the glide-slope angle enter only such rows: their envelope
/// values rest on undecided duals. Every other parameter (at most 1 % of the value on
/// degenerate rows): envelope and KKT (interior linearization) derivatives of the
/// optimal −ln m_N within 2 % of central differences of re-solves and within 1 % of each
/// other, and the KKT derivative of the downrange position at node 30 within 2 % of its
/// finite difference. For ρ₁ and the angle too the KKT objective derivative (the derivative of
/// the solver's own point) is within 2 % of the finite difference; the envelope is not claimed
/// (it happens to be within 2.1 % and 0.7 %).
#[test]
fn fig7_descent_against_finite_differences() {
    let (sens, rows) = against_finite_differences(&FIG7, Linearization::Interior);
    assert!(!sens.degenerate_rows().is_empty());
    let mut smooth = Vec::new();
    for (name, degenerate, [env, kkt, fd, dmid, fd_mid]) in rows {
        assert!(within(kkt, fd, 0.02), "{name}: kkt {kkt} vs fd {fd}");
        if degenerate {
            continue;
        }
        smooth.push(name);
        assert!(within(env, fd, 0.02), "{name}: envelope {env} vs fd {fd}");
        assert!(
            within(kkt, env, 0.01),
            "{name}: kkt {kkt} vs envelope {env}"
        );
        assert!(
            within(dmid, fd_mid, 0.02),
            "{name}: d r30.x {dmid} vs fd {fd_mid}"
        );
    }
    assert_eq!(smooth, ["r0.x", "r0.z", "v0.x", "v0.z", "m_wet", "rho2"]);
}

/// Without the glide slope and the mass bounds every row of this descent but one (an active
/// row with dual 1.4·10⁻⁵, slack 1.5·10⁻⁷: flagged, correctly decided) is clearly active or
/// inactive, and the projection linearization (Agrawal et al. 2019) agrees with the interior
/// one and with finite differences, objective and mid-flight state, for every parameter (the
/// glide-slope angle no longer enters: all zero).
#[test]
fn strictly_complementary_descent_projection_and_interior_agree() {
    let clean = Descent {
        glide_slope: false,
        mass_bounds: false,
        ..FIG7
    };
    let (proj, rows_p) = against_finite_differences(&clean, Linearization::Projection);
    let (_, rows_i) = against_finite_differences(&clean, Linearization::Interior);
    assert!(
        proj.degenerate_rows().len() <= 1,
        "{:?}",
        proj.degenerate_rows()
    );
    for ((name, _, p), (_, _, i)) in rows_p.iter().zip(&rows_i) {
        let [env, kkt, fd, dmid, fd_mid] = *p;
        if *name == "glide" {
            assert!(p.iter().all(|v| *v == 0.0), "{p:?}");
            continue;
        }
        assert!(within(env, fd, 0.02), "{name}: envelope {env} vs fd {fd}");
        assert!(within(kkt, fd, 0.02), "{name}: kkt {kkt} vs fd {fd}");
        assert!(
            within(dmid, fd_mid, 0.02),
            "{name}: d r30.x {dmid} vs fd {fd_mid}"
        );
        assert!(
            within(i[1], kkt, 1e-3) && within(i[3], dmid, 1e-2),
            "{name}: {i:?} vs {p:?}"
        );
    }
}
