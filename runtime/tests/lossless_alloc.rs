//! A refill of the lossless program allocates nothing: `rows::fill_into` at a new tf, new
//! inputs, the other approximation, a re-centred tangent or a later lexicographic stage writes
//! the values into the structure built once, in storage the fill keeps (the seam writes its
//! forms into the engine's buffers). Counted by a global allocator on this thread, for the
//! hand-written Fig. 7 mission (Açıkmeşe & Ploen 2007), the seam an emitted crate implements.

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
#[path = "support/fig7_lossless.rs"]
mod fig7_lossless;

use counting_alloc::counted;

use fig7_lossless::*;
use runtime::lossless::rows::{self, LowerBound, Options};
use runtime::lossless::step::Scheme;
use runtime::lossless::{Approximation, Request};
use runtime::{Settings, Solver};

fn request(tf: f64, approximation: Approximation<'_>) -> Request<'_> {
    Request {
        tf,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation,
    }
}

#[test]
fn a_refill_allocates_nothing_at_any_tf_inputs_approximation_or_stage() {
    let nodes = 79;
    for (scheme, lower_bound) in [
        (Scheme::Trapezoid, LowerBound::Taylor),
        (Scheme::Foh, LowerBound::Exponential),
        (Scheme::Zoh, LowerBound::Taylor),
    ] {
        let options = Options {
            scheme,
            scaling: true,
            lower_bound,
        };
        let mission = Fig7::new();
        let inner = Approximation::Inner { centre: None };
        let (built, allocations) = counted(|| {
            rows::Structure::build_filled(&mission, nodes, options, &request(78.0, inner))
        });
        let (structure, mut filled) = built.expect("Fig. 7 lowers");
        // The counter counts: building the structure allocates.
        assert!(
            allocations > 0,
            "{scheme:?}: the build allocated {allocations} times"
        );
        let pattern = (
            filled.program.a.colptr.clone(),
            filled.program.a.rowval.clone(),
        );

        let mut moved = Fig7::new();
        moved.r0 = [1600.0, 200.0, 1800.0];
        moved.v0 = [-70.0, 10.0, 90.0];
        let centre: Vec<f64> = (0..nodes).map(|k| M_WET.ln() - 1e-3 * k as f64).collect();
        let bounds = [390.0];
        let cases: [(&str, &Fig7, Request); 6] = [
            (
                "the first refill, another tf",
                &mission,
                request(70.0, inner),
            ),
            ("other inputs", &moved, request(81.5, inner)),
            (
                "the outer approximation",
                &moved,
                request(81.5, Approximation::Outer),
            ),
            (
                "a re-centred tangent",
                &mission,
                request(
                    78.0,
                    Approximation::Inner {
                        centre: Some(&centre),
                    },
                ),
            ),
            (
                "the final mass bound relaxed",
                &mission,
                Request {
                    relax_final_mass: true,
                    ..request(78.0, inner)
                },
            ),
            (
                "a later stage's bound",
                &mission,
                Request {
                    stage: 1,
                    bounds: &bounds,
                    ..request(78.0, inner)
                },
            ),
        ];
        for (what, m, r) in cases {
            let (out, allocations) = counted(|| rows::fill_into(&structure, m, &r, &mut filled));
            out.expect("refills");
            assert_eq!(allocations, 0, "{scheme:?}, {what}: a refill allocated");
        }
        // Values only, and the same values as a fresh build at the last arguments.
        let (_, fresh) = rows::Structure::build_filled(&mission, nodes, options, &cases[5].2)
            .expect("Fig. 7 lowers");
        assert_eq!(
            (
                filled.program.a.colptr.clone(),
                filled.program.a.rowval.clone()
            ),
            pattern
        );
        assert_eq!(filled.program.a.nzval, fresh.program.a.nzval);
        assert_eq!(filled.program.b, fresh.program.b);
        assert_eq!(filled.program.q, fresh.program.q);
        assert_eq!(filled.scale, fresh.scale);
    }
}

#[test]
fn handing_a_refilled_program_to_clarabel_allocates_nothing_but_a_solve_does() {
    let options = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };
    let mission = Fig7::new();
    let inner = Approximation::Inner { centre: None };
    let (built, build) =
        counted(|| rows::Structure::build_filled(&mission, 79, options, &request(78.0, inner)));
    let (structure, mut filled) = built.expect("Fig. 7 lowers");
    let settings = Settings::default();
    let (solver, setup) = counted(|| Solver::new(&filled.program, &settings));
    let mut solver = solver.expect("Clarabel takes it");
    eprintln!("allocations of a structure build {build}, of Clarabel's setup {setup}");
    rows::fill_into(&structure, &mission, &request(80.0, inner), &mut filled).expect("refills");
    let (updated, allocations) = counted(|| solver.update(&filled.program));
    updated.expect("same pattern");
    assert_eq!(allocations, 0, "Solver::update allocated");
    // What a kept structure's refill hands Clarabel (`Engine::run`): the program and a new
    // Ruiz equilibration of it, with no allocation (its buffers were made by `Solver::new`).
    rows::fill_into(&structure, &mission, &request(76.0, inner), &mut filled).expect("refills");
    let (reequilibrated, allocations) = counted(|| solver.reequilibrate(&filled.program));
    reequilibrated.expect("same pattern");
    assert_eq!(allocations, 0, "Solver::reequilibrate allocated");
    // Clarabel's solve and the solution it hands back allocate (what docs/emit.md states).
    let (sol, allocations) = counted(|| solver.solve());
    assert!(sol.status.has_solution(), "{:?}", sol.status);
    eprintln!("allocations of one Clarabel solve of Fig. 7 (79 nodes): {allocations}");
    assert!(allocations > 0);
}
