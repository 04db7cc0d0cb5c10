//! `descent simulate FILE [--simulation NAME] [--seed S] [--json] [--trajectory PATH]
//! [--plot PATH]`: check, solve the simulation's mission ([`compiler::closed_loop::guidance`]),
//! fly it ([`compiler::closed_loop::fly`]) with the errors drawn from the stream of run 0 of
//! seed S (the same numbers as run 0 of a campaign of that seed), and report fuel, landing
//! error, touchdown speed and tilt, margins, re-plans, tracking and solve time. Exit 0 flown,
//! 1 input error, 2 infeasible guidance, 3 solver or simulation failure.

use std::path::{Path, PathBuf};

use compiler::closed_loop;
use compiler::ir;
use compiler::SourceMap;
use dsl::Diagnostic;
use runtime::campaign::{Purpose, Stream};

use super::{
    check_or_report, input_error, print_diagnostics, print_error, write_stdout, EXIT_INFEASIBLE,
    EXIT_INPUT, EXIT_OK, EXIT_SOLVER,
};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mission file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Which simulation of the file (may be left out when the file holds one).
    #[arg(long, value_name = "NAME")]
    pub simulation: Option<String>,
    /// Master seed of the error draws (run 0 of a campaign with this seed).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Print exactly one JSON object with the result on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write the flown trajectory (`.csv` or `.json`).
    #[arg(long, value_name = "PATH")]
    pub trajectory: Option<PathBuf>,
    /// Write the reference-vs-flown figure (`.svg`).
    #[arg(long, value_name = "PATH")]
    pub plot: Option<PathBuf>,
}

/// Picks an item by `--NAME` or the only one; E0218 otherwise (as for missions).
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
pub fn select(
    names: &[&str],
    kind: &str,
    wanted: Option<&str>,
    file: &Path,
    sources: &mut SourceMap,
) -> Result<usize, Diagnostic> {
    let list = if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    };
    match wanted {
        Some(name) => names.iter().position(|n| *n == name).ok_or_else(|| {
            let fid = sources.add(format!("--{kind}"), PathBuf::new(), name.to_string());
            let mut d = Diagnostic::error(
                "E0218",
                format!("`{}` has no {kind} `{name}`", file.display()),
                dsl::Span::new(fid, 0, name.len()),
            )
            .with_label(format!("no {kind} of this name"))
            .with_note(format!("{kind}s: {list}"));
            if let Some(s) = compiler::check::suggest(name, names.iter().copied()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            d
        }),
        None if names.len() == 1 => Ok(0),
        None => Err(Diagnostic::error(
            "E0218",
            if names.is_empty() {
                format!("`{}` holds no {kind}", file.display())
            } else {
                format!(
                    "`{}` holds {} {kind}s: say which one",
                    file.display(),
                    names.len()
                )
            },
            dsl::Span::new(dsl::FileId(1), 0, 0),
        )
        .with_label(format!("{kind}s: {list}"))
        .with_help(format!("choose one with `--{kind} NAME` ({list})"))),
    }
}

