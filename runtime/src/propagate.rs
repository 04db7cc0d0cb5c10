//! RK4 propagation of `ẋ = f(t, x, u(t))` between nodes, with the control held piecewise
//! constant (ZOH) or interpolated piecewise linearly (FOH) from its node values — the two
//! control parametrizations of Szmuk & Açıkmeşe 2018 (§III.B) — to check a discrete solution
//! against the continuous dynamics.
//!
//! Step-size control, so that the check stays an accurate propagation of stiff models (Titan's
//! parafoil damps its body rates at up to −70 /s, where a fixed step past RK4's real-axis
//! stability limit h·|λ| ≈ 2.785 diverges): every step is taken once with `h` and twice with
//! `h/2`; the local error of the two half steps is estimated by Richardson extrapolation,
//! `‖y_{h/2} − y_h‖ / (2⁴ − 1)` (Hairer, Nørsett & Wanner 1993, §II.4), entry by entry against
//! [`PropagateOptions::tolerance`]` · (1 + |y|)`. An accepted step keeps `y_{h/2}` (RK4's own
//! result, not the extrapolation) and the next step is `h · min(4, 0.9 · err^(−1/5))`; a
//! rejected one retries with `h · max(0.2, 0.9 · err^(−1/5))`. No step is longer than the
//! interval over [`PropagateOptions::substeps`] (the floor on the step count).
//!
//! `f(t, x, u, dx)` writes `ẋ` into `dx`; the integrator allocates its work buffers once and
//! none per step. States and controls are node-major: `x[k * nx + i]`.

use std::fmt;

/// How the control varies between nodes k and k+1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// `u(t) = u_k` on `[t_k, t_{k+1})`.
    Zoh,
    /// `u(t) = u_k + (t − t_k)/(t_{k+1} − t_k) · (u_{k+1} − u_k)`.
    Foh,
}

/// Where each interval starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shooting {
    /// Every interval starts from the given node state: the residual is the per-interval
    /// dynamics defect (what the discretization promised to satisfy).
    Multiple,
    /// One trajectory from the first node state: what a vehicle flying the controls open loop
    /// would do.
    Single,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropagateOptions {
    pub hold: Hold,
    pub shooting: Shooting,
    /// RK4 steps per interval at least (≥ 1): no step is longer than the interval over this.
    pub substeps: usize,
    /// Local error per step, relative to `1 + |y|` entry by entry (see the module's notes).
    /// `f64::INFINITY`: exactly `substeps` equal steps per interval, no estimate.
    pub tolerance: f64,
}

/// The default [`PropagateOptions::tolerance`]: far below the checks' own tolerances (1e-5 on
/// the constraints, 1e-2 on the dynamics, 1 m on the open-loop landing), so that what the
/// checks measure is the solution's, not the propagation's.
pub const TOLERANCE: f64 = 1e-10;

/// The most steps one interval may take before the propagation gives up as too stiff.
pub const MAX_STEPS: usize = 1_000_000;

