//! The compiler's side of the post-solve checks ([`runtime::checks`], the one implementation
//! that `descent solve` and emitted crates run): the mission's IR on one trajectory as a
//! [`Checkable`] — the user's constraints evaluated from the IR (`endpoint::eval_at`, so
//! `initial`, `final`, `integral` and `rate` read the trajectory as everywhere else), and the
//! model's own `der` equations (compiled from the IR to a [`runtime::tape`] tape, or evaluated
//! from the IR where the tape cannot take the model). The same for every method.
//!
//! Nothing here reads a method's own program, linearization or constraint rows: a solution is
//! checked only through its states, controls and node times in model order (see
//! [`super::Solution`]). [`template`] is also what an emitted crate's checks are written from.

use std::cell::RefCell;

use runtime::checks::{self as rc, CheckTemplate, Checkable, Entries, Pair, Point};
use runtime::lossless::rows::Side;
use runtime::tape::DynamicsTape;

pub use runtime::checks::{
    CheckOptions, Checks, Violated, ABSOLUTE_FLOOR, CONSTRAINT_TOLERANCE, DYNAMICS_TOLERANCE,
};

use crate::analysis::deps::{self, Deps};
use crate::analysis::endpoint::{eval_at, Nodes};
use crate::analysis::eval::{eval, Point as EvalPoint};
use crate::ir::{At, ConstraintExpr, ExprId, Mission, Relation, Tensor, Var};

/// A trajectory in model order: what the checks read.
pub(crate) struct Trajectory<'a> {
    pub mission: &'a Mission,
    pub inputs: &'a [Tensor],
    pub t: &'a [f64],
    pub tf: f64,
    /// Node-major states and controls, model order, SI.
    pub x: &'a [f64],
    pub u: &'a [f64],
}

/// Splits flat node values into per-variable tensors.
pub(crate) fn tensors(vars: &[Var], flat: &[f64], nodes: usize) -> Vec<Vec<Tensor>> {
    let width: usize = vars.iter().map(|v| v.shape.len()).sum();
    (0..nodes)
        .map(|k| split(vars, flat.get(k * width..(k + 1) * width).unwrap_or(&[])))
        .collect()
}

/// One node's flat values as per-variable tensors (NaN where `flat` is short).
fn split(vars: &[Var], flat: &[f64]) -> Vec<Tensor> {
    let mut out = Vec::with_capacity(vars.len());
    let mut o = 0;
    for v in vars {
        let len = v.shape.len();
        let data = (o..o + len)
            .map(|i| flat.get(i).copied().unwrap_or(f64::NAN))
            .collect();
        out.push(Tensor {
            shape: v.shape,
            data,
        });
        o += len;
    }
    out
}

/// The sides of a constraint as comparisons.
pub(crate) fn sides(expr: &ConstraintExpr) -> Vec<(ExprId, Relation, ExprId)> {
    match expr {
        ConstraintExpr::Compare { lhs, rel, rhs } => vec![(*lhs, *rel, *rhs)],
        ConstraintExpr::Between { value, lo, hi } => {
            vec![(*value, Relation::Ge, *lo), (*value, Relation::Le, *hi)]
        }
    }
}

/// Each variable's entries among a node's flat values.
fn entries(vars: &[Var]) -> Vec<Entries> {
    let mut offset = 0;
    vars.iter()
        .map(|v| {
            let e = Entries {
                offset,
                len: v.shape.len(),
            };
            offset += e.len;
            e
        })
        .collect()
}

/// What the checks know of `ms` besides its values: the states' entries, the controls'
/// count and, per user constraint, where it holds, its comparisons with their sizes, whether
/// it is checked between nodes (a path constraint with no `integral` or `rate`), and the
/// variables in its value's dimension (the floor of its scale).
pub fn template(ms: &Mission) -> CheckTemplate {
    let model = &ms.model;
    let dps = deps::all(&ms.exprs);
    let (states, controls) = (entries(&model.states), entries(&model.controls));
    let of_dim = |vars: &[Var], at: &[Entries], dim| {
        vars.iter()
            .zip(at)
            .filter(|(v, _)| v.dim == dim)
            .map(|(_, e)| *e)
            .collect::<Vec<_>>()
    };
    let constraints = ms
        .constraints
        .iter()
        .map(|con| {
            let pairs = sides(&con.expr);
            let value = pairs[0].0;
            let dim = ms.exprs.get(value).dim;
            let local = |e: &ExprId| dps.get(e.0 as usize).is_some_and(|d| !d.aggregate);
            rc::Constraint {
                at: con.at,
                pairs: pairs
                    .iter()
                    .map(|&(l, rel, r)| Pair {
                        rel,
                        lhs: ms.exprs.shape(l).len(),
                        rhs: ms.exprs.shape(r).len(),
                    })
                    .collect(),
                between: matches!(con.at, At::Path(_))
                    && pairs.iter().all(|(l, _, r)| local(l) && local(r)),
                floor_states: of_dim(&model.states, &states, dim),
                floor_controls: of_dim(&model.controls, &controls, dim),
            }
        })
        .collect();
    CheckTemplate {
        states,
        controls: controls.iter().map(|e| e.len).sum(),
        constraints,
    }
}

