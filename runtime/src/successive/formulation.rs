//! The data of an SCvx subproblem, as plain data: the pieces (node-local expressions whose
//! values and Jacobians the subproblem reads) and, in their terms, the constraint rows, the
//! objective and the bounds of earlier lexicographic stages.
//!
//! Terminology:
//! - *Context*: which node a variable refers to when a row is written at node k: the current
//!   node ([`Ctx::Cur`]), the next one ([`Ctx::Next`], for `rate(e)`), the last
//!   ([`Ctx::Final`], inside `final(…)`) or the first ([`Ctx::Init`], inside `initial(…)`).
//! - *Piece*: an expression of the variables of every context, of the mission's inputs, tf and
//!   Δt, and of t. All pieces are the `der`s of dummy states of one extended model (the model's
//!   states and controls once per context), so a [`Dynamics`] of that model evaluates every
//!   piece and its Jacobian at once: the tape interpreter in process, generated code in an
//!   emitted solver ([`PieceTape::with_dynamics`]).
//! - *Row spec*: one user constraint normalized to `Σ coef·term ≤ 0` (or `= 0`) at a set of
//!   nodes, exact (a cone) or linearized about the reference with a penalized buffer.
//!
//! The compiler makes these from the IR (`compiler::successive::formulate`, which builds the
//! pieces' tape); the subproblem ([`super::subproblem`]) only reads them.

use crate::dynamics::{Dynamics, Jacobians, TapeDynamics};
use crate::lossless::step::{in_window, Window};

/// Node contexts of the extended model, in block order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Ctx {
    Cur = 0,
    Next = 1,
    Final = 2,
    Init = 3,
}

pub const CONTEXTS: usize = 4;

impl Ctx {
    /// The context of block `i` of the extended model (`Init` from 3 on).
    pub fn of_block(i: usize) -> Ctx {
        match i {
            0 => Ctx::Cur,
            1 => Ctx::Next,
            2 => Ctx::Final,
            _ => Ctx::Init,
        }
    }
}

/// `(context, is_control, flat index, index among the structural nonzeros of the pieces'
/// A or B)`.
pub type JacEntry = (Ctx, bool, usize, usize);

/// Every piece, evaluated through the [`Dynamics`] of the extended model whose dummy states
/// have the pieces as `der`s.
#[derive(Debug, Clone)]
pub struct PieceTape<D = TapeDynamics> {
    dynamics: D,
    out: Jacobians,
    /// Flattened states / controls of the mission's model.
    pub n_x: usize,
    pub n_u: usize,
    /// Offset and length of each piece in the dummy block.
    pub pieces: Vec<(usize, usize)>,
    /// Per piece component: structural Jacobian entries (from the patterns of the dynamics).
    pub jac: Vec<Vec<Vec<JacEntry>>>,
    x_ext: Vec<f64>,
    u_ext: Vec<f64>,
}

impl<D: Dynamics> PieceTape<D> {
    /// The pieces of a model of `n_x` states and `n_u` controls, evaluated by `dynamics` of the
    /// extended model ([`CONTEXTS`] copies of the states, then the dummy states whose `der`s
    /// are the pieces, at `pieces`' (offset, length); [`CONTEXTS`] copies of the controls).
    /// The Jacobian entries come from the structural patterns of `dynamics`. `None` if the
    /// layout does not fit its dimensions.
    pub fn new(
        dynamics: D,
        n_x: usize,
        n_u: usize,
        pieces: Vec<(usize, usize)>,
    ) -> Option<PieceTape<D>> {
        let (nx_ext, nu_ext) = (dynamics.n_x(), dynamics.n_u());
        let (asp, bsp) = (dynamics.a_sparsity(), dynamics.b_sparsity());
        let fits = n_x > 0
            && nu_ext == CONTEXTS * n_u
            && asp.len() == nx_ext * nx_ext
            && bsp.len() == nx_ext * nu_ext
            && pieces
                .iter()
                .all(|&(off, len)| off >= CONTEXTS * n_x && off + len <= nx_ext);
        if !fits {
            return None;
        }
        // Index of each entry among the nonzeros (row-major), as Dynamics::jacobians writes them.
        let rank = |pattern: &[bool]| {
            let mut next = 0;
            pattern
                .iter()
                .map(|&nz| {
                    let r = next;
                    next += usize::from(nz);
                    r
                })
                .collect::<Vec<_>>()
        };
        let (a_rank, b_rank) = (rank(asp), rank(bsp));
        let mut jac = Vec::with_capacity(pieces.len());
        for &(off, len) in &pieces {
            let mut per = Vec::with_capacity(len);
            for c in 0..len {
                let row = off + c;
                let mut entries = Vec::new();
                for col in 0..CONTEXTS * n_x {
                    if asp[row * nx_ext + col] {
                        let k = a_rank[row * nx_ext + col];
                        entries.push((Ctx::of_block(col / n_x), false, col % n_x, k));
                    }
                }
                for col in 0..CONTEXTS * n_u {
                    if bsp[row * nu_ext + col] {
                        let k = b_rank[row * nu_ext + col];
                        entries.push((Ctx::of_block(col / n_u), true, col % n_u, k));
                    }
                }
                per.push(entries);
            }
            jac.push(per);
        }
        Some(PieceTape {
            out: Jacobians::for_dynamics(&dynamics),
            x_ext: vec![0.0; nx_ext],
            u_ext: vec![0.0; nu_ext],
            dynamics,
            n_x,
            n_u,
            pieces,
            jac,
        })
    }

