//! A streaming reader of recordings: messages chunk by chunk from the file, never the whole
//! file in memory, so that play, export and replay of a 1-hour recording (~2 GB) hold one
//! decompressed chunk (a few MiB) at a time, and a seek costs one chunk read.
//!
//! The index is the file's summary when it has one (read through the footer, a few
//! kilobytes). A file whose recorder was killed has none: its top-level records are
//! skimmed instead — record headers only, seeking past the data — to list the chunks and
//! their time ranges, stopping at the first record cut short, and each whole chunk is
//! decompressed once for its schema and channel records (the MCAP writer puts those in
//! chunks). Messages then come from `mcap::sans_io::IndexedReader` in file order from a
//! log time on, which for cdpr's single writer is also log-time order.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use cdpr_msgs::Stream;
use mcap::records::{ChunkIndex, Record};
use mcap::sans_io::indexed_reader::{IndexedReadEvent, IndexedReader, IndexedReaderOptions, ReadOrder};
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader};
use mcap::{Channel, Schema, Summary};

use crate::topics::stream_of_topic;
use crate::writer::CONFIG_ATTACHMENT;
use crate::RecordError;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
const OP_CHUNK: u8 = 0x06;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_ATTACHMENT: u8 = 0x09;
const OP_METADATA: u8 = 0x0C;
const OP_FOOTER: u8 = 0x02;
const OP_DATA_END: u8 = 0x0F;
const OP_MESSAGE_INDEX: u8 = 0x07;
const OP_MESSAGE: u8 = 0x05;

/// One message, owned (its bytes copied out of the decompressed chunk).
#[derive(Debug, Clone)]
pub struct Msg {
    pub channel: Arc<Channel<'static>>,
    /// The cdpr stream the channel carries (`None` for the Foxglove channels).
    pub stream: Option<Stream>,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// An open recording.
#[derive(Debug)]
pub struct Recording {
    path: PathBuf,
    summary: Summary,
    /// The file has a summary (the recorder stopped cleanly).
    complete: bool,
    /// Why the skim stopped early, for a file without summary.
    note: Option<String>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    attachments: Vec<String>,
    config: Option<String>,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RecordError + '_ {
    move |e| RecordError::Io(path.display().to_string(), e)
}

impl Recording {
    /// Opens `path` and reads its index (see the module docs).
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        Self::open_with(path, false)
    }

    /// [`Self::open`] ignoring the summary: the index from the file's own records, as for
    /// a file without one (what `cdpr info --scan` checks).
    pub fn open_for_scan(path: &Path) -> Result<Self, RecordError> {
        Self::open_with(path, true)
    }

    fn open_with(path: &Path, skim: bool) -> Result<Self, RecordError> {
        let mut f = File::open(path).map_err(io(path))?;
        let len = f.metadata().map_err(io(path))?.len();
        let mut head = [0u8; 8];
        f.read_exact(&mut head).map_err(io(path))?;
        if &head != MAGIC {
            return Err(RecordError::Other(format!(
                "{}: not an MCAP file",
                path.display()
            )));
        }
        let mut r = if !skim && has_footer(&mut f, len).map_err(io(path))? {
            Self::from_summary(path, &mut f)?
        } else {
            None
        }
        .map_or_else(|| Self::skim(path, &mut f, len), Ok)?;
        r.path = path.to_path_buf();
        Ok(r)
    }

    fn from_summary(path: &Path, f: &mut File) -> Result<Option<Self>, RecordError> {
        let mut reader = SummaryReader::new();
        while let Some(ev) = reader.next_event() {
            match ev? {
                SummaryReadEvent::ReadRequest(n) => {
                    let got = f.read(reader.insert(n)).map_err(io(path))?;
                    reader.notify_read(got);
                }
                SummaryReadEvent::SeekRequest(to) => {
                    let at = f.seek(to).map_err(io(path))?;
                    reader.notify_seeked(at);
                }
            }
        }
        let Some(summary) = reader.finish() else {
            return Ok(None);
        };
        if summary.chunk_indexes.is_empty() && summary.stats.as_ref().is_some_and(|s| s.message_count > 0) {
            return Err(RecordError::Other(format!(
                "{}: messages outside chunks are not supported (cdpr writes chunked files)",
                path.display()
            )));
        }
        let mut metadata = BTreeMap::new();
        for m in &summary.metadata_indexes {
            if let Some(Record::Metadata(md)) = read_record(f, m.offset, m.length)
                .map_err(io(path))?
                .as_ref()
                .and_then(|(op, b)| mcap::parse_record(*op, b).ok())
            {
                metadata.insert(md.name, md.metadata);
            }
        }
        let mut config = None;
        let attachments = summary
            .attachment_indexes
            .iter()
            .map(|a| a.name.clone())
            .collect();
        for a in &summary.attachment_indexes {
            if a.name != CONFIG_ATTACHMENT {
                continue;
            }
            if let Some((op, b)) = read_record(f, a.offset, a.length).map_err(io(path))? {
                if let Ok(Record::Attachment { data, .. }) = mcap::parse_record(op, &b) {
                    config = String::from_utf8(data.into_owned()).ok();
                }
            }
        }
        Ok(Some(Self {
            path: PathBuf::new(),
            summary,
            complete: true,
            note: None,
            metadata,
            attachments,
            config,
        }))
    }

