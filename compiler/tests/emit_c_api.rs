//! `descent emit --c-api` as C flight software uses it: the crate built (`cargo build
//! --release`: its static library), `c/example.c` compiled against `include/<crate>.h` and
//! that library with the system's C compiler, and run on seeded draws of the inputs through
//! stdin. Its lines must be the Rust API's (`examples/solve_lines`, the same solver) number
//! for number, and agree with `compiler::solve` at the same inputs as the equivalence harness
//! asks. The crate's own `tests/c_api.rs` (the functions called as C calls them) runs too, for
//! a lossless and a successive crate.
//!
//! Where no C compiler (`cc`) is installed, the C program is not built and the test says so;
//! the Rust-side tests still run.

use std::process::Command;

mod emitted;
use emitted::{
    agree, cargo, draw, emit_with, in_process, line, parse_line, release_dir, run_lines,
    shared_target, solve_lines, temp, Lcg, Outcome,
};

/// The system's C compiler, if there is one.
fn c_compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    Command::new(&cc)
        .arg("--version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|_| cc)
}

/// Every number of an outcome, for an exact comparison.
fn numbers(o: &Outcome) -> Option<(String, Vec<u64>)> {
    match o {
        Outcome::Solved {
            status,
            tf,
            nodes,
            objective,
            x,
            u,
        } => Some((
            status.clone(),
            [*tf, *nodes as f64]
                .iter()
                .chain(objective)
                .chain(x)
                .chain(u)
                .map(|v| v.to_bits())
                .collect(),
        )),
        _ => None,
    }
}

#[test]
fn the_c_example_links_the_static_library_and_solves_as_the_rust_api_does() {
    let root = emitted::workspace();
    let dir = temp("c-api-quickstart");
    emit_with("missions/quickstart.descent", "Fig7", &dir, &["--c-api"]);
    for f in [
        "include/fig7_solver.h",
        "src/c_api.rs",
        "c/example.c",
        "tests/c_api.rs",
    ] {
        assert!(dir.join(f).exists(), "{f} written");
    }
    let toml = std::fs::read_to_string(dir.join("Cargo.toml")).expect("Cargo.toml");
    assert!(toml.contains("crate-type = [\"rlib\", \"staticlib\", \"cdylib\"]"));

    let program = compiler::check_file(root.join("missions/quickstart.descent")).expect("checks");
    let mission = program.mission("Fig7").expect("Fig7").ir;
    let mut g = Lcg(0x5eed_0c0a_b100);
    let sets: Vec<_> = (0..6).map(|_| draw(mission, &mut g)).collect();
    let stdin: String = sets.iter().map(|s| line(s)).collect();

    let _guard = shared_target();
    cargo(&dir, &["test", "--offline", "--release", "--test", "c_api"]);
    cargo(
        &dir,
        &[
            "build",
            "--offline",
            "--release",
            "--lib",
            "--example",
            "solve_lines",
        ],
    );
    let library = release_dir().join("libfig7_solver.a");
    assert!(library.exists(), "the static library is built");
    assert!(release_dir().join("libfig7_solver.so").exists());
    let rust = solve_lines(&stdin);
    let Some(cc) = c_compiler() else {
        eprintln!("no C compiler (cc): the C example was not built");
        return;
    };
    let exe = dir.join("example");
    let out = Command::new(&cc)
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "c/example.c",
            "-Iinclude",
        ])
        .arg(&library)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .current_dir(&dir)
        .output()
        .expect("cc runs");
    assert!(
        out.status.success(),
        "{cc} c/example.c:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c = run_lines(&exe, &["-"], &stdin);
    assert_eq!(c.len(), sets.len(), "one line per draw: {c:?}");
    let mut solved = 0;
    for (k, ((inputs, c_line), rust_line)) in sets.iter().zip(&c).zip(&rust).enumerate() {
        let (from_c, from_rust) = (parse_line(c_line), parse_line(rust_line));
        // C prints %.17g, Rust `{:?}`: both read back to the same doubles.
        match (numbers(&from_c), numbers(&from_rust)) {
            (Some(a), Some(b)) => {
                assert_eq!(a, b, "draw {k}: C and Rust differ");
                solved += 1;
            }
            _ => assert_eq!(from_c, from_rust, "draw {k}"),
        }
        agree(
            &format!("C draw {k}"),
            &from_c,
            &in_process(mission, inputs),
            1e-12,
            1e-6,
        );
    }
    assert!(solved > 0, "some draw solved: {c:?}");
    // Without arguments it solves at the file's inputs: `descent solve`'s 78 s, 79 nodes.
    let at_file = run_lines(&exe, &[], "");
    assert!(
        at_file[0].starts_with("solved Optimal 78 79 | 398.12"),
        "{at_file:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_successive_crate_has_the_same_c_abi() {
    let dir = temp("c-api-banded");
    emit_with(
        "missions/parafoil_kinematic.descent",
        "Banded",
        &dir,
        &["--c-api"],
    );
    let header = std::fs::read_to_string(dir.join("include/banded_solver.h")).expect("the header");
    assert!(header.contains("int banded_solver_solve(banded_solver *solver"));
    let _guard = shared_target();
    // The functions called as C calls them, against `Solver::solve` bit for bit.
    cargo(&dir, &["test", "--offline", "--release", "--test", "c_api"]);
    let _ = std::fs::remove_dir_all(&dir);
}
