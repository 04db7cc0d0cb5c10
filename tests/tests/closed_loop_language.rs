//! Truth models written in the language fly the closed loop: the compiler turns a mission's
//! model into a dynamics tape (`tape_build`), finds its roles by structure
//! (`successive::plot::roles`), and `runtime::sim` flies it — the path `descent simulate` will
//! take. Fig. 7 (point mass) flies its own solved reference; the prelude's `rigid_body` with a
//! Mars lander's mass properties flies the same 3-DoF guidance.

use compiler::ir::Mission;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use runtime::propagate::Hold;
use runtime::sim::{
    self, aligned_attitude, EndReason, Reference, ReferenceColumns, Simulation, TapeTruth,
    ThrustLimits, TiltSource, TruthLayout, TruthModel, TruthRoles,
};
use runtime::tape::DynamicsTape;
use std::path::Path;

fn fig7() -> Mission {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/acikmese2007_fig7.descent");
    let result = compiler::check::check(&root, &compiler::DiskLoader);
    let program = result.program.expect("Fig. 7 checks");
    program
        .missions
        .into_iter()
        .find(|m| m.name == "Fig7")
        .expect("mission Fig7")
}

fn params(mission: &Mission) -> Vec<f64> {
    mission
        .inputs
        .iter()
        .flat_map(|i| i.value.data.clone())
        .collect()
}

/// The layout from the compiler's structural roles.
fn layout(mission: &Mission, tape: &DynamicsTape) -> TruthLayout {
    let roles = compiler::successive::plot::roles(mission).expect("roles");
    TruthLayout::from_roles(
        tape.states(),
        tape.controls(),
        &TruthRoles {
            position: roles.position,
            velocity: roles.velocity,
            mass: roles.mass,
            thrust: roles.thrust.expect("a thrust"),
            attitude: roles.attitude,
            rate: roles.rate,
            body_thrust: roles.body_thrust,
        },
        mission.up,
    )
    .expect("layout")
}

/// Gravity as the model has it: the velocity's derivative without thrust.
fn gravity(truth: &mut TapeTruth<'_>, layout: &TruthLayout, x: &[f64]) -> [f64; 3] {
    let mut dx = vec![0.0; truth.n_x()];
    truth.derivative(0.0, x, &vec![0.0; truth.n_u()], &mut dx);
    [0, 1, 2].map(|i| dx[layout.velocity + i])
}

#[test]
fn fig7_model_written_in_the_language_flies_its_solution() {
    let mission = fig7();
    let inputs: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let solved = compiler::lossless::solve(
        &mission,
        &inputs,
        &compiler::lossless::SolveOptions::default(),
    )
    .expect("Fig. 7 solves");
    let trajectory = solved.trajectory();
    let tape = compiler::tape_build::build_dynamics_tape(&mission).expect("tape");
    let mut truth = TapeTruth::new(&tape, params(&mission)).expect("truth");
    let layout = layout(&mission, &tape);
    assert_eq!(layout, TruthLayout::point_mass(0));
    let x0: Vec<f64> = [1500.0, 0.0, 2000.0, -75.0, 0.0, 100.0, 1905.0].to_vec();
    let g = gravity(&mut truth, &layout, &x0);
    assert!((g[0] + 3.7114).abs() < 1e-12 && g[1] == 0.0 && g[2] == 0.0);
    let reference =
        Reference::from_trajectory(&trajectory, &ReferenceColumns::default(), g, Hold::Foh)
            .expect("reference");
    let s = Simulation::new(&mut truth, layout, x0, reference);
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).expect("flies");
    // Perfect navigation, thrust unbounded: the flight is the solution (runtime's
    // closed_loop.rs derives the 0.25 m bound), and burns its propellant.
    assert_eq!(r.end, EndReason::FinalTime);
    assert!(r.tracking.max_position_error < 0.25, "{:?}", r.tracking);
    assert!(
        r.landing.radial < 0.1 && r.touchdown_speed < 0.1,
        "{:?}",
        r.landing
    );
    assert!((r.fuel.unwrap() - 398.165).abs() < 0.1, "{:?}", r.fuel);
    assert_eq!(r.columns.position, "r");
}

#[test]
fn rigid_body_written_in_the_language_flies_the_point_mass_guidance() {
    let text = r#"
import "lib/mars.descent"

/// The MSL stage as a rigid body: thrust 1 m below the centre of mass, J of a 1.9 t lander.
mission Lander6 {
    frame up = x
    model rigid_body(g = -Mars.surface_gravity * up, alpha = MSL.alpha,
                     J = diag(2000, 1700, 1700) * 1 kg*m^2, r_T = [-1, 0, 0] m)
    initial { m = MSL.wet_mass   r = [1500, 0, 2000] m   v = [-75, 0, 100] m/s   w = [0, 0, 0] rad/s }
    final   { m >= MSL.dry_mass   r = [0, 0, 0] m   v = [0, 0, 0] m/s }
    minimize fuel
    subject to {
        norm(T) in MSL.thrust_min .. MSL.thrust_max
        gimbal(T, 20 deg)
    }
    horizon {
        nodes = 30
        time = free(guess = 78 s)
    }
    convexify successive
}
"#;
    let mars = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/lib/mars.descent");
    let root = Path::new("/virtual/lander6.descent");
    let loader = compiler::MemoryLoader::default().with(root, text).with(
        "/virtual/lib/mars.descent",
        std::fs::read_to_string(mars).unwrap(),
    );
    let result = compiler::check::check(root, &loader);
    assert!(result.diagnostics.is_empty(), "{:?}", result.diagnostics);
    let lander = result.program.unwrap().missions.remove(0);
    let tape = compiler::tape_build::build_dynamics_tape(&lander).expect("tape");
    let mut truth = TapeTruth::new(&tape, params(&lander)).expect("truth");
    let layout = layout(&lander, &tape);
    assert_eq!(layout.thrust_frame, runtime::sim::ThrustFrame::Body);

    let mission = fig7();
    let inputs: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let solved = compiler::lossless::solve(
        &mission,
        &inputs,
        &compiler::lossless::SolveOptions::default(),
    )
    .expect("Fig. 7 solves");
    let reference = Reference::from_trajectory(
        &solved.trajectory(),
        &ReferenceColumns::default(),
        [-3.7114, 0.0, 0.0],
        Hold::Foh,
    )
    .expect("reference");
    let mut x0 = vec![1905.0, 1500.0, 0.0, 2000.0, -75.0, 0.0, 100.0];
    x0.extend(aligned_attitude(reference.sample(0.0).thrust, 0));
    x0.extend([0.0; 3]);
    let mut s = Simulation::new(&mut truth, layout, x0, reference);
    s.settings.attitude.max_gimbal = Some(20f64.to_radians());
    s.settings.limits = ThrustLimits::default();
    let r = sim::simulate(s, &mut ChaCha8Rng::seed_from_u64(0)).expect("flies");
    // The attitude-lag bound of runtime's closed_loop.rs (1 m), on the compiler's tape.
    assert_eq!(r.tilt.unwrap().source, TiltSource::Body);
    assert!(r.tracking.max_position_error < 1.0, "{:?}", r.tracking);
    assert!(
        r.landing.radial < 0.3 && r.touchdown_speed < 0.3,
        "{:?}",
        r.landing
    );
    assert_eq!(r.columns.position, "r");
    assert!(r.trajectory.column("q.w").is_some() && r.trajectory.column("w.y").is_some());
}
