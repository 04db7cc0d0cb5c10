//! What the post-solve checks of a successive solution say in words: E0606 when the loop
//! converged to a point that violates the user's constraints (or the model's dynamics) at
//! some nodes, and E0601 when a constraint violated at the first node reads only values that
//! `initial` fixes, so that no trajectory can satisfy it.
//!
//! Why a converged loop can violate a constraint: every nonconvex constraint is linearized
//! about the reference with a penalized ℓ1 buffer (runtime/src/successive/subproblem.rs), and
//! the loop's stopping rule reads the virtual control and the step, not the buffers. A loop
//! that stops with a positive buffer has reached a stationary point of the penalized problem
//! that is not feasible for the original one (Mao, Szmuk & Açıkmeşe 2016: an
//! infeasible stationary point). The checks, which evaluate the user's constraints on the
//! trajectory independently of the subproblem, find it.

use dsl::Diagnostic;

use crate::analysis::deps::{self, Deps};
use crate::ir::{At, ConstraintExpr, Mission, Node, Relation};
use crate::solution::checks::{ranges, significant};
use crate::solution::{Checks, Violated, DYNAMICS_TOLERANCE};

/// The states that `initial { s = … }` fixes whole to a value of the inputs and constants
/// (bit `i` for state `i`).
fn fixed_initial_states(ms: &Mission, dps: &[Deps]) -> u64 {
    let mut fixed = 0u64;
    for c in &ms.constraints {
        let ConstraintExpr::Compare {
            lhs,
            rel: Relation::Eq,
            rhs,
        } = &c.expr
        else {
            continue;
        };
        let state = match (c.at, ms.exprs.node(*lhs)) {
            (At::Initial, Node::State(i)) => Some(*i),
            (_, Node::Initial(e)) => match ms.exprs.node(*e) {
                Node::State(i) => Some(*i),
                _ => None,
            },
            _ => None,
        };
        let param = dps.get(rhs.0 as usize).is_some_and(|d| d.is_param());
        if let (Some(i), true) = (state, param) {
            if i < 64 {
                fixed |= 1 << i;
            }
        }
    }
    fixed
}

/// Whether constraint `ci` at the first node reads only values fixed before solving: the
/// inputs, constants, `t = 0` and states that `initial` fixes; no control, `tf`, `integral`,
/// `rate`, `initial(…)` or `final(…)`.
fn fixed_at_start(ms: &Mission, dps: &[Deps], fixed: u64, ci: usize) -> bool {
    let Some(c) = ms.constraints.get(ci) else {
        return false;
    };
    // Deps has a bit for the first 64 states and controls only.
    if matches!(c.at, At::Final) || ms.model.states.len() > 64 || ms.model.controls.len() > 64 {
        return false;
    }
    crate::solution::checks::sides(&c.expr)
        .iter()
        .flat_map(|&(l, _, r)| [l, r])
        .all(|e| {
            dps.get(e.0 as usize).is_some_and(|d| {
                d.controls == 0 && !d.tf && !d.aggregate && !d.endpoint && d.states & !fixed == 0
            })
        })
}

/// The constraints violated at the first node that read only values `initial` fixes: no
/// trajectory satisfies them, whatever the method (the subproblem's row at node 0 is the
/// constraint itself there, its linearization exact at the fixed state, and only its buffer
/// can absorb the violation).
pub fn violated_at_start<'c>(ms: &Mission, c: &'c Checks) -> Vec<&'c Violated> {
    let dps = deps::all(&ms.exprs);
    let fixed = fixed_initial_states(ms, &dps);
    c.violated
        .iter()
        .filter(|v| v.nodes.first() == Some(&0) && fixed_at_start(ms, &dps, fixed, v.constraint))
        .collect()
}

/// The constraints [`violated_at_start`] decides on: each reads at the first node only values
/// fixed before solving (what an emitted crate holds as a constant list, to decide
/// infeasibility at t = 0 as `descent solve` does).
pub fn decided_at_start(ms: &Mission) -> Vec<usize> {
    let dps = deps::all(&ms.exprs);
    let fixed = fixed_initial_states(ms, &dps);
    (0..ms.constraints.len())
        .filter(|&ci| fixed_at_start(ms, &dps, fixed, ci))
        .collect()
}

