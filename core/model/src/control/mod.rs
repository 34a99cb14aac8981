//! Controllers: once per tick, a trajectory [`Setpoint`] becomes winch commands `q`.
//!
//! The robot's eight winches are position-controlled by their drives, so a controller here
//! is a feedforward law: it decides which motor coordinates (and which rates, as velocity
//! feedforward for the drives) realise the desired plate position and sphere rate. Two
//! laws, one question: how much of the plate's under-actuation the command knows about.
//!
//! - [`PlainController`]: what the paper's prototype did. `q` from inverse *kinematics* at
//!   the desired position with `R = I`, wheel angles integrated from the desired sphere
//!   rate as if the plate never turned (`φ̇ = J_w⁻¹ ω_des`). The plate then settles wherever
//!   gravity puts it for that `q` (tilted: the parasitic inclination), and the sphere turns
//!   with the plate on top of what the wheels give it.
//! - [`KinetostaticController`]: inverse *kinetostatics* each tick (warm-started) for the
//!   least-tilt equilibrium orientation `R_eq` at the desired position, `q` from that pose,
//!   and wheel rates that cancel the plate's own rotation along the path:
//!   `ω_rel (F1) = R_eqᵀ (ω_des − ω_plate)`, with `ω_plate` the rate of `R_eq` (finite
//!   difference of successive ticks).
//!
//! While the plate rests on its support (`Setpoint::on_support`, Trajectory 1) both laws
//! command the support pose itself and only the wheels move: there is no equilibrium to
//! choose, the support holds the plate.
//!
//! Both are pure and allocation-free: plain data in ([`ControlInput`], with the tick length
//! injected), plain data out ([`ControlOutput`], overwritten in place), every piece of
//! scratch made at construction. Nothing reads a clock.
//!
//! Beside the laws, what the real-time tick needs around them: [`trajectory`] (the
//! fifth-order setpoints a law follows), [`shaping`] (velocity- and acceleration-limited
//! command shaping) and [`safety`] (the loop's safety state machine).

mod frame;
mod kinetostatic;
mod plain;
pub mod safety;
pub mod shaping;
mod task;
#[cfg(test)]
mod tests;
pub mod trajectory;

pub use frame::{MappedFrame, PlateFrame, FRAME_JUMP, FRAME_TIME_CONSTANT};
pub use kinetostatic::KinetostaticController;
pub use plain::PlainController;
pub use task::TaskController;

use crate::control::trajectory::Setpoint;
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::kinetostatics::{InverseOptions, InverseSolution};
use crate::{Matrix3, Vector3, Vector8};
use std::fmt;
use std::str::FromStr;

/// What a controller is given each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput {
    /// Length of the tick the command is for (s). The first call of a fresh controller
    /// ignores it (it sets the initial command); later calls integrate wheel angles over it.
    pub dt: f64,
    /// The trajectory at the end of the tick.
    pub setpoint: Setpoint,
    /// Encoder readings of the winches (m). The laws here are feedforward (the winch
    /// drives close the position loops) and do not read them; they are part of the
    /// signature so a feedback law fits the same slot.
    pub q_measured: Vector8,
    /// The sphere's orientation `0R2` as last measured (the IMU's estimate), when there is
    /// one. Only the task law reads it, to close the loop on the sphere's absolute
    /// orientation; the other laws are feedforward.
    pub sphere_orientation: Option<Matrix3>,
    /// The IMU's gyro (F2, rad/s) of the same sample: smooth where the orientation estimate
    /// jitters, biased where it is not, so the task law fuses the two.
    pub sphere_gyro: Option<Vector3>,
    /// The plate pose estimated from `q_measured` (forward kinetostatics on the stable
    /// branch, [`crate::kinetostatics::PlateEstimator`]), when the estimate converged. The
    /// kinetostatic and task laws turn the sphere in this frame ([`PlateFrame`]); the plain
    /// law, the paper's, ignores it.
    pub plate_measured: Option<Pose>,
}

/// How a tick's command came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CommandStatus {
    /// Computed as the law says.
    Ok,
    /// The plate rests on its support: `q` from the support pose, only the wheels move.
    OnSupport,
    /// Inverse kinetostatics found no equilibrium in bounds: the last feasible plate pose
    /// is held (the wheels keep following the desired rate). Before any feasible solution
    /// the `R = I` pose is used instead, as the plain law would.
    Held,
    /// The pose could not be evaluated (a zero-length cable, a non-finite setpoint): the
    /// previous command is repeated unchanged.
    Invalid,
}

