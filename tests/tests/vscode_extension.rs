//! The VS Code extension's tests (editors/vscode/test, on node's test runner), run from the Rust
//! suite so that `cargo test --workspace` covers them: the TextMate grammar, the client, its type
//! check and packaging with `@vscode/vsce`. They need `node` 20 or newer and the
//! extension's `node_modules` (`npm ci` in editors/vscode, which `.ci/run` does when `npm`
//! exists). Without them each test prints a `skipped:` line and passes.
//!
//! The grammar test is also given the parser's own facts: its reserved words (`dsl::KEYWORDS`),
//! the checker's built-in functions (`compiler::check::builtin_names`),
//! its units (`dsl::UNITS`) and the byte span of every unit it reads in the shipped files, so
//! the highlighter is checked against the real parser, not against itself.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the workspace")
        .to_path_buf()
}

fn extension() -> PathBuf {
    repo().join("editors").join("vscode")
}

/// The packages the node tests load, all installed by `npm ci`.
const PACKAGES: &[&str] = &[
    "vscode-textmate",
    "vscode-oniguruma",
    "vscode-languageclient",
    "typescript",
    "@types/vscode",
    "@vscode/vsce",
    "yauzl",
];

/// Why the node tests cannot run on this machine, if they cannot.
fn unavailable() -> Option<String> {
    let version = match Command::new("node").arg("--version").output() {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).trim().to_string(),
        _ => return Some("`node` is not on PATH".to_string()),
    };
    let major: u32 = version
        .trim_start_matches('v')
        .split('.')
        .next()
        .and_then(|m| m.parse().ok())
        .unwrap_or(0);
    if major < 20 {
        return Some(format!("node {version} is older than 20"));
    }
    let modules = extension().join("node_modules");
    for package in PACKAGES {
        if !modules.join(package).join("package.json").is_file() {
            return Some(format!(
                "editors/vscode/node_modules/{package} is missing (run `npm ci` in editors/vscode)"
            ));
        }
    }
    None
}

/// Prints a line that `cargo test` shows even for a passing test.
fn say(line: String) {
    // Straight to stderr in one write: the harness captures `eprintln!` of passing tests.
    let _ = std::io::stderr()
        .lock()
        .write_all(format!("{line}\n").as_bytes());
}

/// Runs node's test runner on `files` (relative to editors/vscode) and fails with its report
/// unless every test passed; node tests that skip themselves (packaging without `npm`) are
/// named in a `skipped:` line, and fail the test when `skips_allowed` is false. Prints a
/// `skipped:` line instead when node cannot run here at all.
fn node_tests(name: &str, files: &[&str], env: &[(&str, PathBuf)], skips_allowed: bool) {
    if let Some(why) = unavailable() {
        say(format!("skipped: vscode_extension::{name}: {why}"));
        return;
    }
    let mut cmd = Command::new("node");
    cmd.args(["--test", "--test-reporter=tap"])
        .args(files)
        .current_dir(extension());
    for (key, value) in env {
        cmd.env(key, value);
    }
    let out = cmd.output().expect("node runs");
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "node --test {files:?} failed:\n{report}"
    );
    // node's own summary lines (`# pass 16`, `# fail 0`, `# skipped 0`).
    let count = |key: &str| {
        report
            .lines()
            .find_map(|l| l.strip_prefix(&format!("# {key} ")))
            .and_then(|n| n.trim().parse::<usize>().ok())
    };
    assert!(
        count("pass").unwrap_or(0) > 0,
        "no node test passed:\n{report}"
    );
    assert_eq!(count("fail"), Some(0), "node tests failed:\n{report}");
    let skips: Vec<&str> = report.lines().filter(|l| l.contains(" # SKIP")).collect();
    assert!(
        skips_allowed || skips.is_empty(),
        "node tests skipped:\n{}",
        skips.join("\n")
    );
    for skip in skips {
        say(format!("skipped: vscode_extension::{name}: {skip}"));
    }
}

