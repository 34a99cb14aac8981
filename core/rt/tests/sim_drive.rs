//! The core tick driving the simulated drive, in plain data: the simulated plate follows.

mod support;

use cdpr_msgs::{DriveFeedback, OperatorCommand, SafetyState};
use cdpr_rt::{CoreTick, Drive, SimDrive, TickConfig, TickInputs, TickOutputs};

#[test]
fn a_velocity_command_moves_the_simulated_plate() {
    let robot = support::robot();
    let mut cfg = TickConfig::for_robot(&robot, 1000.0);
    cfg.home = cdpr_model::Vector3::new(2.0, 1.75, 1.6);
    let mut tick = CoreTick::new(&robot, cfg);
    let mut sim = SimDrive::new(&robot, cfg.home, cfg.controller).unwrap();
    let p0 = sim.plate_position();
    let mut fb = DriveFeedback::default();
    let mut out = TickOutputs::default();
    sim.step(0, 1e-3, None, &mut fb);
    for k in 1..=1000u32 {
        let now = u64::from(k) * support::MS;
        let c =
            OperatorCommand::new("t", k, now)
                .unwrap()
                .velocity([0.1, 0.0, 0.0], [0.0; 3], [0.0, 0.0, 0.5]);
        let inputs = TickInputs {
            commands: &[c],
            feedback: Some(&fb),
            last_compute_ns: 0,
        };
        tick.step(now, &inputs, &mut out);
        let sp = out.publish_setpoint.then_some(&out.setpoint);
        sim.step(now, 1e-3, sp, &mut fb);
    }
    assert_eq!(out.telemetry.safety_state(), Ok(SafetyState::Ok));
    let dx = sim.plate_position().x - p0.x;
    assert!(dx > 0.05, "plate moved {dx} m");
    let w = out.telemetry.sphere_rate_measured().expect("IMU rate");
    assert!((w[2] - 0.5).abs() < 0.1, "sphere rate {w:?}");
    let est = out.telemetry.estimated_position;
    assert!((est[0] - sim.plate_position().x).abs() < 5e-3, "estimate {est:?}");
}
