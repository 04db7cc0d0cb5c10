//! The `descent` subcommands, one module each. Every command returns its exit code; only this
//! layer touches the terminal and the disk (the compiler does no I/O).

mod campaign;
mod check;
mod emit;
mod explain;
mod fmt;
mod lsp;
mod prelude;
mod simulate;
mod solve;
mod sweep;

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand, ValueEnum};
use codespan_reporting::term::termcolor::{ColorChoice, StandardStream};
use compiler::check::CheckResult;
use compiler::render;
use compiler::{DiskLoader, SourceMap};
use dsl::Diagnostic;

/// Success.
pub const EXIT_OK: u8 = 0;
/// Input error: diagnostics with errors, an unreadable file, a bad command line.
pub const EXIT_INPUT: u8 = 1;
/// The problem is infeasible.
pub const EXIT_INFEASIBLE: u8 = 2;
/// Solver failure (or a stage not available in this build).
pub const EXIT_SOLVER: u8 = 3;

/// Powered-descent guidance: check, solve and emit `.descent` mission files.
#[derive(Debug, Parser)]
#[command(name = "descent", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check files for syntax, name, type and unit errors (exit 0 clean, 1 errors).
    Check(check::Args),
    /// Solve a mission and print a summary (exit 0 solved, 1 input error, 2 infeasible, 3 solver failure).
    Solve(solve::Args),
    /// Emit a standalone Rust solver crate for a mission.
    Emit(emit::Args),
    /// Rewrite files in the canonical format (`--check`: only list the unformatted ones).
    Fmt(fmt::Args),
    /// Print the long description of a diagnostic code, with an example.
    Explain(explain::Args),
    /// Print the built-in prelude (models `point_mass`, `rigid_body`; `glide_slope`, …).
    Prelude,
    /// Run the language server on stdin/stdout.
    Lsp,
    /// Fly a `simulation`: solve its mission's guidance and track it against the truth model
    /// (exit 0 flown, 1 input error, 2 infeasible guidance, 3 solver or simulation failure).
    Simulate(simulate::Args),
    /// Run a Monte Carlo `campaign` (or one shard of it) into a directory: per-run records,
    /// summary.json, timing.json and plots.
    Campaign(campaign::Args),
    /// Merge the shard directories of one campaign into one (the same summary.json as an
    /// unsharded run).
    Merge(campaign::MergeArgs),
    /// Run a `sweep`: one parameter at a time from the nominal; a table (or JSON) of every case.
    Sweep(sweep::Args),
}

pub fn run(cli: Cli) -> u8 {
    match cli.command {
        Command::Check(args) => check::run(args),
        Command::Solve(args) => solve::run(args),
        Command::Emit(args) => emit::run(args),
        Command::Fmt(args) => fmt::run(args),
        Command::Explain(args) => explain::run(args),
        Command::Prelude => prelude::run(),
        Command::Lsp => lsp::run(),
        Command::Simulate(args) => simulate::run(args),
        Command::Campaign(args) => campaign::run(args),
        Command::Merge(args) => campaign::merge(args),
        Command::Sweep(args) => sweep::run(args),
    }
}

/// How diagnostics are printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Format {
    /// For people: source excerpts with the spans underlined, on stderr.
    #[default]
    Human,
    /// For tools: one JSON array of diagnostics on stdout.
    Json,
}

/// Prints diagnostics for people on stderr: coloured when stderr is a terminal (and `NO_COLOR`
/// is unset). A closed or full stderr loses them silently: there is nowhere left to complain.
pub fn print_diagnostics(sources: &SourceMap, diagnostics: &[Diagnostic]) {
    if diagnostics.is_empty() {
        return;
    }
    let color = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let mut out = StandardStream::stderr(if color {
        ColorChoice::Auto
    } else {
        ColorChoice::Never
    });
    render::emit(&mut out, sources, diagnostics);
    let _ = out.flush();
}

/// Prints an error that has no place in a source file (`error: …` on stderr); control
/// characters (of a file name, say) are shown as escapes.
pub fn print_error(message: impl std::fmt::Display) {
    let text = message.to_string();
    let _ = writeln!(std::io::stderr(), "error: {}", render::visible(&text));
}

/// Why writing a command's result to stdout stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unwritten {
    /// The reader went away (`descent solve … | head -1`): stop quietly, exit as planned.
    Closed,
    /// Any other write error (`> /dev/full`): said on stderr; exit 1.
    Failed,
}

impl Unwritten {
    /// The exit code of a command that meant to exit `planned`.
    pub fn exit_code(self, planned: u8) -> u8 {
        match self {
            Unwritten::Closed => planned,
            Unwritten::Failed => EXIT_INPUT,
        }
    }
}

/// Writes a command's result to stdout and flushes it: never panics, unlike `print!`.
pub fn write_stdout(text: &str) -> Result<(), Unwritten> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Unwritten::Closed),
        Err(e) => {
            print_error(format!("cannot write the output: {e}"));
            Err(Unwritten::Failed)
        }
    }
}

