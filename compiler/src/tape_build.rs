//! Lowering a model's dynamics to a scalar tape with symbolic Jacobians (for successive
//! convexification: Szmuk & Açıkmeşe 2018 linearize `ẋ = f(x, u)` about each iterate).
//!
//! Terminology:
//! - *Flattening*: every vector and matrix op of the IR becomes scalar tape ops (row-major for
//!   matrices): `norm`, `dot`, `cross`, matrix·vector and matrix·matrix, `rotate(q, v)` through
//!   the DCM, `omega(w)`, `skew`, `transpose`, `select`, `stack`. `inv` is only of constants and
//!   is folded at build time. The tape builder hash-conses the scalar ops, so a subexpression
//!   shared by several components (`1/m`, a DCM entry) is one slot.
//! - *Variable order*: the flattened state is the model's states in declaration order, each
//!   flattened (a `vec3` is 3 components, a `quat` 4 scalar first, a `mat3` 9 row-major); the same
//!   for controls, and params are the mission's inputs in order. [`DynamicsTape::states`] etc.
//!   name the blocks.
//! - The Jacobians `A = ∂f/∂x`, `B = ∂f/∂u` (and `∂f/∂t`) come from
//!   [`runtime::tape::TapeBuilder::dynamics`]: forward-mode symbolic differentiation on the
//!   scalar tape with simplification and sharing. At kinks it uses `d‖v‖ = 0` at `v = 0` (the
//!   subgradient 0; more generally `d√a = 0` at `a = 0`), `d|a| = 0` at `a = 0`, and the derivative
//!   of the selected operand of `min`/`max`.
//!
//! The evaluation order of every flattened op follows [`crate::analysis::eval`], so `f` from the tape
//! equals the reference evaluator to rounding.

use std::collections::HashMap;
use std::fmt;

use runtime::tape::{DynamicsTape, Slot, TapeBuilder, VarLayout};

use crate::analysis::eval::eval_const;
use crate::ir::{BinaryOp, ExprArena, ExprId, Input, Mission, Model, Node, Shape, UnaryOp};

