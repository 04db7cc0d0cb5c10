//! The recovering parse behind [`super::parse_recovering`]: every syntax error of a file, and
//! the tree of everything else, for the checker and the language server.
//!
//! A file that parses is returned as [`super::parse`] returns it. Otherwise the file is read
//! again one item at a time, each by the fast path first and by pest when the fast path gives
//! up, so that every error is still pest's (worded by `syntax_error.rs`) or one of the
//! `Builder`'s E01xx checks. An item that fails becomes an [`ItemKind::Error`] and the reader
//! finds its footing again:
//!
//! - *Between items*, at the next line whose first token starts an item: a reserved item
//!   keyword (`const`, `vehicle`, `table`, …), or `model`, `mission`, `simulation` followed by a
//!   name and `{` (those three words also start statements). Indentation does not matter.
//!   Such a line never continues an item, so a broken item ends at the first one after its
//!   keyword even when the error is found a few tokens into it.
//! - *Inside a broken item* whose header parsed (`vehicle Lander {`), statement by statement:
//!   the statements before the error are kept; after a statement that fails, reading goes on
//!   at the next line that starts a statement of the same block (`state …` in a model,
//!   `horizon` in a mission, `name =` in a record) at the item's own level — its brackets
//!   balanced since the failed statement began, or indented no deeper than that statement (an
//!   unclosed `{` then does not hide the rest). A `}` at the item's level ends the item.
//!
//! The broken item keeps its keyword, its name and the statements read (`BrokenItem`), so
//! the checker knows the name and an editor can still outline it. Diagnostics: the first one
//! is exactly [`super::parse`]'s; after it, the first error of every other broken item, every
//! further error inside a broken item, and every doc comment that documents nothing (E0109)
//! outside the broken parts.

use pest::Parser as _;

use super::fast::{self, Block, Stmt};
use super::{internal, parse_pest, precheck, Builder, DescentParser, Rule};
use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::lex::Scan;
use crate::span::{FileId, Span};
use crate::syntax_error::{self, KEYWORDS};

pub(super) fn parse_recovering(file: FileId, src: &str) -> (File, Vec<Diagnostic>) {
    let scan = match precheck(file, src) {
        Ok(scan) => scan,
        // Too large or nested too deeply: nothing is read (see `parse.rs`).
        Err(d) => {
            let empty = File {
                items: Vec::new(),
                comments: Vec::new(),
                span: Span::new(file, 0, src.len()),
            };
            return (empty, vec![d]);
        }
    };
    // What `parse` does, sharing the scan.
    let fast = !src.contains('\u{FEFF}');
    if fast {
        let mut b = Builder::new(file, src, &scan);
        if let Ok(parsed) = fast::file(&mut b) {
            if b.check_docs_used().is_ok() {
                return (parsed, Vec::new());
            }
        }
    }
    let first = match parse_pest(file, src, &scan) {
        Ok(parsed) => return (parsed, Vec::new()),
        Err(d) => d,
    };

    let mut r = Recover {
        b: Builder::new(file, src, &scan),
        src,
        scan: &scan,
        file,
        fast,
        diags: Vec::new(),
        broken: Vec::new(),
    };
    let items = r.items();
    let mut diags = r.diags;
    for (i, c) in r.b.docs.iter().enumerate() {
        let inside_broken = r.broken.iter().any(|&(s, e)| s <= c.start && c.start < e);
        if !r.b.doc_used[i] && !inside_broken {
            diags.push(r.b.orphan_doc(c.start, c.end));
        }
    }
    // `parse`'s diagnostic, worded with the whole file as context, replaces the one for the
    // same place read item by item.
    let at = first.primary.span.start;
    diags.retain(|d| d.primary.span.start != at);
    diags.push(first);
    diags.sort_by_key(|d| d.primary.span.start);
    let mut seen = Vec::new();
    diags.retain(|d| {
        let key = (d.code, d.primary.span);
        let new = !seen.contains(&key);
        seen.push(key);
        new
    });
    let parsed = File {
        items,
        comments: r.b.comments(),
        span: Span::new(file, 0, src.len()),
    };
    (parsed, diags)
}

