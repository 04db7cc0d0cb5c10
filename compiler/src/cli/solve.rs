//! `descent solve FILE [--mission NAME] [--set NAME=VALUE]… [--json] [--trajectory PATH]
//! [--plot PATH]`: check, apply the `--set` overrides (E0214 for a name that is no input or a
//! text that is not NAME=VALUE), solve with the library's [`compiler::solve_ir`] (the method
//! the mission asks for), print the summary (or the `--json` report) and write the files. Exit 0 optimal, 1 input error, 2
//! infeasible (E0601), 3 anything else (E0603 solver failure, E0605 no solution and no proof of
//! infeasibility, E0606 a lossless solution that violates the mission's constraints:
//! `inaccurate`). Under `convexify auto` the last three fall back to successive convexification
//! (W0603).
//!
//! With `--json`, stdout holds exactly one JSON object on every path: the solve report with
//! the diagnostics added, or `{"status": "input_error", "diagnostics": […]}`.

use std::path::PathBuf;

use compiler::render;
use compiler::SourceMap;
use dsl::{Diagnostic, Span};

use super::{
    check_or_report, input_error, print_diagnostics, print_error, select_mission, write_stdout,
    EXIT_INPUT, EXIT_OK, EXIT_SOLVER,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mission file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Which mission of the file (may be left out when the file holds one).
    #[arg(long, value_name = "NAME")]
    pub mission: Option<String>,
    /// Override an `input` of the mission: `--set r0=[1500,500,2000]m`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Print exactly one JSON object with the result on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write the trajectory, one row per node (`.csv` or `.json`).
    #[arg(long, value_name = "PATH")]
    pub trajectory: Option<PathBuf>,
    /// Write plots of the trajectory (`.svg`).
    #[arg(long, value_name = "PATH")]
    pub plot: Option<PathBuf>,
    /// Under successive convexification, print the per-iteration table on stderr (iteration,
    /// cost, ‖ν‖₁, ‖Δx‖, σ, merit, trust scale, discretize/lower/solve ms).
    #[arg(long)]
    pub verbose: bool,
}

/// `NAME=VALUE` → `(NAME, VALUE)`; the value is checked against the input later.
fn parse_set(text: &str) -> Option<(String, String)> {
    match text.split_once('=') {
        Some((name, value)) if !name.trim().is_empty() && !value.trim().is_empty() => {
            Some((name.trim().to_string(), value.trim().to_string()))
        }
        _ => None,
    }
}

