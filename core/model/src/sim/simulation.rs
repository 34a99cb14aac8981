//! A whole run: trajectory → controller → plant, tick by tick, headless and deterministic.
//!
//! Each tick of `dt = 1 / rate`:
//! 1. the trajectory is sampled at the end of the tick, `t_k = k / rate`;
//! 2. the controller turns that setpoint (and the encoders' last reading) into `q_cmd` and
//!    its velocity feedforward;
//! 3. the plate model is put on (or taken off) its support as the segment says;
//! 4. the plant advances by `dt`: servos → `q` → forward kinetostatics → plate pose and `φ`
//!    → wrist (slip) → IMU; encoders measure `q`;
//! 5. a [`Tick`] records it and the [`SimSummary`] accumulates.
//!
//! Time is the tick counter divided by the rate (never a running sum, so the last tick lands
//! on the duration exactly) and nothing reads a clock, so the same inputs and seed give the
//! same ticks bit for bit. Construction allocates (the robot and trajectory are cloned into
//! the controller and plate model); [`Simulation::step`] does not.

use super::kinetostatic_plate::{check_start, KinetostaticPlate, PlateError, PlateStatus};
use super::params::SimParams;
use super::pipeline::Ring;
use super::plant::{Plant, PlantOutput};
use super::record::{SimSummary, SummaryAccumulator, Tick};
use super::ImuTruth;
use crate::control::trajectory::{Setpoint, Trajectory};
use crate::control::{support_pose, AnyController, ControlInput, ControlOutput, Controller, ControllerKind};
use crate::geometry::kinematics::Pose;
use crate::geometry::robot::Robot;
use crate::geometry::rotation::theta_e;
use crate::kinetostatics::{ForwardOptions, Guess, PlateEstimator};
use crate::{Matrix3, Vector3, Vector8};

/// How to run a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    pub controller: ControllerKind,
    /// Control and plant step rate (Hz), > 0.
    pub rate_hz: f64,
    /// IMU noise and biases as the robot config says; `false`: a perfect IMU.
    pub noise: bool,
    /// Omni-wheel slip as the robot config says; `false`: wheels that never slip.
    pub slip: bool,
    /// Overrides the config's `[sim] seed`.
    pub seed: Option<u64>,
    /// Options of the plate model's forward solves.
    pub forward: ForwardOptions,
    /// The plant's parameters (the config's `[sim]`, `SimParams::from_config`); the default
    /// is the documented defaults, which the shipped configs spell out.
    pub plant: SimParams,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            controller: ControllerKind::Plain,
            rate_hz: 1000.0,
            noise: true,
            slip: true,
            seed: None,
            forward: ForwardOptions::default(),
            plant: SimParams::default(),
        }
    }
}

/// Why a simulation could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("rate must be a positive number of Hz, got {0}")]
    Rate(f64),
    #[error("{origin}: the trajectory has {ticks} ticks at {rate} Hz: too many to run")]
    TooLong { origin: String, ticks: f64, rate: f64 },
    #[error("{origin}: the controller cannot command the start of the trajectory (plate position {p:?}): a cable has zero length or the setpoint is not finite")]
    Start { origin: String, p: [f64; 3] },
    #[error("{origin}: segment {segment} rests the plate on its support at {p:?}: {source}")]
    Support {
        origin: String,
        segment: usize,
        p: [f64; 3],
        source: PlateError,
    },
    #[error("{origin}: {source}")]
    Plate { origin: String, source: PlateError },
}

/// A running simulation.
#[derive(Debug, Clone)]
pub struct Simulation {
    trajectory: Trajectory,
    pub controller: AnyController,
    pub plant: Plant<KinetostaticPlate>,
    rate: f64,
    dt: f64,
    /// Ticks after the first (`t = 0`) one.
    steps: usize,
    k: usize,
    input: ControlInput,
    out: ControlOutput,
    tick: Tick,
    output: Option<PlantOutput>,
    acc: SummaryAccumulator,
    /// The plate estimated from the encoders, as the live core does it, for the laws that
    /// turn the sphere in the measured plate frame (live = offline).
    estimator: PlateEstimator,
    robot: Robot,
}

