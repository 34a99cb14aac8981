//! End-effector task control: drive the *sphere*, with the plate as a tilting carrier.
//!
//! The operator commands the sphere centre `x` and the sphere's absolute orientation
//! `0R2` (or its rate). With 8 motors for 9 degrees of freedom the plate settles at an
//! equilibrium orientation `R` of its own; commanding the plate origin (as the other laws
//! do) puts the sphere centre at `p + R c_s`, off by `(R − I) c_s` (about 2.6 mm per degree
//! of tilt with the default 15 cm drop), and turns the sphere with the plate.
//!
//! Each tick this law:
//! 1. solves the least-tilt stable equilibrium that holds the **sphere centre** at
//!    `x_cmd` ([`inverse_sphere_center`]: the plate origin `O1 = x_cmd − R c_s` is solved
//!    together with `R`), warm-started and predicted along the path like the kinetostatic law;
//! 2. commands the wheels so the sphere's **absolute** orientation lands on the target at the
//!    end of the tick: the relative orientation it needs is `1R2 = Rᵀ 0R2_cmd`, and the wheel
//!    increment is the rotation from the relative orientation the previous commands produced
//!    to that one, `Δφ = J_w⁻¹ log(1R2_cmd · 1R2_prevᵀ)`. This is the rate law
//!    `ω_rel = Rᵀ (ω_cmd − ω_plate)` made exact over a tick (a rate law integrates the
//!    discretisation error; this one cannot drift, because each tick aims at the target, not
//!    at a rate);
//!    The plate orientation `R` here is the one the plate is measured at (`R_cmd` corrected
//!    by the filtered measured offset, [`super::PlateFrame`]), so a plate that is not where
//!    it was commanded (fallen, lagging) does not turn the sphere's axes with it; and with
//!    the axes right the orientation loop below stays a negative feedback;
//! 3. closes the loop on the sphere's **measured** orientation (the IMU's estimate, when the
//!    drive reports one): what the wheels cannot know (servo lag, the caster's friction
//!    moment tilting the plate off the commanded equilibrium, slip) leaves the sphere off
//!    target, so the aim is corrected by an integral term, `A_k = O_k · 0R2_cmd`,
//!    `O_k = exp(κ e_k) O_(k−1)` with `e_k = log(0R2_cmd · 0R2_measᵀ)` of the previous tick.
//!    With the one-tick measurement delay the error obeys `e' = e − κ e_(k−1)`, whose poles
//!    are real for `κ ≤ 1/4`; the default `κ = λ dt` with `λ = 50/s` (0.05 at 1 kHz) is well
//!    inside. The loop runs on a fused estimate, not on the IMU's orientation itself: the
//!    gyro carries it from tick to tick and the IMU's orientation pulls it at 5/s, so the
//!    estimator's sample jitter (1 mrad) is not fed to the wheels as rate noise and the
//!    gyro's bias is not integrated into a drift. The
//!    orientation at the first measurement is taken as agreed with the target (the offset
//!    is absorbed), so a sphere that starts anywhere is never spun round to an absolute
//!    frame it was never aligned with.
//!
//! The sphere-centre command is the trajectory's plate position carried to the sphere
//! centre of a plate at the trajectory's held orientation: `x_cmd = p_d + R_ref c_s`, so
//! the paper's trajectories (written for the plate) mean the same path for every law.
//!
//! Pure and allocation-free: the robot is cloned at construction, every solve works on
//! fixed-size matrices.

use super::{
    plate_rate, support_pose, write_command, Command, EquilibriumTrack, PlateFrame, WheelIntegrator,
};
use super::{CommandStatus, ControlInput, ControlOutput, Controller};
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::geometry::rotation::exp_so3;
use crate::geometry::rotation::log_so3;
use crate::kinetostatics::{inverse_sphere_center, InverseOptions, InverseSolution};
use crate::{Matrix3, Vector3};

/// Default bandwidth of the orientation loop (1/s), on the fused estimate. Measured on the
/// simulator (configs/lifting-loops.toml, 1 kHz): without noise the largest orientation
/// error over Trajectories 1–3 and the workspace tour is 0.034 deg (0.21 deg at 5/s, 0.41
/// with the loop off: the winch servos' tracking error during motion turns the sphere,
/// and that turn stays); with the IMU's noise it is 0.07 deg, the estimator's own jitter,
/// and the sphere-rate RMS error 0.19 deg/s against 0.18 for the feedforward laws.
pub const ORIENTATION_BANDWIDTH: f64 = 50.0;

