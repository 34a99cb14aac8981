//! The tick from plain data: motion, watchdog, e-stop, rejection, workspace clamp.

mod support;

use cdpr_msgs::{EventKind, Reason, SafetyState, Telemetry};
use support::{Rig, MS};

fn state(rig: &Rig) -> SafetyState {
    rig.out.telemetry.safety_state().unwrap()
}

fn x(rig: &Rig) -> f64 {
    rig.out.telemetry.commanded_position[0]
}

fn has_event(rig: &Rig, kind: EventKind, reason: Reason) -> bool {
    rig.out
        .events()
        .iter()
        .any(|e| e.kind() == Ok(kind) && e.reason() == Ok(reason))
}

#[test]
fn starts_stopped_at_home_and_a_velocity_command_moves_the_setpoint() {
    let mut rig = Rig::new();
    rig.step(&[]);
    assert_eq!(state(&rig), SafetyState::Stopped);
    let x0 = x(&rig);
    assert!((x0 - 2.0).abs() < 1e-9, "home x {x0}");
    let q0 = rig.out.setpoint.motor_positions;
    for _ in 0..300 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    assert_eq!(state(&rig), SafetyState::Ok);
    assert!(rig.out.setpoint.enabled());
    let dx = x(&rig) - x0;
    // 0.1 m/s reached after 0.1 s at 1 m/s²: about 0.025 m in 0.3 s.
    assert!(dx > 0.02 && dx < 0.031, "moved {dx}");
    assert_ne!(rig.out.setpoint.motor_positions, q0);
    let t = &rig.out.telemetry;
    assert!(t.has(Telemetry::ESTIMATE_VALID));
    assert!(t.has(Telemetry::FEASIBLE));
    assert!(t.sphere_rate_measured().is_some());
    assert!((t.sphere_rate_desired[2] - 0.5).abs() < 1e-9);
    assert!(t.wheel_rates.iter().any(|w| w.abs() > 1e-3));
    // The estimate follows the command (a perfect drive).
    let est = t.estimated_position;
    let cmd = t.commanded_position;
    let err: f64 = (0..3).map(|i| (est[i] - cmd[i]).powi(2)).sum::<f64>().sqrt();
    assert!(err < 1e-3, "estimate off by {err} m");
}

#[test]
fn the_watchdog_stops_the_setpoint() {
    let mut rig = Rig::new();
    for _ in 0..300 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    let mut saw_timeout = false;
    let mut ticks = 0;
    while state(&rig) != SafetyState::Stopped {
        rig.step(&[]);
        saw_timeout |= has_event(&rig, EventKind::SafetyChanged, Reason::CommandTimeout);
        ticks += 1;
        assert!(ticks < 1000, "never stopped");
    }
    assert!(saw_timeout);
    // 200 ms of timeout, then 100 ms of braking from 0.1 m/s at 1 m/s².
    assert!((295..=310).contains(&ticks), "{ticks} ticks");
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::CommandTimeout));
    let x_stop = x(&rig);
    for _ in 0..100 {
        rig.step(&[]);
    }
    assert_eq!(x(&rig), x_stop);
}

#[test]
fn estop_latches_until_reset() {
    let mut rig = Rig::new();
    for _ in 0..100 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    let c = rig.command().estop();
    rig.step(&[c]);
    assert_eq!(state(&rig), SafetyState::EstopLatched);
    assert!(has_event(&rig, EventKind::EstopLatched, Reason::Estop));
    // A category 1 stop: decelerate at a_max (0.1 m/s: 100 ticks), then brake.
    let mut ramp = 0;
    let mut x_prev = x(&rig);
    while rig.out.setpoint.enabled() {
        rig.velocity([0.1, 0.0, 0.0]);
        assert_eq!(state(&rig), SafetyState::EstopLatched);
        assert!(x(&rig) >= x_prev, "the ramp never reverses");
        x_prev = x(&rig);
        ramp += 1;
        assert!(ramp <= 110, "still enabled {ramp} ticks after the e-stop");
    }
    assert!(
        ramp >= 90,
        "braked after {ramp} ticks, not at the end of the ramp"
    );
    assert!(
        rig.out.publish_setpoint,
        "the disabled setpoint reaches the drive"
    );
    let x_e = x(&rig);
    for _ in 0..100 {
        rig.velocity([0.1, 0.0, 0.0]);
        assert_eq!(state(&rig), SafetyState::EstopLatched);
        assert!(!rig.out.setpoint.enabled());
    }
    assert_eq!(x(&rig), x_e, "nothing moves while latched");
    let c = rig.command().reset();
    rig.step(&[c]);
    assert!(has_event(&rig, EventKind::Reset, Reason::None));
    assert_eq!(state(&rig), SafetyState::Stopped);
    for _ in 0..50 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    assert_eq!(state(&rig), SafetyState::Ok);
    assert!(x(&rig) > x_e);
}

