//! The convex SCvx subproblem (Szmuk & Açıkmeşe 2018, Problem 4): built once, refilled every
//! iteration.
//!
//! Variables (scaled, `x_phys = s · x̂`), node-major: `[x̂_k (n_x), û_k (n_u)]` for every node,
//! the dilation σ̂ (free final time), the virtual control ν̂ (n_x per interval; none under affine
//! dynamics at a fixed tf) and its ℓ1 slack, then auxiliaries allocated while emitting (norm
//! epigraphs, buffers of linearized constraints, ℓ1 trust-region slacks).
//!
//! Rows, in emission order: the discrete dynamics
//! `x_{k+1} = A_k x_k + B_k u_k + C_k u_{k+1} + S_k σ + z_k + ν_k` (Szmuk & Açıkmeşe 2018
//! Eq. 21; fixed final time folds `S_k σ` into the constant), `|ν| ≤ ν⁺`, the bounds on σ, every
//! constraint row spec at its nodes, the objective's norm epigraphs, the trust region. Each row
//! (or cone block) is divided by its largest coefficient, fixed when the structure is built.
//!
//! Architecture invariant: `Subproblem::refill` (its `scvx::Subproblem` impl) replays exactly the emission of the build
//! (same triplets in the same order, only values change) and calls `Solver::update`; the
//! structure is never rebuilt inside the loop.

use std::collections::HashMap;
use std::mem::take;

use crate::dynamics::{Dynamics, TapeDynamics};
use crate::foh::{Discretizer, FohError, FohSettings, Hold};
use crate::program::{BlockScale, ConeClass, ProgramBuilder, Replay, RowOrder, RowTag};
use crate::scvx::StepInfo;
use crate::tape::VarLayout;
use crate::{ConeProgram, RowOrigin, Settings, Solution, Solver, TripletBuilder};

use super::formulation::{Ctx, Formulation, ObjectiveSpec, PTerm, CONTEXTS};

/// The virtual control costs at least this many times the objective's gain per unit scaled
/// step, where the objective vanishes on the initial reference (see `Subproblem::new`).
const VIRTUAL_TO_OBJECTIVE: f64 = 0.1;

/// A block of the initial reference whose largest magnitude is at most this is scaled by 1,
/// as a zero block is (see `Subproblem::new`).
const NEGLIGIBLE: f64 = 1e-9;

/// How the step away from the reference is limited.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrustRegion {
    /// `w_Δ Σ_k ‖Δẑ_k‖² + w_σ Δσ̂²` in the cost (Szmuk & Açıkmeşe 2018, soft trust region).
    Quadratic,
    /// `w_Δ Σ |Δẑ| + w_σ |Δσ̂|` (an ℓ1 trust-region cost; stiffer near the solution).
    L1,
    /// `‖Δẑ_k‖ ≤ radius` at every node and `|Δσ̂| ≤ radius`, plus the quadratic σ penalty.
    Hard(f64),
}

/// Weights and limits of the subproblem (scaled units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// w_ν: virtual control and buffers of linearized constraints (ℓ1).
    pub virtual_control: f64,
    /// w_Δ: state and control step.
    pub trust: f64,
    /// w_σ: dilation step.
    pub sigma: f64,
    pub region: TrustRegion,
}

/// Collects one emission pass: the rows through the program builder (emission order, block
/// factors fixed at the build), the objective's own part of q.
#[derive(Debug)]
struct Emitter {
    p: ProgramBuilder,
    /// Objective-only part of q (for reporting the linearized cost).
    q_obj: Vec<(usize, f64)>,
    /// The constant of the linearized objective (same scaling as `q_obj`): the linearized
    /// cost is `q_objᵀ x̂ + obj_const`, comparable with the nonlinear merit.
    obj_const: f64,
    /// The epigraph `t̂ ≥ ‖piece‖` already emitted at a node in this pass: `(piece, node) →
    /// (t̂, σ_b)` (see [`Subproblem::emit_norm`]).
    norms: HashMap<(usize, usize), (usize, f64)>,
    /// Scratch storage of a pass, kept from pass to pass (cleared, never shrunk) so that a
    /// refill allocates nothing once the build has grown it: the entries of the row being
    /// written (`lin`, its `extra` columns, a buffered equality's negated row, the norm heads
    /// it collects), one linearized piece component (`piece`), the rows of one cone
    /// (`cone`), and the norm epigraph heads of a row spec's integral (`heads`).
    scratch: Scratch,
}

/// The emission's temporaries (see [`Emitter::scratch`]); each is taken out of the emitter
/// while in use (`std::mem::take`, no allocation) and put back.
#[derive(Debug, Default)]
struct Scratch {
    lin: Vec<(usize, f64)>,
    extra: Vec<(usize, f64)>,
    neg: Vec<(usize, f64)>,
    norm_heads: Vec<(usize, f64)>,
    piece: Vec<(usize, f64)>,
    cone: ConeRows,
    heads: Vec<(usize, f64)>,
}

/// The rows `v_c = const_c + Σ a x` of a second-order cone, flat: row `c`'s entries are
/// `entries[ends[c − 1] .. ends[c]]` (from 0 for the first), its constant `constants[c]`.
#[derive(Debug, Default)]
struct ConeRows {
    entries: Vec<(usize, f64)>,
    ends: Vec<usize>,
    constants: Vec<f64>,
}

impl ConeRows {
    fn clear(&mut self) {
        self.entries.clear();
        self.ends.clear();
        self.constants.clear();
    }

    /// Closes the row whose entries were pushed since the last one, with its constant.
    fn close_row(&mut self, constant: f64) {
        self.ends.push(self.entries.len());
        self.constants.push(constant);
    }

    fn rows(&self) -> impl Iterator<Item = (&[(usize, f64)], f64)> + '_ {
        let starts = std::iter::once(0).chain(self.ends.iter().copied());
        starts
            .zip(&self.ends)
            .zip(&self.constants)
            .map(|((a, &b), &c)| (&self.entries[a..b], c))
    }
}

impl Default for Emitter {
    fn default() -> Emitter {
        Emitter {
            p: ProgramBuilder::new(RowOrder::Emission, BlockScale::AtBuild),
            q_obj: Vec::new(),
            obj_const: 0.0,
            norms: HashMap::new(),
            scratch: Scratch::default(),
        }
    }
}

impl Emitter {
    fn var(&mut self) -> usize {
        self.p.var()
    }

    /// Adds `v` to the cost of column `j`.
    fn cost(&mut self, j: usize, v: f64) {
        self.p.q_mut()[j] += v;
    }

    /// Adds `v` to the cost of column `j`, as part of the objective.
    fn objective(&mut self, j: usize, v: f64) {
        self.cost(j, v);
        self.q_obj.push((j, v));
    }

    /// `Σ a_j x_j (≤ | =) rhs`; `extra` entries are added after row scaling.
    fn row(
        &mut self,
        cone: ConeClass,
        origin: RowOrigin,
        entries: &[(usize, f64)],
        rhs: f64,
        extra: &[(usize, f64)],
    ) {
        let max = entries.iter().fold(0.0f64, |a, e| a.max(e.1.abs()));
        let s = self.p.block(cone, max);
        self.p.row(origin, rhs * s);
        for &(j, v) in entries {
            self.p.entry(j, v * s);
        }
        for &(j, v) in extra {
            self.p.entry(j, v);
        }
    }

    /// `head ≥ ‖v‖` with `v_c = const_c + Σ a x` and the head an (unscaled) variable `t̂`:
    /// returns the block scale σ_b (so `t_phys = t̂ / σ_b`).
    fn soc(
        &mut self,
        origin: RowOrigin,
        head: Option<usize>,
        head_const: f64,
        v: &ConeRows,
    ) -> f64 {
        let max = v.entries.iter().fold(0.0f64, |a, e| a.max(e.1.abs()));
        let s = self.p.block(ConeClass::SecondOrder, max);
        self.p.row(origin, head_const);
        if let Some(h) = head {
            self.p.entry(h, -1.0);
        }
        for (entries, constant) in v.rows() {
            self.p.row(origin, constant * s);
            for &(j, a) in entries {
                self.p.entry(j, -a * s);
            }
        }
        s
    }
}

/// Cached piece values and Jacobian entries of one node at the reference.
#[derive(Debug, Clone, Default)]
struct NodePieces {
    values: Vec<f64>,
    partials: Vec<f64>,
}

/// Offsets of each piece component in [`NodePieces`].
#[derive(Debug, Clone, Default)]
struct PieceIndex {
    value: Vec<Vec<usize>>,
    partial: Vec<Vec<usize>>,
}

/// The state and control blocks of the model (a vector variable is one block): each block is
/// scaled as one, by its largest magnitude on the initial reference.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Blocks {
    pub states: Vec<VarLayout>,
    pub controls: Vec<VarLayout>,
}

