//! [`Event`]: discrete happenings the core reports (e-stop, reset, mode and safety changes,
//! rejected commands), so a display or a log does not have to diff telemetry to notice
//! them, and a rejected operator learns why.

use iceoryx2::prelude::ZeroCopySend;

use crate::layout::pin_layout;
use crate::names::NameError;
use crate::text::{decode_id, decode_text, encode_id, pad, FIELD_NAME_LEN, SOURCE_ID_LEN};
use crate::{CommandMode, EventKind, Reason, Rejection, SafetyState, UnknownCode};

/// One event (type name `cdpr/Event/v1`, 88 bytes, align 8).
///
/// Mode and state fields hold the values *after* the event, and the `previous_*` ones
/// before it, whatever the kind, so every event is a complete snapshot of the state change.
/// Publish the event service with a history so a late subscriber sees recent events.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("cdpr/Event/v1")]
#[repr(C)]
pub struct Event {
    /// Core's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Event sequence number (a gap means events were lost).
    pub sequence: u32,
    /// An [`EventKind`] code.
    pub kind: u32,
    /// A [`Reason`] code.
    pub reason: u32,
    /// The command the event is about (for `command_rejected`, `mode_changed`, ...).
    pub command_sequence: u32,
    /// The motion mode after the event, a [`CommandMode`] code.
    pub mode: u32,
    /// The motion mode before the event.
    pub previous_mode: u32,
    /// The safety state after the event, a [`SafetyState`] code.
    pub safety_state: u32,
    /// The safety state before the event.
    pub previous_safety_state: u32,
    /// The source that caused the event (NUL-padded; all zero when the core itself did).
    pub source_id: [u8; SOURCE_ID_LEN],
    /// For `command_rejected`: the rejected field's name (NUL-padded ASCII), else empty.
    pub field: [u8; FIELD_NAME_LEN],
}

pin_layout!(Event, size = 88, align = 8, {
    timestamp_ns: u64 = 0,
    sequence: u32 = 8,
    kind: u32 = 12,
    reason: u32 = 16,
    command_sequence: u32 = 20,
    mode: u32 = 24,
    previous_mode: u32 = 28,
    safety_state: u32 = 32,
    previous_safety_state: u32 = 36,
    source_id: [u8; 16] = 40,
    field: [u8; 32] = 56,
});

impl Event {
    /// The iceoryx2 type name (equal to the `#[type_name]` attribute; a test checks it).
    pub const TYPE_NAME: &'static str = "cdpr/Event/v1";
    /// `size_of::<Self>()`.
    pub const SIZE: usize = 88;

    /// An event of `kind` for `reason`, other fields zero.
    pub fn new(kind: EventKind, reason: Reason, sequence: u32, timestamp_ns: u64) -> Self {
        Self {
            timestamp_ns,
            sequence,
            kind: kind.code(),
            reason: reason.code(),
            ..Self::default()
        }
    }

    /// A `command_rejected` event carrying `rejection`'s field and reason.
    pub fn rejected(rejection: &Rejection, command_sequence: u32, sequence: u32, timestamp_ns: u64) -> Self {
        let mut e = Self::new(
            EventKind::CommandRejected,
            rejection.reason,
            sequence,
            timestamp_ns,
        );
        e.command_sequence = command_sequence;
        e.field = pad(rejection.field.as_bytes());
        e
    }

    /// Sets the source id (1 to 16 bytes of `[A-Za-z0-9_-]`).
    pub fn set_source(&mut self, source: &str) -> Result<(), NameError> {
        self.source_id = encode_id("source id", source)?;
        Ok(())
    }

    /// Sets the mode after and before the event.
    pub fn set_modes(&mut self, mode: CommandMode, previous: CommandMode) {
        self.mode = mode.code();
        self.previous_mode = previous.code();
    }

    /// Sets the safety state after and before the event.
    pub fn set_safety_states(&mut self, state: SafetyState, previous: SafetyState) {
        self.safety_state = state.code();
        self.previous_safety_state = previous.code();
    }

    /// The kind, if its code is known.
    pub fn kind(&self) -> Result<EventKind, UnknownCode> {
        EventKind::from_code(self.kind)
    }

    /// The reason, if its code is known.
    pub fn reason(&self) -> Result<Reason, UnknownCode> {
        Reason::from_code(self.reason)
    }

    /// The mode after the event, if its code is known.
    pub fn mode(&self) -> Result<CommandMode, UnknownCode> {
        CommandMode::from_code(self.mode)
    }

    /// The mode before the event, if its code is known.
    pub fn previous_mode(&self) -> Result<CommandMode, UnknownCode> {
        CommandMode::from_code(self.previous_mode)
    }

    /// The safety state after the event, if its code is known.
    pub fn safety_state(&self) -> Result<SafetyState, UnknownCode> {
        SafetyState::from_code(self.safety_state)
    }

    /// The safety state before the event, if its code is known.
    pub fn previous_safety_state(&self) -> Result<SafetyState, UnknownCode> {
        SafetyState::from_code(self.previous_safety_state)
    }

    /// The source that caused the event, if any.
    pub fn source(&self) -> Option<&str> {
        decode_id(&self.source_id)
    }

    /// The rejected field's name (empty when none), if it is UTF-8.
    pub fn field(&self) -> Option<&str> {
        decode_text(&self.field)
    }
}
