//! Step 5 of a tick (split from `tick.rs` for size): the shaped setpoint stays in the static
//! workspace with the safety margin, and reaches its boundary within the acceleration limit.
//!
//! Why a look-ahead: checking only the shaped position finds the boundary when the
//! setpoint is already on it, and the only thing left to do then is to stop dead (a
//! velocity step of up to `v_max` in one tick: 11–45 m/s² measured against `a_max` = 1).
//! Checking the point where a stop at `a_max` would end instead finds it one braking
//! distance early, while braking within the limit still stops inside.

use super::*;

impl CoreTick {
    /// Where a stop at `a_max` from the shaped state would end: the braking distance of the
    /// discrete stop (`|v|²/(2a)`, plus one tick of travel for the discretisation) along
    /// the velocity.
    fn stopping_point(&self, dt: f64) -> Vector3 {
        let v = self.shaper.velocity;
        let speed = v.norm();
        if speed == 0.0 {
            return self.shaper.position;
        }
        let d = speed * speed / (2.0 * self.cfg.shape.a_max) + speed * dt;
        self.shaper.position + v * (d / speed)
    }

    /// After shaping velocity or pose-target motion from `before`: if the stop from the new
    /// state would end outside the workspace (or within the margin), brake from `before`
    /// instead (reason `workspace_clamp`, one event per episode).
    ///
    /// The episode ends (see [`Self::keep_in_workspace`]) only once the stop from a moving
    /// setpoint would end [`CLAMP_HYSTERESIS_M`] farther on with the margin's hysteresis to
    /// spare: a setpoint creeping at the boundary (accelerate a tick, brake a tick) is one
    /// episode, whether the boundary is the tension margin or the box.
    pub(super) fn brake_before_boundary(
        &mut self,
        now_ns: u64,
        before: &Shaper,
        dt: f64,
        out: &mut TickOutputs,
    ) {
        let v = self.shaper.velocity;
        let speed = v.norm();
        if speed == 0.0 {
            self.lookahead_release = false;
            return;
        }
        let min = self.cfg.safety.min_margin;
        let end = self.stopping_point(dt);
        let margin = self.margin_at(&end).unwrap_or(f64::NEG_INFINITY);
        if margin >= min + CLAMP_HYSTERESIS_N {
            let beyond = end + v * (CLAMP_HYSTERESIS_M / speed);
            self.lookahead_release = self
                .margin_at(&beyond)
                .is_some_and(|m| m >= min + CLAMP_HYSTERESIS_N);
        } else {
            self.lookahead_release = false;
        }
        if margin >= min {
            return;
        }
        self.shaper = *before;
        self.shaper.stop(dt, &self.cfg.shape);
        self.clamp_event(now_ns, out);
    }

    fn clamp_event(&mut self, now_ns: u64, out: &mut TickOutputs) {
        if !self.clamped {
            self.clamped = true;
            let e = Event::new(EventKind::SafetyChanged, Reason::WorkspaceClamp, 0, now_ns);
            self.push_event(out, e);
        }
    }

    /// The shaped position stays in the static workspace with the margin (the look-ahead
    /// makes this the rare case: a boundary that curves in across the braking path).
    pub(super) fn keep_in_workspace(&mut self, now_ns: u64, out: &mut TickOutputs) {
        let p = self.shaper.position;
        if p == self.last_good {
            return;
        }
        let min = self.cfg.safety.min_margin;
        match self.margin_at(&p) {
            Some(m) if m >= min => {
                self.last_good = p;
                self.last_margin = m;
                // Hysteresis: a setpoint creeping along the boundary stays "clamped" (one
                // event per episode, not one per tick); so does one braking towards it.
                if m >= min + CLAMP_HYSTERESIS_N && self.lookahead_release {
                    self.clamped = false;
                }
            }
            _ => {
                self.shaper.position = self.last_good;
                self.shaper.velocity = Vector3::zeros();
                self.clamp_event(now_ns, out);
            }
        }
    }
}
