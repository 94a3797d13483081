//! Writing a shard: temporary name, one chunk per impact, atomic rename at the end.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use foxglove::messages::{PointCloud, SceneUpdate};
use foxglove::Encode;
use serde_json::{json, Value};

use super::payload::{
    self, EventKind, EventPayload, Footprint, MetaPayload, TimeMapping, METADATA_JOB,
    METADATA_TIME_MAPPING, META_FORMAT, TOPIC_EVENTS, TOPIC_META, TOPIC_TRAJECTORIES, TOPIC_VIEWER,
    WINDOW_NS,
};
use super::{read_shard_salvage, Container, LogError, LoggedImpact, PayloadError};
use crate::record::{ImpactRecord, TrajectoryFrame};
use crate::store;

/// The temporary name a shard is written under until [`ShardWriter::finish`]:
/// `<final>.partial`, in the same directory so the final rename is atomic.
pub fn partial_path(final_path: &Path) -> PathBuf {
    let mut name = final_path.as_os_str().to_os_string();
    name.push(".partial");
    PathBuf::from(name)
}

/// How a shard is written, beyond its data. Every field changes message payloads, so a
/// job must always write its shards with the same options.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShardOptions {
    /// Draw the container in the viewer channel and size the surface slab to its floor;
    /// without it the slab covers the logged grains' footprint.
    pub container: Option<Container>,
}

/// Channel ids of the four topics, in the order they are added.
struct Channels {
    meta: u16,
    events: u16,
    trajectories: u16,
    viewer: u16,
}

/// Writes one shard's MCAP file.
///
/// Created with [`ShardWriter::create`], fed impacts in shard order with
/// [`ShardWriter::write_impact`], and closed with [`ShardWriter::finish`], the only step that
/// puts a file under the final name. Dropping a writer without finishing it leaves only the
/// `.partial` file.
pub struct ShardWriter {
    final_path: PathBuf,
    partial: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    job_meta: Value,
    /// Registered with the first impact, so that every chunk holds messages: Foxglove's
    /// indexed reader refuses a chunk without message indexes, which is what a chunk of
    /// only schema and channel records (an up-front flush, or an empty shard) would be.
    channels: Option<Channels>,
    /// Next sequence number per channel (meta, events, trajectories, viewer).
    sequence: [u32; 4],
    /// One entry per impact written, for the `splash.time_mapping` record.
    slots: Vec<Value>,
    container: Option<Container>,
}

impl ShardWriter {
    /// Starts a shard that will end up at `final_path`, writing to
    /// [`partial_path`]`(final_path)` (an existing partial file is replaced). `job_meta`
    /// (job parameters, code version; nothing machine-dependent) goes into every meta
    /// payload and a `splash.job` Metadata record.
    pub fn create(final_path: &Path, job_meta: &Value) -> Result<ShardWriter, LogError> {
        Self::create_with(final_path, job_meta, &ShardOptions::default())
    }

    /// [`ShardWriter::create`] with options (what the viewer channel draws).
    pub fn create_with(
        final_path: &Path,
        job_meta: &Value,
        options: &ShardOptions,
    ) -> Result<ShardWriter, LogError> {
        Self::create_at(final_path, partial_path(final_path), job_meta, options)
    }

