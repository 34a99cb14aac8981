//! Split recordings (`cdpr record --split-size`, `--split-duration`), after rosbag2: the
//! session goes into numbered parts `<stem>_0.<ext>`, `<stem>_1.<ext>`, … next to `--out`
//! (`rec.mcap` → `rec_0.mcap`, `rec_1.mcap`), each a complete MCAP file of its own (header,
//! schemas, channels, the `cdpr` metadata, the `robot.toml` attachment, its own recorder
//! statistics and summary when closed, a valid MCAP prefix at every instant like any
//! recording, [`crate::staging`]), so each part opens alone in any reader.
//!
//! A sample goes to exactly one part, in arrival order, and a part is closed only between
//! two samples: concatenated, the parts hold what an unsplit recording would. By duration,
//! part `k` holds the samples logged in `[start + k·D, start + (k+1)·D)` (`start` = the
//! session's start; a window without samples makes no part, numbering stays consecutive).
//! By size, a part is closed at the first chunk boundary at or past the size, so it exceeds
//! it by at most one chunk (the chunk size is capped at the split size).
//!
//! The parts are one recording: sequence tracking carries over
//! ([`SessionWriter::carry_over`]), so a sample missing at a boundary counts as a drop of
//! the next part (the Foxglove frames start again in each part, which then shows the scene
//! from its start); the totals ([`SplitWriter::finish`]) are the parts'
//! statistics merged, gaps across boundaries included. Each part says where it is in the
//! series in its metadata [`METADATA_SPLIT`].

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Duration;

use cdpr_model::Robot;
use cdpr_msgs::Stream;
use serde::Serialize;

use crate::ports::Sample;
use crate::writer::{RecorderStats, SessionInfo, SessionWriter, StreamStats, WriterOptions};
use crate::RecordError;

/// Name of the metadata record of a part (keys `part`, `previous`, `split_size_bytes`,
/// `split_duration_s`).
pub const METADATA_SPLIT: &str = "cdpr-split";

/// Smallest `--split-size`: a part holds its header, schemas, channels and the config
/// (some tens of kB) besides messages; smaller limits would make a part of every chunk.
pub const MIN_SPLIT_BYTES: u64 = 64 << 10;

/// A split value that cannot be used; each names its flag.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SplitError {
    #[error(
        "--split-size `{0}` is not a size: bytes, or a number with K, M, G or T (powers of \
         1024; KB, MB, GB, TB: powers of 1000), e.g. 500M"
    )]
    Size(String),
    #[error("--split-size must be at least {MIN_SPLIT_BYTES} bytes (64K): a part also holds its header, schemas and config; got {0}")]
    SizeTooSmall(u64),
    #[error("--split-duration `{0}` is not a positive number of seconds")]
    Duration(String),
}

/// `--split-size`: bytes, or a number (decimals allowed) with a unit `K`/`M`/`G`/`T`
/// (`KiB`…: powers of 1024) or `KB`/`MB`/`GB`/`TB` (powers of 1000), any case, like GNU
/// coreutils; a trailing `B` alone is bytes.
pub fn parse_split_size(s: &str) -> Result<u64, SplitError> {
    let bad = || SplitError::Size(s.to_string());
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let n: f64 = num.parse().map_err(|_| bad())?;
    let scale: u64 = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1,
        "K" | "KIB" => 1 << 10,
        "M" | "MIB" => 1 << 20,
        "G" | "GIB" => 1 << 30,
        "T" | "TIB" => 1 << 40,
        "KB" => 1_000,
        "MB" => 1_000_000,
        "GB" => 1_000_000_000,
        "TB" => 1_000_000_000_000,
        _ => return Err(bad()),
    };
    let bytes = n * scale as f64;
    if !bytes.is_finite() || bytes >= u64::MAX as f64 {
        return Err(bad());
    }
    let bytes = bytes.round() as u64;
    if bytes < MIN_SPLIT_BYTES {
        return Err(SplitError::SizeTooSmall(bytes));
    }
    Ok(bytes)
}

/// `--split-duration`: seconds (decimals allowed, an `s` after them too), positive.
pub fn parse_split_duration(s: &str) -> Result<Duration, SplitError> {
    let t = s.trim();
    let t = t.strip_suffix('s').unwrap_or(t);
    match t.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v < 1e12 => Ok(Duration::from_secs_f64(v)),
        _ => Err(SplitError::Duration(s.to_string())),
    }
}

/// When to start the next part; neither set: one file, named as given.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SplitPolicy {
    pub max_bytes: Option<u64>,
    pub max_duration: Option<Duration>,
}

impl SplitPolicy {
    pub fn is_split(&self) -> bool {
        self.max_bytes.is_some() || self.max_duration.is_some()
    }
}

