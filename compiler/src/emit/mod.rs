//! `descent emit`: a mission turned into the code of a standalone solver crate.
//!
//! [`emit`] is the pure part (no I/O): it decides whether the mission can be emitted and gives
//! the crate's files as data; the CLI (`cli/emit.rs`) checks the output directory and writes
//! them. `expr.rs` writes IR expressions as straight-line Rust: the values an emitted crate
//! computes where the compiler evaluates the IR.
//!
//! A lossless mission becomes a crate whose solve is runtime's lossless driver over a generated
//! `impl LosslessMission` (`lossless.rs`, with `support.rs`'s probing; `krate.rs` writes the
//! files): the in-process solve and the crate share everything but where the mission's numbers
//! come from. A successive mission becomes a crate whose solve is runtime's SCvx drive over
//! generated code only (`successive_krate.rs` writes the files): `tape_code.rs` writes the
//! model's dynamics tape and the SCvx piece tape as straight-line Rust with sparse Jacobians
//! (a `runtime::dynamics::Dynamics`), `formulation_code.rs`, `reference_code.rs` and
//! `successive_code.rs` its formulation as constants, its initial reference as functions of the
//! inputs and the subproblem and drive over them, and `checks.rs` the post-solve checks' seam
//! both methods' crates share. A lossless mission with a construct its generator does not
//! write (`integral`, `rate`), a successive one with `time = search` or whose formulation reads
//! an input's value, gets E0701 and nothing is written.
//! ARCHITECTURE.md ("Emitted solvers") and docs/emit.md give the split and what a crate holds.

mod c_api;
mod checks;
pub mod expr;
pub mod formulation_code;
mod krate;
pub mod lossless;
pub mod reference_code;
pub mod successive_code;
mod successive_krate;
mod support;
pub mod tape_code;

use std::path::PathBuf;

use dsl::{Diagnostic, Span};
use runtime::lossless::step::Scheme;
use runtime::Method;

pub use krate::CLARABEL_VERSION;

use crate::ir::Mission;
use crate::lossless::recognize::lossless;
use crate::successive::method::choose_method;
use crate::SourceMap;

/// The name of the file that marks a directory as a previous emit (see [`marker`]).
pub const MARKER: &str = ".descent-emit";

/// How an emitted crate depends on `descent-runtime`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RuntimeDep {
    /// The runtime crate of a checkout of this workspace (its directory).
    Path(PathBuf),
    /// The published crate of this version.
    Version(String),
}

impl RuntimeDep {
    /// `DESCENT_RUNTIME_DIR` when set (a runtime checkout of one's own), else by path when
    /// this compiler runs from a checkout of its workspace (the runtime's sources are where
    /// they were built from), else by this compiler's version.
    pub fn here() -> RuntimeDep {
        if let Some(dir) = std::env::var_os("DESCENT_RUNTIME_DIR") {
            return RuntimeDep::Path(PathBuf::from(dir));
        }
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../runtime");
        match dir.join("Cargo.toml").canonicalize() {
            Ok(toml) => RuntimeDep::Path(toml.parent().map_or(dir, PathBuf::from)),
            Err(_) => RuntimeDep::Version(env!("CARGO_PKG_VERSION").to_string()),
        }
    }
}

/// Options of one emit that are not in the mission.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EmitOptions {
    /// The crate's name (default: the mission's name in snake case, `-solver` appended).
    pub crate_name: Option<String>,
    pub runtime: RuntimeDep,
    /// Add `benches/resolve.rs` (criterion, a dev-dependency): the re-solve against a bare
    /// Clarabel solve, and a successive crate's SCvx iteration against its subproblem's bare
    /// solve (`descent emit --bench`; off by default).
    pub bench: bool,
    /// Add the C ABI: `src/c_api.rs`, `include/<crate>.h`, `c/example.c`, a static and a
    /// shared library (`descent emit --c-api`; off by default).
    pub c_api: bool,
}

