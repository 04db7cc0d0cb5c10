//! Text → [`crate::ast::File`]: the pest grammar (`descent.pest`) plus a conversion of its pairs into
//! the AST, with byte spans on every node.
//!
//! Terminology: a *pair* is pest's parse-tree node; `Builder::x` turns a pair of rule `x` into
//! its AST node. Conversion is where the `bad_*` rules of the grammar become precise E01xx
//! diagnostics; pest's own failures are worded in `syntax_error.rs`.
//!
//! Architecture invariant: parsing never panics, whatever the input. Nesting is bounded
//! ([`MAX_NESTING`] brackets, [`MAX_EXPR_DEPTH`] levels of expression tree) so that neither the
//! parser nor any later recursive pass over the tree can overflow the stack.

use pest::iterators::Pair;
use pest::Parser as _;
use pest_derive::Parser;

use crate::ast::*;
use crate::diagnostic::Diagnostic;
use crate::lex::{self, RawComment, Scan};
use crate::span::{FileId, Span};
use crate::syntax_error;

#[derive(Parser)]
#[grammar = "descent.pest"]
pub(crate) struct DescentParser;

/// Deepest nesting of `(`, `[` and `{` accepted.
pub const MAX_NESTING: usize = 64;
/// Deepest expression tree accepted (a chain `a + b + c …` counts one level per operator).
pub const MAX_EXPR_DEPTH: u32 = 256;
/// Largest file accepted, in bytes (spans are `u32`).
pub const MAX_FILE_LEN: usize = 64 << 20;

type Res<T> = Result<T, Diagnostic>;

/// Parses a whole `.descent` file.
///
/// Returns the first syntax error as a diagnostic (E01xx). Plain `//` comments are returned in
/// [`File::comments`]; `///` doc comments go into the `doc` of the item or statement after them.
pub fn parse(file: FileId, src: &str) -> Result<File, Diagnostic> {
    let scan = precheck(file, src)?;
    // The hand-written reader (`fast.rs`) reads files without syntax errors; at anything else
    // it gives up and pest parses the file again, for the precise diagnostic.
    let mut b = Builder::new(file, src, &scan);
    if let Ok(parsed) = fast::file(&mut b) {
        b.check_docs_used()?;
        return Ok(parsed);
    }
    parse_pest(file, src, &scan)
}

/// Parses a whole `.descent` file, going on after syntax errors: every error is reported,
/// and everything the errors leave readable is in the tree.
///
/// On a file without errors this is [`parse`] (the same tree, no diagnostics). Otherwise the
/// diagnostics, in source order, include the one [`parse`] gives (worded the same) and every
/// other error found; an item with an error is an [`ItemKind::Error`] holding its keyword, its
/// name if its header parsed and the statements read (see `recover.rs` for where reading finds
/// its footing again). Too large or too deeply nested a file (E0110) gives an empty tree.
pub fn parse_recovering(file: FileId, src: &str) -> (File, Vec<Diagnostic>) {
    recover::parse_recovering(file, src)
}

/// [`parse`] with pest only, never the fast path: the reference the fast path is tested
/// against (`tests/fast_path.rs`). Not for other uses.
#[doc(hidden)]
pub fn parse_reference(file: FileId, src: &str) -> Result<File, Diagnostic> {
    let scan = precheck(file, src)?;
    parse_pest(file, src, &scan)
}

/// Does the fast path read `src` by itself (no fallback to pest)? For `tests/fast_path.rs`,
/// which requires it of every file of the workspace that parses.
#[doc(hidden)]
pub fn fast_path_reads(file: FileId, src: &str) -> bool {
    let Ok(scan) = precheck(file, src) else {
        return false;
    };
    let mut b = Builder::new(file, src, &scan);
    fast::file(&mut b).is_ok()
}

fn parse_pest(file: FileId, src: &str, scan: &Scan) -> Result<File, Diagnostic> {
    let mut pairs = DescentParser::parse(Rule::file, src)
        .map_err(|e| syntax_error::from_pest(file, src, 0, scan, e))?;
    let top = pairs.next().ok_or_else(|| internal(file, src.len()))?;
    let mut b = Builder::new(file, src, scan);
    let parsed = b.file(top)?;
    b.check_docs_used()?;
    Ok(parsed)
}

/// Parses one expression, e.g. the value of `--set r0=[1500,500,2000]m`.
pub fn parse_expr(file: FileId, src: &str) -> Result<Expr, Diagnostic> {
    let scan = precheck(file, src)?;
    let mut pairs = DescentParser::parse(Rule::expr_only, src)
        .map_err(|e| syntax_error::from_pest(file, src, 0, &scan, e))?;
    let top = pairs.next().ok_or_else(|| internal(file, src.len()))?;
    let mut b = Builder::new(file, src, &scan);
    let inner = first(top, file)?;
    Ok(b.expr(inner)?.0)
}

fn internal(file: FileId, at: usize) -> Diagnostic {
    Diagnostic::error(
        "E0101",
        "the parser could not read this file",
        Span::new(file, at, at),
    )
}

fn precheck(file: FileId, src: &str) -> Res<Scan> {
    if src.len() > MAX_FILE_LEN {
        return Err(Diagnostic::error(
            "E0110",
            format!(
                "file too large ({} bytes, at most {MAX_FILE_LEN})",
                src.len()
            ),
            Span::new(file, 0, 0),
        ));
    }
    let scan = lex::scan(src, MAX_NESTING);
    if let Some(at) = scan.too_deep {
        return Err(Diagnostic::error(
            "E0110",
            format!("brackets nested too deeply (more than {MAX_NESTING} levels)"),
            Span::new(file, at, at + 1),
        )
        .with_label("this bracket is too deep")
        .with_help("name a part of the expression with `let`, `def` or `const`"));
    }
    Ok(scan)
}

