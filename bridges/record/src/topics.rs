//! Channel names, schemas and JSON encoding of the recorded streams.

use cdpr_json::{
    DriveFeedbackJson, DriveSetpointJson, EventJson, OperatorCommandJson, TelemetryJson, TruthJson,
};
use cdpr_msgs::Stream;

use crate::ports::Sample;

/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// `/cdpr/<robot>/<stream>`.
pub fn topic(robot: &str, stream: Stream) -> String {
    format!("/cdpr/{robot}/{}", stream.suffix())
}

/// The name of a stream's schema in `cdpr_json::schemas()` (and `configs/schemas/`).
pub fn schema_name(stream: Stream) -> &'static str {
    match stream {
        Stream::Command => "OperatorCommand",
        Stream::Setpoint => "DriveSetpoint",
        Stream::Feedback => "DriveFeedback",
        Stream::Telemetry => "Telemetry",
        Stream::Event => "Event",
        Stream::Truth => "Truth",
    }
}

/// The JSON Schema text of a stream (from `cdpr_json::schemas()`).
pub fn schema_text(stream: Stream) -> String {
    let name = schema_name(stream);
    cdpr_json::schemas()
        .into_iter()
        .find(|s| s.name == name)
        .map(|s| s.contents())
        .expect("every stream has a schema in cdpr-json")
}

/// The stream a recorded topic carries (its last path segment), if it is one.
pub fn stream_of_topic(topic: &str) -> Option<Stream> {
    let last = topic.rsplit('/').next()?;
    Stream::ALL.into_iter().find(|s| s.suffix() == last)
}

/// Parses a stream name (`command`, `setpoint`, `feedback`, `telemetry`, `event`, `truth`;
/// `events` and `commands` are accepted too).
pub fn parse_stream(s: &str) -> Option<Stream> {
    match s.trim() {
        "command" | "commands" => Some(Stream::Command),
        "setpoint" | "setpoints" => Some(Stream::Setpoint),
        "feedback" => Some(Stream::Feedback),
        "telemetry" => Some(Stream::Telemetry),
        "event" | "events" => Some(Stream::Event),
        "truth" => Some(Stream::Truth),
        _ => None,
    }
}

/// The sample as its cdpr-json wire form.
pub fn encode(sample: &Sample) -> Vec<u8> {
    match sample {
        Sample::Command(m) => cdpr_json::encode(&OperatorCommandJson::from(m)),
        Sample::Setpoint(m) => cdpr_json::encode(&DriveSetpointJson::from(m)),
        Sample::Feedback(m) => cdpr_json::encode(&DriveFeedbackJson::from(m)),
        Sample::Telemetry(m) => cdpr_json::encode(&TelemetryJson::from(m)),
        Sample::Event(m) => cdpr_json::encode(&EventJson::from(m)),
        Sample::Truth(m) => cdpr_json::encode(&TruthJson::from(m)),
    }
}

/// A recorded message of `stream` back into its payload.
pub fn decode(stream: Stream, data: &[u8]) -> Result<Sample, cdpr_json::DecodeError> {
    Ok(match stream {
        Stream::Command => Sample::Command((&cdpr_json::decode::<OperatorCommandJson>(data)?).try_into()?),
        Stream::Setpoint => Sample::Setpoint((&cdpr_json::decode::<DriveSetpointJson>(data)?).try_into()?),
        Stream::Feedback => Sample::Feedback((&cdpr_json::decode::<DriveFeedbackJson>(data)?).try_into()?),
        Stream::Telemetry => Sample::Telemetry((&cdpr_json::decode::<TelemetryJson>(data)?).try_into()?),
        Stream::Event => Sample::Event((&cdpr_json::decode::<EventJson>(data)?).try_into()?),
        Stream::Truth => Sample::Truth((&cdpr_json::decode::<TruthJson>(data)?).try_into()?),
    })
}
