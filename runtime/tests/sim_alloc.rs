//! The closed loop allocates nothing per truth step or controller update: a run twice as long
//! (twice the RK4 steps and PID updates of the Fig. 7 point mass with the thesis's per-step
//! errors) makes the same number of heap allocations, counted by a global allocator on this
//! thread. Recording only the endpoints, so the flown trajectory does not grow either.

#![cfg(feature = "closed-loop")]

mod common;
#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use common::models;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use runtime::propagate::Hold;
use runtime::sim::{
    self, Distribution, ErrorModel, ErrorSpec, ErrorTarget, Occurrence, Recording, Reference,
    Simulation, TapeTruth, ThrustLimits, TruthLayout,
};

const G_MARS: f64 = 3.7114;

/// Heap allocations of one `simulate` call flying the Fig. 7 reference until `end` seconds.
fn allocations_until(end: f64) -> u64 {
    let deg = std::f64::consts::PI / 180.0;
    let alpha = 1.0 / (225.0 * 9.807 * (27.0 * deg).cos());
    let c = 6.0 * 3100.0 * (27.0 * deg).cos();
    let tape = models::point_mass([-G_MARS, 0.0, 0.0], alpha);
    let mut truth = TapeTruth::new(&tape, Vec::new()).unwrap();
    let trajectory: runtime::Trajectory =
        serde_json::from_str(include_str!("data/fig7_reference.json")).unwrap();
    let reference = Reference::from_trajectory(
        &trajectory,
        &sim::ReferenceColumns::default(),
        [-G_MARS, 0.0, 0.0],
        Hold::Foh,
    )
    .unwrap();
    let n = |mean, sd| Distribution::Normal { mean, sd };
    let errors = ErrorModel::new(vec![
        ErrorSpec::each(ErrorTarget::ThrustScale, n(1.05, 0.01), Occurrence::PerRun),
        ErrorSpec::each(
            ErrorTarget::ThrustNoise,
            n(100.0, 25.0),
            Occurrence::PerStep,
        ),
        ErrorSpec::each(ErrorTarget::NavPosition, n(0.0, 1.0), Occurrence::PerStep),
        ErrorSpec::each(ErrorTarget::NavVelocity, n(0.0, 0.5), Occurrence::PerStep),
        ErrorSpec::each(ErrorTarget::NavMass, n(0.0, 0.5), Occurrence::PerStep),
    ])
    .unwrap();
    let mut x0 = vec![1500.0, 0.0, 2000.0, -75.0, 0.0, 100.0];
    x0.push(1905.0);
    let mut s = Simulation::new(&mut truth, TruthLayout::point_mass(0), x0, reference);
    s.settings.limits = ThrustLimits {
        min: 0.3 * c,
        max: 0.8 * c,
        pointing: None,
    };
    s.settings.recording = Recording::Endpoints;
    s.settings.end = Some(end);
    s.errors = errors;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (r, allocations) = counting_alloc::counted(|| sim::simulate(s, &mut rng).unwrap());
    assert!(
        (r.final_time - end).abs() < 1e-6,
        "flew to {}",
        r.final_time
    );
    allocations
}

#[test]
fn no_allocation_per_step() {
    // 2 000 and 4 000 RK4 steps at 100 Hz, 400 and 800 PID updates at 20 Hz.
    let short = allocations_until(20.0);
    let long = allocations_until(40.0);
    assert!(short > 0, "the counter counts");
    assert_eq!(
        long, short,
        "allocations: {short} over 20 s, {long} over 40 s"
    );
}
