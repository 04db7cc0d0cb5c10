//! Every code block of LANGUAGE.md (v1 and the version-2 items of §7, copied into
//! `fixtures/language_*.descent`) must parse, into the tree it says.

use dsl::ast::*;
use dsl::{parse, FileId};

fn fixture(name: &str) -> String {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn parse_ok(name: &str) -> File {
    let src = fixture(name);
    match parse(FileId(0), &src) {
        Ok(f) => f,
        Err(d) => panic!(
            "{name}: {} {} at {:?} ({:?})",
            d.code,
            d.message,
            d.primary.span,
            src.get(d.primary.span.range())
        ),
    }
}

#[test]
fn every_fixture_parses() {
    let dir = format!("{}/tests/fixtures", env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for entry in std::fs::read_dir(dir).expect("fixtures dir") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "descent") {
            let name = path.file_name().and_then(|n| n.to_str()).expect("name");
            parse_ok(name);
            n += 1;
        }
    }
    assert!(n >= 4, "only {n} fixtures");
}

#[test]
fn shape_of_a_file() {
    let f = parse_ok("language_1_shape.descent");
    let kinds: Vec<&str> = f.items.iter().map(|i| i.kind.keyword().as_str()).collect();
    assert_eq!(
        kinds,
        ["import", "units", "const", "body", "vehicle", "model", "def", "mission"]
    );
    // Every end-of-line comment of the block is kept (plus the fixture's header line).
    assert_eq!(f.comments.len(), 6);
}

#[test]
fn point_mass_model() {
    let f = parse_ok("language_4_model.descent");
    let item = &f.items[0];
    assert_eq!(
        item.doc.as_deref(),
        Some("3-DoF point mass with mass depletion (Açıkmeşe & Ploen 2007).")
    );
    let ItemKind::Model { name, stmts } = &item.kind else {
        panic!("{item:?}")
    };
    assert_eq!(name.name, "point_mass");
    let kinds: Vec<&str> = stmts
        .iter()
        .map(|s| match &s.kind {
            ModelStmtKind::Param { .. } => "param",
            ModelStmtKind::State { .. } => "state",
            ModelStmtKind::Control { .. } => "control",
            ModelStmtKind::Let { .. } => "let",
            ModelStmtKind::Der { .. } => "der",
            ModelStmtKind::Output { .. } => "output",
        })
        .collect();
    assert_eq!(
        kinds,
        [
            "param", "param", "state", "state", "state", "control", "let", "der", "der", "der",
            "output", "output"
        ]
    );
}

#[test]
fn fig7_mission() {
    let f = parse_ok("language_5_fig7.descent");
    assert_eq!(f.items.len(), 4);
    let ItemKind::Record { fields, .. } = &f.items[2].kind else {
        panic!()
    };
    assert_eq!(fields.len(), 9);
    assert_eq!(
        f.items[2].doc.as_deref(),
        Some("MSL-class descent stage (Açıkmeşe & Ploen 2007).")
    );
    let ItemKind::Mission { name, stmts } = &f.items[3].kind else {
        panic!()
    };
    assert_eq!(name.name, "Fig7");
    let kinds: Vec<&str> = stmts
        .iter()
        .map(|s| match &s.kind {
            MissionStmtKind::Model { .. } => "model",
            MissionStmtKind::Frame { .. } => "frame",
            MissionStmtKind::Input { .. } => "input",
            MissionStmtKind::Boundary {
                at: BoundaryAt::Initial,
                ..
            } => "initial",
            MissionStmtKind::Boundary { .. } => "final",
            MissionStmtKind::Objective { .. } => "objective",
            MissionStmtKind::SubjectTo { .. } => "subject to",
            MissionStmtKind::Horizon { .. } => "horizon",
            MissionStmtKind::Convexify { .. } => "convexify",
            MissionStmtKind::Solver { .. } => "solver",
            MissionStmtKind::Guess { .. } => "guess",
        })
        .collect();
    assert_eq!(
        kinds,
        [
            "model",
            "frame",
            "input",
            "input",
            "initial",
            "final",
            "objective",
            "subject to",
            "horizon",
            "convexify"
        ]
    );
    for s in stmts {
        if let MissionStmtKind::Boundary { conditions, .. } = &s.kind {
            assert_eq!(conditions.len(), 3);
        }
    }
}

