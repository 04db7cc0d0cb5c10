//! The library facade (DESIGN.md "Library API"): check a program, pick a mission, solve it
//! with whatever method the mission asks for, read one [`Solution`]. The CLI is a client of
//! this; so are the language server and the tests.

use std::path::Path;

use dsl::Diagnostic;
use runtime::SolveReport;

use crate::check::CheckResult;
use crate::ir::{self, Tensor};
use crate::successive::MethodChoice;
use crate::{DiskLoader, Solution, SourceMap};

/// Diagnostics of a failed check, with the sources to render them against.
#[derive(Debug, Clone)]
pub struct Diagnostics {
    pub sources: SourceMap,
    /// Errors and warnings, errors first within each file, in source order.
    pub diagnostics: Vec<Diagnostic>,
}

impl std::fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&crate::render::human(
            &self.sources,
            &self.diagnostics,
            crate::render::Color::Never,
        ))
    }
}

impl std::error::Error for Diagnostics {}

/// A checked program: its missions, the warnings of the check, the sources read, and the
/// method each mission is solved with.
#[derive(Debug, Clone)]
pub struct Program {
    pub ir: ir::Program,
    pub sources: SourceMap,
    /// The check's warnings (a program has no errors).
    pub warnings: Vec<Diagnostic>,
    /// The method of every mission (in the order of `ir.missions`) and why.
    pub methods: Vec<MethodChoice>,
}

impl TryFrom<CheckResult> for Program {
    type Error = Diagnostics;

    /// The program of a check, after the analysis of its missions ([`crate::check::analyze`]:
    /// what `solve` would reject before solving is an error here too).
    fn try_from(mut r: CheckResult) -> Result<Program, Diagnostics> {
        let analyses = crate::check::analyze(&mut r);
        match r.program {
            Some(ir) if !r.diagnostics.iter().any(Diagnostic::is_error) => Ok(Program {
                ir,
                sources: r.sources,
                warnings: r.diagnostics,
                methods: analyses.into_iter().map(|a| a.choice).collect(),
            }),
            _ => Err(Diagnostics {
                sources: r.sources,
                diagnostics: r.diagnostics,
            }),
        }
    }
}

/// Checks the file at `path` and its imports, read from disk, and analyzes its missions as
/// `solve` would before solving (method choice, convexity, model structure).
pub fn check_file(path: impl AsRef<Path>) -> Result<Program, Diagnostics> {
    Program::try_from(crate::check::check(path.as_ref(), &DiskLoader))
}

/// Checks `text` as the file `name` (imports read from an empty in-memory loader), like
/// [`check_file`].
pub fn check_source(name: &str, text: &str) -> Result<Program, Diagnostics> {
    Program::try_from(crate::check::check_source(name, text))
}

/// One mission of a checked program.
#[derive(Debug, Clone, Copy)]
pub struct Mission<'a> {
    pub ir: &'a ir::Mission,
    /// The method it is solved with, as the check decided.
    pub method: &'a MethodChoice,
}

impl Program {
    /// The mission called `name`; E0218 when there is none.
    pub fn mission(&self, name: &str) -> Result<Mission<'_>, Diagnostics> {
        match self.missions().find(|m| m.ir.name == name) {
            Some(m) => Ok(m),
            None => {
                let names: Vec<&str> = self.ir.missions.iter().map(|m| m.name.as_str()).collect();
                Err(Diagnostics {
                    sources: self.sources.clone(),
                    diagnostics: vec![Diagnostic::error(
                        "E0218",
                        format!("the program has no mission `{name}`"),
                        dsl::Span::new(dsl::FileId(1), 0, 0),
                    )
                    .with_note(format!("missions: {}", names.join(", ")))],
                })
            }
        }
    }

    /// Every mission, in source order.
    pub fn missions(&self) -> impl Iterator<Item = Mission<'_>> {
        self.ir
            .missions
            .iter()
            .zip(&self.methods)
            .map(|(ir, method)| Mission { ir, method })
    }
}

/// The values of a mission's inputs, in declaration order (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs(pub Vec<Tensor>);

impl Mission<'_> {
    pub fn name(&self) -> &str {
        &self.ir.name
    }

    /// The inputs' default values, as written in the file.
    pub fn default_inputs(&self) -> Inputs {
        Inputs(self.ir.inputs.iter().map(|i| i.value.clone()).collect())
    }
}

/// Knobs of a solve beyond the mission file, per method.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Options {
    pub lossless: crate::lossless::SolveOptions,
    pub successive: crate::successive::Options,
}

