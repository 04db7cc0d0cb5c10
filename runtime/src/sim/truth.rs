//! Truth models: the continuous dynamics ẋ = f(t, x, u) the closed loop is flown against, and
//! the layout that says which of their states and controls are position, velocity, mass,
//! attitude, body rates and thrust.
//!
//! A truth model written in the language is a [`DynamicsTape`] (what the compiler's
//! `tape_build` makes of a model, with its params bound): [`TapeTruth`] flies it. Hand-written
//! models implement [`TruthModel`] directly or through [`FnTruth`].
//!
//! Roles are found by structure, not by name — the compiler's `successive::plot::roles` already
//! does this for plots (position and velocity: the pair of 3-vector states with `der r = v`;
//! thrust: the 3-vector force control; mass: the scalar mass state; attitude: the 4-vector
//! state; body rates: the 3-vector inside `omega(·)` in the attitude's `der`; thrust in the body
//! frame when the velocity's `der` rotates it by the attitude). [`TruthRoles`] carries those
//! block indices and [`TruthLayout::from_roles`] turns them into offsets.

use crate::tape::{DynamicsEval, DynamicsTape, VarLayout};

use super::SimError;

/// Continuous dynamics ẋ = f(t, x, u) over flat state and control vectors.
pub trait TruthModel {
    fn n_x(&self) -> usize;
    fn n_u(&self) -> usize;

    /// Writes ẋ = f(t, x, u) into `dx` (`n_x` values).
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);

    /// Writes ∂f/∂u at `(t, x, u)`, row-major `n_x × n_u`, into `jac`. Used by the attitude
    /// loop of a body-frame truth to find which controls turn the body and how much. The
    /// default is central differences (step 1e-6·max(1, |u_j|)); it allocates two vectors per
    /// call, so models flown with body-frame thrust should override it ([`TapeTruth`] does,
    /// with the tape's symbolic Jacobian).
    fn control_jacobian(&mut self, t: f64, x: &[f64], u: &[f64], jac: &mut [f64]) {
        let (n, m) = (self.n_x(), self.n_u());
        let mut up = vec![0.0; n];
        let mut down = vec![0.0; n];
        let mut uu = u.to_vec();
        for j in 0..m {
            let h = 1e-6 * u[j].abs().max(1.0);
            uu[j] = u[j] + h;
            self.derivative(t, x, &uu, &mut up);
            uu[j] = u[j] - h;
            self.derivative(t, x, &uu, &mut down);
            uu[j] = u[j];
            for i in 0..n {
                jac[i * m + j] = (up[i] - down[i]) / (2.0 * h);
            }
        }
    }

    /// Names and places of the state blocks, for the flown trajectory's columns. Default: one
    /// block `x`.
    fn states(&self) -> Vec<VarLayout> {
        vec![VarLayout {
            name: "x".into(),
            offset: 0,
            len: self.n_x(),
        }]
    }

    /// Names and places of the control blocks. Default: one block `u`.
    fn controls(&self) -> Vec<VarLayout> {
        vec![VarLayout {
            name: "u".into(),
            offset: 0,
            len: self.n_u(),
        }]
    }
}

/// A model written in the language: the compiler's dynamics tape with its params (the
/// mission's input values, in the tape's param order) bound.
#[derive(Debug, Clone)]
pub struct TapeTruth<'a> {
    dynamics: &'a DynamicsTape,
    params: Vec<f64>,
    work: Vec<f64>,
    full: DynamicsEval,
}

impl<'a> TapeTruth<'a> {
    /// `params` must have [`DynamicsTape::n_p`] values.
    pub fn new(dynamics: &'a DynamicsTape, params: Vec<f64>) -> Result<TapeTruth<'a>, SimError> {
        if params.len() != dynamics.n_p() {
            return Err(SimError::Params {
                expected: dynamics.n_p(),
                found: params.len(),
            });
        }
        Ok(TapeTruth {
            dynamics,
            params,
            work: vec![0.0; dynamics.values().work_len()],
            full: DynamicsEval::new(dynamics),
        })
    }

    pub fn dynamics(&self) -> &DynamicsTape {
        self.dynamics
    }

    pub fn params(&self) -> &[f64] {
        &self.params
    }
}

impl TruthModel for TapeTruth<'_> {
    fn n_x(&self) -> usize {
        self.dynamics.n_x()
    }

