//! Forces: the one contact law of the paper, Eqs. (2), (4), (5), for grain pairs and
//! for the floor and walls, gathered over each active grain's neighbour list, and the
//! force-kick pass that turns them into accelerations and the step's second half kick.

use super::cpu::{compiled_for_v3, Isa};
use super::neighbours::NeighbourList;
use super::snapshot::SnapshotError;
use super::{World, CHUNK, SERIAL_BELOW};
use crate::model::{ContactLaw, Params};
use crate::store::{Decoder, Encoder};
use glam::DVec3;
use rayon::prelude::*;

/// Contacts filtered per batch in the force kernel (neighbour lists are longer than
/// this only in pathological packings; longer rows are handled in batches).
const FILTER_CAP: usize = 32;

/// The forces in effect: the contact laws of both pairings and the preparation drag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Forces {
    pub(super) grain_grain: ContactLaw,
    pub(super) grain_wall: ContactLaw,
    /// Artificial drag rate gamma (1/s) (force -gamma m v) used only while preparing beds.
    pub(super) drag: f64,
}

/// What [`Forces`] are made of besides the parameters: whether the damping of Eq. (4)
/// is on, and the drag. A snapshot stores this, not the derived laws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ForceSettings {
    pub(super) damped: bool,
    pub(super) drag: f64,
}

impl Forces {
    /// The laws of `params`, damped or not, with the given drag.
    pub(super) fn new(params: &Params, settings: ForceSettings) -> Forces {
        let (gg, gw) = (params.grain_grain(), params.grain_wall());
        let (grain_grain, grain_wall) = if settings.damped {
            (gg, gw)
        } else {
            (gg.undamped(), gw.undamped())
        };
        Forces {
            grain_grain,
            grain_wall,
            drag: settings.drag,
        }
    }

    /// The settings these forces were made of, for `params` (damped when the
    /// grain-grain law is the damped law of `params`).
    pub(super) fn settings(&self, params: &Params) -> ForceSettings {
        ForceSettings {
            damped: self.grain_grain == params.grain_grain(),
            drag: self.drag,
        }
    }
}

impl ForceSettings {
    pub(super) fn encode(&self, e: &mut Encoder) {
        e.bool(self.damped);
        e.f64(self.drag);
    }

    pub(super) fn decode(d: &mut Decoder) -> Result<ForceSettings, SnapshotError> {
        Ok(ForceSettings {
            damped: d.bool()?,
            drag: d.f64()?,
        })
    }
}

/// Calls `f(outward normal into the grain, overlap)` for the floor and each side wall
/// the grain at `p` overlaps. Walls are planes of zero thickness: a grain whose centre
/// is beyond a wall's plane (it left over the top) feels nothing from it. Side walls
/// stop at `wall_height`: above it a grain's centre has cleared the wall (the wall's
/// top edge is not modelled).
#[inline(always)]
pub(super) fn for_each_wall(
    p: DVec3,
    r: f64,
    side: f64,
    wall_height: f64,
    mut f: impl FnMut(DVec3, f64),
) {
    if p.z < r && p.z >= 0.0 {
        f(DVec3::Z, r - p.z);
    }
    if p.z < wall_height {
        if p.x < r && p.x >= 0.0 {
            f(DVec3::X, r - p.x);
        }
        if p.x > side - r && p.x <= side {
            f(DVec3::NEG_X, p.x - (side - r));
        }
        if p.y < r && p.y >= 0.0 {
            f(DVec3::Y, r - p.y);
        }
        if p.y > side - r && p.y <= side {
            f(DVec3::NEG_Y, p.y - (side - r));
        }
    }
}

