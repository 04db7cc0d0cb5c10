//! Exact discretization of nonlinear dynamics about a reference trajectory: first-order hold
//! (FOH) or zero-order hold (ZOH) on the control, with time dilation.
//!
//! Szmuk & Açıkmeşe 2018 (arXiv 1802.03827, Sec. III.B); Malyuta et al. 2019 ("Discretization
//! performance and accuracy analysis for the rocket powered descent guidance problem").
//!
//! Terminology:
//! - K nodes at normalized times `τ_k = k / (K − 1)`; the dilation σ maps them to time
//!   `t = σ τ` (σ = tf; a decision variable under free final time). In τ the dynamics are
//!   `dx/dτ = F(x, u, σ) = σ f(x, u, p, σ τ)`.
//! - On interval k the control is `u(τ) = λ⁻(τ) u_k + λ⁺(τ) u_{k+1}` (FOH, λ⁻ = (τ_{k+1} − τ)/Δτ,
//!   λ⁺ = (τ − τ_k)/Δτ) or `u_k` (ZOH, λ⁻ = 1, λ⁺ = 0).
//! - Linearizing F along the trajectory propagated from the reference `x_k` with the reference
//!   controls gives `A(τ) = σ ∂f/∂x`, `B(τ) = σ ∂f/∂u`, `S(τ) = ∂F/∂σ = f + σ τ ∂f/∂t` and
//!   `z(τ) = F − A x − B u − S σ`, and the discrete dynamics (Szmuk & Açıkmeşe 2018, Eq. 21)
//!
//!   `x_{k+1} = A_k x_k + B_k u_k + C_k u_{k+1} + S_k σ + z_k`
//!
//!   with `A_k = Φ(τ_{k+1}, τ_k)` and `B_k`, `C_k`, `S_k`, `z_k` the integrals of
//!   `Φ(τ_{k+1}, s)·{B λ⁻, B λ⁺, S, z}(s)` over the interval.
//! - Instead of the `Φ⁻¹`-weighted integrals of Malyuta et al. 2019 (Eq. 23), each integral
//!   `P(τ) = Φ(τ, τ_k) ∫ Φ⁻¹ q` is integrated as the equivalent linear ODE `P' = A P + q`,
//!   `P(τ_k) = 0`: no matrix inverse per stage. State, Φ and the integrals share one RK4
//!   integration, so the identity above holds to rounding at the reference (the defect of the
//!   affine model vanishes there), and the matrices are the exact Jacobians of the RK4 map.
//! - Stiff intervals (Titan's dense air damps the parafoil's body rates at up to −70 /s): each
//!   interval is integrated with [`FohSettings::substeps`] RK4 steps and, to estimate the error,
//!   with half as many; the Richardson estimate `‖Y_n − Y_{n/2}‖ / (2⁴ − 1)` (Hairer, Nørsett &
//!   Wanner 1993, §II.4, step doubling) over the state and the sensitivities, entry by entry
//!   against `tolerance · (1 + |y|)`, either accepts `Y_n` — bit for bit the fixed-step result —
//!   or the count doubles (until [`FohSettings::max_substeps`], then [`FohError::Stiff`]). The
//!   count is chosen per interval and per call ([`DiscreteDynamics::substeps`]).
//! - Fixed final time: σ = tf is a constant; use `S_k σ + z_k` as the affine term
//!   ([`DiscreteDynamics::affine_fixed_time`]).
//!
//! - The count an interval starts from is the last accepted one, or half of it when that
//!   count's estimate says half would do (`next_first_count`), so a settled reference costs
//!   one count and its half per interval, not a failed try at half first.
//!
//! Architecture invariant: [`Discretizer::discretize`] does not allocate; every buffer is made
//! once in [`Discretizer::new`] — with [`FohSettings::threads`] = 1, or for calls short enough
//! to stay serial; a long call with more threads spawns scoped ones (which allocates) and is
//! still bit for bit the serial result.

use std::fmt;

use crate::dynamics::{Dynamics, Jacobians, TapeDynamics};
use crate::tape::DynamicsTape;

/// How the control varies over an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Piecewise linear between nodes (FOH): `u(τ) = λ⁻ u_k + λ⁺ u_{k+1}`.
    FirstOrder,
    /// Piecewise constant (ZOH): `u(τ) = u_k`; `C_k` is zero.
    ZeroOrder,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FohSettings {
    /// Default [`Hold::FirstOrder`].
    pub hold: Hold,
    /// RK4 steps per interval when they meet `tolerance` (the fewest tried). Default 10.
    pub substeps: usize,
    /// The most RK4 steps an interval may take (`substeps` doubled until the error estimate
    /// is met). Default 2560 (`substeps` · 2⁸).
    pub max_substeps: usize,
    /// Error estimate per entry of the interval's end state and sensitivities, relative to
    /// `1 + |value|`. Default 1e-6. `f64::INFINITY`: always `substeps` steps, no estimate.
    pub tolerance: f64,
    /// Threads a long discretization or propagation spreads its intervals over, the calling
    /// one included (1: serial). Default: the machine's available parallelism, at most 8.
    /// The result is the serial one bit for bit ([`Discretizer`]).
    pub threads: usize,
}

/// The machine's available parallelism (at most 8), read once.
fn default_threads() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get().min(8)))
}

impl Default for FohSettings {
    fn default() -> Self {
        FohSettings {
            hold: Hold::FirstOrder,
            substeps: 10,
            max_substeps: 2560,
            tolerance: 1e-6,
            threads: default_threads(),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum FohError {
    /// Fewer than two nodes.
    TooFewNodes(usize),
    /// `substeps == 0` or `max_substeps < substeps`.
    NoSubsteps,
    /// A reference vector of the wrong length.
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// The integration produced NaN or ±∞ on this interval at every step count up to the
    /// limit (e.g. the reference leaves the model's domain: zero mass, ln of a negative
    /// number).
    NonFinite { interval: usize },
    /// The interval's error estimate still exceeded the tolerance at `substeps` (the limit),
    /// by more than a slowly falling estimate across a jump of the right-hand side would:
    /// dynamics too stiff for the grid, or a trajectory far outside where the model is smooth.
    Stiff {
        interval: usize,
        substeps: usize,
        /// The last error estimate relative to the tolerance (> 1).
        error_ratio: f64,
    },
}

impl fmt::Display for FohError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FohError::TooFewNodes(k) => write!(f, "discretization needs at least 2 nodes, got {k}"),
            FohError::NoSubsteps => write!(
                f,
                "discretization needs at least one RK4 substep, and max_substeps ≥ substeps"
            ),
            FohError::Dimension {
                what,
                expected,
                got,
            } => write!(f, "{what} has length {got}, expected {expected}"),
            FohError::NonFinite { interval } => {
                write!(
                    f,
                    "discretization diverged (NaN or ∞) on interval {interval}"
                )
            }
            FohError::Stiff {
                interval,
                substeps,
                error_ratio,
            } => write!(
                f,
                "discretization of interval {interval} still misses its error tolerance by a \
                 factor {error_ratio:.1e} at {substeps} RK4 substeps (the limit): the dynamics \
                 are too stiff for the grid, or the trajectory leaves where the model is smooth \
                 (more nodes help)"
            ),
        }
    }
}

impl std::error::Error for FohError {}

/// Per-interval matrices of the discrete dynamics, flat and row-major; interval `k` runs from
/// node `k` to node `k + 1`. Accessors panic for `k >= intervals()` (a programming error).
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteDynamics {
    n_x: usize,
    n_u: usize,
    intervals: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    x_next: Vec<f64>,
    substeps: Vec<usize>,
}

