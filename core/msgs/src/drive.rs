//! The drive streams: [`DriveSetpoint`] (core → drive) and [`DriveFeedback`]
//! (drive → core). A drive is the simulator or real winch electronics; either implements
//! the same two services, so the core never knows which one it runs.
//!
//! Motor coordinates are those of `docs/model.md`: `q_i`, cable paid out by winch `i` from
//! the reference configuration, m (loops included: `q = l ∓ r_d φ`), rates in m/s.

use iceoryx2::prelude::ZeroCopySend;

use crate::layout::pin_layout;
use crate::validate::{self, names3, names4, names8, Rejection};
use crate::{Reason, IDENTITY_QUATERNION, N_MOTORS};

/// Motor setpoints for one tick (type name `cdpr/DriveSetpoint/v1`, 152 bytes, align 8).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("cdpr/DriveSetpoint/v1")]
#[repr(C)]
pub struct DriveSetpoint {
    /// Core's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Core's setpoint sequence number.
    pub sequence: u32,
    /// Sequence of the [`DriveFeedback`] this tick used, so the drive can measure the
    /// loop's latency and notice it is running open loop.
    pub feedback_sequence: u32,
    /// Bit mask of `ENABLE`; other bits are refused.
    pub flags: u32,
    /// Write zero; ignored by v1 readers.
    pub reserved: u32,
    /// Motor positions `q`, m.
    pub motor_positions: [f64; N_MOTORS],
    /// Motor rates `q̇`, m/s (feed-forward; the drive may interpolate with them).
    pub motor_rates: [f64; N_MOTORS],
}

pin_layout!(DriveSetpoint, size = 152, align = 8, {
    timestamp_ns: u64 = 0,
    sequence: u32 = 8,
    feedback_sequence: u32 = 12,
    flags: u32 = 16,
    reserved: u32 = 20,
    motor_positions: [f64; 8] = 24,
    motor_rates: [f64; 8] = 88,
});

/// Motor and sensor readings (type name `cdpr/DriveFeedback/v1`, 296 bytes, align 8).
///
/// Optional blocks (tensions, each IMU part) count only when their bit of `valid` is set;
/// otherwise their content is ignored, never checked, and hidden by the accessors, so a
/// drive without a sensor need not invent values for it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("cdpr/DriveFeedback/v1")]
#[repr(C)]
pub struct DriveFeedback {
    /// Drive's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Drive's feedback sequence number.
    pub sequence: u32,
    /// Sequence of the last [`DriveSetpoint`] the drive applied.
    pub setpoint_sequence: u32,
    /// Bit mask of `TENSIONS`, `IMU_GYRO`, `IMU_ACCEL`, `IMU_ORIENTATION`.
    pub valid: u32,
    /// Drive-specific fault code, 0 = none. Not a rejection: a fault is a valid report,
    /// on which the core goes to `fault` with reason `drive_fault`.
    pub fault: u32,
    /// Measured motor positions `q`, m.
    pub motor_positions: [f64; N_MOTORS],
    /// Measured motor rates `q̇`, m/s.
    pub motor_rates: [f64; N_MOTORS],
    /// Measured cable tensions, N (if `TENSIONS`).
    pub tensions: [f64; N_MOTORS],
    /// Sphere IMU angular velocity, sphere frame F2, rad/s (if `IMU_GYRO`).
    pub imu_gyro: [f64; 3],
    /// Sphere IMU specific force, F2, m/s² (if `IMU_ACCEL`).
    pub imu_accel: [f64; 3],
    /// Sphere IMU orientation estimate `0R2`, quaternion `[w, x, y, z]`
    /// (if `IMU_ORIENTATION`).
    pub imu_orientation: [f64; 4],
}

pin_layout!(DriveFeedback, size = 296, align = 8, {
    timestamp_ns: u64 = 0,
    sequence: u32 = 8,
    setpoint_sequence: u32 = 12,
    valid: u32 = 16,
    fault: u32 = 20,
    motor_positions: [f64; 8] = 24,
    motor_rates: [f64; 8] = 88,
    tensions: [f64; 8] = 152,
    imu_gyro: [f64; 3] = 216,
    imu_accel: [f64; 3] = 240,
    imu_orientation: [f64; 4] = 264,
});

