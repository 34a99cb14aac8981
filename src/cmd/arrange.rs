//! `cdpr arrange`: the cable arrangement with the largest static workspace (the paper's,
//! at fixed orientation) or the largest equilibrium workspace (orientation free, stable,
//! tilt bounded), optionally repeated for plates with the anchor points spread wider.

use crate::args::{parse_counts, ConfigArg};
use anyhow::{bail, Context, Result};
use cdpr_design::arrange::refine::Climb;
use cdpr_design::arrange::search::{all_ids, strided_ids, Objective, SearchOptions};
use cdpr_design::arrange::{Enumeration, SingleSet};
use cdpr_design::study::{describe, ArrangeReport, Points, Score, Study, StudyHeader};
use cdpr_design::workspace::Grid;
use cdpr_model::tension::Mode;
use cdpr_model::{Matrix3, Robot, Vector3};
use std::path::{Path, PathBuf};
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
    /// What to rank by: `workspace` (the paper's static workspace at R = I, in `--mode`) or
    /// `equilibrium` (points with a stable equilibrium in bounds, orientation free, least
    /// tilt at most `--max-tilt`; as `cdpr workspace --mode equilibrium`).
    #[arg(long, default_value = "workspace")]
    pub objective: ObjectiveArg,
    /// Workspace mode used to rank arrangements (`--objective workspace`; default `plate`).
    #[arg(long)]
    pub mode: Option<Mode>,
    /// `--objective equilibrium`: the largest least tilt theta_e (DEGREES) a point may need.
    /// Default 180 (no bound).
    #[arg(long, value_name = "DEG")]
    pub max_tilt: Option<f64>,
    /// Repeat the study for plates whose candidate anchor points R1..R15 are scaled radially
    /// (x and y in F1, z kept) by each factor, e.g. `0.75,1,1.5,2`, and compare.
    #[arg(long, value_name = "S1,S2,...")]
    pub plate_scale: Option<String>,
    /// Evaluate only N arrangements spread evenly over the enumeration (id = j * len / N):
    /// a fixed subset, to time or preview a long search.
    #[arg(long, value_name = "N")]
    pub sample: Option<usize>,
    /// Then climb from each of the best N arrangements found, and from the config's own:
    /// steepest ascent over one-cable moves (swap two cables' anchors, or move a single
    /// cable to an unused candidate) until no move improves. Ends at local optima, not a
    /// proven global one; worth it after `--sample`. Ctrl-C stops it, keeping the best so far.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub refine: usize,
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

impl ArrangeArgs {
    /// `--max-tilt` as given (degrees), 180 when absent.
    pub(crate) fn max_tilt_deg(&self) -> f64 {
        self.max_tilt.unwrap_or(180.0)
    }

    /// `--mode`, `plate` when absent.
    pub(crate) fn mode(&self) -> Mode {
        self.mode.unwrap_or(Mode::Plate)
    }
}

/// `--objective`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectiveArg {
    Workspace,
    Equilibrium,
}

impl std::str::FromStr for ObjectiveArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "workspace" => Ok(Self::Workspace),
            "equilibrium" => Ok(Self::Equilibrium),
            _ => Err(format!(
                "unknown objective `{s}` (expected `workspace` or `equilibrium`)"
            )),
        }
    }
}

impl ObjectiveArg {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            Self::Workspace => "workspace",
            Self::Equilibrium => "equilibrium",
        }
    }
}

/// Parses `--plate-scale`: comma-separated positive numbers.
fn parse_scales(s: &str) -> Result<Vec<f64>> {
    let mut out = Vec::new();
    for p in s.split(',').map(str::trim) {
        let v: f64 = p
            .parse()
            .with_context(|| format!("--plate-scale: `{p}` is not a number"))?;
        if !(v.is_finite() && v > 0.0) {
            bail!("--plate-scale: every factor must be a positive number, got `{p}`");
        }
        out.push(v);
    }
    Ok(out)
}

