//! The untyped syntax tree of a `.descent` file.
//!
//! Conventions: every node has a `span` (bytes in its file); `doc` holds the text of the `///`
//! comments directly before an item or statement (without the slashes, lines joined by `\n`).
//! Plain `//` comments are not part of the tree: the parser returns them in [`File::comments`] so
//! the formatter can put them back. Names are [`Ident`]s so that every use has its own span.

use crate::span::Span;

#[derive(Debug, Clone, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A parsed file: its items in order, plus the comments the formatter must keep.
#[derive(Debug, Clone, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
    pub comments: Vec<Comment>,
    pub span: Span,
}

/// A `//` comment (not a doc comment). `text` excludes the leading `//`.
#[derive(Debug, Clone, PartialEq)]
pub struct Comment {
    pub text: String,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub doc: Option<String>,
    pub kind: ItemKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ItemKind {
    /// `import "lib/mars.descent"`; `path` is the unescaped string, `path_span` covers the quotes.
    Import { path: String, path_span: Span },
    /// `units nondimensional` (only legal as the first item; the checker says so).
    Units { system: Ident },
    /// `const g_e = 9.807 m/s^2`
    Const { name: Ident, value: Expr },
    /// `body Mars { gravity = … }` and `vehicle Lander { … }`: named constant records.
    Record {
        kind: RecordKind,
        name: Ident,
        fields: Vec<Field>,
    },
    /// `model point_mass { … }`
    Model { name: Ident, stmts: Vec<ModelStmt> },
    /// `def glide_slope(r, angle, apex = final(r)) = …`
    Def {
        name: Ident,
        params: Vec<DefParam>,
        body: Expr,
    },
    /// `mission Fig7 { … }`
    Mission {
        name: Ident,
        stmts: Vec<MissionStmt>,
    },
    /// `table TitanWind(h: m) -> vec3[m/s] { 0 m => [0.3, 1.0, 0]  200 m => … }` (version 2):
    /// a function of one scalar, piecewise linear between rows. The parser requires two rows
    /// or more (E0111); increasing keys and the rows' units and shapes are the checker's.
    Table {
        name: Ident,
        arg: TableArg,
        /// `hold = zero`, …: every `name = value` after the argument, as written.
        options: Vec<TableOption>,
        /// The type of a value (`vec3[m/s]`).
        ty: TypeExpr,
        rows: Vec<TableRow>,
    },
    /// `simulation Fig7Loop { mission Fig7  truth …  control pid { … } … }` (version 2).
    Simulation {
        name: Ident,
        stmts: Vec<SimulationStmt>,
    },
    /// `campaign Fig7Dispersed { simulation Fig7Loop  runs = 500 … }` (version 2).
    Campaign {
        name: Ident,
        stmts: Vec<CampaignStmt>,
    },
    /// `sweep Fig7Sensitivity { mission Fig7  vary r0 by [-20 %, …] … }` (version 2).
    Sweep { name: Ident, stmts: Vec<SweepStmt> },
    /// An item with a syntax error. Only [`crate::parse_recovering`] makes these (never
    /// [`crate::parse()`]); the error itself is in the diagnostics returned beside the file.
    Error(BrokenItem),
}

impl ItemKind {
    /// The keyword the item starts with.
    pub fn keyword(&self) -> ItemKeyword {
        match self {
            ItemKind::Import { .. } => ItemKeyword::Import,
            ItemKind::Units { .. } => ItemKeyword::Units,
            ItemKind::Const { .. } => ItemKeyword::Const,
            ItemKind::Record {
                kind: RecordKind::Body,
                ..
            } => ItemKeyword::Body,
            ItemKind::Record { .. } => ItemKeyword::Vehicle,
            ItemKind::Model { .. } => ItemKeyword::Model,
            ItemKind::Def { .. } => ItemKeyword::Def,
            ItemKind::Mission { .. } => ItemKeyword::Mission,
            ItemKind::Table { .. } => ItemKeyword::Table,
            ItemKind::Simulation { .. } => ItemKeyword::Simulation,
            ItemKind::Campaign { .. } => ItemKeyword::Campaign,
            ItemKind::Sweep { .. } => ItemKeyword::Sweep,
            ItemKind::Error(b) => b.keyword,
        }
    }

    /// The item's name (`None` for `import` and `units`, and for a broken item whose header
    /// did not parse as far as its name).
    pub fn name(&self) -> Option<&Ident> {
        match self {
            ItemKind::Import { .. } | ItemKind::Units { .. } => None,
            ItemKind::Const { name, .. }
            | ItemKind::Record { name, .. }
            | ItemKind::Model { name, .. }
            | ItemKind::Def { name, .. }
            | ItemKind::Mission { name, .. }
            | ItemKind::Table { name, .. }
            | ItemKind::Simulation { name, .. }
            | ItemKind::Campaign { name, .. }
            | ItemKind::Sweep { name, .. } => Some(name),
            ItemKind::Error(b) => b.name.as_ref(),
        }
    }
}

/// The keyword an item starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ItemKeyword {
    Import,
    Units,
    Const,
    Body,
    Vehicle,
    Model,
    Def,
    Mission,
    Table,
    Simulation,
    Campaign,
    Sweep,
}

