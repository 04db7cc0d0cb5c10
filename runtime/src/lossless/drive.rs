//! The lossless solve's driver, generic over the mission: what `descent solve` runs under
//! `convexify lossless` and what an emitted solver crate runs, so that both give the same
//! answer at any inputs (ARCHITECTURE.md, "Emitted solvers").
//!
//! [`solve`] (or [`solve_in`], on an engine the caller keeps) =
//!
//! 1. the tf bracket narrowed by necessary conditions ([`physical_bounds`]);
//! 2. the lower thrust bound's form ([`choose_lower_bound`]: the second-order cone while its
//!    restriction stays within [`TAYLOR_TOLERANCE`] at the longest tf the solve may try, else
//!    the exponential cone), part of the structure;
//! 3. for each lexicographic stage: the tf search over [`crate::search`] (`time = T`: that tf;
//!    `time = search(lo .. hi)` on a `step` grid: integer golden section on the node count, on a
//!    `nodes` grid: continuous golden section to [`TF_TOLERANCE`]), each tf evaluated by
//!    [`Engine::evaluate`] (relax-then-check: the inner approximation, and when it has no
//!    solution the outer one, whose checked certificate proves the tf infeasible); a minimum-fuel
//!    stage searches with the final mass bounds left out and checks them at its optimum
//!    ([`wants_more_final_mass`]); at the chosen tf, the outer bound and the tangent re-centred
//!    ([`Engine::refine`]); the stage's optimum is then kept by later stages within
//!    [`DriveSettings::stage_tolerance`];
//! 4. the inversion of the change of variables at the last stage's solution: `m = e^z`,
//!    `T = u·m` ([`NodeData`]).
//!
//! Contract: everything mission-specific comes through [`LosslessMission`] (values at the
//! mission's inputs, which the mission holds); the result is plain data. The driver decides
//! only what its solves establish: a [`DriveOutcome`]'s trajectory is a solution of the inner
//! approximation, a restriction of the user's thrust bounds, at the solver's tolerance; whether
//! the user's own constraints and dynamics hold at the nodes is the caller's check (the
//! compiler evaluates its IR and propagates the model; `optimal` is claimed only after it). A
//! [`DriveError::NoSolution`] says per tf what was established ([`Verdict`]): infeasible only
//! when proven on the relaxation. Bad input (a parameter out of range, a form the mission cannot
//! give, a bad bracket) is a [`DriveError`], never a panic.

use super::band::{mass_band, taylor_excess, Params};
use super::rows::{GoalKind, LosslessMission, LowerBound, LowerError, Options, Sense, PER_NODE};
use super::step::{node_count, node_time, Grid, Scheme, Step};
use super::{Engine, Fill, MissionFill, Recentring, Run, Verdict};
use crate::{minimize_continuous, minimize_integer, Iterations, SearchError, Settings};

/// The second-order Taylor lower bound is used when it raises the minimum thrust by at most
/// this fraction anywhere in the mass band ([`lower_bound_excess`]); otherwise the lower bound
/// is the exact exponential cone. See docs/performance.md for the measured costs.
pub const TAYLOR_TOLERANCE: f64 = 1e-3;

/// The continuous tf search's tolerance on a `nodes` grid, s: the fuel is flat in tf near the
/// optimum (refs/cases.md), a quarter second is plenty.
pub const TF_TOLERANCE: f64 = 0.25;

/// The time of flight of a lossless solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Time {
    /// `time = 72 s`.
    Fixed(f64),
    /// `time = search(20 s .. 150 s)`: golden-section search on tf (Açıkmeşe & Ploen 2007,
    /// §IV: the optimal cost is unimodal in tf on the feasible interval).
    Search { lo: f64, hi: f64 },
}

/// What a solve needs besides the mission: its horizon, the lowering's options and the
/// solver's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveSettings {
    pub time: Time,
    pub grid: Grid,
    pub scheme: Scheme,
    /// Scale variables from the units and boundary values (`rows`' module docs).
    pub scaling: bool,
    /// The form of the lower thrust bound; `None` chooses per inputs ([`choose_lower_bound`]).
    pub lower_bound: Option<LowerBound>,
    /// Relative tolerance by which a later lexicographic stage may give up an earlier optimum.
    pub stage_tolerance: f64,
    /// Re-centre the upper thrust bound's tangent on the solved mass profile at the optimal tf
    /// until it settles (off: the fixed expansion point of A&P 2007, for comparisons).
    pub recentre: bool,
    /// Clarabel's settings.
    pub solver: Settings,
}

