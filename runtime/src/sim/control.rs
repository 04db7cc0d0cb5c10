//! The tracking controller: a PID per axis on the position error with feed-forward of the
//! reference thrust acceleration, multiplied by the mass (Mazouz 2019 §4.4):
//!
//! ```text
//! T_cmd = m (a_ref + K_P e_r + K_I ∫e_r + K_D e_v),   e_r = r_ref − r,  e_v = v_ref − v
//! ```
//!
//! with `a_ref` the reference *thrust* acceleration (T/m of the reference; gravity is the
//! truth's business on both sides), run at its own rate with the command held between updates
//! (zero-order hold), the integral accumulated by rectangles at the update period, and the
//! command clipped to the thrust bounds ([`ThrustLimits`]).
//!
//! Anti-windup is conditional integration (Åström & Hägglund, *Advanced PID Control*, 2006,
//! §3.5): an update whose command has to be clipped does not add its error to the integral (the
//! command is then recomputed with the integral as it was). An optional clamp bounds each
//! component of the integral.

use nalgebra::Vector3;

use super::reference::ReferenceSample;
use super::SimError;

/// Per-axis gains (1/s², 1/s³, 1/s on the position error, its integral and the velocity error).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    pub kp: Vector3<f64>,
    pub ki: Vector3<f64>,
    pub kd: Vector3<f64>,
}

/// Closed-loop poles to place, as a continuous-time design mapped to the sampled loop
/// (z = e^{sT}): a complex pair of natural frequency `natural_frequency` (rad/s) and damping
/// `damping`, and the integral's real pole at s = −`integral_pole` (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleDesign {
    pub natural_frequency: f64,
    pub damping: f64,
    pub integral_pole: f64,
}

impl PoleDesign {
    /// The default design: ω_n = 0.5 rad/s, ζ = 0.8, integral pole 0.2 rad/s (see
    /// [`PidGains::stable`] for why).
    pub const DEFAULT: PoleDesign = PoleDesign {
        natural_frequency: 0.5,
        damping: 0.8,
        integral_pole: 0.2,
    };
}

impl PidGains {
    /// The same gains on every axis.
    pub fn uniform(kp: f64, ki: f64, kd: f64) -> PidGains {
        PidGains {
            kp: Vector3::repeat(kp),
            ki: Vector3::repeat(ki),
            kd: Vector3::repeat(kd),
        }
    }

    /// The thesis's gains as printed (Mazouz 2019 §7.1.2): K_P = 0.875, K_I = 0.75,
    /// K_D = 0.125 on every axis.
    ///
    /// **Unstable as printed.** On a double integrator the tracking error obeys
    /// ë = −K_P e − K_I ∫e − K_D ė, whose characteristic polynomial
    /// s³ + K_D s² + K_P s + K_I = s³ + 0.125 s² + 0.875 s + 0.75 has roots
    /// −0.625 and +0.25 ± 1.06i: Routh–Hurwitz needs K_D K_P > K_I and 0.109 < 0.75. Any initial
    /// error grows as e^{0.25 t} (×12 in 10 s). Without the integral (K_I = 0) the PD loop is
    /// stable but barely damped, ζ = K_D / (2√K_P) ≈ 0.07 (refs/closed-loop.md). Kept so the
    /// thesis can be reproduced and the instability shown; fly [`PidGains::stable`].
    pub fn thesis() -> PidGains {
        PidGains::uniform(0.875, 0.75, 0.125)
    }

    /// The stable default at `rate` Hz: [`PidGains::placed`] with [`PoleDesign::DEFAULT`]
    /// (ω_n = 0.5 rad/s, ζ = 0.8, integral pole 0.2 rad/s). At 20 Hz:
    /// K_P = 0.3999, K_I = 0.04877, K_D = 0.9854 (continuous-time limit: 0.41, 0.05, 1.0).
    ///
    /// Why these poles: the loop must reject navigation noise as much as it tracks. A
    /// bandwidth of 0.5 rad/s (time constant ≈ 2.5 s, a small fraction of a 60–80 s descent)
    /// with ζ = 0.8 (1.5 % overshoot) and a slower integral (5 s) keeps the steady-state
    /// position error under the thesis's navigation errors (σ_r = 1 m, σ_v = 0.5 m/s per
    /// update at 20 Hz) at ≈ 0.18 m per axis while the command noise is ≈ 0.64 m/s² per axis;
    /// doubling the bandwidth doubles the command noise for no smaller position error. A
    /// constant acceleration disturbance d (e.g. a thrust bias) peaks at about d/ω_n² in
    /// position and is then removed by the integral.
    pub fn stable(rate: f64) -> Result<PidGains, SimError> {
        PidGains::placed(rate, &PoleDesign::DEFAULT)
    }

