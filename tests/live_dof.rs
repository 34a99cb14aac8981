//! Every degree of freedom, end to end, against the ground truth: `cdpr up --headless`
//! (core, simulated drive and bridge as separate processes), a remote operator over Zenoh
//! commanding one DOF at a time (plate vx, vy, vz; sphere ωx, ωy, ωz in F0; both signs), and
//! the simulated drive's `truth` stream (iceoryx2) saying what the robot really did. This is
//! the test that sees what an operator sees: the live sphere rates once came out rotated by a
//! fixed 180° while every unit test passed.
//!
//! The plate's rotation is not commandable (8 motors for 9 degrees of freedom: it settles at
//! its equilibrium), so it is checked only as a DOF that must follow from the others.
//!
//! Bounds, and why:
//! - the commanded DOF's mean rate over the settled window within 5 % of the command;
//! - the other translation rates below 2 mm/s (the equilibrium's own drift along the path);
//! - the other sphere rates below 0.02 rad/s while the plate translates (the plate turns as
//!   its equilibrium changes along the path and the wheels compensate it) and below 5 % of
//!   the command while the sphere turns (the gyro's bias, the estimate's encoder noise).

mod support;

use cdpr_rt::msgs::Truth;
use cdpr_zenoh::{Client, Role, ZenohOptions};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use support::truth::{read_truth, Log};
use support::{temp_dir, wait_for, Proc};

/// Mean plate velocity and sphere angular velocity over the samples received in `[from, to]`.
fn rates(log: &Log, from: Instant, to: Instant) -> ([f64; 3], [f64; 3], usize) {
    let log = log.lock().unwrap();
    let w: Vec<&Truth> = log
        .iter()
        .filter(|(t, _)| *t >= from && *t <= to)
        .map(|(_, s)| s)
        .collect();
    assert!(w.len() > 100, "only {} truth samples in the window", w.len());
    let (a, b) = (w[0], w[w.len() - 1]);
    let dt = (b.timestamp_ns - a.timestamp_ns) as f64 * 1e-9;
    let v = std::array::from_fn(|i| (b.plate_position[i] - a.plate_position[i]) / dt);
    let n = w.len() as f64;
    let omega = std::array::from_fn(|i| w.iter().map(|s| s.sphere_angular_velocity[i]).sum::<f64>() / n);
    (v, omega, w.len())
}

