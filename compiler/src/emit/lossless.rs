//! The generated side of the lossless seam: a mission's `impl LosslessMission` as Rust text.
//!
//! The compiler's side (`lower::IrMission`) reads every value from the IR: `Env::lin`/`form`
//! for the constraints' affine and conic forms, `eval` for the parameters. The code written here
//! reads the same values from straight-line functions ([`super::expr`], equal to the evaluator)
//! and builds the same forms:
//!
//! - an affine side (a [`Lin`](runtime::lossless::linear::Lin) per entry) is its generated
//!   function probed at the node variables' unit vectors (the function is affine there, so its
//!   value at zero is the constant and the differences are the coefficients); which variables
//!   enter each entry (the sparsity) is `Env::lin`'s, decided here at emit time, so that the
//!   pattern is the compiler's;
//! - a conic side repeats `Env::form`'s recursion, decided here once (which subexpression is
//!   affine, which is a norm, which factor is constant), as straight-line code that writes the
//!   form into the engine's [`FormBuf`](runtime::lossless::linear::FormBuf) part by part with
//!   the arithmetic of `Form::scale`/`plus` in the same order (each part's constant a local, the
//!   factors from generated functions), so that a fill allocates nothing;
//! - the parameters (ρ1, ρ2, m_wet, α, g), mass bounds, the final mass floor, the initial `r`,
//!   `v` and the goals' values are generated functions at the inputs, combined as
//!   `LosslessProblem::params`, `coefficient` and `final_mass_floor` combine them.
//!
//! A construct the generator does not turn into code (`integral`, `rate`, a table call) is an
//! [`Unsupported`] naming it and its span: E0701, never wrong code.

use std::collections::HashMap;
use std::fmt::Write as _;

use dsl::Span;
use runtime::lossless::linear::{NodeSel, Slot, VarRef};
use runtime::lossless::rows::{At, ItemKind, Relation, Template};
use runtime::lossless::step::{TimePoint, Window};

use super::expr::{entries, function_with, literal, ExprCodeError, Layout, Sigma};
use crate::analysis::deps::Deps;
use crate::ir::{BinaryOp, ExprId, Node, Tensor, UnaryOp};
use crate::lossless::linear::Env;
use crate::lossless::recognize::{Goal, LosslessProblem};

/// What the generator cannot write, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct Unsupported {
    pub what: String,
    pub span: Span,
}

/// A generated function of one expression: `e{id}` (or `e{id}_u` with `norm(T)` read as σ).
#[derive(Debug, Clone)]
struct Leaf {
    name: String,
    code: String,
    len: usize,
}

/// The `impl LosslessMission` of a mission, its generated functions and constants.
pub struct Generated {
    /// `const`s (layout, sparsity lists), the template, the functions and the impl.
    pub code: String,
    /// The largest number of entries a generated function writes.
    pub max_entries: usize,
}

/// Writes spans as `file:line text`.
pub type SpanText<'a> = &'a dyn Fn(Span) -> String;

struct Gen<'a> {
    lp: &'a LosslessProblem,
    layout: Layout,
    inputs: Vec<Tensor>,
    sigma: Sigma,
    leaves: Vec<Leaf>,
    leaf_index: HashMap<(ExprId, bool), usize>,
    /// Sparsity lists: (name, code), keyed by (expression, node, thrust as u).
    vars: Vec<(String, String)>,
    var_index: HashMap<(ExprId, NodeSel, bool), usize>,
    span_of: &'a dyn Fn(ExprId) -> Span,
    /// The constraint or objective being written (what an [`Unsupported`] points at when the
    /// expression is not one of their sides).
    context: Option<Span>,
}

fn sel_code(s: NodeSel) -> &'static str {
    match s {
        NodeSel::Current => "NodeSel::Current",
        NodeSel::First => "NodeSel::First",
        NodeSel::Last => "NodeSel::Last",
    }
}

fn slot_code(s: Slot) -> String {
    match s {
        Slot::R(i) => format!("Slot::R({i})"),
        Slot::V(i) => format!("Slot::V({i})"),
        Slot::Z => "Slot::Z".into(),
        Slot::U(i) => format!("Slot::U({i})"),
        Slot::Sigma => "Slot::Sigma".into(),
    }
}