fn first(p: Pair<'_, Rule>, file: FileId) -> Res<Pair<'_, Rule>> {
    let end = p.as_span().end();
    p.into_inner()
        .find(|c| c.as_rule() != Rule::EOI)
        .ok_or_else(|| internal(file, end))
}

/// Punctuation rules carry no information once parsed.
fn is_punct(r: Rule) -> bool {
    matches!(
        r,
        Rule::lbrace
            | Rule::rbrace
            | Rule::lparen
            | Rule::rparen
            | Rule::lbracket
            | Rule::rbracket
            | Rule::comma
            | Rule::colon
            | Rule::eq
            | Rule::arrow
            | Rule::fat_arrow
            | Rule::tilde
            | Rule::EOI
    )
}

fn kids(p: Pair<'_, Rule>) -> Vec<Pair<'_, Rule>> {
    p.into_inner().filter(|c| !is_punct(c.as_rule())).collect()
}

/// An expression with the depth of its tree.
type Built = (Expr, u32);

pub(crate) struct Builder<'s> {
    file: FileId,
    src: &'s str,
    /// Where in `src` the text pest parsed starts (pest's positions are relative to it): 0, or
    /// the start of an item or statement parsed on its own by `recover.rs`.
    base: usize,
    docs: Vec<RawComment>,
    doc_used: Vec<bool>,
    /// Indices of `docs` in the order they were marked used (so that a failed attempt can give
    /// them back: [`Builder::docs_mark`], [`Builder::docs_rollback`]).
    doc_log: Vec<usize>,
    plain: Vec<RawComment>,
    /// `(end, start)` of every comment, sorted by end; `end` without trailing whitespace.
    comment_ends: Vec<(usize, usize)>,
}

impl<'s> Builder<'s> {
    fn new(file: FileId, src: &'s str, scan: &Scan) -> Builder<'s> {
        // A comment ends at its newline, so it may end in spaces: its end for trimming a span is
        // that of its text.
        let b = src.as_bytes();
        let comment_ends = scan
            .comments
            .iter()
            .map(|c| {
                let mut end = c.end;
                while end > c.start && b[end - 1].is_ascii_whitespace() {
                    end -= 1;
                }
                (end, c.start)
            })
            .collect();
        let (docs, plain): (Vec<_>, Vec<_>) = scan.comments.iter().partition(|c| c.doc);
        Builder {
            file,
            src,
            base: 0,
            doc_used: vec![false; docs.len()],
            doc_log: Vec::new(),
            docs,
            plain,
            comment_ends,
        }
    }

    /// The pair's span without the whitespace and comments pest skipped at its end (a rule
    /// ending in `x?` or `x*` keeps the whitespace it skipped before trying `x`).
    fn span(&self, p: &Pair<'_, Rule>) -> Span {
        let s = p.as_span();
        let (start, mut end) = (self.base + s.start(), self.base + s.end());
        let b = self.src.as_bytes();
        loop {
            while end > start && b.get(end - 1).is_some_and(u8::is_ascii_whitespace) {
                end -= 1;
            }
            let i = self.comment_ends.partition_point(|&(e, _)| e < end);
            match self.comment_ends.get(i) {
                Some(&(e, cs)) if e == end && cs >= start => end = cs,
                _ => break,
            }
        }
        Span::new(self.file, start, end)
    }

    fn at(&self, start: usize, end: usize) -> Span {
        Span::new(self.file, start, end)
    }

    /// Where the pair ends in `src` (with the whitespace pest skipped at its end).
    fn end_of(&self, p: &Pair<'_, Rule>) -> usize {
        self.base + p.as_span().end()
    }

    fn ident(&self, p: Pair<'_, Rule>) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    fn missing(&self, at: usize) -> Diagnostic {
        internal(self.file, at)
    }

    fn next<'i>(
        &self,
        it: &mut std::vec::IntoIter<Pair<'i, Rule>>,
        at: usize,
    ) -> Res<Pair<'i, Rule>> {
        it.next().ok_or_else(|| self.missing(at))
    }

    // -----------------------------------------------------------------------------------------
    // Comments

    /// The `///` lines before byte `start` (only whitespace and plain comments between),
    /// joined by `\n`; marks them as used.
    fn doc(&mut self, start: usize) -> Option<String> {
        let idx = doc_run(self.src, &self.docs, &self.plain, start);
        let idx: Vec<usize> = idx.into_iter().filter(|i| !self.doc_used[*i]).collect();
        if idx.is_empty() {
            return None;
        }
        let mut lines = Vec::new();
        for i in idx {
            self.doc_used[i] = true;
            self.doc_log.push(i);
            lines.push(doc_text(self.src, self.docs[i]));
        }
        Some(lines.join("\n"))
    }

    /// A mark to roll doc comments back to if what is being read fails.
    pub(crate) fn docs_mark(&self) -> usize {
        self.doc_log.len()
    }

    /// Gives back the doc comments marked used since `mark`.
    pub(crate) fn docs_rollback(&mut self, mark: usize) {
        for i in self.doc_log.drain(mark..) {
            self.doc_used[i] = false;
        }
    }

    fn check_docs_used(&self) -> Res<()> {
        match self
            .docs
            .iter()
            .zip(&self.doc_used)
            .find(|(_, used)| !**used)
        {
            None => Ok(()),
            Some((c, _)) => Err(self.orphan_doc(c.start, c.end)),
        }
    }

    /// E0109 for the doc comment at `start..end`.
    fn orphan_doc(&self, start: usize, end: usize) -> Diagnostic {
        Diagnostic::error(
            "E0109",
            "doc comment `///` documents nothing",
            self.at(start, end),
        )
        .with_label("not followed by an item, a statement or a setting")
        .with_help("use `//` for a plain comment")
    }

    fn comments(&self) -> Vec<Comment> {
        self.plain
            .iter()
            .map(|c| Comment {
                text: self
                    .src
                    .get(c.start + 2..c.end)
                    .unwrap_or("")
                    .trim_end()
                    .to_string(),
                span: self.at(c.start, c.end),
            })
            .collect()
    }

    // -----------------------------------------------------------------------------------------
    // Items

    fn file(&mut self, p: Pair<'_, Rule>) -> Res<File> {
        let span = self.at(0, self.src.len());
        let mut items = Vec::new();
        for it in kids(p) {
            items.push(self.item(it)?);
        }
        Ok(File {
            items,
            comments: self.comments(),
            span,
        })
    }

    fn item(&mut self, p: Pair<'_, Rule>) -> Res<Item> {
        let end = self.end_of(&p);
        let inner = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.missing(end))?;
        let span = self.span(&inner);
        let doc = self.doc(span.start as usize);
        let rule = inner.as_rule();
        let mut k = kids(inner).into_iter();
        let kind = match rule {
            Rule::import_item => {
                let _kw = self.next(&mut k, end)?;
                let s = self.next(&mut k, end)?;
                let path_span = self.span(&s);
                if s.as_rule() == Rule::bad_string {
                    return Err(Diagnostic::error(
                        "E0102",
                        "unterminated string literal",
                        path_span,
                    )
                    .with_label("this string has no closing `\"` on its line")
                    .with_help("add a `\"` at the end of the path"));
                }
                let raw = s.into_inner().next().map(|x| x.as_str()).unwrap_or("");
                ItemKind::Import {
                    path: unescape(raw),
                    path_span,
                }
            }
            Rule::units_item => {
                let _kw = self.next(&mut k, end)?;
                ItemKind::Units {
                    system: self.ident(self.next(&mut k, end)?),
                }
            }
            Rule::const_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let value = self.expr(self.next(&mut k, end)?)?.0;
                ItemKind::Const { name, value }
            }
            Rule::record_item => {
                let kw = self.next(&mut k, end)?;
                let kind = if kw.as_rule() == Rule::kw_body {
                    RecordKind::Body
                } else {
                    RecordKind::Vehicle
                };
                let name = self.ident(self.next(&mut k, end)?);
                let mut fields = Vec::new();
                for f in k {
                    fields.push(self.field(f)?);
                }
                ItemKind::Record { kind, name, fields }
            }
            Rule::model_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let mut stmts = Vec::new();
                for s in k {
                    stmts.push(self.model_stmt(s)?);
                }
                ItemKind::Model { name, stmts }
            }
            Rule::def_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let mut params = Vec::new();
                let mut body = None;
                for c in k {
                    if c.as_rule() == Rule::def_param {
                        let span = self.span(&c);
                        let mut pk = kids(c).into_iter();
                        let pname = self.ident(self.next(&mut pk, end)?);
                        let default = match pk.next() {
                            Some(d) => Some(self.expr(d)?.0),
                            None => None,
                        };
                        params.push(DefParam {
                            name: pname,
                            default,
                            span,
                        });
                    } else {
                        body = Some(self.expr(c)?.0);
                    }
                }
                ItemKind::Def {
                    name,
                    params,
                    body: body.ok_or_else(|| self.missing(end))?,
                }
            }
            Rule::mission_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let mut stmts = Vec::new();
                for s in k {
                    stmts.push(self.mission_stmt(s)?);
                }
                ItemKind::Mission { name, stmts }
            }
            Rule::table_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let arg = self.table_arg(self.next(&mut k, end)?)?;
                let mut options = Vec::new();
                let mut ty = None;
                let mut rows = Vec::new();
                for c in k {
                    match c.as_rule() {
                        Rule::table_option => options.push(self.table_option(c)?),
                        Rule::type_expr => ty = Some(self.type_expr(c)?),
                        _ => rows.push(self.table_row(c)?),
                    }
                }
                let ty = ty.ok_or_else(|| self.missing(end))?;
                self.check_table_rows(&name, &rows)?;
                ItemKind::Table {
                    name,
                    arg,
                    options,
                    ty,
                    rows,
                }
            }
            Rule::simulation_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let mut stmts = Vec::new();
                for s in k {
                    stmts.push(self.simulation_stmt(s)?);
                }
                ItemKind::Simulation { name, stmts }
            }
            Rule::campaign_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let mut stmts = Vec::new();
                for s in k {
                    stmts.push(self.campaign_stmt(s)?);
                }
                ItemKind::Campaign { name, stmts }
            }
            Rule::sweep_item => {
                let _kw = self.next(&mut k, end)?;
                let name = self.ident(self.next(&mut k, end)?);
                let mut stmts = Vec::new();
                for s in k {
                    stmts.push(self.sweep_stmt(s)?);
                }
                ItemKind::Sweep { name, stmts }
            }
            _ => return Err(self.missing(end)),
        };
        Ok(Item { doc, kind, span })
    }

    fn field(&mut self, p: Pair<'_, Rule>) -> Res<Field> {
        let span = self.span(&p);
        let end = span.end as usize;
        let doc = self.doc(span.start as usize);
        let mut k = kids(p).into_iter();
        let name = self.ident(self.next(&mut k, end)?);
        let value = self.expr(self.next(&mut k, end)?)?.0;
        Ok(Field {
            doc,
            name,
            value,
            span,
        })
    }

    fn settings(&mut self, p: Pair<'_, Rule>) -> Res<Vec<Field>> {
        let mut fields = Vec::new();
        for f in kids(p) {
            fields.push(self.field(f)?);
        }
        Ok(fields)
    }

    // -----------------------------------------------------------------------------------------
    // Tables

    fn table_arg(&mut self, p: Pair<'_, Rule>) -> Res<TableArg> {
        let span = self.span(&p);
        let end = span.end as usize;
        let mut k = kids(p).into_iter();
        let name = self.ident(self.next(&mut k, end)?);
        let unit_pair = self.next(&mut k, end)?;
        let inner = kids(unit_pair)
            .into_iter()
            .next()
            .ok_or_else(|| self.missing(end))?;
        let unit = match inner.as_rule() {
            Rule::dimensionless => None,
            _ => Some(self.unit(inner)?),
        };
        Ok(TableArg { name, unit, span })
    }

    fn table_option(&mut self, p: Pair<'_, Rule>) -> Res<TableOption> {
        let span = self.span(&p);
        let end = span.end as usize;
        let mut k = kids(p).into_iter();
        let name = self.ident(self.next(&mut k, end)?);
        let value = self.expr(self.next(&mut k, end)?)?.0;
        Ok(TableOption { name, value, span })
    }

    pub(crate) fn table_row(&mut self, p: Pair<'_, Rule>) -> Res<TableRow> {
        let span = self.span(&p);
        let end = span.end as usize;
        let mut k = kids(p).into_iter();
        let key_pair = self.next(&mut k, end)?;
        let mut negs = Vec::new();
        let mut key = None;
        for c in kids(key_pair) {
            if c.as_rule() == Rule::neg_op {
                negs.push(self.span(&c));
            } else {
                key = Some(self.primary(c)?);
            }
        }
        let key = self.negate(negs, key.ok_or_else(|| self.missing(end))?)?.0;
        let value = self.expr(self.next(&mut k, end)?)?.0;
        Ok(TableRow { key, value, span })
    }

    /// A table interpolates between rows: it needs two (E0111).
    pub(crate) fn check_table_rows(&self, name: &Ident, rows: &[TableRow]) -> Res<()> {
        match rows {
            [] => Err(Diagnostic::error(
                "E0111",
                format!("table `{}` has no rows", name.name),
                name.span,
            )
            .with_label("no rows")
            .with_help(
                "a table needs two rows or more, `key => value`: `0 m => 1.2` and `200 m => 0.9`",
            )),
            [only] => Err(Diagnostic::error(
                "E0111",
                format!("table `{}` has only one row", name.name),
                name.span,
            )
            .with_label("one row")
            .with_secondary(only.span, "the only row")
            .with_help(
                "a table interpolates between two rows or more; for a constant value, use `const`",
            )),
            _ => Ok(()),
        }
    }

    // -----------------------------------------------------------------------------------------
    // Simulations, campaigns and sweeps

    /// The one statement inside a `*_stmt` pair, its span and doc.
    fn stmt_inner<'i>(&mut self, p: Pair<'i, Rule>) -> Res<(Pair<'i, Rule>, Span, Option<String>)> {
        let end = self.end_of(&p);
        let inner = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.missing(end))?;
        let span = self.span(&inner);
        let doc = self.doc(span.start as usize);
        Ok((inner, span, doc))
    }

    /// `setting`: `name = value`.
    fn setting(&mut self, p: Pair<'_, Rule>) -> Res<(Ident, Expr)> {
        let end = self.end_of(&p);
        let mut k = kids(p).into_iter();
        let name = self.ident(self.next(&mut k, end)?);
        let value = self.expr(self.next(&mut k, end)?)?.0;
        Ok((name, value))
    }

    /// The name after a keyword: `mission Fig7`, `simulation Fig7Loop`.
    fn named(&mut self, p: Pair<'_, Rule>) -> Res<Ident> {
        let end = self.end_of(&p);
        let mut k = kids(p).into_iter();
        let _kw = self.next(&mut k, end)?;
        Ok(self.ident(self.next(&mut k, end)?))
    }

    pub(crate) fn simulation_stmt(&mut self, p: Pair<'_, Rule>) -> Res<SimulationStmt> {
        let (inner, span, doc) = self.stmt_inner(p)?;
        let end = span.end as usize;
        let rule = inner.as_rule();
        let kind = match rule {
            Rule::sim_mission => SimulationStmtKind::Mission {
                name: self.named(inner)?,
            },
            Rule::setting => {
                let (name, value) = self.setting(inner)?;
                SimulationStmtKind::Setting { name, value }
            }
            _ => {
                let mut k = kids(inner).into_iter();
                let _kw = self.next(&mut k, end)?;
                match rule {
                    Rule::sim_truth => {
                        let model = self.ident(self.next(&mut k, end)?);
                        let args = match k.next() {
                            Some(a) => self.call_args(a)?.0,
                            None => Vec::new(),
                        };
                        SimulationStmtKind::Truth { model, args }
                    }
                    Rule::sim_control => {
                        let law = self.ident(self.next(&mut k, end)?);
                        let fields = self.settings(self.next(&mut k, end)?)?;
                        SimulationStmtKind::Control { law, fields }
                    }
                    Rule::sim_replan => SimulationStmtKind::Replan {
                        fields: self.settings(self.next(&mut k, end)?)?,
                    },
                    Rule::sim_errors => SimulationStmtKind::Errors {
                        draws: self.draws(self.next(&mut k, end)?)?,
                    },
                    Rule::sim_record => {
                        let mut entries: Vec<RecordEntry> = Vec::new();
                        for e in k {
                            let entry = self.record_entry(e)?;
                            if let (Some(prev), None) = (entries.last(), &entry.value) {
                                self.check_juxtaposed_name(prev.span, &entry.name)?;
                            }
                            entries.push(entry);
                        }
                        SimulationStmtKind::Record { entries }
                    }
                    _ => return Err(self.missing(end)),
                }
            }
        };
        Ok(SimulationStmt { doc, kind, span })
    }

    fn record_entry(&mut self, p: Pair<'_, Rule>) -> Res<RecordEntry> {
        let span = self.span(&p);
        let end = span.end as usize;
        let doc = self.doc(span.start as usize);
        let mut k = kids(p).into_iter();
        let name = self.ident(self.next(&mut k, end)?);
        let value = match k.next() {
            Some(v) => Some(self.expr(v)?.0),
            None => None,
        };
        Ok(RecordEntry {
            doc,
            name,
            value,
            span,
        })
    }

    fn draws(&mut self, p: Pair<'_, Rule>) -> Res<Vec<Draw>> {
        let mut out = Vec::new();
        for d in kids(p) {
            out.push(self.draw(d)?);
        }
        Ok(out)
    }

    fn draw(&mut self, p: Pair<'_, Rule>) -> Res<Draw> {
        let span = self.span(&p);
        let end = span.end as usize;
        let doc = self.doc(span.start as usize);
        let mut k = kids(p).into_iter();
        let target = self.path(self.next(&mut k, end)?);
        let dp = self.next(&mut k, end)?;
        let dspan = self.span(&dp);
        let mut dk = kids(dp).into_iter();
        let name = self.ident(self.next(&mut dk, end)?);
        let args = self.call_args(self.next(&mut dk, end)?)?.0;
        let dist = Distribution {
            name,
            args,
            span: dspan,
        };
        let per = match k.next() {
            Some(pc) => {
                let mut pk = kids(pc).into_iter();
                let _kw = self.next(&mut pk, end)?;
                Some(self.ident(self.next(&mut pk, end)?))
            }
            None => None,
        };
        Ok(Draw {
            doc,
            target,
            dist,
            per,
            span,
        })
    }

    fn path(&self, p: Pair<'_, Rule>) -> DottedName {
        let span = self.span(&p);
        let segments = p.into_inner().map(|id| self.ident(id)).collect();
        DottedName { segments, span }
    }

    pub(crate) fn campaign_stmt(&mut self, p: Pair<'_, Rule>) -> Res<CampaignStmt> {
        let (inner, span, doc) = self.stmt_inner(p)?;
        let end = span.end as usize;
        let kind = match inner.as_rule() {
            Rule::campaign_simulation => CampaignStmtKind::Simulation {
                name: self.named(inner)?,
            },
            Rule::campaign_disperse => {
                let mut k = kids(inner).into_iter();
                let _kw = self.next(&mut k, end)?;
                CampaignStmtKind::Disperse {
                    draws: self.draws(self.next(&mut k, end)?)?,
                }
            }
            _ => {
                let (name, value) = self.setting(inner)?;
                CampaignStmtKind::Setting { name, value }
            }
        };
        Ok(CampaignStmt { doc, kind, span })
    }

    pub(crate) fn sweep_stmt(&mut self, p: Pair<'_, Rule>) -> Res<SweepStmt> {
        let (inner, span, doc) = self.stmt_inner(p)?;
        let end = span.end as usize;
        let kind = match inner.as_rule() {
            Rule::sweep_mission => SweepStmtKind::Mission {
                name: self.named(inner)?,
            },
            Rule::sweep_simulation => SweepStmtKind::Simulation {
                name: self.named(inner)?,
            },
            Rule::sweep_vary => {
                let mut k = kids(inner).into_iter();
                let _kw = self.next(&mut k, end)?;
                // `path ~ (comma ~ path)* ~ kw_by` (the commas filtered out by `kids`).
                let mut targets = Vec::new();
                loop {
                    let p = self.next(&mut k, end)?;
                    if p.as_rule() != Rule::path {
                        break;
                    }
                    targets.push(self.path(p));
                }
                let values = self.expr(self.next(&mut k, end)?)?.0;
                SweepStmtKind::Vary { targets, values }
            }
            _ => {
                let (name, value) = self.setting(inner)?;
                SweepStmtKind::Setting { name, value }
            }
        };
        Ok(SweepStmt { doc, kind, span })
    }

    // -----------------------------------------------------------------------------------------
    // Models

    fn model_stmt(&mut self, p: Pair<'_, Rule>) -> Res<ModelStmt> {
        let end = self.end_of(&p);
        let inner = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.missing(end))?;
        let span = self.span(&inner);
        let doc = self.doc(span.start as usize);
        let rule = inner.as_rule();
        let mut k = kids(inner).into_iter();
        let _kw = self.next(&mut k, end)?;
        let name = self.ident(self.next(&mut k, end)?);
        let kind = match rule {
            Rule::param_stmt => {
                let ty = self.type_expr(self.next(&mut k, end)?)?;
                let default = match k.next() {
                    Some(d) => Some(self.expr(d)?.0),
                    None => None,
                };
                ModelStmtKind::Param { name, ty, default }
            }
            Rule::state_stmt => ModelStmtKind::State {
                name,
                ty: self.type_expr(self.next(&mut k, end)?)?,
            },
            Rule::control_stmt => ModelStmtKind::Control {
                name,
                ty: self.type_expr(self.next(&mut k, end)?)?,
            },
            Rule::let_stmt => ModelStmtKind::Let {
                name,
                value: self.expr(self.next(&mut k, end)?)?.0,
            },
            Rule::der_stmt => ModelStmtKind::Der {
                state: name,
                value: self.expr(self.next(&mut k, end)?)?.0,
            },
            Rule::output_stmt => ModelStmtKind::Output {
                name,
                value: self.expr(self.next(&mut k, end)?)?.0,
            },
            _ => return Err(self.missing(end)),
        };
        Ok(ModelStmt { doc, kind, span })
    }

    fn type_expr(&mut self, p: Pair<'_, Rule>) -> Res<TypeExpr> {
        let span = self.span(&p);
        let end = span.end as usize;
        let mut k = kids(p).into_iter();
        let name = self.next(&mut k, end)?;
        let kind = type_kind(name.as_str()).ok_or_else(|| {
            let s = self.span(&name);
            Diagnostic::error("E0107", format!("unknown type `{}`", name.as_str()), s)
                .with_label("not a type")
                .with_help(type_help(name.as_str()))
        })?;
        let unit = match k.next() {
            None => None,
            Some(tu) => {
                let tend = self.end_of(&tu);
                let mut tk = kids(tu).into_iter();
                let ue = self.next(&mut tk, tend)?;
                if let Some(bad) = tk.next() {
                    let s = self.span(&bad);
                    return Err(Diagnostic::error(
                        "E0105",
                        "malformed unit expression: a unit is written without spaces",
                        Span::new(self.file, self.end_of(&ue), s.end as usize),
                    )
                    .with_label("space inside the unit")
                    .with_help(format!(
                        "write `{}`",
                        self.src
                            .get(self.base + ue.as_span().start()..s.end as usize)
                            .unwrap_or("")
                            .split_whitespace()
                            .collect::<String>()
                    )));
                }
                Some(self.unit(ue)?)
            }
        };
        Ok(TypeExpr { kind, unit, span })
    }

    // -----------------------------------------------------------------------------------------
    // Missions

    fn mission_stmt(&mut self, p: Pair<'_, Rule>) -> Res<MissionStmt> {
        let end = self.end_of(&p);
        let inner = kids(p)
            .into_iter()
            .next()
            .ok_or_else(|| self.missing(end))?;
        let span = self.span(&inner);
        let doc = self.doc(span.start as usize);
        let rule = inner.as_rule();
        let mut k = kids(inner).into_iter();
        let kw = self.next(&mut k, end)?;
        let kind = match rule {
            Rule::mission_model => {
                let name = self.ident(self.next(&mut k, end)?);
                let args = match k.next() {
                    Some(a) => self.call_args(a)?.0,
                    None => Vec::new(),
                };
                MissionStmtKind::Model { name, args }
            }
            Rule::frame_stmt => {
                let key = self.ident(self.next(&mut k, end)?);
                let value = self.ident(self.next(&mut k, end)?);
                MissionStmtKind::Frame { key, value }
            }
            Rule::input_stmt => {
                let name = self.ident(self.next(&mut k, end)?);
                let value = self.expr(self.next(&mut k, end)?)?.0;
                MissionStmtKind::Input { name, value }
            }
            Rule::boundary => {
                let at = if kw.as_rule() == Rule::kw_initial {
                    BoundaryAt::Initial
                } else {
                    BoundaryAt::Final
                };
                let mut conditions: Vec<Expr> = Vec::new();
                for c in k {
                    let e = self.expr(c)?.0;
                    if let Some(prev) = conditions.last() {
                        self.check_juxtaposed_unit(prev.span, &e)?;
                    }
                    conditions.push(e);
                }
                MissionStmtKind::Boundary { at, conditions }
            }
            Rule::objective => {
                let (then_, sense_kw) = if kw.as_rule() == Rule::kw_then {
                    (Some(self.span(&kw)), self.next(&mut k, end)?)
                } else {
                    (None, kw)
                };
                let sense = if sense_kw.as_rule() == Rule::kw_minimize {
                    Sense::Minimize
                } else {
                    Sense::Maximize
                };
                let sense_span = self.span(&sense_kw);
                let value = self.expr(self.next(&mut k, end)?)?.0;
                MissionStmtKind::Objective {
                    then_,
                    sense,
                    sense_span,
                    value,
                }
            }
            Rule::subject_to => {
                let _to = self.next(&mut k, end)?;
                let constraints = self.constraints(k)?;
                MissionStmtKind::SubjectTo { constraints }
            }
            Rule::horizon => MissionStmtKind::Horizon {
                fields: self.settings(self.next(&mut k, end)?)?,
            },
            Rule::convexify => {
                let method = self.ident(self.next(&mut k, end)?);
                let fields = match k.next() {
                    Some(s) => Some(self.settings(s)?),
                    None => None,
                };
                MissionStmtKind::Convexify { method, fields }
            }
            Rule::solver => MissionStmtKind::Solver {
                fields: self.settings(self.next(&mut k, end)?)?,
            },
            Rule::guess => MissionStmtKind::Guess {
                fields: self.settings(self.next(&mut k, end)?)?,
            },
            _ => return Err(self.missing(end)),
        };
        Ok(MissionStmt { doc, kind, span })
    }

    fn constraints<'i>(
        &mut self,
        pairs: impl Iterator<Item = Pair<'i, Rule>>,
    ) -> Res<Vec<ConstraintStmt>> {
        let mut out: Vec<ConstraintStmt> = Vec::new();
        for c in pairs {
            let end = self.end_of(&c);
            let inner = kids(c)
                .into_iter()
                .next()
                .ok_or_else(|| self.missing(end))?;
            let span = self.span(&inner);
            let doc = self.doc(span.start as usize);
            let kind = if inner.as_rule() == Rule::during {
                let mut k = kids(inner).into_iter();
                let _kw = self.next(&mut k, end)?;
                let start = self.expr(self.next(&mut k, end)?)?.0;
                let _dots = self.next(&mut k, end)?;
                let stop = self.expr(self.next(&mut k, end)?)?.0;
                let body = self.constraints(k)?;
                ConstraintKind::During {
                    start,
                    end: stop,
                    body,
                }
            } else {
                let e = self.expr(inner)?.0;
                if let Some(prev) = out.last() {
                    self.check_juxtaposed_unit(prev.span, &e)?;
                }
                ConstraintKind::Expr(e)
            };
            out.push(ConstraintStmt { doc, kind, span });
        }
        Ok(out)
    }

    /// `norm(v) <= 60 furlongs` parses as two statements, `norm(v) <= 60` and `furlongs`; a lone
    /// name right after a literal on the same line is an unknown unit (E0103), not a statement.
    pub(crate) fn check_juxtaposed_unit(&self, prev: Span, e: &Expr) -> Res<()> {
        match &e.kind {
            ExprKind::Name(id) => self.check_juxtaposed_name(prev, id),
            _ => Ok(()),
        }
    }

    /// [`Builder::check_juxtaposed_unit`] for a lone name (a `record { … }` entry).
    pub(crate) fn check_juxtaposed_name(&self, prev: Span, id: &Ident) -> Res<()> {
        let gap = self
            .src
            .get(prev.end as usize..id.span.start as usize)
            .unwrap_or("\n");
        if !gap.chars().all(|c| c == ' ' || c == '\t') {
            return Ok(());
        }
        if !syntax_error::ends_with_literal(self.src, prev.end as usize) {
            return Ok(());
        }
        Err(syntax_error::unknown_unit(self.src, id.span))
    }

    // -----------------------------------------------------------------------------------------
    // Expressions

    fn node(&self, kind: ExprKind, span: Span, depth: u32) -> Res<Built> {
        if depth > MAX_EXPR_DEPTH {
            return Err(Diagnostic::error(
                "E0110",
                format!("expression nested too deeply (more than {MAX_EXPR_DEPTH} levels)"),
                span,
            )
            .with_help("name a part of the expression with `let`, `def` or `const`"));
        }
        Ok((Expr { kind, span }, depth))
    }

    pub(crate) fn expr(&mut self, p: Pair<'_, Rule>) -> Res<Built> {
        let end = self.end_of(&p);
        match p.as_rule() {
            Rule::expr | Rule::and_expr | Rule::sum | Rule::product => self.chain(p),
            Rule::condition => {
                let inner = kids(p)
                    .into_iter()
                    .next()
                    .ok_or_else(|| self.missing(end))?;
                self.expr(inner)
            }
            Rule::cmp_expr => {
                let mut k = kids(p).into_iter();
                let lhs = self.expr(self.next(&mut k, end)?)?;
                let Some(op) = k.next() else {
                    return Ok(lhs);
                };
                if op.as_rule() == Rule::kw_in {
                    let lo = self.expr(self.next(&mut k, end)?)?;
                    let _dots = self.next(&mut k, end)?;
                    let hi = self.expr(self.next(&mut k, end)?)?;
                    let span = lhs.0.span.to(hi.0.span);
                    let d = 1 + lhs.1.max(lo.1).max(hi.1);
                    return self.node(
                        ExprKind::In {
                            value: Box::new(lhs.0),
                            lo: Box::new(lo.0),
                            hi: Box::new(hi.0),
                        },
                        span,
                        d,
                    );
                }
                let rhs = self.expr(self.next(&mut k, end)?)?;
                let bop = match op.as_str() {
                    "<=" => BinOp::Le,
                    ">=" => BinOp::Ge,
                    "<" => BinOp::Lt,
                    ">" => BinOp::Gt,
                    _ => BinOp::Eq,
                };
                self.binary(bop, self.span(&op), lhs, rhs)
            }
            Rule::unary => {
                let ps: Vec<_> = kids(p);
                let mut negs = Vec::new();
                let mut operand = None;
                for c in ps {
                    if c.as_rule() == Rule::neg_op {
                        negs.push(self.span(&c));
                    } else {
                        operand = Some(self.expr(c)?);
                    }
                }
                let operand = operand.ok_or_else(|| self.missing(end))?;
                self.negate(negs, operand)
            }
            Rule::power => self.power(p),
            Rule::postfix => self.postfix(p),
            Rule::arg_value => {
                let mut k = kids(p).into_iter();
                let lo = self.expr(self.next(&mut k, end)?)?;
                match k.next() {
                    None => Ok(lo),
                    Some(_dots) => {
                        let hi = self.expr(self.next(&mut k, end)?)?;
                        let span = lo.0.span.to(hi.0.span);
                        let d = 1 + lo.1.max(hi.1);
                        self.node(
                            ExprKind::Range {
                                lo: Box::new(lo.0),
                                hi: Box::new(hi.0),
                            },
                            span,
                            d,
                        )
                    }
                }
            }
            _ => self.primary(p),
        }
    }

    fn binary(&self, op: BinOp, op_span: Span, lhs: Built, rhs: Built) -> Res<Built> {
        let span = lhs.0.span.to(rhs.0.span);
        let d = 1 + lhs.1.max(rhs.1);
        self.node(
            ExprKind::Binary {
                op,
                op_span,
                lhs: Box::new(lhs.0),
                rhs: Box::new(rhs.0),
            },
            span,
            d,
        )
    }

    /// `operand (op operand)*`, folded to the left.
    fn chain(&mut self, p: Pair<'_, Rule>) -> Res<Built> {
        let end = self.end_of(&p);
        let mut k = kids(p).into_iter();
        let mut acc = self.expr(self.next(&mut k, end)?)?;
        while let Some(op) = k.next() {
            let bop = match (op.as_rule(), op.as_str()) {
                (Rule::kw_or, _) => BinOp::Or,
                (Rule::kw_and, _) => BinOp::And,
                (_, "+") => BinOp::Add,
                (_, "-") => BinOp::Sub,
                (_, "*") => BinOp::Mul,
                _ => BinOp::Div,
            };
            let rhs = self.expr(self.next(&mut k, end)?)?;
            acc = self.binary(bop, self.span(&op), acc, rhs)?;
        }
        Ok(acc)
    }

    fn negate(&self, negs: Vec<Span>, mut operand: Built) -> Res<Built> {
        for n in negs.into_iter().rev() {
            let span = n.to(operand.0.span);
            let d = operand.1 + 1;
            operand = self.node(ExprKind::Neg(Box::new(operand.0)), span, d)?;
        }
        Ok(operand)
    }

    /// `a ^ -b ^ c` is `a ^ (-(b ^ c))`: right-associative, a negation on the right binds
    /// looser than the `^` after it.
    fn power(&mut self, p: Pair<'_, Rule>) -> Res<Built> {
        let end = self.end_of(&p);
        let mut k = kids(p).into_iter();
        let base = self.expr(self.next(&mut k, end)?)?;
        // (span of `^`, spans of the `-` after it, operand)
        let mut rest: Vec<(Span, Vec<Span>, Built)> = Vec::new();
        while let Some(op) = k.next() {
            let op_span = self.span(&op);
            let mut negs = Vec::new();
            loop {
                let c = self.next(&mut k, end)?;
                if c.as_rule() == Rule::neg_op {
                    negs.push(self.span(&c));
                } else {
                    rest.push((op_span, negs, self.expr(c)?));
                    break;
                }
            }
        }
        let Some((mut op_span, mut negs, mut acc)) = rest.pop() else {
            return Ok(base);
        };
        while let Some((prev_op, prev_negs, lhs)) = rest.pop() {
            let rhs = self.negate(negs, acc)?;
            acc = self.binary(BinOp::Pow, op_span, lhs, rhs)?;
            op_span = prev_op;
            negs = prev_negs;
        }
        let rhs = self.negate(negs, acc)?;
        self.binary(BinOp::Pow, op_span, base, rhs)
    }

    fn postfix(&mut self, p: Pair<'_, Rule>) -> Res<Built> {
        let end = self.end_of(&p);
        let mut k = kids(p).into_iter();
        let mut acc = self.expr(self.next(&mut k, end)?)?;
        for op in k {
            let op_end = self.span(&op);
            match op.as_rule() {
                Rule::field_access => {
                    let id = op.into_inner().next().ok_or_else(|| self.missing(end))?;
                    let field = self.ident(id);
                    let span = acc.0.span.to(op_end);
                    let d = acc.1 + 1;
                    acc = self.node(
                        ExprKind::Field {
                            base: Box::new(acc.0),
                            field,
                        },
                        span,
                        d,
                    )?;
                }
                _ => {
                    let inner = kids(op)
                        .into_iter()
                        .next()
                        .ok_or_else(|| self.missing(end))?;
                    let index = self.expr(inner)?;
                    let span = acc.0.span.to(op_end);
                    let d = 1 + acc.1.max(index.1);
                    acc = self.node(
                        ExprKind::Index {
                            base: Box::new(acc.0),
                            index: Box::new(index.0),
                        },
                        span,
                        d,
                    )?;
                }
            }
        }
        Ok(acc)
    }

    fn primary(&mut self, p: Pair<'_, Rule>) -> Res<Built> {
        let span = self.span(&p);
        let end = span.end as usize;
        match p.as_rule() {
            Rule::ident => self.node(ExprKind::Name(self.ident(p)), span, 1),
            Rule::bad_number_lit => {
                let num = p.into_inner().next().ok_or_else(|| self.missing(end))?;
                let nspan = self.span(&num);
                Err(syntax_error::bad_number(num.as_str(), nspan))
            }
            Rule::number_lit => {
                let mut k = kids(p).into_iter();
                let num = self.next(&mut k, end)?;
                let text = num.as_str().to_string();
                let nspan = self.span(&num);
                let value = match text.parse::<f64>() {
                    Ok(v) if v.is_finite() => v,
                    _ => {
                        return Err(Diagnostic::error(
                            "E0104",
                            format!("number literal `{text}` is too large"),
                            nspan,
                        )
                        .with_label("does not fit a 64-bit float"))
                    }
                };
                let unit = match k.next() {
                    Some(u) => Some(self.unit(u)?),
                    None => None,
                };
                self.node(ExprKind::Number { value, text, unit }, span, 1)
            }
            Rule::vector_lit => {
                let mut k = kids(p).into_iter();
                let body = self.next(&mut k, end)?;
                let mut elems = Vec::new();
                let mut d = 0;
                for e in kids(body) {
                    let (e, ed) = self.expr(e)?;
                    d = d.max(ed);
                    elems.push(e);
                }
                let unit = match k.next() {
                    Some(u) => Some(self.unit(u)?),
                    None => None,
                };
                self.node(ExprKind::Vector { elems, unit }, span, d + 1)
            }
            Rule::paren => {
                let inner = kids(p)
                    .into_iter()
                    .next()
                    .ok_or_else(|| self.missing(end))?;
                let (e, d) = self.expr(inner)?;
                self.node(ExprKind::Paren(Box::new(e)), span, d + 1)
            }
            Rule::call => {
                let mut k = kids(p).into_iter();
                let func = self.ident(self.next(&mut k, end)?);
                let (args, d) = self.call_args(self.next(&mut k, end)?)?;
                self.node(ExprKind::Call { func, args }, span, d + 1)
            }
            _ => Err(self.missing(end)),
        }
    }

    fn call_args(&mut self, p: Pair<'_, Rule>) -> Res<(Vec<Arg>, u32)> {
        let mut args = Vec::new();
        let mut d = 0;
        for a in kids(p) {
            let span = self.span(&a);
            let end = span.end as usize;
            let inner = kids(a)
                .into_iter()
                .next()
                .ok_or_else(|| self.missing(end))?;
            let (name, value) = if inner.as_rule() == Rule::named_arg {
                let mut k = kids(inner).into_iter();
                let name = self.ident(self.next(&mut k, end)?);
                (Some(name), self.expr(self.next(&mut k, end)?)?)
            } else {
                (None, self.expr(inner)?)
            };
            d = d.max(value.1);
            args.push(Arg {
                name,
                value: value.0,
                span,
            });
        }
        Ok((args, d))
    }

    // -----------------------------------------------------------------------------------------
    // Units

    /// `m/s^2` → `[(m, 1), (s, -2)]`: each factor's exponent carries the sign of the `/` before
    /// it (see [`UnitExpr`]).
    fn unit(&mut self, p: Pair<'_, Rule>) -> Res<UnitExpr> {
        let span = self.span(&p);
        let mut factors = Vec::new();
        let mut sign = 1;
        let mut last_op: Option<Span> = None;
        for c in kids(p) {
            match c.as_rule() {
                Rule::unit_op => {
                    sign = if c.as_str() == "/" { -1 } else { 1 };
                    last_op = Some(self.span(&c));
                }
                Rule::bad_unit_factor => {
                    let op = last_op.unwrap_or(span);
                    let found = c.as_str();
                    let what = if found.is_empty() {
                        let next = self.src.get(op.end as usize..).unwrap_or("");
                        if next.starts_with([' ', '\t']) {
                            "a space".to_string()
                        } else {
                            syntax_error::describe_found(self.src, op.end as usize)
                        }
                    } else {
                        format!("`{found}`")
                    };
                    let opch = self.src.get(op.range()).unwrap_or("/");
                    return Err(Diagnostic::error(
                        "E0105",
                        format!("malformed unit expression: expected a unit after `{opch}`, found {what}"),
                        op.to(self.span(&c)),
                    )
                    .with_label(format!("`{opch}` must be followed by a unit"))
                    .with_help(format!(
                        "units are written without spaces (`m/s^2`); to {} by a value, put spaces around `{opch}`",
                        if opch == "/" { "divide" } else { "multiply" }
                    )));
                }
                _ => {
                    let fspan = self.span(&c);
                    let mut fk = kids(c).into_iter();
                    let atom = self.next(&mut fk, fspan.end as usize)?;
                    let mut exponent: i32 = 1;
                    if let Some(pow) = fk.next() {
                        exponent = self.unit_exponent(pow)?;
                    }
                    factors.push(UnitFactor {
                        symbol: atom.as_str().to_string(),
                        exponent: exponent.saturating_mul(sign),
                        span: fspan,
                    });
                }
            }
        }
        Ok(UnitExpr { factors, span })
    }

    fn unit_exponent(&self, pow: Pair<'_, Rule>) -> Res<i32> {
        let pspan = self.span(&pow);
        let e = pow
            .into_inner()
            .next()
            .ok_or_else(|| self.missing(pspan.end as usize))?;
        let espan = self.span(&e);
        match e.as_rule() {
            Rule::unit_exp => e.as_str().parse::<i32>().map_err(|_| {
                Diagnostic::error("E0105", "unit exponent too large", espan)
                    .with_label("does not fit a 32-bit integer")
            }),
            Rule::bad_unit_exp_frac => Err(Diagnostic::error(
                "E0108",
                format!("non-integer unit exponent `{}`", e.as_str()),
                espan,
            )
            .with_label("unit exponents must be integers")
            .with_help("write the unit with integer powers, e.g. `m^3/s^2` instead of `m^1.5/s`")),
            _ => {
                let found = if e.as_str().is_empty() || e.as_str() == "-" {
                    syntax_error::describe_found(self.src, espan.end as usize)
                } else {
                    format!("`{}`", e.as_str())
                };
                Err(Diagnostic::error(
                    "E0105",
                    format!("malformed unit expression: expected an integer exponent after `^`, found {found}"),
                    pspan,
                )
                .with_label("expected an integer such as `2` or `-1`")
                .with_help("unit exponents are integer constants written without spaces: `m/s^2`, `m^-1`"))
            }
        }
    }
}

