//! Integration: the kick-drift pass of the velocity-Verlet step (the force-kick pass
//! that closes it is in `forces`), and the chunked reductions whose bits do not depend
//! on the thread count.

use super::chunks::{for_each_chunk, ChunkBody};
use super::{World, CHUNK};
use glam::DVec3;
use rayon::prelude::*;

/// One result per chunk of a pass, combined serially in chunk order afterwards.
#[derive(Clone, Debug, Default)]
pub(super) struct ChunkResults {
    /// Kick-drift: one [`Drifted`] per chunk.
    pub(super) drift: Vec<Drifted>,
    /// Whether `drift` still describes the slots: the drift's tops hold until the next
    /// change of the slots (a list build or a status change).
    pub(super) tops_hold: bool,
    /// Force-kick: the work of the dissipative forces in the half kick, and the squared
    /// live bound.
    pub(super) kick: Vec<(f64, f64)>,
}

impl World {
    /// Pass 1 over the active grains: half kick, drift, velocity prediction. Returns
    /// the largest squared displacement since the last list build, each scaled to the
    /// half-skin budget (see `neighbours::budget`).
    pub(super) fn kick_drift(&mut self, dt: f64) -> f64 {
        if self.friction.is_some() {
            self.kick_spins(dt);
        }
        let na = self.grains.n_active;
        let out = &mut self.scratch.chunks.drift;
        out.resize(na.div_ceil(CHUNK), Drifted::default());
        let drift = Drift {
            dt,
            half: 0.5 * dt,
            track: self.books.track_energy,
            anchor: &self.lists.anchor,
            scale: &self.lists.drift_scale,
            fdiss: &self.grains.fdiss,
        };
        let parts = (
            &mut self.grains.pos[..na],
            &mut self.grains.vel[..na],
            &mut self.grains.vpred[..na],
            &self.grains.acc[..na],
        );
        for_each_chunk(self.isa, na, parts, out, &drift);
        self.scratch.chunks.tops_hold = true;
        if drift.track {
            self.books.dissipated -= out.iter().map(|d| d.work).sum::<f64>();
        }
        out.iter().fold(0.0, |a, d| a.max(d.move2))
    }

    /// Calls `f(id, position, velocity, acceleration)` for the active grains, in slot
    /// order, skipping chunks of slots whose highest centre the last kick-drift found
    /// below `z_min`: every grain at or above `z_min` is visited, and some below it.
    /// Once the slots have changed since that pass, every active grain is visited.
    pub fn for_each_active_reaching(
        &self,
        z_min: f64,
        mut f: impl FnMut(usize, DVec3, DVec3, DVec3),
    ) {
        let g = &self.grains;
        let na = g.n_active;
        let chunks = &self.scratch.chunks;
        let hold = chunks.tops_hold && chunks.drift.len() == na.div_ceil(CHUNK);
        for c in 0..na.div_ceil(CHUNK) {
            if hold && chunks.drift[c].top < z_min {
                continue;
            }
            for s in c * CHUNK..((c + 1) * CHUNK).min(na) {
                f(g.ids[s] as usize, g.pos[s], g.vel[s], g.acc[s]);
            }
        }
    }

    /// The slots have changed (a list build, a status change): the kick-drift's tops
    /// no longer describe them.
    pub(super) fn forget_tops(&mut self) {
        self.scratch.chunks.tops_hold = false;
    }
}

/// What the kick-drift pass finds in one chunk.
#[derive(Clone, Copy, Debug)]
pub(super) struct Drifted {
    /// The largest squared displacement from the build positions, each scaled to half
    /// the skin's budget.
    move2: f64,
    /// The chunk's share of the dissipative work of the half kick.
    work: f64,
    /// The highest centre (z) after the drift.
    top: f64,
}

impl Default for Drifted {
    fn default() -> Drifted {
        Drifted {
            move2: 0.0,
            work: 0.0,
            top: f64::NEG_INFINITY,
        }
    }
}

/// The settings and read-only inputs of one kick-drift pass.
struct Drift<'a> {
    dt: f64,
    half: f64,
    /// Whether the dissipative work of the half kick is taken.
    track: bool,
    /// Build positions (the skin criterion measures moves from here).
    anchor: &'a [DVec3],
    /// Each slot's factor on its squared move (see `neighbours::budget`).
    scale: &'a [f64],
    /// Dissipative forces of the last force evaluation.
    fdiss: &'a [DVec3],
}

/// One chunk's positions, velocities, predicted velocities and accelerations.
type DriftParts<'s> = (
    &'s mut [DVec3],
    &'s mut [DVec3],
    &'s mut [DVec3],
    &'s [DVec3],
);

impl<'s> ChunkBody<DriftParts<'s>> for Drift<'_> {
    type Out = Drifted;

    /// The kick-drift pass over chunk `c` of the active slots.
    #[inline(always)]
    fn chunk(&self, c: usize, (pos, vel, vpred, acc): DriftParts<'s>) -> Drifted {
        let (dt, half) = (self.dt, self.half);
        let mut m = 0.0_f64;
        let mut work = 0.0;
        let mut top = f64::NEG_INFINITY;
        for k in 0..pos.len() {
            let v = vel[k] + half * acc[k];
            if self.track {
                // This half kick's share of the dissipative work (see force_kick).
                work += 0.5 * half * self.fdiss[c * CHUNK + k].dot(vel[k] + v);
            }
            let x = pos[k] + dt * v;
            vel[k] = v;
            pos[k] = x;
            vpred[k] = v + half * acc[k];
            let i = c * CHUNK + k;
            m = m.max((x - self.anchor[i]).length_squared() * self.scale[i]);
            top = top.max(x.z);
        }
        Drifted {
            move2: m,
            work,
            top,
        }
    }
}

/// The sum of `f(slot)` over the first `n` slots, taken per chunk and the chunks'
/// sums added in chunk order.
pub(super) fn chunked_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let parts: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum())
        .collect();
    parts.iter().sum()
}

/// The largest `f(slot)` (at least 0) over the first `n` slots.
pub(super) fn chunked_max(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            (c * CHUNK..((c + 1) * CHUNK).min(n))
                .map(&f)
                .fold(0.0, f64::max)
        })
        .reduce(|| 0.0, f64::max)
}
