//! Properties of the formatter:
//! (a) on every `.descent` file of the workspace (`missions/`, `tests/`) and the fixtures,
//!     `format` is idempotent and `parse ∘ format = parse` (spans stripped);
//! (b) on random expression trees and mission files, printing and parsing back gives the tree.

use dsl::ast::*;
use dsl::{format, format_expr, parse, parse_expr, strip_expr_spans, strip_spans, FileId};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

const F: FileId = FileId(0);

fn descent_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "target") {
                continue;
            }
            descent_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "descent") {
            out.push(p);
        }
    }
}

fn stripped(src: &str) -> Result<File, Box<dsl::Diagnostic>> {
    parse(F, src).map_err(Box::new).map(|mut f| {
        strip_spans(&mut f);
        f
    })
}

#[test]
fn workspace_files_format_idempotently_and_keep_their_tree() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    descent_files(&root.join("tests/fixtures"), &mut files);
    if let Some(ws) = root.parent() {
        descent_files(&ws.join("missions"), &mut files);
        descent_files(&ws.join("tests"), &mut files);
    }
    files.sort();
    let mut checked = 0;
    for path in &files {
        let in_ui = path.components().any(|c| c.as_os_str() == "ui");
        let src = match std::fs::read_to_string(path) {
            Ok(src) => src,
            // tests/ui/imports/not_utf8.descent is not UTF-8 on purpose.
            Err(_) if in_ui => continue,
            Err(e) => panic!("{path:?}: {e}"),
        };
        let tree = match stripped(&src) {
            Ok(t) => t,
            // UI inputs are broken on purpose.
            Err(_) if in_ui => continue,
            Err(d) => panic!("{path:?}: {} {}", d.code, d.message),
        };
        let parsed = parse(F, &src).expect("parsed above");
        let once = format(&parsed, &src);
        let again_tree = stripped(&once).unwrap_or_else(|d| {
            panic!(
                "{path:?}: formatted text does not parse: {} {}\n{once}",
                d.code, d.message
            )
        });
        assert_eq!(
            again_tree, tree,
            "{path:?}: parse(format(x)) != parse(x)\n{once}"
        );
        let reparsed = parse(F, &once).expect("parsed above");
        let twice = format(&reparsed, &once);
        assert_eq!(twice, once, "{path:?}: format is not idempotent");
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} files checked");
}

// ---------------------------------------------------------------------------------------------
// (b) Random trees
//
// The generator builds any tree, then `fix` adds `Paren` where the grammar needs one, so the
// tree is one the parser can produce (the formatter adds no parentheses of its own).

fn id(name: &str) -> Ident {
    Ident {
        name: name.to_string(),
        span: Default::default(),
    }
}

fn ex(kind: ExprKind) -> Expr {
    Expr {
        kind,
        span: Default::default(),
    }
}

fn name_strategy() -> impl Strategy<Value = String> {
    "[a-zA-Z_][a-zA-Z0-9_]{0,6}"
        .prop_filter("not a keyword", |s| !dsl::KEYWORDS.contains(&s.as_str()))
}

fn unit_strategy() -> impl Strategy<Value = UnitExpr> {
    prop::collection::vec(
        (prop::sample::select(dsl::UNITS.to_vec()), -3i32..=3),
        1..=3,
    )
    .prop_map(|fs| UnitExpr {
        factors: fs
            .into_iter()
            .map(|(s, e)| UnitFactor {
                symbol: s.to_string(),
                exponent: e,
                span: Default::default(),
            })
            .collect(),
        span: Default::default(),
    })
}

fn number_strategy() -> impl Strategy<Value = Expr> {
    let text = prop_oneof![
        (0u32..100_000).prop_map(|n| n.to_string()),
        (0u32..1000, 0u32..1000).prop_map(|(a, b)| format!("{a}.{b}")),
        (1u32..10, 0u32..100, -12i32..12).prop_map(|(a, b, e)| format!("{a}.{b}e{e}")),
        (1u32..10, 0u32..20).prop_map(|(a, e)| format!("{a}E+{e}")),
    ];
    (text, prop::option::of(unit_strategy())).prop_map(|(text, unit)| {
        let value = text.parse::<f64>().unwrap_or(0.0);
        ex(ExprKind::Number { value, text, unit })
    })
}

