//! Successive convexification: time per SCvx iteration split into discretization, lowering
//! (refilling the fixed subproblem) and the convex solve, and the Szmuk & Açıkmeşe 2018 2-D case
//! end to end (refs/cases.md: an independent CVXPY + Clarabel SCvx takes ≈ 2.1 s for 16
//! iterations after a one-time 13–18 s compile; 27 ms discretization + 88 ms Clarabel per
//! iteration).
//!
//! The Titan parafoil (issue 12 item 5): the kinematic glide (`parafoil_kinematic` · `Banded`,
//! Leeman et al. 2021, N = 31; and `OnPolar`, its stage 2) whole — mission text checked, then SCvx with the post-solve
//! checks, what `descent solve` does — against the target (< 100 ms; a CVXPY + Clarabel
//! implementation spends ≈ 100 ms in the solver alone: compiler/benches/peers/cvxpy_parafoil.py),
//! split per phase; and G-COLD's wind case.
//!
//! `cargo bench -p descent --bench successive` (`-- titan` for the Titan groups alone)

use std::path::Path;

use compiler::ir::{Mission, Tensor};
use compiler::successive::{prepare, solve, Options};
use compiler::DiskLoader;
use criterion::{criterion_group, criterion_main, Criterion};
use runtime::Subproblem;

fn load(file: &str, name: &str) -> Mission {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../missions")
        .join(file);
    let r = compiler::check::check(&path, &DiskLoader);
    let program = r.program.expect("the mission checks");
    program
        .missions
        .into_iter()
        .find(|m| m.name == name)
        .expect("mission")
}

fn inputs(m: &Mission) -> Vec<Tensor> {
    m.inputs.iter().map(|i| i.value.clone()).collect()
}

fn bench(c: &mut Criterion) {
    let m = load("szmuk2018_6dof.descent", "Planar");
    let x = inputs(&m);
    let opts = Options {
        checks: false,
        ..Options::default()
    };
    let mut g = c.benchmark_group("szmuk2018_planar");
    g.sample_size(10);
    g.bench_function("end_to_end", |b| {
        b.iter(|| solve(&m, &x, &opts).expect("solves"))
    });
    let mut p = prepare(&m, &x, &opts).expect("prepares");
    let sp = &mut p.subproblem;
    g.bench_function("iteration/discretize", |b| {
        b.iter(|| sp.discretize().expect("discretizes"))
    });
    g.bench_function("iteration/lower_refill", |b| {
        b.iter(|| sp.refill().expect("refills"))
    });
    g.bench_function("iteration/convex_solve", |b| {
        b.iter(|| sp.solve().expect("solves"))
    });
    g.finish();
    report("2-D", &solve(&m, &x, &opts).expect("solves"));
}

/// Prints the per-iteration split of one run (criterion times the whole).
fn report(case: &str, s: &compiler::Solution) {
    let n = s.successive().unwrap().records.len() as f64;
    let mean = |f: fn(&runtime::IterationRecord) -> f64| {
        s.successive().unwrap().records.iter().map(f).sum::<f64>() / n
    };
    eprintln!(
        "{case} case: {} iterations, tf {:.5}, loop {:.1} ms; per iteration: discretize {:.2} ms, \
         refill {:.2} ms, solve {:.2} ms, line search {:.2} ms ({:.1} IPM iterations); \
         subproblem {:?} (vars, rows, nnz)",
        s.successive().unwrap().records.len(),
        s.tf,
        s.timing.solve,
        mean(|r| r.discretize_ms),
        mean(|r| r.lower_ms),
        mean(|r| r.solve_ms),
        mean(|r| r.search_ms),
        mean(|r| r.solver_iterations as f64),
        s.successive().unwrap().size,
    );
}

/// The whole 3-D case with the default settings (issue #4: "the whole 3-D case").
fn bench_spatial(c: &mut Criterion) {
    let m = load("szmuk2018_6dof.descent", "Spatial");
    let x = inputs(&m);
    let opts = Options {
        checks: false,
        ..Options::default()
    };
    let mut g = c.benchmark_group("szmuk2018_spatial");
    g.sample_size(10);
    g.bench_function("end_to_end", |b| {
        b.iter(|| solve(&m, &x, &opts).expect("solves"))
    });
    g.finish();
    report("3-D", &solve(&m, &x, &opts).expect("solves"));
}

/// Checks the mission file and solves it as `descent solve` does (post-solve checks on).
fn whole(file: &str, name: &str) -> compiler::Solution {
    let m = load(file, name);
    solve(&m, &inputs(&m), &Options::default()).expect("solves")
}

fn bench_titan(c: &mut Criterion) {
    let mut g = c.benchmark_group("titan");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_secs(1));
    g.measurement_time(std::time::Duration::from_secs(5));
    let file = "parafoil_kinematic.descent";
    g.bench_function("kinematic_banded/whole (check + SCvx + checks)", |b| {
        b.iter(|| whole(file, "Banded"))
    });
    g.bench_function("kinematic_onpolar/whole (check + SCvx + checks)", |b| {
        b.iter(|| whole(file, "OnPolar"))
    });
    g.bench_function("kinematic_banded/check", |b| {
        b.iter(|| load(file, "Banded"))
    });
    let m = load(file, "Banded");
    let x = inputs(&m);
    let bare = Options {
        checks: false,
        ..Options::default()
    };
    g.bench_function("kinematic_banded/scvx (no checks)", |b| {
        b.iter(|| solve(&m, &x, &bare).expect("solves"))
    });
    g.bench_function("kinematic_banded/prepare (tapes, first subproblem)", |b| {
        b.iter(|| prepare(&m, &x, &bare).expect("prepares"))
    });
    let mut p = prepare(&m, &x, &bare).expect("prepares");
    let sp = &mut p.subproblem;
    g.bench_function("kinematic_banded/iteration/discretize", |b| {
        b.iter(|| sp.discretize().expect("discretizes"))
    });
    g.bench_function("kinematic_banded/iteration/lower_refill", |b| {
        b.iter(|| sp.refill().expect("refills"))
    });
    g.bench_function("kinematic_banded/iteration/convex_solve", |b| {
        b.iter(|| sp.solve().expect("solves"))
    });
    g.bench_function("gcold_wind/whole (check + SCvx + checks)", |b| {
        b.iter(|| whole("titan_gcold.descent", "Wind"))
    });
    g.finish();
    report("kinematic Banded", &solve(&m, &x, &bare).expect("solves"));
    let w = whole("titan_gcold.descent", "Wind");
    report("G-COLD Wind", &w);
}

criterion_group!(benches, bench, bench_spatial, bench_titan);
criterion_main!(benches);
