//! The lossless solve's engine, generic over the mission: one fixed-structure cone program per
//! node count, refilled (values only) and re-solved with `Solver::update`; the one retry after
//! a numerical failure; and what one tf can establish — the inner approximation of the thrust
//! bounds (a restriction), the outer one (a relaxation, whose checked certificate proves the
//! user's problem infeasible), the inner one again on the outer solution's mass profile — and
//! the re-centring of the inner tangent at the chosen tf.
//!
//! What depends on the mission (the node count of a tf, the program's structure and values, the
//! variables' scaling) comes through [`Fill`]. The program itself is written by [`rows`], the
//! lowering's emission engine, from what a [`rows::LosslessMission`] hands over: row templates
//! as data and, per fill, the parameters and the constraints' affine and conic forms
//! ([`linear`]). The compiler implements that seam by evaluating its IR (`compiler::lossless::lower`); an
//! emitted solver crate is meant to implement it with generated code, so that both run this
//! same engine (ARCHITECTURE.md, "Emitted solvers"). [`MissionFill`] is that [`Fill`] for any
//! mission; [`drive`] is the whole solve over it (tf search, lexicographic stages, the
//! inversion `m = e^z`, `T = u·m`). [`band`] holds the mass band and the thrust bounds'
//! arithmetic, [`step`] the time grid and the discretized dynamics.

pub mod band;
pub mod drive;
pub mod linear;
pub mod rows;
pub mod step;

use std::time::Instant;

use crate::{check_farkas, ConeProgram, Settings, Solver, Status};

/// The settings of the one retry after a numerical failure (see [`Engine::run`]): measured on
/// Fig. 7 with a 300 kg fuel budget, where tf 53–66 s failed numerically with the defaults
/// (static regularization 1e-8, step fraction 0.99) and are decided with these.
pub const RETRY_REGULARIZATION: f64 = 1e-7;
pub const RETRY_STEP_FRACTION: f64 = 0.9;

/// The settings of the retry after a numerical failure or an unproven certificate: a stronger
/// static regularization and shorter steps ([`RETRY_REGULARIZATION`], [`RETRY_STEP_FRACTION`]).
fn robust_settings(settings: &Settings) -> Settings {
    Settings {
        static_regularization_constant: settings
            .static_regularization_constant
            .max(RETRY_REGULARIZATION),
        max_step_fraction: settings.max_step_fraction.min(RETRY_STEP_FRACTION),
        ..settings.clone()
    }
}

/// A certificate proves infeasibility for every scaled trajectory with all variables within
/// ±`PROOF_BOX` (‖x‖₂ ≤ PROOF_BOX·√n): the lowering scales positions by ‖r0‖, velocities by ‖v0‖,
/// σ and u by ρ2/m_wet and z − ln m_wet by 10, so this box holds every trajectory with a
/// physical meaning.
pub const PROOF_BOX: f64 = 1e3;

/// Re-centring stops when no node's `z = ln m` moves by more than this (the tangent's error at
/// the solution is then below `RECENTRE_SHIFT²/2` = 5e-9 of ρ2 e^{−z}, under the solver's
/// feasibility tolerance), when the objective stops improving (by more than 1e-7 of itself:
/// the solver's accuracy), or after [`RECENTRE_LIMIT`] solves.
pub const RECENTRE_SHIFT: f64 = 1e-4;
pub const RECENTRE_LIMIT: u32 = 30;

/// Which approximation of the nonconvex thrust bounds `ρ1 e^{−z} ≤ σ ≤ ρ2 e^{−z}` a fill
/// writes (values only: both have the same structure).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Approximation<'a> {
    /// A restriction of the user's problem, so that a solution is a trajectory of it: the
    /// upper bound is the tangent of `ρ2 e^{−z}` at `centre[k]` (below the function: A&P 2007
    /// Eq. 36), by default at the bottom of the mass band.
    Inner { centre: Option<&'a [f64]> },
    /// A relaxation of the user's problem, so that its infeasibility certificate proves the
    /// user's problem infeasible: the upper bound is the secant of `ρ2 e^{−z}` over the mass
    /// band (above the convex function on it).
    Outer,
}

