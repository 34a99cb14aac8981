//! Fault-to-stop latencies of the live system, beside their documented bounds:
//! real `cdpr sim` and `cdpr core` processes on their own iceoryx2 prefix, a fault injected
//! (SIGKILL, SIGTERM, an e-stop) while the plate moves at 0.1 m/s, and the time until the
//! reaction is seen: in the core's telemetry, or in the simulated drive's ground truth
//! (`Truth::BRAKED`: the winches hold). Times are from just before the fault to the first
//! sample that shows the reaction, on this process's clock; each includes up to one
//! polling period (0.5 ms) of this observer.
//!
//! `cargo bench --profile dev --bench fault_latency` (reuses the test build; the times are
//! dominated by the timeouts, not by compute). Prints one Markdown table row per case.

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::{Duration, Instant};

use cdpr_rt::ipc::{node, ClientPorts, TruthPort};
use cdpr_rt::msgs::{OperatorCommand, Reason, SafetyState, ServiceNames, Telemetry, Truth};
use cdpr_testing::isolated_config;
use support::{lifting_loops, spawn_lifting_loops, temp_dir, Proc};

/// kill(2) directly: `Proc::signal` runs `kill(1)`, whose start-up would count as latency.
fn kill(p: &Proc, sig: libc::c_int) {
    // SAFETY: kill(2) on our own child, not yet reaped.
    unsafe {
        libc::kill(p.pid() as libc::pid_t, sig);
    }
}

const ROBOT: &str = "lifting-loops";
const RUNS: usize = 7;
const TIMEOUT: Duration = Duration::from_secs(30);

/// The fault of one case; the reaction it waits for.
#[derive(Clone, Copy)]
enum Case {
    DriveKill,
    CoreKill,
    CoreTerm,
    Estop,
    /// The operator drives through the bridge (`cdpr teleop`); the bridge dies.
    BridgeKill,
}

impl Case {
    fn row(self) -> (&'static str, &'static str, &'static str) {
        match self {
            Case::DriveKill => (
                "`cdpr sim` SIGKILL → core `fault` (`feedback_lost`)",
                "50 ms (feedback timeout)",
                "telemetry",
            ),
            Case::CoreKill => (
                "`cdpr core` SIGKILL → drive brakes",
                "20 ms (drive setpoint timeout)",
                "truth",
            ),
            Case::CoreTerm => (
                "`cdpr core` SIGTERM → drive brakes (category 1: ramp to rest, then brake)",
                "v/a_max = 100 ms at 0.1 m/s, + 20 ms",
                "truth",
            ),
            Case::Estop => (
                "e-stop command → drive brakes (category 1)",
                "v/a_max = 100 ms at 0.1 m/s",
                "truth",
            ),
            Case::BridgeKill => (
                "`cdpr bridge` SIGKILL under a streaming remote operator → core stopping (`command_timeout`)",
                "200 ms (command watchdog)",
                "telemetry",
            ),
        }
    }
}

fn run(case: Case, k: usize) -> f64 {
    let config = isolated_config(&format!("fault-lat-{k}")).unwrap();
    let prefix = config.global.prefix.to_string();
    let dir = temp_dir(&format!("fault-lat-{k}"));
    let sim = spawn_lifting_loops("sim", "sim", &prefix, &dir);
    let core = spawn_lifting_loops("core", "core", &prefix, &dir);
    let node = node("observer", &config).unwrap();
    let names = ServiceNames::new(ROBOT).unwrap();
    let client = ClientPorts::open(&node, &names).unwrap();
    let truth = TruthPort::open(&node, &names).unwrap();
    // The remote case: a bridge and `cdpr teleop` streaming velocity through it.
    let remote = matches!(case, Case::BridgeKill).then(|| {
        let ep = format!("tcp/127.0.0.1:{}", 18330 + k % 50);
        let cfg = lifting_loops();
        let bridge = Proc::spawn(
            "bridge",
            &[
                "bridge",
                "--config",
                cfg.to_str().unwrap(),
                "--iceoryx-prefix",
                &prefix,
                "--listen",
                &ep,
            ],
            &dir,
        );
        std::thread::sleep(Duration::from_millis(500));
        let teleop = Proc::spawn(
            "teleop",
            &[
                "teleop", "-e", &ep, "--robot", ROBOT, "velocity", "--linear", "0.1,0,0", "--for", "60",
            ],
            &dir,
        );
        (bridge, teleop)
    });
    let mut seq = 0u32;
    let mut tel: Option<Telemetry> = None;
    let start = Instant::now();
    // Move at 0.1 m/s for 0.5 s.
    let mut moving_since = None;
    loop {
        assert!(start.elapsed() < TIMEOUT, "the plate never moved");
        if remote.is_none() {
            seq += 1;
            let c =
                OperatorCommand::new("bench", seq, 0)
                    .unwrap()
                    .velocity([0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]);
            client.send_command(&c).unwrap();
        }
        client.receive_telemetry(&mut tel).unwrap();
        while truth.receive().unwrap().is_some() {}
        if tel.is_some_and(|t| t.safety_state() == Ok(SafetyState::Ok)) {
            let since = *moving_since.get_or_insert_with(Instant::now);
            if since.elapsed() > Duration::from_millis(500) {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let t0 = Instant::now();
    match case {
        Case::DriveKill => kill(&sim, libc::SIGKILL),
        Case::CoreKill => kill(&core, libc::SIGKILL),
        Case::CoreTerm => kill(&core, libc::SIGTERM),
        Case::BridgeKill => kill(&remote.as_ref().expect("remote case").0, libc::SIGKILL),
        Case::Estop => {
            seq += 1;
            client
                .send_command(&OperatorCommand::new("bench", seq, 0).unwrap().estop())
                .unwrap();
        }
    }
    loop {
        let dt = t0.elapsed();
        assert!(dt < TIMEOUT, "no reaction");
        let seen = match case {
            Case::DriveKill => {
                client.receive_telemetry(&mut tel).unwrap();
                tel.is_some_and(|t| {
                    t.safety_state() == Ok(SafetyState::Fault) && t.reason() == Ok(Reason::FeedbackLost)
                })
            }
            Case::BridgeKill => {
                client.receive_telemetry(&mut tel).unwrap();
                tel.is_some_and(|t| {
                    t.safety_state() == Ok(SafetyState::Stopping) && t.reason() == Ok(Reason::CommandTimeout)
                })
            }
            _ => {
                let mut b = false;
                while let Some(t) = truth.receive().unwrap() {
                    b |= t.has(Truth::BRAKED);
                }
                b
            }
        };
        if seen {
            drop((sim, core, remote));
            return dt.as_secs_f64() * 1e3;
        }
        std::thread::sleep(Duration::from_micros(500));
    }
}

fn main() {
    println!("| fault → reaction | documented bound | median (ms) | max (ms) | runs | seen in |");
    println!("|---|---|---|---|---|---|");
    for (i, case) in [
        Case::DriveKill,
        Case::CoreKill,
        Case::CoreTerm,
        Case::Estop,
        Case::BridgeKill,
    ]
    .into_iter()
    .enumerate()
    {
        let mut ms: Vec<f64> = (0..RUNS).map(|k| run(case, i * RUNS + k)).collect();
        ms.sort_by(f64::total_cmp);
        let (what, bound, seen) = case.row();
        println!(
            "| {what} | {bound} | {:.1} | {:.1} | {RUNS} | {seen} |",
            ms[RUNS / 2],
            ms[RUNS - 1]
        );
    }
}