impl Simulation {
    /// Sets up the run: the controller's command at `t = 0` becomes the winches' start `q0`,
    /// the plate starts in equilibrium for it, the sphere at the trajectory's start
    /// orientation, at rest. The first tick (`t = 0`) is recorded at once.
    pub fn new(robot: &Robot, trajectory: &Trajectory, opts: &SimOptions) -> Result<Self, SimError> {
        let origin = trajectory.origin().to_string();
        if !(opts.rate_hz.is_finite() && opts.rate_hz > 0.0) {
            return Err(SimError::Rate(opts.rate_hz));
        }
        let ticks = (trajectory.duration() * opts.rate_hz).round();
        if ticks.is_nan() || ticks >= 1e9 {
            return Err(SimError::TooLong {
                origin,
                ticks,
                rate: opts.rate_hz,
            });
        }
        let steps = (ticks as usize).max(1);
        for (i, s) in trajectory.segments().iter().enumerate() {
            if s.on_support {
                let pose = Pose {
                    p: s.p0,
                    r: trajectory.plate_orientation(),
                };
                if let Err(e) = robot.cables(&pose) {
                    return Err(SimError::Support {
                        origin,
                        segment: i,
                        p: s.p0.into(),
                        source: PlateError::Support(e),
                    });
                }
            }
        }
        let mut params = opts.plant;
        if let Some(seed) = opts.seed {
            params.seed = seed;
        }
        if !opts.noise {
            params = params.without_noise();
        }
        if !opts.slip {
            params = params.with_perfect_grip();
        }
        let dt = 1.0 / opts.rate_hz;
        let mut controller = AnyController::new(opts.controller, robot);
        let sp0 = trajectory.sample(0.0);
        let input = ControlInput {
            dt,
            setpoint: sp0,
            q_measured: Vector8::zeros(),
            sphere_orientation: None,
            sphere_gyro: None,
            plate_measured: None,
        };
        let mut out = ControlOutput::at_rest(Vector8::zeros());
        controller.step(&input, &mut out);
        if out.status == crate::control::CommandStatus::Invalid {
            return Err(SimError::Start {
                origin,
                p: sp0.plate_position.into(),
            });
        }
        let guess = Guess::from_pose(robot, &out.pose, &out.phi, &Vector3::zeros());
        let mut plate = KinetostaticPlate::new(robot, opts.forward, guess);
        if sp0.on_support {
            plate
                .rest_on_support(support_pose(&sp0))
                .map_err(|source| SimError::Plate {
                    origin: origin.clone(),
                    source,
                })?;
        }
        let q0 = out.q_cmd;
        let plant = match Plant::new(robot, &params, plate, q0, &trajectory.sphere_start()) {
            Ok(p) => p,
            Err(e) => match e {},
        };
        check_start(&plant.plate_model).map_err(|source| SimError::Plate {
            origin: origin.clone(),
            source,
        })?;
        let mut sim = Self {
            trajectory: trajectory.clone(),
            controller,
            plant,
            rate: opts.rate_hz,
            dt,
            steps,
            k: 0,
            input,
            out,
            tick: blank_tick(),
            output: None,
            acc: SummaryAccumulator::new(opts.rate_hz, robot.t_min, robot.t_max),
            estimator: PlateEstimator::new(ForwardOptions::default()),
            robot: robot.clone(),
        };
        sim.record_start(&sp0);
        sim.input.q_measured = sim.tick.q_meas;
        Ok(sim)
    }

