//! End-to-end tests of the `descent` binary: exit codes, output streams and formats of the CLI
//! contract (DESIGN.md).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

const FIG7: &str = r#"const g_e = 9.807 m/s^2

body Mars { gravity = [0, 0, -3.7114] m/s^2 }

/// MSL-class descent stage (Açıkmeşe & Ploen 2007).
vehicle Lander {
    wet_mass = 1905 kg
    dry_mass = 1505 kg
    engines = 6
    engine_thrust = 3100 N
    cant = 27 deg
    isp = 225 s
    thrust_min = engines * 0.3 * engine_thrust * cos(cant)
    thrust_max = engines * 0.8 * engine_thrust * cos(cant)
    alpha = 1 / (isp * g_e * cos(cant))
}

/// Açıkmeşe & Ploen (2007), Fig. 7: Mars landing with a 4° glide slope.
mission Fig7 {
    model point_mass(g = Mars.gravity, alpha = Lander.alpha)
    frame up = z

    input r0 = [2000, 0, 1500] m
    input v0 = [100, 0, -75] m/s

    initial { r = r0   v = v0   m = Lander.wet_mass }
    final   { r = [0, 0, 0] m   v = [0, 0, 0] m/s   m >= Lander.dry_mass }

    minimize fuel

    subject to {
        norm(T) in Lander.thrust_min .. Lander.thrust_max
        glide_slope(r, 4 deg)
    }

    horizon {
        step = 1 s
        time = search(20 s .. 150 s)
    }
    convexify lossless
}
"#;

/// A unit error: `50` where a length is needed (E0302).
fn bare_number() -> String {
    FIG7.replace("glide_slope(r, 4 deg)", "altitude(r) >= 50")
}

/// A temporary directory unique to this test run and call.
fn scratch() -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "descent-cli-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write fixture");
    path
}

fn descent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("run descent")
}

