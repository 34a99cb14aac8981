//! Stable codes and names, service names, ids and the isolation helper.

use std::collections::HashSet;

use cdpr_msgs::{
    CommandMode, Event, EventKind, NameError, OperatorCommand, Reason, SafetyState, ServiceNames, Stream,
    UnknownCode, MAX_ROBOT_NAME_LEN,
};
use cdpr_testing::isolated_config;

/// Checks one enum: codes and names round-trip, are unique, names are snake_case, and the
/// first code past the table is refused with the enum's kind.
macro_rules! round_trip {
    ($t:ty, $kind:literal) => {{
        let mut codes = HashSet::new();
        let mut names = HashSet::new();
        for &v in <$t>::ALL {
            assert_eq!(<$t>::from_code(v.code()), Ok(v));
            assert_eq!(<$t>::try_from(u32::from(v)), Ok(v));
            assert_eq!(<$t>::from_name(v.as_str()), Some(v));
            assert_eq!(v.to_string(), v.as_str());
            assert!(
                v.as_str().bytes().all(|b| b.is_ascii_lowercase() || b == b'_'),
                "{v}"
            );
            assert!(codes.insert(v.code()), "duplicate code {}", v.code());
            assert!(names.insert(v.as_str()), "duplicate name {v}");
        }
        let past = codes.iter().max().unwrap() + 1;
        assert_eq!(
            <$t>::from_code(past),
            Err(UnknownCode {
                kind: $kind,
                code: past
            })
        );
        assert_eq!(<$t>::from_name("no_such_name"), None);
    }};
}

#[test]
fn enum_codes_round_trip() {
    round_trip!(CommandMode, "mode");
    round_trip!(SafetyState, "safety_state");
    round_trip!(Reason, "reason");
    round_trip!(EventKind, "event_kind");
    assert_eq!(
        CommandMode::from_code(0).unwrap_err().to_string(),
        "unknown mode code 0"
    );
    assert!(SafetyState::from_code(0).is_err(), "0 must not be a safety state");
}

/// The wire table, written out: renumbering or renaming a variant fails here, on purpose.
#[test]
fn codes_are_pinned() {
    let modes: Vec<_> = CommandMode::ALL.iter().map(|m| (m.code(), m.as_str())).collect();
    assert_eq!(
        modes,
        [
            (1, "velocity"),
            (2, "pose_target"),
            (3, "trajectory"),
            (4, "hold"),
            (5, "estop"),
            (6, "reset")
        ]
    );
    let states: Vec<_> = SafetyState::ALL.iter().map(|s| (s.code(), s.as_str())).collect();
    assert_eq!(
        states,
        [
            (1, "ok"),
            (2, "stopping"),
            (3, "stopped"),
            (4, "estop_latched"),
            (5, "fault"),
            (6, "restarted")
        ]
    );
    let reasons: Vec<_> = Reason::ALL.iter().map(|r| r.as_str()).collect();
    assert_eq!(
        reasons,
        [
            "none",
            "command_timeout",
            "feedback_lost",
            "estop",
            "non_finite_command",
            "out_of_range_command",
            "tension_bound",
            "workspace_clamp",
            "rejected_not_in_control",
            "unknown_mode",
            "invalid_id",
            "unknown_flags",
            "stale_command",
            "unknown_trajectory",
            "non_finite_feedback",
            "out_of_range_feedback",
            "non_finite_setpoint",
            "out_of_range_setpoint",
            "infeasible_pose",
            "overrun",
            "drive_fault",
            "operator_request",
            "internal_error",
            "core_restarted",
            "shutdown",
            "invalid_payload",
            "core_lost",
            "not_the_holder_session",
            "plate_on_support",
        ]
    );
    assert!(Reason::ALL.iter().enumerate().all(|(i, r)| r.code() == i as u32));
    let kinds: Vec<_> = EventKind::ALL.iter().map(|k| (k.code(), k.as_str())).collect();
    assert_eq!(
        kinds,
        [
            (1, "estop_latched"),
            (2, "reset"),
            (3, "mode_changed"),
            (4, "command_rejected"),
            (5, "safety_changed"),
            (6, "control_changed"),
            (7, "trajectory_started"),
            (8, "trajectory_finished"),
            (9, "core_lost"),
            (10, "core_back"),
        ]
    );
}

