//! The mission solve driver under lossless convexification.
//!
//! `solve` = [`lossless`](crate::convexify::lossless()) → the lower thrust bound's form
//! ([`choose_lower_bound`]) → tf search (golden section, runtime) → for each tf: the inner
//! approximation (a restriction of the thrust bounds), and when it has no solution the outer
//! one (a relaxation: a checked certificate proves the tf infeasible, a solution moves the
//! inner tangent onto its mass profile) — each solve a fill + `Solver::update`, rebuilding
//! the structure and the solver only when the node count changes → at the chosen tf, the outer
//! bound and the tangent re-centred on the solution until it settles ([`Recentring`]) — the
//! per-tf part is `runtime::lossless::Engine` over `runtime::lossless::MissionFill`, with the
//! IR as its mission ([`IrMission`]) — → lexicographic stages → back to physical variables
//! (`m = e^z`, `T = u·m`) → post-solve checks, which decide the status: relaxation tightness,
//! the user's constraints at the nodes (on the physical trajectory), and an RK4 propagation of
//! the model's own `der` equations under the piecewise-linear thrust (E0606 when one fails).
//! docs/language.md §9.2 states what each status means.

mod checks;
#[cfg(test)]
pub(crate) mod testing;
#[cfg(test)]
mod tests;

use std::time::Instant;

use dsl::Diagnostic;
use runtime::{
    minimize_continuous, minimize_integer, FinalValue, Iterations, MaxViolation, Method, Named,
    ReportStatus, SearchError, Settings, SolveReport, Status, TimingMs,
};

use crate::convexify::deps;
use crate::convexify::endpoint::{eval_at, Nodes};
use crate::convexify::lossless::{
    lossless, mass_band, taylor_excess, Goal, ItemKind, LosslessProblem,
};
use crate::discretize::{node_count, node_time, Scheme};
use crate::ir::{At, Dim, Grid, Mission, Node, Relation, Sense, Tensor, TimeOfFlight};
use crate::lower::{
    Approximation, FillArgs, IrMission, LowerBound, LowerError, Options, TagKind, PER_NODE,
};

pub use crate::solution::{CONSTRAINT_TOLERANCE, DYNAMICS_TOLERANCE};
pub use checks::TIGHTNESS_TOLERANCE;

use crate::solution::{CheckOptions, Checks, Solution};

/// RK4 steps per node interval of the post-solve propagation.
pub const CHECK_SUBSTEPS: usize = 8;

/// Options of a solve that are not in the mission file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Override the mission's discretization (tests compare trapezoid sign conventions).
    pub scheme: Option<Scheme>,
    /// Variable scaling in the lowering (on by default; see `docs/performance.md`).
    pub scaling: bool,
    /// Relative tolerance by which a later lexicographic stage may give up an earlier optimum.
    pub stage_tolerance: f64,
    /// Skip the post-solve checks (benchmarks of the search alone). Without them a solution's
    /// status is the solver's alone: nothing verifies the user's constraints at the nodes.
    pub checks: bool,
    /// The form of the lower thrust bound; `None` chooses per mission ([`choose_lower_bound`]).
    pub lower_bound: Option<LowerBound>,
    /// Re-centre the upper thrust bound's tangent on the solved mass profile at the optimal tf
    /// until it settles (off: the fixed expansion point of A&P 2007, for comparisons).
    pub recentre: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            scheme: None,
            scaling: true,
            stage_tolerance: 1e-3,
            checks: true,
            lower_bound: None,
            recentre: true,
        }
    }
}

/// The discrete solution in physical variables.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeData {
    pub t: Vec<f64>,
    pub r: Vec<[f64; 3]>,
    pub v: Vec<[f64; 3]>,
    pub m: Vec<f64>,
    /// Thrust `T = u·m`, N.
    pub thrust: Vec<[f64; 3]>,
    /// `u = T/m`, m/s².
    pub u: Vec<[f64; 3]>,
    /// The slack σ ≥ ‖u‖, m/s².
    pub sigma: Vec<f64>,
}

/// One lexicographic stage's tf search.
#[derive(Debug, Clone, PartialEq)]
pub struct StageResult {
    pub tf: f64,
    pub nodes: usize,
    pub value: f64,
    /// Every tf tried and the stage objective there (`None`: infeasible or failed).
    pub history: Vec<(f64, Option<f64>)>,
    /// Interior-point iterations and solves of this stage.
    pub iterations: Iterations,
}

/// What only the lossless method knows of a solution (in [`crate::Solution::details`]).
#[derive(Debug, Clone)]
pub struct LosslessDetails {
    /// The final solve's solver status.
    pub solver_status: Status,
    /// Every stage's tf search.
    pub searches: Vec<StageResult>,
    /// The solution in the lossless variables too (u, σ) beside the physical ones.
    pub data: NodeData,
    /// `(σ_k − ‖u_k‖) / σ_k` at every node, and the nodes where the relaxation is not tight
    /// (beyond [`TIGHTNESS_TOLERANCE`], part of E0606).
    pub relaxation_gap: Vec<f64>,
    pub loose_nodes: Vec<usize>,
    /// The form of the lower thrust bound, and the worst restriction the Taylor form would
    /// have made ([`lower_bound_excess`]).
    pub lower_bound: LowerBound,
    pub taylor_excess: f64,
    /// The re-centring of the upper bound's tangent at the last stage's tf.
    pub recentring: Recentring,
    /// The last stage's objective on the outer approximation at this tf (with
    /// [`SolveOptions::recentre`]): a bound on the mission's optimum at this tf from the other
    /// side (below it for a minimized objective), so that the optimum lies between it and
    /// the solution's objective.
    pub outer_objective: Option<f64>,
    pub solves: u32,
    /// Solves repeated after a numerical failure (counted in `solves` too).
    pub retries: u32,
    /// Program structures (and solvers) built: one per node count the tf search visited.
    pub rebuilds: u32,
    /// Clarabel iterations of the final solve.
    pub last_iterations: u32,
    /// The lossless parameters (g, α, ρ1, ρ2, m_wet) of the solution's inputs.
    pub params: crate::convexify::lossless::Params,
    /// The lossless problem solved (the mission is `lp.mission`).
    pub lp: Box<LosslessProblem>,
}

