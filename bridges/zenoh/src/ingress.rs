//! What happens to a command between Zenoh and iceoryx2: decode, validate, arbitrate,
//! coalesce, queue. Pure over an injected clock; the bridge's Zenoh callbacks call it
//! under one mutex and its loop drains the queue once per cycle.
//!
//! Coalescing: the core takes every command of a tick but acts on the newest, so a flood
//! is pointless past the tick rate. A velocity command that arrives while the previous
//! one is still queued replaces it (counted in `commands_coalesced`). Other kinds are
//! queued in order (a reset followed by a velocity must not lose the reset), at most
//! [`QUEUE_CAPACITY`]; past that the oldest non-e-stop entry is dropped and counted. An
//! e-stop is never coalesced, never dropped, and goes to the front.

use std::collections::VecDeque;

use cdpr_json::{
    BridgeCounters, CommandKind, ControlAction, ControlReply, ControlRequest, DecodeError, OperatorRequest,
};
use cdpr_msgs::{CommandLimits, CommandMode, OperatorCommand, Reason};

use crate::arbiter::{Arbiter, LeaseLimits, Lost, LostWhy};

/// Most commands queued between two bridge cycles (the core's command buffer holds 32).
pub const QUEUE_CAPACITY: usize = 16;

/// The source id of commands the bridge itself issues (the stop when control is lost).
pub const BRIDGE_SOURCE: &str = "bridge";

/// A command that was not forwarded, and why: becomes a `command_rejected` event.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    pub kind: CommandKind,
    pub operator: Option<String>,
    pub seq: Option<u32>,
    pub field: String,
    pub reason: Reason,
    pub message: String,
}

/// The bridge's command state.
#[derive(Debug)]
pub struct Ingress {
    limits: CommandLimits,
    pub arbiter: Arbiter,
    pub counters: BridgeCounters,
    queue: VecDeque<(CommandKind, OperatorCommand)>,
    sequence: u32,
}

impl Ingress {
    /// `first_sequence` seeds the forwarded commands' sequence numbers. The core refuses a
    /// command from the same source whose sequence is not newer than the last one, so a
    /// restarted bridge must not start again from 0: the caller seeds it from the wall clock.
    pub fn new(limits: CommandLimits, lease: LeaseLimits, first_sequence: u32) -> Self {
        Self {
            limits,
            arbiter: Arbiter::new(lease),
            counters: BridgeCounters::default(),
            queue: VecDeque::with_capacity(QUEUE_CAPACITY + 1),
            sequence: first_sequence,
        }
    }

    fn next_sequence(&mut self) -> u32 {
        self.sequence = self.sequence.wrapping_add(1);
        self.sequence
    }

    /// One put on `cdpr/<robot>/cmd/<kind>`.
    pub fn on_command(&mut self, kind: CommandKind, bytes: &[u8], now_ns: u64) -> Result<(), Rejected> {
        let req = match OperatorRequest::decode(kind, bytes) {
            Ok(r) => r,
            Err(e) => {
                self.counters.invalid_payloads += 1;
                return Err(decode_rejection(kind, None, None, &e));
            }
        };
        let operator = req.operator().to_string();
        let rejected = |field: &str, reason: Reason, message: String| Rejected {
            kind,
            operator: Some(operator.clone()),
            seq: req.seq(),
            field: field.to_string(),
            reason,
            message,
        };
        // The sequence is set once the command is accepted, so refusals leave no gaps.
        let mut cmd = match req.to_command(0, now_ns) {
            Ok(c) => c,
            Err(e) => {
                self.counters.invalid_payloads += 1;
                return Err(decode_rejection(kind, Some(operator.clone()), req.seq(), &e));
            }
        };
        if kind != CommandKind::Estop {
            if let Err(n) = self.arbiter.allows(now_ns, &operator) {
                self.counters.not_in_control += 1;
                self.counters.commands_rejected += 1;
                let who = match n.holder {
                    Some(h) => format!("control is held by `{h}`"),
                    None => "nobody holds control: acquire it first (query cdpr/<robot>/control)".to_string(),
                };
                return Err(rejected("operator", Reason::RejectedNotInControl, who));
            }
        }
        if let Err(r) = cmd.validate(&self.limits) {
            self.counters.commands_rejected += 1;
            return Err(rejected(
                r.field,
                r.reason,
                format!("{} is {}", r.field, r.reason),
            ));
        }
        cmd.sequence = self.next_sequence();
        self.push(kind, cmd);
        Ok(())
    }

