//! `ConeProgram`: a sparse second-order-cone program in Clarabel's standard form
//!
//! ```text
//!   minimize    ½ xᵀPx + qᵀx
//!   subject to  Ax + s = b,  s ∈ K = K₁ × K₂ × …
//! ```
//!
//! Architecture invariant: the *structure* (dimensions, sparsity pattern of P and A, cones) is
//! fixed when a program is built; re-solves for a new tf, new inputs or a new lexicographic stage
//! change values only (explicit zeros are kept in the pattern). Every row of A records where it
//! came from ([`RowOrigin`]) so certificates and violations map back to the user's constraints.

use crate::program::RowTag;

/// Compressed sparse column matrix (Clarabel's layout). Row indices within a column are
/// strictly increasing; explicit zeros are allowed and kept.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CscMatrix {
    pub m: usize,
    pub n: usize,
    pub colptr: Vec<usize>,
    pub rowval: Vec<usize>,
    pub nzval: Vec<f64>,
}

impl CscMatrix {
    /// The `m × n` matrix with no stored entries (a linear program's `P`).
    pub fn zeros(m: usize, n: usize) -> CscMatrix {
        CscMatrix {
            m,
            n,
            colptr: vec![0; n + 1],
            rowval: Vec::new(),
            nzval: Vec::new(),
        }
    }
}

/// A cone of the product `K`, in row order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cone {
    /// `s = 0` (equalities), of the given dimension.
    Zero(usize),
    /// `s ≥ 0`.
    Nonnegative(usize),
    /// `s₀ ≥ ‖s₁..‖`, of the given dimension (≥ 2 counted with the head).
    SecondOrder(usize),
    /// Exponential cone (3 rows).
    Exponential,
}

impl Cone {
    pub fn dim(self) -> usize {
        match self {
            Cone::Zero(n) | Cone::Nonnegative(n) | Cone::SecondOrder(n) => n,
            Cone::Exponential => 3,
        }
    }
}

/// Where a row comes from: what it stands for (the compiler maps a tag to the constraint's span
/// and name) and its time node, or [`RowOrigin::NO_NODE`] for a row not tied to one node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RowOrigin {
    pub tag: RowTag,
    pub node: u32,
}

impl RowOrigin {
    pub const NO_NODE: u32 = u32::MAX;
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConeProgram {
    /// Number of variables.
    pub n: usize,
    /// Upper triangle of the quadratic cost (n × n); may be empty of entries.
    pub p: CscMatrix,
    pub q: Vec<f64>,
    /// Constraint matrix (m × n).
    pub a: CscMatrix,
    pub b: Vec<f64>,
    pub cones: Vec<Cone>,
    /// One entry per row of A.
    pub row_origin: Vec<RowOrigin>,
}
