//! The last step of `check`: per mission, everything `solve` decides before it calls the
//! solver, so that `descent check` and the editor report what `descent solve` would reject.
//!
//! - the method (`convexify lossless`, `successive`, or what `auto` picks, and why:
//!   [`crate::successive::choose_method`]);
//! - under lossless, the recognition of the point mass and of every constraint and objective in
//!   the lossless variables ([`crate::convexify::lossless`]: E0401–E0403, E0504–E0506);
//! - under successive, the horizon, the dynamics tape, the grid size and the formulation of
//!   every constraint and objective ([`crate::successive::formulate`]: E0401, E0402, E0404,
//!   E0506, E0311);
//! - the `solver { … }` entries as the solver takes them (E0211).
//!
//! No cone program is built: what is left to `solve` is what depends on a solve (E06xx, W06xx)
//! and the lossless lowering's checks of input values (E0505 "cannot lower": parameter ranges,
//! a curvature that changes with the inputs), which need the program's structure.
//!
//! The analysis runs on the mission's default inputs. `descent solve` does not run it: it
//! calls [`super::check`] and then `solve`, whose own recognition is this analysis (run once).

use dsl::Diagnostic;

use super::CheckResult;
use crate::ir::{self, Tensor};
use crate::successive::method::{choose, MethodChoice};

/// What `solve` would decide about one mission before calling the solver.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub choice: MethodChoice,
    /// The errors `solve` would stop with before solving (none when it would solve).
    pub diagnostics: Vec<Diagnostic>,
}

/// The name of a method in sentences.
pub fn method_words(method: runtime::Method) -> &'static str {
    match method {
        runtime::Method::Lossless => "lossless convexification",
        runtime::Method::Successive => "successive convexification",
    }
}

/// Analyzes `mission` with `inputs` (see the module docs).
pub fn analyze_mission(mission: &ir::Mission, inputs: &[Tensor]) -> Analysis {
    let (choice, recognized) = choose(mission);
    let mut diagnostics = solver_settings(mission);
    match choice.method {
        runtime::Method::Lossless => {
            let recognized = recognized.unwrap_or_else(|| crate::convexify::lossless(mission));
            if let Err(d) = recognized {
                diagnostics.extend(d);
            }
        }
        runtime::Method::Successive => {
            if let Err(d) = crate::successive::formulate(mission, inputs, None) {
                diagnostics.extend(d);
            }
        }
    }
    let how = if choice.explicit {
        "as the file says".to_string()
    } else {
        format!("`convexify auto`: {}", choice.reason)
    };
    let note = format!(
        "mission `{}` is solved by {} ({how})",
        mission.name,
        method_words(choice.method)
    );
    for d in &mut diagnostics {
        d.notes.push(note.clone());
    }
    Analysis {
        choice,
        diagnostics,
    }
}

/// The `solver { … }` entries the solver rejects (E0211): the check knows the names, the
/// solver the ranges.
fn solver_settings(mission: &ir::Mission) -> Vec<Diagnostic> {
    let mut settings = runtime::Settings::default();
    mission
        .solver
        .entries
        .iter()
        .filter_map(|(k, v)| settings.apply(k, *v).err())
        .map(|e| Diagnostic::error("E0211", e.to_string(), mission.span))
        .collect()
}

/// Analyzes every mission of a checked program (on its default inputs) and adds what `solve`
/// would reject to `result`'s diagnostics; the program is dropped when that is an error (as
/// for any error of the check). The analyses are in mission order, empty when the check
/// failed before.
pub fn analyze(result: &mut CheckResult) -> Vec<Analysis> {
    let Some(program) = &result.program else {
        return Vec::new();
    };
    let analyses: Vec<Analysis> = program
        .missions
        .iter()
        .map(|m| {
            let inputs: Vec<Tensor> = m.inputs.iter().map(|i| i.value.clone()).collect();
            analyze_mission(m, &inputs)
        })
        .collect();
    let found: Vec<Diagnostic> = analyses
        .iter()
        .flat_map(|a| a.diagnostics.iter().cloned())
        .collect();
    if found.iter().any(Diagnostic::is_error) {
        result.program = None;
    }
    result.diagnostics.extend(found);
    result
        .diagnostics
        .sort_by_key(|d| (d.primary.span.file, d.primary.span.start, !d.is_error()));
    analyses
}
