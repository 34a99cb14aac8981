//! Helpers shared by the integration tests.
#![allow(dead_code)]

use cdpr_model::Robot;
use cdpr_msgs::{CommandMode, Reason, SafetyState, Telemetry};
use cdpr_tui::{AppState, Mode};
use ratatui::buffer::Buffer;

/// A plausible telemetry sample of the default robot at the centre of its box.
pub fn telemetry(robot: &Robot, t_s: f64) -> Telemetry {
    let mut t = Telemetry {
        timestamp_ns: (t_s * 1e9) as u64,
        sequence: (t_s * 100.0) as u32,
        mode: CommandMode::Velocity.code(),
        safety_state: SafetyState::Ok.code(),
        reason: Reason::None.code(),
        period_ns: 1_000_000,
        jitter_ns: 12_300,
        compute_ns: 45_600,
        overruns: 3,
        theta_e: 0.02,
        tilt_predicted: 0.019,
        tension_margin: 12.5,
        ..Telemetry::default()
    };
    let c = (robot.workspace_min + robot.workspace_max) / 2.0;
    t.estimated_position = [c.x, c.y, c.z];
    t.commanded_position = [c.x, c.y, c.z];
    let mid = (robot.t_min + robot.t_max) / 2.0;
    t.tensions = [mid; 8];
    t.sphere_rate_desired = [(t_s).sin(), 0.5, -0.25];
    t.sphere_rate_measured = [(t_s).sin() * 0.9, 0.45, -0.2];
    t.set(Telemetry::FEASIBLE, true);
    t.set(Telemetry::ESTIMATE_VALID, true);
    t.set(Telemetry::SPHERE_RATE_MEASURED_VALID, true);
    t
}

/// A state of the default robot with one telemetry sample (and some history).
pub fn live_state(mode: Mode) -> AppState {
    let robot = Robot::default_robot();
    let mut s = AppState::new(&robot, mode);
    for i in 0..200 {
        let t = i as f64 * 0.05;
        s.on_telemetry(&telemetry(&robot, t), t);
    }
    s
}

/// The buffer's text, one line per row.
pub fn text(buf: &Buffer) -> String {
    let a = buf.area;
    let mut out = String::new();
    for y in a.y..a.y + a.height {
        for x in a.x..a.x + a.width {
            out.push_str(buf[(x, y)].symbol());
        }
        out.push('\n');
    }
    out
}

/// The (x, y) of the first occurrence of `needle` on one row.
pub fn find(buf: &Buffer, needle: &str) -> Option<(u16, u16)> {
    let a = buf.area;
    for y in a.y..a.y + a.height {
        let row: Vec<String> = (a.x..a.x + a.width)
            .map(|x| buf[(x, y)].symbol().to_string())
            .collect();
        let joined: String = row.concat();
        if let Some(byte) = joined.find(needle) {
            // Map the byte offset back to a cell index.
            let mut acc = 0;
            for (i, s) in row.iter().enumerate() {
                if acc == byte {
                    return Some((a.x + i as u16, y));
                }
                acc += s.len();
            }
        }
    }
    None
}
