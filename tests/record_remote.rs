//! Recording and playback over Zenoh with real processes on 127.0.0.1, their own iceoryx2
//! prefixes and ports (17701, 17711): `cdpr record --remote` against `cdpr core` + `cdpr
//! sim` + `cdpr bridge`, and `cdpr play --to zenoh --paused` steered by its queryable.
//! Bounded waits with generous timeouts; no timing asserts.

mod support;

use cdpr_json::{PlayerAction, PlayerRequest, TelemetryJson};
use cdpr_record::zplay::{player_query, player_query_raw, PlayerQueryError};
use cdpr_zenoh::{Client, Role, ZenohOptions};
use serde_json::Value;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};
use support::{cdpr, channel, lifting_loops, ok, temp_dir, wait_for, Proc};
use zenoh::Wait;

const ROBOT: &str = "lifting-loops";

fn client_config(ep: &str) -> zenoh::Config {
    ZenohOptions::connect_to(ep).build(Role::Client).unwrap()
}

#[test]
fn a_remote_recording_has_what_the_bridge_publishes_without_sequence_drops() {
    let tag = "rec-remote";
    // A router, as in a deployment (configs/zenoh/): operators' puts on cmd/* then reach
    // the recorder as well as the bridge (peers do not route for each other).
    let ep = "tcp/127.0.0.1:17701";
    let mut rc = zenoh::Config::default();
    rc.insert_json5("mode", "\"router\"").unwrap();
    rc.insert_json5("scouting/multicast/enabled", "false").unwrap();
    rc.insert_json5("listen/endpoints", &format!("[\"{ep}\"]"))
        .unwrap();
    let _router = zenoh::open(rc).wait().unwrap();
    let dir = temp_dir(tag);
    let file = dir.join("remote.mcap");
    let ice = cdpr_testing::isolated_config(tag).unwrap();
    let prefix = ice.global.prefix.to_string();
    let cfg = lifting_loops();
    let cfg = cfg.to_str().unwrap();
    let common = ["--config", cfg, "--iceoryx-prefix", &prefix];
    // The core at 20 Hz and the bridge's state rate above it: the bridge then publishes
    // every tick's telemetry, so a sequence gap in the recording is a real loss (at the
    // default 1 kHz / 100 Hz the gaps would be the decimation, by design). The bridge
    // forwards only the newest telemetry of each of its cycles, so a bridge stalled for a
    // whole core period would skip one: 50 ms leaves room for a loaded 2-core machine.
    let run = ["--home", "2,1.75,1.6", "--rate", "20"];
    let _sim = Proc::spawn("sim", &[&["sim"][..], &common, &run].concat(), &dir);
    let _core = Proc::spawn("core", &[&["core"][..], &common, &run].concat(), &dir);
    let bridge_args = [
        "--mode",
        "client",
        "-e",
        ep,
        "--cfg",
        "listen/endpoints:[]",
        "--state-rate",
        "1000",
    ];
    let bridge = Proc::spawn("bridge", &[&["bridge"][..], &common, &bridge_args].concat(), &dir);
    wait_for("the bridge", || {
        bridge.log().contains("bridge running").then_some(())
    });
    let mut o = ZenohOptions::connect_to(ep);
    o.mode = Some("client".into());
    let alice = Arc::new(Client::connect(o.build(Role::Client).unwrap(), ROBOT, Some("alice")).unwrap());
    let state = alice.state().unwrap();
    wait_for("telemetry with a pose estimate", || {
        state
            .recv_timeout(Duration::from_millis(50))
            .filter(|t| t.estimate_valid)
    });

    let mut rec = Proc::spawn(
        "record",
        &[
            "record",
            "--remote",
            ep,
            "--mode",
            "client",
            "--config",
            cfg,
            "--out",
            file.to_str().unwrap(),
        ],
        &dir,
    );
    wait_for("the remote recorder", || {
        rec.log().contains("recording").then_some(())
    });
    // Commands and (bridge) events too: take control, drive, let go.
    {
        let _control = wait_for("control", || alice.keep_control(5.0).ok());
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(3000) {
            alice.velocity([0.05, 0.0, 0.0], [0.0, 0.0, 0.5]).unwrap();
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(rec.stop("INT"), "the remote recorder exits cleanly on SIGINT");
    eprintln!("recorder:\n{}", rec.log());

    let info: Value = serde_json::from_str(&ok(&["info", file.to_str().unwrap(), "--json"])).unwrap();
    assert_eq!(info["method"], "summary");
    let tel = channel(&info, ROBOT, "telemetry");
    let ev = channel(&info, ROBOT, "event");
    let cmd = channel(&info, ROBOT, "command");
    eprintln!("telemetry {tel}\nevents {ev}\ncommands {cmd}");
    let count = tel["count"].as_u64().unwrap();
    assert!(count > 40, "{tel}");
    // The bridge publishes telemetry with `CongestionControl::Drop` (a slow subscriber must
    // never hold the robot's link up), so on a loaded machine a sample can be dropped in
    // Zenoh before the recorder sees it; that is the design, and `info` counts it. What must
    // not happen is systematic loss: at most 5 %.
    let drops = tel["sequence_drops"].as_u64().unwrap();
    assert!(
        drops * 20 <= count,
        "{drops} of {count} telemetry samples lost: {tel}"
    );
    assert_eq!(tel["sequence_restarts"], 0, "{tel}");
    assert!(ev["count"].as_u64().unwrap() > 0, "{ev}");
    assert_eq!(ev["sequence_drops"], 0, "{ev}");
    assert!(cmd["count"].as_u64().unwrap() > 10, "{cmd}");
    // Setpoints and feedback never leave the robot's host: empty channels, and said so.
    for s in ["setpoint", "feedback"] {
        assert_eq!(channel(&info, ROBOT, s)["count"], 0);
    }
    let remote = &info["metadata"]["cdpr-remote"];
    assert_eq!(
        remote["streams_unavailable"], "setpoint,feedback,truth",
        "{remote}"
    );
    assert_eq!(remote["streams_recorded"], "command,telemetry,event");
    assert!(remote["source"].as_str().unwrap().contains(ep));
    let text = ok(&["info", file.to_str().unwrap()]);
    assert!(text.contains("not available remotely"), "{text}");
    // The same layout: export reads it; replay refuses it for what it lacks.
    ok(&[
        "export",
        file.to_str().unwrap(),
        "--csv",
        dir.join("csv").to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(dir.join("csv/telemetry.csv")).unwrap();
    assert!(csv.lines().count() > 40);
    let o = cdpr(&["replay", file.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("recorded remotely"));
}

/// A 3-second recording of robot `robot` at 1 kHz written through the real writer: telemetry,
/// setpoints (which play must never send) and an event every second.
fn small_recording(path: &Path, robot: &str) {
    use cdpr_record::{Sample, SessionInfo, SessionWriter, WriterOptions};
    use cdpr_rt::msgs::{CommandMode, DriveSetpoint, Event, EventKind, Reason, SafetyState, Telemetry};
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let session = SessionInfo {
        software_version: "test".into(),
        robot: robot.into(),
        config_path: "(embedded default)".into(),
        config_toml: cdpr_model::geometry::config::DEFAULT_CONFIG_TOML.into(),
        start_time_ns: 1_000_000_000,
    };
    let model = cdpr_model::Robot::default_robot();
    let mut w = SessionWriter::new(f, &session, &model, WriterOptions::default()).unwrap();
    for i in 0..3000u32 {
        let ts = u64::from(i) * 1_000_000;
        let log = 1_000_000_000 + ts;
        let mut t = Telemetry {
            timestamp_ns: ts,
            sequence: i,
            mode: CommandMode::Hold.code(),
            safety_state: SafetyState::Ok.code(),
            reason: Reason::None.code(),
            theta_e: f64::from(i) * 1e-4,
            ..Telemetry::default()
        };
        t.tensions = [50.0 + f64::from(i % 100); 8];
        let s = DriveSetpoint {
            timestamp_ns: ts,
            sequence: i,
            ..DriveSetpoint::default()
        };
        w.write(log, &Sample::Setpoint(s)).unwrap();
        w.write(log, &Sample::Telemetry(t)).unwrap();
        if i % 1000 == 0 {
            let e = Event::new(EventKind::ControlChanged, Reason::OperatorRequest, i / 1000, ts);
            w.write(log, &Sample::Event(e)).unwrap();
            w.flush().unwrap();
        }
    }
    w.finish().unwrap();
}

fn query(s: &zenoh::Session, robot: &str, r: &PlayerRequest) -> cdpr_json::PlayerReply {
    player_query(s, robot, r, Duration::from_secs(5)).unwrap()
}

fn refused(s: &zenoh::Session, robot: &str, payload: &str) -> cdpr_json::ErrorReply {
    match player_query_raw(s, robot, payload.as_bytes().to_vec(), Duration::from_secs(5)) {
        Err(PlayerQueryError::Refused { reply, .. }) => reply,
        other => panic!("{payload}: expected an error reply, got {other:?}"),
    }
}

#[test]
fn play_to_zenoh_starts_paused_and_is_steered_by_queries_never_sending_setpoints() {
    let robot = "playtest";
    let ep = "tcp/127.0.0.1:17711";
    let dir = temp_dir("rec-zplay");
    let file = dir.join("small.mcap");
    small_recording(&file, robot);
    let mut player = Proc::spawn(
        "play",
        &[
            "play",
            file.to_str().unwrap(),
            "--to",
            "zenoh",
            "--paused",
            "-l",
            ep,
        ],
        &dir,
    );
    wait_for("the player", || {
        player.log().contains("playing on Zenoh").then_some(())
    });
    let session = zenoh::open(client_config(ep)).wait().unwrap();
    // Everything the player puts under cdpr/<robot>/.
    let all = session
        .declare_subscriber(format!("cdpr/{robot}/**"))
        .wait()
        .unwrap();
    let observer = Client::connect(client_config(ep), robot, None).unwrap();
    let state = observer.state().unwrap();

    let st = wait_for("a player status", || {
        player_query(
            &session,
            robot,
            &PlayerRequest::new(PlayerAction::Status),
            Duration::from_secs(2),
        )
        .ok()
    });
    assert!(st.paused, "{st:?}");
    assert_eq!(st.position_s, 0.0);
    assert_eq!(st.rate, 1.0);
    assert!((st.duration_s - 2.999).abs() < 1e-9, "{st:?}");
    // Paused, only the sample at the position goes out (once): the frame a paused UI shows.
    assert!(st.telemetry_published <= 1, "{st:?}");

    // Present as a bridge is, for remote UIs.
    let alive = session
        .liveliness()
        .get(format!("cdpr/{robot}/alive"))
        .timeout(Duration::from_secs(5))
        .wait()
        .unwrap();
    assert!(alive.recv().is_ok(), "no alive token");
    // The shell client says the same.
    let out = ok(&["player", "-e", ep, "--robot", robot, "--json", "status"]);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (v["paused"].as_bool(), v["position_s"].as_f64()),
        (Some(true), Some(0.0)),
        "{v}"
    );
    let o = cdpr(&["player", "-e", ep, "--robot", "nobody", "status"]);
    assert!(!o.status.success(), "no player for another robot");

    // The queryables remote tools use answer as for a playback.
    let status = observer.status().unwrap();
    assert!(status.playback);
    assert_eq!(status.holder, None);
    let config = observer.config().unwrap();
    assert_eq!(config.robot, robot);
    assert_eq!(config.toml, cdpr_model::geometry::config::DEFAULT_CONFIG_TOML);

    let s = query(&session, robot, &PlayerRequest::seek(1.0));
    assert_eq!((s.position_s, s.paused), (1.0, true));
    let s = query(&session, robot, &PlayerRequest::rate(2.0));
    assert_eq!((s.rate, s.paused, s.position_s), (2.0, true, 1.0));
    let s = query(&session, robot, &PlayerRequest::seek(99.0));
    assert_eq!(s.position_s, s.duration_s, "a seek is clamped to the recording");
    let s = query(&session, robot, &PlayerRequest::new(PlayerAction::Status));
    assert!(s.paused, "paused at the end, the player waits: {s:?}");
    let s = query(&session, robot, &PlayerRequest::seek(1.0));
    assert_eq!(s.position_s, 1.0);

    // Bad requests: an error reply naming the field.
    let e = refused(&session, robot, r#"{"action":"seek"}"#);
    assert_eq!(
        (e.field.as_deref(), e.reason.as_str()),
        (Some("seconds"), "missing_field")
    );
    let e = refused(&session, robot, r#"{"action":"rate","rate":-1}"#);
    assert_eq!(
        (e.field.as_deref(), e.reason.as_str()),
        (Some("rate"), "out_of_range")
    );
    let e = refused(&session, robot, r#"{"action":"warp"}"#);
    assert_eq!(e.field.as_deref(), Some("action"));
    let e = refused(&session, robot, r#"{"action":"pause","sped":1}"#);
    assert_eq!(
        (e.field.as_deref(), e.reason.as_str()),
        (Some("sped"), "unknown_field")
    );
    let e = refused(&session, robot, "{");
    assert_eq!(e.reason, "syntax");

    // Paused: only the samples exactly at the positions sought to (0, 1, 2.999, 1 s).
    let paused: Vec<u32> = state.drain().iter().map(|t| t.sequence).collect();
    assert!(paused.iter().all(|s| [0, 1000, 2999].contains(s)), "{paused:?}");
    let s = query(&session, robot, &PlayerRequest::new(PlayerAction::Resume));
    assert!(!s.paused);
    let first: TelemetryJson = wait_for("played telemetry", || {
        state.recv_timeout(Duration::from_millis(100))
    });
    assert!(first.playback, "{first:?}");
    assert!(
        first.sequence >= 1000,
        "played from the seek position: {}",
        first.sequence
    );
    let s = query(&session, robot, &PlayerRequest::new(PlayerAction::Status));
    assert!(s.telemetry_published > 0, "{s:?}");
    assert!(player.wait_exit(), "the player finishes by itself");
    let log = player.log();
    assert!(log.contains("published"), "{log}");

    // Only state, tensions and events: never a command or a setpoint.
    let mut keys = std::collections::BTreeSet::new();
    while let Ok(Some(s)) = all.try_recv() {
        keys.insert(s.key_expr().as_str().to_string());
    }
    let allowed = [
        format!("cdpr/{robot}/state"),
        format!("cdpr/{robot}/tensions"),
        format!("cdpr/{robot}/events"),
    ];
    assert!(
        keys.contains(&allowed[0]) && keys.contains(&allowed[2]),
        "{keys:?}"
    );
    assert!(keys.iter().all(|k| allowed.contains(k)), "{keys:?}");
}
