//! Service names under a robot-name prefix.
//!
//! Every stream of one robot lives under `cdpr/<robot>/`, so two robots (or a simulated and
//! a real one) on one host never see each other's messages, and a recorder can subscribe to
//! all streams of a robot from its name alone.

use iceoryx2::prelude::ServiceName;

use crate::text::check_id;
use crate::{DriveFeedback, DriveSetpoint, Event, OperatorCommand, Telemetry, Truth};

/// Longest accepted robot name, in bytes. Keeps `cdpr/<robot>/<stream>` far below
/// iceoryx2's 255-byte service-name limit.
pub const MAX_ROBOT_NAME_LEN: usize = 64;

/// A robot name, id or tag that is not `[A-Za-z0-9_-]`, is empty, or is too long.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    /// The name is empty.
    #[error("{what} is empty")]
    Empty {
        /// What was being named, e.g. `"robot name"`.
        what: &'static str,
    },
    /// The name is longer than allowed.
    #[error("{what} is {len} bytes long, at most {max} allowed")]
    TooLong {
        /// What was being named.
        what: &'static str,
        /// Its length in bytes.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// The name has a character outside `[A-Za-z0-9_-]`.
    #[error("{what} has {ch:?} at byte {index}; only A-Z, a-z, 0-9, '_' and '-' are allowed")]
    InvalidChar {
        /// What was being named.
        what: &'static str,
        /// The offending character.
        ch: char,
        /// Its byte index.
        index: usize,
    },
}

/// The six streams of a robot. Discriminants index [`ServiceNames`]' table and follow
/// [`Stream::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stream {
    /// Operator commands, bridge/TUI → core ([`OperatorCommand`]).
    Command = 0,
    /// Motor setpoints, core → drive ([`DriveSetpoint`]).
    Setpoint = 1,
    /// Motor feedback, drive → core ([`DriveFeedback`]).
    Feedback = 2,
    /// State for displays and recording, core → everyone ([`Telemetry`]).
    Telemetry = 3,
    /// Discrete happenings, core → everyone ([`Event`]).
    Event = 4,
    /// The simulated plant's true state, simulated drive → recorders, displays, tests
    /// ([`Truth`]); never read by the core. A real drive has none.
    Truth = 5,
}

impl Stream {
    /// All streams, in the order above.
    pub const ALL: [Stream; 6] = [
        Stream::Command,
        Stream::Setpoint,
        Stream::Feedback,
        Stream::Telemetry,
        Stream::Event,
        Stream::Truth,
    ];

    /// The last path element of the service name.
    pub const fn suffix(self) -> &'static str {
        match self {
            Stream::Command => "command",
            Stream::Setpoint => "setpoint",
            Stream::Feedback => "feedback",
            Stream::Telemetry => "telemetry",
            Stream::Event => "event",
            Stream::Truth => "truth",
        }
    }

    /// The versioned type name of the payload the stream carries.
    pub const fn type_name(self) -> &'static str {
        match self {
            Stream::Command => OperatorCommand::TYPE_NAME,
            Stream::Setpoint => DriveSetpoint::TYPE_NAME,
            Stream::Feedback => DriveFeedback::TYPE_NAME,
            Stream::Telemetry => Telemetry::TYPE_NAME,
            Stream::Event => Event::TYPE_NAME,
            Stream::Truth => Truth::TYPE_NAME,
        }
    }
}

/// The iceoryx2 service names of one robot: `cdpr/<robot>/command`, `/setpoint`,
/// `/feedback`, `/telemetry`, `/event`, `/truth`. Each is a publish-subscribe service; a process
/// that wants to be woken may also open an event service of the *same* name (iceoryx2
/// keys services by name and messaging pattern, so the two coexist).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    robot: String,
    names: [ServiceName; 6],
}

impl ServiceNames {
    /// The names for `robot`, which must be 1 to [`MAX_ROBOT_NAME_LEN`] bytes of
    /// `[A-Za-z0-9_-]`.
    pub fn new(robot: &str) -> Result<Self, NameError> {
        check_id("robot name", robot, MAX_ROBOT_NAME_LEN)?;
        let names = Stream::ALL.map(|s| {
            ServiceName::new(&format!("cdpr/{robot}/{}", s.suffix()))
                .expect("a checked robot name always makes a valid, short service name")
        });
        Ok(Self {
            robot: robot.to_owned(),
            names,
        })
    }

    /// The robot name the names were made from.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// The service name of `stream`.
    pub fn get(&self, stream: Stream) -> &ServiceName {
        &self.names[stream as usize]
    }

    /// `cdpr/<robot>/command`.
    pub fn command(&self) -> &ServiceName {
        self.get(Stream::Command)
    }

    /// `cdpr/<robot>/setpoint`.
    pub fn setpoint(&self) -> &ServiceName {
        self.get(Stream::Setpoint)
    }

    /// `cdpr/<robot>/feedback`.
    pub fn feedback(&self) -> &ServiceName {
        self.get(Stream::Feedback)
    }

    /// `cdpr/<robot>/telemetry`.
    pub fn telemetry(&self) -> &ServiceName {
        self.get(Stream::Telemetry)
    }

    /// `cdpr/<robot>/event`.
    pub fn event(&self) -> &ServiceName {
        self.get(Stream::Event)
    }

    /// `cdpr/<robot>/truth`.
    pub fn truth(&self) -> &ServiceName {
        self.get(Stream::Truth)
    }
}
