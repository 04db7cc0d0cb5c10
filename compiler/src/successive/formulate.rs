//! From a checked mission to the data of the SCvx subproblem: normalized constraint rows
//! (exact convex, or linearized), the objective, and the initial reference.
//!
//! Terminology: a *row spec* is one user constraint normalized to `Σ coef·term ≤ 0` (or `= 0`)
//! at a set of nodes. It is *exact* when every term is affine or a positively weighted norm of
//! an affine vector (a second-order cone; glide slope, gimbal, tilt in its convex form,
//! `norm(w) <= ω_max`, the thrust upper bound); otherwise every term is linearized about the
//! reference by first-order Taylor (Mao, Szmuk & Açıkmeşe 2016; the thrust lower bound becomes
//! `ūᵀu/‖ū‖ ≥ T_min`, Szmuk & Açıkmeşe 2018 Eq. 30) and gets a penalized buffer.

use std::collections::HashMap;

use dsl::{Diagnostic, Span};

use super::pieces::{split_terms, Analysis, Ctx, PieceError, Rewriter, Term};
use crate::analysis::deps;
use crate::analysis::eval::{eval, eval_fixed, fixed_scalar, Point};
use crate::ir::{
    At, BinaryOp, ConstraintExpr, ExprId, Mission, Node, Relation, Sense, Shape, Tensor,
    TimeOfFlight, UnaryOp,
};

use runtime::dynamics::TapeDynamics;
use runtime::successive::reference::{hover, line_states, Ends};
pub use runtime::successive::{Formulation, ObjectiveSpec, PTerm, RowNodes, RowSpec, StageBound};

fn error(code: &'static str, message: String, span: Span) -> Diagnostic {
    Diagnostic::error(code, message, span)
}

fn piece_error(e: PieceError, span: Span) -> Diagnostic {
    if let PieceError::Integral(_) = e {
        return error(
            "E0404",
            format!("this cannot be written for successive convexification: {e}"),
            span,
        )
        .with_help("write the integral as a term of a sum, e.g. `integral(norm(T)) <= 300 kN*s` or `2 * integral(a) <= final(b)`");
    }
    error(
        "E0401",
        format!("this cannot be written for successive convexification: {e}"),
        span,
    )
}

struct Pieces {
    ids: Vec<ExprId>,
    index: HashMap<ExprId, usize>,
}

impl Pieces {
    fn add(&mut self, e: ExprId) -> usize {
        if let Some(&i) = self.index.get(&e) {
            return i;
        }
        self.ids.push(e);
        self.index.insert(e, self.ids.len() - 1);
        self.ids.len() - 1
    }
}

/// One side of a user constraint, rewritten (phase 1), normalized to `lhs − rhs ≤ 0` (or `= 0`).
struct Raw {
    constraint: usize,
    eq: bool,
    lhs: ExprId,
    rhs: ExprId,
    at: At,
    /// `(weight, integrand)` of every `integral` of `lhs − rhs`.
    integrals: Vec<(f64, ExprId)>,
}

/// One lexicographic stage's objective, rewritten: (tf weight, endpoint terms, integrands),
/// its sign and span.
type StageRaw = (ObjectiveParts, f64, Span);

/// Builds the formulation for `nodes` nodes. `tf` is the reference time of flight (the guess
/// under free time), used for windows in seconds.
///
/// Phase 1 rewrites every constraint side and every stage's objective leaves on the pieces'
/// arena ([`Rewriter`]); phase 2 splits them into terms, decides which rows are exact cones
/// and which are linearized (`row_spec`), and collects the pieces into one tape.
pub fn formulate(
    mission: &Mission,
    inputs: &[Tensor],
    nodes: usize,
    tf: f64,
) -> Result<Formulation, Vec<Diagnostic>> {
    formulate_with_rules(mission, inputs, nodes, tf).map(|(form, _)| form)
}

