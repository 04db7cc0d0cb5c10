//! What the tests of emitted crates share (`mod emitted;` in compiler/tests/emit*.rs): the
//! workspace, cargo in the shared target directory and the lock that guards it, `descent emit`
//! through the CLI, and the seeded draws of inputs.
//!
//! Emitted crates build with `cargo --offline --release` into one shared target directory,
//! `target/emit` of this workspace (CI builds `descent-runtime` and Clarabel there once for
//! every crate and every test binary: the same flags everywhere, so nothing is rebuilt), with
//! this workspace's `Cargo.lock` so that they resolve the same versions.
#![allow(dead_code)] // each test file uses its part

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;

use compiler::ir::{Dim, Mission, Tensor};

/// Held from a cargo build in the shared target directory to the last use of what it built
/// (every emitted crate's example is `target/emit/release/examples/solve_lines`).
pub static SHARED_TARGET: Mutex<()> = Mutex::new(());

/// The lock on the shared target directory (a test that panicked while holding it leaves it
/// usable).
pub fn shared_target() -> std::sync::MutexGuard<'static, ()> {
    SHARED_TARGET.lock().unwrap_or_else(|e| e.into_inner())
}

pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .expect("the workspace root")
}

/// The shared target directory: `target/emit`, or `$DESCENT_EMIT_TARGET` (relative to the
/// workspace) for a test binary that must not share it with the others — the ignored full
/// harness (emit_equivalence.rs), whose crates' `solve_lines` would otherwise replace theirs
/// when both run at once.
pub fn emit_target() -> PathBuf {
    workspace().join(std::env::var("DESCENT_EMIT_TARGET").unwrap_or_else(|_| "target/emit".into()))
}

/// The shared target directory's release output (`examples/solve_lines` is in it).
pub fn release_dir() -> PathBuf {
    emit_target().join("release")
}