/// Indices into `docs` (in source order) of the doc comments that belong to the node starting at
/// `start`: walking back from `start` over whitespace and comments, every doc comment met.
pub(crate) fn doc_run(
    src: &str,
    docs: &[RawComment],
    plain: &[RawComment],
    start: usize,
) -> Vec<usize> {
    let mut out = Vec::new();
    let mut cursor = start;
    let mut di = docs.partition_point(|c| c.end <= start);
    let mut pi = plain.partition_point(|c| c.end <= start);
    loop {
        // The comment ending last before `cursor`, doc or plain.
        let d = di.checked_sub(1).map(|i| docs[i]);
        let p = pi.checked_sub(1).map(|i| plain[i]);
        let (c, is_doc) = match (d, p) {
            (Some(d), Some(p)) if d.end > p.end => (d, true),
            (Some(d), None) => (d, true),
            (_, Some(p)) => (p, false),
            (None, None) => break,
        };
        let between = src.get(c.end..cursor).unwrap_or("x");
        if !between.chars().all(char::is_whitespace) {
            break;
        }
        if is_doc {
            di -= 1;
            out.push(di);
        } else {
            pi -= 1;
        }
        cursor = c.start;
    }
    out.reverse();
    out
}

fn doc_text(src: &str, c: RawComment) -> String {
    let t = src.get(c.start + 3..c.end).unwrap_or("");
    let t = t.strip_prefix(' ').unwrap_or(t);
    t.trim_end().to_string()
}

