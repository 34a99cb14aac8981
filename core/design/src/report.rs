//! The `summary.json` of `cdpr workspace`, typed: [`WorkspaceReport`] for the paper's
//! workspace (a tension mode at a fixed plate orientation) and [`EquilibriumWorkspaceReport`]
//! for the physical one (orientation free). Their schemas are committed in
//! `configs/schemas/design/` with the arrangement studies' ([`crate::study::schemas`]).

use crate::equilibrium::workspace::EquilibriumPoint;
use crate::study::tilt_stats;
use crate::workspace::{Grid, Summary};
use cdpr_model::tension::{Method, Mode};
use cdpr_model::{Matrix3, Robot};
use schemars::JsonSchema;
use serde::Serialize;

/// `summary.json` of `cdpr workspace --mode plate|full`.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct WorkspaceReport {
    /// The robot config's name.
    pub robot: String,
    /// `plate` (six plate rows, sphere moment free) or `full` (all nine rows).
    pub mode: String,
    /// The tension distribution method, e.g. `min-norm`.
    pub method: String,
    /// Grid intervals per axis (`n + 1` points each).
    pub grid: [usize; 3],
    /// The grid's box, `[min, max]` (m, F0).
    pub bounds: [[f64; 3]; 2],
    /// The plate orientation `0R1` evaluated, rows.
    pub rotation: [[f64; 3]; 3],
    /// Grid points evaluated.
    pub points: usize,
    /// `N_S`: wrench-feasible points.
    pub n_s: usize,
    /// `R_S = N_S / points`.
    pub r_s: f64,
    /// Smallest capacity margin over the feasible points (N); null when none is feasible.
    pub capacity_margin_min: Option<f64>,
    /// Largest capacity margin over the feasible points (N); null when none is feasible.
    pub capacity_margin_max: Option<f64>,
    /// `[t_min, t_max]` (N).
    pub tension_limits: [f64; 2],
    /// Wall time of the evaluation (s).
    pub seconds: f64,
}

impl WorkspaceReport {
    pub fn new(
        robot: &Robot,
        mode: Mode,
        method: Method,
        grid: &Grid,
        rotation: &Matrix3,
        s: &Summary,
        seconds: f64,
    ) -> Self {
        let some = |x: f64| (s.feasible > 0).then_some(x);
        Self {
            robot: robot.name.clone(),
            mode: mode.as_str().to_string(),
            method: method.to_string(),
            grid: grid.n,
            bounds: [grid.min.into(), grid.max.into()],
            rotation: std::array::from_fn(|i| std::array::from_fn(|j| rotation[(i, j)])),
            points: s.points,
            n_s: s.feasible,
            r_s: s.ratio,
            capacity_margin_min: some(s.margin_min),
            capacity_margin_max: some(s.margin_max),
            tension_limits: [robot.t_min, robot.t_max],
            seconds,
        }
    }
}

/// `summary.json` of `cdpr workspace --mode equilibrium`.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct EquilibriumWorkspaceReport {
    /// The robot config's name.
    pub robot: String,
    /// Always `equilibrium`.
    pub mode: String,
    /// Grid intervals per axis (`n + 1` points each).
    pub grid: [usize; 3],
    /// Grid points evaluated.
    pub points: usize,
    /// The tilt bound `theta_e` a point may need (degrees).
    pub max_tilt_deg: f64,
    /// `N_S`: points with a stable equilibrium in bounds within the tilt bound, confirmed by
    /// forward kinetostatics.
    pub n_s: usize,
    /// `R_S = N_S / points`.
    pub r_s: f64,
    /// Points where an equilibrium with tensions in bounds exists (stable or not).
    pub balanced: usize,
    /// Points whose equilibrium in bounds is stable.
    pub stable: usize,
    /// Least tilt over the accepted points (degrees): min, median, max; null when none.
    pub tilt_deg_min: Option<f64>,
    pub tilt_deg_median: Option<f64>,
    pub tilt_deg_max: Option<f64>,
    /// Wall time of the evaluation (s).
    pub seconds: f64,
}

impl EquilibriumWorkspaceReport {
    /// From every evaluated point (`pts`, one per grid point) and `N_S`.
    pub fn new(
        robot: &Robot,
        grid: &Grid,
        max_tilt_deg: f64,
        pts: &[EquilibriumPoint],
        n_s: usize,
        seconds: f64,
    ) -> Self {
        let stats = tilt_stats(pts);
        let points = grid.len();
        Self {
            robot: robot.name.clone(),
            mode: "equilibrium".to_string(),
            grid: grid.n,
            points,
            max_tilt_deg,
            n_s,
            r_s: n_s as f64 / points as f64,
            balanced: pts.iter().filter(|p| p.balanced).count(),
            stable: pts.iter().filter(|p| p.stable).count(),
            tilt_deg_min: stats.map(|s| s.min),
            tilt_deg_median: stats.map(|s| s.median),
            tilt_deg_max: stats.map(|s| s.max),
            seconds,
        }
    }
}
