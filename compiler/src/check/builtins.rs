//! The built-in functions (docs/language.md §5) as one table: name, argument count, what the
//! manual says of each (shown by the language server's hover and completion), and the rule by
//! which `expr.rs` types and lowers a call. A unit test keeps the table and the manual's §5 in
//! step.

use crate::ir::{BinaryOp, UnaryOp};

/// One built-in function.
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    pub name: &'static str,
    /// Fewest and most arguments (`usize::MAX`: no upper bound).
    pub args: (usize, usize),
    /// The call as the manual writes it: `atan2(y, x)`.
    pub signature: &'static str,
    /// What it returns.
    pub result: &'static str,
    /// How the result's dimension follows from the arguments'.
    pub unit_rule: &'static str,
    pub(super) rule: Rule,
}

impl Builtin {
    /// One line for an editor: `atan2(y, x) → scalar angle in rad (y, x same dim)`.
    pub fn summary(&self) -> String {
        format!("{} → {} ({})", self.signature, self.result, self.unit_rule)
    }
}

/// How a call is typed and lowered (see `Checker::builtin_apply`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Rule {
    Norm,
    Abs,
    Sqrt,
    /// Element-wise, dimensionless in and out.
    Dimensionless(UnaryOp),
    Atan2,
    /// `min`/`max`: folded left to right over equal shapes and dimensions.
    Extremum(BinaryOp),
    Dot,
    Cross,
    Rotate,
    Dcm,
    Omega,
    Skew,
    Inv,
    Transpose,
    Diag,
    Altitude,
    Horizontal,
    Initial,
    Final,
    Integral,
    Rate,
}

const fn one(
    name: &'static str,
    signature: &'static str,
    result: &'static str,
    unit_rule: &'static str,
    rule: Rule,
) -> Builtin {
    Builtin {
        name,
        args: (1, 1),
        signature,
        result,
        unit_rule,
        rule,
    }
}

const fn two(
    name: &'static str,
    signature: &'static str,
    result: &'static str,
    unit_rule: &'static str,
    rule: Rule,
) -> Builtin {
    Builtin {
        args: (2, 2),
        ..one(name, signature, result, unit_rule, rule)
    }
}

const fn many(
    name: &'static str,
    min: usize,
    signature: &'static str,
    result: &'static str,
    unit_rule: &'static str,
    rule: Rule,
) -> Builtin {
    Builtin {
        args: (min, usize::MAX),
        ..one(name, signature, result, unit_rule, rule)
    }
}

const ELEMENTWISE: &str = "same shape, element-wise";

