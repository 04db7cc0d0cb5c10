//! Lossless convexification of a point mass with mass depletion (Açıkmeşe & Ploen 2007;
//! Açıkmeşe, Carson & Blackmore 2013).
//!
//! Recognized by structure on the IR (names are free):
//!
//! ```text
//!   der r = v            r, v: vec3 states
//!   der v = T / m + g    T: the vec3 control, g constant
//!   der m = −α ‖T‖       m: the scalar state, α > 0 constant
//!   norm(T) in ρ1 .. ρ2  (a path constraint)
//! ```
//!
//! Change of variables (A&P 2007 Eqs. 17–20): `u = T/m`, `σ ≥ ‖u‖`, `z = ln m`, so that
//! `der v = u + g`, `der z = −α σ`, and the thrust bounds are `ρ1 e^{−z} ≤ σ ≤ ρ2 e^{−z}`: the
//! lower one convex, the upper one not. A&P 2007 Eq. 36 expands both about
//! `z0(t) = ln(m_wet − α ρ2 t)`; here they are written about the bottom of the [`MassBand`]
//! (Eq. 34 for the discrete rows), as a restriction or as a relaxation of the mission
//! (`lower::Approximation`), with [`taylor_excess`] and [`outer_quadratic_weight`] saying how
//! far the second-order lower bound is from the exponential. This module decides what each
//! constraint and objective becomes ([`Item`], [`Goal`]); the arithmetic is runtime's
//! (`runtime::lossless::band`), and runtime's `lossless::rows` writes the rows.

use dsl::{Diagnostic, Span};

use super::linear::{Env, NotAffine};
use crate::analysis::curvature::{Curvature, Curvatures};
use crate::analysis::deps::{self, Deps};
use crate::analysis::eval::eval_fixed;
use crate::ir::{
    At, BinaryOp, Constraint, ConstraintExpr, ExprId, Mission, Node, Relation, Sense, Shape,
    Tensor, TimeOfFlight, UnaryOp, Window,
};

const HINT_SUCCESSIVE: &str =
    "lossless convexification needs this exact structure; for other models or constraints use `convexify successive`";

/// Indices of the point-mass states and the thrust control in the mission's model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointMass {
    pub r: usize,
    pub v: usize,
    pub m: usize,
    pub thrust: usize,
}

/// What a user constraint becomes in the lossless variables (runtime's row templates hold it).
pub use runtime::lossless::rows::ItemKind;

/// One piece `lhs rel rhs` of a user constraint (a `… in lo .. hi` gives two).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Item {
    /// Index into `Mission::constraints`.
    pub constraint: usize,
    pub lhs: ExprId,
    pub rel: Relation,
    pub rhs: ExprId,
    pub at: At,
    /// Holds once (built only from `initial`/`final`/`tf`), not at every node of the window.
    pub once: bool,
    pub kind: ItemKind,
}

/// A lexicographic stage of the objective in the lossless variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Goal {
    /// `value = c0 + cf · final(m)` (fuel is `initial(m) − final(m)`): monotone in `z_N`, so it is
    /// optimized through `z_N` exactly (A&P 2007 Eq. 41: maximize `z(tf)`).
    FinalMass { sense: Sense, value: ExprId },
    /// A convex (minimize) or concave (maximize) expression of `r`, `v` at the ends: epigraph.
    Conic { sense: Sense, value: ExprId },
}

#[derive(Debug, Clone)]
pub struct LosslessProblem {
    pub mission: Mission,
    pub pm: PointMass,
    /// Signed gravity terms of `der v` (`g = Σ sign · term`), each constant.
    pub gravity: Vec<(f64, ExprId)>,
    /// `der m`; `α = −der m / ‖T‖` (see `Params::alpha`).
    pub mass_rate: ExprId,
    /// `norm(T) in lo .. hi` and the index of that constraint.
    pub thrust_lo: ExprId,
    pub thrust_hi: ExprId,
    pub thrust_constraint: usize,
    /// The fixed initial mass and the constraint that fixes it.
    pub wet_mass: ExprId,
    pub items: Vec<Item>,
    pub goals: Vec<Goal>,
    /// Curvature of every user constraint in the physical variables (reporting).
    pub curvature: Vec<Option<Curvature>>,
    /// Dependency flags of every node of `mission.exprs`.
    pub deps: Vec<Deps>,
    /// The `norm(T)` node.
    pub norm_t: ExprId,
}

