//! The statistics of a campaign summary, on plain numbers.
//!
//! Determinism: every sum runs in the order the values are given (the summary gives them in
//! run-index order), percentiles sort a copy with `f64::total_cmp`, and the transcendental
//! functions come from `libm` (pure Rust), so the same values give the same bits on every
//! platform.
//!
//! Percentiles are Hyndman & Fan (1996) definition 7, numpy's and R's default: for sorted
//! values x₀ ≤ … ≤ x_{n−1} and p ∈ [0, 1], h = (n − 1)·p and
//! `P(p) = x_⌊h⌋ + (h − ⌊h⌋)·(x_⌊h⌋+1 − x_⌊h⌋)`. The median is P(0.5).

use serde::{Deserialize, Serialize};

/// Percentile `p` ∈ [0, 1] of values sorted ascending (definition 7); `None` when empty.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 || !(0.0..=1.0).contains(&p) {
        return None;
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Sum in the given order, then divide.
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Sample standard deviation (divisor n − 1), two-pass; `None` below two values.
pub fn sample_sd(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let m = mean(values)?;
    let ss: f64 = values.iter().map(|x| (x - m) * (x - m)).sum();
    Some((ss / (values.len() - 1) as f64).sqrt())
}

/// The usual description of one quantity over the runs that have it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Values described.
    pub count: u64,
    /// Runs without a (finite) value: counted, not described.
    pub missing: u64,
    pub mean: f64,
    /// Sample standard deviation; `null` for a single value.
    pub sd: Option<f64>,
    pub min: f64,
    pub p50: f64,
    pub p90: f64,
    pub p95: f64,
    pub p99: f64,
    pub max: f64,
}

impl Stats {
    /// Statistics of the finite `values` (in the given order); non-finite ones and
    /// `extra_missing` are counted as missing. `None` when no value is finite.
    pub fn of(values: &[f64], extra_missing: u64) -> Option<Stats> {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let missing = extra_missing + (values.len() - finite.len()) as u64;
        let mut sorted = finite.clone();
        sorted.sort_by(f64::total_cmp);
        let q = |p| percentile(&sorted, p);
        Some(Stats {
            count: finite.len() as u64,
            missing,
            mean: mean(&finite)?,
            sd: sample_sd(&finite),
            min: *sorted.first()?,
            p50: q(0.5)?,
            p90: q(0.9)?,
            p95: q(0.95)?,
            p99: q(0.99)?,
            max: *sorted.last()?,
        })
    }
}

/// Mean and sample covariance (divisor n − 1) of 2-D points; `None` below two points.
pub fn covariance2(points: &[[f64; 2]]) -> Option<([f64; 2], [[f64; 2]; 2])> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let mut m = [0.0; 2];
    for p in points {
        m[0] += p[0];
        m[1] += p[1];
    }
    m[0] /= n as f64;
    m[1] /= n as f64;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - m[0], p[1] - m[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let d = (n - 1) as f64;
    Some((m, [[sxx / d, sxy / d], [sxy / d, syy / d]]))
}

/// Radius, in standard deviations, of the circle (or, scaled by each axis, the ellipse) that
/// holds probability `p` of a 2-D normal: the χ² quantile with 2 degrees of freedom,
/// √(−2 ln(1 − p)). 99 %: 3.0349; 50 %: 1.1774.
pub fn normal2_radius(p: f64) -> f64 {
    (-2.0 * libm::log1p(-p)).sqrt()
}

/// Probability that a 2-D normal lies within `k` standard deviations (Mahalanobis):
/// 1 − exp(−k²/2). 3σ: 0.98889.
pub fn normal2_probability(k: f64) -> f64 {
    -libm::expm1(-0.5 * k * k)
}

/// A confidence ellipse of touchdown points: `k`·√λ along each eigenvector of the covariance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ellipse {
    pub center: [f64; 2],
    /// Probability a 2-D normal with this covariance falls inside.
    pub probability: f64,
    /// Scale in standard deviations (Mahalanobis radius).
    pub k: f64,
    pub semi_major: f64,
    pub semi_minor: f64,
    /// Angle of the major axis from the first axis towards the second, rad, in (−π/2, π/2].
    pub orientation_rad: f64,
    pub orientation_deg: f64,
}

