//! The framed file format of bed files and state files: a 32-byte preamble, then the
//! zstd-compressed payload. All integers are little-endian.
//!
//! | offset | bytes | field                                              |
//! |-------:|------:|----------------------------------------------------|
//! |      0 |     8 | magic, one per kind of file (e.g. `\x89SPLBED\n`)  |
//! |      8 |     4 | format version, u32                                |
//! |     12 |     8 | uncompressed payload length, u64                   |
//! |     20 |     4 | CRC-32 (IEEE) of the *compressed* payload, u32     |
//! |     24 |     8 | compressed payload length, u64                     |
//! |     32 |     … | zstd-compressed payload (level [`ZSTD_LEVEL`])     |
//!
//! As in PNG, a magic with a high-bit first byte catches 7-bit transfers and text
//! files, and a trailing `\n` catches newline conversion.

use std::io::{self, Read};
use thiserror::Error;

/// Bytes before the compressed payload: magic, version, lengths and checksum.
pub const PREAMBLE_LEN: usize = 32;

/// zstd level: payloads are mostly float mantissas; higher levels gain little and cost time.
pub const ZSTD_LEVEL: i32 = 3;

/// What is wrong with a framed file, in the order the checks run. The file's own
/// error type names the file and says it in its words.
#[derive(Debug, Error)]
pub enum FrameError {
    /// The file does not start with the magic; `found` is its first (up to 8) bytes.
    #[error("wrong magic")]
    Magic { found: Vec<u8> },
    /// Shorter than its preamble (when that was cut, `expected` is [`PREAMBLE_LEN`]) or
    /// than the length the preamble announces.
    #[error("truncated (expected {expected} bytes, found {found})")]
    Truncated { expected: u64, found: u64 },
    #[error("format version {found}")]
    Version { found: u32 },
    /// Longer than the preamble announces.
    #[error("unexpected bytes after the payload (expected {expected} bytes, found {found})")]
    Trailing { expected: u64, found: u64 },
    #[error("checksum mismatch (stored {stored:#010x}, computed {computed:#010x})")]
    Checksum { stored: u32, computed: u32 },
    #[error("zstd decompression failed: {0}")]
    Decompress(io::Error),
    /// The payload decompresses to another length than announced; `decompressed` is at
    /// most `announced + 1` (decompression stops there).
    #[error("payload decompresses to {decompressed} bytes, preamble says {announced}")]
    Length { decompressed: u64, announced: u64 },
}

/// The whole file image of `payload` framed under `magic` and `version`.
pub fn encode_frame(magic: [u8; 8], version: u32, payload: &[u8]) -> io::Result<Vec<u8>> {
    let compressed = zstd::bulk::compress(payload, ZSTD_LEVEL)?;
    let mut out = Vec::with_capacity(PREAMBLE_LEN + compressed.len());
    out.extend_from_slice(&magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&compressed).to_le_bytes());
    out.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    out.extend_from_slice(&compressed);
    Ok(out)
}

/// Reads a little-endian integer field of the preamble (bounds already checked).
fn le<const N: usize>(bytes: &[u8], at: usize) -> [u8; N] {
    bytes[at..at + N]
        .try_into()
        .expect("preamble length checked")
}

/// Checks the frame of `bytes` (magic, size, version, checksum) and returns its
/// decompressed payload. A short file that starts like the magic is truncated, one
/// that does not is foreign.
pub fn decode_frame(bytes: &[u8], magic: [u8; 8], version: u32) -> Result<Vec<u8>, FrameError> {
    decode_frame_of(bytes, magic, &[version]).map(|(_, payload)| payload)
}

/// [`decode_frame`] for a kind of file with several versions: any of `versions` is
/// accepted and returned with the payload.
pub fn decode_frame_of(
    bytes: &[u8],
    magic: [u8; 8],
    versions: &[u32],
) -> Result<(u32, Vec<u8>), FrameError> {
    let found = bytes.len() as u64;
    let magic_len = bytes.len().min(magic.len());
    if bytes[..magic_len] != magic[..magic_len] {
        return Err(FrameError::Magic {
            found: bytes[..magic_len].to_vec(),
        });
    }
    if bytes.len() < PREAMBLE_LEN {
        return Err(FrameError::Truncated {
            expected: PREAMBLE_LEN as u64,
            found,
        });
    }
    let stored_version = u32::from_le_bytes(le(bytes, 8));
    if !versions.contains(&stored_version) {
        return Err(FrameError::Version {
            found: stored_version,
        });
    }
    let announced = u64::from_le_bytes(le(bytes, 12));
    let stored = u32::from_le_bytes(le(bytes, 20));
    let expected = u64::from_le_bytes(le(bytes, 24)).saturating_add(PREAMBLE_LEN as u64);
    if found < expected {
        return Err(FrameError::Truncated { expected, found });
    }
    if found > expected {
        return Err(FrameError::Trailing { expected, found });
    }
    let compressed = &bytes[PREAMBLE_LEN..];
    let computed = crc32fast::hash(compressed);
    if computed != stored {
        return Err(FrameError::Checksum { stored, computed });
    }
    Ok((stored_version, decompress(compressed, announced)?))
}

/// Bounded decompression: a lying length field can neither over-allocate nor run on.
fn decompress(compressed: &[u8], announced: u64) -> Result<Vec<u8>, FrameError> {
    let mut payload = Vec::with_capacity(announced.min(64 << 20) as usize);
    zstd::stream::Decoder::with_buffer(compressed)
        .and_then(|d| {
            d.take(announced.saturating_add(1))
                .read_to_end(&mut payload)
        })
        .map_err(FrameError::Decompress)?;
    if payload.len() as u64 != announced {
        return Err(FrameError::Length {
            decompressed: payload.len() as u64,
            announced,
        });
    }
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAGIC: [u8; 8] = *b"\x89SPLTST\n";

    #[test]
    fn a_frame_round_trips_and_every_damage_is_named() {
        let payload: Vec<u8> = (0..2000u32).flat_map(|i| i.to_le_bytes()).collect();
        let good = encode_frame(MAGIC, 2, &payload).unwrap();
        assert_eq!(decode_frame(&good, MAGIC, 2).unwrap(), payload);
        let err = |bytes: &[u8]| decode_frame(bytes, MAGIC, 2).unwrap_err();
        assert!(matches!(
            err(b"\x89SP"),
            FrameError::Truncated {
                expected: 32,
                found: 3
            }
        ));
        assert!(matches!(err(b"LAMMPS data"), FrameError::Magic { .. }));
        assert!(matches!(
            err(&good[..good.len() - 1]),
            FrameError::Truncated { .. }
        ));
        let mut longer = good.clone();
        longer.push(0);
        assert!(matches!(err(&longer), FrameError::Trailing { .. }));
        assert!(matches!(
            decode_frame(&good, MAGIC, 3).unwrap_err(),
            FrameError::Version { found: 2 }
        ));
        let mut flipped = good.clone();
        flipped[good.len() / 2] ^= 0x10;
        assert!(matches!(err(&flipped), FrameError::Checksum { .. }));
    }
}
