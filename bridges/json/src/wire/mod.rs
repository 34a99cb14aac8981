//! Lossless JSON forms of the six iceoryx2 messages, for Zenoh publications and
//! recordings. The crate docs give the policy for unknown codes, bits and ids.

mod command;
mod drive;
mod event;
mod telemetry;
mod truth;

pub use command::OperatorCommandJson;
pub use drive::{DriveFeedbackJson, DriveSetpointJson};
pub use event::EventJson;
pub use telemetry::{TelemetryJson, TensionsJson};
pub use truth::TruthJson;