struct Recover<'s, 'c> {
    b: Builder<'s>,
    src: &'s str,
    scan: &'c Scan,
    file: FileId,
    /// The fast path may be tried (the text has no U+FEFF).
    fast: bool,
    diags: Vec<Diagnostic>,
    /// `[start, end)` of every broken item (its unused doc comments are not reported).
    broken: Vec<(usize, usize)>,
}

/// How reading a broken block goes on after a statement that failed.
enum Resync {
    /// At the statement starting here.
    At(usize),
    /// The block's `}` is here.
    Close(usize),
    /// Nothing more of this block before the next item.
    End,
}

impl<'s> Recover<'s, '_> {
    fn items(&mut self) -> Vec<Item> {
        let mut items: Vec<Item> = Vec::new();
        let mut pos = 0;
        loop {
            pos = skip_trivia(self.src, pos);
            if pos >= self.src.len() {
                return items;
            }
            let prev = items
                .last()
                .filter(|it| !matches!(it.kind, ItemKind::Error(_)))
                .map(|it| it.span.start as usize);
            let (item, next) = self.item(pos, prev);
            if item.is_none() {
                // `const k = 0.5 * * x`: pest read `const k = 0.5`, and the rest of the line
                // starts no item. That item is not what was written: it is broken too.
                if let Some(last) = items.last_mut() {
                    self.continued(last, pos, next);
                }
            }
            items.extend(item);
            pos = if next > pos {
                next
            } else {
                next_char(self.src, pos)
            };
        }
    }

    /// Text that starts no item at `pos..next`: if it follows `last` on the same line and
    /// `last` ends with an expression or a word (`const`, `def`, `import`, `units`), `last`
    /// becomes a broken item reaching to `next`.
    fn continued(&mut self, last: &mut Item, pos: usize, next: usize) {
        let end = last.span.end as usize;
        let same_line = self
            .src
            .get(end..pos)
            .is_some_and(|gap| !gap.contains('\n'));
        let open_ended = matches!(
            last.kind,
            ItemKind::Const { .. }
                | ItemKind::Def { .. }
                | ItemKind::Import { .. }
                | ItemKind::Units { .. }
        );
        if !same_line || !open_ended {
            return;
        }
        let start = last.span.start as usize;
        let keyword = last.kind.keyword();
        let name = last.kind.name().cloned();
        last.kind = ItemKind::Error(BrokenItem {
            keyword,
            keyword_span: self.b.at(start, start + keyword.as_str().len()),
            name,
            partial: None,
        });
        last.span = self
            .b
            .at(start, trim_back(self.src, self.scan, next).max(end));
        self.broken.push((start, next));
    }

    /// The item at `pos` (or `None` for text that starts no item) and where to go on; `prev`
    /// is the start of the item before, if it parsed.
    fn item(&mut self, pos: usize, prev: Option<usize>) -> (Option<Item>, usize) {
        let mark = self.b.docs_mark();
        if self.fast {
            if let Ok((item, next)) = fast::item_at(&mut self.b, pos) {
                return (Some(item), next);
            }
            self.b.docs_rollback(mark);
        }
        let d = match DescentParser::parse(Rule::item, &self.src[pos..]) {
            Ok(mut pairs) => match pairs.next() {
                Some(pair) => {
                    let end = pos + pair.as_span().end();
                    self.b.base = pos;
                    let built = self.b.item(pair);
                    self.b.base = 0;
                    match built {
                        Ok(item) => return (Some(item), end),
                        Err(d) => d,
                    }
                }
                None => internal(self.file, pos),
            },
            Err(e) => syntax_error::from_pest(self.file, self.src, pos, self.scan, e),
        };
        self.b.docs_rollback(mark);
        let d = match prev {
            Some(prev) if d.primary.span.start as usize == pos => self.reworded(prev).unwrap_or(d),
            _ => d,
        };
        self.broken(pos, d)
    }

    /// Text that starts no item right after the item at `prev`: pest's error for the rest of
    /// the file from `prev`, which knows what could have continued that item (`const b = 3 +`
    /// then `const c …` is "expected an expression, found the keyword `const`").
    fn reworded(&self, prev: usize) -> Option<Diagnostic> {
        let e = DescentParser::parse(Rule::file, &self.src[prev..]).err()?;
        Some(syntax_error::from_pest(
            self.file, self.src, prev, self.scan, e,
        ))
    }

    /// The item at `pos` failed with `d`: what can be kept of it, and where to go on.
    fn broken(&mut self, pos: usize, d: Diagnostic) -> (Option<Item>, usize) {
        let err = (d.primary.span.start as usize).max(pos);
        self.diags.push(d);
        // A line that starts an item never continues one (`model X {` is no statement of any
        // block, `const` no word of an expression), even before the error: `mission M {
        // … model point_mass {` fails only at that `{`.
        let limit = next_item_start(self.src, next_char(self.src, pos)).unwrap_or(self.src.len());
        let word = word_at(self.src, pos);
        let Some(keyword) = ItemKeyword::from_word(word) else {
            self.broken.push((pos, limit));
            return (None, limit);
        };
        let doc = self.b.doc(pos);
        let head = fast::head(&mut self.b, pos, keyword);
        let mut next = limit;
        let mut partial = None;
        if let (Some(name), Some(body), Some(block)) = (&head.name, head.body, block_of(keyword)) {
            let (stmts, end) = self.statements(block, body, err, limit);
            next = end;
            partial = assemble(keyword, name.clone(), stmts, head.table).map(Box::new);
        }
        self.broken.push((pos, next));
        let end = trim_back(self.src, self.scan, next).max(pos + word.len());
        let item = Item {
            doc,
            kind: ItemKind::Error(BrokenItem {
                keyword,
                keyword_span: self.b.at(pos, pos + word.len()),
                name: head.name,
                partial,
            }),
            span: self.b.at(pos, end),
        };
        (Some(item), next)
    }

    /// The statements of a broken block whose body starts at `body` (after its `{`), its
    /// first error at `err`, the next item at `limit`; and where the block ends (after its
    /// `}` and `;`, or `limit`).
    fn statements(
        &mut self,
        block: Block,
        body: usize,
        err: usize,
        limit: usize,
    ) -> (Vec<Stmt>, usize) {
        let mut out = Vec::new();
        let mut p = body;
        loop {
            p = skip_trivia(self.src, p);
            if p >= limit {
                return (out, limit);
            }
            if self.src.as_bytes()[p] == b'}' {
                return (out, self.after_close(p));
            }
            match self.stmt(block, p) {
                Ok((s, after)) => {
                    out.push(s);
                    p = if after > p {
                        after
                    } else {
                        next_char(self.src, p)
                    };
                }
                Err(d) => {
                    let at = (d.primary.span.start as usize).max(p);
                    // `dry_mass = 1505 kgs` read `dry_mass = 1505`, then failed at `kgs`.
                    if d.code == "E0103" && out.last().is_some_and(|s| self.just_before(s, at)) {
                        out.pop();
                    }
                    // The item's first error is reported already (worded for the item).
                    if at > err {
                        self.diags.push(d);
                    }
                    match self.resync(block, p, at.max(next_char(self.src, p)), limit) {
                        Resync::At(q) => p = q,
                        Resync::Close(c) => return (out, self.after_close(c)),
                        Resync::End => return (out, limit),
                    }
                }
            }
        }
    }

    /// Does `s` end right before `at`, on the same line?
    fn just_before(&self, s: &Stmt, at: usize) -> bool {
        let end = s.span().end as usize;
        end <= at
            && self
                .src
                .get(end..at)
                .is_some_and(|gap| gap.bytes().all(|c| c == b' ' || c == b'\t'))
    }

    /// After the `}` at `c` (and the item's optional `;`).
    fn after_close(&self, c: usize) -> usize {
        let q = skip_trivia(self.src, c + 1);
        if self.src.as_bytes().get(q) == Some(&b';') {
            q + 1
        } else {
            c + 1
        }
    }

    /// One statement of `block` at `p`, and where the next may start.
    fn stmt(&mut self, block: Block, p: usize) -> Result<(Stmt, usize), Diagnostic> {
        let mark = self.b.docs_mark();
        if self.fast {
            if let Ok(x) = fast::stmt_at(&mut self.b, p, block) {
                return Ok(x);
            }
            self.b.docs_rollback(mark);
        }
        let rule = match block {
            Block::Record => Rule::field,
            Block::Model => Rule::model_stmt,
            Block::Mission => Rule::mission_stmt,
            Block::Table => Rule::table_row,
            Block::Simulation => Rule::simulation_stmt,
            Block::Campaign => Rule::campaign_stmt,
            Block::Sweep => Rule::sweep_stmt,
        };
        let mut pairs = DescentParser::parse(rule, &self.src[p..])
            .map_err(|e| syntax_error::from_pest(self.file, self.src, p, self.scan, e))?;
        let pair = pairs.next().ok_or_else(|| internal(self.file, p))?;
        let mut end = p + pair.as_span().end();
        self.b.base = p;
        let built = match block {
            Block::Record => self.b.field(pair).map(Stmt::Field),
            Block::Model => self.b.model_stmt(pair).map(Stmt::Model),
            Block::Mission => self.b.mission_stmt(pair).map(Stmt::Mission),
            Block::Table => self.b.table_row(pair).map(Stmt::Row),
            Block::Simulation => self.b.simulation_stmt(pair).map(Stmt::Simulation),
            Block::Campaign => self.b.campaign_stmt(pair).map(Stmt::Campaign),
            Block::Sweep => self.b.sweep_stmt(pair).map(Stmt::Sweep),
        };
        self.b.base = 0;
        let stmt = built.inspect_err(|_| self.b.docs_rollback(mark))?;
        if matches!(block, Block::Record | Block::Table) {
            // `(field ~ ";"?)*`, `(table_row ~ ";"?)*`
            let q = skip_trivia(self.src, end);
            if self.src.as_bytes().get(q) == Some(&b';') {
                end = q + 1;
            }
        }
        Ok((stmt, end))
    }

    /// Where reading `block` goes on after the statement at `p` failed at `from`: the first
    /// line at or after `from` that starts a statement of `block` at the block's level, or
    /// the block's `}`.
    fn resync(&self, block: Block, p: usize, from: usize, limit: usize) -> Resync {
        let b = self.src.as_bytes();
        let indent = p - line_start(b, p);
        // Brackets opened since `p` and not closed.
        let mut depth = 0usize;
        let mut i = p;
        let mut at_line_start = false;
        while i < limit {
            if at_line_start {
                at_line_start = false;
                let mut q = i;
                while matches!(b.get(q), Some(b' ' | b'\t')) {
                    q += 1;
                }
                let level = depth == 0 || q - i <= indent;
                if q >= from && q < limit && level && stmt_starts(b, block, q) {
                    return Resync::At(q);
                }
                i = q;
                continue;
            }
            match b[i] {
                b'\n' => at_line_start = true,
                b'"' => {
                    i += 1;
                    while i < limit && !matches!(b[i], b'"' | b'\n') {
                        if b[i] == b'\\' && b.get(i + 1).is_some_and(|c| *c != b'\n') {
                            i += 1;
                        }
                        i += 1;
                    }
                    if b.get(i) == Some(&b'\n') {
                        continue;
                    }
                }
                b'/' if b.get(i + 1) == Some(&b'/') => {
                    while i < limit && b[i] != b'\n' {
                        i += 1;
                    }
                    continue;
                }
                b'{' | b'(' | b'[' => depth += 1,
                b'}' if depth == 0 => return Resync::Close(i),
                b'}' | b')' | b']' => depth = depth.saturating_sub(1),
                _ => {}
            }
            i += 1;
        }
        Resync::End
    }
}