/// Why the dynamics could not be lowered to a tape.
#[derive(Debug, Clone, PartialEq)]
pub enum TapeError {
    /// A node that the right-hand side of a `der` may not contain here (`initial`, `final`,
    /// `integral`, `rate`, `tf`, `tau`).
    Unsupported { node: ExprId, what: &'static str },
    /// `inv` of a matrix that is not constant, or is singular.
    Inverse { node: ExprId },
    /// Shapes, indices or variables the checker should have rejected.
    Invalid { node: ExprId, what: &'static str },
    /// The `der` of state `state` has the wrong number of components.
    DerShape {
        state: usize,
        expected: usize,
        got: usize,
    },
    /// The model has a different number of `der`s than states.
    DerCount { states: usize, ders: usize },
    /// The finished tape failed validation (a bug in lowering).
    Tape(runtime::tape::TapeError),
}

impl fmt::Display for TapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TapeError::Unsupported { what, .. } => {
                write!(
                    f,
                    "dynamics may not use {what} (it is not a function of the current node)"
                )
            }
            TapeError::Inverse { .. } => write!(f, "inv() needs a constant, invertible matrix"),
            TapeError::Invalid { what, .. } => write!(f, "invalid dynamics expression: {what}"),
            TapeError::DerShape {
                state,
                expected,
                got,
            } => write!(
                f,
                "der of state {state} has {got} components, the state has {expected}"
            ),
            TapeError::DerCount { states, ders } => {
                write!(f, "model has {states} states but {ders} der equations")
            }
            TapeError::Tape(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for TapeError {}

impl From<runtime::tape::TapeError> for TapeError {
    fn from(e: runtime::tape::TapeError) -> TapeError {
        TapeError::Tape(e)
    }
}

/// The dynamics tape of a mission's model: outputs `f`, `A = ∂f/∂x`, `B = ∂f/∂u`, `∂f/∂t`
/// (see [`DynamicsTape`]); params are the mission's inputs.
pub fn build_dynamics_tape(mission: &Mission) -> Result<DynamicsTape, TapeError> {
    build_model_tape(&mission.exprs, &mission.model, &mission.inputs)
}

/// The flattened layouts of a model's states and controls and of the inputs (the tape's
/// params), each variable after the previous one in declaration order.
fn variable_layouts(
    model: &Model,
    inputs: &[Input],
) -> (Vec<VarLayout>, Vec<VarLayout>, Vec<VarLayout>) {
    fn layout(names: impl Iterator<Item = (String, usize)>) -> Vec<VarLayout> {
        let mut offset = 0;
        names
            .map(|(name, len)| {
                let l = VarLayout { name, offset, len };
                offset += len;
                l
            })
            .collect()
    }
    let shaped = |v: &crate::ir::Var| (v.name.clone(), v.shape.len());
    (
        layout(model.states.iter().map(shaped)),
        layout(model.controls.iter().map(shaped)),
        layout(inputs.iter().map(|i| (i.name.clone(), i.value.data.len()))),
    )
}

/// [`build_dynamics_tape`] for a model whose expressions live in `arena`.
pub fn build_model_tape(
    arena: &ExprArena,
    model: &Model,
    inputs: &[Input],
) -> Result<DynamicsTape, TapeError> {
    if model.dynamics.len() != model.states.len() {
        return Err(TapeError::DerCount {
            states: model.states.len(),
            ders: model.dynamics.len(),
        });
    }
    let (states, controls, params) = variable_layouts(model, inputs);
    let total = |l: &[VarLayout]| l.last().map_or(0, |l| l.offset + l.len);
    let mut lower = Lowering {
        arena,
        builder: TapeBuilder::new(total(&states), total(&controls), total(&params)),
        states: &states,
        controls: &controls,
        params: &params,
        values: HashMap::new(),
        tf: None,
    };
    lower.lower_all(&model.dynamics)?;
    let mut f: Vec<Slot> = Vec::with_capacity(total(&states));
    for (i, (&der, var)) in model.dynamics.iter().zip(&states).enumerate() {
        let slots = &lower.values[&der];
        if slots.len() != var.len {
            return Err(TapeError::DerShape {
                state: i,
                expected: var.len,
                got: slots.len(),
            });
        }
        f.extend_from_slice(slots);
    }
    let mut tape = lower.builder.dynamics(&f)?;
    tape.set_layout(states, controls, params)?;
    Ok(tape)
}

/// One constraint margin over the model's states and controls (≥ 0 where it holds):
/// `min_i (hi_i − lo_i)` over the components (a scalar side broadcasts), or for an equality
/// `−max_i |hi_i − lo_i|`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MarginExpr {
    pub hi: ExprId,
    pub lo: ExprId,
    pub equality: bool,
}

/// A tape with one output per margin, over the mission model's flattened states and controls
/// (the variable order of [`build_dynamics_tape`]); params are the mission's inputs. `tf` is
/// the horizon `tf` and `tau = t / tf` stand for; `fixed` gives nodes a known value (e.g.
/// `final(r)` of a solved trajectory: the glide slope's apex), lowered as constants.
pub fn build_margin_tape(
    mission: &Mission,
    margins: &[MarginExpr],
    tf: f64,
    fixed: &HashMap<ExprId, Vec<f64>>,
) -> Result<runtime::tape::Tape, TapeError> {
    let model = &mission.model;
    let (states, controls, params) = variable_layouts(model, &mission.inputs);
    let total = |l: &[VarLayout]| l.last().map_or(0, |l| l.offset + l.len);
    let mut lower = Lowering {
        arena: &mission.exprs,
        builder: TapeBuilder::new(total(&states), total(&controls), total(&params)),
        states: &states,
        controls: &controls,
        params: &params,
        values: HashMap::new(),
        tf: Some(tf),
    };
    for (&id, v) in fixed {
        let slots = v.iter().map(|&x| lower.builder.constant(x)).collect();
        lower.values.insert(id, slots);
    }
    let roots: Vec<ExprId> = margins.iter().flat_map(|m| [m.hi, m.lo]).collect();
    lower.lower_all(&roots)?;
    let mut outputs = Vec::with_capacity(margins.len());
    for m in margins {
        let (hi, lo) = (lower.value(m.hi).to_vec(), lower.value(m.lo).to_vec());
        let n = hi.len().max(lo.len());
        let pick = |v: &[Slot], i: usize| if v.len() == 1 { v[0] } else { v[i] };
        if n == 0 || (hi.len() != n && hi.len() != 1) || (lo.len() != n && lo.len() != 1) {
            return Err(TapeError::Invalid {
                node: m.hi,
                what: "constraint sides of different lengths",
            });
        }
        let b = &mut lower.builder;
        let mut out: Option<Slot> = None;
        for i in 0..n {
            let d = b.sub(pick(&hi, i), pick(&lo, i));
            let d = if m.equality {
                let a = b.abs(d);
                b.neg(a)
            } else {
                d
            };
            out = Some(match out {
                Some(o) => b.min(o, d),
                None => d,
            });
        }
        outputs.extend(out);
    }
    Ok(lower.builder.finish(&outputs)?)
}

struct Lowering<'a> {
    arena: &'a ExprArena,
    builder: TapeBuilder,
    states: &'a [VarLayout],
    controls: &'a [VarLayout],
    params: &'a [VarLayout],
    /// Flattened (row-major) slots of every lowered node.
    values: HashMap<ExprId, Vec<Slot>>,
    /// A known horizon: `tf` and `tau` lower to `tf` and `t / tf` (margins), else unsupported.
    tf: Option<f64>,
}

impl Lowering<'_> {
    /// Lowers every node the roots depend on, children first (ids are a topological order).
    fn lower_all(&mut self, roots: &[ExprId]) -> Result<(), TapeError> {
        let mut needed = vec![false; self.arena.len()];
        let mut stack: Vec<ExprId> = roots.to_vec();
        while let Some(id) = stack.pop() {
            let Some(seen) = needed.get_mut(id.0 as usize) else {
                return Err(TapeError::Invalid {
                    node: id,
                    what: "node outside the arena",
                });
            };
            if !*seen {
                *seen = true;
                // A node given a value already (`build_margin_tape`'s `fixed`) needs no
                // children.
                if !self.values.contains_key(&id) {
                    stack.extend(self.arena.node(id).children());
                }
            }
        }
        for (i, _) in needed.iter().enumerate().filter(|(_, &n)| n) {
            let id = ExprId(i as u32);
            if self.values.contains_key(&id) {
                continue;
            }
            let slots = self.lower(id)?;
            self.values.insert(id, slots);
        }
        Ok(())
    }

