//! `table` items end to end: values against hand interpolation of the rows, the tape's
//! Jacobians (including ∂f/∂t of a table of `t`) against finite differences of the reference
//! evaluator, a table of the trajectory linearized under successive convexification and a
//! table of `t` bounding a lossless constraint, each solution checked at the nodes against the
//! rows by hand.

use compiler::analysis::eval::{eval, Point};
use compiler::ir::{Mission, Node, Tensor};
use compiler::tape_build::build_dynamics_tape;
use runtime::tape::DynamicsEval;
use runtime::ScvxStatus;

mod common;
use common::{inputs, solve_lossless, solve_successive};

const DRIFT: &str = r#"
/// Wind over altitude (east, north, up), linear between rows.
table Wind(h: m) -> vec3[m/s] {
    0 m   => [0, 1, 0]
    50 m  => [2, 1, 0]
    100 m => [1, 0.5, 0]
}
/// Gusts over time, held from each row to the next.
table Gust(t: s, hold = zero) -> vec3[m/s^2] {
    0 s  => [0.05, 0, 0]
    10 s => [-0.05, 0.02, 0]
    20 s => [0, 0, 0]
}
/// A wind shear over time (km and minutes: converted to SI).
table Shear(time: min) -> scalar[s^-1] { 0 => 0.01   0.25 => 0.03   0.5 => 0.02 }
/// The speed allowed at an altitude.
table SpeedAt(h: m) -> scalar[m/s] { 0 m => 2   0.1 km => 6 }

const w25 = Wind(25 m)

model drifter {
    state r: vec3[m]
    state v: vec3[m/s]
    control a: vec3[m/s^2]
    der r = v + Wind(altitude(r))
    der v = a + Gust(t) - Shear(t) * v
    output wind = Wind(altitude(r))
}

mission Drift {
    model drifter()
    initial { r = [0, 0, 100] m   v = [0, 0, -4] m/s }
    final   { r = [0, 0, 0] m   v = [0, 0, -1] m/s }
    minimize integral(norm(a))
    subject to {
        norm(v) <= SpeedAt(altitude(r))
        norm(a) <= 1 m/s^2
        altitude(r) >= (1 - t / 15 s) * 20 m + w25.x * 0 s
    }
    horizon { nodes = 31   time = 34 s }
    convexify successive
}
"#;

/// Hand interpolation of rows `(key, value)` (linear, clamped).
fn lerp(rows: &[(f64, f64)], x: f64) -> f64 {
    if x <= rows[0].0 {
        return rows[0].1;
    }
    for w in rows.windows(2) {
        let ((k0, v0), (k1, v1)) = (w[0], w[1]);
        if x < k1 {
            return v0 + (x - k0) / (k1 - k0) * (v1 - v0);
        }
    }
    rows[rows.len() - 1].1
}

fn wind(h: f64) -> [f64; 3] {
    [
        lerp(&[(0.0, 0.0), (50.0, 2.0), (100.0, 1.0)], h),
        lerp(&[(0.0, 1.0), (50.0, 1.0), (100.0, 0.5)], h),
        0.0,
    ]
}

fn gust(t: f64) -> [f64; 3] {
    if t < 10.0 {
        [0.05, 0.0, 0.0]
    } else if t < 20.0 {
        [-0.05, 0.02, 0.0]
    } else {
        [0.0; 3]
    }
}

fn shear(t: f64) -> f64 {
    lerp(&[(0.0, 0.01), (15.0, 0.03), (30.0, 0.02)], t)
}

fn speed_at(h: f64) -> f64 {
    lerp(&[(0.0, 2.0), (100.0, 6.0)], h)
}

fn drift() -> Mission {
    let r = compiler::check::check_source("drift.descent", DRIFT);
    assert!(
        r.diagnostics.iter().all(|d| !d.is_error()),
        "{:#?}",
        r.diagnostics
    );
    let program = r.program.expect("checks");
    program.missions.into_iter().next().expect("one mission")
}

/// The model's `f` at a point, by the reference evaluator.
fn f_eval(m: &Mission, x: &[f64], u: &[f64], t: f64) -> Vec<f64> {
    let states = [
        Tensor::vector(x[0..3].to_vec()),
        Tensor::vector(x[3..6].to_vec()),
    ];
    let controls = [Tensor::vector(u.to_vec())];
    let at = Point {
        states: &states,
        controls: &controls,
        t,
        tf: 30.0,
        inputs: &[],
    };
    m.model
        .dynamics
        .iter()
        .flat_map(|&d| eval(&m.exprs, d, &at).expect("eval").data)
        .collect()
}

