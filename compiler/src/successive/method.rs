//! `convexify auto`: lossless convexification when the model and constraints fit it (Açıkmeşe
//! & Ploen 2007), else successive convexification, with a reason in words
//! (`descent check --explain-method`).

use runtime::Method;

use crate::ir::{Convexify, Mission, TimeOfFlight};
use crate::lossless::LosslessProblem;

/// The method a mission will be solved with, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MethodChoice {
    pub method: runtime::Method,
    /// `true` when the file said `convexify lossless` / `successive`; `false` under `auto`.
    pub explicit: bool,
    pub reason: String,
}

/// Decides the method of a mission (see the module docs). Never fails: a mission that fits
/// neither gets `successive` with the lossless pass's first objection as the reason, and the
/// successive pass reports its own errors when solving.
pub fn choose_method(mission: &Mission) -> MethodChoice {
    choose(mission).0
}

/// The lossless recognition of a mission, when [`choose`] ran it.
pub(crate) type Recognition = Option<Result<LosslessProblem, Vec<dsl::Diagnostic>>>;

/// [`choose_method`], with the lossless recognition it ran on the way (under `auto`), so that
/// `check` does not run it twice.
pub(crate) fn choose(mission: &Mission) -> (MethodChoice, Recognition) {
    let choice = |method, explicit, reason: String| MethodChoice {
        method,
        explicit,
        reason,
    };
    let first = |d: &[dsl::Diagnostic]| d.first().map(|d| (d.code, d.message.clone()));
    match &mission.convexify {
        Convexify::Lossless => {
            let reason = "the mission says `convexify lossless`".into();
            return (choice(Method::Lossless, true, reason), None);
        }
        Convexify::Successive(_) => {
            let reason = "the mission says `convexify successive`".into();
            return (choice(Method::Successive, true, reason), None);
        }
        Convexify::Auto => {}
    }
    if let TimeOfFlight::Free { .. } = mission.horizon.time {
        let reason =
            "`time = free(…)` is a time dilation, which only successive convexification handles";
        return (choice(Method::Successive, false, reason.into()), None);
    }
    let recognized = crate::lossless::lossless(mission);
    let search = matches!(mission.horizon.time, TimeOfFlight::Search { .. });
    let chosen = match (&recognized, search) {
        (Ok(_), true) => choice(
            Method::Lossless,
            false,
            "the model is a point mass with mass depletion, every constraint fits the lossless variables, and `time = search(…)` searches tf over lossless solves".into(),
        ),
        (Err(d), true) => choice(
            Method::Successive,
            false,
            format!(
                "lossless convexification does not apply ({}): `time = search(…)` searches tf over fixed-tf solves by successive convexification",
                first(d).map_or("no reason given".to_string(), |(c, m)| format!("{c}: {m}"))
            ),
        ),
        (Ok(_), false) => choice(
            Method::Lossless,
            false,
            "the model is a point mass with mass depletion and every constraint fits the lossless variables (one convex solve, globally optimal)".into(),
        ),
        (Err(d), false) => choice(
            Method::Successive,
            false,
            format!(
                "lossless convexification does not apply ({}): successive convexification linearizes the model about each iterate",
                first(d).map_or("no reason given".to_string(), |(c, m)| format!("{c}: {m}"))
            ),
        ),
    };
    (chosen, Some(recognized))
}

/// Why `convexify auto` does not keep a lossless result, and where successive convexification
/// starts instead.
#[derive(Debug, Clone)]
pub struct Fallback {
    /// In words, for W0603.
    pub reason: String,
    /// The mission as successive convexification solves it (`convexify successive` with the
    /// default settings; a `search` tf becomes the lossless tf when its solution is the
    /// reference, else the search stays).
    pub mission: Mission,
    /// The lossless (relaxed) solution as the initial reference, when there is one.
    pub reference: Option<super::Reference>,
}

/// A relaxed lossless node trajectory as a reference, in the model's order.
fn reference_of(
    mission: &Mission,
    d: &crate::lossless::NodeData,
    tf: f64,
) -> Option<super::Reference> {
    let lp = crate::lossless::lossless(mission).ok()?;
    let (x, u) = crate::lossless::model_order(&lp, d);
    Some(super::Reference { tf, x, u })
}

