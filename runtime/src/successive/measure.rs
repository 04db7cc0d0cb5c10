//! What an SCvx iteration allocates, measured call by call: the loop ([`crate::scvx::run`])
//! drives a wrapper of the subproblem that counts every call's heap allocations and runs a
//! bare Clarabel solve of each subproblem first (the floor: what Clarabel's own solve
//! allocates; the subproblem's solve then solves the same data again from scratch, so the
//! loop ends where an unmeasured one does). The counter is the caller's (a global allocator
//! belongs to a binary): runtime/tests/successive_alloc.rs and an emitted successive crate's
//! `tests/alloc.rs` pass theirs. Any monotone meter will do: an emitted crate's
//! `benches/resolve.rs` passes a clock in nanoseconds, and reads the calls' time against the
//! bare solves'.
//!
//! An iteration of a kept subproblem allocates its floor and nothing else, but for one named
//! exception: a discretization or propagation long enough to spread over threads spawns
//! them ([`crate::foh::Discretizer::threaded_calls`]), at most [`threaded_call_allocations`]
//! each.

use clarabel::solver::IPSolver;

use crate::dynamics::Dynamics;
use crate::scvx::{self, ScvxOutcome, ScvxSettings, StepInfo};

use super::Subproblem;

/// What [`run`]'s loop may allocate outside the subproblem's calls: its iteration records
/// and the stall window's history, each allocated once per run.
pub const LOOP_ALLOCATIONS: u64 = 2;

/// One iteration's calls: from a refill to the next (the first entry of
/// [`Allocations::iterations`] holds what the loop calls before its first refill).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Iteration {
    /// Allocations of the subproblem's calls.
    pub allocations: u64,
    /// Allocations of the bare Clarabel solves of its subproblems (not in `allocations`).
    pub floor: u64,
    /// Its discretizations and propagations that ran on threads.
    pub threaded: usize,
}

/// A measured run (see [`run`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Allocations {
    pub iterations: Vec<Iteration>,
    /// The loop's own allocations, outside the subproblem's calls and the floor.
    pub outside: u64,
}

impl Allocations {
    /// `Ok` when every iteration allocated at most its floor plus `threaded_call` per
    /// threaded call, and the loop at most [`LOOP_ALLOCATIONS`]; else what went over.
    pub fn check(&self, threaded_call: u64) -> Result<(), String> {
        let over: Vec<(usize, Iteration)> = self
            .iterations
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, it)| it.allocations > it.floor + it.threaded as u64 * threaded_call)
            .collect();
        if !over.is_empty() {
            return Err(format!(
                "iterations allocating beyond Clarabel's solve and the threads' spawns \
                 ({threaded_call} per threaded call): {over:?}"
            ));
        }
        if self.outside > LOOP_ALLOCATIONS {
            return Err(format!(
                "the loop allocated {} times outside the subproblem's calls (at most {})",
                self.outside, LOOP_ALLOCATIONS
            ));
        }
        Ok(())
    }

    /// The numbers, for a test's output.
    pub fn summary(&self) -> String {
        let solved = self.iterations.get(1..).unwrap_or(&[]);
        let most = |f: fn(&Iteration) -> u64| solved.iter().map(f).max().unwrap_or(0);
        let least = |f: fn(&Iteration) -> u64| solved.iter().map(f).min().unwrap_or(0);
        let threaded: usize = self.iterations.iter().map(|it| it.threaded).sum();
        format!(
            "{} iterations: the subproblem's calls {}–{} allocations per iteration, Clarabel's \
             own solve (the floor) {}–{}; {threaded} threaded calls; the loop outside the \
             calls {}",
            solved.len(),
            least(|it| it.allocations),
            most(|it| it.allocations),
            least(|it| it.floor),
            most(|it| it.floor),
            self.outside
        )
    }
}