#[test]
fn a_nan_command_is_rejected_naming_the_field_and_nothing_moves() {
    let mut rig = Rig::new();
    rig.step(&[]);
    let before = rig.out.setpoint.motor_positions;
    let x0 = x(&rig);
    for _ in 0..50 {
        let c = rig.command().velocity([0.1, f64::NAN, 0.0], [0.0; 3], [0.0; 3]);
        rig.step(&[c]);
        let e = rig
            .out
            .events()
            .iter()
            .find(|e| e.kind() == Ok(EventKind::CommandRejected))
            .expect("a rejection event");
        assert_eq!(e.field(), Some("plate_linear_velocity[1]"));
        assert_eq!(e.reason(), Ok(Reason::NonFiniteCommand));
        assert_eq!(e.source(), Some("test"));
        assert_eq!(state(&rig), SafetyState::Stopped);
    }
    assert_eq!(x(&rig), x0);
    assert_eq!(rig.out.setpoint.motor_positions, before);
    // Out of range too.
    let c = rig.command().velocity([5.0, 0.0, 0.0], [0.0; 3], [0.0; 3]);
    rig.step(&[c]);
    assert!(has_event(
        &rig,
        EventKind::CommandRejected,
        Reason::OutOfRangeCommand
    ));
    assert_eq!(x(&rig), x0);
}

#[test]
fn a_stale_sequence_is_refused() {
    let mut rig = Rig::new();
    let c = rig.command().velocity([0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]);
    rig.step(&[c]);
    rig.step(&[c]);
    assert!(has_event(&rig, EventKind::CommandRejected, Reason::StaleCommand));
}

#[test]
fn feedback_loss_stops_setpoints_until_feedback_and_reset() {
    let mut rig = Rig::new();
    for _ in 0..50 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    rig.feedback_on = false;
    let mut ticks = 0;
    while state(&rig) != SafetyState::Fault {
        rig.velocity([0.1, 0.0, 0.0]);
        ticks += 1;
        assert!(ticks < 200);
    }
    assert!(!rig.out.publish_setpoint);
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::FeedbackLost));
    rig.feedback_on = true;
    rig.velocity([0.1, 0.0, 0.0]);
    assert_eq!(state(&rig), SafetyState::Fault, "needs a reset");
    let c = rig.command().reset();
    rig.step(&[c]);
    assert_eq!(state(&rig), SafetyState::Stopped);
    rig.velocity([0.1, 0.0, 0.0]);
    assert_eq!(state(&rig), SafetyState::Ok);
}

