//! The SCvx driver: formulate, the first reference, the loop per stage and per tf, the
//! inversion to a [`Solution`] and the post-solve checks (see the [module docs](super)).

use std::time::Instant;

use dsl::Diagnostic;
use runtime::dynamics::TapeDynamics;
use runtime::foh::Hold;
use runtime::scvx::{IterationRecord, ScvxSettings, ScvxStatus};
use runtime::successive::drive::{drive, report_status, DriveSettings};
use runtime::{Iterations, Method, ReportStatus, RowTag, Settings, TimingMs};

use crate::ir::{Convexify, Discretization, Mission, Tensor, TimeOfFlight};
use crate::solution::{CheckOptions, Checks, Details, Solution, Stage};
use crate::tape_build::build_dynamics_tape;

use runtime::successive::subproblem::{self, Blocks, TrustRegion, Weights};

use super::search;

pub use runtime::successive::drive::{StageRun, StageStart};

/// w_Δ at `trust_region = 1` (scaled units). Calibrated on Szmuk & Açıkmeşe 2018's 2-D case:
/// 11–20 iterations from every tf guess 1–10 (1e-3 needs 28, 1e-2 does not converge in 30).
pub const TRUST_WEIGHT: f64 = 1e-4;
/// w_σ at `trust_region = 1` (scaled units: σ̂ = σ / tf guess).
pub const DILATION_WEIGHT: f64 = 1e-2;

/// The flat-objective stop's tolerance as a fraction of `tolerance`
/// ([`ScvxSettings::flat_tolerance`]): at the default 1e-4, a step that changes the objective
/// by at most 1e-5 of itself and leaves a true defect of at most 1e-5 ends the loop.
pub const FLAT_TOLERANCE_RATIO: f64 = 0.1;

/// An initial reference given by the caller, in place of the straight line and hover (e.g.
/// the relaxed lossless solution `convexify auto` recovers from).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The reference's tf (the nodes are uniform on [0, tf]); replaces the horizon's guess.
    pub tf: f64,
    /// States at every node, node-major, each node in model order, physical units.
    pub x: Vec<f64>,
    /// Controls at every node, likewise.
    pub u: Vec<f64>,
}

/// Knobs beyond the mission file (tests, benches, the CLI's future flags).
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// `None`: the mission's `horizon.method` (FOH unless `zoh`).
    pub hold: Option<Hold>,
    /// `None`: w_Δ from `trust_region`, the quadratic soft trust region.
    pub weights: Option<Weights>,
    /// `None`: from `convexify successive { iterations, tolerance }`.
    pub iterations: Option<usize>,
    pub tolerance: Option<f64>,
    /// tf guess override (free final time).
    pub tf_guess: Option<f64>,
    /// Run the post-solve propagation and between-node checks.
    pub checks: bool,
    /// RK4 steps per interval of the post-solve propagation.
    pub check_substeps: usize,
    /// Relative tolerance by which a later lexicographic stage may give up an earlier optimum
    /// ([`runtime::STAGE_TOLERANCE`], as the lossless stages).
    pub stage_tolerance: f64,
    /// Where stages 2, 3, … start (see the module docs).
    pub stage_start: StageStart,
    /// The initial reference (`None`: straight line, hover and `guess { … }`). Its node count
    /// must be the mission's at its tf.
    pub reference: Option<Reference>,
    /// Under `time = search(…)`, start each tf after the first from the nearest converged tf's
    /// trajectory ([`search`]); off: every tf from the initial reference.
    pub search_warm_start: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            hold: None,
            weights: None,
            iterations: None,
            tolerance: None,
            tf_guess: None,
            checks: true,
            check_substeps: 40,
            stage_tolerance: runtime::STAGE_TOLERANCE,
            stage_start: StageStart::Initial,
            reference: None,
            search_warm_start: true,
        }
    }
}

/// What only successive convexification knows of a solution (in
/// [`crate::Solution::details`]).
#[derive(Debug, Clone)]
pub struct SuccessiveDetails {
    /// The worst status of the stages.
    pub status: ScvxStatus,
    /// Every lexicographic stage's loop (one for a single objective).
    pub runs: Vec<StageRun>,
    /// The iterations of every stage, in order.
    pub records: Vec<IterationRecord>,
    /// Subproblem size: variables, rows, A entries.
    pub size: (usize, usize, usize),
    /// Clarabel reached only its reduced tolerances on the last subproblem.
    pub inaccurate: bool,
    /// Under `time = search(…)`, every tf tried in evaluation order (the loops above are the
    /// chosen tf's); empty otherwise.
    pub search: Vec<search::TfTrial>,
}

