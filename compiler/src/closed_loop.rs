//! A checked `simulation` flown: the guidance solved through the mission's solve path
//! ([`guidance`]), its solution as the reference, the truth model (the mission's, or the
//! simulation's `truth`) as a [`DynamicsTape`] with its structural roles, and
//! [`runtime::sim::simulate`] with the simulation's controller, errors and settings ([`fly`]).
//! Campaign runs ([`record_of`]) chain the two and turn the result into a
//! [`runtime::campaign::Record`]. No I/O (the CLI writes the files).

use std::time::Instant;

use runtime::campaign::{Miss, Record, RunTiming};

use runtime::propagate::Hold;
use runtime::sim::{
    self, aligned_attitude, ErrorModel, PidGains, PidSettings, Reference, ReferenceColumns,
    SimResult, SimSettings, Simulation, TapeTruth, ThrustLimits, TruthLayout, TruthModel,
    TruthRoles,
};
use runtime::tape::DynamicsTape;
use runtime::{ReportStatus, Trajectory};

use crate::ir::{self, Mission, Tensor};
use crate::successive::plot::{self, Roles};

mod planner;
pub use planner::FixedStructure;

/// A solved guidance: the reference a simulation flies.
#[derive(Debug, Clone)]
pub struct Guidance {
    pub trajectory: Trajectory,
    /// The solve's status word (`optimal`, `inaccurate`, …).
    pub status: String,
    pub optimal: bool,
    /// Every lexicographic stage's objective at the solution (SI).
    pub objective: Vec<f64>,
    /// Wall time of the solve, s.
    pub solve_s: f64,
    /// The method that solved it.
    pub method: runtime::Method,
}

/// A guidance solve that gave no trajectory: its status word and why.
#[derive(Debug, Clone)]
pub struct GuidanceFailure {
    pub status: String,
    pub diagnostics: Vec<dsl::Diagnostic>,
    pub solve_s: f64,
}

fn status_word(s: ReportStatus) -> String {
    serde_json::to_value(s)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{s:?}").to_lowercase())
}

/// Solves `mission` for `inputs` as `descent solve` does (lossless, successive, or `auto`
/// with its fallback). The one place the closed loop calls a solver.
pub fn guidance(mission: &Mission, inputs: &[Tensor]) -> Result<Guidance, GuidanceFailure> {
    let start = Instant::now();
    match crate::solve_ir(mission, inputs, &crate::Options::default()) {
        Ok(solved) => Ok(Guidance {
            trajectory: solved.trajectory(),
            status: status_word(solved.status),
            optimal: solved.is_optimal(),
            objective: solved.objective.clone(),
            solve_s: start.elapsed().as_secs_f64(),
            method: solved.method,
        }),
        Err(failure) => Err(GuidanceFailure {
            status: failure
                .report()
                .map_or_else(|| "failed".to_string(), |r| status_word(r.status)),
            diagnostics: failure.diagnostics(),
            solve_s: start.elapsed().as_secs_f64(),
        }),
    }
}

/// A tf search started near a known optimum: the campaign's nominal guidance (solved once)
/// gives every run the same bracket `tf ± half_width` inside the mission's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TfHint {
    pub tf: f64,
    pub half_width: f64,
}

impl TfHint {
    /// Around `tf`, ±10 % of it but at least ±5 grid steps. Narrower is not cheaper across
    /// §7.1.1's cases: ±3 steps cut `LowerThrust`'s CPU by 18 % (tf* = 78 s in every run) but a
    /// 5 % higher ρ2 moves the optimum to 70–75 s, onto the narrowed edge, and every such run
    /// then paid the whole search as well: `UpperThrust` 2.5× slower (docs/performance.md).
    pub fn around(mission: &Mission, tf: f64) -> TfHint {
        let step = match mission.horizon.grid {
            ir::Grid::Step(h) => h,
            ir::Grid::Nodes(_) => 0.0,
        };
        TfHint {
            tf,
            half_width: (0.1 * tf).max(5.0 * step),
        }
    }
}