/// Every `--set`, or E0214 on each one that is not `NAME=VALUE` (its text added to `sources`).
fn parse_sets(
    sets: &[String],
    sources: &mut SourceMap,
) -> Result<Vec<(String, String)>, Vec<Diagnostic>> {
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for text in sets {
        match parse_set(text) {
            Some(pair) => out.push(pair),
            None => {
                let fid = sources.add("--set", PathBuf::new(), text.clone());
                errors.push(
                    Diagnostic::error(
                        "E0214",
                        format!("`--set {text}` is not NAME=VALUE"),
                        Span::new(fid, 0, text.len()),
                    )
                    .with_label("expected NAME=VALUE")
                    .with_help("e.g. `--set r0=[1500,500,2000]m`"),
                );
            }
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

pub fn run(args: Args) -> u8 {
    let started = std::time::Instant::now();
    let mut result = match check_or_report(&args.file, args.json) {
        Ok(r) => r,
        Err(code) => return code,
    };
    // The report's compile time is text → program: the check's share is added to the
    // lowering's below.
    let check_ms = started.elapsed().as_secs_f64() * 1e3;
    // Warnings of the check go into the JSON object too.
    let mut diagnostics = std::mem::take(&mut result.diagnostics);
    let sources = &mut result.sources;
    let Some(program) = result.program.as_mut() else {
        return input_error(sources, &diagnostics, args.json, None);
    };
    let index = match select_mission(program, args.mission.as_deref(), &args.file, sources) {
        Ok(i) => i,
        Err(d) => {
            diagnostics.push(d);
            return input_error(sources, &diagnostics, args.json, None);
        }
    };
    let name = program.missions[index].name.clone();
    let overridden = parse_sets(&args.sets, sources)
        .and_then(|sets| compiler::check::apply_overrides(program, index, &sets, sources));
    if let Err(errors) = overridden {
        // The check's warnings were printed already.
        print_diagnostics(sources, &errors);
        diagnostics.extend(errors);
        return finish_json(args.json, sources, &diagnostics, &name);
    }
    let mission = &program.missions[index];
    let inputs: Vec<compiler::ir::Tensor> =
        mission.inputs.iter().map(|i| i.value.clone()).collect();
    match compiler::solve_ir(mission, &inputs, &compiler::Options::default()) {
        Ok(mut solution) => {
            solution.timing.compile += check_ms;
            solution.timing.total += check_ms;
            print_diagnostics(sources, &solution.diagnostics);
            diagnostics.extend(solution.diagnostics.iter().cloned());
            if args.verbose {
                if let Some(d) = solution.successive() {
                    let _ = std::io::Write::write_all(
                        &mut std::io::stderr(),
                        d.iteration_table().as_bytes(),
                    );
                }
            }
            let files = write_files(&args, &solution);
            let shown = show(
                &args,
                sources,
                &diagnostics,
                &solution.report(),
                &solution.summary(),
            );
            // DESIGN.md: anything but `optimal` (`inaccurate`: E0606, the solver's reduced
            // accuracy; `max_iterations`, `failed`) is exit 3.
            let planned = if solution.is_optimal() {
                EXIT_OK
            } else {
                EXIT_SOLVER
            };
            finish(planned, files, shown)
        }
        Err(error) => {
            let failed = error.diagnostics();
            print_diagnostics(sources, &failed);
            diagnostics.extend(failed);
            let code = exit_code(&error);
            if !args.json {
                return code;
            }
            let text = match error.report() {
                Some(report) => report_json(report, sources, &diagnostics),
                None => super::error_json(sources, &diagnostics, Some(&name)),
            };
            finish(code, Ok(()), write_stdout(&text))
        }
    }
}

/// DESIGN.md's exit codes: 1 input error, 2 proven infeasible, 3 no solution otherwise.
fn exit_code(error: &compiler::SolveError) -> u8 {
    match error {
        compiler::SolveError::Input(_) => EXIT_INPUT,
        compiler::SolveError::Infeasible { .. } => super::EXIT_INFEASIBLE,
        compiler::SolveError::Failed { .. } => EXIT_SOLVER,
    }
}

/// With `--json`, the error object (exit 1 whatever happens to stdout, unless it fails).
fn finish_json(json: bool, sources: &SourceMap, diagnostics: &[Diagnostic], mission: &str) -> u8 {
    if !json {
        return EXIT_INPUT;
    }
    let text = super::error_json(sources, diagnostics, Some(mission));
    finish(EXIT_INPUT, Ok(()), write_stdout(&text))
}

/// The exit code: `planned`, unless a file could not be written or stdout failed (exit 1).
fn finish(planned: u8, files: Result<(), ()>, shown: Result<(), super::Unwritten>) -> u8 {
    match (files, shown) {
        (Err(()), _) => EXIT_INPUT,
        (Ok(()), Err(e)) => e.exit_code(planned),
        (Ok(()), Ok(())) => planned,
    }
}

/// The solve report as `--json` prints it: the report's fields, then `diagnostics` (every
/// diagnostic of the check and the solve).
fn report_json(
    report: &runtime::SolveReport,
    sources: &SourceMap,
    diagnostics: &[Diagnostic],
) -> String {
    #[derive(serde::Serialize)]
    struct WithDiagnostics<'a> {
        #[serde(flatten)]
        report: &'a runtime::SolveReport,
        diagnostics: Vec<render::JsonDiagnostic>,
    }
    let object = WithDiagnostics {
        report,
        diagnostics: render::json_diagnostics(sources, diagnostics),
    };
    match serde_json::to_string(&object) {
        Ok(mut text) => {
            text.push('\n');
            text
        }
        // Cannot happen (non-finite numbers are written as null); still one object.
        Err(_) => super::error_json(sources, diagnostics, Some(&report.mission)),
    }
}

/// Prints the report (one JSON object with `--json`, else the summary).
fn show(
    args: &Args,
    sources: &SourceMap,
    diagnostics: &[Diagnostic],
    report: &runtime::SolveReport,
    summary: &str,
) -> Result<(), super::Unwritten> {
    if args.json {
        write_stdout(&report_json(report, sources, diagnostics))
    } else {
        write_stdout(summary)
    }
}

/// Writes `--trajectory` and `--plot`; a failure is said on stderr.
fn write_files(args: &Args, solution: &compiler::Solution) -> Result<(), ()> {
    let mut ok = true;
    if let Some(path) = &args.trajectory {
        if let Err(e) = solution.trajectory().save(path) {
            print_error(format!("cannot write `{}`: {e}", path.display()));
            ok = false;
        }
    }
    if let Some(path) = &args.plot {
        if let Err(e) = solution.plot(path) {
            print_error(format!("cannot write `{}`: {e}", path.display()));
            ok = false;
        }
    }
    if ok {
        Ok(())
    } else {
        Err(())
    }
}

#[cfg(test)]
mod tests {
    use super::parse_set;

    #[test]
    fn set_splits_at_the_first_equals_sign() {
        assert_eq!(
            parse_set("r0=[1500,500,2000]m"),
            Some(("r0".into(), "[1500,500,2000]m".into()))
        );
        assert_eq!(parse_set(" tf = 80 s"), Some(("tf".into(), "80 s".into())));
        assert!(parse_set("r0").is_none());
        assert!(parse_set("=3 m").is_none());
        assert!(parse_set("r0=").is_none());
    }
}