    fn value(&self, id: ExprId) -> &[Slot] {
        // Children are lowered before parents (see `lower_all`).
        self.values.get(&id).map_or(&[], |v| v.as_slice())
    }

    fn load(
        &mut self,
        id: ExprId,
        blocks: &[VarLayout],
        i: usize,
        make: fn(&mut TapeBuilder, usize) -> Slot,
    ) -> Result<Vec<Slot>, TapeError> {
        let block = blocks.get(i).ok_or(TapeError::Invalid {
            node: id,
            what: "unknown state, control or input",
        })?;
        Ok((block.offset..block.offset + block.len)
            .map(|k| make(&mut self.builder, k))
            .collect())
    }

    fn lower(&mut self, id: ExprId) -> Result<Vec<Slot>, TapeError> {
        let unsupported = |what| Err(TapeError::Unsupported { node: id, what });
        match self.arena.node(id) {
            Node::Const(t) => Ok(t.data.iter().map(|&v| self.builder.constant(v)).collect()),
            Node::Input(i) => self.load(id, self.params, *i, TapeBuilder::param),
            Node::State(i) => self.load(id, self.states, *i, TapeBuilder::state),
            Node::Control(i) => self.load(id, self.controls, *i, TapeBuilder::control),
            Node::Time => Ok(vec![self.builder.time()]),
            Node::FinalTime => match self.tf {
                Some(tf) => Ok(vec![self.builder.constant(tf)]),
                None => unsupported("tf"),
            },
            Node::NormalizedTime => match self.tf {
                Some(tf) => {
                    let t = self.builder.time();
                    let inv = self.builder.constant(1.0 / tf);
                    Ok(vec![self.builder.mul(t, inv)])
                }
                None => unsupported("tau"),
            },
            Node::Initial(_) => unsupported("initial()"),
            Node::Final(_) => unsupported("final()"),
            Node::Integral(_) => unsupported("integral()"),
            Node::Rate(_) => unsupported("rate()"),
            Node::Select(a, ix) => {
                let a = self.value(*a);
                ix.iter()
                    .map(|&i| {
                        a.get(i).copied().ok_or(TapeError::Invalid {
                            node: id,
                            what: "index out of range",
                        })
                    })
                    .collect()
            }
            Node::Stack(items) => Ok(items.iter().flat_map(|&e| self.value(e).to_vec()).collect()),
            Node::Unary(op, a) => self.unary(id, *op, *a),
            Node::Binary(op, a, b) => self.binary(id, *op, *a, *b),
            Node::Table(t, a) => {
                // One table op per entry; its derivative is the table's piecewise slope
                // (from the right at a breakpoint, 0 where clamped: runtime::table).
                let &[x] = self.value(*a) else {
                    return Err(TapeError::Invalid {
                        node: id,
                        what: "a table of a non-scalar",
                    });
                };
                let table = self.builder.table(&t.data);
                Ok((0..t.data.width() as u32)
                    .map(|c| self.builder.table_value(table, c, x))
                    .collect())
            }
        }
    }

