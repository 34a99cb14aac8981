//! The pose panel: plate position, roll/pitch/yaw of the estimated orientation, the
//! parasitic inclination `theta_e` and the predicted and measured tilt.
//!
//! The tilt matters because the plate is under-actuated: an operator who sees it growing
//! knows the sphere rates are being disturbed (see `docs/model.md`).

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::Line;
use ratatui::widgets::Paragraph;

use cdpr_model::Matrix3;
use cdpr_msgs::Telemetry;

use super::{fit, panel, Look, RenderInto};
use crate::state::AppState;

/// Rows: 6 lines and borders.
pub const HEIGHT: u16 = 8;
/// Rows in the compact arrangement: the title rule and 5 lines.
pub const RULED_HEIGHT: u16 = 6;
/// Narrower than this (inside), the 5 shorter lines.
const SHORT_BELOW: u16 = 52;

/// The rotation matrix of a quaternion `[w, x, y, z]`: the loop's own conversion
/// (normalised, identity for a zero or non-finite quaternion).
pub fn quat_to_matrix(q: [f64; 4]) -> Matrix3 {
    cdpr_model::geometry::rotation::matrix_of(&q)
}

/// Roll, pitch, yaw (rad) of a quaternion, with the model's `R = Rz Ry Rx`.
pub fn rpy_of_quat(q: [f64; 4]) -> [f64; 3] {
    let v = cdpr_model::geometry::rotation::rpy_of(&quat_to_matrix(q));
    [v.x, v.y, v.z]
}

fn xyz(p: [f64; 3]) -> String {
    format!("x {:7.3}  y {:7.3}  z {:7.3} m", p[0], p[1], p[2])
}

fn xyz_short(p: [f64; 3]) -> String {
    format!("x {:.3} y {:.3} z {:.3} m", p[0], p[1], p[2])
}

pub fn draw(area: Rect, buf: &mut Buffer, state: &AppState, look: Look) {
    let block = panel(" Pose ", look);
    let inner = block.inner(area);
    block.render_into(area, buf);
    let Some(t) = &state.telemetry else {
        Paragraph::new(Line::styled(
            "waiting for telemetry",
            Style::new().fg(Color::DarkGray),
        ))
        .render_into(inner, buf);
        return;
    };
    let est = t.has(Telemetry::ESTIMATE_VALID);
    let (p, q) = if est {
        (t.estimated_position, t.estimated_orientation)
    } else {
        (t.commanded_position, t.commanded_orientation)
    };
    let rpy = rpy_of_quat(q).map(f64::to_degrees);
    let tilt_meas = match t.tilt_measured() {
        Some(v) => format!("{:.2}°", v.to_degrees()),
        None => "-".to_string(),
    };
    let comp = if t.has(Telemetry::TASK_CONTROL) {
        "task"
    } else if t.has(Telemetry::COMPENSATION_ACTIVE) {
        "on"
    } else {
        "off"
    };
    let whence = match (t.has(Telemetry::ON_SUPPORT), est) {
        (true, _) => " (on support)",
        (false, true) => "",
        (false, false) => " (cmd)",
    };
    let mode = t
        .mode()
        .map(|m| m.as_str().to_string())
        .unwrap_or_else(|e| e.to_string());
    let theta_style = Style::new().fg(if t.theta_e.to_degrees() > 5.0 {
        Color::Yellow
    } else {
        Color::Reset
    });
    let lines = if inner.width >= SHORT_BELOW {
        vec![
            Line::raw(format!("pos {}{whence}", xyz(p))),
            Line::raw(format!("cmd {}", xyz(t.commanded_position))),
            Line::raw(format!(
                "rpy r {:6.2}°  p {:6.2}°  y {:6.2}°",
                rpy[0], rpy[1], rpy[2]
            )),
            Line::styled(format!("θe  {:.2}°", t.theta_e.to_degrees()), theta_style),
            Line::raw(format!(
                "tilt pred {:.2}°  meas {tilt_meas}  comp {comp}",
                t.tilt_predicted.to_degrees()
            )),
            Line::raw(format!("mode {mode}")),
        ]
    } else {
        // The same numbers in 5 lines of at most ~40 columns; where the position comes
        // from goes to the last line.
        vec![
            Line::raw(format!("pos {}", xyz_short(p))),
            Line::raw(format!("cmd {}", xyz_short(t.commanded_position))),
            Line::raw(format!("rpy r {:.2}° p {:.2}° y {:.2}°", rpy[0], rpy[1], rpy[2])),
            Line::styled(
                format!(
                    "θe {:.2}° tilt pred {:.2}° meas {tilt_meas}",
                    t.theta_e.to_degrees(),
                    t.tilt_predicted.to_degrees()
                ),
                theta_style,
            ),
            Line::raw(format!("mode {mode}  comp {comp}{whence}")),
        ]
    };
    let w = usize::from(inner.width);
    let lines: Vec<Line> = lines
        .into_iter()
        .map(|l| {
            let style = l.style;
            Line::styled(fit(&l.to_string(), w), style)
        })
        .collect();
    Paragraph::new(lines).render_into(inner, buf);
}
