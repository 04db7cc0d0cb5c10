//! `descent solve --plot` under successive convexification: the figure's quantities found by
//! structure, their limits read from the constraints, the SVG written (Szmuk & Açıkmeşe 2018
//! 2-D case; Szmuk et al. 2016 drag mission).

use compiler::successive::plot::{limits, roles};
use compiler::successive::Options;
use runtime::{TimePanel, TrajectoryFigure};

mod common;
use common::{inputs, load, missions_dir, solve_successive as solve};

/// The drag lander with bounds on ‖T‖ and `pointing` (relative to missions/).
const DRAG_FIXTURE: &str = "../compiler/tests/fixtures/drag_thrust_bounds.descent";

fn panel<'a>(fig: &'a TrajectoryFigure, caption: &str) -> &'a TimePanel {
    fig.panels
        .iter()
        .find(|p| p.caption.starts_with(caption))
        .unwrap_or_else(|| panic!("no panel `{caption}` in {:?}", captions(fig)))
}

fn captions(fig: &TrajectoryFigure) -> Vec<&str> {
    fig.panels.iter().map(|p| p.caption.as_str()).collect()
}

fn limit_values(p: &TimePanel) -> Vec<f64> {
    p.limits.iter().map(|l| l.1).collect()
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-9 * y.abs().max(1.0))
}

