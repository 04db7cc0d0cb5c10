//! `summary.json`: the campaign's statistics, a pure function of its manifest and its
//! records' results (never of timing, thread count, sharding or completion order), written as
//! deterministic bytes. Measured times go to `timing.json` ([`TimingSummary`]): they differ
//! between executions, so they cannot be part of a summary that merged shards must reproduce
//! byte for byte.
//!
//! Conventions (refs/closed-loop.md): miss statistics over the runs with a touchdown point;
//! CEP50 is the median radial miss; landing ellipses at 99 % (Mars practice) and at 3σ, from
//! the sample covariance of the horizontal touchdown error, assuming a 2-D normal for the
//! probability content (`inside_99` reports the observed fraction as a check); propellant
//! p50/p99 and the margin left at p99 against the capacity; success as a count with a
//! one-sided Clopper–Pearson lower bound and the zero-failure run counts. Percentiles:
//! Hyndman & Fan definition 7 (see [`super::stats`]).

use super::manifest::Manifest;
use super::record::Record;
use super::stats::{self, Ellipse, Stats};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Version tag of the summary layout.
pub const SUMMARY_FORMAT: &str = "descent-campaign-summary/1";

/// What a summary needs beyond the records; kept in the manifest so a merge reproduces it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryOptions {
    /// Propellant available, kg: gives the margin at p99 and the count of runs over it.
    #[serde(default)]
    pub fuel_capacity: Option<f64>,
    /// Confidence C of the success lower bound (default 0.9).
    #[serde(default = "default_confidence")]
    pub confidence: f64,
}

fn default_confidence() -> f64 {
    0.9
}

impl Default for SummaryOptions {
    fn default() -> SummaryOptions {
        SummaryOptions {
            fuel_capacity: None,
            confidence: default_confidence(),
        }
    }
}

