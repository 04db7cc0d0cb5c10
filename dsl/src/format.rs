//! AST → canonical text (`descent fmt`).
//!
//! Layout: 4-space indent, one statement per line, `{` on the line of its header, one space
//! around binary operators, one space between a literal and its unit (`3100 N`; `%` is written
//! tight: `50%`), numbers as written. Blank lines between items and statements are kept, at
//! most one. Parentheses appear exactly where the tree has [`ExprKind::Paren`].
//!
//! Comments: the source text is read again for the positions of comments. A comment at the end
//! of a line stays at the end of that statement's line; any other comment goes on its own line
//! before the next statement (a comment inside a multi-line statement moves before it). Doc
//! comments are printed from the tree's `doc`.
//!
//! Invariants (tested in `tests/format_props.rs`): `format` is idempotent, and
//! `parse(format(x))` equals `parse(x)` with spans stripped.

use crate::ast::*;
use crate::lex;
use crate::parse::doc_run;
use crate::span::Span;

/// The canonical text of `file`; `src` is the text it was parsed from (for comments and blank
/// lines; pass `""` for a tree built by hand).
pub fn format(file: &File, src: &str) -> String {
    let scan = lex::scan(src, usize::MAX);
    let (docs, plain): (Vec<_>, Vec<_>) = scan.comments.into_iter().partition(|c| c.doc);
    let mut f = Fmt {
        src,
        docs,
        plain,
        comments: &file.comments,
        next: 0,
        out: String::new(),
        indent: 0,
        cursor: 0,
        fresh: true,
    };
    for it in &file.items {
        f.item(it);
    }
    f.comments_before(usize::MAX);
    f.out
}

/// The canonical text of one expression (no comments).
pub fn format_expr(e: &Expr) -> String {
    let mut s = String::new();
    expr(&mut s, e);
    s
}

struct Fmt<'a> {
    src: &'a str,
    docs: Vec<lex::RawComment>,
    plain: Vec<lex::RawComment>,
    comments: &'a [Comment],
    /// The first comment not printed yet.
    next: usize,
    out: String,
    indent: usize,
    /// Byte in `src` up to which everything has been printed (for blank lines).
    cursor: usize,
    /// Nothing printed yet in the current block (no blank line at its top).
    fresh: bool,
}

