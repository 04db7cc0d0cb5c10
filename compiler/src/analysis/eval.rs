//! Reference numeric evaluation of the expression DAG at one point.
//!
//! This is the plain, allocating evaluator: constant folding in the checker, post-solve checks,
//! finite-difference tests. Hot loops (SCvx discretization) compile the DAG to a tape instead.

use std::collections::HashMap;

use crate::ir::{BinaryOp, ExprArena, ExprId, Node, Shape, Tensor, UnaryOp};

/// Where to evaluate: the value of every state and control (in model order), time, tf, inputs.
#[derive(Debug, Clone, Copy)]
pub struct Point<'a> {
    pub states: &'a [Tensor],
    pub controls: &'a [Tensor],
    pub t: f64,
    pub tf: f64,
    pub inputs: &'a [Tensor],
}

impl Point<'_> {
    /// A point with no variables: evaluates only constants (and `inputs`).
    pub const EMPTY: Point<'static> = Point {
        states: &[],
        controls: &[],
        t: 0.0,
        tf: 0.0,
        inputs: &[],
    };
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EvalError {
    /// A node needs the whole trajectory (`initial`, `final`, `integral`, `rate`).
    NeedsTrajectory,
    /// A state, control or input that the point does not provide.
    Unbound,
    /// Shapes that the checker should have rejected (e.g. `inv` of a singular matrix).
    Invalid(&'static str),
}

/// Evaluates `id` at `at`.
pub fn eval(arena: &ExprArena, id: ExprId, at: &Point) -> Result<Tensor, EvalError> {
    Evaluator {
        arena,
        at,
        memo: HashMap::new(),
    }
    .eval(id)
}

/// Evaluates a node that depends on constants only; `None` if it depends on anything else.
pub fn eval_const(arena: &ExprArena, id: ExprId) -> Option<Tensor> {
    eval(arena, id, &Point::EMPTY).ok()
}

/// `id` from constants and the mission's inputs alone (`None` if it needs a variable or time).
pub fn eval_fixed(arena: &ExprArena, id: ExprId, inputs: &[Tensor]) -> Option<Tensor> {
    let at = Point {
        inputs,
        ..Point::EMPTY
    };
    eval(arena, id, &at).ok()
}

/// [`eval_fixed`] of a scalar, when it is finite.
pub fn fixed_scalar(arena: &ExprArena, id: ExprId, inputs: &[Tensor]) -> Option<f64> {
    let v = eval_fixed(arena, id, inputs)?;
    (v.data.len() == 1 && v.data[0].is_finite()).then(|| v.data[0])
}

struct Evaluator<'a> {
    arena: &'a ExprArena,
    at: &'a Point<'a>,
    memo: HashMap<ExprId, Tensor>,
}

impl Evaluator<'_> {
    fn eval(&mut self, id: ExprId) -> Result<Tensor, EvalError> {
        if let Some(t) = self.memo.get(&id) {
            return Ok(t.clone());
        }
        let value = self.compute(id)?;
        self.memo.insert(id, value.clone());
        Ok(value)
    }

    fn compute(&mut self, id: ExprId) -> Result<Tensor, EvalError> {
        let at = self.at;
        let lookup = |xs: &[Tensor], i: usize| xs.get(i).cloned().ok_or(EvalError::Unbound);
        Ok(match self.arena.node(id) {
            Node::Const(t) => t.clone(),
            Node::Input(i) => lookup(at.inputs, *i)?,
            Node::State(i) => lookup(at.states, *i)?,
            Node::Control(i) => lookup(at.controls, *i)?,
            Node::Time => Tensor::scalar(at.t),
            Node::FinalTime => Tensor::scalar(at.tf),
            Node::NormalizedTime => Tensor::scalar(if at.tf != 0.0 { at.t / at.tf } else { 0.0 }),
            Node::Unary(op, a) => {
                let a = self.eval(*a)?;
                unary(*op, &a)?
            }
            Node::Binary(op, a, b) => {
                let a = self.eval(*a)?;
                let b = self.eval(*b)?;
                binary(*op, &a, &b)?
            }
            Node::Select(a, ix) => {
                let a = self.eval(*a)?;
                let data = ix
                    .iter()
                    .map(|&i| a.data.get(i).copied().ok_or(EvalError::Invalid("index")))
                    .collect::<Result<Vec<_>, _>>()?;
                if data.len() == 1 {
                    Tensor::scalar(data[0])
                } else {
                    Tensor::vector(data)
                }
            }
            Node::Stack(items) => {
                let parts = items
                    .iter()
                    .map(|&e| self.eval(e))
                    .collect::<Result<Vec<_>, _>>()?;
                stack(&parts)?
            }
            Node::Table(t, a) => {
                let a = self.eval(*a)?;
                let x = scalar_of(&a).ok_or(EvalError::Invalid("table of a non-scalar"))?;
                t.eval(x)
            }
            Node::Initial(_) | Node::Final(_) | Node::Integral(_) | Node::Rate(_) => {
                return Err(EvalError::NeedsTrajectory)
            }
        })
    }
}

