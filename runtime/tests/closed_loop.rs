//! The closed loop (`runtime::sim`) against independent numbers: closed forms of the truth
//! integration, the linear analysis of the sampled loop, and the thesis's single run
//! (Açıkmeşe & Ploen 2007 Fig. 7 geometry; refs/closed-loop.md).
//!
//! `tests/data/fig7_reference.json` is the compiler's Fig. 7 solution (`descent solve
//! missions/acikmese2007_fig7.descent --mission Fig7 --trajectory fig7_reference.json`: 78 s,
//! 79 nodes, 398.17 kg), flown here as the reference.

#![cfg(feature = "closed-loop")]

mod common;

use common::models;
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use runtime::propagate::Hold;
use runtime::sim::{
    self, aligned_attitude, Distribution, EndReason, ErrorModel, ErrorSpec, ErrorTarget, FnMargins,
    FnTruth, Occurrence, PidGains, PidSettings, PlanError, Recording, Reference, ReferenceColumns,
    ReplanRequest, ReplanSettings, SimError, SimResult, Simulation, TapeMargins, TapeTruth,
    ThrustFrame, ThrustLimits, TiltSource, TruthLayout, TruthModel, TruthRoles,
};
use runtime::tape::TapeBuilder;
use runtime::Trajectory;

// ---------------------------------------------------------------------------------------------
// Fig. 7 (missions/lib/mars.descent: MSL; frame up = x)

const G_MARS: f64 = 3.7114;
const DEG: f64 = std::f64::consts::PI / 180.0;

fn alpha() -> f64 {
    1.0 / (225.0 * 9.807 * (27.0 * DEG).cos())
}

fn rho() -> (f64, f64) {
    let c = 6.0 * 3100.0 * (27.0 * DEG).cos();
    (0.3 * c, 0.8 * c)
}

fn fig7_trajectory() -> Trajectory {
    serde_json::from_str(include_str!("data/fig7_reference.json")).unwrap()
}

fn fig7_reference() -> Reference {
    Reference::from_trajectory(
        &fig7_trajectory(),
        &ReferenceColumns::default(),
        [-G_MARS, 0.0, 0.0],
        Hold::Foh,
    )
    .unwrap()
}

fn fig7_limits() -> ThrustLimits {
    let (min, max) = rho();
    ThrustLimits {
        min,
        max,
        pointing: None,
    }
}

/// The thesis's error models (refs/closed-loop.md): thrust bounds × N(1.05, 0.01) per run,
/// ‖T‖ + N(100 N, 25 N) per step, navigation N(0, 1 m), N(0, 0.5 m/s), N(0, 0.5 kg) per step.
fn thesis_errors() -> ErrorModel {
    let n = |mean, sd| Distribution::Normal { mean, sd };
    ErrorModel::new(vec![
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
    .unwrap()
}

const R0: [f64; 3] = [1500.0, 0.0, 2000.0];
const V0: [f64; 3] = [-75.0, 0.0, 100.0];
const M0: f64 = 1905.0;

fn fly_fig7_point_mass(errors: ErrorModel, seed: u64, recording: Recording) -> SimResult {
    let tape = models::point_mass([-G_MARS, 0.0, 0.0], alpha());
    let mut truth = TapeTruth::new(&tape, Vec::new()).unwrap();
    let mut x0 = R0.to_vec();
    x0.extend(V0);
    x0.push(M0);
    let mut s = Simulation::new(&mut truth, TruthLayout::point_mass(0), x0, fig7_reference());
    s.settings.limits = fig7_limits();
    s.settings.recording = recording;
    s.errors = errors;
    sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap()
}

fn col<'t>(tr: &'t Trajectory, name: &str) -> &'t [f64] {
    &tr.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .values
}

// ---------------------------------------------------------------------------------------------
// A double integrator r̈ = T/m + g with m = 1 (no mass state: the controller uses the
// reference's mass, 1) under a constant-acceleration reference: the tracking error obeys the
// sampled linear loop of `PidGains::placed` exactly.

const G_MOON: [f64; 3] = [0.0, 0.0, -1.62];
const U_REF: [f64; 3] = [0.1, -0.05, 1.82];

fn double_integrator() -> impl TruthModel {
    FnTruth::new(&[("r", 3), ("v", 3)], &[("T", 3)], |_t, x, u, dx| {
        for i in 0..3 {
            dx[i] = x[3 + i];
            dx[3 + i] = u[i] + G_MOON[i];
        }
    })
}

fn double_integrator_layout() -> TruthLayout {
    TruthLayout {
        mass: None,
        ..TruthLayout::point_mass(2)
    }
}

/// r_ref(t) = r0 + v0 t + (g + u) t²/2 on [0, tf], two nodes (exact for a constant u).
fn constant_reference(tf: f64) -> Reference {
    let (r0, v0) = ([0.0, 0.0, 1.0e4], [2.0, -1.0, 0.0]);
    let at = |t: f64| {
        let r = [0, 1, 2].map(|i| r0[i] + v0[i] * t + (G_MOON[i] + U_REF[i]) * t * t / 2.0);
        let v = [0, 1, 2].map(|i| v0[i] + (G_MOON[i] + U_REF[i]) * t);
        (r, v)
    };
    let (a, b) = (at(0.0), at(tf));
    Reference::new(
        vec![0.0, tf],
        &[a.0, b.0],
        &[a.1, b.1],
        &[1.0, 1.0],
        &[U_REF, U_REF],
        G_MOON,
        Hold::Foh,
    )
    .unwrap()
}

