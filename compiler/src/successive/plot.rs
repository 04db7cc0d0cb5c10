//! `--plot` for a successive-convexification solution: the quantities of
//! [`runtime::plot_trajectory`]'s figure, found in the mission's model by structure (never by a
//! mission's or a variable's name), and their limits, read from the mission's constraints.
//!
//! Which variable plays which part:
//! - position r and velocity v: the first pair of 3-vector states with `der r = v`;
//! - thrust T: the 3-vector control with the dimension of a force, else the first 3-vector
//!   control;
//! - mass: the scalar state with the dimension of a mass;
//! - attitude q: the first 4-vector state (a unit quaternion, body → inertial, scalar first,
//!   as the prelude's `rigid_body`). T is in the body frame when the velocity's `der` rotates
//!   an expression of T by q (`rotate(q, …)` or `dcm(q) * …`); the body thrust axis is then the
//!   body axis with the index of `frame up` (the prelude's convention);
//! - angular rate ω: the 3-vector state inside `omega(ω)` in q's `der`.
//!
//! Panels, each when its variables exist: thrust magnitude ‖T‖; the gimbal angle (between
//! body-frame T and the body thrust axis) or, for inertial T, the pointing angle (between T and
//! up); the tilt angle 2·asin(‖q's vector part without the up component‖); ‖ω‖; mass; speed
//! ‖v‖. Angles in degrees. Arrows: the inertial thrust (rotate(q, T) for body-frame T).
//!
//! Limits, from the constraints that hold at every node of a window, and `m >= …` also at the
//! last node, with a right-hand side that is a constant or an input (value as solved):
//! `norm(T) in lo .. hi`, `norm(T) <= hi` / `>= lo`; `dot(T, up) >= c * norm(T)` (the
//! prelude's `gimbal`/`pointing` about up: the angle is acos(c)); `norm(sel) <= c` with `sel`
//! the vector part of q without its up component (the prelude's `tilt`: 2·asin(c));
//! `norm(ω) <= c`; `m >= c`. Anything else draws no line. Glide slopes
//! `altitude(r - apex) >= c * norm(horizontal(r - apex))` (the prelude's `glide_slope`) are
//! drawn in the side view as cone edges of angle atan(c).

use crate::analysis::deps::{self, Deps};
use crate::analysis::eval::{eval_fixed, fixed_scalar};
use crate::ir::{
    At, BinaryOp, ConstraintExpr, Dim, ExprArena, ExprId, Mission, Model, Node, Relation, Shape,
    Tensor, UnaryOp,
};

const FORCE: Dim = Dim {
    length: 1,
    mass: 1,
    time: -2,
};
const MASS: Dim = Dim {
    length: 0,
    mass: 1,
    time: 0,
};

/// The part each model variable plays in the figure (indices into the model's states and
/// controls).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Roles {
    pub position: usize,
    pub velocity: usize,
    pub thrust: Option<usize>,
    pub mass: Option<usize>,
    pub attitude: Option<usize>,
    pub rate: Option<usize>,
    /// T is expressed in the body frame (rotated by the attitude in the dynamics).
    pub body_thrust: bool,
}

/// Finds the roles by the rules of the module documentation; `None` without a position.
pub fn roles(mission: &Mission) -> Option<Roles> {
    let model = &mission.model;
    let a = &mission.exprs;
    let vec3 = |s: Shape| s == Shape::Vector(3);
    let (position, velocity) = model.states.iter().enumerate().find_map(|(i, s)| {
        let d = *model.dynamics.get(i)?;
        match a.node(d) {
            Node::State(j)
                if vec3(s.shape) && model.states.get(*j).is_some_and(|v| vec3(v.shape)) =>
            {
                Some((i, *j))
            }
            _ => None,
        }
    })?;
    let thrust = model
        .controls
        .iter()
        .position(|c| vec3(c.shape) && c.dim == FORCE)
        .or_else(|| model.controls.iter().position(|c| vec3(c.shape)));
    let mass = model
        .states
        .iter()
        .position(|s| s.shape == Shape::Scalar && s.dim == MASS);
    let attitude = model
        .states
        .iter()
        .position(|s| s.shape == Shape::Vector(4));
    let dps = deps::all(a);
    let uses = |e: &ExprId, c: usize| {
        dps.get(e.0 as usize)
            .is_some_and(|d: &Deps| d.uses_control(c))
    };
    let is_state = |e: &ExprId, i: usize| matches!(a.node(*e), Node::State(j) if *j == i);
    let body_thrust = match (attitude, thrust, model.dynamics.get(velocity)) {
        (Some(q), Some(t), Some(&dv)) => a.reaches(
            dv,
            |n| match n {
                Node::Binary(BinaryOp::Rotate, x, y) => is_state(x, q) && uses(y, t),
                Node::Binary(BinaryOp::Mul, x, y) => {
                    matches!(a.node(*x), Node::Unary(UnaryOp::Dcm, r) if is_state(r, q))
                        && uses(y, t)
                }
                _ => false,
            },
            |_| false,
        ),
        _ => false,
    };
    let rate = attitude.and_then(|q| {
        let dq = *model.dynamics.get(q)?;
        model.states.iter().enumerate().position(|(i, s)| {
            vec3(s.shape)
                && a.reaches(
                    dq,
                    |n| matches!(n, Node::Unary(UnaryOp::Omega, w) if is_state(w, i)),
                    |_| false,
                )
        })
    });
    Some(Roles {
        position,
        velocity,
        thrust,
        mass,
        attitude,
        rate,
        body_thrust,
    })
}

