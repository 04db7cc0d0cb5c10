//! The SCvx subproblem (Szmuk & Açıkmeşe 2018, Problem 4), generic over the mission: the
//! formulation's data ([`formulation`]: pieces, row specs, the objective and the bounds of
//! earlier stages) and the subproblem built from it ([`subproblem`]), which implements
//! [`crate::scvx::Subproblem`] for the loop [`crate::scvx::run`].
//!
//! What depends on the mission comes as data and through [`crate::dynamics::Dynamics`]: the
//! model's dynamics and the pieces' (the tape interpreter in process, generated code in an
//! emitted solver). The loop over the lexicographic stages and the infeasibility proof are
//! [`drive()`], which the compiler and an emitted crate both run, as are the generic parts of the
//! initial reference ([`reference`](mod@reference): straight lines between the end conditions, hovering
//! controls), and so is the tf search of `time = search(…)` around fixed-tf solves
//! ([`search`](mod@search): the warm start, the unanswered limit, the trials, the choice of the
//! result), generic over how one fixed-tf solve is done. The compiler makes the
//! formulation from its IR (`compiler::successive::formulate`) and keeps what needs the IR
//! (`compiler::successive::drive`: the diagnostics, the inversion to a checked solution,
//! each tf of a search formulated again), as the lossless path's seam is implemented by
//! `compiler::lossless::lower` over [`crate::lossless::rows`].

pub mod drive;
pub mod formulation;
pub mod measure;
pub mod reference;
pub mod search;
pub mod subproblem;
#[cfg(test)]
pub(crate) mod testing;

pub use drive::{
    drive, report_status, DriveSettings, Driven, Outcome, StageError, StageRun, StageStart, Stages,
};
pub use formulation::{
    Ctx, Formulation, JacEntry, ObjectiveSpec, PTerm, PieceTape, RowNodes, RowSpec, StageBound,
    CONTEXTS,
};
pub use subproblem::{Blocks, Subproblem, TrustRegion, Weights};
