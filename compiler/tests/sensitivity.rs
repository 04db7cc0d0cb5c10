//! d(fuel)/d(parameter) of a lossless mission at fixed tf from the differentiated KKT system
//! (compiler::sensitivity) against central finite differences of full solves through the
//! facade (its own re-centring, lower-bound form and scaling: an independent path), within
//! 2 % (issue 13 item 4).

use compiler::ir::{Mission, Tensor};
use compiler::sensitivity::fuel_sensitivity;

/// Fig. 7 at a fixed 76 s with the glide slope and a 100 kg fuel margin (the final-mass
/// bound inactive: the optimum is smooth in the parameters).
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
    }
    horizon { step = 2 s   time = 76 s }
    convexify lossless
}
"#;

/// The mission at ε: input `input` scaled by (1 + ε), or the file with `thrust_max` scaled.
fn at(which: &str, eps: f64) -> Option<(Mission, Vec<Tensor>)> {
    let text = if which == "thrust_max" {
        FILE.replace(
            "thrust_max = 13260 N",
            &format!("thrust_max = {} N", 13260.0 * (1.0 + eps)),
        )
    } else {
        FILE.to_string()
    };
    let program = compiler::check_source("s.descent", &text).ok()?;
    let mission = program.ir.mission("Fig7")?.clone();
    let mut inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    if let Some(i) = mission.inputs.iter().position(|i| i.name == which) {
        for v in &mut inputs[i].data {
            *v *= 1.0 + eps;
        }
    }
    Some((mission, inputs))
}

fn fuel_solved(which: &str, eps: f64) -> f64 {
    let (mission, inputs) = at(which, eps).unwrap();
    let solved = compiler::solve_ir(&mission, &inputs, &compiler::Options::default()).unwrap();
    assert!(solved.is_optimal());
    let trajectory = solved.trajectory();
    let m = &trajectory.column("m").unwrap().values;
    m[0] - m[m.len() - 1]
}

#[test]
fn kkt_sensitivities_match_finite_differences_of_full_solves() {
    for which in ["r0", "v0", "thrust_max"] {
        let s = fuel_sensitivity(|e| at(which, e), 76.0, 1e-4).unwrap();
        // Central difference of full solves at ±0.2 %: its O(δ²) curvature error is small
        // (at ±1 % it is 1–2 % on r0); measured agreement ≈ 0.1 %, asked 2 %.
        let d = 0.002;
        let fd = (fuel_solved(which, d) - fuel_solved(which, -d)) / (2.0 * d);
        let nominal = fuel_solved(which, 0.0);
        eprintln!(
            "{which}: KKT {:.4} kg/unit, FD {fd:.4}, fuel {:.3} vs {nominal:.3}, residual {:.1e}",
            s.dfuel, s.fuel, s.residual
        );
        assert!(
            (s.dfuel - fd).abs() <= 0.02 * fd.abs(),
            "{which}: {} vs {fd}",
            s.dfuel
        );
        assert!((s.fuel - nominal).abs() <= 1e-3 * nominal);
    }
}