/// `f` by hand from the rows (units converted by hand: 0.25 min = 15 s, 0.1 km = 100 m).
#[test]
fn values_follow_the_rows_in_si() {
    let m = drift();
    for (h, t) in [
        (-10.0, 0.0),
        (0.0, 5.0),
        (25.0, 9.99),
        (50.0, 10.0),
        (75.0, 17.0),
        (130.0, 40.0),
    ] {
        let x = [3.0, -2.0, h, 1.5, -0.5, -3.0];
        let u = [0.2, -0.1, 0.3];
        let f = f_eval(&m, &x, &u, t);
        let (w, g, s) = (wind(h), gust(t), shear(t));
        for i in 0..3 {
            assert!(
                (f[i] - (x[3 + i] + w[i])).abs() < 1e-12,
                "h {h}: ṙ[{i}] {}",
                f[i]
            );
            let want = u[i] + g[i] - s * x[3 + i];
            assert!(
                (f[3 + i] - want).abs() < 1e-12,
                "t {t}: v̇[{i}] {} vs {want}",
                f[3 + i]
            );
        }
    }
    // A table of a constant folds: `w25 = Wind(25 m)` is [1, 1, 0] m/s, and no table node
    // is left where a constant was called.
    let folded = m
        .exprs
        .iter()
        .any(|(_, d)| matches!(&d.node, Node::Const(t) if t.data == vec![1.0, 1.0, 0.0]));
    assert!(folded, "Wind(25 m) folded to [1, 1, 0]");
    assert!(m.exprs.iter().all(|(_, d)| match &d.node {
        Node::Table(_, a) => m.exprs.as_const(*a).is_none(),
        _ => true,
    }));
}

/// Tape `f`, `A`, `B` and `∂f/∂t` against central differences of the reference evaluator at
/// points away from the breakpoints (so that the differences see one segment), to 1e-7
/// absolute; at a breakpoint the tape's slope is the right segment's (runtime::table), checked
/// against a forward difference.
#[test]
fn jacobians_match_finite_differences() {
    let m = drift();
    let tape = build_dynamics_tape(&m).expect("tape");
    assert!(
        tape.time_varying(),
        "Gust(t) and Shear(t) make f depend on t"
    );
    let mut ev = DynamicsEval::new(&tape);
    let points = [
        ([3.0, -2.0, 20.0, 1.5, -0.5, -3.0], 3.0),
        ([0.0, 1.0, 70.0, -1.0, 0.4, -2.0], 12.5),
        ([1.0, 1.0, 95.0, 0.2, 0.1, -5.0], 22.0),
    ];
    let u = [0.2, -0.1, 0.3];
    let h = 1e-4;
    for (x, t) in points {
        ev.eval(&tape, &x, &u, &[], t);
        let f0 = f_eval(&m, &x, &u, t);
        for (a, b) in ev.f().iter().zip(&f0) {
            assert!((a - b).abs() < 1e-12, "f: tape {a} vs eval {b}");
        }
        for col in 0..6 {
            let (mut xp, mut xm) = (x, x);
            xp[col] += h;
            xm[col] -= h;
            let (fp, fm) = (f_eval(&m, &xp, &u, t), f_eval(&m, &xm, &u, t));
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let sym = ev.a()[i * 6 + col];
                assert!(
                    (sym - fd).abs() < 1e-7,
                    "A[{i}][{col}] {sym} vs {fd} at h={}",
                    x[2]
                );
            }
        }
        for col in 0..3 {
            let (mut up, mut um) = (u, u);
            up[col] += h;
            um[col] -= h;
            let (fp, fm) = (f_eval(&m, &x, &up, t), f_eval(&m, &x, &um, t));
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!((ev.b()[i * 3 + col] - fd).abs() < 1e-7, "B[{i}][{col}]");
            }
        }
        let (fp, fm) = (f_eval(&m, &x, &u, t + h), f_eval(&m, &x, &u, t - h));
        for i in 0..6 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                (ev.f_t()[i] - fd).abs() < 1e-7,
                "∂f/∂t[{i}] {} vs {fd}",
                ev.f_t()[i]
            );
        }
    }
    // At the breakpoint h = 50 m: ∂ṙ_east/∂h is the slope of the segment above, −0.02 /s.
    let x = [0.0, 0.0, 50.0, 0.0, 0.0, -3.0];
    ev.eval(&tape, &x, &u, &[], 1.0);
    assert_eq!(ev.a()[2], -0.02);
    let fd = (f_eval(&m, &[0.0, 0.0, 50.0 + 1e-6, 0.0, 0.0, -3.0], &u, 1.0)[0]
        - f_eval(&m, &x, &u, 1.0)[0])
        / 1e-6;
    assert!((fd + 0.02).abs() < 1e-8, "forward difference {fd}");
}

