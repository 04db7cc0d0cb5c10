//! First-order sensitivities of a cone program's optimum to parameters that enter its data
//! (issue 13 item 4): how the optimal objective — and the solution — move when P, q, A or b
//! move.
//!
//! For `minimize ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K` (Clarabel's form, duals z ∈ K*, with
//! `Px + q + Aᵀz = 0`, `sᵀz = 0`), two routes to dp*/dθ for a parameter θ:
//!
//! 1. The envelope theorem on the Lagrangian L = ½xᵀPx + qᵀx + zᵀ(Ax + s − b):
//!    `dp*/dθ = ½xᵀ(dP)x + (dq)ᵀx + zᵀ((dA)x − db)` — one pass over the data, needs only the
//!    solver's x and z ([`Sensitivity::envelope`]).
//! 2. The differentiated KKT system ([`Sensitivity::differentiate`]), after Agrawal, Amos,
//!    Barratt, Boyd, Diamond & Kolter (2019), "Differentiating through a cone program"
//!    (diffcp), in the residual-map form of Busseti, Moursi & Boyd (2019): with v = z − s,
//!    the Moreau decomposition gives z = Π_K*(v), s = Π_K*(v) − v, and the optimality
//!    conditions become the equations
//!
//!    ```text
//!      Px + q + Aᵀ Π(v) = 0,      Ax + Π(v) − v − b = 0.
//!    ```
//!
//!    Differentiating, with D = DΠ_K*(v) (block diagonal by cone):
//!
//!    ```text
//!      [ P   AᵀD   ] [dx]     [ (dP)x + dq + (dA)ᵀz ]
//!      [ A   D − I ] [dv] = − [ (dA)x − db           ],    dz = D dv,  ds = (D − I) dv,
//!    ```
//!
//!    solved with faer's sparse LU (one numeric factorization per batch of parameters,
//!    [`Sensitivity::differentiate_all`]). This gives the solution's derivative too (dx, dz,
//!    ds), so the sensitivity of any function of x (fuel when the objective is landing error,
//!    a state in mid-flight, …) follows by the chain rule; dp*/dθ = (Px + q)ᵀdx + ½xᵀ(dP)x +
//!    (dq)ᵀx.
//!
//! Which D ([`Linearization`]): the projection's derivative DΠ_K*(v) (zero cone I; orthant
//! diag(vᵢ > 0); second-order cone I inside K, 0 inside −K, else
//! ½[[1, ŵᵀ], [ŵ, (1 + t/‖w‖)I − (t/‖w‖)ŵŵᵀ]]) is exact at a strictly complementary
//! solution, but an interior-point solution is one at a small μ (s∘z = μe), and a weakly
//! active row — a dual below √μ, as the lower thrust bound of a Fig. 7 descent along its
//! minimum-thrust arc — has its slack above its dual there: the projection then treats it as
//! inactive and the derivative is wrong (by a factor 2 on that program). The default,
//! [`Linearization::Interior`], uses D = L(z + s)⁻¹L(z) (z/(z + s) per orthant row), the
//! derivative of the complementarity s∘z = μe the returned point satisfies (the barrier
//! sensitivity of Fiacco 1976): it tends to DΠ_K*(v) as μ → 0 and matches finite
//! differences of re-solves at the solver's tolerance. The exponential cone is not supported
//! (no program the compiler lowers uses it).
//!
//! The factored matrix carries a static regularization diag(δI, −δI) (δ = 10⁻⁹), so that
//! dependent active constraints (a glide-slope cone at its apex beside the fixed final
//! position: non-unique duals) do not make it singular; iterative refinement on the exact
//! matrix then solves the system wherever it is consistent. A residual that stays large is
//! [`SensitivityError::Singular`]: no derivative along that parameter.
//!
//! Both routes need an optimum where p* is differentiable: unique duals and strictly
//! complementary rows. Rows the solver left undecided (slack and dual within a factor 100)
//! are reported ([`Sensitivity::degenerate_rows`], [`Sensitivity::degenerate_share`]);
//! derivatives along parameters that move them are one-sided at best, and the envelope value
//! there rests on a dual known only to the solver's accuracy.
//!
//! Parameters enter through a [`ProgramDerivative`]: the derivative of the program's data
//! along θ, aligned with its sparsity pattern. The compiler refills a program for θ ± h
//! without solving and [`ProgramDerivative::central_difference`] takes the difference (exact
//! for data affine in θ, as r0, v0 and most inputs enter).

