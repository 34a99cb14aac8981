//! # cdpr-json
//!
//! The JSON side of cdpr: what crosses Zenoh and what goes into recordings.
//!
//! - **Wire forms** ([`TelemetryJson`], [`EventJson`], [`OperatorCommandJson`],
//!   [`DriveSetpointJson`], [`DriveFeedbackJson`], [`TensionsJson`]): the iceoryx2 payloads
//!   of `cdpr-msgs`, field for field, with `u32` codes as names, flag bits as booleans and
//!   bit-guarded values as `Option`s. `From<&Msg>` then `TryFrom<&Json>` gives back the
//!   message bit for bit (through JSON bytes too: serde_json's `float_roundtrip`), for
//!   every message with finite floats whose unused parts are at their default (zeroed
//!   `reserved`, invalid blocks zeroed, NUL padding), which is what the senders write.
//!   A NaN or infinity would become `null`, which decoding refuses: JSON has neither.
//! - **Requests and replies** ([`VelocityCommand`] ... [`ErrorReply`]): what remote
//!   operators send and get, one type per key of `docs/remote-api.md`.
//! - **Decoding** ([`decode`]) whose [`DecodeError`] names the offending field, so a
//!   refusal can say exactly what was wrong. The ids inside a command are checked where
//!   the bridge turns it into its one command type (`cdpr_zenoh::frontend::json`), once.
//! - **Schemas** ([`schemas`]), generated from the same types and committed under
//!   `configs/schemas/`, so clients in any language can validate what they send.
//!
//! ## Unknown codes, bits and ids
//! Message → JSON is total and shows anomalies instead of hiding them: an unknown code
//! becomes `"unknown:<n>"`, undefined flag bits go to `unknown_flags` (absent when zero),
//! and a malformed id reads as `null`, as the message's own accessors read it. JSON →
//! message refuses all three (`invalid_value`, naming the field) rather than forge a
//! message this version does not understand.

mod codes;
mod error;
mod player;
mod reply;
mod request;
mod schema;
mod wire;

pub use error::{decode, encode, reason_for, DecodeError, DecodeErrorKind, MAX_PAYLOAD_BYTES};
pub use player::{PlayerAction, PlayerOp, PlayerReply, PlayerRequest};
pub use reply::{
    BridgeCounters, ConfigReply, ControlAction, ControlReply, ControlRequest, CoreLink, ErrorReply,
    PoseCheckReply, PoseCheckRequest, StatusReply, TrajectoryInfo,
};
pub use request::{
    CommandKind, EstopCommand, HoldCommand, PoseCommand, ResetCommand, TrajectoryCommand, VelocityCommand,
};
pub use schema::{schemas, SchemaFile};
pub use wire::{
    DriveFeedbackJson, DriveSetpointJson, EventJson, OperatorCommandJson, TelemetryJson, TensionsJson,
    TruthJson,
};
