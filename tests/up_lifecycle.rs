//! `cdpr up` killed with SIGKILL must not leave its core, drive and bridge
//! running under init (the old code did: a second `cdpr up` then read the old system's
//! telemetry and failed on the port); the children stop in a controlled way, the core
//! braking the robot. And `cdpr up` refuses, with a clear message, to start beside a live
//! system of the same robot and prefix.

mod support;

use support::{temp_dir, wait_for, Proc};

fn up(dir: &std::path::Path, name: &str, prefix: &str, endpoint: &str) -> Proc {
    let logs = dir.join(format!("{name}-children"));
    Proc::spawn(
        name,
        &[
            "up",
            "--headless",
            "-l",
            endpoint,
            "--iceoryx-prefix",
            prefix,
            "--log-dir",
            logs.to_str().unwrap(),
        ],
        dir,
    )
}

fn live(prefix: &str, role: &str) -> usize {
    let config = cdpr_rt::ipc::config(Some(prefix)).unwrap();
    let names = cdpr_rt::msgs::ServiceNames::new("creator").unwrap();
    cdpr_rt::ipc::live_nodes(&cdpr_rt::run::node_name(role, &names), &config).unwrap()
}

#[test]
fn a_killed_up_stops_its_children_and_a_second_up_beside_a_live_one_refuses() {
    let dir = temp_dir("up-lifecycle");
    let ice = cdpr_testing::isolated_config("up-lifecycle").unwrap();
    let prefix = ice.global.prefix.to_string();
    let mut first = up(&dir, "up1", &prefix, "tcp/127.0.0.1:18302");
    wait_for("the first `cdpr up` to be ready", || {
        first.log().contains("Ctrl-C stops everything").then_some(())
    });
    assert_eq!(live(&prefix, cdpr_rt::run::CORE_NODE), 1);

    // Another port, the same robot and prefix: refused, saying why, starting nothing.
    let mut second = up(&dir, "up2", &prefix, "tcp/127.0.0.1:18303");
    assert!(
        !second.wait_exit(),
        "a second `cdpr up` started beside a live one"
    );
    let log = second.log();
    assert!(
        log.contains("already running") && log.contains("creator") && log.contains(&prefix),
        "{log}"
    );
    assert_eq!(live(&prefix, cdpr_rt::run::CORE_NODE), 1);

    // SIGKILL: nothing of `cdpr up` runs to stop the children, the kernel tells them.
    first.signal("KILL");
    assert!(!first.wait_exit());
    wait_for("the orphaned core and drive to stop", || {
        (live(&prefix, cdpr_rt::run::CORE_NODE) == 0 && live(&prefix, cdpr_rt::run::DRIVE_NODE) == 0)
            .then_some(())
    });
    let core_log = dir.join("up1-children").join("core.log");
    wait_for("the core's brake line", || {
        std::fs::read_to_string(&core_log)
            .unwrap_or_default()
            .contains("core stopped: robot at rest, brake applied")
            .then_some(())
    });
    let bridge_log = dir.join("up1-children").join("bridge.log");
    wait_for("the bridge's stop line", || {
        std::fs::read_to_string(&bridge_log)
            .unwrap_or_default()
            .contains("bridge stopped")
            .then_some(())
    });

    // And the robot can be brought up again at once.
    let mut again = up(&dir, "up3", &prefix, "tcp/127.0.0.1:18302");
    wait_for("`cdpr up` again", || {
        again.log().contains("Ctrl-C stops everything").then_some(())
    });
    assert!(again.stop("INT"), "{}", again.log());
}