/// Under `convexify auto`, a lossless outcome that is not an answer: a solution that violates
/// the mission's constraints or dynamics at the nodes (E0606, a loose relaxation), or no
/// solution without a proof of infeasibility (E0605) or after a solver failure (E0603). `None`
/// for an explicit `convexify lossless`, an optimal solution, proven infeasibility (E0601) and
/// input errors.
pub fn fallback(
    mission: &Mission,
    outcome: &Result<crate::Solution, crate::lossless::Failure>,
) -> Option<Fallback> {
    use crate::lossless::Failure;
    if !matches!(mission.convexify, Convexify::Auto) {
        return None;
    }
    let first = |d: &[dsl::Diagnostic]| {
        d.first()
            .map_or(String::new(), |d| format!("{}: {}", d.code, d.message))
    };
    let mut successive = mission.clone();
    successive.convexify = Convexify::Successive(Default::default());
    let (reason, tf, reference) = match outcome {
        Ok(s) if s.is_optimal() => return None,
        Ok(s) => (
            format!(
                "the lossless solution is not optimal ({})",
                match (s.diagnostics.is_empty(), s.lossless()) {
                    (true, Some(d)) => format!("solver status {}", d.solver_status),
                    (true, None) => format!("status {}", crate::solution::status_word(s.status)),
                    (false, _) => first(&s.diagnostics),
                }
            ),
            Some(s.tf),
            Some(super::Reference {
                tf: s.tf,
                x: s.x.clone(),
                u: s.u.clone(),
            }),
        ),
        Err(f @ Failure::Inconclusive { relaxed, tf, .. }) => (
            first(&f.diagnostics()),
            Some(*tf),
            relaxed.as_ref().and_then(|d| reference_of(mission, d, *tf)),
        ),
        Err(f @ Failure::Solver { .. }) => (first(&f.diagnostics()), None, None),
        Err(Failure::Infeasible { .. } | Failure::Input(_)) => return None,
    };
    successive.horizon.time = successive_time(mission.horizon.time, tf, reference.is_some());
    Some(Fallback {
        reason,
        mission: successive,
        reference,
    })
}

/// The time of flight successive convexification solves after a lossless outcome that solved
/// `tf` (its reference when `referenced`): a `search` becomes the lossless tf when its
/// solution is the reference, and otherwise stays the user's search over the same bracket
/// (successive convexification searches tf too, on the mission's own grid, so a `step` grid
/// keeps its node count per tf; free time would fix the node count at the guess's).
fn successive_time(time: TimeOfFlight, tf: Option<f64>, referenced: bool) -> TimeOfFlight {
    match (time, tf) {
        (TimeOfFlight::Search { .. }, Some(t)) if referenced => TimeOfFlight::Fixed(t),
        (time, _) => time,
    }
}

/// Solves `fb.mission` by successive convexification from `fb.reference` and adds W0603 (the
/// reason `convexify auto` fell back) to the result's warnings.
pub fn solve_fallback(
    fb: &Fallback,
    inputs: &[crate::ir::Tensor],
    opts: &super::Options,
) -> Result<crate::Solution, Vec<dsl::Diagnostic>> {
    let opts = super::Options {
        reference: fb.reference.clone(),
        ..opts.clone()
    };
    let mut solved = super::solve(&fb.mission, inputs, &opts)?;
    let start = if fb.reference.is_some() {
        "from the lossless solution as its initial reference"
    } else {
        "from its default initial reference"
    };
    solved.diagnostics.insert(
        0,
        dsl::Diagnostic::warning(
            "W0603",
            format!("`convexify auto` fell back to successive convexification: {}", fb.reason),
            fb.mission.span,
        )
        .with_label(format!("solved by successive convexification {start}"))
        .with_note("lossless convexification gave no usable answer: its result violated the mission's constraints at the nodes, or it found no solution without proving that none exists"),
    );
    Ok(solved)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_search_stays_a_search_without_a_lossless_reference() {
        let search = TimeOfFlight::Search { lo: 60.0, hi: 90.0 };
        // The relaxed solution at 72 s is the reference: successive solves at its tf.
        assert_eq!(
            successive_time(search, Some(72.0), true),
            TimeOfFlight::Fixed(72.0)
        );
        // No tf solved, or a tf without a usable solution: the user's search over the bracket.
        assert_eq!(successive_time(search, None, false), search);
        assert_eq!(successive_time(search, Some(72.0), false), search);
        // Fixed and free time are the user's whatever lossless found.
        let fixed = TimeOfFlight::Fixed(80.0);
        assert_eq!(successive_time(fixed, Some(72.0), true), fixed);
        let free = TimeOfFlight::Free {
            guess: 70.0,
            bounds: Some((60.0, 90.0)),
        };
        assert_eq!(successive_time(free, None, false), free);
    }
}
