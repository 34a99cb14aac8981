//! The recorder's and the player's iceoryx2 ports.
//!
//! `cdpr_rt::ipc`'s `ClientPorts` only subscribe to telemetry and events, so this module
//! makes its own ports on the services `cdpr_rt::ipc::service` opens (with the one
//! [`cdpr_rt::ipc::PORT_SETTINGS`] table). Subscribers ask for exactly the buffer the service was created
//! with: 128 samples on the high-rate streams, so a recorder may stall 128 ms at 1 kHz
//! without a loss.

use cdpr_msgs::{
    DriveFeedback, DriveSetpoint, Event, OperatorCommand, ServiceNames, Stream, Telemetry, Truth,
};
use cdpr_rt::ipc::IpcNode;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, ZeroCopySend};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

/// A failure to open or use a port (the iceoryx2 error, as text).
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2 {what} on {service}: {detail}")]
pub struct PortError {
    pub what: &'static str,
    pub service: String,
    pub detail: String,
}

fn err(what: &'static str, service: &str, detail: impl core::fmt::Debug) -> PortError {
    PortError {
        what,
        service: service.to_string(),
        detail: format!("{detail:?}"),
    }
}

pub use cdpr_rt::ipc::buffer_of;

fn service<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &IpcNode,
    names: &ServiceNames,
    stream: Stream,
) -> Result<PortFactory<ipc::Service, T, ()>, PortError> {
    cdpr_rt::ipc::service::<T>(node, names, stream)
        .map_err(|e| err("service", &names.get(stream).to_string(), e))
}

type Sub<T> = Subscriber<ipc::Service, T, ()>;
type Pub<T> = Publisher<ipc::Service, T, ()>;

fn subscriber<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &IpcNode,
    names: &ServiceNames,
    stream: Stream,
) -> Result<Sub<T>, PortError> {
    service::<T>(node, names, stream)?
        .subscriber_builder()
        .buffer_size(buffer_of(stream).0)
        .create()
        .map_err(|e| err("subscriber", &names.get(stream).to_string(), e))
}

fn publisher<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &IpcNode,
    names: &ServiceNames,
    stream: Stream,
) -> Result<Pub<T>, PortError> {
    service::<T>(node, names, stream)?
        .publisher_builder()
        .create()
        .map_err(|e| err("publisher", &names.get(stream).to_string(), e))
}

/// One received payload of any stream. Not boxed: boxing would allocate for every sample
/// (4 per ms at 1 kHz); 624 bytes by value is cheaper to move through the channel.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample {
    Command(OperatorCommand),
    Setpoint(DriveSetpoint),
    Feedback(DriveFeedback),
    Telemetry(Telemetry),
    Event(Event),
    Truth(Truth),
}

impl Sample {
    pub fn stream(&self) -> Stream {
        match self {
            Sample::Command(_) => Stream::Command,
            Sample::Setpoint(_) => Stream::Setpoint,
            Sample::Feedback(_) => Stream::Feedback,
            Sample::Telemetry(_) => Stream::Telemetry,
            Sample::Event(_) => Stream::Event,
            Sample::Truth(_) => Stream::Truth,
        }
    }

    /// The payload's own timestamp (its sender's monotonic clock), ns.
    pub fn timestamp_ns(&self) -> u64 {
        match self {
            Sample::Command(m) => m.timestamp_ns,
            Sample::Setpoint(m) => m.timestamp_ns,
            Sample::Feedback(m) => m.timestamp_ns,
            Sample::Telemetry(m) => m.timestamp_ns,
            Sample::Event(m) => m.timestamp_ns,
            Sample::Truth(m) => m.timestamp_ns,
        }
    }

