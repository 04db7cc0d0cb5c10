//! `--shard K/N`: which runs one process of a split campaign computes.
//!
//! Shard K of N (1-based, 1 ≤ K ≤ N) holds the contiguous block of run indices
//!
//! ```text
//!   ⌊(K − 1)·runs / N⌋  ..  ⌊K·runs / N⌋        (half-open)
//! ```
//!
//! so the N shards partition `0..runs` exactly, in order, with sizes that differ by at most one
//! (more shards than runs leaves some empty, which is allowed: a job array may be wider than
//! the campaign). Because every run's random stream depends only on (seed, run index), the
//! records of shard K are the records the unsharded campaign computes for those indices.
//! A Slurm array task passes `--shard $((SLURM_ARRAY_TASK_ID))/$SLURM_ARRAY_TASK_COUNT` (with
//! `--array=1-N`); a Kubernetes indexed Job `$((JOB_COMPLETION_INDEX + 1))/N`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Shard `index` of `count` (1-based). [`Shard::WHOLE`] (1/1) is an unsharded campaign.
/// Serialized as the text `"K/N"`, validated when read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct Shard {
    index: u32,
    count: u32,
}

/// A `--shard` value that is not `K/N` with 1 ≤ K ≤ N.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ShardError {
    /// Not of the form `K/N` with two whole numbers.
    Syntax { text: String },
    /// N = 0.
    NoShards,
    /// K = 0 or K > N (`3/2`).
    OutOfRange { index: u32, count: u32 },
}

impl fmt::Display for ShardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShardError::Syntax { text } => {
                write!(f, "`{text}` is not a shard: expected K/N, e.g. 2/8")
            }
            ShardError::NoShards => f.write_str("a campaign split into 0 shards has no shard"),
            ShardError::OutOfRange { index, count } => write!(
                f,
                "shard {index}/{count} does not exist: K must be in 1..={count}"
            ),
        }
    }
}

impl std::error::Error for ShardError {}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    pub fn new(index: u32, count: u32) -> Result<Shard, ShardError> {
        if count == 0 {
            Err(ShardError::NoShards)
        } else if index == 0 || index > count {
            Err(ShardError::OutOfRange { index, count })
        } else {
            Ok(Shard { index, count })
        }
    }

    /// K, 1-based.
    pub fn index(self) -> u32 {
        self.index
    }

    /// N.
    pub fn count(self) -> u32 {
        self.count
    }

    /// The run indices of this shard of a campaign of `runs` runs.
    pub fn runs(self, runs: u64) -> Range<u64> {
        let at = |k: u32| ((k as u128 * runs as u128) / self.count as u128) as u64;
        at(self.index - 1)..at(self.index)
    }
}

impl FromStr for Shard {
    type Err = ShardError;

    fn from_str(text: &str) -> Result<Shard, ShardError> {
        let syntax = || ShardError::Syntax {
            text: text.to_string(),
        };
        let (k, n) = text.trim().split_once('/').ok_or_else(syntax)?;
        let num = |s: &str| {
            let s = s.trim();
            if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
                return Err(syntax());
            }
            s.parse::<u32>().map_err(|_| syntax())
        };
        Shard::new(num(k)?, num(n)?)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl From<Shard> for String {
    fn from(s: Shard) -> String {
        s.to_string()
    }
}

impl TryFrom<String> for Shard {
    type Error = ShardError;

    fn try_from(s: String) -> Result<Shard, ShardError> {
        s.parse()
    }
}

impl Default for Shard {
    fn default() -> Shard {
        Shard::WHOLE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_validate() {
        assert_eq!("2/8".parse::<Shard>(), Shard::new(2, 8));
        assert_eq!(" 1 / 1 ".parse::<Shard>(), Ok(Shard::WHOLE));
        assert_eq!(
            "3/2".parse::<Shard>(),
            Err(ShardError::OutOfRange { index: 3, count: 2 })
        );
        assert_eq!(
            "0/4".parse::<Shard>(),
            Err(ShardError::OutOfRange { index: 0, count: 4 })
        );
        assert_eq!("1/0".parse::<Shard>(), Err(ShardError::NoShards));
        for bad in [
            "",
            "2",
            "2/",
            "/2",
            "a/b",
            "-1/2",
            "1/2/3",
            "+1/2",
            "99999999999/2",
        ] {
            assert!(
                matches!(bad.parse::<Shard>(), Err(ShardError::Syntax { .. })),
                "{bad}"
            );
        }
        assert_eq!(Shard::new(2, 8).unwrap().to_string(), "2/8");
    }

    #[test]
    fn shards_partition_the_runs() {
        for runs in [0u64, 1, 7, 10, 500, 100_003] {
            for count in [1u32, 2, 3, 4, 7, 16, 600] {
                let mut next = 0;
                let mut sizes = Vec::new();
                for k in 1..=count {
                    let r = Shard::new(k, count).unwrap().runs(runs);
                    assert_eq!(r.start, next, "runs {runs} shard {k}/{count}");
                    sizes.push(r.end - r.start);
                    next = r.end;
                }
                assert_eq!(next, runs);
                let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(hi - lo <= 1, "runs {runs} count {count}: {sizes:?}");
            }
        }
        assert_eq!(Shard::new(2, 4).unwrap().runs(10), 2..5);
        assert_eq!(
            Shard::new(4, 4).unwrap().runs(u64::MAX),
            (3 * (u64::MAX / 4) + 2)..u64::MAX
        );
    }
}
