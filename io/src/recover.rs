//! `eots bag recover`: what can be saved of an MCAP that was never finished — a recorder killed
//! by SIGKILL or a power cut leaves a file (`*.mcap.partial` here) with no summary or footer and
//! a last chunk cut short — or that was damaged since.
//!
//! The file is walked record by record, in file order. A record whose stated length does not fit
//! in what is left of the file (a cut, or a corrupt length), or is beyond [`MAX_RECORD_BYTES`],
//! ends the walk there: nothing of that size is ever allocated. Every chunk is decompressed and
//! checked against its CRC *before* any of its records is used, and only what a CRC vouches for
//! is copied: a message is kept only when its chunk's CRC matches, its channel and schema records
//! came from verified bytes too, and the output can hold it unchanged (topic, log and publish
//! time, sequence and data). Everything else is counted in the report with the reason.
//!
//! A chunk whose CRC is 0 ("not computed") cannot be verified, and neither can records outside
//! chunks; they are trusted only when the data section's own CRC (in its Data End record, which
//! a complete file has) covers them and matches, or when the caller asks for
//! [`RecoverOptions::keep_unverified`]. Our [`BagWriter`] always writes chunk CRCs, so this costs
//! nothing on our own recordings; rosbag2's MCAP plugin writes none, so its files need the flag.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::bag_writer::{BagWriter, BagWriterOptions, TopicId};
use crate::csv_writer::partial_path;
use crate::guard::guarded;
use crate::qos::OfferedQos;
use crate::{ReadError, ReadErrorKind, WriteError};

/// The longest record (a chunk's stored or decompressed size included) recovery reads into
/// memory. rosbag2 closes a chunk at 768 KiB and we at 1 MiB, and a chunk holds at least one
/// message, so only a single message beyond this would be lost; a length beyond it in a damaged
/// file is far likelier a corrupt one, and reading on at that point could only guess.
pub const MAX_RECORD_BYTES: u64 = 256 << 20;

/// How [`recover_mcap_with`] treats what it cannot verify.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecoverOptions {
    /// Also keep the messages of chunks without a CRC and of records outside chunks, which no
    /// CRC vouches for (rosbag2 writes no chunk CRCs). They are checked for structure only, so a
    /// damaged byte in them reaches the output; the report counts them.
    pub keep_unverified: bool,
}

/// Why messages were not copied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DropReason {
    /// The chunk's contents do not match its CRC: damaged.
    ChunkCrcMismatch,
    /// The chunk has no CRC (0: its writer did not compute one): nothing vouches for it.
    ChunkWithoutCrc,
    /// The chunk cannot be decompressed or its records parsed.
    ChunkUnreadable,
    /// A message record outside any chunk, which no CRC covers.
    OutsideChunk,
    /// No verified channel record defines the message's channel.
    UnknownChannel,
    /// The channel cannot be written to a ROS 2 bag as it is (see the report's `channels_refused`).
    ChannelRefused,
    /// A log or publish time beyond what a rosbag2 bag holds (signed 64-bit ns).
    TimeOutOfRange,
}

impl DropReason {
    fn why(self) -> &'static str {
        match self {
            DropReason::ChunkCrcMismatch => "chunk contents do not match its CRC (damaged)",
            DropReason::ChunkWithoutCrc => {
                "chunk has no CRC (its writer computed none), so nothing vouches for its bytes; \
                 --keep-unverified keeps them"
            }
            DropReason::ChunkUnreadable => "chunk cannot be decompressed or parsed",
            DropReason::OutsideChunk => {
                "message outside any chunk, not covered by a CRC; --keep-unverified keeps them"
            }
            DropReason::UnknownChannel => "no verified channel record defines its channel",
            DropReason::ChannelRefused => "its channel cannot be written to a ROS 2 bag",
            DropReason::TimeOutOfRange => "log or publish time beyond 2^63 ns",
        }
    }
}

impl fmt::Display for DropReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.why())
    }
}

/// Messages (and the chunks holding them) not copied for one reason.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Dropped {
    pub reason: DropReason,
    /// The reason in words.
    pub why: String,
    /// Chunks dropped whole for this reason (0 for per-message reasons).
    pub chunks: u64,
    /// Messages dropped; for a damaged chunk, those its records still parse as.
    pub messages: u64,
}

impl fmt::Display for Dropped {
    /// `12 messages in 3 chunks: <why>`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let plural = |n: u64, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
        write!(f, "{}", plural(self.messages, "message"))?;
        if self.chunks > 0 {
            write!(f, " in {}", plural(self.chunks, "chunk"))?;
        }
        write!(f, ": {}", self.why)
    }
}

