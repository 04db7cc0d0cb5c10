//! `--plot`: one figure for every method, from the [`Solution`] in model order — the
//! quantities found by the model's structure and their limits read from the constraints
//! ([`crate::successive::plot`] documents which and how).

use runtime::plot_successive::{angle_from_axis, rotate, tilt_angle};
use runtime::{GlideSlope, TimePanel, TrajectoryFigure};

use super::Solution;
use crate::convexify::deps;
use crate::convexify::endpoint::{eval_at, Nodes};
use crate::eval::eval_fixed;
use crate::ir::{At, BinaryOp, ConstraintExpr, Dim, Node, Relation, Shape, Tensor, UnaryOp};
use crate::successive::plot::{limits, number, roles, unit, Roles};

/// Glide-slope cones: path constraints `altitude(r - apex) >= c * norm(horizontal(r - apex))`
/// (the prelude's `glide_slope`; `apex` any expression without the current node — a
/// constant, an input, `final(r)` — or left out), with `c` a positive constant.
fn glide_slopes(s: &Solution, roles: &Roles, inputs: &[Tensor]) -> Vec<GlideSlope> {
    let ms = &*s.mission_ir;
    let a = &ms.exprs;
    let up = ms.up.min(2);
    let horizontal: Vec<usize> = (0..3).filter(|&i| i != up).collect();
    let dps = deps::all(a);
    let states = super::checks::tensors(&ms.model.states, &s.x, s.nodes);
    let controls = super::checks::tensors(&ms.model.controls, &s.u, s.nodes);
    let nodes = Nodes {
        states: &states,
        controls: &controls,
        times: &s.t,
        tf: s.tf,
        inputs,
    };
    let mut out = Vec::new();
    for con in &ms.constraints {
        let (At::Path(_), ConstraintExpr::Compare { lhs, rel, rhs }) = (con.at, &con.expr) else {
            continue;
        };
        let (alt, cone) = match rel {
            Relation::Ge => (*lhs, *rhs),
            Relation::Le => (*rhs, *lhs),
            Relation::Eq => continue,
        };
        let (Node::Select(d, ix), Node::Binary(BinaryOp::Mul, c, n)) = (a.node(alt), a.node(cone))
        else {
            continue;
        };
        if ix.as_slice() != [up] {
            continue;
        }
        let Node::Unary(UnaryOp::Norm, h) = a.node(*n) else {
            continue;
        };
        let Node::Select(d2, hx) = a.node(*h) else {
            continue;
        };
        let Some(c) = eval_fixed(a, *c, inputs)
            .filter(|v| v.shape == Shape::Scalar)
            .map(|v| v.data[0])
        else {
            continue;
        };
        let mut hx = hx.clone();
        hx.sort();
        if d2 != d || hx != horizontal || !(c > 0.0 && c.is_finite()) {
            continue;
        }
        let apex = match a.node(*d) {
            Node::State(i) if *i == roles.position => Some([0.0; 3]),
            Node::Binary(BinaryOp::Sub, p, e)
                if matches!(a.node(*p), Node::State(i) if *i == roles.position)
                    && dps.get(e.0 as usize).is_some_and(|d| !d.current) =>
            {
                eval_at(a, &dps, *e, &nodes, 0)
                    .ok()
                    .and_then(|v| <[f64; 3]>::try_from(v.data.as_slice()).ok())
            }
            _ => None,
        };
        if let Some(apex) = apex {
            out.push(GlideSlope {
                apex,
                angle: c.atan(),
                label: format!("glide slope {}°", number(c.atan().to_degrees())),
            });
        }
    }
    out
}

