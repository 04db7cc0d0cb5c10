//! The post-solve checks that decide a solution's status, over a seam ([`Checkable`]) so that
//! `descent solve` and an emitted solver crate run one implementation (as both run
//! [`crate::lossless::drive`]): the user's constraints evaluated at the nodes (and, for path
//! constraints, between them on the propagated trajectory), and the model's own `der`
//! equations propagated by [`crate::propagate()`] under the held control — multiple shooting
//! from every node (the dynamics residual that decides a status) and single shooting from the
//! first node (what a vehicle flying the controls open loop would reach) — plus, for a
//! lossless solution, the relaxation's tightness `‖u‖ = σ` ([`relaxation_gap`]).
//!
//! The seam gives the trajectory in the model's order and SI, the constraints' sides at a
//! point and the model's derivative: the compiler evaluates its IR
//! (`compiler::solution::checks`), an emitted crate calls generated functions. Nothing here
//! reads a method's own program, linearization or constraint rows.

use crate::lossless::drive::NodeData;
use crate::lossless::rows::{At, Relation, Side};
use crate::lossless::step::in_window;
use crate::propagate::{propagate, Hold, PropagateOptions, Shooting, TOLERANCE};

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

/// A lossless node is tight when `σ − ‖u‖ ≤ TIGHTNESS_TOLERANCE · σ` (Açıkmeşe & Ploen 2007:
/// the relaxation is exact where ‖u‖ = σ).
pub const TIGHTNESS_TOLERANCE: f64 = 1e-4;

/// Sub-intervals per node interval at which path constraints are evaluated between nodes.
pub const BETWEEN: usize = 4;

/// How the checks propagate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckOptions {
    /// The control between nodes, as the method's discretization assumed it.
    pub hold: Hold,
    /// RK4 steps per node interval at least (rounded up to a multiple of the between-node
    /// points); the step-size control of [`crate::propagate()`] takes shorter steps where its
    /// error estimate asks for them (stiff models), at [`crate::propagate::TOLERANCE`].
    pub substeps: usize,
}

impl CheckOptions {
    /// The lossless solve's checks: the thrust interpolated linearly between nodes (what the
    /// trapezoid and FOH schemes assume), 8 RK4 steps per interval.
    pub const LOSSLESS: CheckOptions = CheckOptions {
        hold: Hold::Foh,
        substeps: 8,
    };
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
    /// Index into the [`CheckTemplate`]'s constraints (the mission's constraints, in order).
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
    /// Constraints that could not be evaluated on the trajectory: a status never rests on
    /// them.
    pub unchecked: Vec<usize>,
    /// Largest violation of a path constraint strictly between two nodes of its window, on
    /// the trajectory propagated from the left node (SI; constraints over one node only).
    pub between_violation: f64,
    /// Largest per-interval defect of the multiple-shooting propagation, SI, and relative to
    /// each state's magnitude.
    pub dynamics_residual: f64,
    pub dynamics_relative: f64,
    /// The state (index into the template's states) and the interval's end node of the
    /// largest relative defect.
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

    /// A lossless solution is a trajectory of the mission: the checks hold and the relaxation
    /// is tight at every node (`loose_nodes` from [`loose_nodes`]). Otherwise its status is
    /// `inaccurate` (`descent solve`'s E0606).
    pub fn lossless_holds(&self, loose_nodes: &[usize]) -> bool {
        self.holds() && loose_nodes.is_empty()
    }
}

/// Where a variable's entries sit among a node's flat states or controls.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entries {
    pub offset: usize,
    pub len: usize,
}

/// One comparison `lhs rel rhs` of a constraint, with the number of entries of each side (a
/// side of one entry is broadcast against the other).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pair {
    pub rel: Relation,
    pub lhs: usize,
    pub rhs: usize,
}

/// A user constraint as the checks read it.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// Where it holds.
    pub at: At,
    /// Its comparisons: one for `a rel b`, two for `a in lo .. hi` (`a ≥ lo`, `a ≤ hi`).
    pub pairs: Vec<Pair>,
    /// Checked between the nodes too: a path constraint whose sides read one point of the
    /// trajectory (with its first and last node), no `integral` or `rate`.
    pub between: bool,
    /// The states and controls in the dimension of its value: the largest of their norms over
    /// the nodes floors its scale, so that `final(T).xy = 0` is measured against the thrust and
    /// `final r = 0` against ‖r‖.
    pub floor_states: Vec<Entries>,
    pub floor_controls: Vec<Entries>,
}