/// What recovery saved and what it could not.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecoveryReport {
    pub input_bytes: u64,
    pub output_bytes: u64,
    /// Messages copied, per topic.
    pub messages: BTreeMap<String, u64>,
    pub message_count: u64,
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    /// Chunks read in the data section, and those whose messages were copied.
    pub chunks_read: u64,
    pub chunks_kept: u64,
    /// Messages read but not copied, all reasons together.
    pub dropped_message_count: u64,
    /// Per reason, in a fixed order.
    pub dropped: Vec<Dropped>,
    /// Channels whose messages cannot be copied: `topic (channel id): why`.
    pub channels_refused: Vec<String>,
    /// Messages copied although no CRC vouches for them (only with `keep_unverified`).
    pub unverified_messages_kept: u64,
    /// Whether the Data End record's CRC (not 0) matched the data section. Checked only when
    /// something no chunk CRC covers needed it; `false` also when it was not needed.
    pub data_section_crc_verified: bool,
    /// Why reading stopped before the end of a complete file (`None`: the file was complete).
    pub stopped_because: Option<String>,
    /// Whether the input had its summary and footer.
    pub input_was_complete: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(transparent)]
    Write(#[from] WriteError),
    /// Writing the output failed; what was written of it was removed (the input is untouched).
    #[error("{error}; the incomplete output was removed (the input is unchanged)")]
    OutputFailed { error: WriteError },
    #[error("{path}: not an MCAP file (no MCAP magic at its start)")]
    NotMcap { path: String },
    #[error("{path}: nothing recoverable: {reason}")]
    Nothing { path: String, reason: String },
}

/// Copy every verified message of `input` into a complete MCAP at `output`, see the module
/// documentation; [`RecoverOptions::default`] keeps only what a CRC vouches for.
pub fn recover_mcap(input: &Path, output: &Path) -> Result<RecoveryReport, RecoverError> {
    recover_mcap_with(input, output, &RecoverOptions::default())
}

/// [`recover_mcap`] with options. A panic anywhere in it (a parser's, or ours) is caught and
/// reported as a corrupt input; the output is then not left behind.
pub fn recover_mcap_with(
    input: &Path,
    output: &Path,
    options: &RecoverOptions,
) -> Result<RecoveryReport, RecoverError> {
    // `recover run.mcap.partial --out run.mcap` is the natural call, and the writer works in
    // `<output>.partial`, which is then the input itself: it would be truncated before it is
    // read. Recover beside it and rename.
    if same_file(&partial_path(output), input) {
        let staging = output.with_extension("recovering.mcap");
        let report = recover_mcap_with(input, &staging, options)?;
        std::fs::rename(&staging, output).map_err(|source| {
            let _ = std::fs::remove_file(&staging);
            RecoverError::Write(WriteError::Io {
                path: output.to_path_buf(),
                source,
            })
        })?;
        return Ok(report);
    }
    match guarded("MCAP recovery", || recover(input, output, options)) {
        Ok(result) => result,
        Err(kind) => {
            // The writer removed its partial file while unwinding; make sure.
            let _ = std::fs::remove_file(partial_path(output));
            Err(RecoverError::Read(ReadError::new(input, kind)))
        }
    }
}

/// Whether `a` and `b` name one existing file (one inode: links and `./` spellings included).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// MCAP opcodes recovery acts on.
mod op {
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const DATA_END: u8 = 0x0F;
}

/// Opcode and length: the head of every record.
const RECORD_HEAD: u64 = 9;

