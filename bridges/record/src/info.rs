//! `cdpr info`: what a recording holds.
//!
//! A finished file is read from its summary section only (the footer points to it): the
//! statistics give counts and times, the recorder's `cdpr-recorder-stats` metadata (found
//! through the metadata index) gives the gaps and sequence drops it measured live. That
//! reads a few kilobytes whatever the file's size. A file without a summary (the recorder
//! was killed) is scanned instead, streamed through [`crate::reader`] up to its last whole
//! chunk, and the result says so; `force_scan` scans a finished file too (every message
//! read from the file, in file order).

use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use cdpr_msgs::Stream;
use mcap::records::Record;
use serde::Serialize;

use crate::topics::stream_of_topic;
use crate::writer::{RecorderStats, METADATA_STATS};
use crate::RecordError;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
const FOOTER_RECORD_LEN: u64 = 1 + 8 + 8 + 8 + 4;

/// How the file was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReadMethod {
    Summary,
    LinearScan,
}

/// One channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub schema: String,
    pub message_encoding: String,
    pub count: u64,
    pub first_log_ns: Option<u64>,
    pub last_log_ns: Option<u64>,
    /// count / (last - first), Hz.
    pub rate_hz: Option<f64>,
    /// Largest gap between consecutive log times, s (`null` if unknown from the summary).
    pub max_gap_s: Option<f64>,
    /// Missing sequence numbers (single-publisher streams only; `null` if unknown).
    pub sequence_drops: Option<u64>,
    pub sequence_restarts: Option<u64>,
    /// Sequence gaps that are the source's decimation, not in `sequence_drops` (remote
    /// telemetry, from the recorder's statistics; `null` if unknown, e.g. from a scan).
    pub sequence_decimated: Option<u64>,
}

/// A whole file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileInfo {
    pub path: String,
    pub bytes: u64,
    pub method: ReadMethod,
    /// The file has its summary and footer (the recorder stopped cleanly).
    pub complete: bool,
    /// Why a scan stopped early, if it did.
    pub note: Option<String>,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub duration_s: f64,
    pub message_count: u64,
    pub chunk_count: Option<u32>,
    pub channels: Vec<ChannelInfo>,
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub attachments: Vec<String>,
    pub recorder_stats: Option<RecorderStats>,
}

impl FileInfo {
    /// The channel of `stream`, if recorded.
    pub fn channel(&self, stream: Stream) -> Option<&ChannelInfo> {
        self.channels
            .iter()
            .find(|c| c.topic.starts_with("/cdpr/") && stream_of_topic(&c.topic) == Some(stream))
    }
}

fn io(path: &Path, e: std::io::Error) -> RecordError {
    RecordError::Io(path.display().to_string(), e)
}

/// Where the summary section starts, if the file has a footer that points to one.
fn summary_start(f: &mut std::fs::File, len: u64) -> std::io::Result<Option<u64>> {
    if len < 8 + FOOTER_RECORD_LEN + 8 {
        return Ok(None);
    }
    let mut tail = [0u8; (FOOTER_RECORD_LEN + 8) as usize];
    f.seek(SeekFrom::Start(len - tail.len() as u64))?;
    f.read_exact(&mut tail)?;
    if &tail[tail.len() - 8..] != MAGIC || tail[0] != 0x02 {
        return Ok(None);
    }
    let start = u64::from_le_bytes(tail[9..17].try_into().expect("8 bytes"));
    Ok((start > 0 && start < len).then_some(start))
}

fn read_range(f: &mut std::fs::File, offset: u64, len: u64) -> std::io::Result<Vec<u8>> {
    let mut buf = vec![0u8; len as usize];
    f.seek(SeekFrom::Start(offset))?;
    f.read_exact(&mut buf)?;
    Ok(buf)
}

