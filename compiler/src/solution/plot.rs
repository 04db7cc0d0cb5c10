//! `--plot`: one figure for every method, from the [`Solution`] in model order — the
//! quantities found by the model's structure and their limits read from the constraints
//! ([`crate::successive::plot`] documents which and how).
//!
//! Beyond those, for any model:
//! - a model without a 3-D position (no 3-vector state r with `der r` another 3-vector state)
//!   is drawn by its horizontal position, the first 2-vector state with the dimension of a
//!   length, at the altitude of its first node-wise scalar output with that dimension (0 when
//!   it has none), with a ground-speed panel ‖der x‖ in place of ‖v‖;
//! - every node-wise scalar output gets a panel under its own name, in degrees when it is an
//!   angle (atan2, asin or acos, plus or minus constants and other angles), except `norm(T)` of
//!   the thrust control (already the thrust-magnitude panel);
//! - every control other than the thrust gets a panel: its value, or its norm for a vector;
//! - a node-wise output named `wind` with the dimension of a velocity (a 3-vector, or a
//!   2-vector of the horizontal axes) is drawn as wind arrows in the top view.

use runtime::plot_successive::{angle_from_axis, rotate, tilt_angle};
use runtime::{GlideSlope, TimePanel, TrajectoryFigure};

use super::Solution;
use crate::analysis::deps;
use crate::analysis::endpoint::{eval_at, Nodes};
use crate::analysis::eval::eval_fixed;
use crate::ir::{
    At, BinaryOp, ConstraintExpr, Dim, ExprArena, ExprId, Node, OutputKind, Relation, Shape,
    Tensor, UnaryOp,
};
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

const LENGTH: Dim = Dim {
    length: 1,
    mass: 0,
    time: 0,
};
const VELOCITY: Dim = Dim {
    length: 1,
    mass: 0,
    time: -1,
};

/// An angle by its expression: atan2, asin or acos, negated, or plus or minus constants,
/// inputs and other angles (α = pitch + γ).
fn is_angle(a: &ExprArena, e: ExprId) -> bool {
    let fixed = |x: &ExprId| matches!(a.node(*x), Node::Const(_) | Node::Input(_));
    match a.node(e) {
        Node::Binary(BinaryOp::Atan2, ..) | Node::Unary(UnaryOp::Asin | UnaryOp::Acos, _) => true,
        Node::Unary(UnaryOp::Neg, x) => is_angle(a, *x),
        Node::Binary(BinaryOp::Add | BinaryOp::Sub, x, y) => {
            (is_angle(a, *x) && (fixed(y) || is_angle(a, *y))) || (fixed(x) && is_angle(a, *y))
        }
        _ => false,
    }
}