/// [`guidance`] with the tf search of `time = search(a .. b)` narrowed to `hint`'s bracket
/// (within the mission's), falling back to the mission's whole bracket when the narrowed
/// search finds no solution or ends at a narrowed edge (the optimum may then lie outside).
/// The golden-section search assumes fuel(tf) unimodal on the bracket, so an optimum strictly
/// inside the narrowed bracket is the one the whole search finds; it costs 8 solves
/// instead of 14 on Fig. 7 (docs/performance.md). Any other horizon: [`guidance`].
pub fn guidance_near(
    mission: &Mission,
    inputs: &[Tensor],
    hint: Option<TfHint>,
) -> Result<Guidance, GuidanceFailure> {
    let start = Instant::now();
    let ir::TimeOfFlight::Search { lo, hi } = mission.horizon.time else {
        return guidance(mission, inputs);
    };
    let Some(hint) = hint.filter(|h| h.tf.is_finite() && h.half_width > 0.0) else {
        return guidance(mission, inputs);
    };
    let (a, b) = (
        lo.max(hint.tf - hint.half_width),
        hi.min(hint.tf + hint.half_width),
    );
    if a >= b || (a <= lo && b >= hi) {
        return guidance(mission, inputs);
    }
    // How close to a narrowed edge an optimum must be to count as on it: half a step of the
    // integer search, twice the continuous search's quarter second.
    let edge = match mission.horizon.grid {
        ir::Grid::Step(h) => 0.5 * h,
        ir::Grid::Nodes(_) => 0.5,
    };
    let mut narrow = mission.clone();
    narrow.horizon.time = ir::TimeOfFlight::Search { lo: a, hi: b };
    if let Ok(g) = guidance(&narrow, inputs) {
        let tf = g.trajectory.t.last().copied().unwrap_or(f64::NAN);
        let at_edge = (a > lo && tf <= a + edge) || (b < hi && tf >= b - edge);
        if tf.is_finite() && !at_edge {
            return Ok(Guidance {
                solve_s: start.elapsed().as_secs_f64(),
                ..g
            });
        }
    }
    match guidance(mission, inputs) {
        Ok(g) => Ok(Guidance {
            solve_s: start.elapsed().as_secs_f64(),
            ..g
        }),
        Err(f) => Err(GuidanceFailure {
            solve_s: start.elapsed().as_secs_f64(),
            ..f
        }),
    }
}

/// Why a simulation could not fly.
#[derive(Debug, Clone, PartialEq)]
pub enum FlyError {
    /// The model has no position, velocity or thrust the simulator can find by structure.
    Roles(String),
    /// The model could not become a tape.
    Tape(String),
    /// A truth state the guidance does not give and the simulator cannot start by itself.
    InitialState(String),
    Sim(sim::SimError),
}

impl std::fmt::Display for FlyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FlyError::Roles(m) | FlyError::Tape(m) | FlyError::InitialState(m) => f.write_str(m),
            FlyError::Sim(e) => write!(f, "{e}"),
        }
    }
}

impl From<sim::SimError> for FlyError {
    fn from(e: sim::SimError) -> FlyError {
        FlyError::Sim(e)
    }
}

fn params(mission: &Mission) -> Vec<f64> {
    mission
        .inputs
        .iter()
        .flat_map(|i| i.value.data.clone())
        .collect()
}

fn roles_of(mission: &Mission) -> Result<Roles, FlyError> {
    plot::roles(mission).ok_or_else(|| {
        FlyError::Roles(format!(
            "model `{}` has no position and velocity the simulator can find",
            mission.model.name
        ))
    })
}

/// The truth's layout from the compiler's structural roles.
fn layout(mission: &Mission, tape: &DynamicsTape, roles: &Roles) -> Result<TruthLayout, FlyError> {
    let thrust = roles.thrust.ok_or_else(|| {
        FlyError::Roles(format!(
            "model `{}` has no thrust control the simulator can find",
            mission.model.name
        ))
    })?;
    Ok(TruthLayout::from_roles(
        tape.states(),
        tape.controls(),
        &TruthRoles {
            position: roles.position,
            velocity: roles.velocity,
            mass: roles.mass,
            thrust,
            attitude: roles.attitude,
            rate: roles.rate,
            body_thrust: roles.body_thrust,
        },
        mission.up,
    )?)
}

/// The trajectory column names of a variable: `m`, or `r.x r.y r.z`, `q.w q.x q.y q.z`.
fn columns(trajectory: &Trajectory, var: &ir::Var) -> Option<Vec<String>> {
    let n = var.shape.len();
    if n == 1 {
        return trajectory.column(&var.name).map(|_| vec![var.name.clone()]);
    }
    let mut candidates = vec![runtime::trajectory::vector_suffixes(n)];
    if n == 4 {
        candidates.push(
            runtime::trajectory::QUAT_SUFFIXES
                .iter()
                .map(|s| s.to_string())
                .collect(),
        );
    }
    candidates.into_iter().find_map(|suffixes| {
        let names: Vec<String> = suffixes
            .iter()
            .map(|s| format!("{}.{s}", var.name))
            .collect();
        names
            .iter()
            .all(|c| trajectory.column(c).is_some())
            .then_some(names)
    })
}

/// Row `k` of a variable's columns.
fn row(trajectory: &Trajectory, names: &[String], k: usize) -> Vec<f64> {
    names
        .iter()
        .map(|c| {
            trajectory
                .column(c)
                .and_then(|c| c.values.get(k).copied())
                .unwrap_or(f64::NAN)
        })
        .collect()
}

/// The positions of a guidance trajectory (the model's position state, found by its
/// structural role), one per node; `None` when the model has no 3-vector position in it.
pub fn positions(mission: &Mission, trajectory: &Trajectory) -> Option<Vec<[f64; 3]>> {
    let roles = roles_of(mission).ok()?;
    let names = columns(trajectory, mission.model.states.get(roles.position)?)?;
    (names.len() == 3).then(|| {
        (0..trajectory.nodes())
            .map(|k| {
                let r = row(trajectory, &names, k);
                [r[0], r[1], r[2]]
            })
            .collect()
    })
}