/// The block whose statements a broken item of this keyword holds.
fn block_of(kw: ItemKeyword) -> Option<Block> {
    match kw {
        ItemKeyword::Body | ItemKeyword::Vehicle => Some(Block::Record),
        ItemKeyword::Model => Some(Block::Model),
        ItemKeyword::Mission => Some(Block::Mission),
        ItemKeyword::Table => Some(Block::Table),
        ItemKeyword::Simulation => Some(Block::Simulation),
        ItemKeyword::Campaign => Some(Block::Campaign),
        ItemKeyword::Sweep => Some(Block::Sweep),
        ItemKeyword::Import | ItemKeyword::Units | ItemKeyword::Const | ItemKeyword::Def => None,
    }
}

/// The item `kw name { stmts }` as far as it was read.
fn assemble(
    kw: ItemKeyword,
    name: Ident,
    stmts: Vec<Stmt>,
    table: Option<(TableArg, Vec<TableOption>, TypeExpr)>,
) -> Option<ItemKind> {
    macro_rules! pick {
        ($variant:ident) => {
            stmts
                .into_iter()
                .filter_map(|s| match s {
                    Stmt::$variant(x) => Some(x),
                    _ => None,
                })
                .collect()
        };
    }
    Some(match kw {
        ItemKeyword::Body | ItemKeyword::Vehicle => ItemKind::Record {
            kind: if kw == ItemKeyword::Body {
                RecordKind::Body
            } else {
                RecordKind::Vehicle
            },
            name,
            fields: pick!(Field),
        },
        ItemKeyword::Model => ItemKind::Model {
            name,
            stmts: pick!(Model),
        },
        ItemKeyword::Mission => ItemKind::Mission {
            name,
            stmts: pick!(Mission),
        },
        ItemKeyword::Table => {
            let (arg, options, ty) = table?;
            ItemKind::Table {
                name,
                arg,
                options,
                ty,
                rows: pick!(Row),
            }
        }
        ItemKeyword::Simulation => ItemKind::Simulation {
            name,
            stmts: pick!(Simulation),
        },
        ItemKeyword::Campaign => ItemKind::Campaign {
            name,
            stmts: pick!(Campaign),
        },
        ItemKeyword::Sweep => ItemKind::Sweep {
            name,
            stmts: pick!(Sweep),
        },
        ItemKeyword::Import | ItemKeyword::Units | ItemKeyword::Const | ItemKeyword::Def => {
            return None
        }
    })
}

