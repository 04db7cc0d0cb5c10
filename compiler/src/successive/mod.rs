//! Successive convexification (SCvx) of any smooth model of a mission (Mao, Szmuk & Açıkmeşe
//! 2016; Szmuk & Açıkmeşe 2018).
//!
//! Pipeline: [`formulate::formulate`] normalizes the constraints and the objective into pieces
//! of one tape; [`formulate::initial_reference`] makes the first reference (straight line,
//! hover, `guess { … }`); [`runtime::successive::Subproblem`] builds the convex subproblem
//! once; runtime's drive ([`runtime::successive::drive()`], what an emitted crate runs too)
//! iterates the generic loop [`runtime::scvx::run`] per lexicographic stage; the final
//! reference is unscaled into a [`Solution`](crate::Solution) in model order, checked like every solution
//! ([`crate::solution::checks`]).
//!
//! Defaults (scaled variables: each state/control block divided by its largest magnitude on
//! the initial reference, σ by the tf guess, the objective by its value on the reference):
//! FOH, w_ν = `virtual_control` (1e4), w_Δ = `trust_region` · [`TRUST_WEIGHT`],
//! w_σ = `trust_region` · [`DILATION_WEIGHT`], stop when ‖ν̂‖₁ ≤ `tolerance` and the largest scaled node step ≤ `tolerance`.

//!
//! Initial reference (before the loop): every state on a straight line in τ between its
//! `initial` and `final` values (a value fixed at one end only is held constant; a bound such
//! as `m >= 1` counts as the value; a 4-vector fixed nowhere is the identity quaternion, any
//! other state fixed nowhere is zero), the controls hovering (Gauss–Newton on the `der` of the
//! velocity-like states, those that are another state's `der`), tf the horizon's guess. A
//! `guess { … }` entry replaces this for its variable: a constant is held at every node, an
//! expression of `tau`/`t`/`tf` is evaluated at each node; `tf = …` replaces the horizon's
//! guess. Windows in seconds are resolved on the initial tf (the node sets are part of the
//! fixed structure).
//!
//! Lexicographic objectives (`minimize tf then minimize fuel`): stage 1 runs SCvx to the end;
//! stage j + 1 runs SCvx again with its own objective and one more row, stage j's objective ≤
//! its final value + `stage_tolerance` · max(|value|, 1) (the lossless path's rule), cones
//! kept, a dilated integral linearized in σ. Each stage builds its own subproblem (one more
//! row than the last), fixed within the stage. By default a later stage starts from the
//! initial reference again ([`StageStart::Initial`]): from the previous stage's converged
//! reference ([`StageStart::Previous`]) the ratio test, applied as soon as ‖ν‖₁ ≈ 0, rejects
//! the first linearized steps (a min-fuel step exploits the linearized `‖T‖` of the mass
//! flow), stiffens the trust weight until the step is below tolerance and stops where the
//! previous stage ended (Blackmore 2010 stage 2: 399.99 kg instead of the lossless 398.84 kg;
//! from the initial reference 398.89 kg).

pub mod diagnose;
pub mod drive;
pub mod formulate;
pub mod method;
pub mod pieces;
pub mod plot;
pub mod search;

pub use drive::*;
pub use method::{choose_method, fallback, solve_fallback, Fallback, MethodChoice};
pub use runtime::successive::{TrustRegion, Weights};
