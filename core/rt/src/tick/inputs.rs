//! The input half of a tick (split from `tick.rs` for size): taking feedback and commands,
//! trajectory playback, re-sync after a restart, and the workspace clamp.

use super::*;

impl CoreTick {
    pub(super) fn take_feedback(&mut self, now_ns: u64, fb: Option<&DriveFeedback>, out: &mut TickOutputs) {
        let Some(fb) = fb else { return };
        if self
            .feedback
            .is_some_and(|f| f.sequence == fb.sequence && f.timestamp_ns == fb.timestamp_ns)
        {
            return;
        }
        match fb.validate(&self.cfg.drive_limits) {
            Err(r) => {
                if self.feedback_rejection != Some(r) {
                    self.feedback_rejection = Some(r);
                    let e = Event::rejected(&r, 0, 0, now_ns);
                    self.push_event(out, e);
                }
                return;
            }
            Ok(()) => self.feedback_rejection = None,
        }
        if fb.fault != 0 {
            // A faulted drive is treated as lost: no fresh feedback for the watchdog.
            if self.feedback_fault != fb.fault {
                self.feedback_fault = fb.fault;
                self.push_event(
                    out,
                    Event::new(EventKind::SafetyChanged, Reason::DriveFault, 0, now_ns),
                );
            }
            return;
        }
        self.feedback_fault = 0;
        self.safety.feedback(now_ns);
        let first = self.feedback.is_none();
        self.feedback = Some(*fb);

        let q = Vector8::from_column_slice(&fb.motor_positions);
        let zero = Vector3::zeros();
        // The seed, when the estimator has no converged estimate to start from.
        let phi = self.control.phi + self.phi_offset;
        let seed = Guess::from_pose(&self.robot, &self.control.pose, &phi, &zero);
        self.estimate = match &self.bench {
            // Clamped: the pose is the support's, the loops only turn the wheels.
            Some((pose, lengths)) => Some(ForwardSolution::held(
                *pose,
                wheel_angles_from_loops(&self.robot, &q, lengths),
            )),
            None => Some(*self.estimator.update(&self.robot, &q, &seed)),
        };

        self.sphere_rate = match (fb.imu_gyro(), fb.imu_orientation()) {
            (Some(g), Some(qs)) => Some(matrix_of(qs) * Vector3::new(g[0], g[1], g[2])),
            _ => None,
        };
        // See the module docs: the plate's tilt from the measured `q` (forward
        // kinetostatics), not from the sphere's IMU.
        self.tilt_measured = match &self.estimate {
            Some(e) if e.converged => Some(theta_e(&e.pose.r)),
            _ => None,
        };
        if first {
            self.first_feedback(fb);
        }
    }

    pub(super) fn take_command(&mut self, now_ns: u64, cmd: &OperatorCommand, out: &mut TickOutputs) {
        let reject = |tick: &mut Self, out: &mut TickOutputs, r: &Rejection| {
            let mut e = Event::rejected(r, cmd.sequence, 0, now_ns);
            e.source_id = cmd.source_id;
            tick.push_event(out, e);
        };
        if let Err(r) = cmd.validate(&self.cfg.command_limits) {
            reject(self, out, &r);
            return;
        }
        let Ok(mode) = cmd.mode() else { return };
        if mode != CommandMode::Estop
            && cmd.source_id == self.last_source
            && self.last_sequence.is_some_and(|s| !newer(cmd.sequence, s))
        {
            reject(self, out, &Rejection::new("sequence", Reason::StaleCommand));
            return;
        }
        self.last_source = cmd.source_id;
        self.last_sequence = Some(cmd.sequence);
        let previous = self.active.mode();
        let motion = matches!(
            mode,
            CommandMode::Velocity | CommandMode::PoseTarget | CommandMode::Trajectory
        );
        if self.shutting_down && mode != CommandMode::Estop {
            reject(self, out, &Rejection::new("mode", Reason::Shutdown));
            return;
        }
        if motion && self.safety.state() == ModelState::Restarted {
            // Nothing moves after a restart until the holder resets (lifecycle.rs).
            reject(self, out, &Rejection::new("mode", Reason::CoreRestarted));
            return;
        }
        if let Some(field) = self.moves_clamped_plate(mode, cmd) {
            reject(self, out, &Rejection::new(field, Reason::PlateOnSupport));
            return;
        }
        match mode {
            CommandMode::Estop => {
                self.safety.estop();
                self.active = Active::Hold;
            }
            CommandMode::Reset => {
                let before = self.safety.state();
                if self.safety.reset(now_ns).is_err() {
                    reject(self, out, &Rejection::new("mode", Reason::FeedbackLost));
                    return;
                }
                match before {
                    ModelState::Fault => {
                        self.resync_to_estimate();
                    }
                    ModelState::Restarted if !self.reset_restart() => {
                        // No estimate of where the plate is: it stays latched.
                        self.safety.restarted();
                        reject(self, out, &Rejection::new("mode", Reason::InfeasiblePose));
                        return;
                    }
                    _ => {}
                }
                self.active = Active::Hold;
            }
            CommandMode::Hold => {
                self.safety.hold(now_ns);
                self.active = Active::Hold;
            }
            CommandMode::Velocity => {
                let v = Vector3::from(cmd.plate_linear_velocity);
                let w = Vector3::from(cmd.sphere_angular_velocity);
                self.safety.command(now_ns);
                self.active = Active::Velocity { v, w };
            }
            CommandMode::PoseTarget => {
                self.safety.command(now_ns);
                self.active = Active::Target {
                    p: Vector3::from(cmd.plate_position),
                };
            }
            CommandMode::Trajectory => {
                let name = cmd.trajectory_name().unwrap_or("");
                let Some(index) = self.trajectories.iter().position(|(n, _)| n == name) else {
                    reject(
                        self,
                        out,
                        &Rejection::new("trajectory", Reason::UnknownTrajectory),
                    );
                    return;
                };
                self.safety.command(now_ns);
                // The same trajectory again (the operator's heartbeat) keeps playing.
                if !matches!(self.active, Active::Trajectory { index: i, .. } if i == index) {
                    self.active = Active::Trajectory {
                        index,
                        start_ns: None,
                        finished: false,
                    };
                }
            }
        }
        if self.control_source != cmd.source_id {
            self.control_source = cmd.source_id;
            let mut e = Event::new(EventKind::ControlChanged, Reason::None, 0, now_ns);
            e.source_id = cmd.source_id;
            e.command_sequence = cmd.sequence;
            self.push_event(out, e);
        }
        if self.active.mode() != previous {
            let mut e = Event::new(EventKind::ModeChanged, Reason::OperatorRequest, 0, now_ns);
            e.source_id = cmd.source_id;
            e.command_sequence = cmd.sequence;
            e.previous_mode = previous.code();
            self.push_event(out, e);
        }
    }

