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
    let mut sim = SimDrive::new(
        &robot,
        &cdpr_model::sim::SimParams::default(),
        cfg.home,
        cfg.controller,
    )
    .unwrap();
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

/// Runs `ticks` of a velocity command (plate velocity `v`, sphere rate `w`) then `rest`
/// ticks of a zero command; returns the commanded plate pose's origin, the simulated
/// sphere centre (m) and the sphere orientation error against the integral of the shaped
/// rates the core reported (rad).
fn drive_sphere(
    kind: cdpr_model::control::ControllerKind,
    v: [f64; 3],
    w: [f64; 3],
) -> (cdpr_model::Vector3, cdpr_model::Vector3, f64) {
    use cdpr_model::geometry::rotation::{exp_so3, theta_e};
    let robot = support::robot();
    let mut cfg = TickConfig::for_robot(&robot, 1000.0);
    cfg.home = cdpr_model::Vector3::new(2.0, 1.75, 1.6);
    cfg.controller = kind;
    let mut tick = CoreTick::new(&robot, cfg);
    let mut sim = SimDrive::new(
        &robot,
        &cdpr_model::sim::SimParams::default(),
        cfg.home,
        cfg.controller,
    )
    .unwrap();
    let mut fb = DriveFeedback::default();
    let mut out = TickOutputs::default();
    sim.step(0, 1e-3, None, &mut fb);
    let s0 = sim.sphere_orientation();
    let mut target = cdpr_model::Matrix3::identity();
    let (ticks, rest) = (800u32, 400u32);
    for k in 1..=ticks + rest {
        let now = u64::from(k) * support::MS;
        let (v, w) = if k <= ticks { (v, w) } else { ([0.0; 3], [0.0; 3]) };
        let c = OperatorCommand::new("t", k, now)
            .unwrap()
            .velocity(v, [0.0; 3], w);
        let inputs = TickInputs {
            commands: &[c],
            feedback: Some(&fb),
            last_compute_ns: 0,
        };
        tick.step(now, &inputs, &mut out);
        let rate = cdpr_model::Vector3::from(out.telemetry.sphere_rate_desired);
        target = exp_so3(&(rate * 1e-3)) * target;
        let sp = out.publish_setpoint.then_some(&out.setpoint);
        sim.step(now, 1e-3, sp, &mut fb);
    }
    assert_eq!(out.telemetry.safety_state(), Ok(SafetyState::Ok));
    // Telemetry says which law runs (the TUI shows it, `cdpr replay` infers it).
    let task = kind == cdpr_model::control::ControllerKind::Task;
    assert_eq!(out.telemetry.has(cdpr_msgs::Telemetry::TASK_CONTROL), task);
    assert!(out.telemetry.has(cdpr_msgs::Telemetry::COMPENSATION_ACTIVE));
    let pose = sim.plate_pose();
    let c_s = robot.wrist.params.center;
    let cmd = cdpr_model::Vector3::from(out.telemetry.commanded_position);
    let orientation = theta_e(&(sim.sphere_orientation() * (target * s0).transpose()));
    (cmd, pose.p + pose.r * c_s, orientation)
}

#[test]
fn the_task_law_drives_the_sphere_centre_and_orientation_in_the_core() {
    use cdpr_model::control::ControllerKind;
    let (v, w) = ([0.1, 0.05, 0.05], [0.3, -0.2, 0.5]);
    let c_s = support::robot().wrist.params.center;
    // The kinetostatic law commands the shaped position itself as the plate origin: the
    // operator's sphere-centre command is that plus c_s (same commands, same shaping).
    let (shaped, o2_kin, _) = drive_sphere(ControllerKind::Kinetostatic, v, w);
    let (_, o2_task, o_task) = drive_sphere(ControllerKind::Task, v, w);
    let x_cmd = shaped + c_s;
    let (c_task, c_kin) = ((o2_task - x_cmd).norm(), (o2_kin - x_cmd).norm());
    eprintln!(
        "sphere centre: task {:.3} mm, kinetostatic {:.3} mm; task orientation {:.4} deg",
        c_task * 1e3,
        c_kin * 1e3,
        o_task.to_degrees()
    );
    // The simulated drive has its noise and slip on: looser than the noise-free targets.
    assert!(c_task < 2e-3, "task: sphere centre off by {c_task} m");
    assert!(
        o_task < 0.5f64.to_radians(),
        "task: orientation off by {} deg",
        o_task.to_degrees()
    );
    assert!(c_kin > 2.0 * c_task, "kinetostatic {c_kin} m vs task {c_task} m");
}

#[test]
fn a_drive_without_setpoints_brakes_after_the_timeout() {
    // The core dies while the plate moves: the last setpoint carried feedforward rates that
    // the drive must not keep following.
    let robot = support::robot();
    let mut cfg = TickConfig::for_robot(&robot, 1000.0);
    cfg.home = cdpr_model::Vector3::new(2.0, 1.75, 1.6);
    let mut tick = CoreTick::new(&robot, cfg);
    let mut sim = SimDrive::new(
        &robot,
        &cdpr_model::sim::SimParams::default(),
        cfg.home,
        cfg.controller,
    )
    .unwrap();
    let mut fb = DriveFeedback::default();
    let mut out = TickOutputs::default();
    sim.step(0, 1e-3, None, &mut fb);
    let mut now = 0;
    for k in 1..=500u32 {
        now = u64::from(k) * support::MS;
        let c = OperatorCommand::new("t", k, now)
            .unwrap()
            .velocity([0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]);
        let inputs = TickInputs {
            commands: &[c],
            feedback: Some(&fb),
            last_compute_ns: 0,
        };
        tick.step(now, &inputs, &mut out);
        sim.step(now, 1e-3, out.publish_setpoint.then_some(&out.setpoint), &mut fb);
    }
    assert!(out.setpoint.enabled());
    // No more setpoints: after the timeout the winches hold still.
    let timeout_ms = cdpr_rt::drive::SETPOINT_TIMEOUT_NS / support::MS;
    for _ in 0..timeout_ms + 100 {
        now += support::MS;
        sim.step(now, 1e-3, None, &mut fb);
    }
    let q1 = fb.motor_positions;
    for _ in 0..200 {
        now += support::MS;
        sim.step(now, 1e-3, None, &mut fb);
    }
    let moved = (0..8)
        .map(|i| (fb.motor_positions[i] - q1[i]).abs())
        .fold(0.0, f64::max);
    // Encoder quantisation and servo noise only.
    assert!(moved < 1e-3, "the winches moved {moved} m without setpoints");
    assert!(
        fb.motor_rates.iter().all(|r| r.abs() < 1e-2),
        "{:?}",
        fb.motor_rates
    );
}
