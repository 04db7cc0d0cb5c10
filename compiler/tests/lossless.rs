//! Lossless guidance end to end, from the mission files in `missions/` against the published
//! and independent numbers of refs/cases.md.

use compiler::ir::{Mission, Tensor};
use compiler::lossless::SolveOptions;
use compiler::Solution;

mod common;
use common::{assert_honest_lossless, inputs, load, missions_dir, solve_lossless as solve};

fn run(file: &str, name: &str) -> Solution {
    let m = load(file, name);
    match solve(&m, &inputs(&m), &SolveOptions::default()) {
        Ok(s) => s,
        Err(f) => panic!("{name}: {:#?}", f.diagnostics()),
    }
}

fn fuel(s: &Solution) -> f64 {
    s.outputs
        .iter()
        .find(|o| o.0 == "fuel")
        .map(|o| o.1)
        .expect("fuel output")
}

fn with_inputs(m: &Mission, sets: &[(&str, Vec<f64>)]) -> Vec<Tensor> {
    let mut x = inputs(m);
    for (name, v) in sets {
        let i = m
            .inputs
            .iter()
            .position(|inp| inp.name == *name)
            .expect("input");
        x[i] = Tensor::vector(v.clone());
    }
    x
}

/// Fuel tolerance against the independent CVXPY + Clarabel numbers (refs/cases.md): 0.5 %.
/// Both solve the same discrete problem up to the sign of the trapezoid's Δt²/12 position term
/// (we use the exact −Δt²/12, the independent solution +Δt²/12; the two differ by ~0.015 % on
/// Fig. 7) and the solver tolerance; 0.5 % also covers the published figures, which were read
/// off a differently discretized solution.
const FUEL_TOL: f64 = 5e-3;
/// tf tolerance: the fuel is flat in tf near the optimum (Fig. 7: 78 s and 81 s differ by
/// ~0.1 %), so tf moves by a few seconds with the grid; 5 %.
const TF_TOL: f64 = 0.05;

/// Invariants every optimal lossless solution of a published case satisfies: optimal, and
/// honestly so (`common::assert_honest_lossless`), with tighter bounds than the status needs.
fn invariants(s: &Solution) {
    assert!(
        assert_honest_lossless(s),
        "{}: {:?} {:?}",
        s.mission,
        s.status,
        s.diagnostics
    );
    let c = &s.checks;
    let loose = &s.lossless().unwrap().loose_nodes;
    assert!(
        c.max_violation_relative < 1e-6,
        "{}: constraint violation {} (constraint {:?})",
        s.mission,
        c.max_violation_relative,
        c.worst_constraint
    );
    assert!(loose.is_empty(), "{}: {:?}", s.mission, loose);
    // RK4 of the model's own der equations under the piecewise-linear thrust, per interval.
    assert!(
        c.dynamics_relative < 1e-3,
        "{}: dynamics residual {}",
        s.mission,
        c.dynamics_relative
    );
}

fn close(s: &Solution, fuel_ref: f64, tf_ref: f64) {
    let f = fuel(s);
    assert!(
        (f - fuel_ref).abs() / fuel_ref < FUEL_TOL,
        "{}: fuel {f} vs {fuel_ref}",
        s.mission
    );
    assert!(
        (s.tf - tf_ref).abs() / tf_ref < TF_TOL,
        "{}: tf {} vs {tf_ref}",
        s.mission,
        s.tf
    );
}

