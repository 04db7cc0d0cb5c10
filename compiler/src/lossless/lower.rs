//! Lowering of a lossless problem to a `runtime::ConeProgram`: structure once, fill from inputs.
//!
//! The emission engine is runtime's (`runtime::lossless::rows`: cone classes and their layout,
//! row and variable scaling, the thrust and mass-band rows, the dynamics rows, goals and stage
//! bounds), shared with emitted solvers. This module is the compiler's side of its seam
//! ([`runtime::lossless::rows::LosslessMission`]): [`IrMission`] hands over the row templates
//! ([`template`]) and, per fill, the parameters and the constraints' forms by evaluating the IR
//! (`LosslessProblem::env`'s `lin`/`form`, `eval`); and [`row_name`], the mission's span and
//! words for a row's [`RowTag`] in reports.

use dsl::Span;
use runtime::lossless::drive::NodeData;
use runtime::lossless::rows::{
    self, Boundary, GoalKind, GoalTemplate, ItemTemplate, LosslessMission, MassNode,
    PointMassStates, Side, Template,
};
use runtime::lossless::Request;
use runtime::RowTag;

use crate::analysis::endpoint::{eval_at, Nodes};
use crate::ir::{At, Node, Relation, Tensor};
use crate::lossless::linear::NodeSel;
use crate::lossless::recognize::{Goal, ItemKind, LosslessProblem, Params};
use runtime::lossless::linear::{FormBuf, LinSink, Lins};

pub use runtime::lossless::rows::{slot_offset, Filled, LowerBound, LowerError, Options, PER_NODE};
/// Which approximation of the nonconvex thrust bounds a fill writes: the inner one (a
/// restriction: the tangent of `ρ2 e^{−z}` at `centre[k]`, the lower bound exact or the
/// second-order Taylor form, the mass band rows of A&P 2007 Eq. 34 discrete
/// ([`crate::lossless::recognize::MassBand`]) with `z ≥ ln m_dry` when a final mass bound is
/// kept) or the outer one (a relaxation: the secant over the mass band, the lower bound exact or
/// a quadratic below the exponential on the band, only band rows that every trajectory of the
/// user's problem meets). Defined in runtime, whose lossless engine asks for them.
pub use runtime::lossless::Approximation;

/// The fixed part of a lowered problem for one node count: runtime's structure and the row
/// templates it was built from.
#[derive(Debug, Clone)]
pub struct Structure {
    pub rows: rows::Structure,
    template: Template,
}

/// What varies between fills.
#[derive(Debug, Clone, Copy)]
pub struct FillArgs<'a> {
    pub tf: f64,
    pub inputs: &'a [Tensor],
    /// Lexicographic stage being solved (0-based).
    pub stage: usize,
    /// For every earlier stage j < stage: the bound its objective must keep (in the physical
    /// objective's units; ≤ for minimize, ≥ for maximize).
    pub bounds: &'a [f64],
    /// Leave out the final lower mass bounds (`final(m) >= m_dry`) while a minimum-fuel stage
    /// searches tf: they only bound the objective, so the search may ignore them and the
    /// driver checks them at the optimum (values only: the rows stay, deactivated).
    pub relax_final_mass: bool,
    /// Inner (restriction) or outer (relaxation) approximation of the thrust bounds.
    pub approximation: Approximation<'a>,
}

impl<'a> FillArgs<'a> {
    /// What runtime's engine needs of these arguments (the inputs go to the [`IrMission`]).
    pub fn request(&self) -> Request<'a> {
        Request {
            tf: self.tf,
            stage: self.stage,
            bounds: self.bounds,
            relax_final_mass: self.relax_final_mass,
            approximation: self.approximation,
        }
    }
}

