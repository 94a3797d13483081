//! The record-by-record scan of a shard's bytes, which knows where every record starts,
//! so damage is reported at a byte offset and everything before it can be salvaged.
//!
//! The scan walks the file linearly (it needs no summary, so it also reads a `.partial`
//! left by a killed writer), checks every chunk's CRC, the data-section CRC and the
//! summary CRC, and commits a chunk's messages only when the whole chunk decoded. It
//! parses only the records it needs (see `layout.rs`) and steps over the others
//! (schemas, indexes, statistics, metadata), which those CRCs cover.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::Path;

use mcap::read::parse_record;
use mcap::records::{op, ChunkHeader, DataEnd, Footer, MessageHeader, Record};

use super::layout;
use super::LogError;

/// A message and the offset of the top-level record (chunk) it came from.
pub(super) struct RawMessage {
    pub(super) topic: String,
    pub(super) log_time: u64,
    pub(super) data: Vec<u8>,
    pub(super) offset: u64,
}

/// What a scan read of a shard: its messages, and where it broke off.
pub(super) struct Scan {
    /// Messages of every record that decoded whole, in file order.
    pub(super) messages: Vec<RawMessage>,
    /// The first damage met, if any.
    pub(super) error: Option<LogError>,
}

fn op_name(op: u8) -> &'static str {
    match op {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

pub(super) fn scan(path: &Path, b: &[u8]) -> Scan {
    let mut scanner = Scanner {
        path,
        b,
        topics: HashMap::new(),
        data_end: None,
        messages: Vec::new(),
    };
    let error = scanner.run().err();
    Scan {
        messages: scanner.messages,
        error,
    }
}

/// Bytes of a record's opcode and length prefix.
const RECORD_PREFIX: usize = 9;

/// Most uncompressed bytes a chunk may announce. The writer closes a chunk once it
/// passes mcap's default chunk size (1 MiB), so a chunk holds that and at most one
/// larger message, a frame of at most 76 bytes per logged grain: 256 MiB is a frame
/// of 3.5 million grains, and a damaged size field above it cannot make the reader
/// allocate gigabytes.
const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// One linear walk over the records of a shard's bytes.
struct Scanner<'a> {
    path: &'a Path,
    b: &'a [u8],
    /// Topic of every channel seen so far, by channel id.
    topics: HashMap<u16, String>,
    /// End of the data end record, where the summary section starts.
    data_end: Option<usize>,
    /// Messages of every record that decoded whole, in file order.
    messages: Vec<RawMessage>,
}

