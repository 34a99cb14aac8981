//! The eight winch servos and their encoders, in motor coordinates `q` (metres of cable paid
//! out, MODEL.md "Motor coordinates").
//!
//! A servo drive runs a position loop around a velocity loop with velocity and acceleration
//! feedforward: `v_des = Kp e + v_ff`, limited to `±max_velocity`, then
//! `a = Kv (v_des − v) + a_ff`, limited to `±max_acceleration` (the motor's torque). In the
//! linear range this is the second-order system
//! `q̈ = ωn² (q_ref − q) + 2ζωn (v_ff − q̇) + a_ff` with `Kp = ωn/(2ζ)` and `Kv = 2ζωn`, whose
//! error obeys `ë + 2ζωn ė + ωn² e = 0` whenever the feedforward matches the reference:
//! the winch is on its trajectory, not `a/ωn²` behind it. Order 1 is the limit of an
//! infinitely fast velocity loop (`q̇ = ωb e + v_ff`, still acceleration limited). Limits are
//! applied to the actual state, so they hold exactly at every substep.
//!
//! Between setpoints the drive interpolates linearly: position and velocity references run
//! from the previous setpoint to the new one across the step, and `a_ff` is the velocity
//! setpoint's change over the step — what a drive in cyclic synchronous position mode does
//! with a position target and velocity offset (CiA 402, linear interpolation).
//! ASSUMPTION: the paper does not say how its drives treat the setpoint stream. Why it
//! matters here: the cable tensions of the default robot change by ~100 N per mm of winch
//! error (all cables pull against each other), so holding each setpoint for the whole step
//! (the servo then leads the trajectory by `v·dt/2`, 0.24 mm at 0.48 m/s and 1 kHz) or
//! leaving out `a_ff` (a lag of `a/ωn²`, 0.025 mm at 0.1 m/s²) would each spend more than
//! the 10 N tension margin. The first step after [`WinchServos::new`] holds its setpoint.
//!
//! The step is integrated semi-implicitly (velocity first, then position with the new
//! velocity) on substeps short enough (`gain · h ≤ 0.05`) to be stable and accurate for any
//! `dt` the caller injects.

use super::params::{EncoderResolution, ServoOrder, ServoParams};
use crate::{Vector8, N_CABLES};

/// Servo state: paid-out cable, its rate, and the mean acceleration over the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoState {
    pub q: Vector8,
    pub q_dot: Vector8,
    pub q_ddot: Vector8,
}

/// The eight position-controlled winches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinchServos {
    pub params: ServoParams,
    pub state: ServoState,
    /// The setpoint (position, velocity) of the last step: where this step's interpolated
    /// references start. `None` before the first step.
    previous: Option<(Vector8, Vector8)>,
    /// The acceleration feedforward, low-passed (m/s²).
    a_ff: Vector8,
}

/// Largest `gain · h` of a substep.
const SUBSTEP_GAIN_DT: f64 = 0.05;
/// Cap on substeps per call (reached only with absurd `dt`; the step then loses accuracy,
/// not stability, since the limits still hold).
const MAX_SUBSTEPS: usize = 10_000;

impl WinchServos {
    /// Servos at rest at `q0`.
    pub fn new(params: ServoParams, q0: Vector8) -> Self {
        Self {
            params,
            state: ServoState {
                q: q0,
                q_dot: Vector8::zeros(),
                q_ddot: Vector8::zeros(),
            },
            previous: None,
            a_ff: Vector8::zeros(),
        }
    }

    fn gains(&self) -> (f64, f64) {
        let wn = std::f64::consts::TAU * self.params.bandwidth_hz;
        match self.params.order {
            ServoOrder::First => (wn, f64::INFINITY),
            ServoOrder::Second => (wn / (2.0 * self.params.damping), 2.0 * self.params.damping * wn),
        }
    }

    /// Forgets the last setpoint and the acceleration feedforward, as a drive does when it
    /// is disabled (braked) or re-enabled: the next step holds its setpoint and starts the
    /// feedforward from zero, instead of interpolating from, and differentiating against, a
    /// setpoint of another stream.
    pub fn clear_feedforward(&mut self) {
        self.previous = None;
        self.a_ff = Vector8::zeros();
    }

