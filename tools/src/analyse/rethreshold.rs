//! Ejection recomputed from the logged trajectories at another threshold height, without
//! re-running the simulation.
//!
//! The log holds, every sampling interval, the f64 position and velocity of each grain
//! whose centre has risen above the capture height (and of the incident grain). Between
//! two samples a grain's height is interpolated by the cubic Hermite polynomial through
//! both samples' heights and vertical velocities; horizontal positions likewise. A
//! ballistic flight is a quadratic in time, which the cubic reproduces exactly, so in
//! free flight the recomputed crossing time and velocity are exact up to rounding. Where
//! contact forces acted inside the interval they are not, and each crossing carries an
//! error estimate built from the velocity change that gravity does not explain,
//! dv = |v_b - v_a - g (t_b - t_a)|:
//! - velocity error: dv (the non-gravitational impulse per unit mass over the interval
//!   bounds how far the velocity can stray from the interpolant's ballistic part);
//! - time error: min(t_b - t_a, dv (t_b - t_a) / v_z) (the height error that impulse can
//!   cause over the interval, divided by the rising speed at the crossing).
//!
//! A grain can rise past the capture height and the new threshold within one sampling
//! interval; its first logged sample is then already above the threshold. Its crossing
//! is extrapolated back ballistically from that sample and flagged `extrapolated`; its
//! error is not bounded (the state before the sample was not logged). When the
//! extrapolated crossing falls before the previous sample (where the grain was still
//! below the capture height, so the flight cannot have been ballistic) the grain is
//! counted as `unresolved` and not ejected.
//!
//! The threshold must be at or above the capture height: below it grains are not logged.

use std::collections::{HashMap, HashSet};

use glam::DVec3;
use serde::Serialize;
use splash_format::record::{Crossing, ImpactRecord, TrajectoryFrame};

/// How a recomputed crossing was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Hermite interpolation between two samples.
    Interpolated,
    /// Ballistic extrapolation back from the grain's first sample.
    Extrapolated,
}

/// One recomputed crossing and its error estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Recomputed {
    pub crossing: Crossing,
    pub method: Method,
    /// Error estimates (see the module doc); NaN for extrapolated crossings.
    pub time_error_s: f64,
    pub velocity_error_m_s: f64,
}

/// The outcome of re-thresholding one impact.
#[derive(Clone, Debug)]
pub struct Rethresholded {
    /// The logged record with `setup.z_th`, `rebound` and `ejections` replaced.
    pub record: ImpactRecord,
    pub ejections: Vec<Recomputed>,
    pub rebound: Option<Recomputed>,
    /// Grains whose first sample was above the threshold and whose ballistic
    /// back-extrapolation fell before the previous sample.
    pub unresolved: usize,
}

/// Cubic Hermite on [0, h] through (p0, m0) and (p1, m1): value and derivative at s.
fn hermite(p0: f64, m0: f64, p1: f64, m1: f64, h: f64, s: f64) -> (f64, f64) {
    let u = s / h;
    let (u2, u3) = (u * u, u * u * u);
    let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
    let h10 = u3 - 2.0 * u2 + u;
    let h01 = -2.0 * u3 + 3.0 * u2;
    let h11 = u3 - u2;
    let value = h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1;
    let d00 = (6.0 * u2 - 6.0 * u) / h;
    let d10 = 3.0 * u2 - 4.0 * u + 1.0;
    let d01 = (-6.0 * u2 + 6.0 * u) / h;
    let d11 = 3.0 * u2 - 2.0 * u;
    let deriv = d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1;
    (value, deriv)
}

/// One logged sample of a grain: time, position, velocity.
#[derive(Clone, Copy)]
pub(crate) struct Sample {
    pub t: f64,
    pub x: DVec3,
    pub v: DVec3,
}

/// Which way a crossing of a height goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Direction {
    Up,
    Down,
}

/// Sub-intervals scanned for the first crossing of the interpolant, so a rise and fall
/// inside one sampling interval (a quadratic arc, which the cubic holds) is found too.
const SCAN: usize = 32;

