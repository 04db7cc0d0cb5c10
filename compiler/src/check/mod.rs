//! `check`: AST → typed, SI-normalized mission IR ([`crate::ir`]).
//!
//! The pass, in order:
//! 1. `resolve`: load the prelude (`FileId(0)`), the root file and its imports (relative
//!    paths, normalized, cycles are E0205); build one scope per file (its items, the items of the
//!    files it imports, the prelude). Redefinitions are E0201.
//! 2. `items`: evaluate `const`s and `body`/`vehicle` fields to SI constants; check every
//!    model on its own (params as placeholders).
//! 3. `mission`: for each mission of the root file, build its [`ir::Mission`]: inputs, the
//!    model instance (`model`), conditions, constraints, objectives and settings
//!    (`settings`).
//! 4. `presolve` (run by [`analyze`], after the three above, by `descent check`, the editor
//!    and [`crate::check_file`]): per mission, the method and everything `solve` would reject
//!    before calling the solver (E04xx, E05xx), without building a cone program.
//!
//! Expressions are lowered by `expr` straight into a hash-consed [`ir::ExprArena`]; nodes whose
//! children are all constants fold to [`ir::Node::Const`]; nothing else is rewritten.
//!
//! Terminology: a *value* is a lowered expression with shape and dimension (`expr::Val`); a
//! *constraint* is what a comparison, `in`, `and` or a constraint `def` lowers to; a failed
//! expression is *poison* and produces no further diagnostics (no cascades). Diagnostics are
//! deduplicated (a `def` called twice reports an error in its body once).

mod builtins;
mod closed_loop;
mod expr;
mod index;
mod items;
mod mission;
mod model;
mod presolve;
mod resolve;
mod settings;
mod table;
mod units;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use dsl::ast;
use dsl::{Diagnostic, Span};

use crate::ir;
use crate::source::{FileLoader, SourceMap};

pub use builtins::{builtin, builtin_names, Builtin, BUILTINS};
pub(crate) use expr::{Cx, Lowered, Val};
pub use index::{FieldSymbol, Index, ItemSymbol, Value};
pub use presolve::{analyze, analyze_mission, method_words, Analysis, ConstraintPlan, Convexified};
pub use resolve::{normalize, BUILTIN_VALUES};

/// Everything one check produced.
#[derive(Debug, Clone)]
pub struct CheckResult {
    /// Every file read (`FileId(0)` is the prelude), for rendering the diagnostics.
    pub sources: SourceMap,
    /// The checked program; `Some` only when there are no errors (warnings allowed).
    pub program: Option<ir::Program>,
    /// Errors and warnings, errors first within each file, in source order.
    pub diagnostics: Vec<Diagnostic>,
    /// Every file's tree, named item and scope (for editors: hover, definition, completion).
    pub index: Index,
}

/// Checks the file at `root` (read through `loader`, as are its imports).
pub fn check(root: &Path, loader: &dyn FileLoader) -> CheckResult {
    check_with_fields(root, loader, &[])
}

/// [`check`] with the values of some `body`/`vehicle` fields replaced: `(record, field,
/// value)`, the value in SI with the field's number of entries (others are ignored). This is
/// how a campaign's draw or a sweep's case of `Lander.thrust_max` reaches every expression
/// that uses it (constraints, the model's params, consts).
pub fn check_with_fields(
    root: &Path,
    loader: &dyn FileLoader,
    fields: &[(String, String, Vec<f64>)],
) -> CheckResult {
    let mut ck = Checker::new(loader);
    ck.field_overrides = fields.to_vec();
    let root = resolve::normalize(root);
    let name = root.display().to_string();
    match loader.load(&root) {
        Ok(text) => {
            let identity = loader.canonical(&root).unwrap_or_else(|| root.clone());
            let f = ck.load_file(name, root, identity, text);
            ck.run(f)
        }
        Err(e) => {
            let d = ck.unreadable(name, root, e, None);
            ck.diags.push(d);
            ck.finish(None)
        }
    }
}

/// Checks `text` as a root file named `name`; its imports are resolved relative to `name`
/// through a loader that finds nothing (so any import is E0204).
pub fn check_source(name: &str, text: &str) -> CheckResult {
    let loader = crate::source::MemoryLoader::default();
    let mut ck = Checker::new(&loader);
    let path = resolve::normalize(Path::new(name));
    let f = ck.load_file(name.to_string(), path.clone(), path, text.to_string());
    ck.run(f)
}

