//! `cdpr core` and `cdpr sim` as separate processes on their own iceoryx2 prefix: a velocity
//! command published by this test moves the simulated plate (seen in telemetry), stopping
//! the commands triggers the watchdog stop, and both processes exit cleanly on SIGINT.
//! Bounded waits with generous timeouts; no timing asserts.

mod support;

use cdpr_rt::ipc::{node, ClientPorts};
use cdpr_rt::msgs::{OperatorCommand, Reason, SafetyState, ServiceNames, Telemetry};
use cdpr_testing::isolated_config;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use support::operator::until;
use support::TIMEOUT;

/// Kills the child if the test fails before it is stopped.
struct Proc(Option<Child>);

impl Proc {
    fn spawn(sub: &str, prefix: &str) -> Self {
        Self::spawn_with(sub, prefix, &[])
    }

    fn spawn_with(sub: &str, prefix: &str, extra: &[&str]) -> Self {
        let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/lifting-loops.toml");
        let child = Command::new(env!("CARGO_BIN_EXE_cdpr"))
            .arg(sub)
            .arg("--config")
            .arg(&config)
            .args(["--home", "2,1.75,1.6", "--iceoryx-prefix", prefix])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn cdpr");
        Self(Some(child))
    }

    /// SIGINT, then wait (bounded) for a clean exit; returns stderr.
    fn interrupt(&mut self) -> String {
        let mut child = self.0.take().unwrap();
        let ok = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
        let start = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                let mut err = String::new();
                use std::io::Read;
                child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
                assert!(status.success(), "exit {status}: {err}");
                return err;
            }
            assert!(start.elapsed() < TIMEOUT, "no exit after SIGINT");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Proc {
    /// Kills the child if still running and shows its log (printed only when a test fails).
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let status = c.try_wait();
            let _ = c.kill();
            let _ = c.wait();
            let mut err = String::new();
            if let Some(mut e) = c.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            eprintln!("child {} (status before kill: {status:?}) stderr:\n{err}", c.id());
        }
    }
}

#[test]
fn a_velocity_command_moves_the_simulated_plate_and_the_watchdog_stops_it() {
    let config = isolated_config("coresim").unwrap();
    let prefix = config.global.prefix.to_string();
    let mut sim = Proc::spawn("sim", &prefix);
    let mut core = Proc::spawn("core", &prefix);

    let node = node("test", &config).unwrap();
    let names = ServiceNames::new("lifting-loops").unwrap();
    let client = ClientPorts::open(&node, &names).unwrap();

    let t0 = until(
        &client,
        || None,
        "a pose estimate",
        |t| t.has(Telemetry::ESTIMATE_VALID) && t.safety_state() == Ok(SafetyState::Stopped),
    );
    let x0 = t0.estimated_position[0];

    let mut seq = 0u32;
    let mut velocity = || {
        seq += 1;
        Some(OperatorCommand::new("test", seq, 0).unwrap().velocity(
            [0.1, 0.0, 0.0],
            [0.0; 3],
            [0.0, 0.0, 0.5],
        ))
    };
    let t = until(&client, &mut velocity, "the plate to move 3 cm", |t| {
        t.estimated_position[0] - x0 > 0.03
    });
    assert_eq!(t.safety_state(), Ok(SafetyState::Ok));
    assert!(t.sphere_rate_measured().is_some());

    // No more commands: the watchdog brings it to a stop.
    let t = until(
        &client,
        || None,
        "the watchdog stop",
        |t| t.safety_state() == Ok(SafetyState::Stopped),
    );
    assert_eq!(t.reason(), Ok(Reason::CommandTimeout));

    core.interrupt();
    sim.interrupt();
}

