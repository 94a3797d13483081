//! State files: the exact state of a computation in progress (an impact, a bed
//! preparation), saved so that a killed run continues bit for bit where it stopped.
//!
//! A state file is small-endian binary, framed like a bed file:
//!
//! | offset | bytes | field                                              |
//! |-------:|------:|----------------------------------------------------|
//! |      0 |     8 | magic, one per kind of state (e.g. `\x89SPLIMP\n`) |
//! |      8 |     4 | format version, u32                                |
//! |     12 |     8 | uncompressed payload length, u64                   |
//! |     20 |     4 | CRC-32 (IEEE) of the compressed payload, u32       |
//! |     24 |     8 | compressed payload length, u64                     |
//! |     32 |     … | zstd-compressed payload                            |
//!
//! The payload is written with [`Encoder`] and read with [`Decoder`]: fixed-width
//! little-endian integers and the raw bits of every f64, so a round trip is exact
//! (no decimal conversion anywhere). Files are replaced atomically (temporary file,
//! fsync, rename, fsync of the directory), so a reader sees the old state or the new.

use glam::DVec3;
use std::io;
use std::path::{Path, PathBuf};
use thiserror::Error;

use crate::model::Params;

/// zstd level: state is mostly float mantissas; higher levels gain little and cost time.
const ZSTD_LEVEL: i32 = 3;
const PREAMBLE_LEN: usize = 32;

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
    let compressed =
        zstd::bulk::compress(payload, ZSTD_LEVEL).map_err(|e| io_err("compress", e))?;
    let mut out = Vec::with_capacity(PREAMBLE_LEN + compressed.len());
    out.extend_from_slice(&kind.magic);
    out.extend_from_slice(&kind.version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&compressed).to_le_bytes());
    out.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    out.extend_from_slice(&compressed);
    crate::runner::fsutil::write_atomic(path, &out).map_err(|e| io_err("write", e))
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
    let p = || path.to_path_buf();
    if bytes.len() < 8 || bytes[..8] != kind.magic {
        return Err(StateFileError::WrongKind {
            path: p(),
            expected: kind.name,
            found: bytes[..bytes.len().min(8)].to_vec(),
        });
    }
    if bytes.len() < PREAMBLE_LEN {
        return Err(StateFileError::Truncated {
            path: p(),
            expected: PREAMBLE_LEN as u64,
            found: bytes.len() as u64,
        });
    }
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
    let version = u32_at(8);
    if version != kind.version {
        return Err(StateFileError::Version {
            path: p(),
            found: version,
            expected: kind.version,
        });
    }
    let raw_len = u64_at(12);
    let stored = u32_at(20);
    let clen = u64_at(24);
    let expected = PREAMBLE_LEN as u64 + clen;
    if bytes.len() as u64 != expected {
        return Err(StateFileError::Truncated {
            path: p(),
            expected,
            found: bytes.len() as u64,
        });
    }
    let compressed = &bytes[PREAMBLE_LEN..];
    let computed = crc32fast::hash(compressed);
    if computed != stored {
        return Err(StateFileError::Checksum {
            path: p(),
            stored,
            computed,
        });
    }
    let payload = zstd::bulk::decompress(compressed, raw_len as usize).map_err(|e| {
        StateFileError::Payload {
            path: p(),
            why: format!("zstd: {e}"),
        }
    })?;
    if payload.len() as u64 != raw_len {
        return Err(StateFileError::Payload {
            path: p(),
            why: format!("{} bytes decompressed, {raw_len} announced", payload.len()),
        });
    }
    Ok(Some(payload))
}

/// Little-endian writer of exact values.
#[derive(Default)]
pub struct Encoder {
    pub buf: Vec<u8>,
}

impl Encoder {
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn opt_f64(&mut self, v: Option<f64>) {
        self.bool(v.is_some());
        self.f64(v.unwrap_or(0.0));
    }
    pub fn vec3(&mut self, v: DVec3) {
        for c in v.to_array() {
            self.f64(c);
        }
    }
    pub fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    pub fn vec3s(&mut self, v: &[DVec3]) {
        self.len(v.len());
        for &x in v {
            self.vec3(x);
        }
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.len(v.len());
        for &x in v {
            self.f64(x);
        }
    }
    pub fn u32s(&mut self, v: &[u32]) {
        self.len(v.len());
        for &x in v {
            self.u32(x);
        }
    }
    pub fn bools(&mut self, v: &[bool]) {
        self.len(v.len());
        self.buf.extend(v.iter().map(|&b| b as u8));
    }
    pub fn bytes(&mut self, v: &[u8]) {
        self.len(v.len());
        self.buf.extend_from_slice(v);
    }
    pub fn str(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }
    /// Every field of `p`, in declaration order.
    pub fn params(&mut self, p: &Params) {
        for v in [
            p.radius,
            p.mass,
            p.k_n,
            p.restitution,
            p.gravity,
            p.box_side,
            p.wall_height,
            p.dt,
            p.skin,
        ] {
            self.f64(v);
        }
    }
}