impl Solution {
    /// The `--plot` figure ([`crate::successive::plot`]: which variables, which panels,
    /// which limits; a limit that uses an input takes the value solved with). `Err` when the
    /// model has no position (no 3-vector state r with `der r` another 3-vector state).
    pub fn plot_data(&self) -> Result<TrajectoryFigure, String> {
        let inputs = &self.inputs[..];
        let ms = &*self.mission_ir;
        let model = &ms.model;
        let roles = roles(ms).ok_or_else(|| {
            format!(
                "model `{}` has no position to plot (a 3-vector state r with `der r` = another \
                 3-vector state)",
                model.name
            )
        })?;
        let lim = limits(ms, &roles, inputs);
        let nd = ms.nondimensional;
        let up = ms.up.min(2);
        let n = self.nodes.min(self.t.len());
        let offset = |vars: &[crate::ir::Var], i: usize| -> usize {
            vars.iter().take(i).map(|v| v.shape.len()).sum()
        };
        let state = |i: usize, k: usize| -> &[f64] {
            let off = k * self.n_x + offset(&model.states, i);
            let len = model.states[i].shape.len();
            self.x.get(off..off + len).unwrap_or(&[])
        };
        let control = |i: usize, k: usize| -> &[f64] {
            let off = k * self.n_u + offset(&model.controls, i);
            let len = model.controls[i].shape.len();
            self.u.get(off..off + len).unwrap_or(&[])
        };
        let v3 = |s: &[f64]| -> [f64; 3] {
            match s {
                [a, b, c] => [*a, *b, *c],
                _ => [f64::NAN; 3],
            }
        };
        let q4 = |s: &[f64]| -> [f64; 4] {
            match s {
                [a, b, c, d] => [*a, *b, *c, *d],
                _ => [f64::NAN; 4],
            }
        };
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let deg = |r: f64| r.to_degrees();
        let time_unit = unit(
            Dim {
                time: 1,
                ..Dim::NONE
            },
            nd,
        );
        let position: Vec<[f64; 3]> = (0..n).map(|k| v3(state(roles.position, k))).collect();
        let attitude: Option<Vec<[f64; 4]>> = roles
            .attitude
            .map(|q| (0..n).map(|k| q4(state(q, k))).collect());
        let thrust: Option<Vec<[f64; 3]>> = roles
            .thrust
            .map(|t| (0..n).map(|k| v3(control(t, k))).collect());
        let mut panels = Vec::new();
        let mut inertial_thrust = Vec::new();
        if let (Some(t), Some(ti)) = (&thrust, roles.thrust) {
            let c = &model.controls[ti];
            let tu = unit(c.dim, nd);
            let mut limits = Vec::new();
            if let Some(v) = lim.thrust_min {
                limits.push((format!("‖{}‖ ≥ {}", c.name, number(v)), v));
            }
            if let Some(v) = lim.thrust_max {
                limits.push((format!("‖{}‖ ≤ {}", c.name, number(v)), v));
            }
            panels.push(TimePanel {
                caption: "Thrust magnitude".into(),
                y_desc: format!("‖{}‖ [{tu}]", c.name),
                values: t.iter().map(|&v| norm(v)).collect(),
                limits,
            });
            let body = roles.body_thrust && attitude.is_some();
            panels.push(TimePanel {
                caption: if body {
                    "Gimbal angle (thrust from the body axis)".into()
                } else {
                    "Thrust pointing angle (from up)".into()
                },
                y_desc: if body {
                    "gimbal [deg]".into()
                } else {
                    "pointing [deg]".into()
                },
                values: t.iter().map(|&v| deg(angle_from_axis(v, up))).collect(),
                limits: lim
                    .thrust_angle
                    .map(|a| (format!("≤ {}°", number(deg(a))), deg(a)))
                    .into_iter()
                    .collect(),
            });
            inertial_thrust = match (&attitude, body) {
                (Some(q), true) => t.iter().zip(q).map(|(&v, &q)| rotate(q, v)).collect(),
                _ => t.clone(),
            };
        }
        if let Some(q) = &attitude {
            panels.push(TimePanel {
                caption: "Tilt angle (body axis from up)".into(),
                y_desc: "tilt [deg]".into(),
                values: q.iter().map(|&q| deg(tilt_angle(q, up))).collect(),
                limits: lim
                    .tilt
                    .map(|a| (format!("≤ {}°", number(deg(a))), deg(a)))
                    .into_iter()
                    .collect(),
            });
        }
        if let Some(w) = roles.rate {
            let ru = format!("deg/{time_unit}");
            panels.push(TimePanel {
                caption: "Angular rate".into(),
                y_desc: format!("‖{}‖ [{ru}]", model.states[w].name),
                values: (0..n).map(|k| deg(norm(v3(state(w, k))))).collect(),
                limits: lim
                    .rate
                    .map(|a| (format!("≤ {} {ru}", number(deg(a))), deg(a)))
                    .into_iter()
                    .collect(),
            });
        }
        if let Some(m) = roles.mass {
            let s = &model.states[m];
            let mu = unit(s.dim, nd);
            panels.push(TimePanel {
                caption: "Mass".into(),
                y_desc: format!("{} [{mu}]", s.name),
                values: (0..n)
                    .map(|k| state(m, k).first().copied().unwrap_or(f64::NAN))
                    .collect(),
                limits: lim
                    .mass_min
                    .map(|v| (format!("{} ≥ {}", s.name, number(v)), v))
                    .into_iter()
                    .collect(),
            });
        }
        let vs = &model.states[roles.velocity];
        panels.push(TimePanel {
            caption: "Speed".into(),
            y_desc: format!("‖{}‖ [{}]", vs.name, unit(vs.dim, nd)),
            values: (0..n).map(|k| norm(v3(state(roles.velocity, k)))).collect(),
            limits: Vec::new(),
        });
        Ok(TrajectoryFigure {
            title: Some(format!(
                "{}: tf = {} {time_unit} ({}, {} outer iterations)",
                self.mission,
                number(self.tf),
                super::status_word(self.status),
                self.iterations.outer
            )),
            t: self.t[..n].to_vec(),
            time_unit,
            length_unit: unit(model.states[roles.position].dim, nd),
            position,
            thrust: inertial_thrust,
            up,
            panels,
            glide_slopes: glide_slopes(self, &roles, inputs),
        })
    }
}

impl Solution {
    /// Draws the `--plot` figure into `path` (`.svg`); `Err` says why not (no position in
    /// the model, or the file).
    pub fn plot(&self, path: &std::path::Path) -> Result<(), String> {
        let figure = self.plot_data()?;
        runtime::plot_trajectory(path, &figure).map_err(|e| e.to_string())
    }
}
