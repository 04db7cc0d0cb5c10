//! The one post-solve check layer, the same for every method: the user's constraints
//! evaluated from the IR at the nodes (and, for path constraints, between them on the
//! propagated trajectory), and the model's own `der` equations (compiled from the IR to a
//! [`runtime::tape`] tape, or evaluated from the IR where the tape cannot take the model)
//! propagated by [`runtime::propagate`] under the held control — multiple shooting from every node (the
//! dynamics residual that decides a status) and single shooting from the first node (what a
//! vehicle flying the controls open loop would reach).
//!
//! Nothing here reads a method's own program, linearization or constraint rows: a solution is
//! checked only through its states, controls and node times in model order (see
//! [`super::Solution`]).

use runtime::{propagate, Hold, PropagateOptions, Shooting};

use crate::convexify::deps::{self, Deps};
use crate::convexify::endpoint::{eval_at, Nodes};
use crate::discretize::in_window;
use crate::eval::{eval, Point};
use crate::ir::{At, ConstraintExpr, Dim, ExprId, Mission, Relation, Tensor, Var};

/// A user constraint holds at a node when it is violated by at most this, relative to the
/// magnitude of its sides on the trajectory (floored by the trajectory's own magnitude in the
/// constraint's dimension). The solver's tolerances are 1e-8 on the scaled program; mapped back
/// (m = e^z, T = u·m) the published lossless cases stay below 2e-7 of it, solutions with the
/// exponential cone below 2e-6 (a loose relaxation violates the thrust bounds by percent).
pub const CONSTRAINT_TOLERANCE: f64 = 1e-5;

/// The dynamics hold when the model's own `der` equations, propagated from every node under
/// the held control, end within this of the next node, relative to each state's magnitude.
/// The trapezoid's own error at `step = 1 s` is ≈ 1e-5 on the published cases; a loose
/// lossless relaxation burns σ·m of thrust's worth of fuel instead of ‖T‖ and shows here.
pub const DYNAMICS_TOLERANCE: f64 = 1e-2;

/// A violation at most this, in the constraint's own units, is no violation (a final
/// condition met to 1e-19 has no magnitude to compare with).
pub const ABSOLUTE_FLOOR: f64 = 1e-12;

/// Sub-intervals per node interval at which path constraints are evaluated between nodes.
const BETWEEN: usize = 4;

/// How the checks propagate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckOptions {
    /// The control between nodes, as the method's discretization assumed it.
    pub hold: Hold,
    /// RK4 steps per node interval (rounded up to a multiple of the between-node points).
    pub substeps: usize,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            hold: Hold::Foh,
            substeps: 40,
        }
    }
}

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

/// What the checks found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Checks {
    /// Largest violation of a user constraint at its nodes, SI, and relative to the
    /// constraint's magnitude over the trajectory.
    pub max_violation: f64,
    pub max_violation_relative: f64,
    /// The constraint with the largest relative violation at the nodes.
    pub worst_constraint: Option<usize>,
    /// Every constraint violated beyond [`CONSTRAINT_TOLERANCE`] at some node.
    pub violated: Vec<Violated>,
    /// Constraints that could not be evaluated on the trajectory (indices into
    /// `Mission::constraints`): a status never rests on them.
    pub unchecked: Vec<usize>,
    /// Largest violation of a path constraint strictly between two nodes of its window, on
    /// the trajectory propagated from the left node (SI; constraints over one node only).
    pub between_violation: f64,
    /// Largest per-interval defect of the multiple-shooting propagation, SI, and relative to
    /// each state's magnitude.
    pub dynamics_residual: f64,
    pub dynamics_relative: f64,
    /// The state (index into `Model::states`) and the interval's end node of the largest
    /// relative defect.
    pub dynamics_worst: Option<(usize, usize)>,
    /// ‖x_prop(tf) − x_K‖∞ of the single-shooting propagation from the first node (SI), and
    /// relative to each state's magnitude.
    pub final_state_error: f64,
    pub final_state_error_relative: f64,
    /// Time spent in the constraint checks and in the propagations, ms.
    pub constraints_ms: f64,
    pub propagation_ms: f64,
}

