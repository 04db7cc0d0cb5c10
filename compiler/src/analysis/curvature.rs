//! Curvature analysis: disciplined-convex-programming rules (Grant, Boyd & Ye 2006) on the IR.
//!
//! Every expression gets a [`Curvature`] in the physical variables (states, controls), with `t`,
//! `tau`, `tf` and inputs counted as constants (under `time = search(…)` or a fixed time, `tf`
//! is fixed during each solve). A constraint `a <= b` is convex when `a − b` is convex, `a >= b`
//! when it is concave, `a = b` when it is affine; an objective to minimize must be convex.
//! The lossless pass asks this module only about the constraints that do not involve the
//! thrust or the mass (those are handled by the change of variables).

use crate::analysis::eval::{eval, Point};
use crate::ir::{
    BinaryOp, ConstraintExpr, ExprArena, ExprId, Node, Relation, Sense, Tensor, UnaryOp,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Curvature {
    Constant,
    Affine,
    Convex,
    Concave,
    Nonconvex,
}

impl Curvature {
    pub fn negated(self) -> Curvature {
        match self {
            Curvature::Convex => Curvature::Concave,
            Curvature::Concave => Curvature::Convex,
            c => c,
        }
    }

    /// Curvature of a sum.
    pub fn plus(self, other: Curvature) -> Curvature {
        use Curvature::*;
        match (self, other) {
            (Constant, c) | (c, Constant) => c,
            (Affine, c) | (c, Affine) => c,
            (Convex, Convex) => Convex,
            (Concave, Concave) => Concave,
            _ => Nonconvex,
        }
    }

    pub fn is_convex(self) -> bool {
        matches!(
            self,
            Curvature::Constant | Curvature::Affine | Curvature::Convex
        )
    }

    pub fn is_concave(self) -> bool {
        matches!(
            self,
            Curvature::Constant | Curvature::Affine | Curvature::Concave
        )
    }

    pub fn is_affine(self) -> bool {
        matches!(self, Curvature::Constant | Curvature::Affine)
    }

    pub fn word(self) -> &'static str {
        match self {
            Curvature::Constant => "constant",
            Curvature::Affine => "affine",
            Curvature::Convex => "convex",
            Curvature::Concave => "concave",
            Curvature::Nonconvex => "nonconvex",
        }
    }
}

/// Why an expression is nonconvex: the innermost offending operation, in words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Offense {
    /// `true` when the offending expression sits inside `norm(…)` / `abs(…)` (E0403).
    pub inside_norm: bool,
    pub what: String,
}

/// The result of analysing one expression.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub curvature: Curvature,
    pub offense: Option<Offense>,
}

/// Curvature of every node of an arena, memoized.
pub struct Curvatures<'a> {
    arena: &'a ExprArena,
    inputs: &'a [Tensor],
    memo: Vec<Option<Analysis>>,
}

fn op_word(op: UnaryOp) -> &'static str {
    match op {
        UnaryOp::Sin => "sin",
        UnaryOp::Cos => "cos",
        UnaryOp::Tan => "tan",
        UnaryOp::Asin => "asin",
        UnaryOp::Acos => "acos",
        UnaryOp::Exp => "exp",
        UnaryOp::Ln => "ln",
        UnaryOp::Sqrt => "sqrt",
        UnaryOp::Abs => "abs",
        UnaryOp::Norm => "norm",
        UnaryOp::Neg => "-",
        UnaryOp::Transpose => "transpose",
        UnaryOp::Inv => "inv",
        UnaryOp::Skew => "skew",
        UnaryOp::Dcm => "dcm",
        UnaryOp::Omega => "omega",
    }
}