    fn n_u(&self) -> usize {
        self.dynamics.n_u()
    }

    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        self.dynamics
            .values()
            .eval(x, u, &self.params, t, &mut self.work, dx);
    }

    fn control_jacobian(&mut self, t: f64, x: &[f64], u: &[f64], jac: &mut [f64]) {
        self.full.eval(self.dynamics, x, u, &self.params, t);
        let b = self.full.b();
        jac[..b.len()].copy_from_slice(b);
    }

    fn states(&self) -> Vec<VarLayout> {
        let s = self.dynamics.states();
        if s.is_empty() {
            vec![VarLayout {
                name: "x".into(),
                offset: 0,
                len: self.n_x(),
            }]
        } else {
            s.to_vec()
        }
    }

    fn controls(&self) -> Vec<VarLayout> {
        let c = self.dynamics.controls();
        if c.is_empty() {
            vec![VarLayout {
                name: "u".into(),
                offset: 0,
                len: self.n_u(),
            }]
        } else {
            c.to_vec()
        }
    }
}

/// A hand-written truth model from a closure `f(t, x, u, dx)`, with named blocks.
pub struct FnTruth<F> {
    n_x: usize,
    n_u: usize,
    f: F,
    states: Vec<VarLayout>,
    controls: Vec<VarLayout>,
}

impl<F: FnMut(f64, &[f64], &[f64], &mut [f64])> FnTruth<F> {
    /// `states` and `controls` name the blocks as `(name, length)` in order; their lengths add
    /// up to `n_x` and `n_u`.
    pub fn new(states: &[(&str, usize)], controls: &[(&str, usize)], f: F) -> FnTruth<F> {
        let blocks = |v: &[(&str, usize)]| {
            let mut offset = 0;
            v.iter()
                .map(|&(name, len)| {
                    let b = VarLayout {
                        name: name.to_string(),
                        offset,
                        len,
                    };
                    offset += len;
                    b
                })
                .collect::<Vec<_>>()
        };
        let (states, controls) = (blocks(states), blocks(controls));
        let total = |v: &[VarLayout]| v.last().map_or(0, |b| b.offset + b.len);
        FnTruth {
            n_x: total(&states),
            n_u: total(&controls),
            f,
            states,
            controls,
        }
    }
}

impl<F: FnMut(f64, &[f64], &[f64], &mut [f64])> TruthModel for FnTruth<F> {
    fn n_x(&self) -> usize {
        self.n_x
    }

    fn n_u(&self) -> usize {
        self.n_u
    }

    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        (self.f)(t, x, u, dx)
    }

    fn states(&self) -> Vec<VarLayout> {
        self.states.clone()
    }

    fn controls(&self) -> Vec<VarLayout> {
        self.controls.clone()
    }
}

/// In which frame the truth model's thrust control is expressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThrustFrame {
    /// The control is the inertial thrust: the command is applied as it is (a point mass).
    Inertial,
    /// The control is the thrust in the body frame: its magnitude is the command's, along the
    /// body thrust axis, and an attitude loop turns the body toward the commanded direction
    /// with whatever controls move the body rates (the thrust's lateral components about a
    /// thrust point — a gimbal — or torque controls). Needs [`TruthLayout::attitude`] with
    /// rates.
    Body,
}

/// Where the attitude lives in the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attitude {
    /// Offset of the unit quaternion (4 values, scalar first, body → inertial).
    pub quaternion: usize,
    /// Offset of the body rates (3 values, body frame, rad/s), when the model has them.
    pub rates: Option<usize>,
    /// The body axis (0, 1, 2) the engine thrusts along: the prelude's `rigid_body` uses the
    /// body axis with the index of the mission's `frame up`.
    pub thrust_axis: usize,
}

/// Which flat state and control components play which part (offsets into `x` and `u`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TruthLayout {
    /// Offset of the inertial position (3 values, m).
    pub position: usize,
    /// Offset of the inertial velocity (3 values, m/s).
    pub velocity: usize,
    /// Offset of the mass (kg), when the model has one. Without it the controller uses the
    /// reference's mass and no fuel is reported.
    pub mass: Option<usize>,
    /// Offset of the thrust control (3 values, N).
    pub thrust: usize,
    pub thrust_frame: ThrustFrame,
    pub attitude: Option<Attitude>,
    /// Index of the altitude axis in the inertial frame (the mission's `frame up`).
    pub up: usize,
}