    fn unary(&mut self, id: ExprId, op: UnaryOp, a_id: ExprId) -> Result<Vec<Slot>, TapeError> {
        let a = self.value(a_id).to_vec();
        let shape = self.arena.shape(a_id);
        let b = &mut self.builder;
        let invalid = |what| TapeError::Invalid { node: id, what };
        let map = |b: &mut TapeBuilder, f: fn(&mut TapeBuilder, Slot) -> Slot| {
            a.iter().map(|&s| f(b, s)).collect::<Vec<_>>()
        };
        Ok(match op {
            UnaryOp::Neg => map(b, TapeBuilder::neg),
            UnaryOp::Abs => map(b, TapeBuilder::abs),
            UnaryOp::Sqrt => map(b, TapeBuilder::sqrt),
            UnaryOp::Exp => map(b, TapeBuilder::exp),
            UnaryOp::Ln => map(b, TapeBuilder::ln),
            UnaryOp::Sin => map(b, TapeBuilder::sin),
            UnaryOp::Cos => map(b, TapeBuilder::cos),
            UnaryOp::Tan => map(b, TapeBuilder::tan),
            UnaryOp::Asin => map(b, TapeBuilder::asin),
            UnaryOp::Acos => map(b, TapeBuilder::acos),
            UnaryOp::Norm => {
                // ‖a‖ = √(Σ aᵢ²); its derivative at 0 is the subgradient 0 (see module docs).
                let squares: Vec<Slot> = a.iter().map(|&s| b.mul(s, s)).collect();
                let sum = b.sum(&squares);
                vec![b.sqrt(sum)]
            }
            UnaryOp::Transpose => match shape {
                Shape::Matrix(r, c) => (0..c)
                    .flat_map(|j| (0..r).map(move |i| (i, j)))
                    .map(|(i, j)| a[i * c + j])
                    .collect(),
                _ => a,
            },
            UnaryOp::Inv => match shape {
                Shape::Scalar => {
                    let one = b.one();
                    vec![b.div(one, a[0])]
                }
                // inv of a constant matrix is folded by the reference evaluator.
                _ => {
                    let t = eval_const(self.arena, id).ok_or(TapeError::Inverse { node: id })?;
                    t.data.iter().map(|&v| b.constant(v)).collect()
                }
            },
            UnaryOp::Skew => {
                let [x, y, z] = three(&a).ok_or(invalid("skew needs a 3-vector"))?;
                let zero = b.zero();
                let (nx, ny, nz) = (b.neg(x), b.neg(y), b.neg(z));
                vec![zero, nz, y, z, zero, nx, ny, x, zero]
            }
            UnaryOp::Dcm => {
                let q: [Slot; 4] = a
                    .as_slice()
                    .try_into()
                    .map_err(|_| invalid("dcm needs a quaternion"))?;
                dcm(b, q).concat()
            }
            UnaryOp::Omega => {
                let [x, y, z] = three(&a).ok_or(invalid("omega needs a 3-vector"))?;
                let zero = b.zero();
                let (nx, ny, nz) = (b.neg(x), b.neg(y), b.neg(z));
                // Szmuk & Açıkmeşe 2018: q̇ = ½ Ω(ω) q, q scalar first (as crate::analysis::eval::omega).
                vec![
                    zero, nx, ny, nz, //
                    x, zero, z, ny, //
                    y, nz, zero, x, //
                    z, y, nx, zero,
                ]
            }
        })
    }