#[test]
fn acikmese_ploen_fig5_fig6_fig7_with_and_without_vertical_thrust() {
    // (file, mission, independent fuel, independent tf) — refs/cases.md, dt = 1 s.
    for (file, name, fuel_ref, tf_ref) in [
        ("acikmese2007_fig5.descent", "Fig5", 388.03, 72.0),
        ("acikmese2007_fig5.descent", "Fig5Vertical", 389.34, 73.0),
        ("acikmese2007_fig6.descent", "Fig6", 390.54, 74.0),
        ("acikmese2007_fig6.descent", "Fig6Vertical", 391.81, 75.0),
        ("acikmese2007_fig7.descent", "Fig7", 398.22, 78.0),
        ("acikmese2007_fig7.descent", "Fig7Vertical", 399.55, 78.0),
        ("quickstart.descent", "Fig7", 398.22, 78.0),
    ] {
        let s = run(file, name);
        eprintln!("{}", s.summary());
        close(&s, fuel_ref, tf_ref);
        invariants(&s);
        assert_eq!(
            s.nodes,
            s.tf as usize + 1,
            "step = 1 s gives N = tf intervals"
        );
    }
}

/// The published numbers moved (missions/README.md): the tangent of ρ2 e^(−z) is now about the
/// bottom of the mass band (the dry mass when it is above A&P's ln(m_wet − α ρ2 t)) and then
/// re-centred on the solution, so less of the upper thrust bound is given up than with A&P's
/// fixed expansion. Checked against an independent bound: the outer approximation (the secant
/// of ρ2 e^(−z) over the band, a relaxation of the mission) at the same tf is below the
/// mission's optimum there, and the solution is a trajectory of the mission, so the optimum lies
/// between the two; the gap is at most 2.5e-4 of the fuel. The fuel is also no more than the
/// independent solution's with A&P's expansion (+0.05 % for its Δt²/12 sign).
#[test]
fn published_fuel_lies_between_the_outer_bound_and_the_independent_solution() {
    for (file, name, independent) in [
        ("acikmese2007_fig5.descent", "Fig5", 388.03),
        ("acikmese2007_fig6.descent", "Fig6", 390.54),
        ("acikmese2007_fig7.descent", "Fig7", 398.22),
        ("blackmore2010.descent", "MinimumLandingError", 398.90),
        ("carson2011.descent", "Unconstrained", 199.04),
        ("carson2011.descent", "Pointing90", 201.00),
    ] {
        let m = load(file, name);
        let o = SolveOptions::default();
        let s = solve(&m, &inputs(&m), &o).unwrap_or_else(|f| panic!("{:?}", f.diagnostics()));
        invariants(&s);
        let f = fuel(&s);
        let lower = s
            .lossless()
            .unwrap()
            .outer_objective
            .expect("the outer approximation solves");
        eprintln!(
            "{name}: outer {lower:.5} ≤ fuel {f:.5}, gap {:.2e}",
            (f - lower) / f
        );
        assert!(lower <= f * (1.0 + 1e-7), "{name}: outer {lower} above {f}");
        assert!((f - lower) / f < 2.5e-4, "{name}: gap {lower} .. {f}");
        assert!(
            f <= independent * (1.0 + 5e-4),
            "{name}: {f} vs {independent}"
        );
        assert!(
            s.lossless().unwrap().recentring.solves >= 1,
            "{name}: {:?}",
            s.lossless().unwrap().recentring
        );
    }
}

#[test]
fn fig7_vertical_thrust_is_vertical_at_touchdown() {
    let s = run("acikmese2007_fig7.descent", "Fig7Vertical");
    let t = s.lossless().unwrap().data.thrust.last().copied().unwrap();
    assert!(
        t[1].abs() < 1e-3 && t[2].abs() < 1e-3 && t[0] > 1000.0,
        "{t:?}"
    );
}

