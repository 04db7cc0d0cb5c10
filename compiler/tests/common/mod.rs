//! Loading the shipped missions for the integration tests (`mod common;` in each test file).

use std::path::{Path, PathBuf};

use compiler::ir::{Mission, Tensor};
use compiler::DiskLoader;

pub fn missions_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions")
}

/// Mission `name` of `missions/file`, checked; panics with the diagnostics if it does not check.
#[allow(dead_code)] // not every test file loads a shipped mission
pub fn load(file: &str, name: &str) -> Mission {
    let r = compiler::check::check(&missions_dir().join(file), &DiskLoader);
    let program = r
        .program
        .unwrap_or_else(|| panic!("{file} checks: {:#?}", r.diagnostics));
    program
        .missions
        .into_iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("mission {name} in {file}"))
}

/// The default value of every input of `m`.
pub fn inputs(m: &Mission) -> Vec<Tensor> {
    m.inputs.iter().map(|i| i.value.clone()).collect()
}

/// Mission `name` of a mission text that sits (in memory) in `missions/` as `file`, so that its
/// `import "lib/mars.descent"` resolves; panics with the diagnostics if it does not check.
#[allow(dead_code)] // not every test file has inline missions
pub fn load_inline(file: &str, text: &str, name: &str) -> Mission {
    let dir = missions_dir().canonicalize().expect("missions/");
    let path = dir.join(file);
    let lib = dir.join("lib/mars.descent");
    let mars = std::fs::read_to_string(&lib).expect("missions/lib/mars.descent");
    let loader = compiler::source::MemoryLoader::default()
        .with(path.clone(), text)
        .with(lib, mars);
    let r = compiler::check::check(&path, &loader);
    r.program
        .unwrap_or_else(|| panic!("{file} checks: {:#?}", r.diagnostics))
        .missions
        .into_iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("mission {name} in {file}"))
}

/// The cross-check setup: `m` solved lossless (its tf and `fuel` output), and `m` set to
/// successive convexification at that fixed tf.
#[allow(dead_code)] // not every test file cross-checks the two methods
pub fn lossless_reference(m: &Mission) -> (f64, f64, Mission) {
    let lossless = solve_lossless(m, &inputs(m), &compiler::lossless::SolveOptions::default())
        .unwrap_or_else(|f| panic!("lossless: {:#?}", f.diagnostics()));
    let fuel = lossless
        .outputs
        .iter()
        .find(|o| o.0 == "fuel")
        .map(|o| o.1)
        .expect("a fuel output");
    let mut successive = m.clone();
    successive.horizon.time = compiler::ir::TimeOfFlight::Fixed(lossless.tf);
    successive.convexify = compiler::ir::Convexify::Successive(Default::default());
    (lossless.tf, fuel, successive)
}