/// Replaces default values of inputs of `program.missions[mission]`: each `(name, value)` is an
/// expression (`[1500, 500, 2000] m`) parsed with [`dsl::parse_expr`] and checked for shape
/// (E0305) and dimension (E0301, E0302) against the input; E0214 if no input has that name. The
/// value texts are added to `sources` so the diagnostics can be rendered.
pub fn apply_overrides(
    program: &mut ir::Program,
    mission: usize,
    sets: &[(String, String)],
    sources: &mut SourceMap,
) -> Result<(), Vec<Diagnostic>> {
    let Some(m) = program.missions.get_mut(mission) else {
        let d = Diagnostic::error(
            "E0214",
            format!("no mission number {mission} in the program"),
            Span::default(),
        );
        return Err(vec![d]);
    };
    let loader = crate::source::MemoryLoader::default();
    let mut ck = Checker::new(&loader);
    ck.dims_on = !m.nondimensional;
    let mut errors = Vec::new();
    for (name, text) in sets {
        let fid = sources.add(format!("--set {name}"), PathBuf::new(), text.clone());
        let whole = Span::new(fid, 0, text.len());
        let Some(idx) = m.inputs.iter().position(|i| &i.name == name) else {
            let names: Vec<&str> = m.inputs.iter().map(|i| i.name.as_str()).collect();
            let mut d = Diagnostic::error(
                "E0214",
                format!("`--set {name}`: mission `{}` has no input `{name}`", m.name),
                whole,
            )
            .with_label("not an input")
            .with_note(if names.is_empty() {
                "the mission has no inputs".to_string()
            } else {
                format!("inputs: {}", names.join(", "))
            });
            if let Some(s) = suggest(name, names.iter().copied()) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            errors.push(d);
            continue;
        };
        let expr = match dsl::parse_expr(fid, text) {
            Ok(e) => e,
            Err(d) => {
                errors.push(d);
                continue;
            }
        };
        ck.diags.clear();
        let cx = Cx::constant(0);
        let value = ck.const_value(&cx, &expr);
        errors.append(&mut ck.diags);
        let Some((tensor, v)) = value else { continue };
        let input = &mut m.inputs[idx];
        let want = tensor.shape;
        let have = input.value.shape;
        if want != have {
            let d = Diagnostic::error(
                "E0305",
                format!(
                    "`--set {name}`: expected {}, found {}",
                    shape_name(have),
                    shape_name(want)
                ),
                whole,
            )
            .with_label(format!("this is {}", shape_name(want)))
            .with_secondary(
                input.span,
                format!("input `{name}` is {}", shape_name(have)),
            );
            errors.push(d);
            continue;
        }
        if ck.dims_on && v.dim != input.dim && !ck.is_bare_zero(&v) {
            let code = if v.bare { "E0302" } else { "E0301" };
            let msg = if v.bare {
                format!(
                    "`--set {name}`: bare number where `{}` is needed",
                    input.dim
                )
            } else {
                format!(
                    "`--set {name}`: mismatched dimensions: expected `{}`, found `{}`",
                    input.dim, v.dim
                )
            };
            let label = if v.bare {
                "this number has no unit".to_string()
            } else {
                format!("this is `{}`", v.dim)
            };
            let d = Diagnostic::error(code, msg, whole)
                .with_label(label)
                .with_secondary(input.span, format!("input `{name}` is `{}`", input.dim))
                .with_help(format!("write the unit: `{text} {}`", input.dim));
            errors.push(d);
            continue;
        }
        input.value = tensor;
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// The closest name within a small edit distance ("did you mean …?").
///
/// A suggestion must be clearly closer than an unrelated name: a difference of case only, or
/// at most `max(1, len / 3)` edits and fewer than half the name's characters (so one- and
/// two-letter names get only case suggestions: `der F` suggests nothing for a state `x`).
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let len = name.chars().count();
    let limit = (len / 3).max(1);
    if len > 64 {
        return None;
    }
    let close = |d: usize| d == 0 || (d <= limit && 2 * d < len);
    let lower = name.to_lowercase();
    candidates
        .into_iter()
        .filter(|c| *c != name && c.chars().count().abs_diff(len) <= limit)
        .map(|c| {
            let d = if c.to_lowercase() == lower {
                0
            } else {
                edit_distance(name, c)
            };
            (d, c)
        })
        .filter(|(d, _)| close(*d))
        .min_by_key(|(d, c)| (*d, c.len()))
        .map(|(_, c)| c)
}

/// Edit distance over chars with adjacent transpositions (optimal string alignment), so that
/// `nrom` is one edit from `norm`.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    for i in 0..=a.len() {
        d[i * w] = i;
    }
    for (j, x) in d.iter_mut().enumerate().take(w) {
        *x = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[(i - 1) * w + j] + 1)
                .min(d[i * w + j - 1] + 1)
                .min(d[(i - 1) * w + j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[(i - 2) * w + j - 2] + 1);
            }
            d[i * w + j] = v;
        }
    }
    d[a.len() * w + b.len()]
}

