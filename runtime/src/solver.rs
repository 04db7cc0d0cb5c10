//! The Clarabel glue: build a solver once from a [`ConeProgram`], re-solve after data updates.
//!
//! Architecture invariant: presolve and zero-dropping are always off, so the KKT structure that
//! Clarabel factors is the program's structure and `update` may only change values
//! (Clarabel's `update_P/q/A/b`, which fail with `DataUpdateError` when presolve is active).
//! A change of pattern is a typed error ([`SolverError::PatternChanged`]), never a silent
//! rebuild.
//!
//! Clarabel never prints here unless `verbose` is set, and then on stderr: stdout belongs to
//! the caller (the CLI's `--json` prints one JSON object there).

use crate::cone::{Cone, ConeProgram, CscMatrix};
use clarabel::algebra as ca;
use clarabel::io::ConfigurablePrintTarget;
use clarabel::solver::{self as cs, IPSolver};
use std::fmt;

/// How a solve ended. Every Clarabel status maps to one of these; none panics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Solved to the requested tolerances.
    Optimal,
    /// Primal infeasible: `z` holds a certificate (Farkas ray).
    Infeasible,
    /// Dual infeasible (the program is unbounded): `x` holds a certificate (improving ray).
    DualInfeasible,
    /// Solved to Clarabel's reduced tolerances only.
    AlmostOptimal,
    /// Primal infeasible to reduced tolerances only.
    AlmostInfeasible,
    /// Dual infeasible to reduced tolerances only.
    AlmostDualInfeasible,
    MaxIterations,
    MaxTime,
    NumericalError,
    InsufficientProgress,
}

impl Status {
    fn from_clarabel(s: cs::SolverStatus) -> Status {
        use cs::SolverStatus as S;
        match s {
            S::Solved => Status::Optimal,
            S::PrimalInfeasible => Status::Infeasible,
            S::DualInfeasible => Status::DualInfeasible,
            S::AlmostSolved => Status::AlmostOptimal,
            S::AlmostPrimalInfeasible => Status::AlmostInfeasible,
            S::AlmostDualInfeasible => Status::AlmostDualInfeasible,
            S::MaxIterations => Status::MaxIterations,
            S::MaxTime => Status::MaxTime,
            S::NumericalError => Status::NumericalError,
            S::InsufficientProgress => Status::InsufficientProgress,
            // Neither can happen after `solve()` without callbacks; report them as failures.
            S::Unsolved | S::CallbackTerminated => Status::NumericalError,
        }
    }

    /// Solved, at full or reduced accuracy: `x` is a usable primal point.
    pub fn has_solution(self) -> bool {
        matches!(self, Status::Optimal | Status::AlmostOptimal)
    }

    /// Primal infeasible, at full or reduced accuracy: `z` is a certificate.
    pub fn is_infeasible(self) -> bool {
        matches!(self, Status::Infeasible | Status::AlmostInfeasible)
    }

    /// Dual infeasible (unbounded), at full or reduced accuracy: `x` is a ray.
    pub fn is_unbounded(self) -> bool {
        matches!(self, Status::DualInfeasible | Status::AlmostDualInfeasible)
    }

    /// Reached only Clarabel's reduced tolerances ("almost"): reported as inaccurate.
    pub fn is_inaccurate(self) -> bool {
        matches!(
            self,
            Status::AlmostOptimal | Status::AlmostInfeasible | Status::AlmostDualInfeasible
        )
    }

    /// The status word of the CLI `--json` contract (DESIGN.md): `optimal`, `infeasible`,
    /// `inaccurate`, `max_iterations` or `failed`. A time limit counts as `max_iterations`
    /// (a solver limit was hit); unbounded, numerical error and stalls are `failed`.
    pub fn contract_word(self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::Infeasible => "infeasible",
            Status::AlmostOptimal | Status::AlmostInfeasible | Status::AlmostDualInfeasible => {
                "inaccurate"
            }
            Status::MaxIterations | Status::MaxTime => "max_iterations",
            Status::DualInfeasible | Status::NumericalError | Status::InsufficientProgress => {
                "failed"
            }
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Status::Optimal => "optimal",
            Status::Infeasible => "primal infeasible",
            Status::DualInfeasible => "dual infeasible (unbounded)",
            Status::AlmostOptimal => "almost optimal (reduced accuracy)",
            Status::AlmostInfeasible => "almost primal infeasible (reduced accuracy)",
            Status::AlmostDualInfeasible => "almost dual infeasible (reduced accuracy)",
            Status::MaxIterations => "iteration limit reached",
            Status::MaxTime => "time limit reached",
            Status::NumericalError => "numerical error",
            Status::InsufficientProgress => "insufficient progress",
        };
        f.write_str(s)
    }
}

/// The outcome of one solve. When `status` is infeasible, `z` is Clarabel's certificate of
/// primal infeasibility (in row order of A); when unbounded, `x` is a certificate ray.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub status: Status,
    pub x: Vec<f64>,
    pub s: Vec<f64>,
    pub z: Vec<f64>,
    /// Primal objective ½xᵀPx + qᵀx (NaN when there is no solution).
    pub objective: f64,
    /// Dual objective.
    pub objective_dual: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Seconds spent in Clarabel's `solve`.
    pub solve_time: f64,
    /// Primal and dual residuals as reported by Clarabel.
    pub primal_residual: f64,
    pub dual_residual: f64,
}

/// Errors of building or updating a [`Solver`]. Solve outcomes are never errors: see [`Status`].
#[derive(Debug, Clone, PartialEq)]
pub enum SolverError {
    /// `update` was given a program whose structure differs from the one the solver was built
    /// with; `what` names the first difference (`n`, `m`, `cones`, `P.colptr`, `A.rowval`, …).
    PatternChanged { what: &'static str },
    /// The program is malformed (no variables, dimensions, CSC format, non-finite data
    /// including `b = +∞`, P not upper triangular). The message says what.
    BadProgram(String),
    /// Clarabel refused the settings.
    BadSettings(String),
    /// Any other error Clarabel returned.
    Clarabel(String),
}

impl fmt::Display for SolverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolverError::PatternChanged { what } => write!(
                f,
                "the program's structure changed since the solver was built ({what} differs)"
            ),
            SolverError::BadProgram(m) => write!(f, "malformed cone program: {m}"),
            SolverError::BadSettings(m) => write!(f, "bad solver settings: {m}"),
            SolverError::Clarabel(m) => write!(f, "Clarabel: {m}"),
        }
    }
}