/// Limit lines of a scalar e (the expressions for which `is_e` holds) from the path
/// constraints `e in lo .. hi`, `e <= c`, `e >= c` and `abs(e) <= c` with constant (or input)
/// bounds, scaled by `scale` (degrees for angles).
fn scalar_limits(
    s: &Solution,
    is_e: impl Fn(ExprId) -> bool,
    name: &str,
    scale: f64,
) -> Vec<(String, f64)> {
    let ms = &*s.mission_ir;
    let a = &ms.exprs;
    let fixed =
        |x: &ExprId| crate::analysis::eval::fixed_scalar(a, *x, &s.inputs).map(|v| v * scale);
    let mut out = Vec::new();
    let mut push = |text: &str, v: Option<f64>| {
        if let Some(v) = v {
            out.push((format!("{name} {text} {}", number(v)), v));
        }
    };
    for con in ms
        .constraints
        .iter()
        .filter(|c| matches!(c.at, At::Path(_)))
    {
        match &con.expr {
            ConstraintExpr::Between { value, lo, hi } if is_e(*value) => {
                push("≥", fixed(lo));
                push("≤", fixed(hi));
            }
            ConstraintExpr::Compare { lhs, rel, rhs } => {
                let (x, rel, c) = if fixed(rhs).is_some() {
                    (*lhs, *rel, fixed(rhs))
                } else {
                    (*rhs, rel.flipped(), fixed(lhs))
                };
                let abs_of_e = matches!(a.node(x), Node::Unary(UnaryOp::Abs, y) if is_e(*y));
                match rel {
                    Relation::Le if is_e(x) => push("≤", c),
                    Relation::Ge if is_e(x) => push("≥", c),
                    Relation::Le if abs_of_e => {
                        push("≥", c.map(|c| -c));
                        push("≤", c);
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
    out
}

/// What the outputs and controls add to the figure (the module documentation's rules).
struct Extras {
    panels: Vec<TimePanel>,
    /// Inertial wind at each node (empty without a `wind` output).
    wind: Vec<[f64; 3]>,
}

impl Solution {
    /// Output, control and wind panels; `thrust` is the control already drawn as thrust.
    fn extras(&self, thrust: Option<usize>, up: usize) -> Extras {
        let ms = &*self.mission_ir;
        let model = &ms.model;
        let a = &ms.exprs;
        let nd = ms.nondimensional;
        let [h1, h2] = runtime::plot_successive::horizontal_axes(up);
        let mut panels = Vec::new();
        let mut wind = Vec::new();
        for o in model
            .outputs
            .iter()
            .filter(|o| o.kind == OutputKind::Nodewise)
        {
            let thrust_norm = matches!(a.node(o.value), Node::Unary(UnaryOp::Norm, x)
                if thrust.is_some_and(|t| matches!(a.node(*x), Node::Control(c) if *c == t)));
            if thrust_norm {
                continue;
            }
            let Some(vals) = self.at_nodes(o.value) else {
                continue;
            };
            let len = vals.first().map_or(0, |v| v.data.len());
            if vals.iter().any(|v| v.data.len() != len) {
                continue;
            }
            if o.name == "wind" && o.dim == VELOCITY && (len == 2 || len == 3) {
                wind = vals
                    .iter()
                    .map(|v| {
                        if len == 3 {
                            [v.data[0], v.data[1], v.data[2]]
                        } else {
                            let mut w = [0.0; 3];
                            w[h1] = v.data[0];
                            w[h2] = v.data[1];
                            w
                        }
                    })
                    .collect();
            } else if len == 1 {
                let angle = o.dim == Dim::NONE && is_angle(a, o.value);
                let scale = if angle {
                    180.0 / std::f64::consts::PI
                } else {
                    1.0
                };
                panels.push(TimePanel {
                    caption: o.name.clone(),
                    y_desc: if angle {
                        format!("{} [deg]", o.name)
                    } else {
                        format!("{} [{}]", o.name, unit(o.dim, nd))
                    },
                    values: vals.iter().map(|v| v.data[0] * scale).collect(),
                    limits: scalar_limits(self, |e| e == o.value, &o.name, scale),
                });
            }
        }
        let n = self.nodes.min(self.t.len());
        let mut offset = 0;
        for (i, c) in model.controls.iter().enumerate() {
            let len = c.shape.len();
            if Some(i) != thrust {
                let values = (0..n)
                    .map(|k| {
                        let off = k * self.n_u + offset;
                        let v = self.u.get(off..off + len).unwrap_or(&[]);
                        match v {
                            [x] => *x,
                            [] => f64::NAN,
                            _ => v.iter().map(|x| x * x).sum::<f64>().sqrt(),
                        }
                    })
                    .collect();
                let shown = if len == 1 {
                    c.name.clone()
                } else {
                    format!("‖{}‖", c.name)
                };
                let is_control = |e: ExprId| matches!(a.node(e), Node::Control(j) if *j == i);
                let limits = if len == 1 {
                    scalar_limits(self, is_control, &c.name, 1.0)
                } else {
                    Vec::new()
                };
                panels.push(TimePanel {
                    caption: format!("Control {shown}"),
                    y_desc: format!("{shown} [{}]", unit(c.dim, nd)),
                    values,
                    limits,
                });
            }
            offset += len;
        }
        Extras { panels, wind }
    }

    /// The figure of a model without a 3-D position: its first 2-vector length state as the
    /// horizontal position, at the altitude of its first node-wise scalar length output.
    fn planar_plot_data(&self) -> Option<TrajectoryFigure> {
        let ms = &*self.mission_ir;
        let model = &ms.model;
        let nd = ms.nondimensional;
        let up = ms.up.min(2);
        let [h1, h2] = runtime::plot_successive::horizontal_axes(up);
        let n = self.nodes.min(self.t.len());
        let pos = model
            .states
            .iter()
            .position(|s| s.shape == Shape::Vector(2) && s.dim == LENGTH)?;
        let offset: usize = model.states[..pos].iter().map(|v| v.shape.len()).sum();
        let altitude: Vec<f64> = model
            .outputs
            .iter()
            .filter(|o| o.kind == OutputKind::Nodewise && o.dim == LENGTH)
            .find_map(|o| {
                let v = self.at_nodes(o.value)?;
                v.iter()
                    .all(|t| t.shape == Shape::Scalar)
                    .then(|| v.iter().map(|t| t.data[0]).collect())
            })
            .unwrap_or_else(|| vec![0.0; n]);
        let position: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let off = k * self.n_x + offset;
                let mut p = [f64::NAN; 3];
                if let Some([x, y]) = self.x.get(off..off + 2) {
                    p[h1] = *x;
                    p[h2] = *y;
                }
                p[up] = altitude.get(k).copied().unwrap_or(f64::NAN);
                p
            })
            .collect();
        let ground = self.at_nodes(*model.dynamics.get(pos)?)?;
        let s = &model.states[pos];
        let mut panels = vec![TimePanel {
            caption: "Ground speed".into(),
            y_desc: format!("‖der {}‖ [{}]", s.name, unit(Dim { time: -1, ..s.dim }, nd)),
            values: ground
                .iter()
                .map(|v| v.data.iter().map(|x| x * x).sum::<f64>().sqrt())
                .collect(),
            limits: Vec::new(),
        }];
        let extras = self.extras(None, up);
        panels.extend(extras.panels);
        let time_unit = unit(
            Dim {
                time: 1,
                ..Dim::NONE
            },
            nd,
        );
        Some(TrajectoryFigure {
            title: Some(self.figure_title(&time_unit)),
            t: self.t[..n].to_vec(),
            length_unit: unit(s.dim, nd),
            time_unit,
            position,
            thrust: Vec::new(),
            wind: extras.wind,
            up,
            panels,
            glide_slopes: Vec::new(),
        })
    }

    fn figure_title(&self, time_unit: &str) -> String {
        format!(
            "{}: tf = {} {time_unit} ({}, {} outer iterations)",
            self.mission,
            number(self.tf),
            super::status_word(self.status),
            self.iterations.outer
        )
    }

    /// The `--plot` figure ([`crate::successive::plot`]: which variables, which panels,
    /// which limits; a limit that uses an input takes the value solved with). `Err` when the
    /// model has no position (no 3-vector state r with `der r` another 3-vector state).
    pub fn plot_data(&self) -> Result<TrajectoryFigure, String> {
        let inputs = &self.inputs[..];
        let ms = &*self.mission_ir;
        let model = &ms.model;
        let Some(roles) = roles(ms) else {
            return self.planar_plot_data().ok_or_else(|| {
                format!(
                    "model `{}` has no position to plot (a 3-vector state r with `der r` = \
                     another 3-vector state, or a 2-vector state of a length)",
                    model.name
                )
            });
        };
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
        let extras = self.extras(roles.thrust, up);
        panels.extend(extras.panels);
        Ok(TrajectoryFigure {
            title: Some(self.figure_title(&time_unit)),
            t: self.t[..n].to_vec(),
            time_unit,
            length_unit: unit(model.states[roles.position].dim, nd),
            position,
            thrust: inertial_thrust,
            wind: extras.wind,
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
