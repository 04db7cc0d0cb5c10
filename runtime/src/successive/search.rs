//! `time = search(a .. b)` under successive convexification: a golden-section search on tf
//! around fixed-tf SCvx solves, as Mazouz (2019, §5.2.5) runs G-COLD at fixed tf inside a
//! golden-section search on tf. What `descent solve` runs (`compiler::successive::search`,
//! each tf a new formulation of the mission) and what an emitted crate runs (each tf a
//! restart of its kept subproblem), generic over how one fixed-tf solve is done.
//!
//! The search itself is [`crate::search`]'s (the one the lossless driver runs): over the
//! node counts N·step of a `step` grid ([`minimize_integer`]), over the reals to
//! [`TF_TOLERANCE`] on a `nodes` grid ([`minimize_continuous`]). Each evaluation is the
//! caller's whole successive solve at that tf (every lexicographic stage). Its value is the
//! first stage's objective (times −1 to maximize) when the solution is `optimal`; anything
//! else is no answer at that tf, which the search treats as it treats an infeasible tf (the
//! feasible tf form an interval, the cost is unimodal on it). A later lexicographic stage is
//! solved at the first stage's tf, not searched again: the lossless driver's second search
//! keeps the first objective within its tolerance, which leaves tf little room.
//!
//! Warm start: an evaluation after the first starts from the converged trajectory of the
//! nearest tf solved so far, resampled uniformly in τ = t/tf onto its own nodes ([`resample`])
//! — the same path flown faster or slower. The first starts from the caller's reference, if
//! any, else from the mission's initial reference (straight line, hover, `guess { … }`; the
//! solve's `None`).
//!
//! Before the first answer the search solves at most [`UNANSWERED_LIMIT`] tf (the rest of
//! its scan is no answer unsolved). A tf whose solve cannot be set up ([`NoAnswer::Setup`])
//! is no answer there too (a `failed` trial); when no tf could be, that error is the result.
//! The result ([`Searched`]) is the solution at the best tf, with every tf tried
//! ([`TfTrial`]); when no tf gave an answer, the first one when every tf solved was proven
//! infeasible ([`Pick::AllInfeasible`]), else the one that violates its constraints and
//! dynamics the least ([`Pick::LeastViolating`]). The words (W0602, E0601's note) are the
//! caller's.

use crate::lossless::drive::TF_TOLERANCE;
use crate::search::{minimize_continuous, minimize_integer, SearchError};
use crate::{Iterations, ReportStatus};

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
    /// The loop started from an earlier tf's solution (or the caller's reference).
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

/// What the search reads of one fixed-tf solve's solution.
pub trait FixedTfSolution {
    /// Its status (`optimal` is the only answer).
    fn status(&self) -> ReportStatus;
    /// The first lexicographic stage's objective (SI, as the user wrote it: not times the
    /// sign) at the end of its loop; `None` without one.
    fn first_objective(&self) -> Option<f64>;
    /// SCvx iterations (every stage) and interior-point iterations.
    fn iterations(&self) -> Iterations;
    /// The node count of its trajectory.
    fn nodes(&self) -> usize;
    /// States at every node, node-major, physical units.
    fn states(&self) -> &[f64];
    /// Controls at every node, likewise.
    fn controls(&self) -> &[f64];
    /// How far it is from holding: the largest of the constraints' relative violation and the
    /// dynamics' relative residual (the post-solve checks').
    fn violation(&self) -> f64;
}

/// A trajectory a fixed-tf solve may start from: states and controls at `nodes` uniform
/// nodes, node-major, physical units.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    pub nodes: usize,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
}

impl Start {
    /// The trajectory resampled onto `nodes` uniform nodes ([`resample`]).
    pub fn at(&self, nodes: usize) -> Start {
        Start {
            nodes,
            x: resample(&self.x, self.nodes, nodes),
            u: resample(&self.u, self.nodes, nodes),
        }
    }
}

/// The grid the search moves tf on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TfGrid {
    /// `nodes = N`: tf over the reals, to [`TF_TOLERANCE`].
    Continuous,
    /// `step = h`: tf on the multiples of h (each its own node count).
    Step(f64),
}

/// The search's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchSettings {
    /// The bracket, s.
    pub lo: f64,
    pub hi: f64,
    pub grid: TfGrid,
    /// +1 to minimize the first objective, −1 to maximize it.
    pub sign: f64,
    /// Start each tf after the first from the nearest converged tf's trajectory; off: every
    /// tf from the caller's reference or the initial one.
    pub warm_start: bool,
}

