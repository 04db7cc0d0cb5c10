//! `time = search(a .. b)` under successive convexification: a golden-section search on tf
//! around fixed-tf SCvx solves, as Mazouz (2019, §5.2.5) runs G-COLD at fixed tf inside a
//! golden-section search on tf.
//!
//! The search is runtime's ([`runtime::search`], the one the lossless driver runs): over the
//! node counts N·step of a `step` grid ([`runtime::search::minimize_integer`]), over the reals to
//! [`runtime::lossless::drive::TF_TOLERANCE`] on a `nodes` grid ([`runtime::search::minimize_continuous`]). Each evaluation is the whole
//! successive solve of the mission with `time` fixed at that tf ([`super::solve`]; every
//! lexicographic stage), its own subproblem (a window in seconds is placed on that tf's
//! nodes; a `step` grid changes the node count). Its value is the first stage's objective
//! (times −1 to maximize) when the solution is `optimal`; anything else is no answer at that
//! tf, which the search treats as it treats an infeasible tf (the feasible tf form an
//! interval, the cost is unimodal on it). A later lexicographic stage is solved at the first
//! stage's tf, not searched again: the lossless driver's second search keeps the first
//! objective within its tolerance, which leaves tf little room.
//!
//! Warm start: an evaluation after the first starts from the converged trajectory of the
//! nearest tf solved so far, resampled uniformly in τ = t/tf onto its own nodes ([`resample`])
//! — the same path flown faster or slower. The first starts from the mission's initial
//! reference (straight line, hover, `guess { … }`).
//!
//! The result is the solution at the best tf, with every tf tried ([`TfTrial`]: status,
//! objective, SCvx iterations) in [`super::SuccessiveDetails::search`] and the report's
//! `"search"`. A tf whose subproblem cannot be set up (E0603) is no answer there too (status
//! `failed`); when no tf could be, that error is the result. Before the first answer the search solves at most [`UNANSWERED_LIMIT`] tf
//! (the rest of its scan is no answer unsolved). When no tf gave an answer the result is the
//! least-violating solution found,
//! with W0602 saying so; when every tf tried was proven infeasible, the first one's E0601 with
//! a note that the search tried them all.

use std::time::Instant;

use dsl::Diagnostic;
use runtime::successive::search::{
    search, FixedTfSolution, NoAnswer, Pick, SearchFailure, SearchSettings, Start, TfGrid,
};
use runtime::{Iterations, ReportStatus};

use super::{Options, Reference};
use crate::ir::{Grid, Mission, Sense, Tensor, TimeOfFlight};
use crate::solution::{Details, Solution};

pub use runtime::successive::search::{resample, TfTrial, UNANSWERED_LIMIT};

/// What the search reads of an in-process fixed-tf solution.
impl FixedTfSolution for Solution {
    fn status(&self) -> ReportStatus {
        self.status
    }
    fn first_objective(&self) -> Option<f64> {
        self.stages.first().map(|st| st.objective)
    }
    fn iterations(&self) -> Iterations {
        self.iterations
    }
    fn nodes(&self) -> usize {
        self.nodes
    }
    fn states(&self) -> &[f64] {
        &self.x
    }
    fn controls(&self) -> &[f64] {
        &self.u
    }
    fn violation(&self) -> f64 {
        self.checks
            .max_violation_relative
            .max(self.checks.dynamics_relative)
    }
}

/// Solves a mission whose horizon says `time = search(lo .. hi)` (see the module docs).
pub fn solve(
    mission: &Mission,
    inputs: &[Tensor],
    opts: &Options,
    lo: f64,
    hi: f64,
) -> Result<Solution, Vec<Diagnostic>> {
    let start = Instant::now();
    let sign = match mission.objectives.first() {
        Some(o) if o.sense == Sense::Maximize => -1.0,
        _ => 1.0,
    };
    let settings = SearchSettings {
        lo,
        hi,
        grid: match mission.horizon.grid {
            Grid::Step(step) => TfGrid::Step(step),
            Grid::Nodes(_) => TfGrid::Continuous,
        },
        sign,
        warm_start: opts.search_warm_start,
    };
    // A caller's reference (at its own tf and node count): where a tf without a converged
    // neighbour starts.
    let n_x: usize = mission.model.states.iter().map(|v| v.shape.len()).sum();
    let reference = opts.reference.as_ref().map(|r| Start {
        nodes: r.x.len() / n_x.max(1),
        x: r.x.clone(),
        u: r.u.clone(),
    });
    let mut fixed = mission.clone();
    let (mut compile, mut solve_ms) = (0.0, 0.0);
    let searched = search(
        &settings,
        |tf| crate::discretize::node_count(mission.horizon.grid, tf),
        reference.as_ref(),
        |tf, _nodes, from: Option<Start>| {
            fixed.horizon.time = TimeOfFlight::Fixed(tf);
            let eval_opts = Options {
                reference: from.map(|s| Reference { tf, x: s.x, u: s.u }),
                tf_guess: None,
                ..opts.clone()
            };
            match super::solve_fixed(&fixed, inputs, &eval_opts) {
                Ok(s) => {
                    compile += s.timing.compile;
                    solve_ms += s.timing.solve;
                    Ok(s)
                }
                // The subproblem could not be set up at this tf (its discretization failed,
                // say): no answer there.
                Err(d) if d.iter().all(|d| d.code == "E0603") => Err(NoAnswer::Setup(d)),
                Err(d) => Err(NoAnswer::Fatal(d)),
            }
        },
    );
    let searched = match searched {
        Ok(s) => s,
        Err(SearchFailure::Fatal(d) | SearchFailure::Setup(d)) => return Err(d),
        Err(SearchFailure::BadBracket(m)) => {
            return Err(vec![Diagnostic::error(
                "E0311",
                format!("the tf search cannot run: bad bracket {m}"),
                mission.horizon.span,
            )])
        }
        Err(SearchFailure::NothingTried) => {
            return Err(vec![Diagnostic::error(
                "E0311",
                format!("the tf search from {lo} s to {hi} s tried no tf"),
                mission.horizon.span,
            )])
        }
    };
    let tried = searched.trials.len();
    let mut result = searched.solution;
    // Every tf proven infeasible is that proof: the first one's E0601, with a note that the
    // search tried every tf.
    if searched.pick == Pick::AllInfeasible {
        if let Some(d) = result.diagnostics.iter_mut().find(|d| d.code == "E0601") {
            *d = d.clone().with_note(format!(
                "the tf search tried {} values from {lo} s to {hi} s: every one was proven infeasible this way",
                searched.solved
            ));
        }
    }
    if searched.pick != Pick::Best && result.status != ReportStatus::Infeasible {
        let proven = searched
            .trials
            .iter()
            .filter(|t| t.status == ReportStatus::Infeasible)
            .count();
        result.diagnostics.insert(
            0,
            Diagnostic::warning(
                "W0602",
                format!(
                    "no tf of the search gave a converged solution that holds the constraints: {tried} tf values from {lo} s to {hi} s tried ({proven} proven infeasible){}; the result is the one at tf = {:.4} s, which violates the least",
                    if tried >= UNANSWERED_LIMIT { ", the search stopped there" } else { "" },
                    result.tf
                ),
                mission.horizon.span,
            )
            .with_label("searched here"),
        );
    }
    result.iterations = searched.iterations;
    result.timing.compile = compile;
    result.timing.solve = solve_ms;
    result.timing.total = start.elapsed().as_secs_f64() * 1e3;
    result.mission_ir = Box::new(mission.clone());
    if let Details::Successive(d) = &mut result.details {
        d.search = searched.trials;
    }
    Ok(result)
}
