//! Which constraints make a program infeasible, from Clarabel's certificate.
//!
//! When the primal is infeasible, Clarabel returns `z ∈ K*` with `Aᵀz = 0` and `bᵀz < 0`
//! (a Farkas certificate, Boyd & Vandenberghe 2004, §5.8). Rows with `z_i = 0` can be dropped
//! without restoring feasibility, so the rows with the largest entries are the ones in conflict.
//! Each row carries a [`RowOrigin`] (constraint tag, node): entries are summed per tag and the
//! nodes with significant entries are grouped into ranges, which the compiler turns into E0601
//! labels on the constraint spans.
//!
//! A certificate scales with the rows: multiplying row i by c divides a certificate's z_i by c.
//! With [`RowScale`] the weight of a row is `|z_i|·‖a_i‖₂`, which does not depend on how the
//! lowering scaled it.

use crate::cone::{Cone, ConeProgram, CscMatrix, RowOrigin};
use crate::program::RowTag;
use crate::solver::{Settings, Solver, SolverError};
use crate::sparse::TripletBuilder;
use std::collections::BTreeMap;
use std::fmt;

/// Nodes `first ..= last`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NodeRange {
    pub first: u32,
    pub last: u32,
}

/// One row tag's part in the certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct TagBlame {
    pub tag: RowTag,
    /// Sum of the row weights of this tag.
    pub weight: f64,
    /// `weight` over the total of all tags (0..1).
    pub share: f64,
    /// Rows of the tag above the threshold.
    pub rows: usize,
    /// Nodes of those rows, as maximal runs of consecutive nodes.
    pub nodes: Vec<NodeRange>,
    /// Some significant row of the tag is not tied to a node ([`RowOrigin::NO_NODE`]).
    pub untimed: bool,
}

/// The A and b to scale row weights by (see the module comment).
#[derive(Debug, Clone, Copy)]
pub struct RowScale<'a> {
    pub a: &'a CscMatrix,
    pub b: &'a [f64],
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertificateOptions {
    /// Rows whose weight is below `rel_threshold · max weight` are ignored (an interior-point
    /// certificate is never exactly zero on the rows that do not matter).
    pub rel_threshold: f64,
    /// Tags whose share of the total weight is below this are left out (the certificate of an
    /// interior-point method lies inside the set of certificates, so constraints that are not
    /// in conflict still get a little weight; see also [`minimal_certificate`]).
    pub min_share: f64,
}

impl Default for CertificateOptions {
    fn default() -> Self {
        CertificateOptions {
            rel_threshold: 1e-4,
            min_share: 1e-3,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum CertificateError {
    /// `z`, `row_origin` (and the scale's A and b) do not have one entry per row.
    Length { z: usize, rows: usize },
    /// The certificate has no finite nonzero entry.
    Empty,
}

impl fmt::Display for CertificateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CertificateError::Length { z, rows } => write!(
                f,
                "certificate has {z} entries but the program has {rows} rows"
            ),
            CertificateError::Empty => f.write_str("certificate is zero: nothing to rank"),
        }
    }
}

impl std::error::Error for CertificateError {}

