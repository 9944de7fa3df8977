//! MCAP storage: streaming every message of a file with all CRCs checked, from any
//! `Read + Seek` source (a file, bytes in memory).
//!
//! Reading goes through `mcap::io::MessageReader` over a `BufReader`, so memory scales with the
//! largest chunk, not the file. The summary section, when there is one, is only used to learn
//! the topics before streaming.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::sans_io::LinearReaderOptions;
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use mcap::{Channel, McapError};

use crate::detect::io_error;
use crate::guard::guarded;
use crate::progress::{CountingReader, Progress};
use crate::storage::{
    CDR, OnMessage, StorageInfo, StorageReader, TopicDesc, check_format, log_time_ns,
};
use crate::{ReadError, ReadErrorKind, TopicInfo};

/// Largest record we agree to buffer. The mcap reader zero-fills a buffer of whatever length a
/// record header claims, so a flipped bit in a length must not ask for terabytes. A record is
/// rarely larger than its file; compressed chunks can hold more, hence the slack and the floor.
fn record_length_limit(file_len: u64) -> usize {
    let limit = file_len.saturating_mul(4).max(64 * 1024 * 1024);
    usize::try_from(limit).unwrap_or(usize::MAX)
}

fn reader_options(file_len: u64) -> LinearReaderOptions {
    LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(record_length_limit(file_len))
}

fn mcap_error(path: &Path, err: McapError) -> ReadError {
    match err {
        McapError::Io(io) if io.kind() != std::io::ErrorKind::UnexpectedEof => io_error(path, io),
        other => ReadError::new(path, ReadErrorKind::Mcap(other.to_string())),
    }
}

/// `pkg/msg/Type` of a channel, empty without a schema.
pub(crate) fn schema_name<'a>(channel: &'a Channel<'_>) -> &'a str {
    channel.schema.as_ref().map_or("", |s| s.name.as_str())
}

pub(crate) fn topic_desc(channel: &Channel<'_>) -> TopicDesc {
    TopicDesc {
        name: channel.topic.clone(),
        type_name: schema_name(channel).to_string(),
        serialization_format: channel.message_encoding.clone(),
    }
}

/// What [`McapStorage::stream`] calls per message: channel, log time, CDR payload.
type OnRecord<'a> = dyn FnMut(&Channel<'static>, u64, &[u8]) -> Result<(), ReadErrorKind> + 'a;

/// An MCAP file over `R`.
pub(crate) struct McapStorage<R> {
    name: PathBuf,
    source: R,
    len: u64,
}

impl McapStorage<File> {
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let file = File::open(path).map_err(|err| io_error(path, err))?;
        let len = file.metadata().map_err(|err| io_error(path, err))?.len();
        Ok(McapStorage::new(path, file, len))
    }
}

impl<R: Read + Seek> McapStorage<R> {
    /// `len`: the source's length in bytes; `name` labels errors.
    pub fn new(name: &Path, source: R, len: u64) -> Self {
        McapStorage {
            name: name.to_path_buf(),
            source,
            len,
        }
    }

    fn fail(&self, kind: ReadErrorKind) -> ReadError {
        ReadError::new(&self.name, kind)
    }

    /// Calls `on_message(channel, log_time, data)` for every message in file order, after
    /// checking the whole file (to its end magic).
    fn stream(
        &mut self,
        progress: &mut Progress,
        on_message: &mut OnRecord,
    ) -> Result<(), ReadError> {
        let name = self.name.clone();
        self.source
            .seek(SeekFrom::Start(0))
            .map_err(|err| io_error(&name, err))?;
        let (source, bytes_read) =
            CountingReader::new(BufReader::with_capacity(1 << 16, &mut self.source));
        let mut reader =
            mcap::io::MessageReader::new_with_options(source, reader_options(self.len));
        let mut count: u64 = 0;
        loop {
            let next =
                guarded("MCAP", || reader.next()).map_err(|kind| ReadError::new(&name, kind))?;
            let Some(message) = next else { break };
            let message = message.map_err(|err| mcap_error(&name, err))?;
            on_message(&message.channel, message.log_time, &message.data)
                .map_err(|kind| ReadError::new(&name, kind))?;
            count += 1;
            if count.is_multiple_of(256) {
                progress.update(bytes_read.get());
            }
        }
        progress.update(bytes_read.get());
        Ok(())
    }

    fn read_summary(&mut self) -> Result<Option<mcap::Summary>, McapError> {
        let mut reader = SummaryReader::new_with_options(
            SummaryReaderOptions::default()
                .with_file_size(self.len)
                .with_record_length_limit(record_length_limit(self.len)),
        );
        while let Some(event) = reader.next_event() {
            match event? {
                SummaryReadEvent::ReadRequest(need) => {
                    let read = self.source.read(reader.insert(need))?;
                    reader.notify_read(read);
                }
                SummaryReadEvent::SeekRequest(to) => {
                    reader.notify_seeked(self.source.seek(to)?);
                }
            }
        }
        Ok(reader.finish())
    }
}

