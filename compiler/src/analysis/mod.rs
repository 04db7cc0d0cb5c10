//! Analyses of the IR that both convexification methods share.
//!
//! - [`curvature`]: DCP rules on the IR (affine, convex, concave, nonconvex).
//! - [`deps`]: which variables each expression node depends on.
//! - [`endpoint`]: expressions with `initial`/`final`/`integral` on a whole discrete trajectory.
//! - [`eval`]: the IR's expression evaluator (constants, inputs, one node's values).

pub mod curvature;
pub mod deps;
pub mod endpoint;
pub mod eval;

pub use curvature::{Curvature, Curvatures};
