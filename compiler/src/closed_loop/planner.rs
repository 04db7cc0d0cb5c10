//! The re-planner's lossless solve through one fixed structure: a [`runtime::lossless::Engine`]
//! kept for the whole run, on a fixed node count, so that every re-plan refills values (the
//! navigated initial state, the remaining horizon, the thrust bounds' tangent) into the
//! structure and Clarabel solver the first re-plan built.
//!
//! Why a fixed node count rather than a structure per node count: the remaining horizon only
//! shrinks, so on a `step` grid every re-plan has a node count no earlier one had and a cache
//! per node count would never hit. The planner keeps the guidance's node count N for every
//! re-plan: the grid over the remaining horizon gets finer as the landing nears (never
//! coarser than the mission's `step`), and a re-plan's tf search is the continuous one of a
//! `nodes = N` mission (golden section to 0.25 s, as [`crate::lossless::solve`] does it).
//!
//! The same steps as [`crate::lossless::solve`] for one stage: each tf evaluated with
//! [`Engine::evaluate`] (the inner approximation, the outer one's certificate when infeasible;
//! a minimum-fuel search with the final mass bounds left out, which the optimum must then
//! meet), the chosen tf refined ([`Engine::refine`]: the outer bound, then the tangent
//! re-centred), and the answer accepted only when the relaxation is tight and the user's
//! constraints hold at the nodes ([`crate::solution::check`]), which is what `optimal` means
//! there. It uses only public items of `compiler::lossless::lower`, `compiler::lossless` and
//! `runtime::lossless`; its node layout is the lowering's ([`PER_NODE`]).
//!
//! A re-plan can be infeasible where the whole solve on the mission's own grid is not (and the
//! other way round): from a navigated state just below the glide slope, say, no grid holds it
//! at node 0. It then fails, is counted, and the last reference is kept, as any failed
//! re-plan.

use runtime::lossless::{Engine, Fill, Request, Run, Verdict};
use runtime::{ConeProgram, Settings};

use crate::discretize::node_time;
use crate::ir::{Grid, Mission, Sense, Tensor, TimeOfFlight};
use crate::lossless::lower::{self, FillArgs, Filled, Structure, PER_NODE};
use crate::lossless::recognize::{lossless, LosslessProblem};
use crate::lossless::NodeData;
use crate::solution::CheckOptions;

/// The continuous tf search's tolerance, s (as [`crate::lossless::solve`] on a `nodes` grid).
const TF_TOLERANCE: f64 = 0.25;

/// The lowering of the planner's mission for the lossless engine (what `compiler::lossless::solve`'s own
/// fill does, on a fixed node count).
struct PlannerFill {
    lp: LosslessProblem,
    inputs: Vec<Tensor>,
    options: lower::Options,
    nodes: usize,
}

impl PlannerFill {
    fn args<'r>(&'r self, r: &Request<'r>) -> FillArgs<'r> {
        FillArgs {
            tf: r.tf,
            inputs: &self.inputs,
            stage: r.stage,
            bounds: r.bounds,
            relax_final_mass: r.relax_final_mass,
            approximation: r.approximation,
        }
    }
}

impl Fill for PlannerFill {
    type Structure = Structure;
    type Filled = Filled;
    type Extra = ();
    type Error = String;

    fn nodes(&self, _tf: f64) -> usize {
        self.nodes
    }

    fn structure_nodes(s: &Structure) -> usize {
        s.nodes()
    }

    fn build(&self, nodes: usize, r: &Request) -> Result<(Structure, Filled), String> {
        Structure::build_filled(&self.lp, nodes, self.options, &self.args(r))
            .map_err(|e| e.to_string())
    }

    fn refill(&self, s: &Structure, r: &Request, out: &mut Filled) -> Result<(), String> {
        lower::fill_into(s, &self.lp, &self.args(r), out).map_err(|e| e.to_string())
    }

    fn program(f: &Filled) -> &ConeProgram {
        &f.program
    }

    fn extra(_: &Filled) {}

    fn unscale(f: &Filled, x: &[f64]) -> Vec<f64> {
        f.unscale(x)
    }

    fn mass_profile(&self, x: &[f64], nodes: usize) -> Vec<f64> {
        (0..nodes)
            .map(|k| x.get(k * PER_NODE + Z).copied().unwrap_or(f64::NAN))
            .collect()
    }

    fn solver_error(&self, what: String) -> String {
        what
    }
}

