//! Successive convexification of lexicographic objectives (`minimize tf then minimize fuel`)
//! and of `integral(…)` in constraints, end to end.

use compiler::ir::Mission;
use compiler::successive::{Options, StageStart};
use compiler::Solution;
use runtime::ScvxStatus;

mod common;
use common::{inputs, solve_successive as solve};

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

fn run(m: &Mission, opts: &Options) -> Solution {
    match solve(m, &inputs(m), opts) {
        Ok(s) => s,
        Err(d) => panic!("{}: {d:#?}", m.name),
    }
}

/// Szmuk & Açıkmeşe 2018's 2-D case (missions/szmuk2018_6dof.descent, `Planar`) with an
/// objective and extra constraints spliced in.
fn planar(objective: &str, extra: &str) -> Mission {
    load_source(&planar_text(objective, extra), "Planar")
}

fn planar_text(objective: &str, extra: &str) -> String {
    format!(
        "units nondimensional
mission Planar {{
    frame up = x
    model rigid_body(g = [-1, 0, 0], alpha = 0.01, J = 0.01 * diag(1, 1, 1), r_T = [-0.01, 0, 0])
    input r0 = [4, 4, 0]
    input v0 = [-1, -4, 0]
    initial {{ m = 2   r = r0   v = v0   w = [0, 0, 0] }}
    final   {{ m >= 1   r = [0, 0, 0]   v = [-0.1, 0, 0]   q = [1, 0, 0, 0]   w = [0, 0, 0] }}
    {objective}
    subject to {{
        norm(T) in 0.3 .. 5
        gimbal(T, 20 deg)
        tilt(q, 90 deg)
        glide_slope(r, 20 deg)
        norm(w) <= 60 deg
        final(T).yz = [0, 0]
        {extra}
    }}
    horizon {{
        nodes = 50
        time = free(guess = 2)
    }}
    convexify successive {{ iterations = 60 }}
}}
"
    )
}

/// `minimize tf then minimize fuel` on the 2-D case: stage 1 is the minimum-time solution
/// (tf = 2.8871, final mass 1.8661, refs/cases.md), stage 2 keeps tf within 1e-3 · tf of it
/// and does not use more fuel than the minimum-time solution (solved on its own here), from
/// either start of stage 2 (from the initial reference 0.4 % less).
#[test]
fn planar_minimum_time_then_fuel() {
    let single = run(&planar("minimize tf", ""), &Options::default());
    assert_eq!(single.successive().unwrap().status, ScvxStatus::Converged);
    let fuel_min_time = single.output("fuel").expect("fuel");
    assert!(
        (fuel_min_time - (2.0 - 1.8661)).abs() < 2e-4,
        "{fuel_min_time}"
    );
    let m = planar("minimize tf\n    then minimize fuel", "");
    for start in [StageStart::Initial, StageStart::Previous] {
        let opts = Options {
            stage_start: start,
            ..Options::default()
        };
        let s = run(&m, &opts);
        eprintln!("{start:?}\n{}", s.summary());
        eprintln!("{}", s.successive().unwrap().iteration_table());
        assert_eq!(s.stages.len(), 2);
        assert_eq!(
            s.successive().unwrap().runs[0].status,
            ScvxStatus::Converged
        );
        if start == StageStart::Initial {
            assert_eq!(
                s.successive().unwrap().status,
                ScvxStatus::Converged,
                "{}",
                s.successive().unwrap().iteration_table()
            );
        } else {
            // From the converged minimum-time reference the ratio test rejects stage 2's
            // steps until the trust weight is at its cap (module docs of `successive`; today
            // the iteration limit): the best iterate is kept, the worst status reported, with
            // a W0602 naming the stage.
            assert_eq!(
                s.successive().unwrap().status,
                s.successive().unwrap().runs[1].status
            );
            assert_eq!(
                s.diagnostics
                    .iter()
                    .any(|w| w.message.contains("of stage 2")),
                s.successive().unwrap().status != ScvxStatus::Converged
            );
        }
        let tf1 = s.stages[0].objective;
        assert!(
            (tf1 - single.tf).abs() < 1e-6,
            "stage-1 tf {tf1} vs {}",
            single.tf
        );
        let tol = 1e-3 * tf1.max(1.0);
        assert_eq!(s.stages[0].bound, Some(tf1 + tol));
        assert!(s.tf <= tf1 + tol * (1.0 + 1e-6), "tf {} vs {tf1}", s.tf);
        assert!((s.objective[0] - s.tf).abs() < 1e-12);
        let fuel = s.output("fuel").expect("fuel");
        assert!(
            fuel <= fuel_min_time + 1e-7,
            "fuel {fuel} vs {fuel_min_time}"
        );
        assert!((s.objective[1] - fuel).abs() < 1e-12);
        assert!(s.checks.max_violation < 1e-6, "{:?}", s.checks);
        // The flat-objective stop leaves a scaled defect ≤ 1e-5 (measured 3.6e-6).
        assert!(s.checks.final_state_error < 1e-5, "{:?}", s.checks);
        let r = s.report();
        assert_eq!(r.objective.len(), 2);
        assert_eq!(r.stages.len(), 2);
        assert_eq!(
            r.iterations.outer,
            r.stages.iter().map(|st| st.iterations.outer).sum::<u32>()
        );
        assert!(s
            .successive()
            .unwrap()
            .iteration_table()
            .contains("stage 2:"));
        if start == StageStart::Initial {
            // With 0.1 % more time the throttle comes off the bound: 0.4 % less fuel.
            assert!(
                fuel < fuel_min_time - 3e-4,
                "fuel {fuel} vs {fuel_min_time}"
            );
        }
    }
}

