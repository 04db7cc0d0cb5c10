//! From an inertial thrust command to a truth model's controls.
//!
//! - Inertial thrust (a point mass): the thrust control is the command; every other control
//!   is 0.
//! - Body-frame thrust (a rigid body): the thrust magnitude is the command's, along the body
//!   thrust axis b = R(q) e_k, and an attitude loop turns b toward the commanded direction d.
//!   It asks for the body angular acceleration of a PD on the rotation that takes b to d,
//!
//!   ```text
//!   α = ω_a² φ_B − 2 ζ_a ω_a ω,    φ_B = Rᵀ(q) · (b × d / |b × d|) · ∠(b, d)
//!   ```
//!
//!   and gets it from whatever controls move the body rates, found by structure: the columns
//!   of ∂ω̇/∂u (the truth's control Jacobian at the axial thrust) that are not zero, except the
//!   thrust's own axial component. For the prelude's `rigid_body` those are the thrust's two
//!   lateral components acting about the thrust point r_T (a gimbal: ω̇ = J⁻¹(r_T × T − ω × Jω));
//!   a model with a torque control gets it too. The controls solve ∂ω̇/∂u · δu = α − ω̇(u₀) in
//!   the damped least-squares sense (δu = Gᵀ(GGᵀ + λI)⁻¹ r, λ = 10⁻⁹ tr GGᵀ: the minimum-norm
//!   solution, and the best fit for a rotation the controls cannot make — a gimbal gives no
//!   roll about the thrust axis). The lateral thrust is limited to the gimbal angle when one is
//!   given, and the axial component shrinks so that ‖T‖ stays the commanded magnitude. Other
//!   attitude controls (torques) are not limited here.
//!
//! The attitude loop updates at every truth step (an inner loop faster than the guidance
//! controller), holding its controls over the step. ∂ω̇/∂u is evaluated at each controller
//! update and kept until the next (for the prelude's `rigid_body` it is the constant
//! J⁻¹\[r_T\]×); ω̇ at the axial thrust is evaluated at every step.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use super::truth::{ThrustFrame, TruthLayout, TruthModel};
use super::SimError;

/// The attitude loop of a body-frame truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeLoop {
    /// ω_a, rad/s (default 2: four times the guidance loop's default 0.5 rad/s).
    pub bandwidth: f64,
    /// ζ_a (default 0.8).
    pub damping: f64,
    /// Largest angle between the body-frame thrust and the thrust axis, rad (default none: the
    /// lateral thrust can take all of it). The prelude's `gimbal(T, angle)`.
    pub max_gimbal: Option<f64>,
}

impl Default for AttitudeLoop {
    fn default() -> Self {
        AttitudeLoop {
            bandwidth: 2.0,
            damping: 0.8,
            max_gimbal: None,
        }
    }
}

impl AttitudeLoop {
    pub fn validate(&self) -> Result<(), SimError> {
        for (name, value) in [
            ("attitude.bandwidth", self.bandwidth),
            ("attitude.damping", self.damping),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SimError::Setting {
                    name,
                    value,
                    expected: "positive",
                });
            }
        }
        if let Some(g) = self.max_gimbal {
            if !(g > 0.0 && g <= std::f64::consts::FRAC_PI_2) {
                return Err(SimError::Setting {
                    name: "attitude.max_gimbal",
                    value: g,
                    expected: "in (0, π/2] rad",
                });
            }
        }
        Ok(())
    }
}

/// The unit quaternion (body → inertial) of a state, from its 4 components scalar first.
pub(crate) fn attitude_of(x: &[f64], offset: usize) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(
        x[offset],
        x[offset + 1],
        x[offset + 2],
        x[offset + 3],
    ))
}

/// The attitude that points body axis `axis` along `direction` (by the shortest rotation from
/// the inertial axis of the same index), as the 4 state components, scalar first. For an
/// initial state aligned with the reference's first thrust.
pub fn aligned_attitude(direction: Vector3<f64>, axis: usize) -> [f64; 4] {
    let e = Vector3::ith(axis.min(2), 1.0);
    let q = UnitQuaternion::rotation_between(&e, &direction).unwrap_or_else(|| {
        // Opposite: half a turn about any axis perpendicular to e.
        UnitQuaternion::from_axis_angle(
            &Vector3::ith_axis((axis.min(2) + 1) % 3),
            std::f64::consts::PI,
        )
    });
    [q.w, q.i, q.j, q.k]
}

