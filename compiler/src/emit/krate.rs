//! An emitted lossless crate's files: `Cargo.toml`, `src/lib.rs` (the inputs, the generated
//! seam of [`super::lossless`] with [`super::support`]'s probing, the solver and its
//! solution), `README.md` and `tests/`.

use std::fmt::Write as _;

use super::expr::{literal, POINT};
use super::lossless::{Generated, SpanText};
use super::support::PROBE;
use super::RuntimeDep;
use crate::ir::{Grid, Mission, Shape, TimeOfFlight};

/// The version of Clarabel an emitted crate asks for: the workspace's (`Cargo.toml`,
/// `[workspace.dependencies]`; a test keeps them in step), so that it and runtime share one.
pub const CLARABEL_VERSION: &str = "0.11.1";

/// What a crate's files are written from, besides the generated seam.
pub struct Parts<'a> {
    pub mission: &'a Mission,
    pub crate_name: &'a str,
    pub file_name: &'a str,
    pub runtime: &'a RuntimeDep,
    pub generated: &'a Generated,
    /// The post-solve checks' generated side (`super::checks`).
    pub checks: &'a str,
    pub span_text: SpanText<'a>,
    pub scheme: String,
    /// Solver settings of the file, `(name, value)`, checked by the compiler.
    pub settings: &'a [(String, f64)],
    /// The largest number of entries a generated function writes.
    pub max_entries: usize,
    /// Write `benches/resolve.rs` and its criterion dev-dependency (`descent emit --bench`).
    pub bench: bool,
}

pub fn cargo_toml(p: &Parts) -> String {
    cargo_toml_of(
        p.file_name,
        &p.mission.name,
        p.crate_name,
        p.runtime,
        p.bench,
    )
}

/// `Cargo.toml` of the crate `name` emitted from mission `mission` of `file`, whatever the
/// method: `descent-runtime` and `clarabel`, criterion with `bench`.
pub(super) fn cargo_toml_of(
    file: &str,
    mission: &str,
    name: &str,
    runtime: &RuntimeDep,
    bench: bool,
) -> String {
    let runtime = match runtime {
        RuntimeDep::Path(path) => format!(
            "descent-runtime = {{ path = {:?}, default-features = false }}",
            path.display().to_string()
        ),
        RuntimeDep::Version(v) => {
            format!("descent-runtime = {{ version = \"{v}\", default-features = false }}")
        }
    };
    format!(
        "# Emitted by `descent emit` from {file} (mission `{mission}`): emit again rather than edit.\n\
         [package]\n\
         name = \"{name}\"\n\
         version = \"0.1.0\"\n\
         edition = \"2021\"\n\
         publish = false\n\
         description = \"Standalone solver of the mission `{mission}` ({file}), emitted by descent\"\n\
         \n\
         [dependencies]\n\
         {runtime}\n\
         clarabel = \"{CLARABEL_VERSION}\"\n\
         {bench}\
         \n\
         # A workspace of its own: the crate may be emitted inside another workspace's tree.\n\
         [workspace]\n",
        bench = if bench { BENCH_TOML } else { "" },
    )
}

/// `descent emit --bench`: criterion for `benches/resolve.rs` (a dev-dependency: the solver
/// itself depends on runtime and Clarabel only), the workspace's version.
const BENCH_TOML: &str = "\n\
    [dev-dependencies]\n\
    criterion = { version = \"0.5\", default-features = false, features = [\"cargo_bench_support\"] }\n\
    \n\
    [[bench]]\n\
    name = \"resolve\"\n\
    harness = false\n";

/// The file's solver settings applied to `settings` (a `DriveSettings`), one line each.
fn settings_code(p: &Parts) -> String {
    let mut settings = String::new();
    for (k, v) in p.settings {
        let _ = writeln!(
            settings,
            "        // The file's `solver {{ {k} = {v} }}` (checked by `descent emit`).\n        let _ = settings.solver.apply({k:?}, {});",
            literal(*v)
        );
    }
    settings
}

/// Rust's type for an input of this shape.
pub(super) fn input_type(s: Shape) -> String {
    match s {
        Shape::Scalar => "f64".into(),
        Shape::Vector(n) => format!("[f64; {n}]"),
        Shape::Matrix(r, c) => format!("[[f64; {c}]; {r}]"),
    }
}