/// Numeric parameters of the lossless model for given inputs (runtime data: an emitted solver
/// computes the same ones).
pub use runtime::lossless::band::{
    mass_band, outer_quadratic_weight, taylor_excess, MassBand, Params,
};

fn param_value(mission: &Mission, e: ExprId, inputs: &[Tensor]) -> Option<Tensor> {
    eval_fixed(&mission.exprs, e, inputs)
}

fn scalar(t: Option<Tensor>) -> Option<f64> {
    t.and_then(|t| (t.data.len() == 1).then(|| t.data[0]))
}

/// Coefficient `k` with `e = k · target`, `k` a parameter expression (numeric for `inputs`).
pub fn coefficient(
    mission: &Mission,
    deps: &[Deps],
    e: ExprId,
    target: ExprId,
    inputs: &[Tensor],
) -> Option<f64> {
    if e == target {
        return Some(1.0);
    }
    let is_param = |x: ExprId| deps.get(x.0 as usize).is_some_and(|d| d.is_param());
    match mission.exprs.node(e) {
        Node::Unary(UnaryOp::Neg, a) => Some(-coefficient(mission, deps, *a, target, inputs)?),
        Node::Binary(BinaryOp::Mul, a, b) => {
            if is_param(*a) {
                Some(
                    scalar(param_value(mission, *a, inputs))?
                        * coefficient(mission, deps, *b, target, inputs)?,
                )
            } else if is_param(*b) {
                Some(
                    scalar(param_value(mission, *b, inputs))?
                        * coefficient(mission, deps, *a, target, inputs)?,
                )
            } else {
                None
            }
        }
        Node::Binary(BinaryOp::Div, a, b) if is_param(*b) => Some(
            coefficient(mission, deps, *a, target, inputs)?
                / scalar(param_value(mission, *b, inputs))?,
        ),
        Node::Binary(BinaryOp::Sub, a, b) if is_zero(mission, *a) => {
            Some(-coefficient(mission, deps, *b, target, inputs)?)
        }
        _ => None,
    }
}

fn is_zero(mission: &Mission, e: ExprId) -> bool {
    mission
        .exprs
        .as_const(e)
        .is_some_and(|t| t.data.iter().all(|&x| x == 0.0))
}

/// Signed additive terms of `e` (through `+`, `−`, unary `−`).
fn terms(mission: &Mission, e: ExprId, sign: f64, out: &mut Vec<(f64, ExprId)>) {
    match mission.exprs.node(e) {
        Node::Binary(BinaryOp::Add, a, b) => {
            terms(mission, *a, sign, out);
            terms(mission, *b, sign, out);
        }
        Node::Binary(BinaryOp::Sub, a, b) => {
            terms(mission, *a, sign, out);
            terms(mission, *b, -sign, out);
        }
        Node::Unary(UnaryOp::Neg, a) => terms(mission, *a, -sign, out),
        _ => out.push((sign, e)),
    }
}

impl LosslessProblem {
    pub fn params(&self, inputs: &[Tensor]) -> Option<Params> {
        let m = &self.mission;
        let mut g = [0.0; 3];
        for (s, e) in &self.gravity {
            let t = param_value(m, *e, inputs)?;
            if t.data.len() != 3 {
                return None;
            }
            for (gi, ti) in g.iter_mut().zip(&t.data) {
                *gi += s * ti;
            }
        }
        let alpha = -coefficient(m, &self.deps, self.mass_rate, self.norm_t, inputs)?;
        Some(Params {
            g,
            alpha,
            rho1: scalar(param_value(m, self.thrust_lo, inputs))?,
            rho2: scalar(param_value(m, self.thrust_hi, inputs))?,
            m_wet: scalar(param_value(m, self.wet_mass, inputs))?,
        })
    }

    /// Constant lower bounds on the final mass (`final { m >= m_dry }`), kg.
    pub fn final_mass_bounds(&self, inputs: &[Tensor]) -> Vec<f64> {
        self.items
            .iter()
            .filter(|it| it.kind == ItemKind::MassBound && it.rel == Relation::Ge)
            .filter(|it| {
                it.at == At::Final || matches!(self.mission.exprs.node(it.lhs), Node::Final(_))
            })
            .filter_map(|it| scalar(param_value(&self.mission, it.rhs, inputs)))
            .collect()
    }

