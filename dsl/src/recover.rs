//! The recovering parse behind [`super::parse_recovering`]: every syntax error of a file, and
//! the tree of everything else, for the checker and the language server.
//!
//! A file the fast path reads is returned as [`super::parse`] returns it. Otherwise the file is
//! read one item at a time by the fast path, and where it gives up, pest words the error, so
//! that every error is still pest's (in `syntax_error.rs`'s words) or one of the `Builder`'s
//! E01xx checks:
//!
//! - A block item (`vehicle`, `model`, `mission`, `table`, `simulation`, …) whose header the
//!   fast path reads is read statement by statement (a mission's `subject to { … }`
//!   constraint by constraint). Where the fast path gives up on a
//!   statement, pest parses the rest of the block from there (`*_rest` in the grammar): it
//!   fails where a parse of the whole item fails, with the same alternatives, and pest reads
//!   only the failing part. A block read without an error is an ordinary item.
//! - Any other item is parsed by pest alone from its first byte.
//!
//! An item with an error becomes an [`ItemKind::Error`] keeping its keyword, its name if the
//! header got that far, and the statements read (`BrokenItem`), so that the checker knows the
//! name and an editor can still outline it. Reading finds its footing again:
//!
//! - *Between items*, at the next line whose first token starts an item: a reserved item
//!   keyword (`const`, `vehicle`, `table`, …), or `model`, `mission`, `simulation` followed by a
//!   name and `{` (those three words also start statements). Indentation does not matter.
//!   Such a line never continues an item, so a broken item ends at the first one after its
//!   keyword even when the error is found a few tokens into it.
//! - *Inside a broken block*, after the failed statement, at the next line that starts a
//!   statement of the same block (`state …` in a model, `horizon` in a mission, `name =` in a
//!   record) at the block's own level — its brackets balanced since the failed statement began,
//!   or indented no deeper than that statement (so an unclosed `{` does not hide the rest). A
//!   `}` at the block's level ends it.
//! - Text that starts no item right after a `const` or `def` on the same line
//!   (`const k = 0.5 * * x`) was meant to continue its expression: that item is broken too.
//! - An `import` whose string has no closing quote (E0102) keeps the rest of its line as the
//!   path meant (`BrokenItem::partial`), so that the checker can still read that file.
//!
//! Wording: pest is started where a parse of the whole file would have the same alternatives
//! at the failure — at the statement before the failing one (what could have continued it),
//! at the item before text that starts no item, at the start of the file before a first item
//! — so that the error [`super::parse`] reports is among these, worded the same
//! (`tests/recovery.rs` holds this on thousands of edited files).
//!
//! Diagnostics, in source order: one per failure, and every doc comment that documents nothing
//! (E0109) outside the broken parts. A file with U+FEFF (which the fast path leaves to pest) is
//! read item by item by pest, without the statement-level recovery.

use std::collections::HashSet;

use pest::iterators::Pair;
use pest::Parser as _;

use super::fast::{self, Block, Stmt};
use super::{internal, precheck, Builder, DescentParser, Rule};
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
    // What `parse` does first, sharing the scan.
    let fast = !src.contains('\u{FEFF}');
    if fast {
        let mut b = Builder::new(file, src, &scan);
        if let Ok(parsed) = fast::file(&mut b) {
            if b.check_docs_used().is_ok() {
                return (parsed, Vec::new());
            }
        }
    }

    let mut r = Recover {
        b: Builder::new(file, src, &scan),
        src,
        scan: &scan,
        file,
        fast,
        diags: Vec::new(),
        broken: Vec::new(),
        pest_read: None,
    };
    let items = r.items();
    let mut diags = r.diags;
    // Broken parts follow each other in the file; one may only grow over the broken text
    // right after it, to the same end (`Recover::continued`). So the last one starting at or
    // before a comment is the one that may hold it.
    r.broken.sort_unstable();
    for (i, c) in r.b.docs.iter().enumerate() {
        let k = r.broken.partition_point(|&(s, _)| s <= c.start);
        let inside_broken = k > 0 && c.start < r.broken[k - 1].1;
        if !r.b.doc_used[i] && !inside_broken {
            diags.push(r.b.orphan_doc(c.start, c.end));
        }
    }
    // One diagnostic per place and code: the last one made, which is pest's where the
    // `Builder` refused an item that pest read (`3 m/ s`: E0105 for `m/` by the `Builder`,
    // then pest's E0105 for the ` s` that starts no item), as in `parse`, where pest's errors
    // come first.
    diags.reverse();
    let mut seen = HashSet::new();
    diags.retain(|d| seen.insert((d.code, d.primary.span)));
    diags.reverse();
    diags.sort_by_key(|d| d.primary.span.start);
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
    /// The start of the item just read, if pest would read it (the `Builder` may have refused
    /// it): where to start pest to word an error right after it.
    pest_read: Option<usize>,
}

