//! Post-solve checks on the physical trajectory: lossless relaxation tightness, the largest
//! violation of the user's constraints at the nodes, and the dynamics residual of an RK4
//! propagation of the model's own `der` equations.

use dsl::Diagnostic;
use runtime::{propagate, Hold, PropagateOptions, Shooting};

use super::NodeData;
use crate::convexify::deps::Deps;
use crate::convexify::endpoint::{eval_at, Nodes};
use crate::convexify::lossless::{LosslessProblem, Params};
use crate::discretize::in_window;
use crate::eval::{eval, Point};
use crate::ir::{At, ConstraintExpr, ExprId, Relation, Tensor};

/// A node is tight when `σ − ‖u‖ ≤ TIGHTNESS_TOLERANCE · σ`.
pub const TIGHTNESS_TOLERANCE: f64 = 1e-4;

/// A user constraint holds at a node when it is violated by at most this, relative to the
/// magnitude of its sides on the trajectory (floored by the trajectory's own magnitude in the
/// constraint's dimension). The solver's tolerances are 1e-8 on the scaled program; mapped back
/// (m = e^z, T = u·m) the published cases stay below 2e-7 of it, solutions with the exponential
/// cone below 2e-6 (a loose relaxation violates the thrust bounds by percent).
pub const CONSTRAINT_TOLERANCE: f64 = 1e-5;

/// The dynamics hold when RK4 (5 substeps, thrust linear between nodes) of the model's own
/// `der` equations from every node ends within this of the next node, relative to each state's
/// magnitude. The trapezoid's own error at `step = 1 s` is ≈ 1e-5 on the published cases; a
/// loose relaxation burns σ·m of thrust's worth of fuel instead of ‖T‖ and shows here.
pub const DYNAMICS_TOLERANCE: f64 = 1e-2;

/// A user constraint that does not hold at some nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Violated {
    /// Index into `Mission::constraints`.
    pub constraint: usize,
    /// The nodes where it is violated beyond [`CONSTRAINT_TOLERANCE`], increasing.
    pub nodes: Vec<usize>,
    /// The largest violation, SI, at `worst_node`, and relative (see [`CONSTRAINT_TOLERANCE`]).
    pub worst: f64,
    pub worst_relative: f64,
    pub worst_node: usize,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Checks {
    /// `(σ_k − ‖u_k‖) / σ_k` at every node.
    pub relaxation_gap: Vec<f64>,
    /// Nodes where the relaxation is not tight (part of E0606).
    pub loose_nodes: Vec<usize>,
    /// Largest violation of a user constraint at its nodes, SI, and relative to the
    /// constraint's magnitude over the trajectory.
    pub max_violation: f64,
    pub max_violation_relative: f64,
    /// The constraint with the largest relative violation.
    pub worst_constraint: Option<usize>,
    /// Every constraint violated beyond [`CONSTRAINT_TOLERANCE`] at some node.
    pub violated: Vec<Violated>,
    /// Largest per-interval defect of an RK4 propagation (multiple shooting, thrust linear
    /// between nodes), SI, and relative to each state's magnitude.
    pub dynamics_residual: f64,
    pub dynamics_relative: f64,
    /// The state (index into `Model::states`) and the interval's end node of the largest
    /// relative defect.
    pub dynamics_worst: Option<(usize, usize)>,
    /// Time spent in the constraint checks and in the propagation, ms.
    pub constraints_ms: f64,
    pub propagation_ms: f64,
}

impl Checks {
    /// The user's constraints hold at the nodes, the relaxation is tight (so that the mass
    /// follows the model's `der m = −α‖T‖` at every node) and the dynamics residual is small.
    pub fn holds(&self) -> bool {
        self.violated.is_empty() && self.loose_nodes.is_empty() && self.dynamics_hold()
    }

    /// The RK4 residual is within [`DYNAMICS_TOLERANCE`] (not NaN: a propagation that failed
    /// does not hold).
    pub fn dynamics_hold(&self) -> bool {
        self.dynamics_relative <= DYNAMICS_TOLERANCE
    }

    /// Every node where some constraint is violated or the relaxation is loose, increasing;
    /// the dynamics' worst node when only the propagation fails.
    pub fn violated_nodes(&self) -> Vec<usize> {
        let mut ks: Vec<usize> = self
            .violated
            .iter()
            .flat_map(|v| v.nodes.iter().copied())
            .chain(self.loose_nodes.iter().copied())
            .collect();
        if ks.is_empty() && !self.dynamics_hold() {
            ks.extend(self.dynamics_worst.map(|w| w.1));
        }
        ks.sort_unstable();
        ks.dedup();
        ks
    }
}