/// One scalar component of a state or a control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Leaf {
    State(usize, usize),
    Control(usize, usize),
}

/// The components an expression picks out of the current node's states and controls, when it
/// is only selections and stacks of them (`[q[1], q[2], q[3]][1, 2]`, `T`, `w.xy`).
fn leaves(a: &ExprArena, model: &Model, e: ExprId) -> Option<Vec<Leaf>> {
    match a.node(e) {
        Node::State(i) => Some(
            (0..model.states.get(*i)?.shape.len())
                .map(|c| Leaf::State(*i, c))
                .collect(),
        ),
        Node::Control(i) => Some(
            (0..model.controls.get(*i)?.shape.len())
                .map(|c| Leaf::Control(*i, c))
                .collect(),
        ),
        Node::Select(x, ix) => {
            let l = leaves(a, model, *x)?;
            ix.iter().map(|&j| l.get(j).copied()).collect()
        }
        Node::Stack(items) => {
            let mut out = Vec::new();
            for &it in items {
                out.extend(leaves(a, model, it)?);
            }
            Some(out)
        }
        _ => None,
    }
}

/// What a constraint's quantity is, for the limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Quantity {
    ThrustNorm,
    RateNorm,
    /// ‖vector part of q without the up component‖ = sin(tilt / 2).
    TiltSine,
    Mass,
}

/// The limits found in the mission, SI (angles in rad).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Limits {
    pub thrust_min: Option<f64>,
    pub thrust_max: Option<f64>,
    /// Gimbal angle (body-frame T) or pointing angle (inertial T) from the up axis.
    pub thrust_angle: Option<f64>,
    pub tilt: Option<f64>,
    pub rate: Option<f64>,
    pub mass_min: Option<f64>,
}

