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

use compiler::check::BUILTIN_FUNCTIONS;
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
}

const TYPES: [lsp::SemanticTokenType; 9] = [
    lsp::SemanticTokenType::KEYWORD,
    lsp::SemanticTokenType::TYPE,
    lsp::SemanticTokenType::VARIABLE,
    lsp::SemanticTokenType::PROPERTY,
    lsp::SemanticTokenType::PARAMETER,
    lsp::SemanticTokenType::FUNCTION,
    lsp::SemanticTokenType::NUMBER,
    lsp::SemanticTokenType::STRING,
    lsp::SemanticTokenType::COMMENT,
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
        Target::Builtin(name) if BUILTIN_FUNCTIONS.contains(&name.as_str()) => {
            (Kind::Function, DEFAULT_LIBRARY)
        }
        Target::Builtin(_) => (Kind::Variable, READONLY | DEFAULT_LIBRARY),
    }
}

/// Comments, strings, numbers and keywords, by the grammar's lexical rules.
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
    let mut previous_word = "";
    let mut i = 0;
    while i < bytes.len() {
        let start = i;
        match bytes[i] {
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
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                while i < bytes.len() && ident(bytes[i]) {
                    i += 1;
                }
                let word = &text[start..i];
                if dsl::KEYWORDS.contains(&word) || (word == "to" && previous_word == "subject") {
                    push(start, i, Kind::Keyword);
                }
                previous_word = word;
            }
            c => {
                if !c.is_ascii_whitespace() {
                    previous_word = "";
                }
                i += 1;
                // Past the rest of a multi-byte character.
                while i < bytes.len() && !text.is_char_boundary(i) {
                    i += 1;
                }
            }
        }
    }
    out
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
