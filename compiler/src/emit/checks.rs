//! The generated side of the post-solve checks' seam ([`runtime::checks::Checkable`]): what an
//! emitted crate runs after the lossless driver, so that its status is `descent solve`'s.
//!
//! The compiler's side (`solution::checks`) evaluates the IR; the code written here reads the
//! same values from straight-line functions ([`super::expr`], equal to the evaluator): each
//! side of each user constraint in physical units (`T`, not `u = T/m`; `norm(T)` is the
//! thrust's norm, not σ), and the model's `der` equations for RK4. The constraints' template
//! (where each holds, its comparisons, whether it is checked between nodes, the variables that
//! floor its scale) is [`crate::solution::checks::template`]'s, written out as data, so both
//! sides check the same comparisons by construction.

use std::fmt::Write as _;

use runtime::checks::{CheckTemplate, Entries};

use super::expr::{entries, function, function_on_trajectory, ExprCodeError, Layout};
use super::lossless::{at_code, SpanText, Unsupported};
use crate::ir::{ExprId, Mission};
use crate::solution::checks::{sides, template};

fn entries_code(es: &[Entries]) -> String {
    let items: Vec<String> = es
        .iter()
        .map(|e| format!("checks::Entries {{ offset: {}, len: {} }}", e.offset, e.len))
        .collect();
    format!("vec![{}]", items.join(", "))
}

/// The checks' part of an emitted crate's `src/lib.rs`: `CONSTRAINTS` (each constraint's span
/// text), `check_template()`, the table of side functions `SIDES`, `OnTrajectory` (the mission
/// on one solved trajectory, `impl Checkable`) and the generated functions in `mod checked`.
pub fn generate(ms: &Mission, span_text: SpanText) -> Result<String, Unsupported> {
    let layout = Layout::of(ms);
    let tpl: CheckTemplate = template(ms);
    let mut code = String::new();

    // The span texts, by which a violation is named.
    let mut texts = String::new();
    for c in &ms.constraints {
        let _ = writeln!(texts, "    {:?},", span_text(c.span));
    }
    let _ = writeln!(
        code,
        "/// The mission's constraints in order, as `file:line text`: what [`Solution::violations`]\n\
         /// names them by (`runtime::checks::Violated::constraint` indexes this).\n\
         pub const CONSTRAINTS: &[&str] = &[\n{texts}];\n"
    );

    // The template, from the compiler's.
    let mut constraints = String::new();
    for (c, con) in ms.constraints.iter().zip(&tpl.constraints) {
        let pairs: Vec<String> = con
            .pairs
            .iter()
            .map(|p| {
                format!(
                    "checks::Pair {{ rel: Relation::{:?}, lhs: {}, rhs: {} }}",
                    p.rel, p.lhs, p.rhs
                )
            })
            .collect();
        let _ = writeln!(
            constraints,
            "            // {}\n            checks::Constraint {{\n                at: {},\n                pairs: vec![{}],\n                between: {},\n                floor_states: {},\n                floor_controls: {},\n            }},",
            span_text(c.span),
            at_code(con.at),
            pairs.join(", "),
            con.between,
            entries_code(&con.floor_states),
            entries_code(&con.floor_controls),
        );
    }
    let _ = writeln!(
        code,
        "/// What the post-solve checks know of the mission besides its values (`descent emit` wrote\n\
         /// it from the compiler's own): the states' entries, the controls' count and, per user\n\
         /// constraint, where it holds, its comparisons `lhs rel rhs` with their sizes, whether it\n\
         /// is checked between nodes, and the variables in its dimension (the floor of its scale).\n\
         fn check_template() -> CheckTemplate {{\n    CheckTemplate {{\n        states: {},\n        controls: {},\n        constraints: vec![\n{constraints}        ],\n    }}\n}}\n",
        entries_code(&tpl.states),
        tpl.controls,
    );

    // One generated function per distinct side, in physical units.
    let err = |e: ExprCodeError, c: usize| Unsupported {
        what: e.what,
        span: ms.constraints.get(c).map_or(ms.span, |c| c.span),
    };
    let mut functions: Vec<(ExprId, String)> = Vec::new();
    let mut table = String::new();
    for (ci, con) in ms.constraints.iter().enumerate() {
        let mut pairs = Vec::new();
        for (l, _, r) in sides(&con.expr) {
            let mut names = Vec::new();
            for e in [l, r] {
                let name = format!("c{}", e.0);
                if !functions.iter().any(|(x, _)| *x == e) {
                    let doc = format!(
                        "A side of {} ({} entries), physical units.",
                        span_text(con.span),
                        entries(ms, &[e])
                    );
                    let f = function_on_trajectory(ms, &layout, &name, &doc, &[e])
                        .map_err(|x| err(x, ci))?;
                    functions.push((e, f));
                }
                names.push(format!("checked::{name}"));
            }
            pairs.push(format!("[{}]", names.join(", ")));
        }
        let _ = writeln!(
            table,
            "    // {}\n    &[{}],",
            span_text(con.span),
            pairs.join(", ")
        );
    }
    let _ = writeln!(
        code,
        "/// Each constraint's comparisons: the generated functions of their sides, `[lhs, rhs]`.\n\
         const SIDES: &[&[[Leaf; 2]]] = &[\n{table}];\n"
    );

    // The model's `der` equations, every state's in order.
    let nx = tpl.n_x();
    if entries(ms, &ms.model.dynamics) != nx {
        return Err(Unsupported {
            what: "a model whose `der` equations do not give every state".into(),
            span: ms.span,
        });
    }
    let doc = format!(
        "The model's `der` equations at `x.now` ({nx} entries, the states' order): {}.",
        ms.model
            .dynamics_spans
            .iter()
            .map(|&s| format!("`{}`", span_text(s)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let der = function(ms, &layout, "der", &doc, &ms.model.dynamics).map_err(|x| Unsupported {
        what: x.what,
        span: ms.span,
    })?;

    code.push_str(SEAM);
    code.push_str(
        "/// The constraints' sides and the dynamics as straight-line code (`descent emit`: each\n\
         /// equals the compiler's evaluator, operation for operation).\n\
         #[allow(clippy::approx_constant, clippy::excessive_precision)]\n\
         mod checked {\n    use super::Point;\n\n",
    );
    for f in functions.iter().map(|(_, f)| f).chain([&der]) {
        for line in f.lines() {
            if line.is_empty() {
                code.push('\n');
            } else {
                let _ = writeln!(code, "    {line}");
            }
        }
        code.push('\n');
    }
    code.push_str("}\n");
    Ok(code)
}

/// The mission-independent part: the seam's implementation over the generated functions.
const SEAM: &str = r#"/// The mission on one solved trajectory: what runtime's post-solve checks read
/// (`runtime::checks::Checkable`, the seam `descent solve`'s checks run over too).
struct OnTrajectory<'a> {
    p: &'a [f64],
    template: &'a CheckTemplate,
    trajectory: checks::Trajectory<'a>,
}

/// A node of the checks as the generated functions read it (`None` unless it has the model's
/// entries).
fn generated_node<'a>(n: &checks::Node<'a>) -> Option<Node<'a>> {
    (n.x.len() == N_X && n.u.len() == N_U).then_some(Node {
        s: n.x,
        c: n.u,
        t: n.t,
    })
}

