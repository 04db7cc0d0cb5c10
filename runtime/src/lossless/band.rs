//! The arithmetic of the lossless thrust bounds that does not depend on the mission: the
//! model's parameters ([`Params`]), the mass band of the discrete problem ([`MassBand`], A&P 2007
//! Eq. 34) and how far the second-order lower bound is from the exponential
//! ([`taylor_excess`], [`outer_quadratic_weight`]).

/// Numeric parameters of the lossless model for given inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    pub g: [f64; 3],
    pub alpha: f64,
    pub rho1: f64,
    pub rho2: f64,
    pub m_wet: f64,
}

/// The mass band of the discrete problem: bounds on `z_k = ln m_k` that every trajectory of the
/// user's discrete problem meets (A&P 2007 Eq. 34, written for the discrete mass rows).
///
/// The mass rows are `z_{k+1} = z_k − α (w σ_k + w1 σ_{k+1})` (`w`, `w1` ≥ 0 from the scheme)
/// and the user's thrust bounds are `ρ1 e^{−z} ≤ σ ≤ ρ2 e^{−z}`. With
/// `φ(y) = y + α w1 ρ e^{−y}` and `ψ(y) = y − α w ρ e^{−y}` the rows give
/// `φ_{ρ2}(z_{k+1}) ≥ ψ_{ρ2}(z_k)` and `φ_{ρ1}(z_{k+1}) ≤ ψ_{ρ1}(z_k)`; ψ is increasing, and so is
/// φ while `α w1 ρ < e^y`, so by induction `ζ_k ≤ z_k ≤ ξ_k` for the sequences that meet the
/// recursion with equality (ζ at ρ2, ξ at ρ1, both from `ln m_wet`). Where the recursion for ζ
/// breaks down (φ not increasing, or no finite solution: the mass could be used up) the lower
/// bound is unknown (`None`) from that node on; where the one for ξ does, the upper bound falls
/// back to `ln m_wet` (`z` never increases: `σ ≥ 0`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MassBand {
    /// `ζ_k`, a lower bound on `z_k` (`None`: unknown).
    pub lo: Vec<Option<f64>>,
    /// `ξ_k`, an upper bound on `z_k`.
    pub hi: Vec<f64>,
}

/// `y` with `y + a1 e^{−y} = c` by Newton from `guess`, if `1 − a1 e^{−y} > 0` there.
fn implicit_step(a1: f64, c: f64, guess: f64) -> Option<f64> {
    let mut y = guess;
    for _ in 0..60 {
        let e = (-y).exp();
        let d = 1.0 - a1 * e;
        if !(d > 0.0 && y.is_finite()) {
            return None;
        }
        let f = y + a1 * e - c;
        let next = y - f / d;
        if (next - y).abs() <= 1e-15 * (1.0 + y.abs()) {
            y = next;
            break;
        }
        y = next;
    }
    let e = (-y).exp();
    (y.is_finite() && 1.0 - a1 * e > 0.0 && (y + a1 * e - c).abs() <= 1e-10 * (1.0 + c.abs()))
        .then_some(y)
}

/// One recursion of [`MassBand`] at thrust `rho` over `nodes` nodes: `each(k, z_k)` in order.
fn band_sequence(
    p: &Params,
    rho: f64,
    w: f64,
    w1: f64,
    nodes: usize,
    mut each: impl FnMut(Option<f64>),
) {
    let (a0, a1) = (p.alpha * w * rho, p.alpha * w1 * rho);
    let mut z = Some(p.m_wet.ln());
    for _ in 0..nodes {
        each(z);
        z = z.and_then(|zk| {
            let c = zk - a0 * (-zk).exp();
            let guess = zk - (a0 + a1) * (-zk).exp();
            if a1 == 0.0 {
                c.is_finite().then_some(c)
            } else {
                implicit_step(a1, c, guess)
            }
        });
    }
}

/// The [`MassBand`] for the mass-row weights `w`, `w1` of one interval (uniform grid).
pub fn mass_band(p: &Params, w: f64, w1: f64, nodes: usize) -> MassBand {
    let mut band = MassBand::default();
    band.fill(p, w, w1, nodes);
    band
}

