//! The descent compiler: checking (names, types, units), the prelude, convexification,
//! discretization and lowering to `runtime::ConeProgram`, and the `descent` CLI.
//!
//! Architecture invariant: the compiler does no I/O. Files come in through a [`FileLoader`]
//! the caller provides; diagnostics go out as data.

// Library code reports bad input as diagnostics and errors, never by panicking (STYLE.md);
// tests may unwrap. CI (`.ci/run`) runs clippy with `-D warnings`.
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod check;
pub mod ir;
pub mod prelude;
pub mod source;
pub mod units;

pub use source::{
    DiskLoader, FileLoader, LoadError, MemoryLoader, SourceFile, SourceMap, MAX_SOURCE_BYTES,
};
pub mod codes;
pub mod convexify;
pub mod discretize;
pub mod eval;
pub mod lower;
pub mod render;
pub mod solve;
pub mod successive;
pub mod tape_build;