impl LosslessDetails {
    /// The relaxation is tight at every node.
    pub fn tight(&self) -> bool {
        self.loose_nodes.is_empty()
    }

    /// The summary's lines on the relaxation, the thrust bounds and the solves.
    pub fn summary_lines(&self) -> String {
        let mut s = format!(
            "  relaxation {}
",
            if self.loose_nodes.is_empty() {
                "tight".to_string()
            } else {
                format!("not tight at {} nodes", self.loose_nodes.len())
            }
        );
        s += &format!(
            "  thrust bounds: lower {}, upper tangent re-centred {} times ({})\n",
            match self.lower_bound {
                LowerBound::Taylor => format!(
                    "second-order Taylor (restriction ≤ {:.1e})",
                    self.taylor_excess
                ),
                LowerBound::Exponential => "exact (exponential cone)".to_string(),
            },
            self.recentring.solves,
            if self.recentring.settled {
                "settled".to_string()
            } else {
                format!("last shift {:.1e} in ln m", self.recentring.shift)
            }
        );
        s += &format!(
            "  {} solves{}\n",
            self.solves,
            if self.retries > 0 {
                format!(" ({} retried after a numerical failure)", self.retries)
            } else {
                String::new()
            },
        );
        s
    }
}

/// Why a solve produced no solution.
#[derive(Debug, Clone)]
pub enum Failure {
    /// The mission does not fit lossless (E04xx, E05xx) or a parameter is out of range: exit 1.
    Input(Vec<Diagnostic>),
    /// No tf was feasible (E0601): exit 2.
    Infeasible {
        diagnostic: Box<Diagnostic>,
        report: Box<SolveReport>,
    },
    /// The solver failed (E0603): exit 3, with the best iterate kept in the report.
    Solver {
        diagnostic: Box<Diagnostic>,
        report: Box<SolveReport>,
        best: Option<Box<NodeData>>,
    },
    /// No solution, and no proof that there is none (E0605): exit 3. `relaxed` is the outer
    /// approximation's solution at `tf` when it has one (it may violate the thrust bounds).
    Inconclusive {
        diagnostic: Box<Diagnostic>,
        report: Box<SolveReport>,
        relaxed: Option<Box<NodeData>>,
        tf: f64,
    },
}

impl Failure {
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            Failure::Input(d) => d.clone(),
            Failure::Infeasible { diagnostic, .. }
            | Failure::Solver { diagnostic, .. }
            | Failure::Inconclusive { diagnostic, .. } => vec![(**diagnostic).clone()],
        }
    }

    pub fn report(&self) -> Option<&SolveReport> {
        match self {
            Failure::Input(_) => None,
            Failure::Infeasible { report, .. }
            | Failure::Solver { report, .. }
            | Failure::Inconclusive { report, .. } => Some(report),
        }
    }
}

use runtime::lossless::{MissionFill, Verdict};
pub use runtime::lossless::{
    Recentring, PROOF_BOX, RECENTRE_LIMIT, RECENTRE_SHIFT, RETRY_REGULARIZATION,
    RETRY_STEP_FRACTION,
};

/// One solve at one tf (runtime's engine), keeping the lowering's parameters.
type Run = runtime::lossless::Run<crate::convexify::lossless::Params>;
/// Runtime's engine over the seam, with the IR as its mission (`crate::lower::IrMission`).
type Engine<'a> = runtime::lossless::Engine<MissionFill<IrMission<'a>>>;

/// A lowering or solver-setup error of the engine as the compiler's diagnostics: E0603 when
/// Clarabel refused the program, else E0505 on the constraint it names.
fn engine_failure(lp: &LosslessProblem, e: LowerError) -> Failure {
    match e {
        LowerError::Solver(what) => Failure::Input(vec![Diagnostic::error(
            "E0603",
            format!("the solver could not be set up: {what}"),
            lp.mission.span,
        )]),
        e => Failure::Input(vec![lower_diag(lp, &e)]),
    }
}

fn lower_diag(lp: &LosslessProblem, e: &LowerError) -> Diagnostic {
    let span = match e {
        LowerError::Constraint { constraint, .. } => lp
            .mission
            .constraints
            .get(*constraint)
            .map_or(lp.mission.span, |c| c.span),
        _ => lp.mission.span,
    };
    Diagnostic::error(
        "E0505",
        format!("`convexify lossless` cannot lower this mission: {e}"),
        span,
    )
}

/// The physical node data of a solver iterate (unscaled `x`).
fn node_data(x: &[f64], nodes: usize, tf: f64) -> NodeData {
    let mut d = NodeData::default();
    for k in 0..nodes {
        let b = k * PER_NODE;
        let get = |i: usize| x.get(b + i).copied().unwrap_or(f64::NAN);
        let m = get(6).exp();
        let u = [get(7), get(8), get(9)];
        d.t.push(node_time(k, nodes, tf));
        d.r.push([get(0), get(1), get(2)]);
        d.v.push([get(3), get(4), get(5)]);
        d.m.push(m);
        d.u.push(u);
        d.thrust.push([u[0] * m, u[1] * m, u[2] * m]);
        d.sigma.push(get(10));
    }
    d
}

