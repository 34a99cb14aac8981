//! What happens to a command between a front-end and iceoryx2: core link, arbitration,
//! the core's limits, coalescing, the queue. Pure over an injected clock: the [`crate::hub`]
//! calls it under one mutex for every front-end, and the bridge's loop drains the queue
//! once per cycle.
//!
//! Order of the checks (which reason a command gets when several apply): decoding (the
//! front-end's, handed in as [`Malformed`]), the core link, arbitration, then finiteness
//! and limits by the core's own `OperatorCommand::validate`, once.
//!
//! Coalescing: the core takes every command of a tick but acts on the newest, so a flood
//! is pointless past the tick rate. A velocity command that arrives while the previous
//! one is still queued replaces it (counted in `commands_coalesced`). Other kinds are
//! queued in order (a reset followed by a velocity must not lose the reset), at most
//! [`QUEUE_CAPACITY`]; past that the oldest non-e-stop entry is dropped and counted. An
//! e-stop is never coalesced, never dropped, and goes to the front.

use std::collections::VecDeque;

use cdpr_json::{BridgeCounters, CommandKind, ControlAction, CoreLink, DecodeError};
use cdpr_msgs::{CommandLimits, CommandMode, OperatorCommand, Reason, Rejection};

use crate::arbiter::{Arbiter, Decision, LeaseLimits, Lost, LostWhy, NotInControl};
use crate::command::{Command, CommandBody, ControlCall, Malformed};
use crate::source::SourceId;
use crate::token::ControlToken;

/// Most commands queued between two bridge cycles (the core's command buffer holds 32).
pub const QUEUE_CAPACITY: usize = 16;

/// Why a command was not forwarded. Each maps to the reason code, field and sentence of
/// the `command_rejected` event that announces it (and that any front-end may reply with).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// The payload did not decode.
    #[error("{0}")]
    Malformed(DecodeError),
    /// The bridge hears no core: nothing but an e-stop is forwarded.
    #[error("the bridge hears no core ({}): nothing is forwarded", .0.as_str())]
    CoreLost(CoreLink),
    /// Arbitration: not the holder, not the holder's session, or a renew is due.
    #[error(transparent)]
    NotInControl(NotInControl),
    /// Outside the core's limits, or a non-finite number (`OperatorCommand::validate`).
    #[error("{} is {}", .0.field, .0.reason)]
    OutOfLimits(Rejection),
}

impl Refusal {
    /// The reason code of the event.
    pub fn reason(&self) -> Reason {
        match self {
            Self::Malformed(e) => e.reason(),
            Self::CoreLost(_) => Reason::CoreLost,
            Self::NotInControl(n) => n.reason,
            Self::OutOfLimits(r) => r.reason,
        }
    }

    /// The field the event names (`""` when the problem is not one field's).
    pub fn field(&self) -> &str {
        match self {
            Self::Malformed(e) => &e.field,
            Self::CoreLost(_) => "",
            Self::NotInControl(_) => "operator",
            Self::OutOfLimits(r) => r.field,
        }
    }
}

/// A command that was not forwarded: who sent what, and why. Becomes a `command_rejected`
/// event.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{} command refused: {refusal}", .kind.key_suffix())]
pub struct Rejected {
    pub kind: CommandKind,
    /// The sender, when the payload named one that could be read.
    pub operator: Option<SourceId>,
    /// The sender's own sequence number, if it sent one.
    pub seq: Option<u32>,
    #[source]
    pub refusal: Refusal,
}

impl Rejected {
    pub fn reason(&self) -> Reason {
        self.refusal.reason()
    }

    pub fn field(&self) -> &str {
        self.refusal.field()
    }

    /// The sentence of the event.
    pub fn message(&self) -> String {
        self.refusal.to_string()
    }
}

/// A command that was queued.
#[derive(Debug, Clone, PartialEq)]
pub enum Accepted {
    /// As sent.
    Queued,
    /// An e-stop whose payload was invalid: obeyed all the same (an e-stop must never fail
    /// because of what it carries), and the problem announced.
    EstopDespite(DecodeError),
}

/// The sentence announcing an e-stop obeyed despite `e`.
pub fn estop_despite_message(e: &DecodeError) -> String {
    format!("e-stop obeyed although its payload is invalid: {e}")
}

/// The bridge's command state.
#[derive(Debug)]
pub struct Ingress {
    limits: CommandLimits,
    arbiter: Arbiter,
    counters: BridgeCounters,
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

    /// Who holds control, for how long (read-only: every change goes through the ingress,
    /// which also keeps the queue and the counters in step).
    pub fn arbiter(&self) -> &Arbiter {
        &self.arbiter
    }

    /// The ingress's counters (the egress adds its own in `Hub::counters`).
    pub fn counters(&self) -> &BridgeCounters {
        &self.counters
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
        self.counters.telemetry_received += 1;
        let watchdog = reason == Some(Reason::CommandTimeout);
        let edge = watchdog && !self.watchdog_seen;
        self.watchdog_seen = watchdog;
        edge && mode != Some(CommandMode::Hold) && self.arbiter.watchdog_stopped()
    }