fn code(out: &Output) -> i32 {
    out.status.code().expect("exit code")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn check_clean_file_exits_0_and_prints_nothing() {
    let dir = scratch();
    let file = write(&dir, "fig7.descent", FIG7);
    let out = descent(&["check", s(&file)]);
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    assert_eq!(stderr(&out), "");
    assert_eq!(stdout(&out), "");
}

#[test]
fn check_error_exits_1_with_code_span_and_summary_on_stderr() {
    let dir = scratch();
    let file = write(&dir, "bad.descent", &bare_number());
    let out = descent(&["check", s(&file)]);
    assert_eq!(code(&out), 1);
    let err = stderr(&out);
    assert!(err.contains("error[E0302]"), "{err}");
    assert!(err.contains("bad.descent:"), "{err}");
    assert!(err.contains("altitude(r) >= 50"), "{err}");
    assert!(err.contains("1 error"), "{err}");
    assert!(
        !err.contains('\u{1b}'),
        "no colour when not a terminal: {err}"
    );
    assert_eq!(stdout(&out), "");
}

#[test]
fn check_warnings_do_not_fail() {
    let dir = scratch();
    let file = write(
        &dir,
        "warn.descent",
        &FIG7.replace("glide_slope(r, 4 deg)", "altitude(r) > 0 m"),
    );
    let out = descent(&["check", s(&file)]);
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    assert!(stderr(&out).contains("warning[W0101]"), "{}", stderr(&out));
}

/// `check` reports what `solve` would reject before solving (issue 9 item 5): a nonconvex
/// norm lower bound under `convexify lossless` is E0401 from `check`, with the method in a note.
#[test]
fn check_reports_the_convexity_errors_of_solve() {
    let dir = scratch();
    let file = write(
        &dir,
        "keepout.descent",
        &FIG7.replace("glide_slope(r, 4 deg)", "norm(r) >= 10 m"),
    );
    let checked = descent(&["check", s(&file)]);
    assert_eq!(code(&checked), 1, "{}", stderr(&checked));
    let err = stderr(&checked);
    assert!(err.contains("error[E0401]"), "{err}");
    assert!(
        err.contains("is solved by lossless convexification (as the file says)"),
        "{err}"
    );
    let solved = descent(&["solve", s(&file)]);
    assert_eq!(code(&solved), 1, "{}", stderr(&solved));
    assert!(
        stderr(&solved).contains("error[E0401]"),
        "{}",
        stderr(&solved)
    );
}

#[test]
fn check_several_files_fails_if_any_fails() {
    let dir = scratch();
    let good = write(&dir, "good.descent", FIG7);
    let bad = write(&dir, "bad.descent", &bare_number());
    let out = descent(&["check", s(&good), s(&bad)]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("E0302"));
}

#[test]
fn check_json_is_one_array_with_every_field() {
    let dir = scratch();
    let file = write(&dir, "bad.descent", &bare_number());
    let out = descent(&["check", "--format", "json", s(&file)]);
    assert_eq!(code(&out), 1);
    let value: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("valid JSON");
    let items = value.as_array().expect("an array");
    assert_eq!(items.len(), 1, "{value}");
    let d = &items[0];
    for key in [
        "file",
        "start",
        "end",
        "line",
        "column",
        "end_line",
        "end_column",
        "severity",
        "code",
        "message",
        "labels",
        "notes",
        "help",
    ] {
        assert!(d.get(key).is_some(), "missing `{key}` in {d}");
    }
    assert_eq!(d["code"], "E0302");
    assert_eq!(d["severity"], "error");
    assert!(d["file"].as_str().unwrap_or("").ends_with("bad.descent"));
    // The span is the literal `50` on the line `altitude(r) >= 50`.
    let text = bare_number();
    let (start, end) = (
        d["start"].as_u64().unwrap() as usize,
        d["end"].as_u64().unwrap() as usize,
    );
    assert_eq!(&text[start..end], "50");
    let line = text[..start].matches('\n').count() + 1;
    assert_eq!(d["line"].as_u64(), Some(line as u64));
    assert!(d["labels"][0]["primary"].as_bool().unwrap_or(false));
}

#[test]
fn check_json_clean_is_an_empty_array() {
    let dir = scratch();
    let file = write(&dir, "fig7.descent", FIG7);
    let out = descent(&["check", "--format", "json", s(&file)]);
    assert_eq!(code(&out), 0);
    let value: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("valid JSON");
    assert_eq!(value, serde_json::json!([]));
}

#[test]
fn check_missing_file_exits_1_naming_it() {
    let dir = scratch();
    let missing = dir.join("nope.descent");
    let out = descent(&["check", s(&missing)]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("nope.descent"), "{}", stderr(&out));
}

#[test]
fn usage_errors_exit_1() {
    assert_eq!(code(&descent(&["check"])), 1);
    assert_eq!(code(&descent(&["frobnicate"])), 1);
    assert_eq!(
        code(&descent(&["emit", "x.descent"])),
        1,
        "--out is required"
    );
    let help = descent(&["--help"]);
    assert_eq!(code(&help), 0);
    for word in ["check", "solve", "emit", "fmt", "explain", "prelude", "lsp"] {
        assert!(stdout(&help).contains(word), "help lacks {word}");
    }
}

#[test]
fn fmt_check_lists_unformatted_files_and_exits_1_without_writing() {
    let dir = scratch();
    let messy = "const   a =   1 m\nconst b=a*2\n";
    let file = write(&dir, "messy.descent", messy);
    let out = descent(&["fmt", "--check", s(&file)]);
    assert_eq!(code(&out), 1, "stderr: {}", stderr(&out));
    assert!(stdout(&out).contains("messy.descent"));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), messy);
}

#[test]
fn fmt_rewrites_in_place_and_is_idempotent() {
    let dir = scratch();
    let file = write(&dir, "messy.descent", "const   a =   1 m\nconst b=a*2\n");
    let out = descent(&["fmt", s(&file)]);
    assert_eq!(code(&out), 0, "stderr: {}", stderr(&out));
    let once = std::fs::read_to_string(&file).unwrap();
    assert_ne!(once, "const   a =   1 m\nconst b=a*2\n");
    assert_eq!(code(&descent(&["fmt", "--check", s(&file)])), 0);
    assert_eq!(code(&descent(&["fmt", s(&file)])), 0);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), once);
}

#[test]
fn fmt_refuses_a_file_with_syntax_errors() {
    let dir = scratch();
    let broken = "const a = (1 m\n";
    let file = write(&dir, "broken.descent", broken);
    let out = descent(&["fmt", s(&file)]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("error[E01"), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), broken);
}