/// What a drive can do and what its sensors can plausibly read. Robot-specific: no
/// `Default`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveLimits {
    /// Lowest motor position per motor, m.
    pub position_min: [f64; N_MOTORS],
    /// Highest motor position per motor, m.
    pub position_max: [f64; N_MOTORS],
    /// Largest `|q̇_i|`, m/s.
    pub max_rate: f64,
    /// Lowest plausible measured tension, N (slightly negative allows sensor offset).
    pub tension_min: f64,
    /// Highest plausible measured tension, N.
    pub tension_max: f64,
    /// Largest plausible `|imu_gyro|`, rad/s.
    pub max_gyro: f64,
    /// Largest plausible `|imu_accel|`, m/s².
    pub max_accel: f64,
    /// Largest accepted `| |q| - 1 |` of `imu_orientation`.
    pub quaternion_tolerance: f64,
}

const MOTOR_POSITIONS: [&str; 8] = names8!("motor_positions");
const MOTOR_RATES: [&str; 8] = names8!("motor_rates");
const TENSIONS: [&str; 8] = names8!("tensions");
const IMU_GYRO: [&str; 3] = names3!("imu_gyro");
const IMU_ACCEL: [&str; 3] = names3!("imu_accel");
const IMU_ORIENTATION: [&str; 4] = names4!("imu_orientation");

impl DriveSetpoint {
    /// The iceoryx2 type name (equal to the `#[type_name]` attribute; a test checks it).
    pub const TYPE_NAME: &'static str = "cdpr/DriveSetpoint/v1";
    /// `size_of::<Self>()`.
    pub const SIZE: usize = 152;

    /// Flag: the drive shall follow the setpoint. Clear: the drive shall stop and hold
    /// (brake) whatever the positions say, which is how the core's e-stop reaches the motors.
    pub const ENABLE: u32 = 1 << 0;
    /// Every flag v1 defines.
    pub const KNOWN_FLAGS: u32 = Self::ENABLE;

    /// Whether `ENABLE` is set.
    pub fn enabled(&self) -> bool {
        self.flags & Self::ENABLE != 0
    }

    /// Refuses a setpoint the drive must not apply, naming the first bad field: unknown
    /// flags, non-finite values, positions outside `[position_min, position_max]`, rates
    /// above `max_rate`. Allocation-free.
    pub fn validate(&self, limits: &DriveLimits) -> Result<(), Rejection> {
        validate::known_bits(self.flags, Self::KNOWN_FLAGS, "flags")?;
        let (nf, bad) = (Reason::NonFiniteSetpoint, Reason::OutOfRangeSetpoint);
        validate::finite(&self.motor_positions, &MOTOR_POSITIONS, nf)?;
        validate::finite(&self.motor_rates, &MOTOR_RATES, nf)?;
        let (min, max) = (&limits.position_min, &limits.position_max);
        validate::within(&self.motor_positions, min, max, &MOTOR_POSITIONS, bad)?;
        validate::abs_at_most(&self.motor_rates, limits.max_rate, &MOTOR_RATES, bad)
    }
}

impl DriveFeedback {
    /// The iceoryx2 type name (equal to the `#[type_name]` attribute; a test checks it).
    pub const TYPE_NAME: &'static str = "cdpr/DriveFeedback/v1";
    /// `size_of::<Self>()`.
    pub const SIZE: usize = 296;

    /// Valid bit: `tensions` were measured.
    pub const TENSIONS: u32 = 1 << 0;
    /// Valid bit: `imu_gyro` was measured.
    pub const IMU_GYRO: u32 = 1 << 1;
    /// Valid bit: `imu_accel` was measured.
    pub const IMU_ACCEL: u32 = 1 << 2;
    /// Valid bit: `imu_orientation` was estimated.
    pub const IMU_ORIENTATION: u32 = 1 << 3;
    /// Every valid bit v1 defines.
    pub const KNOWN_VALID: u32 = Self::TENSIONS | Self::IMU_GYRO | Self::IMU_ACCEL | Self::IMU_ORIENTATION;

