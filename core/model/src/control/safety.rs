//! The loop's safety state machine, as pure data: it decides, each tick, whether the robot
//! may follow commands, must come to a controlled stop, or must hold still, and why.
//!
//! It knows nothing of transports: the loop feeds it the injected clock and what arrived
//! (commands, feedback, e-stop, reset) and reads back a [`Decision`] and at most one
//! [`Transition`] per tick for the event stream. Rules:
//! - **command watchdog**: no fresh command for `command_timeout` → controlled stop at the
//!   deceleration limit, then stopped; a fresh command resumes motion (not a fault);
//! - **drive feedback lost**: no feedback for `feedback_timeout` → fault: no new setpoints
//!   until feedback returns *and* an explicit reset;
//! - **e-stop**: latched; only an explicit reset clears it (and only while feedback is fresh).
//!   A category 1 stop: the setpoint decelerates at the limits, then the drive brakes;
//! - **tension bound about to be violated** (capacity margin below `min_margin`) → stop;
//! - **restart**: a core that starts against a drive that is already somewhere
//!   else than its home, or moving, latches [`SafetyState::Restarted`] and holds there;
//!   like an e-stop only an explicit reset clears it, so a restarted core never resumes a
//!   motion on its own (IEC 60204-1 §7.5: no automatic restart after an interruption).

/// Where the robot stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafetyState {
    /// Following commands.
    Ok,
    /// Decelerating to rest at the limits; setpoints still flow.
    Stopping,
    /// At rest, waiting for a fresh command.
    Stopped,
    /// E-stop latched: hold, only a reset clears it.
    EstopLatched,
    /// Drive feedback lost: hold, needs feedback back and a reset.
    Fault,
    /// The core (re)started against a drive that was running: hold where the winches are,
    /// only a reset clears it.
    Restarted,
}

/// Why the state is what it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafetyReason {
    None,
    CommandTimeout,
    FeedbackLost,
    Estop,
    TensionBound,
    /// An operator asked to stop (hold command).
    Requested,
    /// The core started against a running drive.
    Restarted,
}

/// What the loop must do this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// Shape the operator's command into the setpoint.
    Follow,
    /// Shape a controlled stop (decelerate at the limits).
    Stop,
    /// Publish no new setpoint motion: hold the last one.
    Hold,
}

/// A state change, for the event stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    pub from: SafetyState,
    pub to: SafetyState,
    pub reason: SafetyReason,
}

/// Timeouts (ns of the injected clock) and the tension margin to keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    pub command_timeout_ns: u64,
    pub feedback_timeout_ns: u64,
    /// Capacity margin (N) below which the loop stops rather than go on.
    pub min_margin: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            command_timeout_ns: 200_000_000,
            feedback_timeout_ns: 50_000_000,
            min_margin: 0.5,
        }
    }
}

/// Why a reset was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetRefused {
    /// Feedback is still missing: resetting would command a drive we cannot see.
    FeedbackMissing,
}

/// The state machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Safety {
    cfg: SafetyConfig,
    state: SafetyState,
    reason: SafetyReason,
    last_command_ns: Option<u64>,
    last_feedback_ns: Option<u64>,
    pending: Option<Transition>,
}

impl Safety {
    /// Starts stopped: nothing moves before the first fresh command.
    pub fn new(cfg: SafetyConfig) -> Self {
        Self {
            cfg,
            state: SafetyState::Stopped,
            reason: SafetyReason::None,
            last_command_ns: None,
            last_feedback_ns: None,
            pending: None,
        }
    }

    pub fn state(&self) -> SafetyState {
        self.state
    }

    pub fn reason(&self) -> SafetyReason {
        self.reason
    }

    fn go(&mut self, to: SafetyState, reason: SafetyReason) {
        if self.state != to || self.reason != reason {
            // Keep the first transition of a tick if several happen; the last state wins.
            let from = self.pending.map_or(self.state, |p| p.from);
            self.pending = Some(Transition { from, to, reason });
            self.state = to;
            self.reason = reason;
        }
    }

    /// A valid motion command arrived at `now`.
    pub fn command(&mut self, now: u64) {
        self.last_command_ns = Some(now);
        if matches!(self.state, SafetyState::Stopping | SafetyState::Stopped) && self.feedback_fresh(now) {
            self.go(SafetyState::Ok, SafetyReason::None);
        }
    }