/// Rank constraint tags by their share of the infeasibility certificate `z`, largest first
/// (ties by tag). Tags whose rows all fall below the threshold are left out.
pub fn rank_certificate(
    z: &[f64],
    row_origin: &[RowOrigin],
    scale: Option<RowScale<'_>>,
    options: &CertificateOptions,
) -> Result<Vec<TagBlame>, CertificateError> {
    let m = row_origin.len();
    if z.len() != m {
        return Err(CertificateError::Length {
            z: z.len(),
            rows: m,
        });
    }
    let mut weight: Vec<f64> = z
        .iter()
        .map(|v| if v.is_finite() { v.abs() } else { 0.0 })
        .collect();
    if let Some(RowScale { a, b }) = scale {
        if a.m != m || b.len() != m || a.colptr.len() != a.n + 1 {
            return Err(CertificateError::Length {
                z: z.len(),
                rows: a.m.min(b.len()),
            });
        }
        for (w, n) in weight.iter_mut().zip(row_norms(a, b)) {
            *w *= n;
        }
    }
    let max = weight.iter().copied().fold(0.0, f64::max);
    if max <= 0.0 {
        return Err(CertificateError::Empty);
    }
    let cut = options.rel_threshold.max(0.0) * max;

    struct Acc {
        weight: f64,
        rows: usize,
        nodes: Vec<u32>,
        untimed: bool,
    }
    let mut by_tag: BTreeMap<RowTag, Acc> = BTreeMap::new();
    for (w, o) in weight.iter().zip(row_origin) {
        if *w < cut || *w == 0.0 {
            continue;
        }
        let acc = by_tag.entry(o.tag).or_insert(Acc {
            weight: 0.0,
            rows: 0,
            nodes: Vec::new(),
            untimed: false,
        });
        acc.weight += w;
        acc.rows += 1;
        if o.node == RowOrigin::NO_NODE {
            acc.untimed = true;
        } else {
            acc.nodes.push(o.node);
        }
    }
    let total: f64 = by_tag.values().map(|a| a.weight).sum();
    let mut out: Vec<TagBlame> = by_tag
        .into_iter()
        .map(|(tag, mut acc)| {
            acc.nodes.sort_unstable();
            acc.nodes.dedup();
            TagBlame {
                tag,
                weight: acc.weight,
                share: acc.weight / total,
                rows: acc.rows,
                nodes: node_ranges(&acc.nodes),
                untimed: acc.untimed,
            }
        })
        .collect();
    out.retain(|t| t.share >= options.min_share);
    out.sort_by(|a, b| b.weight.total_cmp(&a.weight).then(a.tag.cmp(&b.tag)));
    Ok(out)
}

