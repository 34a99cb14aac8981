//! The [`Hub`]: what every front-end holds, and the only way in or out of the bridge.
//!
//! In: a front-end decodes its wire format into a [`Command`] or a [`ControlCall`] (with
//! the [`ControlToken`] its sender presented, if any) and calls [`Hub::submit`] or
//! [`Hub::control`]; it tells the hub when an operator's presence appears or vanishes
//! ([`Hub::operator_present`], [`Hub::operator_gone`]). The hub runs the one
//! [`Ingress`] under one mutex, wakes the bridge loop, and announces what it refused on
//! the [`Egress`], so a refusal looks the same whichever front-end it came through.
//!
//! Out: the bridge loop hands the hub each cycle's telemetry and events
//! ([`Hub::cycle`], [`Hub::egress`]); the hub keeps the core link and the view `status`
//! reports. Nothing here knows Zenoh or iceoryx2: a front-end only needs this type, the
//! command types and, to publish, [`crate::egress::Sink`].

use std::sync::mpsc::SyncSender;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use cdpr_json::{
    BridgeCounters, ConfigReply, ControlAction, ControlReply, CoreLink, PoseCheckReply, PoseCheckRequest,
    StatusReply, TrajectoryInfo,
};
use cdpr_model::tension::TensionSolver;
use cdpr_model::Robot;
use cdpr_msgs::{CommandLimits, OperatorCommand, Reason, Telemetry};

use crate::arbiter::Lost;
use crate::check::check_pose;
use crate::command::{Command, ControlCall, Malformed};
use crate::egress::Egress;
use crate::ingress::{Accepted, Ingress, Rejected};
use crate::source::SourceId;
use crate::token::ControlToken;

mod announce;

/// What the hub knows of the robot, for `config` and `check`.
#[derive(Debug, Clone)]
pub struct RobotInfo {
    /// The robot's name (`cdpr/<robot>/...`).
    pub name: String,
    pub robot: Robot,
    /// The robot config file as loaded, handed to remote displays.
    pub toml: String,
    /// The core's command limits (the tick configuration's).
    pub limits: CommandLimits,
    /// The capacity margin the core keeps, N.
    pub min_margin: f64,
    /// The trajectories the core was given (`config` lists them).
    pub trajectories: Vec<TrajectoryInfo>,
}

/// What the callbacks and the loop share, under one mutex.
#[derive(Debug)]
struct Shared {
    ingress: Ingress,
    latest: Option<Telemetry>,
    latest_at: Option<Instant>,
}

/// The bridge's shared state and its front-end interface (see the module documentation).
#[derive(Debug)]
pub struct Hub {
    shared: Mutex<Shared>,
    /// Wakes the loop as soon as a command is queued, so a command waits for the core's
    /// next tick only, not also for the bridge's next cycle. Capacity 1: one pending
    /// wake-up is enough, and a flood never blocks a front-end.
    kick: SyncSender<()>,
    egress: Egress,
    t0: Instant,
    robot: RobotInfo,
    check: Mutex<TensionSolver>,
    core_timeout: Duration,
}

/// What one bridge cycle found, announced by the loop around forwarding the commands.
#[derive(Debug)]
pub(crate) struct CycleNews {
    /// The core link changed: (was, now).
    pub core_change: Option<(CoreLink, CoreLink)>,
    /// The core timeout in force (see [`core_timeout`]).
    pub timeout: Duration,
    /// The command watchdog stopped this holder's motion: it must renew.
    pub must_renew: Option<SourceId>,
    /// Control lapsed this cycle.
    pub lost: Option<Lost>,
}

impl Hub {
    /// A hub over `ingress`, announcing on `egress`; `kick` wakes the bridge loop; no
    /// telemetry for `core_timeout` (see [`core_timeout`]) and the core is lost.
    pub fn new(
        robot: RobotInfo,
        ingress: Ingress,
        egress: Egress,
        kick: SyncSender<()>,
        core_timeout: Duration,
    ) -> Self {
        Self {
            shared: Mutex::new(Shared {
                ingress,
                latest: None,
                latest_at: None,
            }),
            kick,
            egress,
            t0: Instant::now(),
            check: Mutex::new(TensionSolver::new(&robot.robot)),
            robot,
            core_timeout,
        }
    }