impl World {
    /// The read-only view the force kernel needs.
    pub(super) fn force_ctx(&self) -> ForceCtx<'_> {
        ForceCtx::new(
            &self.grains.pos,
            &self.grains.vpred,
            &self.lists,
            &self.params,
            &self.forces,
        )
    }

    /// Pass 2 over the active grains: forces at (x, v_pred), accelerations, and (if
    /// `kick`) the second half kick.
    pub(super) fn force_kick(&mut self, dt: f64, kick: bool) {
        if let Some(model) = self.friction {
            return self.force_kick_frictional(model, dt, kick);
        }
        let na = self.grains.n_active;
        let chunks = &mut self.scratch.chunks;
        chunks.work.resize(na.div_ceil(CHUNK), 0.0);
        chunks.bound.resize(na.div_ceil(CHUNK), 0.0);
        // Built from the fields (not `force_ctx`) so the arrays written below stay
        // borrowable.
        let ctx = ForceCtx::new(
            &self.grains.pos,
            &self.grains.vpred,
            &self.lists,
            &self.params,
            &self.forces,
        );
        let pass = KickPass {
            half: 0.5 * dt,
            track: self.books.track_energy,
            bound: self.bound.track,
            kick,
        };
        let v3 = self.isa == Isa::V3;
        let body = |c: usize, acc: &mut [DVec3], vel: &mut [DVec3], fdiss: &mut [DVec3]| {
            ctx.kick_chunk_dispatch(v3, pass, c, acc, vel, fdiss)
        };
        let (acc, vel, fdiss) = (
            &mut self.grains.acc[..na],
            &mut self.grains.vel[..na],
            &mut self.grains.fdiss[..na],
        );
        if na <= SERIAL_BELOW {
            for (c, ((((acc, vel), fdiss), out), b2)) in acc
                .chunks_mut(CHUNK)
                .zip(vel.chunks_mut(CHUNK))
                .zip(fdiss.chunks_mut(CHUNK))
                .zip(chunks.work.iter_mut())
                .zip(chunks.bound.iter_mut())
                .enumerate()
            {
                (*out, *b2) = body(c, acc, vel, fdiss);
            }
        } else {
            acc.par_chunks_mut(CHUNK)
                .zip(vel.par_chunks_mut(CHUNK))
                .zip(fdiss.par_chunks_mut(CHUNK))
                .zip(chunks.work.par_iter_mut())
                .zip(chunks.bound.par_iter_mut())
                .enumerate()
                .for_each(|(c, ((((acc, vel), fdiss), out), b2))| {
                    (*out, *b2) = body(c, acc, vel, fdiss);
                });
        }
        if pass.bound {
            self.bound.bound2 = chunks.bound.iter().fold(0.0, |a, &b| a.max(b));
        }
        if pass.track && kick {
            // The work is negative: energy leaves through the dissipative forces.
            self.books.dissipated -= chunks.work.iter().sum::<f64>();
        }
        if kick {
            self.books.counters.grain_steps += na as u64;
        }
    }
}

/// The settings of one force-kick pass.
#[derive(Clone, Copy)]
struct KickPass {
    /// dt / 2.
    half: f64,
    /// Whether the dissipative force and its work are taken.
    track: bool,
    /// Whether the live bound is taken on the way.
    bound: bool,
    /// Whether the pass applies the second half kick (else it only evaluates).
    kick: bool,
}

/// Read-only view the force kernel needs.
pub(super) struct ForceCtx<'a> {
    pos: &'a [DVec3],
    vpred: &'a [DVec3],
    nl_count: &'a [u32],
    nl_list: &'a [u32],
    stride: usize,
    gg: ContactLaw,
    gw: ContactLaw,
    two_r: f64,
    radius: f64,
    /// r + skin: within this of the floor or a wall a grain's own speed is live.
    near: f64,
    side: f64,
    wall_height: f64,
    inv_mass: f64,
    mass: f64,
    gravity: f64,
    drag: f64,
}