/// The sampled error dynamics of `PidGains::placed`'s derivation, z = (e, ė, I_{k−1}), and the
/// way navigation noise (n_r, n_v) enters it.
fn loop_matrices(kp: f64, ki: f64, kd: f64, t: f64) -> (Matrix3<f64>, [[f64; 2]; 3]) {
    let f = [kp + t * ki, kd, ki];
    let b = [t * t / 2.0, t, 0.0];
    let a = Matrix3::new(1.0, t, 0.0, 0.0, 1.0, 0.0, t, 0.0, 1.0);
    let m = Matrix3::from_fn(|i, j| a[(i, j)] - b[i] * f[j]);
    let n = [
        [b[0] * f[0], b[0] * f[1]],
        [b[1] * f[0], b[1] * f[1]],
        [-t, 0.0],
    ];
    (m, n)
}

/// Flies the double integrator from the error (e0, ė0) and returns the error at each update.
fn fly_double_integrator(
    gains: PidGains,
    e0: [f64; 3],
    de0: [f64; 3],
    tf: f64,
    errors: ErrorModel,
) -> (SimResult, Vec<[f64; 3]>) {
    let reference = constant_reference(tf);
    let s0 = reference.sample(0.0);
    let mut x0: Vec<f64> = (0..3).map(|i| s0.position[i] - e0[i]).collect();
    x0.extend((0..3).map(|i| s0.velocity[i] - de0[i]));
    let mut truth = double_integrator();
    let mut s = Simulation::new(&mut truth, double_integrator_layout(), x0, reference);
    s.settings.control = PidSettings {
        gains,
        ..PidSettings::default()
    };
    s.settings.stop_at_ground = false;
    s.errors = errors;
    let result = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(11)).unwrap();
    let tr = &result.trajectory;
    let e: Vec<[f64; 3]> = (0..tr.nodes())
        .map(|k| {
            ["x", "y", "z"]
                .map(|c| col(tr, &format!("r_ref.{c}"))[k] - col(tr, &format!("r.{c}"))[k])
        })
        .collect();
    (result, e)
}

#[test]
fn stable_gains_track_as_the_linear_analysis_predicts() {
    // No noise, no clipping, exact feed-forward: e_k must be (M^k z0)₀ per axis, to rounding.
    let gains = PidGains::stable(20.0).unwrap();
    let (e0, de0) = ([5.0, -3.0, 2.0], [0.5, 0.0, -0.2]);
    let (result, e) = fly_double_integrator(gains, e0, de0, 40.0, ErrorModel::default());
    let (m, _) = loop_matrices(gains.kp.x, gains.ki.x, gains.kd.x, 0.05);
    assert_eq!(result.tracking.control_updates, 800);
    // Rows are the 800 updates (t = 0.05 k) and the end (t = 40).
    assert_eq!(e.len(), 801);
    for axis in 0..3 {
        let mut z = Vector3::new(e0[axis], de0[axis], 0.0);
        for (k, ek) in e.iter().enumerate() {
            let scale = 1.0 + z.x.abs();
            assert!(
                (ek[axis] - z.x).abs() < 1e-9 * scale * (1.0 + k as f64 / 100.0),
                "axis {axis} update {k}: flown {} predicted {}",
                ek[axis],
                z.x
            );
            z = m * z;
        }
    }
    // The bound the poles give: the slowest pole (s = −0.2) leaves e(40 s) ≤ 1e-2 |e0|.
    let last = e.last().unwrap();
    let norm0 = (e0.iter().map(|c| c * c).sum::<f64>()).sqrt();
    let norm40 = (last.iter().map(|c| c * c).sum::<f64>()).sqrt();
    assert!(norm40 < 1e-2 * norm0, "{norm40}");
}

#[test]
fn thesis_gains_diverge_on_the_double_integrator() {
    // The same loop with the thesis's gains: the flown error follows M^k z0, whose dominant
    // pole |z| = e^{0.261 T} > 1 makes a 1 m initial error grow ×e^{10} in 40 s.
    let gains = PidGains::thesis();
    let (_, e) = fly_double_integrator(
        gains,
        [1.0, 0.0, 0.0],
        [0.0; 3],
        40.0,
        ErrorModel::default(),
    );
    let (m, _) = loop_matrices(gains.kp.x, gains.ki.x, gains.kd.x, 0.05);
    let mut z = Vector3::new(1.0, 0.0, 0.0);
    let mut peak_late: f64 = 0.0;
    for (k, ek) in e.iter().enumerate() {
        assert!((ek[0] - z.x).abs() < 1e-9 * (1.0 + z.x.abs()), "update {k}");
        if k >= 700 {
            peak_late = peak_late.max(ek[0].abs());
        }
        z = m * z;
    }
    // Peak over the last 5 s against the first 5 s: growth e^{0.261·35} ≈ 9e3 (a factor 3
    // for the oscillation's phase).
    let peak_early = e[..100].iter().map(|ek| ek[0].abs()).fold(0.0, f64::max);
    let ratio = peak_late / peak_early;
    assert!(ratio > 3e3 && ratio < 3e4, "growth ×{ratio}");
}

