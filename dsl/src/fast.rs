//! The fast path of [`super::parse`]: a hand-written recursive-descent reader of exactly the
//! language of `descent.pest`, building the AST directly from the bytes.
//!
//! Pest with its pair tree costs about 3,500 instructions per byte of input; this reader costs a
//! few dozen. It handles only files without syntax errors: at the first thing it does not expect
//! it gives up ([`Bail`]) and the caller parses again with pest, which words the error exactly as
//! before. So the two paths can only differ if this reader accepts a file that pest rejects or
//! builds a different tree, and `tests/fast_path.rs` compares them on every fixture and on
//! thousands of randomly edited ones.
//!
//! How it stays equal to the PEG: every rule reads from the start of its first token and stops
//! at the end of its last one (`tok_end`), which is what `Builder::span` makes of a pest pair
//! (the pair without the whitespace and comments skipped at its end). At every ordered choice,
//! optional or repetition of the grammar, the reader takes a branch only on a test that the
//! branch's first tokens would pass; a branch chosen that way that then fails is a bail, never a
//! silent backtrack. Where pest backtracks in files that do parse (a word after a number that is
//! not a unit, `f` not followed by `(`, `.` not followed by a field name), the test is exact.
//! Doc comments are attached by the same `Builder`, in the same order (item before its parts).
//!
//! A few valid but odd forms need a backtrack this reader does not do, and go to pest: an index
//! that fails (`v = e[0, 0, 0] m/s` is `v = e` then a vector), a call whose arguments fail, a
//! `=`, `..` or operator whose right side fails, U+FEFF inside the file.

use super::{type_kind, unescape, Builder, Built};
use crate::ast::*;
use crate::span::Span;

/// Not read by the fast path: parse again with pest.
#[derive(Debug)]
pub(super) struct Bail;

type R<T> = Result<T, Bail>;

/// Reads a whole file; `b` attaches doc comments and holds the plain ones.
pub(super) fn file(b: &mut Builder<'_>) -> R<File> {
    let src = b.src;
    // The grammar skips U+FEFF as whitespace but `Builder::span` does not trim it from the end
    // of a pair; rare enough to leave to pest.
    if src.contains('\u{FEFF}') {
        return Err(Bail);
    }
    let mut r = Reader::new(b, 0);
    let mut items = Vec::new();
    loop {
        r.skip();
        if r.pos >= r.src.len() {
            break;
        }
        items.push(r.item()?);
    }
    Ok(File {
        items,
        comments: r.b.comments(),
        span: r.b.at(0, src.len()),
    })
}

// ---------------------------------------------------------------------------------------------
// Entry points for the recovering parser (`recover.rs`): one item, one statement, a header.

/// Reads the item at `pos`; returns it and where the next one may start. (The entry points
/// expect a text without U+FEFF, as [`file`] does.)
pub(super) fn item_at(b: &mut Builder<'_>, pos: usize) -> R<(Item, usize)> {
    let mut r = Reader::new(b, pos);
    let item = r.item()?;
    Ok((item, r.pos))
}

/// The kinds of block whose statements the recovering parser reads one by one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Block {
    /// `body` and `vehicle`: fields.
    Record,
    Model,
    Mission,
    /// Rows.
    Table,
    Simulation,
    Campaign,
    Sweep,
    /// The constraints of a `subject to { … }` block of a mission.
    Constraints,
}

/// One statement of a block.
pub(super) enum Stmt {
    Field(Field),
    Model(ModelStmt),
    Mission(MissionStmt),
    Row(TableRow),
    Simulation(SimulationStmt),
    Campaign(CampaignStmt),
    Sweep(SweepStmt),
    Constraint(ConstraintStmt),
}

impl Stmt {
    pub(super) fn span(&self) -> Span {
        match self {
            Stmt::Field(x) => x.span,
            Stmt::Model(x) => x.span,
            Stmt::Mission(x) => x.span,
            Stmt::Row(x) => x.span,
            Stmt::Simulation(x) => x.span,
            Stmt::Campaign(x) => x.span,
            Stmt::Sweep(x) => x.span,
            Stmt::Constraint(x) => x.span,
        }
    }
}

/// Reads one statement of `block` at `pos` (its `;` too); returns it and where the next may
/// start. `prev` is the statement before in the block.
pub(super) fn stmt_at(
    b: &mut Builder<'_>,
    pos: usize,
    block: Block,
    prev: Option<&Stmt>,
) -> R<(Stmt, usize)> {
    let mut r = Reader::new(b, pos);
    let stmt = match block {
        Block::Constraints => {
            if !r.constraint_starts() {
                return Err(Bail);
            }
            let c = r.constraint(prev.map(Stmt::span))?;
            r.semicolon();
            Stmt::Constraint(c)
        }
        Block::Record => {
            if !r.ident_at(pos) {
                return Err(Bail);
            }
            let f = r.field()?;
            r.semicolon();
            Stmt::Field(f)
        }
        Block::Model => {
            if !matches!(
                r.word(),
                b"param" | b"state" | b"control" | b"let" | b"der" | b"output"
            ) {
                return Err(Bail);
            }
            Stmt::Model(r.model_stmt()?)
        }
        Block::Mission => Stmt::Mission(r.mission_stmt()?),
        Block::Table => {
            if !matches!(r.peek(), b'-' | b'.' | b'0'..=b'9') {
                return Err(Bail);
            }
            let row = r.table_row()?;
            r.semicolon();
            Stmt::Row(row)
        }
        Block::Simulation => {
            if !matches!(r.word(), b"mission" | b"control") && !r.ident_at(pos) {
                return Err(Bail);
            }
            Stmt::Simulation(r.simulation_stmt()?)
        }
        Block::Campaign => {
            if r.word() != b"simulation" && !r.ident_at(pos) {
                return Err(Bail);
            }
            Stmt::Campaign(r.campaign_stmt()?)
        }
        Block::Sweep => {
            if !matches!(r.word(), b"mission" | b"simulation") && !r.ident_at(pos) {
                return Err(Bail);
            }
            Stmt::Sweep(r.sweep_stmt()?)
        }
    };
    Ok((stmt, r.pos))
}

/// `subject to {` at `pos`: where the constraints start.
pub(super) fn subject_to_head(b: &mut Builder<'_>, pos: usize) -> Option<usize> {
    let mut r = Reader::new(b, pos);
    r.expect_kw(b"subject").ok()?;
    r.skip();
    r.expect_kw(b"to").ok()?;
    r.expect(b'{').ok()?;
    Some(r.pos)
}