/// Reads `path`: from its summary when it has one (unless `force_scan`), else linearly.
pub fn info(path: &Path, force_scan: bool) -> Result<FileInfo, RecordError> {
    let mut f = std::fs::File::open(path).map_err(|e| io(path, e))?;
    let len = f.metadata().map_err(|e| io(path, e))?.len();
    let start = summary_start(&mut f, len).map_err(|e| io(path, e))?;
    match start {
        Some(s) if !force_scan => from_summary(path, &mut f, len, s),
        _ => {
            drop(f);
            let rec = crate::reader::Recording::open_for_scan(path)?;
            let mut i = scan(&rec)?;
            i.path = path.display().to_string();
            i.bytes = len;
            i.complete = start.is_some();
            Ok(i)
        }
    }
}

fn from_summary(path: &Path, f: &mut std::fs::File, len: u64, start: u64) -> Result<FileInfo, RecordError> {
    let end = len - 8 - FOOTER_RECORD_LEN;
    let summary = read_range(f, start, end - start).map_err(|e| io(path, e))?;
    let mut schemas = BTreeMap::new();
    let mut channels = Vec::new();
    let mut stats = None;
    let mut metadata_indexes = Vec::new();
    let mut attachments = Vec::new();
    for r in mcap::read::LinearReader::sans_magic(&summary) {
        match r? {
            Record::Schema { header, .. } => {
                schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => channels.push(c),
            Record::Statistics(s) => stats = Some(s),
            Record::MetadataIndex(m) => metadata_indexes.push(m),
            Record::AttachmentIndex(a) => attachments.push(a.name),
            _ => {}
        }
    }
    let mut metadata = BTreeMap::new();
    for m in &metadata_indexes {
        let raw = read_range(f, m.offset, m.length).map_err(|e| io(path, e))?;
        if raw.len() < 9 {
            continue;
        }
        if let Record::Metadata(md) = mcap::parse_record(raw[0], &raw[9..])? {
            metadata.insert(md.name, md.metadata);
        }
    }
    let recorder_stats = recorder_stats(&metadata);
    let stats = stats.ok_or_else(|| RecordError::Other("summary without statistics".into()))?;
    let mut out = Vec::new();
    for c in channels {
        let count = stats.channel_message_counts.get(&c.id).copied().unwrap_or(0);
        let live = stream_of_topic(&c.topic)
            .filter(|_| c.topic.starts_with("/cdpr/"))
            .and_then(|s| recorder_stats.as_ref()?.streams.get(s.suffix()).cloned());
        let single = stream_of_topic(&c.topic).is_some_and(|s| s != Stream::Command);
        let (first, last) = match &live {
            Some(l) => (l.first_log_ns, l.last_log_ns),
            None => (None, None),
        };
        out.push(ChannelInfo {
            id: c.id,
            topic: c.topic,
            schema: schemas.get(&c.schema_id).cloned().unwrap_or_default(),
            message_encoding: c.message_encoding,
            count,
            first_log_ns: first,
            last_log_ns: last,
            rate_hz: rate(
                count,
                first.unwrap_or(stats.message_start_time),
                last.unwrap_or(stats.message_end_time),
            ),
            max_gap_s: live.as_ref().map(|l| l.max_gap_ns as f64 * 1e-9),
            sequence_drops: live.as_ref().filter(|_| single).map(|l| l.sequence_drops),
            sequence_restarts: live.as_ref().filter(|_| single).map(|l| l.sequence_restarts),
            sequence_decimated: live.as_ref().filter(|_| single).map(|l| l.decimated),
        });
    }
    out.sort_by_key(|c| c.id);
    let (s, e) = (stats.message_start_time, stats.message_end_time);
    Ok(FileInfo {
        path: path.display().to_string(),
        bytes: len,
        method: ReadMethod::Summary,
        complete: true,
        note: None,
        start_ns: (stats.message_count > 0).then_some(s),
        end_ns: (stats.message_count > 0).then_some(e),
        duration_s: e.saturating_sub(s) as f64 * 1e-9,
        message_count: stats.message_count,
        chunk_count: Some(stats.chunk_count),
        channels: out,
        metadata,
        attachments,
        recorder_stats,
    })
}

fn recorder_stats(metadata: &BTreeMap<String, BTreeMap<String, String>>) -> Option<RecorderStats> {
    serde_json::from_str(metadata.get(METADATA_STATS)?.get("stats")?).ok()
}

fn rate(count: u64, first: u64, last: u64) -> Option<f64> {
    (count > 1 && last > first).then(|| (count - 1) as f64 / ((last - first) as f64 * 1e-9))
}

#[derive(Default)]
struct Acc {
    topic: String,
    schema: String,
    encoding: String,
    count: u64,
    first: Option<u64>,
    last: Option<u64>,
    max_gap: u64,
    last_seq: Option<u32>,
    drops: u64,
    restarts: u64,
}

/// Scans every message of `rec` (streamed chunk by chunk: a cut-short file up to its last
/// whole chunk), counting, timing and checking sequences itself.
pub fn scan(rec: &crate::reader::Recording) -> Result<FileInfo, RecordError> {
    let metadata = rec.metadata().clone();
    let attachments = rec.attachments().to_vec();
    let chunks = rec.summary().chunk_indexes.len() as u32;
    let mut note = rec.note().map(str::to_string);
    let mut acc: BTreeMap<u16, Acc> = BTreeMap::new();
    let mut total = 0u64;
    let (mut start, mut end) = (u64::MAX, 0u64);
    for m in rec.messages(None, &[])? {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                note.get_or_insert_with(|| format!("messages end early ({e}): the file was cut short"));
                break;
            }
        };
        total += 1;
        start = start.min(m.log_time);
        end = end.max(m.log_time);
        let a = acc.entry(m.channel.id).or_insert_with(|| Acc {
            topic: m.channel.topic.clone(),
            schema: m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            encoding: m.channel.message_encoding.clone(),
            ..Acc::default()
        });
        a.count += 1;
        if let Some(l) = a.last {
            a.max_gap = a.max_gap.max(m.log_time.saturating_sub(l));
        }
        a.first.get_or_insert(m.log_time);
        a.last = Some(m.log_time);
        if let Some(s) = a.last_seq {
            let d = m.sequence.wrapping_sub(s);
            if d == 0 || d > u32::MAX / 2 {
                a.restarts += 1;
            } else {
                a.drops += u64::from(d - 1);
            }
        }
        a.last_seq = Some(m.sequence);
    }
    let channels = acc
        .into_iter()
        .map(|(id, a)| {
            let single = a.topic.starts_with("/cdpr/")
                && stream_of_topic(&a.topic).is_some_and(|s| s != Stream::Command);
            ChannelInfo {
                id,
                rate_hz: rate(a.count, a.first.unwrap_or(0), a.last.unwrap_or(0)),
                max_gap_s: Some(a.max_gap as f64 * 1e-9),
                sequence_drops: single.then_some(a.drops),
                sequence_restarts: single.then_some(a.restarts),
                sequence_decimated: None,
                topic: a.topic,
                schema: a.schema,
                message_encoding: a.encoding,
                count: a.count,
                first_log_ns: a.first,
                last_log_ns: a.last,
            }
        })
        .collect();
    let recorder_stats = recorder_stats(&metadata);
    Ok(FileInfo {
        path: String::new(),
        bytes: 0,
        method: ReadMethod::LinearScan,
        complete: false,
        note,
        start_ns: (total > 0).then_some(start),
        end_ns: (total > 0).then_some(end),
        duration_s: if total > 0 {
            (end - start) as f64 * 1e-9
        } else {
            0.0
        },
        message_count: total,
        chunk_count: Some(chunks),
        channels,
        metadata,
        attachments,
        recorder_stats,
    })
}