impl DiscreteDynamics {
    fn new(n_x: usize, n_u: usize, intervals: usize) -> DiscreteDynamics {
        DiscreteDynamics {
            n_x,
            n_u,
            intervals,
            a: vec![0.0; intervals * n_x * n_x],
            b: vec![0.0; intervals * n_x * n_u],
            c: vec![0.0; intervals * n_x * n_u],
            s: vec![0.0; intervals * n_x],
            z: vec![0.0; intervals * n_x],
            x_next: vec![0.0; intervals * n_x],
            substeps: vec![0; intervals],
        }
    }

    /// The RK4 steps interval `k` took (the error estimate chooses them).
    pub fn substeps(&self, k: usize) -> usize {
        self.substeps[k]
    }

    pub fn n_x(&self) -> usize {
        self.n_x
    }

    pub fn n_u(&self) -> usize {
        self.n_u
    }

    /// K − 1.
    pub fn intervals(&self) -> usize {
        self.intervals
    }

    /// `A_k = Φ(τ_{k+1}, τ_k)`, row-major `n_x × n_x`.
    pub fn a(&self, k: usize) -> &[f64] {
        let nn = self.n_x * self.n_x;
        &self.a[k * nn..(k + 1) * nn]
    }

    /// `B_k` (multiplies `u_k`), row-major `n_x × n_u`.
    pub fn b(&self, k: usize) -> &[f64] {
        let nm = self.n_x * self.n_u;
        &self.b[k * nm..(k + 1) * nm]
    }

    /// `C_k` (multiplies `u_{k+1}`; zero under ZOH), row-major `n_x × n_u`.
    pub fn c(&self, k: usize) -> &[f64] {
        let nm = self.n_x * self.n_u;
        &self.c[k * nm..(k + 1) * nm]
    }

    /// `S_k = ∂x_{k+1}/∂σ` (multiplies the dilation σ).
    pub fn s(&self, k: usize) -> &[f64] {
        &self.s[k * self.n_x..(k + 1) * self.n_x]
    }

    /// `z_k`, the affine term under free final time.
    pub fn z(&self, k: usize) -> &[f64] {
        &self.z[k * self.n_x..(k + 1) * self.n_x]
    }

    /// The state at node `k + 1` propagated (nonlinearly, RK4) from the reference `x_k` with the
    /// reference controls: `x_next(k) − x_{k+1}` is the reference's dynamics defect.
    pub fn x_next(&self, k: usize) -> &[f64] {
        &self.x_next[k * self.n_x..(k + 1) * self.n_x]
    }

    /// The affine term under fixed final time (σ a constant): `S_k σ + z_k`.
    pub fn affine_fixed_time(&self, k: usize, sigma: f64, out: &mut [f64]) {
        for ((o, s), z) in out.iter_mut().zip(self.s(k)).zip(self.z(k)) {
            *o = s * sigma + z;
        }
    }

    /// The affine model of interval `k`: `A_k x_k + B_k u_k + C_k u_{k+1} + S_k σ + z_k`.
    pub fn predict(
        &self,
        k: usize,
        x_k: &[f64],
        u_k: &[f64],
        u_next: &[f64],
        sigma: f64,
        out: &mut [f64],
    ) {
        let (n, m) = (self.n_x, self.n_u);
        let (a, b, c, s, z) = (self.a(k), self.b(k), self.c(k), self.s(k), self.z(k));
        for i in 0..n {
            let mut v = s[i] * sigma + z[i];
            for j in 0..n {
                v += a[i * n + j] * x_k[j];
            }
            for j in 0..m {
                v += b[i * m + j] * u_k[j] + c[i * m + j] * u_next[j];
            }
            out[i] = v;
        }
    }
}

/// Discretizes one model on a fixed grid, reusing its buffers across calls (SCvx iterations).
/// The dynamics come through [`Dynamics`]: a tape in process ([`Discretizer::new`]), generated
/// code in an emitted solver ([`Discretizer::with_dynamics`]).
///
/// The intervals are independent, so a long call spreads them over
/// [`FohSettings::threads`] threads (scoped, spawned per call): each worker owns a copy of the dynamics and its own buffers, integrates a
/// contiguous run of intervals, and writes only that run's rows of the result, so the result
/// is bit for bit the serial one.
#[derive(Debug, Clone)]
pub struct Discretizer<D = TapeDynamics> {
    layout: Layout,
    nodes: usize,
    /// The calling thread's buffers (and the only ones without workers).
    main: Workspace<D>,
    /// The other threads' buffers ([`FohSettings::threads`] − 1); empty: serial.
    workers: Vec<Workspace<D>>,
    /// Output of [`Discretizer::propagate`]: (K − 1)·n_x.
    propagated: Vec<f64>,
    /// Per interval, the RK4 step count of the last [`Discretizer::discretize`] (0 before):
    /// where propagations start, so that about the reference the propagation and the affine
    /// model follow the same RK4 map, and where the next discretization starts looking.
    floor: Vec<usize>,
    /// Per interval, the error estimate of that count relative to the tolerance: whether
    /// half the count may meet the tolerance next time ([`next_first_count`]).
    floor_ratio: Vec<f64>,
    /// Seconds the last discretization and the last propagation took: threads only pay for
    /// themselves on long calls, and a propagation is about n_x + 1 times shorter.
    discretize_seconds: f64,
    propagate_seconds: f64,
    /// Calls of [`Discretizer::discretize`] and [`Discretizer::propagate`] that ran on
    /// threads (see [`Discretizer::threaded_calls`]).
    threaded: usize,
    result: DiscreteDynamics,
}

/// What every interval's integration shares, read-only.
#[derive(Debug, Clone)]
struct Layout {
    settings: FohSettings,
    /// Structural nonzeros of `∂f/∂x` (row, column), in the order of [`Jacobians::a`].
    a_nonzeros: Vec<(usize, usize)>,
    /// Structural nonzeros of `∂f/∂u` (row, column), in the order of [`Jacobians::b`].
    b_nonzeros: Vec<(usize, usize)>,
    /// Columns of the integrated matrix `P = [Φ | B⁻ | B⁺ (FOH only) | S | z]`.
    cols: usize,
}

/// One thread's dynamics and integration buffers.
#[derive(Debug, Clone)]
struct Workspace<D> {
    dynamics: D,
    /// The last evaluation of `f` and its Jacobians.
    jac: Jacobians,
    /// The last evaluation of `f` alone (propagation).
    f_values: Vec<f64>,
    u: Vec<f64>,
    y: Vec<f64>,
    y_stage: Vec<f64>,
    /// The interval's result at the previous (half) step count, for the error estimate.
    y_coarse: Vec<f64>,
    k_stage: Vec<f64>,
    k_sum: Vec<f64>,
}

/// Borrowed inputs of one interval's right-hand side.
struct Interval<'a> {
    index: usize,
    u_k: &'a [f64],
    u_next: &'a [f64],
    p: &'a [f64],
    sigma: f64,
    tau_k: f64,
    dtau: f64,
}

/// The reference and parameters every interval reads.
#[derive(Clone, Copy)]
struct Reference<'a> {
    x: &'a [f64],
    u: &'a [f64],
    sigma: f64,
    p: &'a [f64],
    dtau: f64,
}

impl<'a> Reference<'a> {
    fn interval(&self, k: usize, m: usize) -> Interval<'a> {
        Interval {
            index: k,
            u_k: &self.u[k * m..(k + 1) * m],
            u_next: &self.u[(k + 1) * m..(k + 2) * m],
            p: self.p,
            sigma: self.sigma,
            tau_k: k as f64 * self.dtau,
            dtau: self.dtau,
        }
    }
}

/// The rows of the result that one run of intervals writes (indices relative to its first).
struct Rows<'a> {
    a: &'a mut [f64],
    b: &'a mut [f64],
    c: &'a mut [f64],
    s: &'a mut [f64],
    z: &'a mut [f64],
    x_next: &'a mut [f64],
    substeps: &'a mut [usize],
    floor: &'a mut [usize],
    floor_ratio: &'a mut [f64],
}