fn leaf_strategy() -> impl Strategy<Value = Expr> {
    prop_oneof![
        number_strategy(),
        name_strategy().prop_map(|n| ex(ExprKind::Name(id(&n)))),
    ]
}

fn arg_strategy(inner: BoxedStrategy<Expr>) -> impl Strategy<Value = Arg> {
    (
        prop::option::of(name_strategy()),
        inner.clone(),
        prop::option::of(inner),
    )
        .prop_map(|(name, value, hi)| {
            let value = match hi {
                Some(hi) => ex(ExprKind::Range {
                    lo: Box::new(value),
                    hi: Box::new(hi),
                }),
                None => value,
            };
            Arg {
                name: name.map(|n| id(&n)),
                value,
                span: Default::default(),
            }
        })
}

fn expr_strategy() -> BoxedStrategy<Expr> {
    leaf_strategy()
        .prop_recursive(5, 48, 4, |inner| {
            let binop = prop::sample::select(vec![
                BinOp::Or,
                BinOp::And,
                BinOp::Eq,
                BinOp::Le,
                BinOp::Ge,
                BinOp::Lt,
                BinOp::Gt,
                BinOp::Add,
                BinOp::Sub,
                BinOp::Mul,
                BinOp::Div,
                BinOp::Pow,
            ]);
            prop_oneof![
                (binop, inner.clone(), inner.clone()).prop_map(|(op, l, r)| ex(ExprKind::Binary {
                    op,
                    op_span: Default::default(),
                    lhs: Box::new(l),
                    rhs: Box::new(r),
                })),
                inner.clone().prop_map(|x| ex(ExprKind::Neg(Box::new(x)))),
                inner.clone().prop_map(|x| ex(ExprKind::Paren(Box::new(x)))),
                (inner.clone(), inner.clone(), inner.clone()).prop_map(|(v, lo, hi)| ex(
                    ExprKind::In {
                        value: Box::new(v),
                        lo: Box::new(lo),
                        hi: Box::new(hi),
                    }
                )),
                (inner.clone(), name_strategy()).prop_map(|(b, f)| ex(ExprKind::Field {
                    base: Box::new(b),
                    field: id(&f),
                })),
                (inner.clone(), inner.clone()).prop_map(|(b, i)| ex(ExprKind::Index {
                    base: Box::new(b),
                    index: Box::new(i),
                })),
                (
                    name_strategy(),
                    prop::collection::vec(arg_strategy(inner.clone()), 0..3)
                )
                    .prop_map(|(f, args)| ex(ExprKind::Call { func: id(&f), args })),
                (
                    prop::collection::vec(inner.clone(), 0..4),
                    prop::option::of(unit_strategy())
                )
                    .prop_map(|(elems, unit)| ex(ExprKind::Vector { elems, unit })),
            ]
        })
        .prop_map(|e| fix(e, 0))
        .boxed()
}

/// Binding strength as the grammar sees it: 1 `or`, 2 `and`, 3 comparisons and `in`, 4 `+ -`,
/// 5 `* /`, 6 unary `-`, 7 `^`, 8 postfix and atoms.
fn level(e: &Expr) -> u8 {
    match &e.kind {
        ExprKind::Binary { op, .. } => match op {
            BinOp::Or => 1,
            BinOp::And => 2,
            BinOp::Eq | BinOp::Le | BinOp::Ge | BinOp::Lt | BinOp::Gt => 3,
            BinOp::Add | BinOp::Sub => 4,
            BinOp::Mul | BinOp::Div => 5,
            BinOp::Pow => 7,
        },
        ExprKind::In { .. } => 3,
        ExprKind::Range { .. } => 0,
        ExprKind::Neg(_) => 6,
        _ => 8,
    }
}

fn paren(e: Expr) -> Expr {
    ex(ExprKind::Paren(Box::new(e)))
}

/// Wraps `e` in parentheses if it binds looser than `min`; fixes its children first.
fn fix(e: Expr, min: u8) -> Expr {
    let e = fix_children(e);
    if level(&e) < min {
        paren(e)
    } else {
        e
    }
}

