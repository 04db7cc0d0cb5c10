//! One closed-loop run of the Fig. 7 geometry (Açıkmeşe & Ploen 2007; the thesis's loop,
//! refs/closed-loop.md): the compiler's Fig. 7 solution as the reference, 100 Hz RK4 truth,
//! 20 Hz PID, the thesis's error models drawn per run and per step. Point-mass truth (the
//! campaign's case) recorded at every update and with endpoints only, and the 6-DoF rigid
//! body with its attitude loop. The campaign target (issue 13): 500 runs with a guidance solve
//! each in ≤ 30 s on 2 cores, i.e. ≤ 120 ms per run per core for solve + simulate + write.

#[path = "../tests/common/models.rs"]
mod models;

use criterion::{criterion_group, criterion_main, Criterion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use runtime::propagate::Hold;
use runtime::sim::{
    self, aligned_attitude, Distribution, ErrorModel, ErrorSpec, ErrorTarget, Occurrence,
    Recording, Reference, ReferenceColumns, Simulation, TapeTruth, ThrustLimits, TruthLayout,
    TruthRoles,
};
use runtime::Trajectory;

const G: f64 = 3.7114;

fn setup() -> (Reference, ThrustLimits, ErrorModel, f64) {
    let tr: Trajectory =
        serde_json::from_str(include_str!("../tests/data/fig7_reference.json")).expect("fixture");
    let reference =
        Reference::from_trajectory(&tr, &ReferenceColumns::default(), [-G, 0.0, 0.0], Hold::Foh)
            .expect("reference");
    let cant = 27f64.to_radians().cos();
    let limits = ThrustLimits {
        min: 0.3 * 6.0 * 3100.0 * cant,
        max: 0.8 * 6.0 * 3100.0 * cant,
        pointing: None,
    };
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
    .expect("errors");
    (reference, limits, errors, 1.0 / (225.0 * 9.807 * cant))
}

fn bench(c: &mut Criterion) {
    let (reference, limits, errors, alpha) = setup();
    let point_mass = models::point_mass([-G, 0.0, 0.0], alpha);
    let mut group = c.benchmark_group("simulate_fig7_100hz_truth_20hz_control");
    for (name, recording) in [
        ("point_mass", Recording::Control),
        ("point_mass_endpoints", Recording::Endpoints),
    ] {
        group.bench_function(name, |b| {
            let mut seed = 0;
            b.iter(|| {
                seed += 1;
                let mut truth = TapeTruth::new(&point_mass, Vec::new()).expect("truth");
                let mut s = Simulation::new(
                    &mut truth,
                    TruthLayout::point_mass(0),
                    vec![1500.0, 0.0, 2000.0, -75.0, 0.0, 100.0, 1905.0],
                    reference.clone(),
                );
                s.settings.limits = limits;
                s.settings.recording = recording;
                s.errors = errors.clone();
                sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(seed)).expect("run")
            })
        });
    }
    let rigid = models::rigid_body(
        [-G, 0.0, 0.0],
        alpha,
        [2000.0, 1700.0, 1700.0],
        [-1.0, 0.0, 0.0],
    );
    let roles = TruthRoles {
        position: 1,
        velocity: 2,
        mass: Some(0),
        thrust: 0,
        attitude: Some(3),
        rate: Some(4),
        body_thrust: true,
    };
    let layout =
        TruthLayout::from_roles(rigid.states(), rigid.controls(), &roles, 0).expect("layout");
    let mut x0 = vec![1905.0, 1500.0, 0.0, 2000.0, -75.0, 0.0, 100.0];
    x0.extend(aligned_attitude(reference.sample(0.0).thrust, 0));
    x0.extend([0.0; 3]);
    group.bench_function("rigid_body", |b| {
        let mut seed = 0;
        b.iter(|| {
            seed += 1;
            let mut truth = TapeTruth::new(&rigid, Vec::new()).expect("truth");
            let mut s = Simulation::new(&mut truth, layout, x0.clone(), reference.clone());
            s.settings.limits = limits;
            s.settings.attitude.max_gimbal = Some(20f64.to_radians());
            s.errors = errors.clone();
            sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(seed)).expect("run")
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