/// Reader of what [`Encoder`] wrote; every read is bounds-checked and a failure names
/// the byte offset.
pub struct Decoder<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Decoder<'a> {
    pub fn new(buf: &'a [u8]) -> Decoder<'a> {
        Decoder { buf, at: 0 }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.buf.len() - self.at < n {
            return Err(format!(
                "payload ends at byte {} while reading {n} bytes at {}",
                self.buf.len(),
                self.at
            ));
        }
        let s = &self.buf[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    /// Errors unless every byte was read (a longer payload is another format).
    pub fn finish(&self) -> Result<(), String> {
        if self.at == self.buf.len() {
            Ok(())
        } else {
            Err(format!(
                "{} unread bytes after offset {}",
                self.buf.len() - self.at,
                self.at
            ))
        }
    }
    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    pub fn bool(&mut self) -> Result<bool, String> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!(
                "byte {b} at offset {} is not a boolean",
                self.at - 1
            )),
        }
    }
    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }
    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    pub fn opt_f64(&mut self) -> Result<Option<f64>, String> {
        let some = self.bool()?;
        let v = self.f64()?;
        Ok(some.then_some(v))
    }
    pub fn vec3(&mut self) -> Result<DVec3, String> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    /// A length, refused when the rest of the payload cannot hold `elem` bytes each.
    pub fn len(&mut self, elem: usize) -> Result<usize, String> {
        let at = self.at;
        let n = self.u64()?;
        let room = (self.buf.len() - self.at) / elem.max(1);
        if n > room as u64 {
            return Err(format!(
                "length {n} at offset {at} exceeds what the payload holds"
            ));
        }
        Ok(n as usize)
    }
    pub fn vec3s(&mut self) -> Result<Vec<DVec3>, String> {
        let n = self.len(24)?;
        (0..n).map(|_| self.vec3()).collect()
    }
    pub fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn u32s(&mut self) -> Result<Vec<u32>, String> {
        let n = self.len(4)?;
        (0..n).map(|_| self.u32()).collect()
    }
    pub fn bools(&mut self) -> Result<Vec<bool>, String> {
        let n = self.len(1)?;
        (0..n).map(|_| self.bool()).collect()
    }
    pub fn bytes(&mut self) -> Result<Vec<u8>, String> {
        let n = self.len(1)?;
        Ok(self.take(n)?.to_vec())
    }
    pub fn str(&mut self) -> Result<String, String> {
        String::from_utf8(self.bytes()?).map_err(|e| format!("string is not UTF-8: {e}"))
    }
    pub fn params(&mut self) -> Result<Params, String> {
        Ok(Params {
            radius: self.f64()?,
            mass: self.f64()?,
            k_n: self.f64()?,
            restitution: self.f64()?,
            gravity: self.f64()?,
            box_side: self.f64()?,
            wall_height: self.f64()?,
            dt: self.f64()?,
            skin: self.f64()?,
        })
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
    fn values_round_trip_exactly() {
        let mut e = Encoder::default();
        e.f64(0.1 + 0.2);
        e.opt_f64(None);
        e.vec3s(&[DVec3::new(1e-300, -0.0, f64::MAX)]);
        e.str("grain");
        e.params(&Params::default());
        let mut d = Decoder::new(&e.buf);
        assert_eq!(d.f64().unwrap().to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(d.opt_f64().unwrap(), None);
        let v = d.vec3s().unwrap();
        assert_eq!(v[0].y.to_bits(), (-0.0f64).to_bits());
        assert_eq!(d.str().unwrap(), "grain");
        assert_eq!(d.params().unwrap(), Params::default());
        d.finish().unwrap();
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

    #[test]
    fn a_hostile_length_is_refused_not_allocated() {
        let mut e = Encoder::default();
        e.u64(u64::MAX / 2);
        let err = Decoder::new(&e.buf).vec3s().unwrap_err();
        assert!(err.contains("exceeds"), "{err}");
    }
}