/// States and controls of the mission's model at every node, in model order.
fn model_values(lp: &LosslessProblem, d: &NodeData) -> (Vec<Vec<Tensor>>, Vec<Vec<Tensor>>) {
    let model = &lp.mission.model;
    let pm = lp.pm;
    let mut states = Vec::with_capacity(d.t.len());
    let mut controls = Vec::with_capacity(d.t.len());
    for k in 0..d.t.len() {
        let mut s: Vec<Tensor> = model
            .states
            .iter()
            .map(|v| Tensor {
                shape: v.shape,
                data: vec![0.0; v.shape.len()],
            })
            .collect();
        s[pm.r] = Tensor::vector(d.r[k].to_vec());
        s[pm.v] = Tensor::vector(d.v[k].to_vec());
        s[pm.m] = Tensor::scalar(d.m[k]);
        let mut c: Vec<Tensor> = model
            .controls
            .iter()
            .map(|v| Tensor {
                shape: v.shape,
                data: vec![0.0; v.shape.len()],
            })
            .collect();
        c[pm.thrust] = Tensor::vector(d.thrust[k].to_vec());
        states.push(s);
        controls.push(c);
    }
    (states, controls)
}

/// Physical value of stage `j`'s objective on a node trajectory.
fn goal_value(
    lp: &LosslessProblem,
    dps: &[deps::Deps],
    j: usize,
    d: &NodeData,
    tf: f64,
    inputs: &[Tensor],
) -> Option<f64> {
    let value = match lp.goals.get(j)? {
        Goal::FinalMass { value, .. } | Goal::Conic { value, .. } => *value,
    };
    let (st, ct) = model_values(lp, d);
    let nodes = Nodes {
        states: &st,
        controls: &ct,
        times: &d.t,
        tf,
        inputs,
    };
    eval_at(
        &lp.mission.exprs,
        dps,
        value,
        &nodes,
        d.t.len().checked_sub(1)?,
    )
    .ok()?
    .data
    .first()
    .copied()
}

fn goal_sense(g: &Goal) -> Sense {
    match g {
        Goal::FinalMass { sense, .. } | Goal::Conic { sense, .. } => *sense,
    }
}

fn final_mass_bounds(lp: &LosslessProblem, inputs: &[Tensor]) -> Vec<f64> {
    lp.final_mass_bounds(inputs)
}

/// Stage `j` improves with a larger final mass (minimum fuel): probed at two final masses.
pub(crate) fn wants_more_final_mass(
    lp: &LosslessProblem,
    dps: &[deps::Deps],
    j: usize,
    inputs: &[Tensor],
) -> bool {
    let Some(Goal::FinalMass { sense, .. }) = lp.goals.get(j) else {
        return false;
    };
    let Some(p) = lp.params(inputs) else {
        return false;
    };
    let probe = |mf: f64| {
        let d = NodeData {
            t: vec![0.0, 1.0],
            r: vec![[0.0; 3]; 2],
            v: vec![[0.0; 3]; 2],
            m: vec![p.m_wet, mf],
            thrust: vec![[0.0; 3]; 2],
            u: vec![[0.0; 3]; 2],
            sigma: vec![0.0; 2],
        };
        goal_value(lp, dps, j, &d, 1.0, inputs)
    };
    match (probe(p.m_wet), probe(0.5 * p.m_wet)) {
        (Some(a), Some(b)) => {
            if *sense == Sense::Minimize {
                a < b
            } else {
                a > b
            }
        }
        _ => false,
    }
}

/// The value of a state fixed by an `initial`/`final` condition `state = constant`.
fn fixed_state(lp: &LosslessProblem, state: usize, at: At, inputs: &[Tensor]) -> Option<Vec<f64>> {
    let pt = crate::eval::Point {
        inputs,
        ..crate::eval::Point::EMPTY
    };
    lp.items
        .iter()
        .filter(|it| it.at == at && it.rel == Relation::Eq)
        .filter(|it| matches!(lp.mission.exprs.node(it.lhs), Node::State(i) if *i == state))
        .find_map(|it| crate::eval::eval(&lp.mission.exprs, it.rhs, &pt).ok())
        .map(|t| t.data)
}