    /// The bridge's clock: ns since the hub was made (commands' and events' timestamps).
    pub fn now_ns(&self) -> u64 {
        self.t0.elapsed().as_nanos() as u64
    }

    fn lock(&self) -> MutexGuard<'_, Shared> {
        // A panic in another callback must not stop e-stops from being forwarded.
        self.shared.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The outbound fan-out.
    pub fn egress(&self) -> &Egress {
        &self.egress
    }

    /// One command from a front-end (decoded, or why not), with the control token its
    /// sender presented. Queued commands wake the loop; refusals and e-stops obeyed despite
    /// their payload are announced. The result is for a front-end that can answer its
    /// sender; the announcement is made either way.
    pub fn submit(
        &self,
        decoded: Result<Command, Malformed>,
        token: Option<&ControlToken>,
    ) -> Result<Accepted, Rejected> {
        let now = self.now_ns();
        let r = self.lock().ingress.on_command(decoded, token, now);
        match &r {
            Ok(accepted) => {
                let _ = self.kick.try_send(());
                if let Accepted::EstopDespite(e) = accepted {
                    self.publish_estop_despite(e);
                }
            }
            Err(rejected) => self.publish_rejection(rejected),
        }
        r
    }

    /// A control request with the token its sender presented. `reply` is called with the
    /// answer before anything is announced (the querier learns its answer first); a
    /// granted acquire hands out a fresh token, drawn here.
    pub fn control(
        &self,
        call: &ControlCall,
        token: Option<&ControlToken>,
        reply: impl FnOnce(&ControlReply),
    ) -> ControlReply {
        // Only an acquire hands out a token: renew and release must not cost a read of
        // the kernel's randomness (nor fail for want of it).
        let fresh = match (call.action == ControlAction::Acquire).then(ControlToken::random) {
            None => None,
            Some(Ok(t)) => Some(t),
            Some(Err(e)) => {
                tracing::error!(error = %e, "no control token can be drawn: control refused");
                let refused = ControlReply {
                    granted: false,
                    holder: None,
                    lease_s: None,
                    reason: Some(format!("the bridge cannot draw a control token: {e}")),
                    token: None,
                };
                reply(&refused);
                return refused;
            }
        };
        let now = self.now_ns();
        let d = self.lock().ingress.on_control(call, token, fresh, now);
        reply(&d.reply);
        if let Some(l) = &d.lost {
            self.publish_lost(l);
        }
        if d.refused == Some(Reason::NotTheHolderSession) {
            self.publish_control_refusal(call, &d.reply, Reason::NotTheHolderSession);
        }
        if d.reply.granted && call.action != ControlAction::Renew {
            self.publish_control_granted(call);
        }
        d.reply
    }

    /// A sign of life from the holder's session, for a front-end without a renew of its
    /// own: extends the lease unless a watchdog stop awaits an explicit renew.
    pub fn keep_alive(&self, operator: SourceId, token: Option<&ControlToken>) -> bool {
        let now = self.now_ns();
        self.lock().ingress.keep_alive(operator, token, now)
    }

    /// An operator's presence (a liveliness token) appeared: it may acquire control.
    pub fn operator_present(&self, operator: SourceId) {
        tracing::info!(operator = operator.as_str(), "operator present");
        self.lock().ingress.operator_present(operator);
    }

    /// An operator's presence vanished: if it held control, the robot stops.
    pub fn operator_gone(&self, operator: SourceId) {
        tracing::info!(operator = operator.as_str(), "operator gone");
        let now = self.now_ns();
        let lost = self.lock().ingress.operator_gone(operator, now);
        if let Some(l) = lost {
            self.publish_lost(&l);
        }
    }