fn unescape(raw: &str) -> String {
    let mut out = String::with_capacity(raw.len());
    let mut it = raw.chars();
    while let Some(c) = it.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match it.next() {
            Some('n') => out.push('\n'),
            Some('t') => out.push('\t'),
            Some('"') => out.push('"'),
            Some('\\') => out.push('\\'),
            Some(other) => {
                out.push('\\');
                out.push(other);
            }
            None => out.push('\\'),
        }
    }
    out
}

/// `scalar`, `vecN` (N ≥ 1), `quat`, `mat3`.
pub(crate) fn type_kind(name: &str) -> Option<TypeKind> {
    match name {
        "scalar" => Some(TypeKind::Scalar),
        "quat" => Some(TypeKind::Quat),
        "mat3" => Some(TypeKind::Mat3),
        _ => {
            let digits = name.strip_prefix("vec")?;
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            if digits.starts_with('0') {
                return None;
            }
            digits.parse::<usize>().ok().map(TypeKind::Vec)
        }
    }
}

fn type_help(name: &str) -> String {
    let lower = name.to_ascii_lowercase();
    let digits: String = name.chars().filter(|c| c.is_ascii_digit()).collect();
    let suggestion = if lower.starts_with("vec") && digits.trim_start_matches('0').is_empty() {
        Some("a vector needs at least one element: `vec1`, `vec3`, …".to_string())
    } else if lower.starts_with("vec") {
        Some(format!(
            "did you mean `vec{}`?",
            digits.trim_start_matches('0')
        ))
    } else if lower.starts_with("mat") || lower.starts_with("matrix") {
        Some("the only matrix type is `mat3`".to_string())
    } else if lower.starts_with("quat") {
        Some("did you mean `quat`?".to_string())
    } else if ["scalar", "real", "float", "f64", "number"].contains(&lower.as_str()) {
        Some("did you mean `scalar`?".to_string())
    } else {
        None
    };
    let list = "the types are `scalar`, `vecN` (N ≥ 1, e.g. `vec3`), `quat` and `mat3`";
    match suggestion {
        Some(s) => format!("{s} ({list})"),
        None => list.to_string(),
    }
}