impl<R: Read + Seek> StorageReader for McapStorage<R> {
    fn name(&self) -> &Path {
        &self.name
    }

    fn len_bytes(&self) -> u64 {
        self.len
    }

    /// The channels of the summary section, or `None` when the file has no usable summary (the
    /// streaming pass then finds the topics, and reports any corruption precisely).
    fn declared_topics(&mut self) -> Result<Option<Vec<TopicDesc>>, ReadError> {
        let summary = guarded("MCAP", || self.read_summary())
            .ok()
            .and_then(Result::ok);
        Ok(summary.flatten().map(|summary| {
            let mut topics: Vec<TopicDesc> =
                summary.channels.values().map(|c| topic_desc(c)).collect();
            topics.sort_by(|a, b| a.name.cmp(&b.name));
            topics
        }))
    }

    fn read_messages(
        &mut self,
        wanted: &dyn Fn(&TopicDesc) -> bool,
        progress: &mut Progress,
        on_message: &mut OnMessage,
    ) -> Result<Vec<TopicDesc>, ReadError> {
        // Per channel: its topic, whether it is read, and how many of its messages were.
        let mut channels: HashMap<u16, (TopicDesc, bool, usize)> = HashMap::new();
        let mut met = Vec::new();
        self.stream(progress, &mut |channel, log_time, data| {
            let (desc, read, index) = channels.entry(channel.id).or_insert_with(|| {
                let desc = topic_desc(channel);
                met.push(desc.clone());
                let read = wanted(&desc);
                (desc, read, 0)
            });
            if !*read {
                return Ok(());
            }
            let t = log_time_ns(&desc.name, *index, log_time)?;
            *index += 1;
            on_message(desc, t, data)
        })?;
        Ok(met)
    }

    /// From the summary's statistics when they count every channel's messages (and the chunk
    /// indexes lie inside the file); else every message is read.
    fn indexed_info(&mut self) -> Result<StorageInfo, ReadError> {
        let summary = guarded("MCAP", || self.read_summary())
            .ok()
            .and_then(Result::ok)
            .flatten();
        let Some((summary, stats)) = summary.and_then(|s| s.stats.clone().map(|st| (s, st))) else {
            return self.info();
        };
        let counted: u64 = stats.channel_message_counts.values().sum();
        let chunks_inside = summary
            .chunk_indexes
            .iter()
            .all(|c| c.chunk_start_offset.saturating_add(c.chunk_length) <= self.len);
        if counted != stats.message_count || !chunks_inside {
            return self.info();
        }
        let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
        for (id, channel) in &summary.channels {
            let desc = topic_desc(channel);
            check_format(&desc).map_err(|kind| self.fail(kind))?;
            let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
            topics
                .entry(desc.name.clone())
                .or_insert_with(|| topic_info(desc))
                .message_count += n;
        }
        let (start_ns, end_ns) = if stats.message_count == 0 {
            (None, None)
        } else {
            let t =
                |log_time| log_time_ns("(summary)", 0, log_time).map_err(|kind| self.fail(kind));
            (
                Some(t(stats.message_start_time)?),
                Some(t(stats.message_end_time)?),
            )
        };
        Ok(StorageInfo {
            topics: topics.into_values().collect(),
            message_count: stats.message_count,
            start_ns,
            end_ns,
            verified: false,
        })
    }

    fn info(&mut self) -> Result<StorageInfo, ReadError> {
        let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
        for desc in self.declared_topics()?.unwrap_or_default() {
            check_format(&desc).map_err(|kind| self.fail(kind))?;
            topics
                .entry(desc.name.clone())
                .or_insert_with(|| topic_info(desc));
        }
        let mut message_count: u64 = 0;
        let mut start_ns: Option<i64> = None;
        let mut end_ns: Option<i64> = None;
        let mut callback = |_: u64, _: u64| {};
        let mut progress = Progress::new(&mut callback);
        self.stream(&mut progress, &mut |channel, log_time, _| {
            if channel.message_encoding != CDR {
                check_format(&topic_desc(channel))?;
            }
            let t = log_time_ns(&channel.topic, message_count as usize, log_time)?;
            match topics.get_mut(&channel.topic) {
                Some(topic) => topic.message_count += 1,
                None => {
                    let mut topic = topic_info(topic_desc(channel));
                    topic.message_count = 1;
                    topics.insert(channel.topic.clone(), topic);
                }
            }
            message_count += 1;
            start_ns = Some(start_ns.map_or(t, |s| s.min(t)));
            end_ns = Some(end_ns.map_or(t, |e| e.max(t)));
            Ok(())
        })?;
        Ok(StorageInfo {
            topics: topics.into_values().collect(),
            message_count,
            start_ns,
            end_ns,
            verified: true,
        })
    }
}

fn topic_info(desc: TopicDesc) -> TopicInfo {
    TopicInfo {
        name: desc.name,
        type_name: desc.type_name,
        serialization_format: desc.serialization_format,
        message_count: 0,
    }
}
