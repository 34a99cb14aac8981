//! Tests of [`super`]: the flags' values, part names, merged statistics, and split files
//! read back part by part (every sample once, in order, each part complete).

use super::*;
use crate::reader::Recording;
use cdpr_msgs::{DriveSetpoint, Event, EventKind, Reason, Telemetry};

const T0: u64 = 1_700_000_000_000_000_000;
const MS: u64 = 1_000_000;

#[test]
fn sizes_take_binary_and_decimal_units_and_refuse_the_rest_naming_the_flag() {
    assert_eq!(parse_split_size("100M"), Ok(100 << 20));
    assert_eq!(parse_split_size("1G"), Ok(1 << 30));
    assert_eq!(parse_split_size("1.5GiB"), Ok(3 << 29));
    assert_eq!(parse_split_size("2mb"), Ok(2_000_000));
    assert_eq!(parse_split_size("65536"), Ok(65536));
    assert_eq!(parse_split_size("70000B"), Ok(70000));
    for bad in ["10XB", "", "M", "-5M", "1e3", "12 34", "inf"] {
        assert_eq!(parse_split_size(bad), Err(SplitError::Size(bad.into())), "{bad}");
    }
    assert_eq!(parse_split_size("0"), Err(SplitError::SizeTooSmall(0)));
    assert_eq!(parse_split_size("1K"), Err(SplitError::SizeTooSmall(1024)));
    let e = parse_split_size("10XB").unwrap_err().to_string();
    assert!(e.starts_with("--split-size `10XB` is not a size"), "{e}");
    assert!(SplitError::SizeTooSmall(0)
        .to_string()
        .starts_with("--split-size must be at least"));
}

#[test]
fn durations_are_positive_seconds() {
    assert_eq!(parse_split_duration("60"), Ok(Duration::from_secs(60)));
    assert_eq!(parse_split_duration("0.5s"), Ok(Duration::from_millis(500)));
    for bad in ["0", "-1", "abc", "NaN", "inf", ""] {
        let e = parse_split_duration(bad).unwrap_err().to_string();
        assert!(e.starts_with("--split-duration"), "{bad}: {e}");
    }
}

#[test]
fn parts_are_numbered_after_the_output_name() {
    assert_eq!(part_path(Path::new("rec.mcap"), 0), PathBuf::from("rec_0.mcap"));
    assert_eq!(
        part_path(Path::new("/d/x.y.mcap"), 12),
        PathBuf::from("/d/x.y_12.mcap")
    );
    assert_eq!(part_path(Path::new("/d/rec"), 1), PathBuf::from("/d/rec_1.mcap"));
}

#[test]
fn merged_statistics_count_both_parts_and_the_gap_between_them() {
    let mut a = StreamStats::default();
    a.push(10, 5, 0, false);
    a.push(20, 5, 1, false);
    let mut b = StreamStats::default();
    b.push(50, 5, 2, false);
    b.push(55, 5, 0, true);
    let mut t = StreamStats::default();
    t.merge(&a);
    t.merge(&b);
    assert_eq!(
        (t.count, t.bytes, t.sequence_drops, t.sequence_restarts),
        (4, 20, 3, 1)
    );
    assert_eq!((t.first_log_ns, t.last_log_ns), (Some(10), Some(55)));
    assert_eq!(
        (t.max_gap_ns, t.max_gap_at_ns),
        (30, 50),
        "the gap across the boundary"
    );
}

