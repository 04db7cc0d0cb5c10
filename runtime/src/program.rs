//! One builder of cone programs for both emitters (the lossless rows, the SCvx subproblem):
//! structure once, fill many.
//!
//! An emitter writes its rows as blocks, each of one cone class, through [`ProgramBuilder`]:
//! [`ProgramBuilder::block`] opens a block and gives the factor its rows are multiplied by
//! (the block's largest coefficient inverted, so that every block's rows are O(1)),
//! [`ProgramBuilder::row`] and [`ProgramBuilder::entry`] write `b_i` and the entries of `A`
//! (the program is `A x + s = b`, `s ∈ K`). The first pass is assembled once by
//! [`ProgramBuilder::build`] into a [`ConeProgram`] and a [`Replay`] (where every entry went);
//! every later pass writes the same rows in the same order with new values and
//! [`ProgramBuilder::refill`] scatters them into that program in place, without sorting and
//! without allocating (the builder keeps its storage from pass to pass).
//!
//! The row order is the emitter's choice ([`RowOrder`]): grouped by cone class (one zero cone,
//! one nonnegative cone, the second-order cones, the exponential cones) or in emission order
//! with neighbouring zero (nonnegative) rows merged into one cone.

use crate::sparse::{Pattern, SparseError, TripletBuilder};
use crate::{Cone, ConeProgram, CscMatrix, RowOrigin};

/// What a row stands for (its [`RowOrigin::tag`]): the key an infeasibility certificate is ranked
/// by ([`crate::rank_certificate`]) and what the compiler names in E0601. The lossless rows and
/// the SCvx subproblem share the user's constraints, the dynamics and the stages; the rest are
/// one emitter's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum RowTag {
    /// A user constraint (index into the mission's constraints).
    Constraint(usize),
    /// The discretized dynamics: of one state (index into the model's states) in the lossless
    /// rows, of every state at once (`None`) in the SCvx subproblem.
    Dynamics(Option<usize>),
    /// `‖u‖ ≤ σ`, the lossless relaxation of the thrust bounds.
    Relaxation,
    /// The lossless mass band (A&P 2007 Eq. 34, and `z ≥ ln m_dry` under a final mass bound).
    MassBand,
    /// Lexicographic stage `j`'s objective.
    Objective(usize),
    /// Stage `j`'s optimum kept (within its tolerance) by the later stages.
    StageBound(usize),
    /// The virtual control's ℓ1 epigraph `|ν| ≤ ν⁺` (SCvx).
    VirtualControl,
    /// The bounds on the final time (SCvx's σ, free final time).
    FinalTime,
    /// The trust region (SCvx).
    TrustRegion,
}

/// The cone a block of rows belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConeClass {
    Zero,
    Nonneg,
    SecondOrder,
    /// Three rows in Clarabel's exponential cone `{(x, y, w): y e^{x/y} ≤ w}`.
    Exponential,
}

impl ConeClass {
    fn index(self) -> usize {
        match self {
            ConeClass::Zero => 0,
            ConeClass::Nonneg => 1,
            ConeClass::SecondOrder => 2,
            ConeClass::Exponential => 3,
        }
    }

    /// `b_i` of row `i` of an inactive block (no entries): strictly inside the cone, so the
    /// block holds whatever the variables are.
    pub fn interior(self, i: usize) -> f64 {
        match self {
            ConeClass::Zero => 0.0,
            ConeClass::Nonneg => 1.0,
            ConeClass::SecondOrder => {
                if i == 0 {
                    1.0
                } else {
                    0.0
                }
            }
            // (0, 1, 2): 1·e^0 < 2.
            ConeClass::Exponential => i as f64,
        }
    }
}

/// The order of the rows in the built program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowOrder {
    /// One zero cone, one nonnegative cone, then the second-order and exponential cones
    /// (Clarabel's per-iteration work grows with the number of cones: hundreds of 1–3-row cones
    /// cost more than the rows themselves).
    ByClass,
    /// Blocks in emission order; neighbouring zero (nonnegative) rows share one cone.
    Emission,
}

