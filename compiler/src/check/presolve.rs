//! The last step of `check`: per mission, everything `solve` decides before it calls the
//! solver, so that `descent check` and the editor report what `descent solve` would reject.
//!
//! - the method (`convexify lossless`, `successive`, or what `auto` picks, and why:
//!   [`crate::successive::choose_method`]);
//! - under lossless, the recognition of the point mass and of every constraint and objective in
//!   the lossless variables ([`crate::lossless::recognize`]: E0401–E0403, E0504–E0506);
//! - under successive, the horizon, the dynamics tape, the grid size and the formulation of
//!   every constraint and objective ([`crate::successive::formulate`]: E0401, E0402, E0404,
//!   E0311; a `time = search(…)` at the top of its bracket, the most nodes it can visit);
//! - the `solver { … }` entries as the solver takes them (E0211).
//!
//! No cone program is built: what is left to `solve` is what depends on a solve (E06xx, W06xx)
//! and the lossless lowering's checks of input values (E0505 "cannot lower": parameter ranges,
//! a curvature that changes with the inputs), which need the program's structure.
//!
//! The analysis runs on the mission's default inputs. `descent solve` does not run it: it
//! calls [`super::check`] and then `solve`, whose own recognition is this analysis (run once).

use dsl::{Diagnostic, Span};

use super::CheckResult;
use crate::analysis::{Curvature, Curvatures};
use crate::ir::{self, Tensor};
use crate::lossless::{ItemKind, LosslessProblem};
use crate::successive::method::{choose, MethodChoice};

/// What `solve` would decide about one mission before calling the solver.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub choice: MethodChoice,
    /// The errors `solve` would stop with before solving (none when it would solve).
    pub diagnostics: Vec<Diagnostic>,
    /// What each user constraint becomes, in `Mission::constraints` order; empty when the
    /// recognition or formulation failed (the diagnostics say why).
    pub constraints: Vec<ConstraintPlan>,
}

/// One user constraint as the convexification takes it (for editors: hover on a constraint).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintPlan {
    /// The constraint as written (for a `def` call: the call site).
    pub span: Span,
    /// Its curvature in the physical variables: `Ok(Affine)` or `Ok(Convex)` for a convex
    /// set, `Err(why)` when it is not (then only a change of variables or a linearization
    /// makes it tractable).
    pub curvature: Result<Curvature, String>,
    pub convexified: Convexified,
}

/// How a constraint enters the convex subproblem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convexified {
    /// Lossless: the thrust bounds `ρ1 ≤ ‖T‖ ≤ ρ2`, relaxed with the slack σ ≥ ‖u‖ and
    /// `ρ1 e^{−z} ≤ σ ≤ ρ2 e^{−z}` (Açıkmeşe & Ploen 2007, Eqs. 17–20, 34).
    LosslessBound,
    /// Lossless: affine in position and velocity, kept as linear rows.
    LosslessAffine,
    /// Lossless: second-order cones in position and velocity.
    LosslessCone,
    /// Lossless: homogeneous in the thrust, divided by the mass (`T ↦ u`, `‖T‖ ↦ σ`;
    /// Açıkmeşe, Carson & Blackmore 2013, Eq. 19).
    LosslessThrustHomogeneous,
    /// Lossless: a bound on the mass, written on `z = ln m`.
    LosslessMassBound,
    /// Successive: affine terms and positively weighted norms, kept exactly as a cone.
    SuccessiveCone,
    /// Successive: linearized about each iterate, with a virtual-control buffer.
    SuccessiveLinearized,
}

impl Convexified {
    /// The plan in words, for hovers and reports.
    pub fn words(self) -> &'static str {
        match self {
            Convexified::LosslessBound => {
                "lossless bound: the thrust bounds are relaxed with the slack σ ≥ ‖T/m‖ and kept as ρ1·e^(−z) ≤ σ ≤ ρ2·e^(−z), z = ln m (Açıkmeşe & Ploen 2007, Eqs. 17–20); the relaxation is tight at the optimum"
            }
            Convexified::LosslessAffine => "kept as linear rows (affine in position and velocity)",
            Convexified::LosslessCone => "kept as a cone (second-order cones in position and velocity)",
            Convexified::LosslessThrustHomogeneous => {
                "kept as a cone after dividing by the mass: T ↦ u = T/m, ‖T‖ ↦ σ (Açıkmeşe, Carson & Blackmore 2013, Eq. 19)"
            }
            Convexified::LosslessMassBound => "kept as a bound on z = ln m",
            Convexified::SuccessiveCone => "kept as a cone (exact at every iterate)",
            Convexified::SuccessiveLinearized => {
                "linearized about each iterate, with a virtual-control buffer"
            }
        }
    }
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
    let mut constraints = Vec::new();
    match choice.method {
        runtime::Method::Lossless => {
            match recognized.unwrap_or_else(|| crate::lossless::lossless(mission)) {
                Ok(problem) => constraints = lossless_plans(&problem, inputs),
                Err(d) => diagnostics.extend(d),
            }
        }
        runtime::Method::Successive => match crate::successive::formulate(mission, inputs, None) {
            Ok(f) => constraints = successive_plans(mission, &f.form, inputs),
            Err(d) => diagnostics.extend(d),
        },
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
        constraints,
    }
}

/// The curvature verdicts of a mission's constraints, in order.
fn curvatures(mission: &ir::Mission, inputs: &[Tensor]) -> Vec<Result<Curvature, String>> {
    let mut curv = Curvatures::new(&mission.exprs, inputs);
    mission
        .constraints
        .iter()
        .map(|c| curv.constraint(&c.expr).map_err(|o| o.what))
        .collect()
}

/// What the lossless recognition made of each constraint: the thrust bounds, or the kind of
/// its pieces (the first piece's, the pieces of `… in lo .. hi` being of one kind).
fn lossless_plans(problem: &LosslessProblem, inputs: &[Tensor]) -> Vec<ConstraintPlan> {
    let mission = &problem.mission;
    curvatures(mission, inputs)
        .into_iter()
        .zip(&mission.constraints)
        .enumerate()
        .filter_map(|(i, (curvature, c))| {
            let convexified = if i == problem.thrust_constraint {
                Convexified::LosslessBound
            } else {
                match problem.items.iter().find(|it| it.constraint == i)?.kind {
                    ItemKind::Affine => Convexified::LosslessAffine,
                    ItemKind::Conic => Convexified::LosslessCone,
                    ItemKind::ThrustHomogeneous => Convexified::LosslessThrustHomogeneous,
                    ItemKind::MassBound => Convexified::LosslessMassBound,
                }
            };
            Some(ConstraintPlan {
                span: c.span,
                curvature,
                convexified,
            })
        })
        .collect()
}

/// What the successive formulation made of each constraint: exact when every row of it is.
fn successive_plans(
    mission: &ir::Mission,
    form: &crate::successive::formulate::Formulation,
    inputs: &[Tensor],
) -> Vec<ConstraintPlan> {
    curvatures(mission, inputs)
        .into_iter()
        .zip(&mission.constraints)
        .enumerate()
        .filter_map(|(i, (curvature, c))| {
            let mut rows = form.rows.iter().filter(|r| r.constraint == i).peekable();
            rows.peek()?;
            let convexified = if rows.all(|r| r.exact) {
                Convexified::SuccessiveCone
            } else {
                Convexified::SuccessiveLinearized
            };
            Some(ConstraintPlan {
                span: c.span,
                curvature,
                convexified,
            })
        })
        .collect()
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
