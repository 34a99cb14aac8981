//! Byte layouts checked against docs/ros2-wire-notes.md §6 (byte-identical there to the
//! `rosbags` Jazzy serializer), and the hashes against an independent computation.

use super::*;

fn le(v: f64) -> [u8; 8] {
    v.to_le_bytes()
}

#[test]
fn joint_state_of_two_joints_matches_the_worked_layout() {
    let mut w = CdrWriter::new();
    joint_state(
        &mut w,
        Stamp { sec: 1, nanosec: 2 },
        &["j1", "j2"],
        &[0.5, -0.5],
        &[],
        &[],
    );
    let b = w.bytes();
    assert_eq!(b.len(), 68);
    assert_eq!(
        &b[..20],
        &[0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0]
    );
    assert_eq!(&b[20..24], &[2, 0, 0, 0]);
    assert_eq!(&b[24..32], &[3, 0, 0, 0, b'j', b'1', 0, 0]);
    assert_eq!(&b[40..44], &[2, 0, 0, 0]);
    assert_eq!(&b[44..52], &le(0.5));
    assert_eq!(&b[52..60], &le(-0.5));
    assert_eq!(&b[60..68], &[0; 8]);
}

#[test]
fn tf_message_matches_the_worked_layout() {
    let mut w = CdrWriter::new();
    let t = Transform {
        stamp: Stamp { sec: 1, nanosec: 2 },
        parent: "world",
        child: "ee",
        translation: [0.1, 0.2, 0.3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
    tf_message(&mut w, &[t]);
    let b = w.bytes();
    assert_eq!(b.len(), 92);
    assert_eq!(&b[16..28], &[6, 0, 0, 0, b'w', b'o', b'r', b'l', b'd', 0, 0, 0]);
    assert_eq!(&b[28..36], &[3, 0, 0, 0, b'e', b'e', 0, 0]);
    assert_eq!(&b[36..44], &le(0.1));
    assert_eq!(&b[84..92], &le(1.0));
}

#[test]
fn float64_multi_array_matches_the_worked_layout() {
    let mut w = CdrWriter::new();
    float64_multi_array(&mut w, "x", &[1.0, 2.0, 3.0]);
    let b = w.bytes();
    assert_eq!(b.len(), 60);
    assert_eq!(&b[4..16], &[1, 0, 0, 0, 2, 0, 0, 0, b'x', 0, 0, 0]);
    assert_eq!(&b[16..32], &[3, 0, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0, 3, 0, 0, 0]);
    assert_eq!(&b[32..36], &[0; 4]);
    assert_eq!(&b[36..44], &le(1.0));
    assert_eq!(&b[52..60], &le(3.0));
}

#[test]
fn diagnostic_array_matches_the_worked_layout() {
    let mut w = CdrWriter::new();
    let s = Status {
        level: Level::Warn,
        name: "a".into(),
        message: "ok".into(),
        hardware_id: String::new(),
        values: vec![("k", "v".into())],
    };
    diagnostic_array(&mut w, Stamp { sec: 1, nanosec: 2 }, &[s]);
    let b = w.bytes();
    assert_eq!(b.len(), 70);
    assert_eq!(b[24], 1);
    assert_eq!(&b[28..34], &[2, 0, 0, 0, b'a', 0]);
    assert_eq!(&b[64..70], &[2, 0, 0, 0, b'v', 0]);
}

#[test]
fn a_line_marker_matches_the_worked_layout() {
    let mut w = CdrWriter::new();
    let m = LineMarker {
        stamp: Stamp::default(),
        frame: "world",
        ns: "c",
        id: 7,
        width: 0.01,
        points: &[[0.0; 3], [1.0, 2.0, 3.0]],
        colors: &[],
    };
    marker_array(&mut w, &[m]);
    let b = w.bytes();
    // The notes' marker is LINE_STRIP (4) with a red colour; ours is a LINE_LIST without
    // per-point colours, otherwise the same layout, 285 bytes.
    assert_eq!(b.len(), 285);
    assert_eq!(&b[36..48], &[7, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0]);
    assert_eq!(&b[48..52], &[0; 4], "pad before the pose");
    assert_eq!(&b[100..108], &le(1.0), "orientation.w");
    assert_eq!(&b[108..116], &le(0.01), "scale.x");
    assert_eq!(&b[160..164], &[2, 0, 0, 0], "points.count");
    assert_eq!(&b[188..196], &le(1.0), "p1.x");
    assert_eq!(b[284], 0);
}

#[test]
fn trigger_response_and_request() {
    let mut w = CdrWriter::new();
    trigger_response(&mut w, true, "done");
    assert_eq!(
        w.bytes(),
        [0, 1, 0, 0, 1, 0, 0, 0, 5, 0, 0, 0, b'd', b'o', b'n', b'e', 0]
    );
    decode_trigger_request(&[0, 1, 0, 0, 0]).unwrap();
    decode_trigger_request(&[0, 1, 0, 0]).unwrap();
    assert!(decode_trigger_request(&[1, 2]).is_err());
}

#[test]
fn twists_decode_and_a_short_one_names_its_field() {
    let mut w = CdrWriter::new();
    w.begin().f64s(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
    let t = decode_twist(w.bytes()).unwrap();
    assert_eq!(t.linear, [0.1, 0.2, 0.3]);
    assert_eq!(t.angular, [0.4, 0.5, 0.6]);
    let e = decode_twist(&w.bytes()[..40]).unwrap_err();
    assert_eq!(e.field(), "angular.y");

    // TwistStamped with frame "map": no pad before linear.x (68 bytes, notes §6).
    w.begin()
        .i32(1)
        .u32(2)
        .string("map")
        .f64s(&[1.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
    assert_eq!(w.bytes().len(), 68);
    let t = decode_twist_stamped(w.bytes()).unwrap();
    assert_eq!((t.linear[0], t.angular[2]), (1.0, 2.0));
    w.begin().f64s(&[1.0, 2.0, 3.0]);
    assert_eq!(decode_vector3(w.bytes()).unwrap(), [1.0, 2.0, 3.0]);
}

#[test]
fn names_follow_rmw_zenoh() {
    assert_eq!(JOINT_STATE.ros, "sensor_msgs/msg/JointState");
    assert_eq!(JOINT_STATE.dds, "sensor_msgs::msg::dds_::JointState_");
    assert_eq!(TRIGGER.dds, "std_srvs::srv::dds_::Trigger_");
    for t in ALL_TYPES {
        assert_eq!(t.hash.len(), "RIHS01_".len() + 64, "{}", t.ros);
    }
}

/// The hashes against `tests/ros2/rihs01.py`, which computes them from the message
/// definitions (REP 2011's algorithm, written independently of this crate). Skipped
/// without Python unless CDPR_REQUIRE_PYTHON is set (CI sets it).
#[test]
fn type_hashes_equal_an_independent_computation() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/ros2/rihs01.py");
    let out = match std::process::Command::new("python3").arg(script).output() {
        Ok(o) => o,
        Err(e) if std::env::var_os("CDPR_REQUIRE_PYTHON").is_none() => {
            eprintln!("skipped: no python3 ({e})");
            return;
        }
        Err(e) => panic!("python3: {e}"),
    };
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    for t in ALL_TYPES {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(t.ros))
            .unwrap_or_else(|| panic!("{} not computed", t.ros));
        let cols: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(cols[1], t.dds, "{}", t.ros);
        assert_eq!(cols[2], t.hash, "{}", t.ros);
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Whatever arrives on an input topic, the decoders answer (a value or an error
        /// naming a field), never panic, and never let a non-finite number through.
        #[test]
        fn decoders_never_panic_nor_pass_a_nan(bytes in proptest::collection::vec(any::<u8>(), 0..120)) {
            for t in [decode_twist(&bytes), decode_twist_stamped(&bytes)].into_iter().flatten() {
                prop_assert!(t.linear.iter().chain(&t.angular).all(|x| x.is_finite()));
            }
            if let Ok(v) = decode_vector3(&bytes) {
                prop_assert!(v.iter().all(|x| x.is_finite()));
            }
        }

        /// A TwistStamped with any frame name reads back as written (the padding before
        /// the twist depends on the name's length).
        #[test]
        fn twist_stamped_round_trips(frame in "[a-z_/]{0,20}", v in proptest::array::uniform6(-1e3f64..1e3)) {
            let mut w = CdrWriter::new();
            w.begin().i32(5).u32(6).string(&frame).f64s(&v);
            let t = decode_twist_stamped(w.bytes()).unwrap();
            prop_assert_eq!(t.linear, [v[0], v[1], v[2]]);
            prop_assert_eq!(t.angular, [v[3], v[4], v[5]]);
        }
    }
}