impl Fmt<'_> {
    fn start_line(&mut self) {
        for _ in 0..self.indent {
            self.out.push_str("    ");
        }
        self.fresh = false;
    }

    /// Ends the current line, with the comment that follows byte `end` on its source line.
    fn end_line(&mut self, end: usize) {
        self.cursor = self.cursor.max(end);
        if let Some(c) = self.comments.get(self.next) {
            let start = c.span.start as usize;
            let gap = self.src.get(end..start);
            if start >= end
                && gap.is_some_and(|g| g.chars().all(|ch| matches!(ch, ' ' | '\t' | ';')))
            {
                self.out.push_str(" //");
                self.out.push_str(&c.text);
                self.cursor = self.cursor.max(c.span.end as usize);
                self.next += 1;
            }
        }
        self.out.push('\n');
    }

    fn line(&mut self, text: &str, end: usize) {
        self.start_line();
        self.out.push_str(text);
        self.end_line(end);
    }

    /// One blank line if the source has one between what was printed last and `pos`.
    fn blank_before(&mut self, pos: usize) {
        if self.fresh {
            return;
        }
        if let Some(gap) = self.src.get(self.cursor..pos) {
            if gap.chars().all(char::is_whitespace) && gap.matches('\n').count() >= 2 {
                self.out.push('\n');
            }
        }
    }

    /// Prints, each on its own line, the comments that start before `pos`.
    fn comments_before(&mut self, pos: usize) {
        while let Some(c) = self.comments.get(self.next) {
            let start = c.span.start as usize;
            if start >= pos {
                break;
            }
            self.blank_before(start);
            self.next += 1;
            self.start_line();
            self.out.push_str("//");
            self.out.push_str(&c.text);
            self.out.push('\n');
            self.cursor = self.cursor.max(c.span.end as usize);
        }
    }

    /// Where a node's text begins in the source: at its first doc comment, if any.
    fn lead(&self, span: Span, doc: Option<&String>) -> usize {
        let start = span.start as usize;
        if doc.is_none() {
            return start;
        }
        doc_run(self.src, &self.docs, &self.plain, start)
            .first()
            .map_or(start, |i| self.docs[*i].start.min(start))
    }

    /// Comments before the node, a blank line if the source has one, and its doc lines.
    /// For a leaf, comments inside it move before it too.
    fn open(&mut self, span: Span, doc: Option<&String>, leaf: bool) {
        let lead = self.lead(span, doc);
        self.comments_before(lead);
        self.blank_before(lead);
        self.comments_before(if leaf {
            span.end as usize
        } else {
            span.start as usize
        });
        if let Some(d) = doc {
            for l in d.split('\n') {
                let mut text = String::from("///");
                if !l.is_empty() {
                    text.push(' ');
                    text.push_str(l);
                }
                self.start_line();
                self.out.push_str(&text);
                self.out.push('\n');
            }
        }
    }

    fn leaf(&mut self, span: Span, doc: Option<&String>, text: &str) {
        self.open(span, doc, true);
        self.line(text, span.end as usize);
    }

    /// `header { … }` with `body` printing the inside one level deeper; `header {}` if empty.
    fn block(
        &mut self,
        span: Span,
        doc: Option<&String>,
        header: &str,
        empty: bool,
        body: impl FnOnce(&mut Self),
    ) {
        self.open(span, doc, false);
        let end = span.end as usize;
        let comment_inside = self
            .comments
            .get(self.next)
            .is_some_and(|c| (c.span.start as usize) < end);
        self.start_line();
        self.out.push_str(header);
        if empty && !comment_inside {
            self.out.push_str(" {}");
            self.end_line(end);
            return;
        }
        self.out.push_str(" {\n");
        self.indent += 1;
        self.fresh = true;
        body(self);
        self.comments_before(end);
        self.indent -= 1;
        self.line("}", end);
    }

    // -----------------------------------------------------------------------------------------
    // Items

    fn item(&mut self, it: &Item) {
        let doc = it.doc.as_ref();
        match &it.kind {
            ItemKind::Import { path, .. } => {
                self.leaf(it.span, doc, &format!("import {}", quote(path)))
            }
            ItemKind::Units { system } => {
                self.leaf(it.span, doc, &format!("units {}", system.name))
            }
            ItemKind::Const { name, value } => self.leaf(
                it.span,
                doc,
                &format!("const {} = {}", name.name, format_expr(value)),
            ),
            ItemKind::Record { kind, name, fields } => {
                let kw = match kind {
                    RecordKind::Body => "body",
                    RecordKind::Vehicle => "vehicle",
                };
                self.block(
                    it.span,
                    doc,
                    &format!("{kw} {}", name.name),
                    fields.is_empty(),
                    |f| f.fields(fields),
                );
            }
            ItemKind::Model { name, stmts } => self.block(
                it.span,
                doc,
                &format!("model {}", name.name),
                stmts.is_empty(),
                |f| {
                    for s in stmts {
                        f.model_stmt(s);
                    }
                },
            ),
            ItemKind::Def { name, params, body } => {
                let ps: Vec<String> = params
                    .iter()
                    .map(|p| match &p.default {
                        Some(d) => format!("{} = {}", p.name.name, format_expr(d)),
                        None => p.name.name.clone(),
                    })
                    .collect();
                self.leaf(
                    it.span,
                    doc,
                    &format!(
                        "def {}({}) = {}",
                        name.name,
                        ps.join(", "),
                        format_expr(body)
                    ),
                );
            }
            ItemKind::Mission { name, stmts } => self.block(
                it.span,
                doc,
                &format!("mission {}", name.name),
                stmts.is_empty(),
                |f| {
                    for s in stmts {
                        f.mission_stmt(s);
                    }
                },
            ),
            ItemKind::Table {
                name,
                arg,
                options,
                ty,
                rows,
            } => {
                let mut header = format!("table {}({}: ", name.name, arg.name.name);
                match &arg.unit {
                    Some(u) => header.push_str(&u.to_string()),
                    None => header.push('1'),
                }
                for o in options {
                    header.push_str(&format!(", {} = {}", o.name.name, format_expr(&o.value)));
                }
                header.push_str(&format!(") -> {}", type_text(ty)));
                self.block(it.span, doc, &header, rows.is_empty(), |f| {
                    let keys: Vec<String> = rows.iter().map(|r| format_expr(&r.key)).collect();
                    for (i, r) in rows.iter().enumerate() {
                        let text = format!("{} => {}", keys[i], format_expr(&r.value));
                        f.leaf(r.span, None, &keep_apart(&text, keys.get(i + 1)));
                    }
                });
            }
            ItemKind::Simulation { name, stmts } => self.block(
                it.span,
                doc,
                &format!("simulation {}", name.name),
                stmts.is_empty(),
                |f| {
                    for s in stmts {
                        f.simulation_stmt(s);
                    }
                },
            ),
            ItemKind::Campaign { name, stmts } => self.block(
                it.span,
                doc,
                &format!("campaign {}", name.name),
                stmts.is_empty(),
                |f| {
                    for s in stmts {
                        f.campaign_stmt(s);
                    }
                },
            ),
            ItemKind::Sweep { name, stmts } => self.block(
                it.span,
                doc,
                &format!("sweep {}", name.name),
                stmts.is_empty(),
                |f| {
                    for s in stmts {
                        f.sweep_stmt(s);
                    }
                },
            ),
            ItemKind::Error(_) => self.verbatim(it.span, doc),
        }
    }

    /// An item with a syntax error, as written (its comments included).
    fn verbatim(&mut self, span: Span, doc: Option<&String>) {
        self.open(span, doc, false);
        let end = span.end as usize;
        let text = self.src.get(span.range()).unwrap_or("");
        for l in text.lines() {
            self.out.push_str(l.trim_end());
            self.out.push('\n');
        }
        while self
            .comments
            .get(self.next)
            .is_some_and(|c| (c.span.start as usize) < end)
        {
            self.next += 1;
        }
        self.cursor = self.cursor.max(end);
    }

    fn setting(&mut self, span: Span, doc: Option<&String>, name: &Ident, value: &Expr) {
        self.leaf(
            span,
            doc,
            &format!("{} = {}", name.name, format_expr(value)),
        );
    }

    fn draws(&mut self, span: Span, doc: Option<&String>, kw: &str, draws: &[Draw]) {
        self.block(span, doc, kw, draws.is_empty(), |f| {
            for d in draws {
                let mut t = format!(
                    "{} ~ {}{}",
                    path_text(&d.target),
                    d.dist.name.name,
                    args_text(&d.dist.args)
                );
                if let Some(p) = &d.per {
                    t.push_str(" per ");
                    t.push_str(&p.name);
                }
                f.leaf(d.span, d.doc.as_ref(), &t);
            }
        });
    }

    fn simulation_stmt(&mut self, s: &SimulationStmt) {
        let doc = s.doc.as_ref();
        match &s.kind {
            SimulationStmtKind::Mission { name } => {
                self.leaf(s.span, doc, &format!("mission {}", name.name))
            }
            SimulationStmtKind::Truth { model, args } => {
                let mut t = format!("truth {}", model.name);
                if !args.is_empty() {
                    t.push_str(&args_text(args));
                }
                self.leaf(s.span, doc, &t);
            }
            SimulationStmtKind::Control { law, fields } => self.block(
                s.span,
                doc,
                &format!("control {}", law.name),
                fields.is_empty(),
                |f| f.fields(fields),
            ),
            SimulationStmtKind::Replan { fields } => {
                self.block(s.span, doc, "replan", fields.is_empty(), |f| {
                    f.fields(fields)
                })
            }
            SimulationStmtKind::Errors { draws } => self.draws(s.span, doc, "errors", draws),
            SimulationStmtKind::Record { entries } => {
                self.block(s.span, doc, "record", entries.is_empty(), |f| {
                    for e in entries {
                        let t = match &e.value {
                            Some(v) => format!("{} = {}", e.name.name, format_expr(v)),
                            None => e.name.name.clone(),
                        };
                        f.leaf(e.span, e.doc.as_ref(), &t);
                    }
                })
            }
            SimulationStmtKind::Setting { name, value } => self.setting(s.span, doc, name, value),
        }
    }

    fn campaign_stmt(&mut self, s: &CampaignStmt) {
        let doc = s.doc.as_ref();
        match &s.kind {
            CampaignStmtKind::Simulation { name } => {
                self.leaf(s.span, doc, &format!("simulation {}", name.name))
            }
            CampaignStmtKind::Disperse { draws } => self.draws(s.span, doc, "disperse", draws),
            CampaignStmtKind::Setting { name, value } => self.setting(s.span, doc, name, value),
        }
    }

    fn sweep_stmt(&mut self, s: &SweepStmt) {
        let doc = s.doc.as_ref();
        match &s.kind {
            SweepStmtKind::Mission { name } => {
                self.leaf(s.span, doc, &format!("mission {}", name.name))
            }
            SweepStmtKind::Simulation { name } => {
                self.leaf(s.span, doc, &format!("simulation {}", name.name))
            }
            SweepStmtKind::Vary { targets, values } => {
                let targets: Vec<String> = targets.iter().map(path_text).collect();
                self.leaf(
                    s.span,
                    doc,
                    &format!("vary {} by {}", targets.join(", "), format_expr(values)),
                )
            }
            SweepStmtKind::Setting { name, value } => self.setting(s.span, doc, name, value),
        }
    }

    fn fields(&mut self, fields: &[Field]) {
        for fl in fields {
            self.leaf(
                fl.span,
                fl.doc.as_ref(),
                &format!("{} = {}", fl.name.name, format_expr(&fl.value)),
            );
        }
    }

    fn model_stmt(&mut self, s: &ModelStmt) {
        let text = match &s.kind {
            ModelStmtKind::Param { name, ty, default } => {
                let mut t = format!("param {}: {}", name.name, type_text(ty));
                if let Some(d) = default {
                    t.push_str(" = ");
                    t.push_str(&format_expr(d));
                }
                t
            }
            ModelStmtKind::State { name, ty } => format!("state {}: {}", name.name, type_text(ty)),
            ModelStmtKind::Control { name, ty } => {
                format!("control {}: {}", name.name, type_text(ty))
            }
            ModelStmtKind::Let { name, value } => {
                format!("let {} = {}", name.name, format_expr(value))
            }
            ModelStmtKind::Der { state, value } => {
                format!("der {} = {}", state.name, format_expr(value))
            }
            ModelStmtKind::Output { name, value } => {
                format!("output {} = {}", name.name, format_expr(value))
            }
        };
        self.leaf(s.span, s.doc.as_ref(), &text);
    }

    fn mission_stmt(&mut self, s: &MissionStmt) {
        let doc = s.doc.as_ref();
        match &s.kind {
            MissionStmtKind::Model { name, args } => {
                let mut t = format!("model {}", name.name);
                if !args.is_empty() {
                    t.push_str(&args_text(args));
                }
                self.leaf(s.span, doc, &t);
            }
            MissionStmtKind::Frame { key, value } => {
                self.leaf(s.span, doc, &format!("frame {} = {}", key.name, value.name))
            }
            MissionStmtKind::Input { name, value } => self.leaf(
                s.span,
                doc,
                &format!("input {} = {}", name.name, format_expr(value)),
            ),
            MissionStmtKind::Boundary { at, conditions } => {
                let kw = match at {
                    BoundaryAt::Initial => "initial",
                    BoundaryAt::Final => "final",
                };
                self.block(s.span, doc, kw, conditions.is_empty(), |f| {
                    let texts: Vec<String> = conditions.iter().map(format_expr).collect();
                    for (i, (c, t)) in conditions.iter().zip(&texts).enumerate() {
                        let t = keep_apart(t, texts.get(i + 1));
                        f.leaf(c.span, None, &t);
                    }
                });
            }
            MissionStmtKind::Objective {
                then_,
                sense,
                value,
                ..
            } => {
                let kw = match sense {
                    Sense::Minimize => "minimize",
                    Sense::Maximize => "maximize",
                };
                let then = if then_.is_some() { "then " } else { "" };
                self.leaf(s.span, doc, &format!("{then}{kw} {}", format_expr(value)));
            }
            MissionStmtKind::SubjectTo { constraints } => {
                self.block(s.span, doc, "subject to", constraints.is_empty(), |f| {
                    f.constraints(constraints)
                })
            }
            MissionStmtKind::Horizon { fields } => {
                self.block(s.span, doc, "horizon", fields.is_empty(), |f| {
                    f.fields(fields)
                })
            }
            MissionStmtKind::Convexify { method, fields } => match fields {
                None => self.leaf(s.span, doc, &format!("convexify {}", method.name)),
                Some(fields) => self.block(
                    s.span,
                    doc,
                    &format!("convexify {}", method.name),
                    fields.is_empty(),
                    |f| f.fields(fields),
                ),
            },
            MissionStmtKind::Solver { fields } => {
                self.block(s.span, doc, "solver", fields.is_empty(), |f| {
                    f.fields(fields)
                })
            }
            MissionStmtKind::Guess { fields } => {
                self.block(s.span, doc, "guess", fields.is_empty(), |f| {
                    f.fields(fields)
                })
            }
        }
    }

    fn constraints(&mut self, cs: &[ConstraintStmt]) {
        let texts: Vec<Option<String>> = cs
            .iter()
            .map(|c| match &c.kind {
                ConstraintKind::Expr(e) => Some(format_expr(e)),
                ConstraintKind::During { .. } => None,
            })
            .collect();
        for (i, c) in cs.iter().enumerate() {
            match &c.kind {
                ConstraintKind::Expr(e) => {
                    let t = texts[i].clone().unwrap_or_else(|| format_expr(e));
                    let next = texts.get(i + 1).and_then(|n| n.as_ref());
                    self.leaf(c.span, c.doc.as_ref(), &keep_apart(&t, next));
                }
                ConstraintKind::During { start, end, body } => self.block(
                    c.span,
                    c.doc.as_ref(),
                    &format!("during {} .. {}", format_expr(start), format_expr(end)),
                    body.is_empty(),
                    |f| f.constraints(body),
                ),
            }
        }
    }
}

