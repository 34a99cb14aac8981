//! [`Telemetry`]: everything a display, a bridge or a recorder wants to know about the
//! robot at one instant, in one fixed-size sample. Published by the core (or, with the
//! `PLAYBACK` flag, by a player re-publishing a recording).

use iceoryx2::prelude::ZeroCopySend;

use crate::layout::pin_layout;
use crate::text::{decode_id, SOURCE_ID_LEN};
use crate::{CommandMode, Reason, SafetyState, UnknownCode, IDENTITY_QUATERNION, N_LOOPS, N_MOTORS};

/// One telemetry sample (type name `cdpr/Telemetry/v1`, 616 bytes, align 8).
///
/// Loop statistics cover the window since the previous telemetry sample, so a telemetry
/// rate below the loop rate still shows the worst tick.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cdpr/Telemetry/v1")]
#[repr(C)]
pub struct Telemetry {
    /// Core's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Telemetry sequence number.
    pub sequence: u32,
    /// The running motion mode, a [`CommandMode`] code (never `estop` or `reset`).
    pub mode: u32,
    /// A [`SafetyState`] code.
    pub safety_state: u32,
    /// A [`Reason`] code: why `safety_state` is what it is (`none` when `ok`).
    pub reason: u32,
    /// Bit mask: `FEASIBLE`, `COMPENSATION_ACTIVE`, `PLAYBACK`, and the valid bits
    /// `ESTIMATE_VALID`, `TENSIONS_MEASURED_VALID`, `SPHERE_RATE_MEASURED_VALID`,
    /// `TILT_MEASURED_VALID`.
    pub flags: u32,
    /// Sequence of the last accepted [`crate::OperatorCommand`].
    pub command_sequence: u32,
    /// Sequence of the last [`crate::DriveFeedback`] used.
    pub feedback_sequence: u32,
    /// Ticks that overran their period since the core started.
    pub overruns: u32,
    /// The source in control (NUL-padded; all zero when none is).
    pub source_id: [u8; SOURCE_ID_LEN],
    /// Commanded position of O1, F0, m.
    pub commanded_position: [f64; 3],
    /// Commanded plate orientation `0R1`, `[w, x, y, z]`.
    pub commanded_orientation: [f64; 4],
    /// Estimated position of O1 (forward kinetostatics from measured `q`), F0, m.
    pub estimated_position: [f64; 3],
    /// Estimated plate orientation `0R1`, `[w, x, y, z]`.
    pub estimated_orientation: [f64; 4],
    /// Parasitic inclination `theta_e = arccos((tr R - 1) / 2)` of the estimated
    /// orientation, rad.
    pub theta_e: f64,
    /// Inclination the model predicts the plate takes at the commanded `q`, rad.
    pub tilt_predicted: f64,
    /// Inclination measured (IMU-derived), rad (if `TILT_MEASURED_VALID`).
    pub tilt_measured: f64,
    /// Cable tensions of the commanded pose's distribution, N.
    pub tensions: [f64; N_MOTORS],
    /// Measured cable tensions, N (if `TENSIONS_MEASURED_VALID`).
    pub tensions_measured: [f64; N_MOTORS],
    /// Smallest distance of a commanded tension to its bounds, `min_i min(t_i - t_min,
    /// t_max - t_i)`, N; negative when a bound is violated.
    pub tension_margin: f64,
    /// Desired absolute sphere angular velocity, F0, rad/s.
    pub sphere_rate_desired: [f64; 3],
    /// Measured absolute sphere angular velocity, F0, rad/s
    /// (if `SPHERE_RATE_MEASURED_VALID`).
    pub sphere_rate_measured: [f64; 3],
    /// Commanded omni-wheel rates `φ̇`, rad/s.
    pub wheel_rates: [f64; N_LOOPS],
    /// Commanded motor positions `q`, m.
    pub motor_positions_commanded: [f64; N_MOTORS],
    /// Commanded motor rates `q̇`, m/s.
    pub motor_rates_commanded: [f64; N_MOTORS],
    /// Measured motor positions `q`, m.
    pub motor_positions_measured: [f64; N_MOTORS],
    /// Mean tick period over the window, ns.
    pub period_ns: u64,
    /// Largest `|period - nominal|` over the window, ns.
    pub jitter_ns: u64,
    /// Largest compute time of one tick over the window, ns.
    pub compute_ns: u64,
}

pin_layout!(Telemetry, size = 616, align = 8, {
    timestamp_ns: u64 = 0,
    sequence: u32 = 8,
    mode: u32 = 12,
    safety_state: u32 = 16,
    reason: u32 = 20,
    flags: u32 = 24,
    command_sequence: u32 = 28,
    feedback_sequence: u32 = 32,
    overruns: u32 = 36,
    source_id: [u8; 16] = 40,
    commanded_position: [f64; 3] = 56,
    commanded_orientation: [f64; 4] = 80,
    estimated_position: [f64; 3] = 112,
    estimated_orientation: [f64; 4] = 136,
    theta_e: f64 = 168,
    tilt_predicted: f64 = 176,
    tilt_measured: f64 = 184,
    tensions: [f64; 8] = 192,
    tensions_measured: [f64; 8] = 256,
    tension_margin: f64 = 320,
    sphere_rate_desired: [f64; 3] = 328,
    sphere_rate_measured: [f64; 3] = 352,
    wheel_rates: [f64; 3] = 376,
    motor_positions_commanded: [f64; 8] = 400,
    motor_rates_commanded: [f64; 8] = 464,
    motor_positions_measured: [f64; 8] = 528,
    period_ns: u64 = 592,
    jitter_ns: u64 = 600,
    compute_ns: u64 = 608,
});

