//! Book-keeping: the world's clock and work counters, and the energy accounts that
//! close the energy balance (what the damping dissipated, what left the scene).

use super::integration::chunked_sum;
use super::snapshot_error::SnapshotError;
use super::status::Status;
use super::World;
use crate::store::{Decoder, Encoder};

/// The running energy bookkeeping of a world, all in joules.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    /// m g z of every grain in the scene (z of its centre).
    pub potential: f64,
    /// Elastic energy stored in grain-grain and grain-wall contacts, (2/5) K delta^{5/2}.
    pub elastic: f64,
    /// Work done against the damping of Eqs. (4)/(5) and any preparation drag since
    /// tracking was switched on, taken exactly as the integrator's kicks apply it.
    pub dissipated: f64,
    /// Energy taken out of the scene: kinetic + potential energy of grains that left,
    /// and kinetic energy of grains put to sleep.
    pub removed: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential + self.elastic + self.dissipated + self.removed
    }
}

/// Counters of the work a world has done.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    pub steps: u64,
    pub list_builds: u64,
    /// Sum over steps of the number of integrated (active) grains.
    pub grain_steps: u64,
}

/// The world's clock, work counters and energy accounts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Books {
    /// Whether the passes integrate the dissipated energy.
    pub(super) track_energy: bool,
    pub(super) time: f64,
    pub(super) counters: Counters,
    /// See [`Energy::dissipated`] and [`Energy::removed`].
    pub(super) dissipated: f64,
    pub(super) removed: f64,
}

impl Books {
    pub(super) fn encode(&self, e: &mut Encoder) {
        e.bool(self.track_energy);
        e.f64(self.time);
        e.u64(self.counters.steps);
        e.u64(self.counters.list_builds);
        e.u64(self.counters.grain_steps);
        e.f64(self.dissipated);
        e.f64(self.removed);
    }

    pub(super) fn decode(d: &mut Decoder) -> Result<Books, SnapshotError> {
        Ok(Books {
            track_energy: d.bool()?,
            time: d.f64()?,
            counters: Counters {
                steps: d.u64()?,
                list_builds: d.u64()?,
                grain_steps: d.u64()?,
            },
            dissipated: d.f64()?,
            removed: d.f64()?,
        })
    }
}

impl World {
    /// Starts (or restarts from zero) the integration of dissipated energy.
    pub fn track_energy(&mut self, on: bool) {
        self.books.track_energy = on;
        self.books.dissipated = 0.0;
        self.books.removed = 0.0;
        self.refresh_forces();
    }

    /// Kinetic energy of all grains.
    pub fn kinetic_energy(&self) -> f64 {
        let vel = &self.grains.vel;
        0.5 * self.params.mass * chunked_sum(self.grains.n_active, |s| vel[s].length_squared())
    }

    /// Full energy bookkeeping at the current state (a diagnostic: it searches every
    /// contact, sleeping grains' included, on a fresh grid).
    pub fn energy(&self) -> Energy {
        let m = self.params.mass;
        let g = self.params.gravity;
        let mut elastic = 0.0;
        use crate::model::contact::NormalLaw;
        crate::with_laws!(self.forces.laws, |gg, gw| {
            self.for_each_contact_slots(|_, partner, delta| {
                elastic += match partner {
                    Some(_) => gg.elastic_energy(delta),
                    None => gw.elastic_energy(delta),
                };
            })
        });
        let (pos, status) = (&self.grains.pos, &self.grains.status);
        let potential = (0..self.len())
            .filter(|&s| status[s] != Status::Gone)
            .map(|s| pos[s].z)
            .sum::<f64>();
        Energy {
            kinetic: self.kinetic_energy(),
            potential: m * g * potential,
            elastic,
            dissipated: self.books.dissipated,
            removed: self.books.removed,
        }
    }
}