// ---------------------------------------------------------------------------------------------
// Text: where items and statements start

fn is_ident_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// The word (`[A-Za-z0-9_]*`) at `i`.
fn word_at(src: &str, i: usize) -> &str {
    let b = src.as_bytes();
    let mut e = i;
    while e < b.len() && is_ident_char(b[e]) {
        e += 1;
    }
    src.get(i..e).unwrap_or("")
}

fn word_bytes(b: &[u8], i: usize) -> &[u8] {
    let mut e = i.min(b.len());
    while e < b.len() && is_ident_char(b[e]) {
        e += 1;
    }
    &b[i.min(e)..e]
}

/// A name (not a reserved word) at `i`?
fn ident_at(b: &[u8], i: usize) -> bool {
    let w = word_bytes(b, i);
    w.first()
        .is_some_and(|c| c.is_ascii_alphabetic() || *c == b'_')
        && !KEYWORDS.iter().any(|k| k.as_bytes() == w)
}

/// `(WHITESPACE | COMMENT)*` from `i`.
fn skip_trivia_bytes(b: &[u8], mut i: usize) -> usize {
    loop {
        match b.get(i) {
            Some(b' ' | b'\t' | b'\r' | b'\n') => i += 1,
            Some(b'/') if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            // The grammar's whitespace includes U+FEFF (3 bytes).
            Some(0xEF) if b.get(i + 1..i + 3) == Some(&[0xBB, 0xBF]) => i += 3,
            _ => return i,
        }
    }
}

