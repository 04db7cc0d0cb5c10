//! An emitted lossless crate's files: `Cargo.toml`, `src/lib.rs` (the inputs, the generated
//! seam of [`super::lossless`] with [`super::support`]'s probing, the solver and its
//! solution), `README.md` and `tests/`.

use std::fmt::Write as _;

use runtime::lossless::rows::{LowerBound, Template};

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
    pub template: &'a Template,
    pub generated: &'a Generated,
    pub span_text: SpanText<'a>,
    pub scheme: String,
    pub lower_bound: LowerBound,
    /// Solver settings of the file, `(name, value)`, checked by the compiler.
    pub settings: &'a [(String, f64)],
    /// The largest number of entries a generated function writes.
    pub max_entries: usize,
}

pub fn cargo_toml(p: &Parts) -> String {
    let runtime = match p.runtime {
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
         \n\
         # A workspace of its own: the crate may be emitted inside another workspace's tree.\n\
         [workspace]\n",
        file = p.file_name,
        mission = p.mission.name,
        name = p.crate_name,
    )
}

/// Rust's type for an input of this shape.
fn input_type(s: Shape) -> String {
    match s {
        Shape::Scalar => "f64".into(),
        Shape::Vector(n) => format!("[f64; {n}]"),
        Shape::Matrix(r, c) => format!("[[f64; {c}]; {r}]"),
    }
}

