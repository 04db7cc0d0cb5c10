//! The successive-convexification (SCvx) loop: generic iteration logic and statuses.
//!
//! Mao, Szmuk & Açıkmeşe 2016 ("Successive convexification of non-convex optimal control
//! problems and its convergence properties"); Szmuk & Açıkmeşe 2018 (arXiv 1802.03827, Sec. IV):
//! linearize about the reference, solve the convex subproblem (virtual control ν against
//! artificial infeasibility, a trust-region penalty against artificial unboundedness), take the
//! solution as the next reference, stop when ‖ν‖₁ and the step are below tolerance.
//!
//! Terminology:
//! - *Reference*: the trajectory the subproblem is linearized about.
//! - *Step*: how far the subproblem's solution moved from the reference (the problem defines the
//!   norm; the compiler uses the largest node step in scaled variables plus the dilation step).
//! - *Merit*: the nonlinear cost of a reference, objective plus the penalty weight times the
//!   ℓ1 norm of its true (propagated) dynamics defect; the best iterate is the one with the
//!   smallest merit, kept when the loop stops without converging.
//!
//! Architecture invariant: this module never builds a subproblem; [`Subproblem::refill`] only
//! writes values into a fixed structure (the compiler's builder; `Solver::update`).

use std::fmt;
use std::time::Instant;

/// Stopping rule of [`run`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScvxSettings {
    /// At most this many convex subproblems.
    pub max_iterations: usize,
    /// Converged when ‖ν‖₁ ≤ this …
    pub virtual_tolerance: f64,
    /// … and the step ≤ this, or the objective is flat (see `flat_tolerance`).
    pub step_tolerance: f64,
    /// The flat-objective stop: the accepted step changed the objective by at most this
    /// (relative) and left a true dynamics defect (scaled ℓ1) of at most this; near the base
    /// trust-region weight that ends the loop, under a stiffer one a probe at the base weight
    /// decides (see [`run`]).
    pub flat_tolerance: f64,
}

impl Default for ScvxSettings {
    fn default() -> Self {
        // 50: the manual's 6-DoF example (Hop6dof) needs 35, more than the earlier 30
        // (docs/performance.md).
        ScvxSettings {
            max_iterations: 50,
            virtual_tolerance: 1e-4,
            step_tolerance: 1e-4,
            flat_tolerance: 1e-5,
        }
    }
}

/// How the loop ended.
#[derive(Debug, Clone, PartialEq)]
pub enum ScvxStatus {
    /// ‖ν‖₁ and the step fell below tolerance: the reference is a solution of the nonconvex
    /// problem (to the discretization's accuracy).
    Converged,
    /// The iteration limit was hit; the best iterate (smallest merit) is kept.
    MaxIterations,
    /// A subproblem could not be solved (solver failure, infeasible despite virtual control,
    /// or the discretization diverged); the best iterate so far is kept.
    Failed(String),
}

impl ScvxStatus {
    /// The JSON contract's status word (DESIGN.md).
    pub fn contract_word(&self) -> &'static str {
        match self {
            ScvxStatus::Converged => "optimal",
            ScvxStatus::MaxIterations => "max_iterations",
            ScvxStatus::Failed(_) => "failed",
        }
    }
}

impl fmt::Display for ScvxStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScvxStatus::Converged => f.write_str("converged"),
            ScvxStatus::MaxIterations => f.write_str("iteration limit reached"),
            ScvxStatus::Failed(why) => write!(f, "failed: {why}"),
        }
    }
}

/// What one convex subproblem produced, as reported by [`Subproblem::solve`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// The subproblem's objective without the penalties (the user's objective, linearized).
    pub cost: f64,
    /// ‖ν‖₁ (scaled units).
    pub virtual_control: f64,
    /// The step size (see the module docs).
    pub step: f64,
    /// The largest node state step ‖Δx‖ (scaled units).
    pub state_step: f64,
    /// The dilation σ (= tf) of the solution.
    pub sigma: f64,
    /// Interior-point iterations.
    pub solver_iterations: u32,
    /// The merit the convex model predicts at the solution (linearized objective + w_ν ‖ν‖₁,
    /// same normalization as [`Subproblem::accept`]'s nonlinear merit).
    pub predicted: f64,
}

/// One SCvx iteration, for `--verbose` and the bench.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IterationRecord {
    /// 1-based.
    pub iteration: usize,
    pub cost: f64,
    pub virtual_control: f64,
    /// ‖Δx‖: the largest node state step (scaled units).
    pub state_step: f64,
    pub step: f64,
    pub sigma: f64,
    /// Merit of the new reference (objective + w_ν ‖true defect‖₁).
    pub merit: f64,
    pub solver_iterations: u32,
    /// The step was rejected by the ratio test (the reference did not change).
    pub rejected: bool,
    /// Trust-region weight multiplier used for this solve.
    pub trust_scale: f64,
    /// Fraction of the subproblem's step that was taken (the merit line search; 1 = full).
    pub step_length: f64,
    pub discretize_ms: f64,
    /// Writing the new values into the fixed subproblem structure.
    pub lower_ms: f64,
    /// The merit line search (propagations of shortened steps), 0 when not run.
    pub search_ms: f64,
    pub solve_ms: f64,
}

