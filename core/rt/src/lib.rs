//! # cdpr-rt
//!
//! The real-time core of cdpr: [`tick::CoreTick`], one tick of the loop as a pure,
//! allocation-free function of plain data (testable without processes); [`drive`], what a
//! drive process does and the simulated one; [`ipc`], the iceoryx2 ports that move payloads
//! in and out of them; and [`run`], the loops of `cdpr core` and `cdpr sim`.

mod convert;
pub mod drive;
pub mod ipc;
pub mod rt;
pub mod run;
pub mod tick;

pub use cdpr_msgs as msgs;
pub use drive::{Drive, SimDrive};
pub use run::CoreCycle;
pub use tick::{CoreTick, TickConfig, TickInputs, TickOutputs, MAX_EVENTS};