/// The thrust bounds the controller clips to: those of the mission's constraints.
pub fn thrust_limits(
    mission: &Mission,
    inputs: &[Tensor],
) -> Result<(ThrustLimits, Option<f64>), FlyError> {
    let roles = roles_of(mission)?;
    let limits = plot::limits(mission, &roles, inputs);
    Ok((
        ThrustLimits {
            min: limits.thrust_min.unwrap_or(0.0),
            max: limits.thrust_max.unwrap_or(f64::INFINITY),
            ..ThrustLimits::default()
        },
        limits.thrust_angle,
    ))
}

/// Flies `simulation` with `guidance` (solved for `mission` with `inputs`), drawing its errors
/// from `rng`; with `replan { every = … }`, re-planned by a [`MissionPlanner`].
pub fn fly(
    mission: &Mission,
    inputs: &[Tensor],
    simulation: &ir::Simulation,
    guidance: &Guidance,
    rng: &mut runtime::campaign::Stream,
) -> Result<SimResult, FlyError> {
    fly_with(
        mission,
        inputs,
        simulation,
        guidance,
        &FlyOptions::default(),
        rng,
    )
}

/// Where the truth starts when it is not where the guidance starts: a navigation error of the
/// initial state, which the guidance was solved from (`None`: the guidance's value).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TruthStart {
    pub position: Option<[f64; 3]>,
    pub velocity: Option<[f64; 3]>,
    pub mass: Option<f64>,
}

/// What [`fly_with`] takes beyond [`fly`]'s arguments.
#[derive(Debug, Clone, Copy, Default)]
pub struct FlyOptions<'a> {
    /// The truth's initial position, velocity or mass apart from the guidance's.
    pub start: TruthStart,
    /// The checked sources: margins of `def` constraints are named after the `def`
    /// (`glide_slope`); without them `constraint_<n>`.
    pub sources: Option<&'a crate::SourceMap>,
    /// Which times the flown trajectory keeps (`None`: the simulator's default, every
    /// controller update); a campaign keeps only the endpoints.
    pub recording: Option<sim::Recording>,
}

/// [`fly`] with options.
pub fn fly_with(
    mission: &Mission,
    inputs: &[Tensor],
    simulation: &ir::Simulation,
    guidance: &Guidance,
    options: &FlyOptions<'_>,
    rng: &mut runtime::campaign::Stream,
) -> Result<SimResult, FlyError> {
    let start_at = &options.start;
    let mut solved_mission = mission.clone();
    for (input, value) in solved_mission.inputs.iter_mut().zip(inputs) {
        input.value = value.clone();
    }
    let mission = &solved_mission;
    let groles = roles_of(mission)?;
    let tape_err = |e: crate::tape_build::TapeError| FlyError::Tape(format!("{e:?}"));
    let gtape = crate::tape_build::build_dynamics_tape(mission).map_err(tape_err)?;
    let gmodel = &mission.model;
    let name = |i: usize| gmodel.states[i].name.clone();
    let thrust = groles
        .thrust
        .ok_or_else(|| FlyError::Roles("the guidance model has no thrust".into()))?;
    let mass = groles
        .mass
        .ok_or_else(|| FlyError::Roles("the guidance model has no mass".into()))?;
    let tr = &guidance.trajectory;
    let columns_ref = ReferenceColumns {
        position: name(groles.position),
        velocity: name(groles.velocity),
        mass: name(mass),
        thrust: gmodel.controls[thrust].name.clone(),
    };
    // Gravity as the guidance model has it: the velocity's derivative without thrust.
    let mut gx0 = Vec::new();
    for v in &gmodel.states {
        let names = columns(tr, v)
            .ok_or_else(|| FlyError::InitialState(format!("no column for state `{}`", v.name)))?;
        gx0.extend(row(tr, &names, 0));
    }
    let glayout = layout(mission, &gtape, &groles)?;
    let mut gtruth = TapeTruth::new(&gtape, params(mission))?;
    let mut dx = vec![0.0; gtruth.n_x()];
    gtruth.derivative(0.0, &gx0, &vec![0.0; gtruth.n_u()], &mut dx);
    let gravity = [0, 1, 2].map(|i| dx[glayout.velocity + i]);
    let reference = Reference::from_trajectory(tr, &columns_ref, gravity, Hold::Foh)
        .map_err(sim::SimError::from)?;

    // The truth: the simulation's model or the mission's.
    let truth_mission: &Mission = simulation.truth.as_deref().unwrap_or(mission);
    let troles = roles_of(truth_mission)?;
    let ttape = crate::tape_build::build_dynamics_tape(truth_mission).map_err(tape_err)?;
    let tlayout = layout(truth_mission, &ttape, &troles)?;
    let mut x0 = Vec::new();
    let start = reference.sample(reference.start_time());
    for (i, v) in truth_mission.model.states.iter().enumerate() {
        if let Some(names) = columns(tr, v).filter(|n| n.len() == v.shape.len()) {
            x0.extend(row(tr, &names, 0));
        } else if Some(i) == troles.attitude {
            x0.extend(aligned_attitude(start.thrust, truth_mission.up.min(2)));
        } else if Some(i) == troles.rate {
            x0.extend([0.0; 3]);
        } else {
            return Err(FlyError::InitialState(format!(
                "the truth's state `{}` is not a state of the guidance, nor an attitude or body \
                 rate the simulator can start",
                v.name
            )));
        }
    }
    for (offset, value) in [
        (Some(tlayout.position), start_at.position),
        (Some(tlayout.velocity), start_at.velocity),
    ] {
        if let (Some(o), Some(v)) = (offset, value) {
            x0[o..o + 3].copy_from_slice(&v);
        }
    }
    if let (Some(o), Some(m)) = (tlayout.mass, start_at.mass) {
        x0[o] = m;
    }
    let mut truth = TapeTruth::new(&ttape, params(truth_mission))?;
    let (limits, angle) = thrust_limits(mission, inputs)?;
    let mut planner = match simulation.replan {
        Some(_) => Some(MissionPlanner::new(mission, inputs, gravity)?.with_fixed_structure(tr)),
        None => None,
    };
    let mut s = Simulation::new(&mut truth, tlayout, x0, reference);
    s.settings = settings(simulation, limits)?;
    if let Some(r) = options.recording {
        s.settings.recording = r;
    }
    if tlayout_is_body(&troles) {
        s.settings.attitude.max_gimbal = angle;
    }
    s.errors = ErrorModel::new(simulation.errors.clone())
        .map_err(|e| FlyError::Sim(sim::SimError::Layout(e.to_string())))?;
    if let Some(p) = planner.as_mut() {
        s.planner = Some(p);
    }
    // Margins of the mission's path constraints, when the truth's variables are the guidance
    // model's (a different truth, e.g. 6-DoF under a 3-DoF guidance, has other controls).
    let same_variables = ttape.states() == gtape.states() && ttape.controls() == gtape.controls();
    let mut margins = if same_variables {
        PathMargins::new(mission, &guidance.trajectory, options.sources)?
    } else {
        None
    };
    if let Some(m) = margins.as_mut() {
        s.margins.push(m);
    }
    Ok(sim::simulate(s, rng)?)
}

