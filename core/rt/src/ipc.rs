//! The iceoryx2 ports of the core and of a drive, under [`ServiceNames`].
//!
//! Every service is opened (or created) with the one [`PORT_SETTINGS`] table, so whichever
//! process comes first creates it with the settings the others require: iceoryx2 refuses an
//! `open` whose requirements (publishers, subscribers, buffer, history) exceed what the
//! service was created with, so processes that disagree would fail in an order-dependent way.
//!
//! | service | core | drive | others (bridge, TUI, recorder) |
//! |---|---|---|---|
//! | `command` | subscriber | | publishers |
//! | `setpoint` | publisher | subscriber | subscribers |
//! | `feedback` | subscriber | publisher | subscribers |
//! | `telemetry` | publisher | | subscribers |
//! | `event` | publisher (with history) | | subscribers |
//! | `truth` | | publisher (a simulated drive only) | subscribers (recorder, TUI, tests) |
//!
//! Nodes are made by [`node`]: from an explicit prefix (tests and parallel instances get
//! their own namespace) or the iceoryx2 default config. Stale resources of dead nodes (a
//! killed `cdpr sim`) are cleaned when a node starts, so a restart reopens its services.

use core::time::Duration;

use cdpr_msgs::{
    DriveFeedback, DriveSetpoint, Event, OperatorCommand, ServiceNames, Stream, Telemetry, Truth,
};
pub use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder, NodeCreationFailure, NodeWaitFailure};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::prelude::{ipc, FileName, NodeName, SemanticString, ZeroCopySend};
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;

use crate::tick::TickOutputs;

/// The settings every cdpr process opens every service with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PortSettings {
    /// Publishers per service (command: bridge, TUI, tests; telemetry: core or a player).
    pub max_publishers: usize,
    /// Subscribers per service (TUI, bridge, recorder, tests, ...).
    pub max_subscribers: usize,
    /// Nodes per service.
    pub max_nodes: usize,
    /// Subscriber buffer of the command service: commands arriving within one tick.
    pub command_buffer: usize,
    /// Subscriber buffer of the high-rate streams (setpoint, feedback, telemetry). The loop
    /// and the drives read only the newest (they drain the buffer), but the recorder must
    /// see every sample: 128 samples is 128 ms of a stalled recorder at 1 kHz without a
    /// loss (4 lost samples under load in `cdpr up --record`). The cost is shared memory
    /// only: 128 × 616 B per telemetry subscriber.
    pub stream_buffer: usize,
    /// Subscriber buffer and history of the event service (a late subscriber sees recent
    /// events).
    pub event_buffer: usize,
}

/// The one table (see the module docs).
pub const PORT_SETTINGS: PortSettings = PortSettings {
    max_publishers: 8,
    max_subscribers: 16,
    max_nodes: 24,
    command_buffer: 32,
    stream_buffer: 128,
    event_buffer: 64,
};

/// A failure to set up or use a port.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("iceoryx2 prefix {0:?} is not a valid file name")]
    Prefix(String),
    #[error("cannot create the iceoryx2 node: {0:?}")]
    Node(NodeCreationFailure),
    #[error("cannot open service {service}: {source:?}")]
    Service {
        service: String,
        source: PublishSubscribeOpenOrCreateError,
    },
    #[error("cannot create a publisher on {service}: {source:?}")]
    Publisher {
        service: String,
        source: PublisherCreateError,
    },
    #[error("cannot create a subscriber on {service}: {source:?}")]
    Subscriber {
        service: String,
        source: SubscriberCreateError,
    },
    #[error("send failed: {0:?}")]
    Send(SendError),
    #[error("receive failed: {0:?}")]
    Receive(ReceiveError),
    #[error("cannot list the iceoryx2 nodes: {0:?}")]
    List(iceoryx2::node::NodeListFailure),
}

