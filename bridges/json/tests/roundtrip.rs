//! msg → JSON → bytes → JSON → msg gives the message back bit for bit, for random valid
//! messages; and the documented fallbacks for values this version does not understand.

mod common;

use cdpr_json::*;
use cdpr_msgs::{CommandMode, DriveFeedback, DriveSetpoint, Event, EventKind, OperatorCommand, Reason};
use cdpr_msgs::{SafetyState, Telemetry};
use proptest::prelude::*;
use proptest::sample::select;

/// Any finite f64, including -0.0, subnormals and the extremes.
fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::*;
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn floats(n: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(finite(), n)
}

/// Takes the next `N` values.
fn take<const N: usize>(it: &mut impl Iterator<Item = f64>) -> [f64; N] {
    std::array::from_fn(|_| it.next().unwrap())
}

fn id(max: usize) -> impl Strategy<Value = Option<String>> {
    let pattern = if max == 16 {
        "[A-Za-z0-9_-]{1,16}"
    } else {
        "[A-Za-z0-9_-]{1,32}"
    };
    proptest::option::of(proptest::string::string_regex(pattern).unwrap())
}

fn pad<const N: usize>(s: &Option<String>) -> [u8; N] {
    let mut out = [0; N];
    if let Some(s) = s {
        out[..s.len()].copy_from_slice(s.as_bytes());
    }
    out
}

/// Through JSON bytes and back; `Debug` equality as well as `==`, because `==` on floats
/// does not tell `-0.0` from `0.0` and `Debug` prints every finite f64 distinctly.
fn round_trip<M, J>(msg: &M) -> M
where
    M: std::fmt::Debug + PartialEq,
    J: for<'a> From<&'a M> + serde::Serialize + serde::de::DeserializeOwned + std::fmt::Debug + PartialEq,
    for<'a> M: TryFrom<&'a J, Error = DecodeError>,
{
    let json = J::from(msg);
    let bytes = encode(&json);
    let back: J = decode(&bytes).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&bytes)));
    assert_eq!(back, json);
    let out = M::try_from(&back).unwrap();
    assert_eq!(format!("{out:?}"), format!("{msg:?}"));
    assert_eq!(&out, msg);
    out
}

prop_compose! {
    fn telemetry()(f in floats(67), ints in proptest::collection::vec(any::<u64>(), 4),
        seqs in proptest::collection::vec(any::<u32>(), 4), flags in 0..=Telemetry::KNOWN_FLAGS,
        mode in select(CommandMode::ALL), state in select(SafetyState::ALL),
        reason in select(Reason::ALL), source in id(16)) -> Telemetry {
        let mut it = f.into_iter();
        let mut t = Telemetry {
            timestamp_ns: ints[0], sequence: seqs[0], mode: mode.code(), safety_state: state.code(),
            reason: reason.code(), flags, command_sequence: seqs[1], feedback_sequence: seqs[2],
            overruns: seqs[3], source_id: pad(&source),
            commanded_position: take(&mut it), commanded_orientation: take(&mut it),
            estimated_position: take(&mut it), estimated_orientation: take(&mut it),
            theta_e: it.next().unwrap(), tilt_predicted: it.next().unwrap(), tilt_measured: it.next().unwrap(),
            tensions: take(&mut it), tensions_measured: take(&mut it), tension_margin: it.next().unwrap(),
            sphere_rate_desired: take(&mut it), sphere_rate_measured: take(&mut it), wheel_rates: take(&mut it),
            motor_positions_commanded: take(&mut it), motor_rates_commanded: take(&mut it),
            motor_positions_measured: take(&mut it), period_ns: ints[1], jitter_ns: ints[2], compute_ns: ints[3],
        };
        assert!(it.next().is_none());
        // Blocks whose valid bit is clear are zero, as the core writes them.
        if !t.has(Telemetry::TILT_MEASURED_VALID) { t.tilt_measured = 0.0; }
        if !t.has(Telemetry::TENSIONS_MEASURED_VALID) { t.tensions_measured = [0.0; 8]; }
        if !t.has(Telemetry::SPHERE_RATE_MEASURED_VALID) { t.sphere_rate_measured = [0.0; 3]; }
        t
    }
}

prop_compose! {
    fn event()(ts in any::<u64>(), seqs in any::<(u32, u32)>(), kind in select(EventKind::ALL),
        reason in select(Reason::ALL), modes in proptest::option::of(select(CommandMode::ALL)),
        prev in proptest::option::of(select(CommandMode::ALL)),
        states in proptest::option::of(select(SafetyState::ALL)),
        prev_state in proptest::option::of(select(SafetyState::ALL)),
        source in id(16), field in proptest::option::of("[a-z_]{1,20}(\\[[0-7]\\])?")) -> Event {
        Event {
            timestamp_ns: ts, sequence: seqs.0, kind: kind.code(), reason: reason.code(),
            command_sequence: seqs.1, mode: modes.map_or(0, |m| m.code()),
            previous_mode: prev.map_or(0, |m| m.code()), safety_state: states.map_or(0, |s| s.code()),
            previous_safety_state: prev_state.map_or(0, |s| s.code()), source_id: pad(&source),
            field: pad(&field),
        }
    }
}

