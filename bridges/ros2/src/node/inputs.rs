//! The node's inputs: `cmd_vel`, `cmd_vel_stamped`, `sphere_cmd_vel`, each decoded from
//! CDR and handed to the hub as a velocity command from the sender's session.

use cdpr_json::{CommandKind, DecodeError, DecodeErrorKind};
use cdpr_zenoh::command::{Command, CommandBody, Malformed};
use cdpr_zenoh::frontend::zenoh_json::DeclareError;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::{Session, Wait};

use super::{declare_error, declare_token, AngularMapping, Ctx, Endpoint};
use crate::cdr::CdrError;
use crate::msgs::{self, RosType};
use crate::sessions::operator_of;

#[derive(Debug, Clone, Copy)]
pub(super) enum Input {
    Twist,
    TwistStamped,
    SphereRate,
}

fn malformed(
    kind: CommandKind,
    field: &str,
    why: DecodeErrorKind,
    message: String,
    bytes: usize,
) -> Malformed {
    Malformed {
        kind,
        error: DecodeError::new(field, why, message),
        bytes,
    }
}

fn cdr_malformed(e: &CdrError, ty: &RosType, key: &str, bytes: usize) -> Malformed {
    let why = match e {
        CdrError::NonFinite { .. } => DecodeErrorKind::NonFinite,
        CdrError::TooLarge { .. } => DecodeErrorKind::TooLarge,
        _ => DecodeErrorKind::Syntax,
    };
    malformed(
        CommandKind::Velocity,
        e.field(),
        why,
        format!("CDR {} on `{key}` {e}", ty.ros),
        bytes,
    )
}

/// `cmd_vel`, `cmd_vel_stamped`, `sphere_cmd_vel`: each a complete velocity command (what
/// it does not carry is zero), from the sender's session.
pub(super) fn declare_input(
    session: &Session,
    e: &Endpoint,
    input: Input,
    ctx: Ctx,
) -> Result<(Subscriber<()>, LivelinessToken), DeclareError> {
    let key = e.key.clone();
    let sub = session
        .declare_subscriber(e.key.clone())
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            let (zid, token) = match ctx.sender(sample.attachment()) {
                Ok(s) => s,
                Err(why) => {
                    let m = malformed(
                        CommandKind::Velocity,
                        "attachment",
                        DecodeErrorKind::InvalidValue,
                        why,
                        bytes.len(),
                    );
                    let _ = ctx.hub.submit(Err(m), None);
                    return;
                }
            };
            let (ty, decoded) = match input {
                Input::Twist => (msgs::TWIST, msgs::decode_twist(&bytes)),
                Input::TwistStamped => (msgs::TWIST_STAMPED, msgs::decode_twist_stamped(&bytes)),
                Input::SphereRate => (
                    msgs::VECTOR3,
                    msgs::decode_vector3(&bytes).map(|v| msgs::Twist {
                        linear: [0.0; 3],
                        angular: v,
                    }),
                ),
            };
            let operator = operator_of(&zid);
            let cmd = decoded
                .map(|t| {
                    let sphere_only = matches!(input, Input::SphereRate);
                    let body = match (ctx.angular, sphere_only) {
                        (AngularMapping::Plate, false) => CommandBody::Velocity {
                            linear: t.linear,
                            angular: t.angular,
                            sphere: [0.0; 3],
                        },
                        _ => CommandBody::Velocity {
                            linear: t.linear,
                            angular: [0.0; 3],
                            sphere: t.angular,
                        },
                    };
                    Command::new(operator, None, body)
                })
                .map_err(|err| cdr_malformed(&err, &ty, &key, bytes.len()));
            if cmd.is_ok() {
                ctx.hub.keep_alive(operator, token.as_ref());
            }
            let _ = ctx.hub.submit(cmd, token.as_ref());
        })
        .wait()
        .map_err(declare_error(&e.key))?;
    let token = declare_token(session, &e.token)?;
    Ok((sub, token))
}
