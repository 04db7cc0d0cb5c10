//! The successive solve's driver at a fixed horizon, generic over the mission: what
//! `descent solve` runs under `convexify successive` and what an emitted solver crate runs, so
//! that both give the same answer at any inputs (ARCHITECTURE.md, "Emitted solvers").
//!
//! [`drive`] takes a [`Subproblem`] built about the initial reference and runs
//!
//! 1. for each lexicographic stage the SCvx loop ([`crate::scvx::run`]); stage j + 1 is the
//!    subproblem [`Subproblem::next_stage`] makes after stage j (its objective kept within
//!    [`DriveSettings::stage_tolerance`] of its final value), over fresh model dynamics, started
//!    where [`DriveSettings::stage_start`] says; a failed stage ends the solve;
//! 2. when the loop did not converge and the subproblem without virtual control is the
//!    mission's own problem ([`Subproblem::linearization_is_exact`], one stage), Clarabel's
//!    checked proof that it has no solution ([`Subproblem::infeasibility_proof`]).
//!
//! Contract: the result is plain data — the final subproblem (its reference is the solution,
//! physical units), every stage's loop ([`StageRun`]) and the proof, if any. Whether the
//! user's constraints and dynamics hold at the nodes is the caller's check (the compiler
//! evaluates its IR and propagates the model; `optimal` is claimed only after it), as are the
//! tf search around fixed-tf drives and the words of the diagnostics ([`StageRun::stop_note`]
//! gives the facts of a stop before convergence).

use crate::cone::ConeProgram;
use crate::dynamics::Dynamics;
use crate::scvx::{run, IterationRecord, ScvxSettings, ScvxStatus};
use crate::{Iterations, ReportStatus, Stage};

use super::Subproblem;

/// Where a later lexicographic stage starts its SCvx loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageStart {
    /// The initial reference (straight line, hover, `guess`), as stage 1 did.
    Initial,
    /// The previous stage's final reference.
    Previous,
}

/// The loop's settings of one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveSettings {
    /// Every stage's SCvx stopping rule.
    pub scvx: ScvxSettings,
    /// Relative tolerance by which a later lexicographic stage may give up an earlier optimum
    /// ([`crate::STAGE_TOLERANCE`], as the lossless stages).
    pub stage_tolerance: f64,
    /// Where stages 2, 3, … start.
    pub stage_start: StageStart,
}

/// One lexicographic stage of a successive solve: its own SCvx loop.
#[derive(Debug, Clone, PartialEq)]
pub struct StageRun {
    pub status: ScvxStatus,
    pub records: Vec<IterationRecord>,
    pub solver_iterations: u32,
    /// The stage's objective (physical units) when the stage ended.
    pub objective: f64,
    /// The bound the later stages keep on this objective (physical; `None` for the last).
    pub bound: Option<f64>,
}

impl StageRun {
    /// What a stop before convergence says (`None` when the stage converged): the status, the
    /// iterations, the stage (`stage` 0-based, of `stages`, named when there are several) and
    /// the last ‖ν‖₁ and step.
    pub fn stop_note(&self, stage: usize, stages: usize) -> Option<String> {
        if self.status == ScvxStatus::Converged {
            return None;
        }
        let of_stage = if stages > 1 {
            format!(" of stage {}", stage + 1)
        } else {
            String::new()
        };
        let last = self.records.last().map_or(String::new(), |r| {
            format!(
                "; last ‖ν‖₁ = {:.2e}, step = {:.2e}",
                r.virtual_control, r.step
            )
        });
        Some(format!(
            "successive convexification stopped before converging ({}) after {} iterations{of_stage}{last}",
            self.status,
            self.records.len(),
        ))
    }
}

/// A successive solve's status word: `optimal` when the loop converged (`inaccurate` when it
/// converged short of Clarabel's full accuracy or of the post-solve checks), else the loop's.
pub fn report_status(s: &ScvxStatus, inaccurate: bool) -> ReportStatus {
    match s {
        ScvxStatus::Converged if inaccurate => ReportStatus::Inaccurate,
        ScvxStatus::Converged => ReportStatus::Optimal,
        ScvxStatus::MaxIterations => ReportStatus::MaxIterations,
        ScvxStatus::Failed(_) => ReportStatus::Failed,
    }
}

