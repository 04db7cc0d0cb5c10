//! `manifest.json`: what identifies a campaign output directory (and a shard of one), and the
//! file names inside it.
//!
//! ```text
//! out/
//!   manifest.json   this file: campaign, mission hash, generator, seed, runs, shard, options
//!   records.jsonl   one Record per line, appended as runs finish (completion order)
//!   summary.json    Summary: deterministic bytes
//!   timing.json     TimingSummary: measured, not reproducible
//!   *.svg           plots (plot_campaign)
//! ```

use super::error::CampaignError;
use super::shard::Shard;
use super::summary::SummaryOptions;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs;
use std::ops::Range;
use std::path::Path;

pub const MANIFEST_FORMAT: &str = "descent-campaign/1";
pub const MANIFEST_FILE: &str = "manifest.json";
pub const RECORDS_FILE: &str = "records.jsonl";
pub const SUMMARY_FILE: &str = "summary.json";
pub const TIMING_FILE: &str = "timing.json";

/// Identifies a campaign and the part of it a directory holds. Two directories are shards of
/// one campaign when every field but `shard` is equal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// The campaign item's name.
    pub campaign: String,
    /// Hash of the mission file and everything it imports, as the caller computes it (the CLI
    /// uses SHA-256 hex, comparable with `sha256sum`). Opaque here: only compared.
    pub mission_hash: String,
    /// Program and version that computed the runs (`descent 0.1.0`): a different build may
    /// draw or solve differently, so shards of different generators do not merge.
    pub generator: String,
    /// Master seed.
    pub seed: u64,
    /// Runs of the whole campaign (all shards).
    pub runs: u64,
    /// The part of `0..runs` this directory holds.
    pub shard: Shard,
    pub summary: SummaryOptions,
    /// Anything else the caller wants to identify the campaign by (the dispersions as text,
    /// CLI overrides, …): compared like the other fields.
    #[serde(default)]
    pub extra: BTreeMap<String, serde_json::Value>,
    /// The nominal reference's side view (downrange, altitude), m, that the trajectory fan
    /// draws under the runs' (`fan::SideView`): computed before the runs, the same for every
    /// shard, compared like the other fields.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fan_reference: Option<Vec<[f64; 2]>>,
}

impl Manifest {
    /// An unsharded campaign with default summary options; `generator` is this runtime's
    /// crate version until the caller sets its own.
    pub fn new(campaign: &str, mission_hash: &str, seed: u64, runs: u64) -> Manifest {
        Manifest {
            format: MANIFEST_FORMAT.into(),
            campaign: campaign.into(),
            mission_hash: mission_hash.into(),
            generator: concat!("descent-runtime ", env!("CARGO_PKG_VERSION")).into(),
            seed,
            runs,
            shard: Shard::WHOLE,
            summary: SummaryOptions::default(),
            extra: BTreeMap::new(),
            fan_reference: None,
        }
    }

    /// The run indices this directory holds.
    pub fn run_range(&self) -> Range<u64> {
        self.shard.runs(self.runs)
    }

    pub fn planned_runs(&self) -> u64 {
        let r = self.run_range();
        r.end - r.start
    }

    /// Summary options in range: confidence in (0, 1), fuel capacity finite and > 0.
    pub fn validate(&self) -> Result<(), CampaignError> {
        let c = self.summary.confidence;
        if !(c > 0.0 && c < 1.0) {
            return Err(CampaignError::BadOption {
                what: format!("confidence {c} is not in (0, 1)"),
            });
        }
        if let Some(f) = self.summary.fuel_capacity {
            if !(f.is_finite() && f > 0.0) {
                return Err(CampaignError::BadOption {
                    what: format!("fuel capacity {f} kg is not a positive number"),
                });
            }
        }
        Ok(())
    }

    /// The first identifying field in which `other` (read from `path`) differs; the shard is
    /// compared too when `with_shard`.
    pub(crate) fn check_same(
        &self,
        other: &Manifest,
        with_shard: bool,
        path: &Path,
    ) -> Result<(), CampaignError> {
        let fields: [(&'static str, String, String); 9] = [
            ("format", self.format.clone(), other.format.clone()),
            ("campaign", self.campaign.clone(), other.campaign.clone()),
            (
                "mission hash",
                self.mission_hash.clone(),
                other.mission_hash.clone(),
            ),
            ("generator", self.generator.clone(), other.generator.clone()),
            ("seed", self.seed.to_string(), other.seed.to_string()),
            ("runs", self.runs.to_string(), other.runs.to_string()),
            ("summary options", json(&self.summary), json(&other.summary)),
            ("extra", json(&self.extra), json(&other.extra)),
            (
                "fan reference",
                json(&self.fan_reference),
                json(&other.fan_reference),
            ),
        ];
        let shard = with_shard.then(|| ("shard", self.shard.to_string(), other.shard.to_string()));
        for (field, expected, found) in fields.into_iter().chain(shard) {
            if expected != found {
                return Err(CampaignError::Mismatch {
                    field,
                    expected,
                    found,
                    path: path.to_path_buf(),
                });
            }
        }
        Ok(())
    }

    /// Read `dir/manifest.json`.
    pub fn read(dir: &Path) -> Result<Manifest, CampaignError> {
        let path = dir.join(MANIFEST_FILE);
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(CampaignError::NotACampaign {
                    path: dir.to_path_buf(),
                })
            }
            Err(e) => return Err(CampaignError::io(&path, &e)),
        };
        let m: Manifest = serde_json::from_str(&text).map_err(|e| CampaignError::Parse {
            path: path.clone(),
            line: 0,
            message: e.to_string(),
        })?;
        if m.format != MANIFEST_FORMAT {
            return Err(CampaignError::Mismatch {
                field: "format",
                expected: MANIFEST_FORMAT.into(),
                found: m.format,
                path,
            });
        }
        m.validate()?;
        Ok(m)
    }

    /// Write `dir/manifest.json` (through a temporary file and a rename).
    pub fn write(&self, dir: &Path) -> Result<(), CampaignError> {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        write_atomic(&dir.join(MANIFEST_FILE), text.as_bytes())
    }
}

/// Write a whole file through `path.tmp` and a rename, so a reader never sees half of it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CampaignError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    fs::write(&tmp, bytes).map_err(|e| CampaignError::io(&tmp, &e))?;
    fs::rename(&tmp, path).map_err(|e| CampaignError::io(path, &e))
}

/// JSON text of a field, for comparing and reporting it.
fn json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}
