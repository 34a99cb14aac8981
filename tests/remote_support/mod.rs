//! Shared by the cross-process tests of the bridge's safety rules (`bridge_safety.rs`,
//! `bridge_faults.rs`): a core + sim + bridge system on its own iceoryx2 prefix and
//! loopback port, operators, raw Zenoh sessions that speak the wire protocol by hand
//! (to impersonate, or to send what no `Client` would), and bounded waits.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use cdpr_json::{EventJson, TelemetryJson};
use cdpr_zenoh::client::Stream;
use cdpr_zenoh::{Client, Role, ZenohOptions};
use zenoh::{Session, Wait};

use crate::support::{lifting_loops, temp_dir, Proc, TIMEOUT};

pub const ROBOT: &str = "lifting-loops";

/// One system at a time per test binary: each runs a 1 kHz core, a simulated drive and a
/// bridge, and this machine may have two cores; parallel systems would test the scheduler.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

pub fn serial() -> MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner())
}

/// The processes of one system; `args` of each, to restart one.
pub struct System {
    pub sim: Proc,
    pub core: Option<Proc>,
    pub bridge: Proc,
    pub dir: PathBuf,
    pub core_args: Vec<String>,
}

impl System {
    /// core + sim + bridge (listening on `ep`, with `bridge_args`) on prefix `tag`.
    pub fn start(tag: &str, ep: &str, bridge_args: &[&str]) -> Self {
        let dir = temp_dir(tag);
        let ice = cdpr_testing::isolated_config(tag).unwrap();
        let prefix = ice.global.prefix.to_string();
        let cfg = lifting_loops();
        let cfg = cfg.to_str().unwrap().to_string();
        let common: Vec<String> = ["--config", &cfg, "--iceoryx-prefix", &prefix]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let home = ["--home".to_string(), "2,1.75,1.6".to_string()];
        let with = |first: &str, rest: &[String]| -> Vec<String> {
            std::iter::once(first.to_string())
                .chain(common.iter().cloned())
                .chain(rest.iter().cloned())
                .collect()
        };
        let sim_args = with("sim", &home);
        let core_args = with("core", &home);
        let mut bridge_args_all = with("bridge", &["-l".to_string(), ep.to_string()]);
        bridge_args_all.extend(bridge_args.iter().map(|s| s.to_string()));
        let sim = spawn("sim", &sim_args, &dir);
        let core = spawn("core", &core_args, &dir);
        let bridge = spawn("bridge", &bridge_args_all, &dir);
        Self {
            sim,
            core: Some(core),
            bridge,
            dir,
            core_args,
        }
    }

    /// Starts the core again (after it was killed), with the same arguments.
    pub fn restart_core(&mut self, name: &str) {
        self.core = Some(spawn(name, &self.core_args, &self.dir));
    }
}

pub fn spawn(name: &str, args: &[String], dir: &Path) -> Proc {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    Proc::spawn(name, &a, dir)
}

/// A Zenoh client config connecting to `ep` only.
pub fn client_config(ep: &str) -> zenoh::Config {
    ZenohOptions::connect_to(ep).build(Role::Client).unwrap()
}

/// An operator (with its liveliness token) or an observer (`id: None`).
pub fn operator(ep: &str, id: Option<&str>) -> Arc<Client> {
    Arc::new(Client::connect(client_config(ep), ROBOT, id).unwrap())
}

/// An observer's telemetry and events, each on a session of its own: a stream that is not
/// drained fills its channel, and a full channel stalls the whole session's reception (so
/// events waited for on one session must not share it with undrained telemetry).
pub struct Watch {
    pub state: Stream<TelemetryJson>,
    pub events: Stream<EventJson>,
    pub client: Arc<Client>,
    _events_client: Arc<Client>,
}

impl Watch {
    pub fn new(ep: &str) -> Self {
        let client = operator(ep, None);
        let events_client = operator(ep, None);
        Self {
            state: client.state().unwrap(),
            events: events_client.events().unwrap(),
            client,
            _events_client: events_client,
        }
    }
}