/// The margins of a mission's path constraints (`subject to { … }`, `during` windows kept) along
/// the flown path, from one tape over the model's states and controls
/// ([`crate::tape_build::build_margin_tape`]): `hi − lo` of each side (for `a in lo .. hi`
/// two margins, `<name>.lo` and `<name>.hi`; the thrust bounds `thrust_min`, `thrust_max`),
/// the smallest component of a vector constraint, `−|a − b|` of an equality, in the
/// constraint's SI unit; outside its window a margin is +∞ (it does not count). Constraints
/// that need the whole trajectory (`tf`, `tau`, `initial`, `final`, `integral`, `rate`) or
/// do not depend on the state, controls or time are left out.
pub struct PathMargins {
    tape: runtime::tape::Tape,
    params: Vec<f64>,
    names: Vec<String>,
    /// Seconds since the start, per margin.
    windows: Vec<(f64, f64)>,
    work: Vec<f64>,
    values: Vec<f64>,
}

impl PathMargins {
    /// The margins of `mission` (inputs applied) whose horizon is `tf`; `None` when it has no
    /// path constraint a margin can be taken of.
    pub fn new(
        mission: &Mission,
        trajectory: &Trajectory,
        sources: Option<&crate::SourceMap>,
    ) -> Result<Option<PathMargins>, FlyError> {
        let arena = &mission.exprs;
        let tf = trajectory.t.last().copied().unwrap_or(0.0);
        let thrust = roles_of(mission)?.thrust;
        // `initial(e)` and `final(e)` take their values on the guidance (the glide slope's
        // apex `final(r)` is the target); `integral` and `rate` have no value at a point.
        let whole_trajectory = |e: ir::ExprId| {
            arena.reaches(
                e,
                |n| matches!(n, ir::Node::Integral(_) | ir::Node::Rate(_)),
                |n| matches!(n, ir::Node::Initial(_) | ir::Node::Final(_)),
            )
        };
        let pointwise = |e: ir::ExprId| {
            arena.reaches(
                e,
                |n| {
                    matches!(
                        n,
                        ir::Node::State(_) | ir::Node::Control(_) | ir::Node::Time
                    )
                },
                |_| false,
            )
        };
        let mut exprs = Vec::new();
        let mut names: Vec<String> = Vec::new();
        let mut windows = Vec::new();
        for (i, c) in mission.constraints.iter().enumerate() {
            let ir::At::Path(w) = c.at else { continue };
            let sides: Vec<ir::ExprId> = match &c.expr {
                ir::ConstraintExpr::Compare { lhs, rhs, .. } => vec![*lhs, *rhs],
                ir::ConstraintExpr::Between { value, lo, hi } => vec![*value, *lo, *hi],
            };
            if sides.iter().any(|&e| whole_trajectory(e)) || !sides.iter().any(|&e| pointwise(e)) {
                continue;
            }
            let window = (
                crate::discretize::seconds(w.start, tf),
                crate::discretize::seconds(w.end, tf),
            );
            let base = label(mission, c, i, sources);
            match &c.expr {
                ir::ConstraintExpr::Compare { lhs, rel, rhs } => {
                    let (hi, lo) = match rel {
                        ir::Relation::Le => (*rhs, *lhs),
                        ir::Relation::Ge | ir::Relation::Eq => (*lhs, *rhs),
                    };
                    exprs.push(crate::tape_build::MarginExpr {
                        hi,
                        lo,
                        equality: *rel == ir::Relation::Eq,
                    });
                    names.push(base);
                    windows.push(window);
                }
                ir::ConstraintExpr::Between { value, lo, hi } => {
                    let is_thrust = matches!(arena.node(*value), ir::Node::Unary(ir::UnaryOp::Norm, a)
                        if matches!(arena.node(*a), ir::Node::Control(k) if Some(*k) == thrust));
                    let (lo_name, hi_name) = if is_thrust {
                        ("thrust_min".to_string(), "thrust_max".to_string())
                    } else {
                        (format!("{base}.lo"), format!("{base}.hi"))
                    };
                    for (h, l, name) in [(*value, *lo, lo_name), (*hi, *value, hi_name)] {
                        exprs.push(crate::tape_build::MarginExpr {
                            hi: h,
                            lo: l,
                            equality: false,
                        });
                        names.push(name);
                        windows.push(window);
                    }
                }
            }
        }
        if exprs.is_empty() {
            return Ok(None);
        }
        // Two constraints with one name (two glide slopes): `name`, `name_2`, …
        let mut unique = Vec::with_capacity(names.len());
        for (i, n) in names.iter().enumerate() {
            let k = names[..i].iter().filter(|m| *m == n).count();
            unique.push(if k == 0 {
                n.clone()
            } else {
                format!("{n}_{}", k + 1)
            });
        }
        let mut fixed = std::collections::HashMap::new();
        for (id, d) in arena.iter() {
            let (e, k) = match d.node {
                ir::Node::Initial(e) => (e, 0),
                ir::Node::Final(e) => (e, trajectory.nodes().saturating_sub(1)),
                _ => continue,
            };
            // A node no margin uses may have no value at a point: only a used one matters
            // (the tape build then says which).
            if let Ok(value) = endpoint_value(mission, trajectory, e, k, tf) {
                fixed.insert(id, value);
            }
        }
        let tape = crate::tape_build::build_margin_tape(mission, &exprs, tf, &fixed)
            .map_err(|e| FlyError::Tape(format!("constraint margins: {e}")))?;
        Ok(Some(PathMargins {
            work: vec![0.0; tape.work_len()],
            values: vec![0.0; tape.out_len()],
            params: params(mission),
            tape,
            names: unique,
            windows,
        }))
    }
}