impl Telemetry {
    /// The iceoryx2 type name (equal to the `#[type_name]` attribute; a test checks it).
    pub const TYPE_NAME: &'static str = "cdpr/Telemetry/v1";
    /// `size_of::<Self>()`.
    pub const SIZE: usize = 616;

    /// Flag: the commanded tensions are within bounds (the pose is wrench-feasible).
    pub const FEASIBLE: u32 = 1 << 0;
    /// Flag: tilt compensation (commanding `q` from the inverse kinetostatics' orientation
    /// rather than from `R = I`) is active.
    pub const COMPENSATION_ACTIVE: u32 = 1 << 1;
    /// Flag: this sample is re-published from a recording, not live.
    pub const PLAYBACK: u32 = 1 << 2;
    /// Valid bit: the pose estimate converged.
    pub const ESTIMATE_VALID: u32 = 1 << 3;
    /// Valid bit: `tensions_measured`.
    pub const TENSIONS_MEASURED_VALID: u32 = 1 << 4;
    /// Valid bit: `sphere_rate_measured`.
    pub const SPHERE_RATE_MEASURED_VALID: u32 = 1 << 5;
    /// Valid bit: `tilt_measured`.
    pub const TILT_MEASURED_VALID: u32 = 1 << 6;
    /// Flag: the task (end-effector) law runs: commanded positions are the sphere centre's
    /// and the sphere's absolute orientation is held (with `COMPENSATION_ACTIVE`). Added
    /// within v1: the layout is unchanged, only a bit that was always 0 is now defined.
    pub const TASK_CONTROL: u32 = 1 << 7;
    /// Flag: no equilibrium at the commanded position keeps the robot's tension margin
    /// (`[tension] margin`), so the command's tensions may sit anywhere in the bounds.
    /// Added within v1, like `TASK_CONTROL`.
    pub const MARGIN_RELAXED: u32 = 1 << 8;
    /// Flag: the plate rests on its support (bench mode, `cdpr core --support`, or an
    /// on-support trajectory segment): the command is the support pose and only the wheels
    /// move. Added within v1, like `TASK_CONTROL`.
    pub const ON_SUPPORT: u32 = 1 << 9;
    /// Every flag v1 defines.
    pub const KNOWN_FLAGS: u32 = Self::FEASIBLE
        | Self::COMPENSATION_ACTIVE
        | Self::PLAYBACK
        | Self::ESTIMATE_VALID
        | Self::TENSIONS_MEASURED_VALID
        | Self::SPHERE_RATE_MEASURED_VALID
        | Self::TILT_MEASURED_VALID
        | Self::TASK_CONTROL
        | Self::MARGIN_RELAXED
        | Self::ON_SUPPORT;

    /// Whether every bit of `flag` is set.
    pub fn has(&self, flag: u32) -> bool {
        self.flags & flag == flag
    }

    /// Sets or clears `flag`.
    pub fn set(&mut self, flag: u32, on: bool) {
        if on {
            self.flags |= flag;
        } else {
            self.flags &= !flag;
        }
    }

    /// The running mode, if its code is known.
    pub fn mode(&self) -> Result<CommandMode, UnknownCode> {
        CommandMode::from_code(self.mode)
    }

    /// The safety state, if its code is known.
    pub fn safety_state(&self) -> Result<SafetyState, UnknownCode> {
        SafetyState::from_code(self.safety_state)
    }

    /// The reason, if its code is known.
    pub fn reason(&self) -> Result<Reason, UnknownCode> {
        Reason::from_code(self.reason)
    }

    /// The source in control, if any.
    pub fn source(&self) -> Option<&str> {
        decode_id(&self.source_id)
    }

    /// Measured tensions, if valid.
    pub fn tensions_measured(&self) -> Option<&[f64; N_MOTORS]> {
        self.has(Self::TENSIONS_MEASURED_VALID)
            .then_some(&self.tensions_measured)
    }

    /// Measured sphere rate, if valid.
    pub fn sphere_rate_measured(&self) -> Option<&[f64; 3]> {
        self.has(Self::SPHERE_RATE_MEASURED_VALID)
            .then_some(&self.sphere_rate_measured)
    }

    /// Measured tilt, if valid.
    pub fn tilt_measured(&self) -> Option<f64> {
        self.has(Self::TILT_MEASURED_VALID).then_some(self.tilt_measured)
    }
}

impl Default for Telemetry {
    /// All zero with identity quaternions; mode and safety-state codes 0, which no variant
    /// has, so a never-written sample does not read as "ok".
    fn default() -> Self {
        Self {
            timestamp_ns: 0,
            sequence: 0,
            mode: 0,
            safety_state: 0,
            reason: Reason::None.code(),
            flags: 0,
            command_sequence: 0,
            feedback_sequence: 0,
            overruns: 0,
            source_id: [0; SOURCE_ID_LEN],
            commanded_position: [0.0; 3],
            commanded_orientation: IDENTITY_QUATERNION,
            estimated_position: [0.0; 3],
            estimated_orientation: IDENTITY_QUATERNION,
            theta_e: 0.0,
            tilt_predicted: 0.0,
            tilt_measured: 0.0,
            tensions: [0.0; N_MOTORS],
            tensions_measured: [0.0; N_MOTORS],
            tension_margin: 0.0,
            sphere_rate_desired: [0.0; 3],
            sphere_rate_measured: [0.0; 3],
            wheel_rates: [0.0; N_LOOPS],
            motor_positions_commanded: [0.0; N_MOTORS],
            motor_rates_commanded: [0.0; N_MOTORS],
            motor_positions_measured: [0.0; N_MOTORS],
            period_ns: 0,
            jitter_ns: 0,
            compute_ns: 0,
        }
    }
}