/// Newlines are whitespace: an expression statement followed by one that starts with `-` would
/// read as a subtraction, so it keeps a `;`.
fn keep_apart(text: &str, next: Option<&String>) -> String {
    if next.is_some_and(|n| n.starts_with('-')) {
        format!("{text};")
    } else {
        text.to_string()
    }
}

// ---------------------------------------------------------------------------------------------
// Expressions, types, units

fn quote(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn path_text(p: &DottedName) -> String {
    let names: Vec<&str> = p.segments.iter().map(|s| s.name.as_str()).collect();
    names.join(".")
}

fn type_text(t: &TypeExpr) -> String {
    let mut s = match t.kind {
        TypeKind::Scalar => "scalar".to_string(),
        TypeKind::Vec(n) => format!("vec{n}"),
        TypeKind::Quat => "quat".to_string(),
        TypeKind::Mat3 => "mat3".to_string(),
    };
    if let Some(u) = &t.unit {
        s.push('[');
        s.push_str(&u.to_string());
        s.push(']');
    }
    s
}

fn with_unit(out: &mut String, unit: &Option<UnitExpr>) {
    if let Some(u) = unit {
        let text = u.to_string();
        if text != "%" {
            out.push(' ');
        }
        out.push_str(&text);
    }
}

fn args_text(args: &[Arg]) -> String {
    let mut s = String::from("(");
    for (i, a) in args.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        if let Some(n) = &a.name {
            s.push_str(&n.name);
            s.push_str(" = ");
        }
        expr(&mut s, &a.value);
    }
    s.push(')');
    s
}