/// Roles by block index (the compiler's `successive::plot::Roles`): indices into the model's
/// state and control blocks ([`DynamicsTape::states`], [`DynamicsTape::controls`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TruthRoles {
    pub position: usize,
    pub velocity: usize,
    pub mass: Option<usize>,
    pub thrust: usize,
    pub attitude: Option<usize>,
    pub rate: Option<usize>,
    /// The thrust is in the body frame (rotated by the attitude in the dynamics).
    pub body_thrust: bool,
}

impl TruthLayout {
    /// A point mass: `[r (3), v (3), m]` states and an inertial thrust `T (3)`, the prelude's
    /// `point_mass` layout.
    pub fn point_mass(up: usize) -> TruthLayout {
        TruthLayout {
            position: 0,
            velocity: 3,
            mass: Some(6),
            thrust: 0,
            thrust_frame: ThrustFrame::Inertial,
            attitude: None,
            up,
        }
    }

    /// The layout from roles by block: block lengths are checked (3 for position, velocity,
    /// thrust and rates, 4 for the attitude, 1 for the mass). The body thrust axis is `up`
    /// (the prelude's convention).
    pub fn from_roles(
        states: &[VarLayout],
        controls: &[VarLayout],
        roles: &TruthRoles,
        up: usize,
    ) -> Result<TruthLayout, SimError> {
        let block = |blocks: &[VarLayout], i: usize, len: usize, what: &str| {
            let b = blocks
                .get(i)
                .ok_or_else(|| SimError::Layout(format!("no block {i} for the {what}")))?;
            if b.len != len {
                return Err(SimError::Layout(format!(
                    "the {what} `{}` has {} components, not {len}",
                    b.name, b.len
                )));
            }
            Ok(b.offset)
        };
        let attitude = match roles.attitude {
            Some(q) => Some(Attitude {
                quaternion: block(states, q, 4, "attitude")?,
                rates: roles
                    .rate
                    .map(|w| block(states, w, 3, "body rates"))
                    .transpose()?,
                thrust_axis: up,
            }),
            None => None,
        };
        let layout = TruthLayout {
            position: block(states, roles.position, 3, "position")?,
            velocity: block(states, roles.velocity, 3, "velocity")?,
            mass: roles
                .mass
                .map(|m| block(states, m, 1, "mass"))
                .transpose()?,
            thrust: block(controls, roles.thrust, 3, "thrust")?,
            thrust_frame: if roles.body_thrust {
                ThrustFrame::Body
            } else {
                ThrustFrame::Inertial
            },
            attitude,
            up,
        };
        Ok(layout)
    }

    /// Checks the layout against a model of `n_x` states and `n_u` controls.
    pub fn validate(&self, n_x: usize, n_u: usize) -> Result<(), SimError> {
        let fits = |offset: usize, len: usize, n: usize, what: &str| {
            if offset + len > n {
                Err(SimError::Layout(format!(
                    "the {what} at offset {offset} ({len} values) does not fit in {n}"
                )))
            } else {
                Ok(())
            }
        };
        fits(self.position, 3, n_x, "position")?;
        fits(self.velocity, 3, n_x, "velocity")?;
        if let Some(m) = self.mass {
            fits(m, 1, n_x, "mass")?;
        }
        fits(self.thrust, 3, n_u, "thrust")?;
        if self.up > 2 {
            return Err(SimError::Layout(format!(
                "the up axis must be 0, 1 or 2, not {}",
                self.up
            )));
        }
        if let Some(a) = &self.attitude {
            fits(a.quaternion, 4, n_x, "attitude")?;
            if let Some(w) = a.rates {
                fits(w, 3, n_x, "body rates")?;
            }
            if a.thrust_axis > 2 {
                return Err(SimError::Layout(format!(
                    "the body thrust axis must be 0, 1 or 2, not {}",
                    a.thrust_axis
                )));
            }
        }
        if self.thrust_frame == ThrustFrame::Body && self.attitude.is_none_or(|a| a.rates.is_none())
        {
            return Err(SimError::Layout(
                "body-frame thrust needs an attitude quaternion and body rates to steer by".into(),
            ));
        }
        Ok(())
    }