/// Where a node's variables sit in the lowering's layout ([`PER_NODE`] per node): r, v,
/// z = ln m, u = T/m, σ ≥ ‖u‖.
const R: usize = 0;
const V: usize = 3;
const Z: usize = 6;
const U: usize = 7;
const SIGMA: usize = 10;

/// The physical node data of an unscaled solution.
fn node_data(x: &[f64], nodes: usize, tf: f64) -> NodeData {
    let get = |k: usize, i: usize| x.get(k * PER_NODE + i).copied().unwrap_or(f64::NAN);
    let three = |k: usize, i: usize| [get(k, i), get(k, i + 1), get(k, i + 2)];
    let mut d = NodeData::default();
    for k in 0..nodes {
        let m = get(k, Z).exp();
        let u = three(k, U);
        d.t.push(node_time(k, nodes, tf));
        d.r.push(three(k, R));
        d.v.push(three(k, V));
        d.m.push(m);
        d.u.push(u);
        d.thrust.push(u.map(|c| c * m));
        d.sigma.push(get(k, SIGMA));
    }
    d
}

/// A lossless re-planner with one structure for the whole run.
pub struct FixedStructure {
    engine: Engine<PlannerFill>,
    /// The planner's mission (`nodes = N`), against whose constraints answers are checked.
    mission: Mission,
    /// Its lossless form, for the model's order of the node data (the fill holds its own).
    lp: LosslessProblem,
    /// +1 to minimize, −1 to maximize.
    sign: f64,
}

impl FixedStructure {
    /// The planner of `mission` (its initial state already inputs) on `nodes` nodes, its lower
    /// thrust bound's form chosen once for `inputs` at `tf`; `None` for what this planner does
    /// not solve (not a lossless point mass, more than one objective, `time = free`): those
    /// re-plan through the whole solve.
    pub fn new(
        mission: &Mission,
        inputs: &[Tensor],
        nodes: usize,
        tf: f64,
    ) -> Option<FixedStructure> {
        let method = crate::successive::choose_method(mission).method;
        if method != runtime::Method::Lossless
            || mission.objectives.len() != 1
            || matches!(mission.horizon.time, TimeOfFlight::Free { .. })
            || nodes < 2
        {
            return None;
        }
        let mut mission = mission.clone();
        mission.horizon.grid = Grid::Nodes(nodes);
        let lp = lossless(&mission).ok()?;
        // The whole solve's settings: iterative refinement off unless the mission asks.
        let mut settings = Settings {
            iterative_refinement_enable: false,
            ..Settings::default()
        };
        for (k, v) in &mission.solver.entries {
            settings.apply(k, *v).ok()?;
        }
        let scheme = crate::discretize::scheme(mission.horizon.method);
        // Part of the structure: chosen once (either form is a restriction of the user's
        // bound; the exact exponential cone when the Taylor form's excess is too large).
        let (lower_bound, _) =
            crate::lossless::choose_lower_bound(&lp, inputs, tf, mission.horizon.grid, scheme);
        let sign = match mission.objectives[0].sense {
            Sense::Minimize => 1.0,
            Sense::Maximize => -1.0,
        };
        let fill = PlannerFill {
            lp: lp.clone(),
            inputs: inputs.to_vec(),
            options: lower::Options {
                scheme,
                scaling: true,
                lower_bound,
            },
            nodes,
        };
        Some(FixedStructure {
            engine: Engine::new(fill, settings, 0.0),
            mission,
            lp,
            sign,
        })
    }

    /// Structures built so far (with their Clarabel setup): 1 after any number of re-plans.
    pub fn builds(&self) -> u32 {
        self.engine.rebuilds
    }