#[test]
fn the_workspace_clamps_the_setpoint_and_says_so() {
    // the setpoint decelerates into the boundary within a_max (the old
    // code stopped it dead there: 11–45 m/s² measured, 250 m/s² here at 0.25 m/s).
    let mut rig = Rig::new();
    let a_max = rig.tick.config().shape.a_max;
    let dt = 1e-3;
    rig.step(&[]);
    let mut z = [rig.out.telemetry.commanded_position[2]; 3];
    let mut accel_max = 0.0f64;
    let mut track = |rig: &Rig| {
        z = [z[1], z[2], rig.out.telemetry.commanded_position[2]];
        accel_max = accel_max.max(((z[2] - 2.0 * z[1] + z[0]) / (dt * dt)).abs());
    };
    let mut clamped = false;
    for _ in 0..20_000 {
        rig.velocity([0.0, 0.0, -0.5]);
        track(&rig);
        if has_event(&rig, EventKind::SafetyChanged, Reason::WorkspaceClamp) {
            clamped = true;
            break;
        }
    }
    assert!(clamped, "never reached the workspace boundary");
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::WorkspaceClamp));
    // Braking, then approaching the boundary ever slower (the stop point stays inside):
    // give it 3 s to get there.
    for _ in 0..3000 {
        rig.velocity([0.0, 0.0, -0.5]);
        track(&rig);
        assert!(!has_event(&rig, EventKind::SafetyChanged, Reason::WorkspaceClamp));
    }
    let z_rest = rig.out.telemetry.commanded_position[2];
    for _ in 0..200 {
        rig.velocity([0.0, 0.0, -0.5]);
        track(&rig);
        // It may creep towards the boundary, never past the margin.
        assert!(!has_event(&rig, EventKind::SafetyChanged, Reason::WorkspaceClamp));
        assert_eq!(rig.out.telemetry.reason(), Ok(Reason::WorkspaceClamp));
    }
    let z_end = rig.out.telemetry.commanded_position[2];
    assert!((z_end - z_rest).abs() < 1e-3, "crept {} m", z_end - z_rest);
    // Trapezoidal integration: the second difference of a ramp within a_max is within it.
    assert!(
        accel_max <= a_max * (1.0 + 1e-6),
        "acceleration {accel_max} m/s² > {a_max}"
    );
    // Moving back in releases it.
    for _ in 0..1000 {
        rig.velocity([0.0, 0.0, 0.5]);
    }
    assert!(rig.out.telemetry.commanded_position[2] > z_end);
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::None));
}

#[test]
fn before_the_first_feedback_it_waits_without_latching_a_fault() {
    let mut rig = Rig::new();
    rig.feedback_on = false;
    for _ in 0..100 {
        rig.velocity([0.1, 0.0, 0.0]);
        assert_eq!(state(&rig), SafetyState::Stopped);
        assert_eq!(rig.out.telemetry.reason(), Ok(Reason::FeedbackLost));
        assert!(rig.out.publish_setpoint && !rig.out.setpoint.enabled());
    }
    // The drive comes up: no reset needed.
    rig.feedback_on = true;
    for _ in 0..20 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    assert_eq!(state(&rig), SafetyState::Ok);
    assert!(rig.out.setpoint.enabled());
}

#[test]
fn loop_statistics_cover_a_window_of_ticks() {
    let mut rig = Rig::new();
    for _ in 0..10 {
        rig.step(&[]);
    }
    let t = &rig.out.telemetry;
    assert_eq!((t.period_ns, t.jitter_ns, t.compute_ns), (MS, 0, 0));
    // One late tick that also reports a long compute time.
    rig.period_ns = MS + MS / 2;
    rig.compute_ns = 300_000;
    rig.step(&[]);
    rig.period_ns = MS;
    rig.compute_ns = 20_000;
    // The window keeps the worst tick, not just the last one.
    for _ in 0..(cdpr_rt::tick::STATS_WINDOW - 1) {
        rig.step(&[]);
        let t = &rig.out.telemetry;
        assert_eq!(t.jitter_ns, MS / 2);
        assert_eq!(t.compute_ns, 300_000);
        assert!(t.period_ns > MS && t.period_ns < MS + MS / 2);
    }
    rig.step(&[]);
    let t = &rig.out.telemetry;
    assert_eq!((t.period_ns, t.jitter_ns, t.compute_ns), (MS, 0, 20_000));
    assert_eq!(t.overruns, 0);
    rig.compute_ns = 2 * MS;
    rig.step(&[]);
    rig.step(&[]);
    assert_eq!(rig.out.telemetry.overruns, 2);
}

#[test]
fn a_drive_fault_code_is_reported_as_drive_fault() {
    let mut rig = Rig::new();
    for _ in 0..50 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    rig.feedback.fault = 7;
    rig.velocity([0.1, 0.0, 0.0]);
    assert!(has_event(&rig, EventKind::SafetyChanged, Reason::DriveFault));
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::DriveFault));
    for _ in 0..100 {
        rig.velocity([0.1, 0.0, 0.0]);
        assert_eq!(rig.out.telemetry.reason(), Ok(Reason::DriveFault));
    }
    // Its feedback is not used: the drive counts as lost.
    assert_eq!(state(&rig), SafetyState::Fault);
    assert!(!rig.out.publish_setpoint);
    rig.feedback.fault = 0;
    rig.step(&[]);
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::FeedbackLost));
}

