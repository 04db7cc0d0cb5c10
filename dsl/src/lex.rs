//! A small scan of the raw text that runs beside the grammar: it finds comments (the grammar
//! skips them) and matches brackets (for E0106 "unclosed delimiter" and the nesting guard).
//!
//! It knows exactly the lexical rules the grammar uses for the things it skips: `//` to the end
//! of the line, strings in double quotes that cannot span lines and may escape a quote.

/// A `//` or `///` comment, as byte offsets into the source (`end` excludes the newline).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RawComment {
    pub start: usize,
    pub end: usize,
    /// `///` but not `////` (as in Rust).
    pub doc: bool,
}

/// One opening bracket and where it was closed (`None`: never, or by the wrong closer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Open {
    pub pos: usize,
    pub ch: u8,
    pub close: Option<usize>,
}

#[derive(Debug, Default)]
pub(crate) struct Scan {
    pub comments: Vec<RawComment>,
    /// Opening brackets in source order.
    pub opens: Vec<Open>,
    /// The first opening bracket that is nested deeper than the limit.
    pub too_deep: Option<usize>,
}

pub(crate) fn closer_of(open: u8) -> u8 {
    match open {
        b'(' => b')',
        b'[' => b']',
        _ => b'}',
    }
}

/// The end (exclusive) of the string literal whose opening quote is at `open`: after its
/// closing quote, or at the end of the line or text when it has none (strings are one line;
/// `\\` escapes the next character).
pub fn string_end(bytes: &[u8], open: usize) -> usize {
    let mut i = open + 1;
    while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
        if bytes[i] == b'\\' && i + 1 < bytes.len() && bytes[i + 1] != b'\n' {
            i += 1;
        }
        i += 1;
    }
    if i < bytes.len() && bytes[i] == b'"' {
        i += 1;
    }
    i
}

pub(crate) fn scan(src: &str, max_depth: usize) -> Scan {
    let bytes = src.as_bytes();
    let mut out = Scan::default();
    let mut stack: Vec<usize> = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'"' => i = string_end(bytes, i),
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                let start = i;
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                let doc =
                    bytes.get(start + 2) == Some(&b'/') && bytes.get(start + 3) != Some(&b'/');
                out.comments.push(RawComment { start, end: i, doc });
            }
            c @ (b'(' | b'[' | b'{') => {
                stack.push(out.opens.len());
                out.opens.push(Open {
                    pos: i,
                    ch: c,
                    close: None,
                });
                if stack.len() > max_depth && out.too_deep.is_none() {
                    out.too_deep = Some(i);
                }
                i += 1;
            }
            c @ (b')' | b']' | b'}') => {
                if let Some(top) = stack.pop() {
                    if closer_of(out.opens[top].ch) == c {
                        out.opens[top].close = Some(i);
                    }
                }
                i += 1;
            }
            _ => i += 1,
        }
    }
    out
}

/// The innermost bracket open at byte `pos` (opened before it, not closed before it).
pub(crate) fn enclosing_open(scan: &Scan, pos: usize) -> Option<Open> {
    // Opens are in source order: the latest one opened before `pos` and not closed before it
    // is the innermost (those closed before `pos` cannot enclose it).
    scan.opens
        .iter()
        .rev()
        .filter(|o| o.pos < pos)
        .find(|o| !matches!(o.close, Some(c) if c < pos))
        .copied()
}

/// Is `c` a character of a name (`[A-Za-z0-9_]`)?
pub(crate) fn is_ident_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// The word (`[A-Za-z0-9_]+`) that contains byte `pos` or ends right at it.
pub(crate) fn word_around(src: &str, pos: usize) -> Option<(usize, usize)> {
    let b = src.as_bytes();
    let mut start = pos.min(b.len());
    while start > 0 && is_ident_char(b[start - 1]) {
        start -= 1;
    }
    let mut end = pos.min(b.len());
    while end < b.len() && is_ident_char(b[end]) {
        end += 1;
    }
    (start < end).then_some((start, end))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comments_outside_strings() {
        let s = scan("import \"a//b\" // c\n/// d\n//// e", 64);
        assert_eq!(s.comments.len(), 3);
        assert_eq!(s.comments[0].start, 14);
        assert!(!s.comments[0].doc);
        assert!(s.comments[1].doc);
        assert!(!s.comments[2].doc);
    }

    #[test]
    fn brackets_matched_and_unclosed() {
        let s = scan("f(a, [1, 2) // (\n{", 64);
        assert_eq!(s.opens.len(), 3);
        assert_eq!(s.opens[0].close, None, "`(` was closed by nothing");
        assert_eq!(s.opens[1].close, None, "`[` was closed by `)`");
        assert_eq!(enclosing_open(&s, 18).map(|o| o.ch), Some(b'{'));
        assert_eq!(enclosing_open(&s, 3).map(|o| o.ch), Some(b'('));
    }

    #[test]
    fn depth_limit() {
        let deep = "(".repeat(10);
        assert_eq!(scan(&deep, 4).too_deep, Some(4));
        assert_eq!(scan(&deep, 10).too_deep, None);
    }
}