#[allow(clippy::too_many_arguments)]
pub fn run(
    lp: &LosslessProblem,
    dps: &[Deps],
    d: &NodeData,
    states: &[Vec<Tensor>],
    controls: &[Vec<Tensor>],
    tf: f64,
    inputs: &[Tensor],
    _p: &Params,
) -> Checks {
    let mut c = Checks::default();
    let n = d.t.len();
    for k in 0..n {
        let nu = d.u[k].iter().map(|x| x * x).sum::<f64>().sqrt();
        let gap = (d.sigma[k] - nu) / d.sigma[k].abs().max(1e-12);
        c.relaxation_gap.push(gap);
        if gap > TIGHTNESS_TOLERANCE {
            c.loose_nodes.push(k);
        }
    }
    let t_constraints = std::time::Instant::now();
    let nodes = Nodes {
        states,
        controls,
        times: &d.t,
        tf,
        inputs,
    };
    let ms = &lp.mission;
    let at = |e: ExprId, k: usize| eval_at(&ms.exprs, dps, e, &nodes, k).ok();
    for (ci, con) in ms.constraints.iter().enumerate() {
        let sides: Vec<(ExprId, Relation, ExprId)> = match &con.expr {
            ConstraintExpr::Compare { lhs, rel, rhs } => vec![(*lhs, *rel, *rhs)],
            ConstraintExpr::Between { value, lo, hi } => {
                vec![(*value, Relation::Ge, *lo), (*value, Relation::Le, *hi)]
            }
        };
        let ks: Vec<usize> = match con.at {
            At::Initial => vec![0],
            At::Final => vec![n - 1],
            At::Path(w) => (0..n).filter(|&k| in_window(w, k, n, tf)).collect(),
        };
        let mut found = Violated {
            constraint: ci,
            nodes: Vec::new(),
            worst: 0.0,
            worst_relative: 0.0,
            worst_node: 0,
        };
        for (l, rel, r) in sides {
            // Magnitude of both sides over the whole trajectory.
            let mut scale = 0.0f64;
            for k in 0..n {
                for e in [l, r] {
                    if let Some(t) = at(e, k) {
                        scale = t.data.iter().fold(scale, |a, x| a.max(x.abs()));
                    }
                }
            }
            // Floor: the trajectory's own magnitude in the constraint's dimension (so that
            // `final(T).xy = 0` is measured against the thrust, `final r = 0` against ‖r‖).
            let dim = ms.exprs.get(l).dim;
            let scale = scale.max(characteristic(dim, d));
            let scale = if scale > 0.0 { scale } else { 1.0 };
            for &k in &ks {
                let (Some(a), Some(b)) = (at(l, k), at(r, k)) else {
                    continue;
                };
                let len = a.data.len().max(b.data.len());
                for i in 0..len {
                    let x = a.data[if a.data.len() == 1 { 0 } else { i }];
                    let y = b.data[if b.data.len() == 1 { 0 } else { i }];
                    let v = match rel {
                        Relation::Eq => (x - y).abs(),
                        Relation::Le => (x - y).max(0.0),
                        Relation::Ge => (y - x).max(0.0),
                    };
                    let v = if v.is_nan() { f64::INFINITY } else { v };
                    c.max_violation = c.max_violation.max(v);
                    if v / scale > c.max_violation_relative {
                        c.max_violation_relative = v / scale;
                        c.worst_constraint = Some(ci);
                    }
                    if v / scale > CONSTRAINT_TOLERANCE {
                        if found.nodes.last() != Some(&k) {
                            found.nodes.push(k);
                        }
                        if v / scale > found.worst_relative {
                            found.worst = v;
                            found.worst_relative = v / scale;
                            found.worst_node = k;
                        }
                    }
                }
            }
        }
        if !found.nodes.is_empty() {
            found.nodes.sort_unstable();
            found.nodes.dedup();
            c.violated.push(found);
        }
    }
    c.constraints_ms = t_constraints.elapsed().as_secs_f64() * 1e3;
    let t_prop = std::time::Instant::now();
    // RK4 of the model's der equations, the thrust linear between nodes.
    let model = &ms.model;
    let sizes: Vec<usize> = model.states.iter().map(|s| s.shape.len()).collect();
    let nx: usize = sizes.iter().sum();
    let cs: Vec<usize> = model.controls.iter().map(|s| s.shape.len()).collect();
    let nu: usize = cs.iter().sum();
    let flat = |v: &[Vec<Tensor>]| {
        v.iter()
            .flat_map(|row| row.iter().flat_map(|t| t.data.iter().copied()))
            .collect::<Vec<f64>>()
    };
    let x = flat(states);
    let u = flat(controls);
    let split = |buf: &[f64], shapes: &[crate::ir::Var]| -> Vec<Tensor> {
        let mut out = Vec::with_capacity(shapes.len());
        let mut o = 0;
        for s in shapes {
            let len = s.shape.len();
            out.push(Tensor {
                shape: s.shape,
                data: buf[o..o + len].to_vec(),
            });
            o += len;
        }
        out
    };
    let opts = PropagateOptions {
        hold: Hold::Foh,
        shooting: Shooting::Multiple,
        substeps: 5,
    };
    let prop = propagate(&d.t, &x, nx, &u, nu, &opts, |t, xs, us, dx| {
        let st = split(xs, &model.states);
        let ct = split(us, &model.controls);
        let p = Point {
            states: &st,
            controls: &ct,
            t,
            tf,
            inputs,
        };
        let mut o = 0;
        for (i, e) in model.dynamics.iter().enumerate() {
            let len = sizes[i];
            match eval(&ms.exprs, *e, &p) {
                Ok(v) if v.data.len() == len => dx[o..o + len].copy_from_slice(&v.data),
                _ => dx[o..o + len].iter_mut().for_each(|y| *y = f64::NAN),
            }
            o += len;
        }
    });
    if let Ok(p) = prop {
        c.dynamics_residual = p.max_residual;
        // Relative: each state's defect over that state's largest magnitude on the trajectory.
        let mut offs = 0;
        for (state, &len) in sizes.iter().enumerate() {
            let mut mag = 0.0f64;
            let mut worst = (0.0f64, 0);
            for k in 0..n {
                for i in 0..len {
                    let j = k * nx + offs + i;
                    mag = mag.max(x[j].abs());
                    let e = (p.states[j] - x[j]).abs();
                    if k > 0 && (e > worst.0 || e.is_nan()) {
                        worst = (if e.is_nan() { f64::INFINITY } else { e }, k);
                    }
                }
            }
            if mag > 0.0 && worst.0 / mag > c.dynamics_relative {
                c.dynamics_relative = worst.0 / mag;
                c.dynamics_worst = Some((state, worst.1));
            }
            offs += len;
        }
    } else {
        c.dynamics_residual = f64::NAN;
        c.dynamics_relative = f64::NAN;
    }
    c.propagation_ms = t_prop.elapsed().as_secs_f64() * 1e3;
    c
}