#[test]
fn navigation_noise_gives_the_steady_state_covariance_of_the_linear_loop() {
    // White navigation errors σ_r = 1 m, σ_v = 0.5 m/s per update through the sampled loop:
    // the stationary covariance solves P = M P Mᵀ + N W Nᵀ (iterated here), and the flown
    // error's sample variance over 1000 s (3 axes, after a 50 s transient) must match P₀₀
    // within 15 % (the sample's correlation time is ≈ 2.5 s: ≈ 1100 independent values).
    let gains = PidGains::stable(20.0).unwrap();
    let n = |sd| Distribution::Normal { mean: 0.0, sd };
    let errors = ErrorModel::new(vec![
        ErrorSpec::each(ErrorTarget::NavPosition, n(1.0), Occurrence::PerStep),
        ErrorSpec::each(ErrorTarget::NavVelocity, n(0.5), Occurrence::PerStep),
    ])
    .unwrap();
    let (_, e) = fly_double_integrator(gains, [0.0; 3], [0.0; 3], 1050.0, errors);
    let (m, nn) = loop_matrices(gains.kp.x, gains.ki.x, gains.kd.x, 0.05);
    let w = [1.0, 0.25];
    let q = Matrix3::from_fn(|i, j| (0..2).map(|k| nn[i][k] * w[k] * nn[j][k]).sum());
    let mut p = Matrix3::zeros();
    for _ in 0..200_000 {
        p = m * p * m.transpose() + q;
    }
    let predicted = p[(0, 0)];
    // The design's ≈ 0.18 m (PidGains::stable's doc).
    assert!(
        (predicted.sqrt() - 0.18).abs() < 0.01,
        "{}",
        predicted.sqrt()
    );
    let samples: Vec<f64> = e[1000..e.len() - 1]
        .iter()
        .flat_map(|ek| ek.iter().copied())
        .collect();
    let mean = samples.iter().sum::<f64>() / samples.len() as f64;
    let var = samples.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / samples.len() as f64;
    assert!(
        (var / predicted - 1.0).abs() < 0.15,
        "flown variance {var}, predicted {predicted}"
    );
}

// ---------------------------------------------------------------------------------------------
// Truth integration against closed forms

#[test]
fn ballistic_flight_is_the_closed_form_and_stops_at_touchdown() {
    // Thrust bounds [0, 0]: no thrust, the point mass falls, r = r0 + v0 t + g t²/2 (RK4 is
    // exact on it), and the run stops where the altitude reaches the target's (0), at
    // t = (v0 + √(v0² + 2 g h0)) / g.
    let tape = models::point_mass([0.0, 0.0, -G_MARS], alpha());
    let mut truth = TapeTruth::new(&tape, Vec::new()).unwrap();
    let reference = Reference::new(
        vec![0.0, 30.0],
        &[[0.0, 0.0, 100.0], [0.0, 0.0, 0.0]],
        &[[0.0; 3], [0.0; 3]],
        &[1000.0, 1000.0],
        &[[0.0; 3], [0.0; 3]],
        [0.0, 0.0, -G_MARS],
        Hold::Foh,
    )
    .unwrap();
    let (h0, vz0) = (100.0, 3.0);
    let x0 = vec![10.0, -5.0, h0, 1.0, 2.0, vz0, 1000.0];
    let mut s = Simulation::new(&mut truth, TruthLayout::point_mass(2), x0, reference);
    s.settings.limits = ThrustLimits {
        min: 0.0,
        max: 0.0,
        pointing: None,
    };
    s.settings.recording = Recording::Truth;
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let t_touch = (vz0 + (vz0 * vz0 + 2.0 * G_MARS * h0).sqrt()) / G_MARS;
    assert_eq!(r.end, EndReason::Touchdown);
    assert!(
        (r.final_time - t_touch).abs() < 1e-9,
        "{} vs {t_touch}",
        r.final_time
    );
    assert!(r.landing.altitude.abs() < 1e-7, "{}", r.landing.altitude);
    let tr = &r.trajectory;
    for (k, &t) in tr.t.iter().enumerate() {
        assert!((col(tr, "r.x")[k] - (10.0 + t)).abs() < 1e-9);
        assert!((col(tr, "r.y")[k] - (-5.0 + 2.0 * t)).abs() < 1e-9);
        let z = h0 + vz0 * t - G_MARS * t * t / 2.0;
        assert!((col(tr, "r.z")[k] - z).abs() < 1e-9, "t {t}");
        assert_eq!(col(tr, "m")[k], 1000.0);
    }
    let speed = (1.0f64 + 4.0 + (vz0 - G_MARS * t_touch).powi(2)).sqrt();
    assert!(
        (r.touchdown_speed - speed).abs() < 1e-8,
        "{} vs {speed}",
        r.touchdown_speed
    );
    assert_eq!(r.fuel, Some(0.0));
    // Never thrusted and no attitude: no tilt to report.
    assert_eq!(r.tilt, None);
    // The crossing is found to 1e-9 s: positions to ≈ 20 m/s × 1e-9 s.
    let radial = ((10.0 + t_touch).powi(2) + (-5.0 + 2.0 * t_touch).powi(2)).sqrt();
    assert!((r.landing.radial - radial).abs() < 1e-7);
}

