//! UI (diagnostics) snapshot tests.
//!
//! Every `tests/ui/**/*.descent` is checked from disk (so imports find the files beside it) and
//! its diagnostics are rendered without colour, file names (in spans and in messages) relative
//! to `tests/ui/`. The text
//! must equal the `.stderr` file beside the input; `DESCENT_BLESS=1 cargo test -p descent-tests
//! --test ui` rewrites those files.
//!
//! Inline markers keep a bless from accepting a wrong span: a line ending in `//~ E0302` (or
//! several codes, `//~ E0301 E0202`) must carry a diagnostic with that code whose primary span
//! starts on that line, and every error and warning must be marked so.
//!
//! Files whose name starts with `_` are only imported by other tests; they are not checked on
//! their own (their markers still count whenever a test loads them).
//!
//! Every other file is checked as `descent check` does it: the checker, then the analysis of
//! each mission that `solve` makes before solving (`compiler::check::analyze`: the method,
//! E04xx, E05xx).
//!
//! Files under `tests/ui/solve/` (the solve mode) are solved instead, the one mission of each
//! as `descent solve` does it: the checker, then the lossless or successive solve (with
//! `convexify auto`'s fallback), whose diagnostics join the checker's: the snapshots of the
//! solve-time codes (E04xx–E06xx, W06xx) as `descent solve` reports them.
//! Files under `tests/ui/emit/` are emitted, the first mission of each as `descent emit` does
//! it (`compiler::emit::emit`, nothing written), and its diagnostics join: E07xx.
//!
//! A test whose input has a line starting with `// known-bug:` documents a bug elsewhere (the
//! markers say what should happen, the snapshot what happens now): its marker mismatches are
//! expected, and once they disappear the test fails until the `known-bug` line is removed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use compiler::render::{self, Color};
use compiler::{DiskLoader, SourceMap};
use dsl::Diagnostic;

fn ui_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("ui")
}

fn files_with_extension(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files_with_extension(&path, ext, out);
        } else if path.extension().is_some_and(|e| e == ext) {
            out.push(path);
        }
    }
}

fn is_helper(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('_'))
}

/// `path` relative to `tests/ui`, with `/` separators, if it is inside.
fn relative(path: &Path, root: &Path) -> Option<String> {
    let rel = path.strip_prefix(root).ok()?;
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    Some(parts.join("/"))
}

/// The source map with every file inside `tests/ui` named relative to it.
fn relativize(sources: &SourceMap, root: &Path) -> SourceMap {
    let mut out = sources.clone();
    for file in &mut out.files {
        if let Some(rel) =
            relative(&file.path, root).or_else(|| relative(Path::new(&file.name), root))
        {
            file.name = rel;
        }
    }
    out
}

/// The codes marked on each line: `(line number from 1, code)`.
fn markers(text: &str) -> BTreeSet<(usize, String)> {
    let mut out = BTreeSet::new();
    for (i, line) in text.lines().enumerate() {
        if let Some((_, codes)) = line.split_once("//~") {
            for code in codes.split_whitespace() {
                out.insert((i + 1, code.to_string()));
            }
        }
    }
    out
}

