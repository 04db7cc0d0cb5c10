//! Constraint and objective expressions of a mission as node-local "pieces" on one scalar tape.
//!
//! Terminology:
//! - *Context*: which node a variable refers to when a constraint is written at node k: the
//!   current node (`Cur`), the next one (`Next`, for `rate(e)`), the last (`Final`, inside
//!   `final(…)`) or the first (`Init`, inside `initial(…)`). [`Rewriter`] copies an expression
//!   into an arena where state `i` in context `c` is the state `c·S + i` (S states) of an
//!   extended model, `tf` is an extra param and `tau = t / tf`, `rate(e) = (e_next − e) / Δt`
//!   (Δt another param). So every piece is a plain function of the extended variables.
//! - *Piece*: a (rewritten) expression whose value and Jacobian at the reference the
//!   subproblem needs: the affine parts and norm arguments of convex constraints (exact), or the
//!   terms of a nonconvex one (first-order Taylor). All pieces are the `der`s of dummy states of
//!   one extended model, so `tape_build` differentiates them symbolically once ([`build`]).
//!
//! The pieces' evaluation ([`PieceTape`]) and the contexts are the runtime's
//! ([`runtime::successive::formulation`]); this module makes them from the IR.

use std::collections::HashMap;

use runtime::dynamics::TapeDynamics;
pub use runtime::successive::{Ctx, PieceTape, CONTEXTS};

use crate::analysis::eval::fixed_scalar;
use crate::ir::{
    BinaryOp, Dim, ExprArena, ExprId, Input, Mission, Model, Node, Shape, Tensor, UnaryOp, Var,
};
use crate::tape_build::{build_model_tape, TapeError};

/// Why an expression cannot be written as node-local pieces.
#[derive(Debug, Clone, PartialEq)]
pub enum PieceError {
    /// `integral(…)` inside a constraint, or `rate(…)` inside `initial`/`final`.
    Unsupported(&'static str),
    /// `integral(…)` of a constraint that is not a term of a sum with constant weights, or
    /// whose integrand holds another `integral`/`rate` (E0404).
    Integral(&'static str),
    Tape(TapeError),
}

impl std::fmt::Display for PieceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PieceError::Unsupported(w) | PieceError::Integral(w) => {
                write!(f, "{w} is not supported here")
            }
            PieceError::Tape(e) => write!(f, "{e}"),
        }
    }
}

/// Copies expressions of a mission into an arena over the extended variables.
pub struct Rewriter<'a> {
    pub source: &'a ExprArena,
    pub arena: ExprArena,
    states: usize,
    controls: usize,
    /// Index of the `tf` param (= number of mission inputs); `Δt` is the next one.
    tf_param: usize,
    memo: HashMap<(ExprId, Ctx), ExprId>,
}