impl Checks {
    /// The user's constraints hold at the nodes and the dynamics residual is small.
    pub fn holds(&self) -> bool {
        self.violated.is_empty() && self.dynamics_hold()
    }

    /// The residual is within [`DYNAMICS_TOLERANCE`] (not NaN: a propagation that failed
    /// does not hold).
    pub fn dynamics_hold(&self) -> bool {
        self.dynamics_relative <= DYNAMICS_TOLERANCE
    }

    /// Every node where some constraint is violated, increasing; the dynamics' worst node
    /// when only the propagation fails.
    pub fn violated_nodes(&self) -> Vec<usize> {
        let mut ks: Vec<usize> = self
            .violated
            .iter()
            .flat_map(|v| v.nodes.iter().copied())
            .collect();
        if ks.is_empty() && !self.dynamics_hold() {
            ks.extend(self.dynamics_worst.map(|w| w.1));
        }
        ks.sort_unstable();
        ks.dedup();
        ks
    }
}

/// A trajectory in model order: what the checks read.
pub(crate) struct Trajectory<'a> {
    pub mission: &'a Mission,
    pub inputs: &'a [Tensor],
    pub t: &'a [f64],
    pub tf: f64,
    /// Node-major states and controls, model order, SI.
    pub x: &'a [f64],
    pub u: &'a [f64],
}

/// Splits flat node values into per-variable tensors.
pub(crate) fn tensors(vars: &[Var], flat: &[f64], nodes: usize) -> Vec<Vec<Tensor>> {
    let width: usize = vars.iter().map(|v| v.shape.len()).sum();
    (0..nodes)
        .map(|k| split(vars, flat.get(k * width..(k + 1) * width).unwrap_or(&[])))
        .collect()
}

/// One node's flat values as per-variable tensors (NaN where `flat` is short).
fn split(vars: &[Var], flat: &[f64]) -> Vec<Tensor> {
    let mut out = Vec::with_capacity(vars.len());
    let mut o = 0;
    for v in vars {
        let len = v.shape.len();
        let data = (o..o + len)
            .map(|i| flat.get(i).copied().unwrap_or(f64::NAN))
            .collect();
        out.push(Tensor {
            shape: v.shape,
            data,
        });
        o += len;
    }
    out
}

/// Violation of `x rel y`: how far it is from holding (NaN is infinitely far).
fn violation(rel: Relation, x: f64, y: f64) -> f64 {
    let v = match rel {
        Relation::Eq => (x - y).abs(),
        Relation::Le => (x - y).max(0.0),
        Relation::Ge => (y - x).max(0.0),
    };
    if v.is_nan() {
        f64::INFINITY
    } else {
        v
    }
}

/// The largest violation of `l rel r` over the components of the two values.
fn worst_of(rel: Relation, a: &Tensor, b: &Tensor) -> f64 {
    let len = a.data.len().max(b.data.len());
    (0..len)
        .map(|i| {
            let x = a.data[if a.data.len() == 1 { 0 } else { i }];
            let y = b.data[if b.data.len() == 1 { 0 } else { i }];
            violation(rel, x, y)
        })
        .fold(0.0, f64::max)
}

/// The sides of a constraint as comparisons.
fn sides(expr: &ConstraintExpr) -> Vec<(ExprId, Relation, ExprId)> {
    match expr {
        ConstraintExpr::Compare { lhs, rel, rhs } => vec![(*lhs, *rel, *rhs)],
        ConstraintExpr::Between { value, lo, hi } => {
            vec![(*value, Relation::Ge, *lo), (*value, Relation::Le, *hi)]
        }
    }
}

/// Runs every check on `tr`.
pub(crate) fn run(tr: &Trajectory, opts: &CheckOptions) -> Checks {
    let mut c = Checks::default();
    let ms = tr.mission;
    let model = &ms.model;
    let n = tr.t.len();
    if n == 0 {
        return c;
    }
    let dps = deps::all(&ms.exprs);
    let states = tensors(&model.states, tr.x, n);
    let controls = tensors(&model.controls, tr.u, n);
    let started = std::time::Instant::now();
    constraints_at_nodes(tr, &dps, &states, &controls, &mut c);
    c.constraints_ms = started.elapsed().as_secs_f64() * 1e3;
    let started = std::time::Instant::now();
    propagation(tr, &dps, states, &controls, opts, &mut c);
    c.propagation_ms = started.elapsed().as_secs_f64() * 1e3;
    c
}

