//! Syntax errors in words: pest's failures become E01xx diagnostics.
//!
//! [`rule_words`] names every grammar rule in words with an exhaustive `match` (no wildcard
//! arm), so a new rule cannot reach a user unnamed, and no message ever shows a rule's name.
//! Before the generic "expected …, found …" (E0101), a few situations get their own code:
//! an unknown unit after a literal (E0103) and an unclosed delimiter (E0106).

use crate::diagnostic::Diagnostic;
use crate::lex::{self, is_ident_char, Scan};
use crate::parse::Rule;
use crate::span::{FileId, Span};

/// The unit symbols the language knows (LANGUAGE.md §2).
pub const UNITS: &[&str] = &[
    "m", "km", "cm", "mm", "ft", "s", "ms", "min", "h", "kg", "N", "kN", "lbf", "Pa", "kPa", "bar",
    "mbar", "J", "W", "Hz", "rad", "deg", "%",
];

/// Reserved words: never names.
pub const KEYWORDS: &[&str] = &[
    "import",
    "units",
    "const",
    "body",
    "vehicle",
    "model",
    "def",
    "mission",
    "param",
    "state",
    "control",
    "let",
    "der",
    "output",
    "frame",
    "input",
    "minimize",
    "maximize",
    "then",
    "subject",
    "horizon",
    "convexify",
    "solver",
    "during",
    "and",
    "or",
    "in",
    "table",
    "simulation",
    "campaign",
    "sweep",
];

const ITEM_WORDS: &str = "an item (`import`, `units`, `const`, `body`, `vehicle`, `model`, `def`, \
`mission`, `table`, `simulation`, `campaign`, `sweep`)";

