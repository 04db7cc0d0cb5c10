//! Statuses that mean what they say under lossless convexification (issue 8, items 1 and 2):
//! hostile missions from `tests/data/lossless/`, through the library and the CLI.
//!
//! - `infeasible` only from an outer approximation whose certificate is checked;
//! - a restriction that is empty is re-centred, not reported as infeasibility;
//! - `optimal` only when the mission's constraints and dynamics hold at the nodes (E0606 else);
//! - `convexify auto` falls back to successive convexification when lossless gives no answer.

use std::path::{Path, PathBuf};

use compiler::ir::{Mission, TimeOfFlight};
use compiler::lossless::lower::LowerBound;
use compiler::lossless::{Failure, SolveOptions};
use compiler::Solution;
use runtime::ReportStatus;

mod common;
use common::{
    assert_honest_lossless, assert_honest_successive, inputs, solve_lossless as solve,
    solve_successive,
};

fn data(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/lossless")
        .join(file)
}

fn mission(file: &str, name: &str) -> Mission {
    let r = compiler::check::check(&data(file), &compiler::DiskLoader);
    r.program
        .unwrap_or_else(|| panic!("{file} checks: {:#?}", r.diagnostics))
        .missions
        .into_iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("mission {name}"))
}

fn fuel_of(s: &Solution) -> f64 {
    s.outputs.iter().find(|o| o.0 == "fuel").expect("fuel").1
}

fn lossless(m: &Mission, opts: &SolveOptions) -> Result<Solution, Failure> {
    solve(m, &inputs(m), opts)
}

/// `descent solve FILE --mission NAME --json`: exit code and the JSON report.
fn cli(file: &str, name: &str) -> (i32, serde_json::Value, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_descent"))
        .args([
            "solve",
            data(file).to_str().expect("path"),
            "--mission",
            name,
        ])
        .arg("--json")
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let json = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{name}: one JSON object ({e}): {stderr}"));
    (out.status.code().expect("exit code"), json, stderr)
}

/// Successive convexification of `m` at tf (an independent method: FOH of the nonlinear
/// model in the physical variables).
fn successive_at(m: &Mission, tf: f64) -> compiler::Solution {
    let mut sm = m.clone();
    sm.horizon.time = TimeOfFlight::Fixed(tf);
    sm.convexify = compiler::ir::Convexify::Successive(Default::default());
    solve_successive(&sm, &inputs(&sm), &Default::default()).expect("sets up")
}

/// Issue 8, item 1: A&P's expansion point z0(t) = ln(m_wet − α ρ2 t) is 405 kg at 60 s, far
/// below the 1505 kg dry mass, and its tangent upper bound is negative for every mass the
/// lander can have: E0601 before. The restriction now starts at the bottom of the mass band and
/// the tangent is re-centred; successive convexification (FOH, physical variables) flies it for
/// the same fuel.
#[test]
fn the_false_infeasible_lander_flies_for_the_successive_fuel() {
    let m = mission("false_infeasible.descent", "FalseInfeasible");
    let s =
        lossless(&m, &SolveOptions::default()).unwrap_or_else(|f| panic!("{:#?}", f.diagnostics()));
    assert!(assert_honest_lossless(&s), "{}", s.summary());
    let successive = successive_at(&m, 60.0);
    assert!(assert_honest_successive(
        &successive,
        common::SUCCESSIVE_NODE_TOLERANCE
    ));
    let (f, g) = (fuel_of(&s), successive.output("fuel").expect("fuel"));
    eprintln!(
        "lossless {f} kg, successive {g} kg, outer {:?}",
        s.lossless().unwrap().outer_objective
    );
    // The two discretizations differ (trapezoid in u = T/m vs FOH in T): 1e-4 of the fuel.
    assert!((f - g).abs() < 1e-4 * g, "lossless {f} vs successive {g}");
    // And the outer approximation at 60 s bounds the mission's optimum from below.
    let lower = s.lossless().unwrap().outer_objective.expect("outer solves");
    assert!(
        lower <= f * (1.0 + 1e-7) && (f - lower) / f < 1e-3,
        "{lower} .. {f}"
    );
    // The CLI, lossless and auto: exit 0, optimal, the same fuel.
    for name in ["FalseInfeasible", "FalseInfeasibleAuto"] {
        let (code, json, stderr) = cli("false_infeasible.descent", name);
        assert_eq!(code, 0, "{name}: {stderr}");
        assert_eq!(json["status"], "optimal");
        assert_eq!(json["method"], "lossless");
        let fuel = json["outputs"]["fuel"].as_f64().expect("fuel");
        assert!((fuel - g).abs() < 1e-4 * g, "{name}: {fuel}");
    }
}

