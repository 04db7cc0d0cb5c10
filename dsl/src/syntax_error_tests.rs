//! Every syntax code, with the position and the wording asserted.

use crate::diagnostic::Diagnostic;
use crate::{parse, parse_expr, FileId};

fn err(src: &str) -> Diagnostic {
    match parse(FileId(0), src) {
        Ok(f) => panic!("{src:?} parsed: {f:?}"),
        Err(d) => d,
    }
}

/// The code, the message, and the source text under the primary span.
fn check(src: &str, code: &str, message: &str, under: &str) -> Diagnostic {
    let d = err(src);
    assert_eq!(d.code, code, "{src:?}: {}", d.message);
    assert_eq!(d.message, message, "{src:?}");
    assert_eq!(
        &src[d.primary.span.range()],
        under,
        "{src:?}: span {:?}",
        d.primary.span
    );
    assert!(d.is_error());
    d
}

fn no_rule_names(d: &Diagnostic) {
    let all = format!(
        "{} {} {:?} {:?}",
        d.message, d.primary.message, d.help, d.notes
    );
    for raw in [
        "kw_",
        "_stmt",
        "_item",
        "lbrace",
        "rparen",
        "expr_only",
        "cmp_op",
        "EOI",
    ] {
        assert!(!all.contains(raw), "raw rule name {raw:?} in {all:?}");
    }
}

#[test]
fn e0101_unexpected_token_in_words() {
    let d = check(
        "mission A {\n    minimize = 3\n}\n",
        "E0101",
        "expected an expression, found `=`",
        "=",
    );
    assert_eq!(d.primary.message, "unexpected here");
    no_rule_names(&d);
    let d = check(
        "const a = 3 4",
        "E0101",
        "expected an item (`import`, `units`, `const`, `body`, `vehicle`, `model`, `def`, `mission`, `table`, `simulation`, `campaign`, `sweep`), a unit (`m`, `s`, `kg`, `N`, `deg`, `%`, …), an operator or end of file, found the number `4`",
        "4",
    );
    no_rule_names(&d);
    let d = check(
        "mission A { frob }",
        "E0101",
        "expected a mission statement (`model`, `input`, `initial`, `final`, `minimize`, `subject to`, `horizon`, `convexify`, …) or `}`, found `frob`",
        "frob",
    );
    no_rule_names(&d);
    let d = check(
        "model M { state x vec3 }",
        "E0101",
        "expected `:`, found `vec3`",
        "vec3",
    );
    no_rule_names(&d);
    check(
        "vehicle L { mass 3 kg }",
        "E0101",
        "expected `=`, found the number `3`",
        "3",
    );
}

#[test]
fn e0101_reserved_words() {
    let d = check(
        "const mission = 3",
        "E0101",
        "expected a name, found the keyword `mission`",
        "mission",
    );
    assert_eq!(
        d.notes,
        ["`mission` is a reserved word and cannot be used as a name"]
    );
}

#[test]
fn e0101_unit_swallowing_the_next_name() {
    let d = check(
        "mission A { initial { v = [0, 0, 0]   m = 1905 kg } }",
        "E0101",
        "expected an expression, an operator or `}`, found `=`",
        "=",
    );
    assert!(d.help.as_deref().is_some_and(
        |h| h.starts_with("`m` right after a literal on the same line is read as its unit")
    ));
}

#[test]
fn e0101_at_end_of_file() {
    let d = check(
        "const a =",
        "E0101",
        "expected an expression, found end of file",
        "",
    );
    assert_eq!(d.primary.span.start, 9);
    assert_eq!(d.primary.message, "the file ends here");
}

#[test]
fn e0102_unterminated_string() {
    let d = check(
        "import \"lib/mars.descent\nconst a = 1\n",
        "E0102",
        "unterminated string literal",
        "\"lib/mars.descent",
    );
    assert_eq!(
        d.primary.message,
        "this string has no closing `\"` on its line"
    );
}

#[test]
fn e0103_unknown_unit() {
    let d = check(
        "vehicle Cart {\n    length = 3 furlongs\n}\n",
        "E0103",
        "unknown unit `furlongs`",
        "furlongs",
    );
    assert_eq!(
        d.help.as_deref(),
        Some("close known units: `m`, `km`, `cm`, `mm`, `ft`; to multiply by a value named `furlongs`, write `* furlongs`")
    );
    // At the top level, inside statements, and in a constraint list (where `furlongs` alone
    // would otherwise be a second statement).
    check(
        "const a = 3 furlongs",
        "E0103",
        "unknown unit `furlongs`",
        "furlongs",
    );
    check(
        "mission A { subject to { norm(v) <= 60 knots } }",
        "E0103",
        "unknown unit `knots`",
        "knots",
    );
    check(
        "mission A { initial { v = [1, 2, 3] mps } }",
        "E0103",
        "unknown unit `mps`",
        "mps",
    );
    let d = check("const a = 3 m2", "E0103", "unknown unit `m2`", "m2");
    assert_eq!(
        d.help.as_deref(),
        Some("powers of units are written with `^`: `m^2`")
    );
    let d = check("const a = 3 g", "E0103", "unknown unit `g`", "g");
    assert!(d
        .help
        .as_deref()
        .is_some_and(|h| h.contains("those names are gravity and time")));
    let d = check(
        "const a = 3 seconds",
        "E0103",
        "unknown unit `seconds`",
        "seconds",
    );
    assert!(d
        .help
        .as_deref()
        .is_some_and(|h| h.starts_with("close known units: `s`, `ms`, `min`, `h`")));
}