#[test]
fn explain_prints_title_explanation_and_example() {
    let out = descent(&["explain", "E0302"]);
    assert_eq!(code(&out), 0);
    let text = stdout(&out);
    assert!(text.starts_with("E0302: bare number"), "{text}");
    assert!(text.contains("Example:"), "{text}");
    assert!(text.contains("altitude(r) >= 50"), "{text}");
    assert_eq!(code(&descent(&["explain", "e0302"])), 0, "case-insensitive");
}

#[test]
fn explain_unknown_code_exits_1_with_the_list() {
    let out = descent(&["explain", "E9999"]);
    assert_eq!(code(&out), 1);
    let err = stderr(&out);
    assert!(err.contains("E9999"), "{err}");
    assert!(err.contains("E0201") && err.contains("W0101"), "{err}");
}

#[test]
fn prelude_prints_the_point_mass_model() {
    let out = descent(&["prelude"]);
    assert_eq!(code(&out), 0);
    assert!(stdout(&out).contains("model point_mass"));
    assert!(stdout(&out).contains("def glide_slope"));
}

#[test]
fn solve_with_errors_exits_1() {
    let dir = scratch();
    let file = write(&dir, "bad.descent", &bare_number());
    let out = descent(&["solve", s(&file)]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("E0302"));
}

#[test]
fn solve_set_of_an_unknown_input_is_e0214() {
    let dir = scratch();
    let file = write(&dir, "fig7.descent", FIG7);
    let out = descent(&["solve", s(&file), "--set", "r_0=[1500,500,2000]m"]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("E0214"), "{}", stderr(&out));
}

#[test]
fn solve_unknown_mission_exits_1() {
    let dir = scratch();
    let file = write(&dir, "fig7.descent", FIG7);
    let out = descent(&["solve", s(&file), "--mission", "Fig8"]);
    assert_eq!(code(&out), 1);
    assert!(
        stderr(&out).contains("Fig7"),
        "lists the missions: {}",
        stderr(&out)
    );
}

