//! The lossless driver (`runtime::lossless::drive`) on a hand-written mission, without the
//! compiler: what an emitted crate runs. Açıkmeşe & Ploen (2007) Fig. 7 with `time = search(20 s
//! .. 150 s)` on a `step = 1 s` grid, checked against the independent solution of
//! ../shared/refs/cases.md (398.22 kg at 78 s), and its failure paths.

#[path = "support/fig7_lossless.rs"]
mod fig7_lossless;

use fig7_lossless::*;
use runtime::lossless::drive::{self, DriveError, DriveSettings, Time};
use runtime::lossless::rows::{LowerBound, Options};
use runtime::lossless::step::{Grid, Scheme};
use runtime::lossless::{Engine, MissionFill};

fn search(lo: f64, hi: f64) -> DriveSettings {
    DriveSettings::new(Time::Search { lo, hi }, Grid::Step(1.0))
}

#[test]
fn fig7_tf_search_meets_the_independent_tf_and_fuel() {
    let mission = Fig7::new();
    let out = drive::solve(&mission, &search(20.0, 150.0)).expect("solves");
    let fuel = M_WET - out.data.m.last().copied().unwrap_or(f64::NAN);

    // refs/cases.md: independent 78 s / 398.22 kg at dt = 1 s; the fuel is flat in tf near
    // the optimum (78 s and 81 s differ by 0.1 %), so tf loosely (±3 s) and the fuel to 0.2 kg
    // (the trapezoid's −Δt²/12 term and the solvers' tolerances move it by about 0.1 kg).
    assert!((out.tf - 78.0).abs() <= 3.0, "tf {} s", out.tf);
    assert!((fuel - 398.22).abs() < 0.2, "fuel {fuel} kg");
    // The stage objective is the mission's own fuel on the trajectory.
    assert_eq!(out.stages.len(), 1);
    assert!((out.stages[0].value - fuel).abs() < 1e-9 * fuel);
    assert_eq!(out.stages[0].tf, out.tf);
    assert_eq!(out.nodes, out.tf.round() as usize + 1);
    // The outer approximation (a relaxation) bounds the fuel from below.
    let outer = out.outer_objective.expect("outer solved");
    assert!(outer <= fuel + 1e-6, "outer {outer} vs {fuel}");
    assert!(out.recentring.settled, "{:?}", out.recentring);
    assert!(out.run.status.has_solution());
    // Fig. 7's Taylor restriction is small at the longest tf tried (docs/performance.md).
    assert_eq!(out.lower_bound, LowerBound::Taylor);
    assert!(out.taylor_excess <= drive::TAYLOR_TOLERANCE);
    let tried = out.stages[0].history.len() as u32;
    assert!(tried >= 3, "{:?}", out.stages[0].history);
    // The search tried several tf, each a solve or more; a structure per node count visited
    // (the engine keeps them), so at most one per tf tried.
    assert!(out.counters.solves >= tried && out.counters.rebuilds <= tried + 1);
    // Regression guard (a self-value, not a reference): `descent solve` of
    // missions/acikmese2007_fig7.descent, which runs this same driver, gives 398.1276583909805 kg
    // at 78 s.
    assert!(
        (fuel - 398.1276583909805).abs() < 1e-6 * 398.0 && out.tf == 78.0,
        "regression guard: {fuel} kg at {} s",
        out.tf
    );

    // The inversion m = e^z, T = u·m, and the mission's own constraints at the nodes.
    let tan = GLIDE_SLOPE_DEG.to_radians().tan();
    let d = &out.data;
    for k in 0..out.nodes {
        let thrust = d.thrust[k].iter().map(|t| t * t).sum::<f64>().sqrt();
        let u = d.u[k].iter().map(|u| u * u).sum::<f64>().sqrt();
        assert!((thrust - u * d.m[k]).abs() <= 1e-9 * thrust.max(1.0), "{k}");
        assert!(
            thrust >= rho1() * (1.0 - 1e-4) && thrust <= rho2() * (1.0 + 1e-4),
            "{k}: thrust {thrust} N"
        );
        let (h, dist) = (d.r[k][0], d.r[k][1].hypot(d.r[k][2]));
        assert!(h >= tan * dist - 1e-4, "{k}: glide slope {h} m at {dist} m");
        assert!((M_DRY * (1.0 - 1e-9)..=M_WET * (1.0 + 1e-9)).contains(&d.m[k]));
    }
    assert_eq!(d.t.last().copied(), Some(out.tf));
    for i in 0..3 {
        assert!((d.r[0][i] - R0[i]).abs() < 1e-5 && (d.v[0][i] - V0[i]).abs() < 1e-5);
        assert!(d.r[out.nodes - 1][i].abs() < 1e-5 && d.v[out.nodes - 1][i].abs() < 1e-5);
    }
}

#[test]
fn a_bracket_too_short_to_land_is_proven_infeasible_not_a_panic() {
    // Thesis Eq. 5.41: t_min = (m_wet − m_dry)‖v0‖/ρ2 ≈ 3.8 s is no help here, but the glide
    // slope and ρ2 make any descent from 2.5 km in 20–30 s impossible: every tf's relaxation
    // has a checked infeasibility certificate.
    let mission = Fig7::new();
    match drive::solve(&mission, &search(20.0, 30.0)) {
        Err(DriveError::NoSolution(n)) => {
            assert!(
                n.proven_infeasible(),
                "{}",
                DriveError::NoSolution(n.clone())
            );
            assert_eq!(n.stage, 0);
            assert!(!n.history.is_empty());
            assert!(n
                .history
                .iter()
                .all(|(tf, v)| v.is_none() && (20.0..=30.0).contains(tf)));
            let (tf, run) = n.infeasible.as_ref().expect("a proof");
            assert!((20.0..=30.0).contains(tf));
            assert!(run.status.is_infeasible(), "{:?}", run.status);
            assert!(
                run.program.is_some(),
                "the program is kept for the certificate"
            );
        }
        Err(e) => panic!("expected NoSolution, got {e}"),
        Ok(o) => panic!("expected NoSolution, solved at {} s", o.tf),
    }
}

