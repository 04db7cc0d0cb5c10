//! Triplet (COO) collection and CSC assembly for lowering.
//!
//! Lowering pushes `(row, col, value)` triplets — explicit zeros included, since a coefficient
//! that is zero for one tf may not be for the next — and builds a [`CscMatrix`] once. The
//! returned [`Pattern`] maps every pushed triplet to its slot in `nzval`, so a later pass that
//! pushes the same triplets in the same order refills the values without sorting:
//! `nzval[slot[k]] += v_k` after zeroing (duplicates are summed, as at build time).

use crate::cone::CscMatrix;
use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub enum SparseError {
    /// A triplet outside the matrix.
    OutOfRange {
        index: usize,
        row: usize,
        col: usize,
        m: usize,
        n: usize,
    },
    /// A refill with a different number of values than the build.
    PatternMismatch { expected: usize, found: usize },
    /// A refill target whose `nzval` does not have the pattern's number of slots.
    WrongNnz { expected: usize, found: usize },
}

impl fmt::Display for SparseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SparseError::OutOfRange {
                index,
                row,
                col,
                m,
                n,
            } => write!(
                f,
                "triplet {index} at ({row}, {col}) lies outside a {m}×{n} matrix"
            ),
            SparseError::PatternMismatch { expected, found } => write!(
                f,
                "refill does not match the pattern: expected {expected} triplets, found {found}"
            ),
            SparseError::WrongNnz { expected, found } => {
                write!(
                    f,
                    "matrix has {found} stored entries, pattern has {expected}"
                )
            }
        }
    }
}

impl std::error::Error for SparseError {}

/// Collects triplets of an `m × n` matrix.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TripletBuilder {
    m: usize,
    n: usize,
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl TripletBuilder {
    pub fn new(m: usize, n: usize) -> TripletBuilder {
        TripletBuilder {
            m,
            n,
            ..Default::default()
        }
    }

    pub fn with_capacity(m: usize, n: usize, nnz: usize) -> TripletBuilder {
        TripletBuilder {
            m,
            n,
            rows: Vec::with_capacity(nnz),
            cols: Vec::with_capacity(nnz),
            vals: Vec::with_capacity(nnz),
        }
    }

    /// Append one triplet (a zero value is kept as an explicit entry); returns its index `k`.
    /// Range is checked by [`TripletBuilder::build`].
    pub fn push(&mut self, row: usize, col: usize, value: f64) -> usize {
        self.rows.push(row);
        self.cols.push(col);
        self.vals.push(value);
        self.vals.len() - 1
    }

    /// Grow the matrix (e.g. rows appended while lowering); never shrinks.
    pub fn resize(&mut self, m: usize, n: usize) {
        self.m = self.m.max(m);
        self.n = self.n.max(n);
    }

    /// Assemble the CSC matrix: columns in order, rows sorted within a column, duplicates
    /// summed, explicit zeros kept. Counting sorts, O(nnz + m + n).
    pub fn build(&self) -> Result<(CscMatrix, Pattern), SparseError> {
        let (m, n, len) = (self.m, self.n, self.vals.len());
        for k in 0..len {
            if self.rows[k] >= m || self.cols[k] >= n {
                return Err(SparseError::OutOfRange {
                    index: k,
                    row: self.rows[k],
                    col: self.cols[k],
                    m,
                    n,
                });
            }
        }
        // Pass 1: order triplets by row (stable counting sort).
        let by_row = counting_order(&self.rows, m, (0..len).collect::<Vec<_>>().into_iter());
        // Pass 2: stable counting sort of that order by column → (col, row) lexicographic.
        let order = counting_order(&self.cols, n, by_row.into_iter());

        let mut colptr = vec![0usize; n + 1];
        let mut rowval = Vec::with_capacity(len);
        let mut nzval = Vec::with_capacity(len);
        let mut slot = vec![0usize; len];
        let mut last: Option<(usize, usize)> = None;
        for &k in &order {
            let (r, c) = (self.rows[k], self.cols[k]);
            if last == Some((r, c)) {
                let s = nzval.len() - 1;
                nzval[s] += self.vals[k];
                slot[k] = s;
            } else {
                rowval.push(r);
                nzval.push(self.vals[k]);
                colptr[c + 1] += 1;
                slot[k] = nzval.len() - 1;
                last = Some((r, c));
            }
        }
        for j in 0..n {
            colptr[j + 1] += colptr[j];
        }
        let nnz = nzval.len();
        Ok((
            CscMatrix {
                m,
                n,
                colptr,
                rowval,
                nzval,
            },
            Pattern { m, n, nnz, slot },
        ))
    }
}

/// Stable counting sort of the indices yielded by `idx` by `key[idx]` (keys < `buckets`).
fn counting_order(key: &[usize], buckets: usize, idx: impl Iterator<Item = usize>) -> Vec<usize> {
    let idx: Vec<usize> = idx.collect();
    let mut start = vec![0usize; buckets + 1];
    for &k in &idx {
        start[key[k] + 1] += 1;
    }
    for b in 0..buckets {
        start[b + 1] += start[b];
    }
    let mut out = vec![0usize; idx.len()];
    for &k in &idx {
        let b = key[k];
        out[start[b]] = k;
        start[b] += 1;
    }
    out
}

/// Where each pushed triplet landed in `nzval`; built by [`TripletBuilder::build`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    pub m: usize,
    pub n: usize,
    /// Stored entries of the CSC matrix.
    pub nnz: usize,
    /// `slot[k]` is the `nzval` index of the k-th pushed triplet.
    pub slot: Vec<usize>,
}

