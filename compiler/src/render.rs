//! Diagnostics → text: the terminal (codespan-reporting, with or without colour) and JSON
//! (`descent check --format json`, editors, scripts).
//!
//! Architecture invariant: rendering never fails and never panics on a diagnostic, whatever its
//! spans say: a span past the end of its file is clamped, a span into an unknown file is shown
//! without source. Output is deterministic: diagnostics are sorted by file name, then position,
//! then code.

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::{Files, SimpleFiles};
use codespan_reporting::term;
use codespan_reporting::term::termcolor::{Ansi, NoColor, WriteColor};
use dsl::{Diagnostic, Label, Severity, Span};
use serde::Serialize;
use std::borrow::Cow;

use crate::source::SourceMap;

/// Whether terminal output carries ANSI colour codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Color {
    Never,
    Always,
}

/// The diagnostics in the order they are shown: by file name, start, end, then code and message.
pub fn sorted<'d>(sources: &SourceMap, diagnostics: &'d [Diagnostic]) -> Vec<&'d Diagnostic> {
    let mut out: Vec<&Diagnostic> = diagnostics.iter().collect();
    out.sort_by(|a, b| {
        let key = |d: &Diagnostic| {
            (
                file_name(sources, d.primary.span),
                d.primary.span.start,
                d.primary.span.end,
                d.code,
            )
        };
        key(a).cmp(&key(b)).then_with(|| a.message.cmp(&b.message))
    });
    out
}

fn file_name(sources: &SourceMap, span: Span) -> String {
    sources
        .files
        .get(span.file.0 as usize)
        .map(|f| f.name.clone())
        .unwrap_or_default()
}

/// Renders every diagnostic (sorted) for a terminal, as rustc does: `error[E0302]: …`, the
/// source line with the span underlined, secondary labels, `= note:` and `= help:` lines.
pub fn human(sources: &SourceMap, diagnostics: &[Diagnostic], color: Color) -> String {
    match color {
        Color::Never => {
            let mut out = NoColor::new(Vec::new());
            emit(&mut out, sources, diagnostics);
            String::from_utf8_lossy(&out.into_inner()).into_owned()
        }
        Color::Always => {
            let mut out = Ansi::new(Vec::new());
            emit(&mut out, sources, diagnostics);
            String::from_utf8_lossy(&out.into_inner()).into_owned()
        }
    }
}

/// Writes every diagnostic (sorted) to a colour-capable writer, e.g. a
/// `termcolor::StandardStream` on stderr. Write errors (a closed pipe) are ignored.
pub fn emit(out: &mut dyn WriteColor, sources: &SourceMap, diagnostics: &[Diagnostic]) {
    let files = files_of(sources);
    let config = term::Config::default();
    for d in sorted(sources, diagnostics) {
        let rich = to_codespan(&files, d, true);
        if term::emit(out, &config, &files, &rich).is_err() {
            // Cannot happen with clamped spans; never lose the message if it does.
            let bare = to_codespan(&files, d, false);
            let _ = term::emit(out, &config, &files, &bare);
        }
    }
}

/// `"1 error, 2 warnings"`, or `None` when there is nothing to report.
pub fn summary(diagnostics: &[Diagnostic]) -> Option<String> {
    let errors = diagnostics.iter().filter(|d| d.is_error()).count();
    let warnings = diagnostics.len() - errors;
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    match (errors, warnings) {
        (0, 0) => None,
        (e, 0) => Some(plural(e, "error")),
        (0, w) => Some(plural(w, "warning")),
        (e, w) => Some(format!("{}, {}", plural(e, "error"), plural(w, "warning"))),
    }
}

/// The files as shown on a terminal: names and text with control characters made harmless
/// ([`shown_text`], [`visible`]).
fn files_of(sources: &SourceMap) -> SimpleFiles<String, Cow<'_, str>> {
    let mut files = SimpleFiles::new();
    for f in &sources.files {
        files.add(visible(&f.name).into_owned(), shown_text(&f.text));
    }
    files
}