/// The largest magnitude of a quantity of dimension `dim` on the trajectory (0 if none).
fn characteristic(dim: crate::ir::Dim, d: &NodeData) -> f64 {
    let max3 = |x: &[[f64; 3]]| {
        x.iter()
            .map(|a| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
            .fold(0.0, f64::max)
    };
    match (dim.length, dim.mass, dim.time) {
        (1, 0, 0) => max3(&d.r),
        (1, 0, -1) => max3(&d.v),
        (0, 1, 0) => d.m.iter().copied().fold(0.0, f64::max),
        (1, 1, -2) => max3(&d.thrust),
        (1, 0, -2) => max3(&d.u),
        _ => 0.0,
    }
}

/// E0606: the lossless solution is not a trajectory of the mission: it violates the user's
/// constraints at some nodes, or its relaxation `‖u‖ ≤ σ` is loose (there the mass follows
/// `−α σ m`, not the model's `−α ‖T‖`: what W0601 used to report), or the model's dynamics
/// propagated from the nodes do not reach the next ones. Status `inaccurate`. Names each
/// violated constraint by its span with the nodes and the size of the violation.
pub fn e0606(lp: &LosslessProblem, c: &Checks, d: &NodeData) -> Diagnostic {
    let ms = &lp.mission;
    let span_of = |ci: usize| ms.constraints.get(ci).map_or(ms.span, |c| c.span);
    let mut worst: Vec<&Violated> = c.violated.iter().collect();
    worst.sort_by(|a, b| b.worst_relative.total_cmp(&a.worst_relative));
    let nodes = c.violated_nodes();
    let tname = &ms.model.controls[lp.pm.thrust].name;
    let mname = &ms.model.states[lp.pm.m].name;
    let time = |k: usize| d.t.get(k).copied().unwrap_or(f64::NAN);
    let describe = |v: &Violated| {
        let unit = ms
            .constraints
            .get(v.constraint)
            .map(|con| match &con.expr {
                crate::ir::ConstraintExpr::Compare { lhs, .. } => ms.exprs.get(*lhs).dim,
                crate::ir::ConstraintExpr::Between { value, .. } => ms.exprs.get(*value).dim,
            })
            .map_or(String::new(), super::unit_text);
        format!(
            "violated at {} node(s) ({}) by up to {} {unit} at node {} (t = {:.1} s), {:.1e} of its magnitude",
            v.nodes.len(),
            ranges(&v.nodes),
            significant(v.worst),
            v.worst_node,
            time(v.worst_node),
            v.worst_relative
        )
    };
    let loose = (!c.loose_nodes.is_empty()).then(|| {
        let (k, gap) = c
            .loose_nodes
            .iter()
            .map(|&k| (k, c.relaxation_gap.get(k).copied().unwrap_or(f64::NAN)))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        format!(
            "the relaxation ‖{tname}/{mname}‖ ≤ σ is loose at {} node(s) ({}): there the mass follows −α·σ·{mname}, not `der {mname} = −α‖{tname}‖`, by up to {:.1} % (node {k}, t = {:.1} s)",
            c.loose_nodes.len(),
            ranges(&c.loose_nodes),
            100.0 * gap,
            time(k)
        )
    });
    let thrust_span = span_of(lp.thrust_constraint);
    let (span, label) = match (worst.first(), &loose) {
        (Some(v), _) => (span_of(v.constraint), describe(v)),
        (None, Some(l)) => (thrust_span, l.clone()),
        (None, None) => (
            thrust_span,
            format!(
                "the thrust bounds hold at the nodes, but the dynamics do not (residual {:.1e})",
                c.dynamics_relative
            ),
        ),
    };
    let mut what = Vec::new();
    if !c.violated.is_empty() {
        what.push(format!("{} constraint(s)", c.violated.len()));
    }
    if loose.is_some() || !c.dynamics_hold() {
        what.push("the model's dynamics".to_string());
    }
    let mut diag = Diagnostic::error(
        "E0606",
        format!(
            "the lossless solution of mission `{}` violates {} at {} node(s): not optimal (status inaccurate)",
            ms.name,
            what.join(" and "),
            nodes.len()
        ),
        span,
    )
    .with_label(label);
    for v in worst.iter().skip(1) {
        diag = diag.with_secondary(span_of(v.constraint), describe(v));
    }
    if let (Some(l), false) = (&loose, worst.is_empty()) {
        diag = diag.with_secondary(thrust_span, l.clone());
    }
    if !c.dynamics_hold() {
        let state = c
            .dynamics_worst
            .and_then(|(i, _)| ms.model.states.get(i))
            .map_or("a state", |s| s.name.as_str());
        let node = c.dynamics_worst.map_or(0, |w| w.1);
        diag = diag.with_note(format!(
            "the model's own `der` equations, propagated from each node, miss the next one by up to {:.1e} of `{state}`'s magnitude (at node {node}; tolerance {DYNAMICS_TOLERANCE:.0e})",
            c.dynamics_relative
        ));
    }
    if loose.is_some() {
        diag = diag.with_note("lossless convexification is exact only where ‖T/m‖ = σ (Açıkmeşe & Ploen 2007); known loose cases: an objective that does not reward less fuel (`minimize 0`, `maximize fuel`), a vertical descent from rest, above all with a pointing constraint (Açıkmeşe, Carson & Blackmore 2013)");
    }
    diag.with_help("under `convexify auto` this solution is the initial reference of successive convexification, which enforces the thrust bounds and the mass flow directly; or write `convexify successive`")
}

/// `x` to 4 significant digits (`864.2`, `0.08810`, `4971`): what a message needs, and no more
/// digits than the solver's tolerances make stable.
fn significant(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.digits$}")
}

/// `0–3, 7, 9–12`.
pub fn ranges(ks: &[usize]) -> String {
    let mut out = Vec::new();
    let mut i = 0;
    while i < ks.len() {
        let mut j = i;
        while j + 1 < ks.len() && ks[j + 1] == ks[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            format!("{}", ks[i])
        } else {
            format!("{}–{}", ks[i], ks[j])
        });
        i = j + 1;
    }
    out.join(", ")
}
