//! `cdpr pose`: everything the model says about one plate pose.

use crate::args::{parse_floats, ConfigArg};
use crate::cmd::fmt::{matrix_table, points, rows, v3, vec};
use anyhow::{Context, Result};
use cdpr_model::geometry::rotation::{rpy_of, theta_e};
use cdpr_model::tension::{Method, Mode, TensionResult, TensionSolver};
use cdpr_model::{condition_number, condition_number_6x8, condition_number_9x8, Pose, Robot, Vector3};
use serde_json::{json, Value};

#[derive(clap::Args, Debug)]
pub struct PoseArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// Plate position O1 in F0, metres: `x,y,z`.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub position: String,
    /// Plate orientation as roll,pitch,yaw in DEGREES (R = Rz(yaw) Ry(pitch) Rx(roll)).
    #[arg(
        long,
        value_name = "R,P,Y",
        allow_hyphen_values = true,
        default_value = "0,0,0"
    )]
    pub rpy: String,
    /// Tension distribution rows: `plate` (6 plate rows, sphere moment free) or `full` (all 9).
    #[arg(long, default_value = "plate")]
    pub mode: Mode,
    /// Tension distribution method.
    #[arg(long, default_value = "min-norm")]
    pub method: Method,
    /// Also solve the under-actuation: where the plate settles when q is computed at this
    /// position with R = I (forward kinetostatics), and the least-tilt equilibrium at the
    /// position (inverse kinetostatics). `--rpy` does not apply to it.
    #[arg(long)]
    pub equilibrium: bool,
    /// One JSON object on stdout (SI units, radians) instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: PoseArgs) -> Result<()> {
    let robot = a.config.load()?;
    let p = parse_floats::<3>(&a.position, "--position")?;
    let rpy = parse_floats::<3>(&a.rpy, "--rpy")?;
    let pose = Pose::from_rpy(
        Vector3::from(p),
        rpy[0].to_radians(),
        rpy[1].to_radians(),
        rpy[2].to_radians(),
    );
    if let Some(w) = outside(&robot, &pose.p) {
        // A warning, not an error: the model answers anywhere, but nobody should read the
        // answer as a reachable pose.
        eprintln!("warning: {w}");
    }
    let report = PoseReport::compute(&robot, &pose, a.mode, a.method)?;
    let eq = a
        .equilibrium
        .then(|| crate::cmd::equilibrium::compute(&robot, &pose.p));
    if a.json {
        let mut j = report.json(&robot);
        if let Some(e) = &eq {
            j["equilibrium"] = crate::cmd::equilibrium::json(e);
        }
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print!("{}", report.human(&robot));
        if let Some(e) = &eq {
            print!("{}", crate::cmd::equilibrium::human(e));
        }
    }
    Ok(())
}

/// Why `p` is not a place the plate can be: outside the frame (the box of the exit
/// points), or outside the workspace box of the config. `None` inside both.
pub fn outside(robot: &Robot, p: &Vector3) -> Option<String> {
    let lo = robot
        .a
        .iter()
        .fold(Vector3::repeat(f64::INFINITY), |m, a| m.inf(a));
    let hi = robot
        .a
        .iter()
        .fold(Vector3::repeat(f64::NEG_INFINITY), |m, a| m.sup(a));
    let f = |v: &Vector3| format!("[{:.3}, {:.3}, {:.3}]", v.x, v.y, v.z);
    if !(0..3).all(|i| lo[i] <= p[i] && p[i] <= hi[i]) {
        Some(format!(
            "position {} is outside the frame (exit points span {} .. {} m)",
            f(p),
            f(&lo),
            f(&hi)
        ))
    } else if !robot.in_workspace_box(p) {
        Some(format!(
            "position {} is outside the workspace box {} .. {} m of the config",
            f(p),
            f(&robot.workspace_min),
            f(&robot.workspace_max)
        ))
    } else {
        None
    }
}

/// The model's outputs at one pose, computed once and shown either way.
pub struct PoseReport {
    pub eval: cdpr_model::Eval,
    pub q: cdpr_model::Vector8,
    pub theta_e: f64,
    pub cond_w_tp: f64,
    pub cond_w: f64,
    pub cond_j_w: f64,
    pub tension: TensionResult,
    pub capacity: Option<f64>,
}

impl PoseReport {
    pub fn compute(robot: &Robot, pose: &Pose, mode: Mode, method: Method) -> Result<Self> {
        let eval = robot
            .eval(pose, &Vector3::zeros())
            .with_context(|| format!("at plate position {}", v3(&pose.p)))?;
        let q = robot.motor_coordinates_from_lengths(&eval.cables.lengths, &Vector3::zeros());
        let mut solver = TensionSolver::new(robot);
        let tension = solver.solve(robot, &eval, mode, method);
        let capacity = solver.capacity_margin(robot, &eval, mode);
        Ok(Self {
            tension,
            capacity,
            q,
            theta_e: theta_e(&pose.r),
            cond_w_tp: condition_number_6x8(&eval.w_tp()),
            cond_w: condition_number_9x8(&eval.w),
            cond_j_w: condition_number(&robot.wrist.j_w),
            eval,
        })
    }

