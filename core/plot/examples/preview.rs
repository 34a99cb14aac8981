//! Renders every picture from synthetic data, to look at them after a change:
//!
//! ```text
//! cargo run -p cdpr-plot --example preview [OUT_DIR]   # default /tmp/plot-preview
//! ```
//!
//! The workspace is a feasible blob on the default 11×11×11 grid, the arrangement is
//! the default robot's (`configs/creator.toml`), the time series a sphere-rate
//! tracking run with slip.

use cdpr_model::Robot;
use cdpr_plot::{arrangement_png, time_series_png, workspace_png, Series, WorkspacePoint};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "/tmp/plot-preview".into()),
    );
    let robot = Robot::default_robot();
    let v3 = |v: &cdpr_model::Vector3| [v.x, v.y, v.z];
    let exits: Vec<[f64; 3]> = robot.exit_points.iter().map(v3).collect();
    let (lo, hi) = (v3(&robot.workspace_min), v3(&robot.workspace_max));

    let blob = grid(lo, hi, |p| {
        let d = ((p[0] - 2.1) / 1.4).powi(2) + ((p[1] - 1.7) / 1.2).powi(2) + ((p[2] - 1.6) / 1.5).powi(2);
        (d < 1.0, 35.0 * (1.0 - d) + 2.0 * p[2])
    });
    workspace_png(
        &out.join("workspace.png"),
        "Static workspace (plate mode, R = I)",
        &blob,
        lo,
        hi,
        &exits,
        "tension margin (N)",
    )?;
    let none = grid(lo, hi, |_| (false, 0.0));
    workspace_png(
        &out.join("workspace_empty.png"),
        "Static workspace: nothing feasible",
        &none,
        lo,
        hi,
        &exits,
        "tension margin (N)",
    )?;
    let tilt = grid(lo, hi, |p| {
        (
            p[2] < 2.5,
            10.0 * ((p[0] - 2.0).abs() + (p[1] - 1.75).abs()) / 3.0,
        )
    });
    workspace_png(
        &out.join("workspace_tilt.png"),
        "Equilibrium workspace: parasitic inclination",
        &tilt,
        lo,
        hi,
        &exits,
        "tilt (deg)",
    )?;

    let anchors: Vec<[f64; 3]> = robot.anchor_candidates.iter().map(v3).collect();
    let loop_points: Vec<[usize; 2]> = robot.loop_points.to_vec();
    let center = [2.0, 1.75, 1.8];
    arrangement_png(
        &out.join("arrangement.png"),
        &format!("Cable arrangement of '{}'", robot.name),
        &anchors,
        &loop_points,
        &exits,
        &robot.arrangement.exit,
        &robot.arrangement.anchor,
        &robot.loops,
        center,
    )?;

    let t: Vec<f64> = (0..=2000).map(|k| k as f64 * 0.005).collect();
    let desired: Vec<f64> = t
        .iter()
        .map(|&t| 90.0 * (std::f64::consts::PI * t / 5.0).sin().powi(2))
        .collect();
    let measured: Vec<f64> = desired
        .iter()
        .zip(&t)
        .map(|(d, t)| d * 0.8 + 4.0 * (7.0 * t).sin())
        .collect();
    let wy: Vec<f64> = t
        .iter()
        .map(|&t| if t > 5.0 { 30.0 * (t - 5.0).min(1.0) } else { 0.0 })
        .collect();
    let tilt: Vec<f64> = t
        .iter()
        .map(|&t| 10.0 * (1.0 - (-t / 2.0).exp()) * (0.5 * t).cos())
        .collect();
    let panels = vec![
        (
            "omega_x (deg/s)",
            vec![
                Series {
                    label: "desired",
                    x: &t,
                    y: &desired,
                },
                Series {
                    label: "measured",
                    x: &t,
                    y: &measured,
                },
            ],
        ),
        (
            "omega_y (deg/s)",
            vec![Series {
                label: "desired",
                x: &t,
                y: &wy,
            }],
        ),
        (
            "theta_e (deg)",
            vec![Series {
                label: "parasitic inclination",
                x: &t,
                y: &tilt,
            }],
        ),
    ];
    time_series_png(
        &out.join("timeseries.png"),
        "Trajectory 1: sphere rates",
        "t (s)",
        &panels,
    )?;
    println!("wrote previews to {}", out.display());
    Ok(())
}

/// An 11×11×11 grid over `lo..hi`, each point classified by `f`.
fn grid(lo: [f64; 3], hi: [f64; 3], f: impl Fn([f64; 3]) -> (bool, f64)) -> Vec<WorkspacePoint> {
    let mut out = Vec::new();
    for i in 0..=10 {
        for j in 0..=10 {
            for k in 0..=10 {
                let n = [i, j, k];
                let p: [f64; 3] = std::array::from_fn(|a| lo[a] + n[a] as f64 / 10.0 * (hi[a] - lo[a]));
                let (feasible, value) = f(p);
                out.push(WorkspacePoint { p, feasible, value });
            }
        }
    }
    out
}