impl<'a> Rewriter<'a> {
    pub fn new(mission: &'a Mission) -> Rewriter<'a> {
        Rewriter {
            source: &mission.exprs,
            arena: mission.exprs.clone(),
            states: mission.model.states.len(),
            controls: mission.model.controls.len(),
            tf_param: mission.inputs.len(),
            memo: HashMap::new(),
        }
    }

    fn scalar_param(&mut self, i: usize) -> ExprId {
        self.arena.intern(Node::Input(i), Shape::Scalar, Dim::NONE)
    }

    /// `e` with its variables in context `ctx`.
    pub fn rewrite(&mut self, e: ExprId, ctx: Ctx) -> Result<ExprId, PieceError> {
        if let Some(&r) = self.memo.get(&(e, ctx)) {
            return Ok(r);
        }
        let data = self.source.get(e).clone();
        let (shape, dim) = (data.shape, data.dim);
        let r = match data.node {
            Node::Const(_) | Node::Input(_) => e,
            Node::State(i) => {
                self.arena
                    .intern(Node::State(ctx as usize * self.states + i), shape, dim)
            }
            Node::Control(i) => {
                self.arena
                    .intern(Node::Control(ctx as usize * self.controls + i), shape, dim)
            }
            Node::Time => match ctx {
                Ctx::Cur | Ctx::Next => e,
                Ctx::Final => self.scalar_param(self.tf_param),
                Ctx::Init => self.arena.constant(Tensor::scalar(0.0), dim),
            },
            Node::FinalTime => self.scalar_param(self.tf_param),
            Node::NormalizedTime => {
                let t = self.rewrite_time(ctx, dim);
                let tf = self.scalar_param(self.tf_param);
                self.arena
                    .intern(Node::Binary(BinaryOp::Div, t, tf), Shape::Scalar, dim)
            }
            Node::Initial(a) => self.rewrite(a, Ctx::Init)?,
            Node::Final(a) => self.rewrite(a, Ctx::Final)?,
            Node::Integral(_) => return Err(PieceError::Unsupported("integral()")),
            Node::Rate(a) => {
                if ctx != Ctx::Cur {
                    return Err(PieceError::Unsupported("rate() inside initial()/final()"));
                }
                let next = self.rewrite(a, Ctx::Next)?;
                let cur = self.rewrite(a, Ctx::Cur)?;
                let diff = self
                    .arena
                    .intern(Node::Binary(BinaryOp::Sub, next, cur), shape, dim);
                let dt = self.scalar_param(self.tf_param + 1);
                self.arena
                    .intern(Node::Binary(BinaryOp::Div, diff, dt), shape, dim)
            }
            Node::Unary(op, a) => {
                let a = self.rewrite(a, ctx)?;
                self.arena.intern(Node::Unary(op, a), shape, dim)
            }
            Node::Table(t, a) => {
                let a = self.rewrite(a, ctx)?;
                self.arena.intern(Node::Table(t, a), shape, dim)
            }
            Node::Binary(op, a, b) => {
                let a = self.rewrite(a, ctx)?;
                let b = self.rewrite(b, ctx)?;
                self.arena.intern(Node::Binary(op, a, b), shape, dim)
            }
            Node::Select(a, ix) => {
                let a = self.rewrite(a, ctx)?;
                self.arena.intern(Node::Select(a, ix), shape, dim)
            }
            Node::Stack(items) => {
                let items = items
                    .iter()
                    .map(|&i| self.rewrite(i, ctx))
                    .collect::<Result<Vec<_>, _>>()?;
                self.arena.intern(Node::Stack(items), shape, dim)
            }
        };
        self.memo.insert((e, ctx), r);
        Ok(r)
    }

    /// `e` (a constraint side, at the current node) with every `integral(g)` replaced by zero
    /// and `(coef · weight, g rewritten)` pushed to `integrals`: the integrals of a constraint
    /// must be terms of a sum with constant weights (`integral(norm(T)) <= 300 kN*s`,
    /// `2 * integral(a) - integral(b) <= final(c)`). `weight` is the product of the constant
    /// factors on the way down; `dps` are the source arena's dependency flags.
    pub fn rewrite_sum(
        &mut self,
        e: ExprId,
        inputs: &[Tensor],
        dps: &[crate::analysis::deps::Deps],
        coef: f64,
        integrals: &mut Vec<(f64, ExprId)>,
    ) -> Result<ExprId, PieceError> {
        let has = |arena: &ExprArena, x: ExprId| {
            arena.reaches(x, |n| matches!(n, Node::Integral(_)), |_| false)
        };
        if !has(self.source, e) {
            return self.rewrite(e, Ctx::Cur);
        }
        let data = self.source.get(e).clone();
        let (shape, dim) = (data.shape, data.dim);
        let param = |x: ExprId| -> Option<f64> {
            let d = dps.get(x.0 as usize)?;
            if !d.is_param() || self.source.shape(x) != Shape::Scalar {
                return None;
            }
            fixed_scalar(self.source, x, inputs)
        };
        let nonlinear = PieceError::Integral(
            "`integral()` inside a nonlinear expression (only sums of integrals with constant weights)",
        );
        match data.node {
            Node::Integral(g) => {
                let aggregate = |n: &Node| matches!(n, Node::Integral(_) | Node::Rate(_));
                if self.source.reaches(g, aggregate, |_| false) {
                    return Err(PieceError::Integral(
                        "`integral()` or `rate()` inside `integral()`",
                    ));
                }
                let g = self.rewrite(g, Ctx::Cur)?;
                integrals.push((coef, g));
                let zero = Tensor {
                    shape,
                    data: vec![0.0; shape.len()],
                };
                Ok(self.arena.constant(zero, dim))
            }
            Node::Binary(op @ (BinaryOp::Add | BinaryOp::Sub), a, b) => {
                let sb = if op == BinaryOp::Sub { -coef } else { coef };
                let a = self.rewrite_sum(a, inputs, dps, coef, integrals)?;
                let b = self.rewrite_sum(b, inputs, dps, sb, integrals)?;
                Ok(self.arena.intern(Node::Binary(op, a, b), shape, dim))
            }
            Node::Unary(UnaryOp::Neg, a) => {
                let a = self.rewrite_sum(a, inputs, dps, -coef, integrals)?;
                Ok(self.arena.intern(Node::Unary(UnaryOp::Neg, a), shape, dim))
            }
            // A component of an integral is the integral of the component.
            Node::Select(a, ix) => {
                let mut inner = Vec::new();
                let a = self.rewrite_sum(a, inputs, dps, coef, &mut inner)?;
                for (c, g) in inner {
                    let gd = self.arena.get(g).dim;
                    let g = self.arena.intern(Node::Select(g, ix.clone()), shape, gd);
                    integrals.push((c, g));
                }
                Ok(self.arena.intern(Node::Select(a, ix), shape, dim))
            }
            Node::Binary(BinaryOp::Mul, a, b) => {
                if let Some(k) = param(a) {
                    let b = self.rewrite_sum(b, inputs, dps, coef * k, integrals)?;
                    let a = self.rewrite(a, Ctx::Cur)?;
                    Ok(self
                        .arena
                        .intern(Node::Binary(BinaryOp::Mul, a, b), shape, dim))
                } else if let Some(k) = param(b) {
                    let a = self.rewrite_sum(a, inputs, dps, coef * k, integrals)?;
                    let b = self.rewrite(b, Ctx::Cur)?;
                    Ok(self
                        .arena
                        .intern(Node::Binary(BinaryOp::Mul, a, b), shape, dim))
                } else {
                    Err(nonlinear)
                }
            }
            Node::Binary(BinaryOp::Div, a, b) => match param(b) {
                Some(k) if k != 0.0 => {
                    let a = self.rewrite_sum(a, inputs, dps, coef / k, integrals)?;
                    let b = self.rewrite(b, Ctx::Cur)?;
                    Ok(self
                        .arena
                        .intern(Node::Binary(BinaryOp::Div, a, b), shape, dim))
                }
                _ => Err(nonlinear),
            },
            _ => Err(nonlinear),
        }
    }

    fn rewrite_time(&mut self, ctx: Ctx, dim: Dim) -> ExprId {
        match ctx {
            Ctx::Cur | Ctx::Next => self.arena.intern(Node::Time, Shape::Scalar, dim),
            Ctx::Final => self.scalar_param(self.tf_param),
            Ctx::Init => self.arena.constant(Tensor::scalar(0.0), dim),
        }
    }
}

/// Which contexts (and `t`) a rewritten expression uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Uses {
    pub contexts: [bool; CONTEXTS],
    pub time: bool,
}

