//! `descent explain CODE`: the title, long explanation and example of a diagnostic code.

use std::io::Write;

use compiler::codes;

use super::{write_stdout, EXIT_INPUT, EXIT_OK};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A diagnostic code such as `E0302` (case does not matter).
    #[arg(value_name = "CODE")]
    pub code: String,
}

pub fn run(args: Args) -> u8 {
    match codes::lookup(&args.code) {
        Some(doc) => match write_stdout(&page(&doc)) {
            Ok(()) => EXIT_OK,
            Err(e) => e.exit_code(EXIT_OK),
        },
        None => {
            let code = compiler::render::visible(args.code.trim()).into_owned();
            let mut text = format!("error: no diagnostic code `{code}`\n");
            text.push_str("help: the known codes are:\n");
            for doc in codes::all() {
                text.push_str(&format!("  {}  {}\n", doc.code, doc.title));
            }
            let _ = write!(std::io::stderr(), "{text}");
            EXIT_INPUT
        }
    }
}

/// Width the explanation is wrapped to.
const WIDTH: usize = 88;

/// The page `explain` prints: `E0302: title`, the explanation wrapped to [`WIDTH`] columns, then
/// the example indented by four spaces.
pub fn page(doc: &codes::CodeDoc) -> String {
    let mut out = format!("{}: {}\n\n", doc.code, doc.title);
    for line in doc.explanation.trim_end().lines() {
        out.push_str(&wrap(line, WIDTH));
        out.push('\n');
    }
    out.push_str("\nExample:\n\n");
    for line in doc.example.trim_end().lines() {
        if line.is_empty() {
            out.push('\n');
        } else {
            out.push_str("    ");
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// Word-wraps one line; a list item (`- …`) continues with a hanging indent of two spaces.
fn wrap(line: &str, width: usize) -> String {
    let indent = if line.starts_with("- ") { "  " } else { "" };
    let mut out = String::new();
    let mut column = 0;
    for word in line.split(' ').filter(|w| !w.is_empty()) {
        let len = word.chars().count();
        if column > 0 && column + 1 + len > width {
            out.push('\n');
            out.push_str(indent);
            column = indent.len();
        } else if column > 0 {
            out.push(' ');
            column += 1;
        }
        out.push_str(word);
        column += len;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_breaks_at_spaces_with_hanging_indent_for_list_items() {
        assert_eq!(wrap("aaa bbb ccc", 7), "aaa bbb\nccc");
        assert_eq!(wrap("- aaa bbb ccc", 9), "- aaa bbb\n  ccc");
        assert_eq!(wrap("", 10), "");
        assert_eq!(
            wrap("averyveryverylongword x", 5),
            "averyveryverylongword\nx"
        );
    }

    #[test]
    fn every_page_fits_the_width_except_long_words() {
        for doc in codes::all() {
            let page = page(&doc);
            let example_at = page.find("\nExample:").unwrap_or(page.len());
            for line in page[..example_at].lines() {
                assert!(
                    line.chars().count() <= WIDTH || !line.trim().contains(' '),
                    "{}: line too long: {line}",
                    doc.code
                );
            }
            assert!(page.contains("Example:"));
        }
    }
}