/// A discretization shorter than this is not worth spawning threads for (≈ 20 µs each).
const PARALLEL_SECONDS: f64 = 2e-3;

/// Where an interval's next integration starts, from its last accepted count and that count's
/// error estimate relative to the tolerance: half the count when the estimate says half would
/// meet the tolerance with a margin of 2 (RK4's error falls 2⁴-fold per doubling, so half the
/// count's estimate is about 16 times this one), else the same count — starting lower would
/// only integrate twice to find the same count. Never below `substeps`.
fn next_first_count(floor: usize, ratio: f64, substeps: usize) -> usize {
    let halve = floor.is_multiple_of(2) && 16.0 * ratio <= 0.5;
    (if halve { floor / 2 } else { floor }).max(substeps)
}

impl Discretizer<TapeDynamics> {
    /// A discretizer of a tape's dynamics for `nodes` nodes (K ≥ 2).
    pub fn new(
        dynamics: &DynamicsTape,
        nodes: usize,
        settings: FohSettings,
    ) -> Result<Discretizer, FohError> {
        Discretizer::with_dynamics(TapeDynamics::new(dynamics), nodes, settings)
    }
}

impl<D: Dynamics> Discretizer<D> {
    /// A discretizer of `dynamics` for `nodes` nodes (K ≥ 2).
    pub fn with_dynamics(
        dynamics: D,
        nodes: usize,
        settings: FohSettings,
    ) -> Result<Discretizer<D>, FohError> {
        if nodes < 2 {
            return Err(FohError::TooFewNodes(nodes));
        }
        if settings.substeps == 0 || settings.max_substeps < settings.substeps {
            return Err(FohError::NoSubsteps);
        }
        let (n, m) = (dynamics.n_x(), dynamics.n_u());
        if dynamics.a_sparsity().len() != n * n || dynamics.b_sparsity().len() != n * m {
            return Err(FohError::Dimension {
                what: "Jacobian sparsity patterns",
                expected: n * n + n * m,
                got: dynamics.a_sparsity().len() + dynamics.b_sparsity().len(),
            });
        }
        let nonzeros = |pattern: &[bool], cols: usize| {
            pattern
                .iter()
                .enumerate()
                .filter(|(_, &nz)| nz)
                .map(|(e, _)| (e / cols, e % cols))
                .collect::<Vec<_>>()
        };
        let held = match settings.hold {
            Hold::FirstOrder => 2 * m,
            Hold::ZeroOrder => m,
        };
        let cols = n + held + 2;
        let len = n + n * cols;
        let layout = Layout {
            settings,
            a_nonzeros: nonzeros(dynamics.a_sparsity(), n.max(1)),
            b_nonzeros: nonzeros(dynamics.b_sparsity(), m.max(1)),
            cols,
        };
        let main = Workspace {
            jac: Jacobians::for_dynamics(&dynamics),
            f_values: vec![0.0; n],
            dynamics,
            u: vec![0.0; m],
            y: vec![0.0; len],
            y_stage: vec![0.0; len],
            y_coarse: vec![0.0; len],
            k_stage: vec![0.0; len],
            k_sum: vec![0.0; len],
        };
        // The calling thread is one of the threads; no more workers than intervals.
        let workers = settings.threads.saturating_sub(1).min(nodes - 2);
        Ok(Discretizer {
            layout,
            nodes,
            workers: vec![main.clone(); workers],
            main,
            propagated: vec![0.0; (nodes - 1) * n],
            floor: vec![0; nodes - 1],
            floor_ratio: vec![f64::INFINITY; nodes - 1],
            discretize_seconds: f64::INFINITY,
            propagate_seconds: f64::INFINITY,
            threaded: 0,
            result: DiscreteDynamics::new(n, m, nodes - 1),
        })
    }

    /// Forgets what earlier calls learned (the step counts where propagations start and the
    /// next discretization looks, the timings that decide threading): the discretizer then
    /// works as a new one over the same dynamics, keeping its buffers.
    pub fn forget(&mut self) {
        self.floor.fill(0);
        self.floor_ratio.fill(f64::INFINITY);
        self.discretize_seconds = f64::INFINITY;
        self.propagate_seconds = f64::INFINITY;
    }

    pub fn dynamics(&self) -> &D {
        &self.main.dynamics
    }

    /// How many calls of [`Discretizer::discretize`] and [`Discretizer::propagate`] so far
    /// spread their intervals over threads (the others ran serially, allocating nothing):
    /// spawning the scoped threads allocates, which runtime/tests/successive_alloc.rs counts
    /// apart.
    pub fn threaded_calls(&self) -> usize {
        self.threaded
    }

    pub fn nodes(&self) -> usize {
        self.nodes
    }

    pub fn settings(&self) -> FohSettings {
        self.layout.settings
    }

    /// The last result of [`Discretizer::discretize`] (zeros before the first call).
    pub fn result(&self) -> &DiscreteDynamics {
        &self.result
    }

    /// Propagates each interval nonlinearly from the node state `x_k` with the held controls
    /// (the same RK4 steps as [`Discretizer::discretize`], `f` only; per interval at least as
    /// many as the last discretization took, more where the state's own error estimate asks
    /// for them, so that at the reference `propagate` reproduces `x_next`): row k of the result is the
    /// state reached at node k + 1, so `result − x_{k+1}` is the dynamics defect of a candidate
    /// trajectory (the SCvx nonlinear cost). Allocation-free without workers; about n_x + 1
    /// times cheaper than `discretize`.
    pub fn propagate(
        &mut self,
        x: &[f64],
        u: &[f64],
        sigma: f64,
        p: &[f64],
    ) -> Result<&[f64], FohError> {
        self.check_lengths(x, u, p)?;
        let start = std::time::Instant::now();
        let reference = Reference {
            x,
            u,
            sigma,
            p,
            dtau: 1.0 / (self.nodes - 1) as f64,
        };
        let (n, m) = (self.main.dynamics.n_x(), self.main.dynamics.n_u());
        let layout = &self.layout;
        let run = |ws: &mut Workspace<D>,
                   first: usize,
                   out: &mut [f64],
                   floor: &[usize]|
         -> Result<(), FohError> {
            for (j, (out, &floor)) in out.chunks_mut(n.max(1)).zip(floor).enumerate() {
                let k = first + j;
                let iv = reference.interval(k, m);
                let start = floor.max(layout.settings.substeps);
                ws.integrate(layout, &iv, &x[k * n..(k + 1) * n], Part::State, start)?;
                out.copy_from_slice(&ws.y[..n]);
            }
            Ok(())
        };
        if self.workers.is_empty() || self.propagate_seconds < PARALLEL_SECONDS {
            run(&mut self.main, 0, &mut self.propagated, &self.floor)?;
        } else {
            self.threaded += 1;
            let runs = runs_of(self.nodes - 1, self.workers.len() + 1);
            let mut outs = split_rows(&mut self.propagated, &runs, n);
            let floors = runs.iter().map(|r| &self.floor[r.clone()]);
            let workspaces = std::iter::once(&mut self.main).chain(self.workers.iter_mut());
            let results: Vec<Result<(), FohError>> = std::thread::scope(|scope| {
                let handles: Vec<_> = workspaces
                    .zip(outs.drain(..))
                    .zip(floors)
                    .zip(&runs)
                    .map(|(((ws, out), floor), r)| {
                        let first = r.start;
                        scope.spawn(move || run(ws, first, out, floor))
                    })
                    .collect();
                handles.into_iter().map(join).collect()
            });
            results.into_iter().collect::<Result<(), FohError>>()?;
        }
        self.propagate_seconds = start.elapsed().as_secs_f64();
        Ok(&self.propagated)
    }