impl Uses {
    pub fn vars(&self) -> bool {
        self.contexts.iter().any(|&c| c)
    }

    /// Depends on the node it is written at (current or next node, or `t`).
    pub fn nodewise(&self) -> bool {
        self.contexts[Ctx::Cur as usize] || self.contexts[Ctx::Next as usize] || self.time
    }
}

/// Variable-use analysis of a rewritten arena (memoized).
pub struct Analysis<'a> {
    arena: &'a ExprArena,
    states: usize,
    controls: usize,
    memo: HashMap<ExprId, Uses>,
    affine: HashMap<ExprId, bool>,
}

impl<'a> Analysis<'a> {
    pub fn new(arena: &'a ExprArena, states: usize, controls: usize) -> Analysis<'a> {
        Analysis {
            arena,
            states,
            controls,
            memo: HashMap::new(),
            affine: HashMap::new(),
        }
    }

    pub fn uses(&mut self, e: ExprId) -> Uses {
        if let Some(u) = self.memo.get(&e) {
            return *u;
        }
        let mut u = Uses::default();
        match self.arena.node(e).clone() {
            Node::State(i) => u.contexts[(i / self.states.max(1)).min(CONTEXTS - 1)] = true,
            Node::Control(i) => u.contexts[(i / self.controls.max(1)).min(CONTEXTS - 1)] = true,
            Node::Time | Node::NormalizedTime => u.time = true,
            node => {
                for c in node.children() {
                    let cu = self.uses(c);
                    for k in 0..CONTEXTS {
                        u.contexts[k] |= cu.contexts[k];
                    }
                    u.time |= cu.time;
                }
            }
        }
        self.memo.insert(e, u);
        u
    }

    fn constant(&mut self, e: ExprId) -> bool {
        !self.uses(e).vars()
    }

    /// Affine in the (extended) states and controls; `t`, `tf` and inputs count as constants.
    pub fn affine(&mut self, e: ExprId) -> bool {
        if let Some(&a) = self.affine.get(&e) {
            return a;
        }
        let a = if self.constant(e) {
            true
        } else {
            match self.arena.node(e).clone() {
                Node::State(_) | Node::Control(_) => true,
                Node::Unary(UnaryOp::Neg | UnaryOp::Transpose, a) => self.affine(a),
                Node::Select(a, _) => self.affine(a),
                Node::Stack(items) => items.iter().all(|&i| self.affine(i)),
                Node::Binary(BinaryOp::Add | BinaryOp::Sub, a, b) => {
                    self.affine(a) && self.affine(b)
                }
                Node::Binary(
                    BinaryOp::Mul | BinaryOp::Dot | BinaryOp::Cross | BinaryOp::Rotate,
                    a,
                    b,
                ) => (self.constant(a) && self.affine(b)) || (self.constant(b) && self.affine(a)),
                Node::Binary(BinaryOp::Div, a, b) => self.constant(b) && self.affine(a),
                _ => false,
            }
        };
        self.affine.insert(e, a);
        a
    }
}

/// One term of a normalized constraint `constant + Σ coef · term ≤ 0` (or `= 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    pub coef: f64,
    /// The term's expression (a leaf of the sum).
    pub expr: ExprId,
    /// `Some(v)`: the term is `‖v‖` with `v` affine (kept as a cone when the coefficient
    /// allows).
    pub norm_of: Option<ExprId>,
}

