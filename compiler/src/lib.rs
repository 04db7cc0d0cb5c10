//! The descent compiler: checking (names, types, units), the prelude, convexification,
//! discretization and lowering to `runtime::ConeProgram`, and the `descent` CLI.
//!
//! The facade (DESIGN.md "Library API"): check a program, pick a mission, solve it by the
//! method it asks for, read one [`Solution`] whatever the method:
//!
//! ```
//! let program = compiler::check_file("../missions/quickstart.descent")?;
//! let mission = program.mission("Fig7")?;
//! let options = compiler::Options::default();
//! let solution = compiler::solve(&mission, &mission.default_inputs(), &options)?;
//! assert!(solution.is_optimal());
//! let fuel = solution.output("fuel").expect("quickstart declares `fuel`");
//! assert!((fuel - 399.5).abs() < 2.0, "Açıkmeşe & Ploen 2007 Fig. 7: 399.5 kg, got {fuel}");
//! let _csv = solution.trajectory(); // t, r.x … T.z, throttle
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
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

pub use source::{
    DiskLoader, FileLoader, LoadError, MemoryLoader, SourceFile, SourceMap, MAX_SOURCE_BYTES,
};
pub mod analysis;
pub mod closed_loop;
pub mod codes;
pub mod discretize;
pub mod emit;
pub mod lossless;
pub mod render;
pub mod sensitivity;
pub mod solution;
pub mod successive;
pub mod tape_build;

mod facade;

pub use facade::{
    check_file, check_source, solve, solve_ir, Diagnostics, Inputs, Mission, Options, Program,
    SolveError,
};
pub use solution::Solution;
