//! "Can I go there?": the workspace and tension check of a pose, for the `check` queryable.
//!
//! The bridge does no robot maths of its own: this is the model's tension distribution and
//! capacity margin, with the same margin the core's safety keeps, so a pose the check
//! accepts is one the core will not clamp at rest.

use cdpr_json::{PoseCheckReply, PoseCheckRequest};
use cdpr_model::tension::{Method, Mode, TensionSolver};
use cdpr_model::{Pose, Robot, Vector3};
use cdpr_msgs::{CommandLimits, Rejection};

use crate::command::{Command, CommandBody};
use crate::source::SourceId;

/// Validates a pose exactly as a put on `cmd/pose` is validated: the same
/// [`OperatorCommand::validate`] with the same limits (box, unit quaternion within the
/// tolerance, finite numbers), so a pose `check` calls reachable is one `cmd/pose` accepts,
/// and `[0,0,0,0]` or `[1e308,0,0,0]` are refused by both. Field names are the command's
/// (`plate_orientation`, `plate_position[i]`).
pub fn validate_pose(
    limits: &CommandLimits,
    position: [f64; 3],
    orientation: Option<[f64; 4]>,
) -> Result<(), Rejection> {
    // Any accepted duration: only the pose is in question.
    let duration = limits.min_duration_s.max(1.0).min(limits.max_duration_s);
    let body = CommandBody::Pose {
        position,
        plate_orientation: orientation,
        sphere_orientation: None,
        duration_s: duration,
    };
    Command::new(SourceId::BRIDGE, None, body)
        .to_operator_command(0, 0)
        .validate(limits)
}

/// Checks `req` against `robot`: first [`validate_pose`] (what `cmd/pose` would refuse is
/// not reachable, whatever the model says), then the model, keeping at least `min_margin`
/// newtons of capacity margin.
pub fn check_pose(
    robot: &Robot,
    solver: &mut TensionSolver,
    limits: &CommandLimits,
    min_margin: f64,
    req: &PoseCheckRequest,
) -> PoseCheckReply {
    let p = Vector3::from(req.position);
    let inside_bounds = robot.in_workspace_box(&p);
    let r = req
        .orientation
        .map(|q| cdpr_model::geometry::rotation::matrix_of(&q))
        .unwrap_or_else(cdpr_model::Matrix3::identity);
    let mut reply = PoseCheckReply {
        reachable: false,
        inside_bounds,
        feasible: false,
        tension_margin: None,
        tensions: None,
        reason: None,
    };
    if let Err(r) = validate_pose(limits, req.position, req.orientation) {
        // The request calls the plate orientation `orientation`.
        let field = r.field.replace("plate_orientation", "orientation");
        let field = field.replace("plate_position", "position");
        let what = format!("{field} is {}: cmd/pose would refuse it", r.reason);
        reply.reason = Some(if field.starts_with("position") {
            format!("outside the workspace box of the robot config ({what})")
        } else {
            what
        });
        return reply;
    }
    let eval = match robot.eval(&Pose { p, r }, &Vector3::zeros()) {
        Ok(e) => e,
        Err(e) => {
            reply.reason = Some(format!("the model cannot evaluate this pose: {e}"));
            return reply;
        }
    };
    let t = solver.solve(robot, &eval, Mode::Plate, Method::MinNorm);
    reply.feasible = t.feasible;
    if t.feasible {
        let mut tensions = [0.0; 8];
        tensions.copy_from_slice(t.tensions.as_slice());
        reply.tensions = Some(tensions);
    }
    let margin = solver.capacity_margin(robot, &eval, Mode::Plate);
    reply.tension_margin = margin;
    let margin_ok = margin.is_some_and(|m| m >= min_margin);
    reply.reachable = inside_bounds && t.feasible && margin_ok;
    reply.reason = if !inside_bounds {
        Some("outside the workspace box of the robot config".into())
    } else if !t.feasible {
        Some("no cable tensions within [t_min, t_max] hold the plate here".into())
    } else if !margin_ok {
        Some(format!(
            "tension capacity margin below the {min_margin} N the core keeps"
        ))
    } else {
        None
    };
    reply
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(robot: &Robot) -> CommandLimits {
        cdpr_rt::TickConfig::for_robot(robot, 1000.0).command_limits
    }

    #[test]
    fn quaternions_cmd_pose_refuses_are_not_reachable() {
        let robot = Robot::default_robot();
        let mut s = TensionSolver::new(&robot);
        let l = limits(&robot);
        let c = (robot.workspace_min + robot.workspace_max) * 0.5;
        for q in [[0.0, 0.0, 0.0, 0.0], [1e308, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0]] {
            assert!(validate_pose(&l, c.into(), Some(q)).is_err(), "{q:?}");
            let r = check_pose(
                &robot,
                &mut s,
                &l,
                0.5,
                &PoseCheckRequest {
                    position: c.into(),
                    orientation: Some(q),
                },
            );
            assert!(!r.reachable, "{q:?}: {r:?}");
            assert!(r.reason.unwrap().contains("orientation"), "{q:?}");
        }
        assert!(validate_pose(&l, c.into(), Some([1.0, 0.0, 0.0, 0.0])).is_ok());
    }

    #[test]
    fn centre_is_reachable_and_outside_is_not() {
        let robot = Robot::default_robot();
        let mut s = TensionSolver::new(&robot);
        let l = limits(&robot);
        let c = (robot.workspace_min + robot.workspace_max) * 0.5;
        let ok = check_pose(
            &robot,
            &mut s,
            &l,
            0.5,
            &PoseCheckRequest {
                position: c.into(),
                orientation: None,
            },
        );
        assert!(ok.reachable, "{ok:?}");
        assert!(ok
            .tensions
            .unwrap()
            .iter()
            .all(|t| *t >= robot.t_min - 1e-9 && *t <= robot.t_max + 1e-9));
        let far = robot.workspace_max + Vector3::new(1.0, 0.0, 0.0);
        let bad = check_pose(
            &robot,
            &mut s,
            &l,
            0.5,
            &PoseCheckRequest {
                position: far.into(),
                orientation: None,
            },
        );
        assert!(!bad.reachable && !bad.inside_bounds);
        assert!(bad.reason.unwrap().contains("workspace box"));
    }
}
