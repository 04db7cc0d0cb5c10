//! Semantic tokens (`textDocument/semanticTokens/full`): what every word of a file is, for the
//! editor to colour.
//!
//! Names come from the check's resolution ([`FileAnalysis`]: the same references hover and
//! definition use), so `r` is coloured as a state in the mission that uses it and `MSL` as a
//! record wherever it is imported. The rest is lexical, by the grammar's own rules
//! (`dsl/src/descent.pest`, `dsl/src/lex.rs`): `//` comments to the end of the line, strings
//! in double quotes on one line, numbers, the reserved words [`dsl::KEYWORDS`] (and `to`
//! after `subject`). So a file with a syntax error still gets its comments, keywords and the
//! names of the items the parser recovered.
//!
//! Positions are delta-encoded in UTF-16 columns, tokens sorted and non-overlapping, each on
//! one line (LSP 3.17, "Semantic Tokens": `data` is five integers per token).

use compiler::check::builtin;
use dsl::FileId;
use lsp_types as lsp;

use super::analysis::{FileAnalysis, Target};
use super::text::LineIndex;

/// The legend's token types; a token's type is its index here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Keyword,
    /// The name of a record (`body`, `vehicle`), model, mission, table, simulation, campaign
    /// or sweep.
    Type,
    /// A const, a mission input, a model's `let` or `output`, `t`/`tf`/`tau`/`up`.
    Variable,
    /// A field of a record.
    Property,
    /// A model's state, control or param, a def's parameter.
    Parameter,
    /// A `def` or a built-in function.
    Function,
    Number,
    String,
    Comment,
    /// A unit symbol after a literal or in a type (`m`, `s` of `m/s^2`); a custom type,
    /// which clients without a style for it leave to the TextMate grammar.
    Unit,
}

const TYPES: [lsp::SemanticTokenType; 10] = [
    lsp::SemanticTokenType::KEYWORD,
    lsp::SemanticTokenType::TYPE,
    lsp::SemanticTokenType::VARIABLE,
    lsp::SemanticTokenType::PROPERTY,
    lsp::SemanticTokenType::PARAMETER,
    lsp::SemanticTokenType::FUNCTION,
    lsp::SemanticTokenType::NUMBER,
    lsp::SemanticTokenType::STRING,
    lsp::SemanticTokenType::COMMENT,
    lsp::SemanticTokenType::new("unit"),
];

/// The legend's modifiers; bit `i` of a token's bitset is modifier `i`.
const MODIFIERS: [lsp::SemanticTokenModifier; 3] = [
    lsp::SemanticTokenModifier::DECLARATION,
    lsp::SemanticTokenModifier::READONLY,
    lsp::SemanticTokenModifier::DEFAULT_LIBRARY,
];
const DECLARATION: u32 = 1 << 0;
const READONLY: u32 = 1 << 1;
const DEFAULT_LIBRARY: u32 = 1 << 2;

pub fn legend() -> lsp::SemanticTokensLegend {
    lsp::SemanticTokensLegend {
        token_types: TYPES.to_vec(),
        token_modifiers: MODIFIERS.to_vec(),
    }
}

/// One token, as byte offsets into the text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Token {
    start: usize,
    end: usize,
    kind: Kind,
    modifiers: u32,
}

/// The tokens of `text`, the text of file `a.file` of the check, delta-encoded.
pub fn semantic_tokens(text: &str, a: &FileAnalysis) -> Vec<lsp::SemanticToken> {
    let mut tokens = lexical(text);
    let same_text = a
        .result
        .sources
        .files
        .get(a.file.0 as usize)
        .is_some_and(|f| f.text == text);
    if same_text {
        tokens.extend(a.refs.iter().filter(|r| r.span.file == a.file).map(|r| {
            let (kind, mut modifiers) = classify(a, &r.target);
            if a.definition(&r.target) == Some(r.span) {
                modifiers |= DECLARATION;
            }
            Token {
                start: r.span.start as usize,
                end: r.span.end as usize,
                kind,
                modifiers,
            }
        }));
    }
    encode(text, tokens)
}

/// The token type and modifiers of a resolved name.
fn classify(a: &FileAnalysis, target: &Target) -> (Kind, u32) {
    match target {
        Target::Item(i) => {
            let Some(s) = a.result.index.items.get(*i) else {
                return (Kind::Variable, 0);
            };
            let prelude = if s.span.file == FileId(0) {
                DEFAULT_LIBRARY
            } else {
                0
            };
            match s.keyword {
                "const" => (Kind::Variable, READONLY | prelude),
                "def" => (Kind::Function, prelude),
                _ => (Kind::Type, prelude),
            }
        }
        Target::Field { .. } => (Kind::Property, READONLY),
        Target::Local(l) => match l.kind {
            "state" | "control" | "param" | "parameter" => (Kind::Parameter, 0),
            "field" => (Kind::Property, READONLY),
            _ => (Kind::Variable, 0), // input, let, output
        },
        Target::Builtin(name) if builtin(name).is_some() => (Kind::Function, DEFAULT_LIBRARY),
        Target::Builtin(_) => (Kind::Variable, READONLY | DEFAULT_LIBRARY),
    }
}

