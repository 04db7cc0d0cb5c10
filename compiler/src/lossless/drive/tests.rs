use super::testing::{fig7, mission};
use super::*;
use crate::ir::TimeOfFlight;

fn inputs(m: &Mission) -> Vec<Tensor> {
    m.inputs.iter().map(|i| i.value.clone()).collect()
}

#[test]
fn fig7_fixed_78s_reaches_the_independent_fuel() {
    let mut c = fig7();
    c.time = TimeOfFlight::Fixed(78.0);
    let m = mission(&c);
    let s = solve(&m, &inputs(&m), &SolveOptions::default()).expect("solves");
    let fuel = s.outputs.iter().find(|o| o.0 == "fuel").unwrap().1;
    eprintln!("{}", s.summary());
    assert!((fuel - 398.22).abs() / 398.22 < 5e-3, "fuel {fuel}");
}

#[test]
fn refill_changes_values_only_and_matches_a_fresh_build() {
    use crate::lossless::lossless;
    use crate::lossless::lower::{
        fill, fill_into, Approximation, FillArgs, LowerBound, Options, Structure,
    };
    let m = mission(&fig7());
    let lp = lossless(&m).expect("lossless applies");
    let x = inputs(&m);
    let opts = Options {
        scheme: Scheme::Trapezoid,
        scaling: true,
        lower_bound: LowerBound::Taylor,
    };
    let args = |tf: f64, stage: usize| FillArgs {
        tf,
        inputs: &x,
        stage,
        bounds: &[],
        relax_final_mass: false,
        approximation: Approximation::Inner { centre: None },
    };
    let s = Structure::build(&lp, 60, opts, &args(70.0, 0)).unwrap();
    let mut a = fill(&s, &lp, &args(70.0, 0)).unwrap();
    fill_into(&s, &lp, &args(83.5, 0), &mut a).unwrap();
    let fresh = fill(&s, &lp, &args(83.5, 0)).unwrap();
    assert_eq!(a.program.a, fresh.program.a);
    assert_eq!(a.program.b, fresh.program.b);
    assert_eq!(a.program.q, fresh.program.q);
    // A structure built at another tf has the same pattern.
    let s2 = Structure::build(&lp, 60, opts, &args(83.5, 0)).unwrap();
    let other = fill(&s2, &lp, &args(83.5, 0)).unwrap();
    assert_eq!(other.program.a.colptr, a.program.a.colptr);
    assert_eq!(other.program.a.rowval, a.program.a.rowval);
    assert_eq!(other.program.cones, a.program.cones);
    // One emission for structure and first fill gives the same program.
    let (s3, first) = Structure::build_filled(&lp, 60, opts, &args(83.5, 0)).unwrap();
    assert_eq!(
        first.program,
        fill(&s3, &lp, &args(83.5, 0)).unwrap().program
    );
    // And the values did change with tf.
    let before = fill(&s, &lp, &args(70.0, 0)).unwrap();
    assert_ne!(before.program.a.nzval, a.program.a.nzval);
}

#[test]
fn every_row_has_a_name() {
    use crate::lossless::lossless;
    use crate::lossless::lower::{
        fill, row_name, Approximation, FillArgs, LowerBound, Options, Structure,
    };
    let m = mission(&fig7());
    let lp = lossless(&m).unwrap();
    let x = inputs(&m);
    let args = FillArgs {
        tf: 78.0,
        inputs: &x,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation: Approximation::Inner { centre: None },
    };
    let s = Structure::build(
        &lp,
        79,
        Options {
            scheme: Scheme::Trapezoid,
            scaling: true,
            lower_bound: LowerBound::Taylor,
        },
        &args,
    )
    .unwrap();
    let f = fill(&s, &lp, &args).unwrap();
    assert_eq!(f.program.row_origin.len(), f.program.b.len());
    for o in &f.program.row_origin {
        assert!(row_name(&lp, o.tag).is_some(), "{o:?}");
    }
}

#[test]
fn scaling_is_kept_only_if_it_does_not_cost_iterations() {
    let mut c = fig7();
    c.time = TimeOfFlight::Fixed(78.0);
    let m = mission(&c);
    // One solve each (no re-centring): the scaling's effect on one interior-point solve.
    let once = SolveOptions {
        recentre: false,
        ..Default::default()
    };
    let on = solve(&m, &inputs(&m), &once).unwrap();
    let off = solve(
        &m,
        &inputs(&m),
        &SolveOptions {
            scaling: false,
            ..once
        },
    )
    .unwrap();
    // Same optimum either way: without scaling, Clarabel's default tolerances (1e-8 in the
    // program's own units) stop 2.5e-5 of the fuel short, so the unscaled program is solved to
    // 1e-12 for the comparison.
    let mut tight = m.clone();
    tight.solver.entries = ["tol_gap_rel", "tol_gap_abs", "tol_feas"]
        .iter()
        .map(|k| (k.to_string(), 1e-12))
        .collect();
    let exact = solve(
        &tight,
        &inputs(&m),
        &SolveOptions {
            scaling: false,
            ..once
        },
    )
    .unwrap();
    assert!(
        (on.objective[0] - exact.objective[0]).abs() < 1e-6 * on.objective[0],
        "{} vs {}",
        on.objective[0],
        exact.objective[0]
    );
    assert!(
        on.iterations.solver <= off.iterations.solver,
        "{} vs {}",
        on.iterations.solver,
        off.iterations.solver
    );
}