/// Zeroes every span in the file (comments included), to compare trees for equality of
/// content: `strip_spans(parse(format(x))) == strip_spans(parse(x))`.
pub fn strip_spans(file: &mut File) {
    file.span = Span::default();
    for c in &mut file.comments {
        c.span = Span::default();
    }
    for it in &mut file.items {
        strip_item(it);
    }
}

/// Zeroes every span in one expression.
pub fn strip_expr_spans(e: &mut Expr) {
    e.span = Span::default();
    match &mut e.kind {
        ExprKind::Number { unit, .. } => {
            if let Some(u) = unit {
                strip_unit(u);
            }
        }
        ExprKind::Vector { elems, unit } => {
            elems.iter_mut().for_each(strip_expr_spans);
            if let Some(u) = unit {
                strip_unit(u);
            }
        }
        ExprKind::Name(id) => id.span = Span::default(),
        ExprKind::Field { base, field } => {
            strip_expr_spans(base);
            field.span = Span::default();
        }
        ExprKind::Index { base, index } => {
            strip_expr_spans(base);
            strip_expr_spans(index);
        }
        ExprKind::Call { func, args } => {
            func.span = Span::default();
            args.iter_mut().for_each(strip_arg);
        }
        ExprKind::Neg(x) | ExprKind::Paren(x) => strip_expr_spans(x),
        ExprKind::Binary {
            op_span, lhs, rhs, ..
        } => {
            *op_span = Span::default();
            strip_expr_spans(lhs);
            strip_expr_spans(rhs);
        }
        ExprKind::In { value, lo, hi } => {
            strip_expr_spans(value);
            strip_expr_spans(lo);
            strip_expr_spans(hi);
        }
        ExprKind::Range { lo, hi } => {
            strip_expr_spans(lo);
            strip_expr_spans(hi);
        }
    }
}

