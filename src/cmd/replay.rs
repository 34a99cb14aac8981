//! `cdpr replay FILE`: re-runs the core's tick on the recorded commands and feedback, on
//! the recorded clock, and compares with the recorded setpoints and telemetry (see
//! `cdpr_record::replay` for how the tick grouping is reconstructed and its limits).
//!
//! Without `--config` the config attached to the recording is used, so the replay should
//! reproduce the setpoints bit for bit; with another config it shows what would have
//! changed (tensions, theta_e) for the same measured motion. `--out DIR` writes
//! `replay.csv` (one row per tick) and `summary.json`.

use crate::args::parse_floats;
use anyhow::{Context, Result};
use cdpr_model::control::ControllerKind;
use cdpr_model::{Robot, Vector3};
use cdpr_record::replay::{csv_header, csv_row, load, plan, replay};
use cdpr_rt::msgs::Telemetry;
use cdpr_rt::{CoreTick, TickConfig};
use std::io::Write;
use std::path::PathBuf;

use super::core::trajectories_from;

#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The MCAP file.
    pub file: PathBuf,
    /// Robot config. Default: the one attached to the recording.
    #[arg(long, short = 'c', value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The core's loop rate (Hz) during the recording.
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    pub rate: f64,
    /// The core's home x,y,z. Default: the commanded position of the first recorded tick.
    #[arg(long, value_name = "X,Y,Z")]
    pub home: Option<String>,
    /// The core's controller. Default: from the first telemetry (task control: task;
    /// compensation active: kinetostatic; else plain).
    #[arg(long)]
    pub controller: Option<ControllerKind>,
    /// Trajectory directory the core loaded. Default: `configs/trajectories` if it exists.
    #[arg(long, value_name = "DIR")]
    pub trajectories: Option<PathBuf>,
    /// Write `replay.csv` and `summary.json` here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: ReplayArgs) -> Result<()> {
    let rec = cdpr_record::reader::Recording::open(&a.file)
        .with_context(|| format!("reading {}", a.file.display()))?;
    let (robot, config_source) = match &a.config {
        Some(p) => (Robot::load(p)?, p.display().to_string()),
        None => {
            let text = rec
                .config_toml()
                .context("the recording has no robot.toml attachment: give --config")?;
            (
                Robot::from_toml_str(text, "robot.toml (attached)")?,
                "robot.toml (attached)".to_string(),
            )
        }
    };
    if rec.metadata().contains_key(cdpr_record::remote::METADATA_REMOTE) {
        anyhow::bail!(
            "{} was recorded remotely (cdpr record --remote): it has no setpoints or feedback, \
             which replay needs",
            a.file.display()
        );
    }
    let recorded = load(&rec)?;
    let (plans, plan_report) = plan(&recorded);
    anyhow::ensure!(
        !plans.is_empty(),
        "the recording has no telemetry: nothing to replay"
    );
    let first = plans.iter().find_map(|p| p.telemetry);
    let mut cfg = TickConfig::for_robot(&robot, a.rate);
    cfg.home = match &a.home {
        Some(s) => Vector3::from(parse_floats::<3>(s, "--home")?),
        None => first
            .map(|t| Vector3::from(t.commanded_position))
            .context("no telemetry to infer --home from")?,
    };
    // A core in bench mode holds its first tick on the support (home).
    if first.is_some_and(|t| t.has(Telemetry::ON_SUPPORT)) {
        cfg.support = Some(cfg.home);
    }
    cfg.controller = match a.controller {
        Some(c) => c,
        None if first.is_some_and(|t| t.has(Telemetry::TASK_CONTROL)) => ControllerKind::Task,
        None if first.is_some_and(|t| !t.has(Telemetry::COMPENSATION_ACTIVE)) => ControllerKind::Plain,
        None => ControllerKind::Kinetostatic,
    };
    let trajectories = trajectories_from(a.trajectories.as_deref())?;
    let mut tick = CoreTick::with_trajectories(&robot, cfg, trajectories);
    let mut csv = match &a.out {
        Some(d) => {
            std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
            let f = std::fs::File::create(d.join("replay.csv"))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{}", csv_header())?;
            Some(w)
        }
        None => None,
    };
    let mut io_err = None;
    let report = replay(&mut tick, &plans, plan_report, |p, out| {
        if let Some(w) = csv.as_mut() {
            if let Err(e) = writeln!(w, "{}", csv_row(p, out)) {
                io_err.get_or_insert(e);
            }
        }
    });
    if let Some(e) = io_err {
        return Err(e.into());
    }
    if let Some(mut w) = csv.take() {
        w.flush()?;
    }
    if let Some(d) = &a.out {
        std::fs::write(d.join("summary.json"), serde_json::to_string_pretty(&report)?)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let p = &report.plan;
    println!("config:     {config_source}");
    println!(
        "controller: {}{}",
        cfg.controller,
        if a.controller.is_some() {
            ""
        } else {
            " (from the recorded telemetry)"
        }
    );
    println!(
        "ticks:      {} (first telemetry sequence {}, {} telemetry gaps, {} without setpoint{})",
        report.ticks_run,
        or_none(p.first_telemetry_sequence.map(|n| n.to_string())),
        p.telemetry_sequence_gaps,
        p.ticks_without_setpoint,
        if p.truncated_at_restart {
            ", stopped at a core restart"
        } else {
            ""
        }
    );
    println!(
        "commands:   {} ({} placed by telemetry, {} by rejection events, {} inferred, {} dropped); feedback missing on {} ticks",
        p.commands, p.commands_by_telemetry, p.commands_by_event, p.commands_inferred, p.commands_dropped, p.feedback_missing
    );
    println!(
        "setpoints:  {} of {} bit-identical; max |dq| {:.3e} m, max |dq_dot| {:.3e} m/s; presence mismatches {}{}",
        report.setpoints_identical,
        report.setpoints_compared,
        report.max_abs_motor_position_diff,
        report.max_abs_motor_rate_diff,
        report.setpoint_presence_mismatches,
        report
            .first_setpoint_mismatch_ns
            .map_or(String::new(), |t| format!("; first mismatch at now_ns {t}"))
    );
    println!(
        "telemetry:  {} of {} identical (loop statistics excluded); max |dT| {:.3e} N, max |d theta_e| {:.3e} rad, max |d tilt_predicted| {:.3e} rad",
        report.telemetry_identical,
        report.telemetry_compared,
        report.max_abs_tension_diff,
        report.max_abs_theta_e_diff,
        report.max_abs_tilt_predicted_diff
    );
    println!(
        "feasible:   recorded {} ticks, replayed {}; min tension margin recorded {}, replayed {}",
        report.feasible_recorded,
        report.feasible_replayed,
        or_none(report.min_margin_recorded.map(|m| format!("{m:.1} N"))),
        or_none(report.min_margin_replayed.map(|m| format!("{m:.1} N")))
    );
    Ok(())
}

/// A value for people: the value, or "none" (not Rust's `Some(..)`/`None`).
fn or_none(v: Option<String>) -> String {
    v.unwrap_or_else(|| "none".to_string())
}
