//! Expressions: names, operators, built-ins, `def` inlining; shapes and dimensions.
//!
//! Rules worth knowing:
//! - Swizzles: `.x .y .z .w` are components 0 1 2 3 of a vector, combinations (`.xy`, `.xz`)
//!   give vectors; on a value declared `quat` (scalar first) they are `.w .x .y .z` = 0 1 2 3.
//!   `v[i]` takes a constant integer; `M[i]` is row `i` of a matrix.
//! - A unit-less literal is *bare*: where a dimension is needed it is E0302, except a bare zero
//!   (or vector of zeros), which matches any dimension. A scalar zero compared with a vector is
//!   broadcast to a zero vector (`r = 0`).
//! - `inv` and `transpose` take constants, params and inputs (fixed during a solve), never
//!   states or controls (E0312).
//! - Under `units nondimensional` no dimension is checked; units still scale their literals.
//!
//! Conventions: `lower` returns a [`Lowered`] (a value, a constraint, or poison); `value`
//! additionally requires a value. Every function that reports an error returns poison, and
//! poison never reports again. Nodes are built with [`Checker::mk`], which folds a node whose
//! children are all constants into a constant and does no other rewriting.

use dsl::ast::{self, BinOp, Expr, ExprKind};
use dsl::{Diagnostic, Span};

use super::units;
use crate::analysis::eval;
use crate::ir::{BinaryOp, ConstraintExpr, Dim, ExprId, Node, Relation, Shape, Tensor, UnaryOp};

use super::builtins::{builtin, builtin_names, Builtin, Rule};
use super::resolve::BUILTIN_VALUES;
use super::{shape_name, suggest, Checker, ItemId, ItemTag, MAX_ELEMENTS};

/// A lowered value: a node of the current arena with its shape and dimension.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Val {
    pub id: ExprId,
    pub shape: Shape,
    pub dim: Dim,
    /// Built from unit-less literals only (`0.3`, `[0, 0, 0]`): E0302 where a dimension is needed.
    pub bare: bool,
    /// Declared `quat` (its swizzles are `.w .x .y .z` = 0 1 2 3).
    pub quat: bool,
}

/// One constraint with where it comes from.
#[derive(Debug, Clone)]
pub(crate) struct ConsPart {
    pub expr: ConstraintExpr,
    pub span: Span,
    pub inlined_from: Option<Span>,
}

#[derive(Debug, Clone)]
pub(crate) enum Lowered {
    Val(Val),
    Cons(Vec<ConsPart>),
    Poison,
}

/// Where an expression is lowered.
#[derive(Debug, Clone)]
pub(crate) struct Cx {
    /// The file whose scope resolves global names.
    pub file: usize,
    /// Local names, innermost last: def params, record fields, inputs, model names.
    pub locals: Vec<(String, Val)>,
    /// `Some(up axis)` inside a mission or model: time, states and `altitude` are available.
    /// `None` for constants (`const`, record fields, inputs, settings).
    pub up: Option<usize>,
    /// Local names whose definition failed: using them is poison, not E0202 (no cascades).
    pub poison: Vec<String>,
}

impl Cx {
    pub fn constant(file: usize) -> Cx {
        Cx {
            file,
            locals: Vec::new(),
            up: None,
            poison: Vec::new(),
        }
    }

    fn local(&self, name: &str) -> Option<Val> {
        self.locals
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }
}

const TIME: Dim = Dim {
    length: 0,
    mass: 0,
    time: 1,
};

/// How deeply lowerings may nest, `def` inlining included (E0217). The parser allows one
/// expression 256 levels (E0110); twice that leaves room for `def`s calling `def`s while
/// staying far inside a 2 MiB thread stack.
pub(crate) const MAX_LOWER_DEPTH: u32 = 512;

/// E0305 for a value of more than [`MAX_ELEMENTS`] entries.
fn too_large(shape: Shape, span: Span) -> Diagnostic {
    Diagnostic::error(
        "E0305",
        format!("{} is too large a value", shape_name(shape)),
        span,
    )
    .with_label(format!("{} entries; at most {MAX_ELEMENTS}", shape.len()))
    .with_note("every entry is a number of the cone program at every node")
}

fn children(node: &Node) -> Vec<ExprId> {
    match node {
        Node::Unary(_, a) | Node::Select(a, _) | Node::Table(_, a) => vec![*a],
        Node::Binary(_, a, b) => vec![*a, *b],
        Node::Stack(items) => items.clone(),
        _ => Vec::new(),
    }
}