/// What one fill is for, besides the mission's inputs (which the [`Fill`] holds).
#[derive(Debug, Clone, Copy)]
pub struct Request<'a> {
    pub tf: f64,
    /// Lexicographic stage being solved (0-based).
    pub stage: usize,
    /// For every earlier stage: the bound its objective must keep.
    pub bounds: &'a [f64],
    /// Leave out the final lower mass bounds while a minimum-fuel stage searches tf.
    pub relax_final_mass: bool,
    pub approximation: Approximation<'a>,
}

/// The mission-specific part of a lossless solve.
pub trait Fill {
    /// The fixed part of the program for one node count.
    type Structure;
    /// One fill's values (the program and what is needed to undo the scaling).
    type Filled;
    /// What a [`Run`] keeps of its fill (the compiler: the lowering's parameters).
    type Extra;
    type Error;

    /// The node count of a solve at `tf`.
    fn nodes(&self, tf: f64) -> usize;
    /// The node count a structure was built for.
    fn structure_nodes(s: &Self::Structure) -> usize;
    /// The structure for `nodes` nodes and its first fill.
    fn build(
        &self,
        nodes: usize,
        r: &Request,
    ) -> Result<(Self::Structure, Self::Filled), Self::Error>;
    /// Refills `out` (of structure `s`) in place: values only.
    fn refill(
        &self,
        s: &Self::Structure,
        r: &Request,
        out: &mut Self::Filled,
    ) -> Result<(), Self::Error>;
    fn program(f: &Self::Filled) -> &ConeProgram;
    fn extra(f: &Self::Filled) -> Self::Extra;
    /// The physical value of every variable from a solver iterate.
    fn unscale(f: &Self::Filled, x: &[f64]) -> Vec<f64>;
    /// `z_k = ln m_k` at every node of a physical solution (where the inner tangent goes).
    fn mass_profile(&self, x: &[f64], nodes: usize) -> Vec<f64>;
    /// The solver could not be set up or updated.
    fn solver_error(&self, what: String) -> Self::Error;
}

/// [`Fill`] over the seam: any [`rows::LosslessMission`] lowered by [`rows`] on its time grid,
/// the fill that the compiler's in-process solve (`compiler::lossless::lower::IrMission`), the tests'
/// hand-written missions and emitted solver crates share. The node count of a tf comes from
/// `grid` ([`step::node_count`]); the structure is [`rows::Structure`] (built once per node
/// count), each fill [`rows::fill_into`] (values only). Errors are [`rows::LowerError`]s (the
/// caller maps them to its own diagnostics: a [`rows::LowerError::Constraint`] names the
/// constraint, a [`rows::LowerError::Solver`] is Clarabel refusing the program).
#[derive(Debug, Clone)]
pub struct MissionFill<M> {
    pub mission: M,
    pub grid: step::Grid,
    pub options: rows::Options,
}

impl<M: rows::LosslessMission> MissionFill<M> {
    pub fn new(mission: M, grid: step::Grid, options: rows::Options) -> MissionFill<M> {
        MissionFill {
            mission,
            grid,
            options,
        }
    }
}

impl<M: rows::LosslessMission> Fill for MissionFill<M> {
    type Structure = rows::Structure;
    type Filled = rows::Filled;
    /// The lossless parameters (g, α, ρ1, ρ2, m_wet) of the fill's inputs.
    type Extra = band::Params;
    type Error = rows::LowerError;

    fn nodes(&self, tf: f64) -> usize {
        step::node_count(self.grid, tf)
    }

    fn structure_nodes(s: &rows::Structure) -> usize {
        s.nodes
    }

    fn build(
        &self,
        nodes: usize,
        r: &Request,
    ) -> Result<(rows::Structure, rows::Filled), rows::LowerError> {
        rows::Structure::build_filled(&self.mission, nodes, self.options, r)
    }

    fn refill(
        &self,
        s: &rows::Structure,
        r: &Request,
        out: &mut rows::Filled,
    ) -> Result<(), rows::LowerError> {
        rows::fill_into(s, &self.mission, r, out)
    }

