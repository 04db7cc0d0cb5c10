//! A successive mission's initial SCvx reference as generated Rust: the mission-specific half
//! of `compiler::successive::formulate::initial_reference` (which end conditions fix which
//! states, a scalar control's bounds, the `guess` block), written with `expr.rs` as functions
//! of the inputs, around runtime's generic half (`runtime::successive::reference`: the
//! straight lines and the hover over the model's `Dynamics`).
//!
//! The choices `initial_reference` makes from the IR's structure (the first `=` end condition
//! of a state, else its last bound; the sides of a scalar control's path bounds that are
//! constants) are made here at emit time; what depends on the inputs' values (the values, and
//! whether a bound is finite) is left to run time, so the generated function repeats the
//! compiler's at any inputs (tested in compiler/tests/emit_formulation.rs).

use std::fmt::Write as _;

use crate::analysis::eval::eval_fixed;
use crate::ir::{At, ConstraintExpr, ExprId, Mission, Node, Relation, Tensor};

use super::expr::{function, ExprCodeError, Layout};
use super::tape_code::literal;

const LO: u8 = 0;
const HI: u8 = 1;
const EQ: u8 = 2;

/// The side `e` of an end condition or bound as a constant of the inputs: `Some(len)` when it
/// evaluates without a trajectory at the file's inputs.
fn fixed_len(mission: &Mission, inputs: &[Tensor], e: ExprId) -> Option<usize> {
    eval_fixed(&mission.exprs, e, inputs).map(|v| v.data.len())
}

/// `end_value`'s choice for state `state` at one end: the first `=` condition, else the last
/// bound, among those whose value is a constant of the inputs that fits the state.
fn end_choice(mission: &Mission, inputs: &[Tensor], state: usize, last: bool) -> Option<ExprId> {
    let want = if last { At::Final } else { At::Initial };
    let len = mission.model.states[state].shape.len();
    let mut bound = None;
    for c in mission.constraints.iter().filter(|c| c.at == want) {
        let ConstraintExpr::Compare { lhs, rel, rhs } = c.expr else {
            continue;
        };
        if *mission.exprs.node(lhs) != Node::State(state) {
            continue;
        }
        match fixed_len(mission, inputs, rhs) {
            Some(l) if l == len || l == 1 => {}
            _ => continue,
        }
        if rel == Relation::Eq {
            return Some(rhs);
        }
        bound = Some(rhs);
    }
    bound
}