/// A sparse certificate of primal infeasibility: the solution of
///
/// ```text
///   minimize Σ wᵢ|zᵢ|   subject to   Aᵀz = 0,  bᵀz = −1,  z ∈ K*
/// ```
///
/// with `wᵢ = ‖aᵢ‖` ([`row_norms`]; a second-order block weighs its head by the largest norm of
/// its rows). An interior-point certificate spreads weight over every row that *could* join a
/// conflict; this one keeps only a cheapest conflicting set, in the spirit of an irreducible
/// infeasible subsystem (Chinneck 2008, ch. 6). Rows with `bᵢ = +∞` get `zᵢ = 0`.
///
/// The exponential cone's dual (SCS/Clarabel convention, `K_exp = {(x, y, w): y e^{x/y} ≤ w}`)
/// is `K_exp* = {(u, v, w): u < 0, −u e^{v/u} ≤ e·w} ∪ {(0, v, w): v, w ≥ 0}`, i.e.
/// `(u, v, w) ∈ K_exp* ⇔ (−v, −u, e·w) ∈ K_exp`; its `|u| = −u` and `|w| = w` are linear and
/// `|v|` gets an epigraph variable.
///
/// Returns `Ok(None)` when the program is feasible (the certificate program is then infeasible
/// or unbounded), or when the solve does not converge.
pub fn minimal_certificate(
    program: &ConeProgram,
    settings: &Settings,
) -> Result<Option<Vec<f64>>, SolverError> {
    let (a, b) = (&program.a, &program.b);
    let m = b.len();
    if a.m != m || a.colptr.len() != a.n + 1 {
        return Err(SolverError::BadProgram(format!(
            "A is {}×{}, b has {m} entries",
            a.m, a.n
        )));
    }
    let norms = row_norms(a, b);
    // Row ranges and cone of every block of the original program.
    let mut blocks = Vec::with_capacity(program.cones.len());
    let mut start = 0;
    for &c in &program.cones {
        blocks.push((c, start, start + c.dim()));
        start += c.dim();
    }
    if start != m {
        return Err(SolverError::BadProgram(format!(
            "cones cover {start} rows, A has {m}"
        )));
    }
    let free_rows: Vec<usize> = blocks
        .iter()
        .filter(|(c, ..)| matches!(c, Cone::Zero(_)))
        .flat_map(|&(_, lo, hi)| lo..hi)
        .filter(|&i| b[i].is_finite())
        .collect();
    let infinite = |lo: usize, hi: usize| b[lo..hi].iter().any(|v| !v.is_finite());
    // Exponential blocks with finite data, and the column of each one's |v| epigraph.
    let exp_blocks: Vec<usize> = blocks
        .iter()
        .filter(|(c, lo, hi)| matches!(c, Cone::Exponential) && !infinite(*lo, *hi))
        .map(|&(_, lo, _)| lo)
        .collect();
    let exp_aux = m + free_rows.len();
    let nvar = exp_aux + exp_blocks.len();

    let mut t = TripletBuilder::new(0, nvar);
    let mut rhs = Vec::new();
    let mut row = 0usize;
    let mut q = vec![0.0; nvar];
    // Zero cone: Aᵀz = 0, bᵀz = −1, zᵢ = 0 where bᵢ is infinite.
    for (j, w) in a.colptr.windows(2).enumerate() {
        for k in w[0]..w[1] {
            if let (Some(&i), Some(&v)) = (a.rowval.get(k), a.nzval.get(k)) {
                t.push(row + j, i, v);
            }
        }
    }
    row += a.n;
    rhs.resize(row, 0.0);
    for (i, &bi) in b.iter().enumerate() {
        if bi.is_finite() {
            t.push(row, i, bi);
        }
    }
    rhs.push(-1.0);
    row += 1;
    for &(c, lo, hi) in &blocks {
        let forced = match c {
            Cone::SecondOrder(_) | Cone::Exponential => infinite(lo, hi),
            _ => false,
        };
        for (i, bi) in b.iter().enumerate().take(hi).skip(lo) {
            if forced || !bi.is_finite() {
                t.push(row, i, 1.0);
                rhs.push(0.0);
                row += 1;
            }
        }
    }
    let zero_rows = row;
    // Nonnegative cone: zᵢ ≥ 0 on ℝ₊ rows; tⱼ ≥ |zᵢ| on free rows.
    for &(c, lo, hi) in &blocks {
        if let Cone::Nonnegative(_) = c {
            for i in (lo..hi).filter(|&i| b[i].is_finite()) {
                t.push(row, i, -1.0);
                rhs.push(0.0);
                q[i] = norms[i];
                row += 1;
            }
        }
    }
    for (j, &i) in free_rows.iter().enumerate() {
        t.push(row, i, 1.0);
        t.push(row, m + j, -1.0);
        t.push(row + 1, i, -1.0);
        t.push(row + 1, m + j, -1.0);
        rhs.extend([0.0, 0.0]);
        q[m + j] = norms[i];
        row += 2;
    }
    // The exponential blocks' |v| ≤ t.
    for (j, &lo) in exp_blocks.iter().enumerate() {
        let v = lo + 1;
        t.push(row, v, 1.0);
        t.push(row, exp_aux + j, -1.0);
        t.push(row + 1, v, -1.0);
        t.push(row + 1, exp_aux + j, -1.0);
        rhs.extend([0.0, 0.0]);
        q[exp_aux + j] = norms[v];
        row += 2;
    }
    let nonneg_rows = row - zero_rows;
    // Second-order cones are self-dual: z block ∈ SOC.
    let mut cones = vec![Cone::Zero(zero_rows), Cone::Nonnegative(nonneg_rows)];
    for &(c, lo, hi) in &blocks {
        if let Cone::SecondOrder(d) = c {
            if infinite(lo, hi) {
                continue;
            }
            for i in lo..hi {
                t.push(row + i - lo, i, -1.0);
            }
            rhs.extend(std::iter::repeat_n(0.0, d));
            q[lo] = norms[lo..hi].iter().copied().fold(0.0, f64::max);
            cones.push(Cone::SecondOrder(d));
            row += d;
        }
    }
    // Exponential cones: (−v, −u, e·w) ∈ K_exp, weighted by −u and w.
    for &lo in &exp_blocks {
        let (u, v, w) = (lo, lo + 1, lo + 2);
        t.push(row, v, 1.0);
        t.push(row + 1, u, 1.0);
        t.push(row + 2, w, -std::f64::consts::E);
        rhs.extend([0.0, 0.0, 0.0]);
        q[u] = -norms[u];
        q[w] = norms[w];
        cones.push(Cone::Exponential);
        row += 3;
    }
    t.resize(row, nvar);
    let (ta, _) = t
        .build()
        .map_err(|e| SolverError::BadProgram(e.to_string()))?;
    let dual = ConeProgram {
        n: nvar,
        p: CscMatrix {
            m: nvar,
            n: nvar,
            colptr: vec![0; nvar + 1],
            rowval: Vec::new(),
            nzval: Vec::new(),
        },
        q,
        a: ta,
        b: rhs,
        cones: cones.into_iter().filter(|c| c.dim() > 0).collect(),
        row_origin: Vec::new(),
    };
    let sol = Solver::new(&dual, settings)?.solve();
    Ok(sol.status.has_solution().then(|| sol.x[..m].to_vec()))
}

