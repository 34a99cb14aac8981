//! The JSON payloads of the remote API (`cdpr_json`'s request types) decoded into the
//! bridge's [`Command`] and [`ControlCall`]. Not tied to Zenoh: any front-end that
//! carries these payloads (a Foxglove client publishing JSON, say) decodes them here.
//!
//! The operator id (and a trajectory's name) is checked here, once, by parsing it into
//! its type: the bridge's only decoder of commands (the recorder uses it too, so a
//! recorded command is the one the bridge would forward). Everything else `cdpr_json`'s
//! `decode` refuses is refused with its error, naming the field.

use cdpr_json::{
    decode, CommandKind, ControlRequest, DecodeError, DecodeErrorKind, EstopCommand, EventJson, HoldCommand,
    PoseCommand, ResetCommand, TrajectoryCommand, VelocityCommand,
};

use crate::command::{Command, CommandBody, ControlCall, Malformed};
use crate::egress::Announcement;
use crate::source::{InvalidId, SourceId, TrajectoryName};

/// An id field that is not an id: `invalid_value`, which `DecodeError::reason` turns into
/// `invalid_id` for `operator` and `name`.
fn id_error(field: &str, e: InvalidId) -> DecodeError {
    DecodeError::new(field, DecodeErrorKind::InvalidValue, e.to_string())
}

fn operator(id: &str) -> Result<SourceId, DecodeError> {
    SourceId::parse(id).map_err(|e| id_error("operator", e))
}

/// The payload of a put on `cmd/<kind>`, its type chosen by the key.
pub fn decode_command(kind: CommandKind, bytes: &[u8]) -> Result<Command, Malformed> {
    decode_body(kind, bytes).map_err(|error| Malformed {
        kind,
        error,
        bytes: bytes.len(),
    })
}

fn decode_body(kind: CommandKind, bytes: &[u8]) -> Result<Command, DecodeError> {
    Ok(match kind {
        CommandKind::Velocity => {
            let c: VelocityCommand = decode(bytes)?;
            let body = CommandBody::Velocity {
                linear: c.plate_linear_velocity,
                angular: c.plate_angular_velocity,
                sphere: c.sphere_angular_velocity,
            };
            Command::new(operator(&c.operator)?, c.seq, body)
        }
        CommandKind::Pose => {
            let c: PoseCommand = decode(bytes)?;
            let body = CommandBody::Pose {
                position: c.position,
                plate_orientation: c.plate_orientation,
                sphere_orientation: c.sphere_orientation,
                duration_s: c.duration_s,
            };
            Command::new(operator(&c.operator)?, c.seq, body)
        }
        CommandKind::Trajectory => {
            let c: TrajectoryCommand = decode(bytes)?;
            // The operator first, then the name: a refusal names the operator first.
            let source = operator(&c.operator)?;
            let name = TrajectoryName::parse(&c.name).map_err(|e| id_error("name", e))?;
            Command::new(source, c.seq, CommandBody::Trajectory(name))
        }
        CommandKind::Hold => {
            let c: HoldCommand = decode(bytes)?;
            Command::new(operator(&c.operator)?, c.seq, CommandBody::Hold)
        }
        CommandKind::Estop => {
            let c: EstopCommand = decode(bytes)?;
            Command::new(operator(&c.operator)?, c.seq, CommandBody::Estop)
        }
        CommandKind::Reset => {
            let c: ResetCommand = decode(bytes)?;
            Command::new(operator(&c.operator)?, c.seq, CommandBody::Reset)
        }
    })
}

/// The payload of a `control` query.
pub fn decode_control(bytes: &[u8]) -> Result<ControlCall, DecodeError> {
    let r: ControlRequest = decode(bytes)?;
    Ok(ControlCall {
        operator: operator(&r.operator)?,
        action: r.action,
        lease_s: r.lease_s,
    })
}

