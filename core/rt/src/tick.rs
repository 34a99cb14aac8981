//! [`CoreTick`]: one tick of the core loop from plain data to plain data.
//!
//! No transport, no clock, no allocation: the loop hands in the injected clock `now_ns`, the
//! commands that arrived since the last tick and the newest drive feedback
//! ([`TickInputs`]), and reads back the drive setpoint, the telemetry sample and the events
//! of the tick ([`TickOutputs`], overwritten in place). Everything the tick needs (a robot
//! clone, the controller, the solvers' warm starts) is made once in [`CoreTick::new`].
//!
//! One tick, top to bottom (the order of [`CoreTick::step`]):
//! 1. **feedback**: the newest [`DriveFeedback`], if new, is validated; a valid one feeds the
//!    safety watchdog and the estimate: forward kinetostatics warm-started from the last
//!    estimate on the stable branch (`PlateEstimator`: a plate falls from an unstable
//!    equilibrium, so must its estimate), and the sphere's absolute rate `ω = 0R2 · gyro`
//!    from the IMU;
//! 2. **commands**: each one is validated (`cdpr-msgs`), stale sequences are refused, e-stop,
//!    reset and hold go to the safety state machine, and the newest valid motion command
//!    becomes the active one. A refused command only produces an event naming the field;
//! 3. **safety** (`cdpr_model::control::safety`): follow, stop at the deceleration limit, or hold
//!    (before the drive's first valid feedback: wait at rest, disabled, reason
//!    `feedback_lost`, without latching a fault);
//! 4. **shaping** (`cdpr_model::control::shaping`): the active command, or a stop, becomes a plate
//!    position/velocity and a sphere rate within the velocity and acceleration limits;
//! 5. **workspace**: the shaped position must lie in the config's box with a capacity margin
//!    (plate mode, `R = I`: the static workspace of `docs/model.md`) of at least the safety
//!    minimum; otherwise the setpoint stays at the last good position, at rest, and the
//!    reason `workspace_clamp` is reported;
//! 6. **control** (`cdpr_model::control`): inverse kinetostatics (warm) for the least-tilt
//!    equilibrium, wheel rates that cancel the plate's own rotation, and `q`, `q̇`;
//! 7. **out**: the drive setpoint (`ENABLE` clear on e-stop; none at all on a feedback
//!    fault), the telemetry sample, and the events.
//!
//! Telemetry notes:
//! - **loop statistics** cover the last [`STATS_WINDOW`] ticks (the current one included):
//!   `period_ns` is their mean period, `jitter_ns` the largest `|period - nominal|`,
//!   `compute_ns` the largest compute time (as measured by the loop and handed in through
//!   [`TickInputs::last_compute_ns`], so it lags by one tick); `overruns` counts the ticks
//!   whose compute time exceeded the nominal period since the core started.
//! - **`reason`** is `drive_fault` while the drive reports a non-zero fault code (such
//!   feedback is not used: the drive is treated as lost, so the feedback watchdog faults).
//! - **`tilt_measured`** is the parasitic inclination `theta_e` of the plate orientation
//!   estimated by forward kinetostatics from the *measured* motor positions. The IMU sits
//!   in the sphere, which the omni-wheels turn freely (and with slip) relative to the plate,
//!   and the core has no measurement of that relative orientation, so the plate's tilt is
//!   not derivable from the IMU; `tilt_predicted` is the same quantity at the commanded `q`.
//!
//! Re-sync: a reset that clears a fault (e.g. after the drive or `cdpr sim` restarted)
//! moves the setpoint to the pose estimated from the fresh feedback, at rest, so the plate
//! does not jump back to where the setpoint was when the feedback was lost.
//!
//! Trajectory mode: [`CoreTick::with_trajectories`] takes the trajectories (loaded once, at
//! start). A `trajectory` command names one; an unknown name is rejected with
//! `unknown_trajectory`. The setpoint first goes to the trajectory's start within the
//! shaping limits, then follows [`Trajectory::sample`] at `now - start` through the
//! controller (event `trajectory_started`), and holds the final state when it ends (event
//! `trajectory_finished`; the mode stays `trajectory` until another command). As for every
//! motion mode, the operator keeps the command watchdog fed by repeating the command: the
//! same name again continues (or keeps holding the end), it never restarts the playback;
//! another mode, or a safety stop, ends trajectory mode (a stop mid-playback reports
//! `trajectory_finished` with the safety reason).