fn strip_unit(u: &mut UnitExpr) {
    u.span = Span::default();
    for f in &mut u.factors {
        f.span = Span::default();
    }
}

fn strip_arg(a: &mut Arg) {
    a.span = Span::default();
    if let Some(n) = &mut a.name {
        n.span = Span::default();
    }
    strip_expr_spans(&mut a.value);
}

fn strip_field(f: &mut Field) {
    f.span = Span::default();
    f.name.span = Span::default();
    strip_expr_spans(&mut f.value);
}

fn strip_type(t: &mut TypeExpr) {
    t.span = Span::default();
    if let Some(u) = &mut t.unit {
        strip_unit(u);
    }
}

fn strip_constraint(c: &mut ConstraintStmt) {
    c.span = Span::default();
    match &mut c.kind {
        ConstraintKind::Expr(e) => strip_expr_spans(e),
        ConstraintKind::During { start, end, body } => {
            strip_expr_spans(start);
            strip_expr_spans(end);
            body.iter_mut().for_each(strip_constraint);
        }
    }
}

fn strip_path(p: &mut DottedName) {
    p.span = Span::default();
    for s in &mut p.segments {
        s.span = Span::default();
    }
}

fn strip_draw(d: &mut Draw) {
    d.span = Span::default();
    strip_path(&mut d.target);
    d.dist.span = Span::default();
    d.dist.name.span = Span::default();
    d.dist.args.iter_mut().for_each(strip_arg);
    if let Some(p) = &mut d.per {
        p.span = Span::default();
    }
}

