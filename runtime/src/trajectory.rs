//! Results as data: the node-wise [`Trajectory`] (CSV / JSON files of `--trajectory`) and the
//! [`SolveReport`] printed by `descent solve --json` (the contract in DESIGN.md).
//!
//! Trajectory files hold one row per node: `t`, every state component, every control component
//! (physical units: thrust in N, mass in kg, even under the lossless change of variables), every
//! node-wise output. Column names are `name.component` (`r.x`, `T.z`, `q.w`).

use crate::solver::Status;
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::io::{self, Write};
use std::path::Path;

/// Component suffixes of a vector of dimension `dim`: `x y z` up to 3, `x y z w` for 4, then
/// indices `0 1 2 …`.
pub fn vector_suffixes(dim: usize) -> Vec<String> {
    const XYZW: [&str; 4] = ["x", "y", "z", "w"];
    if dim <= 4 {
        XYZW[..dim].iter().map(|s| s.to_string()).collect()
    } else {
        (0..dim).map(|i| i.to_string()).collect()
    }
}

/// Component suffixes of a unit quaternion, scalar first (LANGUAGE.md: `[w, x, y, z]`).
pub const QUAT_SUFFIXES: [&str; 4] = ["w", "x", "y", "z"];

/// One column: a scalar quantity, or one component of a vector, at every node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Column {
    pub name: String,
    /// SI unit as text (`m`, `m/s`, `N`, `kg`, `` for dimensionless).
    pub unit: String,
    pub values: Vec<f64>,
}

#[derive(Debug)]
pub enum TrajectoryError {
    /// A column whose length differs from the number of nodes.
    Length {
        column: String,
        expected: usize,
        found: usize,
    },
    /// A column name used twice, or `t`.
    DuplicateColumn(String),
    /// `save` was given a path ending neither in `.csv` nor in `.json`.
    UnknownExtension(String),
    Io(io::Error),
    Json(serde_json::Error),
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrajectoryError::Length {
                column,
                expected,
                found,
            } => write!(
                f,
                "column `{column}` has {found} values, the trajectory has {expected} nodes"
            ),
            TrajectoryError::DuplicateColumn(c) => write!(f, "column `{c}` given twice"),
            TrajectoryError::UnknownExtension(p) => {
                write!(f, "trajectory file `{p}` must end in .csv or .json")
            }
            TrajectoryError::Io(e) => write!(f, "{e}"),
            TrajectoryError::Json(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for TrajectoryError {}

impl From<io::Error> for TrajectoryError {
    fn from(e: io::Error) -> Self {
        TrajectoryError::Io(e)
    }
}

impl From<serde_json::Error> for TrajectoryError {
    fn from(e: serde_json::Error) -> Self {
        TrajectoryError::Json(e)
    }
}

/// Node times and named columns, one value per node in each.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Trajectory {
    /// Time of each node, s.
    pub t: Vec<f64>,
    pub columns: Vec<Column>,
}

impl Trajectory {
    pub fn new(t: Vec<f64>) -> Trajectory {
        Trajectory {
            t,
            columns: Vec::new(),
        }
    }

    pub fn nodes(&self) -> usize {
        self.t.len()
    }

    /// Add a scalar column.
    pub fn push_column(
        &mut self,
        name: impl Into<String>,
        unit: impl Into<String>,
        values: Vec<f64>,
    ) -> Result<(), TrajectoryError> {
        let name = name.into();
        if values.len() != self.t.len() {
            return Err(TrajectoryError::Length {
                column: name,
                expected: self.t.len(),
                found: values.len(),
            });
        }
        if name == "t" || self.column(&name).is_some() {
            return Err(TrajectoryError::DuplicateColumn(name));
        }
        self.columns.push(Column {
            name,
            unit: unit.into(),
            values,
        });
        Ok(())
    }

