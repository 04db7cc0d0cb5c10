//! No panic, no abort, no hang on any input: seeded mutations (byte-level edits, and number
//! literals replaced by 0, −0, 1e-300, 1e300, huge integers, negatives) of every shipped
//! `.descent` file go through the whole pipeline of `descent_tests::fuzz::run` (parse, format,
//! check with imports, rendering, lowering and a bounded solve of every mission), on a thread
//! with the CLI's 8 MiB stack. The long campaign (`fuzz_campaign`, docs/robustness.md) and the
//! cargo-fuzz targets in `fuzz/` run the same harness without this test's time bound.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use descent_tests::fuzz::{self, Corpus, Rng};

/// Inputs of the CI-sized run: about ten seconds of one core in a test build.
const INPUTS: usize = 800;

/// Longest time one input may take (a bounded solve takes milliseconds; the slowest seeds,
/// the 6-DoF missions, well under a second in a test build).
const TIMEOUT: Duration = Duration::from_secs(30);

#[test]
fn the_pipeline_never_panics_aborts_or_hangs_on_mutated_inputs() {
    let corpus = Corpus::workspace().expect("the corpus reads");
    assert!(
        corpus.files.len() >= 100 && corpus.clean.len() >= 10,
        "expected the UI tests and missions: {} files, {} that check",
        corpus.files.len(),
        corpus.clean.len()
    );
    let mut rng = Rng::new(0x5EED_D35C_E17A);
    let inputs: Vec<(PathBuf, Vec<u8>)> = (0..INPUTS)
        .map(|_| {
            let (path, text) = corpus.pick(&mut rng);
            (path.clone(), fuzz::mutate(text.as_bytes(), &mut rng))
        })
        .collect();
    // A worker runs the inputs and reports each one; this thread watches the clock.
    let (tx, rx) = mpsc::channel::<(usize, Result<fuzz::Reached, String>)>();
    let work = inputs.clone();
    let files = corpus.files.clone();
    let _worker = std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || {
            let corpus = Corpus {
                files,
                clean: Vec::new(),
            };
            for (i, (path, bytes)) in work.iter().enumerate() {
                let loader = corpus.loader_with(path, &String::from_utf8_lossy(bytes));
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    fuzz::run(path, bytes, &loader)
                }))
                .map_err(|e| {
                    e.downcast_ref::<String>()
                        .cloned()
                        .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default()
                });
                if tx.send((i, r)).is_err() {
                    return;
                }
            }
        })
        .expect("spawn the worker");
    let mut reached = fuzz::Reached::default();
    let started = Instant::now();
    for expected in 0..INPUTS {
        let (i, result) = match rx.recv_timeout(TIMEOUT) {
            Ok(x) => x,
            Err(_) => {
                let (path, bytes) = &inputs[expected];
                panic!(
                    "input {expected} (a mutation of {}) ran longer than {TIMEOUT:?}:\n----\n{}\n----",
                    path.display(),
                    String::from_utf8_lossy(bytes)
                );
            }
        };
        let (path, bytes) = &inputs[i];
        match result {
            Ok(r) => {
                reached.parsed |= r.parsed;
                reached.checked |= r.checked;
                reached.solved += r.solved;
            }
            Err(message) => panic!(
                "input {i} (a mutation of {}) panicked: {message}\n----\n{}\n----",
                path.display(),
                String::from_utf8_lossy(bytes)
            ),
        }
    }
    // The run reached every stage: numeric substitution keeps files valid enough to solve.
    assert!(reached.parsed && reached.checked, "{reached:?}");
    assert!(
        reached.solved >= INPUTS / 10,
        "only {} missions reached the solver",
        reached.solved
    );
    eprintln!(
        "{INPUTS} inputs, {} missions solved, in {:.1} s",
        reached.solved,
        started.elapsed().as_secs_f64()
    );
}

/// The numeric mutator's extremes in place of the literals of a mission that checks: each
/// literal gets two of them, in turn, so that every extreme lands on many literals. Every one
/// must give diagnostics or a status, never a panic.
#[test]
fn extreme_numbers_in_the_literals_of_the_quickstart_mission_are_handled() {
    let corpus = Corpus::workspace().expect("the corpus reads");
    let (path, text) = corpus
        .files
        .iter()
        .find(|(p, _)| p.ends_with("missions/quickstart.descent"))
        .expect("the quickstart mission");
    let literals = fuzz::number_literals(text);
    assert!(literals.len() > 20, "{}", literals.len());
    let (path, text) = (path.clone(), text.clone());
    let files = corpus.files.clone();
    let ran = fuzz::on_main_sized_stack(move || {
        let corpus = Corpus {
            files,
            clean: Vec::new(),
        };
        let extremes = fuzz::EXTREME_NUMBERS;
        let mut ran = 0;
        for (i, r) in literals.iter().enumerate() {
            for j in 0..2 {
                let x = extremes[(2 * i + j) % extremes.len()];
                let mut mutated = text.clone();
                mutated.replace_range(r.clone(), x);
                let loader = corpus.loader_with(&path, &mutated);
                fuzz::run(&path, mutated.as_bytes(), &loader);
                ran += 1;
            }
        }
        ran
    })
    .expect("no panic");
    assert!(ran >= 2 * fuzz::EXTREME_NUMBERS.len(), "{ran}");
}
