//! CDR as ROS 2 puts it on the wire and into bags: a 4-byte encapsulation header, then plain
//! (XCDR1) CDR whose alignment counts from the first byte *after* that header.
//!
//! The body is handled by `cdr-encoding`, the crate rustdds and ros2-client use, so a message
//! encoded here is accepted by a ros2-client node and vice versa.

use byteorder::{BigEndian, LittleEndian};
use serde::{Serialize, de::DeserializeOwned};

/// Encapsulation header for little-endian plain CDR (`CDR_LE`), the one every ROS 2 RMW writes
/// on little-endian machines. Bytes 2..4 are the options field, zero for our messages.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encapsulation identifier for big-endian plain CDR (`CDR_BE`).
pub const CDR_BE_ID: [u8; 2] = [0x00, 0x00];

/// Encapsulation identifier for little-endian plain CDR (`CDR_LE`).
pub const CDR_LE_ID: [u8; 2] = [0x00, 0x01];

/// At most this many bytes may follow a decoded message: the padding some RMWs add so the
/// payload length is a multiple of 4. More than that means the bytes are not this message type.
pub const MAX_TRAILING_PADDING: usize = 3;

/// Why a buffer could not be decoded as the requested message type.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Not even the 4-byte encapsulation header is there.
    #[error("buffer of {len} bytes is shorter than the 4-byte CDR encapsulation header")]
    TooShort { len: usize },
    /// Encapsulation other than plain CDR (e.g. XCDR2 or parameter-list CDR).
    #[error(
        "unsupported CDR encapsulation {:02x} {:02x} (expected 00 01 little-endian or 00 00 big-endian plain CDR)",
        id[0], id[1]
    )]
    UnknownEncapsulation { id: [u8; 2] },
    /// The body ended early or held an impossible value (bad UTF-8, bad bool, ...).
    #[error("CDR body: {0}")]
    Cdr(#[from] cdr_encoding::Error),
    /// The message decoded but too many bytes were left over: the buffer holds another type.
    #[error(
        "{unused} bytes left over after the message (at most {MAX_TRAILING_PADDING} bytes of padding allowed)"
    )]
    TrailingBytes { unused: usize },
}

/// Serializes `value` as a complete ROS 2 CDR payload: header `00 01 00 00`, then little-endian
/// CDR.
///
/// # Panics
///
/// If `T`'s `Serialize` asks for something CDR cannot express, such as a sequence whose length is
/// not known up front. That is a bug in the type, never in data, and cannot happen for the types
/// of this crate; use [`try_encode_cdr`] for types of unknown origin.
pub fn encode_cdr<T: Serialize>(value: &T) -> Vec<u8> {
    match try_encode_cdr(value) {
        Ok(bytes) => bytes,
        Err(err) => panic!("type cannot be CDR-encoded: {err}"),
    }
}

/// Like [`encode_cdr`], but returns the serializer's complaint instead of panicking.
pub fn try_encode_cdr<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    // The serializer counts alignment from its own start, which is right after the header, as
    // ROS 2 requires.
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value)?;
    Ok(out)
}

/// Decodes a ROS 2 CDR payload (encapsulation header included) into `T`.
///
/// Accepts little- and big-endian plain CDR and ignores the options bytes. Never panics on any
/// input: short, truncated or garbage buffers give an error.
pub fn decode_cdr<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    let Some((header, body)) = bytes.split_first_chunk::<4>() else {
        return Err(CdrError::TooShort { len: bytes.len() });
    };
    let id = [header[0], header[1]];
    let (value, consumed) = match id {
        CDR_LE_ID => cdr_encoding::from_bytes::<T, LittleEndian>(body)?,
        CDR_BE_ID => cdr_encoding::from_bytes::<T, BigEndian>(body)?,
        _ => return Err(CdrError::UnknownEncapsulation { id }),
    };
    let unused = body.len().saturating_sub(consumed);
    if unused > MAX_TRAILING_PADDING {
        return Err(CdrError::TrailingBytes { unused });
    }
    Ok(value)
}
