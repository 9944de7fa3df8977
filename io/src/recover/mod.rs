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
use std::io::{BufReader, Read};
use std::path::Path;

use crate::bag_writer::{BagWriter, BagWriterOptions};
use crate::guard::guarded;
pub use crate::mcap_file::MAX_RECORD_BYTES;
use crate::partial::partial_path;
use crate::{ReadError, ReadErrorKind, WriteError};

mod chunk;
mod walk;
use self::walk::{Recovery, Walked};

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