fn skip_trivia(src: &str, i: usize) -> usize {
    skip_trivia_bytes(src.as_bytes(), i)
}

/// The token after the word at `i`.
fn after_word(b: &[u8], i: usize) -> usize {
    skip_trivia_bytes(b, i + word_bytes(b, i).len())
}

fn next_char(src: &str, i: usize) -> usize {
    let mut j = i + 1;
    while j < src.len() && !src.is_char_boundary(j) {
        j += 1;
    }
    j.min(src.len())
}

fn line_start(b: &[u8], i: usize) -> usize {
    b[..i.min(b.len())]
        .iter()
        .rposition(|&c| c == b'\n')
        .map_or(0, |n| n + 1)
}

/// The end of the last token before `i` (whitespace and comments skipped back).
fn trim_back(src: &str, scan: &Scan, mut i: usize) -> usize {
    let b = src.as_bytes();
    loop {
        while i > 0 && b[i - 1].is_ascii_whitespace() {
            i -= 1;
        }
        let k = scan.comments.partition_point(|c| c.end < i);
        match scan.comments.get(k) {
            Some(c) if c.end >= i && c.start < i => i = c.start,
            _ => return i,
        }
    }
}

/// The first token of each line, from the line of `from` on (those at or after `from`).
fn line_starts(b: &[u8], from: usize) -> impl Iterator<Item = usize> + '_ {
    let mut i = line_start(b, from);
    std::iter::from_fn(move || loop {
        if i >= b.len() {
            return None;
        }
        let mut q = i;
        while matches!(b.get(q), Some(b' ' | b'\t' | b'\r')) {
            q += 1;
        }
        i = b[q..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(b.len(), |n| q + n + 1);
        if q >= from && q < b.len() && b[q] != b'\n' {
            return Some(q);
        }
    })
}

