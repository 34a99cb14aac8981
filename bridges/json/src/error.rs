//! Decoding JSON payloads into typed values, with errors that name the offending field.
//!
//! A remote operator whose command is refused should learn *which* field was wrong and why,
//! on the event stream or in an [`crate::ErrorReply`]. serde_json alone reports a line and
//! column; wrapping it in `serde_path_to_error` gives the field path
//! (`plate_linear_velocity[1]`), and the few errors serde reports at the parent object
//! (missing and unknown fields) are completed here with the field's name.

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_path_to_error::Segment;

use cdpr_msgs::Reason;

/// Largest accepted payload, bytes. Checked before parsing, so a huge payload costs
/// nothing; the largest legitimate message (a telemetry sample) is about 3 KiB.
pub const MAX_PAYLOAD_BYTES: usize = 64 * 1024;

/// What kind of problem a [`DecodeError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DecodeErrorKind {
    /// The payload is not UTF-8 (JSON text must be).
    NotUtf8,
    /// The payload is not well-formed JSON (or has trailing characters).
    Syntax,
    /// A value has the wrong JSON type (a string where a number belongs, ...).
    WrongType,
    /// A required field is absent.
    MissingField,
    /// A field the type does not have (typos are refused, not ignored).
    UnknownField,
    /// A number does not fit its type: `1e999` for an `f64`, `-1` for a `u32`.
    OutOfRange,
    /// A NaN or infinity (`NaN`/`Infinity` literals, or a non-finite value in a request
    /// built in Rust).
    NonFinite,
    /// A well-typed value that is not allowed: an unknown name, a bad id, a wrong array
    /// length.
    InvalidValue,
    /// The payload exceeds [`MAX_PAYLOAD_BYTES`].
    TooLarge,
}

impl DecodeErrorKind {
    /// Every kind.
    pub const ALL: [DecodeErrorKind; 9] = [
        Self::NotUtf8,
        Self::Syntax,
        Self::WrongType,
        Self::MissingField,
        Self::UnknownField,
        Self::OutOfRange,
        Self::NonFinite,
        Self::InvalidValue,
        Self::TooLarge,
    ];

    /// The stable snake_case name (used as `ErrorReply::reason`).
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::NotUtf8 => "not_utf8",
            Self::Syntax => "syntax",
            Self::WrongType => "wrong_type",
            Self::MissingField => "missing_field",
            Self::UnknownField => "unknown_field",
            Self::OutOfRange => "out_of_range",
            Self::NonFinite => "non_finite",
            Self::InvalidValue => "invalid_value",
            Self::TooLarge => "too_large",
        }
    }
}

impl std::fmt::Display for DecodeErrorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A payload that could not be decoded, or a decoded value that cannot become a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", describe(field, message))]
pub struct DecodeError {
    /// The field's path (`plate_linear_velocity[1]`, `counters.telemetry_received`), or
    /// `""` when the problem is the whole payload.
    pub field: String,
    /// What kind of problem.
    pub kind: DecodeErrorKind,
    /// serde's (or this crate's) explanation, without the field and, for field errors,
    /// without the line and column.
    pub message: String,
}

fn describe(field: &str, message: &str) -> String {
    if field.is_empty() {
        format!("payload: {message}")
    } else {
        format!("field `{field}`: {message}")
    }
}

impl DecodeError {
    /// An error of `kind` about `field`.
    pub fn new(field: impl Into<String>, kind: DecodeErrorKind, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            kind,
            message: message.into(),
        }
    }

    /// The [`Reason`] to publish in a `command_rejected` event: [`reason_for`] the kind,
    /// except that an invalid value of an id field (`operator`, `name`, `source_id`,
    /// `trajectory`) is [`Reason::InvalidId`], which says it better.
    pub fn reason(&self) -> Reason {
        let id_field = matches!(
            self.field.as_str(),
            "operator" | "name" | "source_id" | "trajectory"
        );
        if self.kind == DecodeErrorKind::InvalidValue && id_field {
            Reason::InvalidId
        } else {
            reason_for(self.kind)
        }
    }
}