fn recover(
    input: &Path,
    output: &Path,
    options: &RecoverOptions,
) -> Result<RecoveryReport, RecoverError> {
    let name = input.display().to_string();
    let io = |source: std::io::Error| {
        ReadError::new(
            input,
            if source.kind() == std::io::ErrorKind::NotFound {
                ReadErrorKind::NotFound
            } else {
                ReadErrorKind::Io(source)
            },
        )
    };
    let file = File::open(input).map_err(io)?;
    let input_bytes = file.metadata().map_err(io)?.len();
    let mut file = BufReader::with_capacity(1 << 16, file);
    let mut magic = [0u8; 8];
    if file.read_exact(&mut magic).is_err() || magic[..] != *mcap::MAGIC {
        return Err(RecoverError::NotMcap { path: name });
    }
    let out = BagWriter::create(output, BagWriterOptions::default())?;
    let mut r = Recovery {
        input,
        options: *options,
        out,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        topics: BTreeMap::new(),
        messages: BTreeMap::new(),
        start_ns: None,
        end_ns: None,
        chunks_read: 0,
        chunks_kept: 0,
        dropped: BTreeMap::new(),
        channels_refused: Vec::new(),
        unverified_kept: 0,
        data_verified: None,
    };
    let walked = match r.walk(&mut file, input_bytes) {
        Ok(walked) => walked,
        Err(err) => return Err(r.discard(err)),
    };
    let Walked {
        stopped_because,
        complete,
    } = walked;
    let message_count: u64 = r.messages.values().sum();
    if message_count == 0 && r.topics.is_empty() {
        let refused = if r.channels_refused.is_empty() {
            String::new()
        } else {
            format!(" (channels refused: {})", r.channels_refused.join("; "))
        };
        let reason = match (r.dropped.is_empty(), stopped_because) {
            (true, None) => "no channels or messages".to_string(),
            (true, Some(why)) => why,
            (false, None) => {
                format!(
                    "every message was dropped: {}{refused}",
                    r.dropped_summary()
                )
            }
            (false, Some(why)) => format!(
                "every message read was dropped: {}{refused}; then reading stopped: {why}",
                r.dropped_summary()
            ),
        };
        r.out.discard();
        return Err(RecoverError::Nothing { path: name, reason });
    }
    let summary = match r.out.finish() {
        Ok(summary) => summary,
        Err(error) => {
            remove_failed_output(&error, output);
            return Err(RecoverError::OutputFailed { error });
        }
    };
    let dropped: Vec<Dropped> = r.dropped.values().cloned().collect();
    Ok(RecoveryReport {
        input_bytes,
        output_bytes: summary.bytes,
        messages: r.messages,
        message_count,
        start_ns: r.start_ns,
        end_ns: r.end_ns,
        chunks_read: r.chunks_read,
        chunks_kept: r.chunks_kept,
        dropped_message_count: dropped.iter().map(|d| d.messages).sum(),
        dropped,
        channels_refused: r.channels_refused,
        unverified_messages_kept: r.unverified_kept,
        data_section_crc_verified: r.data_verified == Some(true),
        stopped_because: if complete {
            None
        } else {
            stopped_because.or(Some("the file ends without a footer".into()))
        },
        input_was_complete: complete,
    })
}

/// After `finish` failed, what it left of the output is ours and holds only part of the copy.
fn remove_failed_output(error: &WriteError, output: &Path) {
    match error {
        WriteError::StoppedEarly { path, .. } => {
            let _ = std::fs::remove_file(path);
        }
        WriteError::Unsealed { partial, .. } => {
            let _ = std::fs::remove_file(partial);
        }
        _ => {}
    }
    let _ = std::fs::remove_file(partial_path(output));
}

/// A schema from verified bytes.
#[derive(Clone, PartialEq, Eq)]
struct SchemaDef {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// A channel from verified bytes: where its messages go, or why they cannot.
enum ChannelState {
    Usable {
        record: mcap::records::Channel,
        topic: TopicId,
    },
    Refused {
        record: mcap::records::Channel,
    },
}

struct Walked {
    stopped_because: Option<String>,
    complete: bool,
}

/// Whether the bytes of a record are vouched for.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Trust {
    /// A CRC covers them and matches.
    Verified,
    /// Nothing covers them; used only with `keep_unverified`.
    Unverified,
}

struct Recovery<'a> {
    input: &'a Path,
    options: RecoverOptions,
    out: BagWriter,
    schemas: BTreeMap<u16, Option<SchemaDef>>, // None: defined twice, differently
    channels: BTreeMap<u16, ChannelState>,
    /// Output topics by name, with the type they were added with.
    topics: BTreeMap<String, (TopicId, String)>,
    messages: BTreeMap<String, u64>,
    start_ns: Option<i64>,
    end_ns: Option<i64>,
    chunks_read: u64,
    chunks_kept: u64,
    dropped: BTreeMap<DropReason, Dropped>,
    channels_refused: Vec<String>,
    unverified_kept: u64,
    /// Whether the data section CRC matches; computed when first needed.
    data_verified: Option<bool>,
}

/// The output failed: a write error, not a problem of the input.
fn is_output_failure(err: &WriteError) -> bool {
    matches!(
        err,
        WriteError::Io { .. }
            | WriteError::Mcap { .. }
            | WriteError::Failed { .. }
            | WriteError::StoppedEarly { .. }
            | WriteError::Unsealed { .. }
            | WriteError::NothingWritten { .. }
    )
}

