//! Unit tests of the parser: every construct of LANGUAGE.md v1, spans, doc comments, comments.

use super::*;

const F: FileId = FileId(0);

/// A compact, span-free rendering of an expression: `(+ a (* b c))`.
fn sx(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Number { text, unit, .. } => match unit {
            Some(u) => format!("{text}<{u}>"),
            None => text.clone(),
        },
        ExprKind::Vector { elems, unit } => {
            let inner: Vec<String> = elems.iter().map(sx).collect();
            match unit {
                Some(u) => format!("[{}]<{u}>", inner.join(" ")),
                None => format!("[{}]", inner.join(" ")),
            }
        }
        ExprKind::Name(id) => id.name.clone(),
        ExprKind::Field { base, field } => format!("(. {} {})", sx(base), field.name),
        ExprKind::Index { base, index } => format!("(idx {} {})", sx(base), sx(index)),
        ExprKind::Call { func, args } => {
            let a: Vec<String> = args
                .iter()
                .map(|a| match &a.name {
                    Some(n) => format!("{}={}", n.name, sx(&a.value)),
                    None => sx(&a.value),
                })
                .collect();
            if a.is_empty() {
                format!("(call {})", func.name)
            } else {
                format!("(call {} {})", func.name, a.join(" "))
            }
        }
        ExprKind::Neg(x) => format!("(neg {})", sx(x)),
        ExprKind::Binary { op, lhs, rhs, .. } => {
            format!("({} {} {})", op.as_str(), sx(lhs), sx(rhs))
        }
        ExprKind::In { value, lo, hi } => format!("(in {} {} {})", sx(value), sx(lo), sx(hi)),
        ExprKind::Range { lo, hi } => format!("(.. {} {})", sx(lo), sx(hi)),
        ExprKind::Paren(x) => format!("(paren {})", sx(x)),
    }
}

fn ex(src: &str) -> String {
    match parse_expr(F, src) {
        Ok(e) => sx(&e),
        Err(d) => panic!("{src:?}: {} {}", d.code, d.message),
    }
}

fn file(src: &str) -> File {
    match parse(F, src) {
        Ok(f) => f,
        Err(d) => panic!(
            "{src:?}: {} {} at {:?}",
            d.code,
            d.message,
            src.get(d.primary.span.range())
        ),
    }
}

fn mission_stmts(src: &str) -> Vec<MissionStmt> {
    let f = file(src);
    match f.items.into_iter().next().map(|i| i.kind) {
        Some(ItemKind::Mission { stmts, .. }) => stmts,
        other => panic!("not a mission: {other:?}"),
    }
}

fn conditions(src: &str) -> Vec<String> {
    match &mission_stmts(src)[0].kind {
        MissionStmtKind::Boundary { conditions, .. } => conditions.iter().map(sx).collect(),
        other => panic!("not a boundary: {other:?}"),
    }
}

fn constraints(src: &str) -> Vec<ConstraintStmt> {
    match mission_stmts(src).remove(0).kind {
        MissionStmtKind::SubjectTo { constraints } => constraints,
        other => panic!("not subject to: {other:?}"),
    }
}

fn text(src: &str, s: Span) -> &str {
    &src[s.range()]
}

// ---------------------------------------------------------------------------------------------
// Literals and units

#[test]
fn numbers() {
    assert_eq!(ex("1"), "1");
    assert_eq!(ex("0.3"), "0.3");
    assert_eq!(ex("4.53e-4"), "4.53e-4");
    assert_eq!(ex("1e4"), "1e4");
    assert_eq!(ex("2E+3"), "2E+3");
    let e = parse_expr(F, "4.53e-4").unwrap();
    assert!(matches!(e.kind, ExprKind::Number { value, .. } if (value - 4.53e-4).abs() < 1e-18));
}

#[test]
fn units_after_literals() {
    assert_eq!(ex("3100 N"), "3100<N>");
    assert_eq!(ex("3.7114 m/s^2"), "3.7114<m/s^2>");
    assert_eq!(ex("[2000, 0, 1500] m"), "[2000 0 1500]<m>");
    assert_eq!(ex("1 kg*m^2"), "1<kg*m^2>");
    assert_eq!(ex("1 m^-1"), "1<m^-1>");
    assert_eq!(ex("4.53e-4 s/m"), "4.53e-4<s/m>");
    assert_eq!(ex("80 %"), "80<%>");
    assert_eq!(ex("80%"), "80<%>");
    assert_eq!(ex("60 deg/s"), "60<deg/s>");
    assert_eq!(ex("3kg"), "3<kg>");
    assert_eq!(ex("2\t min"), "2<min>");
    for u in crate::UNITS {
        assert_eq!(ex(&format!("1 {u}")), format!("1<{u}>"), "unit {u}");
    }
}