use crate::cone::{Cone, ConeProgram, CscMatrix};
use crate::solver::{Solution, Status};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{
    factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Par};
use std::fmt;

/// The derivative of a program's data along one parameter. Each vector is aligned with the
/// program: `p` with `P.nzval` (upper triangle, as stored), `q` with q, `a` with `A.nzval`,
/// `b` with b. An empty vector means "does not depend on θ".
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProgramDerivative {
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

/// Why a sensitivity could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum SensitivityError {
    /// The solution is not a usable optimum (infeasible, failed, …).
    NoSolution { status: Status },
    /// A cone whose projection derivative is not implemented, at its first row.
    Unsupported { cone: &'static str, row: usize },
    /// A vector of the wrong length (`what` names it).
    Dimension {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// Two programs of a difference with different structure.
    PatternChanged { what: &'static str },
    /// A finite-difference step that is not a positive number.
    BadStep { h: f64 },
    /// The KKT derivative system is singular at this solution (degenerate: non-unique duals,
    /// no strict complementarity, or dependent constraints) or the solve did not reach a
    /// small residual.
    Singular { detail: String },
    /// NaN or ∞ in the data, the solution or the result.
    NonFinite { what: &'static str },
    /// [`Linearization::Interior`] needs z + s inside each cone (an interior-point solution);
    /// the cone starting at `row` is not.
    NotInterior { row: usize },
}

impl fmt::Display for SensitivityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SensitivityError::NoSolution { status } => {
                write!(f, "no optimum to differentiate: the solve ended {status}")
            }
            SensitivityError::Unsupported { cone, row } => write!(
                f,
                "sensitivities through the {cone} cone (row {row}) are not supported"
            ),
            SensitivityError::Dimension {
                what,
                expected,
                found,
            } => write!(f, "{what} has {found} entries, expected {expected}"),
            SensitivityError::PatternChanged { what } => {
                write!(f, "the two programs differ in structure ({what})")
            }
            SensitivityError::BadStep { h } => {
                write!(f, "finite-difference step {h} is not a positive number")
            }
            SensitivityError::Singular { detail } => write!(
                f,
                "the KKT derivative system is singular at this solution ({detail})"
            ),
            SensitivityError::NonFinite { what } => write!(f, "{what} is not finite"),
            SensitivityError::NotInterior { row } => write!(
                f,
                "z + s is not inside the cone at row {row}: not an interior-point solution \
                 (use the projection linearization)"
            ),
        }
    }
}

impl std::error::Error for SensitivityError {}

impl ProgramDerivative {
    /// (plus − minus)/(2h): the central difference of the data of two programs of one
    /// structure, refilled at θ + h and θ − h.
    pub fn central_difference(
        plus: &ConeProgram,
        minus: &ConeProgram,
        h: f64,
    ) -> Result<ProgramDerivative, SensitivityError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SensitivityError::BadStep { h });
        }
        ProgramDerivative::difference(plus, minus, 2.0 * h)
    }

    /// (plus − base)/h: the forward difference.
    pub fn forward_difference(
        base: &ConeProgram,
        plus: &ConeProgram,
        h: f64,
    ) -> Result<ProgramDerivative, SensitivityError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SensitivityError::BadStep { h });
        }
        ProgramDerivative::difference(plus, base, h)
    }

    fn difference(
        hi: &ConeProgram,
        lo: &ConeProgram,
        span: f64,
    ) -> Result<ProgramDerivative, SensitivityError> {
        let same = |what, a: &CscMatrix, b: &CscMatrix| {
            if a.m != b.m || a.n != b.n || a.colptr != b.colptr || a.rowval != b.rowval {
                Err(SensitivityError::PatternChanged { what })
            } else {
                Ok(())
            }
        };
        if hi.n != lo.n || hi.cones != lo.cones || hi.q.len() != lo.q.len() {
            return Err(SensitivityError::PatternChanged { what: "n or cones" });
        }
        if hi.b.len() != lo.b.len() {
            return Err(SensitivityError::PatternChanged { what: "m" });
        }
        same("P", &hi.p, &lo.p)?;
        same("A", &hi.a, &lo.a)?;
        let d = |x: &[f64], y: &[f64]| -> Vec<f64> {
            let v: Vec<f64> = x.iter().zip(y).map(|(a, b)| (a - b) / span).collect();
            if v.iter().all(|e| *e == 0.0) {
                Vec::new()
            } else {
                v
            }
        };
        let out = ProgramDerivative {
            p: d(&hi.p.nzval, &lo.p.nzval),
            q: d(&hi.q, &lo.q),
            a: d(&hi.a.nzval, &lo.a.nzval),
            b: d(&hi.b, &lo.b),
        };
        for v in [&out.p, &out.q, &out.a, &out.b] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(SensitivityError::NonFinite {
                    what: "the program derivative",
                });
            }
        }
        Ok(out)
    }

    /// Lengths against a program with `p_nnz` stored P entries, n variables, `a_nnz` stored
    /// A entries and m rows; finite values.
    fn check(
        &self,
        p_nnz: usize,
        n: usize,
        a_nnz: usize,
        m: usize,
    ) -> Result<(), SensitivityError> {
        for (what, v, expected) in [
            ("dP", &self.p, p_nnz),
            ("dq", &self.q, n),
            ("dA", &self.a, a_nnz),
            ("db", &self.b, m),
        ] {
            if !v.is_empty() && v.len() != expected {
                return Err(SensitivityError::Dimension {
                    what,
                    expected,
                    found: v.len(),
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(SensitivityError::NonFinite { what });
            }
        }
        Ok(())
    }
}

/// The derivative of the solution along one parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct SolutionDerivative {
    pub dx: Vec<f64>,
    pub dz: Vec<f64>,
    pub ds: Vec<f64>,
    /// dp*/dθ from dx: (Px + q)ᵀdx + ½xᵀ(dP)x + (dq)ᵀx.
    pub objective: f64,
    /// ‖M·d − rhs‖∞ / (1 + ‖rhs‖∞) of the KKT derivative solve.
    pub residual: f64,
}