    fn check_lengths(&self, x: &[f64], u: &[f64], p: &[f64]) -> Result<(), FohError> {
        let dynamics = &self.main.dynamics;
        let (n, m, k_nodes) = (dynamics.n_x(), dynamics.n_u(), self.nodes);
        let check = |what, expected: usize, got: usize| {
            if expected == got {
                Ok(())
            } else {
                Err(FohError::Dimension {
                    what,
                    expected,
                    got,
                })
            }
        };
        check("reference states", k_nodes * n, x.len())?;
        check("reference controls", k_nodes * m, u.len())?;
        check("params", dynamics.n_p(), p.len())
    }

    /// Discretizes about the reference `x` (K·n_x, node after node), `u` (K·n_u), dilation
    /// `sigma` and params `p`. Allocation-free without workers (and with them when the last
    /// call was short enough to stay serial).
    pub fn discretize(
        &mut self,
        x: &[f64],
        u: &[f64],
        sigma: f64,
        p: &[f64],
    ) -> Result<&DiscreteDynamics, FohError> {
        self.check_lengths(x, u, p)?;
        let start = std::time::Instant::now();
        let reference = Reference {
            x,
            u,
            sigma,
            p,
            dtau: 1.0 / (self.nodes - 1) as f64,
        };
        let layout = &self.layout;
        let r = &mut self.result;
        let all = Rows {
            a: &mut r.a,
            b: &mut r.b,
            c: &mut r.c,
            s: &mut r.s,
            z: &mut r.z,
            x_next: &mut r.x_next,
            substeps: &mut r.substeps,
            floor: &mut self.floor,
            floor_ratio: &mut self.floor_ratio,
        };
        if self.workers.is_empty() || self.discretize_seconds < PARALLEL_SECONDS {
            self.main.discretize_run(layout, &reference, 0, all)?;
        } else {
            self.threaded += 1;
            let (n, m) = (self.main.dynamics.n_x(), self.main.dynamics.n_u());
            let runs = runs_of(self.nodes - 1, self.workers.len() + 1);
            let rows = all.split(&runs, n, m);
            let workspaces = std::iter::once(&mut self.main).chain(self.workers.iter_mut());
            let results: Vec<Result<(), FohError>> = std::thread::scope(|scope| {
                let handles: Vec<_> = workspaces
                    .zip(rows)
                    .zip(&runs)
                    .map(|((ws, rows), run)| {
                        let first = run.start;
                        let reference = &reference;
                        scope.spawn(move || ws.discretize_run(layout, reference, first, rows))
                    })
                    .collect();
                handles.into_iter().map(join).collect()
            });
            // The first failing interval in interval order, as the serial loop reports it.
            results.into_iter().collect::<Result<(), FohError>>()?;
        }
        self.discretize_seconds = start.elapsed().as_secs_f64();
        Ok(&self.result)
    }
}

/// A scoped thread's result; a panic inside one (a programming error) is re-raised.
fn join<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    match handle.join() {
        Ok(v) => v,
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// `intervals` split into `parts` contiguous runs of nearly equal length.
fn runs_of(intervals: usize, parts: usize) -> Vec<std::ops::Range<usize>> {
    let parts = parts.clamp(1, intervals.max(1));
    (0..parts)
        .map(|i| (i * intervals / parts)..((i + 1) * intervals / parts))
        .collect()
}

/// `v`, `per` entries per interval, split along `runs`.
fn split_rows<'a, T>(
    mut v: &'a mut [T],
    runs: &[std::ops::Range<usize>],
    per: usize,
) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(runs.len());
    for r in runs {
        let (head, tail) = std::mem::take(&mut v).split_at_mut(r.len() * per);
        out.push(head);
        v = tail;
    }
    out
}

impl<'a> Rows<'a> {
    /// These rows split along `runs` (of a model of `n` states and `m` controls).
    fn split(self, runs: &[std::ops::Range<usize>], n: usize, m: usize) -> Vec<Rows<'a>> {
        let mut a = split_rows(self.a, runs, n * n).into_iter();
        let mut b = split_rows(self.b, runs, n * m).into_iter();
        let mut c = split_rows(self.c, runs, n * m).into_iter();
        let mut s = split_rows(self.s, runs, n).into_iter();
        let mut z = split_rows(self.z, runs, n).into_iter();
        let mut x_next = split_rows(self.x_next, runs, n).into_iter();
        let mut substeps = split_rows(self.substeps, runs, 1).into_iter();
        let mut floor = split_rows(self.floor, runs, 1).into_iter();
        let mut floor_ratio = split_rows(self.floor_ratio, runs, 1).into_iter();
        runs.iter()
            .filter_map(|_| {
                Some(Rows {
                    a: a.next()?,
                    b: b.next()?,
                    c: c.next()?,
                    s: s.next()?,
                    z: z.next()?,
                    x_next: x_next.next()?,
                    substeps: substeps.next()?,
                    floor: floor.next()?,
                    floor_ratio: floor_ratio.next()?,
                })
            })
            .collect()
    }
}

impl<D: Dynamics> Workspace<D> {
    /// Discretizes the intervals `first ..` of `rows` (their count is `rows.substeps.len()`).
    fn discretize_run(
        &mut self,
        layout: &Layout,
        reference: &Reference,
        first: usize,
        rows: Rows,
    ) -> Result<(), FohError> {
        let (n, m) = (self.dynamics.n_x(), self.dynamics.n_u());
        let cols = layout.cols;
        let held = cols - n - 2;
        let (nn, nm) = (n * n, n * m);
        for j in 0..rows.substeps.len() {
            let k = first + j;
            let iv = reference.interval(k, m);
            let start =
                next_first_count(rows.floor[j], rows.floor_ratio[j], layout.settings.substeps);
            let x0 = &reference.x[k * n..(k + 1) * n];
            let (substeps, ratio) = self.integrate(layout, &iv, x0, Part::Joint, start)?;
            rows.floor[j] = substeps;
            rows.floor_ratio[j] = ratio;
            rows.substeps[j] = substeps;
            rows.x_next[j * n..(j + 1) * n].copy_from_slice(&self.y[..n]);
            for i in 0..n {
                let row = &self.y[n + i * cols..n + (i + 1) * cols];
                rows.a[j * nn + i * n..j * nn + (i + 1) * n].copy_from_slice(&row[..n]);
                rows.b[j * nm + i * m..j * nm + (i + 1) * m].copy_from_slice(&row[n..n + m]);
                let c_row = &mut rows.c[j * nm + i * m..j * nm + (i + 1) * m];
                if held == 2 * m {
                    c_row.copy_from_slice(&row[n + m..n + 2 * m]);
                } else {
                    c_row.fill(0.0);
                }
                rows.s[j * n + i] = row[n + held];
                rows.z[j * n + i] = row[n + held + 1];
            }
        }
        Ok(())
    }

