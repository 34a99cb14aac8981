//! The queryables' requests and replies: `control`, `check`, `status`, `config`, and the
//! [`ErrorReply`] any of them gives for an invalid query payload.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use cdpr_msgs::N_MOTORS;

use crate::codes;
use crate::DecodeError;

/// A query on `control`: take, keep or give up the right to command the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlRequest {
    /// The operator's id (1–16 of `[A-Za-z0-9_-]`), as in its commands and its liveliness
    /// token `operators/<id>`.
    #[schemars(schema_with = "codes::req_id_schema::<16>")]
    pub operator: String,
    /// What to do.
    pub action: ControlAction,
    /// Requested lease, s (absent: the bridge's default); the bridge may shorten it. Control
    /// lapses unless renewed before the lease ends.
    pub lease_s: Option<f64>,
}

/// What a `ControlRequest` asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControlAction {
    /// Take control if nobody holds it (or the holder's lease has lapsed).
    Acquire,
    /// Extend the lease of the control this operator holds.
    Renew,
    /// Give control up; the robot holds its pose.
    Release,
}

impl ControlAction {
    /// The snake_case name, as in JSON (and in the bridge's event sentences).
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Acquire => "acquire",
            Self::Renew => "renew",
            Self::Release => "release",
        }
    }
}

/// The reply to a `ControlRequest`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlReply {
    /// Whether the action was done.
    pub granted: bool,
    /// Who holds control now, `null` if nobody.
    pub holder: Option<String>,
    /// The lease granted, s, if the asker now holds control.
    pub lease_s: Option<f64>,
    /// Why not, when not granted (e.g. `held by alice`).
    pub reason: Option<String>,
    /// The control token, in the reply to a granted `acquire` only: 32 lowercase hex
    /// digits (128 random bits) that the holder's session must attach (Zenoh attachment,
    /// the token's ASCII bytes) to every later command, `renew` and `release`. Only the
    /// querying session receives a reply, so only it can know the token; see
    /// `docs/security.md`.
    pub token: Option<String>,
}

/// A query on `check`: could the robot go to this pose?
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseCheckRequest {
    /// Position of the plate origin O1, F0, m.
    pub position: [f64; 3],
    /// Plate orientation `0R1`, unit quaternion `[w, x, y, z]`; absent: the least-tilt
    /// orientation the core would pick.
    pub orientation: Option<[f64; 4]>,
}

/// The reply to a `PoseCheckRequest`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseCheckReply {
    /// Inside the bounds and wrench-feasible: a pose target there would be accepted.
    pub reachable: bool,
    /// Inside the config's workspace box.
    pub inside_bounds: bool,
    /// Some tensions within their limits balance the pose.
    pub feasible: bool,
    /// Smallest distance of a tension to its bounds, N, when a distribution was computed.
    pub tension_margin: Option<f64>,
    /// The tension distribution, N, when feasible.
    pub tensions: Option<[f64; N_MOTORS]>,
    /// Why not reachable, for people.
    pub reason: Option<String>,
}

/// The bridge's counters since it started.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BridgeCounters {
    /// Commands forwarded to the core.
    pub commands_forwarded: u64,
    /// Commands refused (invalid payload or not in control).
    pub commands_rejected: u64,
    /// Velocity commands replaced by a newer one before being forwarded.
    pub commands_coalesced: u64,
    /// Payloads (commands or queries) that did not decode.
    pub invalid_payloads: u64,
    /// Commands from an operator not holding control.
    pub not_in_control: u64,
    /// Commands and control requests naming the holder but not carrying its control token
    /// (another session, or a stale token).
    pub not_the_holder_session: u64,
    /// Commands and control requests refused because the core was lost.
    pub refused_core_lost: u64,
    /// E-stops obeyed although their payload was invalid.
    pub estops_with_invalid_payload: u64,
    /// Telemetry samples received from the core.
    pub telemetry_received: u64,
    /// Samples published on `state`.
    pub state_published: u64,
    /// Events published on `events`.
    pub events_published: u64,
}

/// The reply on `status`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StatusReply {
    /// The robot's name.
    pub robot: String,
    /// The bridge's version (`cdpr` crate version).
    pub bridge_version: String,
    /// Whether the bridge hears the core: `live`, `lost` (no telemetry for the bridge's
    /// core timeout, 100 ms by default), or `waiting` (none yet since the bridge started).
    pub core: CoreLink,
    /// The last telemetry's safety state; `null` before the first sample and while the core
    /// is lost (the last sample no longer says anything about the robot).
    pub safety_state: Option<String>,
    /// The last telemetry's reason; `core_lost` while the core is lost.
    pub reason: Option<String>,
    /// The operator in control, if any.
    pub holder: Option<String>,
    /// Time left on the holder's lease, s.
    pub lease_remaining_s: Option<f64>,
    /// Age of the last telemetry sample, s, `null` if none arrived yet.
    pub telemetry_age_s: Option<f64>,
    /// The telemetry is re-published from a recording.
    pub playback: bool,
    /// The bridge's counters.
    pub counters: BridgeCounters,
}

/// Whether the bridge hears the core (`StatusReply::core`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CoreLink {
    /// No telemetry yet since the bridge started: commands are refused.
    Waiting,
    /// Telemetry arrives.
    Live,
    /// Telemetry stopped for longer than the core timeout: commands (but e-stops) and
    /// control requests (but releases) are refused until it comes back.
    Lost,
}

impl CoreLink {
    /// The snake_case name, as in JSON.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Waiting => "waiting",
            Self::Live => "live",
            Self::Lost => "lost",
        }
    }
}

/// The reply on `config`: what a client needs to draw and check poses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ConfigReply {
    /// The robot's name.
    pub robot: String,
    /// The full robot config, TOML.
    pub toml: String,
    /// Lowest allowed cable tension, N.
    pub t_min: f64,
    /// Highest allowed cable tension, N.
    pub t_max: f64,
    /// Lower corner of the workspace box, F0, m.
    pub workspace_min: [f64; 3],
    /// Upper corner of the workspace box, F0, m.
    pub workspace_max: [f64; 3],
    /// Cable exit points on the frame, F0, m (index 0 is cable 1).
    pub exit_points: [[f64; 3]; N_MOTORS],
    /// The trajectories a `trajectory` command may name: the built-in ones, or those of
    /// the `--trajectories` directory the bridge was given (`cdpr up` gives the core and
    /// the bridge the same). Empty from a bridge that does not say (or a player).
    #[serde(default)]
    pub trajectories: Vec<TrajectoryInfo>,
}

/// One trajectory the robot can play.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryInfo {
    /// The name a `trajectory` command gives (the file stem).
    pub name: String,
    /// How long it runs, s.
    pub duration_s: f64,
}

/// The reply to a query whose payload is invalid.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ErrorReply {
    /// Always `invalid_payload` for decode errors (other values may be added).
    pub error: String,
    /// The offending field's path (`position[2]`), `null` for the whole payload.
    pub field: Option<String>,
    /// The kind of problem (`missing_field`, `wrong_type`, `out_of_range`, ...).
    pub reason: String,
    /// A sentence for people.
    pub message: String,
}

impl From<&DecodeError> for ErrorReply {
    fn from(e: &DecodeError) -> Self {
        Self {
            error: "invalid_payload".to_owned(),
            field: (!e.field.is_empty()).then(|| e.field.clone()),
            reason: e.kind.as_str().to_owned(),
            message: e.to_string(),
        }
    }
}