#[test]
fn e0103_not_for_names_on_the_next_line() {
    assert!(parse(FileId(0), "mission A { subject to { x <= 60\n y >= 0 } }").is_ok());
    assert!(parse(
        FileId(0),
        "mission A { initial { r = [4, 4, 0]  v = [1, 0, 0] m/s } }"
    )
    .is_ok());
}

#[test]
fn e0104_malformed_numbers() {
    let d = check(
        "const k = 1e",
        "E0104",
        "malformed number `1e`: expected digits after the exponent `e`",
        "1e",
    );
    assert_eq!(d.primary.message, "not a number");
    let d = check(
        "const k = .5",
        "E0104",
        "malformed number `.5`: a number must start with a digit",
        ".5",
    );
    assert_eq!(d.help.as_deref(), Some("write `0.5`"));
    check(
        "const k = 5. * x",
        "E0104",
        "malformed number `5.`: expected a digit after the decimal point",
        "5.",
    );
    check(
        "const k = 2.5e+ m",
        "E0104",
        "malformed number `2.5e+`: expected digits after the exponent `e`",
        "2.5e+",
    );
    check(
        "const k = 1e999",
        "E0104",
        "number literal `1e999` is too large",
        "1e999",
    );
}

#[test]
fn e0105_malformed_units() {
    let d = check(
        "model M {\n    state v: vec3[m / s]\n}\n",
        "E0105",
        "malformed unit expression: a unit is written without spaces",
        " / s",
    );
    assert_eq!(d.help.as_deref(), Some("write `m/s`"));
    check(
        "const a = 3 m/",
        "E0105",
        "malformed unit expression: expected a unit after `/`, found end of file",
        "/",
    );
    check(
        "const a = 3 m/ s",
        "E0105",
        "malformed unit expression: expected a unit right after `/`, found a space",
        "/",
    );
    check(
        "const a = 3 m/x",
        "E0105",
        "malformed unit expression: expected a unit after `/`, found `x`",
        "/x",
    );
    check(
        "const a = 3 m^x",
        "E0105",
        "malformed unit expression: expected an integer exponent after `^`, found `x`",
        "^x",
    );
    check(
        "model M { state v: vec3[m/] }",
        "E0105",
        "malformed unit expression: expected a unit after `/`, found `]`",
        "/",
    );
    // In a constraint list the parse continues after the bad unit; the unit is still reported.
    check(
        "mission A { subject to { norm(v) <= 3 m/ s } }",
        "E0105",
        "malformed unit expression: expected a unit after `/`, found a space",
        "/",
    );
}

#[test]
fn e0106_unclosed_delimiters() {
    let src = "mission A {\n    model point_mass(g = [0, 0, -3.7114] m/s^2\n    minimize fuel\n}\n";
    let d = check(src, "E0106", "unclosed delimiter `(`", "minimize");
    assert_eq!(
        d.primary.message,
        "expected `)`, found the keyword `minimize`"
    );
    assert_eq!(d.secondary.len(), 1);
    assert_eq!(
        d.secondary[0].span.start as usize,
        src.find('(').unwrap_or(0)
    );
    assert_eq!(d.secondary[0].message, "this `(` is never closed");
    assert_eq!(d.help.as_deref(), Some("add the missing `)`"));
    let src = "mission A {\n    minimize fuel\n";
    let d = check(src, "E0106", "unclosed delimiter `{`", "");
    assert_eq!(d.primary.message, "expected `}`, found end of file");
    assert_eq!(d.secondary[0].span.start, 10);
    let src = "const a = f(x]";
    let d = check(src, "E0106", "unclosed delimiter `(`", "]");
    assert_eq!(d.secondary[0].span.start, 11);
    // A `}` missing in the middle: the next block's `}` closes `subject to`, the mission's is
    // missing at the end; the parser wanted `}` before `horizon`.
    let src = "mission A {\n    subject to {\n        x <= 1\n\n    horizon { step = 1 s }\n}\n";
    let d = check(src, "E0106", "unclosed delimiter `{`", "horizon");
    assert_eq!(d.secondary[0].span.start, 27);
    let src = "const a = [1, 2";
    let d = check(src, "E0106", "unclosed delimiter `[`", "");
    assert_eq!(d.secondary[0].span.start, 10);
}