/// A solved program, ready to differentiate along any number of parameters.
pub struct Sensitivity {
    n: usize,
    m: usize,
    x: Vec<f64>,
    z: Vec<f64>,
    p: CscMatrix,
    q: Vec<f64>,
    a: CscMatrix,
    /// The KKT derivative matrix as triplets (for residuals), assembled, and its symbolic LU.
    kkt: Vec<(usize, usize, f64)>,
    matrix: SparseColMat<usize, f64>,
    symbolic: SymbolicLu<usize>,
    /// D = DΠ_K*(v) as blocks: (first row, dimension, dense row-major block).
    d_blocks: Vec<(usize, usize, Vec<f64>)>,
    degenerate: Vec<usize>,
    status: Status,
}

impl fmt::Debug for Sensitivity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Sensitivity")
            .field("n", &self.n)
            .field("m", &self.m)
            .field("kkt_nnz", &self.kkt.len())
            .field("degenerate", &self.degenerate)
            .finish()
    }
}

/// A complementary pair (slack eigenvalue, dual eigenvalue) whose smaller member is more
/// than this fraction of the larger is undecided: the row is weakly active (degenerate).
const UNDECIDED: f64 = 1e-2;

/// Static regularization δ of the factored KKT derivative matrix.
const REGULARIZATION: f64 = 1e-9;

/// Iterative refinement: at most this many steps, stopping when the relative residual is
/// below `REFINED` or stops shrinking.
const REFINE_STEPS: usize = 30;
const REFINED: f64 = 1e-13;

/// A relative residual above this after refinement: no derivative (inconsistent system).
const RESIDUAL_LIMIT: f64 = 1e-6;

