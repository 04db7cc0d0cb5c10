//! `descent sweep FILE [--sweep NAME] [--seed S] [--json]`: one parameter at a time from the
//! nominal (thesis Table 7.3). Each case changes one `vary` target (an input directly, a record
//! field by re-checking the file with the value), solves the guidance and, for a sweep of a
//! simulation, flies it with the errors of run 0 of seed S. Prints a table (or one JSON
//! object): per case the value, status, time of flight and fuel (open loop: the guidance's
//! final-minus-initial mass; closed loop: the flight's), miss and touchdown speed.

use std::borrow::Cow;
use std::path::PathBuf;

use compiler::closed_loop;
use compiler::ir::{self, DisperseTarget, SweepSubject};
use compiler::DiskLoader;
use runtime::campaign::{Purpose, Stream};

use super::simulate::select;
use super::{check_or_report, input_error, print_error, write_stdout, EXIT_INPUT, EXIT_OK};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mission file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Which sweep of the file (may be left out when the file holds one).
    #[arg(long, value_name = "NAME")]
    pub sweep: Option<String>,
    /// Seed of a closed-loop sweep's error draws (run 0's stream).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object with every case on stdout.
    #[arg(long)]
    pub json: bool,
    /// One line per case on stderr as it finishes (a long sweep's progress).
    #[arg(long)]
    pub progress: bool,
    /// Write one SVG per swept parameter into DIR (created): the objective, tf, fuel and miss
    /// against the parameter's cases, optimal cases on the line, others hollow.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

/// One case of a sweep.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Case {
    /// The varied targets as written, joined by ` & ` (`r0 & v0`); `nominal` for the base.
    pub parameter: String,
    /// The whole value of the target (SI); of a coupled case (`vary r0, v0 by …`) the targets'
    /// values one after the other, each in `values` too.
    pub value: Vec<f64>,
    /// Each target's value (SI).
    pub values: Vec<TargetValue>,
    /// As written relative to the nominal, when it was (a fraction: −0.1 for −10 %).
    pub relative: Option<f64>,
    pub status: String,
    pub tf: Option<f64>,
    /// The mission's objective (its first stage, SI) at the guidance solution.
    pub objective: Option<f64>,
    pub fuel: Option<f64>,
    pub miss: Option<f64>,
    pub touchdown_speed: Option<f64>,
    pub solve_s: f64,
}

/// One target's value in a [`Case`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct TargetValue {
    pub target: String,
    pub value: Vec<f64>,
}

fn mass_used(trajectory: &runtime::Trajectory, mass: &str) -> Option<f64> {
    let m = &trajectory.column(mass)?.values;
    Some(m.first()? - m.last()?)
}

/// The program with every target at its value: inputs directly (in the returned inputs of
/// `mission_name`), record fields by re-checking the file with them. `None` when the
/// re-checked file does not check or lacks the mission.
fn with_values<'p>(
    file: &std::path::Path,
    base: &'p ir::Program,
    mission_name: &str,
    values: &[(&DisperseTarget, Vec<f64>)],
) -> Option<(Cow<'p, ir::Program>, Vec<ir::Tensor>)> {
    let fields: Vec<(String, String, Vec<f64>)> = values
        .iter()
        .filter_map(|(t, v)| match t {
            DisperseTarget::Field { record, field } => {
                Some((record.clone(), field.clone(), v.clone()))
            }
            DisperseTarget::Input(_) => None,
        })
        .collect();
    let program = if fields.is_empty() {
        Cow::Borrowed(base)
    } else {
        Cow::Owned(compiler::check::check_with_fields(file, &DiskLoader, &fields).program?)
    };
    let mission = program.mission(mission_name)?;
    let mut inputs: Vec<ir::Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    for (t, v) in values {
        if let DisperseTarget::Input(i) = t {
            inputs.get_mut(*i)?.data = v.clone();
        }
    }
    Some((program, inputs))
}