impl Recovery<'_> {
    /// Removes the output after a failure and says so.
    fn discard(mut self, err: RecoverError) -> RecoverError {
        self.out.discard();
        match err {
            RecoverError::Write(error) => RecoverError::OutputFailed { error },
            other => other,
        }
    }

    fn drop_messages(&mut self, reason: DropReason, chunks: u64, messages: u64) {
        let entry = self.dropped.entry(reason).or_insert_with(|| Dropped {
            reason,
            why: reason.why().to_string(),
            chunks: 0,
            messages: 0,
        });
        entry.chunks += chunks;
        entry.messages += messages;
    }

    /// `12 messages in 3 chunks: chunk has no CRC ...; ...`, for a one-line error.
    fn dropped_summary(&self) -> String {
        self.dropped
            .values()
            .map(|d| format!("{d}"))
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// Walks the file's records from just after the magic, using what it can.
    fn walk(&mut self, file: &mut BufReader<File>, len: u64) -> Result<Walked, RecoverError> {
        let input = self.input;
        let io =
            |err: std::io::Error| RecoverError::Read(ReadError::new(input, ReadErrorKind::Io(err)));
        let mut pos = mcap::MAGIC.len() as u64;
        let mut in_summary = false;
        let stop = |why: String| Walked {
            stopped_because: Some(why),
            complete: false,
        };
        loop {
            let left = len - pos;
            if left == 0 {
                return Ok(Walked {
                    stopped_because: None,
                    complete: false,
                });
            }
            if left < RECORD_HEAD {
                return Ok(stop(format!(
                    "the file ends {left} bytes into a record head at byte {pos}: it is cut short"
                )));
            }
            let mut head = [0u8; RECORD_HEAD as usize];
            file.read_exact(&mut head).map_err(io)?;
            let opcode = head[0];
            let body_len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
            let room = left - RECORD_HEAD;
            if body_len > room {
                return Ok(stop(format!(
                    "record at byte {pos} (opcode {opcode:#04x}) claims {body_len} bytes, only \
                     {room} follow: the file is cut short or corrupt there"
                )));
            }
            if body_len > MAX_RECORD_BYTES {
                return Ok(stop(format!(
                    "record at byte {pos} (opcode {opcode:#04x}) claims {body_len} bytes, beyond \
                     the {MAX_RECORD_BYTES}-byte limit: corrupt"
                )));
            }
            let record_pos = pos;
            pos += RECORD_HEAD + body_len;
            if opcode == op::FOOTER {
                // Complete only if it is where a footer belongs: last, before the end magic.
                let mut tail = [0u8; 8];
                let at_end = body_len == 20
                    && len - pos == tail.len() as u64
                    && file.seek_relative(20).is_ok()
                    && file.read_exact(&mut tail).is_ok()
                    && tail[..] == *mcap::MAGIC;
                return Ok(if at_end {
                    Walked {
                        stopped_because: None,
                        complete: true,
                    }
                } else {
                    stop(format!(
                        "a footer record at byte {record_pos}, where the file does not end: corrupt"
                    ))
                });
            }
            let used =
                !in_summary && matches!(opcode, op::CHUNK | op::SCHEMA | op::CHANNEL | op::MESSAGE);
            if !used {
                // The summary repeats schemas and channels: not needed.
                in_summary |= opcode == op::DATA_END;
                file.seek_relative(body_len as i64).map_err(io)?;
                continue;
            }
            let mut body = vec![0u8; body_len as usize];
            file.read_exact(&mut body).map_err(io)?;
            if opcode == op::CHUNK {
                self.chunk(&head, &body)?;
            } else {
                self.outside_chunk(opcode, &body)?;
            }
        }
    }

    /// A schema, channel or message record outside any chunk.
    fn outside_chunk(&mut self, opcode: u8, body: &[u8]) -> Result<(), RecoverError> {
        let trust = if self.data_section_verified() {
            Trust::Verified
        } else {
            Trust::Unverified
        };
        let Ok(Ok(record)) = guarded("MCAP", || mcap::parse_record(opcode, body)) else {
            if opcode == op::MESSAGE {
                self.drop_messages(DropReason::OutsideChunk, 0, 1);
            }
            return Ok(());
        };
        if trust == Trust::Unverified && !self.options.keep_unverified {
            if let Record::Message { .. } = record {
                self.drop_messages(DropReason::OutsideChunk, 0, 1);
            }
            return Ok(());
        }
        self.apply(record, trust)
    }

    /// Whether the Data End record's CRC vouches for every byte before it (a second, read-only
    /// pass over the file, made once and only when something outside a verified chunk needs it).
    fn data_section_verified(&mut self) -> bool {
        if self.data_verified.is_none() {
            self.data_verified = Some(data_section_crc_matches(self.input).unwrap_or(false));
        }
        self.data_verified == Some(true)
    }

    /// A chunk record: decompressed, checked, and only then its records used.
    fn chunk(&mut self, head: &[u8], body: &[u8]) -> Result<(), RecoverError> {
        self.chunks_read += 1;
        let Some(header) = ChunkHead::parse(body) else {
            self.drop_messages(DropReason::ChunkUnreadable, 1, 0);
            return Ok(());
        };
        // Without a CRC of its own, only the data section's can vouch for the chunk.
        let trust = if header.crc != 0 || self.data_section_verified() {
            Trust::Verified
        } else {
            Trust::Unverified
        };
        let decoded = decode_chunk(head, body, header.crc != 0);
        let records = match decoded {
            Ok(records) => records,
            Err(ChunkFailure::Crc) => {
                // Count what it held as far as it parses, without trusting it.
                let held = decode_chunk(head, body, false)
                    .map(|records| count_messages(&records))
                    .unwrap_or(0);
                self.drop_messages(DropReason::ChunkCrcMismatch, 1, held);
                return Ok(());
            }
            Err(ChunkFailure::Unreadable) => {
                self.drop_messages(DropReason::ChunkUnreadable, 1, 0);
                return Ok(());
            }
        };
        if trust == Trust::Unverified && !self.options.keep_unverified {
            self.drop_messages(DropReason::ChunkWithoutCrc, 1, count_messages(&records));
            return Ok(());
        }
        // Parse every record before using any: a chunk is used whole or not at all.
        let mut parsed = Vec::with_capacity(records.len());
        for (opcode, data) in &records {
            match guarded("MCAP", || mcap::parse_record(*opcode, data)) {
                Ok(Ok(record)) => parsed.push(record),
                _ => {
                    self.drop_messages(DropReason::ChunkUnreadable, 1, count_messages(&records));
                    return Ok(());
                }
            }
        }
        self.chunks_kept += 1;
        for record in parsed {
            self.apply(record, trust)?;
        }
        Ok(())
    }

    /// Uses one record whose bytes are verified (or accepted unverified).
    fn apply(&mut self, record: Record<'_>, trust: Trust) -> Result<(), RecoverError> {
        match record {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Ok(()); // 0 means "no schema"; a record cannot define it
                }
                let def = SchemaDef {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                };
                match self.schemas.get(&header.id) {
                    None => {
                        self.schemas.insert(header.id, Some(def));
                    }
                    Some(Some(known)) if *known == def => {}
                    Some(_) => {
                        self.schemas.insert(header.id, None);
                    }
                }
                Ok(())
            }
            Record::Channel(ch) => self.channel(ch),
            Record::Message { header, data } => {
                let topic = match self.channels.get(&header.channel_id) {
                    Some(ChannelState::Usable { topic, record }) => (*topic, record.topic.clone()),
                    Some(ChannelState::Refused { .. }) => {
                        self.drop_messages(DropReason::ChannelRefused, 0, 1);
                        return Ok(());
                    }
                    None => {
                        self.drop_messages(DropReason::UnknownChannel, 0, 1);
                        return Ok(());
                    }
                };
                let (Ok(log_ns), Ok(publish_ns)) = (
                    i64::try_from(header.log_time),
                    i64::try_from(header.publish_time),
                ) else {
                    self.drop_messages(DropReason::TimeOutOfRange, 0, 1);
                    return Ok(());
                };
                self.out
                    .write_recorded(topic.0, log_ns, publish_ns, header.sequence, &data)?;
                *self.messages.entry(topic.1).or_default() += 1;
                self.start_ns = Some(self.start_ns.map_or(log_ns, |s| s.min(log_ns)));
                self.end_ns = Some(self.end_ns.map_or(log_ns, |e| e.max(log_ns)));
                if trust == Trust::Unverified {
                    self.unverified_kept += 1;
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// A verified channel record: a topic of the output, or refused with the reason.
    fn channel(&mut self, ch: mcap::records::Channel) -> Result<(), RecoverError> {
        match self.channels.get(&ch.id) {
            Some(ChannelState::Usable { record, .. } | ChannelState::Refused { record })
                if *record == ch =>
            {
                return Ok(()); // repeated, as files may
            }
            Some(ChannelState::Usable { record, .. }) => {
                let why = format!(
                    "{} ({}): its id is defined again, differently (as {})",
                    record.topic, ch.id, ch.topic
                );
                self.refuse(ch, why);
                return Ok(());
            }
            Some(ChannelState::Refused { .. }) => return Ok(()),
            None => {}
        }
        let refused = |why: &str| format!("{} ({}): {why}", ch.topic.escape_debug(), ch.id);
        let schema = match self.schemas.get(&ch.schema_id) {
            _ if ch.schema_id == 0 => {
                let why = refused("has no schema, so its message type is unknown");
                self.refuse(ch, why);
                return Ok(());
            }
            None => {
                let why = refused(&format!(
                    "names schema {}, which no verified record defines",
                    ch.schema_id
                ));
                self.refuse(ch, why);
                return Ok(());
            }
            Some(None) => {
                let why = refused(&format!(
                    "schema {} is defined twice, differently",
                    ch.schema_id
                ));
                self.refuse(ch, why);
                return Ok(());
            }
            Some(Some(schema)) => schema.clone(),
        };
        if ch.message_encoding != "cdr" {
            let why = refused(&format!(
                "message encoding '{}', not ROS 2's cdr",
                ch.message_encoding.escape_debug()
            ));
            self.refuse(ch, why);
            return Ok(());
        }
        if schema.encoding != "ros2msg" {
            let why = refused(&format!(
                "schema encoding '{}'; a recovered bag carries ros2msg schemas",
                schema.encoding.escape_debug()
            ));
            self.refuse(ch, why);
            return Ok(());
        }
        let Ok(text) = String::from_utf8(schema.data.clone()) else {
            let why = refused("its schema is not UTF-8 text");
            self.refuse(ch, why);
            return Ok(());
        };
        if let Some((topic, type_name)) = self.topics.get(&ch.topic) {
            // Another channel of the same topic: one output topic, if of the same type.
            if *type_name == schema.name {
                let topic = *topic;
                self.channels
                    .insert(ch.id, ChannelState::Usable { record: ch, topic });
            } else {
                let why = refused(&format!(
                    "the topic is also recorded as {type_name}, here as {}",
                    schema.name
                ));
                self.refuse(ch, why);
            }
            return Ok(());
        }
        let qos = ch
            .metadata
            .get("offered_qos_profiles")
            .map(|q| OfferedQos::from_rosbag2_yaml(q))
            .unwrap_or_default();
        let hash = ch
            .metadata
            .get("topic_type_hash")
            .cloned()
            .unwrap_or_default();
        match self
            .out
            .add_topic_raw(&ch.topic, &schema.name, &text, &hash, qos)
        {
            Ok(topic) => {
                self.topics
                    .insert(ch.topic.clone(), (topic, schema.name.clone()));
                self.channels
                    .insert(ch.id, ChannelState::Usable { record: ch, topic });
                Ok(())
            }
            Err(err) if is_output_failure(&err) => Err(err.into()),
            Err(err) => {
                // The writer's reason, without its file name (it is the output's).
                let text = err.to_string();
                let reason = text.split_once(": ").map_or(text.as_str(), |(_, r)| r);
                let why = refused(reason);
                self.refuse(ch, why);
                Ok(())
            }
        }
    }

    fn refuse(&mut self, ch: mcap::records::Channel, why: String) {
        if !self.channels_refused.contains(&why) {
            self.channels_refused.push(why);
        }
        self.channels
            .insert(ch.id, ChannelState::Refused { record: ch });
    }
}

/// The fixed part of a chunk record's body, read by hand so that no length in it is trusted
/// before it is checked against the record.
struct ChunkHead {
    crc: u32,
}

impl ChunkHead {
    /// Start and end time, uncompressed size and CRC, the compression name, the stored size:
    /// `None` when they do not fit the body or make no sense.
    fn parse(body: &[u8]) -> Option<ChunkHead> {
        let u64_at = |at: usize| -> Option<u64> {
            Some(u64::from_le_bytes(body.get(at..at + 8)?.try_into().ok()?))
        };
        let u32_at = |at: usize| -> Option<u32> {
            Some(u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?))
        };
        let uncompressed = u64_at(16)?;
        let crc = u32_at(24)?;
        let name_len = u32_at(28)? as usize;
        let name = body.get(32..32usize.checked_add(name_len)?)?;
        let stored_at = 32 + name_len;
        let stored = u64_at(stored_at)?;
        let records = (body.len() - stored_at - 8) as u64;
        let sane = stored <= records
            && uncompressed <= MAX_RECORD_BYTES
            && match name {
                b"" => stored == uncompressed,
                b"zstd" | b"lz4" => true,
                _ => false,
            };
        sane.then_some(ChunkHead { crc })
    }
}

enum ChunkFailure {
    Crc,
    Unreadable,
}

/// The records inside a chunk record (`head` and `body`), each as (opcode, data). With
/// `check_crc` the chunk's CRC is checked over its decompressed bytes before any record is
/// taken. Runs under the panic guard: the `mcap` crate can panic on a corrupt chunk.
fn decode_chunk(
    head: &[u8],
    body: &[u8],
    check_crc: bool,
) -> Result<Vec<(u8, Vec<u8>)>, ChunkFailure> {
    let decode = || {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(check_crc)
                .with_record_length_limit(MAX_RECORD_BYTES as usize),
        );
        let mut fed = 0usize;
        let total = head.len() + body.len();
        let mut records = Vec::new();
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    // Never more than is there: a corrupt length inside must not allocate.
                    let n = need.min(total - fed);
                    copy_at(head, body, fed, reader.insert(n));
                    reader.notify_read(n);
                    fed += n;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    records.push((opcode, data.to_vec()))
                }
                Err(mcap::McapError::BadChunkCrc { .. }) => return Err(ChunkFailure::Crc),
                Err(_) => return Err(ChunkFailure::Unreadable),
            }
        }
        Ok(records)
    };
    guarded("MCAP", decode).unwrap_or(Err(ChunkFailure::Unreadable))
}