/// How a rule is named in messages, and where it goes in a list of alternatives (low first).
pub(crate) fn rule_words(rule: Rule) -> (&'static str, u8) {
    match rule {
        Rule::EOI => ("end of file", 9),
        Rule::WHITESPACE => ("a space or a new line", 9),
        Rule::COMMENT => ("a comment", 9),
        Rule::inline_space => ("a space", 9),
        Rule::ident_char => ("a letter, digit or `_`", 2),
        Rule::keyword => ("a keyword", 1),
        Rule::primary => ("an expression", 2),
        Rule::kw_import => ("`import`", 1),
        Rule::kw_units => ("`units`", 1),
        Rule::kw_const => ("`const`", 1),
        Rule::kw_body => ("`body`", 1),
        Rule::kw_vehicle => ("`vehicle`", 1),
        Rule::kw_model => ("`model`", 1),
        Rule::kw_def => ("`def`", 1),
        Rule::kw_mission => ("`mission`", 1),
        Rule::kw_param => ("`param`", 1),
        Rule::kw_state => ("`state`", 1),
        Rule::kw_control => ("`control`", 1),
        Rule::kw_let => ("`let`", 1),
        Rule::kw_der => ("`der`", 1),
        Rule::kw_output => ("`output`", 1),
        Rule::kw_frame => ("`frame`", 1),
        Rule::kw_input => ("`input`", 1),
        Rule::kw_initial => ("`initial`", 1),
        Rule::kw_final => ("`final`", 1),
        Rule::kw_minimize => ("`minimize`", 1),
        Rule::kw_maximize => ("`maximize`", 1),
        Rule::kw_then => ("`then`", 1),
        Rule::kw_subject => ("`subject to`", 1),
        Rule::kw_to => ("`to` (as in `subject to`)", 1),
        Rule::kw_horizon => ("`horizon`", 1),
        Rule::kw_convexify => ("`convexify`", 1),
        Rule::kw_solver => ("`solver`", 1),
        Rule::kw_guess => ("`guess`", 1),
        Rule::kw_during => ("`during`", 1),
        Rule::kw_and => ("`and`", 5),
        Rule::kw_or => ("`or`", 5),
        Rule::kw_in => ("`in`", 5),
        Rule::kw_table => ("`table`", 1),
        Rule::kw_simulation => ("`simulation`", 1),
        Rule::kw_campaign => ("`campaign`", 1),
        Rule::kw_sweep => ("`sweep`", 1),
        Rule::kw_truth => ("`truth`", 1),
        Rule::kw_replan => ("`replan`", 1),
        Rule::kw_errors => ("`errors`", 1),
        Rule::kw_record => ("`record`", 1),
        Rule::kw_disperse => ("`disperse`", 1),
        Rule::kw_vary => ("`vary`", 1),
        Rule::kw_by => ("`by` (as in `vary x by [...]`)", 1),
        Rule::kw_per => ("`per` (as in `per step`)", 6),
        Rule::ident => ("a name", 2),
        Rule::number => ("a number", 2),
        Rule::bad_number => ("a number", 2),
        Rule::bad_number_lit => ("a number", 2),
        Rule::string => ("a string in double quotes", 2),
        Rule::string_inner => ("the text of a string", 2),
        Rule::bad_string => ("a string in double quotes", 2),
        Rule::unit_atom => ("a unit (`m`, `s`, `kg`, `N`, `deg`, `%`, …)", 4),
        Rule::unit_op => ("`*` or `/` between units", 4),
        Rule::unit_exp => ("an integer exponent", 4),
        Rule::bad_unit_exp_frac => ("an integer exponent", 4),
        Rule::bad_unit_exp => ("an integer exponent", 4),
        Rule::unit_pow => ("`^` and an integer exponent", 4),
        Rule::unit_factor => ("a unit (`m`, `s`, `kg`, `N`, `deg`, `%`, …)", 4),
        Rule::bad_unit_factor => ("a unit", 4),
        Rule::unit => ("a unit (`m`, `s`, `kg`, `N`, `deg`, `%`, …)", 4),
        Rule::type_unit_atom => ("a unit", 4),
        Rule::type_unit_factor => ("a unit", 4),
        Rule::type_unit_expr => ("a unit", 4),
        Rule::bad_type_unit_spaced => ("the rest of the unit", 4),
        Rule::type_unit => ("a unit in brackets (`[m/s]`)", 4),
        Rule::type_name => ("a type (`scalar`, `vec3`, `quat`, `mat3`)", 2),
        Rule::type_expr => ("a type (`scalar`, `vec3[m]`, `quat`, `mat3`)", 2),
        Rule::lbrace => ("`{`", 7),
        Rule::rbrace => ("`}`", 8),
        Rule::lparen => ("`(`", 7),
        Rule::rparen => ("`)`", 8),
        Rule::lbracket => ("`[`", 7),
        Rule::rbracket => ("`]`", 8),
        Rule::comma => ("`,`", 7),
        Rule::colon => ("`:`", 7),
        Rule::eq => ("`=`", 7),
        Rule::arrow => ("`->` and the type of the values", 7),
        Rule::fat_arrow => ("`=>`", 7),
        Rule::tilde => ("`~` and a distribution", 7),
        Rule::expr => ("an expression", 2),
        Rule::and_expr => ("an expression", 2),
        Rule::cmp_expr => ("an expression", 2),
        Rule::cmp_op => ("a comparison (`=`, `<=`, `>=`, `<`, `>`)", 5),
        Rule::range_op => ("`..`", 6),
        Rule::sum => ("an expression", 2),
        Rule::sum_op => ("`+` or `-`", 5),
        Rule::product => ("an expression", 2),
        Rule::mul_op => ("`*` or `/`", 5),
        Rule::unary => ("an expression", 2),
        Rule::neg_op => ("`-`", 5),
        Rule::power => ("an expression", 2),
        Rule::pow_op => ("`^`", 5),
        Rule::postfix => ("an expression", 2),
        Rule::field_access => ("`.` and a field name", 5),
        Rule::index => ("an index `[i]`", 5),
        Rule::paren => ("an expression in parentheses", 2),
        Rule::number_lit => ("a number", 2),
        Rule::vector_lit => ("a vector `[…]`", 2),
        Rule::vector_body => ("a vector `[…]`", 2),
        Rule::call => ("a function call", 2),
        Rule::call_args => ("arguments in parentheses", 3),
        Rule::arg => ("an argument", 2),
        Rule::named_arg => ("a named argument `name = value`", 2),
        Rule::arg_value => ("an argument", 2),
        Rule::model_stmt => (
            "a model statement (`param`, `state`, `control`, `let`, `der`, `output`)",
            0,
        ),
        Rule::param_stmt => ("a `param` statement", 0),
        Rule::state_stmt => ("a `state` statement", 0),
        Rule::control_stmt => ("a `control` statement", 0),
        Rule::let_stmt => ("a `let` statement", 0),
        Rule::der_stmt => ("a `der` statement", 0),
        Rule::output_stmt => ("an `output` statement", 0),
        Rule::mission_stmt => (
            "a mission statement (`model`, `input`, `initial`, `final`, `minimize`, `subject to`, `horizon`, `convexify`, …)",
            0,
        ),
        Rule::mission_model => ("a `model` line", 0),
        Rule::frame_stmt => ("a `frame` statement", 0),
        Rule::input_stmt => ("an `input` statement", 0),
        Rule::boundary => ("an `initial { … }` or `final { … }` block", 0),
        Rule::condition => ("a condition (`r = r0`, `m >= 1505 kg`)", 0),
        Rule::objective => ("an objective (`minimize …`, `maximize …`)", 0),
        Rule::subject_to => ("a `subject to { … }` block", 0),
        Rule::constraint => ("a constraint or a `during` block", 0),
        Rule::during => ("a `during a .. b { … }` block", 0),
        Rule::horizon => ("a `horizon { … }` block", 0),
        Rule::convexify => ("a `convexify` statement", 0),
        Rule::solver => ("a `solver { … }` block", 0),
        Rule::guess => ("a `guess { … }` block", 0),
        Rule::settings => ("a block of settings `{ name = value … }`", 0),
        Rule::field => ("a field `name = value`", 0),
        Rule::table_item => ("a `table` block", 0),
        Rule::table_arg => ("the table's argument `name: unit` (`h: m`)", 2),
        Rule::table_unit => ("the unit of the argument (`m`, `s`, `1`)", 4),
        Rule::dimensionless => ("`1` (dimensionless)", 4),
        Rule::table_option => ("an option `name = value` (`hold = zero`)", 2),
        Rule::table_row => ("a row `key => value` (`0 m => [0.3, 1.0, 0]`)", 0),
        Rule::table_key => ("a number with its unit (`200 m`)", 2),
        Rule::path => ("a name or a dotted path (`nav.r`, `Lander.thrust_min`)", 2),
        Rule::draw => ("a draw `name ~ distribution(…)`", 0),
        Rule::distribution => ("a distribution (`normal(mean, sd)`, `uniform(a, b)`)", 2),
        Rule::per_clause => ("`per step`", 6),
        Rule::draws => ("a block of draws `{ name ~ normal(…) … }`", 0),
        Rule::setting => ("a setting `name = value`", 0),
        Rule::simulation_stmt => (
            "a simulation statement (`mission`, `truth`, `control`, `replan`, `errors`, `record`, `name = value`)",
            0,
        ),
        Rule::sim_mission => ("a `mission` line", 0),
        Rule::sim_truth => ("a `truth` line", 0),
        Rule::sim_control => ("a `control` block", 0),
        Rule::sim_replan => ("a `replan { … }` block", 0),
        Rule::sim_errors => ("an `errors { … }` block", 0),
        Rule::sim_record => ("a `record { … }` block", 0),
        Rule::record_entry => ("a recorded value (`fuel`, `name = value`)", 0),
        Rule::campaign_stmt => (
            "a campaign statement (`simulation`, `disperse`, `name = value`)",
            0,
        ),
        Rule::campaign_simulation => ("a `simulation` line", 0),
        Rule::campaign_disperse => ("a `disperse { … }` block", 0),
        Rule::sweep_stmt => (
            "a sweep statement (`mission`, `simulation`, `vary`, `name = value`)",
            0,
        ),
        Rule::sweep_mission => ("a `mission` line", 0),
        Rule::sweep_simulation => ("a `simulation` line", 0),
        Rule::sweep_vary => ("a `vary name by [values]` line (or `vary a, b by [values]`)", 0),
        Rule::simulation_item => ("a `simulation` block", 0),
        Rule::campaign_item => ("a `campaign` block", 0),
        Rule::sweep_item => ("a `sweep` block", 0),
        Rule::import_item => ("an `import`", 0),
        Rule::units_item => ("a `units` line", 0),
        Rule::const_item => ("a `const`", 0),
        Rule::record_item => ("a `body` or `vehicle` block", 0),
        Rule::model_item => ("a `model` block", 0),
        Rule::def_item => ("a `def`", 0),
        Rule::def_param => ("a parameter name", 2),
        Rule::mission_item => ("a `mission` block", 0),
        Rule::item => (ITEM_WORDS, 0),
        Rule::file => (ITEM_WORDS, 0),
        Rule::expr_only => ("an expression", 2),
        Rule::record_rest => ("a field `name = value` or `}`", 0),
        Rule::model_rest => (
            "a model statement (`param`, `state`, `control`, `let`, `der`, `output`) or `}`",
            0,
        ),
        Rule::mission_rest => (
            "a mission statement (`model`, `input`, `initial`, `final`, `minimize`, `subject to`, `horizon`, `convexify`, …) or `}`",
            0,
        ),
        Rule::table_rest => ("a row `key => value` (`0 m => [0.3, 1.0, 0]`) or `}`", 0),
        Rule::simulation_rest => (
            "a simulation statement (`mission`, `truth`, `control`, `replan`, `errors`, `record`, `name = value`) or `}`",
            0,
        ),
        Rule::campaign_rest => (
            "a campaign statement (`simulation`, `disperse`, `name = value`) or `}`",
            0,
        ),
        Rule::constraints_rest => ("a constraint, a `during` block or `}`", 0),
        Rule::sweep_rest => (
            "a sweep statement (`mission`, `simulation`, `vary`, `name = value`) or `}`",
            0,
        ),
    }
}

