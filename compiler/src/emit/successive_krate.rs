//! An emitted successive crate's files: `Cargo.toml`, `src/lib.rs`, `README.md`, `tests/solve.rs`
//! and `examples/solve_lines.rs`.
//!
//! `src/lib.rs` holds the pieces the other generators write — the model's and the pieces'
//! dynamics as straight-line Rust (`tape_code`), the formulation as constants
//! (`formulation_code`), the initial reference as functions of the inputs (`reference_code`),
//! the subproblem and runtime's drive over them (`successive_code`) — and, written here, the
//! inversion `descent solve` does after the drive (`compiler::successive::drive::invert`): the
//! final reference as a `Solution` in model order and SI, each objective and scalar output
//! evaluated on it (generated functions, `expr.rs`, equal to the compiler's evaluator), the
//! post-solve checks over runtime's `checks::run` (`checks.rs`' seam, the lossless crate's),
//! and the status decided as in process: `optimal` only when every stage converged at full
//! accuracy and the checks hold.

use std::fmt::Write as _;

use dsl::Diagnostic;
use runtime::foh::Hold;
use runtime::ReportStatus;

use super::expr::{function_on_trajectory, literal, Layout, POINT};
use super::formulation_code::formulation_module;
use super::krate::{cargo_toml_of, field, ident, input_value, inputs_code, list, unit};
use super::lossless::SpanText;
use super::reference_code::reference_module;
use super::successive_code::{solve_module, Wiring};
use super::tape_code::{dynamics_impl, dynamics_module};
use super::{e0701, File, RuntimeDep};
use crate::ir::{At, Grid, Mission, OutputKind, Shape, Tensor, TimeOfFlight, TimePoint};

/// What `descent solve` gave at the file's inputs when the crate was emitted (what its tests
/// expect).
#[derive(Debug, Clone, PartialEq)]
enum Recorded {
    Solved {
        status: ReportStatus,
        tf: f64,
        nodes: usize,
        objective: Vec<f64>,
        violated: Vec<usize>,
        /// Under `time = search(…)`: every tf tried, its status and node count.
        trials: Vec<(f64, ReportStatus, usize)>,
    },
    Infeasible,
    /// The inputs make no subproblem, or the drive failed (the in-process E0603).
    Setup,
}

fn record(mission: &Mission, inputs: &[Tensor]) -> Recorded {
    match crate::solve_ir(mission, inputs, &crate::Options::default()) {
        Ok(s) => Recorded::Solved {
            status: s.status,
            tf: s.tf,
            nodes: s.nodes,
            objective: s.objective,
            violated: s.checks.violated.iter().map(|v| v.constraint).collect(),
            trials: match &s.details {
                crate::solution::Details::Successive(d) => {
                    d.search.iter().map(|t| (t.tf, t.status, t.nodes)).collect()
                }
                _ => Vec::new(),
            },
        },
        Err(crate::SolveError::Infeasible { .. }) => Recorded::Infeasible,
        Err(_) => Recorded::Setup,
    }
}

/// Everything the files are written from.
struct Parts<'a> {
    mission: &'a Mission,
    crate_name: &'a str,
    file_name: &'a str,
    span_text: SpanText<'a>,
    /// The generated modules and the checks' code, in `src/lib.rs`'s order.
    modules: String,
    /// The objectives' and scalar outputs' functions (`mod evaluated`) and their tables.
    evaluated: String,
    n_x: usize,
    n_u: usize,
    nodes: usize,
    free_time: bool,
    hold: Hold,
    /// `time = search(lo .. hi)`: the bracket, s.
    search: Option<(f64, f64)>,
    grid: Grid,
    /// A tf search warm-starts each tf from the nearest converged one (`descent solve`'s
    /// default).
    warm_start: bool,
}

/// The crate of a successive `mission`, or why it cannot be emitted (E0701: a tf search whose
/// rows move with tf at one node count, or what is not generated). The formulation was checked input-independent by the caller.
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
pub(super) fn emit(
    mission: &Mission,
    crate_name: &str,
    file_name: &str,
    runtime: &RuntimeDep,
    span_text: SpanText,
    bench: bool,
) -> Result<Vec<File>, Diagnostic> {
    let search = match mission.horizon.time {
        TimeOfFlight::Search { lo, hi } => Some((lo, hi)),
        _ => None,
    };
    let inputs = crate::lossless::recognize::default_inputs(mission);
    let first = |d: Vec<Diagnostic>| {
        d.into_iter().next().unwrap_or_else(|| {
            e0701(
                mission,
                mission.span,
                "not formulated",
                "the formulation failed".into(),
            )
        })
    };
    let formulated = crate::successive::formulate(mission, &inputs, None).map_err(first)?;
    if let Some((lo, hi)) = search {
        same_at_every_tf(
            mission,
            &inputs,
            &formulated.form,
            &formulated.row_nodes,
            lo,
            hi,
        )?;
    }
    let opts = crate::successive::Options::default();
    let prepared = crate::successive::prepare(mission, &inputs, &opts).map_err(first)?;
    let hold = crate::successive::default_hold(mission);
    let layout = |v: &[runtime::tape::VarLayout]| {
        v.iter()
            .map(|b| (b.name.clone(), b.offset, b.len))
            .collect::<Vec<_>>()
    };
    let wiring = Wiring {
        weights: prepared.subproblem.weights,
        hold,
        scvx: prepared.scvx,
        stage_tolerance: opts.stage_tolerance,
        stage_start: opts.stage_start,
        solver: &mission.solver.entries,
        states: layout(prepared.dynamics.states()),
        controls: layout(prepared.dynamics.controls()),
    };
    let reference = reference_module(
        mission,
        &inputs,
        formulated.nodes,
        formulated.tf,
        "reference",
        "runtime",
    )
    .map_err(|e| {
        e0701(
            mission,
            mission.span,
            "its initial reference is not generated",
            format!(
                "{e} in the initial reference (the end conditions, bounds and `guess` block): an \
                 emitted crate computes it as straight-line Rust, with no interpreter to fall \
                 back on"
            ),
        )
    })?;
    let unsupported = |u: super::lossless::Unsupported| {
        e0701(
            mission,
            u.span,
            "not generated",
            format!(
                "{}: an emitted crate checks and evaluates its solution with the mission's \
                 expressions as straight-line Rust, with no interpreter to fall back on",
                u.what
            ),
        )
    };
    let checks = super::checks::generate(mission, span_text).map_err(unsupported)?;
    let evaluated = evaluated(mission, span_text).map_err(unsupported)?;

    let form = &formulated.form;
    let mut modules = String::new();
    modules.push_str(&dynamics_module(
        &formulated.dynamics,
        "model",
        &format!("The model `{}`'s dynamics.", span_text(mission.model.span)),
    ));
    modules.push('\n');
    modules.push_str(&dynamics_impl("model", "Model", "runtime"));
    modules.push('\n');
    modules.push_str(&dynamics_module(
        form.tape.dynamics().tape(),
        "pieces",
        "The pieces of the constraints SCvx linearizes (their values and Jacobians).",
    ));
    modules.push('\n');
    modules.push_str(&dynamics_impl("pieces", "Pieces", "runtime"));
    modules.push('\n');
    modules.push_str(&formulation_module(
        form,
        &formulated.row_nodes,
        "formulation",
        "runtime",
    ));
    modules.push('\n');
    modules.push_str(&reference);
    modules.push('\n');
    modules.push_str(&solve_module(
        &wiring,
        "scvx",
        "Model",
        "Pieces",
        "formulation",
        "reference",
        "runtime",
    ));
    modules.push('\n');
    modules.push_str(&checks);

    let p = Parts {
        mission,
        crate_name,
        file_name,
        span_text,
        modules,
        evaluated,
        n_x: formulated.dynamics.n_x(),
        n_u: formulated.dynamics.n_u(),
        nodes: formulated.nodes,
        free_time: form.free_time,
        hold,
        search,
        grid: mission.horizon.grid,
        warm_start: opts.search_warm_start,
    };
    let recorded = record(mission, &inputs);
    let mut files = vec![
        File {
            path: "Cargo.toml".into(),
            text: cargo_toml_of(file_name, &mission.name, crate_name, runtime, bench),
        },
        File {
            path: "src/lib.rs".into(),
            text: lib_rs(&p),
        },
        File {
            path: "README.md".into(),
            text: readme(&p),
        },
        File {
            path: "tests/solve.rs".into(),
            text: tests_rs(&p, &recorded),
        },
        File {
            path: "tests/alloc.rs".into(),
            text: alloc_rs(&p),
        },
        File {
            path: "examples/solve_lines.rs".into(),
            text: solve_lines_rs(&p),
        },
    ];
    if bench {
        files.push(File {
            path: "benches/resolve.rs".into(),
            text: bench_rs(&p),
        });
    }
    Ok(files)
}

