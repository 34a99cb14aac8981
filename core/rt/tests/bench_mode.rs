//! Bench mode: the plate clamped level on a support (`TickConfig::support` in the core,
//! `SimDrive::clamped` in the drive), as for the paper's Trajectory 1. The core commands
//! the support pose and only turns the sphere; commands that would move the plate are
//! refused; the drive's truth shows the plate where the support holds it.

mod support;

use cdpr_model::control::trajectory::Trajectory;
use cdpr_model::control::ControllerKind;
use cdpr_model::{Robot, Vector3};
use cdpr_msgs::{DriveFeedback, EventKind, OperatorCommand, Reason, Telemetry, Truth};
use cdpr_rt::{CoreTick, Drive, SimDrive, TickConfig, TickInputs, TickOutputs};
use std::path::Path;

/// Trajectory 1's support (configs/trajectories/trajectory1.toml).
const SUPPORT: [f64; 3] = [2.0, 1.75, 1.2];

fn trajectory(name: &str) -> (String, Trajectory) {
    let path = format!(
        "{}/../../configs/trajectories/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    (name.to_string(), Trajectory::load(Path::new(&path)).unwrap())
}

struct Bench {
    tick: CoreTick,
    sim: SimDrive,
    fb: DriveFeedback,
    out: TickOutputs,
    k: u32,
}

impl Bench {
    fn new(robot: &Robot, kind: ControllerKind) -> Self {
        let mut cfg = TickConfig::for_robot(robot, 1000.0);
        cfg.controller = kind;
        cfg.support = Some(Vector3::from(SUPPORT));
        let trajectories = vec![trajectory("trajectory1"), trajectory("trajectory2")];
        let tick = CoreTick::with_trajectories(robot, cfg, trajectories);
        let params = cdpr_model::sim::SimParams::default();
        let mut sim = SimDrive::clamped(robot, &params, Vector3::from(SUPPORT), kind).unwrap();
        let mut fb = DriveFeedback::default();
        sim.step(0, 1e-3, None, &mut fb);
        Self {
            tick,
            sim,
            fb,
            out: TickOutputs::default(),
            k: 0,
        }
    }

    fn command(&self) -> OperatorCommand {
        OperatorCommand::new("bench", self.k + 1, u64::from(self.k + 1) * support::MS).unwrap()
    }

    /// One core tick on `commands`, then one drive cycle; the events of the tick.
    fn step(&mut self, commands: &[OperatorCommand]) -> Vec<cdpr_msgs::Event> {
        self.k += 1;
        let now = u64::from(self.k) * support::MS;
        let inputs = TickInputs {
            commands,
            feedback: Some(&self.fb),
            last_compute_ns: 0,
        };
        self.tick.step(now, &inputs, &mut self.out);
        let sp = self.out.publish_setpoint.then_some(&self.out.setpoint);
        self.sim.step(now, 1e-3, sp, &mut self.fb);
        self.out.events().to_vec()
    }

    fn truth(&self) -> &Truth {
        self.sim.truth().unwrap()
    }
}

/// Every law turns the sphere about each F0 axis, both signs, at the commanded rate (the
/// plate is level, so even the plain law maps the rates right), and the plate stays on the
/// support: the truth has it there, flagged, and the core's estimate is the support pose.
#[test]
fn on_the_support_every_law_turns_the_sphere_about_each_axis_and_the_plate_stays() {
    let robot = Robot::default_robot();
    let mut bad = Vec::new();
    for kind in [
        ControllerKind::Kinetostatic,
        ControllerKind::Task,
        ControllerKind::Plain,
    ] {
        for axis in 0..3 {
            for sign in [1.0, -1.0] {
                let mut w = [0.0; 3];
                w[axis] = 0.5 * sign;
                let mut b = Bench::new(&robot, kind);
                let mut mean = Vector3::zeros();
                for k in 0..1500 {
                    let c = b.command().velocity([0.0; 3], [0.0; 3], w);
                    b.step(&[c]);
                    let t = b.truth();
                    assert_eq!(Vector3::from(t.plate_position), Vector3::from(SUPPORT));
                    assert!(t.has(Truth::ON_SUPPORT) && t.theta_e == 0.0);
                    let tel = &b.out.telemetry;
                    assert!(
                        tel.has(Telemetry::ON_SUPPORT),
                        "{kind:?}: telemetry not on support"
                    );
                    assert_eq!(tel.estimated_position, SUPPORT);
                    if k >= 1000 {
                        mean += Vector3::from(t.sphere_angular_velocity) / 500.0;
                    }
                }
                let want = Vector3::from(w);
                if (mean - want).norm() > 0.05 * 0.5 {
                    bad.push(format!("{kind:?} w={w:?}: true rate {:.4?}", mean.as_slice()));
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// What would move the clamped plate is refused, naming the field, and nothing moves;
/// turning the sphere and a trajectory on the support throughout (Trajectory 1) are taken.
#[test]
fn a_clamped_plate_refuses_commands_that_would_move_it() {
    let robot = Robot::default_robot();
    let mut b = Bench::new(&robot, ControllerKind::Kinetostatic);
    for _ in 0..5 {
        b.step(&[]);
    }
    let q0 = b.out.setpoint.motor_positions;
    let refused = |events: &[cdpr_msgs::Event]| -> Option<String> {
        events.iter().find_map(|e| {
            (e.kind() == Ok(EventKind::CommandRejected) && e.reason() == Ok(Reason::PlateOnSupport))
                .then(|| e.field().unwrap_or("").to_string())
        })
    };
    let v = b.command().velocity([0.05, 0.0, 0.0], [0.0; 3], [0.0; 3]);
    assert_eq!(refused(&b.step(&[v])).as_deref(), Some("plate_linear_velocity"));
    let p = b.command().pose_target([2.0, 1.75, 1.3], None, None, 2.0);
    assert_eq!(refused(&b.step(&[p])).as_deref(), Some("plate_position"));
    let t2 = b.command().trajectory("trajectory2").unwrap();
    assert_eq!(refused(&b.step(&[t2])).as_deref(), Some("trajectory"));
    for _ in 0..200 {
        b.step(&[]);
    }
    assert_eq!(
        b.out.setpoint.motor_positions, q0,
        "a refused command moved the winches"
    );
    // A target at the support itself moves nothing and is taken.
    let here = b.command().pose_target(SUPPORT, None, None, 1.0);
    assert_eq!(refused(&b.step(&[here])), None);
    let w = b.command().velocity([0.0; 3], [0.0; 3], [0.0, 0.0, 0.3]);
    assert_eq!(refused(&b.step(&[w])), None);
    let mut started = false;
    for _ in 0..100 {
        let c = b.command().trajectory("trajectory1").unwrap();
        let events = b.step(&[c]);
        assert_eq!(refused(&events), None);
        started |= events
            .iter()
            .any(|e| e.kind() == Ok(EventKind::TrajectoryStarted));
    }
    assert!(started, "Trajectory 1 did not start on the support");
}
