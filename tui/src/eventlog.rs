//! The events panel's list: [`EventLine`], the display form of one event, and [`push`],
//! which keeps the list short and readable.
//!
//! Two things used to make the list hard to read:
//! - **Two numberings in one list.** Over Zenoh the UI gets the core's events (numbered by
//!   the core, stamped with its clock) and the bridge's own announcements (control
//!   granted, rejections, core lost: numbered from 1 by the bridge, stamped with the
//!   bridge's clock). Shown as bare `#n`, the numbers ran `#2 #6 #3 #7`. Each line now
//!   says who numbered it ([`EventOrigin`]), so numbers are in order per sender and a gap
//!   in one sender's numbers still means lost events.
//! - **Floods.** A repeating event (a lease renewal announced by a bridge, the same
//!   rejection of a held key at 20 Hz) would push everything else out of the 50 kept. An
//!   event whose text equals the newest line of the same sender is folded into that line,
//!   which counts it (`×12`) and takes its time and number.

use std::collections::VecDeque;

use cdpr_msgs::{Event, EventKind};

use crate::state::Severity;

/// Who numbered (and timestamped) an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventOrigin {
    /// The real-time core (iceoryx2 directly, or forwarded as stamped by the bridge).
    Core,
    /// The Zenoh bridge's own announcement (it carries a sentence; the core's never do).
    Bridge,
}

impl EventOrigin {
    pub fn as_str(self) -> &'static str {
        match self {
            EventOrigin::Core => "core",
            EventOrigin::Bridge => "bridge",
        }
    }
}

/// One line of the events panel.
#[derive(Debug, Clone, PartialEq)]
pub struct EventLine {
    pub origin: EventOrigin,
    /// The sender's number of the newest event folded into this line.
    pub sequence: u32,
    /// The sender's clock, ns, of the newest event folded into this line.
    pub timestamp_ns: u64,
    /// `None` for a kind this build does not know.
    pub kind: Option<EventKind>,
    pub severity: Severity,
    pub text: String,
    /// How many events this line stands for (1 unless repeats were folded into it).
    pub count: u32,
}

impl EventLine {
    /// The display form of a core event: kind, reason, source, field, state change.
    pub fn of(e: &Event) -> Self {
        let kind = e.kind().ok();
        let severity = match kind {
            Some(EventKind::EstopLatched) => Severity::Alarm,
            Some(EventKind::CommandRejected) | None => Severity::Warn,
            Some(EventKind::SafetyChanged) => match e.safety_state() {
                Ok(cdpr_msgs::SafetyState::Fault) => Severity::Alarm,
                Ok(cdpr_msgs::SafetyState::Ok) => Severity::Info,
                _ => Severity::Warn,
            },
            Some(EventKind::CoreLost) => Severity::Alarm,
            _ => Severity::Info,
        };
        let mut text = match kind {
            Some(k) => k.as_str().to_string(),
            None => format!("event {}", e.kind),
        };
        // What changed before why: in a narrow panel the end of a line is what gets cut.
        match kind {
            Some(EventKind::ModeChanged) => {
                if let (Ok(p), Ok(m)) = (e.previous_mode(), e.mode()) {
                    text.push_str(&format!(" {p} -> {m}"));
                }
            }
            Some(EventKind::SafetyChanged | EventKind::EstopLatched | EventKind::Reset) => {
                if let (Ok(p), Ok(s)) = (e.previous_safety_state(), e.safety_state()) {
                    text.push_str(&format!(" {p} -> {s}"));
                }
            }
            _ => {}
        }
        match e.reason() {
            Ok(cdpr_msgs::Reason::None) => {}
            Ok(r) => text.push_str(&format!(" ({r})")),
            Err(_) => text.push_str(&format!(" (reason {})", e.reason)),
        }
        if let Some(f) = e.field().filter(|f| !f.is_empty()) {
            text.push_str(&format!(" field={f}"));
        }
        if let Some(s) = e.source() {
            text.push_str(&format!(" by {s}"));
        }
        Self {
            origin: EventOrigin::Core,
            sequence: e.sequence,
            timestamp_ns: e.timestamp_ns,
            kind,
            severity,
            text,
            count: 1,
        }
    }

    /// The display form of a bridge announcement: the kind, then the bridge's sentence,
    /// which says what the codes cannot (`acquire granted` or `release granted`, who was
    /// refused and why).
    pub fn announced(e: &Event, message: &str) -> Self {
        let mut line = Self::of(e);
        line.origin = EventOrigin::Bridge;
        if !message.is_empty() {
            let kind = line.kind.map_or("event", EventKind::as_str);
            line.text = format!("{kind}: {message}");
        }
        line
    }

    /// Whether `other` repeats this line (same sender, same words): it is folded in.
    fn repeats(&self, other: &EventLine) -> bool {
        self.origin == other.origin && self.kind == other.kind && self.text == other.text
    }
}

/// Adds `line` to `events` (newest last), keeping at most `max` lines: a repeat of the
/// newest line of the same sender is folded into it instead of taking a line of its own.
pub fn push(events: &mut VecDeque<EventLine>, line: EventLine, max: usize) {
    let prev = events.iter().rposition(|l| l.origin == line.origin);
    if let Some(i) = prev.filter(|&i| events[i].repeats(&line)) {
        // Moved to the newest place: it now carries the newest time.
        let mut folded = events.remove(i).expect("index found above");
        folded.count = folded.count.saturating_add(1);
        folded.sequence = line.sequence;
        folded.timestamp_ns = line.timestamp_ns;
        events.push_back(folded);
        return;
    }
    if events.len() >= max {
        events.pop_front();
    }
    events.push_back(line);
}
