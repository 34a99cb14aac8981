//! The core's own lifecycle (split from `tick.rs` for size): starting beside a drive that is
//! already running (a restarted core), and shutting down.
//!
//! Why: a core killed and restarted used to start from its configured home, so its first
//! enabled setpoint commanded the winches to home wherever the plate was (0.46 m of cable,
//! an estimated 0.50 m plate jump), and an operator still streaming velocity to the dead
//! core's services was obeyed at once. A core must instead start from where the winches
//! *are*, hold there, and wait for an explicit reset (see the module docs of `tick`).

use super::*;

/// Motor rate (m/s) above which the drive counts as moving at the core's first feedback.
pub const RESTART_RATE_TOLERANCE: f64 = 1e-3;

impl CoreTick {
    /// At the first valid feedback: is the drive already running, i.e. away from the
    /// core's home command, moving, or acknowledging a setpoint this core never published?
    pub(super) fn drive_was_running(&self, fb: &DriveFeedback) -> bool {
        let home = self.control.q_cmd + self.q_shift();
        let away =
            (0..N_CABLES).any(|i| (fb.motor_positions[i] - home[i]).abs() > self.cfg.restart_tolerance);
        let moving = fb.motor_rates.iter().any(|r| r.abs() > RESTART_RATE_TOLERANCE);
        // This core has published sequences 0..setpoint_seq; 0 is also "none yet".
        let foreign = fb.setpoint_sequence != 0 && fb.setpoint_sequence >= self.setpoint_seq;
        away || moving || foreign
    }

    /// Restarted: move the setpoint to the pose estimated from `fb`, at rest, so that the
    /// drive is commanded exactly where its motors are. Needs a converged estimate inside
    /// the workspace box; until then `sync_pending` stays set (setpoints disabled).
    pub(super) fn sync_to_measured(&mut self, fb: &DriveFeedback) {
        let Some((p, phi)) = self
            .estimate
            .as_ref()
            .filter(|e| e.converged)
            .map(|e| (e.pose.p, e.phi))
        else {
            return;
        };
        let (lo, hi) = (&self.robot.workspace_min, &self.robot.workspace_max);
        if (0..3).any(|i| !(lo[i] <= p[i] && p[i] <= hi[i])) {
            return;
        }
        self.shaper = Shaper::at(p);
        self.last_good = p;
        self.last_margin = self.margin_at(&p).unwrap_or(f64::NAN);
        self.clamped = false;
        self.active = Active::Hold;
        // The wheel angles are wherever the previous core left them: a permanent offset
        // of the loops' differential coordinates (as after a drive restart).
        self.phi_offset = phi - self.control.phi;
        let zero = Vector8::zeros();
        self.q_offset = self.robot.motor_coordinates_from_lengths(&zero, &self.phi_offset);
        self.q_residual = Vector8::zeros();
        // The task law aims the sphere at this target: start it where the sphere is.
        self.sphere_target = fb
            .imu_orientation()
            .map(crate::convert::matrix_of)
            .unwrap_or_else(Matrix3::identity);
        self.sync_pending = false;
        self.residual_pending = true;
    }

    /// After the control step: right after a sync, the residual makes the drive's command
    /// equal the measured motors; once the restart is reset it is taken out at
    /// `restart_residual_rate`, each motor within its step.
    pub(super) fn settle_residual(&mut self, dt: f64) {
        if self.residual_pending {
            self.residual_pending = false;
            if let Some(fb) = &self.feedback {
                let q = Vector8::from_column_slice(&fb.motor_positions);
                self.q_residual = q - self.control.q_cmd - self.q_offset;
            }
            return;
        }
        if matches!(
            self.safety.state(),
            ModelState::Restarted | ModelState::EstopLatched | ModelState::Fault
        ) {
            return;
        }
        let step = self.cfg.restart_residual_rate * dt;
        for r in self.q_residual.iter_mut() {
            *r -= r.clamp(-step, step);
        }
    }

    /// The process must stop: a controlled stop at the deceleration limit that no command
    /// cancels; at rest the setpoint is disabled (the drive brakes). See [`Self::braked`].
    pub fn shutdown(&mut self) {
        self.safety.shutdown();
    }

    /// Shutting down and no longer moving: the last setpoint published was disabled (or
    /// none is published: a feedback fault), so the process may exit.
    pub fn braked(&self) -> bool {
        self.safety.shutting_down() && self.safety.state() != ModelState::Stopping && self.started
    }

    /// Whether the core latched `restarted` (until a reset).
    pub fn restarted(&self) -> bool {
        self.safety.state() == ModelState::Restarted
    }
}
