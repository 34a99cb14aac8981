//! Shared conversions of the wire forms: `u32` codes ↔ names, NUL-padded ids ↔ strings,
//! and the JSON Schemas of those string fields.
//!
//! ## Policy for values this version does not understand
//! `From<&Msg>` (message → JSON) is total and never hides an anomaly silently:
//! - an unknown code becomes the string `"unknown:<n>"` (e.g. a never-written telemetry
//!   sample shows `"mode": "unknown:0"`), which the schemas allow;
//! - flag bits this version does not define go to `unknown_flags` (omitted when zero);
//! - an id field whose bytes are not a well-formed id reads as absent (`None`), exactly as
//!   the message's own accessor (`source()`, `trajectory_name()`) reads it.
//!
//! `TryFrom<&Json>` (JSON → message) only builds messages this version understands: it
//! refuses `"unknown:<n>"`, non-zero `unknown_flags` and malformed ids with an
//! [`DecodeErrorKind::InvalidValue`] naming the field, rather than forge a message.

use schemars::{json_schema, Schema, SchemaGenerator};

use cdpr_msgs::{CommandMode, EventKind, Reason, SafetyState};

use crate::{DecodeError, DecodeErrorKind};

/// The `u32`-coded enums of `cdpr-msgs`, seen uniformly.
pub(crate) trait Code: Copy + 'static {
    const ALL: &'static [Self];
    fn code(self) -> u32;
    fn name(self) -> &'static str;
    fn from_code(code: u32) -> Option<Self>;
    fn from_name(name: &str) -> Option<Self>;
}

macro_rules! impl_code {
    ($($t:ty),+) => {$(
        impl Code for $t {
            const ALL: &'static [Self] = <$t>::ALL;
            fn code(self) -> u32 { <$t>::code(self) }
            fn name(self) -> &'static str { self.as_str() }
            fn from_code(code: u32) -> Option<Self> { <$t>::from_code(code).ok() }
            fn from_name(name: &str) -> Option<Self> { <$t>::from_name(name) }
        }
    )+};
}
impl_code!(CommandMode, SafetyState, Reason, EventKind);

/// The name of `code`, or `"unknown:<code>"`.
pub(crate) fn code_name<C: Code>(code: u32) -> String {
    match C::from_code(code) {
        Some(c) => c.name().to_owned(),
        None => format!("unknown:{code}"),
    }
}

/// The code of `name`, refusing names this version does not define.
pub(crate) fn name_code<C: Code>(field: &str, name: &str) -> Result<u32, DecodeError> {
    C::from_name(name).map(C::code).ok_or_else(|| {
        let names: Vec<&str> = C::ALL.iter().map(|c| c.name()).collect();
        DecodeError::new(
            field,
            DecodeErrorKind::InvalidValue,
            format!("unknown name {name:?}, expected one of {}", names.join(", ")),
        )
    })
}

/// Code 0 (never set) as `None`, for the event fields that are optional by nature.
pub(crate) fn opt_code_name<C: Code>(code: u32) -> Option<String> {
    (code != 0).then(|| code_name::<C>(code))
}

/// `None` as code 0.
pub(crate) fn opt_name_code<C: Code>(field: &str, name: Option<&str>) -> Result<u32, DecodeError> {
    name.map_or(Ok(0), |n| name_code::<C>(field, n))
}

/// Schema of a code string: one of the names, or `unknown:<n>` (see the module docs).
pub(crate) fn code_schema<C: Code>(_: &mut SchemaGenerator) -> Schema {
    let names: Vec<&str> = C::ALL.iter().map(|c| c.name()).collect();
    json_schema!({
        "type": "string",
        "anyOf": [
            { "enum": names },
            { "pattern": "^unknown:[0-9]+$" }
        ]
    })
}

/// Schema of an optional code string (`null` for code 0).
pub(crate) fn opt_code_schema<C: Code>(g: &mut SchemaGenerator) -> Schema {
    let mut inner = code_schema::<C>(g);
    inner.insert("type".into(), serde_json::json!(["string", "null"]));
    inner
}

/// The identifier rule of `cdpr-msgs` (its checker is crate-private): non-empty, at most
/// `N` bytes, only `[A-Za-z0-9_-]`.
pub(crate) fn encode_id<const N: usize>(field: &str, s: &str) -> Result<[u8; N], DecodeError> {
    let bad = |why: String| DecodeError::new(field, DecodeErrorKind::InvalidValue, why);
    if s.is_empty() {
        return Err(bad("is empty".into()));
    }
    if s.len() > N {
        return Err(bad(format!("is {} bytes long, at most {N} allowed", s.len())));
    }
    if let Some((i, ch)) = s.char_indices().find(|&(_, c)| !is_id_char(c)) {
        return Err(bad(format!(
            "has {ch:?} at byte {i}; only A-Z, a-z, 0-9, '_' and '-' are allowed"
        )));
    }
    Ok(pad(s.as_bytes()))
}

fn is_id_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

/// The id in a NUL-padded field, `None` when empty or malformed.
pub(crate) fn decode_id(bytes: &[u8]) -> Option<String> {
    let len = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    let (text, rest) = bytes.split_at(len);
    let ok = !text.is_empty() && text.iter().all(|&b| is_id_char(b as char)) && rest.iter().all(|&b| b == 0);
    ok.then(|| String::from_utf8_lossy(text).into_owned())
}

/// `None` as all zero, else a checked id.
pub(crate) fn encode_opt_id<const N: usize>(field: &str, s: Option<&str>) -> Result<[u8; N], DecodeError> {
    s.map_or(Ok([0; N]), |s| encode_id(field, s))
}

/// Copies `src` into a NUL-padded array (callers have checked the length).
pub(crate) fn pad<const N: usize>(src: &[u8]) -> [u8; N] {
    let mut out = [0u8; N];
    let n = src.len().min(N);
    out[..n].copy_from_slice(&src[..n]);
    out
}

/// Schema of an id string.
pub(crate) fn id_schema(max: usize) -> Schema {
    json_schema!({
        "type": "string",
        "minLength": 1,
        "maxLength": max,
        "pattern": "^[A-Za-z0-9_-]+$"
    })
}

/// Refuses unknown flag bits given back in JSON.
pub(crate) fn no_unknown_flags(unknown: Option<u32>) -> Result<(), DecodeError> {
    match unknown {
        Some(bits) if bits != 0 => Err(DecodeError::new(
            "unknown_flags",
            DecodeErrorKind::InvalidValue,
            format!("flag bits {bits:#x} are not defined by this version"),
        )),
        _ => Ok(()),
    }
}

/// `mask & !known`, as `None` when zero.
pub(crate) fn unknown_bits(mask: u32, known: u32) -> Option<u32> {
    let bits = mask & !known;
    (bits != 0).then_some(bits)
}

/// Schema of an optional id of at most `N` bytes.
pub(crate) fn opt_id_schema<const N: usize>(_: &mut SchemaGenerator) -> Schema {
    let mut s = id_schema(N);
    s.insert("type".into(), serde_json::json!(["string", "null"]));
    s
}

/// Schema of a required id of at most `N` bytes.
pub(crate) fn req_id_schema<const N: usize>(_: &mut SchemaGenerator) -> Schema {
    id_schema(N)
}