/// Bytes `at..at + dst.len()` of `head` followed by `body`, into `dst`.
fn copy_at(head: &[u8], body: &[u8], at: usize, dst: &mut [u8]) {
    let from_head = head.len().saturating_sub(at).min(dst.len());
    if from_head > 0 {
        dst[..from_head].copy_from_slice(&head[at..at + from_head]);
    }
    let body_at = (at + from_head) - head.len().min(at + from_head);
    let rest = &mut dst[from_head..];
    rest.copy_from_slice(&body[body_at..body_at + rest.len()]);
}

fn count_messages(records: &[(u8, Vec<u8>)]) -> u64 {
    records.iter().filter(|(op, _)| *op == op::MESSAGE).count() as u64
}

/// Whether the file has a Data End record whose CRC (not 0) matches every byte before it.
fn data_section_crc_matches(path: &Path) -> std::io::Result<bool> {
    let file = File::open(path)?;
    let len = file.metadata()?.len();
    let mut file = BufReader::with_capacity(1 << 16, file);
    let mut crc = Crc32::new();
    let mut block = vec![0u8; 1 << 16];
    let mut pos = 0u64;
    let mut take = |file: &mut BufReader<File>, crc: &mut Crc32, n: u64| -> std::io::Result<()> {
        let mut left = n;
        while left > 0 {
            let k = left.min(block.len() as u64) as usize;
            file.read_exact(&mut block[..k])?;
            crc.update(&block[..k]);
            left -= k as u64;
        }
        Ok(())
    };
    if len < mcap::MAGIC.len() as u64 {
        return Ok(false);
    }
    take(&mut file, &mut crc, mcap::MAGIC.len() as u64)?;
    pos += mcap::MAGIC.len() as u64;
    while len - pos >= RECORD_HEAD {
        let mut head = [0u8; RECORD_HEAD as usize];
        file.read_exact(&mut head)?;
        let body_len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
        if body_len > len - pos - RECORD_HEAD {
            return Ok(false);
        }
        if head[0] == op::DATA_END {
            let mut saved = [0u8; 4];
            if body_len < 4 {
                return Ok(false);
            }
            file.read_exact(&mut saved)?;
            let saved = u32::from_le_bytes(saved);
            return Ok(saved != 0 && saved == crc.finish());
        }
        crc.update(&head);
        take(&mut file, &mut crc, body_len)?;
        pos += RECORD_HEAD + body_len;
    }
    Ok(false)
}

