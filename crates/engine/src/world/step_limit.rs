//! How large a step may be: the approach-speed bounds that set it (the refusal rule
//! over the whole scene, and the live bound over the contacts that can close before
//! the next list build, which the adaptive step follows).

use super::integration::chunked_max;
use super::snapshot_error::SnapshotError;
use super::World;
use crate::store::{Decoder, Encoder};
use thiserror::Error;

/// Fewest time steps that must resolve the shortest contact a scene can produce.
/// At 30 steps per contact the restitution error of the scheme is below 3e-4
/// (see `validate`'s convergence case), well inside the 0.002 the project requires.
pub const MIN_STEPS_PER_CONTACT: f64 = 30.0;

/// A time step too large for the fastest contact the scene can produce.
#[derive(Clone, Debug, PartialEq, Error)]
#[error(
    "time step dt = {dt:.3e} s is too large: a contact at approach speed {speed:.2} m/s \
     lasts {:.3e} s and needs dt <= {limit:.3e} s ({} steps per contact)",
    .limit * MIN_STEPS_PER_CONTACT,
    MIN_STEPS_PER_CONTACT
)]
pub struct StepTooLarge {
    pub dt: f64,
    pub limit: f64,
    /// Approach speed bound that set the limit (m/s).
    pub speed: f64,
}

/// Whether each force pass also takes the live approach-speed bound (see
/// [`World::live_approach_speed_bound`]), and its square from the last pass. A
/// snapshot stores the number: after a sleep it cannot be recomputed (the sleeper's
/// predicted velocity has since been zeroed).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct LiveBound {
    pub(super) track: bool,
    pub(super) bound2: f64,
}

impl LiveBound {
    pub(super) fn encode(&self, e: &mut Encoder) {
        e.bool(self.track);
        e.f64(self.bound2);
    }

    pub(super) fn decode(d: &mut Decoder) -> Result<LiveBound, SnapshotError> {
        Ok(LiveBound {
            track: d.bool()?,
            bound2: d.f64()?,
        })
    }
}

impl World {
    /// Largest speed of any grain.
    pub fn max_speed(&self) -> f64 {
        let vel = &self.grains.vel;
        chunked_max(self.grains.n_active, |s| vel[s].length_squared()).sqrt()
    }

    /// Largest speed at which any live contact can close before the next list build:
    /// over every active grain, its speed relative to each grain in its list (a pair
    /// outside the lists cannot touch before a rebuild, and a pair not in contact keeps
    /// its relative velocity, gravity acting on both alike), and its own speed when it is
    /// within the skin of the floor or a wall. Grains in free flight far from anything
    /// add nothing, so the adaptive step follows the stiffest live contact rather than
    /// the fastest grain ([`World::approach_speed_bound`] stays the refusal rule).
    ///
    /// The speeds are those the last force evaluation used, the predicted velocities
    /// `v_pred` (they differ from the step's end velocities by dt/2 times the change in
    /// acceleration over the step, a fraction of 1/30 of a contact's velocity change
    /// at the step's own limit). That lets the force pass take the bound on the way,
    /// from the gathers it does anyway, while [`World::track_live_bound`] is on (a pass
    /// of its own over the lists cost a fifth of an impact's step); otherwise a pass
    /// of its own gives the same number.
    pub fn live_approach_speed_bound(&self) -> f64 {
        if self.bound.track {
            self.bound.bound2
        } else {
            self.bound2_pass()
        }
        .sqrt()
    }

    /// The squared live bound by a pass of its own (what the force pass takes on the
    /// way); the max is exact in any order, so the two give the same bits.
    pub(super) fn bound2_pass(&self) -> f64 {
        let g = self.gather();
        chunked_max(self.grains.n_active, |s| g.bound2(s))
    }

    /// Has every force pass take the live bound on the way (see
    /// [`World::live_approach_speed_bound`]); takes it now.
    pub fn track_live_bound(&mut self, on: bool) {
        self.bound.track = on;
        self.bound.bound2 = self.bound2_pass();
    }

    /// Upper bound on the approach speed of any contact the scene can produce now:
    /// the two largest grain speeds added (a head-on meeting), plus what gravity can
    /// add by a fall from the highest grain to the floor.
    pub fn approach_speed_bound(&self) -> f64 {
        let (mut s1, mut s2) = (0.0_f64, 0.0_f64);
        let mut zmax = 0.0_f64;
        for s in 0..self.grains.n_active {
            let v = self.grains.vel[s].length();
            if v > s1 {
                s2 = s1;
                s1 = v;
            } else if v > s2 {
                s2 = v;
            }
            zmax = zmax.max(self.grains.pos[s].z);
        }
        s1 + s2 + (2.0 * self.params.gravity * zmax.max(0.0)).sqrt()
    }

    /// Refuses a step too large for the fastest contact the scene can produce
    /// ([`World::approach_speed_bound`], grain-grain, the shortest pairing).
    pub fn check_step(&self) -> Result<(), StepTooLarge> {
        let speed = self.approach_speed_bound().max(1e-3);
        let limit = self.forces.contact_time(speed) / MIN_STEPS_PER_CONTACT;
        if self.params.dt > limit {
            Err(StepTooLarge {
                dt: self.params.dt,
                limit,
                speed,
            })
        } else {
            Ok(())
        }
    }
}