    /// The payload's sequence number (per source for commands).
    pub fn sequence(&self) -> u32 {
        match self {
            Sample::Command(m) => m.sequence,
            Sample::Setpoint(m) => m.sequence,
            Sample::Feedback(m) => m.sequence,
            Sample::Telemetry(m) => m.sequence,
            Sample::Event(m) => m.sequence,
            // The truth is numbered by the feedback it was published with.
            Sample::Truth(m) => m.feedback_sequence,
        }
    }
}

/// Subscribers to every stream (those not selected are `None`).
#[derive(Debug)]
pub struct RecorderPorts {
    command: Option<Sub<OperatorCommand>>,
    setpoint: Option<Sub<DriveSetpoint>>,
    feedback: Option<Sub<DriveFeedback>>,
    telemetry: Option<Sub<Telemetry>>,
    event: Option<Sub<Event>>,
    truth: Option<Sub<Truth>>,
}

impl RecorderPorts {
    /// Subscribes to the streams in `streams`.
    pub fn open(node: &IpcNode, names: &ServiceNames, streams: &[Stream]) -> Result<Self, PortError> {
        let has = |s| streams.contains(&s);
        Ok(Self {
            command: has(Stream::Command)
                .then(|| subscriber(node, names, Stream::Command))
                .transpose()?,
            setpoint: has(Stream::Setpoint)
                .then(|| subscriber(node, names, Stream::Setpoint))
                .transpose()?,
            feedback: has(Stream::Feedback)
                .then(|| subscriber(node, names, Stream::Feedback))
                .transpose()?,
            telemetry: has(Stream::Telemetry)
                .then(|| subscriber(node, names, Stream::Telemetry))
                .transpose()?,
            event: has(Stream::Event)
                .then(|| subscriber(node, names, Stream::Event))
                .transpose()?,
            truth: has(Stream::Truth)
                .then(|| subscriber(node, names, Stream::Truth))
                .transpose()?,
        })
    }

    /// Drains every subscriber fully, calling `f` with each sample, oldest first per stream
    /// (streams in the order command, feedback, truth, setpoint, telemetry, event: a tick's
    /// inputs before its outputs). Returns how many samples were received.
    pub fn drain(&self, mut f: impl FnMut(Sample)) -> Result<usize, PortError> {
        fn each<T: core::fmt::Debug + ZeroCopySend + Copy>(
            sub: &Option<Sub<T>>,
            wrap: fn(T) -> Sample,
            f: &mut impl FnMut(Sample),
        ) -> Result<usize, PortError> {
            let Some(sub) = sub else { return Ok(0) };
            let mut n = 0;
            while let Some(s) = sub.receive().map_err(|e| err("receive", "", e))? {
                f(wrap(*s.payload()));
                n += 1;
            }
            Ok(n)
        }
        Ok(each(&self.command, Sample::Command, &mut f)?
            + each(&self.feedback, Sample::Feedback, &mut f)?
            + each(&self.truth, Sample::Truth, &mut f)?
            + each(&self.setpoint, Sample::Setpoint, &mut f)?
            + each(&self.telemetry, Sample::Telemetry, &mut f)?
            + each(&self.event, Sample::Event, &mut f)?)
    }
}

/// The player's publishers: telemetry and events only (never setpoints or commands).
#[derive(Debug)]
pub struct PlayerPorts {
    telemetry: Pub<Telemetry>,
    event: Pub<Event>,
}

impl PlayerPorts {
    pub fn open(node: &IpcNode, names: &ServiceNames) -> Result<Self, PortError> {
        Ok(Self {
            telemetry: publisher(node, names, Stream::Telemetry)?,
            event: publisher(node, names, Stream::Event)?,
        })
    }

    pub fn publish_telemetry(&self, t: &Telemetry) -> Result<(), PortError> {
        self.telemetry
            .send_copy(*t)
            .map(|_| ())
            .map_err(|e| err("send", "telemetry", e))
    }

    pub fn publish_event(&self, e: &Event) -> Result<(), PortError> {
        self.event
            .send_copy(*e)
            .map(|_| ())
            .map_err(|x| err("send", "event", x))
    }
}
