//! The robustness harness shared by the no-panic test (`tests/tests/no_panic.rs`), the
//! long campaign (`src/bin/fuzz_campaign.rs`) and the cargo-fuzz targets (`fuzz/`):
//! mutators over the shipped `.descent` files and one entry point, [`run`], that takes a
//! file's text through everything the CLI does with it, bounded so that one input costs
//! milliseconds: parse, format and re-parse, check with its imports resolved against the
//! corpus, render the diagnostics (terminal and JSON), and for every mission that checks,
//! lower it and solve it on a coarse grid with few iterations, then build its report,
//! summary and trajectory.
//!
//! docs/robustness.md says how the campaign is run and what it found.

use std::path::{Path, PathBuf};

use compiler::check::CheckResult;
use compiler::ir::{Convexify, Grid, Mission, TimeOfFlight};
use compiler::render::{self, Color};
use compiler::{FileLoader, MemoryLoader};

/// A tiny deterministic generator (xorshift64*): reproducible runs, no dependency.
#[derive(Debug, Clone)]
pub struct Rng(pub u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        // xorshift never leaves 0.
        Rng(seed | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

// ---------------------------------------------------------------------------------------------
// Mutators

/// Bytes that matter to the grammar: delimiters, operators, unit characters, digits, quotes.
const INTERESTING: &[u8] = b"()[]{}.,;=<>+-*/^%\"'\n \t0123456789eEmsNkgdx_";

/// One to four byte-level edits: delete, insert a grammar byte or any byte, duplicate a
/// short slice elsewhere, or drop a run.
pub fn mutate_bytes(src: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut out = src.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(out.len() + 1);
        match rng.below(5) {
            0 if !out.is_empty() && at < out.len() => {
                out.remove(at);
            }
            1 => out.insert(at, INTERESTING[rng.below(INTERESTING.len())]),
            2 => out.insert(at, rng.next_u64() as u8),
            3 if !out.is_empty() => {
                // Duplicate a short slice somewhere else (repeats blocks, operators, units).
                let start = rng.below(out.len());
                let end = (start + 1 + rng.below(16)).min(out.len());
                let piece = out[start..end].to_vec();
                let at = at.min(out.len());
                out.splice(at..at, piece);
            }
            _ if !out.is_empty() && at < out.len() => {
                let len = (1 + rng.below(24)).min(out.len() - at);
                out.drain(at..at + len);
            }
            _ => {}
        }
    }
    out
}

/// What a number literal may be replaced by: the edges of `f64` and of the integers, signed
/// zeros, negatives, and values that overflow to infinity when read.
pub const EXTREME_NUMBERS: &[&str] = &[
    "0",
    "-0",
    "0.0",
    "1e-300",
    "1e300",
    "1e309",
    "-1e300",
    "5e-324",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775808",
    "4294967296",
    "99999999999999999999999999999999",
    "65536",
    "100001",
    "-1",
    "-2",
    "-65",
    "1e-5",
    "0.5",
    "127",
    "128",
    "255",
];

/// The byte ranges of the number literals of `text` (digits with an optional fraction and
/// exponent; not digits inside names such as `vec3` or `c12`).
pub fn number_literals(text: &str) -> Vec<std::ops::Range<usize>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if !starts {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
            i += 1;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
        }
        if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
            let mut j = i + 1;
            if j < b.len() && (b[j] == b'-' || b[j] == b'+') {
                j += 1;
            }
            if j < b.len() && b[j].is_ascii_digit() {
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                i = j;
            }
        }
        out.push(start..i);
    }
    out
}

/// Replaces one to three number literals by [`EXTREME_NUMBERS`] or by their negation: the
/// structure of the file stays valid, so the input reaches lowering and the solver.
pub fn mutate_numbers(text: &str, rng: &mut Rng) -> String {
    let literals = number_literals(text);
    if literals.is_empty() {
        return text.to_string();
    }
    let mut picks: Vec<(std::ops::Range<usize>, String)> = Vec::new();
    for _ in 0..1 + rng.below(3) {
        let r = literals[rng.below(literals.len())].clone();
        if picks.iter().any(|(p, _)| p.start == r.start) {
            continue;
        }
        let new = if rng.below(4) == 0 {
            format!("-{}", &text[r.clone()])
        } else {
            EXTREME_NUMBERS[rng.below(EXTREME_NUMBERS.len())].to_string()
        };
        picks.push((r, new));
    }
    picks.sort_by_key(|(r, _)| std::cmp::Reverse(r.start));
    let mut out = text.to_string();
    for (r, new) in picks {
        out.replace_range(r, &new);
    }
    out
}

