//! A perfect drive for tick tests: it reports the last enabled setpoint as its position.
#![allow(dead_code)]

use cdpr_model::Robot;
use cdpr_msgs::{DriveFeedback, OperatorCommand, IDENTITY_QUATERNION};
use cdpr_rt::{CoreTick, TickConfig, TickInputs, TickOutputs};

pub const MS: u64 = 1_000_000;

pub fn robot() -> Robot {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/lifting-loops.toml");
    Robot::load(std::path::Path::new(path)).expect("lifting-loops config loads")
}

pub struct Rig {
    pub tick: CoreTick,
    pub out: TickOutputs,
    pub feedback: DriveFeedback,
    pub now: u64,
    pub seq: u32,
    pub feedback_on: bool,
    /// Period of the next ticks (ns) and the compute time the loop reports for them.
    pub period_ns: u64,
    pub compute_ns: u64,
}

impl Rig {
    pub fn new() -> Self {
        Self::with_trajectories(Vec::new())
    }

    pub fn with_trajectories(
        trajectories: Vec<(String, cdpr_model::control::trajectory::Trajectory)>,
    ) -> Self {
        let robot = robot();
        let mut cfg = TickConfig::for_robot(&robot, 1000.0);
        cfg.home = cdpr_model::Vector3::new(2.0, 1.75, 1.6);
        let tick = CoreTick::with_trajectories(&robot, cfg, trajectories);
        let mut feedback = DriveFeedback {
            valid: DriveFeedback::IMU_GYRO | DriveFeedback::IMU_ORIENTATION,
            imu_orientation: IDENTITY_QUATERNION,
            ..DriveFeedback::default()
        };
        feedback.motor_positions = tick.home_motor_positions();
        Self {
            tick,
            out: TickOutputs::default(),
            feedback,
            now: 0,
            seq: 0,
            feedback_on: true,
            period_ns: MS,
            compute_ns: 0,
        }
    }

    pub fn command(&mut self) -> OperatorCommand {
        self.seq += 1;
        OperatorCommand::new("test", self.seq, self.now).unwrap()
    }

    /// One tick with `commands`; the drive then applies the setpoint.
    pub fn step(&mut self, commands: &[OperatorCommand]) {
        self.now += self.period_ns;
        self.feedback.sequence = self.feedback.sequence.wrapping_add(1);
        self.feedback.timestamp_ns = self.now;
        let inputs = TickInputs {
            commands,
            feedback: self.feedback_on.then_some(&self.feedback),
            last_compute_ns: self.compute_ns,
        };
        self.tick.step(self.now, &inputs, &mut self.out);
        if self.out.publish_setpoint && self.out.setpoint.enabled() {
            self.feedback.motor_positions = self.out.setpoint.motor_positions;
            self.feedback.motor_rates = self.out.setpoint.motor_rates;
            self.feedback.setpoint_sequence = self.out.setpoint.sequence;
        }
    }

    pub fn velocity(&mut self, v: [f64; 3]) {
        let c = self.command().velocity(v, [0.0; 3], [0.0, 0.0, 0.5]);
        self.step(&[c]);
    }
}

/// A short test trajectory near the rig's home: 5 cm along x in 0.5 s.
pub const MOVE: &str = r#"
description = "test: 5 cm along x"
[start]
plate_position = [2.02, 1.75, 1.6]
[[segments]]
duration = 0.5
plate_position = [2.07, 1.75, 1.6]
sphere = "still"
"#;

pub fn move_trajectory() -> cdpr_model::control::trajectory::Trajectory {
    cdpr_model::control::trajectory::Trajectory::from_toml_str(MOVE, "move").unwrap()
}