pub(crate) fn shape_name(s: ir::Shape) -> String {
    match s {
        ir::Shape::Scalar => "a scalar".into(),
        ir::Shape::Vector(n) => format!("a vec{n}"),
        ir::Shape::Matrix(r, c) if r == c => format!("a mat{r}"),
        ir::Shape::Matrix(r, c) => format!("a {r}×{c} matrix"),
    }
}

/// Most entries of one value (a `vec65536`, a 256×256 matrix): a longer vector type or a
/// larger `diag(…)` or product is E0305. Every entry becomes numbers of the cone program at
/// every node, so this is already far beyond any problem a solver can take.
pub(crate) const MAX_ELEMENTS: usize = 65536;

// ---------------------------------------------------------------------------------------------
// The checker's tables

/// Index into [`Checker::items`].
pub(crate) type ItemId = usize;

/// One loaded file.
pub(crate) struct FileData {
    pub ast: Arc<ast::File>,
    /// `units nondimensional`.
    pub nondim: bool,
    /// Everything visible in this file by name (the prelude's items included).
    pub scope: HashMap<String, ItemId>,
}

/// A named item of some file.
pub(crate) struct ItemInfo {
    pub name: String,
    /// The name's span (for "first defined here").
    pub span: Span,
    pub file: usize,
    /// Index in the file's `items`.
    pub index: usize,
    pub kind: ItemTag,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ItemTag {
    Const,
    Record(ast::RecordKind),
    Model,
    Def,
    Mission,
    /// `table`: checked on first call or in file order (`table.rs`).
    Table,
    /// Version-2 items: registered by name, not yet checked (W0202).
    Simulation,
    Campaign,
    Sweep,
}

impl ItemTag {
    pub fn word(self) -> &'static str {
        match self {
            ItemTag::Const => "a const",
            ItemTag::Record(ast::RecordKind::Body) => "a body",
            ItemTag::Record(ast::RecordKind::Vehicle) => "a vehicle",
            ItemTag::Model => "a model",
            ItemTag::Def => "a def",
            ItemTag::Mission => "a mission",
            ItemTag::Table => "a table",
            ItemTag::Simulation => "a simulation",
            ItemTag::Campaign => "a campaign",
            ItemTag::Sweep => "a sweep",
        }
    }

    /// The tag of an item written `kw …` (`None` for `import` and `units`, which name nothing).
    pub fn of_keyword(kw: ast::ItemKeyword) -> Option<ItemTag> {
        use ast::ItemKeyword as K;
        Some(match kw {
            K::Import | K::Units => return None,
            K::Const => ItemTag::Const,
            K::Body => ItemTag::Record(ast::RecordKind::Body),
            K::Vehicle => ItemTag::Record(ast::RecordKind::Vehicle),
            K::Model => ItemTag::Model,
            K::Def => ItemTag::Def,
            K::Mission => ItemTag::Mission,
            K::Table => ItemTag::Table,
            K::Simulation => ItemTag::Simulation,
            K::Campaign => ItemTag::Campaign,
            K::Sweep => ItemTag::Sweep,
        })
    }
}

/// A constant value of a `const` or a record field, in SI.
#[derive(Debug, Clone)]
pub(crate) struct ConstVal {
    pub value: ir::Tensor,
    pub dim: ir::Dim,
    pub quat: bool,
}

/// Evaluation state of a `const` or a record (evaluated on first use or in file order).
pub(crate) enum Eval<T> {
    InProgress,
    /// `None`: it failed (already reported).
    Done(Option<T>),
}

pub(crate) struct RecordField {
    pub name: String,
    pub span: Span,
    pub value: Option<ConstVal>,
}

