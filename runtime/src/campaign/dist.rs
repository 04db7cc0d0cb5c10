//! Dispersions: `normal(mean, sd)` and `uniform(a, b)`, absolute or relative to a nominal
//! (`%`), scalar or vector-valued (per-component parameters).
//!
//! Two steps, so that the checker can reject what is wrong before anything runs:
//!
//! - [`DistSpec`] is what the file says. [`DistSpec::validate`] catches what is wrong whatever
//!   the nominal (a negative σ, `uniform(a, b)` with a > b when both are of one kind,
//!   non-finite numbers, parameter lengths that cannot broadcast to each other).
//! - [`DistSpec::resolve`] against the nominal value gives a [`Distribution`] of the nominal's
//!   dimension (a parameter of length 1 broadcasts), checked again component by component.
//!
//! Relative parameters are fractions (5 % is `0.05`). A relative *location* (a normal's mean,
//! a uniform's bound) is `nominal + f·|nominal|`; a relative *scale* (a normal's σ) is
//! `f·|nominal|`. For a positive nominal that is `nominal·(1 + f)` and `f·nominal`; the
//! `|nominal|` keeps `uniform(-5 %, 5 %)` an interval with a ≤ b for a negative nominal too.
//!
//! Sampling, per component in order: normal = mean + σ·z with z from `rand_distr`'s
//! `StandardNormal` (ziggurat); uniform = a + (b − a)·u with u from `rand`'s `StandardUniform`
//! (53 random bits, in [0, 1)). σ = 0 and a = b are allowed and draw the nominal point.

use super::stream::{Purpose, Stream};
use rand::distr::{Distribution as _, StandardUniform};
use rand::Rng;
use rand_distr::StandardNormal;
use std::collections::BTreeMap;
use std::fmt;

/// A distribution parameter: absolute values, or fractions of the nominal. Length 1
/// broadcasts to the nominal's dimension.
#[derive(Debug, Clone, PartialEq)]
pub enum Quantity {
    Absolute(Vec<f64>),
    /// Fractions of the nominal: `5 %` is `0.05`.
    Relative(Vec<f64>),
}

impl Quantity {
    fn values(&self) -> &[f64] {
        match self {
            Quantity::Absolute(v) | Quantity::Relative(v) => v,
        }
    }

    fn is_relative(&self) -> bool {
        matches!(self, Quantity::Relative(_))
    }

    /// Component `i` as a location (mean or bound).
    fn location(&self, i: usize, nominal: f64) -> f64 {
        let v = component(self.values(), i);
        match self {
            Quantity::Absolute(_) => v,
            Quantity::Relative(_) => nominal + v * nominal.abs(),
        }
    }

    /// Component `i` as a scale (standard deviation).
    fn scale(&self, i: usize, nominal: f64) -> f64 {
        let v = component(self.values(), i);
        match self {
            Quantity::Absolute(_) => v,
            Quantity::Relative(_) => v * nominal.abs(),
        }
    }
}

fn component(v: &[f64], i: usize) -> f64 {
    if v.len() == 1 {
        v[0]
    } else {
        v[i]
    }
}

/// A distribution as written: the parameters, before a nominal is known.
#[derive(Debug, Clone, PartialEq)]
pub enum DistSpec {
    Normal { mean: Quantity, sd: Quantity },
    Uniform { low: Quantity, high: Quantity },
}

/// Which parameter an error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    Mean,
    Sd,
    Low,
    High,
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Param::Mean => "mean",
            Param::Sd => "standard deviation",
            Param::Low => "lower bound",
            Param::High => "upper bound",
        })
    }
}

/// What is wrong with a distribution. `component` is the vector component (0 for a scalar).
#[derive(Debug, Clone, PartialEq)]
pub enum DistError {
    /// `normal(mean, sd)` with sd < 0 (after resolving a relative sd, if `resolved`).
    NegativeSd { component: usize, sd: f64 },
    /// `uniform(a, b)` with a > b (after resolving relative bounds).
    ReversedBounds {
        component: usize,
        low: f64,
        high: f64,
    },
    /// A NaN or infinite parameter, or one that becomes so against the nominal.
    NonFinite {
        param: Param,
        component: usize,
        value: f64,
    },
    /// A parameter with no values.
    Empty { param: Param },
    /// Parameter (or nominal) lengths that do not broadcast: each is 1 or the common length.
    Dimension {
        param: Param,
        expected: usize,
        found: usize,
    },
}