/// The SI unit of a constraint's value (its left side, or the bounded value).
fn unit(ms: &Mission, ci: usize) -> String {
    ms.constraints
        .get(ci)
        .map(|con| match &con.expr {
            ConstraintExpr::Compare { lhs, .. } => ms.exprs.get(*lhs).dim,
            ConstraintExpr::Between { value, .. } => ms.exprs.get(*value).dim,
        })
        .map_or(String::new(), |d| d.si_unit())
}

/// ` m/s` after a number; nothing for a dimensionless value (an angle is in rad).
fn with_space(unit: String) -> String {
    if unit.is_empty() {
        unit
    } else {
        format!(" {unit}")
    }
}

/// E0601: `violated` (from [`violated_at_start`], not empty) cannot hold at t = 0.
pub fn e0601_at_start(ms: &Mission, violated: &[&Violated]) -> Diagnostic {
    let span_of = |ci: usize| ms.constraints.get(ci).map_or(ms.span, |c| c.span);
    let fixed: Vec<&str> = {
        let dps = deps::all(&ms.exprs);
        let read = violated
            .iter()
            .filter_map(|v| ms.constraints.get(v.constraint))
            .flat_map(|c| crate::solution::checks::sides(&c.expr))
            .flat_map(|(l, _, r)| [l, r])
            .filter_map(|e| dps.get(e.0 as usize))
            .fold(0u64, |a, d| a | d.states);
        let bits = fixed_initial_states(ms, &dps) & read;
        ms.model
            .states
            .iter()
            .enumerate()
            .filter(|(i, _)| *i < 64 && bits & (1 << i) != 0)
            .map(|(_, s)| s.name.as_str())
            .collect()
    };
    let label = |v: &Violated| {
        let at0 = if v.worst_node == 0 {
            format!(
                ": by {}{} ({:.1e} of its magnitude)",
                significant(v.worst),
                with_space(unit(ms, v.constraint)),
                v.worst_relative
            )
        } else {
            String::new()
        };
        format!("violated at t = 0, where it reads only values that `initial` fixes{at0}")
    };
    let first = violated.first().map(|v| v.constraint).unwrap_or(0);
    let mut d = Diagnostic::error(
        "E0601",
        format!("mission `{}` is infeasible", ms.name),
        span_of(first),
    )
    .with_label(violated.first().map_or(String::new(), |v| label(v)));
    for v in violated.iter().skip(1) {
        d = d.with_secondary(span_of(v.constraint), label(v));
    }
    d.with_note(format!(
        "at the first node this constraint depends on no control, no `tf` and only on the states \
         that `initial` fixes ({}): its value there is known before solving, so no trajectory \
         satisfies it",
        fixed
            .iter()
            .map(|s| format!("`{s}`"))
            .collect::<Vec<_>>()
            .join(", ")
    ))
    .with_help("change the initial state, or let the constraint start later (`during`)")
}

