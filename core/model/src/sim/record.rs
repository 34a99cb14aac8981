//! What a simulation records: one [`Tick`] of every signal per step, and the running
//! [`SimSummary`] the paper's figures are judged by.
//!
//! A tick is plain `Copy` data; [`Tick::values`] flattens it into the fixed column order of
//! [`Tick::COLUMNS`] (SI units and radians, like every output of the project), so a CSV
//! writer, a hash for determinism tests and a plot all read the same numbers. Unknown values
//! (tensions while the plate rests on its support or when no equilibrium was found) are NaN.

use super::kinetostatic_plate::PlateStatus;
use crate::control::CommandStatus;
use crate::geometry::kinematics::Pose;
use crate::{Vector3, Vector8, N_CABLES};

/// Every signal of one tick (values at the end of the tick).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Simulated time (s).
    pub t: f64,
    /// Trajectory segment index.
    pub segment: usize,
    pub on_support: bool,
    /// Desired plate position O1 (F0, m).
    pub p_des: Vector3,
    /// The plate's pose in the plant (the simulated truth: no plate sensor is modelled).
    pub pose: Pose,
    /// Parasitic inclination of the plate from the trajectory's held orientation (rad).
    pub theta_e: f64,
    /// Inclination of the pose the controller commanded (rad): 0 for the plain law.
    pub theta_e_cmd: f64,
    /// Commanded and encoder-measured motor coordinates (m).
    pub q_cmd: Vector8,
    pub q_meas: Vector8,
    /// Cable tensions (N) when the plate model knows them.
    pub tensions: Option<Vector8>,
    pub slack: [bool; N_CABLES],
    /// Desired sphere angular velocity (F0, rad/s).
    pub omega_des: Vector3,
    /// Measured: the IMU's gyro rotated to F0 with the IMU's orientation estimate.
    pub omega_meas: Vector3,
    /// The sphere's true angular velocity (F0, rad/s).
    pub omega_true: Vector3,
    /// Which omni-wheel contacts slipped during the tick.
    pub slipping: [bool; 3],
    pub plate_status: PlateStatus,
    pub command: CommandStatus,
    /// Whether the plate's equilibrium is stable, and the commanded one (when known).
    pub plate_stable: Option<bool>,
    pub command_stable: Option<bool>,
    /// The sphere centre O2 in the plant minus the commanded one, `p_des + R_ref c_s` (F0,
    /// m): the end-effector's position error, measured the same way for every law.
    pub center_error: Vector3,
    /// Angle between the sphere's true orientation `0R2` and the trajectory's target (rad).
    pub orientation_error: f64,
}

/// Number of columns of [`Tick::values`].
pub const N_COLUMNS: usize = 59;

impl Tick {
    /// Column names of [`Tick::values`], in order (the CSV header).
    pub const COLUMNS: [&'static str; N_COLUMNS] = [
        "t",
        "segment",
        "on_support",
        "p_des_x",
        "p_des_y",
        "p_des_z",
        "p_x",
        "p_y",
        "p_z",
        "roll",
        "pitch",
        "yaw",
        "theta_e",
        "theta_e_cmd",
        "q_cmd_1",
        "q_cmd_2",
        "q_cmd_3",
        "q_cmd_4",
        "q_cmd_5",
        "q_cmd_6",
        "q_cmd_7",
        "q_cmd_8",
        "q_meas_1",
        "q_meas_2",
        "q_meas_3",
        "q_meas_4",
        "q_meas_5",
        "q_meas_6",
        "q_meas_7",
        "q_meas_8",
        "t_1",
        "t_2",
        "t_3",
        "t_4",
        "t_5",
        "t_6",
        "t_7",
        "t_8",
        "slack_count",
        "omega_des_x",
        "omega_des_y",
        "omega_des_z",
        "omega_meas_x",
        "omega_meas_y",
        "omega_meas_z",
        "omega_true_x",
        "omega_true_y",
        "omega_true_z",
        "slip_1",
        "slip_2",
        "slip_3",
        "plate_status",
        "command_status",
        "plate_stable",
        "command_stable",
        "center_error_x",
        "center_error_y",
        "center_error_z",
        "orientation_error",
    ];