#[test]
fn unit_factors_carry_the_sign_of_the_slash() {
    let e = parse_expr(F, "1 kg*m/s^2*K").err();
    // `K` is not a unit: `s^2*K` is malformed.
    assert_eq!(e.map(|d| d.code), Some("E0105"));
    let e = parse_expr(F, "9.807 m/s^2").unwrap();
    let ExprKind::Number { unit: Some(u), .. } = &e.kind else {
        panic!("{e:?}")
    };
    let fs: Vec<(&str, i32)> = u
        .factors
        .iter()
        .map(|f| (f.symbol.as_str(), f.exponent))
        .collect();
    assert_eq!(fs, [("m", 1), ("s", -2)]);
    assert_eq!((u.span.start, u.span.end), (6, 11));
    assert_eq!((u.factors[1].span.start, u.factors[1].span.end), (8, 11));
    let e = parse_expr(F, "1 s/m^-1*kg").unwrap();
    let ExprKind::Number { unit: Some(u), .. } = &e.kind else {
        panic!("{e:?}")
    };
    let fs: Vec<(&str, i32)> = u
        .factors
        .iter()
        .map(|f| (f.symbol.as_str(), f.exponent))
        .collect();
    assert_eq!(fs, [("s", 1), ("m", 1), ("kg", 1)]);
}

#[test]
fn a_unit_ends_at_a_space() {
    // 225 seconds times g_e; juxtaposition is not a product.
    assert_eq!(ex("225 s * g_e"), "(* 225<s> g_e)");
    assert_eq!(ex("3100 N / m"), "(/ 3100<N> m)");
    assert_eq!(ex("2 * m"), "(* 2 m)");
}

#[test]
fn unit_symbols_need_a_word_boundary() {
    // `m_wet` is a name, `min` is minutes, `ms` milliseconds, `mm` millimetres.
    let c = conditions("mission A { initial { x = 3   m_wet = 2 } }");
    assert_eq!(c, ["(= x 3)", "(= m_wet 2)"]);
    assert_eq!(ex("5 min"), "5<min>");
    assert_eq!(ex("5 ms"), "5<ms>");
    assert_eq!(ex("5 mm"), "5<mm>");
    assert_eq!(ex("5 mbar"), "5<mbar>");
    assert_eq!(ex("5 kPa"), "5<kPa>");
}

#[test]
fn units_only_on_the_same_line() {
    let c = conditions("mission A { initial { r = [0, 0, 0]\n m = 3 kg } }");
    assert_eq!(c, ["(= r [0 0 0])", "(= m 3<kg>)"]);
    let c = conditions("mission A { initial { r = [4, 4, 0]  v = [1, 0, 0] m/s } }");
    assert_eq!(c, ["(= r [4 4 0])", "(= v [1 0 0]<m/s>)"]);
    let c = conditions("mission A { initial { r = 3; m = 2 } }");
    assert_eq!(c, ["(= r 3)", "(= m 2)"]);
}

#[test]
fn ranges_are_not_numbers() {
    assert_eq!(ex("f(0..1)"), "(call f (.. 0 1))");
    assert_eq!(ex("x in 0..1"), "(in x 0 1)");
    assert_eq!(ex("x in 0% .. 50%"), "(in x 0<%> 50<%>)");
}

#[test]
fn nested_vectors() {
    assert_eq!(ex("[[1,0,0],[0,1,0],[0,0,1]]"), "[[1 0 0] [0 1 0] [0 0 1]]");
    assert_eq!(ex("[]"), "[]");
    assert_eq!(ex("[1, 2,]"), "[1 2]");
}

// ---------------------------------------------------------------------------------------------
// Expressions

