//! CDR payloads as ros2-client 0.12 (RustDDS 0.15, `cdr-encoding` 0.11) puts them
//! on the wire and rosbag2 stores them in MCAP (`cdr` message encoding): a 4-byte
//! encapsulation header (`00 01 00 00` = CDR little endian, options 0) followed by
//! the CDR body, whose alignment counts from the first byte after the header.

use byteorder::{BigEndian, LittleEndian};

use crate::RosMessage;

/// Encapsulation header of a little-endian CDR payload (`CDR_LE`, options 0).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Encapsulation header of a big-endian CDR payload (`CDR_BE`, options 0).
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Why a payload could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error(
        "{type_name}: CDR payload of {len} bytes is shorter than its 4-byte encapsulation header"
    )]
    TooShort { type_name: &'static str, len: usize },
    #[error(
        "{type_name}: unsupported encapsulation {:02x} {:02x} (expected CDR_LE 00 01 or CDR_BE 00 00)",
        .id[0], .id[1]
    )]
    Encapsulation {
        type_name: &'static str,
        id: [u8; 2],
    },
    #[error("{type_name}: cannot decode CDR: {source}")]
    Decode {
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
    #[error("{type_name}: {extra} bytes left after the message (more than alignment padding)")]
    TrailingBytes {
        type_name: &'static str,
        extra: usize,
    },
    #[error("{type_name}: cannot encode CDR: {source}")]
    Encode {
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
}

/// The CDR body of `msg` (little endian, no encapsulation header).
pub fn to_cdr_body<M: RosMessage>(msg: &M) -> Result<Vec<u8>, CdrError> {
    cdr_encoding::to_vec::<M, LittleEndian>(msg).map_err(|source| CdrError::Encode {
        type_name: M::TYPE_NAME,
        source,
    })
}

/// A complete payload: `00 01 00 00` + little-endian CDR, byte-identical to what
/// ros2-client publishes and rosbag2 records.
pub fn to_cdr_payload<M: RosMessage>(msg: &M) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<M, LittleEndian, _>(&mut out, msg).map_err(|source| {
        CdrError::Encode {
            type_name: M::TYPE_NAME,
            source,
        }
    })?;
    Ok(out)
}

/// Decodes a payload with its encapsulation header (`CDR_LE` or `CDR_BE`). Up to
/// three trailing bytes (padding to a multiple of 4, which some writers add) are
/// accepted; more are an error.
pub fn from_cdr_payload<M: RosMessage>(payload: &[u8]) -> Result<M, CdrError> {
    let type_name = M::TYPE_NAME;
    if payload.len() < 4 {
        return Err(CdrError::TooShort {
            type_name,
            len: payload.len(),
        });
    }
    let body = &payload[4..];
    let decoded = match [payload[0], payload[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<M, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<M, BigEndian>(body),
        id => return Err(CdrError::Encapsulation { type_name, id }),
    };
    let (msg, used) = decoded.map_err(|source| CdrError::Decode { type_name, source })?;
    let extra = body.len().saturating_sub(used);
    if extra > 3 {
        return Err(CdrError::TrailingBytes { type_name, extra });
    }
    Ok(msg)
}

/// Decodes a little-endian CDR body (no encapsulation header); the whole body
/// must be consumed up to three bytes of padding.
pub fn from_cdr_body<M: RosMessage>(body: &[u8]) -> Result<M, CdrError> {
    let type_name = M::TYPE_NAME;
    let (msg, used) = cdr_encoding::from_bytes::<M, LittleEndian>(body)
        .map_err(|source| CdrError::Decode { type_name, source })?;
    let extra = body.len().saturating_sub(used);
    if extra > 3 {
        return Err(CdrError::TrailingBytes { type_name, extra });
    }
    Ok(msg)
}
