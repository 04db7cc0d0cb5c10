//! Compile cost against one solve over the node count (issue 9 item 6; docs/performance.md,
//! "Compile over N"): `missions/quickstart.descent` (Açıkmeşe & Ploen 2007 Fig. 7, one
//! self-contained file) at tf = 78 s with `nodes = N`, N = 50, 200, 500, 1000, 2000, by phase:
//!
//! - `check`: mission text → IR (parse and check the file and the prelude, and the pre-solve
//!   analysis `descent check` adds);
//! - `lower`: lossless recognition + structure + first fill (IR → `runtime::ConeProgram`);
//! - `setup`: Clarabel's setup of that program (`Solver::new`: equilibration, symbolic
//!   factorization);
//! - `solve`: one interior-point solve of it (driver settings).
//!
//! Compile (text → first program) is `check + lower`; one solve is `setup + solve`, what
//! every solve at a new node count pays.
//!
//! Run: `cargo bench -p descent --bench compile`. `COMPILE_PHASES=R` skips criterion and
//! prints the median of R runs of every phase and the ratio, one line per N.

use std::path::Path;
use std::time::Instant;

use compiler::discretize::Scheme;
use compiler::ir::Tensor;
use compiler::lossless::lossless;
use compiler::lossless::lower::{Approximation, FillArgs, LowerBound, Options, Structure};
use criterion::{criterion_group, BenchmarkId, Criterion};
use runtime::{ConeProgram, Settings, Solver};

const NODES: [usize; 5] = [50, 200, 500, 1000, 2000];
const TF: f64 = 78.0;

/// The quickstart mission file with `nodes = n` and `time = 78 s`.
fn mission_text(n: usize) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/quickstart.descent");
    let text = std::fs::read_to_string(path).expect("missions/quickstart.descent");
    let start = text.find("horizon {").expect("a horizon block");
    let end = start + text[start..].find('}').expect("end of the horizon block");
    format!(
        "{}horizon {{ nodes = {n}   time = {TF} s }}{}",
        &text[..start],
        &text[end + 1..]
    )
}

fn check(text: &str) -> compiler::ir::Mission {
    let mut r = compiler::check::check_source("fig7.descent", text);
    compiler::check::analyze(&mut r);
    let p = r.program.expect("Fig. 7 checks");
    p.missions
        .into_iter()
        .find(|m| m.name == "Fig7")
        .expect("Fig7")
}

fn lower(m: &compiler::ir::Mission, n: usize) -> ConeProgram {
    let x: Vec<Tensor> = m.inputs.iter().map(|i| i.value.clone()).collect();
    let lp = lossless(m).expect("lossless");
    let opts = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };
    let args = FillArgs {
        tf: TF,
        inputs: &x,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation: Approximation::Inner { centre: None },
    };
    Structure::build_filled(&lp, n, opts, &args)
        .expect("structure")
        .1
        .program
}

fn driver() -> Settings {
    Settings {
        iterative_refinement_enable: false,
        ..Settings::default()
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("compile over N");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(3));
    g.warm_up_time(std::time::Duration::from_millis(500));
    for n in NODES {
        let text = mission_text(n);
        let m = check(&text);
        let program = lower(&m, n);
        g.bench_with_input(BenchmarkId::new("check", n), &text, |b, t| {
            b.iter(|| check(t))
        });
        g.bench_with_input(BenchmarkId::new("lower", n), &m, |b, m| {
            b.iter(|| lower(m, n))
        });
        g.bench_with_input(BenchmarkId::new("setup", n), &program, |b, p| {
            b.iter(|| Solver::new(p, &driver()).expect("solver").n())
        });
        let mut solver = Solver::new(&program, &driver()).expect("solver");
        g.bench_function(BenchmarkId::new("solve", n), |b| {
            b.iter(|| solver.solve().iterations)
        });
    }
    g.finish();
}

criterion_group!(benches, bench);

/// Median wall time of `runs` calls of `f`, in milliseconds.
fn median_ms<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut times: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    if let Some(runs) = std::env::var("COMPILE_PHASES")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        println!("    N   check   lower   setup   solve  (ms)  compile / (setup + solve)");
        for n in NODES {
            let text = mission_text(n);
            let m = check(&text);
            let program = lower(&m, n);
            let check_ms = median_ms(runs, || check(&text));
            let lower_ms = median_ms(runs, || lower(&m, n));
            let setup_ms = median_ms(runs, || Solver::new(&program, &driver()).map(|s| s.n()));
            let mut solver = Solver::new(&program, &driver()).expect("solver");
            let solve_ms = median_ms(runs, || solver.solve().iterations);
            let ratio = (check_ms + lower_ms) / (setup_ms + solve_ms);
            println!(
                "{n:5} {check_ms:7.2} {lower_ms:7.2} {setup_ms:7.2} {solve_ms:7.2}        {:5.1} %",
                100.0 * ratio
            );
        }
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
