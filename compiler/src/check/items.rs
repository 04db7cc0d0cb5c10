//! Items of a file: `const`s and `body`/`vehicle` records evaluated to SI constants, every model
//! checked on its own, unused items of the root file (W0201).
//!
//! A const or record is evaluated once, on first use or in file order, in a scratch arena; a
//! const that needs itself is E0213. Record fields may refer to earlier fields of the same block.

use dsl::ast::{self, ItemKind};
use dsl::Diagnostic;

use crate::ir::ExprArena;

use super::{Checker, ConstVal, Cx, Eval, ItemId, ItemTag, RecordField};

impl Checker<'_> {
    /// E0213 on an item whose evaluation reached itself (a const, record or table met again
    /// while in progress); `label` says what needed the item's own value.
    pub(super) fn defined_in_terms_of_itself(&mut self, item: ItemId, label: &str) {
        let info = &self.items[item];
        let d = Diagnostic::error(
            "E0213",
            format!("`{}` is defined in terms of itself", info.name),
            info.span,
        )
        .with_label(label);
        self.err(d);
    }

    /// Evaluates (or recalls) the value of a `const`.
    pub fn const_item(&mut self, item: ItemId) -> Option<ConstVal> {
        match self.consts.get(&item) {
            Some(Eval::Done(v)) => return v.clone(),
            Some(Eval::InProgress) => {
                self.defined_in_terms_of_itself(item, "needs its own value");
                self.consts.insert(item, Eval::Done(None));
                return None;
            }
            _ => {}
        }
        self.consts.insert(item, Eval::InProgress);
        let (file, index) = self.item_ast(item);
        let f = self.items[item].file;
        let ItemKind::Const { value, .. } = &file.items[index].kind else {
            return None;
        };
        let saved = self.enter_constant(f);
        let cx = Cx::constant(f);
        let result = self.const_value(&cx, value).map(|(t, v)| ConstVal {
            value: t,
            dim: v.dim,
            quat: v.quat,
        });
        self.leave_constant(saved);
        if !matches!(self.consts.get(&item), Some(Eval::Done(None))) {
            self.consts.insert(item, Eval::Done(result.clone()));
        }
        result
    }

    /// Evaluates (or recalls) the fields of a `body`/`vehicle`.
    pub fn record_item(&mut self, item: ItemId) -> Option<Vec<(String, Option<ConstVal>)>> {
        let out = |fields: &Vec<RecordField>| {
            fields
                .iter()
                .map(|f| (f.name.clone(), f.value.clone()))
                .collect::<Vec<_>>()
        };
        match self.records.get(&item) {
            Some(Eval::Done(Some(fields))) => return Some(out(fields)),
            Some(Eval::Done(None)) => return None,
            Some(Eval::InProgress) => {
                self.defined_in_terms_of_itself(item, "a field needs the record's own value");
                return None;
            }
            _ => {}
        }
        self.records.insert(item, Eval::InProgress);
        let (file, index) = self.item_ast(item);
        let f = self.items[item].file;
        let ItemKind::Record { fields, .. } = &file.items[index].kind else {
            return None;
        };
        let saved = self.enter_constant(f);
        let mut cx = Cx::constant(f);
        let mut result: Vec<RecordField> = Vec::new();
        for field in fields {
            if let Some(first) = result.iter().find(|r| r.name == field.name.name) {
                let d = Diagnostic::error(
                    "E0201",
                    format!("field `{}` is defined twice", field.name.name),
                    field.name.span,
                )
                .with_label("defined again here")
                .with_secondary(first.span, "first defined here");
                self.err(d);
                continue;
            }
            let mut value = self.const_value(&cx, &field.value).map(|(t, v)| ConstVal {
                value: t,
                dim: v.dim,
                quat: v.quat,
            });
            // A campaign's draw or a sweep's case replaces the field's value (same shape).
            let record = &self.items[item].name;
            if let (Some(c), Some((_, _, data))) = (
                value.as_mut(),
                self.field_overrides
                    .iter()
                    .find(|(r, f, _)| r == record && *f == field.name.name),
            ) {
                if data.len() == c.value.data.len() {
                    c.value.data.clone_from(data);
                }
            }
            match &value {
                Some(c) => {
                    let mut v = self.konst(c.value.clone(), c.dim, false);
                    v.quat = c.quat;
                    cx.locals.push((field.name.name.clone(), v));
                }
                None => cx.poison.push(field.name.name.clone()),
            }
            result.push(RecordField {
                name: field.name.name.clone(),
                span: field.name.span,
                value,
            });
        }
        self.leave_constant(saved);
        let fields = out(&result);
        self.records.insert(item, Eval::Done(Some(result)));
        Some(fields)
    }

    /// Switches to a scratch arena and the dimension mode of `file`; diagnostics are reported
    /// (a constant is evaluated once).
    pub(super) fn enter_constant(&mut self, file: usize) -> (ExprArena, bool, u32) {
        let arena = std::mem::take(&mut self.arena);
        let saved = (arena, self.dims_on, self.mute);
        self.dims_on = !self.files[file].nondim;
        self.mute = 0;
        saved
    }

    pub(super) fn leave_constant(&mut self, (arena, dims_on, mute): (ExprArena, bool, u32)) {
        self.arena = arena;
        self.dims_on = dims_on;
        self.mute = mute;
    }

    /// Evaluates every `const` and record of every file, each after the ones it needs, with an
    /// explicit stack: a chain of thousands of consts written in reverse order (`const c0 = c1
    /// + 1 m`, `const c1 = c2 + 1 m`, …) then never nests one evaluation inside another, so it
    /// cannot run out of stack. Dependencies are the names and called `def`s of an item's
    /// expressions, resolved in its file (a `def`'s body counts for every item that calls it;
    /// a name that turns out to be a parameter only evaluates a const early). Items on a
    /// cycle are left to [`Checker::const_item`], which reports it (E0213) as before.
    pub fn evaluate_in_dependency_order(&mut self) {
        const WHITE: u8 = 0;
        const ON_PATH: u8 = 1;
        const DONE: u8 = 2;
        let n = self.items.len();
        let mut state = vec![WHITE; n];
        let mut cyclic = vec![false; n];
        let mut order = Vec::new();
        for root in 0..n {
            if state[root] != WHITE || !self.is_dependency_node(root) {
                continue;
            }
            // (item, its dependencies, the next one to visit)
            let mut path: Vec<(ItemId, Vec<ItemId>, usize)> = vec![(root, self.item_refs(root), 0)];
            state[root] = ON_PATH;
            while let Some((item, deps, next)) = path.last_mut() {
                let Some(&dep) = deps.get(*next) else {
                    state[*item] = DONE;
                    order.push(*item);
                    path.pop();
                    continue;
                };
                *next += 1;
                match state[dep] {
                    WHITE => {
                        state[dep] = ON_PATH;
                        let refs = self.item_refs(dep);
                        path.push((dep, refs, 0));
                    }
                    ON_PATH => {
                        // A cycle: every item on the path from `dep` up is on it.
                        let from = path.iter().position(|(i, _, _)| *i == dep).unwrap_or(0);
                        for (i, _, _) in &path[from..] {
                            cyclic[*i] = true;
                        }
                    }
                    _ => {}
                }
            }
        }
        for id in order {
            if cyclic[id] {
                continue;
            }
            match self.items[id].kind {
                ItemTag::Const => {
                    self.const_item(id);
                }
                ItemTag::Record(_) => {
                    self.record_item(id);
                }
                ItemTag::Table => {
                    self.table_item(id);
                }
                _ => {}
            }
        }
    }

    /// Consts, records and tables are evaluated; `def`s only pass dependencies through.
    fn is_dependency_node(&self, id: ItemId) -> bool {
        matches!(
            self.items[id].kind,
            ItemTag::Const | ItemTag::Record(_) | ItemTag::Def | ItemTag::Table
        )
    }

    /// The consts, records and defs that the expressions of item `id` name.
    fn item_refs(&self, id: ItemId) -> Vec<ItemId> {
        let (file, index) = self.item_ast(id);
        let mut names = Vec::new();
        match &file.items[index].kind {
            ItemKind::Const { value, .. } => collect_refs(value, &mut names),
            ItemKind::Record { fields, .. } => fields
                .iter()
                .for_each(|f| collect_refs(&f.value, &mut names)),
            ItemKind::Def { params, body, .. } => {
                for p in params {
                    if let Some(d) = &p.default {
                        collect_refs(d, &mut names);
                    }
                }
                collect_refs(body, &mut names);
            }
            ItemKind::Table { rows, .. } => rows.iter().for_each(|r| {
                collect_refs(&r.key, &mut names);
                collect_refs(&r.value, &mut names);
            }),
            _ => {}
        }
        let scope = &self.files[self.items[id].file].scope;
        let mut out: Vec<ItemId> = names
            .iter()
            .filter_map(|n| scope.get(&n.name).copied())
            .filter(|&d| d != id && self.is_dependency_node(d))
            .collect();
        out.dedup();
        out
    }

    /// Evaluates every const and record of `file` and checks its models.
    pub fn check_items(&mut self, file: usize) {
        let ids: Vec<ItemId> = (0..self.items.len())
            .filter(|&i| self.items[i].file == file)
            .collect();
        for id in ids {
            match self.items[id].kind {
                ItemTag::Const => {
                    self.const_item(id);
                }
                ItemTag::Record(_) => {
                    self.record_item(id);
                }
                // The prelude's models are checked on first use (`model_ok`): most
                // missions use one of them, and the others cost a check for nothing.
                ItemTag::Model if file == 0 => {}
                ItemTag::Model => self.check_model(id),
                ItemTag::Def => self.check_def_names(id),
                ItemTag::Table => {
                    self.table_item(id);
                }
                ItemTag::Mission | ItemTag::Simulation | ItemTag::Campaign | ItemTag::Sweep => {}
            }
        }
    }

    /// Names in a `def` body that resolve nowhere (reported even when the def is never called).
    fn check_def_names(&mut self, item: ItemId) {
        let (file, index) = self.item_ast(item);
        let ItemKind::Def { params, body, .. } = &file.items[index].kind else {
            return;
        };
        let f = self.items[item].file;
        for (i, p) in params.iter().enumerate() {
            if let Some(first) = params[..i].iter().find(|q| q.name.name == p.name.name) {
                let d = Diagnostic::error(
                    "E0201",
                    format!("parameter `{}` is defined twice", p.name.name),
                    p.name.span,
                )
                .with_label("defined again here")
                .with_secondary(first.name.span, "first defined here")
                .with_help("rename one of them");
                self.err(d);
            }
        }
        let mut local: Vec<&str> = params.iter().map(|p| p.name.name.as_str()).collect();
        let mut names = Vec::new();
        for p in params {
            if let Some(d) = &p.default {
                collect_names(d, &mut names);
            }
        }
        collect_names(body, &mut names);
        local.extend_from_slice(super::resolve::BUILTIN_VALUES);
        for id in names {
            if local.contains(&id.name.as_str()) || self.files[f].scope.contains_key(&id.name) {
                continue;
            }
            let mut d = Diagnostic::error("E0202", format!("unknown name `{}`", id.name), id.span)
                .with_label("not a parameter of this `def` nor a global name");
            let s = self.suggest_value(f, &id.name, |k| k == ItemTag::Const, &local);
            if let Some(s) = s {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            self.err(d);
        }
    }

    /// W0201 for consts and defs of the root file that nothing uses (when it has a mission).
    pub fn warn_unused(&mut self, root: usize) {
        let has_mission = self
            .items
            .iter()
            .any(|i| i.file == root && i.kind == ItemTag::Mission);
        if !has_mission {
            return;
        }
        for id in 0..self.items.len() {
            let info = &self.items[id];
            let failed = matches!(self.consts.get(&id), Some(Eval::Done(None)));
            if info.file != root || self.used.contains(&id) || failed {
                continue;
            }
            let failed = failed || matches!(self.tables.get(&id), Some(Eval::Done(None)));
            if !failed && matches!(info.kind, ItemTag::Const | ItemTag::Def | ItemTag::Table) {
                let d = Diagnostic::warning(
                    "W0201",
                    format!(
                        "unused {} `{}`",
                        match info.kind {
                            ItemTag::Def => "def",
                            ItemTag::Table => "table",
                            _ => "const",
                        },
                        info.name
                    ),
                    info.span,
                )
                .with_label("never used")
                .with_help("remove it, or use it in a mission");
                self.diags.push(d);
            }
        }
    }
}

