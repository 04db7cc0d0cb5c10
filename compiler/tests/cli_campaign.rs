//! `descent simulate`, `descent campaign` and `descent merge` end to end, as separate
//! processes: the summary.json of a campaign is the same bytes for `--jobs 1` and `--jobs 2`
//! and for two shards run by two processes and merged (docs/campaigns.md); bad shards and
//! merges of different campaigns are E0222 with nothing written. Few runs and a coarse grid
//! keep it short.

#[macro_use]
#[path = "common/fig7_grid.rs"]
mod fig7_grid;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Fig. 7 (with its glide slope: without it the optimum flies below the ground and the
/// flight touches down early) on a 2 s grid, its thrust bound and initial position dispersed (a field: the file is
/// re-checked per run; an input: set directly), flown with every error model.
const FILE: &str = concat!(
    fig7_on_a_2_s_grid!(),
    r#"
simulation Loop {
    mission Fig7
    step = 10 ms
    control pid { rate = 20 Hz }
    errors {
        thrust_noise ~ normal(100 N, 25 N) per step
        nav.r ~ normal(0 m, 1 m) per step
    }
    record { fuel  landing_error }
}

simulation Replanned {
    mission Fig7
    replan { every = 5 s }
}

sweep Table {
    mission Fig7
    vary r0 by [5 %]
    vary Lander.thrust_max by [5 %]
}

campaign Dispersed {
    simulation Loop
    runs = 6   seed = 7   fuel_capacity = 400 kg
    disperse { Lander.thrust_min ~ normal(0 %, 2 %)   r0 ~ normal(r0, [5, 5, 5] m) }
}
"#
);

fn descent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(args)
        .output()
        .expect("descent runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "descent-cli-campaign-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn campaign(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "campaign",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    descent(&args)
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn summary(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("summary.json")).expect("summary.json")
}

#[test]
fn shards_merged_and_any_job_count_give_the_same_summary() {
    let dir = scratch("shards");
    let file = dir.join("loop.descent");
    std::fs::write(&file, FILE).unwrap();
    let whole = dir.join("whole");
    let one = dir.join("one");
    ok(&campaign(&file, &whole, &["--jobs", "2"]));
    ok(&campaign(&file, &one, &["--jobs", "1"]));
    // Margins along the flown path: per run in the records (with when), per name in the
    // summary with the fraction of runs that violated it.
    let records = std::fs::read_to_string(whole.join("records.jsonl")).unwrap();
    let mut violated = 0;
    for line in records.lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        let g = r["margins"]["glide_slope"]
            .as_f64()
            .expect("a glide-slope margin");
        violated += usize::from(g < 0.0);
        assert!(r["extra"]["margin_t"]["glide_slope"].as_f64().is_some());
        assert!(r["margins"]["thrust_max"].as_f64().is_some());
    }
    let s: serde_json::Value = serde_json::from_slice(&summary(&whole)).unwrap();
    let g = &s["margins"]["glide_slope"];
    assert_eq!(g["violated"].as_u64(), Some(violated as u64));
    assert_eq!(
        g["violated_fraction"].as_f64(),
        Some(violated as f64 / g["count"].as_f64().unwrap())
    );
    let (a, b) = (dir.join("a"), dir.join("b"));
    // Two processes at once, as a job array would run them.
    let ca = Command::new(env!("CARGO_BIN_EXE_descent"))
        .args([
            "campaign",
            file.to_str().unwrap(),
            "--shard",
            "1/2",
            "--jobs",
            "1",
            "--out",
        ])
        .arg(&a)
        .spawn()
        .unwrap();
    let cb = Command::new(env!("CARGO_BIN_EXE_descent"))
        .args([
            "campaign",
            file.to_str().unwrap(),
            "--shard",
            "2/2",
            "--jobs",
            "1",
            "--out",
        ])
        .arg(&b)
        .spawn()
        .unwrap();
    ok(&ca.wait_with_output().unwrap());
    ok(&cb.wait_with_output().unwrap());
    let merged = dir.join("merged");
    ok(&descent(&[
        "merge",
        b.to_str().unwrap(),
        a.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]));
    let s = summary(&whole);
    assert_eq!(s, summary(&one), "--jobs 1 vs --jobs 2");
    assert_eq!(s, summary(&merged), "shards merged vs unsharded");
    // The plots too, the trajectory fan among them: drawn from the records' side views and
    // the manifest's reference, the same bytes from the merged shards.
    for plot in ["fuel.svg", "miss.svg", "touchdown.svg", "fan.svg"] {
        let read = |d: &Path| std::fs::read(d.join(plot)).unwrap_or_else(|e| panic!("{plot}: {e}"));
        assert!(read(&whole) == read(&one), "{plot}: --jobs 1 vs --jobs 2");
        assert!(
            read(&whole) == read(&merged),
            "{plot}: shards merged vs unsharded"
        );
    }

    // The records are the campaign's: 6 runs, each with its draws; the dispersed thrust
    // bound is around its nominal (2 % σ: within 10 % for 6 draws).
    let text = std::fs::read_to_string(whole.join("records.jsonl")).unwrap();
    let records: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 6);
    let mut flown = 0;
    for r in &records {
        let rho1 = r["draws"]["Lander.thrust_min"][0].as_f64().unwrap();
        assert!((rho1 / 4972.0 - 1.0).abs() < 0.1, "{rho1}");
        assert_eq!(r["draws"]["r0"].as_array().unwrap().len(), 3);
        // With the glide slope the nominal needs 398 of the 400 kg: a draw may be
        // infeasible, and is then recorded with its status and counted, never dropped.
        if r["status"] == "infeasible" {
            assert_eq!(r["solver_failures"], 1);
            assert!(r["fuel"].is_null() && r["success"] == false);
            continue;
        }
        assert_eq!(r["status"], "optimal", "{r}");
        flown += 1;
        // 6 runs: every run is one of the fan's (every ⌈6/50⌉-th) and keeps its side view,
        // downrange along the nominal's start (2000 m along z, up = x) against altitude: from
        // the dispersed r0 (σ 5 m) down to the ground, at most 60 points.
        let view = r["side_view"].as_array().expect("a side view");
        assert!(view.len() > 10 && view.len() <= 60, "{}", view.len());
        let point = |i: usize| [0, 1].map(|j| view[i][j].as_f64().unwrap());
        let (first, last) = (point(0), point(view.len() - 1));
        assert!(
            (first[0] - 2000.0).abs() < 25.0 && (first[1] - 1500.0).abs() < 25.0,
            "{first:?}"
        );
        assert!(last[1].abs() < 1.0 && last[0].abs() < 50.0, "{last:?}");
        // A flown run: fuel near the nominal's ~400 kg, a landing within tens of metres.
        let fuel = r["fuel"].as_f64().unwrap();
        assert!(fuel > 300.0 && fuel < 500.0, "{fuel}");
        assert!(r["miss"]["radial"].as_f64().unwrap() < 50.0, "{r}");
    }
    assert!(flown >= 3, "{flown} of 6 flown");
    let fan = std::fs::read_to_string(whole.join("fan.svg")).unwrap();
    assert!(fan.contains(&format!("({flown} runs)")) && fan.contains("reference"));

    // Resume of a finished directory runs nothing and keeps the summary.
    let again = campaign(&file, &whole, &["--resume"]);
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stdout).contains("6 resumed, 0 run"));
    assert_eq!(s, summary(&whole));

    // A different seed is a different campaign: its shard does not merge with these.
    let c = dir.join("c");
    ok(&campaign(
        &file,
        &c,
        &["--shard", "2/2", "--seed", "8", "--jobs", "1"],
    ));
    let bad = dir.join("bad");
    let o = descent(&[
        "merge",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("error[E0222]"));
    assert!(!bad.exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_shard_is_refused_before_anything_is_written() {
    let dir = scratch("bad-shard");
    let file = dir.join("loop.descent");
    std::fs::write(&file, FILE).unwrap();
    let out = dir.join("out");
    for shard in ["3/2", "0/2", "two"] {
        let o = campaign(&file, &out, &["--shard", shard]);
        assert_eq!(o.status.code(), Some(1), "{shard}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("error[E0222]"),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!out.exists(), "nothing written for {shard}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_reports_the_flight_and_writes_its_files() {
    let dir = scratch("simulate");
    let file = dir.join("loop.descent");
    std::fs::write(&file, FILE).unwrap();
    let csv = dir.join("flown.csv");
    let svg = dir.join("flown.svg");
    let o = descent(&[
        "simulate",
        file.to_str().unwrap(),
        "--simulation",
        "Loop",
        "--json",
        "--trajectory",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "flown");
    assert_eq!(v["guidance"]["status"], "optimal");
    // The propellant burnt is the mass lost: the flown trajectory's first and last m.
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let m = header.iter().position(|c| *c == "m").expect("an m column");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let burnt = rows[0][m] - rows[rows.len() - 1][m];
    let fuel = v["fuel"].as_f64().unwrap();
    assert!((burnt - fuel).abs() < 1e-6 * fuel, "{burnt} vs {fuel}");
    assert_eq!(v["record"]["fuel"], v["fuel"]);
    let margins: Vec<&str> = v["margins"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(margins, ["thrust_min", "thrust_max", "glide_slope"]);
    assert!(v["margins"][2]["t_min"].as_f64().is_some());
    assert!(svg.is_file());

    // Re-planned every 5 s: the count and its records are in the report.
    let o = descent(&[
        "simulate",
        file.to_str().unwrap(),
        "--simulation",
        "Replanned",
        "--json",
    ]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let attempts = v["replans"]["attempts"].as_u64().unwrap();
    let flight = v["final_time"].as_f64().unwrap();
    assert!(
        (attempts as f64 - (flight / 5.0).floor()).abs() <= 1.0,
        "{attempts} re-plans in {flight} s"
    );
    assert_eq!(
        v["replans"]["records"].as_array().unwrap().len() as u64,
        attempts
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep's case is the mission solved with that one value: the same fuel as `descent solve`
/// with the input set on the command line, and as the file with the field's value written in.
#[test]
fn sweep_cases_solve_the_mission_with_the_value_applied() {
    let dir = scratch("sweep");
    let file = dir.join("loop.descent");
    std::fs::write(&file, FILE).unwrap();
    let o = descent(&["sweep", file.to_str().unwrap(), "--json"]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    // One sensitivity per swept parameter beside the cases (its accuracy: tests/sensitivity.rs).
    let sens = v["sensitivities"].as_array().unwrap();
    assert_eq!(sens.len(), 2);
    assert_eq!(sens[0]["parameter"], "r0");
    assert!(
        sens.iter().all(|s| s["kkt_per_percent"].as_f64().is_some()),
        "{sens:?}"
    );
    let fuel_of = |args: &[&str]| -> f64 {
        let o = descent(args);
        ok(&o);
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        r["outputs"]["fuel"].as_f64().unwrap()
    };
    // r0 + 5 % = [1575, 0, 2100] m.
    assert_eq!(cases[0]["parameter"], "r0");
    let set = fuel_of(&[
        "solve",
        file.to_str().unwrap(),
        "--mission",
        "Fig7",
        "--set",
        "r0=[1575,0,2100]m",
        "--json",
    ]);
    let swept = cases[0]["fuel"].as_f64().unwrap();
    assert!((swept - set).abs() < 1e-6 * set, "{swept} vs {set}");
    // thrust_max + 5 % = 13923 N, written into the file.
    let edited = dir.join("edited.descent");
    std::fs::write(
        &edited,
        FILE.replace("thrust_max = 13260 N", "thrust_max = 13923 N"),
    )
    .unwrap();
    let written = fuel_of(&[
        "solve",
        edited.to_str().unwrap(),
        "--mission",
        "Fig7",
        "--json",
    ]);
    let swept = cases[1]["fuel"].as_f64().unwrap();
    assert_eq!(cases[1]["value"][0].as_f64().unwrap(), 13923.0);
    assert!(
        (swept - written).abs() < 1e-6 * written,
        "{swept} vs {written}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `vary r0, v0 by [5 %]` (thesis Table 7.2's "r0 and v0 together") applies each case to both
/// targets: the case is `descent solve` with both inputs set, not with r0 alone; the JSON names
/// the parameter `r0 & v0` and gives each target's value; the base case is the plain solve.
#[test]
fn a_coupled_sweep_case_sets_every_target() {
    let dir = scratch("coupled");
    let file = dir.join("coupled.descent");
    std::fs::write(
        &file,
        concat!(
            fig7_on_a_2_s_grid!(),
            "\nsweep Together {\n    mission Fig7\n    vary r0, v0 by [5 %]\n}\n"
        ),
    )
    .unwrap();
    let path = file.to_str().unwrap();
    let plots = dir.join("plots");
    let o = descent(&["sweep", path, "--json", "--plot", plots.to_str().unwrap()]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 1);
    let c = &cases[0];
    assert_eq!(c["parameter"], "r0 & v0");
    // `--plot`: one figure for the parameter, named after both targets, with its panels.
    let svg = std::fs::read_to_string(plots.join("r0-v0.svg")).expect("r0-v0.svg written");
    for text in [
        "sweep Together: r0 &amp; v0",
        "change from nominal [%]",
        "objective",
        "fuel [kg]",
    ] {
        assert!(svg.contains(text), "{text} in the figure");
    }
    let floats = |x: &serde_json::Value| -> Vec<f64> {
        x.as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_f64().unwrap())
            .collect()
    };
    // Each component moves by 5 % of its magnitude.
    assert_eq!(c["values"][0]["target"], "r0");
    assert_eq!(floats(&c["values"][0]["value"]), [1575.0, 0.0, 2100.0]);
    assert_eq!(c["values"][1]["target"], "v0");
    assert_eq!(floats(&c["values"][1]["value"]), [-71.25, 0.0, 105.0]);
    assert_eq!(
        floats(&c["value"]),
        [1575.0, 0.0, 2100.0, -71.25, 0.0, 105.0]
    );
    let fuel_of = |set: &[&str]| -> f64 {
        let mut args = vec!["solve", path, "--mission", "Fig7", "--json"];
        for s in set {
            args.extend_from_slice(&["--set", s]);
        }
        let o = descent(&args);
        ok(&o);
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        r["outputs"]["fuel"].as_f64().unwrap()
    };
    let both = fuel_of(&["r0=[1575,0,2100]m", "v0=[-71.25,0,105]m/s"]);
    let r0_only = fuel_of(&["r0=[1575,0,2100]m"]);
    let swept = c["fuel"].as_f64().unwrap();
    assert!((swept - both).abs() < 1e-6 * both, "{swept} vs {both}");
    assert!(
        (swept - r0_only).abs() > 1e-3 * r0_only,
        "v0 was not applied: {swept} vs r0 alone {r0_only}"
    );
    // The base case is the file's own mission.
    assert_eq!(v["nominal"]["parameter"], "nominal");
    let nominal = fuel_of(&[]);
    let base = v["nominal"]["fuel"].as_f64().unwrap();
    assert!(
        (base - nominal).abs() < 1e-6 * nominal,
        "{base} vs {nominal}"
    );
    // The KKT derivative moves both inputs together too.
    assert_eq!(v["sensitivities"][0]["parameter"], "r0 & v0");
    assert!(v["sensitivities"][0]["kkt_per_percent"].as_f64().is_some());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The parafoil's `lift_factor` and `drag_factor` (lib/titan.descent, thesis Table 7.2's C_L
/// and C_D) at 1 reproduce the nominal, and both at +5 % change the kinematic glide's
/// closed-form time of flight as the trim polar says, computed here from Quadrelli's Table 3:
/// tf ∝ 1 / V_z with V_z = V sin γ ∝ C_D (C_L² + C_D²)^(−3/4), C_D the canopy's (×1.3 for
/// the lines, scaled) plus the payload's (not scaled).
#[test]
fn the_parafoil_aerodynamic_factors_reach_the_glide_polar() {
    let dir = scratch("factors");
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    std::fs::write(
        dir.join("lib/titan.descent"),
        include_str!("../../missions/lib/titan.descent"),
    )
    .unwrap();
    let file = dir.join("kinematic.descent");
    std::fs::write(
        &file,
        concat!(
            include_str!("../../missions/parafoil_kinematic.descent"),
            "\nsweep Factors {\n    mission Banded\n",
            "    vary Parafoil.lift_factor, Parafoil.drag_factor by [1, 5 %]\n",
            "    vary Parafoil.drag_factor by [1]\n}\n"
        ),
    )
    .unwrap();
    let o = descent(&["sweep", file.to_str().unwrap(), "--json"]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    let nominal = &v["nominal"];
    assert_eq!(nominal["status"], "optimal");
    let f = |c: &serde_json::Value, k: &str| c[k].as_f64().unwrap();
    for c in [&cases[0], &cases[2]] {
        assert_eq!(c["status"], "optimal");
        assert_eq!(f(c, "tf"), f(nominal, "tf"), "{c}");
        assert_eq!(f(c, "objective"), f(nominal, "objective"), "{c}");
    }
    let c = &cases[1];
    assert_eq!(
        c["parameter"],
        "Parafoil.lift_factor & Parafoil.drag_factor"
    );
    for x in c["value"].as_array().unwrap() {
        assert!((x.as_f64().unwrap() - 1.05).abs() < 1e-15, "{c}");
    }
    assert_eq!(c["status"], "optimal");
    let alpha: f64 = 0.35 / 0.72;
    let cl = 0.091 + 0.90 * alpha;
    let cd_canopy = 1.3 * (0.25 + 0.12 * alpha * alpha);
    let cd_payload = 0.4 * 0.5 * 0.5 / 7.25;
    let sink = |k: f64| {
        let cd = k * cd_canopy + cd_payload;
        cd * ((k * cl).powi(2) + cd * cd).powf(-0.75)
    };
    let ratio = f(c, "tf") / f(nominal, "tf");
    let expected = sink(1.0) / sink(1.05);
    assert!(
        (ratio - expected).abs() < 1e-12,
        "tf ratio {ratio} vs {expected}"
    );
    assert_ne!(f(c, "objective"), f(nominal, "objective"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Ctrl-C midway: the process stops starting runs, writes what finished and exits 130; every
/// line of records.jsonl is a whole record; `--resume` runs only the missing runs, and the
/// summary then equals an uninterrupted campaign's, byte for byte.
#[test]
fn an_interrupted_campaign_keeps_its_records_and_resumes() {
    let dir = scratch("interrupt");
    let file = dir.join("loop.descent");
    std::fs::write(&file, FILE).unwrap();
    let out = dir.join("out");
    let runs = "40";
    let mut child = Command::new(env!("CARGO_BIN_EXE_descent"))
        .args([
            "campaign",
            file.to_str().unwrap(),
            "--runs",
            runs,
            "--jobs",
            "1",
        ])
        .arg("--out")
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let records = out.join("records.jsonl");
    let lines = |p: &Path| std::fs::read_to_string(p).map_or(0, |t| t.lines().count());
    let start = std::time::Instant::now();
    while lines(&records) < 3 {
        assert!(start.elapsed().as_secs() < 120, "no records after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "interrupted campaign: {status:?}");
    let text = std::fs::read_to_string(&records).unwrap();
    let done: Vec<u64> = text
        .lines()
        .map(|l| {
            let r: serde_json::Value = serde_json::from_str(l).expect("a whole record per line");
            r["run"].as_u64().unwrap()
        })
        .collect();
    assert!(done.len() >= 3 && done.len() < 40, "{} records", done.len());
    // Resume: only the missing runs, each once.
    ok(&campaign(
        &file,
        &out,
        &["--runs", runs, "--jobs", "2", "--resume"],
    ));
    let text = std::fs::read_to_string(&records).unwrap();
    let mut all: Vec<u64> = text
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["run"]
                .as_u64()
                .unwrap()
        })
        .collect();
    all.sort();
    assert_eq!(all, (0..40).collect::<Vec<u64>>());
    let whole = dir.join("whole");
    ok(&campaign(&file, &whole, &["--runs", runs, "--jobs", "2"]));
    assert_eq!(summary(&out), summary(&whole));
    let _ = std::fs::remove_dir_all(&dir);
}
