//! IR expressions → straight-line Rust: the code an emitted solver crate runs where the
//! compiler evaluates the IR (`crate::analysis::eval`), with no interpreter at run time.
//!
//! A generated function reads a [`POINT`]: the model's states and controls at the current,
//! first and last node and the mission's inputs as flat SI slices (each variable's entries
//! row-major, in declaration order: [`Layout`]), the nodes' times and `tf`; it writes the
//! entries of its expressions into `out`. `initial(e)` and `final(e)` are `e` at the first and
//! last node (`endpoint::eval_at`). Every tensor is scalarized at
//! generation time: one `let` per computed entry, constants folded in as literals, shared
//! subexpressions (the arena is hash-consed) computed once. The arithmetic is `eval.rs`'s,
//! operation for operation and in the same order (sums left to right, `dcm` and `rotate` with
//! its formulas), so a generated function gives the evaluator's values exactly (IEEE equality;
//! `tests/emit_expr.rs` compiles the functions of every shipped mission and compares).
//!
//! A table call is `runtime::table::Table::value`'s lookup, written into the function with the
//! table's keys and values as constants. Not generated (an [`ExprCodeError`] that names the
//! node): `integral` and `rate` (they need the whole trajectory, not three nodes) and `inv` of
//! a non-constant matrix.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Arc;

use runtime::table::Hold;

use crate::analysis::eval::eval_const;
use crate::ir::{BinaryOp, ExprArena, ExprId, Mission, Node, Shape, Table, UnaryOp};

/// Where each variable's entries start in the flat slices a generated function reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub states: Vec<usize>,
    pub controls: Vec<usize>,
    pub inputs: Vec<usize>,
}

fn offsets(lens: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut at = 0;
    lens.map(|n| {
        let o = at;
        at += n;
        o
    })
    .collect()
}

impl Layout {
    /// The mission's variables in declaration order.
    pub fn of(mission: &Mission) -> Layout {
        Layout {
            states: offsets(mission.model.states.iter().map(|v| v.shape.len())),
            controls: offsets(mission.model.controls.iter().map(|v| v.shape.len())),
            inputs: offsets(mission.inputs.iter().map(|v| v.value.shape.len())),
        }
    }
}

/// An expression the generator does not turn into code.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExprCodeError {
    pub node: ExprId,
    pub what: String,
}

impl std::fmt::Display for ExprCodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.what)
    }
}

/// A Rust `f64` literal for `x` (non-finite values by name; negative ones in parentheses, so
/// that the literal can stand anywhere in an expression).
pub fn literal(x: f64) -> String {
    if x.is_nan() {
        "f64::NAN".into()
    } else if x == f64::INFINITY {
        "f64::INFINITY".into()
    } else if x == f64::NEG_INFINITY {
        "f64::NEG_INFINITY".into()
    } else if x.is_sign_negative() {
        format!("({x:?}_f64)")
    } else {
        format!("{x:?}_f64")
    }
}

/// The type generated functions read, written once into a crate that holds them.
pub const POINT: &str = "\
/// One node of a trajectory: the model's states and controls (flat, SI) and its time.
#[derive(Debug, Clone, Copy)]
pub struct Node<'a> {
    pub s: &'a [f64],
    pub c: &'a [f64],
    pub t: f64,
}

/// A whole trajectory: the states and controls at every node, node-major (flat, SI), and the
/// node times; what `integral` and `rate` read (empty where a function is evaluated at three
/// nodes only).
#[derive(Debug, Clone, Copy)]
pub struct Trajectory<'a> {
    pub s: &'a [f64],
    pub c: &'a [f64],
    pub t: &'a [f64],
}

impl Trajectory<'_> {
    pub const EMPTY: Trajectory<'static> = Trajectory {
        s: &[],
        c: &[],
        t: &[],
    };
}

