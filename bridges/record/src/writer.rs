//! [`SessionWriter`]: samples into an MCAP file (chunked, zstd), with per-channel statistics.
//! The file is a complete MCAP file at every instant ([`crate::staging`]).

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use cdpr_model::Robot;
use cdpr_msgs::{DriveFeedback, Stream};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use serde::{Deserialize, Serialize};

use cdpr_foxglove::SceneBuilder;
use cdpr_zenoh::egress::Origin;
use foxglove::Encode;

use crate::ports::Sample;
use crate::staging::{Committer, Staging};
use crate::topics::{self, MESSAGE_ENCODING, SCHEMA_ENCODING};

/// One channel (and one sequence tracker) per stream.
const N_STREAMS: usize = Stream::ALL.len();

/// Name of the metadata record written at start.
pub const METADATA_SESSION: &str = "cdpr";
/// Name of the metadata record written at a clean stop (its key `stats` holds
/// [`RecorderStats`] as JSON).
pub const METADATA_STATS: &str = "cdpr-recorder-stats";
/// Name of the config attachment.
pub const CONFIG_ATTACHMENT: &str = "robot.toml";

/// What the session is (metadata `cdpr`).
#[derive(Debug, Clone)]
pub struct SessionInfo {
    pub software_version: String,
    pub robot: String,
    /// The config file, or `(embedded default)`.
    pub config_path: String,
    /// The config's TOML text (attached as `robot.toml`).
    pub config_toml: String,
    /// Wall clock at start, ns since the Unix epoch.
    pub start_time_ns: u64,
}

/// How the file is written.
#[derive(Debug, Clone, Copy)]
pub struct WriterOptions {
    /// Chunk size (bytes) at which a chunk is closed regardless of time.
    pub chunk_size: u64,
    /// zstd level.
    pub zstd_level: u32,
    /// Foxglove frames and scene at most this often (Hz); 0: none.
    pub foxglove_hz: f64,
    /// Every event also as `foxglove.Log`.
    pub foxglove_log: bool,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            chunk_size: 4 << 20,
            zstd_level: 3,
            foxglove_hz: 50.0,
            foxglove_log: true,
        }
    }
}

/// Statistics of one recorded stream, kept live by the writer.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamStats {
    pub count: u64,
    pub first_log_ns: Option<u64>,
    pub last_log_ns: Option<u64>,
    /// Largest gap between consecutive log times, ns, and the log time where it ended.
    pub max_gap_ns: u64,
    pub max_gap_at_ns: u64,
    /// Samples missing by sequence number (`n - last - 1` for a forward jump); for
    /// commands, per source id.
    pub sequence_drops: u64,
    /// Times the sequence went backwards or repeated (a restarted publisher).
    pub sequence_restarts: u64,
    /// Sequence gaps that are the source's decimation, not losses, and so not in
    /// `sequence_drops`: remote telemetry, which the bridge publishes at its state rate
    /// (set at the end of a remote recording, [`crate::decimation`]). 0 in older files.
    #[serde(default)]
    pub decimated: u64,
    /// Bytes of JSON written.
    pub bytes: u64,
}

/// Per-stream sequence tracking.
#[derive(Debug, Clone, Default)]
pub struct SequenceTracker {
    last: BTreeMap<Vec<u8>, u32>,
}

impl SequenceTracker {
    /// Accounts for `seq` from `source`: returns (dropped, restarted).
    pub fn push(&mut self, source: &[u8], seq: u32) -> (u64, bool) {
        match self.last.insert(source.to_vec(), seq) {
            None => (0, false),
            Some(last) => {
                let d = seq.wrapping_sub(last);
                if d == 0 || d > u32::MAX / 2 {
                    (0, true)
                } else {
                    (u64::from(d - 1), false)
                }
            }
        }
    }
}

impl StreamStats {
    /// Accounts for one sample logged at `log_ns`.
    pub fn push(&mut self, log_ns: u64, bytes: usize, drops: u64, restart: bool) {
        if let Some(last) = self.last_log_ns {
            let gap = log_ns.saturating_sub(last);
            if gap > self.max_gap_ns {
                self.max_gap_ns = gap;
                self.max_gap_at_ns = log_ns;
            }
        }
        self.first_log_ns.get_or_insert(log_ns);
        self.last_log_ns = Some(log_ns);
        self.count += 1;
        self.bytes += bytes as u64;
        self.sequence_drops += drops;
        self.sequence_restarts += u64::from(restart);
    }
}

