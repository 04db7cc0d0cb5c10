//! `table` items (LANGUAGE.md §7, docs/language.md §13.1): rows checked against the header,
//! calls `Name(expr)` lowered to [`Node::Table`].
//!
//! Rules:
//! - The header declares the units of both columns: `table TitanWind(h: m) -> vec3[m/s]`. A
//!   key or a value written without a unit is in the header's unit (`0 m => [0.3, 1.0, 0]` is
//!   0.3 m/s east); one written with a unit must have the header's dimension (E0308, with the
//!   header as the secondary span) and is converted to SI like any literal.
//! - A value has the declared shape (E0308). Keys increase strictly, compared in SI (`1 km`
//!   after `200 m` is in order): E0112 otherwise. That is a syntax-family code although the
//!   checker reports it, as the issue asks and as the row count (E0111, the parser's) is: the
//!   key column is literals, its order a property of the text fixed by reordering lines, and
//!   only the unit conversion that the parser does not know keeps it out of the parser.
//! - Options: `hold = zero` (piecewise constant) or `hold = linear` (the default); an unknown
//!   option is E0211, a repeated one E0212, another value E0311.
//! - A call takes one positional scalar of the argument's dimension (E0207, E0306, and E0301 /
//!   E0302 with the table's argument as the secondary span). A call of a constant folds to a
//!   constant; otherwise it is a [`Node::Table`] of its argument.
//!
//! A table is checked once, on first call or in file order, in a scratch arena like a `const`.

use std::sync::Arc;

use dsl::ast::{self, ExprKind, ItemKind};
use dsl::{Diagnostic, Span};
use runtime::table::Hold;

use super::units;
use crate::ir::{Dim, Node, Shape, Table};

use super::expr::{Lowered, Val};
use super::{shape_name, Checker, Cx, Eval, ItemId};