/// Where generated functions are evaluated: the current node, the first and the last (for
/// `initial` and `final`), the inputs (flat, SI) and the time of flight; the current node's
/// index `k` in the whole trajectory `all`.
#[derive(Debug, Clone, Copy)]
pub struct Point<'a> {
    pub now: Node<'a>,
    pub first: Node<'a>,
    pub last: Node<'a>,
    pub p: &'a [f64],
    pub tf: f64,
    pub k: usize,
    pub all: Trajectory<'a>,
}
";

/// Which node a subexpression is evaluated at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum At {
    Now,
    First,
    Last,
}

impl At {
    fn field(self) -> &'static str {
        match self {
            At::Now => "now",
            At::First => "first",
            At::Last => "last",
        }
    }
}

/// Generates the body of one function: `let` lines and, per expression, its entries.
struct Gen<'a> {
    arena: &'a ExprArena,
    layout: &'a Layout,
    memo: HashMap<(At, ExprId), Vec<String>>,
    at: At,
    /// `let` lines in order: (local, value).
    lets: Vec<(String, String)>,
    next: usize,
    sigma: Option<Sigma>,
    /// The tables called, in order of first call (`T{i}_KEYS`, `T{i}_VALUES` in the function).
    tables: Vec<Arc<Table>>,
    /// `integral` and `rate` are generated (over `Point::all`): [`function_on_trajectory`].
    whole: bool,
    /// The functions of the arguments of `integral` and `rate`, nested in the function:
    /// (name, code).
    nested: Vec<(String, String)>,
}

/// The most entries an `integral` or `rate` argument may have (the helpers' stack buffers).
const MAX_AGGREGATE: usize = 64;

/// `norm(T)` read as a variable of its own: the lossless slack `σ` of a thrust-homogeneous
/// constraint (`T ↦ u`, `‖T‖ ↦ σ`, Açıkmeşe & Ploen 2007 Eq. 20), which the generated function
/// reads from the controls slice at `slot` (past the model's controls).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sigma {
    /// The thrust control's index in the model.
    pub control: usize,
    /// Where `σ` sits in the controls slice.
    pub slot: usize,
}