use cdpr_model::control::safety::{Decision, Safety, SafetyConfig, SafetyState as ModelState};
use cdpr_model::control::shaping::{ShapeLimits, Shaper};
use cdpr_model::control::trajectory::{Setpoint, Trajectory};
use cdpr_model::control::{
    AnyController, CommandStatus, ControlInput, ControlOutput, Controller, ControllerKind,
};
use cdpr_model::geometry::rotation::{exp_so3, theta_e};
use cdpr_model::kinetostatics::{ForwardOptions, ForwardSolution, Guess, PlateEstimator};
use cdpr_model::sim::wheel_angles_from_loops;
use cdpr_model::tension::{Method, Mode, TensionSolver};
use cdpr_model::{Matrix3, Pose, Robot, Vector3, Vector8, N_CABLES, N_LOOPS};
mod inputs;
mod lifecycle;
mod stats;
mod telemetry;

pub use lifecycle::{
    BUMPLESS_RATE_M_S, RESTART_POSITION_TOLERANCE_M, RESTART_RATE_TOLERANCE_M_S, SHUTDOWN_STOP_MAX_S,
};
use stats::LoopStats;
pub use stats::STATS_WINDOW;

use crate::convert::{arr3, arr8, newer, reason_code, state_code};
use cdpr_model::geometry::rotation::{matrix_of, quaternion_of};
use cdpr_msgs::{
    CommandLimits, CommandMode, DriveFeedback, DriveLimits, DriveSetpoint, Event, EventKind, OperatorCommand,
    Reason, Rejection, Telemetry, SOURCE_ID_LEN,
};

const _: () = assert!(N_CABLES == cdpr_msgs::N_MOTORS && N_LOOPS == cdpr_msgs::N_LOOPS);

/// Capacity margin (N) above the minimum at which a workspace clamp is over.
pub const CLAMP_HYSTERESIS_N: f64 = 0.5;

/// How far (m) a target or a trajectory's plate position may lie from the support in bench
/// mode and still count as on it: the support's own placement tolerance. ASSUMPTION: 1 mm.
pub const SUPPORT_TOLERANCE_M: f64 = 1e-3;
/// How far (Frobenius norm of `R − I`, ≈ rad) a trajectory's held plate orientation may be
/// from level in bench mode. ASSUMPTION: 1 mrad.
pub const SUPPORT_TOLERANCE_RAD: f64 = 1e-3;

/// Most events one tick reports; more are counted in [`TickOutputs::events_dropped`].
pub const MAX_EVENTS: usize = 16;

/// Everything a tick is configured with. Build it with [`TickConfig::for_robot`] and adjust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickConfig {
    /// Nominal tick period, ns (1 kHz: 1,000,000).
    pub period_ns: u64,
    pub shape: ShapeLimits,
    pub safety: SafetyConfig,
    pub command_limits: CommandLimits,
    pub drive_limits: DriveLimits,
    pub controller: ControllerKind,
    /// Where the setpoint starts (plate position, F0, m).
    pub home: Vector3,
    /// Bench mode: the plate is clamped level on a support at this position (F0, m), as
    /// for the paper's Trajectory 1. Every setpoint is then on the support (the command is
    /// the support pose, only the wheels turn the sphere), the support is home, and a
    /// command that would move the plate is refused with `plate_on_support`.
    pub support: Option<Vector3>,
    /// Forward kinetostatics options of the pose estimate (stability must be on for the
    /// estimator to follow a falling plate).
    pub estimate: ForwardOptions,
}

