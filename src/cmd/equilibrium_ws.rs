//! `cdpr workspace --mode equilibrium`: the physical static workspace — positions with a
//! stable equilibrium in bounds (orientation free), coloured by the least tilt it needs.

use crate::args::parse_counts;
use crate::cmd::workspace::WorkspaceArgs;
use anyhow::{bail, Context, Result};
use cdpr_design::equilibrium::workspace::{evaluate, EquilibriumPoint};
use cdpr_design::report::EquilibriumWorkspaceReport;
use cdpr_design::workspace::Grid;
use cdpr_model::Robot;
use std::io::Write;

pub fn run(a: &WorkspaceArgs, robot: &Robot) -> Result<()> {
    if !(a.max_tilt.is_finite() && a.max_tilt > 0.0) {
        bail!(
            "--max-tilt: must be a positive number of degrees, got {}",
            a.max_tilt
        );
    }
    let n = match &a.grid {
        Some(g) => parse_counts::<3>(g, "--grid")?,
        None => robot.grid,
    };
    let grid = Grid::of(robot, n);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let bar = crate::cmd::progress::bar(grid.len() as u64, "points");
    let start = std::time::Instant::now();
    let mut pts: Vec<EquilibriumPoint> = Vec::with_capacity(grid.len());
    let n_s = evaluate(robot, &grid, a.max_tilt.to_radians(), |p| {
        pts.push(*p);
        bar.set_position(p.index as u64 + 1);
    });
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();

    let csv = a.out.join("workspace.csv");
    let f = std::fs::File::create(&csv).with_context(|| format!("creating {}", csv.display()))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(
        w,
        "index,x,y,z,feasible,tilt_deg,balanced,stable,confirmed,margin,t1,t2,t3,t4,t5,t6,t7,t8"
    )?;
    for p in &pts {
        write!(
            w,
            "{},{},{},{},{},{},{},{},{},{}",
            p.index,
            p.position.x,
            p.position.y,
            p.position.z,
            u8::from(p.feasible),
            if p.tilt.is_nan() {
                String::new()
            } else {
                p.tilt.to_degrees().to_string()
            },
            u8::from(p.balanced),
            u8::from(p.stable),
            u8::from(p.confirmed),
            if p.margin.is_nan() {
                String::new()
            } else {
                p.margin.to_string()
            },
        )?;
        for t in p.tensions.iter() {
            if p.balanced {
                write!(w, ",{t}")?;
            } else {
                write!(w, ",")?;
            }
        }
        writeln!(w)?;
    }
    w.flush()?;

    let doc = EquilibriumWorkspaceReport::new(robot, &grid, a.max_tilt, &pts, n_s, secs);
    let js = a.out.join("summary.json");
    std::fs::write(&js, serde_json::to_string_pretty(&doc)?)
        .with_context(|| format!("writing {}", js.display()))?;
    let png = a.out.join("workspace.png");
    plot(
        robot,
        &png,
        &format!(
            "{}: equilibrium workspace (stable, in bounds, tilt <= {} deg)",
            robot.name, a.max_tilt
        ),
        &pts,
    )?;

    if a.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!(
        "robot {} (equilibrium mode: orientation free, stable, tensions in bounds)",
        robot.name
    );
    println!(
        "grid {}x{}x{} intervals = {} points",
        n[0],
        n[1],
        n[2],
        grid.len()
    );
    println!(
        "balanced within bounds at {} points, {} of them stable",
        doc.balanced, doc.stable
    );
    println!(
        "N_S = {n_s} (stable, confirmed by forward kinetostatics, tilt <= {} deg)",
        a.max_tilt
    );
    println!("R_S = {:.2} %", 100.0 * n_s as f64 / grid.len() as f64);
    if let (Some(min), Some(median), Some(max)) = (doc.tilt_deg_min, doc.tilt_deg_median, doc.tilt_deg_max) {
        println!("least tilt over the workspace: {min:.2} .. {max:.2} deg, median {median:.2} deg");
    }
    println!(
        "took {secs:.2} s; wrote {}, {}, {}",
        csv.display(),
        js.display(),
        png.display()
    );
    Ok(())
}

/// The equilibrium-workspace picture, accepted points coloured by their least tilt.
pub fn plot(robot: &Robot, png: &std::path::Path, title: &str, pts: &[EquilibriumPoint]) -> Result<()> {
    let plot: Vec<cdpr_plot::WorkspacePoint> = pts
        .iter()
        .map(|p| cdpr_plot::WorkspacePoint {
            p: [p.position.x, p.position.y, p.position.z],
            feasible: p.feasible,
            value: if p.feasible { p.tilt.to_degrees() } else { f64::NAN },
        })
        .collect();
    let exits: Vec<[f64; 3]> = robot.exit_points.iter().map(|e| [e.x, e.y, e.z]).collect();
    cdpr_plot::workspace_png(
        png,
        title,
        &plot,
        robot.workspace_min.into(),
        robot.workspace_max.into(),
        &exits,
        "least tilt theta_e (deg)",
    )?;
    Ok(())
}