impl Checker<'_> {
    // -----------------------------------------------------------------------------------------
    // Building nodes

    /// Interns `node`, folding it to a constant when all its children are constants.
    pub fn mk(&mut self, node: Node, shape: Shape, dim: Dim) -> ExprId {
        if shape.len() > MAX_ELEMENTS {
            // Never folded (that would allocate it): [`Checker::value`] reports it.
            self.oversized.get_or_insert(shape);
            return self.arena.intern(node, shape, dim);
        }
        let kids = children(&node);
        let foldable = !kids.is_empty() && kids.iter().all(|&k| self.arena.as_const(k).is_some());
        let id = self.arena.intern(node, shape, dim);
        if foldable {
            if let Some(t) = eval::eval_const(&self.arena, id) {
                if t.data.iter().all(|x| x.is_finite()) {
                    return self.arena.constant(t, dim);
                }
                self.bad_fold = true;
            }
        }
        id
    }

    pub fn konst(&mut self, t: Tensor, dim: Dim, bare: bool) -> Val {
        let shape = t.shape;
        Val {
            id: self.arena.constant(t, dim),
            shape,
            dim,
            bare,
            quat: false,
        }
    }

    fn val(&mut self, node: Node, shape: Shape, dim: Dim, bare: bool) -> Val {
        Val {
            id: self.mk(node, shape, dim),
            shape,
            dim,
            bare,
            quat: false,
        }
    }

    pub fn const_of(&self, v: &Val) -> Option<&Tensor> {
        self.arena.as_const(v.id)
    }

    /// A unit-less literal zero (or vector of zeros): matches any dimension.
    pub fn is_bare_zero(&self, v: &Val) -> bool {
        v.bare
            && self
                .const_of(v)
                .is_some_and(|t| t.data.iter().all(|&x| x == 0.0))
    }

    /// A value that depends on constants and inputs only (fixed during one solve).
    pub fn is_parametric(&self, id: ExprId) -> bool {
        !self.arena.reaches(
            id,
            |n| {
                !matches!(
                    n,
                    Node::Const(_)
                        | Node::Input(_)
                        | Node::Unary(..)
                        | Node::Binary(..)
                        | Node::Select(..)
                        | Node::Stack(_)
                        | Node::Table(..)
                )
            },
            |_| false,
        )
    }

    // -----------------------------------------------------------------------------------------
    // Entry points

    /// Lowers `e` and requires a value (not a constraint).
    pub fn value(&mut self, cx: &Cx, e: &Expr) -> Option<Val> {
        let outer = std::mem::take(&mut self.bad_fold);
        let lowered = self.lower(cx, e);
        if let Some(shape) = self.oversized.take() {
            self.err(too_large(shape, e.span));
            return None;
        }
        if std::mem::replace(&mut self.bad_fold, outer) {
            let d = Diagnostic::error("E0315", "this constant is not a finite number", e.span)
                .with_label("division by zero, or a function outside its domain")
                .with_note("e.g. `1 / 0`, `sqrt(-1)`, `ln(0)`, `asin(2)`");
            self.err(d);
            return None;
        }
        match lowered {
            Lowered::Val(v) => Some(v),
            Lowered::Cons(_) => {
                let d = Diagnostic::error("E0310", "expected a value, found a constraint", e.span)
                    .with_label("this is a constraint");
                self.err(d);
                None
            }
            Lowered::Poison => None,
        }
    }

    /// Lowers `e` and requires a constant (E0315 otherwise): its value and its [`Val`].
    pub fn const_value(&mut self, cx: &Cx, e: &Expr) -> Option<(Tensor, Val)> {
        let v = self.value(cx, e)?;
        match self.const_of(&v) {
            Some(t) => Some((t.clone(), v)),
            None => {
                let d = Diagnostic::error("E0315", "expected a constant", e.span)
                    .with_label("this depends on the trajectory or on an input")
                    .with_note(
                        "consts, record fields, inputs and settings must be known when checking",
                    );
                self.err(d);
                None
            }
        }
    }

    /// Lowers `e`, counting how deeply lowerings nest: `def`s are inlined where they are
    /// called, so a chain of `def`s calling one another nests without any one expression
    /// being deep. Past [`MAX_LOWER_DEPTH`] it is E0217 instead of a stack overflow.
    pub fn lower(&mut self, cx: &Cx, e: &Expr) -> Lowered {
        if self.depth >= MAX_LOWER_DEPTH {
            if std::mem::replace(&mut self.too_deep, true) {
                // Reported once per outermost expression.
                return Lowered::Poison;
            }
            let mut d = Diagnostic::error(
                "E0217",
                format!("expression nested more than {MAX_LOWER_DEPTH} levels deep"),
                e.span,
            )
            .with_label("too deep")
            .with_note(format!(
                "the limit counts through inlined `def`s ({} nested here)",
                self.def_stack.len()
            ));
            if let Some(&first) = self.def_stack.first() {
                let name = self.items[first].name.clone();
                d = d.with_secondary(
                    self.items[first].span,
                    format!("the chain of calls starts with `{name}`"),
                );
            }
            self.err(d.with_help(
                "write the chain out in fewer levels, or name intermediate values with `let` in a model",
            ));
            return Lowered::Poison;
        }
        self.depth += 1;
        let out = self.lower_here(cx, e);
        self.depth -= 1;
        if self.depth == 0 {
            self.too_deep = false;
        }
        out
    }

    fn lower_here(&mut self, cx: &Cx, e: &Expr) -> Lowered {
        match &e.kind {
            ExprKind::Number { value, unit, .. } => {
                let (f, dim) = match unit {
                    Some(u) => match units::eval_unit(u) {
                        Ok(x) => x,
                        Err(d) => {
                            self.err(d);
                            return Lowered::Poison;
                        }
                    },
                    None => (1.0, Dim::NONE),
                };
                if !(value * f).is_finite() {
                    let d = Diagnostic::error("E0104", "number too large in SI units", e.span)
                        .with_label(format!("{value:e} × {f:e} does not fit a 64-bit float"));
                    self.err(d);
                    return Lowered::Poison;
                }
                Lowered::Val(self.konst(Tensor::scalar(value * f), dim, unit.is_none()))
            }
            ExprKind::Vector { elems, unit } => self.vector(cx, elems, unit.as_ref(), e.span),
            ExprKind::Name(id) => self.name(cx, id),
            ExprKind::Field { base, field } => self.field(cx, base, field, e.span),
            ExprKind::Index { base, index } => self.index(cx, base, index),
            ExprKind::Call { func, args } => self.call(cx, func, args, e.span),
            ExprKind::Neg(a) => match self.value(cx, a) {
                Some(v) => {
                    let mut r = self.val(Node::Unary(UnaryOp::Neg, v.id), v.shape, v.dim, v.bare);
                    r.quat = v.quat;
                    Lowered::Val(r)
                }
                None => Lowered::Poison,
            },
            ExprKind::Paren(a) => self.lower(cx, a),
            ExprKind::Binary {
                op,
                op_span,
                lhs,
                rhs,
            } => self.binary(cx, *op, *op_span, lhs, rhs, e.span),
            ExprKind::In { value, lo, hi } => self.between(cx, value, lo, hi, e.span),
            ExprKind::Range { .. } => {
                let d = Diagnostic::error("E0310", "a range `a .. b` cannot stand here", e.span)
                    .with_label("not a value")
                    .with_help("ranges go in `x in a .. b`, `during a .. b`, `search(a .. b)` and `free(…)`");
                self.err(d);
                Lowered::Poison
            }
        }
    }

    // -----------------------------------------------------------------------------------------
    // Names, fields, indices

    fn name(&mut self, cx: &Cx, id: &ast::Ident) -> Lowered {
        let name = id.name.as_str();
        if let Some(v) = cx.local(name) {
            return Lowered::Val(v);
        }
        if cx.poison.iter().any(|p| p == name) {
            return Lowered::Poison;
        }
        if BUILTIN_VALUES.contains(&name) {
            let Some(up) = cx.up else {
                let d = Diagnostic::error(
                    "E0315",
                    format!("`{name}` is not known outside a mission"),
                    id.span,
                )
                .with_label("not a constant")
                .with_note("consts, record fields, inputs and settings must be constants");
                self.err(d);
                return Lowered::Poison;
            };
            let (node, dim) = match name {
                "t" => (Node::Time, TIME),
                "tf" => (Node::FinalTime, TIME),
                "tau" => (Node::NormalizedTime, Dim::NONE),
                _ => {
                    let mut u = vec![0.0; 3];
                    u[up] = 1.0;
                    return Lowered::Val(self.konst(Tensor::vector(u), Dim::NONE, false));
                }
            };
            return Lowered::Val(self.val(node, Shape::Scalar, dim, false));
        }
        if let Some(item) = self.lookup_item(cx.file, name) {
            return match self.items[item].kind {
                ItemTag::Const => match self.const_item(item) {
                    Some(c) => {
                        let mut v = self.konst(c.value, c.dim, false);
                        v.quat = c.quat;
                        Lowered::Val(v)
                    }
                    None => Lowered::Poison,
                },
                kind => {
                    let mut d = Diagnostic::error(
                        "E0202",
                        format!("`{name}` is {}, not a value", kind.word()),
                        id.span,
                    )
                    .with_label("not a value")
                    .with_secondary(self.items[item].span, "defined here");
                    d = match kind {
                        ItemTag::Record(_) => d.with_help(format!("read a field: `{name}.…`")),
                        ItemTag::Def => d.with_help(format!("call it: `{name}(…)`")),
                        _ => d,
                    };
                    self.err(d);
                    Lowered::Poison
                }
            };
        }
        let locals: Vec<&str> = cx.locals.iter().map(|(n, _)| n.as_str()).collect();
        let mut extra = locals.clone();
        if cx.up.is_some() {
            extra.extend_from_slice(BUILTIN_VALUES);
        }
        let s = self.suggest_value(cx.file, name, |k| matches!(k, ItemTag::Const), &extra);
        let mut d = Diagnostic::error("E0202", format!("unknown name `{name}`"), id.span)
            .with_label("not found in this scope");
        if let Some(s) = s {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        self.err(d);
        Lowered::Poison
    }

    fn field(&mut self, cx: &Cx, base: &Expr, field: &ast::Ident, span: Span) -> Lowered {
        // A record field: `Lander.alpha`.
        if let ExprKind::Name(rec) = &base.kind {
            if cx.local(&rec.name).is_none() && !BUILTIN_VALUES.contains(&rec.name.as_str()) {
                if let Some(item) = self.lookup_item(cx.file, &rec.name) {
                    if let ItemTag::Record(_) = self.items[item].kind {
                        return self.record_field(item, rec, field);
                    }
                }
            }
        }
        let Some(v) = self.value(cx, base) else {
            return Lowered::Poison;
        };
        self.swizzle(v, field, span)
    }

    fn record_field(&mut self, item: ItemId, rec: &ast::Ident, field: &ast::Ident) -> Lowered {
        let Some(fields) = self.record_item(item) else {
            return Lowered::Poison;
        };
        match fields.iter().find(|(n, _)| *n == field.name) {
            Some((_, Some(c))) => {
                let mut v = self.konst(c.value.clone(), c.dim, false);
                v.quat = c.quat;
                Lowered::Val(v)
            }
            Some((_, None)) => Lowered::Poison,
            None => {
                let names: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
                let mut d = Diagnostic::error(
                    "E0203",
                    format!("`{}` has no field `{}`", rec.name, field.name),
                    field.span,
                )
                .with_label("unknown field")
                .with_secondary(
                    self.items[item].span,
                    format!("`{}` is defined here", rec.name),
                );
                if let Some(s) = suggest(&field.name, names.iter().copied()) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                } else if !names.is_empty() {
                    d = d.with_note(format!("fields: {}", names.join(", ")));
                }
                self.err(d);
                Lowered::Poison
            }
        }
    }

    fn swizzle(&mut self, v: Val, field: &ast::Ident, span: Span) -> Lowered {
        let n = match v.shape {
            Shape::Vector(n) => n,
            other => {
                let d = Diagnostic::error(
                    "E0307",
                    format!("no component `.{}` on {}", field.name, shape_name(other)),
                    field.span,
                )
                .with_label("swizzles apply to vectors");
                self.err(d);
                return Lowered::Poison;
            }
        };
        let letters = if v.quat { "wxyz" } else { "xyzw" };
        let mut ix = Vec::new();
        for c in field.name.chars() {
            match letters.find(c) {
                Some(i) if i < n && field.name.len() <= 4 => ix.push(i),
                _ => {
                    let have = &letters[..n.min(4)];
                    let d = Diagnostic::error(
                        "E0307",
                        format!("invalid swizzle `.{}` on {}", field.name, shape_name(v.shape)),
                        field.span,
                    )
                    .with_label(format!("components are `{}`", have.chars().map(|c| c.to_string()).collect::<Vec<_>>().join("` `")))
                    .with_note("a vec4 reads `x y z w`; a quat (scalar first) reads `w x y z`; use `v[i]` beyond four");
                    self.err(d);
                    let _ = span;
                    return Lowered::Poison;
                }
            }
        }
        Lowered::Val(self.select(v, ix))
    }

    /// `Select(v, ix)`: a scalar for one index, a vector for several.
    pub fn select(&mut self, v: Val, ix: Vec<usize>) -> Val {
        let shape = if ix.len() == 1 {
            Shape::Scalar
        } else {
            Shape::Vector(ix.len())
        };
        self.val(Node::Select(v.id, ix), shape, v.dim, v.bare)
    }

    fn index(&mut self, cx: &Cx, base: &Expr, index: &Expr) -> Lowered {
        let Some(v) = self.value(cx, base) else {
            return Lowered::Poison;
        };
        let Some(i) = self.value(cx, index) else {
            return Lowered::Poison;
        };
        let x = match self.const_of(&i) {
            Some(t) if t.shape == Shape::Scalar && t.data[0] >= 0.0 && t.data[0].fract() == 0.0 => {
                t.data[0]
            }
            _ => {
                let d =
                    Diagnostic::error("E0307", "index must be a constant integer ≥ 0", index.span)
                        .with_label("not a constant integer");
                self.err(d);
                return Lowered::Poison;
            }
        };
        let len = match v.shape {
            Shape::Vector(n) => n,
            Shape::Matrix(r, _) => r,
            Shape::Scalar => 0,
        };
        if x >= len as f64 {
            // As written: an index past 2^53 is no longer a whole number in f64, and one past
            // usize::MAX would print as 18446744073709551615 after a cast.
            let shown = if x < 9.007_199_254_740_992e15 {
                format!("{x}")
            } else {
                format!("{x:e}")
            };
            let d = Diagnostic::error(
                "E0307",
                format!("index {shown} is out of range for {}", shape_name(v.shape)),
                index.span,
            )
            .with_label(if len == 0 {
                "a scalar has no components".to_string()
            } else {
                format!("valid indices are 0 to {}", len - 1)
            });
            self.err(d);
            return Lowered::Poison;
        }
        let k = x as usize;
        let ix = match v.shape {
            Shape::Matrix(_, c) => (k * c..k * c + c).collect(),
            _ => vec![k],
        };
        Lowered::Val(self.select(v, ix))
    }

    // -----------------------------------------------------------------------------------------
    // Literals

    fn vector(
        &mut self,
        cx: &Cx,
        elems: &[Expr],
        unit: Option<&ast::UnitExpr>,
        span: Span,
    ) -> Lowered {
        if elems.is_empty() {
            let d = Diagnostic::error("E0305", "empty vector", span)
                .with_label("needs at least one element");
            self.err(d);
            return Lowered::Poison;
        }
        let mut vals = Vec::new();
        let mut poisoned = false;
        for e in elems {
            match self.value(cx, e) {
                Some(v) => vals.push((v, e.span)),
                None => poisoned = true,
            }
        }
        let (factor, udim) = match unit.map(units::eval_unit) {
            Some(Ok(x)) => x,
            Some(Err(d)) => {
                self.err(d);
                return Lowered::Poison;
            }
            None => (1.0, Dim::NONE),
        };
        if poisoned {
            return Lowered::Poison;
        }
        let first = vals[0].0.shape;
        let shape = match first {
            Shape::Scalar => Shape::Vector(vals.len()),
            Shape::Vector(n) => Shape::Matrix(vals.len(), n),
            Shape::Matrix(..) => {
                let d = Diagnostic::error("E0305", "a vector of matrices is not a value", span)
                    .with_label("elements must be scalars (a vector) or vectors (a matrix's rows)");
                self.err(d);
                return Lowered::Poison;
            }
        };
        for (v, s) in &vals {
            if v.shape != first {
                let d = Diagnostic::error(
                    "E0305",
                    format!(
                        "mismatched shapes in a vector: {} and {}",
                        shape_name(first),
                        shape_name(v.shape)
                    ),
                    *s,
                )
                .with_label(format!("this is {}", shape_name(v.shape)))
                .with_secondary(
                    vals[0].1,
                    format!("the first element is {}", shape_name(first)),
                );
                self.err(d);
                return Lowered::Poison;
            }
        }
        // All elements take one dimension (bare zeros match any).
        let mut dim = None;
        let mut dim_span = span;
        for (v, s) in &vals {
            if self.is_bare_zero(v) {
                continue;
            }
            match dim {
                None => {
                    dim = Some(v.dim);
                    dim_span = *s;
                }
                Some(d0) if d0 != v.dim && self.dims_on => {
                    let d = Diagnostic::error(
                        "E0301",
                        format!("mismatched dimensions in a vector: `{d0}` and `{}`", v.dim),
                        *s,
                    )
                    .with_label(format!("this is `{}`", v.dim))
                    .with_secondary(dim_span, format!("this is `{d0}`"));
                    self.err(d);
                    return Lowered::Poison;
                }
                Some(_) => {}
            }
        }
        let dim = dim.unwrap_or(Dim::NONE);
        let bare = unit.is_none() && vals.iter().all(|(v, _)| v.bare);
        let ids = vals.iter().map(|(v, _)| v.id).collect();
        let mut v = self.val(Node::Stack(ids), shape, dim, bare);
        let Some(full) = dim.times(udim) else {
            self.err(units::exponent_out_of_range(span));
            return Lowered::Poison;
        };
        if factor != 1.0 {
            let f = self.konst(Tensor::scalar(factor), udim, false);
            v = self.val(Node::Binary(BinaryOp::Mul, f.id, v.id), shape, full, false);
        } else if full != dim {
            v.id = self.retag(v.id, full);
        }
        v.dim = full;
        v.bare = bare;
        Lowered::Val(v)
    }

    /// The same node with another dimension (constants re-interned; others as they are: the
    /// arena's dimension of a non-constant node is the one it was built with).
    fn retag(&mut self, id: ExprId, dim: Dim) -> ExprId {
        match self.arena.as_const(id).cloned() {
            Some(t) => self.arena.constant(t, dim),
            None => id,
        }
    }

    // -----------------------------------------------------------------------------------------
    // Dimensions and shapes

    /// The common dimension of `a` and `b` for `op` (E0301, or E0302 for a bare number);
    /// `None` after an error.
    pub fn same_dim(
        &mut self,
        a: &Val,
        b: &Val,
        op: &str,
        op_span: Span,
        sa: Span,
        sb: Span,
    ) -> Option<Dim> {
        if a.dim == b.dim {
            return Some(a.dim);
        }
        if self.is_bare_zero(b) {
            return Some(a.dim);
        }
        if self.is_bare_zero(a) {
            return Some(b.dim);
        }
        if !self.dims_on {
            return Some(if a.bare { b.dim } else { a.dim });
        }
        if a.bare || b.bare {
            let (bare, other, span) = if a.bare { (a, b, sa) } else { (b, a, sb) };
            let _ = bare;
            let d = Diagnostic::error(
                "E0302",
                format!("bare number where `{}` is needed", other.dim),
                span,
            )
            .with_label("this number has no unit")
            .with_secondary(
                if a.bare { sb } else { sa },
                format!("this is `{}`", other.dim),
            )
            .with_help(format!(
                "write the unit after the number, e.g. `… {}`",
                other.dim
            ));
            self.err(d);
            return None;
        }
        let d = Diagnostic::error("E0301", format!("mismatched dimensions in `{op}`"), op_span)
            .with_label(format!("`{}` {op} `{}`", a.dim, b.dim))
            .with_secondary(sa, format!("this is `{}`", a.dim))
            .with_secondary(sb, format!("this is `{}`", b.dim));
        self.err(d);
        None
    }

    fn shape_error(
        &mut self,
        op: &str,
        a: &Val,
        b: &Val,
        op_span: Span,
        sa: Span,
        sb: Span,
    ) -> Lowered {
        let d = Diagnostic::error(
            "E0305",
            format!(
                "mismatched shapes in `{op}`: {} and {}",
                shape_name(a.shape),
                shape_name(b.shape)
            ),
            op_span,
        )
        .with_secondary(sa, format!("this is {}", shape_name(a.shape)))
        .with_secondary(sb, format!("this is {}", shape_name(b.shape)));
        self.err(d);
        Lowered::Poison
    }

    /// `b` broadcast to `a`'s shape when `b` is a scalar zero (`r = 0`).
    fn broadcast_zero(&mut self, a: &Val, b: Val) -> Val {
        if b.shape == Shape::Scalar
            && a.shape != Shape::Scalar
            && self.const_of(&b).is_some_and(|t| t.data[0] == 0.0)
        {
            let mut z = self.konst(
                Tensor {
                    shape: a.shape,
                    data: vec![0.0; a.shape.len()],
                },
                b.dim,
                b.bare,
            );
            z.bare = b.bare;
            return z;
        }
        b
    }

    fn dimensionless(&mut self, v: &Val, what: &str, span: Span) -> bool {
        if !self.dims_on || v.dim.is_none() {
            return true;
        }
        let d = Diagnostic::error(
            "E0303",
            format!("the argument of `{what}` must be dimensionless"),
            span,
        )
        .with_label(format!("this is `{}`", v.dim))
        .with_help("divide by a reference value to make it a ratio");
        self.err(d);
        false
    }

    // -----------------------------------------------------------------------------------------
    // Operators

    fn binary(
        &mut self,
        cx: &Cx,
        op: BinOp,
        op_span: Span,
        lhs: &Expr,
        rhs: &Expr,
        span: Span,
    ) -> Lowered {
        match op {
            BinOp::And => {
                let a = self.lower(cx, lhs);
                let b = self.lower(cx, rhs);
                match (a, b) {
                    (Lowered::Cons(mut x), Lowered::Cons(y)) => {
                        x.extend(y);
                        Lowered::Cons(x)
                    }
                    (Lowered::Poison, _) | (_, Lowered::Poison) => Lowered::Poison,
                    (a, _) => {
                        let s = if matches!(a, Lowered::Val(_)) {
                            lhs.span
                        } else {
                            rhs.span
                        };
                        let d = Diagnostic::error("E0310", "`and` joins constraints, found a value", s)
                            .with_label("not a constraint")
                            .with_help("a constraint is a comparison (`=`, `<=`, `>=`), `in`, or a constraint `def`");
                        self.err(d);
                        Lowered::Poison
                    }
                }
            }
            BinOp::Or => {
                let d = Diagnostic::error("E0310", "`or` is not supported in constraints", op_span)
                    .with_label("a disjunction is not convex")
                    .with_help("split the problem with `during` windows instead");
                self.err(d);
                Lowered::Poison
            }
            BinOp::Eq | BinOp::Le | BinOp::Ge | BinOp::Lt | BinOp::Gt => {
                self.compare(cx, op, op_span, lhs, rhs, span)
            }
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Pow => {
                let (Some(a), Some(b)) = (self.value(cx, lhs), self.value(cx, rhs)) else {
                    return Lowered::Poison;
                };
                self.arith(op, a, b, op_span, lhs.span, rhs.span, Some(rhs))
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn arith(
        &mut self,
        op: BinOp,
        a: Val,
        b: Val,
        op_span: Span,
        sa: Span,
        sb: Span,
        rhs: Option<&Expr>,
    ) -> Lowered {
        let s = op.as_str();
        match op {
            BinOp::Add | BinOp::Sub => {
                if a.shape != b.shape {
                    return self.shape_error(s, &a, &b, op_span, sa, sb);
                }
                let Some(dim) = self.same_dim(&a, &b, s, op_span, sa, sb) else {
                    return Lowered::Poison;
                };
                let o = if op == BinOp::Add {
                    BinaryOp::Add
                } else {
                    BinaryOp::Sub
                };
                Lowered::Val(self.val(Node::Binary(o, a.id, b.id), a.shape, dim, a.bare && b.bare))
            }
            BinOp::Mul => {
                let shape = match (a.shape, b.shape) {
                    (Shape::Scalar, x) | (x, Shape::Scalar) => x,
                    (Shape::Matrix(r, k), Shape::Vector(n)) if k == n => Shape::Vector(r),
                    (Shape::Matrix(r, k), Shape::Matrix(k2, c)) if k == k2 => Shape::Matrix(r, c),
                    _ => {
                        let r = self.shape_error(s, &a, &b, op_span, sa, sb);
                        if let (Shape::Vector(_), Shape::Vector(_)) = (a.shape, b.shape) {
                            if let Some(d) = self.diags.last_mut() {
                                d.help =
                                    Some("use `dot(a, b)` or `cross(a, b)` for vectors".into());
                            }
                        }
                        return r;
                    }
                };
                let Some(dim) = a.dim.times(b.dim) else {
                    self.err(units::exponent_out_of_range(op_span));
                    return Lowered::Poison;
                };
                Lowered::Val(self.val(
                    Node::Binary(BinaryOp::Mul, a.id, b.id),
                    shape,
                    dim,
                    a.bare && b.bare,
                ))
            }
            BinOp::Div => {
                if b.shape != Shape::Scalar {
                    let d = Diagnostic::error(
                        "E0305",
                        format!("division by {}", shape_name(b.shape)),
                        sb,
                    )
                    .with_label("the divisor must be a scalar");
                    self.err(d);
                    return Lowered::Poison;
                }
                let Some(dim) = a.dim.per(b.dim) else {
                    self.err(units::exponent_out_of_range(op_span));
                    return Lowered::Poison;
                };
                Lowered::Val(self.val(
                    Node::Binary(BinaryOp::Div, a.id, b.id),
                    a.shape,
                    dim,
                    a.bare && b.bare,
                ))
            }
            BinOp::Pow => {
                if a.shape != Shape::Scalar || b.shape != Shape::Scalar {
                    return self.shape_error(s, &a, &b, op_span, sa, sb);
                }
                if self.dims_on && !b.dim.is_none() {
                    let d = Diagnostic::error("E0309", "the exponent must be dimensionless", sb)
                        .with_label(format!("this is `{}`", b.dim));
                    self.err(d);
                    return Lowered::Poison;
                }
                let k = self
                    .const_of(&b)
                    .map(|t| t.data[0])
                    .filter(|x| x.fract() == 0.0 && x.abs() <= 64.0)
                    .map(|x| x as i32);
                let dim = match k {
                    Some(k) => match a.dim.pow(k) {
                        Some(d) => d,
                        None => {
                            self.err(units::exponent_out_of_range(op_span));
                            return Lowered::Poison;
                        }
                    },
                    None if a.dim.is_none() || !self.dims_on => a.dim,
                    None => {
                        let d = Diagnostic::error(
                            "E0309",
                            "a power of a dimensioned value needs a constant integer exponent",
                            sb,
                        )
                        .with_label("not a constant integer")
                        .with_secondary(sa, format!("the base is `{}`", a.dim));
                        self.err(d);
                        let _ = rhs;
                        return Lowered::Poison;
                    }
                };
                Lowered::Val(self.val(
                    Node::Binary(BinaryOp::Pow, a.id, b.id),
                    Shape::Scalar,
                    dim,
                    a.bare && b.bare,
                ))
            }
            _ => Lowered::Poison,
        }
    }

    fn compare(
        &mut self,
        cx: &Cx,
        op: BinOp,
        op_span: Span,
        lhs: &Expr,
        rhs: &Expr,
        span: Span,
    ) -> Lowered {
        let (Some(a), Some(b)) = (self.value(cx, lhs), self.value(cx, rhs)) else {
            return Lowered::Poison;
        };
        let b = self.broadcast_zero(&a, b);
        let a = self.broadcast_zero(&b, a);
        let s = op.as_str();
        if a.shape != b.shape {
            return self.shape_error(s, &a, &b, op_span, lhs.span, rhs.span);
        }
        if self
            .same_dim(&a, &b, s, op_span, lhs.span, rhs.span)
            .is_none()
        {
            return Lowered::Poison;
        }
        let rel = match op {
            BinOp::Eq => Relation::Eq,
            BinOp::Le | BinOp::Lt => Relation::Le,
            _ => Relation::Ge,
        };
        if matches!(op, BinOp::Lt | BinOp::Gt) {
            let strict = s;
            let weak = if op == BinOp::Lt { "<=" } else { ">=" };
            let d = Diagnostic::warning(
                "W0101",
                format!("`{strict}` means `{weak}` on a discretized problem"),
                op_span,
            )
            .with_label(format!("read as `{weak}`"))
            .with_help(format!("write `{weak}`"));
            self.err(d);
        }
        Lowered::Cons(vec![ConsPart {
            expr: ConstraintExpr::Compare {
                lhs: a.id,
                rel,
                rhs: b.id,
            },
            span,
            inlined_from: None,
        }])
    }

    fn between(&mut self, cx: &Cx, value: &Expr, lo: &Expr, hi: &Expr, span: Span) -> Lowered {
        let (Some(v), Some(l), Some(h)) = (
            self.value(cx, value),
            self.value(cx, lo),
            self.value(cx, hi),
        ) else {
            return Lowered::Poison;
        };
        let l = self.broadcast_zero(&v, l);
        let h = self.broadcast_zero(&v, h);
        for (b, sb) in [(&l, lo.span), (&h, hi.span)] {
            if b.shape != v.shape {
                return self.shape_error("in", &v, b, sb, value.span, sb);
            }
            if self.same_dim(&v, b, "in", sb, value.span, sb).is_none() {
                return Lowered::Poison;
            }
        }
        if let (Some(a), Some(b)) = (self.const_of(&l), self.const_of(&h)) {
            if a.data.iter().zip(&b.data).any(|(x, y)| x > y) {
                let d = Diagnostic::error(
                    "E0310",
                    "empty range: the lower bound is above the upper bound",
                    lo.span.to(hi.span),
                )
                .with_label("lower > upper");
                self.err(d);
                return Lowered::Poison;
            }
        }
        Lowered::Cons(vec![ConsPart {
            expr: ConstraintExpr::Between {
                value: v.id,
                lo: l.id,
                hi: h.id,
            },
            span,
            inlined_from: None,
        }])
    }

    // -----------------------------------------------------------------------------------------
    // Calls

    fn call(&mut self, cx: &Cx, func: &ast::Ident, args: &[ast::Arg], span: Span) -> Lowered {
        let name = func.name.as_str();
        if let Some(b) = builtin(name) {
            return self.call_builtin(cx, b, args, span);
        }
        if cx.local(name).is_none() {
            if let Some(item) = self.lookup_item(cx.file, name) {
                if self.items[item].kind == ItemTag::Def {
                    return self.call_def(cx, item, func, args, span);
                }
                if self.items[item].kind == ItemTag::Table {
                    return self.call_table(cx, item, func, args, span);
                }
                let d = Diagnostic::error(
                    "E0206",
                    format!(
                        "`{name}` is {}, not a function",
                        self.items[item].kind.word()
                    ),
                    func.span,
                )
                .with_label("not a function")
                .with_secondary(self.items[item].span, "defined here");
                self.err(d);
                return Lowered::Poison;
            }
        }
        let mut d = Diagnostic::error("E0206", format!("unknown function `{name}`"), func.span)
            .with_label("not a built-in or a `def`");
        if matches!(name, "search" | "free") {
            d = d.with_note(format!(
                "`{name}(…)` is only valid as `time = {name}(…)` in `horizon {{ … }}`"
            ));
        } else if let Some(s) =
            self.suggest_in(cx.file, name, |k| k == ItemTag::Def, builtin_names())
        {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        self.err(d);
        Lowered::Poison
    }

    fn call_builtin(&mut self, cx: &Cx, b: &Builtin, args: &[ast::Arg], span: Span) -> Lowered {
        let (name, (min, max)) = (b.name, b.args);
        if let Some(a) = args.iter().find(|a| a.name.is_some()) {
            let d = Diagnostic::error(
                "E0207",
                format!("`{name}` takes no named arguments"),
                a.span,
            )
            .with_label("named argument");
            self.err(d);
            return Lowered::Poison;
        }
        if args.len() < min || args.len() > max {
            let want = if min == max {
                format!("{min}")
            } else if max == usize::MAX {
                format!("at least {min}")
            } else {
                format!("{min} to {max}")
            };
            let d = Diagnostic::error(
                "E0207",
                format!(
                    "`{name}` takes {want} argument{}, found {}",
                    if want == "1" { "" } else { "s" },
                    args.len()
                ),
                span,
            )
            .with_label("wrong number of arguments");
            self.err(d);
            return Lowered::Poison;
        }
        let mut vals = Vec::with_capacity(args.len());
        for a in args {
            vals.push(self.value(cx, &a.value));
        }
        let Some(vals): Option<Vec<Val>> = vals.into_iter().collect() else {
            return Lowered::Poison;
        };
        let spans: Vec<Span> = args.iter().map(|a| a.value.span).collect();
        match self.builtin_apply(cx, b, &vals, &spans, span) {
            Some(v) => Lowered::Val(v),
            None => Lowered::Poison,
        }
    }

    /// The dimension of a product, quotient or power, or E0105 when an exponent leaves
    /// ±127 ([`units::MAX_EXPONENT`]).
    fn dim_op(&mut self, dim: Option<Dim>, span: Span) -> Option<Dim> {
        if dim.is_none() {
            self.err(units::exponent_out_of_range(span));
        }
        dim
    }

    fn wrong_arg(&mut self, name: &str, want: &str, v: &Val, span: Span) -> Option<Val> {
        let d = Diagnostic::error(
            "E0306",
            format!("`{name}` expects {want}, found {}", shape_name(v.shape)),
            span,
        )
        .with_label(format!("this is {}", shape_name(v.shape)));
        self.err(d);
        None
    }

    fn needs_mission(&mut self, name: &str, span: Span) -> Option<usize> {
        let d = Diagnostic::error(
            "E0315",
            format!("`{name}` is not known outside a mission"),
            span,
        )
        .with_label("not a constant")
        .with_note("consts, record fields, inputs and settings must be constants");
        self.err(d);
        None
    }

    /// Types and lowers a call of the built-in `b` on checked arguments `v` (spans `s`), by its
    /// [`Rule`] (check/builtins.rs): scalar functions, vector products and rotations, constant
    /// matrices, and functions of the trajectory.
    fn builtin_apply(
        &mut self,
        cx: &Cx,
        b: &Builtin,
        v: &[Val],
        s: &[Span],
        span: Span,
    ) -> Option<Val> {
        match b.rule {
            Rule::Norm
            | Rule::Abs
            | Rule::Sqrt
            | Rule::Dimensionless(_)
            | Rule::Atan2
            | Rule::Extremum(_) => self.apply_scalar_function(b, v, s, span),
            Rule::Dot | Rule::Cross | Rule::Rotate | Rule::Dcm | Rule::Omega | Rule::Skew => {
                self.apply_vector_function(b, v, s, span)
            }
            Rule::Inv | Rule::Transpose | Rule::Diag => self.apply_matrix_function(b, v, s, span),
            Rule::Altitude
            | Rule::Horizontal
            | Rule::Initial
            | Rule::Final
            | Rule::Integral
            | Rule::Rate => self.apply_trajectory_function(cx, b, v, s, span),
        }
    }

    /// `norm`, `abs`, `sqrt`, the transcendental functions, `atan2`, `min`, `max`.
    fn apply_scalar_function(
        &mut self,
        b: &Builtin,
        v: &[Val],
        s: &[Span],
        span: Span,
    ) -> Option<Val> {
        let name = b.name;
        let a = v[0];
        let un = |op| Node::Unary(op, a.id);
        Some(match b.rule {
            Rule::Norm => {
                if let Shape::Matrix(..) = a.shape {
                    return self.wrong_arg(name, "a vector", &a, s[0]);
                }
                self.val(un(UnaryOp::Norm), Shape::Scalar, a.dim, a.bare)
            }
            Rule::Abs => self.val(un(UnaryOp::Abs), a.shape, a.dim, a.bare),
            Rule::Sqrt => {
                let dim = match a.dim.sqrt() {
                    Some(d) => d,
                    None if !self.dims_on => a.dim,
                    None => {
                        let d = Diagnostic::error(
                            "E0309",
                            format!("`sqrt` of `{}` has no dimension", a.dim),
                            s[0],
                        )
                        .with_label("odd exponents");
                        self.err(d);
                        return None;
                    }
                };
                self.val(un(UnaryOp::Sqrt), a.shape, dim, a.bare)
            }
            Rule::Dimensionless(op) => {
                if !self.dimensionless(&a, name, s[0]) {
                    return None;
                }
                self.val(un(op), a.shape, Dim::NONE, a.bare)
            }
            Rule::Atan2 => {
                let b = v[1];
                if a.shape != Shape::Scalar || b.shape != Shape::Scalar {
                    let bad = if a.shape != Shape::Scalar {
                        (a, s[0])
                    } else {
                        (b, s[1])
                    };
                    return self.wrong_arg(name, "scalars", &bad.0, bad.1);
                }
                self.same_dim(&a, &b, name, span, s[0], s[1])?;
                self.val(
                    Node::Binary(BinaryOp::Atan2, a.id, b.id),
                    Shape::Scalar,
                    Dim::NONE,
                    a.bare && b.bare,
                )
            }
            Rule::Extremum(op) => {
                let mut acc = a;
                for (b, sb) in v[1..].iter().zip(&s[1..]) {
                    if b.shape != acc.shape {
                        self.shape_error(name, &acc, b, span, s[0], *sb);
                        return None;
                    }
                    let dim = self.same_dim(&acc, b, name, span, s[0], *sb)?;
                    acc = self.val(
                        Node::Binary(op, acc.id, b.id),
                        acc.shape,
                        dim,
                        acc.bare && b.bare,
                    );
                }
                acc
            }
            _ => return None,
        })
    }

    /// `dot`, `cross`, `rotate`, `dcm`, `omega`, `skew`.
    fn apply_vector_function(
        &mut self,
        b: &Builtin,
        v: &[Val],
        s: &[Span],
        span: Span,
    ) -> Option<Val> {
        let name = b.name;
        let a = v[0];
        let un = |op| Node::Unary(op, a.id);
        let vec3 = |x: &Val| x.shape == Shape::Vector(3);
        Some(match b.rule {
            Rule::Dot => {
                let b = v[1];
                if !matches!(a.shape, Shape::Vector(_)) {
                    return self.wrong_arg(name, "vectors", &a, s[0]);
                }
                if a.shape != b.shape {
                    return self.wrong_arg(
                        name,
                        &format!("{} as its second argument", shape_name(a.shape)),
                        &b,
                        s[1],
                    );
                }
                let dim = self.dim_op(a.dim.times(b.dim), span)?;
                self.val(
                    Node::Binary(BinaryOp::Dot, a.id, b.id),
                    Shape::Scalar,
                    dim,
                    a.bare && b.bare,
                )
            }
            Rule::Cross => {
                let b = v[1];
                for (x, sx) in [(&a, s[0]), (&b, s[1])] {
                    if !vec3(x) {
                        return self.wrong_arg(name, "vec3 arguments", x, sx);
                    }
                }
                let dim = self.dim_op(a.dim.times(b.dim), span)?;
                self.val(
                    Node::Binary(BinaryOp::Cross, a.id, b.id),
                    Shape::Vector(3),
                    dim,
                    a.bare && b.bare,
                )
            }
            Rule::Rotate => {
                let b = v[1];
                if a.shape != Shape::Vector(4) {
                    return self.wrong_arg(name, "a quat as its first argument", &a, s[0]);
                }
                if !vec3(&b) {
                    return self.wrong_arg(name, "a vec3 as its second argument", &b, s[1]);
                }
                if !self.dimensionless(&a, name, s[0]) {
                    return None;
                }
                self.val(
                    Node::Binary(BinaryOp::Rotate, a.id, b.id),
                    Shape::Vector(3),
                    b.dim,
                    false,
                )
            }
            Rule::Dcm => {
                if a.shape != Shape::Vector(4) {
                    return self.wrong_arg(name, "a quat", &a, s[0]);
                }
                self.val(un(UnaryOp::Dcm), Shape::Matrix(3, 3), Dim::NONE, false)
            }
            Rule::Omega => {
                if !vec3(&a) {
                    return self.wrong_arg(name, "a vec3 of body rates", &a, s[0]);
                }
                self.val(un(UnaryOp::Omega), Shape::Matrix(4, 4), a.dim, false)
            }
            Rule::Skew => {
                if !vec3(&a) {
                    return self.wrong_arg(name, "a vec3", &a, s[0]);
                }
                self.val(un(UnaryOp::Skew), Shape::Matrix(3, 3), a.dim, a.bare)
            }
            _ => return None,
        })
    }

    /// `inv` and `transpose` of constant matrices (E0312 otherwise), `diag`.
    fn apply_matrix_function(
        &mut self,
        b: &Builtin,
        v: &[Val],
        s: &[Span],
        span: Span,
    ) -> Option<Val> {
        let name = b.name;
        let a = v[0];
        if b.rule == Rule::Diag {
            return self.diag(v, s, span);
        }
        let Shape::Matrix(r, c) = a.shape else {
            return self.wrong_arg(name, "a matrix", &a, s[0]);
        };
        if b.rule == Rule::Inv && r != c {
            return self.wrong_arg(name, "a square matrix", &a, s[0]);
        }
        if !self.is_parametric(a.id) {
            let d = Diagnostic::error(
                "E0312",
                format!("`{name}` of a matrix that is not constant"),
                s[0],
            )
            .with_label("depends on the trajectory")
            .with_note(format!(
                "`{name}` applies to constants, params and inputs only"
            ));
            self.err(d);
            return None;
        }
        if b.rule == Rule::Transpose {
            let node = Node::Unary(UnaryOp::Transpose, a.id);
            return Some(self.val(node, Shape::Matrix(c, r), a.dim, a.bare));
        }
        let dim = self.dim_op(Dim::NONE.per(a.dim), span)?;
        let inverse = self.val(Node::Unary(UnaryOp::Inv, a.id), a.shape, dim, false);
        if self.const_of(&a).is_some() && self.const_of(&inverse).is_none() {
            let d = Diagnostic::error("E0312", "`inv` of a singular matrix", s[0])
                .with_label("this matrix has no inverse");
            self.err(d);
            return None;
        }
        Some(inverse)
    }

    /// `diag(a, b, c, …)`: scalars of one dimension (bare zeros match any) on the diagonal.
    fn diag(&mut self, v: &[Val], s: &[Span], span: Span) -> Option<Val> {
        let n = v.len();
        if n.saturating_mul(n) > MAX_ELEMENTS {
            self.err(too_large(Shape::Matrix(n, n), span));
            return None;
        }
        let mut dim = None;
        for (x, sx) in v.iter().zip(s) {
            if x.shape != Shape::Scalar {
                return self.wrong_arg("diag", "scalars", x, *sx);
            }
            if !self.is_bare_zero(x) {
                match dim {
                    None => dim = Some((*x, *sx)),
                    Some((d0, s0)) => {
                        self.same_dim(&d0, x, "diag", span, s0, *sx)?;
                    }
                }
            }
        }
        let dim = dim.map(|(x, _)| x.dim).unwrap_or(Dim::NONE);
        let bare = v.iter().all(|x| x.bare);
        let zero = self.konst(Tensor::scalar(0.0), dim, bare);
        let mut rows = Vec::new();
        for (i, x) in v.iter().enumerate() {
            let items = (0..n)
                .map(|j| if i == j { x.id } else { zero.id })
                .collect();
            rows.push(self.mk(Node::Stack(items), Shape::Vector(n), dim));
        }
        Some(self.val(Node::Stack(rows), Shape::Matrix(n, n), dim, bare))
    }

    /// `altitude`, `horizontal` (by the mission's `frame up`), `initial`, `final`, `integral`,
    /// `rate`: known inside a mission only (E0315).
    fn apply_trajectory_function(
        &mut self,
        cx: &Cx,
        b: &Builtin,
        v: &[Val],
        s: &[Span],
        span: Span,
    ) -> Option<Val> {
        let name = b.name;
        let a = v[0];
        let up = match cx.up {
            Some(up) => up,
            None => self.needs_mission(name, span)?,
        };
        Some(match b.rule {
            Rule::Altitude | Rule::Horizontal => {
                if a.shape != Shape::Vector(3) {
                    return self.wrong_arg(name, "a vec3", &a, s[0]);
                }
                let ix = if b.rule == Rule::Altitude {
                    vec![up]
                } else {
                    (0..3).filter(|&i| i != up).collect()
                };
                self.select(a, ix)
            }
            Rule::Initial | Rule::Final => {
                if self.const_of(&a).is_some() {
                    return Some(a);
                }
                let node = if b.rule == Rule::Initial {
                    Node::Initial(a.id)
                } else {
                    Node::Final(a.id)
                };
                let mut r = self.val(node, a.shape, a.dim, false);
                r.quat = a.quat;
                r
            }
            Rule::Integral => {
                let dim = self.dim_op(a.dim.times(TIME), span)?;
                self.val(Node::Integral(a.id), a.shape, dim, false)
            }
            Rule::Rate => {
                let dim = self.dim_op(a.dim.per(TIME), span)?;
                self.val(Node::Rate(a.id), a.shape, dim, false)
            }
            _ => return None,
        })
    }

    fn call_def(
        &mut self,
        cx: &Cx,
        item: ItemId,
        func: &ast::Ident,
        args: &[ast::Arg],
        span: Span,
    ) -> Lowered {
        let (file, index) = self.item_ast(item);
        let ast::ItemKind::Def { params, body, .. } = &file.items[index].kind else {
            return Lowered::Poison;
        };
        let def_span = self.items[item].span;
        if self.def_stack.contains(&item) {
            let d = Diagnostic::error("E0213", format!("recursive `def` `{}`", func.name), span)
                .with_label("calls itself")
                .with_secondary(def_span, "defined here")
                .with_note("a `def` is inlined where it is called, so it cannot call itself");
            self.err(d);
            return Lowered::Poison;
        }
        // Bind arguments: positional first, then named.
        let mut bound: Vec<Option<(Val, Span)>> = vec![None; params.len()];
        let mut seen_named = false;
        let mut poisoned = false;
        let mut positional = 0;
        for a in args {
            let slot = match &a.name {
                None => {
                    if seen_named {
                        let d = Diagnostic::error(
                            "E0207",
                            "positional argument after a named one",
                            a.span,
                        )
                        .with_label("positional")
                        .with_help("put positional arguments first");
                        self.err(d);
                        return Lowered::Poison;
                    }
                    positional += 1;
                    if positional > params.len() {
                        let d = Diagnostic::error(
                            "E0207",
                            format!(
                                "`{}` takes {} argument{}, found {}",
                                func.name,
                                params.len(),
                                if params.len() == 1 { "" } else { "s" },
                                args.len()
                            ),
                            a.span,
                        )
                        .with_label("extra argument")
                        .with_secondary(def_span, "defined here");
                        self.err(d);
                        return Lowered::Poison;
                    }
                    positional - 1
                }
                Some(n) => {
                    seen_named = true;
                    match params.iter().position(|p| p.name.name == n.name) {
                        Some(i) => i,
                        None => {
                            let names = params.iter().map(|p| p.name.name.as_str());
                            let mut d = Diagnostic::error(
                                "E0207",
                                format!("`{}` has no parameter `{}`", func.name, n.name),
                                n.span,
                            )
                            .with_label("unknown named argument")
                            .with_secondary(def_span, "defined here");
                            if let Some(s) = suggest(&n.name, names) {
                                d = d.with_help(format!("did you mean `{s}`?"));
                            }
                            self.err(d);
                            return Lowered::Poison;
                        }
                    }
                }
            };
            if bound[slot].is_some() {
                let d = Diagnostic::error(
                    "E0207",
                    format!("argument `{}` given twice", params[slot].name.name),
                    a.span,
                )
                .with_label("given again here");
                self.err(d);
                return Lowered::Poison;
            }
            match self.value(cx, &a.value) {
                Some(v) => bound[slot] = Some((v, a.span)),
                None => poisoned = true,
            }
        }
        if poisoned {
            return Lowered::Poison;
        }
        let mut inner = Cx {
            file: self.items[item].file,
            locals: Vec::with_capacity(params.len()),
            up: cx.up,
            poison: Vec::new(),
        };
        self.def_stack.push(item);
        for (p, b) in params.iter().zip(&bound) {
            let v = match (b, &p.default) {
                (Some((v, _)), _) => Some(*v),
                (None, Some(default)) => self.value(&inner, default),
                (None, None) => {
                    let d = Diagnostic::error(
                        "E0207",
                        format!("missing argument `{}` to `{}`", p.name.name, func.name),
                        span,
                    )
                    .with_label(format!("`{}` is not given", p.name.name))
                    .with_secondary(p.span, "parameter declared here");
                    self.err(d);
                    None
                }
            };
            match v {
                Some(v) => inner.locals.push((p.name.name.clone(), v)),
                None => {
                    self.def_stack.pop();
                    return Lowered::Poison;
                }
            }
        }
        let out = self.lower(&inner, body);
        self.def_stack.pop();
        match out {
            Lowered::Cons(parts) => Lowered::Cons(
                parts
                    .into_iter()
                    .map(|p| ConsPart {
                        expr: p.expr,
                        inlined_from: Some(p.inlined_from.unwrap_or(p.span)),
                        span,
                    })
                    .collect(),
            ),
            other => other,
        }
    }
}
