//! The ROS 2 node on the bridge's Zenoh session: its liveliness tokens, publishers,
//! subscriptions and services, spelled as rmw_zenoh spells them ([`crate::graph`]).
//!
//! Inbound, one named function per declaration (as the JSON front-end does): each decodes
//! CDR, finds the sender's session from the attachment's GID ([`crate::sessions`]) and
//! hands a [`Command`] or a [`ControlCall`] to the [`Hub`]: the same arbitration,
//! validation, limits and watchdog as every operator. Outbound, [`Ros2Sink`] puts what
//! [`Outbound`] encodes; `/tf_static` and `robot_description` are latched (transient
//! local): a late subscriber gets them from a cache queryable, as rmw_zenoh's advanced
//! publisher serves them ([`Latched`]).

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use cdpr_model::Robot;
use cdpr_msgs::{DriveFeedback, Telemetry};
use cdpr_zenoh::egress::{Announcement, Sink};
use cdpr_zenoh::frontend::zenoh_json::DeclareError;
use cdpr_zenoh::hub::Hub;
use cdpr_zenoh::{ControlToken, SessionFrontEnd};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::query::{Query, Queryable};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::diagnostics;
use crate::graph::{endpoint_token, gid, node_token, Attachment, Kind, NodeName, Qos};
use crate::msgs::{self, RosType};
use crate::outbound::{Outbound, Topic};
use crate::sessions::{Change, Sessions};

mod inputs;
mod services;

use inputs::{declare_input, Input};
use services::{declare_service, Service};

/// How a ROS 2 twist maps onto cdpr's velocity command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AngularMapping {
    /// `angular` is the sphere's angular velocity (F0): the plate translates, the sphere
    /// turns, as the wrist is meant to be used (the default).
    #[default]
    Sphere,
    /// `angular` is the plate's angular velocity (F0).
    Plate,
}

/// The node's settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Config {
    pub node: NodeName,
    pub angular: AngularMapping,
}

pub(crate) fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

pub(crate) fn declare_error(key: &str) -> impl FnOnce(zenoh::Error) -> DeclareError + '_ {
    move |e| DeclareError {
        key: key.to_string(),
        message: e.to_string(),
    }
}

/// A liveliness token on the graph.
pub(crate) fn declare_token(session: &Session, key: &str) -> Result<LivelinessToken, DeclareError> {
    session
        .liveliness()
        .declare_token(key.to_string())
        .wait()
        .map_err(declare_error(key))
}

/// One endpoint's names: data key, liveliness token, GID.
#[derive(Debug, Clone)]
pub(crate) struct Endpoint {
    pub(crate) key: String,
    pub(crate) token: String,
    pub(crate) gid: [u8; 16],
}

/// Hands out entity ids and names endpoints.
#[derive(Debug)]
struct Namer {
    node: NodeName,
    zid: String,
    next: u32,
}

impl Namer {
    fn endpoint(&mut self, kind: Kind, name: &str, ty: &RosType, qos: Qos) -> (Endpoint, u32) {
        self.next += 1;
        let fq = self.node.resolve(name);
        let token = endpoint_token(&self.node, &self.zid, [0, self.next], kind, &fq, ty, qos);
        let e = Endpoint {
            key: self.node.data_key(&fq, ty),
            gid: gid(&token),
            token,
        };
        (e, self.next)
    }
}

/// A publisher with rmw_zenoh's attachment (sequence from 1, wall-clock stamp, GID).
struct RosPublisher {
    publisher: Publisher<'static>,
    gid: [u8; 16],
    sequence: AtomicI64,
    _token: LivelinessToken,
}

impl RosPublisher {
    fn declare(session: &Session, e: &Endpoint) -> Result<Self, DeclareError> {
        let publisher = session
            .declare_publisher(e.key.clone())
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(declare_error(&e.key))?;
        let token = declare_token(session, &e.token)?;
        Ok(Self {
            publisher,
            gid: e.gid,
            sequence: AtomicI64::new(1),
            _token: token,
        })
    }

    fn attachment(&self) -> [u8; crate::graph::ATTACHMENT_LEN] {
        Attachment {
            sequence: self.sequence.fetch_add(1, Ordering::Relaxed),
            timestamp_ns: unix_ns() as i64,
            gid: self.gid,
        }
        .encode()
    }

    fn put(&self, bytes: &[u8]) -> [u8; crate::graph::ATTACHMENT_LEN] {
        let a = self.attachment();
        if let Err(e) = self.publisher.put(bytes.to_vec()).attachment(a.to_vec()).wait() {
            tracing::warn!(key = %self.publisher.key_expr(), error = %e, "ROS 2 put failed");
        }
        a
    }
}

