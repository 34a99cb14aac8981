//! The robot as a mechanism: its config and validated parameters, rotations, the wrist's
//! contact geometry, and the kinematics of cables and wrench matrix. Everything above
//! (statics, kinetostatics, control, the simulator) is built on these types.

pub mod config;
pub mod kinematics;
pub mod robot;
pub mod rotation;
pub mod wahba;
pub mod wrist;
