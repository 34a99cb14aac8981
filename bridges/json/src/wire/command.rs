//! [`OperatorCommandJson`]: the recorded form of the commands the bridge forwards (what
//! operators *send* are the request types such as [`crate::VelocityCommand`]).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use cdpr_msgs::{CommandMode, OperatorCommand, IDENTITY_QUATERNION, SOURCE_ID_LEN, TRAJECTORY_NAME_LEN};

use crate::codes::{self, code_name, name_code};
use crate::DecodeError;

/// One operator command, field for field as `cdpr/OperatorCommand/v1`.
///
/// Every motion field is present whatever the mode (a lossless record, not a request):
/// the ones the mode does not read are zero. The orientation targets are `null` unless
/// their flag is set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OperatorCommandJson {
    /// Sender's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Per-source sequence number.
    pub sequence: u32,
    /// What the command asks for (`velocity`, `pose_target`, `trajectory`, `hold`,
    /// `estop`, `reset`).
    #[schemars(schema_with = "codes::code_schema::<CommandMode>")]
    pub mode: String,
    /// Who sent it; `null` if the id is missing or malformed (only an e-stop is obeyed
    /// then).
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_id_schema::<16>")]
    pub source_id: Option<String>,
    /// Flag bits this version does not define (absent when none); refused on decode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_flags: Option<u32>,
    /// Velocity of the plate origin O1, F0, m/s.
    pub plate_linear_velocity: [f64; 3],
    /// Angular velocity of the plate, F0, rad/s.
    pub plate_angular_velocity: [f64; 3],
    /// Absolute angular velocity of the sphere, F0, rad/s.
    pub sphere_angular_velocity: [f64; 3],
    /// Target position of O1, F0, m.
    pub plate_position: [f64; 3],
    /// Target plate orientation `0R1`, `[w, x, y, z]`, if part of the pose target.
    pub plate_orientation: Option<[f64; 4]>,
    /// Target sphere orientation `0R2`, `[w, x, y, z]`, if part of the pose target.
    pub sphere_orientation: Option<[f64; 4]>,
    /// Time to reach the pose target, s.
    pub duration_s: f64,
    /// Trajectory name, `null` if none (or malformed).
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_id_schema::<32>")]
    pub trajectory: Option<String>,
}

impl From<&OperatorCommand> for OperatorCommandJson {
    /// Total. `reserved` and an orientation whose flag is clear are dropped (the round
    /// trip restores zero and the identity quaternion, as `OperatorCommand::default`).
    fn from(c: &OperatorCommand) -> Self {
        Self {
            timestamp_ns: c.timestamp_ns,
            sequence: c.sequence,
            mode: code_name::<CommandMode>(c.mode),
            source_id: codes::decode_id(&c.source_id),
            unknown_flags: codes::unknown_bits(c.flags, OperatorCommand::KNOWN_FLAGS),
            plate_linear_velocity: c.plate_linear_velocity,
            plate_angular_velocity: c.plate_angular_velocity,
            sphere_angular_velocity: c.sphere_angular_velocity,
            plate_position: c.plate_position,
            plate_orientation: c.plate_orientation_target(),
            sphere_orientation: c.sphere_orientation_target(),
            duration_s: c.duration_s,
            trajectory: codes::decode_id(&c.trajectory),
        }
    }
}

impl TryFrom<&OperatorCommandJson> for OperatorCommand {
    type Error = DecodeError;

    /// Refuses unknown names and flags and malformed ids; does not check limits (that is
    /// `OperatorCommand::validate`, in the core).
    fn try_from(j: &OperatorCommandJson) -> Result<Self, DecodeError> {
        codes::no_unknown_flags(j.unknown_flags)?;
        let mut flags = 0;
        if j.plate_orientation.is_some() {
            flags |= OperatorCommand::PLATE_ORIENTATION;
        }
        if j.sphere_orientation.is_some() {
            flags |= OperatorCommand::SPHERE_ORIENTATION;
        }
        Ok(OperatorCommand {
            timestamp_ns: j.timestamp_ns,
            sequence: j.sequence,
            mode: name_code::<CommandMode>("mode", &j.mode)?,
            source_id: codes::encode_opt_id::<SOURCE_ID_LEN>("source_id", j.source_id.as_deref())?,
            flags,
            reserved: 0,
            plate_linear_velocity: j.plate_linear_velocity,
            plate_angular_velocity: j.plate_angular_velocity,
            sphere_angular_velocity: j.sphere_angular_velocity,
            plate_position: j.plate_position,
            plate_orientation: j.plate_orientation.unwrap_or(IDENTITY_QUATERNION),
            sphere_orientation: j.sphere_orientation.unwrap_or(IDENTITY_QUATERNION),
            duration_s: j.duration_s,
            trajectory: codes::encode_opt_id::<TRAJECTORY_NAME_LEN>("trajectory", j.trajectory.as_deref())?,
        })
    }
}
