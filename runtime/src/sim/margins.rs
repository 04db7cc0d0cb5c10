//! Constraint margins along the flown path: functions g(t, x, u) of the truth's state and
//! controls, ≥ 0 where the constraint holds (e.g. `altitude − tan(4°)·horizontal distance` for
//! a glide slope, `ρ2 − ‖T‖`). The loop evaluates them at the start and after every truth
//! step, records the smallest value of each and when it occurred, and puts them in the flown
//! trajectory as columns `margin.<name>`.

use super::SimError;
use crate::tape::Tape;

/// A set of named margins.
pub trait Margins {
    /// One name per margin, in output order.
    fn names(&self) -> Vec<String>;
    /// Writes the margins at `(t, x, u)` into `out` (one per name).
    fn eval(&mut self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]);
    /// The state and control lengths the margins read, when they know them: checked against
    /// the truth model before the run.
    fn inputs(&self) -> Option<(usize, usize)> {
        None
    }
}

/// Margins as a tape over the truth's state and controls (the compiler builds it from the
/// mission's constraints): one output per margin.
#[derive(Debug, Clone)]
pub struct TapeMargins<'a> {
    tape: &'a Tape,
    params: Vec<f64>,
    names: Vec<String>,
    work: Vec<f64>,
}

impl<'a> TapeMargins<'a> {
    /// `names` has one entry per tape output; `params` the tape's param values.
    pub fn new(
        tape: &'a Tape,
        params: Vec<f64>,
        names: Vec<String>,
    ) -> Result<TapeMargins<'a>, SimError> {
        if params.len() != tape.n_p() {
            return Err(SimError::Params {
                expected: tape.n_p(),
                found: params.len(),
            });
        }
        if names.len() != tape.out_len() {
            return Err(SimError::Layout(format!(
                "{} margin names for a tape of {} outputs",
                names.len(),
                tape.out_len()
            )));
        }
        Ok(TapeMargins {
            work: vec![0.0; tape.work_len()],
            tape,
            params,
            names,
        })
    }
}

impl Margins for TapeMargins<'_> {
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn eval(&mut self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        self.tape.eval(x, u, &self.params, t, &mut self.work, out);
    }

    fn inputs(&self) -> Option<(usize, usize)> {
        Some((self.tape.n_x(), self.tape.n_u()))
    }
}

/// Margins from a closure `f(t, x, u, out)`.
pub struct FnMargins<F> {
    names: Vec<String>,
    f: F,
}

impl<F: FnMut(f64, &[f64], &[f64], &mut [f64])> FnMargins<F> {
    pub fn new(names: &[&str], f: F) -> FnMargins<F> {
        FnMargins {
            names: names.iter().map(|s| s.to_string()).collect(),
            f,
        }
    }
}

impl<F: FnMut(f64, &[f64], &[f64], &mut [f64])> Margins for FnMargins<F> {
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn eval(&mut self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        (self.f)(t, x, u, out)
    }
}
