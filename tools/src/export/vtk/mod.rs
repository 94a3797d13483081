//! `splash-tools export-vtk FILE.mcap --impact K --out DIR`: one impact's logged frames
//! as a ParaView time series, from the log alone.
//!
//! `DIR/<ensemble>_impact<K>.pvd` lists `DIR/<ensemble>_impact<K>/frame-NNNN.vtp` at each
//! frame's simulated time (s since launch); `DIR/<ensemble>_impact<K>_container.vtp` beside
//! it is the container, a file of its own so that a Glyph filter on the collection draws
//! grains only. Each frame holds the logged grains (those above the capture height) as vertices in
//! metres, with the point arrays
//!
//! | array | type | meaning |
//! |---|---|---|
//! | `radius` | Float64 | grain radius (m): Glyph's sphere scale |
//! | `velocity` | Float64 x 3 | velocity (m/s) |
//! | `speed` | Float64 | its magnitude (m/s) |
//! | `group` | Int32 | timing group 1-3 (G1-G3) of an ejected grain, in every frame (before its crossing too), 0 for a bed grain never ejected, -1 for the incident grain |
//! | `grain_id` | UInt32 | the grain's id in the bed (the incident grain is the last) |
//!
//! The container file outlines the roofless box `[0, side]^2 x [0, wall_height]` as 12 line
//! segments; it is left out for a bed read from a file (the log does not carry its box).
//! A grain whose position is not finite (it left the box) is left out of its frame.

mod xml;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use splash_format::log::Container;
use splash_format::record::{ImpactRecord, TrajectoryFrame};

use crate::read::job::{container, job_meta, Physics};
use crate::read::shard::read_one_impact;
use crate::ToolError;
pub use xml::{collection, polydata, Cells, CollectionEntry, DataArray, PolyData, Values};

/// What an export wrote.
#[derive(Clone, Debug)]
pub struct VtkOutput {
    /// The `.pvd` collection ParaView opens.
    pub collection: PathBuf,
    pub frames: usize,
    /// Grain points over all frames.
    pub points: usize,
    /// Grains left out of a frame for a position that is not finite.
    pub skipped: usize,
    /// The container's outline, when the log says its size.
    pub container: Option<PathBuf>,
    /// The damage met when salvaging.
    pub warning: Option<String>,
}

/// The `group` array's value for the incident grain.
pub const GROUP_INCIDENT: i32 = -1;
/// The `group` array's value for a logged bed grain that was never ejected.
pub const GROUP_NONE: i32 = 0;

/// Timing group (1-3) of every ejected grain of `record`, and the incident grain's -1.
fn group_of_grains(record: &ImpactRecord) -> HashMap<u32, i32> {
    let groups = splash_format::record::timing_groups(record);
    let mut map: HashMap<u32, i32> = record
        .ejections
        .iter()
        .zip(groups)
        .map(|(e, g)| (e.grain, g as i32 + 1))
        .collect();
    map.insert(record.setup.incident_grain, GROUP_INCIDENT);
    map
}

/// One frame as a piece, and how many of its grains were left out (non-finite position).
pub fn frame_piece(
    frame: &TrajectoryFrame,
    groups: &HashMap<u32, i32>,
    radius: f64,
) -> (PolyData, usize) {
    let kept: Vec<usize> = (0..frame.grains.len())
        .filter(|&i| frame.positions[i].iter().all(|x| x.is_finite()))
        .collect();
    let velocities: Vec<[f64; 3]> = kept.iter().map(|&i| frame.velocities[i]).collect();
    let speeds = velocities
        .iter()
        .map(|v| glam::DVec3::from(*v).length())
        .collect();
    let ids: Vec<u32> = kept.iter().map(|&i| frame.grains[i]).collect();
    let group = ids
        .iter()
        .map(|g| groups.get(g).copied().unwrap_or(GROUP_NONE))
        .collect();
    let piece = PolyData {
        points: kept.iter().map(|&i| frame.positions[i]).collect(),
        cells: Cells::Verts,
        point_data: vec![
            DataArray::scalars("radius", vec![radius; kept.len()]),
            DataArray::vectors("velocity", &velocities),
            DataArray::scalars("speed", speeds),
            DataArray {
                name: "group".into(),
                values: Values::Int32(group),
            },
            DataArray {
                name: "grain_id".into(),
                values: Values::UInt32(ids),
            },
        ],
        active_scalars: Some("group".into()),
        active_vectors: Some("velocity".into()),
    };
    (piece, frame.grains.len() - kept.len())
}

/// The box's 12 edges.
pub fn container_piece(c: Container) -> PolyData {
    let (s, h) = (c.side, c.wall_height);
    let points: Vec<[f64; 3]> = [0.0, h]
        .iter()
        .flat_map(|&z| [[0.0, 0.0, z], [s, 0.0, z], [s, s, z], [0.0, s, z]])
        .collect();
    let mut edges = Vec::new();
    for k in 0..4 {
        let next = (k + 1) % 4;
        edges.push([k, next]);
        edges.push([k + 4, next + 4]);
        edges.push([k, k + 4]);
    }
    PolyData {
        points,
        cells: Cells::Lines(edges),
        point_data: Vec::new(),
        active_scalars: None,
        active_vectors: None,
    }
}

