//! Scalar SSA tapes: the compiled form of model dynamics that hot loops evaluate.
//!
//! Terminology:
//! - A [`Tape`] is a flat list of scalar [`Op`]s over f64 *slots*: op `i` writes slot `i` and
//!   reads only slots `< i` (static single assignment, so the list is its own topological order).
//!   Designated *output* slots are copied out after each evaluation.
//! - Inputs of a tape are the flattened state `x` (`n_x` scalars), control `u` (`n_u`), params `p`
//!   (`n_p`, the mission's run-time inputs) and the time `t`.
//! - A [`TapeBuilder`] builds tapes with hash-consing (each distinct op is one slot: common
//!   subexpressions are shared) and local simplification (constant folding, `0·a`, `1·a`, `a+0`).
//!   [`TapeBuilder::dynamics`] differentiates symbolically and yields a [`DynamicsTape`] whose
//!   outputs are `f`, `A = ∂f/∂x`, `B = ∂f/∂u` and `∂f/∂t`, with their sparsity.
//!
//! Architecture invariant: evaluation never allocates; the caller owns the work buffer
//! ([`Tape::work_len`]) and the output buffer ([`Tape::out_len`]). Emitted solver crates embed
//! tapes through serde, and deserialization validates them, so a loaded tape cannot index out of
//! bounds.

use std::collections::HashMap;
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::table::Table;

/// Index of a slot in a tape (the op that writes it).
pub type Slot = u32;

/// One scalar operation; operands are slots written by earlier ops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Op {
    Const(f64),
    /// Component `i` of the flattened state.
    State(u32),
    /// Component `i` of the flattened control.
    Control(u32),
    /// Component `i` of the flattened params (mission inputs).
    Param(u32),
    /// Time since start.
    Time,
    Neg(Slot),
    Abs(Slot),
    /// `sign(a)`: −1, 0 or 1 (0 at 0: the subgradient of `abs` we pick).
    Sign(Slot),
    Sqrt(Slot),
    Exp(Slot),
    Ln(Slot),
    Sin(Slot),
    Cos(Slot),
    Tan(Slot),
    Asin(Slot),
    Acos(Slot),
    /// `a^n` for an integer `n`.
    Powi(Slot, i32),
    Add(Slot, Slot),
    Sub(Slot, Slot),
    Mul(Slot, Slot),
    Div(Slot, Slot),
    /// `a / b`, or 0 where `b == 0` (used for derivatives that are 0/0 at a kink, e.g. of `norm`).
    SafeDiv(Slot, Slot),
    /// `a^b`
    Powf(Slot, Slot),
    /// `atan2(y, x)`
    Atan2(Slot, Slot),
    Min(Slot, Slot),
    Max(Slot, Slot),
    /// `if a < b { then } else { otherwise }`: derivatives of `min`/`max`.
    IfLess {
        a: Slot,
        b: Slot,
        then: Slot,
        otherwise: Slot,
    },
    /// Column `column` of the tape's table `table` at `arg` (see [`crate::table`]).
    Table {
        table: u32,
        column: u32,
        arg: Slot,
    },
    /// Its slope at `arg` (the derivative from the right; 0 where clamped or held).
    TableSlope {
        table: u32,
        column: u32,
        arg: Slot,
    },
}

impl Op {
    /// The operand slots of the op (up to four) and how many there are.
    pub fn operands(&self) -> ([Slot; 4], usize) {
        match *self {
            Op::Const(_) | Op::State(_) | Op::Control(_) | Op::Param(_) | Op::Time => ([0; 4], 0),
            Op::Neg(a)
            | Op::Abs(a)
            | Op::Sign(a)
            | Op::Sqrt(a)
            | Op::Exp(a)
            | Op::Ln(a)
            | Op::Sin(a)
            | Op::Cos(a)
            | Op::Tan(a)
            | Op::Asin(a)
            | Op::Acos(a)
            | Op::Powi(a, _)
            | Op::Table { arg: a, .. }
            | Op::TableSlope { arg: a, .. } => ([a, 0, 0, 0], 1),
            Op::Add(a, b)
            | Op::Sub(a, b)
            | Op::Mul(a, b)
            | Op::Div(a, b)
            | Op::SafeDiv(a, b)
            | Op::Powf(a, b)
            | Op::Atan2(a, b)
            | Op::Min(a, b)
            | Op::Max(a, b) => ([a, b, 0, 0], 2),
            Op::IfLess {
                a,
                b,
                then,
                otherwise,
            } => ([a, b, then, otherwise], 4),
        }
    }

    /// The same op with every operand slot mapped through `f`.
    fn map_operands(self, f: impl Fn(Slot) -> Slot) -> Op {
        match self {
            Op::Const(_) | Op::State(_) | Op::Control(_) | Op::Param(_) | Op::Time => self,
            Op::Neg(a) => Op::Neg(f(a)),
            Op::Abs(a) => Op::Abs(f(a)),
            Op::Sign(a) => Op::Sign(f(a)),
            Op::Sqrt(a) => Op::Sqrt(f(a)),
            Op::Exp(a) => Op::Exp(f(a)),
            Op::Ln(a) => Op::Ln(f(a)),
            Op::Sin(a) => Op::Sin(f(a)),
            Op::Cos(a) => Op::Cos(f(a)),
            Op::Tan(a) => Op::Tan(f(a)),
            Op::Asin(a) => Op::Asin(f(a)),
            Op::Acos(a) => Op::Acos(f(a)),
            Op::Powi(a, n) => Op::Powi(f(a), n),
            Op::Table { table, column, arg } => Op::Table {
                table,
                column,
                arg: f(arg),
            },
            Op::TableSlope { table, column, arg } => Op::TableSlope {
                table,
                column,
                arg: f(arg),
            },
            Op::Add(a, b) => Op::Add(f(a), f(b)),
            Op::Sub(a, b) => Op::Sub(f(a), f(b)),
            Op::Mul(a, b) => Op::Mul(f(a), f(b)),
            Op::Div(a, b) => Op::Div(f(a), f(b)),
            Op::SafeDiv(a, b) => Op::SafeDiv(f(a), f(b)),
            Op::Powf(a, b) => Op::Powf(f(a), f(b)),
            Op::Atan2(a, b) => Op::Atan2(f(a), f(b)),
            Op::Min(a, b) => Op::Min(f(a), f(b)),
            Op::Max(a, b) => Op::Max(f(a), f(b)),
            Op::IfLess {
                a,
                b,
                then,
                otherwise,
            } => Op::IfLess {
                a: f(a),
                b: f(b),
                then: f(then),
                otherwise: f(otherwise),
            },
        }
    }

