//! Which MCAP records the shard scan parses, and the check that a record's string
//! lengths fit in it before the mcap crate parses it: the crate reserves a string's
//! announced length before reading it, so an unchecked damaged length asks for up to
//! 4 GiB.

use mcap::records::op;

/// A field of a record's fixed layout, up to its last string.
enum Field {
    /// So many bytes of integers.
    Fixed(usize),
    /// A u32 byte length, then the bytes.
    Str,
    /// A u32 byte length, then strings in pairs.
    Map,
}

/// The records the scan reads; it steps over all others by their length.
pub(super) fn parsed(opcode: u8) -> bool {
    matches!(
        opcode,
        op::HEADER | op::CHANNEL | op::MESSAGE | op::CHUNK | op::DATA_END | op::FOOTER
    )
}

/// The fields of `opcode`'s record up to its last string (none for records without).
fn layout(opcode: u8) -> &'static [Field] {
    use Field::{Fixed, Map, Str};
    match opcode {
        // Profile, library.
        op::HEADER => &[Str, Str],
        // Id, schema id, topic, message encoding, metadata.
        op::CHANNEL => &[Fixed(4), Str, Str, Map],
        // Start and end times, uncompressed size and CRC, compression.
        op::CHUNK => &[Fixed(28), Str],
        _ => &[],
    }
}

/// The end of the string whose length is at `at`, if it ends by `end`.
fn string_end(body: &[u8], at: usize, end: usize) -> Option<usize> {
    let len = body.get(at..at.checked_add(4)?)?;
    let len = u32::from_le_bytes(len.try_into().expect("4 bytes")) as usize;
    let stop = (at + 4).checked_add(len)?;
    (stop <= end).then_some(stop)
}

/// Whether every length of the strings in the body of an `opcode` record fits in the
/// body (each within its map, for a map's strings).
pub(super) fn lengths_fit(opcode: u8, body: &[u8]) -> bool {
    let mut at = 0;
    for field in layout(opcode) {
        let next = match field {
            Field::Fixed(n) => Some(at + n).filter(|&e| e <= body.len()),
            Field::Str => string_end(body, at, body.len()),
            Field::Map => string_end(body, at, body.len()).filter(|&end| {
                let mut k = at + 4;
                while k < end {
                    match string_end(body, k, end) {
                        Some(e) => k = e,
                        None => return false,
                    }
                }
                true
            }),
        };
        match next {
            Some(e) => at = e,
            None => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_string_longer_than_its_record_is_caught() {
        // A channel: id, schema id, topic "t", encoding "json", empty metadata.
        let mut body = vec![1, 0, 0, 0];
        for s in [&b"t"[..], b"json"] {
            body.extend_from_slice(&(s.len() as u32).to_le_bytes());
            body.extend_from_slice(s);
        }
        body.extend_from_slice(&0u32.to_le_bytes());
        assert!(lengths_fit(op::CHANNEL, &body));
        let mut long_topic = body.clone();
        long_topic[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(!lengths_fit(op::CHANNEL, &long_topic));
        // A map of one key whose length runs past the map.
        let mut long_key = body.clone();
        let map_at = long_key.len() - 4;
        long_key[map_at..].copy_from_slice(&4u32.to_le_bytes());
        long_key.extend_from_slice(&5u32.to_le_bytes());
        assert!(!lengths_fit(op::CHANNEL, &long_key));
        assert!(!lengths_fit(op::HEADER, &[1, 0]));
        assert!(lengths_fit(op::MESSAGE, &[]));
    }
}