/// Most states and controls over the grid (nodes × (n_x + n_u)) of one SCvx subproblem:
/// about 1.2 GB at the ~6 kB each that the subproblem, its discretization and Clarabel's
/// factorization take together (6-DoF: 110 kB per node of 17 unknowns; drag: 57 kB per node
/// of 10). The 6-DoF model can take 11,700 nodes, a point mass 20,000.
pub const MAX_GRID_UNKNOWNS: usize = 200_000;

fn fail(code: &'static str, msg: String, m: &Mission) -> Vec<Diagnostic> {
    vec![Diagnostic::error(code, msg, m.span)]
}

/// A subproblem built about the initial reference, with the loop settings: what [`solve`]
/// iterates (exposed for benches).
pub struct Prepared {
    pub subproblem: subproblem::Subproblem,
    pub dynamics: runtime::tape::DynamicsTape,
    pub scvx: ScvxSettings,
    pub nodes: usize,
}

/// What successive convexification establishes about a mission before its first subproblem:
/// the horizon, the dynamics tape and the formulation. `descent check` runs this too, so it
/// reports every E04xx/E05xx that [`solve`] would, without building a cone program.
pub struct Formulated {
    /// The reference time of flight (the guess under free time).
    pub tf: f64,
    pub nodes: usize,
    pub dynamics: runtime::tape::DynamicsTape,
    pub form: super::formulate::Formulation,
    /// The rule of each row's node set, in `form.rows`' order (the rows at another node
    /// count and tf: an emitted crate's tf search on a `step` grid).
    pub row_nodes: Vec<super::formulate::RowNodes>,
}

/// Formulates `mission` at the horizon's tf, or at `tf` when given (a guess or a reference's
/// tf; the node count stays the horizon's).
pub fn formulate(
    mission: &Mission,
    inputs: &[Tensor],
    tf: Option<f64>,
) -> Result<Formulated, Vec<Diagnostic>> {
    let (horizon_tf, nodes) = super::formulate::horizon(mission).map_err(|d| vec![d])?;
    let tf = tf.unwrap_or(horizon_tf);
    let dynamics = build_dynamics_tape(mission).map_err(|e| {
        fail(
            "E0401",
            format!("the dynamics cannot be linearized: {e}"),
            mission,
        )
    })?;
    let unknowns = nodes.saturating_mul(dynamics.n_x() + dynamics.n_u());
    if unknowns > MAX_GRID_UNKNOWNS {
        let per_node = dynamics.n_x() + dynamics.n_u();
        let d = Diagnostic::error(
            "E0311",
            format!(
                "{nodes} nodes of {} states and {} controls are too many for successive \
                 convexification: {unknowns} unknowns, at most {MAX_GRID_UNKNOWNS}",
                dynamics.n_x(),
                dynamics.n_u()
            ),
            mission.horizon.span,
        )
        .with_label("this grid")
        .with_note(
            "each SCvx subproblem needs about 6 kB per state or control and node \
             (measured on the 6-DoF and drag missions)",
        )
        .with_help(format!(
            "use at most {} nodes for this model",
            MAX_GRID_UNKNOWNS / per_node.max(1)
        ));
        return Err(vec![d]);
    }
    let (form, row_nodes) = super::formulate::formulate_with_rules(mission, inputs, nodes, tf)?;
    Ok(Formulated {
        tf,
        nodes,
        dynamics,
        form,
        row_nodes,
    })
}

/// How the controls are held between nodes unless an option says: zero order under
/// `method = zoh`, else first order.
pub fn default_hold(mission: &Mission) -> Hold {
    match mission.horizon.method {
        Some(Discretization::Zoh) => Hold::ZeroOrder,
        _ => Hold::FirstOrder,
    }
}

