//! One chunk of a damaged MCAP: its head, decompressed and checked against its CRC before any
//! record of it is used; and the data section's own CRC.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use crate::mcap_file::{MAX_RECORD_BYTES, RECORD_HEAD, op};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::guard::guarded;

/// The fixed part of a chunk record's body, read by hand so that no length in it is trusted
/// before it is checked against the record.
pub(super) struct ChunkHead {
    pub(super) crc: u32,
}

impl ChunkHead {
    /// Start and end time, uncompressed size and CRC, the compression name, the stored size:
    /// `None` when they do not fit the body or make no sense.
    pub(super) fn parse(body: &[u8]) -> Option<ChunkHead> {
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

pub(super) enum ChunkFailure {
    Crc,
    Unreadable,
}

/// The records inside a chunk record (`head` and `body`), each as (opcode, data). With
/// `check_crc` the chunk's CRC is checked over its decompressed bytes before any record is
/// taken. Runs under the panic guard: the `mcap` crate can panic on a corrupt chunk.
pub(super) fn decode_chunk(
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
pub(super) fn copy_at(head: &[u8], body: &[u8], at: usize, dst: &mut [u8]) {
    let from_head = head.len().saturating_sub(at).min(dst.len());
    if from_head > 0 {
        dst[..from_head].copy_from_slice(&head[at..at + from_head]);
    }
    let body_at = (at + from_head) - head.len().min(at + from_head);
    let rest = &mut dst[from_head..];
    rest.copy_from_slice(&body[body_at..body_at + rest.len()]);
}

pub(super) fn count_messages(records: &[(u8, Vec<u8>)]) -> u64 {
    records.iter().filter(|(op, _)| *op == op::MESSAGE).count() as u64
}

/// Whether the file has a Data End record whose CRC (not 0) matches every byte before it.
pub(super) fn data_section_crc_matches(path: &Path) -> std::io::Result<bool> {
    let file = File::open(path)?;
    let len = file.metadata()?.len();
    let mut file = BufReader::with_capacity(1 << 16, file);
    let mut crc = crc32fast::Hasher::new();
    let mut block = vec![0u8; 1 << 16];
    let mut pos = 0u64;
    let mut take =
        |file: &mut BufReader<File>, crc: &mut crc32fast::Hasher, n: u64| -> std::io::Result<()> {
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
            return Ok(saved != 0 && saved == crc.clone().finalize());
        }
        crc.update(&head);
        take(&mut file, &mut crc, body_len)?;
        pos += RECORD_HEAD + body_len;
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;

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