/// The file stem of impact `record`: its ensemble id and index, `rp_v25_a40_impact7`.
pub fn stem(record: &ImpactRecord) -> String {
    let s = &record.setup;
    format!(
        "{}_v{}_a{}_impact{}",
        s.bed, s.speed, s.angle_deg, s.impact_index
    )
}

/// Every VTK file is written atomically, like the tools' other outputs: a viewer that
/// has an earlier export open never reads a half-written frame.
fn write(path: &Path, text: &str) -> Result<(), ToolError> {
    splash_format::store::write_atomic(path, text.as_bytes()).map_err(|e| ToolError::write(path, e))
}

/// What writing the frames gave: the collection's entries and the point counts.
struct Frames {
    entries: Vec<CollectionEntry>,
    points: usize,
    skipped: usize,
}

/// Writes every frame of `frames` as `folder/frame-NNNN.vtp`, named in the collection
/// as `stem/frame-NNNN.vtp`.
fn write_frames(
    folder: &Path,
    stem: &str,
    frames: &[TrajectoryFrame],
    groups: &HashMap<u32, i32>,
    radius: f64,
) -> Result<Frames, ToolError> {
    let mut out = Frames {
        entries: Vec::with_capacity(frames.len()),
        points: 0,
        skipped: 0,
    };
    for (i, frame) in frames.iter().enumerate() {
        let (piece, left_out) = frame_piece(frame, groups, radius);
        out.points += piece.points.len();
        out.skipped += left_out;
        let name = format!("frame-{i:04}.vtp");
        write(&folder.join(&name), &polydata(&piece))?;
        out.entries.push(CollectionEntry {
            time: frame.time,
            file: format!("{stem}/{name}"),
        });
    }
    Ok(out)
}

/// Writes impact `k` of the shard at `path` under `out` (created if missing); the
/// collection is written last, so it exists only once every frame does.
pub fn export_vtk(path: &Path, k: u32, salvage: bool, out: &Path) -> Result<VtkOutput, ToolError> {
    let (li, warning) = read_one_impact(path, k, salvage)?;
    let meta = job_meta(path, &li)?;
    let physics = Physics::of_log(path, &meta)?;
    let stem = stem(&li.record);
    let folder = out.join(&stem);
    std::fs::create_dir_all(&folder).map_err(|e| ToolError::write(&folder, e))?;
    let groups = group_of_grains(&li.record);
    let frames = write_frames(&folder, &stem, &li.frames, &groups, physics.radius_m)?;
    let container = match container(&meta.job, &li.record.setup.bed) {
        Some(c) => {
            let file = out.join(format!("{stem}_container.vtp"));
            write(&file, &polydata(&container_piece(c)))?;
            Some(file)
        }
        None => None,
    };
    let pvd = out.join(format!("{stem}.pvd"));
    write(&pvd, &collection(&frames.entries))?;
    Ok(VtkOutput {
        collection: pvd,
        frames: li.frames.len(),
        points: frames.points,
        skipped: frames.skipped,
        container,
        warning,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_carries_groups_and_leaves_out_grains_that_left() {
        let frame = TrajectoryFrame {
            time: 1e-3,
            grains: vec![4, 7, 9, 300],
            positions: vec![
                [0.01, 0.02, 0.03],
                [f64::NAN, 0.0, 0.0],
                [0.04, 0.05, 0.06],
                [0.07, 0.08, 0.09],
            ],
            velocities: vec![[3.0, 4.0, 0.0], [0.0; 3], [0.0, 0.0, 1.0], [1.0; 3]],
            spins: Vec::new(),
        };
        let groups = HashMap::from([(4, 2), (300, GROUP_INCIDENT)]);
        let (p, skipped) = frame_piece(&frame, &groups, 0.005);
        assert_eq!(skipped, 1);
        assert_eq!(p.points.len(), 3);
        let array = |name: &str| &p.point_data.iter().find(|a| a.name == name).unwrap().values;
        assert_eq!(
            array("group"),
            &Values::Int32(vec![2, GROUP_NONE, GROUP_INCIDENT])
        );
        assert_eq!(array("grain_id"), &Values::UInt32(vec![4, 9, 300]));
        match array("speed") {
            Values::Float64 { data, .. } => assert_eq!(data[0], 5.0),
            v => panic!("{v:?}"),
        }
    }

    #[test]
    fn the_container_is_twelve_edges_of_its_box() {
        let p = container_piece(Container {
            side: 0.1,
            wall_height: 0.35,
        });
        assert_eq!(p.points.len(), 8);
        let Cells::Lines(edges) = &p.cells else {
            panic!("lines")
        };
        assert_eq!(edges.len(), 12);
        for [a, b] in edges {
            let (pa, pb) = (p.points[*a], p.points[*b]);
            let differing = (0..3).filter(|&k| pa[k] != pb[k]).count();
            assert_eq!(differing, 1, "{pa:?} {pb:?}");
        }
    }
}