/// The row templates of a lossless problem: its items and goals as plain data.
pub fn template(lp: &LosslessProblem) -> Template {
    let ms = &lp.mission;
    let dep = |e: crate::ir::ExprId| lp.deps.get(e.0 as usize).copied().unwrap_or_default();
    let items = lp
        .items
        .iter()
        .map(|it| ItemTemplate {
            constraint: it.constraint,
            kind: it.kind,
            rel: it.rel,
            at: it.at,
            once: it.once,
            time_dependent: dep(it.lhs).time || dep(it.rhs).time,
            mass_node: match ms.exprs.node(it.lhs) {
                Node::Final(_) => MassNode::Final,
                Node::Initial(_) => MassNode::Initial,
                _ => MassNode::Current,
            },
        })
        .collect();
    let goals = lp
        .goals
        .iter()
        .map(|g| match *g {
            Goal::FinalMass { sense, .. } => GoalTemplate {
                kind: GoalKind::FinalMass,
                sense,
            },
            Goal::Conic { sense, .. } => GoalTemplate {
                kind: GoalKind::Conic,
                sense,
            },
        })
        .collect();
    Template {
        point_mass: PointMassStates {
            r: lp.pm.r,
            v: lp.pm.v,
            m: lp.pm.m,
        },
        thrust_constraint: lp.thrust_constraint,
        items,
        goals,
    }
}

/// The compiler's side of the seam: a lossless problem at one set of inputs, read from the IR.
pub struct IrMission<'a> {
    pub lp: &'a LosslessProblem,
    pub inputs: &'a [Tensor],
    pub template: &'a Template,
}

impl IrMission<'_> {
    fn scalar_at_inputs(&self, e: crate::ir::ExprId) -> Option<f64> {
        crate::analysis::eval::eval(
            &self.lp.mission.exprs,
            e,
            &crate::analysis::eval::Point {
                inputs: self.inputs,
                ..crate::analysis::eval::Point::EMPTY
            },
        )
        .ok()
        .and_then(|t| t.data.first().copied())
    }

    /// The value of a point-mass state fixed by an `initial`/`final` condition
    /// `state = constant`.
    fn fixed_state(&self, state: Boundary, at: At) -> Option<[f64; 3]> {
        let lp = self.lp;
        let state = match state {
            Boundary::Position => lp.pm.r,
            Boundary::Velocity => lp.pm.v,
        };
        lp.items
            .iter()
            .filter(|it| it.at == at && it.rel == Relation::Eq)
            .filter(|it| matches!(lp.mission.exprs.node(it.lhs), Node::State(i) if *i == state))
            .find_map(|it| {
                crate::analysis::eval::eval(
                    &lp.mission.exprs,
                    it.rhs,
                    &crate::analysis::eval::Point {
                        inputs: self.inputs,
                        ..crate::analysis::eval::Point::EMPTY
                    },
                )
                .ok()
            })
            .and_then(|t| t.data.try_into().ok())
    }

    fn side(
        &self,
        item: usize,
        side: Side,
    ) -> Option<(&crate::lossless::recognize::Item, crate::ir::ExprId)> {
        let it = self.lp.items.get(item)?;
        Some((
            it,
            match side {
                Side::Lhs => it.lhs,
                Side::Rhs => it.rhs,
            },
        ))
    }
}