impl ItemKeyword {
    /// The keyword as written.
    pub fn as_str(self) -> &'static str {
        match self {
            ItemKeyword::Import => "import",
            ItemKeyword::Units => "units",
            ItemKeyword::Const => "const",
            ItemKeyword::Body => "body",
            ItemKeyword::Vehicle => "vehicle",
            ItemKeyword::Model => "model",
            ItemKeyword::Def => "def",
            ItemKeyword::Mission => "mission",
            ItemKeyword::Table => "table",
            ItemKeyword::Simulation => "simulation",
            ItemKeyword::Campaign => "campaign",
            ItemKeyword::Sweep => "sweep",
        }
    }

    /// The keyword of an item written `word …`.
    pub fn from_word(word: &str) -> Option<ItemKeyword> {
        Some(match word {
            "import" => ItemKeyword::Import,
            "units" => ItemKeyword::Units,
            "const" => ItemKeyword::Const,
            "body" => ItemKeyword::Body,
            "vehicle" => ItemKeyword::Vehicle,
            "model" => ItemKeyword::Model,
            "def" => ItemKeyword::Def,
            "mission" => ItemKeyword::Mission,
            "table" => ItemKeyword::Table,
            "simulation" => ItemKeyword::Simulation,
            "campaign" => ItemKeyword::Campaign,
            "sweep" => ItemKeyword::Sweep,
            _ => return None,
        })
    }
}