/// The [`Reason`] for a decode problem: a payload that is not the message it should be
/// (not UTF-8, bad syntax, a wrong type, a missing or unknown field, a wrong array length or
/// unknown name, too large) is [`Reason::InvalidPayload`]; a well-formed number that does
/// not fit its type (`1e999`, `-1` for a `u32`) is [`Reason::OutOfRangeCommand`], and a NaN
/// or infinity [`Reason::NonFiniteCommand`], as the core names the same problems. Keeping
/// "could not read it" apart from "read it, and it is out of limits" lets an operator (and
/// an audit of the events) tell a broken client from a bad command. The event's `field`
/// and `message` carry the detail. See also [`DecodeError::reason`].
pub fn reason_for(kind: DecodeErrorKind) -> Reason {
    match kind {
        DecodeErrorKind::NonFinite => Reason::NonFiniteCommand,
        DecodeErrorKind::OutOfRange => Reason::OutOfRangeCommand,
        DecodeErrorKind::NotUtf8
        | DecodeErrorKind::Syntax
        | DecodeErrorKind::WrongType
        | DecodeErrorKind::MissingField
        | DecodeErrorKind::UnknownField
        | DecodeErrorKind::InvalidValue
        | DecodeErrorKind::TooLarge => Reason::InvalidPayload,
    }
}

/// Decodes one JSON value of type `T` from `bytes`, refusing payloads over
/// [`MAX_PAYLOAD_BYTES`], non-UTF-8 text, a top-level array (every payload of the remote
/// API is an object), trailing characters and (for this crate's types, which all deny
/// unknown fields) unknown fields.
///
/// Every `f64` of the result is finite by construction: JSON has no NaN or infinity
/// literal (serde_json refuses `NaN` and `Infinity`, reported here as `NonFinite`), and a
/// number too large for an `f64` (`1e999`) is a serde_json error, reported as `OutOfRange`
/// naming the field. `tests/decode.rs` checks each of these paths.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, DecodeError> {
    if bytes.len() > MAX_PAYLOAD_BYTES {
        return Err(DecodeError::new(
            "",
            DecodeErrorKind::TooLarge,
            format!(
                "payload is {} bytes, at most {MAX_PAYLOAD_BYTES} allowed",
                bytes.len()
            ),
        ));
    }
    if let Err(e) = std::str::from_utf8(bytes) {
        return Err(DecodeError::new(
            "",
            DecodeErrorKind::NotUtf8,
            format!("payload is not UTF-8: {e}"),
        ));
    }
    // serde's derived structs also accept a JSON array of the field values in order; the
    // schemas say "object", and a positional payload is too easy to get wrong, so refuse
    // it here. (Nested structs would still accept one; only `StatusReply::counters` is
    // nested, in a reply the bridge writes.)
    if bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'[') {
        return Err(DecodeError::new(
            "",
            DecodeErrorKind::WrongType,
            "invalid type: sequence, expected a JSON object",
        ));
    }
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = path_string(e.path());
        from_json_error(bytes, path, e.inner())
    })?;
    de.end().map_err(|e| from_json_error(bytes, String::new(), &e))?;
    Ok(value)
}

/// Encodes `value` as compact JSON.
///
/// Cannot fail for this crate's types: serde_json's serializer only fails for maps with
/// non-string keys and for `Serialize` impls that return errors, and these types have
/// neither (no maps, derived impls only). A non-finite `f64` does not fail either: it
/// becomes `null`, which [`decode`] then refuses; see the wire-form docs.
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    serde_json::to_vec(value).expect("cdpr-json types have no maps and derived Serialize impls only")
}

