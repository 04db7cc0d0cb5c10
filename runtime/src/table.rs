//! Tabulated functions of one scalar: the numbers behind a `table` item of the language
//! (LANGUAGE.md §7), shared by the compiler's reference evaluator and the tapes.
//!
//! Terminology:
//! - A [`Table`] has strictly increasing, finite *keys* `k_0 < … < k_{n−1}` and one *row* of
//!   `width` values per key (row-major: row `i` is `values[i·width .. (i+1)·width]`); a *column*
//!   is one component of the rows.
//! - [`Hold::Linear`]: linear between consecutive keys; [`Hold::Zero`]: the value of row `i` from
//!   `k_i` up to `k_{i+1}` (piecewise constant, right-continuous). Both are clamped outside the
//!   keys: the first row below `k_0`, the last at and above `k_{n−1}`.
//! - The *slope* is the derivative in the argument. It is the one-sided derivative from the
//!   right everywhere, so at a breakpoint `k_i` it is the slope of the segment that starts
//!   there (0 at and past the last key, where the table is clamped); under `hold = zero` it is
//!   0 everywhere (the steps have no derivative that a linearization could use).
//!
//! Architecture invariant: [`Table::value`] and [`Table::slope`] never panic and never allocate;
//! a deserialized table is validated like a constructed one.

use serde::{Deserialize, Serialize};

/// Between rows: linear, or the earlier row's value (`hold = zero`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Hold {
    Linear,
    Zero,
}

/// Why table data is not a table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TableError {
    /// No rows, or rows of no values.
    Empty,
    /// `values.len()` is not `keys.len() × width`.
    Ragged,
    /// Key `index` is not finite or not greater than the key before it.
    Keys { index: usize },
}

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TableError::Empty => write!(f, "a table needs at least one row of values"),
            TableError::Ragged => write!(f, "table values do not fill keys × width"),
            TableError::Keys { index } => {
                write!(
                    f,
                    "table key {index} is not finite or not above the one before"
                )
            }
        }
    }
}

impl std::error::Error for TableError {}

/// A validated table (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TableData")]
pub struct Table {
    keys: Vec<f64>,
    values: Vec<f64>,
    width: usize,
    hold: Hold,
}

#[derive(Deserialize)]
struct TableData {
    keys: Vec<f64>,
    values: Vec<f64>,
    width: usize,
    hold: Hold,
}

impl TryFrom<TableData> for Table {
    type Error = TableError;
    fn try_from(d: TableData) -> Result<Table, TableError> {
        Table::new(d.keys, d.values, d.width, d.hold)
    }
}

impl Table {
    /// Checks that the keys are finite and strictly increasing and that `values` holds one row
    /// of `width` values per key.
    pub fn new(
        keys: Vec<f64>,
        values: Vec<f64>,
        width: usize,
        hold: Hold,
    ) -> Result<Table, TableError> {
        if keys.is_empty() || width == 0 {
            return Err(TableError::Empty);
        }
        if keys.len().checked_mul(width) != Some(values.len()) {
            return Err(TableError::Ragged);
        }
        for (i, k) in keys.iter().enumerate() {
            if !k.is_finite() || (i > 0 && *k <= keys[i - 1]) {
                return Err(TableError::Keys { index: i });
            }
        }
        Ok(Table {
            keys,
            values,
            width,
            hold,
        })
    }

    pub fn keys(&self) -> &[f64] {
        &self.keys
    }

