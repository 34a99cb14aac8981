//! The Zenoh JSON API (`docs/remote-api.md`), the bridge's first front-end: the keys under
//! `cdpr/<robot>/`, JSON payloads, the control token as the Zenoh attachment.
//!
//! Inbound, one named function per declaration, as zenoh's own examples do: each decodes
//! (with [`super::json`]) and hands the result to the [`Hub`]; nothing here decides what a
//! command may do. Outbound, [`ZenohJson`] is the [`Sink`] that puts `state`, `tensions`,
//! `truth` and `events`, every put with `CongestionControl::Drop` so that a slow or dead
//! remote subscriber can only lose samples, never slow the bridge down.

use std::sync::Arc;

use cdpr_json::{encode, ErrorReply, PoseCheckRequest, TelemetryJson, TensionsJson, TruthJson};
use cdpr_msgs::{Telemetry, Truth};
use zenoh::bytes::{Encoding, ZBytes};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::qos::CongestionControl;
use zenoh::query::{Query, Queryable};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use super::json::{decode_command, decode_control, event_json};
use crate::egress::{Announcement, Sink};
use crate::hub::Hub;
use crate::keys::Keys;
use crate::source::SourceId;
use crate::token::ControlToken;

/// The publishing half: puts each item on its key, JSON-encoded.
#[derive(Debug)]
pub struct ZenohJson {
    session: Session,
    state: String,
    tensions: String,
    truth: String,
    events: String,
}

impl ZenohJson {
    pub fn new(session: Session, keys: &Keys) -> Self {
        Self {
            session,
            state: keys.state(),
            tensions: keys.tensions(),
            truth: keys.truth(),
            events: keys.events(),
        }
    }

    fn put(&self, key: &str, bytes: Vec<u8>) {
        if let Err(e) = self
            .session
            .put(key, bytes)
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Drop)
            .wait()
        {
            tracing::warn!(%key, error = %e, "Zenoh put failed");
        }
    }
}

impl Sink for ZenohJson {
    fn telemetry(&self, t: &Telemetry, truth: Option<&Truth>) {
        self.put(&self.state, encode(&TelemetryJson::from(t)));
        self.put(&self.tensions, encode(&TensionsJson::from(t)));
        if let Some(tr) = truth {
            self.put(&self.truth, encode(&TruthJson::from(tr)));
        }
    }

    fn event(&self, a: &Announcement) {
        self.put(&self.events, encode(&event_json(a)));
    }
}

/// Every inbound declaration of the API. Dropping it undeclares them, the bridge's own
/// liveliness token (`alive`) first and the command subscriber last (fields drop in
/// order), as when they were locals of one function.
pub struct Declarations {
    _alive: LivelinessToken,
    _operators: Subscriber<()>,
    _check: Queryable<()>,
    _config: Queryable<()>,
    _status: Queryable<()>,
    _control: Queryable<()>,
    _commands: Subscriber<()>,
}

/// Declares the API on `session`, handing everything to `hub`. `alive` comes last: a
/// client that sees it can use every other key.
pub fn declare(session: &Session, keys: &Keys, hub: &Arc<Hub>) -> Result<Declarations, DeclareError> {
    let commands = declare_commands(session, keys, hub.clone())?;
    let control = declare_control(session, keys, hub.clone())?;
    let status = declare_status(session, keys, hub.clone())?;
    let config = declare_config(session, keys, hub.clone())?;
    let check = declare_check(session, keys, hub.clone())?;
    let operators = declare_operators(session, keys, hub.clone())?;
    let alive = declare_alive(session, keys)?;
    Ok(Declarations {
        _alive: alive,
        _operators: operators,
        _check: check,
        _config: config,
        _status: status,
        _control: control,
        _commands: commands,
    })
}

/// A key of the API could not be declared on the session (Zenoh's error, as text: its
/// boxed error is not `std::error::Error` itself).
#[derive(Debug, thiserror::Error)]
#[error("cannot declare `{key}` on Zenoh: {message}")]
pub struct DeclareError {
    pub key: String,
    pub message: String,
}

fn declare_error(key: String) -> impl FnOnce(zenoh::Error) -> DeclareError {
    move |e| DeclareError {
        key,
        message: e.to_string(),
    }
}

/// The control token in a sample's or query's attachment, if it holds one.
fn attached_token(a: Option<&ZBytes>) -> Option<ControlToken> {
    a.and_then(|b| ControlToken::parse(&b.to_bytes()))
}