impl Checker<'_> {
    /// Checks (or recalls) a `table` item: `None` if it failed (already reported).
    pub fn table_item(&mut self, item: ItemId) -> Option<Arc<Table>> {
        match self.tables.get(&item) {
            Some(Eval::Done(t)) => return t.clone(),
            Some(Eval::InProgress) => {
                self.defined_in_terms_of_itself(item, "a row needs the table's own value");
                self.tables.insert(item, Eval::Done(None));
                return None;
            }
            None => {}
        }
        self.tables.insert(item, Eval::InProgress);
        let (file, index) = self.item_ast(item);
        let f = self.items[item].file;
        let ItemKind::Table {
            name,
            arg,
            options,
            ty,
            rows,
        } = &file.items[index].kind
        else {
            // A broken item (its syntax error is reported): failed, so its calls are silent.
            self.tables.insert(item, Eval::Done(None));
            return None;
        };
        let saved = self.enter_constant(f);
        let result = self.check_table(f, &name.name, arg, options, ty, rows);
        self.leave_constant(saved);
        let result = result.map(Arc::new);
        if !matches!(self.tables.get(&item), Some(Eval::Done(None))) {
            self.tables.insert(item, Eval::Done(result.clone()));
        }
        result
    }

    fn check_table(
        &mut self,
        file: usize,
        name: &str,
        arg: &ast::TableArg,
        options: &[ast::TableOption],
        ty: &ast::TypeExpr,
        rows: &[ast::TableRow],
    ) -> Option<Table> {
        let arg_unit = self.unit_of(arg.unit.as_ref())?;
        let hold = self.table_hold(options)?;
        let (shape, dim, _) = self.decl_type(ty)?;
        let (value_factor, _) = self.unit_of(ty.unit.as_ref())?;
        let cx = Cx::constant(file);
        let mut keys: Vec<(f64, Span)> = Vec::with_capacity(rows.len());
        let mut values = Vec::with_capacity(rows.len() * shape.len());
        let mut failed = false;
        for row in rows {
            let key = self.const_value(&cx, &row.key).and_then(|(t, v)| {
                let what = format!("a key of `{name}`");
                let k = Shape::Scalar;
                let v = self.in_header_unit(v, t.data, arg_unit, k, &row.key, &what, arg.span)?;
                v.first().copied()
            });
            let value = self.const_value(&cx, &row.value).and_then(|(t, v)| {
                let what = format!("a value of `{name}`");
                let unit = (value_factor, dim);
                self.in_header_unit(v, t.data, unit, shape, &row.value, &what, ty.span)
            });
            match (key, value) {
                (Some(k), Some(v)) => {
                    keys.push((k, row.key.span));
                    values.extend(v);
                }
                _ => failed = true,
            }
        }
        if failed {
            return None;
        }
        if let Some(i) = (1..keys.len()).find(|&i| keys[i].0 <= keys[i - 1].0) {
            let (what, label) = if keys[i].0 == keys[i - 1].0 {
                ("repeats", "the same key as the row before")
            } else {
                ("goes back", "below the key of the row before")
            };
            let d = Diagnostic::error(
                "E0112",
                format!("the keys of `{name}` must increase: this row {what}"),
                keys[i].1,
            )
            .with_label(label)
            .with_secondary(keys[i - 1].1, "the row before")
            .with_note("keys are compared in SI units; a table is a function, one value per key")
            .with_help("sort the rows by key, and keep one row per key");
            self.err(d);
            return None;
        }
        let data = runtime::table::Table::new(
            keys.iter().map(|k| k.0).collect(),
            values,
            shape.len(),
            hold,
        );
        match data {
            Ok(data) => Some(Table {
                name: name.to_string(),
                data,
                shape,
                dim,
                arg_dim: arg_unit.1,
            }),
            Err(e) => {
                // Unreachable after the checks above; reported rather than trusted.
                let d =
                    Diagnostic::error("E0112", format!("`{name}` is not a table: {e}"), arg.span)
                        .with_label("in this table");
                self.err(d);
                None
            }
        }
    }

    /// The SI factor and dimension of an optional unit (none: dimensionless).
    fn unit_of(&mut self, unit: Option<&ast::UnitExpr>) -> Option<(f64, Dim)> {
        match unit.map(units::eval_unit) {
            None => Some((1.0, Dim::NONE)),
            Some(Ok(x)) => Some(x),
            Some(Err(d)) => {
                self.err(d);
                None
            }
        }
    }

    /// `data` (the SI value of `v`) in the header's unit `(factor, dim)`: scaled by the factor
    /// when written without a unit, else checked to have the dimension (E0308).
    #[allow(clippy::too_many_arguments)]
    fn in_header_unit(
        &mut self,
        v: Val,
        data: Vec<f64>,
        (factor, dim): (f64, Dim),
        shape: Shape,
        e: &ast::Expr,
        what: &str,
        decl: Span,
    ) -> Option<Vec<f64>> {
        if v.shape != shape {
            let d = Diagnostic::error(
                "E0308",
                format!(
                    "{what} must be {}, found {}",
                    shape_name(shape),
                    shape_name(v.shape)
                ),
                e.span,
            )
            .with_label(format!("this is {}", shape_name(v.shape)))
            .with_secondary(decl, "declared here");
            self.err(d);
            return None;
        }
        if v.bare {
            let scaled: Vec<f64> = data.iter().map(|x| x * factor).collect();
            if scaled.iter().all(|x| x.is_finite()) {
                return Some(scaled);
            }
            let d = Diagnostic::error("E0104", "number too large in SI units", e.span)
                .with_label("in the header's unit, this does not fit a 64-bit float");
            self.err(d);
            return None;
        }
        if self.dims_on && v.dim != dim {
            let d = Diagnostic::error(
                "E0308",
                format!("{what} must be `{dim}`, found `{}`", v.dim),
                e.span,
            )
            .with_label(format!("this is `{}`", v.dim))
            .with_secondary(decl, format!("declared `{dim}` here"))
            .with_help("write it in the header's unit, or without a unit to mean the header's");
            self.err(d);
            return None;
        }
        Some(data)
    }

    /// `hold = zero | linear` (default linear).
    fn table_hold(&mut self, options: &[ast::TableOption]) -> Option<Hold> {
        let mut hold = Hold::Linear;
        let mut ok = true;
        for (i, o) in options.iter().enumerate() {
            if let Some(first) = options[..i].iter().find(|p| p.name.name == o.name.name) {
                let d = Diagnostic::error(
                    "E0212",
                    format!("option `{}` is given twice", o.name.name),
                    o.span,
                )
                .with_label("given again here")
                .with_secondary(first.span, "first given here");
                self.err(d);
                ok = false;
                continue;
            }
            if o.name.name != "hold" {
                let d = Diagnostic::error(
                    "E0211",
                    format!("unknown table option `{}`", o.name.name),
                    o.name.span,
                )
                .with_label("not a table option")
                .with_note("a table has one option: `hold = zero` (piecewise constant) or `hold = linear` (the default)");
                self.err(d);
                ok = false;
                continue;
            }
            match &o.value.kind {
                ExprKind::Name(id) if id.name == "zero" => hold = Hold::Zero,
                ExprKind::Name(id) if id.name == "linear" => hold = Hold::Linear,
                _ => {
                    let d = Diagnostic::error(
                        "E0311",
                        "`hold` is `zero` or `linear`",
                        o.value.span,
                    )
                    .with_label("not `zero` or `linear`")
                    .with_note("`hold = zero`: each row's value holds up to the next key; `hold = linear`: linear between rows");
                    self.err(d);
                    ok = false;
                }
            }
        }
        ok.then_some(hold)
    }

    /// `Name(arg)` for the table `item`.
    pub fn call_table(
        &mut self,
        cx: &Cx,
        item: ItemId,
        func: &ast::Ident,
        args: &[ast::Arg],
        span: Span,
    ) -> Lowered {
        let name = func.name.as_str();
        if let Some(a) = args.iter().find(|a| a.name.is_some()) {
            let d = Diagnostic::error(
                "E0207",
                format!("the table `{name}` takes no named arguments"),
                a.span,
            )
            .with_label("named argument");
            self.err(d);
            return Lowered::Poison;
        }
        if args.len() != 1 {
            let d = Diagnostic::error(
                "E0207",
                format!("the table `{name}` takes 1 argument, found {}", args.len()),
                span,
            )
            .with_label("wrong number of arguments")
            .with_secondary(self.items[item].span, "the table");
            self.err(d);
            return Lowered::Poison;
        }
        let arg = &args[0].value;
        let v = self.value(cx, arg);
        let Some(table) = self.table_item(item) else {
            return Lowered::Poison;
        };
        let Some(v) = v else {
            return Lowered::Poison;
        };
        let decl = self.table_arg_span(item);
        if v.shape != Shape::Scalar {
            let d = Diagnostic::error(
                "E0306",
                format!(
                    "the table `{name}` takes a scalar, found {}",
                    shape_name(v.shape)
                ),
                arg.span,
            )
            .with_label(format!("this is {}", shape_name(v.shape)))
            .with_secondary(decl, "the table's argument");
            self.err(d);
            return Lowered::Poison;
        }
        let want = table.arg_dim;
        if self.dims_on && v.dim != want && !self.is_bare_zero(&v) {
            let d = if v.bare {
                Diagnostic::error(
                    "E0302",
                    format!("bare number where `{want}` is needed (the argument of `{name}`)"),
                    arg.span,
                )
                .with_label("this number has no unit")
                .with_secondary(decl, format!("`{name}` is a function of `{want}`"))
            } else {
                Diagnostic::error(
                    "E0301",
                    format!(
                        "mismatched dimensions: `{name}` is a function of `{want}`, called with `{}`",
                        v.dim
                    ),
                    arg.span,
                )
                .with_label(format!("this is `{}`", v.dim))
                .with_secondary(decl, format!("`{name}` is a function of `{want}`"))
            };
            self.err(d);
            return Lowered::Poison;
        }
        let (shape, dim) = (table.shape, table.dim);
        let id = self.mk(Node::Table(table, v.id), shape, dim);
        Lowered::Val(Val {
            id,
            shape,
            dim,
            bare: false,
            quat: false,
        })
    }

    /// The span of the table's argument declaration (`h: m`), for secondary labels.
    fn table_arg_span(&self, item: ItemId) -> Span {
        let (file, index) = self.item_ast(item);
        match &file.items[index].kind {
            ItemKind::Table { arg, .. } => arg.span,
            _ => self.items[item].span,
        }
    }
}
