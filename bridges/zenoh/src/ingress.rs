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
    BridgeCounters, CommandKind, ControlAction, ControlRequest, CoreLink, DecodeError, OperatorRequest,
};
use cdpr_msgs::{CommandLimits, CommandMode, OperatorCommand, Reason};

use crate::arbiter::{Arbiter, Decision, LeaseLimits, Lost, LostWhy};
use crate::token::ControlToken;

/// Most commands queued between two bridge cycles (the core's command buffer holds 32).
pub const QUEUE_CAPACITY: usize = 16;

/// The source id of commands the bridge itself issues (the stop when control is lost, an
/// e-stop whose payload named no valid operator).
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

/// A command that was queued.
#[derive(Debug, Clone, PartialEq)]
pub enum Accepted {
    /// As sent.
    Queued,
    /// An e-stop whose payload was invalid: obeyed all the same (an e-stop must never fail
    /// because of what it carries), and the problem announced.
    EstopDespite(Rejected),
}

/// The bridge's command state.
#[derive(Debug)]
pub struct Ingress {
    limits: CommandLimits,
    pub arbiter: Arbiter,
    pub counters: BridgeCounters,
    queue: VecDeque<(CommandKind, OperatorCommand)>,
    sequence: u32,
    core: CoreLink,
    /// Whether the last telemetry sample reported a command-watchdog stop (edge detection:
    /// the reason stays `command_timeout` for as long as the robot rests).
    watchdog_seen: bool,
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
            core: CoreLink::Waiting,
            watchdog_seen: false,
        }
    }

    fn next_sequence(&mut self) -> u32 {
        self.sequence = self.sequence.wrapping_add(1);
        self.sequence
    }

    /// Whether the bridge hears the core.
    pub fn core(&self) -> CoreLink {
        self.core
    }

    /// Sets the core link; returns the previous state when it changed.
    pub fn set_core(&mut self, link: CoreLink) -> Option<CoreLink> {
        let was = std::mem::replace(&mut self.core, link);
        (was != link).then_some(was)
    }

    /// One telemetry sample's safety reason and mode. On the edge into a command-watchdog
    /// stop of a motion (not of a hold: an operator who sent hold and went quiet is not a
    /// frozen one), the holder must renew before its next motion command is forwarded.
    /// Returns whether a holder was flagged.
    pub fn on_telemetry(&mut self, reason: Option<Reason>, mode: Option<CommandMode>) -> bool {
        let watchdog = reason == Some(Reason::CommandTimeout);
        let edge = watchdog && !self.watchdog_seen;
        self.watchdog_seen = watchdog;
        edge && mode != Some(CommandMode::Hold) && self.arbiter.watchdog_stopped()
    }

    /// One put on `cdpr/<robot>/cmd/<kind>`, whose attachment was `token` (if it parsed as
    /// one).
    pub fn on_command(
        &mut self,
        kind: CommandKind,
        bytes: &[u8],
        token: Option<&ControlToken>,
        now_ns: u64,
    ) -> Result<Accepted, Rejected> {
        if kind == CommandKind::Estop {
            return Ok(self.on_estop(bytes, now_ns));
        }
        let req = match OperatorRequest::decode(kind, bytes) {
            Ok(r) => r,
            Err(e) => {
                self.counters.invalid_payloads += 1;
                self.counters.commands_rejected += 1;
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
                self.counters.commands_rejected += 1;
                return Err(decode_rejection(kind, Some(operator.clone()), req.seq(), &e));
            }
        };
        if self.core != CoreLink::Live {
            self.counters.refused_core_lost += 1;
            self.counters.commands_rejected += 1;
            let why = format!(
                "the bridge hears no core ({}): nothing is forwarded",
                self.core.as_str()
            );
            return Err(rejected("", Reason::CoreLost, why));
        }
        let motion = matches!(
            kind,
            CommandKind::Velocity | CommandKind::Pose | CommandKind::Trajectory
        );
        if let Err(n) = self.arbiter.allows(now_ns, &operator, token, motion) {
            self.counters.commands_rejected += 1;
            match n.reason {
                Reason::NotTheHolderSession => self.counters.not_the_holder_session += 1,
                Reason::RejectedNotInControl => self.counters.not_in_control += 1,
                _ => {}
            }
            return Err(rejected("operator", n.reason, n.message));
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
        Ok(Accepted::Queued)
    }

    /// A put on `cmd/estop`: always an e-stop (category 1: the core's e-stop path), whatever
    /// the payload, the sender, control or the core link. A valid payload only names the
    /// source; an invalid one is counted and announced, and the bridge is the source.
    fn on_estop(&mut self, bytes: &[u8], now_ns: u64) -> Accepted {
        let kind = CommandKind::Estop;
        let decoded = OperatorRequest::decode(kind, bytes).and_then(|r| {
            let seq = r.seq();
            r.to_command(0, now_ns).map(|c| (c, seq))
        });
        let seq = self.next_sequence();
        let (mut cmd, accepted) = match decoded {
            Ok((c, _)) => (c, Accepted::Queued),
            Err(e) => {
                self.counters.invalid_payloads += 1;
                self.counters.estops_with_invalid_payload += 1;
                let mut r = decode_rejection(kind, None, None, &e);
                r.message = format!("e-stop obeyed although its payload is invalid: {}", r.message);
                tracing::warn!(field = %r.field, reason = %r.reason, bytes = bytes.len(), "{}", r.message);
                let c = OperatorCommand::new(BRIDGE_SOURCE, 0, now_ns)
                    .expect("`bridge` is a valid source id")
                    .estop();
                (c, Accepted::EstopDespite(r))
            }
        };
        cmd.sequence = seq;
        self.push(kind, cmd);
        accepted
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

    /// A control request (the `control` queryable), with its query's attachment `token`
    /// and the `fresh` token a granted acquire hands out. While the core is not live,
    /// acquire and renew are refused ([`Reason::CoreLost`]): nobody may take or keep the
    /// right to move a robot the bridge cannot see (release stays possible). Losing control
    /// to expiry on the way queues the stop, like [`Self::tick`].
    pub fn on_control(
        &mut self,
        req: &ControlRequest,
        token: Option<&ControlToken>,
        fresh: ControlToken,
        now_ns: u64,
    ) -> Decision {
        if self.core != CoreLink::Live && req.action != ControlAction::Release {
            self.counters.refused_core_lost += 1;
            let lost = self.tick(now_ns);
            return Decision {
                reply: cdpr_json::ControlReply {
                    granted: false,
                    holder: self.arbiter.holder().map(str::to_string),
                    lease_s: None,
                    reason: Some(format!(
                        "refused: the bridge hears no core ({})",
                        self.core.as_str()
                    )),
                    token: None,
                },
                lost,
                refused: Some(Reason::CoreLost),
            };
        }
        let d = self
            .arbiter
            .request(now_ns, &req.operator, req.action, req.lease_s, token, fresh);
        if let Some(l) = &d.lost {
            self.stop_for(l, now_ns);
        }
        if d.refused == Some(Reason::NotTheHolderSession) {
            self.counters.not_the_holder_session += 1;
        }
        if d.reply.granted && req.action == ControlAction::Release {
            // Nobody is in control any more: nothing may keep the robot moving.
            let released = Lost {
                operator: req.operator.clone(),
                why: LostWhy::Released,
            };
            self.stop_for(&released, now_ns);
        }
        d
    }

    /// An operator's liveliness token appeared.
    pub fn operator_present(&mut self, operator: &str) {
        self.arbiter.operator_present(operator);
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
        reason: e.reason(),
        message: e.to_string(),
    }
}

#[cfg(test)]
#[path = "ingress_tests.rs"]
mod tests;
