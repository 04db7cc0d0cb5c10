//! The long robustness campaign: `cargo run --release -p descent-tests --bin fuzz_campaign --
//! --inputs 1000000 --out /tmp/descent-fuzz` (docs/robustness.md).
//!
//! Input `i` is mutation `i` of seed `--seed` (reproducible alone: `--from i --inputs i+1`).
//! A supervisor runs the inputs in a child process (this binary with `--worker`) that reports
//! each index before running it, so that a panic, an abort (stack overflow, failed
//! allocation) or a hang longer than `--timeout` seconds is pinned to one input, saved under
//! `--out`, and the campaign goes on from the next one.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use descent_tests::fuzz::{self, Corpus, Rng};

struct Args {
    inputs: u64,
    from: u64,
    seed: u64,
    out: PathBuf,
    timeout: u64,
    worker: bool,
    /// Time every seed that checks, unmutated, and stop.
    seeds: bool,
    /// The workspace whose `tests/ui` and `missions` are the seeds (default: this one). A
    /// copy keeps a long campaign reproducible while the tree changes.
    corpus: Option<PathBuf>,
    /// Lower and solve the missions of every k-th input only (the others stop after checking
    /// and rendering): solves are ~95 % of the time.
    solve_every: u64,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        inputs: 10_000,
        from: 0,
        seed: 0x5EED,
        out: std::env::temp_dir().join("descent-fuzz"),
        timeout: 20,
        worker: false,
        seeds: false,
        solve_every: 1,
        corpus: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--inputs" => args.inputs = value()?.parse().map_err(|e| format!("{e}"))?,
            "--from" => args.from = value()?.parse().map_err(|e| format!("{e}"))?,
            "--seed" => args.seed = value()?.parse().map_err(|e| format!("{e}"))?,
            "--timeout" => args.timeout = value()?.parse().map_err(|e| format!("{e}"))?,
            "--out" => args.out = PathBuf::from(value()?),
            "--corpus" => args.corpus = Some(PathBuf::from(value()?)),
            "--worker" => args.worker = true,
            "--seeds" => args.seeds = true,
            "--solve-every" => {
                args.solve_every = value()?.parse::<u64>().map_err(|e| format!("{e}"))?.max(1)
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(args)
}

/// Input `i` of the campaign: which seed file, and its mutated bytes.
fn input(corpus: &Corpus, seed: u64, i: u64) -> (PathBuf, Vec<u8>) {
    let mut rng = Rng::new(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let (path, text) = corpus.pick(&mut rng);
    (path.clone(), fuzz::mutate(text.as_bytes(), &mut rng))
}

fn corpus(args: &Args) -> std::io::Result<Corpus> {
    match &args.corpus {
        Some(root) => Corpus::load(root),
        None => Corpus::workspace(),
    }
}

fn worker(args: &Args) {
    let corpus = match corpus(args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("cannot read the corpus: {e}");
            std::process::exit(2);
        }
    };
    // Quiet panics: the supervisor reports them.
    std::panic::set_hook(Box::new(|_| {}));
    let (seed, from, to, every) = (args.seed, args.from, args.inputs, args.solve_every);
    let run = move || {
        let mut out = std::io::stdout().lock();
        for i in from..to {
            let (path, bytes) = input(&corpus, seed, i);
            let _ = writeln!(out, "start {i}");
            let _ = out.flush();
            let loader = corpus.loader_with(&path, &String::from_utf8_lossy(&bytes));
            let stages = if i % every == 0 {
                fuzz::Stages::All
            } else {
                fuzz::Stages::Check
            };
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                fuzz::run_stages(&path, &bytes, &loader, stages)
            }));
            let line = match result {
                Ok(r) => format!(
                    "done {i} {} {} {}",
                    u8::from(r.parsed),
                    u8::from(r.checked),
                    r.solved
                ),
                Err(_) => format!("panic {i}"),
            };
            let _ = writeln!(out, "{line}");
        }
        let _ = out.flush();
    };
    // The CLI's main thread has 8 MiB of stack: so does the campaign.
    if fuzz::on_main_sized_stack(run).is_err() {
        std::process::exit(3);
    }
}

#[derive(Default)]
struct Tally {
    ran: u64,
    parsed: u64,
    checked: u64,
    solved: u64,
    panics: Vec<u64>,
    aborts: Vec<u64>,
    timeouts: Vec<u64>,
}

/// User + system CPU seconds of process `pid` (Linux `/proc`; `None` elsewhere).
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line: 12 and 13 after the name.
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    // USER_HZ is 100 on every Linux configuration this runs on.
    Some(ticks / 100.0)
}

fn save(out: &Path, kind: &str, corpus: &Corpus, seed: u64, i: u64) {
    let (path, bytes) = input(corpus, seed, i);
    let file = out.join(format!("{kind}-{i}.descent"));
    let _ = std::fs::write(&file, &bytes);
    eprintln!(
        "{kind} on input {i} (a mutation of {}): saved as {}",
        path.display(),
        file.display()
    );
}

