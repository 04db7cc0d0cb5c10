//! Missions: frame, inputs, the model line, conditions, constraints, objectives, settings.
//!
//! Statements are read in this order whatever their order in the file: `frame` (it decides what
//! `altitude` means), `input`s, the `model` line (its params may use inputs), then the rest in
//! source order. When the model line fails, statements that need the model's names are skipped
//! (their errors would all be cascades).
//!
//! `during a .. b` bounds are `%` literals (fractions of the horizon) or times (seconds); a bare
//! `0` is the start. Under `units nondimensional` a bare number is a time in the file's units.
//! Nested windows intersect when both are in the same unit (else the inner one holds).

use dsl::ast::{self, ConstraintKind, ExprKind, ItemKind, MissionStmtKind};
use dsl::{Diagnostic, Span};

use super::units;
use crate::ir::{self, At, Constraint, Dim, ExprArena, Node, Shape, TimePoint, Window};

use super::expr::ConsPart;
use super::model::ModelInstance;
use super::resolve::BUILTIN_VALUES;
use super::{shape_name, Checker, Cx, ItemId, ItemTag, Lowered, Val};

const TIME: Dim = Dim {
    length: 0,
    mass: 0,
    time: 1,
};

/// A mission's statements after frame, inputs and model (see `Checker::mission_body`).
struct MissionBody {
    constraints: Vec<Constraint>,
    objectives: Vec<ir::Objective>,
    objective_at: Option<Span>,
    /// The `horizon` block, and the horizon it gives with the span of its `time` field.
    horizon_at: Option<Span>,
    horizon: Option<(ir::Horizon, Span)>,
    convexify: Option<(ir::Convexify, Span)>,
    solver: ir::SolverSettings,
    guess: Vec<(String, ir::ExprId, Span)>,
}

