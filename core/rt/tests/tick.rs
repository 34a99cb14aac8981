//! The tick from plain data: motion, watchdog, e-stop, rejection, workspace clamp.

mod support;

use cdpr_msgs::{EventKind, Reason, SafetyState, Telemetry};
use support::Rig;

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
    assert!(!rig.out.setpoint.enabled());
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
    let mut rig = Rig::new();
    let mut clamped = false;
    for _ in 0..20_000 {
        rig.velocity([0.0, 0.0, -0.5]);
        if has_event(&rig, EventKind::SafetyChanged, Reason::WorkspaceClamp) {
            clamped = true;
            break;
        }
    }
    assert!(clamped, "never reached the workspace boundary");
    assert_eq!(rig.out.telemetry.reason(), Ok(Reason::WorkspaceClamp));
    let z = rig.out.telemetry.commanded_position[2];
    for _ in 0..200 {
        rig.velocity([0.0, 0.0, -0.5]);
        // It may creep towards the boundary, never past the margin.
        assert!(!has_event(&rig, EventKind::SafetyChanged, Reason::WorkspaceClamp));
        assert_eq!(rig.out.telemetry.reason(), Ok(Reason::WorkspaceClamp));
    }
    assert!((rig.out.telemetry.commanded_position[2] - z).abs() < 1e-3);
    // Moving back in releases it.
    for _ in 0..1000 {
        rig.velocity([0.0, 0.0, 0.5]);
    }
    assert!(rig.out.telemetry.commanded_position[2] > z);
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
