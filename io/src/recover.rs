//! `eots bag recover`: what can be saved of an MCAP that was never finished — a recorder killed
//! by SIGKILL or a power cut leaves a file (`*.mcap.partial` here) with no summary or footer and
//! a last chunk cut short. Every record that can be read in full, in file order, is copied into
//! a new, complete file: the schemas, channels and the messages of every complete chunk. Reading
//! stops at the first record that is cut short or fails its CRC; what follows is lost and said so.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::bag_writer::{BagWriter, BagWriterOptions, TopicId};
use crate::qos::OfferedQos;
use crate::{ReadError, ReadErrorKind, WriteError};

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
    /// Why reading stopped before the end of a complete file (`None`: the file was complete).
    pub stopped_because: Option<String>,
    /// Whether the input had its summary and footer (then nothing was lost).
    pub input_was_complete: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error("{path}: not an MCAP file (no MCAP magic at its start)")]
    NotMcap { path: String },
    #[error("{path}: nothing recoverable: {reason}")]
    Nothing { path: String, reason: String },
}

/// Copy every readable record of `input` into a complete MCAP at `output`.
pub fn recover_mcap(input: &Path, output: &Path) -> Result<RecoveryReport, RecoverError> {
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
    let mut file = File::open(input).map_err(io)?;
    let input_bytes = file.metadata().map_err(io)?.len();
    let mut magic = [0u8; 8];
    if file.read_exact(&mut magic).is_err() || magic[..] != *mcap::MAGIC {
        return Err(RecoverError::NotMcap { path: name });
    }
    drop(file);
    let mut file = File::open(input).map_err(io)?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true),
    );
    let mut out = BagWriter::create(output, BagWriterOptions::default())?;
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new(); // id → (name, text)
    let mut channels: BTreeMap<u16, (TopicId, String)> = BTreeMap::new();
    let mut messages: BTreeMap<String, u64> = BTreeMap::new();
    let (mut start_ns, mut end_ns) = (None::<i64>, None::<i64>);
    let mut stopped_because = None;
    let mut complete = false;
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(e) => e,
            Err(e) => {
                stopped_because = Some(e.to_string());
                break;
            }
        };
        match event {
            LinearReadEvent::ReadRequest(need) => match file.read(reader.insert(need)) {
                Ok(n) => reader.notify_read(n),
                Err(e) => {
                    stopped_because = Some(e.to_string());
                    break;
                }
            },
            LinearReadEvent::Record { opcode, data } => {
                let record = match mcap::parse_record(opcode, data) {
                    Ok(r) => r,
                    Err(e) => {
                        stopped_because = Some(format!("bad record: {e}"));
                        break;
                    }
                };
                match record {
                    Record::Schema { header, data } => {
                        let text = String::from_utf8_lossy(&data).into_owned();
                        schemas.insert(header.id, (header.name.clone(), text));
                    }
                    // A complete file repeats its channels in the summary section.
                    Record::Channel(ch) if channels.contains_key(&ch.id) => {}
                    Record::Channel(ch) => {
                        let Some((type_name, text)) = schemas.get(&ch.schema_id) else {
                            stopped_because = Some(format!(
                                "channel {} names unknown schema {}",
                                ch.topic, ch.schema_id
                            ));
                            break;
                        };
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
                        let id = out.add_topic_raw(&ch.topic, type_name, text, &hash, qos)?;
                        channels.insert(ch.id, (id, ch.topic.clone()));
                    }
                    Record::Message { header, data } => {
                        let Some((id, topic)) = channels.get(&header.channel_id) else {
                            stopped_because =
                                Some(format!("message on unknown channel {}", header.channel_id));
                            break;
                        };
                        let (log, publish) = (header.log_time as i64, header.publish_time as i64);
                        out.write_raw(*id, log, publish, &data)?;
                        *messages.entry(topic.clone()).or_default() += 1;
                        start_ns = Some(start_ns.map_or(log, |s| s.min(log)));
                        end_ns = Some(end_ns.map_or(log, |e| e.max(log)));
                    }
                    Record::Footer(_) => complete = true,
                    _ => {}
                }
            }
        }
    }
    let message_count = messages.values().sum();
    if message_count == 0 && channels.is_empty() {
        drop(out); // removes the partial output
        return Err(RecoverError::Nothing {
            path: name,
            reason: stopped_because.unwrap_or_else(|| "no channels or messages".into()),
        });
    }
    let summary = out.finish()?;
    Ok(RecoveryReport {
        input_bytes,
        output_bytes: summary.bytes,
        messages,
        message_count,
        start_ns,
        end_ns,
        stopped_because: if complete {
            None
        } else {
            stopped_because.or(Some("the file ends without a footer".into()))
        },
        input_was_complete: complete,
    })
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

/// Closes an unfinished MCAP where it stands, in place: cut back to the end of its last
/// complete record, then a Data End record, a Footer without summary (valid MCAP: readers
/// then scan the data section) and the end magic, 50 bytes in all. This needs no space
/// beyond what the cut frees, which is what a full disk leaves. A record is complete when
/// its stated length fits in the file; a chunk still being written has a placeholder length
/// that never fits, and bytes that reached the disk before a failed write are sound.
pub(crate) fn seal_in_place(path: &Path) -> std::io::Result<Sealed> {
    use std::io::{Seek, SeekFrom, Write};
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
    let mut end = magic.len() as u64;
    let mut has_data_end = false;
    loop {
        let mut head = [0u8; 9];
        file.seek(SeekFrom::Start(end))?;
        if end + 9 > len || file.read_exact(&mut head).is_err() {
            break;
        }
        let opcode = head[0];
        let body = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
        let record_end = match (end + 9).checked_add(body) {
            Some(e) if e <= len => e,
            _ => break,
        };
        if opcode == OP_FOOTER {
            break; // an earlier attempt's footer: rewritten below
        }
        end = record_end;
        if opcode == OP_DATA_END {
            has_data_end = true;
            break; // the summary after it may be cut: drop it, the data section is whole
        }
    }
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
    count_messages(path, bytes)
}

/// Messages per channel and the log time bounds of a complete MCAP, read linearly.
fn count_messages(path: &Path, bytes: u64) -> std::io::Result<Sealed> {
    let mut file = File::open(path)?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default().with_validate_chunk_crcs(true),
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