impl fmt::Display for DistError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DistError::NegativeSd { component, sd } => write!(
                f,
                "negative standard deviation {sd} (component {component}); σ must be ≥ 0"
            ),
            DistError::ReversedBounds {
                component,
                low,
                high,
            } => write!(
                f,
                "uniform(a, b) with a = {low} > b = {high} (component {component})"
            ),
            DistError::NonFinite {
                param,
                component,
                value,
            } => write!(
                f,
                "{param} is {value} (component {component}); expected a finite number"
            ),
            DistError::Empty { param } => write!(f, "{param} has no values"),
            DistError::Dimension {
                param,
                expected,
                found,
            } => write!(
                f,
                "{param} has {found} components, expected 1 or {expected} (the nominal's dimension)"
            ),
        }
    }
}

impl std::error::Error for DistError {}

impl DistSpec {
    pub fn normal(mean: Quantity, sd: Quantity) -> DistSpec {
        DistSpec::Normal { mean, sd }
    }

    pub fn uniform(low: Quantity, high: Quantity) -> DistSpec {
        DistSpec::Uniform { low, high }
    }

    fn params(&self) -> [(Param, &Quantity); 2] {
        match self {
            DistSpec::Normal { mean, sd } => [(Param::Mean, mean), (Param::Sd, sd)],
            DistSpec::Uniform { low, high } => [(Param::Low, low), (Param::High, high)],
        }
    }

    /// The checks that need no nominal: finite, non-empty, broadcastable parameters; σ ≥ 0;
    /// a ≤ b when both bounds are absolute or both relative (then the order cannot change
    /// against any nominal).
    pub fn validate(&self) -> Result<(), DistError> {
        let mut dim = 1;
        for (param, q) in self.params() {
            let v = q.values();
            if v.is_empty() {
                return Err(DistError::Empty { param });
            }
            if let Some((component, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(DistError::NonFinite {
                    param,
                    component,
                    value,
                });
            }
            if v.len() != 1 {
                if dim != 1 && v.len() != dim {
                    return Err(DistError::Dimension {
                        param,
                        expected: dim,
                        found: v.len(),
                    });
                }
                dim = v.len();
            }
        }
        match self {
            DistSpec::Normal { sd, .. } => {
                if let Some((component, &sd)) =
                    sd.values().iter().enumerate().find(|(_, s)| **s < 0.0)
                {
                    return Err(DistError::NegativeSd { component, sd });
                }
            }
            DistSpec::Uniform { low, high } if low.is_relative() == high.is_relative() => {
                for i in 0..dim {
                    let (a, b) = (component(low.values(), i), component(high.values(), i));
                    if a > b {
                        return Err(DistError::ReversedBounds {
                            component: i,
                            low: a,
                            high: b,
                        });
                    }
                }
            }
            DistSpec::Uniform { .. } => {}
        }
        Ok(())
    }

    /// The distribution around `nominal` (its dimension is the distribution's). Parameters of
    /// length 1 broadcast; others must have the nominal's length.
    pub fn resolve(&self, nominal: &[f64]) -> Result<Distribution, DistError> {
        self.validate()?;
        let dim = nominal.len();
        for (param, q) in self.params() {
            let found = q.values().len();
            if found != 1 && found != dim {
                return Err(DistError::Dimension {
                    param,
                    expected: dim,
                    found,
                });
            }
        }
        let [(p0, q0), (p1, q1)] = self.params();
        let mut params = Vec::with_capacity(dim);
        for (i, &x) in nominal.iter().enumerate() {
            let (a, b) = match self {
                DistSpec::Normal { .. } => (q0.location(i, x), q1.scale(i, x)),
                DistSpec::Uniform { .. } => (q0.location(i, x), q1.location(i, x)),
            };
            for (param, value) in [(p0, a), (p1, b)] {
                if !value.is_finite() {
                    return Err(DistError::NonFinite {
                        param,
                        component: i,
                        value,
                    });
                }
            }
            match self {
                DistSpec::Normal { .. } if b < 0.0 => {
                    return Err(DistError::NegativeSd {
                        component: i,
                        sd: b,
                    })
                }
                DistSpec::Uniform { .. } if a > b => {
                    return Err(DistError::ReversedBounds {
                        component: i,
                        low: a,
                        high: b,
                    })
                }
                _ => {}
            }
            params.push((a, b));
        }
        let kind = match self {
            DistSpec::Normal { .. } => Kind::Normal,
            DistSpec::Uniform { .. } => Kind::Uniform,
        };
        Ok(Distribution { kind, params })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Normal,
    Uniform,
}

/// A resolved, validated distribution of a value of fixed dimension (independent components).
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    kind: Kind,
    /// Per component: (mean, σ) or (a, b).
    params: Vec<(f64, f64)>,
}

impl Distribution {
    /// Dimension of a draw.
    pub fn dim(&self) -> usize {
        self.params.len()
    }

    /// Mean of each component: the normal's mean, (a + b)/2.
    pub fn mean(&self) -> Vec<f64> {
        self.params
            .iter()
            .map(|&(a, b)| match self.kind {
                Kind::Normal => a,
                Kind::Uniform => 0.5 * (a + b),
            })
            .collect()
    }