#[test]
fn lsp_without_a_client_exits_1_saying_why() {
    // stdin is closed at once: no `shutdown`/`exit`, so exit 1 (tests/lsp.rs has the sessions).
    let out = descent(&["lsp"]);
    assert_eq!(code(&out), 1);
    assert!(stdout(&out).is_empty());
    assert!(
        stderr(&out).contains("closed the connection"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn solve_set_values_are_checked_against_the_input() {
    let dir = scratch();
    let file = write(&dir, "fig7.descent", FIG7);
    let shape = descent(&["solve", s(&file), "--set", "r0=[1500,500]m"]);
    assert_eq!(code(&shape), 1);
    assert!(stderr(&shape).contains("E0305"), "{}", stderr(&shape));
    let bare = descent(&["solve", s(&file), "--set", "r0=[1500,500,2000]"]);
    assert_eq!(code(&bare), 1);
    assert!(stderr(&bare).contains("E0302"), "{}", stderr(&bare));
    let malformed = descent(&["solve", s(&file), "--set", "r0"]);
    assert_eq!(code(&malformed), 1, "NAME=VALUE is required");
}

#[test]
fn check_explain_method_names_the_method_of_every_mission() {
    let dir = scratch();
    let lossless = write(&dir, "fig7.descent", FIG7);
    let auto = write(
        &dir,
        "auto.descent",
        &FIG7.replace("convexify lossless", "convexify auto"),
    );
    let out = descent(&["check", "--explain-method", s(&lossless), s(&auto)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("mission Fig7: lossless convexification (as the file says)"),
        "{err}"
    );
    assert!(
        err.contains("mission Fig7: lossless convexification (auto)"),
        "{err}"
    );
}

#[test]
fn solve_verbose_prints_the_scvx_iteration_table_on_stderr() {
    let mission = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/szmuk2018_6dof.descent");
    let out = descent(&[
        "solve",
        s(&mission),
        "--mission",
        "Planar",
        "--verbose",
        "--json",
    ]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let err = stderr(&out);
    let table: Vec<&str> = err.lines().skip_while(|l| !l.starts_with("iter")).collect();
    assert!(
        table.len() >= 2,
        "a header and at least one iteration: {err}"
    );
    assert!(table[0].contains("‖ν‖₁") && table[0].contains("solve ms"));
    // stdout stays one JSON object.
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("one JSON object");
    assert_eq!(json["method"], "successive");
    assert_eq!(json["status"], "optimal");
}

#[test]
fn solve_plot_draws_a_successive_solution() {
    let dir = scratch();
    let mission = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/szmuk2016_drag.descent");
    let svg = dir.join("drag.svg");
    let out = descent(&["solve", s(&mission), "--plot", s(&svg)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(!stderr(&out).contains("not drawn"), "{}", stderr(&out));
    let text = std::fs::read_to_string(&svg).expect("the SVG is written");
    assert!(text.contains("Side view") && text.contains("Thrust pointing angle"));
    // A path that cannot be written: an input error, the summary still printed.
    let bad = dir.join("no-such-dir").join("x.svg");
    let out = descent(&["solve", s(&mission), "--plot", s(&bad)]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("cannot write"), "{}", stderr(&out));
    assert!(stdout(&out).contains("converged"));
}

// ---------------------------------------------------------------------------------------------
// Hostile input (issue 8): each test failed before the fix it names.

/// `descent ARGS`, killed after `secs` seconds: `None` if it had to be killed.
fn descent_within(args: &[&str], secs: u64) -> Option<Output> {
    use std::io::Read;
    let mut child = Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(args)
        .env("NO_COLOR", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run descent");
    // Drained while it runs: a full pipe would block it.
    let drain = |pipe: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out = drain(
        child
            .stdout
            .take()
            .map(|p| Box::new(p) as Box<dyn Read + Send>),
    );
    let err = drain(
        child
            .stderr
            .take()
            .map(|p| Box::new(p) as Box<dyn Read + Send>),
    );
    let start = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            return Some(Output {
                status,
                stdout: out.join().unwrap_or_default(),
                stderr: err.join().unwrap_or_default(),
            });
        }
        if start.elapsed().as_secs() >= secs {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// One JSON object with `status` and `diagnostics` (and nothing else on stdout).
fn one_json_object(out: &Output) -> serde_json::Value {
    let text = stdout(out);
    let value: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("not one JSON object ({e}): {text:?}"));
    assert!(value.is_object(), "{value}");
    assert!(value["status"].is_string(), "no status: {value}");
    assert!(value["diagnostics"].is_array(), "no diagnostics: {value}");
    value
}

fn codes_of(value: &serde_json::Value) -> Vec<String> {
    value["diagnostics"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|d| d["code"].as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn solver_keys_that_solve_refuses_are_refused_by_check_on_the_key() {
    let dir = scratch();
    for key in [
        "presolve_enable",
        "direct_kkt_solver",
        "input_sparse_dropzeros",
        "chordal_decomposition_enable",
    ] {
        let file = write(
            &dir,
            &format!("{key}.descent"),
            &FIG7.replace(
                "convexify lossless",
                &format!("convexify lossless\n    solver {{ {key} = true }}"),
            ),
        );
        for command in ["check", "solve"] {
            let out = descent(&[command, s(&file)]);
            assert_eq!(code(&out), 1, "{command} {key}: {}", stderr(&out));
            let err = stderr(&out);
            assert!(err.contains("error[E0211]"), "{err}");
            // The span is the key: its line is shown and underlined, not the whole mission.
            assert!(err.contains(&format!("solver {{ {key} = true }}")), "{err}");
            assert!(!err.contains("mission Fig7 {"), "spans the mission: {err}");
        }
    }
}

#[test]
fn step_grids_past_the_node_cap_are_check_errors_in_bounded_time() {
    let dir = scratch();
    for (step, time) in [
        ("1e-5 s", "search(20 s .. 150 s)"),
        ("1 s", "1e9 s"),
        ("1 s", "search(20 s .. 1e9 s)"),
        ("1e-300 s", "search(20 s .. 150 s)"),
        ("1e-300 s", "80 s"),
    ] {
        let text = FIG7
            .replace("step = 1 s", &format!("step = {step}"))
            .replace("time = search(20 s .. 150 s)", &format!("time = {time}"));
        let file = write(&dir, "grid.descent", &text);
        for command in ["check", "solve"] {
            let out = descent_within(&[command, s(&file)], 30)
                .unwrap_or_else(|| panic!("{command} with step {step}, time {time} hung"));
            assert_eq!(code(&out), 1, "{step} {time}: {}", stderr(&out));
            let err = stderr(&out);
            assert!(
                err.contains("error[E0311]") && err.contains("at most 100000"),
                "{err}"
            );
        }
    }
}

#[test]
fn deep_chains_check_without_overflowing_the_stack() {
    let dir = scratch();
    let mut consts = String::new();
    for i in 0..3000 {
        consts.push_str(&format!("const c{i} = c{} + 1 m\n", i + 1));
    }
    consts.push_str("const c3000 = 1 m\n");
    let file = write(&dir, "consts.descent", &consts);
    let out = descent(&["check", s(&file)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let mut defs = String::from("const z = d0(1 m)\n");
    for i in 0..800 {
        defs.push_str(&format!("def d{i}(x) = d{}(x) + 1 m\n", i + 1));
    }
    defs.push_str("def d800(x) = x\n");
    let file = write(&dir, "defs.descent", &defs);
    let out = descent(&["check", s(&file)]);
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("error[E0217]"), "{}", stderr(&out));
    let chain = dir.join("chain");
    std::fs::create_dir_all(&chain).unwrap();
    for i in 0..6000 {
        let import = if i < 5999 {
            format!("import \"f{}.descent\"\n", i + 1)
        } else {
            String::new()
        };
        write(
            &chain,
            &format!("f{i}.descent"),
            &format!("{import}const k{i} = 1 m\n"),
        );
    }
    let out = descent(&["check", s(&chain.join("f0.descent"))]);
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("error[E0217]"), "{}", stderr(&out));
}

#[test]
fn unbounded_inputs_are_diagnostics_naming_the_limit() {
    let dir = scratch();
    let args = vec!["1"; 20_000].join(", ");
    let file = write(&dir, "diag.descent", &format!("const D = diag({args})\n"));
    let out = descent_within(&["check", s(&file)], 30).expect("diag of 20000 hung");
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("error[E0305]") && stderr(&out).contains("at most 65536"));
    // Devices and FIFOs are not read: /dev/zero would fill memory, a FIFO block forever.
    let zero = write(&dir, "zero.descent", "import \"/dev/zero\"\n");
    let out = descent_within(&["check", s(&zero)], 30).expect("import of /dev/zero hung");
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("error[E0204]"), "{}", stderr(&out));
    let fifo = dir.join("pipe.descent");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let file = write(&dir, "fifo.descent", "import \"pipe.descent\"\n");
        let out = descent_within(&["check", s(&file)], 30).expect("import of a FIFO hung");
        assert_eq!(code(&out), 1);
        assert!(
            stderr(&out).contains("not a regular file"),
            "{}",
            stderr(&out)
        );
        let out = descent_within(&["check", s(&fifo)], 30).expect("checking a FIFO hung");
        assert_eq!(code(&out), 1);
    }
    let big = dir.join("big.descent");
    std::fs::write(&big, vec![b'\n'; (4 << 20) + 1]).unwrap();
    let out = descent(&["check", s(&big)]);
    assert_eq!(code(&out), 1);
    assert!(
        stderr(&out).contains("at most 4194304 bytes"),
        "{}",
        stderr(&out)
    );
    // The 6-DoF mission at 65536 nodes (inside the grid cap) grew past 6.7 GB.
    let six = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/szmuk2018_6dof.descent");
    let text = std::fs::read_to_string(six)
        .unwrap()
        .replacen("nodes = 50", "nodes = 65536", 1);
    let file = write(&dir, "6dof.descent", &text);
    let out = descent_within(&["solve", s(&file), "--mission", "Planar"], 60)
        .expect("the 65536-node 6-DoF mission ran on");
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("error[E0311]") && stderr(&out).contains("at most 200000"));
}

#[test]
fn a_closed_or_full_stdout_never_panics() {
    let dir = scratch();
    let file = write(&dir, "fig7.descent", FIG7);
    let bad = write(&dir, "bad.descent", &bare_number());
    // Closed: the reader is gone before anything is written (`descent solve … | true`).
    for args in [
        vec!["solve", s(&file)],
        vec!["solve", s(&file), "--json"],
        vec!["check", "--format", "json", s(&bad)],
        vec!["prelude"],
        vec!["explain", "E0302"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_descent"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("run descent");
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("wait");
        assert_ne!(code(&out), 101, "{args:?}: {}", stderr(&out));
        assert!(
            !stderr(&out).contains("panicked"),
            "{args:?}: {}",
            stderr(&out)
        );
        assert!(
            !stderr(&out).contains("cannot write"),
            "quietly: {}",
            stderr(&out)
        );
    }
    // Full: exit 1 with a message, never 0 having written nothing.
    if let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") {
        for args in [
            vec!["solve", s(&file)],
            vec!["check", "--format", "json", s(&file)],
            vec!["check", "--format", "json", s(&bad)],
            vec!["prelude"],
        ] {
            let out = Command::new(env!("CARGO_BIN_EXE_descent"))
                .args(&args)
                .stdout(full.try_clone().unwrap())
                .output()
                .expect("run descent");
            assert_eq!(code(&out), 1, "{args:?}: {}", stderr(&out));
            assert!(
                stderr(&out).contains("cannot write the output"),
                "{}",
                stderr(&out)
            );
        }
    }
}

#[test]
fn fmt_never_leaves_a_truncated_file() {
    let dir = scratch();
    // About 12 kB before and after formatting; a 4 kB file-size limit stops the write.
    let messy: String = (0..400)
        .map(|i| format!("const   c{i} =   {i}   m\n"))
        .collect();
    let file = write(&dir, "messy.descent", &messy);
    let script = format!(
        "ulimit -f 4; exec '{}' fmt '{}'",
        env!("CARGO_BIN_EXE_descent"),
        s(&file)
    );
    let out = Command::new("sh")
        .args(["-c", &script])
        .output()
        .expect("sh");
    assert_ne!(code_or_signal(&out), 0, "the write should have failed");
    let after = std::fs::read_to_string(&file).unwrap();
    assert_eq!(after, messy, "the original is untouched");
    // Without the limit it is formatted.
    let out = descent(&["fmt", s(&file)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(std::fs::read_to_string(&file)
        .unwrap()
        .starts_with("const c0 = 0 m\n"));
}

fn code_or_signal(out: &Output) -> i32 {
    out.status.code().unwrap_or(-1)
}

#[test]
fn solve_json_prints_one_object_on_every_failure_path() {
    let dir = scratch();
    let good = write(&dir, "fig7.descent", FIG7);
    // A file of shared items and no mission (a file of several solves them all).
    let none = write(
        &dir,
        "none.descent",
        &FIG7[..FIG7.find("/// Açıkmeşe").unwrap()],
    );
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![s(&write(&dir, "syntax.descent", "const a = (1 m\n")).into()],
            "E0106",
        ),
        (
            vec![s(&write(&dir, "unit.descent", &bare_number())).into()],
            "E0302",
        ),
        (vec![s(&dir.join("missing.descent")).into()], "E0204"),
        (vec![s(&good).into(), "--set".into(), "r0".into()], "E0214"),
        (vec![s(&good).into(), "--set".into(), "q=1".into()], "E0214"),
        (
            vec![s(&good).into(), "--set".into(), "r0=[1,2]m".into()],
            "E0305",
        ),
        (
            vec![s(&good).into(), "--mission".into(), "Fig8".into()],
            "E0218",
        ),
        (vec![s(&none).into()], "E0218"),
    ];
    for (args, want) in cases {
        let mut all = vec!["solve".to_string(), "--json".to_string()];
        all.extend(args.iter().cloned());
        let refs: Vec<&str> = all.iter().map(String::as_str).collect();
        let out = descent(&refs);
        assert_eq!(code(&out), 1, "{args:?}: {}", stderr(&out));
        let value = one_json_object(&out);
        assert_eq!(value["status"], "input_error", "{args:?}: {value}");
        assert!(
            codes_of(&value).iter().any(|c| c == want),
            "{args:?}: {value}"
        );
    }
    // A successful solve has `diagnostics` too.
    let out = descent(&["solve", "--json", s(&good)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let value = one_json_object(&out);
    assert_eq!(value["status"], "optimal");
    // check --format json of a missing file is not `[]`.
    let out = descent(&["check", "--format", "json", s(&dir.join("missing.descent"))]);
    assert_eq!(code(&out), 1);
    let value: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(value[0]["code"], "E0204", "{value}");
}

#[test]
fn imports_are_read_once_by_identity_and_only_descent_files_are_read() {
    let dir = scratch();
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    write(
        &dir,
        "lib/mars.descent",
        "body Mars { gravity = [0, 0, -3.7114] m/s^2 }\n",
    );
    let file = write(
        &dir,
        "two_paths.descent",
        "import \"lib/mars.descent\"\nimport \"lib/../lib/./mars.descent\"\nconst g = Mars.gravity\n",
    );
    let out = descent(&["check", s(&file)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    // Relative to the working directory, one path climbs out of it and back in: lexically
    // `../D/lib/mars.descent` and `lib/mars.descent` differ (this was E0201 "defined twice").
    let name = dir.file_name().unwrap().to_string_lossy().into_owned();
    write(
        &dir,
        "climb.descent",
        &format!("import \"lib/mars.descent\"\nimport \"../{name}/lib/mars.descent\"\n"),
    );
    let out = Command::new(env!("CARGO_BIN_EXE_descent"))
        .args(["check", "climb.descent"])
        .current_dir(&dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("run descent");
    assert_eq!(code(&out), 0, "read twice: {}", stderr(&out));
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(dir.join("lib"), dir.join("other")).unwrap();
        let file = write(
            &dir,
            "linked.descent",
            "import \"lib/mars.descent\"\nimport \"other/mars.descent\"\n",
        );
        let out = descent(&["check", s(&file)]);
        assert_eq!(code(&out), 0, "one file through a link: {}", stderr(&out));
        // A `.descent` link to a secret is judged by its target.
        write(
            &dir,
            "secret.txt",
            "root:$6$SECRET-HASH:19000:0:99999:7:::\n",
        );
        std::os::unix::fs::symlink(dir.join("secret.txt"), dir.join("sneaky.descent")).unwrap();
        let file = write(&dir, "leak2.descent", "import \"sneaky.descent\"\n");
        let out = descent(&["check", s(&file)]);
        assert_eq!(code(&out), 1);
        assert!(!stderr(&out).contains("SECRET"), "{}", stderr(&out));
    }
    write(&dir, "shadow", "root:$6$SECRET-HASH:19000:0:99999:7:::\n");
    let file = write(&dir, "leak.descent", "import \"shadow\"\n");
    for args in [
        vec!["check", s(&file)],
        vec!["check", "--format", "json", s(&file)],
    ] {
        let out = descent(&args);
        assert_eq!(code(&out), 1);
        let all = format!("{}{}", stdout(&out), stderr(&out));
        assert!(all.contains("not a `.descent` file"), "{all}");
        assert!(!all.contains("SECRET"), "{all}");
    }
}

#[test]
fn raw_bytes_are_never_echoed_and_invalid_utf8_is_pinned_to_its_byte() {
    let dir = scratch();
    let path = dir.join("esc.descent");
    std::fs::write(&path, b"const a = 1 m\x1b[2J\x00 RED\n").unwrap();
    let out = descent(&["check", s(&path)]);
    assert_eq!(code(&out), 1);
    assert!(
        !out.stderr.contains(&0x1b) && !out.stderr.contains(&0),
        "{:?}",
        stderr(&out)
    );
    let path = dir.join("utf.descent");
    std::fs::write(&path, b"const a = 1 m\nconst \xff\xfe = 2\n").unwrap();
    let out = descent(&["check", "--format", "json", s(&path)]);
    assert_eq!(code(&out), 1);
    let value: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(value[0]["code"], "E0204");
    assert_eq!(
        (value[0]["line"].as_u64(), value[0]["column"].as_u64()),
        (Some(2), Some(7))
    );
    let out = descent(&["check", s(&path)]);
    assert!(stderr(&out).contains("utf.descent:2:7"), "{}", stderr(&out));
    assert!(stderr(&out).contains("0xFF"), "{}", stderr(&out));
}

#[test]
fn scvx_stops_on_stagnation_instead_of_running_a_million_iterations() {
    let dir = scratch();
    let drag = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions/szmuk2016_drag.descent");
    let text = std::fs::read_to_string(drag).unwrap().replacen(
        "    convexify successive\n",
        "    convexify successive { iterations = 1000000  tolerance = 1e-300 }\n",
        1,
    );
    assert!(text.contains("iterations = 1000000"));
    let file = write(&dir, "stall.descent", &text);
    let out =
        descent_within(&["solve", "--json", s(&file)], 120).expect("a million iterations ran");
    assert_eq!(code(&out), 3, "{}", stderr(&out));
    let value = one_json_object(&out);
    assert_eq!(value["status"], "failed", "{value}");
    assert!(stderr(&out).contains("stalled"), "{}", stderr(&out));
    let outer = value["iterations"]["outer"].as_u64().unwrap_or(u64::MAX);
    assert!(outer < 1000, "{outer} iterations");
}

/// FIG7 and a second mission at a fixed 80 s whose only input is `r0`.
fn two_missions() -> String {
    let fixed = FIG7[FIG7.find("mission Fig7").expect("mission")..]
        .replace("mission Fig7", "mission Fixed80")
        .replace("    input v0 = [100, 0, -75] m/s\n", "")
        .replace("v = v0", "v = [100, 0, -75] m/s")
        .replace(
            "step = 1 s\n        time = search(20 s .. 150 s)",
            "nodes = 60\n        time = 80 s",
        );
    format!("{FIG7}\n{fixed}")
}

#[test]
fn solve_without_mission_solves_every_mission_of_the_file() {
    let dir = scratch();
    let file = write(&dir, "two.descent", &two_missions());
    let out = descent(&["solve", s(&file)]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let text = stdout(&out);
    let fig7 = text.find("mission Fig7: optimal").expect("Fig7's summary");
    let fixed = text
        .find("mission Fixed80: optimal")
        .expect("Fixed80's summary");
    assert!(fig7 < fixed, "file order: {text}");
    assert!(text.contains("tf = 80.0000 s"), "{text}");

    // --json: one object, the missions in file order; a --set applies where the input is.
    let traj = dir.join("t.csv");
    let out = descent(&[
        "solve",
        s(&file),
        "--json",
        "--set",
        "v0=[90,0,-75]m/s",
        "--trajectory",
        s(&traj),
    ]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("one JSON object");
    assert_eq!(v["status"], "optimal");
    let missions = v["missions"].as_array().expect("missions");
    assert_eq!(missions.len(), 2);
    assert_eq!(missions[0]["mission"], "Fig7");
    assert_eq!(missions[1]["mission"], "Fixed80");
    assert_eq!(missions[1]["tf"], 80.0);
    for m in missions {
        assert_eq!(m["status"], "optimal", "{m}");
        assert!(m["diagnostics"].is_array(), "{m}");
    }
    for name in ["t.Fig7.csv", "t.Fixed80.csv"] {
        let rows = std::fs::read_to_string(dir.join(name)).expect(name);
        assert!(rows.lines().count() > 10, "{name}");
    }
    // The override reached Fig7: its first node's velocity is the one set.
    let fig7 = std::fs::read_to_string(dir.join("t.Fig7.csv")).expect("Fig7 rows");
    let header: Vec<&str> = fig7.lines().next().expect("header").split(',').collect();
    let first: Vec<&str> = fig7.lines().nth(1).expect("first row").split(',').collect();
    let vx = header.iter().position(|c| *c == "v.x").expect("v.x column");
    assert!(
        (first[vx].parse::<f64>().expect("number") - 90.0).abs() < 1e-9,
        "{fig7}"
    );

    // With `--mission` the one mission's file keeps the path as given.
    let lone = dir.join("lone.csv");
    let out = descent(&[
        "solve",
        s(&file),
        "--mission",
        "Fixed80",
        "--trajectory",
        s(&lone),
    ]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    assert!(lone.exists() && !dir.join("lone.Fixed80.csv").exists());

    // A name that is an input of no mission is E0214, and nothing is solved.
    let out = descent(&["solve", s(&file), "--json", "--set", "w0=[1,0,0]m/s"]);
    assert_eq!(code(&out), 1);
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("one JSON object");
    assert_eq!(v["status"], "input_error");
    assert_eq!(v["diagnostics"][0]["code"], "E0214");
}

#[test]
fn the_worst_mission_decides_the_exit_code() {
    let dir = scratch();
    // Fixed80 made infeasible: 20 s is too short to land from 2 km.
    let text = two_missions().replace("time = 80 s", "time = 20 s");
    let file = write(&dir, "two.descent", &text);
    let out = descent(&["solve", s(&file), "--json"]);
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("one JSON object");
    assert_eq!(v["status"], "infeasible");
    assert_eq!(v["missions"][0]["status"], "optimal");
    assert_eq!(v["missions"][1]["status"], "infeasible");
}