/// The steering of one run, with its buffers.
#[derive(Debug, Clone)]
pub(crate) struct Steering {
    layout: TruthLayout,
    attitude_loop: AttitudeLoop,
    u0: Vec<f64>,
    dx: Vec<f64>,
    jac: Vec<f64>,
    /// Control components that move the body rates (excluding the axial thrust).
    columns: Vec<usize>,
    /// The Jacobian is to be evaluated at the next steering (see [`Steering::refresh`]).
    stale: bool,
}

impl Steering {
    pub(crate) fn new(
        n_x: usize,
        n_u: usize,
        layout: TruthLayout,
        attitude_loop: AttitudeLoop,
    ) -> Steering {
        Steering {
            layout,
            attitude_loop,
            u0: vec![0.0; n_u],
            dx: vec![0.0; n_x],
            jac: vec![0.0; n_x * n_u],
            columns: Vec::with_capacity(n_u),
            stale: true,
        }
    }

    /// Asks for ∂ω̇/∂u to be evaluated again at the next steering (the loop calls it at every
    /// controller update; in between the Jacobian of the last update is used, while ω̇ at the
    /// axial thrust is evaluated at every step).
    pub(crate) fn refresh(&mut self) {
        self.stale = true;
    }

    /// The truth's controls `u` for the delivered inertial thrust `thrust` at `(t, x)`.
    pub(crate) fn controls(
        &mut self,
        truth: &mut dyn TruthModel,
        t: f64,
        x: &[f64],
        thrust: Vector3<f64>,
        u: &mut [f64],
    ) {
        let (layout, attitude_loop) = (self.layout, self.attitude_loop);
        u.fill(0.0);
        let (att, rates) = match (layout.thrust_frame, layout.attitude) {
            (ThrustFrame::Body, Some(a)) => match a.rates {
                Some(w) => (a, w),
                None => return,
            },
            _ => {
                u[layout.thrust..layout.thrust + 3].copy_from_slice(thrust.as_slice());
                return;
            }
        };
        let magnitude = thrust.norm();
        if magnitude == 0.0 {
            return;
        }
        let q = attitude_of(x, att.quaternion);
        let w = Vector3::new(x[rates], x[rates + 1], x[rates + 2]);
        let axis = att.thrust_axis;
        let e = Vector3::ith(axis, 1.0);
        let b = q * e;
        let d = thrust / magnitude;
        let cross = b.cross(&d);
        let (s, c) = (cross.norm(), b.dot(&d));
        let phi = if s > 1e-12 {
            cross * (s.atan2(c) / s)
        } else if c > 0.0 {
            Vector3::zeros()
        } else {
            // Pointing the opposite way: half a turn about any axis perpendicular to b.
            let any = if b.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            (any - b * any.dot(&b)).normalize() * std::f64::consts::PI
        };
        let phi_body = q.inverse() * phi;

        // Axial thrust, then what moves ω̇ about it.
        let n_u = u.len();
        self.u0.fill(0.0);
        self.u0[layout.thrust + axis] = magnitude;
        truth.derivative(t, x, &self.u0, &mut self.dx);
        if self.stale {
            truth.control_jacobian(t, x, &self.u0, &mut self.jac);
            self.stale = false;
        }
        let wdot0 = Vector3::new(self.dx[rates], self.dx[rates + 1], self.dx[rates + 2]);
        let axial = layout.thrust + axis;
        let jac = &self.jac;
        let col = |j: usize| {
            Vector3::new(
                jac[rates * n_u + j],
                jac[(rates + 1) * n_u + j],
                jac[(rates + 2) * n_u + j],
            )
        };
        self.columns.clear();
        self.columns
            .extend((0..n_u).filter(|&j| j != axial && col(j).norm_squared() > 0.0));
        let lateral_cap = magnitude * attitude_loop.max_gimbal.map_or(1.0, f64::sin);
        let is_thrust = |j: usize| (layout.thrust..layout.thrust + 3).contains(&j);
        let alpha_max = if self.columns.iter().all(|&j| is_thrust(j)) {
            // At most the two lateral thrust components.
            let mut lateral = [Vector3::zeros(); 2];
            for (l, &j) in lateral.iter_mut().zip(&self.columns) {
                *l = col(j);
            }
            0.5 * lateral_cap * smallest_gain(&lateral[..self.columns.len().min(2)])
        } else {
            f64::INFINITY
        };
        let alpha = angular_acceleration(&attitude_loop, phi_body, w, alpha_max);

        u.copy_from_slice(&self.u0);
        let mut ggt = Matrix3::zeros();
        for &j in &self.columns {
            let g = col(j);
            ggt += g * g.transpose();
        }
        let lambda = 1e-9 * ggt.trace();
        if lambda > 0.0 && lambda.is_finite() {
            let y = (ggt + Matrix3::identity() * lambda)
                .cholesky()
                .map(|ch| ch.solve(&(alpha - wdot0)));
            if let Some(y) = y {
                for &j in &self.columns {
                    u[j] += col(j).dot(&y);
                }
            }
        }
        // Gimbal limit and magnitude on the thrust block.
        let mut lateral = 0.0;
        for i in (0..3).filter(|&i| i != axis) {
            lateral += u[layout.thrust + i].powi(2);
        }
        let lateral = lateral.sqrt();
        let cap = lateral_cap;
        if lateral > cap {
            let k = cap / lateral;
            for i in (0..3).filter(|&i| i != axis) {
                u[layout.thrust + i] *= k;
            }
        }
        let lateral = lateral.min(cap);
        u[axial] = (magnitude * magnitude - lateral * lateral).max(0.0).sqrt();
    }
}

