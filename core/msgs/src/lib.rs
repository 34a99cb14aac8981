//! # cdpr-msgs
//!
//! The payloads every cdpr process exchanges over iceoryx2 shared memory, and the names of
//! the services that carry them. Both ends of every stream depend on this crate and on
//! nothing heavier, so it stays small and stable: no `cdpr-model`, no nalgebra, no serde.
//! Conversions to and from model types live in the loop crate.
//!
//! ## Why the payloads look the way they do
//! A payload is read in place by another process, possibly built from another commit, so:
//! - every message is `#[repr(C)]`, fixed size, with no pointers and no heap, and derives
//!   iceoryx2's `ZeroCopySend`;
//! - every message has an explicit, versioned iceoryx2 type name (`cdpr/<Type>/v<N>`): two
//!   binaries agree on a type only if they agree on its name, size and alignment, so a
//!   layout change bumps the version and the mismatch is refused at `open` time
//!   (`IncompatibleTypes`) instead of being misread;
//! - enums travel as `u32` codes, never as Rust enums: a Rust enum holding a discriminant
//!   it does not know (sent by a newer peer, or by a bug) is undefined behaviour, whereas an
//!   unknown `u32` is an ordinary [`UnknownCode`] error from the typed accessor;
//! - booleans and optional values travel as bits of a `u32` mask, for the same reason;
//! - no implicit padding: each struct is laid out in 8-byte order and compile-time asserts
//!   pin every field's offset, so an accidental reorder fails the build.
//!
//! ## Units and conventions (those of `docs/model.md`)
//! SI units and radians. Vectors are `[f64; 3]` in the base frame F0 unless the field says
//! otherwise. Orientations are unit quaternions `[w, x, y, z]` (scalar first, Hamilton
//! convention) of the rotation that maps frame-local vectors into F0, e.g. `0R1` for the
//! plate; [`IDENTITY_QUATERNION`] is no rotation. Motor arrays are indexed by cable: index 0
//! is cable 1. Timestamps are `u64` nanoseconds of the sender's injected monotonic clock,
//! comparable only within one clock domain (the Zenoh bridge restamps what it forwards).
//! Sequence numbers are `u32`, incremented per message by each sender, wrapping.

mod codes;
mod command;
mod drive;
mod event;
mod layout;
mod names;
mod telemetry;
mod text;
mod truth;
mod validate;

pub use codes::{CommandMode, EventKind, Reason, SafetyState, UnknownCode};
pub use command::{CommandLimits, OperatorCommand};
pub use drive::{DriveFeedback, DriveLimits, DriveSetpoint};
pub use event::Event;
pub use names::{NameError, ServiceNames, Stream, MAX_ROBOT_NAME_LEN};
pub use telemetry::Telemetry;
pub use text::{check_id, FIELD_NAME_LEN, SOURCE_ID_LEN, TRAJECTORY_NAME_LEN};
pub use truth::Truth;
pub use validate::Rejection;

/// Number of winches (motors) and cables. Duplicated from `cdpr-model` on purpose (this
/// crate does not depend on it); the loop crate asserts the two agree.
pub const N_MOTORS: usize = 8;
/// Number of cable loops (and omni-wheels).
pub const N_LOOPS: usize = 3;

/// The quaternion `[w, x, y, z]` of no rotation.
pub const IDENTITY_QUATERNION: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

/// Every message type's versioned iceoryx2 type name, size and alignment, in one table so
/// that tests and tools (a recorder writing schemas, a bridge) can iterate over them.
pub const MESSAGE_LAYOUTS: [MessageLayout; 6] = [
    MessageLayout::of::<OperatorCommand>("OperatorCommand", OperatorCommand::TYPE_NAME),
    MessageLayout::of::<DriveSetpoint>("DriveSetpoint", DriveSetpoint::TYPE_NAME),
    MessageLayout::of::<DriveFeedback>("DriveFeedback", DriveFeedback::TYPE_NAME),
    MessageLayout::of::<Telemetry>("Telemetry", Telemetry::TYPE_NAME),
    MessageLayout::of::<Event>("Event", Event::TYPE_NAME),
    MessageLayout::of::<Truth>("Truth", Truth::TYPE_NAME),
];

/// Name, type name, size and alignment of one message type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageLayout {
    /// The Rust type's name.
    pub rust_name: &'static str,
    /// The iceoryx2 type name, `cdpr/<Type>/v<N>`.
    pub type_name: &'static str,
    /// `size_of` in bytes.
    pub size: usize,
    /// `align_of` in bytes.
    pub align: usize,
}

impl MessageLayout {
    const fn of<T>(rust_name: &'static str, type_name: &'static str) -> Self {
        Self {
            rust_name,
            type_name,
            size: core::mem::size_of::<T>(),
            align: core::mem::align_of::<T>(),
        }
    }
}