impl Ellipse {
    /// The ellipse {x : (x − c)ᵀ Σ⁻¹ (x − c) ≤ k²} of a symmetric positive semidefinite Σ.
    /// Eigenvalues λ = (a + c)/2 ± √(((a − c)/2)² + b²), major axis at ½·atan2(2b, a − c).
    pub fn of_covariance(center: [f64; 2], cov: [[f64; 2]; 2], k: f64) -> Ellipse {
        let (a, b, c) = (cov[0][0], 0.5 * (cov[0][1] + cov[1][0]), cov[1][1]);
        let mid = 0.5 * (a + c);
        let rad = libm::hypot(0.5 * (a - c), b);
        let (l1, l2) = ((mid + rad).max(0.0), (mid - rad).max(0.0));
        let mut theta = 0.5 * libm::atan2(2.0 * b, a - c);
        if theta <= -std::f64::consts::FRAC_PI_2 {
            theta += std::f64::consts::PI;
        }
        Ellipse {
            center,
            probability: normal2_probability(k),
            k,
            semi_major: k * l1.sqrt(),
            semi_minor: k * l2.sqrt(),
            orientation_rad: theta,
            orientation_deg: theta.to_degrees(),
        }
    }

    /// The ellipse holding probability `p` of the 2-D normal (k = [`normal2_radius`]`(p)`).
    pub fn at_probability(center: [f64; 2], cov: [[f64; 2]; 2], p: f64) -> Ellipse {
        let mut e = Ellipse::of_covariance(center, cov, normal2_radius(p));
        e.probability = p;
        e
    }

    /// Whether `x` lies inside (or on) the ellipse; false for a degenerate ellipse.
    pub fn contains(&self, x: [f64; 2]) -> bool {
        if self.semi_minor <= 0.0 {
            return false;
        }
        let (s, c) = libm::sincos(self.orientation_rad);
        let (dx, dy) = (x[0] - self.center[0], x[1] - self.center[1]);
        let u = (c * dx + s * dy) / self.semi_major;
        let v = (-s * dx + c * dy) / self.semi_minor;
        u * u + v * v <= 1.0
    }
}

/// P(X ≥ s) for X ~ Binomial(n, p) as a function of p, summing whichever tail has fewer terms
/// in log space; the log binomial coefficients (log-gamma) are computed once.
struct UpperTail {
    n: u64,
    s: u64,
    /// k and ln C(n, k) of the summed tail.
    terms: Vec<(f64, f64)>,
    /// The summed tail is the upper one (else P = 1 − lower tail).
    upper: bool,
}

impl UpperTail {
    fn new(n: u64, s: u64) -> UpperTail {
        let g = |x: u64| libm::lgamma(x as f64 + 1.0);
        let upper = n - s < s;
        let ks = if upper { s..n + 1 } else { 0..s };
        let terms = ks.map(|k| (k as f64, g(n) - g(k) - g(n - k))).collect();
        UpperTail { n, s, terms, upper }
    }

    fn at(&self, p: f64) -> f64 {
        if self.s == 0 || p >= 1.0 {
            return 1.0;
        }
        if p <= 0.0 {
            return 0.0;
        }
        let (lp, lq) = (libm::log(p), libm::log1p(-p));
        let n = self.n as f64;
        let t: Vec<f64> = self
            .terms
            .iter()
            .map(|&(k, c)| c + k * lp + (n - k) * lq)
            .collect();
        let m = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sum = if m == f64::NEG_INFINITY {
            0.0
        } else {
            libm::exp(m) * t.iter().map(|x| libm::exp(x - m)).sum::<f64>()
        };
        if self.upper {
            sum.min(1.0)
        } else {
            (1.0 - sum).max(0.0)
        }
    }
}