    fn program(f: &rows::Filled) -> &ConeProgram {
        &f.program
    }

    fn extra(f: &rows::Filled) -> band::Params {
        f.params
    }

    fn unscale(f: &rows::Filled, x: &[f64]) -> Vec<f64> {
        f.unscale(x)
    }

    fn mass_profile(&self, x: &[f64], nodes: usize) -> Vec<f64> {
        (0..nodes)
            .map(|k| x.get(k * rows::PER_NODE + 6).copied().unwrap_or(f64::NAN))
            .collect()
    }

    fn solver_error(&self, what: String) -> rows::LowerError {
        rows::LowerError::Solver(what)
    }
}

/// What one solve at one tf established.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// A solution of the inner approximation (a restriction): a trajectory of the user's
    /// problem.
    Solved,
    /// The outer approximation (a relaxation) is infeasible, its certificate checked
    /// ([`check_farkas`]): so is the user's problem at this tf.
    Infeasible,
    /// The inner approximation has no solution and the outer one does (or its certificate does
    /// not hold up): the user's problem may or may not be feasible at this tf.
    Inconclusive,
    /// The solver failed.
    Failed,
}

/// One solve at one tf.
#[derive(Debug, Clone)]
pub struct Run<F> {
    pub status: Status,
    pub verdict: Verdict,
    /// Physical (unscaled) variables.
    pub x: Vec<f64>,
    /// The solver's dual iterate (a certificate when infeasible).
    pub z: Vec<f64>,
    pub iterations: u32,
    /// What the fill keeps ([`Fill::extra`]).
    pub extra: F,
    /// The program as solved, kept for certificates when there is no solution.
    pub program: Option<ConeProgram>,
}

impl<F> Run<F> {
    pub fn with(mut self, verdict: Verdict) -> Run<F> {
        self.verdict = verdict;
        self
    }
}

/// How the re-centring of the upper thrust bound's tangent went at the solution's tf.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Recentring {
    /// Solves spent re-centring.
    pub solves: u32,
    /// The largest move of `z = ln m` at any node in the last re-centring solve.
    pub shift: f64,
    /// The shift fell below [`RECENTRE_SHIFT`].
    pub settled: bool,
}

/// How many node counts' structures (with their Clarabel solvers) an engine keeps by default
/// ([`Engine::keep_structures`]): a tf search on a `step` grid visits about ten node counts,
/// and re-solves at nearby inputs visit mostly the same ones, so after the first solves a
/// whole solve builds nothing and sets up no solver. A structure at N nodes holds the program
/// and Clarabel's KKT factors, ≈ 0.2 MB at N = 80 (the quickstart).
pub const KEPT_STRUCTURES: usize = 32;

/// Holds the structure and the Clarabel solver of the node counts solved last
/// ([`KEPT_STRUCTURES`] by default), most recently used first.
///
/// A solve ([`Engine::begin_solve`], which `drive::solve_in` calls) answers as one on a new
/// engine would, bit for bit, whatever the engine solved before: the first time a solve uses a
/// kept structure, its solver is re-equilibrated on the new program (`Solver::reequilibrate`,
/// the state `Solver::new` makes); later uses within the same solve (a re-centred tangent, the
/// other approximation, another stage) update its data under that equilibration, as they
/// would on a new engine. So an emitted crate's kept engine gives `descent solve`'s fresh
/// engine's answers (docs/emit.md, "Allocations").
pub struct Engine<F: Fill> {
    pub fill: F,
    pub settings: Settings,
    /// Most recently used first: the structure, its solver and program, and the solve
    /// (`Engine::solve_count`) that last equilibrated the solver.
    cache: Vec<(F::Structure, Solver, F::Filled, u32)>,
    /// At most this many entries in `cache` (≥ 1).
    keep: usize,
    /// Solves begun ([`Engine::begin_solve`]).
    solve_count: u32,
    /// Seconds spent building structures and their first fills (`compile` may start with the
    /// caller's own).
    pub compile: f64,
    /// Seconds in the solver and in the refills of kept structures before its solves.
    pub solve: f64,
    pub iterations: u32,
    pub solves: u32,
    pub rebuilds: u32,
    /// Solves repeated after a numerical failure.
    pub retries: u32,
}