#[test]
fn constant_thrust_follows_the_rocket_equation() {
    // ‖T‖ pinned to F by the bounds, its direction the reference's (constant, no feedback):
    // with m(t) = m0 (1 − k t), k = αF/m0,
    //   v(t) = v0 + g t − (1/α) ln(1 − k t) d,
    //   r(t) = r0 + v0 t + g t²/2 + [(1 − k t) ln(1 − k t) + k t] / (α k) d.
    let a = alpha();
    let g = [0.0, 0.0, -G_MARS];
    let tape = models::point_mass(g, a);
    let mut truth = TapeTruth::new(&tape, Vec::new()).unwrap();
    let f = 12_000.0;
    let d = Vector3::new(0.3, -0.2, 1.0).normalize();
    let tf = 40.0;
    let m0 = 1905.0;
    let mass = |t: f64| m0 - a * f * t;
    let reference = Reference::new(
        vec![0.0, tf],
        &[[0.0, 0.0, 5000.0], [0.0, 0.0, 5000.0]],
        &[[0.0; 3], [0.0; 3]],
        &[mass(0.0), mass(tf)],
        &[(d * f).into(), (d * f).into()],
        g,
        Hold::Foh,
    )
    .unwrap();
    let x0 = vec![0.0, 0.0, 5000.0, 10.0, 0.0, -20.0, m0];
    let mut s = Simulation::new(
        &mut truth,
        TruthLayout::point_mass(2),
        x0.clone(),
        reference,
    );
    s.settings.limits = ThrustLimits {
        min: f,
        max: f,
        pointing: None,
    };
    s.settings.control.gains = PidGains::uniform(0.0, 0.0, 0.0);
    s.settings.recording = Recording::Truth;
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let k = a * f / m0;
    let tr = &r.trajectory;
    for (row, &t) in tr.t.iter().enumerate() {
        let l = (1.0 - k * t).ln();
        for (i, c) in ["x", "y", "z"].iter().enumerate() {
            let v = x0[3 + i] + g[i] * t - l / a * d[i];
            let p = x0[i]
                + x0[3 + i] * t
                + g[i] * t * t / 2.0
                + ((1.0 - k * t) * l + k * t) / (a * k) * d[i];
            assert!(
                (col(tr, &format!("v.{c}"))[row] - v).abs() < 1e-8,
                "v.{c} at {t}"
            );
            assert!(
                (col(tr, &format!("r.{c}"))[row] - p).abs() < 1e-7,
                "r.{c} at {t}"
            );
        }
        assert!((col(tr, "m")[row] - mass(t)).abs() < 1e-9);
    }
    assert!((r.fuel.unwrap() - a * f * tf).abs() < 1e-8);
    // The thrust-direction tilt of a truth without attitude: the angle of d from up.
    assert_eq!(r.tilt.unwrap().source, TiltSource::ThrustDirection);
    assert!((r.tilt.unwrap().angle - d.z.acos()).abs() < 1e-12);
}

#[test]
fn commands_change_only_at_controller_updates() {
    // 30 Hz control on a 100 Hz truth (steps split at the updates): the truth's control is
    // constant between updates and changes only at t = k/30; the velocity is then exactly
    // v0 + Σ T_k Δt_k + g t over the held commands.
    let (result, _) = {
        let reference = constant_reference(3.0);
        let s0 = reference.sample(0.0);
        let mut x0: Vec<f64> = (0..3).map(|i| s0.position[i] - 1.0).collect();
        x0.extend((0..3).map(|i| s0.velocity[i]));
        let mut truth = double_integrator();
        let mut s = Simulation::new(
            &mut truth,
            double_integrator_layout(),
            x0.clone(),
            reference,
        );
        s.settings.control.rate = 30.0;
        s.settings.recording = Recording::Truth;
        (
            sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap(),
            x0,
        )
    };
    let tr = &result.trajectory;
    let tx = col(tr, "T.x");
    let mut changes = 0;
    for k in 1..tr.nodes() {
        if tx[k] != tx[k - 1] {
            changes += 1;
            let at = tr.t[k] * 30.0;
            assert!((at - at.round()).abs() < 1e-9, "changed at t = {}", tr.t[k]);
        }
    }
    // Updates at 0, 1/30, …, 89/30: 89 changes after the first.
    assert_eq!(changes, 89);
    assert_eq!(result.tracking.control_updates, 90);
    // Rows: 300 truth steps + 89 updates between them + the end... every update inside a step.
    let inside = (1..90).filter(|k| (k * 10) % 3 != 0).count();
    assert_eq!(tr.nodes(), 300 + inside + 1);
    let mut v = col(tr, "v.x")[0];
    for k in 1..tr.nodes() {
        v += tx[k - 1] * (tr.t[k] - tr.t[k - 1]) + G_MOON[0] * (tr.t[k] - tr.t[k - 1]);
        assert!((col(tr, "v.x")[k] - v).abs() < 1e-12, "row {k}");
    }
}

#[test]
fn a_controller_faster_than_the_truth_is_a_typed_error() {
    let mut truth = double_integrator();
    let mut s = Simulation::new(
        &mut truth,
        double_integrator_layout(),
        vec![0.0; 6],
        constant_reference(1.0),
    );
    s.settings.control.rate = 200.0;
    assert_eq!(
        sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err(),
        SimError::ControlRate {
            rate: 200.0,
            truth_rate: 100.0
        }
    );
    let mut truth = double_integrator();
    let mut s = Simulation::new(
        &mut truth,
        double_integrator_layout(),
        vec![0.0; 5],
        constant_reference(1.0),
    );
    s.settings.step = 0.0;
    assert_eq!(
        sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap_err(),
        SimError::Step(0.0)
    );
    let mut truth = double_integrator();
    let s = Simulation::new(
        &mut truth,
        double_integrator_layout(),
        vec![0.0; 5],
        constant_reference(1.0),
    );
    assert!(matches!(
        sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)),
        Err(SimError::InitialState(_))
    ));
    let mut truth = double_integrator();
    let layout = TruthLayout {
        thrust_frame: ThrustFrame::Body,
        ..double_integrator_layout()
    };
    let s = Simulation::new(&mut truth, layout, vec![0.0; 6], constant_reference(1.0));
    assert!(matches!(
        sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)),
        Err(SimError::Layout(_))
    ));
}

