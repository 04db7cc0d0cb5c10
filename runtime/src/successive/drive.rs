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
pub fn drive<M: Dynamics, P: Dynamics>(
    mut sp: Subproblem<M, P>,
    mut dynamics: impl FnMut() -> M,
    settings: &DriveSettings,
) -> Result<Driven<M, P>, StageError> {
    let mut runs: Vec<StageRun> = Vec::new();
    let initial = (sp.x.clone(), sp.u.clone(), sp.sigma);
    let count = sp.form.stages.len().max(1);
    for stage in 0..count {
        if stage > 0 {
            let start = (settings.stage_start == StageStart::Initial).then_some(&initial);
            let (next, bound) = sp
                .next_stage(dynamics(), stage, settings.stage_tolerance, start)
                .map_err(|message| StageError { stage, message })?;
            if let Some(prev) = runs.last_mut() {
                prev.bound = Some(bound);
            }
            sp = next;
        }
        let outcome = run(&mut sp, &settings.scvx);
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
    let proof = (status != ScvxStatus::Converged && count == 1 && sp.linearization_is_exact())
        .then(|| sp.infeasibility_proof().ok().flatten())
        .flatten();
    Ok(Driven {
        subproblem: sp,
        runs,
        status,
        proof,
    })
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
        let x = testing::straight_line(NODES);
        let weights = testing::weights();
        Subproblem::new(
            form,
            TapeDynamics::new(&double_integrator()),
            blocks,
            Vec::new(),
            x,
            vec![0.0; NODES],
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

    #[test]
    fn failed_ranks_above_the_iteration_limit_above_converged() {
        let failed = ScvxStatus::Failed("x".into());
        assert!(status_rank(&failed) > status_rank(&ScvxStatus::MaxIterations));
        assert!(status_rank(&ScvxStatus::MaxIterations) > status_rank(&ScvxStatus::Converged));
    }
}