#[test]
fn fig10_vertical_descent_from_rest_is_inaccurate_at_its_loose_node() {
    // Fig. 10: r0 = 5 km altitude, v0 = 0, no pointing (independent: 70 s / 293.40 kg). A
    // one-dimensional descent: where the thrust flips from down to up the optimum wants less
    // than ρ1 at one node, which the relaxation allows (‖u‖ < σ). Not optimal: E0606, naming
    // the node and the violation; the trajectory is still reported.
    let s = run("acikmese2007_fig10.descent", "Fig10");
    close(&s, 293.40, 70.0);
    assert!(!assert_honest_lossless(&s));
    assert_eq!(s.status, runtime::ReportStatus::Inaccurate);
    let loose = s.lossless().unwrap().loose_nodes.clone();
    assert_eq!(loose.len(), 1, "{loose:?}");
    let d = &s.diagnostics[0];
    assert_eq!(d.code, "E0606");
    let report = s.report();
    assert_eq!(report.warnings[0].code, "E0606");
    assert_eq!(report.warnings[0].nodes, vec![loose[0] as u32]);
    // Independently: at that node ‖T‖ is far below ρ1, everywhere else the bounds hold.
    for k in 0..s.nodes {
        let t = s.lossless().unwrap().data.thrust[k];
        let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
        let slack = compiler::lossless::CONSTRAINT_TOLERANCE * 13258.2;
        let inside = (4971.8 - slack..=13258.2 + slack).contains(&n);
        assert_eq!(inside, k != loose[0], "node {k}: {n}");
    }
    let node = format!("({})", loose[0]);
    assert!(d.primary.message.contains(&node), "{d:?}");
}

#[test]
fn fig10_with_pointing_is_the_known_loose_case() {
    // refs/cases.md: a vertical descent from rest with a pointing constraint is not tight. The
    // relaxed optimum falls freely (u = 0) while σ burns fuel at ρ1: E0606 at those nodes.
    let s = run("acikmese2007_fig10.descent", "Fig10Pointing");
    assert!(!assert_honest_lossless(&s));
    assert!(
        s.lossless().unwrap().loose_nodes.len() > 5,
        "{:?}",
        s.lossless().unwrap().loose_nodes
    );
    let report = s.report();
    assert_eq!(report.status, runtime::ReportStatus::Inaccurate);
    assert_eq!(report.warnings[0].code, "E0606");
    let loose: Vec<u32> = s
        .lossless()
        .unwrap()
        .loose_nodes
        .iter()
        .map(|&k| k as u32)
        .collect();
    assert!(loose.iter().all(|k| report.warnings[0].nodes.contains(k)));
    // Pointing within 90°: the thrust never points down.
    assert!(s
        .lossless()
        .unwrap()
        .data
        .thrust
        .iter()
        .all(|t| t[0] >= -1e-6));
}

#[test]
fn blackmore_minimum_landing_error_then_minimum_fuel() {
    let s = run("blackmore2010.descent", "MinimumLandingError");
    eprintln!("{}", s.summary());
    assert_eq!(s.stages.len(), 2);
    // `--json` has `"stages"` for a lexicographic lossless solve too, each with its solves.
    let report = s.report();
    assert_eq!(report.stages.len(), 2);
    assert!(report.stages.iter().all(|st| st.iterations.outer >= 1));
    assert_eq!(
        report
            .stages
            .iter()
            .map(|st| st.iterations.outer)
            .sum::<u32>(),
        report.iterations.outer
    );
    // Target reachable: landing error ~0 (independent: 0).
    assert!(
        s.stages[0].objective < 1e-3,
        "landing error {}",
        s.stages[0].objective
    );
    close(&s, 398.90, 78.0);
    // Stage 2 never gives up stage 1's optimum beyond its tolerance (1e-3 relative, 1e-3 m floor).
    assert!(
        s.objective[0]
            <= s.stages[0].objective + 1e-3 * s.stages[0].objective.abs().max(1.0) + 1e-9
    );
    invariants(&s);
}

#[test]
fn carson_pointing_free_and_within_90_degrees() {
    for (name, fuel_ref, tf_ref) in [
        ("Unconstrained", 199.04, 44.0),
        ("Pointing90", 201.00, 46.0),
    ] {
        let s = run("carson2011.descent", name);
        eprintln!("{}", s.summary());
        close(&s, fuel_ref, tf_ref);
        invariants(&s);
        let vmax = s
            .lossless()
            .unwrap()
            .data
            .v
            .iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
            .fold(0.0, f64::max);
        assert!(vmax <= 90.0 * (1.0 + 1e-6));
        if name == "Pointing90" {
            assert!(
                s.lossless()
                    .unwrap()
                    .data
                    .thrust
                    .iter()
                    .all(|t| t[0] >= -1e-6),
                "thrust never points down"
            );
        }
    }
}

