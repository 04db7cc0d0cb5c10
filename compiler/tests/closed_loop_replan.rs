//! Re-planning (`replan { every = … }`) flown end to end through the library: the guidance is
//! solved from a biased navigated initial state while the truth starts at the true one; the
//! re-planner re-solves from the (now correct) navigated state over the remaining horizon.

#[macro_use]
#[path = "common/fig7_grid.rs"]
mod fig7_grid;

use compiler::closed_loop::{self, FlyOptions, TruthStart};
use compiler::ir::{Grid, Tensor, TimeOfFlight};
use runtime::campaign::{Purpose, Stream};

/// Fig. 7 (Açıkmeşe & Ploen 2007) on a 2 s grid with its glide slope; two simulations that
/// differ only in re-planning.
const FILE: &str = concat!(
    fig7_on_a_2_s_grid!(),
    r#"
simulation Open {
    mission Fig7
    control pid { rate = 20 Hz }
}

simulation Replanned {
    mission Fig7
    control pid { rate = 20 Hz }
    replan { every = 10 s }
}
"#
);

fn inputs_biased(mission: &compiler::ir::Mission) -> Vec<compiler::ir::Tensor> {
    // The navigated initial position the guidance is solved from is off by [0, 40, −40] m.
    let mut inputs: Vec<compiler::ir::Tensor> =
        mission.inputs.iter().map(|i| i.value.clone()).collect();
    inputs[0].data[1] += 40.0;
    inputs[0].data[2] -= 40.0;
    inputs
}

/// Flies `simulation` of `file` from the true start [1500, 0, 2000] m with the guidance solved
/// from the biased one, perfect navigation after the start, seed 1.
fn flown(file: &str, simulation: &str) -> runtime::sim::SimResult {
    let program = compiler::check_source("replan.descent", file).expect("checks");
    let ir = &program.ir;
    let mission = ir.mission("Fig7").expect("Fig7");
    let inputs = inputs_biased(mission);
    let guidance = closed_loop::guidance(mission, &inputs).expect("guidance");
    let start = FlyOptions {
        start: TruthStart {
            position: Some([1500.0, 0.0, 2000.0]),
            ..TruthStart::default()
        },
        ..FlyOptions::default()
    };
    let mut rng = Stream::new(1, 0, Purpose::RUN);
    let sim = ir.simulation(simulation).expect("simulation");
    closed_loop::fly_with(mission, &inputs, sim, &guidance, &start, &mut rng).expect("flies")
}

/// Re-plans are due at 10, 20, … s while at least 10 s of the reference remain: about
/// floor(flight / every) of them (± 1 for where the last falls), one record each.
fn check_count(r: &runtime::sim::SimResult, every: f64) {
    let expected = (r.final_time / every).floor();
    let n = r.replans.attempts as f64;
    assert!(
        (n - expected).abs() <= 1.0,
        "{n} re-plans in {} s every {every} s",
        r.final_time
    );
    assert_eq!(r.replans.records.len(), r.replans.attempts);
    assert_eq!(
        r.replans.failures,
        r.replans.records.iter().filter(|x| !x.ok).count()
    );
}

/// A 100 kg fuel margin (dry mass 1405 kg): the re-plans are feasible. Without them the PID
/// tracks the biased reference, which was solved to end at the target from 56 m away from the
/// truth: the truth's offset is only partly tracked out under saturation (≈ 11 m miss). Each
/// re-plan starts from the true state, so the last one, 10 s from the ground, leaves only what
/// the controller's tracking error adds. The re-plans keep the guidance's 41 nodes (one fixed
/// structure, built once for the run), so the last 12 s are on a 0.3 s grid that holds the 4°
/// glide slope at every node: the truth, a little below the reference, touches the slope's
/// ground early, about 2 m short (the whole solve on the same grid: 1.9 m; on the 2 s grid of
/// a fresh structure per re-plan, 7 nodes: under a metre). The margins: ≥ 5 m open, ≤ 2.5 m
/// re-planned.
#[test]
fn replanning_from_a_biased_start_lands_closer() {
    let file = FILE.replace("dry_mass = 1505 kg", "dry_mass = 1405 kg");
    let open = flown(&file, "Open");
    let replanned = flown(&file, "Replanned");
    assert_eq!(open.replans.attempts, 0);
    assert!(open.landing.radial >= 5.0, "open loop: {:?}", open.landing);
    assert!(
        replanned.landing.radial <= 2.5,
        "re-planned: {:?}",
        replanned.landing
    );
    check_count(&replanned, 10.0);
    assert_eq!(replanned.replans.failures, 0, "{:?}", replanned.replans);
    assert!(replanned.replans.records.iter().all(|r| r.solve_ms > 0.0));
    // Seven re-plans through one structure (and one Clarabel setup).
    assert!(replanned.replans.attempts >= 5, "{:?}", replanned.replans);
    assert_eq!(replanned.replans.structure_builds, Some(1));
}

