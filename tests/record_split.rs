//! `cdpr record`'s rosbag2 conveniences against real processes: split recordings
//! (`--split-size`, `--split-duration`; killed too), `--topics`/`--exclude`, and a remote
//! recording that reports the bridge's decimation apart from real drops (port 17741).
//! Bounded waits, no timing asserts.

mod record_support;
mod support;

use cdpr_record::reader::Recording;
use cdpr_rt::ipc::{node, ClientPorts};
use cdpr_rt::msgs::{ServiceNames, Stream, Telemetry};
use record_support::python_reads;
use serde_json::Value;
use std::path::{Path, PathBuf};
use support::{cdpr, channel, lifting_loops, ok, spawn_lifting_loops, temp_dir, wait_for, Proc};
use zenoh::Wait;

const ROBOT: &str = "lifting-loops";
const STREAMS: [&str; 6] = ["command", "setpoint", "feedback", "telemetry", "event", "truth"];

fn info_json(file: &Path) -> Value {
    serde_json::from_str(&ok(&["info", file.to_str().unwrap(), "--json"])).unwrap()
}

fn count(info: &Value, stream: &str) -> u64 {
    channel(info, ROBOT, stream)["count"].as_u64().unwrap()
}

/// `cdpr record … --json`'s statistics, from its stdout, or from a log where they are the
/// last thing printed (a pretty-printed object: from a line `{` to a line `}`).
fn stats_of(out: &str) -> Value {
    let from = out
        .lines()
        .position(|l| l == "{")
        .unwrap_or_else(|| panic!("no JSON in {out}"));
    let lines: Vec<&str> = out.lines().skip(from).collect();
    let to = lines.iter().position(|l| *l == "}").unwrap();
    serde_json::from_str(&lines[..=to].join("\n")).unwrap()
}

/// Runs `cdpr` to its end on another thread (a recorder with `--duration`), returning stdout.
fn run(args: Vec<String>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&a)
    })
}

/// The parts of a recording asked for as `dir/<stem>.mcap`: `<stem>_0.mcap`, `_1`, … and no
/// other file of that name; the unsplit name is not written.
fn parts_of(dir: &Path, stem: &str) -> Vec<PathBuf> {
    assert!(!dir.join(format!("{stem}.mcap")).exists());
    let parts: Vec<PathBuf> = (0..)
        .map(|k| dir.join(format!("{stem}_{k}.mcap")))
        .take_while(|p| p.exists())
        .collect();
    let all = std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with(&format!("{stem}_"))
        })
        .count();
    assert_eq!(all, parts.len(), "numbered without holes: {parts:?}");
    parts
}