    /// Add the components of a vector quantity as columns `name.suffix`, from node-major
    /// values (`values[node * dim + component]`, `dim = suffixes.len()`).
    pub fn push_vector<S: AsRef<str>>(
        &mut self,
        name: &str,
        unit: &str,
        suffixes: &[S],
        values: &[f64],
    ) -> Result<(), TrajectoryError> {
        let dim = suffixes.len();
        if values.len() != dim * self.t.len() {
            return Err(TrajectoryError::Length {
                column: name.to_string(),
                expected: dim * self.t.len(),
                found: values.len(),
            });
        }
        for (c, s) in suffixes.iter().enumerate() {
            let col: Vec<f64> = values.iter().skip(c).step_by(dim.max(1)).copied().collect();
            self.push_column(format!("{name}.{}", s.as_ref()), unit, col)?;
        }
        Ok(())
    }

    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// CSV with a header `t,r.x,r.y,…` and one row per node; numbers in the shortest form
    /// that reads back to the same float (`1e-19`, not nineteen zeros).
    pub fn write_csv<W: Write>(&self, mut w: W) -> io::Result<()> {
        let mut line = String::from("t");
        for c in &self.columns {
            line.push(',');
            line.push_str(&csv_field(&c.name));
        }
        writeln!(w, "{line}")?;
        for (k, t) in self.t.iter().enumerate() {
            line.clear();
            line.push_str(&csv_number(*t));
            for c in &self.columns {
                line.push(',');
                line.push_str(&csv_number(c.values.get(k).copied().unwrap_or(f64::NAN)));
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }

    /// JSON `{ "t": [...], "columns": [{ "name", "unit", "values" }, ...] }` (pretty-printed).
    pub fn write_json<W: Write>(&self, w: W) -> Result<(), TrajectoryError> {
        serde_json::to_writer_pretty(w, self)?;
        Ok(())
    }

    /// Write to `path`, as CSV or JSON by its extension.
    pub fn save(&self, path: &Path) -> Result<(), TrajectoryError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("csv") => {
                let mut f = io::BufWriter::new(std::fs::File::create(path)?);
                self.write_csv(&mut f)?;
                f.flush()?;
                Ok(())
            }
            Some("json") => {
                let mut f = io::BufWriter::new(std::fs::File::create(path)?);
                self.write_json(&mut f)?;
                f.flush()?;
                Ok(())
            }
            _ => Err(TrajectoryError::UnknownExtension(
                path.display().to_string(),
            )),
        }
    }
}

/// The shortest text that reads back to `x` (Rust's `Debug` form: exponent notation below
/// 1e-5 and from 1e16), without a trailing `.0` on whole numbers.
fn csv_number(x: f64) -> String {
    let s = format!("{x:?}");
    match s.strip_suffix(".0") {
        Some(whole) => whole.to_string(),
        None => s,
    }
}

/// Quote a CSV header field if it holds a comma, quote or newline (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `status` of the `--json` contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReportStatus {
    Optimal,
    Infeasible,
    Inaccurate,
    MaxIterations,
    Failed,
}

impl From<Status> for ReportStatus {
    /// Through [`Status::contract_word`]: "almost" statuses are inaccurate, a time limit is
    /// `max_iterations`, unbounded and numerical failures are `failed`.
    fn from(s: Status) -> ReportStatus {
        match s.contract_word() {
            "optimal" => ReportStatus::Optimal,
            "infeasible" => ReportStatus::Infeasible,
            "inaccurate" => ReportStatus::Inaccurate,
            "max_iterations" => ReportStatus::MaxIterations,
            _ => ReportStatus::Failed,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Lossless,
    Successive,
}

/// A scalar or a vector value (`final.m` vs `final.r`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum FinalValue {
    Scalar(f64),
    Vector(Vec<f64>),
}

/// Name → value pairs kept in the order given (declaration order), serialized as a JSON object.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Named<V>(pub Vec<(String, V)>);

impl<V> Named<V> {
    pub fn new() -> Named<V> {
        Named(Vec::new())
    }

    pub fn push(&mut self, name: impl Into<String>, value: V) {
        self.0.push((name.into(), value));
    }

    pub fn get(&self, name: &str) -> Option<&V> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
}

impl<V: Serialize> Serialize for Named<V> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Named<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V_<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for V_<V> {
            type Value = Named<V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Named<V>, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = a.next_entry::<String, V>()? {
                    out.push((k, v));
                }
                Ok(Named(out))
            }
        }
        d.deserialize_map(V_(std::marker::PhantomData))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Iterations {
    /// Interior-point iterations, summed over every solve.
    pub solver: u32,
    /// Outer iterations: tf-search evaluations, SCvx iterations, lexicographic stages.
    pub outer: u32,
}

/// One lexicographic stage of a solve, as a report and an emitted solver give it (the
/// successive path makes it from runtime's [`crate::successive::StageRun`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// How the stage ended (`optimal` when its loop converged).
    pub status: ReportStatus,
    /// The stage's objective when the stage ended (SI).
    pub objective: f64,
    /// The bound the later stages keep on this objective (SI; `None` for the last).
    pub bound: Option<f64>,
    /// Interior-point iterations, and the stage's outer iterations (tf values tried, SCvx
    /// iterations).
    pub iterations: Iterations,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimingMs {
    pub compile: f64,
    pub solve: f64,
    pub total: f64,
}