/// The iceoryx2 config of every cdpr node: `Config::default()` with `global.prefix` =
/// `prefix` when given, else iceoryx2's global config (its config file, if any).
pub fn config(prefix: Option<&str>) -> Result<Config, IpcError> {
    match prefix {
        Some(p) => {
            let mut c = Config::default();
            c.global.prefix = FileName::new(p.as_bytes()).map_err(|_| IpcError::Prefix(p.to_owned()))?;
            Ok(c)
        }
        None => Ok(Config::global_config().clone()),
    }
}

/// A node named `name` on `config`, after cleaning the resources of dead nodes.
pub fn node(name: &str, config: &Config) -> Result<Node<ipc::Service>, IpcError> {
    let mut b = NodeBuilder::new().config(config);
    if let Ok(n) = NodeName::new(name) {
        b = b.name(&n);
    }
    let node = b.create::<ipc::Service>().map_err(IpcError::Node)?;
    let cleaned = node.try_cleanup_dead_nodes();
    tracing::debug!(?cleaned, "cleaned dead iceoryx2 nodes");
    Ok(node)
}

/// How many *live* nodes named `name` exist on `config` (dead ones, of a killed process,
/// do not count). `cdpr up` asks before it starts, so that it never runs a second system
/// of the same robot beside a live one on the same prefix.
pub fn live_nodes(name: &str, config: &Config) -> Result<usize, IpcError> {
    use iceoryx2::node::{NodeState, NodeView};
    use iceoryx2::prelude::CallbackProgression;
    let mut n = 0;
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(view) = &state {
            if view.details().as_ref().is_some_and(|d| d.name().as_str() == name) {
                n += 1;
            }
        }
        CallbackProgression::Continue
    })
    .map_err(IpcError::List)?;
    Ok(n)
}

/// Sleeps one cycle on `node`; `false` once SIGINT or SIGTERM was received.
pub fn wait(node: &Node<ipc::Service>, cycle: Duration) -> bool {
    match node.wait(cycle) {
        Ok(()) => true,
        Err(NodeWaitFailure::Interrupt | NodeWaitFailure::TerminationRequest) => false,
    }
}

/// The node type of every cdpr process (for crates that do not depend on iceoryx2 directly).
pub type IpcNode = Node<ipc::Service>;

type Pub<T> = Publisher<ipc::Service, T, ()>;
type Sub<T> = Subscriber<ipc::Service, T, ()>;

/// A publish-subscribe service of `stream`, opened with [`PORT_SETTINGS`].
/// The (subscriber buffer, history) every process opens `stream`'s service with.
pub const fn buffer_of(stream: Stream) -> (usize, usize) {
    let s = PORT_SETTINGS;
    match stream {
        Stream::Command => (s.command_buffer, 0),
        Stream::Event => (s.event_buffer, s.event_buffer),
        _ => (s.stream_buffer, 0),
    }
}