fn map(a: &Tensor, f: impl Fn(f64) -> f64) -> Tensor {
    Tensor {
        shape: a.shape,
        data: a.data.iter().map(|&x| f(x)).collect(),
    }
}

fn scalar_of(a: &Tensor) -> Option<f64> {
    (a.shape == Shape::Scalar).then(|| a.data[0])
}

fn vec3(a: &Tensor) -> Result<[f64; 3], EvalError> {
    match a.data.as_slice() {
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(EvalError::Invalid("expected a 3-vector")),
    }
}

fn matrix(rows: usize, cols: usize, data: Vec<f64>) -> Tensor {
    Tensor {
        shape: Shape::Matrix(rows, cols),
        data,
    }
}

/// Body → inertial rotation matrix of a unit quaternion `[w, x, y, z]` (scalar first).
pub fn dcm(q: &[f64]) -> [[f64; 3]; 3] {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Ω(ω) with q̇ = ½ Ω(ω) q for body rates ω and q scalar first (Szmuk & Açıkmeşe 2018).
pub fn omega(w: [f64; 3]) -> [[f64; 4]; 4] {
    let [x, y, z] = w;
    [
        [0.0, -x, -y, -z],
        [x, 0.0, z, -y],
        [y, -z, 0.0, x],
        [z, y, -x, 0.0],
    ]
}

fn unary(op: UnaryOp, a: &Tensor) -> Result<Tensor, EvalError> {
    Ok(match op {
        UnaryOp::Neg => map(a, |x| -x),
        UnaryOp::Norm => Tensor::scalar(a.data.iter().map(|x| x * x).sum::<f64>().sqrt()),
        UnaryOp::Abs => map(a, f64::abs),
        UnaryOp::Sqrt => map(a, f64::sqrt),
        UnaryOp::Exp => map(a, f64::exp),
        UnaryOp::Ln => map(a, f64::ln),
        UnaryOp::Sin => map(a, f64::sin),
        UnaryOp::Cos => map(a, f64::cos),
        UnaryOp::Tan => map(a, f64::tan),
        UnaryOp::Asin => map(a, f64::asin),
        UnaryOp::Acos => map(a, f64::acos),
        UnaryOp::Transpose => match a.shape {
            Shape::Matrix(r, c) => {
                let mut data = vec![0.0; r * c];
                for i in 0..r {
                    for j in 0..c {
                        data[j * r + i] = a.data[i * c + j];
                    }
                }
                matrix(c, r, data)
            }
            _ => a.clone(),
        },
        UnaryOp::Inv => match a.shape {
            Shape::Matrix(n, m) if n == m => matrix(n, n, invert(n, &a.data)?),
            Shape::Scalar if a.data[0] != 0.0 => Tensor::scalar(1.0 / a.data[0]),
            _ => return Err(EvalError::Invalid("inv needs a square matrix")),
        },
        UnaryOp::Skew => {
            let [x, y, z] = vec3(a)?;
            matrix(3, 3, vec![0.0, -z, y, z, 0.0, -x, -y, x, 0.0])
        }
        UnaryOp::Dcm => {
            if a.data.len() != 4 {
                return Err(EvalError::Invalid("dcm needs a quaternion"));
            }
            matrix(3, 3, dcm(&a.data).concat())
        }
        UnaryOp::Omega => matrix(4, 4, omega(vec3(a)?).concat()),
    })
}

/// Gauss–Jordan inverse with partial pivoting (row-major `n × n`).
fn invert(n: usize, data: &[f64]) -> Result<Vec<f64>, EvalError> {
    let mut a = data.to_vec();
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))
            .unwrap_or(col);
        if a[pivot * n + col].abs() < 1e-300 {
            return Err(EvalError::Invalid("singular matrix"));
        }
        for k in 0..n {
            a.swap(col * n + k, pivot * n + k);
            inv.swap(col * n + k, pivot * n + k);
        }
        let p = a[col * n + col];
        for k in 0..n {
            a[col * n + k] /= p;
            inv[col * n + k] /= p;
        }
        for row in 0..n {
            if row != col {
                let f = a[row * n + col];
                if f != 0.0 {
                    for k in 0..n {
                        a[row * n + k] -= f * a[col * n + k];
                        inv[row * n + k] -= f * inv[col * n + k];
                    }
                }
            }
        }
    }
    Ok(inv)
}

fn zip(a: &Tensor, b: &Tensor, f: impl Fn(f64, f64) -> f64) -> Result<Tensor, EvalError> {
    if a.shape == b.shape {
        Ok(Tensor {
            shape: a.shape,
            data: a.data.iter().zip(&b.data).map(|(&x, &y)| f(x, y)).collect(),
        })
    } else if let Some(y) = scalar_of(b) {
        Ok(map(a, |x| f(x, y)))
    } else if let Some(x) = scalar_of(a) {
        Ok(map(b, |y| f(x, y)))
    } else {
        Err(EvalError::Invalid("mismatched shapes"))
    }
}