/// An event as the JSON API sends it on `cdpr/<robot>/events`: the core's message, with
/// the bridge's field and sentence where it judged something.
pub fn event_json(a: &Announcement) -> EventJson {
    let mut json = EventJson::from(&a.event);
    if a.field.is_some() {
        json.field.clone_from(&a.field);
    }
    if a.message.is_some() {
        json.message.clone_from(&a.message);
    }
    json
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_msgs::{CommandMode, Event, EventKind, OperatorCommand, Reason};
    use proptest::prelude::*;
    use DecodeErrorKind as K;

    fn cmd(kind: CommandKind, p: &str) -> OperatorCommand {
        decode_command(kind, p.as_bytes())
            .unwrap()
            .to_operator_command(7, 99)
    }

    fn error(kind: CommandKind, p: &str) -> DecodeError {
        let m = decode_command(kind, p.as_bytes()).unwrap_err();
        assert_eq!((m.kind, m.bytes), (kind, p.len()));
        m.error
    }

    /// The payload decoded as the request type of `kind` by `cdpr_json` alone (no id check).
    fn serde_only(kind: CommandKind, bytes: &[u8]) -> Result<(), DecodeError> {
        match kind {
            CommandKind::Velocity => decode::<VelocityCommand>(bytes).map(drop),
            CommandKind::Pose => decode::<PoseCommand>(bytes).map(drop),
            CommandKind::Trajectory => decode::<TrajectoryCommand>(bytes).map(drop),
            CommandKind::Hold => decode::<HoldCommand>(bytes).map(drop),
            CommandKind::Estop => decode::<EstopCommand>(bytes).map(drop),
            CommandKind::Reset => decode::<ResetCommand>(bytes).map(drop),
        }
    }

    #[test]
    fn requests_become_the_cores_commands() {
        let c = cmd(
            CommandKind::Velocity,
            r#"{"operator":"al","plate_linear_velocity":[1,2,3],"sphere_angular_velocity":[0,0,4]}"#,
        );
        assert_eq!(
            (c.mode(), c.source(), c.sequence, c.timestamp_ns),
            (Ok(CommandMode::Velocity), Some("al"), 7, 99)
        );
        assert_eq!(
            (c.plate_linear_velocity, c.sphere_angular_velocity),
            ([1.0, 2.0, 3.0], [0.0, 0.0, 4.0])
        );
        let c = cmd(
            CommandKind::Pose,
            r#"{"operator":"al","position":[1,2,3],"sphere_orientation":[0,1,0,0],"duration_s":2}"#,
        );
        assert_eq!(
            (c.mode(), c.plate_position, c.duration_s),
            (Ok(CommandMode::PoseTarget), [1.0, 2.0, 3.0], 2.0)
        );
        assert_eq!(
            (c.plate_orientation_target(), c.sphere_orientation_target()),
            (None, Some([0.0, 1.0, 0.0, 0.0]))
        );
        let c = cmd(CommandKind::Trajectory, r#"{"operator":"al","name":"helix"}"#);
        assert_eq!(
            (c.mode(), c.trajectory_name()),
            (Ok(CommandMode::Trajectory), Some("helix"))
        );
        for (kind, mode) in [
            (CommandKind::Hold, CommandMode::Hold),
            (CommandKind::Estop, CommandMode::Estop),
            (CommandKind::Reset, CommandMode::Reset),
        ] {
            let c = cmd(kind, r#"{"operator":"al","seq":1}"#);
            assert_eq!((c.mode(), c.source()), (Ok(mode), Some("al")));
        }
        // The sender's seq is its own; the core's sequence is the bridge's.
        let d = decode_command(CommandKind::Hold, br#"{"operator":"bob","seq":4}"#).unwrap();
        assert_eq!((d.source.as_str(), d.seq), ("bob", Some(4)));
    }

    #[test]
    fn ids_are_checked_and_the_key_picks_the_type() {
        // The same payload on another key is another type.
        let e = error(CommandKind::Trajectory, r#"{"operator":"bob"}"#);
        assert_eq!((e.field.as_str(), e.kind), ("name", K::MissingField));
        let e = error(CommandKind::Estop, r#"{"operator":"bob smith"}"#);
        assert_eq!(
            (e.field.as_str(), e.kind, e.reason()),
            ("operator", K::InvalidValue, Reason::InvalidId)
        );
        assert_eq!(
            error(CommandKind::Reset, r#"{"operator":"abcdefghijklmnopq"}"#).field,
            "operator"
        );
        assert_eq!(error(CommandKind::Reset, r#"{"operator":""}"#).field, "operator");
        let e = error(CommandKind::Trajectory, r#"{"operator":"a","name":"../x"}"#);
        assert_eq!((e.field.as_str(), e.reason()), ("name", Reason::InvalidId));
        // The operator is checked before the name.
        let e = error(CommandKind::Trajectory, r#"{"operator":"a b","name":"../x"}"#);
        assert_eq!(e.field, "operator");
        // What serde refuses is refused as `cdpr_json::decode` says.
        let p = r#"{"operator":"alice","plate_linear_velocity":[0.1,"x",0]}"#;
        assert_eq!(
            error(CommandKind::Velocity, p),
            serde_only(CommandKind::Velocity, p.as_bytes()).unwrap_err()
        );
    }

    proptest! {
        /// An id is accepted exactly when `SourceId` parses it (whose rule is the core's,
        /// tested in `source`), on every command kind and on `control`.
        #[test]
        fn operator_ids_are_accepted_exactly_when_they_are_source_ids(
            id in "[A-Za-z0-9_\\- /é*\"\\\\]{0,20}",
            k in 0..CommandKind::ALL.len(),
        ) {
            let kind = CommandKind::ALL[k];
            let fields = match kind {
                CommandKind::Velocity => r#","plate_linear_velocity":[0,0,0]"#,
                CommandKind::Pose => r#","position":[1,1,1],"duration_s":1"#,
                CommandKind::Trajectory => r#","name":"t""#,
                _ => "",
            };
            let quoted = serde_json::to_string(&id).unwrap();
            let payload = format!(r#"{{"operator":{quoted}{fields}}}"#);
            let control = format!(r#"{{"operator":{quoted},"action":"acquire"}}"#);
            match SourceId::parse(&id) {
                Ok(sid) => {
                    prop_assert_eq!(decode_command(kind, payload.as_bytes()).unwrap().source, sid);
                    prop_assert_eq!(decode_control(control.as_bytes()).unwrap().operator, sid);
                }
                Err(_) => {
                    let e = decode_command(kind, payload.as_bytes()).unwrap_err().error;
                    prop_assert_eq!((e.field.as_str(), e.reason()), ("operator", Reason::InvalidId));
                    let e = decode_control(control.as_bytes()).unwrap_err();
                    prop_assert_eq!((e.field.as_str(), e.reason()), ("operator", Reason::InvalidId));
                }
            }
        }

        /// Arbitrary bytes never panic; what `cdpr_json` refuses is refused with its error,
        /// and what decodes also decodes there.
        #[test]
        fn arbitrary_payloads_decode_as_cdpr_json_says(
            payload in proptest::collection::vec(any::<u8>(), 0..64),
            k in 0..CommandKind::ALL.len(),
        ) {
            let kind = CommandKind::ALL[k];
            match (serde_only(kind, &payload), decode_command(kind, &payload)) {
                (Err(a), Err(b)) => prop_assert_eq!(a, b.error),
                (Ok(()), _) => {}
                (Err(a), Ok(c)) => prop_assert!(false, "{:?} decoded to {:?}", a, c),
            }
        }
    }

    #[test]
    fn the_json_form_keeps_the_core_field_unless_the_bridge_names_one() {
        let mut ev = Event::new(EventKind::CommandRejected, Reason::InvalidPayload, 1, 2);
        ev.field[..4].copy_from_slice(b"mode");
        let core = Announcement {
            event: ev,
            origin: crate::egress::Origin::Core,
            field: None,
            message: None,
        };
        assert_eq!(event_json(&core), EventJson::from(&ev));
        let ours = Announcement {
            field: Some("operator".into()),
            message: Some("why".into()),
            ..core
        };
        let j = event_json(&ours);
        assert_eq!(
            (j.field.as_deref(), j.message.as_deref()),
            (Some("operator"), Some("why"))
        );
    }
}
