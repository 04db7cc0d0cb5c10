//! Successive convexification end to end, from the mission files in `missions/`, against the
//! published and independent numbers of refs/cases.md (Szmuk & Açıkmeşe 2018; Açıkmeşe &
//! Ploen 2007 Fig. 7).

use compiler::ir::Mission;
use compiler::successive::Options;
use compiler::Solution;
use runtime::ScvxStatus;

mod common;
use common::{inputs, load, missions_dir, solve_successive as solve};

fn run(m: &Mission, opts: &Options) -> Solution {
    match solve(m, &inputs(m), opts) {
        Ok(s) => s,
        Err(d) => panic!("{}: {d:#?}", m.name),
    }
}

fn last_mass(s: &Solution) -> f64 {
    s.state("m", s.nodes - 1).expect("state m")[0]
}

/// Szmuk & Açıkmeşe 2018, 2-D case (refs/cases.md: independent SCvx tf = 2.8871, final mass
/// 1.8661 with T_min = 0.3, 16–20 iterations). Every constraint holds at the nodes, the
/// nonlinear model propagated from the initial state under the FOH control lands on the final
/// node within 1e-5 (the flat-objective stop leaves a scaled ℓ1 defect ≤ 1e-5; measured
/// 7.8e-6).
#[test]
fn szmuk_planar_converges() {
    let m = load("szmuk2018_6dof.descent", "Planar");
    let s = run(&m, &Options::default());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    assert!(
        s.successive().unwrap().records.len() <= 15,
        "{} iterations",
        s.successive().unwrap().records.len()
    );
    assert!((s.tf - 2.8871).abs() < 2e-3, "tf {}", s.tf);
    assert!(
        (last_mass(&s) - 1.8661).abs() < 2e-4,
        "mass {}",
        last_mass(&s)
    );
    assert!(s.checks.max_violation < 1e-6, "{:?}", s.checks);
    assert!(s.checks.final_state_error < 1e-5, "{:?}", s.checks);
    let r = s.report();
    assert_eq!(r.status, runtime::ReportStatus::Optimal);
    assert_eq!(r.method, runtime::Method::Successive);
}

/// The 2-D case from every tf guess 1, 2, 4, 6, 10 reaches the same tf (within 1 %; in fact
/// within 1e-5).
#[test]
fn szmuk_planar_any_tf_guess() {
    let m = load("szmuk2018_6dof.descent", "Planar");
    for guess in [1.0, 2.0, 4.0, 6.0, 10.0] {
        let opts = Options {
            tf_guess: Some(guess),
            ..Options::default()
        };
        let s = run(&m, &opts);
        assert_eq!(
            s.successive().unwrap().status,
            ScvxStatus::Converged,
            "guess {guess}"
        );
        assert!(
            (s.tf - 2.8871).abs() < 0.01 * 2.8871,
            "guess {guess}: tf {}",
            s.tf
        );
        assert!(
            s.successive().unwrap().records.len() <= 25,
            "guess {guess}: {} iterations",
            s.successive().unwrap().records.len()
        );
    }
}

/// Szmuk & Açıkmeşe 2018, 3-D case, with the default settings (at most 50 iterations). The
/// plain iteration cycles with period 2 (tf 3.91/3.93, as the independent SCvx did); the
/// merit line search damps the overshooting steps and the loop converges to tf ≈ 4.159 (the
/// independent SCvx with a stiffer step penalty: ≈ 4.159) within 25 iterations (22 from the
/// file's guess, 14–17 from tf guesses 1–10: missions/README.md; the paper reports 9).
#[test]
fn szmuk_spatial_converges() {
    let m = load("szmuk2018_6dof.descent", "Spatial");
    let s = run(&m, &Options::default());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    assert!(
        s.successive().unwrap().records.len() <= 25,
        "{} iterations",
        s.successive().unwrap().records.len()
    );
    assert!((s.tf - 4.159).abs() < 0.01 * 4.159, "tf {}", s.tf);
    assert!(last_mass(&s) >= 1.0 - 1e-9);
    assert!(s.checks.max_violation < 1e-6, "{:?}", s.checks);
    // Within 1e-4 UL/UT of the final node (measured 2.4e-5).
    assert!(s.checks.final_state_error < 1e-4, "{:?}", s.checks);
}