    /// `ln` of the largest positive lower bound on the final mass: since the mass never
    /// increases, a bound on `z_k` at every node.
    pub fn final_mass_floor(&self, inputs: &[Tensor]) -> Option<f64> {
        self.final_mass_bounds(inputs)
            .into_iter()
            .filter(|m| *m > 0.0 && m.is_finite())
            .fold(None, |a: Option<f64>, m| Some(a.map_or(m, |a| a.max(m))))
            .map(f64::ln)
    }

    /// The `norm(T)` node of the arena.
    pub fn norm_thrust(&self) -> Option<ExprId> {
        let t = self.pm.thrust;
        self.mission.exprs.iter().find_map(|(id, d)| match &d.node {
            Node::Unary(UnaryOp::Norm, a)
                if matches!(self.mission.exprs.node(*a), Node::Control(i) if *i == t) =>
            {
                Some(id)
            }
            _ => None,
        })
    }

    pub fn env<'a>(&'a self, inputs: &'a [Tensor], t: f64, tf: f64, thrust_as_u: bool) -> Env<'a> {
        Env {
            arena: &self.mission.exprs,
            inputs,
            r: self.pm.r,
            v: self.pm.v,
            m: self.pm.m,
            thrust: self.pm.thrust,
            thrust_as_u,
            t,
            tf,
        }
    }
}

fn e0504(
    mission: &Mission,
    span: Span,
    msg: impl Into<String>,
    label: impl Into<String>,
) -> Diagnostic {
    Diagnostic::error("E0504", msg, span)
        .with_label(label)
        .with_secondary(mission.model.span, "model used by this mission")
        .with_help(HINT_SUCCESSIVE)
}

fn e0505(span: Span, msg: impl Into<String>, label: impl Into<String>) -> Diagnostic {
    Diagnostic::error("E0505", msg, span)
        .with_label(label)
        .with_help(HINT_SUCCESSIVE)
}

/// The recognized states, the signed gravity terms and `der m`.
type Recognized = (PointMass, Vec<(f64, ExprId)>, ExprId);