impl<F: Fill> Engine<F> {
    pub fn new(fill: F, settings: Settings, compile: f64) -> Engine<F> {
        Engine {
            fill,
            settings,
            cache: Vec::with_capacity(KEPT_STRUCTURES + 1),
            keep: KEPT_STRUCTURES,
            solve_count: 0,
            compile,
            solve: 0.0,
            iterations: 0,
            solves: 0,
            rebuilds: 0,
            retries: 0,
        }
    }

    /// Keeps the structures (and Clarabel solvers) of the `n` node counts solved last (at
    /// least one), dropping the least recently used beyond that. A structure kept is refilled
    /// in place (values only), so a re-solve at a kept node count allocates nothing for its
    /// program. How many are kept decides which node counts a solve rebuilds, and so, within a
    /// solve that visits more node counts than are kept, which refills keep an earlier fill's
    /// equilibration: keep the same number where two engines must agree bit for bit.
    pub fn keep_structures(&mut self, n: usize) {
        self.keep = n.max(1);
        self.cache.truncate(self.keep);
        // One spare slot: a build inserts before the least recently used entry is dropped.
        self.cache
            .reserve_exact((self.keep + 1).saturating_sub(self.cache.len()));
    }

    /// How many node counts' structures are kept now.
    pub fn kept_structures(&self) -> usize {
        self.cache.len()
    }

    /// Drops the cached structures and solvers: the next solve builds them anew (after the
    /// fill's options or the solver's settings changed).
    pub fn clear(&mut self) {
        self.cache.clear();
    }

    /// Starts a solve: each kept structure's solver is re-equilibrated the first time the solve
    /// uses it, as a new engine's would be set up (see [`Engine`]).
    pub fn begin_solve(&mut self) {
        self.solve_count = self.solve_count.wrapping_add(1);
    }

    /// One solve: refilled when a structure of the node count is kept, else built anew.
    pub fn run(&mut self, r: &Request) -> Result<Run<F::Extra>, F::Error> {
        self.run_as(r, false)
    }

