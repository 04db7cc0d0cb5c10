//! Navigation and actuator errors (LANGUAGE.md §7 `errors {}`): what can be perturbed, by which
//! distribution, and how often.
//!
//! Data model (what the checker fills): an [`ErrorModel`] is a list of [`ErrorSpec`]s, each a
//! [`target`](ErrorTarget) (`thrust_scale`, `thrust_noise`, `thrust_pointing`, `nav.r`,
//! `nav.v`, `nav.m`), one [`Distribution`] per component (or one for all components of a vector
//! target), and an [`Occurrence`]: once per run, or fresh at every controller update
//! (`per step`). [`ErrorModel::new`] checks it and says which spec and component is wrong
//! ([`ErrorModelError`]), so a diagnostic can point at the line.
//!
//! Meaning of each target (refs/closed-loop.md for the thesis's values):
//! - `thrust_scale` (dimensionless): both thrust bounds ρ1, ρ2 are multiplied by it — the
//!   thesis's "thrust misalignment", a bound scaling (normal(1.05, 0.01) per run). Several
//!   specs multiply.
//! - `thrust_noise` (N): added to the magnitude of the thrust the actuator delivers, after the
//!   command is clipped (the thesis's N(100 N, 25 N) per step); the result is kept ≥ 0.
//! - `thrust_pointing` (rad, 3-vector): a rotation vector applied to the delivered thrust's
//!   direction (a real misalignment angle, which the thesis does not model).
//! - `nav.r` (m), `nav.v` (m/s), `nav.m` (kg): added to the true position, velocity and mass
//!   to give the navigated state the controller and the re-planner see.
//!
//! Specs on the same target combine: additive targets add, `thrust_scale` multiplies; a
//! per-step draw combines with the run's per-run draw of the same target (a bias plus noise).
//!
//! Draw order (determinism): at the start of a run, every per-run spec in list order, its
//! components in order; then at every controller update, every per-step spec in list order.
//! Each component takes one sample from its distribution. A run is a function of the
//! generator's stream, which the caller seeds (the campaign hands each run its own stream).

use nalgebra::{UnitQuaternion, Vector3};
use rand::distr::{Distribution as _, Uniform};
use rand::Rng;
use rand_distr::Normal;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A scalar distribution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Distribution {
    /// Normal with mean and standard deviation (sd ≥ 0; sd = 0 always gives the mean).
    Normal { mean: f64, sd: f64 },
    /// Uniform on [low, high] (low ≤ high).
    Uniform { low: f64, high: f64 },
}

impl Distribution {
    /// The distribution's mean.
    pub fn mean(&self) -> f64 {
        match *self {
            Distribution::Normal { mean, .. } => mean,
            Distribution::Uniform { low, high } => 0.5 * (low + high),
        }
    }

    fn check(&self) -> Result<(), ErrorModelErrorKind> {
        match *self {
            Distribution::Normal { mean, sd } => {
                if !(mean.is_finite() && sd.is_finite()) {
                    Err(ErrorModelErrorKind::NonFinite)
                } else if sd < 0.0 {
                    Err(ErrorModelErrorKind::NegativeSd(sd))
                } else {
                    Ok(())
                }
            }
            Distribution::Uniform { low, high } => {
                if !(low.is_finite() && high.is_finite()) {
                    Err(ErrorModelErrorKind::NonFinite)
                } else if low > high {
                    Err(ErrorModelErrorKind::UniformReversed { low, high })
                } else {
                    Ok(())
                }
            }
        }
    }
}

/// What an error perturbs (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorTarget {
    ThrustScale,
    ThrustNoise,
    ThrustPointing,
    NavPosition,
    NavVelocity,
    NavMass,
}

impl ErrorTarget {
    pub const ALL: [ErrorTarget; 6] = [
        ErrorTarget::ThrustScale,
        ErrorTarget::ThrustNoise,
        ErrorTarget::ThrustPointing,
        ErrorTarget::NavPosition,
        ErrorTarget::NavVelocity,
        ErrorTarget::NavMass,
    ];