/// Part `index` of a split recording asked for as `out`: `<stem>_<index>.<ext>` in the
/// same directory (`mcap` when `out` has no extension).
pub fn part_path(out: &Path, index: usize) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "recording".to_string(), |s| s.to_string_lossy().into_owned());
    let ext = out
        .extension()
        .map_or_else(|| "mcap".to_string(), |e| e.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}_{index}.{ext}"))
}

/// A closed file of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Part {
    pub path: PathBuf,
    pub bytes: u64,
    /// Messages in it, Foxglove ones included.
    pub messages: u64,
}

impl StreamStats {
    /// Adds `next`, the same stream's statistics in the following part: counts summed, the
    /// largest gap over both and across the boundary.
    pub fn merge(&mut self, next: &StreamStats) {
        if let (Some(last), Some(first)) = (self.last_log_ns, next.first_log_ns) {
            let gap = first.saturating_sub(last);
            if gap > self.max_gap_ns {
                self.max_gap_ns = gap;
                self.max_gap_at_ns = first;
            }
        }
        if next.max_gap_ns > self.max_gap_ns {
            self.max_gap_ns = next.max_gap_ns;
            self.max_gap_at_ns = next.max_gap_at_ns;
        }
        self.first_log_ns = self.first_log_ns.or(next.first_log_ns);
        self.last_log_ns = next.last_log_ns.or(self.last_log_ns);
        self.count += next.count;
        self.bytes += next.bytes;
        self.sequence_drops += next.sequence_drops;
        self.sequence_restarts += next.sequence_restarts;
        self.decimated += next.decimated;
    }
}

impl RecorderStats {
    /// Adds `next`, the statistics of the following part.
    pub fn merge(&mut self, next: &RecorderStats) {
        for (k, s) in &next.streams {
            self.streams.entry(k.clone()).or_default().merge(s);
        }
        self.foxglove_messages += next.foxglove_messages;
        self.timed_flushes += next.timed_flushes;
        self.max_backlog = self.max_backlog.max(next.max_backlog);
        self.drain_loops += next.drain_loops;
        self.max_drain_interval_ns = self.max_drain_interval_ns.max(next.max_drain_interval_ns);
        if next.remote_telemetry.is_some() {
            self.remote_telemetry.clone_from(&next.remote_telemetry);
        }
    }

    /// Messages counted, Foxglove ones included.
    pub fn messages(&self) -> u64 {
        self.streams.values().map(|s| s.count).sum::<u64>() + self.foxglove_messages
    }
}

/// A recording written as one file or as parts ([`SplitPolicy`]); the one writer of
/// `cdpr record`, local and remote.
pub struct SplitWriter {
    out: PathBuf,
    policy: SplitPolicy,
    session: SessionInfo,
    robot: Robot,
    options: WriterOptions,
    /// Written into every part (e.g. `cdpr-remote`).
    metadata: Vec<(String, BTreeMap<String, String>)>,
    current: SessionWriter<BufWriter<File>>,
    path: PathBuf,
    index: usize,
    /// Bytes of the current part before its first chunk.
    header_bytes: u64,
    messages_in_part: u64,
    /// End of the current part's time window (split by duration), log ns.
    window_end_ns: Option<u64>,
    /// The closed parts' statistics, merged.
    done: RecorderStats,
    parts: Vec<Part>,
}

impl SplitWriter {
    /// Starts the recording: `out` itself, or its part 0 when split.
    pub fn create(
        out: &Path,
        policy: SplitPolicy,
        session: &SessionInfo,
        robot: &Robot,
        mut options: WriterOptions,
    ) -> Result<Self, RecordError> {
        if let Some(max) = policy.max_bytes {
            options.chunk_size = options.chunk_size.min(max);
        }
        let path = if policy.is_split() {
            part_path(out, 0)
        } else {
            out.to_path_buf()
        };
        let current = open(&path, session, robot, options)?;
        let window_end_ns = policy
            .max_duration
            .map(|d| session.start_time_ns + d.as_nanos() as u64);
        let mut w = Self {
            out: out.to_path_buf(),
            policy,
            session: session.clone(),
            robot: robot.clone(),
            options,
            metadata: Vec::new(),
            header_bytes: current.bytes_committed(),
            current,
            path,
            index: 0,
            messages_in_part: 0,
            window_end_ns,
            done: RecorderStats::default(),
            parts: Vec::new(),
        };
        w.write_split_metadata()?;
        Ok(w)
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes a metadata record into this part and every later one.
    pub fn add_metadata(
        &mut self,
        name: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        self.current.add_metadata(name, metadata.clone())?;
        self.metadata.push((name.to_string(), metadata));
        self.header_bytes = self.current.bytes_committed();
        Ok(())
    }

    /// [`SessionWriter::write`], into the part it belongs to.
    pub fn write(&mut self, log_ns: u64, sample: &Sample) -> Result<(), RecordError> {
        self.write_from(log_ns, sample, None)
    }

    /// [`SessionWriter::write_from`], into the part it belongs to.
    pub fn write_from(
        &mut self,
        log_ns: u64,
        sample: &Sample,
        sender: Option<&[u8]>,
    ) -> Result<(), RecordError> {
        if let (Some(end), Some(d)) = (self.window_end_ns, self.policy.max_duration) {
            if log_ns >= end {
                let d = d.as_nanos() as u64;
                let k = (log_ns - self.session.start_time_ns.min(log_ns)) / d;
                self.window_end_ns = Some(self.session.start_time_ns + (k + 1) * d);
                if self.messages_in_part > 0 {
                    self.next_part()?;
                }
            }
        }
        self.current.write_from(log_ns, sample, sender)?;
        self.messages_in_part += 1;
        self.split_by_size()
    }

    /// [`SessionWriter::flush`] (the chunk closed by time), then a split by size if due.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.current.flush()?;
        self.split_by_size()
    }