/// Under `time = search(lo .. hi)` the emitted formulation (constants made at `hi`, each row's
/// nodes a rule of the node count and tf: `formulation_on`) must be the one `descent solve`
/// makes at every tf of the search, which formulates the mission again at each. On a
/// `nodes = N` grid a path constraint whose window has an end in seconds holds at the nodes
/// whose times t = tf·k/(N − 1) fall in it, which move with tf at the one node count: E0701 on
/// that constraint (each tf would need a structure of its own). On a `step` grid each tf of
/// the search (a multiple of the step) has its own node count and its own structure, built at
/// that tf: such a window is placed there. As a guard on anything else that could move, the
/// mission is formulated again at the bottom and the middle of the bracket (on a `step` grid
/// the lowest, middle and highest multiples of the step in it) and compared row by row with
/// the emitted formulation at that node count and tf.
#[allow(clippy::result_large_err)] // Diagnostic is the shared error type
fn same_at_every_tf(
    mission: &Mission,
    inputs: &[Tensor],
    form: &runtime::successive::Formulation,
    rules: &[runtime::successive::RowNodes],
    lo: f64,
    hi: f64,
) -> Result<(), Diagnostic> {
    let moves = |c: &crate::ir::Constraint, why: String| {
        e0701(
            mission,
            c.span,
            "its nodes move with tf",
            format!(
                "{why}; an emitted crate under `time = search(…)` on a `nodes = N` grid keeps one \
                 structure, made at tf = {hi} s, which each tf of the search restarts; a window \
                 in percent of the horizon (`during 90% .. 100%`) is the same nodes at every \
                 tf, and on a `step` grid each tf has its own structure"
            ),
        )
    };
    let grid = mission.horizon.grid;
    let tfs: Vec<f64> = match grid {
        Grid::Nodes(_) => {
            for c in &mission.constraints {
                if let At::Path(w) = c.at {
                    let end = |p: TimePoint| match p {
                        TimePoint::Seconds(s) => (format!("{s} s"), true),
                        TimePoint::Fraction(f) => (format!("{} %", 100.0 * f), false),
                    };
                    let ((a, a_s), (b, b_s)) = (end(w.start), end(w.end));
                    if a_s || b_s {
                        return Err(moves(
                            c,
                            format!(
                                "its window {a} .. {b} has an end in seconds: it holds at other \
                                 nodes at each tf of the search"
                            ),
                        ));
                    }
                }
            }
            vec![lo, 0.5 * (lo + hi)]
        }
        // The multiples of the step runtime's search visits (`runtime::successive::search`).
        Grid::Step(step) => {
            let na = ((lo / step - 1e-9).ceil() as i64).max(1);
            let nb = ((hi / step + 1e-9).floor() as i64).max(na);
            vec![
                na as f64 * step,
                ((na + nb) / 2) as f64 * step,
                nb as f64 * step,
            ]
        }
    };
    let mut fixed = mission.clone();
    for tf in tfs {
        fixed.horizon.time = TimeOfFlight::Fixed(tf);
        let Ok(other) = crate::successive::formulate(&fixed, inputs, None) else {
            return Err(e0701(
                mission,
                mission.horizon.span,
                "not formulated at every tf",
                format!("the mission is not formulated at tf = {tf} s"),
            ));
        };
        let nodes = runtime::lossless::step::node_count(grid, tf);
        let other = &other.form;
        for (i, (a, b)) in form.rows.iter().zip(&other.rows).enumerate() {
            let mut a = a.clone();
            if let Some(rule) = rules.get(i) {
                a.nodes = rule.at(nodes, tf);
            }
            if a != *b {
                let c = mission.constraints.get(a.constraint);
                let Some(c) = c else { continue };
                return Err(moves(
                    c,
                    format!("its rows at tf = {tf} s are not those at {hi} s"),
                ));
            }
        }
        if form.rows.len() != other.rows.len()
            || rules.len() != form.rows.len()
            || form.stages != other.stages
            || form.objective != other.objective
            || other.nodes != nodes
        {
            return Err(e0701(
                mission,
                mission.horizon.span,
                "its formulation moves with tf",
                format!(
                    "the formulation at tf = {tf} s (rows, objectives or nodes) is not the one \
                     at {hi} s on that tf's nodes; an emitted crate's formulation is constants"
                ),
            ));
        }
    }
    Ok(())
}

/// `tests/alloc.rs`: the structure is built once; what a fill and a solve at new inputs still
/// allocate, counted and shown (docs/emit.md, "Successive missions").
/// Code that moves `other` (a copy of the file's `Inputs`) to a nearby input set: the first
/// input's first entry × 1.01.
fn nearby_code(p: &Parts) -> String {
    match p
        .mission
        .inputs
        .first()
        .map(|i| (field(&i.name), i.value.shape))
    {
        Some((f, Shape::Scalar)) => format!("other.{f} *= 1.01;"),
        Some((f, Shape::Vector(_))) => format!("other.{f}[0] *= 1.01;"),
        Some((f, Shape::Matrix(..))) => format!("other.{f}[0][0] *= 1.01;"),
        None => String::new(),
    }
}

/// A closure `&Inputs -> Vec<f64>`: the inputs flat in declaration order (each row-major), as
/// `Inputs::flat` lays them out (for the subproblem's own entry points).
fn flat_closure(p: &Parts) -> String {
    let mut flatten = String::new();
    for i in &p.mission.inputs {
        let f = field(&i.name);
        let _ = write!(
            flatten,
            "{}",
            match i.value.shape {
                Shape::Scalar => format!("p.push(i.{f}); "),
                Shape::Vector(_) => format!("p.extend(i.{f}); "),
                Shape::Matrix(..) => format!("for row in i.{f} {{ p.extend(row); }} "),
            }
        );
    }
    if flatten.is_empty() {
        "|_: &Inputs| Vec::<f64>::new()".to_string()
    } else {
        format!("|i: &Inputs| {{ let mut p: Vec<f64> = Vec::new(); {flatten}p }}")
    }
}