/// The body angular acceleration the loop asks for: a rate command toward the rotation φ,
/// w_des = φ̂ · min(ω_a/(2ζ_a) |φ|, √(2 α_max |φ|)), tracked as α = 2ζ_a ω_a (w_des − w).
/// Unsaturated this is the PD α = ω_a² φ − 2ζ_a ω_a w; the square-root branch (the
/// time-optimal switching curve of a rotation with angular acceleration α_max) keeps the body
/// from building more rate than it can stop when the controls saturate, so a noisy command
/// does not tumble a vehicle with a small gimbal.
fn angular_acceleration(
    l: &AttitudeLoop,
    phi: Vector3<f64>,
    w: Vector3<f64>,
    alpha_max: f64,
) -> Vector3<f64> {
    let angle = phi.norm();
    let (wa, za) = (l.bandwidth, l.damping);
    let w_des = if angle > 0.0 {
        let speed = (wa / (2.0 * za) * angle).min((2.0 * alpha_max * angle).sqrt());
        phi * (speed / angle)
    } else {
        Vector3::zeros()
    };
    (w_des - w) * (2.0 * za * wa)
}

/// The smallest gain ‖G v‖/‖v‖ over directions v in the span of the columns (the smallest
/// non-zero singular value of G = [g₁ g₂ …], from its Gram matrix): the angular acceleration
/// per newton of lateral thrust in the least favourable direction. 0 without columns.
fn smallest_gain(cols: &[Vector3<f64>]) -> f64 {
    match cols {
        [] => 0.0,
        [a] => a.norm(),
        [a, b] => {
            let (p, q, r) = (a.norm_squared(), a.dot(b), b.norm_squared());
            let mean = 0.5 * (p + r);
            let lo = mean - (0.25 * (p - r).powi(2) + q * q).sqrt();
            if lo > 1e-12 * mean {
                lo.sqrt()
            } else {
                // Parallel columns: one direction, its gain.
                (p + r).sqrt()
            }
        }
        more => more.iter().map(|c| c.norm()).fold(f64::INFINITY, f64::min),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligned_attitude_points_the_axis() {
        for d in [
            Vector3::new(1.0, 2.0, -0.5),
            Vector3::new(-1.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
        ] {
            for axis in 0..3 {
                let q = aligned_attitude(d, axis);
                let b = attitude_of(&q, 0) * Vector3::ith(axis, 1.0);
                assert!((b - d.normalize()).norm() < 1e-12, "{d} {axis}");
            }
        }
    }
}