/// Recognizes the point-mass model (E0504 otherwise).
fn recognize(mission: &Mission, d: &[Deps]) -> Result<Recognized, Vec<Diagnostic>> {
    let model = &mission.model;
    let name = &model.name;
    let what =
        "a point mass with mass depletion: states r, v (vec3) and m (scalar), control T (vec3), \
                `der r = v`, `der v = T / m + g`, `der m = -alpha * norm(T)`";
    if model.controls.len() != 1 || model.controls[0].shape != Shape::Vector(3) {
        return Err(vec![e0504(
            mission,
            model.span,
            format!("`convexify lossless` does not apply: model `{name}` must have exactly one vec3 control (the thrust)"),
            format!("expected {what}"),
        )]);
    }
    let thrust = 0;
    let scalars: Vec<usize> = (0..model.states.len())
        .filter(|&i| model.states[i].shape == Shape::Scalar)
        .collect();
    let vectors: Vec<usize> = (0..model.states.len())
        .filter(|&i| model.states[i].shape == Shape::Vector(3))
        .collect();
    if model.states.len() != 3 || scalars.len() != 1 || vectors.len() != 2 {
        let names: Vec<&str> = model.states.iter().map(|s| s.name.as_str()).collect();
        return Err(vec![e0504(
            mission,
            model.span,
            format!(
                "`convexify lossless` does not apply: model `{name}` has states {} but lossless needs exactly position, velocity (vec3) and mass (scalar)",
                names.join(", ")
            ),
            format!("expected {what}"),
        )]);
    }
    let m = scalars[0];
    let der = |i: usize| model.dynamics.get(i).copied();
    let span_of = |i: usize| model.dynamics_spans.get(i).copied().unwrap_or(model.span);
    let (Some(dm), Some(d0), Some(d1)) = (der(m), der(vectors[0]), der(vectors[1])) else {
        return Err(vec![e0504(
            mission,
            model.span,
            "`convexify lossless` does not apply: a state has no `der`",
            what,
        )]);
    };
    // r: the vec3 state whose der is the other vec3 state.
    let is_state = |e: ExprId, j: usize| matches!(mission.exprs.node(e), Node::State(i) if *i == j);
    let (r, v) = if is_state(d0, vectors[1]) {
        (vectors[0], vectors[1])
    } else if is_state(d1, vectors[0]) {
        (vectors[1], vectors[0])
    } else {
        return Err(vec![e0504(
            mission,
            span_of(vectors[0]),
            format!(
                "`convexify lossless` does not apply: neither `der {}` nor `der {}` is the other state (expected `der r = v`)",
                model.states[vectors[0]].name, model.states[vectors[1]].name
            ),
            "expected `der r = v`",
        )]);
    };
    let (tname, mname, vname) = (
        &model.controls[thrust].name,
        &model.states[m].name,
        &model.states[v].name,
    );
    // der v = T / m + g
    let dv = der(v).unwrap_or(d0);
    let mut ts = Vec::new();
    terms(mission, dv, 1.0, &mut ts);
    let is_thrust_over_mass = |e: ExprId| match mission.exprs.node(e) {
        Node::Binary(BinaryOp::Div, a, b) => {
            matches!(mission.exprs.node(*a), Node::Control(i) if *i == thrust) && is_state(*b, m)
        }
        _ => false,
    };
    let mut gravity = Vec::new();
    let mut accel = 0;
    for (s, e) in ts {
        if is_thrust_over_mass(e) && s > 0.0 {
            accel += 1;
        } else if d[e.0 as usize].is_param() {
            gravity.push((s, e));
        } else {
            return Err(vec![e0504(
                mission,
                span_of(v),
                format!("`convexify lossless` does not apply: `der {vname}` must be `{tname} / {mname} + g` with g constant"),
                "this acceleration has a term that is neither the thrust over the mass nor constant (drag, a rotating frame, … are not lossless)",
            )]);
        }
    }
    if accel != 1 {
        return Err(vec![e0504(
            mission,
            span_of(v),
            format!("`convexify lossless` does not apply: `der {vname}` must contain `{tname} / {mname}` exactly once"),
            "expected `T / m + g`",
        )]);
    }
    // der m = −α ‖T‖
    let norm_t = mission.exprs.iter().find_map(|(id, x)| match &x.node {
        Node::Unary(UnaryOp::Norm, a) if matches!(mission.exprs.node(*a), Node::Control(i) if *i == thrust) => Some(id),
        _ => None,
    });
    let alpha = norm_t.and_then(|n| coefficient(mission, d, dm, n, &default_inputs(mission)));
    match alpha {
        Some(k) if k < 0.0 => {}
        _ => {
            return Err(vec![e0504(
                mission,
                span_of(m),
                format!("`convexify lossless` does not apply: `der {mname}` must be `-alpha * norm({tname})` with alpha > 0 constant"),
                "the mass must deplete in proportion to the thrust magnitude",
            )])
        }
    }
    Ok((PointMass { r, v, m, thrust }, gravity, dm))
}

pub fn default_inputs(mission: &Mission) -> Vec<Tensor> {
    mission.inputs.iter().map(|i| i.value.clone()).collect()
}

/// The mass-bound pattern: `m rel c`, `final(m) rel c`, `initial(m) rel c` (either side).
fn mass_bound(
    mission: &Mission,
    d: &[Deps],
    m: usize,
    lhs: ExprId,
    rel: Relation,
    rhs: ExprId,
) -> Option<(Relation, ExprId, ExprId)> {
    let is_mass = |e: ExprId| {
        let e = match mission.exprs.node(e) {
            Node::Initial(a) | Node::Final(a) => *a,
            _ => e,
        };
        matches!(mission.exprs.node(e), Node::State(i) if *i == m)
    };
    let param = |e: ExprId| d[e.0 as usize].is_param();
    if is_mass(lhs) && param(rhs) {
        Some((rel, lhs, rhs))
    } else if is_mass(rhs) && param(lhs) {
        Some((rel.flipped(), rhs, lhs))
    } else {
        None
    }
}