/// What the checks know of a mission besides its values: the model's states (each
/// variable's entries: the dynamics residual is relative to each state's magnitude), the
/// number of control entries, and the user's constraints in order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CheckTemplate {
    pub states: Vec<Entries>,
    pub controls: usize,
    pub constraints: Vec<Constraint>,
}

impl CheckTemplate {
    /// Entries of the states at one node.
    pub fn n_x(&self) -> usize {
        self.states.iter().map(|s| s.len).sum()
    }
}

/// A trajectory in the model's order, SI: node times, node-major states and controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory<'a> {
    pub t: &'a [f64],
    pub tf: f64,
    pub x: &'a [f64],
    pub u: &'a [f64],
}

/// One point of a trajectory: states, controls and time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node<'a> {
    pub x: &'a [f64],
    pub u: &'a [f64],
    pub t: f64,
}

/// Where a constraint's side is evaluated: the current point, the first and last node (what
/// `initial` and `final` read) and `tf`. `node` is the current point's node index when it is
/// a node of the trajectory, `None` between nodes (only for [`Constraint::between`] ones):
/// what `integral` and `rate` need, which read the whole trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point<'a> {
    pub node: Option<usize>,
    pub now: Node<'a>,
    pub first: Node<'a>,
    pub last: Node<'a>,
    pub tf: f64,
}

/// The seam: a mission's constraints and dynamics on one trajectory.
pub trait Checkable {
    fn template(&self) -> &CheckTemplate;

    /// The trajectory checked.
    fn trajectory(&self) -> Trajectory<'_>;

    /// Writes the entries of `side` of comparison `pair` of `constraint` at `at` into `out`
    /// (its length is the [`Pair`]'s); `false` when it cannot be evaluated there (the
    /// constraint is then [`Checks::unchecked`]).
    fn side(
        &self,
        constraint: usize,
        pair: usize,
        side: Side,
        at: &Point<'_>,
        out: &mut [f64],
    ) -> bool;

    /// The model's `der` equations: `dx = f(t, x, u)` (NaN where one cannot be evaluated).
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);
}

/// Violation of `x rel y`: how far it is from holding (NaN is infinitely far; tested before
/// `max`, which would drop it).
fn violation(rel: Relation, x: f64, y: f64) -> f64 {
    let d = x - y;
    if d.is_nan() {
        return f64::INFINITY;
    }
    match rel {
        Relation::Eq => d.abs(),
        Relation::Le => d.max(0.0),
        Relation::Ge => (-d).max(0.0),
    }
}

/// The largest violation of `a rel b` over their entries (one entry broadcast).
fn worst_of(rel: Relation, a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().max(b.len());
    let at = |s: &[f64], i: usize| {
        let j = if s.len() == 1 { 0 } else { i };
        s.get(j).copied().unwrap_or(f64::NAN)
    };
    (0..len)
        .map(|i| violation(rel, at(a, i), at(b, i)))
        .fold(0.0, f64::max)
}

/// Node `k` of a trajectory (empty slices past its end).
fn node<'a>(tr: &Trajectory<'a>, nx: usize, nu: usize, k: usize) -> Node<'a> {
    Node {
        x: tr.x.get(k * nx..(k + 1) * nx).unwrap_or(&[]),
        u: tr.u.get(k * nu..(k + 1) * nu).unwrap_or(&[]),
        t: tr.t.get(k).copied().unwrap_or(f64::NAN),
    }
}

/// Runs every check on the trajectory of `m`.
pub fn run<M: Checkable + ?Sized>(m: &M, opts: &CheckOptions) -> Checks {
    let mut c = Checks::default();
    if m.trajectory().t.is_empty() {
        return c;
    }
    let started = std::time::Instant::now();
    constraints_at_nodes(m, &mut c);
    c.constraints_ms = started.elapsed().as_secs_f64() * 1e3;
    let started = std::time::Instant::now();
    propagation(m, opts, &mut c);
    c.propagation_ms = started.elapsed().as_secs_f64() * 1e3;
    c
}