    /// [`ShardWriter::create_with`] writing to `partial` (a temporary while resuming).
    fn create_at(
        final_path: &Path,
        partial: PathBuf,
        job_meta: &Value,
        options: &ShardOptions,
    ) -> Result<ShardWriter, LogError> {
        if !job_meta.is_object() {
            return Err(LogError::Input {
                path: partial,
                reason: format!("job meta must be a JSON object, not {job_meta}"),
            });
        }
        let file = File::create(&partial).map_err(|e| LogError::io(&partial, "create", e))?;
        let mcap_err = |source| LogError::Mcap {
            path: partial.clone(),
            source,
        };
        // Single-threaded compression: a shard is one of many running in parallel, and
        // the crate's default of a zstd thread per core would oversubscribe the node.
        let mut mcap = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_err)?;
        let job_text = serde_json::to_string(job_meta).map_err(|e| LogError::Input {
            path: partial.clone(),
            reason: format!("job meta is not serialisable: {e}"),
        })?;
        mcap.write_metadata(&mcap::records::Metadata {
            name: METADATA_JOB.to_string(),
            metadata: BTreeMap::from([("job".to_string(), job_text)]),
        })
        .map_err(mcap_err)?;
        Ok(ShardWriter {
            final_path: final_path.to_path_buf(),
            partial,
            mcap,
            job_meta: job_meta.clone(),
            channels: None,
            sequence: [0; 4],
            slots: Vec::new(),
            container: options.container,
        })
    }

    /// Picks up a shard a killed writer left as `.partial`: recovers its complete impacts,
    /// rewrites them into a fresh `.partial` (byte-identical messages, since payloads depend
    /// only on the inputs) and returns the writer positioned after them, with what was
    /// recovered. The caller continues with impact `recovered.len()` of the shard. The
    /// rewrite goes to a temporary that replaces the partial file only when complete, so
    /// a kill during it loses nothing. With no partial file (or none complete) this is
    /// [`ShardWriter::create_with`]. Refuses a partial file written
    /// for other job meta. `options` must be those of the interrupted writer (they come
    /// from the same job), or the rewritten viewer messages would differ. Call it only
    /// while the final file does not exist: a finished shard needs no resuming.
    pub fn resume(
        final_path: &Path,
        job_meta: &Value,
        options: &ShardOptions,
    ) -> Result<(ShardWriter, Vec<LoggedImpact>), LogError> {
        let partial = partial_path(final_path);
        let recovered = if partial.exists() {
            read_shard_salvage(&partial).0
        } else {
            Vec::new()
        };
        if let Some(other) = recovered
            .iter()
            .find(|i| !crate::record::records_match(&i.job_meta, job_meta))
        {
            return Err(LogError::Input {
                path: partial,
                reason: format!(
                    "partial shard was written for other job meta ({}), not ({job_meta})",
                    other.job_meta
                ),
            });
        }
        if recovered.is_empty() {
            return Ok((
                ShardWriter::create_with(final_path, job_meta, options)?,
                recovered,
            ));
        }
        // Rewrite into a temporary and rename it over the old partial only once it holds
        // every recovered impact: a kill during the rewrite leaves the old one intact.
        let tmp = store::temp_path(&partial)
            .map_err(|e| LogError::io(&partial, "name a temporary file", e))?;
        let mut w = ShardWriter::create_at(final_path, tmp.clone(), job_meta, options)?;
        for i in &recovered {
            w.write_impact(&i.record, &i.frames, i.sample_interval)?;
        }
        File::open(&tmp)
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&tmp, &partial))
            .and_then(|()| store::sync_dir(&partial))
            .map_err(|e| LogError::io(&partial, "replace with its rewrite", e))?;
        // The open file follows the rename.
        w.partial = partial;
        Ok((w, recovered))
    }

    /// Number of impacts written so far (the slot the next one takes).
    pub fn impacts_written(&self) -> usize {
        self.slots.len()
    }

    /// The temporary file being written.
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Appends one impact in the next slot: its meta, its events, and for every frame a
    /// trajectory and a viewer message, all in log-time order, closed into a chunk of its
    /// own and flushed to the OS (not fsynced: [`finish`](Self::finish) does that).
    /// Refuses, before writing anything, an impact that cannot be logged faithfully:
    /// frames whose arrays differ in length, non-finite values in the JSON payloads
    /// (JSON has no NaN), or times outside `[0, 10 s)`.
    pub fn write_impact(
        &mut self,
        record: &ImpactRecord,
        frames: &[TrajectoryFrame],
        sample_interval: f64,
    ) -> Result<(), LogError> {
        let slot = u32::try_from(self.slots.len()).map_err(|_| self.input("too many impacts"))?;
        let msgs = self.impact_messages(slot, record, frames, sample_interval)?;
        let ch = match &self.channels {
            Some(ch) => ch,
            None => {
                let ch = add_channels(&mut self.mcap).map_err(|source| self.mcap_error(source))?;
                self.channels.insert(ch)
            }
        };
        let ids = [ch.meta, ch.events, ch.trajectories, ch.viewer];
        for (ch, log_time, data) in msgs {
            let header = mcap::records::MessageHeader {
                channel_id: ids[ch],
                sequence: self.sequence[ch],
                log_time,
                publish_time: log_time,
            };
            self.sequence[ch] = self.sequence[ch].wrapping_add(1);
            self.mcap
                .write_to_known_channel(&header, &data)
                .map_err(|source| self.mcap_error(source))?;
        }
        self.mcap
            .flush()
            .map_err(|source| self.mcap_error(source))?;
        let m = TimeMapping::for_slot(slot);
        self.slots.push(json!({
            "slot": slot,
            "bed": record.setup.bed,
            "speed": record.setup.speed,
            "angle_deg": record.setup.angle_deg,
            "impact_index": record.setup.impact_index,
            "seed": record.setup.seed,
            "window_start_ns": m.window_start_ns,
            "window_end_ns": m.window_end_ns,
        }));
        Ok(())
    }

    /// Finishes the file (summary, indexes, footer), fsyncs it, renames it onto the final
    /// name and fsyncs the directory, so the finished shard survives a crash right after.
    pub fn finish(mut self) -> Result<(), LogError> {
        let mapping = BTreeMap::from([
            ("window_ns".to_string(), WINDOW_NS.to_string()),
            ("rule".to_string(), payload::MAPPING_RULE.to_string()),
            (
                "slots".to_string(),
                Value::Array(std::mem::take(&mut self.slots)).to_string(),
            ),
        ]);
        self.mcap
            .write_metadata(&mcap::records::Metadata {
                name: METADATA_TIME_MAPPING.to_string(),
                metadata: mapping,
            })
            .map_err(|source| self.mcap_error(source))?;
        self.mcap
            .finish()
            .map_err(|source| self.mcap_error(source))?;
        let ShardWriter {
            final_path,
            partial,
            mcap,
            ..
        } = self;
        let file = mcap
            .into_inner()
            .into_inner()
            .map_err(|e| LogError::io(&partial, "flush", e.into_error()))?;
        file.sync_all()
            .map_err(|e| LogError::io(&partial, "fsync", e))?;
        drop(file);
        std::fs::rename(&partial, &final_path)
            .map_err(|e| LogError::io(&final_path, "rename onto final name", e))?;
        store::sync_dir(&final_path)
            .map_err(|e| LogError::io(store::parent_dir(&final_path), "fsync directory", e))
    }

    fn input(&self, reason: impl Into<String>) -> LogError {
        LogError::Input {
            path: self.partial.clone(),
            reason: reason.into(),
        }
    }

    fn mcap_error(&self, source: mcap::McapError) -> LogError {
        LogError::Mcap {
            path: self.partial.clone(),
            source,
        }
    }

    /// All messages of one impact as (channel index, log time, payload), sorted by log
    /// time; ties keep channel order (meta, events, trajectories, viewer), then input order.
    fn impact_messages(
        &self,
        slot: u32,
        record: &ImpactRecord,
        frames: &[TrajectoryFrame],
        sample_interval: f64,
    ) -> Result<Vec<(usize, u64, Vec<u8>)>, LogError> {
        self.check_frames(frames)?;
        let meta = self.meta_payload(slot, record, frames, sample_interval)?;
        check_finite_meta(&meta).map_err(|e| self.input(e.to_string()))?;
        let mut out: Vec<(usize, u64, Vec<u8>)> = Vec::with_capacity(2 + 2 * frames.len());
        out.push((
            0,
            self.log_time(slot, "launch", 0.0)?,
            self.json_bytes("meta", &meta)?,
        ));
        for e in &event_payloads(slot, record) {
            let finite =
                e.time.is_finite() && e.position.iter().chain(&e.velocity).all(|v| v.is_finite());
            if !finite {
                return Err(self.input(format!(
                    "{:?} of grain {} holds a non-finite time, position or velocity",
                    e.kind, e.grain
                )));
            }
            out.push((
                1,
                self.log_time(slot, "event time", e.time)?,
                self.json_bytes("event", e)?,
            ));
        }
        let footprint = Footprint::of(record, frames, self.container);
        for f in frames {
            let t = self.log_time(slot, "frame time", f.time)?;
            let cloud: PointCloud = payload::trajectory_cloud(f, t);
            out.push((2, t, self.proto_bytes(&cloud)?));
            let scene: SceneUpdate = payload::scene(record, slot, f, t, footprint, self.container);
            out.push((3, t, self.proto_bytes(&scene)?));
        }
        // Stable sort: equal log times keep the push order above.
        out.sort_by_key(|m| (m.1, m.0));
        Ok(out)
    }

    /// Every frame holds a position and a velocity per grain, and a spin per grain or
    /// none.
    fn check_frames(&self, frames: &[TrajectoryFrame]) -> Result<(), LogError> {
        for (i, f) in frames.iter().enumerate() {
            if !f.spins.is_empty() && f.spins.len() != f.grains.len() {
                return Err(self.input(format!(
                    "frame {i}: {} grains, {} spins",
                    f.grains.len(),
                    f.spins.len()
                )));
            }
            if f.positions.len() != f.grains.len() || f.velocities.len() != f.grains.len() {
                return Err(self.input(format!(
                    "frame {i}: {} grains, {} positions, {} velocities",
                    f.grains.len(),
                    f.positions.len(),
                    f.velocities.len()
                )));
            }
        }
        Ok(())
    }

    fn meta_payload(
        &self,
        slot: u32,
        record: &ImpactRecord,
        frames: &[TrajectoryFrame],
        sample_interval: f64,
    ) -> Result<MetaPayload, LogError> {
        Ok(MetaPayload {
            format: META_FORMAT.to_string(),
            slot,
            setup: record.setup.clone(),
            impact_time: record.impact_time,
            stop_rule: record.stop_rule,
            end_time: record.end_time,
            steps: record.steps,
            grains_left: record.grains_left,
            mean_active_grains: record.mean_active_grains,
            sample_interval,
            ejections: u32::try_from(record.ejections.len())
                .map_err(|_| self.input("too many ejections"))?,
            rebound: record.rebound.is_some(),
            frame_times: frames.iter().map(|f| f.time).collect(),
            time_mapping: TimeMapping::for_slot(slot),
            job: self.job_meta.clone(),
            run_on: record.run_on,
        })
    }

    /// The log time of `t` s after the launch of impact `slot`; `what` names `t` in the error.
    fn log_time(&self, slot: u32, what: &str, t: f64) -> Result<u64, LogError> {
        payload::log_time(slot, t).ok_or_else(|| {
            self.input(format!(
                "{what} = {t} s is outside the impact's log window [0, {} s)",
                WINDOW_NS / 1_000_000_000
            ))
        })
    }

    fn json_bytes(&self, what: &str, v: &impl serde::Serialize) -> Result<Vec<u8>, LogError> {
        serde_json::to_vec(v).map_err(|e| self.input(format!("{what}: {e}")))
    }

    fn proto_bytes<M: Encode>(&self, msg: &M) -> Result<Vec<u8>, LogError> {
        payload::encode(msg).map_err(|e| self.input(e.to_string()))
    }
}