impl std::error::Error for SolverError {}

/// A `solver { … }` key that is not known, or a value it cannot take.
#[derive(Debug, Clone, PartialEq)]
pub enum SettingError {
    Unknown {
        name: String,
    },
    /// `expected` says in words what would be accepted ("a positive integer", "0 or 1", …).
    BadValue {
        name: String,
        value: f64,
        expected: &'static str,
    },
}

/// The kind of value a `solver { … }` key takes ([`Settings::keys`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SettingKind {
    /// A real number (`time_limit` in seconds; ranges per [`Settings::apply`]).
    Real,
    /// A whole number (`max_iter`, `max_threads`, …).
    Integer,
    /// On or off (1 or 0).
    Flag,
    /// One of the named options (written as a name, stored as its index).
    Choice(&'static [&'static str]),
}

/// Clarabel's direct solver of the KKT systems (its `direct_solve_method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DirectSolveMethod {
    /// QDLDL, Clarabel's built-in sparse LDLᵀ.
    #[default]
    Qdldl,
    /// faer's supernodal sparse LDLᵀ (Clarabel's `faer-sparse` feature; runtime's feature of
    /// the same name, on by default).
    Faer,
}

impl DirectSolveMethod {
    /// The names `solver { direct_solve_method = … }` takes, in index order.
    pub const NAMES: &'static [&'static str] = &["qdldl", "faer"];

    /// Clarabel's name of the method.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The method of index `i` in [`DirectSolveMethod::NAMES`].
    pub fn from_index(i: usize) -> Option<DirectSolveMethod> {
        [DirectSolveMethod::Qdldl, DirectSolveMethod::Faer]
            .get(i)
            .copied()
    }
}

/// Clarabel settings that are deliberately not settings here, with the reason: the checker
/// says why when a mission names one.
pub const FIXED_SETTINGS: &[(&str, &str)] = &[
    (
        "presolve_enable",
        "presolve is always off: it would change the program's structure between re-solves",
    ),
    (
        "input_sparse_dropzeros",
        "zeros are never dropped: the sparsity pattern is fixed across re-solves",
    ),
    (
        "direct_kkt_solver",
        "the KKT solver is always Clarabel's built-in direct solver",
    ),
    (
        "chordal_decomposition_enable",
        "chordal decomposition applies to semidefinite cones, which descent never builds",
    ),
    (
        "chordal_decomposition_merge_method",
        "chordal decomposition applies to semidefinite cones, which descent never builds",
    ),
    (
        "chordal_decomposition_compact",
        "chordal decomposition applies to semidefinite cones, which descent never builds",
    ),
    (
        "chordal_decomposition_complete_dual",
        "chordal decomposition applies to semidefinite cones, which descent never builds",
    ),
];

/// Name kept for code written against the first plan.
pub type UnknownSetting = SettingError;

impl fmt::Display for SettingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingError::Unknown { name } => write!(f, "unknown solver setting `{name}`"),
            SettingError::BadValue {
                name,
                value,
                expected,
            } => write!(f, "solver setting `{name}` = {value}: expected {expected}"),
        }
    }
}

impl std::error::Error for SettingError {}

macro_rules! settings {
    (
        real { $($rname:ident : $rdef:expr, $rdoc:literal;)* }
        int { $($iname:ident : $idef:expr, $idoc:literal;)* }
        flag { $($bname:ident : $bdef:expr, $bdoc:literal;)* }
    ) => {
        /// Solver settings: the subset of Clarabel's `DefaultSettings` that the mission file's
        /// `solver { … }` block may set, under the same names and with the same defaults, except
        /// `verbose` (default off). Presolve and zero dropping are not settings: they are always
        /// off so that the structure is fixed across re-solves.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Settings {
            $(#[doc = $rdoc] pub $rname: f64,)*
            $(#[doc = $idoc] pub $iname: u32,)*
            $(#[doc = $bdoc] pub $bname: bool,)*
            /// Clarabel's direct KKT solver (default QDLDL; see docs/performance.md).
            pub direct_solve_method: DirectSolveMethod,
        }

        impl Default for Settings {
            fn default() -> Self {
                Settings {
                    $($rname: $rdef,)*
                    $($iname: $idef,)*
                    $($bname: $bdef,)*
                    direct_solve_method: DirectSolveMethod::default(),
                }
            }
        }

        impl Settings {
            /// Every key [`Settings::apply`] accepts, in declaration order.
            pub fn known_keys() -> &'static [&'static str] {
                &[
                    $(stringify!($rname),)* $(stringify!($iname),)* $(stringify!($bname),)*
                    "direct_solve_method",
                ]
            }

            /// Every key with the kind of value it takes: the one list the checker reads
            /// `solver { … }` against, so that a key `check` accepts is one `apply` accepts.
            pub fn keys() -> &'static [(&'static str, SettingKind)] {
                &[
                    $((stringify!($rname), SettingKind::Real),)*
                    $((stringify!($iname), SettingKind::Integer),)*
                    $((stringify!($bname), SettingKind::Flag),)*
                    ("direct_solve_method", SettingKind::Choice(DirectSolveMethod::NAMES)),
                ]
            }

            /// Set one key from a number: reals as given, integers must be whole and ≥ 0
            /// (`max_threads`) or ≥ 1 (others), flags are 0 (off) or 1 (on).
            pub fn apply(&mut self, name: &str, value: f64) -> Result<(), SettingError> {
                let bad = |expected| SettingError::BadValue {
                    name: name.to_string(),
                    value,
                    expected,
                };
                match name {
                    $(stringify!($rname) => {
                        check_real(stringify!($rname), value).map_err(bad)?;
                        self.$rname = value;
                    })*
                    $(stringify!($iname) => {
                        let min = if stringify!($iname) == "max_threads" { 0.0 } else { 1.0 };
                        if !(value.is_finite() && value.fract() == 0.0 && value >= min
                            && value <= u32::MAX as f64)
                        {
                            return Err(bad(if min == 0.0 {
                                "a whole number >= 0"
                            } else {
                                "a whole number >= 1"
                            }));
                        }
                        self.$iname = value as u32;
                    })*
                    $(stringify!($bname) => {
                        if value == 0.0 {
                            self.$bname = false;
                        } else if value == 1.0 {
                            self.$bname = true;
                        } else {
                            return Err(bad("0 (off) or 1 (on)"));
                        }
                    })*
                    "direct_solve_method" => {
                        let method = (value.is_finite() && value.fract() == 0.0 && value >= 0.0)
                            .then(|| DirectSolveMethod::from_index(value as usize))
                            .flatten();
                        self.direct_solve_method =
                            method.ok_or_else(|| bad("`qdldl` or `faer`"))?;
                    }
                    _ => return Err(SettingError::Unknown { name: name.to_string() }),
                }
                Ok(())
            }

            fn to_clarabel(&self) -> cs::DefaultSettings<f64> {
                cs::DefaultSettings {
                    $($rname: self.$rname,)*
                    $($iname: self.$iname,)*
                    $($bname: self.$bname,)*
                    direct_solve_method: self.direct_solve_method.name().to_string(),
                    presolve_enable: false,
                    input_sparse_dropzeros: false,
                    ..cs::DefaultSettings::default()
                }
            }
        }
    };
}

