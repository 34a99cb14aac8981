//! `cdpr replay`: the recorded session through [`CoreTick::step`] again.
//!
//! The core's tick is a pure function of its state, the injected clock and its inputs, so
//! the same inputs in the same tick grouping give the same outputs bit for bit. A recording
//! does not say directly which inputs each tick saw; this module reconstructs it:
//!
//! - **ticks and clock**: every tick publishes one telemetry sample (and, unless faulted,
//!   one setpoint) stamped with its `now_ns`; the ticks are the distinct timestamps of both,
//!   in order, and `now_ns` is that timestamp (no wall clock anywhere);
//! - **feedback**: the setpoint's `feedback_sequence` (else the telemetry's) names the
//!   feedback the tick held; that recorded sample is handed in (the core hands in its
//!   newest sample every tick too, and ignores a repeat);
//! - **commands**: an accepted command shows as the tick where the telemetry's
//!   `(source_id, command_sequence)` changes to it; a refused one as its
//!   `command_rejected` event (same source and sequence), stamped with the tick's `now_ns`.
//!   A command seen in neither way (two accepted in one tick, for example) goes to the tick
//!   of the next placed command; commands logged before the first tick are dropped (the core
//!   was not subscribed yet). Order within a tick is arrival order at the recorder.
//!
//! Limits: the replay must start at the core's first tick (telemetry sequence 0), or the
//! core's state at the start is unknown; a tick whose telemetry and setpoint were both lost
//! cannot be reconstructed, nor a feedback sample the recorder lost (both are counted);
//! feedback the core refused (invalid, or a drive fault) is not visible in the sequences;
//! `last_compute_ns` is not recorded, so the loop statistics in telemetry (`compute_ns`,
//! `overruns`) are not compared; the `TickConfig` (rate, home, controller, trajectories)
//! must be the one the core ran with.

use std::collections::{BTreeMap, HashMap};

use cdpr_msgs::{DriveFeedback, DriveSetpoint, Event, EventKind, OperatorCommand, Telemetry};
use cdpr_rt::{CoreTick, TickInputs, TickOutputs};
use serde::Serialize;

use crate::ports::Sample;
use crate::reader::Recording;
use crate::topics::decode;
use crate::RecordError;

/// The cdpr streams of a recording, decoded, with their log times.
#[derive(Debug, Clone, Default)]
pub struct Recorded {
    pub commands: Vec<(u64, OperatorCommand)>,
    pub setpoints: Vec<(u64, DriveSetpoint)>,
    pub feedback: Vec<(u64, DriveFeedback)>,
    pub telemetry: Vec<(u64, Telemetry)>,
    pub events: Vec<(u64, Event)>,
    pub undecodable: u64,
}

/// Decodes every cdpr message of `rec` (a cut-short file up to its last whole chunk),
/// streamed from the file: what is held is the decoded messages (the plan needs all of
/// them), not the file's bytes.
pub fn load(rec: &Recording) -> Result<Recorded, RecordError> {
    let mut r = Recorded::default();
    // Everything but the truth: the core never reads it, so a replay of the core has no use
    // for it.
    let streams = cdpr_msgs::Stream::ALL
        .into_iter()
        .filter(|s| *s != cdpr_msgs::Stream::Truth);
    let topics = rec.topics_of(&streams.collect::<Vec<_>>());
    for m in rec.messages(None, &topics)? {
        let m = m?;
        let Some(s) = m.stream else { continue };
        match decode(s, &m.data) {
            Ok(Sample::Command(c)) => r.commands.push((m.log_time, c)),
            Ok(Sample::Setpoint(c)) => r.setpoints.push((m.log_time, c)),
            Ok(Sample::Feedback(c)) => r.feedback.push((m.log_time, c)),
            Ok(Sample::Telemetry(c)) => r.telemetry.push((m.log_time, c)),
            Ok(Sample::Event(c)) => r.events.push((m.log_time, c)),
            Ok(Sample::Truth(_)) => {}
            Err(_) => r.undecodable += 1,
        }
    }
    Ok(r)
}

