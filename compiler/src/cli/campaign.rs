//! `descent campaign FILE [--campaign NAME] [--runs N] [--seed S] [--jobs J] [--shard K/N]
//! [--resume] --out DIR` and `descent merge DIR… --out DIR` on `runtime::campaign`
//! (docs/campaigns.md).
//!
//! Each run draws its dispersions from its own streams of (seed, run), applies them (an input
//! directly, a record field by re-checking the file with the drawn value), solves the guidance
//! ([`compiler::closed_loop::guidance`]), flies the simulation with its errors from the run's
//! stream and appends its record. The summary is a function of the manifest and the records
//! only, so any `--jobs`, any shard split merged and any resume give the same `summary.json`.
//! Command-line and directory errors are E0222 (nothing is written).

use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use compiler::closed_loop;
use compiler::ir::{self, DisperseTarget};
use compiler::DiskLoader;
use runtime::campaign::fan::{self, SideView};
use runtime::campaign::{
    self, draw_all, CampaignError, Dispersion, Manifest, OpenMode, Progress, Record, RunOptions,
    Shard, Stream,
};

use super::simulate::select;
use super::{check_or_report, input_error, print_error, write_stdout, EXIT_INPUT, EXIT_OK};

/// Set by the Ctrl-C handler.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Exit status of an interrupted campaign (128 + SIGINT, the shell's convention).
pub const EXIT_INTERRUPTED: u8 = 130;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mission file.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Which campaign of the file (may be left out when the file holds one).
    #[arg(long, value_name = "NAME")]
    pub campaign: Option<String>,
    /// Runs of the whole campaign (default: the campaign's `runs`).
    #[arg(long, value_name = "N")]
    pub runs: Option<u64>,
    /// Master seed (default: the campaign's `seed`).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "J")]
    pub jobs: Option<usize>,
    /// Run only shard K of N (`3/8`): contiguous blocks of runs, merged with `descent merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Keep the records already in DIR (same campaign) and run only the missing runs.
    #[arg(long)]
    pub resume: bool,
    /// Output directory: manifest, records, summary, timing, plots.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shard directories (any order).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged directory (must not hold a campaign).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// `error[E0222]: …` on stderr, exit 1.
fn cli_error(message: impl std::fmt::Display) -> u8 {
    let text = message.to_string();
    let _ = writeln!(
        std::io::stderr(),
        "error[E0222]: {}",
        compiler::render::visible(&text)
    );
    EXIT_INPUT
}