impl DriveSettings {
    /// The defaults of `descent solve` for a horizon: trapezoid, scaling on, the lower bound's
    /// form chosen per inputs, stage tolerance 1e-3, re-centring on, iterative refinement off
    /// (it costs ~40 % of Clarabel's time on these programs and changes the fuel by < 1e-6
    /// relative; docs/performance.md).
    pub fn new(time: Time, grid: Grid) -> DriveSettings {
        DriveSettings {
            time,
            grid,
            scheme: Scheme::Trapezoid,
            scaling: true,
            lower_bound: None,
            stage_tolerance: crate::STAGE_TOLERANCE,
            recentre: true,
            solver: Settings {
                iterative_refinement_enable: false,
                ..Settings::default()
            },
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

impl NodeData {
    /// The physical node data of a solver iterate (unscaled, node-major `[r, v, z, u, σ]`):
    /// the inversion `m = e^z`, `T = u·m`.
    pub fn from_lossless(x: &[f64], nodes: usize, tf: f64) -> NodeData {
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

/// What one call to the driver cost (differences of the engine's counters over the call).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Counters {
    /// Clarabel iterations, summed over every solve.
    pub iterations: u32,
    pub solves: u32,
    /// Solves repeated after a numerical failure (counted in `solves` too).
    pub retries: u32,
    /// Program structures (and solvers) built: one per node count the tf search visited.
    pub rebuilds: u32,
    /// Seconds building and filling programs.
    pub compile: f64,
    /// Seconds in the solver (setup, data updates, iterations).
    pub solve: f64,
}

/// A solution of the last stage (see the module docs for what it claims).
#[derive(Debug, Clone)]
pub struct DriveOutcome {
    pub tf: f64,
    pub nodes: usize,
    /// States and controls per node, in physical variables.
    pub data: NodeData,
    /// The final solve: its solver status, physical variables, dual iterate, Clarabel
    /// iterations and the lossless parameters of the inputs.
    pub run: Run<Params>,
    /// Every stage's tf search and optimum.
    pub stages: Vec<StageResult>,
    /// `bounds[j]`: the bound later stages kept on stage `j`'s objective (≤ for minimize,
    /// ≥ for maximize; the last stage's is not used).
    pub bounds: Vec<f64>,
    pub lower_bound: LowerBound,
    /// The worst restriction the Taylor form would have made ([`lower_bound_excess`]).
    pub taylor_excess: f64,
    /// The re-centring of the upper bound's tangent at the last stage's tf.
    pub recentring: Recentring,
    /// The last stage's objective on the outer approximation at this tf (with
    /// [`DriveSettings::recentre`]): a bound on the optimum at this tf from the other side.
    pub outer_objective: Option<f64>,
    pub counters: Counters,
}

/// The tf that could not be solved in a stage, by what the solves there established.
#[derive(Debug, Clone)]
pub struct NoSolution {
    /// The stage (0-based) that found no solution.
    pub stage: usize,
    /// Every tf tried in it and the stage objective there.
    pub history: Vec<(f64, Option<f64>)>,
    /// The first tf whose relaxation was proven infeasible (a checked certificate).
    pub infeasible: Option<(f64, Run<Params>)>,
    /// The first tf where neither a solution nor a proof was found.
    pub inconclusive: Option<(f64, Run<Params>)>,
    /// The last tf where the solver failed.
    pub failed: Option<(f64, Run<Params>)>,
    /// The top of the tf bracket when the fuel budget narrowed it ([`physical_bounds`]).
    pub cut: Option<f64>,
    pub counters: Counters,
}

impl NoSolution {
    /// Infeasible: every tf tried was proven so (no inconclusive or failed tf).
    pub fn proven_infeasible(&self) -> bool {
        self.infeasible.is_some() && self.inconclusive.is_none() && self.failed.is_none()
    }
}

/// Why the driver produced no solution.
#[derive(Debug, Clone)]
pub enum DriveError {
    /// A program could not be written for these inputs (a parameter out of range, a form the
    /// mission cannot give), or the solver refused it.
    Lower(LowerError),
    /// The tf bracket or tolerance is unusable.
    BadBracket(String),
    /// The mission has no objective.
    NoObjective,
    /// No tf of a stage was solved.
    NoSolution(Box<NoSolution>),
}

impl std::fmt::Display for DriveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DriveError::Lower(e) => write!(f, "{e}"),
            DriveError::BadBracket(m) => write!(f, "bad tf search bracket: {m}"),
            DriveError::NoObjective => write!(f, "mission without an objective"),
            DriveError::NoSolution(n) => {
                let what = if n.proven_infeasible() {
                    "infeasible"
                } else if n.inconclusive.is_some() {
                    "no solution found and none proven impossible"
                } else {
                    "the solver failed"
                };
                write!(
                    f,
                    "stage {}: {what} (tf tried: {})",
                    n.stage + 1,
                    n.history.len()
                )
            }
        }
    }
}

impl std::error::Error for DriveError {}

impl From<LowerError> for DriveError {
    fn from(e: LowerError) -> DriveError {
        DriveError::Lower(e)
    }
}

/// Necessary bounds on tf, to narrow the search bracket.
///
/// Thesis Eq. 5.41 (after Açıkmeşe & Ploen 2007): t_min = (m_wet − m_dry)‖v0‖/ρ2,
/// t_max = (m_wet − m_dry)/(α ρ1). Tighter, from the velocity budget: the thrust must supply
/// Δv(tf) = ‖v_f − v0 − g tf‖ ≤ ∫‖u‖ dt = (1/α) ln(m0/m(tf)) (Tsiolkovsky), and
/// m(tf) ≥ m_dry gives Δv(tf) ≤ ln(m_wet/m_dry)/α (an upper bound on tf), while
/// ‖u‖ ≤ ρ2/m(t) with m(t) ≥ m_wet − α ρ2 t gives Δv(tf) ≤ −ln(1 − α ρ2 tf/m_wet)/α (a lower
/// bound). Both hold for every feasible trajectory, whatever the other constraints.
pub fn physical_bounds<M: LosslessMission + ?Sized>(mission: &M) -> Option<(f64, f64)> {
    let p = mission.params()?;
    let m_dry = mission
        .final_mass_bounds()
        .into_iter()
        .fold(f64::NAN, f64::max);
    let v0 = mission.initial_value(super::rows::Boundary::Velocity)?;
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
    if let Some(vf) = mission.final_value(super::rows::Boundary::Velocity) {
        if t_max.is_finite() {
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

/// How much the second-order Taylor lower bound `ρ1 e^{−z_c}(1 − δ + δ²/2)` (A&P 2007 Eq. 36)
/// raises the minimum thrust at worst: the largest [`taylor_excess`] over the nodes at `tf` of
/// the mass band above its bottom (`ln m_dry` when a final mass bound is kept). 0 when ρ1 = 0.
pub fn lower_bound_excess<M: LosslessMission + ?Sized>(
    mission: &M,
    tf: f64,
    grid: Grid,
    scheme: Scheme,
) -> f64 {
    let Some(p) = mission.params() else {
        return f64::INFINITY;
    };
    if p.rho1 <= 0.0 {
        return 0.0;
    }
    if !(tf.is_finite() && tf > 0.0 && p.m_wet > 0.0) {
        return f64::INFINITY;
    }
    let nodes = node_count(grid, tf).max(2);
    let step = Step::new(scheme, tf / (nodes - 1) as f64);
    let band = mass_band(&p, step.ws, step.ws1, nodes);
    let floor = mission.final_mass_floor();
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
pub fn choose_lower_bound<M: LosslessMission + ?Sized>(
    mission: &M,
    tf_max: f64,
    grid: Grid,
    scheme: Scheme,
) -> (LowerBound, f64) {
    let excess = lower_bound_excess(mission, tf_max, grid, scheme);
    let form = if excess <= TAYLOR_TOLERANCE {
        LowerBound::Taylor
    } else {
        LowerBound::Exponential
    };
    (form, excess)
}

/// Stage `j` improves with a larger final mass (minimum fuel): its [`GoalKind::FinalMass`]
/// goal probed at two final masses (m_wet and m_wet/2, everything else zero, tf = 1 s).
pub fn wants_more_final_mass<M: LosslessMission + ?Sized>(mission: &M, j: usize) -> bool {
    let Some(goal) = mission.template().goals.get(j) else {
        return false;
    };
    if goal.kind != GoalKind::FinalMass {
        return false;
    }
    let Some(p) = mission.params() else {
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
        mission.goal_value(j, &d, 1.0)
    };
    match (probe(p.m_wet), probe(0.5 * p.m_wet)) {
        (Some(a), Some(b)) => {
            if goal.sense == Sense::Minimize {
                a < b
            } else {
                a > b
            }
        }
        _ => false,
    }
}

/// Solves a mission with lossless convexification: a new engine (one structure per node count
/// the search visits), then [`solve_in`].
pub fn solve<M: LosslessMission + ?Sized>(
    mission: &M,
    settings: &DriveSettings,
) -> Result<DriveOutcome, DriveError> {
    let options = Options {
        scheme: settings.scheme,
        scaling: settings.scaling,
        lower_bound: LowerBound::Taylor,
    };
    let mut engine = Engine::new(
        MissionFill::new(mission, settings.grid, options),
        settings.solver.clone(),
        0.0,
    );
    solve_in(&mut engine, settings)
}

/// Solves the engine's mission (at the inputs it holds now) on an engine the caller keeps, so
/// that a re-solve at new inputs refills the structure of the last one (values only) when the
/// node count, the lowering's options and the solver's settings are the same; otherwise the
/// structure is rebuilt. The outcome's counters are this call's.
pub fn solve_in<M: LosslessMission>(
    engine: &mut Engine<MissionFill<M>>,
    settings: &DriveSettings,
) -> Result<DriveOutcome, DriveError> {
    // Kept structures answer as a new engine's would (see `Engine`).
    engine.begin_solve();
    let start = Snapshot::of(engine);
    if let Time::Search { lo, hi } = settings.time {
        // The compiler's check refuses these (E0311); an emitted crate's caller may not.
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo <= hi) {
            return Err(DriveError::BadBracket(format!(
                "search({lo} s .. {hi} s) is not a bracket of nonnegative finite times"
            )));
        }
    }
    let mission = &engine.fill.mission;
    let bracket = match settings.time {
        Time::Fixed(_) => None,
        Time::Search { lo, hi } => Some((lo, hi, physical_bounds(mission))),
    };
    let tf_max = match (settings.time, bracket) {
        (Time::Fixed(tf), _) => tf,
        (_, Some((lo, hi, bounds))) => bounds
            .filter(|&(a, b)| a.max(lo) <= b.min(hi))
            .map_or(hi, |(_, b)| b.min(hi)),
        (Time::Search { hi, .. }, None) => hi,
    };
    let (lower_bound, taylor_excess) = match settings.lower_bound {
        Some(form) => (
            form,
            lower_bound_excess(mission, tf_max, settings.grid, settings.scheme),
        ),
        None => choose_lower_bound(mission, tf_max, settings.grid, settings.scheme),
    };
    let options = Options {
        scheme: settings.scheme,
        scaling: settings.scaling,
        lower_bound,
    };
    if engine.fill.options != options || engine.settings != settings.solver {
        engine.clear();
        engine.fill.options = options;
        engine.settings = settings.solver.clone();
    }
    engine.fill.grid = settings.grid;

    let goals = engine.fill.mission.template().goals.clone();
    let stages = goals.len().max(1);
    let mut bounds: Vec<f64> = Vec::new();
    let mut results: Vec<StageResult> = Vec::new();
    let mut best_run: Option<(f64, Run<Params>)> = None;
    let mut recentring = Recentring::default();
    let mut outer_objective = None;
    for stage in 0..stages {
        let stage_start = (engine.iterations, engine.solves);
        let sense = goals.get(stage).map_or(Sense::Minimize, |g| g.sense);
        let sign = if sense == Sense::Minimize { 1.0 } else { -1.0 };
        let dry = engine.fill.mission.final_mass_bounds();
        let relax = !dry.is_empty() && wants_more_final_mass(&engine.fill.mission, stage);
        let mut search = StageSearch {
            stage,
            sign,
            relax,
            bounds: &bounds,
            best: None,
            first_infeasible: None,
            first_inconclusive: None,
            last_failed: None,
            fatal: None,
        };
        // The top of the tf bracket when the fuel budget narrowed it.
        let mut cut: Option<f64> = None;
        let history: Vec<(f64, Option<f64>)> = match (settings.time, bracket) {
            (Time::Fixed(tf), _) => {
                let v = search.eval(engine, tf);
                vec![(tf, v)]
            }
            (Time::Search { .. }, None) => Vec::new(),
            (_, Some((lo, hi, physical))) => {
                let (mut a, mut b) = (lo, hi);
                if let Some((tmin, tmax)) = physical {
                    // Only narrow the bracket; an empty intersection keeps the user's bracket.
                    if tmin.max(lo) <= tmax.min(hi) {
                        a = tmin.max(lo);
                        b = tmax.min(hi);
                        if b < hi {
                            cut = Some(b);
                        }
                    }
                }
                let found = match settings.grid {
                    Grid::Step(step) => {
                        let na = (a / step - 1e-9).ceil() as i64;
                        let nb = (b / step + 1e-9).floor() as i64;
                        let r = minimize_integer(na.max(1), nb.max(na.max(1)), |n| {
                            search.eval(engine, n as f64 * step)
                        });
                        let tf = |h: Vec<(i64, Option<f64>)>| {
                            h.into_iter().map(|(n, v)| (n as f64 * step, v)).collect()
                        };
                        match r {
                            Ok(r) => Ok(tf(r.history)),
                            Err(SearchError::NoFeasible { history, .. }) => Ok(tf(history)),
                            Err(SearchError::BadBracket(m)) => Err(m),
                        }
                    }
                    Grid::Nodes(_) => {
                        match minimize_continuous(a, b, TF_TOLERANCE, |tf| search.eval(engine, tf))
                        {
                            Ok(r) => Ok(r.history),
                            Err(SearchError::NoFeasible { history, .. }) => Ok(history),
                            Err(SearchError::BadBracket(m)) => Err(m),
                        }
                    }
                };
                found.map_err(DriveError::BadBracket)?
            }
        };
        if let Some(e) = search.fatal {
            return Err(DriveError::Lower(e));
        }
        let StageSearch {
            mut best,
            mut first_infeasible,
            mut first_inconclusive,
            mut last_failed,
            ..
        } = search;
        // The final mass bounds were left out of the search (`Request::relax_final_mass`): the
        // optimum must meet them, or no tf can.
        if relax {
            if let Some((_, tf, run)) = &best {
                let nodes = engine.fill.nodes(*tf);
                let m_n = NodeData::from_lossless(&run.x, nodes, *tf)
                    .m
                    .last()
                    .copied()
                    .unwrap_or(f64::NAN);
                if m_n.is_nan() || dry.iter().any(|&c| m_n < c * (1.0 - 1e-7)) {
                    let tf = *tf;
                    best = None;
                    let r = engine.evaluate(tf, stage, &bounds, false)?;
                    match r.verdict {
                        Verdict::Solved => {
                            let v = engine
                                .fill
                                .mission
                                .goal_value(stage, &NodeData::from_lossless(&r.x, nodes, tf), tf)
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
        if let Some((v, tf, run)) = best.take_if(|_| settings.recentre) {
            let nodes = engine.fill.nodes(tf);
            let value_of = |mission: &M, r: &Run<Params>| {
                mission.goal_value(stage, &NodeData::from_lossless(&r.x, nodes, tf), tf)
            };
            let (run, info, outer) = engine.refine_with(tf, stage, &bounds, run, |fill, r| {
                value_of(&fill.mission, r).map(|v| sign * v)
            })?;
            let v = value_of(&engine.fill.mission, &run).unwrap_or(v);
            recentring = info;
            outer_objective = outer
                .status
                .has_solution()
                .then(|| value_of(&engine.fill.mission, &outer))
                .flatten();
            best = Some((v, tf, run));
        }
        match best {
            Some((v, tf, run)) => {
                results.push(StageResult {
                    tf,
                    nodes: engine.fill.nodes(tf),
                    value: v,
                    history,
                    iterations: Iterations {
                        solver: engine.iterations - stage_start.0,
                        outer: engine.solves - stage_start.1,
                    },
                });
                let tol = settings.stage_tolerance * v.abs().max(1.0);
                bounds.push(v + sign * tol);
                best_run = Some((tf, run));
            }
            None => {
                return Err(DriveError::NoSolution(Box::new(NoSolution {
                    stage,
                    history,
                    infeasible: first_infeasible,
                    inconclusive: first_inconclusive,
                    failed: last_failed,
                    cut,
                    counters: start.since(engine),
                })));
            }
        }
    }
    let Some((tf, run)) = best_run else {
        return Err(DriveError::NoObjective);
    };
    let nodes = engine.fill.nodes(tf);
    Ok(DriveOutcome {
        tf,
        nodes,
        data: NodeData::from_lossless(&run.x, nodes, tf),
        run,
        stages: results,
        bounds,
        lower_bound,
        taylor_excess,
        recentring,
        outer_objective,
        counters: start.since(engine),
    })
}

/// One stage's tf search: what the evaluations found.
struct StageSearch<'b> {
    stage: usize,
    sign: f64,
    relax: bool,
    bounds: &'b [f64],
    /// (value, tf, run) of the best solved tf.
    best: Option<(f64, f64, Run<Params>)>,
    first_infeasible: Option<(f64, Run<Params>)>,
    first_inconclusive: Option<(f64, Run<Params>)>,
    last_failed: Option<(f64, Run<Params>)>,
    /// A lowering error ends the search.
    fatal: Option<LowerError>,
}

impl StageSearch<'_> {
    /// The signed stage objective at `tf` (`None`: no solution there).
    fn eval<M: LosslessMission>(
        &mut self,
        engine: &mut Engine<MissionFill<M>>,
        tf: f64,
    ) -> Option<f64> {
        if self.fatal.is_some() {
            return None;
        }
        let run = match engine.evaluate(tf, self.stage, self.bounds, self.relax) {
            Ok(r) => r,
            Err(e) => {
                self.fatal = Some(e);
                return None;
            }
        };
        match run.verdict {
            Verdict::Solved => {
                let nodes = engine.fill.nodes(tf);
                let d = NodeData::from_lossless(&run.x, nodes, tf);
                let v = engine.fill.mission.goal_value(self.stage, &d, tf)?;
                if self
                    .best
                    .as_ref()
                    .is_none_or(|b| self.sign * v < self.sign * b.0)
                {
                    self.best = Some((v, tf, run));
                }
                Some(self.sign * v)
            }
            Verdict::Infeasible => {
                if self.first_infeasible.is_none() {
                    self.first_infeasible = Some((tf, run));
                }
                None
            }
            Verdict::Inconclusive => {
                if self.first_inconclusive.is_none() {
                    self.first_inconclusive = Some((tf, run));
                }
                None
            }
            Verdict::Failed => {
                self.last_failed = Some((tf, run));
                None
            }
        }
    }
}

/// The engine's counters at the start of a call.
struct Snapshot {
    iterations: u32,
    solves: u32,
    retries: u32,
    rebuilds: u32,
    compile: f64,
    solve: f64,
}

impl Snapshot {
    fn of<F: super::Fill>(e: &Engine<F>) -> Snapshot {
        Snapshot {
            iterations: e.iterations,
            solves: e.solves,
            retries: e.retries,
            rebuilds: e.rebuilds,
            compile: e.compile,
            solve: e.solve,
        }
    }

    fn since<F: super::Fill>(&self, e: &Engine<F>) -> Counters {
        Counters {
            iterations: e.iterations - self.iterations,
            solves: e.solves - self.solves,
            retries: e.retries - self.retries,
            rebuilds: e.rebuilds - self.rebuilds,
            compile: e.compile - self.compile,
            solve: e.solve - self.solve,
        }
    }
}