/// A transient-local (latched) publisher: the last sample is served to late subscribers
/// by a cache queryable, on the keys both rmw_zenoh Jazzy lines query: the advanced
/// publisher's `<key>/@adv/pub/<zid>/<eid>/_` (0.2.2 on, with a liveliness token there so
/// that subscribers that started first query it too) and the publication cache's
/// `<zid>/<key>` (0.2.0–0.2.1).
/// The latched sample: its payload and attachment.
type LastSample = Arc<Mutex<Option<(Vec<u8>, Vec<u8>)>>>;

struct Latched {
    publisher: RosPublisher,
    last: LastSample,
    _caches: [Queryable<()>; 2],
    _adv: LivelinessToken,
}

impl Latched {
    fn declare(session: &Session, e: &Endpoint, eid: u32) -> Result<Self, DeclareError> {
        let publisher = RosPublisher::declare(session, e)?;
        let last: LastSample = Arc::default();
        let zid = session.zid().to_string();
        let adv = format!("{}/@adv/pub/{zid}/{eid}/_", e.key);
        let old = format!("{zid}/{}", e.key);
        let serve = |on: &str| {
            let (last, key) = (last.clone(), e.key.clone());
            session
                .declare_queryable(on.to_string())
                .complete(true)
                .callback(move |q: Query| {
                    let held = last.lock().unwrap_or_else(|p| p.into_inner()).clone();
                    if let Some((bytes, att)) = held {
                        if let Err(err) = q.reply(key.clone(), bytes).attachment(att).wait() {
                            tracing::debug!(key = %key, error = %err, "latched reply refused");
                        }
                    }
                })
                .wait()
                .map_err(declare_error(on))
        };
        let caches = [serve(&adv)?, serve(&old)?];
        let adv_token = declare_token(session, &adv)?;
        Ok(Self {
            publisher,
            last,
            _caches: caches,
            _adv: adv_token,
        })
    }

    fn put(&self, bytes: &[u8]) {
        let att = self.publisher.put(bytes);
        *self.last.lock().unwrap_or_else(|p| p.into_inner()) = Some((bytes.to_vec(), att.to_vec()));
    }
}

/// The node's publishers, by topic.
struct Publishers {
    volatile: HashMap<Topic, RosPublisher>,
    latched: HashMap<Topic, Latched>,
    diagnostics: RosPublisher,
}

/// The topics, their names (relative: in the node's namespace), types and QoS.
const TOPICS: [(Topic, &str, RosType, Qos); 9] = [
    (
        Topic::JointStates,
        "joint_states",
        msgs::JOINT_STATE,
        Qos::DEFAULT,
    ),
    (
        Topic::Tf,
        "/tf",
        msgs::TF_MESSAGE,
        Qos {
            reliable: true,
            transient_local: false,
            depth: 100,
        },
    ),
    (Topic::TfStatic, "/tf_static", msgs::TF_MESSAGE, Qos::LATCHED),
    (
        Topic::RobotDescription,
        "robot_description",
        msgs::STRING,
        Qos::LATCHED,
    ),
    (Topic::Cables, "cables", msgs::MARKER_ARRAY, Qos::DEFAULT),
    (
        Topic::Tensions,
        "tensions",
        msgs::FLOAT64_MULTI_ARRAY,
        Qos::DEFAULT,
    ),
    (Topic::ThetaE, "theta_e", msgs::FLOAT64_MULTI_ARRAY, Qos::DEFAULT),
    (
        Topic::SphereRate,
        "sphere_rate",
        msgs::VECTOR3_STAMPED,
        Qos::DEFAULT,
    ),
    (
        Topic::SphereRateDesired,
        "sphere_rate_desired",
        msgs::VECTOR3_STAMPED,
        Qos::DEFAULT,
    ),
];

struct SinkState {
    out: Outbound,
}

/// The outbound half: the bridge's egress calls it with each decimated sample.
pub struct Ros2Sink {
    publishers: Publishers,
    state: Mutex<SinkState>,
    /// The newest sample, for the diagnostics thread.
    latest: Mutex<Option<Telemetry>>,
}

impl Ros2Sink {
    fn lock(&self) -> MutexGuard<'_, SinkState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn emit(&self, topic: Topic, bytes: &[u8]) {
        if let Some(p) = self.publishers.volatile.get(&topic) {
            p.put(bytes);
        } else if let Some(p) = self.publishers.latched.get(&topic) {
            p.put(bytes);
        }
    }
}

