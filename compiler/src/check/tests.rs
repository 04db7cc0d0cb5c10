//! Checker unit tests: one per diagnostic code (code and primary span), and the IR of the
//! literature examples.

use super::*;
use crate::ir::{At, ConstraintExpr, Node, Relation, TimePoint};
use std::path::Path;

const FIG7: &str = include_str!("../../tests/fixtures/language_fig7.descent");

fn codes(src: &str) -> Vec<&'static str> {
    check_source("test.descent", src)
        .diagnostics
        .iter()
        .map(|d| d.code)
        .collect()
}

/// The diagnostics of `src` (which must fail), with the text under each primary span.
fn errors(src: &str) -> Vec<(&'static str, String)> {
    let r = check_source("test.descent", src);
    assert!(r.program.is_none() || r.diagnostics.iter().all(|d| !d.is_error()));
    r.diagnostics
        .iter()
        .map(|d| {
            let span = d.primary.span;
            let text = r.sources.get(span.file).text[span.range()].to_string();
            (d.code, text)
        })
        .collect()
}

fn clean(src: &str) -> ir::Program {
    let r = check_source("test.descent", src);
    let errs: Vec<_> = r.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert!(errs.is_empty(), "unexpected errors: {errs:#?}");
    r.program.expect("program")
}

#[test]
fn fig7_checks_clean() {
    let p = clean(FIG7);
    assert_eq!(p.missions.len(), 1);
    let m = &p.missions[0];
    assert_eq!(m.name, "Fig7");
    assert_eq!(m.up, 2);
    assert_eq!(m.model.states.len(), 3);
    assert_eq!(m.model.controls.len(), 1);
    assert_eq!(m.inputs.len(), 2);
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs()
}

#[test]
fn fig7_ir_has_the_published_numbers() {
    let p = clean(FIG7);
    let m = &p.missions[0];
    let a = &m.exprs;
    // Initial { r v m }, final { r v m }, thrust bounds, glide slope.
    assert_eq!(m.constraints.len(), 8);
    let init: Vec<_> = m
        .constraints
        .iter()
        .filter(|c| c.at == At::Initial)
        .collect();
    assert_eq!(init.len(), 3);
    let ConstraintExpr::Compare { lhs, rel, rhs } = &init[0].expr else {
        panic!("compare")
    };
    assert_eq!(*rel, Relation::Eq);
    assert_eq!(a.node(*lhs), &Node::State(0));
    assert_eq!(a.node(*rhs), &Node::Input(0));
    assert_eq!(m.inputs[0].name, "r0");
    assert_eq!(m.inputs[0].value.data, vec![2000.0, 0.0, 1500.0]);
    assert_eq!(m.inputs[1].value.data, vec![100.0, 0.0, -75.0]);
    // m >= dry mass at the final node.
    let fin: Vec<_> = m.constraints.iter().filter(|c| c.at == At::Final).collect();
    let ConstraintExpr::Compare { rel, rhs, .. } = &fin[2].expr else {
        panic!("compare")
    };
    assert_eq!(*rel, Relation::Ge);
    assert_eq!(a.as_const(*rhs).map(|t| t.data[0]), Some(1505.0));
    // Thrust bounds ρ1 = 4971.8 N, ρ2 = 13258.2 N (Açıkmeşe & Ploen 2007).
    let path: Vec<_> = m
        .constraints
        .iter()
        .filter(|c| matches!(c.at, At::Path(_)))
        .collect();
    assert_eq!(path.len(), 2);
    let ConstraintExpr::Between { value, lo, hi } = &path[0].expr else {
        panic!("between")
    };
    let Node::Unary(ir::UnaryOp::Norm, t) = a.node(*value) else {
        panic!("norm")
    };
    assert_eq!(a.node(*t), &Node::Control(0));
    let lo = a.as_const(*lo).expect("const").data[0];
    let hi = a.as_const(*hi).expect("const").data[0];
    assert!((lo - 4971.8).abs() < 0.05, "{lo}");
    assert!((hi - 13258.2).abs() < 0.05, "{hi}");
    // Glide slope 4° over the whole horizon, inlined from the prelude.
    let gs = path[1];
    assert_eq!(gs.at, At::Path(ir::Window::WHOLE));
    assert_eq!(gs.span.file, dsl::FileId(1));
    let from = gs.inlined_from.expect("inlined from the prelude");
    assert_eq!(from.file, dsl::FileId(0));
    let ConstraintExpr::Compare { lhs, rel, rhs } = &gs.expr else {
        panic!("compare")
    };
    assert_eq!(*rel, Relation::Ge);
    let Node::Select(d, ix) = a.node(*lhs) else {
        panic!("altitude")
    };
    assert_eq!(ix, &vec![2]);
    let Node::Binary(ir::BinaryOp::Sub, r, fr) = a.node(*d) else {
        panic!("r - apex")
    };
    assert_eq!(a.node(*r), &Node::State(0));
    assert_eq!(a.node(*fr), &Node::Final(*r));
    let Node::Binary(ir::BinaryOp::Mul, k, n) = a.node(*rhs) else {
        panic!("tan * norm")
    };
    assert!(rel_close(
        a.as_const(*k).expect("const").data[0],
        4f64.to_radians().tan(),
        1e-12
    ));
    let Node::Unary(ir::UnaryOp::Norm, h) = a.node(*n) else {
        panic!("norm")
    };
    assert_eq!(a.node(*h), &Node::Select(*d, vec![0, 1]));
    // Dynamics: der v = T / m + g keeps its structure; alpha = 5.086e-4 s/m.
    let dv = m.model.dynamics[1];
    let Node::Binary(ir::BinaryOp::Add, tm, g) = a.node(dv) else {
        panic!("add")
    };
    let Node::Binary(ir::BinaryOp::Div, tt, mm) = a.node(*tm) else {
        panic!("T / m")
    };
    assert_eq!(
        (a.node(*tt), a.node(*mm)),
        (&Node::Control(0), &Node::State(2))
    );
    assert_eq!(a.as_const(*g).expect("g").data, vec![0.0, 0.0, -3.7114]);
    let dm = m.model.dynamics[2];
    let Node::Binary(ir::BinaryOp::Mul, na, nt) = a.node(dm) else {
        panic!("mul")
    };
    let alpha = -a.as_const(*na).expect("-alpha").data[0];
    assert!(rel_close(alpha, 5.086e-4, 1e-4), "{alpha}");
    assert_eq!(a.node(*nt), &Node::Unary(ir::UnaryOp::Norm, *t));
    // Objective: the scalar output `fuel`; horizon; lossless.
    assert_eq!(m.objectives.len(), 1);
    let fuel = m
        .model
        .outputs
        .iter()
        .find(|o| o.name == "fuel")
        .expect("fuel");
    assert_eq!(fuel.kind, ir::OutputKind::Scalar);
    assert_eq!(m.objectives[0].value, fuel.value);
    let thr = m
        .model
        .outputs
        .iter()
        .find(|o| o.name == "throttle")
        .expect("throttle");
    assert_eq!(thr.kind, ir::OutputKind::Nodewise);
    assert_eq!(m.horizon.grid, ir::Grid::Step(1.0));
    assert_eq!(
        m.horizon.time,
        ir::TimeOfFlight::Search {
            lo: 20.0,
            hi: 150.0
        }
    );
    assert_eq!(m.convexify, ir::Convexify::Lossless);
}