/// Every plain name (not a call's function, not a record's field) in `e`.
pub(crate) fn collect_names<'a>(e: &'a ast::Expr, out: &mut Vec<&'a ast::Ident>) {
    walk_names(e, false, out);
}

/// Every plain name and every called function's name in `e`.
fn collect_refs<'a>(e: &'a ast::Expr, out: &mut Vec<&'a ast::Ident>) {
    walk_names(e, true, out);
}

fn walk_names<'a>(e: &'a ast::Expr, calls: bool, out: &mut Vec<&'a ast::Ident>) {
    use ast::ExprKind as K;
    let walk = |x: &'a ast::Expr, out: &mut Vec<&'a ast::Ident>| walk_names(x, calls, out);
    match &e.kind {
        K::Name(id) => out.push(id),
        K::Number { .. } => {}
        K::Vector { elems, .. } => elems.iter().for_each(|x| walk(x, out)),
        K::Field { base, .. } => walk(base, out),
        K::Index { base, index } => {
            walk(base, out);
            walk(index, out);
        }
        K::Call { func, args } => {
            if calls {
                out.push(func);
            }
            args.iter().for_each(|a| walk(&a.value, out));
        }
        K::Neg(a) | K::Paren(a) => walk(a, out),
        K::Binary { lhs, rhs, .. } => {
            walk(lhs, out);
            walk(rhs, out);
        }
        K::In { value, lo, hi } => {
            walk(value, out);
            walk(lo, out);
            walk(hi, out);
        }
        K::Range { lo, hi } => {
            walk(lo, out);
            walk(hi, out);
        }
    }
}