/// Success probabilities the zero-failure statement quotes: 99 % and 3σ (two-sided normal,
/// 0.9973).
pub const SUCCESS_TARGETS: [(f64, &str); 2] = [(0.99, "99 %"), (0.9973, "3σ")];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub format: String,
    pub campaign: String,
    pub mission_hash: String,
    pub seed: u64,
    /// Runs the manifest asks for (its shard's, for a shard).
    pub runs_planned: u64,
    /// Records summarized.
    pub n: u64,
    /// Planned runs without a record (an interrupted campaign), counted.
    pub runs_missing: u64,
    /// Records per status word.
    pub statuses: BTreeMap<String, u64>,
    pub success: SuccessSummary,
    pub solver_failures: SolverFailures,
    pub miss: Option<MissSummary>,
    pub fuel: Option<FuelSummary>,
    /// ‖v‖ at touchdown, m/s.
    pub touchdown_speed: Option<Stats>,
    /// Tilt at touchdown, rad.
    pub tilt: Option<Stats>,
    /// Per margin name: the low tail (what decides whether a constraint held).
    pub margins: BTreeMap<String, MarginStats>,
    pub percentiles: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SuccessSummary {
    pub count: u64,
    pub failures: u64,
    pub fraction: Option<f64>,
    pub confidence: f64,
    /// One-sided Clopper–Pearson lower bound on P(success) at `confidence`.
    pub lower_bound: Option<f64>,
    /// For each quoted target p: runs that zero failures need to support "≥ p at C".
    pub zero_failure_runs: Vec<RunsNeeded>,
    /// The claim in words.
    pub statement: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunsNeeded {
    pub p: f64,
    pub label: String,
    pub runs: u64,
    /// Whether this campaign's record supports the claim (zero failures and n ≥ runs).
    pub supported: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverFailures {
    /// Runs with at least one failed guidance solve.
    pub runs: u64,
    /// Failed solves over all runs.
    pub total: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissSummary {
    /// Radial (horizontal) miss, m: mean, σ, p50 (= CEP50), p90, p95, p99, max.
    pub radial: Stats,
    /// Median radial miss, m (circular error probable).
    pub cep50: f64,
    /// Mean horizontal touchdown error per axis, m.
    pub mean: [f64; 2],
    /// Sample covariance of the horizontal touchdown error, m².
    pub covariance: Option<[[f64; 2]; 2]>,
    pub ellipse_99: Option<Ellipse>,
    pub ellipse_3sigma: Option<Ellipse>,
    /// Observed fraction of touchdown points inside `ellipse_99`.
    pub inside_99: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FuelSummary {
    /// Propellant used, kg.
    pub used: Stats,
    pub capacity: Option<f64>,
    /// capacity − p99, kg (negative: more than 1 % of runs need more than there is).
    pub margin_at_p99: Option<f64>,
    /// Runs that used more than the capacity.
    pub over_capacity: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarginStats {
    pub count: u64,
    pub missing: u64,
    pub min: f64,
    pub p01: f64,
    pub p50: f64,
    /// Runs with a negative margin (the constraint was violated).
    pub violated: u64,
    /// `violated / count`: the fraction of the runs with this margin that violated it.
    pub violated_fraction: f64,
}

const PERCENTILE_NOTE: &str = "Hyndman & Fan (1996) definition 7 (numpy/R default): \
     h = (n-1)p, linear between the order statistics at floor(h) and floor(h)+1";

impl Summary {
    /// The summary of `records` under `manifest` (records in any order: they are sorted by run
    /// index first, and every sum runs in that order).
    pub fn compute(manifest: &Manifest, records: &[Record]) -> Summary {
        let mut sorted: Vec<&Record> = records.iter().collect();
        sorted.sort_by_key(|r| r.run);
        let n = sorted.len() as u64;
        let planned = manifest.planned_runs();
        let mut tally: BTreeMap<&str, u64> = BTreeMap::new();
        for r in &sorted {
            *tally.entry(r.status.as_str()).or_insert(0) += 1;
        }
        let statuses = tally.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        let opt = |f: &dyn Fn(&Record) -> Option<f64>| -> (Vec<f64>, u64) {
            let v: Vec<f64> = sorted.iter().filter_map(|r| f(r)).collect();
            let missing = n - v.len() as u64;
            (v, missing)
        };
        let stats_of = |f: &dyn Fn(&Record) -> Option<f64>| {
            let (v, missing) = opt(f);
            Stats::of(&v, missing)
        };

        let successes = sorted.iter().filter(|r| r.success).count() as u64;
        let success = success_summary(successes, n, manifest.summary.confidence);

        let solver_failures = SolverFailures {
            runs: sorted.iter().filter(|r| r.solver_failures > 0).count() as u64,
            total: sorted.iter().map(|r| r.solver_failures as u64).sum(),
        };

        let miss = {
            let points: Vec<[f64; 2]> = sorted
                .iter()
                .filter_map(|r| r.miss)
                .filter(|m| m.radial.is_finite() && m.axes.iter().all(|a| a.is_finite()))
                .map(|m| m.axes)
                .collect();
            let radial: Vec<f64> = sorted
                .iter()
                .filter_map(|r| r.miss)
                .filter(|m| m.radial.is_finite() && m.axes.iter().all(|a| a.is_finite()))
                .map(|m| m.radial)
                .collect();
            let missing = n - radial.len() as u64;
            Stats::of(&radial, missing).map(|radial| {
                let cov = stats::covariance2(&points);
                let mean = match cov {
                    Some((m, _)) => m,
                    None => points.first().copied().unwrap_or([0.0; 2]),
                };
                let e99 = cov.map(|(m, c)| Ellipse::at_probability(m, c, 0.99));
                let e3 = cov.map(|(m, c)| Ellipse::of_covariance(m, c, 3.0));
                let inside = e99.as_ref().and_then(|e| {
                    (e.semi_minor > 0.0).then(|| {
                        points.iter().filter(|p| e.contains(**p)).count() as f64
                            / points.len() as f64
                    })
                });
                MissSummary {
                    cep50: radial.p50,
                    radial,
                    mean,
                    covariance: cov.map(|(_, c)| c),
                    ellipse_99: e99,
                    ellipse_3sigma: e3,
                    inside_99: inside,
                }
            })
        };

        let fuel = stats_of(&|r| r.fuel).map(|used| {
            let cap = manifest.summary.fuel_capacity;
            FuelSummary {
                margin_at_p99: cap.map(|c| c - used.p99),
                over_capacity: cap.map(|c| {
                    sorted
                        .iter()
                        .filter(|r| r.fuel.is_some_and(|f| f > c))
                        .count() as u64
                }),
                capacity: cap,
                used,
            }
        });

        let names: std::collections::BTreeSet<&String> =
            sorted.iter().flat_map(|r| r.margins.keys()).collect();
        let margins = names
            .into_iter()
            .filter_map(|name| {
                let (v, missing) = opt(&|r| r.margins.get(name).copied());
                let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
                let missing = missing + (v.len() - finite.len()) as u64;
                let mut s = finite.clone();
                s.sort_by(f64::total_cmp);
                Some((
                    name.clone(),
                    MarginStats {
                        count: s.len() as u64,
                        missing,
                        min: *s.first()?,
                        p01: stats::percentile(&s, 0.01)?,
                        p50: stats::percentile(&s, 0.5)?,
                        violated: s.iter().filter(|x| **x < 0.0).count() as u64,
                        violated_fraction: s.iter().filter(|x| **x < 0.0).count() as f64
                            / s.len() as f64,
                    },
                ))
            })
            .collect();

        Summary {
            format: SUMMARY_FORMAT.into(),
            campaign: manifest.campaign.clone(),
            mission_hash: manifest.mission_hash.clone(),
            seed: manifest.seed,
            runs_planned: planned,
            n,
            runs_missing: planned.saturating_sub(n),
            statuses,
            success,
            solver_failures,
            miss,
            fuel,
            touchdown_speed: stats_of(&|r| r.touchdown_speed),
            tilt: stats_of(&|r| r.tilt),
            margins,
            percentiles: PERCENTILE_NOTE.into(),
        }
    }

    /// The bytes of `summary.json`: pretty JSON with a final newline. Same summary, same bytes.
    pub fn to_json(&self) -> String {
        // A struct of numbers, strings and string-keyed maps always serializes.
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}

fn success_summary(successes: u64, n: u64, confidence: f64) -> SuccessSummary {
    let failures = n - successes;
    let lower = stats::success_lower_bound(successes, n, confidence);
    let zero_failure_runs: Vec<RunsNeeded> = SUCCESS_TARGETS
        .iter()
        .filter_map(|&(p, label)| {
            let runs = stats::zero_failure_runs(p, confidence)?;
            Some(RunsNeeded {
                p,
                label: label.into(),
                runs,
                supported: failures == 0 && n >= runs,
            })
        })
        .collect();
    let bound = match lower {
        Some(p) => format!("P(success) >= {p:.4} at confidence {confidence} (Clopper-Pearson)"),
        None => "no bound (no runs)".into(),
    };
    let statement = if n > 0 && failures == 0 {
        let claims: Vec<String> = zero_failure_runs
            .iter()
            .map(|t| {
                format!(
                    "{} ({}) {} (needs n >= ln(1-C)/ln p = {})",
                    t.label,
                    t.p,
                    if t.supported {
                        "supported"
                    } else {
                        "not supported"
                    },
                    t.runs
                )
            })
            .collect();
        format!(
            "0 failures in {n} runs: {bound}; zero-failure claims at C = {confidence}: {}",
            claims.join(", ")
        )
    } else {
        format!("{failures} failures in {n} runs: {bound}")
    };
    SuccessSummary {
        count: successes,
        failures,
        fraction: (n > 0).then(|| successes as f64 / n as f64),
        confidence,
        lower_bound: lower,
        zero_failure_runs,
        statement,
    }
}

/// `timing.json`: measured times per run (median, p99, max) and, when the runner's outcome is
/// at hand, the campaign's wall time and throughput. Not reproducible by nature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimingSummary {
    pub n: u64,
    pub solve_s: Option<Stats>,
    pub simulate_s: Option<Stats>,
    pub total_s: Option<Stats>,
    /// This execution (absent for a merge or a summary of records read back).
    pub execution: Option<Execution>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Execution {
    pub jobs: usize,
    /// Runs computed by this execution (not the resumed ones).
    pub runs: u64,
    pub wall_s: f64,
    pub runs_per_s: Option<f64>,
    /// Serializing, writing and flushing records, summed over the runs, s.
    pub write_s: f64,
    pub write_s_per_run: Option<f64>,
}

impl TimingSummary {
    pub fn compute(records: &[Record], execution: Option<Execution>) -> TimingSummary {
        let mut sorted: Vec<&Record> = records.iter().collect();
        sorted.sort_by_key(|r| r.run);
        let n = sorted.len() as u64;
        let of = |f: &dyn Fn(&Record) -> Option<f64>| {
            let v: Vec<f64> = sorted.iter().filter_map(|r| f(r)).collect();
            Stats::of(&v, n - v.len() as u64)
        };
        TimingSummary {
            n,
            solve_s: of(&|r| r.timing.solve_s),
            simulate_s: of(&|r| r.timing.simulate_s),
            total_s: of(&|r| r.timing.total_s),
            execution,
        }
    }

    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}