fn alloc_rs(p: &Parts) -> String {
    let counting = super::support::COUNTING_ALLOCATOR;
    let krate = ident(p.crate_name);
    let nearby = nearby_code(p);
    let flat = flat_closure(p);
    format!(
        r#"//! What a solve allocates, counted by a global allocator on this thread. `Solver::new`
//! builds the structure (the subproblem's pattern, cones, emission storage, discretizer
//! workspaces, Clarabel's solver); a solve at new inputs writes values into it, Clarabel's
//! equilibration fixed again from them. An SCvx iteration then allocates what Clarabel's own
//! solve allocates and nothing else (a threaded discretization's spawns apart); what a solve
//! still allocates besides: the initial reference, the loop's records, the post-solve checks
//! and the `Solution`.

use std::alloc::{{GlobalAlloc, Layout, System}};
use std::cell::Cell;

use {krate}::{{Inputs, Solver}};

{counting}
fn counted<T>(f: impl FnOnce() -> T) -> (T, u64) {{
    let before = total();
    let out = f();
    (out, total() - before)
}}

fn total() -> u64 {{
    ALLOCATIONS.with(Cell::get)
}}

#[test]
fn a_solve_at_new_inputs_fills_the_structure_built_once() {{
    let (mut solver, built) = counted(Solver::new);
    assert!(built > 0, "the counter counts: a build allocates");
    // The warm-up: a later lexicographic stage's subproblem is built by the first solve that
    // reaches it.
    let (first, at_first) = counted(|| solver.solve(&Inputs::default()));
    let first = first.expect("a solution at the file's inputs");
    #[allow(unused_mut)]
    let mut other = Inputs::default();
    {nearby}
    let (filled, fill) = counted(|| solver.fill(&other));
    filled.expect("a fill at other inputs");
    assert!(
        fill < built,
        "a fill writes into the structure a build made: {{fill}} allocations vs {{built}}"
    );
    // The node counts whose structures the first solve left kept: `Solver::new`'s and every
    // tf's of a search.
    let mut kept: Vec<usize> = first.search.iter().map(|t| t.nodes).collect();
    kept.extend([{krate}::NODES, first.nodes]);
    let structures = solver.structures_built();
    let (again, at_again) = counted(|| solver.solve(&other));
    let again = again.expect("a solution at other inputs");
    // A solve at new inputs that visits only those node counts builds no structure.
    if again.search.iter().all(|t| kept.contains(&t.nodes)) && kept.contains(&again.nodes) {{
        assert_eq!(
            solver.structures_built(),
            structures,
            "a re-solve on kept node counts builds nothing"
        );
    }}
    let per = |n: u64, s: &{krate}::Solution| n as f64 / f64::from(s.iterations.outer.max(1));
    eprintln!(
        "allocations: build {{built}}; first solve {{at_first}} ({{:.0}} per SCvx iteration); fill at other inputs {{fill}}; solve there {{at_again}} ({{:.0}} per SCvx iteration, {{}} iterations)",
        per(at_first, &first),
        per(at_again, &again),
        again.iterations.outer
    );
    // The same inputs again visit the same node counts (every tf of a search): each one's
    // structure is kept and restarted, none built, and the answer is the one before, bit for
    // bit (a restart writes what a build writes).
    let structures = solver.structures_built();
    let third = solver.solve(&other).expect("a solution at other inputs, again");
    assert_eq!(solver.structures_built(), structures, "no structure built again");
    // Everything but the checks' timings.
    let answer = |s: &{krate}::Solution| {{
        (
            s.status,
            s.tf,
            s.nodes,
            s.objective.clone(),
            s.stages.clone(),
            s.iterations,
            s.x.clone(),
            s.u.clone(),
            s.search.clone(),
            s.checks.max_violation,
        )
    }};
    assert_eq!(answer(&third), answer(&again), "the same answer from the kept structures");
    eprintln!(
        "structures: {{}} built, {{}} kept (node counts)",
        structures,
        solver.kept_structures()
    );
}}

/// An SCvx iteration of the kept subproblem allocates what Clarabel's own solve allocates and
/// nothing else, but a threaded discretization's spawns (runtime's `successive::measure`,
/// every iteration against a bare Clarabel solve of its subproblem): the first stage's
/// subproblem, after a loop at the file's inputs, restarted at other inputs.
#[test]
fn an_scvx_iteration_allocates_only_clarabels_solve() {{
    use runtime::successive::measure;
    let flat = {flat};
    let drive = {krate}::scvx::DRIVE.scvx;
    let mut sp = {krate}::scvx::subproblem(&flat(&Inputs::default())).expect("a subproblem");
    runtime::scvx::run(&mut sp, &drive);
    #[allow(unused_mut)]
    let mut other = Inputs::default();
    {nearby}
    let p = flat(&other);
    let (x, u) = {krate}::reference::initial_reference(&mut {krate}::Model::default(), &p);
    sp.restart(&p, &x, &u, {krate}::formulation::TF).expect("a restart at other inputs");
    let threaded_call = measure::threaded_call_allocations(&sp, total);
    let (outcome, measured) = measure::run(&mut sp, &drive, total);
    eprintln!(
        "SCvx at other inputs ({{:?}}): {{}}; at most {{threaded_call}} allocations per threaded call",
        outcome.status,
        measured.summary()
    );
    if let Err(e) = measured.check(threaded_call) {{
        panic!("{{e}}");
    }}
}}
"#
    )
}

/// `benches/resolve.rs` (`descent emit --bench`) of a successive crate: setup, fill and a whole
/// solve at a new input with criterion, and each SCvx iteration's calls against a bare Clarabel
/// solve of the same subproblem (`runtime::successive::measure` with a clock as its meter).
fn bench_rs(p: &Parts) -> String {
    let krate = ident(p.crate_name);
    let nearby = nearby_code(p);
    let flat = flat_closure(p);
    format!(
        r#"//! The re-solve at a new input against its floor (`descent emit --bench`; docs/performance.md
//! of descent), alternately at the file's inputs and at a nearby set (the first input's first
//! entry × 1.01):
//! - setup, paid once: `Solver::new` (the subproblem's structure, Clarabel's setup);
//! - fill: `Solver::fill` (every stage's subproblem restarted about the initial reference at
//!   the new inputs: values into the kept structure, Clarabel re-equilibrated);
//! - the whole `Solver::solve` at a new input (the SCvx loop of every stage, the inversion,
//!   the post-solve checks);
//! - and, printed, each SCvx iteration of the first stage at the nearby inputs: the time in
//!   the subproblem's calls (re-linearization, emission, Clarabel's solve, the merit's
//!   propagation) against a bare Clarabel solve of the same subproblem, its floor
//!   (`runtime::successive::measure::run` with a clock in nanoseconds as the meter; the bare
//!   solve runs first, on the same data).
//!
//! Run: `cargo bench --bench resolve`.

use std::sync::OnceLock;
use std::time::{{Duration, Instant}};

use criterion::{{criterion_group, criterion_main, Criterion}};
use runtime::successive::measure;
use {krate}::{{Inputs, Solver}};

/// Nanoseconds since the first call: `measure::run`'s meter.
fn clock() -> u64 {{
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_nanos() as u64
}}

fn resolve(c: &mut Criterion) {{
    #[allow(unused_mut)]
    let mut other = Inputs::default();
    {nearby}
    let inputs = [Inputs::default(), other];
    let mut solver = Solver::new();
    solver.solve(&inputs[0]).expect("the file's inputs solve");

    // Each SCvx iteration against its floor.
    let flat = {flat};
    let drive = {krate}::scvx::DRIVE.scvx;
    let mut sp = {krate}::scvx::subproblem(&flat(&inputs[0])).expect("a subproblem");
    runtime::scvx::run(&mut sp, &drive);
    let p = flat(&inputs[1]);
    let (x, u) = {krate}::reference::initial_reference(&mut {krate}::Model::default(), &p);
    sp.restart(&p, &x, &u, {krate}::formulation::TF).expect("a restart at other inputs");
    let (outcome, measured) = measure::run(&mut sp, &drive, clock);
    let solved = measured.iterations.get(1..).unwrap_or(&[]);
    let calls: u64 = solved.iter().map(|it| it.allocations).sum();
    let floor: u64 = solved.iter().map(|it| it.floor).sum();
    eprintln!(
        "SCvx at the nearby inputs ({{:?}}, {{}} iterations): the subproblem's calls {{:.3}} ms an iteration, a bare Clarabel solve of the same subproblem {{:.3}} ms: {{:.3}}x its floor",
        outcome.status,
        solved.len(),
        calls as f64 / solved.len().max(1) as f64 / 1e6,
        floor as f64 / solved.len().max(1) as f64 / 1e6,
        calls as f64 / floor.max(1) as f64
    );

    let mut g = c.benchmark_group("resolve");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.bench_function("setup: Solver::new", |b| b.iter(Solver::new));
    let mut k = 0;
    g.bench_function("fill: Solver::fill at a new input", |b| {{
        b.iter(|| {{
            k ^= 1;
            solver.fill(&inputs[k])
        }})
    }});
    g.bench_function("whole Solver::solve at a new input", |b| {{
        b.iter(|| {{
            k ^= 1;
            solver.solve(&inputs[k]).map(|s| s.iterations.outer)
        }})
    }});
    g.finish();
}}

criterion_group!(benches, resolve);
criterion_main!(benches);
"#
    )
}

