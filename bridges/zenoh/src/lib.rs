//! # cdpr-zenoh
//!
//! The Zenoh side of cdpr: [`bridge`] (the `cdpr bridge` process: iceoryx2 ⇄ Zenoh, JSON
//! payloads, decimation, control arbitration), [`client`] (what an operator or observer
//! uses), [`keys`] (the key expressions, documented in `docs/remote-api.md`) and
//! [`zconfig`] (the `--zenoh-config`/`--cfg`/`-l`/`-e`/`--mode` arguments). The pure parts,
//! [`arbiter`] and [`ingress`], hold every rule about who may command the robot and what
//! happens to a command, and are tested without any session.

pub mod arbiter;
pub mod bridge;
pub mod check;
pub mod client;
pub mod ingress;
pub mod keys;
pub mod token;
pub mod zconfig;

pub use bridge::{run_bridge, BridgeError, BridgeOptions};
pub use client::{Client, ClientError, ControlGuard};
pub use keys::Keys;
pub use token::ControlToken;
pub use zconfig::{Role, ZenohOptions, DEFAULT_ENDPOINT};
