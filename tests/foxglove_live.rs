//! The live 3-D view as an operator meets it: `cdpr up --headless --foxglove`, and a
//! Foxglove WebSocket client that is not cdpr's (tests/foxglove_client.py: the protocol
//! spoken by hand, payloads decoded with Google's protobuf from the advertised schemas)
//! watching from another process while the robot is driven over the remote API.
//!
//! Checked: the channels and their schemas; a scene entity per cable, and the fixed scene
//! (frame, workspace box, plate, sphere); both transforms; the shown plate and sphere
//! follow the simulator's ground truth while the plate moves and the sphere turns; events
//! arrive as Log messages (a refusal as a warning with its reason).

mod support;

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use support::{python_has, temp_dir, up_headless};

#[test]
fn a_foxglove_client_sees_the_robot_live_and_as_it_really_moves() {
    if !python_has("websockets, google.protobuf", "websockets protobuf") {
        return;
    }
    let dir = temp_dir("foxglove-live");
    let ep = "tcp/127.0.0.1:17851";
    let fox = "127.0.0.1:17852";
    let mut up = up_headless("foxglove-live", ep, &["--foxglove", fox], &dir);
    assert!(up.log().contains(&format!("ws://{fox}")), "{}", up.log());

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/foxglove_client.py");
    let mut client = Command::new("python3")
        .arg(&script)
        .args([&format!("ws://{fox}"), "creator"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(client.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "READY", "the client did not get its channels");

    let teleop = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_cdpr"))
            .args(["teleop", "-e", ep, "--operator", "fox"])
            .args(args)
            .output()
            .unwrap()
    };
    // A refusal, then real motion: 0.1 m/s along x for 2 s while the sphere turns about z.
    let o = teleop(&["velocity", "--linear", "100,0,0", "--for", "1"]);
    assert!(!o.status.success(), "an out-of-range velocity was not refused");
    let o = teleop(&[
        "velocity", "--linear", "0.1,0,0", "--sphere", "0,0,1", "--for", "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    client.stdin.take().unwrap().write_all(b"done\n").unwrap();
    line.clear();
    out.read_line(&mut line).unwrap();
    let status = client.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut client.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "foxglove_client.py failed:\n{err}");
    let s: serde_json::Value = serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line}"));
    eprintln!("{s:#}");

    // Watch only: a viewer may not publish, call services or set parameters.
    let caps = s["capabilities"].as_array().expect("serverInfo was seen");
    for c in ["clientPublish", "services", "parameters", "parametersSubscribe"] {
        assert!(
            !caps.iter().any(|x| x == c),
            "the view lets a viewer {c}: {caps:?}"
        );
    }
    let cables: Vec<String> = (1..=8).map(|i| format!("cable-{i}")).collect();
    let mut seen: Vec<String> = serde_json::from_value(s["cables"].clone()).unwrap();
    seen.sort_by_key(|id| id[6..].parse::<u32>().unwrap());
    assert_eq!(seen, cables, "one scene entity per cable");
    for id in ["frame", "workspace", "plate", "sphere", "tension-scale"] {
        assert!(
            s["fixed"].as_array().unwrap().iter().any(|f| f == id),
            "no {id}: {s}"
        );
    }
    let frames = s["frames"].to_string();
    assert!(
        frames.contains(r#"["world","plate"]"#) && frames.contains(r#"["plate","sphere"]"#),
        "{frames}"
    );
    assert!(s["telemetry"].as_u64().unwrap() > 0);

    // What the view shows is where the (simulated) robot really is.
    let travel = s["tf_travel_m"].as_f64().unwrap();
    assert!(
        travel > 0.1,
        "the shown plate did not follow the motion: {travel} m"
    );
    let off = s["max_tf_truth_mm"].as_f64().unwrap();
    assert!(off < 5.0, "the shown plate is {off} mm from the true one");
    let turn = s["sphere_turn_deg"].as_f64().unwrap();
    assert!(turn > 30.0, "the shown sphere did not turn: {turn} deg");
    let sphere_off = s["max_sphere_truth_deg"].as_f64().unwrap();
    assert!(
        sphere_off < 2.0,
        "the shown sphere is {sphere_off} deg from the true one"
    );
    assert!(
        s["anchor_max_m"].as_f64().unwrap() < 0.3,
        "a cable does not end on the plate: {s}"
    );

    // Events as Log: the bridge's refusal is a warning (level 3) naming its reason; the
    // core's mode changes are there too, each under the name of who numbered it.
    let logs = s["logs"].as_array().unwrap();
    let has = |level: u64, name: &str, text: &str| {
        logs.iter()
            .any(|l| l[0] == level && l[1] == name && l[2].as_str().unwrap().contains(text))
    };
    assert!(
        has(3, "cdpr bridge", "command_rejected (out_of_range_command)"),
        "{logs:?}"
    );
    assert!(has(2, "cdpr core", "mode hold -> velocity by fox"), "{logs:?}");
    assert!(up.stop("INT"), "cdpr up did not exit cleanly:\n{}", up.log());
}
