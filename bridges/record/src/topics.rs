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

/// The topics of the Foxglove frames and scene (`/cdpr/<robot>/tf`, `/cdpr/<robot>/scene`),
/// made from telemetry (and the last feedback) by the writer.
pub fn foxglove_topics(robot: &str) -> [String; 2] {
    [format!("/cdpr/{robot}/tf"), format!("/cdpr/{robot}/scene")]
}

/// The topic of the events as `foxglove.Log` (`/cdpr/<robot>/log`), made from the events.
pub fn foxglove_log_topic(robot: &str) -> String {
    cdpr_foxglove::topics::Topics::new(robot).log
}

/// Every topic a recording of `robot` has, in file order: one per stream, then the
/// Foxglove frames, scene and log. What `--topics` and `--exclude` select from.
pub fn recording_topics(robot: &str) -> Vec<String> {
    let mut v: Vec<String> = Stream::ALL.into_iter().map(|s| topic(robot, s)).collect();
    v.extend(foxglove_topics(robot));
    v.push(foxglove_log_topic(robot));
    v
}

/// What `--topics` / `--exclude` leave to record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSelection {
    /// The streams to subscribe to, in [`Stream::ALL`] order.
    pub streams: Vec<Stream>,
    /// Whether the Foxglove frames and scene are written.
    pub foxglove: bool,
    /// Whether the events are also written as `foxglove.Log`.
    pub foxglove_log: bool,
}

/// A topic filter that cannot be used. Each names the flag and the regex, and lists the
/// topics when the regex matched none (the user's next try needs their names).
#[derive(Debug, thiserror::Error)]
pub enum TopicFilterError {
    #[error("{flag} `{regex}` is not a valid regex: {message}")]
    InvalidRegex {
        flag: &'static str,
        regex: String,
        message: String,
    },
    #[error(
        "{flag} `{regex}` matches no topic (several topics: one regex with `|`, or the flag repeated); \
         the topics are: {}", topics.join(", ")
    )]
    NoMatch {
        flag: &'static str,
        regex: String,
        topics: Vec<String>,
    },
    #[error("--topics/--exclude leave no topic to record; the topics are: {}", topics.join(", "))]
    Empty { topics: Vec<String> },
    #[error(
        "--topics/--exclude select `{selected}` but not `{other}`: the Foxglove frames and scene \
         are written together (select both or neither)"
    )]
    FoxgloveHalf { selected: String, other: String },
    #[error(
        "--topics/--exclude select the Foxglove frames and scene but not `{telemetry}`, which \
         they are made from: select it too, or exclude `tf|scene`"
    )]
    FoxgloveWithoutTelemetry { telemetry: String },
    #[error(
        "--topics/--exclude select the Foxglove log `{log}` but not `{events}`, which it is made \
         from: select it too, or exclude `log`"
    )]
    LogWithoutEvents { log: String, events: String },
}

fn compile(
    flag: &'static str,
    regexes: &[String],
    topics: &[String],
) -> Result<Vec<regex::Regex>, TopicFilterError> {
    regexes
        .iter()
        .map(|r| {
            let re = regex::Regex::new(r).map_err(|e| TopicFilterError::InvalidRegex {
                flag,
                regex: r.clone(),
                message: e.to_string(),
            })?;
            if !topics.iter().any(|t| re.is_match(t)) {
                return Err(TopicFilterError::NoMatch {
                    flag,
                    regex: r.clone(),
                    topics: topics.to_vec(),
                });
            }
            Ok(re)
        })
        .collect()
}