/// Comments, strings, numbers, units and keywords, by the grammar's lexical rules.
fn lexical(text: &str) -> Vec<Token> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut push = |start: usize, end: usize, kind: Kind| {
        out.push(Token {
            start,
            end,
            kind,
            modifiers: 0,
        })
    };
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let digits = |mut i: usize| {
        while i < bytes.len() && bytes[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    // The first byte after spaces, tabs and newlines from `i`.
    let next = |mut i: usize| {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        bytes.get(i).copied()
    };
    let mut previous_word = "";
    // The statement's first word (`vary` before its `by`).
    let mut statement_word = "";
    // The last byte that was neither whitespace nor in a comment.
    let mut previous_byte = b'\n';
    // A unit may follow here on the line (after a number or a vector literal).
    let mut unit_may_follow = false;
    // For each open `[`: whether it opens a type's unit (`vec3[m/s]`) or a vector literal.
    let mut brackets: Vec<Bracket> = Vec::new();
    // Between `table` and its `{`, where `h: m` gives the argument's unit.
    let mut table_header = false;
    let mut i = 0;
    while i < bytes.len() {
        let start = i;
        let c = bytes[i];
        if unit_may_follow && (c == b'%' || c.is_ascii_alphabetic()) {
            i = unit(text, i, UnitRule::AfterLiteral, &mut push);
            unit_may_follow = false;
            if i > start {
                previous_byte = bytes[i - 1];
                previous_word = "";
                continue;
            }
        }
        if !matches!(c, b' ' | b'\t') {
            unit_may_follow = false;
        }
        match c {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                let end = if i > start && bytes[i - 1] == b'\r' {
                    i - 1
                } else {
                    i
                };
                push(start, end, Kind::Comment);
                continue;
            }
            b'"' => {
                i = dsl::string_end(bytes, i);
                push(start, i, Kind::String);
            }
            c if c.is_ascii_digit() => {
                // `number` in the grammar: a `.` or exponent belongs to it only when a digit
                // follows (`0..1` is `0` `..` `1`).
                i = digits(i);
                if bytes.get(i) == Some(&b'.') && bytes.get(i + 1).is_some_and(u8::is_ascii_digit) {
                    i = digits(i + 1);
                }
                if matches!(bytes.get(i), Some(b'e' | b'E')) {
                    let sign = usize::from(matches!(bytes.get(i + 1), Some(b'+' | b'-')));
                    if bytes.get(i + 1 + sign).is_some_and(u8::is_ascii_digit) {
                        i = digits(i + 1 + sign);
                    }
                }
                push(start, i, Kind::Number);
                previous_word = "";
                // A number inside a word (`vec3`) is no literal; digits after a letter are
                // consumed with the word below, so this is a literal.
                unit_may_follow = true;
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                while i < bytes.len() && ident(bytes[i]) {
                    i += 1;
                }
                let word = &text[start..i];
                let statement_start = matches!(previous_byte, b'{' | b';' | b'\n' | b'}');
                if statement_start {
                    statement_word = word;
                }
                let after = next(i);
                let contextual = match word {
                    // Block statements: `initial {`, `guess {`, `replan {`, `errors {`, …
                    "initial" | "final" | "guess" | "replan" | "errors" | "record" | "disperse" => {
                        after == Some(b'{')
                    }
                    // `truth point_mass(…)`, `vary r0 by …`: a name follows, not `=`.
                    "truth" | "vary" => {
                        statement_start
                            && after.is_some_and(|b| b.is_ascii_alphabetic() || b == b'_')
                    }
                    "by" => statement_word == "vary" && !statement_start,
                    // `normal(100 N, 25 N) per step`
                    "per" => {
                        previous_byte == b')' && after.is_some_and(|b| b.is_ascii_alphabetic())
                    }
                    "to" => previous_word == "subject",
                    _ => false,
                };
                if dsl::KEYWORDS.contains(&word) || contextual {
                    push(start, i, Kind::Keyword);
                }
                table_header |= word == "table";
                if bytes.get(i) == Some(&b'[') && is_type_name(word) {
                    brackets.push(Bracket::Type);
                    i = unit(text, i + 1, UnitRule::InType, &mut push);
                    previous_byte = b'[';
                    previous_word = "";
                    continue;
                }
                previous_word = word;
                previous_byte = bytes[i - 1];
                continue;
            }
            b'[' => {
                brackets.push(Bracket::Other);
                i += 1;
            }
            b']' => {
                if brackets.pop() == Some(Bracket::Other) {
                    unit_may_follow = true;
                }
                i += 1;
            }
            b'{' => {
                table_header = false;
                i += 1;
            }
            b':' if table_header => {
                i = unit(text, i + 1, UnitRule::InType, &mut push).max(i + 1);
            }
            _ => {
                i += 1;
                // Past the rest of a multi-byte character.
                while i < bytes.len() && !text.is_char_boundary(i) {
                    i += 1;
                }
            }
        }
        if !bytes[start].is_ascii_whitespace() {
            previous_word = "";
            previous_byte = bytes[start];
        } else if bytes[start] == b'\n' {
            previous_byte = b'\n';
        }
    }
    out
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bracket {
    /// `vec3[`: a type's unit, closed by the `]` the unit scan stops at.
    Type,
    /// A vector literal or an index.
    Other,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UnitRule {
    /// After a literal: only the known symbols, each at a word boundary (`unit_atom`).
    AfterLiteral,
    /// In a type's brackets: any word (`type_unit_atom`; the checker reports unknown ones).
    InType,
}

/// `scalar`, `quat`, `mat3`, `vecN`: a word whose `[` opens a unit.
fn is_type_name(word: &str) -> bool {
    matches!(word, "scalar" | "quat" | "mat3")
        || word
            .strip_prefix("vec")
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

/// Reads a unit from byte `i` (after any spaces or tabs, on the line) as the grammar's `unit`
/// or `type_unit_expr`: factors `symbol(^exponent)?` joined by a tight `*` or `/`. Pushes a
/// token for each symbol and returns where the unit ends (`i` when there is none).
fn unit(text: &str, i: usize, rule: UnitRule, push: &mut impl FnMut(usize, usize, Kind)) -> usize {
    let bytes = text.as_bytes();
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut j = i;
    while matches!(bytes.get(j), Some(b' ' | b'\t')) {
        j += 1;
    }
    let mut end = i;
    loop {
        let start = j;
        if bytes.get(j) == Some(&b'%') {
            j += 1;
        } else if bytes
            .get(j)
            .is_some_and(|b| b.is_ascii_alphabetic() || *b == b'_')
        {
            while bytes.get(j).is_some_and(|b| ident(*b)) {
                j += 1;
            }
            let symbol = &text[start..j];
            if rule == UnitRule::AfterLiteral && !dsl::UNITS.contains(&symbol) {
                return end;
            }
        } else {
            return end;
        }
        push(start, j, Kind::Unit);
        if bytes.get(j) == Some(&b'^') {
            j += 1;
            if bytes.get(j) == Some(&b'-') {
                j += 1;
            }
            while bytes.get(j).is_some_and(u8::is_ascii_digit) {
                j += 1;
            }
        }
        end = j;
        if !matches!(bytes.get(j), Some(b'*' | b'/')) || bytes.get(j + 1) == Some(&b'/') {
            return end;
        }
        j += 1;
    }
}

/// Sorted, overlaps dropped (the first of two tokens that start together, the longer),
/// empty and multi-line tokens dropped, delta-encoded in UTF-16 columns.
fn encode(text: &str, mut tokens: Vec<Token>) -> Vec<lsp::SemanticToken> {
    tokens.sort_by_key(|t| (t.start, std::cmp::Reverse(t.end)));
    let ix = LineIndex::new(text);
    let mut out = Vec::with_capacity(tokens.len());
    let (mut line, mut column, mut end) = (0u32, 0u32, 0usize);
    for t in tokens {
        let Some(written) = text.get(t.start..t.end) else {
            continue;
        };
        if t.start < end || written.is_empty() || written.contains('\n') {
            continue;
        }
        let at = ix.position(t.start);
        out.push(lsp::SemanticToken {
            delta_line: at.line - line,
            delta_start: if at.line == line {
                at.character - column
            } else {
                at.character
            },
            length: written.encode_utf16().count() as u32,
            token_type: t.kind as u32,
            token_modifiers_bitset: t.modifiers,
        });
        (line, column, end) = (at.line, at.character, t.end);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<(&str, Kind)> {
        let mut ts = lexical(text);
        ts.sort_by_key(|t| t.start);
        ts.iter().map(|t| (&text[t.start..t.end], t.kind)).collect()
    }

    #[test]
    fn lexical_tokens_follow_the_grammar() {
        let text =
            "const g = 9.807e+0 // é\r\nsubject to { x in 0..1 }\nimport \"a\\\"b\"\nvec3 2.5e";
        assert_eq!(
            kinds(text),
            vec![
                ("const", Kind::Keyword),
                ("9.807e+0", Kind::Number),
                ("// é", Kind::Comment),
                ("subject", Kind::Keyword),
                ("to", Kind::Keyword),
                ("in", Kind::Keyword),
                ("0", Kind::Number),
                ("1", Kind::Number),
                ("import", Kind::Keyword),
                ("\"a\\\"b\"", Kind::String),
                ("2.5", Kind::Number),
            ]
        );
    }

    #[test]
    fn units_and_contextual_keywords_in_their_places() {
        let text = "\
const a = 9.807 m/s^2 + [1, 2] kg*m^-1 + x[0] + 80 % + 3 m_wet
model p { param g: vec3[m/s^2] state m: scalar[kg] }
table W(h: m, hold = zero) -> vec3[m/s] { 0 m => [0, 1, 0] m/s }
mission M {
    initial { r = initial(r) }
    final { m >= 1 kg }
    guess { tf = 70 s }
}
simulation S {
    truth point_mass(g = g)
    truth = 3
    replan { every = 1 s }
    errors { n ~ normal(0 N, 1 N) per step }
    record { r }
}
campaign C { disperse { x ~ normal(1, 2) per run } }
sweep W2 { vary Lander.isp by 1 s }
sweep W3 {
    vary r0, v0 by [5 %]
}
";
        let units: Vec<&str> = kinds(text)
            .into_iter()
            .filter(|(_, k)| *k == Kind::Unit)
            .map(|(w, _)| w)
            .collect();
        assert_eq!(
            units,
            [
                "m", "s", "kg", "m", "%", "m", "s", "kg", "m", "m", "s", "m", "m", "s", "kg", "s",
                "s", "N", "N", "s", "%"
            ]
        );
        let keywords: Vec<&str> = kinds(text)
            .into_iter()
            .filter(|(_, k)| *k == Kind::Keyword)
            .map(|(w, _)| w)
            .filter(|w| !dsl::KEYWORDS.contains(w))
            .collect();
        // `initial(r)` is a call and `truth = 3` a setting: no keywords there.
        assert_eq!(
            keywords,
            [
                "initial", "final", "guess", "truth", "replan", "errors", "per", "record",
                "disperse", "per", "vary", "by", "vary", "by"
            ]
        );
    }

    /// The units of every shipped file are where the parser reads them (each `UnitFactor`'s
    /// span, read off the tree's `Debug` form as tests/tests/vscode_extension.rs does), no
    /// more and no fewer.
    #[test]
    fn units_match_the_parser_on_the_shipped_files() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut files: Vec<std::path::PathBuf> = ["missions", "missions/lib"]
            .iter()
            .flat_map(|d| std::fs::read_dir(root.join(d)).into_iter().flatten())
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "descent"))
            .collect();
        files.push(root.join("compiler/src/prelude.descent"));
        let mut total = 0;
        for path in files {
            let src = std::fs::read_to_string(&path).unwrap_or_default();
            let tree = format!(
                "{:?}",
                dsl::parse(FileId(1), &src).unwrap_or_else(|d| panic!("{d:?}"))
            );
            let mut parsed = Vec::new();
            let mut rest = tree.as_str();
            while let Some(at) = rest.find("UnitFactor { symbol: \"") {
                rest = &rest[at..];
                let from = rest.find("start: ").unwrap_or(0) + "start: ".len();
                let n: String = rest[from..]
                    .chars()
                    .take_while(char::is_ascii_digit)
                    .collect();
                let symbol: String = rest["UnitFactor { symbol: \"".len()..]
                    .chars()
                    .take_while(|c| *c != '"')
                    .collect();
                let start: usize = n.parse().unwrap_or(usize::MAX);
                parsed.push((start, start + symbol.len()));
                rest = &rest[from..];
            }
            parsed.sort_unstable();
            let found: Vec<(usize, usize)> = lexical(&src)
                .into_iter()
                .filter(|t| t.kind == Kind::Unit)
                .map(|t| (t.start, t.end))
                .collect();
            assert_eq!(found, parsed, "{}", path.display());
            total += found.len();
        }
        assert!(total > 100, "only {total} units");
    }

    #[test]
    fn encoding_is_relative_and_counts_utf16_units() {
        // `𝑥` is 4 bytes and 2 UTF-16 units.
        let text = "// 𝑥\nconst a = 1 2";
        let data = encode(text, lexical(text));
        let five: Vec<[u32; 5]> = data
            .iter()
            .map(|t| {
                [
                    t.delta_line,
                    t.delta_start,
                    t.length,
                    t.token_type,
                    t.token_modifiers_bitset,
                ]
            })
            .collect();
        assert_eq!(
            five,
            vec![
                [0, 0, 5, Kind::Comment as u32, 0],
                [1, 0, 5, Kind::Keyword as u32, 0],
                [0, 10, 1, Kind::Number as u32, 0],
                [0, 2, 1, Kind::Number as u32, 0],
            ]
        );
    }
}