/// The largest norm over the nodes of the variables `states` and `controls` (0 if none, or
/// if it is not finite).
fn characteristic(tr: &Trajectory, nx: usize, nu: usize, con: &Constraint) -> f64 {
    let n = tr.t.len();
    let mut mag = 0.0f64;
    for (vars, values, width) in [
        (&con.floor_states, tr.x, nx),
        (&con.floor_controls, tr.u, nu),
    ] {
        for v in vars {
            for k in 0..n {
                let b = k * width + v.offset;
                let norm = values
                    .get(b..b + v.len)
                    .map_or(f64::NAN, |e| e.iter().map(|x| x * x).sum::<f64>().sqrt());
                mag = mag.max(norm);
            }
        }
    }
    if mag.is_finite() {
        mag
    } else {
        0.0
    }
}

fn constraints_at_nodes<M: Checkable + ?Sized>(m: &M, c: &mut Checks) {
    let tpl = m.template();
    let tr = m.trajectory();
    let (nx, nu) = (tpl.n_x(), tpl.controls);
    let n = tr.t.len();
    let point = |k: usize| Point {
        node: Some(k),
        now: node(&tr, nx, nu, k),
        first: node(&tr, nx, nu, 0),
        last: node(&tr, nx, nu, n - 1),
        tf: tr.tf,
    };
    for (ci, con) in tpl.constraints.iter().enumerate() {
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
        for (j, pair) in con.pairs.iter().enumerate() {
            // Both sides at every node: the scale reads the whole trajectory.
            let mut lhs = vec![0.0; n * pair.lhs];
            let mut rhs = vec![0.0; n * pair.rhs];
            let mut ok = vec![[false; 2]; n];
            for k in 0..n {
                let p = point(k);
                ok[k] = [
                    m.side(
                        ci,
                        j,
                        Side::Lhs,
                        &p,
                        &mut lhs[k * pair.lhs..(k + 1) * pair.lhs],
                    ),
                    m.side(
                        ci,
                        j,
                        Side::Rhs,
                        &p,
                        &mut rhs[k * pair.rhs..(k + 1) * pair.rhs],
                    ),
                ];
            }
            if ks.iter().any(|&k| ok[k] != [true; 2]) {
                unchecked = true;
            }
            // The magnitude of both sides over the whole trajectory, floored by the
            // trajectory's own magnitude in the constraint's dimension.
            let mut scale = 0.0f64;
            for k in 0..n {
                for (s, values, len) in [(0, &lhs, pair.lhs), (1, &rhs, pair.rhs)] {
                    if ok[k][s] {
                        scale = values[k * len..(k + 1) * len]
                            .iter()
                            .filter(|x| x.is_finite())
                            .fold(scale, |a, x| a.max(x.abs()));
                    }
                }
            }
            let scale = scale.max(characteristic(&tr, nx, nu, con));
            let scale = if scale > 0.0 { scale } else { 1.0 };
            for &k in &ks {
                if ok[k] != [true; 2] {
                    continue;
                }
                let a = &lhs[k * pair.lhs..(k + 1) * pair.lhs];
                let b = &rhs[k * pair.rhs..(k + 1) * pair.rhs];
                let v = worst_of(pair.rel, a, b);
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

/// The control at fraction `s` of interval `k` as `hold` makes it.
fn held(u: &[f64], nu: usize, k: usize, s: f64, hold: Hold, out: &mut [f64]) {
    let last = (u.len() / nu.max(1)).saturating_sub(1);
    for (j, o) in out.iter_mut().enumerate().take(nu) {
        let a = u[k * nu + j];
        let b = u[(k + 1).min(last) * nu + j];
        *o = match hold {
            Hold::Foh => (1.0 - s) * a + s * b,
            Hold::Zoh => a,
        };
    }
}

/// The largest entry of `e` (NaN counts as infinite).
fn largest(e: &[f64]) -> f64 {
    e.iter().fold(
        0.0f64,
        |a, &e| if e.is_nan() { f64::INFINITY } else { a.max(e) },
    )
}

/// Multiple shooting interval by interval (the residual, and the path constraints between
/// nodes on the propagated states), then single shooting from the first node.
fn propagation<M: Checkable + ?Sized>(m: &M, opts: &CheckOptions, c: &mut Checks) {
    let tpl = m.template();
    let tr = m.trajectory();
    let n = tr.t.len();
    let (nx, nu) = (tpl.n_x(), tpl.controls);
    if n < 2 || tr.x.len() != n * nx || tr.u.len() != n * nu {
        c.dynamics_residual = if n < 2 { 0.0 } else { f64::NAN };
        c.dynamics_relative = c.dynamics_residual;
        return;
    }
    let per = opts.substeps.max(1).div_ceil(BETWEEN);
    // Each state's largest magnitude on the trajectory.
    let magnitude: Vec<f64> = tpl
        .states
        .iter()
        .map(|s| {
            (0..n)
                .flat_map(|k| (0..s.len).map(move |j| k * nx + s.offset + j))
                .fold(0.0f64, |a, i| a.max(tr.x[i].abs()))
        })
        .collect();
    let relative = |e: &[f64]| -> (f64, usize) {
        let mut worst = (0.0f64, 0);
        for (i, s) in tpl.states.iter().enumerate() {
            let d = largest(&e[s.offset..s.offset + s.len]);
            if magnitude[i] > 0.0 && d / magnitude[i] > worst.0 {
                worst = (d / magnitude[i], i);
            }
        }
        worst
    };
    let between: Vec<usize> = tpl
        .constraints
        .iter()
        .enumerate()
        .filter(|(_, con)| con.between && matches!(con.at, At::Path(_)))
        .map(|(i, _)| i)
        .collect();
    let opts_mini = PropagateOptions {
        hold: opts.hold,
        shooting: Shooting::Single,
        substeps: per,
        tolerance: TOLERANCE,
    };
    let f = |t: f64, xs: &[f64], us: &[f64], dx: &mut [f64]| m.derivative(t, xs, us, dx);
    let mut residual = 0.0f64;
    let mut worst = (0.0f64, None);
    let mut ut = vec![0.0; (BETWEEN + 1) * nu];
    let mut xt = vec![0.0; (BETWEEN + 1) * nx];
    let mut err = vec![0.0; nx];
    let width = tpl
        .constraints
        .iter()
        .flat_map(|con| con.pairs.iter().map(|p| p.lhs.max(p.rhs)))
        .max()
        .unwrap_or(0);
    let (mut lhs, mut rhs) = (vec![0.0; width], vec![0.0; width]);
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
        let Ok(p) = propagate(&times, &xt, nx, &ut, nu, &opts_mini, f) else {
            c.dynamics_residual = f64::NAN;
            c.dynamics_relative = f64::NAN;
            return;
        };
        let end = &p.states[BETWEEN * nx..];
        for (i, e) in err.iter_mut().enumerate() {
            *e = (end[i] - tr.x[(k + 1) * nx + i]).abs();
        }
        residual = residual.max(largest(&err));
        let (rel, state) = relative(&err);
        if rel > worst.0 || (rel.is_nan() && worst.1.is_none()) {
            worst = (rel, Some((state, k + 1)));
        }
        // Path constraints between the nodes, on the propagated states (`initial`/`final`
        // keep the first and last node).
        for j in 1..BETWEEN {
            let at = Point {
                node: None,
                now: Node {
                    x: &p.states[j * nx..(j + 1) * nx],
                    u: &ut[j * nu..(j + 1) * nu],
                    t: times[j],
                },
                first: node(&tr, nx, nu, 0),
                last: node(&tr, nx, nu, n - 1),
                tf: tr.tf,
            };
            for &ci in &between {
                let con = &tpl.constraints[ci];
                let At::Path(w) = con.at else { continue };
                if !(in_window(w, k, n, tr.tf) && in_window(w, k + 1, n, tr.tf)) {
                    continue;
                }
                for (pi, pair) in con.pairs.iter().enumerate() {
                    let (a, b) = (&mut lhs[..pair.lhs], &mut rhs[..pair.rhs]);
                    if m.side(ci, pi, Side::Lhs, &at, a) && m.side(ci, pi, Side::Rhs, &at, b) {
                        c.between_violation = c.between_violation.max(worst_of(pair.rel, a, b));
                    }
                }
            }
        }
    }
    c.dynamics_residual = residual;
    c.dynamics_relative = worst.0;
    c.dynamics_worst = worst.1;
    // Single shooting from the first node.
    let opts_single = PropagateOptions {
        hold: opts.hold,
        shooting: Shooting::Single,
        substeps: per * BETWEEN,
        tolerance: TOLERANCE,
    };
    match propagate(tr.t, tr.x, nx, tr.u, nu, &opts_single, f) {
        Ok(p) => {
            let last = (n - 1) * nx;
            for (i, e) in err.iter_mut().enumerate() {
                *e = (p.states[last + i] - tr.x[last + i]).abs();
            }
            c.final_state_error = largest(&err);
            c.final_state_error_relative = relative(&err).0;
        }
        Err(_) => {
            c.final_state_error = f64::NAN;
            c.final_state_error_relative = f64::NAN;
        }
    }
}

/// The lossless relaxation's gap at every node, `(σ − ‖u‖)/σ` (Açıkmeşe & Ploen 2007: the
/// relaxation `‖u‖ ≤ σ` is exact where it is 0).
pub fn relaxation_gap(d: &NodeData) -> Vec<f64> {
    d.sigma
        .iter()
        .enumerate()
        .map(|(k, &sigma)| {
            let u =
                d.u.get(k)
                    .map_or(f64::NAN, |u| u.iter().map(|x| x * x).sum::<f64>().sqrt());
            (sigma - u) / sigma.abs().max(1e-12)
        })
        .collect()
}

/// The nodes where the relaxation is loose: a gap beyond [`TIGHTNESS_TOLERANCE`], or none
/// to measure (NaN).
pub fn loose_nodes(gap: &[f64]) -> Vec<usize> {
    gap.iter()
        .enumerate()
        .filter(|(_, g)| g.is_nan() || **g > TIGHTNESS_TOLERANCE)
        .map(|(k, _)| k)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lossless::step::Window;

    /// A coast (T = 0) under g = (0, 0, −2) m/s²: states r (3), v (3), m, controls T (3), and
    /// one constraint `r.z rel bound`, the bound `None` for a side that cannot be evaluated.
    struct Coast {
        template: CheckTemplate,
        t: Vec<f64>,
        x: Vec<f64>,
        u: Vec<f64>,
        bound: Option<f64>,
    }

    impl Coast {
        /// r(t) = r0 + v0·t + g·t²/2, v(t) = v0 + g·t at the times `t`, m = 1000 kg.
        fn new(t: &[f64], r0: [f64; 3], v0: [f64; 3], rel: Relation, bound: Option<f64>) -> Coast {
            let mut x = Vec::new();
            for &t in t {
                x.extend([
                    r0[0] + v0[0] * t,
                    r0[1] + v0[1] * t,
                    r0[2] + v0[2] * t - t * t,
                ]);
                x.extend([v0[0], v0[1], v0[2] - 2.0 * t, 1000.0]);
            }
            let length = Entries { offset: 0, len: 3 };
            Coast {
                template: CheckTemplate {
                    states: vec![
                        length,
                        Entries { offset: 3, len: 3 },
                        Entries { offset: 6, len: 1 },
                    ],
                    controls: 3,
                    constraints: vec![Constraint {
                        at: At::Path(Window::WHOLE),
                        pairs: vec![Pair {
                            rel,
                            lhs: 1,
                            rhs: 1,
                        }],
                        between: true,
                        floor_states: vec![length],
                        floor_controls: vec![],
                    }],
                },
                t: t.to_vec(),
                u: vec![0.0; 3 * t.len()],
                x,
                bound,
            }
        }
    }

    impl Checkable for Coast {
        fn template(&self) -> &CheckTemplate {
            &self.template
        }
        fn trajectory(&self) -> Trajectory<'_> {
            Trajectory {
                t: &self.t,
                tf: *self.t.last().unwrap(),
                x: &self.x,
                u: &self.u,
            }
        }
        fn side(&self, _: usize, _: usize, side: Side, at: &Point<'_>, out: &mut [f64]) -> bool {
            match (side, self.bound) {
                (Side::Lhs, _) => out[0] = at.now.x[2],
                (Side::Rhs, Some(b)) => out[0] = b,
                (Side::Rhs, None) => return false,
            }
            true
        }
        fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
            dx[..3].copy_from_slice(&x[3..6]);
            for i in 0..3 {
                dx[3 + i] = u[i] / x[6] + [0.0, 0.0, -2.0][i];
            }
            dx[6] = 0.0;
        }
    }

    fn seconds(n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64).collect()
    }

    #[test]
    fn the_exact_coast_holds_at_and_between_the_nodes() {
        // z = 100 − t² ≥ 0 on the whole of [0, 10] s; RK4 is exact on a quadratic.
        let m = Coast::new(
            &seconds(11),
            [0.0, 0.0, 100.0],
            [10.0, 0.0, 0.0],
            Relation::Ge,
            Some(0.0),
        );
        let c = run(&m, &CheckOptions::default());
        assert!(
            c.holds() && c.violated.is_empty() && c.unchecked.is_empty(),
            "{c:?}"
        );
        assert!(
            c.dynamics_residual < 1e-10 && c.final_state_error < 1e-10,
            "{c:?}"
        );
        assert_eq!(c.between_violation, 0.0, "{c:?}");
    }

    #[test]
    fn a_node_below_the_ground_and_a_velocity_jump_are_found_with_their_sizes() {
        let mut m = Coast::new(
            &seconds(11),
            [0.0, 0.0, 100.0],
            [10.0, 0.0, 0.0],
            Relation::Ge,
            Some(0.0),
        );
        // Node 3 at z = −2 m instead of 91 m: violated by 2 m there, relative to the larger of
        // the sides' largest magnitude (100 m at node 0) and the largest ‖r‖ (the floor).
        m.x[3 * 7 + 2] = -2.0;
        // Node 6's v.x one m/s too fast: the interval 5→6 misses it by 1 m/s.
        m.x[6 * 7 + 3] += 1.0;
        let c = run(&m, &CheckOptions::default());
        assert_eq!(c.violated.len(), 1, "{c:?}");
        let v = &c.violated[0];
        assert_eq!(
            (v.constraint, v.nodes.clone(), v.worst_node),
            (0, vec![3], 3)
        );
        assert!((v.worst - 2.0).abs() < 1e-12, "{c:?}");
        let scale = (0..11)
            .map(|k| {
                let r = &m.x[k * 7..k * 7 + 3];
                (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt()
            })
            .fold(100.0f64, f64::max);
        assert!((v.worst_relative - 2.0 / scale).abs() < 1e-15, "{c:?}");
        // The defects into node 3 and out of it (z: 91 − (−2) = 93 m, the same both ways: the
        // coast is a quadratic the propagation follows exactly) dominate; rounding picks one.
        assert!((c.dynamics_residual - 93.0).abs() < 1e-9, "{c:?}");
        assert!(
            matches!(c.dynamics_worst, Some((0, 3 | 4))),
            "{:?}",
            c.dynamics_worst
        );
        assert!(!c.holds());
        assert_eq!(c.violated_nodes(), vec![3]);
    }

    #[test]
    fn a_path_constraint_is_checked_between_the_nodes_of_the_last_interval_too() {
        // z = 100 + 2t − t² over two nodes at 0 and 2 s: 100 m at both, 101 m at t = 1 s. The
        // constraint `z ≤ 100 m` holds at the nodes and is violated by 1 m between them (on
        // the propagation, exact for a quadratic).
        let m = Coast::new(
            &[0.0, 2.0],
            [0.0, 0.0, 100.0],
            [0.0, 0.0, 2.0],
            Relation::Le,
            Some(100.0),
        );
        let c = run(&m, &CheckOptions::default());
        assert!(c.violated.is_empty() && c.holds(), "{c:?}");
        assert!((c.between_violation - 1.0).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn a_side_that_cannot_be_evaluated_is_unchecked_not_violated() {
        let m = Coast::new(
            &seconds(11),
            [0.0, 0.0, 100.0],
            [10.0, 0.0, 0.0],
            Relation::Ge,
            None,
        );
        let c = run(&m, &CheckOptions::default());
        assert_eq!(c.unchecked, vec![0]);
        assert!(c.violated.is_empty() && c.holds(), "{c:?}");
    }

    #[test]
    fn a_broadcast_scalar_is_compared_with_every_entry() {
        assert_eq!(worst_of(Relation::Eq, &[1.0, -3.0, 2.0], &[0.0]), 3.0);
        assert_eq!(worst_of(Relation::Le, &[0.0], &[1.0, -0.5]), 0.5);
        assert_eq!(worst_of(Relation::Ge, &[f64::NAN], &[0.0]), f64::INFINITY);
    }

    #[test]
    fn the_relaxation_is_loose_where_sigma_exceeds_the_norm_of_u() {
        let d = NodeData {
            sigma: vec![2.0, 2.0, 2.0, 1.0],
            u: vec![
                [0.0, 2.0, 0.0],
                [1.2, 1.6, 0.0],
                [0.0, 0.0, 1.0],
                [f64::NAN, 0.0, 0.0],
            ],
            ..NodeData::default()
        };
        let gap = relaxation_gap(&d);
        assert_eq!(&gap[..3], &[0.0, 0.0, 0.5]);
        assert!(gap[3].is_nan());
        assert_eq!(loose_nodes(&gap), vec![2, 3]);
    }
}