    /// The index of a file without summary, from its top-level records: chunk headers
    /// (read without their data) and the message-index records after each chunk, which say
    /// which channels it holds. A chunk is decompressed only when it holds a channel whose
    /// definition has not been seen yet (the writer puts schemas and channels in chunks:
    /// for a cdpr recording, the first one), and every chunk not yet read if a channel is
    /// still unknown after that.
    fn skim(path: &Path, f: &mut File, len: u64) -> Result<Self, RecordError> {
        let mut schemas: HashMap<u16, Arc<Schema<'static>>> = HashMap::new();
        let mut channels: BTreeMap<u16, mcap::records::Channel> = BTreeMap::new();
        let mut chunk_indexes: Vec<ChunkIndex> = Vec::new();
        // The channel ids of each chunk's messages (from its message-index records).
        let mut chunk_channels: Vec<Vec<u16>> = Vec::new();
        let mut metadata = BTreeMap::new();
        let mut attachments = Vec::new();
        let mut config = None;
        let mut note = None;
        let mut at = 8u64;
        let mut on_record = |rec: Record<'_>, channels: &mut BTreeMap<u16, mcap::records::Channel>| match rec
        {
            Record::Schema { header, data } => {
                schemas.insert(
                    header.id,
                    Arc::new(Schema {
                        id: header.id,
                        name: header.name,
                        encoding: header.encoding,
                        data: std::borrow::Cow::Owned(data.into_owned()),
                    }),
                );
            }
            Record::Channel(c) => {
                channels.insert(c.id, c);
            }
            _ => {}
        };
        loop {
            if at + 9 > len {
                if at < len {
                    note = Some(format!("the file ends inside a record header at byte {at}"));
                }
                break;
            }
            let mut h = [0u8; 9];
            f.seek(SeekFrom::Start(at)).map_err(io(path))?;
            f.read_exact(&mut h).map_err(io(path))?;
            let op = h[0];
            let rlen = u64::from_le_bytes(h[1..9].try_into().expect("8 bytes"));
            let end = at.saturating_add(9).saturating_add(rlen);
            if end > len {
                note = Some(format!(
                    "the last record (opcode {op:#04x} at byte {at}) is cut short: the file was cut"
                ));
                break;
            }
            match op {
                OP_CHUNK => match chunk_header(f, at, end).map_err(io(path))? {
                    Some(c) => {
                        chunk_indexes.push(c);
                        chunk_channels.push(Vec::new());
                    }
                    None => {
                        note = Some(format!("a chunk at byte {at} is damaged: bad header"));
                        break;
                    }
                },
                OP_MESSAGE_INDEX => {
                    let mut id = [0u8; 2];
                    f.read_exact(&mut id).map_err(io(path))?;
                    if let Some(v) = chunk_channels.last_mut() {
                        v.push(u16::from_le_bytes(id));
                    }
                }
                OP_SCHEMA | OP_CHANNEL | OP_METADATA | OP_ATTACHMENT => {
                    let mut body = vec![0u8; rlen as usize];
                    f.read_exact(&mut body).map_err(io(path))?;
                    match mcap::parse_record(op, &body) {
                        Ok(Record::Metadata(m)) => {
                            metadata.insert(m.name, m.metadata);
                        }
                        Ok(Record::Attachment { header, data, .. }) => {
                            if header.name == CONFIG_ATTACHMENT {
                                config = String::from_utf8(data.into_owned()).ok();
                            }
                            attachments.push(header.name);
                        }
                        Ok(r) => on_record(r, &mut channels),
                        Err(e) => {
                            note = Some(format!("a record at byte {at} is damaged: {e}"));
                            break;
                        }
                    }
                }
                OP_MESSAGE => {
                    note.get_or_insert(format!(
                        "messages outside chunks (first at byte {at}) are not read (cdpr writes chunked files)"
                    ));
                }
                OP_DATA_END | OP_FOOTER => break,
                _ => {}
            }
            at = end;
        }
        // Channel definitions: from the chunks that need reading (see above).
        let mut read = vec![false; chunk_indexes.len()];
        for pass in 0..2 {
            for (i, c) in chunk_indexes.iter().enumerate() {
                let unknown = chunk_channels[i].is_empty()
                    || chunk_channels[i].iter().any(|id| !channels.contains_key(id));
                if read[i] || (pass == 0 && !unknown) {
                    continue;
                }
                read[i] = true;
                let mut body = vec![0u8; (c.chunk_length - 9) as usize];
                f.seek(SeekFrom::Start(c.chunk_start_offset + 9))
                    .map_err(io(path))?;
                f.read_exact(&mut body).map_err(io(path))?;
                let records = match mcap::parse_record(OP_CHUNK, &body) {
                    Ok(Record::Chunk { header, data }) => mcap::read::ChunkReader::new(header, &data)
                        .and_then(|r| r.collect::<Result<Vec<_>, _>>())
                        .map(|v| v.into_iter().map(|r| r.into_owned()).collect::<Vec<_>>()),
                    Ok(_) => Ok(Vec::new()),
                    Err(e) => Err(e),
                };
                match records {
                    Ok(v) => v.into_iter().for_each(|r| on_record(r, &mut channels)),
                    Err(e) => {
                        note.get_or_insert(format!(
                            "a chunk at byte {} is damaged: {e}",
                            c.chunk_start_offset
                        ));
                    }
                }
            }
            let all_known = chunk_channels
                .iter()
                .flatten()
                .all(|id| channels.contains_key(id));
            if all_known {
                break;
            }
        }
        let channels = channels
            .into_values()
            .map(|c| {
                let ch = Channel {
                    id: c.id,
                    topic: c.topic,
                    schema: schemas.get(&c.schema_id).cloned(),
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                };
                (c.id, Arc::new(ch))
            })
            .collect();
        Ok(Self {
            path: PathBuf::new(),
            summary: Summary {
                channels,
                schemas,
                chunk_indexes,
                ..Summary::default()
            },
            complete: false,
            note,
            metadata,
            attachments,
            config,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the file has its summary (the recorder stopped cleanly).
    pub fn complete(&self) -> bool {
        self.complete
    }

    /// Why the index of a file without summary stops early, if it does.
    pub fn note(&self) -> Option<&str> {
        self.note.as_deref()
    }

    pub fn summary(&self) -> &Summary {
        &self.summary
    }

    /// Metadata records by name.
    pub fn metadata(&self) -> &BTreeMap<String, BTreeMap<String, String>> {
        &self.metadata
    }

    /// The `cdpr` session metadata (empty if absent).
    pub fn session(&self) -> BTreeMap<String, String> {
        self.metadata
            .get(crate::writer::METADATA_SESSION)
            .cloned()
            .unwrap_or_default()
    }

    /// The attachments' names.
    pub fn attachments(&self) -> &[String] {
        &self.attachments
    }

    /// The attached robot config, if any.
    pub fn config_toml(&self) -> Option<&str> {
        self.config.as_deref()
    }

    /// First and last message log times, if there are messages: from the summary's
    /// statistics, else over the chunks that hold messages (a chunk of schema and channel
    /// records only, like the one the recorder flushes before its first sample, says 0-0).
    pub fn time_range(&self) -> Option<(u64, u64)> {
        if let Some(s) = self.summary.stats.as_ref() {
            return (s.message_count > 0).then_some((s.message_start_time, s.message_end_time));
        }
        let c = self
            .summary
            .chunk_indexes
            .iter()
            .filter(|c| c.message_start_time != 0 || c.message_end_time != 0);
        let first = c.clone().map(|c| c.message_start_time).min()?;
        let last = c.map(|c| c.message_end_time).max()?;
        Some((first, last))
    }

    /// The messages of `topics` (all when empty) logged at or after `from_log_ns`, in file
    /// order, one chunk in memory at a time.
    pub fn messages(&self, from_log_ns: Option<u64>, topics: &[String]) -> Result<Messages, RecordError> {
        let mut o = IndexedReaderOptions::new().with_order(ReadOrder::File);
        if let Some(t) = from_log_ns {
            o = o.starting_at(t);
        }
        if !topics.is_empty() {
            o = o.include_topics(topics.iter().cloned());
        }
        let reader = IndexedReader::new_with_options(&self.summary, o)?;
        let file = File::open(&self.path).map_err(io(&self.path))?;
        Ok(Messages {
            reader,
            file: BufReader::with_capacity(1 << 16, file),
            buf: Vec::new(),
            channels: self.summary.channels.clone(),
            path: self.path.clone(),
            done: false,
        })
    }

    /// The topics of the cdpr channels of `streams`.
    pub fn topics_of(&self, streams: &[Stream]) -> Vec<String> {
        self.summary
            .channels
            .values()
            .filter(|c| {
                c.topic.starts_with("/cdpr/")
                    && stream_of_topic(&c.topic).is_some_and(|s| streams.contains(&s))
            })
            .map(|c| c.topic.clone())
            .collect()
    }
}

/// The footer and end magic are where they belong.
fn has_footer(f: &mut File, len: u64) -> std::io::Result<bool> {
    const FOOTER: u64 = 1 + 8 + 8 + 8 + 4;
    if len < 8 + FOOTER + 8 {
        return Ok(false);
    }
    let mut tail = [0u8; (FOOTER + 8) as usize];
    f.seek(SeekFrom::Start(len - tail.len() as u64))?;
    f.read_exact(&mut tail)?;
    Ok(&tail[tail.len() - 8..] == MAGIC && tail[0] == OP_FOOTER)
}

/// The index entry of the chunk record at `at` (ending at `end`), from its header fields
/// only (start and end time, uncompressed size, CRC, compression, compressed size); `None`
/// if they do not fit the record.
fn chunk_header(f: &mut File, at: u64, end: u64) -> std::io::Result<Option<ChunkIndex>> {
    let mut fixed = [0u8; 8 + 8 + 8 + 4 + 4];
    f.read_exact(&mut fixed)?;
    let u64_at = |i: usize| u64::from_le_bytes(fixed[i..i + 8].try_into().expect("8 bytes"));
    let (start, stop, uncompressed) = (u64_at(0), u64_at(8), u64_at(16));
    let name_len = u32::from_le_bytes(fixed[28..32].try_into().expect("4 bytes")) as u64;
    let data_at = at + 9 + fixed.len() as u64 + name_len + 8;
    if name_len > 64 || data_at > end {
        return Ok(None);
    }
    let mut name = vec![0u8; name_len as usize];
    f.read_exact(&mut name)?;
    let mut size = [0u8; 8];
    f.read_exact(&mut size)?;
    let compressed = u64::from_le_bytes(size);
    let (Ok(compression), true) = (String::from_utf8(name), data_at + compressed <= end) else {
        return Ok(None);
    };
    Ok(Some(ChunkIndex {
        message_start_time: start,
        message_end_time: stop,
        chunk_start_offset: at,
        chunk_length: end - at,
        message_index_offsets: BTreeMap::new(),
        message_index_length: 0,
        compression,
        compressed_size: compressed,
        uncompressed_size: uncompressed,
    }))
}

/// The record at `offset` (`length` bytes including its 9-byte header): opcode and body.
fn read_record(f: &mut File, offset: u64, length: u64) -> std::io::Result<Option<(u8, Vec<u8>)>> {
    if length < 9 {
        return Ok(None);
    }
    let mut buf = vec![0u8; length as usize];
    f.seek(SeekFrom::Start(offset))?;
    f.read_exact(&mut buf)?;
    Ok(Some((buf[0], buf.split_off(9))))
}

/// The messages of a [`Recording`] (see [`Recording::messages`]). A read error ends the
/// iteration with that error; a damaged chunk of a file without summary ends it quietly
/// (the file was cut there).
pub struct Messages {
    reader: IndexedReader,
    file: BufReader<File>,
    buf: Vec<u8>,
    channels: HashMap<u16, Arc<Channel<'static>>>,
    path: PathBuf,
    done: bool,
}

impl Iterator for Messages {
    type Item = Result<Msg, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        loop {
            let ev = match self.reader.next_event()? {
                Ok(ev) => ev,
                Err(e) => {
                    self.done = true;
                    return Some(Err(e.into()));
                }
            };
            match ev {
                IndexedReadEvent::ReadChunkRequest { offset, length } => {
                    self.buf.resize(length, 0);
                    let r = self
                        .file
                        .seek(SeekFrom::Start(offset))
                        .and_then(|_| self.file.read_exact(&mut self.buf));
                    if let Err(e) = r {
                        self.done = true;
                        return Some(Err(RecordError::Io(self.path.display().to_string(), e)));
                    }
                    if let Err(e) = self.reader.insert_chunk_record_data(offset, &self.buf) {
                        self.done = true;
                        return Some(Err(e.into()));
                    }
                }
                IndexedReadEvent::Message { header, data } => {
                    let Some(channel) = self.channels.get(&header.channel_id) else {
                        continue;
                    };
                    let stream = channel
                        .topic
                        .starts_with("/cdpr/")
                        .then(|| stream_of_topic(&channel.topic))
                        .flatten();
                    return Some(Ok(Msg {
                        channel: channel.clone(),
                        stream,
                        sequence: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: data.to_vec(),
                    }));
                }
            }
        }
    }
}