fn binary(op: BinaryOp, a: &Tensor, b: &Tensor) -> Result<Tensor, EvalError> {
    Ok(match op {
        BinaryOp::Add => zip(a, b, |x, y| x + y)?,
        BinaryOp::Sub => zip(a, b, |x, y| x - y)?,
        BinaryOp::Div => zip(a, b, |x, y| x / y)?,
        BinaryOp::Pow => zip(a, b, f64::powf)?,
        BinaryOp::Min => zip(a, b, f64::min)?,
        BinaryOp::Max => zip(a, b, f64::max)?,
        BinaryOp::Atan2 => zip(a, b, f64::atan2)?,
        BinaryOp::Mul => multiply(a, b)?,
        BinaryOp::Dot => {
            if a.data.len() != b.data.len() {
                return Err(EvalError::Invalid("dot of different lengths"));
            }
            Tensor::scalar(a.data.iter().zip(&b.data).map(|(x, y)| x * y).sum())
        }
        BinaryOp::Cross => {
            let [a1, a2, a3] = vec3(a)?;
            let [b1, b2, b3] = vec3(b)?;
            Tensor::vector(vec![
                a2 * b3 - a3 * b2,
                a3 * b1 - a1 * b3,
                a1 * b2 - a2 * b1,
            ])
        }
        BinaryOp::Rotate => {
            if a.data.len() != 4 {
                return Err(EvalError::Invalid("rotate needs a quaternion"));
            }
            let r = dcm(&a.data);
            let v = vec3(b)?;
            Tensor::vector(
                r.iter()
                    .map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
                    .collect(),
            )
        }
    })
}

fn multiply(a: &Tensor, b: &Tensor) -> Result<Tensor, EvalError> {
    if scalar_of(a).is_some() || scalar_of(b).is_some() {
        return zip(a, b, |x, y| x * y);
    }
    match (a.shape, b.shape) {
        (Shape::Matrix(r, k), Shape::Vector(n)) if k == n => Ok(Tensor::vector(
            (0..r)
                .map(|i| (0..k).map(|j| a.data[i * k + j] * b.data[j]).sum())
                .collect(),
        )),
        (Shape::Matrix(r, k), Shape::Matrix(k2, c)) if k == k2 => {
            let mut data = vec![0.0; r * c];
            for i in 0..r {
                for j in 0..c {
                    data[i * c + j] = (0..k).map(|l| a.data[i * k + l] * b.data[l * c + j]).sum();
                }
            }
            Ok(matrix(r, c, data))
        }
        _ => Err(EvalError::Invalid("mismatched shapes in *")),
    }
}

fn stack(parts: &[Tensor]) -> Result<Tensor, EvalError> {
    if parts.iter().all(|p| p.shape == Shape::Scalar) {
        return Ok(Tensor::vector(parts.iter().map(|p| p.data[0]).collect()));
    }
    match parts.first().map(|p| p.shape) {
        Some(Shape::Vector(n)) if parts.iter().all(|p| p.shape == Shape::Vector(n)) => Ok(matrix(
            parts.len(),
            n,
            parts.iter().flat_map(|p| p.data.iter().copied()).collect(),
        )),
        _ => Err(EvalError::Invalid("stack of mixed shapes")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::Dim;

    #[test]
    fn folds_shared_subexpressions_once_and_correctly() {
        let mut ar = ExprArena::default();
        let v = ar.constant(Tensor::vector(vec![3.0, 4.0, 0.0]), Dim::NONE);
        let n = ar.intern(Node::Unary(UnaryOp::Norm, v), Shape::Scalar, Dim::NONE);
        let n2 = ar.intern(Node::Unary(UnaryOp::Norm, v), Shape::Scalar, Dim::NONE);
        assert_eq!(n, n2, "hash-consing gives one node");
        let s = ar.intern(Node::Binary(BinaryOp::Mul, n, n), Shape::Scalar, Dim::NONE);
        assert_eq!(eval_const(&ar, s), Some(Tensor::scalar(25.0)));
    }

    #[test]
    fn dcm_of_quarter_turn_about_z_maps_x_to_y() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let r = dcm(&[h, 0.0, 0.0, h]);
        let x = [1.0, 0.0, 0.0];
        let y: Vec<f64> = r
            .iter()
            .map(|row| row.iter().zip(&x).map(|(a, b)| a * b).sum())
            .collect();
        assert!((y[0]).abs() < 1e-12 && (y[1] - 1.0).abs() < 1e-12 && y[2].abs() < 1e-12);
    }

    #[test]
    fn inverse_times_matrix_is_identity() {
        let m = [4.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 2.0];
        let inv = invert(3, &m).unwrap();
        let p = multiply(&matrix(3, 3, m.to_vec()), &matrix(3, 3, inv)).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((p.data[i * 3 + j] - e).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn omega_gives_half_body_rate_at_identity() {
        let o = omega([0.1, -0.2, 0.3]);
        let col0: Vec<f64> = o.iter().map(|row| row[0]).collect();
        assert_eq!(col0, vec![0.0, 0.1, -0.2, 0.3]);
    }
}