/// Why a fixed-tf solve gave no solution.
#[derive(Debug, Clone, PartialEq)]
pub enum NoAnswer<E> {
    /// Its subproblem could not be set up at this tf (`descent solve`'s E0603): no answer
    /// here, the search goes on.
    Setup(E),
    /// Nothing can be solved (an input error): the search ends with it.
    Fatal(E),
}

/// Which solution the search's result is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pick {
    /// The one at the best tf (an answer: `optimal`).
    Best,
    /// No answer, every tf solved proven infeasible: the first one.
    AllInfeasible,
    /// No answer: the one that violates its constraints and dynamics the least.
    LeastViolating,
}

/// The search's result.
#[derive(Debug, Clone)]
pub struct Searched<S> {
    pub solution: S,
    pub pick: Pick,
    /// Every tf tried, in evaluation order (a setup failure is a `failed` trial).
    pub trials: Vec<TfTrial>,
    /// The iterations of every trial, summed.
    pub iterations: Iterations,
    /// How many tf were solved (the trials less the setup failures).
    pub solved: usize,
}

/// Why the search has no solution to give.
#[derive(Debug, Clone, PartialEq)]
pub enum SearchFailure<E> {
    /// A solve's [`NoAnswer::Fatal`].
    Fatal(E),
    /// The bracket is unusable.
    BadBracket(String),
    /// No tf could be set up: the first one's error.
    Setup(E),
    /// No tf was tried.
    NothingTried,
}