pub(crate) struct Checker<'l> {
    pub loader: &'l dyn FileLoader,
    pub sources: SourceMap,
    pub files: Vec<FileData>,
    pub items: Vec<ItemInfo>,
    pub consts: HashMap<ItemId, Eval<ConstVal>>,
    pub records: HashMap<ItemId, Eval<Vec<RecordField>>>,
    pub tables: HashMap<ItemId, Eval<std::sync::Arc<ir::Table>>>,
    /// Models whose standalone check failed (missions using them are not built).
    pub bad_models: HashMap<ItemId, bool>,
    pub diags: Vec<Diagnostic>,
    /// While > 0, diagnostics are dropped (re-instantiating an already checked model).
    pub mute: u32,
    /// Dimensions are checked (false under `units nondimensional`).
    pub dims_on: bool,
    /// The arena expressions are lowered into (a mission's, or a scratch one).
    pub arena: ir::ExprArena,
    /// `def`s being inlined (recursion is E0213).
    pub def_stack: Vec<ItemId>,
    /// Files being loaded, outermost first (import cycle detection).
    pub loading: Vec<resolve::Loading>,
    /// File identity ([`FileLoader::canonical`]) → file index, so a file imported twice, by
    /// whatever path, is read once.
    pub loaded: HashMap<PathBuf, usize>,
    /// Items referred to at least once (W0201 for the rest of the root file).
    pub used: std::collections::HashSet<ItemId>,
    /// Set when folding constants gave a value that is not finite (`1 / 0`, `sqrt(-1)`).
    pub bad_fold: bool,
    /// How deeply [`Checker::lower`] calls nest right now (E0217 past a limit).
    pub depth: u32,
    /// E0217 was reported inside the current outermost expression.
    pub too_deep: bool,
    /// Set when a node of more than [`MAX_ELEMENTS`] entries was built (E0305).
    pub oversized: Option<ir::Shape>,
    /// `(record, field, value)`: record fields whose value is replaced ([`check_with_fields`]).
    pub field_overrides: Vec<(String, String, Vec<f64>)>,
}

impl<'l> Checker<'l> {
    pub fn new(loader: &'l dyn FileLoader) -> Checker<'l> {
        let mut ck = Checker {
            loader,
            sources: SourceMap::default(),
            files: Vec::new(),
            items: Vec::new(),
            consts: HashMap::new(),
            records: HashMap::new(),
            tables: HashMap::new(),
            bad_models: HashMap::new(),
            diags: Vec::new(),
            mute: 0,
            dims_on: true,
            arena: ir::ExprArena::default(),
            def_stack: Vec::new(),
            loading: Vec::new(),
            loaded: HashMap::new(),
            used: std::collections::HashSet::new(),
            bad_fold: false,
            depth: 0,
            too_deep: false,
            oversized: None,
            field_overrides: Vec::new(),
        };
        let text = crate::prelude::prelude_source().to_string();
        let f = ck.load_file(
            crate::prelude::PRELUDE_NAME.to_string(),
            PathBuf::from(crate::prelude::PRELUDE_NAME),
            PathBuf::from(crate::prelude::PRELUDE_NAME),
            text,
        );
        debug_assert_eq!(f, 0);
        ck
    }

    pub fn err(&mut self, d: Diagnostic) {
        if self.mute == 0 {
            self.diags.push(d);
        }
    }

    /// Errors reported so far: an item failed when the count grew while checking it.
    pub(super) fn error_count(&self) -> usize {
        self.diags.iter().filter(|d| d.is_error()).count()
    }

    /// Steps 2 and 3 for the root file `root`.
    fn run(mut self, root: usize) -> CheckResult {
        self.evaluate_in_dependency_order();
        for f in 0..self.files.len() {
            self.check_items(f);
        }
        let mut missions = Vec::new();
        let ast = self.files[root].ast.clone();
        for (i, item) in ast.items.iter().enumerate() {
            if let ast::ItemKind::Mission { .. } = item.kind {
                if let Some(m) = self.check_mission(root, i) {
                    missions.push(m);
                }
            }
        }
        let mut program = ir::Program {
            missions,
            ..ir::Program::default()
        };
        self.check_closed_loop(root, &mut program);
        self.warn_unused(root);
        self.finish(Some(program))
    }

    fn finish(mut self, program: Option<ir::Program>) -> CheckResult {
        let mut seen = std::collections::HashSet::new();
        let mut diags = Vec::new();
        for d in std::mem::take(&mut self.diags) {
            let key = (d.code, d.primary.span, d.message.clone());
            if seen.insert(key) {
                diags.push(d);
            }
        }
        diags.sort_by_key(|d| (d.primary.span.file, d.primary.span.start, !d.is_error()));
        let failed = diags.iter().any(Diagnostic::is_error);
        let index = self.symbol_index();
        CheckResult {
            index,
            sources: self.sources,
            program: if failed { None } else { program },
            diagnostics: diags,
        }
    }
}

#[cfg(test)]
mod tests;