impl Settings {
    /// The defaults of a successive (SCvx) mission's subproblems: Clarabel's, except at most one
    /// iterative-refinement step per KKT solve (Clarabel: 10). On every successive mission of
    /// the repository (the Szmuk landers, G-COLD, both parafoils) this keeps the status, the
    /// SCvx iteration count and the objective (within 1e-7 relative) and saves about a tenth of
    /// the CPU time: the refinement's residuals (`_csc_symv`) are 14 % of a kinematic parafoil
    /// solve (docs/performance.md). A mission's `solver { … }` block overrides it.
    pub fn successive() -> Settings {
        Settings {
            iterative_refinement_max_iter: 1,
            ..Settings::default()
        }
    }
}

/// Range check for real-valued settings: `time_limit` may be +∞; `max_step_fraction` in (0, 1];
/// everything else finite and > 0 (`static_regularization_proportional` may be 0).
fn check_real(name: &str, v: f64) -> Result<(), &'static str> {
    match name {
        "time_limit" if v > 0.0 && !v.is_nan() => Ok(()),
        "time_limit" => Err("a positive number of seconds"),
        "max_step_fraction" | "linesearch_backtrack_step" if v > 0.0 && v <= 1.0 => Ok(()),
        "max_step_fraction" | "linesearch_backtrack_step" => Err("a number in (0, 1]"),
        "static_regularization_proportional" if v.is_finite() && v >= 0.0 => Ok(()),
        "static_regularization_proportional" => Err("a finite number >= 0"),
        _ if v.is_finite() && v > 0.0 => Ok(()),
        _ => Err("a finite positive number"),
    }
}

settings! {
    real {
        time_limit: f64::INFINITY, "Time limit in seconds (default +∞).";
        max_step_fraction: 0.99, "Maximum interior-point step fraction (default 0.99).";
        tol_gap_abs: 1e-8, "Absolute duality-gap tolerance (default 1e-8).";
        tol_gap_rel: 1e-8, "Relative duality-gap tolerance (default 1e-8).";
        tol_feas: 1e-8, "Feasibility tolerance (default 1e-8).";
        tol_infeas_abs: 1e-8, "Absolute infeasibility tolerance (default 1e-8).";
        tol_infeas_rel: 1e-8, "Relative infeasibility tolerance (default 1e-8).";
        tol_ktratio: 1e-6, "κ/τ tolerance (default 1e-6).";
        reduced_tol_gap_abs: 5e-5, "Reduced absolute gap tolerance (default 5e-5).";
        reduced_tol_gap_rel: 5e-5, "Reduced relative gap tolerance (default 5e-5).";
        reduced_tol_feas: 1e-4, "Reduced feasibility tolerance (default 1e-4).";
        reduced_tol_infeas_abs: 5e-12, "Reduced absolute infeasibility tolerance (default 5e-12).";
        reduced_tol_infeas_rel: 5e-5, "Reduced relative infeasibility tolerance (default 5e-5).";
        reduced_tol_ktratio: 1e-4, "Reduced κ/τ tolerance (default 1e-4).";
        equilibrate_min_scaling: 1e-4, "Minimum equilibration scaling (default 1e-4).";
        equilibrate_max_scaling: 1e4, "Maximum equilibration scaling (default 1e4).";
        linesearch_backtrack_step: 0.8, "Line-search backtracking factor (default 0.8).";
        min_switch_step_length: 1e-1, "Step length below which the scaling strategy switches (default 0.1).";
        min_terminate_step_length: 1e-4, "Step length below which the solver stops (default 1e-4).";
        static_regularization_constant: 1e-8, "Static KKT regularization constant (default 1e-8).";
        static_regularization_proportional: f64::EPSILON * f64::EPSILON, "Proportional static regularization (default ε²).";
        dynamic_regularization_eps: 1e-13, "Dynamic regularization threshold (default 1e-13).";
        dynamic_regularization_delta: 2e-7, "Dynamic regularization shift (default 2e-7).";
        iterative_refinement_reltol: 1e-13, "Iterative refinement relative tolerance (default 1e-13).";
        iterative_refinement_abstol: 1e-12, "Iterative refinement absolute tolerance (default 1e-12).";
        iterative_refinement_stop_ratio: 5.0, "Iterative refinement stall ratio (default 5).";
    }
    int {
        max_iter: 200, "Maximum interior-point iterations (default 200).";
        equilibrate_max_iter: 10, "Equilibration iterations (default 10).";
        iterative_refinement_max_iter: 10, "Iterative refinement iterations (default 10).";
        max_threads: 0, "Threads for the linear solver, 0 = automatic (default 0).";
    }
    flag {
        verbose: false, "Print Clarabel's iteration log to stderr (default off).";
        equilibrate_enable: true, "Ruiz equilibration of the data (default on).";
        static_regularization_enable: true, "Static KKT regularization (default on).";
        dynamic_regularization_enable: true, "Dynamic KKT regularization (default on).";
        iterative_refinement_enable: true, "Iterative refinement of KKT solves (default on).";
    }
}

/// The structure of a program that must stay fixed across updates.
#[derive(Debug, Clone, PartialEq)]
struct Structure {
    n: usize,
    m: usize,
    cones: Vec<Cone>,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
}

impl Structure {
    fn of(p: &ConeProgram) -> Structure {
        Structure {
            n: p.n,
            m: p.a.m,
            cones: p.cones.clone(),
            p_colptr: p.p.colptr.clone(),
            p_rowval: p.p.rowval.clone(),
            a_colptr: p.a.colptr.clone(),
            a_rowval: p.a.rowval.clone(),
        }
    }

