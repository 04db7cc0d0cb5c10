//! Errors of running, resuming and merging campaigns. Each says what and where; none is a
//! panic. (Distribution and shard errors are [`super::DistError`] and [`super::ShardError`]:
//! the checker meets those before anything runs.)

use std::fmt;
use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq)]
pub enum CampaignError {
    /// Reading or writing a file failed.
    Io {
        path: PathBuf,
        kind: std::io::ErrorKind,
        message: String,
    },
    /// A complete line of a records file, or a manifest, is not what we write.
    Parse {
        path: PathBuf,
        /// 1-based line (0 for a whole-file JSON document).
        line: usize,
        message: String,
    },
    /// A new campaign into a directory that already holds one (resume or overwrite it).
    AlreadyExists { path: PathBuf },
    /// A directory without `manifest.json`.
    NotACampaign { path: PathBuf },
    /// Manifests disagree on a field that identifies the campaign: a resume with other
    /// settings, or shards of different campaigns, missions, seeds or run counts.
    Mismatch {
        field: &'static str,
        expected: String,
        found: String,
        path: PathBuf,
    },
    /// The same run index twice (in one records file, across shards, or in a run list).
    DuplicateRun { run: u64, path: PathBuf },
    /// A record of a run that is not in the directory's shard.
    RunOutsideShard {
        run: u64,
        shard: String,
        path: PathBuf,
    },
    /// The same shard given twice to a merge.
    DuplicateShard { shard: String, paths: [PathBuf; 2] },
    /// Shards of the split that a merge was not given.
    MissingShards { count: u32, missing: Vec<u32> },
    /// Planned runs without a record (an unfinished shard): how many and the first few.
    MissingRuns { count: u64, first: Vec<u64> },
    /// A merge of nothing.
    NoShards,
    /// A summary option out of range (confidence outside (0, 1), capacity not positive).
    BadOption { what: String },
    /// The thread pool could not be built.
    Threads(String),
}

impl CampaignError {
    pub(crate) fn io(path: impl Into<PathBuf>, e: &std::io::Error) -> CampaignError {
        CampaignError::Io {
            path: path.into(),
            kind: e.kind(),
            message: e.to_string(),
        }
    }
}

impl fmt::Display for CampaignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CampaignError::Io { path, message, .. } => {
                write!(f, "{}: {message}", path.display())
            }
            CampaignError::Parse {
                path,
                line,
                message,
            } => {
                if *line == 0 {
                    write!(f, "{}: {message}", path.display())
                } else {
                    write!(f, "{}:{line}: {message}", path.display())
                }
            }
            CampaignError::AlreadyExists { path } => write!(
                f,
                "{} already holds a campaign: resume it or overwrite it",
                path.display()
            ),
            CampaignError::NotACampaign { path } => {
                write!(f, "{} holds no campaign manifest", path.display())
            }
            CampaignError::Mismatch {
                field,
                expected,
                found,
                path,
            } => write!(
                f,
                "{}: {field} is {found}, expected {expected} (not the same campaign)",
                path.display()
            ),
            CampaignError::DuplicateRun { run, path } => {
                write!(f, "{}: run {run} appears twice", path.display())
            }
            CampaignError::RunOutsideShard { run, shard, path } => write!(
                f,
                "{}: run {run} does not belong to shard {shard}",
                path.display()
            ),
            CampaignError::DuplicateShard { shard, paths } => write!(
                f,
                "shard {shard} given twice: {} and {}",
                paths[0].display(),
                paths[1].display()
            ),
            CampaignError::MissingShards { count, missing } => {
                let list: Vec<String> = missing.iter().map(|k| format!("{k}/{count}")).collect();
                write!(f, "shards missing from the merge: {}", list.join(", "))
            }
            CampaignError::MissingRuns { count, first } => {
                let list: Vec<String> = first.iter().map(u64::to_string).collect();
                write!(
                    f,
                    "{count} planned runs have no record (first: {}); resume the shard",
                    list.join(", ")
                )
            }
            CampaignError::NoShards => f.write_str("nothing to merge"),
            CampaignError::BadOption { what } => f.write_str(what),
            CampaignError::Threads(m) => write!(f, "thread pool: {m}"),
        }
    }
}

impl std::error::Error for CampaignError {}