impl LosslessMission for IrMission<'_> {
    fn template(&self) -> &Template {
        self.template
    }

    fn params(&self) -> Option<Params> {
        self.lp.params(self.inputs)
    }

    fn initial_value(&self, state: Boundary) -> Option<[f64; 3]> {
        self.fixed_state(state, At::Initial)
    }

    fn final_value(&self, state: Boundary) -> Option<[f64; 3]> {
        self.fixed_state(state, At::Final)
    }

    fn final_mass_bounds(&self) -> Vec<f64> {
        self.lp.final_mass_bounds(self.inputs)
    }

    fn goal_value(&self, goal: usize, d: &NodeData, tf: f64) -> Option<f64> {
        let lp = self.lp;
        let value = match lp.goals.get(goal)? {
            Goal::FinalMass { value, .. } | Goal::Conic { value, .. } => *value,
        };
        let (st, ct) = model_values(lp, d);
        let nodes = Nodes {
            states: &st,
            controls: &ct,
            times: &d.t,
            tf,
            inputs: self.inputs,
        };
        eval_at(
            &lp.mission.exprs,
            &lp.deps,
            value,
            &nodes,
            d.t.len().checked_sub(1)?,
        )
        .ok()?
        .data
        .first()
        .copied()
    }

    fn lin(&self, item: usize, side: Side, t: f64, tf: f64, out: &mut Lins) -> Option<()> {
        let (it, e) = self.side(item, side)?;
        let env = self
            .lp
            .env(self.inputs, t, tf, it.kind == ItemKind::ThrustHomogeneous);
        for l in &env.lin(e, NodeSel::Current).ok()? {
            out.lin(l);
        }
        Some(())
    }

    fn form(&self, item: usize, side: Side, t: f64, tf: f64, out: &mut FormBuf) -> Option<()> {
        let (it, e) = self.side(item, side)?;
        let env = self
            .lp
            .env(self.inputs, t, tf, it.kind == ItemKind::ThrustHomogeneous);
        out.set(&env.form(e, NodeSel::Current).ok()?);
        Some(())
    }

    fn mass_bound(&self, item: usize) -> Option<f64> {
        self.scalar_at_inputs(self.lp.items.get(item)?.rhs)
    }

    fn final_mass_floor(&self) -> Option<f64> {
        self.lp.final_mass_floor(self.inputs)
    }

    fn goal_at_final_mass(&self, goal: usize, m_wet: f64, m_final: f64, tf: f64) -> Option<f64> {
        let value = match self.lp.goals.get(goal)? {
            Goal::FinalMass { value, .. } => *value,
            Goal::Conic { .. } => return None,
        };
        let ms = &self.lp.mission;
        let zeros = |shape: crate::ir::Shape| Tensor {
            shape,
            data: vec![0.0; shape.len()],
        };
        let mut states: Vec<Tensor> = ms.model.states.iter().map(|s| zeros(s.shape)).collect();
        let controls: Vec<Tensor> = ms.model.controls.iter().map(|s| zeros(s.shape)).collect();
        states[self.lp.pm.m] = Tensor::scalar(m_wet);
        let first = states.clone();
        states[self.lp.pm.m] = Tensor::scalar(m_final);
        let st = [first, states];
        let ct = [controls.clone(), controls];
        let nodes = Nodes {
            states: &st,
            controls: &ct,
            times: &[0.0, tf],
            tf,
            inputs: self.inputs,
        };
        eval_at(&ms.exprs, &self.lp.deps, value, &nodes, 1)
            .ok()
            .and_then(|t| t.data.first().copied())
    }

    fn goal_form(&self, goal: usize, tf: f64, out: &mut FormBuf) -> Option<()> {
        let value = match self.lp.goals.get(goal)? {
            Goal::Conic { value, .. } => *value,
            Goal::FinalMass { .. } => return None,
        };
        let form = self
            .lp
            .env(self.inputs, tf, tf, false)
            .form(value, NodeSel::Last)
            .ok()?;
        out.set(&form);
        Some(())
    }
}

/// States and controls of the mission's model at every node of a lossless trajectory, in model
/// order (`r`, `v`, `m`, `T` in their slots, every other state and control zero).
pub fn model_values(lp: &LosslessProblem, d: &NodeData) -> (Vec<Vec<Tensor>>, Vec<Vec<Tensor>>) {
    let model = &lp.mission.model;
    let pm = lp.pm;
    let mut states = Vec::with_capacity(d.t.len());
    let mut controls = Vec::with_capacity(d.t.len());
    for k in 0..d.t.len() {
        let mut s: Vec<Tensor> = model
            .states
            .iter()
            .map(|v| Tensor {
                shape: v.shape,
                data: vec![0.0; v.shape.len()],
            })
            .collect();
        s[pm.r] = Tensor::vector(d.r[k].to_vec());
        s[pm.v] = Tensor::vector(d.v[k].to_vec());
        s[pm.m] = Tensor::scalar(d.m[k]);
        let mut c: Vec<Tensor> = model
            .controls
            .iter()
            .map(|v| Tensor {
                shape: v.shape,
                data: vec![0.0; v.shape.len()],
            })
            .collect();
        c[pm.thrust] = Tensor::vector(d.thrust[k].to_vec());
        states.push(s);
        controls.push(c);
    }
    (states, controls)
}