/// How the cone conditions are linearized: the matrix D with dz = D dv, ds = (D − I) dv.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Linearization {
    /// D = L(z + s)⁻¹L(z) at the solver's point (L the Jordan-product "arrow" operator; for an
    /// orthant row z/(z + s)): the derivative of the central-path point the interior-point
    /// method returned, i.e. of the complementarity s∘z = μe it satisfies (Fiacco 1976). It
    /// tends to DΠ_K*(z − s) as μ → 0 at a strictly complementary solution, and stays smooth
    /// for weakly active rows, whose activity a finite μ cannot decide: what a finite
    /// difference of re-solves at the same tolerance sees. The default.
    #[default]
    Interior,
    /// D = DΠ_K*(z − s), the projection's derivative at the limit (Agrawal et al. 2019): exact
    /// when every row is clearly active or inactive, wrong for rows the solver's μ leaves
    /// undecided (see [`Sensitivity::degenerate_rows`]).
    Projection,
}

/// Every stored entry of a CSC matrix as (row, column, index into `nzval`), column by column.
fn entries(m: &CscMatrix) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
    (0..m.n).flat_map(move |j| (m.colptr[j]..m.colptr[j + 1]).map(move |k| (m.rowval[k], j, k)))
}

/// Row-major k×k identity.
fn identity(k: usize) -> Vec<f64> {
    let mut d = vec![0.0; k * k];
    for i in 0..k {
        d[i * k + i] = 1.0;
    }
    d
}

/// DΠ_K*(v) for one cone block; `None` for an unsupported cone. Second-order cone at
/// v = (t, w): I inside K, 0 inside −K, otherwise
/// ½[[1, ŵᵀ], [ŵ, (1 + t/‖w‖)I − (t/‖w‖)ŵŵᵀ]] (Parikh & Boyd 2014, §6.3.2).
fn projection_derivative(cone: Cone, v: &[f64]) -> Option<Vec<f64>> {
    let k = v.len();
    match cone {
        Cone::Zero(_) => Some(identity(k)),
        Cone::Nonnegative(_) => {
            let mut d = vec![0.0; k * k];
            for i in 0..k {
                d[i * k + i] = if v[i] > 0.0 { 1.0 } else { 0.0 };
            }
            Some(d)
        }
        Cone::SecondOrder(_) => {
            let t = v[0];
            let w = &v[1..];
            let nw = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            if nw <= t {
                return Some(identity(k));
            }
            let mut d = vec![0.0; k * k];
            if nw <= -t {
                return Some(d);
            }
            let r = t / nw;
            d[0] = 0.5;
            for i in 1..k {
                let wi = w[i - 1] / nw;
                d[i] = 0.5 * wi;
                d[i * k] = 0.5 * wi;
                for j in 1..k {
                    let wj = w[j - 1] / nw;
                    let eye = if i == j { 1.0 + r } else { 0.0 };
                    d[i * k + j] = 0.5 * (eye - r * wi * wj);
                }
            }
            Some(d)
        }
        Cone::Exponential => None,
    }
}

/// D = L(z + s)⁻¹L(z) for one cone block; `None` for an unsupported cone, or when z + s is
/// not in the cone's interior (not an interior-point solution). L(u) = [[u₀, u₁ᵀ], [u₁, u₀I]]
/// and, with det = u₀² − ‖u₁‖², L(u)⁻¹ = [[u₀, −u₁ᵀ], [−u₁, (det/u₀)I + u₁u₁ᵀ/u₀]]/det.
fn interior_derivative(cone: Cone, z: &[f64], s: &[f64]) -> Option<Vec<f64>> {
    let k = z.len();
    match cone {
        Cone::Zero(_) => Some(identity(k)),
        Cone::Nonnegative(_) => {
            let mut d = vec![0.0; k * k];
            for i in 0..k {
                let w = z[i] + s[i];
                if w.is_nan() || w <= 0.0 {
                    return None;
                }
                d[i * k + i] = z[i] / w;
            }
            Some(d)
        }
        Cone::SecondOrder(_) => {
            let u: Vec<f64> = z.iter().zip(s).map(|(a, b)| a + b).collect();
            let u0 = u[0];
            let n1 = u[1..].iter().map(|x| x * x).sum::<f64>();
            let det = u0 * u0 - n1;
            if !(u0 > 0.0 && det > 0.0) {
                return None;
            }
            // inv = L(u)⁻¹, row-major.
            let mut inv = vec![0.0; k * k];
            inv[0] = u0 / det;
            for i in 1..k {
                inv[i] = -u[i] / det;
                inv[i * k] = -u[i] / det;
                for j in 1..k {
                    let eye = if i == j { det / u0 } else { 0.0 };
                    inv[i * k + j] = (eye + u[i] * u[j] / u0) / det;
                }
            }
            // L(z), row-major.
            let lz = |i: usize, j: usize| -> f64 {
                match (i, j) {
                    (0, j) => z[j],
                    (i, 0) => z[i],
                    (i, j) if i == j => z[0],
                    _ => 0.0,
                }
            };
            let mut d = vec![0.0; k * k];
            for i in 0..k {
                for j in 0..k {
                    d[i * k + j] = (0..k).map(|l| inv[i * k + l] * lz(l, j)).sum();
                }
            }
            Some(d)
        }
        Cone::Exponential => None,
    }
}