#[test]
fn precedence() {
    assert_eq!(ex("a or b and c"), "(or a (and b c))");
    assert_eq!(ex("a and b or c"), "(or (and a b) c)");
    assert_eq!(ex("a + b <= c * d"), "(<= (+ a b) (* c d))");
    assert_eq!(ex("a <= b and c >= d"), "(and (<= a b) (>= c d))");
    assert_eq!(ex("a - b - c"), "(- (- a b) c)");
    assert_eq!(ex("a / b * c"), "(* (/ a b) c)");
    assert_eq!(ex("-x^2"), "(neg (^ x 2))");
    assert_eq!(ex("a^b^c"), "(^ a (^ b c))");
    assert_eq!(ex("a ^ -b ^ c"), "(^ a (neg (^ b c)))");
    assert_eq!(ex("2 * -x"), "(* 2 (neg x))");
    assert_eq!(ex("- - x"), "(neg (neg x))");
    assert_eq!(ex("-a * b"), "(* (neg a) b)");
    assert_eq!(ex("a < b"), "(< a b)");
    assert_eq!(ex("a > b"), "(> a b)");
    assert_eq!(ex("a = b"), "(= a b)");
    assert_eq!(ex("(a + b) * c"), "(* (paren (+ a b)) c)");
}

#[test]
fn comparisons_do_not_chain() {
    let d = parse_expr(F, "a <= b <= c").unwrap_err();
    assert_eq!(d.code, "E0101");
    assert_eq!(d.primary.span.start, 7);
}

#[test]
fn in_ranges() {
    assert_eq!(
        ex("norm(T) in Lander.thrust_min .. Lander.thrust_max"),
        "(in (call norm T) (. Lander thrust_min) (. Lander thrust_max))"
    );
    assert_eq!(
        ex("x + 1 in a - 1 .. b + 1"),
        "(in (+ x 1) (- a 1) (+ b 1))"
    );
    assert_eq!(ex("x in a .. b and y"), "(and (in x a b) y)");
}

#[test]
fn postfix_and_swizzles() {
    assert_eq!(ex("final(T).xy"), "(. (call final T) xy)");
    assert_eq!(ex("Lander.alpha"), "(. Lander alpha)");
    assert_eq!(ex("horizontal(r).x"), "(. (call horizontal r) x)");
    assert_eq!(ex("v[0]"), "(idx v 0)");
    assert_eq!(ex("M[1][2].x"), "(. (idx (idx M 1) 2) x)");
    assert_eq!(ex("q.w ^ 2"), "(^ (. q w) 2)");
}

#[test]
fn calls_positional_named_and_ranges() {
    assert_eq!(
        ex("glide_slope(r, 12 deg, apex = [900, 0, 150] m)"),
        "(call glide_slope r 12<deg> apex=[900 0 150]<m>)"
    );
    assert_eq!(
        ex("search(20 s .. 150 s)"),
        "(call search (.. 20<s> 150<s>))"
    );
    assert_eq!(
        ex("free(guess = 70 s, 20 s .. 150 s)"),
        "(call free guess=70<s> (.. 20<s> 150<s>))"
    );
    assert_eq!(ex("f()"), "(call f)");
    assert_eq!(ex("f(x <= 3)"), "(call f (<= x 3))");
    assert_eq!(
        ex("initial(m) - final(m)"),
        "(- (call initial m) (call final m))"
    );
    assert_eq!(ex("tilt(q, 90 deg)"), "(call tilt q 90<deg>)");
    assert_eq!(ex("norm(w) <= 60 deg/s"), "(<= (call norm w) 60<deg/s>)");
    assert_eq!(ex("0.5 * omega(w) * q"), "(* (* 0.5 (call omega w)) q)");
}

#[test]
fn expression_spans() {
    let src = "a + norm(T) * 3 m";
    let e = parse_expr(F, src).unwrap();
    assert_eq!(text(src, e.span), src);
    let ExprKind::Binary { op_span, rhs, .. } = &e.kind else {
        panic!()
    };
    assert_eq!(text(src, *op_span), "+");
    assert_eq!(text(src, rhs.span), "norm(T) * 3 m");
    let ExprKind::Binary { lhs, rhs, .. } = &rhs.kind else {
        panic!()
    };
    assert_eq!(text(src, lhs.span), "norm(T)");
    assert_eq!(text(src, rhs.span), "3 m");
    let src = "-(x).y[1]";
    let e = parse_expr(F, src).unwrap();
    assert_eq!(text(src, e.span), src);
    let ExprKind::Neg(inner) = &e.kind else {
        panic!()
    };
    assert_eq!(text(src, inner.span), "(x).y[1]");
}