/// [`formulate`], with the rule of each row spec's node set ([`RowNodes`], in the rows'
/// order): what makes the rows at another node count and tf (`rule.at(nodes, tf)` is the
/// row's `nodes` here).
pub fn formulate_with_rules(
    mission: &Mission,
    inputs: &[Tensor],
    nodes: usize,
    tf: f64,
) -> Result<(Formulation, Vec<RowNodes>), Vec<Diagnostic>> {
    let mut rw = Rewriter::new(mission);
    let mut diags = Vec::new();
    let dps = deps::all(&mission.exprs);
    let raws = rewrite_constraints(mission, inputs, &dps, &mut rw, &mut diags);
    let stage_raws = rewrite_objectives(mission, inputs, &dps, &mut rw, &mut diags);
    if !diags.is_empty() {
        return Err(diags);
    }
    // Phase 2: split into terms on the rewritten arena.
    let s = mission.model.states.len();
    let cn = mission.model.controls.len();
    let mut pieces = Pieces {
        ids: Vec::new(),
        index: HashMap::new(),
    };
    let mut an = Analysis::new(&rw.arena, s, cn);
    let (rows, rules): (Vec<RowSpec>, Vec<RowNodes>) = raws
        .iter()
        .map(|raw| row_spec(&mut an, &rw, inputs, raw, &mut pieces, nodes, tf))
        .unzip();
    let stages = objective_specs(&mut an, inputs, &stage_raws, &mut pieces, &mut diags);
    let (Some(stages), true) = (stages, diags.is_empty()) else {
        return Err(diags);
    };
    let spec = stages.first().cloned().unwrap_or(ObjectiveSpec {
        sign: 1.0,
        ..ObjectiveSpec::default()
    });
    let (free_time, tf_bounds) = match mission.horizon.time {
        TimeOfFlight::Free { bounds, .. } => (true, bounds),
        _ => (false, None),
    };
    drop(an);
    let mut dynamics = Analysis::new(&mission.exprs, s, cn);
    let dynamics_affine = mission.model.dynamics.iter().all(|&e| dynamics.affine(e));
    let tape = super::pieces::build(&mut rw, mission, &pieces.ids)
        .map_err(|e| vec![piece_error(e, mission.span)])?;
    let form = Formulation {
        tape,
        rows,
        objective: spec,
        stages,
        stage_bounds: Vec::new(),
        nodes,
        free_time,
        tf,
        tf_bounds,
        dynamics_affine,
    };
    Ok((form, rules))
}

/// Phase 1 for the constraints: each side of each constraint (a `Between` is two) rewritten
/// and normalized to `lhs − rhs ≤ 0` (or `= 0`); a side that cannot be written is a
/// diagnostic on its constraint.
fn rewrite_constraints(
    mission: &Mission,
    inputs: &[Tensor],
    dps: &[deps::Deps],
    rw: &mut Rewriter,
    diags: &mut Vec<Diagnostic>,
) -> Vec<Raw> {
    let mut raws: Vec<Raw> = Vec::new();
    for (ci, c) in mission.constraints.iter().enumerate() {
        let mut sides: Vec<(ExprId, Relation, ExprId)> = Vec::new();
        match c.expr {
            ConstraintExpr::Compare { lhs, rel, rhs } => sides.push((lhs, rel, rhs)),
            ConstraintExpr::Between { value, lo, hi } => {
                sides.push((value, Relation::Le, hi));
                sides.push((value, Relation::Ge, lo));
            }
        }
        for (lhs, rel, rhs) in sides {
            // Normalize to lhs − rhs ≤ 0 (or = 0).
            let (lhs, rhs) = if rel == Relation::Ge {
                (rhs, lhs)
            } else {
                (lhs, rhs)
            };
            let mut integrals = Vec::new();
            let l = rw.rewrite_sum(lhs, inputs, dps, 1.0, &mut integrals);
            let r = rw.rewrite_sum(rhs, inputs, dps, -1.0, &mut integrals);
            let (lhs, rhs) = match (l, r) {
                (Ok(l), Ok(r)) => (l, r),
                (Err(e), _) | (_, Err(e)) => {
                    diags.push(piece_error(e, c.span));
                    continue;
                }
            };
            raws.push(Raw {
                constraint: ci,
                eq: rel == Relation::Eq,
                lhs,
                rhs,
                at: c.at,
                integrals,
            });
        }
    }
    raws
}

