//! The FCC bed: close-packed layers in ABC stacking, optionally turned about the
//! vertical, relaxed under gravity with the real model (paper, Sect. 2.3).

use glam::DVec3;

use super::prep::{prepare, PrepControl, PrepError, PrepOutcome, Recipe};
use super::settle::{
    friction_note, normal_note, with_friction, Prepared, SettleError, Stage, RMS_SPEED_STOP,
};
use super::BedKind;
use std::fmt;

use crate::model::contact::NormalModel;
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::World;

/// Options of the FCC lattice bed.
#[derive(Clone)]
pub struct FccOptions {
    pub layers: usize,
    /// Quarter turns of the lattice about the vertical axis through the box centre,
    /// counter-clockwise seen from above (0 to 3; see [`turn_quarters`]).
    pub quarter_turns: u32,
    /// The model to settle with (its `box_side` is the container's).
    pub params: Params,
    pub rms_speed_stop: f64,
    pub hold_time: f64,
    /// The friction option to relax with (None: the paper's frictionless model).
    pub friction: Option<FrictionModel>,
    /// The normal law the bed is relaxed and held with.
    pub normal: NormalModel,
}

/// The derived form, with `normal` only when it is not the paper's (see
/// `PourOptions`'s: the debug form is a saved preparation's identity).
impl fmt::Debug for FccOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("FccOptions");
        d.field("layers", &self.layers)
            .field("quarter_turns", &self.quarter_turns)
            .field("params", &self.params)
            .field("rms_speed_stop", &self.rms_speed_stop)
            .field("hold_time", &self.hold_time)
            .field("friction", &self.friction);
        if !self.normal.is_paper() {
            d.field("normal", &self.normal);
        }
        d.finish()
    }
}

impl Default for FccOptions {
    fn default() -> Self {
        FccOptions {
            layers: 24,
            quarter_turns: 0,
            params: Params::default(),
            rms_speed_stop: RMS_SPEED_STOP,
            hold_time: 2e-3,
            friction: None,
            normal: NormalModel::HertzTsuji,
        }
    }
}

/// Close-packed layers (ABC stacking, (111) planes horizontal) filling the box floor:
/// rows along x at spacing d, rows d sqrt(3)/2 apart, layers d sqrt(2/3) apart.
pub fn fcc_positions(layers: usize, side: f64, r: f64) -> Vec<DVec3> {
    let d = 2.0 * r;
    let row = d * 3f64.sqrt() / 2.0;
    // Rounding slack so a grain exactly touching the far wall is kept.
    let last = side - r + 1e-9 * d;
    let layer = d * (2.0f64 / 3.0).sqrt();
    let mut out = Vec::new();
    for l in 0..layers {
        // A, B, C layers shift by (d/2, row/3) each.
        let shift = (l % 3) as f64;
        let (sx, sy) = (shift * d / 2.0, shift * row / 3.0);
        let z = r + l as f64 * layer;
        let mut j = 0;
        loop {
            let y = r + sy + j as f64 * row;
            if y > last {
                break;
            }
            let x0 = r + (sx + if j % 2 == 1 { d / 2.0 } else { 0.0 }) % d;
            let mut i = 0;
            loop {
                let x = x0 + i as f64 * d;
                if x > last {
                    break;
                }
                out.push(DVec3::new(x, y, z));
                i += 1;
            }
            j += 1;
        }
    }
    out
}

/// `positions` turned `quarter_turns` times by 90 degrees about the vertical axis
/// through the centre of a square box of side `side`, counter-clockwise seen from above:
/// (x, y) -> (side - y, x) per turn. A quarter turn maps the box onto itself, so a
/// turned lattice is the same bed with its close-packed rows and its ABC stacking
/// shift (along +y unturned, [`fcc_positions`]) pointing another way.
pub fn turn_quarters(positions: &mut [DVec3], quarter_turns: u32, side: f64) {
    for p in positions.iter_mut() {
        for _ in 0..quarter_turns % 4 {
            *p = DVec3::new(side - p.y, p.x, p.z);
        }
    }
}