/// The largest magnitude over the nodes of a state or control of dimension `dim` (0 if none):
/// the floor of a constraint's scale, so that `final(T).xy = 0` is measured against the thrust
/// and `final r = 0` against ‖r‖.
fn characteristic(
    tr: &Trajectory,
    dim: Dim,
    states: &[Vec<Tensor>],
    controls: &[Vec<Tensor>],
) -> f64 {
    let model = &tr.mission.model;
    let norm = |t: &Tensor| t.data.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut mag = 0.0f64;
    for (vars, values) in [(&model.states, states), (&model.controls, controls)] {
        for (i, v) in vars.iter().enumerate() {
            if v.dim == dim {
                for node in values {
                    mag = mag.max(norm(&node[i]));
                }
            }
        }
    }
    if mag.is_finite() {
        mag
    } else {
        0.0
    }
}

fn constraints_at_nodes(
    tr: &Trajectory,
    dps: &[Deps],
    states: &[Vec<Tensor>],
    controls: &[Vec<Tensor>],
    c: &mut Checks,
) {
    let ms = tr.mission;
    let n = tr.t.len();
    let nodes = Nodes {
        states,
        controls,
        times: tr.t,
        tf: tr.tf,
        inputs: tr.inputs,
    };
    let at = |e: ExprId, k: usize| eval_at(&ms.exprs, dps, e, &nodes, k).ok();
    for (ci, con) in ms.constraints.iter().enumerate() {
        let ks: Vec<usize> = match con.at {
            At::Initial => vec![0],
            At::Final => vec![n - 1],
            At::Path(w) => (0..n).filter(|&k| in_window(w, k, n, tr.tf)).collect(),
        };
        let mut found = Violated {
            constraint: ci,
            nodes: Vec::new(),
            worst: 0.0,
            worst_relative: 0.0,
            worst_node: 0,
        };
        let mut unchecked = false;
        for (l, rel, r) in sides(&con.expr) {
            let values: Vec<Option<(Tensor, Tensor)>> =
                ks.iter().map(|&k| at(l, k).zip(at(r, k))).collect();
            if values.iter().any(Option::is_none) {
                unchecked = true;
            }
            // The magnitude of both sides over the whole trajectory, floored by the
            // trajectory's own magnitude in the constraint's dimension.
            let mut scale = 0.0f64;
            for k in 0..n {
                for e in [l, r] {
                    if let Some(t) = at(e, k) {
                        scale = t
                            .data
                            .iter()
                            .filter(|x| x.is_finite())
                            .fold(scale, |a, x| a.max(x.abs()));
                    }
                }
            }
            let scale = scale.max(characteristic(tr, ms.exprs.get(l).dim, states, controls));
            let scale = if scale > 0.0 { scale } else { 1.0 };
            for (&k, v) in ks.iter().zip(&values) {
                let Some((a, b)) = v else { continue };
                let v = worst_of(rel, a, b);
                if v <= ABSOLUTE_FLOOR {
                    continue;
                }
                c.max_violation = c.max_violation.max(v);
                if v / scale > c.max_violation_relative {
                    c.max_violation_relative = v / scale;
                    c.worst_constraint = Some(ci);
                }
                if v / scale > CONSTRAINT_TOLERANCE {
                    found.nodes.push(k);
                    if v / scale > found.worst_relative {
                        found.worst = v;
                        found.worst_relative = v / scale;
                        found.worst_node = k;
                    }
                }
            }
        }
        if unchecked {
            c.unchecked.push(ci);
        }
        if !found.nodes.is_empty() {
            found.nodes.sort_unstable();
            found.nodes.dedup();
            c.violated.push(found);
        }
    }
}

