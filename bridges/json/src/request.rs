//! What remote operators put on `cdpr/<robot>/cmd/<kind>`: one small request type per key,
//! rather than one tagged command, so that a client's payload only holds what that command
//! needs and a typo'd field is an error, not a silently ignored extra.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use cdpr_msgs::{OperatorCommand, SOURCE_ID_LEN, TRAJECTORY_NAME_LEN};

use crate::codes;
use crate::{decode, DecodeError, DecodeErrorKind};

/// Velocity teleoperation: plate twist and sphere angular velocity (put on `cmd/velocity`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VelocityCommand {
    /// The operator's id (1–16 of `[A-Za-z0-9_-]`); must hold control.
    #[schemars(schema_with = "codes::req_id_schema::<16>")]
    pub operator: String,
    /// The operator's own sequence number, for its bookkeeping and the bridge's
    /// coalescing; the bridge numbers forwarded commands itself.
    pub seq: Option<u32>,
    /// Velocity of the plate origin O1, F0, m/s.
    pub plate_linear_velocity: [f64; 3],
    /// Angular velocity of the plate, F0, rad/s (default zero).
    #[serde(default)]
    pub plate_angular_velocity: [f64; 3],
    /// Absolute angular velocity of the sphere, F0, rad/s (default zero).
    #[serde(default)]
    pub sphere_angular_velocity: [f64; 3],
}

/// Move to a pose over a duration (put on `cmd/pose`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseCommand {
    /// The operator's id (1–16 of `[A-Za-z0-9_-]`); must hold control.
    #[schemars(schema_with = "codes::req_id_schema::<16>")]
    pub operator: String,
    /// The operator's own sequence number.
    pub seq: Option<u32>,
    /// Target position of the plate origin O1, F0, m.
    pub position: [f64; 3],
    /// Target plate orientation `0R1`, unit quaternion `[w, x, y, z]`; absent: the core
    /// picks the orientation of least parasitic inclination.
    pub plate_orientation: Option<[f64; 4]>,
    /// Target sphere orientation `0R2`, unit quaternion `[w, x, y, z]`; absent: the
    /// sphere keeps its orientation.
    pub sphere_orientation: Option<[f64; 4]>,
    /// Time to reach the target (quintic time law), s.
    pub duration_s: f64,
}

/// Start a trajectory the core knows by name (put on `cmd/trajectory`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryCommand {
    /// The operator's id (1–16 of `[A-Za-z0-9_-]`); must hold control.
    #[schemars(schema_with = "codes::req_id_schema::<16>")]
    pub operator: String,
    /// The operator's own sequence number.
    pub seq: Option<u32>,
    /// The trajectory's name (1–32 of `[A-Za-z0-9_-]`, never a path).
    #[schemars(schema_with = "codes::req_id_schema::<32>")]
    pub name: String,
}

/// Controlled stop, then hold the pose (put on `cmd/hold`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HoldCommand {
    /// The operator's id (1–16 of `[A-Za-z0-9_-]`); must hold control.
    #[schemars(schema_with = "codes::req_id_schema::<16>")]
    pub operator: String,
    /// The operator's own sequence number.
    pub seq: Option<u32>,
}

/// Latch an emergency stop (put on `cmd/estop`); obeyed from any operator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EstopCommand {
    /// The operator's id (1–16 of `[A-Za-z0-9_-]`), for the record.
    #[schemars(schema_with = "codes::req_id_schema::<16>")]
    pub operator: String,
    /// The operator's own sequence number.
    pub seq: Option<u32>,
}

/// Clear a latched e-stop or fault (put on `cmd/reset`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ResetCommand {
    /// The operator's id (1–16 of `[A-Za-z0-9_-]`); must hold control.
    #[schemars(schema_with = "codes::req_id_schema::<16>")]
    pub operator: String,
    /// The operator's own sequence number.
    pub seq: Option<u32>,
}

/// Which `cmd/<suffix>` key a request arrived on; chooses its type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CommandKind {
    /// `cmd/velocity`, [`VelocityCommand`].
    Velocity,
    /// `cmd/pose`, [`PoseCommand`].
    Pose,
    /// `cmd/trajectory`, [`TrajectoryCommand`].
    Trajectory,
    /// `cmd/hold`, [`HoldCommand`].
    Hold,
    /// `cmd/estop`, [`EstopCommand`].
    Estop,
    /// `cmd/reset`, [`ResetCommand`].
    Reset,
}

impl CommandKind {
    /// Every kind, in key-table order.
    pub const ALL: [CommandKind; 6] = [
        Self::Velocity,
        Self::Pose,
        Self::Trajectory,
        Self::Hold,
        Self::Estop,
        Self::Reset,
    ];

    /// The last element of the key, `cdpr/<robot>/cmd/<suffix>`.
    pub const fn key_suffix(self) -> &'static str {
        match self {
            Self::Velocity => "velocity",
            Self::Pose => "pose",
            Self::Trajectory => "trajectory",
            Self::Hold => "hold",
            Self::Estop => "estop",
            Self::Reset => "reset",
        }
    }

    /// The kind of a key suffix given by [`Self::key_suffix`].
    pub fn from_key_suffix(suffix: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.key_suffix() == suffix)
    }
}

