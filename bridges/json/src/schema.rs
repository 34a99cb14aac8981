//! The JSON Schemas of every payload, generated from the Rust types so that the committed
//! files in `configs/schemas/` cannot drift from what the code accepts
//! (`tests/schemas.rs` compares them).

use schemars::JsonSchema;

use crate::*;

/// One generated schema and the file it is committed as.
#[derive(Debug, Clone, PartialEq)]
pub struct SchemaFile {
    /// The payload's name in `docs/remote-api.md`, e.g. `"VelocityCommand"`.
    pub name: &'static str,
    /// `"<name>.schema.json"`.
    pub file_name: String,
    /// The schema (JSON Schema 2020-12).
    pub schema: serde_json::Value,
}

/// Adds the `maximum` that schemars leaves out of fixed-width unsigned integers (it writes
/// `"format": "uint32", "minimum": 0` only, and `format` is an annotation most validators
/// ignore): without it a schema-valid `seq` of 2^32 would be refused by the decoder.
fn bound_unsigned(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(obj) => {
            let max = match obj.get("format").and_then(|f| f.as_str()) {
                Some("uint8") => Some(u64::from(u8::MAX)),
                Some("uint16") => Some(u64::from(u16::MAX)),
                Some("uint32") => Some(u64::from(u32::MAX)),
                _ => None,
            };
            if let Some(m) = max {
                obj.entry("maximum").or_insert(m.into());
            }
            obj.values_mut().for_each(bound_unsigned);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(bound_unsigned),
        _ => {}
    }
}

fn file<T: JsonSchema>(name: &'static str) -> SchemaFile {
    let mut schema = schemars::schema_for!(T).to_value();
    bound_unsigned(&mut schema);
    // The API names payloads without the `Json` suffix of the Rust wire types.
    if let Some(obj) = schema.as_object_mut() {
        obj.insert("title".into(), name.into());
    }
    SchemaFile {
        name,
        file_name: format!("{name}.schema.json"),
        schema,
    }
}

/// Every payload's schema, in a fixed order: the wire forms, the operator requests, the
/// queryables' requests and replies.
pub fn schemas() -> Vec<SchemaFile> {
    vec![
        file::<TelemetryJson>("Telemetry"),
        file::<TensionsJson>("Tensions"),
        file::<EventJson>("Event"),
        file::<OperatorCommandJson>("OperatorCommand"),
        file::<DriveSetpointJson>("DriveSetpoint"),
        file::<DriveFeedbackJson>("DriveFeedback"),
        file::<TruthJson>("Truth"),
        file::<VelocityCommand>("VelocityCommand"),
        file::<PoseCommand>("PoseCommand"),
        file::<TrajectoryCommand>("TrajectoryCommand"),
        file::<HoldCommand>("HoldCommand"),
        file::<EstopCommand>("EstopCommand"),
        file::<ResetCommand>("ResetCommand"),
        file::<ControlRequest>("ControlRequest"),
        file::<ControlReply>("ControlReply"),
        file::<PoseCheckRequest>("PoseCheckRequest"),
        file::<PoseCheckReply>("PoseCheckReply"),
        file::<StatusReply>("StatusReply"),
        file::<ConfigReply>("ConfigReply"),
        file::<ErrorReply>("ErrorReply"),
        file::<PlayerRequest>("PlayerRequest"),
        file::<PlayerReply>("PlayerReply"),
    ]
}

/// The schema as committed: pretty JSON with a trailing newline.
impl SchemaFile {
    /// The file's exact contents.
    pub fn contents(&self) -> String {
        let mut s = serde_json::to_string_pretty(&self.schema).expect("a JSON value always serializes");
        s.push('\n');
        s
    }
}
