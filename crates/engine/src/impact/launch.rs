//! The paper's launch (Sect. 2.4): the collision point, the start of the incident
//! grain, and the ejection threshold z_th.

use super::{ImpactError, ImpactOptions};
use crate::bed::{surface_height, Bed};
use crate::impact::record::ImpactSetup;
use crate::model::Params;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Radius of the incident circle in grain diameters (paper: 3 d).
pub const INCIDENT_CIRCLE_D: f64 = 3.0;

/// The paper's launch (Sect. 2.4) on a bed: collision point uniform in the incident
/// circle, z_b, t_c and the start position by the paper's formulas; z_th from
/// [`ejection_threshold`].
pub fn launch(bed: &Bed, opts: &ImpactOptions, incident_grain: u32) -> ImpactSetup {
    let p = &bed.params;
    let (r, d, g) = (p.radius, p.diameter(), p.gravity);
    let centre = 0.5 * p.box_side;
    let radius = INCIDENT_CIRCLE_D * d;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    // Uniform in the disc: radius sqrt(u) R, angle uniform.
    let (u, phi): (f64, f64) = (rng.gen(), rng.gen_range(0.0..std::f64::consts::TAU));
    let (xc, yc) = (
        centre + radius * u.sqrt() * phi.cos(),
        centre + radius * u.sqrt() * phi.sin(),
    );
    // z_b: the top of the highest grain inside the incident circle (box centre).
    let z_b = bed
        .positions
        .iter()
        .filter(|q| (q.x - centre).hypot(q.y - centre) <= radius)
        .map(|q| q.z + r)
        .fold(f64::NEG_INFINITY, f64::max);
    let (surface, z_th) = ejection_threshold(bed, xc, yc);
    let th = opts.angle_deg.to_radians();
    let (v, s, c) = (opts.speed, th.sin(), th.cos());
    // t_c: flight time over which gravity drops the grain 2r (paper, Sect. 2.4).
    let t_c = (-v * s + (v * v * s * s + 4.0 * g * r).sqrt()) / g;
    ImpactSetup {
        bed: opts.bed_name.clone(),
        speed: v,
        angle_deg: opts.angle_deg,
        impact_index: opts.impact_index,
        seed: opts.seed,
        collision_point: [xc, yc],
        z_b,
        z_th,
        surface,
        capture_height: surface + opts.capture_height_above_surface,
        t_c,
        start_position: [xc - t_c * v * c, yc, z_b + 2.0 * r],
        start_velocity: [v * c, 0.0, -v * s],
        incident_grain,
    }
}

/// Refuses an impact whose start position can fall outside the box: the horizontal
/// run-up t_c V_I cos(theta_I) plus the incident circle must fit in half the box.
pub fn check_launch_fits(p: &Params, speed: f64, angle_deg: f64) -> Result<(), ImpactError> {
    let th = angle_deg.to_radians();
    let (v, s) = (speed, th.sin());
    let t_c = (-v * s + (v * v * s * s + 4.0 * p.gravity * p.radius).sqrt()) / p.gravity;
    let reach = t_c * v * th.cos() + INCIDENT_CIRCLE_D * p.diameter();
    let room = 0.5 * p.box_side - p.radius;
    if reach > room {
        Err(ImpactError::LaunchOutsideBox {
            speed,
            angle_deg,
            reach_cm: reach * 100.0,
            box_cm: p.box_side * 100.0,
            room_cm: room * 100.0,
        })
    } else {
        Ok(())
    }
}

/// The ejection threshold at collision point (x_c, y_c): z_th = s + 2r, where s is the
/// mean surface height around the contact point, [`surface_height`] over the columns
/// whose centres lie within the incident-circle radius (3 d) of (x_c, y_c).
/// Returns (s, z_th).
pub fn ejection_threshold(bed: &Bed, xc: f64, yc: f64) -> (f64, f64) {
    let p = &bed.params;
    let radius = INCIDENT_CIRCLE_D * p.diameter();
    let s = surface_height(&bed.positions, p.radius, p.box_side, |x, y| {
        (x - xc).hypot(y - yc) <= radius
    });
    (s, s + 2.0 * p.radius)
}
