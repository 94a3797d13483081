//! An exact JSON reader for the log's own JSON payloads.
//!
//! Why this exists: `serde_json` writes every `f64` as its shortest round-trip decimal, but
//! without its `float_roundtrip` feature (off in this build) it *parses* decimals with a fast
//! method that is off by one ulp for about one value in ten (measured: 10.6 % of uniform
//! values in [-0.01, 0.36), the range of positions and times). The log promises
//! bit-exact times, positions and velocities, so the reader parses numbers with the standard
//! library's correctly rounded `str::parse::<f64>` and builds a [`serde_json::Value`] from
//! them; `serde_json::from_value` then hands those exact `f64`s to the record types. Strings
//! (with their escapes) are still decoded by `serde_json` itself.
//!
//! The grammar is the RFC 8259 one, restricted as `serde_json` restricts it: one value,
//! optional surrounding whitespace, no trailing characters.

use super::PayloadError;
use serde_json::{Map, Number, Value};

/// Deepest nesting accepted, as a guard against stack exhaustion on damaged input
/// (the log's payloads nest a handful of levels).
const MAX_DEPTH: usize = 128;

/// Parses one JSON document with exact numbers. The error says what is wrong and at which
/// byte of the payload.
pub(crate) fn parse(text: &[u8]) -> Result<Value, PayloadError> {
    let mut p = Parser { s: text, i: 0 };
    p.ws();
    let v = p.value(0)?;
    p.ws();
    if p.i != p.s.len() {
        return Err(p.err("trailing characters after the JSON value"));
    }
    Ok(v)
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn err(&self, what: &'static str) -> PayloadError {
        PayloadError::Json { what, at: self.i }
    }

    fn ws(&mut self) {
        while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.s.get(self.i) {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> Result<(), PayloadError> {
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            Ok(())
        } else {
            Err(PayloadError::Expected {
                c: c as char,
                at: self.i,
            })
        }
    }

    fn value(&mut self, depth: usize) -> Result<Value, PayloadError> {
        if depth > MAX_DEPTH {
            return Err(self.err("JSON nested too deeply"));
        }
        match self.s.get(self.i) {
            None => Err(self.err("unexpected end of JSON")),
            Some(b'{') => self.object(depth),
            Some(b'[') => self.array(depth),
            Some(b'"') => self.string().map(Value::String),
            Some(b't') => self.literal("true", Value::Bool(true)),
            Some(b'f') => self.literal("false", Value::Bool(false)),
            Some(b'n') => self.literal("null", Value::Null),
            Some(b'-' | b'0'..=b'9') => self.number(),
            Some(_) => Err(self.err("unexpected character")),
        }
    }

    fn literal(&mut self, word: &str, v: Value) -> Result<Value, PayloadError> {
        if self.s[self.i..].starts_with(word.as_bytes()) {
            self.i += word.len();
            Ok(v)
        } else {
            Err(self.err("invalid literal"))
        }
    }

    fn object(&mut self, depth: usize) -> Result<Value, PayloadError> {
        let mut map = Map::new();
        self.sequence(b'{', b'}', "expected ',' or '}' in object", |p| {
            let key = p.string()?;
            p.ws();
            p.eat(b':')?;
            p.ws();
            let v = p.value(depth + 1)?;
            map.insert(key, v);
            Ok(())
        })?;
        Ok(Value::Object(map))
    }

    fn array(&mut self, depth: usize) -> Result<Value, PayloadError> {
        let mut items = Vec::new();
        self.sequence(b'[', b']', "expected ',' or ']' in array", |p| {
            items.push(p.value(depth + 1)?);
            Ok(())
        })?;
        Ok(Value::Array(items))
    }

    /// Reads `open`, then items separated by commas (each read by `item`), then `close`;
    /// `expected` is the error when an item is followed by anything else.
    fn sequence(
        &mut self,
        open: u8,
        close: u8,
        expected: &'static str,
        mut item: impl FnMut(&mut Self) -> Result<(), PayloadError>,
    ) -> Result<(), PayloadError> {
        self.eat(open)?;
        self.ws();
        if self.s.get(self.i) == Some(&close) {
            self.i += 1;
            return Ok(());
        }
        loop {
            self.ws();
            item(self)?;
            self.ws();
            match self.s.get(self.i) {
                Some(b',') => self.i += 1,
                Some(&c) if c == close => {
                    self.i += 1;
                    return Ok(());
                }
                _ => return Err(self.err(expected)),
            }
        }
    }

    /// Finds the closing quote and lets `serde_json` decode the escapes of the token.
    fn string(&mut self) -> Result<String, PayloadError> {
        let start = self.i;
        self.eat(b'"')?;
        loop {
            match self.s.get(self.i) {
                None => return Err(self.err("unterminated string")),
                Some(b'"') => break,
                Some(b'\\') => self.i += 2,
                Some(_) => self.i += 1,
            }
        }
        self.i += 1;
        serde_json::from_slice::<String>(&self.s[start..self.i])
            .map_err(|err| PayloadError::BadString { at: start, err })
    }

    /// Integers stay integers (`u64`, else `i64`), as `serde_json` keeps them; anything with
    /// a fraction or an exponent (or out of integer range) becomes a correctly rounded `f64`.
    fn number(&mut self) -> Result<Value, PayloadError> {
        let start = self.i;
        while let Some(b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9') = self.s.get(self.i) {
            self.i += 1;
        }
        let tok = std::str::from_utf8(&self.s[start..self.i])
            .map_err(|_| PayloadError::NumberBytes { at: start })?;
        let bad = || PayloadError::BadNumber {
            token: tok.to_string(),
            at: start,
        };
        if !valid_number(tok) {
            return Err(bad());
        }
        let is_int = !tok.contains(['.', 'e', 'E']);
        if is_int {
            if let Ok(u) = tok.parse::<u64>() {
                return Ok(Value::Number(u.into()));
            }
            if let Ok(i) = tok.parse::<i64>() {
                return Ok(Value::Number(i.into()));
            }
        }
        let f: f64 = tok.parse().map_err(|_| bad())?;
        Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| PayloadError::OutOfRange {
                token: tok.to_string(),
                at: start,
            })
    }
}