fn supervise(args: &Args) -> Result<Tally, String> {
    let corpus = corpus(args).map_err(|e| format!("cannot read the corpus: {e}"))?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut tally = Tally::default();
    let mut next = args.from;
    let started = Instant::now();
    while next < args.inputs {
        let mut child = Command::new(&exe);
        if let Some(root) = &args.corpus {
            child.arg("--corpus").arg(root);
        }
        let mut child = child
            .args(["--worker", "--seed", &args.seed.to_string()])
            .args(["--solve-every", &args.solve_every.to_string()])
            .args([
                "--from",
                &next.to_string(),
                "--inputs",
                &args.inputs.to_string(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start a worker: {e}"))?;
        let stdout = child.stdout.take().ok_or("no worker stdout")?;
        let (tx, rx) = mpsc::channel::<String>();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut current: Option<u64> = None;
        // When the current input started: wall clock and the worker's CPU seconds. The limit
        // is on CPU time (at `nice 19` on a busy machine a worker can wait far longer than it
        // runs), with the wall clock at 20× as a backstop.
        let mut since = (Instant::now(), cpu_seconds(child.id()));
        loop {
            let over = {
                let cpu = match (cpu_seconds(child.id()), since.1) {
                    (Some(now), Some(then)) => now - then,
                    _ => since.0.elapsed().as_secs_f64(),
                };
                current.is_some()
                    && (cpu > args.timeout as f64
                        || since.0.elapsed().as_secs_f64() > 20.0 * args.timeout as f64)
            };
            let message = if over {
                Err(mpsc::RecvTimeoutError::Timeout)
            } else {
                match rx.recv_timeout(Duration::from_secs(1)) {
                    Err(mpsc::RecvTimeoutError::Timeout) => continue,
                    other => other,
                }
            };
            match message {
                Ok(line) => {
                    let words: Vec<&str> = line.split_whitespace().collect();
                    let index = words.get(1).and_then(|w| w.parse::<u64>().ok());
                    match (words.first().copied(), index) {
                        (Some("start"), Some(i)) => {
                            current = Some(i);
                            since = (Instant::now(), cpu_seconds(child.id()));
                        }
                        (Some("done"), Some(i)) => {
                            let n = |k: usize| words.get(k).and_then(|w| w.parse::<u64>().ok());
                            tally.ran += 1;
                            tally.parsed += n(2).unwrap_or(0);
                            tally.checked += n(3).unwrap_or(0);
                            tally.solved += n(4).unwrap_or(0);
                            current = None;
                            next = i + 1;
                            if tally.ran % 50_000 == 0 {
                                eprintln!(
                                    "{} inputs in {:.0} s",
                                    tally.ran,
                                    started.elapsed().as_secs_f64()
                                );
                            }
                        }
                        (Some("panic"), Some(i)) => {
                            tally.ran += 1;
                            tally.panics.push(i);
                            save(&args.out, "panic", &corpus, args.seed, i);
                            current = None;
                            next = i + 1;
                        }
                        _ => {}
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    if let Some(i) = current {
                        tally.ran += 1;
                        tally.timeouts.push(i);
                        save(&args.out, "timeout", &corpus, args.seed, i);
                        next = i + 1;
                    }
                    break;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    let status = child.wait().map_err(|e| e.to_string())?;
                    if let Some(i) = current {
                        tally.ran += 1;
                        tally.aborts.push(i);
                        eprintln!("worker ended with {status}");
                        save(&args.out, "abort", &corpus, args.seed, i);
                        next = i + 1;
                    } else if !status.success() {
                        return Err(format!("worker failed outside an input: {status}"));
                    }
                    break;
                }
            }
        }
    }
    let secs = started.elapsed().as_secs_f64();
    let summary = format!(
        "inputs {} (seed {}, from {} to {}, solving every {}, {} seed files) in {:.0} s ({:.0} per second)\n\
         parsed {}, checked {}, missions solved {}\n\
         panics {} {:?}\naborts {} {:?}\ntimeouts (> {} s of CPU) {} {:?}\n",
        tally.ran,
        args.seed,
        args.from,
        args.inputs,
        args.solve_every,
        corpus.files.len(),
        secs,
        tally.ran as f64 / secs.max(1e-9),
        tally.parsed,
        tally.checked,
        tally.solved,
        tally.panics.len(),
        tally.panics,
        tally.aborts.len(),
        tally.aborts,
        args.timeout,
        tally.timeouts.len(),
        tally.timeouts,
    );
    print!("{summary}");
    let _ = std::fs::write(args.out.join("summary.txt"), summary);
    Ok(tally)
}

/// How long [`fuzz::run`] takes on every seed that checks, slowest first.
fn time_seeds() {
    let Ok(corpus) = Corpus::workspace() else {
        eprintln!("cannot read the corpus");
        std::process::exit(2);
    };
    let mut times = Vec::new();
    for &i in &corpus.clean {
        let (path, text) = &corpus.files[i];
        let loader = corpus.loader_with(path, text);
        let start = Instant::now();
        let r = fuzz::run(path, text.as_bytes(), &loader);
        times.push((start.elapsed().as_secs_f64(), r.solved, path.clone()));
    }
    times.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (t, solved, path) in times {
        println!("{:8.1} ms  {solved} missions  {}", t * 1e3, path.display());
    }
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("fuzz_campaign: {e}");
            std::process::exit(2);
        }
    };
    if args.worker {
        worker(&args);
        return;
    }
    if args.seeds {
        time_seeds();
        return;
    }
    match supervise(&args) {
        Ok(t) if t.panics.is_empty() && t.aborts.is_empty() && t.timeouts.is_empty() => {}
        Ok(_) => std::process::exit(1),
        Err(e) => {
            eprintln!("fuzz_campaign: {e}");
            std::process::exit(2);
        }
    }
}
