//! Random streams: one independent, reproducible stream per (master seed, run index, purpose).
//!
//! A stream is ChaCha12 (Bernstein 2008, the generator behind `rand`'s `StdRng` until 0.9) keyed
//! by the master seed and the purpose, with the run index as its 64-bit stream number (nonce):
//!
//! ```text
//!   key   = seed (u64 LE) ‖ purpose (u64 LE) ‖ "descent-stream-1"      (32 bytes)
//!   nonce = run index (u64)                 word position 0
//! ```
//!
//! Nothing depends on which thread, process or machine computes a run, nor on which runs were
//! computed before it: run 41 of seed 7 draws the same numbers in a 1-job campaign, a 64-job
//! one, or shard 3/8 of a Slurm array. Each stream has 2⁶⁸ words before it cycles.
//!
//! Purposes separate the uses of one run so that they do not disturb each other: dispersion
//! `r0` draws from `Purpose::named("r0")`, so adding a dispersion of `Lander.thrust_min` to a
//! campaign leaves every run's `r0` unchanged (common random numbers across campaign variants).
//!
//! Bit-identical output across machines also needs the same build of the program: the
//! distributions use the platform's `exp`/`ln`, and the numbers pass through the solver.

use rand::TryRng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha12Rng;
use std::convert::Infallible;

/// What a stream is for, within one run: a 64-bit label. Build one from a name with
/// [`Purpose::named`] (stable across versions: FNV-1a of the UTF-8 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Purpose(pub u64);

impl Purpose {
    /// The stream the campaign runner hands to each run's closure.
    pub const RUN: Purpose = Purpose::named("run");

    /// The purpose of a name: 64-bit FNV-1a (Fowler–Noll–Vo) of its UTF-8 bytes.
    pub const fn named(name: &str) -> Purpose {
        let bytes = name.as_bytes();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut i = 0;
        while i < bytes.len() {
            h ^= bytes[i] as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
            i += 1;
        }
        Purpose(h)
    }
}

/// Fixed tail of every stream's key: changing it changes every draw of every campaign.
const DOMAIN: &[u8; 16] = b"descent-stream-1";

/// One run's random stream for one purpose. Implements [`rand::Rng`] (through `TryRng` with
/// `Infallible` errors), so `rand_distr` distributions sample from it directly.
#[derive(Debug, Clone)]
pub struct Stream {
    seed: u64,
    run: u64,
    purpose: Purpose,
    rng: ChaCha12Rng,
}

impl Stream {
    /// The stream of `run` for `purpose` under the master `seed`.
    pub fn new(seed: u64, run: u64, purpose: Purpose) -> Stream {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(&purpose.0.to_le_bytes());
        key[16..].copy_from_slice(DOMAIN);
        let mut rng = ChaCha12Rng::from_seed(key);
        rng.set_stream(run);
        Stream {
            seed,
            run,
            purpose,
            rng,
        }
    }

    /// The stream of the same seed and run for another purpose (starts at its beginning,
    /// whatever has been drawn from `self`).
    pub fn sibling(&self, purpose: Purpose) -> Stream {
        Stream::new(self.seed, self.run, purpose)
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn run(&self) -> u64 {
        self.run
    }

    pub fn purpose(&self) -> Purpose {
        self.purpose
    }

    /// 32-bit words drawn so far (ChaCha's word position): a stream can be re-created and
    /// advanced to the same point with [`Stream::seek`].
    pub fn word_pos(&self) -> u128 {
        self.rng.get_word_pos()
    }

    /// Jump to a word position (O(1): ChaCha is counter-based).
    pub fn seek(&mut self, word_pos: u128) {
        self.rng.set_word_pos(word_pos);
    }
}

impl TryRng for Stream {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        self.rng.try_next_u32()
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        self.rng.try_next_u64()
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        self.rng.try_fill_bytes(dst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn words(s: &mut Stream, n: usize) -> Vec<u64> {
        (0..n).map(|_| s.next_u64()).collect()
    }

    #[test]
    fn fnv1a_reference_values() {
        // FNV-1a 64 test vectors (Fowler, Noll, Vo; draft-eastlake-fnv): "" and "a".
        assert_eq!(Purpose::named("").0, 0xcbf2_9ce4_8422_2325);
        assert_eq!(Purpose::named("a").0, 0xaf63_dc4c_8601_ec8c);
        assert_eq!(Purpose::named("foobar").0, 0x8594_4171_f739_67e8);
    }

    #[test]
    fn same_inputs_same_stream_and_any_change_gives_another() {
        let base = words(&mut Stream::new(7, 41, Purpose::RUN), 8);
        assert_eq!(base, words(&mut Stream::new(7, 41, Purpose::RUN), 8));
        for other in [
            Stream::new(8, 41, Purpose::RUN),
            Stream::new(7, 42, Purpose::RUN),
            Stream::new(7, 41, Purpose::named("r0")),
        ] {
            let w = words(&mut other.clone(), 8);
            assert!(w.iter().zip(&base).all(|(a, b)| a != b), "{other:?}");
        }
    }

    #[test]
    fn sibling_and_seek_reproduce() {
        let mut s = Stream::new(3, 9, Purpose::RUN);
        let first = words(&mut s, 5);
        let mut again = s.sibling(Purpose::RUN);
        assert_eq!(words(&mut again, 5), first);
        let pos = s.word_pos();
        let next = words(&mut s, 3);
        let mut jumped = Stream::new(3, 9, Purpose::RUN);
        jumped.seek(pos);
        assert_eq!(words(&mut jumped, 3), next);
    }

    #[test]
    fn matches_an_independent_chacha12() {
        // RustCrypto's chacha20 crate (rand's ChaCha12Rng since 0.10) is a separate
        // implementation of the same cipher: same key, nonce and counter, same words.
        use rand::rngs::ChaCha12Rng as Reference;
        use rand::SeedableRng as _;
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&7u64.to_le_bytes());
        key[8..16].copy_from_slice(&Purpose::RUN.0.to_le_bytes());
        key[16..].copy_from_slice(DOMAIN);
        let mut reference = Reference::from_seed(key);
        reference.set_stream(41);
        let expected: Vec<u64> = (0..100).map(|_| reference.next_u64()).collect();
        assert_eq!(words(&mut Stream::new(7, 41, Purpose::RUN), 100), expected);
    }
}
