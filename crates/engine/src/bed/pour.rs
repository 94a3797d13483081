//! The random-packed (RP) bed: grains poured from random non-overlapping positions and
//! settled under a stiffness ramp (paper, Sect. 2.3).

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::prep::{check_point, decode_prep, prepare, PrepControl, PrepError, PrepOutcome, Recipe};
use super::settle::{
    friction_note, normal_note, ramp_plan, with_friction, Prepared, SettleError, Stage,
    RMS_SPEED_STOP,
};
use super::BedKind;
use std::fmt;

use crate::model::contact::NormalModel;
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::World;

/// Options of the random-packed pour.
#[derive(Clone)]
pub struct PourOptions {
    pub grains: usize,
    /// The model to settle with (its `box_side` is the container's).
    pub params: Params,
    pub seed: u64,
    /// Packing fraction of the random non-overlapping start (random sequential
    /// addition jams near 0.38; 0.30 fills quickly).
    pub start_fraction: f64,
    /// Settled when the rms grain speed is below this (m/s).
    pub rms_speed_stop: f64,
    /// Seconds of undamped real-model motion after settling, to report the creep.
    pub hold_time: f64,
    /// The friction option to pour with (None: the paper's frictionless model).
    pub friction: Option<FrictionModel>,
    /// The normal law the bed is held with (settled last under it).
    pub normal: NormalModel,
}

/// The derived form, with `normal` only when it is not the paper's: the debug form is
/// the identity a saved preparation is checked against, and a paper pour's must stay
/// the one its saved states carry.
impl fmt::Debug for PourOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("PourOptions");
        d.field("grains", &self.grains)
            .field("params", &self.params)
            .field("seed", &self.seed)
            .field("start_fraction", &self.start_fraction)
            .field("rms_speed_stop", &self.rms_speed_stop)
            .field("hold_time", &self.hold_time)
            .field("friction", &self.friction);
        if !self.normal.is_paper() {
            d.field("normal", &self.normal);
        }
        d.finish()
    }
}

impl Default for PourOptions {
    fn default() -> Self {
        PourOptions {
            grains: 32_768,
            params: Params::default(),
            seed: 1,
            start_fraction: 0.30,
            rms_speed_stop: RMS_SPEED_STOP,
            hold_time: 2e-3,
            friction: None,
            normal: NormalModel::HertzTsuji,
        }
    }
}

