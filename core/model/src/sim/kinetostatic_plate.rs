//! The plate on its cables, quasi-statically: forward kinetostatics every plant step.
//!
//! **Quasi-static**: the plate is taken to be in static equilibrium at every instant, at a
//! pose where gravity and the cable tensions balance for the winches' actual `q`. The moving
//! assembly's inertia and the cables' elasticity are neglected, so there are no pendulum
//! oscillations; the trajectories move the plate at under 0.3 m/s on fifth-order time laws,
//! slow beside the plate's pendulum periods, which is where this holds. Where the
//! equilibrium jumps (a fold of the branch, a cable going slack) the model jumps too, and
//! the plate rate the plant computes from successive poses shows it as a spike.
//!
//! Three choices make the model behave like a plate rather than like a root finder:
//!
//! - **Only stable equilibria.** Newton from the previous tick converges to whatever
//!   equilibrium is near, stable or not; a real plate does not stay at an unstable one. With
//!   [`KinetostaticPlate::require_stable`] (default) a warm solution that is unstable counts
//!   as a failed warm start, and the plate *falls*: [`forward_cold`] relaxes it to a minimum
//!   of its potential (a stable equilibrium) from the level start. (A relaxation from the
//!   current pose would fall more continuously; `kinetostatics` does not expose one.) This
//!   matters on the shipped robot, whose least-tilt equilibria along Trajectories 2 and 3
//!   are all unstable.
//! - **No sphere moment.** The plant hands over the wrist's `m_ext` (the sphere's friction
//!   and inertial reaction, at most `r_o μ N` ≈ 0.15 N·m per wheel by default, beside cable
//!   moments of tens of N·m). Fed back into a plate without inertia it closes an algebraic
//!   loop, plate tilt → loop strand lengths → wheel angles → sphere acceleration → moment →
//!   plate tilt, whose gain per step is about `I_s C / dt²` (sphere inertia `I_s`, the
//!   plate's rotational compliance `C`): far above 1 at 1 kHz, and the run diverges within
//!   a few ticks (checked on Trajectory 3: the tilt starts jumping at the fourth tick and
//!   reaches 180°). The plate's
//!   neglected inertia is what keeps the real loop stable, so the quasi-static plate leaves
//!   the moment out, consistently ([`KinetostaticPlate::use_sphere_moment`] turns it back on).
//!   The wrist itself still sees every moment: slip and friction are simulated there.
//! - **Failures hold.** When no equilibrium is found at all the plate is held at its last
//!   one and the tick is reported as failed ([`PlateStatus::Failed`]): the quasi-static
//!   model has no answer for that `q`, but the plant's clock, sphere and IMU must keep going,
//!   and a count of failed ticks tells more than a crash. The wheels of a held plate still
//!   follow the loops (`φ` from the strand difference at the held pose), as on the support.
//!
//! Each solve is warm-started from the previous equilibrium ([`forward`], Newton only); a
//! warm start that fails (or is unstable) runs [`forward_cold`].
//!
//! While the plate rests on its support ([`KinetostaticPlate::rest_on_support`]) no solve
//! runs: the pose is fixed and only the loops turn the wheels, as in [`FixedPlate`].

use super::plant::{FixedPlate, PlateModel, PlateSolution};
use crate::error::ModelError;
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::kinetostatics::{forward, forward_cold, ForwardOptions, ForwardSolution, ForwardStatus, Guess};
use crate::{Vector3, Vector8, N_CABLES};

/// How the last [`PlateModel::solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlateStatus {
    /// The plate rests on its support.
    OnSupport,
    /// Newton from the previous equilibrium converged (to a stable equilibrium, when
    /// stability is required and a stable one could be found).
    Warm,
    /// The equilibrium the plate was following is unstable: it fell to the stable one the
    /// cold start finds.
    Fell,
    /// The warm start did not converge; the cold start found an equilibrium.
    Recovered,
    /// No equilibrium was found (the status says why): the plate is held where it was.
    Failed(ForwardStatus),
}

impl PlateStatus {
    /// A small integer for CSV columns: 0 on support, 1 warm, 2 fell, 3 recovered, 4 failed.
    pub fn code(self) -> u8 {
        match self {
            PlateStatus::OnSupport => 0,
            PlateStatus::Warm => 1,
            PlateStatus::Fell => 2,
            PlateStatus::Recovered => 3,
            PlateStatus::Failed(_) => 4,
        }
    }
}

/// Running counts over every solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlateCounters {
    /// Forward solves attempted (ticks off the support).
    pub solves: usize,
    /// Warm starts that did not give a usable equilibrium (no convergence, or an unstable
    /// one when stability is required): the ticks that ran a cold start.
    pub warm_failures: usize,
    /// Ticks where no equilibrium was found at all.
    pub failures: usize,
}

