//! Straight-line Rust from tapes (compiler::emit::tape_code), built and run as its own crate.
//!
//! For the 6-DoF mission (szmuk2018_6dof Spatial), the drag mission (szmuk2016_drag) and a
//! mission with tables (linear and held, of the state and of `t`), the dynamics tape and the
//! successive subproblem's piece tape are generated into one scratch crate (depending on
//! nothing) in a temp dir, built once into a target directory under the workspace `target/`,
//! linted (`clippy -D warnings`) and format-checked (`rustfmt --check`). Its binary reads 200
//! seeded random points per tape from stdin (around the mission's initial reference) and prints
//! the generated functions' outputs as f64 bits. Checked:
//! - against `runtime::tape` evaluation of the same tapes at the same points: `f`, the dense
//!   `A`, `B` (the generated nonzeros placed by the tape's pattern, zero elsewhere) and `∂f/∂t`
//!   within 1e-12 relative;
//! - independently of the tapes: central finite differences of the generated `f` against the
//!   generated Jacobians (every column of `A`, `B` and `∂f/∂t`) at 40 of the points, within
//!   1e-6 relative (step 1e-6 relative to the variable; the bound allows the rounding error of
//!   the difference, 1e-6·|f|/max(1, |x|)).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use compiler::emit::tape_code::{dynamics_impl, dynamics_module};
use compiler::ir::Mission;
use runtime::foh::{Discretizer, FohSettings, Hold};
use runtime::tape::{DynamicsEval, DynamicsTape};

mod common;
use common::{inputs, load, load_inline};

/// `tables.rs`'s drift mission: tables of the state (linear) and of `t` (linear and held).
const DRIFT: &str = r#"
table Wind(h: m) -> vec3[m/s] {
    0 m   => [0, 1, 0]
    50 m  => [2, 1, 0]
    100 m => [1, 0.5, 0]
}
table Gust(t: s, hold = zero) -> vec3[m/s^2] {
    0 s  => [0.05, 0, 0]
    10 s => [-0.05, 0.02, 0]
    20 s => [0, 0, 0]
}
table Shear(time: min) -> scalar[s^-1] { 0 => 0.01   0.25 => 0.03   0.5 => 0.02 }
table SpeedAt(h: m) -> scalar[m/s] { 0 m => 2   0.1 km => 6 }

model drifter {
    state r: vec3[m]
    state v: vec3[m/s]
    control a: vec3[m/s^2]
    der r = v + Wind(altitude(r))
    der v = a + Gust(t) - Shear(t) * v
}

mission Drift {
    model drifter()
    initial { r = [0, 0, 100] m   v = [0, 0, -4] m/s }
    final   { r = [0, 0, 0] m   v = [0, 0, -1] m/s }
    minimize integral(norm(a))
    subject to {
        norm(v) <= SpeedAt(altitude(r))
        norm(a) <= 1 m/s^2
    }
    horizon { nodes = 31   time = 34 s }
    convexify successive
}
"#;

const POINTS: usize = 200;
const FD_POINTS: usize = 40;

/// SplitMix64: a seeded generator with no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// One evaluation point of a tape.
#[derive(Clone)]
struct Point {
    x: Vec<f64>,
    u: Vec<f64>,
    p: Vec<f64>,
    t: f64,
}

/// A tape to generate, with points drawn around the mission's initial reference.
struct Case {
    module: String,
    tape: DynamicsTape,
    points: Vec<Point>,
}

/// `v` moved by up to 10 % of its size (plus 0.01 absolute).
fn jitter(rng: &mut Rng, v: &[f64]) -> Vec<f64> {
    v.iter()
        .map(|&a| a + (0.1 * a.abs() + 0.01) * rng.unit())
        .collect()
}

