//! MCAP storage: streaming every message of a file with all CRCs checked, from any
//! `Read + Seek` source (a file, bytes in memory).
//!
//! Reading goes through `mcap::io::MessageReader` over a `BufReader`, so memory scales with the
//! largest chunk, not the file. Where the summary indexes every chunk and no message lies
//! outside one ([`ChunkPlan`]), the chunks are decompressed and checked on every core, a few at
//! a time, their messages handed on in file order, the data section's CRC checked as the
//! linear reader checks it; otherwise the summary only names the topics before streaming.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
    /// The summary section once read (`Some(None)`: the file has no usable one).
    summary: Option<Option<Arc<mcap::Summary>>>,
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
            summary: None,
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

    /// The summary section, read once (the topics, the chunk plan and the listing all start
    /// from it); `None` when the file has none or it does not read (the streaming pass then
    /// finds the topics, and reports any corruption precisely).
    fn summary(&mut self) -> Option<Arc<mcap::Summary>> {
        if self.summary.is_none() {
            let read = guarded("MCAP", || self.read_summary())
                .ok()
                .and_then(Result::ok)
                .flatten();
            self.summary = Some(read.map(Arc::new));
        }
        self.summary.clone().flatten()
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

/// How to read a file chunk by chunk: its chunks in file order, and where its data section ends.
struct ChunkPlan {
    summary: Arc<mcap::Summary>,
    /// (start, end) byte offsets of each chunk record, ascending.
    chunks: Vec<(u64, u64)>,
    /// Where the summary section starts (the data section, DataEnd included, ends there).
    summary_start: u64,
}

/// Chunks read into memory and decompressed per round (each worker takes a run of them).
const CHUNKS_PER_ROUND: usize = 8;

/// The record at the start of `bytes` (opcode, length, body), as (opcode, body, the bytes after
/// it); `None` when the bytes end before its header or its body.
fn next_record(bytes: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&op, rest) = bytes.split_first()?;
    let (len, rest) = rest.split_first_chunk::<8>()?;
    let len = usize::try_from(u64::from_le_bytes(*len)).ok()?;
    (len <= rest.len()).then(|| (op, &rest[..len], &rest[len..]))
}

/// Where in a chunk's decompressed records each message of the wanted channels is: (channel
/// id, log time, payload range).
type ChunkMessages = Vec<(u16, u64, std::ops::Range<usize>)>;

/// The messages of one chunk record (its bytes after the opcode and length) of the channels
/// `wanted` accepts: decompressed into a buffer of the size the header gives (at most
/// `limit`), its CRC checked, and only then its records walked, every length checked against
/// what is there. (mcap's own chunk reader trusts the lengths inside a chunk before its CRC is
/// checked: a flipped bit there asked it for exabytes.)
fn chunk_messages(
    record: &[u8],
    limit: u64,
    wanted: &dyn Fn(u16) -> bool,
    plain: &mut Vec<u8>,
) -> Result<ChunkMessages, McapError> {
    // The N bytes at `at`, or a chunk record cut short.
    fn bytes_at<const N: usize>(record: &[u8], at: usize) -> Result<[u8; N], McapError> {
        record
            .get(at..at + N)
            .and_then(|b| b.first_chunk().copied())
            .ok_or(McapError::UnexpectedEoc)
    }
    let u64_at = |at: usize| bytes_at(record, at).map(u64::from_le_bytes);
    let u32_at = |at: usize| bytes_at(record, at).map(u32::from_le_bytes);
    // message_start_time, message_end_time, uncompressed_size, uncompressed_crc, compression,
    // compressed_size, then the data.
    let uncompressed_size = u64_at(16)?;
    let crc = u32_at(24)?;
    let name_len = u32_at(28)? as usize;
    let compression = record
        .get(32..32usize.saturating_add(name_len))
        .ok_or(McapError::UnexpectedEoc)?;
    let compressed_size = u64_at(32 + name_len)?;
    let data = usize::try_from(compressed_size)
        .ok()
        .and_then(|n| record.get(40 + name_len..(40 + name_len).checked_add(n)?))
        .ok_or(McapError::BadChunkLength {
            header: compressed_size,
            available: record.len().saturating_sub(40 + name_len) as u64,
        })?;
    if uncompressed_size > limit {
        return Err(McapError::ChunkTooLarge(uncompressed_size));
    }
    let size = uncompressed_size as usize;
    // Into the caller's buffer, kept from chunk to chunk: a fresh one per chunk cost more in
    // page faults than the decompression.
    plain.clear();
    plain.reserve(size);
    match compression {
        b"" => plain.extend_from_slice(data),
        b"zstd" => {
            zstd::bulk::Decompressor::new()?.decompress_to_buffer(data, plain)?;
        }
        b"lz4" => {
            lz4::Decoder::new(data)?
                .take(uncompressed_size + 1)
                .read_to_end(plain)?;
        }
        other => {
            return Err(McapError::UnsupportedCompression(
                String::from_utf8_lossy(other).into_owned(),
            ));
        }
    }
    if plain.len() != size {
        return Err(McapError::UnexpectedEoc);
    }
    if crc != 0 {
        let calculated = crc32fast::hash(plain);
        if calculated != crc {
            return Err(McapError::BadChunkCrc {
                saved: crc,
                calculated,
            });
        }
    }
    let mut out = Vec::new();
    let mut rest = &plain[..];
    while !rest.is_empty() {
        let at = plain.len() - rest.len();
        let (op, body, after) = next_record(rest).ok_or_else(|| match rest.get(..9) {
            // A whole header whose length runs past the chunk.
            Some(head) => McapError::RecordTooLarge {
                opcode: head[0],
                len: u64::from_le_bytes(head[1..9].try_into().unwrap_or_default()),
            },
            None => McapError::UnexpectedEoc,
        })?;
        if op == mcap::records::op::MESSAGE {
            // channel_id u16, sequence u32, log_time u64, publish_time u64, then the payload.
            if body.len() < 22 {
                return Err(McapError::UnexpectedEoc);
            }
            let channel = u16::from_le_bytes([body[0], body[1]]);
            let log_time = u64::from_le_bytes(body[6..14].try_into().unwrap_or_default());
            if wanted(channel) {
                out.push((channel, log_time, at + 9 + 22..at + 9 + body.len()));
            }
        }
        rest = after;
    }
    Ok(out)
}