/// `e` at node `k` of a solved trajectory (states and controls by name, the mission's inputs).
fn endpoint_value(
    mission: &Mission,
    trajectory: &Trajectory,
    e: ir::ExprId,
    k: usize,
    tf: f64,
) -> Result<Vec<f64>, FlyError> {
    let tensors = |vars: &[ir::Var]| -> Result<Vec<Tensor>, FlyError> {
        vars.iter()
            .map(|v| {
                let names = columns(trajectory, v)
                    .ok_or_else(|| FlyError::InitialState(format!("no column for `{}`", v.name)))?;
                Ok(Tensor {
                    shape: v.shape,
                    data: row(trajectory, &names, k),
                })
            })
            .collect()
    };
    let states = tensors(&mission.model.states)?;
    let controls = tensors(&mission.model.controls)?;
    let inputs: Vec<Tensor> = mission.inputs.iter().map(|i| i.value.clone()).collect();
    let point = crate::analysis::eval::Point {
        states: &states,
        controls: &controls,
        t: trajectory.t.get(k).copied().unwrap_or(0.0),
        tf,
        inputs: &inputs,
    };
    crate::analysis::eval::eval(&mission.exprs, e, &point)
        .map(|t| t.data)
        .map_err(|err| FlyError::Tape(format!("constraint margins: an endpoint value: {err:?}")))
}

/// A constraint's name: the `def` it calls (`glide_slope`), read at its call site in the
/// sources, else `constraint_<n>` (1-based, as diagnostics count).
fn label(
    _mission: &Mission,
    c: &ir::Constraint,
    i: usize,
    sources: Option<&crate::SourceMap>,
) -> String {
    let called = c.inlined_from.and(sources).and_then(|sources| {
        let file = sources.files.get(c.span.file.0 as usize)?;
        let text = file.text.get(c.span.start as usize..c.span.end as usize)?;
        let name: String = text
            .chars()
            .take_while(|ch| ch.is_ascii_alphanumeric() || *ch == '_')
            .collect();
        (!name.is_empty() && text[name.len()..].trim_start().starts_with('(')).then_some(name)
    });
    called.unwrap_or_else(|| format!("constraint_{}", i + 1))
}