/// Default bandwidth (1/s) pulling the gyro-carried estimate to the IMU's orientation.
pub const FILTER_BANDWIDTH: f64 = 5.0;

/// Largest loop bandwidth (1/s) on the IMU's raw orientation, when there is no gyro.
pub const RAW_BANDWIDTH: f64 = 5.0;

/// Sphere-centre and absolute-orientation control through the plate's equilibrium.
#[derive(Debug, Clone)]
pub struct TaskController {
    robot: Robot,
    /// Options of every inverse solve (defaults: restarts on, stability reported).
    pub options: InverseOptions,
    /// Predictor warm start (see [`super::KinetostaticController::predict`]). Default on.
    pub predict: bool,
    /// The last feasible inverse solutions: the warm start and what is held on failure.
    track: EquilibriumTrack,
    /// Plate orientation commanded on the previous tick, for the plate rate.
    prev_r: Option<Matrix3>,
    /// The sphere's orientation relative to the plate (`1R2`) that the wheel commands so far
    /// produce, if the wheels roll without slip: the last tick's target, which each
    /// increment lands on exactly.
    relative: Option<Matrix3>,
    /// Bandwidth of the orientation loop (1/s; 0 turns it off): the gain per tick is
    /// `κ = λ dt` (at most 1/4). See [`ORIENTATION_BANDWIDTH`].
    pub orientation_bandwidth: f64,
    /// Largest correction per second (rad/s), so a large error (slip) is made up at a
    /// bounded extra rate.
    pub max_correction_rate: f64,
    /// Bandwidth (1/s) at which the orientation estimate is pulled to the IMU's estimate;
    /// between samples it follows the gyro. See [`FILTER_BANDWIDTH`].
    pub filter_bandwidth: f64,
    /// The fused orientation estimate `0R2`.
    estimate: Option<Matrix3>,
    /// Measured orientation seen first, against the target then: `B = 0R2_meas 0R2_cmdᵀ`.
    offset: Option<Matrix3>,
    /// The integral correction `O`.
    correction: Matrix3,
    /// The target of the previous tick (what the measurement of this tick is compared to).
    prev_target: Option<Matrix3>,
    wheels: WheelIntegrator,
    /// The measured plate frame the wheels turn the sphere in.
    pub frame: PlateFrame,
}

impl TaskController {
    /// The law for `robot` (cloned once here, so that a step never allocates).
    pub fn new(robot: &Robot) -> Self {
        Self {
            robot: robot.clone(),
            options: InverseOptions {
                tension_margin: robot.t_margin,
                ..InverseOptions::default()
            },
            predict: true,
            track: EquilibriumTrack::default(),
            prev_r: None,
            relative: None,
            orientation_bandwidth: ORIENTATION_BANDWIDTH,
            max_correction_rate: 2.0,
            filter_bandwidth: FILTER_BANDWIDTH,
            estimate: None,
            offset: None,
            correction: Matrix3::identity(),
            prev_target: None,
            wheels: WheelIntegrator::new(),
            frame: PlateFrame::default(),
        }
    }

    /// The last feasible inverse solution (the pose being commanded or held).
    pub fn last_feasible(&self) -> Option<&InverseSolution> {
        self.track.last.as_ref()
    }

    /// The sphere centre commanded for a setpoint: `p_d + R_ref c_s`.
    pub fn sphere_center_command(&self, p_d: &Vector3, r_ref: &Matrix3) -> Vector3 {
        p_d + r_ref * self.robot.wrist.params.center
    }

