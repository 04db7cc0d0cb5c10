//! The time grid and the discretization of the lossless point-mass dynamics.
//!
//! In the lossless variables the dynamics are linear: `ṙ = v`, `v̇ = u + g`, `ż = −α σ`
//! (Açıkmeşe & Ploen 2007, Eq. 20). One interval `[t_k, t_k + Δt]` is written as
//!
//! ```text
//!   r⁺ = r + pv·v + pv1·v⁺ + pu·u + pu1·u⁺ + pg·g
//!   v⁺ = v + qu·u + qu1·u⁺ + qg·g
//!   z⁺ = z − α (ws·σ + ws1·σ⁺)
//! ```
//!
//! with the coefficients of [`Step`].
//!
//! Trapezoid (A&P 2007, Eq. 45): `v⁺ = v + Δt/2 (u + u⁺) + g Δt`,
//! `r⁺ = r + Δt/2 (v + v⁺) + c Δt² (u⁺ − u)`, `z⁺ = z − α Δt/2 (σ + σ⁺)`.
//!
//! The constant `c` ("the Δt²/12 term"), derived for `u` linear on the interval,
//! `u(s) = u + (u⁺ − u) s/Δt`:
//!
//! ```text
//!   v(s)  = v + g s + u s + (u⁺ − u) s²/(2Δt)            ⇒ v⁺ = v + gΔt + Δt/2 (u + u⁺)   (exact)
//!   r(Δt) = r + vΔt + gΔt²/2 + uΔt²/2 + (u⁺ − u)Δt²/6     (exact)
//!   trapezoid: r + Δt/2 (v + v⁺) = r + vΔt + gΔt²/2 + Δt²/4 (u + u⁺)
//!   exact − trapezoid = uΔt²(1/2 − 1/6 − 1/4) + u⁺Δt²(1/6 − 1/4) = −Δt²/12 (u⁺ − u)
//! ```
//!
//! so `c = −1/12` makes the scheme exact for piecewise-linear `u` (it then coincides with FOH).
//! Some re-implementations use `+Δt²/12`; [`Scheme::TrapezoidSign`] keeps that variant for
//! comparison (the tests show both reach the published numbers, the term being O(Δt²·Δu)).
//!
//! FOH: exact for piecewise-linear `u`: `r⁺ = r + vΔt + gΔt²/2 + Δt²/3 u + Δt²/6 u⁺`,
//! `v⁺ = v + gΔt + Δt/2 (u + u⁺)`; ZOH: exact for piecewise-constant `u = u_k` on the interval:
//! `r⁺ = r + vΔt + (u + g)Δt²/2`, `v⁺ = v + (u + g)Δt`, `z⁺ = z − αΔt σ`.

/// A time window in normalized time or seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub start: TimePoint,
    pub end: TimePoint,
}

impl Window {
    pub const WHOLE: Window = Window {
        start: TimePoint::Fraction(0.0),
        end: TimePoint::Fraction(1.0),
    };
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimePoint {
    /// A fraction of the horizon (`40 %` is 0.4).
    Fraction(f64),
    /// Seconds since start.
    Seconds(f64),
}

/// The time grid of a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Grid {
    /// `step = 1 s`: the number of intervals follows tf (N = round(tf / step)).
    Step(f64),
    /// `nodes = 60`: fixed number of nodes; the step follows tf.
    Nodes(usize),
}

/// Number of nodes for a time of flight: `step` gives N = round(tf / step) intervals (at least
/// one), `nodes` is fixed (at least two).
pub fn node_count(grid: Grid, tf: f64) -> usize {
    match grid {
        Grid::Step(step) if step > 0.0 && tf.is_finite() => {
            // Saturating: the checker caps the grid (E0311), this only never wraps.
            ((tf / step).round().max(1.0) as usize).saturating_add(1)
        }
        Grid::Step(_) => 2,
        Grid::Nodes(n) => n.max(2),
    }
}

/// A discretization scheme with the sign convention of the trapezoid's position term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scheme {
    /// Trapezoid with `c = −1/12` (exact for piecewise-linear `u`).
    Trapezoid,
    /// Trapezoid with an explicit `c` (e.g. `+1/12` as in some re-implementations).
    TrapezoidSign(f64),
    Foh,
    Zoh,
}

/// Coefficients of one interval (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub pv: f64,
    pub pv1: f64,
    pub pu: f64,
    pub pu1: f64,
    pub pg: f64,
    pub qu: f64,
    pub qu1: f64,
    pub qg: f64,
    pub ws: f64,
    pub ws1: f64,
}