/// Operators that may continue an expression; several of them at once read "an operator".
fn is_operator(rule: Rule) -> bool {
    matches!(
        rule,
        Rule::kw_and
            | Rule::kw_or
            | Rule::kw_in
            | Rule::cmp_op
            | Rule::sum_op
            | Rule::mul_op
            | Rule::pow_op
            | Rule::field_access
            | Rule::index
            | Rule::call_args
            | Rule::lparen
            | Rule::lbracket
    )
}

/// "`a`", "`a` or `b`", "`a`, `b` or `c`".
fn join_or(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// The expected alternatives in words, or `None` if pest reported none.
fn expected_words(positives: &[Rule]) -> Option<String> {
    let ops = positives.iter().filter(|r| is_operator(**r)).count();
    let mut words: Vec<(&'static str, u8)> = Vec::new();
    let mut push = |w: (&'static str, u8)| {
        if !words.iter().any(|(x, _)| *x == w.0) {
            words.push(w);
        }
    };
    for r in positives {
        if ops >= 3 && is_operator(*r) {
            push(("an operator", 5));
        } else {
            push(rule_words(*r));
        }
    }
    if words.is_empty() {
        return None;
    }
    words.sort_by_key(|(_, rank)| *rank);
    let list: Vec<&str> = words.iter().map(|(w, _)| *w).collect();
    Some(join_or(&list))
}

/// What is at byte `pos`, in words: "`foo`", "the keyword `mission`", "`)`", "end of file".
pub(crate) fn describe_found(src: &str, pos: usize) -> String {
    let b = src.as_bytes();
    let Some(&c) = b.get(pos) else {
        return "end of file".to_string();
    };
    if c == b'\n' || c == b'\r' {
        return "the end of the line".to_string();
    }
    if c == b' ' || c == b'\t' {
        return "a space".to_string();
    }
    if is_ident_char(c) {
        let (s, e) = lex::word_around(src, pos).unwrap_or((pos, pos + 1));
        let w = src.get(s..e).unwrap_or("");
        if KEYWORDS.contains(&w) {
            return format!("the keyword `{w}`");
        }
        if c.is_ascii_digit() {
            return format!("the number `{w}`");
        }
        return format!("`{w}`");
    }
    let ch = src.get(pos..).and_then(|s| s.chars().next()).unwrap_or('?');
    if ch == '"' {
        return "a string".to_string();
    }
    format!("`{ch}`")
}

/// The span of the token at `pos` (a word, one character, or empty at the end of file).
fn token_span(file: FileId, src: &str, pos: usize) -> Span {
    let b = src.as_bytes();
    match b.get(pos) {
        None => Span::new(file, src.len(), src.len()),
        Some(&c) if is_ident_char(c) => {
            let (s, e) = lex::word_around(src, pos).unwrap_or((pos, pos + 1));
            Span::new(file, s.max(pos), e)
        }
        Some(_) => {
            let len = src
                .get(pos..)
                .and_then(|s| s.chars().next())
                .map_or(1, char::len_utf8);
            Span::new(file, pos, pos + len)
        }
    }
}

/// Does the text before `end` finish with a number (`3`, `4.53e-4`) or a vector (`]`)?
pub(crate) fn ends_with_literal(src: &str, end: usize) -> bool {
    let b = src.as_bytes();
    if end == 0 || end > b.len() {
        return false;
    }
    let last = b[end - 1];
    if last == b']' {
        return true;
    }
    if !last.is_ascii_digit() {
        return false;
    }
    let mut i = end;
    while i > 0 {
        let c = b[i - 1];
        let signed_exp = (c == b'-' || c == b'+') && i >= 2 && matches!(b[i - 2], b'e' | b'E');
        if is_ident_char(c) || c == b'.' || signed_exp {
            i -= 1;
        } else {
            break;
        }
    }
    b.get(i).is_some_and(u8::is_ascii_digit)
}

/// `-5 m =` right before `pos`: a table row's negative key read as a subtraction.
fn negative_row_key_before(b: &[u8], pos: usize) -> bool {
    if pos == 0 || b[pos - 1] != b'=' {
        return false;
    }
    let mut i = pos - 1;
    while i > 0
        && (is_ident_char(b[i - 1])
            || matches!(b[i - 1], b'.' | b'*' | b'/' | b'^' | b'%' | b' ' | b'\t'))
    {
        i -= 1;
    }
    i > 0
        && b[i - 1] == b'-'
        && b.get(i..pos - 1)
            .is_some_and(|k| k.iter().any(u8::is_ascii_digit))
}

/// Moves back from `q` over whitespace and comments.
fn skip_back(src: &str, scan: &Scan, mut q: usize) -> usize {
    let b = src.as_bytes();
    q = q.min(b.len());
    loop {
        while q > 0 && b[q - 1].is_ascii_whitespace() {
            q -= 1;
        }
        match scan.comments.iter().find(|c| c.end == q) {
            Some(c) if c.start < q => q = c.start,
            _ => return q,
        }
    }
}

/// Inline spaces before `start`, if any, and no newline: the start of that gap.
fn same_line_gap_start(src: &str, start: usize) -> usize {
    let b = src.as_bytes();
    let mut i = start;
    while i > 0 && (b[i - 1] == b' ' || b[i - 1] == b'\t') {
        i -= 1;
    }
    i
}

/// The words a failure at `pos` may be about: the one at `pos`, the one before it and the
/// one before that (whitespace between).
fn words_near(src: &str, scan: &Scan, pos: usize) -> Vec<(usize, usize)> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    if b.get(pos).is_some_and(|c| is_ident_char(*c)) {
        if let Some(w) = lex::word_around(src, pos) {
            out.push(w);
        }
    }
    let mut q = out.first().map_or(pos.min(b.len()), |w| w.0);
    for _ in 0..2 {
        q = skip_back(src, scan, q);
        if q > 0 && is_ident_char(b[q - 1]) {
            if let Some(w) = lex::word_around(src, q - 1) {
                out.push(w);
                q = w.0;
                continue;
            }
        }
        break;
    }
    out
}

/// An unknown word right after a literal on the same line, near the failure: E0103.
fn unknown_unit_near(file: FileId, src: &str, scan: &Scan, pos: usize) -> Option<Span> {
    for (s, e) in words_near(src, scan, pos) {
        let w = src.get(s..e)?;
        if w.starts_with(|c: char| c.is_ascii_digit()) || KEYWORDS.contains(&w) {
            continue;
        }
        if UNITS.contains(&w) {
            continue;
        }
        let gap = same_line_gap_start(src, s);
        if ends_with_literal(src, gap) {
            return Some(Span::new(file, s, e));
        }
    }
    None
}

/// `3 m/ s` or `3 m^ 2` before the failure: a unit operator followed by a space (E0105).
fn dangling_unit_op(file: FileId, src: &str, scan: &Scan, pos: usize) -> Option<Diagnostic> {
    let b = src.as_bytes();
    let q = skip_back(src, scan, pos);
    let op = *b.get(q.checked_sub(1)?)?;
    if !matches!(op, b'*' | b'/' | b'^') || q == pos {
        return None;
    }
    let op_at = q - 1;
    let (s, e) = lex::word_around(src, op_at.checked_sub(1)?)?;
    let unit = src.get(s..e)?;
    if e != op_at || !UNITS.contains(&unit) || !ends_with_literal(src, same_line_gap_start(src, s))
    {
        return None;
    }
    let opch = op as char;
    let what = if opch == '^' {
        "an integer exponent"
    } else {
        "a unit"
    };
    Some(
        Diagnostic::error(
            "E0105",
            format!("malformed unit expression: expected {what} right after `{opch}`, found a space"),
            Span::new(file, op_at, op_at + 1),
        )
        .with_label("a unit is written without spaces")
        .with_help(format!(
            "write the unit without spaces (`m/s^2`); to {} a value, put a space before `{opch}` too",
            match opch {
                '/' => "divide by",
                '*' => "multiply by",
                _ => "raise to",
            }
        )),
    )
}

/// A known unit symbol read as the unit of the literal before it, right before the failure:
/// `v = [0, 0, 0]   m = 1905 kg` reads `[0, 0, 0] m`.
fn unit_taken_before(src: &str, scan: &Scan, pos: usize) -> Option<String> {
    let q = skip_back(src, scan, pos);
    let (s, e) = lex::word_around(src, q.checked_sub(1)?)?;
    let w = src.get(s..e)?;
    if !UNITS.contains(&w) || e != q {
        return None;
    }
    let gap = same_line_gap_start(src, s);
    ends_with_literal(src, gap).then(|| w.to_string())
}

/// Unit symbols that look like `word` (prefix or one or two edits away), or the units of the
/// same dimension for common spelled-out names.
fn close_units(word: &str) -> Vec<&'static str> {
    let lower = word.to_ascii_lowercase();
    let stem = lower.trim_end_matches('s');
    let length = ["m", "km", "cm", "mm", "ft"];
    let time = ["s", "ms", "min", "h"];
    let mass = ["kg"];
    let force = ["N", "kN", "lbf"];
    let pressure = ["Pa", "kPa", "bar", "mbar"];
    let by_name: Option<&[&str]> = match stem {
        "furlong" | "mile" | "mi" | "yard" | "yd" | "inch" | "inche" | "foot" | "feet"
        | "meter" | "metre" | "kilometer" | "kilometre" | "nmi" | "au" => Some(&length),
        "sec" | "second" | "hr" | "hour" | "minute" | "day" => Some(&time),
        "g" | "gram" | "t" | "ton" | "tonne" | "lb" | "pound" | "kilogram" | "kilo" => Some(&mass),
        "newton" | "kilonewton" | "lbf" => Some(&force),
        "pascal" | "atm" | "psi" | "torr" => Some(&pressure),
        "degree" | "°" => Some(&["deg"]),
        "radian" => Some(&["rad"]),
        "percent" | "pct" => Some(&["%"]),
        "joule" => Some(&["J"]),
        "watt" => Some(&["W"]),
        "hertz" | "hz" => Some(&["Hz"]),
        _ => None,
    };
    if let Some(list) = by_name {
        return list.to_vec();
    }
    UNITS
        .iter()
        .copied()
        .filter(|u| {
            let ul = u.to_ascii_lowercase();
            let d = edit_distance(&lower, &ul);
            (d <= 1 && ul.len() > 1) || (d <= 2 && lower.len() >= 4 && ul.len() >= 3)
        })
        .collect()
}