/// Blackmore, Açıkmeşe & Scharf 2010 (missions/blackmore2010.descent): minimum landing error
/// then minimum fuel, solved by lossless convexification (tf search), then by successive
/// convexification at the lossless tf with the same lexicographic objective: both stages agree
/// within 0.5 % (the landing error is zero in both: the target is reachable).
#[test]
fn blackmore_lexicographic_successive_matches_lossless() {
    let m = common::load("blackmore2010.descent", "MinimumLandingError");
    let (tf_lossless, fuel_lossless, sm) = common::lossless_reference(&m);
    let s = run(&sm, &Options::default());
    eprintln!("{}", s.summary());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    eprintln!("lossless tf {tf_lossless} fuel {fuel_lossless}");
    assert_eq!(s.stages.len(), 2);
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    // Stage 1: the landing error, kept within 1e-3 · max(error, 1 m) in stage 2.
    assert!(s.objective[0] <= 1e-3 * (1.0 + 1e-6), "{:?}", s.objective);
    let fuel = s.output("fuel").expect("fuel");
    assert!(
        (fuel - fuel_lossless).abs() <= 0.001 * fuel_lossless,
        "successive {fuel} vs lossless {fuel_lossless}"
    );
    assert!((s.objective[1] - fuel).abs() < 1e-9);
    assert!(s.checks.max_violation < 1e-3, "{:?}", s.checks);
}

/// `∫ ‖T‖ dt` on the returned nodes by the trapezoid rule, computed here from the trajectory.
fn thrust_integral(s: &Solution) -> f64 {
    let norm = |k: usize| {
        let t = s.control("T", k).expect("control T");
        t.iter().map(|c| c * c).sum::<f64>().sqrt()
    };
    (0..s.nodes - 1)
        .map(|k| 0.5 * (s.t[k + 1] - s.t[k]) * (norm(k) + norm(k + 1)))
        .sum()
}

