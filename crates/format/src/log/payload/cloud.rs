//! `/impact/trajectories`: a frame's grain states as a packed `foxglove.PointCloud`,
//! f64 positions, velocities (and spins, with the friction option) bit-exact, and its
//! decoding with a check of the layout.

use foxglove::messages::{
    packed_element_field::NumericType, PackedElementField, PointCloud, Vector3,
};
use foxglove::Decode;

use super::{identity_pose, timestamp, PayloadError, FRAME_ID};
use crate::record::TrajectoryFrame;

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

#[cfg(test)]
mod tests {
    use super::super::encode;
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
