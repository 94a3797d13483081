//! `/viewer/grains`: one `foxglove.SceneUpdate` per frame for viewers, the logged grains
//! as spheres over a slab at the bed's surface, inside the container's outline.

use foxglove::messages::{
    line_primitive, Color, CubePrimitive, KeyValuePair, LinePrimitive, Point3, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use foxglove::Decode;

use super::{identity_pose, timestamp, PayloadError, FRAME_ID};
use crate::record::{ImpactRecord, TrajectoryFrame};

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