/// One tick to replay.
#[derive(Debug, Clone)]
pub struct TickPlan {
    pub now_ns: u64,
    pub log_ns: u64,
    pub commands: Vec<OperatorCommand>,
    pub feedback: Option<DriveFeedback>,
    pub setpoint: Option<DriveSetpoint>,
    pub telemetry: Option<Telemetry>,
    /// The core's shutdown at this tick (its `shutdown` events), if any.
    pub shutdown: Option<ShutdownStep>,
}

/// Where a recorded core stopped: the tick that began its controlled stop (the first
/// `safety_changed` event with reason `shutdown`) and its final brake output (the second).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShutdownStep {
    /// [`CoreTick::begin_shutdown`] before this tick.
    Begin,
    /// [`CoreTick::brake`] instead of a step.
    Brake,
}

/// How well the inputs could be reconstructed.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PlanReport {
    pub ticks: usize,
    pub first_telemetry_sequence: Option<u32>,
    /// Missing telemetry sequence numbers (ticks that may be lost entirely).
    pub telemetry_sequence_gaps: u64,
    /// Ticks with a telemetry sample but no setpoint.
    pub ticks_without_setpoint: usize,
    pub commands: usize,
    pub commands_by_telemetry: usize,
    pub commands_by_event: usize,
    pub commands_inferred: usize,
    pub commands_dropped: usize,
    /// Ticks whose feedback sequence names a sample not in the recording.
    pub feedback_missing: usize,
    /// Recording stopped at a core restart (telemetry sequence went back), if it did.
    pub truncated_at_restart: bool,
}

