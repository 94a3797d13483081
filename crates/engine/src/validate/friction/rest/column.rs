//! A frictional column in a narrow tube: the box's side walls, a few grain diameters
//! apart, are the tube. Settled, the walls' friction carries part of the column's
//! weight (Janssen 1895): the floor bears less than the weight, and the floor's and the
//! walls' vertical forces together balance it (Newton: the grain-grain forces are
//! internal). Frictionless, the walls push only horizontally and the floor bears all.

use super::settle::{hold, settle, Rest};
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::World;
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The tube's grain: the paper's radius, mass and restitution with the softer k_n =
/// 1e7 (contact times ~6 times the paper's), stepped as `bed::settle::ramp_plan` steps that
/// stiffness, so that a column of hundreds of grains settles in seconds of CPU. The
/// statics asked here (force balance, the walls' share) hold for any stiffness.
pub fn soft_params(width: f64) -> Params {
    Params {
        k_n: 1.0e7,
        dt: 8.0e-6,
        box_side: width,
        wall_height: 10.0,
        ..Params::default()
    }
}

/// `n` grains at random places in a tube of the params' width, each one placed at the
/// lowest height above the last (in steps of r/10) where a random spot does not touch
/// the grains below: a loose column some 2-3 times as tall as it will settle.
pub fn loose_column(params: &Params, n: usize, seed: u64) -> Vec<DVec3> {
    let (r, w) = (params.radius, params.box_side);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<DVec3> = Vec::with_capacity(n);
    let mut z = r;
    while out.len() < n {
        let fits = |p: DVec3, out: &[DVec3]| {
            out.iter()
                .rev()
                .take(40)
                .all(|q| (p - *q).length() >= 2.2 * r)
        };
        let spot = (0..20)
            .map(|_| DVec3::new(rng.gen_range(r..w - r), rng.gen_range(r..w - r), z))
            .find(|&p| fits(p, &out));
        match spot {
            Some(p) => out.push(p),
            None => z += 0.1 * r,
        }
    }
    out
}

/// What a settled column bears.
#[derive(Clone, Copy, Debug)]
pub struct Column {
    /// Grains in the column.
    pub grains: usize,
    /// The column's height over the tube's width (top grain's centre + r).
    pub height_over_width: f64,
    /// The floor's vertical force over the column's weight.
    pub floor_share: f64,
    /// The four walls' vertical force over the column's weight.
    pub wall_share: f64,
    /// The walls' vertical force over mu times their normal force (<= 1: Coulomb).
    pub wall_mobilisation: f64,
    /// How still it stayed over a hold without drag.
    pub rest: Rest,
}

/// `n` grains dropped into a tube `width` wide, with friction `mu` (None: the paper's
/// frictionless model), settled (`settle`), then held `hold_time` seconds without drag.
pub fn column(width: f64, n: usize, mu: Option<f64>, hold_time: f64) -> Column {
    let params = soft_params(width);
    let start = loose_column(&params, n, 20);
    let mut w = World::new(params.clone(), start, vec![DVec3::ZERO; n]).expect("valid");
    w.set_friction(mu.map(FrictionModel::with_friction))
        .expect("valid friction");
    settle(&mut w);
    let rest = hold(&mut w, hold_time);
    let planes = w.plane_elastic_forces();
    let weight = n as f64 * params.mass * params.gravity;
    let walls = &planes[1..];
    let wall_z: f64 = walls.iter().map(|f| f.z).sum();
    // Walls 1 and 2 face x, 3 and 4 face y (`World::plane_elastic_forces`).
    let wall_normal = walls[0].x - walls[1].x + walls[2].y - walls[3].y;
    let top = (0..n).map(|i| w.position(i).z).fold(0.0, f64::max);
    Column {
        grains: n,
        height_over_width: (top + params.radius) / width,
        floor_share: planes[0].z / weight,
        wall_share: wall_z / weight,
        wall_mobilisation: wall_z / (mu.unwrap_or(0.0) * wall_normal),
        rest,
    }
}