    /// Advances by `dt` (s) towards `q_cmd` with no velocity feedforward.
    pub fn step(&mut self, q_cmd: &Vector8, dt: f64) -> &ServoState {
        self.step_with_feedforward(q_cmd, &Vector8::zeros(), dt)
    }

    /// Advances by `dt` (s) towards `q_cmd` with velocity feedforward `v_ff` (m/s), which a
    /// trajectory-following controller supplies to remove the ramp lag `v / Kp`; the
    /// acceleration feedforward is the change of `v_ff` since the last step. A `dt` that is
    /// not a positive number leaves the state unchanged.
    pub fn step_with_feedforward(&mut self, q_cmd: &Vector8, v_ff: &Vector8, dt: f64) -> &ServoState {
        if !(dt > 0.0 && dt.is_finite()) {
            return &self.state;
        }
        let (kp, kv) = self.gains();
        let fastest = if kv.is_finite() { kp.max(kv) } else { kp };
        let n = ((dt * fastest / SUBSTEP_GAIN_DT).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let h = dt / n as f64;
        let (vmax, amax) = (self.params.max_velocity, self.params.max_acceleration);
        let v0 = self.state.q_dot;
        let (from_q, from_v) = self.previous.unwrap_or((*q_cmd, *v_ff));
        let lp = 1.0 - (-dt * std::f64::consts::TAU * self.params.bandwidth_hz).exp();
        // Low-passed: the velocity setpoints of a feedback law are not smooth tick to tick,
        // and their raw differences (tens of m/s² at times) are noise, not acceleration.
        self.a_ff += ((v_ff - from_v) / dt - self.a_ff) * lp;
        let a_ff = self.a_ff;
        let (mut q, mut v) = (self.state.q, self.state.q_dot);
        for j in 0..n {
            // The reference at the substep's start, where `q` and `v` are.
            let s = j as f64 / n as f64;
            for i in 0..N_CABLES {
                let q_ref = from_q[i] + (q_cmd[i] - from_q[i]) * s;
                let v_ref = from_v[i] + (v_ff[i] - from_v[i]) * s;
                let v_des = (kp * (q_ref - q[i]) + v_ref).clamp(-vmax, vmax);
                let a = if kv.is_finite() {
                    kv * (v_des - v[i]) + a_ff[i]
                } else {
                    (v_des - v[i]) / h
                };
                let a = a.clamp(-amax, amax);
                v[i] = (v[i] + a * h).clamp(-vmax, vmax);
                q[i] += v[i] * h;
            }
        }
        self.state = ServoState {
            q,
            q_dot: v,
            q_ddot: (v - v0) / dt,
        };
        self.previous = Some((*q_cmd, *v_ff));
        &self.state
    }
}

/// Quantising encoders: the controller sees `q` rounded to whole counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoder {
    /// Metres of cable per count.
    pub resolution: f64,
}

impl Encoder {
    /// An encoder of `resolution` on a winch drum of radius `winch_drum_radius` (m), which
    /// converts counts per revolution into metres of cable.
    pub fn new(resolution: &EncoderResolution, winch_drum_radius: f64) -> Self {
        Self {
            resolution: resolution.metres(winch_drum_radius),
        }
    }

    /// Counts per metre of cable.
    pub fn counts_per_metre(&self) -> f64 {
        1.0 / self.resolution
    }

    /// Count readings of `q` (nearest count: the error is at most half a count).
    pub fn counts(&self, q: &Vector8) -> [i64; N_CABLES] {
        let mut c = [0i64; N_CABLES];
        for i in 0..N_CABLES {
            c[i] = (q[i] / self.resolution).round() as i64;
        }
        c
    }

    /// The measured `q` (m): whole counts times the resolution.
    pub fn measure(&self, q: &Vector8) -> Vector8 {
        let c = self.counts(q);
        Vector8::from_fn(|i, _| c[i] as f64 * self.resolution)
    }
}
