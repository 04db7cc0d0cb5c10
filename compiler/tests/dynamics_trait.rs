//! Regression guard (a self-value, named so): the SCvx iterates of the 6-DoF mission
//! (szmuk2018_6dof Spatial) bit for bit as they were before the discretizer and the piece
//! tape took the dynamics through `runtime::dynamics::Dynamics` (tape-backed in process,
//! generated code in an emitted crate). The correctness of those iterates is tested elsewhere
//! (successive.rs, against Szmuk & Açıkmeşe 2018); this only says the refactor changed no bit.
//! `DESCENT_BLESS=1` rewrites the file (only for a deliberate change of the numbers).

use compiler::successive::Options;

mod common;
use common::{inputs, load, solve_successive};

const GUARD: &str = "tests/data/scvx/szmuk2018_6dof_spatial.bits";

/// Every iteration's cost, virtual control, steps, σ and merit, then tf and every node's state
/// and control, as f64 bits.
fn iterate_bits() -> String {
    let m = load("szmuk2018_6dof.descent", "Spatial");
    let opts = Options {
        checks: false,
        ..Options::default()
    };
    let s = solve_successive(&m, &inputs(&m), &opts).unwrap_or_else(|d| panic!("{d:#?}"));
    let details = s.successive().expect("a successive solution");
    let hex = |v: f64| format!("{:016x}", v.to_bits());
    let mut out = String::new();
    for r in &details.records {
        let fields = [
            r.cost,
            r.virtual_control,
            r.state_step,
            r.step,
            r.sigma,
            r.merit,
            r.trust_scale,
            r.step_length,
        ];
        let words: Vec<String> = fields.iter().map(|&v| hex(v)).collect();
        out.push_str(&format!(
            "iteration {} {} rejected={} solver={}\n",
            r.iteration,
            words.join(" "),
            r.rejected,
            r.solver_iterations
        ));
    }
    out.push_str(&format!("tf {}\n", hex(s.tf)));
    for (what, v) in [("x", &s.x), ("u", &s.u)] {
        let words: Vec<String> = v.iter().map(|&v| hex(v)).collect();
        out.push_str(&format!("{what} {}\n", words.join(" ")));
    }
    out
}

#[test]
fn six_dof_scvx_iterates_are_unchanged_bit_for_bit() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(GUARD);
    let now = iterate_bits();
    if std::env::var_os("DESCENT_BLESS").is_some() {
        std::fs::write(&path, &now).expect("write the guard");
        return;
    }
    let before =
        std::fs::read_to_string(&path).expect("the guard file (bless with DESCENT_BLESS=1)");
    for (i, (a, b)) in before.lines().zip(now.lines()).enumerate() {
        assert_eq!(a, b, "line {} of {GUARD} differs", i + 1);
    }
    assert_eq!(
        before.lines().count(),
        now.lines().count(),
        "{GUARD}: iteration count"
    );
}
