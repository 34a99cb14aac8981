//! Typed errors of the model crate.
//!
//! Config errors always carry the file (or origin) they came from, the dotted
//! field path and a human reason, so a user can fix the file without reading code.

use thiserror::Error;

/// Why a robot configuration was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    /// The file could not be read at all.
    #[error("{origin}: cannot read: {reason}")]
    Io { origin: String, reason: String },
    /// The text is not valid TOML for the config schema (syntax, wrong type, unknown key).
    #[error("{origin}: {reason}")]
    Parse { origin: String, reason: String },
    /// The TOML parsed but a value is unusable.
    #[error("{origin}: {field}: {reason}")]
    Invalid {
        origin: String,
        field: String,
        reason: String,
    },
}

/// TOML text parsed into a config type, the parser's message (over several lines)
/// indented under the origin: what every config and trajectory loader does.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, origin: &str) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        origin: origin.to_string(),
        reason: e.to_string().trim_end().replace('\n', "\n  "),
    })
}

/// A config file's text and its origin (the path as displayed) for the messages.
pub(crate) fn read_config(path: &std::path::Path) -> Result<(String, String), ConfigError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        origin: origin.clone(),
        reason: e.to_string(),
    })?;
    Ok((text, origin))
}

/// Why a model evaluation could not be carried out at a pose.
#[derive(Debug, Error, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// A cable would have (numerically) zero length: its direction is undefined.
    #[error("cable {cable}: zero length (anchor point at its exit point), direction undefined")]
    ZeroLength { cable: usize },
    /// A pose component is NaN or infinite.
    #[error("pose is not finite")]
    NonFinitePose,
}