/// Rewrites a checked mission for lossless convexification, or says why it does not apply.
pub fn lossless(mission: &Mission) -> Result<LosslessProblem, Vec<Diagnostic>> {
    let d = deps::all(&mission.exprs);
    if let TimeOfFlight::Free { .. } = mission.horizon.time {
        return Err(vec![Diagnostic::error(
            "E0506",
            "`time = free(…)` needs `convexify successive`",
            mission.horizon.span,
        )
        .with_label("free final time is a time dilation of successive convexification")
        .with_help("under `convexify lossless` write `time = search(a .. b)` (golden-section search on tf) or a fixed `time = …`")]);
    }
    let (pm, gravity, mass_rate) = recognize(mission, &d)?;
    let inputs = default_inputs(mission);
    let mut sorting = Sorting {
        mission,
        d: &d,
        pm,
        inputs: &inputs,
        curv: Curvatures::new(&mission.exprs, &inputs),
        tname: mission.model.controls[pm.thrust].name.clone(),
        mname: mission.model.states[pm.m].name.clone(),
        errors: Vec::new(),
        items: Vec::new(),
        thrust: None,
        wet_mass: None,
    };
    let mut curvature = Vec::new();
    for (ci, c) in mission.constraints.iter().enumerate() {
        curvature.push(sorting.curv.constraint(&c.expr).ok());
        sorting.constraint(ci, c);
    }
    let (thrust_lo, thrust_hi, thrust_constraint) = sorting.required_thrust_bounds();
    sorting.require_wet_mass();
    let goals = sorting.goals();
    let Sorting {
        errors,
        items,
        wet_mass,
        ..
    } = sorting;
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(LosslessProblem {
        mission: mission.clone(),
        pm,
        gravity,
        mass_rate,
        thrust_lo,
        thrust_hi,
        thrust_constraint,
        wet_mass: wet_mass.unwrap_or(ExprId(0)),
        items,
        goals,
        curvature,
        norm_t: norm_thrust(mission, pm.thrust).unwrap_or(ExprId(0)),
        deps: d,
    })
}

/// The sorting of a recognized point mass's constraints and objectives into lossless
/// [`Item`]s and [`Goal`]s, collecting every reason one cannot be kept.
struct Sorting<'a> {
    mission: &'a Mission,
    d: &'a [Deps],
    pm: PointMass,
    inputs: &'a [Tensor],
    curv: Curvatures<'a>,
    /// The thrust's and the mass's names in the user's model, for messages.
    tname: String,
    mname: String,
    errors: Vec<Diagnostic>,
    items: Vec<Item>,
    /// The thrust bounds `norm(T) in lo .. hi`: (lo, hi, constraint index).
    thrust: Option<(ExprId, ExprId, usize)>,
    /// The fixed initial mass.
    wet_mass: Option<ExprId>,
}

