use super::*;
use crate::cdr::CdrReader;
use cdpr_model::geometry::rotation::rot_rpy;

fn sample(ns: u64) -> Telemetry {
    let r = rot_rpy(0.1, -0.05, 0.3);
    Telemetry {
        timestamp_ns: ns,
        flags: Telemetry::ESTIMATE_VALID | Telemetry::TENSIONS_MEASURED_VALID,
        estimated_position: [2.0, 1.5, 1.2],
        estimated_orientation: quaternion_of(&r),
        tensions_measured: [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0],
        motor_positions_measured: [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7],
        motor_rates_commanded: [0.01; N_CABLES],
        wheel_rates: [1.0, -2.0, 3.0],
        ..Telemetry::default()
    }
}

fn collect(out: &mut Outbound, t: &Telemetry) -> Vec<(Topic, Vec<u8>)> {
    let mut v = Vec::new();
    out.on_telemetry(t, 1_700_000_000_000_000_000, &mut |topic, b| {
        v.push((topic, b.to_vec()))
    });
    v
}

fn get(v: &[(Topic, Vec<u8>)], topic: Topic) -> Option<&[u8]> {
    v.iter().find(|(t, _)| *t == topic).map(|(_, b)| b.as_slice())
}

struct JointState {
    names: Vec<String>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

fn f64_seq(r: &mut CdrReader<'_>) -> Vec<f64> {
    let n = r.u32("n").unwrap();
    (0..n).map(|_| r.f64("x").unwrap()).collect()
}

fn joint_state(b: &[u8]) -> JointState {
    let mut r = CdrReader::new(b).unwrap();
    r.i32("sec").unwrap();
    r.u32("nanosec").unwrap();
    assert_eq!(r.string("frame_id").unwrap(), "");
    let n = r.u32("name").unwrap();
    let names = (0..n).map(|_| r.string("name").unwrap().to_string()).collect();
    let js = JointState {
        names,
        position: f64_seq(&mut r),
        velocity: f64_seq(&mut r),
        effort: f64_seq(&mut r),
    };
    r.finish().unwrap();
    js
}

#[test]
fn joint_states_carry_cables_and_wheels_in_si_units() {
    let robot = Robot::default_robot();
    let mut out = Outbound::new(&robot);
    collect(&mut out, &sample(0));
    let v = collect(&mut out, &sample(10_000_000));
    let js = joint_state(get(&v, Topic::JointStates).unwrap());
    assert_eq!(js.names.len(), 11);
    assert_eq!(js.names[0], "winch_1");
    assert_eq!(js.names[10], "wheel_3_joint");
    let t = sample(0);
    for i in 0..N_CABLES {
        assert_eq!(js.position[i], t.motor_positions_measured[i]);
        assert_eq!(js.effort[i], t.tensions_measured[i]);
        assert_eq!(js.velocity[i], 0.01, "commanded rates without feedback");
    }
    for k in 0..3 {
        // 10 ms of the commanded wheel rate.
        assert!(
            (js.position[8 + k] - 0.01 * t.wheel_rates[k]).abs() < 1e-12,
            "{:?}",
            js.position
        );
        let [i, j] = robot.loops[k];
        let tau = robot.drum_radius * (t.tensions_measured[i] - t.tensions_measured[j]);
        assert!((js.effort[8 + k] - tau).abs() < 1e-12);
    }
    // With the drive's feedback, the measured rates.
    let f = DriveFeedback {
        motor_rates: [0.5; N_CABLES],
        ..DriveFeedback::default()
    };
    out.on_feedback(&f);
    let v = collect(&mut out, &sample(20_000_000));
    assert_eq!(joint_state(get(&v, Topic::JointStates).unwrap()).velocity[0], 0.5);
}

fn transforms(b: &[u8]) -> Vec<(String, String, [f64; 3], [f64; 4])> {
    let mut r = CdrReader::new(b).unwrap();
    let n = r.u32("n").unwrap();
    let v = (0..n)
        .map(|_| {
            r.i32("sec").unwrap();
            r.u32("nsec").unwrap();
            let parent = r.string("parent").unwrap().to_string();
            let child = r.string("child").unwrap().to_string();
            let t = r.f64x3(["x", "y", "z"]).unwrap();
            let q = [
                r.f64("qx").unwrap(),
                r.f64("qy").unwrap(),
                r.f64("qz").unwrap(),
                r.f64("qw").unwrap(),
            ];
            (parent, child, t, q)
        })
        .collect();
    r.finish().unwrap();
    v
}

#[test]
fn tf_puts_the_plate_at_its_estimate_and_the_sphere_at_its_imu_orientation() {
    let robot = Robot::default_robot();
    let mut out = Outbound::new(&robot);
    let rs = rot_rpy(0.7, 0.2, -1.0);
    let f = DriveFeedback {
        valid: DriveFeedback::IMU_ORIENTATION,
        imu_orientation: quaternion_of(&rs),
        ..DriveFeedback::default()
    };
    out.on_feedback(&f);
    let t = sample(0);
    let v = collect(&mut out, &t);
    let tf = transforms(get(&v, Topic::Tf).unwrap());
    assert_eq!((tf[0].0.as_str(), tf[0].1.as_str()), ("world", "plate"));
    assert_eq!(tf[0].2, t.estimated_position);
    let q = &tf[0].3;
    assert_eq!(
        matrix_of(&[q[3], q[0], q[1], q[2]]),
        matrix_of(&t.estimated_orientation)
    );
    assert_eq!((tf[1].0.as_str(), tf[1].1.as_str()), ("plate", "sphere"));
    // world → plate → sphere composes to the IMU's 0R2.
    let qs = &tf[1].3;
    let composed = matrix_of(&t.estimated_orientation) * matrix_of(&[qs[3], qs[0], qs[1], qs[2]]);
    assert!((composed - rs).norm() < 1e-12, "{composed} vs {rs}");
}

#[test]
fn cables_go_out_at_most_at_20_hz_from_exit_to_anchor() {
    let robot = Robot::default_robot();
    let mut out = Outbound::new(&robot);
    let n = |v: &[(Topic, Vec<u8>)]| v.iter().filter(|(t, _)| *t == Topic::Cables).count();
    assert_eq!(n(&collect(&mut out, &sample(0))), 1);
    assert_eq!(n(&collect(&mut out, &sample(10_000_000))), 0);
    let v = collect(&mut out, &sample(60_000_000));
    assert_eq!(n(&v), 1);
    // The first marker: id 1, a LINE_LIST from A1 to the plate's B1.
    let b = get(&v, Topic::Cables).unwrap();
    let mut r = CdrReader::new(b).unwrap();
    assert_eq!(r.u32("markers").unwrap(), 8);
    r.i32("sec").unwrap();
    r.u32("nsec").unwrap();
    assert_eq!(r.string("frame").unwrap(), "world");
    assert_eq!(r.string("ns").unwrap(), "cables");
    assert_eq!(
        (r.i32("id").unwrap(), r.i32("type").unwrap()),
        (1, MARKER_TYPE_LINE_LIST)
    );
    r.i32("action").unwrap();
    // pose (7) and scale (3)
    for _ in 0..10 {
        r.f64("pose, scale").unwrap();
    }
    for _ in 0..4 {
        r.u32("color").unwrap();
    }
    r.i32("lifetime").unwrap();
    r.u32("lifetime").unwrap();
    r.u8("frame_locked").unwrap();
    assert_eq!(r.u32("points").unwrap(), 2);
    let a = r.f64x3(["x", "y", "z"]).unwrap();
    let bb = r.f64x3(["x", "y", "z"]).unwrap();
    assert_eq!(a, <[f64; 3]>::from(robot.a[0]));
    let t = sample(0);
    let want = Vector3::from(t.estimated_position) + matrix_of(&t.estimated_orientation) * robot.b[0];
    assert!((Vector3::from(bb) - want).norm() < 1e-12);
}

const MARKER_TYPE_LINE_LIST: i32 = msgs::MARKER_LINE_LIST;

#[test]
fn statics_are_the_fixed_frames_and_the_urdf() {
    let robot = Robot::default_robot();
    let mut out = Outbound::new(&robot);
    let mut v = Vec::new();
    out.statics(0, &mut |t, b| v.push((t, b.to_vec())));
    let st = transforms(get(&v, Topic::TfStatic).unwrap());
    assert_eq!(st.len(), 1 + 16 + 1 + 3);
    assert!(st
        .iter()
        .any(|(p, c, t, _)| p == "world" && c == "exit_8" && *t == <[f64; 3]>::from(robot.a[7])));
    let mut r = CdrReader::new(get(&v, Topic::RobotDescription).unwrap()).unwrap();
    assert!(r.string("data").unwrap().contains("<robot name=\"creator\">"));
}

#[test]
fn theta_e_without_a_measured_tilt_says_nan() {
    let mut out = Outbound::new(&Robot::default_robot());
    let v = collect(&mut out, &sample(0));
    let b = get(&v, Topic::ThetaE).unwrap();
    let last = f64::from_le_bytes(b[b.len() - 8..].try_into().unwrap());
    assert!(last.is_nan());
    assert!(
        get(&v, Topic::SphereRate).is_none(),
        "no measured rate, no sample"
    );
}