/// FNV-1a over the texts of every file read (the prelude included): the manifest's
/// `mission_hash`, compared by resume and merge, never interpreted.
fn sources_hash(sources: &compiler::SourceMap) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in &sources.files {
        for b in f.text.bytes().chain([0u8]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("fnv1a64:{h:016x}")
}

pub fn run(args: Args) -> u8 {
    // Command-line errors before anything is read or written.
    let shard = match args.shard.as_deref().map(str::parse::<Shard>) {
        None => Shard::WHOLE,
        Some(Ok(s)) => s,
        Some(Err(e)) => return cli_error(format!("--shard: {e}")),
    };
    if args.jobs == Some(0) {
        return cli_error("--jobs must be at least 1");
    }
    if args.runs == Some(0) {
        return cli_error("--runs must be at least 1");
    }
    let mut result = match check_or_report(&args.file, false) {
        Ok(r) => r,
        Err(code) => return code,
    };
    let sources = &mut result.sources;
    let Some(program) = result.program.as_ref() else {
        return input_error(sources, &result.diagnostics, false, None);
    };
    let names: Vec<&str> = program.campaigns.iter().map(|c| c.name.as_str()).collect();
    let index = match select(
        &names,
        "campaign",
        args.campaign.as_deref(),
        &args.file,
        sources,
    ) {
        Ok(i) => i,
        Err(d) => return input_error(sources, &[d], false, None),
    };
    let campaign = &program.campaigns[index];
    let Some(simulation) = program.simulation(&campaign.simulation) else {
        return cli_error(format!("simulation `{}` is missing", campaign.simulation));
    };
    let Some(mission) = program.mission(&simulation.mission) else {
        return cli_error(format!("mission `{}` is missing", simulation.mission));
    };
    let runs = args.runs.unwrap_or(campaign.runs);
    let seed = args.seed.unwrap_or(campaign.seed);
    let mut manifest = Manifest::new(&campaign.name, &sources_hash(sources), seed, runs);
    manifest.generator = concat!("descent ", env!("CARGO_PKG_VERSION")).into();
    manifest.shard = shard;
    manifest.summary.fuel_capacity = campaign.fuel_capacity;
    manifest.extra.insert(
        "simulation".into(),
        serde_json::Value::String(simulation.name.clone()),
    );
    let dispersions: Vec<Dispersion> = campaign
        .disperse
        .iter()
        .map(|d| Dispersion::new(d.name.clone(), d.distribution.clone()))
        .collect();
    let described: BTreeMap<String, String> = campaign
        .disperse
        .iter()
        .map(|d| (d.name.clone(), format!("{:?}", d.distribution)))
        .collect();
    manifest.extra.insert(
        "disperse".into(),
        serde_json::to_value(described).unwrap_or_default(),
    );
    if let Err(e) = manifest.validate() {
        return cli_error(e);
    }

    let sources: &compiler::SourceMap = sources;
    // The nominal guidance, solved once: every run's tf search starts in a bracket around its
    // optimum (`closed_loop::guidance_near`; the same bracket for every run, so a record does
    // not depend on which runs ran before it, on `--jobs` or on the shard).
    let inputs: Vec<ir::Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let nominal = closed_loop::guidance(mission, &inputs).ok();
    let hint = nominal
        .as_ref()
        .and_then(|g| g.trajectory.t.last().copied())
        .map(|tf| closed_loop::TfHint::around(mission, tf));
    // The trajectory fan: every run projects its flown path on the nominal's side view, which
    // the manifest keeps (the same for every shard, so a merge draws the same fan).
    let nominal_path = nominal
        .as_ref()
        .and_then(|g| closed_loop::positions(mission, &g.trajectory))
        .unwrap_or_default();
    let side_view = SideView::of_reference(&nominal_path, mission.up);
    manifest.fan_reference = (!nominal_path.is_empty())
        .then(|| side_view.downsampled(&nominal_path, fan::SIDE_VIEW_POINTS));
    let one_run = |run: u64, stream: &mut Stream| -> Record {
        let draws = draw_all(&dispersions, stream);
        let context = RunContext {
            file: &args.file,
            sources,
            campaign,
            mission,
            simulation,
            hint,
            side_view: fan::in_fan(run, runs).then_some(side_view),
        };
        let mut record = fly_run(&context, &draws, stream);
        record.draws = draws;
        record
    };
    // A progress bar on a terminal (indicatif), plain lines every 5 % otherwise.
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(manifest.planned_runs());
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {msg} [{elapsed_precise}, eta {eta}]",
        ) {
            bar.set_style(style);
        }
        bar
    });
    let step = (manifest.planned_runs() / 20).max(1);
    let progress = |p: &Progress| match &bar {
        Some(bar) => {
            bar.set_position(p.done);
            bar.set_message(format!("{} failed", p.failures));
        }
        None => {
            if p.done.is_multiple_of(step) || p.done == p.total {
                let _ = writeln!(
                    std::io::stderr(),
                    "{}/{} runs, {} failed, {:.1} s",
                    p.done,
                    p.total,
                    p.failures,
                    p.elapsed_s
                );
            }
        }
    };
    // Ctrl-C (SIGINT, and SIGTERM: ctrlc's `termination` feature) stops starting runs; the
    // started ones finish and are written, the summary says what is missing, and `--resume`
    // runs only those.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    let options = RunOptions {
        jobs: args.jobs,
        progress: Some(&progress),
        cancel: Some(&INTERRUPTED),
    };
    let mode = if args.resume {
        OpenMode::Resume
    } else {
        OpenMode::New
    };
    let outcome = match campaign::run_campaign(&args.out, &manifest, mode, &options, one_run) {
        Ok(o) => o,
        Err(e) => return cli_error(e),
    };
    let summary = match campaign::write_summaries(
        &args.out,
        &manifest,
        &outcome.records,
        Some(outcome.execution),
    ) {
        Ok(s) => s,
        Err(e) => return cli_error(e),
    };
    if let Some(bar) = &bar {
        bar.finish();
    }
    if let Err(e) = runtime::plot_campaign::plot_campaign(
        &args.out,
        &summary,
        &outcome.records,
        manifest.fan_reference.as_deref(),
    ) {
        print_error(format!("plots: {e}"));
    }
    if outcome.cancelled {
        print_error(format!(
            "interrupted: {} of {} runs recorded in {}; `--resume` runs the others",
            outcome.records.len(),
            manifest.planned_runs(),
            args.out.display()
        ));
        return EXIT_INTERRUPTED;
    }
    let text = format!(
        "campaign {} ({}): {} of {} runs here ({} resumed, {} run), {} succeeded; summary in {}\n",
        campaign.name,
        manifest.shard,
        outcome.records.len(),
        manifest.planned_runs(),
        outcome.resumed,
        outcome.ran,
        summary.success.count,
        args.out.join(campaign::SUMMARY_FILE).display()
    );
    match write_stdout(&text) {
        Ok(()) => EXIT_OK,
        Err(e) => e.exit_code(EXIT_OK),
    }
}