/// The topics of a recording of `robot` that match one of `include` (all when empty) and
/// none of `exclude`. The regexes are searched anywhere in the topic name (`telemetry`
/// selects `/cdpr/<robot>/telemetry`; anchor with `^…$`). A regex that matches no topic is
/// an error rather than an empty channel found after the session.
pub fn select_topics(
    robot: &str,
    include: &[String],
    exclude: &[String],
) -> Result<TopicSelection, TopicFilterError> {
    let topics = recording_topics(robot);
    let inc = compile("--topics", include, &topics)?;
    let exc = compile("--exclude", exclude, &topics)?;
    let chosen =
        |t: &str| (inc.is_empty() || inc.iter().any(|r| r.is_match(t))) && !exc.iter().any(|r| r.is_match(t));
    let streams: Vec<Stream> = Stream::ALL
        .into_iter()
        .filter(|s| chosen(&topic(robot, *s)))
        .collect();
    let [tf, scene] = foxglove_topics(robot);
    let foxglove = match (chosen(&tf), chosen(&scene)) {
        (true, true) => true,
        (false, false) => false,
        (a, _) => {
            let (selected, other) = if a { (tf, scene) } else { (scene, tf) };
            return Err(TopicFilterError::FoxgloveHalf { selected, other });
        }
    };
    let log = foxglove_log_topic(robot);
    let mut foxglove_log = chosen(&log);
    if foxglove_log && !streams.contains(&Stream::Event) {
        // Asked for by name: say what it needs. Left in by an `--exclude event`: it goes
        // with the events.
        if !inc.is_empty() {
            return Err(TopicFilterError::LogWithoutEvents {
                log,
                events: topic(robot, Stream::Event),
            });
        }
        foxglove_log = false;
    }
    if streams.is_empty() && !foxglove {
        return Err(TopicFilterError::Empty { topics });
    }
    if foxglove && !streams.contains(&Stream::Telemetry) {
        return Err(TopicFilterError::FoxgloveWithoutTelemetry {
            telemetry: topic(robot, Stream::Telemetry),
        });
    }
    Ok(TopicSelection {
        streams,
        foxglove,
        foxglove_log,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sel(inc: &[&str], exc: &[&str]) -> Result<TopicSelection, TopicFilterError> {
        let v = |x: &[&str]| x.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        select_topics("r1", &v(inc), &v(exc))
    }

    #[test]
    fn no_filter_records_every_topic() {
        let s = sel(&[], &[]).unwrap();
        assert_eq!(s.streams, Stream::ALL.to_vec());
        assert!(s.foxglove && s.foxglove_log);
        assert_eq!(recording_topics("r1").len(), Stream::ALL.len() + 3);
    }

    #[test]
    fn regexes_are_searched_in_the_topic_names_and_excludes_win() {
        let s = sel(&["telemetry|event"], &[]).unwrap();
        assert_eq!(s.streams, vec![Stream::Telemetry, Stream::Event]);
        assert!(!s.foxglove);
        let s = sel(&["^/cdpr/r1/(tf|scene|telemetry)$"], &[]).unwrap();
        assert_eq!((s.streams, s.foxglove), (vec![Stream::Telemetry], true));
        let s = sel(&[], &["setpoint", "feedback", "tf|scene"]).unwrap();
        assert!(!s.streams.contains(&Stream::Setpoint) && !s.streams.contains(&Stream::Feedback));
        assert!(s.streams.contains(&Stream::Truth) && !s.foxglove);
        // The Foxglove log goes with the events it is made from.
        assert!(sel(&["event|log"], &[]).unwrap().foxglove_log);
        assert!(!sel(&["event"], &[]).unwrap().foxglove_log);
        assert!(!sel(&[], &["event"]).unwrap().foxglove_log);
        let e = sel(&["log|telemetry"], &[]).unwrap_err().to_string();
        assert!(
            e.contains("the Foxglove log `/cdpr/r1/log` but not `/cdpr/r1/event`"),
            "{e}"
        );
        // Repeated --topics: the union.
        let s = sel(&["command", "truth"], &[]).unwrap();
        assert_eq!(s.streams, vec![Stream::Command, Stream::Truth]);
    }

    #[test]
    fn unusable_filters_are_errors_naming_the_flag_and_the_regex() {
        let e = sel(&["telemetry,event"], &[]).unwrap_err().to_string();
        assert!(
            e.starts_with("--topics `telemetry,event` matches no topic"),
            "{e}"
        );
        assert!(
            e.contains("/cdpr/r1/telemetry") && e.contains("/cdpr/r1/scene"),
            "{e}"
        );
        let e = sel(&[], &["nothing"]).unwrap_err().to_string();
        assert!(e.starts_with("--exclude `nothing` matches no topic"), "{e}");
        let e = sel(&["tele(metry"], &[]).unwrap_err().to_string();
        assert!(e.starts_with("--topics `tele(metry` is not a valid regex"), "{e}");
        let e = sel(&[], &["/cdpr"]).unwrap_err().to_string();
        assert!(e.contains("leave no topic to record"), "{e}");
        let e = sel(&[], &["scene"]).unwrap_err().to_string();
        assert!(e.contains("`/cdpr/r1/tf` but not `/cdpr/r1/scene`"), "{e}");
        let e = sel(&[], &["telemetry"]).unwrap_err().to_string();
        assert!(
            e.contains("not `/cdpr/r1/telemetry`, which they are made from"),
            "{e}"
        );
    }
}