fn time_point_code(t: TimePoint) -> String {
    match t {
        TimePoint::Fraction(f) => format!("TimePoint::Fraction({})", literal(f)),
        TimePoint::Seconds(s) => format!("TimePoint::Seconds({})", literal(s)),
    }
}

fn window_code(w: Window) -> String {
    format!(
        "Window {{ start: {}, end: {} }}",
        time_point_code(w.start),
        time_point_code(w.end)
    )
}

pub(super) fn at_code(a: At) -> String {
    match a {
        At::Initial => "At::Initial".into(),
        At::Final => "At::Final".into(),
        At::Path(w) => format!("At::Path({})", window_code(w)),
    }
}

impl Gen<'_> {
    fn err(&self, e: ExprCodeError) -> Unsupported {
        Unsupported {
            what: e.what,
            span: self.span(e.node),
        }
    }

    fn span(&self, e: ExprId) -> Span {
        self.context.unwrap_or_else(|| (self.span_of)(e))
    }

    /// The generated function of `e` (written once), by name.
    fn leaf(&mut self, e: ExprId, thrust_as_u: bool) -> Result<String, Unsupported> {
        if let Some(&i) = self.leaf_index.get(&(e, thrust_as_u)) {
            return Ok(self.leaves[i].name.clone());
        }
        let name = format!("e{}{}", e.0, if thrust_as_u { "_u" } else { "" });
        let doc = format!(
            "Expression {} of the mission{} ({} entries).",
            e.0,
            if thrust_as_u {
                ", with `T` read as `u = T/m` and `norm(T)` as `σ`"
            } else {
                ""
            },
            entries(&self.lp.mission, &[e])
        );
        let sigma = thrust_as_u.then_some(self.sigma);
        let code = function_with(&self.lp.mission, &self.layout, &name, &doc, &[e], sigma)
            .map_err(|x| self.err(x))?;
        self.leaf_index.insert((e, thrust_as_u), self.leaves.len());
        self.leaves.push(Leaf {
            name: name.clone(),
            code,
            len: entries(&self.lp.mission, &[e]),
        });
        Ok(name)
    }

    fn env(&self, thrust_as_u: bool) -> Env<'_> {
        // Structure only: the forms' shape does not depend on t, tf or the inputs' values.
        self.lp.env(&self.inputs, 1.0, 2.0, thrust_as_u)
    }

    /// The variables of every entry of `e`'s affine form at `sel` (`Env::lin`'s terms, in
    /// their order, repeats dropped): the name of a `const` list.
    fn var_list(
        &mut self,
        e: ExprId,
        sel: NodeSel,
        thrust_as_u: bool,
    ) -> Result<String, Unsupported> {
        if let Some(&i) = self.var_index.get(&(e, sel, thrust_as_u)) {
            return Ok(self.vars[i].0.clone());
        }
        let lins = self
            .env(thrust_as_u)
            .lin(e, sel)
            .map_err(|why| Unsupported {
                what: format!(
                    "an expression that is not affine in the lossless variables ({why:?})"
                ),
                span: self.span(e),
            })?;
        let mut code = String::from("&[");
        for l in &lins {
            let mut seen: Vec<VarRef> = Vec::new();
            for (v, _) in &l.terms {
                if !seen.contains(v) {
                    seen.push(*v);
                }
            }
            code.push_str("&[");
            for v in seen {
                let _ = write!(code, "var({}, {}), ", slot_code(v.slot), sel_code(v.node));
            }
            code.push_str("], ");
        }
        code.push(']');
        let name = format!(
            "V{}_{}{}",
            e.0,
            match sel {
                NodeSel::Current => "NOW",
                NodeSel::First => "FIRST",
                NodeSel::Last => "LAST",
            },
            if thrust_as_u { "_U" } else { "" }
        );
        self.var_index
            .insert((e, sel, thrust_as_u), self.vars.len());
        self.vars.push((name.clone(), code));
        Ok(name)
    }

    /// `eN, VN, sel, t, tf, p`: what probing the entries of `e` at `sel` takes
    /// (`probe_lin`, `form_affine`, `form_norm`).
    fn lin_code(
        &mut self,
        e: ExprId,
        sel: NodeSel,
        thrust_as_u: bool,
    ) -> Result<String, Unsupported> {
        let f = self.leaf(e, thrust_as_u)?;
        let v = self.var_list(e, sel, thrust_as_u)?;
        Ok(format!("{f}, {v}, {}, t, tf, p", sel_code(sel)))
    }

    fn is_const_lin(&self, e: ExprId, sel: NodeSel) -> bool {
        self.env(false)
            .lin(e, sel)
            .is_ok_and(|l| l.iter().all(|x| x.terms.is_empty()))
    }

    fn scalar_const(&self, e: ExprId, sel: NodeSel) -> bool {
        self.is_const_lin(e, sel) && self.lp.mission.exprs.shape(e).len() == 1
    }

    /// Statements for `Env::form(e, sel)` written into `out` (`?` inside a function returning
    /// `Option`), the same recursion with its branches decided here: appended to `code`; returns
    /// the local that holds the form's constant. `n` numbers the locals.
    fn form_code(
        &mut self,
        e: ExprId,
        sel: NodeSel,
        code: &mut String,
        n: &mut usize,
    ) -> Result<String, Unsupported> {
        let i = *n;
        *n += 1;
        let c = format!("c{i}");
        if let Ok(l) = self.env(false).lin(e, sel) {
            if l.len() == 1 {
                let lin = self.lin_code(e, sel, false)?;
                let _ = writeln!(code, "    let {c} = form_affine(out, {lin})?;");
                return Ok(c);
            }
            return Err(Unsupported {
                what: "a vector where a scalar cone form is needed".into(),
                span: self.span(e),
            });
        }
        let not = |g: &Self| Unsupported {
            what: "an expression that is not an affine function plus weighted norms".into(),
            span: g.span(e),
        };
        match self.lp.mission.exprs.node(e).clone() {
            Node::Unary(UnaryOp::Neg, a) => self.scaled_code(a, sel, None, i, code, n),
            Node::Unary(UnaryOp::Norm | UnaryOp::Abs, a) => {
                let lin = self.lin_code(a, sel, false)?;
                let _ = writeln!(code, "    let {c} = form_norm(out, {lin})?;");
                Ok(c)
            }
            // `Form::plus(b, ±1)`: `b`'s terms and weights times ±1 after `a`'s, the constants
            // added (`a + (−b)` is `a − b` exactly).
            Node::Binary(op @ (BinaryOp::Add | BinaryOp::Sub), a, b) => {
                let ca = self.form_code(a, sel, code, n)?;
                if op == BinaryOp::Add {
                    let cb = self.form_code(b, sel, code, n)?;
                    let _ = writeln!(code, "    let {c} = {ca} + {cb};");
                } else {
                    let _ = writeln!(code, "    let m{i} = out.mark();");
                    let cb = self.form_code(b, sel, code, n)?;
                    let _ = writeln!(
                        code,
                        "    out.scale_since(m{i}, -1.0);\n    let {c} = {ca} - {cb};"
                    );
                }
                Ok(c)
            }
            Node::Binary(BinaryOp::Mul, a, b) => {
                if self.scalar_const(a, sel) {
                    let k = self.constant_code(a, sel)?;
                    self.scaled_code(b, sel, Some(k), i, code, n)
                } else if self.scalar_const(b, sel) {
                    let k = self.constant_code(b, sel)?;
                    self.scaled_code(a, sel, Some(k), i, code, n)
                } else {
                    Err(not(self))
                }
            }
            Node::Binary(BinaryOp::Div, a, b) if self.scalar_const(b, sel) => {
                let k = self.constant_code(b, sel)?;
                self.scaled_code(a, sel, Some(format!("1.0 / nonzero({k})?")), i, code, n)
            }
            Node::Initial(a) => self.form_code(a, NodeSel::First, code, n),
            Node::Final(a) => self.form_code(a, NodeSel::Last, code, n),
            _ => Err(not(self)),
        }
    }

    /// `Form::scale(k)` of what `a` writes (`k` code, `None` for −1): its terms and norm
    /// weights times k, its constant too (`x · (−1)` is `−x` exactly); local number `i`.
    fn scaled_code(
        &mut self,
        a: ExprId,
        sel: NodeSel,
        k: Option<String>,
        i: usize,
        code: &mut String,
        n: &mut usize,
    ) -> Result<String, Unsupported> {
        let _ = writeln!(code, "    let m{i} = out.mark();");
        let ca = self.form_code(a, sel, code, n)?;
        match k {
            Some(k) => {
                let _ = writeln!(
                    code,
                    "    let k{i} = {k};\n    out.scale_since(m{i}, k{i});\n    let c{i} = {ca} * k{i};"
                );
            }
            None => {
                let _ = writeln!(
                    code,
                    "    out.scale_since(m{i}, -1.0);\n    let c{i} = -{ca};"
                );
            }
        }
        Ok(format!("c{i}"))
    }

    /// A constant scalar of the form (its value at the node, no variable in it).
    fn constant_code(&mut self, e: ExprId, sel: NodeSel) -> Result<String, Unsupported> {
        let f = self.leaf(e, false)?;
        Ok(format!("probe_constant({f}, {}, t, tf, p)?", sel_code(sel)))
    }

    /// `scalar(param_value(e))`: a parameter at the inputs.
    fn param_code(&mut self, e: ExprId) -> Result<String, Unsupported> {
        let f = self.leaf(e, false)?;
        Ok(format!("at_inputs_scalar({f}, p)?"))
    }

    /// `lossless::coefficient(e, target)` as code (the same recursion and arithmetic order).
    fn coefficient_code(&mut self, e: ExprId, target: ExprId) -> Result<String, Unsupported> {
        if e == target {
            return Ok("1.0".into());
        }
        let deps: &[Deps] = &self.lp.deps;
        let is_param = |x: ExprId| deps.get(x.0 as usize).is_some_and(|d| d.is_param());
        let is_zero = |x: ExprId| {
            self.lp
                .mission
                .exprs
                .as_const(x)
                .is_some_and(|t| t.data.iter().all(|&v| v == 0.0))
        };
        let unsupported = Unsupported {
            what: "a mass rate that is not a constant times `norm(T)`".into(),
            span: self.span(e),
        };
        Ok(match *self.lp.mission.exprs.node(e) {
            Node::Unary(UnaryOp::Neg, a) => format!("-({})", self.coefficient_code(a, target)?),
            Node::Binary(BinaryOp::Mul, a, b) if is_param(a) => {
                let k = self.param_code(a)?;
                format!("{k} * ({})", self.coefficient_code(b, target)?)
            }
            Node::Binary(BinaryOp::Mul, a, b) if is_param(b) => {
                let k = self.param_code(b)?;
                format!("{k} * ({})", self.coefficient_code(a, target)?)
            }
            Node::Binary(BinaryOp::Div, a, b) if is_param(b) => {
                let k = self.param_code(b)?;
                format!("({}) / {k}", self.coefficient_code(a, target)?)
            }
            Node::Binary(BinaryOp::Sub, a, b) if is_zero(a) => {
                format!("-({})", self.coefficient_code(b, target)?)
            }
            _ => return Err(unsupported),
        })
    }
}