/// Runs the search (see the module docs). `node_count` gives the node count at a tf;
/// `reference` is where the first solve (and any without a converged neighbour) starts, `None`
/// for the mission's initial reference; `solve(tf, nodes, start)` is one fixed-tf solve at
/// `tf` on `nodes` nodes from `start` (already on those nodes; `None`: the initial
/// reference).
pub fn search<S, E>(
    settings: &SearchSettings,
    node_count: impl Fn(f64) -> usize,
    reference: Option<&Start>,
    mut solve: impl FnMut(f64, usize, Option<Start>) -> Result<S, NoAnswer<E>>,
) -> Result<Searched<S>, SearchFailure<E>>
where
    S: FixedTfSolution,
{
    let (lo, hi, sign) = (settings.lo, settings.hi, settings.sign);
    // Every solve of the search (its tf, the solution, warm-started); a fatal error ends it.
    let mut solved: Vec<(f64, S, bool)> = Vec::new();
    let mut trials: Vec<TfTrial> = Vec::new();
    let mut fatal: Option<E> = None;
    let mut first_setup: Option<E> = None;
    let mut evaluate = |tf: f64| -> Option<f64> {
        let unanswered = trials.len() >= UNANSWERED_LIMIT
            && !solved.iter().any(|e| e.1.status() == ReportStatus::Optimal);
        if fatal.is_some() || unanswered {
            return None;
        }
        let nodes = node_count(tf);
        let start = solved
            .iter()
            .filter(|(_, s, _)| settings.warm_start && s.status() == ReportStatus::Optimal)
            .min_by(|a, b| (a.0 - tf).abs().total_cmp(&(b.0 - tf).abs()))
            .map(|(_, s, _)| {
                Start {
                    nodes: s.nodes(),
                    x: s.states().to_vec(),
                    u: s.controls().to_vec(),
                }
                .at(nodes)
            })
            .or_else(|| reference.map(|r| r.at(nodes)));
        let warm = start.is_some();
        match solve(tf, nodes, start) {
            Ok(s) => {
                let optimal = s.status() == ReportStatus::Optimal;
                let value = optimal.then(|| s.first_objective().map_or(0.0, |j| sign * j));
                trials.push(TfTrial {
                    tf,
                    nodes: s.nodes(),
                    status: s.status(),
                    objective: s.first_objective().unwrap_or(f64::NAN),
                    iterations: s.iterations(),
                    warm,
                });
                solved.push((tf, s, warm));
                value
            }
            Err(NoAnswer::Setup(e)) => {
                trials.push(TfTrial {
                    tf,
                    nodes,
                    status: ReportStatus::Failed,
                    objective: f64::NAN,
                    iterations: Iterations::default(),
                    warm: false,
                });
                first_setup.get_or_insert(e);
                None
            }
            Err(NoAnswer::Fatal(e)) => {
                fatal = Some(e);
                None
            }
        }
    };
    let best = match settings.grid {
        TfGrid::Step(step) => {
            let na = ((lo / step - 1e-9).ceil() as i64).max(1);
            let nb = ((hi / step + 1e-9).floor() as i64).max(na);
            match minimize_integer(na, nb, |n| evaluate(n as f64 * step)) {
                Ok(r) => Ok(Some(r.x as f64 * step)),
                Err(SearchError::NoFeasible { .. }) => Ok(None),
                Err(SearchError::BadBracket(m)) => Err(m),
            }
        }
        TfGrid::Continuous => match minimize_continuous(lo, hi, TF_TOLERANCE, &mut evaluate) {
            Ok(r) => Ok(Some(r.x)),
            Err(SearchError::NoFeasible { .. }) => Ok(None),
            Err(SearchError::BadBracket(m)) => Err(m),
        },
    };
    if let Some(e) = fatal {
        return Err(SearchFailure::Fatal(e));
    }
    let best = best.map_err(SearchFailure::BadBracket)?;
    if solved.is_empty() {
        if let Some(e) = first_setup {
            return Err(SearchFailure::Setup(e));
        }
    }
    let iterations = Iterations {
        solver: trials.iter().map(|t| t.iterations.solver).sum(),
        outer: trials.iter().map(|t| t.iterations.outer).sum(),
    };
    let count = solved.len();
    let index = best.and_then(|tf| {
        solved
            .iter()
            .position(|(t, s, _)| *t == tf && s.status() == ReportStatus::Optimal)
    });
    let (solution, pick) = match index {
        Some(i) => (solved.swap_remove(i).1, Pick::Best),
        None => {
            let all_infeasible = solved
                .iter()
                .all(|(_, s, _)| s.status() == ReportStatus::Infeasible);
            let chosen = if all_infeasible {
                solved
                    .into_iter()
                    .next()
                    .map(|e| (e.1, Pick::AllInfeasible))
            } else {
                solved
                    .into_iter()
                    .filter(|(_, s, _)| s.status() != ReportStatus::Infeasible)
                    .min_by(|a, b| a.1.violation().total_cmp(&b.1.violation()))
                    .map(|e| (e.1, Pick::LeastViolating))
            };
            chosen.ok_or(SearchFailure::NothingTried)?
        }
    };
    Ok(Searched {
        solution,
        pick,
        trials,
        iterations,
        solved: count,
    })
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

    /// A stand-in for a fixed-tf solve: its objective, status and the start it was given.
    #[derive(Debug, Clone)]
    struct Fake {
        tf: f64,
        status: ReportStatus,
        objective: f64,
        violation: f64,
        x: Vec<f64>,
    }

    impl FixedTfSolution for Fake {
        fn status(&self) -> ReportStatus {
            self.status
        }
        fn first_objective(&self) -> Option<f64> {
            Some(self.objective)
        }
        fn iterations(&self) -> Iterations {
            Iterations {
                solver: 10,
                outer: 2,
            }
        }
        fn nodes(&self) -> usize {
            self.x.len()
        }
        fn states(&self) -> &[f64] {
            &self.x
        }
        fn controls(&self) -> &[f64] {
            &self.x
        }
        fn violation(&self) -> f64 {
            self.violation
        }
    }

    fn settings(grid: TfGrid) -> SearchSettings {
        SearchSettings {
            lo: 20.0,
            hi: 150.0,
            grid,
            sign: 1.0,
            warm_start: true,
        }
    }

    /// (tf − 68.75)² + 3 where tf ≥ 40, proven infeasible below: the search lands within its
    /// tolerance of 68.75 s, every trial after the first starts from the nearest optimal one's
    /// trajectory (whose state carries its tf), and the counts add up.
    #[test]
    fn the_search_finds_the_minimum_and_warm_starts_from_the_nearest_answer() {
        let mut starts: Vec<(f64, Option<f64>)> = Vec::new();
        let r = search(
            &settings(TfGrid::Continuous),
            |_| 4,
            None,
            |tf, nodes, start: Option<Start>| -> Result<Fake, NoAnswer<String>> {
                assert_eq!(start.as_ref().map_or(4, |s| s.x.len()), nodes);
                starts.push((tf, start.map(|s| s.x[0])));
                let feasible = tf >= 40.0;
                Ok(Fake {
                    tf,
                    status: if feasible {
                        ReportStatus::Optimal
                    } else {
                        ReportStatus::Infeasible
                    },
                    objective: (tf - 68.75).powi(2) + 3.0,
                    violation: 0.0,
                    x: vec![tf; nodes],
                })
            },
        )
        .unwrap();
        assert_eq!(r.pick, Pick::Best);
        assert!(
            (r.solution.tf - 68.75).abs() <= TF_TOLERANCE,
            "{}",
            r.solution.tf
        );
        assert_eq!(r.trials.len(), starts.len());
        assert_eq!(r.solved, starts.len());
        assert_eq!(r.iterations.outer, 2 * starts.len() as u32);
        assert_eq!(
            starts[0].1, None,
            "the first tf starts from the initial reference"
        );
        for (i, &(tf, from)) in starts.iter().enumerate().skip(1) {
            let nearest = starts[..i]
                .iter()
                .filter(|(t, _)| *t >= 40.0)
                .min_by(|a, b| (a.0 - tf).abs().total_cmp(&(b.0 - tf).abs()))
                .map(|s| s.0);
            assert_eq!(from, nearest, "trial {i} at {tf}");
            assert_eq!(r.trials[i].warm, nearest.is_some());
        }
    }

    /// Nothing optimal: the search stops solving after UNANSWERED_LIMIT tf; the result is the
    /// least violating solution, or the first one when every tf was proven infeasible; setup
    /// failures are `failed` trials, and when every tf failed so, the first error is the result.
    #[test]
    fn without_an_answer_the_search_stops_and_picks_as_documented() {
        let run = |status: ReportStatus| {
            search(
                &settings(TfGrid::Continuous),
                |_| 2,
                None,
                |tf, nodes, _| -> Result<Fake, NoAnswer<String>> {
                    Ok(Fake {
                        tf,
                        status,
                        objective: 1.0,
                        violation: (tf - 100.0).abs(),
                        x: vec![0.0; nodes],
                    })
                },
            )
            .unwrap()
        };
        let r = run(ReportStatus::MaxIterations);
        assert_eq!(r.trials.len(), UNANSWERED_LIMIT);
        assert_eq!(r.pick, Pick::LeastViolating);
        let least = r
            .trials
            .iter()
            .map(|t| (t.tf - 100.0).abs())
            .fold(f64::INFINITY, f64::min);
        assert_eq!((r.solution.tf - 100.0).abs(), least);
        let r = run(ReportStatus::Infeasible);
        assert_eq!(r.pick, Pick::AllInfeasible);
        assert_eq!(r.solution.tf, r.trials[0].tf);
        assert_eq!(r.solution.tf, 85.0, "the middle of the bracket first");

        let mut calls = 0;
        let r = search(
            &settings(TfGrid::Step(1.0)),
            |tf| tf as usize + 1,
            None,
            |tf, _, _| -> Result<Fake, NoAnswer<String>> {
                calls += 1;
                Err(NoAnswer::Setup(format!("no subproblem at {tf}")))
            },
        );
        assert_eq!(calls, UNANSWERED_LIMIT);
        assert_eq!(
            r.unwrap_err(),
            SearchFailure::Setup("no subproblem at 85".into())
        );
        let r = search(
            &settings(TfGrid::Continuous),
            |_| 2,
            None,
            |_, _, _| -> Result<Fake, NoAnswer<&str>> { Err(NoAnswer::Fatal("bad input")) },
        );
        assert_eq!(r.unwrap_err(), SearchFailure::Fatal("bad input"));
        let bad = SearchSettings {
            lo: 150.0,
            hi: 20.0,
            ..settings(TfGrid::Continuous)
        };
        let r = search(
            &bad,
            |_| 2,
            None,
            |_, _, _| -> Result<Fake, NoAnswer<()>> {
                unreachable!("no tf of a bad bracket is solved")
            },
        );
        assert!(matches!(r, Err(SearchFailure::BadBracket(_))));
    }

    /// A caller's reference is where a tf without a converged neighbour starts, resampled onto
    /// its nodes; with the warm start off, every tf starts there.
    #[test]
    fn a_callers_reference_is_resampled_and_used_without_a_neighbour() {
        let reference = Start {
            nodes: 3,
            x: vec![0.0, 1.0, 2.0],
            u: vec![5.0, 5.0, 5.0],
        };
        let off = SearchSettings {
            warm_start: false,
            ..settings(TfGrid::Continuous)
        };
        let r = search(
            &off,
            |_| 5,
            Some(&reference),
            |tf, nodes, start| -> Result<Fake, NoAnswer<String>> {
                let s = start.expect("the caller's reference");
                assert_eq!(s.x, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
                assert_eq!(s.u, vec![5.0; 5]);
                Ok(Fake {
                    tf,
                    status: ReportStatus::Optimal,
                    objective: (tf - 50.0).abs(),
                    violation: 0.0,
                    x: vec![-1.0; nodes],
                })
            },
        )
        .unwrap();
        assert!(r.trials.iter().all(|t| t.warm));
        assert!((r.solution.tf - 50.0).abs() <= TF_TOLERANCE);
    }
}