/// What the recorder measured (metadata `cdpr-recorder-stats`, and `cdpr record`'s summary).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecorderStats {
    /// Per stream name (`telemetry`, ...).
    pub streams: BTreeMap<String, StreamStats>,
    /// Foxglove messages written.
    pub foxglove_messages: u64,
    /// Chunks closed by time (every `chunk_period`).
    pub timed_flushes: u64,
    /// Largest number of samples waiting between the receiving thread and the writer.
    pub max_backlog: u64,
    /// Receive-loop iterations, and the largest interval between two drains (ns).
    pub drain_loops: u64,
    pub max_drain_interval_ns: u64,
    /// A remote recording's telemetry: decimation and losses told apart by the bridge's
    /// counters ([`crate::decimation`]); absent for a local recording.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote_telemetry: Option<crate::decimation::RemoteTelemetryStats>,
}

impl RecorderStats {
    /// Sequence drops over every stream but commands (whose sequences are per source).
    pub fn drops(&self, stream: Stream) -> u64 {
        self.streams.get(stream.suffix()).map_or(0, |s| s.sequence_drops)
    }
}

/// A channel of Foxglove message type `M` (its schema and encoding from the SDK).
fn foxglove_channel<M: Encode, W: Write + Seek>(
    mcap: &mut Writer<W>,
    topic: &str,
    meta: &BTreeMap<String, String>,
) -> mcap::McapResult<u16> {
    let schema = M::get_schema().expect("Foxglove's well-known types have schemas");
    let id = mcap.add_schema(&schema.name, &schema.encoding, &schema.data)?;
    mcap.add_channel(id, topic, &M::get_message_encoding(), meta)
}

/// An MCAP writer for one session.
pub struct SessionWriter<W: Write + Seek> {
    mcap: Writer<Staging>,
    file: Committer<W>,
    channels: [u16; N_STREAMS],
    tf_channel: u16,
    scene_channel: u16,
    log_channel: u16,
    scene: SceneBuilder,
    /// Log time of the last fixed scene (frame, plate, sphere...): again every second, so a
    /// viewer that seeks anywhere sees the whole robot.
    last_fixed_ns: Option<u64>,
    options: WriterOptions,
    trackers: [SequenceTracker; N_STREAMS],
    stats: RecorderStats,
    last_foxglove_ns: Option<u64>,
    last_feedback: Option<DriveFeedback>,
    seq: u32,
}

fn index(s: Stream) -> usize {
    Stream::ALL
        .iter()
        .position(|x| *x == s)
        .expect("a stream is in Stream::ALL")
}