/// When a block's scaling factor is fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockScale {
    /// From the block's own coefficients at every pass.
    EachPass,
    /// From the build's coefficients, replayed by every later pass (a factor that follows the
    /// iterate would change the program's conditioning from one iteration to the next).
    AtBuild,
}

/// Rows of one part of the layout (a cone class under [`RowOrder::ByClass`], all rows under
/// [`RowOrder::Emission`]), numbered within it.
#[derive(Debug, Clone, Default)]
struct Part {
    rows: usize,
    trip: Vec<(usize, usize, f64)>,
    b: Vec<f64>,
    origin: Vec<RowOrigin>,
    cones: Vec<Cone>,
}

impl Part {
    fn clear(&mut self) {
        self.rows = 0;
        self.trip.clear();
        self.b.clear();
        self.origin.clear();
        self.cones.clear();
    }
}

/// Collects one pass of an emitter (see the module docs).
#[derive(Debug, Clone)]
pub struct ProgramBuilder {
    order: RowOrder,
    scaling: BlockScale,
    parts: [Part; 4],
    /// The open block's part and class.
    open: (usize, ConeClass),
    /// The linear cost, one entry per column.
    q: Vec<f64>,
    /// Block factors of the build ([`BlockScale::AtBuild`]) and the next block's index.
    factors: Vec<f64>,
    block: usize,
    built: bool,
    /// A's values in the layout's order (a refill's storage).
    values: Vec<f64>,
}

/// What a build fixed: where each entry of A went, and the dimensions and cones every later
/// pass must reproduce.
#[derive(Debug, Clone)]
pub struct Replay {
    pattern: Pattern,
    m: usize,
    n: usize,
    cones: Vec<Cone>,
}

impl Replay {
    /// Rows and columns of the built program.
    pub fn size(&self) -> (usize, usize) {
        (self.m, self.n)
    }
}

impl ProgramBuilder {
    pub fn new(order: RowOrder, scaling: BlockScale) -> ProgramBuilder {
        ProgramBuilder {
            order,
            scaling,
            parts: Default::default(),
            open: (0, ConeClass::Zero),
            q: Vec::new(),
            factors: Vec::new(),
            block: 0,
            built: false,
            values: Vec::new(),
        }
    }

    /// Starts a pass with `columns` variables of zero cost: forgets the rows, keeps the
    /// storage (and the build's block factors).
    pub fn start(&mut self, columns: usize) {
        for p in &mut self.parts {
            p.clear();
        }
        self.q.clear();
        self.q.resize(columns, 0.0);
        self.block = 0;
    }

    /// A new variable (zero cost); returns its column.
    pub fn var(&mut self) -> usize {
        self.q.push(0.0);
        self.q.len() - 1
    }

    /// Number of variables so far.
    pub fn columns(&self) -> usize {
        self.q.len()
    }

    /// Number of rows so far.
    pub fn rows(&self) -> usize {
        self.parts.iter().map(|p| p.rows).sum()
    }

