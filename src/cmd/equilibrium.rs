//! The `--equilibrium` part of `cdpr pose`: where the plate really settles when the winches
//! are commanded for `R = I`, and the least-tilt alternative from inverse kinetostatics.

use crate::cmd::fmt::{rows, v3, vec};
use cdpr_model::geometry::rotation::rpy_of;
use cdpr_model::kinetostatics::{equilibrium_report, EquilibriumReport};
use cdpr_model::{Robot, Vector3};
use serde_json::{json, Value};

pub fn compute(robot: &Robot, p: &Vector3) -> EquilibriumReport {
    equilibrium_report(robot, p, &Vector3::zeros(), &Vector3::zeros())
}

fn deg3(v: &Vector3) -> String {
    format!(
        "({:.3}, {:.3}, {:.3})",
        v.x.to_degrees(),
        v.y.to_degrees(),
        v.z.to_degrees()
    )
}

pub fn json(r: &EquilibriumReport) -> Value {
    let s = &r.settled;
    let i = &r.inverse;
    json!({
        "q_identity": vec(&r.q_identity),
        "settled": {
            "converged": s.converged,
            "status": format!("{:?}", s.status),
            "position": vec(&s.pose.p),
            "rotation": rows(&s.pose.r),
            "rpy": vec(&rpy_of(&s.pose.r)),
            "theta_e": r.theta_e,
            "phi": vec(&s.phi),
            "tensions": vec(&s.tensions),
            "slack": s.slack.to_vec(),
            "stable": s.stability.stable,
            "min_eigenvalue": s.stability.min_eigenvalue,
            "iterations": s.iterations,
            "length_residual": s.length_residual,
            "force_residual": s.force_residual,
        },
        "inverse": {
            "feasible": i.feasible,
            "status": format!("{:?}", i.status),
            "rotation": rows(&i.pose.r),
            "rpy": vec(&rpy_of(&i.pose.r)),
            "theta_e": i.theta_e,
            "tensions": vec(&i.tensions),
            "motor_coordinates": vec(&i.q),
            "stable": i.stability.stable,
            "min_eigenvalue": i.stability.min_eigenvalue,
            "iterations": i.iterations,
        },
    })
}

pub fn human(r: &EquilibriumReport) -> String {
    let s = &r.settled;
    let i = &r.inverse;
    let mut out =
        String::from("\nequilibrium (the plate is under-actuated: it tilts until the cables balance it)\n");
    out.push_str(&format!(
        "  commanded for R = I: the plate settles at {} m, roll/pitch/yaw {} deg, theta_e {:.3} deg\n",
        v3(&s.pose.p),
        deg3(&rpy_of(&s.pose.r)),
        r.theta_e.to_degrees()
    ));
    out.push_str(&format!(
        "    {:?} in {} iterations, {} slack cable(s), {} (min eigenvalue {:.3e} J)\n",
        s.status,
        s.iterations,
        s.n_slack(),
        if s.stability.stable { "stable" } else { "UNSTABLE" },
        s.stability.min_eigenvalue
    ));
    out.push_str(&format!(
        "    tensions [{}] N\n",
        s.tensions
            .iter()
            .map(|t| format!("{t:.2}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if i.feasible {
        out.push_str(&format!(
            "  inverse kinetostatics: least tilt that balances at this position: theta_e {:.3} deg, rpy {} deg, {}\n",
            i.theta_e.to_degrees(),
            deg3(&rpy_of(&i.pose.r)),
            if i.stability.stable { "stable" } else { "UNSTABLE" }
        ));
        out.push_str(&format!(
            "    command q = [{}] m\n",
            i.q.iter()
                .map(|t| format!("{t:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    } else {
        out.push_str(&format!(
            "  inverse kinetostatics: NO orientation balances the weight within the tension limits here ({:?}); nearest tilt {:.3} deg, residual {:.3e}\n",
            i.status,
            i.theta_e.to_degrees(),
            i.residual
        ));
    }
    out
}