pub(super) fn input_value(s: Shape, data: &[f64]) -> String {
    let list = |xs: &[f64]| {
        xs.iter()
            .map(|&x| literal(x))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match s {
        Shape::Scalar => literal(data.first().copied().unwrap_or(0.0)),
        Shape::Vector(_) => format!("[{}]", list(data)),
        Shape::Matrix(_, c) => format!(
            "[{}]",
            data.chunks(c.max(1))
                .map(|row| format!("[{}]", list(row)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The field name of an input (Rust keywords get `r#`).
pub(super) fn field(name: &str) -> String {
    const KEYWORDS: &[&str] = &[
        "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn",
        "for", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref",
        "return", "static", "struct", "trait", "true", "type", "unsafe", "use", "where", "while",
        "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro", "override",
        "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
    ];
    if KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

pub(super) fn unit(d: crate::ir::Dim) -> String {
    let u = d.si_unit();
    if u.is_empty() {
        "dimensionless".into()
    } else {
        u
    }
}

/// `Inputs` (one field per mission input, `Default` the file's values, `flat`, `from_flat`).
pub(super) fn inputs_code(ms: &Mission, file_name: &str, span_text: SpanText) -> String {
    let mut fields = String::new();
    let mut defaults = String::new();
    let mut flat = String::new();
    let mut names = String::new();
    let mut from_flat = String::new();
    let mut at = 0;
    for input in &ms.inputs {
        let f = field(&input.name);
        let _ = writeln!(
            fields,
            "    /// `input {}`, {} ({}).\n    pub {f}: {},",
            input.name,
            unit(input.dim),
            span_text(input.span),
            input_type(input.value.shape)
        );
        let _ = writeln!(
            defaults,
            "            {f}: {},",
            input_value(input.value.shape, &input.value.data)
        );
        let _ = match input.value.shape {
            // A loop over one element is clippy's `single_element_loop`.
            Shape::Scalar => writeln!(flat, "        out.push(self.{f});"),
            Shape::Vector(_) => writeln!(
                flat,
                "        for x in self.{f} {{\n            out.push(x);\n        }}"
            ),
            Shape::Matrix(..) => writeln!(
                flat,
                "        for x in self.{f}.concat() {{\n            out.push(x);\n        }}"
            ),
        };
        let n = input.value.shape.len();
        let _ = writeln!(names, "            (\"{}\", {n}),", input.name);
        let entry = |k: usize| format!("values[{}]", at + k);
        let value = match input.value.shape {
            Shape::Scalar => entry(0),
            Shape::Vector(n) => format!("[{}]", (0..n).map(entry).collect::<Vec<_>>().join(", ")),
            Shape::Matrix(r, c) => format!(
                "[{}]",
                (0..r)
                    .map(|i| format!(
                        "[{}]",
                        (0..c)
                            .map(|j| entry(i * c + j))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let _ = writeln!(from_flat, "            {f}: {value},");
        at += n;
    }
    let matrix = ms
        .inputs
        .iter()
        .any(|i| matches!(i.value.shape, Shape::Matrix(..)));
    let flat_body = if ms.inputs.is_empty() {
        "        let _ = self;\n        Ok([0.0; N_P])\n".to_string()
    } else {
        format!(
            "        let mut out = Flat::default();\n{flat}        let values = out.values;\n        let names: [(&str, usize); {}] = [\n{names}        ];\n        let mut at = 0;\n        for (name, len) in names {{\n            for index in 0..len {{\n                let value = values[at];\n                if !value.is_finite() {{\n                    return Err(Error::Input {{ name, index, value }});\n                }}\n                at += 1;\n            }}\n        }}\n        Ok(values)\n",
            ms.inputs.len()
        )
    };
    let flat_helper = if ms.inputs.is_empty() {
        String::new()
    } else {
        "/// The inputs, flat, as the generated functions read them.\n#[derive(Default)]\nstruct Flat {\n    values: [f64; N_P],\n    len: usize,\n}\n\nimpl Flat {\n    fn push(&mut self, x: f64) {\n        if let Some(slot) = self.values.get_mut(self.len) {\n            *slot = x;\n        }\n        self.len += 1;\n    }\n}\n\n".to_string()
    };
    let _ = matrix;
    format!(
        "/// The mission's inputs, SI. `Default` is the values in {file}.\n\
         #[derive(Debug, Clone, Copy, PartialEq)]\n\
         pub struct Inputs {{\n{fields}}}\n\n\
         impl Default for Inputs {{\n    fn default() -> Inputs {{\n        Inputs {{\n{defaults}        }}\n    }}\n}}\n\n\
         {flat_helper}\
         impl Inputs {{\n    /// Flat, in declaration order; a value that is not a finite number is an error.\n    fn flat(&self) -> Result<[f64; N_P], Error> {{\n{flat_body}    }}\n\n    /// The inputs from their entries, flat in declaration order (each row-major): `None`\n    /// unless there are [`N_P`] of them.\n    pub fn from_flat(values: &[f64]) -> Option<Inputs> {{\n        if values.len() != N_P {{\n            return None;\n        }}\n        Some(Inputs {{\n{from_flat}        }})\n    }}\n}}\n",
        file = file_name
    )
}

fn time_code(ms: &Mission) -> (String, String) {
    let grid = match ms.horizon.grid {
        Grid::Step(s) => format!("Grid::Step({})", literal(s)),
        Grid::Nodes(n) => format!("Grid::Nodes({n})"),
    };
    let time = match ms.horizon.time {
        TimeOfFlight::Fixed(tf) => format!("Time::Fixed({})", literal(tf)),
        TimeOfFlight::Search { lo, hi } => {
            format!(
                "Time::Search {{ lo: {}, hi: {} }}",
                literal(lo),
                literal(hi)
            )
        }
        TimeOfFlight::Free { guess, .. } => format!("Time::Fixed({})", literal(guess)),
    };
    (grid, time)
}

pub fn lib_rs(p: &Parts) -> String {
    let ms = p.mission;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "//! A standalone solver of the mission `{mission}` of {file}, emitted by `descent emit`\n\
         //! (emit again rather than edit).",
        mission = ms.name,
        file = p.file_name
    );
    if let Some(doc) = &ms.doc {
        s.push_str("//!\n");
        for line in doc.lines() {
            let _ = writeln!(s, "//! {}", line.trim_end());
        }
    }
    s.push_str(
        "//!\n\
         //! Lossless convexification (Açıkmeşe & Ploen 2007; Açıkmeşe, Carson & Blackmore 2013):\n\
         //! the mission's constraints are row templates and straight-line functions here, and\n\
         //! `descent-runtime`'s lossless engine (the same code `descent solve` runs) fills one\n\
         //! fixed-structure cone program from them and solves it with Clarabel. [`Solver::new`]\n\
         //! sets it up, [`Solver::solve`] refills values only (structure and solver are kept per\n\
         //! node count) and returns a [`Solution`] in SI.\n\n",
    );
    s.push_str(
        "use runtime::lossless::band::Params;\n\
         use runtime::lossless::drive::{self, DriveError, DriveSettings, NodeData, Time};\n\
         use runtime::lossless::linear::{FormBuf, LinSink, Lins, NodeSel, Slot, VarRef};\n\
         #[allow(unused_imports)] // which of these a mission's templates name varies\n\
         use runtime::lossless::rows::{\n    At, Boundary, GoalKind, GoalTemplate, ItemKind, ItemTemplate, LosslessMission, LowerBound,\n    MassNode, Options, PointMassStates, Relation, Sense, Side, Template,\n};\n\
         #[allow(unused_imports)]\n\
         use runtime::lossless::step::{Grid, Scheme, TimePoint, Window};\n\
         use runtime::lossless::{Engine, MissionFill};\n\
         use runtime::checks::{self, CheckOptions, CheckTemplate, Checkable, Checks};\n\
         use runtime::{ReportStatus, Status};\n\n",
    );
    s.push_str(POINT);
    s.push('\n');
    s.push_str(&inputs_code(ms, p.file_name, p.span_text));
    s.push('\n');
    let (grid, time) = time_code(ms);
    let settings = settings_code(p);
    let _ = write!(
        s,
        r#"/// The time grid (`horizon {{ step | nodes }}`), the time of flight (`time = …`) and the
/// discretization.
pub const GRID: Grid = {grid};
pub const TIME: Time = {time};
pub const SCHEME: Scheme = {scheme};
/// The largest number of entries a generated function writes.
const MAX_ENTRIES: usize = {max_entries};

/// Why a solve gave no solution.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {{
    /// An input is not a finite number (`index` counts its entries, row-major).
    Input {{
        name: &'static str,
        index: usize,
        value: f64,
    }},
    /// The inputs put a parameter or a constraint out of its range (a thrust bound or a mass
    /// that is not positive, say): the lowering's message.
    Lower(String),
    /// The tf search bracket is unusable.
    BadBracket(String),
    /// Every tf tried in `stage` (0-based) is proven infeasible: a checked certificate of the
    /// relaxation, so the mission has no solution there.
    Infeasible {{ stage: usize, tried: Vec<f64> }},
    /// No solution in `stage`, and no proof that there is none (the solver's status at the
    /// last tf it failed on, if it failed).
    NoSolution {{
        stage: usize,
        tried: Vec<f64>,
        status: Option<Status>,
    }},
}}

impl std::fmt::Display for Error {{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {{
        match self {{
            Error::Input {{ name, index, value }} => {{
                write!(f, "input `{{name}}` entry {{index}} is {{value}}, not a finite number")
            }}
            Error::Lower(m) => write!(f, "{{m}}"),
            Error::BadBracket(m) => write!(f, "bad tf search bracket: {{m}}"),
            Error::Infeasible {{ stage, tried }} => write!(
                f,
                "stage {{}}: infeasible at every tf tried ({{}})",
                stage + 1,
                tried.len()
            ),
            Error::NoSolution {{ stage, tried, status }} => write!(
                f,
                "stage {{}}: no solution found and none proven impossible ({{}} tf tried, solver: {{status:?}})",
                stage + 1,
                tried.len()
            ),
        }}
    }}
}}

impl std::error::Error for Error {{}}

impl From<DriveError> for Error {{
    fn from(e: DriveError) -> Error {{
        match e {{
            DriveError::Lower(e) => Error::Lower(e.to_string()),
            DriveError::BadBracket(m) => Error::BadBracket(m),
            DriveError::NoObjective => Error::Lower("the mission has no objective".into()),
            DriveError::NoSolution(n) => {{
                let tried = n.history.iter().map(|h| h.0).collect();
                if n.proven_infeasible() {{
                    Error::Infeasible {{
                        stage: n.stage,
                        tried,
                    }}
                }} else {{
                    Error::NoSolution {{
                        stage: n.stage,
                        tried,
                        status: n.failed.as_ref().map(|f| f.1.status),
                    }}
                }}
            }}
        }}
    }}
}}

/// A solution in SI: the fields of `descent solve --json` and its trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {{
    /// What the solve established, as `descent solve` decides it: `optimal` when the cone
    /// solver's final solve is optimal and the post-solve [`checks`](Solution::checks) hold —
    /// the user's constraints at the nodes in physical units, the model's `der` equations
    /// propagated from every node (RK4, thrust linear between nodes) — and the relaxation
    /// `‖u‖ ≤ σ` is tight at every node; `inaccurate` when one of them fails (the solution is
    /// then no trajectory of the mission: [`Solution::violations`] says why).
    pub status: ReportStatus,
    /// Time of flight, s.
    pub tf: f64,
    pub nodes: usize,
    /// Each lexicographic stage's objective, in the objective's units (SI).
    pub objective: Vec<f64>,
    /// Mass at the last node, kg.
    pub final_mass: f64,
    /// Node times, s.
    pub t: Vec<f64>,
    /// The model's states at every node, node-major ([`N_X`] per node, declaration order).
    pub x: Vec<f64>,
    /// The model's controls at every node, node-major ([`N_U`] per node).
    pub u: Vec<f64>,
    /// Clarabel iterations and cone solves of this call.
    pub iterations: u32,
    pub solves: u32,
    /// The post-solve checks (`runtime::checks`, the code `descent solve` runs): violated
    /// constraints index [`CONSTRAINTS`].
    pub checks: Checks,
    /// The relaxation's gap `(σ − ‖u‖)/σ` at every node, and the nodes where it is loose
    /// (beyond `runtime::checks::TIGHTNESS_TOLERANCE`: there the mass follows `−α σ m`, not the
    /// model's `−α ‖T‖`).
    pub relaxation_gap: Vec<f64>,
    pub loose_nodes: Vec<usize>,
}}

impl Solution {{
    /// Why the status is `inaccurate`, one line each (empty when the checks hold): each
    /// violated constraint by its span text with its worst violation (SI), node and nodes, the
    /// loose relaxation, the dynamics' residual.
    pub fn violations(&self) -> Vec<String> {{
        let mut out = Vec::new();
        for v in &self.checks.violated {{
            out.push(format!(
                "{{}}: violated at node(s) {{:?}} by up to {{:.4e}} (SI) at node {{}}, {{:.1e}} of its magnitude",
                CONSTRAINTS.get(v.constraint).copied().unwrap_or("a constraint"),
                v.nodes,
                v.worst,
                v.worst_node,
                v.worst_relative
            ));
        }}
        if !self.loose_nodes.is_empty() {{
            let worst = self.relaxation_gap.iter().copied().fold(0.0, f64::max);
            out.push(format!(
                "the relaxation ‖u‖ ≤ σ is loose at node(s) {{:?}} (gap up to {{:.1}} %)",
                self.loose_nodes,
                100.0 * worst
            ));
        }}
        if !self.checks.dynamics_hold() {{
            out.push(format!(
                "the model's `der` equations, propagated from each node, miss the next one by up to {{:.1e}} of a state's magnitude (node {{}})",
                self.checks.dynamics_relative,
                self.checks.dynamics_worst.map_or(0, |w| w.1)
            ));
        }}
        out
    }}
}}

/// The mission at one set of inputs: what runtime's lossless engine reads through the seam
/// (`runtime::lossless::rows::LosslessMission`), for driving the engine directly.
pub struct Mission {{
    template: Template,
    p: [f64; N_P],
}}

impl Mission {{
    pub fn new(inputs: &Inputs) -> Result<Mission, Error> {{
        Ok(Mission {{
            template: template(),
            p: inputs.flat()?,
        }})
    }}
}}

/// The solver: runtime's engine, with the program's structure and Clarabel's solver kept for
/// each node count solved (up to `runtime::lossless::KEPT_STRUCTURES`, fewer with
/// [`Solver::keep_structures`]), and the driver's settings.
pub struct Solver {{
    engine: Engine<MissionFill<Mission>>,
    settings: DriveSettings,
    checks: CheckTemplate,
}}

impl Default for Solver {{
    fn default() -> Solver {{
        Solver::new()
    }}
}}

impl Solver {{
    /// The solver at the file's inputs and solver settings (the structure of a node count is
    /// built at the first solve that needs it, and kept: a re-solve whose tf search visits
    /// node counts solved before builds nothing).
    pub fn new() -> Solver {{
        let mut settings = DriveSettings::new(TIME, GRID);
        settings.scheme = SCHEME;
{settings}        let mission = Mission {{
            template: template(),
            p: Inputs::default().flat().unwrap_or([0.0; N_P]),
        }};
        let options = Options {{
            scheme: SCHEME,
            scaling: settings.scaling,
            lower_bound: LowerBound::Taylor,
        }};
        let engine = Engine::new(
            MissionFill::new(mission, GRID, options),
            settings.solver.clone(),
            0.0,
        );
        Solver {{
            engine,
            settings,
            checks: check_template(),
        }}
    }}

    /// Keeps the structures (program and Clarabel solver) of the `n` node counts solved last
    /// (at least one; `runtime::lossless::KEPT_STRUCTURES` by default, ≈ 0.2 MB each at 80
    /// nodes, as `descent solve`). A re-solve whose tf search visits a kept node count refills
    /// it and sets up no solver, and answers as `descent solve` does, bit for bit (its first
    /// use in a solve re-equilibrates Clarabel). Keep as many as `descent solve` does for that:
    /// with fewer, a search that visits more node counts than are kept rebuilds some, and its
    /// answer then agrees with `descent solve`'s to the solver's tolerance only.
    pub fn keep_structures(&mut self, n: usize) {{
        self.engine.keep_structures(n);
    }}

    /// Program structures (and Clarabel solvers) built so far: one per node count the tf
    /// searches visited that was not kept from an earlier solve.
    pub fn structures_built(&self) -> u32 {{
        self.engine.rebuilds
    }}

    /// Solves the mission at `inputs`: runtime's lossless driver (`drive::solve_in`: the tf
    /// search, the lexicographic stages, the inner and outer approximations, the inversion),
    /// the program refilled in place whenever a node count was solved before; then runtime's
    /// post-solve checks (`checks::run`) and the relaxation's tightness, which decide the
    /// status as in `descent solve`.
    pub fn solve(&mut self, inputs: &Inputs) -> Result<Solution, Error> {{
        self.engine.fill.mission.p = inputs.flat()?;
        let out = drive::solve_in(&mut self.engine, &self.settings)?;
        let mission = &self.engine.fill.mission;
        let (tf, nodes) = (out.tf, out.nodes);
        let mut x = Vec::with_capacity(nodes * N_X);
        let mut u = Vec::with_capacity(nodes * N_U);
        for k in 0..nodes {{
            let (s, c) = model_node(&out.data, k);
            x.extend_from_slice(&s);
            u.extend_from_slice(&c);
        }}
        let relaxation_gap = checks::relaxation_gap(&out.data);
        let loose_nodes = checks::loose_nodes(&relaxation_gap);
        let on = OnTrajectory {{
            p: &mission.p,
            template: &self.checks,
            trajectory: checks::Trajectory {{
                t: &out.data.t,
                tf,
                x: &x,
                u: &u,
            }},
        }};
        let checks = checks::run(&on, &CheckOptions::LOSSLESS);
        let status = if checks.lossless_holds(&loose_nodes) {{
            ReportStatus::from(out.run.status)
        }} else {{
            ReportStatus::Inaccurate
        }};
        Ok(Solution {{
            status,
            tf,
            nodes,
            objective: (0..GOALS.len().max(1))
                .map(|j| mission.goal_value(j, &out.data, tf).unwrap_or(f64::NAN))
                .collect(),
            final_mass: out.data.m.last().copied().unwrap_or(f64::NAN),
            t: out.data.t,
            x,
            u,
            iterations: out.counters.iterations,
            solves: out.counters.solves,
            checks,
            relaxation_gap,
            loose_nodes,
        }})
    }}
}}

"#,
        scheme = p.scheme,
        max_entries = p.max_entries.max(1),
    );
    s.push_str(PROBE);
    s.push('\n');
    s.push_str(&p.generated.code);
    s.push('\n');
    s.push_str(p.checks);
    s
}

/// What `descent solve` gave at the file's inputs when the crate was emitted: the emitted
/// tests' expectation (the in-process solve reads the IR, the crate its generated code).
#[derive(Debug, Clone, PartialEq)]
pub enum Recorded {
    Solved {
        /// The status as `descent solve` decided it (`Optimal`, `Inaccurate`, …).
        status: runtime::ReportStatus,
        tf: f64,
        nodes: usize,
        objective: Vec<f64>,
        /// The constraints its checks found violated, and the nodes where the relaxation
        /// is loose.
        violated: Vec<usize>,
        loose_nodes: Vec<usize>,
    },
    Infeasible,
    NoSolution,
    /// The inputs do not make a program (a parameter out of range).
    Input,
}

/// The crate's name as a Rust path (`fig7-solver` → `fig7_solver`).
pub fn ident(name: &str) -> String {
    name.replace('-', "_")
}

pub(super) fn list(xs: &[f64]) -> String {
    xs.iter()
        .map(|&x| literal(x))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn readme(p: &Parts) -> String {
    let ms = p.mission;
    let mut s = format!(
        "# {name}\n\nA standalone solver of the mission `{mission}` of `{file}`, emitted by `descent emit`\n(emit again rather than edit). It depends on `descent-runtime` and `clarabel` only: no\nparser, checker or compiler at run time.\n\n",
        name = p.crate_name,
        mission = ms.name,
        file = p.file_name
    );
    if let Some(doc) = &ms.doc {
        let _ = writeln!(s, "{}\n", doc.trim());
    }
    s.push_str("## What it solves\n\n");
    for o in &ms.objectives {
        let _ = writeln!(s, "- objective: `{}`", (p.span_text)(o.span));
    }
    for c in &ms.constraints {
        let _ = writeln!(s, "- constraint: `{}`", (p.span_text)(c.span));
    }
    let time = match ms.horizon.time {
        TimeOfFlight::Fixed(tf) => format!("fixed at {tf} s"),
        TimeOfFlight::Search { lo, hi } => {
            format!("searched in [{lo} s, {hi} s] (golden section)")
        }
        TimeOfFlight::Free { guess, .. } => format!("free (guess {guess} s)"),
    };
    let grid = match ms.horizon.grid {
        Grid::Step(step) => format!("a node every {step} s"),
        Grid::Nodes(n) => format!("{n} nodes"),
    };
    let _ = writeln!(
        s,
        "\nBy lossless convexification (Açıkmeşe & Ploen 2007): the time of flight {time}, {grid};\n\
         each solve is `descent-runtime`'s lossless driver, the code `descent solve` runs, over\n\
         this crate's generated functions (the mission's expressions as straight-line Rust).\n\n\
         After each solve, `descent-runtime`'s post-solve checks (the ones `descent solve` runs)\n\
         decide the status: the constraints at the nodes in physical units, the model's `der`\n\
         equations propagated by RK4 from every node, and the relaxation's tightness. When one\n\
         fails the status is `inaccurate` and `Solution::violations()` says what.\n"
    );
    s.push_str("## Inputs (SI)\n\n| field | unit | default |\n|---|---|---|\n");
    for input in &ms.inputs {
        let _ = writeln!(
            s,
            "| `{}` | {} | `{}` |",
            field(&input.name),
            unit(input.dim),
            input_value(input.value.shape, &input.value.data).replace("_f64", "")
        );
    }
    if ms.inputs.is_empty() {
        s.push_str("| (none) | | |\n");
    }
    let krate = ident(p.crate_name);
    let _ = writeln!(
        s,
        "\n## Use\n\n```rust\nlet mut solver = {krate}::Solver::new(); // once: the structure is kept\nlet inputs = {krate}::Inputs::default(); // the file's values; set fields to change them\nmatch solver.solve(&inputs) {{\n    Ok(s) => println!(\"tf {{}} s, objective {{:?}}, final mass {{}} kg\", s.tf, s.objective, s.final_mass),\n    Err(e) => eprintln!(\"no solution: {{e}}\"),\n}}\n```\n\n\
         `Solution` holds the status, tf, each stage's objective, the final mass and the\n\
         trajectory (`t`, states `x` and controls `u` node-major, in the model's declaration\n\
         order, SI). A re-solve refills the cone program's values in place (one structure per\n\
         node count). `Error` says why there is no solution: an input that is not a finite\n\
         number, inputs that put a parameter out of its range, a proven infeasible time of\n\
         flight, or no solution without a proof.\n\n\
         `cargo test` checks the solve at the file's inputs against `descent solve`'s answer\n\
         recorded at emit time.\n"
    );
    s
}

pub fn tests_rs(p: &Parts, recorded: &Recorded) -> String {
    let krate = ident(p.crate_name);
    let mut s = format!(
        "//! The emitted solver at the file's inputs against what `descent solve` (the compiler's\n\
         //! in-process solve, which reads the IR where this crate runs generated code) gave when\n\
         //! the crate was emitted, and its bad-input path.\n\n\
         use {krate}::{{Error, Inputs, Solver}};\n\n"
    );
    match recorded {
        Recorded::Solved {
            status,
            tf,
            nodes,
            objective,
            violated,
            loose_nodes,
        } => {
            let _ = writeln!(
                s,
                "#[test]\nfn solves_the_files_inputs_as_descent_solve_did() {{\n    let mut solver = Solver::new();\n    let s = solver.solve(&Inputs::default()).expect(\"a solution\");\n    // `descent solve` at emit: tf {tf} s, {nodes} nodes, objective {objective:?}. The same\n    // driver on the same program: 1e-8 relative (the equivalence harness's tolerance).\n    assert_eq!(s.nodes, {nodes});\n    assert!((s.tf - {tf_lit}).abs() <= 1e-9 * {tf_lit}, \"tf {{}}\", s.tf);\n    let want = [{want}];\n    assert_eq!(s.objective.len(), want.len());\n    for (got, want) in s.objective.iter().zip(want) {{\n        assert!(\n            (got - want).abs() <= 1e-8 * want.abs().max(1.0),\n            \"objective {{got}} vs {{want}}\"\n        );\n    }}\n    // A re-solve refills the same program: the same answer.\n    let again = solver.solve(&Inputs::default()).expect(\"a solution\");\n    assert_eq!(again.tf, s.tf);\n    for (a, b) in again.objective.iter().zip(&s.objective) {{\n        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), \"{{a}} vs {{b}}\");\n    }}\n}}\n",
                tf_lit = literal(*tf),
                want = list(objective),
            );
            let status_word = format!("{status:?}");
            let _ = writeln!(
                s,
                "\n#[test]\nfn its_status_and_what_is_violated_are_descent_solves() {{\n    let s = Solver::new().solve(&Inputs::default()).expect(\"a solution\");\n    // `descent solve` at emit: status {word}, constraints violated {violated:?} (indices into\n    // `CONSTRAINTS`), relaxation loose at nodes {loose_nodes:?}.\n    let why = s.violations();\n    assert_eq!(s.status, runtime::ReportStatus::{status_word}, \"{{why:#?}}\");\n    let violated: Vec<usize> = s.checks.violated.iter().map(|v| v.constraint).collect();\n    let want: &[usize] = &{violated:?};\n    assert_eq!(violated, want, \"{{why:#?}}\");\n    let want: &[usize] = &{loose_nodes:?};\n    assert_eq!(s.loose_nodes, want, \"{{why:#?}}\");\n    assert_eq!(why.is_empty(), s.status != runtime::ReportStatus::Inaccurate, \"{{why:#?}}\");\n}}",
                word = status_word.to_lowercase(),
            );
        }
        Recorded::Infeasible => s.push_str(
            "#[test]\nfn is_infeasible_at_the_files_inputs_as_descent_solve_said() {\n    let mut solver = Solver::new();\n    let r = solver.solve(&Inputs::default());\n    assert!(matches!(r, Err(Error::Infeasible { .. })), \"{r:?}\");\n}\n",
        ),
        Recorded::NoSolution => s.push_str(
            "#[test]\nfn finds_no_solution_at_the_files_inputs_as_descent_solve_did() {\n    let mut solver = Solver::new();\n    let r = solver.solve(&Inputs::default());\n    assert!(matches!(r, Err(Error::NoSolution { .. })), \"{r:?}\");\n}\n",
        ),
        Recorded::Input => s.push_str(
            "#[test]\nfn refuses_the_files_inputs_as_descent_solve_did() {\n    let mut solver = Solver::new();\n    let r = solver.solve(&Inputs::default());\n    assert!(matches!(r, Err(Error::Lower(_))), \"{r:?}\");\n}\n",
        ),
    }
    if let Some(input) = p.mission.inputs.first() {
        let f = field(&input.name);
        let target = match input.value.shape {
            Shape::Scalar => format!("inputs.{f}"),
            Shape::Vector(_) => format!("inputs.{f}[0]"),
            Shape::Matrix(..) => format!("inputs.{f}[0][0]"),
        };
        let _ = writeln!(
            s,
            "\n#[test]\nfn an_input_that_is_not_a_number_is_an_error_not_a_panic() {{\n    let mut solver = Solver::new();\n    let mut inputs = Inputs::default();\n    {target} = f64::NAN;\n    match solver.solve(&inputs) {{\n        Err(Error::Input {{ name, index, .. }}) => {{\n            assert_eq!(name, {name:?});\n            assert_eq!(index, 0);\n        }}\n        other => panic!(\"expected an input error, got {{other:?}}\"),\n    }}\n}}",
            name = input.name
        );
    }
    s
}

/// `examples/solve_lines.rs`: one solve per line of stdin (the inputs' entries, flat), one
/// result line each, on one solver (re-solves refill it): the equivalence harness's side of
/// the crate, and a template for batch use.
pub fn solve_lines_rs(p: &Parts) -> String {
    let krate = ident(p.crate_name);
    format!(
        "//! One solve per line of stdin: the inputs' entries, flat in declaration order\n\
         //! (whitespace-separated numbers). One line per solve on stdout: `solved STATUS TF NODES\n\
         //! | objective… | x… | u…`, `infeasible`, `no_solution`, `error MESSAGE` or `bad_line`,\n\
         //! numbers as Rust prints them (they read back exactly). All solves share one solver.\n\n\
         use std::io::{{BufRead, Write}};\n\n\
         use {krate}::{{Error, Inputs, Solver}};\n\n\
         fn join(xs: &[f64]) -> String {{\n    xs.iter().map(|x| format!(\"{{x:?}}\")).collect::<Vec<_>>().join(\" \")\n}}\n\n\
         fn main() {{\n    let mut solver = Solver::new();\n    let stdout = std::io::stdout();\n    let mut out = stdout.lock();\n    for line in std::io::stdin().lock().lines() {{\n        let Ok(line) = line else {{ break }};\n        let values: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse).collect();\n        let Some(inputs) = values.ok().and_then(|v| Inputs::from_flat(&v)) else {{\n            let _ = writeln!(out, \"bad_line\");\n            continue;\n        }};\n        let text = match solver.solve(&inputs) {{\n            Ok(s) => format!(\n                \"solved {{:?}} {{:?}} {{}} | {{}} | {{}} | {{}}\",\n                s.status,\n                s.tf,\n                s.nodes,\n                join(&s.objective),\n                join(&s.x),\n                join(&s.u)\n            ),\n            Err(Error::Infeasible {{ .. }}) => \"infeasible\".to_string(),\n            Err(Error::NoSolution {{ .. }}) => \"no_solution\".to_string(),\n            Err(e) => format!(\"error {{e}}\"),\n        }};\n        if writeln!(out, \"{{text}}\").is_err() {{\n            break;\n        }}\n    }}\n}}\n"
    )
}

/// `other.… *= 1.01;`: the first entry of the first input moved by 1 %, a nearby set of
/// inputs (`other` is the file's).
fn nearby_code(p: &Parts) -> String {
    match p
        .mission
        .inputs
        .first()
        .map(|i| (field(&i.name), i.value.shape))
    {
        Some((f, Shape::Scalar)) => format!("other.{f} *= 1.01;"),
        Some((f, Shape::Vector(_))) => format!("other.{f}[0] *= 1.01;"),
        Some((f, Shape::Matrix(..))) => format!("other.{f}[0][0] *= 1.01;"),
        None => String::new(),
    }
}

/// `tests/alloc.rs`: a refill allocates nothing, counted; what a whole solve allocates, shown.
pub fn alloc_rs(p: &Parts) -> String {
    let counting = super::support::COUNTING_ALLOCATOR;
    let krate = ident(p.crate_name);
    let second = nearby_code(p);
    format!(
        r#"//! What a solve allocates, counted by a global allocator on this thread. The structure
//! (pattern, cones, the emission's storage) is built once per node count; a refill at new
//! inputs or a new tf writes values into the program and that storage in place
//! (`rows::fill_into`: the generated seam writes its forms into the engine's buffers), and
//! allocates nothing. A whole `Solver::solve` does allocate: the structures of node counts it has
//! not kept from an earlier solve, Clarabel's solve and the solution it hands back, and the
//! driver's per-solve results (trajectories, the tf search's record).

use std::alloc::{{GlobalAlloc, Layout, System}};
use std::cell::Cell;

use runtime::lossless::rows::{{self, LowerBound, Options}};
use runtime::lossless::step::node_count;
use runtime::lossless::{{Approximation, Request}};
use {krate}::{{Inputs, Mission, Solver, GRID, SCHEME}};

{counting}
fn counted<T>(f: impl FnOnce() -> T) -> (T, u64) {{
    let before = ALLOCATIONS.with(Cell::get);
    let out = f();
    (out, ALLOCATIONS.with(Cell::get) - before)
}}

#[test]
fn a_refill_at_new_inputs_or_a_new_tf_allocates_nothing() {{
    let tf = match {krate}::TIME {{
        runtime::lossless::drive::Time::Fixed(tf) => tf,
        runtime::lossless::drive::Time::Search {{ lo, hi }} => 0.5 * (lo + hi),
    }};
    let nodes = node_count(GRID, tf);
    let options = Options {{
        scheme: SCHEME,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    }};
    let request = |tf: f64, approximation| Request {{
        tf,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation,
    }};
    let inner = Approximation::Inner {{ centre: None }};
    let first = Mission::new(&Inputs::default()).expect("the file's inputs");
    let ((structure, mut filled), built) =
        counted(|| rows::Structure::build_filled(&first, nodes, options, &request(tf, inner)).expect("a program"));
    assert!(built > 0, "the counter counts: a build allocates");
    let pattern = (
        filled.program.a.colptr.clone(),
        filled.program.a.rowval.clone(),
        filled.program.cones.clone(),
    );
    #[allow(unused_mut)]
    let mut other = Inputs::default();
    {second}
    let second = Mission::new(&other).expect("inputs");
    for (what, mission, r) in [
        ("the file's inputs", &first, request(tf, inner)),
        ("other inputs", &second, request(tf, inner)),
        ("another tf", &first, request(tf * 1.02, inner)),
        ("the outer approximation", &second, request(tf, Approximation::Outer)),
    ] {{
        let (r, allocations) = counted(|| rows::fill_into(&structure, mission, &r, &mut filled));
        r.expect("refills");
        assert_eq!(allocations, 0, "a refill at {{what}} allocated");
    }}
    assert_eq!(
        (
            filled.program.a.colptr.clone(),
            filled.program.a.rowval.clone(),
            filled.program.cones.clone()
        ),
        pattern,
        "values only: the structure is the one built"
    );
}}

#[test]
fn what_a_whole_solve_allocates() {{
    // Kept for every node count the tf search visits (up to KEPT_STRUCTURES, the default): the
    // first solve builds one per node count, a re-solve at the same inputs visits the same
    // node counts and builds none; what it still allocates is Clarabel's and the driver's
    // results (trajectories, the tf search's record).
    let mut solver = Solver::new();
    let (first, at_first) = counted(|| solver.solve(&Inputs::default()));
    let first = first.expect("a solution");
    let built = solver.structures_built();
    assert!(built > 0, "the first solve builds its programs");
    let (again, at_again) = counted(|| solver.solve(&Inputs::default()));
    let again = again.expect("a solution");
    assert_eq!(solver.structures_built(), built, "the re-solve refilled kept structures only");
    // Refilled solvers are re-equilibrated: the first answer, bit for bit.
    assert_eq!(again.objective, first.objective);
    assert_eq!(again.x, first.x);
    assert_eq!(again.u, first.u);
    assert!(
        at_again < at_first,
        "a re-solve without builds allocates less than the first solve: {{at_again}} vs {{at_first}}"
    );
    eprintln!(
        "allocations: first solve {{at_first}} ({{built}} structures built), re-solve {{at_again}} (none built; {{}} cone solves, {{:.1}} per cone solve)",
        again.solves,
        at_again as f64 / f64::from(again.solves.max(1))
    );
}}
"#
    )
}

/// `benches/resolve.rs` (`descent emit --bench`): the re-solve at a new input against its floor,
/// a bare Clarabel solve of the same programs, with setup, fill and solve apart.
pub fn bench_rs(p: &Parts) -> String {
    let krate = ident(p.crate_name);
    let second = nearby_code(p);
    let settings = settings_code(p);
    format!(
        r#"//! The re-solve at a new input against its floor (`descent emit --bench`; docs/performance.md
//! of descent): at the optimum's tf and node count for the file's inputs, alternately at the
//! file's inputs and at a nearby set (the first input's first entry × 1.01),
//! - setup, paid once per node count: the structure and its first fill, Clarabel's setup;
//! - fill: `rows::fill_into` (the generated seam's values into the program), `Solver::update`
//!   (Clarabel's data update) and `Solver::reequilibrate` (the update with a new Ruiz
//!   equilibration, what a kept structure's refill takes);
//! - the floor: a bare Clarabel `solve()` of the same two programs, each on a solver set up
//!   for it (nothing copied out);
//! - the re-solve: `Engine::run`, what `Solver::solve` does at its first cone solve on a kept
//!   node count (fill, `Solver::reequilibrate`, Clarabel's solve, the solution copied out and
//!   unscaled), and at a later one within the same solve (fill, `Solver::update`, …);
//! - and the whole `Solver::solve` (the tf search and stages: several cone solves).
//!
//! Run: `cargo bench --bench resolve`.

use std::hint::black_box;
use std::time::Duration;

use clarabel::solver::IPSolver as _;
use criterion::{{criterion_group, criterion_main, Criterion}};
use runtime::lossless::drive::DriveSettings;
use runtime::lossless::rows::{{self, LowerBound, Options}};
use runtime::lossless::{{Approximation, Engine, MissionFill, Request}};
use runtime::Solver as ConeSolver;
use {krate}::{{Inputs, Mission, Solver, GRID, SCHEME, TIME}};

fn resolve(c: &mut Criterion) {{
    #[allow(unused_mut)]
    let mut other = Inputs::default();
    {second}
    let inputs = [Inputs::default(), other];
    let mut settings = DriveSettings::new(TIME, GRID);
    settings.scheme = SCHEME;
{settings}    let mut solver = Solver::new();
    let at = solver.solve(&inputs[0]).expect("the file's inputs solve");
    let (tf, nodes) = (at.tf, at.nodes);
    let options = Options {{
        scheme: SCHEME,
        scaling: settings.scaling,
        lower_bound: LowerBound::Taylor,
    }};
    let request = Request {{
        tf,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation: Approximation::Inner {{ centre: None }},
    }};
    let missions = [
        Mission::new(&inputs[0]).expect("inputs"),
        Mission::new(&inputs[1]).expect("inputs"),
    ];
    let (structure, mut filled) =
        rows::Structure::build_filled(&missions[0], nodes, options, &request).expect("builds");
    let programs = [0, 1].map(|k| {{
        rows::fill_into(&structure, &missions[k], &request, &mut filled).expect("refills");
        filled.program.clone()
    }});
    let mut bare = programs
        .clone()
        .map(|p| ConeSolver::new(&p, &settings.solver).expect("Clarabel sets up"));
    let iterations = bare.each_mut().map(|s| {{
        s.clarabel().solve();
        s.clarabel().solution.iterations
    }});
    eprintln!(
        "tf {{tf}} s, {{nodes}} nodes: {{}} variables, {{}} rows; Clarabel iterations {{iterations:?}}",
        structure.n, structure.m
    );

    let mut g = c.benchmark_group("resolve");
    g.sample_size(20).measurement_time(Duration::from_secs(4));
    g.bench_function("setup: structure + first fill", |b| {{
        b.iter(|| rows::Structure::build_filled(&missions[0], nodes, options, &request))
    }});
    g.bench_function("setup: Clarabel", |b| {{
        b.iter(|| ConeSolver::new(&programs[0], &settings.solver).map(|_| ()))
    }});
    let mut k = 0;
    g.bench_function("fill: rows::fill_into", |b| {{
        b.iter(|| {{
            k ^= 1;
            rows::fill_into(&structure, &missions[k], &request, &mut filled)
        }})
    }});
    let mut cone = ConeSolver::new(&programs[0], &settings.solver).expect("Clarabel sets up");
    g.bench_function("fill: Solver::update", |b| {{
        b.iter(|| {{
            k ^= 1;
            cone.update(&programs[k])
        }})
    }});
    g.bench_function("fill: Solver::reequilibrate", |b| {{
        b.iter(|| {{
            k ^= 1;
            cone.reequilibrate(&programs[k])
        }})
    }});
    g.bench_function("floor: bare Clarabel solve", |b| {{
        b.iter(|| {{
            k ^= 1;
            bare[k].clarabel().solve();
            black_box(bare[k].clarabel().solution.obj_val)
        }})
    }});
    let mut spare = Mission::new(&inputs[1]).expect("inputs");
    let mut engine = Engine::new(
        MissionFill::new(Mission::new(&inputs[0]).expect("inputs"), GRID, options),
        settings.solver.clone(),
        0.0,
    );
    engine.run(&request).expect("builds and solves");
    g.bench_function("re-solve at a new input: Engine::run", |b| {{
        b.iter(|| {{
            std::mem::swap(&mut engine.fill.mission, &mut spare);
            // A new solve: the kept solver is re-equilibrated at its first use.
            engine.begin_solve();
            engine.run(&request).map(|r| r.iterations)
        }})
    }});
    g.bench_function("a later cone solve within a solve: Engine::run", |b| {{
        b.iter(|| {{
            std::mem::swap(&mut engine.fill.mission, &mut spare);
            engine.run(&request).map(|r| r.iterations)
        }})
    }});
    assert_eq!(engine.rebuilds, 1, "every re-solve refilled the structure built once");
    g.bench_function("whole Solver::solve at a new input", |b| {{
        b.iter(|| {{
            k ^= 1;
            solver.solve(&inputs[k]).map(|s| s.solves)
        }})
    }});
    g.finish();
}}

criterion_group!(benches, resolve);
criterion_main!(benches);
"#
    )
}