    fn binary(
        &mut self,
        id: ExprId,
        op: BinaryOp,
        a_id: ExprId,
        b_id: ExprId,
    ) -> Result<Vec<Slot>, TapeError> {
        let (a, c) = (self.value(a_id).to_vec(), self.value(b_id).to_vec());
        let (sa, sc) = (self.arena.shape(a_id), self.arena.shape(b_id));
        let b = &mut self.builder;
        let invalid = |what| TapeError::Invalid { node: id, what };
        let zip = |b: &mut TapeBuilder, f: fn(&mut TapeBuilder, Slot, Slot) -> Slot| {
            if a.len() == c.len() {
                Ok(a.iter().zip(&c).map(|(&x, &y)| f(b, x, y)).collect())
            } else if c.len() == 1 {
                Ok(a.iter().map(|&x| f(b, x, c[0])).collect())
            } else if a.len() == 1 {
                Ok(c.iter().map(|&y| f(b, a[0], y)).collect())
            } else {
                Err(invalid("mismatched shapes"))
            }
        };
        match op {
            BinaryOp::Add => zip(b, TapeBuilder::add),
            BinaryOp::Sub => zip(b, TapeBuilder::sub),
            BinaryOp::Div => zip(b, TapeBuilder::div),
            BinaryOp::Pow => zip(b, TapeBuilder::powf),
            BinaryOp::Min => zip(b, TapeBuilder::min),
            BinaryOp::Max => zip(b, TapeBuilder::max),
            BinaryOp::Atan2 => zip(b, TapeBuilder::atan2),
            BinaryOp::Mul => match (sa, sc) {
                (Shape::Scalar, _) | (_, Shape::Scalar) => zip(b, TapeBuilder::mul),
                (Shape::Matrix(r, k), Shape::Vector(n)) if k == n => Ok(matmul(b, &a, &c, r, k, 1)),
                (Shape::Matrix(r, k), Shape::Matrix(k2, cols)) if k == k2 => {
                    Ok(matmul(b, &a, &c, r, k, cols))
                }
                _ => Err(invalid("mismatched shapes in *")),
            },
            BinaryOp::Dot => {
                if a.len() != c.len() {
                    return Err(invalid("dot of different lengths"));
                }
                let products: Vec<Slot> = a.iter().zip(&c).map(|(&x, &y)| b.mul(x, y)).collect();
                Ok(vec![b.sum(&products)])
            }
            BinaryOp::Cross => {
                let x = three(&a).ok_or(invalid("cross needs 3-vectors"))?;
                let y = three(&c).ok_or(invalid("cross needs 3-vectors"))?;
                let mut out = Vec::with_capacity(3);
                for (i, j) in [(1, 2), (2, 0), (0, 1)] {
                    let p = b.mul(x[i], y[j]);
                    let q = b.mul(x[j], y[i]);
                    out.push(b.sub(p, q));
                }
                Ok(out)
            }
            BinaryOp::Rotate => {
                let q: [Slot; 4] = a
                    .as_slice()
                    .try_into()
                    .map_err(|_| invalid("rotate needs a quaternion"))?;
                let v = three(&c).ok_or(invalid("rotate needs a 3-vector"))?;
                let r = dcm(b, q);
                Ok(r.iter()
                    .map(|row| {
                        let p = [
                            b.mul(row[0], v[0]),
                            b.mul(row[1], v[1]),
                            b.mul(row[2], v[2]),
                        ];
                        b.sum(&p)
                    })
                    .collect())
            }
        }
    }
}

fn three(a: &[Slot]) -> Option<[Slot; 3]> {
    a.try_into().ok()
}

/// Row-major `r × k` times `k × cols`, each entry summed left to right as in `crate::analysis::eval`.
fn matmul(
    b: &mut TapeBuilder,
    lhs: &[Slot],
    rhs: &[Slot],
    r: usize,
    k: usize,
    cols: usize,
) -> Vec<Slot> {
    let mut out = Vec::with_capacity(r * cols);
    for i in 0..r {
        for j in 0..cols {
            let products: Vec<Slot> = (0..k)
                .map(|l| b.mul(lhs[i * k + l], rhs[l * cols + j]))
                .collect();
            out.push(b.sum(&products));
        }
    }
    out
}

/// The body → inertial DCM of quaternion `[w, x, y, z]`, entry by entry as `crate::analysis::eval::dcm`.
fn dcm(b: &mut TapeBuilder, q: [Slot; 4]) -> [[Slot; 3]; 3] {
    let [w, x, y, z] = q;
    let one = b.one();
    let two = b.constant(2.0);
    // 1 − 2 (a² + c²)
    let mut diag = |a: Slot, c: Slot| {
        let a2 = b.mul(a, a);
        let c2 = b.mul(c, c);
        let s = b.add(a2, c2);
        let s = b.mul(two, s);
        b.sub(one, s)
    };
    let d = [diag(y, z), diag(x, z), diag(x, y)];
    // 2 (a c ∓ e f)
    let mut off = |a: Slot, c: Slot, e: Slot, f: Slot, plus: bool| {
        let p = b.mul(a, c);
        let q = b.mul(e, f);
        let s = if plus { b.add(p, q) } else { b.sub(p, q) };
        b.mul(two, s)
    };
    [
        [d[0], off(x, y, w, z, false), off(x, z, w, y, true)],
        [off(x, y, w, z, true), d[1], off(y, z, w, x, false)],
        [off(x, z, w, y, false), off(y, z, w, x, true), d[2]],
    ]
}
