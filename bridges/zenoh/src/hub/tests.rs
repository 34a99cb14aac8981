//! The hub with a recording sink in place of Zenoh: what a front-end gets back and what
//! every front-end sees announced.

use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;

use cdpr_json::{CommandKind, ControlAction};
use cdpr_msgs::{CommandMode, EventKind, Reason};

use super::*;
use crate::arbiter::LeaseLimits;
use crate::command::CommandBody;
use crate::egress::{Announcement, Sink};
use crate::frontend::json::decode_command;
use crate::ingress::Refusal;

#[derive(Default)]
struct Recorder {
    events: Mutex<Vec<Announcement>>,
    telemetry: Mutex<usize>,
}

impl Sink for Recorder {
    fn telemetry(&self, _: &Telemetry, _: Option<&cdpr_msgs::Truth>) {
        *self.telemetry.lock().unwrap() += 1;
    }
    fn event(&self, a: &Announcement) {
        self.events.lock().unwrap().push(a.clone());
    }
}

impl Recorder {
    fn take(&self) -> Vec<Announcement> {
        std::mem::take(&mut *self.events.lock().unwrap())
    }
}

fn id(s: &str) -> SourceId {
    SourceId::parse(s).unwrap()
}

/// A hub whose core is live (one telemetry sample seen), `alice` present.
fn hub() -> (Hub, Arc<Recorder>, Receiver<()>) {
    let robot = Robot::default_robot();
    let tick = cdpr_rt::TickConfig::for_robot(&robot, 1000.0);
    let info = RobotInfo {
        name: "test".into(),
        robot,
        toml: String::new(),
        limits: tick.command_limits,
        min_margin: tick.safety.min_margin,
        trajectories: vec![cdpr_json::TrajectoryInfo {
            name: "trajectory2".into(),
            duration_s: 12.0,
        }],
    };
    let rec = Arc::new(Recorder::default());
    let egress = Egress::new(vec![rec.clone() as Arc<dyn Sink>], 100.0);
    let (kick, kicked) = sync_channel(1);
    let ingress = Ingress::new(tick.command_limits, LeaseLimits::default(), 0);
    let hub = Hub::new(info, ingress, egress, kick, Duration::from_secs(3600));
    let mut out = Vec::new();
    let news = hub.cycle(0, Some(&Telemetry::default()), &mut out);
    assert_eq!(news.core_change, Some((CoreLink::Waiting, CoreLink::Live)));
    hub.operator_present(id("alice"));
    (hub, rec, kicked)
}

fn acquire(hub: &Hub, who: &str) -> ControlToken {
    let call = ControlCall {
        operator: id(who),
        action: ControlAction::Acquire,
        lease_s: None,
    };
    let reply = hub.control(&call, None, |_| {});
    assert!(reply.granted, "{reply:?}");
    ControlToken::parse(reply.token.unwrap().as_bytes()).unwrap()
}

fn velocity(who: &str) -> Command {
    let body = CommandBody::Velocity {
        linear: [0.1, 0.0, 0.0],
        angular: [0.0; 3],
        sphere: [0.0; 3],
    };
    Command::new(id(who), Some(9), body)
}

#[test]
fn a_refusal_is_returned_and_announced_with_its_source() {
    let (hub, rec, kicked) = hub();
    let r = hub.submit(Ok(velocity("alice")), None).unwrap_err();
    assert_eq!(r.reason(), Reason::RejectedNotInControl);
    assert!(matches!(r.refusal, Refusal::NotInControl(_)));
    assert!(
        kicked.try_recv().is_err(),
        "nothing queued, the loop is not woken"
    );
    let [e] = rec.take().try_into().unwrap();
    assert_eq!(e.event.kind, EventKind::CommandRejected.code());
    assert_eq!(e.event.source_id, id("alice").to_bytes());
    assert_eq!(e.event.command_sequence, 9);
    assert_eq!(e.event.sequence, 1);
    assert_eq!(e.field.as_deref(), Some("operator"));
    assert_eq!(e.message, Some(r.message()));
}