    /// Integrates interval `iv` from the node state `x0` (and `P = [I | 0 …]` for the joint
    /// system) into `y`, doubling the RK4 step count from `first` until the step-doubling
    /// error estimate meets the tolerance (module docs); returns the count taken and its error
    /// estimate relative to the tolerance (0 without one). The first count's result is kept,
    /// bit for bit, when it already meets it.
    fn integrate(
        &mut self,
        layout: &Layout,
        iv: &Interval,
        x0: &[f64],
        part: Part,
        first: usize,
    ) -> Result<(usize, f64), FohError> {
        let len = match part {
            Part::State => x0.len(),
            Part::Joint => self.y.len(),
        };
        let settings = &layout.settings;
        let tolerance = settings.tolerance;
        let adaptive = tolerance.is_finite();
        let mut count = first;
        // The estimate compares a count with half of it: start from half the first count
        // when it divides, else the first count only seeds the estimate of its double.
        let mut coarse = false;
        let mut previous_ratio = f64::INFINITY;
        if adaptive && count.is_multiple_of(2) {
            self.run_substeps(layout, iv, x0, part, count / 2);
            coarse = self.y[..len].iter().all(|v| v.is_finite());
            self.y_coarse[..len].copy_from_slice(&self.y[..len]);
        }
        loop {
            self.run_substeps(layout, iv, x0, part, count);
            let finite = self.y[..len].iter().all(|v| v.is_finite());
            if !adaptive {
                return if finite {
                    Ok((count, 0.0))
                } else {
                    Err(FohError::NonFinite { interval: iv.index })
                };
            }
            // Richardson: the error of the finer RK4 result is (Y_n − Y_{n/2}) / (2⁴ − 1).
            let ratio = if finite && coarse {
                self.y[..len]
                    .iter()
                    .zip(&self.y_coarse[..len])
                    .map(|(f, c)| (f - c).abs() / 15.0 / (tolerance * (1.0 + f.abs())))
                    .fold(0.0, f64::max)
            } else {
                f64::INFINITY
            };
            if ratio <= 1.0 {
                return Ok((count, ratio));
            }
            if count * 2 > settings.max_substeps {
                // A right-hand side that jumps inside the interval (a held table) converges
                // at first order only: at the limit, an estimate within SLOW_CONVERGENCE of
                // the tolerance and still falling is that, not instability.
                if ratio <= SLOW_CONVERGENCE && ratio < previous_ratio {
                    return Ok((count, ratio));
                }
                return Err(if finite && coarse {
                    FohError::Stiff {
                        interval: iv.index,
                        substeps: count,
                        error_ratio: ratio,
                    }
                } else {
                    FohError::NonFinite { interval: iv.index }
                });
            }
            coarse = finite;
            previous_ratio = ratio;
            self.y_coarse[..len].copy_from_slice(&self.y[..len]);
            count *= 2;
        }
    }

    /// `count` RK4 steps across the interval from `x0` (and the identity sensitivities).
    fn run_substeps(
        &mut self,
        layout: &Layout,
        iv: &Interval,
        x0: &[f64],
        part: Part,
        count: usize,
    ) {
        let n = x0.len();
        self.y[..n].copy_from_slice(x0);
        if part == Part::Joint {
            // y = [x | P], P(τ_k) = [I | 0 …].
            let cols = layout.cols;
            self.y[n..].fill(0.0);
            for i in 0..n {
                self.y[n + i * cols + i] = 1.0;
            }
        }
        let h = iv.dtau / count as f64;
        for step in 0..count {
            let tau = iv.tau_k + step as f64 * h;
            match part {
                Part::State => self.rk4_state_step(layout, iv, tau, h),
                Part::Joint => self.rk4_step(layout, iv, tau, h),
            }
        }
    }

    /// One classical RK4 step of the joint system from `τ` to `τ + h`, in place on `y`.
    fn rk4_step(&mut self, layout: &Layout, iv: &Interval, tau: f64, h: f64) {
        // k1
        self.rhs(layout, iv, tau, Stage::Current);
        self.k_sum.copy_from_slice(&self.k_stage);
        for (weight, dt, next_weight) in [(0.5, 0.5, 2.0), (0.5, 0.5, 2.0), (1.0, 1.0, 1.0)] {
            for ((ys, y), k) in self.y_stage.iter_mut().zip(&self.y).zip(&self.k_stage) {
                *ys = y + weight * h * k;
            }
            self.rhs(layout, iv, tau + dt * h, Stage::Intermediate);
            for (s, k) in self.k_sum.iter_mut().zip(&self.k_stage) {
                *s += next_weight * k;
            }
        }
        let w = h / 6.0;
        for (y, s) in self.y.iter_mut().zip(&self.k_sum) {
            *y += w * s;
        }
    }

    /// [`Workspace::rk4_step`] for the state alone (first n_x entries of the buffers).
    fn rk4_state_step(&mut self, layout: &Layout, iv: &Interval, tau: f64, h: f64) {
        let n = self.dynamics.n_x();
        self.state_rhs(layout, iv, tau, Stage::Current);
        self.k_sum[..n].copy_from_slice(&self.k_stage[..n]);
        for (weight, dt, next_weight) in [(0.5, 0.5, 2.0), (0.5, 0.5, 2.0), (1.0, 1.0, 1.0)] {
            for ((ys, y), k) in self.y_stage[..n].iter_mut().zip(&self.y).zip(&self.k_stage) {
                *ys = y + weight * h * k;
            }
            self.state_rhs(layout, iv, tau + dt * h, Stage::Intermediate);
            for (s, k) in self.k_sum[..n].iter_mut().zip(&self.k_stage) {
                *s += next_weight * k;
            }
        }
        let w = h / 6.0;
        for (y, s) in self.y[..n].iter_mut().zip(&self.k_sum) {
            *y += w * s;
        }
    }

    /// `k_stage[..n] = σ f` at `τ` for the state in `y` or `y_stage`.
    fn state_rhs(&mut self, layout: &Layout, iv: &Interval, tau: f64, stage: Stage) {
        let n = self.dynamics.n_x();
        let y = match stage {
            Stage::Current => &self.y[..n],
            Stage::Intermediate => &self.y_stage[..n],
        };
        let (lam_minus, lam_plus) = layout.hold_weights(iv, tau);
        for ((u, a), b) in self.u.iter_mut().zip(iv.u_k).zip(iv.u_next) {
            *u = lam_minus * a + lam_plus * b;
        }
        self.dynamics
            .f(y, &self.u, iv.p, iv.sigma * tau, &mut self.f_values);
        for (d, &f) in self.k_stage[..n].iter_mut().zip(&self.f_values) {
            *d = iv.sigma * f;
        }
    }

    /// `k_stage = d/dτ [x | P]` at `τ` for the state in `y` (Stage::Current) or `y_stage`.
    fn rhs(&mut self, layout: &Layout, iv: &Interval, tau: f64, stage: Stage) {
        let (n, m, cols) = (self.dynamics.n_x(), self.dynamics.n_u(), layout.cols);
        let held = cols - n - 2;
        let y = match stage {
            Stage::Current => &self.y,
            Stage::Intermediate => &self.y_stage,
        };
        let (lam_minus, lam_plus) = layout.hold_weights(iv, tau);
        for ((u, a), b) in self.u.iter_mut().zip(iv.u_k).zip(iv.u_next) {
            *u = lam_minus * a + lam_plus * b;
        }
        let sigma = iv.sigma;
        let t = sigma * tau;
        let x = &y[..n];
        self.dynamics.jacobians(x, &self.u, iv.p, t, &mut self.jac);
        let jac = &self.jac;
        let (dx, dp) = self.k_stage.split_at_mut(n);
        let p_mat = &y[n..];
        // dx/dτ = σ f
        for (d, &f) in dx.iter_mut().zip(&jac.f) {
            *d = sigma * f;
        }
        // dP/dτ = σ ∂f/∂x · P (sparse rows of A times dense rows of P) …
        dp.fill(0.0);
        // … and z = σ f − A x − B u − S σ accumulated in the z column as we go.
        let z_col = n + held + 1;
        for (&(i, j), &a) in layout.a_nonzeros.iter().zip(&jac.a) {
            let a = sigma * a;
            let (src, dst) = (&p_mat[j * cols..(j + 1) * cols], i * cols);
            for (d, s) in dp[dst..dst + cols].iter_mut().zip(src) {
                *d += a * s;
            }
            dp[dst + z_col] -= a * x[j];
        }
        // … plus the sources σ B λ⁻ (B⁻), σ B λ⁺ (B⁺), S and z.
        for (&(i, j), &b) in layout.b_nonzeros.iter().zip(&jac.b) {
            let b = sigma * b;
            let row = i * cols;
            dp[row + n + j] += b * lam_minus;
            if held == 2 * m {
                dp[row + n + m + j] += b * lam_plus;
            }
            dp[row + z_col] -= b * self.u[j];
        }
        let time_varying = self.dynamics.time_varying();
        for i in 0..n {
            // S = ∂(σ f(x, u, σ τ))/∂σ = f + σ τ ∂f/∂t
            let f = jac.f[i];
            let s = if time_varying {
                f + sigma * tau * jac.f_t[i]
            } else {
                f
            };
            let row = i * cols;
            dp[row + n + held] += s;
            dp[row + z_col] += sigma * f - s * sigma;
        }
    }
}