    /// An operator asked to hold (stop, not a fault).
    pub fn hold(&mut self, now: u64) {
        self.last_command_ns = Some(now);
        if self.state == SafetyState::Ok {
            self.go(SafetyState::Stopping, SafetyReason::Requested);
        }
    }

    /// Drive feedback arrived at `now`.
    pub fn feedback(&mut self, now: u64) {
        self.last_feedback_ns = Some(now);
    }

    /// The core found the drive running when it started: latch [`SafetyState::Restarted`].
    pub fn restarted(&mut self) {
        if self.state != SafetyState::EstopLatched {
            self.go(SafetyState::Restarted, SafetyReason::Restarted);
        }
    }

    /// E-stop: always obeyed, latched.
    pub fn estop(&mut self) {
        self.go(SafetyState::EstopLatched, SafetyReason::Estop);
    }

    /// Explicit reset: clears an e-stop, a feedback fault or a restart latch when feedback
    /// is fresh.
    pub fn reset(&mut self, now: u64) -> Result<(), ResetRefused> {
        if !self.feedback_fresh(now) {
            return Err(ResetRefused::FeedbackMissing);
        }
        if matches!(
            self.state,
            SafetyState::EstopLatched | SafetyState::Fault | SafetyState::Restarted
        ) {
            self.go(SafetyState::Stopped, SafetyReason::None);
        }
        Ok(())
    }

    fn feedback_fresh(&self, now: u64) -> bool {
        self.last_feedback_ns
            .is_some_and(|t| now.saturating_sub(t) <= self.cfg.feedback_timeout_ns)
    }

    fn command_fresh(&self, now: u64) -> bool {
        self.last_command_ns
            .is_some_and(|t| now.saturating_sub(t) <= self.cfg.command_timeout_ns)
    }