/// The same lander with a divert and a tf search, and a search that starts far from the
/// answer: every tf the search tries has an answer or a proof.
#[test]
fn the_false_infeasible_lander_searches_tf() {
    let m = mission("false_infeasible.descent", "FalseInfeasibleSearch");
    let s =
        lossless(&m, &SolveOptions::default()).unwrap_or_else(|f| panic!("{:#?}", f.diagnostics()));
    assert!(assert_honest_lossless(&s), "{}", s.summary());
    // The fuel falls with tf until the shortest landing: the search ends at its lower end, and
    // a fixed tf a few seconds later costs more.
    let mut later = m.clone();
    later.horizon.time = TimeOfFlight::Fixed(s.tf + 5.0);
    let l = lossless(&later, &SolveOptions::default()).expect("solves");
    assert!(assert_honest_lossless(&l));
    assert!(
        fuel_of(&l) > fuel_of(&s),
        "{} vs {}",
        fuel_of(&l),
        fuel_of(&s)
    );
}

/// `infeasible` only with a proof: stopping from 75 m/s over 1500 m in 10 s is impossible,
/// shown here in closed form. With any acceleration of magnitude at most a = ρ2/m_dry (the
/// mass never falls below m_dry) on top of gravity, the farthest the lander can go down while
/// ending at rest is to speed up at a + g for t1 and brake at a − g for the rest:
/// v(t1) = v0 + (a + g) t1 = (a − g)(tf − t1).
#[test]
fn a_landing_that_is_too_short_is_proven_infeasible() {
    let (v0, g, a, tf, h) = (75.0, 3.7114, 50_000.0 / 1505.0, 10.0, 1500.0);
    let t1 = ((a - g) * tf - v0) / (2.0 * a);
    let peak = v0 + (a + g) * t1;
    let farthest = 0.5 * (v0 + peak) * t1 + 0.5 * peak * (tf - t1);
    assert!(farthest < h, "{farthest}");
    let m = mission("false_infeasible.descent", "TooShort");
    let f = lossless(&m, &SolveOptions::default()).expect_err("no solution");
    assert!(matches!(f, Failure::Infeasible { .. }));
    let d = &f.diagnostics()[0];
    assert_eq!(d.code, "E0601");
    assert!(
        d.notes.iter().any(|n| n.contains("outer approximation")),
        "{d:?}"
    );
    assert_eq!(f.report().map(|r| r.status), Some(ReportStatus::Infeasible));
    let (code, json, _) = cli("false_infeasible.descent", "TooShort");
    assert_eq!(code, 2);
    assert_eq!(json["status"], "infeasible");
}

/// No proof, no `infeasible`: Fig. 7's lander at 78 s with a fuel budget just above the outer
/// approximation's minimum fuel (1 % of the way from it to the fuel lossless finds, both
/// measured here). The relaxation has a solution, so nothing proves the budget impossible; the
/// restriction, even re-centred on the relaxed mass profile, has none: E0605, exit 3, status
/// `failed` — never E0601.
#[test]
fn a_budget_between_the_bounds_is_inconclusive_not_infeasible() {
    let mut m = common::load("acikmese2007_fig7.descent", "Fig7");
    m.horizon.time = TimeOfFlight::Fixed(78.0);
    let opts = SolveOptions::default();
    let s = lossless(&m, &opts).expect("solves");
    let (upper, lower) = (
        fuel_of(&s),
        s.lossless().unwrap().outer_objective.expect("outer"),
    );
    assert!(upper - lower > 1e-3, "{lower} .. {upper}");
    let budget = lower + 0.01 * (upper - lower);
    // `final { m >= MSL.dry_mass }`: replace the dry mass by m_wet − budget.
    let dry = m
        .constraints
        .iter()
        .find_map(|c| match c.expr {
            compiler::ir::ConstraintExpr::Compare { rhs, .. }
                if c.at == compiler::ir::At::Final
                    && m.exprs.as_const(rhs).is_some_and(|t| t.data == [1505.0]) =>
            {
                Some(rhs)
            }
            _ => None,
        })
        .expect("the final mass bound");
    let mut tight = m.clone();
    let dim = tight.exprs.get(dry).dim;
    let new = tight
        .exprs
        .constant(compiler::ir::Tensor::scalar(1905.0 - budget), dim);
    for c in &mut tight.constraints {
        if let compiler::ir::ConstraintExpr::Compare { rhs, .. } = &mut c.expr {
            if *rhs == dry {
                *rhs = new;
            }
        }
    }
    let f = lossless(&tight, &SolveOptions::default()).expect_err("no solution");
    assert!(
        matches!(f, Failure::Inconclusive { .. }),
        "{:#?}",
        f.diagnostics()
    );
    assert_eq!(f.diagnostics()[0].code, "E0605", "{:#?}", f.diagnostics());
    assert_eq!(f.report().map(|r| r.status), Some(ReportStatus::Failed));
    let Failure::Inconclusive { relaxed, tf, .. } = &f else {
        panic!("{f:?}")
    };
    assert_eq!(*tf, 78.0);
    assert!(relaxed.is_some(), "the relaxed solution is kept");
    // Under `convexify auto` the answer comes from successive convexification instead.
    tight.convexify = compiler::ir::Convexify::Auto;
    let outcome = lossless(&tight, &SolveOptions::default());
    let fb = compiler::successive::fallback(&tight, &outcome).expect("falls back");
    assert!(fb.reason.contains("E0605"), "{}", fb.reason);
    assert!(fb.reference.is_some());
    assert_eq!(fb.mission.horizon.time, TimeOfFlight::Fixed(78.0));
}