/// Phase 1 for the objectives: every lexicographic stage split into tf, endpoint and integral
/// parts (E0402 when it is not such a sum) and its leaves rewritten.
fn rewrite_objectives(
    mission: &Mission,
    inputs: &[Tensor],
    dps: &[deps::Deps],
    rw: &mut Rewriter,
    diags: &mut Vec<Diagnostic>,
) -> Vec<StageRaw> {
    let mut stage_raws: Vec<StageRaw> = Vec::new();
    for o in &mission.objectives {
        let mut obj_raw: ObjectiveParts = (0.0, Vec::new(), Vec::new());
        let sign = if o.sense == Sense::Minimize {
            1.0
        } else {
            -1.0
        };
        if !objective_split(mission, dps, inputs, o.value, sign, &mut obj_raw) {
            diags.push(
                error(
                    "E0402",
                    "the objective is not a sum of tf, endpoint terms and integrals with constant weights".into(),
                    o.span,
                )
                .with_help("successive convexification minimizes e.g. `tf`, `fuel`, `integral(norm(T))`, `-final(m)`"),
            );
        }
        let mut endpoint_rw = Vec::new();
        for &(c, e) in &obj_raw.1 {
            match rw.rewrite(e, Ctx::Cur) {
                Ok(r) => endpoint_rw.push((c, r)),
                Err(err) => diags.push(piece_error(err, o.span)),
            }
        }
        let mut integral_rw = Vec::new();
        for &(c, e) in &obj_raw.2 {
            match rw.rewrite(e, Ctx::Cur) {
                Ok(r) => integral_rw.push((c, r)),
                Err(err) => diags.push(piece_error(err, o.span)),
            }
        }
        stage_raws.push(((obj_raw.0, endpoint_rw, integral_rw), sign, o.span));
    }
    stage_raws
}

/// Phase 2 for one constraint side: its terms and integrands split; exact (a cone, kept as
/// written) when every term is affine or a positively weighted norm and an equality has no
/// norm, else linearized — the split terms, or the whole sides when they do not split; the
/// nodes it holds at (its window; a constraint reading the next node stops one short).
fn row_spec(
    an: &mut Analysis,
    rw: &Rewriter,
    inputs: &[Tensor],
    raw: &Raw,
    pieces: &mut Pieces,
    nodes: usize,
    tf: f64,
) -> (RowSpec, RowNodes) {
    let mut terms: Vec<Term> = Vec::new();
    let mut iterms: Vec<Term> = Vec::new();
    let ok = split_terms(an, inputs, raw.lhs, 1.0, &mut terms)
        && split_terms(an, inputs, raw.rhs, -1.0, &mut terms);
    let iok = raw
        .integrals
        .iter()
        .all(|&(c, g)| split_terms(an, inputs, g, c, &mut iterms));
    let convex = |ts: &[Term]| {
        !(raw.eq && ts.iter().any(|t| t.norm_of.is_some()))
            && ts.iter().all(|t| t.norm_of.is_none() || t.coef > 0.0)
    };
    let all_terms: Vec<Term> = terms.iter().chain(&iterms).copied().collect();
    let exact = ok && iok && convex(&all_terms);
    // Integrands: split into cones when exact, else the split terms (or whole integrands)
    // linearized.
    let integral: Vec<PTerm> = if iok {
        iterms
            .iter()
            .map(|t| PTerm {
                coef: t.coef,
                piece: pieces.add(if exact {
                    t.norm_of.unwrap_or(t.expr)
                } else {
                    t.expr
                }),
                norm: exact && t.norm_of.is_some(),
            })
            .collect()
    } else {
        raw.integrals
            .iter()
            .map(|&(c, g)| PTerm {
                coef: c,
                piece: pieces.add(g),
                norm: false,
            })
            .collect()
    };
    let pterms: Vec<PTerm> = if exact {
        terms
            .iter()
            .map(|t| PTerm {
                coef: t.coef,
                piece: pieces.add(t.norm_of.unwrap_or(t.expr)),
                norm: t.norm_of.is_some(),
            })
            .collect()
    } else if ok {
        terms
            .iter()
            .map(|t| PTerm {
                coef: t.coef,
                piece: pieces.add(t.expr),
                norm: false,
            })
            .collect()
    } else {
        vec![
            PTerm {
                coef: 1.0,
                piece: pieces.add(raw.lhs),
                norm: false,
            },
            PTerm {
                coef: -1.0,
                piece: pieces.add(raw.rhs),
                norm: false,
            },
        ]
    };
    let rows_n = pterms
        .iter()
        .chain(&integral)
        .filter(|t| !t.norm)
        .map(|t| rw.arena.shape(pieces.ids[t.piece]).len())
        .max()
        .unwrap_or(1)
        .max(1);
    let ul = an.uses(raw.lhs);
    let ur = an.uses(raw.rhs);
    let nodewise = ul.nodewise() || ur.nodewise();
    let uses_next = ul.contexts[Ctx::Next as usize] || ur.contexts[Ctx::Next as usize];
    let rule = match raw.at {
        At::Initial => RowNodes::First,
        At::Final => RowNodes::Last,
        At::Path(window) if nodewise => RowNodes::Window {
            window,
            next: uses_next,
        },
        At::Path(_) => RowNodes::First,
    };
    let spec = RowSpec {
        constraint: raw.constraint,
        eq: raw.eq,
        terms: pterms,
        exact,
        nodes: rule.at(nodes, tf),
        rows: rows_n,
        integral,
    };
    (spec, rule)
}

