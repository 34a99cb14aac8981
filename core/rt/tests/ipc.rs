//! The ports in one process: a command reaches the core, the tick's outputs reach the drive
//! and the clients, feedback reaches the core. Own iceoryx2 prefix; no timing asserts.

mod support;

use cdpr_msgs::{DriveFeedback, EventKind, OperatorCommand, ServiceNames, Telemetry};
use cdpr_rt::ipc::{node, ClientPorts, CorePorts, DrivePorts};
use cdpr_rt::{TickInputs, TickOutputs};
use cdpr_testing::isolated_config;

#[test]
fn a_command_through_the_ports_moves_the_setpoint_the_drive_receives() {
    let config = isolated_config("rtipc").unwrap();
    let names = ServiceNames::new("iptest").unwrap();
    let core_node = node("core", &config).unwrap();
    let drive_node = node("drive", &config).unwrap();
    let client_node = node("client", &config).unwrap();
    let core = CorePorts::open(&core_node, &names).unwrap();
    let drive = DrivePorts::open(&drive_node, &names, false).unwrap();
    let client = ClientPorts::open(&client_node, &names).unwrap();

    let mut rig = support::Rig::new();
    let mut out = TickOutputs::default();
    let mut fb = rig.feedback;
    let mut cmds = [OperatorCommand::default(); 8];
    let mut feedback: Option<DriveFeedback> = None;
    let mut setpoint = None;
    let mut telemetry: Option<Telemetry> = None;
    let mut events = Vec::new();
    let mut x0 = None;
    for k in 1..=300u32 {
        let now = u64::from(k) * support::MS;
        let c = OperatorCommand::new("client", k, now)
            .unwrap()
            .velocity([0.1, 0.0, 0.0], [0.0; 3], [0.0; 3]);
        client.send_command(&c).unwrap();
        fb.sequence = k;
        fb.timestamp_ns = now;
        drive.publish_feedback(&fb).unwrap();

        let n = core.receive_commands(&mut cmds).unwrap();
        assert_eq!(n, 1);
        core.receive_feedback(&mut feedback).unwrap();
        let inputs = TickInputs {
            commands: &cmds[..n],
            feedback: feedback.as_ref(),
            last_compute_ns: 0,
        };
        rig.tick.step(now, &inputs, &mut out);
        core.publish(&out).unwrap();

        assert!(drive.receive_setpoint(&mut setpoint).unwrap());
        let sp = setpoint.unwrap();
        if sp.enabled() {
            fb.motor_positions = sp.motor_positions;
        }
        assert!(client.receive_telemetry(&mut telemetry).unwrap());
        x0.get_or_insert(telemetry.unwrap().commanded_position[0]);
        while let Some(e) = client.receive_event().unwrap() {
            events.push(e);
        }
    }
    let t = telemetry.unwrap();
    assert_eq!(t.safety_state(), Ok(cdpr_msgs::SafetyState::Ok));
    assert!(t.commanded_position[0] - x0.unwrap() > 0.02);
    assert_eq!(t.source(), Some("client"));
    assert!(events.iter().any(|e| e.kind() == Ok(EventKind::ControlChanged)));
    assert!(events.iter().any(|e| e.kind() == Ok(EventKind::SafetyChanged)));
}
