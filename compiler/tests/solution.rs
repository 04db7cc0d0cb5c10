//! One `Solution` for both methods, through the library facade: the quickstart (lossless) and
//! the planar 6-DoF mission (successive) give trajectories of one schema — `t`, the states, the
//! controls and the node-wise outputs in model order, `name.component` columns — and the
//! numbers in them read back from the CSV exactly.

use compiler::{Solution, SolveError};

fn solve(file: &str, name: &str) -> Solution {
    let program = compiler::check_file(format!("../missions/{file}"))
        .unwrap_or_else(|d| panic!("{file} checks: {d}"));
    let mission = program.mission(name).unwrap_or_else(|d| panic!("{d}"));
    compiler::solve(&mission, &mission.default_inputs(), &Default::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The columns the schema promises, written out from the model's variables.
fn expected_columns(s: &Solution) -> Vec<String> {
    let model = &s.mission_ir().model;
    let mut out = Vec::new();
    let vars = model.states.iter().chain(&model.controls);
    let outputs = model
        .outputs
        .iter()
        .filter(|o| o.kind == compiler::ir::OutputKind::Nodewise);
    for (name, len) in vars
        .map(|v| (&v.name, v.shape.len()))
        .chain(outputs.map(|o| (&o.name, 1)))
    {
        match len {
            1 => out.push(name.clone()),
            3 => out.extend(["x", "y", "z"].map(|c| format!("{name}.{c}"))),
            4 => out.extend(["w", "x", "y", "z"].map(|c| format!("{name}.{c}"))),
            n => panic!("{name}: {n} components"),
        }
    }
    out
}

fn csv(s: &Solution) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut bytes = Vec::new();
    s.trajectory().write_csv(&mut bytes).expect("in memory");
    let text = String::from_utf8(bytes).expect("UTF-8");
    let mut lines = text.lines();
    let header = lines.next().expect("a header");
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("a number")).collect())
        .collect();
    (header.split(',').map(String::from).collect(), rows)
}

#[test]
fn lossless_and_successive_trajectories_share_one_schema() {
    let lossless = solve("quickstart.descent", "Fig7");
    let successive = solve("szmuk2018_6dof.descent", "Planar");
    assert_eq!(lossless.method, runtime::Method::Lossless);
    assert_eq!(successive.method, runtime::Method::Successive);
    for s in [&lossless, &successive] {
        assert!(
            s.is_optimal(),
            "{}: {:?} {:?}",
            s.mission,
            s.status,
            s.diagnostics
        );
        let (header, rows) = csv(s);
        assert_eq!(header[0], "t");
        assert_eq!(header[1..], expected_columns(s)[..], "{}", s.mission);
        assert!(header.iter().any(|c| c == "throttle"), "a node-wise output");
        assert_eq!(rows.len(), s.nodes);
        let t_col = 0;
        let throttle = header.iter().position(|c| c == "throttle").unwrap();
        let thrust = header.iter().position(|c| c == "T.x").unwrap();
        for (k, row) in rows.iter().enumerate() {
            assert_eq!(row.len(), header.len());
            // Shortest round-trip text: the CSV holds the solution's own floats.
            assert_eq!(row[t_col], s.t[k]);
            assert_eq!(&row[thrust..thrust + 3], s.control("T", k).unwrap());
            // The output, `throttle = norm(T)` in the prelude, against the thrust columns.
            let n = row[thrust..thrust + 3]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt();
            assert!((row[throttle] - n).abs() <= 1e-12 * n.max(1.0), "node {k}");
        }
        // Every state at the last node in the report, as in the trajectory.
        let report = s.report();
        let last = s.nodes - 1;
        for v in &s.mission_ir().model.states {
            let reported = match report.final_state.get(&v.name).expect("reported") {
                runtime::FinalValue::Scalar(x) => vec![*x],
                runtime::FinalValue::Vector(x) => x.clone(),
            };
            assert_eq!(reported, s.state(&v.name, last).unwrap());
        }
    }
    // The 6-DoF quaternion is scalar first.
    let (header, _) = csv(&successive);
    assert!(header.windows(4).any(|w| w == ["q.w", "q.x", "q.y", "q.z"]));
}

#[test]
fn the_facade_names_a_missing_mission_and_types_an_infeasible_one() {
    let program = compiler::check_file("../missions/quickstart.descent").expect("checks");
    let missing = program.mission("Fig8").expect_err("no such mission");
    assert_eq!(missing.diagnostics[0].code, "E0218");
    assert!(missing.to_string().contains("Fig7"), "{missing}");
    let bad = compiler::check_source("bad.descent", "mission M { minimize 0 ").expect_err("syntax");
    assert!(bad.diagnostics.iter().any(|d| d.is_error()));
    // A landing too short to brake (tests/ui/solve/too_short.descent): proven infeasible.
    let text = std::fs::read_to_string("../tests/ui/solve/too_short.descent").expect("file");
    let program = compiler::check_source("too_short.descent", &text).expect("checks");
    let mission = program.missions().next().expect("a mission");
    match compiler::solve(&mission, &mission.default_inputs(), &Default::default()) {
        Err(e @ SolveError::Infeasible { .. }) => {
            assert_eq!(e.diagnostics()[0].code, "E0601");
            assert_eq!(
                e.report().map(|r| r.status),
                Some(runtime::ReportStatus::Infeasible)
            );
        }
        other => panic!("{:?}", other.map(|s| s.status)),
    }
}

/// The facade's check runs the analysis `solve` makes before solving (issue 9 item 5): a drag
/// model under `convexify lossless` is E0504 from `check_source`, and a checked program keeps
/// each mission's method, which `convexify auto` decides from the model.
#[test]
fn the_facade_check_reports_pre_solve_errors_and_keeps_the_method() {
    let drag =
        std::fs::read_to_string("../tests/ui/convexity/drag_lossless.descent").expect("file");
    let rejected = compiler::check_source("drag.descent", &drag).expect_err("E0504");
    let codes: Vec<&str> = rejected.diagnostics.iter().map(|d| d.code).collect();
    assert_eq!(codes, ["E0504"]);
    let auto = drag.replace("convexify lossless", "convexify auto");
    let program = compiler::check_source("drag.descent", &auto).expect("checks under auto");
    let mission = program.mission("Drag").expect("Drag");
    assert_eq!(mission.method.method, runtime::Method::Successive);
    assert!(!mission.method.explicit);
    assert!(
        mission.method.reason.contains("E0504"),
        "{}",
        mission.method.reason
    );
    let quickstart = compiler::check_file("../missions/quickstart.descent").expect("checks");
    let fig7 = quickstart.mission("Fig7").expect("Fig7");
    assert_eq!(fig7.method.method, runtime::Method::Lossless);
    assert!(fig7.method.explicit);
}