/// The module `pub mod {name} { … }`: `initial_reference(dynamics, p)`, the states and
/// controls of the mission's initial reference at inputs `p` (flat, SI) for `nodes` nodes and
/// tf `tf` (the formulation's), with the model's dynamics `dynamics`. `inputs` are the file's
/// (the structure's choices are made with them). `runtime` is the runtime crate's path; the
/// crate defines `expr::POINT`'s types at its root.
pub fn reference_module(
    mission: &Mission,
    inputs: &[Tensor],
    nodes: usize,
    tf: f64,
    name: &str,
    runtime: &str,
) -> Result<String, ExprCodeError> {
    let model = &mission.model;
    let layout = Layout::of(mission);
    let state_lens: Vec<usize> = model.states.iter().map(|v| v.shape.len()).collect();
    let control_lens: Vec<usize> = model.controls.iter().map(|v| v.shape.len()).collect();
    let (n_x, n_u) = (
        state_lens.iter().sum::<usize>(),
        control_lens.iter().sum::<usize>(),
    );

    // End conditions: (state, last, offset in `ends`' output, its length).
    let mut ends = Vec::new();
    let mut end_roots = Vec::new();
    let mut at = 0;
    for i in 0..model.states.len() {
        for last in [false, true] {
            if let Some(e) = end_choice(mission, inputs, i, last) {
                let len = mission.exprs.shape(e).len();
                ends.push(format!("({i}, {last}, {at}, {len})"));
                end_roots.push(e);
                at += len;
            }
        }
    }
    let ends_len = at;

    // Guesses: (offset in the node's states or controls, length, offset in the output).
    let guesses = |names: Vec<&str>, offsets: &[usize], lens: &[usize]| {
        let (mut rows, mut roots, mut at) = (Vec::new(), Vec::new(), 0);
        for (i, var) in names.iter().enumerate() {
            if let Some(g) = mission.guess.iter().find(|g| g.0 == *var) {
                rows.push(format!("({}, {}, {at})", offsets[i], lens[i]));
                roots.push(g.1);
                at += lens[i];
            }
        }
        (rows, roots, at)
    };
    let (gs, gs_roots, gs_len) = guesses(
        model.states.iter().map(|v| v.name.as_str()).collect(),
        &layout.states,
        &state_lens,
    );
    let (gc, gc_roots, gc_len) = guesses(
        model.controls.iter().map(|v| v.name.as_str()).collect(),
        &layout.controls,
        &control_lens,
    );

    // The velocity-like states (the `der` of another) are the rows the hover zeroes.
    let rows: Vec<String> = (0..model.states.len())
        .filter(|&j| {
            model
                .dynamics
                .iter()
                .any(|&d| *mission.exprs.node(d) == Node::State(j))
        })
        .flat_map(|j| layout.states[j]..layout.states[j] + state_lens[j])
        .map(|r| r.to_string())
        .collect();

    // Scalar controls' path bounds, in constraint order: (control offset, kind, output index;
    // usize::MAX for an `=` whose other side is not a constant).
    let mut bounds = Vec::new();
    let mut bound_roots = Vec::new();
    let scalar: Vec<usize> = (0..model.controls.len())
        .filter(|&i| control_lens[i] == 1)
        .collect();
    for &ci in &scalar {
        let a = &mission.exprs;
        let is_control = |e: ExprId| matches!(a.node(e), Node::Control(c) if *c == ci);
        let constant = |e: ExprId| fixed_len(mission, inputs, e) == Some(1);
        let mut push = |kind: u8, e: Option<ExprId>| {
            let index = match e {
                Some(e) => {
                    bound_roots.push(e);
                    (bound_roots.len() - 1).to_string()
                }
                None => "usize::MAX".into(),
            };
            bounds.push(format!("({}, {kind}, {index})", layout.controls[ci]));
        };
        for con in mission
            .constraints
            .iter()
            .filter(|c| matches!(c.at, At::Path(_)))
        {
            match &con.expr {
                ConstraintExpr::Between { value, lo, hi } if is_control(*value) => {
                    if constant(*lo) {
                        push(LO, Some(*lo));
                    }
                    if constant(*hi) {
                        push(HI, Some(*hi));
                    }
                }
                ConstraintExpr::Compare { lhs, rel, rhs } => {
                    let (side, rel) = if is_control(*lhs) {
                        (*rhs, *rel)
                    } else if is_control(*rhs) {
                        (*lhs, rel.flipped())
                    } else {
                        continue;
                    };
                    let side = constant(side).then_some(side);
                    match rel {
                        Relation::Ge if side.is_some() => push(LO, side),
                        Relation::Le if side.is_some() => push(HI, side),
                        Relation::Eq => push(EQ, side),
                        _ => {}
                    }
                }
                _ => {}
            }
        }
    }
    let scalar_offsets: Vec<String> = scalar
        .iter()
        .map(|&i| layout.controls[i].to_string())
        .collect();

    let mut s = String::new();
    let _ = writeln!(s, "pub mod {name} {{");
    let _ = writeln!(
        s,
        "    //! The mission's initial SCvx reference at given inputs.\n    //!\n    \
         //! Generated by `descent` from the mission (compiler::emit::reference_code)."
    );
    let _ = writeln!(
        s,
        "    // The literals are the mission's numbers, not typed approximations of std's\n    \
         // constants (exact ones are printed as those constants).\n    \
         #![allow(clippy::approx_constant)]"
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "    use super::{{Node, Point}};");
    let _ = writeln!(s, "    use {runtime}::dynamics::Dynamics;");
    let _ = writeln!(
        s,
        "    use {runtime}::successive::reference::{{hover, line_states, Ends}};"
    );
    let _ = writeln!(s, "    use {runtime}::tape::VarLayout;");
    let _ = writeln!(s);
    let _ = writeln!(s, "    pub const NODES: usize = {nodes};");
    let _ = writeln!(s, "    pub const TF: f64 = {};", literal(tf));
    let _ = writeln!(s, "    pub const N_X: usize = {n_x};");
    let _ = writeln!(s, "    pub const N_U: usize = {n_u};");
    let blocks: Vec<String> = (0..state_lens.len())
        .map(|i| format!("({}, {})", layout.states[i], state_lens[i]))
        .collect();
    let list = |name: &str, ty: &str, items: &[String]| {
        format!(
            "    const {name}: [{ty}; {}] = [{}];\n",
            items.len(),
            items.join(", ")
        )
    };
    s.push_str("    /// `(offset, length)` of each state.\n");
    s.push_str(&list("STATE_BLOCKS", "(usize, usize)", &blocks));
    s.push_str("    /// `(state, at the last node, offset in ends(), length)`.\n");
    s.push_str(&list("ENDS", "(usize, bool, usize, usize)", &ends));
    let _ = writeln!(s, "    const ENDS_LEN: usize = {ends_len};");
    s.push_str("    /// `(offset in the node's states, length, offset in guess_states())`.\n");
    s.push_str(&list("GUESS_STATES", "(usize, usize, usize)", &gs));
    let _ = writeln!(s, "    const GUESS_STATES_LEN: usize = {gs_len};");
    s.push_str("    /// `(offset in the node's controls, length, offset in guess_controls())`.\n");
    s.push_str(&list("GUESS_CONTROLS", "(usize, usize, usize)", &gc));
    let _ = writeln!(s, "    const GUESS_CONTROLS_LEN: usize = {gc_len};");
    s.push_str("    /// The velocity-like states' rows, which the hover zeroes.\n");
    s.push_str(&list("HOVER_ROWS", "usize", &rows));
    s.push_str("    /// The scalar controls' offsets.\n");
    s.push_str(&list("SCALAR_CONTROLS", "usize", &scalar_offsets));
    s.push_str(
        "    /// A scalar control's path bounds in constraint order: `(control offset, 0 lower |\n    \
         /// 1 upper | 2 equal, index in control_bounds(); usize::MAX: not a constant)`.\n",
    );
    s.push_str(&list("BOUNDS", "(usize, u8, usize)", &bounds));
    let _ = writeln!(s, "    const BOUNDS_LEN: usize = {};", bound_roots.len());
    for (fname, doc, roots) in [
        (
            "ends",
            "The end conditions' values, in `ENDS` order.",
            &end_roots,
        ),
        (
            "guess_states",
            "The guessed states at one node, in `GUESS_STATES` order.",
            &gs_roots,
        ),
        (
            "guess_controls",
            "The guessed controls at one node, in `GUESS_CONTROLS` order.",
            &gc_roots,
        ),
        (
            "control_bounds",
            "The scalar controls' constant bounds, in `BOUNDS` order.",
            &bound_roots,
        ),
    ] {
        let f = function(mission, &layout, fname, doc, roots)?;
        // These run with no trajectory (`initial_reference` evaluates them with constants,
        // inputs, `t` and `tf` only; `descent check` rejects a guess that reads more).
        if ["x.now.s", "x.now.c", "x.first", "x.last"]
            .iter()
            .any(|r| f.contains(r))
        {
            return Err(ExprCodeError {
                node: roots.first().copied().unwrap_or(ExprId(0)),
                what: format!("`{fname}` reads the trajectory"),
            });
        }
        s.push('\n');
        for line in f.lines() {
            let _ = writeln!(s, "    {line}");
        }
    }
    s.push_str(REFERENCE_FN);
    s.push_str("}\n");
    Ok(s.replace("    \n", "\n"))
}

