//! The campaign runner: runs in parallel (rayon), one record per run appended to a JSON-lines
//! file and flushed as it finishes, results independent of the thread count.
//!
//! - [`run_to_writer`] runs a list of run indices into any writer.
//! - [`run_campaign`] runs a campaign directory (manifest, records, resume).
//!
//! Each run's closure gets the run index and the run's [`Stream`] (seed, run, [`Purpose::RUN`]);
//! it may take more streams with [`Stream::sibling`]. Its record's `run`, `seed` and
//! `timing.total_s` are set by the runner. A closure that panics yields a record with status
//! `panicked` (the message in `extra.panic`), so no run is silently lost; the panic hook still
//! prints the message on stderr.
//!
//! Interruption: every record is written with one `write_all` and flushed, so a campaign killed
//! at any point leaves its completed records readable (the kernel holds them; a power cut is
//! not covered). A torn last line is ignored on reading and cut off by a resume. For a clean
//! Ctrl-C, set [`RunOptions::cancel`] from a signal handler: runs not yet started are skipped,
//! started ones finish and are written.

use super::error::CampaignError;
use super::manifest::{Manifest, MANIFEST_FILE, RECORDS_FILE, SUMMARY_FILE, TIMING_FILE};
use super::record::Record;
use super::stream::{Purpose, Stream};
use super::summary::Execution;
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

/// Where a campaign reports as runs finish: after each record is written, in the order they
/// finish. `done`, `total` and `failures` include the records a resume found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub done: u64,
    pub total: u64,
    /// Records without success so far.
    pub failures: u64,
    /// The run that just finished.
    pub run: u64,
    pub success: bool,
    /// Seconds since this execution started.
    pub elapsed_s: f64,
}

/// How to run.
#[derive(Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Worker threads; `None` is rayon's default (`RAYON_NUM_THREADS`, else one per core).
    pub jobs: Option<usize>,
    /// Called after every record is written (from worker threads, one call at a time).
    pub progress: Option<&'a (dyn Fn(&Progress) + Sync)>,
    /// Set to stop starting runs (Ctrl-C).
    pub cancel: Option<&'a AtomicBool>,
}

/// What [`run_to_writer`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// The records written, sorted by run index.
    pub records: Vec<Record>,
    /// Some runs were skipped because `cancel` was set.
    pub cancelled: bool,
    pub execution: Execution,
}

struct Shared<W> {
    writer: W,
    records: Vec<Record>,
    failures: u64,
    write_s: f64,
    error: Option<io::Error>,
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-text payload".into()
    }
}