/// One to three stacked mutations of `src`, all of one kind: numeric substitution half the
/// time (the file's structure stays valid, so most of these pass the checker and reach
/// lowering and the solver), else byte-level edits.
pub fn mutate(src: &[u8], rng: &mut Rng) -> Vec<u8> {
    let numeric = rng.below(2) == 0;
    let mut out = src.to_vec();
    for _ in 0..1 + rng.below(3) {
        out = match (numeric, std::str::from_utf8(&out)) {
            (true, Ok(text)) => mutate_numbers(text, rng).into_bytes(),
            _ => mutate_bytes(&out, rng),
        };
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The corpus

/// The seed files (every `.descent` under `tests/ui` and `missions`), by absolute path, and
/// a loader that serves them for imports.
pub struct Corpus {
    pub files: Vec<(PathBuf, String)>,
    /// Indices of the files that check without errors as they are: half the picks, so that
    /// mutants reach lowering and the solver (most UI tests are errors on purpose).
    pub clean: Vec<usize>,
}

impl Corpus {
    /// Reads the corpus of the workspace at `root`.
    pub fn load(root: &Path) -> std::io::Result<Corpus> {
        let mut paths = Vec::new();
        descent_files(&root.join("tests/ui"), &mut paths);
        descent_files(&root.join("missions"), &mut paths);
        paths.sort();
        let mut files = Vec::new();
        for p in paths {
            // One seed is not UTF-8 on purpose (tests/ui/imports/not_utf8.descent); loaders
            // here hold text, so it is read as the checker would show it.
            let text = String::from_utf8_lossy(&std::fs::read(&p)?).into_owned();
            files.push((compiler::check::normalize(&p), text));
        }
        let mut corpus = Corpus {
            files,
            clean: Vec::new(),
        };
        corpus.clean = (0..corpus.files.len())
            .filter(|&i| {
                let (path, text) = &corpus.files[i];
                let loader = corpus.loader_with(path, text);
                let r = compiler::check::check(path, &loader);
                r.program.is_some_and(|p| !p.missions.is_empty())
            })
            .collect();
        Ok(corpus)
    }

    /// A seed file: one that checks (with a mission) half the time, else any.
    pub fn pick(&self, rng: &mut Rng) -> &(PathBuf, String) {
        if !self.clean.is_empty() && rng.below(2) == 0 {
            &self.files[self.clean[rng.below(self.clean.len())]]
        } else {
            &self.files[rng.below(self.files.len())]
        }
    }

    /// The workspace this crate is in.
    pub fn workspace() -> std::io::Result<Corpus> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        Corpus::load(&compiler::check::normalize(&root))
    }

    /// A loader over the corpus with `path` replaced by `text`.
    pub fn loader_with(&self, path: &Path, text: &str) -> MemoryLoader {
        let mut loader = MemoryLoader::default().with(path, text);
        for (p, t) in &self.files {
            if p != path {
                loader = loader.with(p.clone(), t.clone());
            }
        }
        loader
    }
}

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

// ---------------------------------------------------------------------------------------------
// The pipeline

/// How far one input got.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Reached {
    /// The text parsed.
    pub parsed: bool,
    /// The file checked without errors.
    pub checked: bool,
    /// Missions lowered and solved (whatever the status).
    pub solved: usize,
}

/// Nodes of the coarse grid every mission is solved on.
const FUZZ_NODES: usize = 8;
/// SCvx iterations per stage.
const FUZZ_ITERATIONS: usize = 4;

/// How far [`run_stages`] goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stages {
    /// Parse, format, check, render.
    Check,
    /// And lower and solve every mission that checks.
    All,
}

/// Takes `bytes` (the text of the file at `path`) through everything the CLI does with a
/// file, against `loader` for its imports. Returns how far it got; a bug shows as a panic
/// (or an abort, or a hang), which is for the caller to catch.
pub fn run(path: &Path, bytes: &[u8], loader: &dyn FileLoader) -> Reached {
    run_stages(path, bytes, loader, Stages::All)
}

