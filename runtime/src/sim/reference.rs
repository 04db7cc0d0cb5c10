//! The reference: a solved trajectory, between its nodes as the solver discretized it.
//!
//! The lossless discretization holds the thrust acceleration u = T/m first-order (FOH) between
//! nodes and integrates r and v exactly under it (Açıkmeşe & Ploen 2007 §IV; the compiler's
//! `discretize.rs`). So on `[t_k, t_{k+1}]`, τ = t − t_k, h = t_{k+1} − t_k,
//! Δu = u_{k+1} − u_k:
//!
//! ```text
//! a(τ) = g + u_k + Δu τ/h
//! v(τ) = v_k + (g + u_k) τ + Δu τ²/(2h)
//! r(τ) = r_k + v_k τ + (g + u_k) τ²/2 + Δu τ³/(6h)
//! ```
//!
//! and with a zero-order hold (Δu = 0) the same with u = u_k. Each interval starts from its
//! own node, so the reference passes through every node; where the nodes do not satisfy the
//! hold exactly (a successive solution holds T rather than T/m, or a solver tolerance), the
//! end of one interval differs from the next node by that discretization defect. The mass is
//! linear between nodes (reported, and used by the controller only when the truth has no
//! mass). Outside [t_0, t_f] the reference coasts: r = r_f + v_f (t − t_f), v = v_f and a = 0,
//! i.e. the feed-forward thrust acceleration is −g.

use nalgebra::Vector3;

use crate::propagate::Hold;
use crate::trajectory::Trajectory;
use std::fmt;

/// Why a reference could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceError {
    /// Fewer than two nodes.
    TooShort(usize),
    /// Columns of different lengths: which, and how many values it has.
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// Node times not finite or not strictly increasing, at this node.
    Times(usize),
    /// A non-finite value, or a mass that is not positive, at this node.
    Value { what: &'static str, node: usize },
    /// A column the trajectory does not have.
    MissingColumn(String),
}

impl fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReferenceError::TooShort(n) => write!(f, "needs at least two nodes, has {n}"),
            ReferenceError::Length {
                what,
                expected,
                found,
            } => write!(f, "{what} has {found} values for {expected} nodes"),
            ReferenceError::Times(k) => {
                write!(f, "node times are not finite and increasing at node {k}")
            }
            ReferenceError::Value { what, node } => {
                write!(
                    f,
                    "{what} is not finite (or a mass not positive) at node {node}"
                )
            }
            ReferenceError::MissingColumn(c) => write!(f, "the trajectory has no column `{c}`"),
        }
    }
}

impl std::error::Error for ReferenceError {}

/// The reference at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSample {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    /// Total acceleration (thrust acceleration + gravity).
    pub acceleration: Vector3<f64>,
    /// Thrust acceleration T/m: the controller's feed-forward.
    pub thrust_acceleration: Vector3<f64>,
    pub mass: f64,
    /// Thrust, N: the thrust acceleration times the mass.
    pub thrust: Vector3<f64>,
}

/// Names of a trajectory's columns that hold the reference (vectors as `name.x/y/z`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReferenceColumns {
    pub position: String,
    pub velocity: String,
    pub mass: String,
    /// The inertial thrust, N.
    pub thrust: String,
}

impl Default for ReferenceColumns {
    /// The prelude's `point_mass`: `r`, `v`, `m`, `T`.
    fn default() -> Self {
        ReferenceColumns {
            position: "r".into(),
            velocity: "v".into(),
            mass: "m".into(),
            thrust: "T".into(),
        }
    }
}

/// A solved trajectory as a function of time (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    t: Vec<f64>,
    r: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
    m: Vec<f64>,
    /// Thrust acceleration T/m at the nodes.
    u: Vec<Vector3<f64>>,
    gravity: Vector3<f64>,
    hold: Hold,
}

impl Reference {
    /// From node values: times, inertial position, velocity, mass and thrust (N), the gravity
    /// the guidance assumed, and how the solver held the thrust acceleration between nodes.
    pub fn new(
        t: Vec<f64>,
        r: &[[f64; 3]],
        v: &[[f64; 3]],
        m: &[f64],
        thrust: &[[f64; 3]],
        gravity: [f64; 3],
        hold: Hold,
    ) -> Result<Reference, ReferenceError> {
        let n = t.len();
        if n < 2 {
            return Err(ReferenceError::TooShort(n));
        }
        for (what, found) in [
            ("position", r.len()),
            ("velocity", v.len()),
            ("mass", m.len()),
            ("thrust", thrust.len()),
        ] {
            if found != n {
                return Err(ReferenceError::Length {
                    what,
                    expected: n,
                    found,
                });
            }
        }
        if let Some(k) = (0..n).find(|&k| !t[k].is_finite() || (k > 0 && t[k] <= t[k - 1])) {
            return Err(ReferenceError::Times(k));
        }
        let finite = |x: &[f64; 3]| x.iter().all(|c| c.is_finite());
        for (what, col) in [("position", r), ("velocity", v), ("thrust", thrust)] {
            if let Some(node) = col.iter().position(|x| !finite(x)) {
                return Err(ReferenceError::Value { what, node });
            }
        }
        if let Some(node) = m.iter().position(|&x| !(x.is_finite() && x > 0.0)) {
            return Err(ReferenceError::Value { what: "mass", node });
        }
        if !gravity.iter().all(|g| g.is_finite()) {
            return Err(ReferenceError::Value {
                what: "gravity",
                node: 0,
            });
        }
        let vec = |x: &[f64; 3]| Vector3::from(*x);
        Ok(Reference {
            r: r.iter().map(vec).collect(),
            v: v.iter().map(vec).collect(),
            u: thrust.iter().zip(m).map(|(f, &mk)| vec(f) / mk).collect(),
            m: m.to_vec(),
            t,
            gravity: Vector3::from(gravity),
            hold,
        })
    }

