//! The straight-line Rust of `compiler::emit::expr` computes what the IR evaluator computes.
//!
//! Every expression of every shipped mission (each `der` equation, both sides of every
//! constraint, every objective and output; `integral` and `rate` over the sample's three nodes
//! as the whole trajectory, `function_on_trajectory`) becomes a generated function; the functions and a `main` that calls them at seeded random points are
//! compiled with `rustc` (std only, no crates) and run, and every entry must equal
//! the evaluator (`endpoint::eval_at`, which reads `initial`/`final` from the trajectory) at
//! the same point: IEEE equality (`==`, or both NaN), since the
//! generated code repeats the evaluator's operations in its order. This is a check against an
//! independent implementation of the same semantics (the interpreter), not against itself.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use compiler::analysis::deps;
use compiler::analysis::endpoint::{eval_at, Nodes};
use compiler::emit::expr::{entries, function, function_on_trajectory, literal, Layout, POINT};
use compiler::ir::{ConstraintExpr, ExprId, Mission, Tensor};

const POINTS: usize = 6;

/// A small deterministic generator (64-bit LCG, top bits): points only need to be spread.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// In ±[0.1, 3): away from zero so that quotients stay finite, of both signs.
    fn value(&mut self) -> f64 {
        let m = 0.1 + 2.9 * self.next();
        if self.next() < 0.5 {
            -m
        } else {
            m
        }
    }
}

/// Three nodes (first, current, last) of a made-up trajectory.
struct Sample {
    states: Vec<Vec<Tensor>>,
    controls: Vec<Vec<Tensor>>,
    times: Vec<f64>,
    inputs: Vec<Tensor>,
    tf: f64,
}

fn tensors(shapes: impl Iterator<Item = compiler::ir::Shape>, g: &mut Lcg) -> Vec<Tensor> {
    shapes
        .map(|shape| Tensor {
            shape,
            data: (0..shape.len()).map(|_| g.value()).collect(),
        })
        .collect()
}

fn flat(ts: &[Tensor]) -> String {
    let v: Vec<String> = ts
        .iter()
        .flat_map(|t| t.data.iter().map(|&x| literal(x)))
        .collect();
    format!("&[{}]", v.join(", "))
}

/// The expressions of one mission.
fn roots(m: &Mission) -> Vec<ExprId> {
    let mut r: Vec<ExprId> = m.model.dynamics.clone();
    for c in &m.constraints {
        match c.expr {
            ConstraintExpr::Compare { lhs, rhs, .. } => r.extend([lhs, rhs]),
            ConstraintExpr::Between { value, lo, hi } => r.extend([value, lo, hi]),
        }
    }
    r.extend(m.objectives.iter().map(|o| o.value));
    r.extend(m.model.outputs.iter().map(|o| o.value));
    r
}

fn mission_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "descent"))
        .collect();
    files.sort();
    files
}

