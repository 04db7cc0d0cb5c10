//! The per-run record: one JSON object per line of `records.jsonl`.
//!
//! Units are SI (kg, m, m/s, rad, s). Every key is always written (absent values as `null`,
//! empty maps as `{}`), so the file reads as one table; missing keys read as absent. Example:
//!
//! ```text
//! {"run":17,"seed":1,"status":"optimal","success":true,"draws":{"r0":[2012.5,-3.1,1497.0]},
//!  "fuel":398.7,"miss":{"radial":1.9,"axes":[1.2,-1.5]},"touchdown_speed":0.31,"tilt":0.02,
//!  "margins":{"glide_slope":0.4},"solver_failures":0,
//!  "timing":{"solve_s":0.011,"simulate_s":0.12,"total_s":0.14},"side_view":null,"extra":{}}
//! ```
//!
//! Everything but `timing` is a function of (seed, run index) and the campaign: that is what
//! makes the summary reproducible. Non-finite numbers are written as `null`: optional fields
//! become absent, a non-finite margin reads back as NaN (and summaries count it as missing).

use serde::de::Deserializer;
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Status words the runner itself writes.
pub mod status {
    /// The run's closure panicked: the record keeps the message in `extra.panic`.
    pub const PANICKED: &str = "panicked";
}

/// Landing error in the horizontal plane of the target: `axes` are the two horizontal
/// components (downrange, crossrange — the mission frame's non-up axes, in order) of
/// touchdown point − target, `radial` their norm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Miss {
    pub radial: f64,
    pub axes: [f64; 2],
}

impl Miss {
    /// From the two horizontal components; `radial` = √(x² + y²).
    pub fn horizontal(x: f64, y: f64) -> Miss {
        Miss {
            radial: x.hypot(y),
            axes: [x, y],
        }
    }

    fn is_finite(&self) -> bool {
        self.radial.is_finite() && self.axes.iter().all(|a| a.is_finite())
    }
}

/// Measured times of one run, s. Measurements, not results: they differ from one execution to
/// the next and are kept out of `summary.json` (see `TimingSummary`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RunTiming {
    /// Guidance solves (all of them: the first and any re-plans).
    #[serde(default)]
    pub solve_s: Option<f64>,
    /// Closed-loop simulation (truth, navigation, controller).
    #[serde(default)]
    pub simulate_s: Option<f64>,
    /// The whole run as the runner timed it (the closure call). Set by the runner.
    #[serde(default)]
    pub total_s: Option<f64>,
}

/// One run of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Run index, 0-based. Set by the runner.
    pub run: u64,
    /// The campaign's master seed (the run's stream is (seed, run)). Set by the runner.
    pub seed: u64,
    /// Outcome word, tallied in the summary: the solve contract's words (`optimal`,
    /// `infeasible`, `inaccurate`, `max_iterations`, `failed`) or the caller's own
    /// (`fallback`, …), and [`status::PANICKED`] from the runner.
    pub status: String,
    /// Whether the run met the campaign's success criterion (the caller decides).
    pub success: bool,
    /// Every dispersed value of this run, by name (vectors component by component).
    #[serde(default)]
    pub draws: BTreeMap<String, Vec<f64>>,
    /// Propellant used, kg.
    #[serde(default)]
    pub fuel: Option<f64>,
    #[serde(default)]
    pub miss: Option<Miss>,
    /// ‖v‖ at touchdown, m/s.
    #[serde(default)]
    pub touchdown_speed: Option<f64>,
    /// Tilt (angle of the body's up axis from the vertical) at touchdown, rad.
    #[serde(default)]
    pub tilt: Option<f64>,
    /// Constraint margins by name (smallest slack along the flown path; negative = violated),
    /// in the constraint's SI unit.
    #[serde(default, with = "finite_or_null")]
    pub margins: BTreeMap<String, f64>,
    /// Guidance solves of this run that failed (first solve or re-plans): counted, never
    /// dropped.
    #[serde(default)]
    pub solver_failures: u32,
    #[serde(default)]
    pub timing: RunTiming,
    /// The flown path's side view, (downrange, altitude) in m, at most
    /// [`super::fan::SIDE_VIEW_POINTS`] points: kept only by the runs of the trajectory fan
    /// ([`super::fan::in_fan`]), so that a merge of shards draws the same fan.
    #[serde(default)]
    pub side_view: Option<Vec<[f64; 2]>>,
    /// Free-form fields (re-plan counts, iterations, anything the caller wants kept).
    #[serde(default)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

impl Record {
    /// A record with the given outcome and nothing measured yet (`run` and `seed` are set by
    /// the runner).
    pub fn new(status: impl Into<String>, success: bool) -> Record {
        Record {
            run: 0,
            seed: 0,
            status: status.into(),
            success,
            draws: BTreeMap::new(),
            fuel: None,
            miss: None,
            touchdown_speed: None,
            tilt: None,
            margins: BTreeMap::new(),
            solver_failures: 0,
            timing: RunTiming::default(),
            side_view: None,
            extra: BTreeMap::new(),
        }
    }