impl Sink for Ros2Sink {
    fn telemetry(&self, sample: &Telemetry, _truth: Option<&cdpr_msgs::Truth>) {
        *self.latest.lock().unwrap_or_else(|p| p.into_inner()) = Some(*sample);
        let mut s = self.lock();
        s.out.on_telemetry(sample, unix_ns(), &mut |t, b| self.emit(t, b));
    }

    fn feedback(&self, newest: &DriveFeedback) {
        self.lock().out.on_feedback(newest);
    }

    fn event(&self, _announcement: &Announcement) {}
}

/// The front-end as the bridge starts it ([`SessionFrontEnd`]).
pub struct Ros2FrontEnd {
    robot: Robot,
    robot_name: String,
    config: Ros2Config,
    namer: Option<Namer>,
    sink: Option<Arc<Ros2Sink>>,
}

impl Ros2FrontEnd {
    pub fn new(robot: &Robot, robot_name: &str, config: Ros2Config) -> Self {
        Self {
            robot: robot.clone(),
            robot_name: robot_name.to_string(),
            config,
            namer: None,
            sink: None,
        }
    }
}

impl SessionFrontEnd for Ros2FrontEnd {
    fn sink(&mut self, session: &Session) -> Result<Option<Arc<dyn Sink>>, DeclareError> {
        let mut namer = Namer {
            node: self.config.node.clone(),
            zid: session.zid().to_string(),
            next: 0,
        };
        let mut volatile = HashMap::new();
        let mut latched = HashMap::new();
        for (topic, name, ty, qos) in TOPICS {
            let (e, eid) = namer.endpoint(Kind::Publisher, name, &ty, qos);
            if qos.transient_local {
                latched.insert(topic, Latched::declare(session, &e, eid)?);
            } else {
                volatile.insert(topic, RosPublisher::declare(session, &e)?);
            }
        }
        let (e, _) = namer.endpoint(
            Kind::Publisher,
            "/diagnostics",
            &msgs::DIAGNOSTIC_ARRAY,
            Qos::DEFAULT,
        );
        let diagnostics = RosPublisher::declare(session, &e)?;
        let sink = Arc::new(Ros2Sink {
            publishers: Publishers {
                volatile,
                latched,
                diagnostics,
            },
            state: Mutex::new(SinkState {
                out: Outbound::new(&self.robot),
            }),
            latest: Mutex::new(None),
        });
        sink.lock().out.statics(unix_ns(), &mut |t, b| sink.emit(t, b));
        self.namer = Some(namer);
        self.sink = Some(sink.clone());
        Ok(Some(sink))
    }

    fn declare(
        self: Box<Self>,
        session: &Session,
        hub: &Arc<Hub>,
    ) -> Result<Box<dyn std::any::Any + Send>, DeclareError> {
        let this = *self;
        let (Some(mut namer), Some(sink)) = (this.namer, this.sink) else {
            return Err(DeclareError {
                key: "ros2".into(),
                message: "the ROS 2 front-end was declared before its sink".into(),
            });
        };
        let node = namer.node.clone();
        let sessions = Arc::new(Mutex::new(Sessions::new(&namer.zid)));
        let ctx = Ctx {
            hub: hub.clone(),
            sessions: sessions.clone(),
            angular: this.config.angular,
        };
        let graph = declare_graph(session, &node, &ctx)?;
        let mut inputs = Vec::new();
        for (name, ty, input) in [
            ("cmd_vel", msgs::TWIST, Input::Twist),
            ("cmd_vel_stamped", msgs::TWIST_STAMPED, Input::TwistStamped),
            ("sphere_cmd_vel", msgs::VECTOR3, Input::SphereRate),
        ] {
            let (e, _) = namer.endpoint(Kind::Subscription, name, &ty, Qos::DEFAULT);
            inputs.push(declare_input(session, &e, input, ctx.clone())?);
        }
        let mut services = Vec::new();
        for (name, service) in [
            ("acquire_control", Service::Acquire),
            ("release_control", Service::Release),
            ("estop", Service::Estop),
            ("reset", Service::Reset),
        ] {
            let (e, _) = namer.endpoint(Kind::Service, name, &msgs::TRIGGER, Qos::DEFAULT);
            services.push(declare_service(session, &e, service, ctx.clone())?);
        }
        let diag = diagnostics::Thread::start(hub.clone(), sink.clone(), &this.robot_name).map_err(|e| {
            DeclareError {
                key: "/diagnostics".into(),
                message: e.to_string(),
            }
        })?;
        // The node's own token last: a ROS 2 tool that sees the node sees all of it.
        let alive = declare_token(session, &node_token(&node, &namer.zid, 0))?;
        tracing::info!(
            node = %node.resolve(node.name()),
            domain = node.domain(),
            "ROS 2 node up (rmw_zenoh wire format)"
        );
        Ok(Box::new(Declarations {
            _alive: alive,
            _diag: diag,
            _services: services,
            _inputs: inputs,
            _graph: graph,
        }))
    }
}