#[test]
fn keywords_are_not_names() {
    for kw in crate::KEYWORDS {
        let src = format!("const {kw} = 1");
        let d = parse(F, &src).unwrap_err();
        assert_eq!(d.code, "E0101", "{kw}");
        assert_eq!(d.primary.span.start, 6, "{kw}");
    }
    // Words that merely start with a keyword are names.
    assert_eq!(
        ex("inputs + models + index + order"),
        "(+ (+ (+ inputs models) index) order)"
    );
}

#[test]
fn calls_and_indexes_are_tight() {
    // A statement starting with `(` or `[` is not a call or an index of the one before.
    let c = conditions("mission A { final { x = a\n (b) = 1 } }");
    assert_eq!(c, ["(= x a)", "(= (paren b) 1)"]);
    let c = conditions("mission A { final { x = a\n [1, 2] = y } }");
    assert_eq!(c, ["(= x a)", "(= [1 2] y)"]);
}

// ---------------------------------------------------------------------------------------------
// Blocks: statements are not newline-separated

#[test]
fn boundary_conditions_on_one_line() {
    let c = conditions("mission A { initial { r = r0   v = v0   m = Lander.wet_mass } }");
    assert_eq!(c, ["(= r r0)", "(= v v0)", "(= m (. Lander wet_mass))"]);
    let c = conditions(
        "mission A { final { r = [0, 0, 0] m   v = [0, 0, 0] m/s   m >= Lander.dry_mass } }",
    );
    assert_eq!(
        c,
        [
            "(= r [0 0 0]<m>)",
            "(= v [0 0 0]<m/s>)",
            "(>= m (. Lander dry_mass))"
        ]
    );
}

#[test]
fn six_dof_constraints_on_one_line() {
    let cs = constraints(
        "mission A { subject to { tilt(q, 90 deg)   gimbal(T, 20 deg)   norm(w) <= 60 deg/s } }",
    );
    let got: Vec<String> = cs
        .iter()
        .map(|c| match &c.kind {
            ConstraintKind::Expr(e) => sx(e),
            ConstraintKind::During { .. } => "during".into(),
        })
        .collect();
    assert_eq!(
        got,
        [
            "(call tilt q 90<deg>)",
            "(call gimbal T 20<deg>)",
            "(<= (call norm w) 60<deg/s>)"
        ]
    );
}

#[test]
fn during_windows() {
    let src = "mission A { subject to { during 0% .. 50% { altitude(r) >= 0.3 * horizontal(r).x + 50 m } during 0 s .. 10 s { x <= 1 } } }";
    let cs = constraints(src);
    assert_eq!(cs.len(), 2);
    let ConstraintKind::During { start, end, body } = &cs[0].kind else {
        panic!("{:?}", cs[0])
    };
    assert_eq!((sx(start), sx(end)), ("0<%>".into(), "50<%>".into()));
    assert_eq!(body.len(), 1);
    assert_eq!(text(src, cs[0].span), &src[25..89]);
    let ConstraintKind::During { start, .. } = &cs[1].kind else {
        panic!()
    };
    assert_eq!(sx(start), "0<s>");
}