/// Solves (and for a closed-loop sweep flies) `mission_name` of `program` with `inputs`,
/// filling `out`'s results.
fn solve_case(
    args: &Args,
    simulation: Option<&str>,
    mission_name: &str,
    program: &ir::Program,
    inputs: &[ir::Tensor],
    out: &mut Case,
) {
    let Some(mission) = program.mission(mission_name) else {
        return;
    };
    let guidance = closed_loop::guidance(mission, inputs);
    match &guidance {
        Ok(g) => {
            out.status = g.status.clone();
            out.solve_s = g.solve_s;
            out.tf = g.trajectory.t.last().copied();
            out.objective = g.objective.first().copied();
            let mass = compiler::successive::plot::roles(mission)
                .and_then(|r| r.mass)
                .map(|i| mission.model.states[i].name.clone());
            out.fuel = mass.and_then(|m| mass_used(&g.trajectory, &m));
        }
        Err(f) => {
            out.status = f.status.clone();
            out.solve_s = f.solve_s;
            return;
        }
    }
    let (Some(sim_name), Ok(g)) = (simulation, &guidance) else {
        return;
    };
    let Some(sim) = program.simulation(sim_name) else {
        return;
    };
    let mut stream = Stream::new(args.seed, 0, Purpose::RUN);
    match closed_loop::fly(mission, inputs, sim, g, &mut stream) {
        Ok(r) => {
            out.fuel = r.fuel;
            out.tf = Some(r.final_time);
            out.miss = Some(r.landing.radial);
            out.touchdown_speed = Some(r.touchdown_speed);
        }
        Err(e) => {
            out.status = format!("sim_failed: {e}");
        }
    }
}

fn empty_case(parameter: String, values: Vec<TargetValue>, relative: Option<f64>) -> Case {
    Case {
        parameter,
        value: values
            .iter()
            .flat_map(|v| v.value.iter().copied())
            .collect(),
        values,
        relative,
        status: "input_error".into(),
        tf: None,
        objective: None,
        fuel: None,
        miss: None,
        touchdown_speed: None,
        solve_s: 0.0,
    }
}

fn case(
    args: &Args,
    simulation: Option<&str>,
    mission_name: &str,
    vary: &ir::Vary,
    k: usize,
    base: &ir::Program,
) -> Case {
    let values: Vec<TargetValue> = vary
        .targets
        .iter()
        .map(|t| TargetValue {
            target: t.name.clone(),
            value: t.cases[k].clone(),
        })
        .collect();
    let mut out = empty_case(vary.name.clone(), values, vary.relative[k]);
    let assigned: Vec<(&DisperseTarget, Vec<f64>)> = vary
        .targets
        .iter()
        .map(|t| (&t.target, t.cases[k].clone()))
        .collect();
    if let Some((program, inputs)) = with_values(&args.file, base, mission_name, &assigned) {
        solve_case(args, simulation, mission_name, &program, &inputs, &mut out);
    }
    out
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
    let names: Vec<&str> = program.sweeps.iter().map(|s| s.name.as_str()).collect();
    let index = match select(&names, "sweep", args.sweep.as_deref(), &args.file, sources) {
        Ok(i) => i,
        Err(d) => return input_error(sources, &[d], args.json, None),
    };
    let sweep = &program.sweeps[index];
    let (simulation, mission) = match &sweep.subject {
        SweepSubject::Mission(m) => (None, m.clone()),
        SweepSubject::Simulation(s) => match program.simulation(s) {
            Some(sim) => (Some(s.as_str()), sim.mission.clone()),
            None => {
                print_error(format!("simulation `{s}` is missing"));
                return EXIT_INPUT;
            }
        },
    };
    // The base case: the file's own values.
    let mut nominal = empty_case("nominal".into(), Vec::new(), None);
    if let Some((p, inputs)) = with_values(&args.file, program, &mission, &[]) {
        solve_case(&args, simulation, &mission, &p, &inputs, &mut nominal);
    }
    let total: usize = sweep.vary.iter().map(ir::Vary::len).sum();
    let progress = |n: usize, c: &Case| {
        if args.progress {
            eprintln!(
                "case {n}/{total}: {} {}: {} in {:.1} s",
                c.parameter,
                case_label(c),
                c.status,
                c.solve_s
            );
        }
    };
    progress(0, &nominal);
    let mut cases = Vec::new();
    for vary in &sweep.vary {
        for k in 0..vary.len() {
            let c = case(&args, simulation, &mission, vary, k, program);
            progress(cases.len() + 1, &c);
            cases.push(c);
        }
    }
    // Open loop: the KKT sensitivities at the nominal beside the cases' differences.
    let sensitivities: Vec<Sensitivity> = if simulation.is_none() {
        sensitivities(&args, program, &mission, nominal.tf, &sweep.vary, &cases)
    } else {
        Vec::new()
    };
    if let Some(dir) = &args.plot {
        if let Err(e) = plots(dir, &sweep.name, &sweep.vary, &nominal, &cases) {
            print_error(e);
            return EXIT_INPUT;
        }
    }
    let text = if args.json {
        let object = serde_json::json!({
            "sweep": sweep.name,
            "mission": mission,
            "simulation": simulation,
            "nominal": nominal,
            "cases": cases,
            "sensitivities": sensitivities,
            "diagnostics": [],
        });
        format!("{object}\n")
    } else {
        table(&sweep.name, &nominal, &cases) + &sensitivity_table(&sensitivities)
    };
    match write_stdout(&text) {
        Ok(()) => EXIT_OK,
        Err(e) => e.exit_code(EXIT_OK),
    }
}