impl Gen<'_> {
    fn bind(&mut self, value: String) -> String {
        let name = format!("v{}", self.next);
        self.next += 1;
        self.lets.push((name.clone(), value));
        name
    }

    fn err(id: ExprId, what: &str) -> ExprCodeError {
        ExprCodeError {
            node: id,
            what: what.to_string(),
        }
    }

    /// The entries of `id`: atoms (a literal, a slice entry or a local), row-major.
    fn entries(&mut self, id: ExprId) -> Result<Vec<String>, ExprCodeError> {
        if let Some(v) = self.memo.get(&(self.at, id)) {
            return Ok(v.clone());
        }
        let v = self.compute(id)?;
        self.memo.insert((self.at, id), v.clone());
        Ok(v)
    }

    /// The entries of `id` at another node (`initial`, `final`).
    fn entries_at(&mut self, at: At, id: ExprId) -> Result<Vec<String>, ExprCodeError> {
        let outer = std::mem::replace(&mut self.at, at);
        let v = self.entries(id);
        self.at = outer;
        v
    }

    fn slot(
        base: &str,
        offset: Option<&usize>,
        len: usize,
        id: ExprId,
    ) -> Result<Vec<String>, ExprCodeError> {
        let o = *offset.ok_or_else(|| Self::err(id, "a variable outside the layout"))?;
        Ok((0..len).map(|k| format!("{base}[{}]", o + k)).collect())
    }

    fn compute(&mut self, id: ExprId) -> Result<Vec<String>, ExprCodeError> {
        let arena = self.arena;
        let shape = arena.shape(id);
        let node = self.at.field();
        Ok(match arena.node(id) {
            Node::Const(t) => t.data.iter().map(|&x| literal(x)).collect(),
            Node::Input(i) => Self::slot("x.p", self.layout.inputs.get(*i), shape.len(), id)?,
            Node::State(i) => Self::slot(
                &format!("x.{node}.s"),
                self.layout.states.get(*i),
                shape.len(),
                id,
            )?,
            Node::Control(i) => Self::slot(
                &format!("x.{node}.c"),
                self.layout.controls.get(*i),
                shape.len(),
                id,
            )?,
            Node::Time => vec![format!("x.{node}.t")],
            Node::FinalTime => vec!["x.tf".into()],
            Node::NormalizedTime => vec![self.bind(format!(
                "if x.tf != 0.0 {{ x.{node}.t / x.tf }} else {{ 0.0 }}"
            ))],
            Node::Initial(a) => self.entries_at(At::First, *a)?,
            Node::Final(a) => self.entries_at(At::Last, *a)?,
            Node::Unary(op, a) => self.unary(id, *op, *a)?,
            Node::Binary(op, a, b) => self.binary(id, *op, *a, *b)?,
            Node::Select(a, ix) => {
                let a = self.entries(*a)?;
                ix.iter()
                    .map(|&i| {
                        a.get(i)
                            .cloned()
                            .ok_or_else(|| Self::err(id, "an index out of range"))
                    })
                    .collect::<Result<_, _>>()?
            }
            // Scalars stack into a vector, vectors into a row-major matrix: the entries in order.
            Node::Stack(items) => {
                let mut out = Vec::new();
                for &e in items {
                    out.extend(self.entries(e)?);
                }
                out
            }
            Node::Table(t, a) => {
                let arg = match self.entries(*a)?.as_slice() {
                    [x] => x.clone(),
                    _ => return Err(Self::err(id, "a table called with a non-scalar")),
                };
                let i = match self.tables.iter().position(|u| Arc::ptr_eq(u, t)) {
                    Some(i) => i,
                    None => {
                        self.tables.push(t.clone());
                        self.tables.len() - 1
                    }
                };
                let (width, linear) = (t.data.width(), t.data.hold() == Hold::Linear);
                (0..width)
                    .map(|c| {
                        self.bind(format!(
                            "table(&T{i}_KEYS, &T{i}_VALUES, {width}, {linear}, {c}, {arg})"
                        ))
                    })
                    .collect()
            }
            Node::Integral(a) | Node::Rate(a) if self.whole => {
                let len = self.arena.shape(*a).len();
                if len > MAX_AGGREGATE {
                    return Err(Self::err(id, "an `integral` or `rate` of over 64 entries"));
                }
                let (helper, inner) = match self.arena.node(id) {
                    Node::Integral(_) => ("integral", format!("integrand{}", a.0)),
                    _ => ("rate", format!("rated{}", a.0)),
                };
                if !self.nested.iter().any(|(n, _)| *n == inner) {
                    let doc = format!("The {helper}'s argument at `x.now`.");
                    let f =
                        function_inner(self.arena, self.layout, &inner, &doc, &[*a], None, true)?;
                    self.nested.push((inner.clone(), f));
                }
                (0..len)
                    .map(|i| self.bind(format!("{helper}(x, {inner}, {len}, {i})")))
                    .collect()
            }
            Node::Integral(_) | Node::Rate(_) => {
                return Err(Self::err(
                    id,
                    "`integral` or `rate` (they need the whole trajectory)",
                ))
            }
        })
    }

    fn map(&mut self, a: &[String], f: impl Fn(&str) -> String) -> Vec<String> {
        a.iter().map(|x| self.bind(f(x))).collect()
    }

    fn unary(
        &mut self,
        id: ExprId,
        op: UnaryOp,
        a_id: ExprId,
    ) -> Result<Vec<String>, ExprCodeError> {
        let a_shape = self.arena.shape(a_id);
        if op == UnaryOp::Inv {
            // The checker allows `inv` of constants only: folded here.
            let t = eval_const(self.arena, id)
                .ok_or_else(|| Self::err(id, "`inv` of a matrix that is not constant"))?;
            return Ok(t.data.iter().map(|&x| literal(x)).collect());
        }
        if let (UnaryOp::Norm, Some(sigma)) = (op, self.sigma) {
            if matches!(self.arena.node(a_id), Node::Control(i) if *i == sigma.control) {
                return Ok(vec![format!("x.{}.c[{}]", self.at.field(), sigma.slot)]);
            }
        }
        let a = self.entries(a_id)?;
        Ok(match op {
            UnaryOp::Neg => self.map(&a, |x| format!("-{x}")),
            UnaryOp::Norm => {
                let sum = sum(a.iter().map(|x| format!("{x} * {x}")));
                vec![self.bind(format!("({sum}).sqrt()"))]
            }
            UnaryOp::Abs => self.map(&a, |x| format!("{x}.abs()")),
            UnaryOp::Sqrt => self.map(&a, |x| format!("{x}.sqrt()")),
            UnaryOp::Exp => self.map(&a, |x| format!("{x}.exp()")),
            UnaryOp::Ln => self.map(&a, |x| format!("{x}.ln()")),
            UnaryOp::Sin => self.map(&a, |x| format!("{x}.sin()")),
            UnaryOp::Cos => self.map(&a, |x| format!("{x}.cos()")),
            UnaryOp::Tan => self.map(&a, |x| format!("{x}.tan()")),
            UnaryOp::Asin => self.map(&a, |x| format!("{x}.asin()")),
            UnaryOp::Acos => self.map(&a, |x| format!("{x}.acos()")),
            UnaryOp::Transpose => match a_shape {
                Shape::Matrix(r, c) => {
                    let mut out = vec![String::new(); r * c];
                    for i in 0..r {
                        for j in 0..c {
                            out[j * r + i] = a[i * c + j].clone();
                        }
                    }
                    out
                }
                _ => a,
            },
            UnaryOp::Skew => {
                let [x, y, z] =
                    three(&a).ok_or_else(|| Self::err(id, "`skew` of a non-3-vector"))?;
                let nz = self.bind(format!("-{z}"));
                let ny = self.bind(format!("-{y}"));
                let nx = self.bind(format!("-{x}"));
                let zero = "0.0".to_string();
                vec![
                    zero.clone(),
                    nz,
                    y.clone(),
                    z.clone(),
                    zero.clone(),
                    nx,
                    ny,
                    x.clone(),
                    zero,
                ]
            }
            UnaryOp::Dcm => {
                if a.len() != 4 {
                    return Err(Self::err(id, "`dcm` of a non-quaternion"));
                }
                self.dcm(&a)
            }
            UnaryOp::Omega => {
                let [x, y, z] =
                    three(&a).ok_or_else(|| Self::err(id, "`omega` of a non-3-vector"))?;
                let n = |g: &mut Self, v: &str| g.bind(format!("-{v}"));
                let (nx, ny, nz) = (n(self, x), n(self, y), n(self, z));
                let zero = "0.0".to_string();
                vec![
                    zero.clone(),
                    nx.clone(),
                    ny.clone(),
                    nz.clone(),
                    x.clone(),
                    zero.clone(),
                    z.clone(),
                    ny,
                    y.clone(),
                    nz,
                    zero.clone(),
                    x.clone(),
                    z.clone(),
                    y.clone(),
                    nx,
                    zero,
                ]
            }
            UnaryOp::Inv => Vec::new(),
        })
    }

    /// `eval::dcm` entry by entry (row-major).
    fn dcm(&mut self, q: &[String]) -> Vec<String> {
        let (w, x, y, z) = (&q[0], &q[1], &q[2], &q[3]);
        let formulas = [
            format!("1.0 - 2.0 * ({y} * {y} + {z} * {z})"),
            format!("2.0 * ({x} * {y} - {w} * {z})"),
            format!("2.0 * ({x} * {z} + {w} * {y})"),
            format!("2.0 * ({x} * {y} + {w} * {z})"),
            format!("1.0 - 2.0 * ({x} * {x} + {z} * {z})"),
            format!("2.0 * ({y} * {z} - {w} * {x})"),
            format!("2.0 * ({x} * {z} - {w} * {y})"),
            format!("2.0 * ({y} * {z} + {w} * {x})"),
            format!("1.0 - 2.0 * ({x} * {x} + {y} * {y})"),
        ];
        formulas.into_iter().map(|f| self.bind(f)).collect()
    }

    /// Element-wise with a scalar broadcast on either side (`eval::zip`).
    fn zip(
        &mut self,
        id: ExprId,
        (sa, a): (Shape, &[String]),
        (sb, b): (Shape, &[String]),
        f: impl Fn(&str, &str) -> String,
    ) -> Result<Vec<String>, ExprCodeError> {
        if sa == sb && a.len() == b.len() {
            Ok(a.iter().zip(b).map(|(x, y)| self.bind(f(x, y))).collect())
        } else if sb == Shape::Scalar && b.len() == 1 {
            Ok(a.iter().map(|x| self.bind(f(x, &b[0]))).collect())
        } else if sa == Shape::Scalar && a.len() == 1 {
            Ok(b.iter().map(|y| self.bind(f(&a[0], y))).collect())
        } else {
            Err(Self::err(id, "mismatched shapes"))
        }
    }

    fn binary(
        &mut self,
        id: ExprId,
        op: BinaryOp,
        a_id: ExprId,
        b_id: ExprId,
    ) -> Result<Vec<String>, ExprCodeError> {
        let (sa, sb) = (self.arena.shape(a_id), self.arena.shape(b_id));
        let a = self.entries(a_id)?;
        let b = self.entries(b_id)?;
        let (x, y) = ((sa, a.as_slice()), (sb, b.as_slice()));
        Ok(match op {
            BinaryOp::Add => self.zip(id, x, y, |x, y| format!("{x} + {y}"))?,
            BinaryOp::Sub => self.zip(id, x, y, |x, y| format!("{x} - {y}"))?,
            BinaryOp::Div => self.zip(id, x, y, |x, y| format!("{x} / {y}"))?,
            BinaryOp::Pow => self.zip(id, x, y, |x, y| format!("{x}.powf({y})"))?,
            BinaryOp::Min => self.zip(id, x, y, |x, y| format!("{x}.min({y})"))?,
            BinaryOp::Max => self.zip(id, x, y, |x, y| format!("{x}.max({y})"))?,
            BinaryOp::Atan2 => self.zip(id, x, y, |x, y| format!("{x}.atan2({y})"))?,
            BinaryOp::Mul => self.multiply(id, sa, sb, &a, &b)?,
            BinaryOp::Dot => {
                if a.len() != b.len() {
                    return Err(Self::err(id, "`dot` of different lengths"));
                }
                vec![self.bind(sum(a.iter().zip(&b).map(|(x, y)| format!("{x} * {y}"))))]
            }
            BinaryOp::Cross => {
                let [a1, a2, a3] =
                    three(&a).ok_or_else(|| Self::err(id, "`cross` of non-3-vectors"))?;
                let [b1, b2, b3] =
                    three(&b).ok_or_else(|| Self::err(id, "`cross` of non-3-vectors"))?;
                vec![
                    self.bind(format!("{a2} * {b3} - {a3} * {b2}")),
                    self.bind(format!("{a3} * {b1} - {a1} * {b3}")),
                    self.bind(format!("{a1} * {b2} - {a2} * {b1}")),
                ]
            }
            BinaryOp::Rotate => {
                if a.len() != 4 || b.len() != 3 {
                    return Err(Self::err(id, "`rotate` needs a quaternion and a 3-vector"));
                }
                let r = self.dcm(&a);
                (0..3)
                    .map(|i| {
                        self.bind(format!(
                            "{} * {} + {} * {} + {} * {}",
                            r[3 * i],
                            b[0],
                            r[3 * i + 1],
                            b[1],
                            r[3 * i + 2],
                            b[2]
                        ))
                    })
                    .collect()
            }
        })
    }

    /// `eval::multiply`: a scalar on either side, matrix·vector, matrix·matrix.
    fn multiply(
        &mut self,
        id: ExprId,
        sa: Shape,
        sb: Shape,
        a: &[String],
        b: &[String],
    ) -> Result<Vec<String>, ExprCodeError> {
        if sa == Shape::Scalar || sb == Shape::Scalar {
            return self.zip(id, (sa, a), (sb, b), |x, y| format!("{x} * {y}"));
        }
        match (sa, sb) {
            (Shape::Matrix(r, k), Shape::Vector(n)) if k == n => Ok((0..r)
                .map(|i| self.bind(sum((0..k).map(|j| format!("{} * {}", a[i * k + j], b[j])))))
                .collect()),
            (Shape::Matrix(r, k), Shape::Matrix(k2, c)) if k == k2 => {
                let mut out = Vec::with_capacity(r * c);
                for i in 0..r {
                    for j in 0..c {
                        out.push(self.bind(sum(
                            (0..k).map(|l| format!("{} * {}", a[i * k + l], b[l * c + j])),
                        )));
                    }
                }
                Ok(out)
            }
            _ => Err(Self::err(id, "mismatched shapes in `*`")),
        }
    }
}