/// Splits `coef · e` into a sum of affine leaves and norms of affine vectors (disciplined
/// convex programming on sums and scalings only). `None` if `e` has another shape.
pub fn split_terms(
    an: &mut Analysis,
    inputs: &[Tensor],
    e: ExprId,
    coef: f64,
    out: &mut Vec<Term>,
) -> bool {
    if an.affine(e) {
        out.push(Term {
            coef,
            expr: e,
            norm_of: None,
        });
        return true;
    }
    let arena = an.arena;
    match arena.node(e).clone() {
        Node::Binary(BinaryOp::Add, a, b) => {
            split_terms(an, inputs, a, coef, out) && split_terms(an, inputs, b, coef, out)
        }
        Node::Binary(BinaryOp::Sub, a, b) => {
            split_terms(an, inputs, a, coef, out) && split_terms(an, inputs, b, -coef, out)
        }
        Node::Unary(UnaryOp::Neg, a) => split_terms(an, inputs, a, -coef, out),
        Node::Binary(BinaryOp::Mul, a, b) => {
            if let Some(k) = scalar_param(an, inputs, a) {
                split_terms(an, inputs, b, coef * k, out)
            } else if let Some(k) = scalar_param(an, inputs, b) {
                split_terms(an, inputs, a, coef * k, out)
            } else {
                false
            }
        }
        Node::Binary(BinaryOp::Div, a, b) => match scalar_param(an, inputs, b) {
            Some(k) if k != 0.0 => split_terms(an, inputs, a, coef / k, out),
            _ => false,
        },
        Node::Unary(UnaryOp::Norm, v) if an.affine(v) => {
            out.push(Term {
                coef,
                expr: e,
                norm_of: Some(v),
            });
            true
        }
        _ => false,
    }
}