    /// Number of slack cables.
    pub fn slack_count(&self) -> usize {
        self.slack.iter().filter(|&&s| s).count()
    }

    /// The tick as numbers, in the order of [`Tick::COLUMNS`]. Flags are 0/1, statuses their
    /// codes ([`PlateStatus::code`], [`CommandStatus::code`]); unknown flags NaN.
    pub fn values(&self) -> [f64; N_COLUMNS] {
        let mut v = [0.0; N_COLUMNS];
        let mut i = 0;
        let mut put = |x: f64| {
            v[i] = x;
            i += 1;
        };
        put(self.t);
        put(self.segment as f64);
        put(f64::from(u8::from(self.on_support)));
        self.p_des.iter().for_each(|&x| put(x));
        self.pose.p.iter().for_each(|&x| put(x));
        crate::geometry::rotation::rpy_of(&self.pose.r)
            .iter()
            .for_each(|&x| put(x));
        put(self.theta_e);
        put(self.theta_e_cmd);
        self.q_cmd.iter().for_each(|&x| put(x));
        self.q_meas.iter().for_each(|&x| put(x));
        match &self.tensions {
            Some(t) => t.iter().for_each(|&x| put(x)),
            None => (0..N_CABLES).for_each(|_| put(f64::NAN)),
        }
        put(self.slack_count() as f64);
        self.omega_des.iter().for_each(|&x| put(x));
        self.omega_meas.iter().for_each(|&x| put(x));
        self.omega_true.iter().for_each(|&x| put(x));
        self.slipping.iter().for_each(|&s| put(f64::from(u8::from(s))));
        put(f64::from(self.plate_status.code()));
        put(f64::from(self.command.code()));
        let flag = |b: Option<bool>| b.map_or(f64::NAN, |b| f64::from(u8::from(b)));
        put(flag(self.plate_stable));
        put(flag(self.command_stable));
        self.center_error.iter().for_each(|&x| put(x));
        put(self.orientation_error);
        debug_assert_eq!(i, N_COLUMNS);
        v
    }
}

/// The figures of a run, as the paper judges its prototype (angles in radians here; the
/// command line converts to degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSummary {
    /// Ticks recorded, including the one at `t = 0`.
    pub ticks: usize,
    /// Simulated duration (s) and step rate (Hz).
    pub duration: f64,
    pub rate_hz: f64,
    /// Per F0 axis, max |ω_meas − ω_des| and its RMS over every tick (rad/s).
    pub rate_error_max: Vector3,
    pub rate_error_rms: Vector3,
    /// Largest parasitic inclination of the plate (rad).
    pub theta_e_max: f64,
    /// Largest inclination commanded (rad): `R_eq` of the kinetostatic law, 0 for the plain one.
    pub theta_e_cmd_max: f64,
    /// Smallest `min_i min(t_i − t_min, t_max − t_i)` over the ticks whose tensions are known
    /// (N): negative when a tension left the bounds (a slack cable gives `−t_min`). `None`
    /// when no tension was ever known (the plate on its support throughout).
    pub tension_margin_min: Option<f64>,
    /// Ticks with at least one slack cable, and taut → slack transitions of single cables.
    pub slack_ticks: usize,
    pub slack_events: usize,
    /// Forward solves, warm starts that failed, and ticks with no equilibrium at all.
    pub forward_solves: usize,
    pub forward_warm_failures: usize,
    pub forward_failures: usize,
    /// Ticks whose plate equilibrium was unstable (when stability is computed: with the
    /// plate model's `require_stable` only when no stable one could be found).
    pub unstable_ticks: usize,
    /// Ticks whose commanded equilibrium was unstable (kinetostatic law): the plate cannot
    /// stay where it is sent.
    pub unstable_command_ticks: usize,
    /// Ticks where the controller held its last feasible command, or could not compute one.
    pub held_commands: usize,
    pub invalid_commands: usize,
    /// Ticks where at least one omni-wheel contact slipped.
    pub slip_ticks: usize,
    /// Sphere-centre position error `|O2 − x_cmd|`: max and RMS over the ticks (m).
    pub center_error_max: f64,
    pub center_error_rms: f64,
    /// Sphere absolute orientation error (angle to the target): max and RMS (rad).
    pub orientation_error_max: f64,
    pub orientation_error_rms: f64,
}