/// Random non-overlapping positions in the box at packing fraction `fraction`
/// (random sequential addition on a cell grid).
pub fn random_positions(n: usize, side: f64, r: f64, fraction: f64, seed: u64) -> Vec<DVec3> {
    let volume = n as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let height = volume / (fraction * side * side) + 2.0 * r;
    let d = 2.0 * r;
    let nc = (side / d).floor() as usize;
    let nz = (height / d).ceil() as usize + 1;
    let edge = side / nc as f64;
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); nc * nc * nz];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<DVec3> = Vec::with_capacity(n);
    let cell = |p: DVec3| {
        let cx = ((p.x / edge) as usize).min(nc - 1);
        let cy = ((p.y / edge) as usize).min(nc - 1);
        let cz = (((p.z - r) / edge) as usize).min(nz - 1);
        (cx, cy, cz)
    };
    while out.len() < n {
        let p = DVec3::new(
            rng.gen_range(r..side - r),
            rng.gen_range(r..side - r),
            rng.gen_range(r..height),
        );
        let (cx, cy, cz) = cell(p);
        let mut free = true;
        'search: for z in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
            for y in cy.saturating_sub(1)..=(cy + 1).min(nc - 1) {
                for x in cx.saturating_sub(1)..=(cx + 1).min(nc - 1) {
                    for &j in &cells[(z * nc + y) * nc + x] {
                        if (out[j as usize] - p).length_squared() < d * d {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if free {
            cells[(cz * nc + cy) * nc + cx].push(out.len() as u32);
            out.push(p);
        }
    }
    out
}

/// Reads a state saved by [`pour_rp_with`] as it would resume it (the bed it is of,
/// the stage it stands at, the world), without running on.
pub fn check_pour_state(opts: &PourOptions, payload: &[u8]) -> Result<(), PrepError> {
    let (point, _, _) = decode_prep(&format!("{opts:?}"), payload)?;
    check_point(&point, pour_plan(opts).len())
}

/// The stages of a pour: the stiffness ramp under the paper's law, and then, for a bed
/// of another normal law, its last stage again under that law (the packing's overlaps
/// are the law's, so the impact does not start by releasing them).
fn pour_plan(opts: &PourOptions) -> Vec<Stage> {
    let mut plan = ramp_plan(&opts.params, opts.rms_speed_stop, true);
    if !opts.normal.is_paper() {
        let last = *plan.last().expect("a ramp has a last stage");
        plan.push(last.under(opts.normal, &opts.params));
    }
    plan
}

/// RP bed: grains at random non-overlapping positions fall under gravity and settle
/// (paper, Sect. 2.3).
pub fn pour_rp(opts: &PourOptions) -> Result<Prepared, SettleError> {
    match pour_rp_with(opts, &mut PrepControl::default()) {
        Ok(PrepOutcome::Done(r)) => r,
        _ => unreachable!("an unhooked preparation neither stops nor resumes"),
    }
}

/// [`pour_rp`] with checkpoints: continues from `ctl.resume` and stops when its hook
/// says so. A saved state of other options is an error.
pub fn pour_rp_with(opts: &PourOptions, ctl: &mut PrepControl) -> Result<PrepOutcome, PrepError> {
    let real = opts.params.clone();
    let plan = pour_plan(opts);
    let fresh = || {
        let pos = random_positions(
            opts.grains,
            real.box_side,
            real.radius,
            opts.start_fraction,
            opts.seed,
        );
        let first = Params {
            k_n: plan[0].k_n,
            restitution: plan[0].restitution,
            dt: plan[0].dt,
            ..real.clone()
        };
        let n = pos.len();
        with_friction(World::new(first, pos, vec![DVec3::ZERO; n]), opts.friction)
    };
    let recipe = Recipe {
        kind: BedKind::Rp,
        seed: opts.seed,
        real: &real,
        rms_stop: opts.rms_speed_stop,
        hold_time: opts.hold_time,
        notes: format!(
            "RP pour of {} grains, seed {}, start fraction {}{}{}",
            opts.grains,
            opts.seed,
            opts.start_fraction,
            friction_note(opts.friction),
            normal_note(opts.normal)
        ),
    };
    prepare(&format!("{opts:?}"), &plan, fresh, ctl, recipe)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bed::SETTLE_CHECK_EVERY;
    use crate::bed::{test_support, Bed};
    use crate::model::contact::NormalModel;

    #[test]
    fn random_positions_do_not_overlap() {
        let r = 0.005;
        let pos = random_positions(500, 0.06, r, 0.3, 3);
        for i in 0..pos.len() {
            for j in 0..i {
                assert!((pos[i] - pos[j]).length() >= 2.0 * r);
            }
        }
    }

    #[test]
    fn small_rp_bed_settles_to_a_random_packing() {
        let prepared = pour_rp(&PourOptions {
            grains: 400,
            params: Params {
                box_side: 0.07,
                ..Params::default()
            },
            seed: 11,
            ..PourOptions::default()
        })
        .unwrap();
        let s = prepared.bed.stats();
        // A small box has strong wall ordering; the interior fraction of frictionless
        // random packings is 0.60-0.66.
        assert!(
            s.volume_fraction > 0.55 && s.volume_fraction < 0.70,
            "{s:?}"
        );
        assert!(prepared.report.rms_speed < RMS_SPEED_STOP);
    }

    /// 200 grains in a 6 cm box: a pour of seconds.
    fn small_pour() -> PourOptions {
        PourOptions {
            grains: 200,
            params: Params {
                box_side: 0.06,
                ..Params::default()
            },
            seed: 3,
            ..PourOptions::default()
        }
    }

    /// A bed of the Hooke law is settled last under it: held under that law it creeps
    /// as a paper bed does under the paper's, while the paper's pour held under the
    /// Hooke law rings as its overlaps (the Hertz law's) relax to the Hooke law's.
    #[test]
    fn a_hooke_bed_is_settled_under_its_own_law() {
        let hooke = NormalModel::Hooke { stiffness: 1e5 };
        let opts = small_pour();
        let paper = pour_rp(&opts).unwrap();
        let own = pour_rp(&PourOptions {
            normal: hooke,
            ..opts.clone()
        })
        .unwrap();
        let stages = |p: &Prepared| p.report.stages.len();
        assert_eq!(stages(&own), stages(&paper) + 1);
        assert!(own.bed.notes.contains("Hooke law"), "{}", own.bed.notes);
        assert!(!paper.bed.notes.contains("Hooke"));
        // Each bed's rms speed held under the Hooke law, without drag, for the
        // preparations' hold.
        let held = |b: &Bed| {
            let mut w =
                World::new(b.params.clone(), b.positions.clone(), b.velocities.clone()).unwrap();
            w.set_normal_model(hooke).unwrap();
            w.set_dt(own.report.stages.last().unwrap().dt);
            w.run((opts.hold_time / w.params().dt) as u64);
            let n = b.positions.len() as f64;
            (2.0 * w.kinetic_energy() / (w.params().mass * n)).sqrt()
        };
        let (ringing, creep) = (held(&paper.bed), held(&own.bed));
        // Rms speeds measured (2026-12-24): 1.1e-3 m/s held under its own law (the
        // paper bed's creep under the paper's is of that size: its largest speed after
        // the hold 6.7e-3, this one's 6.5e-3), 3.8e-3 m/s for the paper's pour. Half the
        // ringing separates the two with room for the platform's rounding.
        assert!(
            creep < 0.5 * ringing,
            "creep {creep:.2e}, ringing {ringing:.2e}"
        );
    }

    /// A pour stopped at several of its checks (each time from the state the last
    /// stop saved) ends with exactly the bed of a pour that never stopped.
    #[test]
    fn a_stopped_and_resumed_pour_is_bit_identical() {
        let opts = small_pour();
        let want = pour_rp(&opts).unwrap();
        let total_checks: u64 = want
            .report
            .stages
            .iter()
            .map(|r| r.steps / SETTLE_CHECK_EVERY)
            .sum();
        // Stop at checks 1, then 3 more, then 7 more... across stage boundaries.
        let mut state: Option<Vec<u8>> = None;
        let (mut stops, mut gap) = (0, 1);
        let got = loop {
            let mut seen = 0;
            let mut saved = None;
            let mut hook = |save: &dyn Fn() -> Vec<u8>| {
                seen += 1;
                if seen == gap {
                    saved = Some(save());
                    return true;
                }
                false
            };
            let mut ctl = PrepControl {
                resume: state.as_deref(),
                hook: Some(&mut hook),
            };
            match pour_rp_with(&opts, &mut ctl).unwrap() {
                PrepOutcome::Done(r) => break r.unwrap(),
                PrepOutcome::Stopped => {
                    stops += 1;
                    gap = gap * 2 + 1;
                    state = saved;
                }
            }
        };
        assert!(
            stops >= 3 && total_checks > 20,
            "{stops} stops in {total_checks} checks"
        );
        let bits = test_support::bits;
        assert_eq!(bits(&got.bed.positions), bits(&want.bed.positions));
        assert_eq!(bits(&got.bed.velocities), bits(&want.bed.velocities));
        assert_eq!(got.report.stages, want.report.stages);
        // Another bed's state is refused.
        let other = PourOptions {
            seed: 4,
            ..opts.clone()
        };
        let mut ctl = PrepControl {
            resume: state.as_deref(),
            hook: None,
        };
        let err = pour_rp_with(&other, &mut ctl).unwrap_err();
        assert!(err.to_string().contains("another bed"), "{err}");
        // Checked without running on: the last state reads, another bed's or a cut one not.
        let last = state.expect("the pour stopped");
        check_pour_state(&opts, &last).unwrap();
        assert!(check_pour_state(&other, &last).is_err());
        assert!(check_pour_state(&opts, &last[..last.len() - 1]).is_err());
    }
}