// ---------------------------------------------------------------------------------------------
// Fig. 7 closed loop

#[test]
fn fig7_point_mass_without_errors_flies_the_reference() {
    // Perfect navigation and actuation, thrust unbounded: what is left is the feed-forward
    // held for 50 ms while the reference's thrust acceleration ramps (at most ≈ 5 m/s³ at the
    // arc switches, ρ2 → ρ1 in one 1 s node): ≈ 0.12 m/s² for ≈ 1 s, i.e. ≈ 0.12 m/s of
    // velocity error and ≈ 0.25 m of position error through the 0.5 rad/s loop. The truth
    // burns the reference's propellant (the solve's 398.165 kg) to 0.1 kg.
    let tape = models::point_mass([-G_MARS, 0.0, 0.0], alpha());
    let mut truth = TapeTruth::new(&tape, Vec::new()).unwrap();
    let mut x0 = R0.to_vec();
    x0.extend(V0);
    x0.push(M0);
    let s = Simulation::new(&mut truth, TruthLayout::point_mass(0), x0, fig7_reference());
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!(r.end, EndReason::FinalTime);
    assert!(r.tracking.max_position_error < 0.25, "{:?}", r.tracking);
    assert!(
        r.landing.radial < 0.1 && r.landing.altitude.abs() < 0.1,
        "{:?}",
        r.landing
    );
    assert!(r.touchdown_speed < 0.1);
    assert!((r.fuel.unwrap() - 398.165).abs() < 0.1, "{:?}", r.fuel);
    assert_eq!(r.tracking.saturated_updates, 0);
}

#[test]
fn fig7_reference_at_its_thrust_bounds_leaves_no_authority() {
    // The same flight clipped to [ρ1, ρ2]: the minimum-fuel reference rides the bounds on
    // all three arcs (max–min–max), so feedback that asks for more (or less) thrust is cut
    // off and the small feed-forward error above is no longer corrected. Regression guard of
    // what a flight of the reference as solved does: almost every update saturates and the
    // vehicle reaches the ground before tf, faster than the reference.
    let r = fly_fig7_point_mass(ErrorModel::default(), 0, Recording::Endpoints);
    assert!(
        r.tracking.saturated_updates * 10 > 8 * r.tracking.control_updates,
        "{:?}",
        r.tracking
    );
    assert_eq!(r.end, EndReason::Touchdown);
    assert!(
        r.final_time < 78.0 && r.touchdown_speed > 1.0,
        "{} {}",
        r.final_time,
        r.touchdown_speed
    );
    assert_eq!(r.trajectory.nodes(), 2);
}

#[test]
fn fig7_with_the_thesis_errors_regression_guard() {
    // The thesis's single run (refs/closed-loop.md errors, stable gains). Regression guard
    // of our own numbers (seed 1: touchdown at 77.3 s, 401.4 kg, miss 1.55 m, 4.9 m/s).
    let r = fly_fig7_point_mass(thesis_errors(), 1, Recording::Control);
    assert!(r.tracking.max_position_error < 3.0, "{:?}", r.tracking);
    assert!(r.landing.radial < 3.0, "{:?}", r.landing);
    assert!((r.fuel.unwrap() - 401.4).abs() < 3.0, "{:?}", r.fuel);
    assert!(r.touchdown_speed < 8.0, "{}", r.touchdown_speed);
    assert_eq!(r.tracking.control_updates, r.trajectory.nodes() - 1);
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let a = fly_fig7_point_mass(thesis_errors(), 42, Recording::Control);
    let b = fly_fig7_point_mass(thesis_errors(), 42, Recording::Control);
    assert_eq!(a, b);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    let c = fly_fig7_point_mass(thesis_errors(), 43, Recording::Control);
    assert_ne!(a.landing, c.landing);
    assert_ne!(a.draws, c.draws);
    assert_eq!(a.draws.len(), 1);
    assert_eq!(a.draws[0].target, "thrust_scale");
    // The report survives a JSON round trip.
    let back: SimResult = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
    assert_eq!(back, a);
}

/// The prelude's rigid_body (body-frame thrust along body x = up, thrust point 1 m below the
/// centre of mass, J of a 1.9 t lander), at rest and aligned with the reference's first
/// thrust, with a gimbal of Szmuk & Açıkmeşe 2018's δ_max = 20°.
fn fly_fig7_rigid_body(errors: ErrorModel, bounded: bool, seed: u64) -> SimResult {
    let tape = models::rigid_body(
        [-G_MARS, 0.0, 0.0],
        alpha(),
        [2000.0, 1700.0, 1700.0],
        [-1.0, 0.0, 0.0],
    );
    let mut truth = TapeTruth::new(&tape, Vec::new()).unwrap();
    let layout = TruthLayout::from_roles(
        tape.states(),
        tape.controls(),
        &TruthRoles {
            position: 1,
            velocity: 2,
            mass: Some(0),
            thrust: 0,
            attitude: Some(3),
            rate: Some(4),
            body_thrust: true,
        },
        0,
    )
    .unwrap();
    let reference = fig7_reference();
    let first = reference.sample(0.0).thrust;
    let mut x0 = vec![M0];
    x0.extend(R0);
    x0.extend(V0);
    x0.extend(aligned_attitude(first, 0));
    x0.extend([0.0; 3]);
    let mut s = Simulation::new(&mut truth, layout, x0, reference);
    if bounded {
        s.settings.limits = fig7_limits();
    }
    s.settings.attitude.max_gimbal = Some(20.0 * DEG);
    s.errors = errors;
    sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap()
}

