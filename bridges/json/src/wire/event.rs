//! [`EventJson`]: the `cdpr/<robot>/events` publication and the recorded events.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use cdpr_msgs::{CommandMode, Event, EventKind, Reason, SafetyState, FIELD_NAME_LEN, SOURCE_ID_LEN};

use crate::codes::{self, code_name, name_code, opt_code_name, opt_name_code};
use crate::{DecodeError, DecodeErrorKind};

/// One event, field for field as `cdpr/Event/v1`, plus an optional human sentence.
///
/// Mode and safety-state fields are `null` when the event does not set them (code 0):
/// `Event::new` leaves them zero, e.g. in a `command_rejected` event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EventJson {
    /// Core's (or the bridge's) monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Event sequence number (a gap means events were lost).
    pub sequence: u32,
    /// What happened (`estop_latched`, `reset`, `mode_changed`, `command_rejected`, ...).
    #[schemars(schema_with = "codes::code_schema::<EventKind>")]
    pub kind: String,
    /// Why (`none` when there is nothing more to say).
    #[schemars(schema_with = "codes::code_schema::<Reason>")]
    pub reason: String,
    /// The command the event is about.
    pub command_sequence: u32,
    /// The motion mode after the event.
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_code_schema::<CommandMode>")]
    pub mode: Option<String>,
    /// The motion mode before the event.
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_code_schema::<CommandMode>")]
    pub previous_mode: Option<String>,
    /// The safety state after the event.
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_code_schema::<SafetyState>")]
    pub safety_state: Option<String>,
    /// The safety state before the event.
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_code_schema::<SafetyState>")]
    pub previous_safety_state: Option<String>,
    /// The operator that caused the event, `null` when the core itself did.
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_id_schema::<16>")]
    pub source_id: Option<String>,
    /// For `command_rejected`: the rejected field (`plate_linear_velocity[1]`), else `null`.
    #[schemars(length(max = 32))]
    pub field: Option<String>,
    /// A sentence for people. The core's events carry codes only, so the iceoryx2 `Event`
    /// has no such field: `From<&Event>` leaves it `null` (a generated sentence would only
    /// restate the codes) and the bridge fills it for its own rejections, so a non-null
    /// message always comes from whoever judged the command. Not carried back by `TryFrom`.
    pub message: Option<String>,
}

impl From<&Event> for EventJson {
    /// Total; a `field` that is not UTF-8 is converted lossily.
    fn from(e: &Event) -> Self {
        let len = e.field.iter().position(|&b| b == 0).unwrap_or(e.field.len());
        let field = (len > 0).then(|| String::from_utf8_lossy(&e.field[..len]).into_owned());
        Self {
            timestamp_ns: e.timestamp_ns,
            sequence: e.sequence,
            kind: code_name::<EventKind>(e.kind),
            reason: code_name::<Reason>(e.reason),
            command_sequence: e.command_sequence,
            mode: opt_code_name::<CommandMode>(e.mode),
            previous_mode: opt_code_name::<CommandMode>(e.previous_mode),
            safety_state: opt_code_name::<SafetyState>(e.safety_state),
            previous_safety_state: opt_code_name::<SafetyState>(e.previous_safety_state),
            source_id: codes::decode_id(&e.source_id),
            field,
            message: None,
        }
    }
}

impl TryFrom<&EventJson> for Event {
    type Error = DecodeError;

    /// Refuses unknown names, a malformed `source_id`, and a `field` that is empty, longer
    /// than 32 bytes or contains NUL. Ignores `message`.
    fn try_from(j: &EventJson) -> Result<Self, DecodeError> {
        let field = match &j.field {
            None => [0; FIELD_NAME_LEN],
            Some(f) if f.is_empty() || f.len() > FIELD_NAME_LEN || f.contains('\0') => {
                return Err(DecodeError::new(
                    "field",
                    DecodeErrorKind::InvalidValue,
                    format!("must be 1 to {FIELD_NAME_LEN} bytes without NUL"),
                ))
            }
            Some(f) => codes::pad(f.as_bytes()),
        };
        Ok(Event {
            timestamp_ns: j.timestamp_ns,
            sequence: j.sequence,
            kind: name_code::<EventKind>("kind", &j.kind)?,
            reason: name_code::<Reason>("reason", &j.reason)?,
            command_sequence: j.command_sequence,
            mode: opt_name_code::<CommandMode>("mode", j.mode.as_deref())?,
            previous_mode: opt_name_code::<CommandMode>("previous_mode", j.previous_mode.as_deref())?,
            safety_state: opt_name_code::<SafetyState>("safety_state", j.safety_state.as_deref())?,
            previous_safety_state: opt_name_code::<SafetyState>(
                "previous_safety_state",
                j.previous_safety_state.as_deref(),
            )?,
            source_id: codes::encode_opt_id::<SOURCE_ID_LEN>("source_id", j.source_id.as_deref())?,
            field,
        })
    }
}