/// `norm(v) <= SpeedAt(altitude(r))` (a table of the state: nonconvex) linearized under
/// successive convexification: the loop converges, at every node the speed is within the rows'
/// limit by hand to 1e-6 m/s (and the limit is active: 34 s is close to the 27.5 s that the
/// limit alone allows, 25 s · ln 3), the final node is the target, and the model propagated
/// under the controls lands within 5 cm of it (measured 1.1 cm: the held gust jumps at 10 s and
/// 20 s, inside intervals of 1.13 s, which the discretization and the check both resolve only
/// to their step).
#[test]
fn table_of_the_state_is_linearized_under_successive() {
    let m = drift();
    let s =
        solve_successive(&m, &inputs(&m), &Default::default()).unwrap_or_else(|d| panic!("{d:#?}"));
    let details = s.successive().expect("successive details");
    assert_eq!(
        details.status,
        ScvxStatus::Converged,
        "{}",
        details.iteration_table()
    );
    let mut tightest = f64::INFINITY;
    for k in 0..s.nodes {
        let r = s.state("r", k).expect("r");
        let v = s.state("v", k).expect("v");
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let limit = speed_at(r[2]);
        assert!(
            speed <= limit + 1e-6,
            "node {k}: {speed} m/s above {limit} at h = {}",
            r[2]
        );
        tightest = tightest.min(limit - speed);
    }
    let r = s.state("r", s.nodes - 1).expect("r");
    assert!(r.iter().all(|c| c.abs() < 1e-6), "final r {r:?}");
    eprintln!(
        "drift: {} iterations, objective {:.4}, tightest speed margin {tightest:.2e} m/s",
        details.records.len(),
        s.objective[0]
    );
    assert!(
        tightest < 1e-3,
        "the speed limit is active somewhere ({tightest})"
    );
    assert!(s.checks.final_state_error < 0.05, "{:?}", s.checks);
}

const FLOORED: &str = r#"
/// A floor over time and a speed limit over time: tables of `t` bound lossless constraints.
table Floor(t: s) -> scalar[m] { 0 s => 1000   30 s => 1000   60 s => 0 }
table SpeedCap(time: s) -> scalar[m/s] { 0 s => 150   50 s => 100   80 s => 10 }

mission Floored {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5.0e-4 s/m)
    initial { r = [2000, 0, 1500] m   v = [100, 0, -75] m/s   m = 1905 kg }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s   m >= 1505 kg }
    minimize fuel
    subject to {
        norm(T) in 4000 N .. 20400 N
        altitude(r) >= Floor(t)
        norm(v) <= SpeedCap(t)
    }
    horizon { step = 1 s   time = search(20 s .. 150 s) }
    convexify lossless
}
"#;

