//! [`TruthJson`]: the JSON form of `cdpr/Truth/v1`, the simulated plant's ground truth, as
//! recorded and as published for remote observers.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use cdpr_msgs::{Truth, N_LOOPS, N_MOTORS};

use crate::codes;
use crate::DecodeError;

/// The simulated plant's true state, field for field as `cdpr/Truth/v1`; flag bits are
/// booleans. F0, SI units, quaternions `[w, x, y, z]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TruthJson {
    /// Drive's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Sequence of the drive feedback published with this state.
    pub feedback_sequence: u32,
    /// A cable is slack.
    pub slack: bool,
    /// The plate fell this cycle (left an unstable equilibrium).
    pub fell: bool,
    /// Which omni-wheels slip on the sphere.
    pub slipping: [bool; N_LOOPS],
    /// The drive is braking (not following setpoints). Absent in older recordings: false.
    #[serde(default)]
    pub braked: bool,
    /// The plate is clamped on its support (tensions unknown, 0). Absent in older
    /// recordings: false.
    #[serde(default)]
    pub on_support: bool,
    /// Flag bits this version does not define (absent when none); refused on decode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_flags: Option<u32>,
    /// Plate origin O1, m.
    pub plate_position: [f64; 3],
    /// Plate orientation `0R1`.
    pub plate_orientation: [f64; 4],
    /// Plate angular velocity, rad/s.
    pub plate_angular_velocity: [f64; 3],
    /// Sphere centre O2, m.
    pub sphere_center: [f64; 3],
    /// Sphere orientation `0R2`.
    pub sphere_orientation: [f64; 4],
    /// Sphere absolute angular velocity, rad/s.
    pub sphere_angular_velocity: [f64; 3],
    /// Sphere angular velocity relative to the plate, rad/s.
    pub sphere_relative_velocity: [f64; 3],
    /// Slip speed at each omni-wheel contact, m/s.
    pub wheel_slip: [f64; N_LOOPS],
    /// Omni-wheel angles, rad.
    pub wheel_angles: [f64; N_LOOPS],
    /// True cable tensions, N.
    pub tensions: [f64; N_MOTORS],
    /// True motor positions, m.
    pub motor_positions: [f64; N_MOTORS],
    /// Parasitic inclination of the true plate orientation, rad.
    pub theta_e: f64,
}

impl From<&Truth> for TruthJson {
    /// Total.
    fn from(t: &Truth) -> Self {
        Self {
            timestamp_ns: t.timestamp_ns,
            feedback_sequence: t.feedback_sequence,
            slack: t.has(Truth::SLACK),
            fell: t.has(Truth::FELL),
            slipping: std::array::from_fn(|k| t.has(Truth::SLIP_1 << k)),
            braked: t.has(Truth::BRAKED),
            on_support: t.has(Truth::ON_SUPPORT),
            unknown_flags: codes::unknown_bits(t.flags, Truth::KNOWN_FLAGS),
            plate_position: t.plate_position,
            plate_orientation: t.plate_orientation,
            plate_angular_velocity: t.plate_angular_velocity,
            sphere_center: t.sphere_center,
            sphere_orientation: t.sphere_orientation,
            sphere_angular_velocity: t.sphere_angular_velocity,
            sphere_relative_velocity: t.sphere_relative_velocity,
            wheel_slip: t.wheel_slip,
            wheel_angles: t.wheel_angles,
            tensions: t.tensions,
            motor_positions: t.motor_positions,
            theta_e: t.theta_e,
        }
    }
}

impl TryFrom<&TruthJson> for Truth {
    type Error = DecodeError;

    /// Refuses unknown flag bits.
    fn try_from(j: &TruthJson) -> Result<Self, DecodeError> {
        codes::no_unknown_flags(j.unknown_flags)?;
        let mut t = Truth {
            timestamp_ns: j.timestamp_ns,
            feedback_sequence: j.feedback_sequence,
            flags: 0,
            plate_position: j.plate_position,
            plate_orientation: j.plate_orientation,
            plate_angular_velocity: j.plate_angular_velocity,
            sphere_center: j.sphere_center,
            sphere_orientation: j.sphere_orientation,
            sphere_angular_velocity: j.sphere_angular_velocity,
            sphere_relative_velocity: j.sphere_relative_velocity,
            wheel_slip: j.wheel_slip,
            wheel_angles: j.wheel_angles,
            tensions: j.tensions,
            motor_positions: j.motor_positions,
            theta_e: j.theta_e,
        };
        t.set(Truth::SLACK, j.slack);
        t.set(Truth::FELL, j.fell);
        t.set(Truth::BRAKED, j.braked);
        t.set(Truth::ON_SUPPORT, j.on_support);
        for (k, s) in j.slipping.iter().enumerate() {
            t.set(Truth::SLIP_1 << k, *s);
        }
        Ok(t)
    }
}