/// `a.b[1].c`, or `""` for the root.
fn path_string(path: &serde_path_to_error::Path) -> String {
    let mut out = String::new();
    for segment in path.iter() {
        match segment {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            // Where serde_path_to_error cannot tell (an EOF inside an object), say nothing
            // rather than print a placeholder.
            Segment::Unknown => {}
        }
    }
    out
}

/// The text between the first pair of backticks in `msg` (serde's `missing field `x``).
fn backticked(msg: &str) -> Option<&str> {
    let start = msg.find('`')? + 1;
    let len = msg[start..].find('`')?;
    Some(&msg[start..start + len])
}

fn join(parent: &str, name: &str) -> String {
    if parent.is_empty() {
        name.to_owned()
    } else {
        format!("{parent}.{name}")
    }
}

/// serde_json's message without its ` at line L column C` suffix.
fn strip_position(msg: &str, e: &serde_json::Error) -> String {
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    msg.strip_suffix(&suffix).unwrap_or(msg).to_owned()
}

/// Whether the token where serde_json stopped is a NaN or infinity literal, which JSON
/// does not have but JavaScript and Python clients like to send.
fn non_finite_literal_at(bytes: &[u8], e: &serde_json::Error) -> bool {
    let Some(line) = bytes.split(|&b| b == b'\n').nth(e.line().saturating_sub(1)) else {
        return false;
    };
    // serde_json's column is 1-based and points at (or just after) the offending byte.
    let from = e.column().saturating_sub(2).min(line.len());
    let tail = &line[from..];
    let tail = tail.strip_prefix(b"-").unwrap_or(tail);
    let tail = tail.strip_prefix(b"+").unwrap_or(tail);
    [&b"NaN"[..], b"nan", b"Infinity", b"inf", b"Inf"]
        .iter()
        .any(|lit| tail.starts_with(lit) || tail.get(1..).is_some_and(|t| t.starts_with(lit)))
}

fn from_json_error(bytes: &[u8], path: String, e: &serde_json::Error) -> DecodeError {
    use serde_json::error::Category;
    let full = e.to_string();
    let msg = strip_position(&full, e);
    match e.classify() {
        Category::Io | Category::Eof => DecodeError::new(path, DecodeErrorKind::Syntax, full),
        Category::Syntax => {
            if msg.starts_with("number out of range") {
                DecodeError::new(path, DecodeErrorKind::OutOfRange, msg)
            } else if msg.starts_with("trailing characters") && !path.is_empty() {
                // serde_json reports an array longer than a fixed-size one this way.
                let msg = "too many elements for a fixed-length array".to_owned();
                DecodeError::new(path, DecodeErrorKind::InvalidValue, msg)
            } else if non_finite_literal_at(bytes, e) {
                let msg = format!("{msg} (JSON has no NaN or infinity)");
                DecodeError::new(path, DecodeErrorKind::NonFinite, msg)
            } else {
                // Keep the position: with no field to name, it is the only pointer.
                DecodeError::new(path, DecodeErrorKind::Syntax, full)
            }
        }
        Category::Data => {
            let (field, kind) = if msg.starts_with("missing field") {
                let name = backticked(&msg).unwrap_or("");
                (join(&path, name), DecodeErrorKind::MissingField)
            } else if msg.starts_with("unknown field") {
                // serde_path_to_error already ends the path with the unknown key.
                let name = backticked(&msg).unwrap_or("");
                let field = if path.ends_with(name) {
                    path
                } else {
                    join(&path, name)
                };
                (field, DecodeErrorKind::UnknownField)
            } else if msg.starts_with("invalid type") {
                (path, DecodeErrorKind::WrongType)
            } else if msg.starts_with("invalid value: integer") {
                (path, DecodeErrorKind::OutOfRange)
            } else {
                // `invalid value`, `invalid length`, `unknown variant`, custom messages.
                (path, DecodeErrorKind::InvalidValue)
            };
            DecodeError::new(field, kind, msg)
        }
    }
}