fn fix_children(e: Expr) -> Expr {
    let kind = match e.kind {
        ExprKind::Binary {
            op,
            op_span,
            lhs,
            rhs,
        } => {
            let l = level(&ex(ExprKind::Binary {
                op,
                op_span,
                lhs: lhs.clone(),
                rhs: rhs.clone(),
            }));
            // Left-associative chains; comparisons do not chain; `^` is right-associative
            // and its left side is a postfix expression, its right side may be negated.
            let (lmin, rmin) = match l {
                3 => (4, 4),
                7 => (8, 6),
                _ => (l, l + 1),
            };
            ExprKind::Binary {
                op,
                op_span,
                lhs: Box::new(fix(*lhs, lmin)),
                rhs: Box::new(fix(*rhs, rmin)),
            }
        }
        ExprKind::In { value, lo, hi } => ExprKind::In {
            value: Box::new(fix(*value, 4)),
            lo: Box::new(fix(*lo, 4)),
            hi: Box::new(fix(*hi, 4)),
        },
        ExprKind::Neg(x) => ExprKind::Neg(Box::new(fix(*x, 6))),
        ExprKind::Paren(x) => ExprKind::Paren(Box::new(fix(*x, 1))),
        ExprKind::Field { base, field } => ExprKind::Field {
            base: Box::new(postfix_base(*base)),
            field,
        },
        ExprKind::Index { base, index } => ExprKind::Index {
            base: Box::new(postfix_base(*base)),
            index: Box::new(fix(*index, 1)),
        },
        ExprKind::Call { func, args } => ExprKind::Call {
            func,
            args: args
                .into_iter()
                .map(|a| {
                    let positional = a.name.is_none();
                    Arg {
                        value: match a.value.kind {
                            ExprKind::Range { lo, hi } => ex(ExprKind::Range {
                                lo: Box::new(not_named(fix(*lo, 1), positional)),
                                hi: Box::new(fix(*hi, 1)),
                            }),
                            _ => not_named(fix(a.value, 1), positional),
                        },
                        ..a
                    }
                })
                .collect(),
        },
        ExprKind::Vector { elems, unit } => ExprKind::Vector {
            elems: elems.into_iter().map(|x| fix(x, 1)).collect(),
            unit,
        },
        ExprKind::Range { lo, hi } => {
            // Only call arguments hold ranges; elsewhere the generator's range is a paren'd sum.
            return paren(ex(ExprKind::Binary {
                op: BinOp::Add,
                op_span: Default::default(),
                lhs: Box::new(fix(*lo, 4)),
                rhs: Box::new(fix(*hi, 5)),
            }));
        }
        k => k,
    };
    Expr { kind, span: e.span }
}

/// A positional argument printed as `A = 0 …` would read as the named argument `A`.
fn not_named(e: Expr, positional: bool) -> Expr {
    let text = format_expr(&e);
    let name_len = text
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(text.len());
    if positional && name_len > 0 && text[name_len..].starts_with(" = ") {
        paren(e)
    } else {
        e
    }
}

/// `3.x` would read as a malformed number: a number under `.field` or `[i]` gets parentheses.
fn postfix_base(b: Expr) -> Expr {
    let b = fix(b, 8);
    match b.kind {
        ExprKind::Number { .. } => paren(b),
        _ => b,
    }
}

fn roundtrip_expr(e: &Expr) -> Result<(), TestCaseError> {
    let text = format_expr(e);
    let mut back = parse_expr(F, &text)
        .map_err(|d| TestCaseError::fail(format!("{text:?}: {} {}", d.code, d.message)))?;
    strip_expr_spans(&mut back);
    prop_assert_eq!(&back, e, "{}", text);
    Ok(())
}

fn doc_strategy() -> impl Strategy<Value = Option<String>> {
    prop::option::of(
        prop::collection::vec("[ a-zA-Z0-9.,()`]{0,12}", 1..3).prop_map(|ls| {
            ls.iter()
                .map(|l| l.trim_end().to_string())
                .collect::<Vec<_>>()
                .join("\n")
        }),
    )
}

fn field_strategy() -> impl Strategy<Value = Field> {
    (doc_strategy(), name_strategy(), expr_strategy()).prop_map(|(doc, n, value)| Field {
        doc,
        name: id(&n),
        value,
        span: Default::default(),
    })
}

fn type_strategy() -> impl Strategy<Value = TypeExpr> {
    (
        prop_oneof![
            Just(TypeKind::Scalar),
            Just(TypeKind::Quat),
            Just(TypeKind::Mat3),
            (1usize..20).prop_map(TypeKind::Vec),
        ],
        prop::option::of(unit_strategy()),
    )
        .prop_map(|(kind, unit)| TypeExpr {
            kind,
            unit,
            span: Default::default(),
        })
}

