//! A successive mission's formulation and initial reference as generated Rust
//! (compiler::emit::formulation_code, compiler::emit::reference_code), built and run as its own
//! crate against `descent-runtime`.
//!
//! For the 6-DoF Planar mission (szmuk2018_6dof, the one issue 10 wants emitted), the drag
//! mission (szmuk2016_drag) and parafoil_kinematic Banded, the pieces' tape (tape_code) and the
//! formulation's constants are generated into one scratch crate, linted (clippy `-D warnings`:
//! every rustc and clippy warning an error) and built in the shared target directory of the
//! emitted crates (`target/emit`, with this workspace's `Cargo.lock`: compiler/tests/emitted). Its binary builds each `Formulation` from the generated
//! constants and the generated pieces' `Dynamics` and prints it; checked: equal (every number
//! to the bit, every node list, the pieces' layout and the Jacobian entries runtime derives from
//! the generated sparsity) to the compiler's in-process formulation, printed by the same code.
//!
//! For Planar and Drag (Banded's guess calls tables, which `expr.rs` does not write), the
//! generated initial reference with the generated model dynamics, at the file's inputs and at
//! two seeded draws (each input ×(1 ± 20 %)): within 1e-9 of the vector's scale of
//! `compiler::successive::formulate::initial_reference` at the same inputs (the generated
//! dynamics equal the tape's to rounding; the end values, bounds and guesses are IEEE-equal).
//!
//! For Planar, the generated wiring (compiler::emit::successive_code: the subproblem from the
//! generated formulation, reference and dynamics, with `prepare`'s settings as constants) and
//! runtime's drive over it: the same status, tf and trajectory (1e-6) as runtime's drive of
//! the compiler's own subproblem.

use std::process::Command;

use compiler::emit::expr::POINT;
use compiler::emit::formulation_code::formulation_module;
use compiler::emit::reference_code::reference_module;
use compiler::emit::successive_code::{solve_module, Wiring};
use compiler::emit::tape_code::{dynamics_impl, dynamics_module};
use compiler::ir::Tensor;

mod common;
use common::{inputs, load};
mod emitted;
use emitted::{cargo, release_dir, shared_target, workspace};

/// Defines its items here and keeps their text for the scratch crate, so that the in-process
/// formulation and the generated one are printed by the same code.
macro_rules! shared {
    ($($item:item)*) => {
        $($item)*
        const SHARED: &str = stringify!($($item)*);
    };
}

shared! {
    /// Everything of a formulation but the dynamics that evaluate its pieces, exactly (`{:?}`
    /// of an `f64` round-trips).
    fn dump<D: runtime::dynamics::Dynamics>(f: &runtime::successive::Formulation<D>) -> String {
        format!(
            "rows {:?}\nobjective {:?}\nstages {:?}\nstage_bounds {:?}\nnodes {}\nfree_time {}\n\
             tf {:?}\ntf_bounds {:?}\ndynamics_affine {}\nn_x {} n_u {}\npieces {:?}\njac {:?}\n",
            f.rows,
            f.objective,
            f.stages,
            f.stage_bounds,
            f.nodes,
            f.free_time,
            f.tf,
            f.tf_bounds,
            f.dynamics_affine,
            f.tape.n_x,
            f.tape.n_u,
            f.tape.pieces,
            f.tape.jac
        )
    }
}

/// A printed `[a, b, …]` (its brackets already split off).
fn parse(s: &str) -> Vec<f64> {
    s.trim_start_matches('[')
        .trim_end_matches(']')
        .split(", ")
        .filter(|v| !v.is_empty())
        .map(|v| v.parse().expect("f64"))
        .collect()
}

/// `got` equals `want` within `rel` of `want`'s scale (at least 1).
fn close(what: &str, got: &[f64], want: &[f64], rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let scale = want.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        assert!(
            (a - b).abs() <= rel * scale,
            "{what}[{i}]: generated {a} vs in-process {b}"
        );
    }
}

/// The wiring `prepare` uses for `m` at its file's inputs, and the in-process drive of its
/// subproblem: (status, σ, x, u) of the last stage.
fn drive_in_process(
    m: &compiler::ir::Mission,
) -> (Wiring<'_>, (runtime::ScvxStatus, f64, Vec<f64>, Vec<f64>)) {
    let opts = compiler::successive::Options::default();
    let prepared = compiler::successive::prepare(m, &inputs(m), &opts)
        .unwrap_or_else(|d| panic!("{} prepares: {d:#?}", m.name));
    let layout = |v: &[runtime::tape::VarLayout]| {
        v.iter()
            .map(|b| (b.name.clone(), b.offset, b.len))
            .collect::<Vec<_>>()
    };
    let wiring = Wiring {
        weights: prepared.subproblem.weights,
        hold: compiler::successive::default_hold(m),
        scvx: prepared.scvx,
        stage_tolerance: opts.stage_tolerance,
        stage_start: opts.stage_start,
        solver: &m.solver.entries,
        states: layout(prepared.dynamics.states()),
        controls: layout(prepared.dynamics.controls()),
    };
    let settings = runtime::successive::DriveSettings {
        scvx: prepared.scvx,
        stage_tolerance: opts.stage_tolerance,
        stage_start: opts.stage_start,
    };
    let dynamics = prepared.dynamics.clone();
    let d = runtime::successive::drive(
        prepared.subproblem,
        || runtime::dynamics::TapeDynamics::new(&dynamics),
        &settings,
    )
    .expect("the in-process drive");
    let sp = &d.subproblem;
    (wiring, (d.status, sp.sigma, sp.x.clone(), sp.u.clone()))
}

