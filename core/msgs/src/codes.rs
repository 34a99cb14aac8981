//! Enumerations that travel as `u32` codes.
//!
//! In memory they are ordinary Rust enums; on the wire they are `u32` fields, converted with
//! `code()` and `from_code()`. Codes are stable forever: a code is never reused or
//! renumbered, new variants take new codes (a peer that does not know one gets
//! [`UnknownCode`], never undefined behaviour). `as_str()` gives the snake_case name the
//! Zenoh bridge puts in JSON and the terminal UI shows; names are stable too.
//!
//! Mode and state codes start at 1 so that an all-zero (never written) message does not
//! read as a valid command or as "ok".

use core::fmt;

/// A `u32` on the wire that names no variant of the expected enum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} code {code}")]
pub struct UnknownCode {
    /// Which enum was expected, e.g. `"mode"`.
    pub kind: &'static str,
    /// The code received.
    pub code: u32,
}

/// Declares a `u32`-coded enum with `code`, `from_code`, `as_str`, `from_name`, `ALL` and
/// `Display`, so that the code table and the name table cannot drift apart.
macro_rules! code_enum {
    (
        $(#[$meta:meta])*
        $name:ident, kind = $kind:literal {
            $( $(#[$vmeta:meta])* $variant:ident = $code:literal, $str:literal; )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $( $(#[$vmeta])* $variant = $code, )+
        }

        impl $name {
            /// Every variant, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The stable wire code.
            pub const fn code(self) -> u32 {
                self as u32
            }

            /// The variant of a wire code.
            pub const fn from_code(code: u32) -> Result<Self, UnknownCode> {
                match code {
                    $( $code => Ok($name::$variant), )+
                    _ => Err(UnknownCode { kind: $kind, code }),
                }
            }

            /// The stable snake_case name (used in JSON and on screen).
            pub const fn as_str(self) -> &'static str {
                match self {
                    $( $name::$variant => $str, )+
                }
            }

            /// The variant of a name given by [`Self::as_str`].
            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $( $str => Some($name::$variant), )+
                    _ => None,
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl TryFrom<u32> for $name {
            type Error = UnknownCode;
            fn try_from(code: u32) -> Result<Self, UnknownCode> {
                Self::from_code(code)
            }
        }

        impl From<$name> for u32 {
            fn from(v: $name) -> u32 {
                v.code()
            }
        }
    };
}

code_enum! {
    /// What an [`crate::OperatorCommand`] asks for. `Velocity`, `PoseTarget`, `Trajectory`
    /// and `Hold` are motion modes (telemetry reports the one running); `Estop` and `Reset`
    /// are requests carried on the same stream so that a remote operator, who can only
    /// publish commands, can stop the robot and re-arm it.
    CommandMode, kind = "mode" {
        /// Velocity teleoperation: plate twist and sphere angular velocity.
        Velocity = 1, "velocity";
        /// Move to a plate position (and optionally orientations) over a duration.
        PoseTarget = 2, "pose_target";
        /// Play a named trajectory that the core knows.
        Trajectory = 3, "trajectory";
        /// Hold the current pose, all rates zero.
        Hold = 4, "hold";
        /// Latch an emergency stop. Accepted from any source, never rejected for
        /// arbitration.
        Estop = 5, "estop";
        /// Clear a latched e-stop or fault and return to `Hold`.
        Reset = 6, "reset";
    }
}

code_enum! {
    /// The core's safety state machine, as telemetry and events report it.
    SafetyState, kind = "safety_state" {
        /// Running: commands are followed.
        Ok = 1, "ok";
        /// Decelerating to rest after a stop condition.
        Stopping = 2, "stopping";
        /// At rest, holding; a valid command resumes motion.
        Stopped = 3, "stopped";
        /// Emergency stop latched; only `Reset` leaves it.
        EstopLatched = 4, "estop_latched";
        /// A fault (lost feedback, drive fault, internal error); only `Reset` leaves it.
        Fault = 5, "fault";
        /// The core (re)started and holds where the winches are; only `Reset` by an
        /// operator leaves it, so a restart never resumes a motion on its own.
        Restarted = 6, "restarted";
    }
}

code_enum! {
    /// Why something was refused or why the safety state changed.
    Reason, kind = "reason" {
        /// No reason: the normal case.
        None = 0, "none";
        /// No valid command arrived within the command timeout.
        CommandTimeout = 1, "command_timeout";
        /// No valid drive feedback arrived within the feedback timeout.
        FeedbackLost = 2, "feedback_lost";
        /// An e-stop was requested or triggered.
        Estop = 3, "estop";
        /// A command field was NaN or infinite.
        NonFiniteCommand = 4, "non_finite_command";
        /// A command field was outside its limits (including a non-unit quaternion).
        OutOfRangeCommand = 5, "out_of_range_command";
        /// The tension distribution hit a cable tension bound.
        TensionBound = 6, "tension_bound";
        /// The target was clamped to the workspace.
        WorkspaceClamp = 7, "workspace_clamp";
        /// The command came from a source that is not in control.
        RejectedNotInControl = 8, "rejected_not_in_control";
        /// The command's mode code is unknown.
        UnknownMode = 9, "unknown_mode";
        /// A source id or trajectory name is empty or has characters outside `[A-Za-z0-9_-]`.
        InvalidId = 10, "invalid_id";
        /// A flag or validity mask has bits this version does not define.
        UnknownFlags = 11, "unknown_flags";
        /// The command's sequence number is not newer than the last accepted one.
        StaleCommand = 12, "stale_command";
        /// The trajectory name is well formed but the core has no such trajectory.
        UnknownTrajectory = 13, "unknown_trajectory";
        /// A feedback field was NaN or infinite.
        NonFiniteFeedback = 14, "non_finite_feedback";
        /// A feedback field was outside its plausible range.
        OutOfRangeFeedback = 15, "out_of_range_feedback";
        /// A setpoint field was NaN or infinite.
        NonFiniteSetpoint = 16, "non_finite_setpoint";
        /// A setpoint field was outside the drive's limits.
        OutOfRangeSetpoint = 17, "out_of_range_setpoint";
        /// No tensions within bounds balance the target pose.
        InfeasiblePose = 18, "infeasible_pose";
        /// The loop missed its deadline too often.
        Overrun = 19, "overrun";
        /// The drive reported a fault.
        DriveFault = 20, "drive_fault";
        /// An operator asked for it (a reset, a hold).
        OperatorRequest = 21, "operator_request";
        /// A bug or an unexpected model error; see the core's log.
        InternalError = 22, "internal_error";
        /// The core started (or restarted) and holds where the winches are.
        CoreRestarted = 23, "core_restarted";
        /// The process was asked to stop (SIGINT, SIGTERM, its parent died): the robot
        /// was braked to rest first.
        Shutdown = 24, "shutdown";
        /// A payload could not be decoded (syntax, type, missing or unknown field),
        /// as opposed to a decoded value outside its limits.
        InvalidPayload = 25, "invalid_payload";
        /// The bridge saw no telemetry from the core within its timeout.
        CoreLost = 26, "core_lost";
        /// A control request or command did not come from the session that holds control
        /// (missing or wrong control token, no liveliness token).
        NotTheHolderSession = 27, "not_the_holder_session";
        /// The command would move the plate, which is clamped on its support (bench mode,
        /// `cdpr core --support`): only the sphere can be turned.
        PlateOnSupport = 28, "plate_on_support";
    }
}

code_enum! {
    /// What an [`crate::Event`] reports.
    EventKind, kind = "event_kind" {
        /// An e-stop latched.
        EstopLatched = 1, "estop_latched";
        /// A reset was accepted: e-stop or fault cleared.
        Reset = 2, "reset";
        /// The running motion mode changed.
        ModeChanged = 3, "mode_changed";
        /// An inbound command was refused; `reason` and `field` say why.
        CommandRejected = 4, "command_rejected";
        /// The safety state changed (other than by e-stop or reset).
        SafetyChanged = 5, "safety_changed";
        /// Another source took control (arbitration).
        ControlChanged = 6, "control_changed";
        /// A trajectory started playing.
        TrajectoryStarted = 7, "trajectory_started";
        /// A trajectory reached its end.
        TrajectoryFinished = 8, "trajectory_finished";
        /// The bridge lost the core (no telemetry within its timeout).
        CoreLost = 9, "core_lost";
        /// The bridge hears the core again after a loss.
        CoreBack = 10, "core_back";
    }
}