impl CommandStatus {
    /// A small integer for CSV columns: 0 ok, 1 on support, 2 held, 3 invalid.
    pub fn code(self) -> u8 {
        match self {
            CommandStatus::Ok => 0,
            CommandStatus::OnSupport => 1,
            CommandStatus::Held => 2,
            CommandStatus::Invalid => 3,
        }
    }
}

/// A controller's command for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// Motor coordinates to command (m).
    pub q_cmd: Vector8,
    /// Their rates (m/s), the drives' velocity feedforward: `q̇ = −Wᵀ ξ` at the commanded pose.
    pub q_dot_ff: Vector8,
    /// Commanded wheel angles (rad) and rates (rad/s).
    pub phi: Vector3,
    pub phi_dot: Vector3,
    /// The plate pose `q_cmd` was computed at: `R = I` (plain), `R_eq` (kinetostatic), or
    /// the support pose.
    pub pose: Pose,
    /// The plate angular velocity (F0) the wheel rates compensate (zero for the plain law).
    pub plate_omega: Vector3,
    pub status: CommandStatus,
    /// Whether the commanded equilibrium is stable (kinetostatic law, when known).
    pub stable: Option<bool>,
    /// Solver iterations spent this tick (inverse kinetostatics; 0 for the plain law).
    pub iterations: usize,
    /// No equilibrium kept the robot's tension margin (`[tension] margin`) at the
    /// commanded position: the command's tensions may lie anywhere within the bounds.
    pub margin_relaxed: bool,
}

impl ControlOutput {
    /// An output at rest at `q` (what a controller overwrites on its first tick).
    pub fn at_rest(q: Vector8) -> Self {
        Self {
            q_cmd: q,
            q_dot_ff: Vector8::zeros(),
            phi: Vector3::zeros(),
            phi_dot: Vector3::zeros(),
            pose: Pose::at(Vector3::zeros()),
            plate_omega: Vector3::zeros(),
            status: CommandStatus::Ok,
            stable: None,
            iterations: 0,
            margin_relaxed: false,
        }
    }
}

/// The interface of a control law.
pub trait Controller {
    /// Writes the command for the tick ending at `input.setpoint.t` into `out`.
    /// Allocation-free.
    fn step(&mut self, input: &ControlInput, out: &mut ControlOutput);
}

/// Which law to run (the `--controller` flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ControllerKind {
    /// The paper's prototype: inverse kinematics at `R = I`.
    #[default]
    Plain,
    /// Inverse kinetostatics: the least-tilt equilibrium and plate-rotation compensation.
    Kinetostatic,
    /// End-effector task control: the equilibrium that puts the sphere centre on the
    /// command, and wheel increments that land the sphere's absolute orientation on target.
    Task,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 3] = [
        ControllerKind::Plain,
        ControllerKind::Kinetostatic,
        ControllerKind::Task,
    ];

    /// The command-line spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Plain => "plain",
            ControllerKind::Kinetostatic => "kinetostatic",
            ControllerKind::Task => "task",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An unknown spelling of a [`ControllerKind`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown controller `{0}` (expected one of: plain, kinetostatic, task)")]
pub struct ParseControllerError(String);

impl FromStr for ControllerKind {
    type Err = ParseControllerError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ControllerKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| ParseControllerError(s.to_string()))
    }
}

/// Either law, dispatched without a box (so a simulation holding one stays plain data).
/// Both variants carry a robot clone (a few KB, built once), so the size gap clippy warns
/// about is not worth an indirection.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
pub enum AnyController {
    Plain(PlainController),
    Kinetostatic(KinetostaticController),
    Task(TaskController),
}

impl AnyController {
    /// A fresh controller of the given kind for `robot`.
    pub fn new(kind: ControllerKind, robot: &Robot) -> Self {
        match kind {
            ControllerKind::Plain => AnyController::Plain(PlainController::new(robot)),
            ControllerKind::Kinetostatic => AnyController::Kinetostatic(KinetostaticController::new(robot)),
            ControllerKind::Task => AnyController::Task(TaskController::new(robot)),
        }
    }

    /// Whether the law reads the measurements of [`ControlInput`] (the task law closes the
    /// loop on the sphere's orientation; it and the kinetostatic law turn the sphere in the
    /// measured plate frame), so it cannot be run ahead of the plant.
    pub fn reads_feedback(&self) -> bool {
        !matches!(self, AnyController::Plain(_))
    }

    pub fn kind(&self) -> ControllerKind {
        match self {
            AnyController::Plain(_) => ControllerKind::Plain,
            AnyController::Kinetostatic(_) => ControllerKind::Kinetostatic,
            AnyController::Task(_) => ControllerKind::Task,
        }
    }
}

