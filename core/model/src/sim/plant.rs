//! The assembled plant: servo → q → plate model → plate pose and φ → wrist sim → IMU.
//!
//! The plate is quasi-static: each step a [`PlateModel`] turns the winches' actual `q` (and
//! the sphere moment of the previous step) into the plate pose, wheel angles and tensions.
//! Forward kinetostatics (`crate::kinetostatics::forward`, warm-started from its previous
//! solution) is the general model; [`FixedPlate`] is the plate resting on its support
//! (Trajectory 1), where only the loops' strand differences matter. Rates come from
//! differences between steps: `ω_p` from `log(R₁ R₀ᵀ)/dt`, `φ̇ = (φ₁ − φ₀)/dt`, and the
//! sphere centre's acceleration from the second difference of `O2 = p + R c₂`.

use super::imu::{Imu, ImuSample, ImuTruth};
use super::params::SimParams;
use super::servo::{Encoder, ServoState, WinchServos};
use super::sphere::{SphereState, WristInput, WristSim, WristStep};
use crate::error::ModelError;
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::geometry::rotation::log_so3;
use crate::{Matrix3, Vector3, Vector8, N_LOOPS};

/// What a plate model says for the winches' actual motor coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateSolution {
    pub pose: Pose,
    /// Wheel angles (rad).
    pub phi: Vector3,
    /// Cable tensions (N), when the model knows them (not on the support).
    pub tensions: Option<Vector8>,
}

/// Where the plate is for given motor coordinates: the pluggable part of the plant.
///
/// The forward-kinetostatics adapter ([`super::KinetostaticPlate`]) keeps its previous
/// solution as the warm start and never fails: a tick without equilibrium holds the plate and
/// is reported by the adapter. A model that does fail has its error passed on unchanged by
/// [`Plant::step`].
pub trait PlateModel {
    type Error;
    /// Plate pose, wheel angles and tensions for paid-out cable `q` (m) with sphere moment
    /// `m_ext` (F0, N·m). Called once per plant step; must not allocate.
    fn solve(&mut self, q: &Vector8, m_ext: &Vector3) -> Result<PlateSolution, Self::Error>;
}

/// Wheel angles from the loops' strand coordinates: `q_i = l_i − r_d φ_k` and
/// `q_j = l_j + r_d φ_k` give `φ_k = (q_j − q_i − (l_j − l_i)) / (2 r_d)` for loop
/// `k = (i, j)`. Rates follow the same formula with `q̇` and `l̇`.
pub fn wheel_angles_from_loops(robot: &Robot, q: &Vector8, lengths: &Vector8) -> Vector3 {
    loop_angles(&robot.loops, robot.drum_radius, q, lengths)
}

fn loop_angles(loops: &[[usize; 2]; N_LOOPS], drum_radius: f64, q: &Vector8, l: &Vector8) -> Vector3 {
    Vector3::from_fn(|k, _| {
        let [i, j] = loops[k];
        (q[j] - q[i] - (l[j] - l[i])) / (2.0 * drum_radius)
    })
}

/// The plate fixed on its support: the pose never changes, the loops only turn the wheels.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedPlate {
    pub pose: Pose,
    /// Cable lengths at the support pose.
    pub lengths: Vector8,
    loops: [[usize; 2]; N_LOOPS],
    drum_radius: f64,
}

impl FixedPlate {
    /// The support holding the plate at `pose`.
    pub fn new(robot: &Robot, pose: Pose) -> Result<Self, ModelError> {
        Ok(Self {
            pose,
            lengths: robot.cables(&pose)?.lengths,
            loops: robot.loops,
            drum_radius: robot.drum_radius,
        })
    }
}

impl PlateModel for FixedPlate {
    type Error = std::convert::Infallible;
    fn solve(&mut self, q: &Vector8, _m_ext: &Vector3) -> Result<PlateSolution, Self::Error> {
        Ok(PlateSolution {
            pose: self.pose,
            phi: loop_angles(&self.loops, self.drum_radius, q, &self.lengths),
            tensions: None,
        })
    }
}

