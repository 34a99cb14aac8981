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

fn file<T: JsonSchema>(name: &'static str) -> SchemaFile {
    let mut schema = schemars::schema_for!(T).to_value();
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