/// What a broken item's header says: its name, and for a block item whose header reads
/// through `{`, where its body starts (and a table's argument, options and type).
pub(super) struct Head {
    pub name: Option<Ident>,
    pub body: Option<usize>,
    pub table: Option<(TableArg, Vec<TableOption>, TypeExpr)>,
}

/// Reads the header of the item at `pos`, which starts with the keyword `kw`, as far as it
/// goes.
pub(super) fn head(b: &mut Builder<'_>, pos: usize, kw: ItemKeyword) -> Head {
    let mut out = Head {
        name: None,
        body: None,
        table: None,
    };
    let mut r = Reader::new(b, pos);
    r.bump(kw.as_str().len());
    if matches!(kw, ItemKeyword::Import | ItemKeyword::Units) {
        return out;
    }
    let Ok(name) = r.next_ident() else {
        return out;
    };
    out.name = Some(name);
    match kw {
        ItemKeyword::Const | ItemKeyword::Def => {}
        ItemKeyword::Table => {
            if let Ok(t) = r.table_head() {
                out.table = Some(t);
                out.body = Some(r.pos);
            }
        }
        _ => {
            if r.expect(b'{').is_ok() {
                out.body = Some(r.pos);
            }
        }
    }
    out
}

fn is_ident_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

fn is_ident_start(c: u8) -> bool {
    c.is_ascii_alphabetic() || c == b'_'
}

/// The reserved words of `keyword` in the grammar.
fn is_keyword(w: &[u8]) -> bool {
    matches!(
        w,
        b"import"
            | b"units"
            | b"const"
            | b"body"
            | b"vehicle"
            | b"model"
            | b"def"
            | b"mission"
            | b"param"
            | b"state"
            | b"control"
            | b"let"
            | b"der"
            | b"output"
            | b"frame"
            | b"input"
            | b"minimize"
            | b"maximize"
            | b"then"
            | b"subject"
            | b"horizon"
            | b"convexify"
            | b"solver"
            | b"during"
            | b"and"
            | b"or"
            | b"in"
            | b"table"
            | b"simulation"
            | b"campaign"
            | b"sweep"
    )
}

/// The symbols of `unit_atom` (besides `%`).
fn is_unit_symbol(w: &[u8]) -> bool {
    matches!(
        w,
        b"mbar"
            | b"min"
            | b"mm"
            | b"ms"
            | b"m"
            | b"km"
            | b"kg"
            | b"kN"
            | b"kPa"
            | b"cm"
            | b"ft"
            | b"s"
            | b"h"
            | b"N"
            | b"lbf"
            | b"Pa"
            | b"bar"
            | b"J"
            | b"W"
            | b"Hz"
            | b"rad"
            | b"deg"
    )
}

struct Reader<'a, 's> {
    src: &'s [u8],
    text: &'s str,
    pos: usize,
    /// End of the last token read.
    tok_end: usize,
    b: &'a mut Builder<'s>,
}

impl<'a, 's> Reader<'a, 's> {
    /// A reader of `b`'s text from `pos` (the caller makes sure the text has no U+FEFF: see
    /// [`file`]).
    fn new(b: &'a mut Builder<'s>, pos: usize) -> Reader<'a, 's> {
        let text = b.src;
        Reader {
            src: text.as_bytes(),
            text,
            pos,
            tok_end: pos,
            b,
        }
    }

    // -----------------------------------------------------------------------------------------
    // Bytes and tokens

    fn at(&self, i: usize) -> u8 {
        self.src.get(i).copied().unwrap_or(0)
    }

    fn peek(&self) -> u8 {
        self.at(self.pos)
    }

    fn span(&self, start: usize, end: usize) -> Span {
        self.b.at(start, end)
    }

    /// `(WHITESPACE | COMMENT)*` (U+FEFF excluded up front).
    fn skip(&mut self) {
        loop {
            match self.peek() {
                b' ' | b'\t' | b'\r' | b'\n' => self.pos += 1,
                b'/' if self.at(self.pos + 1) == b'/' => {
                    while self.pos < self.src.len() && self.src[self.pos] != b'\n' {
                        self.pos += 1;
                    }
                }
                _ => return,
            }
        }
    }

    fn word_end(&self, from: usize) -> usize {
        let mut i = from;
        while i < self.src.len() && is_ident_char(self.src[i]) {
            i += 1;
        }
        i
    }

