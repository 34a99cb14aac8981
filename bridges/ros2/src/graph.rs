//! The ROS 2 graph as rmw_zenoh (Jazzy, 0.2.4 and later) spells it on Zenoh: data key
//! expressions, liveliness tokens (`@ros2_lv/…`), QoS strings, entity GIDs and the
//! 33-byte attachment every sample, query and reply carries. docs/ros2-wire-notes.md §2–5
//! cites the rmw_zenoh source of each rule.

use std::fmt::Write as _;

use crate::msgs::RosType;

/// A checked ROS 2 name part: a namespace (`/cdpr/creator`) or a node/topic base name.
/// ROS 2 allows `[A-Za-z0-9_]` and `/` separators, no empty tokens, no leading digit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    #[error("ROS 2 namespace `{0}` must start with `/`, have no empty or digit-leading parts, and use only A-Z, a-z, 0-9 and `_`")]
    Namespace(String),
    #[error(
        "ROS 2 node name `{0}` must be non-empty, not start with a digit, and use only A-Z, a-z, 0-9 and `_`"
    )]
    Node(String),
    #[error("ROS 2 domain id {0} is not in 0..=232")]
    Domain(u32),
}

fn valid_token(t: &str) -> bool {
    !t.is_empty()
        && !t.starts_with(|c: char| c.is_ascii_digit())
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Who the node is on the graph: its domain, namespace and name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeName {
    domain: u32,
    namespace: String,
    name: String,
}

impl NodeName {
    /// `namespace` is absolute (`/` for the root); `name` a single token.
    pub fn new(domain: u32, namespace: &str, name: &str) -> Result<Self, NameError> {
        // 232 is the largest domain id a DDS port mapping allows; rmw_zenoh keeps the rule.
        if domain > 232 {
            return Err(NameError::Domain(domain));
        }
        let ns = namespace.trim_end_matches('/');
        let ok = namespace.starts_with('/') && (ns.is_empty() || ns[1..].split('/').all(valid_token));
        if !ok {
            return Err(NameError::Namespace(namespace.to_string()));
        }
        if !valid_token(name) {
            return Err(NameError::Node(name.to_string()));
        }
        Ok(Self {
            domain,
            namespace: if ns.is_empty() { "/".into() } else { ns.to_string() },
            name: name.to_string(),
        })
    }

    pub fn domain(&self) -> u32 {
        self.domain
    }

    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// A relative topic or service name resolved in the node's namespace (`joint_states`
    /// → `/cdpr/creator/joint_states`); an absolute one (`/tf`) stays as it is.
    pub fn resolve(&self, topic: &str) -> String {
        if topic.starts_with('/') {
            topic.to_string()
        } else if self.namespace == "/" {
            format!("/{topic}")
        } else {
            format!("{}/{topic}", self.namespace)
        }
    }

    /// The data key of a topic or service: `<domain>/<name without its leading slash>/<DDS
    /// type>/<hash>` (inner slashes kept: the data key is not mangled).
    pub fn data_key(&self, fq_name: &str, ty: &RosType) -> String {
        format!(
            "{}/{}/{}/{}",
            self.domain,
            fq_name.trim_start_matches('/').trim_end_matches('/'),
            ty.dds,
            ty.hash
        )
    }
}

/// `/` → `%`, as rmw_zenoh mangles names inside liveliness tokens.
pub fn mangle(s: &str) -> String {
    s.replace('/', "%")
}

/// The QoS of an endpoint, as much of it as cdpr varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliable: bool,
    pub transient_local: bool,
    pub depth: u32,
}

impl Qos {
    /// rclcpp's default: reliable, volatile, keep last 10 (also services' default).
    pub const DEFAULT: Qos = Qos {
        reliable: true,
        transient_local: false,
        depth: 10,
    };
    /// Latched: reliable, transient local, keep last 1 (`/tf_static`, `robot_description`).
    pub const LATCHED: Qos = Qos {
        reliable: true,
        transient_local: true,
        depth: 1,
    };

    /// rmw_zenoh's `qos_to_keyexpr`: each field in decimal only where it differs from
    /// rmw_zenoh's defaults (reliable, volatile, keep last 42, infinite durations,
    /// automatic liveliness), so `::,10:,:,:,,` is reliable/volatile/depth 10.
    pub fn to_keyexpr(self) -> String {
        let rel = if self.reliable { "" } else { "2" };
        let dur = if self.transient_local { "1" } else { "" };
        let depth = if self.depth == 42 {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{rel}:{dur}:,{depth}:,:,:,,")
    }
}

/// An endpoint's kind, as the token spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Publisher,
    Subscription,
    Service,
}