/// A stage as reported: its loop's status word, objective, bound and iterations.
impl From<&StageRun> for Stage {
    fn from(st: &StageRun) -> Stage {
        Stage {
            status: report_status(&st.status, false),
            objective: st.objective,
            bound: st.bound,
            iterations: Iterations {
                solver: st.solver_iterations,
                outer: st.records.len() as u32,
            },
        }
    }
}

/// Failed is worse than stopping at the iteration limit, which is worse than converging.
pub fn status_rank(s: &ScvxStatus) -> u8 {
    match s {
        ScvxStatus::Converged => 0,
        ScvxStatus::MaxIterations => 1,
        ScvxStatus::Failed(_) => 2,
    }
}

/// The outcome of [`drive`].
pub struct Driven<M, P> {
    /// The last stage's subproblem; its reference (`x`, `u`, `sigma`) is the solution.
    pub subproblem: Subproblem<M, P>,
    /// Every stage run, in order (fewer than the stages when one failed).
    pub runs: Vec<StageRun>,
    /// The worst status of the runs ([`status_rank`]).
    pub status: ScvxStatus,
    /// The program without virtual control and its checked infeasibility certificate, when
    /// the loop did not converge and that program is the mission's own (see the module docs).
    pub proof: Option<(ConeProgram, Vec<f64>)>,
}

impl<M, P> Driven<M, P> {
    /// The iterations of every stage, in order.
    pub fn records(&self) -> Vec<IterationRecord> {
        self.runs.iter().flat_map(|s| s.records.clone()).collect()
    }
}

/// A later stage's subproblem could not be set up.
#[derive(Debug, Clone, PartialEq)]
pub struct StageError {
    /// 0-based.
    pub stage: usize,
    pub message: String,
}

impl std::fmt::Display for StageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the SCvx subproblem of lexicographic stage {} could not be set up: {}",
            self.stage + 1,
            self.message
        )
    }
}

impl std::error::Error for StageError {}

/// Runs every lexicographic stage's SCvx loop from `sp` (built about the initial reference)
/// and, when it did not converge, tries to prove the mission infeasible (see the module docs).
/// `dynamics` makes a fresh evaluator of the model's dynamics for each later stage.
pub fn drive<M: Dynamics, P: Dynamics + Clone>(
    sp: Subproblem<M, P>,
    dynamics: impl FnMut() -> M,
    settings: &DriveSettings,
) -> Result<Driven<M, P>, StageError> {
    let mut stages = Stages::new(sp);
    let Outcome {
        runs,
        status,
        proof,
    } = stages.drive(dynamics, settings)?;
    let mut subproblems = stages.subproblems;
    subproblems.truncate(runs.len().max(1));
    let subproblem = subproblems.pop().ok_or_else(|| StageError {
        stage: 0,
        message: "internal: no subproblem".into(),
    })?;
    Ok(Driven {
        subproblem,
        runs,
        status,
        proof,
    })
}

/// Every lexicographic stage's subproblem, kept between drives: what an emitted solver holds so
/// that a solve at new inputs fills values only. The first stage's is built by the caller and
/// restarted about each solve's initial reference ([`Subproblem::restart`], through
/// [`Stages::first_mut`]); a later stage's is built by the first drive that reaches it
/// ([`Subproblem::next_stage`]) and restarted by the next ones ([`Subproblem::restart_stage`]).
pub struct Stages<M, P> {
    subproblems: Vec<Subproblem<M, P>>,
    /// How many stages the last drive ran.
    ran: usize,
}

/// What [`Stages::drive`] found; the final subproblem is [`Stages::last`].
pub struct Outcome {
    /// Every stage run, in order (fewer than the stages when one failed).
    pub runs: Vec<StageRun>,
    /// The worst status of the runs ([`status_rank`]).
    pub status: ScvxStatus,
    /// As [`Driven::proof`].
    pub proof: Option<(ConeProgram, Vec<f64>)>,
}

impl<M: Dynamics, P: Dynamics + Clone> Stages<M, P> {
    /// The stages of a mission whose first stage's subproblem is `first`.
    pub fn new(first: Subproblem<M, P>) -> Stages<M, P> {
        Stages {
            subproblems: vec![first],
            ran: 0,
        }
    }