impl Sorting<'_> {
    fn dep(&self, e: ExprId) -> Deps {
        self.d[e.0 as usize]
    }

    /// One user constraint: the thrust bounds, a mass bound, a constraint on the thrust alone
    /// (divided by the mass), or one in r, v and t kept if convex.
    fn constraint(&mut self, ci: usize, c: &Constraint) {
        let sides: Vec<(ExprId, Relation, ExprId)> = match &c.expr {
            ConstraintExpr::Compare { lhs, rel, rhs } => vec![(*lhs, *rel, *rhs)],
            ConstraintExpr::Between { value, lo, hi } => {
                vec![(*value, Relation::Ge, *lo), (*value, Relation::Le, *hi)]
            }
        };
        let all = sides.iter().fold(Deps::default(), |acc, (l, _, r)| {
            let (a, b) = (self.dep(*l), self.dep(*r));
            Deps {
                states: acc.states | a.states | b.states,
                controls: acc.controls | a.controls | b.controls,
                aggregate: acc.aggregate || a.aggregate || b.aggregate,
                ..acc
            }
        });
        if all.aggregate {
            self.errors.push(e0505(
                c.span,
                "`integral`/`rate` constraints are not supported under `convexify lossless`",
                "not expressible in the lossless variables",
            ));
            return;
        }
        if self.thrust_bound(ci, c) {
            return;
        }
        let pm = self.pm;
        let uses_t = all.uses_control(pm.thrust);
        let uses_rv = all.uses_state(pm.r) || all.uses_state(pm.v);
        if all.uses_state(pm.m) {
            self.mass_constraint(ci, c, &sides, uses_t || uses_rv);
        } else if uses_t {
            self.thrust_constraint(ci, c, &sides, uses_rv);
        } else {
            self.state_constraint(ci, c, &sides);
        }
    }

    fn push(
        &mut self,
        ci: usize,
        c: &Constraint,
        side: (ExprId, Relation, ExprId),
        kind: ItemKind,
    ) {
        let (lhs, rel, rhs) = side;
        let once = matches!(c.at, At::Path(_)) && !self.dep(lhs).current && !self.dep(rhs).current;
        self.items.push(Item {
            constraint: ci,
            lhs,
            rel,
            rhs,
            at: c.at,
            once,
            kind,
        });
    }

    /// `norm(T) in lo .. hi`: taken as the thrust bounds (true), or not one (false).
    fn thrust_bound(&mut self, ci: usize, c: &Constraint) -> bool {
        let ConstraintExpr::Between { value, lo, hi } = &c.expr else {
            return false;
        };
        let exprs = &self.mission.exprs;
        let is_norm_t = matches!(exprs.node(*value), Node::Unary(UnaryOp::Norm, a)
            if matches!(exprs.node(*a), Node::Control(i) if *i == self.pm.thrust));
        if !is_norm_t {
            return false;
        }
        let tname = &self.tname;
        if !(self.dep(*lo).is_param() && self.dep(*hi).is_param()) {
            self.errors.push(e0505(
                c.span,
                format!("the thrust bounds `norm({tname}) in a .. b` must be constants or inputs"),
                "bounds depend on the trajectory",
            ));
        } else if !matches!(c.at, At::Path(w) if w == Window::WHOLE) {
            self.errors.push(e0505(
                c.span,
                format!(
                    "the thrust bounds `norm({tname}) in a .. b` must hold over the whole horizon"
                ),
                "a `during` window or an endpoint condition on the thrust bounds is not lossless",
            ));
        } else if self.thrust.is_some() {
            self.errors.push(e0505(
                c.span,
                "a second `norm(T) in a .. b` thrust bound",
                "only one thrust bound is allowed under lossless",
            ));
        } else {
            self.thrust = Some((*lo, *hi, ci));
        }
        true
    }

    /// A constraint in the mass: only constant bounds survive `m = e^z`.
    fn mass_constraint(
        &mut self,
        ci: usize,
        c: &Constraint,
        sides: &[(ExprId, Relation, ExprId)],
        mixed: bool,
    ) {
        let mname = self.mname.clone();
        if mixed {
            self.errors.push(e0505(c.span, format!("this constraint mixes the mass `{mname}` with other variables"), format!("under lossless the mass is e^z; only bounds `{mname} >= …`, `{mname} <= …`, `{mname} = …` are convex")));
            return;
        }
        let mut ok = true;
        for s in sides {
            match mass_bound(self.mission, self.d, self.pm.m, s.0, s.1, s.2) {
                Some((rel, l, r)) => {
                    let exprs = &self.mission.exprs;
                    let initial_fixed = rel == Relation::Eq
                        && (c.at == At::Initial && !matches!(exprs.node(l), Node::Final(_))
                            || matches!(exprs.node(l), Node::Initial(_)));
                    if initial_fixed {
                        self.wet_mass = Some(r);
                    }
                    self.push(ci, c, (l, rel, r), ItemKind::MassBound);
                }
                None => ok = false,
            }
        }
        if !ok {
            self.errors.push(e0505(c.span, format!("the mass `{mname}` enters this constraint other than as a constant bound"), format!("under lossless only `{mname} >= c`, `{mname} <= c`, `{mname} = c` (c constant) can be kept")));
        }
    }

    /// A constraint on the thrust alone, kept when it is homogeneous in T (so that dividing
    /// by the mass gives a cone in u = T/m and σ).
    fn thrust_constraint(
        &mut self,
        ci: usize,
        c: &Constraint,
        sides: &[(ExprId, Relation, ExprId)],
        uses_rv: bool,
    ) {
        let tname = self.tname.clone();
        if uses_rv {
            self.errors.push(e0505(c.span, format!("this constraint mixes the thrust `{tname}` with the position or velocity"), format!("under lossless a constraint on `{tname}` is divided by the mass, which needs it to involve `{tname}` alone")));
            return;
        }
        // Homogeneous in T? Linearize in thrust mode and look for a constant term.
        let env_u = LosslessEnvProbe {
            mission: self.mission,
            pm: self.pm,
            inputs: self.inputs,
        };
        let mut bad: Option<Diagnostic> = None;
        for s in sides {
            match env_u.homogeneous(s.0, s.2) {
                Homog::Yes => {}
                Homog::ConstantTerm => {
                    bad = Some(thrust_alone(self.mission, c.span, s, &tname, self.pm));
                }
                Homog::Nonlinear => {
                    let o = self.curv.constraint(&c.expr).err();
                    bad = Some(match o {
                        Some(o) => nonconvex(c.span, &o.what, o.inside_norm),
                        None => e0505(c.span, format!("this constraint on `{tname}` is not linear in `{tname}` and `norm({tname})`"), "after dividing by the mass it is not a cone in u = T/m and σ"),
                    });
                }
            }
        }
        match bad {
            Some(b) => self.errors.push(b),
            None => {
                for s in sides {
                    self.push(ci, c, *s, ItemKind::ThrustHomogeneous);
                }
            }
        }
    }

    /// A constraint in r, v and t only: kept if convex.
    fn state_constraint(
        &mut self,
        ci: usize,
        c: &Constraint,
        sides: &[(ExprId, Relation, ExprId)],
    ) {
        match self.curv.constraint(&c.expr) {
            Err(o) => self.errors.push(nonconvex(c.span, &o.what, o.inside_norm)),
            Ok(k) => {
                for s in sides {
                    let kind = if k == Curvature::Affine
                        || (self.curv.of(s.0).curvature.is_affine()
                            && self.curv.of(s.2).curvature.is_affine())
                    {
                        ItemKind::Affine
                    } else {
                        ItemKind::Conic
                    };
                    self.push(ci, c, *s, kind);
                }
            }
        }
    }

    /// The thrust bounds, which lossless convexification relaxes: an error without them.
    fn required_thrust_bounds(&mut self) -> (ExprId, ExprId, usize) {
        if let Some(t) = self.thrust {
            return t;
        }
        let tname = &self.tname;
        self.errors.push(e0505(
            self.mission.span,
            format!("`convexify lossless` needs the thrust bounds `norm({tname}) in ρ1 .. ρ2` in `subject to`"),
            "no thrust magnitude bounds in this mission",
        ).with_note("lossless convexification relaxes the nonconvex lower thrust bound ρ1 ≤ ‖T‖ through the slack σ; without both bounds there is nothing to relax"));
        (ExprId(0), ExprId(0), 0)
    }

    /// The wet mass, the Taylor expansion's anchor: an error without it.
    fn require_wet_mass(&mut self) {
        if self.wet_mass.is_some() {
            return;
        }
        let mname = &self.mname;
        self.errors.push(
            e0505(
                self.mission.span,
                format!(
                    "`convexify lossless` needs a fixed initial mass (`initial {{ {mname} = … }}`)"
                ),
                "no initial mass",
            )
            .with_note("the Taylor expansion point z0(t) = ln(m_wet − α ρ2 t) needs the wet mass"),
        );
    }

    /// The objectives: endpoint expressions, affine in the final mass (fuel) or conic in the
    /// other endpoint values.
    fn goals(&mut self) -> Vec<Goal> {
        let (pm, mission) = (self.pm, self.mission);
        let (tname, mname) = (self.tname.clone(), self.mname.clone());
        let mut goals = Vec::new();
        for o in &mission.objectives {
            let dd = self.dep(o.value);
            let uses_m = dd.uses_state(pm.m);
            let uses_other =
                dd.uses_state(pm.r) || dd.uses_state(pm.v) || dd.uses_control(pm.thrust);
            if dd.current || dd.aggregate {
                self.errors.push(e0505(o.span, "under `convexify lossless` an objective must be built from `initial(…)`, `final(…)` and outputs of them", "this objective is not an endpoint expression"));
                continue;
            }
            if let Err(off) = self.curv.objective(o.sense, o.value) {
                self.errors.push(Diagnostic::error("E0402", format!("nonconvex objective: {}", off.what), o.span)
                    .with_label(if o.sense == Sense::Minimize { "a minimized objective must be convex" } else { "a maximized objective must be concave" })
                    .with_help("landing error is `norm(horizontal(final(r)))`; fuel is `initial(m) - final(m)`"));
                continue;
            }
            if uses_m {
                if uses_other || !self.curv.of(o.value).curvature.is_affine() {
                    self.errors.push(e0505(o.span, format!("an objective in the mass `{mname}` must be affine in `final({mname})` alone (like `fuel`)"), "under lossless the mass is e^z"));
                    continue;
                }
                goals.push(Goal::FinalMass {
                    sense: o.sense,
                    value: o.value,
                });
            } else if dd.uses_control(pm.thrust) {
                self.errors.push(e0505(
                    o.span,
                    format!("an objective in the thrust `{tname}` is not supported under lossless"),
                    "use fuel or an endpoint expression",
                ));
            } else {
                goals.push(Goal::Conic {
                    sense: o.sense,
                    value: o.value,
                });
            }
        }
        goals
    }
}