    fn push(&mut self, kind: CommandKind, cmd: OperatorCommand) {
        if kind == CommandKind::Estop {
            self.queue.push_front((kind, cmd));
            return;
        }
        if kind == CommandKind::Velocity {
            if let Some(last) = self.queue.back_mut() {
                if last.0 == CommandKind::Velocity && last.1.source_id == cmd.source_id {
                    // Keep the newer sequence number: the core refuses older ones.
                    *last = (kind, cmd);
                    self.counters.commands_coalesced += 1;
                    return;
                }
            }
        }
        if self.queue.len() >= QUEUE_CAPACITY {
            if let Some(i) = self.queue.iter().position(|(k, _)| *k != CommandKind::Estop) {
                self.queue.remove(i);
                self.counters.commands_coalesced += 1;
            }
        }
        self.queue.push_back((kind, cmd));
    }

    /// A control request (the `control` queryable). Losing control to expiry on the way
    /// queues the stop, like [`Self::tick`].
    pub fn on_control(&mut self, req: &ControlRequest, now_ns: u64) -> (ControlReply, Option<Lost>) {
        let (reply, lost) = self
            .arbiter
            .request(now_ns, &req.operator, req.action, req.lease_s);
        if let Some(l) = &lost {
            self.stop_for(l, now_ns);
        }
        if reply.granted && req.action == ControlAction::Release {
            // Nobody is in control any more: nothing may keep the robot moving.
            let released = Lost {
                operator: req.operator.clone(),
                why: LostWhy::Released,
            };
            self.stop_for(&released, now_ns);
        }
        (reply, lost)
    }

    /// Once per bridge cycle: expire the lease; a lapse queues a controlled stop.
    pub fn tick(&mut self, now_ns: u64) -> Option<Lost> {
        let lost = self.arbiter.expire(now_ns)?;
        self.stop_for(&lost, now_ns);
        Some(lost)
    }

    /// An operator's liveliness token vanished.
    pub fn operator_gone(&mut self, operator: &str, now_ns: u64) -> Option<Lost> {
        let lost = self.arbiter.operator_gone(operator)?;
        self.stop_for(&lost, now_ns);
        Some(lost)
    }

    /// Drops what the lost holder still had queued and queues a hold (the core's
    /// controlled stop at the deceleration limit) in its place.
    fn stop_for(&mut self, lost: &Lost, now_ns: u64) {
        let gone = OperatorCommand::new(&lost.operator, 0, 0)
            .map(|c| c.source_id)
            .ok();
        self.queue
            .retain(|(k, c)| *k == CommandKind::Estop || Some(c.source_id) != gone);
        let seq = self.next_sequence();
        let hold = OperatorCommand::new(BRIDGE_SOURCE, seq, now_ns).expect("`bridge` is a valid source id");
        debug_assert_eq!(hold.mode(), Ok(CommandMode::Hold));
        self.queue.push_back((CommandKind::Hold, hold));
        tracing::warn!(operator = %lost.operator, why = ?lost.why, "control ended: stopping the robot");
    }

    /// Moves the queued commands to `out`, e-stops first; counts them as forwarded.
    pub fn drain(&mut self, out: &mut Vec<OperatorCommand>) {
        self.counters.commands_forwarded += self.queue.len() as u64;
        out.extend(self.queue.drain(..).map(|(_, c)| c));
    }
}

/// Human words for a [`LostWhy`].
pub fn lost_message(l: &Lost) -> String {
    match l.why {
        LostWhy::LeaseLapsed => format!("`{}` lost control: lease not renewed; robot stopping", l.operator),
        LostWhy::LivelinessLost => {
            format!("`{}` lost control: operator vanished; robot stopping", l.operator)
        }
        LostWhy::Released => format!("`{}` released control; robot stopping", l.operator),
    }
}

fn decode_rejection(
    kind: CommandKind,
    operator: Option<String>,
    seq: Option<u32>,
    e: &DecodeError,
) -> Rejected {
    Rejected {
        kind,
        operator,
        seq,
        field: e.field.clone(),
        reason: cdpr_json::reason_for(e.kind),
        message: e.to_string(),
    }
}

#[cfg(test)]
#[path = "ingress_tests.rs"]
mod tests;