impl Controller for AnyController {
    fn step(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        match self {
            AnyController::Plain(c) => c.step(input, out),
            AnyController::Kinetostatic(c) => c.step(input, out),
            AnyController::Task(c) => c.step(input, out),
        }
    }
}

/// Shared by both laws: the wheel angle integrator and the command at a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct WheelIntegrator {
    pub phi: Vector3,
    pub phi_dot: Vector3,
    pub started: bool,
}

impl WheelIntegrator {
    pub fn new() -> Self {
        Self {
            phi: Vector3::zeros(),
            phi_dot: Vector3::zeros(),
            started: false,
        }
    }

    /// Advances the wheel angles to the new rate by the trapezoidal rule (exact for the
    /// piecewise-linear rate between ticks); the first call only records the rate.
    pub fn advance(&mut self, phi_dot: Vector3, dt: f64) {
        if self.started && dt > 0.0 && dt.is_finite() {
            self.phi += (self.phi_dot + phi_dot) * (0.5 * dt);
        }
        self.phi_dot = phi_dot;
        self.started = true;
    }
}

/// The fractions of the tension margin tried, in order, where the whole margin does not fit
/// (the last, 0, is the bounds themselves).
const RELAXED_MARGIN: [f64; 2] = [0.5, 0.0];

/// What the two equilibrium laws keep between ticks: the last feasible inverse solution
/// (the warm start, and what is held when a tick finds none) and the one of the tick before
/// when both were feasible (for the predictor).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct EquilibriumTrack {
    pub last: Option<InverseSolution>,
    pub prev: Option<InverseSolution>,
    /// The last solve had to relax the tension margin.
    pub relaxed: bool,
}

impl EquilibriumTrack {
    /// `2 z_k − z_{k−1}` for the rotation vector, tensions and multipliers of the last two
    /// solutions, when both came from consecutive ticks with the same status: a predictor
    /// step, second-order close along a smooth path, which saves SQP iterations.
    fn predicted(&self) -> Option<InverseSolution> {
        let (a, b) = (self.prev?, self.last?);
        if a.status != b.status {
            return None;
        }
        let mut g = b;
        g.rotation = b.rotation * 2.0 - a.rotation;
        g.tensions = b.tensions * 2.0 - a.tensions;
        g.multipliers = b.multipliers * 2.0 - a.multipliers;
        Some(g)
    }

    /// One tick's solve by `solve(guess, options)`: from the predicted start without
    /// restarts first (when `predict`), and, if that fails, from the last solution with
    /// `options` (restarts included), so prediction never costs a solution. With a tension
    /// margin in `options`, a tick where nothing balances with the margin is solved again
    /// with half of it, then without it (the margin is *relaxed*, and the tick says so);
    /// while it stays relaxed the margin is only tried warm, and only the last step
    /// restarts, so a stretch without it does not pay for restarts every tick. Returns the solution, the iterations spent and whether the margin was relaxed.
    pub fn solve(
        &mut self,
        predict: bool,
        options: &InverseOptions,
        solve: impl Fn(Option<&InverseSolution>, &InverseOptions) -> InverseSolution,
    ) -> (InverseSolution, usize, bool) {
        let with_margin = InverseOptions {
            restarts: options.restarts && !self.relaxed,
            ..*options
        };
        let (mut inv, mut iterations) = self.solve_with(predict, &with_margin, &solve);
        let mut relaxed = false;
        // Relaxed in steps, so the command keeps as much of the margin as some equilibrium
        // has: half of it absorbs most servo lag where the whole does not fit.
        for factor in RELAXED_MARGIN {
            if inv.feasible || options.tension_margin <= 0.0 {
                break;
            }
            let partial = InverseOptions {
                tension_margin: options.tension_margin * factor,
                restarts: options.restarts && factor == 0.0,
                ..*options
            };
            let (r, it) = self.solve_with(predict, &partial, &solve);
            iterations += it;
            if r.feasible {
                inv = r;
                relaxed = true;
            }
        }
        self.relaxed = relaxed;
        (inv, iterations, relaxed)
    }

    fn solve_with(
        &self,
        predict: bool,
        options: &InverseOptions,
        solve: &impl Fn(Option<&InverseSolution>, &InverseOptions) -> InverseSolution,
    ) -> (InverseSolution, usize) {
        let predicted = self.predicted().filter(|_| predict);
        let mut inv = match &predicted {
            Some(pred) => solve(
                Some(pred),
                &InverseOptions {
                    restarts: false,
                    ..*options
                },
            ),
            None => solve(self.last.as_ref(), options),
        };
        let mut iterations = inv.iterations;
        if !inv.feasible && predicted.is_some() {
            inv = solve(self.last.as_ref(), options);
            iterations += inv.iterations;
        }
        (inv, iterations)
    }