impl Scanner<'_> {
    fn corrupt(&self, offset: usize, reason: String) -> LogError {
        LogError::Corrupt {
            path: self.path.to_path_buf(),
            offset: offset as u64,
            reason,
        }
    }

    /// Walks from the opening magic to the footer, stopping at the first damage.
    fn run(&mut self) -> Result<(), LogError> {
        self.check_magic()?;
        let b = self.b;
        let mut pos = mcap::MAGIC.len();
        loop {
            let (opcode, end) = self.record_bounds(pos)?;
            if pos == mcap::MAGIC.len() && opcode != op::HEADER {
                return Err(self.corrupt(pos, "the first record is not a header".into()));
            }
            let record =
                parse(opcode, &b[pos + RECORD_PREFIX..end]).map_err(|e| self.corrupt(pos, e))?;
            match record {
                Some(Record::Channel(c)) => {
                    self.topics.insert(c.id, c.topic);
                }
                Some(Record::Message { header, data }) => {
                    let message = self.message(pos, &header, data, "message")?;
                    self.messages.push(message);
                }
                Some(Record::Chunk { header, data }) => self.chunk(pos, header, &data)?,
                Some(Record::DataEnd(d)) => self.data_end(pos, end, &d)?,
                Some(Record::Footer(f)) => return self.footer(pos, end, &f),
                _ => {}
            }
            pos = end;
        }
    }

    fn check_magic(&self) -> Result<(), LogError> {
        let (b, magic) = (self.b, mcap::MAGIC);
        if b.len() < magic.len() || &b[..magic.len()] != magic {
            let len = b.len();
            return Err(self.corrupt(0, format!("not an MCAP file (no magic; {len} bytes)")));
        }
        Ok(())
    }

    /// The opcode and end of the record that starts at `pos`, checked to lie in the file.
    fn record_bounds(&self, pos: usize) -> Result<(u8, usize), LogError> {
        let (b, len) = (self.b, self.b.len());
        if pos == len {
            return Err(self.corrupt(
                pos,
                "file ends without a footer: the writer did not finish (killed, or still writing)"
                    .into(),
            ));
        }
        if len - pos < RECORD_PREFIX {
            return Err(self.corrupt(
                pos,
                format!("record header cut off: the file ends at byte {len}"),
            ));
        }
        let opcode = b[pos];
        let mut l = [0u8; 8];
        l.copy_from_slice(&b[pos + 1..pos + RECORD_PREFIX]);
        let rlen = u64::from_le_bytes(l);
        let end = (pos as u64 + RECORD_PREFIX as u64).saturating_add(rlen);
        if end > len as u64 {
            return Err(self.corrupt(
                pos,
                format!(
                    "{} record of {rlen} bytes runs past the end of the file at byte {len} (truncated)",
                    op_name(opcode)
                ),
            ));
        }
        Ok((opcode, end as usize))
    }

    /// A message of the record at `pos` on a known channel; `what` names it in the error.
    fn message(
        &self,
        pos: usize,
        header: &MessageHeader,
        data: Cow<'_, [u8]>,
        what: &str,
    ) -> Result<RawMessage, LogError> {
        let topic = self
            .topics
            .get(&header.channel_id)
            .cloned()
            .ok_or_else(|| {
                self.corrupt(
                    pos,
                    format!("{what} on unknown channel {}", header.channel_id),
                )
            })?;
        Ok(RawMessage {
            topic,
            log_time: header.log_time,
            data: data.into_owned(),
            offset: pos as u64,
        })
    }

    /// Commits the chunk's messages only when the whole chunk decoded.
    fn chunk(&mut self, pos: usize, header: ChunkHeader, data: &[u8]) -> Result<(), LogError> {
        let records = self.decompress(pos, &header, data)?;
        let mut batch = Vec::new();
        let mut at = 0;
        while at < records.len() {
            let (opcode, end) = inner_record(&records, at).ok_or_else(|| {
                self.corrupt(
                    pos,
                    format!("bad chunk: the record at byte {at} of its records overruns them"),
                )
            })?;
            let record = parse(opcode, &records[at + RECORD_PREFIX..end])
                .map_err(|e| self.corrupt(pos, format!("bad chunk: {e}")))?;
            match record {
                Some(Record::Channel(c)) => {
                    self.topics.insert(c.id, c.topic);
                }
                Some(Record::Message { header, data }) => {
                    batch.push(self.message(pos, &header, data, "chunk holds a message")?);
                }
                _ => {}
            }
            at = end;
        }
        self.messages.append(&mut batch);
        Ok(())
    }

    /// The records of the chunk at `pos`, decompressed and checked against its CRC
    /// before any is parsed. Decompressed here, not by the mcap crate, whose chunk
    /// reader allocates the lengths that damaged records announce.
    fn decompress<'d>(
        &self,
        pos: usize,
        header: &ChunkHeader,
        data: &'d [u8],
    ) -> Result<Cow<'d, [u8]>, LogError> {
        let size = header.uncompressed_size;
        if size > MAX_CHUNK_BYTES {
            return Err(self.corrupt(
                pos,
                format!(
                    "chunk announces {size} uncompressed bytes, more than the {MAX_CHUNK_BYTES} a shard's chunk holds"
                ),
            ));
        }
        let records = match header.compression.as_str() {
            "" => Cow::Borrowed(data),
            "zstd" => Cow::Owned(
                zstd::bulk::decompress(data, size as usize)
                    .map_err(|e| self.corrupt(pos, format!("bad chunk: zstd: {e}")))?,
            ),
            other => {
                return Err(self.corrupt(pos, format!("chunk compressed with unknown `{other}`")))
            }
        };
        if records.len() as u64 != size {
            return Err(self.corrupt(
                pos,
                format!(
                    "chunk decompresses to {} bytes, its header says {size}",
                    records.len()
                ),
            ));
        }
        let crc = crc32fast::hash(&records);
        if header.uncompressed_crc != 0 && crc != header.uncompressed_crc {
            return Err(self.corrupt(
                pos,
                format!(
                    "chunk CRC {crc:08x} does not match the recorded {:08x}",
                    header.uncompressed_crc
                ),
            ));
        }
        Ok(records)
    }

    /// Checks the data-section CRC of the data end record at `pos`, which ends at `end`.
    fn data_end(&mut self, pos: usize, end: usize, d: &DataEnd) -> Result<(), LogError> {
        if d.data_section_crc != 0 {
            let crc = crc32fast::hash(&self.b[..pos]);
            if crc != d.data_section_crc {
                return Err(self.corrupt(
                    pos,
                    format!(
                        "data section CRC {crc:08x} does not match the recorded {:08x}",
                        d.data_section_crc
                    ),
                ));
            }
        }
        self.data_end = Some(end);
        Ok(())
    }

    /// Checks the summary CRC of the footer at `pos` and that the closing magic ends the file.
    fn footer(&self, pos: usize, end: usize, f: &Footer) -> Result<(), LogError> {
        let (b, magic, len) = (self.b, mcap::MAGIC, self.b.len());
        let summary_start = self
            .data_end
            .ok_or_else(|| self.corrupt(pos, "footer before the data end record".into()))?;
        if f.summary_crc != 0 {
            // The CRC runs from the end of the data section through the footer's
            // summary_offset_start field (opcode, length and two u64s).
            let crc = crc32fast::hash(&b[summary_start..pos + RECORD_PREFIX + 16]);
            if crc != f.summary_crc {
                return Err(self.corrupt(
                    summary_start,
                    format!(
                        "summary section CRC {crc:08x} does not match the recorded {:08x}",
                        f.summary_crc
                    ),
                ));
            }
        }
        if len - end != magic.len() || &b[end..] != magic {
            return Err(self.corrupt(
                end,
                format!(
                    "expected the closing magic and the end of the file after the footer; file is {len} bytes"
                ),
            ));
        }
        Ok(())
    }
}

