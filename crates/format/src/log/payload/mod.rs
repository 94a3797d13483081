//! The message payloads of a shard: what each channel carries and how it is encoded.
//! The writer and the reader both go through this module, so the format is stated once:
//! here the topics, the log-time windows and the JSON payloads (`/impact/meta`,
//! `/impact/events`) with their schemas; the f64 point clouds of `/impact/trajectories`
//! in `cloud.rs`; the viewer's scenes of `/viewer/grains` in `scene.rs`.
//!
//! Every payload is a pure function of the impact's record, frames, sampling interval, slot
//! in the shard and the job meta: no clocks, no host names, no hash-map order (JSON objects
//! are `serde_json` maps, which are sorted).

mod cloud;
mod scene;

pub(crate) use cloud::{decode_cloud, trajectory_cloud};
pub use scene::Container;
pub(crate) use scene::{check_scene, scene, Footprint};

use foxglove::messages::{Pose, Quaternion, Timestamp, Vector3};
use foxglove::Encode;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::PayloadError;
use crate::record::{Crossing, ImpactSetup, ReachWatch, StopRule};

/// Length of each impact's window of log time: impact `slot` of a shard plays in
/// `[slot * WINDOW_NS, (slot + 1) * WINDOW_NS)`. Ten seconds is far longer than any impact
/// (the time cap is well under that), so windows never overlap, and a round number keeps the
/// mapping readable in a viewer's clock ("impact 3 starts at 30 s").
pub const WINDOW_NS: u64 = 10_000_000_000;

/// Topic of the per-impact metadata (JSON).
pub const TOPIC_META: &str = "/impact/meta";
/// Topic of ejection and rebound events (JSON).
pub const TOPIC_EVENTS: &str = "/impact/events";
/// Topic of the logged grains' f64 states (`foxglove.PointCloud`, protobuf).
pub const TOPIC_TRAJECTORIES: &str = "/impact/trajectories";
/// Topic of the 3D scene for viewers (`foxglove.SceneUpdate`, protobuf).
pub const TOPIC_VIEWER: &str = "/viewer/grains";

/// Name of the MCAP Metadata record holding the log-time mapping of every slot.
pub const METADATA_TIME_MAPPING: &str = "splash.time_mapping";
/// Name of the MCAP Metadata record holding the job meta given to the writer.
pub const METADATA_JOB: &str = "splash.job";

/// Version tag in every meta payload; bump it when a payload changes shape.
pub(crate) const META_FORMAT: &str = "splash.impact_meta/1";

/// Frame id of every spatial message: the container's frame (origin at a floor corner,
/// z up), the only frame there is.
pub(crate) const FRAME_ID: &str = "bed";

/// Log time of simulated time `t` (s since launch) in the window of `slot`, or `None` when
/// `t` is negative, not finite or past the window.
pub(crate) fn log_time(slot: u32, t: f64) -> Option<u64> {
    let ns = (t * 1e9).round();
    if !(ns >= 0.0 && ns < WINDOW_NS as f64) {
        return None;
    }
    Some(u64::from(slot) * WINDOW_NS + ns as u64)
}

/// Where an impact sits in log time; stored in its meta payload and, for all slots, in the
/// `splash.time_mapping` Metadata record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct TimeMapping {
    pub window_ns: u64,
    pub window_start_ns: u64,
    pub window_end_ns: u64,
    pub rule: String,
}

pub(crate) const MAPPING_RULE: &str =
    "log_time_ns = window_start_ns + round(t * 1e9), t = simulated seconds since launch";

impl TimeMapping {
    pub fn for_slot(slot: u32) -> Self {
        let start = u64::from(slot) * WINDOW_NS;
        TimeMapping {
            window_ns: WINDOW_NS,
            window_start_ns: start,
            window_end_ns: start + WINDOW_NS,
            rule: MAPPING_RULE.to_string(),
        }
    }
}

/// `/impact/meta`: one per impact, at its window's start. It carries everything of the
/// record except the crossings (those are the events), the exact frame times (a frame's
/// log time is rounded to the nanosecond), and the counts that tell a reader when the
/// impact is complete.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MetaPayload {
    pub format: String,
    /// Position of the impact in the shard (selects its window).
    pub slot: u32,
    pub setup: ImpactSetup,
    pub impact_time: Option<f64>,
    pub stop_rule: StopRule,
    pub end_time: f64,
    pub steps: u64,
    pub grains_left: u32,
    pub mean_active_grains: f64,
    /// Sampling interval of the trajectory frames, in s.
    pub sample_interval: f64,
    /// Number of `/impact/events` messages of kind "ejection".
    pub ejections: u32,
    /// Whether one `/impact/events` message of kind "rebound" follows.
    pub rebound: bool,
    /// Exact simulated time of each frame; one `/impact/trajectories` and one
    /// `/viewer/grains` message per entry.
    pub frame_times: Vec<f64>,
    pub time_mapping: TimeMapping,
    /// The job meta given to the writer (job parameters, code version).
    pub job: Value,
    /// When the reach rule would have acted, in an impact run on past it (absent in
    /// every other impact, and in logs written before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_on: Option<ReachWatch>,
}

/// Kind of an `/impact/events` message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum EventKind {
    Ejection,
    Rebound,
}

