//! Test fixtures of the SCvx subproblem and its drive: rest to rest over a unit distance with
//! |a| ≤ 1 on the double integrator.

use crate::dynamics::TapeDynamics;
use crate::successive::formulation::PieceTape;
use crate::successive::subproblem::{Blocks, TrustRegion, Weights};
use crate::tape::{DynamicsTape, TapeBuilder, VarLayout};

/// ẋ = [v, a]: position, velocity; control a.
pub(crate) fn double_integrator() -> DynamicsTape {
    let mut b = TapeBuilder::new(2, 1, 0);
    let v = b.state(1);
    let a = b.control(0);
    b.dynamics(&[v, a]).unwrap()
}

/// The pieces of rest-to-rest over a unit distance with |a| ≤ 1, as the compiler's
/// `successive::pieces::build` lays them out: the extended model's states are
/// `[p, v]` per context (Cur, Next, Final, Init), then the pieces `[p, v]` at Init,
/// `[p − 1, v]` at Final, `a − 1` and `−a − 1`; its params tf, Δt.
pub(crate) fn rest_to_rest_pieces() -> DynamicsTape {
    let mut b = TapeBuilder::new(4 * 2 + 6, 4, 2);
    let zero = b.constant(0.0);
    let one = b.constant(1.0);
    let (p_final, v_final) = (b.state(4), b.state(5));
    let (p_init, v_init) = (b.state(6), b.state(7));
    let a = b.control(0);
    let p_off = b.sub(p_final, one);
    let a_hi = b.sub(a, one);
    let minus_a = b.neg(a);
    let a_lo = b.sub(minus_a, one);
    let mut f = vec![zero; 8];
    f.extend([p_init, v_init, p_off, v_final, a_hi, a_lo]);
    b.dynamics(&f).unwrap()
}

/// [`rest_to_rest_pieces`] through the tape interpreter, with its pieces' layout.
pub(crate) fn tape_pieces() -> PieceTape {
    PieceTape::new(
        TapeDynamics::new(&rest_to_rest_pieces()),
        2,
        1,
        vec![(8, 2), (10, 2), (12, 1), (13, 1)],
    )
    .unwrap()
}

/// The double integrator's blocks: states p, v; control a.
pub(crate) fn blocks() -> Blocks {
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

/// The straight line in p at rest over `nodes` nodes (node-major [p, v]).
pub(crate) fn straight_line(nodes: usize) -> Vec<f64> {
    (0..nodes)
        .flat_map(|k| [k as f64 / (nodes - 1) as f64, 0.0])
        .collect()
}

/// The compiler's default weights at `trust_region = 1`.
pub(crate) fn weights() -> Weights {
    Weights {
        virtual_control: 1e4,
        trust: 1e-4,
        sigma: 1e-2,
        region: TrustRegion::Quadratic,
    }
}