impl<R: Read + Seek> McapStorage<R> {
    /// The chunk plan of a file whose summary indexes all its chunks (its statistics say how
    /// many) and whose data section holds no message outside them; `None` otherwise.
    fn chunk_plan(&mut self) -> Option<ChunkPlan> {
        let summary = self.summary()?;
        let stats = summary.stats.as_ref()?;
        if summary.chunk_indexes.is_empty()
            || stats.chunk_count as usize != summary.chunk_indexes.len()
        {
            return None;
        }
        // The footer (opcode, length, summary_start, summary_offset_start, summary_crc) before
        // the closing magic.
        let footer_at = self.len.checked_sub(8 + 9 + 20)?;
        let mut footer = [0u8; 29];
        self.source.seek(SeekFrom::Start(footer_at)).ok()?;
        self.source.read_exact(&mut footer).ok()?;
        let summary_start = u64::from_le_bytes(footer[9..17].try_into().ok()?);
        let mut chunks: Vec<(u64, u64)> = summary
            .chunk_indexes
            .iter()
            .map(|c| {
                (
                    c.chunk_start_offset,
                    c.chunk_start_offset.saturating_add(c.chunk_length),
                )
            })
            .collect();
        chunks.sort_unstable();
        let inside = chunks.first().is_some_and(|c| c.0 >= 8)
            && chunks.windows(2).all(|w| w[0].1 <= w[1].0)
            && chunks.last().is_some_and(|c| c.1 <= summary_start)
            && summary_start <= footer_at;
        (footer[0] == mcap::records::op::FOOTER && inside).then_some(ChunkPlan {
            summary,
            chunks,
            summary_start,
        })
    }