/// The problem side of the loop: a convex subproblem built once, refilled each iteration.
pub trait Subproblem {
    /// Linearize and discretize about the current reference.
    fn discretize(&mut self) -> Result<(), String>;
    /// Write the new values into the subproblem (structure fixed).
    fn refill(&mut self) -> Result<(), String>;
    /// Solve the subproblem; on success its solution becomes the candidate.
    fn solve(&mut self) -> Result<StepInfo, String>;
    /// The nonlinear merit of the current reference.
    fn reference_merit(&mut self) -> Result<f64, String>;
    /// Make the candidate the reference and return its merit.
    fn accept(&mut self) -> Result<f64, String>;
    /// After [`Subproblem::accept`]: move the reference to `previous + alpha (candidate −
    /// previous)` (0 < alpha ≤ 1) and return its merit. Convex constraints hold there (a
    /// convex combination of two points that satisfy them); the dynamics are judged by the
    /// merit.
    fn shorten(&mut self, alpha: f64) -> Result<f64, String>;
    /// The two parts of the current reference's merit: (objective, true defect), in the
    /// normalization of [`Subproblem::reference_merit`] (merit = objective + w_ν · defect).
    fn merit_parts(&self) -> (f64, f64);
    /// Undo the last [`Subproblem::accept`] (the ratio test rejected the step); the
    /// discretization of the restored reference is still the current one.
    fn reject(&mut self);
    /// Set the trust-region weights to `scale` times their base values.
    fn set_trust_scale(&mut self, scale: f64);
    /// Remember the current reference as the best iterate.
    fn keep_best(&mut self);
    /// Restore the best iterate as the reference (after a stop without convergence).
    fn restore_best(&mut self);
}

/// The outcome of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScvxOutcome {
    pub status: ScvxStatus,
    pub records: Vec<IterationRecord>,
    /// Total interior-point iterations.
    pub solver_iterations: u32,
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// Ratio-test thresholds and the trust-weight schedule (Mao, Szmuk & Açıkmeşe 2016, Alg. 1,
/// with the trust region as a soft penalty: "shrinking" the region multiplies its weight).
/// Mao et al. relax only above ρ₂ = 0.7; relaxing above 0.25 is faster on the Szmuk 3-D case
/// (and changes nothing on the 2-D case, whose steps are all accepted).
const RHO_REJECT: f64 = 0.0;
const RHO_SHRINK: f64 = 0.25;
const RHO_GROW: f64 = 0.25;
const SCALE_MAX: f64 = 1e6;
/// ‖ν‖₁ below which the ratio test is applied.
const RATIO_TEST_FEASIBLE: f64 = 1e-6;
/// Predicted merit decreases below this fraction of the merit are within the noise of the
/// linearization: the step is taken without a ratio test.
const RATIO_TEST_SIGNIFICANT: f64 = 1e-6;
/// Sufficient decrease of the merit line search (Armijo): a step of length α is taken when
/// the merit falls by at least this fraction of α times the decrease the convex model
/// predicts for the full step.
const ARMIJO: f64 = 0.25;
/// The flat-objective stop trusts a flat step at a trust-region weight within this factor of
/// its base. Much stiffer, the step may be small because it is held back, not because the
/// objective is stationary (trust scales of 1e5 gave false stops at tf 4.58 on the Szmuk 3-D
/// case; the genuine flat tails of Fig. 7 and the 6-DoF cases run at 8–64): there the loop
/// probes at the base weight before it stops.
const FLAT_SCALE_MAX: f64 = 100.0;
/// The line search runs while the reference's defect penalty (w_ν · its true defect) is at
/// least this fraction of its objective. Near feasibility the ℓ1 merit punishes the
/// second-order defect of good steps (the Maratos effect): backtracking there only slows the
/// tail (the integral-bound and lexicographic-stage tests stalled at quarter steps).
const LINE_SEARCH_FAR: f64 = 0.1;
/// A shortened step stiffens the trust weight up to this multiple of its base.
const SHORTENED_SCALE_MAX: f64 = 16.0;
/// Step lengths tried after the full step, in order.
const SHORTER_STEPS: [f64; 2] = [0.5, 0.25];
/// The stagnation stop: when the best merit has not fallen by [`STALL_RELATIVE`] (relative)
/// over this many iterations, the loop stops (status failed, the best iterate kept) instead
/// of running to an iteration limit that a tolerance below what the arithmetic resolves
/// (`tolerance = 1e-300`) would never let it reach. The literature cases converge in at most
/// 18 iterations, every one of them improving the merit.
const STALL_WINDOW: usize = 20;
/// About 4500 ε: rounding noise, not progress.
const STALL_RELATIVE: f64 = 1e-12;