    /// The current part's statistics (the loop's counters go there: the last part's file
    /// holds them, and the totals).
    pub fn stats_mut(&mut self) -> &mut RecorderStats {
        self.current.stats_mut()
    }

    /// The whole recording's statistics so far.
    pub fn total_stats(&self) -> RecorderStats {
        let mut t = self.done.clone();
        t.merge(self.current.stats());
        t
    }

    /// Parts closed so far (the current one not counted).
    pub fn parts_closed(&self) -> usize {
        self.parts.len()
    }

    /// Closes the last part; returns the whole recording's statistics and every part.
    pub fn finish(self) -> Result<(RecorderStats, Vec<Part>), RecordError> {
        let Self {
            current,
            path,
            mut done,
            mut parts,
            ..
        } = self;
        let (stats, part) = close(current, &path)?;
        done.merge(&stats);
        parts.push(part);
        if let Some(rt) = done.remote_telemetry.clone() {
            if let Some(t) = done.streams.get_mut(Stream::Telemetry.suffix()) {
                rt.apply(t);
            }
        }
        Ok((done, parts))
    }

    fn split_by_size(&mut self) -> Result<(), RecordError> {
        let committed = self.current.bytes_committed();
        match self.policy.max_bytes {
            Some(max) if committed >= max && committed > self.header_bytes => self.next_part(),
            _ => Ok(()),
        }
    }

    fn next_part(&mut self) -> Result<(), RecordError> {
        let path = part_path(&self.out, self.index + 1);
        let mut next = open(&path, &self.session, &self.robot, self.options)?;
        next.carry_over(&mut self.current);
        let prev = std::mem::replace(&mut self.current, next);
        let prev_path = std::mem::replace(&mut self.path, path);
        let (stats, part) = close(prev, &prev_path)?;
        self.done.merge(&stats);
        self.parts.push(part);
        self.index += 1;
        self.messages_in_part = 0;
        for (name, md) in self.metadata.clone() {
            self.current.add_metadata(&name, md)?;
        }
        self.write_split_metadata()?;
        self.header_bytes = self.current.bytes_committed();
        tracing::info!(part = self.index, file = %self.path.display(), "next part");
        Ok(())
    }

    fn write_split_metadata(&mut self) -> Result<(), RecordError> {
        if !self.policy.is_split() {
            return Ok(());
        }
        let mut md = BTreeMap::new();
        md.insert("part".to_string(), self.index.to_string());
        let previous = self.parts.last().and_then(|p| p.path.file_name());
        md.insert(
            "previous".to_string(),
            previous.map_or_else(String::new, |f| f.to_string_lossy().into_owned()),
        );
        if let Some(b) = self.policy.max_bytes {
            md.insert("split_size_bytes".to_string(), b.to_string());
        }
        if let Some(d) = self.policy.max_duration {
            md.insert("split_duration_s".to_string(), format!("{}", d.as_secs_f64()));
        }
        self.current.add_metadata(METADATA_SPLIT, md)?;
        self.header_bytes = self.current.bytes_committed();
        Ok(())
    }
}

fn open(
    path: &Path,
    session: &SessionInfo,
    robot: &Robot,
    options: WriterOptions,
) -> Result<SessionWriter<BufWriter<File>>, RecordError> {
    let file = File::create(path).map_err(|e| RecordError::Io(path.display().to_string(), e))?;
    Ok(SessionWriter::new(BufWriter::new(file), session, robot, options)?)
}

/// Ends one file: statistics metadata, summary and footer written, the file synced.
fn close(w: SessionWriter<BufWriter<File>>, path: &Path) -> Result<(RecorderStats, Part), RecordError> {
    let io = |e| RecordError::Io(path.display().to_string(), e);
    let (stats, bw) = w.finish()?;
    let f = bw.into_inner().map_err(|e| io(e.into_error()))?;
    f.sync_all().map_err(io)?;
    let bytes = f.metadata().map_err(io)?.len();
    let messages = stats.messages();
    Ok((
        stats,
        Part {
            path: path.to_path_buf(),
            bytes,
            messages,
        },
    ))
}

#[cfg(test)]
#[path = "split_tests.rs"]
mod tests;
