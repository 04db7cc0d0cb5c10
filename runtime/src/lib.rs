//! The descent runtime: cone programs, the Clarabel glue, guidance solve drivers (tf search,
//! lexicographic stages, SCvx), trajectories, propagation, plots (feature `plot`), and (feature
//! `closed-loop`, on by default) the closed-loop simulator [`sim`], Monte Carlo [`campaign`] and
//! [`sensitivity`].
//!
//! Architecture invariant: this crate never depends on `dsl` or `compiler`; emitted solver
//! crates link it (and clarabel) alone.

// Library code reports bad input as diagnostics and errors, never by panicking (STYLE.md);
// tests may unwrap. CI (`.ci/run`) runs clippy with `-D warnings`.
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

/// How far a later lexicographic stage may give up an earlier stage's optimum, relative to
/// it (floored at 1 in the objective's units): stage j+1 solves with `f_j ≤ f_j* + tol`, so
/// that it keeps a feasible interior. The default of both methods' stage loops.
pub const STAGE_TOLERANCE: f64 = 1e-3;

#[cfg(feature = "closed-loop")]
pub mod campaign;
pub mod certificate;
pub mod checks;
pub mod cone;
pub mod dynamics;
pub mod foh;
pub mod lossless;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "closed-loop")]
pub mod plot_campaign;
#[cfg(feature = "plot")]
pub mod plot_successive;
#[cfg(feature = "plot")]
pub mod plot_sweep;
pub mod program;
pub mod propagate;
pub mod scvx;
pub mod search;
#[cfg(feature = "closed-loop")]
pub mod sensitivity;
#[cfg(feature = "closed-loop")]
pub mod sim;
pub mod solver;
pub mod sparse;
pub mod successive;
pub mod table;
pub mod tape;
pub mod trajectory;

pub use certificate::{
    check_farkas, minimal_certificate, node_ranges, rank_certificate, row_norms, CertificateError,
    CertificateOptions, FarkasCheck, NodeRange, RowScale, TagBlame,
};
pub use cone::{Cone, ConeProgram, CscMatrix, RowOrigin};
#[cfg(feature = "plot")]
pub use plot::{
    plot_descent, DescentSeries, GlideSlopeLine, Overlays, PlotError, Polyline, SeriesColumns,
};
#[cfg(feature = "plot")]
pub use plot_successive::{plot_trajectory, GlideSlope, TimePanel, TrajectoryFigure};
pub use program::{BlockScale, ConeClass, ProgramBuilder, Replay, RowOrder, RowTag};
pub use propagate::{propagate, Hold, PropagateError, PropagateOptions, Propagation, Shooting};
pub use scvx::{IterationRecord, ScvxOutcome, ScvxSettings, ScvxStatus, StepInfo, Subproblem};
pub use search::{minimize_continuous, minimize_integer, SearchError, SearchResult};
pub use solver::{
    solve_once, DirectSolveMethod, SettingError, SettingKind, Settings, Solution, Solver,
    SolverError, Status, UnknownSetting, FIXED_SETTINGS,
};
pub use sparse::{Pattern, SparseError, TripletBuilder};
pub use trajectory::{
    vector_suffixes, Column, FinalValue, Iterations, MaxViolation, Method, Named, ReportStatus,
    ReportWarning, SearchReport, SolveReport, Stage, StageReport, TimingMs, Trajectory,
    TrajectoryError, QUAT_SUFFIXES,
};
