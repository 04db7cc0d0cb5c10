//! What the lossless method adds to the post-solve checks ([`crate::solution::checks`]):
//! the relaxation's tightness, and E0606 when the solution is no trajectory of the mission.

use dsl::Diagnostic;

use super::NodeData;
use crate::lossless::recognize::LosslessProblem;
use crate::solution::checks::{ranges, significant};
use crate::solution::{Checks, Violated, DYNAMICS_TOLERANCE};

pub use runtime::checks::TIGHTNESS_TOLERANCE;

/// E0606: the lossless solution is not a trajectory of the mission: it violates the user's
/// constraints at some nodes, or its relaxation `‖u‖ ≤ σ` is loose (there the mass follows
/// `−α σ m`, not the model's `−α ‖T‖`: what W0601 used to report), or the model's dynamics
/// propagated from the nodes do not reach the next ones. Status `inaccurate`. Names each
/// violated constraint by its span with the nodes and the size of the violation.
pub fn e0606(
    lp: &LosslessProblem,
    c: &Checks,
    loose_nodes: &[usize],
    relaxation_gap: &[f64],
    d: &NodeData,
) -> Diagnostic {
    let ms = &lp.mission;
    let span_of = |ci: usize| ms.constraints.get(ci).map_or(ms.span, |c| c.span);
    let mut worst: Vec<&Violated> = c.violated.iter().collect();
    worst.sort_by(|a, b| b.worst_relative.total_cmp(&a.worst_relative));
    let mut nodes = c.violated_nodes();
    nodes.extend_from_slice(loose_nodes);
    nodes.sort_unstable();
    nodes.dedup();
    let tname = &ms.model.controls[lp.pm.thrust].name;
    let mname = &ms.model.states[lp.pm.m].name;
    let time = |k: usize| d.t.get(k).copied().unwrap_or(f64::NAN);
    let describe = |v: &Violated| {
        let unit = ms
            .constraints
            .get(v.constraint)
            .map(|con| match &con.expr {
                crate::ir::ConstraintExpr::Compare { lhs, .. } => ms.exprs.get(*lhs).dim,
                crate::ir::ConstraintExpr::Between { value, .. } => ms.exprs.get(*value).dim,
            })
            .map_or(String::new(), |d| d.si_unit());
        format!(
            "violated at {} node(s) ({}) by up to {} {unit} at node {} (t = {:.1} s), {:.1e} of its magnitude",
            v.nodes.len(),
            ranges(&v.nodes),
            significant(v.worst),
            v.worst_node,
            time(v.worst_node),
            v.worst_relative
        )
    };
    let loose = (!loose_nodes.is_empty()).then(|| {
        let (k, gap) = loose_nodes
            .iter()
            .map(|&k| (k, relaxation_gap.get(k).copied().unwrap_or(f64::NAN)))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        format!(
            "the relaxation ‖{tname}/{mname}‖ ≤ σ is loose at {} node(s) ({}): there the mass follows −α·σ·{mname}, not `der {mname} = −α‖{tname}‖`, by up to {:.1} % (node {k}, t = {:.1} s)",
            loose_nodes.len(),
            ranges(loose_nodes),
            100.0 * gap,
            time(k)
        )
    });
    let thrust_span = span_of(lp.thrust_constraint);
    let (span, label) = match (worst.first(), &loose) {
        (Some(v), _) => (span_of(v.constraint), describe(v)),
        (None, Some(l)) => (thrust_span, l.clone()),
        (None, None) => (
            thrust_span,
            format!(
                "the thrust bounds hold at the nodes, but the dynamics do not (residual {:.1e})",
                c.dynamics_relative
            ),
        ),
    };
    let mut what = Vec::new();
    if !c.violated.is_empty() {
        what.push(format!("{} constraint(s)", c.violated.len()));
    }
    if loose.is_some() || !c.dynamics_hold() {
        what.push("the model's dynamics".to_string());
    }
    let mut diag = Diagnostic::error(
        "E0606",
        format!(
            "the lossless solution of mission `{}` violates {} at {} node(s): not optimal (status inaccurate)",
            ms.name,
            what.join(" and "),
            nodes.len()
        ),
        span,
    )
    .with_label(label);
    for v in worst.iter().skip(1) {
        diag = diag.with_secondary(span_of(v.constraint), describe(v));
    }
    if let (Some(l), false) = (&loose, worst.is_empty()) {
        diag = diag.with_secondary(thrust_span, l.clone());
    }
    if !c.dynamics_hold() {
        let state = c
            .dynamics_worst
            .and_then(|(i, _)| ms.model.states.get(i))
            .map_or("a state", |s| s.name.as_str());
        let node = c.dynamics_worst.map_or(0, |w| w.1);
        diag = diag.with_note(format!(
            "the model's own `der` equations, propagated from each node, miss the next one by up to {:.1e} of `{state}`'s magnitude (at node {node}; tolerance {DYNAMICS_TOLERANCE:.0e})",
            c.dynamics_relative
        ));
    }
    if loose.is_some() {
        diag = diag.with_note("lossless convexification is exact only where ‖T/m‖ = σ (Açıkmeşe & Ploen 2007); known loose cases: an objective that does not reward less fuel (`minimize 0`, `maximize fuel`), a vertical descent from rest, above all with a pointing constraint (Açıkmeşe, Carson & Blackmore 2013)");
    }
    diag.with_help("under `convexify auto` this solution is the initial reference of successive convexification, which enforces the thrust bounds and the mass flow directly; or write `convexify successive`")
}