/// Statuses mean what they say (DESIGN.md; issue 8): a lossless solution reported `optimal`
/// must be a trajectory of the mission at the nodes. Checked here from the returned trajectory,
/// apart from the library's own checks, where a loose relaxation shows: the physical thrust
/// ‖T_k‖ = ‖u_k‖·m_k within [ρ1, ρ2] to `CONSTRAINT_TOLERANCE` of ρ2 at every node, and
/// ‖u_k‖ = σ_k to `TIGHTNESS_TOLERANCE` (so that the mass rows, written in σ, are the mass flow
/// of ‖T‖); then the library's evaluation of every user constraint at the nodes and its RK4
/// propagation, within their stated tolerances. A solution that is not `optimal` must say why
/// (E0606). Returns whether the solution is `optimal`.
#[allow(dead_code)] // not every test file solves lossless
pub fn assert_honest_lossless(s: &compiler::Solution) -> bool {
    use compiler::lossless::{CONSTRAINT_TOLERANCE, DYNAMICS_TOLERANCE, TIGHTNESS_TOLERANCE};
    let report = s.report();
    if report.status != runtime::ReportStatus::Optimal {
        assert!(
            !s.is_optimal(),
            "{}: report {:?} but is_optimal",
            s.mission,
            report.status
        );
        if report.status == runtime::ReportStatus::Inaccurate
            && !s.lossless().unwrap().solver_status.is_inaccurate()
        {
            assert!(
                s.diagnostics.iter().any(|d| d.code == "E0606"),
                "{}: inaccurate without E0606",
                s.mission
            );
        }
        return false;
    }
    let p = s.lossless().unwrap().params;
    let slack = CONSTRAINT_TOLERANCE * p.rho2;
    for k in 0..s.nodes {
        let t = s.lossless().unwrap().data.thrust[k];
        let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
        assert!(
            n >= p.rho1 - slack && n <= p.rho2 + slack,
            "{}: optimal, but ‖T‖ = {n} N at node {k} is outside [{}, {}] N",
            s.mission,
            p.rho1,
            p.rho2
        );
        let u = s.lossless().unwrap().data.u[k];
        let nu = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        assert!(
            nu >= s.lossless().unwrap().data.sigma[k] * (1.0 - TIGHTNESS_TOLERANCE),
            "{}: optimal, but ‖u‖ = {nu} < σ = {} at node {k}: the mass does not follow ‖T‖",
            s.mission,
            s.lossless().unwrap().data.sigma[k]
        );
    }
    assert!(
        s.checks.max_violation_relative <= CONSTRAINT_TOLERANCE,
        "{}: optimal, but constraint {:?} is violated by {:.2e} of its magnitude",
        s.mission,
        s.checks.worst_constraint,
        s.checks.max_violation_relative
    );
    assert!(
        s.checks.dynamics_relative <= DYNAMICS_TOLERANCE,
        "{}: optimal, but the dynamics residual is {:.2e}",
        s.mission,
        s.checks.dynamics_relative
    );
    assert!(
        s.diagnostics.is_empty(),
        "{}: {:?}",
        s.mission,
        s.diagnostics
    );
    true
}

/// The same rule for successive convexification: a solution reported `optimal` violates no
/// constraint at the nodes by more than `tol` of the constraint's magnitude over the nodes (the
/// tolerance the calling test states). Returns whether it is `optimal`.
#[allow(dead_code)] // not every test file solves by successive convexification
pub fn assert_honest_successive(s: &compiler::Solution, tol: f64) -> bool {
    if s.report().status != runtime::ReportStatus::Optimal {
        return false;
    }
    assert!(
        s.checks.max_violation_relative <= tol,
        "{}: optimal, but constraint {:?} is violated at a node by {:.3e} ({:.3e} of its magnitude; tolerance {tol:.0e})",
        s.mission,
        s.checks.worst_constraint,
        s.checks.max_violation,
        s.checks.max_violation_relative
    );
    true
}

/// `compiler::lossless::solve` with [`assert_honest_lossless`] on every solution: what every
/// lossless solve of the tests goes through.
#[allow(dead_code)] // not every test file solves lossless
pub fn solve_lossless(
    m: &Mission,
    x: &[Tensor],
    o: &compiler::lossless::SolveOptions,
) -> Result<compiler::Solution, compiler::lossless::Failure> {
    let r = compiler::lossless::solve(m, x, o);
    if let Ok(s) = &r {
        assert_honest_lossless(s);
    }
    r
}

/// A constraint violated at a node by more than this fraction of its magnitude over the nodes
/// must not come with `optimal` from successive convexification (the lossless path's
/// `CONSTRAINT_TOLERANCE`).
#[allow(dead_code)]
pub const SUCCESSIVE_NODE_TOLERANCE: f64 = compiler::lossless::CONSTRAINT_TOLERANCE;

/// `compiler::successive::solve` with [`assert_honest_successive`] at
/// [`SUCCESSIVE_NODE_TOLERANCE`]: what every successive solve of the tests goes through.
#[allow(dead_code)] // not every test file solves by successive convexification
pub fn solve_successive(
    m: &Mission,
    x: &[Tensor],
    o: &compiler::successive::Options,
) -> Result<compiler::Solution, Vec<dsl::Diagnostic>> {
    let r = compiler::successive::solve(m, x, o);
    if let Ok(s) = &r {
        assert_honest_successive(s, SUCCESSIVE_NODE_TOLERANCE);
    }
    r
}
