//! What remote operators put on `cdpr/<robot>/cmd/<kind>`: one small request type per key,
//! rather than one tagged command, so that a client's payload only holds what that command
//! needs and a typo'd field is an error, not a silently ignored extra.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::codes;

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
