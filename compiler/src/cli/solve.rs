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
//!
//! A file of several missions without `--mission` solves each in file order (one summary
//! after another; with `--json` one object `{status, missions: […], diagnostics}`), each with
//! the `--set`s that name its inputs and its own `--trajectory`/`--plot` files
//! (`out.Wind.csv`); the exit code is the worst mission's.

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
    // A file of several missions without `--mission` solves every one, in file order.
    let every_mission = args.mission.is_none() && program.missions.len() > 1;
    let indices = if every_mission {
        (0..program.missions.len()).collect()
    } else {
        match select_mission(program, args.mission.as_deref(), &args.file, sources) {
            Ok(i) => vec![i],
            Err(d) => {
                diagnostics.push(d);
                return input_error(sources, &diagnostics, args.json, None);
            }
        }
    };
    let sets = match parse_sets(&args.sets, sources).and_then(|sets| {
        if every_mission {
            unknown_sets(program, &indices, sets, sources)
        } else {
            Ok(sets)
        }
    }) {
        Ok(sets) => sets,
        Err(errors) => {
            // The check's warnings were printed already.
            print_diagnostics(sources, &errors);
            diagnostics.extend(errors);
            let name = (!every_mission).then(|| program.missions[indices[0]].name.clone());
            return finish_json(args.json, sources, &diagnostics, name.as_deref());
        }
    };
    if !every_mission {
        let outcome = solve_one(
            &args,
            program,
            indices[0],
            &sets,
            sources,
            &diagnostics,
            Run {
                check_ms,
                every_mission,
            },
        );
        return match outcome.json {
            Some(text) => finish(outcome.code, Ok(()), write_stdout(&text)),
            None => outcome.code,
        };
    }
    let mut codes = Vec::new();
    let mut objects = Vec::new();
    for (n, &index) in indices.iter().enumerate() {
        if n > 0 && !args.json {
            codes.push(finish(EXIT_OK, Ok(()), write_stdout("\n")));
        }
        // Each mission takes the `--set`s that name one of its inputs.
        let own: Vec<(String, String)> = sets
            .iter()
            .filter(|(input, _)| {
                program.missions[index]
                    .inputs
                    .iter()
                    .any(|i| &i.name == input)
            })
            .cloned()
            .collect();
        let run = Run {
            check_ms,
            every_mission,
        };
        let outcome = solve_one(&args, program, index, &own, sources, &[], run);
        codes.push(outcome.code);
        objects.extend(outcome.json);
    }
    let code = worst_exit(&codes);
    if !args.json {
        return code;
    }
    let text = every_mission_json(&objects, code, sources, &diagnostics);
    finish(code, Ok(()), write_stdout(&text))
}

/// What every mission of a run shares: the check's time (added to each mission's compile) and
/// whether the run solves every mission of the file (then each writes its own files).
#[derive(Clone, Copy)]
struct Run {
    check_ms: f64,
    every_mission: bool,
}

/// One mission's result: its exit code and, with `--json`, its object (not yet printed).
struct Outcome {
    code: u8,
    json: Option<String>,
}

/// Applies the `--set`s, solves the mission, prints its
/// diagnostics, its summary (without `--json`) and writes its files. `base` is what the
/// mission's JSON object lists before its own diagnostics (the check's, for a lone mission).
fn solve_one(
    args: &Args,
    program: &mut compiler::ir::Program,
    index: usize,
    sets: &[(String, String)],
    sources: &mut SourceMap,
    base: &[Diagnostic],
    run: Run,
) -> Outcome {
    let mut diagnostics = base.to_vec();
    let name = program.missions[index].name.clone();
    if let Err(errors) = compiler::check::apply_overrides(program, index, sets, sources) {
        print_diagnostics(sources, &errors);
        diagnostics.extend(errors);
        let json = args
            .json
            .then(|| super::error_json(sources, &diagnostics, Some(&name)));
        return Outcome {
            code: EXIT_INPUT,
            json,
        };
    }
    let mission = &program.missions[index];
    let inputs: Vec<compiler::ir::Tensor> =
        mission.inputs.iter().map(|i| i.value.clone()).collect();
    match compiler::solve_ir(mission, &inputs, &compiler::Options::default()) {
        Ok(mut solution) => {
            solution.timing.compile += run.check_ms;
            solution.timing.total += run.check_ms;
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
            let files = write_files(args, &solution, run.every_mission.then_some(&name));
            // DESIGN.md: anything but `optimal` (`inaccurate`: E0606, the solver's reduced
            // accuracy; `max_iterations`, `failed`) is exit 3.
            let planned = if solution.is_optimal() {
                EXIT_OK
            } else {
                EXIT_SOLVER
            };
            if args.json {
                let json = report_json(&solution.report(), sources, &diagnostics);
                let code = finish(planned, files, Ok(()));
                Outcome {
                    code,
                    json: Some(json),
                }
            } else {
                let code = finish(planned, files, write_stdout(&solution.summary()));
                Outcome { code, json: None }
            }
        }
        Err(error) => {
            let failed = error.diagnostics();
            print_diagnostics(sources, &failed);
            diagnostics.extend(failed);
            let json = args.json.then(|| match error.report() {
                Some(report) => report_json(report, sources, &diagnostics),
                None => super::error_json(sources, &diagnostics, Some(&name)),
            });
            Outcome {
                code: exit_code(&error),
                json,
            }
        }
    }
}

