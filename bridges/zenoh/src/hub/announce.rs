//! What the bridge itself announces on the events fan-out: rejections, control changes and
//! the core link, numbered by the egress (core events are forwarded as the core stamped
//! them). The sentences and fields are part of the remote API (`docs/remote-api.md`).

use std::time::Duration;

use cdpr_json::{ControlReply, CoreLink, DecodeError};
use cdpr_msgs::{Event, EventKind, Reason};

use super::Hub;
use crate::arbiter::Lost;
use crate::command::ControlCall;
use crate::ingress::{estop_despite_message, lost_message, Rejected};
use crate::source::SourceId;

impl Hub {
    fn publish_event(&self, e: Event, field: Option<String>, message: Option<String>) {
        self.egress.announce(e, field, message, self.now_ns());
    }

    pub(super) fn publish_rejection(&self, r: &Rejected) {
        tracing::debug!(kind = ?r.kind, field = %r.field(), reason = %r.reason(), "command rejected");
        let mut e = Event::new(EventKind::CommandRejected, r.reason(), 0, 0);
        if let Some(op) = r.operator {
            e.source_id = op.to_bytes();
        }
        e.command_sequence = r.seq.unwrap_or(0);
        self.publish_event(e, Some(r.field().to_string()), Some(r.message()));
    }

    pub(crate) fn publish_lost(&self, l: &Lost) {
        let e = Event::new(EventKind::ControlChanged, Reason::OperatorRequest, 0, 0);
        self.publish_event(e, None, Some(lost_message(l)));
    }

    /// An e-stop obeyed although its payload was invalid: announced as an `estop_latched`
    /// event from the bridge (the core announces its own latch too).
    pub(super) fn publish_estop_despite(&self, err: &DecodeError) {
        let mut e = Event::new(EventKind::EstopLatched, Reason::InvalidPayload, 0, 0);
        e.source_id = SourceId::BRIDGE.to_bytes();
        self.publish_event(e, Some(err.field.clone()), Some(estop_despite_message(err)));
    }

    /// A control request refused because it did not come from the holder's session:
    /// announced like a rejected command, so an impersonation attempt is visible to all.
    pub(super) fn publish_control_refusal(&self, call: &ControlCall, reply: &ControlReply, reason: Reason) {
        let action = call.action.as_str();
        let why = reply.reason.clone().unwrap_or_default();
        tracing::warn!(operator = %call.operator, %action, %reason, "control request refused: {why}");
        let mut e = Event::new(EventKind::CommandRejected, reason, 0, 0);
        e.source_id = call.operator.to_bytes();
        let msg = format!("control {action} by `{}` {why}", call.operator);
        self.publish_event(e, Some("operator".into()), Some(msg));
    }

    /// Control acquired or released (a renew is not news).
    pub(super) fn publish_control_granted(&self, call: &ControlCall) {
        let mut e = Event::new(EventKind::ControlChanged, Reason::OperatorRequest, 0, 0);
        e.source_id = call.operator.to_bytes();
        // The operator id as it is (ids are case-sensitive): only the action is a word.
        let what = format!("`{}`: {} granted", call.operator, call.action.as_str());
        self.publish_event(e, None, Some(what));
    }

    /// The command watchdog stopped `holder`'s motion: it must renew before moving again.
    pub(crate) fn publish_must_renew(&self, holder: SourceId) {
        let msg = format!(
            "`{holder}` stopped sending: the command watchdog stopped the robot; renew control before moving again"
        );
        tracing::warn!("{msg}");
        let e = Event::new(EventKind::ControlChanged, Reason::CommandTimeout, 0, 0);
        self.publish_event(e, None, Some(msg));
    }

    /// The core link changed (`was` → `now`): announce a loss and a return.
    pub(crate) fn publish_core(&self, was: CoreLink, now: CoreLink, timeout: Duration) {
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
