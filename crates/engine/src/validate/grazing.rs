//! A fast grain grazing a row of fixed grains: no tunnelling, a bounded overlap and no
//! energy gain.

use super::{Case, Check};
use crate::model::Params;
use crate::world::World;
use glam::DVec3;

/// A grain at 40 m/s, 10 degrees below horizontal, grazing a row of fixed grains.
/// Returns (lowest centre height above the row's centres in r, KE after / before,
/// largest overlap in r).
pub fn grazing(damped: bool) -> (f64, f64, f64) {
    let params = Params {
        gravity: 0.0,
        ..Params::default()
    };
    let r = params.radius;
    let d = 2.0 * r;
    let z_row = 0.1;
    let n_row = 20;
    let x0 = 0.10;
    let mut pos: Vec<DVec3> = (0..n_row)
        .map(|k| DVec3::new(x0 + k as f64 * d, 0.175, z_row))
        .collect();
    let mut vel = vec![DVec3::ZERO; n_row];
    let theta = 10f64.to_radians();
    let v = 40.0;
    // Aim so first contact comes a few grains into the row.
    let x_hit = x0 + 4.0 * d;
    let rise = 2.0 * r + 0.002;
    pos.push(DVec3::new(x_hit - rise / theta.tan(), 0.175, z_row + rise));
    vel.push(DVec3::new(v * theta.cos(), 0.0, -v * theta.sin()));
    let ke0 = 0.5 * params.mass * v * v;
    let me = n_row;
    let mut w = World::new(params.clone(), pos, vel).expect("valid parameters");
    for k in 0..n_row {
        w.set_frozen(k, true);
    }
    w.set_damping(damped);
    let mut lowest = f64::INFINITY;
    let mut max_overlap = 0.0_f64;
    // Fly the length of the row and beyond.
    let steps = ((n_row as f64 * d + 0.06) / v / params.dt) as u64;
    for _ in 0..steps {
        w.step();
        let p = w.position(me);
        lowest = lowest.min(p.z - z_row);
        let k = (((p.x - x0) / d).round() as isize).clamp(0, n_row as isize - 1) as usize;
        for j in k.saturating_sub(1)..(k + 2).min(n_row) {
            max_overlap = max_overlap.max(2.0 * r - (p - w.position(j)).length());
        }
    }
    (lowest / r, w.kinetic_energy() / ke0, max_overlap / r)
}

pub fn grazing_cases() -> Vec<Case> {
    let (low_d, ke_d, ov_d) = grazing(true);
    let (low_u, ke_u, _) = grazing(false);
    vec![
        Case::new(
            "grazing 40 m/s 10 deg: lowest centre above row (damped)",
            low_d,
            0.0,
            0.0,
            Check::AtLeast,
            "r above the row's centres (< 0 would be tunnelling)",
        ),
        Case::new(
            "grazing 40 m/s 10 deg: largest overlap (damped)",
            ov_d,
            0.1,
            0.0,
            Check::AtMost,
            "r",
        ),
        Case::new(
            "grazing 40 m/s 10 deg: KE after/before (damped)",
            ke_d,
            1.0,
            0.0,
            Check::AtMost,
            "ratio, no energy gain",
        ),
        Case::new(
            "grazing 40 m/s 10 deg: lowest centre above row (undamped)",
            low_u,
            0.0,
            0.0,
            Check::AtLeast,
            "r",
        ),
        // Undamped, the ratio carries velocity Verlet's onset error of each contact
        // (~1e-5 to 1e-4 at 49 steps per contact, see `head_on_cases`), either sign.
        Case::new(
            "grazing 40 m/s 10 deg: KE after/before (undamped)",
            ke_u,
            1.0,
            2e-4,
            Check::AtMost,
            "ratio, no energy gain beyond the integrator's error",
        ),
    ]
}