    /// From a trajectory's columns (`--trajectory` files, [`Trajectory`]): `position.x` … and
    /// the scalar mass column.
    pub fn from_trajectory(
        trajectory: &Trajectory,
        columns: &ReferenceColumns,
        gravity: [f64; 3],
        hold: Hold,
    ) -> Result<Reference, ReferenceError> {
        let column = |name: &str| {
            trajectory
                .column(name)
                .map(|c| c.values.as_slice())
                .ok_or_else(|| ReferenceError::MissingColumn(name.to_string()))
        };
        let vector = |base: &str| -> Result<Vec<[f64; 3]>, ReferenceError> {
            let [x, y, z] = ["x", "y", "z"].map(|s| column(&format!("{base}.{s}")));
            let (x, y, z) = (x?, y?, z?);
            Ok((0..trajectory.nodes())
                .map(|k| [x, y, z].map(|c| c.get(k).copied().unwrap_or(f64::NAN)))
                .collect())
        };
        Reference::new(
            trajectory.t.clone(),
            &vector(&columns.position)?,
            &vector(&columns.velocity)?,
            column(&columns.mass)?,
            &vector(&columns.thrust)?,
            gravity,
            hold,
        )
    }

    /// The same reference with every time shifted by `dt` (a re-plan solved from its own t = 0).
    pub fn shifted(mut self, dt: f64) -> Reference {
        for t in &mut self.t {
            *t += dt;
        }
        self
    }

    pub fn nodes(&self) -> usize {
        self.t.len()
    }

    pub fn times(&self) -> &[f64] {
        &self.t
    }

    pub fn start_time(&self) -> f64 {
        self.t[0]
    }

