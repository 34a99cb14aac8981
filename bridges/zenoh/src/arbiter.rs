//! Control arbitration: at most one operator holds control, under a lease it must renew.
//!
//! Pure state over an injected clock (`now_ns`), so every rule is tested without Zenoh.
//! The bridge asks [`Arbiter::allows`] before forwarding a command, calls
//! [`Arbiter::expire`] every cycle and [`Arbiter::operator_gone`] when an operator's
//! liveliness token disappears; a [`Lost`] from either means "stop the robot".
//!
//! E-stop is not arbitrated: any operator that Zenoh's access control lets put on the
//! e-stop key is obeyed, holder or not (the bridge never asks the arbiter for it).

use cdpr_json::{ControlAction, ControlReply};

/// Lease bounds, in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaseLimits {
    /// Lease granted when the request names none.
    pub default_s: f64,
    /// Shortest lease granted (a shorter request is raised to this).
    pub min_s: f64,
    /// Longest lease granted (a longer request is cut to this): bounds how long a frozen
    /// operator can keep control while its liveliness token stays up.
    pub max_s: f64,
}

impl Default for LeaseLimits {
    fn default() -> Self {
        Self {
            default_s: 2.0,
            min_s: 0.2,
            max_s: 30.0,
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
    pub operator: String,
    pub why: LostWhy,
}

/// A command from someone who does not hold control.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotInControl {
    /// Who holds control, if anyone.
    pub holder: Option<String>,
}

#[derive(Debug, Clone)]
struct Holder {
    operator: String,
    expires_ns: u64,
}

/// The arbitration state.
#[derive(Debug, Clone)]
pub struct Arbiter {
    limits: LeaseLimits,
    holder: Option<Holder>,
}

fn secs_to_ns(s: f64) -> u64 {
    (s * 1e9) as u64
}

impl Arbiter {
    pub fn new(limits: LeaseLimits) -> Self {
        Self { limits, holder: None }
    }

