//! Starting against a running drive, split from `tick.rs` for size.
//!
//! A core that is killed and restarted while the drive keeps running must not command the
//! robot back to its home: the plate may be a metre away, and the first setpoint would
//! yank it there (0.46 m of cable measured on the old code). So, on the first valid
//! feedback:
//!
//! - if the drive is **not at rest where this core's home is** (any motor farther than
//!   [`RESTART_POSITION_TOLERANCE_M`] from the home command, or moving faster than
//!   [`RESTART_RATE_TOLERANCE_M_S`]), the core latches `Restarted` and holds the drive at
//!   its *measured* positions (the setpoint is the feedback, `ENABLE` clear) until an
//!   explicit reset. A drive at rest at home is indistinguishable from a fresh start and
//!   starts `Stopped`, as always (a fresh command is still needed to move);
//! - the reset re-syncs the setpoint to where the plate *is* (forward kinetostatics of the
//!   measured `q`, as after a fault) and starts a **bumpless transfer**: the difference
//!   between the measured motor positions and what the controller commands there (the
//!   plate may sit at another equilibrium than the least-tilt one the law tracks) becomes
//!   an offset that decays at [`BUMPLESS_RATE_M_S`] per motor, so the first enabled
//!   setpoint equals the measured state and later ones move from it no faster than that.

use super::*;

/// A motor this far (m) from the home command at the first feedback means the drive was
/// already somewhere else: a restart. ASSUMPTION: far above the encoders' quantisation
/// (~0.1 mm on the default robot) and below any deliberate motion.
pub const RESTART_POSITION_TOLERANCE_M: f64 = 1e-3;

/// A motor moving faster than this (m/s) at the first feedback means a restart.
/// ASSUMPTION: above the simulated drive's rate noise at rest.
pub const RESTART_RATE_TOLERANCE_M_S: f64 = 1e-3;

/// Rate (m/s per motor) at which the bumpless-transfer offset decays to zero after the
/// reset of a restart. ASSUMPTION: a tenth of the default plate speed limit; slow enough
/// that the plate, moved from the equilibrium it sat at to the one the law tracks, swings
/// no more than under ordinary teleoperation.
pub const BUMPLESS_RATE_M_S: f64 = 0.02;

impl CoreTick {
    /// Called with the first valid feedback this core ever received (after the estimate
    /// ran): latches `Restarted` if the drive was running elsewhere.
    pub(super) fn first_feedback(&mut self, fb: &DriveFeedback) {
        let home = self.control.q_cmd + self.q_offset;
        let away =
            (0..N_CABLES).any(|i| (fb.motor_positions[i] - home[i]).abs() > RESTART_POSITION_TOLERANCE_M);
        let moving = fb
            .motor_rates
            .iter()
            .any(|r| r.abs() > RESTART_RATE_TOLERANCE_M_S);
        if away || moving {
            self.safety.restarted();
            // Command (and report) where the plate is, not home, while the latch holds.
            self.command_at_estimate(fb);
        }
    }

    /// The reset of a `Restarted` latch: re-sync to the estimate and start the bumpless
    /// transfer. `false` (nothing changed) when there is no usable estimate.
    pub(super) fn reset_restart(&mut self) -> bool {
        let Some(fb) = self.feedback else { return false };
        if !self.command_at_estimate(&fb) {
            return false;
        }
        self.bumpless = Vector8::from_column_slice(&fb.motor_positions) - self.control.q_cmd - self.q_offset;
        true
    }

    /// Re-syncs the setpoint to the estimate and steps the law there once, at rest.
    fn command_at_estimate(&mut self, fb: &DriveFeedback) -> bool {
        if !self.resync_to_estimate() {
            return false;
        }
        let input = ControlInput {
            dt: self.cfg.period_ns as f64 * 1e-9,
            setpoint: self.setpoint(0.0),
            q_measured: Vector8::from_column_slice(&fb.motor_positions) - self.q_offset,
            sphere_orientation: None,
            sphere_gyro: None,
            plate_measured: self.estimate.filter(|e| e.converged).map(|e| e.pose),
        };
        self.controller.step(&input, &mut self.control);
        true
    }

    /// Decays the bumpless-transfer offset by one tick of [`BUMPLESS_RATE_M_S`].
    pub(super) fn decay_bumpless(&mut self, dt: f64) {
        let step = BUMPLESS_RATE_M_S * dt;
        self.bumpless = self.bumpless.map(|x| x - x.clamp(-step, step));
    }

    /// The motor positions to send: the measured ones while `Restarted` (hold where the
    /// winches are), else the command plus the offsets.
    pub(super) fn motor_setpoint(&self) -> Vector8 {
        match (self.safety.state(), &self.feedback) {
            (ModelState::Restarted, Some(fb)) => Vector8::from_column_slice(&fb.motor_positions),
            _ => self.control.q_cmd + self.q_offset + self.bumpless,
        }
    }
}

/// Longest controlled stop (s) on shutdown before the brake is applied anyway. The stop
/// from full speed takes `v_max / a_max` (0.25 s with the default limits).
pub const SHUTDOWN_STOP_MAX_S: f64 = 2.0;

impl CoreTick {
    /// The process was asked to stop (SIGINT, SIGTERM, its parent died): from the next
    /// [`CoreTick::step`] on only an e-stop is taken, and the setpoint comes to a controlled
    /// stop at the limits (a category 1 stop: decelerate, then [`Self::brake`]). That step
    /// reports a `safety_changed` event with reason `shutdown`, so a replay of the recording
    /// knows where to call this too.
    pub fn begin_shutdown(&mut self) {
        self.shutdown_requested = true;
    }

    /// Step 0 of a tick: a requested shutdown starts at this tick's clock.
    pub(super) fn start_shutdown(&mut self, now_ns: u64, out: &mut TickOutputs) {
        if self.shutdown_requested && !self.shutting_down {
            self.shutting_down = true;
            self.safety.hold(now_ns);
            self.active = Active::Hold;
            let e = Event::new(EventKind::SafetyChanged, Reason::Shutdown, 0, now_ns);
            self.push_event(out, e);
        }
    }

    /// Whether the shaped setpoint is at rest (a shutdown may brake now).
    pub fn at_rest(&self) -> bool {
        self.shaper.at_rest()
    }

    /// The last output of a core that stops: a setpoint with `ENABLE` clear (the drive
    /// brakes where the winches are) and a `safety_changed` event with reason `shutdown`.
    pub fn brake(&mut self, now_ns: u64, out: &mut TickOutputs) {
        out.n_events = 0;
        out.events_dropped = 0;
        let sp = &mut out.setpoint;
        sp.timestamp_ns = now_ns;
        sp.sequence = self.setpoint_seq;
        sp.flags = 0;
        sp.motor_rates = [0.0; N_CABLES];
        if let Some(fb) = &self.feedback {
            sp.motor_positions = fb.motor_positions;
        }
        self.setpoint_seq = self.setpoint_seq.wrapping_add(1);
        out.publish_setpoint = true;
        let e = Event::new(EventKind::SafetyChanged, Reason::Shutdown, 0, now_ns);
        self.push_event(out, e);
        self.fill_telemetry(now_ns, out);
        out.telemetry.reason = Reason::Shutdown.code();
    }
}