/// Every built-in function, in the manual's order.
pub const BUILTINS: &[Builtin] = &[
    one(
        "norm",
        "norm(v)",
        "scalar: Euclidean norm",
        "dim of v",
        Rule::Norm,
    ),
    two(
        "dot",
        "dot(a, b)",
        "scalar (vectors of equal length)",
        "dim a × dim b",
        Rule::Dot,
    ),
    two(
        "cross",
        "cross(a, b)",
        "vec3 (two vec3)",
        "dim a × dim b",
        Rule::Cross,
    ),
    one("abs", "abs(x)", ELEMENTWISE, "dim of x", Rule::Abs),
    one(
        "sqrt",
        "sqrt(x)",
        ELEMENTWISE,
        "half of dim, exponents even",
        Rule::Sqrt,
    ),
    one(
        "exp",
        "exp(x)",
        ELEMENTWISE,
        "dimensionless in and out",
        Rule::Dimensionless(UnaryOp::Exp),
    ),
    one(
        "ln",
        "ln(x)",
        ELEMENTWISE,
        "dimensionless in and out",
        Rule::Dimensionless(UnaryOp::Ln),
    ),
    one(
        "sin",
        "sin(x)",
        ELEMENTWISE,
        "dimensionless (angles)",
        Rule::Dimensionless(UnaryOp::Sin),
    ),
    one(
        "cos",
        "cos(x)",
        ELEMENTWISE,
        "dimensionless (angles)",
        Rule::Dimensionless(UnaryOp::Cos),
    ),
    one(
        "tan",
        "tan(x)",
        ELEMENTWISE,
        "dimensionless (angles)",
        Rule::Dimensionless(UnaryOp::Tan),
    ),
    one(
        "asin",
        "asin(x)",
        ELEMENTWISE,
        "dimensionless; result in rad",
        Rule::Dimensionless(UnaryOp::Asin),
    ),
    one(
        "acos",
        "acos(x)",
        ELEMENTWISE,
        "dimensionless; result in rad",
        Rule::Dimensionless(UnaryOp::Acos),
    ),
    two(
        "atan2",
        "atan2(y, x)",
        "scalar angle in rad",
        "y, x same dim",
        Rule::Atan2,
    ),
    many(
        "min",
        2,
        "min(a, b, …)",
        "element-wise over equal shapes",
        "same dim",
        Rule::Extremum(BinaryOp::Min),
    ),
    many(
        "max",
        2,
        "max(a, b, …)",
        "element-wise over equal shapes",
        "same dim",
        Rule::Extremum(BinaryOp::Max),
    ),
    many(
        "diag",
        1,
        "diag(a, b, c, …)",
        "N × N diagonal matrix of scalars",
        "all same dim",
        Rule::Diag,
    ),
    one(
        "inv",
        "inv(M)",
        "the inverse of a constant square matrix",
        "1 / dim",
        Rule::Inv,
    ),
    one(
        "transpose",
        "transpose(M)",
        "the transpose of a constant matrix",
        "dim of M",
        Rule::Transpose,
    ),
    one(
        "skew",
        "skew(v)",
        "mat3 with skew(a) * b = cross(a, b)",
        "dim of v",
        Rule::Skew,
    ),
    two(
        "rotate",
        "rotate(q, v)",
        "vec3: v from body to inertial",
        "dim of v",
        Rule::Rotate,
    ),
    one(
        "dcm",
        "dcm(q)",
        "mat3, body → inertial",
        "dimensionless",
        Rule::Dcm,
    ),
    one(
        "omega",
        "omega(w)",
        "4 × 4 matrix, der q = 0.5 * omega(w) * q",
        "dim of w",
        Rule::Omega,
    ),
    one(
        "altitude",
        "altitude(r)",
        "scalar: the up-axis component",
        "dim of r",
        Rule::Altitude,
    ),
    one(
        "horizontal",
        "horizontal(r)",
        "vec2: the two other components, in axis order",
        "dim of r",
        Rule::Horizontal,
    ),
    one(
        "initial",
        "initial(e)",
        "e at the first node",
        "dim of e",
        Rule::Initial,
    ),
    one(
        "final",
        "final(e)",
        "e at the last node",
        "dim of e",
        Rule::Final,
    ),
    one(
        "integral",
        "integral(e)",
        "∫₀^tf e dt (trapezoid on the nodes)",
        "dim of e × s",
        Rule::Integral,
    ),
    one(
        "rate",
        "rate(e)",
        "(e_{k+1} − e_k) / Δt between nodes",
        "dim of e / s",
        Rule::Rate,
    ),
];

/// The built-in function called `name`.
pub fn builtin(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

/// The built-in functions' names, in the manual's order.
pub fn builtin_names() -> impl Iterator<Item = &'static str> + Clone {
    BUILTINS.iter().map(|b| b.name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The manual's §5 table lists every built-in of the table, and nothing else.
    #[test]
    fn the_manual_lists_every_builtin() {
        let manual = include_str!("../../../docs/language.md");
        let start = manual.find("## 5. Built-in functions").unwrap();
        let end = start + manual[start..].find("\n## 6.").unwrap();
        let mut listed = Vec::new();
        for line in manual[start..end].lines() {
            let Some(cell) = line.strip_prefix("| `") else {
                continue;
            };
            let cell = &cell[..cell.find(" |").unwrap()];
            // `sin cos tan(x)`, `exp(x)`, `ln(x)`, `min(a, b, …)`, `max(a, b, …)`
            for call in cell.split("`, `") {
                let call = call.trim_matches('`');
                let names = &call[..call.find('(').unwrap()];
                listed.extend(names.split(' ').map(str::to_string));
            }
        }
        let mut table: Vec<String> = builtin_names().map(str::to_string).collect();
        listed.sort();
        table.sort();
        assert_eq!(listed, table);
    }

    #[test]
    fn names_are_unique_and_arities_sane() {
        for (i, b) in BUILTINS.iter().enumerate() {
            assert!(BUILTINS[..i].iter().all(|c| c.name != b.name), "{}", b.name);
            assert!(b.args.0 >= 1 && b.args.0 <= b.args.1, "{}", b.name);
            assert!(b.signature.starts_with(b.name), "{}", b.name);
        }
        assert_eq!(builtin("atan2").map(|b| b.args), Some((2, 2)));
        assert_eq!(builtin("max").map(|b| b.args.1), Some(usize::MAX));
        assert!(builtin("nrom").is_none());
    }
}
