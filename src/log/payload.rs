//! The message payloads of a shard: what each channel carries and how it is encoded.
//! The writer and the reader both go through this file, so the format is stated once.
//!
//! Every payload is a pure function of the impact's record, frames, sampling interval, slot
//! in the shard and the job meta: no clocks, no host names, no hash-map order (JSON objects
//! are `serde_json` maps, which are sorted).

use foxglove::messages::{
    line_primitive, packed_element_field::NumericType, Color, CubePrimitive, KeyValuePair,
    LinePrimitive, PackedElementField, Point3, PointCloud, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use foxglove::{Decode, Encode};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use super::PayloadError;
use crate::impact::record::{Crossing, ImpactRecord, ImpactSetup, StopRule, TrajectoryFrame};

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

/// Grain diameter drawn in the viewer, in m (the model's r = 0.5 cm).
const SPHERE_DIAMETER: f64 = 0.01;

/// Viewer positions are rounded to multiples of 2^-16 m (15 um, invisible next to a 1 cm
/// grain). A multiple of a power of two has a short mantissa whose low bytes are zero, so
/// zstd shrinks the scene channel to a fraction of its full-precision size; the exact
/// states are on `/impact/trajectories`.
fn viewer_round(x: f64) -> f64 {
    const Q: f64 = 65536.0;
    (x * Q).round() / Q
}

/// Byte layout of one point of `/impact/trajectories`: x, y, z, vx, vy, vz as f64, then the
/// grain id as u32, all little-endian, packed without padding.
pub(crate) const POINT_STRIDE: u32 = 6 * 8 + 4;
const POINT_FIELDS: [(&str, u32, NumericType); 7] = [
    ("x", 0, NumericType::Float64),
    ("y", 8, NumericType::Float64),
    ("z", 16, NumericType::Float64),
    ("vx", 24, NumericType::Float64),
    ("vy", 32, NumericType::Float64),
    ("vz", 40, NumericType::Float64),
    ("grain", 48, NumericType::Uint32),
];

/// The layout with the friction option's spins: x, y, z, vx, vy, vz, wx, wy, wz as
/// f64, then the grain id as u32 (a frictionless frame keeps [`POINT_FIELDS`]).
pub(crate) const SPIN_POINT_STRIDE: u32 = 9 * 8 + 4;
const SPIN_POINT_FIELDS: [(&str, u32, NumericType); 10] = [
    ("x", 0, NumericType::Float64),
    ("y", 8, NumericType::Float64),
    ("z", 16, NumericType::Float64),
    ("vx", 24, NumericType::Float64),
    ("vy", 32, NumericType::Float64),
    ("vz", 40, NumericType::Float64),
    ("wx", 48, NumericType::Float64),
    ("wy", 56, NumericType::Float64),
    ("wz", 64, NumericType::Float64),
    ("grain", 72, NumericType::Uint32),
];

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
                "description": "job parameters and code version given to the writer"}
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

/// `/impact/trajectories`: the frame's states as a packed point cloud.
/// A frame with spins takes the spin layout ([`SPIN_POINT_FIELDS`]).
pub(crate) fn trajectory_cloud(frame: &TrajectoryFrame, log_time: u64) -> PointCloud {
    let with_spins = !frame.spins.is_empty();
    let (stride, fields): (u32, &[(&str, u32, NumericType)]) = if with_spins {
        (SPIN_POINT_STRIDE, &SPIN_POINT_FIELDS)
    } else {
        (POINT_STRIDE, &POINT_FIELDS)
    };
    let mut data = Vec::with_capacity(frame.grains.len() * stride as usize);
    for (k, ((g, p), v)) in frame
        .grains
        .iter()
        .zip(&frame.positions)
        .zip(&frame.velocities)
        .enumerate()
    {
        for x in p.iter().chain(v) {
            data.extend_from_slice(&x.to_le_bytes());
        }
        if with_spins {
            for x in &frame.spins[k] {
                data.extend_from_slice(&x.to_le_bytes());
            }
        }
        data.extend_from_slice(&g.to_le_bytes());
    }
    PointCloud {
        timestamp: Some(timestamp(log_time)),
        frame_id: FRAME_ID.to_string(),
        pose: Some(identity_pose(Vector3::default())),
        point_stride: stride,
        fields: fields
            .iter()
            .map(|&(name, offset, ty)| PackedElementField {
                name: name.to_string(),
                offset,
                r#type: ty as i32,
            })
            .collect(),
        data: data.into(),
    }
}