    /// Gains that put the poles of the *sampled* loop exactly at z_i = e^{s_i T}, T = 1/rate,
    /// for the poles s_i of `design`.
    ///
    /// Derivation. Per axis, with perfect navigation, exact feed-forward and no clipping, the
    /// error e = r_ref − r of a double integrator under a command held for T obeys, from one
    /// update k to the next (the integral I includes the current error, I_k = I_{k−1} + T e_k,
    /// and c_k = K_P e_k + K_I I_k + K_D ė_k is the feedback acceleration):
    ///
    /// ```text
    /// e_{k+1} = e_k + T ė_k − T²/2 · c_k
    /// ė_{k+1} = ė_k − T c_k
    /// I_k     = I_{k−1} + T e_k
    /// ```
    ///
    /// With the state z_k = (e_k, ė_k, I_{k−1}), c_k = F z_k for F = (K_P + T K_I, K_D, K_I),
    /// z_{k+1} = (A − B F) z_k with A = [[1, T, 0], [0, 1, 0], [T, 0, 1]], B = (T²/2, T, 0)ᵀ.
    /// In w = z − 1 its characteristic polynomial is (expanding det(zI − A + BF) along the last
    /// row)
    ///
    /// ```text
    /// w³ + (T F₂ + T² F₁/2) w² + (T² F₁ + T³ F₃/2) w + T³ F₃
    /// ```
    ///
    /// affine in F (one input). Matching it to Π(w − (z_i − 1)) = w³ + c₂ w² + c₁ w + c₀ gives
    /// F₃ = c₀/T³, F₁ = (c₁ − c₀/2)/T², F₂ = (c₂ − T² F₁/2)/T, i.e. K_I = F₃, K_D = F₂,
    /// K_P = F₁ − T K_I. As T → 0 these tend to the continuous coefficients of
    /// (s² + 2ζω_n s + ω_n²)(s + p): K_D = 2ζω_n + p, K_P = ω_n² + 2ζω_n p, K_I = ω_n² p.
    pub fn placed(rate: f64, design: &PoleDesign) -> Result<PidGains, SimError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(SimError::Setting {
                name: "control.rate",
                value: rate,
                expected: "a positive rate in Hz",
            });
        }
        let PoleDesign {
            natural_frequency: wn,
            damping: zeta,
            integral_pole: p,
        } = *design;
        for (name, value) in [
            ("natural_frequency", wn),
            ("damping", zeta),
            ("integral_pole", p),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SimError::Setting {
                    name,
                    value,
                    expected: "positive",
                });
            }
        }
        if zeta >= 1.0 {
            return Err(SimError::Setting {
                name: "damping",
                value: zeta,
                expected: "below 1 (a complex pole pair)",
            });
        }
        let t = 1.0 / rate;
        // z = e^{sT} for s = −ζω_n ± iω_n√(1 − ζ²), and s = −p; then w = z − 1.
        let decay = (-zeta * wn * t).exp();
        let phase = wn * (1.0 - zeta * zeta).sqrt() * t;
        let (a, b) = (decay * phase.cos() - 1.0, decay * phase.sin());
        let rho = (-p * t).exp() - 1.0;
        let pair = a * a + b * b;
        let c2 = -(2.0 * a + rho);
        let c1 = pair + 2.0 * a * rho;
        let c0 = -pair * rho;
        let f3 = c0 / t.powi(3);
        let f1 = (c1 - c0 / 2.0) / (t * t);
        let f2 = (c2 - t * t * f1 / 2.0) / t;
        Ok(PidGains::uniform(f1 - t * f3, f3, f2))
    }

    fn validate(&self) -> Result<(), SimError> {
        for (name, k) in [("kp", self.kp), ("ki", self.ki), ("kd", self.kd)] {
            if let Some(&v) = k.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err(SimError::Setting {
                    name,
                    value: v,
                    expected: "a finite, non-negative gain",
                });
            }
        }
        Ok(())
    }
}