#[test]
fn rigid_body_truth_follows_the_point_mass_reference() {
    // Without errors and thrust bounds the 6-DoF vehicle differs from the point mass by the
    // attitude loop's lag: a rate loop of 2ζ_a/ω_a = 0.8 s behind a thrust direction turning
    // at ≤ 3°/s (the min-thrust arc) misdirects a_T ≈ 3.1 m/s² by ≈ 2.4°: ≈ 0.13 m/s², which
    // the 0.5 rad/s guidance loop turns into ≈ 0.13/ω_n² ≈ 0.5 m of position error. Bound: 1 m
    // (a factor 2 for the transients at the arc switches).
    let r = fly_fig7_rigid_body(ErrorModel::default(), false, 0);
    assert_eq!(r.tilt.unwrap().source, TiltSource::Body);
    assert!(r.tracking.max_position_error < 1.0, "{:?}", r.tracking);
    assert!(
        r.landing.radial < 0.3 && r.touchdown_speed < 0.3,
        "{:?}",
        r.landing
    );
    let tr = &r.trajectory;
    // The gimbal does the steering: lateral body thrust, within 20°, no roll.
    let gimbal = (0..tr.nodes())
        .map(|k| {
            col(tr, "T.y")[k]
                .hypot(col(tr, "T.z")[k])
                .atan2(col(tr, "T.x")[k])
        })
        .fold(0.0, f64::max);
    assert!(
        gimbal > 0.1 * DEG && gimbal <= 20.0 * DEG + 1e-12,
        "{}",
        gimbal / DEG
    );
    assert!(col(tr, "w.x").iter().all(|w| w.abs() < 1e-9));
    // The body ends pointing along the reference's last thrust (56° from up: Fig. 7 has no
    // vertical-thrust condition at touchdown), within the loop's lag.
    let last = fig7_reference().sample(78.0).thrust;
    let want = (last.x / last.norm()).acos();
    assert!(
        (r.tilt.unwrap().angle - want).abs() < 2.0 * DEG,
        "{} vs {}",
        r.tilt.unwrap().angle / DEG,
        want / DEG
    );

    // With the thesis's errors and bounds: bounded, as the point mass (regression guard of our
    // numbers, seed 1: max error 4.3 m, miss 0.9 m, 0.24 m/s).
    let r = fly_fig7_rigid_body(thesis_errors(), true, 1);
    assert!(r.tracking.max_position_error < 6.0, "{:?}", r.tracking);
    assert!(
        r.landing.radial < 2.0 && r.touchdown_speed < 2.0,
        "{:?} {}",
        r.landing,
        r.touchdown_speed
    );
}

