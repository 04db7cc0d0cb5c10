//! One closed-loop run: the event loop over truth steps and controller updates.
//!
//! Time grid: truth steps at t0 + j·step and controller updates at t0 + k/rate, merged (a
//! step that an update falls inside is split at the update, so the command changes exactly at
//! its update time whatever the two rates), until the end time or a touchdown. At an update:
//! per-step draws → navigated state → re-plan when due → PID → clip to the (scaled) thrust
//! bounds → actuator errors → the delivered thrust, held until the next update. At every step:
//! steering (the controls for the delivered thrust, with the attitude loop of a body-frame
//! truth) → margins → one RK4 step with the controls held ([`crate::propagate`]'s integrator).

use nalgebra::Vector3;
use rand::Rng;
use std::time::Instant;

use super::control::{NavState, Pid, PidSettings, ThrustLimits};
use super::errors::{ErrorModel, Occurrence};
use super::margins::Margins;
use super::reference::{Reference, ReferenceSample};
use super::replan::{Planner, ReplanRequest, ReplanSettings};
use super::result::{
    DrawRecord, EndReason, Landing, MarginSummary, ReplanRecord, ReplanStats, RoleColumns,
    SimResult, Tilt, TiltSource, Tracking,
};
use super::steer::{attitude_of, AttitudeLoop, Steering};
use super::truth::{TruthLayout, TruthModel};
use super::SimError;
use crate::propagate::Rk4;
use crate::tape::VarLayout;
use crate::trajectory::{vector_suffixes, Trajectory, QUAT_SUFFIXES};

/// Which times the flown trajectory keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Recording {
    /// Every truth step (100 Hz at the default step).
    Truth,
    /// Every controller update, and the end (the default).
    #[default]
    Control,
    /// The start and the end only (campaigns that keep only the numbers).
    Endpoints,
}

/// Settings of a run; every field has a documented default.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    /// Truth integration step (RK4), s. Default 0.01 (100 Hz).
    pub step: f64,
    /// The tracking controller. Default: 20 Hz, [`super::PidGains::stable`].
    pub control: PidSettings,
    /// Thrust bounds the command is clipped to (before the `thrust_scale` error scales them).
    /// Default: none (0 to ∞).
    pub limits: ThrustLimits,
    /// The attitude loop of a body-frame truth. Default [`AttitudeLoop::default`].
    pub attitude: AttitudeLoop,
    /// Re-planning. Default: none (the reference is flown as solved, as in the thesis).
    pub replan: Option<ReplanSettings>,
    pub recording: Recording,
    /// End time, s. Default: the final time of the reference in force.
    pub end: Option<f64>,
    /// Stop when the altitude reaches the target's going down. Default true.
    pub stop_at_ground: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            step: 0.01,
            control: PidSettings::default(),
            limits: ThrustLimits::default(),
            attitude: AttitudeLoop::default(),
            replan: None,
            recording: Recording::default(),
            end: None,
            stop_at_ground: true,
        }
    }
}

impl SimSettings {
    /// Checks every setting, and that the controller is not faster than the truth
    /// ([`SimError::ControlRate`]).
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(SimError::Step(self.step));
        }
        self.control.validate()?;
        let truth_rate = 1.0 / self.step;
        if self.control.rate > truth_rate * (1.0 + 1e-9) {
            return Err(SimError::ControlRate {
                rate: self.control.rate,
                truth_rate,
            });
        }
        self.limits.validate()?;
        self.attitude.validate()?;
        if let Some(r) = &self.replan {
            r.validate()?;
        }
        if let Some(end) = self.end {
            if !end.is_finite() {
                return Err(SimError::Setting {
                    name: "end",
                    value: end,
                    expected: "a finite time",
                });
            }
        }
        Ok(())
    }
}

/// Everything one run needs. [`Simulation::new`] fills the defaults (no errors, no re-plan,
/// no margins, [`SimSettings::default`]); set the fields to change them.
pub struct Simulation<'a> {
    pub truth: &'a mut dyn TruthModel,
    pub layout: TruthLayout,
    /// The truth's state at the reference's first time.
    pub initial_state: Vec<f64>,
    pub reference: Reference,
    pub settings: SimSettings,
    pub errors: ErrorModel,
    pub planner: Option<&'a mut dyn Planner>,
    pub margins: Vec<&'a mut dyn Margins>,
}