fn norm_thrust(mission: &Mission, thrust: usize) -> Option<ExprId> {
    mission.exprs.iter().find_map(|(id, x)| match &x.node {
        Node::Unary(UnaryOp::Norm, a) if matches!(mission.exprs.node(*a), Node::Control(i) if *i == thrust) => Some(id),
        _ => None,
    })
}

fn nonconvex(span: Span, what: &str, inside_norm: bool) -> Diagnostic {
    if inside_norm {
        Diagnostic::error("E0403", format!("nonconvex expression inside a norm: {what}"), span)
            .with_label("a second-order cone needs an affine expression inside `norm(…)`")
            .with_help("rewrite the argument as an affine expression of the states, or use `convexify successive`")
    } else {
        Diagnostic::error("E0401", format!("nonconvex constraint under `convexify lossless`: {what}"), span)
            .with_label("this constraint is not convex")
            .with_help("only affine equalities, convex `<=` and concave `>=` constraints can be kept; for a nonconvex constraint use `convexify successive`")
    }
}

fn thrust_alone(
    mission: &Mission,
    span: Span,
    s: &(ExprId, Relation, ExprId),
    tname: &str,
    pm: PointMass,
) -> Diagnostic {
    let is_norm_t = |e: ExprId| {
        matches!(mission.exprs.node(e), Node::Unary(UnaryOp::Norm, a)
        if matches!(mission.exprs.node(*a), Node::Control(i) if *i == pm.thrust))
    };
    let lower = (is_norm_t(s.0) && s.1 == Relation::Ge) || (is_norm_t(s.2) && s.1 == Relation::Le);
    let upper = (is_norm_t(s.0) && s.1 == Relation::Le) || (is_norm_t(s.2) && s.1 == Relation::Ge);
    if lower {
        Diagnostic::error("E0401", format!("`norm({tname}) >= …` alone is a nonconvex lower bound"), span)
            .with_label("a minimum thrust magnitude is a nonconvex set (a ball with a hole)")
            .with_help(format!("under lossless it must be part of `norm({tname}) in a .. b` on the thrust of a point-mass model, which is relaxed exactly (Açıkmeşe & Ploen 2007)"))
    } else if upper {
        e0505(
            span,
            format!("`norm({tname}) <= …` alone cannot be expressed in the lossless variables"),
            "an upper bound without a lower bound",
        )
        .with_note(format!("write both bounds as `norm({tname}) in a .. b`"))
    } else {
        e0505(span, format!("this constraint on `{tname}` has a constant term, so it cannot be divided by the mass"), format!("under lossless a constraint on `{tname}` must be homogeneous (like `final({tname}).xy = [0, 0] N` or a pointing cone)"))
    }
}