/// Reads the limits of the module documentation from the mission's constraints.
pub fn limits(mission: &Mission, roles: &Roles, inputs: &[Tensor]) -> Limits {
    let a = &mission.exprs;
    let model = &mission.model;
    let up = mission.up.min(2);
    let constant = |e: ExprId| fixed_scalar(a, e, inputs).filter(|_| a.shape(e) == Shape::Scalar);
    let sorted = |mut l: Vec<Leaf>| {
        l.sort();
        l
    };
    // The whole of a variable, component by component.
    let thrust_leaves: Option<Vec<Leaf>> = roles
        .thrust
        .map(|t| (0..3).map(|c| Leaf::Control(t, c)).collect());
    let rate_leaves: Option<Vec<Leaf>> = roles
        .rate
        .map(|w| (0..3).map(|c| Leaf::State(w, c)).collect());
    let tilt_leaves: Option<Vec<Leaf>> = roles.attitude.map(|q| {
        (0..3)
            .filter(|&c| c != up)
            .map(|c| Leaf::State(q, c + 1))
            .collect()
    });
    let quantity = |e: ExprId| -> Option<Quantity> {
        match a.node(e) {
            Node::Unary(UnaryOp::Norm, x) => {
                let l = sorted(leaves(a, model, *x)?);
                if Some(&l) == thrust_leaves.as_ref() {
                    Some(Quantity::ThrustNorm)
                } else if Some(&l) == rate_leaves.as_ref() {
                    Some(Quantity::RateNorm)
                } else if Some(&l) == tilt_leaves.as_ref() {
                    Some(Quantity::TiltSine)
                } else {
                    None
                }
            }
            Node::State(i) if Some(*i) == roles.mass => Some(Quantity::Mass),
            _ => None,
        }
    };
    // cos of the angle of `dot(T, axis) >= c * norm(T)` about the up axis.
    let pointing = |dot_side: ExprId, mul_side: ExprId| -> Option<f64> {
        let (Node::Binary(BinaryOp::Dot, x, y), Node::Binary(BinaryOp::Mul, c, n)) =
            (a.node(dot_side), a.node(mul_side))
        else {
            return None;
        };
        let t = thrust_leaves.as_ref()?;
        let is_t = |e: &ExprId| leaves(a, model, *e).as_ref() == Some(t);
        let axis = if is_t(x) {
            *y
        } else if is_t(y) {
            *x
        } else {
            return None;
        };
        let axis = eval_fixed(a, axis, inputs)?;
        let norm = axis.data.iter().map(|v| v * v).sum::<f64>().sqrt();
        let along_up = axis.data.len() == 3
            && norm > 0.0
            && (0..3).all(|i| (axis.data[i] / norm - if i == up { 1.0 } else { 0.0 }).abs() < 1e-9);
        let norm_t = |e: &ExprId| quantity(*e) == Some(Quantity::ThrustNorm);
        let c = if norm_t(n) {
            constant(*c)?
        } else if norm_t(c) {
            constant(*n)?
        } else {
            return None;
        };
        along_up.then_some((c / norm).clamp(-1.0, 1.0))
    };
    let mut out = Limits::default();
    let mut set = |q: Quantity, rel: Relation, c: f64| match (q, rel) {
        (Quantity::ThrustNorm, Relation::Le) => out.thrust_max = Some(c),
        (Quantity::ThrustNorm, Relation::Ge) => out.thrust_min = Some(c),
        (Quantity::RateNorm, Relation::Le) => out.rate = Some(c),
        (Quantity::TiltSine, Relation::Le) => out.tilt = Some(2.0 * c.clamp(0.0, 1.0).asin()),
        (Quantity::Mass, Relation::Ge) => out.mass_min = Some(c),
        _ => {}
    };
    for con in &mission.constraints {
        let path = matches!(con.at, At::Path(_));
        match &con.expr {
            ConstraintExpr::Between { value, lo, hi } if path => {
                if let Some(q) = quantity(*value) {
                    if let Some(lo) = constant(*lo) {
                        set(q, Relation::Ge, lo);
                    }
                    if let Some(hi) = constant(*hi) {
                        set(q, Relation::Le, hi);
                    }
                }
            }
            ConstraintExpr::Compare { lhs, rel, rhs } => {
                if *rel == Relation::Eq {
                    continue;
                }
                let flip = rel.flipped();
                let (q, rel, c) = if let (Some(q), Some(c)) = (quantity(*lhs), constant(*rhs)) {
                    (q, *rel, c)
                } else if let (Some(q), Some(c)) = (quantity(*rhs), constant(*lhs)) {
                    (q, flip, c)
                } else {
                    // dot(T, up) >= c norm(T), or its mirror.
                    let cos = match rel {
                        Relation::Ge => pointing(*lhs, *rhs),
                        _ => pointing(*rhs, *lhs),
                    };
                    if let (Some(cos), true) = (cos, path) {
                        out.thrust_angle = Some(cos.acos());
                    }
                    continue;
                };
                if path || (con.at == At::Final && q == Quantity::Mass) {
                    set(q, rel, c);
                }
            }
            _ => {}
        }
    }
    out
}

/// A unit label: SI names, or UM/UL/UT in a `units nondimensional` file.
pub(crate) fn unit(dim: Dim, nondimensional: bool) -> String {
    if !nondimensional {
        let u = dim.si_unit();
        return if u.is_empty() { "-".into() } else { u };
    }
    let mut num = Vec::new();
    let mut den = Vec::new();
    for (name, e) in [("UM", dim.mass), ("UL", dim.length), ("UT", dim.time)] {
        let p = if e.abs() == 1 {
            name.to_string()
        } else {
            format!("{name}^{}", e.abs())
        };
        if e > 0 {
            num.push(p);
        } else if e < 0 {
            den.push(p);
        }
    }
    match (num.is_empty(), den.is_empty()) {
        (true, true) => "-".into(),
        (false, true) => num.join("·"),
        (true, false) => format!("1/{}", den.join("/")),
        (false, false) => format!("{}/{}", num.join("·"), den.join("/")),
    }
}

/// A limit's value for its label: up to 4 significant digits.
pub(crate) fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if !(1e-3..1e6).contains(&v.abs()) {
        return format!("{v:.3e}");
    }
    let decimals = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::number;

    #[test]
    fn limit_labels_have_four_significant_digits() {
        assert_eq!(number(4971.8164), "4972");
        assert_eq!(number(13258.177), "13258");
        assert_eq!(number(0.3), "0.3");
        assert_eq!(number(20.000000001), "20");
        assert_eq!(number(0.123456), "0.1235");
        assert_eq!(number(250000.0), "250000");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(-1.5), "-1.5");
        assert_eq!(number(2.5e7), "2.500e7");
    }
}