    /// Solves for `inputs` over `time` (`Fixed` or `Search`): the node data of an optimal
    /// trajectory, or why there is none in words (`infeasible` only when every tf tried was
    /// proven infeasible by a checked certificate).
    pub fn solve(&mut self, inputs: &[Tensor], time: TimeOfFlight) -> Result<NodeData, String> {
        // A re-plan answers as a first plan at these inputs would (the kept solver is
        // re-equilibrated at its first use: `runtime::lossless::Engine`).
        self.engine.begin_solve();
        inputs.clone_into(&mut self.engine.fill.inputs);
        let nodes = self.engine.fill.nodes;
        let sign = self.sign;
        let mut best: Option<(f64, f64, Run<()>)> = None; // (signed value, tf, run)
        let mut verdicts: Vec<Verdict> = Vec::new();
        let mut error: Option<String> = None;
        let (mission, lp) = (&self.mission, &self.lp);
        let value = |run: &Run<()>, tf: f64| -> Option<f64> {
            let d = node_data(&run.x, nodes, tf);
            Some(sign * objective(mission, lp, inputs, &d, tf)?)
        };
        // As the whole solve: a minimum-fuel search leaves the final mass bounds out (they only
        // bound the objective) and the optimum must meet them, checked below.
        let dry = lp.final_mass_bounds(inputs);
        let relax = !dry.is_empty()
            && crate::lossless::wants_more_final_mass(
                lp,
                &crate::analysis::deps::all(&lp.mission.exprs),
                0,
                inputs,
            );
        let engine = &mut self.engine;
        let mut eval = |tf: f64| -> Option<f64> {
            if error.is_some() {
                return None;
            }
            let run = match engine.evaluate(tf, 0, &[], relax) {
                Ok(r) => r,
                Err(e) => {
                    error = Some(e);
                    return None;
                }
            };
            verdicts.push(run.verdict);
            if run.verdict != Verdict::Solved {
                return None;
            }
            let v = value(&run, tf)?;
            if best.as_ref().is_none_or(|b| v < b.0) {
                best = Some((v, tf, run));
            }
            Some(v)
        };
        match time {
            TimeOfFlight::Fixed(tf) => {
                eval(tf);
            }
            TimeOfFlight::Search { lo, hi } => {
                // The continuous search of a `nodes` grid, as the whole solve does it. No
                // feasible tf is reported below from the verdicts; a bad bracket is an error.
                if let Err(runtime::search::SearchError::BadBracket(m)) =
                    runtime::search::minimize_continuous(lo, hi, TF_TOLERANCE, &mut eval)
                {
                    return Err(format!("bad tf bracket: {m}"));
                }
            }
            TimeOfFlight::Free { .. } => return Err("time = free: not re-planned here".into()),
        }
        if let Some(e) = error {
            return Err(format!("solver: {e}"));
        }
        let Some((_, tf, run)) = best else {
            let proven = !verdicts.is_empty() && verdicts.iter().all(|v| *v == Verdict::Infeasible);
            return Err(if proven {
                "infeasible (a checked certificate at every tf tried)".into()
            } else {
                "no solution found (not proven infeasible)".into()
            });
        };
        let m_final = |r: &Run<()>| node_data(&r.x, nodes, tf).m.last().copied();
        let short = |r: &Run<()>| {
            m_final(r).is_none_or(|m| m.is_nan() || dry.iter().any(|&c| m < c * (1.0 - 1e-7)))
        };
        let run = if relax && short(&run) {
            let again = engine
                .evaluate(tf, 0, &[], false)
                .map_err(|e| format!("solver: {e}"))?;
            match again.verdict {
                Verdict::Solved => again,
                Verdict::Infeasible => {
                    return Err(format!(
                        "infeasible at the best tf = {tf:.2} s with the final mass bound \
                         (a checked certificate)"
                    ))
                }
                _ => {
                    return Err(format!(
                        "no solution at tf = {tf:.2} s with the final mass bound"
                    ))
                }
            }
        } else {
            run
        };
        let (run, _, _) = engine
            .refine(tf, 0, &[], run, |r| value(r, tf))
            .map_err(|e| format!("solver: {e}"))?;
        let d = node_data(&run.x, nodes, tf);
        self.accept(inputs, d, tf)
    }

    /// `d` when the relaxation is tight at every node and the user's constraints hold there.
    fn accept(&self, inputs: &[Tensor], d: NodeData, tf: f64) -> Result<NodeData, String> {
        // The whole solve's relaxation gap (σ − ‖u‖)/σ; NaN counts as loose.
        let loose = runtime::checks::loose_nodes(&runtime::checks::relaxation_gap(&d)).len();
        if loose > 0 {
            return Err(format!(
                "inaccurate: the relaxation is loose at {loose} nodes"
            ));
        }
        let (x, u) = crate::lossless::model_order(&self.lp, &d);
        let checks = crate::solution::check(
            &self.mission,
            inputs,
            &d.t,
            &x,
            &u,
            tf,
            &CheckOptions::LOSSLESS,
        );
        if !checks.holds() {
            return Err("inaccurate: a constraint does not hold at the nodes".into());
        }
        Ok(d)
    }
}

/// The mission's objective on node data.
fn objective(
    mission: &Mission,
    lp: &LosslessProblem,
    inputs: &[Tensor],
    d: &NodeData,
    tf: f64,
) -> Option<f64> {
    let (x, u) = crate::lossless::model_order(lp, d);
    let (objectives, _) = crate::solution::evaluate(mission, inputs, &d.t, &x, &u, tf);
    objectives.first().copied().filter(|v| v.is_finite())
}