    fn first_difference(&self, p: &ConeProgram) -> Option<&'static str> {
        if self.n != p.n {
            Some("n")
        } else if self.m != p.a.m {
            Some("m")
        } else if self.cones != p.cones {
            Some("cones")
        } else if self.p_colptr != p.p.colptr {
            Some("P.colptr")
        } else if self.p_rowval != p.p.rowval {
            Some("P.rowval")
        } else if self.a_colptr != p.a.colptr {
            Some("A.colptr")
        } else if self.a_rowval != p.a.rowval {
            Some("A.rowval")
        } else {
            None
        }
    }
}

/// A Clarabel solver bound to one program structure.
pub struct Solver {
    inner: cs::DefaultSolver<f64>,
    structure: Structure,
    /// The storage of [`Solver::reequilibrate`], made at its first call.
    reequilibration: Option<Reequilibration>,
}

/// What [`Solver::reequilibrate`] keeps: the settings of the setup (the equilibration's are
/// immutable after it) and the buffers it passes the scaled data through.
struct Reequilibration {
    settings: cs::DefaultSettings<f64>,
    p: Vec<f64>,
    a: Vec<f64>,
    ones_n: Vec<f64>,
    ones_m: Vec<f64>,
}

impl fmt::Debug for Solver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Solver")
            .field("n", &self.structure.n)
            .field("m", &self.structure.m)
            .field("cones", &self.structure.cones.len())
            .finish()
    }
}

impl Solver {
    /// Check the program and set up Clarabel (symbolic factorization, equilibration).
    pub fn new(program: &ConeProgram, settings: &Settings) -> Result<Solver, SolverError> {
        validate(program)?;
        let p = to_clarabel_csc(&program.p);
        let a = to_clarabel_csc(&program.a);
        let cones: Vec<cs::SupportedConeT<f64>> =
            program.cones.iter().map(|c| to_clarabel_cone(*c)).collect();
        let mut inner = cs::DefaultSolver::new(
            &p,
            &program.q,
            &a,
            &program.b,
            &cones,
            settings.to_clarabel(),
        )
        .map_err(|e| match e {
            cs::SolverError::SettingsError(s) => SolverError::BadSettings(s.to_string()),
            other => SolverError::Clarabel(other.to_string()),
        })?;
        // Clarabel prints its log (`verbose = true`) to stdout unless told otherwise.
        inner.print_to_stream(Box::new(std::io::stderr()));
        let mut solver = Solver {
            inner,
            structure: Structure::of(program),
            reequilibration: None,
        };
        // The setup's state once more by the path every refill takes, so that a new solver and
        // a kept one re-equilibrated on the same program are the same state, termination norms
        // included: a solve is then a function of its program alone, whatever the solver
        // solved before (an emitted crate's kept structures against `descent solve`'s fresh
        // ones; the cost is one Ruiz equilibration, small next to the setup).
        solver.reequilibrate(program)?;
        Ok(solver)
    }

    /// Replaces the data by `program`'s, as [`Solver::update`] does, and fixes Clarabel's Ruiz
    /// equilibration again from them, as its setup does, instead of reapplying the setup's:
    /// the solver then holds the equilibration, the scaled data and the KKT values that
    /// [`Solver::new`] on `program` does, bit for bit (the same operations on the same
    /// numbers: the unscaled data copied in, `b` capped at Clarabel's infinity, the scalings
    /// reset to 1, Clarabel's own `ProblemData::equilibrate`, then the scaled P and A handed
    /// to its data update under unit scalings, which copies them into the KKT system). The
    /// norms ‖q‖∞ and ‖b‖∞ that normalize the termination test are recomputed from the
    /// scaled data, as after every data update; Clarabel's setup takes them from the unscaled
    /// data, which can differ in the last bit, so [`Solver::new`] ends with this call too and
    /// the two are the same state. No allocation after the first call (which keeps the
    /// settings and four buffers).
    pub fn reequilibrate(&mut self, program: &ConeProgram) -> Result<(), SolverError> {
        use clarabel::solver::traits::ProblemData;
        if let Some(what) = self.structure.first_difference(program) {
            return Err(SolverError::PatternChanged { what });
        }
        validate(program)?;
        let keep = self.reequilibration.get_or_insert_with(|| Reequilibration {
            settings: self.inner.settings().clone(),
            p: Vec::new(),
            a: Vec::new(),
            ones_n: Vec::new(),
            ones_m: Vec::new(),
        });
        let data = &mut self.inner.data;
        data.P.nzval.copy_from_slice(&program.p.nzval);
        data.A.nzval.copy_from_slice(&program.a.nzval);
        data.q.copy_from_slice(&program.q);
        let infinity = clarabel::get_infinity();
        for (b, &v) in data.b.iter_mut().zip(&program.b) {
            *b = v.min(infinity);
        }
        let eq = &mut data.equilibration;
        for v in [&mut eq.d, &mut eq.dinv, &mut eq.e, &mut eq.einv] {
            v.fill(1.0);
        }
        eq.c = 1.0;
        data.equilibrate(&self.inner.cones, &keep.settings);
        // The scaled P and A into the KKT system: Clarabel's update multiplies them by the
        // equilibration, here swapped for ones (exact), then swapped back.
        let data = &mut self.inner.data;
        keep.p.clone_from(&data.P.nzval);
        keep.a.clone_from(&data.A.nzval);
        keep.ones_n.resize(data.equilibration.d.len(), 1.0);
        keep.ones_m.resize(data.equilibration.e.len(), 1.0);
        let eq = &mut data.equilibration;
        std::mem::swap(&mut eq.d, &mut keep.ones_n);
        std::mem::swap(&mut eq.e, &mut keep.ones_m);
        let c = std::mem::replace(&mut eq.c, 1.0);
        let map = |e: cs::DataUpdateError| SolverError::Clarabel(e.to_string());
        let updated = self
            .inner
            .update_P(&keep.p)
            .and_then(|()| self.inner.update_A(&keep.a))
            // Empty (no allocation): no values written, the cached norms of q and b cleared.
            .and_then(|()| self.inner.update_q(&Vec::new()))
            .and_then(|()| self.inner.update_b(&Vec::new()));
        let eq = &mut self.inner.data.equilibration;
        std::mem::swap(&mut eq.d, &mut keep.ones_n);
        std::mem::swap(&mut eq.e, &mut keep.ones_m);
        eq.c = c;
        updated.map_err(map)
    }