/// The 2-D case (free final time) with a thrust-impulse budget below what the minimum-time
/// solution uses (∫‖T‖ dt = 13.39, i.e. fuel / α): the budget binds, holds on the returned
/// trajectory (evaluated here), and the landing takes longer. Free time: the dilated sum is
/// linearized in σ about each reference. Written as a sum of two weighted integrals, with a
/// component of a vector integral as well.
#[test]
fn planar_impulse_budget_binds() {
    let free = run(&planar("minimize tf", ""), &Options::default());
    let impulse_free = thrust_integral(&free);
    assert!((impulse_free - 13.39).abs() < 0.02, "{impulse_free}");
    let budget = 13.2;
    let m = planar(
        "minimize tf",
        &format!(
            "0.5 * integral(norm(T)) + integral(norm(T)) / 2 <= {budget}
        integral(T).z = 0"
        ),
    );
    let s = run(&m, &Options::default());
    eprintln!("{}", s.summary());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    let impulse = thrust_integral(&s);
    assert!(
        impulse <= budget * (1.0 + 1e-6),
        "∫‖T‖ = {impulse} > {budget}"
    );
    assert!(impulse >= budget * (1.0 - 1e-3), "not binding: {impulse}");
    assert!(s.tf > free.tf + 1e-3, "tf {} vs {}", s.tf, free.tf);
    // `integral(T).z = 0`: a component of an integral, an equality (linearized in σ).
    let tz: f64 = (0..s.nodes - 1)
        .map(|k| {
            let z = |j: usize| s.control("T", j).expect("T")[2];
            0.5 * (s.t[k + 1] - s.t[k]) * (z(k) + z(k + 1))
        })
        .sum();
    assert!(tz.abs() < 1e-6, "∫T.z = {tz}");
    // The fuel is α ∫‖T‖ under the FOH-held thrust: close to α times the trapezoid sum.
    let fuel = s.output("fuel").expect("fuel");
    assert!((fuel - 0.01 * impulse).abs() < 1e-3 * fuel, "fuel {fuel}");
    assert!(s.checks.max_violation < 1e-6, "{:?}", s.checks);
    // The loop ends at a flat step confirmed by a probe at the base trust weight (iteration
    // 29 of 30): its true defect is within the flat tolerance (1e-5, scaled ℓ1), and the
    // open-loop final state within 1.2e-6 (relative); the step test, which ended it before
    // the probe (at a stiffer trust weight), left 1e-6.
    assert!(s.checks.final_state_error < 1e-5, "{:?}", s.checks);
}

/// A nonconvex integral constraint (a lower bound on a norm's integral: linearized, with a
/// buffer) on the 2-D case: at least 13.6 of thrust impulse where the minimum-time solution
/// uses 13.39. It binds and holds on the returned trajectory.
#[test]
fn planar_impulse_lower_bound_binds() {
    let bound = 13.6;
    let m = planar("minimize tf", &format!("integral(norm(T)) >= {bound}"));
    let s = run(&m, &Options::default());
    eprintln!("{}", s.summary());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    let impulse = thrust_integral(&s);
    assert!(
        impulse >= bound * (1.0 - 1e-6),
        "∫‖T‖ = {impulse} < {bound}"
    );
    assert!(impulse <= bound * (1.0 + 1e-3), "not binding: {impulse}");
    assert!(s.checks.max_violation < 1e-6, "{:?}", s.checks);
}

/// Blackmore et al. 2010 at a fixed 78 s with a thrust-impulse budget too small to reach the
/// target (395 kg of propellant where the target needs 398.8 kg): the landing error becomes
/// positive and the budget binds. Lossless convexification takes no integral constraint, but
/// the same budget is `final(m) >= wet − 395 kg` there (fuel = α ∫‖T‖): both methods agree on
/// the landing error within 1.5 % (1 m).
#[test]
fn impulse_budget_matches_lossless_mass_budget() {
    let mission = |budget: &str, convexify: &str| {
        format!(
            "import \"lib/mars.descent\"
mission Budget {{
    frame up = x
    model point_mass(g = -Mars.surface_gravity * up, alpha = MSL.alpha)
    input r0 = [1500, 500, 2000] m
    input v0 = [-75, 0, 100] m/s
    initial {{ r = r0   v = v0   m = MSL.wet_mass }}
    final   {{ altitude(r) = 0 m   v = [0, 0, 0] m/s   m >= MSL.dry_mass }}
    minimize norm(horizontal(final(r)))
    subject to {{
        norm(T) in 4972 N .. 13260 N
        glide_slope(r, 4 deg)
        {budget}
    }}
    horizon {{ step = 1 s   time = 78 s }}
    convexify {convexify}
}}
"
        )
    };
    let load = |text: &str| common::load_inline("budget-inline.descent", text, "Budget");
    let lossless_m = load(&mission("final(m) >= MSL.wet_mass - 395 kg", "lossless"));
    let lossless = common::solve_lossless(
        &lossless_m,
        &inputs(&lossless_m),
        &compiler::lossless::SolveOptions::default(),
    )
    .unwrap_or_else(|f| panic!("lossless: {:#?}", f.diagnostics()));
    let m = load(&mission(
        "integral(norm(T)) <= 395 kg / MSL.alpha",
        "successive",
    ));
    let s = run(&m, &Options::default());
    eprintln!("{}", s.summary());
    eprintln!("lossless {:?}", lossless.objective);
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    let alpha = 1.0 / (225.0 * 9.807 * (27.0f64).to_radians().cos());
    let budget = 395.0 / alpha;
    let impulse = thrust_integral(&s);
    assert!(
        impulse <= budget * (1.0 + 1e-6),
        "∫‖T‖ = {impulse} > {budget}"
    );
    assert!(impulse >= budget * (1.0 - 1e-3), "not binding: {impulse}");
    let (e_succ, e_loss) = (s.objective[0], lossless.objective[0]);
    assert!(
        e_loss > 10.0,
        "the budget should keep the target out of reach: {e_loss}"
    );
    // 108.80 m against 109.85 m: the lossless thrust bounds in z = ln m are conservative
    // Taylor expansions (Açıkmeşe & Ploen 2007) and the discretizations differ (trapezoid
    // against FOH); 1 m of ~1,580 m of initial offset.
    assert!(
        (e_succ - e_loss).abs() <= 0.015 * e_loss,
        "landing error successive {e_succ} vs lossless {e_loss}"
    );
}