#[test]
fn more_constraint_forms() {
    let f = parse_ok("language_5_constraint_forms.descent");
    let ItemKind::Mission { stmts, .. } = &f.items[0].kind else {
        panic!()
    };
    let MissionStmtKind::SubjectTo { constraints } = &stmts[0].kind else {
        panic!()
    };
    assert_eq!(constraints.len(), 9);
    let during = constraints
        .iter()
        .filter(|c| matches!(c.kind, ConstraintKind::During { .. }))
        .count();
    assert_eq!(during, 2);
}

fn names(path: &DottedName) -> Vec<&str> {
    path.segments.iter().map(|s| s.name.as_str()).collect()
}

fn text(src: &str, span: dsl::Span) -> &str {
    &src[span.range()]
}

#[test]
fn tables() {
    let src = fixture("language_7_tables.descent");
    let f = parse_ok("language_7_tables.descent");
    assert_eq!(f.items.len(), 2);
    assert_eq!(
        f.items[0].doc.as_deref(),
        Some("Titan winds below 200 m (east, north, up).")
    );
    let ItemKind::Table {
        name,
        arg,
        options,
        ty,
        rows,
    } = &f.items[0].kind
    else {
        panic!("{:?}", f.items[0])
    };
    assert_eq!(name.name, "TitanWind");
    assert_eq!(arg.name.name, "h");
    assert_eq!(text(&src, arg.span), "h: m");
    assert_eq!(text(&src, arg.unit.as_ref().unwrap().span), "m");
    assert!(options.is_empty());
    assert_eq!(ty.kind, TypeKind::Vec(3));
    assert_eq!(text(&src, ty.span), "vec3[m/s]");
    assert_eq!(rows.len(), 2);
    assert_eq!(text(&src, rows[1].span), "200 m => [0.3, 1.0, 0]");
    assert_eq!(text(&src, rows[1].key.span), "200 m");
    assert_eq!(text(&src, rows[1].value.span), "[0.3, 1.0, 0]");

    let ItemKind::Table {
        name,
        arg,
        options,
        ty,
        rows,
    } = &f.items[1].kind
    else {
        panic!("{:?}", f.items[1])
    };
    assert_eq!(name.name, "Gusts");
    assert_eq!(text(&src, arg.span), "t: s");
    assert_eq!(options.len(), 1);
    assert_eq!(text(&src, options[0].span), "hold = zero");
    assert_eq!(options[0].name.name, "hold");
    assert!(matches!(&options[0].value.kind, ExprKind::Name(z) if z.name == "zero"));
    assert_eq!(ty.kind, TypeKind::Vec(2));
    let keys: Vec<&str> = rows.iter().map(|r| text(&src, r.key.span)).collect();
    assert_eq!(keys, ["0 s", "5 s"]);
    assert_eq!(text(&src, rows[0].value.span), "[2.0, -1.0]");
}

