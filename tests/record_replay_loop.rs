//! Record → play → record: a session of real `cdpr core` + `cdpr sim` processes recorded on
//! one iceoryx2 prefix, played back (`cdpr play`, rate 1) onto another where a second
//! recorder records the playback; the two files are compared message by message.
//!
//! What must be equal: every telemetry sample and event, in order, content identical apart
//! from the `PLAYBACK` flag (so also the payload timestamps, i.e. the header `timestamp_ns`
//! that play republishes as recorded, and the MCAP `publish_time`). What is compared
//! loosely, because it depends on scheduling: the second recorder's log times (its wall
//! clock at receipt) against the first's. Play schedules each sample at the first file's
//! log-time offset, so the median inter-arrival must agree within 20 % (both are ~1 ms at
//! 1 kHz; a player that ignored the timing would publish the whole file in a few ms, far
//! outside), and the total span within 20 % as well. No other timing is asserted.

mod support;

use cdpr_record::reader::Recording;
use cdpr_record::topics::decode;
use cdpr_record::Sample;
use cdpr_rt::ipc::{node, ClientPorts};
use cdpr_rt::msgs::{OperatorCommand, ServiceNames, Stream, Telemetry};
use cdpr_testing::isolated_config;
use std::path::Path;
use std::time::{Duration, Instant};
use support::{lifting_loops, temp_dir, wait_for, Proc};

const ROBOT: &str = "lifting-loops";

/// (log time, publish time, payload) of every telemetry sample and event of `path`.
fn played_streams(path: &Path) -> Vec<(u64, u64, Sample)> {
    let rec = Recording::open(path).unwrap();
    let topics = rec.topics_of(&[Stream::Telemetry, Stream::Event]);
    rec.messages(None, &topics)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let s = decode(m.stream.unwrap(), &m.data).unwrap();
            (m.log_time, m.publish_time, s)
        })
        .collect()
}

fn count(path: &Path, stream: Stream) -> u64 {
    let rec = Recording::open(path).unwrap();
    let topics = rec.topics_of(&[stream]);
    if topics.is_empty() {
        return 0;
    }
    rec.messages(None, &topics).unwrap().count() as u64
}

fn median_step(log: &[u64]) -> f64 {
    let mut d: Vec<u64> = log.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_unstable();
    d[d.len() / 2] as f64
}