/// Writes the figure to a scratch SVG and returns its text.
fn draw(fig: &TrajectoryFigure, name: &str) -> String {
    let dir = std::env::temp_dir().join(format!("descent-scvx-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let path = dir.join(name);
    runtime::plot_trajectory(&path, fig).expect("draw");
    let svg = std::fs::read_to_string(&path).expect("read svg");
    let _ = std::fs::remove_file(&path);
    svg
}

#[test]
fn planar_6dof_figure_has_every_panel_and_limit() {
    let m = load("szmuk2018_6dof.descent", "Planar");
    let r = roles(&m).expect("roles");
    assert!(r.body_thrust && r.attitude.is_some() && r.rate.is_some() && r.mass.is_some());
    let opts = Options {
        checks: false,
        ..Options::default()
    };
    let s = solve(&m, &inputs(&m), &opts).expect("solve");
    assert_eq!(
        s.successive().unwrap().status,
        runtime::ScvxStatus::Converged
    );
    let fig = s.plot_data().expect("plot data");
    assert_eq!(
        captions(&fig),
        [
            "Thrust magnitude",
            "Gimbal angle (thrust from the body axis)",
            "Tilt angle (body axis from up)",
            "Angular rate",
            "Mass",
            "Speed"
        ]
    );
    assert_eq!(
        (fig.time_unit.as_str(), fig.length_unit.as_str()),
        ("UT", "UL")
    );
    assert!(close(&limit_values(panel(&fig, "Thrust")), &[0.3, 5.0]));
    assert!(close(&limit_values(panel(&fig, "Gimbal")), &[20.0]));
    assert!(close(&limit_values(panel(&fig, "Tilt")), &[90.0]));
    assert!(close(&limit_values(panel(&fig, "Angular")), &[60.0]));
    assert!(close(&limit_values(panel(&fig, "Mass")), &[1.0]));
    // `glide_slope(r, 20 deg)`, apex final(r) = the origin.
    assert_eq!(fig.glide_slopes.len(), 1);
    let g = &fig.glide_slopes[0];
    assert!((g.angle.to_degrees() - 20.0).abs() < 1e-9);
    assert!(g.apex.iter().all(|c| c.abs() < 1e-6), "{:?}", g.apex);
    // The solution keeps its limits (to the solver's accuracy) and lands upright.
    let tol = 1e-4;
    assert!(panel(&fig, "Gimbal")
        .values
        .iter()
        .all(|&g| g <= 20.0 + tol));
    assert!(panel(&fig, "Angular")
        .values
        .iter()
        .all(|&w| w <= 60.0 + tol));
    let tilt = &panel(&fig, "Tilt").values;
    assert!(tilt[0] > 45.0 && tilt.iter().all(|&a| a <= 90.0 + tol));
    assert!(tilt.last().expect("nodes").abs() < 1e-3, "{tilt:?}");
    // Arrows are the inertial thrust: rotate(q, T), so ‖·‖ is the throttle, and at the last
    // node (q = 1, T along body x) it points up.
    for (a, t) in fig.thrust.iter().zip(&panel(&fig, "Thrust").values) {
        assert!(((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() - t).abs() < 1e-9);
    }
    let last = fig.thrust.last().expect("nodes");
    assert!(last[0] > 0.0 && last[1].abs() < 1e-4 * last[0]);
    let svg = draw(&fig, "planar.svg");
    assert!(svg.len() > 10_000);
    for word in [
        "Planar: tf = 2.887",
        "Side view",
        "Top view",
        "Thrust magnitude",
        "Gimbal angle",
        "Tilt angle",
        "Angular rate",
        "≤ 60 deg/UT",
        "t [UT]",
        "glide slope 20°",
    ] {
        assert!(svg.contains(word), "{word}");
    }
}

#[test]
fn drag_point_mass_figure_has_the_panels_that_apply() {
    let m = load(DRAG_FIXTURE, "Drag");
    let opts = Options {
        checks: false,
        ..Options::default()
    };
    let s = solve(&m, &inputs(&m), &opts).expect("solve");
    let fig = s.plot_data().expect("plot data");
    assert_eq!(
        captions(&fig),
        [
            "Thrust magnitude",
            "Thrust pointing angle (from up)",
            "Mass",
            "Speed"
        ]
    );
    assert!(close(
        &limit_values(panel(&fig, "Thrust magnitude")),
        &[100e3, 250e3]
    ));
    assert!(close(
        &limit_values(panel(&fig, "Thrust pointing")),
        &[15.0]
    ));
    assert!(close(&limit_values(panel(&fig, "Mass")), &[10e3]));
    assert_eq!(fig.glide_slopes.len(), 1);
    assert!((fig.glide_slopes[0].angle.to_degrees() - 10.0).abs() < 1e-9);
    assert!(panel(&fig, "Thrust pointing")
        .values
        .iter()
        .all(|&a| a <= 15.0 + 1e-4));
    // Inertial thrust: the arrows are T itself.
    assert_eq!(fig.thrust.len(), s.nodes);
    let svg = draw(&fig, "drag.svg");
    for word in [
        "Side view",
        "Top view",
        "Thrust magnitude",
        "Thrust pointing angle",
        "Mass",
        "Speed",
        "t [s]",
        "downrange [m]",
    ] {
        assert!(svg.contains(word), "{word}");
    }
    assert!(!svg.contains("Tilt") && !svg.contains("Gimbal"));
}

/// A limit that is an input is read with the input's value; a limit the rules do not know
/// (`norm(T) <= …` about another axis) draws no line.
#[test]
fn limits_follow_inputs_and_skip_unknown_forms() {
    let src = std::fs::read_to_string(missions_dir().join(DRAG_FIXTURE))
        .expect("read drag mission")
        .replace(
            "input r0 = [500, 500, 0] m",
            "input r0 = [500, 500, 0] m\n    input t_max = 250 kN",
        )
        .replace("100 kN .. 250 kN", "100 kN .. t_max")
        .replace("pointing(T, 15 deg)", "pointing(T, 15 deg, [0, 1, 0])");
    let dir = std::env::temp_dir().join(format!("descent-scvx-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let path = dir.join("drag.descent");
    std::fs::write(&path, src).expect("write");
    let checked = compiler::check::check(&path, &compiler::DiskLoader);
    let m = checked
        .program
        .unwrap_or_else(|| panic!("{:#?}", checked.diagnostics))
        .missions
        .remove(0);
    let r = roles(&m).expect("roles");
    assert!(!r.body_thrust && r.attitude.is_none() && r.rate.is_none());
    let mut values = inputs(&m);
    let l = limits(&m, &r, &values);
    assert_eq!((l.thrust_min, l.thrust_max), (Some(100e3), Some(250e3)));
    assert_eq!(l.thrust_angle, None);
    assert_eq!(l.mass_min, Some(10e3));
    // `--set t_max=200kN`.
    let i = m
        .inputs
        .iter()
        .position(|i| i.name == "t_max")
        .expect("input");
    values[i] = compiler::ir::Tensor::scalar(200e3);
    assert_eq!(limits(&m, &r, &values).thrust_max, Some(200e3));
    let _ = std::fs::remove_dir_all(&dir);
}
