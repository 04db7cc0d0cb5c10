//! Affine and second-order-cone forms of IR expressions in the lossless variables.
//!
//! Terminology: a [`Lin`] is one scalar affine function `Σ cᵢ xᵢ + c₀` of decision variables,
//! where each variable is a [`VarRef`]: a lossless slot (`r`, `v`, `z = ln m`, `u = T/m`, `σ`) at
//! a node selected relative to the node being lowered ([`NodeSel`]). A [`Form`] is a scalar
//! `affine + Σ cᵢ‖Aᵢ‖` with `cᵢ ≥ 0` (convex) or `−…` (concave): what a second-order cone
//! can hold. Coefficients are numbers: forms are rebuilt at every fill from the current inputs,
//! `t` and `tf`, so that only values change between solves.

use crate::analysis::eval::{eval, Point};
use crate::ir::{BinaryOp, ExprArena, ExprId, Node, Shape, Tensor, UnaryOp};

/// The forms themselves are runtime data (an emitted solver hands the same ones over).
pub use runtime::lossless::linear::{Form, Lin, NodeSel, Slot, VarRef};

/// Why an expression is not affine in the lossless variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotAffine {
    /// The mass appears (it is `e^z` in the lossless variables).
    Mass,
    /// The thrust appears where it cannot be divided by the mass.
    Thrust,
    /// A product, quotient or function of decision variables.
    Nonlinear,
    /// `integral(…)`, `rate(…)` or a state/control the lossless model does not know.
    Unsupported,
}

/// The lossless model's state and control indices, and how to read `T`.
#[derive(Debug, Clone, Copy)]
pub struct Env<'a> {
    pub arena: &'a ExprArena,
    pub inputs: &'a [Tensor],
    pub r: usize,
    pub v: usize,
    pub m: usize,
    pub thrust: usize,
    /// `true`: the expression is homogeneous in `T` and is read after dividing by the mass, so
    /// `T ↦ u` and `norm(T) ↦ σ` (Açıkmeşe & Ploen 2007, the change of variables of Eq. 20).
    pub thrust_as_u: bool,
    /// `t` at the current node, and `tf`.
    pub t: f64,
    pub tf: f64,
}

type Lins = Vec<Lin>;

fn consts(t: &Tensor) -> Lins {
    t.data.iter().map(|&c| Lin::constant(c)).collect()
}

fn all_const(x: &Lins) -> Option<Tensor> {
    if x.iter().all(Lin::is_constant) {
        Some(Tensor {
            shape: if x.len() == 1 {
                Shape::Scalar
            } else {
                Shape::Vector(x.len())
            },
            data: x.iter().map(|l| l.constant).collect(),
        })
    } else {
        None
    }
}

