//! [`PlateFrame`]: the frame the wheels really turn the sphere in.
//!
//! The omni-wheels sit on the plate, so a wheel rate turns the sphere about axes fixed in
//! F1: `ω_sphere = ω_plate + R J_w φ̇`. A law that maps a desired absolute rate through the
//! orientation it *commanded* (`R_eq`) is right only while the plate is there. Where it is
//! not — an unstable equilibrium the plate fell from, servo lag, a cable at a bound, a model
//! error — the rate comes out rotated by `R_real R_eqᵀ`, in the worst case (a fallen plate)
//! by 180° about some axis: the magnitude right, the direction wrong. That was the live
//! system's sphere-rate defect, invisible offline because the offline runs it was
//! checked on kept the plate on its support.
//!
//! So the laws map through the *measured* plate orientation (forward kinetostatics from the
//! encoders, [`crate::kinetostatics::PlateEstimator`]) as a correction of the commanded one:
//! `R_map = Δ R_cmd` with `Δ` a low-pass (time constant [`FRAME_TIME_CONSTANT`]) of the
//! measured offset `R_meas R_cmdᵀ`. Filtering the offset rather than the orientation keeps
//! the commanded orientation's smooth rate as the rate feedforward, `ω_map = Δ ω_cmd`
//! ([`PlateFrame::rate`]: the offset's own rate is left out), and keeps the encoders'
//! quantisation (about 1e-4 rad of orientation per count on the default robot) out of the
//! wheel rates. While the plate
//! is where it was commanded, `Δ = I` and the law is exactly the feedforward law it was.
//! Without a measurement (a drive without encoders, the first tick) `Δ` holds.

use crate::geometry::kinematics::Pose;
use crate::geometry::rotation::exp_so3;
use crate::geometry::rotation::log_so3;
use crate::{Matrix3, Vector3};

/// Time constant (s) of the measured-offset filter. Long beside the winch servos' lag
/// (~16 ms at 10 Hz): a lagging plate lags together with the wheels that the same servos
/// drive, so the commanded frame is the right one for that transient, and mapping through
/// the lagged measurement would count the lag twice (measured on Trajectories 2 and 3: a
/// 20 ms filter raised the sphere-rate error from under 1 to 1.3 deg/s). Long beside the
/// encoders' quantisation noise too. Short beside a persistent offset (a model error, a
/// moment the model leaves out), which it removes in ~3τ; a fall is taken at once
/// ([`FRAME_JUMP`]).
pub const FRAME_TIME_CONSTANT: f64 = 0.2;

/// An offset larger than this (rad) is taken at once rather than filtered: the plate is on
/// another branch (it fell, or the estimate was reseeded), and a filtered approach would
/// sweep the sphere's rate axes through every direction in between.
pub const FRAME_JUMP: f64 = 0.5;

/// What one [`PlateFrame::update`] gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MappedFrame {
    /// The orientation the wheels turn the sphere in, `Δ R_cmd`.
    pub r: Matrix3,
    /// The rate of `Δ` (F0, rad/s): zero on a jump. Reported, not fed forward (see
    /// [`PlateFrame::rate`]).
    pub offset_rate: Vector3,
    /// The offset was re-aligned at once ([`FRAME_JUMP`]): a change of branch, not a motion.
    pub jumped: bool,
}

/// The filtered offset `Δ` between the measured and the commanded plate orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateFrame {
    /// `Δ`, F0 → F0.
    pub offset: Matrix3,
    /// Filter time constant (s); `0` uses each measurement as it is.
    pub time_constant: f64,
}

impl Default for PlateFrame {
    fn default() -> Self {
        Self {
            offset: Matrix3::identity(),
            time_constant: FRAME_TIME_CONSTANT,
        }
    }
}