#[test]
fn fig7_tf_search_agrees_with_a_brute_force_scan() {
    let m = load("acikmese2007_fig7.descent", "Fig7");
    let x = inputs(&m);
    let s = solve(&m, &x, &SolveOptions::default()).expect("solves");
    // Coarse scan over the whole bracket, then every second around the best coarse point.
    let at = |tf: f64| {
        let mut fixed = m.clone();
        fixed.horizon.time = compiler::ir::TimeOfFlight::Fixed(tf);
        solve(&fixed, &x, &SolveOptions::default())
            .ok()
            .map(|r| fuel(&r))
    };
    let coarse: Vec<(f64, Option<f64>)> = (2..=15)
        .map(|k| (10.0 * k as f64, at(10.0 * k as f64)))
        .collect();
    let (tc, _) = coarse
        .iter()
        .filter_map(|(t, f)| f.map(|f| (*t, f)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a feasible coarse point");
    let fine: Vec<(f64, f64)> = ((tc as i64 - 10)..=(tc as i64 + 10))
        .filter_map(|t| at(t as f64).map(|f| (t as f64, f)))
        .collect();
    let (tb, fb) = fine
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert_eq!(s.tf, tb, "search {} vs scan {tb}", s.tf);
    assert!((fuel(&s) - fb).abs() < 1e-6 * fb);
}

#[test]
fn both_signs_of_the_trapezoid_term_reach_the_published_numbers() {
    use compiler::discretize::Scheme;
    let m = load("acikmese2007_fig7.descent", "Fig7");
    let mut fuels = Vec::new();
    for scheme in [
        Scheme::Trapezoid,
        Scheme::TrapezoidSign(1.0 / 12.0),
        Scheme::Foh,
    ] {
        let s = solve(
            &m,
            &inputs(&m),
            &SolveOptions {
                scheme: Some(scheme),
                ..Default::default()
            },
        )
        .expect("solves");
        close(&s, 398.22, 78.0);
        // Published (A&P 2007): 81 s / 399.5 kg, from a different discretization: 0.5 % too.
        assert!((fuel(&s) - 399.5).abs() / 399.5 < FUEL_TOL);
        fuels.push(fuel(&s));
    }
    // FOH is the same exact discretization as the trapezoid with −Δt²/12.
    assert!((fuels[0] - fuels[2]).abs() < 1e-6 * fuels[0]);
    // The +Δt²/12 variant is what the independent solution used: it matches it to 0.01 %.
    assert!((fuels[1] - 398.22).abs() / 398.22 < 1e-4, "{}", fuels[1]);
}

#[test]
fn nodes_grid_searches_tf_continuously() {
    let mut m = load("acikmese2007_fig7.descent", "Fig7");
    m.horizon.grid = compiler::ir::Grid::Nodes(60);
    let s = solve(&m, &inputs(&m), &SolveOptions::default()).expect("solves");
    assert_eq!(s.nodes, 60);
    close(&s, 398.22, 78.0);
    invariants(&s);
    // Continuous tf: the golden-section search visits tf values off any integer grid, and
    // with the node count fixed every one of them refills the one program and solver built.
    let details = s.lossless().expect("lossless details");
    let history = &details.searches[0].history;
    assert!(history.len() > 5, "{history:?}");
    let off_grid = history
        .iter()
        .filter(|(tf, _)| (tf - tf.round()).abs() > 1e-3)
        .count();
    assert!(off_grid >= history.len() - 2, "{history:?}");
    let mut tfs: Vec<f64> = history.iter().map(|h| h.0).collect();
    tfs.sort_by(f64::total_cmp);
    tfs.dedup();
    assert!(tfs.len() > 5, "distinct tf values: {tfs:?}");
    assert_eq!(details.rebuilds, 1, "one structure for one node count");
    assert!(details.solves as usize >= history.len());
}

#[test]
fn zoh_discretization_also_lands() {
    let mut m = load("acikmese2007_fig7.descent", "Fig7");
    m.horizon.method = Some(compiler::ir::Discretization::Zoh);
    let s = solve(&m, &inputs(&m), &SolveOptions::default()).expect("solves");
    // ZOH is a different (piecewise-constant thrust) problem: within 1 % of the trapezoid fuel.
    assert!((fuel(&s) - 398.22).abs() / 398.22 < 1e-2, "{}", fuel(&s));
    assert!(
        s.checks.max_violation_relative < 1e-6,
        "{:?} {}",
        s.checks.worst_constraint,
        s.checks.max_violation_relative
    );
}

/// A Fig. 7-like mission with `extra` in `subject to`, `model` as the model line.
fn text(model_items: &str, model: &str, extra: &str, final_mass: &str) -> String {
    format!(
        r#"
vehicle MSL {{
    wet_mass = 1905 kg
    dry_mass = {final_mass}
    thrust_min = 4971.8 N
    thrust_max = 13258.2 N
    alpha = 5.086e-4 s/m
}}
{model_items}
mission M {{
    frame up = x
    {model}
    input r0 = [1500, 0, 2000] m
    input v0 = [-75, 0, 100] m/s
    initial {{ r = r0   v = v0   m = MSL.wet_mass }}
    final   {{ r = [0, 0, 0] m   v = [0, 0, 0] m/s   m >= MSL.dry_mass }}
    minimize fuel
    subject to {{
        {extra}
    }}
    horizon {{
        step = 1 s
        time = search(20 s .. 150 s)
    }}
    convexify lossless
}}
"#
    )
}

const PM: &str = "model point_mass(g = [-3.7114, 0, 0] m/s^2, alpha = MSL.alpha)";
const BOUNDS: &str = "norm(T) in MSL.thrust_min .. MSL.thrust_max";

fn from_text(src: &str) -> (Mission, compiler::SourceMap) {
    let r = compiler::check::check_source("t.descent", src);
    let p = r
        .program
        .unwrap_or_else(|| panic!("checks: {:#?}", r.diagnostics));
    (
        p.missions.into_iter().next().expect("one mission"),
        r.sources,
    )
}

fn failure(src: &str) -> compiler::lossless::Failure {
    let (m, _) = from_text(src);
    match solve(&m, &inputs(&m), &SolveOptions::default()) {
        Ok(s) => panic!("expected a failure, solved: {}", s.summary()),
        Err(f) => f,
    }
}

fn span_text<'a>(src: &'a str, d: &dsl::Diagnostic) -> &'a str {
    &src[d.primary.span.range()]
}

