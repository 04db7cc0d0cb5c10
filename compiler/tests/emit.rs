//! `descent emit` on the command line: the bad-input contract (a file that does not check gives
//! its diagnostics and writes nothing; a non-empty `--out` without a previous emit of the same
//! mission is refused and left as it was), every shipped mission emitted or
//! refused with E0701, exit 3, nothing written (what is not generated yet), and `--bench`'s extra
//! files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn descent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(args)
        .output()
        .expect("descent runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("descent-emit-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn quickstart() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../missions/quickstart.descent")
        .display()
        .to_string()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_file_that_does_not_check_gives_its_diagnostics_and_writes_nothing() {
    let dir = temp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.descent");
    std::fs::write(
        &file,
        "mission M {\n    model point_mass(g = [0, 0, -3.71] m/s^2, alpha = 5e-4 s/m)\n    subject to { norm(T) <= 3 kg }\n}\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = descent(&["emit", s(&file), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E03"), "{}", stderr(&o));
    assert!(!out.exists(), "nothing written");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unknown_mission_is_e0218_and_writes_nothing() {
    let out = temp("unknown");
    let o = descent(&["emit", &quickstart(), "--mission", "Fig8", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("E0218"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("did you mean `Fig7`?"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

#[test]
fn a_non_empty_out_without_a_previous_emit_is_refused_and_left_alone() {
    let out = temp("busy");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = descent(&["emit", &quickstart(), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("is not empty and holds no previous emit"),
        "{}",
        stderr(&o)
    );
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(left.len(), 1);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    // Another mission's emit is refused too.
    std::fs::remove_file(out.join("notes.txt")).unwrap();
    std::fs::write(
        out.join(compiler::emit::MARKER),
        compiler::emit::marker("quickstart.descent", "Fig5"),
    )
    .unwrap();
    let o = descent(&["emit", &quickstart(), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("another mission"), "{}", stderr(&o));
    std::fs::remove_dir_all(&out).unwrap();
}

/// Every mission of every shipped file: a lossless one emits a crate (its marker names the
/// mission; compiler/tests/emit_crate.rs builds and runs such crates); a successive one emits
/// one too (compiler/tests/emit_successive.rs builds and compares them), `time = search` on a
/// `nodes` grid included. A refusal (E0701) writes nothing; no shipped mission is refused: none
/// folds an input's value into its formulation (`emit`'s check formulates it again with no
/// input readable), searches tf on a `step` grid under successive convexification or gives a
/// window in seconds with a tf search.
#[test]
fn every_shipped_mission_emits_or_is_refused_with_e0701_and_writes_nothing() {
    let out = temp("every");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions");
    let (mut emitted, mut successive, mut refused) = (0, Vec::new(), 0);
    for entry in std::fs::read_dir(&dir).unwrap() {
        let file = entry.unwrap().path();
        if file.extension().is_none_or(|e| e != "descent") {
            continue;
        }
        let file_name = file.file_name().unwrap().to_str().unwrap().to_string();
        let program = compiler::check_file(&file).unwrap();
        for m in program.missions() {
            let o = descent(&["emit", s(&file), "--mission", m.name(), "--out", s(&out)]);
            let err = stderr(&o);
            let lossless = m.method.method == runtime::Method::Lossless;
            if o.status.code() == Some(0) {
                assert!(out.join("Cargo.toml").is_file(), "{}", m.name());
                assert!(out.join("src/lib.rs").is_file(), "{}", m.name());
                assert!(out.join("tests/solve.rs").is_file(), "{}", m.name());
                assert_eq!(
                    std::fs::read_to_string(out.join(compiler::emit::MARKER)).unwrap(),
                    compiler::emit::marker(&file_name, m.name())
                );
                std::fs::remove_dir_all(&out).unwrap();
                if lossless {
                    emitted += 1;
                } else {
                    successive.push(format!("{file_name} {}", m.name()));
                }
            } else {
                assert!(!lossless, "{}: {err}", m.name());
                assert_eq!(o.status.code(), Some(3), "{}: {err}", m.name());
                assert!(err.contains("error[E0701]"), "{err}");
                assert!(!out.exists(), "nothing written for {}", m.name());
                refused += 1;
            }
        }
    }
    assert!(emitted >= 15, "{emitted} lossless missions emitted");
    successive.sort();
    assert_eq!(
        successive,
        [
            "parafoil_kinematic.descent Banded",
            "parafoil_kinematic.descent OnPolar",
            "szmuk2016_drag.descent Drag",
            "szmuk2018_6dof.descent Planar",
            "szmuk2018_6dof.descent Spatial",
            "titan_6dof.descent Example",
            "titan_gcold.descent Ideal",
            "titan_gcold.descent Wind",
            "titan_gcold.descent WindSearch",
        ],
        "the successive missions emitted"
    );
    assert_eq!(refused, 0, "no shipped mission refused");
}

#[test]
fn bench_adds_the_resolve_bench_and_criterion_as_a_dev_dependency_only_when_asked() {
    let plain = temp("plain");
    let o = descent(&["emit", &quickstart(), "--out", s(&plain)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!plain.join("benches").exists(), "no bench by default");
    let toml = std::fs::read_to_string(plain.join("Cargo.toml")).unwrap();
    assert!(!toml.contains("criterion"), "{toml}");

    let bench = temp("bench");
    let o = descent(&["emit", &quickstart(), "--out", s(&bench), "--bench"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let code = std::fs::read_to_string(bench.join("benches/resolve.rs")).unwrap();
    assert!(code.contains("floor: bare Clarabel solve") && code.contains("Engine::run"));
    let toml = std::fs::read_to_string(bench.join("Cargo.toml")).unwrap();
    let dev = toml
        .split("[dev-dependencies]")
        .nth(1)
        .expect("dev-dependencies");
    assert!(dev.trim_start().starts_with("criterion = "), "{toml}");
    assert!(
        toml.contains("[[bench]]\nname = \"resolve\"\nharness = false"),
        "{toml}"
    );
    // The solver's own dependencies are unchanged: runtime and Clarabel.
    let deps = toml
        .split("[dependencies]")
        .nth(1)
        .unwrap()
        .split("[dev-dependencies]")
        .next()
        .unwrap();
    assert!(!deps.contains("criterion"), "{toml}");
    // A successive crate's bench (the SCvx iteration against its subproblem's bare solve):
    // criterion a dev-dependency there too.
    let succ = temp("bench-successive");
    let planar = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/szmuk2018_6dof.descent");
    let o = descent(&[
        "emit",
        s(&planar),
        "--mission",
        "Planar",
        "--out",
        s(&succ),
        "--bench",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bench_rs = std::fs::read_to_string(succ.join("benches/resolve.rs")).expect("the bench");
    assert!(bench_rs.contains("measure::run"), "{bench_rs}");
    let toml = std::fs::read_to_string(succ.join("Cargo.toml")).expect("Cargo.toml");
    let (deps, dev) = toml
        .split_once("[dev-dependencies]")
        .expect("dev-dependencies");
    assert!(
        !deps.contains("criterion") && dev.contains("criterion"),
        "{toml}"
    );
    let _ = std::fs::remove_dir_all(&succ);
    let _ = std::fs::remove_dir_all(&plain);
    let _ = std::fs::remove_dir_all(&bench);
}