impl PlateFrame {
    /// Advances the filter by `dt` with the measured pose (if any) against the commanded
    /// orientation `r_cmd`.
    pub fn update(&mut self, r_cmd: &Matrix3, measured: Option<&Pose>, dt: f64) -> MappedFrame {
        let mut rate = Vector3::zeros();
        let mut jumped = false;
        if let Some(m) = measured {
            let e = log_so3(&(m.r * r_cmd.transpose() * self.offset.transpose()));
            if e.iter().all(|x| x.is_finite()) {
                jumped = e.norm() > FRAME_JUMP;
                let alpha = if jumped || self.time_constant <= 0.0 {
                    1.0
                } else if dt > 0.0 && dt.is_finite() {
                    dt / (self.time_constant + dt)
                } else {
                    0.0
                };
                let step = e * alpha;
                self.offset = exp_so3(&step) * self.offset;
                // A jump is a re-alignment, not a motion: no rate for it.
                if alpha < 1.0 && dt > 0.0 && dt.is_finite() {
                    rate = step / dt;
                }
            }
        }
        MappedFrame {
            r: self.offset * r_cmd,
            offset_rate: rate,
            jumped,
        }
    }

    /// The plate rate the wheels compensate: the commanded one's in the mapped frame,
    /// `Δ ω_cmd` (the rate of `Δ R_cmd` at constant `Δ`).
    ///
    /// The offset's own rate `ω_Δ` is left out. The filter *discovers* an offset that was
    /// there (the plate did not turn at `ω_Δ`), and `ω_Δ = e/(τ + dt)` turns the estimate's
    /// encoder jitter `e` (about 1 mrad) into a rate: 0.3 to 0.6 deg/s of sphere-rate error
    /// measured on the paper-criterion robot at (2, 1.75, 2.94), where leaving it out gives
    /// the feedforward law's error again.
    pub fn rate(&self, cmd_rate: &Vector3) -> Vector3 {
        self.offset * cmd_rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(v: [f64; 3]) -> Matrix3 {
        exp_so3(&Vector3::from(v))
    }

    #[test]
    fn without_offset_the_frame_is_the_commanded_one() {
        let mut f = PlateFrame::default();
        let r = rot([0.1, -0.05, 0.2]);
        let m = f.update(
            &r,
            Some(&Pose {
                p: Vector3::zeros(),
                r,
            }),
            1e-3,
        );
        assert!((m.r - r).norm() < 1e-12);
        assert!(m.offset_rate.norm() < 1e-9 && !m.jumped);
    }

    #[test]
    fn a_fallen_plate_is_taken_at_once_and_a_small_offset_is_filtered() {
        let mut f = PlateFrame::default();
        let r = rot([0.1, 0.0, 0.0]);
        let fallen = rot([0.0, 3.0, 0.0]) * r;
        let m = f.update(
            &r,
            Some(&Pose {
                p: Vector3::zeros(),
                r: fallen,
            }),
            1e-3,
        );
        assert!((m.r - fallen).norm() < 1e-9, "a jump is followed at once");
        assert!(m.jumped && m.offset_rate == Vector3::zeros());
        let mut g = PlateFrame::default();
        let near = rot([0.0, 0.01, 0.0]) * r;
        let m1 = g.update(
            &r,
            Some(&Pose {
                p: Vector3::zeros(),
                r: near,
            }),
            1e-3,
        );
        let moved = log_so3(&(m1.r * r.transpose())).norm();
        assert!(
            moved > 0.0 && moved < 0.01 * 0.1 && !m1.jumped,
            "filtered: {moved}"
        );
        assert!((m1.offset_rate.norm() - moved / 1e-3).abs() < 1e-9);
        // 15 time constants.
        for _ in 0..3000 {
            g.update(
                &r,
                Some(&Pose {
                    p: Vector3::zeros(),
                    r: near,
                }),
                1e-3,
            );
        }
        let m2 = g.update(&r, None, 1e-3);
        assert!((m2.r - near).norm() < 1e-6, "converges to the measurement");
    }

    #[test]
    fn the_mapped_rate_is_the_derivative_of_the_mapped_orientation_at_constant_offset() {
        // ω_map = Δ ω_cmd, checked by a finite difference of Δ R_cmd.
        let f = PlateFrame {
            offset: rot([0.3, -0.2, 1.0]),
            time_constant: 0.0,
        };
        let w_cmd = Vector3::new(0.2, -0.1, 0.05);
        let r0 = rot([0.05, 0.02, -0.1]);
        let h = 1e-6;
        let m0 = f.offset * r0;
        let m1 = f.offset * exp_so3(&(w_cmd * h)) * r0;
        let fd = log_so3(&(m1 * m0.transpose())) / h;
        assert!((fd - f.rate(&w_cmd)).norm() < 1e-6, "{fd:?}");
    }
}
