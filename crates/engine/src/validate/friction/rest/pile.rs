//! A pile poured from a narrow source onto the floor, settled, and its angle of
//! repose. Theory gives no exact angle; what holds: a frictional pile stands at a
//! finite slope and stays at rest, and without friction the same pour spreads to a
//! low mound, whose slope only the packing's geometry holds (frictionless spheres
//! still have a small angle of repose; see `rest::pile_cases`).

use super::settle::{hold, settle, Rest};
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::{Status, World};
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The pile's grain: the paper's radius, mass and restitution with k_n = 1e6 and the
/// step `bed::settle::ramp_plan` gives that stiffness (2e-5 s, some 40 steps per contact at
/// 1 m/s), so that a pile of a thousand grains pours in half a minute of CPU. The static
/// overlaps stay below 1% of r under the pile's few layers, so the packing is the
/// rigid grains'.
pub fn soft_params() -> Params {
    Params {
        k_n: 1.0e6,
        dt: 2.0e-5,
        ..Params::default()
    }
}

/// The source: a disc of radius 3 r (three grain diameters across) around the box's
/// vertical axis, 3 r above the pile's apex; a grain leaves it at 0.3 m/s downward
/// wherever one of 5 random spots of the disc is clear of every grain by 0.2 r,
/// tried every millisecond (some hundred grains a second; they land at ~0.6 m/s).
const SOURCE_RADIUS: f64 = 3.0;
const SOURCE_HEIGHT: f64 = 3.0;
const SOURCE_SPEED: f64 = 0.3;

/// The apex: the highest centre among the grains near the axis (within 4 r) that have
/// landed (slower than 0.2 m/s); r when there is none.
fn apex(w: &World, axis: DVec3) -> f64 {
    let r = w.params().radius;
    let mut top = r;
    w.for_each_active(|_, p, v, _| {
        let rho = (p - axis).truncate().length();
        if rho < 4.0 * r && v.length() < 0.2 {
            top = top.max(p.z);
        }
    });
    top
}

/// A spot of the source clear of every grain, if one of 5 random tries finds one.
fn source_spot(w: &World, axis: DVec3, rng: &mut ChaCha8Rng) -> Option<DVec3> {
    let r = w.params().radius;
    let z = apex(w, axis) + SOURCE_HEIGHT * r;
    let positions = w.positions();
    (0..5).find_map(|_| {
        let (a, s): (f64, f64) = (rng.gen_range(0.0..std::f64::consts::TAU), rng.gen());
        let rho = SOURCE_RADIUS * r * s.sqrt();
        let p = DVec3::new(axis.x + rho * a.cos(), axis.y + rho * a.sin(), z);
        let clear = positions.iter().all(|q| (p - *q).length() >= 2.2 * r);
        clear.then_some(p)
    })
}

/// The rough floor the pile stands on: grains fixed on the floor (asleep) at random
/// places within `radius` of the axis, none closer than 2 r to another (random
/// sequential adsorption, 40 tries per grain that fits a jammed disc of that radius).
/// A flat floor cannot hold a pile of spheres without rolling resistance: a grain on
/// it rolls away without loss, so a pile's first layer never forms.
pub fn rough_floor(params: &Params, axis: DVec3, radius: f64, seed: u64) -> Vec<DVec3> {
    let r = params.radius;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tries = (40.0 * (radius / r).powi(2)) as usize;
    let mut out: Vec<DVec3> = Vec::new();
    for _ in 0..tries {
        let (a, s): (f64, f64) = (rng.gen_range(0.0..std::f64::consts::TAU), rng.gen());
        let rho = radius * s.sqrt();
        let p = DVec3::new(axis.x + rho * a.cos(), axis.y + rho * a.sin(), r);
        if out.iter().all(|q| (p - *q).length() >= 2.0 * r) {
            out.push(p);
        }
    }
    out
}

/// A poured pile: the world, with the rough floor's grains first, and how many they are.
pub struct Poured {
    pub world: World,
    pub floor_grains: usize,
}