/// CRC-32 (IEEE, reflected), the one MCAP uses.
struct Crc32(u32);

const CRC_TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
};

impl Crc32 {
    fn new() -> Self {
        Crc32(!0)
    }

    fn update(&mut self, bytes: &[u8]) {
        let mut c = self.0;
        for &b in bytes {
            c = CRC_TABLE[((c ^ u32::from(b)) & 0xff) as usize] ^ (c >> 8);
        }
        self.0 = c;
    }

    fn finish(&self) -> u32 {
        !self.0
    }
}

/// What [`seal_in_place`] left: a valid MCAP of `bytes` bytes holding `messages` per channel id.
pub(crate) struct Sealed {
    pub bytes: u64,
    pub messages: BTreeMap<u16, u64>,
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
}

/// MCAP opcodes the seal needs to know.
const OP_FOOTER: u8 = 0x02;
const OP_DATA_END: u8 = 0x0F;
const OP_CHUNK: u8 = 0x06;

/// Where the complete records of an unfinished MCAP end (after its magic), whether a Data End
/// record is among them, and how many chunks they hold. A record is complete when its stated
/// length fits in the file.
fn complete_records(file: &mut File, len: u64) -> std::io::Result<(u64, bool, u64)> {
    let mut end = mcap::MAGIC.len() as u64;
    let mut has_data_end = false;
    let mut chunks = 0;
    loop {
        let mut head = [0u8; 9];
        file.seek(SeekFrom::Start(end))?;
        if end + 9 > len || file.read_exact(&mut head).is_err() {
            break;
        }
        let opcode = head[0];
        let body = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
        let record_end = match (end + 9).checked_add(body) {
            Some(e) if e <= len => e,
            _ => break,
        };
        if opcode == OP_FOOTER {
            break; // an earlier attempt's footer: rewritten by the seal
        }
        end = record_end;
        if opcode == OP_CHUNK {
            chunks += 1;
        }
        if opcode == OP_DATA_END {
            has_data_end = true;
            break; // the summary after it may be cut: drop it, the data section is whole
        }
    }
    Ok((end, has_data_end, chunks))
}