/// The dynamics and piece tapes of `m`, with points around its initial SCvx reference: a random
/// node's state and control (each context of the piece tape its own node), the inputs moved by
/// up to 10 %, t within the horizon.
fn cases(tag: &str, m: &Mission, seed: u64) -> Vec<Case> {
    let prepared = compiler::successive::prepare(m, &inputs(m), &Default::default())
        .unwrap_or_else(|d| panic!("{tag} prepares: {d:#?}"));
    let sub = &prepared.subproblem;
    let (n, mu, nodes) = (sub.n, sub.m, sub.nodes);
    let node_x = |k: usize| &sub.x[k * n..(k + 1) * n];
    let node_u = |k: usize| &sub.u[k * mu..(k + 1) * mu];
    let mut rng = Rng(seed);
    let mut dynamics = Vec::with_capacity(POINTS);
    let mut pieces = Vec::with_capacity(POINTS);
    let pieces_tape = sub.form.tape.dynamics().tape().clone();
    for _ in 0..POINTS {
        let k = rng.below(nodes);
        let t = sub.sigma * 0.5 * (1.0 + rng.unit());
        dynamics.push(Point {
            x: jitter(&mut rng, node_x(k)),
            u: jitter(&mut rng, node_u(k)),
            p: jitter(&mut rng, &sub.params),
            t,
        });
        // Pieces: four node contexts (current, next, final, initial), then the piece rows'
        // own dummy states (read by nothing); params are the inputs, tf and Δt.
        let mut x = Vec::with_capacity(pieces_tape.n_x());
        let mut u = Vec::with_capacity(pieces_tape.n_u());
        for _ in 0..4 {
            let k = rng.below(nodes);
            x.extend(jitter(&mut rng, node_x(k)));
            u.extend(jitter(&mut rng, node_u(k)));
        }
        while x.len() < pieces_tape.n_x() {
            x.push(rng.unit());
        }
        let mut p = jitter(&mut rng, &sub.params);
        let tf = sub.sigma * (1.0 + 0.1 * rng.unit());
        p.extend([tf, tf / (nodes - 1) as f64]);
        pieces.push(Point { x, u, p, t });
    }
    vec![
        Case {
            module: format!("{tag}_dynamics"),
            tape: prepared.dynamics.clone(),
            points: dynamics,
        },
        Case {
            module: format!("{tag}_pieces"),
            tape: pieces_tape,
            points: pieces,
        },
    ]
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .expect("workspace root")
}

/// The scratch crate's `main`: for each stdin line `module f|j bits…` (x, u, p, t as f64 bits
/// in hex), the outputs of `module::f` or `module::jacobians` (f | a | b | f_t) as bits.
fn main_rs(modules: &[String]) -> String {
    let arms: String = modules
        .iter()
        .map(|m| format!("            \"{m}\" => eval!({m}, mode, values),\n"))
        .collect();
    format!(
        r#"//! Evaluates the generated tapes at points read from stdin.

use std::io::{{BufRead, Write}};

macro_rules! eval {{
    ($m:ident, $mode:expr, $values:expr) => {{{{
        use scratch::$m as g;
        let mut it = $values.into_iter();
        let mut x = [0.0; g::N_X];
        let mut u = [0.0; g::N_U];
        let mut p = [0.0; g::N_P];
        for v in x.iter_mut().chain(u.iter_mut()).chain(p.iter_mut()) {{
            *v = it.next().expect("input");
        }}
        let t = it.next().expect("t");
        if $mode == "f" {{
            let mut f = [0.0; g::N_X];
            g::f(&x, &u, &p, t, &mut f);
            f.to_vec()
        }} else {{
            let mut out = g::Jacobians::ZERO;
            g::jacobians(&x, &u, &p, t, &mut out);
            let mut all = out.f.to_vec();
            all.extend(out.a);
            all.extend(out.b);
            all.extend(out.f_t);
            all
        }}
    }}}};
}}

fn main() {{
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for line in std::io::stdin().lock().lines() {{
        let line = line.expect("stdin");
        let mut words = line.split_whitespace();
        let module = words.next().expect("module");
        let mode = words.next().expect("mode");
        let values: Vec<f64> = words
            .map(|w| f64::from_bits(u64::from_str_radix(w, 16).expect("hex")))
            .collect();
        let result = match module {{
{arms}            other => panic!("no module {{other}}"),
        }};
        let words: Vec<String> = result.iter().map(|v| format!("{{:016x}}", v.to_bits())).collect();
        writeln!(out, "{{}}", words.join(" ")).expect("stdout");
    }}
}}
"#
    )
}

fn run(cmd: &mut Command, what: &str) {
    let out = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    a.is_finite() && b.is_finite() && (a - b).abs() <= rel * a.abs().max(b.abs())
}