fn expr(out: &mut String, e: &Expr) {
    match &e.kind {
        ExprKind::Number { text, unit, .. } => {
            out.push_str(text);
            with_unit(out, unit);
        }
        ExprKind::Vector { elems, unit } => {
            out.push('[');
            for (i, x) in elems.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                expr(out, x);
            }
            out.push(']');
            with_unit(out, unit);
        }
        ExprKind::Name(id) => out.push_str(&id.name),
        ExprKind::Field { base, field } => {
            expr(out, base);
            out.push('.');
            out.push_str(&field.name);
        }
        ExprKind::Index { base, index } => {
            expr(out, base);
            out.push('[');
            expr(out, index);
            out.push(']');
        }
        ExprKind::Call { func, args } => {
            out.push_str(&func.name);
            out.push_str(&args_text(args));
        }
        ExprKind::Neg(x) => {
            out.push('-');
            expr(out, x);
        }
        ExprKind::Binary { op, lhs, rhs, .. } => {
            expr(out, lhs);
            out.push(' ');
            out.push_str(op.as_str());
            out.push(' ');
            expr(out, rhs);
        }
        ExprKind::In { value, lo, hi } => {
            expr(out, value);
            out.push_str(" in ");
            expr(out, lo);
            out.push_str(" .. ");
            expr(out, hi);
        }
        ExprKind::Range { lo, hi } => {
            expr(out, lo);
            out.push_str(" .. ");
            expr(out, hi);
        }
        ExprKind::Paren(x) => {
            out.push('(');
            expr(out, x);
            out.push(')');
        }
    }
}

#[cfg(test)]
#[path = "format_tests.rs"]
mod tests;
