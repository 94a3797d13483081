//! Reading a shard back: a record-by-record scan that knows where every record starts, so
//! damage is reported at a byte offset and everything before it can be salvaged.
//!
//! The scan walks the file linearly (it needs no summary, so it also reads a `.partial`
//! left by a killed writer), checks every chunk's CRC, the data-section CRC and the
//! summary CRC, and commits a chunk's messages only when the whole chunk decoded. It
//! parses only the records it needs (see `layout.rs`) and steps over the others
//! (schemas, indexes, statistics, metadata), which those CRCs cover. Impacts
//! are then assembled from the messages; one is complete when the counts its meta payload
//! announces have all arrived.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mcap::read::parse_record;
use mcap::records::{op, ChunkHeader, DataEnd, Footer, MessageHeader, Record};
use serde_json::Value;

use super::json;
use super::layout;
use super::payload::{
    self, EventKind, EventPayload, MetaPayload, META_FORMAT, TOPIC_EVENTS, TOPIC_META,
    TOPIC_TRAJECTORIES, TOPIC_VIEWER,
};
use super::{LogError, PayloadError};
use crate::impact::record::{ImpactRecord, TrajectoryFrame};

/// One impact as read back from a shard: exactly what was given to
/// [`ShardWriter::write_impact`](super::ShardWriter::write_impact) (bit-exact floats),
/// plus the job meta given to the writer.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedImpact {
    pub record: ImpactRecord,
    pub frames: Vec<TrajectoryFrame>,
    /// Sampling interval of `frames`, in s.
    pub sample_interval: f64,
    pub job_meta: Value,
}

/// One message of a shard, for comparing two runs message by message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MessageDigest {
    pub topic: String,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// Reads every impact of a finished shard. Any damage, a missing footer (an unfinished
/// file) or an incomplete impact is an error naming the file and the byte offset.
pub fn read_shard(path: &Path) -> Result<Vec<LoggedImpact>, LogError> {
    let bytes = std::fs::read(path).map_err(|e| LogError::io(path, "read", e))?;
    let scan = scan(path, &bytes);
    if let Some(e) = scan.error {
        return Err(e);
    }
    let (impacts, err) = assemble(path, &scan.messages, true);
    match err {
        Some(e) => Err(e),
        None => Ok(impacts),
    }
}

/// Reads every complete impact that precedes the first damage, and the error describing
/// the damage (`None` for an intact, finished file). Works on the `.partial` file of a
/// killed writer, whose error is then the missing footer.
pub fn read_shard_salvage(path: &Path) -> (Vec<LoggedImpact>, Option<LogError>) {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return (Vec::new(), Some(LogError::io(path, "read", e))),
    };
    let scan = scan(path, &bytes);
    let (impacts, err) = assemble(path, &scan.messages, scan.error.is_none());
    (impacts, scan.error.or(err))
}

/// Every message of an intact, finished shard in file order (which is log-time order
/// within each impact): topic, log time and raw payload bytes.
pub fn messages(path: &Path) -> Result<Vec<MessageDigest>, LogError> {
    let bytes = std::fs::read(path).map_err(|e| LogError::io(path, "read", e))?;
    let scan = scan(path, &bytes);
    if let Some(e) = scan.error {
        return Err(e);
    }
    Ok(scan
        .messages
        .into_iter()
        .map(|m| MessageDigest {
            topic: m.topic,
            log_time: m.log_time,
            data: m.data,
        })
        .collect())
}

/// A message and the offset of the top-level record (chunk) it came from.
struct RawMessage {
    topic: String,
    log_time: u64,
    data: Vec<u8>,
    offset: u64,
}

