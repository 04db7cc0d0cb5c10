//! The parser (and the recovering parser) never panics, whatever the input; and whatever it accepts, the formatter keeps.
//! Inputs: arbitrary strings, and the fixtures with random edits (a cheap fuzzer).

use dsl::{format, parse, parse_expr, parse_recovering, strip_spans, FileId};
use proptest::prelude::*;

const F: FileId = FileId(0);

fn fixtures() -> Vec<String> {
    let dir = format!("{}/tests/fixtures", env!("CARGO_MANIFEST_DIR"));
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .expect("fixtures")
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "descent"))
        .filter_map(|e| std::fs::read_to_string(e.path()).ok())
        .collect();
    out.sort();
    out
}

/// Pieces worth inserting: tokens of the language and the characters that break it.
const PIECES: &[&str] = &[
    "(", ")", "[", "]", "{", "}", ",", ";", "=", "..", ".", "-", "^", "*", "/", " ", "\n", "//",
    "///", "\"", "m", "s^2", "1", "1e", "0.5", "%", "in", "and", "during", "mission", "x", " m ",
    "é", "\t", "\\",
];

#[derive(Debug, Clone)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, usize),
}

fn apply(src: &str, edits: &[Edit]) -> String {
    let mut s = src.to_string();
    for e in edits {
        let len = s.len().max(1);
        match *e {
            Edit::Delete(at, n) => {
                let mut a = at % len;
                while a > 0 && !s.is_char_boundary(a) {
                    a -= 1;
                }
                let mut b = (a + n % 8).min(s.len());
                while b < s.len() && !s.is_char_boundary(b) {
                    b += 1;
                }
                s.replace_range(a..b, "");
            }
            Edit::Insert(at, piece) => {
                let mut a = at % len;
                while a > 0 && !s.is_char_boundary(a) {
                    a -= 1;
                }
                let a = a.min(s.len());
                s.insert_str(a, PIECES[piece % PIECES.len()]);
            }
        }
    }
    s
}

fn edit_strategy() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<usize>()).prop_map(|(a, n)| Edit::Delete(a, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, p)| Edit::Insert(a, p)),
    ]
}

/// Accepted input survives formatting: same tree, and formatting again changes nothing.
fn formatter_keeps(src: &str) -> Result<(), TestCaseError> {
    let Ok(f) = parse(F, src) else {
        return Ok(());
    };
    let once = format(&f, src);
    let f2 = parse(F, &once).map_err(|d| {
        TestCaseError::fail(format!(
            "formatted text does not parse: {} {}\n--- input\n{src}\n--- formatted\n{once}",
            d.code, d.message
        ))
    })?;
    let (mut a, mut b) = (f.clone(), f2.clone());
    strip_spans(&mut a);
    strip_spans(&mut b);
    prop_assert_eq!(&a, &b, "--- input\n{}\n--- formatted\n{}", src, once);
    let twice = format(&f2, &once);
    prop_assert_eq!(&twice, &once, "--- input\n{}", src);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(s in "\\PC{0,200}") {
        let _ = parse(F, &s);
        let _ = parse_recovering(F, &s);
        let _ = parse_expr(F, &s);
        formatter_keeps(&s)?;
    }

    #[test]
    fn edited_fixtures_never_panic_and_format_back(
        which in any::<usize>(),
        edits in prop::collection::vec(edit_strategy(), 1..4),
    ) {
        let fx = fixtures();
        let src = apply(&fx[which % fx.len()], &edits);
        match parse(F, &src) {
            Ok(_) => formatter_keeps(&src)?,
            Err(d) => {
                // A diagnostic points inside the file and says something.
                prop_assert!(d.primary.span.end as usize <= src.len());
                prop_assert!(d.primary.span.start <= d.primary.span.end);
                prop_assert!(d.code.starts_with("E01"));
                prop_assert!(!d.message.is_empty());
                prop_assert!(src.is_char_boundary(d.primary.span.start as usize));
                prop_assert!(src.is_char_boundary(d.primary.span.end as usize));
            }
        }
    }
}

/// Byte offsets of the whitespace in `src` (places where a comment can go without splitting a
/// token).
fn gaps(src: &str) -> Vec<usize> {
    src.char_indices()
        .filter(|(_, c)| *c == ' ' || *c == '\n')
        .map(|(i, _)| i)
        .filter(|&i| {
            // Not inside a comment (the fixtures have no `//` in strings).
            let line_start = src[..i].rfind('\n').map_or(0, |p| p + 1);
            !src[line_start..i].contains("//")
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    /// Comments and blank lines dropped between any two tokens of the fixtures: whatever the
    /// result means, formatting keeps it (tree, comments, idempotence).
    #[test]
    fn comments_anywhere_are_kept(
        which in any::<usize>(),
        places in prop::collection::vec((any::<usize>(), 0usize..4), 1..6),
    ) {
        let fx = fixtures();
        let mut src = fx[which % fx.len()].clone();
        for (n, (at, kind)) in places.into_iter().enumerate() {
            let g = gaps(&src);
            if g.is_empty() {
                break;
            }
            let at = g[at % g.len()];
            let piece = match kind {
                0 => format!(" // c{n}\n"),
                1 => format!("\n// own {n}\n"),
                2 => "\n\n\n".to_string(),
                _ => format!("\n/// doc {n}\n"),
            };
            src.insert_str(at, &piece);
        }
        match parse(F, &src) {
            Ok(f) => {
                let inserted = src.matches("// c").count() + src.matches("// own").count();
                let kept = f
                    .comments
                    .iter()
                    .filter(|c| c.text.starts_with(" c") || c.text.starts_with(" own"))
                    .count();
                prop_assert_eq!(kept, inserted);
                formatter_keeps(&src)?;
            }
            Err(d) => {
                // Only a misplaced doc comment, or a comment that split a unit from its literal.
                prop_assert!(["E0109", "E0101", "E0103", "E0105"].contains(&d.code), "{} {}\n{src}", d.code, d.message);
            }
        }
    }
}
