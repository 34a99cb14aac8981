//! The simulated drive's ground truth (`truth` stream, iceoryx2), read on a thread into a
//! log of (arrival time, sample): what the robot really did, for end-to-end checks.

use cdpr_rt::msgs::{ServiceNames, Truth};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Truth samples with the wall time they were received.
pub type Log = Arc<Mutex<Vec<(Instant, Truth)>>>;

/// Reads `robot`'s truth on `prefix` into `log` until `stop`; every sample is validated.
pub fn read_truth(
    prefix: String,
    robot: &str,
    log: Log,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    let names = ServiceNames::new(robot).unwrap();
    std::thread::spawn(move || {
        let config = cdpr_rt::ipc::config(Some(&prefix)).unwrap();
        let node = cdpr_rt::ipc::node("truth-reader", &config).unwrap();
        let port = cdpr_rt::ipc::TruthPort::open(&node, &names).unwrap();
        while !stop.load(Ordering::Relaxed) {
            while let Some(t) = port.receive().unwrap() {
                t.validate(1e-6).expect("a valid truth sample");
                log.lock().unwrap().push((Instant::now(), t));
            }
            std::thread::sleep(Duration::from_micros(500));
        }
    })
}