impl Kind {
    fn code(self) -> &'static str {
        match self {
            Kind::Publisher => "MP",
            Kind::Subscription => "MS",
            Kind::Service => "SS",
        }
    }
}

/// The node's own token: `@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<ns>/<name>`.
pub fn node_token(node: &NodeName, zid: &str, nid: u32) -> String {
    format!(
        "@ros2_lv/{}/{zid}/{nid}/{nid}/NN/%/{}/{}",
        node.domain,
        mangle(&node.namespace),
        node.name
    )
}

/// An endpoint's token: the node's parts, the node's and the entity's ids (`[nid, eid]`),
/// kind, then the mangled name, type, hash and QoS.
pub fn endpoint_token(
    node: &NodeName,
    zid: &str,
    [nid, eid]: [u32; 2],
    kind: Kind,
    fq_name: &str,
    ty: &RosType,
    qos: Qos,
) -> String {
    format!(
        "@ros2_lv/{}/{zid}/{nid}/{eid}/{}/%/{}/{}/{}/{}/{}/{}",
        node.domain,
        kind.code(),
        mangle(&node.namespace),
        node.name,
        mangle(fq_name),
        ty.dds,
        ty.hash,
        qos.to_keyexpr()
    )
}

/// An entity's GID: XXH3-128 (seed 0) of its liveliness token, low 64 bits first, each
/// half little-endian (rmw_zenoh's `Entity` constructor on x86 and ARM).
pub fn gid(token: &str) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes()
}

/// Hex of a GID, for logs and tests.
pub fn gid_hex(g: &[u8; 16]) -> String {
    let mut s = String::with_capacity(32);
    for b in g {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// The per-sample attachment (rmw_zenoh ≥ 0.2.4, `zenoh_ext` serialization of
/// `(i64 sequence, i64 source timestamp ns, [u8; 16] gid)`): 8 + 8 + a LEB128 length byte
/// `0x10` + 16 = 33 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub sequence: i64,
    pub timestamp_ns: i64,
    pub gid: [u8; 16],
}

/// The attachment's size.
pub const ATTACHMENT_LEN: usize = 33;

/// Why an attachment was not rmw_zenoh's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum AttachmentError {
    #[error("no attachment (rmw_zenoh sends one with every sample and request)")]
    Missing,
    #[error("attachment is {0} bytes, not the 33 of rmw_zenoh 0.2.4 or later (sequence, timestamp, GID)")]
    Length(usize),
    #[error("attachment's GID length byte is {0:#04x}, not 0x10")]
    GidLength(u8),
}

impl Attachment {
    pub fn encode(&self) -> [u8; ATTACHMENT_LEN] {
        let mut b = [0u8; ATTACHMENT_LEN];
        b[..8].copy_from_slice(&self.sequence.to_le_bytes());
        b[8..16].copy_from_slice(&self.timestamp_ns.to_le_bytes());
        b[16] = 0x10;
        b[17..].copy_from_slice(&self.gid);
        b
    }

    pub fn decode(b: Option<&[u8]>) -> Result<Self, AttachmentError> {
        let b = b.ok_or(AttachmentError::Missing)?;
        let b: &[u8; ATTACHMENT_LEN] = b.try_into().map_err(|_| AttachmentError::Length(b.len()))?;
        if b[16] != 0x10 {
            return Err(AttachmentError::GidLength(b[16]));
        }
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&b[17..]);
        Ok(Self {
            sequence: i64::from_le_bytes(b[..8].try_into().unwrap_or_default()),
            timestamp_ns: i64::from_le_bytes(b[8..16].try_into().unwrap_or_default()),
            gid,
        })
    }
}

/// An entity on the graph, read from a liveliness token: which session (zid) and node it
/// belongs to, and its kind and name. `None` for a token that is not rmw_zenoh's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entity {
    pub domain: u32,
    pub zid: String,
    pub nid: String,
    pub kind: String,
    pub namespace: String,
    pub node: String,
    /// The topic or service name (unmangled), for an endpoint.
    pub topic: Option<String>,
}