/// SplitMix64: a seeded generator with no dependency.
struct Lcg(u64);

impl Lcg {
    /// Uniform in [-1, 1).
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// `six_dof` → `SixDof`.
fn camel(tag: &str) -> String {
    tag.split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
        })
        .collect()
}

#[test]
fn generated_formulations_equal_the_in_process_ones() {
    let cases = [
        ("six_dof", "szmuk2018_6dof.descent", "Planar"),
        ("drag", "szmuk2016_drag.descent", "Drag"),
        ("banded", "parafoil_kinematic.descent", "Banded"),
    ];
    let mut lib =
        format!("//! Formulations generated by compiler/tests/emit_formulation.rs.\n\n{POINT}");
    let mut main = format!("//! Prints the generated formulations.\n\n{SHARED}\n\nfn main() {{\n");
    let mut expected = String::new();
    let mut references = Vec::new();
    let mut solved = None;
    for (tag, file, name) in cases {
        let m = load(file, name);
        let formulated = compiler::successive::formulate(&m, &inputs(&m), None)
            .unwrap_or_else(|d| panic!("{name} formulates: {d:#?}"));
        let form = &formulated.form;
        assert!(
            !form.rows.is_empty() && form.tape.jac.iter().flatten().any(|e| !e.is_empty()),
            "{name}: a formulation with rows and Jacobian entries"
        );
        let pieces = format!("{tag}_pieces");
        let ty = format!("{}Pieces", camel(tag));
        lib.push('\n');
        lib.push_str(&dynamics_module(
            form.tape.dynamics().tape(),
            &pieces,
            &format!("The {name} pieces."),
        ));
        lib.push('\n');
        lib.push_str(&dynamics_impl(&pieces, &ty, "runtime"));
        lib.push('\n');
        lib.push_str(&formulation_module(
            form,
            &formulated.row_nodes,
            &format!("{tag}_formulation"),
            "runtime",
        ));
        main.push_str(&format!(
            "    let f = scratch::{tag}_formulation::formulation(scratch::{ty}::default())\n        \
             .expect(\"{name}: the generated pieces fit the layout\");\n    \
             print!(\"== {name}\\n{{}}\", dump(&f));\n"
        ));
        expected.push_str(&format!("== {name}\n{}", dump(form)));

        // The initial reference, where its expressions are generated (not Banded's: its
        // guess calls tables), at the file's inputs and at two draws around them.
        let model = format!("{tag}_model");
        let model_ty = format!("{}Model", camel(tag));
        match reference_module(
            &m,
            &inputs(&m),
            formulated.nodes,
            formulated.tf,
            &format!("{tag}_reference"),
            "runtime",
        ) {
            Ok(code) => {
                if name == "Planar" {
                    let (wiring, driven) = drive_in_process(&m);
                    lib.push('\n');
                    lib.push_str(&solve_module(
                        &wiring,
                        &format!("{tag}_solve"),
                        &model_ty,
                        &ty,
                        &format!("{tag}_formulation"),
                        &format!("{tag}_reference"),
                        "runtime",
                    ));
                    let p: Vec<String> = inputs(&m)
                        .iter()
                        .flat_map(|t| t.data.iter().map(|v| format!("{v:?}")))
                        .collect();
                    main.push_str(&format!(
                        "    let start = std::time::Instant::now();\n    \
                         let p = [{}];\n    \
                         let mut kept = scratch::{tag}_solve::Kept::new(&p).expect(\"{name} builds\");\n    \
                         kept.restart(&p).expect(\"{name} restarts\");\n    \
                         let d = kept.drive().expect(\"{name} drives\");\n    \
                         eprintln!(\"{name}: the generated build and drive took {{:?}}\", start.elapsed());\n    \
                         let sp = kept.last();\n    \
                         println!(\"solve {name} {{:?}} {{:?}} {{:?}} {{:?}}\", d.status, sp.sigma, sp.x, sp.u);\n",
                        p.join(", ")
                    ));
                    solved = Some(driven);
                }
                lib.push('\n');
                lib.push_str(&dynamics_module(
                    &formulated.dynamics,
                    &model,
                    &format!("The {name} model."),
                ));
                lib.push('\n');
                lib.push_str(&dynamics_impl(&model, &model_ty, "runtime"));
                lib.push('\n');
                lib.push_str(&code);
                let mut g = Lcg(7);
                for draw in 0..3 {
                    let at: Vec<Tensor> = inputs(&m)
                        .into_iter()
                        .map(|mut t| {
                            if draw > 0 {
                                t.data.iter_mut().for_each(|v| *v *= 1.0 + 0.2 * g.unit());
                            }
                            t
                        })
                        .collect();
                    let p: Vec<f64> = at.iter().flat_map(|t| t.data.iter().copied()).collect();
                    let (x, u) = compiler::successive::formulate::initial_reference(
                        &m,
                        &at,
                        &formulated.dynamics,
                        &p,
                        formulated.nodes,
                        formulated.tf,
                    )
                    .unwrap_or_else(|d| panic!("{name}: the reference: {d:?}"));
                    references.push((format!("{name} {draw}"), x, u));
                    let p: Vec<String> = p.iter().map(|v| format!("{v:?}")).collect();
                    main.push_str(&format!(
                        "    let (x, u) = scratch::{tag}_reference::initial_reference(\n        \
                         &mut scratch::{model_ty}::default(),\n        &[{}],\n    );\n    \
                         println!(\"ref {name} {draw} {{x:?}} {{u:?}}\");\n",
                        p.join(", ")
                    ));
                }
            }
            Err(e) => assert_eq!(name, "Banded", "{name}'s reference is generated: {e}"),
        }
    }
    main.push_str("}\n");

    let dir = std::env::temp_dir().join(format!("descent-emit-formulation-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("src")).expect("scratch dir");
    std::fs::write(
        dir.join("Cargo.toml"),
        format!(
            "[package]\nname = \"scratch\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\n\
             [dependencies]\ndescent-runtime = {{ path = {:?}, default-features = false }}\n\n\
             [workspace]\n",
            workspace().join("runtime")
        ),
    )
    .expect("Cargo.toml");
    std::fs::copy(workspace().join("Cargo.lock"), dir.join("Cargo.lock")).expect("Cargo.lock");
    std::fs::write(dir.join("src/lib.rs"), &lib).expect("lib.rs");
    std::fs::write(dir.join("src/main.rs"), &main).expect("main.rs");
    let guard = shared_target();
    cargo(
        &dir,
        &[
            "clippy",
            "--quiet",
            "--offline",
            "--release",
            "--",
            "-D",
            "warnings",
        ],
    );
    cargo(&dir, &["build", "--quiet", "--offline", "--release"]);
    let out = Command::new(release_dir().join("scratch"))
        .output()
        .expect("the scratch binary runs");
    drop(guard);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    eprint!("{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let (refs, got): (Vec<&str>, Vec<&str>) = stdout.lines().partition(|l| l.starts_with("ref "));
    assert_eq!(refs.len(), references.len(), "a reference line per draw");
    for (line, (what, x, u)) in refs.iter().zip(&references) {
        let (head, rest) = line[4..].split_once(" [").expect("ref NAME DRAW [x] [u]");
        assert_eq!(head, what);
        let (gx, gu) = rest.split_once("] [").expect("two lists");
        // The generated model's dynamics equal the tape's to rounding (tape_code.rs), and the
        // hover's Gauss-Newton steps them a few times: 1e-9 relative (of the vector's scale).
        close(&format!("{what} x"), &parse(gx), x, 1e-9);
        close(&format!("{what} u"), &parse(gu), u, 1e-9);
    }
    // The drive: the same status, tf (σ) and trajectory as the in-process drive of the same
    // subproblem, within 1e-6 (of the vector's scale).
    let (status, sigma, x, u) = solved.expect("Planar was driven in process");
    let (solves, got): (Vec<&str>, Vec<&str>) =
        got.into_iter().partition(|l| l.starts_with("solve "));
    let [line] = solves[..] else {
        panic!("one solve line: {solves:?}")
    };
    let rest = line
        .strip_prefix(&format!("solve Planar {status:?} "))
        .unwrap_or_else(|| panic!("status {status:?}: {}", &line[..line.len().min(80)]));
    let (gsigma, rest) = rest.split_once(" [").expect("sigma [x] [u]");
    let gsigma: f64 = gsigma.parse().expect("sigma");
    assert!(
        (gsigma - sigma).abs() <= 1e-6 * sigma.abs(),
        "tf {gsigma} vs {sigma}"
    );
    let (gx, gu) = rest.split_once("] [").expect("two lists");
    for (what, g, e) in [("x", parse(gx), &x), ("u", parse(gu), &u)] {
        close(&format!("Planar solve {what}"), &g, e, 1e-6);
    }
    for (&g, e) in got.iter().zip(expected.lines()) {
        assert_eq!(
            g, e,
            "generated (left) and in-process (right) formulations differ"
        );
    }
    assert_eq!(got.len(), expected.lines().count());
    let _ = std::fs::remove_dir_all(&dir);
}
