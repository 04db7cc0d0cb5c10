//! One solution for every method: what a solve returns, in the model's own variables.
//!
//! Each method inverts its lowering next to the lowering that made its variables (like a
//! CVXPY reduction's `invert`): lossless maps (z, u, σ) back (`m = e^z`, `T = u·m`,
//! [`crate::lossless`]), successive convexification unscales its scaled variables
//! ([`crate::successive`]). Both fill a [`Solution`]: node times, states and controls in model
//! order and physical units, the objective of every lexicographic stage, the scalar outputs, the
//! post-solve [`checks`] (one layer for both methods), the status they decide, and what the
//! method alone knows ([`Details`]). The report (`--json`), the trajectory file, the summary and
//! the plot are made from it, the same way whatever the method.

pub mod checks;
mod plot;

use dsl::Diagnostic;
use runtime::{
    FinalValue, Iterations, MaxViolation, Method, Named, ReportStatus, ReportWarning, SearchReport,
    SolveReport, StageReport, TimingMs, Trajectory,
};

pub use checks::{
    CheckOptions, Checks, Violated, ABSOLUTE_FLOOR, CONSTRAINT_TOLERANCE, DYNAMICS_TOLERANCE,
};

use crate::analysis::deps;
use crate::analysis::endpoint::{eval_at, Nodes};
use crate::ir::{Dim, ExprId, Mission, OutputKind, Shape, Tensor, Var};

/// One lexicographic stage of a solve (runtime's, which an emitted solver reports too).
pub use runtime::Stage;

/// What only the method that produced a solution knows.
#[derive(Debug, Clone)]
pub enum Details {
    Lossless(Box<crate::lossless::LosslessDetails>),
    Successive(Box<crate::successive::SuccessiveDetails>),
}

/// A solved mission (optimal or not: a solution that is no answer still reports what it
/// knows, with its status).
#[derive(Debug, Clone)]
pub struct Solution {
    pub mission: String,
    pub method: Method,
    /// What the solution is: `optimal` only when the method converged and the user's
    /// constraints and the model's dynamics hold at the nodes ([`checks`]).
    pub status: ReportStatus,
    pub tf: f64,
    pub nodes: usize,
    /// Node times, s.
    pub t: Vec<f64>,
    /// States at every node, node-major, each node in model order, SI.
    pub x: Vec<f64>,
    /// Controls at every node, likewise.
    pub u: Vec<f64>,
    pub n_x: usize,
    pub n_u: usize,
    /// Every lexicographic stage's objective at the solution (SI).
    pub objective: Vec<f64>,
    /// Every stage that ran, in order (one for a single objective).
    pub stages: Vec<Stage>,
    /// Scalar outputs (`fuel`), SI, in declaration order.
    pub outputs: Vec<(String, f64)>,
    /// Interior-point iterations over every solve, and the outer iterations (tf-search
    /// evaluations, SCvx iterations).
    pub iterations: Iterations,
    pub timing: TimingMs,
    pub checks: Checks,
    /// Warnings and errors about the solution (E0606, W0602, W0603).
    pub diagnostics: Vec<Diagnostic>,
    pub details: Details,
    pub(crate) mission_ir: Box<Mission>,
    pub(crate) inputs: Vec<Tensor>,
}

/// The objectives (every stage) and the scalar outputs of a trajectory in model order.
pub(crate) fn evaluate(
    mission: &Mission,
    inputs: &[Tensor],
    t: &[f64],
    x: &[f64],
    u: &[f64],
    tf: f64,
) -> (Vec<f64>, Vec<(String, f64)>) {
    let model = &mission.model;
    let states = checks::tensors(&model.states, x, t.len());
    let controls = checks::tensors(&model.controls, u, t.len());
    let nodes = Nodes {
        states: &states,
        controls: &controls,
        times: t,
        tf,
        inputs,
    };
    let dps = deps::all(&mission.exprs);
    let last = t.len().saturating_sub(1);
    let scalar = |e| {
        eval_at(&mission.exprs, &dps, e, &nodes, last)
            .ok()
            .filter(|v| v.data.len() == 1)
            .map(|v| v.data[0])
    };
    let objectives = mission
        .objectives
        .iter()
        .map(|o| scalar(o.value).unwrap_or(f64::NAN))
        .collect();
    let outputs = model
        .outputs
        .iter()
        .filter(|o| o.kind == OutputKind::Scalar)
        .filter_map(|o| Some((o.name.clone(), scalar(o.value)?)))
        .collect();
    (objectives, outputs)
}

