//! Live = offline: the paper's three trajectories and the workspace tour run through the
//! live system — `cdpr up --headless --record` (core, simulated drive, bridge and recorder
//! as separate processes), each played by `cdpr teleop trajectory NAME` over Zenoh as a
//! remote operator would — and the figures `cdpr simulate` prints are computed from the
//! recording (telemetry for the sphere rates, the drive's ground truth for the plate's
//! tilt and the true tensions) and compared with the offline run of the same trajectory,
//! robot and controller. All three controllers. Trajectory 1 keeps the plate on its
//! support, so it runs in a session of its own in bench mode (`cdpr up --support`: the
//! simulated plate is clamped there), as the paper's prototype ran it; that session also
//! checks that a remote plate velocity is refused there (`plate_on_support`).
//!
//! Tolerances, and why (the two runs share the model but not the timing: the live core and
//! drive run on separate clocks, feedback is up to a tick old, the noise draws differ):
//! - θe max within 10 % or 0.5°: a quasi-static plate tilts with the commanded equilibrium;
//! - the true tension margin's minimum within 3 N: servo lag on cables of ~70 N/mm stiffness
//!   turns 0.04 mm of timing difference into 3 N;
//! - the RMS sphere-rate error per axis within 2× the offline one + 0.3 deg/s: a noise
//!   floor (gyro noise, slip), not a systematic error — a frame error, as in the old
//!   live sphere-rate defect, is tens of deg/s;
//! - on the support (Trajectory 1) no tension is known, live or offline: not compared.

mod support;

use cdpr_record::reader::Recording;
use cdpr_record::Sample;
use cdpr_rt::msgs::{EventKind, Reason, Stream, Telemetry, Truth};
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;
use std::time::{Duration, Instant};
use support::{ok, temp_dir, wait_for, Proc, TIMEOUT};

/// A `cdpr up` session: the trajectories it plays (name, duration in s) and the support
/// of bench mode, if any.
struct Session {
    trajectories: &'static [(&'static str, f64)],
    support: Option<&'static str>,
}

/// The plate hanging on its cables, then clamped on Trajectory 1's support
/// (configs/trajectories/trajectory1.toml).
const SESSIONS: [Session; 2] = [
    Session {
        trajectories: &[
            ("trajectory2", 16.0),
            ("trajectory3", 20.0),
            ("workspace-tour", 29.0),
        ],
        support: None,
    },
    Session {
        trajectories: &[("trajectory1", 20.0)],
        support: Some("2,1.75,1.2"),
    },
];
const CONTROLLERS: [&str; 3] = ["plain", "kinetostatic", "task"];

/// The figures compared.
#[derive(Debug, Clone, Copy)]
struct Figures {
    theta_e_max_deg: f64,
    tension_margin_min: f64,
    rate_rms_deg_s: [f64; 3],
    rate_max_deg_s: [f64; 3],
}

fn offline(traj: &str, controller: &str, dir: &Path) -> Figures {
    let file = format!("configs/trajectories/{traj}.toml");
    let out = dir.join(format!("sim-{traj}-{controller}"));
    let json: Value = serde_json::from_str(&ok(&[
        "simulate",
        "--trajectory",
        &file,
        "--controller",
        controller,
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]))
    .unwrap();
    let arr = |k: &str| -> [f64; 3] { std::array::from_fn(|i| json[k][i].as_f64().unwrap()) };
    Figures {
        // On the support (Trajectory 1) there are no cable tensions: NaN.
        theta_e_max_deg: json["theta_e_max_deg"].as_f64().unwrap_or(f64::NAN),
        tension_margin_min: json["tension_margin_min"].as_f64().unwrap_or(f64::NAN),
        rate_rms_deg_s: arr("rate_error_rms_deg_s"),
        rate_max_deg_s: arr("rate_error_max_deg_s"),
    }
}

/// Telemetry, truth and events of a recording, in file order.
struct Recorded {
    telemetry: Vec<Telemetry>,
    truth: HashMap<u32, Truth>,
    windows: Vec<(u64, u64)>,
}

