//! SessionWriter → file → info (summary and scan), a cut-short file, export, decode.

use cdpr_model::Robot;
use cdpr_msgs::{CommandMode, DriveSetpoint, Reason, SafetyState, Stream, Telemetry};
use cdpr_record::export::{cell, flatten};
use cdpr_record::topics::{decode, encode};
use cdpr_record::writer::SequenceTracker;
use cdpr_record::{info, ReadMethod, Sample, SessionInfo, SessionWriter, WriterOptions};
use proptest::prelude::*;

fn session() -> SessionInfo {
    SessionInfo {
        software_version: "test".into(),
        robot: "creator".into(),
        config_path: "(embedded default)".into(),
        config_toml: cdpr_model::geometry::config::DEFAULT_CONFIG_TOML.into(),
        start_time_ns: 1_000,
    }
}

fn write_file(path: &std::path::Path, n: u32, skip: u32) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let robot = Robot::default_robot();
    let mut w = SessionWriter::new(f, &session(), &robot, WriterOptions::default()).unwrap();
    for i in 0..n {
        if i == skip {
            continue;
        }
        let t = Telemetry {
            timestamp_ns: u64::from(i) * 1_000_000,
            sequence: i,
            mode: CommandMode::Hold.code(),
            safety_state: SafetyState::Stopped.code(),
            reason: Reason::None.code(),
            ..Telemetry::default()
        };
        let s = DriveSetpoint {
            timestamp_ns: u64::from(i) * 1_000_000,
            sequence: i,
            ..DriveSetpoint::default()
        };
        let log = 10_000 + u64::from(i) * 1_000_000;
        w.write(log, &Sample::Setpoint(s)).unwrap();
        w.write(log, &Sample::Telemetry(t)).unwrap();
        if i % 100 == 99 {
            w.flush().unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn summary_and_scan_agree_and_a_cut_file_is_scanned() {
    let dir = std::env::temp_dir().join(format!("cdpr-record-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.mcap");
    write_file(&path, 1000, 500);
    let a = info(&path, false).unwrap();
    let b = info(&path, true).unwrap();
    assert_eq!(a.method, ReadMethod::Summary);
    assert_eq!(b.method, ReadMethod::LinearScan);
    let ta = a.channel(Stream::Telemetry).unwrap();
    let tb = b.channel(Stream::Telemetry).unwrap();
    assert_eq!(ta.count, 999);
    assert_eq!(tb.count, 999);
    assert_eq!(ta.sequence_drops, Some(1));
    assert_eq!(tb.sequence_drops, Some(1));
    assert_eq!(ta.max_gap_s, tb.max_gap_s);
    assert!(a.attachments.contains(&"robot.toml".to_string()));
    // Cut the file in the middle: no summary, the scan reads the whole chunks before.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let c = info(&cut, false).unwrap();
    assert_eq!(c.method, ReadMethod::LinearScan);
    assert!(!c.complete);
    let n = c.channel(Stream::Telemetry).unwrap().count;
    assert!(n > 100 && n < 999, "{n}");
    assert!(c.note.is_some());
    let csv = dir.join("csv");
    let rec = cdpr_record::reader::Recording::open(&path).unwrap();
    let files = cdpr_record::export::export_csv(&rec, &csv).unwrap();
    assert!(files
        .iter()
        .any(|f| f.topic.ends_with("/telemetry") && f.rows == 999));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_streaming_reader_reads_complete_and_cut_files_and_seeks() {
    use cdpr_record::reader::Recording;
    let dir = std::env::temp_dir().join(format!("cdpr-record-reader-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.mcap");
    write_file(&path, 1000, 500);
    let rec = Recording::open(&path).unwrap();
    assert!(rec.complete());
    assert_eq!(rec.session()["robot"], "creator");
    assert!(rec.config_toml().unwrap().contains("[robot]") || !rec.config_toml().unwrap().is_empty());
    let topics = rec.topics_of(&[Stream::Telemetry]);
    assert_eq!(topics, ["/cdpr/creator/telemetry"]);
    let all: Vec<_> = rec.messages(None, &topics).unwrap().map(Result::unwrap).collect();
    assert_eq!(all.len(), 999);
    assert!(all.windows(2).all(|w| w[0].log_time < w[1].log_time));
    assert!(all.iter().all(|m| m.stream == Some(Stream::Telemetry)));
    // From a log time on: the messages at or after it only.
    let from = 10_000 + 700 * 1_000_000;
    let tail: Vec<_> = rec
        .messages(Some(from), &topics)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(tail.len(), 300);
    assert_eq!(tail[0].sequence, 700);
    // The play cursor over it: span, seek, peek.
    let mut c = cdpr_record::play::Cursor::new(&rec, &[Stream::Telemetry]).unwrap();
    assert_eq!(c.first_ns(), 10_000);
    assert_eq!(c.span_ns(), 999 * 1_000_000);
    c.seek(250e6).unwrap();
    assert_eq!(c.peek().unwrap().unwrap().0, 10_000 + 250 * 1_000_000);
    assert_eq!(c.undecodable, 0);
    // Cut in the middle: no summary; the skim finds the whole chunks before the cut.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let rc = Recording::open(&cut).unwrap();
    assert!(!rc.complete());
    assert!(rc.note().is_some());
    // Times from the statistics, or from the chunks that hold messages (not the first,
    // schema-only chunk the writer flushes before any message).
    assert_eq!(rec.time_range(), Some((10_000, 10_000 + 999 * 1_000_000)));
    assert_eq!(rc.time_range().map(|r| r.0), Some(10_000));
    assert_eq!(rc.session()["robot"], "creator");
    let n = rc.messages(None, &topics).unwrap().map(Result::unwrap).count();
    let scanned = info(&cut, false)
        .unwrap()
        .channel(Stream::Telemetry)
        .unwrap()
        .count;
    assert_eq!(n as u64, scanned);
    assert!(n > 100 && n < 999, "{n}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn flatten_names_arrays_and_nested_fields() {
    let v: serde_json::Value = serde_json::json!({"a": [1, 2], "b": {"c": "x,y"}, "d": null, "e": true});
    let mut out = Vec::new();
    flatten("", &v, &mut out);
    let keys: Vec<_> = out.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(keys, ["a_0", "a_1", "b.c", "e"]);
    assert_eq!(cell("x,y"), "\"x,y\"");
}

proptest! {
    #[test]
    fn telemetry_round_trips_through_the_recorded_json(seq in any::<u32>(), ts in any::<u64>(), x in -10.0f64..10.0) {
        let mut t = Telemetry {
            sequence: seq,
            timestamp_ns: ts,
            theta_e: x,
            mode: CommandMode::Hold.code(),
            safety_state: SafetyState::Stopped.code(),
            reason: Reason::None.code(),
            ..Telemetry::default()
        };
        t.tensions[3] = x * 7.0;
        let s = Sample::Telemetry(t);
        prop_assert_eq!(decode(Stream::Telemetry, &encode(&s)).unwrap(), s);
    }

    #[test]
    fn the_tracker_counts_forward_gaps(start in any::<u32>(), gaps in proptest::collection::vec(1u32..5, 1..50)) {
        let mut tr = SequenceTracker::default();
        let mut s = start;
        prop_assert_eq!(tr.push(b"", s), (0, false));
        let (mut expected, mut counted) = (0u64, 0u64);
        for g in gaps {
            s = s.wrapping_add(g);
            expected += u64::from(g - 1);
            let (d, restart) = tr.push(b"", s);
            prop_assert!(!restart);
            counted += d;
        }
        prop_assert_eq!(counted, expected);
        prop_assert_eq!(tr.push(b"", s), (0, true));
    }
}

/// A file that checks, each time the recorder flushes it, that what it holds is a whole
/// MCAP file (end magic and all: `MessageStream` refuses anything less), and keeps the
/// number of messages it reads then.
#[derive(Default)]
struct CheckedFile {
    file: std::io::Cursor<Vec<u8>>,
    messages_at_flush: Vec<usize>,
}

impl std::io::Write for CheckedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let bytes = self.file.get_ref();
        let n = mcap::MessageStream::new(bytes)
            .and_then(|s| s.collect::<Result<Vec<_>, _>>())
            .unwrap_or_else(|e| panic!("not a whole MCAP file at {} bytes: {e}", bytes.len()))
            .len();
        self.messages_at_flush.push(n);
        Ok(())
    }
}

impl std::io::Seek for CheckedFile {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        self.file.seek(to)
    }
}

/// At every point the recorder writes, the file is a complete MCAP file that any reader
/// opens: a SIGKILL leaves the last whole chunk readable, not a chunk without its length.
#[test]
fn the_file_is_a_whole_mcap_file_whenever_the_recorder_has_written() {
    let robot = Robot::default_robot();
    let opts = WriterOptions {
        chunk_size: 16 << 10,
        foxglove_hz: 0.0,
        foxglove_log: false,
        ..WriterOptions::default()
    };
    let mut w = SessionWriter::new(CheckedFile::default(), &session(), &robot, opts).unwrap();
    for i in 0..3000u32 {
        let t = Telemetry {
            timestamp_ns: u64::from(i) * 1_000_000,
            sequence: i,
            ..Telemetry::default()
        };
        w.write(10_000 + u64::from(i) * 1_000_000, &Sample::Telemetry(t))
            .unwrap();
        if i == 1500 {
            w.flush().unwrap();
        }
    }
    let (_, f) = w.finish().unwrap();
    let m = &f.messages_at_flush;
    assert!(m.len() > 10, "chunks filled up and were written: {m:?}");
    assert_eq!(m[0], 0, "before the first chunk: header, metadata, attachment");
    assert!(m.windows(2).all(|w| w[0] <= w[1]), "{m:?}");
    assert_eq!(*m.last().unwrap(), 3000, "the finished file has every message");
}