impl Checker<'_> {
    pub fn check_mission(&mut self, file: usize, index: usize) -> Option<ir::Mission> {
        let ast = self.files[file].ast.clone();
        let item = &ast.items[index];
        let ItemKind::Mission { name, stmts } = &item.kind else {
            return None;
        };
        self.arena = ExprArena::default();
        self.dims_on = !self.files[file].nondim;
        self.mute = 0;
        let before = self.error_count();

        let up = self.mission_frame(stmts);
        let mut cx = Cx {
            file,
            locals: Vec::new(),
            up: Some(up),
            poison: Vec::new(),
        };
        let inputs = self.mission_inputs(&mut cx, stmts);
        let model = self.mission_model(&mut cx, name, stmts, &inputs);
        let body = self.mission_body(&cx, stmts, model.as_ref());
        self.mission_complete(name, &body);
        if self.error_count() > before {
            return None;
        }
        let model = model?;
        let (horizon, _) = body.horizon?;
        Some(ir::Mission {
            name: name.name.clone(),
            doc: item.doc.clone(),
            span: item.span,
            exprs: std::mem::take(&mut self.arena),
            model: model.model,
            up,
            inputs,
            constraints: body.constraints,
            objectives: body.objectives,
            horizon,
            convexify: body.convexify.map(|c| c.0).unwrap_or(ir::Convexify::Auto),
            solver: body.solver,
            guess: body.guess,
            nondimensional: self.files[file].nondim,
        })
    }

    /// `frame up = x|y|z` (default z): the index of the altitude axis.
    fn mission_frame(&mut self, stmts: &[ast::MissionStmt]) -> usize {
        let mut up = 2;
        let mut frame_at: Option<Span> = None;
        for st in stmts {
            if let MissionStmtKind::Frame { key, value } = &st.kind {
                if let Some(first) = frame_at {
                    self.duplicate("frame", st.span, first);
                    continue;
                }
                frame_at = Some(st.span);
                if key.name != "up" {
                    let d = Diagnostic::error(
                        "E0216",
                        format!("unknown frame setting `{}`", key.name),
                        key.span,
                    )
                    .with_label("expected `up`")
                    .with_help("write `frame up = x`, `y` or `z`");
                    self.err(d);
                    continue;
                }
                match value.name.as_str() {
                    "x" => up = 0,
                    "y" => up = 1,
                    "z" => up = 2,
                    other => {
                        let d = Diagnostic::error(
                            "E0216",
                            format!("unknown frame axis `{other}`"),
                            value.span,
                        )
                        .with_label("expected `x`, `y` or `z`");
                        self.err(d);
                    }
                }
            }
        }
        up
    }

    /// The mission's `input`s, each a constant, bound in `cx` as `Node::Input`s.
    fn mission_inputs(&mut self, cx: &mut Cx, stmts: &[ast::MissionStmt]) -> Vec<ir::Input> {
        let file = cx.file;
        let mut inputs: Vec<ir::Input> = Vec::new();
        for st in stmts {
            let MissionStmtKind::Input { name: iname, value } = &st.kind else {
                continue;
            };
            if !self.unique_in_mission(cx, stmts, iname) {
                continue;
            }
            if self.input_uses_model(file, stmts, iname, value) {
                cx.poison.push(iname.name.clone());
                continue;
            }
            let ccx = Cx::constant(file);
            let Some((t, v)) = self.const_value(&ccx, value) else {
                cx.poison.push(iname.name.clone());
                continue;
            };
            let i = inputs.len();
            let id = self.arena.intern(Node::Input(i), t.shape, v.dim);
            cx.locals.push((
                iname.name.clone(),
                Val {
                    id,
                    shape: t.shape,
                    dim: v.dim,
                    bare: v.bare,
                    quat: v.quat,
                },
            ));
            inputs.push(ir::Input {
                name: iname.name.clone(),
                value: t,
                dim: v.dim,
                span: st.span,
            });
        }

        inputs
    }

    /// The `model NAME(…)` line: its instance (params bound, possibly to inputs), whose names
    /// are bound in `cx` (E0201 where an input has one of them).
    fn mission_model(
        &mut self,
        cx: &mut Cx,
        name: &ast::Ident,
        stmts: &[ast::MissionStmt],
        inputs: &[ir::Input],
    ) -> Option<ModelInstance> {
        let file = cx.file;
        let mut model_line: Option<(&ast::Ident, &Vec<ast::Arg>, Span)> = None;
        for st in stmts {
            if let MissionStmtKind::Model { name: m, args } = &st.kind {
                match model_line {
                    Some((_, _, first)) => self.duplicate("model", st.span, first),
                    None => model_line = Some((m, args, st.span)),
                }
            }
        }
        let mut model = None;
        let mut model_item = None;
        match model_line {
            None => {
                let d = Diagnostic::error(
                    "E0215",
                    format!("mission `{}` has no `model`", name.name),
                    name.span,
                )
                .with_label("no `model NAME(…)` line")
                .with_help(
                    "add e.g. `model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5e-4 s/m)`",
                );
                self.err(d);
            }
            Some((m, args, span)) => match self.lookup_item(file, &m.name) {
                Some(it) if self.items[it].kind == ItemTag::Model => {
                    model_item = Some(it);
                    if let Some(bound) = self.bind_model(cx, it, args, span) {
                        if self.model_ok(it) {
                            self.mute += 1;
                            model = self.instantiate(it, bound);
                            self.mute -= 1;
                        }
                    }
                }
                other => {
                    let mut d =
                        Diagnostic::error("E0208", format!("unknown model `{}`", m.name), m.span)
                            .with_label("not a model");
                    if let Some(it) = other {
                        d = d.with_secondary(
                            self.items[it].span,
                            format!("`{}` is {}", m.name, self.items[it].kind.word()),
                        );
                    } else if let Some(s) =
                        self.suggest_in(file, &m.name, |k| k == ItemTag::Model, [])
                    {
                        d = d.with_help(format!("did you mean `{s}`?"));
                    }
                    self.err(d);
                }
            },
        }
        if let (Some(inst), Some(it), Some((_, _, line))) = (&model, model_item, model_line) {
            self.const_shadowed_by_model(file, it, &inst.names, line);
        }
        if let Some(inst) = &model {
            for (n, v) in &inst.names {
                if let Some(inp) = inputs.iter().find(|i| i.name == *n) {
                    let d = Diagnostic::error(
                        "E0201",
                        format!("input `{n}` has the name of a model variable"),
                        inp.span,
                    )
                    .with_label(format!("the model already defines `{n}`"))
                    .with_help("rename the input");
                    let first = model_item.and_then(|it| {
                        let (ast, index) = self.item_ast(it);
                        match &ast.items[index].kind {
                            ItemKind::Model { stmts, .. } => {
                                super::model::model_name_span(stmts, n, Span::default())
                            }
                            _ => None,
                        }
                    });
                    let d = match first {
                        Some(f) => d.with_secondary(f, format!("`{n}` is defined here")),
                        None => d,
                    };
                    self.err(d);
                }
                cx.locals.push((n.clone(), *v));
            }
        }

        model
    }

    /// Everything but frame, inputs and model, in source order: conditions, constraints,
    /// objectives and settings (each setting block at most once).
    fn mission_body(
        &mut self,
        cx: &Cx,
        stmts: &[ast::MissionStmt],
        model: Option<&ModelInstance>,
    ) -> MissionBody {
        let file = cx.file;
        let mut constraints = Vec::new();
        let mut objectives: Vec<ir::Objective> = Vec::new();
        let mut horizon: Option<(ir::Horizon, Span)> = None;
        let mut horizon_at: Option<Span> = None;
        let mut convexify: Option<(ir::Convexify, Span)> = None;
        let mut convexify_at: Option<Span> = None;
        let mut solver_at: Option<Span> = None;
        let mut solver = ir::SolverSettings::default();
        let mut guess_at: Option<Span> = None;
        let mut guess = Vec::new();
        let mut objective_at: Option<Span> = None;
        for st in stmts {
            match &st.kind {
                MissionStmtKind::Boundary { at, conditions } => {
                    if model.is_none() {
                        continue;
                    }
                    let at = match at {
                        ast::BoundaryAt::Initial => At::Initial,
                        ast::BoundaryAt::Final => At::Final,
                    };
                    for c in conditions {
                        match self.lower(cx, c) {
                            Lowered::Cons(parts) => push_parts(&mut constraints, parts, at),
                            Lowered::Val(_) => self.not_a_constraint(c.span, "condition"),
                            Lowered::Poison => {}
                        }
                    }
                }
                MissionStmtKind::SubjectTo { constraints: cs } => {
                    if model.is_none() {
                        continue;
                    }
                    self.constraint_block(cx, cs, Window::WHOLE, &mut constraints);
                }
                MissionStmtKind::Objective {
                    then_,
                    sense,
                    sense_span,
                    value,
                } => {
                    match (then_, objective_at) {
                        (None, Some(first)) => {
                            let d = Diagnostic::error("E0212", "a second objective", *sense_span)
                                .with_label("the mission already has an objective")
                                .with_secondary(first, "first objective here")
                                .with_help("write `then minimize …` for a lexicographic (prioritized) objective");
                            self.err(d);
                            continue;
                        }
                        (Some(t), None) => {
                            let d = Diagnostic::error("E0212", "`then` before any objective", *t)
                                .with_label("nothing to follow")
                                .with_help("the first objective is `minimize …` or `maximize …`");
                            self.err(d);
                            continue;
                        }
                        _ => {}
                    }
                    objective_at.get_or_insert(st.span);
                    if model.is_none() {
                        continue;
                    }
                    if let Some(o) = self.objective(cx, *sense, value, st.span) {
                        objectives.push(o);
                    }
                }
                MissionStmtKind::Horizon { fields } => {
                    if let Some(first) = horizon_at {
                        self.duplicate("horizon", st.span, first);
                        continue;
                    }
                    horizon_at = Some(st.span);
                    if let Some(h) = self.horizon(file, fields, st.span) {
                        let time_at = fields
                            .iter()
                            .find(|f| f.name.name == "time")
                            .map_or(st.span, |f| f.span);
                        horizon = Some((h, time_at));
                    }
                }
                MissionStmtKind::Convexify { method, fields } => {
                    if let Some(first) = convexify_at {
                        self.duplicate("convexify", st.span, first);
                        continue;
                    }
                    convexify_at = Some(st.span);
                    if let Some(c) = self.convexify(file, method, fields.as_deref()) {
                        convexify = Some((c, st.span));
                    }
                }
                MissionStmtKind::Solver { fields } => {
                    if let Some(first) = solver_at {
                        self.duplicate("solver", st.span, first);
                        continue;
                    }
                    solver_at = Some(st.span);
                    solver = self.solver(file, fields);
                }
                MissionStmtKind::Guess { fields } => {
                    if let Some(first) = guess_at {
                        self.duplicate("guess", st.span, first);
                        continue;
                    }
                    guess_at = Some(st.span);
                    if let Some(inst) = &model {
                        guess = self.guess(cx, &inst.model, fields);
                    }
                }
                MissionStmtKind::Model { .. }
                | MissionStmtKind::Frame { .. }
                | MissionStmtKind::Input { .. } => {}
            }
        }
        MissionBody {
            constraints,
            objectives,
            objective_at,
            horizon_at,
            horizon,
            convexify,
            solver,
            guess,
        }
    }

    /// What needs the whole mission: the time mode against the method, integrals in
    /// constraints, and the objective and horizon every mission must have (E0215).
    fn mission_complete(&mut self, name: &ast::Ident, body: &MissionBody) {
        let MissionBody {
            constraints,
            horizon,
            horizon_at,
            convexify,
            objective_at,
            ..
        } = body;
        if let (Some((h, time_at)), Some((c, convexify_at))) = (&horizon, &convexify) {
            self.time_matches_method(h, *time_at, c, *convexify_at);
        }
        self.integrals_in_constraints(constraints);
        if objective_at.is_none() {
            let d = Diagnostic::error(
                "E0215",
                format!("mission `{}` has no objective", name.name),
                name.span,
            )
            .with_label("no `minimize` or `maximize`")
            .with_help("add e.g. `minimize fuel`");
            self.err(d);
        }
        if horizon_at.is_none() {
            let d = Diagnostic::error(
                "E0215",
                format!("mission `{}` has no horizon", name.name),
                name.span,
            )
            .with_label("no `horizon { … }`")
            .with_help("add e.g. `horizon { step = 1 s  time = search(20 s .. 150 s) }`");
            self.err(d);
        }
    }

    /// E0506: `time = free(…)` is time dilation inside successive convexification (Szmuk
    /// 2018), which lossless convexification does not have. (`time = search(…)` works with
    /// both: a golden-section search over fixed-tf solves of either method.)
    fn time_matches_method(
        &mut self,
        h: &ir::Horizon,
        time_at: Span,
        c: &ir::Convexify,
        convexify_at: Span,
    ) {
        if !matches!(
            (&h.time, c),
            (ir::TimeOfFlight::Free { .. }, ir::Convexify::Lossless)
        ) {
            return;
        }
        let d = Diagnostic::error(
            "E0506",
            "`time = free(…)` needs `convexify successive`, but the mission uses `convexify lossless`",
            time_at,
        )
        .with_label("needs `convexify successive`")
        .with_secondary(convexify_at, "`convexify lossless` chosen here")
        .with_help(
            "write `convexify successive` (or `auto`), or search tf with `time = search(a .. b)`",
        );
        self.err(d);
    }

    /// E0201 for a `const` or record visible in the mission's file that has the name of a
    /// variable of the mission's model: inside the mission the model's name wins, so
    /// `final { v = v }` would silently constrain the state to itself.
    fn const_shadowed_by_model(
        &mut self,
        file: usize,
        model: ItemId,
        names: &[(String, Val)],
        line: Span,
    ) {
        let model_name = self.items[model].name.clone();
        let (ast, index) = self.item_ast(model);
        let ItemKind::Model { stmts, .. } = &ast.items[index].kind else {
            return;
        };
        for (n, _) in names {
            let Some(&id) = self.files[file].scope.get(n) else {
                continue;
            };
            let info = &self.items[id];
            if !matches!(info.kind, ItemTag::Const | ItemTag::Record(_)) {
                continue;
            }
            let what = info.kind.word().trim_start_matches("a ");
            let mut d = Diagnostic::error(
                "E0201",
                format!("{what} `{n}` has the name of a variable of model `{model_name}`"),
                info.span,
            )
            .with_label(format!(
                "hidden by the model's `{n}` in every mission that uses `{model_name}`"
            ))
            .with_secondary(line, format!("this mission uses model `{model_name}`"));
            if let Some(at) = super::model::model_name_span(stmts, n, Span::default()) {
                d = d.with_secondary(at, format!("`{n}` is defined here"));
            }
            self.err(d.with_help(format!(
                "rename the {what} (inside a mission `{n}` means the model's variable)"
            )));
            // Reported once, not again as unused.
            self.used.insert(id);
        }
    }

    pub fn duplicate(&mut self, what: &str, span: Span, first: Span) {
        let d = Diagnostic::error("E0212", format!("duplicate `{what}`"), span)
            .with_label(format!("a second `{what}`"))
            .with_secondary(first, "first one here");
        self.err(d);
    }

    fn unique_in_mission(
        &mut self,
        cx: &Cx,
        stmts: &[ast::MissionStmt],
        name: &ast::Ident,
    ) -> bool {
        let n = name.name.as_str();
        if BUILTIN_VALUES.contains(&n) || super::builtins::builtin(n).is_some() {
            let d = Diagnostic::error(
                "E0201",
                format!("`{n}` is a built-in name and cannot be redefined"),
                name.span,
            )
            .with_label("built-in")
            .with_help("choose another name");
            self.err(d);
            return false;
        }
        let first = if cx.locals.iter().any(|(l, _)| l == n) || cx.poison.iter().any(|p| p == n) {
            // An earlier input of this mission.
            stmts.iter().find_map(|st| match &st.kind {
                MissionStmtKind::Input { name: i, .. } if i.name == n && i.span != name.span => {
                    Some((i.span, false))
                }
                _ => None,
            })
        } else {
            self.files[cx.file]
                .scope
                .get(n)
                .map(|&id| (self.items[id].span, self.items[id].file == 0))
        };
        match first {
            None => true,
            Some((first, prelude)) => {
                let d = Diagnostic::error("E0201", format!("`{n}` is defined twice"), name.span)
                    .with_label("defined again here")
                    .with_secondary(
                        first,
                        if prelude {
                            "defined in the prelude"
                        } else {
                            "first defined here"
                        },
                    )
                    .with_help("rename one of them");
                self.err(d);
                false
            }
        }
    }

    /// E0315 when the value of input `iname` names the time (`t`, `tf`, `tau`) or a state,
    /// control, `let` or output of the mission's model (and no constant of that name is in
    /// scope): inputs are constants, known before solving.
    fn input_uses_model(
        &mut self,
        file: usize,
        stmts: &[ast::MissionStmt],
        iname: &ast::Ident,
        value: &ast::Expr,
    ) -> bool {
        let note = "an input is a constant: its value is known before solving (literals, consts, record fields)";
        let mut names = Vec::new();
        super::items::collect_names(value, &mut names);
        for id in &names {
            let what = match id.name.as_str() {
                "t" => "the time",
                "tf" => "the final time",
                "tau" => "the normalized time",
                _ => continue,
            };
            let d = Diagnostic::error(
                "E0315",
                format!(
                    "input `{}` must be a constant, but `{}` is {what}",
                    iname.name, id.name
                ),
                id.span,
            )
            .with_label(format!("{what}: not known before solving"))
            .with_note(note);
            self.err(d);
            return true;
        }
        let Some(model) = stmts.iter().find_map(|st| match &st.kind {
            MissionStmtKind::Model { name, .. } => self.files[file].scope.get(&name.name).copied(),
            _ => None,
        }) else {
            return false;
        };
        let (ast, index) = self.item_ast(model);
        let ItemKind::Model {
            name: mname,
            stmts: body,
        } = &ast.items[index].kind
        else {
            return false;
        };
        for id in names {
            if self.files[file].scope.contains_key(&id.name) {
                continue;
            }
            let found = body.iter().find_map(|st| {
                let (n, what) = match &st.kind {
                    ast::ModelStmtKind::State { name, .. } => (name, "a state"),
                    ast::ModelStmtKind::Control { name, .. } => (name, "a control"),
                    ast::ModelStmtKind::Let { name, .. } => (name, "a `let`"),
                    ast::ModelStmtKind::Output { name, .. } => (name, "an output"),
                    _ => return None,
                };
                (n.name == id.name).then_some((n.span, what))
            });
            let Some((decl, what)) = found else { continue };
            let d = Diagnostic::error(
                "E0315",
                format!(
                    "input `{}` must be a constant, but `{}` is {what} of model `{}`",
                    iname.name, id.name, mname.name
                ),
                id.span,
            )
            .with_label(format!("{what}: not known before solving"))
            .with_secondary(decl, format!("`{}` declared here", id.name))
            .with_note(note)
            .with_help("to use the trajectory, write a constraint or an `output` instead");
            self.err(d);
            return true;
        }
        false
    }

    /// E0404: an `integral(…)` of a constraint must be a term of a sum with constant weights
    /// (`integral(norm(T)) <= 300 kN*s`), of an integrand without `integral`/`rate`: that is
    /// what successive convexification discretizes (the trapezoid sum of the integrand's node
    /// values), and lossless convexification takes no integral constraint at all (E0505).
    fn integrals_in_constraints(&mut self, constraints: &[Constraint]) {
        let integral = |n: &Node| matches!(n, Node::Integral(_));
        if !constraints.iter().any(|c| {
            constraint_sides(&c.expr)
                .iter()
                .any(|&e| self.arena.reaches(e, integral, |_| false))
        }) {
            return;
        }
        let dps = crate::analysis::deps::all(&self.arena);
        for c in constraints {
            let why = constraint_sides(&c.expr)
                .iter()
                .find_map(|&e| misplaced_integral(&self.arena, &dps, e));
            if let Some((why, label)) = why {
                let d = Diagnostic::error("E0404", format!("`integral(…)` {why}"), c.span)
                    .with_label(label)
                    .with_help("a constraint may add integrals with constant factors, e.g. `integral(norm(T)) <= 300 kN*s` or `2 * integral(a) - integral(b) <= final(c)`");
                self.err(d);
            }
        }
    }

    fn not_a_constraint(&mut self, span: Span, what: &str) {
        let d = Diagnostic::error("E0310", format!("not a {what}: expected a comparison"), span)
            .with_label("this is a value")
            .with_help("a constraint is `a = b`, `a <= b`, `a >= b`, `a in lo .. hi`, `and` of those, or a constraint `def` such as `glide_slope(r, 4 deg)`");
        self.err(d);
    }

    fn constraint_block(
        &mut self,
        cx: &Cx,
        cs: &[ast::ConstraintStmt],
        window: Window,
        out: &mut Vec<Constraint>,
    ) {
        for c in cs {
            match &c.kind {
                ConstraintKind::Expr(e) => match self.lower(cx, e) {
                    Lowered::Cons(parts) => push_parts(out, parts, At::Path(window)),
                    Lowered::Val(_) => self.not_a_constraint(e.span, "constraint"),
                    Lowered::Poison => {}
                },
                ConstraintKind::During { start, end, body } => {
                    let Some(w) = self.window(cx.file, start, end) else {
                        continue;
                    };
                    let w = intersect(window, w);
                    self.constraint_block(cx, body, w, out);
                }
            }
        }
    }

    fn time_point(&mut self, file: usize, e: &ast::Expr) -> Option<TimePoint> {
        let percent =
            matches!(&e.kind, ExprKind::Number { unit: Some(u), .. } if units::is_percent(u));
        let (t, v) = self.const_value(&Cx::constant(file), e)?;
        let bad = |ck: &mut Checker, msg: String, label: &str| {
            let d = Diagnostic::error("E0313", msg, e.span)
                .with_label(label)
                .with_help(
                "write the window in % of the horizon (`0% .. 40%`) or in seconds (`0 s .. 20 s`)",
            );
            ck.err(d);
            None
        };
        if t.shape != Shape::Scalar {
            return bad(
                self,
                format!(
                    "a `during` bound must be a scalar, found {}",
                    shape_name(t.shape)
                ),
                "not a scalar",
            );
        }
        let x = t.data[0];
        if percent {
            if !(0.0..=1.0).contains(&x) {
                return bad(
                    self,
                    format!("`during` bound {} % is outside 0 % .. 100 %", x * 100.0),
                    "outside 0 % .. 100 % (0 % is the start, 100 % the end)",
                );
            }
            Some(TimePoint::Fraction(x))
        } else if v.dim == TIME || (!self.dims_on && v.dim.is_none()) {
            if x < 0.0 {
                return bad(
                    self,
                    "a `during` bound is before the start".into(),
                    "negative time",
                );
            }
            Some(TimePoint::Seconds(x))
        } else if self.is_bare_zero(&v) {
            Some(TimePoint::Fraction(0.0))
        } else {
            bad(
                self,
                format!("a `during` bound must be in % or s, found `{}`", v.dim),
                "not a time",
            )
        }
    }

    fn window(&mut self, file: usize, start: &ast::Expr, end: &ast::Expr) -> Option<Window> {
        // One error per window: the end is read only when the start is fine.
        let a = self.time_point(file, start)?;
        let b = self.time_point(file, end)?;
        let after = match (a, b) {
            (TimePoint::Fraction(x), TimePoint::Fraction(y))
            | (TimePoint::Seconds(x), TimePoint::Seconds(y)) => x > y,
            _ => false,
        };
        if after {
            let d = Diagnostic::error(
                "E0313",
                "`during` window starts after it ends",
                start.span.to(end.span),
            )
            .with_label("start > end");
            self.err(d);
            return None;
        }
        Some(Window { start: a, end: b })
    }

    fn objective(
        &mut self,
        cx: &Cx,
        sense: ast::Sense,
        value: &ast::Expr,
        span: Span,
    ) -> Option<ir::Objective> {
        let v = self.value(cx, value)?;
        if v.shape != Shape::Scalar {
            let d = Diagnostic::error(
                "E0314",
                format!(
                    "the objective must be a scalar, found {}",
                    shape_name(v.shape)
                ),
                value.span,
            )
            .with_label(format!("this is {}", shape_name(v.shape)))
            .with_help("take a norm or a component, e.g. `norm(horizontal(final(r)))`");
            self.err(d);
            return None;
        }
        if self.nodewise(v.id) {
            let d = Diagnostic::error("E0314", "the objective depends on the current node", value.span)
                .with_label("a trajectory, not one number")
                .with_help("build it from `final(…)`, `initial(…)`, `integral(…)`, `tf` and scalar outputs, e.g. `integral(norm(T))`");
            self.err(d);
            return None;
        }
        Some(ir::Objective {
            sense: match sense {
                ast::Sense::Minimize => ir::Sense::Minimize,
                ast::Sense::Maximize => ir::Sense::Maximize,
            },
            value: v.id,
            span,
        })
    }

    fn guess(
        &mut self,
        cx: &Cx,
        model: &ir::Model,
        fields: &[ast::Field],
    ) -> Vec<(String, crate::ir::ExprId, Span)> {
        let mut out: Vec<(String, crate::ir::ExprId, Span)> = Vec::new();
        for f in fields {
            let key = f.name.name.as_str();
            if let Some((_, _, first)) = out.iter().find(|(n, _, _)| n == key) {
                let first = *first;
                self.duplicate(key, f.span, first);
                continue;
            }
            let target = if key == "tf" {
                Some((Shape::Scalar, TIME, "tf"))
            } else {
                model
                    .states
                    .iter()
                    .chain(&model.controls)
                    .find(|v| v.name == key)
                    .map(|v| (v.shape, v.dim, "variable"))
            };
            let Some((shape, dim, _)) = target else {
                let names: Vec<&str> = model
                    .states
                    .iter()
                    .chain(&model.controls)
                    .map(|v| v.name.as_str())
                    .chain(["tf"])
                    .collect();
                let mut d =
                    Diagnostic::error("E0211", format!("unknown `guess` key `{key}`"), f.name.span)
                        .with_label("not a state, a control or `tf`")
                        .with_note(format!("keys: {}", names.join(", ")));
                if let Some(s) = super::settings::suggest_key(key, names.iter().copied()) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.err(d);
                continue;
            };
            let Some(v) = self.value(cx, &f.value) else {
                continue;
            };
            if v.shape != shape || (self.dims_on && v.dim != dim && !self.is_bare_zero(&v)) {
                let (want, found) = if v.shape != shape {
                    (shape_name(shape), shape_name(v.shape))
                } else {
                    (format!("`{dim}`"), format!("`{}`", v.dim))
                };
                let d = Diagnostic::error(
                    "E0311",
                    format!("`guess {key}` must be {want}, found {found}"),
                    f.value.span,
                )
                .with_label(format!("this is {found}"));
                self.err(d);
                continue;
            }
            // The reference's tf sets the node count of a `step` grid before any input is
            // read (`successive::formulate::horizon`): an expression of an input or of `tau`
            // would be dropped there without a word, so it is refused here.
            if key == "tf" && self.arena.as_const(v.id).is_none() {
                let d = Diagnostic::error(
                    "E0311",
                    "`guess tf` must be a constant duration",
                    f.value.span,
                )
                .with_label("this depends on an input or on `tau`")
                .with_note(
                    "the initial tf is fixed before the inputs are read (it sets the node count)",
                )
                .with_help("write a duration such as `tf = 70 s`");
                self.err(d);
                continue;
            }
            out.push((key.to_string(), v.id, f.span));
        }
        out
    }
}