/// The study as `cdpr arrange` runs it: with a progress bar and a log line.
pub(crate) fn study(
    robot: &Robot,
    e: &Enumeration,
    ids: &[usize],
    opts: &SearchOptions,
    cancel: &AtomicBool,
    label: &str,
    refine: usize,
) -> Result<Study> {
    tracing::info!(
        arrangements = ids.len(),
        points = opts.grid.len(),
        label,
        "searching"
    );
    let bar = crate::cmd::progress::bar(ids.len() as u64, "arrangements");
    let st = cdpr_design::study::study(robot, e, ids, opts, cancel, refine, &|k| bar.inc(k));
    bar.finish_and_clear();
    Ok(st?)
}

pub fn run(a: ArrangeArgs) -> Result<()> {
    let (robot, text) = a.config.load_with_text()?;
    let n = parse_counts::<3>(&a.grid, "--grid")?;
    if a.top == 0 {
        bail!("--top: must be at least 1");
    }
    let objective = match (a.objective, a.max_tilt) {
        (ObjectiveArg::Workspace, Some(_)) => {
            bail!("--max-tilt: only with --objective equilibrium (the workspace objective fixes R = I)")
        }
        (ObjectiveArg::Workspace, None) => Objective::Workspace,
        (ObjectiveArg::Equilibrium, _) if a.mode.is_some() => {
            bail!("--mode: only with --objective workspace (the equilibrium objective leaves the orientation free)")
        }
        (ObjectiveArg::Equilibrium, _) => {
            let t = a.max_tilt_deg();
            if !(t.is_finite() && t > 0.0 && t <= 180.0) {
                bail!("--max-tilt: must be a number of degrees in (0, 180], got {t}");
            }
            Objective::Equilibrium {
                max_tilt: t.to_radians(),
            }
        }
    };
    let scales = a.plate_scale.as_deref().map(parse_scales).transpose()?;
    if scales.is_some() && a.write_config.is_some() {
        bail!("--write-config: not with --plate-scale (which of the plates would it write?)");
    }
    if a.sample == Some(0) {
        bail!("--sample: must be at least 1");
    }
    if let Some(t) = a.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t.max(1))
            .build_global()
            .context("--threads")?;
    }
    let e = Enumeration::new(&robot, a.set);
    let ids = match a.sample {
        Some(k) => strided_ids(e.len(), k),
        None => all_ids(e.len()),
    };
    let opts = SearchOptions {
        grid: Grid::of(&robot, n),
        orientation: Matrix3::identity(),
        mode: a.mode(),
        m_ext: Vector3::zeros(),
        objective,
        top_k: a.top,
        prune: !a.no_prune,
    };
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = cancel.clone();
        ctrlc::set_handler(move || c.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    match scales {
        Some(s) => crate::cmd::arrange_scales::run_scales(&a, &robot, &e, &ids, &opts, &s, &cancel),
        None => run_one(&a, &robot, &text, &e, &ids, &opts, &cancel),
    }
}

/// What the objective is called in titles and tables.
pub(crate) fn objective_label(a: &ArrangeArgs, opts: &SearchOptions) -> String {
    match opts.objective {
        Objective::Workspace => format!("static workspace, {} mode, R = I", a.mode()),
        Objective::Equilibrium { .. } => {
            format!("equilibrium workspace, stable, tilt <= {} deg", a.max_tilt_deg())
        }
    }
}

/// The head of `results.json`: what was studied.
pub(crate) fn header(
    a: &ArrangeArgs,
    robot: &Robot,
    e: &Enumeration,
    ids: &[usize],
    opts: &SearchOptions,
) -> StudyHeader {
    StudyHeader::new(robot, a.set, e, ids.len(), opts, a.mode(), a.max_tilt_deg())
}

fn plot_workspace(robot: &Robot, png: &Path, title: &str, s: &Score) -> Result<()> {
    match &s.points {
        Points::Workspace(p) => crate::cmd::workspace::plot(robot, png, title, p),
        Points::Equilibrium(p) => crate::cmd::equilibrium_ws::plot(robot, png, title, p),
    }
}