#[test]
fn mission_statements() {
    let src = r#"mission Fig7 {
    model point_mass(g = Mars.gravity, alpha = Lander.alpha)
    frame up = z
    input r0 = [2000, 0, 1500] m
    initial { r = r0 }
    final { m >= 1 kg }
    minimize norm(horizontal(final(r)))
    then minimize fuel
    maximize x
    subject to { glide_slope(r, 4 deg) }
    horizon { step = 1 s  time = search(20 s .. 150 s) method = trapezoid }
    convexify lossless
    convexify successive { iterations = 30  trust_region = 1.0  virtual_control = 1e4
      tolerance = 1e-4 }
    convexify auto {}
    solver { max_iter = 200; tol_gap_abs = 1e-8 }
    guess { tf = 70 s  r = [0, 0, 1] m }
    model rigid_body
}"#;
    let s = mission_stmts(src);
    assert_eq!(s.len(), 16);
    let MissionStmtKind::Model { name, args } = &s[0].kind else {
        panic!()
    };
    assert_eq!(name.name, "point_mass");
    assert_eq!(args.len(), 2);
    assert_eq!(
        args[1].name.as_ref().map(|n| n.name.as_str()),
        Some("alpha")
    );
    assert_eq!(text(src, args[1].span), "alpha = Lander.alpha");
    let MissionStmtKind::Frame { key, value } = &s[1].kind else {
        panic!()
    };
    assert_eq!((key.name.as_str(), value.name.as_str()), ("up", "z"));
    assert!(matches!(&s[2].kind, MissionStmtKind::Input { name, .. } if name.name == "r0"));
    assert!(matches!(
        &s[3].kind,
        MissionStmtKind::Boundary {
            at: BoundaryAt::Initial,
            ..
        }
    ));
    assert!(matches!(
        &s[4].kind,
        MissionStmtKind::Boundary {
            at: BoundaryAt::Final,
            ..
        }
    ));
    let MissionStmtKind::Objective {
        then_,
        sense,
        sense_span,
        ..
    } = &s[6].kind
    else {
        panic!()
    };
    assert_eq!(*sense, Sense::Minimize);
    assert_eq!(then_.map(|t| text(src, t)), Some("then"));
    assert_eq!(text(src, *sense_span), "minimize");
    assert!(matches!(
        &s[7].kind,
        MissionStmtKind::Objective {
            sense: Sense::Maximize,
            then_: None,
            ..
        }
    ));
    let MissionStmtKind::Horizon { fields } = &s[9].kind else {
        panic!()
    };
    let keys: Vec<&str> = fields.iter().map(|f| f.name.name.as_str()).collect();
    assert_eq!(keys, ["step", "time", "method"]);
    assert_eq!(sx(&fields[1].value), "(call search (.. 20<s> 150<s>))");
    assert_eq!(text(src, fields[0].span), "step = 1 s");
    assert!(
        matches!(&s[10].kind, MissionStmtKind::Convexify { method, fields: None } if method.name == "lossless")
    );
    let MissionStmtKind::Convexify {
        fields: Some(fs), ..
    } = &s[11].kind
    else {
        panic!()
    };
    assert_eq!(fs.len(), 4);
    assert!(
        matches!(&s[12].kind, MissionStmtKind::Convexify { fields: Some(f), .. } if f.is_empty())
    );
    assert!(matches!(&s[13].kind, MissionStmtKind::Solver { fields } if fields.len() == 2));
    assert!(matches!(&s[14].kind, MissionStmtKind::Guess { fields } if fields.len() == 2));
    assert!(matches!(&s[15].kind, MissionStmtKind::Model { args, .. } if args.is_empty()));
    // Statement spans cover exactly the statement.
    assert_eq!(text(src, s[1].span), "frame up = z");
    assert_eq!(
        text(src, s[13].span),
        "solver { max_iter = 200; tol_gap_abs = 1e-8 }"
    );
}

// ---------------------------------------------------------------------------------------------
// Models and items

#[test]
fn model_statements_and_types() {
    let src = "model rb {
    param g: vec3[m/s^2]
    param J: mat3[kg*m^2] = diag(1, 2, 3)
    param alpha: scalar[s/m] = 4.53e-4 s/m;
    state q: quat
    state x: vec13
    state m: scalar [kg]
    control T: vec3[N]
    let a = T / m + g
    der m = -alpha * norm(T)
    der q = 0.5 * omega(w) * q
    output fuel = initial(m) - final(m)
}";
    let f = file(src);
    let ItemKind::Model { name, stmts } = &f.items[0].kind else {
        panic!()
    };
    assert_eq!(name.name, "rb");
    assert_eq!(stmts.len(), 11);
    let ModelStmtKind::Param { ty, default, .. } = &stmts[1].kind else {
        panic!()
    };
    assert_eq!(ty.kind, TypeKind::Mat3);
    assert_eq!(
        ty.unit.as_ref().map(|u| u.to_string()).as_deref(),
        Some("kg*m^2")
    );
    assert_eq!(text(src, ty.span), "mat3[kg*m^2]");
    assert_eq!(
        default.as_ref().map(sx).as_deref(),
        Some("(call diag 1 2 3)")
    );
    let kinds: Vec<TypeKind> = stmts
        .iter()
        .filter_map(|s| match &s.kind {
            ModelStmtKind::State { ty, .. } => Some(ty.kind),
            _ => None,
        })
        .collect();
    assert_eq!(kinds, [TypeKind::Quat, TypeKind::Vec(13), TypeKind::Scalar]);
    assert!(
        matches!(&stmts[8].kind, ModelStmtKind::Der { state, value } if state.name == "m" && sx(value) == "(* (neg alpha) (call norm T))")
    );
    assert!(matches!(&stmts[10].kind, ModelStmtKind::Output { name, .. } if name.name == "fuel"));
}