/// `/impact/events`: one per ejection and per rebound, at the crossing's log time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EventPayload {
    pub kind: EventKind,
    pub slot: u32,
    /// The impact's index inside its ensemble (`ImpactSetup::impact_index`).
    pub impact_index: u32,
    /// Position in the record's ejection list (0 for the rebound), so the reader restores
    /// the record's order even where two crossings round to the same nanosecond.
    pub index: u32,
    pub grain: u32,
    pub time: f64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
}

impl EventPayload {
    pub fn new(kind: EventKind, slot: u32, impact_index: u32, index: u32, c: &Crossing) -> Self {
        EventPayload {
            kind,
            slot,
            impact_index,
            index,
            grain: c.grain,
            time: c.time,
            position: c.position,
            velocity: c.velocity,
        }
    }

    pub fn crossing(&self) -> Crossing {
        Crossing {
            grain: self.grain,
            time: self.time,
            position: self.position,
            velocity: self.velocity,
        }
    }
}

/// JSON Schema of `/impact/meta`, embedded so generic readers can show and check it.
/// Every property has exactly one `"type"`: Foxglove's schema reader rejects type lists
/// (`["number", "null"]`), type-less properties and objects without `properties`.
pub(crate) fn meta_schema() -> Value {
    let num = json!({"type": "number"});
    let vec3 = json!({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3});
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "splash.ImpactMeta",
        "description": "One impact of a shard: set-up, outcome, sampling and log-time window. Times in s since the incident grain's launch, lengths in m, speeds in m/s.",
        "type": "object",
        "required": ["format", "slot", "setup", "impact_time", "stop_rule", "end_time", "steps",
            "grains_left", "mean_active_grains", "sample_interval", "ejections", "rebound",
            "frame_times", "time_mapping", "job"],
        "properties": {
            "format": {"type": "string", "const": META_FORMAT},
            "slot": {"type": "integer", "minimum": 0, "description": "position in the shard"},
            "setup": {
                "type": "object",
                "properties": {
                    "bed": {"type": "string"},
                    "speed": num, "angle_deg": num,
                    "impact_index": {"type": "integer"},
                    "seed": {"type": "integer"},
                    "collision_point": {"type": "array", "items": num, "minItems": 2, "maxItems": 2},
                    "z_b": num, "z_th": num, "surface": num, "capture_height": num, "t_c": num,
                    "start_position": vec3, "start_velocity": vec3,
                    "incident_grain": {"type": "integer"}
                }
            },
            "impact_time": {"type": "number", "description": "first contact; null if the grain never touched"},
            "stop_rule": {"type": "string", "enum": ["settled", "time_cap"]},
            "end_time": num,
            "steps": {"type": "integer"},
            "grains_left": {"type": "integer"},
            "mean_active_grains": num,
            "sample_interval": num,
            "ejections": {"type": "integer", "description": "number of ejection events"},
            "rebound": {"type": "boolean", "description": "whether a rebound event follows"},
            "frame_times": {"type": "array", "items": num,
                "description": "exact time of each trajectory frame"},
            "time_mapping": {
                "type": "object",
                "properties": {
                    "window_ns": {"type": "integer"},
                    "window_start_ns": {"type": "integer"},
                    "window_end_ns": {"type": "integer"},
                    "rule": {"type": "string"}
                }
            },
            "job": {"type": "object", "properties": {},
                "description": "job parameters and code version given to the writer"},
            "run_on": {"type": "object",
                "properties": {
                    "bed_quiet_s": {"type": "number", "description": "null if never"},
                    "spent_s": {"type": "number", "description": "null if never"}
                },
                "description": "only in an impact run on past its stop rule: when the reach rule first found the bed quiet and the impact spent"}
        }
    })
}

/// JSON Schema of `/impact/events`.
pub(crate) fn event_schema() -> Value {
    let vec3 = json!({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3});
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "splash.ImpactEvent",
        "description": "A grain centre rising through z_th: an ejected bed grain or the rebounding incident grain, interpolated inside the step.",
        "type": "object",
        "required": ["kind", "slot", "impact_index", "index", "grain", "time", "position", "velocity"],
        "properties": {
            "kind": {"type": "string", "enum": ["ejection", "rebound"]},
            "slot": {"type": "integer"},
            "impact_index": {"type": "integer"},
            "index": {"type": "integer", "description": "position in the impact's ejection list"},
            "grain": {"type": "integer"},
            "time": {"type": "number", "description": "s since launch"},
            "position": vec3,
            "velocity": vec3
        }
    })
}

fn timestamp(log_time: u64) -> Timestamp {
    // Log times stay below u32::MAX seconds for any shard of fewer than ~4e8 impacts.
    Timestamp::new(
        (log_time / 1_000_000_000) as u32,
        (log_time % 1_000_000_000) as u32,
    )
}

fn identity_pose(position: Vector3) -> Pose {
    Pose {
        position: Some(position),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// Protobuf bytes of a well-known Foxglove message. Encoding into a `Vec` cannot run out
/// of space, so the error arm only guards against a future change of the crate.
pub(crate) fn encode<M: Encode>(msg: &M) -> Result<Vec<u8>, PayloadError> {
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
    msg.encode(&mut buf)
        .map_err(|e| PayloadError::Encode(e.to_string()))?;
    Ok(buf)
}
