//! Files, imports and scopes.
//!
//! Every file has one scope: the prelude's items, the items of the files it imports (and what
//! those import), and its own items. Import paths are relative to the importing file and
//! normalized lexically (`a/../b` is `b`; the compiler does no I/O of its own). A file imported
//! twice is read once; an import of a file that is still being loaded is a cycle (E0205).

use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use dsl::ast::{self, ItemKind};
use dsl::{Diagnostic, Span};

use super::{suggest, Checker, FileData, ItemId, ItemInfo, ItemTag};
use crate::source::LoadError;

/// How many files one chain of imports may hold (E0217): each level is a nested load.
pub(crate) const MAX_IMPORT_DEPTH: usize = 64;

/// Names with a built-in meaning that no item may take.
pub const BUILTIN_VALUES: &[&str] = &["t", "tf", "tau", "up"];

/// Lexical normalization: drops `.`, resolves `..` against the preceding component.
pub fn normalize(path: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir) | Some(Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            _ => out.push(c),
        }
    }
    out.iter().collect()
}

/// The prelude's syntax tree, parsed once per process (it is `FileId(0)` in every check) and
/// shared by every check of the process, not copied.
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
fn prelude_ast() -> Result<Arc<ast::File>, Diagnostic> {
    static PRELUDE: std::sync::OnceLock<Result<Arc<ast::File>, Diagnostic>> =
        std::sync::OnceLock::new();
    PRELUDE
        .get_or_init(|| dsl::parse(dsl::FileId(0), crate::prelude::prelude_source()).map(Arc::new))
        .clone()
}

/// The span that names an item (its name; the path of an `import`; the keyword of a broken
/// item without a name).
fn item_head(item: &ast::Item) -> Span {
    match &item.kind {
        ItemKind::Import { path_span, .. } => *path_span,
        ItemKind::Units { system } => system.span,
        ItemKind::Error(b) => b.name.as_ref().map_or(b.keyword_span, |n| n.span),
        k => k.name().map_or(item.span, |n| n.span),
    }
}

/// A file whose imports are being loaded (import cycle detection).
pub(crate) struct Loading {
    pub identity: PathBuf,
    /// As diagnostics name it.
    pub name: String,
    /// The import in this file that is loading the next file on the stack.
    pub import: Span,
}

