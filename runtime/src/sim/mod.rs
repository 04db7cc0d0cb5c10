//! The closed loop (feature `closed-loop`): a solved guidance trajectory tracked by a controller
//! and flown against a truth model with navigation and actuator errors, optionally re-planned
//! from the navigated state — the loop of Mazouz 2019 (§4.4, §5.5; ../shared/refs/closed-loop.md).
//!
//! ```text
//!            ┌──────────── every 1/rate (zero-order hold between updates) ────────────┐
//!  truth x ─►│ navigate: r, v, m + nav errors ─► [re-plan] ─► pid ─► clip ─► actuator │─► T (inertial)
//!            └────────────────────────────────────────────────────────────────────────┘
//!  T ─► steering (every truth step): inertial T, or body T + attitude loop ─► u ─► RK4(step) ─► x
//! ```
//!
//! Pieces, each usable alone:
//! - [`truth`]: the [`TruthModel`] trait (ẋ = f(t, x, u)), [`TapeTruth`] (a model written in
//!   the language, as the compiler's [`DynamicsTape`](crate::tape::DynamicsTape)), and the
//!   [`TruthLayout`] that says which states and controls play which part.
//! - [`reference`](mod@reference): the solved trajectory as the solver discretized it ([`Reference`]).
//! - [`control`]: the per-axis PID of the thesis, its two presets ([`PidGains::thesis`],
//!   unstable as printed, and [`PidGains::stable`]), thrust bounds ([`ThrustLimits`]).
//! - [`steer`]: from an inertial thrust command to a truth model's controls ([`AttitudeLoop`]).
//! - [`errors`]: per-run and per-step draws ([`ErrorModel`]).
//! - [`replan`]: the [`Planner`] trait.
//! - [`margins`]: constraint margins along the flown path ([`Margins`]).
//! - [`result`]: what a run reports ([`SimResult`], serde), [`plot`]: the SVG.
//!
//! [`simulate`] runs one closed loop. Conventions: SI units; positions and thrust in the
//! mission's inertial frame with `up` the index of the altitude axis; quaternions scalar first,
//! body → inertial, body rates in the body frame (the prelude's `rigid_body`). "Per step" means
//! once per controller update. Random draws come from the caller's generator in a fixed order
//! (see [`ErrorModel`]), so a run is a function of its generator's stream.

pub mod control;
pub mod errors;
pub mod margins;
pub mod plot;
pub mod reference;
pub mod replan;
pub mod result;
mod run;
pub mod steer;
pub mod truth;

use std::fmt;

pub use control::{
    Command, NavState, Pid, PidGains, PidSettings, Pointing, PoleDesign, ThrustLimits,
};
pub use errors::{
    Distribution, ErrorModel, ErrorModelError, ErrorModelErrorKind, ErrorSpec, ErrorTarget,
    Occurrence, Perturbation,
};
pub use margins::{FnMargins, Margins, TapeMargins};
pub use plot::plot_simulation;
pub use reference::{Reference, ReferenceColumns, ReferenceError, ReferenceSample};
pub use replan::{PlanError, Planner, ReplanRequest, ReplanSettings};
pub use result::{
    DrawRecord, EndReason, Landing, MarginSummary, ReplanRecord, ReplanStats, RoleColumns,
    SimResult, Tilt, TiltSource, Tracking,
};
pub use run::{simulate, Recording, SimSettings, Simulation};
pub use steer::{aligned_attitude, AttitudeLoop};
pub use truth::{Attitude, FnTruth, TapeTruth, ThrustFrame, TruthLayout, TruthModel, TruthRoles};

/// Why a closed-loop run could not start or could not go on. Every variant is a caller's or a
/// model's problem, reported as data (never a panic).
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The truth integration step is not a positive, finite number of seconds.
    Step(f64),
    /// The controller would update more often than the truth is integrated.
    ControlRate { rate: f64, truth_rate: f64 },
    /// A setting outside its domain: which, its value, and what it must be.
    Setting {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// The truth layout does not fit the truth model (offsets, block lengths, roles).
    Layout(String),
    /// The initial state has the wrong length or a non-finite value.
    InitialState(String),
    /// The truth model's params do not fit its tape.
    Params { expected: usize, found: usize },
    /// The reference could not be built or read.
    Reference(ReferenceError),
    /// The state or the command became NaN or infinite at time `t` (a diverging loop or a
    /// model singularity, e.g. zero mass).
    NonFinite { t: f64 },
    /// A flown-trajectory column clashes with another (e.g. a model state named `r_ref`).
    Record(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Step(h) => write!(f, "the truth step must be a positive time, not {h} s"),
            SimError::ControlRate { rate, truth_rate } => write!(
                f,
                "the controller rate {rate} Hz is above the truth rate {truth_rate} Hz (1 / step)"
            ),
            SimError::Setting {
                name,
                value,
                expected,
            } => write!(f, "setting `{name}` = {value}: it must be {expected}"),
            SimError::Layout(m) => write!(f, "truth layout: {m}"),
            SimError::InitialState(m) => write!(f, "initial state: {m}"),
            SimError::Params { expected, found } => write!(
                f,
                "the truth model takes {expected} param values, {found} were given"
            ),
            SimError::Reference(e) => write!(f, "reference: {e}"),
            SimError::NonFinite { t } => {
                write!(f, "the flown state is no longer finite at t = {t} s")
            }
            SimError::Record(m) => write!(f, "flown trajectory: {m}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<ReferenceError> for SimError {
    fn from(e: ReferenceError) -> SimError {
        SimError::Reference(e)
    }
}