/// The composition, as `initial_reference` composes it: lines, guessed states, hover, bounded
/// starts of the scalar controls the hover does not steer, guessed controls.
const REFERENCE_FN: &str = r#"
    /// The states and controls (`NODES` nodes of `N_X` and `N_U`) of the initial reference at
    /// inputs `p` (flat, SI), with the model's dynamics, at the formulation's tf `TF`.
    pub fn initial_reference<D: Dynamics>(dynamics: &mut D, p: &[f64]) -> (Vec<f64>, Vec<f64>) {
        initial_reference_at(dynamics, p, TF)
    }

    /// [`initial_reference`] at the time of flight `tf` (s): each tf of a search starts from
    /// the reference at its own tf, as `descent solve` formulates the mission at each one.
    pub fn initial_reference_at<D: Dynamics>(
        dynamics: &mut D,
        p: &[f64],
        tf: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        initial_reference_on(dynamics, p, tf, NODES)
    }

    /// [`initial_reference_at`] on `nodes` uniform nodes (a tf search on a `step` grid: each
    /// tf has its own node count).
    pub fn initial_reference_on<D: Dynamics>(
        dynamics: &mut D,
        p: &[f64],
        tf: f64,
        nodes: usize,
    ) -> (Vec<f64>, Vec<f64>) {
        let empty = Node {
            s: &[],
            c: &[],
            t: 0.0,
        };
        let fixed = Point {
            now: empty,
            first: empty,
            last: empty,
            p,
            tf,
            k: 0,
            all: crate::Trajectory::EMPTY,
        };
        let mut e = [0.0; ENDS_LEN];
        ends(&fixed, &mut e);
        let mut end = vec![Ends::default(); STATE_BLOCKS.len()];
        for (i, last, at, len) in ENDS {
            let full = STATE_BLOCKS[i].1;
            let v = if len == full {
                e[at..at + len].to_vec()
            } else {
                vec![e[at]; full]
            };
            if last {
                end[i].last = Some(v);
            } else {
                end[i].initial = Some(v);
            }
        }
        let blocks: Vec<VarLayout> = STATE_BLOCKS
            .iter()
            .map(|&(offset, len)| VarLayout {
                name: String::new(),
                offset,
                len,
            })
            .collect();
        let mut x = line_states(&blocks, &end, N_X, nodes);
        let at = |k: usize| Point {
            now: Node {
                s: &[],
                c: &[],
                t: tf * k as f64 / (nodes - 1) as f64,
            },
            ..fixed
        };
        let mut g = [0.0; GUESS_STATES_LEN];
        for k in 0..nodes {
            if GUESS_STATES_LEN == 0 {
                break;
            }
            guess_states(&at(k), &mut g);
            for (offset, len, from) in GUESS_STATES {
                x[k * N_X + offset..k * N_X + offset + len].copy_from_slice(&g[from..from + len]);
            }
        }
        let (mut u, steered) = hover(dynamics, &HOVER_ROWS, p, &x, nodes, tf);
        let mut b = [0.0; BOUNDS_LEN];
        control_bounds(&fixed, &mut b);
        for c in SCALAR_CONTROLS {
            if steered.get(c).copied().unwrap_or(true) {
                continue;
            }
            let (mut lo, mut hi, mut eq) = (None::<f64>, None::<f64>, None);
            for (control, kind, i) in BOUNDS {
                if control != c {
                    continue;
                }
                let v = b.get(i).copied().filter(|v| v.is_finite());
                match kind {
                    0 => lo = v.or(lo),
                    1 => hi = v.or(hi),
                    _ => {
                        eq = Some(v);
                        break;
                    }
                }
            }
            let start = eq.unwrap_or(match (lo, hi) {
                (Some(l), Some(h)) => Some(0.5 * (l + h)),
                (l, h) => l.or(h),
            });
            if let Some(v) = start {
                for k in 0..nodes {
                    u[k * N_U + c] = v;
                }
            }
        }
        let mut g = [0.0; GUESS_CONTROLS_LEN];
        for k in 0..nodes {
            if GUESS_CONTROLS_LEN == 0 {
                break;
            }
            guess_controls(&at(k), &mut g);
            for (offset, len, from) in GUESS_CONTROLS {
                u[k * N_U + offset..k * N_U + offset + len].copy_from_slice(&g[from..from + len]);
            }
        }
        (x, u)
    }
"#;
