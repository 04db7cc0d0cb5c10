//! First-order sensitivity of a lossless mission's fuel at a fixed time of flight to one
//! parameter direction (issue 13 item 4): the lowered program at the optimum, differentiated
//! through its KKT system ([`runtime::sensitivity`], Agrawal et al. 2019), the fuel
//! `m_wet − e^{z_N}` by the chain rule.
//!
//! The program: the lossless lowering at `tf` with the upper thrust bound's tangent re-centred
//! on the solution's own mass profile (so the inner approximation is exact at the optimum to
//! first order), the Taylor form of the lower bound (an exponential cone cannot be
//! differentiated), no variable scaling (the scale follows the inputs, which would move the
//! variables with the parameter). The parameter's derivative of the program's data is the
//! central difference of two refills of the same structure at ε = ±h (exact for data affine in
//! the parameter, as r0 and v0 enter; O(h²) otherwise), with the tangent held. The tf is held
//! too: under a tf search the total derivative equals this one only where the optimum over tf
//! is smooth and interior (the envelope theorem); `d tf / dε` is not computed: on a `step` grid
//! tf* is piecewise constant in ε, and on a `nodes` grid −F_tε / F_tt could not be checked
//! against the sweep, whose tf search stops at ±0.25 s (docs/campaigns.md).

use runtime::sensitivity::{ProgramDerivative, Sensitivity};
use runtime::{Settings, Solver};

use crate::discretize::node_count;
use crate::ir::{Mission, Tensor};
use crate::lossless::lower::{
    fill, Approximation, FillArgs, LowerBound, Options, Structure, PER_NODE,
};
use crate::lossless::recognize::lossless;

/// Re-centrings of the tangent before differentiating (the z profile settles in 2–3 on Fig. 7).
const RECENTRINGS: usize = 4;

fn args<'a>(tf: f64, inputs: &'a [Tensor], centre: Option<&'a [f64]>) -> FillArgs<'a> {
    FillArgs {
        tf,
        inputs,
        stage: 0,
        bounds: &[],
        relax_final_mass: false,
        approximation: Approximation::Inner { centre },
    }
}

/// The result at the nominal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuelSensitivity {
    pub tf: f64,
    /// Fuel of the differentiated program at the nominal, kg.
    pub fuel: f64,
    /// d(fuel)/dε, kg per unit of ε.
    pub dfuel: f64,
    /// The KKT derivative solve's relative residual.
    pub residual: f64,
    /// Share of the derivative's weight on rows the solver left undecided (0: none).
    pub degenerate_share: f64,
}

/// d(fuel)/dε at ε = 0 for the family `at(ε)` (the mission and its inputs at ε: an input
/// moved, or a file re-checked with a field moved), at the fixed time of flight `tf`, with
/// the difference step `h`.
pub fn fuel_sensitivity(
    at: impl Fn(f64) -> Option<(Mission, Vec<Tensor>)>,
    tf: f64,
    h: f64,
) -> Result<FuelSensitivity, String> {
    let (m0, in0) = at(0.0).ok_or("the nominal cannot be built")?;
    let lp0 = lossless(&m0).map_err(|d| format!("not lossless: {} diagnostics", d.len()))?;
    if lp0.goals.len() > 1 {
        return Err(
            "a lexicographic objective: only the first stage would be differentiated".into(),
        );
    }
    let options = Options {
        scheme: crate::discretize::scheme(m0.horizon.method),
        scaling: false,
        lower_bound: LowerBound::Taylor,
    };
    let nodes = node_count(m0.horizon.grid, tf);
    let settings = Settings {
        iterative_refinement_enable: true,
        ..Settings::default()
    };
    let (structure, mut filled) =
        Structure::build_filled(&lp0, nodes, options, &args(tf, &in0, None))
            .map_err(|e| format!("{e:?}"))?;
    let mut solver = Solver::new(&filled.program, &settings).map_err(|e| e.to_string())?;
    let mut solution = solver.solve();
    let z_of = |x: &[f64]| -> Vec<f64> {
        (0..structure.nodes())
            .map(|k| x.get(k * PER_NODE + 6).copied().unwrap_or(f64::NAN))
            .collect()
    };
    let mut centre = z_of(&filled.unscale(&solution.x));
    for _ in 0..RECENTRINGS {
        if !solution.status.has_solution() {
            break;
        }
        filled =
            fill(&structure, &lp0, &args(tf, &in0, Some(&centre))).map_err(|e| format!("{e:?}"))?;
        solver.update(&filled.program).map_err(|e| e.to_string())?;
        solution = solver.solve();
        centre = z_of(&filled.unscale(&solution.x));
    }
    if !solution.status.has_solution() {
        return Err(format!(
            "the nominal program at tf = {tf} s: {:?}",
            solution.status
        ));
    }
    let x = filled.unscale(&solution.x);
    let last = (structure.nodes() - 1) * PER_NODE + 6;
    let z_n = x[last];
    let m_wet = |lp: &crate::lossless::recognize::LosslessProblem, inputs: &[Tensor]| {
        lp.params(inputs).map(|p| p.m_wet)
    };
    let mw0 = m_wet(&lp0, &in0).ok_or("no wet mass")?;
    let side = |eps: f64| -> Result<(runtime::ConeProgram, f64), String> {
        let (m, inputs) = at(eps).ok_or("a case cannot be built")?;
        let lp = lossless(&m).map_err(|d| format!("not lossless: {} diagnostics", d.len()))?;
        let f = fill(&structure, &lp, &args(tf, &inputs, Some(&centre)))
            .map_err(|e| format!("{e:?}"))?;
        Ok((f.program, m_wet(&lp, &inputs).ok_or("no wet mass")?))
    };
    let (plus, mw_plus) = side(h)?;
    let (minus, mw_minus) = side(-h)?;
    let d = ProgramDerivative::central_difference(&plus, &minus, h).map_err(|e| e.to_string())?;
    let sens = Sensitivity::new(&filled.program, &solution).map_err(|e| e.to_string())?;
    let dx = sens.differentiate(&d).map_err(|e| e.to_string())?;
    let degenerate_share = sens.degenerate_share(&d).unwrap_or(f64::NAN);
    let scale = filled.scale.get(last).copied().unwrap_or(1.0);
    let dz_n = scale * dx.dx[last];
    let dmw = (mw_plus - mw_minus) / (2.0 * h);
    Ok(FuelSensitivity {
        tf,
        fuel: mw0 - z_n.exp(),
        dfuel: dmw - z_n.exp() * dz_n,
        residual: dx.residual,
        degenerate_share,
    })
}
