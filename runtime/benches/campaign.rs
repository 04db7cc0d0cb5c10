//! Campaign core costs: the summary of 10⁵ synthetic records, the runner's overhead per run
//! (a closure that only draws, one JSON line written and flushed per run; 1 and 2 jobs; to a
//! file and to a sink), merge's read-back, and the sensitivities of a Fig.-7-sized SOCP
//! against one re-solve. Run with `cargo bench -p descent-runtime --bench campaign`.

#[path = "../tests/support/fig7.rs"]
mod fig7;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use runtime::campaign::*;
use runtime::sensitivity::{ProgramDerivative, Sensitivity};
use runtime::{solve_once, Settings};
use std::path::PathBuf;

fn synthetic(run: u64, stream: &mut Stream) -> Record {
    let d = DistSpec::normal(Quantity::Absolute(vec![0.0]), Quantity::Absolute(vec![1.0]))
        .resolve(&[0.0; 6])
        .expect("valid");
    let z = d.sample(stream);
    let mut r = Record::new(
        if run % 50 == 7 {
            "infeasible"
        } else {
            "optimal"
        },
        run % 50 != 7,
    );
    r.draws.insert(
        "r0".into(),
        vec![2000.0 + 20.0 * z[0], 20.0 * z[1], 1500.0 + 20.0 * z[2]],
    );
    r.fuel = Some(390.0 + 4.0 * z[3]);
    r.miss = Some(Miss::horizontal(2.0 * z[4], z[5]));
    r.touchdown_speed = Some(0.4 + 0.05 * z[3].abs());
    r.tilt = Some(0.01 * z[4].abs());
    r.margins.insert("glide_slope".into(), 5.0 + z[1]);
    r.timing.solve_s = Some(0.01);
    r
}

fn records(n: u64) -> Vec<Record> {
    (0..n)
        .map(|i| {
            let mut r = synthetic(i, &mut Stream::new(1, i, Purpose::RUN));
            r.run = i;
            r.seed = 1;
            r
        })
        .collect()
}

fn temp(name: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("descent-bench-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).expect("temp dir");
    p
}

fn summary(c: &mut Criterion) {
    let recs = records(100_000);
    let mut m = Manifest::new("Bench", "h", 1, 100_000);
    m.summary.fuel_capacity = Some(400.0);
    let mut g = c.benchmark_group("summary_1e5_records");
    g.sample_size(10);
    g.bench_function("compute", |b| b.iter(|| Summary::compute(&m, &recs).n));
    g.bench_function("compute+to_json", |b| {
        b.iter(|| Summary::compute(&m, &recs).to_json().len())
    });
    g.bench_function("timing summary", |b| {
        b.iter(|| TimingSummary::compute(&recs, None).n)
    });
    g.finish();

    // Reading records back (what merge and resume pay): 10⁵ lines.
    let dir = temp("read");
    let mut text = String::new();
    for r in &recs {
        text.push_str(&r.to_line().expect("serializable"));
    }
    let path = dir.join(RECORDS_FILE);
    std::fs::write(&path, text).expect("write");
    let mut g = c.benchmark_group("records_1e5");
    g.sample_size(10);
    g.bench_function("read_records", |b| {
        b.iter(|| read_records(&path).expect("readable").records.len())
    });
    g.finish();
    let _ = std::fs::remove_dir_all(dir);
}

fn runner(c: &mut Criterion) {
    const RUNS: u64 = 2_000;
    let runs: Vec<u64> = (0..RUNS).collect();
    let mut g = c.benchmark_group(format!("runner_{RUNS}_runs"));
    g.sample_size(10);
    for jobs in [1usize, 2] {
        let options = RunOptions {
            jobs: Some(jobs),
            ..Default::default()
        };
        g.bench_function(format!("to file, jobs {jobs}"), |b| {
            let dir = temp(&format!("runner{jobs}"));
            b.iter_batched(
                || std::fs::File::create(dir.join(RECORDS_FILE)).expect("file"),
                |file| {
                    run_to_writer(1, &runs, std::io::BufWriter::new(file), &options, synthetic)
                        .expect("runs")
                        .records
                        .len()
                },
                BatchSize::PerIteration,
            );
            let _ = std::fs::remove_dir_all(dir);
        });
        g.bench_function(format!("to sink, jobs {jobs}"), |b| {
            b.iter(|| {
                run_to_writer(1, &runs, std::io::sink(), &options, synthetic)
                    .expect("runs")
                    .records
                    .len()
            })
        });
    }
    // The closure alone, sequentially: what the runner adds is the difference.
    g.bench_function("closure only, sequential", |b| {
        b.iter(|| {
            runs.iter()
                .filter_map(|&r| synthetic(r, &mut Stream::new(1, r, Purpose::RUN)).fuel)
                .sum::<f64>()
        })
    });
    g.finish();
}

fn sensitivity(c: &mut Criterion) {
    let settings = Settings::default();
    let base = fig7::descent(&fig7::FIG7);
    let sol = solve_once(&base, &settings).expect("valid program");
    assert!(sol.status.has_solution());
    // Eight parameters' data derivatives, as a sweep would build them.
    type Edit = fn(&mut fig7::Descent, f64);
    let edits: [(Edit, f64); 8] = [
        (|d, t| d.r0[0] += t, 1.0),
        (|d, t| d.r0[2] += t, 1.0),
        (|d, t| d.v0[0] += t, 0.05),
        (|d, t| d.v0[2] += t, 0.05),
        (|d, t| d.m_wet += t, 0.5),
        (|d, t| d.rho2 += t, 2.0),
        (|d, t| d.rho1 += t, 2.0),
        (|d, t| d.glide_deg += t, 0.01),
    ];
    let ds: Vec<ProgramDerivative> = edits
        .iter()
        .map(|(edit, h)| {
            let at = |t| {
                let mut d = fig7::FIG7;
                edit(&mut d, t);
                fig7::descent(&d)
            };
            ProgramDerivative::central_difference(&at(*h), &at(-*h), *h).expect("same structure")
        })
        .collect();
    let mut g = c.benchmark_group(format!("sensitivity_fig7_n{}_m{}", base.n, base.a.m));
    g.sample_size(10);
    g.bench_function("one solve (for comparison)", |b| {
        b.iter(|| solve_once(&base, &settings).expect("valid").objective)
    });
    g.bench_function("Sensitivity::new (D, KKT matrix, symbolic LU)", |b| {
        b.iter(|| {
            Sensitivity::new(&base, &sol)
                .expect("optimum")
                .degenerate_rows()
                .len()
        })
    });
    let sens = Sensitivity::new(&base, &sol).expect("optimum");
    g.bench_function("envelope, 8 parameters", |b| {
        b.iter(|| {
            ds.iter()
                .map(|d| sens.envelope(d).expect("dims"))
                .sum::<f64>()
        })
    });
    g.bench_function(
        "differentiate_all, 8 parameters (numeric LU + solves)",
        |b| b.iter(|| sens.differentiate_all(&ds).expect("derivatives").len()),
    );
    g.finish();
}

criterion_group!(benches, summary, runner, sensitivity);
criterion_main!(benches);
