//! `cdpr simulate`: a trajectory run headless through a controller and the simulated plant,
//! as signals (CSV), figures (JSON) and the paper's pictures (PNG).

use crate::args::ConfigArg;
use anyhow::{Context, Result};
use cdpr_model::control::trajectory::Trajectory;
use cdpr_model::control::ControllerKind;
use cdpr_model::sim::{SimOptions, SimSummary, Simulation, Tick, N_COLUMNS};
use cdpr_plot::Series;
use serde_json::{json, Value};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// Trajectory file (TOML), e.g. configs/trajectories/trajectory1.toml.
    #[arg(long, value_name = "FILE")]
    pub trajectory: PathBuf,
    /// `plain`: inverse kinematics at R = I (the paper's prototype); `kinetostatic`: the
    /// least-tilt equilibrium with plate-rotation compensation; `task`: the sphere centre
    /// and the sphere's absolute orientation are the commands (end-effector exact).
    #[arg(long, default_value = "plain")]
    pub controller: ControllerKind,
    /// Folder for signals.csv, summary.json, sphere_rates.png, plate.png and sphere.png.
    #[arg(long, value_name = "DIR", default_value = "out/simulate")]
    pub out: PathBuf,
    /// Seed of the noise (default: the config's [sim] seed).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Control and plant step rate (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    pub rate: f64,
    /// A perfect IMU (no noise, no bias).
    #[arg(long)]
    pub no_noise: bool,
    /// Omni-wheels that never slip.
    #[arg(long)]
    pub no_slip: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Run the controller and the plant one after the other on one thread, instead of the
    /// default two-stage pipeline (controller ahead on a second thread). Same results bit
    /// for bit; only the wall time differs.
    #[arg(long)]
    pub sequential: bool,
}

pub fn run(a: SimulateArgs) -> Result<()> {
    let (robot, plant) = a.config.load_plant()?;
    let tr = Trajectory::load(&a.trajectory)?;
    let opts = SimOptions {
        plant,
        controller: a.controller,
        rate_hz: a.rate,
        noise: !a.no_noise,
        slip: !a.no_slip,
        seed: a.seed,
        ..SimOptions::default()
    };
    let mut sim = Simulation::new(&robot, &tr, &opts)?;
    let mut rows: Vec<[f64; N_COLUMNS]> = Vec::with_capacity(sim.len());
    rows.push(sim.tick().values());
    let start = std::time::Instant::now();
    if a.sequential {
        sim.run(|k| rows.push(k.values()));
    } else {
        sim.run_pipelined(|k| rows.push(k.values()));
    }
    let wall = start.elapsed().as_secs_f64();
    let summary = sim.summary();

    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let csv = a.out.join("signals.csv");
    write_csv(&csv, &rows)?;
    let rates_png = a.out.join("sphere_rates.png");
    let plate_png = a.out.join("plate.png");
    let sphere_png = a.out.join("sphere.png");
    let title = format!(
        "{} on {}, {} controller",
        file_name(&a.trajectory),
        robot.name,
        a.controller
    );
    plot_rates(&rates_png, &title, &rows, &summary)?;
    plot_plate(&plate_png, &title, &rows, &summary)?;
    plot_sphere(&sphere_png, &title, &rows, &summary)?;
    let seed = a.seed.unwrap_or(plant.seed);
    let files = [&csv, &rates_png, &plate_png, &sphere_png];
    let doc = summary_json(&a, &robot.name, &tr, &summary, seed, wall, &files);
    let js = a.out.join("summary.json");
    std::fs::write(&js, serde_json::to_string_pretty(&doc)?)
        .with_context(|| format!("writing {}", js.display()))?;

    if a.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        print!("{}", human(&a, &robot.name, &summary, wall));
        println!(
            "wrote {}, {}, {}, {}, {}",
            csv.display(),
            js.display(),
            rates_png.display(),
            plate_png.display(),
            sphere_png.display()
        );
    }
    Ok(())
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map_or_else(|| p.display().to_string(), |f| f.to_string_lossy().into_owned())
}

fn deg3(v: &cdpr_model::Vector3) -> [f64; 3] {
    [v.x.to_degrees(), v.y.to_degrees(), v.z.to_degrees()]
}

fn realtime(s: &SimSummary, wall: f64) -> f64 {
    if wall > 0.0 {
        s.duration / wall
    } else {
        f64::INFINITY
    }
}

