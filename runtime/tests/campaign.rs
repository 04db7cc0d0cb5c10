//! Campaign runner, shards, resume and merge, in-process: the summary of a campaign is the
//! same bytes for 1 or 2 jobs, for 4 shards merged, and for an interrupted campaign resumed;
//! merges of shards that are not one campaign are refused with typed errors.
#![cfg(feature = "closed-loop")]

use runtime::campaign::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// A fresh, empty directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let p =
            std::env::temp_dir().join(format!("descent-campaign-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }

    fn join(&self, s: &str) -> PathBuf {
        self.0.join(s)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        // DESCENT_KEEP_TEST_DIRS=1 keeps the outputs to look at (plots).
        if std::env::var_os("DESCENT_KEEP_TEST_DIRS").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A stand-in for "perturb, solve, fly": dispersed initial position and thrust bound, a
/// fuel and a miss that depend on them and on per-run noise, failures in some runs.
fn synthetic_run(run: u64, stream: &mut Stream) -> Record {
    let dispersions = [
        Dispersion::new(
            "r0",
            DistSpec::normal(
                Quantity::Relative(vec![0.0]),
                Quantity::Absolute(vec![20.0]),
            )
            .resolve(&[2000.0, 0.0, 1500.0])
            .unwrap(),
        ),
        Dispersion::new(
            "thrust_min",
            DistSpec::uniform(
                Quantity::Relative(vec![-0.05]),
                Quantity::Relative(vec![0.05]),
            )
            .resolve(&[4972.0])
            .unwrap(),
        ),
    ];
    let draws = draw_all(&dispersions, stream);
    let (r, t) = (draws["r0"].clone(), draws["thrust_min"].clone());
    let noise = DistSpec::normal(Quantity::Absolute(vec![0.0]), Quantity::Absolute(vec![1.0]))
        .resolve(&[0.0, 0.0, 0.0])
        .unwrap();
    let z = noise.sample(stream);
    // Vary the work per run so completion order differs from index order.
    let mut spin = 0.0f64;
    for i in 0..(run % 7) * 2000 {
        spin += (i as f64).sqrt();
    }
    let fuel = 390.0 + 0.01 * (r[0] - 2000.0) + 0.002 * (t[0] - 4972.0) + 3.0 * z[0];
    let mut rec = Record::new(
        if run % 37 == 5 {
            "infeasible"
        } else {
            "optimal"
        },
        fuel <= 400.0 && run % 37 != 5,
    );
    rec.draws = draws;
    rec.fuel = Some(fuel);
    if run % 37 != 5 {
        rec.miss = Some(Miss::horizontal(2.0 * z[1] + 0.5 * z[2], 1.0 * z[2]));
        rec.touchdown_speed = Some(0.5 + 0.1 * z[2].abs());
        rec.tilt = Some(0.01 * z[0].abs());
    }
    rec.margins
        .insert("glide_slope".into(), 10.0 - r[1].abs() / 5.0);
    rec.solver_failures = (run % 37 == 5) as u32;
    rec.timing.solve_s = Some(1e-3 + spin * 1e-15);
    rec.extra.insert("replans".into(), (run % 3).into());
    rec
}

fn manifest(runs: u64) -> Manifest {
    let mut m = Manifest::new("Synthetic", "sha256:0123abcd", 42, runs);
    m.summary.fuel_capacity = Some(400.0);
    m
}

fn summary_bytes(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join(SUMMARY_FILE)).unwrap()
}

fn run_dir(dir: &Path, m: &Manifest, jobs: usize) -> CampaignOutcome {
    let out = run_campaign(
        dir,
        m,
        OpenMode::New,
        &RunOptions {
            jobs: Some(jobs),
            ..Default::default()
        },
        synthetic_run,
    )
    .unwrap();
    write_summaries(dir, m, &out.records, Some(out.execution.clone())).unwrap();
    out
}

fn results(records: &[Record]) -> Vec<Record> {
    let mut v: Vec<Record> = records.iter().map(Record::without_timing).collect();
    v.sort_by_key(|r| r.run);
    v
}

#[test]
fn jobs_shards_and_merge_give_the_same_summary_bytes() {
    let tmp = TempDir::new("same-bytes");
    let m = manifest(203);
    let one = run_dir(&tmp.join("jobs1"), &m, 1);
    let two = run_dir(&tmp.join("jobs2"), &m, 2);
    assert_eq!(one.records.len(), 203);
    assert_eq!(results(&one.records), results(&two.records));
    let reference = summary_bytes(&tmp.join("jobs1"));
    assert_eq!(reference, summary_bytes(&tmp.join("jobs2")));

    // 4 shards, run in a scrambled order with different job counts, then merged.
    let mut dirs = Vec::new();
    for k in [3u32, 1, 4, 2] {
        let mut sm = m.clone();
        sm.shard = Shard::new(k, 4).unwrap();
        let d = tmp.join(&format!("shard{k}"));
        let out = run_dir(&d, &sm, 1 + (k as usize % 2));
        assert_eq!(out.records.len() as u64, sm.planned_runs());
        dirs.push(d);
    }
    let merged = merge(&dirs).unwrap();
    assert_eq!(merged.manifest, m);
    assert_eq!(results(&merged.records), results(&one.records));
    write_merged(&tmp.join("merged"), &merged).unwrap();
    assert_eq!(summary_bytes(&tmp.join("merged")), reference);
    // The merged records file is sorted and reads back to the same results.
    let back = read_records(&tmp.join("merged").join(RECORDS_FILE)).unwrap();
    assert!(back.records.windows(2).all(|w| w[0].run < w[1].run));
    assert_eq!(results(&back.records), results(&one.records));
    // A summary of the records as read back from disk is the same bytes too.
    let (lm, lr) = load(&tmp.join("jobs2")).unwrap();
    assert_eq!(Summary::compute(&lm, &lr).to_json().into_bytes(), reference);

    // Sanity of the content (independent of our own numbers where possible).
    let s = Summary::compute(&m, &one.records);
    assert_eq!(s.n, 203);
    let infeasible = (0..203u64).filter(|r| r % 37 == 5).count() as u64;
    assert_eq!(s.statuses["infeasible"], infeasible);
    assert_eq!(s.solver_failures.runs, infeasible);
    assert_eq!(s.miss.as_ref().unwrap().radial.missing, infeasible);
    let over = one
        .records
        .iter()
        .filter(|r| r.fuel.unwrap() > 400.0)
        .count() as u64;
    assert_eq!(s.fuel.as_ref().unwrap().over_capacity, Some(over));
    let successes = one.records.iter().filter(|r| r.success).count() as u64;
    assert_eq!(s.success.count, successes);
}

#[test]
fn a_run_draws_the_same_numbers_whoever_computes_it() {
    // Run 17 of seed 42: through the runner (in a shard) and by hand.
    let tmp = TempDir::new("stream");
    let mut m = manifest(40);
    m.shard = Shard::new(2, 3).unwrap();
    assert!(m.run_range().contains(&17));
    let out = run_dir(&tmp.0, &m, 2);
    let got = out.records.iter().find(|r| r.run == 17).unwrap();
    let mut by_hand = synthetic_run(17, &mut Stream::new(42, 17, Purpose::RUN));
    by_hand.run = 17;
    by_hand.seed = 42;
    assert_eq!(got.without_timing(), by_hand.without_timing());
}

#[test]
fn an_interrupted_campaign_resumes_to_the_same_summary() {
    let tmp = TempDir::new("resume");
    let m = manifest(120);
    run_dir(&tmp.join("whole"), &m, 2);
    let reference = summary_bytes(&tmp.join("whole"));

    // Cancel after 30 records have been written.
    let dir = tmp.join("interrupted");
    let cancel = AtomicBool::new(false);
    let seen = AtomicU64::new(0);
    let progress = |p: &Progress| {
        if seen.fetch_add(1, Ordering::SeqCst) + 1 >= 30 {
            cancel.store(true, Ordering::SeqCst);
        }
        assert_eq!(p.total, 120);
    };
    let first = run_campaign(
        &dir,
        &m,
        OpenMode::New,
        &RunOptions {
            jobs: Some(2),
            progress: Some(&progress),
            cancel: Some(&cancel),
        },
        synthetic_run,
    )
    .unwrap();
    assert!(first.cancelled);
    assert!(
        first.missing > 0 && first.records.len() >= 30,
        "{}",
        first.records.len()
    );
    // What was written is readable; simulate a kill in the middle of a line on top.
    let path = dir.join(RECORDS_FILE);
    let before = read_records(&path).unwrap();
    assert_eq!(before.records.len(), first.records.len());
    assert!(!before.torn_tail);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.extend_from_slice(br#"{"run":119,"seed":42,"status":"opt"#);
    std::fs::write(&path, &bytes).unwrap();
    let torn = read_records(&path).unwrap();
    assert!(torn.torn_tail && torn.records.len() == first.records.len());

    // A new campaign into it is refused and changes nothing.
    let err = run_campaign(
        &dir,
        &m,
        OpenMode::New,
        &RunOptions::default(),
        synthetic_run,
    );
    assert!(matches!(err, Err(CampaignError::AlreadyExists { .. })));
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    // Resuming with another seed is refused.
    let mut other = m.clone();
    other.seed = 43;
    let err = run_campaign(
        &dir,
        &other,
        OpenMode::Resume,
        &RunOptions::default(),
        synthetic_run,
    );
    assert!(
        matches!(err, Err(CampaignError::Mismatch { field: "seed", .. })),
        "{err:?}"
    );

    let ran = Mutex::new(Vec::new());
    let resumed = run_campaign(
        &dir,
        &m,
        OpenMode::Resume,
        &RunOptions {
            jobs: Some(1),
            ..Default::default()
        },
        |run, s: &mut Stream| {
            ran.lock().unwrap().push(run);
            synthetic_run(run, s)
        },
    )
    .unwrap();
    assert_eq!(resumed.resumed as usize, first.records.len());
    assert_eq!(ran.lock().unwrap().len() as u64, 120 - resumed.resumed);
    assert_eq!(resumed.missing, 0);
    write_summaries(&dir, &m, &resumed.records, None).unwrap();
    assert_eq!(summary_bytes(&dir), reference);
    let file = read_records(&path).unwrap();
    assert!(!file.torn_tail && file.records.len() == 120);
}

#[test]
fn progress_counts_every_run_and_panics_become_records() {
    let tmp = TempDir::new("progress");
    let m = manifest(50);
    let calls = Mutex::new(Vec::new());
    let progress = |p: &Progress| calls.lock().unwrap().push((p.done, p.failures));
    let out = run_campaign(
        &tmp.0,
        &m,
        OpenMode::New,
        &RunOptions {
            jobs: Some(2),
            progress: Some(&progress),
            cancel: None,
        },
        |run, s: &mut Stream| {
            if run == 13 {
                panic!("run 13 blew up");
            }
            synthetic_run(run, s)
        },
    )
    .unwrap();
    let calls = calls.into_inner().unwrap();
    assert_eq!(
        calls.iter().map(|c| c.0).collect::<Vec<_>>(),
        (1..=50).collect::<Vec<_>>()
    );
    let failures = out.records.iter().filter(|r| !r.success).count() as u64;
    assert_eq!(calls.last().unwrap().1, failures);
    let r13 = &out.records[13];
    assert_eq!(r13.status, status::PANICKED);
    assert_eq!(r13.extra["panic"], "run 13 blew up");
    let s = Summary::compute(&m, &out.records);
    assert_eq!(s.statuses[status::PANICKED], 1);
    assert_eq!(s.n, 50);
}

#[test]
fn merges_that_are_not_one_campaign_are_refused() {
    let tmp = TempDir::new("refuse");
    let m = manifest(30);
    let shard = |k: u32, n: u32, edit: &dyn Fn(&mut Manifest)| {
        let mut sm = m.clone();
        sm.shard = Shard::new(k, n).unwrap();
        edit(&mut sm);
        let d = tmp.join(&format!("s{k}of{n}-{}-{}", sm.seed, sm.campaign));
        run_dir(&d, &sm, 1);
        d
    };
    let s1 = shard(1, 3, &|_| {});
    let s2 = shard(2, 3, &|_| {});
    let s3 = shard(3, 3, &|_| {});
    assert!(merge(&[s3.clone(), s1.clone(), s2.clone()]).is_ok());

    let other_seed = shard(3, 3, &|m| m.seed = 7);
    assert!(matches!(
        merge(&[s1.clone(), s2.clone(), other_seed]),
        Err(CampaignError::Mismatch { field: "seed", .. })
    ));
    let other_campaign = shard(3, 3, &|m| m.campaign = "Other".into());
    assert!(matches!(
        merge(&[s1.clone(), s2.clone(), other_campaign]),
        Err(CampaignError::Mismatch {
            field: "campaign",
            ..
        })
    ));
    let other_split = shard(3, 4, &|_| {});
    assert!(matches!(
        merge(&[s1.clone(), s2.clone(), other_split]),
        Err(CampaignError::Mismatch {
            field: "shard count",
            ..
        })
    ));
    assert!(matches!(
        merge(&[s1.clone(), s2.clone(), s2.clone()]),
        Err(CampaignError::DuplicateShard { .. })
    ));
    assert_eq!(
        merge(&[s1.clone(), s3.clone()]),
        Err(CampaignError::MissingShards {
            count: 3,
            missing: vec![2]
        })
    );
    assert_eq!(merge(&[]), Err(CampaignError::NoShards));

    // An unfinished shard: drop two of its records.
    let path = s2.join(RECORDS_FILE);
    let full = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<&str> = full.lines().collect();
    let mut dropped: Vec<u64> = lines[..2]
        .iter()
        .map(|l| serde_json::from_str::<Record>(l).unwrap().run)
        .collect();
    dropped.sort();
    lines.drain(..2);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    assert_eq!(
        merge(&[s1.clone(), s2.clone(), s3.clone()]),
        Err(CampaignError::MissingRuns {
            count: 2,
            first: dropped
        })
    );
    // Overlap: a record of shard 1 copied into shard 2.
    let extra = std::fs::read_to_string(s1.join(RECORDS_FILE)).unwrap();
    let first_line = extra.lines().next().unwrap();
    std::fs::write(&path, full.clone() + first_line + "\n").unwrap();
    assert!(matches!(
        merge(&[s1.clone(), s2.clone(), s3.clone()]),
        Err(CampaignError::RunOutsideShard { .. })
    ));
    // A run twice in one shard.
    let dup = full.lines().next().unwrap();
    std::fs::write(&path, full.clone() + dup + "\n").unwrap();
    assert!(matches!(
        merge(&[s1.clone(), s2.clone(), s3.clone()]),
        Err(CampaignError::DuplicateRun { .. })
    ));
    // A line that is not a record, with its line number.
    std::fs::write(&path, "{\"run\": 1}\n").unwrap();
    assert!(matches!(
        merge(&[s1, s2, s3]),
        Err(CampaignError::Parse { line: 1, .. })
    ));
    // A directory without a manifest.
    assert!(matches!(
        merge(&[tmp.join("nowhere")]),
        Err(CampaignError::NotACampaign { .. })
    ));
}

#[test]
fn bad_options_write_nothing() {
    let tmp = TempDir::new("bad-options");
    let dir = tmp.join("out");
    let mut m = manifest(10);
    m.summary.confidence = 1.0;
    assert!(matches!(
        run_campaign(
            &dir,
            &m,
            OpenMode::New,
            &RunOptions::default(),
            synthetic_run
        ),
        Err(CampaignError::BadOption { .. })
    ));
    let m = manifest(10);
    let zero_jobs = RunOptions {
        jobs: Some(0),
        ..Default::default()
    };
    assert!(matches!(
        run_campaign(&dir, &m, OpenMode::New, &zero_jobs, synthetic_run),
        Err(CampaignError::BadOption { .. })
    ));
    assert!(!dir.exists());
}

#[test]
fn plots_of_a_campaign() {
    use runtime::plot_campaign::*;
    let tmp = TempDir::new("plots");
    let m = manifest(300);
    let mut out = run_dir(&tmp.0, &m, 2);
    let summary = Summary::compute(&m, &out.records);
    // Without side views in the records: no fan.
    let written = plot_campaign(&tmp.0, &summary, &out.records, None).unwrap();
    assert_eq!(written.len(), 3);
    // The fan's runs (every 6th of 300) keep a side view: the fan draws those 50 over the
    // reference.
    for r in &mut out.records {
        if runtime::campaign::fan::in_fan(r.run, 300) {
            let x0 = 2000.0 + r.run as f64;
            r.side_view = Some(
                (0..=20)
                    .map(|k| [x0 * (1.0 - k as f64 / 20.0), 75.0 * (20 - k) as f64])
                    .collect(),
            );
        }
    }
    let reference: Vec<[f64; 2]> = vec![[2000.0, 1500.0], [0.0, 0.0]];
    let written = plot_campaign(&tmp.0, &summary, &out.records, Some(&reference)).unwrap();
    assert_eq!(written.len(), 4);
    let read = |name: &str| std::fs::read_to_string(tmp.join(name)).unwrap();
    let drawn = read(FAN_SVG);
    assert!(drawn.contains("flown side views (50 runs)") && drawn.contains("reference"));
    let fuel = read(FUEL_SVG);
    assert!(fuel.starts_with("<svg") && fuel.contains("capacity 400.0 kg"));
    assert!(read(MISS_SVG).contains("CEP50"));
    let touchdown = read(TOUCHDOWN_SVG);
    assert!(touchdown.contains("99 % ellipse") && touchdown.contains("target"));
    // A fan of side views: straight-in descents from a spread of start points.
    let runs: Vec<Vec<(f64, f64)>> = (0..50)
        .map(|i| {
            let x0 = 2000.0 + 10.0 * i as f64;
            (0..=20)
                .map(|k| {
                    let s = k as f64 / 20.0;
                    (x0 * (1.0 - s), 1500.0 * (1.0 - s).powi(2))
                })
                .collect()
        })
        .collect();
    let fan = TrajectoryFan {
        title: "Synthetic fan".into(),
        reference: Some(runs[0].clone()),
        runs,
    };
    plot_fan(&tmp.join("fan.svg"), &fan).unwrap();
    assert!(read("fan.svg").contains("Synthetic fan (50 runs)"));
    let empty = TrajectoryFan::default();
    assert!(plot_fan(&tmp.join("none.svg"), &empty).is_err());
}
