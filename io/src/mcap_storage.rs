//! MCAP storage: streaming every message of a file with all CRCs checked.
//!
//! Reading goes through `mcap::io::MessageReader` over a `BufReader`, so memory scales with the
//! largest chunk, not the file. The summary section, when there is one, is only used to learn
//! the topics before streaming.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::Path;

use mcap::sans_io::LinearReaderOptions;
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use mcap::{Channel, McapError};

use crate::detect::io_error;
use crate::guard::guarded;
use crate::progress::{CountingReader, Progress};
use crate::storage::{CDR, StorageInfo, TopicDesc, check_format, log_time_ns};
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

/// The channels of the summary section, or `None` when the file has no usable summary (the
/// streaming pass then finds the topics, and reports any corruption precisely).
pub(crate) fn summary_topics(path: &Path) -> Option<Vec<TopicDesc>> {
    let summary = guarded("MCAP", || read_summary(path)).ok()?.ok()??;
    let mut topics: Vec<TopicDesc> = summary.channels.values().map(|c| topic_desc(c)).collect();
    topics.sort_by(|a, b| a.name.cmp(&b.name));
    Some(topics)
}

fn read_summary(path: &Path) -> Result<Option<mcap::Summary>, McapError> {
    let mut file = File::open(path)?;
    let file_len = file.metadata()?.len();
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(file_len)
            .with_record_length_limit(record_length_limit(file_len)),
    );
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::ReadRequest(need) => {
                let read = file.read(reader.insert(need))?;
                reader.notify_read(read);
            }
            SummaryReadEvent::SeekRequest(to) => {
                reader.notify_seeked(file.seek(to)?);
            }
        }
    }
    Ok(reader.finish())
}

/// What [`stream`] calls per message: channel, log time, CDR payload.
pub(crate) type OnMessage<'a> =
    dyn FnMut(&Channel<'static>, u64, &[u8]) -> Result<(), ReadErrorKind> + 'a;

/// Calls `on_message(channel, log_time, data)` for every message in file order, after checking
/// the whole file (to its end magic). Progress is in bytes of this file.
pub(crate) fn stream(
    path: &Path,
    progress: &mut Progress,
    on_message: &mut OnMessage,
) -> Result<(), ReadError> {
    let file = File::open(path).map_err(|err| io_error(path, err))?;
    let file_len = file.metadata().map_err(|err| io_error(path, err))?.len();
    let (source, bytes_read) = CountingReader::new(BufReader::with_capacity(1 << 16, file));
    let mut reader = mcap::io::MessageReader::new_with_options(source, reader_options(file_len));
    let mut count: u64 = 0;
    loop {
        let next = guarded("MCAP", || reader.next()).map_err(|kind| ReadError::new(path, kind))?;
        let Some(message) = next else { break };
        let message = message.map_err(|err| mcap_error(path, err))?;
        on_message(&message.channel, message.log_time, &message.data)
            .map_err(|kind| ReadError::new(path, kind))?;
        count += 1;
        if count.is_multiple_of(256) {
            progress.update(bytes_read.get());
        }
    }
    progress.update(bytes_read.get());
    Ok(())
}

/// Counts every message per topic. Refuses a file with a channel that is not CDR: nothing in
/// it could be decoded, and a clear "no" beats a listing that later fails.
pub(crate) fn info(path: &Path) -> Result<StorageInfo, ReadError> {
    fn topic_info(desc: TopicDesc) -> TopicInfo {
        TopicInfo {
            name: desc.name,
            type_name: desc.type_name,
            serialization_format: desc.serialization_format,
            message_count: 0,
        }
    }
    let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
    for desc in summary_topics(path).unwrap_or_default() {
        check_format(&desc).map_err(|kind| ReadError::new(path, kind))?;
        topics
            .entry(desc.name.clone())
            .or_insert_with(|| topic_info(desc));
    }
    let mut message_count: u64 = 0;
    let mut start_ns: Option<i64> = None;
    let mut end_ns: Option<i64> = None;
    let mut callback = |_: u64, _: u64| {};
    let mut progress = Progress::new(&mut callback);
    stream(path, &mut progress, &mut |channel, log_time, _| {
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
    })
}
