//! Post-solve checks of an SCvx solution: propagate the nonlinear model from the initial state
//! under the solution's held control (FOH or ZOH, RK4 with fine steps, no resets at the nodes)
//! and measure the constraints at the nodes and between them on the propagated trajectory.

use runtime::foh::Hold;
use runtime::tape::DynamicsTape;

use super::pieces::CONTEXTS;
use super::subproblem::Subproblem;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Checks {
    /// ‖x_prop(tf) − x_K‖∞ (physical units of each component).
    pub final_state_error: f64,
    /// The same relative to each state block's scale (largest magnitude on the initial
    /// reference).
    pub final_state_error_scaled: f64,
    /// max_k ‖x_prop(t_k) − x_k‖∞.
    pub max_state_error: f64,
    /// Largest violation of any constraint at the nodes (`max(h, 0)`, `|h|` for equalities).
    pub node_violation: f64,
    /// The same relative to each constraint row's magnitude over the nodes (the largest sum of
    /// the absolute values of its terms at any node): comparable across units. Violations below
    /// [`ABSOLUTE_FLOOR`] count as none.
    pub node_violation_relative: f64,
    /// Largest violation on the propagated trajectory strictly between nodes (path
    /// constraints that hold at both ends of the interval).
    pub between_violation: f64,
    /// Index into `Mission::constraints` of the worst one (nodes or between).
    pub worst_constraint: Option<usize>,
}

impl Checks {
    pub fn max_violation(&self) -> f64 {
        self.node_violation.max(self.between_violation)
    }
}

/// A violation at most this, in the constraint's own units (N, m, kg, s, or the units of a
/// nondimensional mission), is no violation for [`Checks::node_violation_relative`].
pub const ABSOLUTE_FLOOR: f64 = 1e-9;

fn violation(eq: bool, h: f64) -> f64 {
    if !h.is_finite() {
        f64::INFINITY
    } else if eq {
        h.abs()
    } else {
        h.max(0.0)
    }
}

