//! a core killed (SIGKILL) while an operator streams velocity, and
//! restarted beside the still-running simulated drive, must not move the robot — not back to
//! its home (the old code pulled the plate 0.46 m there), not on the operator's stream —
//! until the operator resets; after the reset it moves from where the plate is, without a
//! jump. A core asked to stop (SIGTERM) brings the robot to rest and brakes.
//!
//! `cdpr sim` and `cdpr core` are separate processes on their own iceoryx2 prefix; the
//! operator publishes commands on iceoryx2 (the bridge adds nothing to what is tested here)
//! and the drive's ground truth says what the plate really did. Bounded waits; no timing
//! asserts.

mod support;

use cdpr_rt::ipc::{node, ClientPorts};
use cdpr_rt::msgs::{EventKind, OperatorCommand, Reason, SafetyState, ServiceNames, Telemetry, Truth};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use support::operator::until;
use support::truth::{read_truth, Log};
use support::{lifting_loops, spawn_lifting_loops, temp_dir, TIMEOUT};

const ROBOT: &str = "lifting-loops";

fn newest_truth(log: &Log) -> [f64; 3] {
    log.lock().unwrap().last().expect("truth").1.plate_position
}

/// Whether the drive brakes now (ground truth).
fn braked(log: &Log) -> bool {
    log.lock().unwrap().last().expect("truth").1.has(Truth::BRAKED)
}

/// Largest distance of the true plate position from `p` over the samples after `from`.
fn max_departure(log: &Log, from: Instant, p: [f64; 3]) -> f64 {
    log.lock()
        .unwrap()
        .iter()
        .filter(|(t, _)| *t >= from)
        .map(|(_, s)| dist(s.plate_position, p))
        .fold(0.0, f64::max)
}