impl Entity {
    pub fn parse(token: &str) -> Option<Self> {
        let parts: Vec<&str> = token.split('/').collect();
        if parts.len() < 9 || parts[0] != "@ros2_lv" || parts.iter().any(|p| p.is_empty()) {
            return None;
        }
        let kind = parts[5];
        let endpoint = kind != "NN";
        if endpoint && parts.len() < 13 {
            return None;
        }
        Some(Self {
            domain: parts[1].parse().ok()?,
            zid: parts[2].to_string(),
            nid: parts[3].to_string(),
            kind: kind.to_string(),
            namespace: parts[7].replace('%', "/"),
            node: parts[8].to_string(),
            topic: endpoint.then(|| parts[9].replace('%', "/")),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{JOINT_STATE, STRING, TF_MESSAGE, TRIGGER};

    /// The design.md talker's token and its GID (docs/ros2-wire-notes.md §4), with rmw_zenoh's
    /// own hash code compiled as the reference.
    #[test]
    fn gid_is_xxh3_128_of_the_token_low_half_first() {
        let token = "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/\
                     std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,7:,:,:,,";
        assert_eq!(gid_hex(&gid(token)), "ac170f31eadcd9ff0cd86d7a17907d1c");
    }

    #[test]
    fn tokens_and_keys_are_spelled_as_rmw_zenoh_does() {
        let n = NodeName::new(0, "/cdpr/creator", "cdpr_creator").unwrap();
        let js = n.resolve("joint_states");
        assert_eq!(js, "/cdpr/creator/joint_states");
        assert_eq!(
            n.data_key(&js, &JOINT_STATE),
            format!(
                "0/cdpr/creator/joint_states/sensor_msgs::msg::dds_::JointState_/{}",
                JOINT_STATE.hash
            )
        );
        assert_eq!(n.resolve("/tf"), "/tf");
        assert_eq!(
            node_token(&n, "abc", 0),
            "@ros2_lv/0/abc/0/0/NN/%/%cdpr%creator/cdpr_creator"
        );
        let t = endpoint_token(
            &n,
            "abc",
            [0, 3],
            Kind::Publisher,
            "/tf_static",
            &TF_MESSAGE,
            Qos::LATCHED,
        );
        assert!(t.starts_with("@ros2_lv/0/abc/0/3/MP/%/%cdpr%creator/cdpr_creator/%tf_static/tf2_msgs::msg::dds_::TFMessage_/RIHS01_"));
        assert!(t.ends_with("/:1:,1:,:,:,,"), "{t}");
        let s = endpoint_token(
            &n,
            "abc",
            [0, 4],
            Kind::Service,
            "/cdpr/creator/estop",
            &TRIGGER,
            Qos::DEFAULT,
        );
        assert!(s.ends_with("/::,10:,:,:,,") && s.contains("/SS/"), "{s}");
        let e = Entity::parse(&s).unwrap();
        assert_eq!((e.zid.as_str(), e.kind.as_str()), ("abc", "SS"));
        assert_eq!(e.topic.as_deref(), Some("/cdpr/creator/estop"));
        assert_eq!(e.namespace, "/cdpr/creator");
        let root = NodeName::new(0, "/", "n").unwrap();
        assert_eq!(
            root.data_key(&root.resolve("chatter"), &STRING),
            format!("0/chatter/std_msgs::msg::dds_::String_/{}", STRING.hash)
        );
        assert_eq!(node_token(&root, "z", 1), "@ros2_lv/0/z/1/1/NN/%/%/n");
    }

    #[test]
    fn qos_strings_match_rmw_zenoh_examples() {
        assert_eq!(Qos::DEFAULT.to_keyexpr(), "::,10:,:,:,,");
        assert_eq!(Qos::LATCHED.to_keyexpr(), ":1:,1:,:,:,,");
        let be = Qos {
            reliable: false,
            transient_local: false,
            depth: 5,
        };
        assert_eq!(be.to_keyexpr(), "2::,5:,:,:,,");
    }

    #[test]
    fn bad_names_are_refused_with_the_rule() {
        assert!(NodeName::new(0, "cdpr", "n").is_err());
        assert!(NodeName::new(0, "/cdpr//x", "n").is_err());
        assert!(NodeName::new(0, "/1cdpr", "n").is_err());
        assert!(NodeName::new(0, "/cdpr", "my-node").is_err());
        assert!(NodeName::new(300, "/cdpr", "n").is_err());
        assert_eq!(NodeName::new(0, "/cdpr/", "n").unwrap().namespace(), "/cdpr");
    }

    #[test]
    fn attachment_is_33_bytes_and_round_trips() {
        let a = Attachment {
            sequence: 1,
            timestamp_ns: 1_700_000_000_123_456_789,
            gid: [0xac; 16],
        };
        let b = a.encode();
        assert_eq!(
            &b[..17],
            &[1, 0, 0, 0, 0, 0, 0, 0, 0x15, 0xcd, 0x85, 0x3d, 0xfe, 0x9c, 0x97, 0x17, 0x10]
        );
        assert_eq!(Attachment::decode(Some(&b)), Ok(a));
        assert_eq!(Attachment::decode(None), Err(AttachmentError::Missing));
        assert_eq!(
            Attachment::decode(Some(&b[..20])),
            Err(AttachmentError::Length(20))
        );
    }
}