    /// Once per tick, after the inputs: `at_rest` says whether the shaped setpoint has come
    /// to rest, `margin` is the capacity margin (N) of the setpoint about to be sent.
    /// Returns what to do and the tick's transition, if any.
    pub fn tick(&mut self, now: u64, at_rest: bool, margin: f64) -> (Decision, Option<Transition>) {
        if !self.feedback_fresh(now) && self.state != SafetyState::EstopLatched {
            self.go(SafetyState::Fault, SafetyReason::FeedbackLost);
        }
        match self.state {
            SafetyState::Ok => {
                if !self.command_fresh(now) {
                    self.go(SafetyState::Stopping, SafetyReason::CommandTimeout);
                } else if margin.is_nan() || margin < self.cfg.min_margin {
                    self.go(SafetyState::Stopping, SafetyReason::TensionBound);
                }
            }
            SafetyState::Stopping if at_rest => {
                let r = self.reason;
                self.go(SafetyState::Stopped, r);
            }
            _ => {}
        }
        let decision = match self.state {
            SafetyState::Ok => Decision::Follow,
            SafetyState::Stopping | SafetyState::Stopped => Decision::Stop,
            // A category 1 stop (IEC 60204-1 §9.2.2): decelerate at the limits with the
            // drive enabled, and brake once at rest. Braking the winches at speed would
            // leave the plate swinging on its cables.
            SafetyState::EstopLatched if !at_rest => Decision::Stop,
            SafetyState::EstopLatched | SafetyState::Fault | SafetyState::Restarted => Decision::Hold,
        };
        (decision, self.pending.take())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn running() -> Safety {
        let mut s = Safety::new(SafetyConfig::default());
        s.feedback(0);
        s.command(0);
        assert_eq!(s.tick(0, true, 10.0).0, Decision::Follow);
        s
    }

    #[test]
    fn starts_stopped_and_a_command_with_feedback_starts_it() {
        let mut s = Safety::new(SafetyConfig::default());
        s.command(0);
        // No feedback yet: a fault, nothing moves.
        let (d, t) = s.tick(0, true, 10.0);
        assert_eq!(d, Decision::Hold);
        assert_eq!(t.unwrap().reason, SafetyReason::FeedbackLost);
        assert_eq!(running().state(), SafetyState::Ok);
    }

    #[test]
    fn command_watchdog_stops_then_resumes_on_a_fresh_command() {
        let mut s = running();
        for k in 1..=200 {
            s.feedback(k * MS);
            assert_eq!(s.tick(k * MS, false, 10.0).0, Decision::Follow, "tick {k}");
        }
        s.feedback(201 * MS);
        let (d, t) = s.tick(201 * MS, false, 10.0);
        assert_eq!(d, Decision::Stop);
        assert_eq!(
            t,
            Some(Transition {
                from: SafetyState::Ok,
                to: SafetyState::Stopping,
                reason: SafetyReason::CommandTimeout
            })
        );
        s.feedback(202 * MS);
        let (_, t) = s.tick(202 * MS, true, 10.0);
        assert_eq!(t.unwrap().to, SafetyState::Stopped);
        s.command(203 * MS);
        s.feedback(203 * MS);
        assert_eq!(s.tick(203 * MS, true, 10.0).0, Decision::Follow);
    }

    #[test]
    fn estop_latches_until_reset() {
        let mut s = running();
        s.estop();
        // Decelerate while moving (category 1), then hold (brake).
        let (d, t) = s.tick(MS, false, 10.0);
        assert_eq!(d, Decision::Stop);
        assert_eq!(t.unwrap().reason, SafetyReason::Estop);
        assert_eq!(s.tick(MS, true, 10.0).0, Decision::Hold);
        // Commands do not clear it.
        s.command(2 * MS);
        s.feedback(2 * MS);
        assert_eq!(s.tick(2 * MS, true, 10.0).0, Decision::Hold);
        s.reset(3 * MS).unwrap();
        assert_eq!(s.state(), SafetyState::Stopped);
        s.command(4 * MS);
        s.feedback(4 * MS);
        assert_eq!(s.tick(4 * MS, true, 10.0).0, Decision::Follow);
    }

    #[test]
    fn feedback_loss_is_a_fault_needing_feedback_and_reset() {
        let mut s = running();
        let (d, t) = s.tick(51 * MS, false, 10.0);
        assert_eq!(d, Decision::Hold);
        assert_eq!(t.unwrap().reason, SafetyReason::FeedbackLost);
        assert_eq!(s.reset(52 * MS), Err(ResetRefused::FeedbackMissing));
        s.feedback(60 * MS);
        s.command(60 * MS);
        // Feedback is back, but without a reset nothing moves.
        assert_eq!(s.tick(60 * MS, true, 10.0).0, Decision::Hold);
        s.reset(61 * MS).unwrap();
        s.command(61 * MS);
        assert_eq!(s.tick(61 * MS, true, 10.0).0, Decision::Follow);
    }

    #[test]
    fn low_tension_margin_or_nan_stops() {
        let mut s = running();
        s.command(MS);
        s.feedback(MS);
        let (d, t) = s.tick(MS, false, 0.1);
        assert_eq!(d, Decision::Stop);
        assert_eq!(t.unwrap().reason, SafetyReason::TensionBound);
        let mut s = running();
        assert_eq!(s.tick(0, false, f64::NAN).0, Decision::Stop);
    }

    #[test]
    fn a_restart_latches_until_reset_and_commands_do_not_clear_it() {
        let mut s = Safety::new(SafetyConfig::default());
        s.feedback(0);
        s.restarted();
        let (d, t) = s.tick(0, true, 10.0);
        assert_eq!(d, Decision::Hold);
        assert_eq!(t.unwrap().to, SafetyState::Restarted);
        s.command(MS);
        s.feedback(MS);
        assert_eq!(s.tick(MS, true, 10.0).0, Decision::Hold);
        s.reset(2 * MS).unwrap();
        assert_eq!(s.state(), SafetyState::Stopped);
        s.command(3 * MS);
        s.feedback(3 * MS);
        assert_eq!(s.tick(3 * MS, true, 10.0).0, Decision::Follow);
        // An e-stop is never downgraded to a restart.
        s.estop();
        s.restarted();
        assert_eq!(s.state(), SafetyState::EstopLatched);
    }

    #[test]
    fn hold_is_a_requested_stop() {
        let mut s = running();
        s.hold(MS);
        s.feedback(MS);
        let (d, t) = s.tick(MS, false, 10.0);
        assert_eq!(d, Decision::Stop);
        assert_eq!(t.unwrap().reason, SafetyReason::Requested);
    }
}