/// Reconstructs the ticks of the first core session in `r`.
pub fn plan(r: &Recorded) -> (Vec<TickPlan>, PlanReport) {
    let mut rep = PlanReport::default();
    // The first core session: telemetry until its sequence goes back.
    let mut tel: Vec<(u64, Telemetry)> = Vec::new();
    for (log, t) in &r.telemetry {
        if let Some((_, last)) = tel.last() {
            let d = t.sequence.wrapping_sub(last.sequence);
            if d == 0 || d > u32::MAX / 2 {
                rep.truncated_at_restart = true;
                break;
            }
            rep.telemetry_sequence_gaps += u64::from(d - 1);
        }
        tel.push((*log, *t));
    }
    rep.first_telemetry_sequence = tel.first().map(|(_, t)| t.sequence);
    let t_end = tel.last().map_or(0, |(_, t)| t.timestamp_ns);
    let t_begin = tel.first().map_or(0, |(_, t)| t.timestamp_ns);
    let mut ticks: BTreeMap<u64, TickPlan> = BTreeMap::new();
    let entry = |ticks: &mut BTreeMap<u64, TickPlan>, now: u64, log: u64| {
        ticks.entry(now).or_insert_with(|| TickPlan {
            now_ns: now,
            log_ns: log,
            commands: Vec::new(),
            feedback: None,
            setpoint: None,
            telemetry: None,
            shutdown: None,
        });
    };
    for (log, t) in &tel {
        entry(&mut ticks, t.timestamp_ns, *log);
        ticks.get_mut(&t.timestamp_ns).expect("just inserted").telemetry = Some(*t);
    }
    for (log, s) in &r.setpoints {
        if tel.is_empty() || s.timestamp_ns < t_begin || s.timestamp_ns > t_end {
            continue;
        }
        entry(&mut ticks, s.timestamp_ns, *log);
        ticks.get_mut(&s.timestamp_ns).expect("just inserted").setpoint = Some(*s);
    }
    let mut plans: Vec<TickPlan> = ticks.into_values().collect();
    rep.ticks = plans.len();
    rep.ticks_without_setpoint = plans.iter().filter(|p| p.setpoint.is_none()).count();

    // Feedback by sequence (several occurrences if the drive restarted).
    let mut fb: HashMap<u32, Vec<(u64, DriveFeedback)>> = HashMap::new();
    for (log, f) in &r.feedback {
        fb.entry(f.sequence).or_default().push((*log, *f));
    }
    for p in &mut plans {
        let seq = p
            .setpoint
            .map(|s| s.feedback_sequence)
            .or(p.telemetry.map(|t| t.feedback_sequence));
        let Some(seq) = seq else { continue };
        match fb.get(&seq) {
            Some(v) => {
                let limit = p.log_ns.saturating_add(100_000_000);
                let pick = v.iter().rev().find(|(l, _)| *l <= limit).unwrap_or(&v[0]);
                p.feedback = Some(pick.1);
            }
            // Sequence 0 with no such sample: the core had no feedback yet.
            None if seq == 0 => {}
            None => rep.feedback_missing += 1,
        }
    }

    // Commands.
    let index_of_now: HashMap<u64, usize> = plans.iter().enumerate().map(|(i, p)| (p.now_ns, i)).collect();
    let mut accepted: HashMap<([u8; 16], u32), usize> = HashMap::new();
    let mut prev: Option<([u8; 16], u32)> = None;
    for (i, p) in plans.iter().enumerate() {
        if let Some(t) = &p.telemetry {
            let key = (t.source_id, t.command_sequence);
            if prev != Some(key) {
                accepted.entry(key).or_insert(i);
            }
            prev = Some(key);
        }
    }
    let shutdowns = r.events.iter().filter(|(_, e)| {
        e.kind == EventKind::SafetyChanged.code() && e.reason == cdpr_msgs::Reason::Shutdown.code()
    });
    for ((_, e), step) in shutdowns.zip([ShutdownStep::Begin, ShutdownStep::Brake]) {
        if let Some(&i) = index_of_now.get(&e.timestamp_ns) {
            plans[i].shutdown = Some(step);
        }
    }
    let mut rejected: HashMap<([u8; 16], u32), Vec<usize>> = HashMap::new();
    for (_, e) in &r.events {
        if e.kind == EventKind::CommandRejected.code() {
            if let Some(&i) = index_of_now.get(&e.timestamp_ns) {
                rejected
                    .entry((e.source_id, e.command_sequence))
                    .or_default()
                    .push(i);
            }
        }
    }
    let first_log = plans.first().map_or(u64::MAX, |p| p.log_ns);
    rep.commands = r.commands.len();
    let mut placed: Vec<Option<usize>> = Vec::with_capacity(r.commands.len());
    for (log, c) in &r.commands {
        let key = (c.source_id, c.sequence);
        let by_event = rejected
            .get_mut(&key)
            .and_then(|v| (!v.is_empty()).then(|| v.remove(0)));
        let slot = if let Some(i) = by_event {
            rep.commands_by_event += 1;
            Some(i)
        } else if let Some(i) = accepted.remove(&key) {
            rep.commands_by_telemetry += 1;
            Some(i)
        } else if *log < first_log {
            rep.commands_dropped += 1;
            Some(usize::MAX)
        } else {
            None
        };
        placed.push(slot);
    }
    // Unplaced: the next placed command's tick; then keep arrival order monotone.
    let mut next = None;
    for s in placed.iter_mut().rev() {
        match s {
            Some(usize::MAX) => {}
            Some(i) => next = Some(*i),
            None => {
                *s = next;
                if next.is_some() {
                    rep.commands_inferred += 1;
                } else {
                    rep.commands_dropped += 1;
                    *s = Some(usize::MAX);
                }
            }
        }
    }
    let mut floor = 0usize;
    for (k, s) in placed.iter().enumerate() {
        let Some(i) = *s else { continue };
        if i == usize::MAX {
            continue;
        }
        let i = i.max(floor);
        floor = i;
        plans[i].commands.push(r.commands[k].1);
    }
    (plans, rep)
}

/// Largest absolute difference of two equal-length slices.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn bits_eq(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Setpoints compared bit for bit.
pub fn setpoint_identical(a: &DriveSetpoint, b: &DriveSetpoint) -> bool {
    a.timestamp_ns == b.timestamp_ns
        && a.sequence == b.sequence
        && a.feedback_sequence == b.feedback_sequence
        && a.flags == b.flags
        && bits_eq(&a.motor_positions, &b.motor_positions)
        && bits_eq(&a.motor_rates, &b.motor_rates)
}