fn session() -> SessionInfo {
    SessionInfo {
        software_version: "test".into(),
        robot: "split".into(),
        config_path: "(embedded default)".into(),
        config_toml: cdpr_model::geometry::config::DEFAULT_CONFIG_TOML.into(),
        start_time_ns: T0,
    }
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cdpr-split-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `seconds` of a 1 kHz session (telemetry and setpoints, an event a second, telemetry
/// sequence 7 missing) through a split writer; returns its totals and parts.
fn record(out: &Path, policy: SplitPolicy, seconds: u32) -> (RecorderStats, Vec<Part>) {
    let robot = Robot::default_robot();
    let mut w = SplitWriter::create(out, policy, &session(), &robot, WriterOptions::default()).unwrap();
    let mut md = BTreeMap::new();
    md.insert("k".to_string(), "v".to_string());
    w.add_metadata("extra", md).unwrap();
    for i in (0..seconds * 1000).filter(|i| *i != 7) {
        let log = T0 + u64::from(i) * MS;
        let mut t = Telemetry {
            timestamp_ns: u64::from(i) * MS,
            sequence: i,
            theta_e: f64::from(i).sin(),
            ..Telemetry::default()
        };
        // Values that change, so chunks compress like a live session's, not to nothing.
        t.tensions = std::array::from_fn(|k| 50.0 + f64::from(i * 7 + k as u32).cos());
        let s = DriveSetpoint {
            timestamp_ns: u64::from(i) * MS,
            sequence: i,
            ..DriveSetpoint::default()
        };
        w.write(log, &Sample::Telemetry(t)).unwrap();
        w.write(log, &Sample::Setpoint(s)).unwrap();
        if i % 1000 == 500 {
            let e = Event::new(EventKind::ControlChanged, Reason::OperatorRequest, i / 1000, log);
            w.write(log, &Sample::Event(e)).unwrap();
            w.flush().unwrap();
        }
    }
    w.finish().unwrap()
}

/// Every part read back: complete, self-contained (config, metadata), its messages; the
/// concatenated telemetry sequences and log times.
fn read_parts(parts: &[Part]) -> (Vec<u32>, Vec<(u64, u64)>, u64) {
    let (mut seqs, mut ranges, mut total) = (Vec::new(), Vec::new(), 0);
    for (k, p) in parts.iter().enumerate() {
        let rec = Recording::open(&p.path).unwrap();
        assert!(rec.complete(), "{}", p.path.display());
        assert!(rec.config_toml().is_some_and(|c| !c.is_empty()));
        assert_eq!(rec.metadata()["extra"]["k"], "v");
        assert_eq!(rec.metadata()[METADATA_SPLIT]["part"], k.to_string());
        let info = crate::info::info(&p.path, false).unwrap();
        assert_eq!(info.message_count, p.messages, "{}", p.path.display());
        assert!(info.recorder_stats.is_some());
        ranges.push((info.start_ns.unwrap(), info.end_ns.unwrap()));
        total += info.message_count;
        for m in rec.messages(None, &rec.topics_of(&[Stream::Telemetry])).unwrap() {
            seqs.push(m.unwrap().sequence);
        }
    }
    (seqs, ranges, total)
}

#[test]
fn a_split_by_duration_has_every_sample_once_in_time_windows() {
    let dir = temp("duration");
    let policy = SplitPolicy {
        max_bytes: None,
        max_duration: Some(Duration::from_secs(1)),
    };
    let (stats, parts) = record(&dir.join("rec.mcap"), policy, 4);
    assert_eq!(parts.len(), 4, "{parts:?}");
    for (k, p) in parts.iter().enumerate() {
        assert_eq!(p.path, dir.join(format!("rec_{k}.mcap")));
    }
    assert!(!dir.join("rec.mcap").exists());
    let (seqs, ranges, total) = read_parts(&parts);
    let expected: Vec<u32> = (0..4000).filter(|i| *i != 7).collect();
    assert_eq!(seqs, expected, "no sample lost or repeated at a boundary");
    assert_eq!(total, stats.messages());
    for (k, (a, b)) in ranges.iter().enumerate() {
        let k = k as u64;
        assert!(
            *a >= T0 + k * 1000 * MS && *b < T0 + (k + 1) * 1000 * MS,
            "part {k}: {a}..{b}"
        );
    }
    let tel = &stats.streams["telemetry"];
    assert_eq!((tel.count, tel.sequence_drops, tel.max_gap_ns), (3999, 1, 2 * MS));
    assert_eq!(stats.streams["event"].count, 4);
    // The drop counted once, in the part where it is; the others have none at their start.
    let drops: Vec<u64> = parts
        .iter()
        .map(|p| {
            crate::info::info(&p.path, false)
                .unwrap()
                .channel(Stream::Telemetry)
                .unwrap()
                .sequence_drops
                .unwrap()
        })
        .collect();
    assert_eq!(drops, vec![1, 0, 0, 0]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_split_by_size_closes_parts_near_the_size_and_loses_nothing() {
    let dir = temp("size");
    let policy = SplitPolicy {
        max_bytes: Some(MIN_SPLIT_BYTES * 2),
        max_duration: None,
    };
    let (stats, parts) = record(&dir.join("rec.mcap"), policy, 3);
    assert!(parts.len() >= 3, "{parts:?}");
    for p in &parts[..parts.len() - 1] {
        // Closed at the first chunk at or past the size; chunks are capped at the size.
        assert!(
            p.bytes >= MIN_SPLIT_BYTES * 2 && p.bytes < MIN_SPLIT_BYTES * 5,
            "{p:?}"
        );
    }
    let (seqs, ranges, total) = read_parts(&parts);
    assert_eq!(seqs, (0..3000).filter(|i| *i != 7).collect::<Vec<u32>>());
    assert_eq!(total, stats.messages());
    assert_eq!(parts.iter().map(|p| p.messages).sum::<u64>(), stats.messages());
    for w in ranges.windows(2) {
        assert!(w[0].1 <= w[1].0, "contiguous, not overlapping: {ranges:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn without_a_policy_the_file_is_the_one_asked_for() {
    let dir = temp("none");
    let out = dir.join("rec.mcap");
    let (stats, parts) = record(&out, SplitPolicy::default(), 1);
    assert_eq!(parts.len(), 1);
    assert_eq!(parts[0].path, out);
    let rec = Recording::open(&out).unwrap();
    assert!(!rec.metadata().contains_key(METADATA_SPLIT));
    assert_eq!(stats.streams["telemetry"].count, 999);
    let _ = std::fs::remove_dir_all(&dir);
}
