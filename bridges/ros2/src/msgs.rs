//! The ROS 2 standard messages cdpr speaks, as CDR ([`crate::cdr`]), with their names and
//! RIHS01 type hashes (REP 2011).
//!
//! Hashes are the published ones (rosidl's output for Jazzy; docs/ros2-wire-notes.md §7
//! lists where each is published), and `tests/ros2/rihs01.py` recomputes every one from
//! the message definitions; a test here runs it when Python is present. A wrong hash
//! would make every ROS 2 node ignore the topic, silently: the key would differ.
//!
//! Encoders take plain values and write into a reused [`CdrWriter`]; decoders read only
//! what cdpr takes in (twists, a vector, an empty request) and name the field that is
//! wrong.

use crate::cdr::{CdrError, CdrReader, CdrWriter};

/// A ROS 2 interface type as rmw_zenoh names it in key expressions and tokens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosType {
    /// `pkg/msg/Name`, as `ros2 topic list -t` shows it.
    pub ros: &'static str,
    /// The DDS-style name in keys: `pkg::msg::dds_::Name_`.
    pub dds: &'static str,
    /// `RIHS01_` and 64 hex digits (for a service: the service type's own hash).
    pub hash: &'static str,
}

macro_rules! ros_type {
    ($id:ident, $pkg:literal, $kind:literal, $name:literal, $hash:literal) => {
        pub const $id: RosType = RosType {
            ros: concat!($pkg, "/", $kind, "/", $name),
            dds: concat!($pkg, "::", $kind, "::dds_::", $name, "_"),
            hash: concat!("RIHS01_", $hash),
        };
    };
}

ros_type!(
    STRING,
    "std_msgs",
    "msg",
    "String",
    "df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
);
ros_type!(
    FLOAT64_MULTI_ARRAY,
    "std_msgs",
    "msg",
    "Float64MultiArray",
    "1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"
);
ros_type!(
    TWIST,
    "geometry_msgs",
    "msg",
    "Twist",
    "9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
);
ros_type!(
    TWIST_STAMPED,
    "geometry_msgs",
    "msg",
    "TwistStamped",
    "5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64"
);
ros_type!(
    VECTOR3,
    "geometry_msgs",
    "msg",
    "Vector3",
    "cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d"
);
ros_type!(
    VECTOR3_STAMPED,
    "geometry_msgs",
    "msg",
    "Vector3Stamped",
    "d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a"
);
ros_type!(
    JOINT_STATE,
    "sensor_msgs",
    "msg",
    "JointState",
    "a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
);
ros_type!(
    TF_MESSAGE,
    "tf2_msgs",
    "msg",
    "TFMessage",
    "e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
);
ros_type!(
    MARKER_ARRAY,
    "visualization_msgs",
    "msg",
    "MarkerArray",
    "86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf"
);
ros_type!(
    DIAGNOSTIC_ARRAY,
    "diagnostic_msgs",
    "msg",
    "DiagnosticArray",
    "5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e"
);
ros_type!(
    TRIGGER,
    "std_srvs",
    "srv",
    "Trigger",
    "eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f"
);

/// Every type cdpr uses (the hash test walks it).
pub const ALL_TYPES: [RosType; 11] = [
    STRING,
    FLOAT64_MULTI_ARRAY,
    TWIST,
    TWIST_STAMPED,
    VECTOR3,
    VECTOR3_STAMPED,
    JOINT_STATE,
    TF_MESSAGE,
    MARKER_ARRAY,
    DIAGNOSTIC_ARRAY,
    TRIGGER,
];

/// `builtin_interfaces/Time` from ns since the Unix epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stamp {
    pub sec: i32,
    pub nanosec: u32,
}

