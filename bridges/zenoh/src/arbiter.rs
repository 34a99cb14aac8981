//! Control arbitration: at most one operator holds control, under a lease it must renew,
//! bound to the Zenoh session that acquired it by a [`ControlToken`].
//!
//! Pure state over an injected clock (`now_ns`) and injected tokens, so every rule is tested
//! without Zenoh. The bridge asks [`Arbiter::allows`] before forwarding a command, calls
//! [`Arbiter::expire`] every cycle, [`Arbiter::operator_present`] and
//! [`Arbiter::operator_gone`] as operators' liveliness tokens come and go, and
//! [`Arbiter::watchdog_stopped`] when the core's command watchdog stops the robot; a
//! [`Lost`] means "stop the robot".
//!
//! Who is the holder: the session that got the token in the reply to its `acquire` (only
//! the querier receives a reply). A command, renew or release naming the holder without
//! that token comes from another session and is refused with
//! [`Reason::NotTheHolderSession`], whatever `operator` it writes.
//!
//! E-stop is not arbitrated: any operator that Zenoh's access control lets put on the
//! e-stop key is obeyed, holder or not (the bridge never asks the arbiter for it).

use std::collections::BTreeSet;

use cdpr_json::{ControlAction, ControlReply};
use cdpr_msgs::Reason;

use crate::source::SourceId;
use crate::token::ControlToken;

/// Lease bounds, in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaseLimits {
    /// Lease granted when the request names none.
    pub default_s: f64,
    /// Shortest lease granted (a shorter request is raised to this).
    pub min_s: f64,
    /// Longest lease granted (a longer request is cut to this): bounds how long a frozen
    /// operator can keep control while its liveliness token stays up. At most
    /// [`LeaseLimits::MAX_S`].
    pub max_s: f64,
}

impl LeaseLimits {
    /// The longest lease any configuration may grant, s: a frozen operator (SIGSTOP, a hung
    /// UI) whose Zenoh session and liveliness token stay up keeps control at most this long.
    pub const MAX_S: f64 = 5.0;
}

impl Default for LeaseLimits {
    fn default() -> Self {
        Self {
            default_s: 2.0,
            min_s: 0.2,
            max_s: Self::MAX_S,
        }
    }
}

/// Why control was lost.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LostWhy {
    /// The lease was not renewed in time.
    LeaseLapsed,
    /// The operator's liveliness token vanished (process died, network cut).
    LivelinessLost,
    /// The operator released control (never produced by the arbiter; the ingress uses it
    /// to queue the same stop).
    Released,
}

/// Control was taken from `operator`: the robot must stop.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lost {
    pub operator: SourceId,
    pub why: LostWhy,
}

/// A command the holder's session may not send now, or one from someone else.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct NotInControl {
    /// Who holds control, if anyone.
    pub holder: Option<SourceId>,
    /// [`Reason::RejectedNotInControl`] (another operator, or nobody, holds control),
    /// [`Reason::NotTheHolderSession`] (the holder's id without its token) or
    /// [`Reason::CommandTimeout`] (the holder must renew after a watchdog stop).
    pub reason: Reason,
    /// A sentence for people.
    pub message: String,
}

/// The answer to a control request.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// What the querier gets.
    pub reply: ControlReply,
    /// Control lost on the way (a lapsed lease expired first).
    pub lost: Option<Lost>,
    /// When refused, the machine-readable reason (announced as a `command_rejected` event
    /// when it is [`Reason::NotTheHolderSession`]).
    pub refused: Option<Reason>,
}

#[derive(Debug, Clone)]
struct Holder {
    operator: SourceId,
    token: ControlToken,
    expires_ns: u64,
    /// The core's command watchdog stopped the robot while this holder moved it: its next
    /// motion command needs a renew first (a frozen operator must not resume on its own).
    needs_renew: bool,
}

/// The arbitration state.
#[derive(Debug, Clone)]
pub struct Arbiter {
    limits: LeaseLimits,
    holder: Option<Holder>,
    /// Operator ids whose liveliness token is present.
    present: BTreeSet<SourceId>,
}

fn secs_to_ns(s: f64) -> u64 {
    (s * 1e9) as u64
}