struct Scan {
    /// Messages of every record that decoded whole, in file order.
    messages: Vec<RawMessage>,
    /// The first damage met, if any.
    error: Option<LogError>,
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

fn scan(path: &Path, b: &[u8]) -> Scan {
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

/// An impact whose messages are still arriving.
struct Building {
    meta: MetaPayload,
    offset: u64,
    events: Vec<EventPayload>,
    frames: Vec<TrajectoryFrame>,
    scenes: usize,
}

impl Building {
    fn expected_events(&self) -> usize {
        self.meta.ejections as usize + usize::from(self.meta.rebound)
    }

    fn complete(&self) -> bool {
        let n = self.meta.frame_times.len();
        self.events.len() == self.expected_events() && self.frames.len() == n && self.scenes == n
    }

    fn finish(self, path: &Path) -> Result<LoggedImpact, LogError> {
        let corrupt = |reason: String| LogError::Corrupt {
            path: path.to_path_buf(),
            offset: self.offset,
            reason,
        };
        let slot = self.meta.slot;
        let mut ejections = vec![None; self.meta.ejections as usize];
        let mut rebound = None;
        for e in &self.events {
            match e.kind {
                EventKind::Rebound if rebound.is_none() && self.meta.rebound => {
                    rebound = Some(e.crossing());
                }
                EventKind::Ejection => {
                    let cell = ejections.get_mut(e.index as usize).ok_or_else(|| {
                        corrupt(format!(
                            "slot {slot}: ejection index {} out of range",
                            e.index
                        ))
                    })?;
                    if cell.replace(e.crossing()).is_some() {
                        return Err(corrupt(format!(
                            "slot {slot}: ejection index {} appears twice",
                            e.index
                        )));
                    }
                }
                EventKind::Rebound => {
                    return Err(corrupt(format!("slot {slot}: unexpected rebound event")));
                }
            }
        }
        let ejections = ejections
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| corrupt(format!("slot {slot}: an ejection event is missing")))?;
        let m = self.meta;
        Ok(LoggedImpact {
            record: ImpactRecord {
                setup: m.setup,
                impact_time: m.impact_time,
                rebound,
                ejections,
                stop_rule: m.stop_rule,
                end_time: m.end_time,
                steps: m.steps,
                mean_active_grains: m.mean_active_grains,
                grains_left: m.grains_left,
            },
            frames: self.frames,
            sample_interval: m.sample_interval,
            job_meta: m.job,
        })
    }
}

/// Builds impacts from messages in file order. Returns the complete impacts and, if the
/// messages themselves are inconsistent, the error. An impact still incomplete at the end
/// is an error only when `expect_all` (the scan reached the footer intact); otherwise the
/// scan's own error already says where the file breaks.
fn assemble(
    path: &Path,
    msgs: &[RawMessage],
    expect_all: bool,
) -> (Vec<LoggedImpact>, Option<LogError>) {
    let mut impacts = Vec::new();
    let mut current: Option<Building> = None;
    for m in msgs {
        if let Err(e) = accept(path, m, &mut current, &mut impacts) {
            return (impacts, Some(e));
        }
    }
    let err = match current {
        Some(b) if expect_all => Some(LogError::Corrupt {
            path: path.to_path_buf(),
            offset: b.offset,
            reason: format!(
                "impact in slot {} is incomplete: {} of {} events, {} of {} frames, {} of {} scenes",
                b.meta.slot,
                b.events.len(),
                b.expected_events(),
                b.frames.len(),
                b.meta.frame_times.len(),
                b.scenes,
                b.meta.frame_times.len()
            ),
        }),
        _ => None,
    };
    (impacts, err)
}

fn parse_json<T: serde::de::DeserializeOwned>(data: &[u8]) -> Result<T, PayloadError> {
    let v = json::parse(data)?;
    serde_json::from_value(v).map_err(PayloadError::Shape)
}

/// The error for damage found in message `m` of the shard at `path`.
fn corrupt_at(path: &Path, m: &RawMessage, reason: String) -> LogError {
    LogError::Corrupt {
        path: PathBuf::from(path),
        offset: m.offset,
        reason,
    }
}

/// Takes message `m` into the impact being built, and moves that impact to `impacts` once
/// it is complete.
fn accept(
    path: &Path,
    m: &RawMessage,
    current: &mut Option<Building>,
    impacts: &mut Vec<LoggedImpact>,
) -> Result<(), LogError> {
    let topic = m.topic.as_str();
    if topic == TOPIC_META {
        if let Some(b) = current.as_ref() {
            return Err(corrupt_at(
                path,
                m,
                format!(
                    "impact in slot {} ended before all its messages arrived",
                    b.meta.slot
                ),
            ));
        }
        *current = Some(Building::start(path, m, impacts.len())?);
    } else if [TOPIC_EVENTS, TOPIC_TRAJECTORIES, TOPIC_VIEWER].contains(&topic) {
        let b = current
            .as_mut()
            .ok_or_else(|| corrupt_at(path, m, format!("{topic} message outside any impact")))?;
        if topic == TOPIC_EVENTS {
            b.add_event(path, m)?;
        } else if topic == TOPIC_TRAJECTORIES {
            b.add_frame(path, m)?;
        } else {
            b.add_scene(path, m)?;
        }
    }
    if current.as_ref().is_some_and(Building::complete) {
        if let Some(b) = current.take() {
            impacts.push(b.finish(path)?);
        }
    }
    Ok(())
}

impl Building {
    /// An impact opened by its meta message `m`, which must be of slot `slot`.
    fn start(path: &Path, m: &RawMessage, slot: usize) -> Result<Self, LogError> {
        let corrupt = |reason: String| corrupt_at(path, m, reason);
        let meta: MetaPayload =
            parse_json(&m.data).map_err(|e| corrupt(format!("bad {TOPIC_META} payload: {e}")))?;
        if meta.format != META_FORMAT {
            return Err(corrupt(format!(
                "meta format '{}' is not '{META_FORMAT}'",
                meta.format
            )));
        }
        if meta.slot as usize != slot {
            return Err(corrupt(format!(
                "meta of slot {} where slot {slot} was expected",
                meta.slot
            )));
        }
        Ok(Building {
            meta,
            offset: m.offset,
            events: Vec::new(),
            frames: Vec::new(),
            scenes: 0,
        })
    }