impl Default for PropagateOptions {
    fn default() -> Self {
        PropagateOptions {
            hold: Hold::Foh,
            shooting: Shooting::Multiple,
            substeps: 20,
            tolerance: TOLERANCE,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Propagation {
    /// Propagated state at every node (node 0 is the given initial state), node-major.
    pub states: Vec<f64>,
    /// Per node, the largest absolute difference between the propagated and the given state
    /// (0 at node 0).
    pub defects: Vec<f64>,
    /// The largest defect, and the node where it occurs.
    pub max_residual: f64,
    pub max_node: usize,
    /// Accepted steps over all intervals.
    pub steps: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PropagateError {
    /// Slice lengths inconsistent with the node count and dimensions.
    Dimensions(String),
    /// Node times not strictly increasing or not finite.
    Times(String),
    Substeps,
    /// The tolerance is not met on the interval ending at node `node` within [`MAX_STEPS`]
    /// steps, or only at a step that no longer moves the time `t`.
    Stiff {
        node: usize,
        t: f64,
    },
}

impl fmt::Display for PropagateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PropagateError::Dimensions(m) => write!(f, "propagation: {m}"),
            PropagateError::Times(m) => write!(f, "propagation: {m}"),
            PropagateError::Substeps => write!(
                f,
                "propagation needs at least one substep and a positive tolerance"
            ),
            PropagateError::Stiff { node, t } => write!(
                f,
                "propagation: the step-size control cannot meet its tolerance at t = {t} s \
                 (interval ending at node {node}): the dynamics are too stiff for it"
            ),
        }
    }
}

impl std::error::Error for PropagateError {}

/// Propagate over the nodes `t` from the node states `x` (`t.len()·nx` values) under the node
/// controls `u` (`t.len()·nu` values).
pub fn propagate<F>(
    t: &[f64],
    x: &[f64],
    nx: usize,
    u: &[f64],
    nu: usize,
    options: &PropagateOptions,
    mut f: F,
) -> Result<Propagation, PropagateError>
where
    F: FnMut(f64, &[f64], &[f64], &mut [f64]),
{
    let n = t.len();
    if x.len() != n * nx {
        return Err(PropagateError::Dimensions(format!(
            "{} state values for {n} nodes of dimension {nx}",
            x.len()
        )));
    }
    if u.len() != n * nu {
        return Err(PropagateError::Dimensions(format!(
            "{} control values for {n} nodes of dimension {nu}",
            u.len()
        )));
    }
    if options.substeps == 0 || options.tolerance.is_nan() || options.tolerance <= 0.0 {
        return Err(PropagateError::Substeps);
    }
    if let Some(k) = t.iter().position(|v| !v.is_finite()) {
        return Err(PropagateError::Times(format!("t[{k}] = {}", t[k])));
    }
    if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(PropagateError::Times(format!(
            "node times not increasing at node {}",
            k + 1
        )));
    }
    let mut states = vec![0.0; n * nx];
    let mut defects = vec![0.0; n];
    if n == 0 {
        return Ok(Propagation {
            states,
            defects,
            max_residual: 0.0,
            max_node: 0,
            steps: 0,
        });
    }
    states[..nx].copy_from_slice(&x[..nx]);

    let mut stepper = Doubling::new(nx, nu);
    let mut y = vec![0.0; nx];
    let mut steps = 0;
    // The step carried from one interval to the next (capped by each interval's longest).
    let mut h = f64::INFINITY;
    for k in 0..n - 1 {
        match options.shooting {
            Shooting::Multiple => y.copy_from_slice(&x[k * nx..(k + 1) * nx]),
            Shooting::Single => y.copy_from_slice(&states[k * nx..(k + 1) * nx]),
        }
        let (t0, t1) = (t[k], t[k + 1]);
        let u0 = &u[k * nu..(k + 1) * nu];
        let u1 = &u[(k + 1) * nu..(k + 2) * nu];
        let control = |tt: f64, out: &mut [f64]| hold(options.hold, t0, t1, u0, u1, tt, out);
        if options.tolerance.is_infinite() {
            let h = (t1 - t0) / options.substeps as f64;
            for s in 0..options.substeps {
                let ts = t0 + s as f64 * h;
                stepper.rk.step(&mut f, ts, h, &mut y, control);
            }
            steps += options.substeps;
        } else {
            let longest = (t1 - t0) / options.substeps as f64;
            steps += stepper
                .interval(
                    &mut f,
                    (t0, t1),
                    longest,
                    options.tolerance,
                    &mut h,
                    &mut y,
                    control,
                )
                .ok_or(PropagateError::Stiff { node: k + 1, t: t0 })?;
        }
        states[(k + 1) * nx..(k + 2) * nx].copy_from_slice(&y);
        defects[k + 1] = y
            .iter()
            .zip(&x[(k + 1) * nx..(k + 2) * nx])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
    }
    let (max_node, max_residual) =
        defects
            .iter()
            .copied()
            .enumerate()
            .fold((0, 0.0), |(bk, bv), (k, v)| {
                // NaN counts as the worst residual.
                if v > bv || (v.is_nan() && !f64::is_nan(bv)) {
                    (k, v)
                } else {
                    (bk, bv)
                }
            });
    Ok(Propagation {
        states,
        defects,
        max_residual,
        max_node,
        steps,
    })
}

/// RK4 with step doubling: the error estimate and the step-size control of the module's notes.
struct Doubling {
    rk: Rk4,
    /// `y` after one step of `h`, and after two of `h/2`.
    full: Vec<f64>,
    half: Vec<f64>,
}

impl Doubling {
    fn new(nx: usize, nu: usize) -> Doubling {
        Doubling {
            rk: Rk4::new(nx, nu),
            full: vec![0.0; nx],
            half: vec![0.0; nx],
        }
    }