/// `mod evaluated` with one function per objective and per scalar output of the model, and
/// the tables `OBJECTIVES` and `OUTPUTS` (evaluated at the last node, as
/// `compiler::solution::evaluate` does).
fn evaluated(ms: &Mission, span_text: SpanText) -> Result<String, super::lossless::Unsupported> {
    let layout = Layout::of(ms);
    let mut functions = Vec::new();
    let mut objectives = String::new();
    for (j, o) in ms.objectives.iter().enumerate() {
        let name = format!("objective{j}");
        let doc = format!("The objective `{}`, SI.", span_text(o.span));
        let f = function_on_trajectory(ms, &layout, &name, &doc, &[o.value]).map_err(|e| {
            super::lossless::Unsupported {
                what: e.what,
                span: o.span,
            }
        })?;
        functions.push(f);
        let _ = writeln!(objectives, "    evaluated::{name},");
    }
    let mut outputs = String::new();
    for (i, o) in ms
        .model
        .outputs
        .iter()
        .enumerate()
        .filter(|(_, o)| o.kind == OutputKind::Scalar)
    {
        let name = format!("output{i}");
        let doc = format!("The model's output `{}` ({}).", o.name, unit(o.dim));
        let f = function_on_trajectory(ms, &layout, &name, &doc, &[o.value]).map_err(|e| {
            super::lossless::Unsupported {
                what: e.what,
                span: o.span,
            }
        })?;
        functions.push(f);
        let _ = writeln!(outputs, "    ({:?}, evaluated::{name}),", o.name);
    }
    let mut s = format!(
        "/// Each lexicographic stage's objective, evaluated on the solved trajectory at its last\n\
         /// node (what `descent solve` reports).\n\
         const OBJECTIVES: &[Leaf] = &[\n{objectives}];\n\n\
         /// The model's scalar outputs, `(name, function)`, SI.\n\
         const OUTPUTS: &[(&str, Leaf)] = &[\n{outputs}];\n\n\
         /// The objectives and outputs as straight-line code (`descent emit`: each equals the\n\
         /// compiler's evaluator, operation for operation).\n\
         #[allow(clippy::approx_constant, clippy::excessive_precision)]\n\
         mod evaluated {{\n    use super::Point;\n\n"
    );
    for f in &functions {
        for line in f.lines() {
            if line.is_empty() {
                s.push('\n');
            } else {
                let _ = writeln!(s, "    {line}");
            }
        }
        s.push('\n');
    }
    s.push_str("}\n");
    Ok(s)
}

fn names(vars: &[crate::ir::Var]) -> String {
    vars.iter()
        .map(|v| v.name.as_str())
        .collect::<Vec<_>>()
        .join("`, `")
}

/// `Solver::solve` at a fixed or free tf: one successive solve from the initial reference.
const SOLVE_FIXED: &str = r#"    /// Solves the mission at `inputs`: runtime's drive of the SCvx subproblem (every
    /// lexicographic stage), then the inversion `descent solve` does — the final reference in
    /// model order and SI, the objectives and outputs on it, runtime's post-solve checks —
    /// and the status as `descent solve` decides it.
    pub fn solve(&mut self, inputs: &Inputs) -> Result<Solution, Error> {
        let p = inputs.flat()?;
        let s = self.solve_at(&p, formulation::TF, None)?;
        if s.status == ReportStatus::Infeasible {
            return Err(Error::Infeasible { tf: s.tf });
        }
        Ok(s)
    }
"#;

/// `Solver::solve` under `time = search(…)`: runtime's tf search over fixed-tf solves, each a
/// restart of the kept structure.
const SOLVE_SEARCH: &str = r#"    /// Solves the mission at `inputs` as `descent solve` does under `time = search(…)`:
    /// runtime's golden-section search on tf over [`TF_SEARCH`]
    /// (`runtime::successive::search`, the code `descent solve` runs), each tf one successive
    /// solve at that fixed tf (every stage, the inversion and the checks, as a fixed-tf crate's
    /// solve) in the kept structure, after the first warm-started from the nearest converged
    /// tf's trajectory. The result is the best tf's solution with every tf tried in
    /// [`Solution::search`]; when no tf gave an answer, the one that violates the least (its
    /// status says it is not `optimal`), or `Error::Infeasible` when every tf was proven
    /// infeasible.
    pub fn solve(&mut self, inputs: &Inputs) -> Result<Solution, Error> {
        use runtime::successive::search::{
            search, NoAnswer, Pick, SearchFailure, SearchSettings, Start,
        };
        let p = inputs.flat()?;
        let settings = SearchSettings {
            lo: TF_SEARCH.0,
            hi: TF_SEARCH.1,
            grid: TF_GRID,
            sign: SEARCH_SIGN,
            warm_start: SEARCH_WARM_START,
        };
        let searched = search(&settings, nodes_at, None, |tf, _, start: Option<Start>| {
            let from = start.as_ref().map(|s| (&s.x[..], &s.u[..]));
            match self.solve_at(&p, tf, from) {
                Ok(s) => Ok(s),
                Err(Error::Setup(m)) => Err(NoAnswer::Setup(Error::Setup(m))),
                Err(e) => Err(NoAnswer::Fatal(e)),
            }
        });
        let searched = match searched {
            Ok(s) => s,
            Err(SearchFailure::Fatal(e) | SearchFailure::Setup(e)) => return Err(e),
            Err(SearchFailure::BadBracket(m)) => {
                return Err(Error::Setup(format!("the tf search cannot run: bad bracket {m}")))
            }
            Err(SearchFailure::NothingTried) => {
                return Err(Error::Setup("the tf search tried no tf".into()))
            }
        };
        if searched.pick == Pick::AllInfeasible {
            return Err(Error::Infeasible {
                tf: searched.solution.tf,
            });
        }
        let mut s = searched.solution;
        s.iterations = searched.iterations;
        s.search = searched.trials;
        Ok(s)
    }
"#;