/// Runs the checks on the subproblem's current reference (`substeps` RK4 steps per interval).
pub fn run(dynamics: &DynamicsTape, sp: &Subproblem, substeps: usize) -> Checks {
    let (n, m, kn) = (sp.n, sp.m, sp.nodes);
    let last = kn - 1;
    let tf = sp.sigma;
    let dt = tf / last as f64;
    let hold = sp.disc.settings().hold;
    let values = dynamics.values();
    let mut work = vec![0.0; values.work_len()];
    let mut f = vec![0.0; n];
    let mut k1 = vec![0.0; n];
    let mut acc = vec![0.0; n];
    let mut y = sp.x[..n].to_vec();
    let mut ys = vec![0.0; n];
    let mut ui = vec![0.0; m];
    let mut checks = Checks::default();
    let mut worst = (0.0f64, None);
    let mut piece_params = sp.params.clone();
    piece_params.extend([tf, dt]);
    let mut tape = sp.form.tape.clone();
    // The held control at fraction s of interval k (FOH: linear; ZOH: the left node).
    let control_at = |k: usize, s: f64, out: &mut [f64]| {
        for (j, o) in out.iter_mut().enumerate().take(m) {
            let a = sp.u[k * m + j];
            let b = sp.u[(k + 1).min(last) * m + j];
            *o = match hold {
                Hold::FirstOrder => (1.0 - s) * a + s * b,
                Hold::ZeroOrder => a,
            };
        }
    };
    let h = dt / substeps as f64;
    let mut eval_f = |y: &[f64], k: usize, s: f64, t: f64, out: &mut [f64], ui: &mut [f64]| {
        control_at(k, s, ui);
        values.eval(y, ui, &sp.params, t, &mut work, out);
    };
    for k in 0..last {
        for step in 0..substeps {
            let s0 = step as f64 / substeps as f64;
            let t0 = k as f64 * dt + step as f64 * h;
            // RK4.
            eval_f(&y, k, s0, t0, &mut k1, &mut ui);
            acc.copy_from_slice(&k1);
            for (stage, (c, w)) in [(0.5, 2.0), (0.5, 2.0), (1.0, 1.0)].iter().enumerate() {
                let prev = if stage == 0 { k1.clone() } else { f.clone() };
                for i in 0..n {
                    ys[i] = y[i] + c * h * prev[i];
                }
                let s = s0 + c / substeps as f64;
                eval_f(&ys, k, s, t0 + c * h, &mut f, &mut ui);
                for i in 0..n {
                    acc[i] += w * f[i];
                }
            }
            for i in 0..n {
                y[i] += h / 6.0 * acc[i];
            }
            // Between-node constraint check at the interior substeps.
            if step + 1 < substeps {
                let s = (step + 1) as f64 / substeps as f64;
                control_at(k, s, &mut ui);
                let xs: [&[f64]; CONTEXTS] = [
                    &y,
                    &sp.x[(k + 1) * n..(k + 2) * n],
                    &sp.x[last * n..],
                    &sp.x[..n],
                ];
                let us: [&[f64]; CONTEXTS] = [
                    &ui,
                    &sp.u[(k + 1) * m..(k + 2) * m],
                    &sp.u[last * m..],
                    &sp.u[..m],
                ];
                let t = k as f64 * dt + (step + 1) as f64 * h;
                tape.eval(xs, us, &piece_params, t);
                for spec in &sp.form.rows {
                    if !(spec.nodes.contains(&k) && spec.nodes.contains(&(k + 1))) {
                        continue;
                    }
                    for r in 0..spec.rows {
                        // Evaluate with this tape instance.
                        let v = violation(
                            spec.eq,
                            spec_value_with(&tape, spec, r) + sp.integral_value(&spec.integral, r),
                        );
                        if v > checks.between_violation {
                            checks.between_violation = v;
                            if v > worst.0 {
                                worst = (v, Some(spec.constraint));
                            }
                        }
                    }
                }
            }
        }
        if !y.iter().all(|v| v.is_finite()) {
            checks.final_state_error = f64::INFINITY;
            checks.max_state_error = f64::INFINITY;
            return checks;
        }
        let xk = &sp.x[(k + 1) * n..(k + 2) * n];
        let err = y
            .iter()
            .zip(xk)
            .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        checks.max_state_error = checks.max_state_error.max(err);
        if k + 1 == last {
            checks.final_state_error = err;
            checks.final_state_error_scaled = y
                .iter()
                .zip(xk)
                .zip(&sp.sx)
                .fold(0.0f64, |a, ((p, q), s)| a.max((p - q).abs() / s));
        }
    }
    // At the nodes, and per row relative to its magnitude over the nodes.
    let mut rows: std::collections::HashMap<(usize, usize), (f64, f64)> =
        std::collections::HashMap::new();
    for_each_node_row(sp, &mut tape, &piece_params, |at, _, v, magnitude| {
        checks.node_violation = checks.node_violation.max(v);
        if v > worst.0 {
            worst = (v, Some(at.0));
        }
        let e = rows.entry(at).or_insert((0.0, 0.0));
        *e = (e.0.max(v), e.1.max(magnitude));
    });
    // Violations below ABSOLUTE_FLOOR count as none: a row whose terms all vanish (a final
    // condition met to 1e-19) has no magnitude to compare with.
    checks.node_violation_relative = rows
        .values()
        .map(|&(v, mag)| {
            if v > ABSOLUTE_FLOOR {
                v / mag.max(ABSOLUTE_FLOOR)
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max);
    checks.worst_constraint = worst.1;
    checks
}

fn spec_value_with(
    tape: &super::pieces::PieceTape,
    spec: &super::problem::RowSpec,
    r: usize,
) -> f64 {
    spec.terms
        .iter()
        .map(|t| {
            let v = if t.norm {
                (0..tape.len(t.piece))
                    .map(|c| tape.value(t.piece, c).powi(2))
                    .sum::<f64>()
                    .sqrt()
            } else {
                tape.value(t.piece, r)
            };
            t.coef * v
        })
        .sum()
}

/// `Σ |coef · term|` of row `r` of `spec` on the tape's current values.
fn spec_magnitude(
    tape: &super::pieces::PieceTape,
    spec: &super::problem::RowSpec,
    r: usize,
) -> f64 {
    spec.terms
        .iter()
        .map(|t| {
            let v = if t.norm {
                (0..tape.len(t.piece))
                    .map(|c| tape.value(t.piece, c).powi(2))
                    .sum::<f64>()
                    .sqrt()
            } else {
                tape.value(t.piece, r)
            };
            (t.coef * v).abs()
        })
        .sum()
}

/// Calls `f((constraint, row), node, violation, magnitude)` for every row of every constraint
/// at its nodes on the subproblem's reference; `row` numbers the rows of all specs, the
/// magnitude is the sum of the absolute values of the row's terms there.
fn for_each_node_row(
    sp: &Subproblem,
    tape: &mut super::pieces::PieceTape,
    piece_params: &[f64],
    mut f: impl FnMut((usize, usize), usize, f64, f64),
) {
    let (n, m, kn) = (sp.n, sp.m, sp.nodes);
    let last = kn - 1;
    for k in 0..kn {
        let nodes_of = [k, (k + 1).min(last), last, 0];
        let xs: [&[f64]; CONTEXTS] = nodes_of.map(|j| &sp.x[j * n..(j + 1) * n]);
        let us: [&[f64]; CONTEXTS] = nodes_of.map(|j| &sp.u[j * m..(j + 1) * m]);
        tape.eval(xs, us, piece_params, sp.sigma * k as f64 / last as f64);
        let mut row = 0;
        for spec in &sp.form.rows {
            if spec.nodes.contains(&k) {
                for r in 0..spec.rows {
                    let integral = sp.integral_value(&spec.integral, r);
                    let v = violation(spec.eq, spec_value_with(tape, spec, r) + integral);
                    let magnitude = spec_magnitude(tape, spec, r) + integral.abs();
                    f((spec.constraint, row + r), k, v, magnitude);
                }
            }
            row += spec.rows;
        }
    }
}

/// Per-constraint node violations of the final reference, for tests: `(constraint, node,
/// violation)` for every row above `tol`.
pub fn node_violations(sp: &Subproblem, tol: f64) -> Vec<(usize, usize, f64)> {
    let last = sp.nodes - 1;
    let mut tape = sp.form.tape.clone();
    let mut piece_params = sp.params.clone();
    piece_params.extend([sp.sigma, sp.sigma / last as f64]);
    let mut out = Vec::new();
    for_each_node_row(sp, &mut tape, &piece_params, |(c, _), k, v, _| {
        if v > tol {
            out.push((c, k, v));
        }
    });
    out
}
