//! Models: params, states, controls, `let`s, `der`s and outputs.
//!
//! A model is checked once on its own (params as placeholders of their declared types), then
//! instantiated by each mission that uses it with the params bound to the mission's values. The
//! second time its body cannot fail (bindings are checked against the declared types), so its
//! diagnostics are muted.

use dsl::ast::{self, ItemKind, ModelStmtKind, TypeExpr, TypeKind};
use dsl::{Diagnostic, Span};

use super::units;
use crate::ir::{self, Dim, ExprArena, ExprId, Node, OutputKind, Shape};

use super::{shape_name, suggest, Checker, Cx, ItemId, Val, MAX_ELEMENTS};

/// A model instantiated in a mission.
pub(crate) struct ModelInstance {
    pub model: ir::Model,
    /// States, controls, lets and outputs by name, for the mission's scope.
    pub names: Vec<(String, Val)>,
}

const TIME: Dim = Dim {
    length: 0,
    mass: 0,
    time: 1,
};

impl Checker<'_> {
    /// Shape, dimension and quat-ness of a declared type (`vec3[m/s]`).
    pub fn decl_type(&mut self, ty: &TypeExpr) -> Option<(Shape, Dim, bool)> {
        let dim = match &ty.unit {
            Some(u) => match units::eval_unit(u) {
                Ok((_, d)) => d,
                Err(d) => {
                    self.err(d);
                    return None;
                }
            },
            None => Dim::NONE,
        };
        if let TypeKind::Vec(n) = ty.kind {
            if n > MAX_ELEMENTS {
                let d = Diagnostic::error("E0305", format!("`vec{n}` is too long"), ty.span)
                    .with_label(format!("at most vec{MAX_ELEMENTS}"));
                self.err(d);
                return None;
            }
        }
        Some(match ty.kind {
            TypeKind::Scalar => (Shape::Scalar, dim, false),
            TypeKind::Vec(n) => (Shape::Vector(n), dim, false),
            TypeKind::Quat => (Shape::Vector(4), dim, true),
            TypeKind::Mat3 => (Shape::Matrix(3, 3), dim, false),
        })
    }

    /// E0308 unless `v` fits the declared `(shape, dim)`; returns `v` with the declared
    /// dimension (a nondimensional file's values take the prelude's dimensions).
    pub fn fit(
        &mut self,
        v: Val,
        (shape, dim, quat): (Shape, Dim, bool),
        span: Span,
        what: &str,
        decl: Span,
    ) -> Option<Val> {
        if v.shape != shape {
            let d = Diagnostic::error(
                "E0308",
                format!(
                    "{what} must be {}, found {}",
                    shape_name(shape),
                    shape_name(v.shape)
                ),
                span,
            )
            .with_label(format!("this is {}", shape_name(v.shape)))
            .with_secondary(decl, "declared here");
            self.err(d);
            return None;
        }
        if self.dims_on && v.dim != dim && !self.is_bare_zero(&v) {
            let d = if v.bare {
                let help = match self.span_text(span) {
                    Some(text) if text.len() <= 40 && !text.contains('\n') => {
                        format!("write the unit: `{text} {dim}`")
                    }
                    _ => format!("write the unit after the number, e.g. `… {dim}`"),
                };
                Diagnostic::error(
                    "E0302",
                    format!("bare number where `{dim}` is needed ({what})"),
                    span,
                )
                .with_label("this number has no unit")
                .with_secondary(decl, format!("declared `{dim}` here"))
                .with_help(help)
            } else {
                Diagnostic::error(
                    "E0308",
                    format!("{what} must be `{dim}`, found `{}`", v.dim),
                    span,
                )
                .with_label(format!("this is `{}`", v.dim))
                .with_secondary(decl, "declared here")
            };
            self.err(d);
            return None;
        }
        // A constant takes the declared dimension in the arena too (nondimensional files).
        let id = match self.arena.as_const(v.id).cloned() {
            Some(t) if v.dim != dim => self.arena.constant(t, dim),
            _ => v.id,
        };
        Some(Val { id, dim, quat, ..v })
    }

    /// The source text under `span`, if it is a span of a loaded file.
    pub fn span_text(&self, span: Span) -> Option<&str> {
        let file = self.sources.files.get(span.file.0 as usize)?;
        file.text.get(span.start as usize..span.end as usize)
    }

    /// The standalone check of a model: params are placeholders of their declared types.
    pub fn check_model(&mut self, item: ItemId) {
        let (file, index) = self.item_ast(item);
        let f = self.items[item].file;
        let ItemKind::Model { stmts, .. } = &file.items[index].kind else {
            return;
        };
        let arena = std::mem::take(&mut self.arena);
        let dims_on = self.dims_on;
        self.dims_on = !self.files[f].nondim;
        let before = self.error_count();
        let mut cx = Cx {
            file: f,
            locals: Vec::new(),
            up: Some(2),
            poison: Vec::new(),
        };
        for st in stmts {
            if let ModelStmtKind::Param { name, ty, default } = &st.kind {
                self.check_unique(&cx, stmts, name);
                let Some(t) = self.decl_type(ty) else {
                    cx.poison.push(name.name.clone());
                    continue;
                };
                if let Some(def) = default {
                    if let Some(v) = self.value(&cx, def) {
                        self.fit(
                            v,
                            t,
                            def.span,
                            &format!("the default of `{}`", name.name),
                            ty.span,
                        );
                    }
                }
                let i = cx.locals.len();
                let id = self.arena.intern(Node::Input(i), t.0, t.1);
                let v = Val {
                    id,
                    shape: t.0,
                    dim: t.1,
                    bare: false,
                    quat: t.2,
                };
                cx.locals.push((name.name.clone(), v));
            }
        }
        let moves = stmts.iter().any(|st| {
            matches!(
                st.kind,
                ModelStmtKind::State { .. } | ModelStmtKind::Control { .. }
            )
        });
        if !moves {
            let d = Diagnostic::error(
                "E0507",
                format!(
                    "model `{}` has no states and no controls",
                    self.items[item].name
                ),
                self.items[item].span,
            )
            .with_label("nothing here is a decision or evolves in time")
            .with_note("a mission optimizes the controls of a model's states over a horizon")
            .with_help("declare `state x: scalar[m]` with its `der x = …`, or a `control`");
            self.err(d);
        }
        self.instantiate(item, cx);
        let after = self.error_count();
        self.bad_models.insert(item, after > before);
        self.arena = arena;
        self.dims_on = dims_on;
    }

    /// Whether the model `item` checked on its own without errors, checking it now if it
    /// has not been (a prelude model is checked on first use, not with its file).
    pub fn model_ok(&mut self, item: ItemId) -> bool {
        if !self.bad_models.contains_key(&item) {
            self.check_model(item);
        }
        !self.bad_models.get(&item).copied().unwrap_or(true)
    }

    fn check_unique(&mut self, cx: &Cx, stmts: &[ast::ModelStmt], name: &ast::Ident) -> bool {
        if cx.locals.iter().any(|(n, _)| *n == name.name) || cx.poison.contains(&name.name) {
            let mut d = Diagnostic::error(
                "E0201",
                format!("`{}` is defined twice in this model", name.name),
                name.span,
            )
            .with_label("defined again here")
            .with_help("rename one of them");
            if let Some(first) = model_name_span(stmts, &name.name, name.span) {
                d = d.with_secondary(first, "first defined here");
            }
            self.err(d);
            return false;
        }
        true
    }

    /// Binds a mission's `model NAME(args)` line: every param by name (or position), defaults
    /// allowed (E0209 for a missing or unknown param, E0308 for a wrong type).
    pub fn bind_model(
        &mut self,
        mcx: &Cx,
        item: ItemId,
        args: &[ast::Arg],
        line: Span,
    ) -> Option<Cx> {
        let (file, index) = self.item_ast(item);
        let ItemKind::Model { name: mname, stmts } = &file.items[index].kind else {
            return None;
        };
        let mut params: Vec<(&ast::Ident, &TypeExpr, Option<&ast::Expr>)> = stmts
            .iter()
            .filter_map(|s| match &s.kind {
                ModelStmtKind::Param { name, ty, default } => Some((name, ty, default.as_ref())),
                _ => None,
            })
            .collect();
        // A param declared twice is E0201 in the model; bind the first one only.
        let mut seen = std::collections::HashSet::new();
        params.retain(|p| seen.insert(p.0.name.as_str()));
        let mut given: Vec<Option<&ast::Arg>> = vec![None; params.len()];
        let mut ok = true;
        let mut positional = 0;
        for a in args {
            let slot = match &a.name {
                Some(n) => match params.iter().position(|p| p.0.name == n.name) {
                    Some(i) => i,
                    None => {
                        let mut d = Diagnostic::error(
                            "E0209",
                            format!("model `{}` has no param `{}`", mname.name, n.name),
                            n.span,
                        )
                        .with_label("unknown param")
                        .with_secondary(mname.span, "model defined here");
                        if let Some(s) = suggest(&n.name, params.iter().map(|p| p.0.name.as_str()))
                        {
                            d = d.with_help(format!("did you mean `{s}`?"));
                        }
                        self.err(d);
                        ok = false;
                        continue;
                    }
                },
                None => {
                    positional += 1;
                    if positional > params.len() {
                        let d = Diagnostic::error(
                            "E0209",
                            format!(
                                "model `{}` has {} params, found more arguments",
                                mname.name,
                                params.len()
                            ),
                            a.span,
                        )
                        .with_label("extra argument");
                        self.err(d);
                        ok = false;
                        continue;
                    }
                    positional - 1
                }
            };
            if given[slot].is_some() {
                let d = Diagnostic::error(
                    "E0212",
                    format!("param `{}` bound twice", params[slot].0.name),
                    a.span,
                )
                .with_label("bound again here");
                self.err(d);
                ok = false;
                continue;
            }
            given[slot] = Some(a);
        }
        let f = self.items[item].file;
        let mut cx = Cx {
            file: f,
            locals: Vec::new(),
            up: mcx.up,
            poison: Vec::new(),
        };
        for ((pname, ty, default), arg) in params.iter().zip(&given) {
            let t = self.decl_type(ty);
            let v = match (arg, default) {
                (Some(a), _) => self.value(mcx, &a.value).map(|v| (v, a.value.span)),
                (None, Some(def)) => {
                    let dims = self.dims_on;
                    self.dims_on = !self.files[f].nondim;
                    let v = self.value(&cx, def).map(|v| (v, def.span));
                    self.dims_on = dims;
                    v
                }
                (None, None) => {
                    let d = Diagnostic::error(
                        "E0209",
                        format!(
                            "param `{}` of model `{}` is not bound",
                            pname.name, mname.name
                        ),
                        line,
                    )
                    .with_label(format!("add `{} = …`", pname.name))
                    .with_secondary(pname.span, format!("`{}: …` declared here", pname.name));
                    self.err(d);
                    None
                }
            };
            match (v, t) {
                (Some((v, span)), Some(t)) => {
                    match self.fit(v, t, span, &format!("param `{}`", pname.name), ty.span) {
                        Some(v) => cx.locals.push((pname.name.clone(), v)),
                        None => ok = false,
                    }
                }
                _ => ok = false,
            }
        }
        ok.then_some(cx)
    }

    /// Declares states and controls, lowers lets, ders and outputs in statement order. `cx`
    /// holds the bound params. `None` when the body has errors.
    pub fn instantiate(&mut self, item: ItemId, mut cx: Cx) -> Option<ModelInstance> {
        let (file, index) = self.item_ast(item);
        let ast_item = &file.items[index];
        let ItemKind::Model { name: mname, stmts } = &ast_item.kind else {
            return None;
        };
        let mut ok = true;
        let mut states: Vec<ir::Var> = Vec::new();
        let mut controls: Vec<ir::Var> = Vec::new();
        let mut names: Vec<(String, Val)> = Vec::new();
        for st in stmts {
            let (name, ty, is_state) = match &st.kind {
                ModelStmtKind::State { name, ty } => (name, ty, true),
                ModelStmtKind::Control { name, ty } => (name, ty, false),
                _ => continue,
            };
            if !self.check_unique(&cx, stmts, name) {
                ok = false;
                continue;
            }
            let Some((shape, dim, quat)) = self.decl_type(ty) else {
                cx.poison.push(name.name.clone());
                ok = false;
                continue;
            };
            let var = ir::Var {
                name: name.name.clone(),
                shape,
                dim,
                span: name.span,
                doc: st.doc.clone(),
            };
            let node = if is_state {
                states.push(var);
                Node::State(states.len() - 1)
            } else {
                controls.push(var);
                Node::Control(controls.len() - 1)
            };
            let v = Val {
                id: self.arena.intern(node, shape, dim),
                shape,
                dim,
                bare: false,
                quat,
            };
            cx.locals.push((name.name.clone(), v));
            names.push((name.name.clone(), v));
        }
        let mut ders: Vec<Option<(ExprId, Span)>> = vec![None; states.len()];
        let mut outputs = Vec::new();
        for st in stmts {
            match &st.kind {
                ModelStmtKind::Let { name, value } | ModelStmtKind::Output { name, value } => {
                    if !self.check_unique(&cx, stmts, name) {
                        ok = false;
                        continue;
                    }
                    let Some(v) = self.value(&cx, value) else {
                        cx.poison.push(name.name.clone());
                        ok = false;
                        continue;
                    };
                    if let ModelStmtKind::Output { .. } = st.kind {
                        let kind = if self.nodewise(v.id) {
                            OutputKind::Nodewise
                        } else {
                            OutputKind::Scalar
                        };
                        outputs.push(ir::Output {
                            name: name.name.clone(),
                            value: v.id,
                            kind,
                            dim: v.dim,
                            span: st.span,
                        });
                    }
                    cx.locals.push((name.name.clone(), v));
                    names.push((name.name.clone(), v));
                }
                ModelStmtKind::Der { state, value } => {
                    if cx.poison.contains(&state.name) {
                        continue;
                    }
                    let Some(i) = states.iter().position(|s| s.name == state.name) else {
                        let what = if controls.iter().any(|c| c.name == state.name) {
                            format!("`{}` is a control, not a state", state.name)
                        } else if cx.locals.iter().any(|(n, _)| *n == state.name) {
                            format!("`{}` is not a state", state.name)
                        } else {
                            format!("`{}` is not a state of this model", state.name)
                        };
                        let mut d = Diagnostic::error(
                            "E0503",
                            format!("`der` of something that is not a state: {what}"),
                            state.span,
                        )
                        .with_label("not a state");
                        if let Some(s) =
                            suggest(&state.name, states.iter().map(|s| s.name.as_str()))
                        {
                            d = d.with_help(format!("did you mean `{s}`?"));
                        }
                        self.err(d);
                        ok = false;
                        continue;
                    };
                    if let Some((_, first)) = ders[i] {
                        let d = Diagnostic::error(
                            "E0502",
                            format!("state `{}` has two `der`s", state.name),
                            st.span,
                        )
                        .with_label("second `der`")
                        .with_secondary(first, "first `der` here");
                        self.err(d);
                        ok = false;
                        continue;
                    }
                    let Some(v) = self.value(&cx, value) else {
                        ok = false;
                        ders[i] = Some((ExprId(0), st.span));
                        continue;
                    };
                    let s = &states[i];
                    let Some(want) = s.dim.per(TIME) else {
                        self.err(units::exponent_out_of_range(st.span));
                        ok = false;
                        continue;
                    };
                    let bad_shape = v.shape != s.shape;
                    let bad_dim = self.dims_on && v.dim != want && !self.is_bare_zero(&v);
                    if bad_shape || bad_dim {
                        let msg = if bad_shape {
                            format!(
                                "`der {}` must be {} like the state, found {}",
                                s.name,
                                shape_name(s.shape),
                                shape_name(v.shape)
                            )
                        } else {
                            format!("`der {}` must be `{want}` (the state's `{}` per second), found `{}`", s.name, s.dim, v.dim)
                        };
                        let d = Diagnostic::error("E0308", msg, value.span)
                            .with_label(if bad_shape {
                                shape_name(v.shape)
                            } else {
                                format!("this is `{}`", v.dim)
                            })
                            .with_secondary(s.span, "state declared here");
                        self.err(d);
                        ok = false;
                    }
                    ders[i] = Some((v.id, st.span));
                }
                _ => {}
            }
        }
        let mut dynamics = Vec::new();
        let mut spans = Vec::new();
        for (s, d) in states.iter().zip(&ders) {
            match d {
                Some((id, span)) => {
                    dynamics.push(*id);
                    spans.push(*span);
                }
                None => {
                    let d = Diagnostic::error(
                        "E0501",
                        format!("state `{}` has no `der`", s.name),
                        s.span,
                    )
                    .with_label("no `der` equation")
                    .with_help(format!("add `der {} = …`", s.name));
                    self.err(d);
                    ok = false;
                }
            }
        }
        ok.then(|| ModelInstance {
            model: ir::Model {
                name: mname.name.clone(),
                states,
                controls,
                dynamics,
                dynamics_spans: spans,
                outputs,
                span: ast_item.span,
            },
            names,
        })
    }

    /// Depends on the current node (states, controls, time) outside `initial`/`final`/`integral`.
    pub fn nodewise(&self, id: ExprId) -> bool {
        nodewise_in(&self.arena, id)
    }
}

/// The span of the name of the first statement of a model body (param, state, control, let or
/// output) that defines `name`, other than the one at `not`.
pub(crate) fn model_name_span(stmts: &[ast::ModelStmt], name: &str, not: Span) -> Option<Span> {
    stmts.iter().find_map(|st| {
        let id = match &st.kind {
            ModelStmtKind::Param { name, .. }
            | ModelStmtKind::State { name, .. }
            | ModelStmtKind::Control { name, .. }
            | ModelStmtKind::Let { name, .. }
            | ModelStmtKind::Output { name, .. } => name,
            ModelStmtKind::Der { .. } => return None,
        };
        (id.name == name && id.span != not).then_some(id.span)
    })
}

pub(crate) fn nodewise_in(arena: &ExprArena, id: ExprId) -> bool {
    arena.reaches(
        id,
        |n| {
            matches!(
                n,
                Node::State(_)
                    | Node::Control(_)
                    | Node::Time
                    | Node::NormalizedTime
                    | Node::Rate(_)
            )
        },
        |n| matches!(n, Node::Initial(_) | Node::Final(_) | Node::Integral(_)),
    )
}