/// The rows (offsets within the block) of a cone block whose complementary pairs are
/// undecided (both members comparable): for an orthant each row (sᵢ, zᵢ) on its own; for a
/// second-order cone, the whole block when a pair of Jordan eigenvalues
/// (s₀ − ‖s₁‖, z₀ + ‖z₁‖) or (s₀ + ‖s₁‖, z₀ − ‖z₁‖) is. The zero cone has none.
fn undecided(cone: Cone, z: &[f64], s: &[f64]) -> Vec<usize> {
    let pair = |a: f64, b: f64| {
        let (a, b) = (a.max(0.0), b.max(0.0));
        let hi = a.max(b);
        hi > 0.0 && a.min(b) > UNDECIDED * hi
    };
    match cone {
        Cone::Zero(_) | Cone::Exponential => Vec::new(),
        Cone::Nonnegative(_) => (0..z.len()).filter(|&i| pair(s[i], z[i])).collect(),
        Cone::SecondOrder(_) => {
            let norm = |v: &[f64]| v[1..].iter().map(|x| x * x).sum::<f64>().sqrt();
            let (ns, nz) = (norm(s), norm(z));
            if pair(s[0] - ns, z[0] + nz) || pair(s[0] + ns, z[0] - nz) {
                (0..z.len()).collect()
            } else {
                Vec::new()
            }
        }
    }
}

impl Sensitivity {
    /// Prepare the derivatives of `program` at `solution` (an optimum from
    /// [`crate::Solver::solve`] of that program) with the default
    /// [`Linearization::Interior`]: build D and the KKT derivative matrix, analyse it.
    pub fn new(
        program: &ConeProgram,
        solution: &Solution,
    ) -> Result<Sensitivity, SensitivityError> {
        Sensitivity::with(program, solution, Linearization::default())
    }

