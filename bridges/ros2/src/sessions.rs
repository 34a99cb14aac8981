//! Who is on the ROS 2 graph, and which of them holds control: pure bookkeeping the node
//! keeps from the liveliness tokens it sees, tested without Zenoh.
//!
//! rmw_zenoh gives every sample and request an attachment with its sender's GID, the
//! XXH3 hash of the sender's liveliness token, and every token names the Zenoh session
//! (`zid`) it belongs to. So the node can tell which *session* (one ROS 2 process) sent a
//! `cmd_vel` or called `acquire_control`. Control is bound to that session, as the JSON
//! API binds it to the session that received the control token: the token the bridge
//! grants is kept here, presented for that session's commands and never for another's,
//! whatever the other writes in its messages (nothing in a ROS 2 message names a sender).
//!
//! Each session is an operator `ros2_<first 11 hex digits of its zid>` (the core allows
//! 16 bytes), present while any of its tokens is, gone (stopping the robot if it held
//! control) when the last one goes: a killed ROS 2 process loses its tokens with its
//! session.

use std::collections::HashMap;

use cdpr_zenoh::{ControlToken, SourceId};

use crate::graph::{gid, Entity};

/// A ROS 2 session as an operator.
pub fn operator_of(zid: &str) -> SourceId {
    let short: String = zid.chars().filter(|c| c.is_ascii_hexdigit()).take(11).collect();
    // Hex digits and `ros2_` only: always a valid id.
    SourceId::parse(&format!("ros2_{short}")).unwrap_or(SourceId::BRIDGE)
}

/// What a liveliness change meant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Change {
    /// A session's first token: it is present.
    Arrived(SourceId),
    /// A session's last token went: it is gone.
    Left(SourceId),
    Nothing,
}

/// The graph as far as control needs it.
#[derive(Debug, Default)]
pub struct Sessions {
    /// GID → the session's zid.
    entities: HashMap<[u8; 16], String>,
    /// zid → number of its tokens.
    tokens: HashMap<String, usize>,
    /// zid → the control token granted to it.
    granted: HashMap<String, ControlToken>,
    own_zid: String,
}

impl Sessions {
    /// `own_zid`: the bridge's session, whose own tokens are not an operator.
    pub fn new(own_zid: &str) -> Self {
        Self {
            own_zid: own_zid.to_string(),
            ..Self::default()
        }
    }

    /// A liveliness token appeared.
    pub fn token_put(&mut self, key: &str) -> Change {
        let Some(e) = Entity::parse(key) else {
            return Change::Nothing;
        };
        if e.zid == self.own_zid || self.entities.insert(gid(key), e.zid.clone()).is_some() {
            return Change::Nothing;
        }
        let n = self.tokens.entry(e.zid.clone()).or_default();
        *n += 1;
        if *n == 1 {
            Change::Arrived(operator_of(&e.zid))
        } else {
            Change::Nothing
        }
    }

    /// A liveliness token vanished.
    pub fn token_deleted(&mut self, key: &str) -> Change {
        let Some(zid) = self.entities.remove(&gid(key)) else {
            return Change::Nothing;
        };
        let Some(n) = self.tokens.get_mut(&zid) else {
            return Change::Nothing;
        };
        *n -= 1;
        if *n > 0 {
            return Change::Nothing;
        }
        self.tokens.remove(&zid);
        self.granted.remove(&zid);
        Change::Left(operator_of(&zid))
    }

    /// The session of the entity with `gid`, if its token was seen.
    pub fn session_of(&self, gid: &[u8; 16]) -> Option<&str> {
        self.entities.get(gid).map(String::as_str)
    }

    /// The control token granted to `zid`, if any.
    pub fn token_of(&self, zid: &str) -> Option<&ControlToken> {
        self.granted.get(zid)
    }

    /// Control was granted to `zid` with `token`.
    pub fn granted(&mut self, zid: &str, token: ControlToken) {
        self.granted.insert(zid.to_string(), token);
    }

    /// `zid` released or lost control.
    pub fn forget(&mut self, zid: &str) {
        self.granted.remove(zid);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::{endpoint_token, node_token, Kind, NodeName, Qos};
    use crate::msgs::TWIST;

    fn tokens(zid: &str) -> (String, String) {
        let n = NodeName::new(0, "/", "teleop").unwrap();
        (
            node_token(&n, zid, 0),
            endpoint_token(&n, zid, [0, 1], Kind::Publisher, "/cmd_vel", &TWIST, Qos::DEFAULT),
        )
    }

    #[test]
    fn a_session_is_present_from_its_first_token_to_its_last() {
        let mut s = Sessions::new("b1d9");
        let (node, publ) = tokens("1f2e3d4c5b6a79");
        let op = operator_of("1f2e3d4c5b6a79");
        assert_eq!(op.as_str(), "ros2_1f2e3d4c5b6");
        assert_eq!(s.token_put(&node), Change::Arrived(op));
        assert_eq!(s.token_put(&publ), Change::Nothing);
        assert_eq!(s.token_put(&publ), Change::Nothing, "a repeated put counts once");
        assert_eq!(s.session_of(&gid(&publ)), Some("1f2e3d4c5b6a79"));
        s.granted("1f2e3d4c5b6a79", ControlToken::from_bytes([7; 16]));
        assert!(s.token_of("1f2e3d4c5b6a79").is_some());
        assert_eq!(s.token_deleted(&publ), Change::Nothing);
        assert_eq!(s.token_deleted(&node), Change::Left(op));
        assert!(
            s.token_of("1f2e3d4c5b6a79").is_none(),
            "a session that left holds nothing"
        );
        assert_eq!(s.session_of(&gid(&publ)), None);
    }

    #[test]
    fn the_bridges_own_tokens_and_foreign_ones_are_not_operators() {
        let mut s = Sessions::new("b1d9");
        let (node, _) = tokens("b1d9");
        assert_eq!(s.token_put(&node), Change::Nothing);
        assert_eq!(s.token_put("@ros2_lv/0/x"), Change::Nothing);
        assert_eq!(s.token_put("cdpr/creator/operators/alice"), Change::Nothing);
        assert_eq!(s.token_deleted("@ros2_lv/0/never/seen"), Change::Nothing);
    }

    #[test]
    fn control_granted_to_one_session_is_not_anothers() {
        let mut s = Sessions::new("b1d9");
        for z in ["aaaa", "bbbb"] {
            s.token_put(&tokens(z).0);
        }
        s.granted("aaaa", ControlToken::from_bytes([1; 16]));
        assert!(s.token_of("bbbb").is_none());
        s.forget("aaaa");
        assert!(s.token_of("aaaa").is_none());
    }
}