/// Levenshtein distance (small inputs only).
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// E0103 for the word at `span`, which follows a literal on the same line.
pub(crate) fn unknown_unit(src: &str, span: Span) -> Diagnostic {
    let w = src.get(span.range()).unwrap_or("?");
    let mut d = Diagnostic::error("E0103", format!("unknown unit `{w}`"), span)
        .with_label("not a known unit");
    // `m2` → `m^2`
    let alpha: String = w.chars().take_while(|c| c.is_ascii_alphabetic()).collect();
    let digits = &w[alpha.len()..];
    let help = if !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit())
        && UNITS.contains(&alpha.as_str())
    {
        format!("powers of units are written with `^`: `{alpha}^{digits}`")
    } else {
        let close = close_units(w);
        let list = |us: &[&str]| {
            us.iter()
                .map(|u| format!("`{u}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let head = if close.is_empty() {
            format!("the known units are {}", list(UNITS))
        } else if close.len() == 1 {
            format!("the closest known unit is `{}`", close[0])
        } else {
            format!("close known units: {}", list(&close))
        };
        let note = if w == "g" || w == "t" {
            " (`g` and `t` are not units: those names are gravity and time)"
        } else {
            ""
        };
        format!("{head}{note}; to multiply by a value named `{w}`, write `* {w}`")
    };
    d = d.with_help(help);
    d
}

/// E0104 for a `bad_number` match.
pub(crate) fn bad_number(text: &str, span: Span) -> Diagnostic {
    let (what, fix) = if text.starts_with('.') {
        (
            "a number must start with a digit".to_string(),
            format!("write `0{text}`"),
        )
    } else if text.ends_with('.') {
        (
            "expected a digit after the decimal point".to_string(),
            format!("write `{}0` or `{}`", text, text.trim_end_matches('.')),
        )
    } else {
        (
            "expected digits after the exponent `e`".to_string(),
            "write the exponent as digits, e.g. `4.53e-4` or `1e4`".to_string(),
        )
    };
    Diagnostic::error("E0104", format!("malformed number `{text}`: {what}"), span)
        .with_label("not a number")
        .with_help(fix)
}

/// Pest's failure `e` in words. `base` is where in `src` the text pest parsed starts (0, or
/// an item or statement parsed alone by the recovering parser); `scan` is of all of `src`.
pub(crate) fn from_pest(
    file: FileId,
    src: &str,
    base: usize,
    scan: &Scan,
    e: pest::error::Error<Rule>,
) -> Diagnostic {
    let pos = base
        + match e.location {
            pest::error::InputLocation::Pos(p) => p,
            pest::error::InputLocation::Span((s, _)) => s,
        };
    let positives = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        pest::error::ErrorVariant::CustomError { .. } => {
            // Pest's resource guard (stack or call limit).
            return Diagnostic::error(
                "E0110",
                "input nested too deeply or too large to parse",
                token_span(file, src, pos),
            )
            .with_help("split the expression with `let`, `def` or `const`");
        }
    };

    if let Some(span) = unknown_unit_near(file, src, scan, pos) {
        return unknown_unit(src, span);
    }
    if let Some(d) = dangling_unit_op(file, src, scan, pos) {
        return d;
    }

    let found = describe_found(src, pos);
    let at = token_span(file, src, pos);
    // The parser wanted the closer of the innermost open bracket here and the file's brackets
    // do not balance: that bracket is the unclosed one (its closer was used further on).
    let wants = |ch: u8| {
        positives.iter().any(|r| {
            matches!(
                (r, ch),
                (Rule::rparen, b'(') | (Rule::rbracket, b'[') | (Rule::rbrace, b'{')
            )
        })
    };
    let unbalanced = scan.opens.iter().any(|o| o.close.is_none());
    if let Some(open) = lex::enclosing_open(scan, pos) {
        let unclosed = open.close.is_none() && (wants(open.ch) || pos >= src.len());
        if unclosed || (unbalanced && wants(open.ch)) {
            let opener = open.ch as char;
            let closer = lex::closer_of(open.ch) as char;
            let d = Diagnostic::error("E0106", format!("unclosed delimiter `{opener}`"), at)
                .with_label(format!("expected `{closer}`, found {found}"))
                .with_secondary(
                    Span::new(file, open.pos, open.pos + 1),
                    format!("this `{opener}` is never closed"),
                )
                .with_help(format!("add the missing `{closer}`"));
            return d;
        }
    }

    let message = match expected_words(&positives) {
        Some(words) => format!("expected {words}, found {found}"),
        None => format!("unexpected {found}"),
    };
    let mut d = Diagnostic::error("E0101", message, at).with_label(match found.as_str() {
        "end of file" => "the file ends here".to_string(),
        _ => "unexpected here".to_string(),
    });
    let word = lex::word_around(src, pos)
        .and_then(|(s, e)| src.get(s..e))
        .filter(|_| src.as_bytes().get(pos).is_some_and(|c| is_ident_char(*c)));
    if let Some(w) = word.filter(|w| KEYWORDS.contains(w)) {
        if positives.contains(&Rule::ident) {
            d = d.with_note(format!(
                "`{w}` is a reserved word and cannot be used as a name"
            ));
        }
    }
    let prev = skip_back(src, scan, pos);
    let b = src.as_bytes();
    if b.get(pos) == Some(&b',') && !positives.contains(&Rule::comma) {
        d = d.with_help("statements and fields are separated by spaces or new lines, not `,`");
    } else if b.get(pos) == Some(&b'=') && prev > 0 && b[prev - 1] == b'=' {
        d = d.with_help("write `=` for equality and equations; there is no `==`");
    } else if b.get(pos) == Some(&b'>') && negative_row_key_before(b, pos) {
        // `0 m => a   -5 m => b` reads `a - 5 m = > b`.
        d = d.with_help(
            "a table row whose key is negative continues the value before it (`a -5 m`): \
             end that row with `;`",
        );
    } else if word == Some("during") && positives.contains(&Rule::mission_stmt) {
        d = d.with_help("`during` windows go inside `subject to { … }`");
    }
    // Only where the unit has visibly eaten a name that starts a statement (`… m = 1 kg`): the
    // token after it is then a relation.
    let relation_follows = b.get(pos).is_some_and(|c| matches!(c, b'=' | b'<' | b'>'));
    if let Some(u) = unit_taken_before(src, scan, pos).filter(|_| relation_follows) {
        d = d.with_help(format!(
            "`{u}` right after a literal on the same line is read as its unit; \
             end the statement before it with `;` or start a new line"
        ));
    }
    d
}

#[cfg(test)]
#[path = "syntax_error_tests.rs"]
mod tests;