impl Default for EmitOptions {
    fn default() -> EmitOptions {
        EmitOptions {
            crate_name: None,
            runtime: RuntimeDep::here(),
            bench: false,
            c_api: false,
        }
    }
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

/// The file name (no directories) of the file a span is in.
fn file_name(sources: &SourceMap, span: Span) -> String {
    sources.files.get(span.file.0 as usize).map_or_else(
        || "<unknown>".to_string(),
        |f| {
            std::path::Path::new(&f.name)
                .file_name()
                .map_or_else(|| f.name.clone(), |n| n.to_string_lossy().into_owned())
        },
    )
}

/// `quickstart.descent:22 glide_slope(r, 4 deg)`: where a span starts and its first line.
fn span_text(sources: &SourceMap, span: Span) -> String {
    let name = file_name(sources, span);
    let Some(f) = sources.files.get(span.file.0 as usize) else {
        return name;
    };
    let start = (span.start as usize).min(f.text.len());
    let end = (span.end as usize).clamp(start, f.text.len());
    let line = f.text.get(..start).map_or(0, |b| b.matches('\n').count()) + 1;
    let text: String = f
        .text
        .get(start..end)
        .unwrap_or("")
        .lines()
        .next()
        .unwrap_or("")
        .chars()
        .filter(|c| !c.is_control())
        .take(80)
        .collect();
    format!("{name}:{line} {}", text.trim())
}

fn e0701(mission: &Mission, span: Span, label: &str, note: String) -> Diagnostic {
    Diagnostic::error(
        "E0701",
        format!(
            "mission `{}` cannot be emitted as a solver crate",
            mission.name
        ),
        span,
    )
    .with_label(label)
    .with_note(note)
    .with_help(
        "solve it in process with `descent solve`, or through the library (`compiler::solve`)",
    )
}

/// `descent solve` at the file's inputs: what the emitted crate's tests expect.
fn record(mission: &Mission) -> krate::Recorded {
    let inputs = crate::lossless::recognize::default_inputs(mission);
    match crate::solve_ir(mission, &inputs, &crate::Options::default()) {
        Ok(s) => krate::Recorded::Solved {
            status: s.status,
            tf: s.tf,
            nodes: s.nodes,
            violated: s.checks.violated.iter().map(|v| v.constraint).collect(),
            loose_nodes: match &s.details {
                crate::solution::Details::Lossless(d) => d.loose_nodes.clone(),
                crate::solution::Details::Successive(_) => Vec::new(),
            },
            objective: s.objective,
        },
        Err(crate::SolveError::Infeasible { .. }) => krate::Recorded::Infeasible,
        Err(crate::SolveError::Input(_)) => krate::Recorded::Input,
        Err(_) => krate::Recorded::NoSolution,
    }
}

fn scheme_code(s: Scheme) -> String {
    match s {
        Scheme::Trapezoid => "Scheme::Trapezoid".into(),
        Scheme::TrapezoidSign(c) => format!("Scheme::TrapezoidSign({})", expr::literal(c)),
        Scheme::Foh => "Scheme::Foh".into(),
        Scheme::Zoh => "Scheme::Zoh".into(),
    }
}

/// Where the successive formulation of `mission` reads an input's value: `(span, what)` of
/// the first constraint, objective or other part whose formulation changes when no input can
/// be read (`compiler::successive::formulate` reads input values only through its `inputs`
/// slice, so with an empty one every read fails and takes its fallback: a coefficient that
/// does not fold leaves a constraint unsplit, an objective weight that does not fold is
/// E0402). `None`: the formulation is the same without the inputs, so every number of it holds
/// at any inputs — except where a read value led formulate to its fallback anyway (a division
/// by an input that is 0 at the file's value), which leaves the mission unsplit at that value.
fn successive_fold(mission: &Mission) -> Option<(Span, String)> {
    let inputs: Vec<_> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let with = crate::successive::formulate(mission, &inputs, None).ok()?;
    let without = match crate::successive::formulate(mission, &[], None) {
        Ok(f) => f,
        Err(d) => {
            let span = d.first().map_or(mission.span, |d| d.primary.span);
            return Some((span, "this part of the mission".into()));
        }
    };
    let (a, b) = (&with.form, &without.form);
    let rows = a.rows.len().max(b.rows.len());
    if let Some(i) = (0..rows).find(|&i| a.rows.get(i) != b.rows.get(i)) {
        let c = a.rows.get(i).or(b.rows.get(i)).map(|r| r.constraint);
        let span = c
            .and_then(|c| mission.constraints.get(c))
            .map_or(mission.span, |c| c.span);
        return Some((span, "this constraint's coefficients".into()));
    }
    if let Some(j) =
        (0..a.stages.len().max(b.stages.len())).find(|&j| a.stages.get(j) != b.stages.get(j))
    {
        let span = mission.objectives.get(j).map_or(mission.span, |o| o.span);
        return Some((span, "this objective's weights".into()));
    }
    let same = a.tf == b.tf
        && a.tf_bounds == b.tf_bounds
        && a.free_time == b.free_time
        && a.nodes == b.nodes
        && a.dynamics_affine == b.dynamics_affine
        && a.tape.dynamics().tape() == b.tape.dynamics().tape();
    (!same).then(|| (mission.span, "the mission's formulation".into()))
}

/// The crate for `mission` (of a checked program whose sources are `sources`), or why it
/// cannot be emitted: E0701 on the mission's name or on the construct the generator does
/// not write.
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
pub fn emit(
    mission: &Mission,
    sources: &SourceMap,
    options: &EmitOptions,
) -> Result<Crate, Diagnostic> {
    let choice = choose_method(mission);
    if choice.method == Method::Successive {
        if let Some((span, what)) = successive_fold(mission) {
            return Err(e0701(
                mission,
                span,
                "reads an input's value when the mission is formulated",
                format!(
                    "successive convexification folds the value of an input into {what} at \
                     compile time; an emitted crate takes its inputs at run time"
                ),
            ));
        }
        let name = options
            .crate_name
            .clone()
            .unwrap_or_else(|| default_crate_name(&mission.name));
        let file = file_name(sources, mission.span);
        let mut files = successive_krate::emit(
            mission,
            &name,
            &file,
            &options.runtime,
            &|s| span_text(sources, s),
            options.bench,
        )?;
        if options.c_api {
            c_api::add(&mut files, mission, &name, &file, false);
        }
        return Ok(Crate { name, files });
    }
    let lp = match lossless(mission) {
        Ok(lp) => lp,
        Err(mut d) if !d.is_empty() => return Err(d.remove(0)),
        Err(_) => {
            return Err(e0701(
                mission,
                mission.span,
                "not recognized as lossless",
                "the lossless recognition failed".into(),
            ))
        }
    };
    let template = crate::lossless::lower::template(&lp);
    let generated =
        lossless::generate(&lp, &template, &|s| span_text(sources, s)).map_err(|u| {
            e0701(
                mission,
                u.span,
                "not generated",
                format!(
                    "{}: an emitted crate computes the mission's expressions as straight-line \
                     Rust, with no interpreter to fall back on",
                    u.what
                ),
            )
        })?;
    // Settings as the solve applies them: a bad one is the check's error already.
    let mut probe = runtime::Settings::default();
    for (k, v) in &mission.solver.entries {
        if let Err(e) = probe.apply(k, *v) {
            return Err(Diagnostic::error("E0211", e.to_string(), mission.span));
        }
    }
    let checks = checks::generate(mission, &|s| span_text(sources, s)).map_err(|u| {
        e0701(
            mission,
            u.span,
            "not generated",
            format!(
                "{}: an emitted crate checks its solution with the mission's expressions as \
                 straight-line Rust, with no interpreter to fall back on",
                u.what
            ),
        )
    })?;
    let scheme = crate::discretize::scheme(mission.horizon.method);
    let name = options
        .crate_name
        .clone()
        .unwrap_or_else(|| default_crate_name(&mission.name));
    let file = file_name(sources, mission.span);
    let parts = krate::Parts {
        mission,
        crate_name: &name,
        file_name: &file,
        runtime: &options.runtime,
        generated: &generated,
        checks: &checks,
        span_text: &|s| span_text(sources, s),
        scheme: scheme_code(scheme),
        settings: &mission.solver.entries,
        max_entries: generated.max_entries,
        bench: options.bench,
    };
    let recorded = record(mission);
    let mut files = vec![
        File {
            path: "Cargo.toml".into(),
            text: krate::cargo_toml(&parts),
        },
        File {
            path: "src/lib.rs".into(),
            text: krate::lib_rs(&parts),
        },
        File {
            path: "README.md".into(),
            text: krate::readme(&parts),
        },
        File {
            path: "tests/solve.rs".into(),
            text: krate::tests_rs(&parts, &recorded),
        },
        File {
            path: "tests/alloc.rs".into(),
            text: krate::alloc_rs(&parts),
        },
        File {
            path: "examples/solve_lines.rs".into(),
            text: krate::solve_lines_rs(&parts),
        },
    ];
    if options.bench {
        files.push(File {
            path: "benches/resolve.rs".into(),
            text: krate::bench_rs(&parts),
        });
    }
    if options.c_api {
        c_api::add(&mut files, mission, &name, &file, true);
    }
    Ok(Crate { name, files })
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