/// Fig. 7 with one line replaced: `(from, to)`.
fn fig7_with(from: &str, to: &str) -> String {
    assert!(FIG7.contains(from), "{from}");
    FIG7.replacen(from, to, 1)
}

#[test]
fn unknown_name_suggests_the_closest() {
    let src = fig7_with("Lander.thrust_max\n", "Lander.thrust_mx\n");
    let r = check_source("test.descent", &src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0203");
    assert_eq!(&src[d.primary.span.range()], "thrust_mx");
    assert_eq!(d.help.as_deref(), Some("did you mean `thrust_max`?"));
    let src = fig7_with("minimize fuel", "minimize fuell");
    assert_eq!(errors(&src), vec![("E0202", "fuell".to_string())]);
}

#[test]
fn bare_number_needs_a_unit() {
    let src = fig7_with("input r0 = [2000, 0, 1500] m", "input r0 = [2000, 0, 1500]");
    assert_eq!(codes(&src), vec!["E0302"]);
    let src = fig7_with("final   { r = [0, 0, 0] m", "final   { r = [0, 0, 0]");
    assert!(codes(&src).is_empty(), "a bare zero matches any dimension");
}

#[test]
fn free_time_with_guess_and_bounds() {
    // a free final time is a successive convexification setting (E0506 under lossless)
    let src = fig7_with(
        "time = search(20 s .. 150 s)",
        "time = free(guess = 70 s, 20 s .. 150 s)",
    )
    .replacen("convexify lossless", "convexify successive", 1);
    let p = clean(&src);
    assert_eq!(
        p.missions[0].horizon.time,
        ir::TimeOfFlight::Free {
            guess: 70.0,
            bounds: Some((20.0, 150.0))
        }
    );
}

/// A small model and mission; tests replace parts of it.
const MINI: &str = "
model pm2 {
    param g: vec3[m/s^2]
    param k: scalar = 2
    state r: vec3[m]
    state v: vec3[m/s]
    control a: vec3[m/s^2]
    der r = v
    der v = a + g
    output effort = integral(norm(a))
}
mission M {
    model pm2(g = [0, 0, -1] m/s^2)
    input r0 = [1, 0, 1] m
    initial { r = r0   v = [0, 0, 0] m/s }
    final { r = [0, 0, 0] m }
    minimize effort
    subject to { norm(a) <= 3 m/s^2 }
    horizon { nodes = 20   time = 10 s }
}
";

fn mini_with(from: &str, to: &str) -> String {
    assert!(MINI.contains(from), "{from}");
    MINI.replacen(from, to, 1)
}

/// The first diagnostic is `code` with its primary span on `text`.
#[track_caller]
fn first_is(src: &str, code: &str, text: &str) {
    let e = errors(src);
    assert!(!e.is_empty(), "no diagnostics");
    assert_eq!((e[0].0, e[0].1.as_str()), (code, text), "all: {e:?}");
}

#[test]
fn mini_checks_clean() {
    let p = clean(MINI);
    assert_eq!(p.missions[0].model.outputs[0].kind, ir::OutputKind::Scalar);
}

#[test]
fn e0201_redefinition_with_first_definition() {
    let r = check_source("t.descent", "const a = 1\nconst a = 2\n");
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0201");
    assert_eq!(d.primary.span.start, 18);
    assert_eq!(d.secondary[0].span.start, 6);
    // prelude names too, pointing into the prelude
    let r = check_source("t.descent", "const g0 = 9.81 m/s^2\n");
    assert_eq!(r.diagnostics[0].code, "E0201");
    assert_eq!(r.diagnostics[0].secondary[0].span.file, dsl::FileId(0));
    first_is("def norm(x) = x\n", "E0201", "norm");
    first_is(
        &mini_with("input r0", "input effort"),
        "E0201",
        "input effort = [1, 0, 1] m",
    );
}

#[test]
fn e0202_unknown_name_in_def_and_mission() {
    first_is("def f(x) = x + y\n", "E0202", "y");
    first_is(&mini_with("r = r0", "r = r00"), "E0202", "r00");
    first_is("vehicle L { m = 1 kg }\nconst b = L\n", "E0202", "L");
}

#[test]
fn e0203_unknown_field() {
    first_is(
        "vehicle L { mass = 1 kg }\nconst b = L.mas\n",
        "E0203",
        "mas",
    );
}

#[test]
fn e0204_e0205_imports() {
    first_is("import \"nope.descent\"\n", "E0204", "\"nope.descent\"");
    let loader = crate::MemoryLoader::default()
        .with("a.descent", "import \"lib/b.descent\"\nconst x = 1\n")
        .with("lib/b.descent", "import \"../a.descent\"\nconst y = 2\n");
    let r = check(Path::new("a.descent"), &loader);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0205");
    assert!(
        d.message.contains("a.descent → lib/b.descent → a.descent"),
        "{}",
        d.message
    );
    // imported names are in scope; a diamond import is read once
    let loader = crate::MemoryLoader::default()
        .with(
            "m.descent",
            "import \"x.descent\"\nimport \"y.descent\"\nconst s = cx + cy + base\n",
        )
        .with("x.descent", "import \"b.descent\"\nconst cx = base\n")
        .with("y.descent", "import \"b.descent\"\nconst cy = base\n")
        .with("b.descent", "const base = 1 m\n");
    let r = check(Path::new("m.descent"), &loader);
    assert!(r.diagnostics.is_empty(), "{:?}", r.diagnostics);
    assert_eq!(r.sources.files.len(), 5);
}

#[test]
fn e0206_e0207_calls() {
    first_is("const x = nrom(1)\n", "E0206", "nrom");
    let r = check_source("t.descent", "const x = nrom(1)\n");
    assert_eq!(
        r.diagnostics[0].help.as_deref(),
        Some("did you mean `norm`?")
    );
    first_is("const x = norm(1, 2)\n", "E0207", "norm(1, 2)");
    let gs = |args: &str| fig7_with("glide_slope(r, 4 deg)", &format!("glide_slope({args})"));
    first_is(&gs("r"), "E0207", "glide_slope(r)");
    first_is(&gs("r, 4 deg, apx = r"), "E0207", "apx");
    first_is(&gs("r, angle = 4 deg, r"), "E0207", "r");
    first_is(&gs("r, 4 deg, r, r"), "E0207", "r");
}

#[test]
fn e0208_e0209_model_line() {
    first_is(&mini_with("model pm2(", "model pm3("), "E0208", "pm3");
    first_is(
        &mini_with("(g = [0, 0, -1] m/s^2)", "()"),
        "E0209",
        "model pm2()",
    );
    first_is(
        &mini_with("(g = [0, 0, -1] m/s^2)", "(g = [0, 0, -1] m/s^2, h = 1)"),
        "E0209",
        "h",
    );
}

#[test]
fn e0210_units_first() {
    first_is(
        "const a = 1\nunits nondimensional\n",
        "E0210",
        "units nondimensional",
    );
    assert!(codes("units nondimensional\nconst a = 1\n").is_empty());
}

#[test]
fn e0211_e0212_settings() {
    first_is(&mini_with("nodes = 20", "nodez = 20"), "E0211", "nodez");
    let r = check_source("t.descent", &mini_with("nodes = 20", "nodez = 20"));
    assert_eq!(
        r.diagnostics[0].help.as_deref(),
        Some("did you mean `nodes`?")
    );
    first_is(
        &mini_with("nodes = 20", "nodes = 20  nodes = 30"),
        "E0212",
        "nodes = 30",
    );
    first_is(
        &mini_with("nodes = 20", "nodes = 20  step = 1 s"),
        "E0212",
        "step = 1 s",
    );
    first_is(
        &MINI.replace(
            "    minimize effort\n",
            "    minimize effort\n    horizon { nodes = 2 time = 1 s }\n",
        ),
        "E0212",
        "horizon { nodes = 20   time = 10 s }",
    );
    first_is(
        &mini_with(
            "minimize effort",
            "minimize effort\n solver { max_itr = 3 }",
        ),
        "E0211",
        "max_itr",
    );
    first_is(
        &mini_with(
            "minimize effort",
            "minimize effort\n convexify successive { iteration = 3 }",
        ),
        "E0211",
        "iteration",
    );
    first_is(
        &mini_with("minimize effort", "minimize effort\n convexify lossy"),
        "E0211",
        "lossy",
    );
    first_is(
        &mini_with("minimize effort", "minimize effort\n guess { rr = r0 }"),
        "E0211",
        "rr",
    );
    first_is(
        &mini_with("minimize effort", "minimize effort\n minimize effort"),
        "E0212",
        "minimize",
    );
}

#[test]
fn e0213_recursion() {
    let src = format!(
        "def f(x) = f(x)\n{}",
        mini_with("norm(a) <= 3 m/s^2", "f(r)")
    );
    first_is(&src, "E0213", "f(x)");
    first_is("const a = b\nconst b = a\n", "E0213", "a");
}

#[test]
fn e0215_missing_parts() {
    let src = MINI
        .replace("    minimize effort\n", "")
        .replace("    horizon { nodes = 20   time = 10 s }\n", "");
    let e = errors(&src);
    assert_eq!(
        e.iter().map(|x| x.0).collect::<Vec<_>>(),
        vec!["E0215", "E0215"]
    );
    assert_eq!(e[0].1, "M");
    first_is(
        &mini_with("    model pm2(g = [0, 0, -1] m/s^2)\n", ""),
        "E0215",
        "M",
    );
    first_is(
        &mini_with("time = 10 s", ""),
        "E0215",
        "horizon { nodes = 20    }",
    );
}

#[test]
fn e0216_frame() {
    first_is(
        &mini_with("minimize effort", "frame up = w\n minimize effort"),
        "E0216",
        "w",
    );
    let p = clean(&mini_with(
        "minimize effort",
        "frame up = x\n minimize effort",
    ));
    assert_eq!(p.missions[0].up, 0);
}

#[test]
fn e0301_e0302_e0303_dimensions() {
    first_is("const a = 1 m + 1 s\n", "E0301", "+");
    first_is("const a = 1 m + 1\n", "E0302", "1");
    assert!(codes("const a = 1 m + 0\n").is_empty());
    first_is("const a = sin(1 m)\n", "E0303", "1 m");
    first_is(
        &mini_with("norm(a) <= 3 m/s^2", "norm(a) <= 3 m/s"),
        "E0301",
        "<=",
    );
    first_is(
        &mini_with("norm(a) <= 3 m/s^2", "norm(a) in 1 m/s^2 .. 3 m"),
        "E0301",
        "3 m",
    );
    first_is("const a = max(1 m, 2 kg)\n", "E0301", "max(1 m, 2 kg)");
    // `0` is fine against any dimension; under `units nondimensional` nothing is checked
    assert!(codes(&mini_with("norm(a) <= 3 m/s^2", "norm(a) >= 0")).is_empty());
    assert!(codes("units nondimensional\nconst a = 1 m + 1 s\n").is_empty());
}

#[test]
fn e0304_unknown_unit() {
    let src = MINI.replace("param k: scalar = 2", "param k: scalar[furlong] = 2 m");
    first_is(&src, "E0304", "furlong");
}

#[test]
fn e0305_e0306_e0307_shapes() {
    first_is("const a = [1, 2, 3] + 1\n", "E0305", "+");
    first_is("const a = [1, 2] * [1, 2]\n", "E0305", "*");
    first_is("const a = cross([1, 2], [1, 2])\n", "E0306", "[1, 2]");
    first_is("const a = [1, 2, 3].w\n", "E0307", "w");
    first_is("const a = [1, 2, 3][3]\n", "E0307", "3");
    first_is("const a = diag(1, 2, 3)[1e300]\n", "E0307", "1e300");
    assert!(codes("const a = diag(1, 2, 3)[1] + [0, 2, 0]\n").is_empty());
    let v = |e: &str| {
        let r = check_source("t.descent", &format!("const a = {e}\n"));
        assert!(r.diagnostics.is_empty(), "{e}: {:?}", r.diagnostics);
    };
    v("[1, 2, 3].xz + [4, 5]");
    v("[1, 2, 3][2] + 1");
    v("diag(1, 2, 3) * [1, 1, 1]");
    v("inv(diag(1, 2, 4))");
}

#[test]
fn swizzles_and_indices_select() {
    let src = mini_with(
        "norm(a) <= 3 m/s^2",
        "r.xy = [0, 0] m   v[2] <= 0 m/s   final(a).z >= 0 m/s^2",
    );
    let p = clean(&src);
    let m = &p.missions[0];
    let sel: Vec<_> = m
        .exprs
        .iter()
        .filter_map(|(_, d)| match &d.node {
            Node::Select(_, ix) => Some(ix.clone()),
            _ => None,
        })
        .collect();
    assert!(sel.contains(&vec![0, 1]) && sel.contains(&vec![2]));
}

#[test]
fn e0308_types_of_params_and_ders() {
    first_is(
        &mini_with("(g = [0, 0, -1] m/s^2)", "(g = [0, -1] m/s^2)"),
        "E0308",
        "[0, -1] m/s^2",
    );
    first_is(
        &mini_with("(g = [0, 0, -1] m/s^2)", "(g = [0, 0, -1] m/s)"),
        "E0308",
        "[0, 0, -1] m/s",
    );
    first_is(&mini_with("der r = v", "der r = a"), "E0308", "a");
}

#[test]
fn e0309_powers() {
    first_is("const x = 2\nconst a = (1 m)^x + 1 m\n", "E0301", "+");
    assert!(codes("const a = (2 m)^2 + 1 m^2\n").is_empty());
    first_is("const a = (1 m)^(1 s)\n", "E0309", "(1 s)");
    first_is(
        &mini_with("norm(a) <= 3 m/s^2", "norm(r)^tau <= 3 m"),
        "E0309",
        "tau",
    );
}

#[test]
fn e0310_not_a_constraint() {
    first_is(
        &mini_with("norm(a) <= 3 m/s^2", "norm(a)"),
        "E0310",
        "norm(a)",
    );
    first_is(&mini_with("v = [0, 0, 0] m/s", "v"), "E0310", "v");
    first_is(
        &mini_with(
            "norm(a) <= 3 m/s^2",
            "norm(a) <= 3 m/s^2 or norm(a) >= 4 m/s^2",
        ),
        "E0310",
        "or",
    );
}

#[test]
fn and_splits_constraints() {
    let src = mini_with(
        "norm(a) <= 3 m/s^2",
        "norm(a) <= 3 m/s^2 and norm(v) <= 9 m/s",
    );
    let p = clean(&src);
    let n = p.missions[0]
        .constraints
        .iter()
        .filter(|c| matches!(c.at, At::Path(_)))
        .count();
    assert_eq!(n, 2);
}

#[test]
fn e0311_setting_types() {
    first_is(&mini_with("nodes = 20", "step = 1 m"), "E0311", "1 m");
    first_is(&mini_with("nodes = 20", "nodes = 2.5"), "E0311", "2.5");
    first_is(&mini_with("nodes = 20", "nodes = 1e7"), "E0311", "1e7");
    first_is(
        &mini_with("state r: vec3[m]", "state r: vec70000[m]"),
        "E0305",
        "vec70000[m]",
    );
    first_is(&mini_with("time = 10 s", "time = 10"), "E0311", "10");
    first_is(
        &mini_with(
            "minimize effort",
            "minimize effort\n guess { r = [1, 0] m }",
        ),
        "E0311",
        "[1, 0] m",
    );
    first_is(
        &mini_with("nodes = 20", "nodes = 20 method = fohh"),
        "E0311",
        "fohh",
    );
}

#[test]
fn e0312_inv_of_a_variable() {
    first_is(
        &mini_with(
            "norm(a) <= 3 m/s^2",
            "norm(inv(diag(r.x, r.y, r.z)) * v) <= 3 m/s^2",
        ),
        "E0312",
        "diag(r.x, r.y, r.z)",
    );
}

#[test]
fn e0313_windows() {
    let w = |win: &str| {
        mini_with(
            "norm(a) <= 3 m/s^2",
            &format!("during {win} {{ norm(a) <= 3 m/s^2 }}"),
        )
    };
    first_is(&w("0% .. 150%"), "E0313", "150%");
    first_is(&w("50% .. 10%"), "E0313", "50% .. 10%");
    first_is(&w("0 .. 3 m"), "E0313", "3 m");
    let p = clean(&w("2 s .. 5 s"));
    let c = p.missions[0].constraints.last().expect("constraint");
    assert_eq!(
        c.at,
        At::Path(ir::Window {
            start: TimePoint::Seconds(2.0),
            end: TimePoint::Seconds(5.0)
        })
    );
}

#[test]
fn e0314_objectives() {
    first_is(
        &mini_with("minimize effort", "minimize final(r)"),
        "E0314",
        "final(r)",
    );
    first_is(
        &mini_with("minimize effort", "minimize norm(a)"),
        "E0314",
        "norm(a)",
    );
    let p = clean(&mini_with(
        "minimize effort",
        "minimize norm(horizontal(final(r)))\n then minimize effort\n then maximize tf",
    ));
    assert_eq!(p.missions[0].objectives.len(), 3);
    assert_eq!(p.missions[0].objectives[2].sense, ir::Sense::Maximize);
}

#[test]
fn e0315_constants_only() {
    first_is("const a = tf\n", "E0315", "tf");
    first_is(
        &mini_with("input r0 = [1, 0, 1] m", "input r0 = [1, 0, 1] m * tau"),
        "E0315",
        "tau",
    );
}

#[test]
fn e0501_e0502_e0503_model_structure() {
    first_is(&mini_with("    der r = v\n", ""), "E0501", "r");
    first_is(
        &mini_with("der r = v", "der r = v\n der r = v"),
        "E0502",
        "der r = v",
    );
    first_is(
        &mini_with("der r = v", "der r = v\n der a = v"),
        "E0503",
        "a",
    );
}

#[test]
fn w0101_strict_comparisons() {
    let src = mini_with("norm(a) <= 3 m/s^2", "norm(a) < 3 m/s^2");
    let r = check_source("t.descent", &src);
    assert!(r.program.is_some());
    let d = &r.diagnostics[0];
    assert_eq!((d.code, &src[d.primary.span.range()]), ("W0101", "<"));
}

#[test]
fn w0201_unused_const() {
    let src = format!("const unused = 1\n{MINI}");
    let r = check_source("t.descent", &src);
    assert!(r.program.is_some());
    assert_eq!(
        r.diagnostics.iter().map(|d| d.code).collect::<Vec<_>>(),
        vec!["W0201"]
    );
}

#[test]
fn several_independent_errors_in_one_run_without_cascades() {
    let src =
        mini_with("r = r0", "r = r00").replace("norm(a) <= 3 m/s^2", "norm(a) <= 3 m/s + nrom(v)");
    let e = errors(&src);
    assert_eq!(
        e.iter().map(|x| x.0).collect::<Vec<_>>(),
        vec!["E0202", "E0206"],
        "{e:?}"
    );
}

#[test]
fn prelude_checks_clean_and_defs_inline_with_defaults() {
    let r = check_source("empty.descent", "");
    assert!(r.diagnostics.is_empty(), "{:?}", r.diagnostics);
    assert_eq!(r.sources.get(dsl::FileId(0)).name, "<prelude>");
    // pointing's default axis is `up`; with `frame up = x` it is [1, 0, 0].
    let src = fig7_with("glide_slope(r, 4 deg)", "pointing(T, 30 deg)")
        .replace("frame up = z", "frame up = x");
    let p = clean(&src);
    let m = &p.missions[0];
    let c = m.constraints.last().expect("pointing");
    let ConstraintExpr::Compare { lhs, .. } = &c.expr else {
        panic!("compare")
    };
    let Node::Binary(ir::BinaryOp::Dot, _, axis) = m.exprs.node(*lhs) else {
        panic!("dot")
    };
    assert_eq!(
        m.exprs.as_const(*axis).expect("up").data,
        vec![1.0, 0.0, 0.0]
    );
}

#[test]
fn prelude_models_are_checked_on_first_use_and_check_clean() {
    let loader = crate::source::MemoryLoader::default();
    let mut ck = Checker::new(&loader);
    let models: Vec<ItemId> = (0..ck.items.len())
        .filter(|&i| ck.items[i].file == 0 && ck.items[i].kind == ItemTag::Model)
        .collect();
    let names: Vec<&str> = models.iter().map(|&i| ck.items[i].name.as_str()).collect();
    assert_eq!(names, ["point_mass", "rigid_body"]);
    ck.evaluate_in_dependency_order();
    ck.check_items(0);
    assert!(ck.bad_models.is_empty(), "checked with the prelude's items");
    for &m in &models {
        assert!(ck.model_ok(m), "{}", ck.items[m].name);
    }
    assert_eq!(ck.bad_models.len(), 2);
    assert!(ck.diags.is_empty(), "{:?}", ck.diags);
    // A mission that uses one checks that one only.
    let r = {
        let mut ck = Checker::new(&loader);
        let path = resolve::normalize(Path::new("fig7.descent"));
        let f = ck.load_file("fig7.descent".into(), path.clone(), path, FIG7.to_string());
        ck.evaluate_in_dependency_order();
        for f in 0..ck.files.len() {
            ck.check_items(f);
        }
        let root = ck.files[f].ast.clone();
        let i = root
            .items
            .iter()
            .position(|it| matches!(it.kind, dsl::ast::ItemKind::Mission { .. }))
            .expect("a mission");
        assert!(ck.check_mission(f, i).is_some());
        ck.bad_models
            .keys()
            .map(|&i| ck.items[i].name.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(r, ["point_mass"]);
}

#[test]
fn nondimensional_missions_use_the_prelude() {
    // Szmuk & Açıkmeşe 2018 scaled units (refs/cases.md).
    let src = "units nondimensional
mission Szmuk {
    model rigid_body(g = [-1, 0, 0], alpha = 0.01, J = diag(0.01, 0.01, 0.01), r_T = [-0.01, 0, 0])
    frame up = x
    initial { r = [4, 4, 0]; v = [-1, -4, 0]; m = 2; w = [0, 0, 0] }
    final { r = [0, 0, 0]; v = [-0.1, 0, 0]; q = [1, 0, 0, 0]; w = [0, 0, 0] }
    minimize tf
    subject to {
        norm(T) in 0.3 .. 5
        gimbal(T, 20 deg)   tilt(q, 90 deg)   glide_slope(r, 20 deg)   norm(w) <= 60 deg
        m >= 1
    }
    horizon { nodes = 50   time = 4 }
    convexify successive
}
";
    let p = clean(src);
    let m = &p.missions[0];
    assert!(m.nondimensional);
    assert_eq!(m.up, 0);
    assert_eq!(m.model.states.len(), 5);
    // gimbal: cos(20°) in radians even without units
    let has_cos20 = m.exprs.iter().any(
        |(_, d)| matches!(&d.node, Node::Const(t) if t.data == vec![20f64.to_radians().cos()]),
    );
    assert!(has_cos20);
}

#[test]
fn params_bound_to_inputs_become_input_nodes() {
    let src = fig7_with("alpha = Lander.alpha)", "alpha = a_in)")
        .replace("    input r0", "    input a_in = 5e-4 s/m\n    input r0");
    let p = clean(&src);
    let m = &p.missions[0];
    assert_eq!(m.inputs[0].name, "a_in");
    let Node::Binary(ir::BinaryOp::Mul, na, _) = m.exprs.node(m.model.dynamics[2]) else {
        panic!("-alpha * norm(T)")
    };
    let Node::Unary(ir::UnaryOp::Neg, inp) = m.exprs.node(*na) else {
        panic!("neg")
    };
    assert_eq!(m.exprs.node(*inp), &Node::Input(0));
}

#[test]
fn guess_solver_and_successive_settings() {
    let src = mini_with(
        "minimize effort",
        "minimize effort
    guess { r = r0 * (1 - tau)   tf = 12 s }
    solver { max_iter = 50   tol_gap_abs = 1e-9   verbose = true   time_limit = 2 s }
    convexify successive { iterations = 15   tolerance = 1e-6 }",
    );
    let p = clean(&src);
    let m = &p.missions[0];
    assert_eq!(
        m.guess.iter().map(|g| g.0.as_str()).collect::<Vec<_>>(),
        vec!["r", "tf"]
    );
    assert_eq!(
        m.exprs.as_const(m.guess[1].1).map(|t| t.data[0]),
        Some(12.0)
    );
    assert_eq!(
        m.solver.entries,
        vec![
            ("max_iter".to_string(), 50.0),
            ("tol_gap_abs".to_string(), 1e-9),
            ("verbose".to_string(), 1.0),
            ("time_limit".to_string(), 2.0)
        ]
    );
    let ir::Convexify::Successive(s) = &m.convexify else {
        panic!("successive")
    };
    assert_eq!((s.iterations, s.tolerance, s.trust_region), (15, 1e-6, 1.0));
}

#[test]
fn lets_and_outputs_are_in_the_mission_scope() {
    let src = fig7_with(
        "glide_slope(r, 4 deg)",
        "norm(a) <= 20 m/s^2   throttle <= 13000 N",
    );
    let p = clean(&src);
    assert_eq!(p.missions[0].constraints.len(), 9);
}

#[test]
fn deep_shared_lets_check_in_linear_time() {
    // 60 doublings: a tree walk would take 2^60 steps; the DAG walk is linear.
    let mut lets = String::new();
    let mut prev = "a".to_string();
    for i in 0..60 {
        lets += &format!("    let l{i} = {prev} + {prev}\n");
        prev = format!("l{i}");
    }
    let src = mini_with("    der r = v\n", &format!("{lets}    der r = v\n"))
        .replace("output effort = integral(norm(a))", &format!("output effort = integral(norm({prev}))\n    output big = norm(inv(diag(1, 2, 3)) * {prev})"));
    let p = clean(&src);
    let big = p.missions[0]
        .model
        .outputs
        .iter()
        .find(|o| o.name == "big")
        .expect("big");
    assert_eq!(big.kind, ir::OutputKind::Nodewise);
}

#[test]
fn missing_root_file_is_e0204_in_its_own_file() {
    let r = check(
        Path::new("nowhere/x.descent"),
        &crate::MemoryLoader::default(),
    );
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0204");
    assert_eq!(r.sources.get(d.primary.span.file).name, "nowhere/x.descent");
    assert!(r.program.is_none());
}

#[test]
fn suggestions_use_small_edit_distances() {
    assert_eq!(edit_distance("nrom", "norm"), 1);
    assert_eq!(edit_distance("thrust_mx", "thrust_max"), 1);
    assert_eq!(suggest("fule", ["fuel", "throttle"]), Some("fuel"));
    assert_eq!(suggest("xyz", ["fuel", "throttle"]), None);
    assert_eq!(suggest(&"a".repeat(1000), ["a"]), None);
}

#[test]
fn constants_keep_their_own_dimension_in_the_arena() {
    let p = clean(FIG7);
    let m = &p.missions[0];
    // g = [0, 0, -3.7114] m/s^2 in `der v`, the target [0, 0, 0] m and [0, 0, 0] m/s
    let dims: Vec<ir::Dim> = m
        .exprs
        .iter()
        .filter(|(_, d)| matches!(&d.node, Node::Const(t) if t.data == vec![0.0, 0.0, 0.0]))
        .map(|(_, d)| d.dim)
        .collect();
    let metre = ir::Dim {
        length: 1,
        mass: 0,
        time: 0,
    };
    let speed = ir::Dim {
        length: 1,
        mass: 0,
        time: -1,
    };
    assert!(dims.contains(&metre) && dims.contains(&speed), "{dims:?}");
    for (_, d) in m.exprs.iter() {
        if let Node::Const(t) = &d.node {
            if t.data == vec![0.0, 0.0, -3.7114] {
                assert_eq!(
                    d.dim,
                    ir::Dim {
                        length: 1,
                        mass: 0,
                        time: -2
                    }
                );
            }
        }
    }
}

#[test]
fn non_finite_constants_are_reported_where_they_arise() {
    first_is("const a = 1 + 1 / 0\n", "E0315", "1 / 0");
    first_is("const a = 2 * sqrt(-1)\n", "E0315", "sqrt(-1)");
}

/// The text under each secondary label of `d`, with its message.
fn secondaries(r: &CheckResult, d: &Diagnostic) -> Vec<(String, String)> {
    d.secondary
        .iter()
        .map(|l| {
            let text = r.sources.get(l.span.file).text[l.span.range()].to_string();
            (text, l.message.clone())
        })
        .collect()
}

#[test]
fn import_cycle_points_at_every_import_of_the_chain() {
    let loader = crate::MemoryLoader::default()
        .with("a.descent", "import \"b.descent\"\nconst x = 1\n")
        .with("b.descent", "import \"c.descent\"\n")
        .with("c.descent", "import \"a.descent\"\n");
    let r = check(Path::new("a.descent"), &loader);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0205");
    assert_eq!(r.sources.get(d.primary.span.file).name, "c.descent");
    let files: Vec<&str> = d
        .secondary
        .iter()
        .map(|l| r.sources.get(l.span.file).name.as_str())
        .collect();
    assert_eq!(files, ["a.descent", "b.descent"]);
    assert_eq!(
        secondaries(&r, d),
        [
            ("\"b.descent\"".to_string(), "imported here".to_string()),
            ("\"c.descent\"".to_string(), "imported here".to_string()),
        ]
    );
}

#[test]
fn e0201_points_at_the_first_definition() {
    // a state twice, a let named like a state, a param named like a control, two inputs
    let cases = [
        (
            mini_with(
                "state v: vec3[m/s]",
                "state v: vec3[m/s]\n    state r: vec3[m]",
            ),
            "r",
        ),
        (
            mini_with("der r = v", "let v = r / 1 s\n    der r = v"),
            "v",
        ),
        (
            mini_with(
                "control a: vec3[m/s^2]",
                "control k: scalar\n    control a: vec3[m/s^2]",
            ),
            "k",
        ),
        (
            mini_with(
                "input r0 = [1, 0, 1] m",
                "input r0 = [1, 0, 1] m\n    input r0 = [2, 0, 1] m",
            ),
            "r0",
        ),
    ];
    for (src, name) in &cases {
        let r = check_source("t.descent", src);
        let d = r
            .diagnostics
            .iter()
            .find(|d| d.code == "E0201")
            .unwrap_or_else(|| panic!("no E0201 for `{name}`: {:?}", r.diagnostics));
        let first = &d.secondary[0];
        assert_eq!(&src[first.span.range()], *name);
        assert!(first.span.start < d.primary.span.start, "{src}");
        assert_eq!(first.message, "first defined here");
    }
}

#[test]
fn unknown_name_suggests_a_record_field() {
    let src = fig7_with("Lander.thrust_max\n", "thrust_max\n");
    let r = check_source("t.descent", &src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0202");
    assert_eq!(d.help.as_deref(), Some("did you mean `Lander.thrust_max`?"));
    // a misspelt field name is suggested with its record too
    let src = fig7_with("Lander.thrust_max\n", "thrust_mux\n");
    let r = check_source("t.descent", &src);
    assert_eq!(
        r.diagnostics[0].help.as_deref(),
        Some("did you mean `Lander.thrust_max`?")
    );
}

#[test]
fn short_names_get_no_far_suggestions() {
    assert_eq!(suggest("F", ["x", "v"]), None);
    assert_eq!(suggest("ab", ["a", "b", "ac"]), None);
    // a difference of case is always a good suggestion
    assert_eq!(suggest("M", ["m", "r"]), Some("m"));
    // the usual ones stay
    assert_eq!(suggest("fuell", ["fuel"]), Some("fuel"));
    assert_eq!(suggest("nrom", ["norm"]), Some("norm"));
    assert_eq!(suggest("nodez", ["nodes", "step"]), Some("nodes"));
    assert_eq!(suggest("mas", ["mass"]), Some("mass"));
    let src = mini_with("der r = v", "der r = v\n    der F = v");
    let r = check_source("t.descent", &src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0503");
    assert_eq!(d.help, None);
}

#[test]
fn e0313_percent_outside_the_horizon_says_so() {
    let src = mini_with(
        "subject to { norm(a) <= 3 m/s^2 }",
        "subject to { during 50% .. 120% { norm(a) <= 3 m/s^2 } }",
    );
    let r = check_source("t.descent", &src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0313");
    assert_eq!(&src[d.primary.span.range()], "120%");
    assert!(d.primary.message.contains("outside 0 % .. 100 %"));
}

#[test]
fn e0302_param_binding_says_which_unit_to_write() {
    let src = mini_with("g = [0, 0, -1] m/s^2", "g = [0, 0, -1]");
    let r = check_source("t.descent", &src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0302");
    assert_eq!(d.primary.message, "this number has no unit");
    assert_eq!(
        d.help.as_deref(),
        Some("write the unit: `[0, 0, -1] m/s^2`")
    );
}

#[test]
fn e0211_suggests_keys_by_prefix_and_lists_them() {
    let src = mini_with(
        "minimize effort",
        "minimize effort\n solver { max_iterations = 3 }",
    );
    let r = check_source("t.descent", &src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0211");
    assert_eq!(d.help.as_deref(), Some("did you mean `max_iter`?"));
    assert!(d.notes[0].starts_with("keys: time_limit, max_step_fraction"));
    assert!(d.notes[0].contains(", max_iter,"), "{}", d.notes[0]);
    let r = check_source("t.descent", &mini_with("nodes = 20", "nodez = 20"));
    assert_eq!(r.diagnostics[0].notes, ["keys: step, nodes, time, method"]);
    assert_eq!(
        settings::suggest_key("iter", ["iterations", "tolerance"]),
        Some("iterations")
    );
    assert_eq!(settings::suggest_key("it", ["iterations"]), None);
}

#[test]
fn e0315_input_of_a_model_variable() {
    let src = mini_with("input r0 = [1, 0, 1] m", "input r0 = v * 1 s");
    first_is(&src, "E0315", "v");
    let r = check_source("t.descent", &src);
    assert!(r.diagnostics[0]
        .message
        .contains("input `r0` must be a constant"));
    let src = mini_with(
        "input r0 = [1, 0, 1] m",
        "input r0 = [1, 0, 1] m * tf / 1 s",
    );
    first_is(&src, "E0315", "tf");
    let r = check_source("t.descent", &src);
    assert!(r.diagnostics[0].message.ends_with("`tf` is the final time"));
    // A const of the name of a model variable is E0201: inside the mission the model's name
    // would win (`final { v = v }` would constrain nothing).
    let src = format!(
        "const v = [1, 0, 1] m\n{}",
        mini_with("input r0 = [1, 0, 1] m", "input r0 = v")
    );
    first_is(&src, "E0201", "v");
    let r = check_source("t.descent", &src);
    let d = &r.diagnostics[0];
    assert!(
        d.message.contains("has the name of a variable of model"),
        "{}",
        d.message
    );
    assert_eq!(
        d.secondary.len(),
        2,
        "the mission's model line and the state: {d:?}"
    );
    assert!(
        !r.diagnostics.iter().any(|d| d.code == "W0201"),
        "not also unused"
    );
}

#[test]
fn units_may_follow_imports_only() {
    let loader = crate::MemoryLoader::default()
        .with(
            "a.descent",
            "import \"b.descent\"\nunits nondimensional\nconst x = 1 + y\n",
        )
        .with("b.descent", "const y = 2\n");
    let r = check(Path::new("a.descent"), &loader);
    assert!(r.diagnostics.is_empty(), "{:?}", r.diagnostics);
    let src = "import \"b.descent\"\nconst y = 2\nunits nondimensional\n";
    let loader = crate::MemoryLoader::default()
        .with("a.descent", src)
        .with("b.descent", "const z = 2\n");
    let r = check(Path::new("a.descent"), &loader);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0210");
    assert_eq!(&src[d.primary.span.range()], "units nondimensional");
    assert_eq!(secondaries(&r, d)[0].0, "y");
}

#[test]
fn e0506_free_time_needs_successive_a_search_fits_both() {
    let search = "time = search(5 s .. 20 s)";
    let free = "time = free(guess = 10 s)";
    let with = |time: &str, method: &str| {
        mini_with("time = 10 s", time).replace(
            "minimize effort",
            &format!("minimize effort\n    convexify {method}"),
        )
    };
    let src = with(free, "lossless");
    let r = check_source("t.descent", &src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0506", "{:?}", r.diagnostics);
    assert_eq!(&src[d.primary.span.range()], free);
    assert_eq!(&src[d.secondary[0].span.range()], "convexify lossless");
    // A tf search runs over fixed-tf solves of either method.
    for (time, method) in [
        (search, "lossless"),
        (search, "successive"),
        (search, "auto"),
        (free, "successive"),
        (free, "auto"),
    ] {
        clean(&with(time, method));
    }
    clean(&mini_with("time = 10 s", search));
    clean(&mini_with("time = 10 s", free));
}

#[test]
fn e0201_def_and_model_params_twice() {
    let src = "def f(a, a) = a + 1\nconst x = f(1, 2)\n";
    let r = check_source("t.descent", src);
    let d = &r.diagnostics[0];
    assert_eq!(d.code, "E0201");
    assert_eq!(d.primary.span.start, 9);
    assert_eq!(
        secondaries(&r, d)[0],
        ("a".to_string(), "first defined here".to_string())
    );
    // a model param twice: one E0201, no "not bound" cascade in the mission
    let src = mini_with(
        "param k: scalar = 2",
        "param k: scalar = 2\n    param k: scalar",
    );
    assert_eq!(codes(&src), ["E0201"]);
}

/// Runs `f` on a thread with the default test stack (2 MiB): what must not overflow there
/// cannot overflow the CLI's 8 MiB main thread.
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(f)
        .expect("spawn")
        .join()
        .expect("no stack overflow, no panic")
}

#[test]
fn thousands_of_consts_and_records_in_reverse_order_are_evaluated_without_recursion() {
    let n = 5000;
    let mut src = String::new();
    for i in 0..n {
        src.push_str(&format!("const c{i} = c{} + 1 m\n", i + 1));
    }
    src.push_str(&format!("const c{n} = 1 m\n"));
    for i in 0..n {
        src.push_str(&format!("body B{i} {{ a = B{}.a + c{i} }}\n", i + 1));
    }
    src.push_str(&format!("body B{n} {{ a = 0 m }}\n"));
    src.push_str("const top = B0.a\n");
    let r = on_small_stack(move || check_source("chain.descent", &src));
    assert!(r.diagnostics.is_empty(), "{:?}", r.diagnostics.first());
    // A cycle inside a long chain is still E0213 on one of its members.
    let mut src = String::new();
    for i in 0..n {
        src.push_str(&format!("const c{i} = c{} + 1 m\n", i + 1));
    }
    src.push_str(&format!("const c{n} = c{} + 1 m\n", n - 1));
    let r = on_small_stack(move || check_source("cycle.descent", &src));
    assert!(
        r.diagnostics.iter().any(|d| d.code == "E0213"),
        "{:?}",
        r.diagnostics.first()
    );
}

#[test]
fn a_chain_of_800_defs_is_e0217_not_a_stack_overflow() {
    let n = 800;
    let mut src = String::from("const z = d0(1 m)\n");
    for i in 0..n {
        src.push_str(&format!("def d{i}(x) = d{}(x) + 1 m\n", i + 1));
    }
    src.push_str(&format!("def d{n}(x) = x\n"));
    let r = on_small_stack(move || check_source("defs.descent", &src));
    let codes: Vec<&str> = r.diagnostics.iter().map(|d| d.code).collect();
    assert_eq!(codes, ["E0217"], "reported once: {:?}", r.diagnostics);
    // 100 nested defs are fine.
    let mut src = String::from("const z = d0(1 m)\n");
    for i in 0..100 {
        src.push_str(&format!("def d{i}(x) = d{}(x) + 1 m\n", i + 1));
    }
    src.push_str("def d100(x) = x\n");
    let r = check_source("defs.descent", &src);
    assert!(r.diagnostics.is_empty(), "{:?}", r.diagnostics.first());
}

#[test]
fn an_import_chain_of_6000_files_is_e0217_at_the_limit() {
    let n = 6000;
    let mut loader = crate::MemoryLoader::default();
    for i in 0..n {
        let import = if i + 1 < n {
            format!("import \"f{}.descent\"\n", i + 1)
        } else {
            String::new()
        };
        loader = loader.with(
            format!("f{i}.descent"),
            format!("{import}const k{i} = 1 m\n"),
        );
    }
    let r = on_small_stack(move || check(Path::new("f0.descent"), &loader));
    let d: Vec<_> = r.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0].code, "E0217");
    assert!(d[0].message.contains("64 files"), "{}", d[0].message);
    // The refused import is the one in file 64 (f63), naming f64.
    let file = &r.sources.get(d[0].primary.span.file).name;
    assert_eq!(file, "f63.descent");
    assert_eq!(
        r.sources.files.len(),
        1 + 64,
        "the prelude and 64 files were read"
    );
}

#[test]
fn every_solver_key_check_accepts_the_runtime_accepts_and_the_rest_are_e0211_on_the_key() {
    for (key, kind) in runtime::Settings::keys() {
        let value = match (key, kind) {
            (_, runtime::SettingKind::Flag) => "true",
            (_, runtime::SettingKind::Choice(options)) => options[options.len() - 1],
            (&"time_limit", _) => "5 s",
            (&"max_threads", _) => "0",
            (_, runtime::SettingKind::Integer) => "10",
            (&"max_step_fraction" | &"linesearch_backtrack_step", _) => "0.5",
            _ => "1e-3",
        };
        let src = mini_with(
            "minimize effort",
            &format!("minimize effort\n solver {{ {key} = {value} }}"),
        );
        let p = clean(&src);
        let mut settings = runtime::Settings::default();
        for (k, v) in &p.missions[0].solver.entries {
            settings
                .apply(k, *v)
                .unwrap_or_else(|e| panic!("check accepted `{k} = {value}`, the runtime: {e}"));
        }
    }
    for (key, _) in runtime::FIXED_SETTINGS {
        let src = mini_with(
            "minimize effort",
            &format!("minimize effort\n solver {{ {key} = true }}"),
        );
        first_is(&src, "E0211", key);
    }
    // Out of the runtime's range: E0311 on the value.
    for (key, value) in [
        ("max_iter", "0"),
        ("tol_feas", "-1"),
        ("max_step_fraction", "2"),
    ] {
        let src = mini_with(
            "minimize effort",
            &format!("minimize effort\n solver {{ {key} = {value} }}"),
        );
        first_is(&src, "E0311", value);
    }
}

#[test]
fn the_deepest_lowering_the_limits_allow_fits_a_small_stack() {
    // Each body is a left-leaning chain of 180 additions whose innermost term calls the next
    // def, and the innermost arguments nest 60 brackets: as deep as the parser allows per
    // expression, through as many defs as the lowering limit allows.
    let mut src = String::from("const z = d0(1 m)\n");
    let adds = " + x".repeat(180);
    let open = "(".repeat(60);
    let close = ")".repeat(60);
    for i in 0..8 {
        src.push_str(&format!("def d{i}(x) = d{}({open}x{close}){adds}\n", i + 1));
    }
    src.push_str("def d8(x) = abs(abs(abs(abs(x))))\n");
    let r = on_small_stack(move || check_source("deep.descent", &src));
    let codes: Vec<&str> = r.diagnostics.iter().map(|d| d.code).collect();
    assert_eq!(
        codes,
        ["E0217"],
        "reached the lowering limit, not a parser limit"
    );
}
