//! The typed, SI-normalized mission IR: what `check` produces and convexification consumes.
//!
//! Terminology:
//! - Every value is in SI after checking (`27 deg` is 0.4712…, `3.1 kN` is 3100). Dimensions are
//!   kept on variables and nodes for scaling and reporting, never needed for arithmetic.
//! - Expressions form a hash-consed DAG in an [`ExprArena`]: the same subexpression is one node.
//!   Model params are substituted by what the mission binds them to (constants or inputs); `let`s
//!   and `def`s are inlined; record fields and `const`s are folded to [`Node::Const`].
//! - A [`Constraint`] is a relation between two expressions plus *where* it holds: at the first
//!   node, at the last node, or at every node of a time window.
//!
//! Architecture invariant: the IR has no spans inside the DAG; constraints, objectives, variables
//! and outputs carry the spans that diagnostics and the row map need.

use std::sync::Arc;

use dsl::Span;

// ---------------------------------------------------------------------------------------------
// Shapes, dimensions, values

/// Shape of a value. `quat` is `Vector(4)` (scalar first), `mat3` is `Matrix(3, 3)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shape {
    Scalar,
    Vector(usize),
    Matrix(usize, usize),
}

impl Shape {
    /// Number of scalar entries.
    pub fn len(self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Vector(n) => n,
            Shape::Matrix(r, c) => r.saturating_mul(c),
        }
    }

    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
}

/// Physical dimension as integer exponents of length, mass and time (angles are dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Dim {
    pub length: i8,
    pub mass: i8,
    pub time: i8,
}

impl Dim {
    pub const NONE: Dim = Dim {
        length: 0,
        mass: 0,
        time: 0,
    };
}

/// A constant value: row-major data of the given shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    pub shape: Shape,
    pub data: Vec<f64>,
}

impl Tensor {
    pub fn scalar(value: f64) -> Tensor {
        Tensor {
            shape: Shape::Scalar,
            data: vec![value],
        }
    }