impl Env<'_> {
    /// Affine form of `e` (row-major components) with variables at `sel`.
    pub fn lin(&self, e: ExprId, sel: NodeSel) -> Result<Lins, NotAffine> {
        let arena = self.arena;
        let data = arena.get(e);
        let var = |slot: fn(u8) -> Slot| -> Lins {
            (0..3)
                .map(|i| {
                    Lin::var(VarRef {
                        slot: slot(i),
                        node: sel,
                    })
                })
                .collect()
        };
        let time = match sel {
            NodeSel::Current => self.t,
            NodeSel::First => 0.0,
            NodeSel::Last => self.tf,
        };
        Ok(match &data.node {
            Node::Const(t) => consts(t),
            Node::Input(i) => consts(self.inputs.get(*i).ok_or(NotAffine::Unsupported)?),
            Node::Time => vec![Lin::constant(time)],
            Node::FinalTime => vec![Lin::constant(self.tf)],
            Node::NormalizedTime => vec![Lin::constant(if self.tf > 0.0 {
                time / self.tf
            } else {
                0.0
            })],
            Node::State(i) if *i == self.r => var(Slot::R),
            Node::State(i) if *i == self.v => var(Slot::V),
            Node::State(i) if *i == self.m => return Err(NotAffine::Mass),
            Node::State(_) => return Err(NotAffine::Unsupported),
            Node::Control(i) if *i == self.thrust && self.thrust_as_u => var(Slot::U),
            Node::Control(i) if *i == self.thrust => return Err(NotAffine::Thrust),
            Node::Control(_) => return Err(NotAffine::Unsupported),
            Node::Initial(a) => self.lin(*a, NodeSel::First)?,
            Node::Final(a) => self.lin(*a, NodeSel::Last)?,
            Node::Integral(_) | Node::Rate(_) => return Err(NotAffine::Unsupported),
            Node::Select(a, ix) => {
                let a = self.lin(*a, sel)?;
                ix.iter()
                    .map(|&i| a.get(i).cloned().ok_or(NotAffine::Unsupported))
                    .collect::<Result<_, _>>()?
            }
            Node::Stack(items) => {
                let mut out = Vec::new();
                for &it in items {
                    out.extend(self.lin(it, sel)?);
                }
                out
            }
            Node::Unary(op, a) => self.unary(*op, *a, sel)?,
            Node::Binary(op, a, b) => self.binary(*op, *a, *b, sel)?,
            // A table of constants and `t` (known at the node) is a constant; of variables it
            // is not affine.
            Node::Table(t, a) => match all_const(&self.lin(*a, sel)?) {
                Some(c) if c.data.len() == 1 => consts(&t.eval(c.data[0])),
                _ => return Err(NotAffine::Nonlinear),
            },
        })
    }

    fn unary(&self, op: UnaryOp, a: ExprId, sel: NodeSel) -> Result<Lins, NotAffine> {
        if op == UnaryOp::Norm && self.thrust_as_u {
            if let Node::Control(i) = self.arena.node(a) {
                if *i == self.thrust {
                    return Ok(vec![Lin::var(VarRef {
                        slot: Slot::Sigma,
                        node: sel,
                    })]);
                }
            }
        }
        let x = self.lin(a, sel)?;
        if op == UnaryOp::Neg {
            return Ok(x.into_iter().map(|l| l.scale(-1.0)).collect());
        }
        if op == UnaryOp::Transpose && matches!(self.arena.shape(a), Shape::Vector(_)) {
            return Ok(x);
        }
        // Any other function: only of constants.
        let c = all_const(&x).ok_or(NotAffine::Nonlinear)?;
        let c = self.reshape(c, self.arena.shape(a));
        let folded = self.fold_unary(op, c)?;
        Ok(consts(&folded))
    }

    fn reshape(&self, mut t: Tensor, shape: Shape) -> Tensor {
        t.shape = shape;
        t
    }

    fn fold_unary(&self, op: UnaryOp, c: Tensor) -> Result<Tensor, NotAffine> {
        let mut ar = ExprArena::default();
        let dim = crate::ir::Dim::NONE;
        let shape = c.shape;
        let k = ar.constant(c, dim);
        let out_shape = match op {
            UnaryOp::Norm => Shape::Scalar,
            _ => shape,
        };
        let e = ar.intern(Node::Unary(op, k), out_shape, dim);
        eval(&ar, e, &Point::EMPTY).map_err(|_| NotAffine::Nonlinear)
    }

    fn binary(&self, op: BinaryOp, a: ExprId, b: ExprId, sel: NodeSel) -> Result<Lins, NotAffine> {
        let sa = self.arena.shape(a);
        let sb = self.arena.shape(b);
        let x = self.lin(a, sel)?;
        let y = self.lin(b, sel)?;
        let broadcast = |x: &Lins, y: &Lins, k: f64| -> Result<Lins, NotAffine> {
            if x.len() == y.len() {
                Ok(x.iter().zip(y).map(|(p, q)| p.clone().add(q, k)).collect())
            } else if y.len() == 1 {
                Ok(x.iter().map(|p| p.clone().add(&y[0], k)).collect())
            } else if x.len() == 1 {
                Ok(y.iter().map(|q| x[0].clone().add(q, k)).collect())
            } else {
                Err(NotAffine::Unsupported)
            }
        };
        match op {
            BinaryOp::Add => broadcast(&x, &y, 1.0),
            BinaryOp::Sub => broadcast(&x, &y, -1.0),
            BinaryOp::Mul => {
                let cx = all_const(&x);
                let cy = all_const(&y);
                match (cx, cy) {
                    (Some(c), _) => self.mul_const_left(c, sa, &y, sb),
                    (_, Some(c)) => {
                        if c.data.len() == 1 {
                            Ok(x.into_iter().map(|l| l.scale(c.data[0])).collect())
                        } else {
                            Err(NotAffine::Nonlinear)
                        }
                    }
                    _ => Err(NotAffine::Nonlinear),
                }
            }
            BinaryOp::Div => match all_const(&y) {
                Some(c) if c.data.len() == 1 && c.data[0] != 0.0 => {
                    Ok(x.into_iter().map(|l| l.scale(1.0 / c.data[0])).collect())
                }
                _ => Err(NotAffine::Nonlinear),
            },
            BinaryOp::Dot => {
                let (c, other) = match (all_const(&x), all_const(&y)) {
                    (Some(c), _) => (c, &y),
                    (_, Some(c)) => (c, &x),
                    _ => return Err(NotAffine::Nonlinear),
                };
                if c.data.len() != other.len() {
                    return Err(NotAffine::Unsupported);
                }
                let mut acc = Lin::default();
                for (k, l) in c.data.iter().zip(other) {
                    acc = acc.add(l, *k);
                }
                Ok(vec![acc])
            }
            BinaryOp::Cross => {
                // a × b is linear when one side is constant.
                let (c, other, sign) = match (all_const(&x), all_const(&y)) {
                    (Some(c), _) => (c, &y, 1.0),
                    (_, Some(c)) => (c, &x, -1.0),
                    _ => return Err(NotAffine::Nonlinear),
                };
                if c.data.len() != 3 || other.len() != 3 {
                    return Err(NotAffine::Unsupported);
                }
                let k = &c.data;
                let o = other;
                // (c × o)ᵢ = c_j o_l − c_l o_j for (i, j, l) cyclic; o × c = −(c × o).
                let comp = |j: usize, l: usize| {
                    Lin::default()
                        .add(&o[l], k[j] * sign)
                        .add(&o[j], -k[l] * sign)
                };
                Ok(vec![comp(1, 2), comp(2, 0), comp(0, 1)])
            }
            BinaryOp::Pow | BinaryOp::Min | BinaryOp::Max | BinaryOp::Atan2 | BinaryOp::Rotate => {
                match (all_const(&x), all_const(&y)) {
                    (Some(p), Some(q)) => {
                        let mut ar = ExprArena::default();
                        let dim = crate::ir::Dim::NONE;
                        let p = ar.constant(self.reshape(p, sa), dim);
                        let q = ar.constant(self.reshape(q, sb), dim);
                        let e = ar.intern(Node::Binary(op, p, q), Shape::Scalar, dim);
                        let t = eval(&ar, e, &Point::EMPTY).map_err(|_| NotAffine::Nonlinear)?;
                        Ok(consts(&t))
                    }
                    _ => Err(NotAffine::Nonlinear),
                }
            }
        }
    }

    fn mul_const_left(&self, c: Tensor, sa: Shape, y: &Lins, sb: Shape) -> Result<Lins, NotAffine> {
        match (sa, sb) {
            (Shape::Scalar, _) => Ok(y.iter().map(|l| l.clone().scale(c.data[0])).collect()),
            (Shape::Matrix(r, k), Shape::Vector(n)) if k == n => Ok((0..r)
                .map(|i| {
                    let mut acc = Lin::default();
                    for (j, yj) in y.iter().enumerate().take(k) {
                        acc = acc.add(yj, c.data[i * k + j]);
                    }
                    acc
                })
                .collect()),
            (_, Shape::Scalar) if y.len() == 1 => {
                Ok(c.data.iter().map(|&k| y[0].clone().scale(k)).collect())
            }
            _ => Err(NotAffine::Nonlinear),
        }
    }

    /// `affine + Σ cᵢ‖Aᵢ‖` form of a scalar expression (`None` if it is not of that shape).
    pub fn form(&self, e: ExprId, sel: NodeSel) -> Result<Form, FormError> {
        if let Ok(l) = self.lin(e, sel) {
            if l.len() == 1 {
                return Ok(Form::affine(l.into_iter().next().unwrap_or_default()));
            }
            return Err(FormError::NotScalar);
        }
        match self.arena.node(e).clone() {
            Node::Unary(UnaryOp::Neg, a) => Ok(self.form(a, sel)?.scale(-1.0)),
            Node::Unary(UnaryOp::Norm | UnaryOp::Abs, a) => {
                let inner = self.lin(a, sel).map_err(FormError::InsideNorm)?;
                Ok(Form {
                    affine: Lin::default(),
                    norms: vec![(1.0, inner)],
                })
            }
            Node::Binary(BinaryOp::Add, a, b) => {
                Ok(self.form(a, sel)?.plus(self.form(b, sel)?, 1.0))
            }
            Node::Binary(BinaryOp::Sub, a, b) => {
                Ok(self.form(a, sel)?.plus(self.form(b, sel)?, -1.0))
            }
            Node::Binary(BinaryOp::Mul, a, b) => {
                let ka = self.lin(a, sel).ok().and_then(|l| all_const(&l));
                let kb = self.lin(b, sel).ok().and_then(|l| all_const(&l));
                match (ka, kb) {
                    (Some(k), _) if k.data.len() == 1 => Ok(self.form(b, sel)?.scale(k.data[0])),
                    (_, Some(k)) if k.data.len() == 1 => Ok(self.form(a, sel)?.scale(k.data[0])),
                    _ => Err(FormError::Nonlinear),
                }
            }
            Node::Binary(BinaryOp::Div, a, b) => {
                match self.lin(b, sel).ok().and_then(|l| all_const(&l)) {
                    Some(k) if k.data.len() == 1 && k.data[0] != 0.0 => {
                        Ok(self.form(a, sel)?.scale(1.0 / k.data[0]))
                    }
                    _ => Err(FormError::Nonlinear),
                }
            }
            Node::Initial(a) => self.form(a, NodeSel::First),
            Node::Final(a) => self.form(a, NodeSel::Last),
            _ => match self.lin(e, sel) {
                Err(NotAffine::Mass) => Err(FormError::Lin(NotAffine::Mass)),
                Err(NotAffine::Thrust) => Err(FormError::Lin(NotAffine::Thrust)),
                _ => Err(FormError::Nonlinear),
            },
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FormError {
    NotScalar,
    Nonlinear,
    InsideNorm(NotAffine),
    Lin(NotAffine),
}