enum Homog {
    Yes,
    ConstantTerm,
    Nonlinear,
}

struct LosslessEnvProbe<'a> {
    mission: &'a Mission,
    pm: PointMass,
    inputs: &'a [Tensor],
}

impl LosslessEnvProbe<'_> {
    /// Is `l − r` linear in `(T, ‖T‖)` with no constant term? Probed at t = 0, tf = 1.
    fn homogeneous(&self, l: ExprId, r: ExprId) -> Homog {
        let env = Env {
            arena: &self.mission.exprs,
            inputs: self.inputs,
            r: self.pm.r,
            v: self.pm.v,
            m: self.pm.m,
            thrust: self.pm.thrust,
            thrust_as_u: true,
            t: 0.0,
            tf: 1.0,
        };
        let (a, b) = match (
            env.lin(l, super::linear::NodeSel::Current),
            env.lin(r, super::linear::NodeSel::Current),
        ) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(NotAffine::Nonlinear), _) | (_, Err(NotAffine::Nonlinear)) => {
                return Homog::Nonlinear
            }
            _ => return Homog::Nonlinear,
        };
        let constant =
            |x: &Vec<super::linear::Lin>| x.iter().map(|l| l.constant).collect::<Vec<_>>();
        let ca = constant(&a);
        let cb = constant(&b);
        let diff: Vec<f64> = if ca.len() == cb.len() {
            ca.iter().zip(&cb).map(|(p, q)| p - q).collect()
        } else if cb.len() == 1 {
            ca.iter().map(|p| p - cb[0]).collect()
        } else {
            cb.iter().map(|q| ca[0] - q).collect()
        };
        if diff.iter().all(|x| *x == 0.0) {
            Homog::Yes
        } else {
            Homog::ConstantTerm
        }
    }
}
