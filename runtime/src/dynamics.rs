//! Model dynamics as the discretizer and the SCvx subproblem evaluate them: `ẋ = f(x, u, p, t)`
//! with the structural nonzeros of its Jacobians.
//!
//! Terminology:
//! - [`Dynamics`]: dimensions, the row-major structural patterns of `A = ∂f/∂x` and
//!   `B = ∂f/∂u`, and two evaluations: `f` alone ([`Dynamics::f`], for propagation) and
//!   `f`, the nonzeros of `A` and `B` in the patterns' row-major order, and `∂f/∂t`
//!   ([`Dynamics::jacobians`], for linearization).
//! - [`TapeDynamics`]: the in-process implementation, a [`DynamicsTape`] with its work buffers.
//!   An emitted solver crate implements the trait with straight-line Rust generated from the
//!   same tape (compiler::emit::tape_code), so both run the same FOH and SCvx code.
//!
//! Architecture invariant: evaluations never allocate; callers pass buffers of the documented
//! lengths (checked once by the discretizer, not per call).

use crate::tape::DynamicsTape;

/// `f`, the structural nonzeros of `A` and `B`, and `∂f/∂t` at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobians {
    /// `n_x`.
    pub f: Vec<f64>,
    /// One per `true` of [`Dynamics::a_sparsity`], row-major.
    pub a: Vec<f64>,
    /// One per `true` of [`Dynamics::b_sparsity`], row-major.
    pub b: Vec<f64>,
    /// `n_x`; zeros when not [`Dynamics::time_varying`].
    pub f_t: Vec<f64>,
}

impl Jacobians {
    /// Zeroed buffers of the sizes `dynamics` writes.
    pub fn for_dynamics<D: Dynamics>(dynamics: &D) -> Jacobians {
        let count = |p: &[bool]| p.iter().filter(|&&nz| nz).count();
        Jacobians {
            f: vec![0.0; dynamics.n_x()],
            a: vec![0.0; count(dynamics.a_sparsity())],
            b: vec![0.0; count(dynamics.b_sparsity())],
            f_t: vec![0.0; dynamics.n_x()],
        }
    }
}

/// `ẋ = f(x, u, p, t)` and its Jacobians (see the module documentation). `Clone + Send`: the
/// discretizer gives each of its threads a copy (runtime::foh, `FohSettings::threads`).
pub trait Dynamics: Clone + Send {
    fn n_x(&self) -> usize;
    fn n_u(&self) -> usize;
    /// Params: the mission's inputs, flattened.
    fn n_p(&self) -> usize;
    /// `f` depends on `t` explicitly (`∂f/∂t` not structurally zero).
    fn time_varying(&self) -> bool;
    /// Row-major `n_x × n_x`: `false` where `A = ∂f/∂x` is structurally zero.
    fn a_sparsity(&self) -> &[bool];
    /// Row-major `n_x × n_u`: `false` where `B = ∂f/∂u` is structurally zero.
    fn b_sparsity(&self) -> &[bool];
    /// `f` at `(x, u, p, t)` into `f` (`n_x`). Slices at least `n_x`, `n_u`, `n_p` long.
    fn f(&mut self, x: &[f64], u: &[f64], p: &[f64], t: f64, f: &mut [f64]);
    /// `f`, the nonzeros of `A` and `B` and `∂f/∂t` at `(x, u, p, t)` into `out` (sized by
    /// [`Jacobians::for_dynamics`]).
    fn jacobians(&mut self, x: &[f64], u: &[f64], p: &[f64], t: f64, out: &mut Jacobians);
}

/// A [`DynamicsTape`] evaluated by the tape interpreter, with its work buffers.
#[derive(Debug, Clone)]
pub struct TapeDynamics {
    tape: DynamicsTape,
    work: Vec<f64>,
    values_work: Vec<f64>,
    /// Tape slots of `f`, of the nonzeros of `A` and `B`, and of `∂f/∂t`.
    f_slots: Vec<usize>,
    a_slots: Vec<usize>,
    b_slots: Vec<usize>,
    ft_slots: Vec<usize>,
}

