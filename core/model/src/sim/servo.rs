//! The eight winch servos and their encoders, in motor coordinates `q` (metres of cable paid
//! out, MODEL.md "Motor coordinates").
//!
//! A servo drive runs a position loop around a velocity loop: `v_des = Kp e + v_ff`, limited
//! to `±max_velocity`, then `a = Kv (v_des − v)`, limited to `±max_acceleration` (the
//! motor's torque). In the linear range this is the second-order system
//! `q̈ = ωn² (q_cmd − q) + 2ζωn (v_ff − q̇)` with `Kp = ωn/(2ζ)` and `Kv = 2ζωn`; order 1 is
//! the limit of an infinitely fast velocity loop (`q̇ = ωb e + v_ff`, still acceleration
//! limited). Limits are applied to the actual state, so they hold exactly at every substep.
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
        }
    }

    fn gains(&self) -> (f64, f64) {
        let wn = std::f64::consts::TAU * self.params.bandwidth_hz;
        match self.params.order {
            ServoOrder::First => (wn, f64::INFINITY),
            ServoOrder::Second => (wn / (2.0 * self.params.damping), 2.0 * self.params.damping * wn),
        }
    }

    /// Advances by `dt` (s) towards `q_cmd` with no velocity feedforward.
    pub fn step(&mut self, q_cmd: &Vector8, dt: f64) -> &ServoState {
        self.step_with_feedforward(q_cmd, &Vector8::zeros(), dt)
    }

    /// Advances by `dt` (s) towards `q_cmd` with velocity feedforward `v_ff` (m/s), which a
    /// trajectory-following controller supplies to remove the ramp lag `v / Kp`. A `dt` that
    /// is not a positive number leaves the state unchanged.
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
        let (mut q, mut v) = (self.state.q, self.state.q_dot);
        for _ in 0..n {
            for i in 0..N_CABLES {
                let v_des = (kp * (q_cmd[i] - q[i]) + v_ff[i]).clamp(-vmax, vmax);
                let a = if kv.is_finite() {
                    kv * (v_des - v[i])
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