/// What every run of a campaign shares.
struct RunContext<'a> {
    file: &'a Path,
    sources: &'a compiler::SourceMap,
    campaign: &'a ir::Campaign,
    mission: &'a ir::Mission,
    simulation: &'a ir::Simulation,
    /// Where the tf search starts (the nominal guidance's optimum).
    hint: Option<closed_loop::TfHint>,
    /// The run is one of the fan's: its record keeps its flown path in this side view.
    side_view: Option<SideView>,
}

/// One run: apply the draws, solve, fly, record.
fn fly_run(
    context: &RunContext<'_>,
    draws: &BTreeMap<String, Vec<f64>>,
    stream: &mut Stream,
) -> Record {
    let &RunContext {
        file,
        sources,
        campaign,
        mission,
        simulation,
        hint,
        side_view,
    } = context;
    let value = |d: &ir::Dispersed| draws.get(&d.name).cloned().unwrap_or_default();
    let fields: Vec<(String, String, Vec<f64>)> = campaign
        .disperse
        .iter()
        .filter_map(|d| match &d.target {
            DisperseTarget::Field { record, field } => {
                Some((record.clone(), field.clone(), value(d)))
            }
            DisperseTarget::Input(_) => None,
        })
        .collect();
    // A drawn field changes every expression that uses it: the file is checked again.
    let rechecked;
    let (mission, simulation) = if fields.is_empty() {
        (mission, simulation)
    } else {
        rechecked = compiler::check::check_with_fields(file, &DiskLoader, &fields);
        let found = rechecked.program.as_ref().and_then(|p| {
            let s = p.simulation(&simulation.name)?;
            Some((p.mission(&s.mission)?, s))
        });
        match found {
            Some(pair) => pair,
            None => {
                let mut r = Record::new("input_error", false);
                let words: Vec<String> = rechecked
                    .diagnostics
                    .iter()
                    .map(|d| format!("{}: {}", d.code, d.message))
                    .collect();
                r.extra
                    .insert("error".into(), serde_json::Value::String(words.join("; ")));
                return r;
            }
        }
    };
    let mut inputs: Vec<ir::Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    for d in &campaign.disperse {
        if let DisperseTarget::Input(i) = d.target {
            if let Some(input) = inputs.get_mut(i) {
                let v = value(d);
                if v.len() == input.data.len() {
                    input.data = v;
                }
            }
        }
    }
    let guidance = closed_loop::guidance_near(mission, &inputs, hint);
    let flight = guidance.as_ref().ok().map(|g| {
        let start = Instant::now();
        let options = closed_loop::FlyOptions {
            sources: Some(sources),
            // The record keeps numbers only, and a fan run its side view: the flown path at
            // the controller updates, downsampled.
            recording: Some(match side_view {
                Some(_) => runtime::sim::Recording::Control,
                None => runtime::sim::Recording::Endpoints,
            }),
            ..closed_loop::FlyOptions::default()
        };
        let r = closed_loop::fly_with(mission, &inputs, simulation, g, &options, stream);
        (r, start.elapsed().as_secs_f64())
    });
    let mut record = closed_loop::record_of(
        campaign,
        simulation,
        &guidance,
        flight.as_ref().map(|(r, s)| (r, *s)),
    );
    if let (Some(view), Some((Ok(r), _))) = (side_view, &flight) {
        record.side_view = r
            .positions()
            .map(|p| view.downsampled(&p, fan::SIDE_VIEW_POINTS));
    }
    record
}

pub fn merge(args: MergeArgs) -> u8 {
    let merged = match campaign::merge(&args.dirs) {
        Ok(m) => m,
        Err(e) => return cli_error(e),
    };
    let summary = match campaign::write_merged(&args.out, &merged) {
        Ok(s) => s,
        Err(e @ CampaignError::AlreadyExists { .. }) => return cli_error(e),
        Err(e) => return cli_error(e),
    };
    if let Err(e) = runtime::plot_campaign::plot_campaign(
        &args.out,
        &summary,
        &merged.records,
        merged.manifest.fan_reference.as_deref(),
    ) {
        print_error(format!("plots: {e}"));
    }
    let text = format!(
        "merged {} shards of campaign {}: {} runs, {} succeeded; summary in {}\n",
        merged.sources.len(),
        merged.manifest.campaign,
        merged.records.len(),
        summary.success.count,
        args.out.join(campaign::SUMMARY_FILE).display()
    );
    match write_stdout(&text) {
        Ok(()) => EXIT_OK,
        Err(e) => e.exit_code(EXIT_OK),
    }
}
