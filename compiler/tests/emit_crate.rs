//! `descent emit` end to end: the crates it writes build and solve, their answers are the
//! in-process solve's at random inputs (the equivalence harness of issue 10), and its bad-input
//! paths write nothing.
//!
//! Emitted crates build with `cargo --offline --release` into one shared target directory,
//! `target/emit` of this workspace (CI builds `descent-runtime` and Clarabel there once for
//! every crate), with this workspace's `Cargo.lock` so that they resolve the same versions.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use compiler::ir::Tensor;

mod emitted;
use emitted::{
    agree, build_and_solve_lines, cargo, clippy_clean, descent, draw, emit_with, in_process, line,
    parse_line, shared_target, temp, workspace, Lcg,
};

/// Emits `mission` of `file` into `dir`, with the workspace's lock file beside it.
fn emit(file: &str, mission: &str, dir: &Path) {
    emit_with(file, mission, dir, &[]);
}

fn listing(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_quickstart_crate_builds_passes_its_tests_and_meets_the_reference() {
    let dir = temp("quickstart");
    // With the criterion bench, so that the lint below builds benches/resolve.rs too.
    emit_with("missions/quickstart.descent", "Fig7", &dir, &["--bench"]);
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
    let toml = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    let deps: Vec<&str> = toml
        .split("[dependencies]")
        .nth(1)
        .unwrap()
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
    // The workspace's Clarabel, so that the crate and runtime share one.
    let root = std::fs::read_to_string(workspace().join("Cargo.toml")).unwrap();
    assert!(
        root.contains(&format!(
            "clarabel = \"{}\"",
            compiler::emit::CLARABEL_VERSION
        )),
        "the emitted Clarabel version is the workspace's"
    );
    let lib = std::fs::read_to_string(dir.join("src/lib.rs")).unwrap();
    assert!(
        lib.contains("// quickstart.descent:47 glide_slope(r, 4 deg)"),
        "constraints are commented with their spans"
    );
    assert!(lib.contains("pub r0: [f64; 3],") && lib.contains("pub v0: [f64; 3],"));
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(readme.contains("| `r0` | m |") && readme.contains("| `v0` | m/s |"));

    // refs/cases.md, Açıkmeşe & Ploen 2007 Fig. 7: an independent solution at dt = 1 s uses
    // 398.22 kg at 78 s; the trapezoid's −Δt²/12 term and the solvers' tolerances move it by
    // about 0.1 kg, so 0.2 kg (0.05 %), as runtime/tests/lossless_rows.rs. Fuel is the initial
    // mass (1905 kg, held at node 0 to the solver's tolerance, 1e-5 kg) less the final.
    std::fs::write(
        dir.join("tests/reference.rs"),
        "use fig7_solver::{Inputs, Solver};\n\n\
         #[test]\n\
         fn fig7_meets_the_independent_solution() {\n    \
             let s = Solver::new().solve(&Inputs::default()).expect(\"a solution\");\n    \
             assert_eq!(s.tf, 78.0);\n    \
             assert!((s.objective[0] - 398.22).abs() < 0.2, \"fuel {}\", s.objective[0]);\n    \
             assert!((1905.0 - s.final_mass - s.objective[0]).abs() < 1e-5);\n\
         }\n",
    )
    .unwrap();
    let guard = shared_target();
    let out = cargo(&dir, &["test", "--offline", "--release"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let passed: usize = text
        .lines()
        .filter_map(|l| l.strip_prefix("test result: ok. "))
        .filter_map(|l| l.split(' ').next()?.parse::<usize>().ok())
        .sum();
    assert!(passed >= 3, "emitted tests passed: {passed}\n{text}");
    // Clippy-clean (CI's lint) with every target, the bench included, where clippy is
    // installed; else the bench is at least type-checked.
    if !clippy_clean(&dir) {
        cargo(&dir, &["check", "--offline", "--release", "--benches"]);
    }
    drop(guard);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_emit_writes_nothing_it_should_not() {
    let dir = temp("bad");
    // A non-empty directory that holds no previous emit is refused, and left as it was.
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let before = listing(&dir);
    let out = descent(&[
        "emit",
        "missions/quickstart.descent",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("holds no previous emit"));
    assert_eq!(listing(&dir), before, "nothing written");
    std::fs::remove_dir_all(&dir).unwrap();

    // A previous emit of the same mission is overwritten.
    let out = descent(&[
        "emit",
        "missions/quickstart.descent",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let lib = dir.join("src/lib.rs");
    let first = std::fs::read_to_string(&lib).unwrap();
    std::fs::write(&lib, "// edited\n").unwrap();
    let out = descent(&[
        "emit",
        "missions/quickstart.descent",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert_eq!(std::fs::read_to_string(&lib).unwrap(), first);
    // ... but not by another mission.
    let out = descent(&[
        "emit",
        "missions/acikmese2007_fig5.descent",
        "--mission",
        "Fig5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("another mission"));
    assert_eq!(std::fs::read_to_string(&lib).unwrap(), first);
    std::fs::remove_dir_all(&dir).unwrap();

    // A mission that does not check: its diagnostics, nothing written.
    let src = temp("broken.descent");
    std::fs::write(
        &src,
        "mission M {\n    model point_mass(g = [0, 0, -3.7] m/s^2, alpha = 5e-4 s/m)\n    minimize fuel +\n}\n",
    )
    .unwrap();
    let out = descent(&[
        "emit",
        src.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("error"));
    assert!(!dir.exists(), "nothing written");
    // A mission that cannot be emitted (successive, a tf search on a `nodes = N` grid with a
    // window in seconds): E0701, nothing written.
    let out = descent(&[
        "emit",
        "tests/ui/emit/successive_search_seconds.descent",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("E0701"));
    assert!(!dir.exists(), "nothing written");
    let _ = std::fs::remove_file(&src);
}

/// Issue 10 item 4: every shipped lossless mission, emitted, against `compiler::solve` at
/// seeded random inputs around the file's values: the same status, objective within 1e-8
/// relative, trajectories within 1e-6 (relative to max(1, |value|), SI); infeasible draws
/// must agree too. 100 draws for the quickstart (the count); 10 for each other
/// mission, to keep the test within CI time (about 0.5 s a draw for both solves on a loaded
/// two-core machine, 15 more missions).
#[test]
fn emitted_crates_agree_with_the_in_process_solve_at_random_inputs() {
    let root = workspace();
    let mut missions: Vec<(String, String)> = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("missions"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "descent"))
        .collect();
    files.sort();
    let mut programs = BTreeMap::new();
    for f in &files {
        let program = compiler::check_file(f).unwrap_or_else(|d| panic!("{}: {d}", f.display()));
        let rel = f
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        for m in program.missions() {
            if m.method.method == runtime::Method::Lossless {
                missions.push((rel.clone(), m.ir.name.clone()));
            }
        }
        programs.insert(rel, program);
    }
    assert!(missions.len() >= 10, "{missions:?}");

    let mut g = Lcg(0x5eed_0010_e417);
    let mut compared = 0;
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for (file, name) in &missions {
        let mission = programs[file].mission(name).unwrap().ir.clone();
        let dir = temp(&format!("eq-{}-{name}", file.replace(['/', '.'], "_")));
        emit(file, name, &dir);
        let draws = if file.ends_with("quickstart.descent") {
            100
        } else {
            10
        };
        let sets: Vec<Vec<Tensor>> = (0..draws).map(|_| draw(&mission, &mut g)).collect();
        let stdin: String = sets.iter().map(|s| line(s)).collect();
        let lines = build_and_solve_lines(&dir, &stdin);
        assert_eq!(lines.len(), draws, "{name}: one line per draw");
        for (k, (inputs, line)) in sets.iter().zip(&lines).enumerate() {
            let what = format!("{file} {name} draw {k} ({inputs:?})");
            // The same driver on the same program: tf to 1e-12 (a search lands on the same
            // grid point).
            let kind = agree(
                &what,
                &parse_line(line),
                &in_process(&mission, inputs),
                1e-12,
                1e-6,
            );
            *kinds.entry(kind).or_default() += 1;
            compared += 1;
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    eprintln!(
        "{compared} draws over {} missions: {kinds:?}",
        missions.len()
    );
    let solved = kinds.get("optimal").copied().unwrap_or(0);
    let inaccurate = kinds.get("inaccurate").copied().unwrap_or(0);
    assert!(solved + inaccurate >= compared / 2, "{kinds:?}");
    // The Fig. 10 missions' relaxation is loose at every draw (a vertical descent from rest):
    // the harness compares `inaccurate` too, not only the driver's `optimal`.
    assert!(inaccurate >= 10, "{kinds:?}");
}

/// Açıkmeşe & Ploen 2007 Fig. 10 (missions/acikmese2007_fig10.descent): `descent solve` finds
/// the relaxation loose where the thrust flips from down to up and says `inaccurate` (E0606).
/// The emitted crate runs the same post-solve checks and says so too, naming the same nodes;
/// its own tests (`tests/solve.rs`, recorded at emit) pin the status, the violated constraints
/// and the loose nodes against `descent solve`'s.
#[test]
fn the_fig10_crate_reports_inaccurate_like_descent_solve() {
    let file = "missions/acikmese2007_fig10.descent";
    let program = compiler::check_file(workspace().join(file)).unwrap();
    let mission = program.mission("Fig10").unwrap().ir.clone();
    let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let s = compiler::solve_ir(&mission, &inputs, &compiler::Options::default()).unwrap();
    assert_eq!(s.status, runtime::ReportStatus::Inaccurate);
    assert!(s.diagnostics.iter().any(|d| d.code == "E0606"));
    let compiler::solution::Details::Lossless(d) = &s.details else {
        panic!("a lossless solve")
    };
    // The file's own account: loose at the one node where the thrust flips from down to up
    // (t = 13 s at step = 1 s), where the thrust then violates its lower bound.
    assert_eq!(d.loose_nodes, vec![13]);
    // The driver alone would have said optimal: the checks are what makes it inaccurate.
    assert_eq!(
        runtime::ReportStatus::from(d.solver_status),
        runtime::ReportStatus::Optimal
    );

    let dir = temp("fig10");
    emit(file, "Fig10", &dir);
    let recorded = std::fs::read_to_string(dir.join("tests/solve.rs")).unwrap();
    assert!(
        recorded.contains("runtime::ReportStatus::Inaccurate"),
        "the emitted test pins the status:\n{recorded}"
    );
    std::fs::write(
        dir.join("tests/inaccurate.rs"),
        format!(
            "use fig10_solver::{{Inputs, Solver}};\n\n\
             #[test]\n\
             fn the_relaxation_is_loose_where_descent_solve_found_it() {{\n    \
                 let s = Solver::new().solve(&Inputs::default()).expect(\"a solution\");\n    \
                 assert_eq!(s.status, runtime::ReportStatus::Inaccurate);\n    \
                 assert_eq!(s.loose_nodes, {loose:?});\n    \
                 let why = s.violations();\n    \
                 assert!(why.iter().any(|w| w.starts_with(\"the relaxation ‖u‖ ≤ σ is loose at node(s) {loose:?}\")), \"{{why:#?}}\");\n    \
                 assert!(why.iter().any(|w| w.starts_with(\"acikmese2007_fig10.descent:38 norm(T) in MSL.thrust_min .. MSL.thrust_max: violated at node(s) [13]\")), \"{{why:#?}}\");\n\
             }}\n",
            loose = d.loose_nodes
        ),
    )
    .unwrap();
    let guard = shared_target();
    let out = cargo(&dir, &["test", "--offline", "--release"]);
    drop(guard);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("test the_relaxation_is_loose_where_descent_solve_found_it ... ok")
            && text.contains("test its_status_and_what_is_violated_are_descent_solves ... ok"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A constraint that calls a table (a floor on the altitude that falls from 300 m to −10 m
/// over 20–60 s): the crate computes it with the table's lookup generated into its functions
/// (`emit::expr`), and its own tests hold its answer to `descent solve`'s recorded at emit. The
/// floor binds — without it (a floor of 0 m) the optimum is 74 s and 390.70 kg of fuel — so a
/// table read wrongly would not give `descent solve`'s 77 s and 398.03 kg.
#[test]
fn a_crate_whose_constraint_calls_a_table_answers_as_descent_solve() {
    let src = temp("floor.descent");
    std::fs::write(&src, FLOOR).unwrap();
    let program = compiler::check_file(&src).unwrap();
    let mission = program.mission("FloorFig7").unwrap().ir.clone();
    let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let s = compiler::solve_ir(&mission, &inputs, &compiler::Options::default()).unwrap();
    assert_eq!((s.status, s.tf), (runtime::ReportStatus::Optimal, 77.0));
    assert!((s.objective[0] - 398.03).abs() < 0.01, "{:?}", s.objective);

    let dir = temp("floor");
    let out = descent(&[
        "emit",
        src.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::copy(workspace().join("Cargo.lock"), dir.join("Cargo.lock")).unwrap();
    let lib = std::fs::read_to_string(dir.join("src/lib.rs")).unwrap();
    assert!(
        lib.contains("const T0_KEYS: [f64; 4]"),
        "the table is in the crate"
    );
    let guard = shared_target();
    let out = cargo(&dir, &["test", "--offline", "--release", "--test", "solve"]);
    drop(guard);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("test solves_the_files_inputs_as_descent_solve_did ... ok")
            && text.contains("test its_status_and_what_is_violated_are_descent_solves ... ok"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&src);
}

const FLOOR: &str = "table Floor(t: s) -> scalar[m] {
    0 s => 300 m
    20 s => 300 m
    60 s => -10 m
    150 s => -10 m
}

mission FloorFig7 {
    model point_mass(g = [0, 0, -3.7114] m/s^2, alpha = 5.09e-4 s/m)

    input r0 = [2000, 0, 1500] m
    input v0 = [100, 0, -75] m/s

    initial {
        r = r0
        v = v0
        m = 1905 kg
    }
    final {
        r = [0, 0, 0] m
        v = [0, 0, 0] m/s
        m >= 1505 kg
    }

    minimize fuel

    subject to {
        norm(T) in 4971 N .. 13258 N
        altitude(r) >= Floor(t)
    }

    horizon {
        step = 1 s
        time = search(20 s .. 150 s)
    }
    convexify lossless
}
";