/// The controller's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PidSettings {
    /// Update rate, Hz (default 20, the thesis's). At most the truth rate 1/step.
    pub rate: f64,
    /// Default [`PidGains::stable`] at 20 Hz.
    pub gains: PidGains,
    /// Conditional integration (default true): see the module documentation.
    pub anti_windup: bool,
    /// Bound on |∫e_r| per axis, m·s (default none).
    pub integral_limit: Option<f64>,
}

impl Default for PidSettings {
    fn default() -> Self {
        PidSettings {
            rate: 20.0,
            // The default design at 20 Hz is valid by construction; the fallback (the
            // continuous-time gains of the same poles) is never taken.
            gains: PidGains::stable(20.0).unwrap_or(PidGains::uniform(0.41, 0.05, 1.0)),
            anti_windup: true,
            integral_limit: None,
        }
    }
}

impl PidSettings {
    /// Checks the rate and gains (the rate against the truth in [`super::SimSettings`]).
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(SimError::Setting {
                name: "control.rate",
                value: self.rate,
                expected: "a positive rate in Hz",
            });
        }
        self.gains.validate()?;
        if let Some(l) = self.integral_limit {
            if l.is_nan() || l < 0.0 {
                return Err(SimError::Setting {
                    name: "control.integral_limit",
                    value: l,
                    expected: "non-negative",
                });
            }
        }
        Ok(())
    }
}

/// A cone the thrust must stay in: within `max_angle` (rad) of the unit `axis` (Açıkmeşe &
/// Ploen 2007, Eq. 34; the prelude's `pointing`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pointing {
    pub axis: Vector3<f64>,
    pub max_angle: f64,
}

/// Bounds on the commanded thrust: ρ1 ≤ ‖T‖ ≤ ρ2 and an optional pointing cone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustLimits {
    /// ρ1, N (default 0).
    pub min: f64,
    /// ρ2, N (default ∞).
    pub max: f64,
    pub pointing: Option<Pointing>,
}

impl Default for ThrustLimits {
    fn default() -> Self {
        ThrustLimits {
            min: 0.0,
            max: f64::INFINITY,
            pointing: None,
        }
    }
}

impl ThrustLimits {
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.min >= 0.0 && self.min.is_finite()) {
            return Err(SimError::Setting {
                name: "thrust_min",
                value: self.min,
                expected: "finite and non-negative",
            });
        }
        if self.max.is_nan() || self.max < self.min {
            return Err(SimError::Setting {
                name: "thrust_max",
                value: self.max,
                expected: "at least thrust_min",
            });
        }
        if let Some(p) = &self.pointing {
            let n = p.axis.norm();
            if !(n.is_finite() && (n - 1.0).abs() < 1e-9) {
                return Err(SimError::Setting {
                    name: "pointing.axis",
                    value: n,
                    expected: "a unit vector",
                });
            }
            if !(p.max_angle > 0.0 && p.max_angle <= std::f64::consts::PI) {
                return Err(SimError::Setting {
                    name: "pointing.max_angle",
                    value: p.max_angle,
                    expected: "in (0, π] rad",
                });
            }
        }
        Ok(())
    }

    /// Both bounds times `scale` (the thesis's "thrust misalignment", a bound scaling).
    pub fn scaled(&self, scale: f64) -> ThrustLimits {
        ThrustLimits {
            min: self.min * scale,
            max: self.max * scale,
            pointing: self.pointing,
        }
    }

    /// The command inside the bounds, and whether it had to move. A direction outside the
    /// pointing cone is turned onto the cone's edge (in the plane of the axis and the
    /// command) keeping its magnitude; then the magnitude is clamped to [min, max]. A zero
    /// command with min > 0 points along the cone's axis, else along `fallback` (a unit
    /// vector, e.g. up).
    pub fn clip(&self, thrust: Vector3<f64>, fallback: Vector3<f64>) -> (Vector3<f64>, bool) {
        let mut t = thrust;
        let mut clipped = false;
        if let Some(p) = &self.pointing {
            let n = t.norm();
            if n > 0.0 && t.dot(&p.axis) < p.max_angle.cos() * n {
                let perp = t - p.axis * t.dot(&p.axis);
                let side = if perp.norm() > 1e-12 * n {
                    perp.normalize()
                } else {
                    // Straight against the axis: any side will do; take the one closest to
                    // the first coordinate axis not along it.
                    let e = if p.axis.x.abs() < 0.9 {
                        Vector3::x()
                    } else {
                        Vector3::y()
                    };
                    (e - p.axis * e.dot(&p.axis)).normalize()
                };
                t = (p.axis * p.max_angle.cos() + side * p.max_angle.sin()) * n;
                clipped = true;
            }
        }
        let n = t.norm();
        if n < self.min {
            let dir = if n > 0.0 {
                t / n
            } else {
                self.pointing.map_or(fallback, |p| p.axis)
            };
            t = dir * self.min;
            clipped = true;
        } else if n > self.max {
            t *= self.max / n;
            clipped = true;
        }
        (t, clipped)
    }
}

