//! `descent emit` of successive missions end to end: the 6-DoF crate (szmuk2018_6dof Planar,
//! the one issue 10 wants built in CI) is emitted, built in the shared target directory, passes
//! its own tests, clippy and rustfmt, and answers as the in-process solve (`compiler::solve`)
//! at the file's inputs and at seeded draws around them (positions and velocities ±20 %,
//! masses ±5 %): the same outcome and status, tf and objectives within 1e-8 relative, states
//! and controls within 1e-6 (relative to max(1, |value|)).

use std::path::Path;
use std::time::Instant;

use compiler::ir::Tensor;

mod emitted;
use emitted::{
    agree, cargo, clippy_clean, draw, emit_with, in_process, line, parse_line, rustfmt_check,
    shared_target, solve_lines, temp, workspace, Lcg,
};

/// Seeded draws of the 6-DoF crate's comparison besides the file's inputs. A draw costs about
/// 0.9 s in the crate and 1.4 s in process alone on a loaded two-core machine (2.3 s and 3.5 s
/// while this file's other tests run beside it); with the crate's build and lint (≈ 12 s once
/// runtime is built in the shared target) the test takes about a minute.
const DRAWS: usize = 16;

fn read(dir: &Path, f: &str) -> String {
    std::fs::read_to_string(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"))
}

#[test]
fn the_6dof_crate_builds_passes_its_tests_and_agrees_with_the_in_process_solve() {
    let file = "missions/szmuk2018_6dof.descent";
    let dir = temp("planar");
    // With the criterion bench, so that the lint below builds benches/resolve.rs too.
    emit_with(file, "Planar", &dir, &["--bench"]);
    for f in [
        "Cargo.toml",
        "src/lib.rs",
        "README.md",
        "tests/solve.rs",
        "examples/solve_lines.rs",
        "benches/resolve.rs",
        ".descent-emit",
    ] {
        assert!(dir.join(f).is_file(), "{f} written");
    }
    let toml = read(&dir, "Cargo.toml");
    let deps: Vec<&str> = toml
        .split("[dependencies]")
        .nth(1)
        .expect("[dependencies]")
        .lines()
        .take_while(|l| !l.starts_with('['))
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .collect();
    assert_eq!(deps.len(), 2, "{deps:?}");
    assert!(
        deps[0].starts_with("descent-runtime = { path = "),
        "{deps:?}"
    );
    assert!(deps[1].starts_with("clarabel = "), "{deps:?}");
    let lib = read(&dir, "src/lib.rs");
    // One documented field per input (SI), the constraints named by their spans, and no tape
    // interpreter: the dynamics are generated functions.
    assert!(lib.contains("pub r0: [f64; 3],") && lib.contains("pub v0: [f64; 3],"));
    assert!(
        lib.contains("\"szmuk2018_6dof.descent:35 gimbal(T, 20 deg)\""),
        "constraints are named by their spans"
    );
    assert!(!lib.contains("TapeDynamics") && !lib.contains("DynamicsTape"));
    let readme = read(&dir, "README.md");
    assert!(
        readme.contains("| `r0` |") && readme.contains("| `v0` |"),
        "{readme}"
    );
    if let Some(formatted) = rustfmt_check(&[
        dir.join("src/lib.rs"),
        dir.join("tests/solve.rs"),
        dir.join("examples/solve_lines.rs"),
    ]) {
        formatted.unwrap_or_else(|e| panic!("the emitted files are not rustfmt-clean:\n{e}"));
    }

    let guard = shared_target();
    let start = Instant::now();
    let out = cargo(&dir, &["test", "--offline", "--release"]);
    eprintln!("the 6-DoF crate's build and tests: {:?}", start.elapsed());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("test solves_the_files_inputs_as_descent_solve_did ... ok")
            && text.contains("test an_input_that_is_not_a_number_is_an_error_not_a_panic ... ok"),
        "{text}"
    );
    clippy_clean(&dir);
    cargo(
        &dir,
        &[
            "build",
            "--offline",
            "--release",
            "--example",
            "solve_lines",
        ],
    );

    let program = compiler::check_file(workspace().join(file)).expect("the file checks");
    let mission = program.mission("Planar").expect("Planar").ir.clone();
    let mut g = Lcg(0x5eed_0010_6d0f);
    let mut sets: Vec<Vec<Tensor>> = vec![mission.inputs.iter().map(|i| i.value.clone()).collect()];
    sets.extend((0..DRAWS).map(|_| draw(&mission, &mut g)));
    assert_ne!(sets[1], sets[0], "the draws move the inputs");
    let stdin: String = sets.iter().map(|s| line(s)).collect();
    let start = Instant::now();
    let lines = solve_lines(&stdin);
    let emitted_time = start.elapsed();
    drop(guard);
    assert_eq!(lines.len(), sets.len(), "one line per input set");
    let start = Instant::now();
    let mut kinds = std::collections::BTreeMap::new();
    for (k, (inputs, line)) in sets.iter().zip(&lines).enumerate() {
        let what = format!("Planar draw {k} ({inputs:?})");
        // Generated dynamics equal the tape's to rounding, so tf (an unknown here) is compared
        // as an objective (it is `minimize tf`'s).
        let kind = agree(
            &what,
            &parse_line(line),
            &in_process(&mission, inputs),
            1e-8,
            1e-6,
        );
        *kinds.entry(kind).or_insert(0) += 1;
    }
    eprintln!(
        "{} input sets (the file's and {DRAWS} draws): {kinds:?}; emitted crate {:?}, in process {:?}",
        sets.len(),
        emitted_time,
        start.elapsed()
    );
    // The file's inputs solve to the optimum the paper's case has (refs/cases.md: tf 2.8871).
    let first = parse_line(&lines[0]);
    let emitted::Outcome::Solved { status, tf, .. } = &first else {
        panic!("the file's inputs: {first:?}")
    };
    assert_eq!(status, "optimal");
    assert!((tf - 2.8871).abs() < 1e-3, "tf {tf}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Seeded draws of the tf-search crate's comparison (titan_gcold WindSearch) besides the
/// file's inputs. Each solve is a search of about 17 fixed-tf SCvx loops (339 iterations at
/// the file's inputs), on both sides.
const SEARCH_DRAWS: usize = 3;

/// titan_gcold WindSearch (`time = search(20 s .. 150 s)` on 40 nodes), emitted: runtime's tf
/// search over fixed-tf solves, each a restart of the crate's one subproblem structure. The
/// crate's own tests pass (the tf it tries, in order, with their statuses, are `descent
/// solve`'s at emit), it is clippy-clean, and at the file's inputs and at seeded draws it
/// answers as the in-process search: the same outcome and status, tf and objective within 1e-8
/// relative, states and controls within 1e-6. At the file's inputs: 68.75 s over 17 tf
/// (missions/titan_gcold.descent).
#[test]
fn the_tf_search_crate_agrees_with_the_in_process_search() {
    let file = "missions/titan_gcold.descent";
    let dir = temp("windsearch");
    emit_with(file, "WindSearch", &dir, &[]);
    let lib = read(&dir, "src/lib.rs");
    assert!(
        lib.contains("pub const TF_SEARCH: (f64, f64) = (20.0, 150.0);"),
        "the bracket is a constant"
    );
    assert!(
        lib.contains("runtime::successive::search::{"),
        "runtime's search"
    );
    let program = compiler::check_file(workspace().join(file)).expect("the file checks");
    let mission = program
        .mission("WindSearch")
        .expect("WindSearch")
        .ir
        .clone();
    let mut g = Lcg(0x5eed_0010_5ea6);
    let mut sets: Vec<Vec<Tensor>> = vec![mission.inputs.iter().map(|i| i.value.clone()).collect()];
    sets.extend((0..SEARCH_DRAWS).map(|_| draw(&mission, &mut g)));
    assert_ne!(sets[1], sets[0], "the draws move the inputs");
    let stdin: String = sets.iter().map(|s| line(s)).collect();
    let guard = shared_target();
    let start = Instant::now();
    let out = cargo(&dir, &["test", "--offline", "--release", "--test", "solve"]);
    eprintln!("WindSearch's build and tests: {:?}", start.elapsed());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("test solves_the_files_inputs_as_descent_solve_did ... ok")
            && text.contains("test an_input_that_is_not_a_number_is_an_error_not_a_panic ... ok"),
        "{text}"
    );
    clippy_clean(&dir);
    cargo(
        &dir,
        &[
            "build",
            "--offline",
            "--release",
            "--example",
            "solve_lines",
        ],
    );
    let start = Instant::now();
    let lines = solve_lines(&stdin);
    let emitted_time = start.elapsed();
    drop(guard);
    assert_eq!(lines.len(), sets.len(), "one line per input set");
    let start = Instant::now();
    let mut kinds = std::collections::BTreeMap::new();
    for (k, (inputs, line)) in sets.iter().zip(&lines).enumerate() {
        let kind = agree(
            &format!("WindSearch draw {k} ({inputs:?})"),
            &parse_line(line),
            &in_process(&mission, inputs),
            1e-8,
            1e-6,
        );
        *kinds.entry(kind).or_insert(0) += 1;
    }
    eprintln!(
        "{} input sets (the file's and {SEARCH_DRAWS} draws): {kinds:?}; emitted crate {emitted_time:?}, in process {:?}",
        sets.len(),
        start.elapsed()
    );
    let first = parse_line(&lines[0]);
    let emitted::Outcome::Solved { status, tf, .. } = &first else {
        panic!("the file's inputs: {first:?}")
    };
    assert_eq!(status, "optimal");
    assert!((tf - 68.75).abs() < 0.01, "tf {tf}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Seeded draws of the step-grid search crate's comparison besides the file's inputs. A draw
/// is a search of about 6 fixed-tf SCvx loops at 8–21 nodes of a point mass: about 0.5 s in
/// process and in the crate (0.9 s in process while the crate's build runs beside it).
const STEP_DRAWS: usize = 8;

/// compiler/tests/fixtures/emit_step_search.descent StepSearch (`time = search(10 s .. 40 s)`
/// on `step = 2 s`, a window in percent and one in seconds), emitted: runtime's tf search on
/// the multiples of the step, each tf its own node count, each node count's subproblem
/// structure built the first time a search reaches it (rows, reference and subproblem made at
/// that node count and tf from the row rules) and restarted after. The crate's own tests pass
/// (at the file's inputs every tf tried, in order, with its status and node count, is `descent
/// solve`'s at emit; a second solve at the same inputs builds no structure and gives the same
/// answer bit for bit), it is clippy-clean, and at the file's inputs and at seeded draws it
/// answers as the in-process search: the same outcome, status and node count, tf and objective
/// within 1e-8 relative, states and controls within 1e-6. At the file's inputs: 24 s on 13
/// nodes, after 6 tf on 6 node counts.
#[test]
fn the_step_grid_search_crate_agrees_with_the_in_process_search() {
    let file = "compiler/tests/fixtures/emit_step_search.descent";
    let dir = temp("stepsearch");
    emit_with(file, "StepSearch", &dir, &[]);
    let lib = read(&dir, "src/lib.rs");
    assert!(
        lib.contains("pub const GRID: runtime::lossless::step::Grid = runtime::lossless::step::Grid::Step(2.0_f64);"),
        "the grid is a constant"
    );
    assert!(
        lib.contains("runtime::successive::search::TfGrid::Step(2.0_f64)"),
        "runtime's search on the step grid"
    );
    assert!(
        lib.contains("pub const ROWS_MOVE_WITH_TF: bool = true;")
            && lib.contains("pub fn formulation_on<D: Dynamics>"),
        "the rows are made at each node count and tf"
    );
    let program = compiler::check_file(workspace().join(file)).expect("the fixture checks");
    let mission = program
        .mission("StepSearch")
        .expect("StepSearch")
        .ir
        .clone();
    let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    // The in-process search at the file's inputs visits several node counts (else this test
    // would not test the cache of structures).
    let solved = compiler::solve_ir(&mission, &inputs, &compiler::Options::default())
        .expect("the file's inputs solve");
    let compiler::solution::Details::Successive(d) = &solved.details else {
        panic!("a successive solve")
    };
    let counts: std::collections::BTreeSet<usize> = d.search.iter().map(|t| t.nodes).collect();
    assert!(counts.len() >= 4, "node counts visited: {counts:?}");
    for t in &d.search {
        assert_eq!(t.nodes, (t.tf / 2.0).round() as usize + 1, "{t:?}");
    }
    let mut g = Lcg(0x5eed_0010_57e9);
    let mut sets: Vec<Vec<Tensor>> = vec![inputs];
    sets.extend((0..STEP_DRAWS).map(|_| draw(&mission, &mut g)));
    assert_ne!(sets[1], sets[0], "the draws move the inputs");
    let stdin: String = sets.iter().map(|s| line(s)).collect();
    let guard = shared_target();
    let start = Instant::now();
    let out = cargo(&dir, &["test", "--offline", "--release"]);
    eprintln!("StepSearch's build and tests: {:?}", start.elapsed());
    let text = String::from_utf8_lossy(&out.stdout);
    for t in [
        "solves_the_files_inputs_as_descent_solve_did",
        "an_input_that_is_not_a_number_is_an_error_not_a_panic",
        "a_solve_at_new_inputs_fills_the_structure_built_once",
        "an_scvx_iteration_allocates_only_clarabels_solve",
    ] {
        assert!(text.contains(&format!("test {t} ... ok")), "{t}: {text}");
    }
    clippy_clean(&dir);
    cargo(
        &dir,
        &[
            "build",
            "--offline",
            "--release",
            "--example",
            "solve_lines",
        ],
    );
    let start = Instant::now();
    let lines = solve_lines(&stdin);
    let emitted_time = start.elapsed();
    drop(guard);
    assert_eq!(lines.len(), sets.len(), "one line per input set");
    let start = Instant::now();
    let mut kinds = std::collections::BTreeMap::new();
    let mut nodes = std::collections::BTreeSet::new();
    for (k, (inputs, line)) in sets.iter().zip(&lines).enumerate() {
        let emitted = parse_line(line);
        if let emitted::Outcome::Solved { nodes: n, .. } = &emitted {
            nodes.insert(*n);
        }
        let kind = agree(
            &format!("StepSearch draw {k} ({inputs:?})"),
            &emitted,
            &in_process(&mission, inputs),
            1e-8,
            1e-6,
        );
        *kinds.entry(kind).or_insert(0) += 1;
    }
    eprintln!(
        "{} input sets (the file's and {STEP_DRAWS} draws): {kinds:?}, answers on node counts {nodes:?}; emitted crate {emitted_time:?}, in process {:?}",
        sets.len(),
        start.elapsed()
    );
    let first = parse_line(&lines[0]);
    let emitted::Outcome::Solved {
        status, tf, nodes, ..
    } = &first
    else {
        panic!("the file's inputs: {first:?}")
    };
    assert_eq!(status, "optimal");
    assert_eq!((*tf, *nodes), (24.0, 13), "tf {tf} on {nodes} nodes");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tf search is refused where the crate could not repeat it: with a window in seconds on a
/// `nodes = N` grid (its nodes move with tf at the one node count) at that constraint; E0701,
/// nothing written. (On a `step` grid each tf has its own structure: it emits, above.)
#[test]
fn a_search_with_a_window_in_seconds_on_a_nodes_grid_is_refused() {
    let file = "tests/ui/emit/successive_search_seconds.descent";
    let dir = temp("refused");
    let out = emitted::descent(&["emit", file, "--out", dir.to_str().expect("UTF-8")]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{file}: {err}");
    assert!(
        err.contains("error[E0701]") && err.contains("its nodes move with tf"),
        "{file}: {err}"
    );
    assert!(!dir.exists(), "nothing written for {file}");
}

/// szmuk2018_6dof Spatial (the 3-D case), emitted: the crate's answer at the file's inputs is
/// the in-process solve's (status, tf and objective to 1e-8 relative, trajectory to 1e-6).
#[test]
fn the_spatial_crate_agrees_with_the_in_process_solve_at_the_files_inputs() {
    let file = "missions/szmuk2018_6dof.descent";
    let dir = temp("spatial");
    emit_with(file, "Spatial", &dir, &[]);
    let program = compiler::check_file(workspace().join(file)).expect("the file checks");
    let mission = program.mission("Spatial").expect("Spatial").ir.clone();
    let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let guard = shared_target();
    cargo(
        &dir,
        &[
            "build",
            "--offline",
            "--release",
            "--example",
            "solve_lines",
        ],
    );
    let lines = solve_lines(&line(&inputs));
    drop(guard);
    let [line] = &lines[..] else {
        panic!("one line: {lines:?}")
    };
    let emitted = parse_line(line);
    let kind = agree(
        "Spatial at the file's inputs",
        &emitted,
        &in_process(&mission, &inputs),
        1e-8,
        1e-6,
    );
    assert_eq!(kind, "optimal", "{emitted:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A crate's status is `descent solve`'s when the loop does not converge too: the Planar case
/// stopped after 3 SCvx iterations, and a point-mass hover whose loop hits its `iterations = 30`
/// (compiler/tests/fixtures/emit_statuses.descent): `max_iterations` on both sides, with the
/// same last iterate (1e-6), not `optimal`.
#[test]
fn a_loop_that_stops_short_is_max_iterations_in_the_crate_as_in_process() {
    let file = "compiler/tests/fixtures/emit_statuses.descent";
    let program = compiler::check_file(workspace().join(file)).expect("the fixture checks");
    for name in ["Short", "Hover"] {
        let dir = temp(&format!("status-{name}"));
        emit_with(file, name, &dir, &[]);
        let mission = program.mission(name).expect("the mission").ir.clone();
        let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
        let guard = shared_target();
        cargo(
            &dir,
            &[
                "build",
                "--offline",
                "--release",
                "--example",
                "solve_lines",
            ],
        );
        let lines = solve_lines(&line(&inputs));
        drop(guard);
        let kind = agree(
            &format!("{name} at the file's inputs"),
            &parse_line(&lines[0]),
            &in_process(&mission, &inputs),
            1e-8,
            1e-6,
        );
        assert_eq!(kind, "solved, neither optimal nor inaccurate", "{name}");
        assert!(
            lines[0].starts_with("solved MaxIterations "),
            "{name}: {}",
            lines[0]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Every shipped successive mission but WindSearch (its tf search has its own test), at the file's
/// inputs: the crate's answer is the in-process solve's — the same outcome and status, tf and
/// objectives to 1e-8 relative (an `integral` objective is the generated trapezoid), the
/// trajectory to 1e-6 — and the post-solve checks find the same constraints violated (a `rate`
/// constraint is the generated forward difference); each crate is clippy-clean (tables,
/// `integral`, `rate` generated). The 6-DoF missions have their own tests
/// above. 2.5–5 min on a loaded two-core machine, most of it titan_6dof's in-process solve
/// (35–65 s; its crate 6–12 s) and the six crates' builds and lints (12–27 s each).
#[test]
fn every_emitted_successive_mission_agrees_with_the_in_process_solve_at_the_files_inputs() {
    let root = workspace();
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(root.join("missions"))
        .expect("missions/")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "descent"))
        .filter(|p| !p.ends_with("szmuk2018_6dof.descent"))
        .collect();
    files.sort();
    let mut compared = Vec::new();
    for f in &files {
        let program = compiler::check_file(f).unwrap_or_else(|d| panic!("{}: {d}", f.display()));
        for m in program.missions() {
            // WindSearch (a tf search) has its own test above.
            if m.method.method != runtime::Method::Successive || m.ir.name == "WindSearch" {
                continue;
            }
            let name = m.ir.name.clone();
            let dir = temp(&format!("every-{name}"));
            let out = emitted::descent(&[
                "emit",
                f.to_str().expect("UTF-8"),
                "--mission",
                &name,
                "--out",
                dir.to_str().expect("UTF-8"),
            ]);
            assert!(
                out.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            std::fs::copy(root.join("Cargo.lock"), dir.join("Cargo.lock")).expect("lock");
            let inputs: Vec<Tensor> = m.ir.inputs.iter().map(|i| i.value.clone()).collect();
            let start = Instant::now();
            let guard = shared_target();
            cargo(
                &dir,
                &[
                    "build",
                    "--offline",
                    "--release",
                    "--example",
                    "solve_lines",
                ],
            );
            clippy_clean(&dir);
            let built = start.elapsed();
            let lines = solve_lines(&line(&inputs));
            drop(guard);
            let emitted_at = start.elapsed() - built;
            let start = Instant::now();
            let expected = in_process(m.ir, &inputs);
            let kind = agree(
                &format!("{} {name}", f.display()),
                &parse_line(&lines[0]),
                &expected,
                1e-8,
                1e-6,
            );
            eprintln!(
                "{name}: {kind}; build {built:?}, crate {emitted_at:?}, in process {:?}",
                start.elapsed()
            );
            compared.push(name);
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    compared.sort();
    assert_eq!(
        compared,
        ["Banded", "Drag", "Example", "Ideal", "OnPolar", "Wind"],
        "the shipped successive missions emitted (titan_gcold's WindSearch is tested above)"
    );
}
