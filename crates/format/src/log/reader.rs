//! Reading a shard back: the scan of its records (`scan.rs`), then the impacts
//! assembled from the messages; one is complete when the counts its meta payload
//! announces have all arrived.

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::json;
use super::payload::{
    self, EventKind, EventPayload, MetaPayload, META_FORMAT, TOPIC_EVENTS, TOPIC_META,
    TOPIC_TRAJECTORIES, TOPIC_VIEWER,
};
use super::scan::{scan, RawMessage};
use super::{LogError, PayloadError};
use crate::record::{ImpactRecord, TrajectoryFrame};

/// One impact as read back from a shard: exactly what was given to
/// [`ShardWriter::write_impact`](super::ShardWriter::write_impact) (bit-exact floats),
/// plus the job meta given to the writer.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedImpact {
    pub record: ImpactRecord,
    pub frames: Vec<TrajectoryFrame>,
    /// Sampling interval of `frames`, in s.
    pub sample_interval: f64,
    /// The job meta as JSON, whole, for showing it; its fields are read typed, with
    /// [`crate::meta::JobMeta::from_log`].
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
                run_on: m.run_on,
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
