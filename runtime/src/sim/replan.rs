//! Re-planning: re-solve the guidance from the navigated state over the remaining horizon.
//!
//! The loop calls a [`Planner`] every [`ReplanSettings::every`] seconds (at the first
//! controller update at or after each multiple of `every` from the start) while at least
//! [`ReplanSettings::min_remaining`] seconds of the current reference remain. The compiler's
//! planner re-solves a lossless mission through one fixed structure by data updates (initial
//! state and horizon), and says how many structures it built ([`Planner::structure_builds`],
//! reported in [`super::ReplanStats::structure_builds`]). A successful re-plan replaces the reference (shifted to the
//! re-plan time) and resets the controller's integral; a failed one keeps the last reference
//! and is counted ([`super::ReplanStats`]).

use nalgebra::Vector3;
use std::fmt;

use super::reference::Reference;
use super::SimError;

/// When to re-plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanSettings {
    /// Period between re-plans, s (`replan { every = … }`).
    pub every: f64,
    /// No re-plan when less than this much of the reference is left, s (default: `every`).
    pub min_remaining: f64,
}

impl ReplanSettings {
    /// Every `every` seconds, none in the last `every` seconds.
    pub fn every(every: f64) -> ReplanSettings {
        ReplanSettings {
            every,
            min_remaining: every,
        }
    }

    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.every.is_finite() && self.every > 0.0) {
            return Err(SimError::Setting {
                name: "replan.every",
                value: self.every,
                expected: "a positive time",
            });
        }
        if self.min_remaining.is_nan() || self.min_remaining < 0.0 {
            return Err(SimError::Setting {
                name: "replan.min_remaining",
                value: self.min_remaining,
                expected: "non-negative",
            });
        }
        Ok(())
    }
}

/// What a planner is asked.
#[derive(Debug, Clone, Copy)]
pub struct ReplanRequest<'a> {
    /// Simulation time of the re-plan, s.
    pub t: f64,
    /// What is left of the current reference: its final time − `t`, s.
    pub remaining: f64,
    /// The navigated state (truth plus navigation errors), from which to solve.
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub mass: f64,
    /// The reference being flown (e.g. for a warm start).
    pub current: &'a Reference,
}

/// A re-plan that did not give a reference: why, in words (infeasible, solver failure…).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanError(pub String);

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PlanError {}

/// Re-solves the guidance.
pub trait Planner {
    /// A new reference from the request's navigated state, **with its times from 0 at that
    /// state** (as a solve gives them); the loop shifts it to `request.t`.
    fn replan(&mut self, request: &ReplanRequest<'_>) -> Result<Reference, PlanError>;

    /// How many problem structures (lowered program and solver setup) the planner has built so
    /// far, if it keeps count: a planner that re-solves through data updates builds one.
    fn structure_builds(&self) -> Option<u64> {
        None
    }
}

impl<F> Planner for F
where
    F: FnMut(&ReplanRequest<'_>) -> Result<Reference, PlanError>,
{
    fn replan(&mut self, request: &ReplanRequest<'_>) -> Result<Reference, PlanError> {
        self(request)
    }
}
