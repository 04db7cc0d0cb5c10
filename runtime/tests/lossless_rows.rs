//! The lossless emission engine (`runtime::lossless::rows`) driven by a hand-written mission,
//! without the compiler: the seam an emitted crate implements. Açıkmeşe & Ploen (2007) Fig. 7
//! (4° glide slope) at tf = 78 s, dt = 1 s, checked against the independent solution of
//! ../shared/refs/cases.md (398.22 kg at 78 s) and against the mission's own constraints at
//! the nodes.

#[path = "support/fig7_lossless.rs"]
mod fig7_lossless;

use fig7_lossless::*;
use runtime::lossless::band::Params;
use runtime::lossless::drive::NodeData;
use runtime::lossless::linear::{FormBuf, Lins};
use runtime::lossless::rows::{
    self, Boundary, LosslessMission, LowerBound, LowerError, Options, Side, Template, PER_NODE,
};
use runtime::lossless::step::{Grid, Scheme};
use runtime::lossless::{Engine, MissionFill, Request, Verdict};
use runtime::Settings;

fn at(x: &[f64], k: usize, offset: usize) -> f64 {
    x[k * PER_NODE + offset]
}

#[test]
fn fig7_through_the_seam_meets_the_independent_fuel_and_its_own_constraints() {
    let mission = Fig7::new();
    // The fill the compiler and emitted crates use, on a grid of `step = 1 s`.
    let fill = MissionFill::new(
        &mission,
        Grid::Step(1.0),
        Options {
            scheme: Scheme::Trapezoid,
            scaling: true,
            lower_bound: LowerBound::Taylor,
        },
    );
    let settings = Settings {
        iterative_refinement_enable: false,
        ..Settings::default()
    };
    let mut engine = Engine::new(fill, settings, 0.0);
    let tf = 78.0;
    let nodes = 79;
    let first = engine.evaluate(tf, 0, &[], false).expect("fills");
    assert_eq!(first.verdict, Verdict::Solved, "{:?}", first.status);
    let fuel = |x: &[f64]| M_WET - at(x, nodes - 1, 6).exp();
    let (run, recentring, outer) = engine
        .refine(tf, 0, &[], first, |r| Some(fuel(&r.x)))
        .expect("fills");
    assert!(run.status.has_solution());
    assert!(recentring.settled, "{recentring:?}");
    assert_eq!(engine.rebuilds, 1, "one structure for one node count");
    let x = &run.x;
    let used = fuel(x);

    // refs/cases.md: an independent solution at dt = 1 s uses 398.22 kg at 78 s; the
    // trapezoid's −Δt²/12 term (discretize's docs) and the solvers' tolerances move it by
    // about 0.1 kg, so 0.2 kg (0.05 %).
    assert!((used - 398.22).abs() < 0.2, "fuel {used} kg");
    // The relaxation (outer approximation) bounds the fuel from below.
    let outer_fuel = fuel(&outer.x);
    assert!(outer_fuel <= used + 1e-6, "outer {outer_fuel} vs {used}");
    // Regression guard (a self-value, not a reference): the compiler's in-process solve of
    // missions/acikmese2007_fig7.descent, which fills through this same engine, reported
    // 398.1276583909805 kg at 78 s before the engine moved into runtime.
    assert!(
        (used - 398.1276583909805).abs() < 1e-6 * 398.0,
        "regression guard: {used}"
    );

    // The mission's own constraints at the nodes, on the physical variables.
    let tan = GLIDE_SLOPE_DEG.to_radians().tan();
    for k in 0..nodes {
        let m = at(x, k, 6).exp();
        let u: Vec<f64> = (7..10).map(|i| at(x, k, i)).collect();
        let sigma = at(x, k, 10);
        let thrust = m * u.iter().map(|u| u * u).sum::<f64>().sqrt();
        // Lossless: ‖u‖ = σ, and ρ1 ≤ ‖T‖ ≤ ρ2, to the solver's tolerance.
        assert!(
            (sigma * m - thrust).abs() <= 1e-4 * rho2(),
            "{k}: relaxation"
        );
        assert!(
            thrust >= rho1() * (1.0 - 1e-4) && thrust <= rho2() * (1.0 + 1e-4),
            "{k}: thrust {thrust} N"
        );
        assert!(
            (M_DRY * (1.0 - 1e-9)..=M_WET * (1.0 + 1e-9)).contains(&m),
            "{k}: mass {m}"
        );
        let (h, d) = (at(x, k, 0), at(x, k, 1).hypot(at(x, k, 2)));
        assert!(
            h >= tan * d - 1e-4,
            "{k}: glide slope, altitude {h} m at {d} m"
        );
    }
    for i in 0..3 {
        assert!((at(x, 0, i) - R0[i]).abs() < 1e-5);
        assert!((at(x, 0, 3 + i) - V0[i]).abs() < 1e-5);
        assert!(at(x, nodes - 1, i).abs() < 1e-5);
        assert!(at(x, nodes - 1, 3 + i).abs() < 1e-5);
    }
    assert!((at(x, 0, 6).exp() - M_WET).abs() < 1e-6);
}

#[test]
fn a_form_the_mission_cannot_give_is_a_constraint_error_not_a_panic() {
    struct Broken(Fig7);
    impl LosslessMission for Broken {
        fn template(&self) -> &Template {
            self.0.template()
        }
        fn params(&self) -> Option<Params> {
            self.0.params()
        }
        fn initial_value(&self, s: Boundary) -> Option<[f64; 3]> {
            self.0.initial_value(s)
        }
        fn lin(&self, _: usize, _: Side, _: f64, _: f64, _: &mut Lins) -> Option<()> {
            None
        }
        fn form(&self, i: usize, s: Side, t: f64, tf: f64, out: &mut FormBuf) -> Option<()> {
            self.0.form(i, s, t, tf, out)
        }
        fn mass_bound(&self, i: usize) -> Option<f64> {
            self.0.mass_bound(i)
        }
        fn final_mass_floor(&self) -> Option<f64> {
            self.0.final_mass_floor()
        }
        fn goal_at_final_mass(&self, g: usize, a: f64, b: f64, tf: f64) -> Option<f64> {
            self.0.goal_at_final_mass(g, a, b, tf)
        }
        fn goal_form(&self, g: usize, tf: f64, out: &mut FormBuf) -> Option<()> {
            self.0.goal_form(g, tf, out)
        }
        fn final_value(&self, s: Boundary) -> Option<[f64; 3]> {
            self.0.final_value(s)
        }
        fn final_mass_bounds(&self) -> Vec<f64> {
            self.0.final_mass_bounds()
        }
        fn goal_value(&self, g: usize, d: &NodeData, tf: f64) -> Option<f64> {
            self.0.goal_value(g, d, tf)
        }
    }
    let m = Broken(Fig7::new());
    let options = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };
    let r = Request {
        tf: 78.0,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation: runtime::lossless::Approximation::Inner { centre: None },
    };
    match rows::Structure::build_filled(&m, 79, options, &r) {
        Err(LowerError::Constraint {
            constraint,
            message,
        }) => {
            assert_eq!(constraint, INITIAL_R);
            assert!(message.contains("not affine"), "{message}");
        }
        other => panic!("expected a constraint error, got {:?}", other.map(|_| ())),
    }
}