/// The JSON number grammar: `-? (0 | [1-9][0-9]*) (. [0-9]+)? ([eE] [+-]? [0-9]+)?`.
/// Checked because Rust's float parser also accepts forms JSON does not (`1.`, `.5`, `+1`).
fn valid_number(t: &str) -> bool {
    let b = t.as_bytes();
    let mut i = 0;
    let digits = |i: &mut usize| {
        let s = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i > s
    };
    if b.get(i) == Some(&b'-') {
        i += 1;
    }
    match b.get(i) {
        Some(b'0') => i += 1,
        Some(b'1'..=b'9') => {
            digits(&mut i);
        }
        _ => return false,
    }
    if b.get(i) == Some(&b'.') {
        i += 1;
        if !digits(&mut i) {
            return false;
        }
    }
    if let Some(b'e' | b'E') = b.get(i) {
        i += 1;
        if let Some(b'+' | b'-') = b.get(i) {
            i += 1;
        }
        if !digits(&mut i) {
            return false;
        }
    }
    i == b.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (SplitMix64) so the test needs no extra crate.
    fn splitmix(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn floats_round_trip_bit_exact() {
        let mut s = 7u64;
        for _ in 0..200_000 {
            let f = f64::from_bits(splitmix(&mut s));
            if !f.is_finite() {
                continue;
            }
            let text = serde_json::to_string(&f).unwrap();
            let back = parse(text.as_bytes()).unwrap().as_f64().unwrap();
            assert_eq!(back.to_bits(), f.to_bits(), "{text}");
        }
        // Ordinary magnitudes, where the ulp errors of a fast parser show up.
        for _ in 0..200_000 {
            let f = (splitmix(&mut s) >> 11) as f64 / (1u64 << 53) as f64 * 0.37 - 0.01;
            let text = serde_json::to_string(&f).unwrap();
            let back = parse(text.as_bytes()).unwrap().as_f64().unwrap();
            assert_eq!(back.to_bits(), f.to_bits(), "{text}");
        }
    }

    #[test]
    fn same_values_as_serde_json_for_structure() {
        let doc = r#" {"a":[1,-2,18446744073709551615,-9223372036854775808,0.5,1e-300,true,null],
            "b\"\u00e9":{"c":"x\ny","d":[]},"e":{}} "#;
        assert_eq!(
            parse(doc.as_bytes()).unwrap(),
            serde_json::from_str::<Value>(doc).unwrap()
        );
    }

    #[test]
    fn rejects_what_json_rejects() {
        for bad in [
            "",
            "{",
            "[1,]",
            "{\"a\" 1}",
            "1.",
            ".5",
            "+1",
            "01",
            "1e",
            "tru",
            "\"abc",
            "1 2",
            "{\"a\":1,}",
            "-",
        ] {
            assert!(parse(bad.as_bytes()).is_err(), "accepted {bad:?}");
        }
    }
}