/// The rebound (if any), then the ejections in order, as event payloads of impact `slot`.
fn event_payloads(slot: u32, record: &ImpactRecord) -> Vec<EventPayload> {
    let index = record.setup.impact_index;
    let mut events: Vec<EventPayload> = Vec::with_capacity(record.ejections.len() + 1);
    if let Some(r) = &record.rebound {
        events.push(EventPayload::new(EventKind::Rebound, slot, index, 0, r));
    }
    for (i, c) in record.ejections.iter().enumerate() {
        events.push(EventPayload::new(
            EventKind::Ejection,
            slot,
            index,
            i as u32,
            c,
        ));
    }
    events
}

/// The meta payload's floats must be finite: JSON has no NaN or infinities (serde_json
/// would write `null`, which does not read back as a number).
fn check_finite_meta(m: &MetaPayload) -> Result<(), PayloadError> {
    let s = &m.setup;
    let named: [(&'static str, f64); 10] = [
        ("speed", s.speed),
        ("angle_deg", s.angle_deg),
        ("z_b", s.z_b),
        ("z_th", s.z_th),
        ("surface", s.surface),
        ("capture_height", s.capture_height),
        ("t_c", s.t_c),
        ("end_time", m.end_time),
        ("mean_active_grains", m.mean_active_grains),
        ("sample_interval", m.sample_interval),
    ];
    let arrays = s
        .collision_point
        .iter()
        .chain(&s.start_position)
        .chain(&s.start_velocity)
        .chain(m.impact_time.iter())
        .chain(&m.frame_times);
    if let Some((name, v)) = named.iter().find(|(_, v)| !v.is_finite()) {
        return Err(PayloadError::NonFiniteMeta { name, value: *v });
    }
    if arrays.clone().any(|v| !v.is_finite()) {
        return Err(PayloadError::NonFiniteMetaArrays);
    }
    Ok(())
}

fn add_channels<W: Write + std::io::Seek>(
    mcap: &mut mcap::Writer<W>,
) -> Result<Channels, mcap::McapError> {
    let no_meta = BTreeMap::new();
    let json_channel = |mcap: &mut mcap::Writer<W>, topic: &str, schema: Value, name: &str| {
        let id = mcap.add_schema(name, "jsonschema", schema.to_string().as_bytes())?;
        mcap.add_channel(id, topic, "json", &no_meta)
    };
    let meta = json_channel(
        mcap,
        TOPIC_META,
        payload::meta_schema(),
        "splash.ImpactMeta",
    )?;
    let events = json_channel(
        mcap,
        TOPIC_EVENTS,
        payload::event_schema(),
        "splash.ImpactEvent",
    )?;
    // The well-known types always carry their schema; should one not, the channel is
    // still written, schemaless (id 0), rather than failing the shard.
    let proto_channel =
        |mcap: &mut mcap::Writer<W>, topic: &str, schema: Option<foxglove::Schema>| {
            let id = match schema {
                Some(s) => mcap.add_schema(&s.name, &s.encoding, &s.data)?,
                None => 0,
            };
            mcap.add_channel(id, topic, "protobuf", &no_meta)
        };
    let trajectories = proto_channel(mcap, TOPIC_TRAJECTORIES, PointCloud::get_schema())?;
    let viewer = proto_channel(mcap, TOPIC_VIEWER, SceneUpdate::get_schema())?;
    Ok(Channels {
        meta,
        events,
        trajectories,
        viewer,
    })
}