impl TickConfig {
    /// Defaults for `robot` at `rate_hz`: shaping and safety defaults of the model, command
    /// ranges from the shaping limits and the workspace box, the kinetostatic controller,
    /// home at the centre of the workspace box.
    pub fn for_robot(robot: &Robot, rate_hz: f64) -> Self {
        let shape = ShapeLimits::default();
        let p_min = robot.workspace_min;
        let p_max = robot.workspace_max;
        Self {
            period_ns: (1e9 / rate_hz).round() as u64,
            shape,
            safety: SafetyConfig::default(),
            command_limits: CommandLimits {
                max_plate_speed: 2.0 * shape.v_max,
                // The plate's rotation is not commandable (8 motors, 9 DOF).
                max_plate_angular_speed: 0.0,
                max_sphere_angular_speed: 2.0 * shape.w_max,
                position_min: [p_min.x, p_min.y, p_min.z],
                position_max: [p_max.x, p_max.y, p_max.z],
                min_duration_s: 0.05,
                max_duration_s: 3600.0,
                quaternion_tolerance: 1e-3,
            },
            drive_limits: DriveLimits {
                // Loops pay out `l ∓ r_d φ` and the sphere turns without limit.
                position_min: [-1e4; N_CABLES],
                position_max: [1e4; N_CABLES],
                max_rate: 20.0,
                tension_min: -0.1 * robot.t_max,
                tension_max: 2.0 * robot.t_max,
                max_gyro: 100.0,
                max_accel: 1000.0,
                quaternion_tolerance: 1e-3,
            },
            controller: ControllerKind::Kinetostatic,
            home: (p_min + p_max) * 0.5,
            support: None,
            // Stability on: the estimator must tell an unstable branch (which no real plate
            // stays on) from the stable one the plate falls to (`PlateEstimator`).
            estimate: ForwardOptions::default(),
        }
    }
}

/// What arrived since the previous tick.
#[derive(Debug, Clone, Copy)]
pub struct TickInputs<'a> {
    /// Commands received since the previous tick, oldest first.
    pub commands: &'a [OperatorCommand],
    /// The newest drive feedback received (the same sample again is ignored).
    pub feedback: Option<&'a DriveFeedback>,
    /// The loop's measurement of the previous tick's compute time, ns (0 if unknown).
    pub last_compute_ns: u64,
}

/// What a tick produces; overwritten by every [`CoreTick::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutputs {
    /// The setpoint for the drive, valid if `publish_setpoint`.
    pub setpoint: DriveSetpoint,
    /// False while the drive feedback is lost: no new setpoints until reset.
    pub publish_setpoint: bool,
    pub telemetry: Telemetry,
    events: [Event; MAX_EVENTS],
    n_events: usize,
    /// Events that did not fit this tick.
    pub events_dropped: u32,
}

impl Default for TickOutputs {
    fn default() -> Self {
        Self {
            setpoint: DriveSetpoint::default(),
            publish_setpoint: false,
            telemetry: Telemetry::default(),
            events: [Event::default(); MAX_EVENTS],
            n_events: 0,
            events_dropped: 0,
        }
    }
}

impl TickOutputs {
    /// The events of the tick, in order.
    pub fn events(&self) -> &[Event] {
        &self.events[..self.n_events]
    }
}

/// The motion the operator asked for last.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Active {
    Hold,
    Velocity {
        v: Vector3,
        w: Vector3,
    },
    Target {
        p: Vector3,
    },
    /// Playing trajectory `index`; `start_ns` is `None` while going to its start;
    /// `finished` once it ended (it then holds its final state).
    Trajectory {
        index: usize,
        start_ns: Option<u64>,
        finished: bool,
    },
}

impl Active {
    fn mode(&self) -> CommandMode {
        match self {
            Active::Hold => CommandMode::Hold,
            Active::Velocity { .. } => CommandMode::Velocity,
            Active::Target { .. } => CommandMode::PoseTarget,
            Active::Trajectory { .. } => CommandMode::Trajectory,
        }
    }
}