    pub fn json(&self, robot: &Robot) -> Value {
        let e = &self.eval;
        let t = &self.tension;
        let wp = &robot.wrist.params;
        let sphere = e.pose.r; // 1R2 = I: the sphere frame starts aligned with the plate.
        json!({
            "robot": robot.name,
            "position": vec(&e.pose.p),
            "rotation": rows(&e.pose.r),
            "rpy": vec(&rpy_of(&e.pose.r)),
            "exit_points": points(&robot.a),
            "anchor_points": points(&robot.b),
            "anchor_names": robot.arrangement.anchor.iter().map(|a| format!("R{}", a + 1)).collect::<Vec<_>>(),
            "exit_indices": robot.arrangement.exit.to_vec(),
            "loops": robot.loops.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
            "wrist": {
                "sphere_radius": wp.sphere_radius,
                "omniwheel_radius": wp.omniwheel_radius,
                "drum_radius": robot.drum_radius,
                "alpha": wp.alpha,
                "beta": wp.beta,
                "gamma": wp.gamma.to_vec(),
                "sphere_center": vec(&wp.center),
            },
            "mass": robot.mass,
            "center_of_mass": vec(&robot.center_of_mass),
            "gravity": robot.gravity,
            "tension_limits": [robot.t_min, robot.t_max],
            "lengths": vec(&e.cables.lengths),
            "unit_vectors": points(&e.cables.units),
            "wrench_matrix": rows(&e.w),
            "gravity_wrench": vec(&e.w_e),
            "wrist_jacobian": rows(&robot.wrist.j_w),
            "motor_coordinates": vec(&self.q),
            "theta_e": self.theta_e,
            "sphere_orientation_zyx": vec(&rpy_of(&sphere)),
            "mode": t.mode.as_str(),
            "method": t.method.as_str(),
            "feasible": t.feasible,
            "tensions": if t.feasible { vec(&t.tensions) } else { Value::Null },
            "nearest_tensions": if t.feasible { Value::Null } else { vec(&t.tensions) },
            "residual": t.residual,
            "margin": if t.feasible { json!(t.margin) } else { Value::Null },
            "capacity_margin": self.capacity,
            "wheel_torques": vec(&t.wheel_torques),
            "condition_numbers": {
                "wrench_matrix_plate": finite_or_null(self.cond_w_tp),
                "wrench_matrix": finite_or_null(self.cond_w),
                "wrist_jacobian": finite_or_null(self.cond_j_w),
            },
        })
    }

    pub fn human(&self, robot: &Robot) -> String {
        let e = &self.eval;
        let rpy = rpy_of(&e.pose.r);
        let mut s = String::new();
        s.push_str(&format!(
            "robot {}: plate at {} m, roll/pitch/yaw ({:.3}, {:.3}, {:.3}) deg, theta_e {:.4} deg\n\n",
            robot.name,
            v3(&e.pose.p),
            rpy.x.to_degrees(),
            rpy.y.to_degrees(),
            rpy.z.to_degrees(),
            self.theta_e.to_degrees()
        ));
        s.push_str("cable  exit  anchor  loop        length m    motor q m   unit vector u_i\n");
        for i in 0..8 {
            let lp = robot
                .loops
                .iter()
                .position(|p| p.contains(&i))
                .map(|k| format!("{}{}", k + 1, if robot.loops[k][0] == i { "+" } else { "-" }))
                .unwrap_or_else(|| "-".into());
            s.push_str(&format!(
                "{:>5}  {:>4}  {:>6}  {:>4}  {:>14.6} {:>12.6}   {}\n",
                i + 1,
                format!("A{}", robot.arrangement.exit[i] + 1),
                format!("R{}", robot.arrangement.anchor[i] + 1),
                lp,
                e.cables.lengths[i],
                self.q[i],
                v3(&e.cables.units[i])
            ));
        }
        s.push_str("\nwrench matrix W (rows: force, moment about O1, sphere moment; F0)\n");
        s.push_str(&matrix_table(
            &e.w,
            &["fx", "fy", "fz", "mx", "my", "mz", "msx", "msy", "msz"],
            "t",
        ));
        s.push_str("\nexternal wrench w_e (gravity, sphere moment 0): ");
        s.push_str(&format!(
            "[{}]\n",
            e.w_e
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        s.push_str("\nwrist Jacobian J_w (omega_rel in F1 = J_w phi_dot)\n");
        s.push_str(&matrix_table(&robot.wrist.j_w, &["x", "y", "z"], "wheel"));
        s.push_str(&format!(
            "\ncondition numbers: W_TP {:.3}, W {:.3}, J_w {:.6}\n",
            self.cond_w_tp, self.cond_w, self.cond_j_w
        ));
        s.push_str(&self.tension_text(robot));
        s
    }
}

impl PoseReport {
    fn tension_text(&self, robot: &Robot) -> String {
        let t = &self.tension;
        let mut s = format!(
            "\ntensions ({} rows, {} method), limits [{}, {}] N: ",
            t.mode, t.method, robot.t_min, robot.t_max
        );
        if t.feasible {
            s.push_str(&format!(
                "FEASIBLE, margin {:.3} N, residual {:.2e}; capacity margin {:.3} N\n",
                t.margin,
                t.residual,
                self.capacity.unwrap_or(f64::NAN)
            ));
        } else {
            s.push_str(&format!(
                "INFEASIBLE: no tensions within limits balance the weight; nearest (bounded least squares) leaves residual {:.4}\n",
                t.residual
            ));
        }
        s.push_str(&format!(
            "  t = [{}] N\n",
            t.tensions
                .iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        s.push_str(&format!(
            "  wheel torques tau = W_c t = [{}] N m\n",
            t.wheel_torques
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        s
    }
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}