    pub fn vector(data: Vec<f64>) -> Tensor {
        Tensor {
            shape: Shape::Vector(data.len()),
            data,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The expression DAG

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(pub u32);

#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// A constant (SI). Hash-consed by bit pattern.
    Const(Tensor),
    /// A run-time input of the mission (index into [`Mission::inputs`]): may change between
    /// solves (`--set`, emitted solvers, Monte Carlo) without recompiling.
    Input(usize),
    /// State `i` of the mission's model at the current node (index into [`Model::states`]).
    State(usize),
    /// Control `i` of the model at the current node (index into [`Model::controls`]).
    Control(usize),
    /// `t`: time since start.
    Time,
    /// `tf`: time of flight (a decision variable under free final time).
    FinalTime,
    /// `tau`: normalized time `t / tf` in 0..1.
    NormalizedTime,
    Unary(UnaryOp, ExprId),
    Binary(BinaryOp, ExprId, ExprId),
    /// Selected components of a vector: `.x` is `[0]`, `.xy` is `[0, 1]`, `v[2]` is `[2]`.
    /// A single index gives a scalar; several give a vector.
    Select(ExprId, Vec<usize>),
    /// A vector built from scalars (or a matrix from row vectors): `[a, b, c]`.
    Stack(Vec<ExprId>),
    /// `initial(e)`: `e` at the first node.
    Initial(ExprId),
    /// `final(e)`: `e` at the last node.
    Final(ExprId),
    /// `integral(e)`: `e` integrated over the horizon.
    Integral(ExprId),
    /// `rate(e)`: difference of `e` between consecutive nodes over Δt (successive issue).
    Rate(ExprId),
    /// A `table` item called with a scalar argument: its value there (clamped outside the
    /// keys). The table travels with the node, so any arena can evaluate it.
    Table(Arc<Table>, ExprId),
}

/// A checked `table` item: keys and values in SI, and the type of a value.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub name: String,
    /// Keys, rows and interpolation (`width` = the number of entries of one value).
    pub data: runtime::table::Table,
    /// Shape of one value (`vec3` for `-> vec3[m/s]`).
    pub shape: Shape,
    pub dim: Dim,
    /// Dimension of the argument (`h: m`).
    pub arg_dim: Dim,
}

impl Table {
    /// The value at `x` (SI), entry by entry.
    pub fn eval(&self, x: f64) -> Tensor {
        Tensor {
            shape: self.shape,
            data: (0..self.data.width())
                .map(|c| self.data.value(c, x))
                .collect(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    Neg,
    Norm,
    Abs,
    Sqrt,
    Exp,
    Ln,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    /// `transpose(M)`
    Transpose,
    /// `inv(M)`: constant matrices only (the checker enforces it).
    Inv,
    /// `skew(v)`: the cross-product matrix of a 3-vector.
    Skew,
    /// `dcm(q)`: body → inertial rotation matrix of a unit quaternion (scalar first).
    Dcm,
    /// `omega(w)`: the 4×4 matrix with `der q = 0.5 * omega(w) * q`.
    Omega,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    Add,
    Sub,
    /// scalar·scalar, scalar·vector, vector·scalar, scalar·matrix, matrix·vector, matrix·matrix.
    Mul,
    /// Division by a scalar.
    Div,
    /// Scalar power.
    Pow,
    Dot,
    Cross,
    Min,
    Max,
    Atan2,
    /// `rotate(q, v)`: v rotated from body to inertial by unit quaternion q.
    Rotate,
}

/// A node together with its shape and dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct ExprData {
    pub node: Node,
    pub shape: Shape,
    pub dim: Dim,
}

/// The hash-consed expression DAG of one mission. Children always have smaller ids than their
/// parents, so iterating ids in order is a topological order.
#[derive(Debug, Clone, Default)]
pub struct ExprArena {
    nodes: Vec<ExprData>,
    /// Hash-consing index. Fx hash (rustc-hash): the keys are short lists of words (ids, op
    /// codes, bit patterns) from the file being checked, not from an adversary, and SipHash
    /// was 18 % of a 1,000-line check (docs/performance.md "Language server").
    index: rustc_hash::FxHashMap<NodeKey, ExprId>,
}

/// Hash key of a node: constants compare by bit pattern and dimension so that hash-consing is
/// exact (`0` and `0 m` are different nodes, so every node's [`ExprData::dim`] is its own).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct NodeKey {
    tag: u8,
    payload: Vec<u64>,
}

impl NodeKey {
    fn of(node: &Node, dim: Dim) -> NodeKey {
        let id = |e: &ExprId| e.0 as u64;
        let (tag, payload): (u8, Vec<u64>) = match node {
            Node::Const(t) => {
                let d = |e: i8| e as u8 as u64;
                let mut p = vec![
                    shape_code(t.shape),
                    d(dim.length) | d(dim.mass) << 8 | d(dim.time) << 16,
                ];
                p.extend(t.data.iter().map(|x| x.to_bits()));
                (0, p)
            }
            Node::Input(i) => (1, vec![*i as u64]),
            Node::State(i) => (2, vec![*i as u64]),
            Node::Control(i) => (3, vec![*i as u64]),
            Node::Time => (4, vec![]),
            Node::FinalTime => (5, vec![]),
            Node::NormalizedTime => (6, vec![]),
            Node::Unary(op, a) => (7, vec![*op as u64, id(a)]),
            Node::Binary(op, a, b) => (8, vec![*op as u64, id(a), id(b)]),
            Node::Select(a, ix) => {
                let mut p = vec![id(a)];
                p.extend(ix.iter().map(|&i| i as u64));
                (9, p)
            }
            Node::Stack(items) => (10, items.iter().map(id).collect()),
            Node::Initial(a) => (11, vec![id(a)]),
            Node::Final(a) => (12, vec![id(a)]),
            Node::Integral(a) => (13, vec![id(a)]),
            Node::Rate(a) => (14, vec![id(a)]),
            Node::Table(t, a) => {
                // Exact, like constants: the data, the type and the name.
                let d = |e: i8| e as u8 as u64;
                let code = |x: Dim| d(x.length) | d(x.mass) << 8 | d(x.time) << 16;
                let mut p = vec![
                    id(a),
                    shape_code(t.shape),
                    code(t.dim) | code(t.arg_dim) << 24,
                    t.data.hold() as u64,
                    t.data.keys().len() as u64,
                ];
                p.extend(t.data.keys().iter().map(|x| x.to_bits()));
                p.extend(t.data.values().iter().map(|x| x.to_bits()));
                p.extend(t.name.bytes().map(u64::from));
                (15, p)
            }
        };
        NodeKey { tag, payload }
    }
}

fn shape_code(shape: Shape) -> u64 {
    match shape {
        Shape::Scalar => 0,
        Shape::Vector(n) => 1 | (n as u64) << 8,
        Shape::Matrix(r, c) => 2 | (r as u64) << 8 | (c as u64) << 32,
    }
}

impl Node {
    /// The node's operands, in order (empty for a leaf).
    pub fn children(&self) -> Vec<ExprId> {
        match self {
            Node::Unary(_, a)
            | Node::Select(a, _)
            | Node::Initial(a)
            | Node::Final(a)
            | Node::Integral(a)
            | Node::Rate(a)
            | Node::Table(_, a) => vec![*a],
            Node::Binary(_, a, b) => vec![*a, *b],
            Node::Stack(items) => items.clone(),
            Node::Const(_)
            | Node::Input(_)
            | Node::State(_)
            | Node::Control(_)
            | Node::Time
            | Node::FinalTime
            | Node::NormalizedTime => Vec::new(),
        }
    }
}

impl ExprArena {
    /// Whether a node for which `hit` holds is reachable from `root` without passing through
    /// a node for which `stop` holds. Linear in the DAG (each node visited once).
    pub fn reaches(
        &self,
        root: ExprId,
        hit: impl Fn(&Node) -> bool,
        stop: impl Fn(&Node) -> bool,
    ) -> bool {
        let mut seen = std::collections::HashSet::new();
        let mut stack = vec![root];
        while let Some(i) = stack.pop() {
            if !seen.insert(i) {
                continue;
            }
            let n = self.node(i);
            if hit(n) {
                return true;
            }
            if !stop(n) {
                stack.extend(n.children());
            }
        }
        false
    }