    pub fn final_time(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// The last node's position: the landing target.
    pub fn final_position(&self) -> Vector3<f64> {
        self.r[self.r.len() - 1]
    }

    pub fn initial_mass(&self) -> f64 {
        self.m[0]
    }

    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    pub fn hold(&self) -> Hold {
        self.hold
    }

    /// The reference at time `t` (module documentation).
    pub fn sample(&self, t: f64) -> ReferenceSample {
        let n = self.t.len();
        let g = self.gravity;
        let coast = |k: usize, dt: f64| ReferenceSample {
            position: self.r[k] + self.v[k] * dt,
            velocity: self.v[k],
            acceleration: Vector3::zeros(),
            thrust_acceleration: -g,
            mass: self.m[k],
            thrust: -g * self.m[k],
        };
        if t > self.t[n - 1] {
            return coast(n - 1, t - self.t[n - 1]);
        }
        if t < self.t[0] {
            return coast(0, t - self.t[0]);
        }
        // The interval [t_k, t_{k+1}) holding t.
        let k = self
            .t
            .partition_point(|&tk| tk <= t)
            .saturating_sub(1)
            .min(n - 2);
        let (h, tau) = (self.t[k + 1] - self.t[k], t - self.t[k]);
        let s = tau / h;
        let du = match self.hold {
            Hold::Foh => self.u[k + 1] - self.u[k],
            Hold::Zoh => Vector3::zeros(),
        };
        let a0 = g + self.u[k];
        let u = self.u[k] + du * s;
        let mass = self.m[k] + (self.m[k + 1] - self.m[k]) * s;
        ReferenceSample {
            position: self.r[k]
                + self.v[k] * tau
                + a0 * (tau * tau / 2.0)
                + du * (tau * tau * tau / (6.0 * h)),
            velocity: self.v[k] + a0 * tau + du * (tau * tau / (2.0 * h)),
            acceleration: u + g,
            thrust_acceleration: u,
            mass,
            thrust: u * mass,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes of the exact solution under a FOH thrust acceleration u(t) = c + d t with gravity
    /// g: r(t) = r0 + v0 t + (g + c) t²/2 + d t³/6.
    fn exact(t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let g = [0.0, 0.0, -3.7];
        let c = [1.0, -0.5, 4.0];
        let d = [0.1, 0.02, -0.05];
        let (r0, v0) = ([10.0, 20.0, 100.0], [-1.0, 2.0, -5.0]);
        let r = [0, 1, 2]
            .map(|i| r0[i] + v0[i] * t + (g[i] + c[i]) * t * t / 2.0 + d[i] * t * t * t / 6.0);
        let v = [0, 1, 2].map(|i| v0[i] + (g[i] + c[i]) * t + d[i] * t * t / 2.0);
        let u = [0, 1, 2].map(|i| c[i] + d[i] * t);
        (r, v, u)
    }

    fn linear_thrust_reference() -> Reference {
        let t: Vec<f64> = vec![0.0, 1.0, 2.5, 4.0, 7.0];
        let nodes: Vec<_> = t.iter().map(|&s| exact(s)).collect();
        let m = vec![1000.0; t.len()];
        let thrust: Vec<[f64; 3]> = nodes.iter().map(|n| n.2.map(|c| c * 1000.0)).collect();
        let r: Vec<_> = nodes.iter().map(|n| n.0).collect();
        let v: Vec<_> = nodes.iter().map(|n| n.1).collect();
        Reference::new(t, &r, &v, &m, &thrust, [0.0, 0.0, -3.7], Hold::Foh).unwrap()
    }

    #[test]
    fn foh_reference_is_the_exact_cubic_between_nodes() {
        // A thrust acceleration linear in time is exactly a FOH: the interpolation equals the
        // closed form everywhere, not only at nodes (to rounding).
        let reference = linear_thrust_reference();
        for i in 0..=70 {
            let t = i as f64 * 0.1;
            let s = reference.sample(t);
            let (r, v, u) = exact(t);
            for c in 0..3 {
                assert!((s.position[c] - r[c]).abs() < 1e-9, "t {t}: r {c}");
                assert!((s.velocity[c] - v[c]).abs() < 1e-10, "t {t}: v {c}");
                assert!((s.thrust_acceleration[c] - u[c]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn velocity_is_the_derivative_of_position() {
        // Central differences of r against v, and of v against a, inside an interval.
        let reference = linear_thrust_reference();
        let h = 1e-4;
        for t in [0.3, 1.7, 3.1, 5.5] {
            let (p, m) = (reference.sample(t + h), reference.sample(t - h));
            let s = reference.sample(t);
            let dr = (p.position - m.position) / (2.0 * h);
            let dv = (p.velocity - m.velocity) / (2.0 * h);
            assert!((dr - s.velocity).norm() < 1e-6);
            assert!((dv - s.acceleration).norm() < 1e-6);
        }
    }

    #[test]
    fn zoh_holds_the_node_acceleration_and_outside_coasts() {
        let mut reference = linear_thrust_reference();
        reference.hold = Hold::Zoh;
        let s = reference.sample(2.0);
        let (_, v1, u1) = exact(1.0);
        let (r1, _, _) = exact(1.0);
        let a = [u1[0], u1[1], u1[2] - 3.7];
        for c in 0..3 {
            assert!((s.thrust_acceleration[c] - u1[c]).abs() < 1e-12);
            let r = r1[c] + v1[c] + a[c] / 2.0;
            assert!((s.position[c] - r).abs() < 1e-9);
        }
        // After the last node: constant velocity, feed-forward −g.
        let (rf, vf, _) = exact(7.0);
        let s = reference.sample(9.0);
        assert!((s.position - (Vector3::from(rf) + Vector3::from(vf) * 2.0)).norm() < 1e-9);
        assert!((s.thrust_acceleration - Vector3::new(0.0, 0.0, 3.7)).norm() < 1e-12);
        assert_eq!(s.acceleration, Vector3::zeros());
    }

    #[test]
    fn bad_nodes_are_errors() {
        let r = [[0.0; 3]; 2];
        let ok = |t: Vec<f64>, m: &[f64]| Reference::new(t, &r, &r, m, &r, [0.0; 3], Hold::Foh);
        assert_eq!(ok(vec![0.0], &[1.0]), Err(ReferenceError::TooShort(1)));
        assert_eq!(
            ok(vec![0.0, 0.0], &[1.0, 1.0]),
            Err(ReferenceError::Times(1))
        );
        assert!(matches!(
            ok(vec![0.0, 1.0], &[1.0]),
            Err(ReferenceError::Length { what: "mass", .. })
        ));
        assert_eq!(
            ok(vec![0.0, 1.0], &[1.0, 0.0]),
            Err(ReferenceError::Value {
                what: "mass",
                node: 1
            })
        );
        let tr = Trajectory::new(vec![0.0, 1.0]);
        assert_eq!(
            Reference::from_trajectory(&tr, &ReferenceColumns::default(), [0.0; 3], Hold::Foh),
            Err(ReferenceError::MissingColumn("r.x".into()))
        );
    }
}
