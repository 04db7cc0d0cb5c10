//! An SCvx iteration on a kept subproblem allocates what Clarabel's own solve allocates and
//! nothing else: re-linearizing (the discretizer's kept workspaces), emitting the rows'
//! values into the kept program (the emission's scratch buffers, kept in the subproblem from
//! its build), Clarabel's data update, the solve into the kept `Solution`, the merit's
//! propagations, accepting or rejecting, and the loop's records (allocated once per run).
//!
//! Counted by a global allocator on this thread, iteration by iteration, through a wrapper
//! of the subproblem that also runs a bare Clarabel solve of each subproblem first (the
//! floor) — which the test checks changes nothing: the wrapped loop ends bit for bit where an
//! unwrapped twin does. The one other allocation an iteration may make is named and counted
//! apart: a discretization or propagation long enough to spread over threads spawns them
//! (`Discretizer::threaded_calls`; the cost of one such call is measured here too).
//!
//! The problem: minimum time and then minimum effort, rest to rest over a unit distance
//! under quadratic drag (`ẋ = [v, a − 0.1 v²]`), with a norm in the objective and in a
//! constraint (one shared cone per node), a linearized (buffered) final condition, an
//! integral constraint and each trust region: every path of the emission.

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::counted;
use runtime::dynamics::TapeDynamics;
use runtime::foh::Hold;
use runtime::scvx::{self, ScvxSettings};
use runtime::successive::{
    measure, Blocks, Formulation, ObjectiveSpec, PTerm, PieceTape, RowSpec, Subproblem,
    TrustRegion, Weights,
};
use runtime::tape::{DynamicsTape, TapeBuilder, VarLayout};
use runtime::Settings;

const NODES: usize = 21;

/// ẋ = [v, a − 0.1 v²].
fn model() -> DynamicsTape {
    let mut b = TapeBuilder::new(2, 1, 0);
    let v = b.state(1);
    let a = b.control(0);
    let vv = b.mul(v, v);
    let c = b.constant(0.1);
    let drag = b.mul(c, vv);
    let dv = b.sub(a, drag);
    b.dynamics(&[v, dv]).expect("the model's tape")
}

/// The pieces, laid out as the compiler's `successive::pieces::build` does: the extended
/// model's states `[p, v]` per context (Cur, Next, Final, Init), then the pieces `[p, v]` at
/// Init, `[p − 1, v]` at Final, `a − 1`, `−a − 1` and the constant `−4`; params tf, Δt.
fn pieces() -> PieceTape {
    let mut b = TapeBuilder::new(4 * 2 + 7, 4, 2);
    let zero = b.constant(0.0);
    let one = b.constant(1.0);
    let minus_four = b.constant(-4.0);
    let (p_final, v_final) = (b.state(4), b.state(5));
    let (p_init, v_init) = (b.state(6), b.state(7));
    let a = b.control(0);
    let p_off = b.sub(p_final, one);
    let a_hi = b.sub(a, one);
    let minus_a = b.neg(a);
    let a_lo = b.sub(minus_a, one);
    let mut f = vec![zero; 8];
    f.extend([p_init, v_init, p_off, v_final, a_hi, a_lo, minus_four]);
    let tape = b.dynamics(&f).expect("the pieces' tape");
    PieceTape::new(
        TapeDynamics::new(&tape),
        2,
        1,
        vec![(8, 2), (10, 2), (12, 1), (13, 1), (14, 1)],
    )
    .expect("the pieces' layout fits")
}

fn term(coef: f64, piece: usize, norm: bool) -> PTerm {
    PTerm { coef, piece, norm }
}

fn formulation() -> Formulation {
    let row = |constraint, eq, exact, terms, nodes, rows, integral| RowSpec {
        constraint,
        eq,
        terms,
        exact,
        nodes,
        rows,
        integral,
    };
    let all: Vec<usize> = (0..NODES).collect();
    let minimum_time = ObjectiveSpec {
        sigma: 1.0,
        sign: 1.0,
        integral: vec![term(0.01, 2, true)],
        ..ObjectiveSpec::default()
    };
    let minimum_effort = ObjectiveSpec {
        sign: 1.0,
        integral: vec![term(1.0, 2, true)],
        ..ObjectiveSpec::default()
    };
    Formulation {
        tape: pieces(),
        rows: vec![
            // At rest at 0; at rest at 1 (linearized: a buffered equality).
            row(0, true, true, vec![term(1.0, 0, false)], vec![0], 2, vec![]),
            row(
                1,
                true,
                false,
                vec![term(1.0, 1, false)],
                vec![NODES - 1],
                2,
                vec![],
            ),
            // 0.5 |a − 1| + (−a − 1) ≤ 0 (a ≥ −1/3) and a ≤ 1 at every node.
            row(
                2,
                false,
                true,
                vec![term(0.5, 2, true), term(1.0, 3, false)],
                all.clone(),
                1,
                vec![],
            ),
            row(3, false, true, vec![term(1.0, 2, false)], all, 1, vec![]),
            // ∫ |a − 1| dt ≤ 4 (inactive: about tf).
            row(
                4,
                false,
                true,
                vec![term(1.0, 4, false)],
                vec![0],
                1,
                vec![term(1.0, 2, true)],
            ),
        ],
        stages: vec![minimum_time.clone(), minimum_effort],
        objective: minimum_time,
        stage_bounds: Vec::new(),
        nodes: NODES,
        free_time: true,
        tf: 3.0,
        tf_bounds: None,
        dynamics_affine: false,
    }
}