impl Layout {
    /// (λ⁻, λ⁺) at `τ` on the interval.
    fn hold_weights(&self, iv: &Interval, tau: f64) -> (f64, f64) {
        match self.settings.hold {
            Hold::FirstOrder => {
                let lp = (tau - iv.tau_k) / iv.dtau;
                (1.0 - lp, lp)
            }
            Hold::ZeroOrder => (1.0, 0.0),
        }
    }
}

/// At the substep limit, an error estimate up to this multiple of the tolerance is accepted
/// when it is still falling (first-order convergence across a jump of the right-hand side).
const SLOW_CONVERGENCE: f64 = 1e3;

/// What [`Discretizer::integrate`] integrates: the state alone (propagation) or the state
/// with its sensitivities (discretization).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Part {
    State,
    Joint,
}

#[derive(Clone, Copy)]
enum Stage {
    Current,
    Intermediate,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tape::TapeBuilder;

    /// ẋ = [v, a]: position, velocity; control a.
    fn double_integrator() -> DynamicsTape {
        let mut b = TapeBuilder::new(2, 1, 0);
        let v = b.state(1);
        let a = b.control(0);
        b.dynamics(&[v, a]).unwrap()
    }

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn foh_is_exact_for_the_double_integrator() {
        let d = double_integrator();
        let nodes = 5;
        let mut disc = Discretizer::new(&d, nodes, FohSettings::default()).unwrap();
        let x: Vec<f64> = (0..2 * nodes).map(|i| 0.3 * i as f64 - 1.0).collect();
        let u: Vec<f64> = (0..nodes).map(|i| (i as f64).sin()).collect();
        let sigma = 8.0;
        let r = disc.discretize(&x, &u, sigma, &[]).unwrap();
        let dtau = 1.0 / (nodes - 1) as f64;
        let h = sigma * dtau;
        for k in 0..nodes - 1 {
            let (p, v) = (x[2 * k], x[2 * k + 1]);
            let (uk, u1) = (u[k], u[k + 1]);
            assert!(close(r.a(k), &[1.0, h, 0.0, 1.0], 1e-13));
            assert!(close(r.b(k), &[h * h / 3.0, h / 2.0], 1e-13));
            assert!(close(r.c(k), &[h * h / 6.0, h / 2.0], 1e-13));
            // x_{k+1} = x_k + h v + h²(u_k/3 + u_{k+1}/6); v_{k+1} = v + h(u_k + u_{k+1})/2.
            let next = [
                p + h * v + h * h * (uk / 3.0 + u1 / 6.0),
                v + h * (uk + u1) / 2.0,
            ];
            assert!(close(r.x_next(k), &next, 1e-12));
            // S = ∂x_{k+1}/∂σ with h = σ Δτ.
            let s = [
                dtau * v + 2.0 * h * dtau * (uk / 3.0 + u1 / 6.0),
                dtau * (uk + u1) / 2.0,
            ];
            assert!(close(r.s(k), &s, 1e-12));
            // The model is linear in x and u, so z = x_{k+1} − A x − B u − C u⁺ − S σ = −S σ.
            let z: Vec<f64> = s.iter().map(|s| -s * sigma).collect();
            assert!(close(r.z(k), &z, 1e-12));
        }
    }

    #[test]
    fn zoh_is_exact_for_the_double_integrator() {
        let d = double_integrator();
        let settings = FohSettings {
            hold: Hold::ZeroOrder,
            substeps: 3,
            ..FohSettings::default()
        };
        let mut disc = Discretizer::new(&d, 3, settings).unwrap();
        let r = disc
            .discretize(&[0.0; 6], &[1.0, -2.0, 5.0], 4.0, &[])
            .unwrap();
        let h = 2.0;
        for k in 0..2 {
            assert!(close(r.b(k), &[h * h / 2.0, h], 1e-13));
            assert!(close(r.c(k), &[0.0, 0.0], 0.0));
        }
        assert!(close(r.x_next(1), &[-4.0, -4.0], 1e-12));
    }

    /// Planar lander with drag and a time-varying gust: states r (2), v (2), m; control T (2).
    /// ṙ = v, v̇ = T/m + g − c‖v‖v/m + [0.1 sin t, 0], ṁ = −α‖T‖.
    fn planar_lander() -> DynamicsTape {
        let mut b = TapeBuilder::new(5, 2, 2);
        let v = [b.state(2), b.state(3)];
        let mass = b.state(4);
        let t = [b.control(0), b.control(1)];
        let (g, c) = (b.param(0), b.param(1));
        let sq = [b.mul(v[0], v[0]), b.mul(v[1], v[1])];
        let s = b.sum(&sq);
        let speed = b.sqrt(s);
        let tt = [b.mul(t[0], t[0]), b.mul(t[1], t[1])];
        let s = b.sum(&tt);
        let thrust = b.sqrt(s);
        let time = b.time();
        let gust = b.sin(time);
        let tenth = b.constant(0.1);
        let gust = b.mul(tenth, gust);
        let mut acc = [0; 2];
        for i in 0..2 {
            let a = b.div(t[i], mass);
            let cv = b.mul(c, speed);
            let cv = b.mul(cv, v[i]);
            let drag = b.div(cv, mass);
            let a = b.sub(a, drag);
            acc[i] = if i == 0 { b.add(a, gust) } else { b.add(a, g) };
        }
        let alpha = b.constant(0.05);
        let mdot = b.mul(alpha, thrust);
        let mdot = b.neg(mdot);
        b.dynamics(&[v[0], v[1], acc[0], acc[1], mdot]).unwrap()
    }

    struct Reference {
        x: Vec<f64>,
        u: Vec<f64>,
        sigma: f64,
    }

    fn reference(nodes: usize) -> Reference {
        let x = (0..nodes)
            .flat_map(|k| {
                let s = k as f64 / (nodes - 1) as f64;
                [
                    10.0 * (1.0 - s),
                    8.0 - 5.0 * s,
                    -3.0 + s,
                    1.0 - s * s,
                    2.0 - 0.3 * s,
                ]
            })
            .collect();
        let u = (0..nodes)
            .flat_map(|k| [0.5 * (k as f64).cos(), 4.0 + 0.2 * k as f64])
            .collect();
        Reference { x, u, sigma: 6.0 }
    }

    const PARAMS: [f64; 2] = [-1.62, 0.02];

    #[test]
    fn affine_model_reproduces_the_propagated_state_at_the_reference() {
        let d = planar_lander();
        assert!(d.time_varying());
        let nodes = 8;
        let r = reference(nodes);
        let mut disc = Discretizer::new(&d, nodes, FohSettings::default()).unwrap();
        let dd = disc.discretize(&r.x, &r.u, r.sigma, &PARAMS).unwrap();
        let mut pred = [0.0; 5];
        for k in 0..nodes - 1 {
            dd.predict(
                k,
                &r.x[5 * k..5 * k + 5],
                &r.u[2 * k..2 * k + 2],
                &r.u[2 * k + 2..2 * k + 4],
                r.sigma,
                &mut pred,
            );
            let defect = pred
                .iter()
                .zip(dd.x_next(k))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(defect < 1e-10, "interval {k}: defect {defect:e}");
        }
    }

