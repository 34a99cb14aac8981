//! `/diagnostics` (diagnostic_msgs/DiagnosticArray), once a second from its own thread, so
//! that it keeps coming when telemetry stops: a lost core is exactly what it must report.
//!
//! Three statuses, named `cdpr <robot>: …` as rqt_robot_monitor groups them:
//!
//! - `control loop`: rate, jitter, compute time, overruns (warn past 10 % jitter of the
//!   period, error when no telemetry arrives);
//! - `safety`: the core's safety state and reason (ok, warn while stopping, error in
//!   e-stop or fault);
//! - `bridge link`: the core link (live / waiting / lost), the holder of control, the
//!   bridge's counters.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use cdpr_json::{CoreLink, StatusReply};
use cdpr_msgs::{SafetyState, Telemetry};
use cdpr_zenoh::hub::Hub;

use crate::cdr::CdrWriter;
use crate::msgs::{diagnostic_array, Level, Stamp, Status};
use crate::node::{Ros2Sink, StopFlag, DIAGNOSTICS_PERIOD};

/// The statuses of one report (pure: tested without a session).
pub fn statuses(robot: &str, status: &StatusReply, latest: Option<&Telemetry>) -> Vec<Status> {
    let name = |what: &str| format!("cdpr {robot}: {what}");
    let hw = format!("cdpr/{robot}");
    let live = status.core == CoreLink::Live;
    let mut out = Vec::with_capacity(3);

    out.push(match latest.filter(|_| live) {
        Some(t) => {
            let period_s = t.period_ns as f64 * 1e-9;
            let rate = if period_s > 0.0 { 1.0 / period_s } else { 0.0 };
            let jitter_us = t.jitter_ns as f64 * 1e-3;
            let level = if t.period_ns > 0 && t.jitter_ns * 10 > t.period_ns {
                Level::Warn
            } else {
                Level::Ok
            };
            Status {
                level,
                name: name("control loop"),
                message: format!("{rate:.1} Hz, jitter {jitter_us:.1} µs"),
                hardware_id: hw.clone(),
                values: vec![
                    ("rate_hz", format!("{rate:.3}")),
                    ("jitter_us", format!("{jitter_us:.3}")),
                    ("compute_us", format!("{:.3}", t.compute_ns as f64 * 1e-3)),
                    ("overruns", t.overruns.to_string()),
                ],
            }
        }
        None => Status {
            level: Level::Error,
            name: name("control loop"),
            message: format!("no telemetry: core {}", status.core.as_str()),
            hardware_id: hw.clone(),
            values: vec![],
        },
    });

    let safety = status.safety_state.clone().unwrap_or_else(|| "unknown".into());
    let reason = status.reason.clone().unwrap_or_else(|| "none".into());
    let level = match latest
        .filter(|_| live)
        .and_then(|t| SafetyState::from_code(t.safety_state).ok())
    {
        Some(SafetyState::Ok) => Level::Ok,
        Some(SafetyState::Stopping | SafetyState::Stopped) => Level::Warn,
        Some(_) => Level::Error,
        None => Level::Stale,
    };
    out.push(Status {
        level,
        name: name("safety"),
        message: format!("{safety} ({reason})"),
        hardware_id: hw.clone(),
        values: vec![("state", safety), ("reason", reason)],
    });

    let c = &status.counters;
    out.push(Status {
        level: if live { Level::Ok } else { Level::Error },
        name: name("bridge link"),
        message: format!(
            "core {}, control: {}",
            status.core.as_str(),
            status.holder.as_deref().unwrap_or("nobody")
        ),
        hardware_id: hw,
        values: vec![
            ("core", status.core.as_str().into()),
            ("holder", status.holder.clone().unwrap_or_default()),
            ("commands_forwarded", c.commands_forwarded.to_string()),
            ("commands_rejected", c.commands_rejected.to_string()),
            ("invalid_payloads", c.invalid_payloads.to_string()),
        ],
    });
    out
}

/// The thread; stops when dropped.
#[derive(Debug)]
pub struct Thread(#[allow(dead_code)] StopFlag);

impl Thread {
    pub(crate) fn start(hub: Arc<Hub>, sink: Arc<Ros2Sink>, robot: &str) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let robot = robot.to_string();
        let handle = std::thread::Builder::new()
            .name("cdpr-ros2-diag".into())
            .spawn(move || {
                let mut w = CdrWriter::new();
                let mut next = Instant::now();
                while !flag.load(Ordering::Relaxed) {
                    if Instant::now() >= next {
                        next += DIAGNOSTICS_PERIOD;
                        let s = statuses(&robot, &hub.status(), sink.latest().as_ref());
                        diagnostic_array(&mut w, Stamp::from_unix_ns(crate::node::unix_ns()), &s);
                        sink.put_diagnostics(w.bytes());
                    }
                    // Short sleeps, so that dropping the node does not wait a whole period.
                    std::thread::sleep(std::time::Duration::from_millis(50));
                }
            })?;
        Ok(Self(StopFlag(stop, Some(handle))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(core: CoreLink) -> StatusReply {
        StatusReply {
            robot: "creator".into(),
            bridge_version: "0".into(),
            core,
            safety_state: Some("ok".into()),
            reason: Some("none".into()),
            holder: None,
            lease_remaining_s: None,
            telemetry_age_s: None,
            playback: false,
            counters: Default::default(),
        }
    }

    #[test]
    fn a_lost_core_is_an_error_and_a_live_one_reports_its_loop() {
        let lost = statuses("creator", &status(CoreLink::Lost), None);
        assert_eq!(lost.len(), 3);
        assert_eq!(lost[0].level, Level::Error);
        assert!(lost[0].message.contains("lost"), "{}", lost[0].message);
        assert_eq!(lost[2].level, Level::Error);

        let t = Telemetry {
            period_ns: 1_000_000,
            jitter_ns: 50_000,
            overruns: 2,
            safety_state: SafetyState::Ok.code(),
            ..Telemetry::default()
        };
        let live = statuses("creator", &status(CoreLink::Live), Some(&t));
        assert_eq!(live[0].level, Level::Ok);
        assert!(live[0].message.starts_with("1000.0 Hz"), "{}", live[0].message);
        assert!(live[0].values.contains(&("overruns", "2".into())));
        assert_eq!(live[1].level, Level::Ok, "safety ok");
        let jittery = Telemetry {
            jitter_ns: 200_000,
            ..t
        };
        assert_eq!(
            statuses("creator", &status(CoreLink::Live), Some(&jittery))[0].level,
            Level::Warn
        );
    }
}