/// Issue 8, item 2: objectives that do not make the relaxation tight. Before: W0601 and exit 0
/// `optimal` while ‖T‖ fell below its minimum or the mass did not follow ‖T‖ (NoFinalMassBound,
/// MaximizeFuelMsl; the first two were the false E0601 of item 1). Now: E0606, exit 3,
/// `inaccurate`, with the nodes and the size of the violation — and the violation is there when
/// measured here from the trajectory.
#[test]
fn loose_objectives_are_inaccurate_with_the_nodes_and_the_violation() {
    for name in [
        "MinimizeZero",
        "MaximizeFuel",
        "NoFinalMassBound",
        "MaximizeFuelMsl",
    ] {
        let m = mission("loose.descent", name);
        let s = lossless(&m, &SolveOptions::default())
            .unwrap_or_else(|f| panic!("{name}: {:#?}", f.diagnostics()));
        eprintln!("{}", s.summary());
        assert!(!assert_honest_lossless(&s), "{name}");
        assert_eq!(s.status, ReportStatus::Inaccurate, "{name}");
        let d = &s.diagnostics[0];
        assert_eq!(d.code, "E0606", "{name}");
        assert!(d.message.contains("node(s)"), "{}", d.message);
        // Independently: some node has ‖T‖ < ρ1, or ‖u‖ below σ (the mass burns σ's fuel),
        // beyond the stated tolerances (1e-5 of the constraint's magnitude, ρ2; 1e-4 of σ).
        let p = s.lossless().unwrap().params;
        let bad: Vec<usize> = (0..s.nodes)
            .filter(|&k| {
                let n = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                n(s.lossless().unwrap().data.thrust[k])
                    < p.rho1 - compiler::lossless::CONSTRAINT_TOLERANCE * p.rho2
                    || n(s.lossless().unwrap().data.u[k])
                        < s.lossless().unwrap().data.sigma[k]
                            * (1.0 - compiler::lossless::TIGHTNESS_TOLERANCE)
            })
            .collect();
        assert!(!bad.is_empty(), "{name}");
        let report = s.report();
        let listed: Vec<usize> = report.warnings[0]
            .nodes
            .iter()
            .map(|&k| k as usize)
            .collect();
        assert!(
            bad.iter().all(|k| listed.contains(k)),
            "{name}: {bad:?} vs {listed:?}"
        );
        let (code, json, stderr) = cli("loose.descent", name);
        assert_eq!(code, 3, "{name}: {stderr}");
        assert_eq!(json["status"], "inaccurate", "{name}");
        assert_eq!(json["warnings"][0]["code"], "E0606", "{name}");
        assert!(stderr.contains("error[E0606]"), "{stderr}");
    }
}