/// Phase 2 for the objectives: every stage's endpoint terms and integrands split (E0402 on a
/// nonconvex term). `None` when a stage failed (its diagnostic pushed).
fn objective_specs(
    an: &mut Analysis,
    inputs: &[Tensor],
    stage_raws: &[StageRaw],
    pieces: &mut Pieces,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<ObjectiveSpec>> {
    let mut objective_terms =
        |list: &[(f64, ExprId)], what: &str, span: Span| -> Option<Vec<PTerm>> {
            let mut out = Vec::new();
            for &(c, e) in list {
                let mut terms = Vec::new();
                if !split_terms(an, inputs, e, c, &mut terms)
                    || terms.iter().any(|t| t.norm_of.is_some() && t.coef < 0.0)
                {
                    diags.push(error(
                        "E0402",
                        format!("nonconvex {what} term in the objective"),
                        span,
                    ));
                    return None;
                }
                out.extend(terms.iter().map(|t| PTerm {
                    coef: t.coef,
                    piece: pieces.add(t.norm_of.unwrap_or(t.expr)),
                    norm: t.norm_of.is_some(),
                }));
            }
            Some(out)
        };
    let mut stages = Vec::new();
    for ((sigma, endpoint_rw, integral_rw), sign, span) in stage_raws {
        let endpoint = objective_terms(endpoint_rw, "endpoint", *span);
        let integral = objective_terms(integral_rw, "integrand", *span);
        if let (Some(endpoint), Some(integral)) = (endpoint, integral) {
            stages.push(ObjectiveSpec {
                sigma: *sigma,
                endpoint,
                integral,
                sign: *sign,
            });
        }
    }
    (stages.len() == stage_raws.len()).then_some(stages)
}

/// `(tf weight, endpoint terms, integrands)` of an objective, before rewriting.
type ObjectiveParts = (f64, Vec<(f64, ExprId)>, Vec<(f64, ExprId)>);

/// Splits the objective `coef · e` into `tf`, endpoint and integral parts.
fn objective_split(
    mission: &Mission,
    dps: &[deps::Deps],
    inputs: &[Tensor],
    e: ExprId,
    coef: f64,
    out: &mut ObjectiveParts,
) -> bool {
    let arena = &mission.exprs;
    let param = |x: ExprId| -> Option<f64> {
        let d = dps.get(x.0 as usize)?;
        if !d.is_param() || arena.shape(x) != Shape::Scalar {
            return None;
        }
        eval_fixed(arena, x, inputs)?.data.first().copied()
    };
    let d = dps.get(e.0 as usize).copied().unwrap_or_default();
    if d.is_param() {
        return true; // a constant does not change the minimizer
    }
    match arena.node(e).clone() {
        Node::FinalTime => {
            out.0 += coef;
            true
        }
        Node::Integral(a) => {
            out.2.push((coef, a));
            true
        }
        Node::Binary(BinaryOp::Add, a, b) => {
            objective_split(mission, dps, inputs, a, coef, out)
                && objective_split(mission, dps, inputs, b, coef, out)
        }
        Node::Binary(BinaryOp::Sub, a, b) => {
            objective_split(mission, dps, inputs, a, coef, out)
                && objective_split(mission, dps, inputs, b, -coef, out)
        }
        Node::Unary(UnaryOp::Neg, a) => objective_split(mission, dps, inputs, a, -coef, out),
        Node::Binary(BinaryOp::Mul, a, b) => {
            if let Some(k) = param(a) {
                objective_split(mission, dps, inputs, b, coef * k, out)
            } else if let Some(k) = param(b) {
                objective_split(mission, dps, inputs, a, coef * k, out)
            } else {
                false
            }
        }
        Node::Binary(BinaryOp::Div, a, b) => match param(b) {
            Some(k) if k != 0.0 => objective_split(mission, dps, inputs, a, coef / k, out),
            _ => false,
        },
        _ if !d.current && !d.aggregate && !d.tf && !d.time => {
            out.1.push((coef, e));
            true
        }
        _ => false,
    }
}

/// The tf of the reference and the node count. Under `time = search(a .. b)` (each tf of the
/// search is its own fixed-tf solve, [`super::search`]) the top of the bracket: the most nodes
/// the search can visit, where the grid's cap binds.
#[allow(clippy::result_large_err)]
pub fn horizon(mission: &Mission) -> Result<(f64, usize), Diagnostic> {
    let guess_tf = mission.guess.iter().find(|g| g.0 == "tf").and_then(|g| {
        crate::analysis::eval::eval_const(&mission.exprs, g.1).and_then(|t| t.data.first().copied())
    });
    let tf = match mission.horizon.time {
        TimeOfFlight::Fixed(tf) => tf,
        TimeOfFlight::Free { guess, .. } => guess_tf.unwrap_or(guess),
        TimeOfFlight::Search { hi, .. } => hi,
    };
    if !(tf.is_finite() && tf > 0.0) {
        return Err(error(
            "E0311",
            format!("the time of flight must be positive, found {tf}"),
            mission.horizon.span,
        ));
    }
    let nodes = crate::discretize::node_count(mission.horizon.grid, tf);
    Ok((tf, nodes))
}

/// Value of a state at the first or last node when a condition fixes it (`r = r0`), else a bound
/// (`m >= 1`), else `None`.
fn end_value(mission: &Mission, inputs: &[Tensor], state: usize, final_: bool) -> Option<Vec<f64>> {
    let want = if final_ { At::Final } else { At::Initial };
    let mut bound = None;
    for c in &mission.constraints {
        if c.at != want {
            continue;
        }
        let ConstraintExpr::Compare { lhs, rel, rhs } = c.expr else {
            continue;
        };
        if *mission.exprs.node(lhs) != Node::State(state) {
            continue;
        }
        let Some(v) = eval_fixed(&mission.exprs, rhs, inputs) else {
            continue;
        };
        let len = mission.model.states[state].shape.len();
        let data = if v.data.len() == len {
            v.data
        } else if v.data.len() == 1 {
            vec![v.data[0]; len]
        } else {
            continue;
        };
        if rel == Relation::Eq {
            return Some(data);
        }
        bound = Some(data);
    }
    bound
}

/// The initial reference: states on a straight line between the initial and final conditions
/// (a state fixed at one end only is constant; a 4-vector fixed nowhere is the identity
/// quaternion), controls hovering (zeroing the `der` of every state that is the `der` of
/// another, i.e. the velocities), then overridden by the `guess { … }` block.
#[allow(clippy::result_large_err)]
pub fn initial_reference(
    mission: &Mission,
    inputs: &[Tensor],
    dynamics: &runtime::tape::DynamicsTape,
    params: &[f64],
    nodes: usize,
    tf: f64,
) -> Result<(Vec<f64>, Vec<f64>), Diagnostic> {
    let model = &mission.model;
    let n = dynamics.n_x();
    let m = dynamics.n_u();
    let ends: Vec<Ends> = (0..dynamics.states().len())
        .map(|i| Ends {
            initial: end_value(mission, inputs, i, false),
            last: end_value(mission, inputs, i, true),
        })
        .collect();
    let mut x = line_states(dynamics.states(), &ends, n, nodes);
    let guessed = |name: &str| mission.guess.iter().find(|g| g.0 == name);
    // Guessed states first (the hover controls depend on them).
    let eval_guess = |e: ExprId, k: usize, len: usize| -> Result<Vec<f64>, Diagnostic> {
        let t = tf * k as f64 / (nodes - 1) as f64;
        let at = Point {
            t,
            tf,
            inputs,
            ..Point::EMPTY
        };
        let span = mission
            .guess
            .iter()
            .find(|g| g.1 == e)
            .map_or(mission.span, |g| g.2);
        let v = eval(&mission.exprs, e, &at).map_err(|_| {
            error(
                "E0311",
                "a guess may use constants, inputs, `t`, `tau` and `tf` only".into(),
                span,
            )
        })?;
        if v.data.len() != len {
            return Err(error(
                "E0311",
                format!("the guess has {} components, expected {len}", v.data.len()),
                span,
            ));
        }
        Ok(v.data)
    };
    for (i, block) in dynamics.states().iter().enumerate() {
        if let Some(g) = guessed(&model.states[i].name) {
            for k in 0..nodes {
                let v = eval_guess(g.1, k, block.len)?;
                x[k * n + block.offset..k * n + block.offset + block.len].copy_from_slice(&v);
            }
        }
    }
    // The velocity-like states: those that are the `der` of another.
    let rows: Vec<usize> = dynamics
        .states()
        .iter()
        .enumerate()
        .filter(|&(j, _)| {
            model
                .dynamics
                .iter()
                .any(|&d| *mission.exprs.node(d) == Node::State(j))
        })
        .flat_map(|(_, b)| b.offset..b.offset + b.len)
        .collect();
    let (mut u, steered) = hover(
        &mut TapeDynamics::new(dynamics),
        &rows,
        params,
        &x,
        nodes,
        tf,
    );
    // A scalar control the hover cannot use (a throttle or slack no velocity needs) starts
    // inside its path bounds: the hover's near-zero start may violate them by the control's
    // whole magnitude, and it gives the subproblem no scale for the control.
    for (i, block) in dynamics.controls().iter().enumerate() {
        if block.len == 1 && !steered[block.offset] {
            if let Some(v) = bounded_start(mission, inputs, i) {
                (0..nodes).for_each(|k| u[k * m + block.offset] = v);
            }
        }
    }
    for (i, block) in dynamics.controls().iter().enumerate() {
        if let Some(g) = guessed(&model.controls[i].name) {
            for k in 0..nodes {
                let v = eval_guess(g.1, k, block.len)?;
                u[k * m + block.offset..k * m + block.offset + block.len].copy_from_slice(&v);
            }
        }
    }
    Ok((x, u))
}

/// A start value for scalar control `control` inside the constant bounds of the mission's
/// path constraints on it (`c in lo .. hi`, `c >= lo`, `c <= hi`): the midpoint of two
/// bounds, else the one bound; `None` without bounds.
fn bounded_start(mission: &Mission, inputs: &[Tensor], control: usize) -> Option<f64> {
    let a = &mission.exprs;
    let is_control = |e: ExprId| matches!(a.node(e), Node::Control(c) if *c == control);
    let constant = |e: ExprId| fixed_scalar(a, e, inputs);
    let (mut lo, mut hi) = (None::<f64>, None::<f64>);
    for con in mission
        .constraints
        .iter()
        .filter(|c| matches!(c.at, At::Path(_)))
    {
        match &con.expr {
            ConstraintExpr::Between {
                value,
                lo: l,
                hi: h,
            } if is_control(*value) => {
                lo = constant(*l).or(lo);
                hi = constant(*h).or(hi);
            }
            ConstraintExpr::Compare { lhs, rel, rhs } => {
                let (c, rel) = if is_control(*lhs) {
                    (constant(*rhs), *rel)
                } else if is_control(*rhs) {
                    (constant(*lhs), rel.flipped())
                } else {
                    continue;
                };
                match rel {
                    Relation::Ge => lo = c.or(lo),
                    Relation::Le => hi = c.or(hi),
                    Relation::Eq => return c,
                }
            }
            _ => {}
        }
    }
    match (lo, hi) {
        (Some(l), Some(h)) => Some(0.5 * (l + h)),
        (l, h) => l.or(h),
    }
}
