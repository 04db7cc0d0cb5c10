//! A campaign run's tf search started around the nominal optimum
//! (`closed_loop::guidance_near` with `TfHint::around`) finds the optimum the mission's whole
//! search finds (`closed_loop::guidance`): the same tf and status, the same fuel to the
//! solver's tolerance (the solution at the chosen tf is re-centred from another sequence of
//! evaluations), also when the optimum moves, when the hint is far off (the narrowed search
//! ends on its edge and the whole bracket is searched again) and when nothing is feasible.

#[macro_use]
#[path = "common/fig7_grid.rs"]
mod fig7_grid;

use compiler::closed_loop::{self, Guidance, TfHint};
use compiler::ir::Tensor;

/// Fig. 7 (Açıkmeşe & Ploen 2007) with its glide slope on a 2 s grid.
const FILE: &str = fig7_on_a_2_s_grid!();

fn tf(g: &Guidance) -> f64 {
    *g.trajectory.t.last().expect("nodes")
}

fn fuel(g: &Guidance) -> f64 {
    let m = &g.trajectory.column("m").expect("a mass column").values;
    m[0] - m[m.len() - 1]
}

#[test]
fn the_narrowed_search_finds_the_whole_searchs_optimum() {
    let program = compiler::check_source("hint.descent", FILE).expect("checks");
    let mission = program.ir.mission("Fig7").expect("Fig7");
    let nominal: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let whole = closed_loop::guidance(mission, &nominal).expect("the nominal solves");
    let hint = TfHint::around(mission, tf(&whole));
    // ± max(10 % of tf*, 5 steps of 2 s).
    assert_eq!(hint.half_width, (0.1 * tf(&whole)).max(10.0));
    // r0 scaled: the nominal, +5 … +20 % (feasible, the optimum a step or two earlier —
    // thesis Table 7.3's direction) and −20 % (infeasible within the fuel: no solution either
    // way).
    let mut moved = 0;
    for scale in [1.0, 1.05, 1.1, 1.2, 0.8] {
        let mut inputs = nominal.clone();
        for x in &mut inputs[0].data {
            *x *= scale;
        }
        let a = closed_loop::guidance(mission, &inputs);
        let b = closed_loop::guidance_near(mission, &inputs, Some(hint));
        match (&a, &b) {
            (Ok(a), Ok(b)) => {
                assert_eq!(tf(a), tf(b), "r0 × {scale}");
                assert_eq!(a.status, b.status, "r0 × {scale}");
                let (fa, fb) = (fuel(a), fuel(b));
                // Clarabel's default tolerances (1e-8) on a ≈ 400 kg cost: 1e-5 relative.
                assert!(
                    (fa - fb).abs() <= 1e-5 * fa,
                    "r0 × {scale}: {fa} vs {fb} kg"
                );
                moved += usize::from(tf(a) != hint.tf);
            }
            (Err(a), Err(b)) => assert_eq!(a.status, b.status, "r0 × {scale}"),
            _ => panic!(
                "r0 × {scale}: whole {:?} vs narrowed {:?}",
                a.as_ref().map(tf).map_err(|f| f.status.clone()),
                b.as_ref().map(tf).map_err(|f| f.status.clone())
            ),
        }
    }
    assert!(
        moved >= 1,
        "some case moves the optimum off the nominal's tf"
    );
    // A hint 20 s off: the narrowed optimum is on its edge, the whole bracket decides.
    let far = TfHint {
        tf: tf(&whole) + 20.0,
        half_width: hint.half_width,
    };
    let b = closed_loop::guidance_near(mission, &nominal, Some(far)).expect("solves");
    assert_eq!(tf(&b), tf(&whole));
    assert!((fuel(&b) - fuel(&whole)).abs() <= 1e-5 * fuel(&whole));
}