/// A human summary of `i`.
/// A wall-clock time (ns since the Unix epoch, as the recorder logs) for people:
/// `2025-12-22 04:21:03.123 UTC` (no time-zone database: UTC is what every reader shares).
pub fn utc(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let ms = (ns % 1_000_000_000) / 1_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm, proleptic Gregorian).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}.{ms:03} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

pub fn render(i: &FileInfo) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "file:      {} ({} bytes)", i.path, i.bytes);
    let how = match i.method {
        ReadMethod::Summary => "summary (index)".to_string(),
        ReadMethod::LinearScan if i.complete => "linear scan (forced)".to_string(),
        ReadMethod::LinearScan => {
            "linear scan: the file has no summary (recorder did not stop cleanly)".to_string()
        }
    };
    let _ = writeln!(s, "read by:   {how}");
    if let Some(n) = &i.note {
        let _ = writeln!(s, "note:      {n}");
    }
    if let Some(md) = i.metadata.get(crate::writer::METADATA_SESSION) {
        let g = |k: &str| md.get(k).cloned().unwrap_or_default();
        let _ = writeln!(
            s,
            "session:   robot {}, cdpr {}, config {}, started {} (unix s)",
            g("robot"),
            g("software_version"),
            g("config_path"),
            g("start_time_unix_s")
        );
    }
    if let Some(md) = i.metadata.get(crate::remote::METADATA_REMOTE) {
        let g = |k: &str| md.get(k).cloned().unwrap_or_default();
        let _ = writeln!(
            s,
            "remote:    recorded from {} ({}); not available remotely, channels empty: {}",
            g("source"),
            g("streams_recorded"),
            g("streams_unavailable")
        );
        let _ = writeln!(s, "           telemetry: {}", g("telemetry"));
        if let Some(rt) = i
            .recorder_stats
            .as_ref()
            .and_then(|r| r.remote_telemetry.as_ref())
        {
            let _ = match (rt.lost, rt.decimated) {
                (Some(l), Some(d)) => writeln!(
                    s,
                    "           telemetry gaps (whole recording): {} = {d} decimated by the bridge + {l} lost \
                     ({} published, {} arrived)",
                    rt.sequence_gaps,
                    rt.bridge_published.unwrap_or(0),
                    rt.arrived.unwrap_or(0)
                ),
                _ => writeln!(
                    s,
                    "           telemetry gaps: {}, decimation and losses not told apart ({})",
                    rt.sequence_gaps, rt.method
                ),
            };
        }
    }
    if let (Some(a), Some(b)) = (i.start_ns, i.end_ns) {
        let _ = writeln!(s, "time:      {} .. {}", utc(a), utc(b));
    }
    let _ = writeln!(
        s,
        "duration:  {:.3} s, {} messages, {} chunks, attachments: {}",
        i.duration_s,
        i.message_count,
        i.chunk_count.map_or("?".into(), |c| c.to_string()),
        if i.attachments.is_empty() {
            "none".to_string()
        } else {
            i.attachments.join(", ")
        }
    );
    let _ = writeln!(
        s,
        "{:<34} {:<24} {:>9} {:>9} {:>10} {:>7}",
        "topic", "schema", "count", "rate Hz", "max gap s", "drops"
    );
    for c in &i.channels {
        let _ = writeln!(
            s,
            "{:<34} {:<24} {:>9} {:>9} {:>10} {:>7}",
            c.topic,
            c.schema,
            c.count,
            c.rate_hz.map_or("-".into(), |r| format!("{r:.1}")),
            c.max_gap_s.map_or("?".into(), |g| format!("{g:.4}")),
            c.sequence_drops.map_or("-".into(), |d| d.to_string()),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::utc;

    /// Against Python's `datetime.fromtimestamp(ns / 1e9, timezone.utc)` (truncated to ms).
    #[test]
    fn utc_times_read_as_calendar_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00:00.000 UTC");
        assert_eq!(utc(1_766_377_263_123_456_789), "2025-12-22 04:21:03.123 UTC");
        assert_eq!(utc(951_782_400_000_000_000), "2000-02-29 00:00:00.000 UTC");
    }
}
