//! An operator on iceoryx2 (no bridge): publishes commands and watches telemetry.

use super::TIMEOUT;
use cdpr_rt::ipc::ClientPorts;
use cdpr_rt::msgs::{OperatorCommand, Telemetry};
use std::time::{Duration, Instant};

/// Sends `command()` (if any) every 5 ms until `done` holds for the newest telemetry
/// (bounded by [`TIMEOUT`]); returns that telemetry.
pub fn until(
    client: &ClientPorts,
    mut command: impl FnMut() -> Option<OperatorCommand>,
    what: &str,
    mut done: impl FnMut(&Telemetry) -> bool,
) -> Telemetry {
    let start = Instant::now();
    let mut t = None;
    loop {
        if let Some(c) = command() {
            client.send_command(&c).unwrap();
        }
        client.receive_telemetry(&mut t).unwrap();
        if let Some(s) = t.as_ref().filter(|s| done(s)) {
            return *s;
        }
        assert!(
            start.elapsed() < TIMEOUT,
            "timed out waiting for {what}; last {t:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}
