//! `time = search(a .. b)` under successive convexification: a golden-section search on tf
//! around fixed-tf SCvx solves, as Mazouz (2019, §5.2.5) runs G-COLD at fixed tf inside a
//! golden-section search on tf.
//!
//! The search is runtime's ([`runtime::search`], the one the lossless driver runs): over the
//! node counts N·step of a `step` grid ([`minimize_integer`]), over the reals to
//! [`TF_TOLERANCE`] on a `nodes` grid ([`minimize_continuous`]). Each evaluation is the whole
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
use runtime::lossless::drive::TF_TOLERANCE;
use runtime::search::{minimize_continuous, minimize_integer, SearchError};
use runtime::{Iterations, ReportStatus};

use super::{Options, Reference};
use crate::ir::{Grid, Mission, Sense, Tensor, TimeOfFlight};
use crate::solution::{Details, Solution};

/// The search stops solving after this many tf without an answer, before its first answer:
/// the middle of the bracket and the dyadic scan down to a sixteenth of it (1 + 2 + 4 + 8
/// points). Runtime's search scans on down to its tolerance for a feasible tf, which for SCvx
/// loops that run to their iteration limit would cost hundreds of them.
pub const UNANSWERED_LIMIT: usize = 15;

/// One tf of the search.
#[derive(Debug, Clone, PartialEq)]
pub struct TfTrial {
    pub tf: f64,
    pub nodes: usize,
    /// The solution's status at this tf (`optimal` is the only answer).
    pub status: ReportStatus,
    /// The first stage's objective (SI) at the end of the loop, whatever the status.
    pub objective: f64,
    /// SCvx iterations (every stage) and interior-point iterations.
    pub iterations: Iterations,
    /// The loop started from an earlier tf's solution.
    pub warm: bool,
}

