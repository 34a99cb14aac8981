//! What a drive process does, and the simulated one.
//!
//! A drive (the simulator here, or real winch electronics) implements the two drive
//! services (`ipc::DrivePorts`): it follows the newest [`DriveSetpoint`] while its
//! `ENABLE` flag is set, holds (brakes) where it is when the flag is clear or when no
//! setpoint has arrived for [`SETPOINT_TIMEOUT_NS`] (the core died or hung: the drive must
//! not keep following the last rates), and publishes a [`DriveFeedback`] every cycle with its measured motor
//! positions and rates (and whatever sensors it has, behind the `valid` bits). The core
//! never knows which drive it talks to.

use cdpr_model::control::trajectory::Setpoint;
use cdpr_model::control::{AnyController, ControlInput, ControlOutput, Controller, ControllerKind};
use cdpr_model::kinetostatics::{ForwardOptions, Guess};
use cdpr_model::sim::{check_start, KinetostaticPlate, Plant, PlateError, SimParams};
use cdpr_model::{Matrix3, Robot, Vector3, Vector8};
use cdpr_msgs::{DriveFeedback, DriveSetpoint, Truth};

use cdpr_model::geometry::rotation::theta_e;
use cdpr_model::sim::PlantOutput;

use cdpr_model::geometry::rotation::quaternion_of;

/// A drive that received no setpoint for this long (ns) brakes, as if `ENABLE` were clear,
/// until the next enabled setpoint. ASSUMPTION: 20 core ticks at 1 kHz; long beside the
/// core's jitter (tens of µs), short beside the plate's motion (2 mm at 0.1 m/s).
pub const SETPOINT_TIMEOUT_NS: u64 = 20_000_000;

/// One drive cycle: consume the newest setpoint (if one arrived), advance by `dt`, and write
/// the feedback. Implementations must not allocate in `step`.
pub trait Drive {
    fn step(&mut self, now_ns: u64, dt: f64, setpoint: Option<&DriveSetpoint>, feedback: &mut DriveFeedback);

    /// The plant's true state after the last [`Drive::step`], for the `truth` stream, when
    /// the drive knows it (a simulator). A real drive has none: the default.
    fn truth(&self) -> Option<&Truth> {
        None
    }
}

/// The plant simulator (`cdpr_model::sim::Plant` with the quasi-static plate on its cables)
/// as a drive.
#[derive(Debug, Clone)]
pub struct SimDrive {
    plant: Plant<KinetostaticPlate>,
    q_cmd: Vector8,
    v_ff: Vector8,
    enabled: bool,
    /// When the last setpoint arrived (drive clock, ns).
    last_setpoint_ns: Option<u64>,
    last_setpoint: u32,
    sequence: u32,
    truth: Truth,
}

/// The simulator could not start at the requested pose.
#[derive(Debug, thiserror::Error)]
pub enum SimStartError {
    #[error("no valid command at the home position {0:?}")]
    Home([f64; 3]),
    #[error("the plate cannot start there: {0}")]
    Plate(#[from] PlateError),
}

impl SimDrive {
    /// A simulator at rest where the core commands `home` with `controller` (so the first
    /// setpoints do not jump), with the config's `[sim]` parameters.
    pub fn new(
        robot: &Robot,
        plant: &SimParams,
        home: Vector3,
        controller: ControllerKind,
    ) -> Result<Self, SimStartError> {
        Self::build(robot, plant, home, controller, false)
    }

    /// A simulator whose plate is clamped level on a support (a bench stand) at `support`,
    /// as for the paper's Trajectory 1: the plate never moves whatever the winches do, the
    /// cable loops only turn the omni-wheels, and the true tensions are unknown (the truth
    /// says `ON_SUPPORT`). It starts where a core in bench mode (`TickConfig::support`)
    /// commands the support pose.
    pub fn clamped(
        robot: &Robot,
        plant: &SimParams,
        support: Vector3,
        controller: ControllerKind,
    ) -> Result<Self, SimStartError> {
        Self::build(robot, plant, support, controller, true)
    }

    fn build(
        robot: &Robot,
        plant: &SimParams,
        home: Vector3,
        controller: ControllerKind,
        on_support: bool,
    ) -> Result<Self, SimStartError> {
        let mut c = AnyController::new(controller, robot);
        let mut out = ControlOutput::at_rest(Vector8::zeros());
        let setpoint = Setpoint {
            t: 0.0,
            segment: 0,
            plate_position: home,
            plate_velocity: Vector3::zeros(),
            plate_acceleration: Vector3::zeros(),
            plate_orientation: Matrix3::identity(),
            sphere_omega: Vector3::zeros(),
            sphere_omega_dot: Vector3::zeros(),
            sphere_orientation_target: Matrix3::identity(),
            on_support,
        };
        c.step(
            &ControlInput {
                dt: 1e-3,
                setpoint,
                q_measured: Vector8::zeros(),
                sphere_orientation: None,
                sphere_gyro: None,
                plate_measured: None,
            },
            &mut out,
        );
        if out.status == cdpr_model::control::CommandStatus::Invalid {
            return Err(SimStartError::Home([home.x, home.y, home.z]));
        }
        let guess = Guess::from_pose(robot, &out.pose, &out.phi, &Vector3::zeros());
        let mut plate = KinetostaticPlate::new(robot, ForwardOptions::default(), guess);
        if on_support {
            plate.rest_on_support(out.pose)?;
        }
        let plant = match Plant::new(robot, plant, plate, out.q_cmd, &Matrix3::identity()) {
            Ok(p) => p,
            Err(e) => match e {},
        };
        check_start(&plant.plate_model)?;
        Ok(Self {
            plant,
            q_cmd: out.q_cmd,
            v_ff: Vector8::zeros(),
            enabled: false,
            last_setpoint_ns: None,
            last_setpoint: 0,
            sequence: 0,
            truth: Truth::default(),
        })
    }