impl<W: Write + Seek> SessionWriter<W> {
    /// Starts the file: schemas and channels, the `cdpr` metadata, the config attachment.
    pub fn new(w: W, session: &SessionInfo, robot: &Robot, options: WriterOptions) -> mcap::McapResult<Self> {
        let (file, staging) = Committer::new(w);
        let mut mcap = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.zstd_level)
            .chunk_size(Some(options.chunk_size))
            .profile("")
            .library(format!("cdpr-record {}", env!("CARGO_PKG_VERSION")))
            // Each chunk built in memory and written whole (see `crate::staging`).
            .disable_seeking(true)
            .create(staging)?;
        let mut channels = [0u16; N_STREAMS];
        let mut meta = BTreeMap::new();
        meta.insert("robot".to_string(), session.robot.clone());
        for s in Stream::ALL {
            let schema = mcap.add_schema(
                topics::schema_name(s),
                SCHEMA_ENCODING,
                topics::schema_text(s).as_bytes(),
            )?;
            meta.insert("type_name".to_string(), s.type_name().to_string());
            channels[index(s)] =
                mcap.add_channel(schema, &topics::topic(&session.robot, s), MESSAGE_ENCODING, &meta)?;
        }
        meta.remove("type_name");
        // The Foxglove channels: the SDK's own schemas and encoding (protobuf), the topics
        // of the live view (`cdpr bridge --foxglove`), so a recording looks like the robot did.
        let fox = cdpr_foxglove::topics::Topics::new(&session.robot);
        let tf_channel = foxglove_channel::<foxglove::schemas::FrameTransform, _>(&mut mcap, &fox.tf, &meta)?;
        let scene_channel =
            foxglove_channel::<foxglove::schemas::SceneUpdate, _>(&mut mcap, &fox.scene, &meta)?;
        let log_channel = foxglove_channel::<foxglove::schemas::Log, _>(&mut mcap, &fox.log, &meta)?;
        let mut md = BTreeMap::new();
        md.insert("software_version".to_string(), session.software_version.clone());
        md.insert("robot".to_string(), session.robot.clone());
        md.insert("config_path".to_string(), session.config_path.clone());
        md.insert("start_time_ns".to_string(), session.start_time_ns.to_string());
        md.insert(
            "start_time_unix_s".to_string(),
            format!("{:.3}", session.start_time_ns as f64 * 1e-9),
        );
        mcap.write_metadata(&Metadata {
            name: METADATA_SESSION.to_string(),
            metadata: md,
        })?;
        mcap.attach(&Attachment {
            log_time: session.start_time_ns,
            create_time: session.start_time_ns,
            name: CONFIG_ATTACHMENT.to_string(),
            media_type: "application/toml".to_string(),
            data: std::borrow::Cow::Borrowed(session.config_toml.as_bytes()),
        })?;
        // Header, channels, metadata and attachment reach the disk now: a recorder killed
        // before its first chunk still leaves a readable file.
        mcap.flush()?;
        let mut w = Self {
            mcap,
            file,
            channels,
            tf_channel,
            scene_channel,
            log_channel,
            scene: SceneBuilder::new(robot),
            last_fixed_ns: None,
            options,
            trackers: Default::default(),
            stats: RecorderStats::default(),
            last_foxglove_ns: None,
            last_feedback: None,
            seq: 0,
        };
        w.file.commit(false)?;
        Ok(w)
    }

    /// Writes one sample received at wall-clock `log_ns`.
    pub fn write(&mut self, log_ns: u64, sample: &Sample) -> mcap::McapResult<()> {
        self.write_from(log_ns, sample, None)
    }

    /// [`Self::write`], counting the sequence per `sender` (a stream with several numbering
    /// senders, like the events a bridge forwards and its own); `None`: per command source,
    /// one sequence for every other stream.
    pub fn write_from(
        &mut self,
        log_ns: u64,
        sample: &Sample,
        sender: Option<&[u8]>,
    ) -> mcap::McapResult<()> {
        let stream = sample.stream();
        let i = index(stream);
        let data = topics::encode(sample);
        let source: &[u8] = match (sender, sample) {
            (Some(s), _) => s,
            (None, Sample::Command(c)) => &c.source_id,
            _ => &[],
        };
        let (drops, restart) = self.trackers[i].push(source, sample.sequence());
        self.stats
            .streams
            .entry(stream.suffix().to_string())
            .or_default()
            .push(log_ns, data.len(), drops, restart);
        self.mcap.write_to_known_channel(
            &MessageHeader {
                channel_id: self.channels[i],
                // The payload's own sequence (per source for commands): `cdpr info` counts
                // drops from it without parsing the JSON.
                sequence: sample.sequence(),
                log_time: log_ns,
                publish_time: sample.timestamp_ns(),
            },
            &data,
        )?;
        match sample {
            Sample::Feedback(f) => self.last_feedback = Some(*f),
            Sample::Event(e) if self.options.foxglove_log => {
                let origin = if sender == Some(crate::remote::SENDER_BRIDGE) {
                    Origin::Bridge
                } else {
                    Origin::Core
                };
                let log = cdpr_foxglove::log::log(e, origin, None, None, log_ns);
                self.write_encoded(self.log_channel, log_ns, e.timestamp_ns, &log)?;
            }
            Sample::Telemetry(t) if self.options.foxglove_hz > 0.0 => {
                let period = (1e9 / self.options.foxglove_hz) as u64;
                if self.last_foxglove_ns.is_none_or(|l| log_ns >= l + period) {
                    self.last_foxglove_ns = Some(log_ns);
                    self.write_foxglove(log_ns, t)?;
                }
            }
            _ => {}
        }
        // A chunk that just filled up goes to the file now.
        self.file.commit(false)?;
        Ok(())
    }

    fn write_foxglove(&mut self, log_ns: u64, t: &cdpr_msgs::Telemetry) -> mcap::McapResult<()> {
        let imu = self
            .last_feedback
            .as_ref()
            .and_then(|f| f.imu_orientation().copied());
        for tf in self.scene.transforms(t, imu.as_ref(), log_ns) {
            self.write_encoded(self.tf_channel, log_ns, t.timestamp_ns, &tf)?;
        }
        if self.last_fixed_ns.is_none_or(|l| log_ns >= l + 1_000_000_000) {
            self.last_fixed_ns = Some(log_ns);
            let fixed = self.scene.fixed(log_ns);
            self.write_encoded(self.scene_channel, log_ns, t.timestamp_ns, &fixed)?;
        }
        let cables = self.scene.cables(t, log_ns);
        self.write_encoded(self.scene_channel, log_ns, t.timestamp_ns, &cables)
    }

    fn write_encoded<M: Encode>(
        &mut self,
        channel: u16,
        log_ns: u64,
        publish_ns: u64,
        m: &M,
    ) -> mcap::McapResult<()> {
        let mut data = Vec::with_capacity(m.encoded_len().unwrap_or(256));
        m.encode(&mut data)
            .expect("a Foxglove message encodes into a growable buffer");
        self.seq = self.seq.wrapping_add(1);
        self.stats.foxglove_messages += 1;
        self.mcap.write_to_known_channel(
            &MessageHeader {
                channel_id: channel,
                sequence: self.seq,
                log_time: log_ns,
                publish_time: publish_ns,
            },
            &data,
        )
    }

    /// Writes one more metadata record (e.g. [`crate::remote::METADATA_REMOTE`]), flushed at
    /// once like the session's own.
    pub fn add_metadata(&mut self, name: &str, metadata: BTreeMap<String, String>) -> mcap::McapResult<()> {
        self.mcap.write_metadata(&Metadata {
            name: name.to_string(),
            metadata,
        })?;
        self.mcap.flush()?;
        Ok(self.file.commit(false)?)
    }

    /// Closes the current chunk and flushes it to the file (a killed recorder loses at
    /// most what came after).
    pub fn flush(&mut self) -> mcap::McapResult<()> {
        self.stats.timed_flushes += 1;
        self.mcap.flush()?;
        Ok(self.file.commit(false)?)
    }

    /// Bytes of the file written so far (the provisional end not counted): what a split
    /// by size compares with its limit.
    pub fn bytes_committed(&self) -> u64 {
        self.file.committed()
    }

    /// Makes this (new) file continue `from`, the previous part of a split recording: its
    /// sequence trackers, taken, so a sample missing at the boundary counts as one drop, in
    /// this part. Nothing else carries over: the Foxglove frames start again with this
    /// part's first telemetry, so a part opened alone shows the scene from its start.
    pub fn carry_over(&mut self, from: &mut Self) {
        self.trackers = std::mem::take(&mut from.trackers);
    }

    /// The statistics so far.
    pub fn stats(&self) -> &RecorderStats {
        &self.stats
    }

    /// Mutable statistics (the loop adds its own counters).
    pub fn stats_mut(&mut self) -> &mut RecorderStats {
        &mut self.stats
    }

    /// Writes the statistics metadata and the summary; returns the statistics and the
    /// underlying writer.
    pub fn finish(mut self) -> mcap::McapResult<(RecorderStats, W)> {
        let mut md = BTreeMap::new();
        md.insert(
            "stats".to_string(),
            serde_json::to_string(&self.stats).expect("stats serialize"),
        );
        self.mcap.write_metadata(&Metadata {
            name: METADATA_STATS.to_string(),
            metadata: md,
        })?;
        self.mcap.finish()?;
        self.file.commit(true)?;
        Ok((self.stats, self.file.into_inner()))
    }
}