    /// In bench mode (`TickConfig::support`), the field of a command that would move the
    /// clamped plate: a plate velocity, a target away from the support, or a trajectory
    /// that is not on the support throughout. `None` when the command only turns the
    /// sphere, or without a support. An unknown trajectory is left to the caller.
    fn moves_clamped_plate(&self, mode: CommandMode, cmd: &OperatorCommand) -> Option<&'static str> {
        let s = self.cfg.support?;
        let off = |p: &Vector3| (p - s).norm() > SUPPORT_TOLERANCE_M;
        match mode {
            CommandMode::Velocity => cmd
                .plate_linear_velocity
                .iter()
                .any(|v| *v != 0.0)
                .then_some("plate_linear_velocity"),
            CommandMode::PoseTarget => off(&Vector3::from(cmd.plate_position)).then_some("plate_position"),
            CommandMode::Trajectory => {
                let name = cmd.trajectory_name().unwrap_or("");
                let (_, t) = self.trajectories.iter().find(|(n, _)| n == name)?;
                let level = (t.plate_orientation() - Matrix3::identity()).norm() <= SUPPORT_TOLERANCE_RAD;
                let fits = level
                    && t.segments()
                        .iter()
                        .all(|g| g.on_support && !off(&g.p0) && !off(&g.p1));
                (!fits).then_some("trajectory")
            }
            _ => None,
        }
    }

    /// Follow trajectory `index`: go to its start, then sample it from `start_ns`.
    pub(super) fn play(
        &mut self,
        now_ns: u64,
        index: usize,
        start_ns: Option<u64>,
        dt: f64,
        out: &mut TickOutputs,
    ) {
        let traj = &self.trajectories[index].1;
        let Some(t0) = start_ns else {
            let p0 = traj.sample(0.0).plate_position;
            self.shaper.target(&p0, dt, &self.cfg.shape);
            if self.shaper.position == p0 && self.shaper.at_rest() {
                self.active = Active::Trajectory {
                    index,
                    start_ns: Some(now_ns),
                    finished: false,
                };
                self.trajectory_sp = Some(traj.sample(0.0));
                let e = Event::new(EventKind::TrajectoryStarted, Reason::None, 0, now_ns);
                self.push_event(out, e);
            }
            return;
        };
        let t = now_ns.saturating_sub(t0) as f64 * 1e-9;
        let sp = traj.sample(t);
        let done = t >= traj.duration();
        self.shaper.position = sp.plate_position;
        self.shaper.velocity = sp.plate_velocity;
        self.shaper.sphere_rate = sp.sphere_omega;
        self.trajectory_sp = Some(sp);
        if done && !matches!(self.active, Active::Trajectory { finished: true, .. }) {
            self.active = Active::Trajectory {
                index,
                start_ns,
                finished: true,
            };
            let e = Event::new(EventKind::TrajectoryFinished, Reason::None, 0, now_ns);
            self.push_event(out, e);
        }
    }

    /// A safety stop or hold ends trajectory mode (resuming would jump); an unfinished
    /// playback reports `trajectory_finished` with the safety reason.
    pub(super) fn abort_trajectory(&mut self, now_ns: u64, out: &mut TickOutputs) {
        if let Active::Trajectory { finished, .. } = self.active {
            let previous = self.active.mode().code();
            self.active = Active::Hold;
            if !finished {
                let reason = reason_code(self.safety.reason());
                let mut e = Event::new(EventKind::TrajectoryFinished, reason, 0, now_ns);
                e.previous_mode = previous;
                self.push_event(out, e);
            }
        }
    }

    /// After a fault is reset: the setpoint restarts, at rest, at the pose estimated from
    /// the fresh feedback (if it converged and is inside the workspace with the margin), so
    /// a restarted drive does not see a jump.
    /// The wheel angles too: a restarted simulator starts them at zero, so the loops'
    /// differential motor coordinates are offset by what the controller had integrated.
    /// `false` (nothing changed) without a usable estimate.
    pub(super) fn resync_to_estimate(&mut self) -> bool {
        let Some((p, phi)) = self
            .estimate
            .as_ref()
            .filter(|e| e.converged)
            .map(|e| (e.pose.p, e.phi))
        else {
            return false;
        };
        let Some(m) = self.margin_at(&p).filter(|m| *m >= self.cfg.safety.min_margin) else {
            return false;
        };
        self.shaper.position = p;
        self.shaper.velocity = Vector3::zeros();
        self.shaper.sphere_rate = Vector3::zeros();
        self.last_good = p;
        self.last_margin = m;
        self.clamped = false;
        self.braking = false;
        self.phi_offset = phi - self.control.phi;
        let zero = Vector8::zeros();
        self.q_offset = self.robot.motor_coordinates_from_lengths(&zero, &self.phi_offset);
        true
    }

    /// Step 4½: look ahead by the braking distance. If the plate could
    /// not stop inside the workspace (with the margin) from this tick's shaped state, the
    /// tick is shaped again from `before` as a controlled stop, so the setpoint decelerates
    /// into the boundary within `a_max` instead of stopping dead at it (11–45 m/s² measured
    /// on the old code). The stop point of braking at `a` every tick from speed `v` is
    /// `v²/2a + v·dt` ahead (trapezoidal integration, one tick of slack). The hard clamp of
    /// [`Self::keep_in_workspace`] stays as the net for a non-convex boundary.
    pub(super) fn brake_before_boundary(
        &mut self,
        before: &Shaper,
        now_ns: u64,
        dt: f64,
        out: &mut TickOutputs,
    ) {
        let v = self.shaper.velocity;
        let speed = v.norm();
        if speed == 0.0 {
            return;
        }
        let ahead = speed / (2.0 * self.cfg.shape.a_max) + dt;
        let stop_at = self.shaper.position + v * ahead;
        let min = self.cfg.safety.min_margin;
        match self.margin_at(&stop_at) {
            // Hysteresis, as for the clamp: one event per approach, not one per tick.
            Some(m) if m >= min + CLAMP_HYSTERESIS_N => {
                self.braking = false;
                return;
            }
            Some(m) if m >= min => return,
            _ => {}
        }
        self.shaper = *before;
        self.shaper.stop(dt, &self.cfg.shape);
        if !self.braking && !self.clamped {
            let e = Event::new(EventKind::SafetyChanged, Reason::WorkspaceClamp, 0, now_ns);
            self.push_event(out, e);
        }
        self.braking = true;
    }

    /// Step 5: the shaped position stays in the static workspace with the margin.
    pub(super) fn keep_in_workspace(&mut self, now_ns: u64, out: &mut TickOutputs) {
        let p = self.shaper.position;
        if p == self.last_good {
            return;
        }
        match self.margin_at(&p) {
            Some(m) if m >= self.cfg.safety.min_margin => {
                self.last_good = p;
                self.last_margin = m;
                // Hysteresis: a setpoint creeping along the boundary stays "clamped" (one
                // event per episode, not one per tick).
                if m >= self.cfg.safety.min_margin + CLAMP_HYSTERESIS_N {
                    self.clamped = false;
                }
            }
            _ => {
                self.shaper.position = self.last_good;
                self.shaper.velocity = Vector3::zeros();
                if !self.clamped {
                    self.clamped = true;
                    if self.braking {
                        // Announced when the braking began.
                        return;
                    }
                    let e = Event::new(EventKind::SafetyChanged, Reason::WorkspaceClamp, 0, now_ns);
                    self.push_event(out, e);
                }
            }
        }
    }
}
