//! [`PlateEstimator`]: where the plate *is*, from the winches' measured motor coordinates.
//!
//! Forward kinetostatics from a warm start converges to whatever equilibrium is near, stable
//! or not. A real plate does not stay at an unstable one: it falls to a stable equilibrium,
//! and an estimator that kept following the unstable branch would report a pose the robot
//! left long ago. That is how the live system once mapped sphere rates through a plate
//! orientation 180° away from the real one (the least-tilt equilibria of the old default
//! arrangement are unstable: the simulated plate fell, the estimate did not). So the
//! estimator applies the same rule as the simulated plant ([`crate::sim::KinetostaticPlate`]):
//! a warm solution that is unstable counts as a failed warm start, and the cold start (a
//! relaxation to a minimum of the potential) decides where the plate went.
//!
//! Pure and allocation-free: one forward solve per update (two when the warm one fails).

use super::forward::{forward, forward_cold, ForwardOptions, ForwardSolution, Guess};
use crate::robot::Robot;
use crate::{Vector3, Vector8};

/// How the last [`PlateEstimator::update`] found the plate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstimateStatus {
    /// Newton from the previous estimate converged to a stable (or, without stability
    /// checks, any) equilibrium.
    Followed,
    /// The branch followed became unstable or was lost: the cold start found a stable
    /// equilibrium elsewhere, where the plate now is.
    Fell,
    /// No stable equilibrium was found; the estimate is the best converged solution, which
    /// may be unstable.
    Unstable,
    /// No solve converged: there is no estimate for this `q`.
    Failed,
}

/// Stable-branch forward kinetostatics over successive measurements.
#[derive(Debug, Clone, Copy)]
pub struct PlateEstimator {
    /// Options of every solve (`cold_fallback` is managed here; `stability` should be on,
    /// otherwise unstable branches cannot be told apart).
    pub options: ForwardOptions,
    last: Option<ForwardSolution>,
    status: EstimateStatus,
}

impl PlateEstimator {
    /// An estimator with no estimate yet.
    pub fn new(options: ForwardOptions) -> Self {
        Self {
            options,
            last: None,
            status: EstimateStatus::Failed,
        }
    }

    /// The estimate for measured motor coordinates `q`, warm-started from the last converged
    /// estimate or else from `seed` (e.g. the commanded pose). Returns the solution (also
    /// when it did not converge: check `converged`).
    pub fn update(&mut self, robot: &Robot, q: &Vector8, seed: &Guess) -> &ForwardSolution {
        let zero = Vector3::zeros();
        let guess = match &self.last {
            Some(l) if l.converged => l.guess(),
            _ => *seed,
        };
        let warm_opts = ForwardOptions {
            cold_fallback: false,
            ..self.options
        };
        let warm = forward(robot, q, &zero, &guess, &warm_opts);
        let stable = |s: &ForwardSolution| !self.options.stability || s.stability.stable;
        let (sol, status) = if warm.converged && stable(&warm) {
            (warm, EstimateStatus::Followed)
        } else {
            let cold = forward_cold(robot, q, &zero, &self.options);
            match (warm.converged, cold.converged) {
                (_, true) if stable(&cold) => (cold, EstimateStatus::Fell),
                (true, _) => (warm, EstimateStatus::Unstable),
                (false, true) => (cold, EstimateStatus::Unstable),
                (false, false) => (warm, EstimateStatus::Failed),
            }
        };
        self.status = status;
        &*self.last.insert(sol)
    }

    /// The last estimate, if any update ran.
    pub fn last(&self) -> Option<&ForwardSolution> {
        self.last.as_ref()
    }

    /// How the last update went.
    pub fn status(&self) -> EstimateStatus {
        self.status
    }

    /// Forgets the branch (the next update starts from its seed).
    pub fn reset(&mut self) {
        self.last = None;
        self.status = EstimateStatus::Failed;
    }
}
