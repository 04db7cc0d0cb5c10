//! The mission solve under lossless convexification.
//!
//! `solve` = [`lossless`](super::recognize::lossless()) → the mission's settings as
//! `runtime::lossless::drive::DriveSettings` → runtime's driver
//! (`runtime::lossless::drive::solve`, the same code an emitted solver runs) over the IR as its
//! mission ([`IrMission`]): the tf bracket narrowed by [`physical_bounds`], the lower thrust
//! bound's form ([`choose_lower_bound`]), the tf search, for each tf the inner approximation and
//! when it has no solution the outer one (a checked certificate proves the tf infeasible), the
//! final mass bounds checked at a minimum-fuel optimum, the tangent re-centred at the chosen tf,
//! lexicographic stages, the inversion `m = e^z`, `T = u·m` → here: the driver's errors as
//! diagnostics (E0505, E0603, E0604, and from its `NoSolution` E0601 with the certificate's
//! blame on the mission's spans, E0605, E0603), the trajectory in model order, the IR's
//! objectives and outputs, and the post-solve checks, which decide the status: relaxation
//! tightness, the user's constraints at the nodes (on the physical trajectory), and an RK4
//! propagation of the model's own `der` equations under the piecewise-linear thrust (E0606 when
//! one fails). docs/language.md §9.2 states what each status means.

mod checks;
#[cfg(test)]
pub(crate) mod testing;
#[cfg(test)]
mod tests;

use std::time::Instant;

use dsl::Diagnostic;
use runtime::{
    FinalValue, Iterations, MaxViolation, Method, Named, ReportStatus, RowTag, Settings,
    SolveReport, Status, TimingMs,
};

use crate::discretize::{node_count, node_time, Scheme};
use crate::ir::{At, Grid, Mission, Node, Relation, Tensor, TimeOfFlight};
use crate::lossless::lower::{row_name, IrMission, LowerBound, LowerError};
use crate::lossless::recognize::{lossless, Goal, ItemKind, LosslessProblem};

pub use crate::solution::{CONSTRAINT_TOLERANCE, DYNAMICS_TOLERANCE};
pub use checks::TIGHTNESS_TOLERANCE;

use crate::solution::{CheckOptions, Checks, Solution};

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
            stage_tolerance: runtime::STAGE_TOLERANCE,
            checks: true,
            lower_bound: None,
            recentre: true,
        }
    }
}

/// The discrete solution in physical variables, and one lexicographic stage's tf search
/// (runtime's: the driver's result).
pub use runtime::lossless::drive::{NodeData, StageResult};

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
    pub params: crate::lossless::recognize::Params,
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

/// The largest restriction of the Taylor lower bound that is accepted (runtime's).
pub use runtime::lossless::drive::TAYLOR_TOLERANCE;
use runtime::lossless::drive::{self, DriveError, DriveOutcome, DriveSettings, NoSolution, Time};
pub use runtime::lossless::{
    Recentring, PROOF_BOX, RECENTRE_LIMIT, RECENTRE_SHIFT, RETRY_REGULARIZATION,
    RETRY_STEP_FRACTION,
};

/// One solve at one tf (runtime's engine), keeping the lowering's parameters.
type Run = runtime::lossless::Run<crate::lossless::recognize::Params>;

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

/// The compiler's side of the seam for a lossless problem at `inputs`, with `template` its row
/// templates ([`crate::lossless::lower::template`]).
fn ir_mission<'a>(
    lp: &'a LosslessProblem,
    inputs: &'a [Tensor],
    template: &'a runtime::lossless::rows::Template,
) -> IrMission<'a> {
    IrMission {
        lp,
        inputs,
        template,
    }
}

/// Stage `j` improves with a larger final mass (minimum fuel): probed at two final masses
/// (runtime's [`drive::wants_more_final_mass`] on the IR).
pub(crate) fn wants_more_final_mass(
    lp: &LosslessProblem,
    _dps: &[crate::analysis::deps::Deps],
    j: usize,
    inputs: &[Tensor],
) -> bool {
    let template = crate::lossless::lower::template(lp);
    drive::wants_more_final_mass(&ir_mission(lp, inputs, &template), j)
}

/// Necessary bounds on tf, to narrow the search bracket (runtime's
/// [`drive::physical_bounds`]: Açıkmeşe & Ploen 2007's and the velocity budget's).
pub fn physical_bounds(lp: &LosslessProblem, inputs: &[Tensor]) -> Option<(f64, f64)> {
    let template = crate::lossless::lower::template(lp);
    drive::physical_bounds(&ir_mission(lp, inputs, &template))
}

/// The worst restriction of the second-order Taylor lower bound over the mass band at `tf`
/// (runtime's [`drive::lower_bound_excess`]).
pub fn lower_bound_excess(
    lp: &LosslessProblem,
    inputs: &[Tensor],
    tf: f64,
    grid: Grid,
    scheme: Scheme,
) -> f64 {
    let template = crate::lossless::lower::template(lp);
    drive::lower_bound_excess(&ir_mission(lp, inputs, &template), tf, grid, scheme)
}

