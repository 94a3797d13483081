//! The incident grain coming down again. The box keeps a grazing rebound in: at 10 m/s
//! and 10 deg the incident grain leaves at about 9 m/s with under 1 m/s upward, far
//! below the 35 cm walls, which send it back over the bed until it lands and splashes a
//! second time, 0.1 to 0.2 s after the first contact. That second splash's ejecta count
//! in the impact's n and stretch the period its timing groups divide. The landing is
//! found from the logged trajectories (the incident grain is logged at every frame), so
//! the report can count the ejecta that follow it.
//!
//! A landing ends a flight of the grain's own: it must have risen a grain diameter above
//! z_th first. A rebound that only skims the surface is still part of the splash's own
//! flow: at 25 m/s and 90 deg a grain thrown sideways at 9 m/s with 0.08 m/s upward
//! crosses z_th and falls back 16 ms later, while the crater still ejects. The grain
//! lands where it falls through z_th, or where it is first kicked upwards less than a
//! radius above z_th: it can bounce off a grain that stands out of the surface without
//! its centre ever falling below z_th (rp_v10_a60 #46 of the paper's sweep, which
//! splashed a grain so). Walls kick only sideways in the frictionless model; with
//! friction a wall contact that low would count too.

use glam::DVec3;
use splash_format::record::{ImpactRecord, TrajectoryFrame};

use crate::analyse::rethreshold::{crossing_between, Direction, Sample};
use crate::read::job::Physics;

/// Upward change of v_z over a sampling interval beyond gravity's that makes a kick
/// (m/s): far above rounding (1e-15 m/s), far below a landing's (1 + e) |v_z|, ~1 m/s.
pub const KICK_M_S: f64 = 0.01;

/// When the incident grain of `record` lands again after its rebound (s since launch):
/// the first time, after it rose at least one grain diameter above z_th since the
/// rebound or its last touch of the surface, that it falls through the record's z_th
/// (by the Hermite interpolant of its logged samples, [`crate::analyse::rethreshold`]) or is
/// kicked upwards (by [`KICK_M_S`], at the sample before the kick) less than a radius
/// above z_th; the rise by the samples' heights. `None` when it was trapped, or is
/// still in flight or out of the log when the record ends.
/// The search starts at the first sample after the rebound crossing: a grain that fell
/// back inside that sampling interval would have risen at under g dt / 2 (2.5 mm/s at
/// 0.5 ms), which a rebound from a splash never does.
pub fn incident_lands_again(
    record: &ImpactRecord,
    frames: &[TrajectoryFrame],
    p: &Physics,
) -> Option<f64> {
    let rebound = record.rebound?;
    let incident = record.setup.incident_grain;
    let z_th = record.setup.z_th;
    let flight_top = z_th + p.diameter_m();
    let g = p.gravity_m_s2;
    let mut top = f64::NEG_INFINITY;
    let mut prev: Option<Sample> = None;
    for f in frames.iter().filter(|f| f.time > rebound.time) {
        let Some(k) = f.grains.iter().position(|&grain| grain == incident) else {
            continue;
        };
        let s = Sample {
            t: f.time,
            x: DVec3::from(f.positions[k]),
            v: DVec3::from(f.velocities[k]),
        };
        top = top.max(s.x.z);
        if let Some(a) = prev {
            let down = crossing_between(a, s, z_th, g, a.t, Direction::Down);
            let kicked = a.x.z < z_th + p.radius_m && s.v.z - a.v.z + g * (s.t - a.t) > KICK_M_S;
            if down.is_some() || kicked {
                if top >= flight_top {
                    return Some(down.map_or(a.t, |r| r.crossing.time));
                }
                // A skim: the next flight is measured from here.
                top = s.x.z;
            }
        }
        prev = Some(s);
    }
    None
}