/// The 3-D case from tf guesses 1, 4, 6, 10 (2 is the mission's own, above): the same tf
/// within 1 % (in fact within 3e-6) with the default iteration limit (17, 17, 14, 14
/// iterations).
#[test]
fn szmuk_spatial_any_tf_guess() {
    let m = load("szmuk2018_6dof.descent", "Spatial");
    for guess in [1.0, 4.0, 6.0, 10.0] {
        let opts = Options {
            tf_guess: Some(guess),
            checks: false,
            ..Options::default()
        };
        let s = run(&m, &opts);
        assert_eq!(
            s.successive().unwrap().status,
            ScvxStatus::Converged,
            "guess {guess}"
        );
        assert!(
            (s.tf - 4.15886).abs() < 0.01 * 4.15886,
            "guess {guess}: tf {}",
            s.tf
        );
    }
}

/// Açıkmeşe & Ploen 2007 Fig. 7 solved by successive convexification on the point-mass model
/// at the lossless optimum's fixed tf: the fuel matches the lossless fuel within 0.5 %.
#[test]
fn fig7_successive_matches_lossless() {
    let m = load("acikmese2007_fig7.descent", "Fig7");
    let (tf_lossless, fuel_lossless, sm) = common::lossless_reference(&m);
    let s = run(&sm, &Options::default());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    let fuel = s.output("fuel").expect("fuel");
    eprintln!(
        "lossless tf {} fuel {fuel_lossless}; successive fuel {fuel} {:?}",
        tf_lossless, s.checks
    );
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    assert!(
        (fuel - fuel_lossless).abs() <= 0.005 * fuel_lossless,
        "successive {fuel} vs lossless {fuel_lossless}"
    );
    // Constraints at the nodes to 1e-6 of their scale (thrust in N, positions in m).
    assert!(s.checks.max_violation < 1e-3, "{:?}", s.checks);
}

fn load_source(text: &str, name: &str) -> Mission {
    let r = compiler::check::check_source("inline.descent", text);
    let program = r
        .program
        .unwrap_or_else(|| panic!("checks: {:#?}", r.diagnostics));
    program
        .missions
        .into_iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("mission {name}"))
}

/// The 2-D Szmuk case with a fixed time of flight far too short to reach the target: the
/// virtual control never vanishes, so the loop must stop at its iteration limit with the best
/// iterate and a W0602 warning — no panic, no hang.
#[test]
fn impossible_time_gives_max_iterations() {
    let text = std::fs::read_to_string(missions_dir().join("szmuk2018_6dof.descent"))
        .expect("mission file")
        .replacen("time = free(guess = 2)", "time = 0.4", 1);
    let m = load_source(&text, "Planar");
    let opts = Options {
        iterations: Some(6),
        ..Options::default()
    };
    let s = run(&m, &opts);
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::MaxIterations,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    assert_eq!(s.successive().unwrap().records.len(), 6);
    assert!(s
        .successive()
        .unwrap()
        .records
        .iter()
        .all(|r| r.virtual_control > 1e-3));
    assert_eq!(s.report().status, runtime::ReportStatus::MaxIterations);
    assert!(s.diagnostics.iter().any(|w| w.code == "W0602"));
    assert!((s.tf - 0.4).abs() < 1e-12);
    // The kept iterate is the one with the smallest merit among those visited (the rule is
    // tested on a toy problem in runtime's `max_iterations_keeps_best`). Here the merit falls
    // at every iteration (measured: 26182 → 26037.2127678, never rising), so that is the last
    // one: the kept trajectory is the sixth iterate, not an earlier one — the run stopped after
    // five iterations (deterministic) ends elsewhere.
    let records = &s.successive().expect("successive details").records;
    assert!(records.iter().all(|r| !r.rejected && r.merit.is_finite()));
    assert!(
        records.windows(2).all(|w| w[1].merit <= w[0].merit),
        "{}",
        s.successive().unwrap().iteration_table()
    );
    let earlier = run(
        &m,
        &Options {
            iterations: Some(5),
            ..Options::default()
        },
    );
    let earlier_records = &earlier.successive().expect("successive details").records;
    assert_eq!(earlier_records.len(), 5);
    for (a, b) in records.iter().zip(earlier_records) {
        assert_eq!(a.merit, b.merit, "the loop is deterministic");
    }
    let scale = s.x.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    let moved =
        s.x.iter()
            .zip(&earlier.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f64, f64::max);
    assert!(
        moved > 1e-12 * scale,
        "the sixth iterate is kept, not the fifth"
    );
}

