//! Example values of every payload, shared by the test binaries.
#![allow(dead_code)]

use cdpr_json::*;
use cdpr_msgs::{CommandMode, DriveFeedback, DriveSetpoint, Event, OperatorCommand, Reason};
use cdpr_msgs::{Rejection, SafetyState, Telemetry};
use serde_json::{json, Value};

/// A live telemetry sample with every flag and measured block set.
pub fn telemetry() -> Telemetry {
    let mut t = Telemetry {
        timestamp_ns: 123_456_789,
        sequence: 7,
        mode: CommandMode::Velocity.code(),
        safety_state: SafetyState::Ok.code(),
        reason: Reason::None.code(),
        tension_margin: 12.5,
        tilt_measured: 0.01,
        tensions_measured: [40.0; 8],
        sphere_rate_measured: [0.1, 0.2, -0.3],
        ..Telemetry::default()
    };
    t.source_id[..5].copy_from_slice(b"alice");
    t.flags = Telemetry::KNOWN_FLAGS;
    t
}

pub fn event() -> Event {
    let mut e = Event::rejected(
        &Rejection::new("plate_linear_velocity[1]", Reason::OutOfRangeCommand),
        3,
        9,
        42,
    );
    e.set_source("alice").unwrap();
    e.set_modes(CommandMode::Hold, CommandMode::Velocity);
    e.set_safety_states(SafetyState::Stopped, SafetyState::Ok);
    e
}

pub fn command() -> OperatorCommand {
    OperatorCommand::new("alice", 5, 99).unwrap().pose_target(
        [1.0, 2.0, 0.5],
        Some([1.0, 0.0, 0.0, 0.0]),
        Some([0.0, 1.0, 0.0, 0.0]),
        2.0,
    )
}

pub fn setpoint() -> DriveSetpoint {
    DriveSetpoint {
        timestamp_ns: 5,
        sequence: 6,
        feedback_sequence: 4,
        flags: DriveSetpoint::ENABLE,
        reserved: 0,
        motor_positions: [0.25; 8],
        motor_rates: [-0.5; 8],
    }
}

pub fn feedback() -> DriveFeedback {
    DriveFeedback {
        valid: DriveFeedback::KNOWN_VALID,
        fault: 2,
        tensions: [30.0; 8],
        imu_gyro: [0.1; 3],
        imu_accel: [0.0, 0.0, 9.81],
        ..DriveFeedback::default()
    }
}

fn value<T: serde::Serialize>(v: &T) -> Value {
    serde_json::to_value(v).unwrap()
}

