//! The trajectory file (TOML) as people write it, and its validation into a [`Trajectory`].
//!
//! Every table denies unknown keys, so a misspelt key is an error rather than a silently
//! ignored default. Every message names the file and the dotted field
//! (`segments[2].duration`), in the same [`ConfigError`] shape as robot configs. Segment
//! indices in messages are 0-based, like TOML array positions in `segments[i]`.

use super::{Segment, Trajectory};
use crate::error::ConfigError;
use crate::geometry::rotation::rot_rpy;
use crate::{Matrix3, Vector3};
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::fmt;

/// The whole file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryFile {
    /// Free text: what the trajectory is for.
    #[serde(default)]
    pub description: String,
    pub start: StartEntry,
    /// The segments, run in file order. Missing or empty is refused with a clear message
    /// (hence the default: serde's own "missing field" would not say why it matters).
    #[serde(default)]
    pub segments: Vec<SegmentEntry>,
}

/// Where the trajectory starts.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StartEntry {
    /// Plate position O1 in F0 at `t = 0` (m).
    pub plate_position: [f64; 3],
    /// Plate orientation to hold, roll/pitch/yaw in degrees (`R = Rz Ry Rx`). Level by default.
    #[serde(default)]
    pub plate_rpy_deg: [f64; 3],
    /// Sphere orientation `0R2` at `t = 0` as ZYX Euler angles in degrees. Identity by default.
    #[serde(default)]
    pub sphere_rpy_deg: [f64; 3],
}

/// One segment as written.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SegmentEntry {
    /// Duration (s), finite and > 0.
    pub duration: f64,
    /// Plate position target O1 in F0 at the end of the segment (m); absent: hold.
    #[serde(default)]
    pub plate_position: Option<[f64; 3]>,
    /// What carries the plate; `"suspended"` (on the cables) unless said otherwise.
    #[serde(default)]
    pub plate: PlateMode,
    /// Sphere motion: `"still"` (default) or `{ axis = [x, y, z], angle_deg = a }`.
    #[serde(default)]
    pub sphere: SphereEntry,
}

/// What carries the plate during a segment.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PlateMode {
    /// The cables carry the plate (the normal case).
    #[default]
    Suspended,
    /// The plate rests on its support (Trajectory 1): it cannot move.
    OnSupport,
}

/// The sphere's motion during a segment.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum SphereEntry {
    #[default]
    Still,
    Rotate(RotateEntry),
}

/// A rotation of the sphere about a fixed F0 axis.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RotateEntry {
    /// Rotation axis in F0; any non-zero length (it is normalised).
    pub axis: [f64; 3],
    /// Rotation angle over the segment (degrees, signed: right-hand rule about `axis`).
    pub angle_deg: f64,
}

/// `sphere = "still"` or `sphere = { axis = [...], angle_deg = ... }`. Hand-written so that a
/// table with a misspelt key reports that key (an untagged enum would only say "no variant
/// matched").
impl<'de> Deserialize<'de> for SphereEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SphereEntry;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"still\" or a table { axis = [x, y, z], angle_deg = a }")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<SphereEntry, E> {
                match s {
                    "still" => Ok(SphereEntry::Still),
                    other => Err(E::custom(format!(
                        "unknown sphere motion `{other}`: expected \"still\" or \
                         {{ axis = [x, y, z], angle_deg = a }}"
                    ))),
                }
            }
            fn visit_map<M: MapAccess<'de>>(self, m: M) -> Result<SphereEntry, M::Error> {
                RotateEntry::deserialize(de::value::MapAccessDeserializer::new(m)).map(SphereEntry::Rotate)
            }
        }
        d.deserialize_any(V)
    }
}

fn invalid(origin: &str, field: String, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        origin: origin.to_string(),
        field,
        reason: reason.into(),
    }
}

