//! [`DriveSetpointJson`] and [`DriveFeedbackJson`]: the recorded forms of the drive
//! streams (a recording of both lets a session be analysed or a drive replayed).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use cdpr_msgs::{DriveFeedback, DriveSetpoint, IDENTITY_QUATERNION, N_MOTORS};

use crate::codes;
use crate::DecodeError;

/// Motor setpoints for one tick, field for field as `cdpr/DriveSetpoint/v1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DriveSetpointJson {
    /// Core's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Core's setpoint sequence number.
    pub sequence: u32,
    /// Sequence of the drive feedback this tick used.
    pub feedback_sequence: u32,
    /// The drive shall follow the setpoint; `false`: stop and hold (brake).
    pub enable: bool,
    /// Flag bits this version does not define (absent when none); refused on decode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_flags: Option<u32>,
    /// Motor positions `q`, m.
    pub motor_positions: [f64; N_MOTORS],
    /// Motor rates `q̇`, m/s.
    pub motor_rates: [f64; N_MOTORS],
}

impl From<&DriveSetpoint> for DriveSetpointJson {
    /// Total; `reserved` is dropped (restored as zero).
    fn from(s: &DriveSetpoint) -> Self {
        Self {
            timestamp_ns: s.timestamp_ns,
            sequence: s.sequence,
            feedback_sequence: s.feedback_sequence,
            enable: s.enabled(),
            unknown_flags: codes::unknown_bits(s.flags, DriveSetpoint::KNOWN_FLAGS),
            motor_positions: s.motor_positions,
            motor_rates: s.motor_rates,
        }
    }
}

impl TryFrom<&DriveSetpointJson> for DriveSetpoint {
    type Error = DecodeError;

    /// Refuses unknown flags; does not check limits (that is `DriveSetpoint::validate`).
    fn try_from(j: &DriveSetpointJson) -> Result<Self, DecodeError> {
        codes::no_unknown_flags(j.unknown_flags)?;
        Ok(DriveSetpoint {
            timestamp_ns: j.timestamp_ns,
            sequence: j.sequence,
            feedback_sequence: j.feedback_sequence,
            flags: if j.enable { DriveSetpoint::ENABLE } else { 0 },
            reserved: 0,
            motor_positions: j.motor_positions,
            motor_rates: j.motor_rates,
        })
    }
}

/// Motor and sensor readings, field for field as `cdpr/DriveFeedback/v1`; each optional
/// sensor block is `null` unless its valid bit is set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DriveFeedbackJson {
    /// Drive's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Drive's feedback sequence number.
    pub sequence: u32,
    /// Sequence of the last setpoint the drive applied.
    pub setpoint_sequence: u32,
    /// Valid bits this version does not define (absent when none); refused on decode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_flags: Option<u32>,
    /// Drive-specific fault code, 0 = none.
    pub fault: u32,
    /// Measured motor positions `q`, m.
    pub motor_positions: [f64; N_MOTORS],
    /// Measured motor rates `q̇`, m/s.
    pub motor_rates: [f64; N_MOTORS],
    /// Measured cable tensions, N.
    pub tensions: Option<[f64; N_MOTORS]>,
    /// Sphere IMU angular velocity, sphere frame F2, rad/s.
    pub imu_gyro: Option<[f64; 3]>,
    /// Sphere IMU specific force, F2, m/s².
    pub imu_accel: Option<[f64; 3]>,
    /// Sphere IMU orientation estimate `0R2`, `[w, x, y, z]`.
    pub imu_orientation: Option<[f64; 4]>,
}

impl From<&DriveFeedback> for DriveFeedbackJson {
    /// Total; a block whose valid bit is clear is dropped (restored as zero, or identity
    /// for the orientation, as `DriveFeedback::default`).
    fn from(f: &DriveFeedback) -> Self {
        Self {
            timestamp_ns: f.timestamp_ns,
            sequence: f.sequence,
            setpoint_sequence: f.setpoint_sequence,
            unknown_flags: codes::unknown_bits(f.valid, DriveFeedback::KNOWN_VALID),
            fault: f.fault,
            motor_positions: f.motor_positions,
            motor_rates: f.motor_rates,
            tensions: f.tensions().copied(),
            imu_gyro: f.imu_gyro().copied(),
            imu_accel: f.imu_accel().copied(),
            imu_orientation: f.imu_orientation().copied(),
        }
    }
}

impl TryFrom<&DriveFeedbackJson> for DriveFeedback {
    type Error = DecodeError;

    /// Refuses unknown valid bits; a `Some` block sets its valid bit.
    fn try_from(j: &DriveFeedbackJson) -> Result<Self, DecodeError> {
        codes::no_unknown_flags(j.unknown_flags)?;
        let bit = |present: bool, bit: u32| if present { bit } else { 0 };
        Ok(DriveFeedback {
            timestamp_ns: j.timestamp_ns,
            sequence: j.sequence,
            setpoint_sequence: j.setpoint_sequence,
            valid: bit(j.tensions.is_some(), DriveFeedback::TENSIONS)
                | bit(j.imu_gyro.is_some(), DriveFeedback::IMU_GYRO)
                | bit(j.imu_accel.is_some(), DriveFeedback::IMU_ACCEL)
                | bit(j.imu_orientation.is_some(), DriveFeedback::IMU_ORIENTATION),
            fault: j.fault,
            motor_positions: j.motor_positions,
            motor_rates: j.motor_rates,
            tensions: j.tensions.unwrap_or([0.0; N_MOTORS]),
            imu_gyro: j.imu_gyro.unwrap_or([0.0; 3]),
            imu_accel: j.imu_accel.unwrap_or([0.0; 3]),
            imu_orientation: j.imu_orientation.unwrap_or(IDENTITY_QUATERNION),
        })
    }
}