fn three(a: &[String]) -> Option<[&String; 3]> {
    match a {
        [x, y, z] => Some([x, y, z]),
        _ => None,
    }
}

/// `t1 + t2 + …` left to right, as `Iterator::sum` adds (its start, −0.0, changes no sum but an
/// all-negative-zero one's sign); `0.0` for no terms.
fn sum(terms: impl Iterator<Item = String>) -> String {
    let terms: Vec<String> = terms.collect();
    if terms.is_empty() {
        "0.0".into()
    } else {
        terms.join(" + ")
    }
}

/// The locals `v0`, `v1`, … that `text` reads.
fn locals(text: &str) -> impl Iterator<Item = &str> + '_ {
    text.split(|ch: char| !(ch.is_ascii_alphanumeric() || ch == '_'))
        .filter(|w| w.len() > 1 && w.starts_with('v') && w[1..].bytes().all(|b| b.is_ascii_digit()))
}

/// The `let`s the outputs need (a selection from a vector leaves other entries unread).
fn live<'a>(lets: &'a [(String, String)], outs: &[String]) -> Vec<&'a (String, String)> {
    let mut needed: std::collections::HashSet<&str> = outs.iter().flat_map(|o| locals(o)).collect();
    let mut kept = Vec::new();
    for l in lets.iter().rev() {
        if needed.contains(l.0.as_str()) {
            needed.extend(locals(&l.1));
            kept.push(l);
        }
    }
    kept.reverse();
    kept
}