    /// [`Engine::run`], or with `robust` one solve under [`robust_settings`] only.
    fn run_as(&mut self, r: &Request, robust: bool) -> Result<Run<F::Extra>, F::Error> {
        let nodes = self.fill.nodes(r.tf);
        // Compile time is ours: building a structure and its first fill (text → program).
        // A refill of a kept structure (a re-centred tangent, another stage, a tf whose node
        // count was solved before) writes the values of a later solve into a program that
        // exists, as Clarabel's data update does, and counts as solve time with it and with
        // Clarabel's setup (docs/performance.md, "Compile over N").
        let t0 = Instant::now();
        let kept = self
            .cache
            .iter()
            .position(|(s, ..)| F::structure_nodes(s) == nodes);
        if let Some(i) = kept {
            // Most recently used first (in place: no allocation).
            self.cache[..=i].rotate_right(1);
        }
        let this_solve = self.solve_count;
        match self.cache.first_mut().filter(|_| kept.is_some()) {
            Some((s, solver, filled, equilibrated)) => {
                self.fill.refill(s, r, filled)?;
                // The first use in this solve re-equilibrates (the state a new solver on this
                // program is in: what a new engine builds here); a later one updates the data
                // under this solve's equilibration, as a new engine's refill would.
                let handed = if *equilibrated == this_solve {
                    solver.update(F::program(filled))
                } else {
                    *equilibrated = this_solve;
                    solver.reequilibrate(F::program(filled))
                };
                handed.map_err(|e| self.fill.solver_error(e.to_string()))?;
                self.solve += t0.elapsed().as_secs_f64();
            }
            _ => {
                let (s, filled) = self.fill.build(nodes, r)?;
                let t1 = Instant::now();
                self.compile += (t1 - t0).as_secs_f64();
                let solver = Solver::new(F::program(&filled), &self.settings)
                    .map_err(|e| self.fill.solver_error(e.to_string()))?;
                self.solve += t1.elapsed().as_secs_f64();
                self.cache.insert(0, (s, solver, filled, this_solve));
                self.cache.truncate(self.keep);
                self.rebuilds += 1;
            }
        }
        let Some((_, solver, filled, _)) = self.cache.first_mut() else {
            return Err(self.fill.solver_error("no solver".into()));
        };
        let t0 = Instant::now();
        let mut sol = if robust
            && solver
                .update_settings(&robust_settings(&self.settings))
                .is_ok()
        {
            let sol = solver.solve();
            self.retries += 1;
            let _ = solver.update_settings(&self.settings);
            sol
        } else {
            solver.solve()
        };
        self.iterations += sol.iterations;
        self.solves += 1;
        // Near the edge of feasibility Clarabel can lose its way (numerical error, insufficient
        // progress) on a program whose status it decides with a stronger static regularization
        // and shorter steps; retried once, then the settings are restored.
        if !robust
            && matches!(
                sol.status,
                Status::NumericalError | Status::InsufficientProgress
            )
            && solver
                .update_settings(&robust_settings(&self.settings))
                .is_ok()
        {
            sol = solver.solve();
            self.iterations += sol.iterations;
            self.solves += 1;
            self.retries += 1;
            let _ = solver.update_settings(&self.settings);
        }
        self.solve += t0.elapsed().as_secs_f64();
        let program = (!sol.status.has_solution()).then(|| F::program(filled).clone());
        let verdict = if sol.status.has_solution() {
            Verdict::Solved
        } else {
            Verdict::Failed
        };
        Ok(Run {
            status: sol.status,
            verdict,
            x: F::unscale(filled, &sol.x),
            z: sol.z,
            iterations: sol.iterations,
            extra: F::extra(filled),
            program,
        })
    }

    /// Everything one tf can establish: the inner approximation (the thrust bounds' tangent at
    /// the bottom of the mass band); if it is infeasible, the outer approximation, whose
    /// checked certificate proves the user's problem infeasible, or whose solution's mass
    /// profile is a better place for the tangent, solved once more.
    pub fn evaluate(
        &mut self,
        tf: f64,
        stage: usize,
        bounds: &[f64],
        relax_final_mass: bool,
    ) -> Result<Run<F::Extra>, F::Error> {
        let request = |approximation| Request {
            tf,
            stage,
            bounds,
            relax_final_mass,
            approximation,
        };
        let first = self.run(&request(Approximation::Inner { centre: None }))?;
        if first.status.has_solution() {
            return Ok(first);
        }
        // A solver limit (the user's `max_iter`, `time_limit`) or an unbounded program is the
        // answer at this tf; an infeasible restriction, or one the solver lost its way on near
        // the edge of feasibility, is worth the outer approximation.
        if matches!(first.status, Status::MaxIterations | Status::MaxTime)
            || first.status.is_unbounded()
        {
            return Ok(first.with(Verdict::Failed));
        }
        let outer = self.run(&request(Approximation::Outer))?;
        let proven = |run: &Run<F::Extra>| {
            run.status.is_infeasible()
                && run.program.as_ref().is_some_and(|p| {
                    check_farkas(p, &run.z)
                        .is_some_and(|c| c.radius >= PROOF_BOX * (p.n as f64).sqrt())
                })
        };
        if outer.status.is_infeasible() {
            if proven(&outer) {
                return Ok(outer.with(Verdict::Infeasible));
            }
            // A certificate that does not pass the check (often Clarabel's
            // `AlmostPrimalInfeasible`, at reduced accuracy) proves nothing; the retry's
            // settings, which decide the numerical failures above, get one more try at a
            // certificate that does. Only a checked one changes the verdict.
            let again = self.run_as(&request(Approximation::Outer), true)?;
            if proven(&again) {
                return Ok(again.with(Verdict::Infeasible));
            }
            return Ok(outer.with(Verdict::Inconclusive));
        }
        if !outer.status.has_solution() {
            let verdict = if first.status.is_infeasible() {
                Verdict::Inconclusive
            } else {
                Verdict::Failed
            };
            return Ok(first.with(verdict));
        }
        let centre = self.fill.mass_profile(&outer.x, self.fill.nodes(tf));
        let again = self.run(&request(Approximation::Inner {
            centre: Some(&centre),
        }))?;
        if again.status.has_solution() {
            Ok(again)
        } else {
            // Keep the relaxed solution: what is known (and a start for other methods).
            Ok(outer.with(Verdict::Inconclusive))
        }
    }