/// Whether `c` may not reach a terminal as it is: control characters other than newline and
/// tab (NUL, ESC starting a colour or cursor sequence, a lone carriage return that would
/// overwrite the line, C1 controls) and the bidirectional overrides that reorder what is
/// shown ("trojan source").
fn is_hidden_control(c: char) -> bool {
    (c.is_control() && c != '\n' && c != '\t')
        || matches!(c, '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// Source text with every [`is_hidden_control`] character replaced by the same number of
/// bytes (`?` per byte), so that every span keeps its meaning; a CR before a newline (CRLF
/// line ends) stays.
fn shown_text(text: &str) -> Cow<'_, str> {
    if !text.chars().any(|c| is_hidden_control(c) && c != '\r') && !has_lone_cr(text) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\r' && chars.peek() == Some(&'\n') {
            out.push(c);
        } else if is_hidden_control(c) {
            out.extend(std::iter::repeat_n('?', c.len_utf8()));
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

fn has_lone_cr(text: &str) -> bool {
    let b = text.as_bytes();
    b.iter()
        .enumerate()
        .any(|(i, &c)| c == b'\r' && b.get(i + 1) != Some(&b'\n'))
}

/// A message, label or file name with every `is_hidden_control` character written as an
/// escape (`\u{1b}`): what a diagnostic quotes from a file is shown, never executed.
pub fn visible(text: &str) -> Cow<'_, str> {
    if !text.chars().any(is_hidden_control) {
        return Cow::Borrowed(text);
    }
    Cow::Owned(
        text.chars()
            .map(|c| {
                if is_hidden_control(c) {
                    c.escape_unicode().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect(),
    )
}

/// The byte range of `span` clamped into its file's text on char boundaries, or `None` when the
/// file is unknown.
fn clamp(files: &SimpleFiles<String, Cow<'_, str>>, span: Span) -> Option<std::ops::Range<usize>> {
    let text = files.source(span.file.0 as usize).ok()?;
    let mut start = (span.start as usize).min(text.len());
    let mut end = (span.end as usize).clamp(start, text.len());
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    while !text.is_char_boundary(end) {
        end += 1;
    }
    Some(start..end)
}

fn is_empty_file(files: &SimpleFiles<String, Cow<'_, str>>, span: Span) -> bool {
    files
        .source(span.file.0 as usize)
        .is_ok_and(|text| text.is_empty())
}

fn to_codespan(
    files: &SimpleFiles<String, Cow<'_, str>>,
    d: &Diagnostic,
    with_labels: bool,
) -> cs::Diagnostic<usize> {
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let mut labels = Vec::new();
    let mut notes = Vec::new();
    if with_labels {
        let mut add = |label: &Label, style: cs::LabelStyle| match clamp(files, label.span) {
            // A file that could not be read is registered empty: there is no line to show.
            Some(range)
                if range.is_empty()
                    && is_empty_file(files, label.span)
                    && !label.message.is_empty() =>
            {
                notes.push(visible(&label.message).into())
            }
            Some(range) if range.is_empty() && is_empty_file(files, label.span) => {}
            Some(range) => labels.push(
                cs::Label::new(style, label.span.file.0 as usize, range)
                    .with_message(visible(&label.message)),
            ),
            None if !label.message.is_empty() => notes.push(visible(&label.message).into()),
            None => {}
        };
        add(&d.primary, cs::LabelStyle::Primary);
        for s in &d.secondary {
            add(s, cs::LabelStyle::Secondary);
        }
    }
    notes.extend(d.notes.iter().map(|n| format!("note: {}", visible(n))));
    if let Some(help) = &d.help {
        notes.push(format!("help: {}", visible(help)));
    }
    cs::Diagnostic::new(severity)
        .with_code(d.code)
        .with_message(visible(&d.message))
        .with_labels(labels)
        .with_notes(notes)
}

// ---------------------------------------------------------------------------------------------
// JSON

/// A place in a file: byte range and 1-based line/column (columns count characters).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Location {
    pub file: String,
    pub start: usize,
    pub end: usize,
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct JsonLabel {
    #[serde(flatten)]
    pub location: Location,
    pub primary: bool,
    pub message: String,
}

/// One diagnostic as `descent check --format json` prints it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct JsonDiagnostic {
    #[serde(flatten)]
    pub location: Location,
    /// `"error"` or `"warning"`.
    pub severity: &'static str,
    pub code: &'static str,
    pub message: String,
    /// The primary label first, then the secondary ones.
    pub labels: Vec<JsonLabel>,
    pub notes: Vec<String>,
    pub help: Option<String>,
}

fn location(files: &SimpleFiles<String, Cow<'_, str>>, span: Span) -> Location {
    let id = span.file.0 as usize;
    let name = files.name(id).unwrap_or_default();
    match clamp(files, span) {
        Some(range) => {
            let at = |byte: usize| {
                files
                    .location(id, byte)
                    .map(|l| (l.line_number, l.column_number))
                    .unwrap_or((1, 1))
            };
            let (line, column) = at(range.start);
            let (end_line, end_column) = at(range.end);
            Location {
                file: name,
                start: range.start,
                end: range.end,
                line,
                column,
                end_line,
                end_column,
            }
        }
        None => Location {
            file: name,
            start: span.start as usize,
            end: span.end as usize,
            line: 1,
            column: 1,
            end_line: 1,
            end_column: 1,
        },
    }
}

/// The diagnostics (sorted) as plain data ready for serde.
pub fn json_diagnostics(sources: &SourceMap, diagnostics: &[Diagnostic]) -> Vec<JsonDiagnostic> {
    let files = files_of(sources);
    sorted(sources, diagnostics)
        .into_iter()
        .map(|d| {
            let label = |l: &Label, primary: bool| JsonLabel {
                location: location(&files, l.span),
                primary,
                message: l.message.clone(),
            };
            let mut labels = vec![label(&d.primary, true)];
            labels.extend(d.secondary.iter().map(|l| label(l, false)));
            JsonDiagnostic {
                location: location(&files, d.primary.span),
                severity: match d.severity {
                    Severity::Error => "error",
                    Severity::Warning => "warning",
                },
                code: d.code,
                message: d.message.clone(),
                labels,
                notes: d.notes.clone(),
                help: d.help.clone(),
            }
        })
        .collect()
}

/// One JSON array (pretty-printed, ends with a newline) of every diagnostic, sorted.
pub fn json(sources: &SourceMap, diagnostics: &[Diagnostic]) -> String {
    let data = json_diagnostics(sources, diagnostics);
    let mut text = serde_json::to_string_pretty(&data).unwrap_or_else(|_| "[]".to_string());
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use dsl::FileId;
    use std::path::PathBuf;

    fn sources() -> SourceMap {
        let mut map = SourceMap::default();
        map.add(
            "<prelude>",
            PathBuf::from("<prelude>"),
            "model point_mass {}\n".into(),
        );
        map.add(
            "fig7.descent",
            PathBuf::from("fig7.descent"),
            "const a = 1 m\nconst b = a + 2\nconst a = 3 m\n".into(),
        );
        map
    }

    fn at(file: u32, start: usize, end: usize) -> Span {
        Span::new(FileId(file), start, end)
    }

    fn sample() -> Vec<Diagnostic> {
        vec![
            Diagnostic::error("E0201", "`a` is defined twice", at(1, 36, 37))
                .with_label("second definition")
                .with_secondary(at(1, 6, 7), "first defined here")
                .with_help("rename one of them"),
            Diagnostic::error(
                "E0302",
                "bare number where a length is needed",
                at(1, 28, 29),
            )
            .with_label("expected a length (m), found a bare number")
            .with_note("write the unit after the number: `2 m`"),
            Diagnostic::warning("W0201", "unused `const` `b`", at(1, 20, 21)),
        ]
    }

    #[test]
    fn plain_rendering_shows_code_position_labels_notes_and_help() {
        let text = human(&sources(), &sample(), Color::Never);
        let expected = "\
warning[W0201]: unused `const` `b`
  ┌─ fig7.descent:2:7
  │
2 │ const b = a + 2
  │       ^

error[E0302]: bare number where a length is needed
  ┌─ fig7.descent:2:15
  │
2 │ const b = a + 2
  │               ^ expected a length (m), found a bare number
  │
  = note: write the unit after the number: `2 m`

error[E0201]: `a` is defined twice
  ┌─ fig7.descent:3:7
  │
1 │ const a = 1 m
  │       - first defined here
2 │ const b = a + 2
3 │ const a = 3 m
  │       ^ second definition
  │
  = help: rename one of them

";
        assert_eq!(text, expected);
        assert!(!text.contains('\u{1b}'));
    }

    #[test]
    fn coloured_rendering_has_ansi_codes_and_the_same_words() {
        let text = human(&sources(), &sample(), Color::Always);
        assert!(text.contains("\u{1b}["));
        assert!(text.contains("E0302"));
        assert!(text.contains("expected a length (m), found a bare number"));
    }

    #[test]
    fn order_is_by_file_then_position_whatever_the_input_order() {
        let mut reversed = sample();
        reversed.reverse();
        let a = human(&sources(), &sample(), Color::Never);
        let b = human(&sources(), &reversed, Color::Never);
        assert_eq!(a, b);
        let codes: Vec<&str> = sorted(&sources(), &sample())
            .iter()
            .map(|d| d.code)
            .collect();
        assert_eq!(codes, ["W0201", "E0302", "E0201"]);
    }

    #[test]
    fn broken_spans_do_not_panic() {
        let diags = vec![
            Diagnostic::error("E0202", "past the end", at(1, 500, 900)),
            Diagnostic::error("E0202", "reversed", at(1, 9, 3)),
            Diagnostic::error("E0202", "no such file", at(7, 0, 3)).with_label("lost"),
        ];
        let text = human(&sources(), &diags, Color::Never);
        assert!(text.contains("past the end"));
        assert!(text.contains("reversed"));
        assert!(text.contains("no such file"));
        assert!(text.contains("lost"));
        let json: serde_json::Value = serde_json::from_str(&json(&sources(), &diags)).unwrap();
        assert_eq!(json.as_array().map(Vec::len), Some(3));
    }

    #[test]
    fn utf8_spans_are_clamped_to_char_boundaries() {
        let mut map = SourceMap::default();
        map.add(
            "u.descent",
            PathBuf::from("u.descent"),
            "const α = 1 m\n".into(),
        );
        // Byte 7 is inside `α` (bytes 6..8).
        let diags = vec![Diagnostic::error("E0202", "x", at(0, 7, 7))];
        let data = json_diagnostics(&map, &diags);
        assert_eq!((data[0].location.start, data[0].location.end), (6, 8));
        assert_eq!((data[0].location.line, data[0].location.column), (1, 7));
        assert_eq!(data[0].location.end_column, 8);
    }

    #[test]
    fn json_has_every_field_with_one_based_positions() {
        let text = json(&sources(), &sample());
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let items = value.as_array().unwrap();
        assert_eq!(items.len(), 3);
        let dup = &items[2];
        assert_eq!(dup["file"], "fig7.descent");
        assert_eq!(dup["code"], "E0201");
        assert_eq!(dup["severity"], "error");
        assert_eq!(dup["message"], "`a` is defined twice");
        assert_eq!(
            (dup["start"].as_u64(), dup["end"].as_u64()),
            (Some(36), Some(37))
        );
        assert_eq!(
            (dup["line"].as_u64(), dup["column"].as_u64()),
            (Some(3), Some(7))
        );
        assert_eq!(
            (dup["end_line"].as_u64(), dup["end_column"].as_u64()),
            (Some(3), Some(8))
        );
        assert_eq!(dup["help"], "rename one of them");
        let labels = dup["labels"].as_array().unwrap();
        assert_eq!(labels.len(), 2);
        assert_eq!(labels[0]["primary"], true);
        assert_eq!(labels[1]["primary"], false);
        assert_eq!(labels[1]["line"].as_u64(), Some(1));
        assert_eq!(labels[1]["message"], "first defined here");
        assert_eq!(
            items[1]["notes"][0],
            "write the unit after the number: `2 m`"
        );
        assert!(items[0]["help"].is_null());
        assert_eq!(items[0]["severity"], "warning");
    }

    #[test]
    fn control_characters_never_reach_the_terminal() {
        let mut map = SourceMap::default();
        map.add(
            "e\u{1b}[2Jvil.descent",
            PathBuf::from("evil.descent"),
            "const a = 1 m\u{1b}[31m RED\u{0}\rX\u{202E}dcba\u{85}\r\nconst b = 2\r\n".into(),
        );
        let diags = vec![Diagnostic::error("E0101", "found `\u{1b}`", at(0, 13, 14))
            .with_label("the \u{7}bell")
            .with_note("\u{9b}31m")];
        for color in [Color::Never, Color::Always] {
            let text = human(&map, &diags, color);
            if color == Color::Never {
                assert!(!text.contains('\u{1b}'), "{text}");
                assert!(
                    text.contains("const a = 1 m?[31m RED??X???dcba??"),
                    "{text}"
                );
            } else {
                // Our own colour codes only: the file's `ESC [2J` (clear screen) is not there.
                assert!(!text.contains("\u{1b}[2J"), "{text}");
            }
            for bad in ['\u{0}', '\u{7}', '\u{9b}', '\u{202E}', '\u{85}'] {
                assert!(!text.contains(bad), "{bad:?} in {text:?}");
            }
            assert!(!text.contains("\rX"), "a lone CR: {text:?}");
            assert!(
                text.contains("\\u{1b}"),
                "the message shows the escape: {text}"
            );
        }
        // Spans keep their meaning: the caret is under the ESC's place.
        let data = json_diagnostics(&map, &diags);
        assert_eq!((data[0].location.line, data[0].location.column), (1, 14));
    }

    #[test]
    fn summary_counts_errors_and_warnings() {
        assert_eq!(summary(&[]), None);
        assert_eq!(summary(&sample()).as_deref(), Some("2 errors, 1 warning"));
        assert_eq!(summary(&sample()[2..]).as_deref(), Some("1 warning"));
        assert_eq!(summary(&sample()[..1]).as_deref(), Some("1 error"));
    }
}