/// One generated function: `pub fn NAME(x: &Point<'_>, out: &mut [f64])` (the [`POINT`]
/// type) writing the entries of `roots`, one after another, into `out` (whose length must be
/// [`entries`]`(roots)`; a shorter `out` is left partly unwritten, never indexed out of
/// bounds).
pub fn function(
    mission: &Mission,
    layout: &Layout,
    name: &str,
    doc: &str,
    roots: &[ExprId],
) -> Result<String, ExprCodeError> {
    function_with(mission, layout, name, doc, roots, None)
}

/// [`function`], with `norm(T)` read as `σ` when `sigma` says so ([`Sigma`]).
pub fn function_with(
    mission: &Mission,
    layout: &Layout,
    name: &str,
    doc: &str,
    roots: &[ExprId],
    sigma: Option<Sigma>,
) -> Result<String, ExprCodeError> {
    function_inner(&mission.exprs, layout, name, doc, roots, sigma, false)
}

/// [`function`] on a solved trajectory: `integral` and `rate` too, read from the [`POINT`]'s
/// `all` at its node `k` as `endpoint::eval_at` reads them (the trapezoid over the nodes; the
/// forward difference to the next node, 0 at the last), with the functions of their arguments
/// nested in the function. NaN where `all` is empty.
pub fn function_on_trajectory(
    mission: &Mission,
    layout: &Layout,
    name: &str,
    doc: &str,
    roots: &[ExprId],
) -> Result<String, ExprCodeError> {
    function_inner(&mission.exprs, layout, name, doc, roots, None, true)
}