/// Whether an unfinished MCAP holds at least one complete chunk, i.e. anything `eots bag
/// recover` could give back. `false` also when it is not an MCAP at all.
pub(crate) fn holds_a_chunk(path: &Path) -> bool {
    let check = || -> std::io::Result<bool> {
        let mut file = File::open(path)?;
        let len = file.metadata()?.len();
        let mut magic = [0u8; 8];
        file.read_exact(&mut magic)?;
        if magic[..] != *mcap::MAGIC {
            return Ok(false);
        }
        Ok(complete_records(&mut file, len)?.2 > 0)
    };
    check().unwrap_or(false)
}

/// Closes an unfinished MCAP where it stands, in place: cut back to the end of its last
/// complete record, then a Data End record, a Footer without summary (valid MCAP: readers
/// then scan the data section) and the end magic, 50 bytes in all. This needs no space
/// beyond what the cut frees, which is what a full disk leaves. A record is complete when
/// its stated length fits in the file; a chunk still being written has a placeholder length
/// that never fits, and bytes that reached the disk before a failed write are sound.
pub(crate) fn seal_in_place(path: &Path) -> std::io::Result<Sealed> {
    use std::io::Write;
    let invalid = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, what);
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)?;
    let len = file.metadata()?.len();
    let mut magic = [0u8; 8];
    file.read_exact(&mut magic)
        .map_err(|_| invalid("shorter than the MCAP magic"))?;
    if magic[..] != *mcap::MAGIC {
        return Err(invalid("no MCAP magic at its start"));
    }
    let (end, has_data_end, _) = complete_records(&mut file, len)?;
    file.set_len(end)?;
    file.seek(SeekFrom::Start(end))?;
    let mut trailer = Vec::with_capacity(50);
    if !has_data_end {
        trailer.push(OP_DATA_END);
        trailer.extend_from_slice(&4u64.to_le_bytes());
        trailer.extend_from_slice(&0u32.to_le_bytes()); // data section CRC 0: not computed
    }
    trailer.push(OP_FOOTER);
    trailer.extend_from_slice(&20u64.to_le_bytes());
    trailer.extend_from_slice(&0u64.to_le_bytes()); // no summary section
    trailer.extend_from_slice(&0u64.to_le_bytes()); // no summary offsets
    trailer.extend_from_slice(&0u32.to_le_bytes()); // summary CRC 0: none
    trailer.extend_from_slice(mcap::MAGIC);
    if let Err(err) = file.write_all(&trailer).and_then(|()| file.sync_all()) {
        let _ = file.set_len(end); // leave it ending at a record, for `eots bag recover`
        return Err(err);
    }
    let bytes = end + trailer.len() as u64;
    drop(file);
    count_messages_in(path, bytes)
}