/// Necessary bounds on tf, to narrow the search bracket.
///
/// Thesis Eq. 5.41 (after Açıkmeşe & Ploen 2007): t_min = (m_wet − m_dry)‖v0‖/ρ2,
/// t_max = (m_wet − m_dry)/(α ρ1). Tighter, from the velocity budget: the thrust must supply
/// Δv(tf) = ‖v_f − v0 − g tf‖ ≤ ∫‖u‖ dt = (1/α) ln(m0/m(tf)) (Tsiolkovsky), and
/// m(tf) ≥ m_dry gives Δv(tf) ≤ ln(m_wet/m_dry)/α (an upper bound on tf), while
/// ‖u‖ ≤ ρ2/m(t) with m(t) ≥ m_wet − α ρ2 t gives Δv(tf) ≤ −ln(1 − α ρ2 tf/m_wet)/α (a lower
/// bound). Both hold for every feasible trajectory, whatever the other constraints.
pub fn physical_bounds(lp: &LosslessProblem, inputs: &[Tensor]) -> Option<(f64, f64)> {
    let p = lp.params(inputs)?;
    let m_dry = final_mass_bounds(lp, inputs)
        .into_iter()
        .fold(f64::NAN, f64::max);
    let v0 = fixed_state(lp, lp.pm.v, At::Initial, inputs)?;
    let fuel = p.m_wet - m_dry;
    if !(fuel > 0.0 && p.rho2 > 0.0 && p.alpha > 0.0) {
        return None;
    }
    let norm0 = v0.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut t_min = fuel * norm0 / p.rho2;
    let mut t_max = if p.rho1 > 0.0 {
        fuel / (p.alpha * p.rho1)
    } else {
        f64::INFINITY
    };
    if let (Some(vf), true) = (fixed_state(lp, lp.pm.v, At::Final, inputs), v0.len() == 3) {
        if vf.len() == 3 && t_max.is_finite() {
            let dv = |tf: f64| {
                (0..3)
                    .map(|i| (vf[i] - v0[i] - p.g[i] * tf).powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            let reach = |tf: f64| {
                let left = 1.0 - p.alpha * p.rho2 * tf / p.m_wet;
                if left <= 0.0 {
                    f64::INFINITY
                } else {
                    -left.ln() / p.alpha
                }
            };
            let budget = (p.m_wet / m_dry).ln() / p.alpha;
            let ok = |tf: f64| dv(tf) <= reach(tf) && dv(tf) <= budget;
            // Δv is convex in tf and both right-hand sides are monotone: the set is an
            // interval; scan it at 0.01 s (cheap arithmetic).
            let h = 0.01;
            let n = ((t_max - t_min) / h).ceil().min(1e7) as usize;
            let ts = (0..=n).map(|k| t_min + k as f64 * h);
            let feasible: Vec<f64> = ts.filter(|&t| ok(t)).collect();
            if let (Some(&a), Some(&b)) = (feasible.first(), feasible.last()) {
                t_min = (a - h).max(t_min);
                t_max = (b + h).min(t_max);
            }
        }
    }
    Some((t_min, t_max))
}

/// The second-order Taylor lower bound is used when it raises the minimum thrust by at most
/// this fraction anywhere in the mass band ([`lower_bound_excess`]); otherwise the lower bound
/// is the exact exponential cone. See docs/performance.md for the measured costs.
pub const TAYLOR_TOLERANCE: f64 = 1e-3;

/// How much the second-order Taylor lower bound `ρ1 e^{−z_c}(1 − δ + δ²/2)` (A&P 2007 Eq. 36)
/// raises the minimum thrust at worst: the largest [`taylor_excess`] over the nodes at `tf` of
/// the mass band above its bottom (`ln m_dry` when a final mass bound is kept). 0 when ρ1 = 0.
pub fn lower_bound_excess(
    lp: &LosslessProblem,
    inputs: &[Tensor],
    tf: f64,
    grid: Grid,
    scheme: Scheme,
) -> f64 {
    let Some(p) = lp.params(inputs) else {
        return f64::INFINITY;
    };
    if p.rho1 <= 0.0 {
        return 0.0;
    }
    if !(tf.is_finite() && tf > 0.0 && p.m_wet > 0.0) {
        return f64::INFINITY;
    }
    let nodes = node_count(grid, tf).max(2);
    let step = crate::discretize::Step::new(scheme, tf / (nodes - 1) as f64);
    let band = mass_band(&p, step.ws, step.ws1, nodes);
    let floor = lp.final_mass_floor(inputs);
    (0..nodes)
        .map(|k| {
            let t = node_time(k, nodes, tf);
            let hi = band.hi[k];
            let base = band.lo[k]
                .unwrap_or_else(|| (p.m_wet - p.alpha * p.rho2 * t).max(1e-6 * p.m_wet).ln());
            let bottom = floor.map_or(base, |f| base.max(f)).min(hi);
            taylor_excess(hi - bottom)
        })
        .fold(0.0, f64::max)
}

/// The lower thrust bound's form for a mission: the second-order cone while its restriction
/// stays within [`TAYLOR_TOLERANCE`] at the longest tf the solve may try, else the exponential
/// cone; and that worst-case restriction.
pub fn choose_lower_bound(
    lp: &LosslessProblem,
    inputs: &[Tensor],
    tf_max: f64,
    grid: Grid,
    scheme: Scheme,
) -> (LowerBound, f64) {
    let excess = lower_bound_excess(lp, inputs, tf_max, grid, scheme);
    let form = if excess <= TAYLOR_TOLERANCE {
        LowerBound::Taylor
    } else {
        LowerBound::Exponential
    };
    (form, excess)
}

/// Solves a checked mission with lossless convexification.
pub fn solve(
    mission: &Mission,
    inputs: &[Tensor],
    opts: &SolveOptions,
) -> Result<Solution, Failure> {
    let start = Instant::now();
    let lp = lossless(mission).map_err(Failure::Input)?;
    // Iterative refinement off by default: it costs ~40 % of Clarabel's time on these
    // programs and changes the fuel by < 1e-6 relative (docs/performance.md); a mission can
    // turn it back on with `solver { iterative_refinement_enable = 1 }`.
    let mut settings = Settings {
        iterative_refinement_enable: false,
        ..Settings::default()
    };
    for (k, v) in &mission.solver.entries {
        if let Err(e) = settings.apply(k, *v) {
            return Err(Failure::Input(vec![Diagnostic::error(
                "E0211",
                e.to_string(),
                mission.span,
            )]));
        }
    }
    let scheme = opts
        .scheme
        .unwrap_or_else(|| crate::discretize::scheme(mission.horizon.method));
    let tf_max = match mission.horizon.time {
        TimeOfFlight::Fixed(tf) => tf,
        TimeOfFlight::Search { lo, hi } => physical_bounds(&lp, inputs)
            .filter(|&(a, b)| a.max(lo) <= b.min(hi))
            .map_or(hi, |(_, b)| b.min(hi)),
        TimeOfFlight::Free { guess, .. } => guess,
    };
    let (lower_bound, taylor_excess) = match opts.lower_bound {
        Some(form) => (
            form,
            lower_bound_excess(&lp, inputs, tf_max, mission.horizon.grid, scheme),
        ),
        None => choose_lower_bound(&lp, inputs, tf_max, mission.horizon.grid, scheme),
    };
    let template = crate::lower::template(&lp);
    let mut engine = Engine::new(
        MissionFill::new(
            IrMission {
                lp: &lp,
                inputs,
                template: &template,
            },
            mission.horizon.grid,
            Options {
                scheme,
                scaling: opts.scaling,
                lower_bound,
            },
        ),
        settings,
        start.elapsed().as_secs_f64(),
    );
    let dps = deps::all(&lp.mission.exprs);
    let stages = lp.goals.len().max(1);
    let mut bounds: Vec<f64> = Vec::new();
    let mut results: Vec<StageResult> = Vec::new();
    let mut best_run: Option<(f64, Run)> = None;
    let mut recentring = Recentring::default();
    let mut outer_objective = None;
    for stage in 0..stages {
        let stage_start = (engine.iterations, engine.solves);
        let mut best: Option<(f64, f64, Run)> = None; // (value, tf, run)
        let mut first_infeasible: Option<(f64, Run)> = None;
        let mut first_inconclusive: Option<(f64, Run)> = None;
        let mut last_failed: Option<(f64, Run)> = None;
        let mut fatal: Option<Failure> = None;
        // The top of the tf bracket when the fuel budget narrowed it (for E0601).
        let mut cut: Option<f64> = None;
        let sense = lp.goals.get(stage).map_or(Sense::Minimize, goal_sense);
        let sign = if sense == Sense::Minimize { 1.0 } else { -1.0 };
        let dry = final_mass_bounds(&lp, inputs);
        let relax = !dry.is_empty() && wants_more_final_mass(&lp, &dps, stage, inputs);
        let mut eval_tf = |tf: f64, engine: &mut Engine| -> Option<f64> {
            if fatal.is_some() {
                return None;
            }
            let run = match engine.evaluate(tf, stage, &bounds, relax) {
                Ok(r) => r,
                Err(e) => {
                    fatal = Some(engine_failure(&lp, e));
                    return None;
                }
            };
            match run.verdict {
                Verdict::Solved => {
                    let nodes = node_count(lp.mission.horizon.grid, tf);
                    let d = node_data(&run.x, nodes, tf);
                    let v = goal_value(&lp, &dps, stage, &d, tf, inputs)?;
                    if best.as_ref().is_none_or(|b| sign * v < sign * b.0) {
                        best = Some((v, tf, run));
                    }
                    Some(sign * v)
                }
                Verdict::Infeasible => {
                    if first_infeasible.is_none() {
                        first_infeasible = Some((tf, run));
                    }
                    None
                }
                Verdict::Inconclusive => {
                    if first_inconclusive.is_none() {
                        first_inconclusive = Some((tf, run));
                    }
                    None
                }
                Verdict::Failed => {
                    last_failed = Some((tf, run));
                    None
                }
            }
        };
        let history: Vec<(f64, Option<f64>)> = match mission.horizon.time {
            TimeOfFlight::Fixed(tf) => {
                let v = eval_tf(tf, &mut engine);
                vec![(tf, v)]
            }
            TimeOfFlight::Search { lo, hi } => {
                let (mut a, mut b) = (lo, hi);
                if let Some((tmin, tmax)) = physical_bounds(&lp, inputs) {
                    // Only narrow the bracket; an empty intersection keeps the user's bracket.
                    if tmin.max(lo) <= tmax.min(hi) {
                        a = tmin.max(lo);
                        b = tmax.min(hi);
                        if b < hi {
                            cut = Some(b);
                        }
                    }
                }
                match mission.horizon.grid {
                    Grid::Step(step) => {
                        let na = (a / step - 1e-9).ceil() as i64;
                        let nb = (b / step + 1e-9).floor() as i64;
                        let r = minimize_integer(na.max(1), nb.max(na.max(1)), |n| {
                            eval_tf(n as f64 * step, &mut engine)
                        });
                        match r {
                            Ok(r) => r
                                .history
                                .into_iter()
                                .map(|(n, v)| (n as f64 * step, v))
                                .collect(),
                            Err(SearchError::NoFeasible { history, .. }) => history
                                .into_iter()
                                .map(|(n, v)| (n as f64 * step, v))
                                .collect(),
                            Err(SearchError::BadBracket(m)) => {
                                return Err(Failure::Input(vec![Diagnostic::error(
                                    "E0604",
                                    format!("bad tf search bracket: {m}"),
                                    mission.horizon.span,
                                )]))
                            }
                        }
                    }
                    Grid::Nodes(_) => {
                        // The fuel is flat in tf near the optimum (refs/cases.md): a quarter second is plenty.
                        let tol = 0.25;
                        match minimize_continuous(a, b, tol, |tf| eval_tf(tf, &mut engine)) {
                            Ok(r) => r.history,
                            Err(SearchError::NoFeasible { history, .. }) => history,
                            Err(SearchError::BadBracket(m)) => {
                                return Err(Failure::Input(vec![Diagnostic::error(
                                    "E0604",
                                    format!("bad tf search bracket: {m}"),
                                    mission.horizon.span,
                                )]))
                            }
                        }
                    }
                }
            }
            TimeOfFlight::Free { .. } => Vec::new(),
        };
        if let Some(f) = fatal {
            return Err(f);
        }
        // The final mass bounds were left out of the search (see `FillArgs::relax_final_mass`):
        // the optimum must meet them, or no tf can.
        if relax {
            if let Some((_, tf, run)) = &best {
                let nodes = node_count(lp.mission.horizon.grid, *tf);
                let m_n = node_data(&run.x, nodes, *tf)
                    .m
                    .last()
                    .copied()
                    .unwrap_or(f64::NAN);
                if m_n.is_nan() || dry.iter().any(|&c| m_n < c * (1.0 - 1e-7)) {
                    let tf = *tf;
                    best = None;
                    let r = engine
                        .evaluate(tf, stage, &bounds, false)
                        .map_err(|e| engine_failure(&lp, e))?;
                    match r.verdict {
                        Verdict::Solved => {
                            let v = goal_value(
                                &lp,
                                &dps,
                                stage,
                                &node_data(&r.x, nodes, tf),
                                tf,
                                inputs,
                            )
                            .unwrap_or(f64::NAN);
                            best = Some((v, tf, r));
                        }
                        Verdict::Infeasible => {
                            // The other tf tried were judged with the bound left out: only
                            // this one's proof stands.
                            first_infeasible = Some((tf, r));
                            first_inconclusive = None;
                            last_failed = None;
                        }
                        Verdict::Inconclusive => first_inconclusive = Some((tf, r)),
                        Verdict::Failed => last_failed = Some((tf, r)),
                    }
                }
            }
        }
        // At the chosen tf: the outer approximation (a bound from the other side, and a mass
        // profile to put the tangent on), then the tangent moved onto the solution until it
        // settles.
        if let Some((v, tf, run)) = best.take_if(|_| opts.recentre) {
            let nodes = node_count(lp.mission.horizon.grid, tf);
            let value = |r: &Run| {
                goal_value(&lp, &dps, stage, &node_data(&r.x, nodes, tf), tf, inputs)
                    .map(|v| sign * v)
            };
            let (run, info, outer) = engine
                .refine(tf, stage, &bounds, run, value)
                .map_err(|e| engine_failure(&lp, e))?;
            let v = goal_value(&lp, &dps, stage, &node_data(&run.x, nodes, tf), tf, inputs)
                .unwrap_or(v);
            recentring = info;
            let relaxed = node_data(&outer.x, nodes, tf);
            outer_objective = outer
                .status
                .has_solution()
                .then(|| goal_value(&lp, &dps, stage, &relaxed, tf, inputs))
                .flatten();
            best = Some((v, tf, run));
        }
        match best {
            Some((v, tf, run)) => {
                let nodes = node_count(lp.mission.horizon.grid, tf);
                results.push(StageResult {
                    tf,
                    nodes,
                    value: v,
                    history,
                    iterations: Iterations {
                        solver: engine.iterations - stage_start.0,
                        outer: engine.solves - stage_start.1,
                    },
                });
                let tol = opts.stage_tolerance * v.abs().max(1.0);
                bounds.push(v + sign * tol);
                best_run = Some((tf, run));
            }
            None => {
                let timing = TimingMs {
                    compile: engine.compile * 1e3,
                    solve: engine.solve * 1e3,
                    total: start.elapsed().as_secs_f64() * 1e3,
                };
                return Err(no_solution(
                    &lp,
                    stage,
                    history,
                    Unsolved {
                        infeasible: first_infeasible,
                        inconclusive: first_inconclusive,
                        failed: last_failed,
                    },
                    &engine,
                    timing,
                    cut,
                ));
            }
        }
    }
    let Some((tf, run)) = best_run else {
        return Err(Failure::Input(vec![Diagnostic::error(
            "E0215",
            "mission without an objective",
            mission.span,
        )]));
    };
    let nodes = node_count(lp.mission.horizon.grid, tf);
    let data = node_data(&run.x, nodes, tf);
    // The inversion: (z, u, σ) → m = e^z, T = u·m, in the model's order.
    let (x, u) = model_order(&lp, &data);
    let (objective, outputs) = crate::solution::evaluate(mission, inputs, &data.t, &x, &u, tf);
    let relaxation_gap: Vec<f64> = (0..nodes)
        .map(|k| {
            let nu = data.u[k].iter().map(|x| x * x).sum::<f64>().sqrt();
            (data.sigma[k] - nu) / data.sigma[k].abs().max(1e-12)
        })
        .collect();
    let loose_nodes: Vec<usize> = (0..nodes)
        .filter(|&k| relaxation_gap[k] > TIGHTNESS_TOLERANCE)
        .collect();
    let checks = if opts.checks {
        crate::solution::check(
            mission,
            inputs,
            &data.t,
            &x,
            &u,
            tf,
            &CheckOptions {
                hold: runtime::Hold::Foh,
                substeps: CHECK_SUBSTEPS,
            },
        )
    } else {
        Checks::default()
    };
    // The user's constraints, the relaxation's tightness and the model's own dynamics at
    // the nodes decide the status.
    let mut diagnostics = Vec::new();
    if opts.checks && !(checks.holds() && loose_nodes.is_empty()) {
        diagnostics.push(checks::e0606(
            &lp,
            &checks,
            &loose_nodes,
            &relaxation_gap,
            &data,
        ));
    }
    let status = if diagnostics.iter().any(|d| d.code == "E0606") {
        ReportStatus::Inaccurate
    } else {
        ReportStatus::from(run.status)
    };
    let stages = results
        .iter()
        .enumerate()
        .map(|(j, r)| crate::solution::Stage {
            status: ReportStatus::Optimal,
            objective: r.value,
            bound: bounds.get(j).copied().filter(|_| j + 1 < results.len()),
            iterations: r.iterations,
        })
        .collect();
    let timing = TimingMs {
        compile: engine.compile * 1e3,
        solve: engine.solve * 1e3,
        total: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok(Solution {
        mission: mission.name.clone(),
        method: Method::Lossless,
        status,
        tf,
        nodes,
        t: data.t.clone(),
        n_x: x.len() / nodes.max(1),
        n_u: u.len() / nodes.max(1),
        x,
        u,
        objective,
        stages,
        outputs,
        iterations: Iterations {
            solver: engine.iterations,
            outer: engine.solves,
        },
        timing,
        checks,
        diagnostics,
        details: crate::solution::Details::Lossless(Box::new(LosslessDetails {
            solver_status: run.status,
            searches: results,
            data,
            relaxation_gap,
            loose_nodes,
            lower_bound,
            taylor_excess,
            recentring,
            outer_objective,
            solves: engine.solves,
            retries: engine.retries,
            rebuilds: engine.rebuilds,
            last_iterations: run.iterations,
            params: run.extra,
            lp: Box::new(lp.clone()),
        })),
        mission_ir: Box::new(mission.clone()),
        inputs: inputs.to_vec(),
    })
}

/// States and controls of a lossless node trajectory in the model's order, node-major (the
/// inversion of the change of variables: the physical `r`, `v`, `m = e^z`, `T = u·m`).
pub(crate) fn model_order(lp: &LosslessProblem, d: &NodeData) -> (Vec<f64>, Vec<f64>) {
    let (states, controls) = model_values(lp, d);
    let flat = |v: &[Vec<Tensor>]| {
        v.iter()
            .flat_map(|row| row.iter().flat_map(|t| t.data.iter().copied()))
            .collect::<Vec<f64>>()
    };
    (flat(&states), flat(&controls))
}

/// E0601 (infeasible at every tf tried) or E0603 (solver failures).
#[allow(clippy::too_many_arguments)]
fn no_solution(
    lp: &LosslessProblem,
    stage: usize,
    history: Vec<(f64, Option<f64>)>,
    unsolved: Unsolved,
    engine: &Engine,
    timing: TimingMs,
    cut: Option<f64>,
) -> Failure {
    let ms = &lp.mission;
    let tried = tried_text(&history);
    let mut report = SolveReport {
        mission: ms.name.clone(),
        status: ReportStatus::Infeasible,
        method: Method::Lossless,
        tf: f64::NAN,
        nodes: 0,
        objective: Vec::new(),
        outputs: Named::new(),
        final_state: Named::new(),
        iterations: Iterations {
            solver: engine.iterations,
            outer: engine.solves,
        },
        timing_ms: timing,
        max_violation: MaxViolation::unknown(),
        max_relative_violation: MaxViolation::unknown(),
        warnings: Vec::new(),
        stages: Vec::new(),
    };
    // Infeasible only when every tf tried was proven so.
    let Unsolved {
        infeasible,
        inconclusive,
        failed,
    } = unsolved;
    let infeasible = infeasible.filter(|_| inconclusive.is_none() && failed.is_none());
    if let (None, Some((tf, run))) = (&infeasible, inconclusive) {
        return inconclusive_failure(lp, tf, run, &tried, report);
    }
    match (infeasible, failed) {
        (Some((tf, run)), _) => {
            let mut d = Diagnostic::error(
                "E0601",
                format!("mission `{}` is infeasible", ms.name),
                ms.span,
            )
            .with_label(format!(
                "no trajectory satisfies every constraint (tf tried: {tried})"
            ))
            .with_note("proven on an outer approximation of the thrust bounds (the secant of ρ2 e^(−z) over the mass band, the lower bound exact or below it), a problem that contains the mission's: its infeasibility certificate was checked independently of the solver");
            let nodes = node_count(ms.horizon.grid, tf);
            let structure_tags = crate::lower::Structure::build(
                lp,
                nodes,
                engine.fill.options,
                &FillArgs {
                    tf,
                    inputs: engine.fill.mission.inputs,
                    stage,
                    bounds: &[],
                    relax_final_mass: false,
                    approximation: Approximation::Outer,
                },
            )
            .map(|s| s.tags)
            .unwrap_or_default();
            let empty = runtime::ConeProgram::default();
            let program = run.program.as_ref().unwrap_or(&empty);
            let z = runtime::minimal_certificate(program, &engine.settings)
                .ok()
                .flatten()
                .unwrap_or_else(|| run.z.clone());
            let scale = runtime::RowScale {
                a: &program.a,
                b: &program.b,
            };
            let mut blame = runtime::rank_certificate(
                &z,
                &program.row_origin,
                Some(scale),
                &Default::default(),
            )
            .unwrap_or_default();
            // The user's constraints first: the dynamics and the relaxation take part in every
            // conflict, so they are named only after them.
            blame.sort_by_key(|b| {
                let kind = structure_tags.get(b.tag as usize).map(|t| t.kind);
                matches!(kind, Some(TagKind::Dynamics(_)) | Some(TagKind::Relaxation))
            });
            let mut named = 0;
            let mut out_of_reach = false;
            for b in blame {
                let Some(t) = structure_tags.get(b.tag as usize) else {
                    continue;
                };
                let user = !matches!(t.kind, TagKind::Dynamics(_) | TagKind::Relaxation);
                if !user && named > 0 {
                    continue;
                }
                let where_ = match (b.nodes.first(), b.nodes.last()) {
                    (Some(a), Some(z)) if a.first == z.last => {
                        format!(
                            " at node {} (t = {:.1} s)",
                            a.first,
                            node_time(a.first as usize, nodes, tf)
                        )
                    }
                    (Some(a), Some(z)) => format!(
                        " at nodes {}–{} (t = {:.1}–{:.1} s)",
                        a.first,
                        z.last,
                        node_time(a.first as usize, nodes, tf),
                        node_time(z.last as usize, nodes, tf)
                    ),
                    _ => String::new(),
                };
                d = d.with_secondary(
                    t.span,
                    format!("{}{where_} is in conflict (tf = {tf:.1} s)", t.name),
                );
                out_of_reach |= match t.kind {
                    TagKind::Constraint(i) => {
                        ms.constraints.get(i).is_some_and(|c| c.at == At::Final)
                    }
                    TagKind::MassBounds => true,
                    _ => false,
                };
                named += 1;
                if named >= 6 {
                    break;
                }
            }
            if let Some(t_hi) = cut {
                let dry = lp.items.iter().find(|it| {
                    it.kind == ItemKind::MassBound
                        && it.rel == Relation::Ge
                        && (it.at == At::Final || matches!(ms.exprs.node(it.lhs), Node::Final(_)))
                });
                if let Some(c) = dry.and_then(|it| ms.constraints.get(it.constraint)) {
                    let why = format!(
                        "with this fuel no descent can last longer than {t_hi:.1} s (velocity budget ln(m_wet/m_dry)/α), and none shorter reaches the target"
                    );
                    if d.secondary.iter().any(|l| l.span == c.span) {
                        d = d.with_note(format!("the final mass bound: {why}"));
                    } else {
                        d = d.with_secondary(c.span, why);
                    }
                    out_of_reach = true;
                }
            }
            if stage > 0 {
                d = d.with_note(format!(
                    "stage {} is infeasible once stage {}'s optimum is kept",
                    stage + 1,
                    stage
                ));
            }
            if out_of_reach && matches!(lp.goals.first(), Some(Goal::FinalMass { .. })) {
                d = d.with_help(
                    "if the target is out of reach, minimize the landing error instead: `minimize norm(horizontal(final(r)))` with `final { altitude(r) = 0 m }`, then `then minimize fuel` (Blackmore, Açıkmeşe & Scharf 2010)",
                );
            }
            let data = node_data(&run.x, nodes, tf);
            report.nodes = data.t.len();
            Failure::Infeasible {
                diagnostic: Box::new(d),
                report: Box::new(report),
            }
        }
        (None, failed) => {
            let (status, best) = match &failed {
                Some((tf, run)) => (
                    Some(run.status),
                    Some(Box::new(node_data(
                        &run.x,
                        node_count(ms.horizon.grid, *tf),
                        *tf,
                    ))),
                ),
                None => (None, None),
            };
            let what = status.map_or("no solve was possible".to_string(), |s| s.to_string());
            report.status = status.map_or(ReportStatus::Failed, ReportStatus::from);
            if let Some((tf, _)) = &failed {
                report.tf = *tf;
            }
            if let Some(b) = &best {
                report.nodes = b.t.len();
                push_final(&mut report, lp, b);
            }
            let d = Diagnostic::error("E0603", format!("the solver failed on mission `{}`: {what}", ms.name), ms.span)
                .with_label(format!("tf tried: {tried}"))
                .with_help("raise `solver { max_iter = … }` or loosen the tolerances; the best iterate is kept in the report");
            Failure::Solver {
                diagnostic: Box::new(d),
                report: Box::new(report),
                best,
            }
        }
    }
}

/// The tf that could not be solved, by what the solves there established.
struct Unsolved {
    infeasible: Option<(f64, Run)>,
    inconclusive: Option<(f64, Run)>,
    failed: Option<(f64, Run)>,
}

/// E0605: the inner approximation found no solution at `tf` and the outer one did not prove
/// that none exists.
fn inconclusive_failure(
    lp: &LosslessProblem,
    tf: f64,
    run: Run,
    tried: &str,
    mut report: SolveReport,
) -> Failure {
    let ms = &lp.mission;
    let nodes = node_count(ms.horizon.grid, tf);
    let relaxed = run
        .status
        .has_solution()
        .then(|| Box::new(node_data(&run.x, nodes, tf)));
    report.status = ReportStatus::Failed;
    report.tf = tf;
    if let Some(b) = &relaxed {
        report.nodes = b.t.len();
        push_final(&mut report, lp, b);
    }
    let span = ms
        .constraints
        .get(lp.thrust_constraint)
        .map_or(ms.span, |c| c.span);
    let d = Diagnostic::error(
        "E0605",
        format!(
            "lossless convexification found no trajectory for mission `{}` at tf = {tf:.2} s, but cannot prove that none exists",
            ms.name
        ),
        ms.span,
    )
    .with_label(format!("tf tried: {tried}"))
    .with_secondary(
        span,
        if relaxed.is_some() {
            "a relaxation of these thrust bounds has a solution, their convex restriction has none"
        } else {
            "neither the restriction nor the relaxation of these thrust bounds could be solved"
        },
    )
    .with_note("lossless convexification solves a convex restriction of the thrust bounds ρ1 ≤ ‖T‖ ≤ ρ2 in z = ln m (Açıkmeşe & Ploen 2007); when it is empty, only a relaxation whose certificate proves infeasibility may say `infeasible`")
    .with_help("use `convexify successive` (or `convexify auto`, which falls back to it), or change tf");
    Failure::Inconclusive {
        diagnostic: Box::new(d),
        report: Box::new(report),
        relaxed,
        tf,
    }
}

/// `85 s` or `131 values in 20–150 s`.
fn tried_text(history: &[(f64, Option<f64>)]) -> String {
    match history {
        [] => "none".into(),
        [(t, _)] => format!("{t:.2} s"),
        _ => {
            let lo = history.iter().map(|h| h.0).fold(f64::INFINITY, f64::min);
            let hi = history
                .iter()
                .map(|h| h.0)
                .fold(f64::NEG_INFINITY, f64::max);
            format!("{} values in {lo:.1}–{hi:.1} s", history.len())
        }
    }
}

fn push_final(report: &mut SolveReport, lp: &LosslessProblem, d: &NodeData) {
    let model = &lp.mission.model;
    let Some(last) = d.t.len().checked_sub(1) else {
        return;
    };
    for (i, s) in model.states.iter().enumerate() {
        let v = if i == lp.pm.r {
            FinalValue::Vector(d.r[last].to_vec())
        } else if i == lp.pm.v {
            FinalValue::Vector(d.v[last].to_vec())
        } else {
            FinalValue::Scalar(d.m[last])
        };
        report.final_state.push(s.name.clone(), v);
    }
}

/// SI unit text of a dimension (`m/s^2`, `kg`, `N`).
pub fn unit_text(d: Dim) -> String {
    if d == (Dim {
        length: 1,
        mass: 1,
        time: -2,
    }) {
        return "N".into();
    }
    let mut num = Vec::new();
    let mut den = Vec::new();
    for (name, e) in [("kg", d.mass), ("m", d.length), ("s", d.time)] {
        let p = |k: i8| {
            if k.abs() == 1 {
                name.to_string()
            } else {
                format!("{name}^{}", k.abs())
            }
        };
        if e > 0 {
            num.push(p(e));
        } else if e < 0 {
            den.push(p(e));
        }
    }
    let n = if num.is_empty() {
        if den.is_empty() {
            String::new()
        } else {
            "1".into()
        }
    } else {
        num.join("*")
    };
    if den.is_empty() {
        n
    } else {
        format!("{n}/{}", den.join("/"))
    }
}