/// The mission-specific code of an emitted lossless crate: layout constants, the row
/// templates, the generated functions and `impl LosslessMission for Mission`. `span_text`
/// writes a span as `file:line text` for the comments; `inputs` are the file's values.
pub fn generate(
    lp: &LosslessProblem,
    template: &Template,
    span_text: SpanText,
) -> Result<Generated, Unsupported> {
    let ms = &lp.mission;
    let layout = Layout::of(ms);
    let n_states: usize = ms.model.states.iter().map(|v| v.shape.len()).sum();
    let n_controls: usize = ms.model.controls.iter().map(|v| v.shape.len()).sum();
    let n_inputs: usize = ms.inputs.iter().map(|v| v.value.shape.len()).sum();
    let state_at = |i: usize| layout.states.get(i).copied().unwrap_or(0);
    let control_at = |i: usize| layout.controls.get(i).copied().unwrap_or(0);
    let sigma = Sigma {
        control: lp.pm.thrust,
        slot: n_controls,
    };
    // A span for an expression: the constraint or objective it belongs to, else the mission.
    let mut owner: HashMap<ExprId, Span> = HashMap::new();
    for it in &lp.items {
        if let Some(c) = ms.constraints.get(it.constraint) {
            owner.insert(it.lhs, c.span);
            owner.insert(it.rhs, c.span);
        }
    }
    for o in &ms.objectives {
        owner.insert(o.value, o.span);
    }
    let mission_span = ms.span;
    let span_of = move |e: ExprId| owner.get(&e).copied().unwrap_or(mission_span);
    let mut g = Gen {
        lp,
        layout: layout.clone(),
        inputs: crate::lossless::recognize::default_inputs(ms),
        sigma,
        leaves: Vec::new(),
        leaf_index: HashMap::new(),
        vars: Vec::new(),
        var_index: HashMap::new(),
        span_of: &span_of,
        context: None,
    };

    let mut code = String::new();
    let _ = writeln!(
        code,
        "/// Entries of the model's states (`{}`), flat, in declaration order.",
        ms.model
            .states
            .iter()
            .map(|v| v.name.as_str())
            .collect::<Vec<_>>()
            .join("`, `")
    );
    let _ = writeln!(code, "pub const N_X: usize = {n_states};");
    let _ = writeln!(
        code,
        "/// Entries of the model's controls (`{}`), flat, in declaration order.",
        ms.model
            .controls
            .iter()
            .map(|v| v.name.as_str())
            .collect::<Vec<_>>()
            .join("`, `")
    );
    let _ = writeln!(code, "pub const N_U: usize = {n_controls};");
    let _ = writeln!(
        code,
        "/// Entries of the inputs, flat in declaration order (the generated functions' `p`).\npub const N_P: usize = {n_inputs};"
    );
    let _ = writeln!(
        code,
        "/// Where `r`, `v` and `m` start among the states, `T` among the controls, and the\n\
         /// slot of `σ` past the controls (thrust-homogeneous constraints read `norm(T)` as σ).\n\
         const R: usize = {};\nconst V: usize = {};\nconst M: usize = {};\nconst T: usize = {};\nconst SIGMA: usize = {n_controls};\n",
        state_at(lp.pm.r),
        state_at(lp.pm.v),
        state_at(lp.pm.m),
        control_at(lp.pm.thrust)
    );

    // The row templates.
    let mut items = String::new();
    for it in &template.items {
        let c = ms.constraints.get(it.constraint);
        let span = c.map_or(ms.span, |c| c.span);
        let _ = writeln!(items, "    // {}", span_text(span));
        let _ = writeln!(
            items,
            "    ItemTemplate {{ constraint: {}, kind: ItemKind::{:?}, rel: Relation::{:?}, at: {}, once: {}, time_dependent: {}, mass_node: MassNode::{:?} }},",
            it.constraint,
            it.kind,
            it.rel,
            at_code(it.at),
            it.once,
            it.time_dependent,
            it.mass_node
        );
    }
    let mut goals = String::new();
    for (j, gl) in template.goals.iter().enumerate() {
        let span = ms.objectives.get(j).map_or(ms.span, |o| o.span);
        let _ = writeln!(goals, "    // stage {}: {}", j + 1, span_text(span));
        let _ = writeln!(
            goals,
            "    GoalTemplate {{ kind: GoalKind::{:?}, sense: Sense::{:?} }},",
            gl.kind, gl.sense
        );
    }
    let _ = writeln!(
        code,
        "/// The mission's constraints as row templates (`runtime::lossless::rows`): one item per\n\
         /// side-pair `lhs rel rhs` of a user constraint, with its cone kind and node set.\n\
         const ITEMS: &[ItemTemplate] = &[\n{items}];\n\n\
         /// The lexicographic stages of the objective.\nconst GOALS: &[GoalTemplate] = &[\n{goals}];\n"
    );
    let _ = writeln!(
        code,
        "fn template() -> Template {{\n    Template {{\n        point_mass: PointMassStates {{ r: {}, v: {}, m: {} }},\n        // {}\n        thrust_constraint: {},\n        items: ITEMS.to_vec(),\n        goals: GOALS.to_vec(),\n    }}\n}}\n",
        template.point_mass.r,
        template.point_mass.v,
        template.point_mass.m,
        span_text(
            ms.constraints
                .get(template.thrust_constraint)
                .map_or(ms.span, |c| c.span)
        ),
        template.thrust_constraint,
    );

    // params(): `LosslessProblem::params`.
    let mut params = String::from("        let p = &self.p[..];\n        let mut g = [0.0; 3];\n");
    for (s, e) in &lp.gravity {
        let f = g.leaf(*e, false)?;
        let _ = writeln!(
            params,
            "        let term: [f64; 3] = at_inputs({f}, p)?;\n        for (gi, ti) in g.iter_mut().zip(&term) {{\n            *gi += {} * ti;\n        }}",
            literal(*s)
        );
    }
    let alpha = g.coefficient_code(lp.mass_rate, lp.norm_t)?;
    let rho1 = g.param_code(lp.thrust_lo)?;
    let rho2 = g.param_code(lp.thrust_hi)?;
    let m_wet = g.param_code(lp.wet_mass)?;
    let _ = write!(
        params,
        "        let alpha = -({alpha});\n        Some(Params {{ g, alpha, rho1: {rho1}, rho2: {rho2}, m_wet: {m_wet} }})\n"
    );

    // initial_value(), final_value(): the first `initial { r = … }` / `final { v = … }`.
    let mut fixed = [String::new(), String::new()];
    for (slot, at) in [At::Initial, At::Final].into_iter().enumerate() {
        for (state, boundary) in [(lp.pm.r, "Position"), (lp.pm.v, "Velocity")] {
            let found = lp.items.iter().find(|it| {
                it.at == at
                    && it.rel == Relation::Eq
                    && matches!(ms.exprs.node(it.lhs), Node::State(i) if *i == state)
            });
            let value = match found {
                Some(it) => {
                    let f = g.leaf(it.rhs, false)?;
                    // `r` and `v` are 3-vectors; the compiler's `fixed_state` reads any other
                    // length as no value.
                    if entries(ms, &[it.rhs]) == 3 {
                        format!("at_inputs::<3>({f}, p)")
                    } else {
                        "None".into()
                    }
                }
                None => "None".into(),
            };
            let _ = writeln!(fixed[slot], "            Boundary::{boundary} => {value},");
        }
    }
    let [initial, final_values] = fixed;

    // lin(), form(), mass_bound().
    let mut lin_arms = String::new();
    let mut form_arms = String::new();
    let mut mass_arms = String::new();
    // One function per conic side, mass bound and goal form (their `?`s need a body).
    let mut helpers = String::new();
    for (index, it) in lp.items.iter().enumerate() {
        g.context = ms.constraints.get(it.constraint).map(|c| c.span);
        match it.kind {
            ItemKind::Affine | ItemKind::ThrustHomogeneous => {
                let u = it.kind == ItemKind::ThrustHomogeneous;
                let lhs = g.lin_code(it.lhs, NodeSel::Current, u)?;
                let rhs = g.lin_code(it.rhs, NodeSel::Current, u)?;
                let _ = writeln!(
                    lin_arms,
                    "            ({index}, Side::Lhs) => probe_lin({lhs}, out),\n            ({index}, Side::Rhs) => probe_lin({rhs}, out),"
                );
            }
            ItemKind::Conic => {
                let span = span_text(
                    ms.constraints
                        .get(it.constraint)
                        .map_or(ms.span, |c| c.span),
                );
                for (side, e) in [("lhs", it.lhs), ("rhs", it.rhs)] {
                    let mut body = String::new();
                    let c = g.form_code(e, NodeSel::Current, &mut body, &mut 0)?;
                    let _ = writeln!(
                        helpers,
                        "/// Item {index}'s {side} as a cone form, written into `out`: {span}\nfn item{index}_{side}(p: &[f64], t: f64, tf: f64, out: &mut FormBuf) -> Option<()> {{\n{body}    out.constant = {c};\n    Some(())\n}}\n"
                    );
                }
                let _ = writeln!(
                    form_arms,
                    "            ({index}, Side::Lhs) => item{index}_lhs(p, t, tf, out),\n            ({index}, Side::Rhs) => item{index}_rhs(p, t, tf, out),"
                );
            }
            ItemKind::MassBound => {
                let f = g.leaf(it.rhs, false)?;
                let _ = writeln!(
                    mass_arms,
                    "            {index} => at_inputs::<1>({f}, p).map(|x| x[0]),"
                );
            }
        }
    }

    // final_mass_floor(): `LosslessProblem::final_mass_bounds`, the largest positive one.
    g.context = None;
    let mut floor_items = String::new();
    let mut floor_count = 0;
    for it in &lp.items {
        let final_bound = it.kind == ItemKind::MassBound
            && it.rel == Relation::Ge
            && (it.at == At::Final || matches!(ms.exprs.node(it.lhs), Node::Final(_)));
        if final_bound {
            let f = g.leaf(it.rhs, false)?;
            let _ = writeln!(
                floor_items,
                "            at_inputs::<1>({f}, p).map(|x| x[0]),"
            );
            floor_count += 1;
        }
    }
    let final_mass_array = format!(
        "impl Mission {{\n    /// Each constant lower bound on the final mass (`final {{ m >= m_dry }}`), kg.\n    fn final_mass_array(&self) -> [Option<f64>; {floor_count}] {{\n        let p = &self.p[..];\n        let _ = p;\n        [\n{floor_items}        ]\n    }}\n}}\n"
    );
    let floor = "        self.final_mass_array()\n            .into_iter()\n            .flatten()\n            .filter(|m| *m > 0.0 && m.is_finite())\n            .fold(None, |a: Option<f64>, m| Some(a.map_or(m, |a| a.max(m))))\n            .map(f64::ln)\n";

    // goal_at_final_mass(), goal_form().
    let mut goal_mass = String::new();
    let mut goal_forms = String::new();
    for (j, goal) in lp.goals.iter().enumerate() {
        g.context = ms.objectives.get(j).map(|o| o.span);
        match *goal {
            Goal::FinalMass { value, .. } => {
                let f = g.leaf(value, false)?;
                let _ = writeln!(
                    goal_mass,
                    "            {j} => at_final_mass({f}, m_wet, m_final, tf, p),"
                );
            }
            Goal::Conic { value, .. } => {
                let mut body = String::new();
                let c = g.form_code(value, NodeSel::Last, &mut body, &mut 0)?;
                let _ = writeln!(
                    helpers,
                    "/// Stage {}'s objective as a cone form (at the last node), written into `out`.\nfn goal{j}(p: &[f64], t: f64, tf: f64, out: &mut FormBuf) -> Option<()> {{\n{body}    out.constant = {c};\n    Some(())\n}}\n",
                    j + 1
                );
                let _ = writeln!(goal_forms, "            {j} => goal{j}(p, tf, tf, out),");
            }
        }
    }

    // goal_value(): each stage's value on a trajectory.
    let mut objectives = String::new();
    for (j, goal) in lp.goals.iter().enumerate() {
        g.context = ms.objectives.get(j).map(|o| o.span);
        let (Goal::FinalMass { value, .. } | Goal::Conic { value, .. }) = *goal;
        let f = g.leaf(value, false)?;
        let span = ms.objectives.get(j).map_or(ms.span, |o| o.span);
        let _ = writeln!(
            objectives,
            "    // stage {}: {}\n    {f},",
            j + 1,
            span_text(span)
        );
    }

    code.push_str(&helpers);
    code.push_str(&final_mass_array);
    g.context = None;
    for (name, list) in &g.vars {
        let _ = writeln!(code, "const {name}: &[&[VarRef]] = {list};");
    }
    code.push('\n');
    let _ = writeln!(
        code,
        "/// Each stage's objective as a generated function (at the last node of a trajectory).\n\
         const OBJECTIVES: &[Leaf] = &[\n{objectives}];\n"
    );

    let wrap = |arms: &str, fallback: &str| {
        if arms.is_empty() {
            fallback.to_string()
        } else {
            format!("match (item, side) {{\n{arms}            _ => None,\n        }}")
        }
    };
    let lin_body = wrap(&lin_arms, "let _ = (item, side, t, tf, out);\n        None");
    let form_body = wrap(
        &form_arms,
        "let _ = (item, side, t, tf, out);\n        None",
    );
    let lin_p = if lin_arms.is_empty() {
        ""
    } else {
        "let p = &self.p[..];\n        "
    };
    let form_p = if form_arms.is_empty() {
        ""
    } else {
        "let p = &self.p[..];\n        "
    };
    let mass_body = if mass_arms.is_empty() {
        "let _ = item;\n        None".to_string()
    } else {
        format!("let p = &self.p[..];\n        match item {{\n{mass_arms}            _ => None,\n        }}")
    };
    let goal_mass_body = if goal_mass.is_empty() {
        "let _ = (goal, m_wet, m_final, tf);\n        None".to_string()
    } else {
        format!("let p = &self.p[..];\n        match goal {{\n{goal_mass}            _ => None,\n        }}")
    };
    let goal_form_body = if goal_forms.is_empty() {
        "let _ = (goal, tf, out);\n        None".to_string()
    } else {
        format!("let p = &self.p[..];\n        match goal {{\n{goal_forms}            _ => None,\n        }}")
    };
    let _ = writeln!(
        code,
        "impl LosslessMission for Mission {{
    fn template(&self) -> &Template {{
        &self.template
    }}

    fn params(&self) -> Option<Params> {{
{params}    }}

    fn initial_value(&self, state: Boundary) -> Option<[f64; 3]> {{
        let p = &self.p[..];
        match state {{
{initial}        }}
    }}

    fn lin(&self, item: usize, side: Side, t: f64, tf: f64, out: &mut Lins) -> Option<()> {{
        {lin_p}{lin_body}
    }}

    fn form(
        &self,
        item: usize,
        side: Side,
        t: f64,
        tf: f64,
        out: &mut FormBuf,
    ) -> Option<()> {{
        {form_p}{form_body}
    }}

    fn mass_bound(&self, item: usize) -> Option<f64> {{
        {mass_body}
    }}

    fn final_mass_floor(&self) -> Option<f64> {{
{floor}    }}

    fn final_value(&self, state: Boundary) -> Option<[f64; 3]> {{
        let p = &self.p[..];
        match state {{
{final_values}        }}
    }}

    fn final_mass_bounds(&self) -> Vec<f64> {{
        self.final_mass_array().into_iter().flatten().collect()
    }}

    fn goal_value(&self, goal: usize, nodes: &NodeData, tf: f64) -> Option<f64> {{
        on_trajectory(*OBJECTIVES.get(goal)?, nodes, tf, &self.p)
    }}

    fn goal_at_final_mass(&self, goal: usize, m_wet: f64, m_final: f64, tf: f64) -> Option<f64> {{
        {goal_mass_body}
    }}

    fn goal_form(&self, goal: usize, tf: f64, out: &mut FormBuf) -> Option<()> {{
        {goal_form_body}
    }}
}}
"
    );

    code.push_str(
        "/// The mission's expressions as straight-line code (`descent emit`: each equals the\n\
         /// compiler's evaluator, operation for operation).\n\
         #[allow(clippy::approx_constant, clippy::excessive_precision)]\n\
         mod generated {\n    use super::Point;\n\n",
    );
    for l in &g.leaves {
        for line in l.code.lines() {
            if line.is_empty() {
                code.push('\n');
            } else {
                let _ = writeln!(code, "    {line}");
            }
        }
        code.push('\n');
    }
    code.push_str("}\nuse generated::*;\n");
    let max_entries = g.leaves.iter().map(|l| l.len).max().unwrap_or(1);
    Ok(Generated { code, max_entries })
}
