//! What a closed-loop run reports (serde): the flown trajectory and the numbers an engineer
//! reads off it. SI units, angles in radians.

use serde::{Deserialize, Serialize};

use crate::trajectory::Trajectory;

/// Why the run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The altitude reached the target's (the reference's last position) going down; the
    /// state is at the crossing.
    Touchdown,
    /// The end time (the reference's final time, or [`super::SimSettings::end`]) came first.
    FinalTime,
}

/// Where the vehicle ended against the target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Landing {
    /// The target: the last node of the reference flown at the start.
    pub target: [f64; 3],
    /// The flown position at the end.
    pub position: [f64; 3],
    /// Horizontal miss distance, m: the norm of the two horizontal components of
    /// position − target.
    pub radial: f64,
    /// The miss along each horizontal axis, m, in the order of `horizontal_axes`.
    pub horizontal: [f64; 2],
    /// Indices of the horizontal axes (the two that are not `up`, increasing).
    pub horizontal_axes: [usize; 2],
    /// Altitude above the target at the end, m (0 at a touchdown).
    pub altitude: f64,
}

/// Where a tilt angle comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TiltSource {
    /// The body thrust axis of the truth's attitude, against up (a rigid-body truth).
    Body,
    /// The direction of the delivered thrust, against up (a truth without attitude).
    ThrustDirection,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tilt {
    /// rad.
    pub angle: f64,
    pub source: TiltSource,
}

/// The smallest value of one margin along the flown path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarginSummary {
    pub name: String,
    /// Smallest value (negative: the constraint was violated).
    pub min: f64,
    /// When it occurred, s.
    pub t_min: f64,
}

/// One re-plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplanRecord {
    pub t: f64,
    pub ok: bool,
    /// Wall time of the planner call, ms.
    pub solve_ms: f64,
    /// Why it failed.
    pub message: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ReplanStats {
    pub attempts: usize,
    pub failures: usize,
    pub records: Vec<ReplanRecord>,
    /// Problem structures the planner built over the run ([`super::Planner::structure_builds`];
    /// `None` when it does not say): 1 for a planner that refills one fixed structure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structure_builds: Option<u64>,
}

impl ReplanStats {
    /// Wall times of every planner call, ms.
    pub fn solve_ms(&self) -> Vec<f64> {
        self.records.iter().map(|r| r.solve_ms).collect()
    }
}

/// How closely the reference was followed, at the controller updates (true state against the
/// reference in force).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Tracking {
    pub max_position_error: f64,
    pub max_velocity_error: f64,
    /// Root mean square of ‖r_ref − r‖ over the updates.
    pub rms_position_error: f64,
    pub control_updates: usize,
    /// Updates whose command the thrust bounds moved.
    pub saturated_updates: usize,
}

/// One per-run draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawRecord {
    /// The target's name (`thrust_scale`, `nav.r`, …).
    pub target: String,
    pub values: Vec<f64>,
}

/// Names of the flown trajectory's columns that play the roles (for plots and reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoleColumns {
    /// Block name of the position (`r`: columns `r.x`, `r.y`, `r.z`).
    pub position: String,
    pub velocity: String,
    pub mass: Option<String>,
    /// Index of the altitude axis.
    pub up: usize,
}

/// One closed-loop run.
///
/// The flown trajectory has, per recorded time: every truth state and control by its block
/// name (`r.x`, `v.z`, `m`, `q.w`, `T.x`: the model's own controls, body frame for a body
/// thrust), then `T_cmd.x/y/z` (the clipped inertial command, N), `thrust` (‖delivered
/// thrust‖, N), `r_ref.x/y/z`, `v_ref.x/y/z`, `thrust_ref` (‖reference thrust‖, N), `e_r`
/// (‖r_ref − r‖, m, true state) and `margin.<name>` per margin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimResult {
    pub trajectory: Trajectory,
    pub columns: RoleColumns,
    pub end: EndReason,
    /// Time at the end, s.
    pub final_time: f64,
    /// Propellant used, kg (initial − final truth mass), when the truth has a mass.
    pub fuel: Option<f64>,
    pub landing: Landing,
    /// Velocity at the end, m/s.
    pub touchdown_velocity: [f64; 3],
    /// ‖velocity‖ at the end, m/s.
    pub touchdown_speed: f64,
    /// Tilt at the end: of the body (a truth with attitude), else of the last non-zero
    /// delivered thrust; none for a flight that never thrusted without attitude.
    pub tilt: Option<Tilt>,
    pub margins: Vec<MarginSummary>,
    pub replans: ReplanStats,
    pub tracking: Tracking,
    /// The per-run draws, in the order of the error model's per-run specs.
    pub draws: Vec<DrawRecord>,
}

impl SimResult {
    /// The flown positions (the `columns.position` block, mission frame, m), one per recorded
    /// time; `None` when the trajectory has no such columns.
    pub fn positions(&self) -> Option<Vec<[f64; 3]>> {
        let base = &self.columns.position;
        let [x, y, z] = ["x", "y", "z"].map(|s| self.trajectory.column(&format!("{base}.{s}")));
        let (x, y, z) = (&x?.values, &y?.values, &z?.values);
        Some(
            x.iter()
                .zip(y)
                .zip(z)
                .map(|((&a, &b), &c)| [a, b, c])
                .collect(),
        )
    }
}