impl TapeDynamics {
    pub fn new(tape: &DynamicsTape) -> TapeDynamics {
        let outputs = tape.tape().outputs();
        let slots = |range: std::ops::Range<usize>, pattern: Option<&[bool]>| {
            outputs[range]
                .iter()
                .enumerate()
                .filter(|(e, _)| pattern.is_none_or(|p| p[*e]))
                .map(|(_, &s)| s as usize)
                .collect::<Vec<_>>()
        };
        TapeDynamics {
            work: vec![0.0; tape.tape().work_len()],
            values_work: vec![0.0; tape.values().work_len()],
            f_slots: slots(tape.f_range(), None),
            a_slots: slots(tape.a_range(), Some(tape.a_sparsity())),
            b_slots: slots(tape.b_range(), Some(tape.b_sparsity())),
            ft_slots: slots(tape.ft_range(), None),
            tape: tape.clone(),
        }
    }

    pub fn tape(&self) -> &DynamicsTape {
        &self.tape
    }
}

impl Dynamics for TapeDynamics {
    fn n_x(&self) -> usize {
        self.tape.n_x()
    }

    fn n_u(&self) -> usize {
        self.tape.n_u()
    }

    fn n_p(&self) -> usize {
        self.tape.n_p()
    }

    fn time_varying(&self) -> bool {
        self.tape.time_varying()
    }

    fn a_sparsity(&self) -> &[bool] {
        self.tape.a_sparsity()
    }

    fn b_sparsity(&self) -> &[bool] {
        self.tape.b_sparsity()
    }

    fn f(&mut self, x: &[f64], u: &[f64], p: &[f64], t: f64, f: &mut [f64]) {
        let values = self.tape.values();
        values.eval_slots(x, u, p, t, &mut self.values_work);
        for (d, &s) in f.iter_mut().zip(values.outputs()) {
            *d = self.values_work[s as usize];
        }
    }

    fn jacobians(&mut self, x: &[f64], u: &[f64], p: &[f64], t: f64, out: &mut Jacobians) {
        self.tape.tape().eval_slots(x, u, p, t, &mut self.work);
        let w = &self.work;
        let copy = |dst: &mut [f64], slots: &[usize]| {
            for (d, &s) in dst.iter_mut().zip(slots) {
                *d = w[s];
            }
        };
        copy(&mut out.f, &self.f_slots);
        copy(&mut out.a, &self.a_slots);
        copy(&mut out.b, &self.b_slots);
        copy(&mut out.f_t, &self.ft_slots);
    }
}

/// Models written by hand for tests: what an emitted crate's generated code is, without a tape.
#[cfg(test)]
pub(crate) mod testing {
    use super::{Dynamics, Jacobians};

    /// The double integrator written by hand, as an emitted crate's generated code would be:
    /// no tape.
    #[derive(Clone)]
    pub struct HandDoubleIntegrator;

    impl Dynamics for HandDoubleIntegrator {
        fn n_x(&self) -> usize {
            2
        }
        fn n_u(&self) -> usize {
            1
        }
        fn n_p(&self) -> usize {
            0
        }
        fn time_varying(&self) -> bool {
            false
        }
        fn a_sparsity(&self) -> &[bool] {
            &[false, true, false, false]
        }
        fn b_sparsity(&self) -> &[bool] {
            &[false, true]
        }
        fn f(&mut self, x: &[f64], u: &[f64], _p: &[f64], _t: f64, f: &mut [f64]) {
            f[0] = x[1];
            f[1] = u[0];
        }
        fn jacobians(&mut self, x: &[f64], u: &[f64], p: &[f64], t: f64, out: &mut Jacobians) {
            self.f(x, u, p, t, &mut out.f);
            out.a[0] = 1.0;
            out.b[0] = 1.0;
            out.f_t.fill(0.0);
        }
    }
}