/// The record of `opcode` with `body`, or `None` for a kind the scan steps over;
/// the error says what is wrong with it.
fn parse(opcode: u8, body: &[u8]) -> Result<Option<Record<'_>>, String> {
    let name = op_name(opcode);
    if !layout::parsed(opcode) {
        return Ok(None);
    }
    if !layout::lengths_fit(opcode, body) {
        return Err(format!("bad {name} record: a string runs past its end"));
    }
    parse_record(opcode, body)
        .map(Some)
        .map_err(|e| format!("bad {name} record: {e}"))
}

/// The opcode and end of the record at `at` of `b`, `None` when it overruns `b`.
fn inner_record(b: &[u8], at: usize) -> Option<(u8, usize)> {
    let prefix = b.get(at..at.checked_add(RECORD_PREFIX)?)?;
    let len = u64::from_le_bytes(prefix[1..].try_into().expect("8 bytes"));
    let end = u64::try_from(at + RECORD_PREFIX).ok()?.checked_add(len)?;
    (end <= b.len() as u64).then_some((prefix[0], end as usize))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appends a record: opcode, u64 length, body.
    fn record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
        out.push(opcode);
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(body);
    }

    #[test]
    fn a_chunk_announcing_a_terabyte_is_refused_before_anything_is_allocated() {
        let mut b = mcap::MAGIC.to_vec();
        // Header: empty profile and library.
        record(&mut b, op::HEADER, &[0; 8]);
        let mut chunk = Vec::new();
        // Start and end times, then the uncompressed size.
        for v in [0u64, 0, 1 << 40] {
            chunk.extend_from_slice(&v.to_le_bytes());
        }
        chunk.extend_from_slice(&0u32.to_le_bytes());
        chunk.extend_from_slice(&4u32.to_le_bytes());
        chunk.extend_from_slice(b"zstd");
        chunk.extend_from_slice(&0u64.to_le_bytes());
        let at = b.len() as u64;
        record(&mut b, op::CHUNK, &chunk);
        let err = scan(Path::new("x.mcap"), &b).error.expect("refused");
        assert_eq!(err.offset(), Some(at));
        assert!(err.to_string().contains("announces 1099511627776"), "{err}");
    }
}