#[test]
fn generated_tapes_match_the_interpreter_and_their_own_finite_differences() {
    let six_dof = load("szmuk2018_6dof.descent", "Spatial");
    let drag = load("szmuk2016_drag.descent", "Drag");
    let drift = load_inline("tape_code_drift.descent", DRIFT, "Drift");
    let mut cases_all = cases("six_dof", &six_dof, 1);
    cases_all.extend(cases("drag", &drag, 2));
    cases_all.extend(cases("drift", &drift, 3));
    assert!(
        cases_all[4].tape.tape().tables().len() >= 3,
        "the drift mission's dynamics read its tables"
    );

    // The scratch crate.
    let dir = std::env::temp_dir().join(format!("descent-tape-code-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("src")).expect("scratch dir");
    std::fs::write(
        dir.join("Cargo.toml"),
        "[package]\nname = \"scratch\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\n[workspace]\n",
    )
    .expect("Cargo.toml");
    let mut lib = String::from("//! Tapes generated by compiler/tests/tape_code.rs.\n");
    for c in &cases_all {
        lib.push('\n');
        lib.push_str(&dynamics_module(
            &c.tape,
            &c.module,
            &format!("The {} tape.", c.module),
        ));
    }
    std::fs::write(dir.join("src/lib.rs"), &lib).expect("lib.rs");
    let modules: Vec<String> = cases_all.iter().map(|c| c.module.clone()).collect();
    std::fs::write(dir.join("src/main.rs"), main_rs(&modules)).expect("main.rs");
    let target = workspace().join("target/tape-code-scratch");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    run(
        Command::new("rustfmt")
            .args(["--check", "--edition", "2021"])
            .arg(dir.join("src/lib.rs")),
        "rustfmt --check of the generated code",
    );
    run(
        Command::new(&cargo)
            .args(["clippy", "--quiet", "--offline", "--", "-D", "warnings"])
            .current_dir(&dir)
            .env("CARGO_TARGET_DIR", &target),
        "clippy -D warnings on the generated crate",
    );
    run(
        Command::new(&cargo)
            .args(["build", "--quiet", "--offline"])
            .current_dir(&dir)
            .env("CARGO_TARGET_DIR", &target)
            .env("RUSTFLAGS", "-D warnings"),
        "building the generated crate",
    );

    // The queries: every point's Jacobians, then f at ± steps of every variable of the first
    // FD_POINTS points.
    let hex = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{:016x}", x.to_bits()))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let query = |m: &str, mode: &str, p: &Point| {
        let mut all = p.x.clone();
        all.extend(&p.u);
        all.extend(&p.p);
        all.push(p.t);
        format!("{m} {mode} {}\n", hex(&all))
    };
    let mut input = String::new();
    let mut fd_steps: Vec<Vec<(usize, f64)>> = Vec::new();
    for c in &cases_all {
        for p in &c.points {
            input.push_str(&query(&c.module, "j", p));
        }
        let (n, m) = (c.tape.n_x(), c.tape.n_u());
        let mut steps = Vec::new();
        for p in &c.points[..FD_POINTS] {
            for var in 0..n + m + 1 {
                let value = match var {
                    v if v < n => p.x[v],
                    v if v < n + m => p.u[v - n],
                    _ => p.t,
                };
                let h = 1e-6 * value.abs().max(1.0);
                steps.push((var, h));
                for sign in [1.0, -1.0] {
                    let mut q = p.clone();
                    match var {
                        v if v < n => q.x[v] += sign * h,
                        v if v < n + m => q.u[v - n] += sign * h,
                        _ => q.t += sign * h,
                    }
                    input.push_str(&query(&c.module, "f", &q));
                }
            }
        }
        fd_steps.push(steps);
    }
    let binary = target.join("debug/scratch");
    let mut child = Command::new(&binary)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the generated binary runs");
    let mut stdin = child.stdin.take().expect("stdin");
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().expect("its output");
    writer.join().expect("writer").expect("stdin written");
    assert!(out.status.success(), "the generated binary failed");
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let mut lines = text.lines().map(|l| {
        l.split_whitespace()
            .map(|w| f64::from_bits(u64::from_str_radix(w, 16).expect("hex")))
            .collect::<Vec<f64>>()
    });

    for (c, steps) in cases_all.iter().zip(&fd_steps) {
        let (n, m) = (c.tape.n_x(), c.tape.n_u());
        let a_nz: Vec<usize> = (0..n * n).filter(|&e| c.tape.a_sparsity()[e]).collect();
        let b_nz: Vec<usize> = (0..n * m).filter(|&e| c.tape.b_sparsity()[e]).collect();
        let mut eval = DynamicsEval::new(&c.tape);
        let mut values = vec![0.0; n];
        let mut work = vec![0.0; c.tape.values().work_len()];
        // Generated Jacobians, dense, per point (for the FD check below).
        let mut dense = Vec::with_capacity(POINTS);
        for (k, p) in c.points.iter().enumerate() {
            let g = lines.next().expect("one line per query");
            assert_eq!(g.len(), 2 * n + a_nz.len() + b_nz.len(), "{}", c.module);
            let (gf, rest) = g.split_at(n);
            let (ga, rest) = rest.split_at(a_nz.len());
            let (gb, gft) = rest.split_at(b_nz.len());
            let mut a = vec![0.0; n * n];
            let mut b = vec![0.0; n * m];
            for (&e, &v) in a_nz.iter().zip(ga) {
                a[e] = v;
            }
            for (&e, &v) in b_nz.iter().zip(gb) {
                b[e] = v;
            }
            eval.eval(&c.tape, &p.x, &p.u, &p.p, p.t);
            c.tape
                .values()
                .eval(&p.x, &p.u, &p.p, p.t, &mut work, &mut values);
            let pairs = [
                ("f", gf, eval.f()),
                ("f (values tape)", gf, &values[..]),
                ("A", &a[..], eval.a()),
                ("B", &b[..], eval.b()),
                ("∂f/∂t", gft, eval.f_t()),
            ];
            for (what, gen, tape) in pairs {
                for (i, (&x, &y)) in gen.iter().zip(tape).enumerate() {
                    assert!(
                        close(x, y, 1e-12) || x == y,
                        "{} point {k}: {what}[{i}] generated {x:e}, tape {y:e}",
                        c.module
                    );
                    assert!(x.is_finite(), "{} point {k}: {what}[{i}] = {x}", c.module);
                }
            }
            dense.push((gf.to_vec(), a, b, gft.to_vec()));
        }
        // Central differences of the generated f against the generated Jacobians.
        let per_point = n + m + 1;
        for (s, &(var, h)) in steps.iter().enumerate() {
            let k = s / per_point;
            let plus = lines.next().expect("f at +h");
            let minus = lines.next().expect("f at −h");
            let (f, a, b, ft) = &dense[k];
            for i in 0..n {
                let fd = (plus[i] - minus[i]) / (2.0 * h);
                let (exact, what) = match var {
                    v if v < n => (a[i * n + v], format!("A[{i},{v}]")),
                    v if v < n + m => (b[i * m + v - n], format!("B[{i},{}]", v - n)),
                    _ => (ft[i], format!("∂f/∂t[{i}]")),
                };
                let scale = h / 1e-6;
                let tol = 1e-6 * (exact.abs() + fd.abs() + f[i].abs() / scale + 1e-3);
                assert!(
                    (fd - exact).abs() <= tol,
                    "{} point {k}: {what} = {exact:e}, central difference {fd:e}",
                    c.module
                );
            }
        }
    }
    assert!(lines.next().is_none(), "one line per query");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The generated 6-DoF dynamics, through `dynamics_impl`, drive the runtime's own FOH
/// discretizer in a crate that depends on descent-runtime as an emitted crate does (default
/// features off): its discretization (A, B, C, S, z and the propagated states of every
/// interval) and its propagation at the mission's initial SCvx reference equal the in-process
/// discretizer's on the tape within 1e-12 relative (of the entry, or of 1e-6 of the largest
/// entry for the entries below that, where rounding in sums that cancel dominates).
#[test]
fn generated_dynamics_drive_the_runtime_discretizer() {
    let m = load("szmuk2018_6dof.descent", "Spatial");
    let prepared = compiler::successive::prepare(&m, &inputs(&m), &Default::default())
        .unwrap_or_else(|d| panic!("prepares: {d:#?}"));
    let sub = &prepared.subproblem;
    let dir = std::env::temp_dir().join(format!("descent-tape-code-rt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("src")).expect("scratch dir");
    let runtime_path = workspace().join("runtime");
    std::fs::write(
        dir.join("Cargo.toml"),
        format!(
            "[package]\nname = \"scratch_rt\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\n\
             [dependencies]\nruntime = {{ package = \"descent-runtime\", path = {:?}, \
             default-features = false }}\n\n[workspace]\n",
            runtime_path.display().to_string()
        ),
    )
    .expect("Cargo.toml");
    let lib = format!(
        "//! The 6-DoF dynamics as generated code, as the runtime's dynamics.\n\n{}\n{}",
        dynamics_module(&prepared.dynamics, "six_dof", "The 6-DoF dynamics."),
        dynamics_impl("six_dof", "SixDof", "runtime")
    );
    std::fs::write(dir.join("src/lib.rs"), &lib).expect("lib.rs");
    std::fs::write(
        dir.join("src/main.rs"),
        r#"//! Discretizes at a reference read from stdin (nodes, then x, u, p, sigma as f64 bits).

use std::io::Read;

use runtime::foh::{Discretizer, FohSettings, Hold};

fn main() {
    let mut text = String::new();
    std::io::stdin().read_to_string(&mut text).expect("stdin");
    let mut lines = text.lines();
    let nodes: usize = lines.next().expect("nodes").parse().expect("a count");
    let mut read = || -> Vec<f64> {
        let line = lines.next().expect("a line");
        line.split_whitespace()
            .map(|w| f64::from_bits(u64::from_str_radix(w, 16).expect("hex")))
            .collect()
    };
    let (x, u, p, sigma) = (read(), read(), read(), read()[0]);
    let settings = FohSettings {
        hold: Hold::FirstOrder,
        substeps: 10,
        ..FohSettings::default()
    };
    let dynamics = scratch_rt::SixDof::default();
    let mut disc = Discretizer::with_dynamics(dynamics, nodes, settings).expect("discretizer");
    let mut all = Vec::new();
    let d = disc.discretize(&x, &u, sigma, &p).expect("discretizes");
    for k in 0..nodes - 1 {
        for part in [d.a(k), d.b(k), d.c(k), d.s(k), d.z(k), d.x_next(k)] {
            all.extend_from_slice(part);
        }
    }
    all.extend_from_slice(disc.propagate(&x, &u, sigma, &p).expect("propagates"));
    let words: Vec<String> = all.iter().map(|v| format!("{:016x}", v.to_bits())).collect();
    println!("{}", words.join(" "));
}
"#,
    )
    .expect("main.rs");
    let target = workspace().join("target/tape-code-scratch");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    run(
        Command::new("rustfmt")
            .args(["--check", "--edition", "2021"])
            .arg(dir.join("src/lib.rs")),
        "rustfmt --check of the generated code",
    );
    run(
        Command::new(&cargo)
            .args(["clippy", "--quiet", "--offline", "--", "-D", "warnings"])
            .current_dir(&dir)
            .env("CARGO_TARGET_DIR", &target),
        "clippy -D warnings on the generated crate",
    );
    run(
        Command::new(&cargo)
            .args(["build", "--quiet", "--offline"])
            .current_dir(&dir)
            .env("CARGO_TARGET_DIR", &target),
        "building the generated crate",
    );
    let hex = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{:016x}", x.to_bits()))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let input = format!(
        "{}\n{}\n{}\n{}\n{}\n",
        sub.nodes,
        hex(&sub.x),
        hex(&sub.u),
        hex(&sub.params),
        hex(&[sub.sigma])
    );
    let mut child = Command::new(target.join("debug/scratch_rt"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the generated binary runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("stdin written");
    let out = child.wait_with_output().expect("its output");
    assert!(out.status.success(), "the generated binary failed");
    let generated: Vec<f64> = String::from_utf8(out.stdout)
        .expect("utf-8")
        .split_whitespace()
        .map(|w| f64::from_bits(u64::from_str_radix(w, 16).expect("hex")))
        .collect();

    let settings = FohSettings {
        hold: Hold::FirstOrder,
        substeps: 10,
        ..FohSettings::default()
    };
    let mut disc = Discretizer::new(&prepared.dynamics, sub.nodes, settings).expect("discretizer");
    let mut expected = Vec::new();
    let d = disc
        .discretize(&sub.x, &sub.u, sub.sigma, &sub.params)
        .expect("discretizes");
    for k in 0..sub.nodes - 1 {
        for part in [d.a(k), d.b(k), d.c(k), d.s(k), d.z(k), d.x_next(k)] {
            expected.extend_from_slice(part);
        }
    }
    expected.extend_from_slice(
        disc.propagate(&sub.x, &sub.u, sub.sigma, &sub.params)
            .expect("propagates"),
    );
    assert_eq!(generated.len(), expected.len(), "one value per entry");
    let scale = expected.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for (i, (g, e)) in generated.iter().zip(&expected).enumerate() {
        assert!(
            (g - e).abs() <= 1e-12 * e.abs().max(1e-6 * scale),
            "entry {i}: generated {g:e}, tape {e:e}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