impl<'a> ForceCtx<'a> {
    fn new(
        pos: &'a [DVec3],
        vpred: &'a [DVec3],
        nl: &'a NeighbourList,
        params: &Params,
        forces: &Forces,
    ) -> ForceCtx<'a> {
        ForceCtx {
            pos,
            vpred,
            nl_count: &nl.count,
            nl_list: &nl.list,
            stride: nl.stride,
            gg: forces.grain_grain,
            gw: forces.grain_wall,
            two_r: 2.0 * params.radius,
            radius: params.radius,
            near: params.radius + params.skin,
            side: params.box_side,
            wall_height: params.wall_height,
            inv_mass: 1.0 / params.mass,
            mass: params.mass,
            gravity: params.gravity,
            drag: forces.drag,
        }
    }

    /// [`Self::kick_chunk`] in the compilation `v3` picks ([`Isa`]).
    #[inline(always)]
    fn kick_chunk_dispatch(
        &self,
        v3: bool,
        pass: KickPass,
        c: usize,
        acc: &mut [DVec3],
        vel: &mut [DVec3],
        fdiss: &mut [DVec3],
    ) -> (f64, f64) {
        #[cfg(target_arch = "x86_64")]
        if v3 {
            // SAFETY: v3 says the CPU has every feature kick_chunk_v3 is compiled for.
            return unsafe { self.kick_chunk_v3(pass, c, acc, vel, fdiss) };
        }
        let _ = v3;
        self.kick_chunk(pass, c, acc, vel, fdiss)
    }

    compiled_for_v3! {
        /// [`Self::kick_chunk`] compiled for x86-64-v3.
        unsafe fn kick_chunk_v3(
            &self,
            pass: KickPass,
            c: usize,
            acc: &mut [DVec3],
            vel: &mut [DVec3],
            fdiss: &mut [DVec3]
        ) -> (f64, f64) = kick_chunk
    }

    /// The force-kick pass over chunk `c` of the active slots (`acc`, `vel`, `fdiss`
    /// are that chunk's): accelerations, dissipative forces when tracked, and the half
    /// kick. Returns the chunk's dissipative work and squared live bound. With
    /// tracking, the work of the dissipative force in each half kick is taken exactly
    /// as the kick applies it: dt/2 F_d . (v_before + v_after) / 2. (The first half
    /// kick's share is taken in `kick_drift`.)
    #[inline(always)]
    fn kick_chunk(
        &self,
        pass: KickPass,
        c: usize,
        acc: &mut [DVec3],
        vel: &mut [DVec3],
        fdiss: &mut [DVec3],
    ) -> (f64, f64) {
        let KickPass {
            half,
            track,
            bound,
            kick,
        } = pass;
        let mut work = 0.0;
        let mut bound2 = 0.0_f64;
        for k in 0..acc.len() {
            let s = c * CHUNK + k;
            if track {
                let (a, fd, b2) = if bound {
                    self.acceleration::<true, true>(s)
                } else {
                    self.acceleration::<true, false>(s)
                };
                bound2 = bound2.max(b2);
                if kick {
                    let v_new = vel[k] + half * a;
                    work += 0.5 * half * fd.dot(vel[k] + v_new);
                    vel[k] = v_new;
                }
                fdiss[k] = fd;
                acc[k] = a;
            } else {
                let (a, _, b2) = if bound {
                    self.acceleration::<false, true>(s)
                } else {
                    self.acceleration::<false, false>(s)
                };
                bound2 = bound2.max(b2);
                acc[k] = a;
                if kick {
                    vel[k] += half * a;
                }
            }
        }
        (work, bound2)
    }

    /// The squared speed slot s adds to the live bound on its own, near the floor or
    /// a wall (see [`World::live_approach_speed_bound`]).
    #[inline(always)]
    fn own_bound2(&self, s: usize) -> f64 {
        let (x, near) = (self.pos[s], self.near);
        if x.z < near
            || (x.z < self.wall_height + self.radius
                && (x.x < near || x.y < near || self.side - x.x < near || self.side - x.y < near))
        {
            self.vpred[s].length_squared()
        } else {
            0.0
        }
    }

    /// Slot s's share of the squared live bound, by itself (the force kernel with
    /// BOUND takes the same number on the way).
    pub(super) fn bound2(&self, s: usize) -> f64 {
        let vi = self.vpred[s];
        let row = &self.nl_list[s * self.stride..s * self.stride + self.nl_count[s] as usize];
        row.iter().fold(self.own_bound2(s), |m2, &t| {
            m2.max((vi - self.vpred[t as usize]).length_squared())
        })
    }

    /// Adds to `f` the forces of Eq. (5) at the floor and walls (the r_j -> infinity
    /// limit) and the preparation drag on a grain at `xi` moving at `vi`; with TRACK,
    /// their dissipative parts to `fd`.
    #[inline(always)]
    fn add_walls_and_drag<const TRACK: bool>(
        &self,
        xi: DVec3,
        vi: DVec3,
        f: &mut DVec3,
        fd: &mut DVec3,
    ) {
        let gw = self.gw;
        for_each_wall(xi, self.radius, self.side, self.wall_height, |n, delta| {
            let sd = delta.sqrt();
            let damp = gw.damping * sd.sqrt() * vi.dot(n);
            *f += n * (gw.hertz * delta * sd - damp);
            if TRACK {
                *fd -= n * damp;
            }
        });
        if self.drag > 0.0 {
            let drag = self.drag * self.mass * vi;
            *f -= drag;
            if TRACK {
                *fd -= drag;
            }
        }
    }

    /// Acceleration of slot s: Eq. (1) with the contact forces of Eqs. (2), (4), (5).
    /// With TRACK, also returns the dissipative part of the force (damping and drag);
    /// with BOUND, slot s's share of the squared live bound (else 0).
    #[inline(always)]
    pub(super) fn acceleration<const TRACK: bool, const BOUND: bool>(
        &self,
        s: usize,
    ) -> (DVec3, DVec3, f64) {
        let xi = self.pos[s];
        let vi = self.vpred[s];
        let mut f = DVec3::ZERO;
        let mut fd = DVec3::ZERO;
        let mut m2 = if BOUND { self.own_bound2(s) } else { 0.0 };
        let cnt = self.nl_count[s] as usize;
        let row = &self.nl_list[s * self.stride..s * self.stride + cnt];
        let (k, c) = (self.gg.hertz, self.gg.damping);
        let reach2 = self.two_r * self.two_r;
        // Two phases: a branch-free filter keeps the list entries in contact (about
        // half of them, in no predictable pattern), then the force loop runs over those
        // alone. Contacts keep their list order, so the sum is the same as one loop's.
        let mut hits = [0u32; FILTER_CAP];
        let mut nhit = 0usize;
        for chunk in row.chunks(FILTER_CAP) {
            for &t in chunk {
                let d2 = (xi - self.pos[t as usize]).length_squared();
                if BOUND {
                    m2 = m2.max((vi - self.vpred[t as usize]).length_squared());
                }
                hits[nhit] = t;
                nhit += (d2 < reach2) as usize;
            }
            for &t in &hits[..nhit] {
                let t = t as usize;
                let d = xi - self.pos[t];
                let dist = d.length();
                // One division, not three (DVec3 / f64 divides each component).
                let n = d * (1.0 / dist);
                let delta = self.two_r - dist;
                let v_n = (vi - self.vpred[t]).dot(n);
                let sd = delta.sqrt();
                let damp = c * sd.sqrt() * v_n;
                // Eq. (2) + Eq. (4), magnitude along n (from j to i).
                f += n * (k * delta * sd - damp);
                if TRACK {
                    fd -= n * damp;
                }
            }
            nhit = 0;
        }
        self.add_walls_and_drag::<TRACK>(xi, vi, &mut f, &mut fd);
        (
            f * self.inv_mass - DVec3::new(0.0, 0.0, self.gravity),
            fd,
            m2,
        )
    }
}