    /// Applies the op to operand values `v` (in [`Op::operands`] order) with the tape's
    /// `tables`: constant folding. Must agree with [`Tape::eval_slots`] (tested op by op).
    fn apply(&self, v: [f64; 4], tables: &[Table]) -> f64 {
        let [a, b, c, d] = v;
        match *self {
            Op::Const(x) => x,
            Op::State(_) | Op::Control(_) | Op::Param(_) | Op::Time => f64::NAN,
            Op::Neg(_) => -a,
            Op::Abs(_) => a.abs(),
            Op::Sign(_) => sign(a),
            Op::Sqrt(_) => a.sqrt(),
            Op::Exp(_) => a.exp(),
            Op::Ln(_) => a.ln(),
            Op::Sin(_) => a.sin(),
            Op::Cos(_) => a.cos(),
            Op::Tan(_) => a.tan(),
            Op::Asin(_) => a.asin(),
            Op::Acos(_) => a.acos(),
            Op::Powi(_, n) => a.powi(n),
            Op::Add(..) => a + b,
            Op::Sub(..) => a - b,
            Op::Mul(..) => a * b,
            Op::Div(..) => a / b,
            Op::SafeDiv(..) => safe_div(a, b),
            Op::Powf(..) => a.powf(b),
            Op::Atan2(..) => a.atan2(b),
            Op::Min(..) => a.min(b),
            Op::Max(..) => a.max(b),
            Op::IfLess { .. } => {
                if a < b {
                    c
                } else {
                    d
                }
            }
            Op::Table { table, column, .. } => table_value(tables, table, column, a),
            Op::TableSlope { table, column, .. } => table_slope(tables, table, column, a),
        }
    }
}

/// Column `column` of `tables[table]` at `x` (NaN for an index a validated tape never has).
fn table_value(tables: &[Table], table: u32, column: u32, x: f64) -> f64 {
    tables
        .get(table as usize)
        .map_or(f64::NAN, |t| t.value(column as usize, x))
}

fn table_slope(tables: &[Table], table: u32, column: u32, x: f64) -> f64 {
    tables
        .get(table as usize)
        .map_or(f64::NAN, |t| t.slope(column as usize, x))
}

/// −1, 0 or 1; NaN stays NaN.
fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        a * 0.0
    }
}

fn safe_div(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        0.0
    } else {
        a / b
    }
}

/// A tape that failed validation (hand-built or deserialized).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TapeError {
    /// Op `op` reads slot `slot`, which is not written before it.
    ForwardReference { op: usize, slot: Slot },
    /// Op `op` loads an input component outside `0..len`.
    InputOutOfRange { op: usize, index: u32, len: usize },
    /// An output names a slot the tape does not have.
    OutputOutOfRange { output: usize, slot: Slot },
    /// A dynamics tape whose output layout or sparsity does not match its dimensions.
    Layout(&'static str),
    /// Op `op` reads a table or a column the tape does not have.
    TableOutOfRange { op: usize },
}

impl fmt::Display for TapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TapeError::ForwardReference { op, slot } => {
                write!(
                    f,
                    "tape op {op} reads slot {slot}, which is not written before it"
                )
            }
            TapeError::InputOutOfRange { op, index, len } => {
                write!(f, "tape op {op} loads input {index} of only {len}")
            }
            TapeError::OutputOutOfRange { output, slot } => {
                write!(f, "tape output {output} names slot {slot}, past the end")
            }
            TapeError::Layout(what) => write!(f, "dynamics tape layout: {what}"),
            TapeError::TableOutOfRange { op } => {
                write!(
                    f,
                    "tape op {op} reads a table or column the tape does not have"
                )
            }
        }
    }
}

impl std::error::Error for TapeError {}

// ---------------------------------------------------------------------------------------------
// Tapes

/// A validated scalar SSA tape. See the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TapeData")]
pub struct Tape {
    ops: Vec<Op>,
    outputs: Vec<Slot>,
    n_x: usize,
    n_u: usize,
    n_p: usize,
    /// The tables [`Op::Table`] and [`Op::TableSlope`] read.
    tables: Vec<Table>,
}

/// The unvalidated serialized form of a [`Tape`].
#[derive(Deserialize)]
struct TapeData {
    ops: Vec<Op>,
    outputs: Vec<Slot>,
    n_x: usize,
    n_u: usize,
    n_p: usize,
    #[serde(default)]
    tables: Vec<Table>,
}

impl TryFrom<TapeData> for Tape {
    type Error = TapeError;
    fn try_from(d: TapeData) -> Result<Tape, TapeError> {
        Tape::with_tables(d.ops, d.outputs, d.n_x, d.n_u, d.n_p, d.tables)
    }
}

impl Tape {
    /// A tape over `n_x` states, `n_u` controls and `n_p` params; checks that every op reads only
    /// earlier slots and existing inputs, and that outputs exist.
    pub fn new(
        ops: Vec<Op>,
        outputs: Vec<Slot>,
        n_x: usize,
        n_u: usize,
        n_p: usize,
    ) -> Result<Tape, TapeError> {
        Tape::with_tables(ops, outputs, n_x, n_u, n_p, Vec::new())
    }

    /// [`Tape::new`] for a tape whose [`Op::Table`]s read `tables`; checks every table op's
    /// table and column too.
    pub fn with_tables(
        ops: Vec<Op>,
        outputs: Vec<Slot>,
        n_x: usize,
        n_u: usize,
        n_p: usize,
        tables: Vec<Table>,
    ) -> Result<Tape, TapeError> {
        for (i, op) in ops.iter().enumerate() {
            if let Op::Table { table, column, .. } | Op::TableSlope { table, column, .. } = *op {
                if tables
                    .get(table as usize)
                    .is_none_or(|t| column as usize >= t.width())
                {
                    return Err(TapeError::TableOutOfRange { op: i });
                }
            }
            let (slots, k) = op.operands();
            if let Some(&slot) = slots[..k].iter().find(|&&s| s as usize >= i) {
                return Err(TapeError::ForwardReference { op: i, slot });
            }
            let load = match *op {
                Op::State(j) => Some((j, n_x)),
                Op::Control(j) => Some((j, n_u)),
                Op::Param(j) => Some((j, n_p)),
                _ => None,
            };
            if let Some((index, len)) = load {
                if index as usize >= len {
                    return Err(TapeError::InputOutOfRange { op: i, index, len });
                }
            }
        }
        if let Some((output, &slot)) = outputs
            .iter()
            .enumerate()
            .find(|(_, &s)| s as usize >= ops.len())
        {
            return Err(TapeError::OutputOutOfRange { output, slot });
        }
        Ok(Tape {
            ops,
            outputs,
            n_x,
            n_u,
            n_p,
            tables,
        })
    }

    /// The tables the tape's table ops read.
    pub fn tables(&self) -> &[Table] {
        &self.tables
    }

    pub fn ops(&self) -> &[Op] {
        &self.ops
    }

    pub fn outputs(&self) -> &[Slot] {
        &self.outputs
    }

    pub fn n_x(&self) -> usize {
        self.n_x
    }

    pub fn n_u(&self) -> usize {
        self.n_u
    }

    pub fn n_p(&self) -> usize {
        self.n_p
    }

    /// Length of the work buffer [`Tape::eval`] needs (one f64 per op).
    pub fn work_len(&self) -> usize {
        self.ops.len()
    }

    /// Number of outputs [`Tape::eval`] writes.
    pub fn out_len(&self) -> usize {
        self.outputs.len()
    }