#[test]
fn generated_functions_equal_the_evaluator_on_every_shipped_mission() {
    let mut code = format!("{POINT}\n");
    let mut main = String::from("fn main() {\n    let mut out = [0.0f64; 64];\n");
    // (mission, root, expected entries per point)
    let mut expected: Vec<Vec<Vec<f64>>> = Vec::new();
    let mut dynamics = 0;
    let mut g = Lcg(0x5eed_0010);
    let programs: Vec<_> = mission_files()
        .iter()
        .map(|f| compiler::check_file(f).unwrap_or_else(|d| panic!("{}: {d}", f.display())))
        .collect();
    for program in &programs {
        for m in &program.ir.missions {
            let layout = Layout::of(m);
            let dps = deps::all(&m.exprs);
            let samples: Vec<Sample> = (0..POINTS)
                .map(|_| {
                    let tf = 3.0 + 3.0 * g.next();
                    Sample {
                        states: (0..3)
                            .map(|_| tensors(m.model.states.iter().map(|v| v.shape), &mut g))
                            .collect(),
                        controls: (0..3)
                            .map(|_| tensors(m.model.controls.iter().map(|v| v.shape), &mut g))
                            .collect(),
                        times: vec![0.0, tf * g.next(), tf],
                        inputs: tensors(m.inputs.iter().map(|v| v.value.shape), &mut g),
                        tf,
                    }
                })
                .collect();
            for (ri, &root) in roots(m).iter().enumerate() {
                let name = format!("f{}", expected.len());
                // `integral` and `rate` only over a whole trajectory: here the sample's three
                // nodes, at the middle one (what `eval_at(…, 1)` reads).
                let f =
                    match function(m, &layout, &name, "A test function.", &[root]).or_else(|_| {
                        function_on_trajectory(m, &layout, &name, "A test function.", &[root])
                    }) {
                        Ok(f) => f,
                        // Every expression is generated: `der` equations, table calls,
                        // `integral` and `rate` included.
                        Err(e) => panic!("{}: expression {ri} not generated: {e}", m.name),
                    };
                if ri < m.model.dynamics.len() {
                    dynamics += 1;
                }
                let len = entries(m, &[root]);
                assert!(len <= 64);
                code.push_str(&f);
                code.push('\n');
                let mut values = Vec::new();
                for s in &samples {
                    let nodes = Nodes {
                        states: &s.states,
                        controls: &s.controls,
                        times: &s.times,
                        tf: s.tf,
                        inputs: &s.inputs,
                    };
                    let v = eval_at(&m.exprs, &dps, root, &nodes, 1).expect("evaluates");
                    assert_eq!(v.data.len(), len);
                    values.push(v.data);
                    let node = |k: usize| {
                        format!(
                            "Node {{ s: {}, c: {}, t: {} }}",
                            flat(&s.states[k]),
                            flat(&s.controls[k]),
                            literal(s.times[k])
                        )
                    };
                    let times = s.times.iter().map(|&t| literal(t)).collect::<Vec<_>>();
                    let times = format!("&[{}]", times.join(", "));
                    let _ = writeln!(
                        main,
                        "    {name}(&Point {{ now: {}, first: {}, last: {}, p: {}, tf: {}, k: 1, all: Trajectory {{ s: {}, c: {}, t: {} }} }}, &mut out[..{len}]);\n    \
                         println!(\"{{}}\", out[..{len}].iter().map(|x| format!(\"{{:016x}}\", x.to_bits())).collect::<Vec<_>>().join(\" \"));",
                        node(1),
                        node(0),
                        node(2),
                        flat(&s.inputs),
                        literal(s.tf),
                        flat(&s.states.concat()),
                        flat(&s.controls.concat()),
                        times,
                    );
                }
                expected.push(values);
            }
        }
    }
    main.push_str("}\n");
    code.push_str(&main);
    assert!(dynamics >= 40, "only {dynamics} der equations generated");
    assert!(expected.len() >= 300, "only {} functions", expected.len());

    let dir = std::env::temp_dir().join(format!("descent-emit-expr-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("gen.rs");
    std::fs::write(&src, &code).unwrap();
    let bin = dir.join("gen");
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(rustc)
        .args(["--edition", "2021", "-C", "opt-level=0", "-o"])
        .arg(&bin)
        .arg(&src)
        .output()
        .expect("rustc runs");
    assert!(
        out.status.success(),
        "generated code does not compile:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "generated code warns:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&bin).output().expect("runs");
    assert!(run.status.success());
    let text = String::from_utf8(run.stdout).unwrap();
    let mut lines = text.lines();
    let mut compared = 0;
    for (fi, values) in expected.iter().enumerate() {
        for (pi, want) in values.iter().enumerate() {
            let line = lines.next().expect("one line per call");
            let got: Vec<f64> = line
                .split_whitespace()
                .map(|h| f64::from_bits(u64::from_str_radix(h, 16).unwrap()))
                .collect();
            assert_eq!(got.len(), want.len(), "f{fi} point {pi}");
            for (k, (a, b)) in got.iter().zip(want).enumerate() {
                assert!(
                    a == b || (a.is_nan() && b.is_nan()),
                    "f{fi} point {pi} entry {k}: generated {a:e}, evaluator {b:e}"
                );
                compared += 1;
            }
        }
    }
    assert!(compared > 1000, "{compared} entries compared");
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("{} functions, {compared} entries equal", expected.len());
}