    /// Records the state at `t = 0`: the IMU is read once with `dt = 0` (biases and
    /// orientation jitter, no white noise: there is no sample interval yet).
    fn record_start(&mut self, sp: &Setpoint) {
        let plant = &mut self.plant;
        let sphere = plant.wrist.state;
        let imu = plant.imu.sample(
            &ImuTruth {
                omega: sphere.omega,
                orientation: sphere.orientation,
                acceleration: Vector3::zeros(),
            },
            0.0,
        );
        let plate = *plant.last_plate();
        let q = plant.servos.state.q;
        let report = *plant.plate_model.report();
        self.tick = Tick {
            t: 0.0,
            segment: sp.segment,
            on_support: sp.on_support,
            p_des: sp.plate_position,
            pose: plate.pose,
            theta_e: theta_e(&(sp.plate_orientation.transpose() * plate.pose.r)),
            theta_e_cmd: theta_e(&(sp.plate_orientation.transpose() * self.out.pose.r)),
            q_cmd: self.out.q_cmd,
            q_meas: plant.encoder.measure(&q),
            tensions: plate.tensions,
            slack: report.slack,
            omega_des: sp.sphere_omega,
            omega_meas: imu.orientation * imu.gyro,
            omega_true: sphere.omega,
            slipping: sphere.slipping,
            plate_status: report.status,
            command: self.out.status,
            plate_stable: report.stable,
            command_stable: self.out.stable,
            center_error: center_error(sp, &plate.pose, &plant.sphere_center()),
            orientation_error: orientation_error(sp, &sphere.orientation),
        };
        self.acc.add(&self.tick);
        self.input.sphere_orientation = Some(imu.orientation);
        self.input.sphere_gyro = Some(imu.gyro);
    }

    /// Number of ticks a full run records, including `t = 0`: `round(duration · rate) + 1`.
    pub fn len(&self) -> usize {
        self.steps + 1
    }

    /// Always false: a run records at least the ticks at `t = 0` and `t = dt`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The step length (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The latest tick (the one at `t = 0` before any step).
    pub fn tick(&self) -> &Tick {
        &self.tick
    }

    /// Everything the plant produced at the last step (`None` before the first).
    pub fn plant_output(&self) -> Option<&PlantOutput> {
        self.output.as_ref()
    }

    /// The controller, to tune its options before a run.
    pub fn controller_mut(&mut self) -> &mut AnyController {
        &mut self.controller
    }

    /// The last controller output.
    pub fn command(&self) -> &ControlOutput {
        &self.out
    }

    /// Whether every tick has been run.
    pub fn finished(&self) -> bool {
        self.k >= self.steps
    }

    /// Runs one tick and returns it, or `None` once the trajectory is done. Allocation-free.
    pub fn step(&mut self) -> Option<&Tick> {
        if self.finished() {
            return None;
        }
        self.k += 1;
        let t = self.k as f64 / self.rate;
        let sp = self.trajectory.sample(t);
        self.input.setpoint = sp;
        self.controller.step(&self.input, &mut self.out);
        Back {
            plant: &mut self.plant,
            dt: self.dt,
            input: &mut self.input,
            out: &self.out,
            tick: &mut self.tick,
            output: &mut self.output,
            acc: &mut self.acc,
            estimator: Some((&mut self.estimator, &self.robot)),
        }
        .advance(&sp, t);
        Some(&self.tick)
    }

    /// Runs every remaining tick, handing each to `f`, one after the other on this thread.
    pub fn run(&mut self, mut f: impl FnMut(&Tick)) {
        while let Some(k) = self.step() {
            f(k);
        }
    }

