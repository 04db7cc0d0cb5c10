//! `descent emit` on the command line: the bad-input contract (a file that does not check gives
//! its diagnostics and writes nothing; a non-empty `--out` without a previous emit of the same
//! mission is refused and left as it was), and this build's refusal of every mission with
//! E0701, exit 3, nothing written.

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

#[test]
fn this_build_refuses_every_shipped_mission_with_e0701_and_writes_nothing() {
    let out = temp("e0701");
    let o = descent(&["emit", &quickstart(), "--out", s(&out), "--name", "q"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("error[E0701]"), "{err}");
    assert!(err.contains("mission `Fig7`"), "{err}");
    assert!(err.contains("lossless"), "{err}");
    assert!(!out.exists(), "nothing written");
    // Every mission of every shipped file, with the method in the note.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let file = entry.unwrap().path();
        if file.extension().is_none_or(|e| e != "descent") {
            continue;
        }
        let program = compiler::check_file(&file).unwrap();
        for m in program.missions() {
            let o = descent(&["emit", s(&file), "--mission", m.name(), "--out", s(&out)]);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(3), "{}: {err}", m.name());
            assert!(err.contains("error[E0701]"), "{err}");
            assert!(
                err.contains("lossless solve")
                    || err.contains("successive convexification is not emitted"),
                "{err}"
            );
            assert!(!out.exists(), "nothing written");
            seen += 1;
        }
    }
    assert!(seen >= 20, "{seen} missions");
}