    /// Standard deviation of each component: σ, (b − a)/√12.
    pub fn sd(&self) -> Vec<f64> {
        self.params
            .iter()
            .map(|&(a, b)| match self.kind {
                Kind::Normal => b,
                Kind::Uniform => (b - a) / 12f64.sqrt(),
            })
            .collect()
    }

    /// One draw into `out` (length [`Distribution::dim`]), components in order. No allocation:
    /// fit for per-step noise.
    pub fn sample_into<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        for (o, &(a, b)) in out.iter_mut().zip(&self.params) {
            *o = match self.kind {
                Kind::Normal => {
                    let z: f64 = StandardNormal.sample(rng);
                    a + b * z
                }
                Kind::Uniform => {
                    let u: f64 = StandardUniform.sample(rng);
                    a + (b - a) * u
                }
            };
        }
    }

    /// One draw.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        let mut out = vec![0.0; self.dim()];
        self.sample_into(rng, &mut out);
        out
    }
}

/// A named dispersion of a campaign: one draw per run, from the run's stream for the purpose
/// of its name, so each dispersion's draws are independent of the others and of their order.
#[derive(Debug, Clone, PartialEq)]
pub struct Dispersion {
    /// The dispersed name as the file writes it (`r0`, `Lander.thrust_min`): the record key
    /// and the stream purpose.
    pub name: String,
    pub distribution: Distribution,
}

impl Dispersion {
    pub fn new(name: impl Into<String>, distribution: Distribution) -> Dispersion {
        Dispersion {
            name: name.into(),
            distribution,
        }
    }

    /// This run's draw: from `run.sibling(Purpose::named(name))`, whatever has been drawn
    /// from `run` itself.
    pub fn draw(&self, run: &Stream) -> Vec<f64> {
        self.distribution
            .sample(&mut run.sibling(Purpose::named(&self.name)))
    }
}

