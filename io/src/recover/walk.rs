//! The walk over a damaged MCAP's records, in file order: what is kept, what is dropped and why.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use mcap::records::Record;

use super::chunk::{
    ChunkFailure, ChunkHead, count_messages, data_section_crc_matches, decode_chunk,
};
use super::{DropReason, Dropped, RecoverError, RecoverOptions};
use crate::bag_writer::{BagWriter, TopicId};
use crate::guard::guarded;
use crate::mcap_file::{MAX_RECORD_BYTES, RECORD_HEAD, op};
use crate::qos::OfferedQos;
use crate::{ReadError, ReadErrorKind, WriteError};

/// A schema from verified bytes.
#[derive(Clone, PartialEq, Eq)]
pub(super) struct SchemaDef {
    pub(super) name: String,
    pub(super) encoding: String,
    pub(super) data: Vec<u8>,
}

/// A channel from verified bytes: where its messages go, or why they cannot.
pub(super) enum ChannelState {
    Usable {
        record: mcap::records::Channel,
        topic: TopicId,
    },
    Refused {
        record: mcap::records::Channel,
    },
}

pub(super) struct Walked {
    pub(super) stopped_because: Option<String>,
    pub(super) complete: bool,
}

/// Whether the bytes of a record are vouched for.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Trust {
    /// A CRC covers them and matches.
    Verified,
    /// Nothing covers them; used only with `keep_unverified`.
    Unverified,
}

pub(super) struct Recovery<'a> {
    pub(super) input: &'a Path,
    pub(super) options: RecoverOptions,
    pub(super) out: BagWriter,
    pub(super) schemas: BTreeMap<u16, Option<SchemaDef>>, // None: defined twice, differently
    pub(super) channels: BTreeMap<u16, ChannelState>,
    /// Output topics by name, with the type they were added with.
    pub(super) topics: BTreeMap<String, (TopicId, String)>,
    pub(super) messages: BTreeMap<String, u64>,
    pub(super) start_ns: Option<i64>,
    pub(super) end_ns: Option<i64>,
    pub(super) chunks_read: u64,
    pub(super) chunks_kept: u64,
    pub(super) dropped: BTreeMap<DropReason, Dropped>,
    pub(super) channels_refused: Vec<String>,
    pub(super) unverified_kept: u64,
    /// Whether the data section CRC matches; computed when first needed.
    pub(super) data_verified: Option<bool>,
}

/// The output failed: a write error, not a problem of the input.
pub(super) fn is_output_failure(err: &WriteError) -> bool {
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
    pub(super) fn discard(mut self, err: RecoverError) -> RecoverError {
        self.out.discard();
        match err {
            RecoverError::Write(error) => RecoverError::OutputFailed { error },
            other => other,
        }
    }

    pub(super) fn drop_messages(&mut self, reason: DropReason, chunks: u64, messages: u64) {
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
    pub(super) fn dropped_summary(&self) -> String {
        self.dropped
            .values()
            .map(|d| format!("{d}"))
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// Walks the file's records from just after the magic, using what it can.
    pub(super) fn walk(
        &mut self,
        file: &mut BufReader<File>,
        len: u64,
    ) -> Result<Walked, RecoverError> {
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
    pub(super) fn outside_chunk(&mut self, opcode: u8, body: &[u8]) -> Result<(), RecoverError> {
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
    pub(super) fn data_section_verified(&mut self) -> bool {
        if self.data_verified.is_none() {
            self.data_verified = Some(data_section_crc_matches(self.input).unwrap_or(false));
        }
        self.data_verified == Some(true)
    }

    /// A chunk record: decompressed, checked, and only then its records used.
    pub(super) fn chunk(&mut self, head: &[u8], body: &[u8]) -> Result<(), RecoverError> {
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
    pub(super) fn apply(&mut self, record: Record<'_>, trust: Trust) -> Result<(), RecoverError> {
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
    pub(super) fn channel(&mut self, ch: mcap::records::Channel) -> Result<(), RecoverError> {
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

    pub(super) fn refuse(&mut self, ch: mcap::records::Channel, why: String) {
        if !self.channels_refused.contains(&why) {
            self.channels_refused.push(why);
        }
        self.channels
            .insert(ch.id, ChannelState::Refused { record: ch });
    }
}