fn constraint_strategy() -> impl Strategy<Value = ConstraintStmt> {
    let leaf = (doc_strategy(), expr_strategy()).prop_map(|(doc, e)| ConstraintStmt {
        doc,
        kind: ConstraintKind::Expr(e),
        span: Default::default(),
    });
    leaf.prop_recursive(2, 8, 3, |inner| {
        (
            doc_strategy(),
            expr_strategy(),
            expr_strategy(),
            prop::collection::vec(inner, 0..3),
        )
            .prop_map(|(doc, a, b, body)| ConstraintStmt {
                doc,
                kind: ConstraintKind::During {
                    start: fix(a, 4),
                    end: fix(b, 4),
                    body,
                },
                span: Default::default(),
            })
    })
}

/// Arguments as the parser reads them in a call (see `fix`).
fn fixed_args(args: Vec<Arg>) -> Vec<Arg> {
    args.into_iter()
        .map(|a| Arg {
            value: match fix(
                ex(ExprKind::Call {
                    func: id("f"),
                    args: vec![a.clone()],
                }),
                0,
            )
            .kind
            {
                ExprKind::Call { mut args, .. } => args.remove(0).value,
                _ => a.value.clone(),
            },
            ..a
        })
        .collect()
}

fn args_strategy() -> impl Strategy<Value = Vec<Arg>> {
    prop::collection::vec(arg_strategy(expr_strategy()), 0..3).prop_map(fixed_args)
}

fn mission_stmt_strategy() -> impl Strategy<Value = MissionStmtKind> {
    let fields = || prop::collection::vec(field_strategy(), 0..3);
    prop_oneof![
        (name_strategy(), args_strategy())
            .prop_map(|(n, args)| MissionStmtKind::Model { name: id(&n), args }),
        (name_strategy(), name_strategy()).prop_map(|(k, v)| MissionStmtKind::Frame {
            key: id(&k),
            value: id(&v)
        }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| MissionStmtKind::Input {
            name: id(&n),
            value
        }),
        (any::<bool>(), prop::collection::vec(expr_strategy(), 0..4)).prop_map(
            |(initial, conditions)| MissionStmtKind::Boundary {
                at: if initial {
                    BoundaryAt::Initial
                } else {
                    BoundaryAt::Final
                },
                conditions
            }
        ),
        (any::<bool>(), any::<bool>(), expr_strategy()).prop_map(|(then, min, value)| {
            MissionStmtKind::Objective {
                then_: then.then(Default::default),
                sense: if min {
                    Sense::Minimize
                } else {
                    Sense::Maximize
                },
                sense_span: Default::default(),
                value,
            }
        }),
        prop::collection::vec(constraint_strategy(), 0..4)
            .prop_map(|constraints| MissionStmtKind::SubjectTo { constraints }),
        fields().prop_map(|fields| MissionStmtKind::Horizon { fields }),
        (name_strategy(), prop::option::of(fields())).prop_map(|(m, fields)| {
            MissionStmtKind::Convexify {
                method: id(&m),
                fields,
            }
        }),
        fields().prop_map(|fields| MissionStmtKind::Solver { fields }),
        fields().prop_map(|fields| MissionStmtKind::Guess { fields }),
    ]
}

fn model_stmt_strategy() -> impl Strategy<Value = ModelStmtKind> {
    prop_oneof![
        (
            name_strategy(),
            type_strategy(),
            prop::option::of(expr_strategy())
        )
            .prop_map(|(n, ty, default)| ModelStmtKind::Param {
                name: id(&n),
                ty,
                default
            }),
        (name_strategy(), type_strategy())
            .prop_map(|(n, ty)| ModelStmtKind::State { name: id(&n), ty }),
        (name_strategy(), type_strategy())
            .prop_map(|(n, ty)| ModelStmtKind::Control { name: id(&n), ty }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| ModelStmtKind::Let {
            name: id(&n),
            value
        }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| ModelStmtKind::Der {
            state: id(&n),
            value
        }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| ModelStmtKind::Output {
            name: id(&n),
            value
        }),
    ]
}

// Version-2 items