prop_compose! {
    fn command()(f in floats(21), ts in any::<u64>(), seq in any::<u32>(), mode in select(CommandMode::ALL),
        flags in 0..=OperatorCommand::KNOWN_FLAGS, source in id(16), traj in id(32)) -> OperatorCommand {
        let mut it = f.into_iter();
        let mut c = OperatorCommand {
            timestamp_ns: ts, sequence: seq, mode: mode.code(), source_id: pad(&source), flags, reserved: 0,
            plate_linear_velocity: take(&mut it), plate_angular_velocity: take(&mut it),
            sphere_angular_velocity: take(&mut it), plate_position: take(&mut it),
            plate_orientation: take(&mut it), sphere_orientation: take(&mut it), duration_s: it.next().unwrap(),
            trajectory: pad(&traj),
        };
        if flags & OperatorCommand::PLATE_ORIENTATION == 0 { c.plate_orientation = [1.0, 0.0, 0.0, 0.0]; }
        if flags & OperatorCommand::SPHERE_ORIENTATION == 0 { c.sphere_orientation = [1.0, 0.0, 0.0, 0.0]; }
        c
    }
}

prop_compose! {
    fn setpoint()(f in floats(16), ts in any::<u64>(), seqs in any::<(u32, u32)>(), enable in any::<bool>())
        -> DriveSetpoint {
        let mut it = f.into_iter();
        DriveSetpoint {
            timestamp_ns: ts, sequence: seqs.0, feedback_sequence: seqs.1,
            flags: if enable { DriveSetpoint::ENABLE } else { 0 }, reserved: 0,
            motor_positions: take(&mut it), motor_rates: take(&mut it),
        }
    }
}

prop_compose! {
    fn feedback()(f in floats(34), ts in any::<u64>(), seqs in any::<(u32, u32, u32)>(),
        valid in 0..=DriveFeedback::KNOWN_VALID) -> DriveFeedback {
        let mut it = f.into_iter();
        let mut d = DriveFeedback {
            timestamp_ns: ts, sequence: seqs.0, setpoint_sequence: seqs.1, valid, fault: seqs.2,
            motor_positions: take(&mut it), motor_rates: take(&mut it), tensions: take(&mut it),
            imu_gyro: take(&mut it), imu_accel: take(&mut it), imu_orientation: take(&mut it),
        };
        if valid & DriveFeedback::TENSIONS == 0 { d.tensions = [0.0; 8]; }
        if valid & DriveFeedback::IMU_GYRO == 0 { d.imu_gyro = [0.0; 3]; }
        if valid & DriveFeedback::IMU_ACCEL == 0 { d.imu_accel = [0.0; 3]; }
        if valid & DriveFeedback::IMU_ORIENTATION == 0 { d.imu_orientation = [1.0, 0.0, 0.0, 0.0]; }
        d
    }
}

proptest! {
    #[test]
    fn telemetry_round_trips(t in telemetry()) {
        round_trip::<Telemetry, TelemetryJson>(&t);
        let tensions = TensionsJson::from(&t);
        prop_assert_eq!(tensions.tensions_measured.is_some(), t.has(Telemetry::TENSIONS_MEASURED_VALID));
        prop_assert_eq!(decode::<TensionsJson>(&encode(&tensions)).unwrap(), tensions);
    }

    #[test]
    fn event_round_trips(e in event()) {
        round_trip::<Event, EventJson>(&e);
    }

    #[test]
    fn command_round_trips(c in command()) {
        round_trip::<OperatorCommand, OperatorCommandJson>(&c);
    }

    #[test]
    fn setpoint_round_trips(s in setpoint()) {
        round_trip::<DriveSetpoint, DriveSetpointJson>(&s);
    }

    #[test]
    fn feedback_round_trips(f in feedback()) {
        round_trip::<DriveFeedback, DriveFeedbackJson>(&f);
    }
}

#[test]
fn fixed_examples_round_trip() {
    round_trip::<Telemetry, TelemetryJson>(&common::telemetry());
    round_trip::<Event, EventJson>(&common::event());
    round_trip::<OperatorCommand, OperatorCommandJson>(&common::command());
    round_trip::<DriveSetpoint, DriveSetpointJson>(&common::setpoint());
    round_trip::<DriveFeedback, DriveFeedbackJson>(&common::feedback());
}