    /// The SI unit of the flat state component's block, by role (`""` for other states).
    pub(crate) fn state_unit(&self, block: &VarLayout) -> &'static str {
        let o = block.offset;
        if o == self.position {
            "m"
        } else if o == self.velocity {
            "m/s"
        } else if Some(o) == self.mass {
            "kg"
        } else if self.attitude.is_some_and(|a| Some(o) == a.rates) {
            "rad/s"
        } else {
            ""
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tape::TapeBuilder;

    /// ẋ0 = x1·u0², ẋ1 = sin(u1)·x0 + t·u0: the tape's symbolic ∂f/∂u against the default
    /// central differences of the same function.
    #[test]
    fn tape_jacobian_matches_central_differences() {
        let mut b = TapeBuilder::new(2, 2, 0);
        let (x0, x1, u0, u1, t) = (b.state(0), b.state(1), b.control(0), b.control(1), b.time());
        let u0sq = b.mul(u0, u0);
        let f0 = b.mul(x1, u0sq);
        let s = b.sin(u1);
        let a = b.mul(s, x0);
        let c = b.mul(t, u0);
        let f1 = b.add(a, c);
        let tape = b.dynamics(&[f0, f1]).unwrap();
        let mut truth = TapeTruth::new(&tape, Vec::new()).unwrap();
        let mut by_fd = FnTruth::new(&[("x", 2)], &[("u", 2)], |t, x, u, dx| {
            dx[0] = x[1] * u[0] * u[0];
            dx[1] = u[1].sin() * x[0] + t * u[0];
        });
        let (x, u) = ([1.5, -2.0], [0.7, 0.3]);
        let mut exact = [0.0; 4];
        let mut approx = [0.0; 4];
        truth.control_jacobian(0.4, &x, &u, &mut exact);
        by_fd.control_jacobian(0.4, &x, &u, &mut approx);
        let want = [2.0 * x[1] * u[0], 0.0, 0.4, u[1].cos() * x[0]];
        for i in 0..4 {
            assert!((exact[i] - want[i]).abs() < 1e-12, "{i}");
            assert!((approx[i] - want[i]).abs() < 1e-8, "{i}");
        }
        assert!(TapeTruth::new(&tape, vec![1.0]).is_err());
    }

    #[test]
    fn layouts_are_checked() {
        let blocks = |v: &[(&str, usize)]| {
            let mut o = 0;
            v.iter()
                .map(|&(n, len)| {
                    let b = VarLayout {
                        name: n.into(),
                        offset: o,
                        len,
                    };
                    o += len;
                    b
                })
                .collect::<Vec<_>>()
        };
        let states = blocks(&[("m", 1), ("r", 3), ("v", 3), ("q", 4), ("w", 3)]);
        let controls = blocks(&[("T", 3)]);
        let roles = TruthRoles {
            position: 1,
            velocity: 2,
            mass: Some(0),
            thrust: 0,
            attitude: Some(3),
            rate: Some(4),
            body_thrust: true,
        };
        let l = TruthLayout::from_roles(&states, &controls, &roles, 0).unwrap();
        assert_eq!(
            (l.position, l.velocity, l.mass, l.thrust),
            (1, 4, Some(0), 0)
        );
        assert_eq!(
            l.attitude,
            Some(Attitude {
                quaternion: 7,
                rates: Some(11),
                thrust_axis: 0
            })
        );
        assert!(l.validate(14, 3).is_ok());
        assert!(l.validate(13, 3).is_err());
        // A quaternion role on a 3-vector, and a body thrust without rates.
        let bad = TruthRoles {
            attitude: Some(4),
            ..roles
        };
        assert!(TruthLayout::from_roles(&states, &controls, &bad, 0).is_err());
        let no_rates = TruthRoles {
            rate: None,
            ..roles
        };
        let l = TruthLayout::from_roles(&states, &controls, &no_rates, 0).unwrap();
        assert!(matches!(l.validate(14, 3), Err(SimError::Layout(_))));
    }
}