/// FCC bed: lattice positions relaxed under gravity with the real model (paper,
/// Sect. 2.3). The lattice starts at contact, so no stiffness ramp is needed.
pub fn build_fcc(opts: &FccOptions) -> Result<Prepared, SettleError> {
    match build_fcc_with(opts, &mut PrepControl::default()) {
        Ok(PrepOutcome::Done(r)) => r,
        _ => unreachable!("an unhooked preparation neither stops nor resumes"),
    }
}

/// [`build_fcc`] with checkpoints (see [`pour_rp_with`](super::pour_rp_with)).
pub fn build_fcc_with(opts: &FccOptions, ctl: &mut PrepControl) -> Result<PrepOutcome, PrepError> {
    let real = opts.params.clone();
    let dt = 1.0e-6_f64.max(real.dt);
    // The lattice starts at contact: it relaxes under its own law from the start.
    let plan = [Stage {
        dt,
        ..Stage::last(&real, opts.rms_speed_stop)
    }
    .under(opts.normal, &real)];
    let fresh = || {
        let mut pos = fcc_positions(opts.layers, real.box_side, real.radius);
        turn_quarters(&mut pos, opts.quarter_turns, real.box_side);
        let n = pos.len();
        let world = World::new(Params { dt, ..real.clone() }, pos, vec![DVec3::ZERO; n]);
        with_friction(world, opts.friction)
    };
    let recipe = Recipe {
        kind: BedKind::Fcc,
        seed: 0,
        real: &real,
        rms_stop: opts.rms_speed_stop,
        hold_time: opts.hold_time,
        notes: format!(
            "FCC, {} close-packed layers, ABC stacking{}{}{}",
            opts.layers,
            turn_note(opts.quarter_turns),
            friction_note(opts.friction),
            normal_note(opts.normal)
        ),
    };
    prepare(&format!("{opts:?}"), &plan, fresh, ctl, recipe)
}

/// The notes' mention of a turned lattice (nothing unturned).
fn turn_note(quarter_turns: u32) -> String {
    match quarter_turns % 4 {
        0 => String::new(),
        q => format!(", turned {} deg about z", 90 * q),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fcc_lattice_counts_and_spacing() {
        let pos = fcc_positions(3, 0.05, 0.005);
        // A: rows of 5,4,5,4,5; B (shifted d/2, row/3): 4,5,4,5,4; C: 5,4,5,4.
        assert_eq!(pos.len(), 23 + 22 + 18);
        assert!(pos
            .iter()
            .all(|p| p.x >= 0.005 && p.x <= 0.045 && p.y <= 0.045));
        let min = (0..pos.len())
            .flat_map(|i| (0..i).map(move |j| (i, j)))
            .map(|(i, j)| (pos[i] - pos[j]).length())
            .fold(f64::INFINITY, f64::min);
        // Touching: nearest neighbours at d up to rounding (1e-12 relative).
        assert!((min - 0.01).abs() < 1e-14, "{min}");
    }

    #[test]
    fn a_quarter_turn_keeps_the_lattice_in_the_box_and_turns_its_stacking_shift() {
        let (side, r) = (0.05, 0.005);
        let plain = fcc_positions(2, side, r);
        let mut turned = plain.clone();
        turn_quarters(&mut turned, 1, side);
        assert!(turned
            .iter()
            .all(|p| p.x >= r - 1e-15 && p.x <= side - r + 1e-9 && p.y >= r - 1e-15));
        // Layer B's first grain sits (d/2, row/3) from layer A's unturned (along +x, +y);
        // turned a quarter it is (-row/3, d/2) away: the shift's y part now points to -x.
        let first_of =
            |pos: &[DVec3], z: f64| *pos.iter().find(|p| (p.z - z).abs() < 1e-12).unwrap();
        let layer = 2.0 * r * (2.0f64 / 3.0).sqrt();
        let shift = |pos: &[DVec3]| first_of(pos, r + layer) - first_of(pos, r);
        let (d, row) = (2.0 * r, 2.0 * r * 3f64.sqrt() / 2.0);
        assert!((shift(&plain) - DVec3::new(d / 2.0, row / 3.0, layer)).length() < 1e-15);
        assert!((shift(&turned) - DVec3::new(-row / 3.0, d / 2.0, layer)).length() < 1e-15);
        // Four turns are the identity up to rounding (side - (side - x)).
        let mut round = plain.clone();
        turn_quarters(&mut round, 4, side);
        assert_eq!(round, plain, "4 % 4 = 0 turns");
    }
}