fn line_of(text: &str, byte: usize) -> usize {
    let byte = byte.min(text.len());
    text.as_bytes()[..byte]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Marker problems: codes marked but not reported, diagnostics reported but not marked.
fn check_markers(sources: &SourceMap, diagnostics: &[Diagnostic], root: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    // (file name, line, code) for every marker in every loaded file of tests/ui.
    let mut expected = BTreeSet::new();
    for file in &sources.files {
        if relative(&file.path, root).is_some() || file.name.ends_with(".descent") {
            for (line, code) in markers(&file.text) {
                expected.insert((file.name.clone(), line, code));
            }
        }
    }
    let mut found = BTreeSet::new();
    for d in diagnostics {
        let Some(file) = sources.files.get(d.primary.span.file.0 as usize) else {
            problems.push(format!(
                "{} `{}` points into unknown file {}",
                d.code, d.message, d.primary.span.file.0
            ));
            continue;
        };
        let line = line_of(&file.text, d.primary.span.start as usize);
        found.insert((file.name.clone(), line, d.code.to_string()));
    }
    for (file, line, code) in expected.difference(&found) {
        problems.push(format!(
            "{file}:{line}: marked `//~ {code}` but no {code} starts on this line"
        ));
    }
    for (file, line, code) in found.difference(&expected) {
        problems.push(format!(
            "{file}:{line}: {code} reported here but the line has no `//~ {code}` marker"
        ));
    }
    problems
}

/// A line diff (longest common subsequence) of two small texts: `-` expected, `+` actual.
fn diff(expected: &str, actual: &str) -> String {
    let a: Vec<&str> = expected.lines().collect();
    let b: Vec<&str> = actual.lines().collect();
    let mut lcs = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for i in (0..a.len()).rev() {
        for j in (0..b.len()).rev() {
            lcs[i][j] = if a[i] == b[j] {
                lcs[i + 1][j + 1] + 1
            } else {
                lcs[i + 1][j].max(lcs[i][j + 1])
            };
        }
    }
    let (mut i, mut j, mut out) = (0, 0, String::new());
    while i < a.len() || j < b.len() {
        if i < a.len() && j < b.len() && a[i] == b[j] {
            out.push_str(&format!("  {}\n", a[i]));
            i += 1;
            j += 1;
        } else if i < a.len() && (j == b.len() || lcs[i + 1][j] >= lcs[i][j + 1]) {
            out.push_str(&format!("- {}\n", a[i]));
            i += 1;
        } else {
            out.push_str(&format!("+ {}\n", b[j]));
            j += 1;
        }
    }
    out
}

/// Whether the test at `name` (relative to `tests/ui`) is solved rather than only checked.
fn is_solve_mode(name: &str) -> bool {
    name.starts_with("solve/")
}

/// What `descent solve` reports for the first mission of a checked file: the lossless or
/// successive solve's diagnostics, after `convexify auto`'s fallback.
fn solve_diagnostics(result: &compiler::check::CheckResult) -> Vec<Diagnostic> {
    let Some(mission) = result.program.as_ref().and_then(|p| p.missions.first()) else {
        return Vec::new();
    };
    let inputs: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    match compiler::solve_ir(mission, &inputs, &Default::default()) {
        Ok(s) => s.diagnostics,
        Err(e) => e.diagnostics(),
    }
}

/// What `descent emit` reports for the first mission of a checked file.
fn emit_diagnostics(result: &compiler::check::CheckResult) -> Vec<Diagnostic> {
    let Some(mission) = result.program.as_ref().and_then(|p| p.missions.first()) else {
        return Vec::new();
    };
    let options = compiler::emit::EmitOptions::default();
    compiler::emit::emit(mission, &result.sources, &options)
        .err()
        .into_iter()
        .collect()
}

#[test]
fn ui() {
    let root = ui_dir();
    let root = root.canonicalize().unwrap_or(root);
    let bless = std::env::var_os("DESCENT_BLESS").is_some_and(|v| v != "0");
    let mut inputs = Vec::new();
    files_with_extension(&root, "descent", &mut inputs);
    inputs.sort();
    let mut failures = Vec::new();
    let mut checked = 0;
    let mut known_bugs = 0;
    for input in inputs.iter().filter(|p| !is_helper(p)) {
        checked += 1;
        let name = relative(input, &root).unwrap_or_else(|| input.display().to_string());
        let mut result = compiler::check::check(input, &DiskLoader);
        if is_solve_mode(&name) {
            let solved = solve_diagnostics(&result);
            result.diagnostics.extend(solved);
        } else {
            compiler::check::analyze(&mut result);
        }
        if name.starts_with("emit/") {
            let emitted = emit_diagnostics(&result);
            result.diagnostics.extend(emitted);
        }
        let sources = relativize(&result.sources, &root);
        // Messages may quote absolute paths (`looked for /…/imports/x.descent`): make them
        // relative too, so snapshots are the same on every machine.
        let rendered = render::human(&sources, &result.diagnostics, Color::Never).replace(
            &format!("{}{}", root.display(), std::path::MAIN_SEPARATOR),
            "",
        );
        let snapshot = input.with_extension("stderr");
        if bless {
            if let Err(e) = std::fs::write(&snapshot, &rendered) {
                failures.push(format!("{name}: cannot write {}: {e}", snapshot.display()));
            }
        } else {
            match std::fs::read_to_string(&snapshot) {
                Ok(expected) if expected == rendered => {}
                Ok(expected) => failures.push(format!(
                    "{name}: output differs from {} (- expected, + actual):\n{}",
                    relative(&snapshot, &root).unwrap_or_default(),
                    diff(&expected, &rendered)
                )),
                Err(_) => failures.push(format!(
                    "{name}: no snapshot {}; run with DESCENT_BLESS=1. Actual output:\n{rendered}",
                    relative(&snapshot, &root).unwrap_or_default()
                )),
            }
        }
        let problems = check_markers(&sources, &result.diagnostics, &root);
        let known_bug = std::fs::read_to_string(input)
            .unwrap_or_default()
            .lines()
            .any(|l| l.starts_with("// known-bug:"));
        if known_bug {
            known_bugs += 1;
            if problems.is_empty() {
                failures.push(format!(
                    "{name}: marked `// known-bug:` but the markers now match: remove that line"
                ));
            }
        } else {
            for problem in problems {
                failures.push(format!("{name}: {problem}"));
            }
        }
    }
    // A snapshot without its input is stale.
    let mut snapshots = Vec::new();
    files_with_extension(&root, "stderr", &mut snapshots);
    for s in snapshots {
        if !s.with_extension("descent").exists() {
            failures.push(format!(
                "stale snapshot {} (no .descent beside it)",
                relative(&s, &root).unwrap_or_default()
            ));
        }
    }
    assert!(
        checked >= 40,
        "only {checked} UI tests found in {}",
        root.display()
    );
    if known_bugs > 0 {
        eprintln!("ui: {known_bugs} test(s) marked `// known-bug:`");
    }
    assert!(
        failures.is_empty(),
        "{} of {checked} UI tests failed:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
fn markers_parse_several_codes_per_line() {
    let text = "a\nb //~ E0301 E0202\nc //~W0101\n";
    let got: Vec<(usize, String)> = markers(text).into_iter().collect();
    assert_eq!(
        got,
        vec![
            (2, "E0202".to_string()),
            (2, "E0301".to_string()),
            (3, "W0101".to_string())
        ]
    );
}

#[test]
fn diff_marks_removed_and_added_lines() {
    assert_eq!(diff("a\nb\nc\n", "a\nx\nc\n"), "  a\n- b\n+ x\n  c\n");
    assert_eq!(diff("", "new\n"), "+ new\n");
}

/// The complete missions shown in docs/language.md check without diagnostics (the analysis
/// `solve` makes before solving included).
#[test]
fn complete_examples_of_the_manual_check_clean() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/language.md");
    let text = std::fs::read_to_string(&path).expect("docs/language.md");
    let mut blocks = Vec::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        match (&mut current, line.trim_start().starts_with("```")) {
            // Plain fences and `descent …` ones (the markers of compiler/tests/doc_examples.rs).
            (None, true) if line.trim() == "```" || line.trim().starts_with("```descent") => {
                current = Some(String::new())
            }
            (None, true) => current = Some("<other language>".into()),
            (Some(block), true) => {
                if !block.starts_with("<other language>") {
                    blocks.push(std::mem::take(block));
                }
                current = None;
            }
            (Some(block), false) => {
                block.push_str(line);
                block.push('\n');
            }
            (None, false) => {}
        }
    }
    let complete: Vec<&String> = blocks
        .iter()
        .filter(|b| b.trim_start().starts_with("mission ") && b.contains("horizon"))
        .collect();
    assert!(!complete.is_empty(), "no complete mission in the manual");
    let mut failures = Vec::new();
    for (i, block) in complete.iter().enumerate() {
        let mut result = compiler::check::check_source("language.md", block);
        compiler::check::analyze(&mut result);
        if !result.diagnostics.is_empty() {
            failures.push(format!(
                "example {i}:\n{block}\n{}",
                render::human(&result.sources, &result.diagnostics, Color::Never)
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every code the checker and the parser can report has at least one UI test marking it
/// (E0214 and E0218 come from `--set` and `--mission` and are tested through the CLI; E04xx,
/// E0504–E0506, E06xx and W06xx: `every_solve_time_code_has_a_ui_test`).
#[test]
fn every_check_time_code_has_a_ui_test() {
    let mut inputs = Vec::new();
    files_with_extension(&ui_dir(), "descent", &mut inputs);
    let mut marked = BTreeSet::new();
    for input in &inputs {
        let text = std::fs::read_to_string(input).unwrap_or_default();
        marked.extend(markers(&text).into_iter().map(|(_, code)| code));
    }
    let missing: Vec<&str> = compiler::codes::all()
        .map(|doc| doc.code)
        .filter(|code| {
            let check_time = ["E01", "E02", "E03", "W01", "W02"]
                .iter()
                .any(|family| code.starts_with(family))
                || matches!(*code, "E0501" | "E0502" | "E0503" | "E0507");
            // E0214, E0218, E0222: command-line errors; W0202 and E0219: no longer reported
            // (closed-loop items and tables are checked).
            check_time
                && !matches!(*code, "E0214" | "E0218" | "E0222" | "W0202" | "E0219")
                && !marked.contains(*code)
        })
        .collect();
    assert!(missing.is_empty(), "codes without a UI test: {missing:?}");
}

/// `descent check` reports what `descent solve` rejects before solving: for every UI test
/// whose mission the analysis rejects, `solve` stops with an input error of the same codes
/// (without solving), and for every solve-mode test the analysis passes, `solve` reports no
/// E04xx/E05xx.
#[test]
fn check_reports_what_solve_rejects_before_solving() {
    let root = ui_dir();
    let mut inputs = Vec::new();
    files_with_extension(&root, "descent", &mut inputs);
    inputs.sort();
    let codes = |ds: &[Diagnostic]| -> BTreeSet<&'static str> {
        ds.iter().filter(|d| d.is_error()).map(|d| d.code).collect()
    };
    let (mut compared, mut failures) = (0, Vec::new());
    for input in inputs.iter().filter(|p| !is_helper(p)) {
        let name = relative(input, &root).unwrap_or_default();
        let result = compiler::check::check(input, &DiskLoader);
        let Some(program) = result.program.clone() else {
            continue;
        };
        for mission in &program.missions {
            let defaults: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
            let analysis = compiler::check::analyze_mission(mission, &defaults);
            let found = codes(&analysis.diagnostics);
            if found.is_empty() && !is_solve_mode(&name) {
                continue; // a clean mission outside the solve mode is not solved here
            }
            compared += 1;
            match compiler::solve_ir(mission, &defaults, &Default::default()) {
                Err(compiler::SolveError::Input(d)) if codes(&d) == found => {}
                Err(compiler::SolveError::Input(d)) => failures.push(format!(
                    "{name} `{}`: check found {found:?}, solve stopped with {:?}",
                    mission.name,
                    codes(&d)
                )),
                _ if !found.is_empty() => failures.push(format!(
                    "{name} `{}`: check found {found:?}, solve went on to solve",
                    mission.name
                )),
                Ok(_) | Err(_) => {}
            }
        }
    }
    assert!(compared >= 5, "only {compared} missions compared");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every convexity, structure and problem-level code (E04xx–E06xx, W06xx) has a UI test
/// marking it: in check mode for what `descent check` reports, under `tests/ui/solve/` for
/// what only a solve finds. W0601, E0602 and E0604 are not reported (codes.rs says what is
/// instead).
#[test]
fn every_solve_time_code_has_a_ui_test() {
    let mut inputs = Vec::new();
    files_with_extension(&ui_dir(), "descent", &mut inputs);
    let mut marked = BTreeSet::new();
    for input in &inputs {
        let text = std::fs::read_to_string(input).unwrap_or_default();
        marked.extend(markers(&text).into_iter().map(|(_, code)| code));
    }
    let missing: Vec<&str> = compiler::codes::all()
        .map(|doc| doc.code)
        .filter(|code| {
            ["E04", "E05", "E06", "W06"]
                .iter()
                .any(|family| code.starts_with(family))
                && !matches!(*code, "W0601" | "E0602" | "E0604")
                && !marked.contains(*code)
        })
        .collect();
    assert!(missing.is_empty(), "codes without a UI test: {missing:?}");
}