impl Arbiter {
    pub fn new(limits: LeaseLimits) -> Self {
        Self {
            limits,
            holder: None,
            present: BTreeSet::new(),
        }
    }

    /// Who holds control now (a lapsed lease still counts until [`Self::expire`] runs).
    pub fn holder(&self) -> Option<SourceId> {
        self.holder.as_ref().map(|h| h.operator)
    }

    /// Seconds left on the holder's lease.
    pub fn remaining_s(&self, now_ns: u64) -> Option<f64> {
        self.holder
            .as_ref()
            .map(|h| h.expires_ns.saturating_sub(now_ns) as f64 * 1e-9)
    }

    fn lease_s(&self, requested: Option<f64>) -> f64 {
        let l = self.limits;
        match requested {
            Some(s) if s.is_finite() => s.clamp(l.min_s, l.max_s),
            _ => l.default_s,
        }
    }

    /// Handles an acquire / renew / release request from `operator`, which presented
    /// `presented` (the attachment of its query, if it was a token). `fresh` is the token
    /// a granted acquire hands out (the caller draws it, so this stays pure; only an
    /// acquire needs one, and an acquire without one is refused).
    ///
    /// Acquire needs the operator's liveliness token to be present, and nobody else in
    /// control; acquire while holding (with the token) renews and hands the same token
    /// back. Renew and release need the holder's token; renew without holding is refused
    /// (the operator must notice it lost control rather than silently regain it). A lapsed
    /// lease is expired first, so a stale holder never blocks an acquire.
    pub fn request(
        &mut self,
        now_ns: u64,
        operator: SourceId,
        action: ControlAction,
        lease_s: Option<f64>,
        presented: Option<&ControlToken>,
        fresh: Option<ControlToken>,
    ) -> Decision {
        let lost = self.expire(now_ns);
        let lease = self.lease_s(lease_s);
        let current = self.holder();
        let named = current == Some(operator);
        let proven = self.holder.as_ref().is_some_and(|h| h.token.matches(presented));
        let refuse = |reason: Reason, why: &str| Decision {
            reply: refusal(current, why),
            lost: lost.clone(),
            refused: Some(reason),
        };
        if named && !proven {
            return refuse(
                Reason::NotTheHolderSession,
                "refused: this session does not hold control (no or wrong control token)",
            );
        }
        match (action, self.holder.as_mut()) {
            // Named means there is a holder: the pattern only says so to the compiler.
            (ControlAction::Acquire | ControlAction::Renew, Some(h)) if named => {
                h.expires_ns = now_ns.saturating_add(secs_to_ns(lease));
                h.needs_renew = false;
                let token = (action == ControlAction::Acquire).then(|| h.token.to_hex());
                Decision {
                    reply: grant(Some(operator), Some(lease), None, token),
                    lost,
                    refused: None,
                }
            }
            (ControlAction::Acquire, _) if current.is_some() => refuse(
                Reason::RejectedNotInControl,
                "control is held by another operator",
            ),
            (ControlAction::Acquire, _) if !self.present.contains(&operator) => refuse(
                Reason::NotTheHolderSession,
                "refused: this operator has not declared its presence (its front-end's presence token)",
            ),
            (ControlAction::Acquire, _) => {
                let Some(fresh) = fresh else {
                    return refuse(
                        Reason::RejectedNotInControl,
                        "refused: the bridge has no control token to hand out",
                    );
                };
                let token = fresh.to_hex();
                self.holder = Some(Holder {
                    operator,
                    token: fresh,
                    expires_ns: now_ns.saturating_add(secs_to_ns(lease)),
                    needs_renew: false,
                });
                Decision {
                    reply: grant(Some(operator), Some(lease), None, Some(token)),
                    lost,
                    refused: None,
                }
            }
            (ControlAction::Renew, _) => refuse(
                Reason::RejectedNotInControl,
                "renew refused: this operator does not hold control",
            ),
            (ControlAction::Release, _) if named => {
                self.holder = None;
                Decision {
                    reply: grant(None, None, Some("released"), None),
                    lost,
                    refused: None,
                }
            }
            (ControlAction::Release, _) => refuse(
                Reason::RejectedNotInControl,
                "release refused: this operator does not hold control",
            ),
        }
    }