/// What the last solve produced, beyond [`PlateSolution`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateReport {
    pub status: PlateStatus,
    /// Slack cables of the equilibrium (all false on the support or when failed).
    pub slack: [bool; N_CABLES],
    /// Whether the equilibrium is stable (`None` when not computed, on the support, failed).
    pub stable: Option<bool>,
    /// Forward iterations spent (all stages).
    pub iterations: usize,
}

/// Why the plate model could not start.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlateError {
    /// The support pose cannot be evaluated.
    #[error("support pose: {0}")]
    Support(ModelError),
    /// No equilibrium exists for the starting `q` (there is no earlier one to hold).
    #[error("no equilibrium for the initial motor coordinates (forward kinetostatics: {0:?})")]
    NoInitialEquilibrium(ForwardStatus),
}

/// Forward kinetostatics as a [`PlateModel`], with a switchable support.
#[derive(Debug, Clone)]
pub struct KinetostaticPlate {
    robot: Robot,
    /// Options of every forward solve (`cold_fallback` is managed here: off for the warm
    /// attempt, on for the retry).
    pub options: ForwardOptions,
    /// Treat an unstable equilibrium like a failed warm start: the plate falls (cold start)
    /// instead of balancing where no real plate stays. Needs `options.stability`. Default on.
    pub require_stable: bool,
    /// Pass the plant's sphere moment `m_ext` to the solves. Default off: see the module docs.
    pub use_sphere_moment: bool,
    /// Start each warm solve from the linear extrapolation of the last two equilibria of the
    /// branch (a predictor step): along a smooth path it is second-order close, which saves
    /// Newton iterations. A predicted start that fails is retried from the last equilibrium.
    /// Default on.
    pub predict: bool,
    /// The last equilibrium: the warm start, and what a failed tick holds.
    last: Option<ForwardSolution>,
    /// The one before, when `last` continued its branch (for the predictor).
    prev: Option<ForwardSolution>,
    /// Lengths at the held pose, for the wheels of a held plate.
    held_lengths: Vector8,
    support: Option<FixedPlate>,
    report: PlateReport,
    counters: PlateCounters,
}

impl KinetostaticPlate {
    /// A plate on its cables; the first solve (in [`super::Plant::new`]) starts from `start`,
    /// e.g. [`Guess::from_pose`] at the commanded pose, falling back to a cold start.
    pub fn new(robot: &Robot, options: ForwardOptions, start: Guess) -> Self {
        let mut plate = Self {
            robot: robot.clone(),
            options,
            require_stable: true,
            use_sphere_moment: false,
            predict: true,
            last: None,
            prev: None,
            held_lengths: Vector8::zeros(),
            support: None,
            report: PlateReport {
                status: PlateStatus::Warm,
                slack: [false; N_CABLES],
                stable: None,
                iterations: 0,
            },
            counters: PlateCounters::default(),
        };
        plate.set_start(start);
        plate
    }

    /// Stores `start` as a pseudo-solution: only its guess (and, should the very first solve
    /// fail, its pose) is used before a real equilibrium exists.
    fn set_start(&mut self, start: Guess) {
        self.prev = None;
        self.last = Some(ForwardSolution {
            pose: start.pose,
            phi: start.phi,
            tensions: start.tensions,
            iterations: 0,
            length_residual: f64::NAN,
            force_residual: f64::NAN,
            converged: false,
            status: ForwardStatus::MaxIterations,
            slack: start.slack,
            stability: crate::kinetostatics::Stability::unknown(),
            relaxed: false,
        });
    }

    /// Puts the plate on its support at `pose` (no solves until [`Self::lift_off`]).
    pub fn rest_on_support(&mut self, pose: Pose) -> Result<(), PlateError> {
        if self.support.as_ref().is_some_and(|s| s.pose == pose) {
            return Ok(());
        }
        self.support = Some(FixedPlate::new(&self.robot, pose).map_err(PlateError::Support)?);
        Ok(())
    }

    /// Takes the plate off its support: the next solve starts from the support pose.
    pub fn lift_off(&mut self, m_ext: &Vector3) {
        if let Some(s) = self.support.take() {
            let mut g = Guess::from_pose(&self.robot, &s.pose, &Vector3::zeros(), m_ext);
            if let Some(last) = &self.last {
                g.phi = last.phi;
            }
            self.set_start(g);
        }
    }

    pub fn on_support(&self) -> bool {
        self.support.is_some()
    }

    /// The last solve's status, slack cables and stability.
    pub fn report(&self) -> &PlateReport {
        &self.report
    }