/// Largest step of the true plate position between successive samples after `from`.
fn max_step(log: &Log, from: Instant) -> f64 {
    let log = log.lock().unwrap();
    let w: Vec<[f64; 3]> = log
        .iter()
        .filter(|(t, _)| *t >= from)
        .map(|(_, s)| s.plate_position)
        .collect();
    w.windows(2).map(|p| dist(p[0], p[1])).fold(0.0, f64::max)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn a_restarted_core_holds_where_the_plate_is_until_reset_and_a_stopped_core_brakes() {
    let dir = temp_dir("core-restart");
    let config = cdpr_testing::isolated_config("core-restart").unwrap();
    let prefix = config.global.prefix.to_string();
    let _sim = spawn_lifting_loops("sim", "sim", &prefix, &dir);
    let core = spawn_lifting_loops("core", "core", &prefix, &dir);
    let node = node("operator", &config).unwrap();
    let client = ClientPorts::open(&node, &ServiceNames::new(ROBOT).unwrap()).unwrap();
    let log: Log = Arc::default();
    let stop = Arc::new(AtomicBool::new(false));
    let reader = read_truth(prefix.clone(), ROBOT, log.clone(), stop.clone());

    let mut seq = 0u32;
    let mut next = move |f: &dyn Fn(OperatorCommand) -> OperatorCommand| {
        seq += 1;
        f(OperatorCommand::new("op", seq, 0).unwrap())
    };
    let plus_x = |c: OperatorCommand| c.velocity([0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]);
    let t0 = until(
        &client,
        || None,
        "a pose estimate",
        |t| t.has(Telemetry::ESTIMATE_VALID) && t.safety_state() == Ok(SafetyState::Stopped),
    );
    let x0 = t0.estimated_position[0];
    until(
        &client,
        || Some(next(&plus_x)),
        "the plate 15 cm away from home",
        |t| t.estimated_position[0] - x0 > 0.15,
    );

    // SIGKILL mid-stream; the operator keeps streaming throughout.
    core.signal("KILL");
    let killed = Instant::now();
    std::thread::sleep(Duration::from_millis(300));
    // Without setpoints the drive brakes (its setpoint timeout), where the plate is.
    assert!(
        braked(&log),
        "the drive still follows the dead core's last setpoint"
    );
    let p_kill = newest_truth(&log);
    let mut core = spawn_lifting_loops("core2", "core", &prefix, &dir);
    let t = until(
        &client,
        || Some(next(&plus_x)),
        "the restarted core's latch",
        |t| t.safety_state() == Ok(SafetyState::Restarted),
    );
    assert_eq!(t.reason(), Ok(Reason::CoreRestarted));
    // A second of the operator's stream: refused, announced, and nothing moves.
    let mut rejected = false;
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(1) {
        client.send_command(&next(&plus_x)).unwrap();
        while let Some(e) = client.receive_event().unwrap() {
            rejected |= e.kind() == Ok(EventKind::CommandRejected) && e.reason() == Ok(Reason::CoreRestarted);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(rejected, "no command_rejected event with reason core_restarted");
    let t = until(&client, || None, "telemetry", |_| true);
    assert_eq!(t.safety_state(), Ok(SafetyState::Restarted));
    assert!(
        braked(&log),
        "the drive is not braked while the core holds after a restart"
    );
    let departed = max_departure(&log, killed + Duration::from_millis(300), p_kill);
    assert!(
        departed < 0.005,
        "the plate moved {departed} m after the restart (was at {p_kill:?})"
    );
    // The restarted core reports where the plate is, not its home.
    assert!(
        dist(t.estimated_position, p_kill) < 0.01 && dist(t.commanded_position, p_kill) < 0.01,
        "estimated {:?} commanded {:?}, plate at {p_kill:?}",
        t.estimated_position,
        t.commanded_position
    );

    // The reset: stopped, re-synced where the plate is; then it moves, without a jump.
    let reset_at = Instant::now();
    client.send_command(&next(&|c| c.reset())).unwrap();
    let t = until(
        &client,
        || None,
        "the reset",
        |t| t.safety_state() == Ok(SafetyState::Stopped),
    );
    assert!(
        dist(t.commanded_position, p_kill) < 0.01,
        "{:?}",
        t.commanded_position
    );
    let minus_x = |c: OperatorCommand| c.velocity([-0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]);
    until(
        &client,
        || Some(next(&minus_x)),
        "motion after the reset",
        |t| t.safety_state() == Ok(SafetyState::Ok) && p_kill[0] - t.estimated_position[0] > 0.05,
    );
    // At 0.1 m/s the plate moves 0.1 mm per 1 ms sample; a jump would be centimetres.
    let step = max_step(&log, reset_at);
    assert!(
        step < 0.003,
        "the plate jumped {step} m between truth samples after the reset"
    );

    // SIGTERM while moving: a controlled stop, then the brake; the plate comes to rest.
    let moving = until(
        &client,
        || Some(next(&minus_x)),
        "the plate 8 cm back",
        |t| p_kill[0] - t.estimated_position[0] > 0.08,
    );
    assert_eq!(moving.safety_state(), Ok(SafetyState::Ok));
    assert!(core.stop("TERM"), "the core did not exit cleanly on SIGTERM");
    assert!(core.log().contains("brake applied"), "{}", core.log());
    std::thread::sleep(Duration::from_millis(300));
    assert!(braked(&log), "the drive is not braked after the core stopped");
    let rest = newest_truth(&log);
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        dist(newest_truth(&log), rest) < 1e-3,
        "the plate still moves after the brake"
    );

    stop.store(true, Ordering::Relaxed);
    reader.join().unwrap();
}

/// Live: an operator flooding a velocity into the workspace boundary.
/// The old code stopped the setpoint dead there (11–45 m/s² measured against a_max =
/// 1 m/s²); now it decelerates into it. Accelerations from finite differences of the
/// commanded position over the telemetry samples received (a few ms apart; exact for the
/// shaper's piecewise-quadratic positions).
#[test]
fn the_live_setpoint_decelerates_into_the_workspace_boundary_within_a_max() {
    let dir = temp_dir("clamp-live");
    let config = cdpr_testing::isolated_config("clamp-live").unwrap();
    let prefix = config.global.prefix.to_string();
    let _sim = spawn_lifting_loops("sim", "sim", &prefix, &dir);
    let _core = spawn_lifting_loops("core", "core", &prefix, &dir);
    let node = node("operator", &config).unwrap();
    let client = ClientPorts::open(&node, &ServiceNames::new(ROBOT).unwrap()).unwrap();
    until(
        &client,
        || None,
        "a pose estimate",
        |t| t.has(Telemetry::ESTIMATE_VALID) && t.safety_state() == Ok(SafetyState::Stopped),
    );
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let mut tel = None;
    let mut last_seq = None;
    let mut clamped_at: Option<Instant> = None;
    let start = Instant::now();
    for seq in 1u32.. {
        let c = OperatorCommand::new("op", seq, 0)
            .unwrap()
            .velocity([0.0, 0.0, -0.5], [0.0; 3], [0.0; 3]);
        client.send_command(&c).unwrap();
        client.receive_telemetry(&mut tel).unwrap();
        if let Some(t) = tel.filter(|t| Some(t.sequence) != last_seq) {
            last_seq = Some(t.sequence);
            samples.push((t.timestamp_ns as f64 * 1e-9, t.commanded_position[2]));
            if t.reason() == Ok(Reason::WorkspaceClamp) {
                clamped_at.get_or_insert_with(Instant::now);
            }
        }
        if clamped_at.is_some_and(|c| c.elapsed() > Duration::from_secs(1)) {
            break;
        }
        assert!(start.elapsed() < TIMEOUT, "never reached the boundary");
        std::thread::sleep(Duration::from_millis(2));
    }
    let z = |k: usize| samples[k].1;
    let travelled = z(0) - z(samples.len() - 1);
    assert!(travelled > 0.1, "moved only {travelled} m");
    let robot = cdpr_model::Robot::load(&lifting_loops()).unwrap();
    let a_max = cdpr_rt::TickConfig::for_robot(&robot, 1000.0).shape.a_max;
    let mut worst = 0.0f64;
    for w in samples.windows(3) {
        let ((t0, z0), (t1, z1), (t2, z2)) = (w[0], w[1], w[2]);
        let a = 2.0 * ((z2 - z1) / (t2 - t1) - (z1 - z0) / (t1 - t0)) / (t2 - t0);
        worst = worst.max(a.abs());
    }
    assert!(
        worst <= a_max * 1.05,
        "acceleration {worst} m/s² against a_max {a_max}"
    );
}