impl Checker<'_> {
    /// E0204 for a file that could not be loaded (the root when `import` is `None`, else the
    /// import `(path as written, span)`). A file that is not UTF-8 is registered with its
    /// invalid bytes replaced, so that the diagnostic points at the first one.
    pub fn unreadable(
        &mut self,
        name: String,
        path: PathBuf,
        error: LoadError,
        import: Option<(&str, Span)>,
    ) -> Diagnostic {
        let what = match import {
            Some((rel, _)) => format!("imported file `{rel}`"),
            None => format!("`{name}`"),
        };
        // The file about to be registered: where the root's diagnostic points.
        let here = dsl::FileId(self.sources.files.len() as u32);
        let at = import.map_or(Span::new(here, 0, 0), |(_, s)| s);
        let (d, text) = match error {
            LoadError::NotUtf8 {
                text,
                valid_up_to,
                byte,
            } => {
                let bad = Span::new(here, valid_up_to, valid_up_to + '\u{FFFD}'.len_utf8());
                let d = Diagnostic::error("E0204", format!("{what} is not UTF-8 text"), bad)
                    .with_label(format!("byte 0x{byte:02X} is not valid UTF-8 here"))
                    .with_note("source files are UTF-8 (ASCII is UTF-8)");
                (d, text)
            }
            LoadError::Io(e) if e.kind() == std::io::ErrorKind::NotFound && import.is_some() => {
                let rel = import.map(|(r, _)| r).unwrap_or_default();
                let d = Diagnostic::error("E0204", format!("imported file not found: `{rel}`"), at)
                    .with_label(format!("looked for `{name}`"))
                    .with_note(e.to_string())
                    .with_help("import paths are relative to the importing file");
                (d, String::new())
            }
            other => {
                let label = match &other {
                    LoadError::NotAFile => "only regular files are read",
                    LoadError::TooLarge { .. } => "too large to read",
                    _ => "cannot be read",
                };
                let d = Diagnostic::error("E0204", format!("cannot read {what}: {other}"), at)
                    .with_label(label);
                (d, String::new())
            }
        };
        // Registered as an empty file: the source map and the file table stay in step, and
        // the diagnostic has a file to name.
        let fid = self.sources.add(name, path, text);
        let scope = self
            .files
            .first()
            .map(|f| f.scope.clone())
            .unwrap_or_default();
        self.files.push(FileData {
            ast: Arc::new(ast::File {
                items: Vec::new(),
                comments: Vec::new(),
                span: Span::new(fid, 0, 0),
            }),
            nondim: false,
            scope,
        });
        d
    }

    /// Parses `text`, registers it as the next file and builds its scope (loading its imports).
    /// Returns the file's index (equal to its `FileId`).
    /// `path` is the file's normalized path (imports are relative to it), `identity` what
    /// names the file whatever the spelling ([`FileLoader::canonical`]).
    pub fn load_file(
        &mut self,
        name: String,
        path: PathBuf,
        identity: PathBuf,
        text: String,
    ) -> usize {
        let fid = self.sources.add(name.clone(), path.clone(), text);
        let idx = fid.0 as usize;
        // Every syntax error, and the items that parsed (the others are `ItemKind::Error`).
        let ast = if idx == 0 {
            prelude_ast().unwrap_or_else(|d| {
                self.diags.push(d);
                Arc::new(ast::File {
                    items: Vec::new(),
                    comments: Vec::new(),
                    span: Span::new(fid, 0, 0),
                })
            })
        } else {
            let (file, diags) = dsl::parse_recovering(fid, &self.sources.get(fid).text);
            self.diags.extend(diags);
            Arc::new(file)
        };
        let scope = if idx == 0 {
            Default::default()
        } else {
            self.files[0].scope.clone()
        };
        self.files.push(FileData {
            ast: ast.clone(),
            nondim: false,
            scope,
        });
        self.loaded.insert(identity.clone(), idx);
        let start = self.loading.len();
        self.loading.push(Loading {
            identity,
            name,
            import: Span::default(),
        });
        for (i, item) in ast.items.iter().enumerate() {
            match &item.kind {
                ItemKind::Import {
                    path: rel,
                    path_span,
                } => self.import(idx, &path, rel, *path_span),
                ItemKind::Units { system } => {
                    // Only imports may precede `units` (LANGUAGE.md §1 writes it after one).
                    let before = ast.items[..i]
                        .iter()
                        .find(|it| !matches!(it.kind, ItemKind::Import { .. }));
                    if let (Some(first), true) = (before, system.name == "nondimensional") {
                        let d = Diagnostic::error(
                            "E0210",
                            "`units` must come before every item other than `import`s",
                            item.span,
                        )
                        .with_label("after another item")
                        .with_secondary(item_head(first), "this item comes before it")
                        .with_help("move `units nondimensional` to the top of the file (after the imports, if any)");
                        self.err(d);
                        // Still read the file as nondimensional: its bare numbers would
                        // otherwise all be cascades of this one error.
                        self.files[idx].nondim = true;
                    } else if system.name != "nondimensional" {
                        let d = Diagnostic::error(
                            "E0210",
                            format!("unknown unit system `{}`", system.name),
                            system.span,
                        )
                        .with_label("expected `nondimensional`")
                        .with_note("SI with unit checking is the default; the only other system is `units nondimensional`");
                        self.err(d);
                    } else {
                        self.files[idx].nondim = true;
                    }
                }
                ItemKind::Error(broken) => {
                    // `import "lib/mars.descent` (E0102): the file meant is read all the same,
                    // so that its names are known.
                    if let Some(ItemKind::Import {
                        path: rel,
                        path_span,
                    }) = broken.partial.as_deref()
                    {
                        self.import(idx, &path, rel, *path_span);
                    }
                    self.define_broken(idx, i, broken)
                }
                kind => {
                    let tag = ItemTag::of_keyword(kind.keyword());
                    if let (Some(name), Some(tag)) = (kind.name(), tag) {
                        self.define(idx, i, name, tag);
                    }
                }
            }
        }
        self.loading.truncate(start);
        idx
    }

    fn import(&mut self, importer: usize, importer_path: &Path, rel: &str, span: Span) {
        let base = importer_path.parent().unwrap_or(Path::new(""));
        let target = normalize(&base.join(rel));
        // Only `.descent` sources are read, so that no diagnostic ever shows a line of some
        // other file (`import "../../etc/shadow"` would print its first line in a syntax
        // error); a link is judged by what it points to.
        let identity = self.loader.canonical(&target);
        let not_source = |p: &Path| p.extension().is_none_or(|e| e != "descent");
        if not_source(&target) || identity.as_deref().is_some_and(not_source) {
            let d = Diagnostic::error("E0204", format!("`{rel}` is not a `.descent` file"), span)
                .with_label(if not_source(&target) {
                    "imports name `.descent` files".to_string()
                } else {
                    format!(
                        "a link to `{}`",
                        identity.as_deref().unwrap_or(&target).display()
                    )
                })
                .with_note("the file was not read");
            self.err(d);
            return;
        }
        let identity = identity.unwrap_or_else(|| target.clone());
        if let Some(pos) = self.loading.iter().position(|l| l.identity == identity) {
            let mut chain: Vec<String> =
                self.loading[pos..].iter().map(|l| l.name.clone()).collect();
            chain.push(target.display().to_string());
            let mut d = Diagnostic::error(
                "E0205",
                format!("import cycle: {}", chain.join(" → ")),
                span,
            )
            .with_label("this import closes the cycle");
            // `loading[k].import` is the import in file `k` that is loading file `k + 1`; the
            // last file's import is the primary span.
            let last = self.loading.len().saturating_sub(1);
            for l in self.loading.get(pos..last).unwrap_or_default() {
                d = d.with_secondary(l.import, "imported here");
            }
            self.err(d.with_help("move the shared items into a file that both import"));
            return;
        }
        if !self.loaded.contains_key(&identity) && self.loading.len() >= MAX_IMPORT_DEPTH {
            let d = Diagnostic::error(
                "E0217",
                format!("imports nested more than {MAX_IMPORT_DEPTH} files deep"),
                span,
            )
            .with_label(format!(
                "`{rel}` would be file {} of one chain",
                self.loading.len() + 1
            ))
            .with_note(format!(
                "the chain starts at `{}`",
                self.loading
                    .first()
                    .map(|l| l.name.as_str())
                    .unwrap_or_default()
            ))
            .with_help("import the shared files from one file instead of through a chain");
            self.err(d);
            return;
        }
        let g = match self.loaded.get(&identity) {
            Some(&g) => g,
            None => {
                if let Some(last) = self.loading.last_mut() {
                    last.import = span;
                }
                let name = target.display().to_string();
                match self.loader.load(&target) {
                    Ok(text) => self.load_file(name, target.clone(), identity, text),
                    Err(e) => {
                        let d = self.unreadable(name, target.clone(), e, Some((rel, span)));
                        self.err(d);
                        return;
                    }
                }
            }
        };
        let names: Vec<(String, ItemId)> = self.files[g]
            .scope
            .iter()
            .filter(|(_, &id)| self.items[id].file != 0)
            .map(|(n, &id)| (n.clone(), id))
            .collect();
        let mut names = names;
        names.sort_by_key(|(_, id)| *id);
        for (name, id) in names {
            match self.files[importer].scope.get(&name) {
                Some(&old) if old != id => {
                    let first = self.items[old].span;
                    let d = Diagnostic::error(
                        "E0201",
                        format!("`{name}` is defined twice (imported from `{rel}`)"),
                        span,
                    )
                    .with_label(format!("this import defines `{name}` again"))
                    .with_secondary(first, "first defined here");
                    self.err(d);
                }
                Some(_) => {}
                None => {
                    self.files[importer].scope.insert(name, id);
                }
            }
        }
    }

    /// A broken item (its syntax error is reported) whose header gave its name: defined, so
    /// that its uses are not unknown names, and failed already, so that they are silent.
    fn define_broken(&mut self, file: usize, index: usize, broken: &ast::BrokenItem) {
        let (Some(name), Some(tag)) = (&broken.name, ItemTag::of_keyword(broken.keyword)) else {
            return;
        };
        let Some(id) = self.define(file, index, name, tag) else {
            return;
        };
        // `const_item` and `record_item` answer `None` (poison), `bind_model`, `call_def` and
        // the mission loop find no AST of their kind; never "unused" (W0201).
        self.consts.insert(id, super::Eval::Done(None));
        self.records.insert(id, super::Eval::Done(None));
        self.tables.insert(id, super::Eval::Done(None));
        self.used.insert(id);
    }

    /// Adds `name` to `file`'s scope (E0201 if it is taken or built in); its id if it was.
    fn define(
        &mut self,
        file: usize,
        index: usize,
        name: &ast::Ident,
        kind: ItemTag,
    ) -> Option<ItemId> {
        if BUILTIN_VALUES.contains(&name.name.as_str())
            || super::builtins::builtin(&name.name).is_some()
        {
            let d = Diagnostic::error(
                "E0201",
                format!("`{}` is a built-in name and cannot be redefined", name.name),
                name.span,
            )
            .with_label("built-in")
            .with_help("choose another name");
            self.err(d);
            return None;
        }
        if let Some(&old) = self.files[file].scope.get(&name.name) {
            let first = self.items[old].span;
            let where_ = if self.items[old].file == 0 {
                "defined in the prelude"
            } else {
                "first defined here"
            };
            let d = Diagnostic::error(
                "E0201",
                format!("`{}` is defined twice", name.name),
                name.span,
            )
            .with_label("defined again here")
            .with_secondary(first, where_)
            .with_help(if self.items[old].file == 0 {
                "prelude names cannot be redefined; choose another name (`descent prelude` lists them)"
                    .to_string()
            } else {
                "rename one of them".to_string()
            });
            self.err(d);
            return None;
        }
        let id = self.items.len();
        self.items.push(ItemInfo {
            name: name.name.clone(),
            span: name.span,
            file,
            index,
            kind,
        });
        self.files[file].scope.insert(name.name.clone(), id);
        Some(id)
    }

    /// The item `name` refers to in `file`'s scope.
    pub fn lookup_item(&mut self, file: usize, name: &str) -> Option<ItemId> {
        let id = self.files.get(file)?.scope.get(name).copied()?;
        self.used.insert(id);
        Some(id)
    }

    /// "did you mean" over the items of `file` (filtered by `want`) and `extra` names.
    pub fn suggest_in<'a>(
        &self,
        file: usize,
        name: &str,
        want: impl Fn(ItemTag) -> bool,
        extra: impl IntoIterator<Item = &'a str>,
    ) -> Option<String> {
        let items = self
            .files
            .get(file)
            .map(|f| {
                f.scope
                    .iter()
                    .filter(|(_, &id)| want(self.items[id].kind))
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
            })
            .unwrap_or_default();
        let mut all: Vec<&str> = items;
        all.extend(extra.into_iter().map(|e| -> &str { e }));
        all.sort_unstable();
        suggest(name, all).map(str::to_string)
    }

    /// "did you mean" for an unknown bare name: a record field of that exact name
    /// (`Lander.thrust_max` for `thrust_max`), else the closest item or `extra` name (as
    /// [`Checker::suggest_in`]), else the closest record field. Returns the text inside the
    /// backquotes of "did you mean `…`?" (several fields joined by "` or `").
    pub fn suggest_value(
        &self,
        file: usize,
        name: &str,
        want: impl Fn(ItemTag) -> bool,
        extra: &[&str],
    ) -> Option<String> {
        let fields = self.record_fields_in(file);
        let exact: Vec<String> = fields
            .iter()
            .filter(|(_, f)| f == name)
            .map(|(r, f)| format!("{r}.{f}"))
            .take(3)
            .collect();
        if !exact.is_empty() {
            return Some(exact.join("` or `"));
        }
        if let Some(s) = self.suggest_in(file, name, want, extra.iter().copied()) {
            return Some(s);
        }
        let s = suggest(name, fields.iter().map(|(_, f)| f.as_str()))?;
        fields
            .iter()
            .find(|(_, f)| f == s)
            .map(|(r, f)| format!("{r}.{f}"))
    }

    /// `(record, field)` for every field of every `body`/`vehicle` in `file`'s scope, in
    /// definition order.
    fn record_fields_in(&self, file: usize) -> Vec<(String, String)> {
        let Some(f) = self.files.get(file) else {
            return Vec::new();
        };
        let mut ids: Vec<ItemId> = f
            .scope
            .values()
            .copied()
            .filter(|&id| matches!(self.items[id].kind, ItemTag::Record(_)))
            .collect();
        ids.sort_unstable();
        let mut out = Vec::new();
        for id in ids {
            let info = &self.items[id];
            let ast = &self.files[info.file].ast;
            if let Some(ItemKind::Record { fields, .. }) =
                ast.items.get(info.index).map(|i| &i.kind)
            {
                for fl in fields {
                    out.push((info.name.clone(), fl.name.name.clone()));
                }
            }
        }
        out
    }

    /// The AST item of `id`.
    pub fn item_ast(&self, id: ItemId) -> (Arc<ast::File>, usize) {
        let info = &self.items[id];
        (self.files[info.file].ast.clone(), info.index)
    }
}

#[cfg(test)]
mod tests {
    use super::normalize;
    use std::path::{Path, PathBuf};

    #[test]
    fn normalizes_dot_and_dotdot() {
        assert_eq!(
            normalize(Path::new("a/./b/../c.descent")),
            PathBuf::from("a/c.descent")
        );
        assert_eq!(
            normalize(Path::new("../x.descent")),
            PathBuf::from("../x.descent")
        );
        assert_eq!(
            normalize(Path::new("/r/lib/../m.descent")),
            PathBuf::from("/r/m.descent")
        );
    }
}