/// Decodes an `/impact/trajectories` payload into grains, positions and velocities,
/// checking the layout is the one [`trajectory_cloud`] writes.
pub(crate) fn decode_cloud(payload: &[u8]) -> Result<(u64, TrajectoryFrame), PayloadError> {
    let pc = <PointCloud as Decode>::decode(payload).map_err(PayloadError::PointCloud)?;
    let layout_is = |stride: u32, fields: &[(&str, u32, NumericType)]| {
        pc.point_stride == stride
            && pc.fields.len() == fields.len()
            && pc
                .fields
                .iter()
                .zip(fields)
                .all(|(f, &(name, offset, ty))| {
                    f.name == name && f.offset == offset && f.r#type == ty as i32
                })
    };
    let with_spins = layout_is(SPIN_POINT_STRIDE, &SPIN_POINT_FIELDS);
    if !with_spins && !layout_is(POINT_STRIDE, &POINT_FIELDS) {
        return Err(PayloadError::CloudLayout);
    }
    let stride = pc.point_stride as usize;
    if pc.data.len() % stride != 0 {
        return Err(PayloadError::CloudSize {
            len: pc.data.len(),
            stride,
        });
    }
    let n = pc.data.len() / stride;
    let mut frame = TrajectoryFrame {
        time: 0.0,
        grains: Vec::with_capacity(n),
        positions: Vec::with_capacity(n),
        velocities: Vec::with_capacity(n),
        spins: Vec::new(),
    };
    let f = |b: &[u8], i: usize| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[8 * i..8 * i + 8]);
        f64::from_le_bytes(a)
    };
    for pt in pc.data.chunks_exact(stride) {
        frame.positions.push([f(pt, 0), f(pt, 1), f(pt, 2)]);
        frame.velocities.push([f(pt, 3), f(pt, 4), f(pt, 5)]);
        if with_spins {
            frame.spins.push([f(pt, 6), f(pt, 7), f(pt, 8)]);
        }
        let id_at = stride - 4;
        let mut g = [0u8; 4];
        g.copy_from_slice(&pt[id_at..stride]);
        frame.grains.push(u32::from_le_bytes(g));
    }
    let ts = pc.timestamp.map(|t| t.total_nanos()).unwrap_or(0);
    Ok((ts, frame))
}

/// The roofless box the bed sits in, `[0, side]^2 x [0, wall_height]` in metres (the
/// model's `box_side` and `wall_height`), drawn as an outline in the viewer channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Container {
    pub side: f64,
    pub wall_height: f64,
}

/// Extent of the bed-surface slab drawn under the grains: the horizontal bounding box of
/// everything the impact logs, widened by `margin`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Footprint {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Footprint {
    pub fn of(
        record: &ImpactRecord,
        frames: &[TrajectoryFrame],
        container: Option<Container>,
    ) -> Self {
        if let Some(c) = container {
            return Footprint {
                min: [0.0, 0.0],
                max: [c.side, c.side],
            };
        }
        let cp = record.setup.collision_point;
        let (mut min, mut max) = (cp, cp);
        for p in frames.iter().flat_map(|f| &f.positions) {
            for k in 0..2 {
                if p[k].is_finite() {
                    min[k] = min[k].min(p[k]);
                    max[k] = max[k].max(p[k]);
                }
            }
        }
        let margin = 0.03;
        Footprint {
            min: [min[0] - margin, min[1] - margin],
            max: [max[0] + margin, max[1] + margin],
        }
    }
}

/// A colour from its red, green, blue and alpha components in [0, 1].
const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

const SAND: Color = rgba(0.86, 0.71, 0.45, 1.0);
const INCIDENT: Color = rgba(0.90, 0.16, 0.10, 1.0);
const SURFACE: Color = rgba(0.45, 0.55, 0.65, 0.35);
const WALLS: Color = rgba(0.6, 0.6, 0.6, 1.0);