/// What is known of an item with a syntax error: its keyword, its name if the header parsed
/// that far (so that the checker knows the name and does not report its uses as unknown), and
/// the item as far as it parsed (so that an editor can still outline and hover it).
#[derive(Debug, Clone, PartialEq)]
pub struct BrokenItem {
    pub keyword: ItemKeyword,
    pub keyword_span: Span,
    pub name: Option<Ident>,
    /// For a block item (`vehicle`, `model`, `mission`, `table`, `simulation`, …) whose header
    /// parsed: the same item with the statements (fields, rows) that parsed — those before the
    /// error, and those after each place where the parser found its footing again. For an
    /// `import` whose string has no closing quote (E0102): the import of the rest of the line.
    /// `None` otherwise (`units`, `const`, `def`, a broken header).
    pub partial: Option<Box<ItemKind>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordKind {
    Body,
    Vehicle,
}

/// `name = value` inside a `body`/`vehicle` block or a settings block.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub doc: Option<String>,
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct DefParam {
    pub name: Ident,
    pub default: Option<Expr>,
    pub span: Span,
}

// ---------------------------------------------------------------------------------------------
// Models

#[derive(Debug, Clone, PartialEq)]
pub struct ModelStmt {
    pub doc: Option<String>,
    pub kind: ModelStmtKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ModelStmtKind {
    /// `param g: vec3[m/s^2]`, optionally `= default`.
    Param {
        name: Ident,
        ty: TypeExpr,
        default: Option<Expr>,
    },
    /// `state r: vec3[m]`
    State { name: Ident, ty: TypeExpr },
    /// `control T: vec3[N]`
    Control { name: Ident, ty: TypeExpr },
    /// `let a = T / m + g`
    Let { name: Ident, value: Expr },
    /// `der r = v`
    Der { state: Ident, value: Expr },
    /// `output fuel = initial(m) - final(m)`
    Output { name: Ident, value: Expr },
}

/// `vec3[m/s]`, `scalar`, `quat`, `mat3[kg*m^2]`, `vec6`.
#[derive(Debug, Clone, PartialEq)]
pub struct TypeExpr {
    pub kind: TypeKind,
    pub unit: Option<UnitExpr>,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TypeKind {
    Scalar,
    /// `vecN`, N ≥ 1 (`vec3` is `Vec(3)`).
    Vec(usize),
    /// Unit quaternion, scalar first.
    Quat,
    Mat3,
}

// ---------------------------------------------------------------------------------------------
// Missions

#[derive(Debug, Clone, PartialEq)]
pub struct MissionStmt {
    pub doc: Option<String>,
    pub kind: MissionStmtKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum MissionStmtKind {
    /// `model point_mass(g = Mars.gravity, alpha = Lander.alpha)`
    Model { name: Ident, args: Vec<Arg> },
    /// `frame up = z`: `key` is `up`, `value` is `z`.
    Frame { key: Ident, value: Ident },
    /// `input r0 = [2000, 0, 1500] m`
    Input { name: Ident, value: Expr },
    /// `initial { … }` / `final { … }`: conditions, each an expression (usually a comparison).
    Boundary {
        at: BoundaryAt,
        conditions: Vec<Expr>,
    },
    /// `minimize e`, `maximize e`, and `then minimize e` (`then_` is the span of `then`).
    Objective {
        then_: Option<Span>,
        sense: Sense,
        sense_span: Span,
        value: Expr,
    },
    /// `subject to { … }`
    SubjectTo { constraints: Vec<ConstraintStmt> },
    /// `horizon { step = 1 s  time = search(20 s .. 150 s) }`
    Horizon { fields: Vec<Field> },
    /// `convexify lossless` / `convexify successive { iterations = 30 … }` / `convexify auto`
    Convexify {
        method: Ident,
        fields: Option<Vec<Field>>,
    },
    /// `solver { max_iter = 200 … }`: settings passed to Clarabel.
    Solver { fields: Vec<Field> },
    /// `guess { … }`: initial guess for successive convexification (see docs/language.md).
    Guess { fields: Vec<Field> },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundaryAt {
    Initial,
    Final,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    Minimize,
    Maximize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintStmt {
    pub doc: Option<String>,
    pub kind: ConstraintKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ConstraintKind {
    /// A constraint expression: `norm(T) in a .. b`, `glide_slope(r, 4 deg)`, `altitude(r) >= 0 m`.
    Expr(Expr),
    /// `during 0% .. 50% { … }`
    During {
        start: Expr,
        end: Expr,
        body: Vec<ConstraintStmt>,
    },
}

// ---------------------------------------------------------------------------------------------
// Tables (version 2)

/// The argument of a table: `h: m`; `x: 1` for a dimensionless one (`unit == None`).
#[derive(Debug, Clone, PartialEq)]
pub struct TableArg {
    pub name: Ident,
    pub unit: Option<UnitExpr>,
    pub span: Span,
}

/// An option in a table's header after its argument: `hold = zero`.
#[derive(Debug, Clone, PartialEq)]
pub struct TableOption {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

/// A row `200 m => [0.3, 1.0, 0]`: a key (a number literal with its unit, maybe negated) and
/// the value there (any expression).
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// [`ExprKind::Number`], or [`ExprKind::Neg`] of one.
    pub key: Expr,
    pub value: Expr,
    pub span: Span,
}

// ---------------------------------------------------------------------------------------------
// Simulations, campaigns and sweeps (version 2)

#[derive(Debug, Clone, PartialEq)]
pub struct SimulationStmt {
    pub doc: Option<String>,
    pub kind: SimulationStmtKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum SimulationStmtKind {
    /// `mission Fig7`: the mission whose guidance is flown.
    Mission { name: Ident },
    /// `truth point_mass(g = Mars.gravity, alpha = Lander.alpha)`: the truth model and its
    /// params (`args` empty without parentheses).
    Truth { model: Ident, args: Vec<Arg> },
    /// `control pid { rate = 20 Hz  kp = 0.875 … }`: a tracking law by kind, and its settings.
    Control { law: Ident, fields: Vec<Field> },
    /// `replan { every = 5 s }`
    Replan { fields: Vec<Field> },
    /// `errors { thrust_scale ~ normal(1.05, 0.01) … }`
    Errors { draws: Vec<Draw> },
    /// `record { fuel  landing_error = norm(horizontal(final(r))) … }`
    Record { entries: Vec<RecordEntry> },
    /// `step = 10 ms`, and any other `name = value`.
    Setting { name: Ident, value: Expr },
}

#[derive(Debug, Clone, PartialEq)]
pub struct CampaignStmt {
    pub doc: Option<String>,
    pub kind: CampaignStmtKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum CampaignStmtKind {
    /// `simulation Fig7Loop`: the simulation repeated.
    Simulation { name: Ident },
    /// `disperse { r0 ~ normal(r0, [20, 20, 20] m) … }`
    Disperse { draws: Vec<Draw> },
    /// `runs = 500`, `seed = 1`, and any other `name = value`.
    Setting { name: Ident, value: Expr },
}

#[derive(Debug, Clone, PartialEq)]
pub struct SweepStmt {
    pub doc: Option<String>,
    pub kind: SweepStmtKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum SweepStmtKind {
    /// `mission Fig7`: an open-loop sweep.
    Mission { name: Ident },
    /// `simulation Fig7Loop`: a closed-loop sweep.
    Simulation { name: Ident },
    /// `vary r0 by [-20 %, -10 %, 10 %, 20 %]`: the values, one case each (an expression,
    /// usually a vector literal). `vary r0, v0 by …` varies its targets (one or more, in
    /// order) together, each case applied to every one.
    Vary {
        targets: Vec<DottedName>,
        values: Expr,
    },
    /// `name = value`.
    Setting { name: Ident, value: Expr },
}

/// `nav.r ~ normal(0 m, 1 m) per step`: a random draw of the quantity at `target`.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    pub doc: Option<String>,
    pub target: DottedName,
    pub dist: Distribution,
    /// The word after `per` (`step`); without it a draw is made once per run.
    pub per: Option<Ident>,
    pub span: Span,
}

/// `normal(100 N, 25 N)`, `uniform(-5 %, 5 %)`: a distribution by name, its arguments
/// ordinary expressions.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    pub name: Ident,
    pub args: Vec<Arg>,
    pub span: Span,
}

/// A dotted name: `r0`, `nav.r`, `Lander.thrust_min` (no spaces around the dots).
#[derive(Debug, Clone, PartialEq)]
pub struct DottedName {
    pub segments: Vec<Ident>,
    pub span: Span,
}

/// An entry of `record { … }`: `fuel` (a value recorded under its name) or
/// `landing_error = norm(horizontal(final(r)))`.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordEntry {
    pub doc: Option<String>,
    pub name: Ident,
    pub value: Option<Expr>,
    pub span: Span,
}

// ---------------------------------------------------------------------------------------------
// Expressions

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    /// `3100 N`, `27 deg`, `0.3`. `text` is the literal as written (the formatter keeps it).
    Number {
        value: f64,
        text: String,
        unit: Option<UnitExpr>,
    },
    /// `[2000, 0, 1500] m`; nested for matrices: `[[1, 0, 0], [0, 1, 0], [0, 0, 1]]`.
    Vector {
        elems: Vec<Expr>,
        unit: Option<UnitExpr>,
    },
    /// A name: a constant, a state, a def parameter, `tf`, `t`, `tau`, `up`, `trapezoid`, …
    Name(Ident),
    /// `Lander.alpha`, `r.x`, `final(T).xy`: record field or swizzle (the checker decides).
    Field { base: Box<Expr>, field: Ident },
    /// `v[0]`
    Index { base: Box<Expr>, index: Box<Expr> },
    /// `norm(T)`, `glide_slope(r, 12 deg, apex = [900, 0, 150] m)`
    Call { func: Ident, args: Vec<Arg> },
    /// `-x`
    Neg(Box<Expr>),
    /// `a + b`, `a and b`, `a <= b`, …
    Binary {
        op: BinOp,
        op_span: Span,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// `e in lo .. hi`
    In {
        value: Box<Expr>,
        lo: Box<Expr>,
        hi: Box<Expr>,
    },
    /// `lo .. hi` where a range stands alone: `search(20 s .. 150 s)`.
    Range { lo: Box<Expr>, hi: Box<Expr> },
    /// `(e)`: kept so the formatter can print what the user wrote.
    Paren(Box<Expr>),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    Or,
    And,
    Eq,
    Le,
    Ge,
    Lt,
    Gt,
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinOp {
    pub fn as_str(self) -> &'static str {
        match self {
            BinOp::Or => "or",
            BinOp::And => "and",
            BinOp::Eq => "=",
            BinOp::Le => "<=",
            BinOp::Ge => ">=",
            BinOp::Lt => "<",
            BinOp::Gt => ">",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
}

/// A call argument, positional (`name == None`) or named (`apex = …`).
#[derive(Debug, Clone, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
    pub span: Span,
}

/// A unit expression after a literal or in a type: `m/s^2`, `kg*m^2`, `m^-1`, `%`, `deg`.
/// Read left to right: `a/b*c` is `(a/b)*c`, so each factor's exponent already carries the sign
/// of the operator before it (`m/s^2` is `[(m, 1), (s, -2)]`).
#[derive(Debug, Clone, PartialEq)]
pub struct UnitExpr {
    pub factors: Vec<UnitFactor>,
    pub span: Span,
}

/// The unit as the formatter writes it: `[(m, 1), (s, -2)]` → `m/s^2`; a negative power on the
/// first factor is written `m^-1`.
impl std::fmt::Display for UnitExpr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, factor) in self.factors.iter().enumerate() {
            let e = i64::from(factor.exponent);
            let (op, shown) = if i == 0 {
                ("", e)
            } else if e < 0 {
                ("/", -e)
            } else {
                ("*", e)
            };
            write!(f, "{op}{}", factor.symbol)?;
            if shown != 1 {
                write!(f, "^{shown}")?;
            }
        }
        Ok(())
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct UnitFactor {
    /// The unit's symbol as written: `m`, `kN`, `deg`, `%`.
    pub symbol: String,
    pub exponent: i32,
    pub span: Span,
}