    /// The extended model's dynamics.
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    /// The same pieces evaluated by `dynamics` (e.g. generated from the tape of
    /// `self.dynamics()`); `None` if its dimensions or Jacobian patterns are not those of the
    /// current dynamics.
    pub fn with_dynamics<E: Dynamics>(self, dynamics: E) -> Option<PieceTape<E>> {
        let t = &self.dynamics;
        let same = (dynamics.n_x(), dynamics.n_u(), dynamics.n_p()) == (t.n_x(), t.n_u(), t.n_p())
            && dynamics.a_sparsity() == t.a_sparsity()
            && dynamics.b_sparsity() == t.b_sparsity();
        same.then(|| PieceTape {
            out: Jacobians::for_dynamics(&dynamics),
            dynamics,
            n_x: self.n_x,
            n_u: self.n_u,
            pieces: self.pieces,
            jac: self.jac,
            x_ext: self.x_ext,
            u_ext: self.u_ext,
        })
    }

    /// Evaluates every piece with the given node values of each context (`x[ctx]`, `u[ctx]`),
    /// params `p` (mission inputs, then tf, Δt) and time `t`.
    pub fn eval(&mut self, x: [&[f64]; CONTEXTS], u: [&[f64]; CONTEXTS], p: &[f64], t: f64) {
        let (n, m) = (self.n_x, self.n_u);
        for c in 0..CONTEXTS {
            self.x_ext[c * n..(c + 1) * n].copy_from_slice(x[c]);
            self.u_ext[c * m..(c + 1) * m].copy_from_slice(u[c]);
        }
        self.dynamics
            .jacobians(&self.x_ext, &self.u_ext, p, t, &mut self.out);
    }

    /// Value of component `c` of piece `i` after [`PieceTape::eval`].
    pub fn value(&self, i: usize, c: usize) -> f64 {
        let (off, len) = self.pieces[i];
        self.out.f[off + c.min(len.saturating_sub(1))]
    }

    /// Jacobian entry `k` (the 4th field of a [`JacEntry`]: its index among the nonzeros of the
    /// pieces' A or B) of a component of a piece, w.r.t. a control or a state.
    pub fn partial(&self, control: bool, k: usize) -> f64 {
        if control {
            self.out.b[k]
        } else {
            self.out.a[k]
        }
    }

    pub fn len(&self, i: usize) -> usize {
        self.pieces[i].1
    }
}

/// A term of a row spec: `coef · piece` (component-wise) or `coef · ‖piece‖`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PTerm {
    pub coef: f64,
    pub piece: usize,
    pub norm: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RowSpec {
    /// Index into the mission's constraints (its rows' tag is `RowTag::Constraint` of this).
    pub constraint: usize,
    pub eq: bool,
    pub terms: Vec<PTerm>,
    /// Kept exactly (a cone); otherwise linearized with a buffer.
    pub exact: bool,
    pub nodes: Vec<usize>,
    /// Number of scalar rows per node (vector constraints are component-wise).
    pub rows: usize,
    /// Integrand terms: the row also holds `∫ Σ coef · piece dt`, by the trapezoid rule on
    /// the nodes (`integral(norm(T)) <= 300 kN*s`).
    pub integral: Vec<PTerm>,
}

