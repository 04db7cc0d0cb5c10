//! The `.descent` language front end: grammar (`descent.pest`), AST with byte spans, syntax
//! diagnostics (E01xx) and the canonical formatter.
//!
//! Start reading at [`parse()`] (text → [`ast::File`]), [`parse_recovering()`] (the same, going
//! on after syntax errors) and [`format()`] (AST → canonical text).
//!
//! Code map: `descent.pest` (the grammar, by banner sections), `parse.rs` (pairs → AST, spans,
//! doc comments, the `bad_*` rules turned into diagnostics, [`strip_spans`]), `syntax_error.rs`
//! (pest failures in words: every rule named by an exhaustive match), `lex.rs` (the side scan
//! for comments and brackets), `fast.rs` (a hand-written reader of the same grammar that
//! [`parse()`] tries first, about 15 times faster; on anything unexpected pest parses again and
//! words the error; `tests/fast_path.rs` holds the two equal), `recover.rs` (the recovering
//! parse: item by item, then statement by statement inside a broken item), `format.rs`,
//! `codes.rs` ([`syntax_codes`]).
//!
//! Changing the grammar means changing `fast.rs` too: `tests/fast_path.rs` fails while the two
//! read a file of the workspace differently, or while the fast path gives up on one that parses.
//!
//! Reading decisions that are not spelled out in LANGUAGE.md v1:
//! - A unit follows a literal on the same line and is written without spaces; anything spaced
//!   is an operator: `3100 N / m` is `3100 N` divided by `m`, `225 s * g_e` is a product. Only
//!   the known unit symbols are read as units after a literal, so a state named `m` after a
//!   vector on the same line is read as its unit: `v = [0, 0, 0]   m = 1 kg` needs a `;` or a
//!   newline (the error says so). In a type (`vec3[m/s]`) any word is accepted as a unit (the
//!   checker reports unknown ones, E0304) and spaces are E0105.
//! - Calls, `[i]` and `.field` are tight (no space before `(`, `[`, `.`), so a statement
//!   starting with `(` or `[` never continues the previous one.
//! - Reserved words: the item and statement keywords (`table`, `simulation`, `campaign`,
//!   `sweep` too), `during`, `and`, `or`, `in`; not `initial`, `final`, `to`, `guess` (calls and
//!   named arguments use them), nor the words that start statements of the version-2 blocks
//!   (`truth`, `replan`, `errors`, `record`, `disperse`, `vary`, `by`, `per`), which are told
//!   from a setting `name = value` by the token after them.
//! - Version 2 (LANGUAGE.md §7, sketched there): a table's argument unit is written as in a
//!   type, `1` when dimensionless; a row's key is a number literal with its unit, maybe negated;
//!   fewer than two rows is E0111. Draws are `dotted.name ~ dist(args) [per word]`.
//! - Recovery ([`parse_recovering()`]): see `recover.rs` for where reading resumes.
//! - A `///` doc comment must be followed by an item, a model or mission statement, a setting
//!   or a constraint; elsewhere it is E0109.
//!
//! Architecture invariants: parsing never panics, and bounds nesting (E0110) so that no
//! recursive pass over the tree can overflow the stack; `format` is idempotent and
//! `parse(format(x)) == parse(x)` up to spans.

// Library code reports bad input as diagnostics and errors, never by panicking (STYLE.md);
// tests may unwrap. CI (`.ci/run`) runs clippy with `-D warnings`.
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
// The API returns `Diagnostic` by value (the shared contract); errors are rare and cold.
#![allow(clippy::result_large_err)]

pub mod ast;
mod codes;
pub mod diagnostic;
pub mod format;
mod lex;
pub use lex::string_end;
pub mod parse;
pub mod span;
mod syntax_error;

pub use codes::{syntax_codes, CHECKED_SYNTAX_CODES};
pub use diagnostic::{CodeDoc, Diagnostic, Label, Severity};
pub use format::{format, format_expr};
pub use parse::{parse, parse_expr, parse_recovering, strip_expr_spans, strip_spans};
pub use span::{FileId, Span};
pub use syntax_error::{KEYWORDS, UNITS};