    /// Adds a node (or finds the identical one already there). The caller has checked shapes
    /// and dimensions; children must already be in the arena.
    pub fn intern(&mut self, node: Node, shape: Shape, dim: Dim) -> ExprId {
        let key = NodeKey::of(&node, dim);
        if let Some(&id) = self.index.get(&key) {
            return id;
        }
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(ExprData { node, shape, dim });
        self.index.insert(key, id);
        id
    }

    /// Interns a constant.
    pub fn constant(&mut self, value: Tensor, dim: Dim) -> ExprId {
        let shape = value.shape;
        self.intern(Node::Const(value), shape, dim)
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// All nodes in topological order (children before parents).
    pub fn iter(&self) -> impl Iterator<Item = (ExprId, &ExprData)> {
        self.nodes
            .iter()
            .enumerate()
            .map(|(i, d)| (ExprId(i as u32), d))
    }

    /// The constant value of a node, if it is one.
    pub fn as_const(&self, id: ExprId) -> Option<&Tensor> {
        match self.node(id) {
            Node::Const(t) => Some(t),
            _ => None,
        }
    }

    pub fn get(&self, id: ExprId) -> &ExprData {
        &self.nodes[id.0 as usize]
    }

    pub fn node(&self, id: ExprId) -> &Node {
        &self.nodes[id.0 as usize].node
    }

    pub fn shape(&self, id: ExprId) -> Shape {
        self.nodes[id.0 as usize].shape
    }
}

// ---------------------------------------------------------------------------------------------
// Models

/// A state or control of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    pub name: String,
    pub shape: Shape,
    pub dim: Dim,
    pub span: Span,
    pub doc: Option<String>,
}

/// A model instantiated by a mission: params substituted, lets inlined.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub states: Vec<Var>,
    pub controls: Vec<Var>,
    /// `der` right-hand side of each state, in the order of `states`.
    pub dynamics: Vec<ExprId>,
    /// Span of each `der` statement, in the order of `states` (for E05xx diagnostics).
    pub dynamics_spans: Vec<Span>,
    pub outputs: Vec<Output>,
    /// Span of the model's definition (`model point_mass { … }`).
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    pub name: String,
    pub value: ExprId,
    /// Node-wise outputs are trajectory columns; scalar ones (`fuel`) are reported once.
    pub kind: OutputKind,
    pub dim: Dim,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// Depends on the current node (states, controls, `t`): one value per node.
    Nodewise,
    /// Built only from `initial`, `final`, `integral`, `tf` and constants: one value.
    Scalar,
}

// ---------------------------------------------------------------------------------------------
// Missions

/// The whole checked program: every mission of the root file (imports resolved), and its
/// closed-loop items (`simulation`, `campaign`, `sweep`; [`crate::ir::Simulation`] …).
#[derive(Debug, Clone, Default)]
pub struct Program {
    pub missions: Vec<Mission>,
    pub simulations: Vec<Simulation>,
    pub campaigns: Vec<Campaign>,
    pub sweeps: Vec<Sweep>,
}

impl Program {
    pub fn mission(&self, name: &str) -> Option<&Mission> {
        self.missions.iter().find(|m| m.name == name)
    }

