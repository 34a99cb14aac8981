//! Identifiers as types: [`SourceId`] (who sends a command or asks for control) and
//! [`TrajectoryName`], each checked once, where a front-end reads it from the wire.
//!
//! The rule is the core's (`cdpr_msgs`: 1 to N bytes of `[A-Za-z0-9_-]`, N = 16 for a
//! source, 32 for a trajectory), so an id that parses here is one the core accepts, and the
//! bytes the core receives are the padded array this type already holds: nothing downstream
//! (arbitration, the queue, the events) checks or encodes the id again. A test compares the
//! rule with `OperatorCommand::new` on arbitrary strings.

use std::fmt;

use cdpr_msgs::{SOURCE_ID_LEN, TRAJECTORY_NAME_LEN};

/// Why a text is not an identifier. The messages are those of the JSON decoder
/// (`cdpr_json`), word for word, because they reach operators in `invalid_payload`
/// replies and `command_rejected` events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum InvalidId {
    #[error("is empty")]
    Empty,
    #[error("is {len} bytes long, at most {max} allowed")]
    TooLong { len: usize, max: usize },
    #[error("has {ch:?} at byte {index}; only A-Z, a-z, 0-9, '_' and '-' are allowed")]
    BadChar { ch: char, index: usize },
}

/// A checked identifier of at most `N` bytes, NUL-padded as in the core's messages.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct Ident<const N: usize>([u8; N]);

const fn is_id_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_' || b == b'-'
}

impl<const N: usize> Ident<N> {
    fn parse(s: &str) -> Result<Self, InvalidId> {
        if s.is_empty() {
            return Err(InvalidId::Empty);
        }
        if s.len() > N {
            return Err(InvalidId::TooLong { len: s.len(), max: N });
        }
        if let Some((index, ch)) = s
            .char_indices()
            .find(|&(_, c)| !(c.is_ascii() && is_id_byte(c as u8)))
        {
            return Err(InvalidId::BadChar { ch, index });
        }
        let mut b = [0u8; N];
        b[..s.len()].copy_from_slice(s.as_bytes());
        Ok(Self(b))
    }

    fn as_str(&self) -> &str {
        let len = self.0.iter().position(|&b| b == 0).unwrap_or(N);
        // Only ASCII bytes were ever stored: this cannot fail.
        std::str::from_utf8(&self.0[..len]).unwrap_or_default()
    }
}

/// Who sends a command, asks for control or shows a liveliness token: 1 to 16 bytes of
/// `[A-Za-z0-9_-]`. `Copy` and compared as 16 bytes, so the arbiter and the queue handle
/// it without allocating.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SourceId(Ident<SOURCE_ID_LEN>);

impl SourceId {
    /// The source of what the bridge itself sends: the stop when control ends, an e-stop
    /// whose payload named no valid operator.
    pub const BRIDGE: SourceId = SourceId(Ident(*b"bridge\0\0\0\0\0\0\0\0\0\0"));

    /// Checks `s` against the core's rule for source ids.
    pub fn parse(s: &str) -> Result<Self, InvalidId> {
        Ident::parse(s).map(Self)
    }

    pub fn as_str(&self) -> &str {
        self.0.as_str()
    }

    /// The id as the core's messages carry it (`OperatorCommand::source_id`,
    /// `Event::source_id`).
    pub fn to_bytes(self) -> [u8; SOURCE_ID_LEN] {
        self.0 .0
    }
}

impl fmt::Display for SourceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Debug for SourceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SourceId({:?})", self.as_str())
    }
}

impl PartialEq<&str> for SourceId {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// The name of a trajectory the core looks up in its own directory: 1 to 32 bytes of
/// `[A-Za-z0-9_-]`, so never a path.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct TrajectoryName(Ident<TRAJECTORY_NAME_LEN>);

impl TrajectoryName {
    pub fn parse(s: &str) -> Result<Self, InvalidId> {
        Ident::parse(s).map(Self)
    }

    pub fn as_str(&self) -> &str {
        self.0.as_str()
    }

    /// The name as `OperatorCommand::trajectory` carries it.
    pub fn to_bytes(self) -> [u8; TRAJECTORY_NAME_LEN] {
        self.0 .0
    }
}

impl fmt::Debug for TrajectoryName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "TrajectoryName({:?})", self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_msgs::OperatorCommand;
    use proptest::prelude::*;

    #[test]
    fn the_bridge_constant_is_a_parsed_id() {
        assert_eq!(SourceId::parse("bridge"), Ok(SourceId::BRIDGE));
        assert_eq!(SourceId::BRIDGE.as_str(), "bridge");
        assert_eq!(SourceId::BRIDGE.to_string(), "bridge");
    }

    #[test]
    fn refusals_say_what_is_wrong() {
        assert_eq!(SourceId::parse(""), Err(InvalidId::Empty));
        assert_eq!(
            SourceId::parse(&"x".repeat(17)),
            Err(InvalidId::TooLong { len: 17, max: 16 })
        );
        assert_eq!(
            SourceId::parse("a/b"),
            Err(InvalidId::BadChar { ch: '/', index: 1 })
        );
        assert_eq!(
            SourceId::parse("é").unwrap_err().to_string(),
            "has 'é' at byte 0; only A-Z, a-z, 0-9, '_' and '-' are allowed"
        );
        assert!(SourceId::parse(&"x".repeat(16)).is_ok());
        assert!(TrajectoryName::parse(&"x".repeat(32)).is_ok());
        assert!(TrajectoryName::parse("../etc").is_err());
    }

    proptest! {
        /// The rule is the core's: an id parses exactly when `OperatorCommand::new` takes
        /// it, and the bytes are the ones it would store.
        #[test]
        fn source_ids_follow_the_core_rule(s in "[A-Za-z0-9_\\-/ é*\\x00]{0,20}") {
            let core = OperatorCommand::new(&s, 0, 0);
            let ours = SourceId::parse(&s);
            prop_assert_eq!(core.is_ok(), ours.is_ok());
            if let (Ok(c), Ok(id)) = (core, ours) {
                prop_assert_eq!(c.source_id, id.to_bytes());
                prop_assert_eq!(c.source(), Some(id.as_str()));
                prop_assert_eq!(id.as_str(), s.as_str());
            }
        }

        #[test]
        fn trajectory_names_follow_the_core_rule(s in "[A-Za-z0-9_\\-/.]{0,36}") {
            let core = OperatorCommand::new("a", 0, 0).unwrap().trajectory(&s);
            let ours = TrajectoryName::parse(&s);
            prop_assert_eq!(core.is_ok(), ours.is_ok());
            if let (Ok(c), Ok(n)) = (core, ours) {
                prop_assert_eq!(c.trajectory, n.to_bytes());
            }
        }
    }
}