/// A scratch directory for this test process, removed if it exists.
pub fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("descent-emit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `cargo ARGS` in `dir` with the shared target directory; panics with its output unless it
/// succeeds.
pub fn cargo(dir: &Path, args: &[&str]) -> Output {
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(args)
        .current_dir(dir)
        .env("CARGO_TARGET_DIR", emit_target())
        .stdin(Stdio::null())
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo {args:?} in {}:\n{}\n{}",
        dir.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Whether `cargo clippy` is installed (CI's lint runs where it is).
pub fn has_clippy() -> bool {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["clippy", "--version"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// `cargo clippy --all-targets -D warnings` of the crate in `dir` (CI's lint) where clippy is
/// installed; whether it ran.
pub fn clippy_clean(dir: &Path) -> bool {
    if !has_clippy() {
        return false;
    }
    cargo(
        dir,
        &[
            "clippy",
            "--offline",
            "--release",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    );
    true
}

/// `rustfmt --check` of `files` when rustfmt is installed: `None` without it, else whether
/// they are formatted (with rustfmt's complaint).
pub fn rustfmt_check(files: &[PathBuf]) -> Option<Result<(), String>> {
    let out = Command::new("rustfmt")
        .args(["--check", "--edition", "2021"])
        .args(files)
        .output()
        .ok()?;
    Some(if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stdout).into_owned())
    })
}

/// `descent ARGS` from the workspace root.
pub fn descent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(args)
        .current_dir(workspace())
        .output()
        .expect("descent runs")
}

/// `descent emit file --mission mission --out dir [flags]`, with the workspace's lock file
/// beside the crate.
pub fn emit_with(file: &str, mission: &str, dir: &Path, flags: &[&str]) {
    let mut args = vec![
        "emit",
        file,
        "--mission",
        mission,
        "--out",
        dir.to_str().expect("a UTF-8 path"),
    ];
    args.extend_from_slice(flags);
    let out = descent(&args);
    assert!(
        out.status.success(),
        "emit {file} {mission}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::copy(workspace().join("Cargo.lock"), dir.join("Cargo.lock")).expect("Cargo.lock");
}

/// A small deterministic generator (64-bit LCG, top bits): draws only need to be spread.
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [1 − w, 1 + w].
    pub fn factor(&mut self, w: f64) -> f64 {
        1.0 + w * (2.0 * self.next() - 1.0)
    }
}

const LENGTH: Dim = Dim {
    length: 1,
    mass: 0,
    time: 0,
};
const VELOCITY: Dim = Dim {
    length: 1,
    mass: 0,
    time: -1,
};
const MASS: Dim = Dim {
    length: 0,
    mass: 1,
    time: 0,
};

/// The dimension an input stands for: its own, or, under `units nondimensional` (where inputs
/// carry none), that of the state an end condition sets equal to it (`r = r0`).
fn dimension(mission: &Mission, input: usize) -> Dim {
    use compiler::ir::{ConstraintExpr, Node, Relation};
    let own = mission.inputs[input].dim;
    if own != Dim::default() {
        return own;
    }
    for c in &mission.constraints {
        if let ConstraintExpr::Compare {
            lhs,
            rel: Relation::Eq,
            rhs,
        } = c.expr
        {
            if let (Node::State(s), Node::Input(i)) =
                (mission.exprs.node(lhs), mission.exprs.node(rhs))
            {
                if *i == input {
                    return mission.model.states[*s].dim;
                }
            }
        }
    }
    own
}

/// The draw around the file's values: positions and velocities ±20 %, masses ±5 %
/// (each entry its own factor); inputs of other units are kept.
pub fn draw(mission: &Mission, g: &mut Lcg) -> Vec<Tensor> {
    mission
        .inputs
        .iter()
        .enumerate()
        .map(|(k, i)| {
            let w = match dimension(mission, k) {
                d if d == LENGTH || d == VELOCITY => 0.2,
                d if d == MASS => 0.05,
                _ => 0.0,
            };
            Tensor {
                shape: i.value.shape,
                data: i.value.data.iter().map(|x| x * g.factor(w)).collect(),
            }
        })
        .collect()
}

/// Inputs as one line of `examples/solve_lines`' stdin (flat, exact).
pub fn line(inputs: &[Tensor]) -> String {
    inputs
        .iter()
        .flat_map(|t| t.data.iter().map(|x| format!("{x:?}")))
        .collect::<Vec<_>>()
        .join(" ")
        + "\n"
}

/// Runs the crate's `examples/solve_lines` (built in the shared target) on `stdin`: its lines.
pub fn solve_lines(stdin: &str) -> Vec<String> {
    run_lines(&release_dir().join("examples/solve_lines"), &[], stdin)
}

/// Runs `program ARGS` on `stdin` (it must succeed): its stdout's lines.
pub fn run_lines(program: &Path, args: &[&str], stdin: &str) -> Vec<String> {
    use std::io::Write as _;
    let mut child = Command::new(program)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the example runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(stdin.as_bytes())
        .expect("writes");
    let out = child.wait_with_output().expect("the program ends");
    assert!(out.status.success(), "{} failed", program.display());
    String::from_utf8(out.stdout)
        .expect("UTF-8")
        .lines()
        .map(str::to_string)
        .collect()
}

/// Builds the crate in `dir`'s `examples/solve_lines` in the shared target and runs it on
/// `stdin`, holding the target's lock throughout: its lines.
pub fn build_and_solve_lines(dir: &Path, stdin: &str) -> Vec<String> {
    let _guard = shared_target();
    cargo(
        dir,
        &[
            "build",
            "--offline",
            "--release",
            "--example",
            "solve_lines",
        ],
    );
    solve_lines(stdin)
}

/// What one side said about one draw.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Solved {
        status: String,
        tf: f64,
        nodes: usize,
        objective: Vec<f64>,
        x: Vec<f64>,
        u: Vec<f64>,
    },
    Infeasible,
    NoSolution,
    Error(String),
}