    pub fn simulation(&self, name: &str) -> Option<&Simulation> {
        self.simulations.iter().find(|s| s.name == name)
    }
}

// ---------------------------------------------------------------------------------------------
// Closed loop (docs/language.md §13.2)

/// A checked `simulation` item: the guidance of `mission` flown against a truth model.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub name: String,
    pub doc: Option<String>,
    pub span: Span,
    /// The mission whose solution is the reference (a mission of the root file).
    pub mission: String,
    /// `truth MODEL(params)`: the truth model as a mission of its own (the flown mission's
    /// frame, no inputs, constraints or objectives) so that `tape_build` and the structural
    /// roles apply to it; `None`: the mission's own model.
    pub truth: Option<Box<Mission>>,
    /// Truth integration step (RK4), s (`step`, default 10 ms).
    pub step: f64,
    /// End of the flight, s after the start (`end`); default the reference's final time.
    pub end: Option<f64>,
    pub control: Control,
    /// `replan { every = … }`: re-plan period, s.
    pub replan: Option<f64>,
    /// `errors { … }`: one spec per draw, in file order.
    pub errors: Vec<runtime::sim::ErrorSpec>,
    /// `record { … }`: the values reported per run, in file order.
    pub record: Vec<RecordValue>,
}

/// `control pid { … }`.
#[derive(Debug, Clone, PartialEq)]
pub struct Control {
    /// Controller rate, Hz (`rate`, default 20 Hz).
    pub rate: f64,
    pub gains: Gains,
    /// Conditional-integration anti-windup (`anti_windup`, default on).
    pub anti_windup: bool,
    pub span: Span,
}

/// The PID gains: a named preset, or per-axis values (1/s², 1/s³, 1/s).
#[derive(Debug, Clone, PartialEq)]
pub enum Gains {
    /// `preset = stable` (the default): poles placed on the sampled loop.
    Stable,
    /// `preset = thesis`: Mazouz 2019's gains as printed (unstable with the integral).
    Thesis,
    Explicit {
        kp: [f64; 3],
        ki: [f64; 3],
        kd: [f64; 3],
    },
}

/// A recorded value of `record { … }`.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordValue {
    pub name: String,
    pub quantity: Recorded,
    pub span: Span,
}