fn load(path: &Path) -> Recorded {
    let rec = Recording::open(path).unwrap();
    let topics = rec.topics_of(&[Stream::Telemetry, Stream::Truth, Stream::Event]);
    let mut s = Recorded {
        telemetry: Vec::new(),
        truth: HashMap::new(),
        windows: Vec::new(),
    };
    let mut started = None;
    for m in rec.messages(None, &topics).unwrap() {
        let m = m.unwrap();
        match cdpr_record::topics::decode(m.stream.unwrap(), &m.data).unwrap() {
            Sample::Telemetry(t) => s.telemetry.push(t),
            Sample::Truth(t) => {
                s.truth.insert(t.feedback_sequence, t);
            }
            Sample::Event(e) if e.kind() == Ok(EventKind::TrajectoryStarted) => {
                started = Some(e.timestamp_ns)
            }
            Sample::Event(e) if e.kind() == Ok(EventKind::TrajectoryFinished) => {
                if let Some(t0) = started.take() {
                    s.windows.push((t0, e.timestamp_ns));
                }
            }
            _ => {}
        }
    }
    s
}

/// The figures of the playback in `window` (core clock), from telemetry and truth.
fn live(s: &Recorded, window: (u64, u64), t_min: f64, t_max: f64) -> (Figures, usize) {
    let tel: Vec<&Telemetry> = s
        .telemetry
        .iter()
        .filter(|t| t.timestamp_ns >= window.0 && t.timestamp_ns <= window.1)
        .collect();
    let mut sq = [0.0; 3];
    let mut max = [0.0f64; 3];
    let mut n = 0usize;
    let (mut theta, mut margin, mut truths) = (0.0f64, f64::INFINITY, 0usize);
    for t in &tel {
        if let Some(m) = t.sphere_rate_measured() {
            for a in 0..3 {
                let e = (m[a] - t.sphere_rate_desired[a]).to_degrees();
                sq[a] += e * e;
                max[a] = max[a].max(e.abs());
            }
            n += 1;
        }
        if let Some(tr) = s.truth.get(&t.feedback_sequence) {
            truths += 1;
            theta = theta.max(tr.theta_e.to_degrees());
            if !tr.has(Truth::ON_SUPPORT) {
                for x in tr.tensions {
                    margin = margin.min((x - t_min).min(t_max - x));
                }
            }
        }
    }
    assert!(
        n > 1000 && truths > 1000,
        "{n} telemetry and {truths} truth samples in {window:?}"
    );
    let f = Figures {
        theta_e_max_deg: theta,
        // No tension known on the support: NaN, as offline.
        tension_margin_min: if margin.is_finite() { margin } else { f64::NAN },
        rate_rms_deg_s: sq.map(|x| (x / n as f64).sqrt()),
        rate_max_deg_s: max,
    };
    (f, n)
}