/// The SCvx loop on `sp`, measured with `count` (this thread's allocations so far).
pub fn run<M: Dynamics, P: Dynamics>(
    sp: &mut Subproblem<M, P>,
    settings: &ScvxSettings,
    count: fn() -> u64,
) -> (ScvxOutcome, Allocations) {
    let mut measured = Measured {
        sp,
        count,
        // Allocated outside the count: a push within capacity allocates nothing.
        iterations: Vec::with_capacity(settings.max_iterations.saturating_add(2)),
    };
    measured.iterations.push(Iteration::default());
    let before = count();
    let outcome = scvx::run(&mut measured, settings);
    let total = count() - before;
    let calls: u64 = measured
        .iterations
        .iter()
        .map(|it| it.allocations + it.floor)
        .sum();
    let allocations = Allocations {
        outside: total.saturating_sub(calls),
        iterations: measured.iterations,
    };
    (outcome, allocations)
}

/// The most one threaded discretization or propagation of `sp`'s model allocates (its
/// threads' spawns), measured with `count` on a copy of its discretizer about its reference;
/// 0 when the discretizer runs without threads.
pub fn threaded_call_allocations<M: Dynamics + Clone, P: Dynamics>(
    sp: &Subproblem<M, P>,
    count: fn() -> u64,
) -> u64 {
    let mut disc = sp.disc.clone();
    let mut most = 0;
    for propagate in [false, true, false, true] {
        // A forgotten discretizer does not know how long a call takes: it spreads the next
        // one over its threads, if it has any.
        disc.forget();
        let before = count();
        let _ = if propagate {
            disc.propagate(&sp.x, &sp.u, sp.sigma, &sp.params)
                .map(|_| ())
        } else {
            disc.discretize(&sp.x, &sp.u, sp.sigma, &sp.params)
                .map(|_| ())
        };
        most = most.max(count() - before);
    }
    if disc.threaded_calls() == 0 {
        0
    } else {
        most
    }
}

struct Measured<'a, M, P> {
    sp: &'a mut Subproblem<M, P>,
    count: fn() -> u64,
    iterations: Vec<Iteration>,
}

impl<M: Dynamics, P: Dynamics> Measured<'_, M, P> {
    fn measure<T>(&mut self, f: impl FnOnce(&mut Subproblem<M, P>) -> T) -> T {
        let threaded = self.sp.disc.threaded_calls();
        let before = (self.count)();
        let out = f(self.sp);
        let n = (self.count)() - before;
        let threaded = self.sp.disc.threaded_calls() - threaded;
        if let Some(it) = self.iterations.last_mut() {
            it.allocations += n;
            it.threaded += threaded;
        }
        out
    }
}

impl<M: Dynamics, P: Dynamics> scvx::Subproblem for Measured<'_, M, P> {
    fn discretize(&mut self) -> Result<(), String> {
        self.measure(scvx::Subproblem::discretize)
    }

    fn refill(&mut self) -> Result<(), String> {
        self.iterations.push(Iteration::default());
        self.measure(scvx::Subproblem::refill)
    }

    fn solve(&mut self) -> Result<StepInfo, String> {
        if let Some(solver) = self.sp.solver_mut() {
            let before = (self.count)();
            solver.clarabel().solve();
            let floor = (self.count)() - before;
            if let Some(it) = self.iterations.last_mut() {
                it.floor += floor;
            }
        }
        self.measure(scvx::Subproblem::solve)
    }

    fn reference_merit(&mut self) -> Result<f64, String> {
        self.measure(scvx::Subproblem::reference_merit)
    }

    fn accept(&mut self) -> Result<f64, String> {
        self.measure(scvx::Subproblem::accept)
    }

    fn shorten(&mut self, alpha: f64) -> Result<f64, String> {
        self.measure(|sp| scvx::Subproblem::shorten(sp, alpha))
    }

    fn merit_parts(&self) -> (f64, f64) {
        scvx::Subproblem::merit_parts(&*self.sp)
    }

    fn reject(&mut self) {
        self.measure(scvx::Subproblem::reject)
    }

    fn set_trust_scale(&mut self, scale: f64) {
        self.measure(|sp| scvx::Subproblem::set_trust_scale(sp, scale))
    }

    fn keep_best(&mut self) {
        self.measure(scvx::Subproblem::keep_best)
    }

    fn restore_best(&mut self) {
        self.measure(scvx::Subproblem::restore_best)
    }
}