    /// Row-major values, `width` per key.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn hold(&self) -> Hold {
        self.hold
    }

    fn at(&self, row: usize, column: usize) -> f64 {
        self.values
            .get(row * self.width + column)
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// The segment of `x`: `Some(i)` with `k_i ≤ x < k_{i+1}`, `None` outside (clamped) or for
    /// NaN; and the row that holds there.
    fn locate(&self, x: f64) -> (Option<usize>, usize) {
        let n = self.keys.len();
        // Number of keys ≤ x (0 for NaN: `k <= NaN` is false).
        let j = self.keys.partition_point(|&k| k <= x);
        match j {
            0 => (None, 0),
            j if j == n => (None, n - 1),
            j => (Some(j - 1), j - 1),
        }
    }

    /// Column `column` at `x` (NaN for a NaN argument or a column past the width).
    pub fn value(&self, column: usize, x: f64) -> f64 {
        if x.is_nan() || column >= self.width {
            return f64::NAN;
        }
        let (segment, row) = self.locate(x);
        match (segment, self.hold) {
            (Some(i), Hold::Linear) => {
                let (k0, k1) = (self.keys[i], self.keys[i + 1]);
                let (v0, v1) = (self.at(i, column), self.at(i + 1, column));
                v0 + (x - k0) * ((v1 - v0) / (k1 - k0))
            }
            _ => self.at(row, column),
        }
    }

    /// d(column)/dx at `x`, from the right (see the module documentation); NaN for NaN.
    pub fn slope(&self, column: usize, x: f64) -> f64 {
        if x.is_nan() || column >= self.width {
            return f64::NAN;
        }
        match (self.locate(x).0, self.hold) {
            (Some(i), Hold::Linear) => {
                let (k0, k1) = (self.keys[i], self.keys[i + 1]);
                (self.at(i + 1, column) - self.at(i, column)) / (k1 - k0)
            }
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wind() -> Table {
        // Two columns: keys 0, 100, 200; column 0 rises then falls, column 1 constant.
        Table::new(
            vec![0.0, 100.0, 200.0],
            vec![0.0, 1.0, 2.0, 1.0, 1.0, 1.0],
            2,
            Hold::Linear,
        )
        .unwrap()
    }

    #[test]
    fn linear_interpolates_and_clamps() {
        let t = wind();
        assert_eq!(t.value(0, -5.0), 0.0);
        assert_eq!(t.value(0, 0.0), 0.0);
        assert_eq!(t.value(0, 25.0), 0.5);
        assert_eq!(t.value(0, 100.0), 2.0);
        assert_eq!(t.value(0, 150.0), 1.5);
        assert_eq!(t.value(0, 200.0), 1.0);
        assert_eq!(t.value(0, 1e9), 1.0);
        assert_eq!(t.value(1, 150.0), 1.0);
        assert!(t.value(0, f64::NAN).is_nan());
        assert!(t.value(2, 0.0).is_nan());
    }

    #[test]
    fn slopes_are_right_derivatives() {
        let t = wind();
        assert_eq!(t.slope(0, -1.0), 0.0);
        assert_eq!(
            t.slope(0, 0.0),
            0.02,
            "at the first key: the first segment's slope"
        );
        assert_eq!(t.slope(0, 99.0), 0.02);
        assert_eq!(
            t.slope(0, 100.0),
            -0.01,
            "at a breakpoint: the segment that starts there"
        );
        assert_eq!(t.slope(0, 200.0), 0.0, "at the last key: clamped");
        // Against a one-sided finite difference away from the breakpoints.
        for x in [10.0, 57.3, 120.0, 199.0] {
            let h = 1e-6;
            let fd = (t.value(0, x + h) - t.value(0, x)) / h;
            assert!((fd - t.slope(0, x)).abs() < 1e-8, "{x}: {fd}");
        }
    }

    #[test]
    fn hold_zero_is_piecewise_constant_and_right_continuous() {
        let t = Table::new(vec![0.0, 5.0], vec![2.0, 1.5], 1, Hold::Zero).unwrap();
        assert_eq!(t.value(0, -1.0), 2.0);
        assert_eq!(t.value(0, 4.999), 2.0);
        assert_eq!(t.value(0, 5.0), 1.5);
        assert_eq!(t.value(0, 50.0), 1.5);
        assert_eq!(t.slope(0, 2.0), 0.0);
    }

    #[test]
    fn invalid_tables_are_refused_also_when_deserialized() {
        assert_eq!(
            Table::new(vec![0.0, 0.0], vec![1.0, 2.0], 1, Hold::Linear),
            Err(TableError::Keys { index: 1 })
        );
        assert_eq!(
            Table::new(vec![0.0, 1.0], vec![1.0], 1, Hold::Linear),
            Err(TableError::Ragged)
        );
        assert_eq!(
            Table::new(vec![], vec![], 1, Hold::Linear),
            Err(TableError::Empty)
        );
        let bad = r#"{"keys":[1.0,0.0],"values":[1.0,2.0],"width":1,"hold":"Linear"}"#;
        assert!(serde_json::from_str::<Table>(bad).is_err());
        let json = serde_json::to_string(&wind()).unwrap();
        assert_eq!(serde_json::from_str::<Table>(&json).unwrap(), wind());
    }
}
