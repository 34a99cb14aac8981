//! # cdpr-ros2
//!
//! The robot as an ordinary ROS 2 node, spoken natively on the bridge's Zenoh session in
//! rmw_zenoh's wire format (ROS 2 Jazzy, rmw_zenoh_cpp 0.2.4 and later): `ros2 node list`,
//! `ros2 topic echo`, rviz2, `ros2 bag record`, `teleop_twist_joy` and `ros2 service call`
//! work with it unchanged, and no ROS installation is needed to build or test cdpr.
//!
//! - [`cdr`]: CDR (XCDR1, little-endian) writer and a bounded reader;
//! - [`msgs`]: the standard messages used, their names and RIHS01 type hashes;
//! - [`graph`]: key expressions, liveliness tokens, QoS strings, GIDs, the attachment;
//! - [`outbound`]: telemetry → messages (pure); [`urdf`]: the robot description;
//! - [`sessions`]: who is on the graph and which session holds control (pure);
//! - [`node`]: the declarations, as a [`cdpr_zenoh::SessionFrontEnd`];
//! - [`diagnostics`]: `/diagnostics`, from its own thread.
//!
//! docs/ros2.md is the user's guide; docs/ros2-wire-notes.md cites rmw_zenoh's source for
//! every wire rule used here.

pub mod cdr;
pub mod diagnostics;
pub mod graph;
pub mod msgs;
pub mod node;
pub mod outbound;
pub mod sessions;
pub mod urdf;

pub use node::{AngularMapping, Ros2Config, Ros2FrontEnd};
