//! What a name at a position means, from one check's [`Index`]: the references of a file with
//! what each one names, and from them hover text, definitions, completions and the outline.
//!
//! Names resolve as the checker resolves them: the locals of the enclosing item first (a
//! model's params, states, controls, lets and outputs; a mission's inputs and its model's
//! names; a def's parameters; a record's earlier fields), then the file's scope (its items,
//! its imports', the prelude's), then the built-ins.

use compiler::check::{builtin, CheckResult, Index, ItemSymbol, Value, BUILTINS, BUILTIN_VALUES};
use compiler::ir::{Dim, Shape};
use dsl::ast::{self, ExprKind, ItemKind, MissionStmtKind, ModelStmtKind};
use dsl::{FileId, Span};

/// What a name refers to.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// An item, by index into [`Index::items`].
    Item(usize),
    /// Field `field` of the record `Index::items[item]`.
    Field { item: usize, field: usize },
    /// A name local to an item: a model's param/state/…, a mission input, a def parameter.
    Local(Local),
    /// `t`, `tf`, `tau`, `up`, or a built-in function.
    Builtin(String),
}

impl Target {
    /// Whether two references name the same thing: a local by where it is defined (the same
    /// model state seen from the model and from a mission), everything else by identity.
    pub fn same(&self, other: &Target) -> bool {
        match (self, other) {
            (Target::Local(a), Target::Local(b)) => a.span == b.span,
            (a, b) => a == b,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Local {
    pub name: String,
    /// `"state"`, `"control"`, `"param"`, `"let"`, `"output"`, `"input"`, `"parameter"`.
    pub kind: &'static str,
    /// The type as written (`vec3[m]`), for params, states and controls.
    pub ty: Option<String>,
    /// Where it is defined.
    pub span: Span,
    pub doc: Option<String>,
}

/// One use or definition of a name in a file.
#[derive(Debug, Clone)]
pub struct Reference {
    pub span: Span,
    pub target: Target,
}

/// The references of one file of a check.
pub struct FileAnalysis<'a> {
    pub result: &'a CheckResult,
    pub file: FileId,
    pub refs: Vec<Reference>,
}

impl<'a> FileAnalysis<'a> {
    pub fn new(result: &'a CheckResult, file: FileId) -> FileAnalysis<'a> {
        let mut w = Walker {
            index: &result.index,
            result,
            file,
            refs: Vec::new(),
        };
        if let Some(ast) = result.index.asts.get(file.0 as usize) {
            for item in &ast.items {
                w.item(&item.kind);
            }
        }
        FileAnalysis {
            result,
            file,
            refs: w.refs,
        }
    }

    /// The reference whose span holds byte `offset` (touching its end counts, so that a
    /// cursor right after a name still finds it).
    pub fn at(&self, offset: usize) -> Option<&Reference> {
        let offset = offset as u32;
        self.refs
            .iter()
            .filter(|r| r.span.start <= offset && offset <= r.span.end)
            .min_by_key(|r| (r.span.len(), r.span.start))
    }

    /// Every reference to `target` in every file of the check (the file itself, its imports,
    /// the prelude), its definition among them, in file and then text order. Each file is
    /// walked as [`FileAnalysis::new`] walks this one, so a reference is found exactly where
    /// go to definition would resolve it to `target`.
    pub fn references(&self, target: &Target) -> Vec<Span> {
        let mut out: Vec<Span> = (0..self.result.index.asts.len())
            .flat_map(|f| {
                let a = FileAnalysis::new(self.result, FileId(f as u32));
                a.refs
                    .into_iter()
                    .filter(|r| r.target.same(target))
                    .map(|r| r.span)
                    .collect::<Vec<_>>()
            })
            .collect();
        out.sort_by_key(|s| (s.file.0, s.start, s.end));
        out.dedup();
        out
    }

    /// Where `target` is defined (`None` for built-ins).
    pub fn definition(&self, target: &Target) -> Option<Span> {
        let index = &self.result.index;
        match target {
            Target::Item(i) => index.items.get(*i).map(|s| s.span),
            Target::Field { item, field } => index
                .items
                .get(*item)
                .and_then(|s| s.fields.get(*field))
                .map(|f| f.span),
            Target::Local(l) => Some(l.span),
            Target::Builtin(_) => None,
        }
    }

    /// Markdown for `target`: a code line with kind, type, unit and value where known, what it
    /// belongs to, and its doc comment.
    pub fn hover(&self, target: &Target) -> String {
        let index = &self.result.index;
        let (code, about, doc) = match target {
            Target::Item(i) => {
                let Some(s) = index.items.get(*i) else {
                    return String::new();
                };
                let item = item_ast(index, s);
                let code = item_signature(s, item);
                let about = self.file_note(s.span.file);
                (code, about, item.and_then(|it| it.doc.clone()))
            }
            Target::Field { item, field } => {
                let Some(s) = index.items.get(*item) else {
                    return String::new();
                };
                let Some(f) = s.fields.get(*field) else {
                    return String::new();
                };
                let code = match &f.value {
                    Some(v) => format!("{}: {}", f.name, typed_value(v)),
                    None => f.name.clone(),
                };
                let doc = item_ast(index, s).and_then(|it| match &it.kind {
                    ItemKind::Record { fields, .. } => fields
                        .iter()
                        .find(|x| x.name.span == f.span)
                        .and_then(|x| x.doc.clone()),
                    _ => None,
                });
                let about = format!(
                    "field of {} `{}`{}",
                    s.keyword,
                    s.name,
                    self.file_note(s.span.file)
                );
                (code, about, doc)
            }
            Target::Local(l) => {
                let code = match &l.ty {
                    Some(ty) => format!("{} {}: {ty}", l.kind, l.name),
                    None => format!("{} {}", l.kind, l.name),
                };
                (code, String::new(), l.doc.clone())
            }
            Target::Builtin(name) => (name.clone(), builtin_doc(name), None),
        };
        let mut out = format!("```descent\n{code}\n```");
        if !about.is_empty() {
            out.push_str(&format!("\n\n{}", about.trim_start_matches(' ')));
        }
        if let Some(doc) = doc {
            out.push_str(&format!("\n\n---\n\n{doc}"));
        }
        out
    }

    /// ` (in lib/mars.descent)` for an item of another file.
    fn file_note(&self, file: FileId) -> String {
        if file == self.file {
            return String::new();
        }
        let name = self
            .result
            .sources
            .files
            .get(file.0 as usize)
            .map_or("?", |f| f.name.as_str());
        format!(" (in `{name}`)")
    }

    /// Completions at byte `offset` of `text`: the fields of a record after `Record.`,
    /// otherwise the locals of the enclosing item, the names in scope and the built-ins.
    /// Each is (label, kind, detail).
    pub fn completions(&self, text: &str, offset: usize) -> Vec<Completion> {
        let offset = floor_boundary(text, offset.min(text.len()));
        let before = &text[..offset];
        let word_start = before
            .char_indices()
            .rev()
            .take_while(|(_, c)| is_name_char(*c))
            .last()
            .map_or(offset, |(i, _)| i);
        let index = &self.result.index;
        if unit_position(&before[..word_start]) {
            return Index::units()
                .map(|(symbol, quantity, factor, dim)| Completion {
                    label: symbol.to_string(),
                    kind: CompletionKind::Unit,
                    detail: Some(match unit_name(dim) {
                        Some(si) if factor != 1.0 => format!("{quantity}: {} {si}", number(factor)),
                        _ => quantity.to_string(),
                    }),
                })
                .collect();
        }
        if let Some((model, open)) = model_call(&before[..word_start]) {
            return self.model_params(model, &written_names(text, open, '(', ')', offset));
        }
        if let Some((block, open)) = settings_block(&before[..word_start]) {
            let keys = Index::setting_keys(block).unwrap_or_default();
            let detail = match block {
                "successive" => "convexify successive setting".to_string(),
                b => format!("{b} setting"),
            };
            let written = written_names(text, open, '{', '}', offset);
            return keys
                .into_iter()
                .filter(|k| !written.iter().any(|w| w == k))
                .map(|k| Completion {
                    label: k.to_string(),
                    kind: CompletionKind::Key,
                    detail: Some(detail.clone()),
                })
                .collect();
        }
        if let Some(base) = before[..word_start].strip_suffix('.') {
            let base_start = base
                .char_indices()
                .rev()
                .take_while(|(_, c)| is_name_char(*c))
                .last()
                .map_or(base.len(), |(i, _)| i);
            let name = &base[base_start..];
            return match index.lookup(self.file, name) {
                Some(s) if !s.fields.is_empty() => s
                    .fields
                    .iter()
                    .map(|f| Completion {
                        label: f.name.clone(),
                        kind: CompletionKind::Field,
                        detail: f.value.as_ref().map(typed_value),
                    })
                    .collect(),
                _ => Vec::new(),
            };
        }
        let mut out: Vec<Completion> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut push = |c: Completion| {
            if seen.insert(c.label.clone()) {
                out.push(c);
            }
        };
        for l in self.locals_at(offset) {
            push(Completion {
                label: l.name.clone(),
                kind: CompletionKind::Variable,
                detail: Some(match &l.ty {
                    Some(ty) => format!("{} {ty}", l.kind),
                    None => l.kind.to_string(),
                }),
            });
        }
        if let Some(scope) = index.scopes.get(self.file.0 as usize) {
            for (name, i) in scope {
                let Some(s) = index.items.get(*i) else {
                    continue;
                };
                push(Completion {
                    label: name.clone(),
                    kind: match s.keyword {
                        "const" => CompletionKind::Constant,
                        "def" => CompletionKind::Function,
                        "model" => CompletionKind::Class,
                        _ => CompletionKind::Struct,
                    },
                    detail: Some(match &s.value {
                        Some(v) => format!("const {}", typed_value(v)),
                        None => s.keyword.to_string(),
                    }),
                });
            }
        }
        for name in BUILTIN_VALUES {
            push(Completion {
                label: name.to_string(),
                kind: CompletionKind::Constant,
                detail: Some(builtin_doc(name)),
            });
        }
        for b in BUILTINS {
            push(Completion {
                label: b.name.to_string(),
                kind: CompletionKind::Function,
                detail: Some(b.summary()),
            });
        }
        out
    }

    /// The params of the model `name` in scope, with their types and units, but those in
    /// `written`.
    fn model_params(&self, name: &str, written: &[String]) -> Vec<Completion> {
        let index = &self.result.index;
        let Some(item) = index
            .lookup(self.file, name)
            .and_then(|s| item_ast(index, s))
        else {
            return Vec::new();
        };
        let ItemKind::Model { stmts, .. } = kind_of(&item.kind) else {
            return Vec::new();
        };
        stmts
            .iter()
            .filter_map(|st| match &st.kind {
                ModelStmtKind::Param { name, ty, default } => {
                    if written.contains(&name.name) {
                        return None;
                    }
                    let mut detail = format!("param {}", type_text(ty));
                    if let Some(d) = default {
                        detail.push_str(&format!(" = {}", dsl::format_expr(d)));
                    }
                    Some(Completion {
                        label: name.name.clone(),
                        kind: CompletionKind::Field,
                        detail: Some(detail),
                    })
                }
                _ => None,
            })
            .collect()
    }

    /// The locals of the item around `offset`.
    fn locals_at(&self, offset: usize) -> Vec<Local> {
        let Some(ast) = self.result.index.asts.get(self.file.0 as usize) else {
            return Vec::new();
        };
        let offset = offset as u32;
        let w = Walker {
            index: &self.result.index,
            result: self.result,
            file: self.file,
            refs: Vec::new(),
        };
        ast.items
            .iter()
            .find(|it| it.span.start <= offset && offset <= it.span.end)
            .map(|it| w.locals_of(&it.kind))
            .unwrap_or_default()
    }
}

#[derive(Debug, Clone)]
pub struct Completion {
    pub label: String,
    pub kind: CompletionKind,
    pub detail: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CompletionKind {
    Field,
    Variable,
    Constant,
    Function,
    Class,
    Struct,
    /// A unit after a number (`3100 N`) or in a type (`vec3[m/s]`).
    Unit,
    /// A key of a settings block.
    Key,
}

/// Whether `before` (the text up to the word being typed) leaves room for a unit only: after a
/// number literal or a vector literal and a space on its line (`3100 N`, `[0, 0, 0] m`), after `/` or `*`
/// between the symbols of such a unit (`9.807 m/s^2`), or inside a type's brackets
/// (`vec3[m/s]`).
fn unit_position(before: &str) -> bool {
    let mut s = before;
    // Back over the `symbol^exponent/` pieces of a unit being written.
    while let Some(rest) = s.strip_suffix('/').or_else(|| s.strip_suffix('*')) {
        let rest = strip_exponent(rest);
        let start = rest
            .char_indices()
            .rev()
            .take_while(|(_, c)| c.is_alphabetic() || *c == '%')
            .last()
            .map_or(rest.len(), |(i, _)| i);
        if !Index::units().any(|(symbol, ..)| symbol == &rest[start..]) {
            return false;
        }
        s = &rest[..start];
    }
    if let Some(head) = s.strip_suffix('[') {
        let ty = head
            .char_indices()
            .rev()
            .take_while(|(_, c)| is_name_char(*c))
            .last()
            .map_or("", |(i, _)| &head[i..]);
        return matches!(ty, "scalar" | "quat" | "mat3")
            || ty
                .strip_prefix("vec")
                .is_some_and(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()));
    }
    let trimmed = s.trim_end();
    if trimmed.len() == s.len() || s[trimmed.len()..].contains('\n') {
        return false; // a unit is written after a space, on the number's line
    }
    if let Some(inner) = trimmed.strip_suffix(']') {
        // A vector literal, not an index: its `[` follows no name or closing bracket.
        let mut depth = 0usize;
        for (i, c) in inner.char_indices().rev() {
            match c {
                ']' => depth += 1,
                '[' if depth > 0 => depth -= 1,
                '[' => {
                    let prev = inner[..i].trim_end().chars().next_back();
                    return !prev.is_some_and(|p| is_name_char(p) || p == ')' || p == ']');
                }
                _ => {}
            }
        }
        return false;
    }
    let token = trimmed
        .char_indices()
        .rev()
        .take_while(|(_, c)| is_name_char(*c) || *c == '.')
        .last()
        .map_or("", |(i, _)| &trimmed[i..]);
    token.starts_with(|c: char| c.is_ascii_digit())
}

/// `m/s` from `m/s^2` or `m/s^-2`; the text itself without an exponent.
fn strip_exponent(s: &str) -> &str {
    let t = s.trim_end_matches(|c: char| c.is_ascii_digit());
    if t.len() == s.len() {
        return s;
    }
    let t = t.strip_suffix('-').unwrap_or(t);
    t.strip_suffix('^').unwrap_or(s)
}

/// The settings block whose key is being typed at the end of `before` (`"horizon"`,
/// `"successive"` for `convexify successive`, `"solver"`) and the offset of its `{`: the word
/// starts its line (or follows the block's `{`), and the innermost unclosed `{` before it ends
/// that block's header. Read from the text, so that it works while the line does not parse
/// yet.
fn settings_block(before: &str) -> Option<(&'static str, usize)> {
    let line = &before[before.rfind('\n').map_or(0, |i| i + 1)..];
    let prefix = line.trim();
    if !(prefix.is_empty() || prefix.ends_with('{')) {
        return None;
    }
    let (i, header) = unclosed(before, '{', '}')?;
    let header: Vec<&str> = header.split_whitespace().collect();
    let block = match header.as_slice() {
        [.., "horizon"] => "horizon",
        [.., "convexify", "successive"] => "successive",
        [.., "solver"] => "solver",
        _ => return None,
    };
    Some((block, i))
}

/// The model whose params are being written at the end of `before` (`model point_mass(g = …,
/// |`) and the offset of its `(`: the innermost unclosed `(` follows `model name` at the start
/// of its line, and the word starts an argument (right after the `(` or a `,`).
fn model_call(before: &str) -> Option<(&str, usize)> {
    if !(before.trim_end().ends_with('(') || before.trim_end().ends_with(',')) {
        return None;
    }
    let (i, header) = unclosed(before, '(', ')')?;
    match header.split_whitespace().collect::<Vec<_>>().as_slice() {
        ["model", name] => Some((name, i)),
        _ => None,
    }
}

/// The innermost unclosed `open` of `before` (comments skipped): its offset and the text of
/// its line before it.
fn unclosed(before: &str, open: char, close: char) -> Option<(usize, &str)> {
    let mut depth = 0usize;
    let mut line_end = before.len();
    for line in before[..line_end].rsplit('\n') {
        let line_start = line_end - line.len();
        let code = line.split("//").next().unwrap_or("");
        for (i, c) in code.char_indices().rev() {
            if c == close {
                depth += 1;
            } else if c == open && depth > 0 {
                depth -= 1;
            } else if c == open {
                return Some((line_start + i, &code[..i]));
            }
        }
        line_end = line_start.saturating_sub(1);
    }
    None
}

/// The names already given a value (`name =`) at the top level of the bracket opened at
/// `open` of `text` (up to its closing bracket or the end), but the word being typed at
/// `cursor`: the keys of a settings block or the params of a model call written so far,
/// before or after the cursor.
fn written_names(text: &str, open: usize, lo: char, hi: char, cursor: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut name: Option<(usize, usize)> = None; // the last name at depth 1 and its start
    let body = text.get(open..).unwrap_or("");
    let mut chars = body.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        if c == '/' && chars.peek().is_some_and(|(_, n)| *n == '/') {
            while chars.peek().is_some_and(|(_, n)| *n != '\n') {
                chars.next();
            }
            continue;
        }
        if c == lo || c == '(' || c == '[' || c == '{' {
            depth += 1;
        } else if c == hi || c == ')' || c == ']' || c == '}' {
            depth = depth.saturating_sub(1);
            if depth == 0 {
                break;
            }
        } else if depth == 1 && is_name_char(c) {
            let start = i;
            let mut end = i + c.len_utf8();
            while let Some((j, n)) = chars.peek().copied() {
                if !is_name_char(n) {
                    break;
                }
                end = j + n.len_utf8();
                chars.next();
            }
            name = Some((start, end));
            continue;
        } else if depth == 1 && c == '=' {
            let is_comparison = chars.peek().is_some_and(|(_, n)| *n == '=');
            if let Some((s, e)) = name.take() {
                let typed = open + s < cursor && cursor <= open + e;
                if !is_comparison && !typed {
                    out.push(body[s..e].to_string());
                }
            }
            continue;
        }
        if !c.is_whitespace() {
            name = None;
        }
    }
    out
}

fn is_name_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

fn floor_boundary(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The AST of an item of the index.
pub fn item_ast<'i>(index: &'i Index, s: &ItemSymbol) -> Option<&'i ast::Item> {
    index.asts.get(s.span.file.0 as usize)?.items.get(s.index)
}

/// The item's kind as written, through a broken item to what of it parsed.
fn kind_of(kind: &ItemKind) -> &ItemKind {
    match kind {
        ItemKind::Error(b) => b.partial.as_deref().map_or(kind, kind_of),
        k => k,
    }
}

/// `const g_e: scalar [m/s^2] = 9.807 m/s^2`, `vehicle Lander`, `model point_mass` with its
/// declarations, `def glide_slope(r, angle, apex = final(r))`.
fn item_signature(s: &ItemSymbol, item: Option<&ast::Item>) -> String {
    let head = format!("{} {}", s.keyword, s.name);
    if let Some(v) = &s.value {
        return format!("{head}: {}", typed_value(v));
    }
    let Some(item) = item else { return head };
    match kind_of(&item.kind) {
        ItemKind::Def { params, .. } => {
            let params: Vec<String> = params
                .iter()
                .map(|p| match &p.default {
                    Some(d) => format!("{} = {}", p.name.name, dsl::format_expr(d)),
                    None => p.name.name.clone(),
                })
                .collect();
            format!("{head}({})", params.join(", "))
        }
        ItemKind::Model { stmts, .. } => {
            let decls: Vec<String> = stmts
                .iter()
                .filter_map(|st| match &st.kind {
                    ModelStmtKind::Param { name, ty, .. } => {
                        Some(format!("    param {}: {}", name.name, type_text(ty)))
                    }
                    ModelStmtKind::State { name, ty } => {
                        Some(format!("    state {}: {}", name.name, type_text(ty)))
                    }
                    ModelStmtKind::Control { name, ty } => {
                        Some(format!("    control {}: {}", name.name, type_text(ty)))
                    }
                    ModelStmtKind::Output { name, .. } => Some(format!("    output {}", name.name)),
                    _ => None,
                })
                .collect();
            format!("{head} {{\n{}\n}}", decls.join("\n"))
        }
        ItemKind::Record { fields, .. } => format!("{head}  // {} fields", fields.len()),
        _ => head,
    }
}

/// A type as the formatter writes it: `vec3[m/s]`, `scalar`.
fn type_text(ty: &ast::TypeExpr) -> String {
    let kind = match ty.kind {
        ast::TypeKind::Scalar => "scalar".to_string(),
        ast::TypeKind::Vec(n) => format!("vec{n}"),
        ast::TypeKind::Quat => "quat".to_string(),
        ast::TypeKind::Mat3 => "mat3".to_string(),
    };
    match &ty.unit {
        Some(u) => format!("{kind}[{u}]"),
        None => kind,
    }
}

/// `scalar [N] = 13258.2 N`, `vec3 [m/s^2] = [0, 0, -3.7114] m/s^2`, `scalar = 6`.
pub fn typed_value(v: &Value) -> String {
    let ty = if v.quat {
        "quat".to_string()
    } else {
        match v.value.shape {
            Shape::Scalar => "scalar".to_string(),
            Shape::Vector(n) => format!("vec{n}"),
            Shape::Matrix(3, 3) => "mat3".to_string(),
            Shape::Matrix(r, c) => format!("mat{r}x{c}"),
        }
    };
    let unit = unit_name(v.dim);
    let numbers = match v.value.shape {
        Shape::Scalar => v.value.data.first().map_or(String::new(), |x| number(*x)),
        Shape::Vector(_) => bracket(&v.value.data),
        Shape::Matrix(r, c) => {
            let rows: Vec<String> = (0..r)
                .map(|i| bracket(v.value.data.get(i * c..(i + 1) * c).unwrap_or(&[])))
                .collect();
            format!("[{}]", rows.join(", "))
        }
    };
    match unit {
        Some(u) => format!("{ty} [{u}] = {numbers} {u}"),
        None => format!("{ty} = {numbers}"),
    }
}

fn bracket(xs: &[f64]) -> String {
    let parts: Vec<String> = xs.iter().map(|x| number(*x)).collect();
    format!("[{}]", parts.join(", "))
}

/// Six significant digits, trailing zeros dropped: `13258.2`, `0.000523`, `1.5e-09`.
pub fn number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    if (-4..7).contains(&magnitude) {
        let decimals = (5 - magnitude).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{x:.5e}");
        match s.split_once('e') {
            Some((m, e)) => {
                let m = if m.contains('.') {
                    m.trim_end_matches('0').trim_end_matches('.')
                } else {
                    m
                };
                format!("{m}e{e}")
            }
            None => s,
        }
    }
}