    /// Runs every remaining tick like [`Simulation::run`], with the same ticks bit for bit,
    /// but as a two-stage pipeline: a second thread samples the trajectory and runs the
    /// controller for the ticks ahead while this one steps the plant, records and calls `f`.
    ///
    /// This is exact because the plain and kinetostatic laws are feedforward: a command
    /// depends on the setpoints, the tick length and the controller's own state, never on
    /// the plant (neither reads the measurements of [`ControlInput`]), so it can be
    /// computed before the plant has run the ticks before it. The task law closes a loop
    /// on the sphere's measured orientation, so for it this is [`Simulation::run`]. The controller thread's input carries
    /// the encoder reading from the start of the run; afterwards the simulation's input,
    /// command and controller are as after [`Simulation::run`].
    ///
    /// Allocates once at the start (a ring of commands and the thread); the ticks do not.
    /// Should no thread be available it runs sequentially.
    pub fn run_pipelined(&mut self, mut f: impl FnMut(&Tick)) {
        if self.finished() {
            return;
        }
        if self.controller.reads_feedback() {
            // The controller needs each tick's measurement before the next command: it
            // cannot run ahead of the plant.
            return self.run(f);
        }
        let (first, last) = (self.k + 1, self.steps);
        let ring = Ring::new(PIPELINE_DEPTH.min(last - self.k), (self.input.setpoint, self.out));
        let (mut tx, mut rx) = ring.split();
        let rate = self.rate;
        let mut ahead_input = self.input;
        let mut ahead_out = self.out;
        let trajectory = &self.trajectory;
        let controller = &mut self.controller;
        let (plant, input, tick, output, acc) = (
            &mut self.plant,
            &mut self.input,
            &mut self.tick,
            &mut self.output,
            &mut self.acc,
        );
        let dt = self.dt;
        let k_done = &mut self.k;
        let (spawned, last_out) = std::thread::scope(|s| {
            let spawned = std::thread::Builder::new()
                .name("cdpr-controller".into())
                .spawn_scoped(s, move || {
                    for k in first..=last {
                        let sp = trajectory.sample(k as f64 / rate);
                        ahead_input.setpoint = sp;
                        controller.step(&ahead_input, &mut ahead_out);
                        if !tx.push((sp, ahead_out)) {
                            break;
                        }
                    }
                })
                .is_ok();
            // (Without the thread its producer end is dropped: the loop below ends at once.)
            let mut last_out = None;
            for k in first..=last {
                let Some((sp, out)) = rx.pop() else { break };
                let t = k as f64 / rate;
                input.setpoint = sp;
                let mut back = Back {
                    plant: &mut *plant,
                    dt,
                    input: &mut *input,
                    out: &out,
                    tick: &mut *tick,
                    output: &mut *output,
                    acc: &mut *acc,
                    estimator: None,
                };
                back.advance(&sp, t);
                *k_done = k;
                last_out = Some(out);
                f(tick);
            }
            drop(rx);
            (spawned, last_out)
        });
        if let Some(out) = last_out {
            self.out = out;
        }
        if !spawned {
            // No second thread to be had: the same ticks, one after the other.
            self.run(f);
        }
    }

    /// The figures so far.
    pub fn summary(&self) -> SimSummary {
        let c = self.plant.plate_model.counters();
        self.acc.summary(c.solves, c.warm_failures, c.failures)
    }
}

/// How many commands the controller thread of [`Simulation::run_pipelined`] may run ahead
/// of the plant.
const PIPELINE_DEPTH: usize = 128;

/// The plant side of a tick: everything after the controller, borrowed apart from it.
struct Back<'a> {
    plant: &'a mut Plant<KinetostaticPlate>,
    dt: f64,
    input: &'a mut ControlInput,
    /// The command for this tick.
    out: &'a ControlOutput,
    tick: &'a mut Tick,
    output: &'a mut Option<PlantOutput>,
    acc: &'a mut SummaryAccumulator,
    /// The encoder-based plate estimate for the controller's next input; `None` for a
    /// feedforward law run ahead of the plant (which does not read it).
    estimator: Option<(&'a mut PlateEstimator, &'a Robot)>,
}