/// The post-solve checks' worst cases (docs/language.md §12, "What the report's numbers mean").
/// In [`SolveReport::max_violation`] absolute, each in the SI unit of the state or constraint it
/// comes from (so not comparable across them); in [`SolveReport::max_relative_violation`] each
/// divided by the magnitude of what it measures (what the summary prints).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MaxViolation {
    /// Largest dynamics defect (propagated vs. node states), SI.
    #[serde(deserialize_with = "f64_or_null")]
    pub dynamics: f64,
    /// Largest constraint violation, SI.
    #[serde(deserialize_with = "f64_or_null")]
    pub constraints: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportWarning {
    pub code: String,
    pub message: String,
    pub nodes: Vec<u32>,
}

/// `null` (how serde_json writes a non-finite number) reads back as NaN.
fn f64_or_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The object `descent solve --json` prints (DESIGN.md, "CLI contract"); fields in the
/// contract's order. Non-finite numbers (e.g. `tf` when no tf was feasible) serialize as `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    pub mission: String,
    pub status: ReportStatus,
    pub method: Method,
    #[serde(deserialize_with = "f64_or_null")]
    pub tf: f64,
    pub nodes: usize,
    /// One value per lexicographic stage.
    pub objective: Vec<f64>,
    /// Scalar outputs, SI.
    pub outputs: Named<f64>,
    /// Every state at the last node, SI.
    #[serde(rename = "final")]
    pub final_state: Named<FinalValue>,
    pub iterations: Iterations,
    pub timing_ms: TimingMs,
    pub max_violation: MaxViolation,
    /// The same checks relative to the magnitudes they measure (absent in older reports: NaN).
    #[serde(default = "MaxViolation::unknown")]
    pub max_relative_violation: MaxViolation,
    pub warnings: Vec<ReportWarning>,
    /// One entry per lexicographic stage (lossless: each stage's tf search; successive: each
    /// stage's own SCvx loop); left out of the JSON when empty (one stage).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<StageReport>,
    /// Every tf a successive solve's `time = search(…)` tried, in evaluation order; left out
    /// of the JSON when empty (no search, or a lossless one: its tf values are `iterations.outer`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub search: Vec<SearchReport>,
}

/// One tf of a successive solve's tf search, in [`SolveReport::search`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SearchReport {
    #[serde(deserialize_with = "f64_or_null")]
    pub tf: f64,
    /// The solution's status at this tf (only `optimal` counts as an answer).
    pub status: ReportStatus,
    /// The first stage's objective at the end of the loop at this tf (SI).
    #[serde(deserialize_with = "f64_or_null")]
    pub objective: f64,
    /// Interior-point and SCvx iterations at this tf.
    pub iterations: Iterations,
}

impl MaxViolation {
    /// Not measured (no trajectory): both NaN, `null` in JSON.
    pub fn unknown() -> MaxViolation {
        MaxViolation {
            dynamics: f64::NAN,
            constraints: f64::NAN,
        }
    }
}

/// One lexicographic stage of a solve, in [`SolveReport::stages`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    pub status: ReportStatus,
    /// The stage's objective when the stage ended (SI).
    #[serde(deserialize_with = "f64_or_null")]
    pub objective: f64,
    /// Interior-point iterations and SCvx iterations of this stage.
    pub iterations: Iterations,
}

impl SolveReport {
    /// One line of JSON (what `--json` prints).
    pub fn to_json_string(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string(self)
    }

    pub fn to_json_pretty(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string_pretty(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trajectory() -> Trajectory {
        let mut tr = Trajectory::new(vec![0.0, 1.0, 2.0]);
        tr.push_vector(
            "r",
            "m",
            &vector_suffixes(3),
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.5],
        )
        .unwrap();
        tr.push_column("m", "kg", vec![1905.0, 1900.25, 1895.0])
            .unwrap();
        tr
    }

    #[test]
    fn csv_has_header_and_one_row_per_node() {
        let mut out = Vec::new();
        trajectory().write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text,
            "t,r.x,r.y,r.z,m\n0,1,2,3,1905\n1,4,5,6,1900.25\n2,7,8,9.5,1895\n"
        );
    }