fn lib_rs(p: &Parts) -> String {
    let ms = p.mission;
    let mut s = format!(
        "//! A standalone solver of the mission `{mission}` of {file}, emitted by `descent emit`\n\
         //! (emit again rather than edit).\n",
        mission = ms.name,
        file = p.file_name
    );
    if let Some(doc) = &ms.doc {
        s.push_str("//!\n");
        for line in doc.lines() {
            let _ = writeln!(s, "//! {}", line.trim_end());
        }
    }
    s.push_str(
        "//!\n\
         //! Successive convexification (Szmuk & Açıkmeşe 2018; Malyuta et al. 2022): the model's\n\
         //! dynamics and the linearized constraints' pieces are straight-line Rust with sparse\n\
         //! Jacobians here (`mod model`, `mod pieces`), the formulation is constants (`mod\n\
         //! formulation`), the initial reference a function of the inputs (`mod reference`), and\n\
         //! `descent-runtime`'s SCvx subproblem and drive (the code `descent solve` runs: every\n\
         //! lexicographic stage's loop, Clarabel for each convex subproblem) iterate them\n\
         //! (`mod scvx`). [`Solver::solve`] then checks the solution with runtime's post-solve\n\
         //! checks, which decide the status as in `descent solve`.\n\n",
    );
    s.push_str(
        "use runtime::checks::{self, CheckOptions, CheckTemplate, Checkable, Checks};\n\
         #[allow(unused_imports)] // which of these a mission's constraints name varies\n\
         use runtime::lossless::rows::{At, Relation, Side};\n\
         #[allow(unused_imports)]\n\
         use runtime::lossless::step::{TimePoint, Window};\n\
         use runtime::scvx::ScvxStatus;\n\
         use runtime::successive::report_status;\n\
         use runtime::{Iterations, ReportStatus};\n\n",
    );
    s.push_str(POINT);
    s.push('\n');
    let n_p: usize = ms.inputs.iter().map(|i| i.value.shape.len()).sum();
    let check_hold = match p.hold {
        Hold::FirstOrder => "runtime::Hold::Foh",
        Hold::ZeroOrder => "runtime::Hold::Zoh",
    };
    let _ = write!(
        s,
        r#"/// Entries of the model's states (`{states}`), flat, in declaration order.
pub const N_X: usize = {n_x};
/// Entries of the model's controls (`{controls}`), flat, in declaration order.
pub const N_U: usize = {n_u};
/// Entries of the inputs, flat in declaration order (the generated functions' `p`).
pub const N_P: usize = {n_p};
/// {nodes_doc}
pub const NODES: usize = {nodes};
/// {grid_doc}
pub const GRID: runtime::lossless::step::Grid = {grid};
/// tf is an unknown of the problem (`time = free`), else fixed.
pub const FREE_TIME: bool = {free_time};

/// The post-solve checks' propagation, as `descent solve` runs it: the controls held as the
/// discretization held them, at least 40 RK4 steps per interval (`runtime::propagate`
/// controls the step size to its tolerance above that floor).
const CHECK_OPTIONS: CheckOptions = CheckOptions {{
    hold: {check_hold},
    substeps: 40,
}};

/// The constraints (indices into [`CONSTRAINTS`]) that read at the first node only what
/// `initial` fixes: one violated there makes the status `infeasible`, as in `descent solve`.
const DECIDED_AT_START: &[usize] = &{decided:?};

/// A generated function: writes its expression's entries at a point.
type Leaf = fn(&Point<'_>, &mut [f64]);

"#,
        states = names(&ms.model.states),
        controls = names(&ms.model.controls),
        n_x = p.n_x,
        n_u = p.n_u,
        nodes = p.nodes,
        nodes_doc = match p.grid {
            Grid::Nodes(_) => "Nodes of the grid.",
            Grid::Step(_) => "Nodes at the formulation's tf (the grid's at any tf: [`nodes_at`]).",
        },
        grid_doc = match p.grid {
            Grid::Nodes(_) => "The grid: `nodes = N`, the same node count at every tf.",
            Grid::Step(_) => "The grid: `step = h`, N = round(tf / h) + 1 nodes at each tf.",
        },
        grid = match p.grid {
            Grid::Nodes(n) => format!("runtime::lossless::step::Grid::Nodes({n})"),
            Grid::Step(h) => format!("runtime::lossless::step::Grid::Step({})", literal(h)),
        },
        free_time = p.free_time,
        decided = crate::successive::diagnose::decided_at_start(ms),
    );
    s.push_str(&inputs_code(ms, p.file_name, p.span_text));
    s.push('\n');
    if let Some((lo, hi)) = p.search {
        let sign = match ms.objectives.first() {
            Some(o) if o.sense == crate::ir::Sense::Maximize => -1.0,
            _ => 1.0,
        };
        let _ = write!(
            s,
            "/// `time = search({lo} s .. {hi} s)`: the bracket of the tf search, s.\n\
             pub const TF_SEARCH: (f64, f64) = ({lo:?}, {hi:?});\n\
             /// {grid_doc}\n\
             const TF_GRID: runtime::successive::search::TfGrid = {tf_grid};\n\
             /// +1: the search minimizes the first objective; −1: maximizes it.\n\
             const SEARCH_SIGN: f64 = {sign:?};\n\
             /// Each tf after the first starts from the nearest converged tf's trajectory.\n\
             const SEARCH_WARM_START: bool = {warm};\n\n",
            warm = p.warm_start,
            grid_doc = match p.grid {
                Grid::Nodes(_) => "The search moves tf over the reals (`nodes = N`).",
                Grid::Step(_) =>
                    "The search moves tf on the multiples of the step, each its own node count.",
            },
            tf_grid = match p.grid {
                Grid::Nodes(_) => "runtime::successive::search::TfGrid::Continuous".to_string(),
                Grid::Step(h) =>
                    format!("runtime::successive::search::TfGrid::Step({})", literal(h)),
            },
        );
    }
    let solve = if p.search.is_some() {
        SOLVE_SEARCH
    } else {
        SOLVE_FIXED
    };
    s.push_str(&SOLVER.replace("__SOLVE__\n", solve));
    s.push('\n');
    s.push_str(&p.evaluated);
    s.push('\n');
    s.push_str(&p.modules);
    s
}

/// The mission-independent part of `src/lib.rs`: the errors, the solution and the solver (the
/// drive, then the inversion `compiler::successive::drive::invert` does in process).
const SOLVER: &str = r#"/// Why a solve gave no solution.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// An input is not a finite number (`index` counts its entries, row-major).
    Input {
        name: &'static str,
        index: usize,
        value: f64,
    },
    /// The SCvx subproblem could not be set up or solved at these inputs (`descent solve`'s
    /// E0603): the runtime's message.
    Setup(String),
    /// Proven infeasible (`descent solve`'s E0601): the subproblem without virtual control is
    /// the mission's own problem at the nodes (affine dynamics, fixed tf, convex constraints),
    /// and Clarabel's certificate of its infeasibility was checked independently of the solver.
    Infeasible { tf: f64 },
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Input { name, index, value } => {
                write!(f, "input `{name}` entry {index} is {value}, not a finite number")
            }
            Error::Setup(m) => write!(f, "the SCvx subproblem could not be set up: {m}"),
            Error::Infeasible { tf } => write!(f, "proven infeasible (tf = {tf} s)"),
        }
    }
}

impl std::error::Error for Error {}

/// One lexicographic stage of a solve: runtime's, the one `descent solve` reports.
pub use runtime::Stage;

