//! The closed-loop items (docs/language.md §13.2): `simulation`, `campaign` and `sweep` → their
//! IR ([`ir::Simulation`], [`ir::Campaign`], [`ir::Sweep`]).
//!
//! Checked after the missions, because each names one: a simulation its mission (its truth
//! model is bound like a mission's `model` line, in the mission's frame), a campaign its
//! simulation, a sweep either. A name that refers to an item whose own check failed is silent
//! (no cascade). Codes: E0220 a reference that is missing, unknown or of the wrong kind (a
//! dispersed or varied name that is no input or field included), E0221 an unknown or repeated
//! key, E0316 a distribution that cannot be drawn (σ < 0, `uniform(a, b)` with a > b, wrong
//! arguments), E0317 a setting outside its domain (a controller faster than the truth, a step
//! that is not positive, zero runs); dimensions are E0301/E0302 as everywhere.

use dsl::ast::{self, ExprKind, ItemKind};
use dsl::{Diagnostic, Span};
use runtime::campaign::{DistSpec, Quantity};
use runtime::sim::{self, ErrorSpec, ErrorTarget, Occurrence};

use super::units;
use super::{suggest, Checker, Cx, ItemTag};
use crate::ir::{self, Dim, Shape, Tensor};

const TIME: Dim = Dim {
    length: 0,
    mass: 0,
    time: 1,
};
const RATE: Dim = Dim {
    length: 0,
    mass: 0,
    time: -1,
};

/// The keys of `control pid { … }`.
const PID_KEYS: [&str; 6] = ["rate", "preset", "kp", "ki", "kd", "anti_windup"];
const SIMULATION_SETTINGS: [&str; 2] = ["step", "end"];
const CAMPAIGN_SETTINGS: [&str; 4] = ["runs", "seed", "fuel_capacity", "max_miss"];

/// What a reference to another item resolved to.
enum Found<T> {
    Yes(T),
    /// Reported already (here or where the item failed its own check).
    Silent,
}