/// The complete successive mission of docs/language.md §8 (thrust slew-rate limit through
/// `rate(T)`, nested windows in seconds, a `guess` block, free final time with bounds,
/// minimum `integral(norm(T))`).
#[test]
fn divert_example_with_rate_limit_and_guess() {
    let text = r#"
mission Divert {
    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)
    initial { r = [2000, 0, 1500] m   v = [0, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize integral(norm(T))
    subject to {
        norm(T) <= 4000 lbf
        norm(rate(T)) <= 2 kN/s
        glide_slope(r, 4 deg)
        during 0% .. 50% {
            during 10 s .. 40 s { altitude(r) >= 10 m }
        }
    }
    guess {
        r = (1 - tau) * [2000, 0, 1500] m
        m = 1800 kg
    }
    convexify successive { iterations = 40 }
    horizon { nodes = 30   time = free(guess = 60 s, 20 s .. 100 s)   method = foh }
    solver { max_iter = 100   time_limit = 5 s }
}
"#;
    let m = load_source(text, "Divert");
    let s = run(&m, &Options::default());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    eprintln!("tf {} checks {:?}", s.tf, s.checks);
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    assert!(s.tf >= 20.0 - 1e-6 && s.tf <= 100.0 + 1e-6);
    // Flying longer costs impulse (the dilation multiplies the integral): tf stays well inside
    // its bounds (39.4 s; it ran to the 100 s bound while the objective ignored σ).
    assert!(s.tf < 90.0, "tf {}", s.tf);
    // The slew-rate limit holds between consecutive nodes.
    let dt = s.tf / (s.nodes - 1) as f64;
    for k in 0..s.nodes - 1 {
        let a = &s.u[k * 3..k * 3 + 3];
        let b = &s.u[(k + 1) * 3..(k + 2) * 3];
        let rate =
            ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt() / dt;
        assert!(rate <= 2000.0 * (1.0 + 1e-6), "node {k}: rate {rate}");
    }
    // The window in seconds is resolved on the initial tf (60 s: the node sets are part of the
    // fixed structure), so the solution keeps `altitude(r) >= 10 m` on the nodes of 10–30 s of
    // a 60 s flight; at the solved tf (≈ 37 s) the window as written reaches the last nodes,
    // where the altitude goes to 0. The checks read the mission's own window at the solved tf:
    // that constraint alone is violated, and the solution is not `optimal`.
    let windowed = m
        .constraints
        .iter()
        .position(|c| matches!(c.at, compiler::ir::At::Path(w) if matches!(w.start, compiler::ir::TimePoint::Seconds(_))))
        .expect("the window in seconds");
    assert!(
        s.checks.violated.iter().all(|v| v.constraint == windowed),
        "{:?}",
        s.checks
    );
    if !s.checks.violated.is_empty() {
        assert_eq!(s.status, runtime::ReportStatus::Inaccurate);
    }
}

/// `convexify auto` chooses lossless for the point-mass Fig. 7 and successive for the 6-DoF
/// model, with a reason in words.
#[test]
fn auto_method_choice() {
    let mut fig7 = load("acikmese2007_fig7.descent", "Fig7");
    fig7.convexify = compiler::ir::Convexify::Auto;
    let c = compiler::successive::choose_method(&fig7);
    assert_eq!(c.method, runtime::Method::Lossless, "{}", c.reason);
    let mut planar = load("szmuk2018_6dof.descent", "Planar");
    planar.convexify = compiler::ir::Convexify::Auto;
    let c = compiler::successive::choose_method(&planar);
    assert_eq!(c.method, runtime::Method::Successive);
    assert!(c.reason.contains("free"), "{}", c.reason);
    planar.horizon.time = compiler::ir::TimeOfFlight::Fixed(3.0);
    let c = compiler::successive::choose_method(&planar);
    assert_eq!(c.method, runtime::Method::Successive);
    assert!(c.reason.contains("lossless"), "{}", c.reason);
}

/// The drag mission of Szmuk, Açıkmeşe & Berning 2016 in the paper's Problem 4/5 form (thrust
/// slack Γ, slew limit on Γ, T₀ = 175 kN up, vertical touchdown), as restated by the public
/// re-implementation github.com/Galileo-dev/land-rs (missions/README.md). Checked
/// independently: the restatement's equations of motion, written out below from its Table 1
/// (not from the mission file), propagated with `runtime::propagate` (RK4, single shooting
/// from the published initial state) under the solved node controls, land on the pad, and the
/// fuel is the closed-form integral of the mass flow under the first-order-hold Γ. Our own
/// numbers (tf = 37.1253 s, fuel 2584.97 kg, 7–10 iterations from tf guesses 10–50 s) are kept
/// only as a regression guard. (The second-hand ≈ 29 s / ≈ 1950 kg is not reached: with tf
/// fixed at 29 s the virtual control does not vanish.)
/// The relaxation ‖T‖ ≤ Γ is tight at every node, so Γ ≥ 100 kN is the thrust lower bound
/// there; between nodes the first-order-hold chord of two 100 kN vectors that turn about the
/// 15° pointing cone dips below it by T_min (1 − cos(θ/2)): 0.90 kN at the 15.4° turn.
/// The land-rs restatement of Szmuk et al. (2016), Problem 4/5, with its Table 1 values, x up:
/// ṙ = v, v̇ = (T − ½ ρ S_D C_D ‖v‖ v)/m + g, ṁ = −(Γ + P_amb A_noz)/(Isp g0), propagated from
/// r0 = [500, 500, 0] m, v0 = [−50, 0, 50] m/s, m0 = 15 000 kg under the solution's T and Γ
/// (first-order hold). Tolerances: 1 mm and 0.1 mm/s at touchdown (RK4 with 50 steps per
/// interval against the solver's exact first-order-hold discretization: measured 4e-7 m and
/// 2e-7 m/s); the fuel to 1e-9 (relative) of the closed form, the propagated mass to 1e-6.
fn published_drag_model_lands(s: &compiler::Solution, fuel: f64) {
    const G: [f64; 3] = [-9.807, 0.0, 0.0];
    const ISP_G0: f64 = 300.0 * 9.807;
    const RHO_SD_CD: f64 = 1.0 * 10.0 * 1.0;
    const BACK_PRESSURE_THRUST: f64 = 100e3 * 0.5;
    let x0 = [500.0, 500.0, 0.0, -50.0, 0.0, 50.0, 15000.0];
    assert_eq!((s.n_x, s.n_u), (7, 4), "states r, v, m; controls T, Γ");
    let mut x = vec![0.0; s.nodes * 7];
    x[..7].copy_from_slice(&x0);
    let options = runtime::PropagateOptions {
        hold: runtime::Hold::Foh,
        shooting: runtime::Shooting::Single,
        substeps: 50,
        tolerance: runtime::propagate::TOLERANCE,
    };
    let p = runtime::propagate(&s.t, &x, 7, &s.u, 4, &options, |_, x, u, dx| {
        let (v, m) = (&x[3..6], x[6]);
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        for i in 0..3 {
            dx[i] = v[i];
            dx[3 + i] = (u[i] - 0.5 * RHO_SD_CD * speed * v[i]) / m + G[i];
        }
        dx[6] = -(u[3] + BACK_PRESSURE_THRUST) / ISP_G0;
    })
    .expect("propagate");
    let last = &p.states[(s.nodes - 1) * 7..];
    let miss = (last[0].powi(2) + last[1].powi(2) + last[2].powi(2)).sqrt();
    let speed = (last[3].powi(2) + last[4].powi(2) + last[5].powi(2)).sqrt();
    assert!(miss < 1e-3, "lands {miss} m from the pad");
    assert!(speed < 1e-4, "lands at {speed} m/s");
    assert!(last[6] >= 10000.0 - 1e-6, "dry mass {}", last[6]);
    assert!(
        (x0[6] - last[6] - fuel).abs() < 1e-6 * fuel,
        "fuel {fuel} vs {}",
        x0[6] - last[6]
    );
    // ∫ Γ dt is exact for the piecewise-linear Γ: the trapezoid sum.
    let impulse: f64 = (0..s.nodes - 1)
        .map(|k| (s.t[k + 1] - s.t[k]) * 0.5 * (s.u[k * 4 + 3] + s.u[(k + 1) * 4 + 3]))
        .sum();
    let closed = (impulse + BACK_PRESSURE_THRUST * s.tf) / ISP_G0;
    assert!(
        (closed - fuel).abs() < 1e-9 * fuel,
        "fuel {fuel} vs closed form {closed}"
    );
}

#[test]
fn drag_mission_reconciled() {
    let m = load("szmuk2016_drag.descent", "Drag");
    for guess in [10.0, 15.0, 25.0] {
        let s = run(
            &m,
            &Options {
                tf_guess: Some(guess),
                ..Options::default()
            },
        );
        assert_eq!(
            s.successive().unwrap().status,
            ScvxStatus::Converged,
            "{}",
            s.successive().unwrap().iteration_table()
        );
        let fuel = s.output("fuel").expect("fuel");
        published_drag_model_lands(&s, fuel);
        // Regression guard (our own earlier output, not an independent number).
        assert!(
            (s.tf - 37.1253).abs() < 1e-3 * 37.1253,
            "guess {guess}: tf {}",
            s.tf
        );
        assert!(
            (fuel - 2584.97).abs() < 1e-3 * 2584.97,
            "guess {guess}: fuel {fuel}"
        );
        // Constraints at the nodes within 1 N (1e-5 of T_min; the flat-objective stop leaves
        // ‖T‖ ≤ Γ violated by up to 0.25 N).
        assert!(s.checks.max_violation < 1.0, "{:?}", s.checks);
        assert!(s.checks.final_state_error < 1e-5, "{:?}", s.checks);

        // Controls per node: T (3 components), then Γ.
        assert_eq!(s.n_u, 4);
        let thrust = |k: usize| &s.u[k * s.n_u..k * s.n_u + 3];
        let norm = |t: &[f64]| t.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((thrust(0)[0] - 175e3).abs() < 1.0, "T0 {:?}", thrust(0));
        for k in 0..s.nodes {
            let gamma = s.u[k * s.n_u + 3];
            assert!(
                (norm(thrust(k)) - gamma).abs() < 1.0,
                "node {k}: |T| {} vs Γ {gamma}",
                norm(thrust(k))
            );
        }
        // The deepest dip of the FOH chord below T_min = 100 kN between nodes.
        let mut dip = 0.0f64;
        for k in 0..s.nodes - 1 {
            let (a, b) = (thrust(k), thrust(k + 1));
            let d: Vec<f64> = (0..3).map(|i| b[i] - a[i]).collect();
            let dd: f64 = d.iter().map(|c| c * c).sum();
            let along: f64 = (0..3).map(|i| a[i] * d[i]).sum();
            let step = if dd > 0.0 {
                (-along / dd).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let p: Vec<f64> = (0..3).map(|i| a[i] + step * d[i]).collect();
            dip = dip.max(100e3 - norm(&p));
        }
        assert!(dip > 500.0 && dip < 1500.0, "guess {guess}: dip {dip} N");
    }
}

/// The second-hand ≈ 29 s is out of reach of this model: with tf fixed at 29 s the loop stalls
/// with the virtual control (the dynamics defect) at ≈ 0.36 and the propagated final state
/// ≈ 400 m off the pad; the shortest landing (`minimize tf`) is 37.12 s, so the fuel optimum,
/// 37.13 s, is pinned near the minimum time by the 15° pointing and the 250 kN limit.
#[test]
fn drag_mission_29_s_infeasible() {
    let mut m = load("szmuk2016_drag.descent", "Drag");
    m.horizon.time = compiler::ir::TimeOfFlight::Fixed(29.0);
    let s = run(&m, &Options::default());
    assert_ne!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    let last = s
        .successive()
        .unwrap()
        .records
        .last()
        .expect("an iteration");
    assert!(
        last.virtual_control > 0.1,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    assert!(s.checks.final_state_error > 100.0, "{:?}", s.checks);
}

/// The other options on the 2-D case: ZOH discretization, the ℓ1 trust-region cost and the
/// hard trust-region radius all converge to the same tf within 1 % (the ℓ1 cost is exact, so
/// it may stop slightly off the optimum; ZOH is a different discretization of the control).
#[test]
fn planar_zoh_l1_and_hard_trust_region() {
    use compiler::successive::{TrustRegion, Weights};
    let m = load("szmuk2018_6dof.descent", "Planar");
    let zoh = run(
        &m,
        &Options {
            hold: Some(runtime::foh::Hold::ZeroOrder),
            iterations: Some(40),
            ..Options::default()
        },
    );
    let weights = |region, trust, sigma| Weights {
        virtual_control: 1e4,
        trust,
        sigma,
        region,
    };
    let l1 = run(
        &m,
        &Options {
            weights: Some(weights(TrustRegion::L1, 1e-4, 1e-3)),
            ..Options::default()
        },
    );
    let hard = run(
        &m,
        &Options {
            weights: Some(weights(TrustRegion::Hard(0.5), 1e-4, 1e-2)),
            iterations: Some(40),
            ..Options::default()
        },
    );
    for (what, s) in [("zoh", &zoh), ("l1", &l1), ("hard", &hard)] {
        assert_eq!(
            s.successive().unwrap().status,
            ScvxStatus::Converged,
            "{what}: {}",
            s.successive().unwrap().iteration_table()
        );
        assert!((s.tf - 2.8871).abs() < 0.01 * 2.8871, "{what}: tf {}", s.tf);
        assert!(s.checks.max_violation < 1e-6, "{what}: {:?}", s.checks);
    }
}

/// `guess { tf = … }` replaces the horizon's tf guess, and a guessed state replaces the
/// straight line: the 2-D case still converges to the same tf.
#[test]
fn guess_block_sets_tf_and_states() {
    let text = std::fs::read_to_string(missions_dir().join("szmuk2018_6dof.descent"))
        .expect("mission file")
        .replacen(
            "    minimize tf\n",
            "    minimize tf\n    guess { m = 1.9; tf = 6 }\n",
            1,
        );
    let m = load_source(&text, "Planar");
    assert_eq!(m.guess.len(), 2, "the guess block parses");
    let p = compiler::successive::prepare(&m, &inputs(&m), &Options::default())
        .unwrap_or_else(|d| panic!("{d:#?}"));
    assert!((p.subproblem.sigma - 6.0).abs() < 1e-12);
    // m is the first state: the guessed 1.9 at every node (the straight line would start at 2).
    let n = p.subproblem.n;
    assert!((p.subproblem.x[0] - 1.9).abs() < 1e-12);
    assert!((p.subproblem.x[n] - 1.9).abs() < 1e-12);
    let s = run(&m, &Options::default());
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    assert!((s.tf - 2.8871).abs() < 0.01 * 2.8871, "tf {}", s.tf);
}

/// The curvature split of the 6-DoF constraints: the thrust upper bound, gimbal, tilt (convex
/// form), glide slope and ‖ω‖ ≤ ω_max are kept as exact cones; only the thrust lower bound is
/// linearized; the boundary conditions are exact affine rows at one node.
#[test]
fn constraint_classification() {
    let m = load("szmuk2018_6dof.descent", "Planar");
    let f = compiler::successive::formulate::formulate(&m, &inputs(&m), 50, 2.0)
        .unwrap_or_else(|d| panic!("{d:#?}"));
    let linearized: Vec<_> = f.rows.iter().filter(|r| !r.exact).collect();
    assert_eq!(linearized.len(), 1, "only T_min is linearized");
    let thrust = linearized[0].constraint;
    let thrust_rows: Vec<_> = f.rows.iter().filter(|r| r.constraint == thrust).collect();
    assert_eq!(thrust_rows.len(), 2);
    assert!(thrust_rows
        .iter()
        .any(|r| r.exact && r.terms.iter().any(|t| t.norm)));
    for r in &f.rows {
        let c = &m.constraints[r.constraint];
        match c.at {
            compiler::ir::At::Initial => assert_eq!(r.nodes, vec![0]),
            compiler::ir::At::Final => assert_eq!(r.nodes, vec![49]),
            compiler::ir::At::Path(_) => {
                // `final(T).yz = [0, 0]` holds once; the others at every node.
                assert!(r.nodes.len() == 50 || r.nodes == vec![0], "{:?}", r.nodes);
            }
        }
    }
    assert!(f.free_time);
    assert_eq!(f.objective.sigma, 1.0);
}

/// Exact constraints that contradict each other (m = 2 initially, m ≤ 1 everywhere) make the
/// convex subproblem infeasible despite the virtual control: the loop fails, with a W0602
/// warning, and nothing panics. At t = 0 `m <= 1` reads only the mass `initial` fixes, so the
/// mission is proven infeasible (E0601 on that constraint), whatever the loop did.
#[test]
fn contradictory_constraints_fail_cleanly() {
    let text = std::fs::read_to_string(missions_dir().join("szmuk2018_6dof.descent"))
        .expect("mission file")
        .replacen(
            "        norm(T) in 0.3 .. 5\n",
            "        norm(T) in 0.3 .. 5\n        m <= 1\n",
            1,
        );
    let m = load_source(&text, "Planar");
    let s = run(&m, &Options::default());
    assert!(
        matches!(s.successive().unwrap().status, ScvxStatus::Failed(_)),
        "{:?}",
        s.successive().unwrap().status
    );
    assert_eq!(s.report().status, runtime::ReportStatus::Infeasible);
    assert!(s.diagnostics.iter().any(|w| w.code == "W0602"));
    let e = s
        .diagnostics
        .iter()
        .find(|d| d.code == "E0601")
        .expect("E0601");
    let span = e.primary.span;
    assert_eq!(&text[span.start as usize..span.end as usize], "m <= 1");
}

/// `time = search(…)` under successive convexification, on a case whose optimal tf is known:
/// the quickstart (Açıkmeşe & Ploen 2007 Fig. 7, z up; `step = 1 s`, search 20–150 s) with
/// `convexify successive` against its lossless twin (78 s, 398.22 kg: refs/cases.md). The check
/// and its pre-solve analysis accept it; the search's tf is within 3 s of the lossless one
/// (the fuel is flat in tf near the optimum: 1 s moves it by about 0.1 kg) and the fuel within
/// 0.5 % of the lossless fuel (as at fixed tf, `fig7_successive_matches_lossless`); the chosen tf
/// is the best `optimal` one the search tried, and every tf after the first answer is
/// warm-started.
#[test]
fn quickstart_tf_search_under_successive_finds_the_lossless_tf() {
    let text = std::fs::read_to_string(missions_dir().join("quickstart.descent"))
        .expect("mission file")
        .replacen("convexify lossless", "convexify successive", 1);
    let m = load_source(&text, "Fig7");
    let analysis = compiler::check::analyze_mission(&m, &inputs(&m));
    assert!(
        analysis.diagnostics.is_empty(),
        "{:#?}",
        analysis.diagnostics
    );
    assert_eq!(analysis.choice.method, runtime::Method::Successive);
    let mut lossless = m.clone();
    lossless.convexify = compiler::ir::Convexify::Lossless;
    let (tf_lossless, fuel_lossless, _) = common::lossless_reference(&lossless);
    assert_eq!(tf_lossless, 78.0, "the lossless twin's tf (refs/cases.md)");

    let s = run(&m, &Options::default());
    let d = s.successive().expect("successive details");
    eprintln!("{}", d.search_table());
    assert!(s.is_optimal(), "{:?}\n{}", s.status, d.search_table());
    let fuel = s.output("fuel").expect("fuel");
    eprintln!(
        "search: tf {} fuel {fuel}; lossless tf {tf_lossless} fuel {fuel_lossless}",
        s.tf
    );
    assert!((s.tf - tf_lossless).abs() <= 3.0, "tf {}", s.tf);
    assert!(
        (fuel - fuel_lossless).abs() <= 0.005 * fuel_lossless,
        "successive {fuel} vs lossless {fuel_lossless}"
    );
    // The search: whole steps in the bracket, each tf once, the chosen one the best optimal.
    assert!(d.search.len() >= 5, "{}", d.search_table());
    let mut tfs: Vec<f64> = d.search.iter().map(|t| t.tf).collect();
    assert!(tfs
        .iter()
        .all(|&t| (20.0..=150.0).contains(&t) && t.fract() == 0.0));
    tfs.sort_by(f64::total_cmp);
    tfs.dedup();
    assert_eq!(tfs.len(), d.search.len(), "a tf evaluated twice");
    let best = d
        .search
        .iter()
        .filter(|t| t.status == runtime::ReportStatus::Optimal)
        .min_by(|a, b| a.objective.total_cmp(&b.objective))
        .expect("an optimal tf");
    assert_eq!((best.tf, best.objective), (s.tf, s.stages[0].objective));
    // Cold until the first answer, warm from then on.
    let first = d
        .search
        .iter()
        .position(|t| t.status == runtime::ReportStatus::Optimal)
        .expect("an answer");
    assert!(d.search[..=first].iter().all(|t| !t.warm));
    assert!(d.search[first + 1..].iter().all(|t| t.warm));
    // The report sums every tf's solve and lists them.
    let report = s.report();
    assert_eq!(report.search.len(), d.search.len());
    assert_eq!(
        report.iterations.outer,
        d.search.iter().map(|t| t.iterations.outer).sum::<u32>()
    );
    assert!(report.iterations.outer as usize > d.records.len());
    assert!(s.summary().contains("tf search:"), "{}", s.summary());
}

/// A tf where the loop does not converge is no answer there, not a proof of infeasibility:
/// the 2-D Szmuk case searched over 0.3–0.5 s (far too short to reach the target, as in
/// `impossible_time_gives_max_iterations`) ends `max_iterations` with W0602 naming the search,
/// never `infeasible`.
#[test]
fn tf_search_without_an_answer_is_not_infeasible() {
    let text = std::fs::read_to_string(missions_dir().join("szmuk2018_6dof.descent"))
        .expect("mission file")
        .replacen("time = free(guess = 2)", "time = search(0.3 .. 0.5)", 1);
    let m = load_source(&text, "Planar");
    let s = run(
        &m,
        &Options {
            iterations: Some(6),
            ..Options::default()
        },
    );
    let d = s.successive().expect("successive details");
    assert_eq!(s.status, runtime::ReportStatus::MaxIterations);
    assert!(d.search.len() >= 2, "{}", d.search_table());
    assert!(d
        .search
        .iter()
        .all(|t| t.status == runtime::ReportStatus::MaxIterations && !t.warm));
    let w = s
        .diagnostics
        .iter()
        .find(|w| w.code == "W0602" && w.message.contains("no tf of the search"))
        .unwrap_or_else(|| panic!("{:#?}", s.diagnostics));
    assert!(w.message.contains("0 proven infeasible"), "{}", w.message);
    assert!(d.search.iter().any(|t| t.tf == s.tf));
}
