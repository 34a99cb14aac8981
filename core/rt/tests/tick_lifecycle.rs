//! Issue 17, the core's own lifecycle from plain data: a core restarted beside a running
//! drive starts from where the winches are and holds (`restarted`) until a reset; a shutdown
//! is a controlled stop that ends braked; the workspace boundary is reached within the
//! acceleration limit; drive loss is declared at the first tick past the feedback timeout.

mod support;

use cdpr_msgs::{EventKind, Reason, SafetyState};
use support::{Rig, MS};

fn state(rig: &Rig) -> SafetyState {
    rig.out.telemetry.safety_state().unwrap()
}

fn has_event(rig: &Rig, kind: EventKind, reason: Reason) -> bool {
    rig.out
        .events()
        .iter()
        .any(|e| e.kind() == Ok(kind) && e.reason() == Ok(reason))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// One tick of shaped motion at full speed: the farthest any setpoint may step (m).
fn one_tick(rig: &Rig) -> f64 {
    rig.tick.config().shape.v_max * rig.tick.config().period_ns as f64 * 1e-9
}

/// A rig whose drive was left by a previous core away from home: driven 12 cm along x and
/// 8 cm along y, then that core dies (its last setpoint acknowledged by the drive).
fn drive_left_away_from_home() -> cdpr_msgs::DriveFeedback {
    let mut old = Rig::new();
    for _ in 0..700 {
        let c = old
            .command()
            .velocity([0.2, 0.13, 0.0], [0.0; 3], [0.0, 0.0, 0.5]);
        old.step(&[c]);
    }
    assert_eq!(state(&old), SafetyState::Ok);
    let mut fb = old.feedback;
    fb.motor_rates = [0.0; 8];
    fb
}

#[test]
fn a_core_restarted_beside_a_running_drive_holds_where_the_winches_are_until_a_reset() {
    let fb = drive_left_away_from_home();
    let mut rig = Rig::new();
    let home = rig.tick.config().home;
    rig.feedback = fb;
    let tick = one_tick(&rig);
    let mut first_estimate = None;
    // An operator still streams velocity at the new core: not obeyed.
    for k in 0..300 {
        rig.velocity([0.1, 0.0, 0.0]);
        let t = rig.out.telemetry;
        assert!(rig.out.publish_setpoint);
        let jump = max_diff(&rig.out.setpoint.motor_positions, &rig.feedback.motor_positions);
        assert!(
            jump <= tick,
            "tick {k}: the setpoint is {jump} m of cable from the measured motors"
        );
        assert!(rig.out.setpoint.enabled(), "it holds there, actively");
        assert_eq!(state(&rig), SafetyState::Restarted, "tick {k}");
        assert_eq!(t.reason(), Ok(Reason::CoreRestarted));
        if k == 0 {
            assert!(has_event(&rig, EventKind::SafetyChanged, Reason::CoreRestarted));
            let est = t.estimated_position;
            assert!(dist(&est, &[home.x, home.y, home.z]) > 0.1, "{est:?}");
            first_estimate = Some(est);
        }
        let est = first_estimate.unwrap();
        assert!(
            dist(&t.commanded_position, &est) <= tick,
            "tick {k}: commanded {:?}, measured {est:?}",
            t.commanded_position
        );
    }
    // Only an explicit reset clears it; motion then starts from there.
    let c = rig.command().reset();
    rig.step(&[c]);
    assert!(has_event(&rig, EventKind::Reset, Reason::None));
    assert_eq!(state(&rig), SafetyState::Stopped);
    let x0 = rig.out.telemetry.commanded_position[0];
    let mut q = rig.out.setpoint.motor_positions;
    for _ in 0..200 {
        rig.velocity([0.1, 0.0, 0.0]);
        let step = max_diff(&rig.out.setpoint.motor_positions, &q);
        assert!(step <= 2.0 * tick, "a cable steps {step} m in one tick");
        q = rig.out.setpoint.motor_positions;
    }
    assert_eq!(state(&rig), SafetyState::Ok);
    let x = rig.out.telemetry.commanded_position[0];
    assert!(x > x0 && x < x0 + 0.02, "moved from {x0} to {x}");
}

#[test]
fn a_drive_acknowledging_setpoints_of_another_core_means_a_restart_even_at_home() {
    let mut rig = Rig::new();
    rig.feedback.setpoint_sequence = 123_456;
    rig.velocity([0.1, 0.0, 0.0]);
    assert_eq!(state(&rig), SafetyState::Restarted);
    // A fresh drive at home is a fresh start.
    let mut rig = Rig::new();
    rig.velocity([0.1, 0.0, 0.0]);
    assert_ne!(state(&rig), SafetyState::Restarted);
}

#[test]
fn restarted_without_a_pose_estimate_brakes_and_refuses_a_reset() {
    let mut rig = Rig::new();
    // Motors no plate pose in the box explains: forward kinetostatics finds no pose there.
    rig.feedback.motor_positions = [50.0; 8];
    for _ in 0..20 {
        rig.velocity([0.1, 0.0, 0.0]);
        assert_eq!(state(&rig), SafetyState::Restarted);
        assert!(
            !rig.out.setpoint.enabled(),
            "nothing is commanded: the drive brakes"
        );
    }
    let c = rig.command().reset();
    rig.step(&[c]);
    assert!(has_event(&rig, EventKind::CommandRejected, Reason::CoreRestarted));
    assert_eq!(state(&rig), SafetyState::Restarted);
}

#[test]
fn shutdown_stops_within_the_limits_then_brakes_and_no_command_restarts_it() {
    let mut rig = Rig::new();
    for _ in 0..400 {
        rig.velocity([0.3, 0.0, 0.0]);
    }
    assert_eq!(state(&rig), SafetyState::Ok);
    rig.tick.shutdown();
    let a_max = rig.tick.config().shape.a_max;
    let dt = 1e-3;
    let mut p = [rig.out.telemetry.commanded_position[0]; 3];
    let mut ticks = 0;
    let mut saw_reason = false;
    while !rig.tick.braked() {
        rig.velocity([0.3, 0.0, 0.0]);
        saw_reason |= has_event(&rig, EventKind::SafetyChanged, Reason::Shutdown);
        p = [p[1], p[2], rig.out.telemetry.commanded_position[0]];
        let acc = (p[2] - 2.0 * p[1] + p[0]) / (dt * dt);
        assert!(ticks < 2 || acc.abs() <= a_max * (1.0 + 1e-6), "{acc} m/s²");
        ticks += 1;
        assert!(ticks < 1000, "never braked");
    }
    assert!(saw_reason);
    // 0.3 m/s at 1 m/s²: 300 ticks.
    assert!((295..=305).contains(&ticks), "{ticks} ticks");
    assert!(!rig.out.setpoint.enabled(), "at rest it brakes");
    let x = rig.out.telemetry.commanded_position[0];
    for _ in 0..50 {
        rig.velocity([0.3, 0.0, 0.0]);
        let c = rig.command().reset();
        rig.step(&[c]);
        assert!(!rig.out.setpoint.enabled());
    }
    assert_eq!(rig.out.telemetry.commanded_position[0], x);
}

#[test]
fn the_workspace_boundary_is_reached_within_the_acceleration_limit() {
    let mut rig = Rig::new();
    let a_max = rig.tick.config().shape.a_max;
    let dt = 1e-3;
    let mut z = [rig.out.telemetry.commanded_position[2]; 3];
    let mut clamped_at = None;
    let mut worst: f64 = 0.0;
    for k in 0..6000 {
        rig.velocity([0.0, 0.0, -0.5]);
        z = [z[1], z[2], rig.out.telemetry.commanded_position[2]];
        if k >= 2 {
            worst = worst.max(((z[2] - 2.0 * z[1] + z[0]) / (dt * dt)).abs());
        }
        if has_event(&rig, EventKind::SafetyChanged, Reason::WorkspaceClamp) {
            assert!(clamped_at.is_none(), "one clamp event per episode");
            clamped_at = Some(k);
        }
    }
    assert!(clamped_at.is_some(), "never reached the workspace boundary");
    assert!(worst <= a_max * (1.0 + 1e-6), "{worst} m/s² at the boundary");
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::WorkspaceClamp));
    // At rest at the boundary, and it holds there.
    let zs = z[2];
    for _ in 0..200 {
        rig.velocity([0.0, 0.0, -0.5]);
    }
    assert!((rig.out.telemetry.commanded_position[2] - zs).abs() < 1e-3);
    assert!(rig.out.telemetry.tension_margin.is_finite());
}

#[test]
fn drive_loss_is_declared_at_the_first_tick_past_the_feedback_timeout() {
    let mut rig = Rig::new();
    for _ in 0..50 {
        rig.velocity([0.1, 0.0, 0.0]);
    }
    let timeout = rig.tick.config().safety.feedback_timeout_ns;
    assert_eq!(timeout, 50 * MS, "the documented figure");
    let last = rig.now;
    rig.feedback_on = false;
    while state(&rig) != SafetyState::Fault {
        rig.velocity([0.1, 0.0, 0.0]);
        assert!(
            rig.now - last <= timeout + MS,
            "not declared by {} ns",
            rig.now - last
        );
    }
    assert_eq!(rig.now - last, timeout + MS, "one tick past the timeout");
    assert!(has_event(&rig, EventKind::SafetyChanged, Reason::FeedbackLost));
    assert!(!rig.out.publish_setpoint);
}
