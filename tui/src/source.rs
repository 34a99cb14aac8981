//! Where the UI's data comes from ([`DataSource`]) and where its commands go
//! ([`CommandSink`]), as traits so the app loop does not care whether it reads iceoryx2 on
//! this host, a Zenoh session, or a recording, and so tests can drive it with a script.
//!
//! [`IceoryxSource`] reads telemetry and events locally. It deliberately sends nothing:
//! operator commands go through the Zenoh bridge, whose arbitration decides who is in
//! control; publishing straight onto the core's command service would bypass it.

use cdpr_msgs::{Event, ServiceNames, Telemetry, Truth};

use crate::action::Outgoing;
use crate::state::ControlInfo;

/// One thing a source has to report.
///
/// Telemetry is carried inline although it dwarfs the other variants: it is nearly every
/// update, and boxing it would allocate per sample.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Update {
    Telemetry(Telemetry),
    /// An event of the core (numbered and stamped by it).
    Event(Event),
    /// An announcement of the Zenoh bridge's own: its numbering and clock, and its
    /// sentence (see [`crate::eventlog`]).
    Announced {
        event: Event,
        message: String,
    },
    /// The recording player's report of itself (`cdpr play --tui`).
    Player(crate::state::PlayerStatus),
    /// The simulated drive's ground truth (local iceoryx2 source, simulated robot only).
    Truth(Truth),
    Control(ControlInfo),
    /// A control request was refused (or could not be made): why, for the header.
    ControlRefused(String),
    /// The source's link went up (`true`) or down.
    Connection(bool),
}

/// A failure of a source or a sink.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error(transparent)]
    Ipc(#[from] cdpr_rt::ipc::IpcError),
    /// This UI has no command link (a monitor): nothing can be sent.
    #[error("no command link: this UI is display only")]
    NoCommandLink,
    #[error("{0}")]
    Other(String),
}

/// A source of telemetry, events and control reports. Polled from the UI thread; it must
/// not block.
pub trait DataSource {
    /// Appends everything that arrived since the last poll to `out`, oldest first. A
    /// source may coalesce telemetry (only the newest sample matters to a display).
    fn poll(&mut self, out: &mut Vec<Update>) -> Result<(), SourceError>;
    /// One line for the header: what and where, e.g. `iceoryx2 cdpr/sim`.
    fn describe(&self) -> String;
}

/// Where the console's commands go.
pub trait CommandSink {
    fn send(&mut self, o: &Outgoing) -> Result<(), SourceError>;
}

/// The sink of a monitor: refuses everything, so the UI says so rather than pretending an
/// e-stop went out.
#[derive(Debug, Clone, Copy, Default)]
pub struct NullSink;

impl CommandSink for NullSink {
    fn send(&mut self, _o: &Outgoing) -> Result<(), SourceError> {
        Err(SourceError::NoCommandLink)
    }
}

type PollFn = dyn FnMut(&mut Vec<Update>) -> Result<(), SourceError>;

/// Telemetry and events of the local core over iceoryx2 (`cdpr_rt::ipc::ClientPorts`).
///
/// iceoryx2 `ipc::Service` ports are not `Send`: make and poll this on the UI thread.
pub struct IceoryxSource {
    /// Polls the ports. The node and the ports live inside this closure so that this crate
    /// does not have to name iceoryx2's types (it depends on `cdpr-rt`, not on iceoryx2).
    poll: Box<PollFn>,
    describe: String,
}

impl std::fmt::Debug for IceoryxSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IceoryxSource")
            .field("describe", &self.describe)
            .finish()
    }
}

impl IceoryxSource {
    /// Opens the client ports of `names` on a node of the iceoryx2 domain `prefix` (the
    /// global config when `None`).
    pub fn open(names: &ServiceNames, prefix: Option<&str>) -> Result<Self, SourceError> {
        let config = cdpr_rt::ipc::config(prefix)?;
        Self::open_with_config(names, &config, prefix.unwrap_or("default"))
    }

    /// Like [`Self::open`] with an explicit config (tests: `cdpr_testing::isolated_config`);
    /// `domain` names it in `describe`.
    pub fn open_with_config(
        names: &ServiceNames,
        config: &cdpr_rt::ipc::Config,
        domain: &str,
    ) -> Result<Self, SourceError> {
        let node = cdpr_rt::ipc::node("cdpr-tui", config)?;
        let ports = cdpr_rt::ipc::ClientPorts::open(&node, names)?;
        let truth = cdpr_rt::ipc::TruthPort::open(&node, names)?;
        let mut slot: Option<Telemetry> = None;
        let poll = move |out: &mut Vec<Update>| -> Result<(), SourceError> {
            let _keep_alive = &node;
            // Events first: an e-stop event then the telemetry that shows its effect.
            while let Some(e) = ports.receive_event()? {
                out.push(Update::Event(e));
            }
            // Only the newest truth matters to a display; it goes before the telemetry so
            // that the history pairs each sample with the truth of its time.
            let mut newest = None;
            while let Some(t) = truth.receive()? {
                newest = Some(t);
            }
            if let Some(t) = newest {
                out.push(Update::Truth(t));
            }
            if ports.receive_telemetry(&mut slot)? {
                if let Some(t) = slot {
                    out.push(Update::Telemetry(t));
                }
            }
            Ok(())
        };
        Ok(Self {
            poll: Box::new(poll),
            describe: format!("iceoryx2 {} ({domain})", names.robot()),
        })
    }
}

impl DataSource for IceoryxSource {
    fn poll(&mut self, out: &mut Vec<Update>) -> Result<(), SourceError> {
        (self.poll)(out)
    }

    fn describe(&self) -> String {
        self.describe.clone()
    }
}

/// A source that replays a fixed list of updates once (tests, demos).
#[derive(Debug, Clone, Default)]
pub struct ScriptSource {
    pending: std::collections::VecDeque<Update>,
    /// Updates handed out per poll.
    pub per_poll: usize,
}

impl ScriptSource {
    pub fn new(updates: impl IntoIterator<Item = Update>, per_poll: usize) -> Self {
        Self {
            pending: updates.into_iter().collect(),
            per_poll: per_poll.max(1),
        }
    }

    pub fn is_done(&self) -> bool {
        self.pending.is_empty()
    }
}

impl DataSource for ScriptSource {
    fn poll(&mut self, out: &mut Vec<Update>) -> Result<(), SourceError> {
        for _ in 0..self.per_poll {
            match self.pending.pop_front() {
                Some(u) => out.push(u),
                None => break,
            }
        }
        Ok(())
    }

    fn describe(&self) -> String {
        "script".to_string()
    }
}
