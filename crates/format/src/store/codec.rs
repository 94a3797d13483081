//! The exact codec of state payloads: fixed-width little-endian integers and the raw
//! bits of every f64, so a round trip is exact (no decimal conversion anywhere). What
//! [`Encoder`] writes, [`Decoder`] reads back in the same order.

use glam::DVec3;
use thiserror::Error;

/// Why a payload could not be decoded; every variant names the byte offset.
#[derive(Debug, Error)]
pub enum CodecError {
    #[error("payload ends at byte {end} while reading {n} bytes at {at}")]
    Short { end: usize, n: usize, at: usize },
    /// A longer payload is another format.
    #[error("{count} unread bytes after offset {at}")]
    Unread { count: usize, at: usize },
    #[error("byte {byte} at offset {at} is not a boolean")]
    NotBool { byte: u8, at: usize },
    #[error("length {n} at offset {at} exceeds what the payload holds")]
    Length { n: u64, at: usize },
    #[error("string at offset {at} is not UTF-8: {err}")]
    Utf8 {
        at: usize,
        err: std::string::FromUtf8Error,
    },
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
    /// The length of `v`, then each value as `write` writes it.
    fn seq<T: Copy>(&mut self, v: &[T], write: fn(&mut Self, T)) {
        self.len(v.len());
        for &x in v {
            write(self, x);
        }
    }
    pub fn vec3s(&mut self, v: &[DVec3]) {
        self.seq(v, Self::vec3);
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.seq(v, Self::f64);
    }
    pub fn u32s(&mut self, v: &[u32]) {
        self.seq(v, Self::u32);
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
    fn take(&mut self, n: usize) -> Result<&'a [u8], CodecError> {
        if self.buf.len() - self.at < n {
            return Err(CodecError::Short {
                end: self.buf.len(),
                n,
                at: self.at,
            });
        }
        let s = &self.buf[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    /// Errors unless every byte was read (a longer payload is another format).
    pub fn finish(&self) -> Result<(), CodecError> {
        if self.at == self.buf.len() {
            Ok(())
        } else {
            Err(CodecError::Unread {
                count: self.buf.len() - self.at,
                at: self.at,
            })
        }
    }
    pub fn u8(&mut self) -> Result<u8, CodecError> {
        Ok(self.take(1)?[0])
    }
    pub fn bool(&mut self) -> Result<bool, CodecError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            byte => Err(CodecError::NotBool {
                byte,
                at: self.at - 1,
            }),
        }
    }
    pub fn u32(&mut self) -> Result<u32, CodecError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }
    pub fn u64(&mut self) -> Result<u64, CodecError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    pub fn f64(&mut self) -> Result<f64, CodecError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    pub fn opt_f64(&mut self) -> Result<Option<f64>, CodecError> {
        let some = self.bool()?;
        let v = self.f64()?;
        Ok(some.then_some(v))
    }
    pub fn vec3(&mut self) -> Result<DVec3, CodecError> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    /// A length, refused when the rest of the payload cannot hold `elem` bytes each.
    pub fn len(&mut self, elem: usize) -> Result<usize, CodecError> {
        let at = self.at;
        let n = self.u64()?;
        let room = (self.buf.len() - self.at) / elem.max(1);
        if n > room as u64 {
            return Err(CodecError::Length { n, at });
        }
        Ok(n as usize)
    }
    /// A length (checked against `elem` bytes per value), then that many values as
    /// `read` reads them.
    fn seq<T>(
        &mut self,
        elem: usize,
        read: fn(&mut Self) -> Result<T, CodecError>,
    ) -> Result<Vec<T>, CodecError> {
        let n = self.len(elem)?;
        (0..n).map(|_| read(self)).collect()
    }
    pub fn vec3s(&mut self) -> Result<Vec<DVec3>, CodecError> {
        self.seq(24, Self::vec3)
    }
    pub fn f64s(&mut self) -> Result<Vec<f64>, CodecError> {
        self.seq(8, Self::f64)
    }
    pub fn u32s(&mut self) -> Result<Vec<u32>, CodecError> {
        self.seq(4, Self::u32)
    }
    pub fn bools(&mut self) -> Result<Vec<bool>, CodecError> {
        self.seq(1, Self::bool)
    }
    pub fn bytes(&mut self) -> Result<Vec<u8>, CodecError> {
        let n = self.len(1)?;
        Ok(self.take(n)?.to_vec())
    }
    pub fn str(&mut self) -> Result<String, CodecError> {
        let at = self.at;
        String::from_utf8(self.bytes()?).map_err(|err| CodecError::Utf8 { at, err })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_exactly() {
        let mut e = Encoder::default();
        e.f64(0.1 + 0.2);
        e.opt_f64(None);
        e.vec3s(&[DVec3::new(1e-300, -0.0, f64::MAX)]);
        e.str("grain");
        let mut d = Decoder::new(&e.buf);
        assert_eq!(d.f64().unwrap().to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(d.opt_f64().unwrap(), None);
        let v = d.vec3s().unwrap();
        assert_eq!(v[0].y.to_bits(), (-0.0f64).to_bits());
        assert_eq!(d.str().unwrap(), "grain");
        d.finish().unwrap();
    }

    #[test]
    fn a_string_that_is_not_utf8_names_its_offset() {
        let mut e = Encoder::default();
        e.u32(7);
        e.bytes(&[b'a', 0xff]);
        let mut d = Decoder::new(&e.buf);
        d.u32().unwrap();
        let err = d.str().unwrap_err().to_string();
        assert!(err.contains("string at offset 4 is not UTF-8"), "{err}");
    }

    #[test]
    fn a_hostile_length_is_refused_not_allocated() {
        let mut e = Encoder::default();
        e.u64(u64::MAX / 2);
        let err = Decoder::new(&e.buf).vec3s().unwrap_err().to_string();
        assert!(err.contains("exceeds"), "{err}");
    }
}