    fn has(&self, bit: u32) -> bool {
        self.valid & bit != 0
    }

    /// Measured tensions, if valid.
    pub fn tensions(&self) -> Option<&[f64; N_MOTORS]> {
        self.has(Self::TENSIONS).then_some(&self.tensions)
    }

    /// IMU angular velocity (F2), if valid.
    pub fn imu_gyro(&self) -> Option<&[f64; 3]> {
        self.has(Self::IMU_GYRO).then_some(&self.imu_gyro)
    }

    /// IMU specific force (F2), if valid.
    pub fn imu_accel(&self) -> Option<&[f64; 3]> {
        self.has(Self::IMU_ACCEL).then_some(&self.imu_accel)
    }

    /// IMU orientation estimate `0R2`, if valid.
    pub fn imu_orientation(&self) -> Option<&[f64; 4]> {
        self.has(Self::IMU_ORIENTATION).then_some(&self.imu_orientation)
    }

    /// Refuses feedback the core must not estimate from, naming the first bad field:
    /// unknown valid bits, non-finite values, motor positions or rates outside the drive's
    /// limits, and, for the blocks marked valid only, implausible tensions, IMU rates and
    /// accelerations, and a non-unit orientation. Allocation-free.
    pub fn validate(&self, limits: &DriveLimits) -> Result<(), Rejection> {
        validate::known_bits(self.valid, Self::KNOWN_VALID, "valid")?;
        let (nf, bad) = (Reason::NonFiniteFeedback, Reason::OutOfRangeFeedback);
        validate::finite(&self.motor_positions, &MOTOR_POSITIONS, nf)?;
        validate::finite(&self.motor_rates, &MOTOR_RATES, nf)?;
        if let Some(t) = self.tensions() {
            validate::finite(t, &TENSIONS, nf)?;
        }
        if let Some(g) = self.imu_gyro() {
            validate::finite(g, &IMU_GYRO, nf)?;
        }
        if let Some(a) = self.imu_accel() {
            validate::finite(a, &IMU_ACCEL, nf)?;
        }
        if let Some(q) = self.imu_orientation() {
            validate::finite(q, &IMU_ORIENTATION, nf)?;
        }

        let (min, max) = (&limits.position_min, &limits.position_max);
        validate::within(&self.motor_positions, min, max, &MOTOR_POSITIONS, bad)?;
        validate::abs_at_most(&self.motor_rates, limits.max_rate, &MOTOR_RATES, bad)?;
        if let Some(t) = self.tensions() {
            let (lo, hi) = ([limits.tension_min; N_MOTORS], [limits.tension_max; N_MOTORS]);
            validate::within(t, &lo, &hi, &TENSIONS, bad)?;
        }
        if let Some(g) = self.imu_gyro() {
            validate::norm_at_most(g, limits.max_gyro, "imu_gyro", bad)?;
        }
        if let Some(a) = self.imu_accel() {
            validate::norm_at_most(a, limits.max_accel, "imu_accel", bad)?;
        }
        if let Some(q) = self.imu_orientation() {
            validate::unit_quaternion(q, limits.quaternion_tolerance, "imu_orientation", bad)?;
        }
        Ok(())
    }
}

impl Default for DriveFeedback {
    /// All zero, no optional block valid, identity IMU orientation.
    fn default() -> Self {
        Self {
            timestamp_ns: 0,
            sequence: 0,
            setpoint_sequence: 0,
            valid: 0,
            fault: 0,
            motor_positions: [0.0; N_MOTORS],
            motor_rates: [0.0; N_MOTORS],
            tensions: [0.0; N_MOTORS],
            imu_gyro: [0.0; 3],
            imu_accel: [0.0; 3],
            imu_orientation: IDENTITY_QUATERNION,
        }
    }
}
