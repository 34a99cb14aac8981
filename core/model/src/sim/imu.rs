//! The IMU inside the sphere, like the paper's Pixhawk: gyroscope, accelerometer and an
//! orientation estimate, all in the sphere frame F2.
//!
//! - gyro: `R2ᵀ ω + b_g + σ_g/√dt · n`, with `b_g` a random walk of `σ_bw √dt` per step;
//! - accelerometer: the specific force `R2ᵀ (a_O2 − g) + b_a + σ_a/√dt · n` (at rest it reads
//!   `+|g|` along the local up), `a_O2` the sphere centre's acceleration passed in;
//! - orientation: the true `0R2` (which [`super::WristSim`] integrates exactly) turned by a
//!   small random rotation `exp(σ_o n)`: the jitter of the Pixhawk's estimator.
//!
//! White-noise densities become per-sample deviations through `1/√dt` (the sample rate),
//! so results do not depend on the step length. Every sample draws the same fifteen normals
//! whatever the parameters, so switching one noise off does not reshuffle the others.

use super::params::ImuParams;
use super::rng::Rng;
use crate::geometry::rotation::exp_so3;
use crate::{Matrix3, Vector3};

/// Random stream of the IMU within the simulator seed.
pub const IMU_STREAM: u64 = 1;

/// What the IMU senses (true values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuTruth {
    /// Sphere angular velocity, F0 (rad/s).
    pub omega: Vector3,
    /// Sphere orientation `0R2`.
    pub orientation: Matrix3,
    /// Acceleration of the sphere centre O2, F0 (m/s²).
    pub acceleration: Vector3,
}

/// One IMU reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Angular velocity in F2 (rad/s).
    pub gyro: Vector3,
    /// Specific force in F2 (m/s²).
    pub accel: Vector3,
    /// Orientation estimate `0R2`.
    pub orientation: Matrix3,
}

/// Sensor biases (F2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuState {
    pub gyro_bias: Vector3,
    pub accel_bias: Vector3,
}

/// The seeded IMU model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu {
    pub params: ImuParams,
    /// Gravity in F0, e.g. `[0, 0, -9.81]`.
    pub gravity: Vector3,
    pub state: ImuState,
    rng: Rng,
}

impl Imu {
    /// An IMU with start biases drawn from `seed` (the simulator's seed).
    pub fn new(params: &ImuParams, gravity: Vector3, seed: u64) -> Self {
        let mut rng = Rng::stream(seed, IMU_STREAM);
        let gyro_bias = rng.gaussian3() * params.gyro_bias_initial;
        let accel_bias = rng.gaussian3() * params.accel_bias_initial;
        Self {
            params: *params,
            gravity,
            state: ImuState {
                gyro_bias,
                accel_bias,
            },
            rng,
        }
    }

    /// One reading after a step of `dt` (s). With a `dt` that is not a positive number the
    /// biases do not move and no white noise is added. Allocation-free.
    pub fn sample(&mut self, truth: &ImuTruth, dt: f64) -> ImuSample {
        let p = &self.params;
        let n_bg = self.rng.gaussian3();
        let n_ba = self.rng.gaussian3();
        let n_g = self.rng.gaussian3();
        let n_a = self.rng.gaussian3();
        let n_o = self.rng.gaussian3();
        let (walk, white) = if dt > 0.0 && dt.is_finite() {
            (dt.sqrt(), 1.0 / dt.sqrt())
        } else {
            (0.0, 0.0)
        };
        self.state.gyro_bias += n_bg * (p.gyro_bias_random_walk * walk);
        self.state.accel_bias += n_ba * (p.accel_bias_random_walk * walk);
        let rt = truth.orientation.transpose();
        ImuSample {
            gyro: rt * truth.omega + self.state.gyro_bias + n_g * (p.gyro_noise_density * white),
            accel: rt * (truth.acceleration - self.gravity)
                + self.state.accel_bias
                + n_a * (p.accel_noise_density * white),
            orientation: exp_so3(&(n_o * p.orientation_noise)) * truth.orientation,
        }
    }
}