    /// Integrates `y` over `(t0, t1)` with steps no longer than `longest`, starting from the
    /// step `h` (updated to the next step to try). Returns the steps taken, or `None` when a
    /// step fails the tolerance at [`MAX_STEPS`] or at a length that no longer moves `t`.
    /// A non-finite state is kept, not retried: the model has left its domain, and the
    /// caller's residual says so.
    #[allow(clippy::too_many_arguments)]
    fn interval<F, U>(
        &mut self,
        f: &mut F,
        (t0, t1): (f64, f64),
        longest: f64,
        tolerance: f64,
        h: &mut f64,
        y: &mut [f64],
        mut control: U,
    ) -> Option<usize>
    where
        F: FnMut(f64, &[f64], &[f64], &mut [f64]),
        U: FnMut(f64, &mut [f64]),
    {
        let mut t = t0;
        let mut steps = 0;
        while t < t1 {
            // The last step ends on t1 exactly, taking along a rest below 1e-6 of the step.
            let mut step = h.min(longest);
            let last = t + step * (1.0 + 1e-6) >= t1;
            if last {
                step = t1 - t;
            }
            if steps >= MAX_STEPS || (!last && step <= 1e-10 * longest) {
                return None;
            }
            self.full.copy_from_slice(y);
            self.rk.step(f, t, step, &mut self.full, &mut control);
            self.half.copy_from_slice(y);
            self.rk.step(f, t, 0.5 * step, &mut self.half, &mut control);
            self.rk
                .step(f, t + 0.5 * step, 0.5 * step, &mut self.half, &mut control);
            // err ≤ 1 accepts; NaN when the state left the model's domain.
            let err = self
                .half
                .iter()
                .zip(&self.full)
                .zip(y.iter())
                .map(|((a, b), c)| (a - b).abs() / 15.0 / (tolerance * (1.0 + c.abs())))
                .fold(0.0f64, |m, e| if e.is_nan() { f64::NAN } else { m.max(e) });
            if err <= 1.0 || err.is_nan() {
                y.copy_from_slice(&self.half);
                steps += 1;
                if err.is_nan() {
                    return Some(steps);
                }
                if !last {
                    *h = step * (0.9 * err.powf(-0.2)).min(4.0);
                }
                t = if last { t1 } else { t + step };
            } else {
                *h = step * (0.9 * err.powf(-0.2)).max(0.2);
            }
        }
        Some(steps)
    }
}

fn hold(mode: Hold, t0: f64, t1: f64, u0: &[f64], u1: &[f64], t: f64, out: &mut [f64]) {
    match mode {
        Hold::Zoh => out.copy_from_slice(u0),
        Hold::Foh => {
            let a = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
            for ((o, &p), &q) in out.iter_mut().zip(u0).zip(u1) {
                *o = p + a * (q - p);
            }
        }
    }
}

/// Classical fourth-order Runge–Kutta with preallocated stages (also the closed-loop
/// simulator's truth integrator, `crate::sim`).
pub(crate) struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
    u: Vec<f64>,
}

impl Rk4 {
    pub(crate) fn new(nx: usize, nu: usize) -> Rk4 {
        Rk4 {
            k1: vec![0.0; nx],
            k2: vec![0.0; nx],
            k3: vec![0.0; nx],
            k4: vec![0.0; nx],
            tmp: vec![0.0; nx],
            u: vec![0.0; nu],
        }
    }