/// A solution in SI: the fields of `descent solve --json` and its trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// What the solve established, as `descent solve` decides it: `optimal` only when every
    /// stage's SCvx loop converged, Clarabel solved the last subproblem to full accuracy and
    /// the post-solve [`checks`](Solution::checks) hold — the user's constraints at the nodes
    /// in physical units, the model's `der` equations propagated by RK4 from every node under
    /// the controls as the discretization held them. Converged but not all of that:
    /// `inaccurate` ([`Solution::violations`] says why); `max_iterations` or `failed` when a
    /// loop did not converge.
    pub status: ReportStatus,
    /// How the drive ended: the worst of the stages' statuses.
    pub scvx: ScvxStatus,
    /// Time of flight, s.
    pub tf: f64,
    pub nodes: usize,
    /// Each lexicographic stage's objective on the solution (SI).
    pub objective: Vec<f64>,
    /// Every stage that ran, in order (one for a single objective).
    pub stages: Vec<Stage>,
    /// The model's scalar outputs, SI, in declaration order.
    pub outputs: Vec<(&'static str, f64)>,
    /// Node times, s.
    pub t: Vec<f64>,
    /// The model's states at every node, node-major ([`N_X`] per node, declaration order).
    pub x: Vec<f64>,
    /// The model's controls at every node, node-major ([`N_U`] per node).
    pub u: Vec<f64>,
    /// Clarabel iterations over every subproblem, and SCvx iterations over every stage.
    pub iterations: Iterations,
    /// The post-solve checks (`runtime::checks`, the code `descent solve` runs): violated
    /// constraints index [`CONSTRAINTS`]; `max_violation` and `dynamics_residual` are the
    /// report's `max_violation`.
    pub checks: Checks,
    /// Under `time = search(…)`, every tf the search tried in evaluation order (tf, nodes,
    /// status, first objective, iterations, warm start: `descent solve --json`'s `"search"`);
    /// the fields above are the chosen tf's, but `iterations`, which sums every tf's. Empty
    /// without a search.
    pub search: Vec<runtime::successive::search::TfTrial>,
}

/// What the tf search reads of a fixed-tf solve.
impl runtime::successive::search::FixedTfSolution for Solution {
    fn status(&self) -> ReportStatus {
        self.status
    }
    fn first_objective(&self) -> Option<f64> {
        self.stages.first().map(|st| st.objective)
    }
    fn iterations(&self) -> Iterations {
        self.iterations
    }
    fn nodes(&self) -> usize {
        self.nodes
    }
    fn states(&self) -> &[f64] {
        &self.x
    }
    fn controls(&self) -> &[f64] {
        &self.u
    }
    fn violation(&self) -> f64 {
        self.checks
            .max_violation_relative
            .max(self.checks.dynamics_relative)
    }
}

impl Solution {
    /// Why the status is not `optimal`, one line each (empty when it is): each violated
    /// constraint by its span text with its worst violation (SI), node and nodes, the
    /// dynamics' residual, a loop that did not converge.
    pub fn violations(&self) -> Vec<String> {
        let mut out = Vec::new();
        for v in &self.checks.violated {
            out.push(format!(
                "{}: violated at node(s) {:?} by up to {:.4e} (SI) at node {}, {:.1e} of its magnitude",
                CONSTRAINTS.get(v.constraint).copied().unwrap_or("a constraint"),
                v.nodes,
                v.worst,
                v.worst_node,
                v.worst_relative
            ));
        }
        if !self.checks.dynamics_hold() {
            out.push(format!(
                "the model's `der` equations, propagated from each node, miss the next one by up to {:.1e} of a state's magnitude (node {})",
                self.checks.dynamics_relative,
                self.checks.dynamics_worst.map_or(0, |w| w.1)
            ));
        }
        if self.scvx != ScvxStatus::Converged {
            out.push(format!("the SCvx loop did not converge: {}", self.scvx));
        } else if out.is_empty() && self.status != ReportStatus::Optimal {
            out.push("Clarabel reached only its reduced tolerances on the last subproblem".into());
        }
        out
    }
}

/// The solver: the settings `descent solve` uses, the checks' template and every stage's SCvx
/// subproblem, built once per node count (`Solver::new`, at the file's inputs; a node count a
/// `step` grid's tf search reaches first, at that solve's) and restarted about each solve's
/// initial reference (values only: the structure and Clarabel's solver are kept).
pub struct Solver {
    checks: CheckTemplate,
    /// The kept subproblems of the node counts solved last, most recently used first (at
    /// most `keep`); empty when the file's inputs make no subproblem and nothing was solved.
    kept: Vec<scvx::Kept>,
    keep: usize,
    /// Structures built since `Solver::new` (its own included).
    built: usize,
}

/// How many node counts' subproblem structures (every stage's, with their Clarabel solvers) a
/// [`Solver`] keeps by default, the least recently used dropped beyond it
/// ([`Solver::keep_structures`]). One grid node count without a tf search on a `step` grid;
/// under one, each tf has its own and a search visits about ten, which re-solves at nearby
/// inputs visit again. A restart fixes the structure's scaling and Clarabel's equilibration
/// from its own data, so which structures are kept never changes an answer.
pub const KEPT_NODE_COUNTS: usize = 32;

impl Default for Solver {
    fn default() -> Solver {
        Solver::new()
    }
}


impl Solver {
    /// Builds the first lexicographic stage's SCvx subproblem (its sparsity, cones, row
    /// factors and Clarabel's setup) about the initial reference at the file's inputs.
    pub fn new() -> Solver {
        // One spare slot: a build inserts before the least recently used is dropped.
        let mut kept = Vec::with_capacity(KEPT_NODE_COUNTS + 1);
        kept.extend(
            Inputs::default()
                .flat()
                .ok()
                .and_then(|p| scvx::Kept::new(&p).ok()),
        );
        Solver {
            checks: check_template(),
            built: kept.len(),
            kept,
            keep: KEPT_NODE_COUNTS,
        }
    }

    /// Keeps the subproblem structures of the `n` node counts solved last (at least one),
    /// dropping the least recently used beyond that ([`KEPT_NODE_COUNTS`] by default).
    pub fn keep_structures(&mut self, n: usize) {
        self.keep = n.max(1);
        self.kept.truncate(self.keep);
        self.kept
            .reserve_exact((self.keep + 1).saturating_sub(self.kept.len()));
    }

    /// How many node counts' subproblem structures are kept now.
    pub fn kept_structures(&self) -> usize {
        self.kept.len()
    }

    /// How many first-stage subproblem structures this solver has built (`Solver::new`'s
    /// included): a solve that only visits kept node counts builds none.
    pub fn structures_built(&self) -> usize {
        self.built
    }

    /// The fill alone, the first part of [`Solver::solve`]: every kept subproblem starts again
    /// about the initial reference at `inputs` (the program a build about it makes, written
    /// into the kept structure and Clarabel's solver). For timing or counting the fill apart
    /// from the SCvx loop; `solve` does it itself.
    pub fn fill(&mut self, inputs: &Inputs) -> Result<(), Error> {
        let p = inputs.flat()?;
        restarted(&mut self.kept, self.keep, &mut self.built, &p, formulation::TF, None)
            .map(|_| ())
    }

__SOLVE__
    /// One successive solve at the time of flight `tf` (the fixed or guessed tf, or one tf of
    /// a search) from `start` (states and controls at every node; `None`: the initial
    /// reference at `tf`): runtime's drive of the SCvx subproblem (every lexicographic stage),
    /// then the inversion `descent solve` does — the final reference in model order and SI,
    /// the objectives and outputs on it, runtime's post-solve checks — and the status as
    /// `descent solve` decides it (`infeasible` when the drive proved it).
    fn solve_at(
        &mut self,
        p: &[f64],
        tf: f64,
        start: Option<(&[f64], &[f64])>,
    ) -> Result<Solution, Error> {
        let kept = restarted(&mut self.kept, self.keep, &mut self.built, p, tf, start)?;
        let driven = kept.drive().map_err(Error::Setup)?;
        let sp = kept.last();
        let tf = sp.sigma;
        let t = sp.times();
        let on = OnTrajectory {
            p,
            template: &self.checks,
            trajectory: checks::Trajectory {
                t: &t,
                tf,
                x: &sp.x,
                u: &sp.u,
            },
        };
        let checks = checks::run(&on, &CHECK_OPTIONS);
        let nodes = t.len();
        let last = nodes.saturating_sub(1);
        let (Some(first), Some(end)) = (node(&t, &sp.x, &sp.u, 0), node(&t, &sp.x, &sp.u, last))
        else {
            return Err(Error::Setup("the solution has no nodes".into()));
        };
        let at = Point {
            now: end,
            first,
            last: end,
            p,
            tf,
            k: last,
            all: Trajectory {
                s: &sp.x,
                c: &sp.u,
                t: &t,
            },
        };
        let scalar = |f: Leaf| {
            let mut out = [f64::NAN];
            f(&at, &mut out);
            out[0]
        };
        let inaccurate = sp.reference_solver_status.is_some_and(|s| s.is_inaccurate());
        // A constraint violated at t = 0 that reads only what `initial` fixes: infeasible,
        // whatever the loop did (`descent solve`'s E0601 at the start).
        let at_start = checks.violated.iter().any(|v| {
            v.nodes.first() == Some(&0) && DECIDED_AT_START.contains(&v.constraint)
        });
        let status = if driven.proof.is_some() || at_start {
            ReportStatus::Infeasible
        } else {
            report_status(&driven.status, inaccurate || !checks.holds())
        };
        let stages = driven.runs.iter().map(Stage::from).collect();
        Ok(Solution {
            status,
            scvx: driven.status.clone(),
            tf,
            nodes,
            objective: OBJECTIVES.iter().map(|&f| scalar(f)).collect(),
            stages,
            outputs: OUTPUTS.iter().map(|&(n, f)| (n, scalar(f))).collect(),
            iterations: Iterations {
                solver: driven.runs.iter().map(|s| s.solver_iterations).sum(),
                outer: driven.runs.iter().map(|s| s.records.len() as u32).sum(),
            },
            t: t.clone(),
            x: sp.x.clone(),
            u: sp.u.clone(),
            checks,
            search: Vec::new(),
        })
    }
}

