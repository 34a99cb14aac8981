//! [`TelemetryJson`] (the `cdpr/<robot>/state` publication and the recorded telemetry) and
//! [`TensionsJson`] (the `cdpr/<robot>/tensions` publication).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use cdpr_msgs::{CommandMode, Reason, SafetyState, Telemetry, N_LOOPS, N_MOTORS, SOURCE_ID_LEN};

use crate::codes::{self, code_name, name_code};
use crate::DecodeError;

/// One telemetry sample of the core, field for field as `cdpr/Telemetry/v1`. Codes are
/// names, flag bits are booleans, and measured values are `null` unless measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TelemetryJson {
    /// Core's monotonic clock, ns.
    pub timestamp_ns: u64,
    /// Telemetry sequence number (wrapping).
    pub sequence: u32,
    /// The running motion mode (`velocity`, `pose_target`, `trajectory`, `hold`).
    #[schemars(schema_with = "codes::code_schema::<CommandMode>")]
    pub mode: String,
    /// The safety state (`ok`, `stopping`, `stopped`, `estop_latched`, `fault`).
    #[schemars(schema_with = "codes::code_schema::<SafetyState>")]
    pub safety_state: String,
    /// Why the safety state is what it is (`none` when `ok`).
    #[schemars(schema_with = "codes::code_schema::<Reason>")]
    pub reason: String,
    /// The commanded tensions are within bounds (the pose is wrench-feasible).
    pub feasible: bool,
    /// Tilt compensation is active.
    pub compensation_active: bool,
    /// The task (end-effector) law runs: positions are the sphere centre's, the sphere's
    /// absolute orientation is held. Absent in recordings made before it existed.
    #[serde(default)]
    pub task_control: bool,
    /// No equilibrium keeps the tension margin at the commanded position: the margin is
    /// relaxed to the bounds. Absent in recordings made before it existed.
    #[serde(default)]
    pub margin_relaxed: bool,
    /// The plate rests on its support (bench mode or an on-support trajectory segment):
    /// the command is the support pose, only the wheels move. Absent in older recordings.
    #[serde(default)]
    pub on_support: bool,
    /// This sample is re-published from a recording, not live.
    pub playback: bool,
    /// The pose estimate converged.
    pub estimate_valid: bool,
    /// Flag bits this version does not define (absent when none); refused on decode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_flags: Option<u32>,
    /// Sequence of the last accepted operator command.
    pub command_sequence: u32,
    /// Sequence of the last drive feedback used.
    pub feedback_sequence: u32,
    /// Ticks that overran their period since the core started.
    pub overruns: u32,
    /// The operator in control, `null` when none is.
    #[serde(default)]
    #[schemars(schema_with = "codes::opt_id_schema::<16>")]
    pub source_id: Option<String>,
    /// Commanded position of O1, F0, m.
    pub commanded_position: [f64; 3],
    /// Commanded plate orientation `0R1`, `[w, x, y, z]`.
    pub commanded_orientation: [f64; 4],
    /// Estimated position of O1, F0, m.
    pub estimated_position: [f64; 3],
    /// Estimated plate orientation `0R1`, `[w, x, y, z]`.
    pub estimated_orientation: [f64; 4],
    /// Parasitic inclination of the estimated orientation, rad.
    pub theta_e: f64,
    /// Inclination the model predicts at the commanded motor positions, rad.
    pub tilt_predicted: f64,
    /// Measured inclination, rad (`null` unless measured).
    pub tilt_measured: Option<f64>,
    /// Cable tensions of the commanded pose's distribution, N.
    pub tensions: [f64; N_MOTORS],
    /// Measured cable tensions, N (`null` unless measured).
    pub tensions_measured: Option<[f64; N_MOTORS]>,
    /// Smallest distance of a commanded tension to its bounds, N; negative when violated.
    pub tension_margin: f64,
    /// Desired absolute sphere angular velocity, F0, rad/s.
    pub sphere_rate_desired: [f64; 3],
    /// Measured absolute sphere angular velocity, F0, rad/s (`null` unless measured).
    pub sphere_rate_measured: Option<[f64; 3]>,
    /// Commanded omni-wheel rates, rad/s.
    pub wheel_rates: [f64; N_LOOPS],
    /// Commanded motor positions, m.
    pub motor_positions_commanded: [f64; N_MOTORS],
    /// Commanded motor rates, m/s.
    pub motor_rates_commanded: [f64; N_MOTORS],
    /// Measured motor positions, m.
    pub motor_positions_measured: [f64; N_MOTORS],
    /// Mean tick period over the window, ns.
    pub period_ns: u64,
    /// Largest deviation of a period from nominal over the window, ns.
    pub jitter_ns: u64,
    /// Largest compute time of one tick over the window, ns.
    pub compute_ns: u64,
}