/// Runs the [`checks`] on a trajectory in model order.
pub(crate) fn check(
    mission: &Mission,
    inputs: &[Tensor],
    t: &[f64],
    x: &[f64],
    u: &[f64],
    tf: f64,
    opts: &CheckOptions,
) -> Checks {
    checks::run(
        &checks::Trajectory {
            mission,
            inputs,
            t,
            tf,
            x,
            u,
        },
        opts,
    )
}

/// The offset of variable `i` in one node's flat values.
fn offset(vars: &[Var], i: usize) -> usize {
    vars.iter().take(i).map(|v| v.shape.len()).sum()
}

/// Column suffixes of a variable: none for a scalar, `w x y z` for a 4-vector (a unit
/// quaternion, scalar first: LANGUAGE.md), `x y z` up to 3 components, indices beyond.
fn suffixes(len: usize) -> Option<Vec<String>> {
    match len {
        1 => None,
        4 => Some(
            runtime::QUAT_SUFFIXES
                .iter()
                .map(|s| s.to_string())
                .collect(),
        ),
        n => Some(runtime::vector_suffixes(n)),
    }
}

impl Solution {
    /// The model the solution is in (its states, controls and outputs).
    pub fn mission_ir(&self) -> &Mission {
        &self.mission_ir
    }

    /// The input values the mission was solved with, in declaration order.
    pub fn inputs(&self) -> &[Tensor] {
        &self.inputs
    }

    /// The lossless method's own results, when the solution is lossless.
    pub fn lossless(&self) -> Option<&crate::lossless::LosslessDetails> {
        match &self.details {
            Details::Lossless(d) => Some(d),
            Details::Successive(_) => None,
        }
    }

    /// Successive convexification's own results, when the solution is successive.
    pub fn successive(&self) -> Option<&crate::successive::SuccessiveDetails> {
        match &self.details {
            Details::Successive(d) => Some(d),
            Details::Lossless(_) => None,
        }
    }

    /// The solution can be flown as reported: status `optimal`.
    pub fn is_optimal(&self) -> bool {
        self.status == ReportStatus::Optimal
    }

    /// Every node where the solution is no trajectory of the mission: a constraint
    /// violated, a loose lossless relaxation, or (only when neither) the dynamics' worst node.
    pub fn violated_nodes(&self) -> Vec<usize> {
        let mut ks = self.checks.violated_nodes();
        if let Some(d) = self.lossless() {
            ks.extend_from_slice(&d.loose_nodes);
            ks.sort_unstable();
            ks.dedup();
        }
        ks
    }

    /// The value of a scalar output (`fuel`).
    pub fn output(&self, name: &str) -> Option<f64> {
        self.outputs.iter().find(|o| o.0 == name).map(|o| o.1)
    }

    /// State `name` at node `k` (its components).
    pub fn state(&self, name: &str, k: usize) -> Option<&[f64]> {
        let vars = &self.mission_ir.model.states;
        let i = vars.iter().position(|v| v.name == name)?;
        self.state_at(i, k)
    }

    /// Control `name` at node `k` (its components).
    pub fn control(&self, name: &str, k: usize) -> Option<&[f64]> {
        let vars = &self.mission_ir.model.controls;
        let i = vars.iter().position(|v| v.name == name)?;
        self.control_at(i, k)
    }

    /// State `i` (index into the model's states) at node `k`.
    pub fn state_at(&self, i: usize, k: usize) -> Option<&[f64]> {
        let vars = &self.mission_ir.model.states;
        let base = k * self.n_x + offset(vars, i);
        self.x.get(base..base + vars.get(i)?.shape.len())
    }