/// [`run`] allocates its iteration records for at most this many iterations up front (a
/// longer run grows them as it goes).
const PREALLOCATED_ITERATIONS: usize = 1000;

/// What the merit line search chose.
struct LineSearch {
    alpha: f64,
    merit: f64,
}

/// Backtracks along the subproblem's step when the full step does not decrease the merit
/// enough (Nocedal & Wright 2006, Alg. 3.1, on the ℓ1 merit; a propagation per trial, no
/// convex solve): the first α of [`SHORTER_STEPS`] with sufficient decrease, else the best
/// of the trials. Near a reference far from dynamically feasible the full step of a poor
/// linearization overshoots (the period-2 cycles of the plain iteration); a fraction of it
/// still lowers the defect. The reference is left at the chosen point.
fn line_search<P: Subproblem>(
    problem: &mut P,
    merit_ref: f64,
    full_merit: f64,
    predicted_decrease: f64,
) -> Result<LineSearch, String> {
    let enough = |alpha: f64, merit: f64| merit <= merit_ref - ARMIJO * alpha * predicted_decrease;
    if predicted_decrease.is_nan() || predicted_decrease <= 0.0 || enough(1.0, full_merit) {
        return Ok(LineSearch {
            alpha: 1.0,
            merit: full_merit,
        });
    }
    let mut best = LineSearch {
        alpha: 1.0,
        merit: full_merit,
    };
    let mut at = 1.0;
    for alpha in SHORTER_STEPS {
        let merit = problem.shorten(alpha)?;
        at = alpha;
        if merit < best.merit || !best.merit.is_finite() {
            best = LineSearch { alpha, merit };
        }
        if enough(alpha, merit) {
            break;
        }
    }
    if at != best.alpha {
        best.merit = problem.shorten(best.alpha)?;
    }
    Ok(best)
}