#[test]
fn a_reversed_or_non_finite_bracket_is_a_typed_error() {
    let mission = Fig7::new();
    for (lo, hi) in [(150.0, 20.0), (20.0, f64::INFINITY), (f64::NAN, 150.0)] {
        match drive::solve(&mission, &search(lo, hi)) {
            Err(DriveError::BadBracket(m)) => assert!(m.contains("bracket"), "{m}"),
            Err(e) => panic!("expected BadBracket for {lo}..{hi}, got {e}"),
            Ok(o) => panic!("expected BadBracket for {lo}..{hi}, solved at {} s", o.tf),
        }
    }
}

#[test]
fn a_kept_engine_refills_one_structure_across_inputs() {
    let settings = DriveSettings::new(Time::Fixed(78.0), Grid::Step(1.0));
    let options = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };
    let mut engine = Engine::new(
        MissionFill::new(Fig7::new(), Grid::Step(1.0), options),
        settings.solver.clone(),
        0.0,
    );
    let first = drive::solve_in(&mut engine, &settings).expect("solves");
    assert_eq!(first.counters.rebuilds, 1);
    // New inputs: 100 m less downrange (less fuel: the 400 kg budget holds), then back.
    engine.fill.mission.r0 = [1500.0, 0.0, 1900.0];
    let moved = drive::solve_in(&mut engine, &settings).expect("solves");
    assert_eq!(
        moved.counters.rebuilds, 0,
        "values only: the same structure"
    );
    assert!((moved.data.r[0][2] - 1900.0).abs() < 1e-5);
    assert!(moved.stages[0].value < first.stages[0].value);
    engine.fill.mission.r0 = R0;
    let back = drive::solve_in(&mut engine, &settings).expect("solves");
    assert_eq!(back.counters.rebuilds, 0);
    // The refilled program is the one a fresh engine builds, and the kept solver is
    // re-equilibrated on it: the answer is a fresh solve's, bit for bit.
    let fresh = drive::solve(&Fig7::new(), &settings).expect("solves");
    assert_eq!(
        back.stages[0].value.to_bits(),
        fresh.stages[0].value.to_bits()
    );
    assert_eq!(back.tf, fresh.tf);
    assert_eq!(back.data.r, fresh.data.r);
    assert_eq!(back.data.v, fresh.data.v);
    assert_eq!(back.data.m, fresh.data.m);
    assert_eq!(back.data.thrust, fresh.data.thrust);
    assert!(back.run.status.has_solution());
}

#[test]
fn an_engine_keeping_every_node_count_of_a_search_builds_nothing_at_a_re_solve() {
    let settings = search(20.0, 150.0);
    let options = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };
    let engine = |keep: usize| {
        let mut e = Engine::new(
            MissionFill::new(Fig7::new(), Grid::Step(1.0), options),
            settings.solver.clone(),
            0.0,
        );
        e.keep_structures(keep);
        e
    };
    // One structure kept: every change of node count rebuilds.
    let mut one = engine(1);
    let first_one = drive::solve_in(&mut one, &settings).expect("solves");
    let again_one = drive::solve_in(&mut one, &settings).expect("solves");
    assert!(again_one.counters.rebuilds > 1, "{:?}", again_one.counters);
    assert_eq!(one.kept_structures(), 1);

    // KEPT_STRUCTURES (the default: `descent solve` and emitted crates): the first solve builds one per node count
    // it visits and keeps them all (so going back to the optimum's node count at the end
    // builds nothing: one build fewer than with one kept); the re-solve visits the same ones
    // and builds none.
    let mut many = engine(runtime::lossless::KEPT_STRUCTURES);
    let first = drive::solve_in(&mut many, &settings).expect("solves");
    assert!(first.counters.rebuilds < first_one.counters.rebuilds);
    assert_eq!(many.kept_structures(), first.counters.rebuilds as usize);
    let again = drive::solve_in(&mut many, &settings).expect("solves");
    assert_eq!(again.counters.rebuilds, 0, "{:?}", again.counters);
    assert_eq!(again.tf, first.tf);
    // Same inputs on kept, re-equilibrated solvers: the first answer bit for bit, for either
    // number kept — a re-solve answers as the first solve on a new engine did.
    for (a, b) in [(&again, &first), (&again_one, &first_one)] {
        assert_eq!(a.stages[0].value.to_bits(), b.stages[0].value.to_bits());
        assert_eq!(a.data.thrust, b.data.thrust);
        assert_eq!(a.data.m, b.data.m);
    }
    // Between the two numbers kept, the answers agree to the solver's tolerance only: with one
    // kept, the return to the optimum's node count at the end of the search is a new solver;
    // with every one kept it is a refill under the equilibration of that node count's first
    // fill in the solve.
    let (a, b) = (first.stages[0].value, first_one.stages[0].value);
    assert!((a - b).abs() <= 1e-7 * b.abs(), "{a} vs {b}");

    // Fewer kept than visited: the least recently used are dropped, the count stays bounded.
    let mut three = engine(3);
    drive::solve_in(&mut three, &settings).expect("solves");
    assert_eq!(three.kept_structures(), 3);
    let again_three = drive::solve_in(&mut three, &settings).expect("solves");
    assert!(again_three.counters.rebuilds <= first_one.counters.rebuilds);
    assert_eq!(three.kept_structures(), 3);
    assert_eq!(again_three.tf, first.tf);
}