    /// Replace P, q, A and b by the values of `program`, which must have exactly the structure
    /// the solver was built with. Equilibration from setup is reapplied to the new values.
    pub fn update(&mut self, program: &ConeProgram) -> Result<(), SolverError> {
        if let Some(what) = self.structure.first_difference(program) {
            return Err(SolverError::PatternChanged { what });
        }
        validate(program)?;
        let map = |e: cs::DataUpdateError| SolverError::Clarabel(e.to_string());
        self.inner.update_P(&program.p.nzval).map_err(map)?;
        self.inner.update_q(&program.q).map_err(map)?;
        self.inner.update_A(&program.a.nzval).map_err(map)?;
        self.inner.update_b(&program.b).map_err(map)?;
        Ok(())
    }

    /// Change settings between solves. Settings fixed at setup (equilibration, threads) must
    /// not change: that is a [`SolverError::BadSettings`].
    pub fn update_settings(&mut self, settings: &Settings) -> Result<(), SolverError> {
        self.inner
            .update_settings(settings.to_clarabel())
            .map_err(|e| SolverError::BadSettings(e.to_string()))
    }

    /// Run the interior-point method from scratch on the current data.
    pub fn solve(&mut self) -> Solution {
        self.inner.solve();
        let s = &self.inner.solution;
        Solution {
            status: Status::from_clarabel(s.status),
            x: s.x.clone(),
            s: s.s.clone(),
            z: s.z.clone(),
            objective: s.obj_val,
            objective_dual: s.obj_val_dual,
            iterations: s.iterations,
            solve_time: s.solve_time,
            primal_residual: s.r_prim,
            dual_residual: s.r_dual,
        }
    }

    /// [`Solver::solve`] into `out`, whose vectors are reused: once they have the program's
    /// lengths, copying the solution out allocates nothing (the SCvx loop solves every
    /// subproblem into one `Solution`, runtime/tests/successive_alloc.rs).
    pub fn solve_into(&mut self, out: &mut Solution) {
        self.inner.solve();
        let s = &self.inner.solution;
        out.status = Status::from_clarabel(s.status);
        out.x.clone_from(&s.x);
        out.s.clone_from(&s.s);
        out.z.clone_from(&s.z);
        out.objective = s.obj_val;
        out.objective_dual = s.obj_val_dual;
        out.iterations = s.iterations;
        out.solve_time = s.solve_time;
        out.primal_residual = s.r_prim;
        out.dual_residual = s.r_dual;
    }

    /// Clarabel's solver itself, as set up or last updated: its bare `solve()` (no solution
    /// copied out) is the floor a re-solve is measured against (an emitted crate's
    /// `benches/resolve.rs`, docs/performance.md).
    pub fn clarabel(&mut self) -> &mut cs::DefaultSolver<f64> {
        &mut self.inner
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.structure.n
    }

    /// Number of constraint rows.
    pub fn m(&self) -> usize {
        self.structure.m
    }
}

/// Build, solve once, return the solution: for one-shot use.
pub fn solve_once(program: &ConeProgram, settings: &Settings) -> Result<Solution, SolverError> {
    Ok(Solver::new(program, settings)?.solve())
}

fn to_clarabel_csc(m: &CscMatrix) -> ca::CscMatrix<f64> {
    ca::CscMatrix {
        m: m.m,
        n: m.n,
        colptr: m.colptr.clone(),
        rowval: m.rowval.clone(),
        nzval: m.nzval.clone(),
    }
}

fn to_clarabel_cone(c: Cone) -> cs::SupportedConeT<f64> {
    match c {
        Cone::Zero(n) => cs::SupportedConeT::ZeroConeT(n),
        Cone::Nonnegative(n) => cs::SupportedConeT::NonnegativeConeT(n),
        Cone::SecondOrder(n) => cs::SupportedConeT::SecondOrderConeT(n),
        Cone::Exponential => cs::SupportedConeT::ExponentialConeT(),
    }
}

/// Check a CSC matrix: dimensions, monotone colptr, rows strictly increasing and in range.
fn check_csc(name: &str, a: &CscMatrix, m: usize, n: usize) -> Result<(), SolverError> {
    let bad = |msg: String| Err(SolverError::BadProgram(format!("{name}: {msg}")));
    if a.m != m || a.n != n {
        return bad(format!("is {}×{}, expected {m}×{n}", a.m, a.n));
    }
    if a.colptr.len() != n + 1 {
        return bad(format!(
            "colptr has {} entries, expected {}",
            a.colptr.len(),
            n + 1
        ));
    }
    if a.colptr[0] != 0 || a.colptr[n] != a.rowval.len() || a.rowval.len() != a.nzval.len() {
        return bad(format!(
            "colptr ends at {}, rowval has {}, nzval has {} entries",
            a.colptr[n],
            a.rowval.len(),
            a.nzval.len()
        ));
    }
    for j in 0..n {
        let (lo, hi) = (a.colptr[j], a.colptr[j + 1]);
        if lo > hi {
            return bad(format!("colptr decreases at column {j}"));
        }
        let rows = &a.rowval[lo..hi];
        for (k, &r) in rows.iter().enumerate() {
            if r >= m {
                return bad(format!("row {r} out of range in column {j}"));
            }
            if k > 0 && rows[k - 1] >= r {
                return bad(format!("rows not strictly increasing in column {j}"));
            }
        }
    }
    if let Some(k) = a.nzval.iter().position(|v| !v.is_finite()) {
        return bad(format!("non-finite value {} at entry {k}", a.nzval[k]));
    }
    Ok(())
}