/// The SI unit of a dimension, by its name where it has one (`N`), `None` when dimensionless.
pub fn unit_name(d: Dim) -> Option<String> {
    if d == Dim::NONE {
        return None;
    }
    let named = [
        ((1, 1, -2), "N"),
        ((1, 2, -2), "J"),
        ((1, 2, -3), "W"),
        ((1, -1, -2), "Pa"),
        ((1, 1, -1), "N*s"),
    ];
    let key = (d.mass, d.length, d.time);
    Some(
        named
            .iter()
            .find(|(k, _)| *k == key)
            .map_or_else(|| d.to_string(), |(_, n)| n.to_string()),
    )
}

/// A built-in value's meaning, or a built-in function's signature and rule (check/builtins.rs).
fn builtin_doc(name: &str) -> String {
    match name {
        "t" => "built-in: the time since the start of the mission [s]".to_string(),
        "tf" => "built-in: the final time (the horizon's length) [s]".to_string(),
        "tau" => "built-in: the normalized time t / tf, from 0 to 1".to_string(),
        "up" => "built-in: the unit vector of the altitude axis (`frame up = …`)".to_string(),
        _ => match builtin(name) {
            Some(b) => format!("built-in function: {}", b.summary()),
            None => "built-in function".to_string(),
        },
    }
}