fn constraint_sides(e: &ir::ConstraintExpr) -> Vec<ir::ExprId> {
    match *e {
        ir::ConstraintExpr::Compare { lhs, rhs, .. } => vec![lhs, rhs],
        ir::ConstraintExpr::Between { value, lo, hi } => vec![value, lo, hi],
    }
}

/// Why an `integral` in `e` is not a term of a sum with constant weights (see
/// [`Checker::integrals_in_constraints`]), if it is not.
fn misplaced_integral(
    arena: &ExprArena,
    dps: &[crate::analysis::deps::Deps],
    e: ir::ExprId,
) -> Option<(&'static str, &'static str)> {
    use ir::{BinaryOp, UnaryOp};
    const NOT_A_SUM: &str = "not a sum of integrals with constant weights";
    let reaches = |x: ir::ExprId, hit: fn(&Node) -> bool| arena.reaches(x, hit, |_| false);
    if !reaches(e, |n| matches!(n, Node::Integral(_))) {
        return None;
    }
    let constant = |x: ir::ExprId| {
        arena.shape(x) == Shape::Scalar && dps.get(x.0 as usize).is_some_and(|d| d.is_param())
    };
    match *arena.node(e) {
        Node::Integral(g) => reaches(g, |n| matches!(n, Node::Integral(_) | Node::Rate(_)))
            .then_some((
                "of an expression that holds `integral` or `rate` is not supported",
                "the integrand must be a function of the current node",
            )),
        Node::Binary(BinaryOp::Add | BinaryOp::Sub, a, b) => {
            misplaced_integral(arena, dps, a).or_else(|| misplaced_integral(arena, dps, b))
        }
        Node::Unary(UnaryOp::Neg, a) | Node::Select(a, _) => misplaced_integral(arena, dps, a),
        Node::Binary(BinaryOp::Mul, a, b) if constant(a) => misplaced_integral(arena, dps, b),
        Node::Binary(BinaryOp::Mul, a, b) if constant(b) => misplaced_integral(arena, dps, a),
        Node::Binary(BinaryOp::Div, a, b) if constant(b) => misplaced_integral(arena, dps, a),
        Node::Binary(BinaryOp::Mul | BinaryOp::Div, ..) => Some((
            "multiplied or divided by something that is not a constant scalar",
            NOT_A_SUM,
        )),
        _ => Some(("inside a nonlinear expression is not supported", NOT_A_SUM)),
    }
}

fn push_parts(out: &mut Vec<Constraint>, parts: Vec<ConsPart>, at: At) {
    out.extend(parts.into_iter().map(|p| Constraint {
        expr: p.expr,
        at,
        span: p.span,
        inlined_from: p.inlined_from,
    }));
}

/// A nested `during` window: the intersection when both are in the same unit, else the inner.
fn intersect(outer: Window, inner: Window) -> Window {
    let later = |a: TimePoint, b: TimePoint| match (a, b) {
        (TimePoint::Fraction(x), TimePoint::Fraction(y)) => TimePoint::Fraction(x.max(y)),
        (TimePoint::Seconds(x), TimePoint::Seconds(y)) => TimePoint::Seconds(x.max(y)),
        (_, b) => b,
    };
    let earlier = |a: TimePoint, b: TimePoint| match (a, b) {
        (TimePoint::Fraction(x), TimePoint::Fraction(y)) => TimePoint::Fraction(x.min(y)),
        (TimePoint::Seconds(x), TimePoint::Seconds(y)) => TimePoint::Seconds(x.min(y)),
        (_, b) => b,
    };
    Window {
        start: later(outer.start, inner.start),
        end: earlier(outer.end, inner.end),
    }
}