/// The one JSON object `--json` prints when there is no solve report: `status` and every
/// diagnostic (`"status": "input_error"`, exit 1).
pub fn error_json(
    sources: &SourceMap,
    diagnostics: &[Diagnostic],
    mission: Option<&str>,
) -> String {
    #[derive(serde::Serialize)]
    struct InputError<'a> {
        #[serde(skip_serializing_if = "Option::is_none")]
        mission: Option<&'a str>,
        status: &'static str,
        diagnostics: Vec<render::JsonDiagnostic>,
    }
    let object = InputError {
        mission,
        status: "input_error",
        diagnostics: render::json_diagnostics(sources, diagnostics),
    };
    let mut text = serde_json::to_string(&object)
        .unwrap_or_else(|_| r#"{"status":"input_error","diagnostics":[]}"#.to_string());
    text.push('\n');
    text
}

/// Reports an input error: the diagnostics on stderr, and with `--json` the
/// [`error_json`] object on stdout. Returns exit 1.
pub fn input_error(
    sources: &SourceMap,
    diagnostics: &[Diagnostic],
    json: bool,
    mission: Option<&str>,
) -> u8 {
    print_diagnostics(sources, diagnostics);
    if json {
        if let Err(e) = write_stdout(&error_json(sources, diagnostics, mission)) {
            return e.exit_code(EXIT_INPUT);
        }
    }
    EXIT_INPUT
}

/// Checks one root file from disk. A file that cannot be read (missing, a directory, a
/// FIFO, too large, not UTF-8) is an E0204 diagnostic like any other.
pub fn check_file(path: &Path) -> CheckResult {
    compiler::check::check(path, &DiskLoader)
}

/// Checks `path` and prints its diagnostics; the result only if there were no errors (else
/// the exit code, after the [`error_json`] object with `--json`).
pub fn check_or_report(path: &Path, json: bool) -> Result<CheckResult, u8> {
    let result = check_file(path);
    if result.diagnostics.iter().any(Diagnostic::is_error) || result.program.is_none() {
        return Err(input_error(
            &result.sources,
            &result.diagnostics,
            json,
            None,
        ));
    }
    print_diagnostics(&result.sources, &result.diagnostics);
    Ok(result)
}

/// Picks the mission to solve or emit: the one named by `--mission`, or the only one. E0218
/// otherwise: on the `--mission` text for an unknown name (its text is added to `sources`),
/// on every mission of the file when several are there and none is named.
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
pub fn select_mission(
    program: &compiler::ir::Program,
    wanted: Option<&str>,
    file: &Path,
    sources: &mut SourceMap,
) -> Result<usize, Diagnostic> {
    let names: Vec<&str> = program.missions.iter().map(|m| m.name.as_str()).collect();
    let root = dsl::FileId(1);
    let help = format!(
        "choose one with `--mission NAME` ({})",
        list_or_none(&names)
    );
    match wanted {
        Some(name) => names.iter().position(|n| *n == name).ok_or_else(|| {
            let fid = sources.add("--mission", PathBuf::new(), name.to_string());
            let mut d = Diagnostic::error(
                "E0218",
                format!("`{}` has no mission `{name}`", file.display()),
                dsl::Span::new(fid, 0, name.len()),
            )
            .with_label("no mission of this name")
            .with_note(format!("missions: {}", list_or_none(&names)));
            if let Some(s) = compiler::check::suggest(name, names.iter().copied()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            d
        }),
        None => match names.len() {
            1 => Ok(0),
            0 => Err(Diagnostic::error(
                "E0218",
                format!("`{}` holds no mission", file.display()),
                dsl::Span::new(root, 0, 0),
            )
            .with_label("no `mission NAME { … }` in this file")
            .with_help("`descent solve` and `descent emit` need a file with a mission")),
            _ => {
                let mut missions = program.missions.iter().map(|m| name_span(sources, m));
                let first = missions.next().unwrap_or_default();
                let mut d = Diagnostic::error(
                    "E0218",
                    format!(
                        "`{}` holds {} missions: say which one",
                        file.display(),
                        names.len()
                    ),
                    first,
                )
                .with_label("a mission");
                for span in missions {
                    d = d.with_secondary(span, "another mission");
                }
                Err(d.with_help(help))
            }
        },
    }
}

/// The span of `mission NAME`'s name, found in the source after the keyword (the IR keeps
/// the whole item's span); the item's span if the text is not as expected.
fn name_span(sources: &SourceMap, m: &compiler::ir::Mission) -> dsl::Span {
    let find = || {
        let text = sources
            .files
            .get(m.span.file.0 as usize)?
            .text
            .get(m.span.range())?;
        let key = text.find("mission")?;
        let after = &text[key + "mission".len()..];
        let skip = after.len() - after.trim_start().len();
        after.trim_start().starts_with(m.name.as_str()).then(|| {
            let start = m.span.start as usize + key + "mission".len() + skip;
            dsl::Span::new(m.span.file, start, start + m.name.len())
        })
    };
    find().unwrap_or(m.span)
}

fn list_or_none(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

/// The files named on the command line, in order, each once.
pub fn unique_paths(files: &[PathBuf]) -> Vec<&PathBuf> {
    let mut out: Vec<&PathBuf> = Vec::new();
    for f in files {
        if !out.contains(&f) {
            out.push(f);
        }
    }
    out
}