#[test]
fn fuel_budget_out_of_reach_is_e0601_naming_the_final_mass() {
    // 300 kg of fuel where 398 kg are needed.
    let src = text(
        "",
        PM,
        &format!("{BOUNDS}\n glide_slope(r, 4 deg)"),
        "1605 kg",
    );
    let f = failure(&src);
    assert!(matches!(f, compiler::lossless::Failure::Infeasible { .. }));
    let d = &f.diagnostics()[0];
    assert_eq!(d.code, "E0601");
    let named: Vec<&str> = d.secondary.iter().map(|l| &src[l.span.range()]).collect();
    assert!(
        named.iter().any(|t| t.contains("m >= MSL.dry_mass")),
        "{named:?}"
    );
    assert!(d
        .help
        .as_deref()
        .is_some_and(|h| h.contains("norm(horizontal(final(r)))")));
    assert_eq!(
        f.report().map(|r| r.status),
        Some(runtime::ReportStatus::Infeasible)
    );
}

#[test]
fn a_lower_thrust_bound_alone_is_e0401_in_gnc_words() {
    let src = text("", PM, &format!("{BOUNDS}\n norm(T) >= 6000 N"), "1505 kg");
    let f = failure(&src);
    assert!(matches!(f, compiler::lossless::Failure::Input(_)));
    let d = &f.diagnostics()[0];
    assert_eq!(d.code, "E0401");
    assert_eq!(span_text(&src, d), "norm(T) >= 6000 N");
    assert!(d.message.contains("nonconvex lower bound"), "{}", d.message);
    assert!(d
        .help
        .as_deref()
        .is_some_and(|h| h.contains("norm(T) in a .. b")));
}

