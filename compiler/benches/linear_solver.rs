//! Clarabel's direct KKT solvers side by side (issue 10 item 5; docs/performance.md): QDLDL
//! (the default) against faer's supernodal LDLᵀ (`direct_solve_method = faer`, Clarabel's
//! `faer-sparse` feature), on
//! - the 3-DoF lossless cone program (acikmese2007_fig7 Fig7 at tf = 78 s, the quickstart's
//!   mission) and
//! - the 6-DoF SCvx subproblem (szmuk2018_6dof Spatial, about its initial reference),
//!
//! at N = 50, 200 and 1000 nodes: one interior-point solve from scratch on a solver built once
//! (what a re-solve costs). The objectives of the two methods are printed once, to show they
//! solve the same program.
//!
//! Run: `cargo bench -p descent --bench linear_solver` (or a group: `-- 6dof`).

use std::path::Path;
use std::time::Duration;

use compiler::discretize::Scheme;
use compiler::ir::{Grid, Mission, Tensor};
use compiler::lossless::lossless;
use compiler::lossless::lower::{Approximation, FillArgs, LowerBound, Options, Structure};
use compiler::successive::prepare;
use compiler::DiskLoader;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use runtime::{ConeProgram, DirectSolveMethod, Settings, Solver};

const NODES: [usize; 3] = [50, 200, 1000];

fn load(file: &str, name: &str) -> Mission {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../missions")
        .join(file);
    let r = compiler::check::check(&path, &DiskLoader);
    r.program
        .expect("the mission checks")
        .missions
        .into_iter()
        .find(|m| m.name == name)
        .expect("mission")
}

fn inputs(m: &Mission) -> Vec<Tensor> {
    m.inputs.iter().map(|i| i.value.clone()).collect()
}

/// The Fig. 7 program at `nodes` nodes and tf = 78 s, with the lossless driver's settings.
fn three_dof(nodes: usize) -> (ConeProgram, Settings) {
    let m = load("acikmese2007_fig7.descent", "Fig7");
    let x = inputs(&m);
    let lp = lossless(&m).expect("lossless");
    let opts = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };
    let args = FillArgs {
        tf: 78.0,
        inputs: &x,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation: Approximation::Inner { centre: None },
    };
    let (_, filled) = Structure::build_filled(&lp, nodes, opts, &args).expect("structure");
    let settings = Settings {
        iterative_refinement_enable: false,
        ..Settings::default()
    };
    (filled.program, settings)
}

/// The first 6-DoF SCvx subproblem at `nodes` nodes, with the subproblem's settings.
fn six_dof(nodes: usize) -> (ConeProgram, Settings) {
    let mut m = load("szmuk2018_6dof.descent", "Spatial");
    m.horizon.grid = Grid::Nodes(nodes);
    let x = inputs(&m);
    let p = prepare(&m, &x, &Default::default()).expect("prepares");
    (
        p.subproblem.program().clone(),
        p.subproblem.settings.clone(),
    )
}

fn compare(c: &mut Criterion, group: &str, build: fn(usize) -> (ConeProgram, Settings)) {
    let mut g = c.benchmark_group(group);
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    for nodes in NODES {
        let (program, settings) = build(nodes);
        let mut objectives = Vec::new();
        for method in [DirectSolveMethod::Qdldl, DirectSolveMethod::Faer] {
            let s = Settings {
                direct_solve_method: method,
                ..settings.clone()
            };
            let mut solver = Solver::new(&program, &s).expect("solver");
            let once = solver.solve();
            objectives.push((method.name(), once.status, once.objective, once.iterations));
            g.bench_with_input(BenchmarkId::new(method.name(), nodes), &nodes, |b, _| {
                b.iter(|| solver.solve().iterations)
            });
        }
        eprintln!(
            "{group} N = {nodes}: {} variables, {} rows, {} A entries; {objectives:?}",
            program.a.n,
            program.a.m,
            program.a.nzval.len()
        );
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    compare(c, "3dof_fig7", three_dof);
    compare(c, "6dof_spatial", six_dof);
}

criterion_group!(linear_solver, benches);
criterion_main!(linear_solver);