impl Back<'_> {
    /// Puts the plate on or off its support, steps the plant by `dt` on the command and
    /// records the tick ending at `t`. Allocation-free.
    fn advance(&mut self, sp: &Setpoint, t: f64) {
        let model = &mut self.plant.plate_model;
        if sp.on_support {
            // Support poses were checked at construction, so this cannot fail.
            let _ = model.rest_on_support(support_pose(sp));
        } else if model.on_support() {
            model.lift_off(&Vector3::zeros());
        }
        let o = match self.plant.step(&self.out.q_cmd, &self.out.q_dot_ff, self.dt) {
            Ok(o) => o,
            Err(e) => match e {},
        };
        self.record(sp, t, &o);
        *self.output = Some(o);
    }

    fn record(&mut self, sp: &Setpoint, t: f64, o: &PlantOutput) {
        let report = *self.plant.plate_model.report();
        let r_ref: Matrix3 = sp.plate_orientation;
        *self.tick = Tick {
            t,
            segment: sp.segment,
            on_support: sp.on_support,
            p_des: sp.plate_position,
            pose: o.plate.pose,
            theta_e: theta_e(&(r_ref.transpose() * o.plate.pose.r)),
            theta_e_cmd: theta_e(&(r_ref.transpose() * self.out.pose.r)),
            q_cmd: self.out.q_cmd,
            q_meas: o.q_measured,
            tensions: o.plate.tensions,
            slack: report.slack,
            omega_des: sp.sphere_omega,
            omega_meas: o.imu.orientation * o.imu.gyro,
            omega_true: o.sphere.omega,
            slipping: o.sphere.slipping,
            plate_status: report.status,
            command: self.out.status,
            plate_stable: report.stable,
            command_stable: self.out.stable,
            center_error: center_error(sp, &o.plate.pose, &self.plant.sphere_center()),
            orientation_error: orientation_error(sp, &o.sphere.orientation),
        };
        self.input.q_measured = o.q_measured;
        self.input.plate_measured = match &mut self.estimator {
            // On the support the support pose is the truth (the laws use it directly).
            Some((est, _)) if sp.on_support => {
                est.reset();
                None
            }
            Some((est, robot)) => {
                let seed = Guess::from_pose(robot, &self.out.pose, &self.out.phi, &Vector3::zeros());
                let e = est.update(robot, &o.q_measured, &seed);
                e.converged.then_some(e.pose)
            }
            None => None,
        };
        self.input.sphere_orientation = Some(o.imu.orientation);
        self.input.sphere_gyro = Some(o.imu.gyro);
        self.acc.add(self.tick);
    }
}

fn blank_tick() -> Tick {
    Tick {
        t: 0.0,
        segment: 0,
        on_support: false,
        p_des: Vector3::zeros(),
        pose: Pose::at(Vector3::zeros()),
        theta_e: 0.0,
        theta_e_cmd: 0.0,
        q_cmd: Vector8::zeros(),
        q_meas: Vector8::zeros(),
        tensions: None,
        slack: [false; crate::N_CABLES],
        omega_des: Vector3::zeros(),
        omega_meas: Vector3::zeros(),
        omega_true: Vector3::zeros(),
        slipping: [false; 3],
        plate_status: PlateStatus::Warm,
        command: crate::control::CommandStatus::Ok,
        plate_stable: None,
        command_stable: None,
        center_error: Vector3::zeros(),
        orientation_error: 0.0,
    }
}

/// The sphere centre of the plant's plate minus the commanded one, `p_des + R_ref c_s`.
fn center_error(sp: &Setpoint, pose: &Pose, c_s: &Vector3) -> Vector3 {
    (pose.p + pose.r * c_s) - (sp.plate_position + sp.plate_orientation * c_s)
}

/// Angle between the sphere's orientation and the trajectory's target.
fn orientation_error(sp: &Setpoint, sphere: &Matrix3) -> f64 {
    theta_e(&(sphere * sp.sphere_orientation_target.transpose()))
}
