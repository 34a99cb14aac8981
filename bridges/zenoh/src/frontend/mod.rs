//! Front-ends: the wire formats the bridge speaks, each beside the others, none of them
//! deciding anything.
//!
//! ```text
//!  front-end (decode) ──Command / ControlCall──▶ Hub ──▶ Ingress: core link → arbiter
//!                                                 │        → limits → queue → iceoryx2
//!  front-end (Sink)   ◀── decimated telemetry, ── Egress ◀── bridge loop ◀── iceoryx2
//!                          numbered events
//! ```
//!
//! A front-end implements two things:
//!
//! - **In**: decode its payloads into a [`crate::command::Command`] (a
//!   [`crate::source::SourceId`] parsed once, the sender's sequence number if any, a typed
//!   body) or a [`crate::command::Malformed`] (a payload on a command channel that did not
//!   decode; on the e-stop channel it is still an e-stop), and call
//!   [`crate::hub::Hub::submit`] with the control token its sender presented. The result is
//!   a typed [`crate::ingress::Accepted`] or [`crate::ingress::Rejected`] (reason code,
//!   field, sentence) to answer with if its protocol answers; the rejection is announced
//!   on the events either way. Control goes through [`crate::hub::Hub::control`] with a
//!   [`crate::command::ControlCall`]; an operator's presence (the liveliness token here)
//!   through [`crate::hub::Hub::operator_present`] and
//!   [`crate::hub::Hub::operator_gone`].
//! - **Out** (optional): a [`crate::egress::Sink`], registered in the
//!   [`crate::egress::Egress`] when the bridge starts, receives the decimated telemetry
//!   (with new ground truth) and every event, already numbered; it must not block.
//!
//! [`zenoh_json`] is the first; [`json`] decodes the JSON payloads for any front-end that
//! carries them.

pub mod json;
pub mod zenoh_json;