fn reply_json(q: &Query, bytes: Vec<u8>) {
    if let Err(e) = q
        .reply(q.key_expr().clone(), bytes)
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
    {
        tracing::warn!(key = %q.key_expr(), error = %e, "Zenoh reply failed");
    }
}

fn reply_error(q: &Query, err: &cdpr_json::DecodeError) {
    let e = ErrorReply {
        error: "invalid_payload".into(),
        field: (!err.field.is_empty()).then(|| err.field.clone()),
        reason: err.kind.as_str().into(),
        message: err.to_string(),
    };
    reply_json(q, encode(&e));
}

fn query_bytes(q: &Query) -> Vec<u8> {
    q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default()
}

/// `cmd/*`: every command kind, its payload type chosen by the key; the attachment is the
/// sender's control token. Refusals are announced by the hub (a put has no reply).
fn declare_commands(session: &Session, keys: &Keys, hub: Arc<Hub>) -> Result<Subscriber<()>, DeclareError> {
    let k = keys.clone();
    session
        .declare_subscriber(keys.commands())
        .callback(move |sample| {
            let Some(kind) = k.command_kind(sample.key_expr().as_str()) else {
                return;
            };
            let bytes = sample.payload().to_bytes();
            let token = attached_token(sample.attachment());
            let _ = hub.submit(decode_command(kind, &bytes), token.as_ref());
        })
        .wait()
        .map_err(declare_error(keys.commands()))
}

/// `control`: acquire, renew, release; the reply carries the token of a granted acquire.
fn declare_control(session: &Session, keys: &Keys, hub: Arc<Hub>) -> Result<Queryable<()>, DeclareError> {
    session
        .declare_queryable(keys.control())
        .callback(move |q| {
            let call = match decode_control(&query_bytes(&q)) {
                Ok(c) => c,
                Err(e) => return reply_error(&q, &e),
            };
            let token = attached_token(q.attachment());
            hub.control(&call, token.as_ref(), |reply| reply_json(&q, encode(reply)));
        })
        .wait()
        .map_err(declare_error(keys.control()))
}

/// `status`: the core link, the holder, the counters.
fn declare_status(session: &Session, keys: &Keys, hub: Arc<Hub>) -> Result<Queryable<()>, DeclareError> {
    session
        .declare_queryable(keys.status())
        .callback(move |q| reply_json(&q, encode(&hub.status())))
        .wait()
        .map_err(declare_error(keys.status()))
}

/// `config`: the robot config, for remote displays.
fn declare_config(session: &Session, keys: &Keys, hub: Arc<Hub>) -> Result<Queryable<()>, DeclareError> {
    session
        .declare_queryable(keys.config())
        .callback(move |q| reply_json(&q, encode(&hub.config())))
        .wait()
        .map_err(declare_error(keys.config()))
}

/// `check`: is a pose reachable (validated like `cmd/pose` first)?
fn declare_check(session: &Session, keys: &Keys, hub: Arc<Hub>) -> Result<Queryable<()>, DeclareError> {
    session
        .declare_queryable(keys.check())
        .callback(move |q| {
            let req: PoseCheckRequest = match cdpr_json::decode(&query_bytes(&q)) {
                Ok(r) => r,
                Err(e) => return reply_error(&q, &e),
            };
            reply_json(&q, encode(&hub.check(&req)));
        })
        .wait()
        .map_err(declare_error(keys.check()))
}

/// `operators/*` liveliness (with history: operators already present count): an
/// operator's presence, needed to acquire; its loss stops the robot if it held control.
fn declare_operators(session: &Session, keys: &Keys, hub: Arc<Hub>) -> Result<Subscriber<()>, DeclareError> {
    let k = keys.clone();
    session
        .liveliness()
        .declare_subscriber(keys.operators())
        .history(true)
        .callback(move |sample| {
            let Some(text) = k.operator_id(sample.key_expr().as_str()) else {
                return;
            };
            let Ok(id) = SourceId::parse(text) else {
                // An id no command could carry: it can never be granted control.
                tracing::warn!(
                    operator = text,
                    "liveliness token with an invalid operator id ignored"
                );
                return;
            };
            match sample.kind() {
                SampleKind::Put => hub.operator_present(id),
                SampleKind::Delete => hub.operator_gone(id),
            }
        })
        .wait()
        .map_err(declare_error(keys.operators()))
}

/// `alive`: the bridge's own liveliness token.
fn declare_alive(session: &Session, keys: &Keys) -> Result<LivelinessToken, DeclareError> {
    session
        .liveliness()
        .declare_token(keys.alive())
        .wait()
        .map_err(declare_error(keys.alive()))
}
