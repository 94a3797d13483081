//! The detector: the incident grain's first contact and rebound, the bed grains'
//! ejections (upward crossings of z_th, timed exactly inside the step), and which
//! grains rose above the capture height (the grains the recorder logs).

use super::saved::Saved;
use super::state::{decode_crossing, encode_crossing};
use super::step::Step;
use super::ImpactError;
use crate::impact::record::{Crossing, ImpactSetup};
use crate::store::{Decoder, Encoder};
use crate::world::World;
use glam::DVec3;

/// How far below z_th (in radii) the detector keeps a grain's previous state. A grain
/// deeper than that cannot reach z_th within a step (a step moves a grain by
/// |v| dt, below 0.02 r at 40 m/s and the largest adaptive step), so the detector reads and
/// writes the state of the few grains near the threshold, not of the whole active set.
const DETECTOR_BAND_RADII: f64 = 2.0;

/// Per-grain state the detector keeps between steps, indexed by grain id.
pub(crate) struct Tracks {
    /// State at the end of step `prev_step[id]` (kept only while the grain is within
    /// the detector's band below z_th, or above it).
    prev_pos: Vec<DVec3>,
    prev_vel: Vec<DVec3>,
    prev_acc: Vec<DVec3>,
    prev_step: Vec<u64>,
    ejected: Vec<bool>,
    /// Rose above the capture height (or is the incident grain): logged.
    captured: Vec<bool>,
}

/// What the detector found so far.
#[derive(Default)]
pub(crate) struct Crossings {
    /// Time of the incident grain's first contact.
    pub impact_time: Option<f64>,
    pub rebound: Option<Crossing>,
    pub ejections: Vec<Crossing>,
}

/// The detector of one impact.
pub(crate) struct Detector {
    incident: usize,
    z_th: f64,
    capture_height: f64,
    pub tracks: Tracks,
    pub crossings: Crossings,
}

impl Detector {
    /// Tracks every grain of `world` from its state now; the incident grain is logged
    /// from the start.
    pub fn new(world: &World, setup: &ImpactSetup) -> Detector {
        let n = world.len();
        let incident = setup.incident_grain as usize;
        let mut tracks = Tracks {
            prev_pos: world.positions(),
            prev_vel: world.velocities(),
            prev_acc: vec![DVec3::new(0.0, 0.0, -world.params().gravity); n],
            prev_step: vec![0; n],
            ejected: vec![false; n],
            captured: vec![false; n],
        };
        tracks.captured[incident] = true;
        Detector {
            incident,
            z_th: setup.z_th,
            capture_height: setup.capture_height,
            tracks,
            crossings: Crossings::default(),
        }
    }

    /// Whether the incident grain has hit the bed.
    pub fn hit(&self) -> bool {
        self.crossings.impact_time.is_some()
    }

    /// The grains ejected so far, by id.
    pub fn ejected(&self) -> &[bool] {
        &self.tracks.ejected
    }

    /// The grains to log, by id.
    pub fn captured(&self) -> &[bool] {
        &self.tracks.captured
    }

    /// Captures, and detects the first contact, the rebound and the ejections of the
    /// step just taken. Only grains within the band below z_th or above the capture
    /// height can do either, so the chunks of slots wholly below both are passed over.
    pub fn after_step(&mut self, world: &World, step: &Step) {
        let Detector {
            incident,
            z_th,
            capture_height,
            tracks,
            crossings,
        } = self;
        let (incident, z_th, capture_height) = (*incident, *z_th, *capture_height);
        let z_band = z_th - DETECTOR_BAND_RADII * world.params().radius;
        world.for_each_active_reaching(z_band.min(capture_height), |id, x, v, a| {
            if id == incident {
                return;
            }
            if x.z > capture_height {
                tracks.captured[id] = true;
            }
            if x.z < z_band {
                return;
            }
            let (x0, v0, a0) = tracks.start_of_step(id, x, v, a, step);
            if !tracks.ejected[id] && x0.z < z_th && x.z >= z_th {
                tracks.ejected[id] = true;
                let e = crossing_in_step(id, x0, v0, a0, step, z_th);
                crossings.ejections.push(e);
            }
        });
        if let Some((x, v, a)) = world.active_state(incident) {
            self.incident_after_step(world, step, x, v, a);
        }
    }

    /// The incident grain's first contact (any force but gravity) and its rebound (its
    /// first upward crossing of z_th after that), from its state at the end of `step`.
    fn incident_after_step(&mut self, world: &World, step: &Step, x: DVec3, v: DVec3, a: DVec3) {
        let id = self.incident;
        let (x0, v0, a0) = self.tracks.start_of_step(id, x, v, a, step);
        let c = &mut self.crossings;
        let gravity_only = DVec3::new(0.0, 0.0, -world.params().gravity);
        if c.impact_time.is_none() && (a - gravity_only).length() > 1e-9 {
            c.impact_time = Some(step.now);
        }
        let rising = x0.z < self.z_th && x.z >= self.z_th;
        if c.impact_time.is_some() && c.rebound.is_none() && rising {
            c.rebound = Some(crossing_in_step(id, x0, v0, a0, step, self.z_th));
        }
    }