    /// Nonlinear propagation from a perturbed reference against the affine model: the error is
    /// second order in the perturbation size.
    #[test]
    fn affine_model_is_accurate_to_second_order() {
        let d = planar_lander();
        let nodes = 6;
        let r = reference(nodes);
        let mut disc = Discretizer::new(&d, nodes, FohSettings::default()).unwrap();
        let base = disc
            .discretize(&r.x, &r.u, r.sigma, &PARAMS)
            .unwrap()
            .clone();
        let dir_x: Vec<f64> = (0..r.x.len())
            .map(|i| ((i * 7 % 5) as f64 - 2.0) * 0.3)
            .collect();
        let dir_u: Vec<f64> = (0..r.u.len())
            .map(|i| ((i * 3 % 4) as f64 - 1.5) * 0.4)
            .collect();
        let dir_sigma = 0.7;
        let error = |disc: &mut Discretizer, eps: f64| {
            let x: Vec<f64> = r.x.iter().zip(&dir_x).map(|(a, d)| a + eps * d).collect();
            let u: Vec<f64> = r.u.iter().zip(&dir_u).map(|(a, d)| a + eps * d).collect();
            let sigma = r.sigma + eps * dir_sigma;
            let moved = disc.discretize(&x, &u, sigma, &PARAMS).unwrap();
            let mut worst = 0.0f64;
            let mut pred = [0.0; 5];
            for k in 0..nodes - 1 {
                base.predict(
                    k,
                    &x[5 * k..5 * k + 5],
                    &u[2 * k..2 * k + 2],
                    &u[2 * k + 2..2 * k + 4],
                    sigma,
                    &mut pred,
                );
                for (p, q) in pred.iter().zip(moved.x_next(k)) {
                    worst = worst.max((p - q).abs());
                }
            }
            worst
        };
        let e1 = error(&mut disc, 1e-2);
        let e2 = error(&mut disc, 5e-3);
        let ratio = e1 / e2;
        assert!(e1 > 1e-9 && e1 < 1e-2, "e1 = {e1:e}");
        assert!(
            (3.6..4.4).contains(&ratio),
            "ratio {ratio}: not second order"
        );
    }

    #[test]
    fn zoh_and_foh_agree_on_piecewise_constant_controls() {
        let d = planar_lander();
        let nodes = 5;
        let mut r = reference(nodes);
        for k in 0..nodes {
            r.u[2 * k] = 0.3;
            r.u[2 * k + 1] = 3.5;
        }
        let mut foh = Discretizer::new(&d, nodes, FohSettings::default()).unwrap();
        let zoh_settings = FohSettings {
            hold: Hold::ZeroOrder,
            ..FohSettings::default()
        };
        let mut zoh = Discretizer::new(&d, nodes, zoh_settings).unwrap();
        let f = foh.discretize(&r.x, &r.u, r.sigma, &PARAMS).unwrap();
        let z = zoh.discretize(&r.x, &r.u, r.sigma, &PARAMS).unwrap();
        for k in 0..nodes - 1 {
            assert!(close(f.a(k), z.a(k), 1e-12));
            assert!(close(f.x_next(k), z.x_next(k), 1e-12));
            assert!(close(f.s(k), z.s(k), 1e-12));
            assert!(close(f.z(k), z.z(k), 1e-12));
            let bc: Vec<f64> = f.b(k).iter().zip(f.c(k)).map(|(b, c)| b + c).collect();
            assert!(close(&bc, z.b(k), 1e-12));
            assert!(f.c(k).iter().any(|&c| c.abs() > 1e-3), "FOH splits B and C");
        }
    }

    #[test]
    fn sensitivity_to_dilation_matches_finite_differences() {
        let d = planar_lander();
        let nodes = 4;
        let r = reference(nodes);
        let mut disc = Discretizer::new(&d, nodes, FohSettings::default()).unwrap();
        let s = disc
            .discretize(&r.x, &r.u, r.sigma, &PARAMS)
            .unwrap()
            .clone();
        let step = 1e-5;
        let up = disc
            .discretize(&r.x, &r.u, r.sigma + step, &PARAMS)
            .unwrap()
            .clone();
        let down = disc
            .discretize(&r.x, &r.u, r.sigma - step, &PARAMS)
            .unwrap();
        for k in 0..nodes - 1 {
            for i in 0..5 {
                let fd = (up.x_next(k)[i] - down.x_next(k)[i]) / (2.0 * step);
                assert!(
                    (fd - s.s(k)[i]).abs() < 1e-7 * (1.0 + fd.abs()),
                    "{fd} vs {}",
                    s.s(k)[i]
                );
            }
        }
    }

    #[test]
    fn propagation_matches_the_state_part_of_discretization() {
        let d = planar_lander();
        let nodes = 6;
        let r = reference(nodes);
        for hold in [Hold::FirstOrder, Hold::ZeroOrder] {
            let settings = FohSettings {
                hold,
                substeps: 7,
                ..FohSettings::default()
            };
            let mut disc = Discretizer::new(&d, nodes, settings).unwrap();
            let full = disc
                .discretize(&r.x, &r.u, r.sigma, &PARAMS)
                .unwrap()
                .clone();
            let prop = disc.propagate(&r.x, &r.u, r.sigma, &PARAMS).unwrap();
            for k in 0..nodes - 1 {
                assert_eq!(&prop[5 * k..5 * k + 5], full.x_next(k));
            }
        }
    }

    /// Dynamics through the trait: hand-written code and the tape give the same bits.
    #[test]
    fn dynamics_through_the_trait_match_the_tape_bit_for_bit() {
        let nodes = 6;
        let mut by_tape = Discretizer::new(&double_integrator(), nodes, FohSettings::default())
            .expect("tape discretizer");
        let mut by_hand = Discretizer::with_dynamics(
            crate::dynamics::testing::HandDoubleIntegrator,
            nodes,
            FohSettings::default(),
        )
        .expect("hand discretizer");
        let x: Vec<f64> = (0..2 * nodes).map(|i| (0.7 * i as f64).cos()).collect();
        let u: Vec<f64> = (0..nodes).map(|i| 0.2 * i as f64 - 0.4).collect();
        let a = by_tape.discretize(&x, &u, 3.5, &[]).expect("tape").clone();
        let b = by_hand.discretize(&x, &u, 3.5, &[]).expect("hand");
        for k in 0..nodes - 1 {
            assert_eq!(a.a(k), b.a(k));
            assert_eq!(a.b(k), b.b(k));
            assert_eq!(a.c(k), b.c(k));
            assert_eq!(a.s(k), b.s(k));
            assert_eq!(a.z(k), b.z(k));
            assert_eq!(a.x_next(k), b.x_next(k));
        }
        let pa = by_tape.propagate(&x, &u, 3.5, &[]).expect("tape").to_vec();
        assert_eq!(pa, by_hand.propagate(&x, &u, 3.5, &[]).expect("hand"));
    }

    /// ẋ = −λ x: the fast body-rate mode of the Titan parafoil (λ up to 70 /s).
    fn decay() -> DynamicsTape {
        let mut b = TapeBuilder::new(1, 0, 1);
        let x = b.state(0);
        let lambda = b.param(0);
        let rate = b.mul(lambda, x);
        let rate = b.neg(rate);
        b.dynamics(&[rate]).unwrap()
    }