    /// [`Sensitivity::new`] with the given linearization of the cone conditions.
    pub fn with(
        program: &ConeProgram,
        solution: &Solution,
        linearization: Linearization,
    ) -> Result<Sensitivity, SensitivityError> {
        if !solution.status.has_solution() {
            return Err(SensitivityError::NoSolution {
                status: solution.status,
            });
        }
        let (n, m) = (program.n, program.a.m);
        for (what, len, expected) in [
            ("x", solution.x.len(), n),
            ("z", solution.z.len(), m),
            ("s", solution.s.len(), m),
            ("q", program.q.len(), n),
            ("b", program.b.len(), m),
        ] {
            if len != expected {
                return Err(SensitivityError::Dimension {
                    what,
                    expected,
                    found: len,
                });
            }
        }
        let cone_rows: usize = program.cones.iter().map(|c| c.dim()).sum();
        if cone_rows != m {
            return Err(SensitivityError::Dimension {
                what: "cone rows",
                expected: m,
                found: cone_rows,
            });
        }
        for (what, v) in [
            ("x", &solution.x),
            ("z", &solution.z),
            ("s", &solution.s),
            ("q", &program.q),
            ("b", &program.b),
            ("P", &program.p.nzval),
            ("A", &program.a.nzval),
        ] {
            if v.iter().any(|e| !e.is_finite()) {
                return Err(SensitivityError::NonFinite { what });
            }
        }
        let v: Vec<f64> = solution
            .z
            .iter()
            .zip(&solution.s)
            .map(|(z, s)| z - s)
            .collect();

        // D by cone blocks, and each row's block.
        let mut d_blocks = Vec::with_capacity(program.cones.len());
        let mut block_of_row = vec![0usize; m];
        let mut degenerate = Vec::new();
        let mut row = 0;
        for &cone in &program.cones {
            let k = cone.dim();
            if k == 0 {
                continue; // an empty cone: no rows, nothing to linearize
            }
            if cone == Cone::Exponential {
                return Err(SensitivityError::Unsupported {
                    cone: "exponential",
                    row,
                });
            }
            let (z, s) = (&solution.z[row..row + k], &solution.s[row..row + k]);
            let d = match linearization {
                Linearization::Projection => projection_derivative(cone, &v[row..row + k]),
                Linearization::Interior => interior_derivative(cone, z, s),
            }
            .ok_or(SensitivityError::NotInterior { row })?;
            degenerate.extend(undecided(cone, z, s).into_iter().map(|i| row + i));
            block_of_row[row..row + k].fill(d_blocks.len());
            d_blocks.push((row, k, d));
            row += k;
        }

        // M = [[P, AᵀD], [A, D − I]] as triplets (duplicates are summed by faer).
        let mut kkt = Vec::new();
        for (i, j, idx) in entries(&program.p) {
            let val = program.p.nzval[idx];
            kkt.push((i, j, val));
            if i != j {
                kkt.push((j, i, val));
            }
        }
        for (r, j, idx) in entries(&program.a) {
            let val = program.a.nzval[idx];
            kkt.push((n + r, j, val));
            // (AᵀD)[j, r'] = Σ_r A[r, j] D[r, r'] over r' of r's block.
            let (start, k, d) = &d_blocks[block_of_row[r]];
            let i = r - start;
            for (jj, dij) in d[i * k..(i + 1) * k].iter().enumerate() {
                if *dij != 0.0 {
                    kkt.push((j, n + start + jj, val * dij));
                }
            }
        }
        for (start, k, d) in &d_blocks {
            for i in 0..*k {
                for j in 0..*k {
                    let eye = if i == j { 1.0 } else { 0.0 };
                    let val = d[i * k + j] - eye;
                    if val != 0.0 {
                        kkt.push((n + start + i, n + start + j, val));
                    }
                }
            }
        }
        let dim = n + m;
        // The factored matrix is regularized, diag(+δI, −δI) as in an interior-point KKT
        // system, so that dependent active constraints (non-unique duals, e.g. a glide-slope
        // cone at its apex beside a fixed final position) do not make it singular; iterative
        // refinement against the unregularized matrix then solves the original system
        // wherever it is consistent, and a residual that stays large means the derivative
        // does not exist along that parameter.
        let triplets: Vec<Triplet<usize, usize, f64>> = kkt
            .iter()
            .map(|&(r, c, v)| Triplet::new(r, c, v))
            .chain((0..dim).map(|i| {
                let d = if i < n {
                    REGULARIZATION
                } else {
                    -REGULARIZATION
                };
                Triplet::new(i, i, d)
            }))
            .collect();
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(dim, dim, &triplets).map_err(
            |e| SensitivityError::Singular {
                detail: format!("assembling the matrix: {e:?}"),
            },
        )?;
        // Simplicial LU, always: faer 0.21's automatic choice runs a heuristic that overflows
        // an unsigned count in debug builds (it relies on wrapping), and our KKT matrices are
        // sparse and banded enough for the simplicial factorization.
        let params = LuSymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_lu(mat.symbolic(), params).map_err(|e| {
            SensitivityError::Singular {
                detail: format!("symbolic LU: {e:?}"),
            }
        })?;
        Ok(Sensitivity {
            n,
            m,
            x: solution.x.clone(),
            z: solution.z.clone(),
            p: program.p.clone(),
            q: program.q.clone(),
            a: program.a.clone(),
            kkt,
            matrix: mat,
            symbolic,
            d_blocks,
            degenerate,
            status: solution.status,
        })
    }

    /// Rows with an undecided complementary pair (slack and dual within a factor 100 of each
    /// other: weakly active at the solver's accuracy; every row of a second-order cone with
    /// one), ascending. The exact derivative there may not exist (one-sided);
    /// [`Linearization::Interior`] gives the derivative of the solver's own point,
    /// [`Linearization::Projection`] may be wrong.
    pub fn degenerate_rows(&self) -> &[usize] {
        &self.degenerate
    }