fn path_strategy() -> impl Strategy<Value = DottedName> {
    prop::collection::vec(name_strategy(), 1..3).prop_map(|ns| DottedName {
        segments: ns.iter().map(|n| id(n)).collect(),
        span: Default::default(),
    })
}

fn draw_strategy() -> impl Strategy<Value = Draw> {
    (
        doc_strategy(),
        path_strategy(),
        name_strategy(),
        args_strategy(),
        prop::option::of(name_strategy()),
    )
        .prop_map(|(doc, target, dist, args, per)| Draw {
            doc,
            target,
            dist: Distribution {
                name: id(&dist),
                args,
                span: Default::default(),
            },
            per: per.map(|p| id(&p)),
            span: Default::default(),
        })
}

fn draws_strategy() -> impl Strategy<Value = Vec<Draw>> {
    prop::collection::vec(draw_strategy(), 0..3)
}

fn table_strategy() -> impl Strategy<Value = ItemKind> {
    let key = (number_strategy(), any::<bool>()).prop_map(|(n, neg)| {
        if neg {
            ex(ExprKind::Neg(Box::new(n)))
        } else {
            n
        }
    });
    let row = (key, expr_strategy()).prop_map(|(key, value)| TableRow {
        key,
        value,
        span: Default::default(),
    });
    let option = (name_strategy(), expr_strategy()).prop_map(|(n, value)| TableOption {
        name: id(&n),
        value,
        span: Default::default(),
    });
    (
        name_strategy(),
        name_strategy(),
        prop::option::of(unit_strategy()),
        prop::collection::vec(option, 0..3),
        type_strategy(),
        prop::collection::vec(row, 2..5),
    )
        .prop_map(|(n, a, unit, options, ty, rows)| ItemKind::Table {
            name: id(&n),
            arg: TableArg {
                name: id(&a),
                unit,
                span: Default::default(),
            },
            options,
            ty,
            rows,
        })
}

fn simulation_stmt_strategy() -> impl Strategy<Value = SimulationStmtKind> {
    let fields = || prop::collection::vec(field_strategy(), 0..3);
    let entry = (
        doc_strategy(),
        name_strategy(),
        prop::option::of(expr_strategy()),
    )
        .prop_map(|(doc, n, value)| RecordEntry {
            doc,
            name: id(&n),
            value,
            span: Default::default(),
        });
    prop_oneof![
        name_strategy().prop_map(|n| SimulationStmtKind::Mission { name: id(&n) }),
        (name_strategy(), args_strategy()).prop_map(|(n, args)| SimulationStmtKind::Truth {
            model: id(&n),
            args
        }),
        (name_strategy(), fields()).prop_map(|(n, fields)| SimulationStmtKind::Control {
            law: id(&n),
            fields
        }),
        fields().prop_map(|fields| SimulationStmtKind::Replan { fields }),
        draws_strategy().prop_map(|draws| SimulationStmtKind::Errors { draws }),
        prop::collection::vec(entry, 0..4)
            .prop_map(|entries| SimulationStmtKind::Record { entries }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| SimulationStmtKind::Setting {
            name: id(&n),
            value
        }),
    ]
}

fn campaign_stmt_strategy() -> impl Strategy<Value = CampaignStmtKind> {
    prop_oneof![
        name_strategy().prop_map(|n| CampaignStmtKind::Simulation { name: id(&n) }),
        draws_strategy().prop_map(|draws| CampaignStmtKind::Disperse { draws }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| CampaignStmtKind::Setting {
            name: id(&n),
            value
        }),
    ]
}

fn sweep_stmt_strategy() -> impl Strategy<Value = SweepStmtKind> {
    prop_oneof![
        name_strategy().prop_map(|n| SweepStmtKind::Mission { name: id(&n) }),
        name_strategy().prop_map(|n| SweepStmtKind::Simulation { name: id(&n) }),
        (
            prop::collection::vec(path_strategy(), 1..4),
            expr_strategy()
        )
            .prop_map(|(targets, values)| SweepStmtKind::Vary { targets, values }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| SweepStmtKind::Setting {
            name: id(&n),
            value
        }),
    ]
}