/// Formulates the mission, makes the initial reference and builds the subproblem once.
pub fn prepare(
    mission: &Mission,
    inputs: &[Tensor],
    opts: &Options,
) -> Result<Prepared, Vec<Diagnostic>> {
    let tf = opts.reference.as_ref().map(|r| r.tf).or(opts.tf_guess);
    let Formulated {
        tf,
        nodes,
        dynamics,
        form,
        ..
    } = formulate(mission, inputs, tf)?;
    let settings_ir = match &mission.convexify {
        Convexify::Successive(s) => s.clone(),
        _ => Default::default(),
    };
    let params: Vec<f64> = inputs.iter().flat_map(|t| t.data.iter().copied()).collect();
    let (x0, u0) = match &opts.reference {
        Some(r) => {
            let (nx, nu) = (dynamics.n_x(), dynamics.n_u());
            let usable = r.x.len() == nodes * nx
                && r.u.len() == nodes * nu
                && r.tf.is_finite()
                && r.tf > 0.0
                && r.x.iter().chain(&r.u).all(|v| v.is_finite());
            if !usable {
                return Err(fail(
                    "E0603",
                    format!(
                        "the initial reference does not fit the mission: {} state and {} control values at tf = {} s, expected {nodes} nodes of {nx} and {nu}",
                        r.x.len(),
                        r.u.len(),
                        r.tf
                    ),
                    mission,
                ));
            }
            (r.x.clone(), r.u.clone())
        }
        None => super::formulate::initial_reference(mission, inputs, &dynamics, &params, nodes, tf)
            .map_err(|d| vec![d])?,
    };
    let hold = opts.hold.unwrap_or_else(|| default_hold(mission));
    let weights = opts.weights.unwrap_or(Weights {
        virtual_control: settings_ir.virtual_control,
        trust: TRUST_WEIGHT * settings_ir.trust_region,
        sigma: DILATION_WEIGHT * settings_ir.trust_region,
        region: TrustRegion::Quadratic,
    });
    let mut settings = Settings::successive();
    for (k, v) in &mission.solver.entries {
        settings
            .apply(k, *v)
            .map_err(|e| fail("E0211", e.to_string(), mission))?;
    }
    let blocks = Blocks {
        states: dynamics.states().to_vec(),
        controls: dynamics.controls().to_vec(),
    };
    let subproblem = subproblem::Subproblem::new(
        form,
        TapeDynamics::new(&dynamics),
        blocks,
        params,
        x0,
        u0,
        hold,
        weights,
        settings,
    )
    .map_err(|e| {
        fail(
            "E0603",
            format!("the SCvx subproblem could not be set up: {e}"),
            mission,
        )
    })?;
    let tol = opts.tolerance.unwrap_or(settings_ir.tolerance);
    let scvx = ScvxSettings {
        max_iterations: opts.iterations.unwrap_or(settings_ir.iterations),
        virtual_tolerance: tol,
        step_tolerance: tol,
        flat_tolerance: tol * FLAT_TOLERANCE_RATIO,
    };
    Ok(Prepared {
        subproblem,
        dynamics,
        scvx,
        nodes,
    })
}

/// Solves a checked mission by successive convexification. `Err` only for input errors
/// (E04xx, E05xx) and a subproblem that cannot be set up (E0603): every solver outcome of the
/// loop is a status of the result. `time = search(a .. b)` is a search over fixed-tf solves
/// ([`search`]).
pub fn solve(
    mission: &Mission,
    inputs: &[Tensor],
    opts: &Options,
) -> Result<Solution, Vec<Diagnostic>> {
    match mission.horizon.time {
        TimeOfFlight::Search { lo, hi } => search::solve(mission, inputs, opts, lo, hi),
        _ => solve_fixed(mission, inputs, opts),
    }
}

/// [`solve`] at the horizon's own tf: fixed, or free (time dilation).
pub(super) fn solve_fixed(
    mission: &Mission,
    inputs: &[Tensor],
    opts: &Options,
) -> Result<Solution, Vec<Diagnostic>> {
    let start = Instant::now();
    let Prepared {
        subproblem: sp,
        dynamics,
        scvx,
        nodes,
    } = prepare(mission, inputs, opts)?;
    let compile = start.elapsed().as_secs_f64() * 1e3;
    let t_loop = Instant::now();
    let settings = DriveSettings {
        scvx,
        stage_tolerance: opts.stage_tolerance,
        stage_start: opts.stage_start,
    };
    let driven = drive(sp, || TapeDynamics::new(&dynamics), &settings)
        .map_err(|e| fail("E0603", e.to_string(), mission))?;
    let solve_ms = t_loop.elapsed().as_secs_f64() * 1e3;
    let sp = &driven.subproblem;
    let count = sp.form.stages.len().max(1);
    let mut warnings: Vec<Diagnostic> = driven
        .runs
        .iter()
        .enumerate()
        .filter_map(|(j, st)| st.stop_note(j, count))
        .map(|note| Diagnostic::warning("W0602", note, mission.span))
        .collect();
    // Not converged: where the subproblem without virtual control is the mission's own
    // problem, Clarabel may have proven that it has no solution.
    if let Some((program, z)) = &driven.proof {
        warnings.insert(
            0,
            infeasible_diagnostic(mission, program, z, nodes, sp.sigma),
        );
    }
    let details = SuccessiveDetails {
        status: driven.status.clone(),
        records: driven.records(),
        size: sp.size(),
        inaccurate: sp
            .reference_solver_status
            .is_some_and(|s| s.is_inaccurate()),
        search: Vec::new(),
        runs: driven.runs,
    };
    Ok(invert(
        mission,
        inputs,
        &driven.subproblem,
        nodes,
        opts,
        details,
        warnings,
        compile,
        solve_ms,
        start,
    ))
}