/// One-sided lower confidence bound on a success probability after `successes` of `n`
/// (Clopper & Pearson 1934): the p at which P(X ≥ successes) = 1 − `confidence`. With no
/// failures it is (1 − C)^(1/n). `None` for n = 0 or C outside (0, 1).
pub fn success_lower_bound(successes: u64, n: u64, confidence: f64) -> Option<f64> {
    if n == 0 || successes > n || !(confidence > 0.0 && confidence < 1.0) {
        return None;
    }
    let alpha = 1.0 - confidence;
    if successes == 0 {
        return Some(0.0);
    }
    if successes == n {
        return Some(libm::pow(alpha, 1.0 / n as f64));
    }
    // P(X ≥ s) grows with p: bisect to the last bit.
    let tail = UpperTail::new(n, successes);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if tail.at(mid) < alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// Runs needed for zero failures to support "P(success) ≥ p at confidence C":
/// n ≥ ln(1 − C)/ln p (refs/closed-loop.md; 230 for p = 0.99 at C = 0.9).
pub fn zero_failure_runs(p: f64, confidence: f64) -> Option<u64> {
    if !(p > 0.0 && p < 1.0 && confidence > 0.0 && confidence < 1.0) {
        return None;
    }
    let n = libm::log1p(-confidence) / libm::log(p);
    // Guard the ceiling against a quotient a hair above a whole number.
    let r = n.round();
    Some(if (n - r).abs() < 1e-9 { r } else { n.ceil() } as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_small_known_sets() {
        // numpy.percentile(x, q) (method "linear") on these sets.
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&x, 0.5), Some(2.5));
        assert_eq!(percentile(&x, 0.9), Some(3.7));
        assert_eq!(percentile(&x, 0.0), Some(1.0));
        assert_eq!(percentile(&x, 1.0), Some(4.0));
        let y = [15.0, 20.0, 35.0, 40.0, 50.0];
        assert_eq!(percentile(&y, 0.4), Some(29.0));
        assert_eq!(percentile(&y, 0.5), Some(35.0));
        assert!((percentile(&y, 0.99).unwrap() - 49.6).abs() < 1e-12);
        assert_eq!(percentile(&[7.0], 0.99), Some(7.0));
        assert_eq!(percentile(&[], 0.5), None);
        // 0..=100: P(p) = 100 p exactly at the grid.
        let z: Vec<f64> = (0..=100).map(f64::from).collect();
        for p in [0.01, 0.5, 0.9, 0.95, 0.99] {
            assert!((percentile(&z, p).unwrap() - 100.0 * p).abs() < 1e-9);
        }
    }

    #[test]
    fn stats_count_missing_and_use_the_sample_sd() {
        let s = Stats::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0, f64::NAN], 2).unwrap();
        assert_eq!((s.count, s.missing), (8, 3));
        assert_eq!(s.mean, 5.0);
        // Σ(x − 5)² = 32, /7.
        assert!((s.sd.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!((s.min, s.max, s.p50), (2.0, 9.0, 4.5));
        assert!(Stats::of(&[f64::NAN], 0).is_none());
        assert_eq!(Stats::of(&[3.0], 0).unwrap().sd, None);
    }

    #[test]
    fn normal2_constants() {
        // refs/closed-loop.md: CEP = 1.1774 σ, R99 = 3.0349 σ for a circular normal.
        assert!((normal2_radius(0.5) - 1.177_41).abs() < 1e-5);
        assert!((normal2_radius(0.99) - 3.034_85).abs() < 1e-5);
        assert!((normal2_probability(3.0) - 0.988_891).abs() < 1e-6);
        assert!((normal2_probability(normal2_radius(0.99)) - 0.99).abs() < 1e-12);
    }

    #[test]
    fn ellipse_of_a_known_covariance() {
        // Σ = R(30°) diag(9, 1) R(30°)ᵀ: semi-axes 3k and k, major axis at 30°.
        let t = 30f64.to_radians();
        let (c, s) = (t.cos(), t.sin());
        let cov = [
            [9.0 * c * c + s * s, 8.0 * c * s],
            [8.0 * c * s, 9.0 * s * s + c * c],
        ];
        let e = Ellipse::of_covariance([1.0, 2.0], cov, 2.0);
        assert!((e.semi_major - 6.0).abs() < 1e-12 && (e.semi_minor - 2.0).abs() < 1e-12);
        assert!((e.orientation_deg - 30.0).abs() < 1e-10);
        assert!(e.contains([1.0 + 5.9 * c, 2.0 + 5.9 * s]));
        assert!(!e.contains([1.0 - 2.1 * s, 2.0 + 2.1 * c]));
        assert!(e.contains([1.0 - 1.9 * s, 2.0 + 1.9 * c]));
        // −60° (and the equivalent 120°) maps into (−90°, 90°].
        let t = (-60f64).to_radians();
        let (c, s) = (t.cos(), t.sin());
        let cov = [
            [4.0 * c * c + s * s, 3.0 * c * s],
            [3.0 * c * s, 4.0 * s * s + c * c],
        ];
        let e = Ellipse::at_probability([0.0, 0.0], cov, 0.99);
        assert!((e.orientation_deg + 60.0).abs() < 1e-10);
        assert!((e.semi_major - 2.0 * 3.034_854_258_770_293).abs() < 1e-9);
        assert_eq!(e.probability, 0.99);
        // Axis-aligned with the second axis larger: 90°.
        let e = Ellipse::of_covariance([0.0, 0.0], [[1.0, 0.0], [0.0, 4.0]], 1.0);
        assert!((e.orientation_deg - 90.0).abs() < 1e-12 && (e.semi_major - 2.0).abs() < 1e-15);
    }

    #[test]
    fn covariance_of_known_points() {
        let (m, c) = covariance2(&[[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [2.0, 2.0]]).unwrap();
        assert_eq!(m, [1.0, 1.0]);
        // Each axis: Σ(±1)² = 4 over n − 1 = 3; uncorrelated.
        assert_eq!(c, [[4.0 / 3.0, 0.0], [0.0, 4.0 / 3.0]]);
        let (_, c) = covariance2(&[[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]]).unwrap();
        assert_eq!(c, [[1.0, 2.0], [2.0, 4.0]]);
        assert!(covariance2(&[[1.0, 1.0]]).is_none());
    }

    #[test]
    fn zero_failure_statement_numbers() {
        // refs/closed-loop.md: 230 runs for 99 % at 90 %, 852 for 3σ (0.9973) at 90 %.
        assert_eq!(zero_failure_runs(0.99, 0.9), Some(230));
        assert_eq!(zero_failure_runs(0.9973, 0.9), Some(852));
        // ln(0.05)/ln(0.95) = 58.4.
        assert_eq!(zero_failure_runs(0.95, 0.95), Some(59));
        // (1 − C)^(1/n) after 230 successes: just above 0.99.
        let p = success_lower_bound(230, 230, 0.9).unwrap();
        assert!(p > 0.99 && p < 0.9901, "{p}");
        assert!(success_lower_bound(229, 229, 0.9).unwrap() < 0.99);
    }

    #[test]
    fn clopper_pearson_against_closed_forms() {
        // One success in n: P(X ≥ 1) = 1 − (1 − p)^n = α ⇒ p = 1 − (1 − α)^(1/n) = 1 − C^(1/n).
        for (n, c) in [(10u64, 0.9), (500, 0.95), (7, 0.99)] {
            let p = success_lower_bound(1, n, c).unwrap();
            let exact = 1.0 - f64::powf(c, 1.0 / n as f64);
            assert!(
                (p - exact).abs() < 1e-12 * exact.max(1e-300) + 1e-15,
                "{n} {c}"
            );
        }
        // n − 1 successes of n: P(X ≥ n−1) = n p^(n−1)(1−p) + pⁿ = α, checked by substitution.
        let (n, c) = (500u64, 0.9);
        let p = success_lower_bound(n - 1, n, c).unwrap();
        let tail = n as f64 * p.powi(n as i32 - 1) * (1.0 - p) + p.powi(n as i32);
        assert!((tail - 0.1).abs() < 1e-10, "{p} {tail}");
        // Thesis-like: 440 of 500 at 90 %: below the point estimate 0.88, above 0.85.
        let p = success_lower_bound(440, 500, 0.9).unwrap();
        assert!(p > 0.85 && p < 0.88, "{p}");
        // The normal approximation 0.88 − 1.2816·√(0.88·0.12/500) = 0.8614 is close.
        assert!((p - 0.8614).abs() < 0.004, "{p}");
        assert_eq!(success_lower_bound(0, 5, 0.9), Some(0.0));
        assert_eq!(success_lower_bound(1, 0, 0.9), None);
        assert_eq!(success_lower_bound(1, 2, 1.0), None);
    }
}