pub fn run(args: Args) -> u8 {
    let mut result = match check_or_report(&args.file, args.json) {
        Ok(r) => r,
        Err(code) => return code,
    };
    let sources = &mut result.sources;
    let Some(program) = result.program.as_ref() else {
        return input_error(sources, &result.diagnostics, args.json, None);
    };
    let names: Vec<&str> = program
        .simulations
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    let index = match select(
        &names,
        "simulation",
        args.simulation.as_deref(),
        &args.file,
        sources,
    ) {
        Ok(i) => i,
        Err(d) => return input_error(sources, &[d], args.json, None),
    };
    let simulation = &program.simulations[index];
    let Some(mission) = program.mission(&simulation.mission) else {
        print_error(format!("mission `{}` is missing", simulation.mission));
        return EXIT_INPUT;
    };
    let inputs: Vec<ir::Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let guidance = match closed_loop::guidance(mission, &inputs) {
        Ok(g) => g,
        Err(failure) => {
            print_diagnostics(sources, &failure.diagnostics);
            let code = if failure.status == "infeasible" {
                EXIT_INFEASIBLE
            } else {
                EXIT_SOLVER
            };
            if args.json {
                let object = serde_json::json!({
                    "simulation": simulation.name,
                    "mission": mission.name,
                    "status": failure.status,
                    "guidance": {"status": failure.status, "solve_s": failure.solve_s},
                    "diagnostics": compiler::render::json_diagnostics(sources, &failure.diagnostics),
                });
                let _ = write_stdout(&format!("{object}\n"));
            }
            return code;
        }
    };
    let mut stream = Stream::new(args.seed, 0, Purpose::RUN);
    let started = std::time::Instant::now();
    let options = closed_loop::FlyOptions {
        sources: Some(sources),
        ..closed_loop::FlyOptions::default()
    };
    let flown = closed_loop::fly_with(
        mission,
        &inputs,
        simulation,
        &guidance,
        &options,
        &mut stream,
    );
    let simulate_s = started.elapsed().as_secs_f64();
    let flown = match flown {
        Ok(r) => r,
        Err(e) => {
            print_error(format!("simulation `{}`: {e}", simulation.name));
            if args.json {
                let object = serde_json::json!({
                    "simulation": simulation.name,
                    "mission": mission.name,
                    "status": "failed",
                    "message": e.to_string(),
                    "diagnostics": [],
                });
                let _ = write_stdout(&format!("{object}\n"));
            }
            return EXIT_SOLVER;
        }
    };
    let mut ok = true;
    if let Some(path) = &args.trajectory {
        if let Err(e) = flown.trajectory.save(path) {
            print_error(format!("cannot write `{}`: {e}", path.display()));
            ok = false;
        }
    }
    if let Some(path) = &args.plot {
        let limits = closed_loop::thrust_limits(mission, &inputs)
            .map(|(l, _)| l)
            .unwrap_or_default();
        let mut lines = Vec::new();
        if limits.min > 0.0 {
            lines.push(("ρ1".to_string(), limits.min));
        }
        if limits.max.is_finite() {
            lines.push(("ρ2".to_string(), limits.max));
        }
        let title = format!("{}: reference vs flown", simulation.name);
        if let Err(e) = runtime::sim::plot_simulation(path, &flown, Some(&title), &lines) {
            print_error(format!("cannot write `{}`: {e}", path.display()));
            ok = false;
        }
    }
    let text = if args.json {
        let mut value = serde_json::to_value(&flown).unwrap_or_default();
        if let Some(map) = value.as_object_mut() {
            map.remove("trajectory");
            map.insert("simulation".into(), simulation.name.clone().into());
            map.insert("mission".into(), mission.name.clone().into());
            map.insert("seed".into(), args.seed.into());
            map.insert("status".into(), "flown".into());
            map.insert(
                "guidance".into(),
                serde_json::json!({"status": guidance.status, "solve_s": guidance.solve_s}),
            );
            map.insert("simulate_s".into(), simulate_s.into());
            let recorded: serde_json::Map<String, serde_json::Value> =
                closed_loop::recorded(simulation, &flown)
                    .into_iter()
                    .map(|(n, v)| (n, v.into()))
                    .collect();
            map.insert("record".into(), recorded.into());
            map.insert("diagnostics".into(), serde_json::json!([]));
        }
        format!("{value}\n")
    } else {
        summary(simulation, &guidance, &flown, simulate_s)
    };
    let shown = write_stdout(&text);
    match (ok, shown) {
        (false, _) => EXIT_INPUT,
        (true, Err(e)) => e.exit_code(EXIT_OK),
        (true, Ok(())) => EXIT_OK,
    }
}

fn summary(
    simulation: &ir::Simulation,
    guidance: &closed_loop::Guidance,
    r: &runtime::sim::SimResult,
    simulate_s: f64,
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "simulation {}: mission {} flown ({:?} at t = {:.2} s)",
        simulation.name, simulation.mission, r.end, r.final_time
    );
    let _ = writeln!(
        s,
        "  guidance        {} ({:?}) in {:.1} ms",
        guidance.status,
        guidance.method,
        guidance.solve_s * 1e3
    );
    if let Some(f) = r.fuel {
        let _ = writeln!(s, "  fuel            {f:.2} kg");
    }
    let [a, b] = r.landing.horizontal;
    let _ = writeln!(
        s,
        "  landing error   {:.3} m (horizontal {a:.3}, {b:.3} m; altitude {:.3} m)",
        r.landing.radial, r.landing.altitude
    );
    let _ = writeln!(s, "  touchdown speed {:.3} m/s", r.touchdown_speed);
    if let Some(t) = r.tilt {
        let _ = writeln!(
            s,
            "  tilt            {:.2} deg ({:?})",
            t.angle.to_degrees(),
            t.source
        );
    }
    let _ = writeln!(
        s,
        "  tracking        max {:.3} m, rms {:.3} m; {} of {} updates saturated",
        r.tracking.max_position_error,
        r.tracking.rms_position_error,
        r.tracking.saturated_updates,
        r.tracking.control_updates
    );
    for m in &r.margins {
        let _ = writeln!(
            s,
            "  margin {:<10} min {:.4} at t = {:.2} s",
            m.name, m.min, m.t_min
        );
    }
    let _ = writeln!(
        s,
        "  re-plans        {} ({} failed)",
        r.replans.attempts, r.replans.failures
    );
    let _ = writeln!(s, "  simulated in    {:.1} ms", simulate_s * 1e3);
    s
}