/// The SCvx subproblem of one mission, over the model's dynamics `M` and the pieces' `P`
/// (the tape interpreter in process, generated code in an emitted solver).
pub struct Subproblem<M = TapeDynamics, P = TapeDynamics> {
    pub form: Formulation<P>,
    pub disc: Discretizer<M>,
    pub blocks: Blocks,
    pub n: usize,
    pub m: usize,
    pub nodes: usize,
    /// Mission inputs, flattened (the dynamics tape's params).
    pub params: Vec<f64>,
    piece_params: Vec<f64>,
    pub sx: Vec<f64>,
    pub su: Vec<f64>,
    pub s_sigma: f64,
    /// Reference (physical).
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub sigma: f64,
    cand_x: Vec<f64>,
    cand_u: Vec<f64>,
    cand_sigma: f64,
    /// The subproblem's full step (the line search may take a fraction of it).
    full: (Vec<f64>, Vec<f64>, f64),
    best: (Vec<f64>, Vec<f64>, f64),
    pub weights: Weights,
    pub settings: Settings,
    /// The settings the subproblem was built with (a solve may raise the refinement, see
    /// `solve`; [`Subproblem::restart`] goes back to them).
    initial_settings: Settings,
    obj_scale: f64,
    cache: Vec<NodePieces>,
    index: PieceIndex,
    em: Emitter,
    program: ConeProgram,
    replay: Option<Replay>,
    solver: Option<Solver>,
    /// The last subproblem's solution, solved into in place ([`Solver::solve_into`]).
    solution: Option<Solution>,
    q_obj: Vec<f64>,
    /// The columns of ν (`nu_off..nup_off`) and of its slack ν⁺ (as many, from `nup_off`);
    /// none under affine dynamics at a fixed tf (see `Subproblem::new`).
    nu_off: usize,
    nup_off: usize,
    /// Merit of the reference, after [`crate::Subproblem::accept`].
    pub merit: f64,
    /// (objective, defect) of the reference: merit = objective + w_ν defect.
    merit_parts: (f64, f64),
    /// Clarabel's status of the last subproblem solved (a rejected step's or a probe's too).
    pub last_solver_status: Option<crate::Status>,
    /// Clarabel's status of the solve whose step made the current reference (`None` for the
    /// initial reference): what a report's accuracy is about. `previous_solver_status` is the
    /// previous reference's (restored by `reject`), `best_solver_status` the best iterate's.
    pub reference_solver_status: Option<crate::Status>,
    previous_solver_status: Option<crate::Status>,
    best_solver_status: Option<crate::Status>,
    /// Multiplier of the trust-region weights (the ratio test's schedule).
    trust_scale: f64,
    /// Structural nonzero columns of each row of `A_k` (the transitive closure of `∂f/∂x`'s
    /// pattern: the state-transition matrix of the integrated ODE is exactly zero elsewhere)
    /// and of `B_k`, `C_k` (that closure times `∂f/∂u`'s pattern).
    phi_cols: Vec<Vec<usize>>,
    input_cols: Vec<Vec<usize>>,
}

/// `(closure of I ∪ ∂f/∂x, closure · ∂f/∂u)` as column lists per row.
fn transition_pattern<M: Dynamics>(d: &M) -> (Vec<Vec<usize>>, Vec<Vec<usize>>) {
    let (n, m) = (d.n_x(), d.n_u());
    let (a, b) = (d.a_sparsity(), d.b_sparsity());
    let mut reach = vec![false; n * n];
    for i in 0..n {
        reach[i * n + i] = true;
        for j in 0..n {
            reach[i * n + j] |= a[i * n + j];
        }
    }
    // Warshall's transitive closure.
    for k in 0..n {
        for i in 0..n {
            if reach[i * n + k] {
                for j in 0..n {
                    if reach[k * n + j] {
                        reach[i * n + j] = true;
                    }
                }
            }
        }
    }
    let phi = (0..n)
        .map(|i| (0..n).filter(|&j| reach[i * n + j]).collect())
        .collect();
    let input = (0..n)
        .map(|i| {
            (0..m)
                .filter(|&j| (0..n).any(|k| reach[i * n + k] && b[k * m + j]))
                .collect()
        })
        .collect();
    (phi, input)
}

/// Writes into `scale` the largest magnitude of each block over `vals` (`nodes` rows of
/// `scale.len()`), 1 if below NEGLIGIBLE: the hover's Gauss–Newton leaves a control it does not
/// need at rounding noise, 1e-21 on the gale glide, and a scale of that noise made rows of 1e21
/// that Clarabel could not solve. Entries outside every block keep their value.
fn block_scale(scale: &mut [f64], vals: &[f64], nodes: usize, blocks: &[VarLayout]) {
    let width = scale.len();
    for b in blocks {
        let mut mx = 0.0f64;
        for k in 0..nodes {
            for c in 0..b.len {
                mx = mx.max(vals[k * width + b.offset + c].abs());
            }
        }
        let v = if mx > NEGLIGIBLE && mx.is_finite() {
            mx
        } else {
            1.0
        };
        scale[b.offset..b.offset + b.len].fill(v);
    }
}

/// The origin of a row: its tag and node.
fn at(tag: RowTag, node: usize) -> RowOrigin {
    RowOrigin {
        tag,
        node: node as u32,
    }
}

fn var_x(n: usize, m: usize, k: usize, i: usize) -> usize {
    k * (n + m) + i
}

fn var_u(n: usize, m: usize, k: usize, j: usize) -> usize {
    k * (n + m) + n + j
}