/// The lower thrust bound's form for a mission and its worst-case restriction (runtime's
/// [`drive::choose_lower_bound`]: the second-order cone within [`TAYLOR_TOLERANCE`], else the
/// exponential cone).
pub fn choose_lower_bound(
    lp: &LosslessProblem,
    inputs: &[Tensor],
    tf_max: f64,
    grid: Grid,
    scheme: Scheme,
) -> (LowerBound, f64) {
    let template = crate::lossless::lower::template(lp);
    drive::choose_lower_bound(&ir_mission(lp, inputs, &template), tf_max, grid, scheme)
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
    let time = match mission.horizon.time {
        TimeOfFlight::Fixed(tf) => Time::Fixed(tf),
        TimeOfFlight::Search { lo, hi } => Time::Search { lo, hi },
        // `lossless` refuses a free final time (E0506).
        TimeOfFlight::Free { .. } => {
            return Err(Failure::Input(vec![Diagnostic::error(
                "E0506",
                "`time = free(…)` needs `convexify successive`",
                mission.horizon.span,
            )]))
        }
    };
    let drive_settings = DriveSettings {
        time,
        grid: mission.horizon.grid,
        scheme,
        scaling: opts.scaling,
        lower_bound: opts.lower_bound,
        stage_tolerance: opts.stage_tolerance,
        recentre: opts.recentre,
        solver: settings,
    };
    let template = crate::lossless::lower::template(&lp);
    let ir = ir_mission(&lp, inputs, &template);
    let setup = start.elapsed().as_secs_f64();
    let outcome = match drive::solve(&ir, &drive_settings) {
        Ok(o) => o,
        Err(DriveError::Lower(e)) => return Err(engine_failure(&lp, e)),
        Err(DriveError::BadBracket(m)) => {
            return Err(Failure::Input(vec![Diagnostic::error(
                "E0604",
                format!("bad tf search bracket: {m}"),
                mission.horizon.span,
            )]))
        }
        Err(DriveError::NoObjective) => {
            return Err(Failure::Input(vec![Diagnostic::error(
                "E0215",
                "mission without an objective",
                mission.span,
            )]))
        }
        Err(DriveError::NoSolution(unsolved)) => {
            let timing = TimingMs {
                compile: (setup + unsolved.counters.compile) * 1e3,
                solve: unsolved.counters.solve * 1e3,
                total: start.elapsed().as_secs_f64() * 1e3,
            };
            return Err(no_solution(&lp, &drive_settings.solver, *unsolved, timing));
        }
    };
    let DriveOutcome {
        tf,
        nodes,
        data,
        run,
        stages: results,
        bounds,
        lower_bound,
        taylor_excess,
        recentring,
        outer_objective,
        counters,
    } = outcome;
    // The inversion: (z, u, σ) → m = e^z, T = u·m, in the model's order.
    let (x, u) = model_order(&lp, &data);
    let (objective, outputs) = crate::solution::evaluate(mission, inputs, &data.t, &x, &u, tf);
    let relaxation_gap = runtime::checks::relaxation_gap(&data);
    let loose_nodes = runtime::checks::loose_nodes(&relaxation_gap);
    let checks = if opts.checks {
        crate::solution::check(
            mission,
            inputs,
            &data.t,
            &x,
            &u,
            tf,
            &CheckOptions::LOSSLESS,
        )
    } else {
        Checks::default()
    };
    // The user's constraints, the relaxation's tightness and the model's own dynamics at
    // the nodes decide the status (an emitted crate decides it by the same runtime code).
    let mut diagnostics = Vec::new();
    if opts.checks && !checks.lossless_holds(&loose_nodes) {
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
        compile: (setup + counters.compile) * 1e3,
        solve: counters.solve * 1e3,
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
            solver: counters.iterations,
            outer: counters.solves,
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
            solves: counters.solves,
            retries: counters.retries,
            rebuilds: counters.rebuilds,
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
    let (states, controls) = crate::lossless::lower::model_values(lp, d);
    let flat = |v: &[Vec<Tensor>]| {
        v.iter()
            .flat_map(|row| row.iter().flat_map(|t| t.data.iter().copied()))
            .collect::<Vec<f64>>()
    };
    (flat(&states), flat(&controls))
}

/// E0601 (infeasible at every tf tried), E0605 (inconclusive) or E0603 (solver failures).
fn no_solution(
    lp: &LosslessProblem,
    settings: &Settings,
    unsolved: NoSolution,
    timing: TimingMs,
) -> Failure {
    let ms = &lp.mission;
    let NoSolution {
        stage,
        history,
        infeasible,
        inconclusive,
        failed,
        cut,
        counters,
    } = unsolved;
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
            solver: counters.iterations,
            outer: counters.solves,
        },
        timing_ms: timing,
        max_violation: MaxViolation::unknown(),
        max_relative_violation: MaxViolation::unknown(),
        warnings: Vec::new(),
        stages: Vec::new(),
        search: Vec::new(),
    };
    // Infeasible only when every tf tried was proven so.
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
            let empty = runtime::ConeProgram::default();
            let program = run.program.as_ref().unwrap_or(&empty);
            let z = runtime::minimal_certificate(program, settings)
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
            let model_rows = |t: RowTag| matches!(t, RowTag::Dynamics(_) | RowTag::Relaxation);
            blame.sort_by_key(|b| model_rows(b.tag));
            let mut named = 0;
            let mut out_of_reach = false;
            for b in blame {
                let Some((span, name)) = row_name(lp, b.tag) else {
                    continue;
                };
                if model_rows(b.tag) && named > 0 {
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
                    span,
                    format!("{name}{where_} is in conflict (tf = {tf:.1} s)"),
                );
                out_of_reach |= match b.tag {
                    RowTag::Constraint(i) => {
                        ms.constraints.get(i).is_some_and(|c| c.at == At::Final)
                    }
                    RowTag::MassBand => true,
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
            let data = NodeData::from_lossless(&run.x, nodes, tf);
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
                    Some(Box::new(NodeData::from_lossless(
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
        .then(|| Box::new(NodeData::from_lossless(&run.x, nodes, tf)));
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