impl sim::Margins for PathMargins {
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn eval(&mut self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        self.tape
            .eval(x, u, &self.params, t, &mut self.work, &mut self.values);
        let eps = 1e-9 * t.abs().max(1.0);
        for ((o, &v), &(a, b)) in out.iter_mut().zip(&self.values).zip(&self.windows) {
            *o = if t >= a - eps && t <= b + eps {
                v
            } else {
                f64::INFINITY
            };
        }
    }

    fn inputs(&self) -> Option<(usize, usize)> {
        Some((self.tape.n_x(), self.tape.n_u()))
    }
}

/// The compiler's re-planner: the mission re-solved from the navigated position, velocity
/// and mass over the remaining horizon.
///
/// How: a copy of the mission whose `initial { … }` equalities on the position, velocity and
/// mass states take their values from three inputs appended to the mission's, set to the
/// navigated state at each re-plan, and whose horizon is the time left — fixed `time = tf`
/// becomes the reference's remaining time; `time = search(a .. b)` searches
/// [max(a − t, remaining/2), min(b − t, 2·remaining)] (the landing may move, within the
/// mission's own window). A lossless mission with one objective re-plans through one
/// [`FixedStructure`] for the whole run ([`MissionPlanner::with_fixed_structure`]: the
/// guidance's node count, every re-plan a refill of the same structure and Clarabel solver);
/// anything else (successive convexification, lexicographic goals, `time = free`) re-plans
/// through the whole solve path ([`crate::solve_ir`]), a fresh structure each time.
pub struct MissionPlanner {
    mission: Mission,
    inputs: Vec<Tensor>,
    /// Indices in `inputs` of the appended initial position, velocity, mass (when the mission
    /// fixes them).
    slots: [Option<usize>; 3],
    time: ir::TimeOfFlight,
    columns: ReferenceColumns,
    gravity: [f64; 3],
    /// The run's one structure, when the mission is one [`FixedStructure`] solves.
    fixed: Option<FixedStructure>,
}

impl MissionPlanner {
    /// A planner for `mission` solved with `inputs`; `gravity` as the reference has it.
    pub fn new(
        mission: &Mission,
        inputs: &[Tensor],
        gravity: [f64; 3],
    ) -> Result<MissionPlanner, FlyError> {
        let roles = roles_of(mission)?;
        let mass = roles
            .mass
            .ok_or_else(|| FlyError::Roles("the guidance model has no mass".into()))?;
        let thrust = roles
            .thrust
            .ok_or_else(|| FlyError::Roles("the guidance model has no thrust".into()))?;
        let mut copy = mission.clone();
        let mut inputs = inputs.to_vec();
        let mut slots = [None; 3];
        for (slot, state) in [roles.position, roles.velocity, mass]
            .into_iter()
            .enumerate()
        {
            let var = &mission.model.states[state];
            let fixed: Vec<usize> = copy
                .constraints
                .iter()
                .enumerate()
                .filter(|(_, c)| initial_equality_of(&copy.exprs, c).is_some_and(|s| s == state))
                .map(|(i, _)| i)
                .collect();
            if fixed.is_empty() {
                continue;
            }
            let k = copy.inputs.len();
            let value = Tensor {
                shape: var.shape,
                data: vec![0.0; var.shape.len()],
            };
            copy.inputs.push(ir::Input {
                name: format!("replan.initial.{}", var.name),
                value: value.clone(),
                dim: var.dim,
                span: var.span,
            });
            inputs.push(value);
            let input = copy.exprs.intern(ir::Node::Input(k), var.shape, var.dim);
            for i in fixed {
                if let ir::ConstraintExpr::Compare { rhs, .. } = &mut copy.constraints[i].expr {
                    *rhs = input;
                }
            }
            slots[slot] = Some(k);
        }
        let name = |i: usize| mission.model.states[i].name.clone();
        Ok(MissionPlanner {
            time: mission.horizon.time,
            mission: copy,
            inputs,
            slots,
            columns: ReferenceColumns {
                position: name(roles.position),
                velocity: name(roles.velocity),
                mass: name(mass),
                thrust: mission.model.controls[thrust].name.clone(),
            },
            gravity,
            fixed: None,
        })
    }

    /// Re-plans through one fixed structure on `guidance`'s node count (its initial state
    /// and final time choose the lower thrust bound's form), when the mission is one
    /// [`FixedStructure::new`] takes; otherwise unchanged.
    pub fn with_fixed_structure(mut self, guidance: &Trajectory) -> MissionPlanner {
        let first = |name: &str, n: usize| -> Option<Vec<f64>> {
            let names = if n == 1 {
                vec![name.to_string()]
            } else {
                runtime::trajectory::vector_suffixes(n)
                    .iter()
                    .map(|s| format!("{name}.{s}"))
                    .collect()
            };
            names
                .iter()
                .map(|c| guidance.column(c)?.values.first().copied())
                .collect()
        };
        let start = [
            first(&self.columns.position, 3),
            first(&self.columns.velocity, 3),
            first(&self.columns.mass, 1),
        ];
        let mut inputs = self.inputs.clone();
        for (slot, value) in self.slots.iter().zip(start) {
            if let (Some(k), Some(v)) = (*slot, value) {
                inputs[k].data = v;
            }
        }
        let tf = guidance.t.last().copied().unwrap_or(0.0);
        self.fixed = FixedStructure::new(&self.mission, &inputs, guidance.t.len(), tf);
        self
    }