    /// One step of length `h` from `(t, y)`, in place; `control(t, u)` gives the control at the
    /// stage times `t`, `t + h/2`, `t + h`.
    pub(crate) fn step<F, U>(&mut self, f: &mut F, t: f64, h: f64, y: &mut [f64], mut control: U)
    where
        F: FnMut(f64, &[f64], &[f64], &mut [f64]),
        U: FnMut(f64, &mut [f64]),
    {
        control(t, &mut self.u);
        f(t, y, &self.u, &mut self.k1);
        axpy(&mut self.tmp, y, 0.5 * h, &self.k1);
        control(t + 0.5 * h, &mut self.u);
        f(t + 0.5 * h, &self.tmp, &self.u, &mut self.k2);
        axpy(&mut self.tmp, y, 0.5 * h, &self.k2);
        f(t + 0.5 * h, &self.tmp, &self.u, &mut self.k3);
        axpy(&mut self.tmp, y, h, &self.k3);
        control(t + h, &mut self.u);
        f(t + h, &self.tmp, &self.u, &mut self.k4);
        for (i, yi) in y.iter_mut().enumerate() {
            *yi += h / 6.0 * (self.k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
    }
}

/// `out = y + a·k`.
fn axpy(out: &mut [f64], y: &[f64], a: f64, k: &[f64]) {
    for ((o, &yi), &ki) in out.iter_mut().zip(y).zip(k) {
        *o = yi + a * ki;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Double integrator p̈ = u: ẋ = (v, u).
    fn double_integrator(_t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = u[0];
    }

    /// Closed form over one interval of length h with u(τ) = u0 + (u1 − u0) τ/h.
    fn exact(p: f64, v: f64, u0: f64, u1: f64, h: f64) -> (f64, f64) {
        let du = (u1 - u0) / h;
        (
            p + v * h + u0 * h * h / 2.0 + du * h * h * h / 6.0,
            v + u0 * h + du * h * h / 2.0,
        )
    }

    #[test]
    fn double_integrator_foh_matches_closed_form() {
        let t = [0.0, 1.0, 2.5, 4.0, 6.0];
        let u = [1.0, -2.0, 0.5, 3.0, -1.0];
        // Build the exact node states by chaining the closed form.
        let mut x = vec![10.0, -3.0];
        for k in 0..t.len() - 1 {
            let (p, v) = exact(x[2 * k], x[2 * k + 1], u[k], u[k + 1], t[k + 1] - t[k]);
            x.push(p);
            x.push(v);
        }
        let opts = PropagateOptions {
            hold: Hold::Foh,
            shooting: Shooting::Single,
            substeps: 3,
            tolerance: TOLERANCE,
        };
        let r = propagate(&t, &x, 2, &u, 1, &opts, double_integrator).unwrap();
        // The solution is a cubic in t: RK4 integrates it exactly up to rounding.
        assert!(r.max_residual < 1e-11, "{}", r.max_residual);
        for (a, b) in r.states.iter().zip(&x) {
            assert!((a - b).abs() < 1e-11);
        }
    }

    #[test]
    fn zoh_defect_is_detected() {
        // Node states built for FOH, checked under ZOH: the defect of interval k is the
        // closed-form difference, (u1 − u0)h²/6 in position and (u1 − u0)h/2 in velocity.
        let t = [0.0, 2.0];
        let u = [0.0, 3.0];
        let (p, v) = exact(0.0, 0.0, 0.0, 3.0, 2.0);
        let x = [0.0, 0.0, p, v];
        let opts = PropagateOptions {
            hold: Hold::Zoh,
            shooting: Shooting::Multiple,
            substeps: 4,
            tolerance: TOLERANCE,
        };
        let r = propagate(&t, &x, 2, &u, 1, &opts, double_integrator).unwrap();
        assert!((r.states[2] - 0.0).abs() < 1e-12 && (r.states[3] - 0.0).abs() < 1e-12);
        assert!((r.max_residual - 3.0).abs() < 1e-12, "{}", r.max_residual); // Δv = 3·2/2
        assert_eq!(r.max_node, 1);
    }

    #[test]
    fn oscillator_converges_at_fourth_order() {
        // ẍ = −x from (1, 0): x(t) = cos t. Error ratio for halving h ≈ 16.
        let f = |_t: f64, x: &[f64], _u: &[f64], dx: &mut [f64]| {
            dx[0] = x[1];
            dx[1] = -x[0];
        };
        let t: Vec<f64> = (0..=10).map(|k| k as f64).collect();
        let x: Vec<f64> = t.iter().flat_map(|&s| [s.cos(), -s.sin()]).collect();
        let err = |substeps| {
            // Fixed steps: the order of RK4 itself.
            let opts = PropagateOptions {
                hold: Hold::Zoh,
                shooting: Shooting::Single,
                substeps,
                tolerance: f64::INFINITY,
            };
            propagate(&t, &x, 2, &[], 0, &opts, f).unwrap().max_residual
        };
        let (e1, e2) = (err(2), err(4));
        assert!(e1 > 1e-6, "{e1}");
        let ratio = e1 / e2;
        assert!((ratio - 16.0).abs() < 2.0, "ratio {ratio}");
    }

    /// ẋ = λ (x − sin t) + cos t: x(t) = sin t + (x₀ − sin t₀) e^{λ (t − t₀)}.
    fn stiff(lambda: f64) -> impl Fn(f64, &[f64], &[f64], &mut [f64]) + Copy {
        move |t, x, _u, dx| dx[0] = lambda * (x[0] - t.sin()) + t.cos()
    }

    #[test]
    fn stiff_system_is_followed_where_fixed_steps_diverge() {
        // λ = −70 /s (the parafoil's fastest body-rate mode) over 45 s in 1.5 s intervals:
        // 20 fixed RK4 steps give h·|λ| = 5.25, past the real-axis stability limit 2.785.
        let lambda = -70.0;
        let t: Vec<f64> = (0..=30).map(|k| 1.5 * k as f64).collect();
        let closed = |s: f64| s.sin() + 0.5 * (lambda * s).exp();
        let x: Vec<f64> = t.iter().map(|&s| closed(s)).collect();
        let run = |tolerance| {
            let opts = PropagateOptions {
                hold: Hold::Zoh,
                shooting: Shooting::Single,
                substeps: 20,
                tolerance,
            };
            propagate(&t, &x, 1, &[], 0, &opts, stiff(lambda)).unwrap()
        };
        let fixed = run(f64::INFINITY);
        assert!(
            fixed.max_residual.is_nan() || fixed.max_residual > 1e3,
            "fixed steps: {}",
            fixed.max_residual
        );
        let adaptive = run(TOLERANCE);
        assert!(
            adaptive.max_residual < 1e-8,
            "adaptive: {}",
            adaptive.max_residual
        );
        // Below the stability limit (2.785 / 70 s ≈ 0.04 s), where the accuracy asks (the
        // local error of the slow solution grows as (h·λ)⁵: 3.8 ms at 1e-10), not at a tiny
        // step.
        let mean = 45.0 / adaptive.steps as f64;
        assert!(mean > 2e-3 && mean < 0.04, "mean step {mean} s");
        assert_eq!(adaptive.defects.len(), t.len());
        // Multiple shooting from the exact node states: the same.
        let opts = PropagateOptions {
            hold: Hold::Zoh,
            shooting: Shooting::Multiple,
            substeps: 20,
            tolerance: TOLERANCE,
        };
        let r = propagate(&t, &x, 1, &[], 0, &opts, stiff(lambda)).unwrap();
        assert!(r.max_residual < 1e-8, "{}", r.max_residual);
    }

    #[test]
    fn steps_never_exceed_the_floor() {
        // A smooth cubic: the estimate accepts the longest step; the floor still holds.
        let t = [0.0, 1.0, 3.0];
        let u = [1.0, -2.0, 0.5];
        let x = [0.0; 6];
        let opts = PropagateOptions {
            hold: Hold::Foh,
            shooting: Shooting::Multiple,
            substeps: 7,
            tolerance: TOLERANCE,
        };
        let r = propagate(&t, &x, 2, &u, 1, &opts, double_integrator).unwrap();
        assert_eq!(r.steps, 14);
        let (p, v) = exact(0.0, 0.0, -2.0, 0.5, 2.0);
        assert!((r.states[4] - p).abs() < 1e-12 && (r.states[5] - v).abs() < 1e-12);
    }

    #[test]
    fn too_stiff_is_an_error() {
        // λ = −1e9 /s: the stability limit needs 3.6e8 steps on the 1 s interval.
        let opts = PropagateOptions {
            shooting: Shooting::Single,
            ..PropagateOptions::default()
        };
        let r = propagate(&[0.0, 1.0], &[1.0, 0.0], 1, &[], 0, &opts, stiff(-1e9));
        assert_eq!(r, Err(PropagateError::Stiff { node: 1, t: 0.0 }));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let o = PropagateOptions::default();
        assert!(matches!(
            propagate(
                &[0.0, 1.0],
                &[0.0; 3],
                2,
                &[0.0; 2],
                1,
                &o,
                double_integrator
            ),
            Err(PropagateError::Dimensions(_))
        ));
        assert!(matches!(
            propagate(
                &[0.0, 0.0],
                &[0.0; 4],
                2,
                &[0.0; 2],
                1,
                &o,
                double_integrator
            ),
            Err(PropagateError::Times(_))
        ));
        for bad in [0.0, -1.0, f64::NAN] {
            let ob = PropagateOptions {
                tolerance: bad,
                ..o
            };
            assert_eq!(
                propagate(
                    &[0.0, 1.0],
                    &[0.0; 4],
                    2,
                    &[0.0; 2],
                    1,
                    &ob,
                    double_integrator
                ),
                Err(PropagateError::Substeps)
            );
        }
        let o0 = PropagateOptions { substeps: 0, ..o };
        assert_eq!(
            propagate(
                &[0.0, 1.0],
                &[0.0; 4],
                2,
                &[0.0; 2],
                1,
                &o0,
                double_integrator
            ),
            Err(PropagateError::Substeps)
        );
        let r = propagate(&[], &[], 2, &[], 1, &o, double_integrator).unwrap();
        assert!(r.states.is_empty() && r.max_residual == 0.0);
    }
}