/// `descent solve --json --verbose` on the lexicographic 2-D case: exit 0, one JSON object
/// with both stages' objectives and a `stages` entry per stage whose iterations add up, and
/// the iteration table on stderr with a heading per stage.
#[test]
fn cli_reports_every_stage() {
    let dir = std::env::temp_dir().join(format!("descent-stages-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let path = dir.join("planar.descent");
    std::fs::write(
        &path,
        planar_text("minimize tf\n    then minimize fuel", ""),
    )
    .expect("write");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_descent"))
        .args([
            "solve",
            path.to_str().expect("utf-8"),
            "--json",
            "--verbose",
        ])
        .env("NO_COLOR", "1")
        .output()
        .expect("run descent");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON object");
    assert_eq!(v["method"], "successive");
    assert_eq!(v["status"], "optimal");
    let objective = v["objective"].as_array().expect("objective");
    assert_eq!(objective.len(), 2);
    let stages = v["stages"].as_array().expect("stages");
    assert_eq!(stages.len(), 2);
    let outer: u64 = stages
        .iter()
        .map(|s| s["iterations"]["outer"].as_u64().expect("outer"))
        .sum();
    assert_eq!(v["iterations"]["outer"].as_u64(), Some(outer));
    let tf1 = stages[0]["objective"].as_f64().expect("stage-1 objective");
    let tf = v["tf"].as_f64().expect("tf");
    assert!(tf <= tf1 * (1.0 + 1e-3) + 1e-9, "tf {tf} vs {tf1}");
    assert!(
        stderr.contains("stage 1:") && stderr.contains("stage 2:"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Açıkmeşe & Ploen 2007 Fig. 7 (missions/acikmeşe2007_fig7.descent) as `minimize
/// integral(norm(T))` under free final time: the dilated integral's σ-derivative is in the
/// subproblem's objective, so the loop finds the time of flight itself: 77.97 s against the
/// lossless tf search's 78 s, and α ∫‖T‖ dt within 0.1 % of its minimum fuel (0.02 %; without
/// the σ term 80.15 s and 0.46 %, and the docs/language.md `Divert` example ran to its 100 s
/// bound: the subproblem saw no cost in flying longer).
#[test]
fn fig7_free_time_integral_objective_matches_lossless() {
    let m = common::load("acikmese2007_fig7.descent", "Fig7");
    let lossless = common::solve_lossless(
        &m,
        &inputs(&m),
        &compiler::lossless::SolveOptions::default(),
    )
    .unwrap_or_else(|f| panic!("lossless: {:#?}", f.diagnostics()));
    let fuel_lossless = lossless.objective[0];
    let text = std::fs::read_to_string(common::missions_dir().join("acikmese2007_fig7.descent"))
        .expect("read Fig. 7");
    let text = text
        .replacen("minimize fuel", "minimize integral(norm(T))", 1)
        .replacen(
            "step = 1 s\n        time = search(20 s .. 150 s)",
            "nodes = 60\n        time = free(guess = 60 s, 20 s .. 150 s)",
            1,
        )
        .replacen(
            "convexify lossless",
            "convexify successive { iterations = 60 }",
            1,
        );
    let sm = common::load_inline("fig7-free.descent", &text, "Fig7");
    assert!(matches!(
        sm.horizon.time,
        compiler::ir::TimeOfFlight::Free { .. }
    ));
    let s = run(&sm, &Options::default());
    eprintln!("{}", s.summary());
    eprintln!("{}", s.successive().unwrap().iteration_table());
    eprintln!("lossless tf {} fuel {fuel_lossless}", lossless.tf);
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    let alpha = 1.0 / (225.0 * 9.807 * (27.0f64).to_radians().cos());
    let fuel = alpha * thrust_integral(&s);
    assert!(
        (fuel - fuel_lossless).abs() <= 0.005 * fuel_lossless,
        "successive α∫‖T‖ = {fuel} vs lossless {fuel_lossless}"
    );
    assert!(
        (s.tf - lossless.tf).abs() < 1.0,
        "tf {} vs {}",
        s.tf,
        lossless.tf
    );
}

/// A `maximize` stage first (the sign of its bound): Blackmore's vehicle at a fixed 78 s,
/// `maximize final(m) then minimize norm(horizontal(final(r)))`. Stage 2 keeps the final mass
/// at least its maximum − 1e-3 · m (1.6 kg), solved by both methods: stage 1's final mass
/// within 0.5 % (1571.81 kg against 1570.26 kg), stage 2 keeps it above that bound and its
/// landing error is within 1 % of the lossless one. Stage 1 (minimum fuel with the landing
/// point free) takes our SCvx 49 iterations: the limit is raised to 100.
#[test]
fn maximize_stage_then_landing_error_matches_lossless() {
    let text = |convexify: &str| {
        format!(
            "import \"lib/mars.descent\"
mission MaxMass {{
    frame up = x
    model point_mass(g = -Mars.surface_gravity * up, alpha = MSL.alpha)
    input r0 = [1500, 500, 2000] m
    input v0 = [-75, 0, 100] m/s
    initial {{ r = r0   v = v0   m = MSL.wet_mass }}
    final   {{ altitude(r) = 0 m   v = [0, 0, 0] m/s   m >= MSL.dry_mass }}
    maximize final(m)
    then minimize norm(horizontal(final(r)))
    subject to {{
        norm(T) in 4972 N .. 13260 N
        glide_slope(r, 4 deg)
    }}
    horizon {{ step = 1 s   time = 78 s }}
    convexify {convexify}
}}
"
        )
    };
    let load = |text: String| common::load_inline("maxmass-inline.descent", &text, "MaxMass");
    let lm = load(text("lossless"));
    let lossless = common::solve_lossless(
        &lm,
        &inputs(&lm),
        &compiler::lossless::SolveOptions::default(),
    )
    .unwrap_or_else(|f| panic!("lossless: {:#?}", f.diagnostics()));
    let m = load(text("successive { iterations = 100 }"));
    let s = run(&m, &Options::default());
    eprintln!("{}", s.summary());
    eprintln!("lossless {:?}", lossless.objective);
    assert_eq!(
        s.successive().unwrap().status,
        ScvxStatus::Converged,
        "{}",
        s.successive().unwrap().iteration_table()
    );
    let m1 = s.stages[0].objective;
    let bound = s.stages[0].bound.expect("bound");
    assert!(
        (bound - (m1 - 1e-3 * m1)).abs() < 1e-9,
        "bound {bound} for {m1}"
    );
    let mf = s.objective[0];
    assert!(
        mf >= bound - 1e-6,
        "final mass {mf} below the bound {bound}"
    );
    assert!(
        (m1 - lossless.objective[0]).abs() <= 0.005 * lossless.objective[0],
        "stage 1: {m1} vs lossless {}",
        lossless.objective[0]
    );
    // 4561.4 m against 4541.4 m: the discretizations differ (FOH against the lossless
    // trapezoid with conservative thrust bounds in z = ln m).
    let (e, e_loss) = (s.objective[1], lossless.objective[1]);
    assert!(
        (e - e_loss).abs() <= 0.01 * e_loss,
        "stage 2: landing error {e} vs lossless {e_loss}"
    );
}