fn pool(jobs: Option<usize>) -> Result<rayon::ThreadPool, CampaignError> {
    if jobs == Some(0) {
        return Err(CampaignError::BadOption {
            what: "jobs must be at least 1".into(),
        });
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(|e| CampaignError::Threads(e.to_string()))
}

/// Run `runs` (distinct indices, any order) of the campaign with master `seed`, appending one
/// JSON line per record to `writer` as each finishes, flushed. The returned records are
/// sorted by run; with a deterministic closure they do not depend on `options.jobs`. I/O
/// errors stop the campaign (runs in flight finish but are not written) and are returned with
/// an empty path: the caller knows what the writer is.
pub fn run_to_writer<W, F>(
    seed: u64,
    runs: &[u64],
    writer: W,
    options: &RunOptions<'_>,
    f: F,
) -> Result<RunOutcome, CampaignError>
where
    W: Write + Send,
    F: Fn(u64, &mut Stream) -> Record + Sync,
{
    run_counted(seed, runs, writer, options, (0, 0, runs.len() as u64), f)
}

/// `run_to_writer` with progress counts starting at (`done`, `failures`) of `total`.
fn run_counted<W, F>(
    seed: u64,
    runs: &[u64],
    writer: W,
    options: &RunOptions<'_>,
    (done0, failures0, total): (u64, u64, u64),
    f: F,
) -> Result<RunOutcome, CampaignError>
where
    W: Write + Send,
    F: Fn(u64, &mut Stream) -> Record + Sync,
{
    let mut seen = BTreeSet::new();
    for &r in runs {
        if !seen.insert(r) {
            return Err(CampaignError::DuplicateRun {
                run: r,
                path: PathBuf::new(),
            });
        }
    }
    let pool = pool(options.jobs)?;
    let jobs = pool.current_num_threads();
    let start = Instant::now();
    let shared = Mutex::new(Shared {
        writer,
        records: Vec::with_capacity(runs.len()),
        failures: failures0,
        write_s: 0.0,
        error: None,
    });
    let stop = AtomicBool::new(false);
    let cancelled = AtomicBool::new(false);
    let cancel = options.cancel;
    pool.install(|| {
        runs.par_iter().with_max_len(1).for_each(|&run| {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                cancelled.store(true, Ordering::Relaxed);
                return;
            }
            let mut stream = Stream::new(seed, run, Purpose::RUN);
            let t0 = Instant::now();
            let mut record = catch_unwind(AssertUnwindSafe(|| f(run, &mut stream)))
                .unwrap_or_else(|p| Record::panicked(&panic_message(p.as_ref())));
            record.timing.total_s = Some(t0.elapsed().as_secs_f64());
            record.run = run;
            record.seed = seed;
            record.normalize();
            let t1 = Instant::now();
            let line = record.to_line().map_err(io::Error::other);
            let mut g = shared.lock().unwrap_or_else(PoisonError::into_inner);
            if g.error.is_some() {
                return;
            }
            let written = line.and_then(|l| {
                g.writer.write_all(l.as_bytes())?;
                g.writer.flush()
            });
            if let Err(e) = written {
                g.error = Some(e);
                stop.store(true, Ordering::Relaxed);
                return;
            }
            g.write_s += t1.elapsed().as_secs_f64();
            if !record.success {
                g.failures += 1;
            }
            let progress = Progress {
                done: done0 + g.records.len() as u64 + 1,
                total,
                failures: g.failures,
                run,
                success: record.success,
                elapsed_s: start.elapsed().as_secs_f64(),
            };
            g.records.push(record);
            if let Some(p) = options.progress {
                p(&progress);
            }
        });
    });
    let wall_s = start.elapsed().as_secs_f64();
    let g = shared.into_inner().unwrap_or_else(PoisonError::into_inner);
    if let Some(e) = g.error {
        return Err(CampaignError::io(PathBuf::new(), &e));
    }
    let mut records = g.records;
    records.sort_by_key(|r| r.run);
    let n = records.len() as u64;
    Ok(RunOutcome {
        records,
        cancelled: cancelled.load(Ordering::Relaxed),
        execution: Execution {
            jobs,
            runs: n,
            wall_s,
            runs_per_s: (wall_s > 0.0 && n > 0).then(|| n as f64 / wall_s),
            write_s: g.write_s,
            write_s_per_run: (n > 0).then(|| g.write_s / n as f64),
        },
    })
}

/// The records of a JSON-lines file.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordsFile {
    /// In file order.
    pub records: Vec<Record>,
    /// Bytes of the complete lines (where a resume cuts the file).
    pub complete_len: u64,
    /// The file ended in a line without its newline (a write interrupted): ignored.
    pub torn_tail: bool,
}

/// Read a records file; a missing file reads as empty. Blank lines are skipped; a complete
/// line that is not a record is an error with its line number.
pub fn read_records(path: &Path) -> Result<RecordsFile, CampaignError> {
    let bytes = match fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(CampaignError::io(path, &e)),
    };
    let complete_len = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut records = Vec::new();
    for (i, line) in bytes[..complete_len].split(|&b| b == b'\n').enumerate() {
        if line.iter().all(|b| b.is_ascii_whitespace()) {
            continue;
        }
        let r: Record = serde_json::from_slice(line).map_err(|e| CampaignError::Parse {
            path: path.to_path_buf(),
            line: i + 1,
            message: e.to_string(),
        })?;
        records.push(r);
    }
    Ok(RecordsFile {
        records,
        complete_len: complete_len as u64,
        torn_tail: complete_len < bytes.len(),
    })
}