/// E0606 for a converged successive solution whose checks fail: each violated constraint by
/// its span with its nodes, times and the size of the violation (SI and relative), and the
/// dynamics' residual when it is too large.
pub fn e0606(ms: &Mission, c: &Checks, t: &[f64]) -> Diagnostic {
    let span_of = |ci: usize| ms.constraints.get(ci).map_or(ms.span, |c| c.span);
    let mut worst: Vec<&Violated> = c.violated.iter().collect();
    worst.sort_by(|a, b| b.worst_relative.total_cmp(&a.worst_relative));
    let time = |k: usize| t.get(k).copied().unwrap_or(f64::NAN);
    let describe = |v: &Violated| {
        format!(
            "violated at {} node(s) ({}) by up to {}{} at node {} (t = {:.1} s), {:.1e} of its magnitude",
            v.nodes.len(),
            ranges(&v.nodes),
            significant(v.worst),
            with_space(unit(ms, v.constraint)),
            v.worst_node,
            time(v.worst_node),
            v.worst_relative
        )
    };
    let mut what = Vec::new();
    if !c.violated.is_empty() {
        what.push(format!("{} constraint(s)", c.violated.len()));
    }
    if !c.dynamics_hold() {
        what.push("the model's dynamics".to_string());
    }
    let nodes = c.violated_nodes();
    let (span, label) = match worst.first() {
        Some(v) => (span_of(v.constraint), describe(v)),
        None => (
            ms.model.span,
            format!(
                "the constraints hold at the nodes, but the dynamics do not (residual {:.1e})",
                c.dynamics_relative
            ),
        ),
    };
    let mut d = Diagnostic::error(
        "E0606",
        format!(
            "the successive solution of mission `{}` violates {} at {} node(s): not optimal (status inaccurate)",
            ms.name,
            what.join(" and "),
            nodes.len()
        ),
        span,
    )
    .with_label(label);
    for v in worst.iter().skip(1) {
        d = d.with_secondary(span_of(v.constraint), describe(v));
    }
    if !c.dynamics_hold() {
        let state = c
            .dynamics_worst
            .and_then(|(i, _)| ms.model.states.get(i))
            .map_or("a state", |s| s.name.as_str());
        let node = c.dynamics_worst.map_or(0, |w| w.1);
        d = d.with_note(format!(
            "the model's own `der` equations, propagated from each node, miss the next one by up to {:.1e} of `{state}`'s magnitude (at node {node}; tolerance {DYNAMICS_TOLERANCE:.0e})",
            c.dynamics_relative
        ));
    }
    if !c.violated.is_empty() {
        d = d.with_note(
            "the loop converged with a linearized constraint's penalized buffer above zero: a \
             stationary point of the penalized problem that is not feasible for the mission \
             (Mao, Szmuk & Açıkmeşe 2016)",
        );
    }
    d.with_help(
        "the constraints may leave no trajectory near this one: loosen the named constraint, \
         or start from another `guess { … }`",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mission(initial: &str) -> Mission {
        let text = format!(
            "model glider {{\n    state x: vec2[m]\n    state u: vec2[m/s]\n    control a: vec2[m/s^2]\n    der x = u\n    der u = a\n}}\nmission M {{\n    model glider\n    initial {{ {initial} }}\n    final {{ x = [0, 0] m }}\n    minimize integral(norm(a))\n    subject to {{\n        norm(u) >= 4 m/s\n        norm(a) <= 1 m/s^2\n    }}\n    horizon {{ nodes = 11   time = 15 s }}\n    convexify successive\n}}\n"
        );
        let r = crate::check::check_source("m.descent", &text);
        let p = r.program.unwrap_or_else(|| panic!("{:#?}", r.diagnostics));
        p.missions.into_iter().next().expect("mission")
    }

    /// Checks with each of `constraints` violated at node 0.
    fn at_node_0(constraints: &[usize]) -> Checks {
        Checks {
            violated: constraints
                .iter()
                .map(|&ci| Violated {
                    constraint: ci,
                    nodes: vec![0],
                    worst: 1.0,
                    worst_relative: 0.25,
                    worst_node: 0,
                })
                .collect(),
            ..Default::default()
        }
    }

    /// Only a constraint that reads no control and only states `initial` fixes is decided at
    /// t = 0: `norm(u) >= 4 m/s` when `u` is fixed, not when only `x` is; never the bound on
    /// the control.
    #[test]
    fn only_constraints_of_the_fixed_initial_state_are_decided_at_the_start() {
        let fixed = mission("x = [-60, 0] m   u = [3, 0] m/s");
        let free = mission("x = [-60, 0] m");
        for (ms, expect_speed) in [(&fixed, true), (&free, false)] {
            let all: Vec<usize> = (0..ms.constraints.len()).collect();
            let checks = at_node_0(&all);
            let decided: Vec<usize> = violated_at_start(ms, &checks)
                .iter()
                .map(|v| v.constraint)
                .collect();
            let speed = ms
                .constraints
                .iter()
                .position(|c| matches!(c.at, At::Path(_)))
                .expect("the speed bound");
            // Its own `initial` conditions hold trivially; of the path constraints only the
            // speed bound may be decided (the pull reads a control).
            assert_eq!(decided.contains(&speed), expect_speed, "{decided:?}");
            assert!(decided
                .iter()
                .all(|&ci| !matches!(ms.constraints[ci].at, At::Path(_)) || ci == speed));
        }
    }
}