#[test]
fn missing_thrust_bounds_is_e0505() {
    let src = text("", PM, "glide_slope(r, 4 deg)", "1505 kg");
    let d = &failure(&src).diagnostics()[0];
    assert_eq!(d.code, "E0505");
    assert!(d
        .help
        .as_deref()
        .is_some_and(|h| h.contains("convexify successive")));
}

#[test]
fn drag_is_not_a_point_mass_e0504_on_the_der_equation() {
    let model = r#"
model draggy {
    param g: vec3[m/s^2]
    param alpha: scalar[s/m]
    param c: scalar[m^-1]
    state r: vec3[m]
    state v: vec3[m/s]
    state m: scalar[kg]
    control T: vec3[N]
    der r = v
    der v = T / m + g - c * norm(v) * v
    der m = -alpha * norm(T)
    output fuel = initial(m) - final(m)
}"#;
    let src = text(
        model,
        "model draggy(g = [-3.7114, 0, 0] m/s^2, alpha = MSL.alpha, c = 1e-5 m^-1)",
        BOUNDS,
        "1505 kg",
    );
    let d = &failure(&src).diagnostics()[0];
    assert_eq!(d.code, "E0504");
    assert!(
        span_text(&src, d).starts_with("der v"),
        "{}",
        span_text(&src, d)
    );
    assert!(d
        .help
        .as_deref()
        .is_some_and(|h| h.contains("convexify successive")));
}

#[test]
fn nonconvex_state_constraints_are_e0401_and_e0403() {
    // A keep-out ball: a convex expression bounded from below.
    let src = text(
        "",
        PM,
        &format!("{BOUNDS}\n norm(r - [800, 0, 1000] m) >= 100 m"),
        "1505 kg",
    );
    let d = &failure(&src).diagnostics()[0];
    assert_eq!(d.code, "E0401");
    assert_eq!(span_text(&src, d), "norm(r - [800, 0, 1000] m) >= 100 m");
    // A norm of a nonconvex expression.
    let src = text(
        "",
        PM,
        &format!("{BOUNDS}\n norm(v * altitude(r)) <= 1e6 m^2/s"),
        "1505 kg",
    );
    let d = &failure(&src).diagnostics()[0];
    assert_eq!(d.code, "E0403");
    assert!(
        !d.message.contains("ExprId") && !d.message.contains("Binary"),
        "{}",
        d.message
    );
}

#[test]
fn a_constant_term_on_the_thrust_is_e0505() {
    let src = text(
        "",
        PM,
        &format!("{BOUNDS}\n altitude(T) >= 1000 N"),
        "1505 kg",
    );
    let d = &failure(&src).diagnostics()[0];
    assert_eq!(d.code, "E0505");
    assert_eq!(span_text(&src, d), "altitude(T) >= 1000 N");
}

