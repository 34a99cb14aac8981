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