fn finite3(origin: &str, field: String, v: [f64; 3]) -> Result<Vector3, ConfigError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(v))
    } else {
        Err(invalid(
            origin,
            field,
            format!("must be finite numbers, got {v:?}"),
        ))
    }
}

fn rpy_deg(origin: &str, field: &str, v: [f64; 3]) -> Result<Matrix3, ConfigError> {
    let r = finite3(origin, field.to_string(), v)?;
    Ok(rot_rpy(r.x.to_radians(), r.y.to_radians(), r.z.to_radians()))
}

impl TrajectoryFile {
    /// Validates into a [`Trajectory`]; `origin` (usually the path) prefixes every message.
    pub fn validate(&self, origin: &str) -> Result<Trajectory, ConfigError> {
        let start = finite3(origin, "start.plate_position".into(), self.start.plate_position)?;
        let plate_r = rpy_deg(origin, "start.plate_rpy_deg", self.start.plate_rpy_deg)?;
        let sphere_r = rpy_deg(origin, "start.sphere_rpy_deg", self.start.sphere_rpy_deg)?;
        if self.segments.is_empty() {
            return Err(invalid(
                origin,
                "segments".into(),
                "a trajectory needs at least one segment: add a [[segments]] table",
            ));
        }
        let mut segments = Vec::with_capacity(self.segments.len());
        let mut p = start;
        for (i, e) in self.segments.iter().enumerate() {
            let f = |name: &str| format!("segments[{i}].{name}");
            if !(e.duration.is_finite() && e.duration > 0.0) {
                return Err(invalid(
                    origin,
                    f("duration"),
                    format!("must be a positive number of seconds, got {}", e.duration),
                ));
            }
            let on_support = e.plate == PlateMode::OnSupport;
            let p1 = match e.plate_position {
                Some(v) => finite3(origin, f("plate_position"), v)?,
                None => p,
            };
            if on_support && p1 != p {
                return Err(invalid(
                    origin,
                    f("plate_position"),
                    "a plate on its support cannot move: drop plate_position or use \
                     plate = \"suspended\"",
                ));
            }
            let (axis, angle) = match e.sphere {
                SphereEntry::Still => (Vector3::zeros(), 0.0),
                SphereEntry::Rotate(r) => {
                    let a = finite3(origin, f("sphere.axis"), r.axis)?;
                    let n = a.norm();
                    if n <= 1e-12 {
                        return Err(invalid(origin, f("sphere.axis"), "must not be zero"));
                    }
                    if !r.angle_deg.is_finite() {
                        return Err(invalid(
                            origin,
                            f("sphere.angle_deg"),
                            format!("must be a finite number, got {}", r.angle_deg),
                        ));
                    }
                    // A zero angle is a still sphere; keep the axis zero so `sphere_moves` agrees.
                    if r.angle_deg == 0.0 {
                        (Vector3::zeros(), 0.0)
                    } else {
                        (a / n, r.angle_deg.to_radians())
                    }
                }
            };
            segments.push(Segment {
                t0: 0.0,
                duration: e.duration,
                p0: p,
                p1,
                sphere_axis: axis,
                sphere_angle: angle,
                sphere_r0: Matrix3::identity(),
                on_support,
            });
            p = p1;
        }
        let total: f64 = segments.iter().map(|s| s.duration).sum();
        if !total.is_finite() {
            return Err(invalid(origin, "segments".into(), "total duration overflows"));
        }
        Ok(Trajectory::new(
            self.description.clone(),
            origin.to_string(),
            plate_r,
            sphere_r,
            segments,
        ))
    }
}

impl Trajectory {
    /// Parses and validates TOML text; `origin` (a path, usually) prefixes every message.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        crate::error::parse_toml::<TrajectoryFile>(text, origin)?.validate(origin)
    }

    /// Reads, parses and validates a trajectory file.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        let (text, origin) = crate::error::read_config(path)?;
        Self::from_toml_str(&text, &origin)
    }
}