impl From<&Telemetry> for TelemetryJson {
    /// Total (see the crate docs for unknown codes and bits). A measured block whose valid
    /// bit is clear is dropped, so the round trip restores it as zero: exact for samples
    /// that keep invalid blocks zeroed, as the core does.
    fn from(t: &Telemetry) -> Self {
        Self {
            timestamp_ns: t.timestamp_ns,
            sequence: t.sequence,
            mode: code_name::<CommandMode>(t.mode),
            safety_state: code_name::<SafetyState>(t.safety_state),
            reason: code_name::<Reason>(t.reason),
            feasible: t.has(Telemetry::FEASIBLE),
            compensation_active: t.has(Telemetry::COMPENSATION_ACTIVE),
            task_control: t.has(Telemetry::TASK_CONTROL),
            margin_relaxed: t.has(Telemetry::MARGIN_RELAXED),
            on_support: t.has(Telemetry::ON_SUPPORT),
            playback: t.has(Telemetry::PLAYBACK),
            estimate_valid: t.has(Telemetry::ESTIMATE_VALID),
            unknown_flags: codes::unknown_bits(t.flags, Telemetry::KNOWN_FLAGS),
            command_sequence: t.command_sequence,
            feedback_sequence: t.feedback_sequence,
            overruns: t.overruns,
            source_id: codes::decode_id(&t.source_id),
            commanded_position: t.commanded_position,
            commanded_orientation: t.commanded_orientation,
            estimated_position: t.estimated_position,
            estimated_orientation: t.estimated_orientation,
            theta_e: t.theta_e,
            tilt_predicted: t.tilt_predicted,
            tilt_measured: t.tilt_measured(),
            tensions: t.tensions,
            tensions_measured: t.tensions_measured().copied(),
            tension_margin: t.tension_margin,
            sphere_rate_desired: t.sphere_rate_desired,
            sphere_rate_measured: t.sphere_rate_measured().copied(),
            wheel_rates: t.wheel_rates,
            motor_positions_commanded: t.motor_positions_commanded,
            motor_rates_commanded: t.motor_rates_commanded,
            motor_positions_measured: t.motor_positions_measured,
            period_ns: t.period_ns,
            jitter_ns: t.jitter_ns,
            compute_ns: t.compute_ns,
        }
    }
}

impl TryFrom<&TelemetryJson> for Telemetry {
    type Error = DecodeError;

    /// Refuses unknown names, unknown flags and a malformed `source_id`; a `Some` measured
    /// value sets its valid bit.
    fn try_from(j: &TelemetryJson) -> Result<Self, DecodeError> {
        codes::no_unknown_flags(j.unknown_flags)?;
        let mut t = Telemetry {
            timestamp_ns: j.timestamp_ns,
            sequence: j.sequence,
            mode: name_code::<CommandMode>("mode", &j.mode)?,
            safety_state: name_code::<SafetyState>("safety_state", &j.safety_state)?,
            reason: name_code::<Reason>("reason", &j.reason)?,
            flags: 0,
            command_sequence: j.command_sequence,
            feedback_sequence: j.feedback_sequence,
            overruns: j.overruns,
            source_id: codes::encode_opt_id::<SOURCE_ID_LEN>("source_id", j.source_id.as_deref())?,
            commanded_position: j.commanded_position,
            commanded_orientation: j.commanded_orientation,
            estimated_position: j.estimated_position,
            estimated_orientation: j.estimated_orientation,
            theta_e: j.theta_e,
            tilt_predicted: j.tilt_predicted,
            tilt_measured: j.tilt_measured.unwrap_or(0.0),
            tensions: j.tensions,
            tensions_measured: j.tensions_measured.unwrap_or([0.0; N_MOTORS]),
            tension_margin: j.tension_margin,
            sphere_rate_desired: j.sphere_rate_desired,
            sphere_rate_measured: j.sphere_rate_measured.unwrap_or([0.0; 3]),
            wheel_rates: j.wheel_rates,
            motor_positions_commanded: j.motor_positions_commanded,
            motor_rates_commanded: j.motor_rates_commanded,
            motor_positions_measured: j.motor_positions_measured,
            period_ns: j.period_ns,
            jitter_ns: j.jitter_ns,
            compute_ns: j.compute_ns,
        };
        t.set(Telemetry::FEASIBLE, j.feasible);
        t.set(Telemetry::COMPENSATION_ACTIVE, j.compensation_active);
        t.set(Telemetry::TASK_CONTROL, j.task_control);
        t.set(Telemetry::MARGIN_RELAXED, j.margin_relaxed);
        t.set(Telemetry::ON_SUPPORT, j.on_support);
        t.set(Telemetry::PLAYBACK, j.playback);
        t.set(Telemetry::ESTIMATE_VALID, j.estimate_valid);
        t.set(Telemetry::TILT_MEASURED_VALID, j.tilt_measured.is_some());
        t.set(Telemetry::TENSIONS_MEASURED_VALID, j.tensions_measured.is_some());
        t.set(
            Telemetry::SPHERE_RATE_MEASURED_VALID,
            j.sphere_rate_measured.is_some(),
        );
        Ok(t)
    }
}

/// The tension view of one telemetry sample, published on its own so that a tension
/// display need not parse the whole state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TensionsJson {
    /// Core's monotonic clock, ns (that of the telemetry sample).
    pub timestamp_ns: u64,
    /// Sequence of the telemetry sample.
    pub sequence: u32,
    /// Cable tensions of the commanded pose's distribution, N.
    pub tensions: [f64; N_MOTORS],
    /// Measured cable tensions, N (`null` unless measured).
    pub tensions_measured: Option<[f64; N_MOTORS]>,
    /// Smallest distance of a commanded tension to its bounds, N; negative when violated.
    pub tension_margin: f64,
    /// The commanded tensions are within bounds.
    pub feasible: bool,
}

impl From<&Telemetry> for TensionsJson {
    fn from(t: &Telemetry) -> Self {
        Self {
            timestamp_ns: t.timestamp_ns,
            sequence: t.sequence,
            tensions: t.tensions,
            tensions_measured: t.tensions_measured().copied(),
            tension_margin: t.tension_margin,
            feasible: t.has(Telemetry::FEASIBLE),
        }
    }
}