/// A file name for a parameter: `r0 & v0` → `r0-v0`, `Parafoil.lift_factor` kept.
fn plot_name(parameter: &str) -> String {
    let name: String = parameter
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '.' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    let mut out = String::new();
    for part in name.split('-').filter(|p| !p.is_empty()) {
        if !out.is_empty() {
            out.push('-');
        }
        out.push_str(part);
    }
    out
}

/// A reported quantity of a case, for [`plots`].
type Quantity = fn(&Case) -> Option<f64>;

/// One figure per `vary` line in `dir`: each reported quantity against the cases — the change
/// from the nominal in % when every case is relative, else the value (its first entry), else
/// the case's index.
fn plots(
    dir: &std::path::Path,
    sweep: &str,
    varies: &[ir::Vary],
    nominal: &Case,
    cases: &[Case],
) -> Result<(), String> {
    use runtime::plot_sweep::{plot_sweep, SweepFigure, SweepPanel, SweepPoint};
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let quantities: [(&str, Quantity); 4] = [
        ("objective", |c| c.objective),
        ("tf [s]", |c| c.tf),
        ("fuel [kg]", |c| c.fuel),
        ("miss [m]", |c| c.miss),
    ];
    for vary in varies {
        let mine: Vec<&Case> = cases.iter().filter(|c| c.parameter == vary.name).collect();
        let relative = mine.iter().all(|c| c.relative.is_some());
        let scalar = mine.iter().all(|c| c.value.len() == 1);
        let x = |k: usize, c: &Case| match c.relative {
            Some(r) if relative => 100.0 * r,
            _ if scalar => c.value[0],
            _ => k as f64,
        };
        let x_desc = if relative {
            format!("{}: change from nominal [%]", vary.name)
        } else if scalar {
            format!("{} (SI)", vary.name)
        } else {
            format!("{}: case", vary.name)
        };
        let panels: Vec<SweepPanel> = quantities
            .iter()
            .filter(|(_, get)| mine.iter().any(|c| get(c).is_some()))
            .map(|(desc, get)| SweepPanel {
                y_desc: (*desc).to_string(),
                nominal: get(nominal),
                points: mine
                    .iter()
                    .enumerate()
                    .filter_map(|(k, c)| {
                        Some(SweepPoint {
                            x: x(k, c),
                            y: get(c)?,
                            optimal: c.status == "optimal",
                        })
                    })
                    .collect(),
            })
            .collect();
        let figure = SweepFigure {
            title: format!("sweep {sweep}: {}", vary.name),
            x_desc,
            panels,
        };
        let path = dir.join(format!("{}.svg", plot_name(&vary.name)));
        match plot_sweep(&path, &figure) {
            Ok(()) => eprintln!("wrote {}", path.display()),
            // A parameter none of whose cases has a value: said, the others still drawn.
            Err(runtime::PlotError::Data(why)) => eprintln!("no plot for {}: {why}", vary.name),
            Err(e) => return Err(format!("cannot write {}: {e}", path.display())),
        }
    }
    Ok(())
}

/// `+10 %`, the value when it has one element, else `value`; empty for the nominal.
fn case_label(c: &Case) -> String {
    match c.relative {
        Some(f) => format!("{:+.0} %", f * 100.0),
        None if c.values.is_empty() => String::new(),
        None if c.value.len() == 1 => format!("{}", c.value[0]),
        None => "value".into(),
    }
}

fn table(name: &str, nominal: &Case, cases: &[Case]) -> String {
    use std::fmt::Write;
    let num = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |v| format!("{v:.p$}"));
    let mut s = format!("sweep {name}\n");
    let _ = writeln!(
        s,
        "{:<20} {:>8} {:<12} {:>8} {:>11} {:>9} {:>8} {:>9}",
        "parameter", "case", "status", "tf [s]", "objective", "fuel [kg]", "miss [m]", "v_td [m/s]"
    );
    for c in std::iter::once(nominal).chain(cases) {
        let _ = writeln!(
            s,
            "{:<20} {:>8} {:<12} {:>8} {:>11} {:>9} {:>8} {:>9}",
            c.parameter,
            case_label(c),
            c.status,
            num(c.tf, 1),
            c.objective.map_or("-".to_string(), |v| format!("{v:.5}")),
            num(c.fuel, 2),
            num(c.miss, 2),
            num(c.touchdown_speed, 2)
        );
    }
    s
}