/// Where a row spec holds, as a function of the grid: the rule `compiler::successive::formulate`
/// applies to a constraint's `at` (and to which nodes it reads), kept so that a formulation
/// can be made at another node count and tf without the IR (an emitted crate under a tf
/// search on a `step` grid, where each tf has its own node count).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RowNodes {
    /// The first node: `initial(…)`, and a path constraint that reads no node's variables.
    First,
    /// The last node: `final(…)`.
    Last,
    /// A path constraint: every node whose time t = tf·k/(N − 1) lies in the window
    /// ([`in_window`]), the last node left out when the row reads the next node (`rate(e)`).
    Window { window: Window, next: bool },
}

impl RowNodes {
    /// The nodes (ascending) of a grid of `nodes` uniform nodes over [0, `tf`].
    pub fn at(self, nodes: usize, tf: f64) -> Vec<usize> {
        let last = nodes.saturating_sub(1);
        match self {
            RowNodes::First => vec![0],
            RowNodes::Last => vec![last],
            RowNodes::Window { window, next } => (0..nodes)
                .filter(|&k| in_window(window, k, nodes, tf))
                .filter(|&k| !next || k < last)
                .collect(),
        }
    }
}

/// `sign · objective = sigma · tf + Σ endpoint terms + ∫ Σ integral terms dt`, minimized.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectiveSpec {
    pub sigma: f64,
    pub endpoint: Vec<PTerm>,
    pub integral: Vec<PTerm>,
    /// +1 to minimize, −1 to maximize.
    pub sign: f64,
}

/// An earlier lexicographic stage kept near its optimum: `objective ≤ bound` (both times the
/// stage's sign, so a `maximize` stage is bounded below).
#[derive(Debug, Clone, PartialEq)]
pub struct StageBound {
    pub objective: ObjectiveSpec,
    pub bound: f64,
    /// Index of the stage (into [`Formulation::stages`]).
    pub stage: usize,
}

/// Everything the subproblem needs from the mission.
#[derive(Clone)]
pub struct Formulation<D = TapeDynamics> {
    pub tape: PieceTape<D>,
    pub rows: Vec<RowSpec>,
    /// The objective of the stage being solved.
    pub objective: ObjectiveSpec,
    /// Every lexicographic stage's objective, in order (`minimize a then minimize b`); empty
    /// without an objective.
    pub stages: Vec<ObjectiveSpec>,
    /// The earlier stages, each kept within its tolerance of its optimum.
    pub stage_bounds: Vec<StageBound>,
    pub nodes: usize,
    pub free_time: bool,
    /// tf guess (free time) or the fixed tf.
    pub tf: f64,
    pub tf_bounds: Option<(f64, f64)>,
    /// Every `der` is affine in the states and controls (`t`, `tf` and inputs count as
    /// constants): the discretization's linearization is the model itself.
    pub dynamics_affine: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lossless::step::TimePoint;

    fn window(start: TimePoint, end: TimePoint, next: bool) -> RowNodes {
        RowNodes::Window {
            window: Window { start, end },
            next,
        }
    }

    /// The node sets by hand: on 13 nodes over 24 s the nodes are 2 s apart (t = 2k).
    #[test]
    fn row_nodes_follow_the_node_count_and_tf() {
        use TimePoint::{Fraction, Seconds};
        assert_eq!(RowNodes::First.at(13, 24.0), [0]);
        assert_eq!(RowNodes::Last.at(13, 24.0), [12]);
        assert_eq!(RowNodes::Last.at(16, 30.0), [15]);
        // 80 % .. 100 % of 24 s: t ≥ 19.2 s, nodes 10, 11, 12; of 30 s on 16 nodes: t ≥ 24 s,
        // nodes 12 to 15 (the end included to 1e-9 of tf).
        let late = window(Fraction(0.8), Fraction(1.0), false);
        assert_eq!(late.at(13, 24.0), [10, 11, 12]);
        assert_eq!(late.at(16, 30.0), [12, 13, 14, 15]);
        // A row that reads the next node stops one short of the last.
        let late_rate = window(Fraction(0.8), Fraction(1.0), true);
        assert_eq!(late_rate.at(13, 24.0), [10, 11]);
        // 0 s .. 5 s: t = 0, 2, 4 on a 2 s step whatever tf; on a fixed 20 nodes the nodes move
        // with tf (Δt = tf / 19: 2 s at 38 s, 1 s at 19 s).
        let early = window(Seconds(0.0), Seconds(5.0), false);
        assert_eq!(early.at(13, 24.0), [0, 1, 2]);
        assert_eq!(early.at(21, 40.0), [0, 1, 2]);
        assert_eq!(early.at(20, 38.0), [0, 1, 2]);
        assert_eq!(early.at(20, 19.0), [0, 1, 2, 3, 4, 5]);
    }
}