/// Collects the references of one file.
struct Walker<'a> {
    index: &'a Index,
    result: &'a CheckResult,
    file: FileId,
    refs: Vec<Reference>,
}

impl Walker<'_> {
    fn push(&mut self, span: Span, target: Target) {
        if span.file == self.file {
            self.refs.push(Reference { span, target });
        }
    }

    fn item_target(&self, name: &str) -> Option<Target> {
        let scope = self.index.scopes.get(self.file.0 as usize)?;
        let i = scope.binary_search_by(|(n, _)| n.as_str().cmp(name)).ok()?;
        Some(Target::Item(scope[i].1))
    }

    fn resolve(&self, name: &str, locals: &[Local]) -> Option<Target> {
        if let Some(l) = locals.iter().rev().find(|l| l.name == name) {
            return Some(Target::Local(l.clone()));
        }
        if let Some(t) = self.item_target(name) {
            return Some(t);
        }
        (BUILTIN_VALUES.contains(&name) || builtin(name).is_some())
            .then(|| Target::Builtin(name.to_string()))
    }

    fn item(&mut self, kind: &ItemKind) {
        if let Some(name) = kind.name() {
            if let Some(t) = self.item_target(&name.name) {
                // Only the item that defines it (not a redefinition's first definition).
                if let Target::Item(i) = &t {
                    if self.index.items.get(*i).map(|s| s.span) == Some(name.span) {
                        self.push(name.span, t);
                    }
                }
            }
        }
        let locals = self.locals_of(kind);
        match kind {
            ItemKind::Const { value, .. } => self.expr(value, &locals),
            ItemKind::Record { name, fields, .. } => {
                let item = self.item_target(&name.name);
                let mut earlier: Vec<Local> = Vec::new();
                for (i, f) in fields.iter().enumerate() {
                    self.expr(&f.value, &earlier);
                    if let Some(Target::Item(item)) = item {
                        let is_field = self
                            .index
                            .items
                            .get(item)
                            .and_then(|s| s.fields.get(i))
                            .is_some_and(|x| x.span == f.name.span);
                        if is_field {
                            self.push(f.name.span, Target::Field { item, field: i });
                        }
                    }
                    earlier.push(Local {
                        name: f.name.name.clone(),
                        kind: "field",
                        ty: None,
                        span: f.name.span,
                        doc: f.doc.clone(),
                    });
                }
                // Uses of earlier fields resolve to the record's fields.
                if let Some(Target::Item(item)) = item {
                    let fields = self.index.items.get(item).map(|s| &s.fields);
                    for r in &mut self.refs {
                        if let Target::Local(l) = &r.target {
                            if l.kind == "field" {
                                if let Some(j) =
                                    fields.and_then(|fs| fs.iter().position(|x| x.span == l.span))
                                {
                                    r.target = Target::Field { item, field: j };
                                }
                            }
                        }
                    }
                }
            }
            ItemKind::Model { stmts, .. } => {
                for st in stmts {
                    match &st.kind {
                        ModelStmtKind::Param { name, default, .. } => {
                            self.local_def(name, &locals);
                            if let Some(d) = default {
                                self.expr(d, &locals);
                            }
                        }
                        ModelStmtKind::State { name, .. } | ModelStmtKind::Control { name, .. } => {
                            self.local_def(name, &locals)
                        }
                        ModelStmtKind::Let { name, value }
                        | ModelStmtKind::Output { name, value } => {
                            self.local_def(name, &locals);
                            self.expr(value, &locals);
                        }
                        ModelStmtKind::Der { state, value } => {
                            self.local_def(state, &locals);
                            self.expr(value, &locals);
                        }
                    }
                }
            }
            ItemKind::Def { params, body, .. } => {
                for p in params {
                    self.local_def(&p.name, &locals);
                    if let Some(d) = &p.default {
                        self.expr(d, &locals);
                    }
                }
                self.expr(body, &locals);
            }
            ItemKind::Mission { stmts, .. } => {
                let model_locals = self.model_locals_of_mission(stmts);
                for st in stmts {
                    self.mission_stmt(&st.kind, &locals, &model_locals);
                }
            }
            ItemKind::Error(b) => {
                if let Some(p) = &b.partial {
                    self.item(p);
                }
            }
            _ => {}
        }
    }

    fn mission_stmt(&mut self, kind: &MissionStmtKind, locals: &[Local], model: &[Local]) {
        let fields = |w: &mut Self, fs: &[ast::Field]| {
            for f in fs {
                w.expr(&f.value, locals);
            }
        };
        match kind {
            MissionStmtKind::Model { name, args } => {
                if let Some(t) = self.item_target(&name.name) {
                    self.push(name.span, t);
                }
                for a in args {
                    if let Some(n) = &a.name {
                        if let Some(l) =
                            model.iter().find(|l| l.name == n.name && l.kind == "param")
                        {
                            self.push(n.span, Target::Local(l.clone()));
                        }
                    }
                    self.expr(&a.value, locals);
                }
            }
            MissionStmtKind::Frame { .. } => {}
            MissionStmtKind::Input { name, value } => {
                self.local_def(name, locals);
                self.expr(value, locals);
            }
            MissionStmtKind::Boundary { conditions, .. } => {
                for c in conditions {
                    self.expr(c, locals);
                }
            }
            MissionStmtKind::Objective { value, .. } => self.expr(value, locals),
            MissionStmtKind::SubjectTo { constraints } => self.constraints(constraints, locals),
            MissionStmtKind::Horizon { fields: fs }
            | MissionStmtKind::Solver { fields: fs }
            | MissionStmtKind::Guess { fields: fs } => fields(self, fs),
            MissionStmtKind::Convexify { fields: fs, .. } => {
                if let Some(fs) = fs {
                    fields(self, fs)
                }
            }
        }
    }

    fn constraints(&mut self, cs: &[ast::ConstraintStmt], locals: &[Local]) {
        for c in cs {
            match &c.kind {
                ast::ConstraintKind::Expr(e) => self.expr(e, locals),
                ast::ConstraintKind::During { start, end, body } => {
                    self.expr(start, locals);
                    self.expr(end, locals);
                    self.constraints(body, locals);
                }
            }
        }
    }

    fn local_def(&mut self, name: &ast::Ident, locals: &[Local]) {
        if let Some(l) = locals.iter().find(|l| l.name == name.name) {
            self.push(name.span, Target::Local(l.clone()));
        }
    }

    fn expr(&mut self, e: &ast::Expr, locals: &[Local]) {
        match &e.kind {
            ExprKind::Number { .. } => {}
            ExprKind::Vector { elems, .. } => {
                for x in elems {
                    self.expr(x, locals);
                }
            }
            ExprKind::Name(id) => {
                if let Some(t) = self.resolve(&id.name, locals) {
                    self.push(id.span, t);
                }
            }
            ExprKind::Field { base, field } => {
                self.expr(base, locals);
                if let ExprKind::Name(b) = &base.kind {
                    if let Some(Target::Item(item)) = self.resolve(&b.name, locals) {
                        let j = self
                            .index
                            .items
                            .get(item)
                            .and_then(|s| s.fields.iter().position(|f| f.name == field.name));
                        if let Some(field_ix) = j {
                            self.push(
                                field.span,
                                Target::Field {
                                    item,
                                    field: field_ix,
                                },
                            );
                        }
                    }
                }
            }
            ExprKind::Index { base, index } => {
                self.expr(base, locals);
                self.expr(index, locals);
            }
            ExprKind::Call { func, args } => {
                if let Some(t) = self.resolve(&func.name, &[]) {
                    self.push(func.span, t);
                }
                for a in args {
                    self.expr(&a.value, locals);
                }
            }
            ExprKind::Neg(x) | ExprKind::Paren(x) => self.expr(x, locals),
            ExprKind::Binary { lhs, rhs, .. } => {
                self.expr(lhs, locals);
                self.expr(rhs, locals);
            }
            ExprKind::In { value, lo, hi } => {
                self.expr(value, locals);
                self.expr(lo, locals);
                self.expr(hi, locals);
            }
            ExprKind::Range { lo, hi } => {
                self.expr(lo, locals);
                self.expr(hi, locals);
            }
        }
    }

    /// The names local to an item.
    fn locals_of(&self, kind: &ItemKind) -> Vec<Local> {
        match kind_of(kind) {
            ItemKind::Model { stmts, .. } => model_locals(stmts),
            ItemKind::Def { params, .. } => params
                .iter()
                .map(|p| Local {
                    name: p.name.name.clone(),
                    kind: "parameter",
                    ty: None,
                    span: p.name.span,
                    doc: None,
                })
                .collect(),
            ItemKind::Mission { stmts, .. } => {
                let mut out = self.model_locals_of_mission(stmts);
                out.retain(|l| l.kind != "param");
                for st in stmts {
                    if let MissionStmtKind::Input { name, .. } = &st.kind {
                        out.push(Local {
                            name: name.name.clone(),
                            kind: "input",
                            ty: None,
                            span: name.span,
                            doc: st.doc.clone(),
                        });
                    }
                }
                out
            }
            ItemKind::Record { fields, .. } => fields
                .iter()
                .map(|f| Local {
                    name: f.name.name.clone(),
                    kind: "field",
                    ty: None,
                    span: f.name.span,
                    doc: f.doc.clone(),
                })
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The names of the model a mission instantiates (`model point_mass(…)`).
    fn model_locals_of_mission(&self, stmts: &[ast::MissionStmt]) -> Vec<Local> {
        let _ = self.result;
        stmts
            .iter()
            .find_map(|st| match &st.kind {
                MissionStmtKind::Model { name, .. } => Some(name),
                _ => None,
            })
            .and_then(|name| match self.item_target(&name.name) {
                Some(Target::Item(i)) => self.index.items.get(i),
                _ => None,
            })
            .and_then(|s| item_ast(self.index, s))
            .map(|item| match kind_of(&item.kind) {
                ItemKind::Model { stmts, .. } => model_locals(stmts),
                _ => Vec::new(),
            })
            .unwrap_or_default()
    }
}

fn model_locals(stmts: &[ast::ModelStmt]) -> Vec<Local> {
    stmts
        .iter()
        .filter_map(|st| {
            let (name, kind, ty) = match &st.kind {
                ModelStmtKind::Param { name, ty, .. } => (name, "param", Some(type_text(ty))),
                ModelStmtKind::State { name, ty } => (name, "state", Some(type_text(ty))),
                ModelStmtKind::Control { name, ty } => (name, "control", Some(type_text(ty))),
                ModelStmtKind::Let { name, .. } => (name, "let", None),
                ModelStmtKind::Output { name, .. } => (name, "output", None),
                ModelStmtKind::Der { .. } => return None,
            };
            Some(Local {
                name: name.name.clone(),
                kind,
                ty,
                span: name.span,
                doc: st.doc.clone(),
            })
        })
        .collect()
}

/// One entry of the outline.
pub struct Symbol {
    pub name: String,
    /// `"vehicle"`, `"state"`, `"input"`, …
    pub detail: String,
    pub span: Span,
    pub name_span: Span,
    pub children: Vec<Symbol>,
}

/// The outline of a file: its items, with a record's fields, a model's declarations and a
/// mission's inputs under them.
pub fn outline(file: &ast::File) -> Vec<Symbol> {
    file.items
        .iter()
        .filter_map(|item| {
            let name = item.kind.name()?;
            let children = match kind_of(&item.kind) {
                ItemKind::Record { fields, .. } => fields
                    .iter()
                    .map(|f| leaf(&f.name, "field", f.span))
                    .collect(),
                ItemKind::Model { stmts, .. } => stmts
                    .iter()
                    .filter_map(|st| {
                        let (n, what) = match &st.kind {
                            ModelStmtKind::Param { name, .. } => (name, "param"),
                            ModelStmtKind::State { name, .. } => (name, "state"),
                            ModelStmtKind::Control { name, .. } => (name, "control"),
                            ModelStmtKind::Let { name, .. } => (name, "let"),
                            ModelStmtKind::Output { name, .. } => (name, "output"),
                            ModelStmtKind::Der { .. } => return None,
                        };
                        Some(leaf(n, what, st.span))
                    })
                    .collect(),
                ItemKind::Mission { stmts, .. } => stmts
                    .iter()
                    .filter_map(|st| match &st.kind {
                        MissionStmtKind::Input { name, .. } => Some(leaf(name, "input", st.span)),
                        _ => None,
                    })
                    .collect(),
                _ => Vec::new(),
            };
            Some(Symbol {
                name: name.name.clone(),
                detail: item.kind.keyword().as_str().to_string(),
                span: item.span,
                name_span: name.span,
                children,
            })
        })
        .collect()
}

fn leaf(name: &ast::Ident, detail: &str, span: Span) -> Symbol {
    Symbol {
        name: name.name.clone(),
        detail: detail.to_string(),
        span,
        name_span: name.span,
        children: Vec::new(),
    }
}