    /// The first stage's subproblem (to restart about new inputs before a drive).
    pub fn first_mut(&mut self) -> &mut Subproblem<M, P> {
        &mut self.subproblems[0]
    }

    /// The subproblem of the last stage the last drive ran: its reference is the solution.
    pub fn last(&self) -> &Subproblem<M, P> {
        &self.subproblems[self.ran.clamp(1, self.subproblems.len()) - 1]
    }

    /// [`drive`] from the first stage's subproblem as it stands (built or restarted about the
    /// initial reference).
    pub fn drive(
        &mut self,
        mut dynamics: impl FnMut() -> M,
        settings: &DriveSettings,
    ) -> Result<Outcome, StageError> {
        let mut runs: Vec<StageRun> = Vec::new();
        self.ran = 0;
        let first = &self.subproblems[0];
        let initial = (first.x.clone(), first.u.clone(), first.sigma);
        let count = first.form.stages.len().max(1);
        for stage in 0..count {
            if stage > 0 {
                let start = (settings.stage_start == StageStart::Initial).then_some(&initial);
                let setup = |message| StageError { stage, message };
                let bound = if stage < self.subproblems.len() {
                    let (done, rest) = self.subproblems.split_at_mut(stage);
                    rest[0]
                        .restart_stage(&done[stage - 1], settings.stage_tolerance, start)
                        .map_err(setup)?
                } else {
                    let (next, bound) = self.subproblems[stage - 1]
                        .next_stage(dynamics(), stage, settings.stage_tolerance, start)
                        .map_err(setup)?;
                    self.subproblems.push(next);
                    bound
                };
                if let Some(prev) = runs.last_mut() {
                    prev.bound = Some(bound);
                }
            }
            let sp = &mut self.subproblems[stage];
            let outcome = run(sp, &settings.scvx);
            self.ran = stage + 1;
            let failed = matches!(outcome.status, ScvxStatus::Failed(_));
            runs.push(StageRun {
                objective: sp.objective_value() * sp.form.objective.sign,
                status: outcome.status,
                records: outcome.records,
                solver_iterations: outcome.solver_iterations,
                bound: None,
            });
            if failed {
                break;
            }
        }
        let status = runs
            .iter()
            .map(|s| s.status.clone())
            .max_by_key(status_rank)
            .unwrap_or(ScvxStatus::Converged);
        let sp = self.last();
        let proof = (status != ScvxStatus::Converged && count == 1 && sp.linearization_is_exact())
            .then(|| sp.infeasibility_proof().ok().flatten())
            .flatten();
        Ok(Outcome {
            runs,
            status,
            proof,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::TapeDynamics;
    use crate::foh::Hold;
    use crate::successive::testing::{self, double_integrator, tape_pieces as pieces};
    use crate::successive::{Formulation, ObjectiveSpec, PTerm, RowSpec};
    use crate::Settings;

    const NODES: usize = 21;

    /// `sign · objective = sigma · tf`.
    fn time_objective(sign: f64) -> ObjectiveSpec {
        ObjectiveSpec {
            sigma: sign,
            sign,
            ..ObjectiveSpec::default()
        }
    }

    /// The rest-to-rest subproblem with the lexicographic `stages`, at free time (guess 3 s)
    /// or at `fixed` tf, about the straight line at rest.
    fn subproblem(stages: Vec<ObjectiveSpec>, fixed: Option<f64>) -> Subproblem {
        let (x, u) = straight_line();
        subproblem_about(stages, fixed, x, u)
    }

    /// The straight line at rest, no acceleration.
    fn straight_line() -> (Vec<f64>, Vec<f64>) {
        (testing::straight_line(NODES), vec![0.0; NODES])
    }

    /// Another initial reference: the line overshooting to 1.5 with a constant speed and a
    /// small push (other variable scales, row factors and objective scale than the line's).
    fn overshoot() -> (Vec<f64>, Vec<f64>) {
        let x = (0..NODES)
            .flat_map(|k| [1.5 * k as f64 / (NODES - 1) as f64, 0.4])
            .collect();
        (x, vec![0.25; NODES])
    }

    /// [`subproblem`] about the reference `(x, u)`.
    fn subproblem_about(
        stages: Vec<ObjectiveSpec>,
        fixed: Option<f64>,
        x: Vec<f64>,
        u: Vec<f64>,
    ) -> Subproblem {
        let row = |constraint: usize, eq, nodes: Vec<usize>, rows| RowSpec {
            constraint,
            eq,
            terms: vec![PTerm {
                coef: 1.0,
                piece: constraint,
                norm: false,
            }],
            exact: true,
            nodes,
            rows,
            integral: Vec::new(),
        };
        let form = Formulation {
            tape: pieces(),
            rows: vec![
                row(0, true, vec![0], 2),
                row(1, true, vec![NODES - 1], 2),
                row(2, false, (0..NODES).collect(), 1),
                row(3, false, (0..NODES).collect(), 1),
            ],
            objective: stages[0].clone(),
            stages,
            stage_bounds: Vec::new(),
            nodes: NODES,
            free_time: fixed.is_none(),
            tf: fixed.unwrap_or(3.0),
            tf_bounds: None,
            dynamics_affine: true,
        };
        let blocks = testing::blocks();
        let weights = testing::weights();
        Subproblem::new(
            form,
            TapeDynamics::new(&double_integrator()),
            blocks,
            Vec::new(),
            x,
            u,
            Hold::FirstOrder,
            weights,
            Settings::default(),
        )
        .unwrap()
    }

    fn settings() -> DriveSettings {
        DriveSettings {
            scvx: ScvxSettings::default(),
            stage_tolerance: 1e-3,
            stage_start: StageStart::Initial,
        }
    }

    fn model() -> TapeDynamics {
        TapeDynamics::new(&double_integrator())
    }

    /// One stage is one SCvx loop: the drive's reference and iterations are those of
    /// [`run`] on the same subproblem, and a converged loop proves nothing.
    #[test]
    fn one_stage_is_the_loop() {
        let mut by_loop = subproblem(vec![time_objective(1.0)], None);
        let outcome = run(&mut by_loop, &ScvxSettings::default());
        let driven = drive(
            subproblem(vec![time_objective(1.0)], None),
            model,
            &settings(),
        )
        .unwrap();
        assert_eq!(driven.status, ScvxStatus::Converged);
        assert_eq!(driven.runs.len(), 1);
        assert_eq!(driven.runs[0].status, outcome.status);
        assert_eq!(driven.runs[0].records.len(), outcome.records.len());
        assert_eq!(driven.runs[0].solver_iterations, outcome.solver_iterations);
        assert_eq!(driven.runs[0].bound, None);
        assert_eq!(driven.runs[0].objective, by_loop.sigma);
        assert_eq!(driven.subproblem.x, by_loop.x);
        assert_eq!(driven.subproblem.u, by_loop.u);
        assert!(driven.proof.is_none());
        assert_eq!(driven.runs[0].stop_note(0, 1), None);
    }

    /// `minimize tf then maximize tf`: stage 2 may give up stage 1's minimum by the stage
    /// tolerance, 1e-3 · max(tf*, 1), and does: it ends at that bound, above stage 1's tf.
    #[test]
    fn a_later_stage_keeps_the_earlier_optimum_within_its_tolerance() {
        let stages = vec![time_objective(1.0), time_objective(-1.0)];
        let driven = drive(subproblem(stages, None), model, &settings()).unwrap();
        assert_eq!(driven.status, ScvxStatus::Converged, "{:?}", driven.runs);
        assert_eq!(driven.runs.len(), 2);
        let first = driven.runs[0].objective;
        let bound = first + 1e-3 * first.max(1.0);
        assert_eq!(driven.runs[0].bound, Some(bound));
        assert_eq!(driven.runs[1].bound, None);
        let second = driven.runs[1].objective;
        assert!(
            second > first + 0.5e-3 * first && second <= bound + 1e-6,
            "stage 2 tf {second}, stage 1 {first}, bound {bound}"
        );
        assert_eq!(driven.subproblem.sigma, second);
        assert_eq!(driven.records().len(), {
            driven.runs[0].records.len() + driven.runs[1].records.len()
        });
    }

    /// At a fixed tf of 1.5 s (a unit distance at |a| ≤ 1 needs 2 s) the loop cannot
    /// converge, the subproblem without virtual control is the problem itself, and Clarabel's
    /// checked certificate proves it infeasible; the stop is noted.
    #[test]
    fn an_unreachable_fixed_horizon_is_proven_infeasible() {
        let sp = subproblem(vec![time_objective(1.0)], Some(1.5));
        assert!(sp.linearization_is_exact());
        let driven = drive(sp, model, &settings()).unwrap();
        assert_ne!(driven.status, ScvxStatus::Converged);
        let (program, z) = driven.proof.as_ref().expect("an infeasibility proof");
        assert_eq!(z.len(), program.a.m);
        let note = driven.runs[0].stop_note(0, 1).expect("a stop note");
        assert!(
            note.starts_with("successive convexification stopped before converging"),
            "{note}"
        );
        assert!(!note.contains("of stage"), "{note}");
        assert!(driven.runs[0]
            .stop_note(0, 2)
            .unwrap()
            .contains("of stage 1"));
    }

    /// The program a restart writes into the kept structure is, entry for entry and bit for
    /// bit, the one a build about the same reference makes (the variable scales, the rows'
    /// factors, the objective's scale and the trust weights are fixed again from it), after a
    /// loop that moved all of them.
    #[test]
    fn a_restart_writes_the_program_a_build_about_the_reference_makes() {
        for fixed in [None, Some(2.5)] {
            let stages = vec![time_objective(1.0)];
            let mut kept = subproblem(stages.clone(), fixed);
            let outcome = run(&mut kept, &ScvxSettings::default());
            assert!(!outcome.records.is_empty(), "{:?}", outcome.status);
            let (x, u) = overshoot();
            let tf = fixed.unwrap_or(3.0);
            kept.restart(&[], &x, &u, tf).unwrap();
            let built = subproblem_about(stages, fixed, x, u);
            let (a, b) = (kept.program(), built.program());
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(a.a.colptr, b.a.colptr);
            assert_eq!(a.a.rowval, b.a.rowval);
            assert_eq!(bits(&a.a.nzval), bits(&b.a.nzval), "A at {fixed:?}");
            assert_eq!(bits(&a.b), bits(&b.b), "b");
            assert_eq!(bits(&a.q), bits(&b.q), "q");
            assert_eq!(bits(&a.p.nzval), bits(&b.p.nzval), "P");
            assert_eq!(a.cones, b.cones);
            assert_eq!((kept.sx.clone(), kept.su.clone()), (built.sx, built.su));
            assert_eq!(kept.sigma.to_bits(), built.sigma.to_bits());
            assert_eq!(kept.reference_solver_status, None);
        }
    }

    /// Everything of the runs but the timings.
    fn untimed(runs: &[StageRun]) -> Vec<StageRun> {
        let mut runs = runs.to_vec();
        for r in runs.iter_mut().flat_map(|r| r.records.iter_mut()) {
            (r.discretize_ms, r.lower_ms, r.search_ms, r.solve_ms) = (0.0, 0.0, 0.0, 0.0);
        }
        runs
    }

    /// Kept stages restarted drive as a new build does, bit for bit: at the reference they
    /// were built about (nothing is left of the first drive) and about another one (every
    /// later stage restarted after its earlier one).
    #[test]
    fn kept_stages_drive_again_as_a_new_build_does() {
        let stages = vec![time_objective(1.0), time_objective(-1.0)];
        let mut kept = Stages::new(subproblem(stages.clone(), None));
        let first = kept.drive(model, &settings()).unwrap();
        assert_eq!(first.runs.len(), 2);
        for (x, u) in [straight_line(), overshoot()] {
            kept.first_mut().restart(&[], &x, &u, 3.0).unwrap();
            let again = kept.drive(model, &settings()).unwrap();
            let fresh = drive(
                subproblem_about(stages.clone(), None, x, u),
                model,
                &settings(),
            )
            .unwrap();
            assert_eq!(untimed(&again.runs), untimed(&fresh.runs));
            assert_eq!(again.status, fresh.status);
            assert_eq!(kept.last().x, fresh.subproblem.x);
            assert_eq!(kept.last().u, fresh.subproblem.u);
            assert_eq!(kept.last().sigma, fresh.subproblem.sigma);
        }
    }

    #[test]
    fn failed_ranks_above_the_iteration_limit_above_converged() {
        let failed = ScvxStatus::Failed("x".into());
        assert!(status_rank(&failed) > status_rank(&ScvxStatus::MaxIterations));
        assert!(status_rank(&ScvxStatus::MaxIterations) > status_rank(&ScvxStatus::Converged));
    }
}