    /// The name in the language: `thrust_scale`, `thrust_noise`, `thrust_pointing`, `nav.r`,
    /// `nav.v`, `nav.m`.
    pub fn name(self) -> &'static str {
        match self {
            ErrorTarget::ThrustScale => "thrust_scale",
            ErrorTarget::ThrustNoise => "thrust_noise",
            ErrorTarget::ThrustPointing => "thrust_pointing",
            ErrorTarget::NavPosition => "nav.r",
            ErrorTarget::NavVelocity => "nav.v",
            ErrorTarget::NavMass => "nav.m",
        }
    }

    pub fn from_name(name: &str) -> Option<ErrorTarget> {
        ErrorTarget::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Number of components: 3 for the vectors, 1 for the scalars.
    pub fn dimension(self) -> usize {
        match self {
            ErrorTarget::ThrustPointing | ErrorTarget::NavPosition | ErrorTarget::NavVelocity => 3,
            _ => 1,
        }
    }

    /// SI unit of the values drawn (`""` for the dimensionless scale).
    pub fn unit(self) -> &'static str {
        match self {
            ErrorTarget::ThrustScale => "",
            ErrorTarget::ThrustNoise => "N",
            ErrorTarget::ThrustPointing => "rad",
            ErrorTarget::NavPosition => "m",
            ErrorTarget::NavVelocity => "m/s",
            ErrorTarget::NavMass => "kg",
        }
    }
}

/// How often a spec is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Occurrence {
    /// Once at the start of a run (a bias).
    PerRun,
    /// Fresh at every controller update (`per step` in the language).
    PerStep,
}

/// One line of `errors {}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorSpec {
    pub target: ErrorTarget,
    /// One distribution per component of the target, or a single one for every component.
    pub components: Vec<Distribution>,
    pub occurrence: Occurrence,
}

impl ErrorSpec {
    pub fn new(
        target: ErrorTarget,
        components: Vec<Distribution>,
        occurrence: Occurrence,
    ) -> ErrorSpec {
        ErrorSpec {
            target,
            components,
            occurrence,
        }
    }

    /// A spec with the same distribution on every component.
    pub fn each(target: ErrorTarget, d: Distribution, occurrence: Occurrence) -> ErrorSpec {
        ErrorSpec::new(target, vec![d], occurrence)
    }
}

/// What is wrong with one spec.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ErrorModelErrorKind {
    /// `normal(mean, sd)` with sd < 0.
    NegativeSd(f64),
    /// `uniform(low, high)` with low > high.
    UniformReversed { low: f64, high: f64 },
    /// A NaN or infinite parameter.
    NonFinite,
    /// Neither one distribution nor one per component.
    Dimension { expected: usize, found: usize },
}

/// Which spec (index in the list) and component is wrong, and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorModelError {
    pub spec: usize,
    /// The component, when the problem is one distribution's.
    pub component: Option<usize>,
    pub kind: ErrorModelErrorKind,
}

impl fmt::Display for ErrorModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "error {}", self.spec)?;
        if let Some(c) = self.component {
            write!(f, ", component {c}")?;
        }
        match self.kind {
            ErrorModelErrorKind::NegativeSd(sd) => {
                write!(f, ": a normal distribution needs sd ≥ 0, not {sd}")
            }
            ErrorModelErrorKind::UniformReversed { low, high } => {
                write!(f, ": uniform({low}, {high}) has its bounds reversed")
            }
            ErrorModelErrorKind::NonFinite => write!(f, ": a parameter is not finite"),
            ErrorModelErrorKind::Dimension { expected, found } => write!(
                f,
                ": {found} distributions for a target of {expected} components (give 1 or {expected})"
            ),
        }
    }
}

impl std::error::Error for ErrorModelError {}

/// A distribution ready to sample.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sampler {
    Constant(f64),
    Normal(Normal<f64>),
    Uniform(Uniform<f64>),
}

impl Sampler {
    fn new(d: &Distribution) -> Option<Sampler> {
        Some(match *d {
            Distribution::Normal { mean, sd: 0.0 } => Sampler::Constant(mean),
            Distribution::Normal { mean, sd } => Sampler::Normal(Normal::new(mean, sd).ok()?),
            Distribution::Uniform { low, high } if low == high => Sampler::Constant(low),
            Distribution::Uniform { low, high } => {
                Sampler::Uniform(Uniform::new_inclusive(low, high).ok()?)
            }
        })
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self {
            Sampler::Constant(c) => *c,
            Sampler::Normal(n) => n.sample(rng),
            Sampler::Uniform(u) => u.sample(rng),
        }
    }
}