    /// Control `i` (index into the model's controls) at node `k`.
    pub fn control_at(&self, i: usize, k: usize) -> Option<&[f64]> {
        let vars = &self.mission_ir.model.controls;
        let base = k * self.n_u + offset(vars, i);
        self.u.get(base..base + vars.get(i)?.shape.len())
    }

    /// The `--json` report (DESIGN.md contract).
    pub fn report(&self) -> SolveReport {
        let mut outputs = Named::new();
        for (n, v) in &self.outputs {
            outputs.push(n.clone(), *v);
        }
        let mut final_state = Named::new();
        if let Some(last) = self.nodes.checked_sub(1) {
            for (i, s) in self.mission_ir.model.states.iter().enumerate() {
                if let Some(v) = self.state_at(i, last) {
                    let fv = match v {
                        [x] if s.shape == Shape::Scalar => FinalValue::Scalar(*x),
                        _ => FinalValue::Vector(v.to_vec()),
                    };
                    final_state.push(s.name.clone(), fv);
                }
            }
        }
        // Every stage that ran, whenever the objective is lexicographic (a failed stage ends
        // the run: the later ones are absent).
        let stages = if self.stages.len() > 1 || self.objective.len() > 1 {
            self.stages
                .iter()
                .map(|st| StageReport {
                    status: st.status,
                    objective: st.objective,
                    iterations: st.iterations,
                })
                .collect()
        } else {
            Vec::new()
        };
        let violated = self.violated_nodes();
        let warnings = self
            .diagnostics
            .iter()
            .map(|d| ReportWarning {
                code: d.code.to_string(),
                message: d.message.clone(),
                nodes: if d.code == "E0606" {
                    violated.iter().map(|&k| k as u32).collect()
                } else {
                    Vec::new()
                },
            })
            .collect();
        SolveReport {
            mission: self.mission.clone(),
            status: self.status,
            method: self.method,
            tf: self.tf,
            nodes: self.nodes,
            objective: self.objective.clone(),
            outputs,
            final_state,
            iterations: self.iterations,
            timing_ms: self.timing,
            max_violation: MaxViolation {
                dynamics: self.checks.dynamics_residual,
                constraints: self.checks.max_violation,
            },
            max_relative_violation: MaxViolation {
                dynamics: self.checks.dynamics_relative,
                constraints: self.checks.max_violation_relative,
            },
            warnings,
            stages,
            search: match &self.details {
                Details::Successive(d) => d
                    .search
                    .iter()
                    .map(|t| SearchReport {
                        tf: t.tf,
                        status: t.status,
                        objective: t.objective,
                        iterations: t.iterations,
                    })
                    .collect(),
                Details::Lossless(_) => Vec::new(),
            },
        }
    }

    /// One row per node: `t`, every state component, every control component (physical:
    /// thrust in N, mass in kg, whatever the method), every node-wise output; columns `r.x`,
    /// `q.w`, `m` (DESIGN.md).
    pub fn trajectory(&self) -> Trajectory {
        let mut tr = Trajectory::new(self.t.clone());
        let ms = &*self.mission_ir;
        let model = &ms.model;
        let n = self.nodes.min(self.t.len());
        let mut push = |name: &str, dim: Dim, len: usize, values: &[f64]| {
            let unit = dim.si_unit();
            let _ = match suffixes(len) {
                None => tr.push_column(name, unit, values.to_vec()),
                Some(sfx) => tr.push_vector(name, &unit, &sfx, values),
            };
        };
        for (vars, flat, width) in [
            (&model.states, &self.x, self.n_x),
            (&model.controls, &self.u, self.n_u),
        ] {
            let mut off = 0;
            for v in vars {
                let len = v.shape.len();
                let values: Vec<f64> = (0..n)
                    .flat_map(|k| {
                        let base = k * width + off;
                        (base..base + len).map(|j| flat.get(j).copied().unwrap_or(f64::NAN))
                    })
                    .collect();
                push(&v.name, v.dim, len, &values);
                off += len;
            }
        }
        // Node-wise outputs.
        for o in model
            .outputs
            .iter()
            .filter(|o| o.kind == OutputKind::Nodewise)
        {
            let Some(vals) = self.at_nodes(o.value) else {
                continue;
            };
            let len = vals.first().map_or(0, |v| v.data.len());
            if len == 0 || vals.iter().any(|v| v.data.len() != len) {
                continue;
            }
            let flat: Vec<f64> = vals.iter().flat_map(|v| v.data.iter().copied()).collect();
            push(&o.name, o.dim, len, &flat);
        }
        tr
    }

