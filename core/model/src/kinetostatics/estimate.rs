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
//! Pure and allocation-free: one forward solve per update in the normal case; when it fails,
//! up to two more from other starts, and a cold start only when none gives a stable
//! equilibrium (a numerical failure keeps the last estimate for [`MAX_HOLDS`] updates).

use super::forward::{forward, forward_cold, ForwardOptions, ForwardSolution, Guess};
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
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
    /// No start converged (a numerical failure, not a fall): the last estimate is kept,
    /// for at most [`MAX_HOLDS`] updates in a row.
    Held,
    /// No solve converged: there is no estimate for this `q`.
    Failed,
}

/// Updates in a row that may keep the last estimate when no solve converges, before a cold
/// start decides where the plate is (20 ms at 1 kHz: a fold's jump is seen that late).
pub const MAX_HOLDS: u32 = 20;

/// Stable-branch forward kinetostatics over successive measurements.
#[derive(Debug, Clone, Copy)]
pub struct PlateEstimator {
    /// Options of every solve (`cold_fallback` is managed here; `stability` should be on,
    /// otherwise unstable branches cannot be told apart).
    pub options: ForwardOptions,
    last: Option<ForwardSolution>,
    /// The estimate before `last` on the same branch (for the extrapolated start).
    prev: Option<ForwardSolution>,
    status: EstimateStatus,
    holds: u32,
}

impl PlateEstimator {
    /// An estimator with no estimate yet.
    pub fn new(options: ForwardOptions) -> Self {
        Self {
            options,
            last: None,
            prev: None,
            status: EstimateStatus::Failed,
            holds: 0,
        }
    }

    /// The estimate for measured motor coordinates `q`, warm-started from the last converged
    /// estimate or else from `seed` (e.g. the commanded pose). Returns the solution (also
    /// when it did not converge: check `converged`).
    pub fn update(&mut self, robot: &Robot, q: &Vector8, seed: &Guess) -> &ForwardSolution {
        let zero = Vector3::zeros();
        let last = self
            .last
            .filter(|l| l.converged && self.status != EstimateStatus::Failed);
        let warm_opts = ForwardOptions {
            cold_fallback: false,
            ..self.options
        };
        let stable = |s: &ForwardSolution| !self.options.stability || s.stability.stable;
        let good = |s: &ForwardSolution| s.converged && stable(s);
        // Newton from the last estimate (extrapolated by the last step when there is one,
        // as the plant does), then from the seed (the commanded pose, where the plate
        // should be): a single start fails now and then where the plate did not move, near
        // a tension bound or a fold, and concluding "it fell" from that once moved the
        // estimate 179° while the plate stayed on its stable branch (paper-criterion
        // robot at (2, 1.75, 2.94)).
        let starts = [self.predicted(), last.map(|l| l.guess()), Some(*seed)];
        let mut best: Option<ForwardSolution> = None;
        for g in starts.iter().flatten() {
            let s = forward(robot, q, &zero, g, &warm_opts);
            let better = match &best {
                None => true,
                Some(b) => !b.converged && s.converged,
            };
            if better {
                best = Some(s);
            }
            if good(&s) {
                best = Some(s);
                break;
            }
        }
        let warm = best.expect("the seed is always a start");
        let (sol, status) = if good(&warm) {
            self.holds = 0;
            (warm, EstimateStatus::Followed)
        } else if let (false, Some(l), true) = (warm.converged, last, self.holds < MAX_HOLDS) {
            // No start converged at all: a numerical failure, not a fall (a plate that
            // falls leaves an equilibrium that still converges, unstable). Keep the last
            // estimate for a few updates before a cold start decides.
            self.holds += 1;
            self.status = EstimateStatus::Held;
            return &*self.last.insert(l);
        } else {
            self.holds = 0;
            let cold = forward_cold(robot, q, &zero, &self.options);
            match (warm.converged, cold.converged) {
                (_, true) if stable(&cold) => (cold, EstimateStatus::Fell),
                (true, _) => (warm, EstimateStatus::Unstable),
                (false, true) => (cold, EstimateStatus::Unstable),
                (false, false) => (warm, EstimateStatus::Failed),
            }
        };
        self.prev = if status == EstimateStatus::Followed {
            last
        } else {
            None
        };
        self.status = status;
        &*self.last.insert(sol)
    }

    /// `2 x_k − x_{k−1}` of the last two estimates on one branch (same slack set).
    fn predicted(&self) -> Option<Guess> {
        let (a, b) = (self.prev.as_ref()?, self.last.as_ref()?);
        if a.slack != b.slack || !b.converged || self.status != EstimateStatus::Followed {
            return None;
        }
        Some(Guess {
            pose: Pose {
                p: b.pose.p * 2.0 - a.pose.p,
                r: b.pose.r * a.pose.r.transpose() * b.pose.r,
            },
            phi: b.phi * 2.0 - a.phi,
            tensions: b.tensions * 2.0 - a.tensions,
            slack: b.slack,
        })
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
        self.prev = None;
        self.holds = 0;
        self.status = EstimateStatus::Failed;
    }
}
