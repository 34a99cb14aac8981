//! The player's queryable (`cdpr/<robot>/player/control`): what a remote tool asks a
//! running `cdpr play` and what it is told back. One flat request with an `action`, like
//! [`crate::ControlRequest`], so a client in any language builds it without a tagged union;
//! [`PlayerRequest::validate`] then checks that the action's own field is there (and only
//! it), naming the field when it is not.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::{DecodeError, DecodeErrorKind};

/// What a [`PlayerRequest`] asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlayerAction {
    /// Stop the position where it is (publishing stops; a paused player stays paused).
    Pause,
    /// Continue from the position (a playing player keeps playing).
    Resume,
    /// Move the position to `seconds` after the recording's first sample (clamped to the
    /// recording); keeps the pause state.
    Seek,
    /// Play at `rate` (1: real time, 2: twice as fast, 0: as fast as possible).
    Rate,
    /// Change nothing; reply with the state.
    Status,
}

/// A query on `player/control`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlayerRequest {
    pub action: PlayerAction,
    /// With `seek` only: the new position, s from the recording's first sample.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    /// With `rate` only: the new speed factor, >= 0 (0: as fast as possible).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
}

/// A [`PlayerRequest`] once checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlayerOp {
    Pause,
    Resume,
    /// Absolute position, s.
    SeekTo(f64),
    Rate(f64),
    Status,
}

impl PlayerRequest {
    /// A request of `action` with no argument.
    pub fn new(action: PlayerAction) -> Self {
        Self {
            action,
            seconds: None,
            rate: None,
        }
    }

    /// `seek` to `seconds`.
    pub fn seek(seconds: f64) -> Self {
        Self {
            seconds: Some(seconds),
            ..Self::new(PlayerAction::Seek)
        }
    }

    /// `rate` `x`.
    pub fn rate(x: f64) -> Self {
        Self {
            rate: Some(x),
            ..Self::new(PlayerAction::Rate)
        }
    }

    /// The operation, or an error naming the field at fault: the action's argument is
    /// missing, not finite, out of range, or given to an action that takes another.
    pub fn validate(&self) -> Result<PlayerOp, DecodeError> {
        let extra = |field: &str| {
            DecodeError::new(
                field,
                DecodeErrorKind::UnknownField,
                format!("not used by action `{}`", self.action_name()),
            )
        };
        let need = |field: &str, v: Option<f64>| -> Result<f64, DecodeError> {
            let v = v.ok_or_else(|| {
                DecodeError::new(
                    field,
                    DecodeErrorKind::MissingField,
                    format!("action `{}` needs `{field}`", self.action_name()),
                )
            })?;
            if !v.is_finite() {
                return Err(DecodeError::new(
                    field,
                    DecodeErrorKind::NonFinite,
                    "must be finite",
                ));
            }
            Ok(v)
        };
        match self.action {
            PlayerAction::Seek => {
                if self.rate.is_some() {
                    return Err(extra("rate"));
                }
                let s = need("seconds", self.seconds)?;
                if s < 0.0 {
                    return Err(DecodeError::new(
                        "seconds",
                        DecodeErrorKind::OutOfRange,
                        "must be >= 0 (s from the recording's start)",
                    ));
                }
                Ok(PlayerOp::SeekTo(s))
            }
            PlayerAction::Rate => {
                if self.seconds.is_some() {
                    return Err(extra("seconds"));
                }
                let r = need("rate", self.rate)?;
                if r < 0.0 {
                    return Err(DecodeError::new(
                        "rate",
                        DecodeErrorKind::OutOfRange,
                        "must be >= 0 (0: as fast as possible)",
                    ));
                }
                Ok(PlayerOp::Rate(r))
            }
            a => {
                if self.seconds.is_some() {
                    return Err(extra("seconds"));
                }
                if self.rate.is_some() {
                    return Err(extra("rate"));
                }
                Ok(match a {
                    PlayerAction::Pause => PlayerOp::Pause,
                    PlayerAction::Resume => PlayerOp::Resume,
                    _ => PlayerOp::Status,
                })
            }
        }
    }

    fn action_name(&self) -> &'static str {
        match self.action {
            PlayerAction::Pause => "pause",
            PlayerAction::Resume => "resume",
            PlayerAction::Seek => "seek",
            PlayerAction::Rate => "rate",
            PlayerAction::Status => "status",
        }
    }
}

/// The player's state, the reply to every valid [`PlayerRequest`] (after applying it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlayerReply {
    /// The robot name the recording is played as.
    pub robot: String,
    /// The position, s after the recording's first sample.
    pub position_s: f64,
    /// The recording's length (last minus first played sample), s.
    pub duration_s: f64,
    /// The speed factor (0: as fast as possible).
    pub rate: f64,
    pub paused: bool,
    /// The play restarts at the end.
    pub looped: bool,
    /// Passes started so far (1 on the first).
    pub passes: u64,
    /// Samples published so far.
    pub telemetry_published: u64,
    pub events_published: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decode;

    #[test]
    fn requests_decode_and_validate() {
        let ok = |s: &str| decode::<PlayerRequest>(s.as_bytes()).unwrap().validate().unwrap();
        assert_eq!(ok(r#"{"action":"pause"}"#), PlayerOp::Pause);
        assert_eq!(ok(r#"{"action":"resume"}"#), PlayerOp::Resume);
        assert_eq!(ok(r#"{"action":"status"}"#), PlayerOp::Status);
        assert_eq!(ok(r#"{"action":"seek","seconds":2.5}"#), PlayerOp::SeekTo(2.5));
        assert_eq!(ok(r#"{"action":"rate","rate":0}"#), PlayerOp::Rate(0.0));
        assert_eq!(
            PlayerRequest::seek(1.0).validate().unwrap(),
            PlayerOp::SeekTo(1.0)
        );
        assert_eq!(PlayerRequest::rate(4.0).validate().unwrap(), PlayerOp::Rate(4.0));
    }

    #[test]
    fn bad_requests_name_the_field() {
        let bad = |s: &str| -> DecodeError {
            match decode::<PlayerRequest>(s.as_bytes()) {
                Ok(r) => r.validate().unwrap_err(),
                Err(e) => e,
            }
        };
        let e = bad(r#"{"action":"seek"}"#);
        assert_eq!(
            (e.field.as_str(), e.kind),
            ("seconds", DecodeErrorKind::MissingField)
        );
        let e = bad(r#"{"action":"seek","seconds":-1}"#);
        assert_eq!(
            (e.field.as_str(), e.kind),
            ("seconds", DecodeErrorKind::OutOfRange)
        );
        let e = bad(r#"{"action":"rate","rate":-2}"#);
        assert_eq!((e.field.as_str(), e.kind), ("rate", DecodeErrorKind::OutOfRange));
        let e = bad(r#"{"action":"rate"}"#);
        assert_eq!(e.field, "rate");
        let e = bad(r#"{"action":"pause","rate":2}"#);
        assert_eq!(
            (e.field.as_str(), e.kind),
            ("rate", DecodeErrorKind::UnknownField)
        );
        let e = bad(r#"{"action":"fly"}"#);
        assert_eq!(e.field, "action");
        let e = bad(r#"{"action":"pause","speed":2}"#);
        assert_eq!(
            (e.field.as_str(), e.kind),
            ("speed", DecodeErrorKind::UnknownField)
        );
        assert!(PlayerRequest::rate(f64::NAN).validate().is_err());
    }
}
