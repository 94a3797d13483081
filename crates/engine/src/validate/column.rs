//! A settled column of grains on the floor: each contact's overlap against the static
//! Hertz value for the weight above it, and the column at rest.

use super::{Case, Check, Size};
use crate::model::Params;
use crate::world::World;
use glam::DVec3;

/// A column of `n` grains on the floor, settled; returns the worst relative deviation
/// of any contact's overlap from the static Hertz value for the weight above it, and
/// the largest grain speed over `hold` seconds after settling (drag off).
pub fn resting_column(n: usize, hold: f64) -> (f64, f64) {
    let params = Params::default();
    let r = params.radius;
    let c = 0.5 * params.box_side;
    let pos: Vec<DVec3> = (0..n)
        .map(|k| DVec3::new(c, c, r + k as f64 * 2.0 * r))
        .collect();
    let mut w = World::new(params.clone(), pos, vec![DVec3::ZERO; n]).expect("valid");
    // Settle with a preparation drag until the column's kinetic energy is negligible.
    w.set_drag(200.0);
    let ke_stop = 1e-20;
    let mut steps = 0u64;
    while steps < 4_000_000 {
        w.run(2000);
        steps += 2000;
        if w.kinetic_energy() < ke_stop {
            break;
        }
    }
    w.set_drag(0.0);
    let weight = params.mass * params.gravity;
    let gg = params.grain_grain();
    let gw = params.grain_wall();
    let mut worst = 0.0_f64;
    for contact in w.contacts() {
        // Ids count up from the floor: a grain-grain contact carries the grains from
        // its upper grain up; the floor carries all n.
        let load = match contact.partner {
            Some(j) => (n - contact.grain.max(j)) as f64 * weight,
            None => n as f64 * weight,
        };
        let expected = match contact.partner {
            Some(_) => gg.static_overlap(load),
            None => gw.static_overlap(load),
        };
        worst = worst.max((contact.overlap - expected).abs() / expected);
    }
    let mut vmax = 0.0_f64;
    let hold_steps = (hold / params.dt) as u64;
    for _ in 0..hold_steps / 100 {
        w.run(100);
        vmax = vmax.max(w.max_speed());
    }
    (worst, vmax)
}

pub fn column_cases(size: Size) -> Vec<Case> {
    let hold = if size == Size::Full { 0.5 } else { 0.1 };
    let (worst, vmax) = resting_column(22, hold);
    vec![
        Case::new(
            "resting column of 22: worst overlap vs static Hertz",
            worst,
            0.0,
            0.01,
            Check::AtMost,
            "relative deviation",
        ),
        Case::new(
            format!("resting column of 22: max speed over {hold} s"),
            vmax,
            0.0,
            1e-5,
            Check::AtMost,
            "m/s",
        ),
    ]
}