/// The fixed-structure planner's re-solves (values refilled into the structure the first one
/// built) against the whole solve path with a fresh structure each time, on the same grid
/// (`nodes = 41`) and tf: three initial states in turn, the first again last. Tolerances: final
/// mass 1e-6 relative and positions 1e-3 m (two interior-point solves of the same program to
/// Clarabel's 1e-8 feasibility; the reused solver keeps the first setup's equilibration).
#[test]
fn fixed_structure_replans_match_fresh_solves_with_one_build() {
    let file = FILE.replace("dry_mass = 1505 kg", "dry_mass = 1405 kg");
    let program = compiler::check_source("replan.descent", &file).expect("checks");
    let mission = program.ir.mission("Fig7").expect("Fig7");
    let nominal: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let moved = {
        let mut v = nominal.clone();
        for (x, d) in v[0].data.iter_mut().zip([30.0, 20.0, -40.0]) {
            *x += d;
        }
        for (x, d) in v[1].data.iter_mut().zip([1.0, -1.5, 2.0]) {
            *x += d;
        }
        v
    };
    let tf = 72.0;
    let nodes = 41;
    let mut planner =
        closed_loop::FixedStructure::new(mission, &nominal, nodes, tf).expect("lossless");
    let mut fresh_mission = mission.clone();
    fresh_mission.horizon.grid = Grid::Nodes(nodes);
    fresh_mission.horizon.time = TimeOfFlight::Fixed(tf);
    for inputs in [&nominal, &moved, &nominal] {
        let d = planner
            .solve(inputs, TimeOfFlight::Fixed(tf))
            .expect("re-plan");
        let fresh = compiler::solve_ir(&fresh_mission, inputs, &compiler::Options::default())
            .expect("whole solve");
        assert!(fresh.is_optimal());
        let tr = fresh.trajectory();
        assert_eq!(tr.t.len(), nodes);
        assert_eq!(d.t.len(), nodes);
        let m = &tr.column("m").expect("m").values;
        let (mf, mp) = (m[nodes - 1], d.m[nodes - 1]);
        assert!((mf - mp).abs() <= 1e-6 * mf, "final mass {mp} against {mf}");
        for (axis, s) in ["x", "y", "z"].iter().enumerate() {
            let r = &tr.column(&format!("r.{s}")).expect("r").values;
            for (k, (fresh_r, node)) in r.iter().zip(&d.r).enumerate() {
                assert!(
                    (fresh_r - node[axis]).abs() <= 1e-3,
                    "r.{s} at node {k}: {} against {fresh_r}",
                    node[axis]
                );
            }
        }
    }
    assert_eq!(planner.builds(), 1);
}

/// Fig. 7's own 400 kg budget: the tracking effort of the first 10 s leaves too little fuel
/// for any re-plan (each is infeasible), so every one fails, is counted, and the last
/// reference is kept: the flight is the open-loop flight, to the bit.
#[test]
fn failed_replans_keep_the_reference_and_are_counted() {
    let open = flown(FILE, "Open");
    let replanned = flown(FILE, "Replanned");
    check_count(&replanned, 10.0);
    assert!(replanned.replans.attempts > 0);
    assert_eq!(replanned.replans.failures, replanned.replans.attempts);
    assert!(replanned.replans.records.iter().all(|r| r
        .message
        .as_deref()
        .is_some_and(|m| m.contains("infeasible"))));
    assert_eq!(open.landing, replanned.landing);
    assert_eq!(open.fuel, replanned.fuel);
}