    /// The run of `[A-Za-z0-9_]` at the cursor (empty if none).
    fn word(&self) -> &'s [u8] {
        let src: &'s [u8] = self.src;
        &src[self.pos..self.word_end(self.pos)]
    }

    /// Would `ident` match at `i`?
    fn ident_at(&self, i: usize) -> bool {
        is_ident_start(self.at(i)) && !is_keyword(&self.src[i..self.word_end(i)])
    }

    /// Where the next token after `i` starts (`(WHITESPACE | COMMENT)*` skipped), without
    /// moving.
    fn token_after(&self, mut i: usize) -> usize {
        loop {
            match self.at(i) {
                b' ' | b'\t' | b'\r' | b'\n' => i += 1,
                b'/' if self.at(i + 1) == b'/' => {
                    while i < self.src.len() && self.src[i] != b'\n' {
                        i += 1;
                    }
                }
                _ => return i,
            }
        }
    }

    /// Is the word at the cursor `kw`, and is the token after it `{`? (`replan {`, `errors {`:
    /// the contextual keywords of `simulation` and `campaign` blocks.)
    fn kw_then_brace(&self, kw: &[u8]) -> bool {
        self.word() == kw && self.at(self.token_after(self.pos + kw.len())) == b'{'
    }

    /// Is the word at the cursor `kw`, followed by a name? (`truth point_mass`, `vary r0`.)
    fn kw_then_ident(&self, kw: &[u8]) -> bool {
        self.word() == kw && self.ident_at(self.token_after(self.pos + kw.len()))
    }

    fn bump(&mut self, n: usize) {
        self.pos += n;
        self.tok_end = self.pos;
    }

    /// A keyword rule `kw_x` (the word must end there).
    fn eat_kw(&mut self, kw: &[u8]) -> bool {
        if self.word() == kw {
            self.bump(kw.len());
            true
        } else {
            false
        }
    }

    fn expect_kw(&mut self, kw: &[u8]) -> R<Span> {
        let start = self.pos;
        if self.eat_kw(kw) {
            Ok(self.span(start, self.pos))
        } else {
            Err(Bail)
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == c {
            self.bump(1);
            true
        } else {
            false
        }
    }

    /// Skips, then reads the punctuation `c`.
    fn expect(&mut self, c: u8) -> R<()> {
        self.skip();
        if self.eat(c) {
            Ok(())
        } else {
            Err(Bail)
        }
    }

    fn ident(&mut self) -> R<Ident> {
        if !self.ident_at(self.pos) {
            return Err(Bail);
        }
        let start = self.pos;
        let end = self.word_end(start);
        self.bump(end - start);
        Ok(Ident {
            name: self.text[start..end].to_string(),
            span: self.span(start, end),
        })
    }

    /// Skips, then reads an `ident`.
    fn next_ident(&mut self) -> R<Ident> {
        self.skip();
        self.ident()
    }

    /// `ident` then `=`.
    fn name_eq(&mut self) -> R<Ident> {
        let name = self.next_ident()?;
        self.expect(b'=')?;
        self.skip();
        Ok(name)
    }

    /// `ident = expr`, skipping first.
    fn name_eq_expr(&mut self) -> R<(Ident, Expr)> {
        let name = self.name_eq()?;
        let value = self.expr()?.0;
        Ok((name, value))
    }

    /// After a skip: `;`?
    fn semicolon(&mut self) {
        self.skip();
        self.eat(b';');
    }

    // -----------------------------------------------------------------------------------------
    // Items

    fn item(&mut self) -> R<Item> {
        let start = self.pos;
        let word = self.word();
        // Items, statements, fields and constraints take their doc before their parts are read,
        // as `Builder` does.
        let doc = self.b.doc(start);
        let kind = match word {
            b"import" => {
                self.bump(word.len());
                self.skip();
                let (path, path_span) = self.string()?;
                ItemKind::Import { path, path_span }
            }
            b"units" => {
                self.bump(word.len());
                ItemKind::Units {
                    system: self.next_ident()?,
                }
            }
            b"const" => {
                self.bump(word.len());
                let (name, value) = self.name_eq_expr()?;
                ItemKind::Const { name, value }
            }
            b"body" | b"vehicle" => {
                let kind = if word == b"body" {
                    RecordKind::Body
                } else {
                    RecordKind::Vehicle
                };
                self.bump(word.len());
                let name = self.next_ident()?;
                self.expect(b'{')?;
                let fields = self.fields()?;
                ItemKind::Record { kind, name, fields }
            }
            b"model" => {
                self.bump(word.len());
                let name = self.next_ident()?;
                self.expect(b'{')?;
                let mut stmts = Vec::new();
                loop {
                    self.skip();
                    if !matches!(
                        self.word(),
                        b"param" | b"state" | b"control" | b"let" | b"der" | b"output"
                    ) {
                        break;
                    }
                    stmts.push(self.model_stmt()?);
                }
                self.expect(b'}')?;
                ItemKind::Model { name, stmts }
            }
            b"def" => {
                self.bump(word.len());
                let name = self.next_ident()?;
                self.expect(b'(')?;
                let mut params = Vec::new();
                self.skip();
                if self.ident_at(self.pos) {
                    loop {
                        params.push(self.def_param()?);
                        self.skip();
                        if !self.eat(b',') {
                            break;
                        }
                        self.skip();
                        if !self.ident_at(self.pos) {
                            break;
                        }
                    }
                }
                self.expect(b')')?;
                self.expect(b'=')?;
                self.skip();
                let body = self.expr()?.0;
                ItemKind::Def { name, params, body }
            }
            b"mission" => {
                self.bump(word.len());
                let name = self.next_ident()?;
                self.expect(b'{')?;
                let mut stmts = Vec::new();
                loop {
                    self.skip();
                    if !matches!(
                        self.word(),
                        b"model"
                            | b"frame"
                            | b"input"
                            | b"initial"
                            | b"final"
                            | b"then"
                            | b"minimize"
                            | b"maximize"
                            | b"subject"
                            | b"horizon"
                            | b"convexify"
                            | b"solver"
                            | b"guess"
                    ) {
                        break;
                    }
                    stmts.push(self.mission_stmt()?);
                }
                self.expect(b'}')?;
                ItemKind::Mission { name, stmts }
            }
            b"table" => self.table()?,
            b"simulation" => {
                self.bump(word.len());
                let name = self.next_ident()?;
                self.expect(b'{')?;
                let mut stmts = Vec::new();
                loop {
                    self.skip();
                    if !matches!(self.word(), b"mission" | b"control") && !self.ident_at(self.pos) {
                        break;
                    }
                    stmts.push(self.simulation_stmt()?);
                }
                self.expect(b'}')?;
                ItemKind::Simulation { name, stmts }
            }
            b"campaign" => {
                self.bump(word.len());
                let name = self.next_ident()?;
                self.expect(b'{')?;
                let mut stmts = Vec::new();
                loop {
                    self.skip();
                    if self.word() != b"simulation" && !self.ident_at(self.pos) {
                        break;
                    }
                    stmts.push(self.campaign_stmt()?);
                }
                self.expect(b'}')?;
                ItemKind::Campaign { name, stmts }
            }
            b"sweep" => {
                self.bump(word.len());
                let name = self.next_ident()?;
                self.expect(b'{')?;
                let mut stmts = Vec::new();
                loop {
                    self.skip();
                    if !matches!(self.word(), b"mission" | b"simulation")
                        && !self.ident_at(self.pos)
                    {
                        break;
                    }
                    stmts.push(self.sweep_stmt()?);
                }
                self.expect(b'}')?;
                ItemKind::Sweep { name, stmts }
            }
            _ => return Err(Bail),
        };
        let span = self.span(start, self.tok_end);
        self.semicolon();
        Ok(Item { doc, kind, span })
    }

    /// `string`: the unescaped text and the span with the quotes.
    fn string(&mut self) -> R<(String, Span)> {
        let start = self.pos;
        if !self.eat(b'"') {
            return Err(Bail);
        }
        let inner = self.pos;
        loop {
            match self.peek() {
                b'"' => break,
                // A newline or the end of the file: `bad_string` (E0102).
                b'\n' => return Err(Bail),
                _ if self.pos >= self.src.len() => return Err(Bail),
                b'\\' => {
                    if matches!(self.at(self.pos + 1), b'\n') || self.pos + 1 >= self.src.len() {
                        return Err(Bail);
                    }
                    self.pos += 2;
                }
                _ => self.pos += 1,
            }
        }
        let raw = self.text.get(inner..self.pos).ok_or(Bail)?;
        self.bump(1);
        Ok((unescape(raw), self.span(start, self.pos)))
    }

    fn def_param(&mut self) -> R<DefParam> {
        let start = self.pos;
        let name = self.ident()?;
        self.skip();
        let default = if self.eat(b'=') {
            self.skip();
            Some(self.expr()?.0)
        } else {
            None
        };
        Ok(DefParam {
            name,
            default,
            span: self.span(start, self.tok_end),
        })
    }

    /// `(field ~ ";"?)* ~ "}"` (after the `{`).
    fn fields(&mut self) -> R<Vec<Field>> {
        let mut fields = Vec::new();
        loop {
            self.skip();
            if !self.ident_at(self.pos) {
                break;
            }
            fields.push(self.field()?);
            self.semicolon();
        }
        self.expect(b'}')?;
        Ok(fields)
    }

    /// `field`, the cursor on its name.
    fn field(&mut self) -> R<Field> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let (name, value) = self.name_eq_expr()?;
        Ok(Field {
            doc,
            name,
            value,
            span: self.span(start, self.tok_end),
        })
    }

    /// `settings`, skipping first.
    fn settings(&mut self) -> R<Vec<Field>> {
        self.expect(b'{')?;
        self.fields()
    }

    // -----------------------------------------------------------------------------------------
    // Tables

    /// `table_item`, the cursor on `table`.
    fn table(&mut self) -> R<ItemKind> {
        self.bump(5);
        let name = self.next_ident()?;
        let (arg, options, ty) = self.table_head()?;
        let mut rows = Vec::new();
        loop {
            self.skip();
            if !matches!(self.peek(), b'-' | b'.' | b'0'..=b'9') {
                break;
            }
            rows.push(self.table_row()?);
            self.semicolon();
        }
        self.expect(b'}')?;
        // Fewer than two rows is E0111.
        self.b.check_table_rows(&name, &rows).map_err(|_| Bail)?;
        Ok(ItemKind::Table {
            name,
            arg,
            options,
            ty,
            rows,
        })
    }

    /// A table's header after its name, through the `{`.
    fn table_head(&mut self) -> R<(TableArg, Vec<TableOption>, TypeExpr)> {
        self.expect(b'(')?;
        self.skip();
        let arg = self.table_arg()?;
        let mut options = Vec::new();
        loop {
            self.skip();
            if !self.eat(b',') {
                break;
            }
            self.skip();
            // `(comma ~ table_option)* ~ comma?`: a comma before `)` ends the list.
            if !self.ident_at(self.pos) {
                break;
            }
            let start = self.pos;
            let (name, value) = self.name_eq_expr()?;
            options.push(TableOption {
                name,
                value,
                span: self.span(start, self.tok_end),
            });
        }
        self.expect(b')')?;
        self.skip();
        if !self.src[self.pos..].starts_with(b"->") {
            return Err(Bail);
        }
        self.bump(2);
        self.skip();
        let ty = self.type_expr()?;
        self.expect(b'{')?;
        Ok((arg, options, ty))
    }

    /// `ident ~ colon ~ (dimensionless | type_unit_expr)`
    fn table_arg(&mut self) -> R<TableArg> {
        let start = self.pos;
        let name = self.ident()?;
        self.expect(b':')?;
        self.skip();
        let unit = if self.peek() == b'1' && !is_ident_char(self.at(self.pos + 1)) {
            self.bump(1);
            None
        } else {
            Some(self.unit(true)?)
        };
        Ok(TableArg {
            name,
            unit,
            span: self.span(start, self.tok_end),
        })
    }

    /// `table_row`, the cursor on its first character.
    fn table_row(&mut self) -> R<TableRow> {
        let start = self.pos;
        let mut negs = Vec::new();
        if self.peek() == b'-' {
            negs.push(self.span(start, start + 1));
            self.bump(1);
            self.skip();
        }
        if !self.peek().is_ascii_digit() || self.bad_number_at(self.pos) {
            return Err(Bail);
        }
        let number = self.number_lit()?;
        let key = self.b.negate(negs, number).map_err(|_| Bail)?.0;
        self.skip();
        if !self.src[self.pos..].starts_with(b"=>") {
            return Err(Bail);
        }
        self.bump(2);
        self.skip();
        let value = self.expr()?.0;
        Ok(TableRow {
            key,
            value,
            span: self.span(start, self.tok_end),
        })
    }

    // -----------------------------------------------------------------------------------------
    // Simulations, campaigns and sweeps

    /// `setting` at the cursor: `name = value`.
    fn setting(&mut self) -> R<(Ident, Expr)> {
        self.name_eq_expr()
    }

    fn simulation_stmt(&mut self) -> R<SimulationStmt> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let word = self.word();
        let kind = if word == b"mission" {
            self.bump(word.len());
            SimulationStmtKind::Mission {
                name: self.next_ident()?,
            }
        } else if word == b"control" {
            self.bump(word.len());
            let law = self.next_ident()?;
            let fields = self.settings()?;
            SimulationStmtKind::Control { law, fields }
        } else if self.kw_then_ident(b"truth") {
            self.bump(word.len());
            let model = self.next_ident()?;
            self.skip();
            let args = if self.peek() == b'(' {
                self.call_args()?.0
            } else {
                Vec::new()
            };
            SimulationStmtKind::Truth { model, args }
        } else if self.kw_then_brace(b"replan") {
            self.bump(word.len());
            SimulationStmtKind::Replan {
                fields: self.settings()?,
            }
        } else if self.kw_then_brace(b"errors") {
            self.bump(word.len());
            SimulationStmtKind::Errors {
                draws: self.draws()?,
            }
        } else if self.kw_then_brace(b"record") {
            self.bump(word.len());
            self.expect(b'{')?;
            let mut entries: Vec<RecordEntry> = Vec::new();
            loop {
                self.skip();
                if !self.ident_at(self.pos) {
                    break;
                }
                let start = self.pos;
                let doc = self.b.doc(start);
                let name = self.ident()?;
                self.skip();
                let value = if self.eat(b'=') {
                    self.skip();
                    Some(self.expr()?.0)
                } else {
                    None
                };
                if let (Some(prev), None) = (entries.last(), &value) {
                    // `a = 3 furlongs` (E0103).
                    self.b
                        .check_juxtaposed_name(prev.span, &name)
                        .map_err(|_| Bail)?;
                }
                entries.push(RecordEntry {
                    doc,
                    name,
                    value,
                    span: self.span(start, self.tok_end),
                });
                self.semicolon();
            }
            self.expect(b'}')?;
            SimulationStmtKind::Record { entries }
        } else {
            let (name, value) = self.setting()?;
            SimulationStmtKind::Setting { name, value }
        };
        let span = self.span(start, self.tok_end);
        self.semicolon();
        Ok(SimulationStmt { doc, kind, span })
    }

    fn campaign_stmt(&mut self) -> R<CampaignStmt> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let word = self.word();
        let kind = if word == b"simulation" {
            self.bump(word.len());
            CampaignStmtKind::Simulation {
                name: self.next_ident()?,
            }
        } else if self.kw_then_brace(b"disperse") {
            self.bump(word.len());
            CampaignStmtKind::Disperse {
                draws: self.draws()?,
            }
        } else {
            let (name, value) = self.setting()?;
            CampaignStmtKind::Setting { name, value }
        };
        let span = self.span(start, self.tok_end);
        self.semicolon();
        Ok(CampaignStmt { doc, kind, span })
    }

    fn sweep_stmt(&mut self) -> R<SweepStmt> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let word = self.word();
        let kind = if word == b"mission" {
            self.bump(word.len());
            SweepStmtKind::Mission {
                name: self.next_ident()?,
            }
        } else if word == b"simulation" {
            self.bump(word.len());
            SweepStmtKind::Simulation {
                name: self.next_ident()?,
            }
        } else if self.kw_then_ident(b"vary") {
            self.bump(word.len());
            self.skip();
            let mut targets = vec![self.path()?];
            self.skip();
            while self.eat(b',') {
                self.skip();
                targets.push(self.path()?);
                self.skip();
            }
            self.expect_kw(b"by")?;
            self.skip();
            let values = self.expr()?.0;
            SweepStmtKind::Vary { targets, values }
        } else {
            let (name, value) = self.setting()?;
            SweepStmtKind::Setting { name, value }
        };
        let span = self.span(start, self.tok_end);
        self.semicolon();
        Ok(SweepStmt { doc, kind, span })
    }

    /// `draws`, skipping first: `{ (draw ~ ";"?)* }`.
    fn draws(&mut self) -> R<Vec<Draw>> {
        self.expect(b'{')?;
        let mut draws = Vec::new();
        loop {
            self.skip();
            if !self.ident_at(self.pos) {
                break;
            }
            draws.push(self.draw()?);
            self.semicolon();
        }
        self.expect(b'}')?;
        Ok(draws)
    }

    /// `path ~ tilde ~ distribution ~ per_clause?`
    fn draw(&mut self) -> R<Draw> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let target = self.path()?;
        self.expect(b'~')?;
        self.skip();
        let dstart = self.pos;
        let name = self.ident()?;
        if self.peek() != b'(' {
            return Err(Bail);
        }
        let args = self.call_args()?.0;
        let dist = Distribution {
            name,
            args,
            span: self.span(dstart, self.pos),
        };
        self.skip();
        let per = if self.kw_then_ident(b"per") {
            self.bump(3);
            Some(self.next_ident()?)
        } else {
            None
        };
        Ok(Draw {
            doc,
            target,
            dist,
            per,
            span: self.span(start, self.tok_end),
        })
    }

    /// `path`: names joined by tight dots.
    fn path(&mut self) -> R<DottedName> {
        let start = self.pos;
        let mut segments = vec![self.ident()?];
        while self.peek() == b'.' && self.ident_at(self.pos + 1) {
            self.bump(1);
            segments.push(self.ident()?);
        }
        Ok(DottedName {
            segments,
            span: self.span(start, self.pos),
        })
    }

    // -----------------------------------------------------------------------------------------
    // Models

    fn model_stmt(&mut self) -> R<ModelStmt> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let word = self.word();
        self.bump(word.len());
        let kind = match word {
            b"param" | b"state" | b"control" => {
                let name = self.next_ident()?;
                self.expect(b':')?;
                self.skip();
                let ty = self.type_expr()?;
                match word {
                    b"param" => {
                        self.skip();
                        let default = if self.eat(b'=') {
                            self.skip();
                            Some(self.expr()?.0)
                        } else {
                            None
                        };
                        ModelStmtKind::Param { name, ty, default }
                    }
                    b"state" => ModelStmtKind::State { name, ty },
                    _ => ModelStmtKind::Control { name, ty },
                }
            }
            b"let" => {
                let (name, value) = self.name_eq_expr()?;
                ModelStmtKind::Let { name, value }
            }
            b"der" => {
                let (state, value) = self.name_eq_expr()?;
                ModelStmtKind::Der { state, value }
            }
            b"output" => {
                let (name, value) = self.name_eq_expr()?;
                ModelStmtKind::Output { name, value }
            }
            _ => return Err(Bail),
        };
        let span = self.span(start, self.tok_end);
        self.semicolon();
        Ok(ModelStmt { doc, kind, span })
    }

    /// `type_name ~ type_unit?`.
    fn type_expr(&mut self) -> R<TypeExpr> {
        let start = self.pos;
        if !is_ident_start(self.peek()) {
            return Err(Bail);
        }
        let end = self.word_end(start);
        // An unknown type name is E0107.
        let kind = type_kind(&self.text[start..end]).ok_or(Bail)?;
        self.bump(end - start);
        self.skip();
        let unit = if self.eat(b'[') {
            self.skip();
            let u = self.unit(true)?;
            // `bad_type_unit_spaced` (E0105) or anything else but `]`.
            self.expect(b']')?;
            Some(u)
        } else {
            None
        };
        Ok(TypeExpr {
            kind,
            unit,
            span: self.span(start, self.tok_end),
        })
    }

    // -----------------------------------------------------------------------------------------
    // Missions

    fn mission_stmt(&mut self) -> R<MissionStmt> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let word = self.word();
        let kind = match word {
            b"model" => {
                self.bump(word.len());
                let name = self.next_ident()?;
                self.skip();
                let args = if self.peek() == b'(' {
                    self.call_args()?.0
                } else {
                    Vec::new()
                };
                MissionStmtKind::Model { name, args }
            }
            b"frame" => {
                self.bump(word.len());
                let key = self.name_eq()?;
                let value = self.ident()?;
                MissionStmtKind::Frame { key, value }
            }
            b"input" => {
                self.bump(word.len());
                let (name, value) = self.name_eq_expr()?;
                MissionStmtKind::Input { name, value }
            }
            b"initial" | b"final" => {
                let at = if word == b"initial" {
                    BoundaryAt::Initial
                } else {
                    BoundaryAt::Final
                };
                self.bump(word.len());
                self.expect(b'{')?;
                let mut conditions: Vec<Expr> = Vec::new();
                loop {
                    self.skip();
                    if !self.expr_starts() {
                        break;
                    }
                    let e = self.expr()?.0;
                    if let Some(prev) = conditions.last() {
                        // `r = [0, 0, 0] furlongs` (E0103).
                        self.b
                            .check_juxtaposed_unit(prev.span, &e)
                            .map_err(|_| Bail)?;
                    }
                    conditions.push(e);
                    self.semicolon();
                }
                self.expect(b'}')?;
                MissionStmtKind::Boundary { at, conditions }
            }
            b"then" | b"minimize" | b"maximize" => {
                let then_ = if word == b"then" {
                    let s = self.expect_kw(b"then")?;
                    self.skip();
                    Some(s)
                } else {
                    None
                };
                let sense_start = self.pos;
                let sense = match self.word() {
                    b"minimize" => Sense::Minimize,
                    b"maximize" => Sense::Maximize,
                    _ => return Err(Bail),
                };
                self.bump(8);
                let sense_span = self.span(sense_start, self.pos);
                self.skip();
                let value = self.expr()?.0;
                MissionStmtKind::Objective {
                    then_,
                    sense,
                    sense_span,
                    value,
                }
            }
            b"subject" => {
                self.bump(word.len());
                self.skip();
                self.expect_kw(b"to")?;
                self.expect(b'{')?;
                MissionStmtKind::SubjectTo {
                    constraints: self.constraints()?,
                }
            }
            b"horizon" => {
                self.bump(word.len());
                MissionStmtKind::Horizon {
                    fields: self.settings()?,
                }
            }
            b"convexify" => {
                self.bump(word.len());
                let method = self.next_ident()?;
                self.skip();
                let fields = if self.peek() == b'{' {
                    Some(self.settings()?)
                } else {
                    None
                };
                MissionStmtKind::Convexify { method, fields }
            }
            b"solver" => {
                self.bump(word.len());
                MissionStmtKind::Solver {
                    fields: self.settings()?,
                }
            }
            b"guess" => {
                self.bump(word.len());
                MissionStmtKind::Guess {
                    fields: self.settings()?,
                }
            }
            _ => return Err(Bail),
        };
        let span = self.span(start, self.tok_end);
        self.semicolon();
        Ok(MissionStmt { doc, kind, span })
    }

    /// `constraint* ~ "}"` (after the `{`).
    fn constraints(&mut self) -> R<Vec<ConstraintStmt>> {
        let mut out: Vec<ConstraintStmt> = Vec::new();
        loop {
            self.skip();
            if !self.constraint_starts() {
                break;
            }
            let c = self.constraint(out.last().map(|c| c.span))?;
            out.push(c);
            self.semicolon();
        }
        self.expect(b'}')?;
        Ok(out)
    }

    fn constraint_starts(&self) -> bool {
        self.word() == b"during" || self.expr_starts()
    }

    /// `constraint` (without its `;`), `prev` the span of the constraint before in its block.
    fn constraint(&mut self, prev: Option<Span>) -> R<ConstraintStmt> {
        let start = self.pos;
        let doc = self.b.doc(start);
        let kind = if self.word() == b"during" {
            self.bump(6);
            self.skip();
            let begin = self.sum()?.0;
            self.skip();
            if !self.src[self.pos..].starts_with(b"..") {
                return Err(Bail);
            }
            self.bump(2);
            self.skip();
            let stop = self.sum()?.0;
            self.expect(b'{')?;
            let body = self.constraints()?;
            ConstraintKind::During {
                start: begin,
                end: stop,
                body,
            }
        } else {
            let e = self.expr()?.0;
            if let Some(prev) = prev {
                // `norm(v) <= 60 furlongs` (E0103).
                self.b.check_juxtaposed_unit(prev, &e).map_err(|_| Bail)?;
            }
            ConstraintKind::Expr(e)
        };
        Ok(ConstraintStmt {
            doc,
            kind,
            span: self.span(start, self.tok_end),
        })
    }

    // -----------------------------------------------------------------------------------------
    // Expressions (see `Builder::expr` for the trees built; the same functions build them)

    /// Could an `expr` start at the cursor? False only where it cannot.
    fn expr_starts(&self) -> bool {
        match self.peek() {
            b'-' | b'.' | b'[' | b'(' => true,
            c if c.is_ascii_digit() => true,
            _ => self.ident_at(self.pos),
        }
    }

    fn node(&self, kind: ExprKind, span: Span, depth: u32) -> R<Built> {
        self.b.node(kind, span, depth).map_err(|_| Bail)
    }

    fn binary(&self, op: BinOp, op_span: Span, lhs: Built, rhs: Built) -> R<Built> {
        self.b.binary(op, op_span, lhs, rhs).map_err(|_| Bail)
    }

    /// `expr = and_expr ~ (kw_or ~ and_expr)*`
    fn expr(&mut self) -> R<Built> {
        let mut acc = self.and_expr()?;
        loop {
            self.skip();
            let at = self.pos;
            if !self.eat_kw(b"or") {
                return Ok(acc);
            }
            let op = self.span(at, self.pos);
            self.skip();
            let rhs = self.and_expr()?;
            acc = self.binary(BinOp::Or, op, acc, rhs)?;
        }
    }

    fn and_expr(&mut self) -> R<Built> {
        let mut acc = self.cmp_expr()?;
        loop {
            self.skip();
            let at = self.pos;
            if !self.eat_kw(b"and") {
                return Ok(acc);
            }
            let op = self.span(at, self.pos);
            self.skip();
            let rhs = self.cmp_expr()?;
            acc = self.binary(BinOp::And, op, acc, rhs)?;
        }
    }

    /// `sum ~ (cmp_op ~ sum | kw_in ~ sum ~ range_op ~ sum)?`
    fn cmp_expr(&mut self) -> R<Built> {
        let lhs = self.sum()?;
        self.skip();
        let at = self.pos;
        let (op, len) = match (self.peek(), self.at(at + 1)) {
            (b'<', b'=') => (BinOp::Le, 2),
            (b'>', b'=') => (BinOp::Ge, 2),
            (b'<', _) => (BinOp::Lt, 1),
            (b'>', _) => (BinOp::Gt, 1),
            (b'=', _) => (BinOp::Eq, 1),
            _ => {
                if !self.eat_kw(b"in") {
                    return Ok(lhs);
                }
                self.skip();
                let lo = self.sum()?;
                self.skip();
                if !self.src[self.pos..].starts_with(b"..") {
                    return Err(Bail);
                }
                self.bump(2);
                self.skip();
                let hi = self.sum()?;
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
        };
        self.bump(len);
        let op_span = self.span(at, self.pos);
        self.skip();
        let rhs = self.sum()?;
        self.binary(op, op_span, lhs, rhs)
    }

    fn sum(&mut self) -> R<Built> {
        let mut acc = self.product()?;
        loop {
            self.skip();
            let op = match self.peek() {
                b'+' => BinOp::Add,
                b'-' => BinOp::Sub,
                _ => return Ok(acc),
            };
            let op_span = self.span(self.pos, self.pos + 1);
            self.bump(1);
            self.skip();
            let rhs = self.product()?;
            acc = self.binary(op, op_span, acc, rhs)?;
        }
    }

    fn product(&mut self) -> R<Built> {
        let mut acc = self.unary()?;
        loop {
            // A `//` here is a comment, already skipped.
            self.skip();
            let op = match self.peek() {
                b'*' => BinOp::Mul,
                b'/' => BinOp::Div,
                _ => return Ok(acc),
            };
            let op_span = self.span(self.pos, self.pos + 1);
            self.bump(1);
            self.skip();
            let rhs = self.unary()?;
            acc = self.binary(op, op_span, acc, rhs)?;
        }
    }

    /// `neg_op*`: the spans of the `-` read.
    fn negs(&mut self) -> Vec<Span> {
        let mut negs = Vec::new();
        while self.peek() == b'-' {
            negs.push(self.span(self.pos, self.pos + 1));
            self.bump(1);
            self.skip();
        }
        negs
    }

    fn unary(&mut self) -> R<Built> {
        let negs = self.negs();
        let operand = self.power()?;
        self.b.negate(negs, operand).map_err(|_| Bail)
    }

    /// `postfix ~ (pow_op ~ neg_op* ~ postfix)*`, folded as in `Builder::power`.
    fn power(&mut self) -> R<Built> {
        let base = self.postfix()?;
        let mut rest: Vec<(Span, Vec<Span>, Built)> = Vec::new();
        loop {
            self.skip();
            if self.peek() != b'^' {
                break;
            }
            let op_span = self.span(self.pos, self.pos + 1);
            self.bump(1);
            self.skip();
            let negs = self.negs();
            let operand = self.postfix()?;
            rest.push((op_span, negs, operand));
        }
        let Some((mut op_span, mut negs, mut acc)) = rest.pop() else {
            return Ok(base);
        };
        while let Some((prev_op, prev_negs, lhs)) = rest.pop() {
            let rhs = self.b.negate(negs, acc).map_err(|_| Bail)?;
            acc = self.binary(BinOp::Pow, op_span, lhs, rhs)?;
            op_span = prev_op;
            negs = prev_negs;
        }
        let rhs = self.b.negate(negs, acc).map_err(|_| Bail)?;
        self.binary(BinOp::Pow, op_span, base, rhs)
    }

    /// `primary ~ (field_access | index)*`, with no space before `.` or `[`.
    fn postfix(&mut self) -> R<Built> {
        let mut acc = self.primary()?;
        loop {
            let at = self.pos;
            match self.peek() {
                b'.' if self.ident_at(at + 1) => {
                    self.bump(1);
                    let field = self.ident()?;
                    let span = acc.0.span.to(self.span(at, self.pos));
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
                b'[' => {
                    self.bump(1);
                    self.skip();
                    let index = self.expr()?;
                    self.expect(b']')?;
                    let span = acc.0.span.to(self.span(at, self.pos));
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
                _ => return Ok(acc),
            }
        }
    }

    /// Does `bad_number` match at `i` (`1e`, `2.5e+`, `3.`, `.5`: E0104)?
    fn bad_number_at(&self, i: usize) -> bool {
        let digits = |mut j: usize| {
            while self.at(j).is_ascii_digit() {
                j += 1;
            }
            j
        };
        if self.at(i) == b'.' {
            return self.at(i + 1).is_ascii_digit();
        }
        let int_end = digits(i);
        if int_end == i {
            return false;
        }
        // `DIGIT+ ~ ("." ~ DIGIT+)? ~ ("e" | "E") ~ ("+" | "-")? ~ !DIGIT`
        let mut j = int_end;
        if self.at(j) == b'.' && self.at(j + 1).is_ascii_digit() {
            j = digits(j + 1);
        }
        if matches!(self.at(j), b'e' | b'E') {
            let mut k = j + 1;
            if matches!(self.at(k), b'+' | b'-') {
                k += 1;
            }
            if !self.at(k).is_ascii_digit() {
                return true;
            }
        }
        // `DIGIT+ ~ "." ~ !(DIGIT | ".")`
        self.at(int_end) == b'.' && !matches!(self.at(int_end + 1), b'0'..=b'9' | b'.')
    }

    /// `bad_number_lit | number_lit | vector_lit | paren | call | ident`
    fn primary(&mut self) -> R<Built> {
        let start = self.pos;
        let c = self.peek();
        if c.is_ascii_digit() || c == b'.' {
            if self.bad_number_at(start) {
                return Err(Bail);
            }
            return self.number_lit();
        }
        match c {
            b'[' => {
                self.bump(1);
                let mut elems = Vec::new();
                let mut d = 0;
                self.skip();
                if self.expr_starts() {
                    loop {
                        let (e, ed) = self.expr()?;
                        d = d.max(ed);
                        elems.push(e);
                        self.skip();
                        if !self.eat(b',') {
                            break;
                        }
                        self.skip();
                        if !self.expr_starts() {
                            break;
                        }
                    }
                }
                self.expect(b']')?;
                let unit = self.unit_after_literal()?;
                let span = self.span(start, self.tok_end);
                self.node(ExprKind::Vector { elems, unit }, span, d + 1)
            }
            b'(' => {
                self.bump(1);
                self.skip();
                let (e, d) = self.expr()?;
                self.expect(b')')?;
                let span = self.span(start, self.pos);
                self.node(ExprKind::Paren(Box::new(e)), span, d + 1)
            }
            _ => {
                let name = self.ident()?;
                if self.peek() != b'(' {
                    let span = name.span;
                    return self.node(ExprKind::Name(name), span, 1);
                }
                let (args, d) = self.call_args()?;
                let span = self.span(start, self.pos);
                self.node(ExprKind::Call { func: name, args }, span, d + 1)
            }
        }
    }

    /// `number ~ (inline_space* ~ unit)?`, the cursor on a digit and not on a `bad_number`.
    fn number_lit(&mut self) -> R<Built> {
        let start = self.pos;
        let mut i = start;
        while self.at(i).is_ascii_digit() {
            i += 1;
        }
        if i == start {
            return Err(Bail);
        }
        if self.at(i) == b'.' && self.at(i + 1).is_ascii_digit() {
            i += 1;
            while self.at(i).is_ascii_digit() {
                i += 1;
            }
        }
        if matches!(self.at(i), b'e' | b'E') {
            let mut k = i + 1;
            if matches!(self.at(k), b'+' | b'-') {
                k += 1;
            }
            if self.at(k).is_ascii_digit() {
                i = k;
                while self.at(i).is_ascii_digit() {
                    i += 1;
                }
            }
        }
        let text = &self.text[start..i];
        let value = match text.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            // Too large (E0104).
            _ => return Err(Bail),
        };
        let text = text.to_string();
        self.bump(i - start);
        let unit = self.unit_after_literal()?;
        let span = self.span(start, self.tok_end);
        self.node(ExprKind::Number { value, text, unit }, span, 1)
    }

    /// `(inline_space* ~ unit)?` right after a literal.
    fn unit_after_literal(&mut self) -> R<Option<UnitExpr>> {
        let mut i = self.pos;
        while matches!(self.at(i), b' ' | b'\t') {
            i += 1;
        }
        if self.unit_atom_end(i, false).is_none() {
            return Ok(None);
        }
        self.pos = i;
        self.unit(false).map(Some)
    }

    /// Where `unit_atom` (or, in a type, `type_unit_atom`) matching at `i` ends.
    fn unit_atom_end(&self, i: usize, typed: bool) -> Option<usize> {
        let c = self.at(i);
        if c == b'%' {
            return Some(i + 1);
        }
        let end = self.word_end(i);
        let ok = if typed {
            is_ident_start(c)
        } else {
            is_unit_symbol(&self.src[i..end])
        };
        ok.then_some(end)
    }

    /// `unit` (or `type_unit_expr`), the cursor on its first atom. See `Builder::unit`.
    fn unit(&mut self, typed: bool) -> R<UnitExpr> {
        let start = self.pos;
        let mut factors = Vec::new();
        let mut sign = 1;
        loop {
            let fstart = self.pos;
            // After `*` or `/`, anything but a unit is `bad_unit_factor` (E0105).
            let atom_end = self.unit_atom_end(fstart, typed).ok_or(Bail)?;
            let symbol = self.text[fstart..atom_end].to_string();
            self.bump(atom_end - fstart);
            let mut exponent: i32 = 1;
            if self.eat(b'^') {
                exponent = self.unit_exp()?;
            }
            factors.push(UnitFactor {
                symbol,
                exponent: exponent.saturating_mul(sign),
                span: self.span(fstart, self.pos),
            });
            match self.peek() {
                b'*' => sign = 1,
                b'/' => sign = -1,
                _ => break,
            }
            self.bump(1);
        }
        Ok(UnitExpr {
            factors,
            span: self.span(start, self.pos),
        })
    }

    /// After `^`: `unit_exp`; `bad_unit_exp_frac` and `bad_unit_exp` are errors.
    fn unit_exp(&mut self) -> R<i32> {
        let start = self.pos;
        let mut i = start;
        if self.at(i) == b'-' {
            i += 1;
        }
        let digits = i;
        while self.at(i).is_ascii_digit() {
            i += 1;
        }
        if self.at(i) == b'.' && self.at(i + 1).is_ascii_digit() {
            return Err(Bail);
        }
        if i == digits {
            return Err(Bail);
        }
        let e = self.text[start..i].parse::<i32>().map_err(|_| Bail)?;
        self.bump(i - start);
        Ok(e)
    }

    /// `call_args`, the cursor on `(`: the arguments and their deepest value.
    fn call_args(&mut self) -> R<(Vec<Arg>, u32)> {
        self.bump(1);
        let mut args = Vec::new();
        let mut d = 0;
        self.skip();
        if self.expr_starts() {
            loop {
                let arg = self.arg()?;
                d = d.max(arg.1);
                args.push(arg.0);
                self.skip();
                if !self.eat(b',') {
                    break;
                }
                self.skip();
                if !self.expr_starts() {
                    break;
                }
            }
        }
        self.expect(b')')?;
        Ok((args, d))
    }

    /// `named_arg | arg_value`
    fn arg(&mut self) -> R<(Arg, u32)> {
        let start = self.pos;
        let mut name = None;
        if self.ident_at(start) {
            let mut i = self.word_end(start);
            while matches!(self.at(i), b' ' | b'\t' | b'\r' | b'\n')
                || (self.at(i) == b'/' && self.at(i + 1) == b'/')
            {
                if self.at(i) == b'/' {
                    while i < self.src.len() && self.src[i] != b'\n' {
                        i += 1;
                    }
                } else {
                    i += 1;
                }
            }
            if self.at(i) == b'=' {
                name = Some(self.ident()?);
                self.skip();
                self.bump(1);
                self.skip();
            }
        }
        let lo = self.expr()?;
        self.skip();
        let value = if self.src[self.pos..].starts_with(b"..") {
            self.bump(2);
            self.skip();
            let hi = self.expr()?;
            let span = lo.0.span.to(hi.0.span);
            let d = 1 + lo.1.max(hi.1);
            self.node(
                ExprKind::Range {
                    lo: Box::new(lo.0),
                    hi: Box::new(hi.0),
                },
                span,
                d,
            )?
        } else {
            lo
        };
        let d = value.1;
        Ok((
            Arg {
                name,
                value: value.0,
                span: self.span(start, self.tok_end),
            },
            d,
        ))
    }
}
