//! `cdpr up --headless` as a user runs it: it starts core + sim + bridge, says where to
//! connect, remote clients (the Rust client the TUI uses, and the Python example operator)
//! see telemetry and drive the robot, and Ctrl-C (SIGINT) stops everything cleanly.

mod support;

use cdpr_tui::{DataSource, Update};
use cdpr_zenoh::{Client, Role, ZenohOptions};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;
use support::{temp_dir, wait_for, Proc};

#[test]
fn up_headless_serves_remote_clients_and_stops_on_sigint() {
    let dir = temp_dir("up");
    let ep = "tcp/127.0.0.1:17631";
    let ice = cdpr_testing::isolated_config("up-headless").unwrap();
    let prefix = ice.global.prefix.to_string();
    let logs = dir.join("children");
    // Started away from the repository, as a user would: nothing may depend on the
    // working directory (the trajectories are built in).
    let mut up = Proc::spawn_in(
        "up",
        &[
            "up",
            "--headless",
            "-l",
            ep,
            "--iceoryx-prefix",
            &prefix,
            "--log-dir",
            logs.to_str().unwrap(),
        ],
        &dir,
        &dir,
    );
    wait_for("`cdpr up` to say where to connect", || {
        up.log().contains("Ctrl-C stops everything").then_some(())
    });
    assert!(up.log().contains(ep), "{}", up.log());

    // The TUI's remote data source (what `cdpr tui --remote` reads) sees telemetry, and
    // the TUI renders it.
    let config = ZenohOptions::connect_to(ep).build(Role::Client).unwrap();
    let observer = Client::connect(config, "creator", None).unwrap();
    let status = observer.status().unwrap();
    assert_eq!(status.robot, "creator");
    let link = cdpr_tui::remote::Link::new(observer, true).unwrap();
    let mut source = link.source.unwrap();
    let mut updates = Vec::new();
    let t = wait_for("remote telemetry through the TUI's source", || {
        updates.clear();
        source.poll(&mut updates).unwrap();
        updates.iter().find_map(|u| match u {
            Update::Telemetry(t) => Some(*t),
            _ => None,
        })
    });
    assert!(t.has(cdpr_rt::msgs::Telemetry::ESTIMATE_VALID));
    let mut state = cdpr_tui::AppState::new(&cdpr_model::Robot::default_robot(), cdpr_tui::Mode::Monitor);
    state.on_telemetry(&t, 0.0);
    let screen = cdpr_tui::render_to_buffer(&state, 160, 48);
    let text: String = screen.content().iter().map(|c| c.symbol()).collect();
    assert!(text.contains("Tensions") && text.contains("Health"), "{text}");

    // The Python operator example drives it (CI installs eclipse-zenoh; elsewhere it may be absent).
    let has_zenoh = Command::new("python3")
        .args(["-c", "import zenoh"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if has_zenoh {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python/remote_operator.py");
        let out = Command::new("python3")
            .arg(&script)
            .args(["--endpoint", ep, "--robot", "creator"])
            .output()
            .unwrap();
        let text = format!(
            "{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out.status.success(), "remote_operator.py failed:\n{text}");
        assert!(text.contains("plate commanded x moved"), "{text}");
    } else {
        assert!(
            std::env::var_os("CDPR_REQUIRE_PYTHON").is_none(),
            "CDPR_REQUIRE_PYTHON is set but `import zenoh` fails: pip install eclipse-zenoh==1.10.2"
        );
        eprintln!("skipping the Python operator: `import zenoh` failed (pip install eclipse-zenoh==1.10.2)");
    }

    // The built-in trajectories play; an unknown one fails the command (it used to print
    // the rejection for as long as asked and exit 0).
    let teleop = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_cdpr"))
            .current_dir(&dir)
            .args(["teleop", "-e", ep, "--operator", "tr"])
            .args(args)
            .output()
            .unwrap()
    };
    // ... and the robot says which ones it has, with their durations.
    let o = teleop(&["trajectories"]);
    let list = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["trajectory1", "trajectory2", "trajectory3", "workspace-tour"] {
        let line = list
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} not listed:\n{list}"));
        assert!(line.trim_end().ends_with(" s"), "{line}");
    }
    let o = teleop(&["trajectory", "trajectory2", "--for", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = teleop(&["trajectory", "no_such", "--for", "30"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("refused") && err.contains("unknown_trajectory"),
        "{err}"
    );

    // `cdpr teleop watch | head -1`: the reader goes after one line; teleop ends quietly
    // (it used to panic on the broken pipe, exit 101).
    let mut watch = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(["teleop", "-e", ep, "watch", "--for", "30"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(watch.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(
        first.starts_with("seq ") && first.contains("sphere rad/s des"),
        "{first}"
    );
    let out = watch.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && !err.contains("panicked"),
        "{:?}: {err}",
        out.status
    );

    assert!(up.stop("INT"), "cdpr up did not exit cleanly:\n{}", up.log());
    let log = up.log();
    assert!(log.contains("cdpr up: stopped"), "{log}");
    for child in ["core", "sim", "bridge"] {
        let l = std::fs::read_to_string(logs.join(format!("{child}.log"))).unwrap();
        assert!(l.contains("stopped"), "{child} did not stop cleanly:\n{l}");
    }
}

#[test]
fn up_records_a_session_whose_replay_reproduces_every_setpoint() {
    let dir = temp_dir("up-record");
    let ep = "tcp/127.0.0.1:17632";
    let ice = cdpr_testing::isolated_config("up-record").unwrap();
    let prefix = ice.global.prefix.to_string();
    let file = dir.join("session.mcap");
    let logs = dir.join("children");
    let mut up = Proc::spawn(
        "up",
        &[
            "up",
            "--headless",
            "-l",
            ep,
            "--iceoryx-prefix",
            &prefix,
            "--record",
            file.to_str().unwrap(),
            "--log-dir",
            logs.to_str().unwrap(),
        ],
        &dir,
    );
    wait_for("`cdpr up` to be ready", || {
        up.log().contains("Ctrl-C stops everything").then_some(())
    });
    let config = ZenohOptions::connect_to(ep).build(Role::Client).unwrap();
    let op = std::sync::Arc::new(Client::connect(config, "creator", Some("rec")).unwrap());
    let guard = op.keep_control(2.0).unwrap();
    let state = op.state().unwrap();
    let start = std::time::Instant::now();
    while start.elapsed() < Duration::from_millis(1500) {
        op.velocity([0.05, 0.0, 0.0], [0.0, 0.0, 0.3]).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    let moved = state.drain().pop().unwrap();
    assert_eq!(moved.mode, "velocity");
    drop(guard);
    assert!(up.stop("INT"), "{}", up.log());

    let out = Command::new(env!("CARGO_BIN_EXE_cdpr"))
        .args(["replay", file.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let compared = r["setpoints_compared"].as_u64().unwrap();
    assert!(compared > 1000, "{r}");
    assert!(r["plan"]["commands_by_telemetry"].as_u64().unwrap() > 0, "{r}");
    assert_eq!(r["setpoints_identical"].as_u64().unwrap(), compared, "{r}");
}