/// Everything inbound; dropping it undeclares the node (its token first).
struct Declarations {
    _alive: LivelinessToken,
    _diag: diagnostics::Thread,
    _services: Vec<(Queryable<()>, LivelinessToken)>,
    _inputs: Vec<(Subscriber<()>, LivelinessToken)>,
    _graph: Subscriber<()>,
}

/// What every callback needs.
#[derive(Clone)]
pub(crate) struct Ctx {
    pub(crate) hub: Arc<Hub>,
    pub(crate) sessions: Arc<Mutex<Sessions>>,
    pub(crate) angular: AngularMapping,
}

impl Ctx {
    pub(crate) fn sessions(&self) -> MutexGuard<'_, Sessions> {
        self.sessions.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The sender's session and the token it holds, from an attachment.
    pub(crate) fn sender(
        &self,
        attachment: Option<&zenoh::bytes::ZBytes>,
    ) -> Result<(String, Option<ControlToken>), String> {
        let bytes = attachment.map(|a| a.to_bytes());
        let a = Attachment::decode(bytes.as_deref()).map_err(|e| e.to_string())?;
        let s = self.sessions();
        let zid = s.session_of(&a.gid).ok_or_else(|| {
            format!(
                "sender GID {} matches no liveliness token on the ROS 2 graph (not an rmw_zenoh entity)",
                crate::graph::gid_hex(&a.gid)
            )
        })?;
        Ok((zid.to_string(), s.token_of(zid).cloned()))
    }
}

/// `@ros2_lv/<domain>/**` with history: who is on the graph (see [`Sessions`]).
fn declare_graph(session: &Session, node: &NodeName, ctx: &Ctx) -> Result<Subscriber<()>, DeclareError> {
    let key = format!("@ros2_lv/{}/**", node.domain());
    let ctx = ctx.clone();
    session
        .liveliness()
        .declare_subscriber(key.clone())
        .history(true)
        .callback(move |sample| {
            let k = sample.key_expr().as_str();
            let change = match sample.kind() {
                SampleKind::Put => ctx.sessions().token_put(k),
                SampleKind::Delete => ctx.sessions().token_deleted(k),
            };
            match change {
                Change::Arrived(op) => ctx.hub.operator_present(op),
                Change::Left(op) => ctx.hub.operator_gone(op),
                Change::Nothing => {}
            }
        })
        .wait()
        .map_err(declare_error(&key))
}

/// Stops a thread when dropped.
#[derive(Debug)]
pub(crate) struct StopFlag(pub(crate) Arc<AtomicBool>, pub(crate) Option<JoinHandle<()>>);

impl Drop for StopFlag {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
        if let Some(h) = self.1.take() {
            let _ = h.join();
        }
    }
}

/// The diagnostics period.
pub(crate) const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);

impl Ros2Sink {
    /// Puts one `/diagnostics` array.
    pub(crate) fn put_diagnostics(&self, bytes: &[u8]) {
        self.publishers.diagnostics.put(bytes);
    }

    pub(crate) fn latest(&self) -> Option<Telemetry> {
        *self.latest.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::TOPICS;

    /// configs/ros2/cdpr.rviz names the node's own topics, with their QoS, in the default
    /// namespace (tests/ros2/ros2_client.py also parses it as YAML).
    #[test]
    fn the_rviz_config_shows_what_the_node_publishes() {
        let rviz = include_str!("../../../configs/ros2/cdpr.rviz");
        assert!(rviz.contains("Fixed Frame: world"));
        for (name, latched) in [("robot_description", true), ("cables", false)] {
            let (_, _, _, qos) = TOPICS.iter().find(|t| t.1 == name).expect(name);
            assert_eq!(qos.transient_local, latched, "{name}");
            let at = rviz.find(&format!("Value: /cdpr/creator/{name}")).expect(name);
            let block = &rviz[..at];
            let durability = &block[block.rfind("Durability Policy:").expect(name)..];
            assert_eq!(
                durability.contains("Transient Local"),
                latched,
                "{name}: {durability}"
            );
        }
    }
}