    /// At 50 nodes over 72 s, 10 RK4 steps per interval are unstable for λ = 70 /s (h λ = 10,
    /// past RK4's 2.79) and at λ = 3 /s miss 1e-6 (1.6e-5); the error estimate takes more and
    /// matches the closed forms `A = e^(−λ σ Δτ)` and `S = ∂A/∂σ · x_k = −λ Δτ A x_k` within
    /// twice the tolerance 1e-6 (the Richardson estimate is asymptotic).
    #[test]
    fn stiff_intervals_take_more_substeps_and_stay_accurate() {
        let (nodes, sigma) = (50, 72.0);
        let d = decay();
        let x: Vec<f64> = (0..nodes).map(|k| 1.0 + 0.01 * k as f64).collect();
        let dtau = 1.0 / (nodes - 1) as f64;
        for lambda in [70.0, 3.0] {
            let mut disc = Discretizer::new(&d, nodes, FohSettings::default()).unwrap();
            let r = disc.discretize(&x, &[], sigma, &[lambda]).unwrap().clone();
            let a = (-lambda * sigma * dtau).exp();
            let tol = 2e-6;
            for (k, &x_k) in x[..nodes - 1].iter().enumerate() {
                assert!(
                    r.substeps(k) > 10,
                    "λ {lambda}, interval {k}: {}",
                    r.substeps(k)
                );
                assert!(
                    (r.a(k)[0] - a).abs() <= tol * (1.0 + a),
                    "{} vs {a}",
                    r.a(k)[0]
                );
                let s = -lambda * dtau * a * x_k;
                assert!((r.s(k)[0] - s).abs() <= tol * (1.0 + s.abs()));
                assert!((r.x_next(k)[0] - a * x_k).abs() <= tol * (1.0 + a * x_k));
            }
            let prop = disc.propagate(&x, &[], sigma, &[lambda]).unwrap();
            for (p, x_k) in prop.iter().zip(&x) {
                assert!((p - a * x_k).abs() <= tol * (1.0 + a * x_k));
            }
        }
        let lambda = 70.0;
        // Without the estimate the fixed 10 steps amplify: |R(−10.3)| ≈ 300 per step.
        let fixed = FohSettings {
            tolerance: f64::INFINITY,
            ..FohSettings::default()
        };
        let mut disc = Discretizer::new(&d, nodes, fixed).unwrap();
        let r = disc.discretize(&x, &[], sigma, &[lambda]).unwrap();
        assert!(r.a(0)[0] > 1e10, "{}", r.a(0)[0]);
        // Past the limit: a clear error, not a wrong matrix.
        let capped = FohSettings {
            max_substeps: 40,
            ..FohSettings::default()
        };
        let mut disc = Discretizer::new(&d, nodes, capped).unwrap();
        let err = disc.discretize(&x, &[], sigma, &[lambda]).unwrap_err();
        assert!(
            matches!(
                err,
                FohError::Stiff {
                    interval: 0,
                    substeps: 40,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("40 RK4 substeps"), "{err}");
    }

    /// Where the first count meets the estimate, the result is the fixed-step one bit for bit.
    #[test]
    fn a_smooth_model_keeps_the_fixed_step_bits() {
        let d = planar_lander();
        let nodes = 8;
        let r = reference(nodes);
        let fixed = FohSettings {
            tolerance: f64::INFINITY,
            ..FohSettings::default()
        };
        let mut a = Discretizer::new(&d, nodes, FohSettings::default()).unwrap();
        let mut b = Discretizer::new(&d, nodes, fixed).unwrap();
        let ra = a.discretize(&r.x, &r.u, r.sigma, &PARAMS).unwrap().clone();
        let rb = b.discretize(&r.x, &r.u, r.sigma, &PARAMS).unwrap();
        assert_eq!(&ra, rb);
        assert!((0..nodes - 1).all(|k| ra.substeps(k) == 10));
    }

    /// Threads change who integrates an interval, not how: the result, the error of a failing
    /// interval and the propagation are the serial ones bit for bit.
    #[test]
    fn workers_reproduce_the_serial_discretization_bit_for_bit() {
        let d = planar_lander();
        let nodes = 41;
        let r = reference(nodes);
        let three = FohSettings {
            threads: 3,
            ..FohSettings::default()
        };
        let one = FohSettings {
            threads: 1,
            ..FohSettings::default()
        };
        let mut serial = Discretizer::new(&d, nodes, one).unwrap();
        let mut threaded = Discretizer::new(&d, nodes, three).unwrap();
        assert_eq!(threaded.workers.len(), 2);
        for round in 0..2 {
            // However long the last call took, take the threaded path.
            threaded.discretize_seconds = f64::INFINITY;
            let a = serial
                .discretize(&r.x, &r.u, r.sigma, &PARAMS)
                .unwrap()
                .clone();
            let b = threaded.discretize(&r.x, &r.u, r.sigma, &PARAMS).unwrap();
            assert_eq!(&a, b, "round {round}");
            threaded.propagate_seconds = f64::INFINITY;
            let pa = serial
                .propagate(&r.x, &r.u, r.sigma, &PARAMS)
                .unwrap()
                .to_vec();
            let pb = threaded.propagate(&r.x, &r.u, r.sigma, &PARAMS).unwrap();
            assert_eq!(pa, pb, "round {round}");
        }
        // A failing interval in the second run is reported as the serial loop reports it.
        let (nodes, sigma) = (9, 72.0);
        let x: Vec<f64> = (0..nodes).map(|k| 1.0 + 0.01 * k as f64).collect();
        let capped = |threads| FohSettings {
            max_substeps: 40,
            threads,
            ..FohSettings::default()
        };
        let mut serial = Discretizer::new(&decay(), nodes, capped(1)).unwrap();
        let mut threaded = Discretizer::new(&decay(), nodes, capped(2)).unwrap();
        let lambda = [70.0];
        assert_eq!(
            serial.discretize(&x, &[], sigma, &lambda).unwrap_err(),
            threaded.discretize(&x, &[], sigma, &lambda).unwrap_err()
        );
    }

    /// An interval restarts from its last count, or half of it when the last estimate says
    /// half meets the tolerance; a settled reference then repeats its counts and its bits.
    #[test]
    fn the_next_count_starts_where_the_estimate_says() {
        assert_eq!(next_first_count(160, 0.5, 10), 160);
        assert_eq!(next_first_count(160, 1.0 / 32.0, 10), 80);
        assert_eq!(next_first_count(20, 1e-9, 10), 10);
        assert_eq!(next_first_count(10, 1e-9, 10), 10);
        assert_eq!(next_first_count(0, f64::INFINITY, 10), 10);
        let (nodes, sigma) = (12, 72.0);
        let x: Vec<f64> = (0..nodes).map(|k| 1.0 + 0.01 * k as f64).collect();
        let mut disc = Discretizer::new(&decay(), nodes, FohSettings::default()).unwrap();
        let first = disc.discretize(&x, &[], sigma, &[3.0]).unwrap().clone();
        assert!((0..nodes - 1).all(|k| first.substeps(k) > 10));
        let again = disc.discretize(&x, &[], sigma, &[3.0]).unwrap();
        assert_eq!(&first, again);
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let d = double_integrator();
        assert_eq!(
            Discretizer::new(&d, 1, FohSettings::default()).err(),
            Some(FohError::TooFewNodes(1))
        );
        let mut disc = Discretizer::new(&d, 3, FohSettings::default()).unwrap();
        assert!(matches!(
            disc.discretize(&[0.0; 5], &[0.0; 3], 1.0, &[]),
            Err(FohError::Dimension { .. })
        ));
        let mut b = TapeBuilder::new(1, 0, 0);
        let x = b.state(0);
        let l = b.ln(x);
        let d = b.dynamics(&[l]).unwrap();
        let mut disc = Discretizer::new(&d, 2, FohSettings::default()).unwrap();
        assert_eq!(
            disc.discretize(&[-1.0, 0.0], &[], 1.0, &[]).err(),
            Some(FohError::NonFinite { interval: 0 })
        );
    }
}