/// The kept subproblems of the node count at `tf` ([`nodes_at`]) restarted at inputs `p` and
/// tf `tf` from `start` (the initial reference at `tf` when `None`), moved first; when none
/// is kept, built there (what `descent solve` builds at that tf) and kept first, the least
/// recently used dropped beyond `keep` (`built` counts it).
fn restarted<'a>(
    kept: &'a mut Vec<scvx::Kept>,
    keep: usize,
    built: &mut usize,
    p: &[f64],
    tf: f64,
    start: Option<(&[f64], &[f64])>,
) -> Result<&'a mut scvx::Kept, Error> {
    let nodes = nodes_at(tf);
    match kept.iter().position(|k| k.fits(nodes, tf)) {
        Some(i) => {
            // Most recently used first (in place: no allocation).
            kept[..=i].rotate_right(1);
            kept[0].restart_at(p, tf, start).map_err(Error::Setup)?;
        }
        None => {
            let k = scvx::Kept::new_on(p, nodes, tf, start).map_err(Error::Setup)?;
            kept.insert(0, k);
            kept.truncate(keep.max(1));
            *built += 1;
        }
    }
    kept.first_mut()
        .ok_or_else(|| Error::Setup("internal: no subproblem kept".into()))
}

/// The node count at the time of flight `tf` (s): the grid's ([`GRID`]), as `descent solve`
/// counts it.
pub fn nodes_at(tf: f64) -> usize {
    runtime::lossless::step::node_count(GRID, tf)
}

/// Node `k` of a solved trajectory as the generated functions read it.
fn node<'a>(t: &[f64], x: &'a [f64], u: &'a [f64], k: usize) -> Option<Node<'a>> {
    Some(Node {
        s: x.get(k * N_X..(k + 1) * N_X)?,
        c: u.get(k * N_U..(k + 1) * N_U)?,
        t: *t.get(k)?,
    })
}
"#;

fn readme(p: &Parts) -> String {
    let ms = p.mission;
    let mut s = format!(
        "# {name}\n\nA standalone solver of the mission `{mission}` of `{file}`, emitted by `descent emit`\n(emit again rather than edit). It depends on `descent-runtime` and `clarabel` only: no\nparser, checker, compiler or tape interpreter at run time.\n\n",
        name = p.crate_name,
        mission = ms.name,
        file = p.file_name
    );
    if let Some(doc) = &ms.doc {
        let _ = writeln!(s, "{}\n", doc.trim());
    }
    s.push_str("## What it solves\n\n");
    let _ = writeln!(s, "- model: `{}`", (p.span_text)(ms.model.span));
    for o in &ms.objectives {
        let _ = writeln!(s, "- objective: `{}`", (p.span_text)(o.span));
    }
    for c in &ms.constraints {
        let _ = writeln!(s, "- constraint: `{}`", (p.span_text)(c.span));
    }
    let time = match ms.horizon.time {
        TimeOfFlight::Fixed(tf) => format!("fixed at {tf} s"),
        TimeOfFlight::Search { lo, hi } => format!("searched in [{lo} s, {hi} s]"),
        TimeOfFlight::Free { guess, .. } => format!("free (time dilation, guess {guess} s)"),
    };
    let _ = writeln!(
        s,
        "\nBy successive convexification (Szmuk & Açıkmeşe 2018; Malyuta et al. 2022): the time of\n\
         flight {time}, {nodes}. The model's dynamics and their Jacobians are straight-line\n\
         Rust, generated from the compiler's tape; each solve is `descent-runtime`'s SCvx drive (the\n\
         code `descent solve` runs) from the initial reference at the inputs, every lexicographic\n\
         stage, a Clarabel solve per iteration.\n\n\
         After the drive, `descent-runtime`'s post-solve checks (the ones `descent solve` runs)\n\
         decide the status: the constraints at the nodes in physical units, and the model's `der`\n\
         equations propagated by RK4 from every node. `optimal` only when every stage converged\n\
         and the checks hold; else `inaccurate`, `max_iterations` or `failed`, and\n\
         `Solution::violations()` says why.\n",
        nodes = match (p.grid, p.search) {
            (Grid::Step(h), Some(_)) => format!(
                "on a `step = {h} s` grid: round(tf / {h} s) + 1 nodes at each tf of the search, each\n\
                 node count its own subproblem structure, built the first time a search reaches it\n\
                 and kept ({} at the top of the bracket)",
                p.nodes
            ),
            _ => format!("{} nodes", p.nodes),
        }
    );
    s.push_str("## Inputs (SI)\n\n| field | unit | default |\n|---|---|---|\n");
    for input in &ms.inputs {
        let _ = writeln!(
            s,
            "| `{}` | {} | `{}` |",
            field(&input.name),
            unit(input.dim),
            input_value(input.value.shape, &input.value.data).replace("_f64", "")
        );
    }
    if ms.inputs.is_empty() {
        s.push_str("| (none) | | |\n");
    }
    let krate = ident(p.crate_name);
    let _ = writeln!(
        s,
        "\n## Use\n\n```rust\nlet mut solver = {krate}::Solver::new();\nlet inputs = {krate}::Inputs::default(); // the file's values; set fields to change them\nmatch solver.solve(&inputs) {{\n    Ok(s) => println!(\"{{:?}}: tf {{}} s, objective {{:?}}\", s.status, s.tf, s.objective),\n    Err(e) => eprintln!(\"no solution: {{e}}\"),\n}}\n```\n\n\
         `Solution` holds the status, tf, each stage's objective and its SCvx loop, the model's\n\
         scalar outputs, the trajectory (`t`, states `x` and controls `u` node-major, in the\n\
         model's declaration order, SI), the iterations and the post-solve checks (their\n\
         `max_violation` and `dynamics_residual` are `descent solve --json`'s `max_violation`).\n\
         `Error` says why there is no solution: an input that is not a finite number, a\n\
         subproblem that cannot be set up at the inputs, or a proof of infeasibility.\n\n\
         `cargo test` checks the solve at the file's inputs against `descent solve`'s answer\n\
         recorded at emit time.\n"
    );
    s
}