impl<'a> Curvatures<'a> {
    pub fn new(arena: &'a ExprArena, inputs: &'a [Tensor]) -> Curvatures<'a> {
        Curvatures {
            arena,
            inputs,
            memo: vec![None; arena.len()],
        }
    }

    /// The constant value of a variable-free expression (`None` if it has variables).
    fn value(&self, e: ExprId) -> Option<Tensor> {
        let p = Point {
            inputs: self.inputs,
            ..Point::EMPTY
        };
        eval(self.arena, e, &p).ok()
    }

    fn sign(&self, e: ExprId) -> Option<f64> {
        let v = self.value(e)?;
        if v.data.iter().all(|&x| x >= 0.0) {
            Some(1.0)
        } else if v.data.iter().all(|&x| x <= 0.0) {
            Some(-1.0)
        } else {
            None
        }
    }

    pub fn of(&mut self, e: ExprId) -> Analysis {
        if let Some(Some(a)) = self.memo.get(e.0 as usize) {
            return a.clone();
        }
        let a = self.compute(e);
        if let Some(slot) = self.memo.get_mut(e.0 as usize) {
            *slot = Some(a.clone());
        }
        a
    }

    fn ok(c: Curvature) -> Analysis {
        Analysis {
            curvature: c,
            offense: None,
        }
    }

    fn bad(what: impl Into<String>, inside_norm: bool) -> Analysis {
        Analysis {
            curvature: Curvature::Nonconvex,
            offense: Some(Offense {
                inside_norm,
                what: what.into(),
            }),
        }
    }

    fn compute(&mut self, e: ExprId) -> Analysis {
        use Curvature::*;
        let node = self.arena.node(e).clone();
        match node {
            Node::Const(_)
            | Node::Input(_)
            | Node::Time
            | Node::FinalTime
            | Node::NormalizedTime => Self::ok(Constant),
            Node::State(_) | Node::Control(_) => Self::ok(Affine),
            Node::Initial(a) | Node::Final(a) | Node::Integral(a) | Node::Rate(a) => self.of(a),
            Node::Select(a, _) => self.of(a),
            Node::Stack(items) => {
                let mut acc = Constant;
                let mut offense = None;
                for it in items {
                    let x = self.of(it);
                    acc = match (acc, x.curvature) {
                        (Constant, c) | (c, Constant) => c,
                        (Affine, c) | (c, Affine) => c,
                        (p, q) if p == q => p,
                        _ => Nonconvex,
                    };
                    offense = offense.or(x.offense);
                }
                if acc == Nonconvex && offense.is_none() {
                    return Self::bad("a vector mixing convex and concave components", false);
                }
                Analysis {
                    curvature: acc,
                    offense,
                }
            }
            Node::Unary(op, a) => self.unary(op, a),
            Node::Binary(op, a, b) => self.binary(op, a, b),
            Node::Table(t, a) => {
                // A function of data: of constants and `t` (known at each node) a constant,
                // of the trajectory neither convex nor concave.
                let x = self.of(a);
                match x.curvature {
                    Constant => Self::ok(Constant),
                    Nonconvex => x,
                    c => Self::bad(
                        format!(
                            "the table `{}` of {} {} expression (a table is convex only of constants and `t`)",
                            t.name,
                            if c == Affine { "an" } else { "a" },
                            c.word()
                        ),
                        false,
                    ),
                }
            }
        }
    }

    fn unary(&mut self, op: UnaryOp, a: ExprId) -> Analysis {
        use Curvature::*;
        let x = self.of(a);
        if x.curvature == Constant {
            return Self::ok(Constant);
        }
        if x.curvature == Nonconvex {
            let mut x = x;
            if matches!(op, UnaryOp::Norm | UnaryOp::Abs) {
                if let Some(o) = &mut x.offense {
                    o.inside_norm = true;
                }
            }
            return x;
        }
        let c = x.curvature;
        match op {
            UnaryOp::Neg => Self::ok(c.negated()),
            UnaryOp::Transpose => Self::ok(c),
            UnaryOp::Norm | UnaryOp::Abs => {
                if c == Affine {
                    Self::ok(Convex)
                } else {
                    Self::bad(
                        format!(
                            "`{}` of a {} expression (only the norm of an affine expression is convex)",
                            op_word(op),
                            c.word()
                        ),
                        true,
                    )
                }
            }
            // Increasing convex: convex of convex.
            UnaryOp::Exp if c.is_convex() => Self::ok(Convex),
            // Increasing concave: concave of concave.
            UnaryOp::Ln | UnaryOp::Sqrt if c.is_concave() => Self::ok(Concave),
            _ => Self::bad(
                format!("`{}` of a {} expression", op_word(op), c.word()),
                false,
            ),
        }
    }

    fn binary(&mut self, op: BinaryOp, a: ExprId, b: ExprId) -> Analysis {
        use Curvature::*;
        let x = self.of(a);
        let y = self.of(b);
        for z in [&x, &y] {
            if z.curvature == Nonconvex {
                return z.clone();
            }
        }
        let (cx, cy) = (x.curvature, y.curvature);
        match op {
            BinaryOp::Add => Self::ok(cx.plus(cy)),
            BinaryOp::Sub => Self::ok(cx.plus(cy.negated())),
            BinaryOp::Mul | BinaryOp::Dot => {
                if cx == Constant && cy == Constant {
                    return Self::ok(Constant);
                }
                let (k, c, other) = if cx == Constant {
                    (a, cy, b)
                } else if cy == Constant {
                    (b, cx, a)
                } else {
                    return Self::bad(
                        "a product of two decision-variable expressions (bilinear)",
                        false,
                    );
                };
                let _ = other;
                if c == Affine {
                    return Self::ok(Affine);
                }
                match self.sign(k) {
                    Some(s) if s > 0.0 => Self::ok(c),
                    Some(_) => Self::ok(c.negated()),
                    None => Self::bad(
                        format!(
                            "a {} expression scaled by a coefficient of unknown sign",
                            c.word()
                        ),
                        false,
                    ),
                }
            }
            BinaryOp::Div => {
                if cy != Constant {
                    return Self::bad("a division by a decision-variable expression", false);
                }
                if cx.is_affine() {
                    return Self::ok(cx);
                }
                match self.sign(b) {
                    Some(s) if s > 0.0 => Self::ok(cx),
                    Some(_) => Self::ok(cx.negated()),
                    None => Self::bad("a division by a coefficient of unknown sign", false),
                }
            }
            BinaryOp::Cross => {
                if cx == Constant || cy == Constant {
                    Self::ok(if cx.is_affine() && cy.is_affine() {
                        cx.plus(cy)
                    } else {
                        Nonconvex
                    })
                } else {
                    Self::bad(
                        "a cross product of two decision-variable expressions",
                        false,
                    )
                }
            }
            BinaryOp::Pow => {
                if cy != Constant {
                    return Self::bad("a power with a variable exponent", false);
                }
                if cx == Constant {
                    return Self::ok(Constant);
                }
                let p = self.value(b).and_then(|t| t.data.first().copied());
                match p {
                    Some(1.0) => Self::ok(cx),
                    Some(p) if p == 2.0 && cx == Affine => Self::ok(Convex),
                    Some(p) if p > 0.0 && p < 1.0 && cx.is_concave() => Self::ok(Concave),
                    _ => Self::bad(
                        format!("a {} expression raised to a power", cx.word()),
                        false,
                    ),
                }
            }
            BinaryOp::Max if cx.is_convex() && cy.is_convex() => Self::ok(Convex),
            BinaryOp::Min if cx.is_concave() && cy.is_concave() => Self::ok(Concave),
            BinaryOp::Max | BinaryOp::Min => Self::bad(
                format!(
                    "`{}` of {} and {} expressions",
                    if op == BinaryOp::Max { "max" } else { "min" },
                    cx.word(),
                    cy.word()
                ),
                false,
            ),
            BinaryOp::Atan2 | BinaryOp::Rotate => {
                if cx == Constant && cy == Constant {
                    Self::ok(Constant)
                } else {
                    Self::bad(
                        if op == BinaryOp::Atan2 {
                            "`atan2` of decision variables"
                        } else {
                            "a rotation by a variable attitude"
                        },
                        false,
                    )
                }
            }
        }
    }

    /// The curvature verdict of a constraint: `Ok(kind)` with the curvature of its set
    /// (`Affine` for an affine equality/inequality, `Convex` for a convex set), or the offense.
    pub fn constraint(&mut self, c: &ConstraintExpr) -> Result<Curvature, Offense> {
        let sides: Vec<(ExprId, Relation, ExprId)> = match c {
            ConstraintExpr::Compare { lhs, rel, rhs } => vec![(*lhs, *rel, *rhs)],
            ConstraintExpr::Between { value, lo, hi } => {
                vec![(*value, Relation::Ge, *lo), (*value, Relation::Le, *hi)]
            }
        };
        let mut all_affine = true;
        for (l, rel, r) in sides {
            let x = self.of(l);
            let y = self.of(r);
            if let Some(o) = x.offense.or(y.offense) {
                return Err(o);
            }
            let d = x.curvature.plus(y.curvature.negated());
            all_affine &= d.is_affine();
            let ok = match rel {
                Relation::Eq => d.is_affine(),
                Relation::Le => d.is_convex(),
                Relation::Ge => d.is_concave(),
            };
            if !ok {
                let what = match rel {
                    Relation::Eq => format!(
                        "an equality between expressions that are not affine (the difference is {})",
                        d.word()
                    ),
                    Relation::Le => "a concave expression bounded from above".to_string(),
                    Relation::Ge => "a convex expression bounded from below".to_string(),
                };
                return Err(Offense {
                    inside_norm: false,
                    what,
                });
            }
        }
        Ok(if all_affine {
            Curvature::Affine
        } else {
            Curvature::Convex
        })
    }

    /// The verdict of an objective: minimize needs convex, maximize concave.
    pub fn objective(&mut self, sense: Sense, value: ExprId) -> Result<Curvature, Offense> {
        let x = self.of(value);
        if let Some(o) = x.offense {
            return Err(o);
        }
        let ok = match sense {
            Sense::Minimize => x.curvature.is_convex(),
            Sense::Maximize => x.curvature.is_concave(),
        };
        if ok {
            Ok(x.curvature)
        } else {
            Err(Offense {
                inside_norm: false,
                what: format!(
                    "{} a {} expression",
                    if sense == Sense::Minimize {
                        "minimizing"
                    } else {
                        "maximizing"
                    },
                    x.curvature.word()
                ),
            })
        }
    }
}
