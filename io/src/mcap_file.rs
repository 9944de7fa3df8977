//! An MCAP file at the level of its records: where the complete records of an unfinished file
//! end, whether it holds a chunk, and closing it where it stands. What the writer's salvage, the
//! bag's resumption and `eots bag recover` share, below the mcap crate's reader and writer.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// The longest record (a chunk's stored or decompressed size included) recovery reads into
/// memory. rosbag2 closes a chunk at 768 KiB and we at 1 MiB, and a chunk holds at least one
/// message, so only a single message beyond this would be lost; a length beyond it in a damaged
/// file is far likelier a corrupt one, and reading on at that point could only guess.
pub const MAX_RECORD_BYTES: u64 = 256 << 20;

/// MCAP opcodes.
pub(crate) mod op {
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const DATA_END: u8 = 0x0F;
}

/// Opcode and length: the head of every record.
pub(crate) const RECORD_HEAD: u64 = 9;

/// What [`seal_in_place`] left: a valid MCAP of `bytes` bytes holding `messages` per channel id.
pub(crate) struct Sealed {
    pub bytes: u64,
    pub messages: BTreeMap<u16, u64>,
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
}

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
        if opcode == op::FOOTER {
            break; // an earlier attempt's footer: rewritten by the seal
        }
        end = record_end;
        if opcode == op::CHUNK {
            chunks += 1;
        }
        if opcode == op::DATA_END {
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
        trailer.push(op::DATA_END);
        trailer.extend_from_slice(&4u64.to_le_bytes());
        trailer.extend_from_slice(&0u32.to_le_bytes()); // data section CRC 0: not computed
    }
    trailer.push(op::FOOTER);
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