/// Under `convexify auto` the loose solution is the initial reference of successive
/// convexification, which enforces the thrust bounds at the nodes: exit 0 `optimal` by the
/// successive method, W0603 with the reason.
#[test]
fn auto_recovers_a_loose_solution_by_successive_convexification() {
    let m = mission("loose.descent", "MaximizeFuelAuto");
    let outcome = lossless(&m, &SolveOptions::default());
    let relaxed = outcome.as_ref().expect("a relaxed solution");
    assert_eq!(relaxed.status, ReportStatus::Inaccurate);
    let fb = compiler::successive::fallback(&m, &outcome).expect("falls back");
    assert!(fb.reason.contains("E0606"), "{}", fb.reason);
    let reference = fb.reference.as_ref().expect("from the relaxed solution");
    // The reference is the relaxed trajectory: its first node is the initial state.
    assert_eq!(reference.tf, relaxed.tf);
    let r0 = [0.0, 0.0, 1500.0];
    assert!(
        (0..3).all(|i| (reference.x[i] - r0[i]).abs() < 1e-6),
        "{:?}",
        &reference.x[..3]
    );
    let s = compiler::successive::solve_fallback(&fb, &inputs(&m), &Default::default())
        .expect("sets up");
    assert_eq!(s.diagnostics[0].code, "W0603");
    assert!(
        assert_honest_successive(&s, common::SUCCESSIVE_NODE_TOLERANCE),
        "{}",
        s.summary()
    );
    // Every thrust within its bounds at the nodes, measured here.
    for k in 0..s.nodes {
        let t = s.control("T", k).expect("T");
        let n = t.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!(
            (4000.0 - 1e-3..=50_000.0 + 1e-3).contains(&n),
            "node {k}: {n}"
        );
    }
    let (code, json, stderr) = cli("loose.descent", "MaximizeFuelAuto");
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(json["status"], "optimal");
    assert_eq!(json["method"], "successive");
    assert_eq!(json["warnings"][0]["code"], "W0603");
    // An explicit `convexify lossless` never falls back.
    let explicit = mission("loose.descent", "MaximizeFuel");
    let outcome = lossless(&explicit, &SolveOptions::default());
    assert!(compiler::successive::fallback(&explicit, &outcome).is_none());
}

/// The lower thrust bound's form is chosen per mission from the band the Taylor form would
/// cover: the published cases keep the second-order cone; a long coast at the minimum thrust
/// with the mass at the top of a wide band gets the exact exponential cone, and there the
/// Taylor restriction costs fuel that the exponential cone does not.
#[test]
fn the_lower_bound_form_is_chosen_where_it_pays() {
    let fig7 = common::load("acikmese2007_fig7.descent", "Fig7");
    let s = lossless(&fig7, &SolveOptions::default()).expect("solves");
    assert_eq!(s.lossless().unwrap().lower_bound, LowerBound::Taylor);
    assert!(s.lossless().unwrap().taylor_excess <= compiler::lossless::TAYLOR_TOLERANCE);
    let m = mission("false_infeasible.descent", "LongCoast");
    let exact = lossless(&m, &SolveOptions::default()).expect("solves");
    assert_eq!(
        exact.lossless().unwrap().lower_bound,
        LowerBound::Exponential
    );
    assert!(
        exact.lossless().unwrap().taylor_excess > 0.05,
        "{}",
        exact.lossless().unwrap().taylor_excess
    );
    assert!(assert_honest_lossless(&exact), "{}", exact.summary());
    let taylor = lossless(
        &m,
        &SolveOptions {
            lower_bound: Some(LowerBound::Taylor),
            ..Default::default()
        },
    )
    .expect("solves");
    assert!(assert_honest_lossless(&taylor), "{}", taylor.summary());
    eprintln!(
        "LongCoast: exponential {} kg at {} s, Taylor {} kg at {} s",
        fuel_of(&exact),
        exact.tf,
        fuel_of(&taylor),
        taylor.tf
    );
    assert!(fuel_of(&exact) < fuel_of(&taylor) * (1.0 - 2e-3));
}

/// A relaxation whose certificate fails the independent check at the solver's default settings
/// (Clarabel's `AlmostPrimalInfeasible` at reduced accuracy) is solved once more under the
/// retry's settings, and a certificate that passes proves the tf infeasible. The quickstart at
/// draw 18 of the equivalence harness's seed (r0 −12 %/−20 %, v0 −11 %/+3 %): every tf of the
/// search is infeasible, and tf = 83 s was `no solution` (E0605, no proof) before the retry.
#[test]
fn an_unproven_certificate_is_retried_under_the_robust_settings() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_descent"))
        .current_dir(&root)
        .args([
            "solve",
            "missions/quickstart.descent",
            "--set",
            "r0=[1762.0584708932824, 0.0, 1203.2721994348115] m",
            "--set",
            "v0=[88.53903581891107, 0.0, -77.61934193517578] m/s",
            "--json",
        ])
        .output()
        .expect("runs");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(json["status"], "infeasible", "{json}");
    assert_eq!(out.status.code(), Some(2));
    let codes: Vec<&str> = json["diagnostics"]
        .as_array()
        .expect("diagnostics")
        .iter()
        .filter_map(|d| d["code"].as_str())
        .collect();
    assert!(codes.contains(&"E0601"), "{codes:?}");
}
