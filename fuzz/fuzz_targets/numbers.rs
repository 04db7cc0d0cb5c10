//! The numeric-substitution mutator driven by libFuzzer: the input's bytes choose a seed
//! file and the literals to replace (0, −0, 1e-300, 1e300, huge integers, negatives), so
//! nearly every input checks and reaches lowering and the bounded solve.
//!
//! `cargo fuzz run numbers` (docs/robustness.md).
#![no_main]

use std::sync::OnceLock;

use descent_tests::fuzz::{self, Corpus, Rng};
use libfuzzer_sys::fuzz_target;

fn corpus() -> &'static Corpus {
    static CORPUS: OnceLock<Corpus> = OnceLock::new();
    CORPUS.get_or_init(|| Corpus::workspace().expect("the shipped .descent files"))
}

fuzz_target!(|data: &[u8]| {
    let corpus = corpus();
    let mut seed = [0u8; 8];
    for (i, b) in data.iter().take(8).enumerate() {
        seed[i] = *b;
    }
    let mut rng = Rng::new(u64::from_le_bytes(seed));
    let (path, text) = corpus.pick(&mut rng);
    let mut mutated = text.clone();
    for _ in 0..1 + data.len() % 4 {
        mutated = fuzz::mutate_numbers(&mutated, &mut rng);
    }
    let loader = corpus.loader_with(path, &mutated);
    let _ = fuzz::run(path, mutated.as_bytes(), &loader);
});
