//! `descent merge`: shard directories of one campaign → one directory whose `summary.json` is
//! byte-identical to the unsharded campaign's.
//!
//! The shards must be of one campaign (every manifest field but the shard equal: campaign,
//! mission hash, generator, seed, runs, summary options, extra), of one split (same N), each
//! given once, all N present, and complete (every run of each shard has a record). The
//! records are sorted by run index, so the summary sums in the same order as the unsharded
//! campaign's.

use super::error::CampaignError;
use super::manifest::{write_atomic, Manifest, RECORDS_FILE, SUMMARY_FILE, TIMING_FILE};
use super::record::Record;
use super::runner::{check_records, read_records};
use super::shard::Shard;
use super::summary::{Execution, Summary, TimingSummary};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How many missing run indices an error lists.
const LIST: usize = 10;

/// Shards merged in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// The campaign's manifest with `shard` = 1/1.
    pub manifest: Manifest,
    /// All records, sorted by run index.
    pub records: Vec<Record>,
    /// The inputs, in shard order.
    pub sources: Vec<(PathBuf, Shard)>,
}

/// A directory's manifest and records (sorted by run), checked against each other. A torn last
/// line is left out (its run counts as missing).
pub fn load(dir: &Path) -> Result<(Manifest, Vec<Record>), CampaignError> {
    let manifest = Manifest::read(dir)?;
    let path = dir.join(RECORDS_FILE);
    let mut records = read_records(&path)?.records;
    check_records(&manifest, &records, &path)?;
    records.sort_by_key(|r| r.run);
    Ok((manifest, records))
}

/// The planned runs of `manifest` without a record in `records` (sorted by run).
fn missing_runs(manifest: &Manifest, records: &[Record]) -> Result<(), CampaignError> {
    let planned = manifest.planned_runs();
    let count = planned - records.len() as u64;
    if count == 0 {
        return Ok(());
    }
    let mut have = records.iter().map(|r| r.run).peekable();
    let mut first = Vec::new();
    for run in manifest.run_range() {
        if have.peek() == Some(&run) {
            have.next();
        } else {
            first.push(run);
            if first.len() == LIST {
                break;
            }
        }
    }
    Err(CampaignError::MissingRuns { count, first })
}

/// Merge shard directories (any order).
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, CampaignError> {
    let Some(first_dir) = dirs.first() else {
        return Err(CampaignError::NoShards);
    };
    let mut loaded = Vec::with_capacity(dirs.len());
    let mut by_shard: BTreeMap<u32, PathBuf> = BTreeMap::new();
    let first = Manifest::read(first_dir)?;
    for dir in dirs {
        let (m, records) = load(dir)?;
        first.check_same(&m, false, dir)?;
        if m.shard.count() != first.shard.count() {
            return Err(CampaignError::Mismatch {
                field: "shard count",
                expected: first.shard.count().to_string(),
                found: m.shard.count().to_string(),
                path: dir.clone(),
            });
        }
        if let Some(other) = by_shard.insert(m.shard.index(), dir.clone()) {
            return Err(CampaignError::DuplicateShard {
                shard: m.shard.to_string(),
                paths: [other, dir.clone()],
            });
        }
        loaded.push((dir.clone(), m, records));
    }
    let count = first.shard.count();
    let absent: Vec<u32> = (1..=count).filter(|k| !by_shard.contains_key(k)).collect();
    if !absent.is_empty() {
        return Err(CampaignError::MissingShards {
            count,
            missing: absent,
        });
    }
    loaded.sort_by_key(|(_, m, _)| m.shard.index());
    let mut records = Vec::new();
    let mut sources = Vec::with_capacity(loaded.len());
    for (dir, m, shard_records) in loaded {
        missing_runs(&m, &shard_records)?;
        sources.push((dir, m.shard));
        records.extend(shard_records);
    }
    // Shards are contiguous and in order, each sorted: the concatenation is sorted.
    let manifest = Manifest {
        shard: Shard::WHOLE,
        ..first
    };
    Ok(Merged {
        manifest,
        records,
        sources,
    })
}

impl Merged {
    pub fn summary(&self) -> Summary {
        Summary::compute(&self.manifest, &self.records)
    }
}

/// Write `summary.json` and `timing.json` of `records` into `dir`; returns the summary.
pub fn write_summaries(
    dir: &Path,
    manifest: &Manifest,
    records: &[Record],
    execution: Option<Execution>,
) -> Result<Summary, CampaignError> {
    let summary = Summary::compute(manifest, records);
    write_atomic(&dir.join(SUMMARY_FILE), summary.to_json().as_bytes())?;
    let timing = TimingSummary::compute(records, execution);
    write_atomic(&dir.join(TIMING_FILE), timing.to_json().as_bytes())?;
    Ok(summary)
}

/// Write a merge into `out` (created if needed; refused if it holds a campaign already):
/// manifest (1/1), all records sorted by run, `summary.json`, `timing.json`.
pub fn write_merged(out: &Path, merged: &Merged) -> Result<Summary, CampaignError> {
    let manifest_path = out.join(super::manifest::MANIFEST_FILE);
    for p in [&manifest_path, &out.join(RECORDS_FILE)] {
        if p.try_exists().map_err(|e| CampaignError::io(p, &e))? {
            return Err(CampaignError::AlreadyExists {
                path: out.to_path_buf(),
            });
        }
    }
    std::fs::create_dir_all(out).map_err(|e| CampaignError::io(out, &e))?;
    let mut text = String::new();
    for r in &merged.records {
        text.push_str(&r.to_line().map_err(|e| CampaignError::Io {
            path: out.join(RECORDS_FILE),
            kind: std::io::ErrorKind::Other,
            message: e.to_string(),
        })?);
    }
    write_atomic(&out.join(RECORDS_FILE), text.as_bytes())?;
    merged.manifest.write(out)?;
    write_summaries(out, &merged.manifest, &merged.records, None)
}