/// d(fuel)/d(1 % of the nominal) of one swept parameter: from the differentiated KKT system at
/// the nominal's tf ([`compiler::sensitivity`]) and from the sweep's two cases nearest the
/// nominal on either side (their tf re-optimized).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Sensitivity {
    pub parameter: String,
    /// The nominal's time of flight, held by the KKT derivative.
    pub tf: Option<f64>,
    pub kkt_per_percent: Option<f64>,
    /// Why there is no KKT value.
    pub kkt_error: Option<String>,
    pub sweep_per_percent: Option<f64>,
    /// The relative cases the sweep difference uses (fractions).
    pub sweep_cases: Option<[f64; 2]>,
}

/// `tf`: the nominal's time of flight, when it solved.
fn sensitivities(
    args: &Args,
    program: &ir::Program,
    mission_name: &str,
    tf: Option<f64>,
    varies: &[ir::Vary],
    cases: &[Case],
) -> Vec<Sensitivity> {
    varies
        .iter()
        .map(|vary| {
            // Every target scaled by 1 + ε together.
            let at = |eps: f64| -> Option<(ir::Mission, Vec<ir::Tensor>)> {
                let values: Vec<(&DisperseTarget, Vec<f64>)> = vary
                    .targets
                    .iter()
                    .map(|t| {
                        (
                            &t.target,
                            t.nominal.iter().map(|v| v * (1.0 + eps)).collect(),
                        )
                    })
                    .collect();
                let (p, inputs) = with_values(&args.file, program, mission_name, &values)?;
                Some((p.mission(mission_name)?.clone(), inputs))
            };
            let (kkt, kkt_error) = match tf {
                Some(tf) => match compiler::sensitivity::fuel_sensitivity(at, tf, 1e-4) {
                    Ok(s) => (Some(s.dfuel / 100.0), None),
                    Err(e) => (None, Some(e)),
                },
                None => (None, Some("the nominal has no solution".to_string())),
            };
            // The feasible relative cases nearest the nominal below and above it.
            let mine = cases
                .iter()
                .filter(|c| c.parameter == vary.name && c.fuel.is_some() && c.status == "optimal");
            let below = mine
                .clone()
                .filter_map(|c| c.relative.filter(|r| *r < 0.0).map(|r| (r, c.fuel)))
                .max_by(|a, b| a.0.total_cmp(&b.0));
            let above = mine
                .filter_map(|c| c.relative.filter(|r| *r > 0.0).map(|r| (r, c.fuel)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let sweep = match (below, above) {
                (Some((a, Some(fa))), Some((b, Some(fb)))) => {
                    Some(((fb - fa) / ((b - a) * 100.0), [a, b]))
                }
                _ => None,
            };
            Sensitivity {
                parameter: vary.name.clone(),
                tf,
                kkt_per_percent: kkt,
                kkt_error,
                sweep_per_percent: sweep.map(|s| s.0),
                sweep_cases: sweep.map(|s| s.1),
            }
        })
        .collect()
}

fn sensitivity_table(rows: &[Sensitivity]) -> String {
    use std::fmt::Write;
    if rows.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "sensitivities d fuel / d(1 % of nominal), kg: KKT at the nominal's tf (held) beside \
         the sweep's nearest cases (tf re-optimized)\n",
    );
    let _ = writeln!(
        s,
        "{:<20} {:>8} {:>12} {:>12} {:>14}",
        "parameter", "tf [s]", "KKT", "sweep", "cases"
    );
    for r in rows {
        let num = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.4}"));
        let cases = r.sweep_cases.map_or("-".to_string(), |[a, b]| {
            format!("{:+.0} / {:+.0} %", a * 100.0, b * 100.0)
        });
        let _ = writeln!(
            s,
            "{:<20} {:>8} {:>12} {:>12} {:>14}{}",
            r.parameter,
            r.tf.map_or("-".to_string(), |t| format!("{t:.1}")),
            num(r.kkt_per_percent),
            num(r.sweep_per_percent),
            cases,
            r.kkt_error
                .as_ref()
                .map_or(String::new(), |e| format!("  ({e})"))
        );
    }
    s
}