/// What a recorded value is: one of the closed-loop results by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Recorded {
    /// Propellant used, kg.
    Fuel,
    /// Horizontal distance from the target at touchdown, m.
    LandingError,
    /// ‖v‖ at touchdown, m/s.
    TouchdownSpeed,
    /// Tilt from vertical at touchdown, rad.
    Tilt,
    /// Time of flight, s.
    FinalTime,
    /// Largest position tracking error, m.
    MaxTrackingError,
    /// Re-plans attempted.
    Replans,
}

impl Recorded {
    pub const ALL: [(&'static str, Recorded); 7] = [
        ("fuel", Recorded::Fuel),
        ("landing_error", Recorded::LandingError),
        ("touchdown_speed", Recorded::TouchdownSpeed),
        ("tilt", Recorded::Tilt),
        ("final_time", Recorded::FinalTime),
        ("max_tracking_error", Recorded::MaxTrackingError),
        ("replans", Recorded::Replans),
    ];

    pub fn name(self) -> &'static str {
        Recorded::ALL
            .iter()
            .find(|(_, r)| *r == self)
            .map_or("", |(n, _)| n)
    }
}

/// A checked `campaign` item.
#[derive(Debug, Clone)]
pub struct Campaign {
    pub name: String,
    pub doc: Option<String>,
    pub span: Span,
    /// The simulation repeated (a simulation of the root file).
    pub simulation: String,
    pub runs: u64,
    pub seed: u64,
    /// Propellant available, kg (`fuel_capacity`): success needs the fuel used within it.
    pub fuel_capacity: Option<f64>,
    /// Largest landing error of a success, m (`max_miss`, default none).
    pub max_miss: Option<f64>,
    pub disperse: Vec<Dispersed>,
}

/// One `disperse { TARGET ~ … }` line.
#[derive(Debug, Clone, PartialEq)]
pub struct Dispersed {
    /// As written: `r0`, `MSL.thrust_min`.
    pub name: String,
    pub target: DisperseTarget,
    /// The distribution resolved against the nominal (checked: σ ≥ 0, a ≤ b).
    pub distribution: runtime::campaign::Distribution,
    /// The nominal value (SI).
    pub nominal: Vec<f64>,
    pub span: Span,
}

/// What a dispersion changes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DisperseTarget {
    /// An input of the simulated mission (its index).
    Input(usize),
    /// A field of a `body` or `vehicle` (re-checked with the drawn value).
    Field { record: String, field: String },
}

/// A checked `sweep` item: one parameter at a time over its values.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub name: String,
    pub doc: Option<String>,
    pub span: Span,
    pub subject: SweepSubject,
    pub vary: Vec<Vary>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SweepSubject {
    /// Open loop: the mission is solved per case.
    Mission(String),
    /// Closed loop: the simulation is flown per case.
    Simulation(String),
}

/// `vary TARGET by VALUES`, or `vary A, B by VALUES`: one parameter of the sweep, each case
/// applied to every target together (thesis Table 7.2's "r0 and v0 together").
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The targets as written, joined by ` & ` (`r0 & v0`).
    pub name: String,
    /// One or more, each with its own value per case.
    pub targets: Vec<VaryTarget>,
    /// Each case as written relative to the nominal (`%`), when it was: the fraction.
    pub relative: Vec<Option<f64>>,
    pub span: Span,
}

impl Vary {
    /// The number of cases.
    pub fn len(&self) -> usize {
        self.relative.len()
    }

    pub fn is_empty(&self) -> bool {
        self.relative.is_empty()
    }
}

/// One target of a [`Vary`].
#[derive(Debug, Clone, PartialEq)]
pub struct VaryTarget {
    /// As written (`r0`, `Parafoil.drag_factor`).
    pub name: String,
    pub target: DisperseTarget,
    pub nominal: Vec<f64>,
    /// One value per case (SI), the whole value of the target.
    pub cases: Vec<Vec<f64>>,
}