fn summary_json(
    a: &SimulateArgs,
    robot: &str,
    tr: &Trajectory,
    s: &SimSummary,
    seed: u64,
    wall: f64,
    files: &[&PathBuf],
) -> Value {
    json!({
        "robot": robot,
        "trajectory": a.trajectory.display().to_string(),
        "description": tr.description(),
        "controller": a.controller.as_str(),
        "rate_hz": s.rate_hz,
        "seed": seed,
        "noise": !a.no_noise,
        "slip": !a.no_slip,
        "duration": s.duration,
        "ticks": s.ticks,
        "rate_error_max_deg_s": deg3(&s.rate_error_max),
        "rate_error_rms_deg_s": deg3(&s.rate_error_rms),
        "center_error_max_mm": s.center_error_max * 1e3,
        "center_error_rms_mm": s.center_error_rms * 1e3,
        "orientation_error_max_deg": s.orientation_error_max.to_degrees(),
        "orientation_error_rms_deg": s.orientation_error_rms.to_degrees(),
        "theta_e_max_deg": s.theta_e_max.to_degrees(),
        "theta_e_cmd_max_deg": s.theta_e_cmd_max.to_degrees(),
        "tension_margin_min": s.tension_margin_min,
        "slack_ticks": s.slack_ticks,
        "slack_events": s.slack_events,
        "forward_solves": s.forward_solves,
        "forward_warm_failures": s.forward_warm_failures,
        "forward_failures": s.forward_failures,
        "unstable_ticks": s.unstable_ticks,
        "unstable_command_ticks": s.unstable_command_ticks,
        "held_commands": s.held_commands,
        "invalid_commands": s.invalid_commands,
        "slip_ticks": s.slip_ticks,
        "pipelined": !a.sequential,
        "wall_time_s": wall,
        "realtime_factor": realtime(s, wall),
        "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
    })
}

fn human(a: &SimulateArgs, robot: &str, s: &SimSummary, wall: f64) -> String {
    let mut o = String::new();
    let (mx, rms) = (deg3(&s.rate_error_max), deg3(&s.rate_error_rms));
    o += &format!(
        "{} on robot {}, {} controller: {} ticks at {} Hz ({:.3} s simulated)\n",
        a.trajectory.display(),
        robot,
        a.controller,
        s.ticks,
        s.rate_hz,
        s.duration
    );
    o += &format!(
        "{:<34}{:>10}{:>10}{:>10}\n",
        "sphere rate error (deg/s)", "x0", "y0", "z0"
    );
    o += &format!("{:<34}{:>10.3}{:>10.3}{:>10.3}\n", "  max", mx[0], mx[1], mx[2]);
    o += &format!(
        "{:<34}{:>10.3}{:>10.3}{:>10.3}\n",
        "  RMS", rms[0], rms[1], rms[2]
    );
    o += &format!(
        "{:<34}{:>10.3} mm max, {:.3} mm RMS\n",
        "sphere-centre error",
        s.center_error_max * 1e3,
        s.center_error_rms * 1e3
    );
    o += &format!(
        "{:<34}{:>10.3} deg max, {:.3} deg RMS\n",
        "sphere orientation error",
        s.orientation_error_max.to_degrees(),
        s.orientation_error_rms.to_degrees()
    );
    o += &format!(
        "{:<34}{:>10.3} deg (commanded {:.3} deg)\n",
        "max theta_e",
        s.theta_e_max.to_degrees(),
        s.theta_e_cmd_max.to_degrees()
    );
    let margin = s.tension_margin_min.map_or_else(
        || "n/a (plate on its support)".to_string(),
        |m| format!("{m:.3} N"),
    );
    o += &format!("{:<34}{:>10}\n", "min tension margin", margin);
    o += &format!(
        "{:<34}{:>10} ticks, {} events\n",
        "slack cables", s.slack_ticks, s.slack_events
    );
    o += &format!(
        "{:<34}{:>10} of {} (warm starts failed: {})\n",
        "forward solves without equilibrium", s.forward_failures, s.forward_solves, s.forward_warm_failures
    );
    o += &format!(
        "{:<34}{:>10} plate, {} commanded\n",
        "unstable equilibrium ticks", s.unstable_ticks, s.unstable_command_ticks
    );
    o += &format!(
        "{:<34}{:>10} held, {} invalid\n",
        "controller commands", s.held_commands, s.invalid_commands
    );
    o += &format!("{:<34}{:>10}\n", "ticks with wheel slip", s.slip_ticks);
    o += &format!(
        "{:<34}{:>10.3} s ({:.0}x real time)\n",
        "wall time",
        wall,
        realtime(s, wall)
    );
    o
}

pub fn write_csv(path: &Path, rows: &[[f64; N_COLUMNS]]) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "{}", Tick::COLUMNS.join(","))?;
    for r in rows {
        for (i, x) in r.iter().enumerate() {
            if i > 0 {
                w.write_all(b",")?;
            }
            write!(w, "{x}")?;
        }
        writeln!(w)?;
    }
    w.flush().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// One column of the rows, scaled.