    fn add_event(&mut self, path: &Path, m: &RawMessage) -> Result<(), LogError> {
        let corrupt = |reason: String| corrupt_at(path, m, reason);
        let slot = self.meta.slot;
        let e: EventPayload =
            parse_json(&m.data).map_err(|e| corrupt(format!("bad {TOPIC_EVENTS} payload: {e}")))?;
        if e.slot != slot || self.events.len() >= self.expected_events() {
            return Err(corrupt(format!(
                "unexpected event (slot {}) in the impact of slot {slot}",
                e.slot
            )));
        }
        self.events.push(e);
        Ok(())
    }

    /// Adds a trajectory frame whose timestamps must match the frame time the meta announced.
    fn add_frame(&mut self, path: &Path, m: &RawMessage) -> Result<(), LogError> {
        let corrupt = |reason: String| corrupt_at(path, m, reason);
        let slot = self.meta.slot;
        let (ts, mut frame) = payload::decode_cloud(&m.data)
            .map_err(|e| corrupt(format!("bad {TOPIC_TRAJECTORIES} payload: {e}")))?;
        let i = self.frames.len();
        let time =
            *self.meta.frame_times.get(i).ok_or_else(|| {
                corrupt(format!("slot {slot}: more frames than the meta announces"))
            })?;
        let expect = payload::log_time(slot, time);
        if expect != Some(ts) || ts != m.log_time {
            return Err(corrupt(format!(
                "slot {slot} frame {i}: timestamp {ts} / log time {} do not match frame time {time}",
                m.log_time
            )));
        }
        frame.time = time;
        self.frames.push(frame);
        Ok(())
    }

    fn add_scene(&mut self, path: &Path, m: &RawMessage) -> Result<(), LogError> {
        let slot = self.meta.slot;
        payload::check_scene(&m.data)
            .map_err(|e| corrupt_at(path, m, format!("bad {TOPIC_VIEWER} payload: {e}")))?;
        if self.scenes >= self.meta.frame_times.len() {
            return Err(corrupt_at(
                path,
                m,
                format!("slot {slot}: more scenes than the meta announces"),
            ));
        }
        self.scenes += 1;
        Ok(())
    }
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
