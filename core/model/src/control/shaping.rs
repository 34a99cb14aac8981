//! Command shaping: turns what an operator asks (a plate velocity, a target position, a
//! stop) into a setpoint that never exceeds the velocity and acceleration limits, one tick
//! at a time, with the clock injected as `dt`.
//!
//! The plate position is shaped as a 3-vector with limits on the norms of velocity and
//! acceleration (so diagonal motion is no faster than axial motion); the sphere rate the
//! same way with its own limits.

use crate::Vector3;

/// Shaping limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeLimits {
    /// Plate speed (m/s) and acceleration (m/s²).
    pub v_max: f64,
    pub a_max: f64,
    /// Sphere angular rate (rad/s) and angular acceleration (rad/s²).
    pub w_max: f64,
    pub alpha_max: f64,
}

impl Default for ShapeLimits {
    fn default() -> Self {
        // Gentle defaults for a room-sized robot carrying a 2 kg wrist.
        Self {
            v_max: 0.5,
            a_max: 1.0,
            w_max: 3.0,
            alpha_max: 10.0,
        }
    }
}

/// The shaped setpoint: plate position and velocity, sphere rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shaper {
    pub position: Vector3,
    pub velocity: Vector3,
    pub sphere_rate: Vector3,
}

/// Moves `current` toward `wanted` by at most `max_step` (vector norm).
fn approach(current: &Vector3, wanted: &Vector3, max_step: f64) -> Vector3 {
    let d = wanted - current;
    let n = d.norm();
    if n <= max_step {
        *wanted
    } else {
        current + d * (max_step / n)
    }
}

/// Clamps a vector's norm.
fn clamp_norm(v: &Vector3, max: f64) -> Vector3 {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        *v
    }
}