/// What the controller knows of the vehicle at an update: the navigated state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub mass: f64,
}

/// One update's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The clipped inertial thrust command, N.
    pub thrust: Vector3<f64>,
    /// The command before clipping.
    pub unclipped: Vector3<f64>,
    /// The bounds moved the command.
    pub saturated: bool,
}

/// The PID of the module documentation, with its integral state.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    settings: PidSettings,
    period: f64,
    integral: Vector3<f64>,
}

impl Pid {
    pub fn new(settings: &PidSettings) -> Result<Pid, SimError> {
        settings.validate()?;
        Ok(Pid {
            settings: settings.clone(),
            period: 1.0 / settings.rate,
            integral: Vector3::zeros(),
        })
    }

    /// The update period, s.
    pub fn period(&self) -> f64 {
        self.period
    }

    pub fn integral(&self) -> Vector3<f64> {
        self.integral
    }

    /// Forgets the integral (after a re-plan: the new reference starts at the navigated state).
    pub fn reset(&mut self) {
        self.integral = Vector3::zeros();
    }

    /// One update: the command from the reference and the navigated state, clipped to
    /// `limits` (`fallback` as in [`ThrustLimits::clip`]).
    pub fn update(
        &mut self,
        reference: &ReferenceSample,
        nav: &NavState,
        limits: &ThrustLimits,
        fallback: Vector3<f64>,
    ) -> Command {
        let g = &self.settings.gains;
        let e_r = reference.position - nav.position;
        let e_v = reference.velocity - nav.velocity;
        let clamp = |i: Vector3<f64>| match self.settings.integral_limit {
            Some(l) => i.map(|c| c.clamp(-l, l)),
            None => i,
        };
        let command = |integral: &Vector3<f64>| {
            (reference.thrust_acceleration
                + g.kp.component_mul(&e_r)
                + g.ki.component_mul(integral)
                + g.kd.component_mul(&e_v))
                * nav.mass
        };
        let candidate = clamp(self.integral + e_r * self.period);
        let unclipped = command(&candidate);
        let (thrust, saturated) = limits.clip(unclipped, fallback);
        if saturated && self.settings.anti_windup {
            let unclipped = command(&self.integral);
            let (thrust, saturated) = limits.clip(unclipped, fallback);
            return Command {
                thrust,
                unclipped,
                saturated,
            };
        }
        self.integral = candidate;
        Command {
            thrust,
            unclipped,
            saturated,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Complex, Matrix3};

    /// The sampled error dynamics of the derivation, z = (e, ė, I_{k−1}).
    fn loop_matrix(g: &PidGains, t: f64) -> Matrix3<f64> {
        let (kp, ki, kd) = (g.kp.x, g.ki.x, g.kd.x);
        let f = [kp + t * ki, kd, ki];
        let b = [t * t / 2.0, t, 0.0];
        let a = Matrix3::new(1.0, t, 0.0, 0.0, 1.0, 0.0, t, 0.0, 1.0);
        Matrix3::from_fn(|i, j| a[(i, j)] - b[i] * f[j])
    }

    /// Eigenvalues of the loop by nalgebra's Schur decomposition — independent of the
    /// closed-form derivation.
    fn poles(m: Matrix3<f64>) -> Vec<Complex<f64>> {
        m.complex_eigenvalues().iter().copied().collect()
    }

    #[test]
    fn placed_gains_put_the_sampled_poles_where_asked() {
        for rate in [20.0, 50.0, 100.0] {
            let t = 1.0 / rate;
            let d = PoleDesign::DEFAULT;
            let g = PidGains::placed(rate, &d).unwrap();
            let wd = d.natural_frequency * (1.0 - d.damping * d.damping).sqrt();
            let pair = Complex::new(-d.damping * d.natural_frequency, wd);
            let want = [
                (pair * t).exp(),
                (pair.conj() * t).exp(),
                Complex::new((-d.integral_pole * t).exp(), 0.0),
            ];
            let got = poles(loop_matrix(&g, t));
            for w in want {
                let closest = got.iter().map(|z| (z - w).norm()).fold(f64::MAX, f64::min);
                assert!(closest < 1e-9, "rate {rate}: pole {w} missing from {got:?}");
            }
        }
    }

    #[test]
    fn stable_default_gains_at_20_hz_match_the_documented_numbers() {
        let g = PidGains::stable(20.0).unwrap();
        // The numbers in the doc comment of `stable`, to their printed digits.
        assert!((g.kp.x - 0.3999).abs() < 5e-5, "{}", g.kp.x);
        assert!((g.ki.x - 0.04877).abs() < 5e-6, "{}", g.ki.x);
        assert!((g.kd.x - 0.9854).abs() < 5e-5, "{}", g.kd.x);
        // Near the continuous-time limit of the same poles, (s² + 0.8 s + 0.25)(s + 0.2).
        assert!((g.kp.x - 0.41).abs() < 0.02 && (g.ki.x - 0.05).abs() < 0.002);
        assert!((g.kd.x - 1.0).abs() < 0.02);
        // Routh–Hurwitz of the continuous loop holds: K_D K_P > K_I.
        assert!(g.kd.x * g.kp.x > g.ki.x);
        assert_eq!(PidSettings::default().gains, g);
    }

    #[test]
    fn thesis_gains_have_the_unstable_roots_of_refs() {
        // s³ + K_D s² + K_P s + K_I: roots as the eigenvalues of its companion matrix.
        let g = PidGains::thesis();
        let (kp, ki, kd) = (g.kp.x, g.ki.x, g.kd.x);
        let companion = Matrix3::new(-kd, -kp, -ki, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let roots = poles(companion);
        // refs/closed-loop.md: +0.25 ± 1.06i (and the real root −0.625, from the sum of the
        // roots −K_D).
        let pair = roots.iter().find(|z| z.im > 0.0).unwrap();
        assert!((pair.re - 0.25).abs() < 0.005 && (pair.im - 1.06).abs() < 0.005);
        let real = roots.iter().find(|z| z.im.abs() < 1e-9).unwrap();
        assert!((real.re + 0.625).abs() < 0.005);
        for z in &roots {
            let p = z * z * z + z * z * kd + z * kp + Complex::new(ki, 0.0);
            assert!(p.norm() < 1e-12, "{z} is not a root");
        }
        // Routh: K_D K_P = 0.109 < K_I = 0.75.
        assert!((kd * kp - 0.109375).abs() < 1e-12 && kd * kp < ki);
        // The sampled loop at 20 Hz is unstable too: a pole outside the unit circle, with
        // ln|z|/T ≈ 0.25 /s or more.
        let t = 0.05;
        let worst = poles(loop_matrix(&g, t))
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        // The hold's delay makes the sampled loop a little worse than the continuous one
        // (0.261 /s against 0.25 /s).
        let growth = worst.ln() / t;
        assert!(worst > 1.0 && (0.25..0.27).contains(&growth), "{growth}");
        // The PD part alone: stable, ζ = K_D / (2√K_P) ≈ 0.07.
        let zeta = kd / (2.0 * kp.sqrt());
        assert!((zeta - 0.0668).abs() < 1e-3);
    }

    #[test]
    fn clip_respects_magnitude_and_cone() {
        let up = Vector3::x();
        let limits = ThrustLimits {
            min: 2.0,
            max: 10.0,
            pointing: Some(Pointing {
                axis: up,
                max_angle: 30f64.to_radians(),
            }),
        };
        // Inside: untouched.
        let inside = Vector3::new(5.0, 1.0, 0.0);
        assert_eq!(limits.clip(inside, up), (inside, false));
        // Too large: scaled onto the max.
        let (t, c) = limits.clip(Vector3::new(20.0, 0.0, 0.0), up);
        assert!(c && (t - Vector3::new(10.0, 0.0, 0.0)).norm() < 1e-12);
        // Outside the cone (60° off): turned onto the 30° edge, magnitude kept.
        let (t, c) = limits.clip(Vector3::new(1.0, 3f64.sqrt(), 0.0) * 4.0, up);
        assert!(c && (t.norm() - 8.0).abs() < 1e-12);
        assert!((t.x / t.norm() - 30f64.to_radians().cos()).abs() < 1e-12 && t.z == 0.0);
        // Zero with min > 0: along the cone axis.
        let (t, c) = limits.clip(Vector3::zeros(), Vector3::z());
        assert!(c && (t - up * 2.0).norm() < 1e-12);
        // Straight down: onto the cone edge, then at its magnitude.
        let (t, _) = limits.clip(Vector3::new(-5.0, 0.0, 0.0), up);
        assert!((t.dot(&up) / t.norm() - 30f64.to_radians().cos()).abs() < 1e-12);
        assert!((t.norm() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn conditional_integration_freezes_the_integral_when_saturated() {
        let settings = PidSettings {
            rate: 10.0,
            gains: PidGains::uniform(1.0, 1.0, 0.0),
            anti_windup: true,
            integral_limit: None,
        };
        let mut pid = Pid::new(&settings).unwrap();
        let reference = ReferenceSample {
            position: Vector3::new(1.0, 0.0, 0.0),
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            thrust_acceleration: Vector3::zeros(),
            mass: 1.0,
            thrust: Vector3::zeros(),
        };
        let nav = NavState {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            mass: 2.0,
        };
        let wide = ThrustLimits::default();
        let c = pid.update(&reference, &nav, &wide, Vector3::x());
        // T = m (K_P e + K_I T e) = 2 (1 + 0.1).
        assert!(!c.saturated && (c.thrust.x - 2.2).abs() < 1e-12);
        assert!((pid.integral().x - 0.1).abs() < 1e-15);
        let tight = ThrustLimits { max: 1.0, ..wide };
        let c = pid.update(&reference, &nav, &tight, Vector3::x());
        assert!(c.saturated && (c.thrust.x - 1.0).abs() < 1e-12);
        assert!((pid.integral().x - 0.1).abs() < 1e-15, "frozen");
        let windup = PidSettings {
            anti_windup: false,
            integral_limit: Some(0.15),
            ..settings
        };
        let mut pid = Pid::new(&windup).unwrap();
        for _ in 0..5 {
            pid.update(&reference, &nav, &tight, Vector3::x());
        }
        assert!((pid.integral().x - 0.15).abs() < 1e-15, "clamped");
        pid.reset();
        assert_eq!(pid.integral(), Vector3::zeros());
    }

    #[test]
    fn bad_settings_are_errors() {
        assert!(PidGains::placed(0.0, &PoleDesign::DEFAULT).is_err());
        let over = PoleDesign {
            damping: 1.2,
            ..PoleDesign::DEFAULT
        };
        assert!(PidGains::placed(20.0, &over).is_err());
        let neg = PidSettings {
            gains: PidGains::uniform(-1.0, 0.0, 0.0),
            ..PidSettings::default()
        };
        assert!(matches!(
            Pid::new(&neg),
            Err(SimError::Setting { name: "kp", .. })
        ));
        let l = ThrustLimits {
            min: 5.0,
            max: 4.0,
            pointing: None,
        };
        assert!(l.validate().is_err());
    }
}
