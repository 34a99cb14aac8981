//! Events as `foxglove.Log`: one line per event, with a level an operator can filter on in
//! Foxglove's Log panel (`ERROR` for an e-stop or a fault, `WARNING` for a refusal or a
//! degraded state, `INFO` otherwise) and the same words as `cdpr teleop` and the TUI: kind,
//! reason, what changed (`hold -> velocity`), the field and who caused it.

use cdpr_msgs::{Event, EventKind, Reason, SafetyState};
use foxglove::schemas::{log::Level, Log};

use cdpr_zenoh::egress::Origin;

use crate::scene::timestamp;

/// The Log panel's `name` of an event: `cdpr core` or `cdpr bridge`, who numbered it
/// (each counts from 1, so a number is read with its name).
pub fn log_name(origin: Origin) -> &'static str {
    match origin {
        Origin::Core => "cdpr core",
        Origin::Bridge => "cdpr bridge",
    }
}

/// The level of an event.
pub fn level(e: &Event) -> Level {
    match e.kind() {
        Ok(EventKind::EstopLatched) => Level::Error,
        Ok(EventKind::CommandRejected) | Err(_) => Level::Warning,
        Ok(EventKind::SafetyChanged) => match e.safety_state() {
            Ok(SafetyState::Fault) => Level::Error,
            Ok(SafetyState::Ok) => Level::Info,
            _ => Level::Warning,
        },
        Ok(_) => Level::Info,
    }
}

/// The line of an event: `#12 command_rejected (plate_on_support) field=plate_position by
/// op-1: <the bridge's sentence>`. `field` and `message` are the bridge's, when it judged
/// the event (they override the event's own field).
pub fn line(e: &Event, field: Option<&str>, message: Option<&str>) -> String {
    let mut s = format!("#{} ", e.sequence);
    match e.kind() {
        Ok(k) => s.push_str(k.as_str()),
        Err(_) => s.push_str(&format!("event {}", e.kind)),
    }
    match e.reason() {
        Ok(Reason::None) => {}
        Ok(r) => s.push_str(&format!(" ({r})")),
        Err(_) => s.push_str(&format!(" (reason {})", e.reason)),
    }
    if let (Ok(from), Ok(to)) = (e.previous_mode(), e.mode()) {
        if from != to {
            s.push_str(&format!(" mode {from} -> {to}"));
        }
    }
    if let (Ok(from), Ok(to)) = (e.previous_safety_state(), e.safety_state()) {
        if from != to {
            s.push_str(&format!(" safety {from} -> {to}"));
        }
    }
    if let Some(f) = field.or(e.field()).filter(|f| !f.is_empty()) {
        s.push_str(&format!(" field={f}"));
    }
    if let Some(src) = e.source() {
        s.push_str(&format!(" by {src}"));
    }
    if let Some(m) = message.filter(|m| !m.is_empty()) {
        s.push_str(": ");
        s.push_str(m);
    }
    s
}

/// The `foxglove.Log` of an event numbered by `origin`, stamped `ns` (the viewer's clock:
/// see [`crate::live`]).
pub fn log(e: &Event, origin: Origin, field: Option<&str>, message: Option<&str>, ns: u64) -> Log {
    Log {
        timestamp: Some(timestamp(ns)),
        level: level(e) as i32,
        message: line(e, field, message),
        name: log_name(origin).into(),
        file: String::new(),
        line: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_msgs::CommandMode;

    fn event(kind: EventKind, reason: Reason) -> Event {
        Event {
            kind: kind.code(),
            reason: reason.code(),
            sequence: 7,
            ..Event::default()
        }
    }

    #[test]
    fn a_refusal_is_a_warning_naming_its_reason_field_and_sentence() {
        let e = event(EventKind::CommandRejected, Reason::PlateOnSupport);
        let l = log(
            &e,
            Origin::Bridge,
            Some("plate_position"),
            Some("the plate rests on its support"),
            5,
        );
        assert_eq!(l.level, Level::Warning as i32);
        assert_eq!(l.name, "cdpr bridge");
        assert_eq!(
            l.message,
            "#7 command_rejected (plate_on_support) field=plate_position: the plate rests on its support"
        );
    }

    #[test]
    fn an_estop_and_a_fault_are_errors_and_say_what_changed() {
        let mut e = event(EventKind::EstopLatched, Reason::None);
        e.previous_safety_state = SafetyState::Ok.code();
        e.safety_state = SafetyState::EstopLatched.code();
        assert_eq!(level(&e), Level::Error);
        assert!(
            line(&e, None, None).ends_with("safety ok -> estop_latched"),
            "{}",
            line(&e, None, None)
        );
        let mut f = event(EventKind::SafetyChanged, Reason::None);
        f.safety_state = SafetyState::Fault.code();
        assert_eq!(level(&f), Level::Error);
        let mut m = event(EventKind::ModeChanged, Reason::None);
        m.previous_mode = CommandMode::Hold.code();
        m.mode = CommandMode::Velocity.code();
        assert_eq!(level(&m), Level::Info);
        assert!(line(&m, None, None).contains("mode hold -> velocity"));
    }

    #[test]
    fn an_unknown_kind_is_shown_by_its_code() {
        let e = Event {
            kind: 999,
            ..Event::default()
        };
        assert_eq!(level(&e), Level::Warning);
        assert!(line(&e, None, None).starts_with("#0 event 999"));
    }
}
