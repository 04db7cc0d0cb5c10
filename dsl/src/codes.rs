//! The syntax codes E01xx with their long explanations (`descent explain E0103`).
//!
//! The other families live in `compiler::codes`; every code the dsl crate emits is here, and a
//! test parses each example and checks that it yields exactly its code.

use crate::diagnostic::CodeDoc;

const SYNTAX_CODES: &[CodeDoc] = &[
    CodeDoc {
        code: "E0101",
        title: "unexpected token",
        explanation: "The parser met a token that cannot continue the file at this place. The \
message lists what could have come instead: a statement keyword, an operator, a closing \
bracket, a name. Statements are not separated by newlines, so a statement ends where the next \
token cannot continue its expression; the error is often at the start of the next line. A \
reserved word (`model`, `state`, `in`, `and`, …) cannot be used as a name.",
        example: "mission A {\n    minimize = 3\n}\n",
    },
    CodeDoc {
        code: "E0102",
        title: "unterminated string literal",
        explanation: "A string (the path of an `import`) starts with `\"` and must end with \
`\"` on the same line. Inside a string, write `\\\"` for a quote and `\\\\` for a backslash.",
        example: "import \"lib/mars.descent\n",
    },
    CodeDoc {
        code: "E0103",
        title: "unknown unit after a literal",
        explanation: "A word right after a number or a vector literal on the same line is read \
as its unit, and it is not one of the known units: m km cm mm ft, s ms min h, kg, N kN lbf, \
Pa kPa bar mbar, J W, Hz, rad deg, % and products of them (`kg*m^2`, `m/s^2`). There are no \
`g` or `t` units: those names are gravity and time. Juxtaposition is not a product: to \
multiply a number by a value, write `*` (`2 * pi`).",
        example: "vehicle Cart {\n    length = 3 furlongs\n}\n",
    },
    CodeDoc {
        code: "E0104",
        title: "malformed number literal",
        explanation: "Numbers are written as digits with an optional fraction and exponent: \
`1`, `0.3`, `4.53e-4`, `1e4`. A decimal point needs digits on both sides (`0.5`, not `.5` or \
`5.`), an exponent needs digits after `e`, and the value must fit a 64-bit float.",
        example: "const k = 1e\n",
    },
    CodeDoc {
        code: "E0105",
        title: "malformed unit expression",
        explanation: "A unit is written without spaces: symbols joined by `*` and `/`, each \
with an optional integer power `^n` (`m/s^2`, `kg*m^2`, `m^-1`). A `*`, `/` or `^` right \
after a unit must be followed at once by a unit or an integer. After a literal, `3 m / s` \
(with spaces) is the number `3 m` divided by a value named `s`; inside a type, `vec3[m / s]` \
is an error. A dimension's exponents must stay within ±127, in a unit (`m^200/m^199`) and in \
the dimension a product or power of quantities reaches (`1 m^100 * 1 m^100`).",
        example: "model M {\n    state v: vec3[m / s]\n    der v = [0, 0, 0] m/s^2\n}\n",
    },
    CodeDoc {
        code: "E0106",
        title: "unclosed delimiter",
        explanation: "A `(`, `[` or `{` was opened and the file ended, or another closing \
bracket came, before its match. The secondary label points at the opening bracket.",
        example: "mission A {\n    model point_mass(g = [0, 0, -3.7114] m/s^2\n    minimize fuel\n}\n",
    },
    CodeDoc {
        code: "E0107",
        title: "unknown type",
        explanation: "The types are `scalar`, `vecN` with N ≥ 1 (`vec3`), `quat` (a unit \
quaternion, scalar first) and `mat3`, each with an optional unit in brackets: `vec3[m/s]`, \
`scalar[kg]`, `mat3[kg*m^2]`.",
        example: "model M {\n    state r: vector3[m]\n    der r = [0, 0, 0] m/s\n}\n",
    },
    CodeDoc {
        code: "E0108",
        title: "non-integer unit exponent",
        explanation: "Unit powers are integers (`m^2`, `s^-1`). A fractional power such as \
`m^1.5` has no meaning for the base dimensions length, mass and time; rewrite the quantity \
with integer powers.",
        example: "const mu = 4.2828e13 m^1.5\n",
    },
    CodeDoc {
        code: "E0109",
        title: "doc comment documents nothing",
        explanation: "A `///` doc comment belongs to the item, statement or setting right after \
it. Here nothing documentable follows (the end of a block or of the file, or the middle of an \
expression). Use `//` for a plain comment.",
        example: "const g_e = 9.807 m/s^2\n/// the end\n",
    },
    CodeDoc {
        code: "E0110",
        title: "input nested too deeply",
        explanation: "Brackets may nest 64 levels deep and an expression tree 256 levels deep \
(a chain `a + b + c …` counts one level per operator). Deeper input is refused so that no \
pass of the compiler can run out of stack; name parts of the expression with `let`, `def` or \
`const`.",
        example: "const x = ((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((((1)))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))))\n",
    },
    CodeDoc {
        code: "E0111",
        title: "table with fewer than two rows",
        explanation: "A `table` is a function of one scalar, linear (or, with `hold = zero`, \
constant) between its rows and clamped outside them, so it needs two rows or more, each `key => \
value` with the key a number literal and its unit (`200 m => [0.3, 1.0, 0]`). A table without \
rows has no value anywhere; a table of one row is a constant: write it as a `const`.",
        example: "table Density(h: m) -> scalar[kg/m^3] {\n    0 m => 5.4\n}\n",
    },
    CodeDoc {
        code: "E0112",
        title: "table keys not increasing",
        explanation: "The keys of a `table` (the left column, `200 m => …`) must increase \
strictly from row to row: a table is a function, one value per key, and it interpolates \
between neighbouring rows. Keys are compared in SI units, so `1 km` after `200 m` is in order \
and `60 s` after `1 min` repeats it. This is a rule of the text like the row count (E0111), \
fixed by reordering lines; the checker reports it because only it converts units.",
        example: "table Wind(h: m) -> scalar[m/s] {\n    0 m => 1\n    1 km => 2\n    200 m => 3\n}\n",
    },
];

/// Syntax-family codes that the checker reports (after unit conversion): their examples parse,
/// and `compiler::codes` checks that they give the code.
pub const CHECKED_SYNTAX_CODES: &[&str] = &["E0112"];

/// Every syntax code (E01xx) with its title, explanation and an example file.
pub fn syntax_codes() -> &'static [CodeDoc] {
    SYNTAX_CODES
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_example_yields_its_code() {
        for doc in syntax_codes() {
            if CHECKED_SYNTAX_CODES.contains(&doc.code) {
                assert!(
                    crate::parse(crate::FileId(0), doc.example).is_ok(),
                    "{}",
                    doc.code
                );
                continue;
            }
            match crate::parse(crate::FileId(0), doc.example) {
                Ok(_) => panic!("{}: the example parses", doc.code),
                Err(d) => assert_eq!(d.code, doc.code, "{}: {}", doc.code, d.message),
            }
        }
    }

    #[test]
    fn codes_are_the_family_in_order() {
        let codes: Vec<&str> = syntax_codes().iter().map(|c| c.code).collect();
        let want: Vec<String> = (1..=codes.len()).map(|i| format!("E01{i:02}")).collect();
        assert_eq!(codes, want);
        for c in syntax_codes() {
            assert!(
                !c.title.is_empty() && c.explanation.len() > 80,
                "{}",
                c.code
            );
        }
    }
}