#[test]
fn every_dof_moves_the_real_robot_as_commanded() {
    let dir = temp_dir("live-dof");
    let ep = "tcp/127.0.0.1:18301";
    let ice = cdpr_testing::isolated_config("live-dof").unwrap();
    let prefix = ice.global.prefix.to_string();
    let logs = dir.join("children");
    let mut up = Proc::spawn(
        "up",
        &[
            "up",
            "--headless",
            "-l",
            ep,
            "--iceoryx-prefix",
            &prefix,
            "--log-dir",
            logs.to_str().unwrap(),
        ],
        &dir,
    );
    wait_for("`cdpr up` to be ready", || {
        up.log().contains("Ctrl-C stops everything").then_some(())
    });
    let log: Log = Arc::default();
    let stop = Arc::new(AtomicBool::new(false));
    let reader = read_truth(prefix.clone(), "creator", log.clone(), stop.clone());
    wait_for("the simulated drive's truth stream", || {
        (!log.lock().unwrap().is_empty()).then_some(())
    });

    let config = ZenohOptions::connect_to(ep).build(Role::Client).unwrap();
    let op = Arc::new(Client::connect(config, "creator", Some("dof")).unwrap());
    // Drained on a thread: a full subscriber channel would block the session's receiver.
    let remote_truth = op.truth().unwrap();
    let remote_log = Arc::new(std::sync::Mutex::new(Vec::new()));
    let remote_stop = Arc::new(AtomicBool::new(false));
    let remote_reader = {
        let (log, stop) = (remote_log.clone(), remote_stop.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                if let Some(t) = remote_truth.recv_timeout(Duration::from_millis(50)) {
                    log.lock().unwrap().push(t);
                }
            }
        })
    };
    let guard = op.keep_control(2.0).unwrap();
    let stream = |lin: [f64; 3], sph: [f64; 3], secs: f64| {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs_f64(secs) {
            op.velocity(lin, sph).unwrap();
            std::thread::sleep(Duration::from_millis(40));
        }
    };
    let mut report = Vec::new();
    let mut failures = Vec::new();
    let cases: Vec<(&str, [f64; 3], [f64; 3])> = {
        let mut c = Vec::new();
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            for sign in [1.0, -1.0] {
                let mut v = [0.0; 3];
                v[axis] = 0.05 * sign;
                c.push((*name, v, [0.0; 3]));
            }
        }
        for (axis, name) in ["wx", "wy", "wz"].iter().enumerate() {
            for sign in [1.0, -1.0] {
                let mut w = [0.0; 3];
                w[axis] = 0.5 * sign;
                c.push((*name, [0.0; 3], w));
            }
        }
        c
    };
    for (name, v, w) in &cases {
        // 0.6 s to reach the rate and settle (shaping at 1 m/s², 4 rad/s²), then a
        // 0.8 s window; then a stop.
        stream(*v, *w, 0.6);
        let from = Instant::now();
        stream(*v, *w, 0.8);
        let to = Instant::now();
        stream([0.0; 3], [0.0; 3], 0.5);
        let (pv, sw, n) = rates(&log, from, to);
        report.push(format!(
            "{name} v={v:?} w={w:?}: plate v {pv:.4?} sphere w {sw:.4?} ({n} samples)"
        ));
        let plate_cmd = v.iter().any(|x| *x != 0.0);
        let (cmd, got) = if plate_cmd { (v, &pv) } else { (w, &sw) };
        let axis = cmd.iter().position(|x| *x != 0.0).unwrap();
        if (got[axis] - cmd[axis]).abs() > 0.05 * cmd[axis].abs() {
            failures.push(format!("{name}: commanded {} got {}", cmd[axis], got[axis]));
        }
        for i in 0..3 {
            let plate_bound = 0.002;
            let sphere_bound = if plate_cmd { 0.02 } else { 0.05 * 0.5 };
            if (!plate_cmd || i != axis) && pv[i].abs() > plate_bound {
                failures.push(format!("{name}: plate v[{i}] = {} (bound {plate_bound})", pv[i]));
            }
            if (plate_cmd || i != axis) && sw[i].abs() > sphere_bound {
                failures.push(format!(
                    "{name}: sphere w[{i}] = {} (bound {sphere_bound})",
                    sw[i]
                ));
            }
        }
    }
    drop(guard);
    // The same truth reaches a remote observer over Zenoh (decimated), decodable and close
    // to what the drive published locally.
    // The remote reader stops first: whatever it got, the local one has read too.
    remote_stop.store(true, Ordering::Relaxed);
    remote_reader.join().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, Ordering::Relaxed);
    reader.join().unwrap();
    let remote: Vec<Truth> = remote_log
        .lock()
        .unwrap()
        .iter()
        .map(|j| Truth::try_from(j).expect("a decodable truth over Zenoh"))
        .collect();
    assert!(remote.len() > 100, "{} truth samples over Zenoh", remote.len());
    let local = log.lock().unwrap();
    let mut found = 0;
    for t in &remote {
        t.validate(1e-6).expect("a valid truth over Zenoh");
        if let Some((_, l)) = local
            .iter()
            .find(|(_, l)| l.feedback_sequence == t.feedback_sequence)
        {
            found += 1;
            assert_eq!(
                l.plate_position, t.plate_position,
                "the same sample, other values"
            );
        }
    }
    // The local reader can lose a sample when the machine starves it (128-sample buffer).
    assert!(
        found * 10 >= remote.len() * 9,
        "{found} of {} remote samples seen locally",
        remote.len()
    );
    drop(local);

    assert!(up.stop("INT"), "{}", up.log());
    eprintln!("{}", report.join("\n"));
    assert!(
        failures.is_empty(),
        "{}\n\n{}",
        failures.join("\n"),
        report.join("\n")
    );
}