#[test]
fn items() {
    let src = r#"import "lib/mars.descent"
import "a\"b\\c"
units nondimensional
const g_e = 9.807 m/s^2;
body Mars { gravity = [0, 0, -3.7114] m/s^2 }
vehicle Lander { wet_mass = 1905 kg   dry_mass = 1505 kg }
def terrain_line(r, slope, offset) = altitude(r) >= slope * horizontal(r).x + offset
def glide_slope(r, angle, apex = final(r),) = norm(horizontal(r - apex)) <= 1
def nothing() = 0
mission Empty {}
"#;
    let f = file(src);
    assert_eq!(f.items.len(), 10);
    let ItemKind::Import { path, path_span } = &f.items[0].kind else {
        panic!()
    };
    assert_eq!(path, "lib/mars.descent");
    assert_eq!(text(src, *path_span), "\"lib/mars.descent\"");
    assert!(matches!(&f.items[1].kind, ItemKind::Import { path, .. } if path == "a\"b\\c"));
    assert!(
        matches!(&f.items[2].kind, ItemKind::Units { system } if system.name == "nondimensional")
    );
    assert_eq!(text(src, f.items[3].span), "const g_e = 9.807 m/s^2");
    let ItemKind::Record { kind, fields, .. } = &f.items[5].kind else {
        panic!()
    };
    assert_eq!(*kind, RecordKind::Vehicle);
    assert_eq!(fields.len(), 2);
    assert!(matches!(
        &f.items[4].kind,
        ItemKind::Record {
            kind: RecordKind::Body,
            ..
        }
    ));
    let ItemKind::Def { params, body, .. } = &f.items[7].kind else {
        panic!()
    };
    assert_eq!(params.len(), 3);
    assert_eq!(
        params[2].default.as_ref().map(sx).as_deref(),
        Some("(call final r)")
    );
    assert_eq!(text(src, params[2].span), "apex = final(r)");
    assert_eq!(sx(body).split(' ').next(), Some("(<="));
    assert!(matches!(&f.items[8].kind, ItemKind::Def { params, .. } if params.is_empty()));
    assert!(matches!(&f.items[9].kind, ItemKind::Mission { stmts, .. } if stmts.is_empty()));
    assert_eq!(f.span, Span::new(F, 0, src.len()));
}

// ---------------------------------------------------------------------------------------------
// Comments

#[test]
fn doc_comments_attach_to_the_next_node() {
    let src = "/// A stage.\n///\n///   indented\nvehicle L {\n    /// dry\n    dry = 1 kg\n}\n// plain\nmission M {\n    /// the model\n    model pm\n    subject to {\n        /// a cone\n        glide_slope(r, 4 deg)\n    }\n}\n";
    let f = file(src);
    assert_eq!(f.items[0].doc.as_deref(), Some("A stage.\n\n  indented"));
    let ItemKind::Record { fields, .. } = &f.items[0].kind else {
        panic!()
    };
    assert_eq!(fields[0].doc.as_deref(), Some("dry"));
    assert_eq!(f.items[1].doc, None);
    let ItemKind::Mission { stmts, .. } = &f.items[1].kind else {
        panic!()
    };
    assert_eq!(stmts[0].doc.as_deref(), Some("the model"));
    let MissionStmtKind::SubjectTo { constraints } = &stmts[1].kind else {
        panic!()
    };
    assert_eq!(constraints[0].doc.as_deref(), Some("a cone"));
    assert_eq!(f.comments.len(), 1);
    assert_eq!(f.comments[0].text, " plain");
    assert_eq!(text(src, f.comments[0].span), "// plain");
}

#[test]
fn plain_comments_may_sit_between_a_doc_and_its_node() {
    let f = file("/// doc\n// plain\nconst x = 1\n");
    assert_eq!(f.items[0].doc.as_deref(), Some("doc"));
    assert_eq!(f.comments.len(), 1);
}

