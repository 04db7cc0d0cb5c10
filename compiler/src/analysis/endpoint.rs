//! Evaluation of expressions that use `initial(…)`, `final(…)` and `integral(…)` on a whole
//! discrete trajectory (objectives, post-solve constraint checks, scalar outputs).

use super::deps::Deps;
use crate::analysis::eval::{eval, EvalError, Point};
use crate::ir::{Dim, ExprArena, ExprId, Node, Tensor};

/// A discrete trajectory in physical variables: states and controls at every node.
#[derive(Debug, Clone, Copy)]
pub struct Nodes<'a> {
    pub states: &'a [Vec<Tensor>],
    pub controls: &'a [Vec<Tensor>],
    pub times: &'a [f64],
    pub tf: f64,
    pub inputs: &'a [Tensor],
}

impl Nodes<'_> {
    fn point(&self, k: usize) -> Point<'_> {
        Point {
            states: &self.states[k],
            controls: &self.controls[k],
            t: self.times[k],
            tf: self.tf,
            inputs: self.inputs,
        }
    }
}

/// Value of `e` at node `k` (so `initial`/`final` refer to the first/last node).
pub fn eval_at(
    arena: &ExprArena,
    deps: &[Deps],
    e: ExprId,
    nodes: &Nodes,
    k: usize,
) -> Result<Tensor, EvalError> {
    let last = nodes.times.len().checked_sub(1).ok_or(EvalError::Unbound)?;
    let d = deps.get(e.0 as usize).copied().unwrap_or_default();
    if !d.endpoint && !d.aggregate {
        return eval(arena, e, &nodes.point(k.min(last)));
    }
    let node = arena.node(e).clone();
    let mut scratch = ExprArena::default();
    let child = |x: ExprId, scratch: &mut ExprArena| -> Result<ExprId, EvalError> {
        let v = eval_at(arena, deps, x, nodes, k)?;
        Ok(scratch.constant(v, Dim::NONE))
    };
    let folded = match node {
        Node::Initial(a) => return eval_at(arena, deps, a, nodes, 0),
        Node::Final(a) => return eval_at(arena, deps, a, nodes, last),
        Node::Integral(a) => {
            // Trapezoid over the nodes.
            let mut acc: Option<Tensor> = None;
            for j in 0..last {
                let h = nodes.times[j + 1] - nodes.times[j];
                let p = eval_at(arena, deps, a, nodes, j)?;
                let q = eval_at(arena, deps, a, nodes, j + 1)?;
                let s = acc.get_or_insert_with(|| Tensor {
                    shape: p.shape,
                    data: vec![0.0; p.data.len()],
                });
                for i in 0..s.data.len() {
                    s.data[i] += 0.5 * h * (p.data[i] + q.data[i]);
                }
            }
            return acc.ok_or(EvalError::NeedsTrajectory);
        }
        // The forward difference to the next node, as successive convexification discretizes
        // it (0 at the last node).
        Node::Rate(a) => {
            let next = (k + 1).min(last);
            let p = eval_at(arena, deps, a, nodes, k.min(last))?;
            let q = eval_at(arena, deps, a, nodes, next)?;
            let h = nodes.times[next] - nodes.times[k.min(last)];
            let data = p
                .data
                .iter()
                .zip(&q.data)
                .map(|(p, q)| if h > 0.0 { (q - p) / h } else { 0.0 })
                .collect();
            return Ok(Tensor {
                shape: p.shape,
                data,
            });
        }
        Node::Unary(op, a) => {
            let a = child(a, &mut scratch)?;
            Node::Unary(op, a)
        }
        Node::Table(t, a) => {
            let a = child(a, &mut scratch)?;
            Node::Table(t, a)
        }
        Node::Binary(op, a, b) => {
            let a = child(a, &mut scratch)?;
            let b = child(b, &mut scratch)?;
            Node::Binary(op, a, b)
        }
        Node::Select(a, ix) => {
            let a = child(a, &mut scratch)?;
            Node::Select(a, ix)
        }
        Node::Stack(items) => {
            let mut out = Vec::with_capacity(items.len());
            for it in items {
                out.push(child(it, &mut scratch)?);
            }
            Node::Stack(out)
        }
        _ => return eval(arena, e, &nodes.point(k.min(last))),
    };
    let data = arena.get(e);
    let id = scratch.intern(folded, data.shape, data.dim);
    eval(&scratch, id, &Point::EMPTY)
}