/// Values at `from` uniform nodes (node-major, `values.len() / from` per node) linearly
/// interpolated onto `to` uniform nodes over the same [0, 1] in τ.
pub fn resample(values: &[f64], from: usize, to: usize) -> Vec<f64> {
    if from == to || from == 0 || to == 0 {
        return values.to_vec();
    }
    let width = values.len() / from;
    let mut out = Vec::with_capacity(width * to);
    for k in 0..to {
        let s = if to > 1 {
            k as f64 * (from - 1) as f64 / (to - 1) as f64
        } else {
            0.0
        };
        let i = (s.floor() as usize).min(from.saturating_sub(2));
        let w = s - i as f64;
        for c in 0..width {
            let a = values[i * width + c];
            let b = values.get((i + 1) * width + c).copied().unwrap_or(a);
            out.push(a + w * (b - a));
        }
    }
    out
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
    let mut fixed = mission.clone();
    // Every solve of the search (its tf, the solution, warm-started); an input error ends it.
    let mut solved: Vec<(f64, Solution, bool)> = Vec::new();
    let mut input_error: Option<Vec<Diagnostic>> = None;
    // A tf whose subproblem could not be set up (E0603: its discretization failed, say) is no
    // answer there: (evaluation number, tf, nodes, the diagnostics).
    let mut setup_failed: Vec<(usize, f64, usize, Vec<Diagnostic>)> = Vec::new();
    let mut evaluate = |tf: f64| -> Option<f64> {
        let unanswered = solved.len() + setup_failed.len() >= UNANSWERED_LIMIT
            && !solved.iter().any(|e| e.1.is_optimal());
        if input_error.is_some() || unanswered {
            return None;
        }
        fixed.horizon.time = TimeOfFlight::Fixed(tf);
        let nodes = crate::discretize::node_count(mission.horizon.grid, tf);
        let warm = solved
            .iter()
            .filter(|(_, s, _)| opts.search_warm_start && s.is_optimal())
            .min_by(|a, b| (a.0 - tf).abs().total_cmp(&(b.0 - tf).abs()))
            .map(|(_, s, _)| Reference {
                tf,
                x: resample(&s.x, s.nodes, nodes),
                u: resample(&s.u, s.nodes, nodes),
            })
            .or_else(|| {
                opts.reference
                    .clone()
                    .map(|r| at_nodes(mission, r, tf, nodes))
            });
        let was_warm = warm.is_some();
        let eval_opts = Options {
            reference: warm,
            tf_guess: None,
            ..opts.clone()
        };
        match super::solve_fixed(&fixed, inputs, &eval_opts) {
            Ok(s) => {
                let value = s
                    .is_optimal()
                    .then(|| s.stages.first().map_or(0.0, |st| sign * st.objective));
                solved.push((tf, s, was_warm));
                value
            }
            Err(d) if d.iter().all(|d| d.code == "E0603") => {
                setup_failed.push((solved.len() + setup_failed.len(), tf, nodes, d));
                None
            }
            Err(d) => {
                input_error = Some(d);
                None
            }
        }
    };
    let best = match mission.horizon.grid {
        Grid::Step(step) => {
            let na = ((lo / step - 1e-9).ceil() as i64).max(1);
            let nb = ((hi / step + 1e-9).floor() as i64).max(na);
            match minimize_integer(na, nb, |n| evaluate(n as f64 * step)) {
                Ok(r) => Ok(Some(r.x as f64 * step)),
                Err(SearchError::NoFeasible { .. }) => Ok(None),
                Err(SearchError::BadBracket(m)) => Err(m),
            }
        }
        Grid::Nodes(_) => match minimize_continuous(lo, hi, TF_TOLERANCE, &mut evaluate) {
            Ok(r) => Ok(Some(r.x)),
            Err(SearchError::NoFeasible { .. }) => Ok(None),
            Err(SearchError::BadBracket(m)) => Err(m),
        },
    };
    if let Some(d) = input_error {
        return Err(d);
    }
    let best = best.map_err(|m| {
        vec![Diagnostic::error(
            "E0311",
            format!("the tf search cannot run: bad bracket {m}"),
            mission.horizon.span,
        )]
    })?;
    let mut trials: Vec<TfTrial> = solved
        .iter()
        .map(|(tf, s, warm)| TfTrial {
            tf: *tf,
            nodes: s.nodes,
            status: s.status,
            objective: s.stages.first().map_or(f64::NAN, |st| st.objective),
            iterations: s.iterations,
            warm: *warm,
        })
        .collect();
    for (at, tf, nodes, _) in &setup_failed {
        let trial = TfTrial {
            tf: *tf,
            nodes: *nodes,
            status: ReportStatus::Failed,
            objective: f64::NAN,
            iterations: Iterations::default(),
            warm: false,
        };
        trials.insert((*at).min(trials.len()), trial);
    }
    if solved.is_empty() {
        if let Some((_, _, _, d)) = setup_failed.into_iter().next() {
            return Err(d);
        }
    }
    let compile: f64 = solved.iter().map(|(_, s, _)| s.timing.compile).sum();
    let solve_ms: f64 = solved.iter().map(|(_, s, _)| s.timing.solve).sum();
    let iterations = Iterations {
        solver: trials.iter().map(|t| t.iterations.solver).sum(),
        outer: trials.iter().map(|t| t.iterations.outer).sum(),
    };
    let tried = trials.len();
    let index = best.and_then(|tf| {
        solved
            .iter()
            .position(|(t, s, _)| *t == tf && s.is_optimal())
    });
    let mut result = match index {
        Some(i) => solved.swap_remove(i).1,
        None => no_answer(mission, solved, lo, hi)?,
    };
    if index.is_none() && result.status != ReportStatus::Infeasible {
        let proven = trials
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
    result.iterations = iterations;
    result.timing.compile = compile;
    result.timing.solve = solve_ms;
    result.timing.total = start.elapsed().as_secs_f64() * 1e3;
    result.mission_ir = Box::new(mission.clone());
    if let Details::Successive(d) = &mut result.details {
        d.search = trials;
    }
    Ok(result)
}

/// A caller's reference (at its own tf and node count) resampled onto `nodes` and labelled
/// with `tf`.
fn at_nodes(mission: &Mission, r: Reference, tf: f64, nodes: usize) -> Reference {
    let n_x: usize = mission.model.states.iter().map(|v| v.shape.len()).sum();
    let from = r.x.len() / n_x.max(1);
    Reference {
        tf,
        x: resample(&r.x, from, nodes),
        u: resample(&r.u, from, nodes),
    }
}

/// No tf gave an answer: every tf proven infeasible is that proof (the first one's E0601,
/// with a note that the search tried every tf); otherwise the solution that violates its
/// constraints and dynamics the least.
fn no_answer(
    mission: &Mission,
    solved: Vec<(f64, Solution, bool)>,
    lo: f64,
    hi: f64,
) -> Result<Solution, Vec<Diagnostic>> {
    let tried = solved.len();
    let all_infeasible = solved
        .iter()
        .all(|(_, s, _)| s.status == ReportStatus::Infeasible);
    let least = |s: &Solution| {
        s.checks
            .max_violation_relative
            .max(s.checks.dynamics_relative)
    };
    let pick = if all_infeasible {
        solved.into_iter().next()
    } else {
        solved
            .into_iter()
            .filter(|(_, s, _)| s.status != ReportStatus::Infeasible)
            .min_by(|a, b| least(&a.1).total_cmp(&least(&b.1)))
    };
    let Some((_, mut s, _)) = pick else {
        return Err(vec![Diagnostic::error(
            "E0311",
            format!("the tf search from {lo} s to {hi} s tried no tf"),
            mission.horizon.span,
        )]);
    };
    if all_infeasible {
        if let Some(d) = s.diagnostics.iter_mut().find(|d| d.code == "E0601") {
            *d = d.clone().with_note(format!(
                "the tf search tried {tried} values from {lo} s to {hi} s: every one was proven infeasible this way"
            ));
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_is_linear_in_tau() {
        // Two components per node, 3 nodes → 5 nodes: the midpoints interpolate.
        let v = [0.0, 10.0, 1.0, 20.0, 3.0, 40.0];
        let r = resample(&v, 3, 5);
        assert_eq!(
            r,
            vec![0.0, 10.0, 0.5, 15.0, 1.0, 20.0, 2.0, 30.0, 3.0, 40.0]
        );
        // Fewer nodes: the ends stay, the middle is interpolated.
        let r = resample(&v, 3, 2);
        assert_eq!(r, vec![0.0, 10.0, 3.0, 40.0]);
        assert_eq!(resample(&v, 3, 3), v.to_vec());
    }
}