/// The core's tick: state and scratch, made once.
#[derive(Debug, Clone)]
pub struct CoreTick {
    robot: Robot,
    cfg: TickConfig,
    safety: Safety,
    shaper: Shaper,
    controller: AnyController,
    control: ControlOutput,
    /// Drive wheel angles minus the controller's (set by a re-sync after a drive restart)
    /// and the motor offset they make: the drive gets `q_cmd + q_offset`.
    phi_offset: Vector3,
    q_offset: Vector8,
    /// Bumpless-transfer offset after the reset of a restart (`lifecycle`), decaying to 0.
    bumpless: Vector8,
    /// A shutdown was requested, and has started: only e-stops are taken (`lifecycle`).
    shutdown_requested: bool,
    shutting_down: bool,
    tension: TensionSolver,
    active: Active,
    /// Last shaped position inside the workspace, and its capacity margin.
    last_good: Vector3,
    last_margin: f64,
    clamped: bool,
    /// Braking before the workspace boundary (look-ahead, `brake_before_boundary`).
    braking: bool,
    /// Last accepted command: source and sequence (stale check) and sequence for telemetry.
    last_source: [u8; SOURCE_ID_LEN],
    last_sequence: Option<u32>,
    control_source: [u8; SOURCE_ID_LEN],
    /// Feedback.
    feedback: Option<DriveFeedback>,
    feedback_rejection: Option<Rejection>,
    feedback_fault: u32,
    estimate: Option<ForwardSolution>,
    estimator: PlateEstimator,
    /// Bench mode: the support pose and the cable lengths there (for the wheel angles);
    /// `None` without a support, or when the support pose is out of the robot's reach.
    bench: Option<(Pose, Vector8)>,
    sphere_rate: Option<Vector3>,
    tilt_measured: Option<f64>,
    /// The sphere orientation the shaped rates add up to (`0R2` target, from the identity at
    /// start): what the task law aims the sphere at, so that it follows the operator's
    /// rates without drifting.
    sphere_target: Matrix3,
    /// Clock and statistics.
    last_now: Option<u64>,
    started: bool,
    overruns: u32,
    stats: LoopStats,
    /// The trajectories a `trajectory` command can name (loaded at start).
    trajectories: Vec<(String, Trajectory)>,
    /// This tick's trajectory sample while one plays.
    trajectory_sp: Option<Setpoint>,
    setpoint_seq: u32,
    telemetry_seq: u32,
    event_seq: u32,
}

impl CoreTick {
    /// A tick for `robot` (cloned once here) with `cfg`. Starts stopped at `cfg.home`.
    pub fn new(robot: &Robot, mut cfg: TickConfig) -> Self {
        if let Some(s) = cfg.support {
            cfg.home = s;
        }
        let controller = AnyController::new(cfg.controller, robot);
        let mut tick = Self {
            robot: robot.clone(),
            cfg,
            safety: Safety::new(cfg.safety),
            shaper: Shaper::at(cfg.home),
            controller,
            control: ControlOutput::at_rest(Vector8::zeros()),
            phi_offset: Vector3::zeros(),
            q_offset: Vector8::zeros(),
            bumpless: Vector8::zeros(),
            shutdown_requested: false,
            shutting_down: false,
            tension: TensionSolver::new(robot),
            active: Active::Hold,
            last_good: cfg.home,
            last_margin: f64::NAN,
            clamped: false,
            braking: false,
            last_source: [0; SOURCE_ID_LEN],
            last_sequence: None,
            control_source: [0; SOURCE_ID_LEN],
            feedback: None,
            feedback_rejection: None,
            feedback_fault: 0,
            estimate: None,
            estimator: PlateEstimator::new(cfg.estimate),
            bench: cfg.support.and_then(|p| {
                let pose = Pose::at(p);
                robot.cables(&pose).ok().map(|c| (pose, c.lengths))
            }),
            sphere_rate: None,
            tilt_measured: None,
            sphere_target: Matrix3::identity(),
            last_now: None,
            started: false,
            overruns: 0,
            stats: LoopStats::new(),
            trajectories: Vec::new(),
            trajectory_sp: None,
            setpoint_seq: 0,
            telemetry_seq: 0,
            event_seq: 0,
        };
        tick.last_margin = tick.margin_at(&cfg.home).unwrap_or(f64::NAN);
        tick.command_at_home();
        tick
    }

    /// A tick that can also play `trajectories` (name, trajectory), e.g. loaded at start
    /// from a directory. Names are matched exactly against a command's `trajectory`.
    pub fn with_trajectories(
        robot: &Robot,
        cfg: TickConfig,
        trajectories: Vec<(String, Trajectory)>,
    ) -> Self {
        let mut tick = Self::new(robot, cfg);
        tick.trajectories = trajectories;
        tick
    }

    /// Names of the trajectories this tick can play.
    pub fn trajectory_names(&self) -> impl Iterator<Item = &str> {
        self.trajectories.iter().map(|(n, _)| n.as_str())
    }