/// The model's `der` equations at one point, evaluated from the IR (NaN where one fails).
fn derivative(tr: &Trajectory, t: f64, xs: &[f64], us: &[f64], dx: &mut [f64]) {
    let model = &tr.mission.model;
    let st = split(&model.states, xs);
    let ct = split(&model.controls, us);
    let p = Point {
        states: &st,
        controls: &ct,
        t,
        tf: tr.tf,
        inputs: tr.inputs,
    };
    let mut o = 0;
    for (i, e) in model.dynamics.iter().enumerate() {
        let len = model.states.get(i).map_or(0, |s| s.shape.len());
        let Some(out) = dx.get_mut(o..o + len) else {
            break;
        };
        match eval(&tr.mission.exprs, *e, &p) {
            Ok(v) if v.data.len() == len => out.copy_from_slice(&v.data),
            _ => out.iter_mut().for_each(|y| *y = f64::NAN),
        }
        o += len;
    }
}

/// The control at fraction `s` of interval `k` as `hold` makes it.
fn held(u: &[f64], nu: usize, k: usize, s: f64, hold: Hold, out: &mut [f64]) {
    let last = u.len() / nu.max(1) - 1;
    for (j, o) in out.iter_mut().enumerate().take(nu) {
        let a = u[k * nu + j];
        let b = u[(k + 1).min(last) * nu + j];
        *o = match hold {
            Hold::Foh => (1.0 - s) * a + s * b,
            Hold::Zoh => a,
        };
    }
}