#[test]
fn cli_exit_codes_and_json() {
    let exe = env!("CARGO_BIN_EXE_descent");
    let dir = std::env::temp_dir().join(format!("descent-lossless-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ok = dir.join("ok.descent");
    std::fs::write(
        &ok,
        text(
            "",
            PM,
            &format!("{BOUNDS}\n glide_slope(r, 4 deg)"),
            "1505 kg",
        ),
    )
    .unwrap();
    let csv = dir.join("t.csv");
    let out = std::process::Command::new(exe)
        .args([
            "solve",
            ok.to_str().unwrap(),
            "--json",
            "--trajectory",
            csv.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(report["status"], "optimal");
    assert_eq!(report["method"], "lossless");
    let fuel = report["outputs"]["fuel"].as_f64().unwrap();
    assert!((fuel - 398.22).abs() / 398.22 < FUEL_TOL);
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(rows.starts_with("t,r.x,r.y,r.z,v.x,v.y,v.z,m,T.x,T.y,T.z"));
    assert_eq!(
        rows.lines().count(),
        1 + report["nodes"].as_u64().unwrap() as usize
    );
    // --set moves the start: still lands.
    let out = std::process::Command::new(exe)
        .args([
            "solve",
            ok.to_str().unwrap(),
            "--set",
            "r0=[1500, 500, 2000] m",
            "--json",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bad = dir.join("bad.descent");
    std::fs::write(
        &bad,
        text(
            "",
            PM,
            &format!("{BOUNDS}\n glide_slope(r, 4 deg)"),
            "1605 kg",
        ),
    )
    .unwrap();
    let out = std::process::Command::new(exe)
        .args(["solve", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("E0601"));
}

#[test]
fn solver_failure_is_e0603_with_the_best_iterate() {
    let src = text(
        "",
        PM,
        &format!("{BOUNDS}\n glide_slope(r, 4 deg)"),
        "1505 kg",
    )
    .replace(
        "convexify lossless",
        "convexify lossless\n    solver { max_iter = 3 }",
    );
    let f = failure(&src);
    assert!(matches!(f, compiler::lossless::Failure::Solver { .. }));
    let d = &f.diagnostics()[0];
    assert_eq!(d.code, "E0603");
    let report = f.report().expect("a report");
    assert_eq!(report.status, runtime::ReportStatus::MaxIterations);
    // The best iterate is kept: a final state is reported.
    assert!(report.final_state.get("m").is_some());
}

#[test]
fn cli_writes_plot_and_json_trajectory() {
    let exe = env!("CARGO_BIN_EXE_descent");
    let dir = std::env::temp_dir().join(format!("descent-lossless-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (svg, json) = (dir.join("f7.svg"), dir.join("f7.json"));
    let file = missions_dir().join("acikmese2007_fig7.descent");
    let out = std::process::Command::new(exe)
        .args(["solve", file.to_str().unwrap(), "--mission", "Fig7Vertical"])
        .args([
            "--plot",
            svg.to_str().unwrap(),
            "--trajectory",
            json.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Independent: 399.55 kg (refs/cases.md); the summary prints the fuel to 4 decimals.
    let summary = String::from_utf8_lossy(&out.stdout);
    let fuel: f64 = summary
        .lines()
        .find_map(|l| l.trim().strip_prefix("fuel = "))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("{summary}"));
    assert!((fuel - 399.55).abs() / 399.55 < FUEL_TOL, "{summary}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let tr: runtime::Trajectory =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(tr.nodes(), 79);
    assert!(tr.column("T.x").is_some() && tr.column("throttle").is_some());
}

#[test]
fn during_windows_in_seconds_hold_on_their_nodes_only() {
    // No glide slope (Fig. 5-like): a speed limit from 30 s on.
    let src = text(
        "",
        PM,
        &format!("{BOUNDS}\n during 30 s .. 200 s {{ norm(v) <= 60 m/s }}"),
        "1505 kg",
    );
    let (m, _) = from_text(&src);
    let s = solve(&m, &inputs(&m), &SolveOptions::default()).expect("solves");
    invariants(&s);
    let speed = |k: usize| {
        s.lossless().unwrap().data.v[k]
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
    };
    let inside: Vec<usize> = (0..s.nodes)
        .filter(|&k| s.lossless().unwrap().data.t[k] >= 30.0 - 1e-9)
        .collect();
    assert!(!inside.is_empty());
    assert!(inside.iter().all(|&k| speed(k) <= 60.0 * (1.0 + 1e-6)));
    // Before the window the vehicle is faster than the limit (the window matters).
    assert!(speed(0) > 60.0);
}

#[test]
fn inputs_are_values_not_structure() {
    // Moving the start through the `input`s (what `--set` and emitted solvers do).
    let m = load("acikmese2007_fig5.descent", "Fig5");
    let x = with_inputs(
        &m,
        &[
            ("r0", vec![1400.0, 150.0, 1900.0]),
            ("v0", vec![-70.0, 5.0, 95.0]),
        ],
    );
    let s = solve(&m, &x, &SolveOptions::default()).expect("solves");
    assert!(
        (s.lossless().unwrap().data.r[0][1] - 150.0).abs() < 1e-6
            && (s.lossless().unwrap().data.v[0][2] - 95.0).abs() < 1e-6
    );
    invariants(&s);
}

#[test]
fn obstacle_windows_hold_and_the_near_hill_binds() {
    // Two hill cones in `during` windows (fractions of tf) against the same mission without them.
    let hills = run("hill_avoidance.descent", "TwoHills");
    let flat = run("hill_avoidance.descent", "NoHills");
    invariants(&hills);
    invariants(&flat);
    // The hills cost fuel: the same approach without them is a relaxation.
    assert!(
        fuel(&hills) > fuel(&flat) + 0.5,
        "{} vs {}",
        fuel(&hills),
        fuel(&flat)
    );
    // The hill cones (10° above the horizontal from each top, missions/hill_avoidance.descent)
    // hold in their windows: the slack altitude(r − apex) − tan 10° · ‖horizontal(r − apex)‖
    // is never below zero (1 mm) at a node where the window holds. The near hill is active
    // (its slack reaches zero within 1 mm); the far one is not (its least slack is `far_slack`
    // metres: the approach clears it anyway and it costs nothing).
    let tan = 10f64.to_radians().tan();
    for (apex, end, far_slack) in [
        ([2000.0, 0.0, 450.0], 0.4, Some(173.7)),
        ([1000.0, 0.0, 300.0], 0.7, None),
    ] {
        let data = &hills.lossless().expect("lossless details").data;
        let slack: Vec<f64> = (0..hills.nodes)
            .filter(|&k| data.t[k] <= end * hills.tf + 1e-9)
            .map(|k| {
                let r = data.r[k];
                let d = [r[0] - apex[0], r[1] - apex[1], r[2] - apex[2]];
                d[2] - tan * (d[0] * d[0] + d[1] * d[1]).sqrt()
            })
            .collect();
        let least = slack.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(least > -1e-3, "hill {apex:?} violated: {least} m");
        match far_slack {
            None => assert!(least < 1e-3, "hill {apex:?} not active: {least} m"),
            // Regression guard (our own figure): the far hill's clearance.
            Some(slack) => assert!((least - slack).abs() < 1.0, "hill {apex:?}: {least} m"),
        }
    }
    // A terrain line over the first half, then a glide slope.
    let rim = run("mountain_rim.descent", "RimLanding");
    invariants(&rim);
}

/// The side view draws the glide slope (10°, apex at the target) the landing keeps, and the
/// trajectory is above its cone at every node: altitude ≥ tan 10° · distance from the apex.
#[test]
fn plot_shows_the_glide_slope_the_trajectory_keeps() {
    let s = run("hill_avoidance.descent", "TwoHills");
    let fig = s.plot_data().expect("a figure");
    let landing = fig
        .glide_slopes
        .iter()
        .find(|g| g.apex.iter().all(|a| a.abs() < 1e-6))
        .expect("the landing glide slope, apex at the target");
    assert!((landing.angle - 10f64.to_radians()).abs() < 1e-12);
    assert_eq!(
        fig.glide_slopes.len(),
        3,
        "two hill cones and the landing cone"
    );
    assert_eq!(fig.position.len(), s.nodes);
    for r in &fig.position {
        let d = [
            r[0] - landing.apex[0],
            r[1] - landing.apex[1],
            r[2] - landing.apex[2],
        ];
        let horizontal = (d[0] * d[0] + d[1] * d[1]).sqrt();
        assert!(
            d[2] + 1e-6 >= 10f64.to_radians().tan() * horizontal,
            "{r:?}"
        );
    }
}
