//! The robot on a ROS 2 graph, as a ROS 2 user meets it: `cdpr up --headless --ros2`, and
//! a ROS 2 node that is not cdpr's (tests/ros2/ros2_client.py: eclipse-zenoh for the
//! transport, the `rosbags` CDR serializer for the messages, `xxhash` for GIDs — the
//! wire format of rmw_zenoh, written from its documentation, not from cdpr's code).
//!
//! Checked: the node and its endpoints from the liveliness tokens (names, types, RIHS01
//! hashes, QoS); every topic decodes, with rmw_zenoh's attachment (sequence rising, the
//! GID of the publisher's token); the latched topics reach a late subscriber; the URDF
//! parses with every link and joint; the diagnostics; control through the Trigger
//! services, bound to the caller's session; a CDR Twist on cmd_vel moves the simulated
//! plate (ground truth) and the /tf estimate follows it; a malformed Twist and one from a
//! session without control are refused and announced.

mod support;

use std::path::Path;
use std::process::Command;
use support::{python_has, temp_dir, up_headless};

#[test]
fn a_ros2_node_sees_drives_and_is_refused_like_any_operator() {
    if !python_has("zenoh, rosbags, xxhash", "eclipse-zenoh rosbags xxhash") {
        return;
    }
    let dir = temp_dir("ros2-node");
    let ep = "tcp/127.0.0.1:17861";
    let mut up = up_headless("ros2-node", ep, &["--ros2"], &dir);
    assert!(up.log().contains("ROS 2:    node cdpr_creator"), "{}", up.log());

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/ros2_client.py");
    let out = Command::new("python3")
        .arg(&script)
        .args([ep, "creator"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "ros2_client.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stdout)));
    eprintln!("{s:#}");

    // The graph: `ros2 node list`, `ros2 topic list -t`, `ros2 service list`.
    assert_eq!(s["node"]["name"], "cdpr_creator");
    assert_eq!(s["node"]["namespace"], "/cdpr/creator");
    let ep_ = |name: &str| s["endpoints"][name].clone();
    let expect = [
        (
            "/cdpr/creator/joint_states",
            "MP",
            "sensor_msgs::msg::dds_::JointState_",
        ),
        ("/tf", "MP", "tf2_msgs::msg::dds_::TFMessage_"),
        ("/tf_static", "MP", "tf2_msgs::msg::dds_::TFMessage_"),
        (
            "/cdpr/creator/robot_description",
            "MP",
            "std_msgs::msg::dds_::String_",
        ),
        (
            "/cdpr/creator/cables",
            "MP",
            "visualization_msgs::msg::dds_::MarkerArray_",
        ),
        (
            "/diagnostics",
            "MP",
            "diagnostic_msgs::msg::dds_::DiagnosticArray_",
        ),
        ("/cdpr/creator/cmd_vel", "MS", "geometry_msgs::msg::dds_::Twist_"),
        (
            "/cdpr/creator/cmd_vel_stamped",
            "MS",
            "geometry_msgs::msg::dds_::TwistStamped_",
        ),
        (
            "/cdpr/creator/sphere_cmd_vel",
            "MS",
            "geometry_msgs::msg::dds_::Vector3_",
        ),
        (
            "/cdpr/creator/acquire_control",
            "SS",
            "std_srvs::srv::dds_::Trigger_",
        ),
        (
            "/cdpr/creator/release_control",
            "SS",
            "std_srvs::srv::dds_::Trigger_",
        ),
        ("/cdpr/creator/estop", "SS", "std_srvs::srv::dds_::Trigger_"),
        ("/cdpr/creator/reset", "SS", "std_srvs::srv::dds_::Trigger_"),
    ];
    for (name, kind, ty) in expect {
        let e = ep_(name);
        assert_eq!(
            (e["kind"].as_str(), e["type"].as_str()),
            (Some(kind), Some(ty)),
            "{name}: {e}"
        );
    }
    // The type hashes are the published ones (cdpr_ros2::msgs tests them against an
    // independent computation too).
    assert_eq!(
        ep_("/cdpr/creator/joint_states")["hash"],
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    );
    assert_eq!(
        ep_("/tf_static")["qos"],
        ":1:,1:,:,:,,",
        "latched: transient local, depth 1"
    );

    // Every topic decodes with rosbags and carries rmw_zenoh's attachment.
    for (name, latched) in [
        ("/cdpr/creator/joint_states", false),
        ("/tf", false),
        ("/cdpr/creator/cables", false),
        ("/diagnostics", false),
        ("/cdpr/creator/tensions", false),
        ("/cdpr/creator/sphere_rate_desired", false),
        ("/tf_static", true),
        ("/cdpr/creator/robot_description", true),
    ] {
        let t = &s["topics"][name];
        assert!(t["n"].as_u64().unwrap_or(0) > 0, "{name}: nothing received: {t}");
        assert_eq!(t["errors"], serde_json::json!([]), "{name}");
        assert_eq!(t["attachments_ok"], true, "{name}: {t}");
        assert_eq!(t["gid_matches_token"], true, "{name}: {t}");
        if latched {
            // Published once before the client started: it came from the cache (once per
            // query the subscriber made: its start and the publisher it then detected).
            assert_eq!(t["seqs_distinct"], 1, "{name}: {t}");
        } else {
            assert_eq!(t["seq_increasing"], true, "{name}: {t}");
        }
    }
    let js = &s["joint_states"];
    let names: Vec<&str> = js["name"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 11);
    assert_eq!(
        (names[0], names[7], names[8]),
        ("winch_1", "winch_8", "wheel_1_joint")
    );
    for i in 0..8 {
        let t = js["effort"][i].as_f64().unwrap();
        assert!(t > 0.0 && t < 1000.0, "winch {i} tension {t} N");
    }
    let tf = s["tf"].to_string();
    assert!(
        tf.contains(r#"["world","plate""#) && tf.contains(r#"["plate","sphere""#),
        "{tf}"
    );
    let st = s["tf_static"].to_string();
    for i in 1..=8 {
        assert!(st.contains(&format!(r#"["world","exit_{i}"]"#)), "{st}");
    }
    let links = s["urdf"]["links"].to_string();
    for l in [
        "world", "frame", "plate", "wrist", "sphere", "exit_8", "anchor_8", "wheel_3",
    ] {
        assert!(links.contains(&format!("\"{l}\"")), "no link {l}: {links}");
    }
    assert!(
        s["urdf"]["joints"]
            .to_string()
            .contains(r#"["plate_joint","floating","world","plate"]"#),
        "{}",
        s["urdf"]["joints"]
    );
    let cables = s["cables"].as_array().unwrap();
    assert_eq!(cables.len(), 8);
    assert!(
        cables.iter().all(|c| c["type"] == 5 && c["points"] == 2),
        "{cables:?}"
    );
    let diag = s["diagnostics"].to_string();
    assert!(
        diag.contains("cdpr creator: control loop") && diag.contains("cdpr creator: bridge link"),
        "{diag}"
    );

    // The rviz config shows topics the node has.
    for t in s["rviz_topics"].as_array().unwrap() {
        let t = t.as_str().unwrap();
        assert_eq!(
            s["endpoints"][t]["kind"], "MP",
            "configs/ros2/cdpr.rviz shows {t}, which the node does not publish"
        );
    }

    // Control through the services, and motion through cmd_vel.
    let acq = &s["acquire"];
    assert_eq!(acq["success"], true, "{acq}");
    assert_eq!(
        (acq["seq_echoed"].as_bool(), acq["gid_echoed"].as_bool()),
        (Some(true), Some(true))
    );
    let (a, b) = (&s["plate_start"], &s["plate_end"]);
    let dx = b[0].as_f64().unwrap() - a[0].as_f64().unwrap();
    assert!(
        dx > 0.1,
        "the plate moved {dx} m in x (0.1 m/s for 2 s commanded): {a} -> {b}"
    );
    let off = s["tf_vs_truth_mm"].as_f64().unwrap();
    assert!(off < 5.0, "/tf's plate is {off} mm from the true one");
    assert_eq!(s["release"]["success"], true, "{}", s["release"]);

    // Refusals, announced like any operator's.
    let events = s["events"].as_array().unwrap();
    let me = s["my_operator"].as_str().unwrap();
    let rejected = |pred: &dyn Fn(&serde_json::Value) -> bool| {
        events.iter().any(|e| e[0] == "command_rejected" && pred(e))
    };
    assert!(
        rejected(&|e| e[3]
            .as_str()
            .is_some_and(|m| m.contains("CDR geometry_msgs/msg/Twist"))),
        "the malformed Twist was not announced: {events:?}"
    );
    assert!(
        rejected(&|e| e[1] == "rejected_not_in_control"
            && e[2].as_str().is_some_and(|o| o.starts_with("ros2_") && o != me)),
        "the other session's Twist was not refused: {events:?}"
    );
    assert!(up.stop("INT"), "cdpr up did not exit cleanly:\n{}", up.log());
}

/// examples/ros2/cdpr_teleop_relay.py (what lets an unchanged teleop_twist_joy drive the
/// robot): its decisions, without ROS (tests/ros2/relay_test.py).
#[test]
fn the_teleop_relay_takes_control_as_documented() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2/relay_test.py");
    let out = match Command::new("python3").arg(&script).output() {
        Ok(o) => o,
        Err(e) if std::env::var_os("CDPR_REQUIRE_PYTHON").is_none() => {
            eprintln!("skipped: no python3 ({e})");
            return;
        }
        Err(e) => panic!("python3: {e}"),
    };
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