    /// One command from a front-end, decoded (or not), with the control token its sender
    /// presented (its session binding, if it carried one that parses).
    pub fn on_command(
        &mut self,
        decoded: Result<Command, Malformed>,
        token: Option<&ControlToken>,
        now_ns: u64,
    ) -> Result<Accepted, Rejected> {
        let cmd = match decoded {
            Ok(c) => c,
            Err(m) if m.kind == CommandKind::Estop => return Ok(self.estop_despite(&m, now_ns)),
            Err(m) => {
                self.counters.invalid_payloads += 1;
                self.counters.commands_rejected += 1;
                return Err(Rejected {
                    kind: m.kind,
                    operator: None,
                    seq: None,
                    refusal: Refusal::Malformed(m.error),
                });
            }
        };
        let kind = cmd.body.kind();
        if kind == CommandKind::Estop {
            // Not arbitrated, whatever the sender, control or the core link; the valid
            // payload only names the source.
            let seq = self.next_sequence();
            self.push(kind, cmd.to_operator_command(seq, now_ns));
            return Ok(Accepted::Queued);
        }
        let rejected = |refusal| Rejected {
            kind,
            operator: Some(cmd.source),
            seq: cmd.seq,
            refusal,
        };
        if self.core != CoreLink::Live {
            self.counters.refused_core_lost += 1;
            self.counters.commands_rejected += 1;
            return Err(rejected(Refusal::CoreLost(self.core)));
        }
        let motion = matches!(
            cmd.body,
            CommandBody::Velocity { .. } | CommandBody::Pose { .. } | CommandBody::Trajectory(_)
        );
        if let Err(n) = self.arbiter.allows(now_ns, cmd.source, token, motion) {
            self.counters.commands_rejected += 1;
            match n.reason {
                Reason::NotTheHolderSession => self.counters.not_the_holder_session += 1,
                Reason::RejectedNotInControl => self.counters.not_in_control += 1,
                _ => {}
            }
            return Err(rejected(Refusal::NotInControl(n)));
        }
        // The sequence is set once the command is accepted, so refusals leave no gaps.
        let mut out = cmd.to_operator_command(0, now_ns);
        if let Err(r) = out.validate(&self.limits) {
            self.counters.commands_rejected += 1;
            return Err(rejected(Refusal::OutOfLimits(r)));
        }
        out.sequence = self.next_sequence();
        self.push(kind, out);
        Ok(Accepted::Queued)
    }

    /// A payload on the e-stop channel that did not decode: an e-stop all the same
    /// (category 1: the core's e-stop path), counted and announced, the bridge its source.
    fn estop_despite(&mut self, m: &Malformed, now_ns: u64) -> Accepted {
        let seq = self.next_sequence();
        self.counters.invalid_payloads += 1;
        self.counters.estops_with_invalid_payload += 1;
        tracing::warn!(
            field = %m.error.field,
            reason = %m.error.reason(),
            bytes = m.bytes,
            "{}",
            estop_despite_message(&m.error)
        );
        let estop = Command::new(SourceId::BRIDGE, None, CommandBody::Estop);
        self.push(CommandKind::Estop, estop.to_operator_command(seq, now_ns));
        Accepted::EstopDespite(m.error.clone())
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
        req: &ControlCall,
        token: Option<&ControlToken>,
        fresh: Option<ControlToken>,
        now_ns: u64,
    ) -> Decision {
        if self.core != CoreLink::Live && req.action != ControlAction::Release {
            self.counters.refused_core_lost += 1;
            let lost = self.tick(now_ns);
            return Decision {
                reply: cdpr_json::ControlReply {
                    granted: false,
                    holder: self.arbiter.holder().map(|h| h.to_string()),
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
            .request(now_ns, req.operator, req.action, req.lease_s, token, fresh);
        if let Some(l) = &d.lost {
            self.stop_for(l, now_ns);
        }
        if d.refused == Some(Reason::NotTheHolderSession) {
            self.counters.not_the_holder_session += 1;
        }
        if d.reply.granted && req.action == ControlAction::Release {
            // Nobody is in control any more: nothing may keep the robot moving.
            let released = Lost {
                operator: req.operator,
                why: LostWhy::Released,
            };
            self.stop_for(&released, now_ns);
        }
        d
    }

    /// A sign of life from the holder's session ([`Arbiter::keep_alive`]).
    pub fn keep_alive(&mut self, operator: SourceId, token: Option<&ControlToken>, now_ns: u64) -> bool {
        self.arbiter.keep_alive(now_ns, operator, token)
    }

    /// An operator's liveliness token appeared.
    pub fn operator_present(&mut self, operator: SourceId) {
        self.arbiter.operator_present(operator);
    }

    /// Once per bridge cycle: expire the lease; a lapse queues a controlled stop.
    pub fn tick(&mut self, now_ns: u64) -> Option<Lost> {
        let lost = self.arbiter.expire(now_ns)?;
        self.stop_for(&lost, now_ns);
        Some(lost)
    }

    /// An operator's liveliness token vanished.
    pub fn operator_gone(&mut self, operator: SourceId, now_ns: u64) -> Option<Lost> {
        let lost = self.arbiter.operator_gone(operator)?;
        self.stop_for(&lost, now_ns);
        Some(lost)
    }

    /// Drops what the lost holder still had queued and queues a hold (the core's
    /// controlled stop at the deceleration limit) in its place.
    fn stop_for(&mut self, lost: &Lost, now_ns: u64) {
        let gone = lost.operator.to_bytes();
        self.queue
            .retain(|(k, c)| *k == CommandKind::Estop || c.source_id != gone);
        let seq = self.next_sequence();
        let hold = Command::new(SourceId::BRIDGE, None, CommandBody::Hold).to_operator_command(seq, now_ns);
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

#[cfg(test)]
mod tests;
