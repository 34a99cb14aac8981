//! Kinetostatics of the under-actuated robot: where the plate settles for given motor
//! coordinates (forward), and which plate orientation and motor coordinates put it in
//! equilibrium at a desired position with the least tilt (inverse).
//!
//! Eight motors drive nine degrees of freedom (6 plate + 3 wheel angles), so the motor
//! coordinates `q` do not fix the pose: gravity does. The unknowns are tied together by the
//! length equations `q(p, R, phi) = q_cmd` and the equilibrium `W t + w_e = 0`
//! (`docs/model.md`).
//!
//! - [`forward`] / [`forward_cold`]: 17 unknowns (pose, `phi`, `t`) from 17 equations by
//!   Newton's method with analytic Jacobians ([`forward_jacobian`]) and Levenberg–Marquardt
//!   damping; cold starts first let the plate fall to a minimum of its potential with stiff
//!   elastic cables. Cables that would need negative tension are made slack (their equation
//!   dropped, their tension pinned at 0) and reported, commands no pose can meet are
//!   reported as such; the stability of the equilibrium comes from the Hessian of the
//!   potential on the motions the taut cables allow.
//! - [`inverse`]: the least-`theta_e` plate orientation at a desired position whose
//!   equilibrium tensions lie within `[t_min, t_max]`, by sequential quadratic programming on
//!   the two-parameter family of equilibria, and the motor coordinates that command it, with
//!   its stability (the least tilt is not always a stable equilibrium).
//!
//! Physics worth knowing when using the results: the least tilt is bought with internal
//! pretension, so least-tilt solutions often sit at `t_max`, close to configurations where
//! `W` loses rank. There the tensions are very sensitive to `q` (a fraction of a millimetre
//! of cable can double them, or over-tighten the robot past any solution), and forward
//! Newton needs its tension refit (`newton.rs`) to converge.
//! - [`equilibrium_report`]: what `cdpr pose --equilibrium` shows — where the plate settles
//!   when commanded with `R = I`, beside the inverse-kinetostatic alternative.
//!
//! Every per-call function works on fixed-size, stack-allocated nalgebra types and never
//! allocates (`tests/kinetostatics_alloc.rs` counts), so the real-time loop can call it every
//! tick, warm-started from the previous tick's solution.

mod estimate;
mod forward;
mod inverse;
mod newton;
mod relax;
mod sqp;
mod stability;
mod system;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_inverse;
#[cfg(test)]
mod tests_props;
#[cfg(test)]
mod tests_task;

pub use estimate::{EstimateStatus, PlateEstimator, MAX_HOLDS};
pub use forward::{forward, forward_cold, ForwardOptions, ForwardSolution, ForwardStatus, Guess};
pub use inverse::{
    equilibrium_report, inverse, inverse_from, inverse_sphere_center, EquilibriumReport, InverseOptions,
    InverseSolution, InverseStatus, WarmStart,
};
pub use stability::Stability;
pub use system::{forward_jacobian, forward_residual, Matrix17, Vector17};

use crate::geometry::robot::Robot;

/// Characteristic magnitudes that make unknowns and equations dimensionless, so that
/// tolerances, damping and step limits mean the same thing on any robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scales {
    /// Plate size `L`: the largest anchor radius `|b_i|` (m).
    pub len: f64,
    /// Weight `M g` (N).
    pub force: f64,
    /// Drum radius `r_d` (m).
    pub drum: f64,
}

impl Scales {
    pub fn of(robot: &Robot) -> Self {
        let len = robot.b.iter().map(|b| b.norm()).fold(0.0, f64::max).max(1e-3);
        Self {
            len,
            force: (robot.mass * robot.gravity).max(1e-9),
            drum: robot.drum_radius,
        }
    }
}