/// The first line at or after `from` that starts an item.
fn next_item_start(src: &str, from: usize) -> Option<usize> {
    let b = src.as_bytes();
    line_starts(b, from).find(|&q| item_starts(b, q))
}

/// Does an item start at `q`? A reserved item keyword, or `model`, `mission`, `simulation`
/// (which also start statements) followed by a name and `{`.
fn item_starts(b: &[u8], q: usize) -> bool {
    let Some(kw) = std::str::from_utf8(word_bytes(b, q))
        .ok()
        .and_then(ItemKeyword::from_word)
    else {
        return false;
    };
    match kw {
        ItemKeyword::Model | ItemKeyword::Mission | ItemKeyword::Simulation => {
            let n = after_word(b, q);
            ident_at(b, n) && b.get(after_word(b, n)) == Some(&b'{')
        }
        _ => true,
    }
}

/// `name =` (not `==`, `=>`): a field or a setting.
fn setting_starts(b: &[u8], q: usize) -> bool {
    let e = after_word(b, q);
    ident_at(b, q) && b.get(e) == Some(&b'=') && !matches!(b.get(e + 1), Some(b'=' | b'>'))
}

/// `kw {`
fn kw_brace(b: &[u8], q: usize, kw: &[u8]) -> bool {
    word_bytes(b, q) == kw && b.get(after_word(b, q)) == Some(&b'{')
}

/// `kw name`
fn kw_ident(b: &[u8], q: usize, kw: &[u8]) -> bool {
    word_bytes(b, q) == kw && ident_at(b, after_word(b, q))
}

/// Does a statement of `block` start at `q` (the first token of a line)?
fn stmt_starts(b: &[u8], block: Block, q: usize) -> bool {
    let w = word_bytes(b, q);
    match block {
        Block::Record => setting_starts(b, q),
        Block::Model => matches!(
            w,
            b"param" | b"state" | b"control" | b"let" | b"der" | b"output"
        ),
        Block::Mission => {
            matches!(
                w,
                b"model"
                    | b"frame"
                    | b"input"
                    | b"then"
                    | b"minimize"
                    | b"maximize"
                    | b"subject"
                    | b"horizon"
                    | b"convexify"
                    | b"solver"
            ) || [b"initial" as &[u8], b"final", b"guess"]
                .iter()
                .any(|kw| kw_brace(b, q, kw))
        }
        Block::Table => row_starts(b, q),
        Block::Simulation => {
            matches!(w, b"mission" | b"control")
                || kw_ident(b, q, b"truth")
                || [b"replan" as &[u8], b"errors", b"record"]
                    .iter()
                    .any(|kw| kw_brace(b, q, kw))
                || setting_starts(b, q)
        }
        Block::Campaign => {
            w == b"simulation" || kw_brace(b, q, b"disperse") || setting_starts(b, q)
        }
        Block::Sweep => {
            matches!(w, b"mission" | b"simulation")
                || kw_ident(b, q, b"vary")
                || setting_starts(b, q)
        }
    }
}

/// A table row: `-`? a number, its unit, then `=>` on the same line.
fn row_starts(b: &[u8], q: usize) -> bool {
    let mut i = q;
    if b.get(i) == Some(&b'-') {
        i += 1;
        while matches!(b.get(i), Some(b' ' | b'\t')) {
            i += 1;
        }
    }
    if !b.get(i).is_some_and(u8::is_ascii_digit) {
        return false;
    }
    while let Some(&c) = b.get(i) {
        if c == b'=' {
            return b.get(i + 1) == Some(&b'>');
        }
        if !(is_ident_char(c)
            || matches!(
                c,
                b'.' | b'*' | b'/' | b'^' | b'%' | b'-' | b'+' | b' ' | b'\t'
            ))
        {
            return false;
        }
        i += 1;
    }
    false
}