fn function_inner(
    arena: &ExprArena,
    layout: &Layout,
    name: &str,
    doc: &str,
    roots: &[ExprId],
    sigma: Option<Sigma>,
    whole: bool,
) -> Result<String, ExprCodeError> {
    let mut g = Gen {
        arena,
        layout,
        memo: HashMap::new(),
        at: At::Now,
        lets: Vec::new(),
        next: 0,
        sigma,
        tables: Vec::new(),
        whole,
        nested: Vec::new(),
    };
    let mut outs = Vec::new();
    for &r in roots {
        outs.extend(g.entries(r)?);
    }
    let lets = live(&g.lets, &outs);
    let reads = |text: &str| text.contains("x.") || text.contains("(x, ");
    let x = if outs.iter().any(|o| reads(o)) || lets.iter().any(|l| reads(&l.1)) {
        "x"
    } else {
        "_x"
    };
    let mut code = String::new();
    for line in doc.lines() {
        let _ = writeln!(code, "/// {line}");
    }
    let _ = writeln!(code, "pub fn {name}({x}: &Point<'_>, out: &mut [f64]) {{");
    let mut called = false;
    for (i, t) in g.tables.iter().enumerate() {
        if !lets.iter().any(|l| l.1.contains(&format!("&T{i}_KEYS,"))) {
            continue;
        }
        called = true;
        let list = |xs: &[f64]| {
            xs.iter()
                .map(|&v| literal(v))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let (keys, values) = (t.data.keys(), t.data.values());
        let _ = writeln!(
            code,
            "    /// Table `{}`: its keys (SI, increasing) and values, row-major.\n    \
             const T{i}_KEYS: [f64; {}] = [{}];\n    const T{i}_VALUES: [f64; {}] = [{}];",
            t.name,
            keys.len(),
            list(keys),
            values.len(),
            list(values)
        );
    }
    if called {
        code.push_str(TABLE);
    }
    let mut aggregates = (false, false);
    for (inner, f) in &g.nested {
        let call = format!(", {inner}, ");
        if !lets.iter().any(|l| l.1.contains(&call)) {
            continue;
        }
        if inner.starts_with("integrand") {
            aggregates.0 = true;
        } else {
            aggregates.1 = true;
        }
        for line in f.replacen("pub fn ", "fn ", 1).lines() {
            if line.is_empty() {
                code.push('\n');
            } else {
                let _ = writeln!(code, "    {line}");
            }
        }
    }
    if aggregates.0 || aggregates.1 {
        code.push_str(NODE_AT);
    }
    if aggregates.0 {
        code.push_str(INTEGRAL);
    }
    if aggregates.1 {
        code.push_str(RATE);
    }
    for (name, value) in lets {
        let _ = writeln!(code, "    let {name}: f64 = {value};");
    }
    if outs.is_empty() {
        code.push_str("    let _ = out;\n}\n");
    } else {
        let _ = writeln!(
            code,
            "    for (o, v) in out.iter_mut().zip([{}]) {{\n        *o = v;\n    }}\n}}",
            outs.join(", ")
        );
    }
    Ok(code)
}

/// `runtime::table::Table::value`, operation for operation: column `c` at `x`, linear between
/// keys (else each row held from its key to the next), clamped outside them; NaN for NaN.
const TABLE: &str = "    fn table(keys: &[f64], values: &[f64], width: usize, linear: bool, c: usize, x: f64) -> f64 {
        if x.is_nan() {
            return f64::NAN;
        }
        let at = |row: usize| values.get(row * width + c).copied().unwrap_or(f64::NAN);
        // Number of keys ≤ x: x is on segment j − 1 unless clamped.
        let j = keys.partition_point(|&k| k <= x);
        if j == 0 || j == keys.len() || !linear {
            return at(j.saturating_sub(1));
        }
        let (k0, k1) = (keys[j - 1], keys[j]);
        let (v0, v1) = (at(j - 1), at(j));
        v0 + (x - k0) * ((v1 - v0) / (k1 - k0))
    }