/// Multiple shooting interval by interval (the residual, and the path constraints between
/// nodes on the propagated states), then single shooting from the first node.
fn propagation(
    tr: &Trajectory,
    dps: &[Deps],
    mut states: Vec<Vec<Tensor>>,
    controls: &[Vec<Tensor>],
    opts: &CheckOptions,
    c: &mut Checks,
) {
    let ms = tr.mission;
    let model = &ms.model;
    let n = tr.t.len();
    let nx: usize = model.states.iter().map(|s| s.shape.len()).sum();
    let nu: usize = model.controls.iter().map(|s| s.shape.len()).sum();
    if n < 2 || tr.x.len() != n * nx || tr.u.len() != n * nu {
        c.dynamics_residual = if n < 2 { 0.0 } else { f64::NAN };
        c.dynamics_relative = c.dynamics_residual;
        return;
    }
    let per = opts.substeps.max(1).div_ceil(BETWEEN);
    // Each state's largest magnitude on the trajectory.
    let mut magnitude = vec![0.0f64; model.states.len()];
    let mut offsets = Vec::with_capacity(model.states.len());
    let mut off = 0;
    for (i, s) in model.states.iter().enumerate() {
        offsets.push(off);
        for k in 0..n {
            for j in 0..s.shape.len() {
                magnitude[i] = magnitude[i].max(tr.x[k * nx + off + j].abs());
            }
        }
        off += s.shape.len();
    }
    let relative = |e: &[f64]| -> (f64, usize) {
        let mut worst = (0.0f64, 0);
        for (i, s) in model.states.iter().enumerate() {
            let o = offsets[i];
            let d = (o..o + s.shape.len())
                .map(|j| if e[j].is_nan() { f64::INFINITY } else { e[j] })
                .fold(0.0f64, f64::max);
            if magnitude[i] > 0.0 && d / magnitude[i] > worst.0 {
                worst = (d / magnitude[i], i);
            }
        }
        worst
    };
    let between: Vec<usize> = ms
        .constraints
        .iter()
        .enumerate()
        .filter(|(_, con)| {
            matches!(con.at, At::Path(_))
                && sides(&con.expr).iter().all(|&(l, _, r)| {
                    [l, r]
                        .iter()
                        .all(|e| dps.get(e.0 as usize).is_some_and(|d: &Deps| !d.aggregate))
                })
        })
        .map(|(i, _)| i)
        .collect();
    let opts_mini = PropagateOptions {
        hold: opts.hold,
        shooting: Shooting::Single,
        substeps: per,
    };
    // The `der` equations compiled from the IR to a tape (allocation-free; the IR is
    // evaluated directly for a model the tape cannot take).
    let params: Vec<f64> = tr
        .inputs
        .iter()
        .flat_map(|t| t.data.iter().copied())
        .collect();
    let tape = crate::tape_build::build_dynamics_tape(ms)
        .ok()
        .filter(|d| d.n_x() == nx && d.n_u() == nu && d.n_p() <= params.len());
    let mut work = vec![0.0; tape.as_ref().map_or(0, |d| d.values().work_len())];
    let mut f = |t: f64, xs: &[f64], us: &[f64], dx: &mut [f64]| match &tape {
        Some(d) => d.values().eval(xs, us, &params, t, &mut work, dx),
        None => derivative(tr, t, xs, us, dx),
    };
    let mut residual = 0.0f64;
    let mut worst = (0.0f64, None);
    let mut ut = vec![0.0; (BETWEEN + 1) * nu];
    let mut xt = vec![0.0; (BETWEEN + 1) * nx];
    let mut err = vec![0.0; nx];
    for k in 0..n - 1 {
        let (t0, t1) = (tr.t[k], tr.t[k + 1]);
        let times: Vec<f64> = (0..=BETWEEN)
            .map(|j| t0 + (t1 - t0) * j as f64 / BETWEEN as f64)
            .collect();
        for j in 0..=BETWEEN {
            let s = j as f64 / BETWEEN as f64;
            held(tr.u, nu, k, s, opts.hold, &mut ut[j * nu..(j + 1) * nu]);
        }
        xt[..nx].copy_from_slice(&tr.x[k * nx..(k + 1) * nx]);
        // FOH of the node values is FOH of the sub-interval values; for ZOH the left node's
        // control is held over every sub-interval.
        let Ok(p) = propagate(&times, &xt, nx, &ut, nu, &opts_mini, &mut f) else {
            c.dynamics_residual = f64::NAN;
            c.dynamics_relative = f64::NAN;
            return;
        };
        let end = &p.states[BETWEEN * nx..];
        for (i, e) in err.iter_mut().enumerate() {
            *e = (end[i] - tr.x[(k + 1) * nx + i]).abs();
        }
        residual = residual.max(err.iter().fold(0.0f64, |a, &e| {
            if e.is_nan() {
                f64::INFINITY
            } else {
                a.max(e)
            }
        }));
        let (rel, state) = relative(&err);
        if rel > worst.0 || (rel.is_nan() && worst.1.is_none()) {
            worst = (rel, Some((state, k + 1)));
        }
        // Path constraints between the nodes, on the propagated states: evaluated with this
        // interval's interior node standing in for the propagated point (`initial`/`final`
        // keep the first and last node).
        let slot = if k > 0 { k } else { k + 1 };
        if slot == n - 1 || between.is_empty() {
            continue;
        }
        let kept = (states[slot].clone(), controls[slot].clone());
        let mut cs = controls.to_vec();
        for j in 1..BETWEEN {
            states[slot] = split(&model.states, &p.states[j * nx..(j + 1) * nx]);
            cs[slot] = split(&model.controls, &ut[j * nu..(j + 1) * nu]);
            let mut times = tr.t.to_vec();
            times[slot] = t0 + (t1 - t0) * j as f64 / BETWEEN as f64;
            let nodes = Nodes {
                states: &states,
                controls: &cs,
                times: &times,
                tf: tr.tf,
                inputs: tr.inputs,
            };
            for &ci in &between {
                let con = &ms.constraints[ci];
                let At::Path(w) = con.at else { continue };
                if !(in_window(w, k, n, tr.tf) && in_window(w, k + 1, n, tr.tf)) {
                    continue;
                }
                for (l, rel, r) in sides(&con.expr) {
                    let a = eval_at(&ms.exprs, dps, l, &nodes, slot);
                    let b = eval_at(&ms.exprs, dps, r, &nodes, slot);
                    if let (Ok(a), Ok(b)) = (a, b) {
                        c.between_violation = c.between_violation.max(worst_of(rel, &a, &b));
                    }
                }
            }
        }
        states[slot] = kept.0;
    }
    c.dynamics_residual = residual;
    c.dynamics_relative = worst.0;
    c.dynamics_worst = worst.1;
    // Single shooting from the first node.
    let opts_single = PropagateOptions {
        hold: opts.hold,
        shooting: Shooting::Single,
        substeps: per * BETWEEN,
    };
    match propagate(tr.t, tr.x, nx, tr.u, nu, &opts_single, &mut f) {
        Ok(p) => {
            let last = (n - 1) * nx;
            for (i, e) in err.iter_mut().enumerate() {
                *e = (p.states[last + i] - tr.x[last + i]).abs();
            }
            c.final_state_error =
                err.iter().fold(
                    0.0f64,
                    |a, &e| if e.is_nan() { f64::INFINITY } else { a.max(e) },
                );
            c.final_state_error_relative = relative(&err).0;
        }
        Err(_) => {
            c.final_state_error = f64::NAN;
            c.final_state_error_relative = f64::NAN;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A coast (T = 0) from r0 = (0, 0, 100) m, v0 = (10, 0, 0) m/s under g = (0, 0, −2) m/s²:
    /// r(t) = r0 + v0·t + g·t²/2, v(t) = v0 + g·t, m constant, so that z(t) = 100 − t² reaches
    /// 0 at t = 10 s. RK4 integrates this quadratic exactly.
    const COAST: &str = "
mission Coast {
    frame up = z
    model point_mass(g = [0, 0, -2] m/s^2, alpha = 1e-4 s/m)
    initial { r = [0, 0, 100] m   v = [10, 0, 0] m/s   m = 1000 kg }
    minimize 0
    subject to {
        altitude(r) >= 0 m
    }
    convexify successive
    horizon { nodes = 11   time = 10 s }
}
";

    fn coast() -> (Mission, Vec<f64>, Vec<f64>, Vec<f64>) {
        let r = crate::check::check_source("coast.descent", COAST);
        let program = r.program.unwrap_or_else(|| panic!("{:#?}", r.diagnostics));
        let mission = program.missions[0].clone();
        let t: Vec<f64> = (0..11).map(|k| k as f64).collect();
        let mut x = Vec::new();
        let mut u = Vec::new();
        for &t in &t {
            x.extend([10.0 * t, 0.0, 100.0 - t * t, 10.0, 0.0, -2.0 * t, 1000.0]);
            u.extend([0.0; 3]);
        }
        (mission, t, x, u)
    }

    fn run_on(mission: &Mission, t: &[f64], x: &[f64], u: &[f64]) -> Checks {
        let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
        run(
            &Trajectory {
                mission,
                inputs: &inputs,
                t,
                tf: 10.0,
                x,
                u,
            },
            &CheckOptions::default(),
        )
    }

    #[test]
    fn the_exact_coast_holds_at_and_between_the_nodes() {
        let (m, t, x, u) = coast();
        let c = run_on(&m, &t, &x, &u);
        assert!(c.holds(), "{c:?}");
        assert!(c.violated.is_empty() && c.unchecked.is_empty(), "{c:?}");
        // RK4 is exact on a quadratic: only rounding is left.
        assert!(c.dynamics_residual < 1e-10, "{c:?}");
        assert!(c.final_state_error < 1e-10, "{c:?}");
        // z = 100 − t² ≥ 0 on the whole of [0, 10] s.
        assert_eq!(c.between_violation, 0.0, "{c:?}");
    }

    #[test]
    fn a_node_below_the_ground_and_a_velocity_jump_are_found_with_their_sizes() {
        let (m, t, mut x, u) = coast();
        // Node 3 at z = −2 m instead of 91 m: `altitude(r) >= 0 m` violated by 2 m there.
        x[3 * 7 + 2] = -2.0;
        // Node 6's v.x one m/s too fast: the interval 5→6 misses it by 1 m/s, the interval
        // 6→7 then lands 1 m too far.
        x[6 * 7 + 3] += 1.0;
        let c = run_on(&m, &t, &x, &u);
        assert_eq!(c.violated.len(), 1, "{c:?}");
        assert_eq!(c.violated[0].nodes, vec![3]);
        assert!((c.violated[0].worst - 2.0).abs() < 1e-12, "{c:?}");
        assert!((c.max_violation - 2.0).abs() < 1e-12, "{c:?}");
        // The defect at node 3 (z: 91 − (−2) = 93 m, also at node 4 from −2 m) dominates.
        assert!((c.dynamics_residual - 93.0).abs() < 1e-9, "{c:?}");
        assert!(!c.holds());
        assert_eq!(c.violated_nodes(), vec![3]);
    }
}