/// Records of one directory checked against its manifest: every run in its shard, none twice,
/// the campaign's seed.
pub(crate) fn check_records(
    manifest: &Manifest,
    records: &[Record],
    path: &Path,
) -> Result<(), CampaignError> {
    let range = manifest.run_range();
    let mut seen = BTreeSet::new();
    for r in records {
        if !range.contains(&r.run) {
            return Err(CampaignError::RunOutsideShard {
                run: r.run,
                shard: manifest.shard.to_string(),
                path: path.to_path_buf(),
            });
        }
        if r.seed != manifest.seed {
            return Err(CampaignError::Mismatch {
                field: "seed",
                expected: manifest.seed.to_string(),
                found: format!("{} (run {})", r.seed, r.run),
                path: path.to_path_buf(),
            });
        }
        if !seen.insert(r.run) {
            return Err(CampaignError::DuplicateRun {
                run: r.run,
                path: path.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// What to do with a directory that may hold a campaign already.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenMode {
    /// Refuse a directory with a manifest or records in it.
    New,
    /// Keep the records there (same manifest required) and run only the missing runs; an
    /// empty directory starts afresh.
    Resume,
    /// Remove the campaign files there (manifest, records, summary, timing) and start afresh.
    Overwrite,
}

/// What [`run_campaign`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignOutcome {
    /// Every record of the directory (resumed and new), sorted by run index.
    pub records: Vec<Record>,
    /// Records found from an earlier execution.
    pub resumed: u64,
    /// Runs this execution computed.
    pub ran: u64,
    pub cancelled: bool,
    /// Planned runs without a record (cancelled or failed writes).
    pub missing: u64,
    pub execution: Execution,
}

/// Run the campaign of `manifest` into `dir`: write the manifest, append records to
/// `records.jsonl` as runs finish, and return all of the directory's records. Bad options
/// and a directory in the way are errors before anything is written. Summaries and plots are
/// the caller's next step ([`super::write_summaries`], `plot_campaign`).
pub fn run_campaign<F>(
    dir: &Path,
    manifest: &Manifest,
    mode: OpenMode,
    options: &RunOptions<'_>,
    f: F,
) -> Result<CampaignOutcome, CampaignError>
where
    F: Fn(u64, &mut Stream) -> Record + Sync,
{
    manifest.validate()?;
    if options.jobs == Some(0) {
        return Err(CampaignError::BadOption {
            what: "jobs must be at least 1".into(),
        });
    }
    let manifest_path = dir.join(MANIFEST_FILE);
    let records_path = dir.join(RECORDS_FILE);
    let exists = |p: &Path| p.try_exists().map_err(|e| CampaignError::io(p, &e));
    let has_manifest = exists(&manifest_path)?;
    let has_records = exists(&records_path)?;
    let mut existing = Vec::new();
    match mode {
        OpenMode::New if has_manifest || has_records => {
            return Err(CampaignError::AlreadyExists {
                path: dir.to_path_buf(),
            })
        }
        OpenMode::Resume if has_manifest => {
            let found = Manifest::read(dir)?;
            manifest.check_same(&found, true, &manifest_path)?;
            let file = read_records(&records_path)?;
            check_records(manifest, &file.records, &records_path)?;
            if file.torn_tail {
                let f = OpenOptions::new()
                    .write(true)
                    .open(&records_path)
                    .map_err(|e| CampaignError::io(&records_path, &e))?;
                f.set_len(file.complete_len)
                    .map_err(|e| CampaignError::io(&records_path, &e))?;
            }
            existing = file.records;
        }
        OpenMode::Resume if has_records => {
            return Err(CampaignError::NotACampaign {
                path: dir.to_path_buf(),
            })
        }
        OpenMode::Overwrite => {
            for name in [MANIFEST_FILE, RECORDS_FILE, SUMMARY_FILE, TIMING_FILE] {
                let p = dir.join(name);
                match fs::remove_file(&p) {
                    Ok(()) => {}
                    Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                    Err(e) => return Err(CampaignError::io(&p, &e)),
                }
            }
        }
        OpenMode::New | OpenMode::Resume => {}
    }
    fs::create_dir_all(dir).map_err(|e| CampaignError::io(dir, &e))?;
    if existing.is_empty() && !(mode == OpenMode::Resume && has_manifest) {
        manifest.write(dir)?;
    }
    let done: BTreeSet<u64> = existing.iter().map(|r| r.run).collect();
    let todo: Vec<u64> = manifest.run_range().filter(|r| !done.contains(r)).collect();
    let file: File = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&records_path)
        .map_err(|e| CampaignError::io(&records_path, &e))?;
    let failures0 = existing.iter().filter(|r| !r.success).count() as u64;
    let counts = (existing.len() as u64, failures0, manifest.planned_runs());
    let outcome = run_counted(
        manifest.seed,
        &todo,
        io::BufWriter::new(file),
        options,
        counts,
        f,
    )
    .map_err(|e| match e {
        CampaignError::Io { kind, message, .. } => CampaignError::Io {
            path: records_path.clone(),
            kind,
            message,
        },
        other => other,
    })?;
    let resumed = existing.len() as u64;
    let ran = outcome.records.len() as u64;
    let mut records = existing;
    records.extend(outcome.records);
    records.sort_by_key(|r| r.run);
    Ok(CampaignOutcome {
        missing: manifest.planned_runs() - records.len() as u64,
        records,
        resumed,
        ran,
        cancelled: outcome.cancelled,
        execution: outcome.execution,
    })
}