    /// [`StorageReader::read_messages`] by the chunk plan. `Ok(None)` before anything was handed
    /// on: a record outside the chunks is a message (read linearly instead).
    fn read_by_chunks(
        &mut self,
        plan: &ChunkPlan,
        wanted: &dyn Fn(&TopicDesc) -> bool,
        progress: &mut Progress,
        on_message: &mut OnMessage,
    ) -> Result<Option<Vec<TopicDesc>>, ReadError> {
        let name = self.name.clone();
        let fail = |err: McapError| mcap_error(&name, err);
        // Every record between the chunks (the header, schemas and channels before them,
        // message indexes after each, DataEnd at the end) is known before a message goes out.
        let mut data_end: Option<(u64, u32)> = None;
        let mut gaps: Vec<(u64, u64)> = Vec::with_capacity(plan.chunks.len() + 1);
        let mut at = 8;
        for &(start, end) in &plan.chunks {
            gaps.push((at, start));
            at = end;
            // Each index must point at a chunk record of its length.
            let mut head = [0u8; 9];
            self.source
                .seek(SeekFrom::Start(start))
                .and_then(|_| self.source.read_exact(&mut head))
                .map_err(|err| io_error(&name, err))?;
            let len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
            if head[0] != mcap::records::op::CHUNK || start.checked_add(9 + len) != Some(end) {
                return Ok(None);
            }
        }
        gaps.push((at, plan.summary_start));
        for &(from, to) in &gaps {
            let mut bytes = vec![0u8; (to - from) as usize];
            self.source
                .seek(SeekFrom::Start(from))
                .and_then(|_| self.source.read_exact(&mut bytes))
                .map_err(|err| io_error(&name, err))?;
            let mut rest = &bytes[..];
            while !rest.is_empty() {
                let Some((op, body, after)) = next_record(rest) else {
                    return Ok(None);
                };
                match op {
                    mcap::records::op::MESSAGE | mcap::records::op::CHUNK => return Ok(None),
                    mcap::records::op::DATA_END if body.len() >= 4 => {
                        let pos = from + (bytes.len() - rest.len()) as u64;
                        let crc = u32::from_le_bytes(body[..4].try_into().unwrap_or_default());
                        data_end = Some((pos, crc));
                    }
                    _ => {}
                }
                rest = after;
            }
        }
        let channels: HashMap<u16, (TopicDesc, bool)> = plan
            .summary
            .channels
            .iter()
            .map(|(id, c)| {
                let desc = topic_desc(c);
                let read = wanted(&desc);
                (*id, (desc, read))
            })
            .collect();
        let is_wanted = |id: u16| channels.get(&id).is_none_or(|c| c.1);
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .clamp(1, 4);
        let limit = record_length_limit(self.len) as u64;
        let mut hasher = crc32fast::Hasher::new();
        let mut counts: HashMap<u16, usize> = HashMap::new();
        let mut met: Vec<TopicDesc> = Vec::new();
        let mut seen: std::collections::HashSet<u16> = std::collections::HashSet::new();
        let mut at = 0u64;
        // The round's file bytes and one decompression buffer per chunk slot, kept across rounds.
        let mut bytes: Vec<u8> = Vec::new();
        let mut pool: Vec<Vec<u8>> = vec![Vec::new(); CHUNKS_PER_ROUND];
        for round in plan.chunks.chunks(CHUNKS_PER_ROUND) {
            // The data section up to this round's last chunk, in file order (for its CRC).
            let upto = round.last().map_or(at, |c| c.1);
            bytes.resize((upto - at) as usize, 0);
            self.source
                .seek(SeekFrom::Start(at))
                .and_then(|_| self.source.read_exact(&mut bytes))
                .map_err(|err| io_error(&name, err))?;
            hasher.update(&bytes);
            let base = at;
            at = upto;
            let record = |c: &(u64, u64)| &bytes[(c.0 + 9 - base) as usize..(c.1 - base) as usize];
            // Each worker takes a run of the round's chunks, each into its own buffer.
            let per_worker = round.len().div_ceil(threads);
            let decoded: Vec<Result<ChunkMessages, McapError>> = std::thread::scope(|s| {
                let workers: Vec<_> = round
                    .chunks(per_worker)
                    .zip(pool.chunks_mut(per_worker))
                    .map(|(chunks, buffers)| {
                        let (record, is_wanted) = (&record, &is_wanted);
                        s.spawn(move || {
                            chunks
                                .iter()
                                .zip(buffers.iter_mut())
                                .map(|(c, plain)| {
                                    chunk_messages(record(c), limit, is_wanted, plain)
                                })
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                workers
                    .into_iter()
                    .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                    .collect()
            });
            for (chunk, plain) in decoded.into_iter().zip(&pool) {
                let messages = chunk.map_err(fail)?;
                for (id, log_time, range) in messages {
                    let data = &plain[range];
                    let Some((desc, read)) = channels.get(&id) else {
                        return Err(fail(McapError::UnknownChannel(0, id)));
                    };
                    if seen.insert(id) {
                        met.push(desc.clone());
                    }
                    if !read {
                        continue;
                    }
                    let index = counts.entry(id).or_insert(0);
                    let t = log_time_ns(&desc.name, *index, log_time)
                        .map_err(|kind| ReadError::new(&name, kind))?;
                    *index += 1;
                    on_message(desc, t, data).map_err(|kind| ReadError::new(&name, kind))?;
                }
            }
            progress.update(at);
        }
        // The data section's CRC: every byte before the DataEnd record (as the linear reader
        // sums it; 0 saved: not computed by the writer).
        if let Some((data_end_at, saved)) = data_end.filter(|d| d.1 != 0) {
            let mut tail = vec![0u8; data_end_at.saturating_sub(at) as usize];
            self.source
                .seek(SeekFrom::Start(at))
                .and_then(|_| self.source.read_exact(&mut tail))
                .map_err(|err| io_error(&name, err))?;
            hasher.update(&tail);
            let calculated = hasher.finalize();
            if calculated != saved {
                return Err(fail(McapError::BadDataCrc { saved, calculated }));
            }
        }
        progress.update(self.len);
        Ok(Some(met))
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
        Ok(self.summary().map(|summary| {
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
        if let Some(plan) = self.chunk_plan()
            && let Some(met) = self.read_by_chunks(&plan, wanted, progress, on_message)?
        {
            return Ok(met);
        }
        self.read_linearly(wanted, progress, on_message)
    }

    fn info(&mut self) -> Result<StorageInfo, ReadError> {
        self.listing()
    }

    fn indexed_info(&mut self) -> Result<StorageInfo, ReadError> {
        self.indexed_listing()
    }
}

impl<R: Read + Seek> McapStorage<R> {
    /// [`StorageReader::read_messages`] record by record, the whole file checked.
    fn read_linearly(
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
    fn indexed_listing(&mut self) -> Result<StorageInfo, ReadError> {
        let summary = self.summary();
        let Some((summary, stats)) = summary.and_then(|s| s.stats.clone().map(|st| (s, st))) else {
            return self.listing();
        };
        let counted: u64 = stats.channel_message_counts.values().sum();
        let chunks_inside = summary
            .chunk_indexes
            .iter()
            .all(|c| c.chunk_start_offset.saturating_add(c.chunk_length) <= self.len);
        if counted != stats.message_count || !chunks_inside {
            return self.listing();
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

    /// Every message read and checked, counted per topic.
    fn listing(&mut self) -> Result<StorageInfo, ReadError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag_writer::{BagWriter, BagWriterOptions};
    use crate::qos::OfferedQos;
    use eots_msgs::sensor_msgs::Imu;
    use eots_msgs::std_msgs::Header;

    /// A bag of many small zstd chunks (our writer, with its summary) on two topics, as bytes.
    fn many_chunks() -> Vec<u8> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("many.mcap");
        let options = BagWriterOptions {
            chunk_size: 4096,
            ..BagWriterOptions::default()
        };
        let mut w = BagWriter::create(&path, options).unwrap();
        let topics =
            ["/imu", "/other"].map(|t| w.add_topic::<Imu>(t, OfferedQos::default()).unwrap());
        for n in 0..20_000i64 {
            let x = n as f64 * 1e-4;
            let imu = Imu::angular_rate_only(Header::default(), [x.sin(), x.cos(), -x]);
            w.write(
                topics[(n % 3 == 0) as usize],
                n * 1_000_000,
                n * 1_000_000,
                &imu,
            )
            .unwrap();
        }
        w.finish().unwrap();
        std::fs::read(&path).unwrap()
    }

    fn messages(
        storage: &mut McapStorage<std::io::Cursor<&[u8]>>,
        linear: bool,
    ) -> Vec<(String, i64, Vec<u8>)> {
        let mut got = Vec::new();
        let mut callback = |_: u64, _: u64| {};
        let mut progress = Progress::new(&mut callback);
        let mut keep = |d: &TopicDesc, t: i64, data: &[u8]| {
            got.push((d.name.clone(), t, data.to_vec()));
            Ok(())
        };
        if linear {
            storage
                .read_linearly(&|_| true, &mut progress, &mut keep)
                .unwrap();
        } else {
            storage
                .read_messages(&|_| true, &mut progress, &mut keep)
                .unwrap();
        }
        got
    }

    #[test]
    fn the_chunks_read_in_parallel_give_the_messages_in_file_order() {
        let bytes = many_chunks();
        let mut storage = McapStorage::new(
            Path::new("many.mcap"),
            std::io::Cursor::new(&bytes[..]),
            bytes.len() as u64,
        );
        let plan = storage
            .chunk_plan()
            .expect("our writer indexes every chunk");
        assert!(
            plan.chunks.len() > 3 * CHUNKS_PER_ROUND,
            "{} chunks",
            plan.chunks.len()
        );
        let parallel = messages(&mut storage, false);
        let linear = messages(&mut storage, true);
        assert_eq!(parallel.len(), 20_000);
        assert!(
            parallel == linear,
            "the chunk reader differs from the linear one"
        );
        // A flipped byte outside every chunk (a message index): the data section's CRC.
        let mut damaged = bytes.clone();
        let gap = plan.chunks[1].0 as usize - 3;
        damaged[gap] ^= 0x40;
        let mut storage = McapStorage::new(
            Path::new("x.mcap"),
            std::io::Cursor::new(&damaged[..]),
            damaged.len() as u64,
        );
        let mut callback = |_: u64, _: u64| {};
        let mut progress = Progress::new(&mut callback);
        let err = storage
            .read_messages(&|_| true, &mut progress, &mut |_, _, _| Ok(()))
            .unwrap_err();
        assert!(err.to_string().contains("CRC"), "{err}");
    }
}