    /// The part of the envelope value along `d` that rests on degenerate rows:
    /// Σ over [`Sensitivity::degenerate_rows`] of |zᵣ·((dA)x − db)ᵣ|. Those duals are known
    /// only to within their own size (the solver could not tell whether the row is active),
    /// so this is the uncertainty of [`Sensitivity::envelope`] along `d`; 0 when `d` moves
    /// no degenerate row. A sweep should claim agreement with finite differences only where
    /// it is small against the value.
    pub fn degenerate_share(&self, d: &ProgramDerivative) -> Result<f64, SensitivityError> {
        self.check(d)?;
        let dax = self.da_x(&d.a);
        Ok(self
            .degenerate
            .iter()
            .map(|&r| (self.z[r] * (dax[r] - d.b.get(r).copied().unwrap_or(0.0))).abs())
            .sum())
    }

    /// The status of the solution being differentiated (`AlmostOptimal` means reduced
    /// accuracy, and derivatives to match).
    pub fn status(&self) -> Status {
        self.status
    }

    /// ½xᵀ(dP)x over the stored upper triangle (off-diagonal entries count twice).
    fn quad(&self, dp: &[f64]) -> f64 {
        if dp.is_empty() {
            return 0.0;
        }
        entries(&self.p)
            .map(|(i, j, k)| {
                let w = if i == j { 0.5 } else { 1.0 };
                w * dp[k] * self.x[i] * self.x[j]
            })
            .sum()
    }