/// The value of a scalar expression of constants and inputs (no `t`, `tf`, variables).
pub fn scalar_param(an: &mut Analysis, inputs: &[Tensor], e: ExprId) -> Option<f64> {
    let u = an.uses(e);
    if u.vars() || u.time || an.arena.shape(e) != Shape::Scalar {
        return None;
    }
    fixed_scalar(an.arena, e, inputs)
}

/// The tape of every piece: an extended model whose dummy states have the pieces as `der`s
/// (see the module documentation), evaluated by the tape interpreter.
pub fn build(
    rewriter: &mut Rewriter,
    mission: &Mission,
    pieces: &[ExprId],
) -> Result<PieceTape, PieceError> {
    let model = &mission.model;
    let arena = &mut rewriter.arena;
    let mut states: Vec<Var> = Vec::new();
    let mut dynamics: Vec<ExprId> = Vec::new();
    let mut controls: Vec<Var> = Vec::new();
    for ctx in 0..CONTEXTS {
        for s in &model.states {
            let mut v = s.clone();
            v.name = format!("{}#{ctx}", s.name);
            states.push(v);
            let zero = Tensor {
                shape: s.shape,
                data: vec![0.0; s.shape.len()],
            };
            dynamics.push(arena.constant(zero, s.dim));
        }
        for c in &model.controls {
            let mut v = c.clone();
            v.name = format!("{}#{ctx}", c.name);
            controls.push(v);
        }
    }
    let n_x: usize = model.states.iter().map(|s| s.shape.len()).sum();
    let n_u: usize = model.controls.iter().map(|c| c.shape.len()).sum();
    let mut layout = Vec::new();
    let mut offset = CONTEXTS * n_x;
    for (i, &p) in pieces.iter().enumerate() {
        let d = arena.get(p).clone();
        states.push(Var {
            name: format!("piece#{i}"),
            shape: d.shape,
            dim: d.dim,
            span: model.span,
            doc: None,
        });
        dynamics.push(p);
        layout.push((offset, d.shape.len()));
        offset += d.shape.len();
    }
    let fake = Model {
        name: format!("{}#pieces", model.name),
        states,
        controls,
        dynamics,
        dynamics_spans: Vec::new(),
        outputs: Vec::new(),
        span: model.span,
    };
    let mut inputs: Vec<Input> = mission.inputs.clone();
    for name in ["tf#", "dt#"] {
        inputs.push(Input {
            name: name.into(),
            value: Tensor::scalar(0.0),
            dim: Dim::NONE,
            span: mission.span,
        });
    }
    let tape = build_model_tape(arena, &fake, &inputs).map_err(PieceError::Tape)?;
    PieceTape::new(TapeDynamics::new(&tape), n_x, n_u, layout).ok_or(PieceError::Tape(
        TapeError::Tape(runtime::tape::TapeError::Layout("the pieces' layout")),
    ))
}