fn run_one(
    a: &ArrangeArgs,
    robot: &Robot,
    text: &str,
    e: &Enumeration,
    ids: &[usize],
    opts: &SearchOptions,
    cancel: &AtomicBool,
) -> Result<()> {
    let st = study(robot, e, ids, opts, cancel, "", a.refine)?;
    let (best, res) = (st.best, &st.res);
    let what = objective_label(a, opts);
    let arr_png = a.out.join("best-arrangement.png");
    plot_arrangement(
        &st.best_robot,
        &arr_png,
        &format!(
            "{}: best arrangement (id {}), {}: R_S = {:.1} %",
            robot.name,
            best.id,
            what,
            100.0 * best.ratio
        ),
    )?;
    let ws_png = a.out.join("best-workspace.png");
    plot_workspace(
        &st.best_robot,
        &ws_png,
        &format!("{}: best arrangement, {what}", robot.name),
        &st.best_score,
    )?;
    let doc = ArrangeReport::new(header(a, robot, e, ids, opts), robot, e, &st);
    std::fs::write(a.out.join("results.json"), serde_json::to_string_pretty(&doc)?)?;
    if let Some(path) = &a.write_config {
        let note = vec![
            format!(
                "Arrangement found by `cdpr arrange --set {} --grid {} --objective {}{}{}{}`:",
                doc.header.set,
                a.grid,
                a.objective.as_str(),
                match opts.objective {
                    Objective::Workspace => format!(" --mode {}", a.mode()),
                    Objective::Equilibrium { .. } => format!(" --max-tilt {}", a.max_tilt_deg()),
                },
                a.sample.map_or(String::new(), |n| format!(" --sample {n}")),
                if a.refine > 0 {
                    format!(" --refine {}", a.refine)
                } else {
                    String::new()
                }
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
        let out = cdpr_design::arrange::rewrite::rewrite_arrangement(text, &st.best_robot, &note);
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
        "{} of {} arrangements ({:?} set), {} points each, {what}: {:.1} s ({} examined, {} stopped early, {} point tests)",
        ids.len(), e.len(), a.set, opts.grid.len(), st.secs, res.examined, res.pruned, res.point_tests
    );
    println!("rank      id    N_S     R_S   cables (exit-anchor, cable 1..8)");
    for (k, r) in res.top.iter().enumerate() {
        println!(
            "{:>4} {:>7} {:>6} {:>6.2} %  {}",
            k + 1,
            r.id,
            r.feasible,
            100.0 * r.ratio,
            describe(e, r.id).join(" ")
        );
    }
    if !st.climbs.is_empty() {
        for l in climbs_text(&st.climbs, st.refine_secs) {
            println!("{l}");
        }
    }
    println!("best arrangement (id {}): {}", best.id, st.best_score.brief());
    println!("config's own arrangement:  {}", st.current.brief());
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

pub(crate) fn plot_arrangement(robot: &Robot, png: &Path, title: &str) -> Result<()> {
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

/// One line per climb, for people.
pub(crate) fn climbs_text(climbs: &[Climb], secs: f64) -> Vec<String> {
    let mut out = vec![format!(
        "local search from {} starts ({secs:.1} s; one cable move at a time, each end a local optimum, not proven global):",
        climbs.len()
    )];
    for (k, c) in climbs.iter().enumerate() {
        out.push(format!(
            "  {:>2}: id {:>6} N_S {:>5} -> id {:>6} N_S {:>5}  ({} moves, {} rounds, {} neighbours examined{})",
            k + 1,
            c.start.id,
            c.start.feasible,
            c.best.id,
            c.best.feasible,
            c.path.len(),
            c.rounds,
            c.examined,
            if c.cancelled {
                ", interrupted"
            } else if c.local_optimum {
                ""
            } else {
                ", out of rounds"
            }
        ));
    }
    out
}
