//! Telemetry as ROS 2 messages: a pure function of the robot, the sample and the drive's
//! newest feedback, encoded into a reused buffer and handed to `emit` topic by topic. The
//! node ([`crate::node`]) puts what is emitted; tests read it back.
//!
//! What each topic carries (units REP 103: m, rad, s, N; frames REP 105-style: `world` is
//! the fixed frame F0):
//!
//! | topic | type | content |
//! |---|---|---|
//! | `joint_states` | sensor_msgs/JointState | `winch_1..8`: position = cable paid out `q` (m, measured), velocity = `q̇` (m/s, the drive's measured rate, else commanded), effort = cable tension (N, measured, else commanded); `wheel_1_joint..wheel_3_joint`: position = omni-wheel angle (rad, integrated from the commanded rates since the bridge started), velocity (rad/s), effort = drum torque `r_d (t_i − t_j)` (N·m) |
//! | `/tf` | tf2_msgs/TFMessage | `world → plate` (the estimate, else the command), `plate → sphere` (the sphere's IMU, else level with the plate) |
//! | `/tf_static` | tf2_msgs/TFMessage | `world → frame`, `world → exit_i`, `plate → anchor_i`, `plate → wrist`, `wrist → wheel_k` |
//! | `robot_description` | std_msgs/String | the URDF ([`crate::urdf`]) |
//! | `cables` | visualization_msgs/MarkerArray | one `LINE_LIST` per cable, exit point to anchor, coloured by tension (cdpr's scale: blue → green → orange, grey slack, red and thicker near the limit), at most 20 Hz |
//! | `tensions` | std_msgs/Float64MultiArray | the 8 tensions shown (N; measured when the drive reports them) |
//! | `theta_e` | std_msgs/Float64MultiArray | `[θe estimated, tilt predicted, tilt measured or NaN]`, rad |
//! | `sphere_rate` | geometry_msgs/Vector3Stamped | measured sphere angular velocity, `world`, rad/s (only when measured) |
//! | `sphere_rate_desired` | geometry_msgs/Vector3Stamped | desired sphere angular velocity, `world`, rad/s |

use cdpr_model::geometry::rotation::{matrix_of, quaternion_of};
use cdpr_model::{Matrix3, Robot, Vector3, N_CABLES};
use cdpr_msgs::{DriveFeedback, Telemetry, N_LOOPS};
use cdpr_zenoh::view::{plate_pose, shown_tensions, CableState, Drawing, TensionScale};

use crate::cdr::CdrWriter;
use crate::msgs::{self, LineMarker, Stamp, Transform};
use crate::urdf;

/// The topics the node publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    JointStates,
    Tf,
    TfStatic,
    RobotDescription,
    Cables,
    Tensions,
    ThetaE,
    SphereRate,
    SphereRateDesired,
}

/// Least time between two `cables` marker arrays, ns (20 Hz: rviz redraws no faster
/// usefully, and a marker array is ~2.3 kB).
const MARKER_PERIOD_NS: u64 = 50_000_000;
/// Cable line width in rviz, m, and near a limit.
const CABLE_WIDTH: f64 = 0.008;
const CABLE_LIMIT_WIDTH: f64 = 0.02;

/// The joint names of `joint_states`, in order.
pub fn joint_names() -> [String; N_CABLES + N_LOOPS] {
    std::array::from_fn(|i| {
        if i < N_CABLES {
            format!("winch_{}", i + 1)
        } else {
            urdf::wheel_joint(i - N_CABLES)
        }
    })
}

/// ROS's quaternion order from cdpr's `[w, x, y, z]`.
fn xyzw(q: &[f64; 4]) -> [f64; 4] {
    [q[1], q[2], q[3], q[0]]
}