impl Stamp {
    pub fn from_unix_ns(ns: u64) -> Self {
        Self {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

fn header(w: &mut CdrWriter, stamp: Stamp, frame: &str) {
    w.i32(stamp.sec).u32(stamp.nanosec).string(frame);
}

/// `std_msgs/String`.
pub fn string(w: &mut CdrWriter, s: &str) {
    w.begin().string(s);
}

/// `sensor_msgs/JointState`: names, then position, velocity, effort (each empty or as long
/// as the names).
pub fn joint_state(
    w: &mut CdrWriter,
    stamp: Stamp,
    names: &[&str],
    position: &[f64],
    velocity: &[f64],
    effort: &[f64],
) {
    w.begin();
    header(w, stamp, "");
    w.string_seq(names.iter().copied());
    w.f64_seq(position).f64_seq(velocity).f64_seq(effort);
}

/// One `geometry_msgs/TransformStamped`. Rotation `[x, y, z, w]` (ROS order).
#[derive(Debug, Clone, PartialEq)]
pub struct Transform<'a> {
    pub stamp: Stamp,
    pub parent: &'a str,
    pub child: &'a str,
    pub translation: [f64; 3],
    pub rotation_xyzw: [f64; 4],
}

/// `tf2_msgs/TFMessage`.
pub fn tf_message(w: &mut CdrWriter, transforms: &[Transform<'_>]) {
    w.begin().count(transforms.len());
    for t in transforms {
        header(w, t.stamp, t.parent);
        w.string(t.child).f64s(&t.translation).f64s(&t.rotation_xyzw);
    }
}

/// `std_msgs/Float64MultiArray` with one dimension named `label`.
pub fn float64_multi_array(w: &mut CdrWriter, label: &str, data: &[f64]) {
    w.begin()
        .count(1)
        .string(label)
        .u32(data.len() as u32)
        .u32(data.len() as u32);
    w.u32(0); // data_offset
    w.f64_seq(data);
}

/// `geometry_msgs/Vector3Stamped`.
pub fn vector3_stamped(w: &mut CdrWriter, stamp: Stamp, frame: &str, v: &[f64; 3]) {
    w.begin();
    header(w, stamp, frame);
    w.f64s(v);
}

/// A `visualization_msgs/Marker` of type `LINE_LIST`: pairs of points, one colour per point.
#[derive(Debug, Clone, PartialEq)]
pub struct LineMarker<'a> {
    pub stamp: Stamp,
    pub frame: &'a str,
    pub ns: &'a str,
    pub id: i32,
    /// Line width, m (`scale.x`).
    pub width: f64,
    pub points: &'a [[f64; 3]],
    /// RGBA per point.
    pub colors: &'a [[f32; 4]],
}

/// Marker type `LINE_LIST` and action `ADD` (visualization_msgs/Marker constants).
pub const MARKER_LINE_LIST: i32 = 5;
pub const MARKER_ADD: i32 = 0;

/// `visualization_msgs/MarkerArray` of line lists (every other field empty or zero: no
/// lifetime, identity pose).
pub fn marker_array(w: &mut CdrWriter, markers: &[LineMarker<'_>]) {
    w.begin().count(markers.len());
    for m in markers {
        header(w, m.stamp, m.frame);
        w.string(m.ns).i32(m.id).i32(MARKER_LINE_LIST).i32(MARKER_ADD);
        w.f64s(&[0.0, 0.0, 0.0]).f64s(&[0.0, 0.0, 0.0, 1.0]); // pose
        w.f64s(&[m.width, 0.0, 0.0]); // scale
        let first = m.colors.first().copied().unwrap_or([1.0; 4]);
        for c in first {
            w.f32(c);
        }
        w.i32(0).u32(0); // lifetime: forever
        w.bool(false); // frame_locked
        w.count(m.points.len());
        for p in m.points {
            w.f64s(p);
        }
        w.count(m.colors.len());
        for c in m.colors {
            for x in c {
                w.f32(*x);
            }
        }
        w.string(""); // texture_resource
        header(w, Stamp::default(), ""); // texture.header
        w.string("").count(0); // texture.format, texture.data
        w.count(0); // uv_coordinates
        w.string("").string(""); // text, mesh_resource
        w.string("").count(0); // mesh_file
        w.bool(false); // mesh_use_embedded_materials
    }
}

/// `diagnostic_msgs/DiagnosticStatus` levels (the message's `byte` constants).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Level {
    Ok = 0,
    Warn = 1,
    Error = 2,
    Stale = 3,
}

/// One `diagnostic_msgs/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub level: Level,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<(&'static str, String)>,
}

/// `diagnostic_msgs/DiagnosticArray`.
pub fn diagnostic_array(w: &mut CdrWriter, stamp: Stamp, statuses: &[Status]) {
    w.begin();
    header(w, stamp, "");
    w.count(statuses.len());
    for s in statuses {
        w.u8(s.level as u8)
            .string(&s.name)
            .string(&s.message)
            .string(&s.hardware_id);
        w.count(s.values.len());
        for (k, v) in &s.values {
            w.string(k).string(v);
        }
    }
}

/// `std_srvs/Trigger` response.
pub fn trigger_response(w: &mut CdrWriter, success: bool, message: &str) {
    w.begin().bool(success).string(message);
}

/// A `geometry_msgs/Twist`: linear and angular velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    pub linear: [f64; 3],
    pub angular: [f64; 3],
}

fn twist_fields(r: &mut CdrReader<'_>) -> Result<Twist, CdrError> {
    Ok(Twist {
        linear: r.f64x3(["linear.x", "linear.y", "linear.z"])?,
        angular: r.f64x3(["angular.x", "angular.y", "angular.z"])?,
    })
}

/// Decodes `geometry_msgs/Twist`.
pub fn decode_twist(bytes: &[u8]) -> Result<Twist, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let t = twist_fields(&mut r)?;
    r.finish()?;
    Ok(t)
}

/// Decodes `geometry_msgs/TwistStamped` (the header is checked, then not used: the
/// bridge's clock stamps commands).
pub fn decode_twist_stamped(bytes: &[u8]) -> Result<Twist, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    r.i32("header.stamp.sec")?;
    r.u32("header.stamp.nanosec")?;
    r.string("header.frame_id")?;
    let t = twist_fields(&mut r)?;
    r.finish()?;
    Ok(t)
}

/// Decodes `geometry_msgs/Vector3`.
pub fn decode_vector3(bytes: &[u8]) -> Result<[f64; 3], CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let v = r.f64x3(["x", "y", "z"])?;
    r.finish()?;
    Ok(v)
}

/// Checks a `std_srvs/Trigger` request: empty (rosidl's one dummy byte, or none).
pub fn decode_trigger_request(bytes: &[u8]) -> Result<(), CdrError> {
    CdrReader::new(bytes)?.finish()
}

#[cfg(test)]
mod tests;
