//! Filling the telemetry sample at the end of a tick (split from `tick.rs` for size).

use super::*;

impl CoreTick {
    pub(super) fn fill_telemetry(&mut self, now_ns: u64, out: &mut TickOutputs) {
        let c = &self.control;
        let t = &mut out.telemetry;
        t.timestamp_ns = now_ns;
        t.sequence = self.telemetry_seq;
        self.telemetry_seq = self.telemetry_seq.wrapping_add(1);
        t.mode = self.active.mode().code();
        t.safety_state = state_code(self.safety.state()).code();
        t.reason = if self.feedback_fault != 0 && self.safety.state() != ModelState::EstopLatched {
            // The drive reports a fault: its feedback is not used.
            Reason::DriveFault.code()
        } else if self.feedback.is_none() && self.safety.state() == ModelState::Stopped {
            // Waiting for the drive's first feedback.
            Reason::FeedbackLost.code()
        } else if (self.clamped || self.braking) && self.safety.state() == ModelState::Ok {
            Reason::WorkspaceClamp.code()
        } else {
            reason_code(self.safety.reason()).code()
        };
        t.flags = 0;
        t.command_sequence = self.last_sequence.unwrap_or(0);
        t.feedback_sequence = self.feedback.map_or(0, |f| f.sequence);
        t.overruns = self.overruns;
        t.source_id = self.control_source;
        t.commanded_position = arr3(&c.pose.p);
        t.commanded_orientation = quaternion_of(&c.pose.r);
        t.tilt_predicted = theta_e(&c.pose.r);

        // Tensions of the commanded pose: the inverse solution's (full mode) when the
        // kinetostatic law commands it, else the plate-mode minimum-norm distribution.
        let from_inverse = match &self.controller {
            AnyController::Kinetostatic(k) if c.status == CommandStatus::Ok => {
                k.last_feasible().map(|s| s.tensions)
            }
            _ => None,
        };
        let (tensions, feasible) = match from_inverse {
            Some(ts) => (ts, true),
            None => match self.robot.eval(&c.pose, &Vector3::zeros()) {
                Ok(ev) => {
                    let r = self.tension.solve(&self.robot, &ev, Mode::Plate, Method::MinNorm);
                    (r.tensions, r.feasible)
                }
                Err(_) => (Vector8::zeros(), false),
            },
        };
        t.tensions = arr8(&tensions);
        t.tension_margin = self.robot.tension_margin(&tensions);
        t.set(Telemetry::FEASIBLE, feasible);
        t.set(
            Telemetry::COMPENSATION_ACTIVE,
            matches!(
                self.controller,
                AnyController::Kinetostatic(_) | AnyController::Task(_)
            ),
        );
        t.set(
            Telemetry::TASK_CONTROL,
            matches!(self.controller, AnyController::Task(_)),
        );
        t.set(Telemetry::MARGIN_RELAXED, c.margin_relaxed);
        t.set(Telemetry::ON_SUPPORT, c.status == CommandStatus::OnSupport);

        t.sphere_rate_desired = arr3(&self.shaper.sphere_rate);
        t.wheel_rates = arr3(&c.phi_dot);
        t.motor_positions_commanded = out.setpoint.motor_positions;
        t.motor_rates_commanded = out.setpoint.motor_rates;

        match &self.estimate {
            Some(e) if e.converged => {
                t.estimated_position = arr3(&e.pose.p);
                t.estimated_orientation = quaternion_of(&e.pose.r);
                t.theta_e = theta_e(&e.pose.r);
                t.set(Telemetry::ESTIMATE_VALID, true);
            }
            _ => {}
        }
        if let Some(fb) = &self.feedback {
            t.motor_positions_measured = fb.motor_positions;
            if let Some(ts) = fb.tensions() {
                t.tensions_measured = *ts;
                t.set(Telemetry::TENSIONS_MEASURED_VALID, true);
            }
        }
        if let Some(w) = &self.sphere_rate {
            t.sphere_rate_measured = arr3(w);
            t.set(Telemetry::SPHERE_RATE_MEASURED_VALID, true);
        }
        if let Some(tilt) = self.tilt_measured {
            t.tilt_measured = tilt;
            t.set(Telemetry::TILT_MEASURED_VALID, true);
        }
        let w = self.stats.window(self.cfg.period_ns);
        t.period_ns = w.mean_period_ns;
        t.jitter_ns = w.max_jitter_ns;
        t.compute_ns = w.max_compute_ns;
    }
}
