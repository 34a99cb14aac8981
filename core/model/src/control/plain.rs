//! The paper's prototype law: inverse kinematics at `R = I`.
//!
//! `q = motor_coordinates(Pose::at(p_d), φ_cmd)` with `φ_cmd` integrated from
//! `φ̇ = J_w⁻¹ ω_des`: the command assumes the plate stays level and never turns. On this
//! under-actuated robot it does neither (the plate settles where gravity balances the
//! commanded lengths), which is exactly the parasitic inclination and the sphere-rate error
//! the paper reports; this law exists to reproduce them.

use super::WheelIntegrator;
use super::{
    support_pose, wheel_rates, write_command, Command, CommandStatus, ControlInput, ControlOutput, Controller,
};
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::Vector3;

/// Inverse kinematics at `R = I` with open-loop wheel angles.
#[derive(Debug, Clone)]
pub struct PlainController {
    robot: Robot,
    wheels: WheelIntegrator,
}

impl PlainController {
    /// The law for `robot` (cloned once here, so that a step never allocates).
    pub fn new(robot: &Robot) -> Self {
        Self {
            robot: robot.clone(),
            wheels: WheelIntegrator::new(),
        }
    }
}

impl Controller for PlainController {
    fn step(&mut self, input: &ControlInput, out: &mut ControlOutput) {
        let sp = &input.setpoint;
        let (pose, status) = if sp.on_support {
            (support_pose(sp), CommandStatus::OnSupport)
        } else {
            (Pose::at(sp.plate_position), CommandStatus::Ok)
        };
        let zero = Vector3::zeros();
        let phi_dot = wheel_rates(&self.robot, &pose.r, &sp.sphere_omega, &zero);
        self.wheels.advance(phi_dot, input.dt);
        let v = if sp.on_support { zero } else { sp.plate_velocity };
        let cmd = Command {
            pose,
            status,
            v,
            plate_omega: zero,
            sphere_omega: sp.sphere_omega,
            phi_dot,
            stable: None,
            iterations: 0,
            margin_relaxed: false,
        };
        write_command(&self.robot, &self.wheels.phi, &cmd, out);
    }
}
