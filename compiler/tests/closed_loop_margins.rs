//! Constraint margins along the flown path (issue 13 item 1): every margin column of the flown
//! trajectory equals the constraint's slack computed here by hand from the flown states and
//! controls (the formulas of the prelude and the constraints as written), the reported minimum
//! is the smallest value and is found where it was, and windows count only inside.

use compiler::closed_loop::{self, FlyOptions};
use runtime::campaign::{Purpose, Stream};

/// Fig. 7 with its glide slope, a pointing limit, a speed limit and a windowed altitude floor.
const FILE: &str = r#"
vehicle Lander {
    wet_mass = 1905 kg
    dry_mass = 1405 kg
    thrust_min = 4972 N
    thrust_max = 13260 N
    alpha = 5.086e-4 s/m
}

mission Fig7 {
    frame up = x
    model point_mass(g = [-3.7114, 0, 0] m/s^2, alpha = Lander.alpha)
    input r0 = [1500, 0, 2000] m
    input v0 = [-75, 0, 100] m/s
    initial { r = r0   v = v0   m = Lander.wet_mass }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s   m >= Lander.dry_mass }
    minimize fuel
    subject to {
        norm(T) in Lander.thrust_min .. Lander.thrust_max
        glide_slope(r, 4 deg)
        pointing(T, 80 deg)
        norm(v) <= 130 m/s
        during 5 s .. 15 s { altitude(r) >= 500 m }
    }
    horizon { step = 2 s   time = search(40 s .. 110 s) }
    convexify lossless
}

simulation Loop {
    mission Fig7
    control pid { rate = 20 Hz }
    errors { thrust_noise ~ normal(0 N, 200 N) per step }
}
"#;

fn col<'a>(tr: &'a runtime::Trajectory, name: &str) -> &'a [f64] {
    &tr.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .values
}

#[test]
fn margins_are_the_constraints_slack_on_the_flown_path() {
    let program = compiler::check_source("margins.descent", FILE).expect("checks");
    let ir = &program.ir;
    let mission = ir.mission("Fig7").unwrap();
    let inputs: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let guidance = closed_loop::guidance(mission, &inputs).expect("guidance");
    let options = FlyOptions {
        sources: Some(&program.sources),
        ..FlyOptions::default()
    };
    let mut rng = Stream::new(3, 0, Purpose::RUN);
    let sim = ir.simulation("Loop").unwrap();
    let r =
        closed_loop::fly_with(mission, &inputs, sim, &guidance, &options, &mut rng).expect("flies");
    let names: Vec<&str> = r.margins.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "thrust_min",
            "thrust_max",
            "glide_slope",
            "pointing",
            "constraint_10",
            "constraint_11"
        ]
    );
    let tr = &r.trajectory;
    let (t, x, y, z) = (&tr.t, col(tr, "r.x"), col(tr, "r.y"), col(tr, "r.z"));
    let (tx, ty, tz) = (col(tr, "T.x"), col(tr, "T.y"), col(tr, "T.z"));
    let (vx, vy, vz) = (col(tr, "v.x"), col(tr, "v.y"), col(tr, "v.z"));
    let tan4 = 4f64.to_radians().tan();
    let cos80 = 80f64.to_radians().cos();
    // By hand, per flown row (the apex of the glide slope is the target, the origin).
    type Slack<'a> = Box<dyn Fn(usize) -> f64 + 'a>;
    let by_hand: [(&str, Slack); 6] = [
        (
            "thrust_min",
            Box::new(|k| tx[k].hypot(ty[k]).hypot(tz[k]) - 4972.0),
        ),
        (
            "thrust_max",
            Box::new(|k| 13260.0 - tx[k].hypot(ty[k]).hypot(tz[k])),
        ),
        ("glide_slope", Box::new(|k| x[k] - tan4 * y[k].hypot(z[k]))),
        (
            "pointing",
            Box::new(|k| tx[k] - cos80 * tx[k].hypot(ty[k]).hypot(tz[k])),
        ),
        (
            "constraint_10",
            Box::new(|k| 130.0 - vx[k].hypot(vy[k]).hypot(vz[k])),
        ),
        (
            "constraint_11",
            Box::new(|k| {
                if (5.0..=15.0).contains(&t[k]) {
                    x[k] - 500.0
                } else {
                    f64::INFINITY
                }
            }),
        ),
    ];
    for (name, f) in &by_hand {
        let column = col(tr, &format!("margin.{name}"));
        let mut row_min = (f64::INFINITY, 0.0);
        for k in 0..t.len() {
            let want = f(k);
            let got = column[k];
            if want.is_infinite() {
                assert!(got.is_infinite(), "{name} at t = {}: {got}", t[k]);
            } else {
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                    "{name} at t = {}: {got} vs {want}",
                    t[k]
                );
            }
            if want < row_min.0 {
                row_min = (want, t[k]);
            }
        }
        // The summary's minimum is over every truth step (10 ms), the rows every 50 ms: it is
        // at most the rows' minimum, and close to it in value (a margin changes by at most its
        // rate × 50 ms between rows; the thrust noise of 200 N per update bounds the thrust's
        // jumps, held between updates, so the minimum falls on a row there).
        let m = r.margins.iter().find(|m| m.name == *name).unwrap();
        assert!(
            m.min <= row_min.0 + 1e-9,
            "{name}: {} > {}",
            m.min,
            row_min.0
        );
        let slack = if name.starts_with("thrust") || *name == "pointing" {
            1e-6
        } else {
            // r and v change by at most ‖v‖·0.05 s ≤ 6.5 m and ‖a‖·0.05 s ≤ 0.4 m/s.
            6.5
        };
        assert!(
            m.min >= row_min.0 - slack,
            "{name}: {} vs {}",
            m.min,
            row_min.0
        );
        if *name == "constraint_11" {
            assert!((5.0..=15.0).contains(&m.t_min), "window: {}", m.t_min);
        }
    }
}
