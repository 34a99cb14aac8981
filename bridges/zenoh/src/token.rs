//! The control token: what binds control to the Zenoh session that acquired it.
//!
//! Zenoh 1.10 tells a subscriber or a queryable nothing trustworthy about who sent a sample
//! or a query (`source_info` is whatever the sender chose to write, and the authenticated
//! username never reaches the application), and the `operator` field of a payload is
//! self-declared. So the bridge hands the holder a secret instead: 128 random bits, sent
//! only in the reply to its `acquire` query, which Zenoh delivers to the querying session
//! alone. Every later command, renew and release of the holder must carry it as the Zenoh
//! attachment; another session cannot, whatever id it writes. Releasing, lapsing or losing
//! control forgets it.

use std::fmt;
use std::io::Read;

/// 128 random bits, shown as 32 lowercase hex digits.
#[derive(Clone, PartialEq, Eq)]
pub struct ControlToken([u8; ControlToken::BYTES]);

/// No randomness was available: the bridge refuses to grant control rather than grant it
/// with a guessable token.
#[derive(Debug, thiserror::Error)]
#[error("cannot read random bytes from /dev/urandom: {0}")]
pub struct NoRandomness(#[from] std::io::Error);

impl ControlToken {
    /// Length in bytes (hex text is twice that).
    pub const BYTES: usize = 16;

    /// A fresh token from the kernel's CSPRNG (`/dev/urandom`; no random crate is in the
    /// dependency tree for this, and the bridge runs on Linux anyway for iceoryx2).
    pub fn random() -> Result<Self, NoRandomness> {
        let mut b = [0u8; Self::BYTES];
        std::fs::File::open("/dev/urandom")?.read_exact(&mut b)?;
        Ok(Self(b))
    }

    /// A token with given bytes (tests).
    pub const fn from_bytes(b: [u8; Self::BYTES]) -> Self {
        Self(b)
    }

    /// The token as sent: 32 lowercase hex digits.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The token in an attachment or a reply: exactly 32 hex digits (either case),
    /// surrounding ASCII whitespace ignored; `None` for anything else.
    pub fn parse(text: &[u8]) -> Option<Self> {
        let text = text.trim_ascii();
        if text.len() != 2 * Self::BYTES {
            return None;
        }
        let mut b = [0u8; Self::BYTES];
        for (i, pair) in text.chunks_exact(2).enumerate() {
            let hex = std::str::from_utf8(pair).ok()?;
            b[i] = u8::from_str_radix(hex, 16).ok()?;
        }
        Some(Self(b))
    }

    /// Whether `presented` is this token. Compares every byte whatever the first mismatch,
    /// so the time taken tells nothing about how much of a guess was right.
    pub fn matches(&self, presented: Option<&ControlToken>) -> bool {
        let Some(p) = presented else { return false };
        self.0
            .iter()
            .zip(p.0.iter())
            .fold(0u8, |acc, (a, b)| acc | (a ^ b))
            == 0
    }
}

impl fmt::Debug for ControlToken {
    /// Never prints the secret (logs are read by more people than the robot's operators).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("ControlToken(..)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trip_and_refusals() {
        let t = ControlToken::random().unwrap();
        let hex = t.to_hex();
        assert_eq!(hex.len(), 32);
        assert!(hex
            .bytes()
            .all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()));
        assert_eq!(ControlToken::parse(hex.as_bytes()), Some(t.clone()));
        assert_eq!(
            ControlToken::parse(hex.to_uppercase().as_bytes()),
            Some(t.clone())
        );
        assert!(t.matches(Some(&t)));
        assert!(!t.matches(None));
        for bad in [
            "",
            "00",
            &hex[1..],
            &format!("{hex}0"),
            &hex.replace(&hex[..1], "g"),
        ] {
            assert_eq!(ControlToken::parse(bad.as_bytes()), None, "{bad:?}");
        }
        assert!(!format!("{t:?}").contains(&hex), "Debug hides the secret");
    }

    #[test]
    fn tokens_differ() {
        let a = ControlToken::random().unwrap();
        let b = ControlToken::random().unwrap();
        assert_ne!(a, b);
        assert!(!a.matches(Some(&b)));
    }
}