/// The inversion: the final reference (the subproblem keeps it unscaled, `x = S_x x̂`,
/// σ = tf) as a [`Solution`] in model order, checked, with the status the loop and the
/// checks decide: `optimal` only when every stage converged at full accuracy and the user's
/// constraints and the dynamics hold at the nodes.
#[allow(clippy::too_many_arguments)]
fn invert(
    mission: &Mission,
    inputs: &[Tensor],
    sp: &subproblem::Subproblem,
    nodes: usize,
    opts: &Options,
    details: SuccessiveDetails,
    mut diagnostics: Vec<dsl::Diagnostic>,
    compile: f64,
    solve_ms: f64,
    start: Instant,
) -> Solution {
    let t = sp.times();
    let tf = sp.sigma;
    let checks = if opts.checks {
        let hold = match sp.disc.settings().hold {
            Hold::FirstOrder => runtime::Hold::Foh,
            Hold::ZeroOrder => runtime::Hold::Zoh,
        };
        crate::solution::check(
            mission,
            inputs,
            &t,
            &sp.x,
            &sp.u,
            tf,
            &CheckOptions {
                hold,
                substeps: opts.check_substeps.max(1),
            },
        )
    } else {
        Checks::default()
    };
    let (objective, outputs) = crate::solution::evaluate(mission, inputs, &t, &sp.x, &sp.u, tf);
    // A constraint violated at t = 0 that reads only what `initial` fixes: infeasible,
    // whatever the loop did. Converged, but a constraint or the dynamics do not hold at the
    // nodes: not optimal (DESIGN.md), and E0606 says where.
    let at_start = super::diagnose::violated_at_start(mission, &checks);
    let certified = diagnostics.iter().any(|d| d.code == "E0601");
    if !at_start.is_empty() && !certified {
        diagnostics.insert(0, super::diagnose::e0601_at_start(mission, &at_start));
    } else if at_start.is_empty() && details.status == ScvxStatus::Converged && !checks.holds() {
        diagnostics.insert(0, super::diagnose::e0606(mission, &checks, &t));
    }
    let proven_infeasible = certified || !at_start.is_empty();
    let status = if proven_infeasible {
        ReportStatus::Infeasible
    } else {
        report_status(&details.status, details.inaccurate || !checks.holds())
    };
    let stages = details.runs.iter().map(Stage::from).collect();
    let solver = details.runs.iter().map(|s| s.solver_iterations).sum();
    Solution {
        mission: mission.name.clone(),
        method: Method::Successive,
        status,
        tf,
        nodes,
        t,
        x: sp.x.clone(),
        u: sp.u.clone(),
        n_x: sp.n,
        n_u: sp.m,
        objective,
        stages,
        outputs,
        iterations: Iterations {
            solver,
            outer: details.records.len() as u32,
        },
        timing: TimingMs {
            compile,
            solve: solve_ms,
            total: start.elapsed().as_secs_f64() * 1e3,
        },
        checks,
        diagnostics,
        details: Details::Successive(Box::new(details)),
        mission_ir: Box::new(mission.clone()),
        inputs: inputs.to_vec(),
    }
}