#[test]
fn tilt_measured_is_the_inclination_estimated_from_the_measured_motors() {
    let mut rig = Rig::new();
    for _ in 0..200 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    let t = &rig.out.telemetry;
    let tilt = t.tilt_measured().expect("tilt measured");
    assert!(tilt.is_finite());
    assert_eq!(tilt, t.theta_e);
    // A perfect drive: measured and predicted agree.
    assert!(
        (tilt - t.tilt_predicted).abs() < 1e-3,
        "{tilt} vs {}",
        t.tilt_predicted
    );
}

#[test]
fn after_a_drive_restart_and_reset_the_setpoint_resyncs_to_the_estimate() {
    let mut rig = Rig::new();
    rig.step(&[]);
    let home = rig.out.telemetry.commanded_position;
    let q_home = rig.tick.home_motor_positions();
    for _ in 0..300 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    assert!(x(&rig) - home[0] > 0.02);
    // The drive dies...
    rig.feedback_on = false;
    while state(&rig) != SafetyState::Fault {
        rig.step(&[]);
    }
    // ...and restarts at home (as `cdpr sim` does).
    rig.feedback.motor_positions = q_home;
    rig.feedback.motor_rates = [0.0; 8];
    rig.feedback_on = true;
    rig.step(&[]);
    let c = rig.command().reset();
    rig.step(&[c]);
    assert_eq!(state(&rig), SafetyState::Stopped);
    let t = &rig.out.telemetry;
    for (c, h) in t.commanded_position.iter().zip(&home) {
        assert!((c - h).abs() < 1e-4, "{:?}", t.commanded_position);
    }
    let jump = (0..8)
        .map(|i| (rig.out.setpoint.motor_positions[i] - q_home[i]).abs())
        .fold(0.0, f64::max);
    assert!(jump < 1e-4, "the setpoint jumps by {jump} m");
    // And it moves on from there.
    for _ in 0..50 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    assert_eq!(state(&rig), SafetyState::Ok);
    assert!(x(&rig) > home[0] && x(&rig) < home[0] + 0.01);
}

#[test]
fn a_trajectory_command_plays_a_loaded_trajectory_and_unknown_ids_are_rejected() {
    let traj = support::move_trajectory();
    let mut rig = Rig::with_trajectories(vec![("move".to_string(), traj.clone())]);
    rig.step(&[]);
    let c = rig.command().trajectory("nope").unwrap();
    rig.step(&[c]);
    assert!(has_event(
        &rig,
        EventKind::CommandRejected,
        Reason::UnknownTrajectory
    ));
    assert_eq!(state(&rig), SafetyState::Stopped);

    let mut started = None;
    let mut finished = None;
    for k in 0..2000 {
        let c = rig.command().trajectory("move").unwrap();
        rig.step(&[c]);
        if has_event(&rig, EventKind::TrajectoryStarted, Reason::None) {
            started = Some((k, rig.now));
            assert!((x(&rig) - 2.02).abs() < 1e-9);
        }
        let done = has_event(&rig, EventKind::TrajectoryFinished, Reason::None);
        if let Some((_, t0)) = started {
            // The setpoint is the trajectory's sample since the start.
            let sp = traj.sample((rig.now - t0) as f64 * 1e-9);
            assert!((x(&rig) - sp.plate_position.x).abs() < 1e-9);
            assert_eq!(rig.out.telemetry.mode(), Ok(cdpr_msgs::CommandMode::Trajectory));
        }
        if done {
            finished = Some(k);
            break;
        }
    }
    let (k0, _) = started.expect("the trajectory started");
    let k1 = finished.expect("the trajectory finished");
    assert!((495..=505).contains(&(k1 - k0)), "played {} ticks", k1 - k0);
    assert!((x(&rig) - 2.07).abs() < 1e-9);
    assert_eq!(state(&rig), SafetyState::Ok);
    assert!(rig.out.setpoint.enabled());
    // The same command again holds the end; it does not restart the playback.
    for _ in 0..300 {
        let c = rig.command().trajectory("move").unwrap();
        rig.step(&[c]);
        assert!(!has_event(&rig, EventKind::TrajectoryStarted, Reason::None));
        assert!((x(&rig) - 2.07).abs() < 1e-9);
        assert_eq!(state(&rig), SafetyState::Ok);
    }
    // Another mode ends it.
    rig.velocity([-0.1, 0.0, 0.0]);
    assert_eq!(rig.out.telemetry.mode(), Ok(cdpr_msgs::CommandMode::Velocity));
}