/// A checked list of error specs, ready to draw from. The default is no error at all. Serialized
/// as its list of specs (and checked again when read).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "Vec<ErrorSpec>", into = "Vec<ErrorSpec>")]
pub struct ErrorModel {
    specs: Vec<ErrorSpec>,
    /// Per spec, one sampler per component of the target.
    samplers: Vec<Vec<Sampler>>,
}

/// The values of every target at one controller update (or for a whole run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perturbation {
    pub thrust_scale: f64,
    pub thrust_noise: f64,
    pub thrust_pointing: Vector3<f64>,
    pub nav_position: Vector3<f64>,
    pub nav_velocity: Vector3<f64>,
    pub nav_mass: f64,
}

impl Default for Perturbation {
    /// No error: scale 1, everything else 0.
    fn default() -> Self {
        Perturbation {
            thrust_scale: 1.0,
            thrust_noise: 0.0,
            thrust_pointing: Vector3::zeros(),
            nav_position: Vector3::zeros(),
            nav_velocity: Vector3::zeros(),
            nav_mass: 0.0,
        }
    }
}

impl Perturbation {
    fn apply(&mut self, target: ErrorTarget, v: &[f64]) {
        let vec = || Vector3::new(v[0], v[1], v[2]);
        match target {
            ErrorTarget::ThrustScale => self.thrust_scale *= v[0],
            ErrorTarget::ThrustNoise => self.thrust_noise += v[0],
            ErrorTarget::ThrustPointing => self.thrust_pointing += vec(),
            ErrorTarget::NavPosition => self.nav_position += vec(),
            ErrorTarget::NavVelocity => self.nav_velocity += vec(),
            ErrorTarget::NavMass => self.nav_mass += v[0],
        }
    }

    /// The thrust the actuator delivers for a clipped command: its magnitude plus the thrust
    /// noise (kept ≥ 0), its direction turned by the pointing error.
    pub fn actuate(&self, command: Vector3<f64>) -> Vector3<f64> {
        let n = command.norm();
        if n == 0.0 {
            return command;
        }
        let dir = UnitQuaternion::from_scaled_axis(self.thrust_pointing) * (command / n);
        dir * (n + self.thrust_noise).max(0.0)
    }
}

impl TryFrom<Vec<ErrorSpec>> for ErrorModel {
    type Error = ErrorModelError;
    fn try_from(specs: Vec<ErrorSpec>) -> Result<ErrorModel, ErrorModelError> {
        ErrorModel::new(specs)
    }
}

impl From<ErrorModel> for Vec<ErrorSpec> {
    fn from(m: ErrorModel) -> Vec<ErrorSpec> {
        m.specs
    }
}

impl ErrorModel {
    /// Checks every spec: distribution parameters, and one distribution or one per component.
    pub fn new(specs: Vec<ErrorSpec>) -> Result<ErrorModel, ErrorModelError> {
        let mut samplers = Vec::with_capacity(specs.len());
        for (i, s) in specs.iter().enumerate() {
            let dim = s.target.dimension();
            if s.components.len() != 1 && s.components.len() != dim {
                return Err(ErrorModelError {
                    spec: i,
                    component: None,
                    kind: ErrorModelErrorKind::Dimension {
                        expected: dim,
                        found: s.components.len(),
                    },
                });
            }
            let mut row = Vec::with_capacity(dim);
            for c in 0..dim {
                let (d, at) = if s.components.len() == 1 {
                    (&s.components[0], 0)
                } else {
                    (&s.components[c], c)
                };
                let component = (s.components.len() > 1).then_some(at);
                d.check().map_err(|kind| ErrorModelError {
                    spec: i,
                    component,
                    kind,
                })?;
                let sampler = Sampler::new(d).ok_or(ErrorModelError {
                    spec: i,
                    component,
                    kind: ErrorModelErrorKind::NonFinite,
                })?;
                row.push(sampler);
            }
            samplers.push(row);
        }
        Ok(ErrorModel { specs, samplers })
    }