    /// At the solution's tf: the outer approximation (the bound from the other side), then
    /// [`Engine::recentre`]. (Starting the re-centring from the outer solution's mass profile
    /// instead was measured on Fig. 7, the false-infeasible lander and `LongCoast`: the same
    /// fuel to 1e-4 kg for one more solve.) Returns the outer run too.
    #[allow(clippy::type_complexity)]
    pub fn refine(
        &mut self,
        tf: f64,
        stage: usize,
        bounds: &[f64],
        start: Run<F::Extra>,
        value: impl Fn(&Run<F::Extra>) -> Option<f64>,
    ) -> Result<(Run<F::Extra>, Recentring, Run<F::Extra>), F::Error> {
        self.refine_with(tf, stage, bounds, start, |_, r| value(r))
    }

    /// [`Engine::refine`] with an objective that reads the fill (the mission it holds).
    #[allow(clippy::type_complexity)]
    pub fn refine_with(
        &mut self,
        tf: f64,
        stage: usize,
        bounds: &[f64],
        start: Run<F::Extra>,
        value: impl Fn(&F, &Run<F::Extra>) -> Option<f64>,
    ) -> Result<(Run<F::Extra>, Recentring, Run<F::Extra>), F::Error> {
        let outer = self.run(&Request {
            tf,
            stage,
            bounds,
            relax_final_mass: false,
            approximation: Approximation::Outer,
        })?;
        let (run, info) = self.recentre(tf, stage, bounds, start, value)?;
        Ok((run, info, outer))
    }

    /// Re-centres the upper bound's tangent on the solved mass profile until it settles: each
    /// inner problem contains the previous solution (the tangent at `z*` is exact there), so
    /// the objective never gets worse, and at a settled profile the tangent is the bound itself
    /// wherever it is active (a convex-concave procedure; Lipp & Boyd 2016). Values only: the
    /// same structure, refilled. `value` reads the run's objective (with the fill, the mission it
    /// holds).
    pub fn recentre(
        &mut self,
        tf: f64,
        stage: usize,
        bounds: &[f64],
        start: Run<F::Extra>,
        value: impl Fn(&F, &Run<F::Extra>) -> Option<f64>,
    ) -> Result<(Run<F::Extra>, Recentring), F::Error> {
        let nodes = self.fill.nodes(tf);
        let mut best = start;
        let mut best_value = value(&self.fill, &best);
        let mut info = Recentring::default();
        while info.solves < RECENTRE_LIMIT {
            let centre = self.fill.mass_profile(&best.x, nodes);
            let next = self.run(&Request {
                tf,
                stage,
                bounds,
                relax_final_mass: false,
                approximation: Approximation::Inner {
                    centre: Some(&centre),
                },
            })?;
            info.solves += 1;
            if !next.status.has_solution() {
                break;
            }
            let v = value(&self.fill, &next);

            // Monotone up to the solver's tolerance; a worse value ends the procedure.
            let worse = match (v, best_value) {
                (Some(v), Some(b)) => v > b + 1e-7 * b.abs().max(1.0),
                (None, _) => true,
                _ => false,
            };
            if worse {
                break;
            }
            info.shift = self
                .fill
                .mass_profile(&next.x, nodes)
                .iter()
                .zip(&centre)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            best = next;
            best_value = v;
            if info.shift <= RECENTRE_SHIFT {
                info.settled = true;
                break;
            }
        }
        Ok((best, info))
    }
}