/// What a Farkas certificate proves, after [`check_farkas`] moved it into the dual cone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FarkasCheck {
    /// `bᵀz` (negative for a certificate).
    pub btz: f64,
    /// `‖Aᵀz‖₂`.
    pub residual: f64,
    /// `−bᵀz / ‖Aᵀz‖₂`: no `x` with `‖x‖₂ < radius` has `b − Ax ∈ K` (+∞ for an exact
    /// certificate, 0 when `bᵀz ≥ 0`).
    pub radius: f64,
}

/// Checks a certificate of primal infeasibility without trusting the solver: `z` is first moved
/// into the dual cone `K*` (nonnegative parts clipped, second-order blocks projected,
/// exponential blocks raised in `w` until they are dual-feasible, rows with `b = +∞` zeroed),
/// then for every `x` with `s = b − Ax ∈ K`, `0 ≤ zᵀs = bᵀz − (Aᵀz)ᵀx ≤ bᵀz + ‖Aᵀz‖‖x‖`,
/// so no such `x` lies within [`FarkasCheck::radius`] (Boyd & Vandenberghe 2004, §5.8.1).
/// `None` when the lengths do not match the program.
pub fn check_farkas(program: &ConeProgram, z: &[f64]) -> Option<FarkasCheck> {
    let (a, b) = (&program.a, &program.b);
    let m = b.len();
    if z.len() != m || a.m != m || a.colptr.len() != a.n + 1 {
        return None;
    }
    let mut y: Vec<f64> = z
        .iter()
        .zip(b)
        .map(|(&v, &bi)| {
            if bi.is_finite() && v.is_finite() {
                v
            } else {
                0.0
            }
        })
        .collect();
    let mut lo = 0;
    for &c in &program.cones {
        let hi = lo + c.dim();
        if hi > m {
            return None;
        }
        let block = &mut y[lo..hi];
        match c {
            Cone::Zero(_) => {}
            Cone::Nonnegative(_) => block.iter_mut().for_each(|v| *v = v.max(0.0)),
            Cone::SecondOrder(_) => project_soc(block),
            Cone::Exponential => {
                let (u, v, w) = (block[0].min(0.0), block[1], block[2]);
                if u < 0.0 {
                    // −u e^{v/u} ≤ e·w
                    block[0] = u;
                    block[2] = w.max(-u * (v / u - 1.0).exp());
                } else {
                    block[0] = 0.0;
                    block[1] = v.max(0.0);
                    block[2] = w.max(0.0);
                }
            }
        }
        lo = hi;
    }
    if lo != m {
        return None;
    }
    let btz: f64 = b.iter().zip(&y).map(|(bi, yi)| bi * yi).sum();
    let mut norm2 = 0.0;
    for w in a.colptr.windows(2) {
        let mut r = 0.0;
        for k in w[0]..w[1] {
            if let (Some(&i), Some(&v)) = (a.rowval.get(k), a.nzval.get(k)) {
                r += v * y.get(i).copied().unwrap_or(0.0);
            }
        }
        norm2 += r * r;
    }
    let residual = norm2.sqrt();
    let radius = if btz.is_nan() || btz >= 0.0 || !residual.is_finite() {
        0.0
    } else if residual == 0.0 {
        f64::INFINITY
    } else {
        -btz / residual
    };
    Some(FarkasCheck {
        btz,
        residual,
        radius,
    })
}