impl<'a> Simulation<'a> {
    pub fn new(
        truth: &'a mut dyn TruthModel,
        layout: TruthLayout,
        initial_state: Vec<f64>,
        reference: Reference,
    ) -> Simulation<'a> {
        Simulation {
            truth,
            layout,
            initial_state,
            reference,
            settings: SimSettings::default(),
            errors: ErrorModel::default(),
            planner: None,
            margins: Vec::new(),
        }
    }
}

/// The rows of the flown trajectory, node-major.
#[derive(Default)]
struct Recorder {
    t: Vec<f64>,
    x: Vec<f64>,
    u: Vec<f64>,
    command: Vec<f64>,
    thrust: Vec<f64>,
    r_ref: Vec<f64>,
    v_ref: Vec<f64>,
    thrust_ref: Vec<f64>,
    e_r: Vec<f64>,
    margins: Vec<f64>,
}

/// One row's values.
struct Row<'r> {
    t: f64,
    x: &'r [f64],
    u: &'r [f64],
    command: Vector3<f64>,
    delivered: Vector3<f64>,
    reference: &'r ReferenceSample,
    position: Vector3<f64>,
    margins: &'r [f64],
}

impl Recorder {
    fn push(&mut self, row: Row<'_>) {
        if self.t.last() == Some(&row.t) {
            return;
        }
        self.t.push(row.t);
        self.x.extend_from_slice(row.x);
        self.u.extend_from_slice(row.u);
        self.command.extend_from_slice(row.command.as_slice());
        self.thrust.push(row.delivered.norm());
        self.r_ref
            .extend_from_slice(row.reference.position.as_slice());
        self.v_ref
            .extend_from_slice(row.reference.velocity.as_slice());
        self.thrust_ref.push(row.reference.thrust.norm());
        self.e_r
            .push((row.reference.position - row.position).norm());
        self.margins.extend_from_slice(row.margins);
    }

    fn finish(
        self,
        states: &[VarLayout],
        controls: &[VarLayout],
        layout: &TruthLayout,
        margin_names: &[String],
    ) -> Result<Trajectory, SimError> {
        let rows = self.t.len();
        let mut tr = Trajectory::new(self.t);
        let err = |e: crate::trajectory::TrajectoryError| SimError::Record(e.to_string());
        let block = |all: &[f64], width: usize, b: &VarLayout| -> Vec<f64> {
            (0..rows)
                .flat_map(|k| all[k * width + b.offset..k * width + b.offset + b.len].iter())
                .copied()
                .collect()
        };
        let n_x = states.last().map_or(0, |b| b.offset + b.len);
        let n_u = controls.last().map_or(0, |b| b.offset + b.len);
        let is_attitude = |b: &VarLayout| layout.attitude.is_some_and(|a| a.quaternion == b.offset);
        for b in states {
            let values = block(&self.x, n_x, b);
            let unit = layout.state_unit(b);
            if b.len == 1 {
                tr.push_column(b.name.clone(), unit, values).map_err(err)?;
            } else if b.len == 4 && is_attitude(b) {
                tr.push_vector(&b.name, unit, &QUAT_SUFFIXES, &values)
                    .map_err(err)?;
            } else {
                tr.push_vector(&b.name, unit, &vector_suffixes(b.len), &values)
                    .map_err(err)?;
            }
        }
        for b in controls {
            let values = block(&self.u, n_u, b);
            let unit = if b.offset == layout.thrust { "N" } else { "" };
            if b.len == 1 {
                tr.push_column(b.name.clone(), unit, values).map_err(err)?;
            } else {
                tr.push_vector(&b.name, unit, &vector_suffixes(b.len), &values)
                    .map_err(err)?;
            }
        }
        let xyz = vector_suffixes(3);
        tr.push_vector("T_cmd", "N", &xyz, &self.command)
            .map_err(err)?;
        tr.push_column("thrust", "N", self.thrust).map_err(err)?;
        tr.push_vector("r_ref", "m", &xyz, &self.r_ref)
            .map_err(err)?;
        tr.push_vector("v_ref", "m/s", &xyz, &self.v_ref)
            .map_err(err)?;
        tr.push_column("thrust_ref", "N", self.thrust_ref)
            .map_err(err)?;
        tr.push_column("e_r", "m", self.e_r).map_err(err)?;
        let nm = margin_names.len();
        for (i, name) in margin_names.iter().enumerate() {
            let values = (0..rows).map(|k| self.margins[k * nm + i]).collect();
            tr.push_column(format!("margin.{name}"), "", values)
                .map_err(err)?;
        }
        Ok(tr)
    }
}