/// One example payload per schema name, with every optional field present (non-null), so
/// that removing a property tests whether the type really treats it as optional.
pub fn example(name: &str) -> Value {
    let mut with_unknown = telemetry();
    with_unknown.flags |= 1 << 30;
    match name {
        "Telemetry" => value(&TelemetryJson::from(&with_unknown)),
        "Tensions" => value(&TensionsJson::from(&telemetry())),
        "Event" => {
            let mut e = EventJson::from(&event());
            e.message = Some("plate_linear_velocity[1] is too fast".into());
            value(&e)
        }
        "OperatorCommand" => {
            let mut c = command().trajectory("spiral").unwrap();
            c.flags |= 1 << 9;
            value(&OperatorCommandJson::from(&c))
        }
        "DriveSetpoint" => {
            let mut s = setpoint();
            s.flags |= 1 << 3;
            value(&DriveSetpointJson::from(&s))
        }
        "DriveFeedback" => {
            let mut f = feedback();
            f.valid |= 1 << 7;
            value(&DriveFeedbackJson::from(&f))
        }
        "VelocityCommand" => json!({"operator": "alice", "seq": 1, "plate_linear_velocity": [0.1, 0.0, 0.0],
            "plate_angular_velocity": [0.0, 0.0, 0.0], "sphere_angular_velocity": [0.0, 0.0, 1.0]}),
        "PoseCommand" => json!({"operator": "alice", "seq": 2, "position": [2.0, 1.75, 2.0],
            "plate_orientation": [1.0, 0.0, 0.0, 0.0], "sphere_orientation": [1.0, 0.0, 0.0, 0.0],
            "duration_s": 3.0}),
        "TrajectoryCommand" => json!({"operator": "alice", "seq": 3, "name": "helix-1"}),
        "HoldCommand" | "EstopCommand" | "ResetCommand" => json!({"operator": "bob_2", "seq": 4}),
        "ControlRequest" => json!({"operator": "alice", "action": "acquire", "lease_s": 5.0}),
        "ControlReply" => value(&ControlReply {
            granted: false,
            holder: Some("bob".into()),
            lease_s: Some(2.5),
            reason: Some("held by bob".into()),
            token: None,
        }),
        "PoseCheckRequest" => json!({"position": [2.0, 1.0, 2.0], "orientation": [1.0, 0.0, 0.0, 0.0]}),
        "PoseCheckReply" => value(&PoseCheckReply {
            reachable: true,
            inside_bounds: true,
            feasible: true,
            tension_margin: Some(10.0),
            tensions: Some([50.0; 8]),
            reason: Some("ok".into()),
        }),
        "StatusReply" => value(&StatusReply {
            robot: "creator".into(),
            bridge_version: "0.1.0".into(),
            core: cdpr_json::CoreLink::Live,
            safety_state: Some("ok".into()),
            reason: Some("none".into()),
            holder: Some("alice".into()),
            lease_remaining_s: Some(1.5),
            telemetry_age_s: Some(0.01),
            playback: false,
            counters: BridgeCounters {
                commands_forwarded: 10,
                ..BridgeCounters::default()
            },
        }),
        "ConfigReply" => value(&ConfigReply {
            robot: "creator".into(),
            toml: "[robot]\nname = \"creator\"\n".into(),
            t_min: 10.0,
            t_max: 400.0,
            workspace_min: [0.0; 3],
            workspace_max: [4.0, 3.5, 3.0],
            exit_points: [[0.0, 0.0, 3.0]; 8],
            trajectories: vec![cdpr_json::TrajectoryInfo {
                name: "trajectory1".into(),
                duration_s: 20.0,
            }],
        }),
        "ErrorReply" => value(&ErrorReply::from(&decode::<HoldCommand>(b"{}").unwrap_err())),
        "PlayerRequest" => json!({"action": "seek", "seconds": 2.5, "rate": 1.0}),
        "PlayerReply" => value(&cdpr_json::PlayerReply {
            robot: "creator".into(),
            position_s: 1.25,
            duration_s: 60.0,
            rate: 2.0,
            paused: true,
            looped: false,
            passes: 1,
            telemetry_published: 1250,
            events_published: 3,
        }),
        "Truth" => {
            let mut t = cdpr_msgs::Truth {
                theta_e: 0.17,
                tensions: [20.0; 8],
                sphere_angular_velocity: [0.5, 0.0, 0.0],
                ..cdpr_msgs::Truth::default()
            };
            t.set(cdpr_msgs::Truth::SLIP_1 << 1, true);
            t.flags |= 1 << 20;
            value(&cdpr_json::TruthJson::from(&t))
        }
        other => panic!("no example for schema {other}; add one to tests/common/mod.rs"),
    }
}

/// Decodes `bytes` as the type of schema `name`, discarding the value.
pub fn decode_as(name: &str, bytes: &[u8]) -> Result<(), DecodeError> {
    fn d<T: serde::de::DeserializeOwned>(b: &[u8]) -> Result<(), DecodeError> {
        decode::<T>(b).map(drop)
    }
    match name {
        "Telemetry" => d::<TelemetryJson>(bytes),
        "Truth" => d::<cdpr_json::TruthJson>(bytes),
        "Tensions" => d::<TensionsJson>(bytes),
        "Event" => d::<EventJson>(bytes),
        "OperatorCommand" => d::<OperatorCommandJson>(bytes),
        "DriveSetpoint" => d::<DriveSetpointJson>(bytes),
        "DriveFeedback" => d::<DriveFeedbackJson>(bytes),
        "VelocityCommand" => d::<VelocityCommand>(bytes),
        "PoseCommand" => d::<PoseCommand>(bytes),
        "TrajectoryCommand" => d::<TrajectoryCommand>(bytes),
        "HoldCommand" => d::<HoldCommand>(bytes),
        "EstopCommand" => d::<EstopCommand>(bytes),
        "ResetCommand" => d::<ResetCommand>(bytes),
        "ControlRequest" => d::<ControlRequest>(bytes),
        "ControlReply" => d::<ControlReply>(bytes),
        "PoseCheckRequest" => d::<PoseCheckRequest>(bytes),
        "PoseCheckReply" => d::<PoseCheckReply>(bytes),
        "StatusReply" => d::<StatusReply>(bytes),
        "ConfigReply" => d::<ConfigReply>(bytes),
        "ErrorReply" => d::<ErrorReply>(bytes),
        "PlayerRequest" => d::<cdpr_json::PlayerRequest>(bytes),
        "PlayerReply" => d::<cdpr_json::PlayerReply>(bytes),
        other => panic!("no decoder for schema {other}; add one to tests/common/mod.rs"),
    }
}