impl Pattern {
    /// Number of triplets the pattern was built from.
    pub fn len(&self) -> usize {
        self.slot.len()
    }

    pub fn is_empty(&self) -> bool {
        self.slot.is_empty()
    }

    /// Overwrite `nzval` from triplet values given in push order (duplicates summed). Only the
    /// count is checked: the caller guarantees the same coordinates in the same order.
    pub fn refill(&self, values: &[f64], nzval: &mut [f64]) -> Result<(), SparseError> {
        if values.len() != self.slot.len() {
            return Err(SparseError::PatternMismatch {
                expected: self.slot.len(),
                found: values.len(),
            });
        }
        if nzval.len() != self.nnz {
            return Err(SparseError::WrongNnz {
                expected: self.nnz,
                found: nzval.len(),
            });
        }
        nzval.fill(0.0);
        for (&s, &v) in self.slot.iter().zip(values) {
            nzval[s] += v;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense(a: &CscMatrix) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; a.n]; a.m];
        for (j, w) in a.colptr.windows(2).enumerate() {
            for k in w[0]..w[1] {
                d[a.rowval[k]][j] += a.nzval[k];
            }
        }
        d
    }

    #[test]
    fn builds_sorted_csc_with_duplicates_and_zeros() {
        let mut b = TripletBuilder::new(3, 3);
        b.push(2, 0, 1.0);
        b.push(0, 2, 2.0);
        b.push(0, 0, 3.0);
        b.push(2, 0, 4.0); // duplicate of the first
        b.push(1, 1, 0.0); // explicit zero
        b.push(1, 0, -1.0);
        let (a, p) = b.build().unwrap();
        assert_eq!(a.colptr, vec![0, 3, 4, 5]);
        assert_eq!(a.rowval, vec![0, 1, 2, 1, 0]);
        assert_eq!(a.nzval, vec![3.0, -1.0, 5.0, 0.0, 2.0]);
        assert_eq!(p.slot, vec![2, 4, 0, 2, 3, 1]);
        assert_eq!(p.nnz, 5);
        assert_eq!(
            dense(&a),
            vec![
                vec![3.0, 0.0, 2.0],
                vec![-1.0, 0.0, 0.0],
                vec![5.0, 0.0, 0.0]
            ]
        );
    }

    #[test]
    fn refill_matches_a_fresh_build() {
        // A pseudo-random pattern with repeats.
        let mut b = TripletBuilder::new(7, 5);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as usize
        };
        let coords: Vec<(usize, usize)> = (0..60).map(|_| (next() % 7, next() % 5)).collect();
        for (k, &(i, j)) in coords.iter().enumerate() {
            b.push(i, j, k as f64);
        }
        let (mut a, pattern) = b.build().unwrap();
        let mut again = TripletBuilder::new(7, 5);
        let values: Vec<f64> = (0..coords.len()).map(|k| (k * k) as f64 - 3.0).collect();
        for (&(i, j), &v) in coords.iter().zip(&values) {
            again.push(i, j, v);
        }
        pattern.refill(&values, &mut a.nzval).unwrap();
        let (fresh, _) = again.build().unwrap();
        assert_eq!(a, fresh);
        assert!(matches!(
            pattern.refill(&[1.0], &mut a.nzval),
            Err(SparseError::PatternMismatch { .. })
        ));
        assert!(matches!(
            pattern.refill(&values, &mut a.nzval[1..]),
            Err(SparseError::WrongNnz { .. })
        ));
    }

    #[test]
    fn out_of_range_is_an_error() {
        let mut b = TripletBuilder::new(2, 2);
        b.push(0, 0, 1.0);
        b.push(2, 1, 1.0);
        assert_eq!(
            b.build(),
            Err(SparseError::OutOfRange {
                index: 1,
                row: 2,
                col: 1,
                m: 2,
                n: 2
            })
        );
        b.resize(3, 2);
        assert!(b.build().is_ok());
    }

    proptest::proptest! {
        /// The CSC matrix equals the dense sum of the triplets, is sorted, and keeps every
        /// coordinate pushed (zeros too).
        #[test]
        fn build_equals_dense_sum(
            m in 1usize..8,
            n in 1usize..8,
            raw in proptest::collection::vec((0usize..64, 0usize..64, -3i32..4), 0..80),
        ) {
            let mut b = TripletBuilder::new(m, n);
            let mut want = vec![vec![0.0; n]; m];
            let mut present = vec![vec![false; n]; m];
            for &(i, j, v) in &raw {
                let (i, j) = (i % m, j % n);
                b.push(i, j, f64::from(v));
                want[i][j] += f64::from(v);
                present[i][j] = true;
            }
            let (a, p) = b.build().unwrap();
            proptest::prop_assert_eq!(dense(&a), want);
            let stored: usize = present.iter().flatten().filter(|&&x| x).count();
            proptest::prop_assert_eq!(a.nzval.len(), stored);
            for w in a.colptr.windows(2) {
                proptest::prop_assert!(a.rowval[w[0]..w[1]].windows(2).all(|r| r[0] < r[1]));
            }
            proptest::prop_assert_eq!(p.len(), raw.len());
        }
    }

    #[test]
    fn empty_matrix() {
        let (a, p) = TripletBuilder::new(0, 4).build().unwrap();
        assert_eq!(a.colptr, vec![0; 5]);
        assert!(a.rowval.is_empty() && p.is_empty());
    }
}