fn validate(p: &ConeProgram) -> Result<(), SolverError> {
    let m = p.a.m;
    if p.n == 0 {
        return Err(SolverError::BadProgram("no variables".into()));
    }
    check_csc("P", &p.p, p.n, p.n)?;
    check_csc("A", &p.a, m, p.n)?;
    for j in 0..p.n {
        if p.p.rowval[p.p.colptr[j]..p.p.colptr[j + 1]]
            .iter()
            .any(|&i| i > j)
        {
            return Err(SolverError::BadProgram(format!(
                "P: entry below the diagonal in column {j} (give the upper triangle only)"
            )));
        }
    }
    if p.q.len() != p.n {
        return Err(SolverError::BadProgram(format!(
            "q has {} entries, expected n = {}",
            p.q.len(),
            p.n
        )));
    }
    if p.b.len() != m {
        return Err(SolverError::BadProgram(format!(
            "b has {} entries, expected m = {m}",
            p.b.len()
        )));
    }
    let rows: usize = p.cones.iter().map(|c| c.dim()).sum();
    if rows != m {
        return Err(SolverError::BadProgram(format!(
            "cones cover {rows} rows, A has {m}"
        )));
    }
    if let Some(k) = p.q.iter().position(|v| !v.is_finite()) {
        return Err(SolverError::BadProgram(format!("q[{k}] = {}", p.q[k])));
    }
    // With presolve off, Clarabel 0.11.1 caps b = +∞ at 1e20 and stalls (InsufficientProgress):
    // a row that never binds must not be emitted at all.
    if let Some(k) = p.b.iter().position(|v| !v.is_finite()) {
        return Err(SolverError::BadProgram(format!(
            "b[{k}] = {} (a row that never binds must be left out)",
            p.b[k]
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cone::RowOrigin;
    use crate::sparse::TripletBuilder;

    fn csc(m: usize, n: usize, t: &[(usize, usize, f64)]) -> CscMatrix {
        let mut b = TripletBuilder::new(m, n);
        for &(i, j, v) in t {
            b.push(i, j, v);
        }
        b.build().expect("valid triplets").0
    }

    fn program(
        n: usize,
        p: CscMatrix,
        q: Vec<f64>,
        a: CscMatrix,
        b: Vec<f64>,
        cones: Vec<Cone>,
    ) -> ConeProgram {
        let m = b.len();
        ConeProgram {
            n,
            p,
            q,
            a,
            b,
            cones,
            row_origin: (0..m)
                .map(|i| RowOrigin {
                    tag: crate::RowTag::Constraint(i),
                    node: RowOrigin::NO_NODE,
                })
                .collect(),
        }
    }

    fn empty_p(n: usize) -> CscMatrix {
        csc(n, n, &[])
    }

    /// min −x − 2y s.t. x + y ≤ bound, x ≤ 3, x, y ≥ 0.
    /// Optimum at (0, 4), value −8.
    fn lp(bound: f64) -> ConeProgram {
        let a = csc(
            4,
            2,
            &[
                (0, 0, 1.0),
                (0, 1, 1.0),
                (1, 0, 1.0),
                (2, 0, -1.0),
                (3, 1, -1.0),
            ],
        );
        program(
            2,
            empty_p(2),
            vec![-1.0, -2.0],
            a,
            vec![bound, 3.0, 0.0, 0.0],
            vec![Cone::Nonnegative(4)],
        )
    }

    #[test]
    fn tiny_lp() {
        let sol = solve_once(&lp(4.0), &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal);
        assert!((sol.objective + 8.0).abs() < 1e-6, "{}", sol.objective);
        assert!(sol.x[0].abs() < 1e-6 && (sol.x[1] - 4.0).abs() < 1e-6);
        assert!(sol.iterations > 0);
        assert_eq!(sol.s.len(), 4);
        assert_eq!(sol.z.len(), 4);
    }

    /// min t s.t. ‖(x − 3, y − 4)‖ ≤ t  →  at the free point (3,4), t = 0; constrain x + y = 0:
    /// the distance from (3, 4) to the line x + y = 0 is 7/√2, at (−1/2, 1/2).
    #[test]
    fn tiny_socp() {
        // variables (x, y, t); rows: [t; x − 3; y − 4] ∈ SOC(3) as s = b − Ax,
        // s0 = t → A row −t, b 0; s1 = x − 3 → A row −x, b −3; s2 = y − 4 → A −y, b −4.
        let a = csc(
            4,
            3,
            &[
                (0, 0, 1.0),
                (0, 1, 1.0),
                (1, 2, -1.0),
                (2, 0, -1.0),
                (3, 1, -1.0),
            ],
        );
        let p = program(
            3,
            empty_p(3),
            vec![0.0, 0.0, 1.0],
            a,
            vec![0.0, 0.0, -3.0, -4.0],
            vec![Cone::Zero(1), Cone::SecondOrder(3)],
        );
        let sol = solve_once(&p, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal);
        let want = 7.0 / 2f64.sqrt();
        assert!((sol.objective - want).abs() < 1e-6, "{}", sol.objective);
        assert!((sol.x[0] + 0.5).abs() < 1e-5 && (sol.x[1] - 0.5).abs() < 1e-5);
    }

    /// `direct_solve_method`: faer solves the tiny SOCP to the closed form 7/√2 too (with the
    /// `faer-sparse` feature; without it Clarabel refuses the setting); the key takes the
    /// index of a name and nothing else.
    #[test]
    fn faer_direct_solver_is_a_setting() {
        let mut settings = Settings::default();
        assert_eq!(settings.direct_solve_method, DirectSolveMethod::Qdldl);
        settings.apply("direct_solve_method", 1.0).unwrap();
        assert_eq!(settings.direct_solve_method, DirectSolveMethod::Faer);
        for bad in [2.0, 0.5, -1.0, f64::NAN] {
            assert!(matches!(
                Settings::default().apply("direct_solve_method", bad),
                Err(SettingError::BadValue { .. })
            ));
        }
        let a = csc(
            4,
            3,
            &[
                (0, 0, 1.0),
                (0, 1, 1.0),
                (1, 2, -1.0),
                (2, 0, -1.0),
                (3, 1, -1.0),
            ],
        );
        let p = program(
            3,
            empty_p(3),
            vec![0.0, 0.0, 1.0],
            a,
            vec![0.0, 0.0, -3.0, -4.0],
            vec![Cone::Zero(1), Cone::SecondOrder(3)],
        );
        let result = solve_once(&p, &settings);
        if cfg!(feature = "faer-sparse") {
            let sol = result.unwrap();
            assert_eq!(sol.status, Status::Optimal);
            let want = 7.0 / 2f64.sqrt();
            assert!((sol.objective - want).abs() < 1e-6, "{}", sol.objective);
        } else {
            assert!(matches!(result, Err(SolverError::BadSettings(_))));
        }
    }

    /// A QP: min ½(x² + y²) − x s.t. y ≥ 1: optimum (1, 1), value −½ + ½ = 0.
    #[test]
    fn tiny_qp_uses_p() {
        let p = csc(2, 2, &[(0, 0, 1.0), (1, 1, 1.0)]);
        let a = csc(1, 2, &[(0, 1, -1.0)]);
        let prog = program(
            2,
            p,
            vec![-1.0, 0.0],
            a,
            vec![-1.0],
            vec![Cone::Nonnegative(1)],
        );
        let sol = solve_once(&prog, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal);
        assert!(sol.objective.abs() < 1e-7, "{}", sol.objective);
        assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn infeasible_lp_has_certificate() {
        // x ≤ 1 and x ≥ 2.
        let a = csc(2, 1, &[(0, 0, 1.0), (1, 0, -1.0)]);
        let p = program(
            1,
            empty_p(1),
            vec![1.0],
            a,
            vec![1.0, -2.0],
            vec![Cone::Nonnegative(2)],
        );
        let sol = solve_once(&p, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Infeasible);
        assert_eq!(sol.status.contract_word(), "infeasible");
        // Farkas: z ≥ 0, Aᵀz = 0, bᵀz < 0 → z0 = z1 > 0.
        assert!(sol.z[0] > 0.0 && sol.z[1] > 0.0);
        assert!((sol.z[0] - sol.z[1]).abs() < 1e-6 * sol.z[0].abs().max(1.0));
        assert!(sol.z[0] * 1.0 - 2.0 * sol.z[1] < 0.0);
    }

    #[test]
    fn unbounded_lp_is_dual_infeasible() {
        // min −x s.t. x ≥ 0.
        let a = csc(1, 1, &[(0, 0, -1.0)]);
        let p = program(
            1,
            empty_p(1),
            vec![-1.0],
            a,
            vec![0.0],
            vec![Cone::Nonnegative(1)],
        );
        let sol = solve_once(&p, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::DualInfeasible);
        assert!(sol.status.is_unbounded());
        assert_eq!(sol.status.contract_word(), "failed");
        assert!(sol.x[0] > 0.0, "ray {:?}", sol.x);
    }

    #[test]
    fn update_b_gives_new_optimum() {
        let mut prog = lp(4.0);
        let mut solver = Solver::new(&prog, &Settings::default()).unwrap();
        let first = solver.solve();
        assert!((first.objective + 8.0).abs() < 1e-6);
        prog.b[0] = 2.5;
        solver.update(&prog).unwrap();
        let second = solver.solve();
        assert_eq!(second.status, Status::Optimal);
        assert!(
            (second.objective + 5.0).abs() < 1e-6,
            "{}",
            second.objective
        );
        // A fresh solver agrees.
        let fresh = solve_once(&prog, &Settings::default()).unwrap();
        assert!((fresh.objective - second.objective).abs() < 1e-7);
    }

    #[test]
    fn update_values_of_a_and_q() {
        let mut prog = lp(4.0);
        let mut solver = Solver::new(&prog, &Settings::default()).unwrap();
        solver.solve();
        // x + 2y ≤ 4 now (A[0,1] = 2) and min −3x − 2y: vertices (0,2) → −4, (3, ½) → −10.
        // Column 0 holds rows 0, 1, 2; column 1 rows 0, 3: entry 3 is A[0,1].
        prog.a.nzval[3] = 2.0;
        prog.q = vec![-3.0, -2.0];
        solver.update(&prog).unwrap();
        let sol = solver.solve();
        assert_eq!(sol.status, Status::Optimal);
        assert!((sol.objective + 10.0).abs() < 1e-6, "{}", sol.objective);
    }

    /// min ½ (x₀² + 2x₁² + 3x₂²)/w + (w, −2, 1)·x s.t. ‖(x₁, x₂)‖ ≤ 10w + x₀, x₀ ≤ 5w: the
    /// same pattern at every `w`, scaled differently.
    fn scaled_qp(w: f64) -> ConeProgram {
        let p = csc(3, 3, &[(0, 0, 1.0 / w), (1, 1, 2.0 / w), (2, 2, 3.0 / w)]);
        let a = csc(
            4,
            3,
            &[(0, 0, 1.0), (1, 0, -1.0), (2, 1, -1.0), (3, 2, -1.0)],
        );
        program(
            3,
            p,
            vec![w, -2.0, 1.0],
            a,
            vec![5.0 * w, 10.0 * w, 0.0, 0.0],
            vec![Cone::Nonnegative(1), Cone::SecondOrder(3)],
        )
    }

    /// A re-equilibrated solver solves as a fresh setup on the new data does, bit for bit;
    /// one merely updated keeps the setup's scaling and ends elsewhere in the last digits.
    #[test]
    fn reequilibrate_is_a_fresh_setup_bit_for_bit() {
        let (old, new) = (scaled_qp(1.0), scaled_qp(1e3));
        let bits = |s: &Solution| {
            let b = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (s.status, b(&s.x), b(&s.s), b(&s.z), s.iterations)
        };
        let fresh = solve_once(&new, &Settings::default()).unwrap();
        assert_eq!(fresh.status, Status::Optimal);
        let mut kept = Solver::new(&old, &Settings::default()).unwrap();
        let mut updated = Solver::new(&old, &Settings::default()).unwrap();
        for _ in 0..2 {
            kept.solve();
            kept.reequilibrate(&new).unwrap();
            assert_eq!(bits(&kept.solve()), bits(&fresh));
            // Back and forth: each time as fresh.
            kept.reequilibrate(&old).unwrap();
        }
        updated.solve();
        updated.update(&new).unwrap();
        let moved = updated.solve();
        assert_eq!(moved.status, Status::Optimal);
        assert_ne!(bits(&moved), bits(&fresh));
        assert!((moved.objective - fresh.objective).abs() < 1e-6 * fresh.objective.abs());
        let mut other = new.clone();
        other.cones = vec![Cone::Nonnegative(4)];
        assert!(kept.reequilibrate(&other).is_err());
    }

    #[test]
    fn update_with_other_pattern_is_rejected() {
        let prog = lp(4.0);
        let mut solver = Solver::new(&prog, &Settings::default()).unwrap();
        let mut other = prog.clone();
        other.a = csc(
            4,
            2,
            &[
                (0, 0, 1.0),
                (0, 1, 1.0),
                (1, 0, 1.0),
                (2, 0, -1.0),
                (2, 1, 0.0),
            ],
        );
        assert_eq!(
            solver.update(&other),
            Err(SolverError::PatternChanged { what: "A.rowval" })
        );
        let mut other = prog.clone();
        other.cones = vec![Cone::Nonnegative(2), Cone::Zero(2)];
        assert_eq!(
            solver.update(&other),
            Err(SolverError::PatternChanged { what: "cones" })
        );
        // Same pattern, a NaN value: a malformed program, not a pattern change.
        let mut other = prog.clone();
        other.b[1] = f64::NAN;
        assert!(matches!(
            solver.update(&other),
            Err(SolverError::BadProgram(_))
        ));
        // The solver still works on the original data.
        assert_eq!(solver.solve().status, Status::Optimal);
    }

    #[test]
    fn explicit_zero_can_become_nonzero() {
        // A[1,1] stored as an explicit zero; setting it to 1 tightens x + y ≤ 3 as a 2nd row.
        let a = csc(
            4,
            2,
            &[
                (0, 0, 1.0),
                (0, 1, 1.0),
                (1, 0, 1.0),
                (1, 1, 0.0),
                (2, 0, -1.0),
                (3, 1, -1.0),
            ],
        );
        let mut prog = program(
            2,
            empty_p(2),
            vec![-1.0, -2.0],
            a,
            vec![4.0, 3.0, 0.0, 0.0],
            vec![Cone::Nonnegative(4)],
        );
        let mut solver = Solver::new(&prog, &Settings::default()).unwrap();
        assert!((solver.solve().objective + 8.0).abs() < 1e-6);
        prog.a.nzval[4] = 1.0; // column 1 holds rows 0, 1, 3 at entries 3, 4, 5
        solver.update(&prog).unwrap();
        assert!((solver.solve().objective + 6.0).abs() < 1e-6);
    }

    #[test]
    fn malformed_programs_are_errors() {
        let mut p = lp(4.0);
        p.b.pop();
        assert!(matches!(
            Solver::new(&p, &Settings::default()),
            Err(SolverError::BadProgram(_))
        ));
        let mut p = lp(4.0);
        p.a.rowval[1] = 9;
        assert!(matches!(
            Solver::new(&p, &Settings::default()),
            Err(SolverError::BadProgram(_))
        ));
        let mut p = lp(4.0);
        p.p = csc(2, 2, &[(1, 0, 1.0)]);
        assert!(matches!(
            Solver::new(&p, &Settings::default()),
            Err(SolverError::BadProgram(_))
        ));
        let mut p = lp(4.0);
        p.cones = vec![Cone::Nonnegative(3)];
        assert!(matches!(
            Solver::new(&p, &Settings::default()),
            Err(SolverError::BadProgram(_))
        ));
    }

    #[test]
    fn degenerate_programs_do_not_panic() {
        // No constraints, no variables, empty cones and SOC(1) (Clarabel treats it as ℝ₊).
        let free = program(1, empty_p(1), vec![1.0], csc(0, 1, &[]), vec![], vec![]);
        let sol = solve_once(&free, &Settings::default()).unwrap();
        assert!(sol.status.is_unbounded(), "{:?}", sol.status);
        // Clarabel 0.11.1 indexes out of bounds on n = 0: refused up front.
        let nothing = program(0, empty_p(0), vec![], csc(0, 0, &[]), vec![], vec![]);
        assert!(matches!(
            solve_once(&nothing, &Settings::default()),
            Err(SolverError::BadProgram(_))
        ));
        let a = csc(1, 1, &[(0, 0, -1.0)]);
        let soc1 = program(
            1,
            empty_p(1),
            vec![1.0],
            a,
            vec![-2.0],
            vec![Cone::Zero(0), Cone::SecondOrder(1), Cone::Nonnegative(0)],
        );
        let sol = solve_once(&soc1, &Settings::default()).unwrap();
        assert_eq!(sol.status, Status::Optimal);
        assert!((sol.x[0] - 2.0).abs() < 1e-6);
        // b = +∞ is refused (Clarabel stalls on it without presolve).
        let mut inf = lp(4.0);
        inf.b[1] = f64::INFINITY;
        assert!(matches!(
            solve_once(&inf, &Settings::default()),
            Err(SolverError::BadProgram(_))
        ));
    }

    #[test]
    fn max_iterations_is_a_status() {
        let mut s = Settings::default();
        s.apply("max_iter", 1.0).unwrap();
        let sol = solve_once(&lp(4.0), &s).unwrap();
        assert_eq!(sol.status, Status::MaxIterations);
        assert_eq!(sol.status.contract_word(), "max_iterations");
    }

    #[test]
    fn settings_apply() {
        let mut s = Settings::default();
        s.apply("tol_gap_abs", 1e-6).unwrap();
        assert_eq!(s.tol_gap_abs, 1e-6);
        s.apply("max_iter", 50.0).unwrap();
        assert_eq!(s.max_iter, 50);
        s.apply("equilibrate_enable", 0.0).unwrap();
        assert!(!s.equilibrate_enable);
        assert_eq!(
            s.apply("presolve_enable", 1.0),
            Err(SettingError::Unknown {
                name: "presolve_enable".into()
            })
        );
        assert!(matches!(
            s.apply("max_iter", 2.5),
            Err(SettingError::BadValue { .. })
        ));
        assert!(matches!(
            s.apply("verbose", 2.0),
            Err(SettingError::BadValue { .. })
        ));
        assert!(matches!(
            s.apply("tol_feas", -1.0),
            Err(SettingError::BadValue { .. })
        ));
        assert!(matches!(
            s.apply("time_limit", f64::NAN),
            Err(SettingError::BadValue { .. })
        ));
        s.apply("time_limit", f64::INFINITY).unwrap();
        // Every known key is accepted with a value in its range.
        for key in Settings::known_keys() {
            let mut t = Settings::default();
            let v = match *key {
                "verbose" => 0.0,
                k if k.contains("enable") => 1.0,
                "max_iter" => 200.0,
                "equilibrate_max_iter" | "iterative_refinement_max_iter" => 10.0,
                "max_threads" | "direct_solve_method" => 0.0,
                _ => 1e-3,
            };
            t.apply(key, v).unwrap_or_else(|e| panic!("{key}: {e}"));
            assert!(!t.to_clarabel().presolve_enable);
        }
        assert!(Settings::known_keys().contains(&"tol_ktratio"));
        assert!(Settings::known_keys().contains(&"static_regularization_enable"));
    }

    #[test]
    fn settings_match_clarabel_defaults() {
        let ours = Settings::default().to_clarabel();
        let theirs = cs::DefaultSettings::<f64>::default();
        assert_eq!(ours.max_iter, theirs.max_iter);
        assert_eq!(ours.tol_gap_abs, theirs.tol_gap_abs);
        assert_eq!(ours.tol_ktratio, theirs.tol_ktratio);
        assert_eq!(ours.reduced_tol_infeas_abs, theirs.reduced_tol_infeas_abs);
        assert_eq!(
            ours.static_regularization_proportional,
            theirs.static_regularization_proportional
        );
        assert_eq!(ours.equilibrate_max_scaling, theirs.equilibrate_max_scaling);
        assert!(!ours.presolve_enable && !ours.verbose);
    }
}