/// The encoder's state (see the module documentation).
#[derive(Debug)]
pub struct Outbound {
    robot: Robot,
    scale: TensionScale,
    names: [String; N_CABLES + N_LOOPS],
    w: CdrWriter,
    wheel_angle: [f64; N_LOOPS],
    last_core_ns: Option<u64>,
    last_markers_ns: Option<u64>,
    rates_measured: Option<[f64; N_CABLES]>,
    imu: Option<[f64; 4]>,
}

impl Outbound {
    pub fn new(robot: &Robot) -> Self {
        Self {
            robot: robot.clone(),
            scale: TensionScale::of(robot),
            names: joint_names(),
            w: CdrWriter::new(),
            wheel_angle: [0.0; N_LOOPS],
            last_core_ns: None,
            last_markers_ns: None,
            rates_measured: None,
            imu: None,
        }
    }

    /// The drive's newest feedback: measured motor rates and the sphere's IMU orientation.
    pub fn on_feedback(&mut self, f: &DriveFeedback) {
        self.rates_measured = Some(f.motor_rates);
        if let Some(q) = f.imu_orientation() {
            self.imu = Some(*q);
        }
    }

    /// One telemetry sample, stamped `unix_ns` (ROS time is the wall clock).
    pub fn on_telemetry(&mut self, t: &Telemetry, unix_ns: u64, emit: &mut dyn FnMut(Topic, &[u8])) {
        let stamp = Stamp::from_unix_ns(unix_ns);
        // Omni-wheel angles: the commanded rates integrated over the core's clock.
        if let Some(last) = self.last_core_ns {
            let dt = t.timestamp_ns.saturating_sub(last) as f64 * 1e-9;
            for (a, r) in self.wheel_angle.iter_mut().zip(t.wheel_rates) {
                *a += r * dt;
            }
        }
        self.last_core_ns = Some(t.timestamp_ns);
        let (tensions, _) = shown_tensions(t);

        let mut position = [0.0; N_CABLES + N_LOOPS];
        let mut velocity = [0.0; N_CABLES + N_LOOPS];
        let mut effort = [0.0; N_CABLES + N_LOOPS];
        let rates = self.rates_measured.unwrap_or(t.motor_rates_commanded);
        position[..N_CABLES].copy_from_slice(&t.motor_positions_measured);
        velocity[..N_CABLES].copy_from_slice(&rates);
        effort[..N_CABLES].copy_from_slice(tensions);
        for k in 0..N_LOOPS {
            let [i, j] = self.robot.loops[k];
            position[N_CABLES + k] = self.wheel_angle[k];
            velocity[N_CABLES + k] = t.wheel_rates[k];
            effort[N_CABLES + k] = self.robot.drum_radius * (tensions[i] - tensions[j]);
        }
        let names: [&str; N_CABLES + N_LOOPS] = std::array::from_fn(|i| self.names[i].as_str());
        msgs::joint_state(&mut self.w, stamp, &names, &position, &velocity, &effort);
        emit(Topic::JointStates, self.w.bytes());

        let (p, q) = plate_pose(t);
        let r = matrix_of(&q);
        let rel = match &self.imu {
            Some(qs) => quaternion_of(&(r.transpose() * matrix_of(qs))),
            None => [1.0, 0.0, 0.0, 0.0],
        };
        let tf = [
            Transform {
                stamp,
                parent: urdf::WORLD,
                child: urdf::PLATE,
                translation: p.into(),
                rotation_xyzw: xyzw(&q),
            },
            Transform {
                stamp,
                parent: urdf::PLATE,
                child: urdf::SPHERE,
                translation: self.robot.wrist.params.center.into(),
                rotation_xyzw: xyzw(&rel),
            },
        ];
        msgs::tf_message(&mut self.w, &tf);
        emit(Topic::Tf, self.w.bytes());

        msgs::float64_multi_array(&mut self.w, "cable", tensions);
        emit(Topic::Tensions, self.w.bytes());
        let measured = if t.has(Telemetry::TILT_MEASURED_VALID) {
            t.tilt_measured
        } else {
            f64::NAN
        };
        msgs::float64_multi_array(
            &mut self.w,
            "theta_e,tilt_predicted,tilt_measured",
            &[t.theta_e, t.tilt_predicted, measured],
        );
        emit(Topic::ThetaE, self.w.bytes());
        if t.has(Telemetry::SPHERE_RATE_MEASURED_VALID) {
            msgs::vector3_stamped(&mut self.w, stamp, urdf::WORLD, &t.sphere_rate_measured);
            emit(Topic::SphereRate, self.w.bytes());
        }
        msgs::vector3_stamped(&mut self.w, stamp, urdf::WORLD, &t.sphere_rate_desired);
        emit(Topic::SphereRateDesired, self.w.bytes());

        let due = self
            .last_markers_ns
            .is_none_or(|l| t.timestamp_ns.saturating_sub(l) >= MARKER_PERIOD_NS);
        if due {
            self.last_markers_ns = Some(t.timestamp_ns);
            self.cables(t, &p, &r, tensions, stamp);
            emit(Topic::Cables, self.w.bytes());
        }
    }