/// The rest of a block, read by pest.
struct Rest {
    /// Where its `}` is.
    close: usize,
    /// The statement before the one pest started at is refused too (E0103).
    drop_prev: bool,
}

/// How a block read statement by statement ends.
enum End {
    /// At its `}`, here.
    Closed(usize),
    /// Without its `}`: a statement of the block around it starts here.
    Parent(usize),
    /// Without its `}`, at the next item.
    Unclosed,
}

/// How reading a broken block goes on after a statement that failed.
enum Resync {
    /// At the statement starting here.
    At(usize),
    /// The block's `}` is here.
    Close(usize),
    /// The block has no `}`: a statement of the block around it starts here.
    Parent(usize),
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
            // Where pest may start to word an error at `pos` as `parse` would: the item before,
            // if pest read it, or the start of the file if nothing came before.
            let prev = if items.is_empty() && self.diags.is_empty() {
                Some(0)
            } else {
                self.pest_read
            };
            self.pest_read = None;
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
    /// `last` ends with an expression (`const`, `def`), `last` becomes a broken item reaching
    /// to `next`.
    fn continued(&mut self, last: &mut Item, pos: usize, next: usize) {
        let end = last.span.end as usize;
        let same_line = self
            .src
            .get(end..pos)
            .is_some_and(|gap| !gap.contains('\n'));
        // An `import "…"` or `units nondimensional` is complete whatever follows it.
        let open_ended = matches!(last.kind, ItemKind::Const { .. } | ItemKind::Def { .. });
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
    /// is where pest may start to word an error right at `pos`.
    fn item(&mut self, pos: usize, prev: Option<usize>) -> (Option<Item>, usize) {
        let mark = self.b.docs_mark();
        if self.fast {
            if let Ok((item, next)) = fast::item_at(&mut self.b, pos) {
                self.pest_read = Some(pos);
                return (Some(item), next);
            }
            self.b.docs_rollback(mark);
            if let Some(kw) = ItemKeyword::from_word(word_at(self.src, pos)) {
                if let Some(block) = block_of(kw) {
                    let doc = self.b.doc(pos);
                    let head = fast::head(&mut self.b, pos, kw);
                    if let (Some(name), Some(body)) = (head.name.clone(), head.body) {
                        return self.block_item(pos, kw, block, doc, name, body, head.table);
                    }
                    self.b.docs_rollback(mark);
                }
            }
        }
        // Where pest's reading ends when the `Builder` refuses what pest read.
        let mut refused_end = None;
        let d = match DescentParser::parse(Rule::item, &self.src[pos..]) {
            Ok(mut pairs) => match pairs.next() {
                Some(pair) => {
                    let end = pos + pair.as_span().end();
                    self.b.base = pos;
                    let built = self.b.item(pair);
                    self.b.base = 0;
                    self.pest_read = Some(pos);
                    match built {
                        Ok(item) => return (Some(item), end),
                        Err(d) => {
                            refused_end = Some(end);
                            d
                        }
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
        self.broken(pos, d, refused_end)
    }

    /// Text that starts no item right after the item at `prev` (or at the start of the file):
    /// pest's error for the rest of the file from `prev`, which knows what could have
    /// continued that item (`const b = 3 +` then `const c …` is "expected an expression, found
    /// the keyword `const`") and that the file could end there.
    fn reworded(&self, prev: usize) -> Option<Diagnostic> {
        let e = DescentParser::parse(Rule::file, &self.src[prev..]).err()?;
        Some(syntax_error::from_pest(
            self.file, self.src, prev, self.scan, e,
        ))
    }

    /// The item at `pos`, not a block read statement by statement, failed with `d`: its
    /// keyword and name, and where to go on — where pest stopped if pest read it and the
    /// `Builder` refused it (`refused_end`), else the next item.
    fn broken(
        &mut self,
        pos: usize,
        d: Diagnostic,
        refused_end: Option<usize>,
    ) -> (Option<Item>, usize) {
        self.diags.push(d);
        // A line that starts an item never continues one (`model X {` is no statement of any
        // block, `const` no word of an expression), even before the error: `mission M { …
        // model point_mass {` fails only at that `{`.
        let limit = refused_end.unwrap_or_else(|| {
            next_item_start(self.src, next_char(self.src, pos)).unwrap_or(self.src.len())
        });
        self.broken.push((pos, limit));
        let word = word_at(self.src, pos);
        let Some(keyword) = ItemKeyword::from_word(word) else {
            return (None, limit);
        };
        let doc = self.b.doc(pos);
        let name = fast::head(&mut self.b, pos, keyword).name;
        let end = trim_back(self.src, self.scan, limit).max(pos + word.len());
        // `import "lib/mars.descent   // Mars` (E0102): the path meant is the rest of the line
        // before a comment.
        let partial = match self.diags.last() {
            Some(d) if keyword == ItemKeyword::Import && d.code == "E0102" => {
                let path_span = d.primary.span;
                let raw = self.src.get(path_span.range()).unwrap_or("");
                let raw = raw.strip_prefix('"').unwrap_or(raw);
                let raw = match raw.find(" //").or_else(|| raw.find("\t//")) {
                    Some(c) => &raw[..c],
                    None => raw,
                };
                let raw = raw.trim_end();
                Some(Box::new(ItemKind::Import {
                    path: super::unescape(raw),
                    path_span,
                }))
            }
            _ => None,
        };
        let item = Item {
            doc,
            kind: ItemKind::Error(BrokenItem {
                keyword,
                keyword_span: self.b.at(pos, pos + word.len()),
                name,
                partial,
            }),
            span: self.b.at(pos, end),
        };
        (Some(item), limit)
    }

    /// The block item at `pos` (`kw name {`, its body from `body`), statement by statement:
    /// an ordinary item if all is well, else a broken one with the statements read.
    #[allow(clippy::too_many_arguments)]
    fn block_item(
        &mut self,
        pos: usize,
        kw: ItemKeyword,
        block: Block,
        doc: Option<String>,
        name: Ident,
        body: usize,
        table: Option<(TableArg, Vec<TableOption>, TypeExpr)>,
    ) -> (Option<Item>, usize) {
        let limit = next_item_start(self.src, next_char(self.src, pos)).unwrap_or(self.src.len());
        let errors = self.diags.len();
        let (stmts, end, pest_reads) = self.statements(block, body, limit, None);
        let close = match end {
            End::Closed(c) => Some(c),
            End::Parent(_) | End::Unclosed => None,
        };
        if pest_reads {
            self.pest_read = Some(pos);
        }
        let keyword_span = self.b.at(pos, pos + kw.as_str().len());
        let next = match close {
            Some(c) => self.after_close(c),
            None => limit,
        };
        let kind = assemble(kw, name.clone(), stmts, table);
        if let (Some(c), true, Some(kind)) = (close, self.diags.len() == errors, &kind) {
            let table_ok = match kind {
                ItemKind::Table { name, rows, .. } => self.b.check_table_rows(name, rows),
                _ => Ok(()),
            };
            match table_ok {
                Ok(()) => {
                    let item = Item {
                        doc,
                        kind: kind.clone(),
                        span: self.b.at(pos, c + 1),
                    };
                    return (Some(item), next);
                }
                Err(d) => self.diags.push(d),
            }
        }
        self.broken.push((pos, next));
        let end = match close {
            Some(c) => c + 1,
            None => trim_back(self.src, self.scan, limit).max(pos + kw.as_str().len()),
        };
        let item = Item {
            doc,
            kind: ItemKind::Error(BrokenItem {
                keyword: kw,
                keyword_span,
                name: Some(name),
                partial: kind.map(Box::new),
            }),
            span: self.b.at(pos, end),
        };
        (Some(item), next)
    }

    /// The statements of a block whose body starts at `body` (after its `{`), the next item at
    /// `limit`, `parent` the block around it (and that block's statements' indentation) if it
    /// is nested; how it ends; and whether pest reads it (the `Builder` may still have refused
    /// statements). Errors go to `self.diags`.
    fn statements(
        &mut self,
        block: Block,
        body: usize,
        limit: usize,
        parent: Option<(Block, usize)>,
    ) -> (Vec<Stmt>, End, bool) {
        let mut pest_reads = true;
        let mut out: Vec<Stmt> = Vec::new();
        let mut p = body;
        loop {
            p = skip_trivia(self.src, p);
            if p >= limit {
                // No `}` before the next item: pest says so, unless pest failed in this block
                // already (which may have hidden its `}`).
                if pest_reads {
                    let end = p.min(self.src.len());
                    if let Err(d) = self
                        .rest(block, end, out.last(), &mut Vec::new())
                        .map(|_| ())
                    {
                        self.diags.push(d);
                    }
                }
                return (out, End::Unclosed, false);
            }
            if self.src.as_bytes()[p] == b'}' {
                return (out, End::Closed(p), pest_reads);
            }
            if self.fast {
                let mark = self.b.docs_mark();
                if let Ok((s, after)) = fast::stmt_at(&mut self.b, p, block, out.last()) {
                    out.push(s);
                    p = if after > p {
                        after
                    } else {
                        next_char(self.src, p)
                    };
                    continue;
                }
                self.b.docs_rollback(mark);
                // A `subject to { … }` is read constraint by constraint.
                if block == Block::Mission && word_at(self.src, p) == "subject" {
                    if let Some(inner) = fast::subject_to_head(&mut self.b, p) {
                        let doc = self.b.doc(p);
                        let indent = p - line_start(self.src.as_bytes(), p);
                        let (cs, end, reads) = self.statements(
                            Block::Constraints,
                            inner,
                            limit,
                            Some((block, indent)),
                        );
                        pest_reads &= reads;
                        let constraints = cs
                            .into_iter()
                            .filter_map(|s| match s {
                                Stmt::Constraint(c) => Some(c),
                                _ => None,
                            })
                            .collect();
                        let stop = match end {
                            End::Closed(c) => c + 1,
                            End::Parent(q) => trim_back(self.src, self.scan, q),
                            End::Unclosed => trim_back(self.src, self.scan, limit),
                        };
                        out.push(Stmt::Mission(MissionStmt {
                            doc,
                            kind: MissionStmtKind::SubjectTo { constraints },
                            span: self.b.at(p, stop.max(p)),
                        }));
                        match end {
                            End::Closed(c) => p = self.after_close(c),
                            End::Parent(q) => p = q,
                            End::Unclosed => return (out, End::Unclosed, false),
                        }
                        continue;
                    }
                }
            }
            let mut more = Vec::new();
            let read = self.rest(block, p, out.last(), &mut more);
            if read.as_ref().is_ok_and(|r| r.drop_prev) {
                out.pop();
            }
            out.append(&mut more);
            match read {
                Ok(r) => return (out, End::Closed(r.close), pest_reads),
                Err(d) => {
                    pest_reads = false;
                    let at = (d.primary.span.start as usize).max(p);
                    // `dry_mass = 1505 kgs` read `dry_mass = 1505`, then failed at `kgs`.
                    if d.code == "E0103" && out.last().is_some_and(|s| self.just_before(s, at)) {
                        out.pop();
                    }
                    self.diags.push(d);
                    let from = at.max(next_char(self.src, p));
                    match self.resync(block, p, from, limit, parent) {
                        Resync::At(q) => p = q,
                        Resync::Close(c) => return (out, End::Closed(c), false),
                        Resync::Parent(q) => return (out, End::Parent(q), false),
                        Resync::End => return (out, End::Unclosed, false),
                    }
                }
            }
        }
    }

    /// Pest on the rest of `block` from the statement at `p`: its statements (pushed to `out`)
    /// and its `}`, or the error. Pest starts at the statement before (`prev`), read again but
    /// not pushed again. A statement the `Builder` refuses (E01xx) is reported and left out.
    fn rest(
        &mut self,
        block: Block,
        p: usize,
        prev: Option<&Stmt>,
        out: &mut Vec<Stmt>,
    ) -> Result<Rest, Diagnostic> {
        let from = prev.map_or(p, |s| (s.span().start as usize).min(p));
        let mut drop_prev = false;
        let mut refused: Option<usize> = None;
        let rule = match block {
            Block::Record => Rule::record_rest,
            Block::Model => Rule::model_rest,
            Block::Mission => Rule::mission_rest,
            Block::Table => Rule::table_rest,
            Block::Simulation => Rule::simulation_rest,
            Block::Campaign => Rule::campaign_rest,
            Block::Sweep => Rule::sweep_rest,
            Block::Constraints => Rule::constraints_rest,
        };
        let pairs = DescentParser::parse(rule, &self.src[from..])
            .map_err(|e| syntax_error::from_pest(self.file, self.src, from, self.scan, e))?;
        let mut close = None;
        let mut last = prev.map(Stmt::span);
        self.b.base = from;
        for c in pairs {
            if c.as_rule() == Rule::rbrace {
                close = Some(from + c.as_span().start());
                continue;
            }
            let start = from + c.as_span().start();
            if start < p {
                continue;
            }
            // `norm(v) <= 1 m/ s`: the `Builder` refused `… m/`; the `s` after it on its line
            // is no statement of its own.
            if refused.is_some_and(|r| !self.src[r..start].contains('\n')) {
                continue;
            }
            refused = None;
            let end = self.b.span(&c).end as usize;
            let built = match block {
                Block::Constraints => self.constraint(c, last),
                Block::Record => self.b.field(c).map(Stmt::Field),
                Block::Model => self.b.model_stmt(c).map(Stmt::Model),
                Block::Mission => self.b.mission_stmt(c).map(Stmt::Mission),
                Block::Table => self.b.table_row(c).map(Stmt::Row),
                Block::Simulation => self.b.simulation_stmt(c).map(Stmt::Simulation),
                Block::Campaign => self.b.campaign_stmt(c).map(Stmt::Campaign),
                Block::Sweep => self.b.sweep_stmt(c).map(Stmt::Sweep),
            };
            match built {
                Ok(s) => {
                    last = Some(s.span());
                    out.push(s);
                }
                Err(d) => {
                    refused = Some(end);
                    // `norm(v) <= 60 furlongs`: the constraint before is not what was written.
                    if d.code == "E0103" {
                        let at = d.primary.span.start as usize;
                        match out.last() {
                            Some(s) if self.just_before(s, at) => {
                                out.pop();
                            }
                            None => drop_prev = prev.is_some_and(|s| self.just_before(s, at)),
                            Some(_) => {}
                        }
                    }
                    self.diags.push(d);
                }
            }
        }
        self.b.base = 0;
        let close = close.ok_or_else(|| internal(self.file, p))?;
        Ok(Rest { close, drop_prev })
    }

    /// One `constraint` pair, `prev` the span of the constraint before it (`norm(v) <= 60
    /// furlongs` is E0103, as in `Builder::constraints`).
    fn constraint(&mut self, c: Pair<'_, Rule>, prev: Option<Span>) -> Result<Stmt, Diagnostic> {
        let mut built = self.b.constraints(std::iter::once(c))?;
        let c = built.pop().ok_or_else(|| internal(self.file, 0))?;
        if let (Some(prev), ConstraintKind::Expr(e)) = (prev, &c.kind) {
            self.b.check_juxtaposed_unit(prev, e)?;
        }
        Ok(Stmt::Constraint(c))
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

    /// Where reading `block` goes on after the statement at `p` failed at `from`: the first
    /// line at or after `from` that starts a statement of `block` at the block's level, or
    /// the block's `}`.
    fn resync(
        &self,
        block: Block,
        p: usize,
        from: usize,
        limit: usize,
        parent: Option<(Block, usize)>,
    ) -> Resync {
        let b = self.src.as_bytes();
        let indent = p - line_start(b, p);
        // Brackets opened since `p` and not closed.
        let mut depth = 0usize;
        // The failed statement's own line may start a statement of the block around (a `}`
        // forgotten before it); it cannot start one of this block again.
        let mut i = line_start(b, p);
        let mut at_line_start = self.src[i..p].bytes().all(|c| c == b' ' || c == b'\t');
        if !at_line_start {
            i = p;
        }
        while i < limit {
            if at_line_start {
                at_line_start = false;
                let mut q = i;
                while matches!(b.get(q), Some(b' ' | b'\t')) {
                    q += 1;
                }
                let col = q - i;
                if let Some((outer, outer_indent)) = parent {
                    // A keyword line ends any statement before it, even before the error.
                    if q >= p && q < limit && col <= outer_indent && stmt_starts(b, outer, q) {
                        return Resync::Parent(q);
                    }
                }
                if q >= from && q < limit {
                    // Constraints are expressions, which may go on over lines: only the
                    // indentation tells a new one.
                    let level = match block {
                        Block::Constraints => col <= indent,
                        _ => depth == 0 || col <= indent,
                    };
                    if level && stmt_starts(b, block, q) {
                        return Resync::At(q);
                    }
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
        Block::Constraints => {
            w == b"during"
                || ident_at(b, q)
                || b.get(q)
                    .is_some_and(|c| c.is_ascii_digit() || matches!(c, b'-' | b'(' | b'['))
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