#[test]
fn a_core_started_against_a_drive_elsewhere_latches_restarted_and_resets_without_a_jump() {
    // the drive is 10 cm from this core's home (a previous core moved it).
    let mut rig = Rig::new();
    let robot = support::robot();
    let mut cfg = cdpr_rt::TickConfig::for_robot(&robot, 1000.0);
    cfg.home = cdpr_model::Vector3::new(2.1, 1.75, 1.6);
    rig.feedback.motor_positions = cdpr_rt::CoreTick::new(&robot, cfg).home_motor_positions();
    let there = rig.feedback.motor_positions;
    for _ in 0..50 {
        rig.velocity([0.1, 0.0, 0.0]);
        assert_eq!(state(&rig), SafetyState::Restarted);
        assert_eq!(rig.out.telemetry.reason(), Ok(Reason::CoreRestarted));
        // Held where the winches are, brake on; the operator's stream is refused.
        assert!(!rig.out.setpoint.enabled());
        assert_eq!(rig.out.setpoint.motor_positions, there);
        assert!(has_event(&rig, EventKind::CommandRejected, Reason::CoreRestarted));
    }
    assert!((x(&rig) - 2.1).abs() < 1e-3, "commanded x {}", x(&rig));
    assert!((rig.out.telemetry.estimated_position[0] - 2.1).abs() < 1e-3);
    let c = rig.command().reset();
    rig.step(&[c]);
    assert_eq!(state(&rig), SafetyState::Stopped);
    assert!(has_event(&rig, EventKind::Reset, Reason::None));
    // The first enabled setpoints start at the measured state (bumpless transfer).
    for k in 0..300 {
        let before = rig.feedback.motor_positions;
        rig.velocity([-0.1, 0.0, 0.0]);
        assert!(rig.out.setpoint.enabled());
        let step = (0..8)
            .map(|i| (rig.out.setpoint.motor_positions[i] - before[i]).abs())
            .fold(0.0, f64::max);
        // 0.1 m/s and the 0.02 m/s transfer: a fraction of a millimetre per tick.
        assert!(step < 5e-4, "tick {k}: setpoint {step} m from the measured state");
    }
    assert_eq!(state(&rig), SafetyState::Ok);
    assert!(x(&rig) < 2.1 - 0.01);
}

#[test]
fn a_shutdown_stops_at_the_limits_then_brakes() {
    let mut rig = Rig::new();
    for _ in 0..300 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    rig.tick.begin_shutdown();
    rig.velocity([0.1, 0.0, 0.0]);
    assert!(has_event(&rig, EventKind::SafetyChanged, Reason::Shutdown));
    let mut ticks = 1;
    while !rig.tick.at_rest() {
        rig.velocity([0.1, 0.0, 0.0]);
        assert!(has_event(&rig, EventKind::CommandRejected, Reason::Shutdown));
        ticks += 1;
        assert!(ticks < 1000, "never came to rest");
    }
    // 0.1 m/s at 1 m/s²: 100 ticks.
    assert!((95..=105).contains(&ticks), "{ticks} ticks");
    rig.tick.brake(rig.now, &mut rig.out);
    assert!(rig.out.publish_setpoint && !rig.out.setpoint.enabled());
    // Held where the winches were last measured (the rig's drive is one tick ahead).
    let held = (0..8)
        .map(|i| (rig.out.setpoint.motor_positions[i] - rig.feedback.motor_positions[i]).abs())
        .fold(0.0, f64::max);
    assert!(held < 1e-5, "brake setpoint {held} m from the measured positions");
    assert!(has_event(&rig, EventKind::SafetyChanged, Reason::Shutdown));
}