impl MassBand {
    /// Rewrites the band in place for new parameters (no allocation at a node count it has
    /// held).
    pub fn fill(&mut self, p: &Params, w: f64, w1: f64, nodes: usize) {
        self.lo.clear();
        self.hi.clear();
        band_sequence(p, p.rho2, w, w1, nodes, |z| self.lo.push(z));
        let top = p.m_wet.ln();
        band_sequence(p, p.rho1, w, w1, nodes, |z| {
            self.hi.push(z.map_or(top, |z| z.min(top)))
        });
    }
}

/// Largest relative excess of the second-order Taylor lower bound `1 − δ + δ²/2` over `e^{−δ}`
/// on `0 ≤ δ ≤ width`: how much the restriction (A&P 2007 Eq. 36) raises the minimum thrust at
/// the top of a band of that width (≈ width³/6).
pub fn taylor_excess(width: f64) -> f64 {
    let d = width.max(0.0);
    (d.exp() * (1.0 - d + 0.5 * d * d) - 1.0).max(0.0)
}

/// The weight `c ≤ 1` of `δ²/2` for which `1 − δ + c δ²/2 ≤ e^{−δ}` on `0 ≤ δ ≤ width`: the
/// quadratic under the exponential that meets it at both ends (`(e^{−δ} − 1 + δ)/δ²` decreases
/// in δ ≥ 0, so it holds on the whole band). 1 for a band of zero width.
pub fn outer_quadratic_weight(width: f64) -> f64 {
    let d = width.max(0.0);
    if d < 1e-4 {
        // Series: 2(1/2 − d/6 + d²/24) with a margin below it.
        return (1.0 - d / 3.0 + d * d / 12.0 - d * d * d / 60.0).min(1.0) * (1.0 - 1e-12);
    }
    (2.0 * ((-d).exp() - 1.0 + d) / (d * d)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod band_tests {
    use super::*;

    fn msl() -> Params {
        Params {
            g: [0.0; 3],
            alpha: 5.086e-4,
            rho1: 4971.8,
            rho2: 13258.2,
            m_wet: 1905.0,
        }
    }

    #[test]
    fn the_band_contains_every_trajectory_at_the_thrust_bounds() {
        // Trapezoid, dt = 1 s: the exact σ = ρ e^{−z} recursion is the band's edge, and the
        // continuous bounds ln(m_wet − α ρ t) differ from it by the trapezoid's error only.
        let p = msl();
        let band = mass_band(&p, 0.5, 0.5, 80);
        for k in 0..80 {
            let t = k as f64;
            let lo = band.lo[k].expect("finite");
            let cont_lo = (p.m_wet - p.alpha * p.rho2 * t).ln();
            let cont_hi = (p.m_wet - p.alpha * p.rho1 * t).ln();
            assert!((lo - cont_lo).abs() < 1e-5, "{k}: {lo} vs {cont_lo}");
            assert!((band.hi[k] - cont_hi).abs() < 1e-5);
            assert!(lo <= band.hi[k]);
        }
        // Any σ between the bounds stays inside: simulate a random admissible trajectory.
        let mut z = p.m_wet.ln();
        let mut s = 0.5 * (p.rho1 + p.rho2) * (-z).exp();
        for k in 1..80 {
            // σ_{k+1} chosen as a fixed fraction of the range at the new z (solve implicitly).
            let frac = ((k * 37) % 11) as f64 / 10.0;
            let rho = p.rho1 + frac * (p.rho2 - p.rho1);
            let c = z - p.alpha * 0.5 * s;
            let z1 = implicit_step(p.alpha * 0.5 * rho, c, z).unwrap();
            s = rho * (-z1).exp();
            z = z1;
            assert!(
                band.lo[k].unwrap() <= z + 1e-12 && z <= band.hi[k] + 1e-12,
                "{k}"
            );
        }
    }

    #[test]
    fn taylor_excess_and_the_outer_weight_bracket_the_exponential() {
        for width in [1e-6, 1e-3, 0.1, 0.5, 1.5] {
            let c = outer_quadratic_weight(width);
            for i in 0..=100 {
                let d = width * i as f64 / 100.0;
                let e = (-d).exp();
                assert!(1.0 - d + 0.5 * d * d >= e * (1.0 - 1e-15), "inner at {d}");
                assert!(
                    1.0 - d + 0.5 * c * d * d <= e * (1.0 + 1e-15),
                    "outer at {d}"
                );
            }
        }
        // ≈ width³/6 for small widths.
        assert!((taylor_excess(0.1) / (0.1f64.powi(3) / 6.0) - 1.0).abs() < 0.1);
    }
}