    /// Counts over every solve so far.
    pub fn counters(&self) -> &PlateCounters {
        &self.counters
    }

    /// The last equilibrium found (not updated by failed ticks).
    pub fn last_equilibrium(&self) -> Option<&ForwardSolution> {
        self.last.as_ref().filter(|s| s.converged)
    }

    /// `2 x_k − x_{k−1}` of the last two equilibria on one branch (same slack set): the
    /// rotation by its relative rotation applied once more.
    fn predicted(&self) -> Option<Guess> {
        let (a, b) = (self.prev.as_ref()?, self.last.as_ref()?);
        if !self.predict || a.slack != b.slack {
            return None;
        }
        let r = b.pose.r * a.pose.r.transpose() * b.pose.r;
        Some(Guess {
            pose: Pose {
                p: b.pose.p * 2.0 - a.pose.p,
                r,
            },
            phi: b.phi * 2.0 - a.phi,
            tensions: b.tensions * 2.0 - a.tensions,
            slack: b.slack,
        })
    }

    fn solve_free(&mut self, q: &Vector8, m_ext_plant: &Vector3) -> PlateSolution {
        self.counters.solves += 1;
        let m_ext = if self.use_sphere_moment {
            *m_ext_plant
        } else {
            Vector3::zeros()
        };
        let guess = match &self.last {
            Some(l) => l.guess(),
            None => Guess::cold(&self.robot, q, &m_ext),
        };
        let warm_opts = ForwardOptions {
            cold_fallback: false,
            ..self.options
        };
        let predicted = self.predicted();
        let mut warm = forward(
            &self.robot,
            q,
            &m_ext,
            predicted.as_ref().unwrap_or(&guess),
            &warm_opts,
        );
        let mut iterations = warm.iterations;
        if !warm.converged && predicted.is_some() {
            warm = forward(&self.robot, q, &m_ext, &guess, &warm_opts);
            iterations += warm.iterations;
        }
        let unstable = |s: &ForwardSolution| self.options.stability && !s.stability.stable;
        let (sol, status) = if warm.converged && !(self.require_stable && unstable(&warm)) {
            (Some(warm), PlateStatus::Warm)
        } else {
            self.counters.warm_failures += 1;
            let cold = forward_cold(&self.robot, q, &m_ext, &self.options);
            iterations += cold.iterations;
            match (warm.converged, cold.converged) {
                (true, true) if unstable(&cold) => (Some(warm), PlateStatus::Warm),
                (true, true) => (Some(cold), PlateStatus::Fell),
                (true, false) => (Some(warm), PlateStatus::Warm),
                (false, true) => (Some(cold), PlateStatus::Recovered),
                (false, false) => (None, PlateStatus::Failed(cold.status)),
            }
        };
        if let Some(s) = sol {
            let continued = status == PlateStatus::Warm && self.last.is_some_and(|l| l.converged);
            self.prev = if continued { self.last } else { None };
            self.last = Some(s);
            self.report = PlateReport {
                status,
                slack: s.slack,
                stable: self.options.stability.then_some(s.stability.stable),
                iterations,
            };
            return PlateSolution {
                pose: s.pose,
                phi: s.phi,
                tensions: Some(s.tensions),
            };
        }
        self.counters.failures += 1;
        self.prev = None;
        self.report = PlateReport {
            status,
            slack: [false; N_CABLES],
            stable: None,
            iterations,
        };
        let held = self.last.map_or(guess.pose, |l| l.pose);
        if let Ok(c) = self.robot.cables(&held) {
            self.held_lengths = c.lengths;
        }
        PlateSolution {
            pose: held,
            phi: super::wheel_angles_from_loops(&self.robot, q, &self.held_lengths),
            tensions: None,
        }
    }
}

impl PlateModel for KinetostaticPlate {
    /// Never returned by [`PlateModel::solve`]: a failed tick holds the plate (module docs).
    type Error = std::convert::Infallible;

    fn solve(&mut self, q: &Vector8, m_ext: &Vector3) -> Result<PlateSolution, Self::Error> {
        if let Some(s) = &mut self.support {
            self.report = PlateReport {
                status: PlateStatus::OnSupport,
                slack: [false; N_CABLES],
                stable: None,
                iterations: 0,
            };
            return s.solve(q, m_ext);
        }
        Ok(self.solve_free(q, m_ext))
    }
}

/// Whether the plate model found an equilibrium for `q0`, for a plant that must start from
/// one: `Err` names the forward status when it did not.
pub fn check_start(plate: &KinetostaticPlate) -> Result<(), PlateError> {
    match plate.report.status {
        PlateStatus::Failed(st) => Err(PlateError::NoInitialEquilibrium(st)),
        _ => Ok(()),
    }
}
