//! Real iceoryx2 in one process: the payloads travel through shared memory intact, services
//! carry the versioned type names, and `isolated_config` really isolates.
//!
//! Every test makes its own config, so the tests run in parallel (and alongside other test
//! binaries) without sharing a service. No timing assertions.

use std::time::Duration;

use cdpr_msgs::{OperatorCommand, ServiceNames, Telemetry};
use cdpr_testing::isolated_config;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::waitset::WaitSetRunResult;

fn node(config: &iceoryx2::config::Config) -> Node<ipc::Service> {
    NodeBuilder::new()
        .config(config)
        .create::<ipc::Service>()
        .expect("node")
}

fn sample_telemetry() -> Telemetry {
    let mut t = Telemetry {
        timestamp_ns: 123_456_789,
        sequence: 42,
        mode: cdpr_msgs::CommandMode::Velocity.code(),
        safety_state: cdpr_msgs::SafetyState::Ok.code(),
        overruns: 3,
        theta_e: 0.0123,
        tension_margin: 17.5,
        period_ns: 1_000_000,
        jitter_ns: 12_000,
        compute_ns: 80_000,
        ..Telemetry::default()
    };
    t.source_id[..6].copy_from_slice(b"bridge");
    for i in 0..8 {
        t.tensions[i] = 40.0 + i as f64;
        t.motor_positions_commanded[i] = -0.1 * i as f64;
    }
    t.commanded_position = [2.0, 1.75, 2.0];
    t.set(Telemetry::FEASIBLE | Telemetry::COMPENSATION_ACTIVE, true);
    t
}

#[test]
fn telemetry_and_command_round_trip_through_shared_memory() {
    let config = isolated_config("ipc").unwrap();
    let node = node(&config);
    let names = ServiceNames::new("test").unwrap();

    let telemetry = node
        .service_builder(names.telemetry())
        .publish_subscribe::<Telemetry>()
        .open_or_create()
        .expect("telemetry service");
    let command = node
        .service_builder(names.command())
        .publish_subscribe::<OperatorCommand>()
        .open_or_create()
        .expect("command service");

    // The service records the versioned name, size and alignment peers are checked against.
    let details = telemetry.static_config().message_type_details();
    assert_eq!(details.payload.type_name().to_string(), Telemetry::TYPE_NAME);
    assert_eq!(details.payload.size(), Telemetry::SIZE);
    assert_eq!(details.payload.alignment(), 8);

    let t_pub = telemetry.publisher_builder().create().unwrap();
    let t_sub = telemetry.subscriber_builder().create().unwrap();
    let c_pub = command.publisher_builder().create().unwrap();
    let c_sub = command.subscriber_builder().create().unwrap();

    let sent_t = sample_telemetry();
    t_pub.loan_uninit().unwrap().write_payload(sent_t).send().unwrap();

    let sent_c =
        OperatorCommand::new("tui", 9, 555)
            .unwrap()
            .velocity([0.1, 0.0, -0.1], [0.0; 3], [0.0, 0.0, 1.5]);
    c_pub.loan_uninit().unwrap().write_payload(sent_c).send().unwrap();

    let got_t = t_sub.receive().unwrap().expect("a telemetry sample");
    assert_eq!(*got_t.payload(), sent_t);
    assert_eq!(got_t.source(), Some("bridge"));
    assert!(got_t.has(Telemetry::FEASIBLE));
    assert!(t_sub.receive().unwrap().is_none());

    let got_c = c_sub.receive().unwrap().expect("a command sample");
    assert_eq!(*got_c, sent_c);
    assert_eq!(got_c.source(), Some("tui"));
}

#[test]
fn isolated_configs_do_not_share_services() {
    let names = ServiceNames::new("shared").unwrap();
    let (a, b) = (isolated_config("ipc").unwrap(), isolated_config("ipc").unwrap());
    let (node_a, node_b) = (node(&a), node(&b));

    let _telemetry = node_a
        .service_builder(names.telemetry())
        .publish_subscribe::<Telemetry>()
        .open_or_create()
        .unwrap();
    // Same name, other payload, other config: a different service, so no conflict.
    let _other = node_b
        .service_builder(names.telemetry())
        .publish_subscribe::<OperatorCommand>()
        .open_or_create()
        .expect("isolated configs must not see each other's services");

    // Control: within one config the type check does refuse the other payload.
    let clash = node_a
        .service_builder(names.telemetry())
        .publish_subscribe::<OperatorCommand>()
        .open_or_create();
    assert!(
        matches!(
            clash,
            Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::IncompatibleTypes
            ))
        ),
        "{clash:?}"
    );
}

#[test]
fn event_service_wakes_a_waitset() {
    let config = isolated_config("ipc").unwrap();
    let node = node(&config);
    let names = ServiceNames::new("test").unwrap();

    // An event service may share the pub-sub service's name: services are keyed by name
    // and messaging pattern.
    let _pubsub = node
        .service_builder(names.feedback())
        .publish_subscribe::<cdpr_msgs::DriveFeedback>()
        .open_or_create()
        .unwrap();
    let event = node
        .service_builder(names.feedback())
        .event()
        .open_or_create()
        .unwrap();
    let listener = event.listener_builder().create().unwrap();
    let notifier = event.notifier_builder().create().unwrap();

    notifier.notify_with_custom_event_id(EventId::new(3)).unwrap();

    let waitset = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let guard = waitset.attach_notification(&listener).unwrap();
    let mut ids = Vec::new();
    let result = waitset
        .wait_and_process_once_with_timeout(
            |attachment| {
                if attachment.has_event_from(&guard) {
                    listener.try_wait(|e| ids.push(e.id.as_value())).unwrap();
                }
                CallbackProgression::Continue
            },
            Duration::from_secs(10),
        )
        .unwrap();
    assert_eq!(result, WaitSetRunResult::AllEventsHandled);
    assert_eq!(ids, [3]);
}

/// Names of the shared-memory files of `prefix` (Linux keeps POSIX shm in `/dev/shm`).
fn shm_files(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .map(|dir| {
            dir.filter_map(|e| e.ok()?.file_name().into_string().ok())
                .filter(|name| name.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn isolated_config_leaves_no_shared_memory_behind() {
    if !std::path::Path::new("/dev/shm").is_dir() {
        return; // not Linux: nothing to check
    }
    let config = isolated_config("leak").unwrap();
    let prefix = config.global.prefix.to_string();
    {
        let node = node(&config);
        let names = ServiceNames::new("test").unwrap();
        let service = node
            .service_builder(names.event())
            .publish_subscribe::<cdpr_msgs::Event>()
            .open_or_create()
            .unwrap();
        let _publisher = service.publisher_builder().create().unwrap();
        assert!(
            !shm_files(&prefix).is_empty(),
            "the check below would prove nothing"
        );
    }
    drop(config);
    assert_eq!(shm_files(&prefix), Vec::<String>::new());
}