/// Messages per channel and the log time bounds of a complete MCAP, read linearly.
fn count_messages_in(path: &Path, bytes: u64) -> std::io::Result<Sealed> {
    let mut file = File::open(path)?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(MAX_RECORD_BYTES as usize),
    );
    let mut sealed = Sealed {
        bytes,
        messages: BTreeMap::new(),
        start_ns: None,
        end_ns: None,
    };
    let invalid = |e: mcap::McapError| std::io::Error::new(std::io::ErrorKind::InvalidData, e);
    while let Some(event) = reader.next_event() {
        match event.map_err(invalid)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need))?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                if let Record::Message { header, .. } =
                    mcap::parse_record(opcode, data).map_err(invalid)?
                {
                    *sealed.messages.entry(header.channel_id).or_default() += 1;
                    let t = header.log_time as i64;
                    sealed.start_ns = Some(sealed.start_ns.map_or(t, |s| s.min(t)));
                    sealed.end_ns = Some(sealed.end_ns.map_or(t, |e| e.max(t)));
                }
            }
        }
    }
    Ok(sealed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_is_mcaps() {
        // The check value of CRC-32/ISO-HDLC.
        let mut crc = Crc32::new();
        crc.update(b"123456789");
        assert_eq!(crc.finish(), 0xCBF4_3926);
    }

    #[test]
    fn chunk_heads_that_do_not_fit_are_refused() {
        let mut body = Vec::new();
        body.extend(0u64.to_le_bytes()); // start
        body.extend(0u64.to_le_bytes()); // end
        body.extend(4u64.to_le_bytes()); // uncompressed size
        body.extend(1u32.to_le_bytes()); // crc
        body.extend(0u32.to_le_bytes()); // compression ""
        body.extend(4u64.to_le_bytes()); // stored size
        body.extend([1, 2, 3, 4]);
        assert!(ChunkHead::parse(&body).is_some());
        assert!(ChunkHead::parse(&body[..body.len() - 1]).is_none());
        let mut huge_name = body.clone();
        huge_name[28..32].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(ChunkHead::parse(&huge_name).is_none());
        let mut huge_size = body.clone();
        huge_size[16..24].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(ChunkHead::parse(&huge_size).is_none());
    }
}
