//! The Foxglove topics of one robot, shared by the live view and recordings so a layout
//! made for one opens the other.

use cdpr_json::{TelemetryJson, TruthJson};
use cdpr_msgs::{Telemetry, Truth};

/// Message encoding of the JSON channels.
pub const JSON: &str = "json";
/// Schema encoding of the JSON channels.
pub const JSON_SCHEMA: &str = "jsonschema";

/// `/cdpr/<robot>/<what>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    /// `foxglove.FrameTransform`.
    pub tf: String,
    /// `foxglove.SceneUpdate`.
    pub scene: String,
    /// `foxglove.Log`.
    pub log: String,
    /// cdpr's telemetry (JSON), the same channel name and schema as a recording's.
    pub telemetry: String,
    /// A simulator's ground truth (JSON).
    pub truth: String,
}

impl Topics {
    pub fn new(robot: &str) -> Self {
        let t = |what: &str| format!("/cdpr/{robot}/{what}");
        Self {
            tf: t("tf"),
            scene: t("scene"),
            log: t("log"),
            telemetry: t("telemetry"),
            truth: t("truth"),
        }
    }
}

/// The JSON Schema `name` of cdpr-json (`Telemetry`, `Truth`, ...), as a Foxglove schema.
///
/// # Panics
/// If cdpr-json has no schema of that name (a programming error, caught by the tests).
pub fn json_schema(name: &str) -> foxglove::Schema {
    let text = cdpr_json::schemas()
        .into_iter()
        .find(|s| s.name == name)
        .map(|s| s.contents())
        .unwrap_or_else(|| panic!("cdpr-json has no schema {name}"));
    foxglove::Schema::new(name, JSON_SCHEMA, text.into_bytes())
}

pub fn telemetry_json(t: &Telemetry) -> Vec<u8> {
    cdpr_json::encode(&TelemetryJson::from(t))
}

pub fn truth_json(t: &Truth) -> Vec<u8> {
    cdpr_json::encode(&TruthJson::from(t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_json_channels_have_their_schemas() {
        for name in ["Telemetry", "Truth"] {
            let s = json_schema(name);
            assert_eq!(s.encoding, JSON_SCHEMA);
            assert!(!s.data.is_empty());
        }
        assert_eq!(Topics::new("r1").scene, "/cdpr/r1/scene");
    }
}