";

/// `x` with node `j` of its trajectory as the current node (`None` past its end).
const NODE_AT: &str = "    fn node_at<'a>(x: &Point<'a>, j: usize) -> Option<Point<'a>> {
        let n = x.all.t.len().max(1);
        let (nx, nu) = (x.all.s.len() / n, x.all.c.len() / n);
        Some(Point {
            now: crate::Node {
                s: x.all.s.get(j * nx..(j + 1) * nx)?,
                c: x.all.c.get(j * nu..(j + 1) * nu)?,
                t: *x.all.t.get(j)?,
            },
            k: j,
            ..*x
        })
    }
";

/// `endpoint::eval_at`'s `integral`, entry `i`: the trapezoid over the nodes, summed in order
/// from 0; NaN without two nodes.
const INTEGRAL: &str =
    "    fn integral(x: &Point<'_>, f: fn(&Point<'_>, &mut [f64]), len: usize, i: usize) -> f64 {
        let (mut p, mut q) = ([0.0; 64], [0.0; 64]);
        let n = x.all.t.len();
        if n < 2 {
            return f64::NAN;
        }
        let mut acc = 0.0;
        for j in 0..n - 1 {
            let (Some(a), Some(b)) = (node_at(x, j), node_at(x, j + 1)) else {
                return f64::NAN;
            };
            let h = b.now.t - a.now.t;
            f(&a, &mut p[..len]);
            f(&b, &mut q[..len]);
            acc += 0.5 * h * (p[i] + q[i]);
        }
        acc
    }
