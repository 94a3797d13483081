//! The world's step as an impact takes it: the step size (fixed reference step, or
//! adaptive to the fastest live contact), and the running counts of steps and grains.

use super::saved::Saved;
use super::{ImpactError, Shortcuts};
use crate::bed::Bed;
use crate::model::Params;
use crate::store::{Decoder, Encoder};
use crate::world::World;
use std::time::Instant;

/// What one step did, for the observers after it.
pub(crate) struct Step {
    /// Steps taken, this one included.
    pub index: u64,
    /// Its length (s).
    pub dt: f64,
    /// Simulated time at its start and end (s).
    pub t0: f64,
    pub now: f64,
}

/// The world's parameters for these shortcuts: the bed's, with the reference step
/// (t_c/100 of a 40 m/s grain-grain contact) when the step is fixed.
pub(crate) fn world_params(bed: &Bed, shortcuts: &Shortcuts) -> Params {
    let p = &bed.params;
    let reference_dt = p.grain_grain().hertz_contact_time(40.0) / 100.0;
    Params {
        dt: if shortcuts.adaptive_dt {
            p.dt
        } else {
            reference_dt
        },
        ..p.clone()
    }
}

/// The adaptive step: `steps_per_contact` steps over the contact time of the fastest
/// live approach, at most `dt_max`. With rates it grows only at a synchronisation
/// point, so that the impulses of a block use the step they were weighted with
/// (`world::multirate`).
pub(crate) fn adapt_step(world: &mut World, shortcuts: &Shortcuts) {
    let v = world.live_approach_speed_bound().max(1e-3);
    let dt = (world.contact_time(v) / shortcuts.steps_per_contact).min(shortcuts.dt_max);
    let dt = if world.at_sync() {
        dt
    } else {
        dt.min(world.params().dt)
    };
    world.set_dt(dt);
}

/// The running counts of an impact, and its cost on this machine.
pub(crate) struct Tally {
    pub steps: u64,
    /// Sum over the steps of the active grains (for the mean).
    pub active_sum: f64,
    /// Grains that left the scene over a wall.
    pub grains_left: u32,
    /// Wall seconds spent on this impact before this process took it up.
    wall_before: f64,
    /// When this process took the impact up.
    started: Instant,
    /// The world's list-build counter then.
    list_builds_before: u64,
}

impl Tally {
    /// Counts from zero; the clock started at `started`.
    pub fn new(world: &World, started: Instant) -> Tally {
        Tally {
            steps: 0,
            active_sum: 0.0,
            grains_left: 0,
            wall_before: 0.0,
            started,
            list_builds_before: world.counters().list_builds,
        }
    }

    /// Takes one step of the world at its current step size.
    pub fn step(&mut self, world: &mut World) -> Step {
        let dt = world.params().dt;
        world.step();
        self.steps += 1;
        self.active_sum += world.active_len() as f64;
        let now = world.time();
        Step {
            index: self.steps,
            dt,
            t0: now - dt,
            now,
        }
    }

    /// Wall seconds spent on this impact, over every process that ran it.
    pub fn wall_seconds(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// Neighbour-list builds of the world since this process took the impact up.
    pub fn list_builds(&self, world: &World) -> u64 {
        world.counters().list_builds - self.list_builds_before
    }
}

impl Saved for Tally {
    fn save(&self, e: &mut Encoder) {
        e.u32(self.grains_left);
        e.f64(self.active_sum);
        e.u64(self.steps);
        e.f64(self.wall_seconds());
    }

    fn restore(&mut self, d: &mut Decoder, _grains: usize) -> Result<(), ImpactError> {
        self.grains_left = d.u32()?;
        self.active_sum = d.f64()?;
        self.steps = d.u64()?;
        self.wall_before = d.f64()?;
        Ok(())
    }
}
