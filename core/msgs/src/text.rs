//! Short fixed-size text fields (`[u8; N]`, NUL-padded) and the identifier rules.
//!
//! Identifiers (robot names, source ids, trajectory names) are ASCII `[A-Za-z0-9_-]`: safe
//! in service names, file names, JSON and log lines without escaping, and unable to carry
//! path separators, so a remote trajectory name can never escape the core's directory.

use crate::names::NameError;

/// Bytes of a source id (`OperatorCommand::source_id`, ...).
pub const SOURCE_ID_LEN: usize = 16;
/// Bytes of a trajectory name.
pub const TRAJECTORY_NAME_LEN: usize = 32;
/// Bytes of a rejected field's name in an [`crate::Event`].
pub const FIELD_NAME_LEN: usize = 32;

/// Whether `b` may appear in an identifier.
pub(crate) const fn is_id_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_' || b == b'-'
}

/// Checks an identifier: non-empty, at most `max` bytes, only `[A-Za-z0-9_-]`.
pub fn check_id(what: &'static str, s: &str, max: usize) -> Result<(), NameError> {
    if s.is_empty() {
        return Err(NameError::Empty { what });
    }
    if s.len() > max {
        return Err(NameError::TooLong {
            what,
            len: s.len(),
            max,
        });
    }
    match s
        .char_indices()
        .find(|&(_, c)| !(c.is_ascii() && is_id_byte(c as u8)))
    {
        Some((index, ch)) => Err(NameError::InvalidChar { what, ch, index }),
        None => Ok(()),
    }
}

/// Encodes a checked identifier into a NUL-padded array.
pub(crate) fn encode_id<const N: usize>(what: &'static str, s: &str) -> Result<[u8; N], NameError> {
    check_id(what, s, N)?;
    Ok(pad(s.as_bytes()))
}

/// The identifier stored in `bytes`: `None` unless it is non-empty, `[A-Za-z0-9_-]` only,
/// and every byte after the first NUL is NUL too. Allocation-free.
pub(crate) fn decode_id(bytes: &[u8]) -> Option<&str> {
    let len = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    let (text, rest) = bytes.split_at(len);
    if text.is_empty() || !text.iter().all(|&b| is_id_byte(b)) || rest.iter().any(|&b| b != 0) {
        return None;
    }
    // All bytes are ASCII, so this cannot fail.
    core::str::from_utf8(text).ok()
}

/// Copies `src` into a NUL-padded array, truncating to `N` bytes (callers pass ASCII).
pub(crate) fn pad<const N: usize>(src: &[u8]) -> [u8; N] {
    let mut out = [0u8; N];
    let n = src.len().min(N);
    out[..n].copy_from_slice(&src[..n]);
    out
}

/// The UTF-8 text before the first NUL of `bytes`, if it is UTF-8.
pub(crate) fn decode_text(bytes: &[u8]) -> Option<&str> {
    let len = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    core::str::from_utf8(&bytes[..len]).ok()
}