    #[test]
    fn csv_numbers_are_short_and_read_back_exactly() {
        let values = [8.907189904193916e-19, 1e22, -0.1, 1905.0, f64::MIN_POSITIVE];
        let mut tr = Trajectory::new(vec![0.0; values.len()]);
        tr.push_column("x", "", values.to_vec()).unwrap();
        let mut out = Vec::new();
        tr.write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let read: Vec<f64> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
            .collect();
        assert_eq!(read, values);
        assert!(text.lines().all(|l| l.len() < 30), "{text}");
        assert!(text.contains(",8.907189904193916e-19\n"), "{text}");
    }

    #[test]
    fn json_round_trips() {
        let tr = trajectory();
        let mut out = Vec::new();
        tr.write_json(&mut out).unwrap();
        let back: Trajectory = serde_json::from_slice(&out).unwrap();
        assert_eq!(back, tr);
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["columns"][0]["name"], "r.x");
        assert_eq!(v["columns"][3]["unit"], "kg");
    }

    #[test]
    fn column_errors() {
        let mut tr = trajectory();
        assert!(matches!(
            tr.push_column("fuel", "kg", vec![1.0]),
            Err(TrajectoryError::Length { .. })
        ));
        assert!(matches!(
            tr.push_column("m", "kg", vec![1.0; 3]),
            Err(TrajectoryError::DuplicateColumn(_))
        ));
        assert!(matches!(
            tr.push_vector("v", "m/s", &QUAT_SUFFIXES, &[0.0; 11]),
            Err(TrajectoryError::Length { .. })
        ));
        assert!(matches!(
            tr.save(Path::new("/tmp/x.txt")),
            Err(TrajectoryError::UnknownExtension(_))
        ));
        assert_eq!(vector_suffixes(2), ["x", "y"]);
        assert_eq!(vector_suffixes(6)[5], "5");
    }

    #[test]
    fn save_by_extension() {
        let dir = std::env::temp_dir().join(format!("descent-traj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let tr = trajectory();
        tr.save(&dir.join("a.csv")).unwrap();
        tr.save(&dir.join("a.json")).unwrap();
        let csv = std::fs::read_to_string(dir.join("a.csv")).unwrap();
        assert!(csv.starts_with("t,r.x,r.y,r.z,m\n"));
        let json = std::fs::read_to_string(dir.join("a.json")).unwrap();
        assert_eq!(serde_json::from_str::<Trajectory>(&json).unwrap(), tr);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn report() -> SolveReport {
        let mut outputs = Named::new();
        outputs.push("fuel", 399.5);
        outputs.push("peak_thrust", 13_260.0);
        let mut final_state = Named::new();
        final_state.push("r", FinalValue::Vector(vec![0.0, 0.0, 0.0]));
        final_state.push("v", FinalValue::Vector(vec![0.0, 0.0, 0.0]));
        final_state.push("m", FinalValue::Scalar(1505.5));
        SolveReport {
            mission: "Fig7".into(),
            status: Status::Optimal.into(),
            method: Method::Lossless,
            tf: 81.0,
            nodes: 60,
            objective: vec![399.5],
            outputs,
            final_state,
            iterations: Iterations {
                solver: 31,
                outer: 17,
            },
            timing_ms: TimingMs {
                compile: 1.5,
                solve: 40.0,
                total: 42.0,
            },
            max_violation: MaxViolation {
                dynamics: 1e-9,
                constraints: 2e-8,
            },
            max_relative_violation: MaxViolation {
                dynamics: 1e-12,
                constraints: 2e-9,
            },
            warnings: vec![ReportWarning {
                code: "W0601".into(),
                message: "lossless relaxation not tight".into(),
                nodes: vec![3, 4],
            }],
            stages: Vec::new(),
            search: Vec::new(),
        }
    }

    /// `search` appears only when a successive tf search ran, and reads back (`null` for an
    /// objective that was not evaluated).
    #[test]
    fn report_search_round_trip() {
        let mut r = report();
        r.search = vec![
            SearchReport {
                tf: 66.25,
                status: ReportStatus::Optimal,
                objective: 19.7,
                iterations: Iterations {
                    solver: 300,
                    outer: 17,
                },
            },
            SearchReport {
                tf: 20.0,
                status: ReportStatus::MaxIterations,
                objective: f64::NAN,
                iterations: Iterations {
                    solver: 500,
                    outer: 30,
                },
            },
        ];
        let text = r.to_json_string().unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["search"][0]["tf"], 66.25);
        assert_eq!(v["search"][1]["status"], "max_iterations");
        assert!(v["search"][1]["objective"].is_null());
        let back: SolveReport = serde_json::from_str(&text).unwrap();
        assert_eq!(back.search[0], r.search[0]);
        assert!(back.search[1].objective.is_nan());
        assert!(!report().to_json_string().unwrap().contains("search"));
    }

    /// `stages` appears only when there is more than one stage, and reads back.
    #[test]
    fn report_stages_round_trip() {
        let mut r = report();
        r.stages = vec![
            StageReport {
                status: ReportStatus::Optimal,
                objective: 2.9,
                iterations: Iterations {
                    solver: 200,
                    outer: 12,
                },
            },
            StageReport {
                status: ReportStatus::MaxIterations,
                objective: 0.13,
                iterations: Iterations {
                    solver: 90,
                    outer: 5,
                },
            },
        ];
        let text = r.to_json_string().unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["stages"][1]["status"], "max_iterations");
        assert_eq!(v["stages"][0]["iterations"]["outer"], 12);
        let back: SolveReport = serde_json::from_str(&text).unwrap();
        assert_eq!(back, r);
        assert!(!report().to_json_string().unwrap().contains("stages"));
    }

    /// The `--json` object of DESIGN.md: exactly these keys, in this order, with these types.
    #[test]
    fn report_json_matches_the_contract() {
        let text = report().to_json_string().unwrap();
        assert!(!text.contains('\n'), "one line");
        let keys: Vec<&str> = [
            "mission",
            "status",
            "method",
            "tf",
            "nodes",
            "objective",
            "outputs",
            "final",
            "iterations",
            "timing_ms",
            "max_violation",
            "max_relative_violation",
            "warnings",
        ]
        .to_vec();
        // Key order as printed.
        let mut pos = 0;
        for k in &keys {
            let at = text[pos..]
                .find(&format!("\"{k}\":"))
                .unwrap_or_else(|| panic!("{k} missing or out of order in {text}"));
            pos += at;
        }
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let obj = v.as_object().unwrap();
        assert_eq!(obj.len(), keys.len());
        assert_eq!(v["mission"], "Fig7");
        assert_eq!(v["status"], "optimal");
        assert_eq!(v["method"], "lossless");
        assert_eq!(v["tf"], 81.0);
        assert_eq!(v["nodes"], 60);
        assert_eq!(v["objective"], serde_json::json!([399.5]));
        assert_eq!(v["outputs"]["fuel"], 399.5);
        assert_eq!(v["final"]["r"], serde_json::json!([0.0, 0.0, 0.0]));
        assert_eq!(v["final"]["m"], 1505.5);
        assert_eq!(
            v["iterations"],
            serde_json::json!({"solver": 31, "outer": 17})
        );
        assert_eq!(
            v["timing_ms"],
            serde_json::json!({"compile": 1.5, "solve": 40.0, "total": 42.0})
        );
        assert_eq!(v["max_violation"]["dynamics"], 1e-9);
        assert_eq!(
            v["warnings"],
            serde_json::json!([{"code": "W0601", "message": "lossless relaxation not tight", "nodes": [3, 4]}])
        );
        // Outputs keep declaration order.
        assert!(text.find("\"fuel\"").unwrap() < text.find("\"peak_thrust\"").unwrap());
        // And it reads back.
        let back: SolveReport = serde_json::from_str(&text).unwrap();
        assert_eq!(back, report());
    }

    #[test]
    fn status_words() {
        let words: Vec<String> = [
            Status::Optimal,
            Status::Infeasible,
            Status::AlmostOptimal,
            Status::AlmostInfeasible,
            Status::MaxIterations,
            Status::MaxTime,
            Status::DualInfeasible,
            Status::NumericalError,
            Status::InsufficientProgress,
        ]
        .into_iter()
        .map(|s| serde_json::to_string(&ReportStatus::from(s)).unwrap())
        .collect();
        assert_eq!(
            words,
            [
                "\"optimal\"",
                "\"infeasible\"",
                "\"inaccurate\"",
                "\"inaccurate\"",
                "\"max_iterations\"",
                "\"max_iterations\"",
                "\"failed\"",
                "\"failed\"",
                "\"failed\""
            ]
        );
        let mut r = report();
        r.tf = f64::NAN;
        r.status = ReportStatus::Infeasible;
        let v: serde_json::Value = serde_json::from_str(&r.to_json_string().unwrap()).unwrap();
        assert!(v["tf"].is_null());
        let back: SolveReport = serde_json::from_value(v).unwrap();
        assert!(back.tf.is_nan());
        assert_eq!(
            serde_json::to_string(&Method::Successive).unwrap(),
            "\"successive\""
        );
    }
}
