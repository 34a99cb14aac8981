//! `cdpr arrange`: the cable arrangement with the largest static workspace.

use crate::args::{parse_counts, ConfigArg};
use anyhow::{bail, Context, Result};
use cdpr_model::arrange::{Enumeration, SingleSet};
use cdpr_model::search::{search, SearchOptions};
use cdpr_model::tension::{Method, Mode};
use cdpr_model::workspace::{evaluate, Grid};
use cdpr_model::{Matrix3, Robot, Vector3};
use serde_json::json;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(clap::Args, Debug)]
pub struct ArrangeArgs {
    #[command(flatten)]
    pub config: ConfigArg,
    /// Single-cable anchor candidates: `reduced` {R1, R6, R11} (120,960 arrangements) or
    /// `full` (all nine non-loop points, 1,451,520).
    #[arg(long, default_value = "reduced")]
    pub set: SingleSet,
    /// Grid intervals `n_x,n_y,n_z`.
    #[arg(long, value_name = "NX,NY,NZ", default_value = "10,10,10")]
    pub grid: String,
    /// Workspace mode used to rank arrangements.
    #[arg(long, default_value = "plate")]
    pub mode: Mode,
    /// How many of the best arrangements to print.
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Evaluate every point of every arrangement (no early exit): slower, same answer.
    #[arg(long)]
    pub no_prune: bool,
    /// Folder for results.json, best-arrangement.png and best-workspace.png.
    #[arg(long, value_name = "DIR", default_value = "out/arrange")]
    pub out: PathBuf,
    /// Write a copy of the config using the best arrangement to this file.
    #[arg(long, value_name = "FILE")]
    pub write_config: Option<PathBuf>,
    /// Print the results as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ArrangeArgs) -> Result<()> {
    let (robot, text) = a.config.load_with_text()?;
    let n = parse_counts::<3>(&a.grid, "--grid")?;
    if a.top == 0 {
        bail!("--top: must be at least 1");
    }
    if let Some(t) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t.max(1))
            .build_global()
            .context("--threads")?;
    }
    let e = Enumeration::new(&robot, a.set);
    let opts = SearchOptions {
        grid: Grid::of(&robot, n),
        orientation: Matrix3::identity(),
        mode: a.mode,
        m_ext: Vector3::zeros(),
        top_k: a.top,
        prune: !a.no_prune,
    };
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        ctrlc::set_handler(move || c.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    tracing::info!(arrangements = e.len(), points = opts.grid.len(), "searching");
    let bar = crate::cmd::progress::bar(e.len() as u64, "arrangements");
    let start = std::time::Instant::now();
    let res = search(&robot, &e, 0..e.len(), &opts, &|k| bar.inc(k), &cancel);
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let Some(best) = res.top.first().copied() else {
        bail!("no arrangement was evaluated (cancelled at once?)");
    };
    let best_robot = robot
        .with_arrangement(e.arrangement(best.id))
        .map_err(|(f, r)| anyhow::anyhow!("{f}: {r}"))?;

    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let arr_png = a.out.join("best-arrangement.png");
    plot_arrangement(
        &best_robot,
        &arr_png,
        &format!(
            "{}: best arrangement (id {}), R_S = {:.1} %",
            robot.name,
            best.id,
            100.0 * best.ratio
        ),
    )?;
    let mut pts = Vec::new();
    let s = evaluate(
        &best_robot,
        &opts.grid,
        &opts.orientation,
        opts.mode,
        Method::MinNorm,
        &opts.m_ext,
        |p| pts.push(*p),
    );
    let ws_png = a.out.join("best-workspace.png");
    crate::cmd::workspace::plot(
        &best_robot,
        &ws_png,
        &format!(
            "{}: workspace of the best arrangement, {} mode",
            robot.name, a.mode
        ),
        &pts,
    )?;
    let current = e.id_of(&robot.arrangement);
    let current_ns =
        cdpr_model::workspace::count_feasible(&robot, &opts.grid, &opts.orientation, opts.mode, &opts.m_ext);

    let describe = |id: usize| {
        let r = e.arrangement(id);
        (0..8)
            .map(|i| format!("A{}-R{}", r.exit[i] + 1, r.anchor[i] + 1))
            .collect::<Vec<_>>()
    };
    let doc = json!({
        "robot": robot.name,
        "set": format!("{:?}", a.set).to_lowercase(),
        "arrangements": e.len(),
        "examined": res.examined,
        "pruned": res.pruned,
        "point_tests": res.point_tests,
        "cancelled": res.cancelled,
        "grid": n,
        "points": opts.grid.len(),
        "mode": a.mode.as_str(),
        "seconds": secs,
        "top": res.top.iter().map(|r| json!({"id": r.id, "n_s": r.feasible, "r_s": r.ratio, "cables": describe(r.id)})).collect::<Vec<_>>(),
        "current": {"id": current, "n_s": current_ns, "r_s": current_ns as f64 / opts.grid.len() as f64},
        "best_margin_min": if s.feasible > 0 { json!(s.margin_min) } else { json!(null) },
    });
    std::fs::write(a.out.join("results.json"), serde_json::to_string_pretty(&doc)?)?;
    if let Some(path) = &a.write_config {
        let note = vec![
            format!(
                "Arrangement found by `cdpr arrange --set {} --grid {} --mode {}`:",
                doc["set"].as_str().unwrap_or(""),
                a.grid,
                a.mode
            ),
            format!(
                "id {} of {}, N_S = {} of {} points, R_S = {:.2} %.",
                best.id,
                e.len(),
                best.feasible,
                opts.grid.len(),
                100.0 * best.ratio
            ),
        ];
        let out = cdpr_model::rewrite::rewrite_arrangement(&text, &best_robot, &note);
        Robot::from_toml_str(&out, &path.display().to_string())
            .context("the rewritten config does not validate")?;
        std::fs::write(path, out).with_context(|| format!("writing {}", path.display()))?;
    }

    if a.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    if res.cancelled {
        println!(
            "interrupted: best of the {} arrangements examined so far",
            res.examined
        );
    }
    println!(
        "{} arrangements ({:?} set), {} points each, {} mode: {:.1} s ({} examined, {} stopped early, {} point tests)",
        e.len(), a.set, opts.grid.len(), a.mode, secs, res.examined, res.pruned, res.point_tests
    );
    println!("rank      id    N_S     R_S   cables (exit-anchor, cable 1..8)");
    for (k, r) in res.top.iter().enumerate() {
        println!(
            "{:>4} {:>7} {:>6} {:>6.2} %  {}",
            k + 1,
            r.id,
            r.feasible,
            100.0 * r.ratio,
            describe(r.id).join(" ")
        );
    }
    println!(
        "config's own arrangement: N_S = {current_ns}, R_S = {:.2} %",
        100.0 * current_ns as f64 / opts.grid.len() as f64
    );
    println!(
        "wrote {}, {}, {}",
        a.out.join("results.json").display(),
        arr_png.display(),
        ws_png.display()
    );
    if let Some(p) = &a.write_config {
        println!("wrote {} with the best arrangement", p.display());
    }
    Ok(())
}

fn plot_arrangement(robot: &Robot, png: &std::path::Path, title: &str) -> Result<()> {
    let cand: Vec<[f64; 3]> = robot.anchor_candidates.iter().map(|p| [p.x, p.y, p.z]).collect();
    let exits: Vec<[f64; 3]> = robot.exit_points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let centre = (robot.workspace_min + robot.workspace_max) / 2.0;
    cdpr_plot::arrangement_png(
        png,
        title,
        &cand,
        &robot.loop_points,
        &exits,
        &robot.arrangement.exit,
        &robot.arrangement.anchor,
        &robot.loops,
        centre.into(),
    )?;
    Ok(())
}
