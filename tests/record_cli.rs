//! `cdpr record`, `info`, `export`, `play` and `replay` against real `cdpr core` and
//! `cdpr sim` processes on isolated iceoryx2 prefixes. Bounded waits, no timing asserts.

mod record_support;
mod support;

use cdpr_rt::ipc::{node, ClientPorts};
use cdpr_rt::msgs::{OperatorCommand, ServiceNames, Telemetry};
use cdpr_testing::isolated_config;
use record_support::python_reads;
use serde_json::Value;
use std::path::Path;
use std::time::{Duration, Instant};
use support::{cdpr, channel, lifting_loops, ok, temp_dir, wait_for, Proc};

const ROBOT: &str = "lifting-loops";

fn channel_of<'a>(info: &'a Value, stream: &str) -> &'a Value {
    channel(info, ROBOT, stream)
}

fn info_json(file: &Path) -> Value {
    serde_json::from_str(&ok(&["info", file.to_str().unwrap(), "--json"])).unwrap()
}

/// Starts the recorder (and waits for its subscribers), then core and sim; drives the plate
/// with velocity commands for `drive`; returns the processes (recorder first).
fn session(tag: &str, file: &Path, dir: &Path, drive: Duration) -> (Vec<Proc>, cdpr_testing::IsolatedConfig) {
    let ice = isolated_config(tag).unwrap();
    let prefix = ice.global.prefix.to_string();
    let cfg = lifting_loops();
    let cfg = cfg.to_str().unwrap();
    let common = ["--config", cfg, "--iceoryx-prefix", &prefix];
    let home = ["--home", "2,1.75,1.6"];
    let rec = Proc::spawn(
        "record",
        &[&["record", "--rt", "--out", file.to_str().unwrap()][..], &common].concat(),
        dir,
    );
    wait_for("the recorder to subscribe", || {
        rec.log().contains("recording").then_some(())
    });
    // The task law: it reads the drive's IMU (orientation and gyro), so the replay below
    // also shows that feedback-driven control re-runs bit for bit, and that `replay` infers
    // the law from the telemetry's TASK_CONTROL flag.
    let law = ["--controller", "task"];
    let sim = Proc::spawn("sim", &[&["sim"][..], &common, &home, &law].concat(), dir);
    let core = Proc::spawn("core", &[&["core"][..], &common, &home, &law].concat(), dir);

    let n = node("test", &ice).unwrap();
    let names = ServiceNames::new(ROBOT).unwrap();
    let client = ClientPorts::open(&n, &names).unwrap();
    let mut t = None;
    wait_for("a pose estimate", || {
        client.receive_telemetry(&mut t).unwrap();
        t.filter(|t| t.has(Telemetry::ESTIMATE_VALID)).map(|_| ())
    });
    let start = Instant::now();
    let mut seq = 0;
    while start.elapsed() < drive {
        seq += 1;
        let c = OperatorCommand::new("test", seq, 0).unwrap().velocity(
            [0.05, 0.0, 0.0],
            [0.0; 3],
            [0.0, 0.0, 0.5],
        );
        client.send_command(&c).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    (vec![rec, sim, core], ice)
}

#[test]
fn a_recorded_session_has_every_stream_exports_plays_back_and_replays_bit_for_bit() {
    let dir = temp_dir("rec-main");
    let file = dir.join("session.mcap");
    let (mut procs, _ice) = session("rec-main", &file, &dir, Duration::from_millis(2500));
    assert!(procs[0].stop("INT"), "recorder exits cleanly on SIGINT");
    let rec_log = procs[0].log();
    for p in procs.iter_mut().skip(1) {
        p.stop("INT");
    }
    eprintln!("recorder:\n{rec_log}");

    // info: the summary path, every stream, no telemetry drops.
    let info = info_json(&file);
    assert_eq!(info["method"], "summary");
    assert_eq!(info["complete"], true);
    for s in ["command", "setpoint", "feedback", "telemetry", "event"] {
        let c = channel_of(&info, s);
        assert!(c["count"].as_u64().unwrap() > 0, "{s}: {c}");
        assert_eq!(c["message_encoding"], "json");
    }
    let tel = channel_of(&info, "telemetry");
    let drops = tel["sequence_drops"].as_u64().unwrap();
    eprintln!(
        "telemetry: {} messages, {} sequence drops, max gap {} s",
        tel["count"], drops, tel["max_gap_s"]
    );
    assert_eq!(drops, 0, "telemetry drops: {tel}");
    assert!(info["attachments"]
        .as_array()
        .unwrap()
        .iter()
        .any(|a| a == "robot.toml"));
    assert_eq!(info["metadata"]["cdpr"]["robot"], ROBOT);
    // The Foxglove view, as the live bridge serves it: the SDK's schemas, protobuf.
    for (s, schema) in [
        ("tf", "foxglove.FrameTransform"),
        ("scene", "foxglove.SceneUpdate"),
        ("log", "foxglove.Log"),
    ] {
        let c = channel_of(&info, s);
        assert!(c["count"].as_u64().unwrap() > 0, "{s}: {c}");
        assert_eq!(
            (c["schema"].as_str(), c["message_encoding"].as_str()),
            (Some(schema), Some("protobuf")),
            "{c}"
        );
    }
    // The forced scan agrees on the counts.
    let scan: Value =
        serde_json::from_str(&ok(&["info", file.to_str().unwrap(), "--json", "--scan"])).unwrap();
    assert_eq!(scan["message_count"], info["message_count"]);
    assert_eq!(channel_of(&scan, "telemetry")["sequence_drops"], 0);
    // The human form names the channels.
    let text = ok(&["info", file.to_str().unwrap()]);
    assert!(text.contains("read by:   summary"), "{text}");
    assert!(text.contains(&format!("/cdpr/{ROBOT}/telemetry")), "{text}");
    // Start and end as calendar times, for people (the recorder logs wall-clock time).
    let time = text.lines().find(|l| l.starts_with("time:")).unwrap_or_default();
    assert!(
        time.contains(" UTC .. ") && time.ends_with(" UTC") && time.contains("-"),
        "{text}"
    );

    // export: one CSV per channel, with headers.
    let csv = dir.join("csv");
    ok(&["export", file.to_str().unwrap(), "--csv", csv.to_str().unwrap()]);
    for (s, col) in [
        ("command", "plate_linear_velocity_0"),
        ("setpoint", "motor_positions_7"),
        ("feedback", "motor_positions_0"),
        ("telemetry", "tensions_7"),
        ("event", "kind"),
    ] {
        let text = std::fs::read_to_string(csv.join(format!("{s}.csv"))).unwrap();
        let header = text.lines().next().unwrap();
        assert!(
            header.starts_with("log_time_ns,publish_time_ns,"),
            "{s}: {header}"
        );
        assert!(header.split(',').any(|c| c == col), "{s}: no {col} in {header}");
        assert!(text.lines().count() > 1, "{s}: no rows");
    }

    // replay: the recorded setpoints again, bit for bit.
    let out = dir.join("replay");
    let r: Value = serde_json::from_str(&ok(&[
        "replay",
        file.to_str().unwrap(),
        "--home",
        "2,1.75,1.6",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    eprintln!("replay: {r:#}");
    let compared = r["setpoints_compared"].as_u64().unwrap();
    assert!(compared > 1000, "{r}");
    assert_eq!(r["plan"]["first_telemetry_sequence"], 0);
    assert!(r["plan"]["commands_by_telemetry"].as_u64().unwrap() > 0);
    assert_eq!(r["setpoints_identical"].as_u64().unwrap(), compared, "{r}");
    assert_eq!(r["max_abs_motor_position_diff"], 0.0);
    assert!(out.join("replay.csv").is_file() && out.join("summary.json").is_file());
    // With another config (another arrangement) the replay still runs and reports what changed.
    let other = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper-criterion.toml");
    let r2: Value = serde_json::from_str(&ok(&[
        "replay",
        file.to_str().unwrap(),
        "--config",
        other.to_str().unwrap(),
        "--home",
        "2,1.75,1.6",
        "--json",
    ]))
    .unwrap();
    assert_eq!(r2["ticks_run"], r["ticks_run"]);
    assert!(r2["max_abs_tension_diff"].as_f64().unwrap() > 0.0, "{r2}");

    // python: every message decodes and has its schema's required properties.
    python_reads(&file);

    // play: onto another prefix; a client there sees telemetry flagged PLAYBACK.
    let ice2 = isolated_config("rec-play").unwrap();
    let prefix2 = ice2.global.prefix.to_string();
    let _player = Proc::spawn(
        "play",
        &[
            "play",
            file.to_str().unwrap(),
            "--loop",
            "--rate",
            "2",
            "--iceoryx-prefix",
            &prefix2,
        ],
        &dir,
    );
    let n = node("test-play", &ice2).unwrap();
    let client = ClientPorts::open(&n, &ServiceNames::new(ROBOT).unwrap()).unwrap();
    let mut t = None;
    let got = wait_for("played telemetry", || {
        client.receive_telemetry(&mut t).unwrap();
        t
    });
    assert!(got.has(Telemetry::PLAYBACK), "{got:?}");
}

#[test]
fn a_killed_recorder_leaves_a_file_info_reads_by_linear_scan() {
    let dir = temp_dir("rec-kill");
    let file = dir.join("killed.mcap");
    let (mut procs, _ice) = session("rec-kill", &file, &dir, Duration::from_millis(2500));
    procs[0].signal("KILL");
    for p in procs.iter_mut().skip(1) {
        p.stop("INT");
    }
    let info = info_json(&file);
    assert_eq!(info["method"], "linear_scan");
    assert_eq!(info["complete"], false);
    let tel = channel_of(&info, "telemetry");
    assert!(tel["count"].as_u64().unwrap() > 0, "{info:#}");
    assert!(info["attachments"]
        .as_array()
        .unwrap()
        .iter()
        .any(|a| a == "robot.toml"));
    let text = ok(&["info", file.to_str().unwrap()]);
    assert!(text.contains("linear scan: the file has no summary"), "{text}");
    // The reference readers open it as they are: it is a whole MCAP file up to its last
    // chunk (they used to fail on the unfinished one).
    let py = python_reads(&file);
    assert!(py.is_empty() || py.contains("summary: no"), "{py}");
    // Export and replay read it too.
    ok(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        dir.join("csv").to_str().unwrap(),
    ]);
    let text = ok(&["replay", file.to_str().unwrap(), "--home", "2,1.75,1.6"]);
    // Values for people: no `Some(..)` / `None` of the Rust types.
    assert!(!text.contains("Some(") && !text.contains("None"), "{text}");
    assert!(text.contains("min tension margin recorded "), "{text}");
    // And play streams it, up to its last whole chunk.
    let ice2 = isolated_config("rec-kill-play").unwrap();
    let o = cdpr(&[
        "play",
        file.to_str().unwrap(),
        "--rate",
        "max",
        "--iceoryx-prefix",
        &ice2.global.prefix.to_string(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // Starting past the end is an error, not a silent success that plays nothing.
    let past = cdpr(&[
        "play",
        file.to_str().unwrap(),
        "--start-offset",
        "100000",
        "--iceoryx-prefix",
        &ice2.global.prefix.to_string(),
    ]);
    let past_err = String::from_utf8_lossy(&past.stderr);
    assert!(
        !past.status.success() && past_err.contains("past the end of the recording"),
        "{past_err}"
    );
    let played: u64 = err
        .split("published ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {err}"));
    assert_eq!(played, tel["count"].as_u64().unwrap(), "{err}");
}

#[test]
fn bad_play_and_record_option_combinations_are_refused() {
    let o = cdpr(&["play", "no-such.mcap", "--paused"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--tui") && err.contains("--to zenoh"), "{err}");
    let o = cdpr(&[
        "record",
        "--remote",
        "--topics",
        "setpoint|feedback",
        "--out",
        "/dev/null",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("never leave the robot's host"));
    let o = cdpr(&["play", "no-such.mcap", "--tui", "--to", "zenoh"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not with --to zenoh"));
}

/// A file that is not there is said once, with the OS's reason once (it used to be
/// repeated: once in the message, once as its source).
#[test]
fn a_missing_recording_is_reported_once() {
    for args in [
        &["info", "/nonexistent.mcap"][..],
        &["export", "/nonexistent.mcap", "--csv", "/nonexistent-dir"],
        &["replay", "/nonexistent.mcap"],
    ] {
        let o = cdpr(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}");
        assert_eq!(
            err.matches("No such file or directory").count(),
            1,
            "{args:?}: {err}"
        );
        assert!(err.contains("/nonexistent.mcap"), "{err}");
    }
}