fn vec3(x: &[f64], offset: usize) -> Vector3<f64> {
    Vector3::new(x[offset], x[offset + 1], x[offset + 2])
}

/// Flies one closed loop (module documentation); every random draw comes from `rng`.
pub fn simulate<R: Rng + ?Sized>(sim: Simulation<'_>, rng: &mut R) -> Result<SimResult, SimError> {
    let Simulation {
        truth,
        layout,
        initial_state: mut x,
        mut reference,
        settings,
        errors,
        mut planner,
        mut margins,
    } = sim;
    settings.validate()?;
    let (n_x, n_u) = (truth.n_x(), truth.n_u());
    layout.validate(n_x, n_u)?;
    if x.len() != n_x {
        return Err(SimError::InitialState(format!(
            "{} values for a truth of {n_x} states",
            x.len()
        )));
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(SimError::InitialState(format!("component {i} is {}", x[i])));
    }
    for m in &margins {
        if let Some((mx, mu)) = m.inputs() {
            if mx > n_x || mu > n_u {
                return Err(SimError::Layout(format!(
                    "margins over {mx} states and {mu} controls, the truth has {n_x} and {n_u}"
                )));
            }
        }
    }
    let states = truth.states();
    let controls = truth.controls();
    for (blocks, n, what) in [(&states, n_x, "state"), (&controls, n_u, "control")] {
        let mut next = 0;
        for b in blocks.iter() {
            if b.offset != next {
                return Err(SimError::Layout(format!(
                    "the truth's {what} blocks do not tile its {what} vector at `{}`",
                    b.name
                )));
            }
            next += b.len;
        }
        if next != n {
            return Err(SimError::Layout(format!(
                "the truth's {what} blocks cover {next} of its {n} {what} values"
            )));
        }
    }

    let h = settings.step;
    let mut pid = Pid::new(&settings.control)?;
    let tc = pid.period();
    let eps = 1e-9 * h;
    let t0 = reference.start_time();
    let end_of = |r: &Reference| settings.end.unwrap_or(r.final_time());
    let mut t_end = end_of(&reference);
    let target = reference.final_position();
    let up = layout.up;
    let up_axis = Vector3::ith(up, 1.0);
    let ground = target[up];

    let (base, drawn) = errors.draw_per_run(rng);
    let draws: Vec<DrawRecord> = errors
        .specs()
        .iter()
        .filter(|s| s.occurrence == Occurrence::PerRun)
        .zip(drawn)
        .map(|(s, values)| DrawRecord {
            target: s.target.name().to_string(),
            values,
        })
        .collect();

    let margin_counts: Vec<usize> = margins.iter().map(|m| m.names().len()).collect();
    let margin_names: Vec<String> = margins.iter().flat_map(|m| m.names()).collect();
    let mut margin_values = vec![0.0; margin_names.len()];
    let mut margin_min: Vec<(f64, f64)> = vec![(f64::INFINITY, t0); margin_names.len()];
    let mut eval_margins =
        |margins: &mut Vec<&mut dyn Margins>, t: f64, x: &[f64], u: &[f64], values: &mut [f64]| {
            let mut at = 0;
            for (m, &n) in margins.iter_mut().zip(&margin_counts) {
                m.eval(t, x, u, &mut values[at..at + n]);
                at += n;
            }
            for (i, &v) in values.iter().enumerate() {
                // NaN counts as the worst margin.
                if v < margin_min[i].0 || (v.is_nan() && !margin_min[i].0.is_nan()) {
                    margin_min[i] = (v, t);
                }
            }
        };

    let mut steering = Steering::new(n_x, n_u, layout, settings.attitude);
    let mut rk = Rk4::new(n_x, n_u);
    let mut u = vec![0.0; n_u];
    let mut x_prev = x.clone();
    let mut recorder = Recorder::default();
    let mut replans = ReplanStats::default();
    let mut tracking = Tracking::default();
    let mut sum_e2 = 0.0;
    let mut next_replan = settings.replan.map(|r| t0 + r.every);
    let m0 = layout.mass.map(|i| x[i]);

    let mut command = Vector3::zeros();
    let mut delivered = Vector3::zeros();
    let mut last_thrust: Option<Vector3<f64>> = None;
    let (mut j, mut k) = (0usize, 0usize);
    let mut t = t0;
    let mut end = EndReason::FinalTime;
    if t_end <= t0 + eps {
        return Err(SimError::Setting {
            name: "end",
            value: t_end,
            expected: "after the reference's start",
        });
    }
    loop {
        if t >= t_end - eps {
            break;
        }
        // Controller update.
        let updated = t >= t0 + k as f64 * tc - eps;
        if updated {
            k += 1;
            let p = errors.draw_per_step(rng, &base);
            let r_true = vec3(&x, layout.position);
            let v_true = vec3(&x, layout.velocity);
            let nav = NavState {
                position: r_true + p.nav_position,
                velocity: v_true + p.nav_velocity,
                mass: layout.mass.map_or(reference.sample(t).mass, |i| x[i]) + p.nav_mass,
            };
            if let (Some(rs), Some(due), Some(planner)) =
                (settings.replan, next_replan, planner.as_deref_mut())
            {
                if t >= due - eps {
                    while next_replan.is_some_and(|n| n <= t + eps) {
                        next_replan = next_replan.map(|n| n + rs.every);
                    }
                    let remaining = reference.final_time() - t;
                    if remaining >= rs.min_remaining {
                        let request = ReplanRequest {
                            t,
                            remaining,
                            position: nav.position,
                            velocity: nav.velocity,
                            mass: nav.mass,
                            current: &reference,
                        };
                        let clock = Instant::now();
                        let outcome = planner.replan(&request);
                        let solve_ms = clock.elapsed().as_secs_f64() * 1e3;
                        replans.attempts += 1;
                        let message = match outcome {
                            Ok(new) => {
                                reference = new.shifted(t);
                                t_end = end_of(&reference);
                                pid.reset();
                                None
                            }
                            Err(e) => {
                                replans.failures += 1;
                                Some(e.0)
                            }
                        };
                        replans.records.push(ReplanRecord {
                            t,
                            ok: message.is_none(),
                            solve_ms,
                            message,
                        });
                    }
                }
            }
            let sample = reference.sample(t);
            let limits = settings.limits.scaled(p.thrust_scale);
            let c = pid.update(&sample, &nav, &limits, up_axis);
            command = c.thrust;
            delivered = p.actuate(command);
            if delivered.norm() > 0.0 {
                last_thrust = Some(delivered);
            }
            let e_r = (sample.position - r_true).norm();
            let e_v = (sample.velocity - v_true).norm();
            tracking.control_updates += 1;
            tracking.saturated_updates += usize::from(c.saturated);
            tracking.max_position_error = tracking.max_position_error.max(e_r);
            tracking.max_velocity_error = tracking.max_velocity_error.max(e_v);
            sum_e2 += e_r * e_r;
        }
        if t >= t_end - eps {
            break;
        }
        if updated {
            steering.refresh();
        }
        steering.controls(truth, t, &x, delivered, &mut u);
        eval_margins(&mut margins, t, &x, &u, &mut margin_values);
        let record = match settings.recording {
            Recording::Truth => true,
            Recording::Control => updated,
            Recording::Endpoints => recorder.t.is_empty(),
        };
        if record {
            let sample = reference.sample(t);
            recorder.push(Row {
                t,
                x: &x,
                u: &u,
                command,
                delivered,
                reference: &sample,
                position: vec3(&x, layout.position),
                margins: &margin_values,
            });
        }

        // The next event: truth step boundary, controller update or end.
        let t_truth = t0 + (j + 1) as f64 * h;
        let t_ctrl = t0 + k as f64 * tc;
        let (mut t_next, mut boundary) = (t_truth, true);
        if t_ctrl < t_next - eps {
            (t_next, boundary) = (t_ctrl, false);
        }
        if t_end < t_next - eps {
            (t_next, boundary) = (t_end, false);
        }
        x_prev.copy_from_slice(&x);
        let mut f =
            |tt: f64, xx: &[f64], uu: &[f64], dx: &mut [f64]| truth.derivative(tt, xx, uu, dx);
        rk.step(&mut f, t, t_next - t, &mut x, |_, out| {
            out.copy_from_slice(&u)
        });
        if boundary {
            j += 1;
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(SimError::NonFinite { t: t_next });
        }
        let alt = |x: &[f64]| x[layout.position + up] - ground;
        if settings.stop_at_ground && alt(&x_prev) > 0.0 && alt(&x) <= 0.0 {
            // Illinois regula falsi on the step length for the crossing.
            let (mut lo, mut hi) = (0.0, t_next - t);
            let (mut f_lo, mut f_hi) = (alt(&x_prev), alt(&x));
            let mut side = 0i8;
            for _ in 0..60 {
                if hi - lo <= 1e-12 * (t_next - t).max(1.0) {
                    break;
                }
                let tau = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
                let tau = if tau > lo && tau < hi {
                    tau
                } else {
                    0.5 * (lo + hi)
                };
                x.copy_from_slice(&x_prev);
                rk.step(&mut f, t, tau, &mut x, |_, out| out.copy_from_slice(&u));
                let fx = alt(&x);
                if fx > 0.0 {
                    (lo, f_lo) = (tau, fx);
                    if side == -1 {
                        f_hi *= 0.5;
                    }
                    side = -1;
                } else {
                    (hi, f_hi) = (tau, fx);
                    if side == 1 {
                        f_lo *= 0.5;
                    }
                    side = 1;
                }
                if fx.abs() < 1e-9 {
                    break;
                }
            }
            // End on the ground side of the crossing.
            x.copy_from_slice(&x_prev);
            rk.step(&mut f, t, hi, &mut x, |_, out| out.copy_from_slice(&u));
            t += hi;
            end = EndReason::Touchdown;
            break;
        }
        t = t_next;
    }

    // The end state.
    eval_margins(&mut margins, t, &x, &u, &mut margin_values);
    let sample = reference.sample(t);
    recorder.push(Row {
        t,
        x: &x,
        u: &u,
        command,
        delivered,
        reference: &sample,
        position: vec3(&x, layout.position),
        margins: &margin_values,
    });
    tracking.rms_position_error = if tracking.control_updates > 0 {
        (sum_e2 / tracking.control_updates as f64).sqrt()
    } else {
        0.0
    };

    let r = vec3(&x, layout.position);
    let v = vec3(&x, layout.velocity);
    let miss = r - target;
    let horizontal_axes = crate::plot_successive::horizontal_axes(up);
    let horizontal = horizontal_axes.map(|i| miss[i]);
    let landing = Landing {
        target: target.into(),
        position: r.into(),
        radial: horizontal[0].hypot(horizontal[1]),
        horizontal,
        horizontal_axes,
        altitude: miss[up],
    };
    let tilt = match layout.attitude {
        Some(a) => {
            let b = attitude_of(&x, a.quaternion) * Vector3::ith(a.thrust_axis, 1.0);
            Some(Tilt {
                angle: b[up].clamp(-1.0, 1.0).acos(),
                source: TiltSource::Body,
            })
        }
        None => last_thrust.map(|t| Tilt {
            angle: crate::plot_successive::angle_from_axis(t.into(), up),
            source: TiltSource::ThrustDirection,
        }),
    };
    let margins_summary = margin_names
        .iter()
        .zip(&margin_min)
        .map(|(name, &(min, t_min))| MarginSummary {
            name: name.clone(),
            min,
            t_min,
        })
        .collect();
    let columns = RoleColumns {
        position: block_name(&states, layout.position),
        velocity: block_name(&states, layout.velocity),
        mass: layout.mass.map(|m| block_name(&states, m)),
        up,
    };
    let trajectory = recorder.finish(&states, &controls, &layout, &margin_names)?;
    replans.structure_builds = planner.as_deref().and_then(|p| p.structure_builds());
    Ok(SimResult {
        trajectory,
        columns,
        end,
        final_time: t,
        fuel: m0.zip(layout.mass).map(|(m0, i)| m0 - x[i]),
        landing,
        touchdown_velocity: v.into(),
        touchdown_speed: v.norm(),
        tilt,
        margins: margins_summary,
        replans,
        tracking,
        draws,
    })
}

/// The name of the block starting at `offset`, else `x{offset}`.
fn block_name(blocks: &[VarLayout], offset: usize) -> String {
    blocks
        .iter()
        .find(|b| b.offset == offset)
        .map_or_else(|| format!("x{offset}"), |b| b.name.clone())
}