/// E0601 for a successive mission whose subproblem without virtual control was proven
/// infeasible ([`subproblem::Subproblem::infeasibility_proof`]): the constraints in conflict
/// from the certificate's rows (weights `|z_i|·‖a_i‖`, [`runtime::rank_certificate`]), the
/// user's first, the dynamics after them.
fn infeasible_diagnostic(
    mission: &Mission,
    program: &runtime::ConeProgram,
    z: &[f64],
    nodes: usize,
    tf: f64,
) -> Diagnostic {
    let mut d = Diagnostic::error(
        "E0601",
        format!("mission `{}` is infeasible", mission.name),
        mission.span,
    )
    .with_label("no trajectory satisfies every constraint")
    .with_note(
        "proven on the convex subproblem without virtual control, which is the mission's own \
         problem at the nodes: the dynamics are affine, tf is fixed and every constraint is \
         convex, so successive convexification linearizes nothing; the infeasibility \
         certificate was checked independently of the solver",
    );
    let scale = runtime::RowScale {
        a: &program.a,
        b: &program.b,
    };
    let mut blame =
        runtime::rank_certificate(z, &program.row_origin, Some(scale), &Default::default())
            .unwrap_or_default();
    blame.sort_by_key(|b| !matches!(b.tag, RowTag::Constraint(_)));
    let time = |k: u32| tf * k as f64 / (nodes - 1).max(1) as f64;
    let mut named = 0;
    for b in blame {
        let where_ = match (b.nodes.first(), b.nodes.last()) {
            (Some(a), Some(z)) if a.first == z.last => {
                format!(" at node {} (t = {:.1} s)", a.first, time(a.first))
            }
            (Some(a), Some(z)) => format!(
                " at nodes {}–{} (t = {:.1}–{:.1} s)",
                a.first,
                z.last,
                time(a.first),
                time(z.last)
            ),
            _ => String::new(),
        };
        if let Some(c) = match b.tag {
            RowTag::Constraint(i) => mission.constraints.get(i),
            _ => None,
        } {
            d = d.with_secondary(c.span, format!("this constraint{where_} is in conflict"));
            named += 1;
        } else if b.tag == RowTag::Dynamics(None) && named == 0 {
            d = d.with_secondary(
                mission.model.span,
                format!("the dynamics{where_} are in conflict"),
            );
            named += 1;
        }
        if named >= 6 {
            break;
        }
    }
    d
}

impl SuccessiveDetails {
    /// The summary's lines on the loop.
    pub fn summary_lines(&self) -> String {
        let mut s = format!(
            "  {} SCvx iterations ({}), subproblem of {} variables, {} rows\n",
            self.records.len(),
            self.status,
            self.size.0,
            self.size.1
        );
        if !self.search.is_empty() {
            let answers = self
                .search
                .iter()
                .filter(|t| t.status == ReportStatus::Optimal)
                .count();
            let iterations: u32 = self.search.iter().map(|t| t.iterations.outer).sum();
            s += &format!(
                "  tf search: {} tf values ({answers} optimal), {iterations} SCvx iterations in all\n",
                self.search.len()
            );
        }
        s
    }

    /// The tf search's table for `--verbose` (empty without `time = search(…)`).
    pub fn search_table(&self) -> String {
        if self.search.is_empty() {
            return String::new();
        }
        let mut s =
            String::from("tf search\n        tf  nodes  status          objective  SCvx  start\n");
        for t in &self.search {
            s += &format!(
                "{:>10.4} {:>6}  {:<14} {:>10.6} {:>5}  {}\n",
                t.tf,
                t.nodes,
                crate::solution::status_word(t.status),
                t.objective,
                t.iterations.outer,
                if t.warm { "warm" } else { "initial" }
            );
        }
        s
    }

    /// The per-iteration table for `--verbose`.
    pub fn iteration_table(&self) -> String {
        let mut s = self.search_table();
        s.push_str(
            "iter        cost      ‖ν‖₁      ‖Δx‖         σ     merit  trust  step  discretize ms  lower ms  solve ms  search ms\n",
        );
        let several = self.runs.len() > 1;
        let mut rows: Vec<&IterationRecord> = Vec::new();
        let mut starts: Vec<usize> = Vec::new();
        for st in &self.runs {
            starts.push(rows.len());
            rows.extend(st.records.iter());
        }
        if self.runs.is_empty() {
            rows.extend(self.records.iter());
        }
        for (i, r) in rows.into_iter().enumerate() {
            if several {
                for j in (0..starts.len()).filter(|&j| starts[j] == i) {
                    let st = &self.runs[j];
                    s.push_str(&format!(
                        "stage {}: {} iterations, {}\n",
                        j + 1,
                        st.records.len(),
                        st.status
                    ));
                }
            }
            s.push_str(&format!(
                "{:>4}{} {:>11.5} {:>9.2e} {:>9.2e} {:>9.5} {:>9.4} {:>6} {:>5} {:>14.2} {:>9.2} {:>9.2} {:>10.2}\n",
                r.iteration,
                if r.rejected { "r" } else { " " },
                r.cost,
                r.virtual_control,
                r.state_step,
                r.sigma,
                r.merit,
                r.trust_scale,
                r.step_length,
                r.discretize_ms,
                r.lower_ms,
                r.solve_ms,
                r.search_ms
            ));
        }
        s
    }
}
