//! `descent solve FILE [--mission NAME] [--set NAME=VALUE]… [--json] [--trajectory PATH]
//! [--plot PATH]`: check, apply the `--set` overrides (E0214 for a name that is no input), solve
//! with `compiler::solve` (or `compiler::successive`), print the summary (or the `--json`
//! report) and write the files. Exit 0 optimal, 1 input error, 2 infeasible (E0601), 3 anything
//! else (E0603 solver failure, E0605 no solution and no proof of infeasibility, E0606 a
//! lossless solution that violates the mission's constraints: `inaccurate`). Under
//! `convexify auto` the last three fall back to successive convexification (W0603).

use std::path::PathBuf;

use super::{
    check_or_report, print_diagnostics, print_error, select_mission, EXIT_INFEASIBLE, EXIT_INPUT,
    EXIT_OK, EXIT_SOLVER,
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
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub sets: Vec<(String, String)>,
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
fn parse_set(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((name, value)) if !name.trim().is_empty() && !value.trim().is_empty() => {
            Ok((name.trim().to_string(), value.trim().to_string()))
        }
        _ => Err(format!(
            "expected NAME=VALUE (e.g. r0=[1500,500,2000]m), found `{text}`"
        )),
    }
}

pub fn run(args: Args) -> u8 {
    let Some(mut result) = check_or_report(&args.file) else {
        return EXIT_INPUT;
    };
    let Some(program) = result.program.as_mut() else {
        return EXIT_INPUT;
    };
    let index = match select_mission(program, args.mission.as_deref(), &args.file) {
        Ok(i) => i,
        Err(message) => {
            print_error(message);
            return EXIT_INPUT;
        }
    };
    if let Err(diagnostics) =
        compiler::check::apply_overrides(program, index, &args.sets, &mut result.sources)
    {
        print_diagnostics(&result.sources, &diagnostics);
        return EXIT_INPUT;
    }
    let mission = &program.missions[index];
    let inputs: Vec<compiler::ir::Tensor> =
        mission.inputs.iter().map(|i| i.value.clone()).collect();
    // `convexify successive`, or `auto` on a model that is not a point mass.
    if compiler::successive::choose_method(mission).method == runtime::Method::Successive {
        let solved = compiler::successive::solve(mission, &inputs, &Default::default());
        return run_successive(&args, &result.sources, solved, &inputs);
    }
    let outcome =
        compiler::solve::solve(mission, &inputs, &compiler::solve::SolveOptions::default());
    // `auto`: a lossless result that is no answer (not optimal, or no solution and no proof of
    // infeasibility) is recovered by successive convexification.
    if let Some(fb) = compiler::successive::fallback(mission, &outcome) {
        let solved = compiler::successive::solve_fallback(&fb, &inputs, &Default::default());
        return run_successive(&args, &result.sources, solved, &inputs);
    }
    match outcome {
        Ok(solved) => {
            print_diagnostics(&result.sources, &solved.diagnostics);
            if let Err(code) = write_outputs(
                &args,
                &solved.report(),
                &solved.summary(),
                &solved.trajectory(),
            ) {
                return code;
            }
            if let Some(path) = &args.plot {
                let (series, overlays) = solved.plot_data();
                if let Err(e) = runtime::plot_descent(path, &series, &overlays) {
                    print_error(format!("cannot write `{}`: {e}", path.display()));
                    return EXIT_INPUT;
                }
            }
            // DESIGN.md: anything but `optimal` (here `inaccurate`: E0606, or the solver's
            // reduced accuracy) is exit 3.
            if solved.is_optimal() {
                EXIT_OK
            } else {
                EXIT_SOLVER
            }
        }
        Err(failure) => {
            print_diagnostics(&result.sources, &failure.diagnostics());
            if args.json {
                if let Some(Ok(j)) = failure.report().map(|r| r.to_json_string()) {
                    println!("{j}");
                }
            }
            match failure {
                compiler::solve::Failure::Input(_) => EXIT_INPUT,
                compiler::solve::Failure::Infeasible { .. } => EXIT_INFEASIBLE,
                compiler::solve::Failure::Solver { .. }
                | compiler::solve::Failure::Inconclusive { .. } => EXIT_SOLVER,
            }
        }
    }
}

/// Prints the report (one JSON object with `--json`, else the summary) and writes
/// `--trajectory`; a failure to write is an input error (exit 1).
fn write_outputs(
    args: &Args,
    report: &runtime::SolveReport,
    summary: &str,
    trajectory: &runtime::Trajectory,
) -> Result<(), u8> {
    if args.json {
        match report.to_json_string() {
            Ok(j) => println!("{j}"),
            Err(e) => {
                print_error(format!("cannot write the JSON report: {e}"));
                return Err(EXIT_INPUT);
            }
        }
    } else {
        print!("{summary}");
    }
    if let Some(path) = &args.trajectory {
        if let Err(e) = trajectory.save(path) {
            print_error(format!("cannot write `{}`: {e}", path.display()));
            return Err(EXIT_INPUT);
        }
    }
    Ok(())
}

/// `descent solve` under successive convexification: exit 0 converged,
/// 3 when the loop stopped at its limit or failed (the best iterate is still reported).
fn run_successive(
    args: &Args,
    sources: &compiler::SourceMap,
    solved: Result<compiler::successive::SuccessiveSolved, Vec<dsl::Diagnostic>>,
    inputs: &[compiler::ir::Tensor],
) -> u8 {
    let solved = match solved {
        Ok(s) => s,
        Err(diagnostics) => {
            print_diagnostics(sources, &diagnostics);
            return EXIT_INPUT;
        }
    };
    print_diagnostics(sources, &solved.warnings);
    if args.verbose {
        eprint!("{}", solved.iteration_table());
    }
    if let Err(code) = write_outputs(
        args,
        &solved.report(),
        &solved.summary(),
        &solved.trajectory(),
    ) {
        return code;
    }
    if let Some(path) = &args.plot {
        let drawn = solved
            .plot_data(inputs)
            .and_then(|figure| runtime::plot_trajectory(path, &figure).map_err(|e| e.to_string()));
        if let Err(e) = drawn {
            print_error(format!("cannot write `{}`: {e}", path.display()));
            return EXIT_INPUT;
        }
    }
    if solved.report().status == runtime::ReportStatus::Optimal {
        EXIT_OK
    } else {
        EXIT_SOLVER
    }
}

#[cfg(test)]
mod tests {
    use super::parse_set;

    #[test]
    fn set_splits_at_the_first_equals_sign() {
        assert_eq!(
            parse_set("r0=[1500,500,2000]m"),
            Ok(("r0".into(), "[1500,500,2000]m".into()))
        );
        assert_eq!(parse_set(" tf = 80 s"), Ok(("tf".into(), "80 s".into())));
        assert!(parse_set("r0").is_err());
        assert!(parse_set("=3 m").is_err());
        assert!(parse_set("r0=").is_err());
    }
}