/// Telemetry compared bit for bit, except the loop statistics (`period_ns`, `jitter_ns`,
/// `compute_ns`, `overruns`), which depend on the measured compute time.
pub fn telemetry_identical(a: &Telemetry, b: &Telemetry) -> bool {
    let strip = |t: &Telemetry| {
        let mut t = *t;
        t.period_ns = 0;
        t.jitter_ns = 0;
        t.compute_ns = 0;
        t.overruns = 0;
        t.flags &= !Telemetry::PLAYBACK;
        t
    };
    let (a, b) = (strip(a), strip(b));
    let f = |t: &Telemetry| {
        let mut v = Vec::with_capacity(80);
        v.extend_from_slice(&t.commanded_position);
        v.extend_from_slice(&t.commanded_orientation);
        v.extend_from_slice(&t.estimated_position);
        v.extend_from_slice(&t.estimated_orientation);
        v.extend_from_slice(&[t.theta_e, t.tilt_predicted, t.tilt_measured, t.tension_margin]);
        v.extend_from_slice(&t.tensions);
        v.extend_from_slice(&t.tensions_measured);
        v.extend_from_slice(&t.sphere_rate_desired);
        v.extend_from_slice(&t.sphere_rate_measured);
        v.extend_from_slice(&t.wheel_rates);
        v.extend_from_slice(&t.motor_positions_commanded);
        v.extend_from_slice(&t.motor_rates_commanded);
        v.extend_from_slice(&t.motor_positions_measured);
        v
    };
    a.timestamp_ns == b.timestamp_ns
        && a.sequence == b.sequence
        && a.mode == b.mode
        && a.safety_state == b.safety_state
        && a.reason == b.reason
        && a.flags == b.flags
        && a.command_sequence == b.command_sequence
        && a.feedback_sequence == b.feedback_sequence
        && a.source_id == b.source_id
        && bits_eq(&f(&a), &f(&b))
}

/// The comparison of a replay with the recording.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ReplayReport {
    pub plan: PlanReport,
    pub ticks_run: usize,
    /// Setpoints present in both (recorded and replayed).
    pub setpoints_compared: usize,
    pub setpoints_identical: usize,
    /// Ticks where only one side has a setpoint.
    pub setpoint_presence_mismatches: usize,
    pub max_abs_motor_position_diff: f64,
    pub max_abs_motor_rate_diff: f64,
    pub first_setpoint_mismatch_ns: Option<u64>,
    pub telemetry_compared: usize,
    pub telemetry_identical: usize,
    pub max_abs_tension_diff: f64,
    pub max_abs_theta_e_diff: f64,
    pub max_abs_tilt_predicted_diff: f64,
    pub max_abs_tension_margin_diff: f64,
    pub feasible_recorded: usize,
    pub feasible_replayed: usize,
    pub min_margin_recorded: Option<f64>,
    pub min_margin_replayed: Option<f64>,
    pub events_replayed: usize,
}