/// [`run`], stopping after the check when `stages` says so.
pub fn run_stages(path: &Path, bytes: &[u8], loader: &dyn FileLoader, stages: Stages) -> Reached {
    let mut reached = Reached::default();
    let text = String::from_utf8_lossy(bytes);
    let _ = dsl::parse_expr(dsl::FileId(1), &text);
    if let Ok(ast) = dsl::parse(dsl::FileId(1), &text) {
        reached.parsed = true;
        let formatted = dsl::format(&ast, &text);
        // The formatter's invariant: its output parses.
        if dsl::parse(dsl::FileId(1), &formatted).is_err() {
            panic!("`format` produced text that does not parse:\n{formatted}");
        }
    }
    let result: CheckResult = compiler::check::check(path, loader);
    let _ = render::human(&result.sources, &result.diagnostics, Color::Never);
    let _ = render::json(&result.sources, &result.diagnostics);
    let Some(program) = &result.program else {
        return reached;
    };
    reached.checked = true;
    if stages == Stages::Check {
        return reached;
    }
    for mission in &program.missions {
        let mission = bounded(mission);
        let inputs: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
        let method = compiler::successive::choose_method(&mission);
        if method.method == runtime::Method::Successive {
            let opts = compiler::successive::Options {
                iterations: Some(FUZZ_ITERATIONS),
                check_substeps: 4,
                ..Default::default()
            };
            match compiler::successive::solve(&mission, &inputs, &opts) {
                Ok(solved) => {
                    let _ = solved.report().to_json_string();
                    let _ = solved.summary();
                    let _ = solved.successive().unwrap().iteration_table();
                    let _ = solved.trajectory().write_csv(std::io::sink());
                }
                Err(diagnostics) => {
                    let _ = render::human(&result.sources, &diagnostics, Color::Never);
                }
            }
        } else {
            match compiler::lossless::solve(&mission, &inputs, &Default::default()) {
                Ok(solved) => {
                    let _ = solved.report().to_json_string();
                    let _ = solved.summary();
                    let _ = solved.trajectory().write_csv(std::io::sink());
                    let _ = solved.plot_data();
                }
                Err(failure) => {
                    let _ = render::human(&result.sources, &failure.diagnostics(), Color::Never);
                    let _ = failure.report().map(|r| r.to_json_string());
                }
            }
        }
        reached.solved += 1;
    }
    reached
}

/// `mission` on a grid of at most [`FUZZ_NODES`] nodes, with few solver iterations and a
/// one-second Clarabel limit, so that a solve costs milliseconds. A `step` grid stays a
/// `step` grid when it is already coarse (its tf search takes the integer path).
fn bounded(mission: &Mission) -> Mission {
    let mut m = mission.clone();
    let tf_max = match m.horizon.time {
        TimeOfFlight::Fixed(tf) => tf,
        TimeOfFlight::Search { hi, .. } => hi,
        TimeOfFlight::Free { guess, .. } => guess,
    };
    m.horizon.grid = match m.horizon.grid {
        Grid::Nodes(n) => Grid::Nodes(n.min(FUZZ_NODES)),
        Grid::Step(step) if tf_max / step <= 2.0 * FUZZ_NODES as f64 => Grid::Step(step),
        Grid::Step(_) => Grid::Nodes(FUZZ_NODES),
    };
    // A search stays a search (its bracket handling is code to exercise) over a bracket
    // narrow enough for a few evaluations instead of fifteen.
    if let TimeOfFlight::Search { lo, hi } = &mut m.horizon.time {
        if lo.is_finite() && *lo > 0.0 {
            *hi = hi.min(*lo * 1.05 + 1.0);
        }
    }
    if let Convexify::Successive(s) = &mut m.convexify {
        s.iterations = s.iterations.min(FUZZ_ITERATIONS);
    }
    let entries = &mut m.solver.entries;
    entries.retain(|(k, _)| k != "max_iter" && k != "time_limit" && k != "verbose");
    entries.push(("max_iter".into(), 40.0));
    entries.push(("time_limit".into(), 1.0));
    m
}

/// Runs `f` on a thread with the CLI main thread's 8 MiB stack (test threads have 2 MiB).
pub fn on_main_sized_stack<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> std::thread::Result<T> {
    std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(f)
        .map_err(|e| Box::new(e.to_string()) as Box<dyn std::any::Any + Send>)?
        .join()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_literals_are_found_but_not_digits_in_names() {
        let text = "const c12 = 1.5e-3 m + 2 vec3 [0, 10]\nx = 3E+2";
        let found: Vec<&str> = number_literals(text)
            .into_iter()
            .map(|r| &text[r])
            .collect();
        assert_eq!(found, ["1.5e-3", "2", "0", "10", "3E+2"]);
    }

    #[test]
    fn numeric_substitution_keeps_the_rest_of_the_text() {
        let mut rng = Rng::new(7);
        for _ in 0..200 {
            let out = mutate_numbers("a = 12 m  b = 3 s", &mut rng);
            assert!(out.starts_with("a = ") && out.contains(" m  b = "), "{out}");
            assert!(out.ends_with(" s"), "{out}");
        }
    }
}
