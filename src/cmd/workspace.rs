//! `cdpr workspace`: the static workspace on a grid, as numbers, CSV, JSON and a picture.

use crate::args::{parse_counts, parse_floats, ConfigArg};
use anyhow::{Context, Result};
use cdpr_design::report::WorkspaceReport;
use cdpr_design::workspace::{evaluate, Grid, PointResult};
use cdpr_model::geometry::rotation::rot_rpy;
use cdpr_model::tension::{Method, Mode};
use cdpr_model::{Robot, Vector3};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct WorkspaceArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// Grid intervals `n_x,n_y,n_z` ((n+1) points per axis). Default: the config's.
    #[arg(long, value_name = "NX,NY,NZ")]
    pub grid: Option<String>,
    /// `plate`: the six plate rows (sphere moment free) at the given orientation; `full`: all
    /// nine rows; `equilibrium`: orientation free, a stable equilibrium in bounds must exist
    /// (coloured by its least tilt).
    #[arg(long, default_value = "plate")]
    pub mode: WsMode,
    /// Equilibrium mode: the largest tilt theta_e (DEGREES) a point may need.
    #[arg(long, value_name = "DEG", default_value_t = 180.0)]
    pub max_tilt: f64,
    /// Tension distribution method.
    #[arg(long, default_value = "min-norm")]
    pub method: Method,
    /// Plate orientation roll,pitch,yaw in DEGREES.
    #[arg(
        long,
        value_name = "R,P,Y",
        allow_hyphen_values = true,
        default_value = "0,0,0"
    )]
    pub rpy: String,
    /// Folder for workspace.csv, summary.json and workspace.png.
    #[arg(long, value_name = "DIR", default_value = "out/workspace")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Which workspace: the paper's (fixed orientation, a tension mode) or the physical one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WsMode {
    Tension(Mode),
    Equilibrium,
}

impl std::str::FromStr for WsMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "equilibrium" => Ok(Self::Equilibrium),
            other => other
                .parse::<Mode>()
                .map(Self::Tension)
                .map_err(|_| format!("unknown mode `{other}` (expected plate, full or equilibrium)")),
        }
    }
}

pub fn run(a: WorkspaceArgs) -> Result<()> {
    let robot = a.config.load()?;
    let mode = match a.mode {
        WsMode::Tension(m) => m,
        WsMode::Equilibrium => return crate::cmd::equilibrium_ws::run(&a, &robot),
    };
    let n = match &a.grid {
        Some(g) => parse_counts::<3>(g, "--grid")?,
        None => robot.grid,
    };
    let rpy = parse_floats::<3>(&a.rpy, "--rpy")?;
    let r = rot_rpy(rpy[0].to_radians(), rpy[1].to_radians(), rpy[2].to_radians());
    let grid = Grid::of(&robot, n);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;

    let bar = crate::cmd::progress::bar(grid.len() as u64, "points");
    let start = std::time::Instant::now();
    let mut points: Vec<PointResult> = Vec::with_capacity(grid.len());
    let summary = evaluate(&robot, &grid, &r, mode, a.method, &Vector3::zeros(), |p| {
        points.push(*p);
        if p.index % 64 == 0 {
            bar.set_position(p.index as u64);
        }
    });
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();

    let csv = a.out.join("workspace.csv");
    write_csv(&csv, &points)?;
    let png = a.out.join("workspace.png");
    let title = format!(
        "{}: static workspace, {} mode, rpy ({}, {}, {}) deg",
        robot.name, mode, rpy[0], rpy[1], rpy[2]
    );
    plot(&robot, &png, &title, &points)?;
    let doc = WorkspaceReport::new(&robot, mode, a.method, &grid, &r, &summary, elapsed);
    let js = a.out.join("summary.json");
    std::fs::write(&js, serde_json::to_string_pretty(&doc)?)
        .with_context(|| format!("writing {}", js.display()))?;

    if a.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("robot {} ({} mode, {} method)", robot.name, mode, a.method);
        println!(
            "grid {}x{}x{} intervals = {} points over [{:.2}, {:.2}] x [{:.2}, {:.2}] x [{:.2}, {:.2}] m",
            n[0],
            n[1],
            n[2],
            grid.len(),
            grid.min.x,
            grid.max.x,
            grid.min.y,
            grid.max.y,
            grid.min.z,
            grid.max.z
        );
        println!("N_S = {} feasible points", summary.feasible);
        println!("R_S = {:.2} %", 100.0 * summary.ratio);
        if summary.feasible > 0 {
            println!(
                "capacity margin (best distance to the tension limits): {:.2} .. {:.2} N",
                summary.margin_min, summary.margin_max
            );
        }
        println!(
            "took {:.3} s; wrote {}, {}, {}",
            elapsed,
            csv.display(),
            js.display(),
            png.display()
        );
    }
    Ok(())
}

pub fn write_csv(path: &Path, points: &[PointResult]) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(
        w,
        "index,x,y,z,feasible,capacity_margin,margin,residual,t1,t2,t3,t4,t5,t6,t7,t8"
    )?;
    for p in points {
        write!(
            w,
            "{},{},{},{},",
            p.index, p.position.x, p.position.y, p.position.z
        )?;
        let cap = p.capacity.map(|c| c.to_string()).unwrap_or_default();
        match &p.tension {
            Some(t) => {
                write!(w, "{},{cap},{},{}", u8::from(t.feasible), t.margin, t.residual)?;
                for i in 0..8 {
                    if t.feasible {
                        write!(w, ",{}", t.tensions[i])?;
                    } else {
                        write!(w, ",")?;
                    }
                }
            }
            None => write!(w, "0,,,,,,,,,,,")?,
        }
        writeln!(w)?;
    }
    w.flush()?;
    Ok(())
}

/// The workspace picture, feasible points coloured by capacity margin.
pub fn plot(robot: &Robot, png: &Path, title: &str, points: &[PointResult]) -> Result<()> {
    let pts: Vec<cdpr_plot::WorkspacePoint> = points
        .iter()
        .map(|p| cdpr_plot::WorkspacePoint {
            p: [p.position.x, p.position.y, p.position.z],
            feasible: p.feasible(),
            value: p.capacity.unwrap_or(f64::NAN),
        })
        .collect();
    let exits: Vec<[f64; 3]> = robot.exit_points.iter().map(|e| [e.x, e.y, e.z]).collect();
    cdpr_plot::workspace_png(
        png,
        title,
        &pts,
        robot.workspace_min.into(),
        robot.workspace_max.into(),
        &exits,
        "capacity margin (N)",
    )?;
    Ok(())
}