fn strip_setting(name: &mut Ident, value: &mut Expr) {
    name.span = Span::default();
    strip_expr_spans(value);
}

fn strip_item(it: &mut Item) {
    it.span = Span::default();
    strip_item_kind(&mut it.kind);
}

fn strip_item_kind(kind: &mut ItemKind) {
    match kind {
        ItemKind::Import { path_span, .. } => *path_span = Span::default(),
        ItemKind::Units { system } => system.span = Span::default(),
        ItemKind::Const { name, value } => {
            name.span = Span::default();
            strip_expr_spans(value);
        }
        ItemKind::Record { name, fields, .. } => {
            name.span = Span::default();
            fields.iter_mut().for_each(strip_field);
        }
        ItemKind::Model { name, stmts } => {
            name.span = Span::default();
            for s in stmts {
                s.span = Span::default();
                match &mut s.kind {
                    ModelStmtKind::Param { name, ty, default } => {
                        name.span = Span::default();
                        strip_type(ty);
                        if let Some(d) = default {
                            strip_expr_spans(d);
                        }
                    }
                    ModelStmtKind::State { name, ty } | ModelStmtKind::Control { name, ty } => {
                        name.span = Span::default();
                        strip_type(ty);
                    }
                    ModelStmtKind::Let { name, value }
                    | ModelStmtKind::Der { state: name, value }
                    | ModelStmtKind::Output { name, value } => {
                        name.span = Span::default();
                        strip_expr_spans(value);
                    }
                }
            }
        }
        ItemKind::Def { name, params, body } => {
            name.span = Span::default();
            for p in params {
                p.span = Span::default();
                p.name.span = Span::default();
                if let Some(d) = &mut p.default {
                    strip_expr_spans(d);
                }
            }
            strip_expr_spans(body);
        }
        ItemKind::Mission { name, stmts } => {
            name.span = Span::default();
            for s in stmts {
                s.span = Span::default();
                match &mut s.kind {
                    MissionStmtKind::Model { name, args } => {
                        name.span = Span::default();
                        args.iter_mut().for_each(strip_arg);
                    }
                    MissionStmtKind::Frame { key, value } => {
                        key.span = Span::default();
                        value.span = Span::default();
                    }
                    MissionStmtKind::Input { name, value } => {
                        name.span = Span::default();
                        strip_expr_spans(value);
                    }
                    MissionStmtKind::Boundary { conditions, .. } => {
                        conditions.iter_mut().for_each(strip_expr_spans)
                    }
                    MissionStmtKind::Objective {
                        then_,
                        sense_span,
                        value,
                        ..
                    } => {
                        if let Some(t) = then_ {
                            *t = Span::default();
                        }
                        *sense_span = Span::default();
                        strip_expr_spans(value);
                    }
                    MissionStmtKind::SubjectTo { constraints } => {
                        constraints.iter_mut().for_each(strip_constraint)
                    }
                    MissionStmtKind::Horizon { fields }
                    | MissionStmtKind::Solver { fields }
                    | MissionStmtKind::Guess { fields } => fields.iter_mut().for_each(strip_field),
                    MissionStmtKind::Convexify { method, fields } => {
                        method.span = Span::default();
                        if let Some(fs) = fields {
                            fs.iter_mut().for_each(strip_field);
                        }
                    }
                }
            }
        }
        ItemKind::Table {
            name,
            arg,
            options,
            ty,
            rows,
        } => {
            name.span = Span::default();
            arg.span = Span::default();
            arg.name.span = Span::default();
            if let Some(u) = &mut arg.unit {
                strip_unit(u);
            }
            for o in options {
                o.span = Span::default();
                strip_setting(&mut o.name, &mut o.value);
            }
            strip_type(ty);
            for r in rows {
                r.span = Span::default();
                strip_expr_spans(&mut r.key);
                strip_expr_spans(&mut r.value);
            }
        }
        ItemKind::Simulation { name, stmts } => {
            name.span = Span::default();
            for s in stmts {
                s.span = Span::default();
                match &mut s.kind {
                    SimulationStmtKind::Mission { name } => name.span = Span::default(),
                    SimulationStmtKind::Truth { model, args } => {
                        model.span = Span::default();
                        args.iter_mut().for_each(strip_arg);
                    }
                    SimulationStmtKind::Control { law, fields } => {
                        law.span = Span::default();
                        fields.iter_mut().for_each(strip_field);
                    }
                    SimulationStmtKind::Replan { fields } => {
                        fields.iter_mut().for_each(strip_field)
                    }
                    SimulationStmtKind::Errors { draws } => draws.iter_mut().for_each(strip_draw),
                    SimulationStmtKind::Record { entries } => {
                        for e in entries {
                            e.span = Span::default();
                            e.name.span = Span::default();
                            if let Some(v) = &mut e.value {
                                strip_expr_spans(v);
                            }
                        }
                    }
                    SimulationStmtKind::Setting { name, value } => strip_setting(name, value),
                }
            }
        }
        ItemKind::Campaign { name, stmts } => {
            name.span = Span::default();
            for s in stmts {
                s.span = Span::default();
                match &mut s.kind {
                    CampaignStmtKind::Simulation { name } => name.span = Span::default(),
                    CampaignStmtKind::Disperse { draws } => draws.iter_mut().for_each(strip_draw),
                    CampaignStmtKind::Setting { name, value } => strip_setting(name, value),
                }
            }
        }
        ItemKind::Sweep { name, stmts } => {
            name.span = Span::default();
            for s in stmts {
                s.span = Span::default();
                match &mut s.kind {
                    SweepStmtKind::Mission { name } | SweepStmtKind::Simulation { name } => {
                        name.span = Span::default()
                    }
                    SweepStmtKind::Vary { targets, values } => {
                        targets.iter_mut().for_each(strip_path);
                        strip_expr_spans(values);
                    }
                    SweepStmtKind::Setting { name, value } => strip_setting(name, value),
                }
            }
        }
        ItemKind::Error(b) => {
            b.keyword_span = Span::default();
            if let Some(n) = &mut b.name {
                n.span = Span::default();
            }
            if let Some(p) = &mut b.partial {
                strip_item_kind(p);
            }
        }
    }
}

#[path = "fast.rs"]
mod fast;

#[path = "recover.rs"]
mod recover;

#[cfg(test)]
#[path = "parse_tests.rs"]
mod tests;
