//! Lossless guidance benchmarks (docs/performance.md): compile (text → ConeProgram) vs one
//! solve; the whole Fig. 7 tf search with `step = 1 s` and with `nodes = 60`; Clarabel
//! iterations with and without variable scaling (printed once, not timed); the two forms of the
//! lower thrust bound (group `lower bound form`).
//!
//! Run: `cargo bench -p descent --bench solve`.

use std::path::Path;

use compiler::discretize::Scheme;
use compiler::ir::{Grid, Mission, Tensor, TimeOfFlight};
use compiler::lossless::lossless;
use compiler::lossless::lower::{
    fill, fill_into, Approximation, FillArgs, LowerBound, Options, Structure,
};
use compiler::lossless::{solve, SolveOptions};
use criterion::{criterion_group, criterion_main, Criterion};
use runtime::{Settings, Solver};

fn fig7_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/acikmese2007_fig7.descent")
}

fn fig7() -> Mission {
    let r = compiler::check::check(&fig7_path(), &compiler::DiskLoader);
    let p = r.program.expect("Fig. 7 checks");
    p.missions
        .into_iter()
        .find(|m| m.name == "Fig7")
        .expect("Fig7")
}

fn inputs(m: &Mission) -> Vec<Tensor> {
    m.inputs.iter().map(|i| i.value.clone()).collect()
}

fn args(tf: f64, x: &[Tensor]) -> FillArgs<'_> {
    FillArgs {
        tf,
        inputs: x,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation: Approximation::Inner { centre: None },
    }
}

fn benches(c: &mut Criterion) {
    let m = fig7();
    let x = inputs(&m);
    let opts = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };

    // Iterations with and without scaling (fixed tf = 78 s, and the whole search).
    for scaling in [true, false] {
        let mut fixed = m.clone();
        fixed.horizon.time = TimeOfFlight::Fixed(78.0);
        let so = SolveOptions {
            scaling,
            ..Default::default()
        };
        let one = solve(&fixed, &x, &so).expect("solves");
        let all = solve(&m, &x, &so).expect("solves");
        eprintln!(
            "scaling {scaling}: tf = 78 s {} solves, {} iterations; whole search {} solves, {} iterations, fuel {:.3} kg",
            one.lossless().unwrap().solves, one.iterations.solver, all.lossless().unwrap().solves, all.iterations.solver, all.outputs[0].1
        );
    }

    let mut g = c.benchmark_group("fig7");
    g.sample_size(20);
    g.measurement_time(std::time::Duration::from_secs(8));
    g.bench_function(
        "compile: check text + lossless + structure + first fill (tf = 78 s)",
        |b| {
            b.iter(|| {
                let r = compiler::check::check(&fig7_path(), &compiler::DiskLoader);
                let m = r.program.expect("checks").missions.remove(0);
                let lp = lossless(&m).expect("lossless");
                let x = inputs(&m);
                Structure::build_filled(&lp, 79, opts, &args(78.0, &x))
                    .expect("structure")
                    .1
            })
        },
    );
    g.bench_function(
        "lower only: lossless + structure + first fill (tf = 78 s)",
        |b| {
            b.iter(|| {
                let lp = lossless(&m).expect("lossless");
                Structure::build_filled(&lp, 79, opts, &args(78.0, &x))
                    .expect("structure")
                    .1
            })
        },
    );
    g.bench_function("lossless recognition only", |b| {
        b.iter(|| lossless(&m).expect("lossless").items.len())
    });
    {
        let lp = lossless(&m).expect("lossless");
        g.bench_function("structure + first fill only (N = 79)", |b| {
            b.iter(|| {
                Structure::build_filled(&lp, 79, opts, &args(78.0, &x))
                    .expect("structure")
                    .1
            })
        });
    }
    let lp = lossless(&m).expect("lossless");
    let s = Structure::build(&lp, 79, opts, &args(78.0, &x)).expect("structure");
    let mut filled = fill(&s, &lp, &args(78.0, &x)).expect("fill");
    g.bench_function("refill for a new tf (same N)", |b| {
        let mut tf = 78.0;
        b.iter(|| {
            tf = if tf == 78.0 { 78.5 } else { 78.0 };
            fill_into(&s, &lp, &args(tf, &x), &mut filled).expect("fill")
        })
    });
    // The driver's settings: iterative refinement off (see compiler::lossless::drive).
    let driver = Settings {
        iterative_refinement_enable: false,
        ..Settings::default()
    };
    let mut solver = Solver::new(&filled.program, &driver).expect("solver");
    g.bench_function("one solve (Clarabel, N = 79, driver settings)", |b| {
        b.iter(|| solver.solve().iterations)
    });
    let mut solver = Solver::new(&filled.program, &Settings::default()).expect("solver");
    g.bench_function("one solve (Clarabel, N = 79, Clarabel defaults)", |b| {
        b.iter(|| solver.solve().iterations)
    });
    g.bench_function("solver setup (Clarabel::new, N = 79)", |b| {
        b.iter(|| {
            Solver::new(&filled.program, &Settings::default())
                .expect("solver")
                .n()
        })
    });
    let quiet = SolveOptions {
        checks: false,
        ..Default::default()
    };
    g.bench_function("whole tf search, step = 1 s (no post-solve checks)", |b| {
        b.iter(|| solve(&m, &x, &quiet).expect("solves").tf)
    });
    g.bench_function("whole tf search, step = 1 s (with checks)", |b| {
        b.iter(|| solve(&m, &x, &SolveOptions::default()).expect("solves").tf)
    });
    let mut m60 = m.clone();
    m60.horizon.grid = Grid::Nodes(60);
    g.bench_function("whole tf search, nodes = 60 (no checks)", |b| {
        b.iter(|| solve(&m60, &x, &quiet).expect("solves").tf)
    });
    g.finish();
}

