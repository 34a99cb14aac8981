//! The bridge loop: the one thread that owns the iceoryx2 ports. Each cycle it reads the
//! core's telemetry, truth and events, lets the hub update the core link and the lease and
//! hand over the queued commands, forwards those to the core, and offers the telemetry and
//! events to the egress. Then it sleeps until the next cycle or the next queued command.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::time::Duration;

use cdpr_json::BridgeCounters;
use cdpr_msgs::{DriveFeedback, OperatorCommand, Telemetry, Truth};
use cdpr_rt::ipc::{ClientPorts, FeedbackPort, IpcNode, TruthPort};

use super::BridgeError;
use crate::hub::Hub;

/// Runs until `stop` is set or iceoryx2 reports SIGINT/SIGTERM; returns the counters.
pub(super) fn run(
    hub: &Hub,
    node: &IpcNode,
    (ports, truth, feedback): (&ClientPorts, &TruthPort, &FeedbackPort),
    kicked: &Receiver<()>,
    cycle: Duration,
    stop: &AtomicBool,
) -> Result<BridgeCounters, BridgeError> {
    let mut latest: Option<Telemetry> = None;
    let mut outgoing: Vec<OperatorCommand> = Vec::with_capacity(64);
    let mut newest_truth: Option<Truth> = None;
    let mut newest_feedback: Option<DriveFeedback> = None;
    let mut events = Vec::new();
    loop {
        let now = hub.now_ns();
        let fresh = ports.receive_telemetry(&mut latest)?;
        while let Some(t) = truth.receive()? {
            newest_truth = Some(t);
        }
        feedback.receive_newest(&mut newest_feedback)?;
        while let Some(e) = ports.receive_event()? {
            events.push(e);
        }
        let fresh_sample = latest.as_ref().filter(|_| fresh);
        let news = hub.cycle(now, fresh_sample, &mut outgoing);
        if let Some((was, link)) = news.core_change {
            hub.publish_core(was, link, news.timeout);
        }
        if let Some(holder) = news.must_renew {
            hub.publish_must_renew(holder);
        }
        for c in outgoing.drain(..) {
            ports.send_command(&c)?;
        }
        if let Some(l) = &news.lost {
            hub.publish_lost(l);
        }
        for e in events.drain(..) {
            hub.egress().forward(&e);
        }
        if let Some(t) = fresh_sample {
            if hub.egress().offer_telemetry(now, t, &mut newest_truth) {
                hub.egress().offer_feedback(&mut newest_feedback);
            }
        }
        // Sleep until the next cycle or the next command, whichever is first; then ask
        // iceoryx2 (without waiting) whether SIGINT/SIGTERM arrived.
        let _ = kicked.recv_timeout(cycle);
        if stop.load(Ordering::Relaxed) || !cdpr_rt::ipc::wait(node, Duration::ZERO) {
            break;
        }
    }
    Ok(hub.counters())
}