    /// Records a tick's solution: a feasible one extends the track; otherwise the predictor
    /// chain breaks and the last feasible solution (if any) is returned, to be held.
    pub fn record(&mut self, inv: &InverseSolution) -> Option<&InverseSolution> {
        if inv.feasible {
            self.prev = self.last;
            self.last = Some(*inv);
        } else {
            self.prev = None;
        }
        self.last.as_ref()
    }
}

/// A tick's command before it is turned into motor coordinates by [`write_command`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Command {
    pub pose: Pose,
    pub status: CommandStatus,
    /// Velocity of the plate origin, the plate's and the sphere's absolute angular
    /// velocity (F0), and the wheel rates.
    pub v: Vector3,
    pub plate_omega: Vector3,
    pub sphere_omega: Vector3,
    pub phi_dot: Vector3,
    pub stable: Option<bool>,
    pub iterations: usize,
    pub margin_relaxed: bool,
}

/// Fills `out` with `cmd` at wheel angles `phi`: `q` and `q̇` at the pose, or, when the pose
/// cannot be evaluated, the previous `q` kept (velocity feedforward zeroed) and the tick
/// flagged [`CommandStatus::Invalid`].
pub(crate) fn write_command(robot: &Robot, phi: &Vector3, cmd: &Command, out: &mut ControlOutput) {
    match command_at(robot, &cmd.pose, phi, &cmd.v, &cmd.plate_omega, &cmd.sphere_omega) {
        Some((q, q_dot)) => {
            out.q_cmd = q;
            out.q_dot_ff = q_dot;
            out.pose = cmd.pose;
            out.status = cmd.status;
        }
        None => {
            out.q_dot_ff.fill(0.0);
            out.status = CommandStatus::Invalid;
        }
    }
    out.phi = *phi;
    out.phi_dot = cmd.phi_dot;
    out.plate_omega = cmd.plate_omega;
    out.stable = cmd.stable;
    out.iterations = cmd.iterations;
    out.margin_relaxed = cmd.margin_relaxed;
}

/// The plate's angular velocity (F0) from the orientation commanded on the tick before,
/// `log(R_k R_(k−1)ᵀ) / dt`: a backward difference, half a tick late, which is why it is
/// cheap and needs no derivative of the optimiser. Zero on the first tick.
pub(crate) fn plate_rate(prev: Option<Matrix3>, r: &Matrix3, dt: f64, started: bool) -> Vector3 {
    match prev {
        Some(r0) if started && dt > 0.0 && dt.is_finite() => {
            crate::geometry::rotation::log_so3(&(r * r0.transpose())) / dt
        }
        _ => Vector3::zeros(),
    }
}

/// Wheel rates for an absolute sphere rate `omega` (F0) on a plate at orientation `r` that
/// turns at `plate_omega` (F0): `φ̇ = J_w⁻¹ Rᵀ (ω − ω_plate)`.
pub(crate) fn wheel_rates(robot: &Robot, r: &Matrix3, omega: &Vector3, plate_omega: &Vector3) -> Vector3 {
    robot.wrist.wheel_rates(&(r.transpose() * (omega - plate_omega)))
}

/// `q` and its rate at `pose` with wheel angles `phi`, for the twist `[v; ω_plate; ω − ω_plate]`
/// (F0). `None` when the pose cannot be evaluated.
pub(crate) fn command_at(
    robot: &Robot,
    pose: &Pose,
    phi: &Vector3,
    v: &Vector3,
    plate_omega: &Vector3,
    sphere_omega: &Vector3,
) -> Option<(Vector8, Vector8)> {
    let ev = robot.eval(pose, &Vector3::zeros()).ok()?;
    let q = robot.motor_coordinates_from_lengths(&ev.cables.lengths, phi);
    let twist = crate::Twist {
        v: *v,
        omega: *plate_omega,
        omega_rel: sphere_omega - plate_omega,
    };
    let q_dot = robot.motor_rates(&ev.w, &twist);
    (q.iter().chain(q_dot.iter()).all(|x| x.is_finite())).then_some((q, q_dot))
}

/// The pose the support holds the plate at during an `on_support` segment: the desired
/// position with the trajectory's held orientation.
pub fn support_pose(sp: &Setpoint) -> Pose {
    Pose {
        p: sp.plate_position,
        r: sp.plate_orientation,
    }
}