    /// Evaluates the tape at `(x, u, p, t)`: every slot into `work`, then the outputs into `out`.
    /// Never allocates.
    ///
    /// # Panics
    /// If a buffer is shorter than the tape needs (`n_x`, `n_u`, `n_p`, [`Tape::work_len`],
    /// [`Tape::out_len`]); that is a programming error, checked once before the loop.
    pub fn eval(&self, x: &[f64], u: &[f64], p: &[f64], t: f64, work: &mut [f64], out: &mut [f64]) {
        assert!(
            out.len() >= self.outputs.len(),
            "Tape::eval: output buffer shorter than the tape's outputs"
        );
        self.eval_slots(x, u, p, t, work);
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = work[s as usize];
        }
    }

    /// Evaluates every slot into `work` without copying outputs: hot loops that know which
    /// output slots they need (e.g. only the structural nonzeros of a Jacobian) read `work`
    /// directly at [`Tape::outputs`]. Never allocates.
    ///
    /// # Panics
    /// As [`Tape::eval`].
    pub fn eval_slots(&self, x: &[f64], u: &[f64], p: &[f64], t: f64, work: &mut [f64]) {
        assert!(
            x.len() >= self.n_x
                && u.len() >= self.n_u
                && p.len() >= self.n_p
                && work.len() >= self.ops.len(),
            "Tape::eval: buffer shorter than the tape's dimensions"
        );
        let w = &mut work[..self.ops.len()];
        for i in 0..self.ops.len() {
            let at = |w: &[f64], s: Slot| w[s as usize];
            let value = match self.ops[i] {
                Op::Const(c) => c,
                Op::State(j) => x[j as usize],
                Op::Control(j) => u[j as usize],
                Op::Param(j) => p[j as usize],
                Op::Time => t,
                Op::Add(a, b) => at(w, a) + at(w, b),
                Op::Sub(a, b) => at(w, a) - at(w, b),
                Op::Mul(a, b) => at(w, a) * at(w, b),
                Op::Div(a, b) => at(w, a) / at(w, b),
                Op::Neg(a) => -at(w, a),
                Op::Abs(a) => at(w, a).abs(),
                Op::Sign(a) => sign(at(w, a)),
                Op::Sqrt(a) => at(w, a).sqrt(),
                Op::Exp(a) => at(w, a).exp(),
                Op::Ln(a) => at(w, a).ln(),
                Op::Sin(a) => at(w, a).sin(),
                Op::Cos(a) => at(w, a).cos(),
                Op::Tan(a) => at(w, a).tan(),
                Op::Asin(a) => at(w, a).asin(),
                Op::Acos(a) => at(w, a).acos(),
                Op::Powi(a, n) => at(w, a).powi(n),
                Op::SafeDiv(a, b) => safe_div(at(w, a), at(w, b)),
                Op::Powf(a, b) => at(w, a).powf(at(w, b)),
                Op::Atan2(a, b) => at(w, a).atan2(at(w, b)),
                Op::Min(a, b) => at(w, a).min(at(w, b)),
                Op::Max(a, b) => at(w, a).max(at(w, b)),
                Op::IfLess {
                    a,
                    b,
                    then,
                    otherwise,
                } => {
                    if at(w, a) < at(w, b) {
                        at(w, then)
                    } else {
                        at(w, otherwise)
                    }
                }
                Op::Table { table, column, arg } => {
                    table_value(&self.tables, table, column, at(w, arg))
                }
                Op::TableSlope { table, column, arg } => {
                    table_slope(&self.tables, table, column, at(w, arg))
                }
            };
            w[i] = value;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Dynamics tapes

/// Name and place of one (flattened) state, control or param block.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct VarLayout {
    pub name: String,
    /// First component in the flattened vector.
    pub offset: usize,
    /// Number of components (3 for a vec3, 4 for a quat, 9 for a mat3).
    pub len: usize,
}

/// The tape of a model's dynamics `ẋ = f(x, u, p, t)` and its Jacobians.
///
/// Outputs of [`DynamicsTape::tape`], in order (see the `*_range` methods):
/// `f` (`n_x`), `A = ∂f/∂x` (`n_x × n_x`, row-major), `B = ∂f/∂u` (`n_x × n_u`, row-major),
/// `∂f/∂t` (`n_x`). [`DynamicsTape::values`] is the cheaper tape of `f` alone (for
/// propagation and defects).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "DynamicsTapeData")]
pub struct DynamicsTape {
    tape: Tape,
    values: Tape,
    /// Row-major `n_x × n_x`: `false` where `A` is structurally zero.
    a_sparsity: Vec<bool>,
    /// Row-major `n_x × n_u`: `false` where `B` is structurally zero.
    b_sparsity: Vec<bool>,
    /// `f` depends on `t` explicitly (`∂f/∂t` not structurally zero).
    time_varying: bool,
    states: Vec<VarLayout>,
    controls: Vec<VarLayout>,
    params: Vec<VarLayout>,
}

#[derive(Deserialize)]
struct DynamicsTapeData {
    tape: Tape,
    values: Tape,
    a_sparsity: Vec<bool>,
    b_sparsity: Vec<bool>,
    time_varying: bool,
    states: Vec<VarLayout>,
    controls: Vec<VarLayout>,
    params: Vec<VarLayout>,
}

impl TryFrom<DynamicsTapeData> for DynamicsTape {
    type Error = TapeError;
    fn try_from(d: DynamicsTapeData) -> Result<DynamicsTape, TapeError> {
        let mut dt =
            DynamicsTape::new(d.tape, d.values, d.a_sparsity, d.b_sparsity, d.time_varying)?;
        dt.set_layout(d.states, d.controls, d.params)?;
        Ok(dt)
    }
}

impl DynamicsTape {
    /// Checks that the outputs and sparsity patterns match the tape's dimensions. `values` is
    /// the tape of `f` alone, over the same inputs.
    pub fn new(
        tape: Tape,
        values: Tape,
        a_sparsity: Vec<bool>,
        b_sparsity: Vec<bool>,
        time_varying: bool,
    ) -> Result<DynamicsTape, TapeError> {
        let (n, m) = (tape.n_x, tape.n_u);
        if tape.out_len() != n + n * n + n * m + n {
            return Err(TapeError::Layout("outputs are not f, A, B, ∂f/∂t"));
        }
        if a_sparsity.len() != n * n || b_sparsity.len() != n * m {
            return Err(TapeError::Layout("sparsity patterns of the wrong size"));
        }
        if (values.n_x, values.n_u, values.n_p, values.out_len()) != (n, m, tape.n_p, n) {
            return Err(TapeError::Layout(
                "the values tape is not f over the same inputs",
            ));
        }
        Ok(DynamicsTape {
            tape,
            values,
            a_sparsity,
            b_sparsity,
            time_varying,
            states: Vec::new(),
            controls: Vec::new(),
            params: Vec::new(),
        })
    }

    /// Names the blocks of the flattened state, control and param vectors (for reports and for
    /// mapping SCvx variables back to model names). Each list must tile its vector in order.
    pub fn set_layout(
        &mut self,
        states: Vec<VarLayout>,
        controls: Vec<VarLayout>,
        params: Vec<VarLayout>,
    ) -> Result<(), TapeError> {
        let tiles = |v: &[VarLayout], n: usize| {
            let mut next = 0;
            for l in v {
                if l.offset != next {
                    return false;
                }
                next += l.len;
            }
            v.is_empty() || next == n
        };
        if !tiles(&states, self.tape.n_x)
            || !tiles(&controls, self.tape.n_u)
            || !tiles(&params, self.tape.n_p)
        {
            return Err(TapeError::Layout("variable blocks do not tile the vectors"));
        }
        self.states = states;
        self.controls = controls;
        self.params = params;
        Ok(())
    }

    /// The tape of `f`, `A`, `B`, `∂f/∂t`.
    pub fn tape(&self) -> &Tape {
        &self.tape
    }

    /// The tape of `f` alone (outputs `f`, `n_x` of them).
    pub fn values(&self) -> &Tape {
        &self.values
    }

    pub fn n_x(&self) -> usize {
        self.tape.n_x
    }

    pub fn n_u(&self) -> usize {
        self.tape.n_u
    }

    pub fn n_p(&self) -> usize {
        self.tape.n_p
    }

    pub fn time_varying(&self) -> bool {
        self.time_varying
    }

    /// Row-major `n_x × n_x`; `false` where `A = ∂f/∂x` is structurally zero.
    pub fn a_sparsity(&self) -> &[bool] {
        &self.a_sparsity
    }

    /// Row-major `n_x × n_u`; `false` where `B = ∂f/∂u` is structurally zero.
    pub fn b_sparsity(&self) -> &[bool] {
        &self.b_sparsity
    }

    pub fn states(&self) -> &[VarLayout] {
        &self.states
    }

    pub fn controls(&self) -> &[VarLayout] {
        &self.controls
    }

    pub fn params(&self) -> &[VarLayout] {
        &self.params
    }

    /// Where `f` is in the outputs.
    pub fn f_range(&self) -> std::ops::Range<usize> {
        0..self.n_x()
    }

    /// Where `A` (row-major `n_x × n_x`) is in the outputs.
    pub fn a_range(&self) -> std::ops::Range<usize> {
        let n = self.n_x();
        n..n + n * n
    }

    /// Where `B` (row-major `n_x × n_u`) is in the outputs.
    pub fn b_range(&self) -> std::ops::Range<usize> {
        let n = self.n_x();
        let s = n + n * n;
        s..s + n * self.n_u()
    }

    /// Where `∂f/∂t` is in the outputs.
    pub fn ft_range(&self) -> std::ops::Range<usize> {
        let n = self.n_x();
        let s = n + n * n + n * self.n_u();
        s..s + n
    }
}

/// Buffers to evaluate a [`DynamicsTape`] without allocating, and views of the results.
#[derive(Debug, Clone)]
pub struct DynamicsEval {
    work: Vec<f64>,
    out: Vec<f64>,
    n_x: usize,
    n_u: usize,
}

impl DynamicsEval {
    pub fn new(dynamics: &DynamicsTape) -> DynamicsEval {
        DynamicsEval {
            work: vec![0.0; dynamics.tape.work_len()],
            out: vec![0.0; dynamics.tape.out_len()],
            n_x: dynamics.n_x(),
            n_u: dynamics.n_u(),
        }
    }

    /// Evaluates `f`, `A`, `B`, `∂f/∂t` at `(x, u, p, t)`.
    ///
    /// # Panics
    /// If `dynamics` is not the tape these buffers were made for, or a slice is too short.
    pub fn eval(&mut self, dynamics: &DynamicsTape, x: &[f64], u: &[f64], p: &[f64], t: f64) {
        assert_eq!(self.out.len(), dynamics.tape.out_len());
        dynamics
            .tape
            .eval(x, u, p, t, &mut self.work, &mut self.out);
    }

    /// All outputs: `f | A | B | ∂f/∂t`.
    pub fn outputs(&self) -> &[f64] {
        &self.out
    }

    pub fn f(&self) -> &[f64] {
        &self.out[..self.n_x]
    }

    /// Row-major `n_x × n_x`.
    pub fn a(&self) -> &[f64] {
        let n = self.n_x;
        &self.out[n..n + n * n]
    }

    /// Row-major `n_x × n_u`.
    pub fn b(&self) -> &[f64] {
        let n = self.n_x;
        &self.out[n + n * n..n + n * n + n * self.n_u]
    }

    pub fn f_t(&self) -> &[f64] {
        let n = self.n_x;
        &self.out[n + n * n + n * self.n_u..]
    }
}

// ---------------------------------------------------------------------------------------------
// Building tapes

/// Hash key of an op: constants by bit pattern, so hash-consing is exact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct OpKey(u8, [u64; 4]);

fn op_key(op: &Op) -> OpKey {
    let (slots, k) = op.operands();
    let mut payload = [0u64; 4];
    for (p, &s) in payload.iter_mut().zip(&slots[..k]) {
        *p = s as u64;
    }
    let tag = match *op {
        Op::Const(c) => return OpKey(0, [c.to_bits(), 0, 0, 0]),
        Op::State(i) => return OpKey(1, [i as u64, 0, 0, 0]),
        Op::Control(i) => return OpKey(2, [i as u64, 0, 0, 0]),
        Op::Param(i) => return OpKey(3, [i as u64, 0, 0, 0]),
        Op::Time => 4,
        Op::Neg(_) => 5,
        Op::Abs(_) => 6,
        Op::Sign(_) => 7,
        Op::Sqrt(_) => 8,
        Op::Exp(_) => 9,
        Op::Ln(_) => 10,
        Op::Sin(_) => 11,
        Op::Cos(_) => 12,
        Op::Tan(_) => 13,
        Op::Asin(_) => 14,
        Op::Acos(_) => 15,
        Op::Powi(_, n) => {
            payload[1] = n as u32 as u64;
            16
        }
        Op::Add(..) => 17,
        Op::Sub(..) => 18,
        Op::Mul(..) => 19,
        Op::Div(..) => 20,
        Op::SafeDiv(..) => 21,
        Op::Powf(..) => 22,
        Op::Atan2(..) => 23,
        Op::Min(..) => 24,
        Op::Max(..) => 25,
        Op::IfLess { .. } => 26,
        Op::Table { table, column, .. } => {
            payload[1] = table as u64;
            payload[2] = column as u64;
            27
        }
        Op::TableSlope { table, column, .. } => {
            payload[1] = table as u64;
            payload[2] = column as u64;
            28
        }
    };
    OpKey(tag, payload)
}

/// A sparse gradient: `(input index, slot of ∂/∂input)`, sorted by input index. Inputs are
/// numbered states `0..n_x`, controls `n_x..n_x + n_u`, then time.
type Gradient = Vec<(u32, Slot)>;

/// Builds tapes with hash-consing and local simplification. Every method returns the slot of
/// the (possibly pre-existing or folded) result.
#[derive(Debug, Clone)]
pub struct TapeBuilder {
    ops: Vec<Op>,
    index: HashMap<OpKey, Slot>,
    n_x: usize,
    n_u: usize,
    n_p: usize,
    tables: Vec<Table>,
}

impl TapeBuilder {
    pub fn new(n_x: usize, n_u: usize, n_p: usize) -> TapeBuilder {
        TapeBuilder {
            ops: Vec::new(),
            index: HashMap::new(),
            n_x,
            n_u,
            n_p,
            tables: Vec::new(),
        }
    }

    /// The index of `table` among the tape's tables (an equal table is added once).
    pub fn table(&mut self, table: &Table) -> u32 {
        if let Some(i) = self.tables.iter().position(|t| t == table) {
            return i as u32;
        }
        self.tables.push(table.clone());
        (self.tables.len() - 1) as u32
    }

    /// Column `column` of table `table` (from [`TapeBuilder::table`]) at `arg`.
    pub fn table_value(&mut self, table: u32, column: u32, arg: Slot) -> Slot {
        self.fold(Op::Table { table, column, arg })
    }

    /// Its slope at `arg`: the derivative from the right (see [`crate::table`]).
    pub fn table_slope(&mut self, table: u32, column: u32, arg: Slot) -> Slot {
        if self.tables.get(table as usize).map(Table::hold) == Some(crate::table::Hold::Zero) {
            return self.zero();
        }
        self.fold(Op::TableSlope { table, column, arg })
    }

    /// Number of ops so far.
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    /// The value of a slot if it is a constant.
    pub fn as_const(&self, s: Slot) -> Option<f64> {
        match self.ops.get(s as usize) {
            Some(Op::Const(c)) => Some(*c),
            _ => None,
        }
    }

    fn is(&self, s: Slot, value: f64) -> bool {
        self.as_const(s) == Some(value)
    }

    /// Appends `op` (operands already simplified) unless an identical op exists.
    fn intern(&mut self, op: Op) -> Slot {
        let key = op_key(&op);
        if let Some(&s) = self.index.get(&key) {
            return s;
        }
        let s = self.ops.len() as Slot;
        self.ops.push(op);
        self.index.insert(key, s);
        s
    }

    /// Interns `op`, folding it to a constant when all operands are constants.
    fn fold(&mut self, op: Op) -> Slot {
        let (slots, k) = op.operands();
        let mut v = [0.0; 4];
        for (vi, &s) in v.iter_mut().zip(&slots[..k]) {
            match self.as_const(s) {
                Some(c) => *vi = c,
                None => return self.intern(op),
            }
        }
        if k == 0 {
            return self.intern(op);
        }
        self.constant(op.apply(v, &self.tables))
    }

    pub fn constant(&mut self, value: f64) -> Slot {
        self.intern(Op::Const(value))
    }

    pub fn zero(&mut self) -> Slot {
        self.constant(0.0)
    }

    pub fn one(&mut self) -> Slot {
        self.constant(1.0)
    }

    /// Component `i` of the flattened state (`i < n_x`, else the finished tape fails validation).
    pub fn state(&mut self, i: usize) -> Slot {
        self.intern(Op::State(i as u32))
    }

    pub fn control(&mut self, i: usize) -> Slot {
        self.intern(Op::Control(i as u32))
    }

    pub fn param(&mut self, i: usize) -> Slot {
        self.intern(Op::Param(i as u32))
    }

    pub fn time(&mut self) -> Slot {
        self.intern(Op::Time)
    }

    /// `Some(x)` if slot `s` is `−x`.
    fn negated(&self, s: Slot) -> Option<Slot> {
        match self.ops.get(s as usize) {
            Some(Op::Neg(x)) => Some(*x),
            _ => None,
        }
    }

    pub fn add(&mut self, a: Slot, b: Slot) -> Slot {
        if self.is(a, 0.0) {
            return b;
        }
        if self.is(b, 0.0) {
            return a;
        }
        // a + (−x) = a − x
        if let Some(x) = self.negated(b) {
            return self.sub(a, x);
        }
        if let Some(x) = self.negated(a) {
            return self.sub(b, x);
        }
        self.fold(Op::Add(a.min(b), a.max(b)))
    }

    pub fn sub(&mut self, a: Slot, b: Slot) -> Slot {
        if self.is(b, 0.0) {
            return a;
        }
        if a == b {
            return self.zero();
        }
        if self.is(a, 0.0) {
            return self.neg(b);
        }
        // a − (−x) = a + x
        if let Some(x) = self.negated(b) {
            return self.add(a, x);
        }
        self.fold(Op::Sub(a, b))
    }

    pub fn mul(&mut self, a: Slot, b: Slot) -> Slot {
        // 0·a = 0 also for a non-finite `a`: the usual symbolic convention.
        if self.is(a, 0.0) || self.is(b, 0.0) {
            return self.zero();
        }
        if self.is(a, 1.0) {
            return b;
        }
        if self.is(b, 1.0) {
            return a;
        }
        if self.is(a, -1.0) {
            return self.neg(b);
        }
        if self.is(b, -1.0) {
            return self.neg(a);
        }
        // (−x)·(−y) = x·y; (−x)·c = x·(−c) for a constant c.
        match (self.negated(a), self.negated(b)) {
            (Some(x), Some(y)) => return self.mul(x, y),
            (Some(x), None) if self.as_const(b).is_some() => {
                let c = self.neg(b);
                return self.mul(x, c);
            }
            (None, Some(y)) if self.as_const(a).is_some() => {
                let c = self.neg(a);
                return self.mul(c, y);
            }
            _ => {}
        }
        self.fold(Op::Mul(a.min(b), a.max(b)))
    }

    pub fn div(&mut self, a: Slot, b: Slot) -> Slot {
        if self.is(a, 0.0) && !self.is(b, 0.0) {
            return self.zero();
        }
        if self.is(b, 1.0) {
            return a;
        }
        if self.is(b, -1.0) {
            return self.neg(a);
        }
        self.fold(Op::Div(a, b))
    }

    /// `a / b`, or 0 where `b == 0`.
    pub fn safe_div(&mut self, a: Slot, b: Slot) -> Slot {
        if self.is(a, 0.0) {
            return self.zero();
        }
        if self.is(b, 1.0) {
            return a;
        }
        self.fold(Op::SafeDiv(a, b))
    }

    pub fn neg(&mut self, a: Slot) -> Slot {
        if let Some(Op::Neg(x)) = self.ops.get(a as usize) {
            return *x;
        }
        self.fold(Op::Neg(a))
    }

    pub fn abs(&mut self, a: Slot) -> Slot {
        self.fold(Op::Abs(a))
    }

    pub fn sign(&mut self, a: Slot) -> Slot {
        self.fold(Op::Sign(a))
    }

    pub fn sqrt(&mut self, a: Slot) -> Slot {
        self.fold(Op::Sqrt(a))
    }

    pub fn exp(&mut self, a: Slot) -> Slot {
        self.fold(Op::Exp(a))
    }

    pub fn ln(&mut self, a: Slot) -> Slot {
        self.fold(Op::Ln(a))
    }

    pub fn sin(&mut self, a: Slot) -> Slot {
        self.fold(Op::Sin(a))
    }

    pub fn cos(&mut self, a: Slot) -> Slot {
        self.fold(Op::Cos(a))
    }

    pub fn tan(&mut self, a: Slot) -> Slot {
        self.fold(Op::Tan(a))
    }

    pub fn asin(&mut self, a: Slot) -> Slot {
        self.fold(Op::Asin(a))
    }

    pub fn acos(&mut self, a: Slot) -> Slot {
        self.fold(Op::Acos(a))
    }

    pub fn powi(&mut self, a: Slot, n: i32) -> Slot {
        match n {
            0 => self.one(),
            1 => a,
            _ => self.fold(Op::Powi(a, n)),
        }
    }

    /// `a^b`; a constant integer exponent (|b| ≤ 64) becomes [`Op::Powi`].
    pub fn powf(&mut self, a: Slot, b: Slot) -> Slot {
        if let Some(e) = self.as_const(b) {
            if e.fract() == 0.0 && e.abs() <= 64.0 {
                return self.powi(a, e as i32);
            }
        }
        self.fold(Op::Powf(a, b))
    }

    pub fn atan2(&mut self, y: Slot, x: Slot) -> Slot {
        self.fold(Op::Atan2(y, x))
    }

    pub fn min(&mut self, a: Slot, b: Slot) -> Slot {
        if a == b {
            return a;
        }
        self.fold(Op::Min(a.min(b), a.max(b)))
    }

    pub fn max(&mut self, a: Slot, b: Slot) -> Slot {
        if a == b {
            return a;
        }
        self.fold(Op::Max(a.min(b), a.max(b)))
    }

    /// `if a < b { then } else { otherwise }`
    pub fn if_less(&mut self, a: Slot, b: Slot, then: Slot, otherwise: Slot) -> Slot {
        if then == otherwise || a == b {
            // `a < a` is false.
            return otherwise;
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return if x < y { then } else { otherwise };
        }
        self.intern(Op::IfLess {
            a,
            b,
            then,
            otherwise,
        })
    }

    /// `Σ items` summed left to right (0 for none).
    pub fn sum(&mut self, items: &[Slot]) -> Slot {
        let mut acc = self.zero();
        for &s in items {
            acc = self.add(acc, s);
        }
        acc
    }

    /// Finishes a tape with the given outputs, dropping ops no output depends on.
    pub fn finish(&self, outputs: &[Slot]) -> Result<Tape, TapeError> {
        if let Some((output, &slot)) = outputs
            .iter()
            .enumerate()
            .find(|(_, &s)| s as usize >= self.ops.len())
        {
            return Err(TapeError::OutputOutOfRange { output, slot });
        }
        let mut live = vec![false; self.ops.len()];
        for &s in outputs {
            live[s as usize] = true;
        }
        for i in (0..self.ops.len()).rev() {
            if live[i] {
                let (slots, k) = self.ops[i].operands();
                for &s in &slots[..k] {
                    if let Some(l) = live.get_mut(s as usize) {
                        *l = true;
                    }
                }
            }
        }
        let mut renumber = vec![0 as Slot; self.ops.len()];
        let mut ops = Vec::with_capacity(live.iter().filter(|&&l| l).count());
        for (i, op) in self.ops.iter().enumerate() {
            if live[i] {
                renumber[i] = ops.len() as Slot;
                ops.push(op.map_operands(|s| renumber.get(s as usize).copied().unwrap_or(s)));
            }
        }
        let outputs = outputs.iter().map(|&s| renumber[s as usize]).collect();
        Tape::with_tables(
            ops,
            outputs,
            self.n_x,
            self.n_u,
            self.n_p,
            self.tables.clone(),
        )
    }

    /// `Σ_j partial_j · grad_j`, merged by input index; entries that fold to 0 are dropped.
    fn chain(&mut self, terms: &[(Slot, &Gradient)]) -> Gradient {
        let mut parts: Vec<(u32, Slot)> = Vec::new();
        for &(partial, grad) in terms {
            for &(k, g) in grad {
                let term = self.mul(partial, g);
                parts.push((k, term));
            }
        }
        parts.sort_by_key(|&(k, _)| k);
        let mut out: Gradient = Vec::with_capacity(parts.len());
        for (k, term) in parts {
            match out.last_mut() {
                Some((last, acc)) if *last == k => {
                    let acc2 = *acc;
                    *acc = self.add(acc2, term);
                }
                _ => out.push((k, term)),
            }
        }
        out.retain(|&(_, s)| !self.is(s, 0.0));
        out
    }

    /// The sparse gradient of op `i`, given the gradients of all earlier slots: forward-mode
    /// symbolic differentiation, one local partial per operand (built only for operands that
    /// depend on an input).
    fn gradient_of(&mut self, i: usize, grads: &[Gradient]) -> Gradient {
        let op = self.ops[i];
        let c = i as Slot;
        let g = |s: Slot| &grads[s as usize];
        let (nx, nu) = (self.n_x as u32, self.n_u as u32);
        match op {
            // Piecewise constant: zero derivative (the tables' slopes are constant on segments).
            Op::Const(_) | Op::Param(_) | Op::Sign(_) | Op::TableSlope { .. } => Vec::new(),
            Op::State(j) => vec![(j, self.one())],
            Op::Control(j) => vec![(nx + j, self.one())],
            Op::Time => vec![(nx + nu, self.one())],
            Op::Add(a, b) => {
                let one = self.one();
                self.chain(&[(one, g(a)), (one, g(b))])
            }
            Op::Sub(a, b) => {
                let (one, minus) = (self.one(), self.constant(-1.0));
                self.chain(&[(one, g(a)), (minus, g(b))])
            }
            Op::Neg(a) => {
                let minus = self.constant(-1.0);
                self.chain(&[(minus, g(a))])
            }
            Op::Mul(a, b) => self.chain(&[(b, g(a)), (a, g(b))]),
            Op::Div(a, b) | Op::SafeDiv(a, b) => {
                let safe = matches!(op, Op::SafeDiv(..));
                let one = self.one();
                let inv_b = if safe {
                    self.safe_div(one, b)
                } else {
                    self.div(one, b)
                };
                // ∂(a/b)/∂b = −(a/b)/b
                let db = if g(b).is_empty() {
                    self.zero()
                } else {
                    let q = self.mul(c, inv_b);
                    self.neg(q)
                };
                self.chain(&[(inv_b, g(a)), (db, g(b))])
            }
            _ if op.operands().1 == 1 && g(op.operands().0[0]).is_empty() => Vec::new(),
            Op::Abs(a) => {
                // d|a| = sign(a) da, with sign(0) = 0 (a subgradient).
                let s = self.sign(a);
                self.chain(&[(s, g(a))])
            }
            Op::Sqrt(a) => {
                // d√a = da / (2√a); 0 where a = 0, so d‖v‖ = 0 at v = 0 (the subgradient 0).
                let half = self.constant(0.5);
                let p = self.safe_div(half, c);
                self.chain(&[(p, g(a))])
            }
            Op::Exp(a) => self.chain(&[(c, g(a))]),
            Op::Table { table, column, arg } => {
                // The piecewise slope, from the right at a breakpoint (crate::table).
                let p = self.table_slope(table, column, arg);
                self.chain(&[(p, g(arg))])
            }
            Op::Ln(a) => {
                let one = self.one();
                let p = self.div(one, a);
                self.chain(&[(p, g(a))])
            }
            Op::Sin(a) => {
                let p = self.cos(a);
                self.chain(&[(p, g(a))])
            }
            Op::Cos(a) => {
                let s = self.sin(a);
                let p = self.neg(s);
                self.chain(&[(p, g(a))])
            }
            Op::Tan(a) => {
                let one = self.one();
                let c2 = self.mul(c, c);
                let p = self.add(one, c2);
                self.chain(&[(p, g(a))])
            }
            Op::Asin(a) | Op::Acos(a) => {
                let one = self.one();
                let a2 = self.mul(a, a);
                let r = self.sub(one, a2);
                let r = self.sqrt(r);
                let p = self.div(one, r);
                let p = if matches!(op, Op::Acos(_)) {
                    self.neg(p)
                } else {
                    p
                };
                self.chain(&[(p, g(a))])
            }
            Op::Powi(a, n) => {
                let k = self.constant(n as f64);
                let q = match n.checked_sub(1) {
                    Some(n1) => self.powi(a, n1),
                    None => self.div(c, a),
                };
                let p = self.mul(k, q);
                self.chain(&[(p, g(a))])
            }
            Op::Powf(a, b) => {
                let pa = if g(a).is_empty() {
                    self.zero()
                } else {
                    // b · a^(b−1)
                    let one = self.one();
                    let e = self.sub(b, one);
                    let q = self.powf(a, e);
                    self.mul(b, q)
                };
                let pb = if g(b).is_empty() {
                    self.zero()
                } else {
                    let l = self.ln(a);
                    self.mul(c, l)
                };
                self.chain(&[(pa, g(a)), (pb, g(b))])
            }
            Op::Atan2(y, x) => {
                // ∂atan2(y, x) = (x dy − y dx) / (x² + y²)
                let x2 = self.mul(x, x);
                let y2 = self.mul(y, y);
                let r = self.add(x2, y2);
                let py = self.div(x, r);
                let ny = self.neg(y);
                let px = self.div(ny, r);
                self.chain(&[(py, g(y)), (px, g(x))])
            }
            Op::Min(a, b) | Op::Max(a, b) => {
                // The derivative of the operand that is selected (ties pick `b` for min and
                // `a` for max, like f64::min/max's result where they differ only in sign).
                let (lo, hi) = if matches!(op, Op::Min(..)) {
                    (a, b)
                } else {
                    (b, a)
                };
                self.select_gradient(a, b, g(lo), g(hi))
            }
            Op::IfLess {
                a,
                b,
                then,
                otherwise,
            } => self.select_gradient(a, b, g(then), g(otherwise)),
        }
    }

    /// The gradient `if a < b { gt } else { go }`, entry by entry.
    fn select_gradient(&mut self, a: Slot, b: Slot, gt: &Gradient, go: &Gradient) -> Gradient {
        let zero = self.zero();
        let mut keys: Vec<u32> = gt.iter().chain(go).map(|&(k, _)| k).collect();
        keys.sort_unstable();
        keys.dedup();
        let find = |gr: &Gradient, k: u32| {
            gr.iter()
                .find(|&&(kk, _)| kk == k)
                .map(|&(_, s)| s)
                .unwrap_or(zero)
        };
        keys.into_iter()
            .map(|k| {
                let (t, o) = (find(gt, k), find(go, k));
                (k, self.if_less(a, b, t, o))
            })
            .filter(|&(_, s)| s != zero)
            .collect()
    }

    /// Differentiates `f` (one slot per state, in state order) symbolically and finishes the
    /// [`DynamicsTape`] with outputs `f`, `A = ∂f/∂x`, `B = ∂f/∂u`, `∂f/∂t`. Derivatives share
    /// subexpressions with `f` and with each other.
    ///
    /// Conventions at kinks: `d√a = 0` at `a = 0` (so `∇‖v‖ = 0` at `v = 0`), `d|a| = 0` at
    /// `a = 0`, and `min`/`max` take the derivative of the selected operand.
    pub fn dynamics(mut self, f: &[Slot]) -> Result<DynamicsTape, TapeError> {
        let (n, m) = (self.n_x, self.n_u);
        if f.len() != n {
            return Err(TapeError::Layout("one right-hand side per state"));
        }
        let values = self.finish(f)?;
        let n_values = self.ops.len();
        let mut grads: Vec<Gradient> = Vec::with_capacity(n_values);
        for i in 0..n_values {
            let g = self.gradient_of(i, &grads);
            grads.push(g);
        }
        let zero = self.zero();
        let mut outputs: Vec<Slot> = Vec::with_capacity(2 * n + n * n + n * m);
        outputs.extend_from_slice(f);
        let mut a = vec![zero; n * n];
        let mut b = vec![zero; n * m];
        let mut ft = vec![zero; n];
        for (i, &fi) in f.iter().enumerate() {
            let Some(grad) = grads.get(fi as usize) else {
                return Err(TapeError::OutputOutOfRange {
                    output: i,
                    slot: fi,
                });
            };
            for &(k, s) in grad {
                let k = k as usize;
                if k < n {
                    a[i * n + k] = s;
                } else if k < n + m {
                    b[i * m + k - n] = s;
                } else {
                    ft[i] = s;
                }
            }
        }
        let a_sparsity = a.iter().map(|&s| s != zero).collect();
        let b_sparsity = b.iter().map(|&s| s != zero).collect();
        let time_varying = ft.iter().any(|&s| s != zero);
        outputs.extend(a);
        outputs.extend(b);
        outputs.extend(ft);
        let tape = self.finish(&outputs)?;
        DynamicsTape::new(tape, values, a_sparsity, b_sparsity, time_varying)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_and_simplification_share_and_fold() {
        let mut b = TapeBuilder::new(2, 0, 0);
        let (x, y) = (b.state(0), b.state(1));
        assert_eq!(b.add(x, y), b.add(y, x), "commutative ops are canonical");
        let zero = b.zero();
        let one = b.one();
        assert_eq!(b.add(x, zero), x);
        assert_eq!(b.mul(one, x), x);
        assert_eq!(b.mul(zero, x), zero);
        assert_eq!(b.sub(x, x), zero);
        let two = b.constant(2.0);
        let three = b.constant(3.0);
        let six = b.mul(two, three);
        assert_eq!(b.as_const(six), Some(6.0));
        let n = b.neg(x);
        assert_eq!(b.neg(n), x);
    }

    #[test]
    fn eval_matches_direct_arithmetic() {
        let mut b = TapeBuilder::new(2, 1, 1);
        let (x, y, u, p, t) = (b.state(0), b.state(1), b.control(0), b.param(0), b.time());
        let s = b.sin(x);
        let e = b.exp(y);
        let q = b.div(s, e);
        let w = b.atan2(u, p);
        let r = b.powi(t, 3);
        let m = b.min(q, w);
        let out = [b.add(m, r), b.max(q, w)];
        let tape = b.finish(&out).unwrap();
        let mut work = vec![0.0; tape.work_len()];
        let mut res = vec![0.0; tape.out_len()];
        tape.eval(&[0.3, -0.2], &[0.7], &[1.5], 2.0, &mut work, &mut res);
        let (q, w) = (0.3f64.sin() / (-0.2f64).exp(), 0.7f64.atan2(1.5));
        assert_eq!(res[0], q.min(w) + 8.0);
        assert_eq!(res[1], q.max(w));
    }

    /// f = [x1·sin(x0) + u0², ‖(x0, x1)‖ + t·x1]: Jacobians against the hand derivatives.
    #[test]
    fn dynamics_jacobians_match_hand_derivatives() {
        let mut b = TapeBuilder::new(2, 1, 0);
        let (x0, x1, u, t) = (b.state(0), b.state(1), b.control(0), b.time());
        let s = b.sin(x0);
        let a = b.mul(x1, s);
        let u2 = b.mul(u, u);
        let f0 = b.add(a, u2);
        let sq = [b.mul(x0, x0), b.mul(x1, x1)];
        let ss = b.sum(&sq);
        let nrm = b.sqrt(ss);
        let tx = b.mul(t, x1);
        let f1 = b.add(nrm, tx);
        let d = b.dynamics(&[f0, f1]).unwrap();
        let mut ev = DynamicsEval::new(&d);
        let (xv, uv, tv) = ([0.4, -1.2], [0.9], 0.5);
        ev.eval(&d, &xv, &uv, &[], tv);
        let r = (xv[0] * xv[0] + xv[1] * xv[1]).sqrt();
        let a_hand = [xv[1] * xv[0].cos(), xv[0].sin(), xv[0] / r, xv[1] / r + tv];
        for (got, want) in ev.a().iter().zip(a_hand) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        assert_eq!(ev.b(), &[2.0 * uv[0], 0.0]);
        assert_eq!(ev.f_t(), &[0.0, xv[1]]);
        assert_eq!(d.b_sparsity(), &[true, false]);
        assert!(d.time_varying());
        // At x = 0 the norm's derivative is the subgradient 0, not NaN.
        ev.eval(&d, &[0.0, 0.0], &uv, &[], 0.0);
        assert!(ev.a().iter().all(|v| v.is_finite()));
        assert_eq!(ev.a()[2], 0.0);
    }

    #[test]
    fn min_max_abs_derivatives_follow_the_active_branch() {
        let mut b = TapeBuilder::new(2, 0, 0);
        let (x, y) = (b.state(0), b.state(1));
        let lo = b.min(x, y);
        let hi = b.max(x, y);
        let ab = b.abs(x);
        let d = b.dynamics(&[lo, hi]).unwrap_or_else(|e| panic!("{e}"));
        let mut ev = DynamicsEval::new(&d);
        ev.eval(&d, &[1.0, 2.0], &[], &[], 0.0);
        assert_eq!(ev.a(), &[1.0, 0.0, 0.0, 1.0]);
        ev.eval(&d, &[3.0, 2.0], &[], &[], 0.0);
        assert_eq!(ev.a(), &[0.0, 1.0, 1.0, 0.0]);
        let _ = ab;
        let mut b = TapeBuilder::new(1, 0, 0);
        let x = b.state(0);
        let ab = b.abs(x);
        let d = b.dynamics(&[ab]).unwrap();
        let mut ev = DynamicsEval::new(&d);
        ev.eval(&d, &[-2.0], &[], &[], 0.0);
        assert_eq!(ev.a(), &[-1.0]);
    }

    /// Constant folding (`Op::apply`) and evaluation (`Tape::eval_slots`) agree op by op.
    #[test]
    fn folding_agrees_with_evaluation_for_every_op() {
        let (a, b) = (0.37, -1.9);
        type Make = fn(&mut TapeBuilder, Slot, Slot) -> Slot;
        let makes: [Make; 23] = [
            |t, x, _| t.neg(x),
            |t, x, _| t.abs(x),
            |t, _, y| t.sign(y),
            |t, x, _| t.sqrt(x),
            |t, x, _| t.exp(x),
            |t, x, _| t.ln(x),
            |t, x, _| t.sin(x),
            |t, x, _| t.cos(x),
            |t, x, _| t.tan(x),
            |t, x, _| t.asin(x),
            |t, x, _| t.acos(x),
            |t, _, y| t.powi(y, 3),
            |t, x, y| t.add(x, y),
            |t, x, y| t.sub(x, y),
            |t, x, y| t.mul(x, y),
            |t, x, y| t.div(x, y),
            |t, x, y| t.safe_div(x, y),
            |t, x, y| t.powf(x, y),
            |t, x, y| t.atan2(x, y),
            |t, x, y| t.min(x, y),
            |t, x, y| t.max(x, y),
            |t, x, y| t.if_less(x, y, x, y),
            |t, x, y| t.if_less(y, x, x, y),
        ];
        for (k, make) in makes.iter().enumerate() {
            let mut folded = TapeBuilder::new(0, 0, 0);
            let (ca, cb) = (folded.constant(a), folded.constant(b));
            let s = make(&mut folded, ca, cb);
            let want = folded.as_const(s).expect("constants fold");
            let mut live = TapeBuilder::new(2, 0, 0);
            let (xa, xb) = (live.state(0), live.state(1));
            let s = make(&mut live, xa, xb);
            let tape = live.finish(&[s]).unwrap();
            let (mut work, mut out) = (vec![0.0; tape.work_len()], [0.0]);
            tape.eval(&[a, b], &[], &[], 0.0, &mut work, &mut out);
            assert!(
                out[0].to_bits() == want.to_bits() || (out[0].is_nan() && want.is_nan()),
                "op {k}: eval {} vs folded {want}",
                out[0]
            );
        }
    }

    /// A table op: value and slope against the table itself, the Jacobian against a finite
    /// difference, constant folding against evaluation, and serde with its tables.
    #[test]
    fn table_ops_evaluate_differentiate_fold_and_serialize() {
        use crate::table::Hold;
        let wind = Table::new(
            vec![0.0, 100.0, 200.0],
            vec![0.0, 1.0, 2.0, 1.0, 1.0, 1.0],
            2,
            Hold::Linear,
        )
        .unwrap();
        let mut b = TapeBuilder::new(1, 0, 0);
        let h = b.state(0);
        let two = b.constant(2.0);
        let arg = b.mul(two, h);
        let id = b.table(&wind);
        assert_eq!(b.table(&wind), id, "an equal table is added once");
        let f = [b.table_value(id, 0, arg)];
        let d = b.dynamics(&f).unwrap();
        let mut ev = DynamicsEval::new(&d);
        for x in [-3.0, 10.0, 37.0, 50.0, 80.0, 120.0] {
            ev.eval(&d, &[x], &[], &[], 0.0);
            assert_eq!(ev.f()[0], wind.value(0, 2.0 * x));
            assert_eq!(ev.a()[0], 2.0 * wind.slope(0, 2.0 * x), "chain rule at {x}");
            // A forward difference: at the breakpoint (x = 50) too, the slope is the right one.
            let hh = 1e-6;
            let (mut w, mut o) = (vec![0.0; d.tape().work_len()], vec![0.0; 1]);
            d.values().eval(&[x + hh], &[], &[], 0.0, &mut w, &mut o);
            let fd = (o[0] - ev.f()[0]) / hh;
            assert!((fd - ev.a()[0]).abs() < 1e-8, "{x}: {fd} vs {}", ev.a()[0]);
        }
        // A table of a constant folds to the table's value.
        let mut c = TapeBuilder::new(0, 0, 0);
        let k = c.constant(150.0);
        let id = c.table(&wind);
        let v = c.table_value(id, 0, k);
        assert_eq!(c.as_const(v), Some(1.5));
        // Round trip, and a tape naming a table it does not have is refused.
        let json = serde_json::to_string(&d).unwrap();
        let back: DynamicsTape = serde_json::from_str(&json).unwrap();
        assert_eq!(back, d);
        let bad = r#"{"ops":[{"State":0},{"Table":{"table":0,"column":0,"arg":0}}],"outputs":[1],"n_x":1,"n_u":0,"n_p":0}"#;
        assert!(serde_json::from_str::<Tape>(bad).is_err());
        let bad = Tape::with_tables(
            vec![
                Op::State(0),
                Op::Table {
                    table: 0,
                    column: 2,
                    arg: 0,
                },
            ],
            vec![1],
            1,
            0,
            0,
            vec![wind],
        );
        assert_eq!(bad, Err(TapeError::TableOutOfRange { op: 1 }));
    }

    #[test]
    fn deserialization_rejects_forward_references() {
        let bad = r#"{"ops":[{"Add":[1,1]},{"Const":1.0}],"outputs":[0],"n_x":0,"n_u":0,"n_p":0}"#;
        assert!(serde_json::from_str::<Tape>(bad).is_err());
        let mut b = TapeBuilder::new(1, 0, 0);
        let x = b.state(0);
        let e = b.exp(x);
        let d = b.dynamics(&[e]).unwrap();
        let json = serde_json::to_string(&d).unwrap();
        let back: DynamicsTape = serde_json::from_str(&json).unwrap();
        assert_eq!(back, d);
    }
}