#[derive(Debug, Clone)]
pub struct Mission {
    pub name: String,
    pub doc: Option<String>,
    pub span: Span,
    pub exprs: ExprArena,
    pub model: Model,
    /// Index (0, 1, 2 for x, y, z) of the up axis; gravity points along −up.
    pub up: usize,
    pub inputs: Vec<Input>,
    /// Initial and final conditions and path constraints, in source order.
    pub constraints: Vec<Constraint>,
    /// Lexicographic stages: `minimize a then minimize b` is two entries.
    pub objectives: Vec<Objective>,
    pub horizon: Horizon,
    pub convexify: Convexify,
    pub solver: SolverSettings,
    /// Initial guess for successive convexification: (state or control name, value expression).
    /// The key `tf` (a scalar time) guesses the time of flight. Values may use `t` and `tau`
    /// (`r = r0 * (1 - tau)` is a straight line to the origin); the checker has matched each
    /// value's shape and dimension to its variable.
    pub guess: Vec<(String, ExprId, Span)>,
    /// The file said `units nondimensional`.
    pub nondimensional: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    pub name: String,
    /// Default value (SI), replaced by `--set` overrides.
    pub value: Tensor,
    pub dim: Dim,
    pub span: Span,
}

/// Windows, relations and senses are runtime data too (an emitted solver's row templates hold
/// them).
pub use runtime::lossless::rows::{At, Relation, Sense};
pub use runtime::lossless::step::{TimePoint, Window};

#[derive(Debug, Clone, PartialEq)]
pub enum ConstraintExpr {
    /// `lhs rel rhs`; shapes agree (element-wise for vectors), or the rhs is a scalar zero.
    Compare {
        lhs: ExprId,
        rel: Relation,
        rhs: ExprId,
    },
    /// `value in lo .. hi` (kept whole: lossless recognizes `norm(T) in ρ1 .. ρ2`).
    Between {
        value: ExprId,
        lo: ExprId,
        hi: ExprId,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub expr: ConstraintExpr,
    pub at: At,
    /// The constraint as the user wrote it (for a `def` call: the call site).
    pub span: Span,
    /// When inlined from a `def` (e.g. the prelude's `glide_slope`): the comparison inside it.
    pub inlined_from: Option<Span>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    pub sense: Sense,
    pub value: ExprId,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Horizon {
    pub grid: Grid,
    pub time: TimeOfFlight,
    /// `None`: the method's default (trapezoid under lossless, FOH under successive).
    pub method: Option<Discretization>,
    pub span: Span,
}

/// `step = 1 s` or `nodes = 60` (runtime's, shared with emitted solvers).
pub use runtime::lossless::step::Grid;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeOfFlight {
    /// `time = 72 s`
    Fixed(f64),
    /// `time = search(20 s .. 150 s)`: golden-section search on tf (lossless).
    Search { lo: f64, hi: f64 },
    /// `time = free(guess = 70 s, 20 s .. 150 s)`: time dilation inside successive convexification.
    Free {
        guess: f64,
        bounds: Option<(f64, f64)>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Discretization {
    Trapezoid,
    Foh,
    Zoh,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Convexify {
    Auto,
    Lossless,
    Successive(SuccessiveSettings),
}

/// `convexify successive { … }`; every key optional (defaults in `Default`).
#[derive(Debug, Clone, PartialEq)]
pub struct SuccessiveSettings {
    pub iterations: usize,
    pub trust_region: f64,
    pub virtual_control: f64,
    pub tolerance: f64,
}

impl Default for SuccessiveSettings {
    /// The limit and tolerance are the SCvx loop's own defaults ([`runtime::scvx::ScvxSettings`]).
    fn default() -> Self {
        let scvx = runtime::scvx::ScvxSettings::default();
        SuccessiveSettings {
            iterations: scvx.max_iterations,
            trust_region: 1.0,
            virtual_control: 1e4,
            tolerance: scvx.virtual_tolerance,
        }
    }
}

/// `solver { … }`: Clarabel settings by name, validated by the checker against the known keys.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SolverSettings {
    pub entries: Vec<(String, f64)>,
}