impl Checker<'_> {
    /// Checks every closed-loop item of the root file, in file order by kind (simulations
    /// first: campaigns and sweeps name them).
    pub(crate) fn check_closed_loop(&mut self, root: usize, program: &mut ir::Program) {
        let ast = self.files[root].ast.clone();
        for item in &ast.items {
            if let ItemKind::Simulation { name, stmts } = &item.kind {
                if let Some(s) = self.simulation(root, item, name, stmts, &program.missions) {
                    program.simulations.push(s);
                }
            }
        }
        for item in &ast.items {
            match &item.kind {
                ItemKind::Campaign { name, stmts } => {
                    if let Some(c) = self.campaign(root, item, name, stmts, program) {
                        program.campaigns.push(c);
                    }
                }
                ItemKind::Sweep { name, stmts } => {
                    if let Some(s) = self.sweep(root, item, name, stmts, program) {
                        program.sweeps.push(s);
                    }
                }
                _ => {}
            }
        }
    }

    // -----------------------------------------------------------------------------------------
    // References

    /// The root-file item `name` of kind `want` whose checked form is in `checked` (by name).
    fn reference<'p, T>(
        &mut self,
        root: usize,
        name: &ast::Ident,
        want: ItemTag,
        checked: &'p [T],
        name_of: impl Fn(&T) -> &str,
    ) -> Found<&'p T> {
        let word = want.word();
        match self.lookup_item(root, &name.name) {
            Some(id) if self.items[id].kind == want => {
                if let Some(t) = checked.iter().find(|t| name_of(t) == name.name) {
                    return Found::Yes(t);
                }
                if self.items[id].file == root {
                    // Its own check failed (reported there).
                    return Found::Silent;
                }
                let d = Diagnostic::error(
                    "E0220",
                    format!("`{}` is {word} of an imported file", name.name),
                    name.span,
                )
                .with_label("not a mission of this file")
                .with_secondary(self.items[id].span, "defined here")
                .with_note("only the root file's missions and simulations are checked and run")
                .with_help("move the item into this file");
                self.err(d);
                Found::Silent
            }
            other => {
                let mut d = Diagnostic::error(
                    "E0220",
                    format!("no {} `{}`", &word[2..], name.name),
                    name.span,
                )
                .with_label(format!("not {word}"));
                if let Some(id) = other {
                    d = d.with_secondary(
                        self.items[id].span,
                        format!("`{}` is {}", name.name, self.items[id].kind.word()),
                    );
                } else if let Some(s) = self.suggest_in(root, &name.name, |k| k == want, []) {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.err(d);
                Found::Silent
            }
        }
    }

    fn missing(&mut self, what: &str, item: &ast::Ident, example: &str) {
        let d = Diagnostic::error(
            "E0220",
            format!("`{}` names no {what}", item.name),
            item.span,
        )
        .with_label(format!("no `{what} NAME` line"))
        .with_help(format!("add e.g. `{example}`"));
        self.err(d);
    }

    fn unknown_loop_key(&mut self, what: &str, key: &ast::Ident, known: &[&str]) {
        let mut d = Diagnostic::error("E0221", format!("unknown {what} `{}`", key.name), key.span)
            .with_label("not a known key")
            .with_note(format!("known: {}", known.join(", ")));
        if let Some(s) = suggest(&key.name, known.iter().copied()) {
            d = d.with_help(format!("did you mean `{s}`?"));
        }
        self.err(d);
    }

    /// E0221 for a key given twice; true when `name` is new.
    fn once(&mut self, seen: &mut Vec<(String, Span)>, name: &ast::Ident) -> bool {
        if let Some((_, first)) = seen.iter().find(|(n, _)| *n == name.name) {
            let d = Diagnostic::error(
                "E0221",
                format!("`{}` is given twice", name.name),
                name.span,
            )
            .with_label("given again here")
            .with_secondary(*first, "first given here");
            self.err(d);
            return false;
        }
        seen.push((name.name.clone(), name.span));
        true
    }

    // -----------------------------------------------------------------------------------------
    // Values

    /// A constant of dimension `dim` (a bare number is taken as SI when `bare_ok`).
    fn quantity(
        &mut self,
        cx: &Cx,
        e: &ast::Expr,
        dim: Dim,
        bare_ok: bool,
        what: &str,
    ) -> Option<Tensor> {
        let (t, v) = self.const_value(cx, e)?;
        if self.dims_on && v.dim != dim && !self.is_bare_zero(&v) && !(bare_ok && v.bare) {
            let d = if v.bare {
                Diagnostic::error(
                    "E0302",
                    format!("bare number where `{dim}` is needed ({what})"),
                    e.span,
                )
                .with_label("this number has no unit")
            } else {
                Diagnostic::error(
                    "E0301",
                    format!(
                        "mismatched dimensions: {what} is `{dim}`, found `{}`",
                        v.dim
                    ),
                    e.span,
                )
                .with_label(format!("this is `{}`", v.dim))
            };
            self.err(d);
            return None;
        }
        Some(t)
    }

    /// A scalar constant of dimension `dim`.
    fn scalar(
        &mut self,
        cx: &Cx,
        e: &ast::Expr,
        dim: Dim,
        bare_ok: bool,
        what: &str,
    ) -> Option<f64> {
        let t = self.quantity(cx, e, dim, bare_ok, what)?;
        if t.shape != Shape::Scalar {
            let d = Diagnostic::error(
                "E0308",
                format!(
                    "{what} must be a scalar, found {}",
                    super::shape_name(t.shape)
                ),
                e.span,
            )
            .with_label("not a scalar");
            self.err(d);
            return None;
        }
        Some(t.data[0])
    }

    /// E0317: a setting outside its domain.
    fn out_of_domain(&mut self, span: Span, message: String, label: &str) {
        let d = Diagnostic::error("E0317", message, span).with_label(label.to_string());
        self.err(d);
    }

    /// A distribution parameter: relative when written as a `%` literal (or its negation),
    /// else a constant of dimension `dim`.
    fn dist_param(&mut self, cx: &Cx, e: &ast::Expr, dim: Dim, what: &str) -> Option<Quantity> {
        if let Some(f) = percent_literal(e) {
            return Some(Quantity::Relative(vec![f]));
        }
        let t = self.quantity(cx, e, dim, dim == Dim::NONE, what)?;
        Some(Quantity::Absolute(t.data))
    }

    /// `normal(a, b)` / `uniform(a, b)` as a [`DistSpec`], its parameters of dimension `dim`.
    fn dist_spec(&mut self, cx: &Cx, dist: &ast::Distribution, dim: Dim) -> Option<DistSpec> {
        let kind = dist.name.name.as_str();
        if !matches!(kind, "normal" | "uniform") {
            let mut d = Diagnostic::error(
                "E0316",
                format!("unknown distribution `{kind}`"),
                dist.name.span,
            )
            .with_label("not a distribution")
            .with_note("distributions: normal(mean, sd), uniform(a, b)");
            if let Some(s) = suggest(kind, ["normal", "uniform"]) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            self.err(d);
            return None;
        }
        if dist.args.len() != 2 || dist.args.iter().any(|a| a.name.is_some()) {
            let d = Diagnostic::error(
                "E0316",
                format!("`{kind}` takes two arguments, found {}", dist.args.len()),
                dist.span,
            )
            .with_label(if kind == "normal" {
                "write normal(mean, sd)"
            } else {
                "write uniform(a, b)"
            });
            self.err(d);
            return None;
        }
        let (n0, n1) = if kind == "normal" {
            ("the mean", "the standard deviation")
        } else {
            ("the lower bound", "the upper bound")
        };
        let a = self.dist_param(cx, &dist.args[0].value, dim, n0);
        let b = self.dist_param(cx, &dist.args[1].value, dim, n1);
        let (a, b) = (a?, b?);
        let spec = if kind == "normal" {
            DistSpec::normal(a, b)
        } else {
            DistSpec::uniform(a, b)
        };
        match spec.validate() {
            Ok(()) => Some(spec),
            Err(e) => {
                self.bad_distribution(dist, &e);
                None
            }
        }
    }

    fn bad_distribution(&mut self, dist: &ast::Distribution, e: &runtime::campaign::DistError) {
        use runtime::campaign::DistError as E;
        let at = |i: usize| dist.args.get(i).map_or(dist.span, |a| a.value.span);
        let (span, label) = match e {
            E::NegativeSd { .. } => (at(1), "σ must be ≥ 0"),
            E::ReversedBounds { .. } => (dist.span, "a must be ≤ b"),
            E::NonFinite { param, .. } | E::Empty { param } | E::Dimension { param, .. } => (
                match param {
                    runtime::campaign::Param::Mean | runtime::campaign::Param::Low => at(0),
                    _ => at(1),
                },
                "this parameter",
            ),
        };
        let d = Diagnostic::error("E0316", format!("`{}`: {e}", dist.name.name), span)
            .with_label(label);
        self.err(d);
    }

    // -----------------------------------------------------------------------------------------
    // simulation

    fn simulation(
        &mut self,
        root: usize,
        item: &ast::Item,
        name: &ast::Ident,
        stmts: &[ast::SimulationStmt],
        missions: &[ir::Mission],
    ) -> Option<ir::Simulation> {
        let before = self.error_count();
        self.dims_on = !self.files[root].nondim;
        self.mute = 0;
        let cx = Cx::constant(root);
        let mut mission: Option<Found<&ir::Mission>> = None;
        let mut mission_at: Option<Span> = None;
        for st in stmts {
            if let ast::SimulationStmtKind::Mission { name: m } = &st.kind {
                if let Some(first) = mission_at {
                    self.duplicate("mission", st.span, first);
                    continue;
                }
                mission_at = Some(st.span);
                mission = Some(self.reference(root, m, ItemTag::Mission, missions, |m| &m.name));
            }
        }
        let mission = match mission {
            None => {
                self.missing("mission", name, "mission Fig7");
                None
            }
            Some(Found::Yes(m)) => Some(m),
            Some(Found::Silent) => None,
        };
        let mut step = 0.01;
        let mut step_span = name.span;
        let mut end = None;
        let mut control = ir::Control {
            rate: 20.0,
            gains: ir::Gains::Stable,
            anti_windup: true,
            span: name.span,
        };
        let mut replan = None;
        let mut errors_out = Vec::new();
        let mut record = Vec::new();
        let mut truth = None;
        let mut seen: Vec<(String, Span)> = Vec::new();
        let mut blocks: Vec<(String, Span)> = Vec::new();
        for st in stmts {
            use ast::SimulationStmtKind as K;
            let block = |word: &str, span: Span| ast::Ident {
                name: word.to_string(),
                span,
            };
            match &st.kind {
                K::Mission { .. } => {}
                K::Setting { name: key, value } => {
                    if !SIMULATION_SETTINGS.contains(&key.name.as_str()) {
                        self.unknown_loop_key("simulation setting", key, &SIMULATION_SETTINGS);
                        continue;
                    }
                    if !self.once(&mut seen, key) {
                        continue;
                    }
                    let Some(v) = self.scalar(&cx, value, TIME, false, &key.name) else {
                        continue;
                    };
                    if !(v.is_finite() && v > 0.0) {
                        self.out_of_domain(
                            value.span,
                            format!("`{}` must be a positive time, not {v} s", key.name),
                            "not a positive time",
                        );
                        continue;
                    }
                    if key.name == "step" {
                        step = v;
                        step_span = value.span;
                    } else {
                        end = Some(v);
                    }
                }
                K::Truth { model, args } => {
                    if !self.once(&mut blocks, &block("truth", st.span)) {
                        continue;
                    }
                    if let Some(m) = mission {
                        truth = self.truth(root, m, model, args, st.span).map(Box::new);
                    }
                }
                K::Control { law, fields } => {
                    if !self.once(&mut blocks, &block("control", st.span)) {
                        continue;
                    }
                    if law.name != "pid" {
                        self.unknown_loop_key("tracking law", law, &["pid"]);
                        continue;
                    }
                    control = self.pid(&cx, fields, st.span);
                }
                K::Replan { fields } => {
                    if !self.once(&mut blocks, &block("replan", st.span)) {
                        continue;
                    }
                    let mut every = None;
                    let mut seen_r = Vec::new();
                    for f in fields {
                        if f.name.name != "every" {
                            self.unknown_loop_key("replan key", &f.name, &["every"]);
                            continue;
                        }
                        if !self.once(&mut seen_r, &f.name) {
                            continue;
                        }
                        if let Some(v) = self.scalar(&cx, &f.value, TIME, false, "every") {
                            if v.is_finite() && v > 0.0 {
                                every = Some(v);
                            } else {
                                self.out_of_domain(
                                    f.value.span,
                                    format!("`every` must be a positive time, not {v} s"),
                                    "not a positive time",
                                );
                            }
                        }
                    }
                    if fields.is_empty() {
                        let d = Diagnostic::error("E0221", "`replan` needs `every`", st.span)
                            .with_label("no period")
                            .with_help("write `replan { every = 5 s }`");
                        self.err(d);
                    }
                    replan = every;
                }
                K::Errors { draws } => {
                    for draw in draws {
                        if let Some(spec) = self.error_draw(&cx, draw) {
                            errors_out.push(spec);
                        }
                    }
                }
                K::Record { entries } => {
                    let mut seen_e = Vec::new();
                    for e in entries {
                        if !self.once(&mut seen_e, &e.name) {
                            continue;
                        }
                        if let Some(v) = self.record_entry(e) {
                            record.push(v);
                        }
                    }
                }
            }
        }
        // The controller may not update more often than the truth is integrated.
        let truth_rate = 1.0 / step;
        if control.rate > truth_rate * (1.0 + 1e-9) {
            let d = Diagnostic::error(
                "E0317",
                format!(
                    "the controller rate {} Hz is above the truth rate {} Hz (1 / step)",
                    control.rate, truth_rate
                ),
                control.span,
            )
            .with_label("faster than the truth")
            .with_secondary(step_span, format!("step = {} s", step))
            .with_help("lower the rate, or make the truth step smaller");
            self.err(d);
        }
        if self.error_count() > before {
            return None;
        }
        let mission = mission?;
        Some(ir::Simulation {
            name: name.name.clone(),
            doc: item.doc.clone(),
            span: item.span,
            mission: mission.name.clone(),
            truth,
            step,
            end,
            control,
            replan,
            errors: errors_out,
            record,
        })
    }

    /// `truth MODEL(params)`: the model bound like a mission's model line, as a mission of its
    /// own in the flown mission's frame.
    fn truth(
        &mut self,
        root: usize,
        mission: &ir::Mission,
        model: &ast::Ident,
        args: &[ast::Arg],
        line: Span,
    ) -> Option<ir::Mission> {
        let it = match self.lookup_item(root, &model.name) {
            Some(it) if self.items[it].kind == ItemTag::Model => it,
            other => {
                let mut d = Diagnostic::error(
                    "E0208",
                    format!("unknown model `{}`", model.name),
                    model.span,
                )
                .with_label("not a model");
                if let Some(it) = other {
                    d = d.with_secondary(
                        self.items[it].span,
                        format!("`{}` is {}", model.name, self.items[it].kind.word()),
                    );
                } else if let Some(s) =
                    self.suggest_in(root, &model.name, |k| k == ItemTag::Model, [])
                {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.err(d);
                return None;
            }
        };
        let saved = std::mem::take(&mut self.arena);
        let cx = Cx {
            file: root,
            locals: Vec::new(),
            up: Some(mission.up),
            poison: Vec::new(),
        };
        let mut instance = None;
        if let Some(bound) = self.bind_model(&cx, it, args, line) {
            if self.model_ok(it) {
                self.mute += 1;
                instance = self.instantiate(it, bound);
                self.mute -= 1;
            }
        }
        let arena = std::mem::replace(&mut self.arena, saved);
        let instance = instance?;
        let mut truth = mission.clone();
        truth.exprs = arena;
        truth.model = instance.model;
        truth.inputs.clear();
        truth.constraints.clear();
        truth.objectives.clear();
        truth.guess.clear();
        truth.span = line;
        Some(truth)
    }

    fn pid(&mut self, cx: &Cx, fields: &[ast::Field], span: Span) -> ir::Control {
        let mut control = ir::Control {
            rate: 20.0,
            gains: ir::Gains::Stable,
            anti_windup: true,
            span,
        };
        let mut seen = Vec::new();
        let mut preset = None;
        let mut k: [Option<[f64; 3]>; 3] = [None; 3];
        for f in fields {
            let key = f.name.name.as_str();
            if !PID_KEYS.contains(&key) {
                self.unknown_loop_key("pid key", &f.name, &PID_KEYS);
                continue;
            }
            if !self.once(&mut seen, &f.name) {
                continue;
            }
            match key {
                "rate" => {
                    if let Some(v) = self.scalar(cx, &f.value, RATE, false, "rate") {
                        if v.is_finite() && v > 0.0 {
                            control.rate = v;
                            control.span = f.span;
                        } else {
                            self.out_of_domain(
                                f.value.span,
                                format!("the controller rate must be positive, not {v} Hz"),
                                "not a positive rate",
                            );
                        }
                    }
                }
                "preset" => match &f.value.kind {
                    ExprKind::Name(n) if n.name == "stable" || n.name == "thesis" => {
                        preset = Some(n.name == "thesis");
                    }
                    _ => {
                        let d = Diagnostic::error(
                            "E0221",
                            "unknown pid preset",
                            f.value.span,
                        )
                        .with_label("expected `stable` or `thesis`")
                        .with_note(
                            "`stable`: poles placed on the sampled loop (the default); `thesis`: \
                             Mazouz 2019's gains as printed, unstable with the integral",
                        );
                        self.err(d);
                    }
                },
                "anti_windup" => {
                    if let Some(v) = self.scalar(cx, &f.value, Dim::NONE, true, "anti_windup") {
                        control.anti_windup = v != 0.0;
                    }
                }
                _ => {
                    let (i, dim) = match key {
                        "kp" => (
                            0,
                            Dim {
                                length: 0,
                                mass: 0,
                                time: -2,
                            },
                        ),
                        "ki" => (
                            1,
                            Dim {
                                length: 0,
                                mass: 0,
                                time: -3,
                            },
                        ),
                        _ => (2, RATE),
                    };
                    if let Some(t) = self.quantity(cx, &f.value, dim, true, key) {
                        match t.shape {
                            Shape::Scalar => k[i] = Some([t.data[0]; 3]),
                            Shape::Vector(3) => k[i] = Some([t.data[0], t.data[1], t.data[2]]),
                            s => {
                                let d = Diagnostic::error(
                                    "E0308",
                                    format!(
                                        "`{key}` must be a scalar or a vec3 (per axis), found {}",
                                        super::shape_name(s)
                                    ),
                                    f.value.span,
                                )
                                .with_label("not a gain");
                                self.err(d);
                            }
                        }
                    }
                }
            }
        }
        let base = match preset {
            Some(true) => Some(sim::PidGains::thesis()),
            Some(false) => sim::PidGains::stable(control.rate).ok(),
            None => None,
        };
        control.gains = match (k, base) {
            ([None, None, None], Some(g)) if preset == Some(true) => {
                let _ = g;
                ir::Gains::Thesis
            }
            ([None, None, None], _) => ir::Gains::Stable,
            (k, base) => {
                // Explicit gains, the others from the preset (the stable one by default).
                let base = base.or_else(|| sim::PidGains::stable(control.rate).ok());
                let (bp, bi, bd) = base.map_or(([0.0; 3], [0.0; 3], [0.0; 3]), |g| {
                    (
                        [g.kp.x, g.kp.y, g.kp.z],
                        [g.ki.x, g.ki.y, g.ki.z],
                        [g.kd.x, g.kd.y, g.kd.z],
                    )
                });
                ir::Gains::Explicit {
                    kp: k[0].unwrap_or(bp),
                    ki: k[1].unwrap_or(bi),
                    kd: k[2].unwrap_or(bd),
                }
            }
        };
        control
    }

    /// One line of `errors { … }`.
    fn error_draw(&mut self, cx: &Cx, draw: &ast::Draw) -> Option<ErrorSpec> {
        let name = dotted(&draw.target);
        let Some(target) = ErrorTarget::from_name(&name) else {
            let known: Vec<&str> = ErrorTarget::ALL.iter().map(|t| t.name()).collect();
            let mut d = Diagnostic::error(
                "E0221",
                format!("unknown error target `{name}`"),
                draw.target.span,
            )
            .with_label("not something the simulator perturbs")
            .with_note(format!("targets: {}", known.join(", ")));
            if let Some(s) = suggest(&name, known.iter().copied()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            self.err(d);
            return None;
        };
        let occurrence = match &draw.per {
            None => Occurrence::PerRun,
            Some(p) if p.name == "step" => Occurrence::PerStep,
            Some(p) => {
                let d = Diagnostic::error("E0221", format!("`per {}`", p.name), p.span)
                    .with_label("expected `per step`")
                    .with_note(
                        "a draw is made once per run, or `per step` at every controller update",
                    );
                self.err(d);
                return None;
            }
        };
        let dim = match target {
            ErrorTarget::ThrustScale | ErrorTarget::ThrustPointing => Dim::NONE,
            ErrorTarget::ThrustNoise => Dim {
                length: 1,
                mass: 1,
                time: -2,
            },
            ErrorTarget::NavPosition => Dim {
                length: 1,
                mass: 0,
                time: 0,
            },
            ErrorTarget::NavVelocity => Dim {
                length: 1,
                mass: 0,
                time: -1,
            },
            ErrorTarget::NavMass => Dim {
                length: 0,
                mass: 1,
                time: 0,
            },
        };
        let spec = self.dist_spec(cx, &draw.dist, dim)?;
        if spec_is_relative(&spec) {
            let d = Diagnostic::error(
                "E0316",
                format!("`{name}`: an error is absolute, `%` has no nominal here"),
                draw.dist.span,
            )
            .with_label("relative to nothing")
            .with_help("write the error in its unit (`thrust_scale` is a plain factor: `normal(1.05, 0.01)`)");
            self.err(d);
            return None;
        }
        let n = target.dimension();
        let resolved = match spec.resolve(&vec![0.0; n]) {
            Ok(r) => r,
            Err(e) => {
                let d = Diagnostic::error("E0316", format!("`{name}`: {e}"), draw.dist.span)
                    .with_label(format!("`{name}` has {n} component(s)"));
                self.err(d);
                return None;
            }
        };
        let means = resolved.mean();
        let sds = resolved.sd();
        let components: Vec<sim::Distribution> = match &spec {
            DistSpec::Normal { .. } => (0..n)
                .map(|i| sim::Distribution::Normal {
                    mean: means[i],
                    sd: sds[i],
                })
                .collect(),
            DistSpec::Uniform { low, high } => {
                let at = |q: &Quantity, i: usize| match q {
                    Quantity::Absolute(v) | Quantity::Relative(v) => {
                        if v.len() == 1 {
                            v[0]
                        } else {
                            v[i]
                        }
                    }
                };
                (0..n)
                    .map(|i| sim::Distribution::Uniform {
                        low: at(low, i),
                        high: at(high, i),
                    })
                    .collect()
            }
        };
        let spec = ErrorSpec::new(target, components, occurrence);
        match sim::ErrorModel::new(vec![spec.clone()]) {
            Ok(_) => Some(spec),
            Err(e) => {
                let d = Diagnostic::error("E0316", format!("`{name}`: {e}"), draw.span)
                    .with_label("cannot be drawn");
                self.err(d);
                None
            }
        }
    }

    fn record_entry(&mut self, e: &ast::RecordEntry) -> Option<ir::RecordValue> {
        let known: Vec<&str> = ir::Recorded::ALL.iter().map(|(n, _)| *n).collect();
        let quantity = match &e.value {
            None => ir::Recorded::ALL
                .iter()
                .find(|(n, _)| *n == e.name.name)
                .map(|(_, q)| *q),
            // `landing_error = norm(horizontal(final(r)))`: the expressions the closed loop
            // computes itself, recognised as written.
            Some(v) => recorded_expression(v),
        };
        match quantity {
            Some(q) => Some(ir::RecordValue {
                name: e.name.name.clone(),
                quantity: q,
                span: e.span,
            }),
            None => {
                let (span, what) = match &e.value {
                    None => (
                        e.name.span,
                        format!("unknown recorded value `{}`", e.name.name),
                    ),
                    Some(v) => (
                        v.span,
                        format!(
                            "`{}` = an expression the closed loop does not compute",
                            e.name.name
                        ),
                    ),
                };
                let mut d = Diagnostic::error("E0221", what, span)
                    .with_label("not a recorded value")
                    .with_note(format!(
                        "recorded values: {}; and `norm(horizontal(final(r)))`, `norm(final(v))`",
                        known.join(", ")
                    ));
                if e.value.is_none() {
                    if let Some(s) = suggest(&e.name.name, known.iter().copied()) {
                        d = d.with_help(format!("did you mean `{s}`?"));
                    }
                }
                self.err(d);
                None
            }
        }
    }

    // -----------------------------------------------------------------------------------------
    // campaign

    /// The `mission NAME` of the root file's simulation `name`, as written.
    fn mission_of_simulation(&self, root: usize, name: &str) -> Option<String> {
        self.files[root]
            .ast
            .items
            .iter()
            .find_map(|item| match &item.kind {
                ItemKind::Simulation { name: n, stmts } if n.name == name => {
                    stmts.iter().find_map(|st| match &st.kind {
                        ast::SimulationStmtKind::Mission { name } => Some(name.name.clone()),
                        _ => None,
                    })
                }
                _ => None,
            })
    }

    fn campaign(
        &mut self,
        root: usize,
        item: &ast::Item,
        name: &ast::Ident,
        stmts: &[ast::CampaignStmt],
        program: &ir::Program,
    ) -> Option<ir::Campaign> {
        let before = self.error_count();
        self.dims_on = !self.files[root].nondim;
        self.mute = 0;
        let cx = Cx::constant(root);
        let mut simulation: Option<Found<&ir::Simulation>> = None;
        let mut sim_at = None;
        for st in stmts {
            if let ast::CampaignStmtKind::Simulation { name: s } = &st.kind {
                if let Some(first) = sim_at {
                    self.duplicate("simulation", st.span, first);
                    continue;
                }
                sim_at = Some(st.span);
                simulation =
                    Some(
                        self.reference(root, s, ItemTag::Simulation, &program.simulations, |s| {
                            &s.name
                        }),
                    );
            }
        }
        let simulation = match simulation {
            None => {
                self.missing("simulation", name, "simulation Fig7Loop");
                None
            }
            Some(Found::Yes(s)) => Some(s),
            Some(Found::Silent) => None,
        };
        // The mission flown, also when the simulation failed its own check (so that the
        // dispersions are still checked).
        let mission = match (simulation, sim_at) {
            (Some(s), _) => program.mission(&s.mission),
            (None, Some(_)) => stmts.iter().find_map(|st| match &st.kind {
                ast::CampaignStmtKind::Simulation { name: s } => self
                    .mission_of_simulation(root, &s.name)
                    .and_then(|m| program.mission(&m)),
                _ => None,
            }),
            (None, None) => None,
        };
        let mut out = ir::Campaign {
            name: name.name.clone(),
            doc: item.doc.clone(),
            span: item.span,
            simulation: simulation.map(|s| s.name.clone()).unwrap_or_default(),
            runs: 100,
            seed: 0,
            fuel_capacity: None,
            max_miss: None,
            disperse: Vec::new(),
        };
        let mut seen = Vec::new();
        let mut seen_d: Vec<(String, Span)> = Vec::new();
        for st in stmts {
            match &st.kind {
                ast::CampaignStmtKind::Simulation { .. } => {}
                ast::CampaignStmtKind::Setting { name: key, value } => {
                    if !CAMPAIGN_SETTINGS.contains(&key.name.as_str()) {
                        self.unknown_loop_key("campaign setting", key, &CAMPAIGN_SETTINGS);
                        continue;
                    }
                    if !self.once(&mut seen, key) {
                        continue;
                    }
                    match key.name.as_str() {
                        "runs" | "seed" => {
                            let Some(v) = self.scalar(&cx, value, Dim::NONE, true, &key.name)
                            else {
                                continue;
                            };
                            let ok = v.fract() == 0.0
                                && v >= if key.name == "runs" { 1.0 } else { 0.0 }
                                && v <= 9.007_199_254_740_992e15;
                            if !ok {
                                self.out_of_domain(
                                    value.span,
                                    format!(
                                        "`{}` must be a whole number{}, not {v}",
                                        key.name,
                                        if key.name == "runs" {
                                            " ≥ 1"
                                        } else {
                                            " ≥ 0"
                                        }
                                    ),
                                    "not a count",
                                );
                                continue;
                            }
                            if key.name == "runs" {
                                out.runs = v as u64;
                            } else {
                                out.seed = v as u64;
                            }
                        }
                        "fuel_capacity" => {
                            let kg = Dim {
                                length: 0,
                                mass: 1,
                                time: 0,
                            };
                            out.fuel_capacity = self.scalar(&cx, value, kg, false, "fuel_capacity");
                        }
                        _ => {
                            let m = Dim {
                                length: 1,
                                mass: 0,
                                time: 0,
                            };
                            out.max_miss = self.scalar(&cx, value, m, false, "max_miss");
                        }
                    }
                }
                ast::CampaignStmtKind::Disperse { draws } => {
                    for draw in draws {
                        let target_name = dotted(&draw.target);
                        let id = ast::Ident {
                            name: target_name.clone(),
                            span: draw.target.span,
                        };
                        if !self.once(&mut seen_d, &id) {
                            continue;
                        }
                        if let Some(p) = &draw.per {
                            let d = Diagnostic::error(
                                "E0221",
                                "a dispersion is drawn once per run",
                                p.span,
                            )
                            .with_label("no `per` here")
                            .with_help("per-step noise belongs in the simulation's `errors { … }`");
                            self.err(d);
                            continue;
                        }
                        let Some(m) = mission else { continue };
                        if let Some(d) = self.dispersed(root, m, draw) {
                            out.disperse.push(d);
                        }
                    }
                }
            }
        }
        if self.error_count() > before {
            return None;
        }
        simulation?;
        Some(out)
    }

    /// The input or record field `target` names, its nominal value and dimension.
    fn target(
        &mut self,
        root: usize,
        mission: &ir::Mission,
        target: &ast::DottedName,
    ) -> Option<(ir::DisperseTarget, Tensor, Dim)> {
        let name = dotted(target);
        match target.segments.as_slice() {
            [one] => {
                if let Some(i) = mission.inputs.iter().position(|i| i.name == one.name) {
                    let input = &mission.inputs[i];
                    return Some((ir::DisperseTarget::Input(i), input.value.clone(), input.dim));
                }
            }
            [record, field] => {
                if let Some(id) = self.lookup_item(root, &record.name) {
                    if matches!(self.items[id].kind, ItemTag::Record(_)) {
                        if let Some(fields) = self.record_item(id) {
                            if let Some((_, Some(v))) =
                                fields.iter().find(|(n, _)| *n == field.name)
                            {
                                return Some((
                                    ir::DisperseTarget::Field {
                                        record: record.name.clone(),
                                        field: field.name.clone(),
                                    },
                                    v.value.clone(),
                                    v.dim,
                                ));
                            }
                            if fields.iter().any(|(n, _)| *n == field.name) {
                                return None; // the field failed its own check
                            }
                        } else {
                            return None;
                        }
                    }
                }
            }
            _ => {}
        }
        let inputs: Vec<&str> = mission.inputs.iter().map(|i| i.name.as_str()).collect();
        let mut d = Diagnostic::error(
            "E0220",
            format!(
                "`{name}` is no input of mission `{}` and no field of a body or vehicle",
                mission.name
            ),
            target.span,
        )
        .with_label("not an input or a field")
        .with_note(format!(
            "inputs of `{}`: {}; a field is written `Vehicle.field`",
            mission.name,
            if inputs.is_empty() {
                "none".to_string()
            } else {
                inputs.join(", ")
            }
        ));
        if target.segments.len() == 1 {
            if let Some(s) = suggest(&name, inputs.iter().copied()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
        }
        self.err(d);
        None
    }

    fn dispersed(
        &mut self,
        root: usize,
        mission: &ir::Mission,
        draw: &ast::Draw,
    ) -> Option<ir::Dispersed> {
        let (target, nominal, dim) = self.target(root, mission, &draw.target)?;
        // Inside the arguments, the mission's inputs are their nominal values.
        let mut cx = Cx::constant(root);
        for input in &mission.inputs {
            let v = self.konst(input.value.clone(), input.dim, false);
            cx.locals.push((input.name.clone(), v));
        }
        let spec = self.dist_spec(&cx, &draw.dist, dim)?;
        match spec.resolve(&nominal.data) {
            Ok(distribution) => Some(ir::Dispersed {
                name: dotted(&draw.target),
                target,
                distribution,
                nominal: nominal.data,
                span: draw.span,
            }),
            Err(e) => {
                self.bad_distribution(&draw.dist, &e);
                None
            }
        }
    }

    // -----------------------------------------------------------------------------------------
    // sweep

    fn sweep(
        &mut self,
        root: usize,
        item: &ast::Item,
        name: &ast::Ident,
        stmts: &[ast::SweepStmt],
        program: &ir::Program,
    ) -> Option<ir::Sweep> {
        let before = self.error_count();
        self.dims_on = !self.files[root].nondim;
        self.mute = 0;
        let mut subject: Option<(ir::SweepSubject, Option<&ir::Mission>)> = None;
        let mut subject_at = None;
        let mut silent = false;
        for st in stmts {
            let found = match &st.kind {
                ast::SweepStmtKind::Mission { name: m } => {
                    match self.reference(root, m, ItemTag::Mission, &program.missions, |m| &m.name)
                    {
                        Found::Yes(m) => Some((ir::SweepSubject::Mission(m.name.clone()), Some(m))),
                        Found::Silent => None,
                    }
                }
                ast::SweepStmtKind::Simulation { name: s } => {
                    match self.reference(root, s, ItemTag::Simulation, &program.simulations, |s| {
                        &s.name
                    }) {
                        Found::Yes(s) => Some((
                            ir::SweepSubject::Simulation(s.name.clone()),
                            program.mission(&s.mission),
                        )),
                        Found::Silent => None,
                    }
                }
                _ => continue,
            };
            if let Some(first) = subject_at {
                self.duplicate("mission or simulation", st.span, first);
                continue;
            }
            subject_at = Some(st.span);
            match found {
                Some(f) => subject = Some(f),
                None => silent = true,
            }
        }
        if subject_at.is_none() {
            self.missing("mission or simulation", name, "mission Fig7");
        }
        let mut vary = Vec::new();
        let mut seen: Vec<(String, Span)> = Vec::new();
        for st in stmts {
            match &st.kind {
                ast::SweepStmtKind::Setting { name: key, .. } => {
                    self.unknown_loop_key("sweep setting", key, &[]);
                }
                ast::SweepStmtKind::Vary { targets, values } => {
                    let (Some(first), Some(last)) = (targets.first(), targets.last()) else {
                        continue;
                    };
                    // A target twice in one line is a typo; the same set of targets twice in
                    // one sweep too (`r0` alone and `r0, v0` are different parameters).
                    let mut own = Vec::new();
                    if !targets.iter().all(|t| {
                        self.once(
                            &mut own,
                            &ast::Ident {
                                name: dotted(t),
                                span: t.span,
                            },
                        )
                    }) {
                        continue;
                    }
                    // In any order: `v0, r0` is the parameter `r0, v0` again.
                    let mut key: Vec<String> = targets.iter().map(dotted).collect();
                    key.sort();
                    let id = ast::Ident {
                        name: key.join(" & "),
                        span: first.span.to(last.span),
                    };
                    if !self.once(&mut seen, &id) {
                        continue;
                    }
                    let Some((_, Some(mission))) = &subject else {
                        continue;
                    };
                    if let Some(v) = self.vary(root, mission, targets, values, st.span) {
                        vary.push(v);
                    }
                }
                _ => {}
            }
        }
        if self.error_count() > before || silent {
            return None;
        }
        let (subject, _) = subject?;
        Some(ir::Sweep {
            name: name.name.clone(),
            doc: item.doc.clone(),
            span: item.span,
            subject,
            vary,
        })
    }

    fn vary(
        &mut self,
        root: usize,
        mission: &ir::Mission,
        targets: &[ast::DottedName],
        values: &ast::Expr,
        span: Span,
    ) -> Option<ir::Vary> {
        let mut resolved = Vec::new();
        for target in targets {
            let found = self.target(root, mission, target);
            resolved.push((target, found));
        }
        let resolved: Vec<(&ast::DottedName, (ir::DisperseTarget, Tensor, Dim))> = resolved
            .into_iter()
            .map(|(t, f)| f.map(|f| (t, f)))
            .collect::<Option<_>>()?;
        // `[-20 %, 10 %]`, `[-20, 10] %` or a list of values; one case each.
        let (items, all_percent): (Vec<&ast::Expr>, bool) = match &values.kind {
            ExprKind::Vector { elems, unit } => (
                elems.iter().collect(),
                unit.as_ref().is_some_and(units::is_percent),
            ),
            _ => (vec![values], false),
        };
        let cx = Cx::constant(root);
        let mut cases: Vec<Vec<Vec<f64>>> = vec![Vec::new(); resolved.len()];
        let mut relative = Vec::new();
        for e in items {
            let fraction = if all_percent {
                bare_number(e).map(|x| x * 0.01)
            } else {
                percent_literal(e)
            };
            if let Some(f) = fraction {
                // Relative to each target's own nominal.
                for (c, (_, (_, nominal, _))) in cases.iter_mut().zip(&resolved) {
                    c.push(nominal.data.iter().map(|x| x + f * x.abs()).collect());
                }
                relative.push(Some(f));
                continue;
            }
            // An absolute value is one value for every target: they must share a unit.
            let (first, (_, _, dim)) = &resolved[0];
            if let Some((other, (_, _, other_dim))) =
                resolved.iter().find(|(_, (_, _, d))| d != dim)
            {
                let d = Diagnostic::error(
                    "E0223",
                    format!(
                        "an absolute value cannot vary `{}` ({}) and `{}` ({}) together",
                        dotted(first),
                        dim,
                        dotted(other),
                        other_dim
                    ),
                    e.span,
                )
                .with_label("one value for targets of different units")
                .with_secondary(first.span, format!("in {dim}"))
                .with_secondary(other.span, format!("in {other_dim}"))
                .with_help("write the cases relative to each target's nominal, e.g. `10 %`");
                self.err(d);
                return None;
            }
            let v = self.quantity(&cx, e, *dim, false, "a swept value")?;
            for (c, (target, (_, nominal, _))) in cases.iter_mut().zip(&resolved) {
                if v.shape != nominal.shape {
                    let d = Diagnostic::error(
                        "E0308",
                        format!(
                            "a value of `{}` must be {}, found {}",
                            dotted(target),
                            super::shape_name(nominal.shape),
                            super::shape_name(v.shape)
                        ),
                        e.span,
                    )
                    .with_label("wrong shape")
                    .with_help("or write it relative to the nominal, e.g. `10 %`");
                    self.err(d);
                    return None;
                }
                c.push(v.data.clone());
            }
            relative.push(None);
        }
        Some(ir::Vary {
            name: vary_name(targets),
            targets: resolved
                .into_iter()
                .zip(cases)
                .map(|((target, (t, nominal, _)), cases)| ir::VaryTarget {
                    name: dotted(target),
                    target: t,
                    nominal: nominal.data,
                    cases,
                })
                .collect(),
            relative,
            span,
        })
    }
}

/// The parameter a `vary` line names: its targets as written, joined by ` & ` (`r0 & v0`).
fn vary_name(targets: &[ast::DottedName]) -> String {
    targets.iter().map(dotted).collect::<Vec<_>>().join(" & ")
}

/// `r0`, `nav.r`, `MSL.thrust_min` as written.
fn dotted(d: &ast::DottedName) -> String {
    d.segments
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join(".")
}

/// `5 %` → 0.05, `-5 %` → −0.05; `None` for anything else.
fn percent_literal(e: &ast::Expr) -> Option<f64> {
    match &e.kind {
        ExprKind::Number {
            value,
            unit: Some(u),
            ..
        } if units::is_percent(u) => Some(value * 0.01),
        ExprKind::Neg(inner) => percent_literal(inner).map(|f| -f),
        _ => None,
    }
}

/// `5` → 5, `-5` → −5 (a number without a unit).
fn bare_number(e: &ast::Expr) -> Option<f64> {
    match &e.kind {
        ExprKind::Number {
            value, unit: None, ..
        } => Some(*value),
        ExprKind::Neg(inner) => bare_number(inner).map(|x| -x),
        _ => None,
    }
}

fn spec_is_relative(spec: &DistSpec) -> bool {
    let rel = |q: &Quantity| matches!(q, Quantity::Relative(_));
    match spec {
        DistSpec::Normal { mean, sd } => rel(mean) || rel(sd),
        DistSpec::Uniform { low, high } => rel(low) || rel(high),
    }
}

/// The record expressions the closed loop computes, as written: `norm(horizontal(final(r)))`
/// (the landing error) and `norm(final(v))` (the touchdown speed), with `r` and `v` the
/// position and velocity of the prelude's models.
fn recorded_expression(e: &ast::Expr) -> Option<ir::Recorded> {
    fn call<'e>(e: &'e ast::Expr, f: &str) -> Option<&'e ast::Expr> {
        match &e.kind {
            ExprKind::Call { func, args }
                if func.name == f && args.len() == 1 && args[0].name.is_none() =>
            {
                Some(&args[0].value)
            }
            ExprKind::Paren(inner) => call(inner, f),
            _ => None,
        }
    }
    let is = |e: &ast::Expr, n: &str| matches!(&e.kind, ExprKind::Name(i) if i.name == n);
    let inner = call(e, "norm")?;
    if let Some(h) = call(inner, "horizontal") {
        return call(h, "final")
            .filter(|x| is(x, "r"))
            .map(|_| ir::Recorded::LandingError);
    }
    call(inner, "final")
        .filter(|x| is(x, "v"))
        .map(|_| ir::Recorded::TouchdownSpeed)
}