#[test]
fn simulation_campaign_sweep() {
    let src = fixture("language_7_closed_loop.descent");
    let f = parse_ok("language_7_closed_loop.descent");
    let kinds: Vec<&str> = f.items.iter().map(|i| i.kind.keyword().as_str()).collect();
    assert_eq!(kinds, ["simulation", "campaign", "sweep"]);

    let ItemKind::Simulation { name, stmts } = &f.items[0].kind else {
        panic!()
    };
    assert_eq!(name.name, "Fig7Loop");
    assert_eq!(stmts.len(), 7);
    let SimulationStmtKind::Mission { name } = &stmts[0].kind else {
        panic!("{:?}", stmts[0])
    };
    assert_eq!(name.name, "Fig7");
    let SimulationStmtKind::Truth { model, args } = &stmts[1].kind else {
        panic!("{:?}", stmts[1])
    };
    assert_eq!(model.name, "point_mass");
    assert_eq!(args.len(), 2);
    assert_eq!(text(&src, args[1].span), "alpha = Lander.alpha");
    let SimulationStmtKind::Setting { name, value } = &stmts[2].kind else {
        panic!("{:?}", stmts[2])
    };
    assert_eq!(
        (name.name.as_str(), text(&src, value.span)),
        ("step", "10 ms")
    );
    let SimulationStmtKind::Control { law, fields } = &stmts[3].kind else {
        panic!("{:?}", stmts[3])
    };
    assert_eq!(law.name, "pid");
    let keys: Vec<&str> = fields.iter().map(|f| f.name.name.as_str()).collect();
    assert_eq!(keys, ["rate", "kp", "ki", "kd"]);
    assert_eq!(text(&src, fields[0].value.span), "20 Hz");
    let SimulationStmtKind::Replan { fields } = &stmts[4].kind else {
        panic!("{:?}", stmts[4])
    };
    assert_eq!(text(&src, fields[0].span), "every = 5 s");
    let SimulationStmtKind::Errors { draws } = &stmts[5].kind else {
        panic!("{:?}", stmts[5])
    };
    assert_eq!(draws.len(), 4);
    assert_eq!(names(&draws[0].target), ["thrust_scale"]);
    assert!(draws[0].per.is_none());
    assert_eq!(text(&src, draws[0].dist.span), "normal(1.05, 0.01)");
    assert_eq!(draws[1].per.as_ref().map(|p| p.name.as_str()), Some("step"));
    assert_eq!(
        text(&src, draws[1].span),
        "thrust_noise ~ normal(100 N, 25 N) per step"
    );
    assert_eq!(names(&draws[2].target), ["nav", "r"]);
    assert_eq!(text(&src, draws[2].target.span), "nav.r");
    assert_eq!(draws[3].dist.name.name, "normal");
    assert_eq!(text(&src, draws[3].dist.args[1].span), "0.5 m/s");
    let SimulationStmtKind::Record { entries } = &stmts[6].kind else {
        panic!("{:?}", stmts[6])
    };
    let entry_names: Vec<&str> = entries.iter().map(|e| e.name.name.as_str()).collect();
    assert_eq!(entry_names, ["fuel", "landing_error", "touchdown_speed"]);
    assert!(entries[0].value.is_none());
    assert_eq!(
        text(&src, entries[2].span),
        "touchdown_speed = norm(final(v))"
    );

    let ItemKind::Campaign { name, stmts } = &f.items[1].kind else {
        panic!()
    };
    assert_eq!(name.name, "Fig7Dispersed");
    assert_eq!(stmts.len(), 4);
    assert!(
        matches!(&stmts[0].kind, CampaignStmtKind::Simulation { name } if name.name == "Fig7Loop")
    );
    let settings: Vec<(&str, &str)> = stmts
        .iter()
        .filter_map(|s| match &s.kind {
            CampaignStmtKind::Setting { name, value } => {
                Some((name.name.as_str(), text(&src, value.span)))
            }
            _ => None,
        })
        .collect();
    assert_eq!(settings, [("runs", "500"), ("seed", "1")]);
    let CampaignStmtKind::Disperse { draws } = &stmts[3].kind else {
        panic!("{:?}", stmts[3])
    };
    assert_eq!(names(&draws[0].target), ["r0"]);
    assert_eq!(text(&src, draws[0].dist.args[1].span), "[20, 20, 20] m");
    assert_eq!(names(&draws[1].target), ["Lander", "thrust_min"]);
    assert_eq!(draws[1].dist.name.name, "uniform");
    assert_eq!(text(&src, draws[1].dist.args[0].span), "-5 %");

    let ItemKind::Sweep { name, stmts } = &f.items[2].kind else {
        panic!()
    };
    assert_eq!(name.name, "Fig7Sensitivity");
    assert!(matches!(&stmts[0].kind, SweepStmtKind::Mission { name } if name.name == "Fig7"));
    let SweepStmtKind::Vary { targets, values } = &stmts[2].kind else {
        panic!("{:?}", stmts[2])
    };
    assert_eq!(targets.len(), 1);
    assert_eq!(names(&targets[0]), ["Lander", "thrust_max"]);
    let ExprKind::Vector { elems, unit: None } = &values.kind else {
        panic!("{values:?}")
    };
    assert_eq!(elems.len(), 6);
    assert_eq!(text(&src, elems[0].span), "-10 %");
}