/// First upward crossing of height `h` by the interpolant between samples a and b, at a
/// time not before `t_min`.
fn interpolated_crossing(a: Sample, b: Sample, h: f64, g: f64, t_min: f64) -> Option<Recomputed> {
    crossing_between(a, b, h, g, t_min, Direction::Up)
}

/// The first s in [s_min, dt] where `z` goes from below zero to at-or-above it: a scan
/// of [`SCAN`] sub-intervals, then bisection to the last representable bit (about 60
/// halvings of 1e-3 s).
fn first_rise_through_zero(z: impl Fn(f64) -> f64, s_min: f64, dt: f64) -> Option<f64> {
    if s_min >= dt {
        return None;
    }
    let mut lo = s_min;
    let mut zlo = z(lo);
    let mut found = None;
    for k in 1..=SCAN {
        let hi = s_min + (dt - s_min) * k as f64 / SCAN as f64;
        let zhi = z(hi);
        if zlo < 0.0 && zhi >= 0.0 {
            found = Some((lo, hi));
            break;
        }
        lo = hi;
        zlo = zhi;
    }
    let (mut lo, mut hi) = found?;
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if z(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// First crossing of height `h` in direction `dir` by the interpolant between samples a
/// and b, at a time not before `t_min`.
pub(crate) fn crossing_between(
    a: Sample,
    b: Sample,
    h: f64,
    g: f64,
    t_min: f64,
    dir: Direction,
) -> Option<Recomputed> {
    let dt = b.t - a.t;
    if dt <= 0.0 {
        return None;
    }
    // Height above h, negated for a downward crossing: its sign change from below to
    // at-or-above is then the crossing either way.
    let sign = match dir {
        Direction::Up => 1.0,
        Direction::Down => -1.0,
    };
    let z = |s: f64| sign * (hermite(a.x.z, a.v.z, b.x.z, b.v.z, dt, s).0 - h);
    let s = first_rise_through_zero(z, (t_min - a.t).max(0.0), dt)?;
    let axis = |k: usize| hermite(a.x[k], a.v[k], b.x[k], b.v[k], dt, s);
    let (px, vx) = axis(0);
    let (py, vy) = axis(1);
    let (_, vz) = axis(2);
    let gvec = DVec3::new(0.0, 0.0, -g);
    let dv = (b.v - a.v - gvec * dt).length();
    let time_error = if sign * vz > 0.0 {
        (dv * dt / vz.abs()).min(dt)
    } else {
        dt
    };
    Some(Recomputed {
        crossing: Crossing {
            grain: 0,
            time: a.t + s,
            position: [px, py, h],
            velocity: [vx, vy, vz],
        },
        method: Method::Interpolated,
        time_error_s: time_error,
        velocity_error_m_s: dv,
    })
}

/// Ballistic back-extrapolation from a first sample above h: the upward crossing in the
/// past, tau = (v_z - sqrt(v_z^2 + 2 g (z - h))) / g <= 0.
fn extrapolated_crossing(b: Sample, h: f64, g: f64) -> Recomputed {
    let disc = (b.v.z * b.v.z + 2.0 * g * (b.x.z - h)).max(0.0);
    let tau = (b.v.z - disc.sqrt()) / g;
    let gvec = DVec3::new(0.0, 0.0, -g);
    let x = b.x + b.v * tau + 0.5 * gvec * tau * tau;
    let v = b.v + gvec * tau;
    Recomputed {
        crossing: Crossing {
            grain: 0,
            time: b.t + tau,
            position: [x.x, x.y, h],
            velocity: v.to_array(),
        },
        method: Method::Extrapolated,
        time_error_s: f64::NAN,
        velocity_error_m_s: f64::NAN,
    }
}

/// A grain first seen above the threshold whose ballistic crossing falls before the
/// frame it was last below the capture height at: its crossing is not in the log.
struct Unresolved;

/// The upward crossing of `h` by a grain other than the incident one: between its
/// samples `prev` and `s`, or, at its first sample `s`, extrapolated back along its
/// flight (it was below the capture height, <= h, at the frame before, at
/// `prev_frame_time`, so a crossing earlier than that is [`Unresolved`]).
fn ejecta_crossing(
    prev: Option<Sample>,
    s: Sample,
    h: f64,
    g: f64,
    prev_frame_time: Option<f64>,
) -> Result<Option<Recomputed>, Unresolved> {
    match prev {
        Some(a) => Ok(interpolated_crossing(a, s, h, g, f64::NEG_INFINITY)),
        None if s.x.z >= h => {
            let r = extrapolated_crossing(s, h, g);
            let earliest = prev_frame_time.unwrap_or(f64::NEG_INFINITY);
            if r.crossing.time >= earliest {
                Ok(Some(r))
            } else {
                Err(Unresolved)
            }
        }
        None => Ok(None),
    }
}

/// Recomputes rebound and ejections of `record` from `frames` at height
/// `height_above_surface` (m) above the record's surface, with gravity `g`.
pub fn rethreshold(
    record: &ImpactRecord,
    frames: &[TrajectoryFrame],
    height_above_surface: f64,
    g: f64,
) -> Rethresholded {
    let setup = &record.setup;
    let h = setup.surface + height_above_surface;
    let incident = setup.incident_grain;
    let impact_time = record.impact_time.unwrap_or(f64::INFINITY);
    // Per grain: its last sample and the time of the frame before the one it first
    // appeared in.
    let mut last: HashMap<u32, Sample> = HashMap::new();
    let mut done: HashSet<u32> = HashSet::new();
    let mut ejections: Vec<Recomputed> = Vec::new();
    let mut rebound: Option<Recomputed> = None;
    let mut unresolved = 0;
    let mut prev_frame_time: Option<f64> = None;
    for f in frames {
        for (i, &grain) in f.grains.iter().enumerate() {
            let s = Sample {
                t: f.time,
                x: DVec3::from(f.positions[i]),
                v: DVec3::from(f.velocities[i]),
            };
            let prev = last.insert(grain, s);
            if done.contains(&grain) {
                continue;
            }
            let found = if grain == incident {
                if rebound.is_some() {
                    None
                } else {
                    prev.and_then(|a| interpolated_crossing(a, s, h, g, impact_time))
                }
            } else {
                match ejecta_crossing(prev, s, h, g, prev_frame_time) {
                    Ok(r) => r,
                    Err(Unresolved) => {
                        unresolved += 1;
                        done.insert(grain);
                        None
                    }
                }
            };
            if let Some(mut r) = found {
                r.crossing.grain = grain;
                done.insert(grain);
                if grain == incident {
                    rebound = Some(r);
                } else {
                    ejections.push(r);
                }
            }
        }
        prev_frame_time = Some(f.time);
    }
    ejections.sort_by(|a, b| a.crossing.time.total_cmp(&b.crossing.time));
    let mut out = record.clone();
    out.setup.z_th = h;
    out.rebound = rebound.map(|r| r.crossing);
    out.ejections = ejections.iter().map(|r| r.crossing).collect();
    Rethresholded {
        record: out,
        ejections,
        rebound,
        unresolved,
    }
}

/// Recomputed crossings against the logged ones (same height), matched by grain.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Agreement {
    pub impacts: usize,
    pub logged: usize,
    pub matched: usize,
    /// Logged ejections the trajectories do not show (lost between samples).
    pub missed: Vec<(u32, u32)>,
    /// Recomputed ejections that were not logged.
    pub extra: Vec<(u32, u32)>,
    pub extrapolated: usize,
    pub unresolved: usize,
    /// Largest differences over the matched interpolated crossings (s, m/s).
    pub max_time_diff_s: f64,
    pub max_velocity_diff_m_s: f64,
    /// Largest error estimates over the same crossings.
    pub max_time_error_s: f64,
    pub max_velocity_error_m_s: f64,
    /// Matched interpolated crossings whose difference exceeds its estimate (plus the
    /// rounding allowance).
    pub outside_estimate: usize,
    /// Matched interpolated crossings in free flight between their samples (velocity
    /// error estimate below [`FREE_FLIGHT_M_S`]) and their largest differences: these
    /// must agree to rounding.
    pub free_flight: usize,
    pub free_flight_max_time_diff_s: f64,
    pub free_flight_max_velocity_diff_m_s: f64,
    /// Largest differences over the extrapolated crossings.
    pub max_time_diff_extrapolated_s: f64,
    pub max_velocity_diff_extrapolated_m_s: f64,
    /// Rebounds: logged and recomputed both present and matched, and the largest
    /// differences.
    pub rebounds_logged: usize,
    pub rebounds_matched: usize,
    pub rebound_max_time_diff_s: f64,
    pub rebound_max_velocity_diff_m_s: f64,
}

/// Rounding allowance when comparing with the estimates: the logged crossing is solved
/// inside a step to ~1e-16 relative and the bisection to the last bit of ~1e-3 s, so
/// 1e-12 s and 1e-9 m/s are far above rounding and far below any physical error.
pub const TIME_ROUNDING_S: f64 = 1e-12;
pub const VELOCITY_ROUNDING_M_S: f64 = 1e-9;
/// A sampling interval counts as free flight when gravity explains its velocity change to
/// within this (m/s): rounding of f64 velocities of ~1 m/s is ~1e-16, of the logged
/// frame times (~1e-19 s) times g far less, so 1e-9 leaves only contact-free intervals.
pub const FREE_FLIGHT_M_S: f64 = 1e-9;

impl Agreement {
    /// Adds one impact's comparison: `logged` is the record as logged, `re` its
    /// re-thresholding at the logged height.
    pub fn add(&mut self, logged: &ImpactRecord, re: &Rethresholded) {
        self.impacts += 1;
        self.logged += logged.ejections.len();
        self.unresolved += re.unresolved;
        let idx = logged.setup.impact_index;
        let by_grain: HashMap<u32, &Recomputed> =
            re.ejections.iter().map(|r| (r.crossing.grain, r)).collect();
        let logged_grains: HashMap<u32, ()> =
            logged.ejections.iter().map(|c| (c.grain, ())).collect();
        for c in &logged.ejections {
            match by_grain.get(&c.grain) {
                None => self.missed.push((idx, c.grain)),
                Some(r) => {
                    self.matched += 1;
                    let dt = (r.crossing.time - c.time).abs();
                    let dv = (DVec3::from(r.crossing.velocity) - DVec3::from(c.velocity)).length();
                    match r.method {
                        Method::Interpolated => {
                            self.max_time_diff_s = self.max_time_diff_s.max(dt);
                            self.max_velocity_diff_m_s = self.max_velocity_diff_m_s.max(dv);
                            self.max_time_error_s = self.max_time_error_s.max(r.time_error_s);
                            self.max_velocity_error_m_s =
                                self.max_velocity_error_m_s.max(r.velocity_error_m_s);
                            if r.velocity_error_m_s < FREE_FLIGHT_M_S {
                                self.free_flight += 1;
                                self.free_flight_max_time_diff_s =
                                    self.free_flight_max_time_diff_s.max(dt);
                                self.free_flight_max_velocity_diff_m_s =
                                    self.free_flight_max_velocity_diff_m_s.max(dv);
                            }
                            if dt > r.time_error_s + TIME_ROUNDING_S
                                || dv > r.velocity_error_m_s + VELOCITY_ROUNDING_M_S
                            {
                                self.outside_estimate += 1;
                            }
                        }
                        Method::Extrapolated => {
                            self.extrapolated += 1;
                            self.max_time_diff_extrapolated_s =
                                self.max_time_diff_extrapolated_s.max(dt);
                            self.max_velocity_diff_extrapolated_m_s =
                                self.max_velocity_diff_extrapolated_m_s.max(dv);
                        }
                    }
                }
            }
        }
        for r in &re.ejections {
            if !logged_grains.contains_key(&r.crossing.grain) {
                self.extra.push((idx, r.crossing.grain));
            }
        }
        if let Some(l) = logged.rebound {
            self.rebounds_logged += 1;
            if let Some(r) = re.rebound {
                self.rebounds_matched += 1;
                self.rebound_max_time_diff_s = self
                    .rebound_max_time_diff_s
                    .max((r.crossing.time - l.time).abs());
                self.rebound_max_velocity_diff_m_s = self
                    .rebound_max_velocity_diff_m_s
                    .max((DVec3::from(r.crossing.velocity) - DVec3::from(l.velocity)).length());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_is_exact_for_ballistic_flight() {
        // z(t) = z0 + v0 t - g t^2 / 2 sampled at 0 and h: the cubic through both values
        // and slopes is the parabola itself.
        let (z0, v0, g, h) = (0.1, 1.3, 10.0, 5e-4);
        let z = |t: f64| z0 + v0 * t - 0.5 * g * t * t;
        let v = |t: f64| v0 - g * t;
        for k in 0..=10 {
            let s = h * k as f64 / 10.0;
            let (p, d) = hermite(z(0.0), v(0.0), z(h), v(h), h, s);
            // Rounding of ~1e-16 relative on 0.1 m and 1 m/s.
            assert!((p - z(s)).abs() < 1e-15 && (d - v(s)).abs() < 1e-12);
        }
    }

    #[test]
    fn crossing_of_a_free_flight_is_exact_and_its_estimate_zero() {
        let g = 10.0;
        let a = Sample {
            t: 1e-3,
            x: DVec3::new(0.0, 0.0, 0.099),
            v: DVec3::new(0.2, -0.1, 0.8),
        };
        let dt = 5e-4;
        let gv = DVec3::new(0.0, 0.0, -g);
        let b = Sample {
            t: a.t + dt,
            x: a.x + a.v * dt + 0.5 * gv * dt * dt,
            v: a.v + gv * dt,
        };
        let h = 0.0993;
        let r = interpolated_crossing(a, b, h, g, f64::NEG_INFINITY).unwrap();
        // Exact: 0.099 + 0.8 t - 5 t^2 = h.
        let tau = (0.8 - (0.64 - 20.0 * (h - 0.099)).sqrt()) / 10.0;
        assert!((r.crossing.time - (a.t + tau)).abs() < 1e-15);
        assert!((r.crossing.velocity[2] - (0.8 - g * tau)).abs() < 1e-12);
        assert!((r.crossing.velocity[0] - 0.2).abs() < 1e-12);
        // The estimate sees no non-gravitational impulse (rounding only).
        assert!(r.velocity_error_m_s < 1e-12 && r.time_error_s < 1e-12);
        // Extrapolating back from b finds the same crossing.
        let e = extrapolated_crossing(b, h, g);
        assert!((e.crossing.time - r.crossing.time).abs() < 1e-15);
    }

    #[test]
    fn a_rise_and_fall_inside_one_interval_is_found() {
        // Up through h and back below it before the next sample.
        let g = 10.0;
        let dt = 4e-3;
        let a = Sample {
            t: 0.0,
            x: DVec3::new(0.0, 0.0, 0.0),
            v: DVec3::new(0.0, 0.0, 2.0e-2),
        };
        let gv = DVec3::new(0.0, 0.0, -g);
        let b = Sample {
            t: dt,
            x: a.x + a.v * dt + 0.5 * gv * dt * dt,
            v: a.v + gv * dt,
        };
        assert!(b.x.z < 1e-5);
        // Apex v^2 / 2g = 2e-5; cross at 1e-5.
        let r = interpolated_crossing(a, b, 1e-5, g, f64::NEG_INFINITY).unwrap();
        let tau = (2.0e-2 - (4.0e-4 - 20.0 * 1e-5f64).sqrt()) / 10.0;
        assert!((r.crossing.time - tau).abs() < 1e-15);
    }
}