    /// `e` (an expression of the mission's arena) at every node; `None` where it does not
    /// evaluate at some node (the trajectory's outputs, the plot's panels).
    pub(crate) fn at_nodes(&self, e: ExprId) -> Option<Vec<Tensor>> {
        let ms = &*self.mission_ir;
        let n = self.nodes.min(self.t.len());
        let states = checks::tensors(&ms.model.states, &self.x, n);
        let controls = checks::tensors(&ms.model.controls, &self.u, n);
        let nodes = Nodes {
            states: &states,
            controls: &controls,
            times: &self.t[..n],
            tf: self.tf,
            inputs: &self.inputs,
        };
        let dps = deps::all(&ms.exprs);
        (0..n)
            .map(|k| eval_at(&ms.exprs, &dps, e, &nodes, k).ok())
            .collect()
    }

    /// A short human summary (what `descent solve` prints without `--json`).
    pub fn summary(&self) -> String {
        let method = match self.method {
            Method::Lossless => "lossless",
            Method::Successive => "successive",
        };
        let mut s = format!(
            "mission {}: {} ({method}), tf = {:.4} s, {} nodes\n",
            self.mission,
            status_word(self.status),
            self.tf,
            self.nodes
        );
        for (j, v) in self.objective.iter().enumerate() {
            s += &format!("  objective {}: {v:.6}\n", j + 1);
        }
        if self.stages.len() > 1 {
            for (j, st) in self.stages.iter().enumerate() {
                s += &format!(
                    "  stage {}: {}, objective {:.6}{} ({} outer, {} interior-point iterations)\n",
                    j + 1,
                    status_word(st.status),
                    st.objective,
                    st.bound
                        .map_or(String::new(), |b| format!(", then kept within {b:.6}")),
                    st.iterations.outer,
                    st.iterations.solver
                );
            }
        }
        for (n, v) in &self.outputs {
            s += &format!("  {n} = {v:.4}\n");
        }
        if let Some(last) = self.nodes.checked_sub(1) {
            for (i, v) in self.mission_ir.model.states.iter().enumerate() {
                if let (Shape::Scalar, Some([x])) = (v.shape, self.state_at(i, last)) {
                    s += &format!("  final {} = {x:.3} {}\n", v.name, v.dim.si_unit());
                }
            }
        }
        let c = &self.checks;
        s += &format!(
            "  checks: max constraint violation {:.2e} (relative) at the nodes, {:.2e} (SI) between them; dynamics residual {:.2e} (relative), open-loop final-state error {:.2e} (relative)\n",
            c.max_violation_relative, c.between_violation, c.dynamics_relative, c.final_state_error_relative
        );
        match &self.details {
            Details::Lossless(d) => s += &d.summary_lines(),
            Details::Successive(d) => s += &d.summary_lines(),
        }
        s += &format!(
            "  {} interior-point iterations; compile {:.1} ms, solve {:.1} ms, total {:.1} ms\n",
            self.iterations.solver, self.timing.compile, self.timing.solve, self.timing.total
        );
        s
    }
}

/// The contract's word for a status.
pub fn status_word(s: ReportStatus) -> &'static str {
    match s {
        ReportStatus::Optimal => "optimal",
        ReportStatus::Infeasible => "infeasible",
        ReportStatus::Inaccurate => "inaccurate",
        ReportStatus::MaxIterations => "max_iterations",
        ReportStatus::Failed => "failed",
    }
}