fn tests_rs(p: &Parts, recorded: &Recorded) -> String {
    let krate = ident(p.crate_name);
    let mut s = format!(
        "//! The emitted solver at the file's inputs against what `descent solve` (the compiler's\n\
         //! in-process solve, which runs the tapes where this crate runs generated code) gave when\n\
         //! the crate was emitted, and its bad-input path.\n\n\
         #[allow(unused_imports)]\n\
         use {krate}::{{Error, Inputs, Solver}};\n\n"
    );
    match recorded {
        Recorded::Solved {
            status,
            tf,
            nodes,
            objective,
            violated,
            trials,
        } => {
            let word = format!("{status:?}");
            // Under a tf search: every tf tried, in order, with its status (the same solve).
            let search = if trials.is_empty() {
                String::new()
            } else {
                let tfs: Vec<f64> = trials.iter().map(|t| t.0).collect();
                let nodes = trials
                    .iter()
                    .map(|t| t.2.to_string())
                    .collect::<Vec<_>>()
                    .join(", ");
                let statuses = trials
                    .iter()
                    .map(|t| format!("runtime::ReportStatus::{:?}", t.1))
                    .collect::<Vec<_>>()
                    .join(", ");
                format!(
                    "    // The tf search: `descent solve` tried these {n} tf in this order (the golden\n    // section compares objectives, equal here to rounding), each with this status\n    // and node count.\n    let tf = [{tfs}];\n    let status = [{statuses}];\n    let nodes = [{nodes}];\n    assert_eq!(s.search.len(), tf.len(), \"{{:#?}}\", s.search);\n    for (i, t) in s.search.iter().enumerate() {{\n        assert!((t.tf - tf[i]).abs() <= 1e-8 * tf[i], \"trial {{i}}: tf {{}} vs {{}}\", t.tf, tf[i]);\n        assert_eq!(t.status, status[i], \"trial {{i}} at tf {{}}\", t.tf);\n        assert_eq!(t.nodes, nodes[i], \"trial {{i}} at tf {{}}\", t.tf);\n        assert_eq!(t.warm, status[..i].contains(&runtime::ReportStatus::Optimal));\n    }}\n    let outer: u32 = s.search.iter().map(|t| t.iterations.outer).sum();\n    assert_eq!(s.iterations.outer, outer, \"the iterations of every tf\");\n",
                    n = trials.len(),
                    tfs = list(&tfs),
                )
            };
            let _ = writeln!(
                s,
                "#[test]\nfn solves_the_files_inputs_as_descent_solve_did() {{\n    let s = Solver::new().solve(&Inputs::default()).expect(\"a solution\");\n    // `descent solve` at emit: {lower}, tf {tf} s, {nodes} nodes, objective {objective:?},\n    // constraints violated {violated:?} (indices into `CONSTRAINTS`). The same drive on the\n    // same subproblem, the dynamics generated from the same tape (equal to rounding): 1e-8\n    // relative (the equivalence harness's tolerance).\n    let why = s.violations();\n    assert_eq!(s.status, runtime::ReportStatus::{word}, \"{{why:#?}}\");\n    assert_eq!(s.nodes, {nodes});\n    assert!((s.tf - {tf_lit}).abs() <= 1e-8 * {tf_lit}.abs().max(1.0), \"tf {{}}\", s.tf);\n    let want = [{want}];\n    assert_eq!(s.objective.len(), want.len());\n    for (got, want) in s.objective.iter().zip(want) {{\n        assert!(\n            (got - want).abs() <= 1e-8 * want.abs().max(1.0),\n            \"objective {{got}} vs {{want}}\"\n        );\n    }}\n    let violated: Vec<usize> = s.checks.violated.iter().map(|v| v.constraint).collect();\n    let want: &[usize] = &{violated:?};\n    assert_eq!(violated, want, \"{{why:#?}}\");\n    assert_eq!(why.is_empty(), s.status == runtime::ReportStatus::Optimal, \"{{why:#?}}\");\n{search}}}",
                lower = word.to_lowercase(),
                tf_lit = literal(*tf),
                want = list(objective),
            );
        }
        Recorded::Infeasible => s.push_str(
            "#[test]\nfn is_infeasible_at_the_files_inputs_as_descent_solve_said() {\n    let r = Solver::new().solve(&Inputs::default());\n    assert!(matches!(r, Err(Error::Infeasible { .. })), \"{r:?}\");\n}\n",
        ),
        Recorded::Setup => s.push_str(
            "#[test]\nfn refuses_the_files_inputs_as_descent_solve_did() {\n    let r = Solver::new().solve(&Inputs::default());\n    assert!(matches!(r, Err(Error::Setup(_))), \"{r:?}\");\n}\n",
        ),
    }
    if let Some(input) = p.mission.inputs.first() {
        let f = field(&input.name);
        let target = match input.value.shape {
            Shape::Scalar => format!("inputs.{f}"),
            Shape::Vector(_) => format!("inputs.{f}[0]"),
            Shape::Matrix(..) => format!("inputs.{f}[0][0]"),
        };
        let _ = writeln!(
            s,
            "\n#[test]\nfn an_input_that_is_not_a_number_is_an_error_not_a_panic() {{\n    let mut inputs = Inputs::default();\n    {target} = f64::NAN;\n    match Solver::new().solve(&inputs) {{\n        Err(Error::Input {{ name, index, .. }}) => {{\n            assert_eq!(name, {name:?});\n            assert_eq!(index, 0);\n        }}\n        other => panic!(\"expected an input error, got {{other:?}}\"),\n    }}\n}}",
            name = input.name
        );
    }
    s
}

/// `examples/solve_lines.rs`: one solve per line of stdin, one result line each (the lossless
/// crate's format): the equivalence harness's side of the crate, and a template for batch use.
fn solve_lines_rs(p: &Parts) -> String {
    let krate = ident(p.crate_name);
    format!(
        "//! One solve per line of stdin: the inputs' entries, flat in declaration order\n\
         //! (whitespace-separated numbers). One line per solve on stdout: `solved STATUS TF NODES\n\
         //! | objective… | x… | u…`, `infeasible`, `error MESSAGE` or `bad_line`, numbers as Rust\n\
         //! prints them (they read back exactly).\n\n\
         use std::io::{{BufRead, Write}};\n\n\
         use {krate}::{{Error, Inputs, Solver}};\n\n\
         fn join(xs: &[f64]) -> String {{\n    xs.iter().map(|x| format!(\"{{x:?}}\")).collect::<Vec<_>>().join(\" \")\n}}\n\n\
         fn main() {{\n    let mut solver = Solver::new();\n    let stdout = std::io::stdout();\n    let mut out = stdout.lock();\n    for line in std::io::stdin().lock().lines() {{\n        let Ok(line) = line else {{ break }};\n        let values: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse).collect();\n        let Some(inputs) = values.ok().and_then(|v| Inputs::from_flat(&v)) else {{\n            let _ = writeln!(out, \"bad_line\");\n            continue;\n        }};\n        let text = match solver.solve(&inputs) {{\n            Ok(s) => format!(\n                \"solved {{:?}} {{:?}} {{}} | {{}} | {{}} | {{}}\",\n                s.status,\n                s.tf,\n                s.nodes,\n                join(&s.objective),\n                join(&s.x),\n                join(&s.u)\n            ),\n            Err(Error::Infeasible {{ .. }}) => \"infeasible\".to_string(),\n            Err(e) => format!(\"error {{e}}\"),\n        }};\n        if writeln!(out, \"{{text}}\").is_err() {{\n            break;\n        }}\n    }}\n}}\n"
    )
}
