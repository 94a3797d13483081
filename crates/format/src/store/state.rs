//! State files: the exact state of a computation in progress (an impact, a bed
//! preparation), saved so that a killed run continues bit for bit where it stopped.
//!
//! A state file is a [`frame`](super::frame) whose magic names the kind of state
//! (e.g. `\x89SPLIMP\n`) and whose payload is written with
//! [`Encoder`](super::Encoder). Files are replaced atomically
//! ([`write_atomic`]), so a reader sees the old state or the new.

use std::io;
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::atomic::write_atomic;
use super::frame::{decode_frame, encode_frame, FrameError};

/// Why a state file could not be read or written. Every variant names the file.
#[derive(Debug, Error)]
pub enum StateFileError {
    // `err`, not `source`: the message already holds it (a chain would repeat it).
    #[error("state file {}: cannot {op}: {err}", .path.display())]
    Io {
        path: PathBuf,
        op: &'static str,
        err: io::Error,
    },
    #[error("state file {}: not a {expected} state file (starts with b\"{}\")", .path.display(), .found.escape_ascii())]
    WrongKind {
        path: PathBuf,
        expected: &'static str,
        found: Vec<u8>,
    },
    #[error("state file {}: format version {found} not supported (expected {expected})", .path.display())]
    Version {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    #[error("state file {}: truncated ({found} bytes, the header announces {expected})", .path.display())]
    Truncated {
        path: PathBuf,
        expected: u64,
        found: u64,
    },
    #[error("state file {}: checksum mismatch (stored {stored:#010x}, computed {computed:#010x}): the file is damaged", .path.display())]
    Checksum {
        path: PathBuf,
        stored: u32,
        computed: u32,
    },
    #[error("state file {}: damaged payload: {why}", .path.display())]
    Payload { path: PathBuf, why: String },
}

/// One kind of state file: its magic and the only version read.
#[derive(Clone, Copy, Debug)]
pub struct StateKind {
    pub name: &'static str,
    pub magic: [u8; 8],
    pub version: u32,
}

/// Frames, compresses and atomically writes `payload` to `path`.
pub fn write_state(path: &Path, kind: StateKind, payload: &[u8]) -> Result<(), StateFileError> {
    let io_err = |op, err| StateFileError::Io {
        path: path.to_path_buf(),
        op,
        err,
    };
    let bytes =
        encode_frame(kind.magic, kind.version, payload).map_err(|e| io_err("compress", e))?;
    write_atomic(path, &bytes).map_err(|e| io_err("write", e))
}

/// Reads and checks a state file written by [`write_state`]; `Ok(None)` when there is
/// none. Any damage is an error, never an empty state.
pub fn read_state(path: &Path, kind: StateKind) -> Result<Option<Vec<u8>>, StateFileError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(err) => {
            return Err(StateFileError::Io {
                path: path.to_path_buf(),
                op: "read",
                err,
            })
        }
    };
    decode_frame(&bytes, kind.magic, kind.version)
        .map(Some)
        .map_err(|e| state_error(path, kind, &bytes, e))
}

/// A frame error in the words of state files.
fn state_error(path: &Path, kind: StateKind, bytes: &[u8], e: FrameError) -> StateFileError {
    let path = path.to_path_buf();
    let magic_len = bytes.len().min(kind.magic.len());
    match e {
        // A file too short to hold the magic is not of this kind either.
        FrameError::Magic { .. } | FrameError::Truncated { .. } if magic_len < 8 => {
            StateFileError::WrongKind {
                path,
                expected: kind.name,
                found: bytes[..magic_len].to_vec(),
            }
        }
        FrameError::Magic { found } => StateFileError::WrongKind {
            path,
            expected: kind.name,
            found,
        },
        FrameError::Truncated { expected, found } | FrameError::Trailing { expected, found } => {
            StateFileError::Truncated {
                path,
                expected,
                found,
            }
        }
        FrameError::Version { found } => StateFileError::Version {
            path,
            found,
            expected: kind.version,
        },
        FrameError::Checksum { stored, computed } => StateFileError::Checksum {
            path,
            stored,
            computed,
        },
        FrameError::Decompress(e) => StateFileError::Payload {
            path,
            why: format!("zstd: {e}"),
        },
        FrameError::Length {
            decompressed,
            announced,
        } => StateFileError::Payload {
            path,
            why: format!("{decompressed} bytes decompressed, {announced} announced"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KIND: StateKind = StateKind {
        name: "test",
        magic: *b"\x89SPLTST\n",
        version: 1,
    };

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("splash-snapshot-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn every_truncation_and_a_flipped_byte_are_detected() {
        let path = scratch("state.bin");
        let payload: Vec<u8> = (0..2000u32).flat_map(|i| i.to_le_bytes()).collect();
        write_state(&path, KIND, &payload).unwrap();
        assert_eq!(read_state(&path, KIND).unwrap().unwrap(), payload);
        let good = std::fs::read(&path).unwrap();
        for cut in [0, 7, 8, 31, 32, good.len() / 2, good.len() - 1] {
            std::fs::write(&path, &good[..cut]).unwrap();
            assert!(read_state(&path, KIND).is_err(), "cut at {cut} accepted");
        }
        let mut bad = good.clone();
        let last = bad.len() - 3;
        bad[last] ^= 0x40;
        std::fs::write(&path, &bad).unwrap();
        let err = read_state(&path, KIND).unwrap_err().to_string();
        assert!(
            err.contains("checksum") && err.contains("state.bin"),
            "{err}"
        );
        assert!(read_state(&scratch("absent.bin"), KIND).unwrap().is_none());
    }
}