#[test]
fn the_figure_has_its_panels() {
    let r = fly_fig7_point_mass(thesis_errors(), 1, Recording::Control);
    let dir = std::env::temp_dir().join(format!("descent-sim-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fig7.svg");
    let (min, max) = rho();
    sim::plot_simulation(
        &path,
        &r,
        Some("Fig. 7 closed loop"),
        &[("ρ1".into(), min), ("ρ2".into(), max)],
    )
    .unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    for word in [
        "Side view",
        "Altitude",
        "Thrust magnitude",
        "Tracking error",
        "reference",
        "flown",
    ] {
        assert!(svg.contains(word), "{word}");
    }
    if std::env::var_os("DESCENT_KEEP_PLOT").is_some() {
        eprintln!("plot: {}", path.display());
    } else {
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

// ---------------------------------------------------------------------------------------------
// Re-planning and margins

/// A closed-form planner: the cubic r(τ) from the navigated state to rest at the target in the
/// remaining time T (r(T) = 0, v(T) = 0), whose acceleration is linear in τ, i.e. exactly a
/// two-node FOH reference.
fn cubic_to_target(
    target: Vector3<f64>,
    g: Vector3<f64>,
    m: f64,
    req: &ReplanRequest<'_>,
) -> Reference {
    let t = req.remaining;
    let (p, v) = (req.position - target, req.velocity);
    // r = p + v τ + a τ²/2 + j τ³/6 with r(T) = v(T) = 0.
    let a = (-6.0 * p - 4.0 * v * t) / (t * t);
    let j = (12.0 * p + 6.0 * v * t) / (t * t * t);
    let end_a = a + j * t;
    Reference::new(
        vec![0.0, t],
        &[req.position.into(), target.into()],
        &[v.into(), [0.0; 3]],
        &[m, m],
        &[((a - g) * m).into(), ((end_a - g) * m).into()],
        g.into(),
        Hold::Foh,
    )
    .unwrap()
}

#[test]
fn replanning_starts_from_the_navigated_state_and_counts_failures() {
    // A per-run navigation bias of 3 m on r: every re-plan (every 5 s, none in the last 5 s
    // of a 40 s reference) must be asked from truth + bias, and then starts its reference
    // there. The flight follows the biased navigation to land 3 m off — re-planning cannot
    // see a bias either.
    let bias = [3.0, -2.0, 0.0];
    let errors = ErrorModel::new(vec![ErrorSpec::new(
        ErrorTarget::NavPosition,
        bias.iter()
            .map(|&b| Distribution::Normal { mean: b, sd: 0.0 })
            .collect(),
        Occurrence::PerRun,
    )])
    .unwrap();
    let g = Vector3::from(G_MOON);
    let start = [50.0, 20.0, 500.0];
    let first = cubic_to_target(
        Vector3::zeros(),
        g,
        1.0,
        &ReplanRequest {
            t: 0.0,
            remaining: 40.0,
            position: start.into(),
            velocity: Vector3::new(-1.0, 0.0, -10.0),
            mass: 1.0,
            current: &constant_reference(1.0),
        },
    );
    let mut asked: Vec<(f64, Vector3<f64>)> = Vec::new();
    let mut planner = |req: &ReplanRequest<'_>| -> Result<Reference, PlanError> {
        asked.push((req.t, req.position));
        Ok(cubic_to_target(Vector3::zeros(), g, 1.0, req))
    };
    let mut truth = double_integrator();
    let x0 = vec![start[0], start[1], start[2], -1.0, 0.0, -10.0];
    let mut s = Simulation::new(
        &mut truth,
        double_integrator_layout(),
        x0.clone(),
        first.clone(),
    );
    s.settings.replan = Some(ReplanSettings::every(5.0));
    s.settings.stop_at_ground = false;
    s.errors = errors.clone();
    s.planner = Some(&mut planner);
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!(r.replans.attempts, 7, "{:?}", r.replans);
    assert_eq!(r.replans.failures, 0);
    let times: Vec<f64> = asked.iter().map(|a| a.0).collect();
    for (k, t) in times.iter().enumerate() {
        assert!((t - 5.0 * (k + 1) as f64).abs() < 1e-9, "{times:?}");
    }
    let tr = &r.trajectory;
    for (t, pos) in &asked {
        let k = tr.t.iter().position(|tt| (tt - t).abs() < 1e-9).unwrap();
        let truth_at = Vector3::new(col(tr, "r.x")[k], col(tr, "r.y")[k], col(tr, "r.z")[k]);
        assert!((pos - truth_at - Vector3::from(bias)).norm() < 1e-9);
        // The new reference starts at the navigated position: its error against the truth is
        // the bias.
        let reference = Vector3::new(
            col(tr, "r_ref.x")[k],
            col(tr, "r_ref.y")[k],
            col(tr, "r_ref.z")[k],
        );
        assert!((reference - pos).norm() < 1e-9);
    }
    assert!(
        (r.landing.horizontal[0] + bias[0]).abs() < 0.05,
        "{:?}",
        r.landing
    );
    assert!(
        (r.landing.horizontal[1] + bias[1]).abs() < 0.05,
        "{:?}",
        r.landing
    );
    assert_eq!(r.replans.solve_ms().len(), 7);

    // A planner that always fails: counted, and the flight is the one without re-planning.
    let mut failing = |_: &ReplanRequest<'_>| -> Result<Reference, PlanError> {
        Err(PlanError("infeasible".into()))
    };
    let mut truth = double_integrator();
    let mut s = Simulation::new(
        &mut truth,
        double_integrator_layout(),
        x0.clone(),
        first.clone(),
    );
    s.settings.replan = Some(ReplanSettings::every(5.0));
    s.settings.stop_at_ground = false;
    s.errors = errors.clone();
    s.planner = Some(&mut failing);
    let failed = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!((failed.replans.attempts, failed.replans.failures), (7, 7));
    assert_eq!(
        failed.replans.records[0].message.as_deref(),
        Some("infeasible")
    );
    let mut truth = double_integrator();
    let mut s = Simulation::new(&mut truth, double_integrator_layout(), x0, first);
    s.settings.stop_at_ground = false;
    s.errors = errors;
    let plain = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!(failed.trajectory, plain.trajectory);
    assert_eq!(failed.landing, plain.landing);
}

#[test]
fn margins_are_tracked_along_the_flown_path() {
    // Two margins on the Fig. 7 flight without errors: the glide slope (4°, apex at the
    // target) by closure, and the altitude by a tape over the truth's state. The glide slope's
    // smallest margin is at most the reference's own (0 where it is active) and not far below;
    // the altitude's is at the end.
    let glide = FnMargins::new(
        &["glide_slope"],
        |_t, x: &[f64], _u: &[f64], out: &mut [f64]| {
            out[0] = x[0] - (4.0 * DEG).tan() * x[1].hypot(x[2]);
        },
    );
    let mut b = TapeBuilder::new(7, 3, 0);
    let alt = b.state(0);
    let tape = b.finish(&[alt]).unwrap();
    let altitude = TapeMargins::new(&tape, Vec::new(), vec!["altitude".into()]).unwrap();
    let (mut glide, mut altitude) = (glide, altitude);
    let model = models::point_mass([-G_MARS, 0.0, 0.0], alpha());
    let mut truth = TapeTruth::new(&model, Vec::new()).unwrap();
    let mut x0 = R0.to_vec();
    x0.extend(V0);
    x0.push(M0);
    let mut s = Simulation::new(&mut truth, TruthLayout::point_mass(0), x0, fig7_reference());
    s.margins = vec![&mut glide, &mut altitude];
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert_eq!(r.margins.len(), 2);
    assert_eq!(r.margins[0].name, "glide_slope");
    // Unbounded thrust: the flight is within 0.25 m of the reference, which keeps the glide
    // slope at its nodes.
    assert!(
        r.margins[0].min < 1.0 && r.margins[0].min > -0.5,
        "{:?}",
        r.margins[0]
    );
    // (The target's altitude is the solver's 3e-9 m, not 0.)
    assert!(
        (r.margins[1].min - r.landing.altitude).abs() < 1e-8,
        "{:?}",
        r.margins
    );
    assert!((r.margins[1].t_min - r.final_time).abs() < 1e-12);
    let tr = &r.trajectory;
    let column_min = col(tr, "margin.altitude")
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(column_min >= r.margins[1].min);

    // A margin tape over more states than the truth has is refused before the run.
    let mut b = TapeBuilder::new(9, 3, 0);
    let x8 = b.state(8);
    let wide = b.finish(&[x8]).unwrap();
    let mut wide = TapeMargins::new(&wide, Vec::new(), vec!["x8".into()]).unwrap();
    let mut truth = TapeTruth::new(&model, Vec::new()).unwrap();
    let mut s = Simulation::new(
        &mut truth,
        TruthLayout::point_mass(0),
        vec![0.0; 7],
        fig7_reference(),
    );
    s.margins = vec![&mut wide];
    assert!(matches!(
        sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)),
        Err(SimError::Layout(_))
    ));
}

