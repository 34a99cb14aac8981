//! Validation of the inbound messages: every non-finite field is refused with its name,
//! out-of-range fields with theirs, and valid messages pass.

use cdpr_msgs::{
    CommandLimits, CommandMode, DriveFeedback, DriveLimits, DriveSetpoint, Event, OperatorCommand, Reason,
    Rejection, FIELD_NAME_LEN,
};
use proptest::prelude::*;

fn limits() -> CommandLimits {
    CommandLimits {
        max_plate_speed: 0.5,
        max_plate_angular_speed: 0.1,
        max_sphere_angular_speed: 3.0,
        position_min: [0.2, 0.2, 0.1],
        position_max: [3.8, 3.3, 3.5],
        min_duration_s: 0.1,
        max_duration_s: 60.0,
        quaternion_tolerance: 1e-6,
    }
}

fn drive_limits() -> DriveLimits {
    DriveLimits {
        position_min: [-5.0; 8],
        position_max: [5.0; 8],
        max_rate: 2.0,
        tension_min: -5.0,
        tension_max: 500.0,
        max_gyro: 20.0,
        max_accel: 50.0,
        quaternion_tolerance: 1e-3,
    }
}

/// Accessor of one float field as a slice, and its name.
type Slot<T> = (&'static str, fn(&mut T) -> &mut [f64]);

/// Every float field of a command, stated independently of the crate's own name tables.
fn command_floats() -> Vec<Slot<OperatorCommand>> {
    vec![
        ("plate_linear_velocity", |c| &mut c.plate_linear_velocity),
        ("plate_angular_velocity", |c| &mut c.plate_angular_velocity),
        ("sphere_angular_velocity", |c| &mut c.sphere_angular_velocity),
        ("plate_position", |c| &mut c.plate_position),
        ("plate_orientation", |c| &mut c.plate_orientation),
        ("sphere_orientation", |c| &mut c.sphere_orientation),
        ("duration_s", |c| std::slice::from_mut(&mut c.duration_s)),
    ]
}

/// The expected name of element `i` of a field of `len` elements.
fn element_name(field: &str, len: usize, i: usize) -> String {
    if len == 1 {
        field.to_owned()
    } else {
        format!("{field}[{i}]")
    }
}

/// A valid command of each non-e-stop mode.
fn valid_commands() -> Vec<OperatorCommand> {
    let base = OperatorCommand::new("bridge", 7, 1_000).unwrap();
    let half = std::f64::consts::FRAC_1_SQRT_2;
    vec![
        base.velocity([0.1, -0.2, 0.3], [0.0, 0.0, 0.05], [1.0, 2.0, -2.0]),
        base.pose_target([2.0, 1.75, 2.0], None, None, 3.0),
        base.pose_target(
            [2.0, 1.75, 2.0],
            Some([half, 0.0, 0.0, half]),
            Some([0.0, 1.0, 0.0, 0.0]),
            3.0,
        ),
        base.trajectory("trajectory2").unwrap(),
        base,
        base.reset(),
    ]
}

#[test]
fn valid_commands_pass() {
    for c in valid_commands() {
        assert_eq!(c.validate(&limits()), Ok(()), "{:?}", c.mode());
    }
    assert_eq!(valid_commands()[3].mode(), Ok(CommandMode::Trajectory));
}

#[test]
fn float_table_covers_every_float_of_the_command() {
    // 240 bytes = 40 of header + 32 of trajectory name + 21 floats.
    let mut c = OperatorCommand::default();
    let n: usize = command_floats().iter().map(|(_, f)| f(&mut c).len()).sum();
    assert_eq!(n * 8 + 40 + 32, OperatorCommand::SIZE);
}

proptest! {
    #[test]
    fn every_non_finite_command_field_is_refused_by_name(
        which in 0usize..6,
        slot in 0usize..7,
        index in 0usize..4,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        let mut c = valid_commands()[which];
        let (field, get) = command_floats()[slot];
        let values = get(&mut c);
        let (len, i) = (values.len(), index % values.len());
        values[i] = bad;
        let expected = element_name(field, len, i);
        let r = c.validate(&limits()).unwrap_err();
        prop_assert_eq!(r.field, expected.as_str());
        prop_assert_eq!(r.reason, Reason::NonFiniteCommand);
    }

    #[test]
    fn too_fast_velocities_are_refused_by_name(
        slot in 0usize..3,
        dir in prop::array::uniform3(-1.0f64..1.0),
        excess in 1.001f64..100.0,
    ) {
        let norm = dir.iter().map(|x| x * x).sum::<f64>().sqrt();
        prop_assume!(norm > 1e-3);
        let l = limits();
        let max = [l.max_plate_speed, l.max_plate_angular_speed, l.max_sphere_angular_speed][slot];
        let v = dir.map(|x| x / norm * max * excess);
        let mut c = valid_commands()[0];
        let (field, get) = command_floats()[slot];
        get(&mut c).copy_from_slice(&v);
        prop_assert_eq!(c.validate(&l), Err(Rejection::new(field, Reason::OutOfRangeCommand)));
        get(&mut c).copy_from_slice(&v.map(|x| x / excess / 1.001));
        prop_assert_eq!(c.validate(&l), Ok(()));
    }

    #[test]
    fn pose_targets_outside_the_box_are_refused_by_name(axis in 0usize..3, beyond in 0.001f64..10.0, low: bool) {
        let l = limits();
        let mut c = valid_commands()[1];
        c.plate_position[axis] = if low { l.position_min[axis] - beyond } else { l.position_max[axis] + beyond };
        let expected = format!("plate_position[{axis}]");
        let r = c.validate(&l).unwrap_err();
        prop_assert_eq!(r.field, expected.as_str());
        prop_assert_eq!(r.reason, Reason::OutOfRangeCommand);
    }

    #[test]
    fn non_finite_setpoint_and_feedback_fields_are_refused_by_name(
        i in 0usize..8,
        rates: bool,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        let mut s = DriveSetpoint { flags: DriveSetpoint::ENABLE, ..DriveSetpoint::default() };
        let mut f = DriveFeedback::default();
        let field = if rates { "motor_rates" } else { "motor_positions" };
        if rates {
            s.motor_rates[i] = bad;
            f.motor_rates[i] = bad;
        } else {
            s.motor_positions[i] = bad;
            f.motor_positions[i] = bad;
        }
        let expected = format!("{field}[{i}]");
        let r = s.validate(&drive_limits()).unwrap_err();
        prop_assert_eq!((r.field, r.reason), (expected.as_str(), Reason::NonFiniteSetpoint));
        let r = f.validate(&drive_limits()).unwrap_err();
        prop_assert_eq!((r.field, r.reason), (expected.as_str(), Reason::NonFiniteFeedback));
    }

    #[test]
    fn optional_feedback_blocks_count_only_when_valid(i in 0usize..8, bad in prop_oneof![Just(f64::NAN), Just(1e9)]) {
        let mut f = DriveFeedback::default();
        f.tensions[i] = bad;
        f.imu_gyro[i % 3] = bad;
        f.imu_orientation = [bad; 4];
        prop_assert_eq!(f.validate(&drive_limits()), Ok(()));
        f.valid = DriveFeedback::TENSIONS;
        let r = f.validate(&drive_limits()).unwrap_err();
        let expected = format!("tensions[{i}]");
        prop_assert_eq!(r.field, expected.as_str());
        let want = if bad.is_nan() { Reason::NonFiniteFeedback } else { Reason::OutOfRangeFeedback };
        prop_assert_eq!(r.reason, want);
    }
}

#[test]
fn estop_is_accepted_however_malformed() {
    let mut c = OperatorCommand::default().estop();
    c.plate_linear_velocity = [f64::NAN; 3];
    c.flags = u32::MAX;
    assert_eq!(c.source(), None);
    assert_eq!(c.validate(&limits()), Ok(()));
}

#[test]
fn header_fields_are_checked_first() {
    let l = limits();
    let mut c = valid_commands()[0];
    c.mode = 0;
    assert_eq!(c.validate(&l), Err(Rejection::new("mode", Reason::UnknownMode)));
    c.mode = 99;
    assert_eq!(c.validate(&l), Err(Rejection::new("mode", Reason::UnknownMode)));

    let mut c = valid_commands()[0];
    c.source_id = [0; 16];
    assert_eq!(
        c.validate(&l),
        Err(Rejection::new("source_id", Reason::InvalidId))
    );

    let mut c = valid_commands()[0];
    c.flags = 1 << 5;
    assert_eq!(c.validate(&l), Err(Rejection::new("flags", Reason::UnknownFlags)));

    let mut c = valid_commands()[3];
    c.trajectory = [0; 32];
    assert_eq!(
        c.validate(&l),
        Err(Rejection::new("trajectory", Reason::InvalidId))
    );
    c.trajectory[..5].copy_from_slice(b"a/../");
    assert_eq!(
        c.validate(&l),
        Err(Rejection::new("trajectory", Reason::InvalidId))
    );
}

#[test]
fn pose_target_duration_and_quaternions() {
    let l = limits();
    let oor = Reason::OutOfRangeCommand;
    let base = valid_commands()[1];
    for d in [0.0, -1.0, 0.05, 61.0] {
        let c = base.pose_target(base.plate_position, None, None, d);
        assert_eq!(c.validate(&l), Err(Rejection::new("duration_s", oor)), "{d}");
    }
    // A non-unit quaternion matters only when its flag says it is part of the target.
    let mut c = base;
    c.plate_orientation = [2.0, 0.0, 0.0, 0.0];
    assert_eq!(c.validate(&l), Ok(()));
    c.flags = OperatorCommand::PLATE_ORIENTATION;
    assert_eq!(c.validate(&l), Err(Rejection::new("plate_orientation", oor)));
    let c = base.pose_target(base.plate_position, None, Some([0.0; 4]), 3.0);
    assert_eq!(c.validate(&l), Err(Rejection::new("sphere_orientation", oor)));
    assert_eq!(c.plate_orientation_target(), None);
    assert_eq!(c.sphere_orientation_target(), Some([0.0; 4]));
}

#[test]
fn a_nan_limit_refuses_rather_than_passes() {
    let mut l = limits();
    l.max_sphere_angular_speed = f64::NAN;
    let r = valid_commands()[0].validate(&l).unwrap_err();
    assert_eq!(
        r,
        Rejection::new("sphere_angular_velocity", Reason::OutOfRangeCommand)
    );
}

#[test]
fn setpoint_ranges_and_flags() {
    let l = drive_limits();
    let mut s = DriveSetpoint {
        flags: DriveSetpoint::ENABLE,
        ..DriveSetpoint::default()
    };
    assert_eq!(s.validate(&l), Ok(()));
    s.motor_positions[4] = 5.5;
    assert_eq!(
        s.validate(&l),
        Err(Rejection::new("motor_positions[4]", Reason::OutOfRangeSetpoint))
    );
    s.motor_positions[4] = 0.0;
    s.motor_rates[7] = -2.5;
    assert_eq!(
        s.validate(&l),
        Err(Rejection::new("motor_rates[7]", Reason::OutOfRangeSetpoint))
    );
    s.flags = 2;
    assert_eq!(s.validate(&l), Err(Rejection::new("flags", Reason::UnknownFlags)));
}

#[test]
fn feedback_imu_checks() {
    let l = drive_limits();
    let mut f = DriveFeedback {
        valid: DriveFeedback::KNOWN_VALID,
        ..DriveFeedback::default()
    };
    f.imu_accel = [0.0, 0.0, 9.81];
    assert_eq!(f.validate(&l), Ok(()));
    f.imu_accel = [0.0, 0.0, 60.0];
    assert_eq!(
        f.validate(&l),
        Err(Rejection::new("imu_accel", Reason::OutOfRangeFeedback))
    );
    f.imu_accel = [0.0; 3];
    f.imu_orientation = [0.9, 0.0, 0.0, 0.0];
    assert_eq!(
        f.validate(&l),
        Err(Rejection::new("imu_orientation", Reason::OutOfRangeFeedback))
    );
    f.imu_orientation[2] = f64::NAN;
    assert_eq!(
        f.validate(&l),
        Err(Rejection::new("imu_orientation[2]", Reason::NonFiniteFeedback))
    );
    f.valid |= 1 << 9;
    assert_eq!(f.validate(&l), Err(Rejection::new("valid", Reason::UnknownFlags)));
}

#[test]
fn a_rejection_fits_in_an_event() {
    let longest = "sphere_angular_velocity[2]";
    assert!(longest.len() <= FIELD_NAME_LEN);
    let mut c = valid_commands()[0];
    c.sphere_angular_velocity[2] = f64::NAN;
    let r = c.validate(&limits()).unwrap_err();
    assert_eq!(r.to_string(), "sphere_angular_velocity[2]: non_finite_command");
    let e = Event::rejected(&r, c.sequence, 3, 42);
    assert_eq!(e.field(), Some(longest));
    assert_eq!(e.reason(), Ok(Reason::NonFiniteCommand));
    assert_eq!(e.command_sequence, 7);
}