    /// Structures built by the fixed-structure re-planner (`None`: it re-plans through the
    /// whole solve).
    pub fn structure_builds(&self) -> Option<u32> {
        self.fixed.as_ref().map(FixedStructure::builds)
    }

    /// The horizon of a re-plan at `t` with `remaining` seconds of the reference left.
    fn horizon(&self, t: f64, remaining: f64) -> ir::TimeOfFlight {
        use ir::TimeOfFlight as T;
        match self.time {
            T::Fixed(_) => T::Fixed(remaining),
            T::Search { lo, hi } => {
                let lo = (lo - t).max(0.5 * remaining);
                let hi = (hi - t).min(2.0 * remaining);
                if lo < hi {
                    T::Search { lo, hi }
                } else {
                    T::Fixed(remaining)
                }
            }
            T::Free { bounds, .. } => T::Free {
                guess: remaining,
                bounds: bounds.map(|(lo, hi)| {
                    let lo = (lo - t).max(0.5 * remaining);
                    (lo, (hi - t).max(lo))
                }),
            },
        }
    }
}

/// The state `i` an `initial { x = … }` equality fixes, if `c` is one.
fn initial_equality_of(arena: &ir::ExprArena, c: &ir::Constraint) -> Option<usize> {
    let ir::ConstraintExpr::Compare {
        lhs,
        rel: ir::Relation::Eq,
        rhs,
    } = &c.expr
    else {
        return None;
    };
    // The value must not depend on the trajectory (it becomes an input).
    let on_trajectory = |e| {
        arena.reaches(
            e,
            |n| matches!(n, ir::Node::State(_) | ir::Node::Control(_)),
            |_| false,
        )
    };
    if on_trajectory(*rhs) {
        return None;
    }
    match (c.at, arena.node(*lhs)) {
        (ir::At::Initial, ir::Node::State(i)) => Some(*i),
        (_, ir::Node::Initial(e)) => match arena.node(*e) {
            ir::Node::State(i) => Some(*i),
            _ => None,
        },
        _ => None,
    }
}

impl sim::Planner for MissionPlanner {
    fn replan(&mut self, request: &sim::ReplanRequest<'_>) -> Result<Reference, sim::PlanError> {
        let values = [
            request.position.as_slice().to_vec(),
            request.velocity.as_slice().to_vec(),
            vec![request.mass],
        ];
        for (slot, value) in self.slots.iter().zip(values) {
            if let Some(k) = *slot {
                self.inputs[k].data = value;
            }
        }
        self.mission.horizon.time = self.horizon(request.t, request.remaining);
        if let Some(fixed) = self.fixed.as_mut() {
            let d = fixed
                .solve(&self.inputs, self.mission.horizon.time)
                .map_err(|e| sim::PlanError(format!("re-plan at t = {:.2} s: {e}", request.t)))?;
            return Reference::new(d.t, &d.r, &d.v, &d.m, &d.thrust, self.gravity, Hold::Foh)
                .map_err(|e| sim::PlanError(format!("re-plan at t = {:.2} s: {e}", request.t)));
        }
        let solved = crate::solve_ir(&self.mission, &self.inputs, &crate::Options::default())
            .map_err(|f| {
                let status = f
                    .report()
                    .map_or_else(|| "failed".to_string(), |r| status_word(r.status));
                sim::PlanError(format!("re-plan at t = {:.2} s: {status}", request.t))
            })?;
        if !solved.is_optimal() {
            return Err(sim::PlanError(format!(
                "re-plan at t = {:.2} s: {}",
                request.t,
                status_word(solved.status)
            )));
        }
        Reference::from_trajectory(&solved.trajectory(), &self.columns, self.gravity, Hold::Foh)
            .map_err(|e| sim::PlanError(format!("re-plan at t = {:.2} s: {e}", request.t)))
    }

    fn structure_builds(&self) -> Option<u64> {
        MissionPlanner::structure_builds(self).map(u64::from)
    }
}

fn tlayout_is_body(roles: &Roles) -> bool {
    roles.body_thrust
}

/// The runtime's settings of a checked simulation.
pub fn settings(
    simulation: &ir::Simulation,
    limits: ThrustLimits,
) -> Result<SimSettings, FlyError> {
    let c = &simulation.control;
    let gains = match &c.gains {
        ir::Gains::Stable => PidGains::stable(c.rate)?,
        ir::Gains::Thesis => PidGains::thesis(),
        ir::Gains::Explicit { kp, ki, kd } => {
            let mut g = PidGains::uniform(0.0, 0.0, 0.0);
            for i in 0..3 {
                g.kp[i] = kp[i];
                g.ki[i] = ki[i];
                g.kd[i] = kd[i];
            }
            g
        }
    };
    let control = PidSettings {
        rate: c.rate,
        gains,
        anti_windup: c.anti_windup,
        ..PidSettings::default()
    };
    let settings = SimSettings {
        step: simulation.step,
        control,
        limits,
        end: simulation.end,
        replan: simulation.replan.map(sim::ReplanSettings::every),
        ..SimSettings::default()
    };
    settings.validate()?;
    Ok(settings)
}