/// `.descent` files under `dir`, recursively.
fn descent_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            descent_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "descent") {
            out.push(path);
        }
    }
}

/// The byte spans of every unit the parser reads in `src` (after literals and in types), in
/// source order.
///
/// The AST has no visitor, so the spans are read off its `Debug` form, where each unit is
/// `UnitExpr { factors: [UnitFactor { … }, …], span: Span { file: FileId(0), start: A, end: B } }`.
/// The caller checks that every span found covers a unit's text, so a change of that form fails
/// loudly instead of finding nothing.
fn unit_spans(src: &str) -> Vec<[usize; 2]> {
    let file = dsl::parse(dsl::FileId(0), src).unwrap_or_else(|d| panic!("{d:?}"));
    let debug = format!("{file:?}");
    let mut spans = Vec::new();
    let mut rest = debug.as_str();
    while let Some(at) = rest.find("UnitExpr { factors: [") {
        rest = &rest[at..];
        let close = rest.find(']').expect("factors end");
        let tail = &rest[close..];
        let number = |key: &str| -> usize {
            let from = tail.find(key).expect("span field") + key.len();
            let digits: String = tail[from..]
                .chars()
                .take_while(char::is_ascii_digit)
                .collect();
            digits.parse().expect("a byte offset")
        };
        spans.push([number("start: "), number("end: ")]);
        rest = &rest[close..];
    }
    spans.sort_unstable();
    spans
}

/// The parser's facts for the grammar test, as JSON in a file.
fn language_facts() -> PathBuf {
    let root = repo();
    let mut files = Vec::new();
    descent_files(&root.join("missions"), &mut files);
    files.push(root.join("compiler").join("src").join("prelude.descent"));
    files.sort();
    let mut total = 0;
    let files: Vec<serde_json::Value> = files
        .iter()
        .map(|path| {
            let src = std::fs::read_to_string(path).expect("read a shipped file");
            let spans = unit_spans(&src);
            for [start, end] in &spans {
                let text = &src[*start..*end];
                assert!(
                    dsl::UNITS.iter().any(|u| text.starts_with(u)),
                    "{}: span {start}..{end} is {text:?}, not a unit",
                    path.display()
                );
            }
            total += spans.len();
            let rel = path.strip_prefix(&root).expect("inside the repository");
            serde_json::json!({
                "path": rel.to_string_lossy().replace('\\', "/"),
                "units": spans,
            })
        })
        .collect();
    assert!(total > 100, "only {total} units found in the shipped files");
    let facts = serde_json::json!({
        "keywords": dsl::KEYWORDS,
        "units": dsl::UNITS,
        "builtins": compiler::check::builtin_names().collect::<Vec<_>>(),
        "files": files,
    });
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("vscode_language_facts.json");
    std::fs::write(&out, facts.to_string()).expect("write the facts");
    out
}

#[test]
fn grammar() {
    // The facts are computed only where node runs; with them nothing in the file may skip.
    let env = match unavailable() {
        None => vec![("DESCENT_LANGUAGE_FACTS", language_facts())],
        Some(_) => Vec::new(),
    };
    node_tests("grammar", &["test/grammar.test.js"], &env, false);
}

#[test]
fn client() {
    node_tests(
        "client",
        &["test/client.test.js", "test/types.test.js"],
        &[],
        false,
    );
}

#[test]
fn package() {
    // Packaging skips itself without `npm` or below node 20 (what @vscode/vsce needs).
    node_tests("package", &["test/package.test.js"], &[], true);
}

#[test]
fn unit_spans_reads_every_unit() {
    // The scraper itself, on a case with a number, a vector and a type unit (no node needed).
    let src = "const a = 3 m/s^2\nconst b = [1, 2] kN\nmodel p {\n    param g: vec3[m/s^2]\n}\n";
    let got: Vec<&str> = unit_spans(src).iter().map(|[s, e]| &src[*s..*e]).collect();
    assert_eq!(got, ["m/s^2", "kN", "m/s^2"]);
}