/// Lossless with tables of `t` in constraint bounds: optimal, and at every node the altitude
/// and the speed respect the rows by hand to 1e-6 (relative to the bound), with the floor active.
#[test]
fn tables_of_time_bound_lossless_constraints() {
    let r = compiler::check::check_source("floored.descent", FLOORED);
    let m = r
        .program
        .unwrap_or_else(|| panic!("{:#?}", r.diagnostics))
        .missions
        .remove(0);
    let s = solve_lossless(&m, &inputs(&m), &Default::default())
        .unwrap_or_else(|f| panic!("{:#?}", f.diagnostics()));
    assert!(common::assert_honest_lossless(&s), "optimal");
    let floor = |t: f64| lerp(&[(0.0, 1000.0), (30.0, 1000.0), (60.0, 0.0)], t);
    let cap = |t: f64| lerp(&[(0.0, 150.0), (50.0, 100.0), (80.0, 10.0)], t);
    let d = &s.lossless().expect("lossless details").data;
    let mut floor_margin = f64::INFINITY;
    for k in 0..s.nodes {
        let (t, r, v) = (d.t[k], d.r[k], d.v[k]);
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        assert!(
            r[2] >= floor(t) - 1e-6 * 1000.0,
            "node {k}: h {} below {}",
            r[2],
            floor(t)
        );
        assert!(
            speed <= cap(t) * (1.0 + 1e-6),
            "node {k}: {speed} above {}",
            cap(t)
        );
        floor_margin = floor_margin.min(r[2] - floor(t));
    }
    eprintln!(
        "floored: tf {:.1} s, floor margin {floor_margin:.3e} m",
        s.tf
    );
    assert!(floor_margin < 1.0, "the floor is active ({floor_margin} m)");
}

const FUNCS: &str = r#"
/// Speed schedule over time.
table V(t: s) -> scalar[m/s] { 0 s => 3   20 s => 2 }

model glider {
    state r: vec2[m]
    control u: vec2[m/s]
    der r = u + [0.3, 1.0] m/s * (1 + 0.1 * sin(t / 1 s))
    output heading = atan2(u.x, u.y)
}

mission Funcs {
    model glider()
    initial { r = [-30, -20] m }
    final   { r = [0, 0] m }
    minimize integral(norm(u))
    subject to {
        norm(u) = V(t)
        norm(r - [-15, -10] m) >= 4 m
        abs(u.x) <= 2.9 m/s
        max(u.y, -u.y) <= 2.9 m/s
        sqrt(dot(u, u)) <= 3 m/s
        min(u.x, 5 m/s) >= -3 m/s
        atan2(u.x, u.y) <= 2 rad
    }
    horizon { nodes = 31   time = 20 s }
    convexify successive
}
"#;

/// Issue 12's functions under successive convexification (they needed no new machinery, only
/// this check): `atan2`, `sqrt`, `abs`, `min`, `max` in constraints and outputs, a function of
/// `t` in the dynamics, a nonconvex equality `norm(u) = V(t)` with a table of `t`, and a
/// nonconvex lower bound `norm(r - c) >= R`, linearized with the trust region and virtual
/// control. Converges; the objective is ∫ V dt = (3 + 2) / 2 · 20 s = 50 m in closed form (the
/// trapezoid is exact on a linear V) to 1e-6; at every node the equality holds to 1e-6 m/s and
/// the keep-out circle, the component bounds and the heading bound hold to 1e-6.
#[test]
fn nonconvex_equalities_and_functions_are_linearized_under_successive() {
    let r = compiler::check::check_source("funcs.descent", FUNCS);
    let m = r
        .program
        .unwrap_or_else(|| panic!("{:#?}", r.diagnostics))
        .missions
        .remove(0);
    let s =
        solve_successive(&m, &inputs(&m), &Default::default()).unwrap_or_else(|d| panic!("{d:#?}"));
    let details = s.successive().expect("successive details");
    assert_eq!(
        details.status,
        ScvxStatus::Converged,
        "{}",
        details.iteration_table()
    );
    assert!(
        (s.objective[0] - 50.0).abs() < 1e-6,
        "objective {}",
        s.objective[0]
    );
    for k in 0..s.nodes {
        let t = s.t[k];
        let rk = s.state("r", k).expect("r");
        let u = s.control("u", k).expect("u");
        let speed = u[0].hypot(u[1]);
        let v = lerp(&[(0.0, 3.0), (20.0, 2.0)], t);
        assert!(
            (speed - v).abs() < 1e-6,
            "node {k}: ‖u‖ {speed} vs V(t) {v}"
        );
        let away = (rk[0] + 15.0).hypot(rk[1] + 10.0);
        assert!(away >= 4.0 - 1e-6, "node {k}: {away} m from the centre");
        assert!(
            u[0].abs() <= 2.9 + 1e-6 && u[1].abs() <= 2.9 + 1e-6,
            "node {k}: {u:?}"
        );
        assert!(u[0].atan2(u[1]) <= 2.0 + 1e-6, "node {k}: heading");
    }
}