/// One line of `examples/solve_lines`.
pub fn parse_line(line: &str) -> Outcome {
    let nums = |s: &str| -> Vec<f64> {
        s.split_whitespace()
            .map(|w| w.parse().expect("a number"))
            .collect()
    };
    if let Some(rest) = line.strip_prefix("solved ") {
        let parts: Vec<&str> = rest.split(" | ").collect();
        assert_eq!(parts.len(), 4, "{line}");
        let head: Vec<&str> = parts[0].split_whitespace().collect();
        Outcome::Solved {
            status: head[0].to_lowercase(),
            tf: head[1].parse().expect("tf"),
            nodes: head[2].parse().expect("nodes"),
            objective: nums(parts[1]),
            x: nums(parts[2]),
            u: nums(parts[3]),
        }
    } else if line == "infeasible" {
        Outcome::Infeasible
    } else if line == "no_solution" {
        Outcome::NoSolution
    } else {
        Outcome::Error(line.to_string())
    }
}

/// `compiler::solve` at `inputs`, as the emitted side reports it.
pub fn in_process(mission: &Mission, inputs: &[Tensor]) -> Outcome {
    match compiler::solve_ir(mission, inputs, &compiler::Options::default()) {
        Ok(s) => Outcome::Solved {
            status: format!("{:?}", s.status).to_lowercase(),
            tf: s.tf,
            nodes: s.nodes,
            objective: s.objective,
            x: s.x,
            u: s.u,
        },
        Err(compiler::SolveError::Infeasible { .. }) => Outcome::Infeasible,
        Err(compiler::SolveError::Input(d)) => Outcome::Error(format!("{:?}", d[0].code)),
        Err(compiler::SolveError::Failed { .. }) => Outcome::NoSolution,
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1.0)
}

/// The equivalence: the same outcome; when solved, the same status and node count, tf
/// within `tf_rel`, objectives within 1e-8 relative, states and controls within `traj_rel`
/// (relative to max(1, |value|), SI). Returns the outcome's kind (a solved one's status).
pub fn agree(
    what: &str,
    emitted: &Outcome,
    expected: &Outcome,
    tf_rel: f64,
    traj_rel: f64,
) -> &'static str {
    match (emitted, expected) {
        (
            Outcome::Solved {
                status,
                tf,
                nodes,
                objective,
                x,
                u,
            },
            Outcome::Solved {
                status: s2,
                tf: tf2,
                nodes: n2,
                objective: o2,
                x: x2,
                u: u2,
            },
        ) => {
            assert_eq!(status, s2, "{what}: status");
            assert_eq!(nodes, n2, "{what}: nodes");
            assert!(close(*tf, *tf2, tf_rel), "{what}: tf {tf} vs {tf2}");
            assert_eq!(objective.len(), o2.len(), "{what}");
            for (a, b) in objective.iter().zip(o2) {
                assert!(close(*a, *b, 1e-8), "{what}: objective {a} vs {b}");
            }
            assert_eq!(x.len(), x2.len(), "{what}: states");
            assert_eq!(u.len(), u2.len(), "{what}: controls");
            for (i, (a, b)) in x.iter().zip(x2).enumerate() {
                assert!(close(*a, *b, traj_rel), "{what}: x[{i}] {a} vs {b}");
            }
            for (i, (a, b)) in u.iter().zip(u2).enumerate() {
                assert!(close(*a, *b, traj_rel), "{what}: u[{i}] {a} vs {b}");
            }
            match status.as_str() {
                "optimal" => "optimal",
                "inaccurate" => "inaccurate",
                _ => "solved, neither optimal nor inaccurate",
            }
        }
        (Outcome::Infeasible, Outcome::Infeasible) => "infeasible",
        (Outcome::NoSolution, Outcome::NoSolution) => "no solution",
        (Outcome::Error(_), Outcome::Error(_)) => "error",
        _ => panic!("{what}: emitted {emitted:?}\nin process {expected:?}"),
    }
}