/// Checks split parts against the recorder's own counters (`stats`, its `--json`): each
/// part a complete MCAP file read by `cdpr info` and the Python readers, every message in
/// exactly one part (counts add up per stream, the telemetry sequence runs on across the
/// boundaries with exactly the gaps the recorder counted), time ranges contiguous.
/// Returns each part's `info`.
fn check_parts(parts: &[PathBuf], stats: &Value) -> Vec<Value> {
    assert!(parts.len() >= 2, "{parts:?}");
    let infos: Vec<Value> = parts.iter().map(|p| info_json(p)).collect();
    for (p, i) in parts.iter().zip(&infos) {
        assert_eq!(i["complete"], true, "{}", p.display());
        assert!(i["attachments"]
            .as_array()
            .unwrap()
            .iter()
            .any(|a| a == "robot.toml"));
        assert_eq!(i["metadata"]["cdpr"]["robot"], ROBOT);
        python_reads(p);
    }
    let total: u64 = infos.iter().map(|i| i["message_count"].as_u64().unwrap()).sum();
    let streams = stats["streams"].as_object().unwrap();
    let counted: u64 = streams
        .values()
        .map(|s| s["count"].as_u64().unwrap())
        .sum::<u64>()
        + stats["foxglove_messages"].as_u64().unwrap();
    assert_eq!(total, counted, "messages in the parts = the recorder's count");
    for s in STREAMS {
        let n: u64 = infos.iter().map(|i| count(i, s)).sum();
        assert_eq!(
            n,
            streams.get(s).map_or(0, |x| x["count"].as_u64().unwrap()),
            "{s}"
        );
    }
    for w in infos.windows(2) {
        assert!(
            w[0]["end_ns"].as_u64() <= w[1]["start_ns"].as_u64(),
            "ranges overlap"
        );
    }
    // Telemetry: the gaps as counted live (for a remote recording, before they are divided
    // into decimation and drops), over the boundaries included.
    let gaps = stats["remote_telemetry"]["sequence_gaps"]
        .as_u64()
        .unwrap_or_else(|| stats["streams"]["telemetry"]["sequence_drops"].as_u64().unwrap());
    let mut seqs = Vec::new();
    for p in parts {
        let rec = Recording::open(p).unwrap();
        for m in rec.messages(None, &rec.topics_of(&[Stream::Telemetry])).unwrap() {
            seqs.push(m.unwrap().sequence);
        }
    }
    assert_eq!(seqs.len() as u64, streams["telemetry"]["count"].as_u64().unwrap());
    assert!(
        seqs.windows(2).all(|w| w[1] > w[0]),
        "no telemetry repeated or out of order"
    );
    let seen: u64 = seqs.windows(2).map(|w| u64::from(w[1] - w[0] - 1)).sum();
    assert_eq!(seen, gaps, "no telemetry lost at a boundary");
    let per_part: u64 = infos
        .iter()
        .map(|i| channel(i, ROBOT, "telemetry")["sequence_drops"].as_u64().unwrap())
        .sum();
    assert_eq!(per_part, gaps, "each gap counted in one part");
    infos
}

#[test]
fn split_recordings_hold_every_message_once_and_each_part_reads_alone() {
    let tag = "rec-split";
    let dir = temp_dir(tag);
    let ice = cdpr_testing::isolated_config(tag).unwrap();
    let prefix = ice.global.prefix.to_string();
    let _sim = spawn_lifting_loops("sim", "sim", &prefix, &dir);
    let _core = spawn_lifting_loops("core", "core", &prefix, &dir);
    let n = node("test", &ice).unwrap();
    let client = ClientPorts::open(&n, &ServiceNames::new(ROBOT).unwrap()).unwrap();
    let mut t = None;
    wait_for("a pose estimate", || {
        client.receive_telemetry(&mut t).unwrap();
        t.filter(|t| t.has(Telemetry::ESTIMATE_VALID)).map(|_| ())
    });
    let cfg = lifting_loops();
    let common = ["--config", cfg.to_str().unwrap(), "--iceoryx-prefix", &prefix];
    let out = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let spawn = |name: &str, extra: &[&str]| {
        let o = out(&format!("{name}.mcap"));
        Proc::spawn(
            name,
            &[&["record", "--out", &o][..], extra, &common].concat(),
            &dir,
        )
    };
    let mut by_size = spawn("size", &["--split-size", "200K", "--json"]);
    let killed = spawn("killed", &["--split-duration", "1"]);
    let mut filtered = spawn(
        "filtered",
        &["--topics", "telemetry|feedback", "--exclude", "feedback"],
    );
    for p in [&by_size, &killed, &filtered] {
        wait_for("a recorder", || p.log().contains("recording").then_some(()));
    }
    assert!(by_size.log().contains("size_0.mcap"), "{}", by_size.log());
    let timed: Vec<String> = [&["record", "--out", &out("time.mcap")][..], &common]
        .concat()
        .into_iter()
        .map(String::from)
        .chain(["--split-duration", "1", "--duration", "3.5", "--json"].map(String::from))
        .collect();
    let timed = stats_of(&run(timed).join().unwrap());
    killed.signal("KILL");
    assert!(by_size.stop("INT") && filtered.stop("INT"));

    // By duration: every part within its one-second window of log time.
    let infos = check_parts(&parts_of(&dir, "time"), &timed);
    for i in &infos {
        let (a, b) = (i["start_ns"].as_u64().unwrap(), i["end_ns"].as_u64().unwrap());
        assert!(
            b - a < 1_000_000_000,
            "a part spans more than its window: {a}..{b}"
        );
        assert!(i["metadata"]["cdpr-split"]["split_duration_s"] == "1", "{i:#}");
    }
    // By size: every part but the last has at least the size.
    let size_stats = stats_of(&by_size.log());
    let parts = parts_of(&dir, "size");
    let infos = check_parts(&parts, &size_stats);
    for i in &infos[..infos.len() - 1] {
        assert!(i["bytes"].as_u64().unwrap() >= 200 << 10, "{}", i["bytes"]);
    }
    let log = by_size.log();
    assert!(log.contains(&format!("{} parts", parts.len())), "{log}");
    // Killed: every part opens in every reader, the last one (no summary) too.
    let parts = parts_of(&dir, "killed");
    assert!(parts.len() >= 2, "{parts:?}");
    for (k, p) in parts.iter().enumerate() {
        let i = info_json(p);
        assert_eq!(i["complete"], k + 1 < parts.len(), "{}", p.display());
        assert!(i["attachments"]
            .as_array()
            .unwrap()
            .iter()
            .any(|a| a == "robot.toml"));
        let py = python_reads(p);
        assert!(
            py.is_empty() || (k + 1 < parts.len()) || py.contains("summary: no"),
            "{py}"
        );
    }
    // Topics: telemetry only (feedback excluded; tf and scene not asked for).
    let f = info_json(&dir.join("filtered.mcap"));
    assert!(count(&f, "telemetry") > 0, "{f:#}");
    for s in ["command", "setpoint", "feedback", "event", "truth", "tf", "scene"] {
        assert_eq!(count(&f, s), 0, "{s} was not asked for");
    }
}