#[test]
fn an_accepted_command_wakes_the_loop_and_is_forwarded() {
    let (hub, rec, kicked) = hub();
    let t = acquire(&hub, "alice");
    let granted = rec.take();
    assert_eq!(granted.len(), 1);
    assert_eq!(granted[0].message.as_deref(), Some("`alice`: acquire granted"));
    assert_eq!(hub.submit(Ok(velocity("alice")), Some(&t)), Ok(Accepted::Queued));
    assert!(kicked.try_recv().is_ok());
    let mut out = Vec::new();
    let news = hub.cycle(1, None, &mut out);
    assert!(news.lost.is_none() && news.core_change.is_none());
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].source(), Some("alice"));
    assert!(rec.take().is_empty());
    assert_eq!(hub.status().holder.as_deref(), Some("alice"));
    assert_eq!(hub.counters().commands_forwarded, 1);
}

#[test]
fn an_undecodable_estop_is_obeyed_and_announced() {
    let (hub, rec, _kicked) = hub();
    let a = hub
        .submit(decode_command(CommandKind::Estop, b"stop"), None)
        .unwrap();
    assert!(matches!(a, Accepted::EstopDespite(_)));
    let [e] = rec.take().try_into().unwrap();
    assert_eq!(e.event.kind, EventKind::EstopLatched.code());
    assert_eq!(e.event.source_id, SourceId::BRIDGE.to_bytes());
    assert!(e.message.unwrap().starts_with("e-stop obeyed although"));
    let mut out = Vec::new();
    hub.cycle(1, None, &mut out);
    assert_eq!(out[0].mode(), Ok(CommandMode::Estop));
}

#[test]
fn the_control_reply_goes_out_before_the_announcements() {
    let (hub, rec, _kicked) = hub();
    acquire(&hub, "alice");
    rec.take();
    // Another session naming alice: refused, replied to, then announced.
    let call = ControlCall {
        operator: id("alice"),
        action: ControlAction::Release,
        lease_s: None,
    };
    let mut replied_before = None;
    let reply = hub.control(&call, None, |r| {
        assert!(!r.granted);
        replied_before = Some(rec.events.lock().unwrap().len());
    });
    assert!(!reply.granted);
    assert_eq!(replied_before, Some(0));
    let [e] = rec.take().try_into().unwrap();
    assert_eq!(e.event.reason, Reason::NotTheHolderSession.code());
    assert_eq!(e.field.as_deref(), Some("operator"));
}

#[test]
fn an_operator_vanishing_stops_the_robot_and_is_announced() {
    let (hub, rec, _kicked) = hub();
    acquire(&hub, "alice");
    rec.take();
    hub.operator_gone(id("bob"));
    assert!(rec.take().is_empty(), "bob held nothing");
    hub.operator_gone(id("alice"));
    let [e] = rec.take().try_into().unwrap();
    assert!(e.message.unwrap().contains("vanished"));
    let mut out = Vec::new();
    hub.cycle(1, None, &mut out);
    assert_eq!(out[0].mode(), Ok(CommandMode::Hold));
    assert_eq!(out[0].source(), Some("bridge"));
}

/// Operator ids are case-sensitive: the "granted" and "refused" sentences name the operator
/// exactly as it is (they used to lowercase the whole sentence, id included).
#[test]
fn announcements_keep_the_operator_id_as_it_is() {
    let (hub, rec, _kicked) = hub();
    hub.operator_present(id("Alice_B"));
    let t = acquire(&hub, "Alice_B");
    let [e] = rec.take().try_into().unwrap();
    assert_eq!(e.message.as_deref(), Some("`Alice_B`: acquire granted"));
    let call = ControlCall {
        operator: id("Alice_B"),
        action: ControlAction::Renew,
        lease_s: None,
    };
    assert!(!hub.control(&call, None, |_| {}).granted);
    let [e] = rec.take().try_into().unwrap();
    let msg = e.message.unwrap();
    assert!(msg.starts_with("control renew by `Alice_B` refused"), "{msg}");
    let release = ControlCall {
        action: ControlAction::Release,
        ..call
    };
    assert!(hub.control(&release, Some(&t), |_| {}).granted);
    let [e] = rec.take().try_into().unwrap();
    assert_eq!(e.message.as_deref(), Some("`Alice_B`: release granted"));
}