/// What a lossless row stands for, as E0601 names it: the span to label and its words. `None`
/// for a tag the lossless rows do not write.
pub fn row_name(lp: &LosslessProblem, tag: RowTag) -> Option<(Span, String)> {
    let ms = &lp.mission;
    let tname = ms
        .model
        .controls
        .get(lp.pm.thrust)
        .map_or("T", |c| c.name.as_str());
    let mname = ms
        .model
        .states
        .get(lp.pm.m)
        .map_or("m", |c| c.name.as_str());
    let thrust_span = ms
        .constraints
        .get(lp.thrust_constraint)
        .map_or(ms.span, |c| c.span);
    Some(match tag {
        RowTag::Constraint(i) => {
            let c = ms.constraints.get(i)?;
            let mass = lp
                .items
                .iter()
                .any(|it| it.constraint == i && it.kind == ItemKind::MassBound);
            let name = if i == lp.thrust_constraint {
                format!("the thrust bounds `norm({tname}) in ρ1 .. ρ2`")
            } else {
                match (c.at, mass) {
                    (At::Initial, _) => format!("initial condition {}", i + 1),
                    (At::Final, true) => format!("the final mass bound on `{mname}`"),
                    (At::Final, false) => format!("final condition {}", i + 1),
                    (At::Path(w), _) if w == crate::ir::Window::WHOLE => {
                        format!("constraint {}", i + 1)
                    }
                    (At::Path(w), _) => {
                        format!("constraint {} (during {})", i + 1, window_text(w))
                    }
                }
            };
            (c.span, name)
        }
        RowTag::Dynamics(Some(i)) => {
            let st = ms.model.states.get(i)?;
            let span = ms.model.dynamics_spans.get(i).copied();
            (
                span.unwrap_or(ms.model.span),
                format!("dynamics `der {}`", st.name),
            )
        }
        RowTag::Relaxation => (
            thrust_span,
            "lossless relaxation ‖T/m‖ ≤ σ of the thrust bounds".into(),
        ),
        RowTag::MassBand => (
            thrust_span,
            "the mass band implied by the thrust bounds (m between its values at ρ2 and at ρ1 throughout, and m ≥ m_dry)"
                .into(),
        ),
        RowTag::Objective(j) => (
            ms.objectives.get(j)?.span,
            format!("objective of stage {}", j + 1),
        ),
        RowTag::StageBound(j) => (
            ms.objectives.get(j)?.span,
            format!("stage {} optimum kept by later stages", j + 1),
        ),
        RowTag::Dynamics(None)
        | RowTag::VirtualControl
        | RowTag::FinalTime
        | RowTag::TrustRegion => return None,
    })
}

/// `0% .. 40%` / `10 s .. 20 s`, as the user writes a window.
pub fn window_text(w: crate::ir::Window) -> String {
    let p = |t: crate::ir::TimePoint| match t {
        crate::ir::TimePoint::Fraction(f) => format!("{}%", f * 100.0),
        crate::ir::TimePoint::Seconds(s) => format!("{s} s"),
    };
    format!("{} .. {}", p(w.start), p(w.end))
}

impl Structure {
    /// The node count it was built for.
    pub fn nodes(&self) -> usize {
        self.rows.nodes
    }

    /// The structure for `nodes` nodes; `args` gives representative values (any tf > 0).
    pub fn build(
        lp: &LosslessProblem,
        nodes: usize,
        options: Options,
        args: &FillArgs,
    ) -> Result<Structure, LowerError> {
        Ok(Structure::build_filled(lp, nodes, options, args)?.0)
    }

    /// The structure and its first fill from one emission (what a new node count costs).
    pub fn build_filled(
        lp: &LosslessProblem,
        nodes: usize,
        options: Options,
        args: &FillArgs,
    ) -> Result<(Structure, Filled), LowerError> {
        let template = template(lp);
        let mission = IrMission {
            lp,
            inputs: args.inputs,
            template: &template,
        };
        let (rows, filled) =
            rows::Structure::build_filled(&mission, nodes, options, &args.request())?;
        let structure = Structure { rows, template };
        Ok((structure, filled))
    }

    fn mission<'a>(&'a self, lp: &'a LosslessProblem, inputs: &'a [Tensor]) -> IrMission<'a> {
        IrMission {
            lp,
            inputs,
            template: &self.template,
        }
    }
}

/// Refills `out` (a program of structure `s`) in place for new arguments: values only.
pub fn fill_into(
    s: &Structure,
    lp: &LosslessProblem,
    args: &FillArgs,
    out: &mut Filled,
) -> Result<(), LowerError> {
    rows::fill_into(&s.rows, &s.mission(lp, args.inputs), &args.request(), out)
}

/// The values of the program for one fill (see [`FillArgs`]).
pub fn fill(s: &Structure, lp: &LosslessProblem, args: &FillArgs) -> Result<Filled, LowerError> {
    rows::fill(&s.rows, &s.mission(lp, args.inputs), &args.request())
}