/// `record` with only the ejections of its first splash: those that crossed z_th no
/// later than the incident grain came down again (all of them where it did not), and
/// how many were left out. The report's `--first-splash-only` reads impacts so.
pub fn first_splash(
    record: &ImpactRecord,
    frames: &[TrajectoryFrame],
    p: &Physics,
) -> (ImpactRecord, usize) {
    let mut first = record.clone();
    if let Some(t) = incident_lands_again(record, frames, p) {
        first.ejections.retain(|c| c.time <= t);
    }
    let left_out = record.ejections.len() - first.ejections.len();
    (first, left_out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use splash_format::record::Crossing;

    const G: f64 = 10.0;
    /// The paper's grain: d = 1 cm.
    const P: Physics = Physics {
        mass_kg: 1e-4,
        radius_m: 0.005,
        gravity_m_s2: G,
    };

    /// A record whose incident grain (id 7) rebounds through z_th = 0.1 m at t = 0.01 s
    /// with `vz` upward, and its ballistic flight logged every 0.5 ms until `end`.
    fn flight(vz: f64, end: f64) -> (ImpactRecord, Vec<TrajectoryFrame>) {
        let mut r = crate::analyse::impact::tests_support::hand_made();
        r.setup.incident_grain = 7;
        r.setup.z_th = 0.1;
        let t0 = 0.01;
        r.rebound = Some(Crossing {
            grain: 7,
            time: t0,
            position: [0.0, 0.0, 0.1],
            velocity: [5.0, 0.0, vz],
        });
        let frames = (0..)
            .map(|k| t0 + 5e-4 * k as f64)
            .take_while(|&t| t <= end)
            .map(|t| {
                let tau = t - t0;
                TrajectoryFrame {
                    time: t,
                    grains: vec![7],
                    positions: vec![[5.0 * tau, 0.0, 0.1 + vz * tau - 0.5 * G * tau * tau]],
                    velocities: vec![[5.0, 0.0, vz - G * tau]],
                    spins: Vec::new(),
                }
            })
            .collect();
        (r, frames)
    }

    #[test]
    fn a_ballistic_return_is_found_at_its_exact_time() {
        // Up at 0.8 m/s, back through z_th 2 vz / g = 0.16 s later; the cubic holds the
        // parabola, so the time is exact to the bisection's rounding (1e-12 s is far
        // above it and far below the 0.5 ms sampling).
        let (r, frames) = flight(0.8, 0.3);
        let t = incident_lands_again(&r, &frames, &P).unwrap();
        assert!((t - (0.01 + 0.16)).abs() < 1e-12, "{t}");
    }

    #[test]
    fn the_first_splash_keeps_the_ejections_up_to_the_landing() {
        // hand_made's ejections cross at 1.5 to 7 ms; a rebound at 10 ms cannot land
        // before them, so the landing is moved by putting the ejections after it.
        let (mut r, frames) = flight(0.8, 0.3);
        r.ejections[3].time = 0.2;
        r.ejections[4].time = 0.25;
        let (first, left_out) = first_splash(&r, &frames, &P);
        assert_eq!(left_out, 2);
        assert_eq!(first.ejections[..], r.ejections[..3]);
        // Without a landing inside the record nothing is left out.
        let (_, none) = first_splash(&r, &frames[..frames.len() / 2], &P);
        assert_eq!(none, 0);
    }

    #[test]
    fn a_skim_below_a_diameter_above_z_th_is_no_landing() {
        // Up at 0.4 m/s: 8 mm above z_th at the top, under the 1 cm that makes a flight.
        let (r, frames) = flight(0.4, 0.3);
        assert_eq!(incident_lands_again(&r, &frames, &P), None);
        // At 0.45 m/s it tops 1.01 cm above z_th and lands 2 vz / g = 0.09 s later.
        let (r, frames) = flight(0.45, 0.3);
        let t = incident_lands_again(&r, &frames, &P).unwrap();
        assert!((t - (0.01 + 0.09)).abs() < 1e-12, "{t}");
    }

    #[test]
    fn a_bounce_off_a_grain_above_z_th_is_a_landing() {
        // Up at 0.8 m/s; 0.15525 s later, 3.6 mm above z_th on its way down, it bounces
        // (v_z to 0.9 of its reverse) and never falls through z_th. It lands at the
        // sample before the bounce, 0.155 s after the rebound.
        let (r, mut frames) = flight(0.8, 0.3);
        let (t0, tb) = (0.01, 0.15525);
        let zb = 0.1 + 0.8 * tb - 0.5 * G * tb * tb;
        let vb = -0.9 * (0.8 - G * tb);
        for f in frames.iter_mut().filter(|f| f.time - t0 > tb) {
            let tau = f.time - t0 - tb;
            f.positions[0][2] = zb + vb * tau - 0.5 * G * tau * tau;
            f.velocities[0][2] = vb - G * tau;
        }
        let t = incident_lands_again(&r, &frames, &P).unwrap();
        // Frame times are t0 + k 5e-4: rounding of 1e-17 s, far below 1e-12.
        assert!((t - (t0 + 0.155)).abs() < 1e-12, "{t}");
    }

    #[test]
    fn no_landing_while_it_is_still_up_or_trapped() {
        let (r, frames) = flight(0.8, 0.15);
        assert_eq!(incident_lands_again(&r, &frames, &P), None);
        let (mut trapped, frames) = flight(0.8, 0.3);
        trapped.rebound = None;
        assert_eq!(incident_lands_again(&trapped, &frames, &P), None);
    }
}