/// `/viewer/grains`: one scene per frame. Entity "grains" holds a sphere per logged grain
/// (the incident grain in red); entity "surface" is a thin translucent slab at the mean
/// surface height so the splash has a floor to rise from; entity "container" outlines the
/// box when the writer was told its size. Entity ids repeat every frame, so each update
/// replaces the previous one.
pub(crate) fn scene(
    record: &ImpactRecord,
    slot: u32,
    frame: &TrajectoryFrame,
    log_time: u64,
    footprint: Footprint,
    container: Option<Container>,
) -> SceneUpdate {
    let ts = Some(timestamp(log_time));
    let mut entities = vec![
        grains_entity(record, slot, frame, ts),
        surface_entity(record.setup.surface, footprint, ts),
    ];
    if let Some(c) = container {
        entities.push(container_entity(c, ts));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// An empty scene entity `id` in the log frame at timestamp `ts`.
fn scene_entity(id: &str, ts: Option<Timestamp>) -> SceneEntity {
    SceneEntity {
        timestamp: ts,
        frame_id: FRAME_ID.to_string(),
        id: id.to_string(),
        ..Default::default()
    }
}

fn key_value(key: &str, value: String) -> KeyValuePair {
    KeyValuePair {
        key: key.to_string(),
        value,
    }
}

/// Entity "grains": a sphere per logged grain, the incident grain in red, and the impact's
/// setup as metadata.
fn grains_entity(
    record: &ImpactRecord,
    slot: u32,
    frame: &TrajectoryFrame,
    ts: Option<Timestamp>,
) -> SceneEntity {
    let setup = &record.setup;
    let size = Some(Vector3 {
        x: SPHERE_DIAMETER,
        y: SPHERE_DIAMETER,
        z: SPHERE_DIAMETER,
    });
    let spheres = frame
        .grains
        .iter()
        .zip(&frame.positions)
        .map(|(&g, p)| SpherePrimitive {
            pose: Some(identity_pose(Vector3 {
                x: viewer_round(p[0]),
                y: viewer_round(p[1]),
                z: viewer_round(p[2]),
            })),
            size,
            color: Some(if g == setup.incident_grain {
                INCIDENT
            } else {
                SAND
            }),
        })
        .collect();
    let mut grains = scene_entity("grains", ts);
    grains.spheres = spheres;
    grains.metadata = vec![
        key_value("slot", slot.to_string()),
        key_value("bed", setup.bed.clone()),
        key_value("speed", setup.speed.to_string()),
        key_value("angle_deg", setup.angle_deg.to_string()),
        key_value("impact_index", setup.impact_index.to_string()),
        key_value("time", frame.time.to_string()),
    ];
    grains
}

/// Entity "surface": a thin slab over the footprint whose top is at height `surface`.
fn surface_entity(surface: f64, footprint: Footprint, ts: Option<Timestamp>) -> SceneEntity {
    let slab = 0.002;
    let mut entity = scene_entity("surface", ts);
    entity.cubes = vec![CubePrimitive {
        pose: Some(identity_pose(Vector3 {
            x: 0.5 * (footprint.min[0] + footprint.max[0]),
            y: 0.5 * (footprint.min[1] + footprint.max[1]),
            z: surface - 0.5 * slab,
        })),
        size: Some(Vector3 {
            x: footprint.max[0] - footprint.min[0],
            y: footprint.max[1] - footprint.min[1],
            z: slab,
        }),
        color: Some(SURFACE),
    }];
    entity
}

/// Entity "container": the box's edges as a line list.
fn container_entity(c: Container, ts: Option<Timestamp>) -> SceneEntity {
    let mut walls = scene_entity("container", ts);
    walls.lines = vec![LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: Some(identity_pose(Vector3::default())),
        thickness: 0.002,
        scale_invariant: false,
        points: container_edges(c.side, c.wall_height),
        color: Some(WALLS),
        colors: Vec::new(),
        indices: Vec::new(),
    }];
    walls
}

/// End points of the 12 edges of a box of square side `s` and height `h`: per corner, the
/// bottom and top edges to the next corner, then the vertical edge.
fn container_edges(s: f64, h: f64) -> Vec<Point3> {
    let point = |xy: [f64; 2], z: f64| Point3 {
        x: xy[0],
        y: xy[1],
        z,
    };
    let corners = [[0.0, 0.0], [s, 0.0], [s, s], [0.0, s]];
    let mut points = Vec::with_capacity(24);
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        for z in [0.0, h] {
            points.push(point(a, z));
            points.push(point(b, z));
        }
        points.push(point(a, 0.0));
        points.push(point(a, h));
    }
    points
}

/// Checks that a `/viewer/grains` payload decodes (the reader does not need its content).
pub(crate) fn check_scene(payload: &[u8]) -> Result<(), PayloadError> {
    <SceneUpdate as Decode>::decode(payload)
        .map(|_| ())
        .map_err(PayloadError::SceneUpdate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_round_trip_with_and_without_spins() {
        let mut frame = TrajectoryFrame {
            time: 0.0,
            grains: vec![3, 7],
            positions: vec![[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]],
            velocities: vec![[1.0, -2.0, 3.0], [-4.0, 5.0, -6.0]],
            spins: Vec::new(),
        };
        for spins in [Vec::new(), vec![[10.0, 20.0, 30.0], [-1.5, 2.5, -3.5]]] {
            frame.spins = spins;
            let bytes = encode(&trajectory_cloud(&frame, 42)).unwrap();
            let (ts, back) = decode_cloud(&bytes).unwrap();
            assert_eq!(ts, 42);
            assert_eq!(back, frame);
        }
    }
}