/// Everything one plant step produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOutput {
    /// Simulated time at the end of the step (s).
    pub t: f64,
    pub servo: ServoState,
    /// `q` as the encoders report it (m).
    pub q_measured: Vector8,
    pub plate: PlateSolution,
    /// Plate angular velocity, F0 (rad/s).
    pub plate_omega: Vector3,
    /// Wheel rates over the step (rad/s).
    pub phi_dot: Vector3,
    pub sphere: SphereState,
    pub contacts: WristStep,
    /// Acceleration of the sphere centre O2, F0 (m/s²).
    pub sphere_center_acceleration: Vector3,
    pub imu: ImuSample,
}

/// The whole plant around a pluggable plate model. Allocation-free per step.
#[derive(Debug, Clone)]
pub struct Plant<P: PlateModel> {
    pub plate_model: P,
    pub servos: WinchServos,
    pub encoder: Encoder,
    pub wrist: WristSim,
    pub imu: Imu,
    /// Simulated time (s).
    pub t: f64,
    /// Sphere centre O2 in F1.
    sphere_center: Vector3,
    last: PlateSolution,
    last_o2: Vector3,
    last_o2_velocity: Vector3,
    m_ext: Vector3,
}

impl<P: PlateModel> Plant<P> {
    /// A plant at rest: winches at `q0`, the plate where the model puts it for `q0`, the
    /// sphere at orientation `sphere_orientation` (`0R2`).
    pub fn new(
        robot: &Robot,
        params: &SimParams,
        mut plate_model: P,
        q0: Vector8,
        sphere_orientation: &Matrix3,
    ) -> Result<Self, P::Error> {
        let first = plate_model.solve(&q0, &Vector3::zeros())?;
        let sphere_center = robot.wrist.params.center;
        Ok(Self {
            plate_model,
            servos: WinchServos::new(params.servo, q0),
            encoder: Encoder::new(&params.encoder, robot.winch_drum_radius),
            wrist: WristSim::new(&robot.wrist, params, &Vector3::zeros(), sphere_orientation),
            imu: Imu::new(&params.imu, robot.gravity_vector(), params.seed),
            t: 0.0,
            sphere_center,
            last: first,
            last_o2: first.pose.p + first.pose.r * sphere_center,
            last_o2_velocity: Vector3::zeros(),
            m_ext: Vector3::zeros(),
        })
    }

    /// The sphere centre O2 in F1.
    pub fn sphere_center(&self) -> Vector3 {
        self.sphere_center
    }

    /// What the plate model said at the last step (or at construction).
    pub fn last_plate(&self) -> &PlateSolution {
        &self.last
    }

    /// Advances the plant by `dt` (s) with winch commands `q_cmd` (m) and velocity
    /// feedforward `v_ff` (m/s). `dt` must be positive; the plate model's error is returned
    /// as is (the plant state then keeps the servo step but not the rest).
    pub fn step(&mut self, q_cmd: &Vector8, v_ff: &Vector8, dt: f64) -> Result<PlantOutput, P::Error> {
        let servo = *self.servos.step_with_feedforward(q_cmd, v_ff, dt);
        let plate = self.plate_model.solve(&servo.q, &self.m_ext)?;
        let inv_dt = if dt > 0.0 { 1.0 / dt } else { 0.0 };
        let plate_omega = log_so3(&(plate.pose.r * self.last.pose.r.transpose())) * inv_dt;
        let phi_dot = (plate.phi - self.last.phi) * inv_dt;
        let contacts = self.wrist.step(
            &WristInput {
                plate_r: plate.pose.r,
                plate_omega,
                phi_dot,
            },
            dt,
        );
        let o2 = plate.pose.p + plate.pose.r * self.sphere_center;
        let o2_velocity = (o2 - self.last_o2) * inv_dt;
        let accel = (o2_velocity - self.last_o2_velocity) * inv_dt;
        let sphere = self.wrist.state;
        let imu = self.imu.sample(
            &ImuTruth {
                omega: sphere.omega,
                orientation: sphere.orientation,
                acceleration: accel,
            },
            dt,
        );
        self.t += dt.max(0.0);
        self.last = plate;
        self.last_o2 = o2;
        self.last_o2_velocity = o2_velocity;
        self.m_ext = contacts.m_ext;
        Ok(PlantOutput {
            t: self.t,
            servo,
            q_measured: self.encoder.measure(&servo.q),
            plate,
            plate_omega,
            phi_dot,
            sphere,
            contacts,
            sphere_center_acceleration: accel,
            imu,
        })
    }
}
