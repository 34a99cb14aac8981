//! `cdpr up --headless` as a user runs it: it starts core + sim + bridge, says where to
//! connect, remote clients (the Rust client the TUI uses, and the Python example operator)
//! see telemetry and drive the robot, and Ctrl-C (SIGINT) stops everything cleanly.

mod support;

use cdpr_zenoh::{Client, Role, ZenohOptions};
use std::path::Path;
use std::process::Command;
use std::time::Duration;
use support::{temp_dir, wait_for, Proc};

#[test]
fn up_headless_serves_remote_clients_and_stops_on_sigint() {
    let dir = temp_dir("up");
    let ep = "tcp/127.0.0.1:17631";
    let ice = cdpr_rt::msgs::isolated_config("up-headless").unwrap();
    let prefix = ice.global.prefix.to_string();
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
            "--log-dir",
            logs.to_str().unwrap(),
        ],
        &dir,
    );
    wait_for("`cdpr up` to say where to connect", || {
        up.log().contains("Ctrl-C stops everything").then_some(())
    });
    assert!(up.log().contains(ep), "{}", up.log());

    // A remote data source (what `cdpr tui --remote` reads) sees telemetry.
    let config = ZenohOptions::connect_to(ep).build(Role::Client).unwrap();
    let observer = Client::connect(config, "creator", None).unwrap();
    let state = observer.state().unwrap();
    let t = wait_for("remote telemetry", || {
        state.recv_timeout(Duration::from_millis(200))
    });
    assert!(t.estimate_valid);
    let status = observer.status().unwrap();
    assert_eq!(status.robot, "creator");

    // The Python operator example drives it (CI installs eclipse-zenoh; elsewhere it may be absent).
    let has_zenoh = Command::new("python3")
        .args(["-c", "import zenoh"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if has_zenoh {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python/operator.py");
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
        assert!(out.status.success(), "operator.py failed:\n{text}");
        assert!(text.contains("plate commanded x moved"), "{text}");
    } else {
        assert!(
            std::env::var_os("CDPR_REQUIRE_PYTHON").is_none(),
            "CDPR_REQUIRE_PYTHON is set but `import zenoh` fails: pip install eclipse-zenoh==1.10.2"
        );
        eprintln!("skipping the Python operator: `import zenoh` failed (pip install eclipse-zenoh==1.10.2)");
    }

    assert!(up.stop("INT"), "cdpr up did not exit cleanly:\n{}", up.log());
    let log = up.log();
    assert!(log.contains("cdpr up: stopped"), "{log}");
    for child in ["core", "sim", "bridge"] {
        let l = std::fs::read_to_string(logs.join(format!("{child}.log"))).unwrap();
        assert!(l.contains("stopped"), "{child} did not stop cleanly:\n{l}");
    }
}