    /// The record the runner writes when a run's closure panics.
    pub fn panicked(message: &str) -> Record {
        let mut r = Record::new(status::PANICKED, false);
        r.extra.insert("panic".into(), message.into());
        r
    }

    /// Non-finite optional values become absent (they would be written as `null` anyway), so
    /// a record in memory equals the record read back from its line.
    pub fn normalize(&mut self) {
        for v in [&mut self.fuel, &mut self.touchdown_speed, &mut self.tilt] {
            if v.is_some_and(|x| !x.is_finite()) {
                *v = None;
            }
        }
        if self.miss.is_some_and(|m| !m.is_finite()) {
            self.miss = None;
        }
        if let Some(points) = &mut self.side_view {
            points.retain(|p| p.iter().all(|c| c.is_finite()));
        }
        let t = &mut self.timing;
        for v in [&mut t.solve_s, &mut t.simulate_s, &mut t.total_s] {
            if v.is_some_and(|x| !x.is_finite()) {
                *v = None;
            }
        }
    }

    /// The record as one JSON line, with its `\n`.
    pub fn to_line(&self) -> Result<String, serde_json::Error> {
        let mut s = serde_json::to_string(self)?;
        s.push('\n');
        Ok(s)
    }

    /// A copy without the measured times: what must be identical between two executions.
    pub fn without_timing(&self) -> Record {
        Record {
            timing: RunTiming::default(),
            ..self.clone()
        }
    }
}

/// Map values: non-finite written as `null`, `null` read as NaN.
mod finite_or_null {
    use super::*;

    pub fn serialize<S: Serializer>(m: &BTreeMap<String, f64>, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(m.len()))?;
        for (k, v) in m {
            map.serialize_entry(k, &v.is_finite().then_some(*v))?;
        }
        map.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
        let m = BTreeMap::<String, Option<f64>>::deserialize(d)?;
        Ok(m.into_iter()
            .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Record {
        let mut r = Record::new("optimal", true);
        r.run = 17;
        r.seed = 1;
        r.draws.insert("r0".into(), vec![2012.5, -3.1, 1497.0]);
        r.fuel = Some(398.7);
        r.miss = Some(Miss::horizontal(1.2, -1.5));
        r.touchdown_speed = Some(0.1 + 0.2);
        r.tilt = Some(std::f64::consts::PI / 7.0);
        r.margins.insert("glide_slope".into(), 0.4);
        r.timing.solve_s = Some(0.011);
        r.side_view = Some(vec![[2000.0, 1500.0], [0.1 + 0.2, 1e-300]]);
        r.extra.insert("replans".into(), 3.into());
        r
    }

    #[test]
    fn round_trips_through_one_line_bit_for_bit() {
        let r = sample();
        let line = r.to_line().unwrap();
        assert!(line.ends_with('\n') && !line[..line.len() - 1].contains('\n'));
        let back: Record = serde_json::from_str(&line).unwrap();
        assert_eq!(back, r);
        // Awkward doubles survive exactly (serde_json's float_roundtrip).
        let mut x = 0.1f64;
        for _ in 0..2000 {
            x = (x * 3.7 + 1e-7).fract() * 10f64.powi((x * 40.0) as i32 - 20);
            let mut r = Record::new("optimal", true);
            r.fuel = Some(x);
            let back: Record = serde_json::from_str(&r.to_line().unwrap()).unwrap();
            assert_eq!(back.fuel.map(f64::to_bits), Some(x.to_bits()));
        }
    }

    #[test]
    fn non_finite_values_become_null_and_read_back() {
        let mut r = sample();
        r.fuel = Some(f64::NAN);
        r.margins.insert("tilt".into(), f64::INFINITY);
        r.side_view = Some(vec![[1.0, f64::NAN], [2.0, 3.0]]);
        r.normalize();
        assert_eq!(r.fuel, None);
        assert_eq!(r.side_view, Some(vec![[2.0, 3.0]]));
        let line = r.to_line().unwrap();
        assert!(line.contains("\"tilt\":null"), "{line}");
        let back: Record = serde_json::from_str(&line).unwrap();
        assert!(back.margins["tilt"].is_nan());
        assert_eq!(back.fuel, None);
    }

    #[test]
    fn missing_keys_read_as_absent() {
        let r: Record =
            serde_json::from_str(r#"{"run":3,"seed":9,"status":"failed","success":false}"#)
                .unwrap();
        assert_eq!(r.run, 3);
        assert!(r.fuel.is_none() && r.draws.is_empty() && r.solver_failures == 0);
    }
}
