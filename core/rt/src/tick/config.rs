//! [`TickConfig`] (split from `tick.rs` for size).

use super::*;

/// Everything a tick is configured with. Build it with [`TickConfig::for_robot`] and adjust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickConfig {
    /// Nominal tick period, ns (1 kHz: 1,000,000).
    pub period_ns: u64,
    pub shape: ShapeLimits,
    pub safety: SafetyConfig,
    pub command_limits: CommandLimits,
    pub drive_limits: DriveLimits,
    pub controller: ControllerKind,
    /// Where the setpoint starts (plate position, F0, m).
    pub home: Vector3,
    /// Forward kinetostatics options of the pose estimate (stability must be on for the
    /// estimator to follow a falling plate).
    pub estimate: ForwardOptions,
    /// Largest distance (m, any motor) between the drive's first measured positions and
    /// the core's home command that still counts as a fresh start; farther means the core
    /// restarted beside a running drive. Below one tick of shaped motion (`v_max · dt`),
    /// so a fresh start never steps farther than that either.
    pub restart_tolerance: f64,
    /// Rate (m/s per motor) at which the residual between the measured motors at a restart
    /// and the law's command there is taken out, once the restart is reset.
    pub restart_residual_rate: f64,
}

impl TickConfig {
    /// Defaults for `robot` at `rate_hz`: shaping and safety defaults of the model, command
    /// ranges from the shaping limits and the workspace box, the kinetostatic controller,
    /// home at the centre of the workspace box.
    pub fn for_robot(robot: &Robot, rate_hz: f64) -> Self {
        let shape = ShapeLimits::default();
        let p_min = robot.workspace_min;
        let p_max = robot.workspace_max;
        Self {
            period_ns: (1e9 / rate_hz).round() as u64,
            shape,
            safety: SafetyConfig::default(),
            command_limits: CommandLimits {
                max_plate_speed: 2.0 * shape.v_max,
                // The plate's rotation is not commandable (8 motors, 9 DOF).
                max_plate_angular_speed: 0.0,
                max_sphere_angular_speed: 2.0 * shape.w_max,
                position_min: [p_min.x, p_min.y, p_min.z],
                position_max: [p_max.x, p_max.y, p_max.z],
                min_duration_s: 0.05,
                max_duration_s: 3600.0,
                quaternion_tolerance: 1e-3,
            },
            drive_limits: DriveLimits {
                // Loops pay out `l ∓ r_d φ` and the sphere turns without limit.
                position_min: [-1e4; N_CABLES],
                position_max: [1e4; N_CABLES],
                max_rate: 20.0,
                tension_min: -0.1 * robot.t_max,
                tension_max: 2.0 * robot.t_max,
                max_gyro: 100.0,
                max_accel: 1000.0,
                quaternion_tolerance: 1e-3,
            },
            controller: ControllerKind::Kinetostatic,
            home: (p_min + p_max) * 0.5,
            // Stability on: the estimator must tell an unstable branch (which no real plate
            // stays on) from the stable one the plate falls to (`PlateEstimator`).
            estimate: ForwardOptions::default(),
            restart_tolerance: 0.25 * shape.v_max / rate_hz,
            restart_residual_rate: 0.02,
        }
    }
}