    /// The linear cost, one entry per column.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    pub fn q_mut(&mut self) -> &mut [f64] {
        &mut self.q
    }

    /// Opens a block of class `class` whose largest coefficient (in magnitude) is `largest`;
    /// returns the factor its rows are to be multiplied by: `1 / largest`, or 1 for a zero or
    /// non-finite `largest` ([`BlockScale`] says which pass's `largest` counts).
    pub fn block(&mut self, class: ConeClass, largest: f64) -> f64 {
        let own = if largest > 0.0 && largest.is_finite() {
            1.0 / largest
        } else {
            1.0
        };
        let f = match self.scaling {
            BlockScale::EachPass => own,
            BlockScale::AtBuild if !self.built => {
                self.factors.push(own);
                own
            }
            BlockScale::AtBuild => self.factors.get(self.block).copied().unwrap_or(1.0),
        };
        self.block += 1;
        let part = match self.order {
            RowOrder::ByClass => class.index(),
            RowOrder::Emission => 0,
        };
        self.open = (part, class);
        let p = &mut self.parts[part];
        match class {
            ConeClass::SecondOrder => p.cones.push(Cone::SecondOrder(0)),
            ConeClass::Exponential => p.cones.push(Cone::Exponential),
            ConeClass::Zero | ConeClass::Nonneg => {}
        }
        f
    }

    /// Starts a row of the open block with `b_i = b`.
    pub fn row(&mut self, origin: RowOrigin, b: f64) {
        let (part, class) = self.open;
        let p = &mut self.parts[part];
        p.rows += 1;
        p.b.push(b);
        p.origin.push(origin);
        match (class, p.cones.last_mut()) {
            (ConeClass::Zero, Some(Cone::Zero(n)))
            | (ConeClass::Nonneg, Some(Cone::Nonnegative(n)))
            | (ConeClass::SecondOrder, Some(Cone::SecondOrder(n))) => *n += 1,
            (ConeClass::Zero, _) => p.cones.push(Cone::Zero(1)),
            (ConeClass::Nonneg, _) => p.cones.push(Cone::Nonnegative(1)),
            (ConeClass::SecondOrder | ConeClass::Exponential, _) => {}
        }
    }

    /// Adds `value` at column `col` of the current row (a zero is kept: it may not be zero
    /// in the next pass).
    pub fn entry(&mut self, col: usize, value: f64) {
        let p = &mut self.parts[self.open.0];
        p.trip.push((p.rows - 1, col, value));
    }

    /// The triplets of A in the layout's order, rows numbered across the parts.
    fn triplets(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let mut offset = 0;
        self.parts.iter().flat_map(move |part| {
            let o = offset;
            offset += part.rows;
            part.trip.iter().map(move |&(r, c, v)| (o + r, c, v))
        })
    }

    fn cones(&self) -> impl Iterator<Item = Cone> + '_ {
        self.parts.iter().flat_map(|p| p.cones.iter().copied())
    }

    /// Assembles the pass into a program (P empty, to be set by the caller) and the record
    /// later passes refill it through. Fixes the block factors under [`BlockScale::AtBuild`].
    pub fn build(&mut self) -> Result<(ConeProgram, Replay), SparseError> {
        let (m, n) = (self.rows(), self.columns());
        let nnz = self.parts.iter().map(|p| p.trip.len()).sum();
        let mut trip = TripletBuilder::with_capacity(m, n, nnz);
        for (i, j, v) in self.triplets() {
            trip.push(i, j, v);
        }
        let (a, pattern) = trip.build()?;
        let cones: Vec<Cone> = self.cones().collect();
        let program = ConeProgram {
            n,
            p: CscMatrix::zeros(n, n),
            q: self.q.clone(),
            a,
            b: self
                .parts
                .iter()
                .flat_map(|p| p.b.iter().copied())
                .collect(),
            cones: cones.clone(),
            row_origin: self
                .parts
                .iter()
                .flat_map(|p| p.origin.iter().copied())
                .collect(),
        };
        self.built = true;
        self.values.reserve(nnz);
        Ok((
            program,
            Replay {
                pattern,
                m,
                n,
                cones,
            },
        ))
    }

    /// Makes the next pass fix the block factors again, as a build does ([`BlockScale::AtBuild`]),
    /// keeping the structure and the storage: for a program restarted about a new reference, whose
    /// factors must be the ones a build about it would fix. That pass is then refilled as usual.
    pub fn refix_factors(&mut self) {
        self.factors.clear();
        self.built = false;
    }

    /// Writes this pass's values (A, b, q) into `program`, built by [`ProgramBuilder::build`]
    /// as `replay`; the pass must have written the same rows, entries and cones in the same
    /// order (the counts, the columns and the cones are checked, the coordinates are the
    /// emitter's contract). Allocates nothing once the storage has grown to the structure's size. On an
    /// error `program` is left as it was.
    pub fn refill(
        &mut self,
        replay: &Replay,
        program: &mut ConeProgram,
    ) -> Result<(), SparseError> {
        let found = self.parts.iter().map(|p| p.trip.len()).sum();
        if self.rows() != replay.m
            || self.columns() != replay.n
            || found != replay.pattern.len()
            || !self.cones().eq(replay.cones.iter().copied())
        {
            return Err(SparseError::PatternMismatch {
                expected: replay.pattern.len(),
                found,
            });
        }
        let mut values = std::mem::take(&mut self.values);
        values.clear();
        values.extend(self.triplets().map(|(_, _, v)| v));
        let filled = replay.pattern.refill(&values, &mut program.a.nzval);
        self.values = values;
        filled?;
        program.b.clear();
        program
            .b
            .extend(self.parts.iter().flat_map(|p| p.b.iter().copied()));
        program.q.clone_from(&self.q);
        self.built = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn origin(c: usize) -> RowOrigin {
        RowOrigin {
            tag: RowTag::Constraint(c),
            node: 0,
        }
    }

    /// Writes a zero row, a second-order block, a nonnegative row and another zero row.
    fn pass(b: &mut ProgramBuilder, v: f64) {
        b.start(3);
        let f = b.block(ConeClass::Zero, 2.0 * v);
        b.row(origin(0), f);
        b.entry(0, 2.0 * v * f);
        let f = b.block(ConeClass::SecondOrder, 4.0);
        b.row(origin(1), 0.0);
        b.entry(2, -1.0);
        b.row(origin(1), v * f);
        b.entry(1, -4.0 * f);
        let t = b.var();
        b.q_mut()[t] = v;
        b.block(ConeClass::Nonneg, 0.0);
        b.row(origin(2), 1.0);
        b.entry(t, 1.0);
        b.block(ConeClass::Zero, 1.0);
        b.row(origin(3), v);
        b.entry(0, 1.0);
        b.entry(0, v);
    }

    #[test]
    fn by_class_groups_rows_and_emission_order_keeps_them() {
        let mut by_class = ProgramBuilder::new(RowOrder::ByClass, BlockScale::EachPass);
        pass(&mut by_class, 1.0);
        let (p, replay) = by_class.build().unwrap();
        assert_eq!(
            p.cones,
            vec![Cone::Zero(2), Cone::Nonnegative(1), Cone::SecondOrder(2)]
        );
        let tags: Vec<RowTag> = p.row_origin.iter().map(|o| o.tag).collect();
        assert_eq!(tags, [0, 3, 2, 1, 1].map(RowTag::Constraint));
        assert_eq!(replay.size(), (5, 4));
        let mut emission = ProgramBuilder::new(RowOrder::Emission, BlockScale::EachPass);
        pass(&mut emission, 1.0);
        let (p, _) = emission.build().unwrap();
        assert_eq!(
            p.cones,
            vec![
                Cone::Zero(1),
                Cone::SecondOrder(2),
                Cone::Nonnegative(1),
                Cone::Zero(1)
            ]
        );
        // The repeated column of the last row is summed: 1 + 1.
        assert_eq!(p.a.nzval[p.a.colptr[1] - 1], 2.0);
    }

    /// A refill equals a fresh build of the same pass; factors follow the pass or the build.
    #[test]
    fn refill_is_a_fresh_build() {
        for scaling in [BlockScale::EachPass, BlockScale::AtBuild] {
            let mut b = ProgramBuilder::new(RowOrder::ByClass, scaling);
            pass(&mut b, 1.0);
            let (mut p, replay) = b.build().unwrap();
            pass(&mut b, 3.0);
            b.refill(&replay, &mut p).unwrap();
            let mut fresh = ProgramBuilder::new(RowOrder::ByClass, BlockScale::EachPass);
            pass(&mut fresh, 3.0);
            let (want, _) = fresh.build().unwrap();
            assert_eq!(p.q, want.q);
            match scaling {
                BlockScale::EachPass => {
                    assert_eq!(p.a, want.a);
                    assert_eq!(p.b, want.b);
                }
                // The first zero block keeps the build's factor 1/2, not 1/6.
                BlockScale::AtBuild => assert_eq!(p.b[0], 0.5),
            }
        }
    }

    #[test]
    fn a_different_pass_is_refused() {
        let mut b = ProgramBuilder::new(RowOrder::Emission, BlockScale::AtBuild);
        pass(&mut b, 1.0);
        let (mut p, replay) = b.build().unwrap();
        let before = p.clone();
        pass(&mut b, 1.0);
        b.block(ConeClass::Nonneg, 1.0);
        b.row(origin(4), 0.0);
        assert!(b.refill(&replay, &mut p).is_err());
        assert_eq!(p, before);
    }
}