/// Opens (or creates) `stream`'s service with [`PORT_SETTINGS`], retrying while another
/// process is creating it. Public so that every process (the recorder and player too)
/// opens services in exactly one way: an `open` asking for more than the service allows
/// fails, so the settings must be identical everywhere.
pub fn service<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    stream: Stream,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>, IpcError> {
    let s = PORT_SETTINGS;
    let (buffer, history) = buffer_of(stream);
    let name = names.get(stream);
    // Two processes starting together may race to create a service (one sees it "being
    // created" or the system "in flux"): retry for a while before giving up.
    let mut attempts = 0;
    loop {
        let r = node
            .service_builder(name)
            .publish_subscribe::<T>()
            .max_publishers(s.max_publishers)
            .max_subscribers(s.max_subscribers)
            .max_nodes(s.max_nodes)
            .subscriber_max_buffer_size(buffer)
            .history_size(history)
            .open_or_create();
        match r {
            Ok(f) => return Ok(f),
            Err(source) if attempts >= OPEN_ATTEMPTS => {
                return Err(IpcError::Service {
                    service: name.to_string(),
                    source,
                })
            }
            Err(e) => {
                attempts += 1;
                tracing::debug!(service = %name, error = ?e, attempts, "retrying service open");
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

/// Attempts (10 ms apart) to open or create a service before giving up.
const OPEN_ATTEMPTS: u32 = 200;

fn publisher<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    stream: Stream,
) -> Result<Pub<T>, IpcError> {
    service::<T>(node, names, stream)?
        .publisher_builder()
        .create()
        .map_err(|source| IpcError::Publisher {
            service: names.get(stream).to_string(),
            source,
        })
}

fn subscriber<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    names: &ServiceNames,
    stream: Stream,
) -> Result<Sub<T>, IpcError> {
    let buffer = buffer_of(stream).0;
    service::<T>(node, names, stream)?
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|source| IpcError::Subscriber {
            service: names.get(stream).to_string(),
            source,
        })
}

fn send<T: core::fmt::Debug + ZeroCopySend + Copy>(p: &Pub<T>, value: T) -> Result<(), IpcError> {
    p.send_copy(value).map(|_| ()).map_err(IpcError::Send)
}

/// Drains `sub`, keeping the newest sample in `slot`; whether anything arrived.
fn newest<T: core::fmt::Debug + ZeroCopySend + Copy>(
    sub: &Sub<T>,
    slot: &mut Option<T>,
) -> Result<bool, IpcError> {
    let mut any = false;
    while let Some(s) = sub.receive().map_err(IpcError::Receive)? {
        *slot = Some(*s.payload());
        any = true;
    }
    Ok(any)
}

/// The core's ports: commands and feedback in; setpoints, telemetry and events out.
#[derive(Debug)]
pub struct CorePorts {
    command: Sub<OperatorCommand>,
    feedback: Sub<DriveFeedback>,
    setpoint: Pub<DriveSetpoint>,
    telemetry: Pub<Telemetry>,
    event: Pub<Event>,
}

impl CorePorts {
    pub fn open(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<Self, IpcError> {
        Ok(Self {
            command: subscriber(node, names, Stream::Command)?,
            feedback: subscriber(node, names, Stream::Feedback)?,
            setpoint: publisher(node, names, Stream::Setpoint)?,
            telemetry: publisher(node, names, Stream::Telemetry)?,
            event: publisher(node, names, Stream::Event)?,
        })
    }

    /// Commands received since the last call, oldest first, into `buf`; how many. Commands
    /// beyond `buf.len()` stay queued for the next tick.
    pub fn receive_commands(&self, buf: &mut [OperatorCommand]) -> Result<usize, IpcError> {
        let mut n = 0;
        while n < buf.len() {
            match self.command.receive().map_err(IpcError::Receive)? {
                Some(s) => {
                    buf[n] = *s.payload();
                    n += 1;
                }
                None => break,
            }
        }
        Ok(n)
    }

    /// Drains the feedback, keeping the newest in `slot`; whether anything arrived.
    pub fn receive_feedback(&self, slot: &mut Option<DriveFeedback>) -> Result<bool, IpcError> {
        newest(&self.feedback, slot)
    }

    /// Publishes a tick's outputs: the setpoint (if any), the telemetry, the events.
    pub fn publish(&self, out: &TickOutputs) -> Result<(), IpcError> {
        if out.publish_setpoint {
            send(&self.setpoint, out.setpoint)?;
        }
        send(&self.telemetry, out.telemetry)?;
        for e in out.events() {
            send(&self.event, *e)?;
        }
        Ok(())
    }
}

/// A drive's ports (the simulator or a real drive process): setpoints in, feedback out,
/// and, for a simulated drive, its ground truth.
#[derive(Debug)]
pub struct DrivePorts {
    setpoint: Sub<DriveSetpoint>,
    feedback: Pub<DriveFeedback>,
    truth: Option<Pub<Truth>>,
}

impl DrivePorts {
    /// The ports of a drive; `truth`: also publish the ground truth (a simulated drive).
    pub fn open(node: &Node<ipc::Service>, names: &ServiceNames, truth: bool) -> Result<Self, IpcError> {
        Ok(Self {
            setpoint: subscriber(node, names, Stream::Setpoint)?,
            feedback: publisher(node, names, Stream::Feedback)?,
            truth: if truth {
                Some(publisher(node, names, Stream::Truth)?)
            } else {
                None
            },
        })
    }

    /// Publishes a truth sample (nothing when the ports were opened without truth).
    pub fn publish_truth(&self, t: &Truth) -> Result<(), IpcError> {
        match &self.truth {
            Some(p) => send(p, *t),
            None => Ok(()),
        }
    }

    /// Drains the setpoints, keeping the newest in `slot`; whether anything arrived.
    pub fn receive_setpoint(&self, slot: &mut Option<DriveSetpoint>) -> Result<bool, IpcError> {
        newest(&self.setpoint, slot)
    }

    pub fn publish_feedback(&self, fb: &DriveFeedback) -> Result<(), IpcError> {
        send(&self.feedback, *fb)
    }
}

/// Ports of an observer or operator (TUI, bridge, tests): commands out; telemetry, events,
/// setpoints in.
#[derive(Debug)]
pub struct ClientPorts {
    command: Pub<OperatorCommand>,
    telemetry: Sub<Telemetry>,
    event: Sub<Event>,
}

impl ClientPorts {
    pub fn open(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<Self, IpcError> {
        Ok(Self {
            command: publisher(node, names, Stream::Command)?,
            telemetry: subscriber(node, names, Stream::Telemetry)?,
            event: subscriber(node, names, Stream::Event)?,
        })
    }

    pub fn send_command(&self, cmd: &OperatorCommand) -> Result<(), IpcError> {
        send(&self.command, *cmd)
    }

    /// Drains the telemetry, keeping the newest in `slot`.
    pub fn receive_telemetry(&self, slot: &mut Option<Telemetry>) -> Result<bool, IpcError> {
        newest(&self.telemetry, slot)
    }

    /// The next event, if any.
    pub fn receive_event(&self) -> Result<Option<Event>, IpcError> {
        Ok(self
            .event
            .receive()
            .map_err(IpcError::Receive)?
            .map(|s| *s.payload()))
    }
}

/// An observer of the drive's feedback (the bridge, for the sphere's IMU orientation in a
/// 3-D view). The core has its own subscriber; this one never affects it.
#[derive(Debug)]
pub struct FeedbackPort {
    feedback: Sub<DriveFeedback>,
}

impl FeedbackPort {
    pub fn open(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<Self, IpcError> {
        Ok(Self {
            feedback: subscriber(node, names, Stream::Feedback)?,
        })
    }

    /// Drains the feedback, keeping the newest in `slot`; whether anything arrived.
    pub fn receive_newest(&self, slot: &mut Option<DriveFeedback>) -> Result<bool, IpcError> {
        newest(&self.feedback, slot)
    }
}

/// A subscriber to a simulated drive's ground truth (`cdpr/<robot>/truth`): what recorders,
/// displays and tests compare the live system with. The core never opens it.
#[derive(Debug)]
pub struct TruthPort {
    truth: Sub<Truth>,
}

impl TruthPort {
    pub fn open(node: &Node<ipc::Service>, names: &ServiceNames) -> Result<Self, IpcError> {
        Ok(Self {
            truth: subscriber(node, names, Stream::Truth)?,
        })
    }

    /// The next truth sample, oldest first, if any.
    pub fn receive(&self) -> Result<Option<Truth>, IpcError> {
        Ok(self
            .truth
            .receive()
            .map_err(IpcError::Receive)?
            .map(|s| *s.payload()))
    }
}
