//! Lossless convexification of a point mass with mass depletion (Açıkmeşe & Ploen 2007;
//! Blackmore, Açıkmeşe & Scharf 2010), as three passes:
//!
//! - [`recognize`]: finds the point mass, its thrust and mass bounds in the IR and rewrites the
//!   mission in the lossless variables `u = T/m`, `σ ≥ ‖u‖`, `z = ln m` (a [`LosslessProblem`]);
//!   with [`linear`], the affine and second-order-cone forms of expressions in those variables.
//! - [`lower`]: the compiler's side of runtime's emission engine (`runtime::lossless::rows`):
//!   the row templates once, the parameters and forms per fill, from the IR.
//! - [`drive`]: the mission solve: runtime's driver (tf search, inner/outer approximations,
//!   stages) over the lowered mission, the inversion to a [`crate::Solution`], the post-solve
//!   checks and the diagnostics.
//!
//! [`crate::successive`] has the same three passes for any smooth model (formulate,
//! subproblem, drive); both share [`crate::analysis`].

pub mod drive;
pub mod linear;
pub mod lower;
pub mod recognize;

pub use drive::*;
pub use recognize::{lossless, Goal, Item, ItemKind, LosslessProblem, PointMass};