/// A decoded operator request, its type chosen by the key it arrived on (not by a tag in
/// the payload).
#[derive(Debug, Clone, PartialEq)]
pub enum OperatorRequest {
    /// From `cmd/velocity`.
    Velocity(VelocityCommand),
    /// From `cmd/pose`.
    Pose(PoseCommand),
    /// From `cmd/trajectory`.
    Trajectory(TrajectoryCommand),
    /// From `cmd/hold`.
    Hold(HoldCommand),
    /// From `cmd/estop`.
    Estop(EstopCommand),
    /// From `cmd/reset`.
    Reset(ResetCommand),
}

impl OperatorRequest {
    /// Decodes the payload of a put on `cmd/<kind>` and checks the ids (`operator`, and a
    /// trajectory's `name`), so that a request that decodes can always become a command
    /// (numbers are finite by construction, see [`crate::decode`]).
    pub fn decode(kind: CommandKind, bytes: &[u8]) -> Result<OperatorRequest, DecodeError> {
        let request = match kind {
            CommandKind::Velocity => Self::Velocity(decode(bytes)?),
            CommandKind::Pose => Self::Pose(decode(bytes)?),
            CommandKind::Trajectory => Self::Trajectory(decode(bytes)?),
            CommandKind::Hold => Self::Hold(decode(bytes)?),
            CommandKind::Estop => Self::Estop(decode(bytes)?),
            CommandKind::Reset => Self::Reset(decode(bytes)?),
        };
        request.check_ids()?;
        Ok(request)
    }

    /// The operator's id, as sent (checked by [`Self::decode`]).
    pub fn operator(&self) -> &str {
        match self {
            Self::Velocity(c) => &c.operator,
            Self::Pose(c) => &c.operator,
            Self::Trajectory(c) => &c.operator,
            Self::Hold(c) => &c.operator,
            Self::Estop(c) => &c.operator,
            Self::Reset(c) => &c.operator,
        }
    }

    /// The operator's own sequence number, if it sent one.
    pub fn seq(&self) -> Option<u32> {
        match self {
            Self::Velocity(c) => c.seq,
            Self::Pose(c) => c.seq,
            Self::Trajectory(c) => c.seq,
            Self::Hold(c) => c.seq,
            Self::Estop(c) => c.seq,
            Self::Reset(c) => c.seq,
        }
    }

    /// Which key the request belongs on.
    pub fn kind(&self) -> CommandKind {
        match self {
            Self::Velocity(_) => CommandKind::Velocity,
            Self::Pose(_) => CommandKind::Pose,
            Self::Trajectory(_) => CommandKind::Trajectory,
            Self::Hold(_) => CommandKind::Hold,
            Self::Estop(_) => CommandKind::Estop,
            Self::Reset(_) => CommandKind::Reset,
        }
    }

    fn check_ids(&self) -> Result<(), DecodeError> {
        codes::encode_id::<SOURCE_ID_LEN>("operator", self.operator())?;
        if let Self::Trajectory(c) = self {
            codes::encode_id::<TRAJECTORY_NAME_LEN>("name", &c.name)?;
        }
        Ok(())
    }

    /// The iceoryx2 command for this request, numbered and stamped by the bridge.
    ///
    /// Refuses an invalid `operator` or `name` (kind `invalid_value`) and a non-finite
    /// number (kind `non_finite`, naming the element, e.g. `plate_linear_velocity[1]`):
    /// neither can come out of [`Self::decode`], but a request built in Rust can hold
    /// them. Limits (speeds, workspace box, durations) are the core's to check.
    pub fn to_command(&self, sequence: u32, timestamp_ns: u64) -> Result<OperatorCommand, DecodeError> {
        self.check_ids()?;
        let base = OperatorCommand::new(self.operator(), sequence, timestamp_ns)
            .map_err(|e| DecodeError::new("operator", DecodeErrorKind::InvalidValue, e.to_string()))?;
        Ok(match self {
            Self::Velocity(c) => {
                finite("plate_linear_velocity", &c.plate_linear_velocity)?;
                finite("plate_angular_velocity", &c.plate_angular_velocity)?;
                finite("sphere_angular_velocity", &c.sphere_angular_velocity)?;
                base.velocity(
                    c.plate_linear_velocity,
                    c.plate_angular_velocity,
                    c.sphere_angular_velocity,
                )
            }
            Self::Pose(c) => {
                finite("position", &c.position)?;
                if let Some(q) = &c.plate_orientation {
                    finite("plate_orientation", q)?;
                }
                if let Some(q) = &c.sphere_orientation {
                    finite("sphere_orientation", q)?;
                }
                finite("duration_s", &[c.duration_s])?;
                base.pose_target(
                    c.position,
                    c.plate_orientation,
                    c.sphere_orientation,
                    c.duration_s,
                )
            }
            Self::Trajectory(c) => base
                .trajectory(&c.name)
                .map_err(|e| DecodeError::new("name", DecodeErrorKind::InvalidValue, e.to_string()))?,
            Self::Hold(_) => base,
            Self::Estop(_) => base.estop(),
            Self::Reset(_) => base.reset(),
        })
    }
}

/// Every element is finite, or the error names the first that is not (`name[i]`; the bare
/// name for a scalar).
fn finite<const N: usize>(name: &str, values: &[f64; N]) -> Result<(), DecodeError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => {
            let field = if N == 1 {
                name.to_owned()
            } else {
                format!("{name}[{i}]")
            };
            Err(DecodeError::new(
                field,
                DecodeErrorKind::NonFinite,
                format!("{} is not finite", values[i]),
            ))
        }
    }
}