#[test]
fn e0107_unknown_types() {
    let d = check(
        "model M {\n    state r: vector3[m]\n}\n",
        "E0107",
        "unknown type `vector3`",
        "vector3",
    );
    assert_eq!(
        d.help.as_deref(),
        Some("did you mean `vec3`? (the types are `scalar`, `vecN` (N ≥ 1, e.g. `vec3`), `quat` and `mat3`)")
    );
    assert_eq!(d.primary.message, "not a type");
    let d = check(
        "model M { state r: vec0 }",
        "E0107",
        "unknown type `vec0`",
        "vec0",
    );
    assert!(d
        .help
        .as_deref()
        .is_some_and(|h| h.starts_with("a vector needs at least one element")));
    check(
        "model M { param J: mat4 }",
        "E0107",
        "unknown type `mat4`",
        "mat4",
    );
    check(
        "model M { control T: real[N] }",
        "E0107",
        "unknown type `real`",
        "real",
    );
}

#[test]
fn e0108_fractional_exponents() {
    let d = check(
        "const mu = 4.2828e13 m^1.5",
        "E0108",
        "non-integer unit exponent `1.5`",
        "1.5",
    );
    assert_eq!(d.primary.message, "unit exponents must be integers");
    check(
        "model M { param mu: scalar[m^3/s^-0.5] }",
        "E0108",
        "non-integer unit exponent `-0.5`",
        "-0.5",
    );
}

#[test]
fn e0109_doc_comment_documents_nothing() {
    let d = check(
        "const g_e = 9.807 m/s^2\n/// the end\n",
        "E0109",
        "doc comment `///` documents nothing",
        "/// the end",
    );
    assert_eq!(d.help.as_deref(), Some("use `//` for a plain comment"));
    check(
        "const a = 1 + /// inside\n 2",
        "E0109",
        "doc comment `///` documents nothing",
        "/// inside",
    );
    check(
        "mission A { initial { /// a condition\n r = r0 } }",
        "E0109",
        "doc comment `///` documents nothing",
        "/// a condition",
    );
}

#[test]
fn e0110_too_deep() {
    let src = format!("const a = {}1{}", "(".repeat(80), ")".repeat(80));
    let d = check(
        &src,
        "E0110",
        "brackets nested too deeply (more than 64 levels)",
        "(",
    );
    assert_eq!(d.primary.span.start, 10 + 64);
}

#[test]
fn parse_expr_reports_too() {
    let d = parse_expr(FileId(0), "[1500, 500, 2000] m m").unwrap_err();
    assert_eq!(d.code, "E0101");
    assert_eq!(d.message, "expected an operator or end of file, found `m`");
    let d = parse_expr(FileId(0), "3 furlongs").unwrap_err();
    assert_eq!(d.code, "E0103");
}

#[test]
fn the_file_id_is_kept() {
    let d = parse(FileId(7), "const a =").unwrap_err();
    assert_eq!(d.primary.span.file, FileId(7));
    let f = parse(FileId(7), "const a = 1 // c").unwrap();
    assert_eq!(f.items[0].span.file, FileId(7));
    assert_eq!(f.comments[0].span.file, FileId(7));
}

#[test]
fn every_rule_has_words() {
    // The match in `rule_words` is exhaustive; check the words themselves are words.
    use crate::parse::Rule;
    for r in [
        Rule::ident,
        Rule::rbrace,
        Rule::mission_stmt,
        Rule::unit_atom,
        Rule::EOI,
    ] {
        let (w, _) = super::rule_words(r);
        assert!(
            !w.is_empty() && !w.contains('_') || w.contains('`'),
            "{r:?}: {w}"
        );
    }
}

#[test]
fn e0101_helps_for_common_slips() {
    let d = check(
        "vehicle L { a = 1, b = 2 }",
        "E0101",
        "expected a name, a unit (`m`, `s`, `kg`, `N`, `deg`, `%`, …), an operator or `}`, found `,`",
        ",",
    );
    assert_eq!(
        d.help.as_deref(),
        Some("statements and fields are separated by spaces or new lines, not `,`")
    );
    let d = check(
        "model M { der r == v }",
        "E0101",
        "expected an expression, found `=`",
        "=",
    );
    assert_eq!(d.primary.span.start, 17);
    assert_eq!(
        d.help.as_deref(),
        Some("write `=` for equality and equations; there is no `==`")
    );
    let d = check(
        "mission A { during 0% .. 50% { x <= 1 } }",
        "E0101",
        "expected a mission statement (`model`, `input`, `initial`, `final`, `minimize`, `subject to`, `horizon`, `convexify`, …) or `}`, found the keyword `during`",
        "during",
    );
    assert_eq!(
        d.help.as_deref(),
        Some("`during` windows go inside `subject to { … }`")
    );
    // Postfix `(` and `[` fold into "an operator" when other operators are possible.
    let d = check(
        "mission A { minimize fuel, }",
        "E0101",
        "expected a mission statement (`model`, `input`, `initial`, `final`, `minimize`, `subject to`, `horizon`, `convexify`, …), an operator or `}`, found `,`",
        ",",
    );
    no_rule_names(&d);
    check("def f x", "E0101", "expected `(`, found `x`", "x");
}