fn input_value(s: Shape, data: &[f64]) -> String {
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
fn field(name: &str) -> String {
    const KEYWORDS: &[&str] = &[
        "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn",
        "for", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref",
        "return", "static", "struct", "trait", "true", "type", "unsafe", "use", "where",
        "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
        "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
    ];
    if KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

fn unit(d: crate::ir::Dim) -> String {
    let u = crate::solve::unit_text(d);
    if u.is_empty() {
        "dimensionless".into()
    } else {
        u
    }
}

fn inputs_code(p: &Parts) -> String {
    let ms = p.mission;
    let mut fields = String::new();
    let mut defaults = String::new();
    let mut flat = String::new();
    let mut names = String::new();
    for input in &ms.inputs {
        let f = field(&input.name);
        let _ = writeln!(
            fields,
            "    /// `input {}`, {} ({}).\n    pub {f}: {},",
            input.name,
            unit(input.dim),
            (p.span_text)(input.span),
            input_type(input.value.shape)
        );
        let _ = writeln!(
            defaults,
            "            {f}: {},",
            input_value(input.value.shape, &input.value.data)
        );
        let entries = match input.value.shape {
            Shape::Scalar => format!("[self.{f}]"),
            Shape::Vector(_) => format!("self.{f}"),
            Shape::Matrix(..) => format!("self.{f}.concat()"),
        };
        let _ = writeln!(
            flat,
            "        for x in {entries} {{\n            out.push(x);\n        }}"
        );
        let n = input.value.shape.len();
        let _ = writeln!(names, "            (\"{}\", {n}),", input.name);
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
         impl Inputs {{\n    /// Flat, in declaration order; a value that is not a finite number is an error.\n    fn flat(&self) -> Result<[f64; N_P], Error> {{\n{flat_body}    }}\n}}\n",
        file = p.file_name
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
            format!("Time::Search {{ lo: {}, hi: {} }}", literal(lo), literal(hi))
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
         use runtime::lossless::linear::{Form, Lin, NodeSel, Slot, VarRef};\n\
         use runtime::lossless::rows::{\n    At, Boundary, GoalKind, GoalTemplate, ItemKind, ItemTemplate, LosslessMission, LowerBound,\n    LowerError, MassNode, Options, PointMassStates, Relation, Sense, Side, Template, PER_NODE,\n};\n\
         use runtime::lossless::step::{node_time, Grid, Scheme, TimePoint, Window};\n\
         use runtime::lossless::{Engine, MissionFill, Verdict};\n\
         use runtime::{ReportStatus, Settings, Status};\n\n",
    );
    s.push_str(POINT);
    s.push('\n');
    s.push_str(&inputs_code(p));
    s.push('\n');
    let (grid, time) = time_code(ms);
    let mut settings = String::new();
    for (k, v) in p.settings {
        let _ = writeln!(
            settings,
            "        // The file's `solver {{ {k} = {v} }}` (checked by `descent emit`).\n        let _ = settings.apply({k:?}, {});",
            literal(*v)
        );
    }
    let lower = match p.lower_bound {
        LowerBound::Taylor => "LowerBound::Taylor",
        LowerBound::Exponential => "LowerBound::Exponential",
    };
    let _ = write!(
        s,
        r#"/// The time grid (`horizon {{ step | nodes }}`) and the time of flight (`time = …`).
const GRID: Grid = {grid};
const TIME: Time = {time};
/// The discretization and the form of the lower thrust bound.
const OPTIONS: Options = Options {{
    scheme: {scheme},
    scaling: true,
    lower_bound: {lower},
}};
/// The largest number of entries a generated function writes.
const MAX_ENTRIES: usize = {max_entries};

enum Time {{
    Fixed(f64),
    #[allow(dead_code)]
    Search {{ lo: f64, hi: f64 }},
}}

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
    /// The time of flight is proven infeasible at these inputs.
    Infeasible {{ tf: f64 }},
    /// No solution, and no proof that there is none (the solver's status).
    NoSolution {{ tf: f64, status: Status }},
}}

impl std::fmt::Display for Error {{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {{
        match self {{
            Error::Input {{ name, index, value }} => {{
                write!(f, "input `{{name}}` entry {{index}} is {{value}}, not a finite number")
            }}
            Error::Lower(m) => write!(f, "{{m}}"),
            Error::Infeasible {{ tf }} => write!(f, "infeasible at tf = {{tf}} s"),
            Error::NoSolution {{ tf, status }} => {{
                write!(f, "no solution at tf = {{tf}} s (solver: {{status:?}})")
            }}
        }}
    }}
}}

impl std::error::Error for Error {{}}

impl From<LowerError> for Error {{
    fn from(e: LowerError) -> Error {{
        Error::Lower(e.to_string())
    }}
}}

/// A solution in SI: the fields of `descent solve --json` and its trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {{
    pub status: ReportStatus,
    /// Time of flight, s.
    pub tf: f64,
    pub nodes: usize,
    /// Each lexicographic stage's objective, in the objective's units.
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
}}

/// The mission at one set of inputs: what runtime's lossless engine reads through the seam
/// (`runtime::lossless::rows::LosslessMission`).
pub struct Mission {{
    template: Template,
    p: [f64; N_P],
}}

/// The solver: the engine with the program's structure and Clarabel's solver kept per node
/// count; a solve refills values only.
pub struct Solver {{
    engine: Engine<MissionFill<Mission>>,
}}

impl Default for Solver {{
    fn default() -> Solver {{
        Solver::new()
    }}
}}

impl Solver {{
    /// The solver at the file's inputs and solver settings (nothing solved yet).
    pub fn new() -> Solver {{
        let mut settings = Settings {{
            iterative_refinement_enable: false,
            ..Settings::default()
        }};
{settings}        let p = Inputs::default().flat().unwrap_or([0.0; N_P]);
        let mission = Mission {{
            template: template(),
            p,
        }};
        Solver {{
            engine: Engine::new(MissionFill::new(mission, GRID, OPTIONS), settings, 0.0),
        }}
    }}

    /// Solves the mission at `inputs`.
    pub fn solve(&mut self, inputs: &Inputs) -> Result<Solution, Error> {{
        self.engine.fill.mission.p = inputs.flat()?;
        let (iterations, solves) = (self.engine.iterations, self.engine.solves);
        let mut solution = match TIME {{
            Time::Fixed(tf) => self.solve_at(tf)?,
            Time::Search {{ lo, hi }} => self.search(lo, hi)?,
        }};
        solution.iterations = self.engine.iterations - iterations;
        solution.solves = self.engine.solves - solves;
        Ok(solution)
    }}
"#,
        scheme = p.scheme,
        max_entries = p.max_entries.max(1),
    );
    s.push_str(DRIVE);
    s.push_str("}\n\n");
    s.push_str(PROBE);
    s.push('\n');
    s.push_str(&p.generated.code);
    s
}

/// The solve at one tf and the solution's inversion (`m = e^z`, `T = u·m`).
const DRIVE: &str = r#"
    /// Everything one tf establishes (runtime's `Engine::evaluate`), then at a solution the
    /// outer bound and the re-centred tangent (`Engine::refine`), as `descent solve` does at
    /// its chosen tf.
    fn solve_at(&mut self, tf: f64) -> Result<Solution, Error> {
        let nodes = runtime::lossless::step::node_count(GRID, tf);
        let first = self.engine.evaluate(tf, 0, &[], false)?;
        match first.verdict {
            Verdict::Solved => {}
            Verdict::Infeasible => return Err(Error::Infeasible { tf }),
            _ => {
                return Err(Error::NoSolution {
                    tf,
                    status: first.status,
                })
            }
        }
        let p = self.engine.fill.mission.p;
        let value = |r: &runtime::lossless::Run<Params>| signed_objective(&r.x, nodes, tf, 0, &p);
        let (run, _, _) = self.engine.refine(tf, 0, &[], first, value)?;
        Ok(solution(&run.x, run.status, nodes, tf, &p))
    }

    /// The tf search is runtime's driver's (not in this build): the lower end of the bracket.
    fn search(&mut self, lo: f64, hi: f64) -> Result<Solution, Error> {
        let _ = hi;
        self.solve_at(lo)
    }
"#;