impl Step {
    pub fn new(scheme: Scheme, dt: f64) -> Step {
        let dt2 = dt * dt;
        match scheme {
            Scheme::Trapezoid | Scheme::TrapezoidSign(_) => {
                let c = match scheme {
                    Scheme::TrapezoidSign(c) => c,
                    _ => -1.0 / 12.0,
                };
                Step {
                    pv: dt / 2.0,
                    pv1: dt / 2.0,
                    pu: -c * dt2,
                    pu1: c * dt2,
                    pg: 0.0,
                    qu: dt / 2.0,
                    qu1: dt / 2.0,
                    qg: dt,
                    ws: dt / 2.0,
                    ws1: dt / 2.0,
                }
            }
            Scheme::Foh => Step {
                pv: dt,
                pv1: 0.0,
                pu: dt2 / 3.0,
                pu1: dt2 / 6.0,
                pg: dt2 / 2.0,
                qu: dt / 2.0,
                qu1: dt / 2.0,
                qg: dt,
                ws: dt / 2.0,
                ws1: dt / 2.0,
            },
            Scheme::Zoh => Step {
                pv: dt,
                pv1: 0.0,
                pu: dt2 / 2.0,
                pu1: 0.0,
                pg: dt2 / 2.0,
                qu: dt,
                qu1: 0.0,
                qg: dt,
                ws: dt,
                ws1: 0.0,
            },
        }
    }
}

/// Time of node `k` of `nodes` over `tf` (uniform grid).
pub fn node_time(k: usize, nodes: usize, tf: f64) -> f64 {
    if nodes < 2 {
        0.0
    } else {
        tf * k as f64 / (nodes - 1) as f64
    }
}

pub fn seconds(p: TimePoint, tf: f64) -> f64 {
    match p {
        TimePoint::Fraction(f) => f * tf,
        TimePoint::Seconds(s) => s,
    }
}

/// Whether node `k` lies in the window (ends included, to a relative 1e-9 of tf).
pub fn in_window(w: Window, k: usize, nodes: usize, tf: f64) -> bool {
    let t = node_time(k, nodes, tf);
    let eps = 1e-9 * tf.abs().max(1.0);
    t >= seconds(w.start, tf) - eps && t <= seconds(w.end, tf) + eps
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates ṙ = v, v̇ = u(s) + g exactly for a linear u on one interval (fine Euler steps
    /// converge to it) and compares with the scheme's one-step map.
    fn check_exact(scheme: Scheme, u_of: impl Fn(f64) -> f64, u0: f64, u1: f64) {
        let (dt, g, r0, v0) = (2.0, -3.7, 10.0, -4.0);
        let n = 200_000;
        let h = dt / n as f64;
        let (mut r, mut v) = (r0, v0);
        for i in 0..n {
            let s = (i as f64 + 0.5) * h;
            let a = u_of(s) + g;
            r += v * h + 0.5 * a * h * h;
            v += a * h;
        }
        let st = Step::new(scheme, dt);
        let v1 = v0 + st.qu * u0 + st.qu1 * u1 + st.qg * g;
        let r1 = r0 + st.pv * v0 + st.pv1 * v1 + st.pu * u0 + st.pu1 * u1 + st.pg * g;
        assert!((v1 - v).abs() < 1e-6, "{scheme:?} v {v1} vs {v}");
        assert!((r1 - r).abs() < 1e-6, "{scheme:?} r {r1} vs {r}");
    }

    #[test]
    fn trapezoid_with_minus_twelfth_and_foh_are_exact_for_linear_thrust() {
        let (u0, u1) = (1.5, -0.7);
        let lin = |s: f64| u0 + (u1 - u0) * s / 2.0;
        check_exact(Scheme::Trapezoid, lin, u0, u1);
        check_exact(Scheme::Foh, lin, u0, u1);
    }

    #[test]
    fn plus_twelfth_is_not_exact() {
        let (u0, u1) = (1.5, -0.7);
        let st = Step::new(Scheme::TrapezoidSign(1.0 / 12.0), 2.0);
        let exact = Step::new(Scheme::Trapezoid, 2.0);
        let d = (st.pu - exact.pu) * u0 + (st.pu1 - exact.pu1) * u1;
        // The two differ by Δt²/6 (u⁺ − u).
        assert!((d - 4.0 / 6.0 * (u1 - u0)).abs() < 1e-12);
    }

    #[test]
    fn zoh_is_exact_for_constant_thrust() {
        check_exact(Scheme::Zoh, |_| 0.8, 0.8, 123.0);
    }
}