    /// Restarts the tracks of grains just woken at rest, after step `step`.
    pub fn restart(&mut self, world: &World, woken: impl Iterator<Item = usize>, step: u64) {
        let t = &mut self.tracks;
        for id in woken {
            t.prev_pos[id] = world.position(id);
            t.prev_vel[id] = DVec3::ZERO;
            t.prev_acc[id] = world.acceleration(id);
            t.prev_step[id] = step;
        }
    }
}

impl Tracks {
    /// Grain `id`'s state at the start of `step`, from its state (x, v, a) at the end,
    /// and keeps the end state for the next step.
    fn start_of_step(
        &mut self,
        id: usize,
        x: DVec3,
        v: DVec3,
        a: DVec3,
        step: &Step,
    ) -> (DVec3, DVec3, DVec3) {
        let start = if self.prev_step[id] + 1 == step.index {
            (self.prev_pos[id], self.prev_vel[id], self.prev_acc[id])
        } else {
            // Rose more than the band in one step (see DETECTOR_BAND_RADII): undo
            // the step's drift; the start's acceleration is taken as the end's.
            let dt = step.dt;
            let v_half = v - 0.5 * dt * a;
            (x - dt * v_half, v_half - 0.5 * dt * a, a)
        };
        self.prev_pos[id] = x;
        self.prev_vel[id] = v;
        self.prev_acc[id] = a;
        self.prev_step[id] = step.index;
        start
    }
}

/// The upward crossing of `h` by grain `id` inside `step`, from its start state.
fn crossing_in_step(id: usize, x0: DVec3, v0: DVec3, a0: DVec3, step: &Step, h: f64) -> Crossing {
    let (t, x, v) = crossing(x0, v0, a0, step.dt, h);
    Crossing {
        grain: id as u32,
        time: step.t0 + t,
        position: x.to_array(),
        velocity: v.to_array(),
    }
}

/// Upward crossing of height h inside a step, from the state (x, v, a) at the start of
/// the step: the exact time for constant acceleration (free flight is exact).
fn crossing(x0: DVec3, v0: DVec3, a0: DVec3, dt: f64, h: f64) -> (f64, DVec3, DVec3) {
    // Solve x0.z + v0.z t + a0.z t^2 / 2 = h for the first root in [0, dt].
    let (c, b, a) = (x0.z - h, v0.z, 0.5 * a0.z);
    let t = if a.abs() < 1e-300 {
        -c / b
    } else {
        let disc = (b * b - 4.0 * a * c).max(0.0);
        // The numerically stable root nearer zero.
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        let (r1, r2) = (q / a, c / q);
        let ok = |t: f64| t.is_finite() && t >= -1e-12 * dt && t <= dt * (1.0 + 1e-9);
        match (ok(r1), ok(r2)) {
            (true, true) => r1.min(r2),
            (true, false) => r1,
            (false, true) => r2,
            _ => -c / b,
        }
    }
    .clamp(0.0, dt);
    (t, x0 + v0 * t + 0.5 * a0 * t * t, v0 + a0 * t)
}

impl Saved for Tracks {
    fn save(&self, e: &mut Encoder) {
        for v in [&self.prev_pos, &self.prev_vel, &self.prev_acc] {
            e.vec3s(v);
        }
        e.len(self.prev_step.len());
        for &k in &self.prev_step {
            e.u64(k);
        }
        e.bools(&self.ejected);
        e.bools(&self.captured);
    }

    fn restore(&mut self, d: &mut Decoder, grains: usize) -> Result<(), ImpactError> {
        self.prev_pos = d.vec3s()?;
        self.prev_vel = d.vec3s()?;
        self.prev_acc = d.vec3s()?;
        let k = d.len(8)?;
        self.prev_step = (0..k).map(|_| d.u64()).collect::<Result<_, _>>()?;
        self.ejected = d.bools()?;
        self.captured = d.bools()?;
        super::error::check_lengths(
            &[
                self.prev_pos.len(),
                self.prev_vel.len(),
                self.prev_acc.len(),
                self.prev_step.len(),
                self.ejected.len(),
                self.captured.len(),
            ],
            grains,
        )
    }
}

impl Saved for Crossings {
    fn save(&self, e: &mut Encoder) {
        e.opt_f64(self.impact_time);
        e.bool(self.rebound.is_some());
        if let Some(c) = &self.rebound {
            encode_crossing(e, c);
        }
        e.len(self.ejections.len());
        for c in &self.ejections {
            encode_crossing(e, c);
        }
    }

    fn restore(&mut self, d: &mut Decoder, _grains: usize) -> Result<(), ImpactError> {
        self.impact_time = d.opt_f64()?;
        self.rebound = if d.bool()? {
            Some(decode_crossing(d)?)
        } else {
            None
        };
        let n = d.len(8)?;
        self.ejections = (0..n)
            .map(|_| decode_crossing(d))
            .collect::<Result<_, _>>()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_is_exact_in_free_flight() {
        let g = DVec3::new(0.0, 0.0, -10.0);
        let (x0, v0) = (DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 2.0));
        let dt = 1e-3;
        let h = 1.5e-3;
        let (t, x, v) = crossing(x0, v0, g, dt, h);
        // Analytic: 2t - 5t^2 = h.
        let exact = (2.0 - (4.0 - 20.0 * h).sqrt()) / 10.0;
        assert!((t - exact).abs() < 1e-15);
        assert!((x.z - h).abs() < 1e-15 && (v.z - (2.0 - 10.0 * exact)).abs() < 1e-14);
    }
}