impl Shaper {
    /// At rest at `position`.
    pub fn at(position: Vector3) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            sphere_rate: Vector3::zeros(),
        }
    }

    /// Whether plate and sphere are at rest.
    pub fn at_rest(&self) -> bool {
        self.velocity.norm() < 1e-12 && self.sphere_rate.norm() < 1e-12
    }

    /// Moves over one tick whose velocity ramps at `a` from the current value to `v_new`
    /// and then holds it. When the ramp ends inside the tick (a stop, or reaching the
    /// commanded speed), the position follows the ramp for its duration only: exact for
    /// constant acceleration. A trapezoid over the whole tick would carry a stopping plate
    /// up to `v·dt/2` past the point where it stops, instead of `v²/2a`; on a late tick that
    /// overshot the braking distance the workspace brake had left, into the hard clamp.
    fn integrate(&mut self, v_new: Vector3, dt: f64, a: f64) {
        let ramp = if a > 0.0 {
            ((v_new - self.velocity).norm() / a).min(dt)
        } else {
            dt
        };
        self.position += (self.velocity + v_new) * (0.5 * ramp) + v_new * (dt - ramp);
        self.velocity = v_new;
    }

    /// Velocity teleoperation: plate velocity `v` (m/s) and sphere rate `w` (rad/s), both F0.
    pub fn velocity(&mut self, v: &Vector3, w: &Vector3, dt: f64, lim: &ShapeLimits) {
        let v_new = approach(&self.velocity, &clamp_norm(v, lim.v_max), lim.a_max * dt);
        self.integrate(v_new, dt, lim.a_max);
        self.sphere_rate = approach(&self.sphere_rate, &clamp_norm(w, lim.w_max), lim.alpha_max * dt);
    }

    /// Go to `target` and stop there: the fastest approach that can still brake in time
    /// within the limits. The speed toward the target is the discrete-time braking speed
    /// `v = a (sqrt(dt²/4 + 2d/a) - dt/2)` — from it, braking at `a` every tick covers exactly
    /// the distance `d` left — so the setpoint never overshoots. The sphere rate decays.
    pub fn target(&mut self, target: &Vector3, dt: f64, lim: &ShapeLimits) {
        self.sphere_rate = approach(&self.sphere_rate, &Vector3::zeros(), lim.alpha_max * dt);
        let d = target - self.position;
        let dist = d.norm();
        if dist == 0.0 && self.velocity.norm() <= lim.a_max * dt {
            self.velocity = Vector3::zeros();
            return;
        }
        let a = lim.a_max;
        let brake = a * ((dt * dt / 4.0 + 2.0 * dist / a).sqrt() - dt / 2.0);
        let speed = lim.v_max.min(brake);
        let wanted = if dist > 0.0 {
            d * (speed / dist)
        } else {
            Vector3::zeros()
        };
        let v_new = approach(&self.velocity, &wanted, a * dt);
        let step = v_new * dt;
        let along = if dist > 0.0 { step.dot(&d) / dist } else { 0.0 };
        if along >= dist - 1e-12 && v_new.norm() <= a * dt + 1e-12 {
            // The last tick: land on the target at rest (a velocity change within a·dt).
            self.position = *target;
            self.velocity = Vector3::zeros();
        } else {
            self.position += step;
            self.velocity = v_new;
        }
    }

    /// Controlled stop: decelerate plate and sphere at the limits.
    pub fn stop(&mut self, dt: f64, lim: &ShapeLimits) {
        self.velocity(&Vector3::zeros(), &Vector3::zeros(), dt, lim);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const DT: f64 = 1e-3;

    /// A stop that ends inside a (late) tick covers the braking distance `v²/2a`, not
    /// `v·dt/2`: what the workspace brake's look-ahead counts on.
    #[test]
    fn a_stop_ending_inside_a_long_tick_stops_where_braking_would() {
        let lim = ShapeLimits::default();
        for (v, dt) in [(0.01, 0.1), (0.05, 0.2), (0.3, 0.5)] {
            let mut s = Shaper::at(Vector3::zeros());
            s.velocity = Vector3::new(v, 0.0, 0.0);
            s.stop(dt, &lim);
            assert_eq!(s.velocity, Vector3::zeros());
            let want = v * v / (2.0 * lim.a_max);
            assert!(
                (s.position.x - want).abs() < 1e-12,
                "v {v} dt {dt}: {} m, braking {want} m",
                s.position.x
            );
        }
        // Reaching the commanded speed inside the tick, then cruising at it.
        let mut s = Shaper::at(Vector3::zeros());
        s.velocity(&Vector3::new(0.1, 0.0, 0.0), &Vector3::zeros(), 0.5, &lim);
        let ramp = 0.1 / lim.a_max;
        let want = 0.05 * ramp + 0.1 * (0.5 - ramp);
        assert!((s.position.x - want).abs() < 1e-12, "{} vs {want}", s.position.x);
    }

    proptest! {
        /// Whatever is asked, speed and acceleration stay within the limits.
        #[test]
        fn limits_hold(cmds in prop::collection::vec((prop::array::uniform3(-5.0f64..5.0), prop::array::uniform3(-20.0f64..20.0), 0u8..3), 1..400)) {
            let lim = ShapeLimits::default();
            let mut s = Shaper::at(Vector3::new(2.0, 1.75, 1.5));
            for (v, w, kind) in cmds {
                let before = s;
                match kind {
                    0 => s.velocity(&Vector3::from(v), &Vector3::from(w), DT, &lim),
                    1 => s.target(&(Vector3::new(2.0, 1.75, 1.5) + Vector3::from(v) * 0.1), DT, &lim),
                    _ => s.stop(DT, &lim),
                }
                prop_assert!(s.velocity.norm() <= lim.v_max + 1e-12);
                prop_assert!((s.velocity - before.velocity).norm() <= lim.a_max * DT + 1e-12);
                prop_assert!(s.sphere_rate.norm() <= lim.w_max + 1e-12);
                prop_assert!((s.sphere_rate - before.sphere_rate).norm() <= lim.alpha_max * DT + 1e-12);
            }
        }
    }

    #[test]
    fn target_is_reached_and_held_without_overshoot() {
        let lim = ShapeLimits::default();
        let start = Vector3::new(1.0, 1.0, 1.0);
        let goal = Vector3::new(1.6, 1.3, 0.8);
        let mut s = Shaper::at(start);
        let total = (goal - start).norm();
        let mut ticks = 0;
        while s.position != goal {
            s.target(&goal, DT, &lim);
            // Never past the goal along the path.
            assert!((s.position - start).norm() <= total + 1e-9);
            ticks += 1;
            assert!(ticks < 10_000, "target not reached");
        }
        assert!(s.at_rest());
        // A trapezoidal profile needs at least d/v_max + v_max/a_max.
        assert!(ticks as f64 * DT >= total / lim.v_max + lim.v_max / lim.a_max - 0.01);
    }

    #[test]
    fn stop_decelerates_to_rest_at_the_limit() {
        let lim = ShapeLimits::default();
        let mut s = Shaper::at(Vector3::zeros());
        for _ in 0..2000 {
            s.velocity(
                &Vector3::new(1.0, 0.0, 0.0),
                &Vector3::new(0.0, 0.0, 2.0),
                DT,
                &lim,
            );
        }
        assert!((s.velocity.x - lim.v_max).abs() < 1e-12);
        let mut n = 0;
        while !s.at_rest() {
            s.stop(DT, &lim);
            n += 1;
        }
        // v_max / a_max = 0.5 s at 1 kHz, to the tick.
        assert_eq!(n, 500);
    }
}