impl<M: Dynamics, P: Dynamics> Subproblem<M, P> {
    /// Builds the structure about the initial reference `(x, u, σ)` (physical, node-major),
    /// with `params` the mission's inputs flattened.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        form: Formulation<P>,
        dynamics: M,
        blocks: Blocks,
        params: Vec<f64>,
        x: Vec<f64>,
        u: Vec<f64>,
        hold: Hold,
        weights: Weights,
        settings: Settings,
    ) -> Result<Subproblem<M, P>, String> {
        let nodes = form.nodes;
        let (phi_cols, input_cols) = transition_pattern(&dynamics);
        let (n, m) = (dynamics.n_x(), dynamics.n_u());
        let disc = Discretizer::with_dynamics(
            dynamics,
            nodes,
            FohSettings {
                hold,
                ..FohSettings::default()
            },
        )
        .map_err(|e| e.to_string())?;
        let mut sx = vec![1.0; n];
        let mut su = vec![1.0; m];
        block_scale(&mut sx, &x, nodes, &blocks.states);
        block_scale(&mut su, &u, nodes, &blocks.controls);
        let mut index = PieceIndex::default();
        let (mut nv, mut np) = (0, 0);
        for per in form.tape.jac.iter() {
            let mut vo = Vec::new();
            let mut po = Vec::new();
            for entries in per.iter() {
                vo.push(nv);
                po.push(np);
                nv += 1;
                np += entries.len();
            }
            index.value.push(vo);
            index.partial.push(po);
        }
        let mut piece_params = params.clone();
        piece_params.extend([form.tf, form.tf / (nodes - 1) as f64]);
        let sigma = form.tf;
        let nu_off = nodes * (n + m) + usize::from(form.free_time);
        // Affine dynamics at a fixed tf discretize exactly whatever the reference (the
        // FOH matrices do not depend on it): the subproblem's dynamics rows are the model's,
        // and a virtual control could only buy violations of them (Mao, Szmuk & Açıkmeşe
        // 2016 add ν against the linearization's artificial infeasibility, which this has
        // none of).
        let nu_len = if form.dynamics_affine && !form.free_time {
            0
        } else {
            (nodes - 1) * n
        };
        let mut sp = Subproblem {
            disc,
            blocks,
            n,
            m,
            nodes,
            params,
            piece_params,
            sx,
            su,
            s_sigma: sigma,
            cand_x: x.clone(),
            cand_u: u.clone(),
            cand_sigma: sigma,
            full: (x.clone(), u.clone(), sigma),
            best: (x.clone(), u.clone(), sigma),
            x,
            u,
            sigma,
            weights,
            initial_settings: settings.clone(),
            settings,
            obj_scale: 1.0,
            cache: vec![
                NodePieces {
                    values: vec![0.0; nv],
                    partials: vec![0.0; np],
                };
                nodes
            ],
            index,
            em: Emitter::default(),
            program: ConeProgram::default(),
            replay: None,
            solver: None,
            solution: None,
            q_obj: Vec::new(),
            nu_off,
            nup_off: nu_off + nu_len,
            merit: f64::INFINITY,
            merit_parts: (f64::INFINITY, f64::INFINITY),
            last_solver_status: None,
            reference_solver_status: None,
            previous_solver_status: None,
            best_solver_status: None,
            trust_scale: 1.0,
            phi_cols,
            input_cols,
            form,
        };
        sp.eval_pieces();
        sp.disc
            .discretize(&sp.x, &sp.u, sp.sigma, &sp.params)
            .map_err(|e| format!("discretizing the initial reference: {e}"))?;
        sp.build()?;
        sp.scale_objective()?;
        Ok(sp)
    }

    /// Starts the subproblem again about a new initial reference `(x, u, σ)` at the inputs
    /// `params` (the lengths of the build's), keeping its structure: the program then holds,
    /// bit for bit, what [`Subproblem::new`] would build about that reference — the variable
    /// scales, the rows' block factors and the objective's scale are fixed again from it, the
    /// discretizer starts afresh, the settings and the trust-region weights are the build's —
    /// written in place into the storage of the build (the pattern, the cones, the emission's
    /// buffers, the discretizer's workspaces).
    ///
    /// Clarabel's solver is kept too, its equilibration fixed again from the restarted
    /// program ([`Solver::reequilibrate`]: what a setup on it fixes, bit for bit) rather than
    /// kept from the data it was set up with: a data update reapplies the setup's Ruiz
    /// scaling, so a solver merely updated from other inputs solves every subproblem of the
    /// loop in other scaled coordinates, and the SCvx answer moves by more than the
    /// equivalence harness's tolerance (the 6-DoF Planar at a draw ±20 % from the file's
    /// inputs: tf by 1.6e-7 relative, against 1e-8). Its settings go back to the build's
    /// with the subproblem's. Within the loop the solver is updated in place, as in
    /// [`Subproblem::new`]'s.
    pub fn restart(
        &mut self,
        params: &[f64],
        x: &[f64],
        u: &[f64],
        sigma: f64,
    ) -> Result<(), String> {
        let (n, m, nodes) = (self.n, self.m, self.nodes);
        if params.len() != self.params.len() || x.len() != nodes * n || u.len() != nodes * m {
            return Err(format!(
                "internal: a restart with {} inputs, {} state and {} control entries; the \
                 subproblem has {}, {} and {}",
                params.len(),
                x.len(),
                u.len(),
                self.params.len(),
                nodes * n,
                nodes * m
            ));
        }
        self.params.copy_from_slice(params);
        self.piece_params[..params.len()].copy_from_slice(params);
        for (mine, theirs) in [(&mut self.x, x), (&mut self.cand_x, x)] {
            mine.copy_from_slice(theirs);
        }
        for (mine, theirs) in [(&mut self.u, u), (&mut self.cand_u, u)] {
            mine.copy_from_slice(theirs);
        }
        for kept in [&mut self.full, &mut self.best] {
            kept.0.copy_from_slice(x);
            kept.1.copy_from_slice(u);
            kept.2 = sigma;
        }
        self.sigma = sigma;
        self.cand_sigma = sigma;
        self.s_sigma = sigma;
        self.form.tf = sigma;
        block_scale(&mut self.sx, x, nodes, &self.blocks.states);
        block_scale(&mut self.su, u, nodes, &self.blocks.controls);
        // The solver holds the subproblem's settings (a solve may have raised them).
        let settings_changed = self.settings != self.initial_settings;
        self.settings.clone_from(&self.initial_settings);
        self.merit = f64::INFINITY;
        self.merit_parts = (f64::INFINITY, f64::INFINITY);
        self.last_solver_status = None;
        self.reference_solver_status = None;
        self.previous_solver_status = None;
        self.best_solver_status = None;
        crate::Subproblem::set_trust_scale(self, 1.0);
        self.obj_scale = 1.0;
        self.disc.forget();
        self.eval_pieces();
        self.disc
            .discretize(&self.x, &self.u, self.sigma, &self.params)
            .map_err(|e| format!("discretizing the initial reference: {e}"))?;
        // The emission a build would make (its block factors fixed again), at objective scale 1.
        self.em.p.refix_factors();
        self.write_program()?;
        // Equilibrated where `build` sets it up: on the program at objective scale 1.
        let solver = self.solver.as_mut().ok_or("internal: no solver")?;
        if settings_changed {
            solver
                .update_settings(&self.settings)
                .map_err(|e| e.to_string())?;
        }
        solver
            .reequilibrate(&self.program)
            .map_err(|e| e.to_string())?;
        self.scale_objective()
    }

    /// Writes the rows about the current reference into the kept structure, and the
    /// objective (a restart and every refill).
    fn write_program(&mut self) -> Result<(), String> {
        self.emit();
        let replay = self.replay.as_ref().ok_or("internal: no structure")?;
        self.em
            .p
            .refill(replay, &mut self.program)
            .map_err(|e| format!("internal: the subproblem's structure changed: {e}"))?;
        self.objective_vector();
        Ok(())
    }

    /// Fixes the objective's scale from the program emitted at scale 1 and writes the program
    /// again at it (the end of a build and of a restart).
    fn scale_objective(&mut self) -> Result<(), String> {
        let sp = self;
        // The objective is divided by its value on the initial reference, so that w_ν and
        // the trust weights mean the same on every mission. Where the objective vanishes on
        // that reference (fuel on a constant-mass guess) it stays unscaled, except that a unit
        // scaled step must not gain more than w_ν / 10 of it (Σ|∂J/∂ẑ|, the built objective
        // vector at scale 1): else the virtual control is cheaper than the objective and the
        // subproblem buys fuel with it (a 15 t lander: ∂J/∂m̂ = 15000 > w_ν = 1e4).
        let j = sp.objective_value().abs();
        let sensitivity: f64 = sp.q_obj.iter().map(|q| q.abs()).sum();
        sp.obj_scale = if j > 1e-9 && j.is_finite() {
            j
        } else if sensitivity.is_finite() {
            (sensitivity / (VIRTUAL_TO_OBJECTIVE * sp.weights.virtual_control)).max(1.0)
        } else {
            1.0
        };
        // The built q has the objective at scale 1 (the scale is measured on it): write the
        // program again at its scale, so that the program a caller reads is the one solved.
        crate::Subproblem::refill(sp)
    }

    /// Evaluates every piece at every node of the reference.
    fn eval_pieces(&mut self) {
        let (n, m, k_last) = (self.n, self.m, self.nodes - 1);
        self.piece_params[self.params.len()] = self.sigma;
        self.piece_params[self.params.len() + 1] = self.sigma / k_last as f64;
        for k in 0..self.nodes {
            let nodes_of = [k, (k + 1).min(k_last), k_last, 0];
            let xs: [&[f64]; CONTEXTS] = nodes_of.map(|j| &self.x[j * n..(j + 1) * n]);
            let us: [&[f64]; CONTEXTS] = nodes_of.map(|j| &self.u[j * m..(j + 1) * m]);
            let t = self.sigma * k as f64 / k_last as f64;
            self.form.tape.eval(xs, us, &self.piece_params, t);
            let cache = &mut self.cache[k];
            for (i, per) in self.form.tape.jac.iter().enumerate() {
                for (c, entries) in per.iter().enumerate() {
                    cache.values[self.index.value[i][c]] = self.form.tape.value(i, c);
                    let po = self.index.partial[i][c];
                    for (e, &(_, ctrl, _, col)) in entries.iter().enumerate() {
                        cache.partials[po + e] = self.form.tape.partial(ctrl, col);
                    }
                }
            }
        }
    }

    fn node_of(&self, ctx: Ctx, k: usize) -> usize {
        let last = self.nodes - 1;
        match ctx {
            Ctx::Cur => k,
            Ctx::Next => (k + 1).min(last),
            Ctx::Final => last,
            Ctx::Init => 0,
        }
    }

    /// Linearization of component `c` of piece `p` at node `k`, in scaled variables:
    /// `(entries, constant)` with `value ≈ constant + Σ a x̂`.
    fn linear_piece(&self, p: usize, c: usize, k: usize, out: &mut Vec<(usize, f64)>) -> f64 {
        let (n, m) = (self.n, self.m);
        let c = c.min(self.form.tape.len(p).saturating_sub(1));
        let cache = &self.cache[k];
        let mut constant = cache.values[self.index.value[p][c]];
        let po = self.index.partial[p][c];
        for (e, &(ctx, ctrl, idx, _)) in self.form.tape.jac[p][c].iter().enumerate() {
            let d = cache.partials[po + e];
            let node = self.node_of(ctx, k);
            if ctrl {
                constant -= d * self.u[node * m + idx];
                out.push((var_u(n, m, node, idx), d * self.su[idx]));
            } else {
                constant -= d * self.x[node * n + idx];
                out.push((var_x(n, m, node, idx), d * self.sx[idx]));
            }
        }
        constant
    }

    /// The user's objective (times its sign) at the reference, from the piece cache.
    pub fn objective_value(&self) -> f64 {
        self.stage_value(&self.form.objective)
    }

    /// A stage's objective (times its sign) at the reference, from the piece cache.
    pub fn stage_value(&self, f: &ObjectiveSpec) -> f64 {
        let mut j = f.sigma * self.sigma;
        for t in &f.endpoint {
            j += t.coef * self.term_value(t, 0, 0);
        }
        j + self.integral_value(&f.integral, 0)
    }

    /// Component `r` of a term (`‖piece‖` for a norm) at node `k` of the reference.
    fn term_value(&self, t: &PTerm, r: usize, k: usize) -> f64 {
        let len = self.form.tape.len(t.piece);
        let vals = &self.cache[k].values;
        if t.norm {
            (0..len)
                .map(|c| vals[self.index.value[t.piece][c]].powi(2))
                .sum::<f64>()
                .sqrt()
        } else {
            vals[self.index.value[t.piece][r.min(len.saturating_sub(1))]]
        }
    }

    /// Trapezoid weight of node `k` divided by σ: `∫ g dt ≈ σ Σ_k W_k g_k`.
    fn trapezoid(&self, k: usize) -> f64 {
        let last = self.nodes - 1;
        let w = 1.0 / last as f64;
        if k == 0 || k == last {
            0.5 * w
        } else {
            w
        }
    }

    /// `∫ Σ coef · term dt` (component `r`) on the reference.
    pub fn integral_value(&self, terms: &[PTerm], r: usize) -> f64 {
        let mut j = 0.0;
        for t in terms {
            for k in 0..self.nodes {
                j += t.coef * self.sigma * self.trapezoid(k) * self.term_value(t, r, k);
            }
        }
        j
    }

    /// The epigraph `t̂ ≥ ‖v‖` of every norm integrand at every node, into `heads`: term
    /// after term, `nodes` entries `(t̂, σ_b)` per norm term (none for a linearized term).
    fn emit_integral_heads(
        &self,
        em: &mut Emitter,
        terms: &[PTerm],
        origin: RowOrigin,
        heads: &mut Vec<(usize, f64)>,
    ) {
        heads.clear();
        for t in terms.iter().filter(|t| t.norm) {
            for k in 0..self.nodes {
                let head = self.emit_norm(em, t.piece, k, origin);
                heads.push(head);
            }
        }
    }

    /// Adds `σ ∫ Σ coef · g dt ≈ σ Σ_k W_k coef g_k` (component `r`) to a row as `lin · x̂ +
    /// constant`. Fixed time: exact in the `g_k` (cones through `heads`, laid out as
    /// [`Subproblem::emit_integral_heads`] writes them; other terms linearized, through the
    /// scratch `piece`). Free time: the product of σ and the sum linearized about the reference
    /// (first-order Taylor, as every nonconvex term in Mao, Szmuk & Açıkmeşe 2016):
    /// `σ̄ Σ W_k coef g_k + (σ − σ̄) Σ W_k coef ḡ_k`.
    fn add_integral(
        &self,
        terms: &[PTerm],
        heads: &[(usize, f64)],
        r: usize,
        lin: &mut Vec<(usize, f64)>,
        constant: &mut f64,
        piece: &mut Vec<(usize, f64)>,
    ) {
        let mut heads = heads.chunks(self.nodes);
        for t in terms {
            let w = |k: usize| t.coef * self.sigma * self.trapezoid(k);
            if t.norm {
                for (k, &(head, sb)) in heads.next().unwrap_or(&[]).iter().enumerate() {
                    lin.push((head, w(k) / sb));
                }
            } else {
                for k in 0..self.nodes {
                    piece.clear();
                    *constant += w(k) * self.linear_piece(t.piece, r, k, piece);
                    lin.extend(piece.iter().map(|&(j, a)| (j, a * w(k))));
                }
            }
        }
        if self.form.free_time && !terms.is_empty() {
            let sum = self.integral_value(terms, r) / self.sigma;
            let sig = self.sigma_column();
            lin.push((sig, sum * self.s_sigma));
            *constant -= sum * self.sigma;
        }
    }

    /// The column of σ̂, after the node-major states and controls.
    fn sigma_column(&self) -> usize {
        self.nodes * (self.n + self.m)
    }

    fn emit(&mut self) {
        let mut em = std::mem::take(&mut self.em);
        // Columns after ν and its slack ν⁺ (as many as ν: none without virtual control).
        em.p.start(self.nup_off + (self.nup_off - self.nu_off));
        em.q_obj.clear();
        em.obj_const = 0.0;
        em.norms.clear();
        // In emission order (the module docs); refill replays it exactly.
        self.emit_dynamics(&mut em);
        self.emit_virtual_control(&mut em);
        self.emit_time_bounds(&mut em);
        self.emit_constraints(&mut em);
        self.emit_stage_bounds(&mut em);
        self.emit_objective(&mut em);
        self.emit_trust_region(&mut em);
        self.em = em;
    }

    /// The discrete dynamics `x_{k+1} = A_k x_k + B_k u_k + C_k u_{k+1} + S_k σ + z_k + ν_k`
    /// (Szmuk & Açıkmeşe 2018 Eq. 21), one row per state and interval.
    fn emit_dynamics(&self, em: &mut Emitter) {
        let (n, m, kn) = (self.n, self.m, self.nodes);
        let free = self.form.free_time;
        let sig = self.sigma_column();
        let hold = self.disc.settings().hold;
        let dd = self.disc.result();
        let mut entries = std::mem::take(&mut em.scratch.lin);
        for k in 0..kn - 1 {
            let (a, b, c, s, z) = (dd.a(k), dd.b(k), dd.c(k), dd.s(k), dd.z(k));
            for i in 0..n {
                entries.clear();
                entries.push((var_x(n, m, k + 1, i), self.sx[i]));
                for &j in &self.phi_cols[i] {
                    entries.push((var_x(n, m, k, j), -a[i * n + j] * self.sx[j]));
                }
                for &j in &self.input_cols[i] {
                    entries.push((var_u(n, m, k, j), -b[i * m + j] * self.su[j]));
                    if hold == Hold::FirstOrder {
                        entries.push((var_u(n, m, k + 1, j), -c[i * m + j] * self.su[j]));
                    }
                }
                let rhs = if free {
                    entries.push((sig, -s[i] * self.s_sigma));
                    z[i]
                } else {
                    s[i] * self.sigma + z[i]
                };
                if self.nup_off > self.nu_off {
                    entries.push((self.nu_off + k * n + i, -self.sx[i]));
                }
                em.row(
                    ConeClass::Zero,
                    at(RowTag::Dynamics(None), k),
                    &entries,
                    rhs,
                    &[],
                );
            }
        }
        em.scratch.lin = entries;
    }

    /// `|ν| ≤ ν⁺`, with the cost `w_ν Σ ν⁺`.
    fn emit_virtual_control(&self, em: &mut Emitter) {
        let (n, kn) = (self.n, self.nodes);
        let wv = self.weights.virtual_control;
        if self.nup_off == self.nu_off {
            return; // affine dynamics at a fixed tf: no virtual control (`Subproblem::new`)
        }
        for k in 0..kn - 1 {
            for i in 0..n {
                let (nu, nup) = (self.nu_off + k * n + i, self.nup_off + k * n + i);
                em.row(
                    ConeClass::Nonneg,
                    at(RowTag::VirtualControl, k),
                    &[],
                    0.0,
                    &[(nu, 1.0), (nup, -1.0)],
                );
                em.row(
                    ConeClass::Nonneg,
                    at(RowTag::VirtualControl, k),
                    &[],
                    0.0,
                    &[(nu, -1.0), (nup, -1.0)],
                );
                em.cost(nup, wv);
            }
        }
    }

    /// The bounds on σ (free final time).
    fn emit_time_bounds(&self, em: &mut Emitter) {
        let free = self.form.free_time;
        let sig = self.sigma_column();
        if free {
            let (lo, hi) = self
                .form
                .tf_bounds
                .unwrap_or((1e-3 * self.form.tf, f64::INFINITY));
            let no = RowOrigin::NO_NODE as usize;
            em.row(
                ConeClass::Nonneg,
                at(RowTag::FinalTime, no),
                &[(sig, -self.s_sigma)],
                -lo,
                &[],
            );
            if hi.is_finite() {
                em.row(
                    ConeClass::Nonneg,
                    at(RowTag::FinalTime, no),
                    &[(sig, self.s_sigma)],
                    hi,
                    &[],
                );
            }
        }
    }

    /// Every constraint row spec at its nodes: exact rows as written, linearized ones with a
    /// penalized buffer.
    fn emit_constraints(&self, em: &mut Emitter) {
        let free = self.form.free_time;
        let wv = self.weights.virtual_control;
        let sc = &mut em.scratch;
        let (mut lin, mut extra, mut neg) =
            (take(&mut sc.lin), take(&mut sc.extra), take(&mut sc.neg));
        let (mut norm_heads, mut piece, mut heads) = (
            take(&mut sc.norm_heads),
            take(&mut sc.piece),
            take(&mut sc.heads),
        );
        for spec in &self.form.rows {
            let tag = RowTag::Constraint(spec.constraint);
            let no = RowOrigin::NO_NODE as usize;
            self.emit_integral_heads(em, &spec.integral, at(tag, no), &mut heads);
            // The dilated integral is linearized in σ: a buffer, as for linearized rows.
            let buffered = !spec.exact || (free && !spec.integral.is_empty());
            for &k in &spec.nodes {
                for r in 0..spec.rows {
                    lin.clear();
                    extra.clear();
                    norm_heads.clear();
                    let mut constant = 0.0;
                    for t in &spec.terms {
                        if t.norm {
                            let (head, sb) = self.emit_norm(em, t.piece, k, at(tag, k));
                            norm_heads.push((head, t.coef / sb));
                        } else {
                            piece.clear();
                            let c0 = self.linear_piece(t.piece, r, k, &mut piece);
                            constant += t.coef * c0;
                            lin.extend(piece.iter().map(|&(j, a)| (j, a * t.coef)));
                        }
                    }
                    // Norm heads are physical units / σ_b: scale them with the row.
                    lin.extend(norm_heads.iter().copied());
                    self.add_integral(
                        &spec.integral,
                        &heads,
                        r,
                        &mut lin,
                        &mut constant,
                        &mut piece,
                    );
                    if !buffered {
                        let cone = if spec.eq {
                            ConeClass::Zero
                        } else {
                            ConeClass::Nonneg
                        };
                        em.row(cone, at(tag, k), &lin, -constant, &extra);
                    } else {
                        let buffer = em.var();
                        extra.push((buffer, -1.0));
                        em.row(ConeClass::Nonneg, at(tag, k), &lin, -constant, &extra);
                        if spec.eq {
                            neg.clear();
                            neg.extend(lin.iter().map(|&(j, a)| (j, -a)));
                            em.row(ConeClass::Nonneg, at(tag, k), &neg, constant, &extra);
                        }
                        em.row(ConeClass::Nonneg, at(tag, k), &[], 0.0, &[(buffer, -1.0)]);
                        em.cost(buffer, wv);
                    }
                }
            }
        }
        let sc = &mut em.scratch;
        (sc.lin, sc.extra, sc.neg) = (lin, extra, neg);
        (sc.norm_heads, sc.piece, sc.heads) = (norm_heads, piece, heads);
    }

    /// Earlier lexicographic stages: `objective_j ≤ bound_j` (cones kept, the dilated integral
    /// linearized in σ with a buffer).
    fn emit_stage_bounds(&self, em: &mut Emitter) {
        let free = self.form.free_time;
        let sig = self.sigma_column();
        let wv = self.weights.virtual_control;
        let sc = &mut em.scratch;
        let (mut lin, mut piece, mut heads) =
            (take(&mut sc.lin), take(&mut sc.piece), take(&mut sc.heads));
        for b in &self.form.stage_bounds {
            let spec = &b.objective;
            let origin = at(RowTag::StageBound(b.stage), RowOrigin::NO_NODE as usize);
            lin.clear();
            let mut constant = -b.bound;
            if free {
                lin.push((sig, spec.sigma * self.s_sigma));
            } else {
                constant += spec.sigma * self.sigma;
            }
            for t in &spec.endpoint {
                if t.norm {
                    let (head, sb) = self.emit_norm(em, t.piece, 0, origin);
                    lin.push((head, t.coef / sb));
                } else {
                    piece.clear();
                    constant += t.coef * self.linear_piece(t.piece, 0, 0, &mut piece);
                    lin.extend(piece.iter().map(|&(j, a)| (j, a * t.coef)));
                }
            }
            self.emit_integral_heads(em, &spec.integral, origin, &mut heads);
            self.add_integral(
                &spec.integral,
                &heads,
                0,
                &mut lin,
                &mut constant,
                &mut piece,
            );
            if free && !spec.integral.is_empty() {
                let buffer = em.var();
                em.row(
                    ConeClass::Nonneg,
                    origin,
                    &lin,
                    -constant,
                    &[(buffer, -1.0)],
                );
                em.row(ConeClass::Nonneg, origin, &[], 0.0, &[(buffer, -1.0)]);
                em.cost(buffer, wv);
            } else {
                em.row(ConeClass::Nonneg, origin, &lin, -constant, &[]);
            }
        }
        let sc = &mut em.scratch;
        (sc.lin, sc.piece, sc.heads) = (lin, piece, heads);
    }

    /// The objective: its norm epigraphs and linear terms in `q`, scaled by the objective scale.
    fn emit_objective(&self, em: &mut Emitter) {
        let kn = self.nodes;
        let free = self.form.free_time;
        let sig = self.sigma_column();
        let obj = &self.form.objective;
        let os = 1.0 / self.obj_scale;
        // The stage being solved: every earlier one is a stage bound.
        let tag = RowTag::Objective(self.form.stage_bounds.len());
        if free && obj.sigma != 0.0 {
            em.objective(sig, obj.sigma * self.s_sigma * os);
        }
        let last = kn - 1;
        let dt = self.sigma / last as f64;
        // The endpoint terms at node 0, then each integral's at every node (trapezoid weights).
        let endpoint = obj.endpoint.iter().map(|t| (*t, 0, t.coef));
        let integral = obj.integral.iter().flat_map(|t| {
            (0..kn).map(move |k| {
                let w = if k == 0 || k == last { 0.5 * dt } else { dt };
                (*t, k, t.coef * w)
            })
        });
        let mut piece = take(&mut em.scratch.piece);
        for (t, k, coef) in endpoint.chain(integral) {
            if t.norm {
                let (head, sb) = self.emit_norm(em, t.piece, k, at(tag, k));
                em.objective(head, coef / sb * os);
            } else {
                piece.clear();
                em.obj_const += self.linear_piece(t.piece, 0, k, &mut piece) * coef * os;
                for &(j, a) in &piece {
                    em.objective(j, a * coef * os);
                }
            }
        }
        em.scratch.piece = piece;
        // Free final time: the integrals are σ Σ W_k g_k, the product linearized about the
        // reference (σ̄ Σ W_k g_k above, plus (σ − σ̄) Σ W_k ḡ_k).
        if free && !obj.integral.is_empty() {
            let sum = self.integral_value(&obj.integral, 0) / self.sigma;
            em.objective(sig, sum * self.s_sigma * os);
            em.obj_const -= sum * self.sigma * os;
        }
    }

    /// The trust region about the reference (a penalty, ℓ1 slacks, or a hard radius per node).
    fn emit_trust_region(&self, em: &mut Emitter) {
        let (n, m, kn) = (self.n, self.m, self.nodes);
        let free = self.form.free_time;
        let sig = self.sigma_column();
        let (wd, ws) = (
            self.weights.trust * self.trust_scale,
            self.weights.sigma * self.trust_scale,
        );
        let sig_ref = self.sigma / self.s_sigma;
        let zref = |k: usize, i: usize| -> f64 {
            if i < n {
                self.x[k * n + i] / self.sx[i]
            } else {
                self.u[k * m + i - n] / self.su[i - n]
            }
        };
        match self.weights.region {
            TrustRegion::Quadratic | TrustRegion::Hard(_) => {
                if let TrustRegion::Hard(radius) = self.weights.region {
                    let mut v = take(&mut em.scratch.cone);
                    for k in 0..kn {
                        v.clear();
                        for i in 0..n + m {
                            v.entries.push((k * (n + m) + i, 1.0));
                            v.close_row(-zref(k, i));
                        }
                        // Unit coefficients: the block scale is 1.
                        em.soc(at(RowTag::TrustRegion, k), None, radius, &v);
                    }
                    em.scratch.cone = v;
                } else {
                    for k in 0..kn {
                        for i in 0..n + m {
                            em.cost(k * (n + m) + i, -2.0 * wd * zref(k, i));
                        }
                    }
                }
                if free {
                    em.cost(sig, -2.0 * ws * sig_ref);
                }
            }
            TrustRegion::L1 => {
                let no = RowOrigin::NO_NODE as usize;
                for k in 0..kn {
                    for i in 0..n + m {
                        let d = em.var();
                        let j = k * (n + m) + i;
                        let z = zref(k, i);
                        em.row(
                            ConeClass::Nonneg,
                            at(RowTag::TrustRegion, k),
                            &[],
                            z,
                            &[(j, 1.0), (d, -1.0)],
                        );
                        em.row(
                            ConeClass::Nonneg,
                            at(RowTag::TrustRegion, k),
                            &[],
                            -z,
                            &[(j, -1.0), (d, -1.0)],
                        );
                        em.cost(d, wd);
                    }
                }
                if free {
                    let d = em.var();
                    em.row(
                        ConeClass::Nonneg,
                        at(RowTag::TrustRegion, no),
                        &[],
                        sig_ref,
                        &[(sig, 1.0), (d, -1.0)],
                    );
                    em.row(
                        ConeClass::Nonneg,
                        at(RowTag::TrustRegion, no),
                        &[],
                        -sig_ref,
                        &[(sig, -1.0), (d, -1.0)],
                    );
                    em.cost(d, ws);
                }
            }
        }
    }

    /// Emits `t ≥ ‖v‖` for piece `p` (affine) at node `k`; returns `(t̂, σ_b)`. A norm that
    /// several terms use at the same node (the objective's `∫‖a‖` and a bound `‖a‖ ≤ c`) gets
    /// one cone, tagged by its first use: every head enters its rows with a nonnegative
    /// coefficient on the `≤` side or the minimized cost (the formulation linearizes any other
    /// use), so `t = ‖v‖` is optimal for all of them at once and the shared epigraph is exact.
    /// CVXPY's canonicalization shares them too; a cone fewer per node saves the interior-point
    /// method iterations (docs/performance.md, "Kinematic parafoil: the subproblem against
    /// CVXPY's").
    fn emit_norm(&self, em: &mut Emitter, p: usize, k: usize, origin: RowOrigin) -> (usize, f64) {
        if let Some(&shared) = em.norms.get(&(p, k)) {
            return shared;
        }
        let head = em.var();
        let len = self.form.tape.len(p);
        let mut v = take(&mut em.scratch.cone);
        v.clear();
        for c in 0..len {
            let c0 = self.linear_piece(p, c, k, &mut v.entries);
            v.close_row(c0);
        }
        let sb = em.soc(origin, Some(head), 0.0, &v);
        em.scratch.cone = v;
        em.norms.insert((p, k), (head, sb));
        (head, sb)
    }

    /// The objective's part of q as a vector (in `q_obj`).
    fn objective_vector(&mut self) {
        self.q_obj.clear();
        self.q_obj.resize(self.em.p.columns(), 0.0);
        for &(j, v) in &self.em.q_obj {
            self.q_obj[j] += v;
        }
    }

    /// The first emission: fixes the structure and sets up Clarabel.
    fn build(&mut self) -> Result<(), String> {
        self.emit();
        let (mut program, replay) = self.em.p.build().map_err(|e| e.to_string())?;
        let nvar = program.n;
        // P: diagonal trust-region weights (explicit entries for every x̂, û, σ̂).
        let mut pb = TripletBuilder::new(nvar, nvar);
        let (n, m, kn) = (self.n, self.m, self.nodes);
        let quadratic = self.weights.region == TrustRegion::Quadratic;
        for j in 0..kn * (n + m) {
            pb.push(
                j,
                j,
                if quadratic {
                    2.0 * self.weights.trust
                } else {
                    0.0
                },
            );
        }
        if self.form.free_time {
            let w = if self.weights.region == TrustRegion::L1 {
                0.0
            } else {
                2.0 * self.weights.sigma
            };
            pb.push(kn * (n + m), kn * (n + m), w);
        }
        program.p = pb.build().map_err(|e| e.to_string())?.0;
        self.objective_vector();
        self.program = program;
        self.replay = Some(replay);
        self.solver = Some(Solver::new(&self.program, &self.settings).map_err(|e| e.to_string())?);
        Ok(())
    }

    /// Program dimensions (variables, rows) and the number of A entries.
    pub fn size(&self) -> (usize, usize, usize) {
        (self.program.n, self.program.a.m, self.program.a.nzval.len())
    }

    pub fn program(&self) -> &ConeProgram {
        &self.program
    }

    /// The Clarabel solver the loop updates and solves (`None` before the build): for
    /// measuring against a bare solve of the current subproblem, the floor of an iteration
    /// (runtime/tests/successive_alloc.rs). Updating it with another program, or changing
    /// its settings, desynchronizes it from [`Subproblem::program`].
    pub fn solver_mut(&mut self) -> Option<&mut Solver> {
        self.solver.as_mut()
    }

    /// The reference's scaled ℓ1 true defect `Σ |x_{k+1} − φ(x_k, u)| / s_x` (propagated in
    /// the discretizer's kept workspace: no allocation).
    fn defect_l1(&mut self) -> Result<f64, FohError> {
        let n = self.n;
        let x = &self.x;
        let prop = self.disc.propagate(x, &self.u, self.sigma, &self.params)?;
        let mut d = 0.0;
        for k in 0..self.nodes - 1 {
            for i in 0..n {
                d += (prop[k * n + i] - x[(k + 1) * n + i]).abs() / self.sx[i];
            }
        }
        Ok(d)
    }

    /// The merit of the current reference (objective + w_ν · scaled ℓ1 true defect).
    fn merit_of_reference(&mut self) -> Result<f64, FohError> {
        let defect = self.defect_l1()?;
        let objective = self.objective_value() / self.obj_scale;
        self.merit_parts = (objective, defect);
        self.merit = objective + self.weights.virtual_control * defect;
        Ok(self.merit)
    }

    /// The merit of a candidate (after `accept` or `shorten`): a step whose propagation
    /// diverges (NaN or ∞, or stiffer than the substep limit) has merit +∞, so the loop
    /// shortens or rejects it like a step that worsens the merit, instead of ending.
    fn candidate_merit(&mut self) -> Result<f64, String> {
        match self.merit_of_reference() {
            Err(FohError::NonFinite { .. } | FohError::Stiff { .. }) => {
                self.merit_parts = (self.objective_value() / self.obj_scale, f64::INFINITY);
                self.merit = f64::INFINITY;
                Ok(self.merit)
            }
            other => other.map_err(|e| e.to_string()),
        }
    }

    /// The reference's largest node defect `‖x_{k+1} − φ(x_k, u)‖∞` (physical).
    pub fn max_defect(&mut self) -> Result<f64, String> {
        let n = self.n;
        let x = &self.x;
        let prop = self
            .disc
            .propagate(x, &self.u, self.sigma, &self.params)
            .map_err(|e| e.to_string())?;
        let mut d = 0.0f64;
        for k in 0..self.nodes - 1 {
            for i in 0..n {
                d = d.max((prop[k * n + i] - x[(k + 1) * n + i]).abs());
            }
        }
        Ok(d)
    }

    /// The subproblem without its virtual control is the mission's own problem at the nodes:
    /// the dynamics are affine (their FOH discretization is the model's, whatever the
    /// reference), tf is fixed (a free tf multiplies the dynamics by σ, a bilinear term),
    /// every constraint is kept exactly (convex: no linearization, no buffer), there is no
    /// earlier stage's bound, and the trust region is a penalty, not a bound.
    pub fn linearization_is_exact(&self) -> bool {
        self.form.dynamics_affine
            && !self.form.free_time
            && self.form.stage_bounds.is_empty()
            && self.form.rows.iter().all(|r| r.exact)
            && !matches!(self.weights.region, TrustRegion::Hard(_))
    }

    /// Phase 1 of a subproblem whose linearization is exact
    /// ([`Subproblem::linearization_is_exact`]): the subproblem with the virtual control
    /// taken out of the dynamics rows, no objective and no trust-region penalty. `Some` with
    /// the program and a certificate of the conflicting rows when the program is primal
    /// infeasible and Clarabel's certificate, checked without trusting the solver ([`crate::check_farkas`]), excludes
    /// every scaled trajectory within the box of the lossless proof
    /// ([`crate::lossless::PROOF_BOX`]: each variable within 1000 times its block's largest
    /// magnitude on the initial reference).
    pub fn infeasibility_proof(&self) -> Result<Option<(ConeProgram, Vec<f64>)>, String> {
        let mut p = self.program.clone();
        p.p.nzval.iter_mut().for_each(|v| *v = 0.0);
        p.q.iter_mut().for_each(|v| *v = 0.0);
        let dynamics_rows = (self.nodes - 1) * self.n;
        for j in self.nu_off..self.nup_off {
            for e in p.a.colptr[j]..p.a.colptr[j + 1] {
                if p.a.rowval[e] < dynamics_rows {
                    p.a.nzval[e] = 0.0;
                }
            }
        }
        let sol = crate::solve_once(&p, &self.settings).map_err(|e| e.to_string())?;
        if sol.status != crate::Status::Infeasible {
            return Ok(None);
        }
        let proven = crate::check_farkas(&p, &sol.z)
            .is_some_and(|c| c.radius >= crate::lossless::PROOF_BOX * (p.n as f64).sqrt());
        if !proven {
            return Ok(None);
        }
        // The conflicting rows: a cheapest certificate (Chinneck-style, as the lossless
        // diagnosis), else Clarabel's, which spreads over every row that could take part.
        let z = crate::minimal_certificate(&p, &self.settings)
            .ok()
            .flatten()
            .unwrap_or(sol.z);
        Ok(Some((p, z)))
    }

    /// The subproblem of lexicographic stage `stage` (≥ 1), after this one's loop: this
    /// stage's objective is kept within `stage_tolerance` · max(|value|, 1) of its value on the
    /// final reference (as the lossless path keeps a stage's optimum), the earlier bounds
    /// stay. Built about `start` (e.g. the initial reference and tf), or this final reference
    /// if `None`, over `dynamics` (a fresh evaluator of the same model: the discretizer's
    /// substep counts start again). Also returns the bound in the objective's own sign.
    pub fn next_stage(
        &self,
        dynamics: M,
        stage: usize,
        stage_tolerance: f64,
        start: Option<&(Vec<f64>, Vec<f64>, f64)>,
    ) -> Result<(Subproblem<M, P>, f64), String>
    where
        P: Clone,
    {
        let (bound, signed) = self.stage_bound(stage_tolerance);
        let mut form = self.form.clone();
        let objective = form
            .stages
            .get(stage)
            .cloned()
            .ok_or_else(|| format!("no lexicographic stage {}", stage + 1))?;
        form.stage_bounds.push(super::StageBound {
            objective: std::mem::replace(&mut form.objective, objective),
            bound,
            stage: stage - 1,
        });
        let (x, u, sigma) = match start {
            Some(s) => s.clone(),
            None => (self.x.clone(), self.u.clone(), self.sigma),
        };
        form.tf = sigma;
        let next = Subproblem::new(
            form,
            dynamics,
            self.blocks.clone(),
            self.params.clone(),
            x,
            u,
            self.disc.settings().hold,
            self.weights,
            self.settings.clone(),
        )?;
        Ok((next, signed))
    }

    /// [`Subproblem::next_stage`] into this subproblem, a next stage of `earlier` built before
    /// (at other inputs): its bounds are set from `earlier`'s (the last from `earlier`'s final
    /// reference), its settings are `earlier`'s, as `next_stage` makes them, and it is restarted
    /// ([`Subproblem::restart`]) about `start`, or `earlier`'s final reference if `None`.
    /// Returns the bound in the objective's own sign.
    pub fn restart_stage(
        &mut self,
        earlier: &Subproblem<M, P>,
        stage_tolerance: f64,
        start: Option<&(Vec<f64>, Vec<f64>, f64)>,
    ) -> Result<f64, String> {
        let kept = earlier.form.stage_bounds.len();
        if self.form.stage_bounds.len() != kept + 1 {
            return Err(format!(
                "internal: a subproblem with {} stage bounds restarted after one with {kept}",
                self.form.stage_bounds.len()
            ));
        }
        let (bound, signed) = earlier.stage_bound(stage_tolerance);
        // As `next_stage` builds with `earlier`'s settings (its refinement raised or not).
        self.initial_settings.clone_from(&earlier.settings);
        for (mine, theirs) in self
            .form
            .stage_bounds
            .iter_mut()
            .zip(&earlier.form.stage_bounds)
        {
            mine.bound = theirs.bound;
        }
        self.form.stage_bounds[kept].bound = bound;
        match start {
            Some((x, u, sigma)) => self.restart(&earlier.params, x, u, *sigma)?,
            None => self.restart(&earlier.params, &earlier.x, &earlier.u, earlier.sigma)?,
        }
        Ok(signed)
    }

    /// The bound a later stage keeps on this stage's objective (times its sign): its value on
    /// the reference plus `stage_tolerance` · max(|value|, 1); and that bound in the
    /// objective's own sign.
    fn stage_bound(&self, stage_tolerance: f64) -> (f64, f64) {
        let value = self.objective_value(); // sign · objective
        let tol = stage_tolerance * value.abs().max(1.0);
        (value + tol, self.form.objective.sign * (value + tol))
    }

    /// Time grid of the reference.
    pub fn times(&self) -> Vec<f64> {
        let last = (self.nodes - 1) as f64;
        (0..self.nodes)
            .map(|k| self.sigma * k as f64 / last)
            .collect()
    }
}