/// Pours `n` grains with friction `mu` (None: frictionless) onto a rough floor
/// ([`rough_floor`], radius 0.15 m: a frictional pile's foot stays inside it and clear
/// of the walls at 0.175 m; a frictionless mound of 1500 covers it, and what rolls off
/// it rolls on over the flat floor), then settles them (`settle`; the pour itself runs
/// without drag).
pub fn pour(n: usize, mu: Option<f64>, seed: u64) -> Poured {
    let params = soft_params();
    let axis = DVec3::new(0.5 * params.box_side, 0.5 * params.box_side, 0.0);
    let down = DVec3::new(0.0, 0.0, -SOURCE_SPEED);
    let floor = rough_floor(&params, axis, 0.15, seed);
    let floor_grains = floor.len();
    let mut w = World::new(params.clone(), floor, vec![DVec3::ZERO; floor_grains]).expect("valid");
    let fixed: Vec<(usize, Status)> = (0..floor_grains).map(|i| (i, Status::Asleep)).collect();
    w.set_statuses(&fixed);
    w.set_friction(mu.map(FrictionModel::with_friction))
        .expect("valid friction");
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
    let every = (1e-3 / params.dt).round() as u64;
    while w.len() < floor_grains + n {
        if let Some(p) = source_spot(&w, axis, &mut rng) {
            w.add_grain(p, down);
        }
        w.run(every);
    }
    settle(&mut w);
    Poured {
        world: w,
        floor_grains,
    }
}

/// The cap's radius (over r): twice the source's, where the landing grains flatten
/// the top.
pub const CAP_RADIUS: f64 = 2.0 * SOURCE_RADIUS;

/// Centre heights (over r) below which a grain lies in the rough floor or the pile's
/// first layer on it (a grain in a pocket of the floor sits near 2.5 r).
pub const FIRST_LAYER_TOP: f64 = 3.0;

/// A settled pile's shape and rest.
#[derive(Clone, Copy, Debug)]
pub struct Pile {
    pub grains: usize,
    /// The apex's centre height over the grain diameter.
    pub apex_over_diameter: f64,
    /// The fitted slope angle of the flank (degrees; see [`repose_angle`]).
    pub angle_deg: f64,
    /// How still it stayed over a hold without drag.
    pub rest: Rest,
}

/// The angle of repose of the grains `positions` poured around `axis` (degrees): the
/// surface profile z_s(rho) is the highest centre in each annulus of width one grain
/// diameter d around the axis; the flank is the annuli outside the cap (inner radius
/// at least [`CAP_RADIUS`] r) whose z_s lies above the first layer on the rough floor
/// ([`FIRST_LAYER_TOP`] r): the cap, flattened by the landing grains, and the foot, a
/// skirt one grain high of grains that rolled off, are not the slope. The angle is
/// atan of minus the least-squares slope of z_s against the annuli's mid radii; with
/// fewer than 2 annuli on the flank the deposit is flat: 0.
pub fn repose_angle(positions: &[DVec3], axis: DVec3, r: f64) -> f64 {
    let d = 2.0 * r;
    let mut profile: Vec<f64> = Vec::new();
    for p in positions {
        let k = ((p - axis).truncate().length() / d) as usize;
        if profile.len() <= k {
            profile.resize(k + 1, f64::NEG_INFINITY);
        }
        profile[k] = profile[k].max(p.z);
    }
    let flank: Vec<(f64, f64)> = profile
        .iter()
        .enumerate()
        .filter(|(k, &z)| *k as f64 * d >= CAP_RADIUS * r && z >= FIRST_LAYER_TOP * r)
        .map(|(k, &z)| ((k as f64 + 0.5) * d, z))
        .collect();
    if flank.len() < 2 {
        return 0.0;
    }
    let m = flank.len() as f64;
    let (sx, sz) = flank
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, z)| (a + x, b + z));
    let (mx, mz) = (sx / m, sz / m);
    let (sxz, sxx) = flank.iter().fold((0.0, 0.0), |(a, b), &(x, z)| {
        (a + (x - mx) * (z - mz), b + (x - mx) * (x - mx))
    });
    (-sxz / sxx).atan().to_degrees()
}

/// `n` grains poured with friction `mu` (None: frictionless), settled, held `hold_time`
/// seconds without drag.
pub fn pile(n: usize, mu: Option<f64>, hold_time: f64) -> Pile {
    let Poured {
        world: mut w,
        floor_grains,
    } = pour(n, mu, 11);
    let r = w.params().radius;
    let axis = DVec3::new(0.5 * w.params().box_side, 0.5 * w.params().box_side, 0.0);
    let rest = hold(&mut w, hold_time);
    let after = w.positions();
    let poured = &after[floor_grains..];
    Pile {
        grains: n,
        apex_over_diameter: poured.iter().map(|p| p.z).fold(0.0, f64::max) / (2.0 * r),
        angle_deg: repose_angle(&after, axis, r),
        rest,
    }
}