/// Accumulates a [`SimSummary`] tick by tick (no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SummaryAccumulator {
    s: SimSummary,
    sq: Vector3,
    /// Sums of squares of the centre and orientation errors.
    sq_center: f64,
    sq_orientation: f64,
    prev_slack: [bool; N_CABLES],
    t_min: f64,
    t_max: f64,
}

impl SummaryAccumulator {
    pub fn new(rate_hz: f64, t_min: f64, t_max: f64) -> Self {
        Self {
            s: SimSummary {
                ticks: 0,
                duration: 0.0,
                rate_hz,
                rate_error_max: Vector3::zeros(),
                rate_error_rms: Vector3::zeros(),
                theta_e_max: 0.0,
                theta_e_cmd_max: 0.0,
                tension_margin_min: None,
                slack_ticks: 0,
                slack_events: 0,
                forward_solves: 0,
                forward_warm_failures: 0,
                forward_failures: 0,
                unstable_ticks: 0,
                unstable_command_ticks: 0,
                held_commands: 0,
                invalid_commands: 0,
                slip_ticks: 0,
                center_error_max: 0.0,
                center_error_rms: 0.0,
                orientation_error_max: 0.0,
                orientation_error_rms: 0.0,
            },
            sq: Vector3::zeros(),
            sq_center: 0.0,
            sq_orientation: 0.0,
            prev_slack: [false; N_CABLES],
            t_min,
            t_max,
        }
    }

    /// Adds one tick.
    pub fn add(&mut self, k: &Tick) {
        let s = &mut self.s;
        s.ticks += 1;
        s.duration = k.t;
        let e = k.omega_meas - k.omega_des;
        for a in 0..3 {
            // NaN-propagating max: a non-finite measurement must show, not vanish.
            let ea = e[a].abs();
            if ea > s.rate_error_max[a] || ea.is_nan() {
                s.rate_error_max[a] = ea;
            }
            self.sq[a] += ea * ea;
        }
        let ec = k.center_error.norm();
        if ec > s.center_error_max || ec.is_nan() {
            s.center_error_max = ec;
        }
        self.sq_center += ec * ec;
        let eo = k.orientation_error;
        if eo > s.orientation_error_max || eo.is_nan() {
            s.orientation_error_max = eo;
        }
        self.sq_orientation += eo * eo;
        s.theta_e_max = s.theta_e_max.max(k.theta_e);
        s.theta_e_cmd_max = s.theta_e_cmd_max.max(k.theta_e_cmd);
        if let Some(t) = &k.tensions {
            let m = t
                .iter()
                .map(|&ti| (ti - self.t_min).min(self.t_max - ti))
                .fold(f64::INFINITY, f64::min);
            s.tension_margin_min = Some(s.tension_margin_min.map_or(m, |x| x.min(m)));
        }
        if k.slack.iter().any(|&x| x) {
            s.slack_ticks += 1;
        }
        s.slack_events += (0..N_CABLES)
            .filter(|&i| k.slack[i] && !self.prev_slack[i])
            .count();
        self.prev_slack = k.slack;
        s.unstable_ticks += usize::from(k.plate_stable == Some(false));
        s.unstable_command_ticks += usize::from(k.command_stable == Some(false));
        match k.command {
            CommandStatus::Held => s.held_commands += 1,
            CommandStatus::Invalid => s.invalid_commands += 1,
            _ => {}
        }
        s.slip_ticks += usize::from(k.slipping.iter().any(|&x| x));
    }

    /// The summary so far, with the plate model's solve counts.
    pub fn summary(&self, solves: usize, warm_failures: usize, failures: usize) -> SimSummary {
        let mut s = self.s;
        let n = s.ticks.max(1) as f64;
        s.rate_error_rms = self.sq.map(|x| (x / n).sqrt());
        s.center_error_rms = (self.sq_center / n).sqrt();
        s.orientation_error_rms = (self.sq_orientation / n).sqrt();
        s.forward_solves = solves;
        s.forward_warm_failures = warm_failures;
        s.forward_failures = failures;
        s
    }
}