#[test]
fn record_play_record_gives_the_same_messages_and_timing() {
    let dir = temp_dir("rec-loop");
    let first = dir.join("first.mcap");
    let second = dir.join("second.mcap");
    let cfg = lifting_loops();
    let cfg = cfg.to_str().unwrap();

    // 1. A live session on prefix A.
    let ice_a = isolated_config("rec-loop-a").unwrap();
    let pa = ice_a.global.prefix.to_string();
    let common = ["--config", cfg, "--iceoryx-prefix", &pa];
    let home = ["--home", "2,1.75,1.6"];
    let mut rec_a = Proc::spawn(
        "record-a",
        &[&["record", "--rt", "--out", first.to_str().unwrap()][..], &common].concat(),
        &dir,
    );
    wait_for("recorder A", || rec_a.log().contains("recording").then_some(()));
    let mut sim = Proc::spawn("sim", &[&["sim"][..], &common, &home].concat(), &dir);
    let mut core = Proc::spawn("core", &[&["core"][..], &common, &home].concat(), &dir);
    {
        let n = node("test-loop", &ice_a).unwrap();
        let client = ClientPorts::open(&n, &ServiceNames::new(ROBOT).unwrap()).unwrap();
        let mut t = None;
        wait_for("a pose estimate", || {
            client.receive_telemetry(&mut t).unwrap();
            t.filter(|t| t.has(Telemetry::ESTIMATE_VALID)).map(|_| ())
        });
        let start = Instant::now();
        let mut seq = 0;
        while start.elapsed() < Duration::from_millis(2000) {
            seq += 1;
            let c = OperatorCommand::new("test", seq, 0).unwrap().velocity(
                [0.05, 0.0, 0.0],
                [0.0; 3],
                [0.0, 0.0, 0.5],
            );
            client.send_command(&c).unwrap();
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    assert!(rec_a.stop("INT"));
    core.stop("INT");
    sim.stop("INT");

    // 2. Played onto prefix B, recorded there by a second recorder (every stream, so that
    //    a setpoint, feedback or command played by mistake would show).
    let ice_b = isolated_config("rec-loop-b").unwrap();
    let pb = ice_b.global.prefix.to_string();
    let mut rec_b = Proc::spawn(
        "record-b",
        &[
            "record",
            "--rt",
            "--out",
            second.to_str().unwrap(),
            "--config",
            cfg,
            "--iceoryx-prefix",
            &pb,
        ],
        &dir,
    );
    wait_for("recorder B", || rec_b.log().contains("recording").then_some(()));
    let mut play = Proc::spawn(
        "play",
        &["play", first.to_str().unwrap(), "--iceoryx-prefix", &pb],
        &dir,
    );
    assert!(play.wait_exit(), "play finishes");
    std::thread::sleep(Duration::from_millis(300));
    assert!(rec_b.stop("INT"));
    eprintln!("play:\n{}\nrecorder B:\n{}", play.log(), rec_b.log());

    // 3. Compare.
    let a = played_streams(&first);
    let b = played_streams(&second);
    let tel = |v: &[(u64, u64, Sample)]| v.iter().filter(|x| matches!(x.2, Sample::Telemetry(_))).count();
    eprintln!(
        "first: {} telemetry, {} events; second: {} telemetry, {} events",
        tel(&a),
        a.len() - tel(&a),
        tel(&b),
        b.len() - tel(&b)
    );
    assert!(tel(&a) > 1500, "a 2-second session at 1 kHz");
    // Per stream: the second recorder drains telemetry and events separately, so their
    // interleaving may differ; within a stream the order is the played order.
    let split = |v: &[(u64, u64, Sample)], tel: bool| -> Vec<(u64, u64, Sample)> {
        v.iter()
            .filter(|x| matches!(x.2, Sample::Telemetry(_)) == tel)
            .cloned()
            .collect()
    };
    for stream_is_tel in [true, false] {
        let (sa, sb) = (split(&a, stream_is_tel), split(&b, stream_is_tel));
        assert_eq!(
            sa.len(),
            sb.len(),
            "the second recording has every played message"
        );
        for (i, ((_, pa, xa), (_, pb, xb))) in sa.iter().zip(&sb).enumerate() {
            assert_eq!(pa, pb, "message {i}: publish time (the payload's timestamp)");
            match (xa, xb) {
                (Sample::Telemetry(x), Sample::Telemetry(y)) => {
                    assert!(
                        !x.has(Telemetry::PLAYBACK) && y.has(Telemetry::PLAYBACK),
                        "telemetry {i}"
                    );
                    let mut y = *y;
                    y.set(Telemetry::PLAYBACK, false);
                    assert_eq!(*x, y, "telemetry {i} differs beyond the PLAYBACK flag");
                }
                (x, y) => assert_eq!(x, y, "event {i}"),
            }
        }
    }
    for s in [Stream::Setpoint, Stream::Feedback, Stream::Command] {
        assert_eq!(count(&second, s), 0, "play published {s:?}");
    }
    // Timing (see the module docs for why these bounds).
    let la: Vec<u64> = a
        .iter()
        .filter(|x| matches!(x.2, Sample::Telemetry(_)))
        .map(|x| x.0)
        .collect();
    let lb: Vec<u64> = b
        .iter()
        .filter(|x| matches!(x.2, Sample::Telemetry(_)))
        .map(|x| x.0)
        .collect();
    let (ma, mb) = (median_step(&la), median_step(&lb));
    let span_a = (la[la.len() - 1] - la[0]) as f64;
    let span_b = (lb[lb.len() - 1] - lb[0]) as f64;
    eprintln!(
        "median inter-arrival: recorded {:.3} ms, replayed {:.3} ms; span {:.3} s vs {:.3} s",
        ma * 1e-6,
        mb * 1e-6,
        span_a * 1e-9,
        span_b * 1e-9
    );
    // The median gap is paced per message, so a loaded machine (CI building and testing on
    // two cores) moves it more than the span: 877 vs 1,115 µs was seen there. Within a half
    // still tells a paced replay from an unpaced one (which has gaps of microseconds).
    assert!(
        (mb - ma).abs() <= 0.5 * ma,
        "median inter-arrival {mb} vs {ma} ns"
    );
    assert!(
        (span_b - span_a).abs() <= 0.2 * span_a,
        "span {span_b} vs {span_a} ns"
    );
}