fn data_mission(file: &str, name: &str) -> Mission {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/lossless")
        .join(file);
    let r = compiler::check::check(&path, &compiler::DiskLoader);
    r.program
        .expect("checks")
        .missions
        .into_iter()
        .find(|m| m.name == name)
        .expect("mission")
}

/// The lower thrust bound's two forms (docs/performance.md, "Lower thrust bound"): one
/// Clarabel solve of the Fig. 7 program at tf = 78 s, the whole Fig. 7 search, and the whole
/// solve of the false-infeasible lander of issue 8 (tf = 60 s) and of a long coast at the
/// minimum thrust (`LongCoast`, tf search), each with the second-order Taylor form and with the
/// exponential cone. Iterations and fuel are printed once (not timed).
fn lower_bound_forms(c: &mut Criterion) {
    let fig7 = fig7();
    let x = inputs(&fig7);
    let cases = [
        ("Fig. 7 search", fig7.clone()),
        (
            "false-infeasible lander, tf = 60 s",
            data_mission("false_infeasible.descent", "FalseInfeasible"),
        ),
        (
            "LongCoast search",
            data_mission("false_infeasible.descent", "LongCoast"),
        ),
    ];
    let forms = [
        ("Taylor", LowerBound::Taylor),
        ("exponential", LowerBound::Exponential),
    ];
    for (label, m) in &cases {
        for (form_name, form) in forms {
            let o = SolveOptions {
                lower_bound: Some(form),
                ..Default::default()
            };
            let s = solve(m, &inputs(m), &o).expect("solves");
            eprintln!(
                "{label}, {form_name}: tf {} s, fuel {:.4} kg, {} solves, {} iterations ({:.1} per solve), {:?}",
                s.tf,
                s.outputs[0].1,
                s.lossless().unwrap().solves,
                s.iterations.solver,
                s.iterations.solver as f64 / s.lossless().unwrap().solves as f64,
                s.status
            );
        }
    }
    let lp = lossless(&fig7).expect("lossless");
    let mut g = c.benchmark_group("lower bound form");
    g.sample_size(20);
    g.measurement_time(std::time::Duration::from_secs(6));
    let driver = Settings {
        iterative_refinement_enable: false,
        ..Settings::default()
    };
    for (form_name, form) in forms {
        let opts = Options {
            scheme: Scheme::Trapezoid,
            scaling: true,
            lower_bound: form,
        };
        let (_, filled) =
            Structure::build_filled(&lp, 79, opts, &args(78.0, &x)).expect("structure");
        let mut solver = Solver::new(&filled.program, &driver).expect("solver");
        eprintln!(
            "Fig. 7 at 78 s, {form_name}: {} iterations, {} cones",
            solver.solve().iterations,
            filled.program.cones.len()
        );
        g.bench_function(format!("one solve, Fig. 7 at 78 s, {form_name}"), |b| {
            b.iter(|| solver.solve().iterations)
        });
    }
    for (label, m) in &cases {
        for (form_name, form) in forms {
            let o = SolveOptions {
                lower_bound: Some(form),
                checks: false,
                ..Default::default()
            };
            g.bench_function(format!("whole solve, {label}, {form_name}"), |b| {
                b.iter(|| solve(m, &inputs(m), &o).expect("solves").tf)
            });
        }
    }
    g.finish();
}

criterion_group!(solve_benches, benches, lower_bound_forms);
criterion_main!(solve_benches);
