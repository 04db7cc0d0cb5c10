//! The `--json` report's contract beyond its fields (docs/language.md §12, "What the report's
//! numbers mean"): one object on stdout even with the solver's log on, `"stages"` for every
//! lexicographic solve, and the relative violations that the summary prints.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

fn descent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("run descent")
}

fn mission_file(name: &str) -> String {
    root()
        .join("missions")
        .join(name)
        .to_str()
        .expect("utf-8 path")
        .to_string()
}

/// `text` in a fresh directory, removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str, text: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("descent-report-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        let path = dir.join(format!("{name}.descent"));
        std::fs::write(&path, text).expect("write");
        Scratch(path)
    }
    fn path(&self) -> &str {
        self.0.to_str().expect("utf-8 path")
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if let Some(dir) = self.0.parent() {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

fn one_object(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}): {text}"));
    assert!(v.is_object(), "{v}");
    v
}

/// Before: Clarabel printed its log on stdout, in front of the JSON object.
#[test]
fn solver_verbose_with_json_keeps_stdout_one_object_and_logs_on_stderr() {
    let quickstart = std::fs::read_to_string(mission_file("quickstart.descent")).expect("read");
    let verbose = quickstart.replace(
        "    convexify lossless",
        "    solver { verbose = true }\n    convexify lossless",
    );
    assert_ne!(verbose, quickstart);
    let file = Scratch::new("verbose", &verbose);
    let out = descent(&["solve", "--json", file.path()]);
    let report = one_object(&out);
    assert_eq!(report["status"], "optimal", "{report:#}");
    // The log went to stderr: Clarabel's banner and its iteration table.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("Clarabel"), "no solver log on stderr: {err}");
    assert!(err.contains("iter"), "{err}");
}

/// Blackmore, Açıkmeşe & Scharf (2010): minimum landing error, then minimum fuel, under lossless.
#[test]
fn lossless_lexicographic_json_has_its_stages() {
    let out = descent(&[
        "solve",
        "--json",
        "--mission",
        "MinimumLandingError",
        &mission_file("blackmore2010.descent"),
    ]);
    let report = one_object(&out);
    assert_eq!(report["method"], "lossless", "{report:#}");
    let stages = report["stages"].as_array().expect("stages");
    assert_eq!(stages.len(), 2, "{report:#}");
    let objective = report["objective"].as_array().expect("objective");
    assert_eq!(objective.len(), 2);
    let mut solver = 0;
    let mut outer = 0;
    for (j, st) in stages.iter().enumerate() {
        assert_eq!(st["status"], report["status"]);
        let at_end = objective[j].as_f64().expect("objective");
        let stage = st["objective"].as_f64().expect("stage objective");
        // Stage 2 keeps stage 1 within 1e-3 · max(|optimum|, 1) (§8.2); stage 2's own optimum
        // is its value at the final solution up to the same tolerance (the final re-centring
        // never makes it worse).
        assert!(
            (at_end - stage).abs() <= 1e-3 * stage.abs().max(1.0),
            "stage {j}: {at_end} vs {stage}"
        );
        solver += st["iterations"]["solver"].as_u64().expect("solver");
        outer += st["iterations"]["outer"].as_u64().expect("outer");
        assert!(
            st["iterations"]["outer"].as_u64() > Some(1),
            "a tf search per stage"
        );
    }
    // The stages' counts are parts of the whole (the final re-centring adds its own solves).
    assert!(solver <= report["iterations"]["solver"].as_u64().expect("total"));
    assert!(outer <= report["iterations"]["outer"].as_u64().expect("total"));
    // The landing error (stage 1) is zero: the target is reachable (refs/cases.md).
    assert!(objective[0].as_f64().expect("error") < 1e-2, "{report:#}");
}

/// The summary's "(relative)" figures are `max_relative_violation`'s, and the absolute
/// `max_violation` is the larger one whenever the magnitudes exceed 1 (SI: metres, newtons).
#[test]
fn summary_prints_the_relative_violations_the_json_reports() {
    let file = mission_file("quickstart.descent");
    let report = one_object(&descent(&["solve", "--json", &file]));
    let rel = &report["max_relative_violation"];
    let abs = &report["max_violation"];
    let rel_c = rel["constraints"].as_f64().expect("relative constraints");
    let rel_d = rel["dynamics"].as_f64().expect("relative dynamics");
    let abs_c = abs["constraints"].as_f64().expect("constraints");
    let abs_d = abs["dynamics"].as_f64().expect("dynamics");
    assert!(
        rel_c <= 1e-5,
        "optimal claims the constraints hold: {rel_c}"
    );
    assert!(
        rel_d <= abs_d && rel_c <= abs_c.max(1e-300) * 1e3,
        "{rel:#} vs {abs:#}"
    );
    let summary = String::from_utf8_lossy(&descent(&["solve", &file]).stdout).into_owned();
    for expected in [
        format!("max constraint violation {rel_c:.2e} (relative)"),
        format!("dynamics residual {rel_d:.2e} (relative)"),
    ] {
        assert!(summary.contains(&expected), "{expected}\nnot in\n{summary}");
    }
}

/// Under successive convexification the relative figures are there too.
#[test]
fn successive_json_reports_relative_violations() {
    let out = descent(&[
        "solve",
        "--json",
        "--mission",
        "Planar",
        &mission_file("szmuk2018_6dof.descent"),
    ]);
    let report = one_object(&out);
    assert_eq!(report["status"], "optimal", "{report:#}");
    let c = report["max_relative_violation"]["constraints"]
        .as_f64()
        .expect("relative constraints");
    assert!(c <= 1e-5, "{c}");
    assert!(report["max_relative_violation"]["dynamics"]
        .as_f64()
        .is_some());
}