    /// The command the core would send at home, at rest (what a drive should start at).
    fn command_at_home(&mut self) {
        let input = ControlInput {
            dt: self.cfg.period_ns as f64 * 1e-9,
            setpoint: self.setpoint(0.0),
            q_measured: Vector8::zeros(),
            sphere_orientation: None,
            sphere_gyro: None,
            plate_measured: None,
        };
        self.controller.step(&input, &mut self.control);
    }

    /// The motor coordinates the core commands at rest at home: a drive (or the simulator)
    /// that starts there sees no jump on the first setpoint.
    pub fn home_motor_positions(&self) -> [f64; N_CABLES] {
        arr8(&(self.control.q_cmd + self.q_offset))
    }

    /// The configuration.
    pub fn config(&self) -> &TickConfig {
        &self.cfg
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    fn setpoint(&self, t: f64) -> Setpoint {
        let sp = self.free_setpoint(t);
        match self.cfg.support {
            // Commands that would move the plate were refused (`take_command`), so this
            // only says what the support does: hold the plate level where it is.
            Some(p) => Setpoint {
                plate_position: p,
                plate_velocity: Vector3::zeros(),
                plate_acceleration: Vector3::zeros(),
                plate_orientation: Matrix3::identity(),
                on_support: true,
                ..sp
            },
            None => sp,
        }
    }

    fn free_setpoint(&self, t: f64) -> Setpoint {
        if let Some(sp) = &self.trajectory_sp {
            // The shaped (and workspace-checked) position; the rest from the trajectory.
            return Setpoint {
                t,
                plate_position: self.shaper.position,
                plate_velocity: self.shaper.velocity,
                sphere_omega: self.shaper.sphere_rate,
                sphere_orientation_target: self.sphere_target,
                ..*sp
            };
        }
        Setpoint {
            t,
            segment: 0,
            plate_position: self.shaper.position,
            plate_velocity: self.shaper.velocity,
            plate_acceleration: Vector3::zeros(),
            plate_orientation: Matrix3::identity(),
            sphere_omega: self.shaper.sphere_rate,
            sphere_omega_dot: Vector3::zeros(),
            sphere_orientation_target: self.sphere_target,
            on_support: false,
        }
    }

    /// Capacity margin (plate mode, `R = I`) at `p`, `None` outside the box or the
    /// static workspace.
    fn margin_at(&mut self, p: &Vector3) -> Option<f64> {
        if !self.robot.in_workspace_box(p) {
            return None;
        }
        let ev = self.robot.eval(&Pose::at(*p), &Vector3::zeros()).ok()?;
        self.tension.capacity_margin(&self.robot, &ev, Mode::Plate)
    }

    fn push_event(&mut self, out: &mut TickOutputs, mut e: Event) {
        if out.n_events == MAX_EVENTS {
            out.events_dropped += 1;
            return;
        }
        e.sequence = self.event_seq;
        self.event_seq = self.event_seq.wrapping_add(1);
        e.mode = self.active.mode().code();
        if e.previous_mode == 0 {
            e.previous_mode = e.mode;
        }
        let state = state_code(self.safety.state()).code();
        e.safety_state = state;
        if e.previous_safety_state == 0 {
            e.previous_safety_state = state;
        }
        out.events[out.n_events] = e;
        out.n_events += 1;
    }

    /// One tick at `now_ns` (injected monotonic clock). Allocation-free.
    pub fn step(&mut self, now_ns: u64, inputs: &TickInputs, out: &mut TickOutputs) {
        out.n_events = 0;
        out.events_dropped = 0;
        let nominal = self.cfg.period_ns as f64 * 1e-9;
        let (dt, period_ns) = match self.last_now {
            Some(t0) if now_ns > t0 => {
                let p = now_ns - t0;
                ((p as f64 * 1e-9).min(10.0 * nominal), p)
            }
            Some(_) => (0.0, 0),
            None => (nominal, self.cfg.period_ns),
        };
        self.last_now = Some(now_ns);
        if self.started && inputs.last_compute_ns > self.cfg.period_ns {
            self.overruns = self.overruns.wrapping_add(1);
        }
        self.stats.push(period_ns, inputs.last_compute_ns);
        self.trajectory_sp = None;
        self.start_shutdown(now_ns, out);

        self.take_feedback(now_ns, inputs.feedback, out);
        for cmd in inputs.commands {
            self.take_command(now_ns, cmd, out);
        }

        // Safety decides from the setpoint about to be held and its margin. Until the first
        // valid feedback ever arrives (core started before the drive) the core waits at
        // rest, disabled, instead of latching a feedback fault nobody could have avoided.
        let waiting = self.feedback.is_none();
        let (decision, transition) = if waiting {
            (Decision::Hold, None)
        } else {
            self.safety.tick(now_ns, self.shaper.at_rest(), self.last_margin)
        };
        match decision {
            Decision::Follow => {
                let before = self.shaper;
                match self.active {
                    Active::Velocity { v, w } => self.shaper.velocity(&v, &w, dt, &self.cfg.shape),
                    Active::Target { p } => self.shaper.target(&p, dt, &self.cfg.shape),
                    Active::Hold => self.shaper.stop(dt, &self.cfg.shape),
                    Active::Trajectory { index, start_ns, .. } => self.play(now_ns, index, start_ns, dt, out),
                }
                if matches!(self.active, Active::Velocity { .. } | Active::Target { .. }) {
                    self.brake_before_boundary(&before, now_ns, dt, out);
                }
            }
            Decision::Stop => {
                self.abort_trajectory(now_ns, out);
                self.shaper.stop(dt, &self.cfg.shape)
            }
            Decision::Hold => {
                if !waiting {
                    self.abort_trajectory(now_ns, out);
                }
                self.shaper.velocity = Vector3::zeros();
                self.shaper.sphere_rate = Vector3::zeros();
            }
        }
        if let Some(t) = transition {
            let kind = match t.to {
                ModelState::EstopLatched => EventKind::EstopLatched,
                _ if matches!(
                    t.from,
                    ModelState::EstopLatched | ModelState::Fault | ModelState::Restarted
                ) && t.to == ModelState::Stopped =>
                {
                    EventKind::Reset
                }
                _ => EventKind::SafetyChanged,
            };
            let mut e = Event::new(kind, reason_code(t.reason), 0, now_ns);
            e.previous_safety_state = state_code(t.from).code();
            self.push_event(out, e);
        }

        self.keep_in_workspace(now_ns, out);

        let enable = decision != Decision::Hold;
        if decision != Decision::Hold {
            // The shaped rate holds over the tick: its exact rotation.
            self.sphere_target = exp_so3(&(self.shaper.sphere_rate * dt)) * self.sphere_target;
            let input = ControlInput {
                dt,
                setpoint: self.setpoint(now_ns as f64 * 1e-9),
                q_measured: self
                    .feedback
                    .map(|f| Vector8::from_column_slice(&f.motor_positions) - self.q_offset - self.bumpless)
                    .unwrap_or_else(Vector8::zeros),
                // Validated on receipt (finite, unit within the drive limits).
                sphere_orientation: self.feedback.and_then(|f| f.imu_orientation().map(matrix_of)),
                sphere_gyro: self
                    .feedback
                    .and_then(|f| f.imu_gyro().map(|g| Vector3::from(*g))),
                plate_measured: self.estimate.filter(|e| e.converged).map(|e| e.pose),
            };
            self.controller.step(&input, &mut self.control);
            self.decay_bumpless(dt);
        }
        let valid_command = self.control.status != CommandStatus::Invalid;

        // Setpoint.
        let sp = &mut out.setpoint;
        sp.timestamp_ns = now_ns;
        sp.sequence = self.setpoint_seq;
        sp.feedback_sequence = self.feedback.map_or(0, |f| f.sequence);
        sp.flags = if enable && valid_command {
            DriveSetpoint::ENABLE
        } else {
            0
        };
        sp.reserved = 0;
        sp.motor_positions = arr8(&self.motor_setpoint());
        sp.motor_rates = if sp.flags != 0 {
            arr8(&self.control.q_dot_ff)
        } else {
            [0.0; N_CABLES]
        };
        if let Err(r) = sp.validate(&self.cfg.drive_limits) {
            sp.flags = 0;
            sp.motor_rates = [0.0; N_CABLES];
            let e = Event::rejected(&r, 0, 0, now_ns);
            self.push_event(out, e);
        }
        out.publish_setpoint = waiting || self.safety.state() != ModelState::Fault;
        if out.publish_setpoint {
            self.setpoint_seq = self.setpoint_seq.wrapping_add(1);
        }

        self.fill_telemetry(now_ns, out);
        self.started = true;
    }
}