fn v2_item_strategy() -> impl Strategy<Value = ItemKind> {
    prop_oneof![
        table_strategy(),
        (
            name_strategy(),
            prop::collection::vec((doc_strategy(), simulation_stmt_strategy()), 0..6)
        )
            .prop_map(|(n, stmts)| ItemKind::Simulation {
                name: id(&n),
                stmts: stmts
                    .into_iter()
                    .map(|(doc, kind)| SimulationStmt {
                        doc,
                        kind,
                        span: Default::default()
                    })
                    .collect()
            }),
        (
            name_strategy(),
            prop::collection::vec((doc_strategy(), campaign_stmt_strategy()), 0..4)
        )
            .prop_map(|(n, stmts)| ItemKind::Campaign {
                name: id(&n),
                stmts: stmts
                    .into_iter()
                    .map(|(doc, kind)| CampaignStmt {
                        doc,
                        kind,
                        span: Default::default()
                    })
                    .collect()
            }),
        (
            name_strategy(),
            prop::collection::vec((doc_strategy(), sweep_stmt_strategy()), 0..4)
        )
            .prop_map(|(n, stmts)| ItemKind::Sweep {
                name: id(&n),
                stmts: stmts
                    .into_iter()
                    .map(|(doc, kind)| SweepStmt {
                        doc,
                        kind,
                        span: Default::default()
                    })
                    .collect()
            }),
    ]
}

fn item_strategy() -> impl Strategy<Value = ItemKind> {
    prop_oneof![
        v2_item_strategy(),
        "[a-z/._ \"\\\\é]{0,12}".prop_map(|path| ItemKind::Import {
            path,
            path_span: Default::default()
        }),
        name_strategy().prop_map(|n| ItemKind::Units { system: id(&n) }),
        (name_strategy(), expr_strategy()).prop_map(|(n, value)| ItemKind::Const {
            name: id(&n),
            value
        }),
        (
            any::<bool>(),
            name_strategy(),
            prop::collection::vec(field_strategy(), 0..4)
        )
            .prop_map(|(body, n, fields)| ItemKind::Record {
                kind: if body {
                    RecordKind::Body
                } else {
                    RecordKind::Vehicle
                },
                name: id(&n),
                fields
            }),
        (
            name_strategy(),
            prop::collection::vec((doc_strategy(), model_stmt_strategy()), 0..5)
        )
            .prop_map(|(n, stmts)| ItemKind::Model {
                name: id(&n),
                stmts: stmts
                    .into_iter()
                    .map(|(doc, kind)| ModelStmt {
                        doc,
                        kind,
                        span: Default::default()
                    })
                    .collect()
            }),
        (
            name_strategy(),
            prop::collection::vec((name_strategy(), prop::option::of(expr_strategy())), 0..3),
            expr_strategy()
        )
            .prop_map(|(n, ps, body)| ItemKind::Def {
                name: id(&n),
                params: ps
                    .into_iter()
                    .map(|(p, default)| DefParam {
                        name: id(&p),
                        default,
                        span: Default::default()
                    })
                    .collect(),
                body
            }),
        (
            name_strategy(),
            prop::collection::vec((doc_strategy(), mission_stmt_strategy()), 0..6)
        )
            .prop_map(|(n, stmts)| ItemKind::Mission {
                name: id(&n),
                stmts: stmts
                    .into_iter()
                    .map(|(doc, kind)| MissionStmt {
                        doc,
                        kind,
                        span: Default::default()
                    })
                    .collect()
            }),
    ]
}

fn file_strategy() -> impl Strategy<Value = File> {
    prop::collection::vec((doc_strategy(), item_strategy()), 0..5).prop_map(|items| File {
        items: items
            .into_iter()
            .map(|(doc, kind)| Item {
                doc,
                kind,
                span: Default::default(),
            })
            .collect(),
        comments: Vec::new(),
        span: Default::default(),
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_expressions_print_and_parse_back(e in expr_strategy()) {
        roundtrip_expr(&e)?;
    }

    #[test]
    fn random_files_print_and_parse_back(f in file_strategy()) {
        let text = format(&f, "");
        let mut back = parse(F, &text)
            .map_err(|d| TestCaseError::fail(format!("{} {} at {:?}\n{text}", d.code, d.message, d.primary.span)))?;
        strip_spans(&mut back);
        // `File::span` covers the text; the generated one is empty.
        prop_assert_eq!(&back, &f, "{}", text);
        let again = format(&parse(F, &text).map_err(|d| TestCaseError::fail(d.message))?, &text);
        prop_assert_eq!(again, text);
    }
}