    pub fn specs(&self) -> &[ErrorSpec] {
        &self.specs
    }

    pub fn is_empty(&self) -> bool {
        self.specs.is_empty()
    }

    /// Draws every per-run spec (in order) into a perturbation, and returns the values drawn
    /// per spec (for the run's record).
    pub fn draw_per_run<R: Rng + ?Sized>(&self, rng: &mut R) -> (Perturbation, Vec<Vec<f64>>) {
        let mut p = Perturbation::default();
        let mut drawn = Vec::new();
        for (spec, row) in self.specs.iter().zip(&self.samplers) {
            if spec.occurrence == Occurrence::PerRun {
                let v: Vec<f64> = row.iter().map(|s| s.sample(rng)).collect();
                p.apply(spec.target, &v);
                drawn.push(v);
            }
        }
        (p, drawn)
    }

    /// The perturbation at one controller update: the run's `base` with every per-step spec
    /// drawn (in order) on top. Allocation-free.
    pub fn draw_per_step<R: Rng + ?Sized>(&self, rng: &mut R, base: &Perturbation) -> Perturbation {
        let mut p = *base;
        for (spec, row) in self.specs.iter().zip(&self.samplers) {
            if spec.occurrence == Occurrence::PerStep {
                let mut v = [0.0; 3];
                for (o, s) in v.iter_mut().zip(row) {
                    *o = s.sample(rng);
                }
                p.apply(spec.target, &v);
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn normal(mean: f64, sd: f64) -> Distribution {
        Distribution::Normal { mean, sd }
    }

    #[test]
    fn bad_specs_name_the_spec_and_component() {
        let e = ErrorModel::new(vec![
            ErrorSpec::each(ErrorTarget::NavMass, normal(0.0, 0.5), Occurrence::PerStep),
            ErrorSpec::new(
                ErrorTarget::NavPosition,
                vec![normal(0.0, 1.0), normal(0.0, -1.0), normal(0.0, 1.0)],
                Occurrence::PerStep,
            ),
        ])
        .unwrap_err();
        assert_eq!(
            e,
            ErrorModelError {
                spec: 1,
                component: Some(1),
                kind: ErrorModelErrorKind::NegativeSd(-1.0)
            }
        );
        let e = ErrorModel::new(vec![ErrorSpec::each(
            ErrorTarget::ThrustScale,
            Distribution::Uniform {
                low: 1.1,
                high: 0.9,
            },
            Occurrence::PerRun,
        )])
        .unwrap_err();
        assert!(matches!(
            e.kind,
            ErrorModelErrorKind::UniformReversed { .. }
        ));
        assert_eq!(e.component, None);
        let e = ErrorModel::new(vec![ErrorSpec::new(
            ErrorTarget::NavVelocity,
            vec![normal(0.0, 1.0); 2],
            Occurrence::PerRun,
        )])
        .unwrap_err();
        assert_eq!(
            e.kind,
            ErrorModelErrorKind::Dimension {
                expected: 3,
                found: 2
            }
        );
        assert!(e.to_string().contains("give 1 or 3"));
        let e = ErrorModel::new(vec![ErrorSpec::each(
            ErrorTarget::NavMass,
            normal(f64::NAN, 1.0),
            Occurrence::PerRun,
        )])
        .unwrap_err();
        assert_eq!(e.kind, ErrorModelErrorKind::NonFinite);
    }

    #[test]
    fn the_model_round_trips_through_json_and_is_checked_when_read() {
        let m = ErrorModel::new(vec![ErrorSpec::new(
            ErrorTarget::NavPosition,
            vec![normal(0.0, 1.0), normal(0.0, 2.0), normal(1.0, 0.5)],
            Occurrence::PerStep,
        )])
        .unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert!(json.contains("\"nav_position\"") && json.contains("\"per_step\""));
        let back: ErrorModel = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
        let bad = json.replace("2.0", "-2.0");
        assert!(serde_json::from_str::<ErrorModel>(&bad).is_err());
    }

    #[test]
    fn names_round_trip() {
        for t in ErrorTarget::ALL {
            assert_eq!(ErrorTarget::from_name(t.name()), Some(t));
        }
        assert_eq!(ErrorTarget::from_name("nav.q"), None);
    }

    #[test]
    fn draws_have_the_asked_moments() {
        // 20 000 per-step draws: sample mean and sd within 4 standard errors of the asked
        // ones (normal), and the uniform's within its range with mean (a+b)/2.
        let model = ErrorModel::new(vec![
            ErrorSpec::each(
                ErrorTarget::ThrustNoise,
                normal(100.0, 25.0),
                Occurrence::PerStep,
            ),
            ErrorSpec::each(
                ErrorTarget::NavPosition,
                Distribution::Uniform {
                    low: -2.0,
                    high: 4.0,
                },
                Occurrence::PerStep,
            ),
        ])
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 20_000;
        let base = Perturbation::default();
        let draws: Vec<Perturbation> = (0..n)
            .map(|_| model.draw_per_step(&mut rng, &base))
            .collect();
        let mean = draws.iter().map(|p| p.thrust_noise).sum::<f64>() / n as f64;
        let var = draws
            .iter()
            .map(|p| (p.thrust_noise - mean).powi(2))
            .sum::<f64>()
            / (n - 1) as f64;
        let se = 25.0 / (n as f64).sqrt();
        assert!((mean - 100.0).abs() < 4.0 * se, "{mean}");
        // sd of the sample sd ≈ σ/√(2n).
        assert!((var.sqrt() - 25.0).abs() < 4.0 * 25.0 / (2.0 * n as f64).sqrt());
        for c in 0..3 {
            let xs: Vec<f64> = draws.iter().map(|p| p.nav_position[c]).collect();
            assert!(xs.iter().all(|&x| (-2.0..=4.0).contains(&x)));
            let m = xs.iter().sum::<f64>() / n as f64;
            // sd of a uniform on a 6 wide range: 6/√12.
            assert!((m - 1.0).abs() < 4.0 * 6.0 / 12f64.sqrt() / (n as f64).sqrt());
        }
    }

    #[test]
    fn per_run_draws_combine_and_come_first() {
        let model = ErrorModel::new(vec![
            ErrorSpec::each(
                ErrorTarget::ThrustScale,
                normal(1.05, 0.0),
                Occurrence::PerRun,
            ),
            ErrorSpec::each(
                ErrorTarget::ThrustScale,
                normal(2.0, 0.0),
                Occurrence::PerRun,
            ),
            ErrorSpec::each(ErrorTarget::NavMass, normal(3.0, 0.0), Occurrence::PerRun),
            ErrorSpec::each(ErrorTarget::NavMass, normal(0.5, 0.0), Occurrence::PerStep),
        ])
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (base, drawn) = model.draw_per_run(&mut rng);
        assert!((base.thrust_scale - 2.1).abs() < 1e-12);
        assert_eq!(drawn, vec![vec![1.05], vec![2.0], vec![3.0]]);
        let step = model.draw_per_step(&mut rng, &base);
        assert!((step.nav_mass - 3.5).abs() < 1e-12);
        // Same seed, same stream, same draws.
        let a = ErrorModel::new(vec![ErrorSpec::each(
            ErrorTarget::NavVelocity,
            normal(0.0, 0.5),
            Occurrence::PerStep,
        )])
        .unwrap();
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..5)
                .map(|_| {
                    a.draw_per_step(&mut rng, &Perturbation::default())
                        .nav_velocity
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn actuation_adds_noise_to_the_magnitude_and_turns_the_direction() {
        let p = Perturbation {
            thrust_noise: 100.0,
            thrust_pointing: Vector3::new(0.0, 0.0, 0.1),
            ..Perturbation::default()
        };
        let t = p.actuate(Vector3::new(1000.0, 0.0, 0.0));
        assert!((t.norm() - 1100.0).abs() < 1e-9);
        // 0.1 rad about z turns x toward y.
        assert!((t.y.atan2(t.x) - 0.1).abs() < 1e-12);
        let p = Perturbation {
            thrust_noise: -2000.0,
            ..Perturbation::default()
        };
        assert_eq!(p.actuate(Vector3::new(1000.0, 0.0, 0.0)).norm(), 0.0);
    }
}