/// Session `j` under `controller` (`k`-th): the figures of each trajectory played.
fn run_session(k: usize, j: usize, controller: &str, dir: &Path) -> Vec<(String, Figures)> {
    let session = &SESSIONS[j];
    let ep = format!("tcp/127.0.0.1:{}", 18310 + 3 * j + k);
    let ice = cdpr_testing::isolated_config(&format!("liveoff-{controller}-{j}")).unwrap();
    let prefix = ice.global.prefix.to_string();
    let rec = dir.join(format!("{controller}-{j}.mcap"));
    let logs = dir.join(format!("{controller}-{j}-children"));
    let mut args = vec![
        "up",
        "--headless",
        "--controller",
        controller,
        "-l",
        &ep,
        "--iceoryx-prefix",
        &prefix,
        "--record",
        rec.to_str().unwrap(),
        "--log-dir",
        logs.to_str().unwrap(),
    ];
    if let Some(s) = session.support {
        args.extend(["--support", s]);
    }
    let mut up = Proc::spawn(&format!("up-{controller}-{j}"), &args, dir);
    wait_for("`cdpr up` to be ready", || {
        up.log().contains("Ctrl-C stops everything").then_some(())
    });
    let node = cdpr_rt::ipc::node("live-offline", &ice).unwrap();
    let events =
        cdpr_rt::ipc::ClientPorts::open(&node, &cdpr_rt::msgs::ServiceNames::new("creator").unwrap())
            .unwrap();
    for &(traj, duration) in session.trajectories {
        // Long enough to reach the start and play it; stopped once it has finished.
        let secs = (duration + 20.0).to_string();
        let mut teleop = Proc::spawn(
            &format!("teleop-{controller}-{traj}"),
            &[
                "teleop",
                "-e",
                &ep,
                "--operator",
                "acceptance",
                "trajectory",
                traj,
                "--for",
                &secs,
            ],
            dir,
        );
        let start = Instant::now();
        'wait: loop {
            while let Some(e) = events.receive_event().unwrap() {
                if e.kind() == Ok(EventKind::TrajectoryFinished) {
                    break 'wait;
                }
            }
            assert!(
                start.elapsed() < TIMEOUT,
                "{traj} never finished under {controller}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        teleop.stop("INT");
    }
    if session.support.is_some() {
        // Bench mode over the remote API: moving the clamped plate is refused by the core.
        let mut teleop = Proc::spawn(
            &format!("teleop-{controller}-plate"),
            &[
                "teleop",
                "-e",
                &ep,
                "--operator",
                "acceptance",
                "velocity",
                "--linear",
                "0.05,0,0",
                "--for",
                "2",
            ],
            dir,
        );
        let start = Instant::now();
        'refused: loop {
            while let Some(e) = events.receive_event().unwrap() {
                if e.kind() == Ok(EventKind::CommandRejected) && e.reason() == Ok(Reason::PlateOnSupport) {
                    break 'refused;
                }
            }
            assert!(
                start.elapsed() < TIMEOUT,
                "moving the plate on its support was not refused under {controller}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        teleop.stop("INT");
    }
    assert!(up.stop("INT"), "{}", up.log());
    let s = load(&rec);
    // Hundreds of MB at 1 kHz: not left behind in the temp dir.
    let _ = std::fs::remove_file(&rec);
    assert_eq!(
        s.windows.len(),
        session.trajectories.len(),
        "playback windows in the recording"
    );
    let robot = cdpr_model::Robot::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/creator.toml"
    )))
    .unwrap();
    session
        .trajectories
        .iter()
        .zip(&s.windows)
        .map(|((traj, _), w)| (traj.to_string(), live(&s, *w, robot.t_min, robot.t_max).0))
        .collect()
}

#[test]
fn the_live_system_matches_the_offline_simulation_on_every_trajectory_and_controller() {
    let dir = temp_dir("live-offline");
    let mut failures = Vec::new();
    println!("| trajectory | controller | θe max live / offline (deg) | tension margin min live / offline (N) | rate error RMS x,y,z live / offline (deg/s) | rate error max live / offline (deg/s) |");
    println!("|---|---|---|---|---|---|");
    for (k, controller) in CONTROLLERS.into_iter().enumerate() {
        let runs = (0..SESSIONS.len()).flat_map(|j| run_session(k, j, controller, &dir));
        for (traj, l) in runs {
            let o = offline(&traj, controller, &dir);
            let f3 = |v: [f64; 3]| format!("{:.2}, {:.2}, {:.2}", v[0], v[1], v[2]);
            println!(
                "| {traj} | {controller} | {:.2} / {:.2} | {:.1} / {:.1} | {} / {} | {} / {} |",
                l.theta_e_max_deg,
                o.theta_e_max_deg,
                l.tension_margin_min,
                o.tension_margin_min,
                f3(l.rate_rms_deg_s),
                f3(o.rate_rms_deg_s),
                f3(l.rate_max_deg_s),
                f3(o.rate_max_deg_s)
            );
            let name = format!("{traj}/{controller}");
            let d = (l.theta_e_max_deg - o.theta_e_max_deg).abs();
            if d > (0.1 * o.theta_e_max_deg).max(0.5) {
                failures.push(format!(
                    "{name}: θe max {:.2} vs {:.2}",
                    l.theta_e_max_deg, o.theta_e_max_deg
                ));
            }
            if l.tension_margin_min.is_nan() != o.tension_margin_min.is_nan()
                || (l.tension_margin_min - o.tension_margin_min).abs() > 3.0
            {
                failures.push(format!(
                    "{name}: tension margin {:.1} vs {:.1}",
                    l.tension_margin_min, o.tension_margin_min
                ));
            }
            for a in 0..3 {
                if l.rate_rms_deg_s[a] > 2.0 * o.rate_rms_deg_s[a] + 0.3 {
                    failures.push(format!(
                        "{name}: rate RMS[{a}] {:.2} vs {:.2}",
                        l.rate_rms_deg_s[a], o.rate_rms_deg_s[a]
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "live differs from offline:\n{}",
        failures.join("\n")
    );
}