    /// What `status` replies.
    pub fn status(&self) -> StatusReply {
        let now = self.now_ns();
        let s = self.lock();
        let core = s.ingress.core();
        // A lost core's last sample says nothing about the robot now: never report it.
        let t = s.latest.as_ref().filter(|_| core == CoreLink::Live);
        let reason = match core {
            CoreLink::Lost => Some(Reason::CoreLost.as_str().to_string()),
            _ => t.and_then(|t| t.reason().ok()).map(|x| x.as_str().to_string()),
        };
        StatusReply {
            robot: self.robot.name.clone(),
            bridge_version: env!("CARGO_PKG_VERSION").to_string(),
            core,
            safety_state: t
                .and_then(|t| t.safety_state().ok())
                .map(|x| x.as_str().to_string()),
            reason,
            holder: s.ingress.arbiter().holder().map(|h| h.to_string()),
            lease_remaining_s: s.ingress.arbiter().remaining_s(now),
            telemetry_age_s: s.latest_at.map(|at| at.elapsed().as_secs_f64()),
            playback: s.latest.as_ref().is_some_and(|t| t.has(Telemetry::PLAYBACK)),
            counters: self.counters_of(&s),
        }
    }

    /// What `config` replies.
    pub fn config(&self) -> ConfigReply {
        let r = &self.robot.robot;
        ConfigReply {
            robot: self.robot.name.clone(),
            toml: self.robot.toml.clone(),
            t_min: r.t_min,
            t_max: r.t_max,
            workspace_min: r.workspace_min.into(),
            workspace_max: r.workspace_max.into(),
            exit_points: r.exit_points.map(|p| p.into()),
            trajectories: self.robot.trajectories.clone(),
        }
    }

    /// What `check` replies for `req`.
    pub fn check(&self, req: &PoseCheckRequest) -> PoseCheckReply {
        let info = &self.robot;
        let mut solver = self.check.lock().unwrap_or_else(|p| p.into_inner());
        check_pose(&info.robot, &mut solver, &info.limits, info.min_margin, req)
    }

    /// Every counter now.
    pub fn counters(&self) -> BridgeCounters {
        let s = self.lock();
        self.counters_of(&s)
    }

    fn counters_of(&self, s: &Shared) -> BridgeCounters {
        let mut c = s.ingress.counters().clone();
        self.egress.count_into(&mut c);
        c
    }

    /// One bridge cycle's shared part, at `now_ns`: the `fresh` telemetry sample if one
    /// arrived, the core link, the lease, and the queued commands moved to `outgoing`.
    pub(crate) fn cycle(
        &self,
        now_ns: u64,
        fresh: Option<&Telemetry>,
        outgoing: &mut Vec<OperatorCommand>,
    ) -> CycleNews {
        let mut s = self.lock();
        let mut must_renew = None;
        if let Some(t) = fresh {
            s.latest = Some(*t);
            s.latest_at = Some(Instant::now());
            if s.ingress.on_telemetry(t.reason().ok(), t.mode().ok()) {
                must_renew = s.ingress.arbiter().holder();
            }
        }
        let timeout = core_timeout(self.core_timeout, s.latest.as_ref());
        let link = match s.latest_at {
            Some(at) if at.elapsed() <= timeout => CoreLink::Live,
            Some(_) => CoreLink::Lost,
            None => CoreLink::Waiting,
        };
        let core_change = s.ingress.set_core(link).map(|was| (was, link));
        let lost = s.ingress.tick(now_ns);
        s.ingress.drain(outgoing);
        CycleNews {
            core_change,
            timeout,
            must_renew,
            lost,
        }
    }
}

/// The core timeout in force: `configured`, or three of the core's own tick periods (as its
/// telemetry reports them) when the core runs slower than a third of that, so that a core
/// started with a low `--rate` (tests use 20 Hz) is not declared lost between two ticks. A
/// reported period beyond 1 s is not believed.
pub fn core_timeout(configured: Duration, latest: Option<&Telemetry>) -> Duration {
    let period_ns = latest.map_or(0, |t| t.period_ns).min(1_000_000_000);
    configured.max(Duration::from_nanos(3 * period_ns))
}

#[cfg(test)]
mod tests;
