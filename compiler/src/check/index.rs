//! What a check knows by name, for editors: every file's syntax tree, every named item with the
//! value of a `const` or of a record's fields (SI, as the checker evaluated them), and what
//! each file sees by name. Plain data copied out of the checker's tables at the end of a check.

use std::sync::Arc;

use dsl::{ast, Span};

use super::{Checker, Eval, ItemTag};
use crate::ir;

/// Every named item of a check and the scope of every file.
#[derive(Debug, Clone, Default)]
pub struct Index {
    /// By [`dsl::FileId`]: the file's tree as the checker read it (after recovery).
    pub asts: Vec<Arc<ast::File>>,
    pub items: Vec<ItemSymbol>,
    /// By [`dsl::FileId`]: every name visible in the file (its items, its imports' items, the
    /// prelude's), sorted by name, as an index into [`Index::items`].
    pub scopes: Vec<Vec<(String, usize)>>,
}

/// A named item (`const`, `body`, `vehicle`, `model`, `def`, `mission`, …).
#[derive(Debug, Clone)]
pub struct ItemSymbol {
    pub name: String,
    /// The name where it is defined (its file is the item's file).
    pub span: Span,
    /// Index of the item in its file's `items`.
    pub index: usize,
    /// `"const"`, `"vehicle"`, …: the keyword it is written with.
    pub keyword: &'static str,
    /// A `const`'s value, when it was evaluated.
    pub value: Option<Value>,
    /// A record's fields, in order (empty for other items).
    pub fields: Vec<FieldSymbol>,
}

/// A field of a `body` or `vehicle`.
#[derive(Debug, Clone)]
pub struct FieldSymbol {
    pub name: String,
    pub span: Span,
    pub value: Option<Value>,
}

/// A constant in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Value {
    pub value: ir::Tensor,
    pub dim: ir::Dim,
    /// A unit quaternion (scalar first).
    pub quat: bool,
}

impl Index {
    /// What `name` means in `file` at item level, if anything.
    pub fn lookup(&self, file: dsl::FileId, name: &str) -> Option<&ItemSymbol> {
        let scope = self.scopes.get(file.0 as usize)?;
        let i = scope.binary_search_by(|(n, _)| n.as_str().cmp(name)).ok()?;
        self.items.get(scope[i].1)
    }
}

impl Index {
    /// The keys `check` accepts in the settings block `horizon`, `successive` (`convexify
    /// successive { … }`) or `solver`: the settings checker's own lists (the solver's are
    /// `runtime::Settings`'s), so that an editor never offers a key `check` refuses. `None`
    /// for any other block.
    pub fn setting_keys(block: &str) -> Option<Vec<&'static str>> {
        match block {
            "horizon" => Some(super::settings::HORIZON_KEYS.to_vec()),
            "successive" => Some(super::settings::SUCCESSIVE_KEYS.to_vec()),
            "solver" => Some(runtime::Settings::keys().iter().map(|(k, _)| *k).collect()),
            _ => None,
        }
    }

    /// Every unit of the unit table as (symbol, what it measures, SI factor, dimension).
    pub fn units() -> impl Iterator<Item = (&'static str, &'static str, f64, ir::Dim)> {
        super::units::UNITS
            .iter()
            .map(|u| (u.symbol, u.quantity, u.factor, u.dim))
    }
}

impl Checker<'_> {
    /// The index of everything checked so far.
    pub(crate) fn symbol_index(&self) -> Index {
        let value = |v: &super::ConstVal| Value {
            value: v.value.clone(),
            dim: v.dim,
            quat: v.quat,
        };
        let items = (0..self.items.len())
            .map(|id| {
                let info = &self.items[id];
                let const_value = match self.consts.get(&id) {
                    Some(Eval::Done(Some(v))) => Some(value(v)),
                    _ => None,
                };
                let fields = match self.records.get(&id) {
                    Some(Eval::Done(Some(fields))) => fields
                        .iter()
                        .map(|f| FieldSymbol {
                            name: f.name.clone(),
                            span: f.span,
                            value: f.value.as_ref().map(value),
                        })
                        .collect(),
                    _ => Vec::new(),
                };
                ItemSymbol {
                    name: info.name.clone(),
                    span: info.span,
                    index: info.index,
                    keyword: keyword(info.kind),
                    value: const_value,
                    fields,
                }
            })
            .collect();
        let scopes = self
            .files
            .iter()
            .map(|f| {
                let mut scope: Vec<(String, usize)> =
                    f.scope.iter().map(|(n, id)| (n.clone(), *id)).collect();
                scope.sort();
                scope
            })
            .collect();
        Index {
            asts: self.files.iter().map(|f| f.ast.clone()).collect(),
            items,
            scopes,
        }
    }
}

fn keyword(tag: ItemTag) -> &'static str {
    match tag {
        ItemTag::Const => "const",
        ItemTag::Record(ast::RecordKind::Body) => "body",
        ItemTag::Record(ast::RecordKind::Vehicle) => "vehicle",
        ItemTag::Model => "model",
        ItemTag::Def => "def",
        ItemTag::Mission => "mission",
        ItemTag::Table => "table",
        ItemTag::Simulation => "simulation",
        ItemTag::Campaign => "campaign",
        ItemTag::Sweep => "sweep",
    }
}
