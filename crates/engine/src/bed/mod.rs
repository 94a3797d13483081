//! Beds: the RP pour (`pour`) and the FCC lattice (`fcc`), both settled by `settle`
//! with checkpoints (`prep`); the surface height; bed files (`file`, `lammps`).

mod fcc;
pub mod file;
pub mod lammps;
mod pour;
mod prep;
mod settle;
#[cfg(test)]
pub(crate) mod test_support;

pub use fcc::{build_fcc, build_fcc_with, fcc_positions, turn_quarters, FccOptions};
pub use pour::{check_pour_state, pour_rp, pour_rp_with, random_positions, PourOptions};
pub use prep::{PrepControl, PrepError, PrepHook, PrepOutcome, PrepPoint, BED_PREP_STATE};
pub use settle::{
    Prepared, SettleError, SettleReport, StageReport, RMS_SPEED_STOP, SETTLE_CHECK_EVERY,
};

use crate::model::Params;
use crate::world::FrictionState;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// How a bed was built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BedKind {
    /// Random packing: poured from random non-overlapping positions and settled.
    Rp,
    /// Close-packed (FCC) layers relaxed under gravity.
    Fcc,
    /// Read from another code's file (for example a LAMMPS data file).
    Imported,
}

/// A prepared bed: the model it was settled with and every grain's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Bed {
    pub kind: BedKind,
    /// The parameters the bed was settled with (box size, radius, mass, stiffness).
    pub params: Params,
    /// Seed of the random pour (0 for lattices and imports).
    pub seed: u64,
    pub positions: Vec<DVec3>,
    pub velocities: Vec<DVec3>,
    /// Free-form provenance: how it was built, how settling stopped.
    pub notes: String,
    /// The spins and tangential springs of a bed settled with the friction option
    /// (None: the paper's frictionless model), so that it is loaded as it was held.
    pub friction: Option<FrictionState>,
}

/// Mean surface height (m): the mean, over square columns of side d whose centres
/// satisfy `inside(x, y)`, of the top (z + r) of each column's highest grain; empty
/// columns are skipped. Columns are aligned on the box origin. This is the one
/// definition of "surface height" the project uses (impact threshold z_th included).
pub fn surface_height(
    positions: &[DVec3],
    r: f64,
    side: f64,
    inside: impl Fn(f64, f64) -> bool,
) -> f64 {
    let d = 2.0 * r;
    let nc = (side / d).ceil() as usize;
    let mut top = vec![f64::NEG_INFINITY; nc * nc];
    for p in positions {
        if p.x < 0.0 || p.y < 0.0 || p.x >= side || p.y >= side {
            continue;
        }
        let (cx, cy) = ((p.x / d) as usize, (p.y / d) as usize);
        let t = &mut top[cy * nc + cx];
        *t = t.max(p.z + r);
    }
    let (mut sum, mut count) = (0.0, 0usize);
    for cy in 0..nc {
        for cx in 0..nc {
            let (x, y) = ((cx as f64 + 0.5) * d, (cy as f64 + 0.5) * d);
            let t = top[cy * nc + cx];
            if inside(x, y) && t.is_finite() {
                sum += t;
                count += 1;
            }
        }
    }
    if count == 0 {
        0.0
    } else {
        sum / count as f64
    }
}

/// Figures of a bed for the `bed` command.
#[derive(Clone, Debug, Serialize)]
pub struct BedStats {
    pub grains: usize,
    /// Volume fraction in the interior: 2 d from the walls and floor, 2 d below the
    /// mean surface, by counting grain centres.
    pub volume_fraction: f64,
    /// Mean surface height over the floor, 2 d from the walls, in grain diameters.
    pub surface_height_d: f64,
    pub max_speed: f64,
}

impl Bed {
    pub fn stats(&self) -> BedStats {
        let p = &self.params;
        let (r, d, side) = (p.radius, p.diameter(), p.box_side);
        let margin = 2.0 * d;
        let surface = surface_height(&self.positions, r, side, |x, y| {
            x > margin && x < side - margin && y > margin && y < side - margin
        });
        // Beds shallower than 6 d: shrink the vertical margin so the region stays
        // positive (the figure is then rough: few centres, layered by the floor).
        let margin_z = if surface > 6.0 * d {
            margin
        } else {
            0.25 * surface
        };
        let (z0, z1) = (margin_z, surface - margin_z);
        let inside = |q: &DVec3| {
            q.x > margin
                && q.x < side - margin
                && q.y > margin
                && q.y < side - margin
                && q.z > z0
                && q.z < z1
        };
        let count = self.positions.iter().filter(|q| inside(q)).count();
        let region = (side - 2.0 * margin).powi(2) * (z1 - z0);
        let grain_volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        BedStats {
            grains: self.positions.len(),
            volume_fraction: if region > 0.0 {
                count as f64 * grain_volume / region
            } else {
                f64::NAN
            },
            surface_height_d: surface / d,
            max_speed: self
                .velocities
                .iter()
                .map(|v| v.length())
                .fold(0.0, f64::max),
        }
    }
}