#[test]
fn comments_everywhere() {
    let src = "// head\nconst x = 1 + // mid\n  2 // end\n//// four slashes\nmission A { initial { r = r0 // c\n } } // tail";
    let f = file(src);
    let texts: Vec<&str> = f.comments.iter().map(|c| c.text.as_str()).collect();
    assert_eq!(
        texts,
        [" head", " mid", " end", "// four slashes", " c", " tail"]
    );
    // A trailing comment is not part of the statement's span.
    assert_eq!(text(src, f.items[0].span), "const x = 1 + // mid\n  2");
    assert!(f.items.iter().all(|i| i.doc.is_none()));
}

#[test]
fn semicolons_end_statements() {
    let f = file("const a = 1; const b = 2;\nmission A { model pm; frame up = z; minimize fuel; }");
    assert_eq!(f.items.len(), 3);
}

// ---------------------------------------------------------------------------------------------
// Robustness

#[test]
fn never_panics_on_garbage() {
    let samples = [
        "",
        " ",
        "\n",
        "}",
        "{",
        "mission",
        "mission {",
        "const = ",
        "\"",
        "\u{FEFF}const a = 1",
        "const a = 3 m^",
        "const a = 3 m^-",
        "const a = 3 m*",
        "const a = [",
        "const a = (1",
        "é",
        "const é = 1",
        "const a = 1e999",
        "const a = 9 m^99999999999",
        "///",
        "// x",
        "model M { state x: vec99999999999999999999999 }",
        "model M { state x: vec0 }",
        "def f(a, = 1",
        "mission A { during }",
        "const a = 3 %%",
        "const a = 1..2",
    ];
    for s in samples {
        let _ = parse(F, s);
        let _ = parse_expr(F, s);
    }
    assert!(parse(F, "").is_ok_and(|f| f.items.is_empty()));
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let deep = format!("const a = {}1{}", "(".repeat(100_000), ")".repeat(100_000));
    assert_eq!(parse(F, &deep).unwrap_err().code, "E0110");
    let deep = format!("const a = {}1{}", "[".repeat(65), "]".repeat(65));
    assert_eq!(parse(F, &deep).unwrap_err().code, "E0110");
    // Exactly at the limit, in a mission block, parses (and the formatter copes).
    let inner = format!("{}x{}", "f([".repeat(31), "])".repeat(31));
    let ok = format!("mission A {{ subject to {{ {inner} <= 1 }} }}");
    let f = parse(F, &ok).unwrap_or_else(|d| panic!("{} {}", d.code, d.message));
    assert!(crate::format(&f, &ok).contains(&inner));
    let ok = format!("const a = {}1{}", "(".repeat(64), ")".repeat(64));
    assert!(parse(F, &ok).is_ok());
    let negs = format!("const a = {}1", "-".repeat(100_000));
    assert_eq!(parse(F, &negs).unwrap_err().code, "E0110");
    let chain = format!("const a = 1{}", " + 1".repeat(100_000));
    assert_eq!(parse(F, &chain).unwrap_err().code, "E0110");
    let pows = format!("const a = 2{}", "^2".repeat(100_000));
    assert_eq!(parse(F, &pows).unwrap_err().code, "E0110");
    let fine = format!("const a = 1{}", " + 1".repeat(200));
    assert!(parse(F, &fine).is_ok());
}

#[test]
fn set_values() {
    // `descent run --set r0=[1500,500,2000]m`
    assert_eq!(ex("[1500,500,2000]m"), "[1500 500 2000]<m>");
    assert_eq!(ex(" 70 s "), "70<s>");
    assert_eq!(parse_expr(F, "").unwrap_err().code, "E0101");
    assert_eq!(parse_expr(F, "1 2").unwrap_err().code, "E0101");
}

#[test]
fn strip_spans_zeroes_everything() {
    let src = "/// d\nconst a = f(x = [1, 2] m, 1 .. 2) // c\n";
    let mut a = file(src);
    let mut b = file(&format!("\n\n{src}"));
    assert_ne!(a, b);
    strip_spans(&mut a);
    strip_spans(&mut b);
    assert_eq!(a, b);
    assert_eq!(a.comments[0].span, Span::default());
}