    /// May `operator`, presenting `presented`, send a command now? `motion` (velocity,
    /// pose, trajectory, as opposed to hold and reset) is what a watchdog stop holds back
    /// until a renew.
    pub fn allows(
        &self,
        now_ns: u64,
        operator: SourceId,
        presented: Option<&ControlToken>,
        motion: bool,
    ) -> Result<(), NotInControl> {
        let live = self.holder.as_ref().filter(|h| now_ns < h.expires_ns);
        let Some(h) = live else {
            return Err(NotInControl {
                holder: None,
                reason: Reason::RejectedNotInControl,
                message: "nobody holds control: acquire it first (query cdpr/<robot>/control)".into(),
            });
        };
        let refuse = |reason: Reason, message: String| {
            Err(NotInControl {
                holder: Some(h.operator),
                reason,
                message,
            })
        };
        if h.operator != operator {
            refuse(
                Reason::RejectedNotInControl,
                format!("control is held by `{}`", h.operator),
            )
        } else if !h.token.matches(presented) {
            refuse(
                Reason::NotTheHolderSession,
                format!(
                    "`{operator}` holds control from another session: this one has no or a wrong control token"
                ),
            )
        } else if h.needs_renew && motion {
            refuse(
                Reason::CommandTimeout,
                "the command watchdog stopped the robot: renew control before moving again".into(),
            )
        } else {
            Ok(())
        }
    }

    /// A sign of life from the holder's session, for front-ends whose protocol has no renew
    /// of its own (ROS 2: a `cmd_vel` from the holder's session): extends the lease by the
    /// default lease, as a renew would, but only while no watchdog stop awaits an explicit
    /// renew (a frozen operator's resumed stream must not restart the robot on its own)
    /// and the lease has not lapsed. Returns whether the lease was extended.
    pub fn keep_alive(&mut self, now_ns: u64, operator: SourceId, presented: Option<&ControlToken>) -> bool {
        let lease = secs_to_ns(self.limits.default_s);
        match &mut self.holder {
            Some(h)
                if h.operator == operator
                    && h.token.matches(presented)
                    && !h.needs_renew
                    && now_ns < h.expires_ns =>
            {
                h.expires_ns = h.expires_ns.max(now_ns.saturating_add(lease));
                true
            }
            _ => false,
        }
    }

    /// The core's command watchdog stopped a motion (the holder stopped sending): the
    /// holder's next motion command needs a renew first. Returns whether a holder was
    /// flagged.
    pub fn watchdog_stopped(&mut self) -> bool {
        match &mut self.holder {
            Some(h) => {
                h.needs_renew = true;
                true
            }
            None => false,
        }
    }

    /// Frees control if the lease has lapsed.
    pub fn expire(&mut self, now_ns: u64) -> Option<Lost> {
        match &self.holder {
            Some(h) if now_ns >= h.expires_ns => {
                let operator = h.operator;
                self.holder = None;
                Some(Lost {
                    operator,
                    why: LostWhy::LeaseLapsed,
                })
            }
            _ => None,
        }
    }

    /// The liveliness token of `operator` appeared.
    pub fn operator_present(&mut self, operator: SourceId) {
        self.present.insert(operator);
    }

    /// The liveliness token of `operator` vanished: frees control if it held it.
    pub fn operator_gone(&mut self, operator: SourceId) -> Option<Lost> {
        self.present.remove(&operator);
        if self.holder() == Some(operator) {
            self.holder = None;
            Some(Lost {
                operator,
                why: LostWhy::LivelinessLost,
            })
        } else {
            None
        }
    }
}

fn grant(
    holder: Option<SourceId>,
    lease_s: Option<f64>,
    reason: Option<&str>,
    token: Option<String>,
) -> ControlReply {
    ControlReply {
        granted: true,
        holder: holder.map(|h| h.to_string()),
        lease_s,
        reason: reason.map(str::to_string),
        token,
    }
}

fn refusal(holder: Option<SourceId>, reason: &str) -> ControlReply {
    ControlReply {
        granted: false,
        holder: holder.map(|h| h.to_string()),
        lease_s: None,
        reason: Some(reason.to_string()),
        token: None,
    }
}

#[cfg(test)]
mod tests;