#[test]
fn service_names_are_under_the_robot_prefix() {
    let names = ServiceNames::new("creator-1_sim").unwrap();
    assert_eq!(names.robot(), "creator-1_sim");
    assert_eq!(names.command().as_str(), "cdpr/creator-1_sim/command");
    assert_eq!(names.setpoint().as_str(), "cdpr/creator-1_sim/setpoint");
    assert_eq!(names.feedback().as_str(), "cdpr/creator-1_sim/feedback");
    assert_eq!(names.telemetry().as_str(), "cdpr/creator-1_sim/telemetry");
    assert_eq!(names.event().as_str(), "cdpr/creator-1_sim/event");
    for s in Stream::ALL {
        assert!(names.get(s).as_str().ends_with(s.suffix()));
    }
    let longest = "r".repeat(MAX_ROBOT_NAME_LEN);
    assert!(ServiceNames::new(&longest).is_ok());
}

#[test]
fn bad_robot_names_are_refused_with_a_reason() {
    let what = "robot name";
    assert_eq!(ServiceNames::new(""), Err(NameError::Empty { what }));
    let long = "r".repeat(MAX_ROBOT_NAME_LEN + 1);
    assert_eq!(
        ServiceNames::new(&long),
        Err(NameError::TooLong {
            what,
            len: MAX_ROBOT_NAME_LEN + 1,
            max: MAX_ROBOT_NAME_LEN
        })
    );
    for (bad, ch, index) in [
        ("a/b", '/', 1),
        ("a b", ' ', 1),
        ("..", '.', 0),
        ("rö", 'ö', 1),
        ("x\0", '\0', 1),
    ] {
        assert_eq!(
            ServiceNames::new(bad),
            Err(NameError::InvalidChar { what, ch, index }),
            "{bad:?}"
        );
    }
    let msg = ServiceNames::new("a/b").unwrap_err().to_string();
    assert!(msg.contains("robot name") && msg.contains("'/'"), "{msg}");
}

#[test]
fn ids_round_trip_and_garbage_is_not_an_id() {
    let c = OperatorCommand::new("tui-0", 1, 2).unwrap();
    assert_eq!(c.source(), Some("tui-0"));
    assert!(OperatorCommand::new("sixteen_chars_ok", 0, 0).is_ok());
    assert!(matches!(
        OperatorCommand::new("seventeen_chars_x", 0, 0),
        Err(NameError::TooLong { len: 17, max: 16, .. })
    ));
    let mut c = c;
    c.source_id[8] = b'x'; // text after the NUL padding
    assert_eq!(c.source(), None);
    c.source_id = [0; 16];
    assert_eq!(c.source(), None);
    c.source_id[0] = 0xff;
    assert_eq!(c.source(), None);

    let t = c.trajectory("trajectory1").unwrap();
    assert_eq!(t.trajectory_name(), Some("trajectory1"));
    assert!(OperatorCommand::default().trajectory("../etc").is_err());

    let mut e = Event::default();
    e.set_source("core").unwrap();
    assert_eq!(e.source(), Some("core"));
    assert_eq!(e.field(), Some(""));
}

#[test]
fn isolated_configs_get_distinct_prefixes() {
    let a = isolated_config("codes").unwrap();
    let b = isolated_config("codes").unwrap();
    let (pa, pb) = (a.global.prefix.to_string(), b.global.prefix.to_string());
    assert_ne!(pa, pb);
    assert!(
        pa.starts_with(&format!("cdpr_codes_{}_", std::process::id())),
        "{pa}"
    );
    assert!(isolated_config("").is_err());
    assert!(isolated_config("has/slash").is_err());
    assert!(isolated_config(&"t".repeat(25)).is_err());
}