/// A bare session: no liveliness token, no control token, nothing but what the test sends.
pub fn raw_session(ep: &str) -> Session {
    zenoh::open(client_config(ep)).wait().unwrap()
}

pub fn key(suffix: &str) -> String {
    format!("cdpr/{ROBOT}/{suffix}")
}

/// A put on `cdpr/<robot>/<suffix>` from `s`, with `attachment` if given.
pub fn raw_put(s: &Session, suffix: &str, payload: &[u8], attachment: Option<&str>) {
    let mut put = s.put(key(suffix), payload.to_vec());
    if let Some(a) = attachment {
        put = put.attachment(a.as_bytes().to_vec());
    }
    put.wait().unwrap();
}

/// A query on `cdpr/<robot>/<suffix>` from `s`; the first reply's payload as JSON.
pub fn raw_query(s: &Session, suffix: &str, payload: &str, attachment: Option<&str>) -> serde_json::Value {
    let mut get = s
        .get(key(suffix))
        .payload(payload.as_bytes().to_vec())
        .timeout(Duration::from_secs(3));
    if let Some(a) = attachment {
        get = get.attachment(a.as_bytes().to_vec());
    }
    let replies = get.wait().unwrap();
    let reply = replies.recv().expect("a reply from the bridge");
    let sample = reply.into_result().expect("an ok reply");
    serde_json::from_slice(&sample.payload().to_bytes()).unwrap()
}

/// Newest telemetry satisfying `f`, doing `each` between polls.
pub fn state_until(
    s: &Stream<TelemetryJson>,
    what: &str,
    mut each: impl FnMut(),
    mut f: impl FnMut(&TelemetryJson) -> bool,
) -> TelemetryJson {
    let start = Instant::now();
    loop {
        each();
        if let Some(t) = s.recv_timeout(Duration::from_millis(50)) {
            if f(&t) {
                return t;
            }
        }
        assert!(start.elapsed() < TIMEOUT, "timed out waiting for {what}");
    }
}

/// The next event satisfying `f`, waiting at most `timeout`.
pub fn event_within(
    s: &Stream<EventJson>,
    timeout: Duration,
    what: &str,
    mut f: impl FnMut(&EventJson) -> bool,
) -> EventJson {
    let start = Instant::now();
    loop {
        if let Some(e) = s.recv_timeout(Duration::from_millis(50)) {
            if f(&e) {
                return e;
            }
        }
        assert!(start.elapsed() < timeout, "timed out waiting for event: {what}");
    }
}

/// The next event satisfying `f`, waiting at most [`TIMEOUT`].
pub fn event_until(s: &Stream<EventJson>, what: &str, f: impl FnMut(&EventJson) -> bool) -> EventJson {
    event_within(s, TIMEOUT, what, f)
}

/// The newest sample now (or the next one if none is queued).
pub fn newest(s: &Stream<TelemetryJson>) -> TelemetryJson {
    match s.drain().pop() {
        Some(t) => t,
        None => state_until(s, "telemetry", || {}, |_| true),
    }
}

/// Drives `op` (holding control) until the commanded x has moved 1 cm.
pub fn drive_a_little(op: &Client, state: &Stream<TelemetryJson>) {
    let x0 = newest(state).commanded_position[0];
    state_until(
        state,
        "the holder's motion",
        || op.velocity([0.1, 0.0, 0.0], [0.0; 3]).unwrap(),
        |t| t.safety_state == "ok" && t.commanded_position[0] - x0 > 0.01,
    );
}

/// Largest distance between two commanded positions.
pub fn moved(a: &TelemetryJson, b: &TelemetryJson) -> f64 {
    let d: f64 = (0..3)
        .map(|i| (a.commanded_position[i] - b.commanded_position[i]).powi(2))
        .sum();
    d.sqrt()
}