fn column(rows: &[[f64; N_COLUMNS]], name: &str, scale: f64) -> Vec<f64> {
    let i = Tick::COLUMNS
        .iter()
        .position(|c| *c == name)
        .expect("a known column name");
    rows.iter().map(|r| r[i] * scale).collect()
}

fn plot_rates(path: &Path, title: &str, rows: &[[f64; N_COLUMNS]], s: &SimSummary) -> Result<()> {
    let deg = 1f64.to_degrees();
    let t = column(rows, "t", 1.0);
    let (mx, rms) = (deg3(&s.rate_error_max), deg3(&s.rate_error_rms));
    let axes = ["x", "y", "z"];
    let data: Vec<(Vec<f64>, Vec<f64>)> = axes
        .iter()
        .map(|a| {
            (
                column(rows, &format!("omega_des_{a}"), deg),
                column(rows, &format!("omega_meas_{a}"), deg),
            )
        })
        .collect();
    let labels: Vec<String> = axes.iter().map(|a| format!("ω about {a}0 (deg/s)")).collect();
    let panels: Vec<(&str, Vec<Series>)> = data
        .iter()
        .zip(&labels)
        .map(|((d, m), l)| {
            (
                l.as_str(),
                vec![
                    Series {
                        label: "desired",
                        x: &t,
                        y: d,
                    },
                    Series {
                        label: "measured (IMU)",
                        x: &t,
                        y: m,
                    },
                ],
            )
        })
        .collect();
    let full = format!(
        "{title}: sphere angular velocity; error max/RMS x0 {:.2}/{:.2}, y0 {:.2}/{:.2}, z0 {:.2}/{:.2} deg/s",
        mx[0], rms[0], mx[1], rms[1], mx[2], rms[2]
    );
    cdpr_plot::time_series_png(path, &full, "t (s)", &panels)?;
    Ok(())
}

fn plot_plate(path: &Path, title: &str, rows: &[[f64; N_COLUMNS]], s: &SimSummary) -> Result<()> {
    let deg = 1f64.to_degrees();
    let t = column(rows, "t", 1.0);
    let th = column(rows, "theta_e", deg);
    let th_cmd = column(rows, "theta_e_cmd", deg);
    let pos: Vec<(Vec<f64>, Vec<f64>)> = ["x", "y", "z"]
        .iter()
        .map(|a| {
            (
                column(rows, &format!("p_des_{a}"), 1.0),
                column(rows, &format!("p_{a}"), 1.0),
            )
        })
        .collect();
    let mut panels: Vec<(&str, Vec<Series>)> = vec![(
        "theta_e (deg)",
        vec![
            Series {
                label: "plate (simulated)",
                x: &t,
                y: &th,
            },
            Series {
                label: "commanded pose",
                x: &t,
                y: &th_cmd,
            },
        ],
    )];
    for (label, (d, p)) in ["x (m)", "y (m)", "z (m)"].iter().zip(&pos) {
        panels.push((
            label,
            vec![
                Series {
                    label: "desired",
                    x: &t,
                    y: d,
                },
                Series {
                    label: "plate (simulated)",
                    x: &t,
                    y: p,
                },
            ],
        ));
    }
    let full = format!(
        "{title}: parasitic inclination (max {:.2} deg) and plate position",
        s.theta_e_max.to_degrees()
    );
    cdpr_plot::time_series_png(path, &full, "t (s)", &panels)?;
    Ok(())
}

/// The end-effector's errors: the sphere centre against `p_des + R_ref c_s` (per axis, mm)
/// and the angle of the sphere's orientation to the target (deg).
fn plot_sphere(path: &Path, title: &str, rows: &[[f64; N_COLUMNS]], s: &SimSummary) -> Result<()> {
    let t = column(rows, "t", 1.0);
    let e: Vec<Vec<f64>> = ["x", "y", "z"]
        .iter()
        .map(|a| column(rows, &format!("center_error_{a}"), 1e3))
        .collect();
    let o = column(rows, "orientation_error", 1f64.to_degrees());
    let panels: Vec<(&str, Vec<Series>)> = vec![
        (
            "sphere-centre error (mm)",
            ["x0", "y0", "z0"]
                .iter()
                .zip(&e)
                .map(|(label, y)| Series { label, x: &t, y })
                .collect(),
        ),
        (
            "sphere orientation error (deg)",
            vec![Series {
                label: "angle to target",
                x: &t,
                y: &o,
            }],
        ),
    ];
    let full = format!(
        "{title}: end-effector error, centre max {:.3} mm, orientation max {:.3} deg",
        s.center_error_max * 1e3,
        s.orientation_error_max.to_degrees()
    );
    cdpr_plot::time_series_png(path, &full, "t (s)", &panels)?;
    Ok(())
}