/// Runs SCvx: discretize, refill, solve, a merit line search along the step, then the ratio
/// test of Mao, Szmuk & Açıkmeşe 2016 on the nonlinear merit: a step that makes the merit
/// worse is rejected and re-solved with a 4× stiffer trust-region weight (no new
/// discretization); a poor or shortened step is accepted with a 2× stiffer weight, a good
/// one relaxes the weight by half (never below its base value). On benign problems every full step is
/// accepted at the base weight, as in Szmuk & Açıkmeşe 2018. The best accepted iterate by
/// merit is restored when the loop does not converge.
///
/// Converged: ‖ν‖₁ ≤ `virtual_tolerance` and either the step ≤ `step_tolerance`, or the
/// objective is flat — the accepted step changed the objective by at most `flat_tolerance`
/// (relative), the new reference is dynamically feasible (true defect ≤ `flat_tolerance`),
/// and the trust-region weight was within `FLAT_SCALE_MAX` of its base. The flat stop ends
/// the slow tail where the step keeps moving directions the objective does not see (a
/// bang-bang switch sliding between nodes) and the ℓ1 merit halves every other step (the
/// Maratos effect).
///
/// A flat step under a stiffer trust region (the tail of rejected and accepted steps whose
/// weight doubles every pair, the 6-DoF parafoil's from iteration 24) is not trusted on its
/// own, because a stiff region also makes the objective look flat: the next iteration is a
/// *probe*, the subproblem about the flat reference at the base weight. If the probe's step
/// lowers the merit by more than `flat_tolerance` (relative to the objective), the flat look
/// was the trust region's: the step is taken and the loop goes on from the base weight.
/// Otherwise the probe is rejected and the flat reference is converged: neither the stiff
/// model (the flat step) nor the loose one (the probe) finds a lower merit, the reference is
/// dynamically feasible, and ‖ν‖₁ is below tolerance — the evidence the flat stop at the base
/// weight rests on, plus the flat step. A run held back by a stiff region is not stopped: the
/// loose step that the stiff region withheld improves the merit.
pub fn run<P: Subproblem>(problem: &mut P, settings: &ScvxSettings) -> ScvxOutcome {
    // The per-iteration storage is allocated up front: an iteration pushes into it without
    // allocating (runtime/tests/successive_alloc.rs).
    let capacity = settings.max_iterations.min(PREALLOCATED_ITERATIONS);
    let mut records = Vec::with_capacity(capacity);
    let mut best_merit = f64::INFINITY;
    let mut total_iterations = 0u32;
    let mut scale = 1.0;
    let mut stale = true; // the reference changed since the last discretization
                          // The last accepted step may still be undone (its discretization has not succeeded yet).
    let mut undoable = false;
    let fail = |why: String, records: Vec<IterationRecord>, it: u32, p: &mut P, any: bool| {
        if any {
            p.restore_best();
        }
        ScvxOutcome {
            status: ScvxStatus::Failed(why),
            records,
            solver_iterations: it,
        }
    };
    let mut merit_ref = match problem.reference_merit() {
        Ok(m) => m,
        Err(e) => return fail(e, records, 0, problem, false),
    };
    let mut objective_ref = problem.merit_parts().0;
    problem.set_trust_scale(scale);
    // The best merit before each iteration, for the stagnation stop.
    let mut best_before: Vec<f64> = Vec::with_capacity(capacity);
    // This iteration probes a flat reference at the base trust weight.
    let mut probing = false;
    for iteration in 1..=settings.max_iterations {
        let any = best_merit.is_finite();
        if let Some(&then) = best_before
            .len()
            .checked_sub(STALL_WINDOW)
            .and_then(|k| best_before.get(k))
        {
            let improved = best_merit < then
                && (then.is_infinite() || then - best_merit > STALL_RELATIVE * then.abs());
            if !improved {
                let why = format!(
                    "stalled: the merit did not improve in {STALL_WINDOW} iterations (best \
                     {best_merit:.6e}); the tolerances may be finer than the arithmetic resolves"
                );
                return fail(why, records, total_iterations, problem, any);
            }
        }
        best_before.push(best_merit);
        let t0 = Instant::now();
        if stale {
            if let Err(e) = problem.discretize() {
                // The last accepted step led where the sensitivities cannot be integrated (a
                // stiff or diverging interval): reject it like a step that worsens the merit
                // and re-solve from the previous reference with a stiffer trust region.
                if !undoable {
                    return fail(e, records, total_iterations, problem, any);
                }
                problem.reject();
                if let Some(last) = records.last_mut() {
                    last.rejected = true;
                }
                scale = (scale * 4.0).min(SCALE_MAX);
                problem.set_trust_scale(scale);
                if let Err(e) = problem.discretize() {
                    return fail(e, records, total_iterations, problem, any);
                }
            }
            stale = false;
            // The discretization may have chosen new RK4 step counts (runtime::foh), which
            // the propagations now start from: the reference's merit in the same arithmetic
            // as its candidates'. Where the counts did not change this is the same number.
            match problem.reference_merit() {
                Ok(m) => merit_ref = m,
                Err(e) => return fail(e, records, total_iterations, problem, any),
            }
            objective_ref = problem.merit_parts().0;
        }
        undoable = false;
        let discretize_ms = ms(t0);
        let t1 = Instant::now();
        if let Err(e) = problem.refill() {
            return fail(e, records, total_iterations, problem, any);
        }
        let lower_ms = ms(t1);
        let t2 = Instant::now();
        let info = match problem.solve() {
            Ok(i) => i,
            Err(e) => return fail(e, records, total_iterations, problem, any),
        };
        let solve_ms = ms(t2);
        total_iterations += info.solver_iterations;
        let full_merit = match problem.accept() {
            Ok(m) => m,
            Err(e) => return fail(e, records, total_iterations, problem, any),
        };
        let full_predicted = merit_ref - info.predicted;
        // Far from dynamically feasible (the defect's share of the merit at least
        // LINE_SEARCH_FAR of the objective) the step is searched; near it, the full step is
        // taken and the ratio test judges it.
        let far = merit_ref - objective_ref > LINE_SEARCH_FAR * objective_ref.abs();
        let t3 = Instant::now();
        let search = if far {
            line_search(problem, merit_ref, full_merit, full_predicted)
        } else {
            Ok(LineSearch {
                alpha: 1.0,
                merit: full_merit,
            })
        };
        let search = match search {
            Ok(s) => s,
            Err(e) => return fail(e, records, total_iterations, problem, any),
        };
        let search_ms = ms(t3);
        let (alpha, merit) = (search.alpha, search.merit);
        let (objective, defect) = problem.merit_parts();
        let (step, state_step) = (alpha * info.step, alpha * info.state_step);
        let flat_tolerance = settings.flat_tolerance * objective_ref.abs().max(f64::MIN_POSITIVE);
        let flat_step = defect <= settings.flat_tolerance
            && (objective - objective_ref).abs() <= flat_tolerance;
        let flat = scale <= FLAT_SCALE_MAX && flat_step;
        let converged = merit.is_finite()
            && info.virtual_control <= settings.virtual_tolerance
            && (step <= settings.step_tolerance || flat);
        let actual = merit_ref - merit;
        let predicted = alpha * full_predicted;
        // The ratio test applies once the convex model is dynamically feasible (ν ≈ 0): before,
        // the merit is dominated by the defect of a reference far from feasible and every
        // step would look bad. A model that predicts (almost) no decrease has nothing left
        // to gain: take the step.
        let gated = info.virtual_control <= RATIO_TEST_FEASIBLE
            && predicted > RATIO_TEST_SIGNIFICANT * merit_ref.abs().max(1.0);
        let rho = if gated { actual / predicted } else { 1.0 };
        // A probe that does not lower the merit by more than the flat tolerance: the flat
        // reference it started from is the answer.
        let improved = merit < merit_ref - flat_tolerance;
        let probe_failed = probing && !converged && !improved;
        probing = false;
        let rejected = !converged && (rho < RHO_REJECT || !merit.is_finite()) || probe_failed;
        records.push(IterationRecord {
            iteration,
            cost: info.cost,
            virtual_control: info.virtual_control,
            state_step,
            step,
            sigma: info.sigma,
            merit,
            solver_iterations: info.solver_iterations,
            rejected,
            trust_scale: scale,
            step_length: alpha,
            discretize_ms,
            lower_ms,
            search_ms,
            solve_ms,
        });
        if probe_failed {
            problem.reject();
            return ScvxOutcome {
                status: ScvxStatus::Converged,
                records,
                solver_iterations: total_iterations,
            };
        }
        if rejected {
            problem.reject();
            scale = (scale * 4.0).min(SCALE_MAX);
            problem.set_trust_scale(scale);
            continue;
        }
        stale = true;
        undoable = true;
        merit_ref = merit;
        objective_ref = objective;
        // A converged reference is the answer even if an earlier one had a lower merit.
        if merit <= best_merit || converged {
            best_merit = merit;
            problem.keep_best();
        }
        if converged {
            return ScvxOutcome {
                status: ScvxStatus::Converged,
                records,
                solver_iterations: total_iterations,
            };
        }
        if flat_step && scale > FLAT_SCALE_MAX {
            probing = true;
            scale = 1.0;
            problem.set_trust_scale(scale);
            continue;
        }
        // A step the line search had to shorten came from a model trusted too far.
        let next = if rho < RHO_SHRINK {
            (scale * 2.0).min(SCALE_MAX)
        } else if alpha < 1.0 {
            // Never past the flat stop's bound: in a Maratos tail every other step is short.
            (scale * 2.0).min(SHORTENED_SCALE_MAX).max(scale)
        } else if rho > RHO_GROW {
            (scale * 0.5).max(1.0)
        } else {
            scale
        };
        if next != scale {
            scale = next;
            problem.set_trust_scale(scale);
        }
    }
    if best_merit.is_finite() {
        problem.restore_best();
    }
    ScvxOutcome {
        status: ScvxStatus::MaxIterations,
        records,
        solver_iterations: total_iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scalar fixed-point toy: each "solve" halves the distance to 1 with ν = step.
    struct Toy {
        x: f64,
        previous: f64,
        candidate: f64,
        best: f64,
        fail_at: Option<usize>,
        calls: usize,
    }

    impl Subproblem for Toy {
        fn discretize(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn refill(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn solve(&mut self) -> Result<StepInfo, String> {
            self.calls += 1;
            if Some(self.calls) == self.fail_at {
                return Err("boom".into());
            }
            self.candidate = self.x + 0.5 * (1.0 - self.x);
            let step = (self.candidate - self.x).abs();
            Ok(StepInfo {
                step,
                virtual_control: step,
                predicted: (1.0 - self.candidate).abs(),
                ..StepInfo::default()
            })
        }
        fn reference_merit(&mut self) -> Result<f64, String> {
            Ok((1.0 - self.x).abs())
        }
        fn accept(&mut self) -> Result<f64, String> {
            self.previous = self.x;
            self.x = self.candidate;
            Ok((1.0 - self.x).abs())
        }
        fn shorten(&mut self, alpha: f64) -> Result<f64, String> {
            self.x = self.previous + alpha * (self.candidate - self.previous);
            Ok((1.0 - self.x).abs())
        }
        fn merit_parts(&self) -> (f64, f64) {
            ((1.0 - self.x).abs(), 0.0)
        }
        fn reject(&mut self) {
            self.x = self.previous;
        }
        fn set_trust_scale(&mut self, _scale: f64) {}
        fn keep_best(&mut self) {
            self.best = self.x;
        }
        fn restore_best(&mut self) {
            self.x = self.best;
        }
    }

    fn toy(fail_at: Option<usize>) -> Toy {
        Toy {
            x: 0.0,
            previous: 0.0,
            candidate: 0.0,
            best: 0.0,
            fail_at,
            calls: 0,
        }
    }

    #[test]
    fn converges_and_records_every_iteration() {
        let mut t = toy(None);
        let s = ScvxSettings {
            max_iterations: 50,
            virtual_tolerance: 1e-3,
            step_tolerance: 1e-3,
            flat_tolerance: 1e-4,
        };
        let out = run(&mut t, &s);
        assert_eq!(out.status, ScvxStatus::Converged);
        // Steps 0.5, 0.25, …: the first ≤ 1e-3 is 2^-10, the 10th.
        assert_eq!(out.records.len(), 10);
        assert_eq!(out.records[0].iteration, 1);
    }

    /// A million iterations at a tolerance no step can meet: the toy reaches its fixed point
    /// to the last bit in about 55 steps, then nothing changes; the loop stops there, not a
    /// million iterations later.
    #[test]
    fn stagnation_stops_the_loop_with_the_best_iterate() {
        let mut t = toy(None);
        let s = ScvxSettings {
            max_iterations: 1_000_000,
            virtual_tolerance: -1.0,
            step_tolerance: -1.0,
            flat_tolerance: -1.0,
        };
        let out = run(&mut t, &s);
        let ScvxStatus::Failed(why) = &out.status else {
            panic!("{:?}", out.status);
        };
        assert!(why.starts_with("stalled"), "{why}");
        assert_eq!(out.status.contract_word(), "failed");
        assert!(out.records.len() < 2000, "{}", out.records.len());
        // x halves its distance to 1 every step: 1 − 2^−k rounds to 1 at k = 53.
        assert!((t.x - 1.0).abs() < 1e-15, "{}", t.x);
    }

    #[test]
    fn max_iterations_keeps_best() {
        let mut t = toy(None);
        let s = ScvxSettings {
            max_iterations: 3,
            virtual_tolerance: 0.0,
            step_tolerance: 0.0,
            flat_tolerance: 0.0,
        };
        let out = run(&mut t, &s);
        assert_eq!(out.status, ScvxStatus::MaxIterations);
        assert_eq!(out.status.contract_word(), "max_iterations");
        assert!((t.x - 0.875).abs() < 1e-12);
    }

    /// A problem whose model over-promises (it predicts merit 0 for every step). `wrong_way`:
    /// the first step goes away from the solution, so no fraction of it helps; otherwise the
    /// step goes 4× too far at the base trust weight, so a quarter of it lands on the solution.
    struct Overshoot {
        x: f64,
        previous: f64,
        candidate: f64,
        scale: f64,
        discretized: usize,
        wrong_way: bool,
    }

    impl Overshoot {
        fn new(wrong_way: bool) -> Self {
            Overshoot {
                x: 0.0,
                previous: 0.0,
                candidate: 0.0,
                scale: 1.0,
                discretized: 0,
                wrong_way,
            }
        }
    }

    impl Subproblem for Overshoot {
        fn discretize(&mut self) -> Result<(), String> {
            self.discretized += 1;
            Ok(())
        }
        fn refill(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn solve(&mut self) -> Result<StepInfo, String> {
            self.candidate = if self.wrong_way {
                self.wrong_way = false;
                self.x - 1.0
            } else {
                self.x + (1.0 - self.x) * 4.0 / self.scale.max(1.0)
            };
            let step = (self.candidate - self.x).abs();
            Ok(StepInfo {
                step,
                virtual_control: 0.0,
                predicted: 0.0,
                ..StepInfo::default()
            })
        }
        fn reference_merit(&mut self) -> Result<f64, String> {
            Ok((1.0 - self.x).abs())
        }
        fn accept(&mut self) -> Result<f64, String> {
            self.previous = self.x;
            self.x = self.candidate;
            Ok((1.0 - self.x).abs())
        }
        fn shorten(&mut self, alpha: f64) -> Result<f64, String> {
            self.x = self.previous + alpha * (self.candidate - self.previous);
            Ok((1.0 - self.x).abs())
        }
        fn merit_parts(&self) -> (f64, f64) {
            // The merit is all defect: the objective never looks flat by accident.
            (0.0, (1.0 - self.x).abs())
        }
        fn reject(&mut self) {
            self.x = self.previous;
        }
        fn set_trust_scale(&mut self, scale: f64) {
            self.scale = scale;
        }
        fn keep_best(&mut self) {}
        fn restore_best(&mut self) {}
    }

    #[test]
    fn line_search_shortens_an_overshooting_step() {
        let mut p = Overshoot::new(false);
        let out = run(&mut p, &ScvxSettings::default());
        assert_eq!(out.status, ScvxStatus::Converged);
        // x → 4 (merit 3) and x → 2 (merit 1, no decrease) fail the sufficient decrease;
        // a quarter of the step lands on 1.
        assert_eq!(out.records[0].step_length, 0.25);
        assert!(!out.records[0].rejected);
        assert_eq!(out.records[0].trust_scale, 1.0);
        assert!((out.records[0].step - 1.0).abs() < 1e-12);
        assert!((p.x - 1.0).abs() < 1e-12);
    }

    #[test]
    fn ratio_test_rejects_and_stiffens() {
        let mut p = Overshoot::new(true);
        let out = run(&mut p, &ScvxSettings::default());
        assert_eq!(out.status, ScvxStatus::Converged);
        // Step 1 goes the wrong way at every length: rejected; step 2 at scale 4 lands on 1.
        assert!(out.records[0].rejected);
        assert_eq!(out.records[1].trust_scale, 4.0);
        assert!(!out.records[1].rejected);
        assert_eq!(out.records[1].step_length, 1.0);
        assert!((p.x - 1.0).abs() < 1e-12);
        // The rejected step reused the discretization.
        assert_eq!(p.discretized, out.records.len() - 1);
    }

    /// Steps of constant size along a direction the objective does not see: converged by the
    /// flat objective at the base trust weight, never by the step.
    struct Drift {
        x: f64,
        previous: f64,
        scale: f64,
        defect: f64,
    }

    impl Subproblem for Drift {
        fn discretize(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn refill(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn solve(&mut self) -> Result<StepInfo, String> {
            Ok(StepInfo {
                step: 1.0,
                predicted: 2.0,
                ..StepInfo::default()
            })
        }
        fn reference_merit(&mut self) -> Result<f64, String> {
            Ok(2.0 + self.defect)
        }
        fn accept(&mut self) -> Result<f64, String> {
            self.previous = self.x;
            self.x += 1.0;
            Ok(2.0 + self.defect)
        }
        fn shorten(&mut self, alpha: f64) -> Result<f64, String> {
            self.x = self.previous + alpha;
            Ok(2.0 + self.defect)
        }
        fn merit_parts(&self) -> (f64, f64) {
            (2.0, self.defect)
        }
        fn reject(&mut self) {
            self.x = self.previous;
        }
        fn set_trust_scale(&mut self, scale: f64) {
            self.scale = scale;
        }
        fn keep_best(&mut self) {}
        fn restore_best(&mut self) {}
    }

    #[test]
    fn a_flat_objective_converges_only_when_feasible() {
        let mut p = Drift {
            x: 0.0,
            previous: 0.0,
            scale: 1.0,
            defect: 0.0,
        };
        let out = run(&mut p, &ScvxSettings::default());
        assert_eq!(out.status, ScvxStatus::Converged);
        assert_eq!(out.records.len(), 1);
        // Not dynamically feasible: the flat objective is no reason to stop.
        let mut p = Drift {
            x: 0.0,
            previous: 0.0,
            scale: 1.0,
            defect: 1e-2,
        };
        // Nor is it progress: the merit stays flat, so after the stagnation window the loop
        // stops (it ran to the iteration limit before).
        let out = run(&mut p, &ScvxSettings::default());
        assert!(
            matches!(&out.status, ScvxStatus::Failed(why) if why.starts_with("stalled")),
            "{:?}",
            out.status
        );
        assert_eq!(out.records.len(), 1 + STALL_WINDOW);
    }

    /// Below trust scale 4 the step jumps to x = 100, where the dynamics diverge
    /// (`propagation`: the merit is +∞ there and at every fraction of the step;
    /// otherwise the merit is better there, but the sensitivities cannot be integrated);
    /// at scale 4, or from 1, it lands on 1.
    struct Diverging {
        x: f64,
        previous: f64,
        candidate: f64,
        scale: f64,
        in_propagation: bool,
    }

    impl Diverging {
        fn merit(&self) -> f64 {
            if self.x > 5.0 {
                // The model even promises an improvement there.
                if self.in_propagation {
                    f64::INFINITY
                } else {
                    0.0
                }
            } else {
                (1.0 - self.x).abs() * 1e-3
            }
        }
    }

    impl Subproblem for Diverging {
        fn discretize(&mut self) -> Result<(), String> {
            if self.x > 5.0 {
                return Err("discretization diverged".into());
            }
            Ok(())
        }
        fn refill(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn solve(&mut self) -> Result<StepInfo, String> {
            self.candidate = if self.scale < 4.0 && self.x != 1.0 {
                100.0
            } else {
                1.0
            };
            Ok(StepInfo {
                step: (self.candidate - self.x).abs(),
                ..StepInfo::default()
            })
        }
        fn reference_merit(&mut self) -> Result<f64, String> {
            Ok(self.merit())
        }
        fn accept(&mut self) -> Result<f64, String> {
            self.previous = self.x;
            self.x = self.candidate;
            Ok(self.merit())
        }
        fn shorten(&mut self, alpha: f64) -> Result<f64, String> {
            self.x = self.previous + alpha * (self.candidate - self.previous);
            Ok(self.merit())
        }
        fn merit_parts(&self) -> (f64, f64) {
            (self.merit(), 0.0)
        }
        fn reject(&mut self) {
            self.x = self.previous;
        }
        fn set_trust_scale(&mut self, scale: f64) {
            self.scale = scale;
        }
        fn keep_best(&mut self) {}
        fn restore_best(&mut self) {}
    }

    #[test]
    fn a_step_that_diverges_is_rejected_not_fatal() {
        for in_propagation in [true, false] {
            let mut p = Diverging {
                x: 0.0,
                previous: 0.0,
                candidate: 0.0,
                scale: 1.0,
                in_propagation,
            };
            let out = run(&mut p, &ScvxSettings::default());
            assert_eq!(out.status, ScvxStatus::Converged, "{in_propagation}");
            assert!(out.records[0].rejected, "{in_propagation}");
            assert_eq!(out.records[1].trust_scale, 4.0);
            assert!(!out.records[1].rejected);
            assert_eq!(p.x, 1.0);
        }
    }

    /// Four wrong-way steps (each rejected) stiffen the trust weight to 256; there the step
    /// moves along a direction the objective does not see (flat, dynamically feasible). The
    /// flat stop does not trust a step held back by a stiff trust region: it probes at the
    /// base weight. `probe_good`: the probe lands on the minimum (the run goes on from there
    /// and converges by the step); otherwise the probe makes the merit worse and the flat
    /// reference is the answer.
    struct Valley {
        x: f64,
        previous: f64,
        candidate: f64,
        scale: f64,
        calls: usize,
        probe_good: bool,
    }

    impl Valley {
        fn merit_at(x: f64) -> f64 {
            1.0 + (1.0 - x).abs()
        }
    }

    impl Subproblem for Valley {
        fn discretize(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn refill(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn solve(&mut self) -> Result<StepInfo, String> {
            self.calls += 1;
            let wrong_way = self.x - 1.0;
            let (candidate, step) = match self.calls {
                1..=4 => (wrong_way, 1.0),
                5 => (self.x + 1e-8, 1.0),
                6 if self.probe_good => (1.0, 1.0),
                6 => (wrong_way, 1.0),
                _ => (self.x + 0.5 * (1.0 - self.x), (0.5 * (1.0 - self.x)).abs()),
            };
            self.candidate = candidate;
            Ok(StepInfo {
                step,
                // The model over-promises the wrong-way steps.
                predicted: if candidate < self.x {
                    1.0
                } else {
                    Valley::merit_at(candidate)
                },
                ..StepInfo::default()
            })
        }
        fn reference_merit(&mut self) -> Result<f64, String> {
            Ok(Valley::merit_at(self.x))
        }
        fn accept(&mut self) -> Result<f64, String> {
            self.previous = self.x;
            self.x = self.candidate;
            Ok(Valley::merit_at(self.x))
        }
        fn shorten(&mut self, alpha: f64) -> Result<f64, String> {
            self.x = self.previous + alpha * (self.candidate - self.previous);
            Ok(Valley::merit_at(self.x))
        }
        fn merit_parts(&self) -> (f64, f64) {
            (Valley::merit_at(self.x), 0.0)
        }
        fn reject(&mut self) {
            self.x = self.previous;
        }
        fn set_trust_scale(&mut self, scale: f64) {
            self.scale = scale;
        }
        fn keep_best(&mut self) {}
        fn restore_best(&mut self) {}
    }

    #[test]
    fn a_flat_objective_under_a_stiff_trust_region_is_probed_at_the_base_weight() {
        for probe_good in [false, true] {
            let mut p = Valley {
                x: 0.0,
                previous: 0.0,
                candidate: 0.0,
                scale: 1.0,
                calls: 0,
                probe_good,
            };
            let out = run(&mut p, &ScvxSettings::default());
            assert_eq!(out.status, ScvxStatus::Converged, "{probe_good}");
            assert!(out.records[..4].iter().all(|r| r.rejected));
            // The flat step at trust scale 256, then the probe at the base weight.
            assert_eq!(out.records[4].trust_scale, 256.0);
            assert!(!out.records[4].rejected);
            assert_eq!(out.records[5].trust_scale, 1.0);
            if probe_good {
                // The probe found the minimum; the run went on and stopped by the step.
                assert!(!out.records[5].rejected);
                assert_eq!(p.x, 1.0);
                assert_eq!(out.records.len(), 7);
            } else {
                // Nothing better at the base weight either: the flat reference is the answer.
                assert!(out.records[5].rejected);
                assert_eq!(out.records.len(), 6);
                assert!((p.x - 1e-8).abs() < 1e-20, "{}", p.x);
            }
        }
    }

    #[test]
    fn failure_restores_best() {
        let mut t = toy(Some(3));
        let out = run(&mut t, &ScvxSettings::default());
        assert!(matches!(out.status, ScvxStatus::Failed(_)));
        assert_eq!(out.records.len(), 2);
        assert!((t.x - 0.75).abs() < 1e-12);
    }
}