/// Every dispersion's draw for one run, by name (what [`super::Record::draws`] holds).
pub fn draw_all(dispersions: &[Dispersion], run: &Stream) -> BTreeMap<String, Vec<f64>> {
    dispersions
        .iter()
        .map(|d| (d.name.clone(), d.draw(run)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use Quantity::{Absolute as Abs, Relative as Rel};

    #[test]
    fn validation_errors_are_typed() {
        let n = DistSpec::normal(Abs(vec![0.0]), Abs(vec![1.0, -2.0, 1.0]));
        assert_eq!(
            n.validate(),
            Err(DistError::NegativeSd {
                component: 1,
                sd: -2.0
            })
        );
        let n = DistSpec::normal(Abs(vec![0.0]), Rel(vec![-0.01]));
        assert!(matches!(n.validate(), Err(DistError::NegativeSd { .. })));
        let u = DistSpec::uniform(Rel(vec![0.05]), Rel(vec![-0.05]));
        assert_eq!(
            u.validate(),
            Err(DistError::ReversedBounds {
                component: 0,
                low: 0.05,
                high: -0.05
            })
        );
        let u = DistSpec::uniform(Abs(vec![1.0, f64::NAN]), Abs(vec![2.0]));
        assert!(matches!(
            u.validate(),
            Err(DistError::NonFinite {
                param: Param::Low,
                component: 1,
                ..
            })
        ));
        let u = DistSpec::uniform(Abs(vec![1.0, 2.0]), Abs(vec![2.0, 3.0, 4.0]));
        assert!(matches!(u.validate(), Err(DistError::Dimension { .. })));
        let e = DistSpec::normal(Abs(vec![]), Abs(vec![1.0]));
        assert_eq!(e.validate(), Err(DistError::Empty { param: Param::Mean }));
        // Mixed bounds: only the nominal decides; 100 + 5 > 90.
        let mixed = DistSpec::uniform(Abs(vec![105.0]), Rel(vec![-0.1]));
        assert!(mixed.validate().is_ok());
        assert!(matches!(
            mixed.resolve(&[100.0]),
            Err(DistError::ReversedBounds { .. })
        ));
        // A vector nominal of the wrong length.
        let v = DistSpec::normal(Abs(vec![0.0, 0.0]), Abs(vec![1.0]));
        assert!(matches!(
            v.resolve(&[1.0, 2.0, 3.0]),
            Err(DistError::Dimension { .. })
        ));
    }

    #[test]
    fn relative_forms_resolve_against_the_nominal() {
        // uniform(-5 %, 5 %) of 4972 N and of a negative nominal.
        let u = DistSpec::uniform(Rel(vec![-0.05]), Rel(vec![0.05]));
        let d = u.resolve(&[4972.0, -100.0]).unwrap();
        let expected = [(4723.4, 5220.6), (-105.0, -95.0)];
        for (got, want) in d.params.iter().zip(expected) {
            assert!((got.0 - want.0).abs() < 1e-9 && (got.1 - want.1).abs() < 1e-9);
        }
        // normal(5 %, 1 %) of 13260 N: mean 13923, σ 132.6.
        let n = DistSpec::normal(Rel(vec![0.05]), Rel(vec![0.01]));
        let d = n.resolve(&[13260.0]).unwrap();
        assert!((d.mean()[0] - 13923.0).abs() < 1e-9 && (d.sd()[0] - 132.6).abs() < 1e-9);
        // Vector mean, per-component σ: normal(r0, [20, 20, 10] m).
        let v = DistSpec::normal(Rel(vec![0.0]), Abs(vec![20.0, 20.0, 10.0]));
        let d = v.resolve(&[2000.0, 0.0, 1500.0]).unwrap();
        assert_eq!(d.mean(), vec![2000.0, 0.0, 1500.0]);
        assert_eq!(d.sd(), vec![20.0, 20.0, 10.0]);
    }

    /// Moments of 2·10⁵ draws against the parameters: the sample mean within 5 standard errors
    /// (σ/√n); the sample σ within 5σ/√n too, more than 5 of its own standard errors
    /// (σ·√((κ − 1)/4n): σ/√(2n) for a normal, σ·√(0.2/n) for a uniform).
    #[test]
    fn sample_moments_match() {
        let n = 200_000;
        for spec in [
            DistSpec::normal(Abs(vec![3.0, -1.0]), Abs(vec![2.0, 0.5])),
            DistSpec::uniform(Abs(vec![-1.0, 10.0]), Abs(vec![3.0, 10.5])),
        ] {
            let d = spec.resolve(&[0.0, 0.0]).unwrap();
            let mut s = Stream::new(11, 0, Purpose::named("moments"));
            let mut sum = [0.0; 2];
            let mut sq = [0.0; 2];
            let mut x = [0.0; 2];
            for _ in 0..n {
                d.sample_into(&mut s, &mut x);
                for i in 0..2 {
                    sum[i] += x[i];
                    sq[i] += x[i] * x[i];
                }
            }
            for i in 0..2 {
                let mean = sum[i] / n as f64;
                let sd = (sq[i] / n as f64 - mean * mean).sqrt();
                let se = d.sd()[i] / (n as f64).sqrt();
                assert!(
                    (mean - d.mean()[i]).abs() < 5.0 * se,
                    "{spec:?} mean {mean}"
                );
                assert!((sd - d.sd()[i]).abs() < 5.0 * se, "{spec:?} sd {sd}");
            }
        }
    }

    #[test]
    fn a_dispersion_draws_the_same_whatever_else_is_dispersed() {
        let r0 = Dispersion::new(
            "r0",
            DistSpec::normal(Rel(vec![0.0]), Abs(vec![20.0]))
                .resolve(&[2000.0, 0.0, 1500.0])
                .unwrap(),
        );
        let thrust = Dispersion::new(
            "Lander.thrust_min",
            DistSpec::uniform(Rel(vec![-0.05]), Rel(vec![0.05]))
                .resolve(&[4972.0])
                .unwrap(),
        );
        let mut run = Stream::new(1, 7, Purpose::RUN);
        let alone = draw_all(std::slice::from_ref(&r0), &run);
        // Drawing from the run stream first changes nothing either.
        let _ = run.next_u64();
        let both = draw_all(&[thrust, r0.clone()], &run);
        assert_eq!(both["r0"], alone["r0"]);
        assert_eq!(both.len(), 2);
        assert_ne!(
            draw_all(std::slice::from_ref(&r0), &Stream::new(1, 8, Purpose::RUN))["r0"],
            alone["r0"]
        );
    }

    #[test]
    fn uniform_stays_in_bounds_and_degenerate_forms_draw_the_nominal() {
        let d = DistSpec::uniform(Abs(vec![2.0]), Abs(vec![2.5]))
            .resolve(&[0.0])
            .unwrap();
        let mut s = Stream::new(1, 1, Purpose::RUN);
        for _ in 0..10_000 {
            let x = d.sample(&mut s)[0];
            assert!((2.0..2.5).contains(&x));
        }
        let zero_sd = DistSpec::normal(Rel(vec![0.0]), Abs(vec![0.0]))
            .resolve(&[7.0])
            .unwrap();
        assert_eq!(zero_sd.sample(&mut s), vec![7.0]);
        let point = DistSpec::uniform(Rel(vec![0.0]), Rel(vec![0.0]))
            .resolve(&[7.0])
            .unwrap();
        assert_eq!(point.sample(&mut s), vec![7.0]);
    }
}