impl World {
    /// The elastic force each plane exerts on the grains of the scene, summed over its
    /// contacts: the Hertz force K delta^{3/2} along the plane's normal (Eq. 5 without
    /// its damping) plus, with the friction option, the tangential spring's -k_t xi as
    /// the last step left it. Index 0 is the floor, 1 to 4 the walls at x = 0,
    /// x = side, y = 0 and y = side. The damping terms are left out: they vanish at
    /// rest, where this is read (a diagnostic pass over every grain, not the kernel's).
    pub fn plane_elastic_forces(&self) -> [DVec3; 5] {
        use super::friction::spin::{floor_or_wall_id, FLOOR_ID};
        use super::grains::Status;
        let (g, p) = (&self.grains, &self.params);
        let hertz = self.forces.grain_wall.hertz;
        let mut out = [DVec3::ZERO; 5];
        for s in 0..g.len() {
            if g.status[s] == Status::Gone {
                continue;
            }
            for_each_wall(g.pos[s], p.radius, p.box_side, p.wall_height, |n, delta| {
                let id = floor_or_wall_id(n);
                let plane = (id - FLOOR_ID) as usize;
                out[plane] += n * (hertz * delta * delta.sqrt());
                if let Some(slot) = g.spin.slots.get(s) {
                    let spring = slot.spring(id);
                    out[plane] -= spring.stiffness * spring.xi;
                }
            });
        }
        out
    }
}