    /// Who holds control now (a lapsed lease still counts until [`Self::expire`] runs).
    pub fn holder(&self) -> Option<&str> {
        self.holder.as_ref().map(|h| h.operator.as_str())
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

    /// Handles an acquire / renew / release request from `operator`.
    ///
    /// Acquire while holding renews; renew without holding is refused (the operator must
    /// notice it lost control rather than silently regain it); release by a non-holder is
    /// refused. A lapsed lease is expired first, so a stale holder never blocks an acquire.
    pub fn request(
        &mut self,
        now_ns: u64,
        operator: &str,
        action: ControlAction,
        lease_s: Option<f64>,
    ) -> (ControlReply, Option<Lost>) {
        let lost = self.expire(now_ns);
        let lease = self.lease_s(lease_s);
        let current = self.holder().map(str::to_string);
        let mine = current.as_deref() == Some(operator);
        let reply = match action {
            ControlAction::Acquire | ControlAction::Renew
                if mine || (current.is_none() && action == ControlAction::Acquire) =>
            {
                self.holder = Some(Holder {
                    operator: operator.to_string(),
                    expires_ns: now_ns.saturating_add(secs_to_ns(lease)),
                });
                grant(Some(operator), Some(lease), None)
            }
            ControlAction::Acquire => refuse(current, "control is held by another operator"),
            ControlAction::Renew => refuse(current, "renew refused: this operator does not hold control"),
            ControlAction::Release if mine => {
                self.holder = None;
                grant(None, None, Some("released"))
            }
            ControlAction::Release => refuse(current, "release refused: this operator does not hold control"),
        };
        (reply, lost)
    }

    /// May `operator` command the robot now?
    pub fn allows(&self, now_ns: u64, operator: &str) -> Result<(), NotInControl> {
        match &self.holder {
            Some(h) if h.operator == operator && now_ns < h.expires_ns => Ok(()),
            Some(h) => Err(NotInControl {
                holder: (now_ns < h.expires_ns).then(|| h.operator.clone()),
            }),
            None => Err(NotInControl { holder: None }),
        }
    }

    /// Frees control if the lease has lapsed.
    pub fn expire(&mut self, now_ns: u64) -> Option<Lost> {
        match &self.holder {
            Some(h) if now_ns >= h.expires_ns => {
                let operator = self.holder.take().map(|h| h.operator).unwrap_or_default();
                Some(Lost {
                    operator,
                    why: LostWhy::LeaseLapsed,
                })
            }
            _ => None,
        }
    }

    /// The liveliness token of `operator` vanished: frees control if it held it.
    pub fn operator_gone(&mut self, operator: &str) -> Option<Lost> {
        if self.holder() == Some(operator) {
            self.holder = None;
            Some(Lost {
                operator: operator.to_string(),
                why: LostWhy::LivelinessLost,
            })
        } else {
            None
        }
    }
}

fn grant(holder: Option<&str>, lease_s: Option<f64>, reason: Option<&str>) -> ControlReply {
    ControlReply {
        granted: true,
        holder: holder.map(str::to_string),
        lease_s,
        reason: reason.map(str::to_string),
    }
}

fn refuse(holder: Option<String>, reason: &str) -> ControlReply {
    ControlReply {
        granted: false,
        holder,
        lease_s: None,
        reason: Some(reason.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    fn arb() -> Arbiter {
        Arbiter::new(LeaseLimits::default())
    }

    #[test]
    fn one_holder_at_a_time() {
        let mut a = arb();
        let (r, _) = a.request(0, "alice", ControlAction::Acquire, Some(1.0));
        assert!(r.granted);
        assert_eq!(r.lease_s, Some(1.0));
        let (r, _) = a.request(S / 2, "bob", ControlAction::Acquire, None);
        assert!(!r.granted);
        assert_eq!(r.holder.as_deref(), Some("alice"));
        assert!(a.allows(S / 2, "alice").is_ok());
        assert_eq!(
            a.allows(S / 2, "bob").unwrap_err().holder.as_deref(),
            Some("alice")
        );
    }

    #[test]
    fn lease_lapses_unless_renewed() {
        let mut a = arb();
        a.request(0, "alice", ControlAction::Acquire, Some(1.0));
        assert!(a.expire(S / 2).is_none());
        let (r, _) = a.request(S * 9 / 10, "alice", ControlAction::Renew, Some(1.0));
        assert!(r.granted);
        assert!(a.expire(S * 3 / 2).is_none(), "renewed until 1.9 s");
        assert!(a.allows(S * 19 / 10, "alice").is_err(), "not allowed once lapsed");
        let lost = a.expire(S * 2).expect("lapsed");
        assert_eq!(lost.why, LostWhy::LeaseLapsed);
        assert_eq!(a.holder(), None);
        let (r, _) = a.request(S * 2, "alice", ControlAction::Renew, None);
        assert!(!r.granted, "renew after losing control is refused");
    }

    #[test]
    fn a_lapsed_holder_does_not_block_others() {
        let mut a = arb();
        a.request(0, "alice", ControlAction::Acquire, Some(0.5));
        let (r, lost) = a.request(S, "bob", ControlAction::Acquire, None);
        assert!(r.granted);
        assert_eq!(lost.map(|l| l.operator).as_deref(), Some("alice"));
        assert_eq!(a.holder(), Some("bob"));
    }

    #[test]
    fn liveliness_loss_frees_control_only_for_the_holder() {
        let mut a = arb();
        a.request(0, "alice", ControlAction::Acquire, None);
        assert!(a.operator_gone("bob").is_none());
        assert_eq!(a.operator_gone("alice").unwrap().why, LostWhy::LivelinessLost);
        assert_eq!(a.holder(), None);
    }

    #[test]
    fn release_only_by_the_holder() {
        let mut a = arb();
        a.request(0, "alice", ControlAction::Acquire, None);
        assert!(!a.request(1, "bob", ControlAction::Release, None).0.granted);
        assert!(a.request(2, "alice", ControlAction::Release, None).0.granted);
        assert_eq!(a.holder(), None);
    }

    #[test]
    fn lease_is_clamped() {
        let mut a = arb();
        let (r, _) = a.request(0, "alice", ControlAction::Acquire, Some(1e6));
        assert_eq!(r.lease_s, Some(30.0));
        let (r, _) = a.request(0, "alice", ControlAction::Renew, Some(0.0));
        assert_eq!(r.lease_s, Some(0.2));
        let (r, _) = a.request(0, "alice", ControlAction::Renew, Some(f64::NAN));
        assert_eq!(r.lease_s, Some(2.0));
    }
}
