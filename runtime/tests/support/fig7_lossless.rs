//! Açıkmeşe & Ploen (2007) Fig. 7 (4° glide slope, minimum fuel) as a hand-written
//! [`LosslessMission`]: the seam an emitted crate implements, without the compiler (the
//! constraints numbered as the compiler numbers missions/acikmese2007_fig7.descent's).

#![allow(dead_code)]

use runtime::lossless::band::Params;
use runtime::lossless::drive::NodeData;
use runtime::lossless::linear::{FormBuf, LinSink, Lins, NodeSel, Slot, VarRef};
use runtime::lossless::rows::{
    At, Boundary, GoalKind, GoalTemplate, ItemKind, ItemTemplate, LosslessMission, MassNode,
    PointMassStates, Relation, Sense, Side, Template,
};
use runtime::lossless::step::Window;

// refs/cases.md, A&P 2007: Mars, x up.
pub const G: f64 = 3.7114;
pub const M_WET: f64 = 1905.0;
pub const M_DRY: f64 = 1505.0;
pub const R0: [f64; 3] = [1500.0, 0.0, 2000.0];
pub const V0: [f64; 3] = [-75.0, 0.0, 100.0];
pub const GLIDE_SLOPE_DEG: f64 = 4.0;

pub fn cant() -> f64 {
    27f64.to_radians().cos()
}
pub fn rho1() -> f64 {
    6.0 * 0.3 * 3100.0 * cant()
}
pub fn rho2() -> f64 {
    6.0 * 0.8 * 3100.0 * cant()
}
pub fn alpha() -> f64 {
    1.0 / (225.0 * 9.807 * cant())
}

fn var(slot: Slot, node: NodeSel) -> VarRef {
    VarRef { slot, node }
}

/// The constraints of Fig. 7, as the compiler would number them.
pub const INITIAL_R: usize = 0;
pub const INITIAL_V: usize = 1;
pub const INITIAL_M: usize = 2;
pub const FINAL_R: usize = 3;
pub const FINAL_V: usize = 4;
pub const FINAL_M: usize = 5;
pub const THRUST: usize = 6;
pub const GLIDE: usize = 7;

/// Fig. 7 at the initial state `r0`, `v0` (the mission's inputs).
pub struct Fig7 {
    template: Template,
    pub r0: [f64; 3],
    pub v0: [f64; 3],
}

impl Fig7 {
    pub fn new() -> Fig7 {
        let item = |constraint, kind, rel, at| ItemTemplate {
            constraint,
            kind,
            rel,
            at,
            once: false,
            time_dependent: false,
            mass_node: MassNode::Current,
        };
        let items = vec![
            item(INITIAL_R, ItemKind::Affine, Relation::Eq, At::Initial),
            item(INITIAL_V, ItemKind::Affine, Relation::Eq, At::Initial),
            item(INITIAL_M, ItemKind::MassBound, Relation::Eq, At::Initial),
            item(FINAL_R, ItemKind::Affine, Relation::Eq, At::Final),
            item(FINAL_V, ItemKind::Affine, Relation::Eq, At::Final),
            item(FINAL_M, ItemKind::MassBound, Relation::Ge, At::Final),
            item(
                GLIDE,
                ItemKind::Conic,
                Relation::Ge,
                At::Path(Window::WHOLE),
            ),
        ];
        Fig7 {
            r0: R0,
            v0: V0,
            template: Template {
                point_mass: PointMassStates { r: 0, v: 1, m: 2 },
                thrust_constraint: THRUST,
                items,
                goals: vec![GoalTemplate {
                    kind: GoalKind::FinalMass,
                    sense: Sense::Minimize,
                }],
            },
        }
    }
}

impl LosslessMission for Fig7 {
    fn template(&self) -> &Template {
        &self.template
    }

    fn params(&self) -> Option<Params> {
        Some(Params {
            g: [-G, 0.0, 0.0],
            alpha: alpha(),
            rho1: rho1(),
            rho2: rho2(),
            m_wet: M_WET,
        })
    }

    fn initial_value(&self, state: Boundary) -> Option<[f64; 3]> {
        Some(match state {
            Boundary::Position => self.r0,
            Boundary::Velocity => self.v0,
        })
    }

    fn lin(&self, item: usize, side: Side, _t: f64, _tf: f64, out: &mut Lins) -> Option<()> {
        let c = self.template.items.get(item)?.constraint;
        let vec3 = |out: &mut Lins, slot: fn(u8) -> Slot| {
            for i in 0..3 {
                out.term(var(slot(i), NodeSel::Current), 1.0);
                out.end(0.0);
            }
        };
        let constants = |out: &mut Lins, x: [f64; 3]| {
            for x in x {
                out.end(x);
            }
        };
        match (c, side) {
            (INITIAL_R | FINAL_R, Side::Lhs) => vec3(out, Slot::R),
            (INITIAL_V | FINAL_V, Side::Lhs) => vec3(out, Slot::V),
            (INITIAL_R, Side::Rhs) => constants(out, self.r0),
            (INITIAL_V, Side::Rhs) => constants(out, self.v0),
            (FINAL_R | FINAL_V, Side::Rhs) => constants(out, [0.0; 3]),
            _ => return None,
        }
        Some(())
    }

    /// `altitude(r − final(r)) >= tan(4°) · norm(horizontal(r − final(r)))` (the prelude's
    /// `glide_slope`).
    fn form(&self, item: usize, side: Side, _t: f64, _tf: f64, out: &mut FormBuf) -> Option<()> {
        if self.template.items.get(item)?.constraint != GLIDE {
            return None;
        }
        let relative = |out: &mut dyn LinSink, i: u8| {
            out.term(var(Slot::R(i), NodeSel::Current), 1.0);
            out.term(var(Slot::R(i), NodeSel::Last), -1.0);
            out.end(0.0);
        };
        match side {
            Side::Lhs => {
                let mut affine = out.affine_part();
                relative(&mut affine, 0);
                let constant = affine.constant;
                out.constant = constant;
            }
            // 0 + tan(4°)·‖(relative(1), relative(2))‖
            Side::Rhs => {
                let m = out.mark();
                out.norm(|args| {
                    relative(args, 1);
                    relative(args, 2);
                    Some(())
                })?;
                out.scale_since(m, GLIDE_SLOPE_DEG.to_radians().tan());
            }
        }
        Some(())
    }

    fn mass_bound(&self, item: usize) -> Option<f64> {
        match self.template.items.get(item)?.constraint {
            INITIAL_M => Some(M_WET),
            FINAL_M => Some(M_DRY),
            _ => None,
        }
    }

    fn final_mass_floor(&self) -> Option<f64> {
        Some(M_DRY.ln())
    }

    /// fuel = initial(m) − final(m).
    fn goal_at_final_mass(&self, goal: usize, m_wet: f64, m_final: f64, _tf: f64) -> Option<f64> {
        (goal == 0).then_some(m_wet - m_final)
    }

    fn goal_form(&self, _goal: usize, _tf: f64, _out: &mut FormBuf) -> Option<()> {
        None
    }

    /// `final { r = [0, 0, 0] m; v = [0, 0, 0] m/s }`.
    fn final_value(&self, _state: Boundary) -> Option<[f64; 3]> {
        Some([0.0; 3])
    }

    fn final_mass_bounds(&self) -> Vec<f64> {
        vec![M_DRY]
    }

    /// fuel = initial(m) − final(m), on the trajectory.
    fn goal_value(&self, goal: usize, d: &NodeData, _tf: f64) -> Option<f64> {
        (goal == 0).then_some(d.m.first()? - d.m.last()?)
    }
}