    /// (dA)x, of length m.
    fn da_x(&self, da: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.m];
        if da.is_empty() {
            return out;
        }
        for (r, j, k) in entries(&self.a) {
            out[r] += da[k] * self.x[j];
        }
        out
    }

    /// dp*/dθ by the envelope theorem: ½xᵀ(dP)x + (dq)ᵀx + zᵀ((dA)x − db).
    pub fn envelope(&self, d: &ProgramDerivative) -> Result<f64, SensitivityError> {
        self.check(d)?;
        let mut g = self.quad(&d.p);
        g += d.q.iter().zip(&self.x).map(|(a, b)| a * b).sum::<f64>();
        let dax = self.da_x(&d.a);
        for (r, (z, ax)) in self.z.iter().zip(&dax).enumerate() {
            g += z * (ax - d.b.get(r).copied().unwrap_or(0.0));
        }
        Ok(g)
    }

    fn check(&self, d: &ProgramDerivative) -> Result<(), SensitivityError> {
        d.check(self.p.nzval.len(), self.n, self.a.nzval.len(), self.m)
    }

    /// The derivative of the solution (and of the optimal objective) along `d`, from the
    /// differentiated KKT system. For several parameters, [`Sensitivity::differentiate_all`]
    /// factors once.
    pub fn differentiate(
        &self,
        d: &ProgramDerivative,
    ) -> Result<SolutionDerivative, SensitivityError> {
        let mut all = self.differentiate_all(std::slice::from_ref(d))?;
        all.pop().ok_or(SensitivityError::Singular {
            detail: "no result".into(),
        })
    }

    /// [`Sensitivity::differentiate`] along each of `ds`, with one numeric LU factorization.
    pub fn differentiate_all(
        &self,
        ds: &[ProgramDerivative],
    ) -> Result<Vec<SolutionDerivative>, SensitivityError> {
        for d in ds {
            self.check(d)?;
        }
        let mut numeric = NumericLu::<usize, f64>::new();
        let mut mem = MemBuffer::new(
            self.symbolic
                .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
        );
        let lu = self
            .symbolic
            .factorize_numeric_lu(
                &mut numeric,
                self.matrix.as_ref(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| SensitivityError::Singular {
                detail: format!("LU: {e:?}"),
            })?;
        ds.iter().map(|d| self.derivative(lu, d)).collect()
    }

    fn derivative(
        &self,
        lu: LuRef<'_, usize, f64>,
        d: &ProgramDerivative,
    ) -> Result<SolutionDerivative, SensitivityError> {
        let (n, m) = (self.n, self.m);
        // rhs = −[(dP)x + dq + (dA)ᵀz ; (dA)x − db].
        let mut rhs = vec![0.0; n + m];
        if !d.p.is_empty() {
            for (i, j, idx) in entries(&self.p) {
                rhs[i] -= d.p[idx] * self.x[j];
                if i != j {
                    rhs[j] -= d.p[idx] * self.x[i];
                }
            }
        }
        for (r, dq) in rhs.iter_mut().zip(&d.q) {
            *r -= dq;
        }
        if !d.a.is_empty() {
            for (r, j, idx) in entries(&self.a) {
                rhs[j] -= d.a[idx] * self.z[r];
            }
        }
        let dax = self.da_x(&d.a);
        for (r, (out, ax)) in rhs[n..].iter_mut().zip(&dax).enumerate() {
            *out = -(ax - d.b.get(r).copied().unwrap_or(0.0));
        }
        let sol = self.solve_refined(lu, &rhs)?;
        let (dx, dv) = sol.split_at(n);
        let mut dz = vec![0.0; m];
        let mut ds = vec![0.0; m];
        for (start, k, dmat) in &self.d_blocks {
            for i in 0..*k {
                let mut acc = 0.0;
                for j in 0..*k {
                    acc += dmat[i * k + j] * dv[start + j];
                }
                dz[start + i] = acc;
                ds[start + i] = acc - dv[start + i];
            }
        }
        // Px + q.
        let mut grad = self.q.clone();
        for (i, j, idx) in entries(&self.p) {
            grad[i] += self.p.nzval[idx] * self.x[j];
            if i != j {
                grad[j] += self.p.nzval[idx] * self.x[i];
            }
        }
        let objective = grad.iter().zip(dx).map(|(g, d)| g * d).sum::<f64>()
            + self.quad(&d.p)
            + d.q.iter().zip(&self.x).map(|(a, b)| a * b).sum::<f64>();
        let residual = self.residual(&sol, &rhs);
        Ok(SolutionDerivative {
            dx: dx.to_vec(),
            dz,
            ds,
            objective,
            residual,
        })
    }

    /// ‖M·y − rhs‖∞ / (1 + ‖rhs‖∞).
    fn residual(&self, y: &[f64], rhs: &[f64]) -> f64 {
        let r = self.residual_vector(y, rhs);
        let scale = 1.0 + rhs.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        r.iter().fold(0.0f64, |a, x| a.max(x.abs())) / scale
    }

    fn residual_vector(&self, y: &[f64], rhs: &[f64]) -> Vec<f64> {
        let mut r: Vec<f64> = rhs.iter().map(|x| -x).collect();
        for &(i, j, v) in &self.kkt {
            r[i] += v * y[j];
        }
        r
    }

    fn solve(&self, lu: LuRef<'_, usize, f64>, rhs: &[f64]) -> Vec<f64> {
        let mut col = faer::Mat::<f64>::from_fn(rhs.len(), 1, |i, _| rhs[i]);
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        lu.solve_in_place_with_conj(Conj::No, col.as_mut(), Par::Seq, MemStack::new(&mut mem));
        (0..rhs.len()).map(|i| col[(i, 0)]).collect()
    }

    /// LU solve with two steps of iterative refinement; a residual that stays large means the
    /// matrix is (numerically) singular.
    fn solve_refined(
        &self,
        lu: LuRef<'_, usize, f64>,
        rhs: &[f64],
    ) -> Result<Vec<f64>, SensitivityError> {
        let finite = |y: &[f64]| y.iter().all(|v| v.is_finite());
        let mut y = self.solve(lu, rhs);
        let mut res = self.residual(&y, rhs);
        for _ in 0..REFINE_STEPS {
            if !finite(&y) || res <= REFINED {
                break;
            }
            let r = self.residual_vector(&y, rhs);
            let corr = self.solve(lu, &r);
            let next: Vec<f64> = y.iter().zip(&corr).map(|(a, c)| a - c).collect();
            let next_res = self.residual(&next, rhs);
            if next_res.is_nan() || next_res >= res {
                break;
            }
            y = next;
            res = next_res;
        }
        if !finite(&y) {
            return Err(SensitivityError::Singular {
                detail: "the solve produced non-finite values".into(),
            });
        }
        if res > RESIDUAL_LIMIT {
            return Err(SensitivityError::Singular {
                detail: format!("relative residual {res:.2e} after refinement"),
            });
        }
        Ok(y)
    }
}