/// Euclidean projection onto the second-order cone `{(t, x): ‖x‖ ≤ t}`.
fn project_soc(block: &mut [f64]) {
    let Some((t, x)) = block.split_first_mut() else {
        return;
    };
    let nx = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    if nx <= *t {
        return;
    }
    if nx <= -*t {
        *t = 0.0;
        x.iter_mut().for_each(|v| *v = 0.0);
        return;
    }
    let a = 0.5 * (*t + nx);
    *t = a;
    x.iter_mut().for_each(|v| *v *= a / nx);
}

/// `‖a_i‖₂` per row of A, or `|b_i|` for a row of A that is empty (`0 ≤ b_i`), or 1 if both
/// vanish: the factor that makes a certificate entry independent of the row's scaling.
pub fn row_norms(a: &CscMatrix, b: &[f64]) -> Vec<f64> {
    let m = b.len();
    let mut norm2 = vec![0.0; m];
    for w in a.colptr.windows(2) {
        for k in w[0]..w[1] {
            if let (Some(&r), Some(&v)) = (a.rowval.get(k), a.nzval.get(k)) {
                if r < m && v.is_finite() {
                    norm2[r] += v * v;
                }
            }
        }
    }
    norm2
        .iter()
        .zip(b)
        .map(|(&n2, &bi)| {
            if n2 > 0.0 {
                n2.sqrt()
            } else if bi.is_finite() && bi != 0.0 {
                bi.abs()
            } else {
                1.0
            }
        })
        .collect()
}