#[test]
fn flags_become_named_booleans_and_options() {
    let mut t = common::telemetry();
    t.set(Telemetry::PLAYBACK, false);
    t.set(Telemetry::TENSIONS_MEASURED_VALID, false);
    let j = TelemetryJson::from(&t);
    assert!(j.feasible && j.compensation_active && j.estimate_valid && !j.playback);
    assert_eq!(j.tensions_measured, None);
    assert_eq!(j.sphere_rate_measured, Some([0.1, 0.2, -0.3]));
    assert_eq!(
        (j.mode.as_str(), j.safety_state.as_str(), j.reason.as_str()),
        ("velocity", "ok", "none")
    );
    assert_eq!(j.source_id.as_deref(), Some("alice"));
    let text = String::from_utf8(encode(&j)).unwrap();
    assert!(text.contains(r#""tensions_measured":null"#), "{text}");
    assert!(!text.contains("unknown_flags"), "{text}");
}

#[test]
fn unknown_codes_show_and_are_refused_back() {
    let t = Telemetry {
        safety_state: 77,
        ..Telemetry::default()
    };
    let j = TelemetryJson::from(&t);
    assert_eq!(
        (j.mode.as_str(), j.safety_state.as_str()),
        ("unknown:0", "unknown:77")
    );
    let e = Telemetry::try_from(&j).unwrap_err();
    assert_eq!(
        (e.field.as_str(), e.kind),
        ("mode", DecodeErrorKind::InvalidValue)
    );

    let mut ev = common::event();
    ev.kind = 1000;
    let j = EventJson::from(&ev);
    assert_eq!(j.kind, "unknown:1000");
    assert_eq!(Event::try_from(&j).unwrap_err().field, "kind");
    let mut ev = common::event();
    ev.previous_safety_state = 9;
    assert_eq!(
        Event::try_from(&EventJson::from(&ev)).unwrap_err().field,
        "previous_safety_state"
    );
}

#[test]
fn unknown_bits_show_and_are_refused_back() {
    let mut t = common::telemetry();
    t.flags |= 1 << 20;
    let j = TelemetryJson::from(&t);
    assert_eq!(j.unknown_flags, Some(1 << 20));
    assert!(j.feasible);
    assert_eq!(Telemetry::try_from(&j).unwrap_err().field, "unknown_flags");

    let mut f = common::feedback();
    f.valid |= 1 << 4;
    assert_eq!(DriveFeedbackJson::from(&f).unknown_flags, Some(1 << 4));
    let mut s = common::setpoint();
    s.flags |= 1 << 1;
    assert_eq!(
        DriveSetpoint::try_from(&DriveSetpointJson::from(&s))
            .unwrap_err()
            .field,
        "unknown_flags"
    );
    let mut c = common::command();
    c.flags |= 1 << 2;
    assert_eq!(
        OperatorCommand::try_from(&OperatorCommandJson::from(&c))
            .unwrap_err()
            .field,
        "unknown_flags"
    );
}

#[test]
fn malformed_ids_read_as_absent_and_bad_ids_are_refused() {
    let mut c = common::command();
    c.source_id[2] = b'/';
    let j = OperatorCommandJson::from(&c);
    assert_eq!(j.source_id, None);
    assert_eq!(j.trajectory, None);

    let mut j = OperatorCommandJson::from(&common::command());
    j.source_id = Some("a b".into());
    assert_eq!(OperatorCommand::try_from(&j).unwrap_err().field, "source_id");
    j.source_id = Some("alice".into());
    j.trajectory = Some("../etc".into());
    assert_eq!(OperatorCommand::try_from(&j).unwrap_err().field, "trajectory");

    let mut e = EventJson::from(&common::event());
    e.field = Some("x".repeat(33));
    assert_eq!(Event::try_from(&e).unwrap_err().field, "field");
    e.field = Some(String::new());
    assert_eq!(Event::try_from(&e).unwrap_err().field, "field");
}

#[test]
fn event_message_is_none_from_the_core_and_ignored_back() {
    let mut j = EventJson::from(&common::event());
    assert_eq!(j.message, None);
    assert_eq!(j.field.as_deref(), Some("plate_linear_velocity[1]"));
    assert_eq!(j.mode.as_deref(), Some("hold"));
    j.message = Some("too fast".into());
    assert_eq!(Event::try_from(&j).unwrap(), common::event());

    let plain = EventJson::from(&Event::new(EventKind::EstopLatched, Reason::Estop, 1, 2));
    assert_eq!(
        (plain.mode, plain.safety_state, plain.source_id, plain.field),
        (None, None, None, None)
    );
}

#[test]
fn non_finite_floats_do_not_survive_json() {
    let mut s = common::setpoint();
    s.motor_rates[3] = f64::NAN;
    let bytes = encode(&DriveSetpointJson::from(&s));
    let e = decode::<DriveSetpointJson>(&bytes).unwrap_err();
    assert_eq!(
        (e.field.as_str(), e.kind),
        ("motor_rates[3]", DecodeErrorKind::WrongType)
    );
}
