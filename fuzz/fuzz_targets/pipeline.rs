//! Any bytes as a mission file beside the shipped corpus (so its imports resolve), through
//! everything the CLI does: parse, format, check, render, then lowering and a bounded solve of
//! every mission that checks (`descent_tests::fuzz::run`). Must return, never panic.
//!
//! `cargo fuzz run pipeline` (docs/robustness.md). Seed it with the shipped files:
//! `cargo fuzz run pipeline ../tests/ui ../missions`; `-max_len=65536` leaves room for them.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use descent_tests::fuzz::Corpus;
use libfuzzer_sys::fuzz_target;

fn corpus() -> &'static Corpus {
    static CORPUS: OnceLock<Corpus> = OnceLock::new();
    CORPUS.get_or_init(|| Corpus::workspace().expect("the shipped .descent files"))
}

fuzz_target!(|data: &[u8]| {
    let corpus = corpus();
    // The input stands in for a mission file of the corpus, so `import "lib/mars.descent"`
    // and `import "_mars.descent"` find their files.
    let path: PathBuf = corpus
        .files
        .iter()
        .find(|(p, _)| p.ends_with("missions/quickstart.descent"))
        .map(|(p, _)| p.clone())
        .unwrap_or_else(|| PathBuf::from("fuzz.descent"));
    let loader = corpus.loader_with(&path, &String::from_utf8_lossy(data));
    let _ = descent_tests::fuzz::run(&path, data, &loader);
});
