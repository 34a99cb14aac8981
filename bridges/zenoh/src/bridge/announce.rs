//! What the bridge announces on `cdpr/<robot>/events`: core events as the core stamped
//! them, and the bridge's own (rejections, control changes, the core link), numbered per
//! sender.

use std::sync::atomic::Ordering;
use std::time::Duration;

use cdpr_json::{encode, ControlReply, ControlRequest, CoreLink, EventJson};
use cdpr_msgs::{Event, EventKind, OperatorCommand, Reason};

use super::{put, Context};
use crate::ingress::{lost_message, Rejected};

impl Context {
    pub(super) fn publish_event(&self, mut e: Event, field: Option<String>, message: Option<String>) {
        e.sequence = self
            .event_sequence
            .fetch_add(1, Ordering::Relaxed)
            .wrapping_add(1);
        e.timestamp_ns = self.now_ns();
        let mut json = EventJson::from(&e);
        if field.is_some() {
            json.field = field;
        }
        json.message = message;
        put(&self.session, &self.keys.events(), encode(&json));
        self.lock().ingress.counters.events_published += 1;
    }

    /// A core event, as the core stamped it.
    pub(super) fn forward_event(&self, e: &Event) {
        put(&self.session, &self.keys.events(), encode(&EventJson::from(e)));
        self.lock().ingress.counters.events_published += 1;
    }

    pub(super) fn publish_rejection(&self, r: &Rejected) {
        tracing::debug!(kind = ?r.kind, field = %r.field, reason = %r.reason, "command rejected");
        let mut e = Event::new(EventKind::CommandRejected, r.reason, 0, 0);
        if let Some(op) = r.operator.as_deref() {
            if let Ok(c) = OperatorCommand::new(op, 0, 0) {
                e.source_id = c.source_id;
            }
        }
        e.command_sequence = r.seq.unwrap_or(0);
        self.publish_event(e, Some(r.field.clone()), Some(r.message.clone()));
    }

    pub(super) fn publish_lost(&self, l: &crate::arbiter::Lost) {
        let e = Event::new(EventKind::ControlChanged, Reason::OperatorRequest, 0, 0);
        self.publish_event(e, None, Some(lost_message(l)));
    }

    /// An e-stop obeyed although its payload was invalid: announced as an `estop_latched`
    /// event from the bridge (the core announces its own latch too).
    pub(super) fn publish_estop_despite(&self, r: &Rejected) {
        let mut e = Event::new(EventKind::EstopLatched, Reason::InvalidPayload, 0, 0);
        if let Ok(c) = OperatorCommand::new(crate::ingress::BRIDGE_SOURCE, 0, 0) {
            e.source_id = c.source_id;
        }
        self.publish_event(e, Some(r.field.clone()), Some(r.message.clone()));
    }

    /// A control request refused because it did not come from the holder's session:
    /// announced like a rejected command, so an impersonation attempt is visible to all.
    pub(super) fn publish_control_refusal(&self, req: &ControlRequest, reply: &ControlReply, reason: Reason) {
        let action = format!("{:?}", req.action).to_lowercase();
        let why = reply.reason.clone().unwrap_or_default();
        tracing::warn!(operator = %req.operator, %action, %reason, "control request refused: {why}");
        let mut e = Event::new(EventKind::CommandRejected, reason, 0, 0);
        if let Ok(c) = OperatorCommand::new(&req.operator, 0, 0) {
            e.source_id = c.source_id;
        }
        let msg = format!("control {action} by `{}` {why}", req.operator);
        self.publish_event(e, Some("operator".into()), Some(msg));
    }

    /// The core link changed (`was` → `now`): announce a loss and a return.
    pub(super) fn publish_core(&self, was: CoreLink, now: CoreLink, timeout: Duration) {
        match (was, now) {
            (CoreLink::Live, CoreLink::Lost) => {
                let msg = format!(
                    "no telemetry from the core for {} ms: core lost; commands refused until it is back",
                    timeout.as_millis()
                );
                tracing::error!("{msg}");
                let e = Event::new(EventKind::CoreLost, Reason::CoreLost, 0, 0);
                self.publish_event(e, None, Some(msg));
            }
            (CoreLink::Lost, CoreLink::Live) => {
                let msg = "telemetry from the core again: core back (renew or acquire control to go on)"
                    .to_string();
                tracing::warn!("{msg}");
                let e = Event::new(EventKind::CoreBack, Reason::None, 0, 0);
                self.publish_event(e, None, Some(msg));
            }
            (CoreLink::Waiting, CoreLink::Live) => tracing::info!("telemetry from the core: core live"),
            _ => {}
        }
    }
}
