//! The one command type every front-end hands to the ingress, and the one control request.
//!
//! A front-end (the Zenoh JSON API today; ROS 2 and Foxglove later) decodes its own wire
//! format into a [`Command`] and is done: the ids are already [`SourceId`] and
//! [`TrajectoryName`], so nothing after the edge checks them again, and the numbers are
//! what the sender sent. Finiteness and the core's limits are checked once, in the ingress,
//! by the core's own `OperatorCommand::validate` (after arbitration, as always: a
//! non-holder learns it is not in control before it learns its command was too fast).

use cdpr_json::{CommandKind, ControlAction, DecodeError};
use cdpr_msgs::{CommandMode, OperatorCommand};

use crate::source::{SourceId, TrajectoryName};

/// What a command asks, typed by kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandBody {
    /// Plate twist (m/s, rad/s) and sphere angular velocity (rad/s), F0.
    Velocity {
        linear: [f64; 3],
        angular: [f64; 3],
        sphere: [f64; 3],
    },
    /// Reach `position` in `duration_s`, with optional orientations `[w, x, y, z]`.
    Pose {
        position: [f64; 3],
        plate_orientation: Option<[f64; 4]>,
        sphere_orientation: Option<[f64; 4]>,
        duration_s: f64,
    },
    /// Play a trajectory the core knows by name.
    Trajectory(TrajectoryName),
    Hold,
    Estop,
    Reset,
}

impl CommandBody {
    /// The `cmd/<kind>` this is (the kind names rejections and orders the queue).
    pub fn kind(&self) -> CommandKind {
        match self {
            Self::Velocity { .. } => CommandKind::Velocity,
            Self::Pose { .. } => CommandKind::Pose,
            Self::Trajectory(_) => CommandKind::Trajectory,
            Self::Hold => CommandKind::Hold,
            Self::Estop => CommandKind::Estop,
            Self::Reset => CommandKind::Reset,
        }
    }
}

/// A decoded command from one source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub source: SourceId,
    /// The sender's own sequence number, if its format has one: echoed in a rejection
    /// event (`command_sequence`); the bridge numbers forwarded commands itself.
    pub seq: Option<u32>,
    pub body: CommandBody,
}

impl Command {
    pub fn new(source: SourceId, seq: Option<u32>, body: CommandBody) -> Self {
        Self { source, seq, body }
    }

    /// The core's message for this command, numbered and stamped by the bridge, without
    /// checking the ids again: their types say they are valid (`frontend::json` tests
    /// the messages it makes).
    pub fn to_operator_command(&self, sequence: u32, timestamp_ns: u64) -> OperatorCommand {
        let base = OperatorCommand {
            timestamp_ns,
            sequence,
            mode: CommandMode::Hold.code(),
            source_id: self.source.to_bytes(),
            ..OperatorCommand::default()
        };
        match self.body {
            CommandBody::Velocity {
                linear,
                angular,
                sphere,
            } => base.velocity(linear, angular, sphere),
            CommandBody::Pose {
                position,
                plate_orientation,
                sphere_orientation,
                duration_s,
            } => base.pose_target(position, plate_orientation, sphere_orientation, duration_s),
            CommandBody::Trajectory(name) => OperatorCommand {
                mode: CommandMode::Trajectory.code(),
                trajectory: name.to_bytes(),
                ..base
            },
            CommandBody::Hold => base,
            CommandBody::Estop => base.estop(),
            CommandBody::Reset => base.reset(),
        }
    }
}

/// A payload on a command channel that did not decode. Still handed to the ingress: on the
/// e-stop channel it is an e-stop all the same (an e-stop must never fail because of what
/// it carries), on any other it is counted and announced.
#[derive(Debug, Clone, PartialEq)]
pub struct Malformed {
    /// The channel it arrived on.
    pub kind: CommandKind,
    /// What is wrong, naming the field (`DecodeError::reason` gives the event's reason).
    pub error: DecodeError,
    /// The payload's length, for the log.
    pub bytes: usize,
}

/// A request to take, keep or give up control, decoded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlCall {
    pub operator: SourceId,
    pub action: ControlAction,
    /// Requested lease, s; `None`: the bridge's default. The arbiter clamps it.
    pub lease_s: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(s: &str) -> SourceId {
        SourceId::parse(s).unwrap()
    }

    #[test]
    fn builds_what_the_core_expects() {
        let v = Command::new(
            id("alice"),
            Some(7),
            CommandBody::Velocity {
                linear: [0.1, 0.0, 0.0],
                angular: [0.0; 3],
                sphere: [0.0, 0.0, 1.0],
            },
        );
        let c = v.to_operator_command(42, 1000);
        let want = OperatorCommand::new("alice", 42, 1000).unwrap().velocity(
            [0.1, 0.0, 0.0],
            [0.0; 3],
            [0.0, 0.0, 1.0],
        );
        assert_eq!(c, want);
        let t = Command::new(
            id("bob"),
            None,
            CommandBody::Trajectory(TrajectoryName::parse("circle").unwrap()),
        );
        let want = OperatorCommand::new("bob", 1, 2)
            .unwrap()
            .trajectory("circle")
            .unwrap();
        assert_eq!(t.to_operator_command(1, 2), want);
        assert_eq!(t.body.kind(), CommandKind::Trajectory);
        let h = Command::new(SourceId::BRIDGE, None, CommandBody::Hold).to_operator_command(3, 4);
        assert_eq!(h, OperatorCommand::new("bridge", 3, 4).unwrap());
        assert_eq!(h.mode(), Ok(CommandMode::Hold));
    }
}