/// The values of a run's `record { … }` by name.
pub fn recorded(simulation: &ir::Simulation, r: &SimResult) -> Vec<(String, Option<f64>)> {
    simulation
        .record
        .iter()
        .map(|v| {
            let x = match v.quantity {
                ir::Recorded::Fuel => r.fuel,
                ir::Recorded::LandingError => Some(r.landing.radial),
                ir::Recorded::TouchdownSpeed => Some(r.touchdown_speed),
                ir::Recorded::Tilt => r.tilt.map(|t| t.angle),
                ir::Recorded::FinalTime => Some(r.final_time),
                ir::Recorded::MaxTrackingError => Some(r.tracking.max_position_error),
                ir::Recorded::Replans => Some(r.replans.attempts as f64),
            };
            (v.name.clone(), x)
        })
        .collect()
}

/// One campaign run's record from its guidance and flight (either may have failed). Success:
/// an optimal guidance, a flight that came down (a touchdown, or the reference's end within
/// 1 m of the target's altitude), and the campaign's fuel capacity and largest miss respected.
pub fn record_of(
    campaign: &ir::Campaign,
    simulation: &ir::Simulation,
    guidance: &Result<Guidance, GuidanceFailure>,
    flight: Option<(&Result<SimResult, FlyError>, f64)>,
) -> Record {
    let (status, solve_s) = match guidance {
        Ok(g) => (g.status.clone(), g.solve_s),
        Err(f) => (f.status.clone(), f.solve_s),
    };
    let mut rec = Record::new(status, false);
    rec.timing = RunTiming {
        solve_s: Some(solve_s),
        simulate_s: flight.map(|(_, s)| s),
        total_s: Some(solve_s + flight.map_or(0.0, |(_, s)| s)),
    };
    match guidance {
        Ok(g) => {
            // The reference's time of flight (a `time = search` finds it per run).
            if let Some(tf) = g
                .trajectory
                .t
                .last()
                .copied()
                .and_then(serde_json::Number::from_f64)
            {
                rec.extra
                    .insert("guidance_tf".into(), serde_json::Value::Number(tf));
            }
        }
        Err(_) => rec.solver_failures = 1,
    }
    let Some((Ok(r), _)) = flight else {
        if let Some((Err(e), _)) = flight {
            rec.status = "sim_failed".into();
            rec.extra
                .insert("error".into(), serde_json::Value::String(e.to_string()));
        }
        return rec;
    };
    rec.fuel = r.fuel;
    rec.solver_failures += u32::try_from(r.replans.failures).unwrap_or(u32::MAX);
    if simulation.replan.is_some() {
        rec.extra.insert(
            "replans".into(),
            serde_json::Value::from(r.replans.attempts),
        );
        rec.extra.insert(
            "replan_failures".into(),
            serde_json::Value::from(r.replans.failures),
        );
        if let Some(builds) = r.replans.structure_builds {
            rec.extra
                .insert("replan_builds".into(), serde_json::Value::from(builds));
        }
        // The re-plans' solves are guidance solves too (docs/campaigns.md: `timing.solve_s`).
        let replan_s = r.replans.solve_ms().iter().sum::<f64>() / 1e3;
        rec.timing.solve_s = rec.timing.solve_s.map(|s| s + replan_s);
    }
    let [a, b] = r.landing.horizontal;
    rec.miss = Some(Miss::horizontal(a, b));
    rec.touchdown_speed = Some(r.touchdown_speed);
    rec.tilt = r.tilt.map(|t| t.angle);
    let mut margin_t = serde_json::Map::new();
    // A margin never in its window stays +∞: left out (JSON has no infinity).
    for m in r.margins.iter().filter(|m| m.min.is_finite()) {
        rec.margins.insert(m.name.clone(), m.min);
        margin_t.insert(m.name.clone(), serde_json::Value::from(m.t_min));
    }
    if !margin_t.is_empty() {
        // When each margin was smallest, s (docs/campaigns.md).
        rec.extra
            .insert("margin_t".into(), serde_json::Value::Object(margin_t));
    }
    for (name, v) in recorded(simulation, r) {
        rec.extra.insert(
            name,
            v.and_then(serde_json::Number::from_f64)
                .map_or(serde_json::Value::Null, serde_json::Value::Number),
        );
    }
    let fuel_ok = match (campaign.fuel_capacity, r.fuel) {
        (Some(cap), Some(f)) => f <= cap,
        (Some(_), None) => false,
        (None, _) => true,
    };
    let miss_ok = campaign.max_miss.is_none_or(|m| r.landing.radial <= m);
    let optimal = guidance.as_ref().is_ok_and(|g| g.optimal);
    // Down: a touchdown, or the end of the reference within a metre of the target's altitude.
    let landed = r.end == sim::EndReason::Touchdown || r.landing.altitude.abs() <= 1.0;
    rec.success = optimal && landed && fuel_ok && miss_ok;
    rec
}