    /// The simulated plate position (truth), F0.
    pub fn plate_position(&self) -> Vector3 {
        self.plant.last_plate().pose.p
    }

    /// The simulated plate pose and sphere orientation `0R2` (truth).
    pub fn plate_pose(&self) -> cdpr_model::Pose {
        self.plant.last_plate().pose
    }

    pub fn sphere_orientation(&self) -> cdpr_model::Matrix3 {
        self.plant.wrist.state.orientation
    }
}

impl Drive for SimDrive {
    fn step(&mut self, now_ns: u64, dt: f64, setpoint: Option<&DriveSetpoint>, fb: &mut DriveFeedback) {
        let was_enabled = self.enabled;
        if let Some(sp) = setpoint {
            self.last_setpoint = sp.sequence;
            self.last_setpoint_ns = Some(now_ns);
            self.enabled = sp.enabled();
            if self.enabled {
                self.q_cmd = Vector8::from_column_slice(&sp.motor_positions);
                self.v_ff = Vector8::from_column_slice(&sp.motor_rates);
            }
        } else if self.last_setpoint_ns.is_some_and(|t| {
            // Five of this drive's cycles at least, for a core run slower than 250 Hz.
            now_ns.saturating_sub(t) > SETPOINT_TIMEOUT_NS.max((5.0 * dt * 1e9) as u64)
        }) {
            self.enabled = false;
        }
        if !self.enabled {
            // Brake: hold where the winches are.
            self.q_cmd = self.plant.servos.state.q;
            self.v_ff = Vector8::zeros();
        }
        if self.enabled != was_enabled || !self.enabled {
            // Braked, or just released: no interpolation from, or acceleration feedforward
            // against, the setpoints before the brake.
            self.plant.servos.clear_feedforward();
        }
        let out = match self.plant.step(&self.q_cmd, &self.v_ff, dt) {
            Ok(o) => o,
            Err(e) => match e {},
        };
        self.sequence = self.sequence.wrapping_add(1);
        fb.timestamp_ns = now_ns;
        fb.sequence = self.sequence;
        fb.setpoint_sequence = self.last_setpoint;
        fb.valid = DriveFeedback::IMU_GYRO | DriveFeedback::IMU_ACCEL | DriveFeedback::IMU_ORIENTATION;
        fb.fault = 0;
        fb.motor_positions.copy_from_slice(out.q_measured.as_slice());
        fb.motor_rates.copy_from_slice(out.servo.q_dot.as_slice());
        fb.imu_gyro = [out.imu.gyro.x, out.imu.gyro.y, out.imu.gyro.z];
        fb.imu_accel = [out.imu.accel.x, out.imu.accel.y, out.imu.accel.z];
        fb.imu_orientation = quaternion_of(&out.imu.orientation);
        self.fill_truth(now_ns, &out);
    }

    fn truth(&self) -> Option<&Truth> {
        Some(&self.truth)
    }
}

impl SimDrive {
    /// The true state of the plant after a step, into the truth sample.
    fn fill_truth(&mut self, now_ns: u64, out: &PlantOutput) {
        let t = &mut self.truth;
        let pose = out.plate.pose;
        let sphere = out.sphere;
        let report = self.plant.plate_model.report();
        t.timestamp_ns = now_ns;
        t.feedback_sequence = self.sequence;
        t.flags = 0;
        t.set(Truth::SLACK, report.slack.iter().any(|s| *s));
        t.set(Truth::FELL, report.status == cdpr_model::sim::PlateStatus::Fell);
        t.set(Truth::BRAKED, !self.enabled);
        t.set(Truth::ON_SUPPORT, self.plant.plate_model.on_support());
        for (k, slipping) in sphere.slipping.iter().enumerate() {
            t.set(Truth::SLIP_1 << k, *slipping);
        }
        t.plate_position = [pose.p.x, pose.p.y, pose.p.z];
        t.plate_orientation = quaternion_of(&pose.r);
        t.plate_angular_velocity = [out.plate_omega.x, out.plate_omega.y, out.plate_omega.z];
        let o2 = pose.p + pose.r * self.plant.sphere_center();
        t.sphere_center = [o2.x, o2.y, o2.z];
        t.sphere_orientation = quaternion_of(&sphere.orientation);
        t.sphere_angular_velocity = [sphere.omega.x, sphere.omega.y, sphere.omega.z];
        let rel = pose.r * sphere.omega_rel;
        t.sphere_relative_velocity = [rel.x, rel.y, rel.z];
        let slip = out.contacts.slip_velocity;
        t.wheel_slip = [slip.x.abs(), slip.y.abs(), slip.z.abs()];
        t.wheel_angles = [out.plate.phi.x, out.plate.phi.y, out.plate.phi.z];
        t.tensions = match out.plate.tensions {
            Some(v) => {
                let mut a = [0.0; 8];
                a.copy_from_slice(v.as_slice());
                a
            }
            None => [0.0; 8],
        };
        t.motor_positions.copy_from_slice(out.servo.q.as_slice());
        t.theta_e = theta_e(&pose.r);
    }
}
