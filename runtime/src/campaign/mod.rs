//! Monte Carlo campaigns: random streams, dispersions, per-run records, the parallel runner,
//! shards, summaries and merges (issue 13 items 2–3). Compiler-free: the language and the CLI
//! (`descent campaign`, `descent merge`) build on this.
//!
//! # How the pieces fit
//!
//! ```text
//!   DistSpec ──resolve(nominal)──► Distribution ──sample(&mut Stream)──► draw
//!   Dispersion { name, Distribution } ──draw_all(&dispersions, &run_stream)──► Record::draws
//!   Manifest (campaign, mission hash, seed, runs, shard, options)
//!      │
//!   run_campaign(dir, &manifest, OpenMode, &RunOptions, |run, stream| -> Record)
//!      │   records.jsonl appended + flushed per run; resume runs only the missing ones
//!      ▼
//!   write_summaries(dir, &manifest, &records, Some(execution))   summary.json + timing.json
//!   plot_campaign::…                                               SVGs (the fan from the
//!                                  side views of the runs `fan::in_fan` picks, in their records)
//!   merge(&[dirs]) ──► write_merged(out, &merged)                  same summary.json bytes
//! ```
//!
//! # Determinism
//!
//! A run's draws come only from streams of (master seed, run index, purpose) ([`Stream`]), and
//! its record's results only from the closure; the runner sorts records by run index and the
//! summary sums in that order, with platform-independent math. So `summary.json` is the same
//! bytes for any `jobs`, any shard split merged, and any interruption resumed — provided the
//! closure is a deterministic function of (run, stream) (one solver thread, no clocks in the
//! results). Times are measured, not computed: they live in `timing.json`, never in the
//! summary. `records.jsonl` is in completion order (sort by `run` to compare files).

mod dist;
mod error;
pub mod fan;
mod manifest;
mod merge;
mod record;
mod runner;
mod shard;
pub mod stats;
mod stream;
mod summary;

pub use dist::{draw_all, Dispersion, DistError, DistSpec, Distribution, Param, Quantity};
pub use error::CampaignError;
pub use manifest::{
    write_atomic, Manifest, MANIFEST_FILE, MANIFEST_FORMAT, RECORDS_FILE, SUMMARY_FILE, TIMING_FILE,
};
pub use merge::{load, merge, write_merged, write_summaries, Merged};
pub use record::{status, Miss, Record, RunTiming};
pub use runner::{
    read_records, run_campaign, run_to_writer, CampaignOutcome, OpenMode, Progress, RecordsFile,
    RunOptions, RunOutcome,
};
pub use shard::{Shard, ShardError};
pub use stats::{Ellipse, Stats};
pub use stream::{Purpose, Stream};
pub use summary::{
    Execution, FuelSummary, MarginStats, MissSummary, RunsNeeded, SolverFailures, SuccessSummary,
    Summary, SummaryOptions, TimingSummary, SUCCESS_TARGETS, SUMMARY_FORMAT,
};