/// The mission's IR on one trajectory: [`runtime::checks`]'s seam.
struct IrChecks<'a> {
    tr: &'a Trajectory<'a>,
    template: CheckTemplate,
    /// Each constraint's comparisons, as the template lists them.
    sides: Vec<Vec<(ExprId, ExprId)>>,
    dps: Vec<Deps>,
    /// The trajectory's nodes as tensors (what `eval_at` reads at a node).
    states: Vec<Vec<Tensor>>,
    controls: Vec<Vec<Tensor>>,
    /// The `der` equations compiled from the IR (allocation-free), with the inputs flat and
    /// the tape's work buffer; `None` when the tape cannot take the model (then the IR is
    /// evaluated directly).
    tape: Option<DynamicsTape>,
    params: Vec<f64>,
    work: RefCell<Vec<f64>>,
}

impl<'a> IrChecks<'a> {
    fn new(tr: &'a Trajectory<'a>) -> IrChecks<'a> {
        let ms = tr.mission;
        let model = &ms.model;
        let n = tr.t.len();
        let template = template(ms);
        let params: Vec<f64> = tr
            .inputs
            .iter()
            .flat_map(|t| t.data.iter().copied())
            .collect();
        let nx = template.n_x();
        let tape = crate::tape_build::build_dynamics_tape(ms)
            .ok()
            .filter(|d| d.n_x() == nx && d.n_u() == template.controls && d.n_p() <= params.len());
        let work = vec![0.0; tape.as_ref().map_or(0, |d| d.values().work_len())];
        IrChecks {
            tr,
            template,
            sides: ms
                .constraints
                .iter()
                .map(|c| sides(&c.expr).iter().map(|&(l, _, r)| (l, r)).collect())
                .collect(),
            dps: deps::all(&ms.exprs),
            states: tensors(&model.states, tr.x, n),
            controls: tensors(&model.controls, tr.u, n),
            tape,
            params,
            work: RefCell::new(work),
        }
    }
}

impl Checkable for IrChecks<'_> {
    fn template(&self) -> &CheckTemplate {
        &self.template
    }

    fn trajectory(&self) -> rc::Trajectory<'_> {
        rc::Trajectory {
            t: self.tr.t,
            tf: self.tr.tf,
            x: self.tr.x,
            u: self.tr.u,
        }
    }

    fn side(
        &self,
        constraint: usize,
        pair: usize,
        side: Side,
        at: &Point<'_>,
        out: &mut [f64],
    ) -> bool {
        let Some(&(l, r)) = self.sides.get(constraint).and_then(|s| s.get(pair)) else {
            return false;
        };
        let e = match side {
            Side::Lhs => l,
            Side::Rhs => r,
        };
        let ms = self.tr.mission;
        let value = match at.node {
            Some(k) => {
                let nodes = Nodes {
                    states: &self.states,
                    controls: &self.controls,
                    times: self.tr.t,
                    tf: self.tr.tf,
                    inputs: self.tr.inputs,
                };
                eval_at(&ms.exprs, &self.dps, e, &nodes, k)
            }
            // Between nodes (no `integral`, no `rate`): the point with the first and last node,
            // all an expression reads there.
            None => {
                let model = &ms.model;
                let ends = [at.first, at.now, at.last];
                let states = ends.map(|n| split(&model.states, n.x));
                let controls = ends.map(|n| split(&model.controls, n.u));
                let nodes = Nodes {
                    states: &states,
                    controls: &controls,
                    times: &ends.map(|n| n.t),
                    tf: at.tf,
                    inputs: self.tr.inputs,
                };
                eval_at(&ms.exprs, &self.dps, e, &nodes, 1)
            }
        };
        match value {
            Ok(v) if v.data.len() == out.len() => {
                out.copy_from_slice(&v.data);
                true
            }
            _ => false,
        }
    }

    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        match &self.tape {
            Some(d) => {
                let mut work = self.work.borrow_mut();
                d.values().eval(x, u, &self.params, t, &mut work, dx);
            }
            None => derivative(self.tr, t, x, u, dx),
        }
    }
}

/// Runs every check on `tr`.
pub(crate) fn run(tr: &Trajectory, opts: &CheckOptions) -> Checks {
    rc::run(&IrChecks::new(tr), opts)
}