/// Why a solve produced no solution (a solution that is not optimal is still a
/// [`Solution`], with its status).
#[derive(Debug, Clone)]
pub enum SolveError {
    /// The mission does not fit the method (E04xx, E05xx), a parameter is out of range, or
    /// the problem cannot be set up.
    Input(Vec<Diagnostic>),
    /// Proven infeasible (E0601), on a problem that contains the mission's.
    Infeasible {
        diagnostic: Box<Diagnostic>,
        report: Box<SolveReport>,
    },
    /// No solution and no proof that there is none: the solver failed (E0603), or lossless
    /// convexification found none without proving infeasibility (E0605). The report keeps
    /// what is known.
    Failed {
        diagnostic: Box<Diagnostic>,
        report: Box<SolveReport>,
    },
}

impl SolveError {
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            SolveError::Input(d) => d.clone(),
            SolveError::Infeasible { diagnostic, .. } | SolveError::Failed { diagnostic, .. } => {
                vec![(**diagnostic).clone()]
            }
        }
    }

    /// The `--json` report of a solve that ran (not of an input error).
    pub fn report(&self) -> Option<&SolveReport> {
        match self {
            SolveError::Input(_) => None,
            SolveError::Infeasible { report, .. } | SolveError::Failed { report, .. } => {
                Some(report)
            }
        }
    }
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ds = self.diagnostics();
        match ds.first() {
            Some(d) => write!(f, "{}: {}", d.code, d.message),
            None => f.write_str("the solve failed"),
        }
    }
}

impl std::error::Error for SolveError {}

impl From<crate::lossless::Failure> for SolveError {
    fn from(f: crate::lossless::Failure) -> SolveError {
        use crate::lossless::Failure;
        match f {
            Failure::Input(d) => SolveError::Input(d),
            Failure::Infeasible { diagnostic, report } => {
                SolveError::Infeasible { diagnostic, report }
            }
            Failure::Solver {
                diagnostic, report, ..
            }
            | Failure::Inconclusive {
                diagnostic, report, ..
            } => SolveError::Failed { diagnostic, report },
        }
    }
}

/// Solves `mission` with `inputs` by the method it asks for: `convexify lossless`,
/// `successive`, or `auto` (lossless for a point mass, successive otherwise), and under `auto`
/// a lossless result that is no answer (not optimal, or no solution without a proof of
/// infeasibility) solved again by successive convexification from it (W0603).
pub fn solve(
    mission: &Mission,
    inputs: &Inputs,
    options: &Options,
) -> Result<Solution, SolveError> {
    solve_with(mission.ir, mission.method.method, &inputs.0, options)
}

/// [`solve`] on a mission of the IR (a mission after `--set` overrides, say).
pub fn solve_ir(
    mission: &ir::Mission,
    inputs: &[Tensor],
    options: &Options,
) -> Result<Solution, SolveError> {
    let method = crate::successive::choose_method(mission).method;
    solve_with(mission, method, inputs, options)
}

/// A successive solution proven infeasible (status `infeasible`, its E0601 among the
/// diagnostics) is the [`SolveError::Infeasible`] a lossless one would be.
fn proven_infeasible(s: Solution) -> Result<Solution, SolveError> {
    match s.diagnostics.iter().find(|d| d.code == "E0601") {
        Some(d) if s.status == runtime::ReportStatus::Infeasible => Err(SolveError::Infeasible {
            diagnostic: Box::new(d.clone()),
            report: Box::new(s.report()),
        }),
        _ => Ok(s),
    }
}

/// [`solve_ir`] by `method` (the check's choice, so that `auto` recognizes the point mass once
/// in the check and once in the lossless solve, not twice in the solve).
fn solve_with(
    mission: &ir::Mission,
    method: runtime::Method,
    inputs: &[Tensor],
    options: &Options,
) -> Result<Solution, SolveError> {
    use crate::successive;
    if method == runtime::Method::Successive {
        return successive::solve(mission, inputs, &options.successive)
            .map_err(SolveError::Input)
            .and_then(proven_infeasible);
    }
    let outcome = crate::lossless::solve(mission, inputs, &options.lossless);
    if let Some(fb) = successive::fallback(mission, &outcome) {
        return successive::solve_fallback(&fb, inputs, &options.successive)
            .map_err(SolveError::Input)
            .and_then(proven_infeasible);
    }
    outcome.map_err(SolveError::from)
}
