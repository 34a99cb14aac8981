//! The node's services (std_srvs/Trigger): `acquire_control`, `release_control`, `estop`,
//! `reset`, as complete queryables replying with rmw_zenoh's attachment.

use cdpr_json::ControlAction;
use cdpr_zenoh::command::{Command, CommandBody, ControlCall};
use cdpr_zenoh::frontend::zenoh_json::DeclareError;
use cdpr_zenoh::ingress::Accepted;
use cdpr_zenoh::{ControlToken, SourceId};
use zenoh::liveliness::LivelinessToken;
use zenoh::query::{Query, Queryable};
use zenoh::{Session, Wait};

use super::{declare_error, declare_token, unix_ns, Ctx, Endpoint};
use crate::cdr::CdrWriter;
use crate::graph::Attachment;
use crate::msgs;
use crate::sessions::operator_of;

#[derive(Debug, Clone, Copy)]
pub(super) enum Service {
    Acquire,
    Release,
    Estop,
    Reset,
}

/// Replies to a service call: the CDR response with the request's sequence number and the
/// client's GID, as rmw_zenoh's clients match replies.
fn reply(q: &Query, request: Option<&Attachment>, success: bool, message: &str) {
    let mut w = CdrWriter::new();
    msgs::trigger_response(&mut w, success, message);
    let att = Attachment {
        sequence: request.map_or(0, |a| a.sequence),
        timestamp_ns: unix_ns() as i64,
        gid: request.map_or([0; 16], |a| a.gid),
    };
    if let Err(e) = q
        .reply(q.key_expr().clone(), w.bytes().to_vec())
        .attachment(att.encode().to_vec())
        .wait()
    {
        tracing::warn!(key = %q.key_expr(), error = %e, "ROS 2 service reply failed");
    }
}

/// `acquire_control`, `release_control`, `estop`, `reset` (std_srvs/Trigger).
pub(super) fn declare_service(
    session: &Session,
    e: &Endpoint,
    service: Service,
    ctx: Ctx,
) -> Result<(Queryable<()>, LivelinessToken), DeclareError> {
    let q = session
        .declare_queryable(e.key.clone())
        .complete(true)
        .callback(move |q| serve(&q, service, &ctx))
        .wait()
        .map_err(declare_error(&e.key))?;
    let token = declare_token(session, &e.token)?;
    Ok((q, token))
}

fn serve(q: &Query, service: Service, ctx: &Ctx) {
    let att_bytes = q.attachment().map(|a| a.to_bytes().into_owned());
    let att = Attachment::decode(att_bytes.as_deref()).ok();
    let payload = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
    if let Err(e) = msgs::decode_trigger_request(&payload) {
        return reply(
            q,
            att.as_ref(),
            false,
            &format!("request is not a std_srvs/srv/Trigger request: payload {e}"),
        );
    }
    // An e-stop is obeyed whoever asks, whatever its attachment (never arbitrated).
    if let Service::Estop = service {
        let source = ctx
            .sender(q.attachment())
            .map_or(SourceId::BRIDGE, |(z, _)| operator_of(&z));
        let r = ctx
            .hub
            .submit(Ok(Command::new(source, None, CommandBody::Estop)), None);
        return reply(
            q,
            att.as_ref(),
            r.is_ok(),
            if r.is_ok() {
                "e-stop forwarded to the core"
            } else {
                "e-stop refused"
            },
        );
    }
    let (zid, token) = match ctx.sender(q.attachment()) {
        Ok(s) => s,
        Err(why) => return reply(q, att.as_ref(), false, &format!("refused: {why}")),
    };
    let operator = operator_of(&zid);
    match service {
        Service::Acquire | Service::Release => {
            let action = if matches!(service, Service::Acquire) {
                ControlAction::Acquire
            } else {
                ControlAction::Release
            };
            let call = ControlCall {
                operator,
                action,
                lease_s: None,
            };
            let r = ctx.hub.control(&call, token.as_ref(), |_| {});
            let mut s = ctx.sessions();
            match (
                action,
                r.granted,
                r.token.as_deref().and_then(|t| ControlToken::parse(t.as_bytes())),
            ) {
                (ControlAction::Acquire, true, Some(t)) => s.granted(&zid, t),
                (ControlAction::Release, true, _) => s.forget(&zid),
                _ => {}
            }
            drop(s);
            let message = match (action, r.granted) {
                (ControlAction::Acquire, true) => format!(
                    "control granted to `{operator}` (this ROS 2 session) for {:.1} s, kept alive by its commands; call again after a watchdog stop",
                    r.lease_s.unwrap_or_default()
                ),
                (_, true) => format!("`{operator}` released control; robot stopping"),
                (_, false) => r.reason.unwrap_or_else(|| "refused".into()),
            };
            reply(q, att.as_ref(), r.granted, &message);
        }
        Service::Reset => {
            let r = ctx.hub.submit(
                Ok(Command::new(operator, None, CommandBody::Reset)),
                token.as_ref(),
            );
            match r {
                Ok(Accepted::Queued) | Ok(Accepted::EstopDespite(_)) => {
                    reply(q, att.as_ref(), true, "reset forwarded to the core")
                }
                Err(rej) => reply(q, att.as_ref(), false, &rej.message()),
            }
        }
        Service::Estop => {}
    }
}