/// Reads events until one satisfies `f` (bounded).
fn event_until(client: &ClientPorts, what: &str, mut f: impl FnMut(&cdpr_rt::msgs::Event) -> bool) {
    let start = Instant::now();
    loop {
        while let Some(e) = client.receive_event().unwrap() {
            if f(&e) {
                return;
            }
        }
        assert!(start.elapsed() < TIMEOUT, "timed out waiting for event: {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn estop_latches_nan_is_rejected_and_a_restarted_sim_resumes_after_reset() {
    use cdpr_rt::msgs::EventKind;
    let config = isolated_config("coresim2").unwrap();
    let prefix = config.global.prefix.to_string();
    // Core first this time: it waits for the drive without latching a fault.
    let mut core = Proc::spawn("core", &prefix);
    std::thread::sleep(Duration::from_millis(200));
    let mut sim = Proc::spawn("sim", &prefix);
    let node = node("test", &config).unwrap();
    let names = ServiceNames::new("lifting-loops").unwrap();
    let client = ClientPorts::open(&node, &names).unwrap();
    let mut seq = 0u32;
    let mut next = |f: &dyn Fn(OperatorCommand) -> OperatorCommand| {
        seq += 1;
        f(OperatorCommand::new("test", seq, 0).unwrap())
    };
    let moving = |c: OperatorCommand| c.velocity([0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]);

    let t0 = until(
        &client,
        || None,
        "a pose estimate",
        |t| t.has(Telemetry::ESTIMATE_VALID),
    );
    let x0 = t0.commanded_position[0];

    // NaN: rejected with an event naming the field; nothing moves.
    for _ in 0..20 {
        let c = next(&|c| c.velocity([0.1, f64::NAN, 0.0], [0.0; 3], [0.0; 3]));
        client.send_command(&c).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    event_until(&client, "NaN rejection", |e| {
        e.kind() == Ok(EventKind::CommandRejected)
            && e.field() == Some("plate_linear_velocity[1]")
            && e.reason() == Ok(Reason::NonFiniteCommand)
    });
    let t = until(&client, || None, "telemetry", |_| true);
    assert_eq!(t.commanded_position[0], x0);
    assert_eq!(t.safety_state(), Ok(SafetyState::Stopped));

    // Move, then e-stop: latched; commands do not clear it.
    until(
        &client,
        || Some(next(&moving)),
        "motion",
        |t| t.commanded_position[0] - x0 > 0.01,
    );
    client.send_command(&next(&|c| c.estop())).unwrap();
    let t = until(
        &client,
        || Some(next(&moving)),
        "e-stop",
        |t| t.safety_state() == Ok(SafetyState::EstopLatched),
    );
    // A category 1 stop: the setpoint ramps to rest (0.1 m/s at 1 m/s²: 5 mm, 0.1 s),
    // then holds; keep streaming through the ramp.
    let _ = t;
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(500) {
        client.send_command(&next(&moving)).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let t = until(&client, || None, "telemetry", |_| true);
    let x_e = t.commanded_position[0];
    for _ in 0..50 {
        client.send_command(&next(&moving)).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let t = until(&client, || None, "telemetry", |_| true);
    assert_eq!(t.safety_state(), Ok(SafetyState::EstopLatched));
    assert_eq!(t.commanded_position[0], x_e);
    event_until(&client, "e-stop event", |e| {
        e.kind() == Ok(EventKind::EstopLatched)
    });
    client.send_command(&next(&|c| c.reset())).unwrap();
    until(
        &client,
        || None,
        "reset",
        |t| t.safety_state() == Ok(SafetyState::Stopped),
    );

    // Kill the sim: feedback lost, a fault.
    drop(sim);
    until(
        &client,
        || Some(next(&moving)),
        "feedback loss",
        |t| t.safety_state() == Ok(SafetyState::Fault) && t.reason() == Ok(Reason::FeedbackLost),
    );
    // Restart it: still a fault until reset; then commands move again.
    sim = Proc::spawn("sim", &prefix);
    let t1 = until(
        &client,
        || None,
        "fresh feedback",
        |t| t.safety_state() == Ok(SafetyState::Fault),
    );
    let mut last_fb = t1.feedback_sequence;
    until(
        &client,
        || None,
        "feedback flowing",
        |t| {
            let fresh = t.feedback_sequence != last_fb;
            last_fb = t.feedback_sequence;
            fresh
        },
    );
    client.send_command(&next(&|c| c.reset())).unwrap();
    let t = until(
        &client,
        || None,
        "reset after restart",
        |t| t.safety_state() == Ok(SafetyState::Stopped),
    );
    let x_r = t.commanded_position[0];
    // Re-synced to the restarted plate (at home), not where the setpoint was.
    assert!(
        (x_r - 2.0).abs() < 2e-3,
        "setpoint at x = {x_r} after the restart"
    );
    until(
        &client,
        || Some(next(&moving)),
        "motion after restart",
        |t| t.safety_state() == Ok(SafetyState::Ok) && t.commanded_position[0] - x_r > 0.01,
    );

    core.interrupt();
    sim.interrupt();
}

#[test]
fn a_trajectory_command_plays_a_trajectory_from_the_directory_with_rt_requested() {
    use cdpr_rt::msgs::EventKind;
    let dir = std::env::temp_dir().join(format!("cdpr-core-sim-traj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("move.toml"),
        "[start]\nplate_position = [2.02, 1.75, 1.6]\n\n[[segments]]\nduration = 0.5\n\
         plate_position = [2.07, 1.75, 1.6]\nsphere = \"still\"\n",
    )
    .unwrap();
    let config = isolated_config("coresim3").unwrap();
    let prefix = config.global.prefix.to_string();
    let mut sim = Proc::spawn("sim", &prefix);
    // --rt may be refused here (no privileges): warnings, and the loop runs anyway.
    let mut core = Proc::spawn_with(
        "core",
        &prefix,
        &["--trajectories", dir.to_str().unwrap(), "--rt", "--cpu", "0"],
    );
    let node = node("test", &config).unwrap();
    let names = ServiceNames::new("lifting-loops").unwrap();
    let client = ClientPorts::open(&node, &names).unwrap();
    until(
        &client,
        || None,
        "a pose estimate",
        |t| t.has(Telemetry::ESTIMATE_VALID) && t.safety_state() == Ok(SafetyState::Stopped),
    );
    let mut seq = 0u32;
    let mut play = |name: &'static str| {
        seq += 1;
        Some(
            OperatorCommand::new("test", seq, 0)
                .unwrap()
                .trajectory(name)
                .unwrap(),
        )
    };
    client.send_command(&play("nope").unwrap()).unwrap();
    event_until(&client, "unknown trajectory rejection", |e| {
        e.kind() == Ok(EventKind::CommandRejected) && e.reason() == Ok(Reason::UnknownTrajectory)
    });
    // Repeating the command feeds the watchdog; playback neither restarts nor stops.
    let t = until(
        &client,
        || play("move"),
        "the trajectory to end",
        |t| t.commanded_position[0] > 2.07 - 1e-9,
    );
    assert_eq!(t.mode(), Ok(cdpr_rt::msgs::CommandMode::Trajectory));
    event_until(&client, "trajectory started", |e| {
        e.kind() == Ok(EventKind::TrajectoryStarted)
    });
    event_until(&client, "trajectory finished", |e| {
        e.kind() == Ok(EventKind::TrajectoryFinished) && e.reason() == Ok(Reason::None)
    });
    // The simulated plate followed.
    let t = until(
        &client,
        || play("move"),
        "the plate to settle",
        |t| (t.estimated_position[0] - 2.07).abs() < 2e-3,
    );
    assert_eq!(t.safety_state(), Ok(SafetyState::Ok));
    core.interrupt();
    sim.interrupt();
    let _ = std::fs::remove_dir_all(&dir);
}
