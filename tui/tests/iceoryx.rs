//! `IceoryxSource` against a real (isolated) iceoryx2 domain: telemetry published by core
//! ports arrives as `Update::Telemetry`, coalesced to the newest.

use cdpr_msgs::{ServiceNames, Telemetry};
use cdpr_rt::ipc::{node, CorePorts};
use cdpr_rt::TickOutputs;
use cdpr_testing::isolated_config;
use cdpr_tui::{DataSource, IceoryxSource, Update};

#[test]
fn telemetry_arrives_through_the_client_ports() {
    let cfg = isolated_config("tui").unwrap();
    let names = ServiceNames::new("tuitest").unwrap();
    let core_node = node("core", &cfg).unwrap();
    let core = CorePorts::open(&core_node, &names).unwrap();
    let mut src = IceoryxSource::open_with_config(&names, &cfg, "test").unwrap();
    assert!(src.describe().contains("tuitest"), "{}", src.describe());

    let mut out = Vec::new();
    src.poll(&mut out).unwrap();
    assert!(out.is_empty(), "{out:?}");

    let mut o = TickOutputs::default();
    for seq in 1..=3 {
        o.telemetry = Telemetry {
            sequence: seq,
            ..Telemetry::default()
        };
        core.publish(&o).unwrap();
    }
    src.poll(&mut out).unwrap();
    let tel: Vec<u32> = out
        .iter()
        .filter_map(|u| match u {
            Update::Telemetry(t) => Some(t.sequence),
            _ => None,
        })
        .collect();
    assert_eq!(tel, vec![3], "only the newest sample: {out:?}");
}
