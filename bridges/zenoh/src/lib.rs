//! # cdpr-zenoh
//!
//! The Zenoh side of cdpr: [`bridge`] (the `cdpr bridge` process: iceoryx2 ⇄ its
//! front-ends), [`client`] (what an operator or observer uses), [`keys`] (the key
//! expressions, documented in `docs/remote-api.md`) and [`zconfig`] (the
//! `--zenoh-config`/`--cfg`/`-l`/`-e`/`--mode` arguments).
//!
//! The bridge is one ingress and one egress with front-ends beside each other:
//!
//! - [`frontend`]: the wire formats; [`frontend::zenoh_json`] (the JSON API over Zenoh) is
//!   the first. A front-end decodes into [`command::Command`] and publishes through an
//!   [`egress::Sink`]; it decides nothing.
//! - [`hub`]: the one door every front-end uses (submit a command, control, presence,
//!   status), over the shared state.
//! - [`ingress`] (with [`arbiter`], pure): every rule about who may command the robot and
//!   what happens to a command, tested without any session.
//! - [`egress`]: the one decimated fan-out of telemetry and numbered events.
//! - [`view`]: what every front-end shows of a sample (plate pose, tensions, their colours).
//! - [`source`] and [`command`]: the validated types ([`source::SourceId`] checked once at
//!   the edge).

pub mod arbiter;
pub mod bridge;
pub mod check;
pub mod client;
pub mod command;
pub mod egress;
pub mod frontend;
pub mod hub;
pub mod ingress;
pub mod keys;
pub mod source;
pub mod token;
pub mod view;
pub mod zconfig;

pub use bridge::{run_bridge, BridgeError, BridgeOptions, FrontEnds, Served, SessionFrontEnd};
pub use client::{Client, ClientError, ControlGuard};
pub use keys::Keys;
pub use source::SourceId;
pub use token::ControlToken;
pub use zconfig::{Role, ZenohOptions, DEFAULT_ENDPOINT};
