//! The full equivalence harness of issue 10 item 4, out of the default test run: every shipped
//! mission that `descent emit` accepts, lossless and successive, emitted, built, and solved by
//! its crate at seeded random inputs around the file's values (positions and velocities ±20 %,
//! masses ±5 %, `emitted::draw`) and by `compiler::solve` at the same inputs: the same outcome
//! (solved, proven infeasible, no solution, input error) and status, the same node count, tf
//! and objectives within 1e-8 relative (tf to 1e-12 under lossless: the same driver lands on
//! the same grid point), states and controls within 1e-6 (relative to max(1, |value|), SI).
//!
//! The default run (`cargo test`) has the cheaper part of this in emit_crate.rs and
//! emit_successive.rs (every lossless mission at 10–100 draws, Planar at 16, every successive
//! mission at the file's inputs). This one runs the issue's count and takes about an hour on
//! two cores, so it is `#[ignore]`d:
//!
//! ```text
//! cargo test --release -p descent --test emit_equivalence -- --ignored --nocapture
//! DESCENT_EQUIVALENCE_DRAWS=100 DESCENT_EQUIVALENCE_MISSIONS=Fig7,Planar cargo test …
//! ```
//!
//! `DESCENT_EQUIVALENCE_DRAWS` (default 100) is the draws per mission, except that missions
//! whose in-process solve takes tens of seconds get [`SLOW_DRAWS`] unless the variable is set;
//! `DESCENT_EQUIVALENCE_MISSIONS` (comma-separated mission names) and
//! `DESCENT_EQUIVALENCE_METHOD` (`lossless` or `successive`) restrict the run. Every
//! disagreement is collected and printed before the test fails; the counts per mission and
//! status are printed either way (docs/emit.md records a run).

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use compiler::ir::Tensor;

mod emitted;
use emitted::{
    agree, build_and_solve_lines, draw, in_process, line, parse_line, temp, workspace, Lcg,
};

/// Draws for a mission whose in-process solve takes tens of seconds (titan_6dof's 6-DoF
/// parafoil, 35–65 s; a tf search's 17 SCvx loops) when `DESCENT_EQUIVALENCE_DRAWS` is unset.
const SLOW_DRAWS: usize = 10;

/// Missions of [`SLOW_DRAWS`]: (file, mission).
const SLOW: [(&str, &str); 2] = [
    ("titan_6dof.descent", "Example"),
    ("titan_gcold.descent", "WindSearch"),
];

#[test]
#[ignore = "the issue's full count: about an hour on two cores (run with --ignored)"]
fn every_emitted_mission_agrees_with_the_in_process_solve_at_100_random_inputs() {
    // Its own target directory: the default run's harnesses build their crates'
    // `solve_lines` in `target/emit` at the same time (`emitted::emit_target`).
    if std::env::var_os("DESCENT_EMIT_TARGET").is_none() {
        std::env::set_var("DESCENT_EMIT_TARGET", "target/emit-full");
    }
    let set_draws: Option<usize> = std::env::var("DESCENT_EQUIVALENCE_DRAWS")
        .ok()
        .map(|v| v.parse().expect("DESCENT_EQUIVALENCE_DRAWS is a count"));
    let only: Option<Vec<String>> = std::env::var("DESCENT_EQUIVALENCE_MISSIONS")
        .ok()
        .map(|v| v.split(',').map(|s| s.trim().to_string()).collect());
    let method: Option<String> = std::env::var("DESCENT_EQUIVALENCE_METHOD").ok();
    let root = workspace();
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(root.join("missions"))
        .expect("missions/")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "descent"))
        .collect();
    files.sort();

    let mut g = Lcg(0x5eed_0010_0100);
    // (file, mission) → status kind → count.
    let mut tally: BTreeMap<String, BTreeMap<&'static str, usize>> = BTreeMap::new();
    let mut disagreements: Vec<String> = Vec::new();
    let mut refused: Vec<String> = Vec::new();
    for f in &files {
        let program = compiler::check_file(f).unwrap_or_else(|d| panic!("{}: {d}", f.display()));
        let rel = f
            .strip_prefix(&root)
            .expect("under the workspace")
            .to_string_lossy()
            .into_owned();
        for m in program.missions() {
            let name = m.ir.name.clone();
            if only.as_ref().is_some_and(|o| !o.contains(&name)) {
                continue;
            }
            let lossless = m.method.method == runtime::Method::Lossless;
            let kind = if lossless { "lossless" } else { "successive" };
            if method.as_ref().is_some_and(|w| w != kind) {
                continue;
            }
            let dir = temp(&format!("full-{}-{name}", rel.replace(['/', '.'], "_")));
            let out = emitted::descent(&[
                "emit",
                &rel,
                "--mission",
                &name,
                "--out",
                dir.to_str().expect("UTF-8"),
            ]);
            if !out.status.success() {
                // What `emit` refuses must be refused with E0701 (or the file's own E05
                // structure error under lossless), never written half.
                let err = String::from_utf8_lossy(&out.stderr);
                assert!(
                    err.contains("E0701") || err.contains("E05"),
                    "{name}: {err}"
                );
                assert!(!dir.exists(), "{name}: nothing written");
                refused.push(format!("{rel} {name}"));
                continue;
            }
            std::fs::copy(root.join("Cargo.lock"), dir.join("Cargo.lock")).expect("Cargo.lock");
            let slow = SLOW
                .iter()
                .any(|(file, mission)| rel.ends_with(file) && name == *mission);
            let draws = set_draws.unwrap_or(if slow { SLOW_DRAWS } else { 100 });
            let sets: Vec<Vec<Tensor>> = (0..draws).map(|_| draw(m.ir, &mut g)).collect();
            let stdin: String = sets.iter().map(|s| line(s)).collect();
            let start = Instant::now();
            let lines = build_and_solve_lines(&dir, &stdin);
            let crate_time = start.elapsed();
            assert_eq!(lines.len(), draws, "{name}: one line per draw");
            let start = Instant::now();
            let counts = tally.entry(format!("{rel} {name}")).or_default();
            for (k, (inputs, emitted_line)) in sets.iter().zip(&lines).enumerate() {
                let what = format!("{rel} {name} draw {k} ({inputs:?})");
                let expected = in_process(m.ir, inputs);
                let got = parse_line(emitted_line);
                let tf_rel = if lossless { 1e-12 } else { 1e-8 };
                match catch_unwind(AssertUnwindSafe(|| {
                    agree(&what, &got, &expected, tf_rel, 1e-6)
                })) {
                    Ok(kind) => *counts.entry(kind).or_default() += 1,
                    Err(e) => {
                        let why = e
                            .downcast_ref::<String>()
                            .cloned()
                            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_default();
                        disagreements.push(why);
                        *counts.entry("disagree").or_default() += 1;
                    }
                }
            }
            eprintln!(
                "{rel} {name}: {draws} draws {counts:?}; crate (its build and solves) {crate_time:.1?}, in process {:.1?}",
                start.elapsed()
            );
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    eprintln!("refused by emit: {refused:?}");
    for d in &disagreements {
        eprintln!("DISAGREE: {d}");
    }
    let total: usize = tally.values().flat_map(|c| c.values()).sum();
    eprintln!(
        "{total} draws over {} missions, {} disagreements",
        tally.len(),
        disagreements.len()
    );
    assert!(!tally.is_empty(), "some mission was compared");
    assert!(
        disagreements.is_empty(),
        "{} of {total} draws disagree (above)",
        disagreements.len()
    );
}