    /// Updates the integral correction from the measured orientation (tick before).
    fn correct_orientation(&mut self, input: &ControlInput, dt: f64) {
        let (Some(meas), Some(prev)) = (input.sphere_orientation, self.prev_target) else {
            return;
        };
        let offset = *self.offset.get_or_insert(meas * prev.transpose());
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        // Fuse: the gyro carries the estimate over the tick (body rate, F2), the IMU's own
        // orientation pulls it at `filter_bandwidth`. Without a gyro, the raw estimate, and
        // the loop slowed to what its jitter allows.
        let (est, bandwidth) = match (self.estimate, input.sphere_gyro) {
            (Some(e), Some(g)) => {
                let carried = e * exp_so3(&(g * dt));
                let pull = (self.filter_bandwidth * dt).min(1.0);
                let fused = exp_so3(&(log_so3(&(meas * carried.transpose())) * pull)) * carried;
                (fused, self.orientation_bandwidth)
            }
            _ => (meas, self.orientation_bandwidth.min(RAW_BANDWIDTH)),
        };
        self.estimate = Some(est);
        if bandwidth <= 0.0 {
            return;
        }
        let kappa = (bandwidth * dt).min(0.25);
        let e = log_so3(&(offset * prev * est.transpose())) * kappa;
        let cap = self.max_correction_rate * dt;
        let n = e.norm();
        let e = if n > cap { e * (cap / n) } else { e };
        if e.iter().all(|v| v.is_finite()) {
            self.correction = exp_so3(&e) * self.correction;
        }
    }
}

impl Controller for TaskController {
    fn step(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        let sp = &input.setpoint;
        let zero = Vector3::zeros();
        let c_s = self.robot.wrist.params.center;
        let mut stable = None;
        let mut iterations = 0;
        let mut margin_relaxed = false;
        let (pose, status) = if sp.on_support {
            self.track.prev = None;
            (support_pose(sp), CommandStatus::OnSupport)
        } else {
            let x = self.sphere_center_command(&sp.plate_position, &sp.plate_orientation);
            let phi = self.wheels.phi;
            let (inv, it, relaxed) = self.track.solve(self.predict, &self.options, |guess, opts| {
                inverse_sphere_center(&self.robot, &x, &zero, &phi, guess, opts)
            });
            iterations = it;
            margin_relaxed = relaxed;
            let held = self.track.record(&inv).copied();
            if inv.feasible {
                stable = self.options.stability.then_some(inv.stability.stable);
                (inv.pose, CommandStatus::Ok)
            } else if let Some(held) = held {
                (held.pose, CommandStatus::Held)
            } else {
                (Pose::at(x - c_s), CommandStatus::Held)
            }
        };
        let dt = input.dt;
        let running = self.wheels.started && dt > 0.0 && dt.is_finite();
        let plate_omega = plate_rate(self.prev_r.replace(pose.r), &pose.r, dt, self.wheels.started);
        self.correct_orientation(input, dt);
        self.prev_target = Some(sp.sphere_orientation_target);
        // Where the sphere must be relative to the plate at the end of this tick, on the
        // plate as measured (see `PlateFrame`): on the support, the support pose.
        let measured = if sp.on_support {
            self.frame = PlateFrame::default();
            None
        } else {
            input.plate_measured.as_ref()
        };
        let map = self.frame.update(&pose.r, measured, dt);
        let aim = self.correction * sp.sphere_orientation_target;
        let target = map.r.transpose() * aim;
        // A jump of the frame is a change of branch the sphere made with the plate, not a
        // turn the wheels must make up in one tick: no increment then (the orientation loop
        // takes the remaining error at its bounded rate).
        let rotation = match self.relative {
            Some(rel) if running && !map.jumped => log_so3(&(target * rel.transpose())),
            _ => zero,
        };
        let dphi = self.robot.wrist.wheel_rates(&rotation);
        // The wheels turn by exactly `dphi` (not a trapezoid of rates): that is what makes the
        // orientation land on the target, `exp(rotation) · rel = target`.
        self.relative = Some(target);
        let phi_dot = if running { dphi / dt } else { zero };
        self.wheels.phi += dphi;
        self.wheels.phi_dot = phi_dot;
        self.wheels.started = true;
        // Velocity feedforward: O1 = x − R c_s moves at v_x − ω_plate × (R c_s).
        let v = if status == CommandStatus::Ok {
            sp.plate_velocity - plate_omega.cross(&(pose.r * c_s))
        } else {
            zero
        };
        let sphere_omega = pose.r * self.robot.wrist.omega_rel(&phi_dot) + plate_omega;
        let cmd = Command {
            pose,
            status,
            v,
            plate_omega,
            sphere_omega,
            phi_dot,
            stable,
            iterations,
            margin_relaxed,
        };
        write_command(&self.robot, &self.wheels.phi, &cmd, out);
    }
}