fn blocks() -> Blocks {
    let block = |name: &str, offset| VarLayout {
        name: name.into(),
        offset,
        len: 1,
    };
    Blocks {
        states: vec![block("p", 0), block("v", 1)],
        controls: vec![block("a", 0)],
    }
}

/// The straight line in p at rest, controls `a`.
fn reference(a: f64) -> (Vec<f64>, Vec<f64>) {
    let x = (0..NODES)
        .flat_map(|k| [k as f64 / (NODES - 1) as f64, 0.0])
        .collect();
    (x, vec![a; NODES])
}

fn subproblem(region: TrustRegion) -> Subproblem {
    let weights = Weights {
        virtual_control: 1e4,
        trust: 1e-4,
        sigma: 1e-2,
        region,
    };
    let (x, u) = reference(0.0);
    Subproblem::new(
        formulation(),
        TapeDynamics::new(&model()),
        blocks(),
        Vec::new(),
        x,
        u,
        Hold::FirstOrder,
        weights,
        Settings::default(),
    )
    .expect("the subproblem builds")
}

/// Runs the loop on `sp` measured and on an unwrapped twin: the same iterations and the same
/// final reference bit for bit (the floor's bare solves change nothing). Prints and checks
/// the measurement: every iteration allocates its floor, and `threaded_call` per threaded
/// discretization or propagation, and nothing else.
fn measured_run(what: &str, sp: &mut Subproblem, twin: &mut Subproblem, threaded_call: u64) {
    let settings = ScvxSettings::default();
    let (outcome, measured) = measure::run(sp, &settings, counting_alloc::total);
    let plain = scvx::run(twin, &settings);
    assert_eq!(outcome.status, plain.status, "{what}");
    assert_eq!(outcome.records.len(), plain.records.len(), "{what}");
    assert_eq!(
        (&sp.x, &sp.u, sp.sigma.to_bits()),
        (&twin.x, &twin.u, twin.sigma.to_bits()),
        "{what}"
    );
    assert!(!outcome.records.is_empty(), "{what}: {:?}", outcome.status);
    eprintln!("{what}: {:?}; {}", outcome.status, measured.summary());
    // The floor is counted: Clarabel's solve allocates (docs/emit.md, "Allocations").
    assert!(measured.iterations[1..].iter().all(|it| it.floor > 0));
    if let Err(e) = measured.check(threaded_call) {
        panic!("{what}: {e}");
    }
}

#[test]
fn an_scvx_iteration_allocates_only_clarabels_solve() {
    let threaded_call = measure::threaded_call_allocations(
        &subproblem(TrustRegion::Quadratic),
        counting_alloc::total,
    );
    eprintln!("a threaded discretization or propagation allocates at most {threaded_call} times");
    for region in [
        TrustRegion::Quadratic,
        TrustRegion::L1,
        TrustRegion::Hard(0.5),
    ] {
        let mut sp = subproblem(region);
        let mut twin = subproblem(region);
        // A first run about the build's reference: its first solve allocates the kept
        // solution, its first parallel calls measure how long they take.
        scvx::run(&mut sp, &ScvxSettings::default());
        scvx::run(&mut twin, &ScvxSettings::default());
        // A restart about another reference (the structure and the storage kept), then the
        // loop there.
        let (x, u) = reference(0.5);
        for s in [&mut sp, &mut twin] {
            let (restarted, n) = counted(|| s.restart(&[], &x, &u, 2.5));
            restarted.expect("restarts");
            eprintln!("{region:?}: a restart allocates {n}");
        }
        measured_run(
            &format!("{region:?}, restarted"),
            &mut sp,
            &mut twin,
            threaded_call,
        );
        // The second lexicographic stage (an earlier stage's bound in the program), built, run
        // once and restarted after the first stage: its loop allocates the same way.
        let model = || TapeDynamics::new(&model());
        let (mut next, _) = sp.next_stage(model(), 1, 1e-3, None).expect("stage 2");
        let (mut next_twin, _) = twin.next_stage(model(), 1, 1e-3, None).expect("stage 2");
        scvx::run(&mut next, &ScvxSettings::default());
        scvx::run(&mut next_twin, &ScvxSettings::default());
        next.restart_stage(&sp, 1e-3, None).expect("restarts");
        next_twin
            .restart_stage(&twin, 1e-3, None)
            .expect("restarts");
        measured_run(
            &format!("{region:?}, stage 2"),
            &mut next,
            &mut next_twin,
            threaded_call,
        );
    }
}