#[test]
fn a_torque_controlled_body_turns_to_the_commanded_direction() {
    // Body-frame thrust through the centre of mass and a separate torque control (ω̇ = τ/J):
    // the attitude loop finds τ by structure (the thrust does not turn this body) through the
    // default finite-difference Jacobian of a hand-written model, and turns the body from a
    // 30° tilt to the commanded direction as the PD of ω_a = 2 rad/s, ζ_a = 0.8.
    let j = 50.0;
    let mut truth = FnTruth::new(
        &[("r", 3), ("v", 3), ("q", 4), ("w", 3)],
        &[("T", 3), ("tau", 3)],
        move |_t, x, u, dx| {
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                x[6], x[7], x[8], x[9],
            ));
            let f = q * Vector3::new(u[0], u[1], u[2]);
            for i in 0..3 {
                dx[i] = x[3 + i];
                dx[3 + i] = f[i] / 100.0 + G_MOON[i];
            }
            let (w0, w1, w2) = (x[10], x[11], x[12]);
            let (qw, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
            dx[6] = 0.5 * (-w0 * qx - w1 * qy - w2 * qz);
            dx[7] = 0.5 * (w0 * qw + w2 * qy - w1 * qz);
            dx[8] = 0.5 * (w1 * qw - w2 * qx + w0 * qz);
            dx[9] = 0.5 * (w2 * qw + w1 * qx - w0 * qy);
            for i in 0..3 {
                dx[10 + i] = u[3 + i] / j;
            }
        },
    );
    let layout = TruthLayout {
        position: 0,
        velocity: 3,
        mass: None,
        thrust: 0,
        thrust_frame: ThrustFrame::Body,
        attitude: Some(sim::Attitude {
            quaternion: 6,
            rates: Some(10),
            thrust_axis: 2,
        }),
        up: 2,
    };
    // Hover at 1000 m for 10 s with a 100 kg vehicle.
    let hover = [0.0, 0.0, 1.62 * 100.0];
    let reference = Reference::new(
        vec![0.0, 10.0],
        &[[0.0, 0.0, 1000.0]; 2],
        &[[0.0; 3]; 2],
        &[100.0, 100.0],
        &[hover; 2],
        G_MOON,
        Hold::Foh,
    )
    .unwrap();
    let mut x0 = vec![0.0, 0.0, 1000.0, 0.0, 0.0, 0.0];
    let tilted = Vector3::new((30.0 * DEG).sin(), 0.0, (30.0 * DEG).cos());
    x0.extend(aligned_attitude(tilted, 2));
    x0.extend([0.0; 3]);
    let mut s = Simulation::new(&mut truth, layout, x0, reference);
    s.settings.recording = Recording::Truth;
    // The target is the hover point itself: no touchdown there. No translational feedback:
    // the command stays the hover thrust, straight up.
    s.settings.stop_at_ground = false;
    s.settings.control.gains = PidGains::uniform(0.0, 0.0, 0.0);
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let tr = &r.trajectory;
    // The angle between the body thrust axis and the commanded thrust (up).
    let error_at = |k: usize| {
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            col(tr, "q.w")[k],
            col(tr, "q.x")[k],
            col(tr, "q.y")[k],
            col(tr, "q.z")[k],
        ));
        (q * Vector3::z()).angle(&Vector3::z())
    };
    // A turn about one fixed axis: φ̈ = −ω_a² φ − 2ζ_a ω_a φ̇ exactly, from φ0 at rest:
    // φ(t) = φ0 e^{−ζωt} (cos ω_d t + ζ/√(1−ζ²) sin ω_d t), its 1.5 % overshoot seen as the
    // unsigned angle. The loop holds its torque for each 10 ms step: 0.3° of tolerance.
    let (w, z) = (2.0, 0.8);
    let wd = w * (1.0f64 - z * z).sqrt();
    for (k, &t) in tr.t.iter().enumerate().filter(|(_, &t)| t <= 2.5) {
        let phi = 30.0
            * DEG
            * (-z * w * t).exp()
            * ((wd * t).cos() + z / (1.0f64 - z * z).sqrt() * (wd * t).sin());
        assert!(
            (error_at(k) - phi.abs()).abs() < 0.3 * DEG,
            "t {t}: {} vs {}",
            error_at(k) / DEG,
            phi / DEG
        );
    }
    assert!(
        r.tilt.unwrap().source == TiltSource::Body && r.tilt.unwrap().angle < 0.1 * DEG,
        "{:?}",
        r.tilt
    );
    // The torque did the turning: the thrust stayed on the body axis (no lateral part).
    assert!(col(tr, "T.x").iter().all(|t| t.abs() < 1e-9));
    assert!(col(tr, "tau.y").iter().any(|t| t.abs() > 1.0));
}