#[test]
fn bad_split_and_topic_values_are_refused_naming_the_flag() {
    let cfg = lifting_loops();
    let base = [
        "record",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        "/dev/null",
        "--duration",
        "0.1",
    ];
    let err = |extra: &[&str]| {
        let o = cdpr(&[&base[..], extra].concat());
        assert!(!o.status.success(), "{extra:?} accepted");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    for v in ["10XB", "-5", "abc"] {
        let e = err(&["--split-size", v]);
        assert!(
            e.contains("--split-size") && e.contains(&format!("`{v}` is not a size")),
            "{e}"
        );
    }
    let e = err(&["--split-size", "0"]);
    assert!(e.contains("--split-size must be at least"), "{e}");
    for v in ["0", "-1", "abc"] {
        let e = err(&["--split-duration", v]);
        assert!(
            e.contains(&format!("--split-duration `{v}` is not a positive number")),
            "{e}"
        );
    }
    let e = err(&["--topics", "tele(metry"]);
    assert!(e.contains("--topics `tele(metry` is not a valid regex"), "{e}");
    let e = err(&["--topics", "telemetry,event"]);
    assert!(e.contains("--topics `telemetry,event` matches no topic"), "{e}");
    assert!(
        e.contains(&format!("/cdpr/{ROBOT}/telemetry")) && e.contains(&format!("/cdpr/{ROBOT}/scene")),
        "{e}"
    );
    let e = err(&["--exclude", "nowhere"]);
    assert!(e.contains("--exclude `nowhere` matches no topic"), "{e}");
    let help = ok(&["record", "--help"]);
    for s in [
        "--split-size",
        "--split-duration",
        "--exclude",
        "rec_0.mcap",
        "/cdpr/<robot>/tf",
    ] {
        assert!(help.contains(s), "{s} not in --help:\n{help}");
    }
}

/// A 1 kHz core behind a bridge at its default 100 Hz state rate: nine sequence numbers in
/// ten are not published by design. They used to be reported as drops.
#[test]
fn a_remote_recording_reports_the_bridges_decimation_apart_from_drops() {
    let tag = "rec-decim";
    let ep = "tcp/127.0.0.1:17741";
    let mut rc = zenoh::Config::default();
    rc.insert_json5("mode", "\"router\"").unwrap();
    rc.insert_json5("scouting/multicast/enabled", "false").unwrap();
    rc.insert_json5("listen/endpoints", &format!("[\"{ep}\"]"))
        .unwrap();
    let _router = zenoh::open(rc).wait().unwrap();
    let dir = temp_dir(tag);
    let ice = cdpr_testing::isolated_config(tag).unwrap();
    let prefix = ice.global.prefix.to_string();
    let cfg = lifting_loops();
    let cfg = cfg.to_str().unwrap();
    let _sim = spawn_lifting_loops("sim", "sim", &prefix, &dir);
    let _core = spawn_lifting_loops("core", "core", &prefix, &dir);
    let bridge = Proc::spawn(
        "bridge",
        &[
            "bridge",
            "--config",
            cfg,
            "--iceoryx-prefix",
            &prefix,
            "--mode",
            "client",
            "-e",
            ep,
            "--cfg",
            "listen/endpoints:[]",
        ],
        &dir,
    );
    wait_for("the bridge", || {
        bridge.log().contains("bridge running").then_some(())
    });
    let rec = |file: &str, extra: &[&str]| {
        let f = dir.join(file);
        let args = [
            "record", "--remote", ep, "--mode", "client", "--config", cfg, "--json",
        ];
        let a: Vec<String> = [
            &args[..],
            &["--out", f.to_str().unwrap(), "--duration", "3"],
            extra,
        ]
        .concat()
        .into_iter()
        .map(String::from)
        .collect();
        run(a)
    };
    // The same writer serves remote recordings: one split by duration alongside.
    let whole = rec("remote.mcap", &[]);
    let split = rec("rsplit.mcap", &["--split-duration", "1"]);
    let stats = stats_of(&whole.join().unwrap());
    let split_stats = stats_of(&split.join().unwrap());

    let tel = &stats["streams"]["telemetry"];
    let rt = &stats["remote_telemetry"];
    eprintln!("telemetry {tel}\nremote {rt}");
    let n = tel["count"].as_u64().unwrap();
    assert!(n > 50, "{tel}");
    assert_eq!(rt["method"], "bridge_counters", "{rt}");
    let (lost, decimated) = (rt["lost"].as_u64().unwrap(), rt["decimated"].as_u64().unwrap());
    assert_eq!(
        tel["sequence_drops"].as_u64(),
        Some(lost),
        "drops are the losses only"
    );
    assert_eq!(tel["decimated"].as_u64(), Some(decimated));
    assert_eq!(lost + decimated, rt["sequence_gaps"].as_u64().unwrap());
    // Decimation is most of the gaps (about nine per sample), not counted as drops; real
    // losses (Zenoh drops under congestion, by design) stay rare.
    assert!(decimated > n, "{rt}");
    assert!(lost * 20 <= n, "{lost} of {n} telemetry samples lost: {rt}");
    assert!(rt["bridge_published"].as_u64().unwrap() + 2 >= rt["arrived"].as_u64().unwrap());
    // `cdpr info` says the same, per channel and in words.
    let info = info_json(&dir.join("remote.mcap"));
    let c = channel(&info, ROBOT, "telemetry");
    assert_eq!(
        (c["sequence_drops"].as_u64(), c["sequence_decimated"].as_u64()),
        (Some(lost), Some(decimated))
    );
    let text = ok(&["info", dir.join("remote.mcap").to_str().unwrap()]);
    assert!(
        text.contains(&format!("{decimated} decimated by the bridge + {lost} lost")),
        "{text}"
    );

    let parts = parts_of(&dir, "rsplit");
    check_parts(&parts, &split_stats);
    assert_eq!(split_stats["remote_telemetry"]["method"], "bridge_counters");
    for p in &parts {
        assert!(info_json(p)["metadata"]["cdpr-remote"]["source"]
            .as_str()
            .unwrap()
            .contains(ep));
    }
}