";

/// `endpoint::eval_at`'s `rate`, entry `i`: the forward difference from node `x.k` to the
/// next, 0 at the last node (as successive convexification discretizes it).
const RATE: &str =
    "    fn rate(x: &Point<'_>, f: fn(&Point<'_>, &mut [f64]), len: usize, i: usize) -> f64 {
        let (mut p, mut q) = ([0.0; 64], [0.0; 64]);
        let last = x.all.t.len().saturating_sub(1);
        let (Some(a), Some(b)) = (node_at(x, x.k.min(last)), node_at(x, (x.k + 1).min(last))) else {
            return f64::NAN;
        };
        f(&a, &mut p[..len]);
        f(&b, &mut q[..len]);
        let h = b.now.t - a.now.t;
        if h > 0.0 {
            (q[i] - p[i]) / h
        } else {
            0.0
        }
    }
";

/// How many `f64` a function of `roots` writes.
pub fn entries(mission: &Mission, roots: &[ExprId]) -> usize {
    roots.iter().map(|&r| mission.exprs.shape(r).len()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unread_lets_are_dropped() {
        let lets = vec![
            ("v0".to_string(), "s[0] - 1.0_f64".to_string()),
            ("v1".to_string(), "s[1]".to_string()),
            ("v2".to_string(), "v0 * 2.0_f64".to_string()),
        ];
        let kept: Vec<&str> = live(&lets, &["v2".to_string()])
            .iter()
            .map(|l| l.0.as_str())
            .collect();
        assert_eq!(kept, ["v0", "v2"]);
    }
}