impl Checkable for OnTrajectory<'_> {
    fn template(&self) -> &CheckTemplate {
        self.template
    }

    fn trajectory(&self) -> checks::Trajectory<'_> {
        self.trajectory
    }

    fn side(
        &self,
        constraint: usize,
        pair: usize,
        side: Side,
        at: &checks::Point<'_>,
        out: &mut [f64],
    ) -> bool {
        let Some(f) = SIDES.get(constraint).and_then(|c| c.get(pair)) else {
            return false;
        };
        let f = match side {
            Side::Lhs => f[0],
            Side::Rhs => f[1],
        };
        let (Some(now), Some(first), Some(last)) = (
            generated_node(&at.now),
            generated_node(&at.first),
            generated_node(&at.last),
        ) else {
            return false;
        };
        // At a node, the whole trajectory (what `integral` and `rate` read); between nodes
        // only constraints without them are checked.
        let (k, all) = match at.node {
            Some(k) => (
                k,
                Trajectory {
                    s: self.trajectory.x,
                    c: self.trajectory.u,
                    t: self.trajectory.t,
                },
            ),
            None => (0, Trajectory::EMPTY),
        };
        f(
            &Point {
                now,
                first,
                last,
                p: self.p,
                tf: at.tf,
                k,
                all,
            },
            out,
        );
        true
    }

    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let Some(now) = generated_node(&checks::Node { x, u, t }) else {
            dx.iter_mut().for_each(|d| *d = f64::NAN);
            return;
        };
        checked::der(
            &Point {
                now,
                first: now,
                last: now,
                p: self.p,
                tf: self.trajectory.tf,
                k: 0,
                all: Trajectory::EMPTY,
            },
            dx,
        );
    }
}

"#;