/// The `--set`s, or E0214 on each name that is an input of none of the missions solved (one
/// that some of them have is applied to those).
fn unknown_sets(
    program: &mut compiler::ir::Program,
    indices: &[usize],
    sets: Vec<(String, String)>,
    sources: &mut SourceMap,
) -> Result<Vec<(String, String)>, Vec<Diagnostic>> {
    let unknown: Vec<(String, String)> = sets
        .iter()
        .filter(|(input, _)| {
            !indices
                .iter()
                .any(|&m| program.missions[m].inputs.iter().any(|i| &i.name == input))
        })
        .cloned()
        .collect();
    if unknown.is_empty() {
        return Ok(sets);
    }
    // The first mission's check words the error (its inputs in the note).
    match compiler::check::apply_overrides(program, indices[0], &unknown, sources) {
        Err(errors) => Err(errors),
        Ok(()) => Ok(sets),
    }
}

/// The exit code of several missions solved in one run: an input error before a solver
/// failure before a proven infeasibility before success.
fn worst_exit(codes: &[u8]) -> u8 {
    let rank = |c: u8| match c {
        EXIT_OK => 0,
        super::EXIT_INFEASIBLE => 1,
        EXIT_SOLVER => 2,
        _ => 3,
    };
    codes
        .iter()
        .copied()
        .max_by_key(|&c| rank(c))
        .unwrap_or(EXIT_OK)
}

/// `--json` of a file whose every mission was solved: one object with the worst `status`,
/// the check's `diagnostics` and `missions`, each mission's own object in file order.
fn every_mission_json(
    objects: &[String],
    code: u8,
    sources: &SourceMap,
    diagnostics: &[Diagnostic],
) -> String {
    let missions: Vec<serde_json::Value> = objects
        .iter()
        .filter_map(|text| serde_json::from_str(text).ok())
        .collect();
    // The worst status in the same order as the exit code (the first mission with it).
    let status = missions
        .iter()
        .filter_map(|m| m.get("status").and_then(|s| s.as_str()))
        .find(|s| *s != "optimal" && code != EXIT_OK)
        .unwrap_or("optimal");
    let status = match code {
        EXIT_INPUT => "input_error",
        _ => status,
    };
    let object = serde_json::json!({
        "status": status,
        "missions": missions,
        "diagnostics": render::json_diagnostics(sources, diagnostics),
    });
    let mut text = object.to_string();
    text.push('\n');
    text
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
fn finish_json(
    json: bool,
    sources: &SourceMap,
    diagnostics: &[Diagnostic],
    mission: Option<&str>,
) -> u8 {
    if !json {
        return EXIT_INPUT;
    }
    let text = super::error_json(sources, diagnostics, mission);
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

/// Writes `--trajectory` and `--plot`; a failure is said on stderr. When a run solves several
/// missions, each mission's files carry its name before the extension (`out.Wind.csv`).
fn write_files(
    args: &Args,
    solution: &compiler::Solution,
    mission: Option<&String>,
) -> Result<(), ()> {
    let named = |path: &PathBuf| match mission {
        Some(name) => per_mission(path, name),
        None => path.clone(),
    };
    let trajectory = args.trajectory.as_ref().map(named);
    let plot = args.plot.as_ref().map(named);
    let mut ok = true;
    if let Some(path) = &trajectory {
        if let Err(e) = solution.trajectory().save(path) {
            print_error(format!("cannot write `{}`: {e}", path.display()));
            ok = false;
        }
    }
    if let Some(path) = &plot {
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

/// `out.csv` → `out.Wind.csv` (`out` → `out.Wind`).
fn per_mission(path: &std::path::Path, mission: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.{mission}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{mission}"),
    };
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::{parse_set, per_mission, worst_exit};
    use std::path::{Path, PathBuf};

    #[test]
    fn each_mission_gets_its_own_file() {
        assert_eq!(
            per_mission(Path::new("/tmp/out.csv"), "Wind"),
            PathBuf::from("/tmp/out.Wind.csv")
        );
        assert_eq!(
            per_mission(Path::new("plot"), "Ideal"),
            PathBuf::from("plot.Ideal")
        );
    }

    #[test]
    fn the_worst_exit_wins() {
        assert_eq!(worst_exit(&[0, 0]), 0);
        assert_eq!(worst_exit(&[0, 2, 0]), 2);
        assert_eq!(worst_exit(&[2, 3, 0]), 3);
        assert_eq!(worst_exit(&[3, 1, 2]), 1);
        assert_eq!(worst_exit(&[]), 0);
    }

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