/// The model's `der` equations at one point, evaluated from the IR (NaN where one fails).
fn derivative(tr: &Trajectory, t: f64, xs: &[f64], us: &[f64], dx: &mut [f64]) {
    let model = &tr.mission.model;
    let st = split(&model.states, xs);
    let ct = split(&model.controls, us);
    let p = EvalPoint {
        states: &st,
        controls: &ct,
        t,
        tf: tr.tf,
        inputs: tr.inputs,
    };
    let mut o = 0;
    for (i, e) in model.dynamics.iter().enumerate() {
        let len = model.states.get(i).map_or(0, |s| s.shape.len());
        let Some(out) = dx.get_mut(o..o + len) else {
            break;
        };
        match eval(&tr.mission.exprs, *e, &p) {
            Ok(v) if v.data.len() == len => out.copy_from_slice(&v.data),
            _ => out.iter_mut().for_each(|y| *y = f64::NAN),
        }
        o += len;
    }
}

/// A violation's size as the E0606 of either method writes it: `x` to 4 significant digits
/// (`864.2`, `0.08810`, `4971`), no more than the solver's tolerances make stable.
pub(crate) fn significant(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.digits$}")
}

/// Node lists as the E0606 of either method writes them: `0–3, 7, 9–12`.
pub(crate) fn ranges(ks: &[usize]) -> String {
    let mut out = Vec::new();
    let mut i = 0;
    while i < ks.len() {
        let mut j = i;
        while j + 1 < ks.len() && ks[j + 1] == ks[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            format!("{}", ks[i])
        } else {
            format!("{}–{}", ks[i], ks[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A coast (T = 0) from r0 = (0, 0, 100) m, v0 = (10, 0, 0) m/s under g = (0, 0, −2) m/s²:
    /// r(t) = r0 + v0·t + g·t²/2, v(t) = v0 + g·t, m constant, so that z(t) = 100 − t² reaches
    /// 0 at t = 10 s. RK4 integrates this quadratic exactly.
    const COAST: &str = "
mission Coast {
    frame up = z
    model point_mass(g = [0, 0, -2] m/s^2, alpha = 1e-4 s/m)
    initial { r = [0, 0, 100] m   v = [10, 0, 0] m/s   m = 1000 kg }
    minimize 0
    subject to {
        altitude(r) >= 0 m
    }
    convexify successive
    horizon { nodes = 11   time = 10 s }
}
";

    fn coast() -> (Mission, Vec<f64>, Vec<f64>, Vec<f64>) {
        let r = crate::check::check_source("coast.descent", COAST);
        let program = r.program.unwrap_or_else(|| panic!("{:#?}", r.diagnostics));
        let mission = program.missions[0].clone();
        let t: Vec<f64> = (0..11).map(|k| k as f64).collect();
        let mut x = Vec::new();
        let mut u = Vec::new();
        for &t in &t {
            x.extend([10.0 * t, 0.0, 100.0 - t * t, 10.0, 0.0, -2.0 * t, 1000.0]);
            u.extend([0.0; 3]);
        }
        (mission, t, x, u)
    }

    fn run_on(mission: &Mission, t: &[f64], x: &[f64], u: &[f64]) -> Checks {
        let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
        run(
            &Trajectory {
                mission,
                inputs: &inputs,
                t,
                tf: 10.0,
                x,
                u,
            },
            &CheckOptions::default(),
        )
    }

    #[test]
    fn the_exact_coast_holds_at_and_between_the_nodes() {
        let (m, t, x, u) = coast();
        let c = run_on(&m, &t, &x, &u);
        assert!(c.holds(), "{c:?}");
        assert!(c.violated.is_empty() && c.unchecked.is_empty(), "{c:?}");
        // RK4 is exact on a quadratic: only rounding is left.
        assert!(c.dynamics_residual < 1e-10, "{c:?}");
        assert!(c.final_state_error < 1e-10, "{c:?}");
        // z = 100 − t² ≥ 0 on the whole of [0, 10] s.
        assert_eq!(c.between_violation, 0.0, "{c:?}");
    }

    #[test]
    fn a_node_below_the_ground_and_a_velocity_jump_are_found_with_their_sizes() {
        let (m, t, mut x, u) = coast();
        // Node 3 at z = −2 m instead of 91 m: `altitude(r) >= 0 m` violated by 2 m there.
        x[3 * 7 + 2] = -2.0;
        // Node 6's v.x one m/s too fast: the interval 5→6 misses it by 1 m/s, the interval
        // 6→7 then lands 1 m too far.
        x[6 * 7 + 3] += 1.0;
        let c = run_on(&m, &t, &x, &u);
        assert_eq!(c.violated.len(), 1, "{c:?}");
        assert_eq!(c.violated[0].nodes, vec![3]);
        assert!((c.violated[0].worst - 2.0).abs() < 1e-12, "{c:?}");
        assert!((c.max_violation - 2.0).abs() < 1e-12, "{c:?}");
        // The defect at node 3 (z: 91 − (−2) = 93 m, also at node 4 from −2 m) dominates.
        assert!((c.dynamics_residual - 93.0).abs() < 1e-9, "{c:?}");
        assert!(!c.holds());
        assert_eq!(c.violated_nodes(), vec![3]);
    }
}
