//! `descent emit`: a mission turned into the code of a standalone solver crate.
//!
//! [`emit`] is the pure part (no I/O): it decides whether the mission can be emitted and gives
//! the crate's files as data; the CLI (`cli/emit.rs`) checks the output directory and writes
//! them. `expr.rs` writes IR expressions as straight-line Rust: the values an emitted crate
//! computes where the compiler evaluates the IR.
//!
//! This build emits no crate yet: the lossless fill and drive that an emitted crate and the
//! in-process solve must share (so that both give the same answer at any inputs) are not in
//! `runtime`, so every mission gets E0701 with the reason, and nothing is written. `tape_code.rs`
//! writes a model's dynamics tape (and the SCvx piece tape) as straight-line Rust with sparse
//! Jacobians, as a `runtime::dynamics::Dynamics` for an emitted successive solver.
//! ARCHITECTURE.md ("Emitted solvers") gives the split the emitter is built towards.

pub mod expr;
pub mod tape_code;

use std::path::PathBuf;

use dsl::Diagnostic;
use runtime::Method;

use crate::ir::Mission;
use crate::successive::method::choose_method;

/// The name of the file that marks a directory as a previous emit (see [`marker`]).
pub const MARKER: &str = ".descent-emit";

/// Options of one emit that are not in the mission.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EmitOptions {
    /// The crate's name (default: the mission's name in snake case, `-solver` appended).
    pub crate_name: Option<String>,
}

/// One file of an emitted crate, relative to its root.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct File {
    pub path: PathBuf,
    pub text: String,
}

/// What an emit writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Crate {
    pub name: String,
    pub files: Vec<File>,
}

/// The marker's text: which mission of which file the directory holds. An output directory
/// is overwritten only when its marker says the same (`file` as the user named it: its file
/// name, so that a checkout moved elsewhere still matches).
pub fn marker(file_name: &str, mission: &str) -> String {
    format!("descent emit\nfile: {file_name}\nmission: {mission}\n")
}

/// The default crate name: `Fig7` → `fig7-solver`, `LongCoast` → `long-coast-solver`.
pub fn default_crate_name(mission: &str) -> String {
    let mut out = String::new();
    for (i, ch) in mission.chars().enumerate() {
        if ch.is_ascii_uppercase() {
            if i > 0 && !out.ends_with('-') {
                out.push('-');
            }
            out.push(ch.to_ascii_lowercase());
        } else if ch.is_ascii_alphanumeric() {
            out.push(ch);
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    format!("{}-solver", out.trim_matches('-'))
}

/// The crate for `mission`, or why it cannot be emitted (E0701 on the mission's name).
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
pub fn emit(mission: &Mission, _options: &EmitOptions) -> Result<Crate, Diagnostic> {
    let choice = choose_method(mission);
    let reason = match choice.method {
        Method::Lossless => {
            "its lossless solve (the fill of the cone program from the inputs, the tf search, \
             the inner and outer approximations, the re-centring and the post-solve checks) \
             is not yet shared with `runtime`, where an emitted crate would run it"
        }
        Method::Successive => {
            "successive convexification is not emitted yet (it needs the model's dynamics and \
             Jacobians as straight-line Rust and the SCvx loop in `runtime`)"
        }
    };
    Err(Diagnostic::error(
        "E0701",
        format!(
            "mission `{}` cannot be emitted as a solver crate in this build",
            mission.name
        ),
        mission.span,
    )
    .with_label(match choice.method {
        Method::Lossless => "solved by lossless convexification",
        Method::Successive => "solved by successive convexification",
    })
    .with_note(format!("{reason}; {}", choice.reason))
    .with_help(
        "solve it in process with `descent solve`, or through the library (`compiler::solve`)",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crate_names_are_kebab_case() {
        assert_eq!(default_crate_name("Fig7"), "fig7-solver");
        assert_eq!(default_crate_name("LongCoast"), "long-coast-solver");
        assert_eq!(default_crate_name("long_coast"), "long-coast-solver");
    }
}
