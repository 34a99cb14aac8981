//! The JSON payloads of the remote API (`cdpr_json`'s request types) decoded into the
//! bridge's [`Command`] and [`ControlCall`]. Not tied to Zenoh: any front-end that
//! carries these payloads (a Foxglove client publishing JSON, say) decodes them here.
//!
//! The operator id (and a trajectory's name) is checked here, once, by parsing it into
//! its type; the errors are those of `OperatorRequest::decode` and `ControlRequest::decode`,
//! field, kind and message alike (tests compare them on arbitrary payloads).

use cdpr_json::{
    decode, CommandKind, ControlRequest, DecodeError, DecodeErrorKind, EstopCommand, HoldCommand,
    PoseCommand, ResetCommand, TrajectoryCommand, VelocityCommand,
};

use crate::command::{Command, CommandBody, ControlCall, Malformed};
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
            // The operator first, then the name: the order `OperatorRequest` checks them in.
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

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_json::OperatorRequest;
    use proptest::prelude::*;

    /// Ours and `cdpr_json`'s decoding agree: the same error, or the same core message.
    fn agree(kind: CommandKind, payload: &[u8]) -> Result<(), TestCaseError> {
        let theirs = OperatorRequest::decode(kind, payload).and_then(|r| r.to_command(5, 6));
        let ours = decode_command(kind, payload).map(|c| c.to_operator_command(5, 6));
        match (theirs, ours) {
            (Ok(a), Ok(b)) => prop_assert_eq!(a, b),
            (Err(a), Err(b)) => {
                prop_assert_eq!(b.kind, kind);
                prop_assert_eq!(b.bytes, payload.len());
                prop_assert_eq!(a, b.error);
            }
            (a, b) => prop_assert!(false, "{:?} vs {:?}", a, b),
        }
        Ok(())
    }

    #[test]
    fn every_kind_decodes_like_cdpr_json() {
        let cases: [(CommandKind, &str); 12] = [
            (
                CommandKind::Velocity,
                r#"{"operator":"alice","seq":3,"plate_linear_velocity":[0.1,0,0],"sphere_angular_velocity":[0,0,1]}"#,
            ),
            (
                CommandKind::Velocity,
                r#"{"operator":"alice","plate_linear_velocity":[0.1,"x",0]}"#,
            ),
            (
                CommandKind::Velocity,
                r#"{"operator":"alice","plate_linear_velocity":[1e999,0,0]}"#,
            ),
            (
                CommandKind::Pose,
                r#"{"operator":"op-1","position":[2,1.75,1.6],"plate_orientation":[1,0,0,0],"duration_s":2}"#,
            ),
            (
                CommandKind::Pose,
                r#"{"operator":"op-1","position":[2,1.75,1.6],"duration_s":2,"sphere_orientation":[0,0,0,1]}"#,
            ),
            (CommandKind::Trajectory, r#"{"operator":"bob","name":"circle_1"}"#),
            (CommandKind::Trajectory, r#"{"operator":"bob","name":"../etc"}"#),
            (CommandKind::Trajectory, r#"{"operator":"a b","name":"../etc"}"#),
            (CommandKind::Hold, r#"{"operator":"bob"}"#),
            (CommandKind::Estop, r#"{"operator":"bob","extra":1}"#),
            (CommandKind::Reset, r#"{"operator":"","seq":1}"#),
            (CommandKind::Estop, "stop"),
        ];
        for (kind, p) in cases {
            agree(kind, p.as_bytes()).unwrap();
        }
    }

    proptest! {
        #[test]
        fn operator_ids_are_refused_like_cdpr_json(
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
            let payload = format!(r#"{{"operator":{}{fields}}}"#, serde_json::to_string(&id).unwrap());
            agree(kind, payload.as_bytes())?;
            let control = format!(r#"{{"operator":{},"action":"acquire"}}"#, serde_json::to_string(&id).unwrap());
            let theirs = ControlRequest::decode(control.as_bytes());
            let ours = decode_control(control.as_bytes());
            match (theirs, ours) {
                (Ok(a), Ok(b)) => {
                    prop_assert_eq!(b.operator.as_str(), a.operator.as_str());
                    prop_assert_eq!((b.action, b.lease_s), (a.action, a.lease_s));
                }
                (Err(a), Err(b)) => prop_assert_eq!(a, b),
                (a, b) => prop_assert!(false, "{:?} vs {:?}", a, b),
            }
        }

        #[test]
        fn arbitrary_payloads_decode_like_cdpr_json(
            payload in proptest::collection::vec(any::<u8>(), 0..64),
            k in 0..CommandKind::ALL.len(),
        ) {
            agree(CommandKind::ALL[k], &payload)?;
        }
    }
}
