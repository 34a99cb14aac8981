//! Inverse kinetostatics each tick: command the equilibrium the plate will actually take.
//!
//! At the desired position `p_d` the robot balances on a two-parameter family of plate
//! orientations; [`crate::kinetostatics::inverse`] picks the least-tilt one, `R_eq`, and the
//! motor coordinates that hold it. Commanding those instead of the `R = I` lengths removes the
//! mismatch between the commanded and the settled pose (the plate still tilts by
//! `theta_e(R_eq)`: that much is forced by the under-actuation, not by the controller).
//!
//! The sphere rate is absolute, and the plate turns along the path (`R_eq` changes with
//! `p_d`), so the wheels must supply only the difference: `ω_rel (F1) = R_eqᵀ (ω_des − ω_plate)`
//! with `ω_plate = log(R_eq,k R_eq,k−1ᵀ) / dt`, the finite difference of successive
//! solutions (a backward difference: half a tick of lag, which is why it is cheap and
//! needs no derivative of the optimiser).
//!
//! The wheels turn the sphere in the frame the plate is really in: `R_eq` corrected by the
//! filtered offset of the measured plate orientation ([`super::PlateFrame`]), with the rate
//! `ω_plate` carried over likewise. Where the plate is at `R_eq` (the usual case) this is
//! the law above exactly; where it is not (it fell from an unstable equilibrium, it lags)
//! the sphere still turns about the commanded axes.
//!
//! Each solve is warm-started from the last feasible one (extrapolated from the two before
//! when they are consecutive), so along a path it costs one or two SQP steps. When no orientation balances within the tension limits the last feasible
//! command is held and the tick is flagged ([`CommandStatus::Held`]) rather than sending
//! lengths the model says cannot be in equilibrium.

use super::{
    plate_rate, support_pose, wheel_rates, write_command, Command, EquilibriumTrack, PlateFrame,
    WheelIntegrator,
};
use super::{CommandStatus, ControlInput, ControlOutput, Controller};
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::kinetostatics::{inverse, InverseOptions, InverseSolution};
use crate::{Matrix3, Vector3};

/// Least-tilt equilibrium commands with plate-rotation compensation.
#[derive(Debug, Clone)]
pub struct KinetostaticController {
    robot: Robot,
    /// Options of every inverse solve (defaults: restarts on, stability reported).
    pub options: InverseOptions,
    /// Warm-start each solve from the linear extrapolation of the last two solutions (a
    /// predictor step, second-order close along a smooth path, which saves SQP iterations).
    /// Default on.
    pub predict: bool,
    /// The last feasible inverse solutions: the warm start and what is held on failure.
    track: EquilibriumTrack,
    /// Orientation commanded on the previous tick, for the plate rate.
    prev_r: Option<Matrix3>,
    wheels: WheelIntegrator,
    /// The measured plate frame the wheels turn the sphere in.
    pub frame: PlateFrame,
}

impl KinetostaticController {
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
            wheels: WheelIntegrator::new(),
            frame: PlateFrame::default(),
        }
    }

    /// The last feasible inverse solution (the pose being commanded or held).
    pub fn last_feasible(&self) -> Option<&InverseSolution> {
        self.track.last.as_ref()
    }
}

impl Controller for KinetostaticController {
    fn step(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        let sp = &input.setpoint;
        let zero = Vector3::zeros();
        let mut stable = None;
        let mut iterations = 0;
        let mut margin_relaxed = false;
        // The pose to command, the velocity of its origin, and how it came about.
        let (pose, v, status) = if sp.on_support {
            self.track.prev = None;
            (support_pose(sp), zero, CommandStatus::OnSupport)
        } else {
            let p = &sp.plate_position;
            let phi = self.wheels.phi;
            let (inv, it, relaxed) = self.track.solve(self.predict, &self.options, |guess, opts| {
                inverse(&self.robot, p, &zero, &phi, guess, opts)
            });
            iterations = it;
            margin_relaxed = relaxed;
            let held = self.track.record(&inv).copied();
            if inv.feasible {
                stable = self.options.stability.then_some(inv.stability.stable);
                (inv.pose, sp.plate_velocity, CommandStatus::Ok)
            } else if let Some(held) = held {
                (held.pose, zero, CommandStatus::Held)
            } else {
                (
                    Pose::at(sp.plate_position),
                    sp.plate_velocity,
                    CommandStatus::Held,
                )
            }
        };
        let plate_omega = plate_rate(
            self.prev_r.replace(pose.r),
            &pose.r,
            input.dt,
            self.wheels.started,
        );
        // On the support the support pose is the truth; hanging, the measured frame.
        let measured = if sp.on_support {
            self.frame = PlateFrame::default();
            None
        } else {
            input.plate_measured.as_ref()
        };
        let map = self.frame.update(&pose.r, measured, input.dt);
        let omega_map = self.frame.rate(&plate_omega);
        let phi_dot = wheel_rates(&self.robot, &map.r, &sp.sphere_omega, &omega_map);
        self.wheels.advance(phi_dot, input.dt);
        // The rate feedforward is that of the commanded pose with these wheel rates.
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
