//! cdpr in Foxglove: the robot drawn with Foxglove's well-known schemas (from the Foxglove
//! SDK, not hand-written copies), served live over the SDK's WebSocket server from the
//! bridge (`cdpr bridge --foxglove`), and written the same way into recordings.
//!
//! - [`scene`]: frame transforms and the 3-D scene (frame, pulleys, workspace box, the
//!   plate as geometry, the wrist, the sphere with its orientation, the cables coloured by
//!   tension): pure functions of the robot config and one telemetry sample.
//! - [`log`]: events as `foxglove.Log`.
//! - [`topics`]: the topic names and the JSON channels (telemetry, truth) for plots.
//! - [`live`]: the WebSocket server as a bridge egress [`cdpr_zenoh::egress::Sink`].
//!
//! Depends on the model, the messages and the bridge's egress interface; the core knows
//! nothing of it.

pub mod live;
pub mod log;
pub mod scene;
pub mod topics;

pub use live::{LiveError, LiveView, DEFAULT_ADDR};
pub use scene::SceneBuilder;