impl<M: Dynamics, P: Dynamics> crate::Subproblem for Subproblem<M, P> {
    fn discretize(&mut self) -> Result<(), String> {
        self.disc
            .discretize(&self.x, &self.u, self.sigma, &self.params)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    fn refill(&mut self) -> Result<(), String> {
        self.write_program()?;
        let solver = self.solver.as_mut().ok_or("internal: no solver")?;
        solver.update(&self.program).map_err(|e| e.to_string())
    }

    fn solve(&mut self) -> Result<StepInfo, String> {
        let solver = self.solver.as_mut().ok_or("internal: no solver")?;
        // Into the kept solution (the first solve allocates it).
        let sol = match &mut self.solution {
            Some(sol) => {
                solver.solve_into(sol);
                sol
            }
            empty => empty.insert(solver.solve()),
        };
        // Successive subproblems refine each KKT solve once (`Settings::successive`); a solve
        // that ends at reduced accuracy is repeated with Clarabel's full refinement (the
        // ill-conditioned 6-DoF KKT systems need it), which this subproblem then keeps.
        let full = Settings::default().iterative_refinement_max_iter;
        if sol.status.is_inaccurate() && self.settings.iterative_refinement_max_iter < full {
            self.settings.iterative_refinement_max_iter = full;
            solver
                .update_settings(&self.settings)
                .map_err(|e| e.to_string())?;
            let first = sol.iterations;
            solver.solve_into(sol);
            sol.iterations += first;
        }
        self.last_solver_status = Some(sol.status);
        if !sol.status.has_solution() {
            return Err(format!("the convex subproblem ended {}", sol.status));
        }
        let (n, m, kn) = (self.n, self.m, self.nodes);
        let xs = &sol.x;
        let mut state_step = 0.0f64;
        for k in 0..kn {
            let mut d2 = 0.0;
            for i in 0..n {
                let v = xs[var_x(n, m, k, i)] * self.sx[i];
                d2 += ((v - self.x[k * n + i]) / self.sx[i]).powi(2);
                self.cand_x[k * n + i] = v;
            }
            for j in 0..m {
                self.cand_u[k * m + j] = xs[var_u(n, m, k, j)] * self.su[j];
            }
            state_step = state_step.max(d2.sqrt());
        }
        self.cand_sigma = if self.form.free_time {
            xs[kn * (n + m)] * self.s_sigma
        } else {
            self.sigma
        };
        let sigma_step = ((self.cand_sigma - self.sigma) / self.s_sigma).abs();
        let nu: f64 = xs[self.nu_off..self.nup_off].iter().map(|v| v.abs()).sum();
        let cost: f64 = (self.q_obj.iter().zip(xs).map(|(q, x)| q * x).sum::<f64>()
            + self.em.obj_const)
            * self.obj_scale;
        if !xs.iter().all(|v| v.is_finite()) {
            return Err("the convex subproblem returned a non-finite solution".into());
        }
        let predicted = cost / self.obj_scale + self.weights.virtual_control * nu;
        Ok(StepInfo {
            predicted,
            cost: cost * self.form.objective.sign,
            virtual_control: nu,
            step: state_step.max(sigma_step),
            state_step,
            sigma: self.cand_sigma,
            solver_iterations: sol.iterations,
        })
    }

    fn reference_merit(&mut self) -> Result<f64, String> {
        self.merit_of_reference().map_err(|e| e.to_string())
    }

    fn accept(&mut self) -> Result<f64, String> {
        std::mem::swap(&mut self.x, &mut self.cand_x);
        std::mem::swap(&mut self.u, &mut self.cand_u);
        std::mem::swap(&mut self.sigma, &mut self.cand_sigma);
        self.previous_solver_status = self.reference_solver_status;
        self.reference_solver_status = self.last_solver_status;
        self.full.0.clone_from(&self.x);
        self.full.1.clone_from(&self.u);
        self.full.2 = self.sigma;
        self.eval_pieces();
        self.candidate_merit()
    }

    fn shorten(&mut self, alpha: f64) -> Result<f64, String> {
        // After `accept`, `cand_*` hold the previous reference.
        let blend = |to: &mut [f64], from: &[f64], full: &[f64]| {
            for ((t, f), e) in to.iter_mut().zip(from).zip(full) {
                *t = f + alpha * (e - f);
            }
        };
        blend(&mut self.x, &self.cand_x, &self.full.0);
        blend(&mut self.u, &self.cand_u, &self.full.1);
        self.sigma = self.cand_sigma + alpha * (self.full.2 - self.cand_sigma);
        self.eval_pieces();
        self.candidate_merit()
    }

    fn merit_parts(&self) -> (f64, f64) {
        self.merit_parts
    }

    fn reject(&mut self) {
        std::mem::swap(&mut self.x, &mut self.cand_x);
        std::mem::swap(&mut self.u, &mut self.cand_u);
        std::mem::swap(&mut self.sigma, &mut self.cand_sigma);
        self.reference_solver_status = self.previous_solver_status;
        self.eval_pieces();
    }

    fn set_trust_scale(&mut self, scale: f64) {
        self.trust_scale = scale;
        let (n, m, kn) = (self.n, self.m, self.nodes);
        let region = self.weights.region;
        let wd = 2.0 * self.weights.trust * scale;
        let ws = 2.0 * self.weights.sigma * scale;
        for (j, v) in self.program.p.nzval.iter_mut().enumerate() {
            *v = match (j < kn * (n + m), region) {
                (true, TrustRegion::Quadratic) => wd,
                (true, _) | (false, TrustRegion::L1) => 0.0,
                (false, _) => ws,
            };
        }
    }

    fn keep_best(&mut self) {
        self.best.0.clone_from(&self.x);
        self.best.1.clone_from(&self.u);
        self.best.2 = self.sigma;
        self.best_solver_status = self.reference_solver_status;
    }

    fn restore_best(&mut self) {
        self.x.clone_from(&self.best.0);
        self.u.clone_from(&self.best.1);
        self.sigma = self.best.2;
        self.reference_solver_status = self.best_solver_status;
        self.eval_pieces();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Jacobians;
    use crate::scvx::{run, ScvxSettings, ScvxStatus};
    use crate::successive::formulation::{PieceTape, RowSpec};
    use crate::successive::testing::{self, double_integrator, rest_to_rest_pieces, tape_pieces};

    const NODES: usize = 21;

    /// The same pieces written by hand, as an emitted crate's generated code would be.
    #[derive(Clone)]
    struct HandPieces {
        a: Vec<bool>,
        b: Vec<bool>,
    }

    impl HandPieces {
        fn new() -> HandPieces {
            let mut a = vec![false; 14 * 14];
            for (row, col) in [(8, 6), (9, 7), (10, 4), (11, 5)] {
                a[row * 14 + col] = true;
            }
            let mut b = vec![false; 14 * 4];
            b[12 * 4] = true;
            b[13 * 4] = true;
            HandPieces { a, b }
        }
    }

    impl Dynamics for HandPieces {
        fn n_x(&self) -> usize {
            14
        }
        fn n_u(&self) -> usize {
            4
        }
        fn n_p(&self) -> usize {
            2
        }
        fn time_varying(&self) -> bool {
            false
        }
        fn a_sparsity(&self) -> &[bool] {
            &self.a
        }
        fn b_sparsity(&self) -> &[bool] {
            &self.b
        }
        fn f(&mut self, x: &[f64], u: &[f64], _p: &[f64], _t: f64, f: &mut [f64]) {
            f[..8].fill(0.0);
            f[8..].copy_from_slice(&[x[6], x[7], x[4] - 1.0, x[5], u[0] - 1.0, -u[0] - 1.0]);
        }
        fn jacobians(&mut self, x: &[f64], u: &[f64], p: &[f64], t: f64, out: &mut Jacobians) {
            self.f(x, u, p, t, &mut out.f);
            out.a.fill(1.0);
            out.b.copy_from_slice(&[1.0, -1.0]);
            out.f_t.fill(0.0);
        }
    }

    /// Minimum time, free tf (guess 3 s), rest to rest over a unit distance.
    fn formulation<P: Dynamics>(tape: PieceTape<P>) -> Formulation<P> {
        let term = |piece| PTerm {
            coef: 1.0,
            piece,
            norm: false,
        };
        let row = |constraint: usize, eq, nodes: Vec<usize>, rows| RowSpec {
            constraint,
            eq,
            terms: vec![term(constraint)],
            exact: true,
            nodes,
            rows,
            integral: Vec::new(),
        };
        let objective = ObjectiveSpec {
            sigma: 1.0,
            sign: 1.0,
            ..ObjectiveSpec::default()
        };
        Formulation {
            tape,
            rows: vec![
                row(0, true, vec![0], 2),
                row(1, true, vec![NODES - 1], 2),
                row(2, false, (0..NODES).collect(), 1),
                row(3, false, (0..NODES).collect(), 1),
            ],
            stages: vec![objective.clone()],
            objective,
            stage_bounds: Vec::new(),
            nodes: NODES,
            free_time: true,
            tf: 3.0,
            tf_bounds: None,
            dynamics_affine: true,
        }
    }

    fn subproblem<M: Dynamics, P: Dynamics>(model: M, pieces: PieceTape<P>) -> Subproblem<M, P> {
        subproblem_with(model, pieces, |_| {})
    }

    fn subproblem_with<M: Dynamics, P: Dynamics>(
        model: M,
        pieces: PieceTape<P>,
        tweak: impl FnOnce(&mut Formulation<P>),
    ) -> Subproblem<M, P> {
        let mut form = formulation(pieces);
        tweak(&mut form);
        let blocks = testing::blocks();
        // The straight line in p at rest, no thrust.
        let x = testing::straight_line(NODES);
        let weights = testing::weights();
        let u = vec![0.0; NODES];
        let hold = Hold::FirstOrder;
        Subproblem::new(
            form,
            model,
            blocks,
            Vec::new(),
            x,
            u,
            hold,
            weights,
            Settings::default(),
        )
        .unwrap()
    }

    /// Bang-bang with FOH controls: the fastest profile holds a = ±1 and crosses zero linearly
    /// over the two middle intervals (h = tf / (K − 1), K − 1 = 2n intervals). Its distance is
    /// h²(n² − 1/3), so tf = 2n / √(n² − 1/3) reaches a unit distance: 2.00334 s at n = 10. The
    /// continuous optimum, 2 s (accelerate 1 s, brake 1 s), bounds every FOH trajectory below:
    /// its controls stay within ±1 between the nodes.
    #[test]
    fn minimum_time_rest_to_rest_is_bang_bang() {
        let mut sp = subproblem(TapeDynamics::new(&double_integrator()), tape_pieces());
        let outcome = run(&mut sp, &ScvxSettings::default());
        assert_eq!(outcome.status, ScvxStatus::Converged, "{outcome:?}");
        let n = ((NODES - 1) / 2) as f64;
        let fastest = 2.0 * n / (n * n - 1.0 / 3.0).sqrt();
        assert!(
            sp.sigma >= 2.0 - 1e-6 && sp.sigma <= fastest + 1e-4,
            "tf = {} outside [2, {fastest}]",
            sp.sigma
        );
        let last = NODES - 1;
        assert!(sp.x[2 * last] - 1.0 < 1e-6 && sp.x[2 * last + 1].abs() < 1e-6);
        assert!(sp.x[0].abs() < 1e-9 && sp.x[1].abs() < 1e-9);
        assert!(sp.u.iter().all(|a| a.abs() <= 1.0 + 1e-6), "{:?}", sp.u);
        assert!(sp.max_defect().unwrap() < 1e-6);
        // Bang-bang: full thrust at both ends.
        assert!((sp.u[0] - 1.0).abs() < 1e-4 && (sp.u[last] + 1.0).abs() < 1e-4);
    }

    /// Affine dynamics at a fixed tf (3 s, rest to rest over 1 m): the subproblem has no
    /// virtual control — 2 (K − 1) n_x fewer variables and rows than the same problem marked
    /// nonaffine — and SCvx converges on a dynamically feasible trajectory either way (the
    /// objective, tf, is constant here: the two need not end on the same one).
    #[test]
    fn affine_dynamics_at_a_fixed_tf_need_no_virtual_control() {
        let fixed = |affine: bool| {
            move |f: &mut Formulation| {
                f.free_time = false;
                f.dynamics_affine = affine;
            }
        };
        let model = || TapeDynamics::new(&double_integrator());
        let mut with = subproblem_with(model(), tape_pieces(), fixed(false));
        let mut without = subproblem_with(model(), tape_pieces(), fixed(true));
        let (n_with, m_with, _) = with.size();
        let (n_without, m_without, _) = without.size();
        let nu = 2 * (NODES - 1) * 2;
        assert_eq!((n_with - n_without, m_with - m_without), (nu, nu));
        for (sp, virtual_control) in [(&mut with, true), (&mut without, false)] {
            let outcome = run(sp, &ScvxSettings::default());
            assert_eq!(outcome.status, ScvxStatus::Converged, "{outcome:?}");
            assert!(sp.max_defect().unwrap() < 1e-9);
            assert!((sp.x[2 * (NODES - 1)] - 1.0).abs() < 1e-6);
            // Without the columns ‖ν‖₁ is exactly 0; with them the solver leaves rounding.
            let nu_zero = outcome.records.iter().all(|r| r.virtual_control == 0.0);
            assert_eq!(nu_zero, !virtual_control, "{:?}", outcome.records);
        }
    }

    /// A report's accuracy is the accuracy of the solve that made the returned reference: a
    /// rejected step's status goes with it, the best iterate keeps its own, and the initial
    /// reference has none.
    #[test]
    fn the_reference_carries_the_status_of_the_solve_that_made_it() {
        use crate::scvx::Subproblem as _;
        use crate::Status;
        let mut sp = subproblem(TapeDynamics::new(&double_integrator()), tape_pieces());
        assert_eq!(sp.reference_solver_status, None);
        sp.discretize().unwrap();
        sp.refill().unwrap();
        sp.solve().unwrap();
        assert_eq!(sp.last_solver_status, Some(Status::Optimal));
        sp.accept().unwrap();
        assert_eq!(sp.reference_solver_status, Some(Status::Optimal));
        sp.keep_best();
        // A reduced-accuracy step, taken and then rejected: the reference's status is back.
        sp.solve().unwrap();
        sp.last_solver_status = Some(Status::AlmostOptimal);
        sp.accept().unwrap();
        assert_eq!(sp.reference_solver_status, Some(Status::AlmostOptimal));
        sp.reject();
        assert_eq!(sp.reference_solver_status, Some(Status::Optimal));
        // Taken, then the best iterate restored.
        sp.accept().unwrap();
        sp.restore_best();
        assert_eq!(sp.reference_solver_status, Some(Status::Optimal));
        assert_eq!(sp.last_solver_status, Some(Status::AlmostOptimal));
    }

    /// A norm the objective and a constraint both use at a node gets one cone: with
    /// `0.01 ∫‖a − 1‖ dt` in the cost and `0.5 ‖a − 1‖ + (−a − 1) ≤ 0` (a ≥ −1/3) at every
    /// node, the program holds one second-order cone per node, not two, and SCvx still brakes
    /// at the bound the shared epigraph carries (a = −1/3 at the end: minimum time dominates
    /// the effort), so the shared head neither loosens nor tightens the constraint.
    #[test]
    fn a_norm_used_twice_at_a_node_is_one_cone() {
        let norm_of_a_hi = |coef| PTerm {
            coef,
            piece: 2,
            norm: true,
        };
        let mut sp = subproblem_with(
            TapeDynamics::new(&double_integrator()),
            tape_pieces(),
            |f| {
                f.objective.integral = vec![norm_of_a_hi(0.01)];
                f.rows[2].terms = vec![
                    norm_of_a_hi(0.5),
                    PTerm {
                        coef: 1.0,
                        piece: 3,
                        norm: false,
                    },
                ];
                f.rows.remove(3);
            },
        );
        let cones = sp.program().cones.iter();
        let socs = cones.filter(|c| matches!(c, crate::Cone::SecondOrder(_)));
        assert_eq!(socs.count(), NODES);
        let outcome = run(&mut sp, &ScvxSettings::default());
        assert_eq!(outcome.status, ScvxStatus::Converged, "{outcome:?}");
        assert!(sp.u.iter().all(|&a| a >= -1.0 / 3.0 - 1e-6), "{:?}", sp.u);
        assert!((sp.u[NODES - 1] + 1.0 / 3.0).abs() < 1e-4, "{:?}", sp.u);
    }

    /// Refilling replays the build: about the reference it was built on, `refill` gives the
    /// built program (structure and values, q at the objective's scale, which `new` fixes from
    /// the objective on that reference: tf = 3 s here), and a second refill changes nothing.
    #[test]
    fn refill_about_the_build_reference_is_the_build() {
        let mut sp = subproblem(TapeDynamics::new(&double_integrator()), tape_pieces());
        let built = sp.program().clone();
        crate::Subproblem::refill(&mut sp).unwrap();
        assert_eq!(&built, sp.program());
        // σ̂'s cost: the objective 1 · s_σ / obj_scale, less the quadratic trust term's −2 w_σ σ̂.
        let sig = NODES * 3;
        assert_eq!(built.q[sig], 1.0 - 2.0 * 1e-2);
        crate::Subproblem::refill(&mut sp).unwrap();
        assert_eq!(&built, sp.program());
    }

    /// Hand-written dynamics (an emitted crate's generated code) for the model and the pieces
    /// give the tape's subproblem and SCvx loop bit for bit.
    #[test]
    fn generated_dynamics_give_the_tapes_loop_bit_for_bit() {
        let by_hand_pieces = tape_pieces().with_dynamics(HandPieces::new()).unwrap();
        let mut by_tape = subproblem(TapeDynamics::new(&double_integrator()), tape_pieces());
        let mut by_hand = subproblem(
            crate::dynamics::testing::HandDoubleIntegrator,
            by_hand_pieces,
        );
        assert_eq!(by_tape.program().a.nzval, by_hand.program().a.nzval);
        assert_eq!(by_tape.program().b, by_hand.program().b);
        let a = run(&mut by_tape, &ScvxSettings::default());
        let b = run(&mut by_hand, &ScvxSettings::default());
        assert_eq!(a.status, b.status);
        assert_eq!(a.records.len(), b.records.len());
        assert_eq!(by_tape.x, by_hand.x);
        assert_eq!(by_tape.u, by_hand.u);
        assert_eq!(by_tape.sigma, by_hand.sigma);
    }

    /// The next lexicographic stage keeps this one's objective within its tolerance: after
    /// minimum time, the bound is tf* + 1e-3 · max(tf*, 1) and the new stage's program holds
    /// one more row; a stage the formulation does not have is an error, not a panic.
    #[test]
    fn the_next_stage_bounds_the_previous_objective() {
        let mut sp = subproblem(TapeDynamics::new(&double_integrator()), tape_pieces());
        run(&mut sp, &ScvxSettings::default());
        let (tf, rows) = (sp.sigma, sp.size().1);
        sp.form.stages.push(ObjectiveSpec {
            sigma: -1.0,
            sign: -1.0,
            ..ObjectiveSpec::default()
        });
        let model = TapeDynamics::new(&double_integrator());
        let (next, bound) = sp.next_stage(model, 1, 1e-3, None).unwrap();
        assert_eq!(bound, tf + 1e-3 * tf.max(1.0));
        assert_eq!(next.form.stage_bounds.len(), 1);
        assert_eq!(next.form.stage_bounds[0].bound, bound);
        assert_eq!(next.form.objective.sign, -1.0);
        assert_eq!(next.size().1, rows + 1);
        let model = TapeDynamics::new(&double_integrator());
        assert!(next.next_stage(model, 2, 1e-3, None).is_err());
    }

    /// A layout that does not fit the extended model's dimensions is refused.
    #[test]
    fn a_piece_layout_outside_the_tape_is_refused() {
        let tape = rest_to_rest_pieces();
        assert!(PieceTape::new(TapeDynamics::new(&tape), 2, 1, vec![(12, 3)]).is_none());
        assert!(PieceTape::new(TapeDynamics::new(&tape), 2, 2, vec![(8, 2)]).is_none());
        assert!(PieceTape::new(TapeDynamics::new(&tape), 2, 1, vec![(4, 2)]).is_none());
    }
}