/// Maximal runs of consecutive values of a sorted, deduplicated list.
pub fn node_ranges(sorted: &[u32]) -> Vec<NodeRange> {
    let mut out: Vec<NodeRange> = Vec::new();
    for &n in sorted {
        match out.last_mut() {
            Some(r) if r.last.checked_add(1) == Some(n) => r.last = n,
            _ => out.push(NodeRange { first: n, last: n }),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cone::{Cone, ConeProgram};
    use crate::solver::{solve_once, Settings, Status};
    use crate::sparse::TripletBuilder;

    const DYNAMICS: RowTag = RowTag::Dynamics(Some(0));
    const INITIAL: RowTag = RowTag::Constraint(0);
    const FINAL: RowTag = RowTag::Constraint(1);
    const LOOSE: RowTag = RowTag::Constraint(2);

    /// A row of user constraint `c` at `node`.
    fn at(c: usize, node: u32) -> RowOrigin {
        RowOrigin {
            tag: RowTag::Constraint(c),
            node,
        }
    }

    /// x_0 = 0, x_{k+1} = x_k + 1 (k = 0..4), x_5 ≤ 2, and a loose bound x_k ≥ −100:
    /// the first three are in conflict (x_5 = 5), the bound is not.
    fn chain(row_scale: f64) -> ConeProgram {
        let n = 6;
        let mut a = TripletBuilder::new(0, n);
        let mut b = Vec::new();
        let mut origin = Vec::new();
        let mut row = 0;
        let mut push_row = |coefs: &[(usize, f64)], rhs: f64, tag: RowTag, node: u32| {
            for &(j, v) in coefs {
                a.push(row, j, v);
            }
            b.push(rhs);
            origin.push(RowOrigin { tag, node });
            row += 1;
        };
        // Zero cone: initial, dynamics.
        push_row(&[(0, 1.0)], 0.0, INITIAL, 0);
        for k in 0..5 {
            // s = b − Ax = 0 with Ax = x_{k+1} − x_k, b = 1; scaled rows change nothing.
            push_row(
                &[(k + 1, row_scale), (k, -row_scale)],
                row_scale,
                DYNAMICS,
                k as u32,
            );
        }
        // Nonnegative: x_5 ≤ 2, −x_k ≤ 100.
        push_row(&[(5, 1.0)], 2.0, FINAL, 5);
        for k in 0..6 {
            push_row(&[(k, -1.0)], 100.0, LOOSE, k as u32);
        }
        let m = b.len();
        a.resize(m, n);
        let (a, _) = a.build().unwrap();
        ConeProgram {
            n,
            p: TripletBuilder::new(n, n).build().unwrap().0,
            q: vec![0.0; n],
            a,
            b,
            cones: vec![Cone::Zero(6), Cone::Nonnegative(7)],
            row_origin: origin,
        }
    }

    #[test]
    fn names_the_conflicting_constraints_and_nodes() {
        for scale in [1.0, 1e3] {
            let prog = chain(scale);
            let sol = solve_once(&prog, &Settings::default()).unwrap();
            assert_eq!(sol.status, Status::Infeasible);
            let scaled = RowScale {
                a: &prog.a,
                b: &prog.b,
            };
            let ranked = rank_certificate(
                &sol.z,
                &prog.row_origin,
                Some(scaled),
                &CertificateOptions::default(),
            )
            .unwrap();
            let tags: Vec<RowTag> = ranked.iter().map(|t| t.tag).collect();
            assert_eq!(tags.len(), 3, "{ranked:?}");
            assert!(!tags.contains(&LOOSE), "{ranked:?}");
            let dynamics = ranked.iter().find(|t| t.tag == DYNAMICS).unwrap();
            assert_eq!(dynamics.nodes, vec![NodeRange { first: 0, last: 4 }]);
            assert_eq!(dynamics.rows, 5);
            let fin = ranked.iter().find(|t| t.tag == FINAL).unwrap();
            assert_eq!(fin.nodes, vec![NodeRange { first: 5, last: 5 }]);
            let total: f64 = ranked.iter().map(|t| t.share).sum();
            assert!(total > 0.99 && total <= 1.0 + 1e-12, "{total}");
            // With unit row scaling every row of the chain carries the same |z|: dynamics,
            // with 5 rows, ranks first.
            assert_eq!(ranked[0].tag, DYNAMICS, "{ranked:?}");
        }
    }

    #[test]
    fn minimal_certificate_drops_the_loose_bound() {
        let prog = chain(1.0);
        let z = minimal_certificate(&prog, &Settings::default())
            .unwrap()
            .expect("the chain is infeasible");
        // It is a certificate: Aᵀz ≈ 0, bᵀz ≈ −1, z ≥ 0 on the ℝ₊ rows.
        let mut atz = vec![0.0; prog.n];
        for (j, w) in prog.a.colptr.windows(2).enumerate() {
            for k in w[0]..w[1] {
                atz[j] += prog.a.nzval[k] * z[prog.a.rowval[k]];
            }
        }
        assert!(atz.iter().all(|v| v.abs() < 1e-7), "{atz:?}");
        let btz: f64 = prog.b.iter().zip(&z).map(|(b, z)| b * z).sum();
        assert!((btz + 1.0).abs() < 1e-7, "{btz}");
        assert!(z[6..].iter().all(|&v| v > -1e-9));
        let options = CertificateOptions {
            rel_threshold: 1e-5,
            min_share: 0.0,
        };
        let ranked = rank_certificate(&z, &prog.row_origin, None, &options).unwrap();
        let tags: Vec<RowTag> = ranked.iter().map(|t| t.tag).collect();
        assert_eq!(tags.len(), 3, "{ranked:?}");
        assert!(!tags.contains(&LOOSE));
        // The conflict is x_5 = 5 against x_5 ≤ 2: every entry is 1/3 in magnitude.
        assert!(
            z[..7].iter().all(|v| (v.abs() - 1.0 / 3.0).abs() < 1e-6),
            "{z:?}"
        );
        // A feasible program has no certificate.
        let mut feasible = prog.clone();
        feasible.b[6] = 10.0;
        assert_eq!(
            minimal_certificate(&feasible, &Settings::default()),
            Ok(None)
        );
    }

    #[test]
    fn minimal_certificate_with_a_second_order_cone() {
        // x ≥ 2 (tag 1), y ≥ −10 (tag 5, loose) and ‖(x, y)‖ ≤ 1 (tag 2), with s = b − Ax:
        // row 0: s = −2 + x; row 1: s = 10 + y; rows 2..5: s = (1, x, y) ∈ SOC(3).
        let mut a = TripletBuilder::new(5, 2);
        a.push(0, 0, -1.0);
        a.push(1, 1, -1.0);
        a.push(3, 0, -1.0);
        a.push(4, 1, -1.0);
        let (a, _) = a.build().unwrap();
        let prog = ConeProgram {
            n: 2,
            p: TripletBuilder::new(2, 2).build().unwrap().0,
            q: vec![0.0, 0.0],
            a,
            b: vec![-2.0, 10.0, 1.0, 0.0, 0.0],
            cones: vec![Cone::Nonnegative(2), Cone::SecondOrder(3)],
            row_origin: [(1, 0), (5, 0), (2, 3), (2, 3), (2, 3)]
                .iter()
                .map(|&(c, node)| at(c, node))
                .collect(),
        };
        assert_eq!(
            solve_once(&prog, &Settings::default()).unwrap().status,
            Status::Infeasible
        );
        let z = minimal_certificate(&prog, &Settings::default())
            .unwrap()
            .unwrap();
        let options = CertificateOptions {
            rel_threshold: 1e-5,
            min_share: 0.0,
        };
        let ranked = rank_certificate(&z, &prog.row_origin, None, &options).unwrap();
        let tags: Vec<RowTag> = ranked.iter().map(|t| t.tag).collect();
        assert_eq!(tags.len(), 2, "{ranked:?}");
        assert!(tags.contains(&RowTag::Constraint(1)) && tags.contains(&RowTag::Constraint(2)));
        assert_eq!(
            ranked
                .iter()
                .find(|t| t.tag == RowTag::Constraint(2))
                .unwrap()
                .nodes,
            vec![NodeRange { first: 3, last: 3 }]
        );
    }

    /// `σ ≥ e^{−z}` (tag 2, exponential cone), `σ ≤ 0.1` (tag 1), `z ≤ 1` (tag 3) and a loose
    /// `z ≥ −50` (tag 4): e^{−1} > 0.1, so the first three conflict. Variables (z, σ); rows
    /// s = b − Ax: (−z, 1, σ) ∈ K_exp, 0.1 − σ ≥ 0, 1 − z ≥ 0, 50 + z ≥ 0.
    fn exponential_program(cap: f64) -> ConeProgram {
        let mut a = TripletBuilder::new(6, 2);
        a.push(0, 1, 1.0);
        a.push(1, 0, 1.0);
        a.push(2, 0, -1.0);
        a.push(3, 0, 1.0);
        a.push(5, 1, -1.0);
        let (a, _) = a.build().unwrap();
        ConeProgram {
            n: 2,
            p: CscMatrix::zeros(2, 2),
            q: vec![0.0, 1.0],
            a,
            // rows 0..3: nonnegative (σ ≤ cap, z ≤ 1, z ≥ −50); rows 3..6: (−z, 1, σ) ∈ K_exp
            b: vec![cap, 1.0, 50.0, 0.0, 1.0, 0.0],
            cones: vec![Cone::Nonnegative(3), Cone::Exponential],
            row_origin: [(1, 0), (3, 0), (4, 0), (2, 0), (2, 0), (2, 0)]
                .iter()
                .map(|&(c, node)| at(c, node))
                .collect(),
        }
    }

    #[test]
    fn exponential_cone_certificates_are_checked_and_minimized() {
        let prog = exponential_program(0.1);
        let sol = solve_once(&prog, &Settings::default()).unwrap();
        assert!(sol.status.is_infeasible(), "{:?}", sol.status);
        let check = check_farkas(&prog, &sol.z).unwrap();
        assert!(check.btz < 0.0 && check.radius > 1e6, "{check:?}");
        let z = minimal_certificate(&prog, &Settings::default())
            .unwrap()
            .expect("infeasible");
        let check = check_farkas(&prog, &z).unwrap();
        assert!(check.radius > 1e6, "{check:?}");
        let options = CertificateOptions {
            rel_threshold: 1e-5,
            min_share: 1e-4,
        };
        let ranked = rank_certificate(&z, &prog.row_origin, None, &options).unwrap();
        let tags: Vec<RowTag> = ranked.iter().map(|t| t.tag).collect();
        assert!(
            [1, 2, 3]
                .map(RowTag::Constraint)
                .iter()
                .all(|t| tags.contains(t)),
            "{ranked:?}"
        );
        assert!(!tags.contains(&RowTag::Constraint(4)), "{ranked:?}");
        // Feasible with σ ≤ 0.5 (e^{−1} = 0.37): no certificate, and the optimal dual point
        // (Aᵀz = −q) rules out only a ball smaller than the feasible point (1, e^{−1}).
        let feasible = exponential_program(0.5);
        let sol = solve_once(&feasible, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal);
        assert!((sol.x[1] - (-1f64).exp()).abs() < 1e-6, "{:?}", sol.x);
        assert_eq!(
            minimal_certificate(&feasible, &Settings::default()),
            Ok(None)
        );
        let check = check_farkas(&feasible, &sol.z).unwrap();
        assert!(check.radius < 1.0, "{check:?}");
    }

    #[test]
    fn a_weak_certificate_proves_infeasibility_only_nearby() {
        // x ≤ −1 and x ≥ 1: z = (1, 1) is exact; z = (1, 1.1) leaves Aᵀz = 0.1 and
        // bᵀz = −2.1, so it rules out only |x| < 21.
        let mut a = TripletBuilder::new(2, 1);
        a.push(0, 0, 1.0);
        a.push(1, 0, -1.0);
        let prog = ConeProgram {
            n: 1,
            p: CscMatrix::zeros(1, 1),
            q: vec![0.0],
            a: a.build().unwrap().0,
            b: vec![-1.0, -1.0],
            cones: vec![Cone::Nonnegative(2)],
            row_origin: vec![at(0, 0); 2],
        };
        assert_eq!(
            check_farkas(&prog, &[1.0, 1.0]).unwrap().radius,
            f64::INFINITY
        );
        let weak = check_farkas(&prog, &[1.0, 1.1]).unwrap();
        assert!((weak.radius - 21.0).abs() < 1e-9, "{weak:?}");
        // A negative entry on a ℝ₊ row is clipped before anything is claimed.
        assert_eq!(check_farkas(&prog, &[-1.0, -1.0]).unwrap().radius, 0.0);
        assert!(check_farkas(&prog, &[1.0]).is_none());
    }

    #[test]
    fn hand_made_certificate() {
        let origin: Vec<RowOrigin> = [
            (7, 2),
            (7, 3),
            (7, 4),
            (7, 9),
            (1, RowOrigin::NO_NODE),
            (4, 0),
        ]
        .iter()
        .map(|&(c, node)| at(c, node))
        .collect();
        let z = [1.0, -2.0, 1.0, 0.5, 10.0, 1e-9];
        let r = rank_certificate(&z, &origin, None, &CertificateOptions::default()).unwrap();
        assert_eq!(r.len(), 2, "tag 4 is below the threshold: {r:?}");
        assert_eq!(r[0].tag, RowTag::Constraint(1));
        assert!(r[0].untimed && r[0].nodes.is_empty());
        assert_eq!(r[1].tag, RowTag::Constraint(7));
        assert_eq!(
            r[1].nodes,
            vec![
                NodeRange { first: 2, last: 4 },
                NodeRange { first: 9, last: 9 }
            ]
        );
        assert!((r[1].weight - 4.5).abs() < 1e-15);
        assert!((r[0].share - 10.0 / 14.5).abs() < 1e-15);
    }

    #[test]
    fn errors() {
        let o = [at(0, 0)];
        assert_eq!(
            rank_certificate(&[1.0, 2.0], &o, None, &CertificateOptions::default()),
            Err(CertificateError::Length { z: 2, rows: 1 })
        );
        assert_eq!(
            rank_certificate(&[0.0], &o, None, &CertificateOptions::default()),
            Err(CertificateError::Empty)
        );
        assert_eq!(
            rank_certificate(&[f64::NAN], &o, None, &CertificateOptions::default()),
            Err(CertificateError::Empty)
        );
    }

    #[test]
    fn ranges() {
        assert_eq!(node_ranges(&[]), vec![]);
        assert_eq!(
            node_ranges(&[0, 1, 2, 5, 7, 8, u32::MAX - 1]),
            vec![
                NodeRange { first: 0, last: 2 },
                NodeRange { first: 5, last: 5 },
                NodeRange { first: 7, last: 8 },
                NodeRange {
                    first: u32::MAX - 1,
                    last: u32::MAX - 1
                },
            ]
        );
    }
}
