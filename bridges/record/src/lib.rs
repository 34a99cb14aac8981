//! # cdpr-record
//!
//! Recording and playback of cdpr sessions in [MCAP](https://mcap.dev):
//!
//! - [`record`]: every iceoryx2 stream of one robot (commands, setpoints, feedback,
//!   telemetry, events) as cdpr-json on `/cdpr/<robot>/<stream>` (message encoding `json`,
//!   schema encoding `jsonschema`, the schemas of `cdpr_json::schemas()`), plus the
//!   Foxglove view of the live bridge (`cdpr_foxglove`: frames and the scene at 50 Hz, the
//!   events as `foxglove.Log`; protobuf, the SDK's schemas), the robot config as an attachment and session
//!   metadata. Chunked, zstd, chunks closed every second.
//! - [`split`]: a recording as numbered parts by size or duration, each a complete file.
//! - [`remote`]: the same layout from what a robot's bridge publishes on Zenoh (no
//!   setpoints or feedback: they never leave the robot's host).
//! - [`info`]: what a file holds, from its summary (fast) or by a linear scan (a file whose
//!   recorder was killed has no summary).
//! - [`export`]: one CSV per channel, JSON flattened.
//! - [`play`]: telemetry and events back onto iceoryx2 (or, [`zplay`], Zenoh, with a
//!   control queryable) with the `PLAYBACK` flag.
//! - [`reader`]: the streaming reader play, export and replay use (one chunk in memory).
//! - [`replay`]: the recorded commands and feedback through [`cdpr_rt::CoreTick::step`]
//!   again, tick by tick on the recorded clock, compared with the recorded setpoints.

pub mod decimation;
pub mod export;
pub mod info;
pub mod play;
pub mod ports;
pub mod reader;
pub mod record;
pub mod remote;
pub mod replay;
pub mod split;
pub mod staging;
pub mod topics;
pub mod writer;
pub mod zplay;

pub use info::{info, FileInfo, ReadMethod};
pub use ports::{PortError, Sample};
pub use record::{record, RecordOptions, RecordSummary};
pub use split::{Part, SplitPolicy, SplitWriter};
pub use writer::{RecorderStats, SessionInfo, SessionWriter, StreamStats, WriterOptions};

/// Any failure of this crate.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The path and the OS error, said once: the error is in the message, so it is not
    /// also a `source` (which `{:#}` would print a second time).
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    #[error("mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error(transparent)]
    Ipc(#[from] cdpr_rt::ipc::IpcError),
    #[error(transparent)]
    Port(#[from] PortError),
    #[error("{0}")]
    Other(String),
}