    fn cables(&mut self, _t: &Telemetry, p: &Vector3, r: &Matrix3, tensions: &[f64; N_CABLES], stamp: Stamp) {
        let points: [[[f64; 3]; 2]; N_CABLES] =
            std::array::from_fn(|i| [self.robot.a[i].into(), (p + r * self.robot.b[i]).into()]);
        let colors: [[[f32; 4]; 2]; N_CABLES] = std::array::from_fn(|i| {
            let c = self.scale.rgba(tensions[i]).map(|x| x as f32);
            [c, c]
        });
        let markers: [LineMarker<'_>; N_CABLES] = std::array::from_fn(|i| LineMarker {
            stamp,
            frame: urdf::WORLD,
            ns: "cables",
            id: i as i32 + 1,
            width: if self.scale.state(tensions[i]) == CableState::NearLimit {
                CABLE_LIMIT_WIDTH
            } else {
                CABLE_WIDTH
            },
            points: &points[i],
            colors: &colors[i],
        });
        msgs::marker_array(&mut self.w, &markers);
    }

    /// What never changes: `/tf_static` and `robot_description` (sent once, then to each
    /// late subscriber from the latched cache).
    pub fn statics(&mut self, unix_ns: u64, emit: &mut dyn FnMut(Topic, &[u8])) {
        let stamp = Stamp::from_unix_ns(unix_ns);
        let robot = &self.robot;
        let exits: Vec<String> = (0..N_CABLES).map(urdf::exit_link).collect();
        let anchors: Vec<String> = (0..N_CABLES).map(urdf::anchor_link).collect();
        let wheels: Vec<String> = (0..N_LOOPS).map(urdf::wheel_link).collect();
        let fixed = |parent, child, at: Vector3| Transform {
            stamp,
            parent,
            child,
            translation: at.into(),
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let mut all = vec![fixed(urdf::WORLD, urdf::FRAME, Vector3::zeros())];
        for i in 0..N_CABLES {
            all.push(fixed(urdf::WORLD, &exits[i], robot.a[i]));
            all.push(fixed(urdf::PLATE, &anchors[i], robot.b[i]));
        }
        all.push(fixed(urdf::PLATE, urdf::WRIST, robot.wrist.params.center));
        for (k, wheel) in wheels.iter().enumerate() {
            // The wheels' own rotation is left out (a continuous joint at angle 0): the
            // turning that matters to an operator is the sphere's, on `/tf`.
            let at = Drawing::wheel(robot, k).0 - robot.wrist.params.center;
            all.push(fixed(urdf::WRIST, wheel, at));
        }
        msgs::tf_message(&mut self.w, &all);
        emit(Topic::TfStatic, self.w.bytes());
        msgs::string(&mut self.w, &urdf::urdf(robot));
        emit(Topic::RobotDescription, self.w.bytes());
    }
}

#[cfg(test)]
mod tests;