/// Runs `tick` (made with the session's config) over `plans`; `each` sees every tick's
/// plan and outputs (e.g. to write a CSV).
pub fn replay(
    tick: &mut CoreTick,
    plans: &[TickPlan],
    plan_report: PlanReport,
    mut each: impl FnMut(&TickPlan, &TickOutputs),
) -> ReplayReport {
    let mut rep = ReplayReport {
        plan: plan_report,
        ..ReplayReport::default()
    };
    let mut out = TickOutputs::default();
    let mut feedback: Option<DriveFeedback> = None;
    let min = |m: &mut Option<f64>, x: f64| *m = Some(m.map_or(x, |v: f64| v.min(x)));
    for p in plans {
        if p.feedback.is_some() {
            feedback = p.feedback;
        }
        let inputs = TickInputs {
            commands: &p.commands,
            feedback: feedback.as_ref(),
            last_compute_ns: 0,
        };
        match p.shutdown {
            Some(ShutdownStep::Brake) => tick.brake(p.now_ns, &mut out),
            Some(ShutdownStep::Begin) => {
                tick.begin_shutdown();
                tick.step(p.now_ns, &inputs, &mut out);
            }
            None => tick.step(p.now_ns, &inputs, &mut out),
        }
        rep.ticks_run += 1;
        rep.events_replayed += out.events().len();
        match (&p.setpoint, out.publish_setpoint) {
            (Some(rec), true) => {
                rep.setpoints_compared += 1;
                if setpoint_identical(rec, &out.setpoint) {
                    rep.setpoints_identical += 1;
                } else if rep.first_setpoint_mismatch_ns.is_none() {
                    rep.first_setpoint_mismatch_ns = Some(p.now_ns);
                }
                rep.max_abs_motor_position_diff = rep
                    .max_abs_motor_position_diff
                    .max(max_diff(&rec.motor_positions, &out.setpoint.motor_positions));
                rep.max_abs_motor_rate_diff = rep
                    .max_abs_motor_rate_diff
                    .max(max_diff(&rec.motor_rates, &out.setpoint.motor_rates));
            }
            (None, false) => {}
            // A recorded setpoint missing only because the recorder lost it is not a
            // mismatch: the telemetry sequence gaps say whether that can be the case.
            (None, true) if p.telemetry.is_none() => {}
            _ => rep.setpoint_presence_mismatches += 1,
        }
        let t = &out.telemetry;
        if t.has(Telemetry::FEASIBLE) {
            rep.feasible_replayed += 1;
        }
        min(&mut rep.min_margin_replayed, t.tension_margin);
        if let Some(rec) = &p.telemetry {
            rep.telemetry_compared += 1;
            if telemetry_identical(rec, t) {
                rep.telemetry_identical += 1;
            }
            if rec.has(Telemetry::FEASIBLE) {
                rep.feasible_recorded += 1;
            }
            min(&mut rep.min_margin_recorded, rec.tension_margin);
            rep.max_abs_tension_diff = rep.max_abs_tension_diff.max(max_diff(&rec.tensions, &t.tensions));
            rep.max_abs_theta_e_diff = rep.max_abs_theta_e_diff.max((rec.theta_e - t.theta_e).abs());
            rep.max_abs_tilt_predicted_diff = rep
                .max_abs_tilt_predicted_diff
                .max((rec.tilt_predicted - t.tilt_predicted).abs());
            rep.max_abs_tension_margin_diff = rep
                .max_abs_tension_margin_diff
                .max((rec.tension_margin - t.tension_margin).abs());
        }
        each(p, &out);
    }
    rep
}

/// The CSV header of [`csv_row`].
pub fn csv_header() -> String {
    let mut h = vec![
        "now_ns".to_string(),
        "recorded_theta_e".into(),
        "replayed_theta_e".into(),
        "recorded_tilt_predicted".into(),
        "replayed_tilt_predicted".into(),
        "recorded_tension_margin".into(),
        "replayed_tension_margin".into(),
        "replayed_feasible".into(),
    ];
    for i in 0..8 {
        h.push(format!("recorded_tension_{i}"));
    }
    for i in 0..8 {
        h.push(format!("replayed_tension_{i}"));
    }
    for i in 0..8 {
        h.push(format!("motor_position_diff_{i}"));
    }
    h.join(",")
}

/// One CSV row per tick: recorded vs replayed tilt, margin, tensions, and the setpoint's
/// motor position difference (replayed − recorded; empty without both).
pub fn csv_row(p: &TickPlan, out: &TickOutputs) -> String {
    let t = &out.telemetry;
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
    let rec = p.telemetry.as_ref();
    let mut v = vec![
        p.now_ns.to_string(),
        opt(rec.map(|r| r.theta_e)),
        t.theta_e.to_string(),
        opt(rec.map(|r| r.tilt_predicted)),
        t.tilt_predicted.to_string(),
        opt(rec.map(|r| r.tension_margin)),
        t.tension_margin.to_string(),
        t.has(Telemetry::FEASIBLE).to_string(),
    ];
    for i in 0..8 {
        v.push(opt(rec.map(|r| r.tensions[i])));
    }
    for i in 0..8 {
        v.push(t.tensions[i].to_string());
    }
    for i in 0..8 {
        v.push(opt(p
            .setpoint
            .filter(|_| out.publish_setpoint)
            .map(|s| out.setpoint.motor_positions[i] - s.motor_positions[i])));
    }
    v.join(",")
}
