//! Grain state, container, neighbour search and the time step.
//!
//! State is kept as structure-of-arrays in "slots"; slots are re-ordered by grid cell at
//! every neighbour-list rebuild for cache locality, so callers address grains by their
//! stable id (`0..len()`, the order they were given in), never by slot.
//!
//! # The step
//! Velocity Verlet with the damping force evaluated at a *predicted* velocity
//! `v(t) + dt a(t)`, which is second-order accurate in the velocity where the usual
//! half-step velocity (as LAMMPS's `fix nve` uses) is only first-order: the error in the
//! restitution coefficient then falls as dt^2 (checked by `validate`).
//!
//! 1. kick-drift pass (per grain): `v += dt/2 a; x += dt v; v_pred = v + dt/2 a`,
//!    tracking the largest displacement since the last list build;
//! 2. rebuild the Verlet list if some grain moved more than half the skin;
//! 3. force-kick pass (per grain, gather over a full neighbour list): `a = F/m - g e_z`,
//!    `v += dt/2 a`.
//!
//! Each pass writes only its own grain's entries and sums forces in list order, so the
//! result is bit-identical on any number of threads. Reductions (energies, maxima) are
//! taken per fixed-size chunk and combined serially in chunk order, for the same reason.

use crate::model::{ContactLaw, ParamError, Params};
use glam::DVec3;
use rayon::prelude::*;
use std::fmt;

/// Grains per parallel work item. Fixed (not derived from the thread count) so that
/// chunked reductions are bit-identical whatever the thread count.
const CHUNK: usize = 512;

/// Worlds this small step serially: rayon's per-pass overhead (~10 us) would dominate.
/// The serial path runs the same per-chunk code, so the bits are the same.
const SERIAL_BELOW: usize = 2 * CHUNK;

/// Fewest time steps that must resolve the shortest contact a scene can produce.
/// At 30 steps per contact the restitution error of the scheme is below 3e-4
/// (see `validate`'s convergence case), well inside the 0.002 the project requires.
pub const MIN_STEPS_PER_CONTACT: f64 = 30.0;

/// The running energy bookkeeping of a world, all in joules.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    /// m g z of every grain (z of its centre).
    pub potential: f64,
    /// Elastic energy stored in grain-grain and grain-wall contacts, (2/5) K delta^{5/2}.
    pub elastic: f64,
    /// Energy removed by the damping of Eq. (4)/(5) and any preparation drag since
    /// tracking was switched on.
    pub dissipated: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential + self.elastic + self.dissipated
    }
}

/// A time step too large for the fastest contact the scene can produce.
#[derive(Clone, Debug, PartialEq)]
pub struct StepTooLarge {
    pub dt: f64,
    pub limit: f64,
    /// Approach speed bound that set the limit [m/s].
    pub speed: f64,
}

impl fmt::Display for StepTooLarge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "time step dt = {:.3e} s is too large: a contact at approach speed {:.2} m/s \
             lasts {:.3e} s and needs dt <= {:.3e} s ({} steps per contact)",
            self.dt,
            self.speed,
            self.limit * MIN_STEPS_PER_CONTACT,
            self.limit,
            MIN_STEPS_PER_CONTACT
        )
    }
}

impl std::error::Error for StepTooLarge {}

/// One contact, for diagnostics (not used by the kernel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub grain: usize,
    /// The partner grain's id, or `None` for the floor or a wall.
    pub partner: Option<usize>,
    pub overlap: f64,
}

/// Counters of the work a world has done.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    pub steps: u64,
    pub list_builds: u64,
    /// Sum over steps of the number of integrated (non-frozen) grains.
    pub grain_steps: u64,
}

/// Cell grid plus full Verlet list in fixed slots per grain.
#[derive(Clone, Debug, Default)]
struct NeighbourList {
    stride: usize,
    count: Vec<u32>,
    list: Vec<u32>,
    /// Positions at the last build (slot order), for the skin criterion.
    anchor: Vec<DVec3>,
    // Scratch for the counting sort by cell.
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    order: Vec<u32>,
}

/// The simulated world: grains in a roofless box with floor z = 0 and walls at
/// x, y = 0 and x, y = `box_side`, up to `wall_height`.
#[derive(Clone, Debug)]
pub struct World {
    params: Params,
    gg: ContactLaw,
    gw: ContactLaw,
    /// Artificial drag rate gamma [1/s] (force -gamma m v) used only while preparing beds.
    drag: f64,
    track_energy: bool,
    pos: Vec<DVec3>,
    vel: Vec<DVec3>,
    acc: Vec<DVec3>,
    vpred: Vec<DVec3>,
    /// Dissipative force (Eq. 4/5 damping plus preparation drag) on each grain at the
    /// last force evaluation; kept only while energy is tracked.
    fdiss: Vec<DVec3>,
    frozen: Vec<bool>,
    n_frozen: usize,
    ids: Vec<u32>,
    slot_of: Vec<u32>,
    nl: NeighbourList,
    list_valid: bool,
    time: f64,
    counters: Counters,
    dissipated: f64,
    chunk_scratch: Vec<f64>,
    chunk_work: Vec<f64>,
    // Permutation scratch, kept to stay allocation-free in the step.
    scratch_v3: Vec<DVec3>,
    scratch_bool: Vec<bool>,
    scratch_u32: Vec<u32>,
}

impl World {
    /// A world holding grains at `positions` with `velocities` (same length), ids in
    /// the given order. Forces are evaluated at once, so the state is ready to step.
    pub fn new(
        params: Params,
        positions: Vec<DVec3>,
        velocities: Vec<DVec3>,
    ) -> Result<World, ParamError> {
        params.validate()?;
        assert_eq!(positions.len(), velocities.len());
        let n = positions.len();
        let mut w = World {
            gg: params.grain_grain(),
            gw: params.grain_wall(),
            params,
            drag: 0.0,
            track_energy: false,
            acc: vec![DVec3::ZERO; n],
            vpred: velocities.clone(),
            fdiss: vec![DVec3::ZERO; n],
            pos: positions,
            vel: velocities,
            frozen: vec![false; n],
            n_frozen: 0,
            ids: (0..n as u32).collect(),
            slot_of: (0..n as u32).collect(),
            nl: NeighbourList {
                stride: 16,
                ..Default::default()
            },
            list_valid: false,
            time: 0.0,
            counters: Counters::default(),
            dissipated: 0.0,
            chunk_scratch: Vec::new(),
            chunk_work: Vec::new(),
            scratch_v3: Vec::new(),
            scratch_bool: Vec::new(),
            scratch_u32: Vec::new(),
        };
        w.refresh_forces();
        Ok(w)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn counters(&self) -> Counters {
        self.counters
    }
    pub fn grain_grain_law(&self) -> ContactLaw {
        self.gg
    }
    pub fn grain_wall_law(&self) -> ContactLaw {
        self.gw
    }

    /// Adds a grain; returns its id. The neighbour list is rebuilt before the next force.
    pub fn add_grain(&mut self, position: DVec3, velocity: DVec3) -> usize {
        let id = self.pos.len();
        self.pos.push(position);
        self.vel.push(velocity);
        self.vpred.push(velocity);
        self.acc.push(DVec3::ZERO);
        self.fdiss.push(DVec3::ZERO);
        self.frozen.push(false);
        self.ids.push(id as u32);
        self.slot_of.push(id as u32);
        self.refresh_forces();
        id
    }

    fn slot(&self, id: usize) -> usize {
        self.slot_of[id] as usize
    }
    pub fn position(&self, id: usize) -> DVec3 {
        self.pos[self.slot(id)]
    }
    pub fn velocity(&self, id: usize) -> DVec3 {
        self.vel[self.slot(id)]
    }
    pub fn set_velocity(&mut self, id: usize, v: DVec3) {
        let s = self.slot(id);
        self.vel[s] = v;
        self.vpred[s] = v + self.params.dt * 0.5 * self.acc[s];
        self.refresh_forces();
    }
    /// A frozen grain is not integrated: it stays where it is, at rest, and acts on
    /// its neighbours like a fixed obstacle.
    pub fn set_frozen(&mut self, id: usize, frozen: bool) {
        let s = self.slot(id);
        if self.frozen[s] != frozen {
            self.n_frozen = if frozen {
                self.n_frozen + 1
            } else {
                self.n_frozen - 1
            };
        }
        self.frozen[s] = frozen;
        if frozen {
            self.vel[s] = DVec3::ZERO;
            self.vpred[s] = DVec3::ZERO;
        }
        self.refresh_forces();
    }
    /// Positions indexed by grain id.
    pub fn positions(&self) -> Vec<DVec3> {
        (0..self.len()).map(|id| self.position(id)).collect()
    }
    /// Velocities indexed by grain id.
    pub fn velocities(&self) -> Vec<DVec3> {
        (0..self.len()).map(|id| self.velocity(id)).collect()
    }

    /// Switches the dissipative force of Eq. (4)/(5) off (undamped Hertz) or back on.
    pub fn set_damping(&mut self, on: bool) {
        self.gg = if on {
            self.params.grain_grain()
        } else {
            self.params.grain_grain().undamped()
        };
        self.gw = if on {
            self.params.grain_wall()
        } else {
            self.params.grain_wall().undamped()
        };
        self.refresh_forces();
    }

    /// Replaces the parameters (stiffness ramp during bed preparation, another step).
    pub fn set_params(&mut self, params: Params) -> Result<(), ParamError> {
        params.validate()?;
        let skin_changed = params.skin != self.params.skin;
        self.gg = params.grain_grain();
        self.gw = params.grain_wall();
        self.params = params;
        if skin_changed {
            self.list_valid = false;
        }
        self.refresh_forces();
        Ok(())
    }

    /// Artificial drag -gamma m v on every grain (bed preparation only; 0 = off).
    pub fn set_drag(&mut self, gamma: f64) {
        self.drag = gamma;
        self.refresh_forces();
    }

    /// Starts (or restarts from zero) the integration of dissipated energy.
    pub fn track_energy(&mut self, on: bool) {
        self.track_energy = on;
        self.dissipated = 0.0;
        self.refresh_forces();
    }

    /// Largest speed of any grain.
    pub fn max_speed(&self) -> f64 {
        self.chunked_max(|w, s| w.vel[s].length_squared()).sqrt()
    }

    /// Kinetic energy of all grains.
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.params.mass * self.chunked_sum(|w, s| w.vel[s].length_squared())
    }

    /// Full energy bookkeeping at the current state.
    pub fn energy(&self) -> Energy {
        let m = self.params.mass;
        let g = self.params.gravity;
        let elastic = self.chunked_sum(|w, s| {
            let mut e = 0.0;
            w.for_each_overlap(s, |partner, delta| {
                e += match partner {
                    // each grain-grain pair appears twice in the full list
                    Some(_) => 0.5 * w.gg.elastic_energy(delta),
                    None => w.gw.elastic_energy(delta),
                };
            });
            e
        });
        Energy {
            kinetic: self.kinetic_energy(),
            potential: m * g * self.chunked_sum(|w, s| w.pos[s].z),
            elastic,
            dissipated: self.dissipated,
        }
    }

    /// Every current contact (grain-grain pairs once, lower id first).
    pub fn contacts(&self) -> Vec<Contact> {
        let mut out = Vec::new();
        for s in 0..self.len() {
            let id = self.ids[s] as usize;
            self.for_each_overlap(s, |partner, overlap| {
                let partner = partner.map(|ps| self.ids[ps] as usize);
                if partner.is_none_or(|p| p > id) {
                    out.push(Contact {
                        grain: id,
                        partner,
                        overlap,
                    });
                }
            });
        }
        out.sort_by_key(|c| (c.grain, c.partner));
        out
    }

    /// Upper bound on the approach speed of any contact the scene can produce now:
    /// the two largest grain speeds added (a head-on meeting), plus what gravity can
    /// add by a fall from the highest grain to the floor.
    pub fn approach_speed_bound(&self) -> f64 {
        let (mut s1, mut s2) = (0.0_f64, 0.0_f64);
        let mut zmax = 0.0_f64;
        for s in 0..self.len() {
            let v = self.vel[s].length();
            if v > s1 {
                s2 = s1;
                s1 = v;
            } else if v > s2 {
                s2 = v;
            }
            zmax = zmax.max(self.pos[s].z);
        }
        s1 + s2 + (2.0 * self.params.gravity * zmax.max(0.0)).sqrt()
    }

    /// Refuses a step too large for the fastest contact the scene can produce
    /// ([`World::approach_speed_bound`], grain-grain, the shortest pairing).
    pub fn check_step(&self) -> Result<(), StepTooLarge> {
        let speed = self.approach_speed_bound().max(1e-3);
        let limit = self.gg.hertz_contact_time(speed) / MIN_STEPS_PER_CONTACT;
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

    /// Advances `n` steps.
    pub fn run(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Advances one time step (see the module docs).
    pub fn step(&mut self) {
        let dt = self.params.dt;
        let max_disp2 = self.kick_drift(dt);
        if !self.list_valid || 4.0 * max_disp2 > self.params.skin * self.params.skin {
            self.rebuild();
        }
        self.force_kick(dt, true);
        self.time += dt;
        self.counters.steps += 1;
    }

    /// Recomputes accelerations at the current state without moving anything (after
    /// an external change to the state or the parameters).
    fn refresh_forces(&mut self) {
        self.rebuild();
        for s in 0..self.len() {
            self.vpred[s] = self.vel[s];
        }
        self.force_kick(self.params.dt, false);
    }

    /// Pass 1: half kick, drift, velocity prediction. Returns the largest squared
    /// displacement since the last list build.
    fn kick_drift(&mut self, dt: f64) -> f64 {
        let n = self.len();
        self.chunk_scratch.resize(n.div_ceil(CHUNK), 0.0);
        self.chunk_work.resize(n.div_ceil(CHUNK), 0.0);
        let half = 0.5 * dt;
        let anchor = &self.nl.anchor;
        let fdiss = &self.fdiss;
        let list_valid = self.list_valid;
        let track = self.track_energy;
        let body = |c: usize,
                    pos: &mut [DVec3],
                    vel: &mut [DVec3],
                    vpred: &mut [DVec3],
                    acc: &[DVec3],
                    frozen: &[bool]|
         -> (f64, f64) {
            let mut m = 0.0_f64;
            let mut work = 0.0;
            for k in 0..pos.len() {
                if frozen[k] {
                    continue;
                }
                let v = vel[k] + half * acc[k];
                if track {
                    work += 0.5 * half * fdiss[c * CHUNK + k].dot(vel[k] + v);
                }
                let x = pos[k] + dt * v;
                vel[k] = v;
                pos[k] = x;
                vpred[k] = v + half * acc[k];
                if list_valid {
                    m = m.max((x - anchor[c * CHUNK + k]).length_squared());
                }
            }
            (m, work)
        };
        if n <= SERIAL_BELOW {
            for (c, ((((((pos, vel), vpred), acc), frozen), out), wk)) in self
                .pos
                .chunks_mut(CHUNK)
                .zip(self.vel.chunks_mut(CHUNK))
                .zip(self.vpred.chunks_mut(CHUNK))
                .zip(self.acc.chunks(CHUNK))
                .zip(self.frozen.chunks(CHUNK))
                .zip(self.chunk_scratch.iter_mut())
                .zip(self.chunk_work.iter_mut())
                .enumerate()
            {
                (*out, *wk) = body(c, pos, vel, vpred, acc, frozen);
            }
        } else {
            self.pos
                .par_chunks_mut(CHUNK)
                .zip(self.vel.par_chunks_mut(CHUNK))
                .zip(self.vpred.par_chunks_mut(CHUNK))
                .zip(self.acc.par_chunks(CHUNK))
                .zip(self.frozen.par_chunks(CHUNK))
                .zip(self.chunk_scratch.par_iter_mut())
                .zip(self.chunk_work.par_iter_mut())
                .enumerate()
                .for_each(|(c, ((((((pos, vel), vpred), acc), frozen), out), wk))| {
                    (*out, *wk) = body(c, pos, vel, vpred, acc, frozen);
                });
        }
        if track {
            self.dissipated -= self.chunk_work.iter().sum::<f64>();
        }
        self.chunk_scratch.iter().fold(0.0, |a, &b| a.max(b))
    }

    /// Pass 2: forces at (x, v_pred), accelerations, and (if `kick`) the second half kick.
    fn force_kick(&mut self, dt: f64, kick: bool) {
        let n = self.len();
        self.chunk_scratch.resize(n.div_ceil(CHUNK), 0.0);
        let ctx = ForceCtx {
            pos: &self.pos,
            vpred: &self.vpred,
            frozen: &self.frozen,
            nl_count: &self.nl.count,
            nl_list: &self.nl.list,
            stride: self.nl.stride,
            gg: self.gg,
            gw: self.gw,
            two_r: 2.0 * self.params.radius,
            radius: self.params.radius,
            side: self.params.box_side,
            wall_height: self.params.wall_height,
            inv_mass: 1.0 / self.params.mass,
            mass: self.params.mass,
            gravity: self.params.gravity,
            drag: self.drag,
        };
        let half = 0.5 * dt;
        let track = self.track_energy;
        // With tracking, the work of the dissipative force in each half kick is taken
        // exactly as the kick applies it: dt/2 F_d . (v_before + v_after) / 2. (The
        // first half kick's share is taken in `kick_drift`.)
        let body = |c: usize, acc: &mut [DVec3], vel: &mut [DVec3], fdiss: &mut [DVec3]| -> f64 {
            let mut work = 0.0;
            for k in 0..acc.len() {
                let s = c * CHUNK + k;
                if ctx.frozen[s] {
                    acc[k] = DVec3::ZERO;
                    continue;
                }
                if track {
                    let (a, fd) = ctx.acceleration::<true>(s);
                    if kick {
                        let v_new = vel[k] + half * a;
                        work += 0.5 * half * fd.dot(vel[k] + v_new);
                        vel[k] = v_new;
                    }
                    fdiss[k] = fd;
                    acc[k] = a;
                } else {
                    let (a, _) = ctx.acceleration::<false>(s);
                    acc[k] = a;
                    if kick {
                        vel[k] += half * a;
                    }
                }
            }
            work
        };
        if n <= SERIAL_BELOW {
            for (c, (((acc, vel), fdiss), out)) in self
                .acc
                .chunks_mut(CHUNK)
                .zip(self.vel.chunks_mut(CHUNK))
                .zip(self.fdiss.chunks_mut(CHUNK))
                .zip(self.chunk_scratch.iter_mut())
                .enumerate()
            {
                *out = body(c, acc, vel, fdiss);
            }
        } else {
            self.acc
                .par_chunks_mut(CHUNK)
                .zip(self.vel.par_chunks_mut(CHUNK))
                .zip(self.fdiss.par_chunks_mut(CHUNK))
                .zip(self.chunk_scratch.par_iter_mut())
                .enumerate()
                .for_each(|(c, (((acc, vel), fdiss), out))| *out = body(c, acc, vel, fdiss));
        }
        if track && kick {
            // The work is negative: energy leaves through the dissipative forces.
            self.dissipated -= self.chunk_scratch.iter().sum::<f64>();
        }
        if kick {
            self.counters.grain_steps += (n - self.n_frozen) as u64;
        }
    }

    /// Rebuilds the neighbour list now (for benchmarks; the step rebuilds on its own
    /// when a grain has moved half the skin).
    pub fn rebuild_neighbour_list(&mut self) {
        self.rebuild();
    }

    /// Sorts grains by cell and rebuilds every grain's neighbour list.
    fn rebuild(&mut self) {
        let n = self.len();
        self.counters.list_builds += 1;
        let cutoff = 2.0 * self.params.radius + self.params.skin;
        let inv_cell = 1.0 / cutoff;
        let side = self.params.box_side;
        let ncx = ((side / cutoff).floor() as usize).max(1);
        let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in &self.pos {
            zmin = zmin.min(p.z);
            zmax = zmax.max(p.z);
        }
        if n == 0 {
            zmin = 0.0;
            zmax = 0.0;
        }
        let ncz = (((zmax - zmin) * inv_cell).floor() as usize + 1).max(1);
        // Cell edge side/ncx >= cutoff, so a contact partner is in one of the 27
        // surrounding cells; grains outside the box clamp into the edge cells, which
        // keeps the search complete (clamping never separates neighbouring cells).
        let edge = side / ncx as f64;
        let cell_of = |p: DVec3| -> (usize, usize, usize) {
            let cx = ((p.x / edge).floor().max(0.0) as usize).min(ncx - 1);
            let cy = ((p.y / edge).floor().max(0.0) as usize).min(ncx - 1);
            let cz = ((((p.z - zmin) / edge).floor()).max(0.0) as usize).min(ncz - 1);
            (cx, cy, cz)
        };
        let ncells = ncx * ncx * ncz;
        // Counting sort by cell (z-major so layers stay contiguous).
        let nl = &mut self.nl;
        nl.cell_of.resize(n, 0);
        nl.cell_start.clear();
        nl.cell_start.resize(ncells + 1, 0);
        for s in 0..n {
            let (cx, cy, cz) = cell_of(self.pos[s]);
            let c = (cz * ncx + cy) * ncx + cx;
            nl.cell_of[s] = c as u32;
            nl.cell_start[c + 1] += 1;
        }
        for c in 0..ncells {
            nl.cell_start[c + 1] += nl.cell_start[c];
        }
        nl.order.resize(n, 0);
        {
            let mut fill = std::mem::take(&mut self.scratch_u32);
            fill.clear();
            fill.extend_from_slice(&nl.cell_start[..ncells]);
            for s in 0..n {
                let c = nl.cell_of[s] as usize;
                nl.order[fill[c] as usize] = s as u32;
                fill[c] += 1;
            }
            self.scratch_u32 = fill;
        }
        self.apply_order();
        // Neighbour lists, one grain at a time in parallel (each writes only its row).
        let nl = &mut self.nl;
        loop {
            let stride = nl.stride;
            nl.count.resize(n, 0);
            nl.list.resize(n * stride, 0);
            let pos = &self.pos;
            let cell_start = &nl.cell_start;
            let cut2 = cutoff * cutoff;
            let overflow = nl
                .list
                .par_chunks_mut(stride * CHUNK)
                .zip(nl.count.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, (rows, counts))| {
                    let mut worst = 0usize;
                    for k in 0..counts.len() {
                        let s = c * CHUNK + k;
                        let p = pos[s];
                        let (cx, cy, cz) = cell_of(p);
                        let row = &mut rows[k * stride..(k + 1) * stride];
                        let mut cnt = 0usize;
                        for z in cz.saturating_sub(1)..=(cz + 1).min(ncz - 1) {
                            for y in cy.saturating_sub(1)..=(cy + 1).min(ncx - 1) {
                                let base = (z * ncx + y) * ncx;
                                let lo = base + cx.saturating_sub(1);
                                let hi = base + (cx + 1).min(ncx - 1);
                                // Cells lo..=hi are contiguous in the sorted order.
                                let start = cell_start[lo] as usize;
                                let end = cell_start[hi + 1] as usize;
                                for t in start..end {
                                    if t != s && (pos[t] - p).length_squared() < cut2 {
                                        if cnt < stride {
                                            row[cnt] = t as u32;
                                        }
                                        cnt += 1;
                                    }
                                }
                            }
                        }
                        counts[k] = cnt.min(stride) as u32;
                        worst = worst.max(cnt);
                    }
                    worst
                })
                .max()
                .unwrap_or(0);
            if overflow <= stride {
                break;
            }
            nl.stride = overflow.next_multiple_of(4);
        }
        nl.anchor.clear();
        nl.anchor.extend_from_slice(&self.pos);
        self.list_valid = true;
    }

    /// Permutes every per-slot array so slot k holds what slot `order[k]` held.
    fn apply_order(&mut self) {
        let n = self.len();
        let order = &self.nl.order;
        for arr in [
            &mut self.pos,
            &mut self.vel,
            &mut self.acc,
            &mut self.vpred,
            &mut self.fdiss,
        ] {
            self.scratch_v3.clear();
            self.scratch_v3
                .extend(order.iter().map(|&o| arr[o as usize]));
            std::mem::swap(arr, &mut self.scratch_v3);
        }
        self.scratch_bool.clear();
        self.scratch_bool
            .extend(order.iter().map(|&o| self.frozen[o as usize]));
        std::mem::swap(&mut self.frozen, &mut self.scratch_bool);
        self.scratch_u32.clear();
        self.scratch_u32
            .extend(order.iter().map(|&o| self.ids[o as usize]));
        std::mem::swap(&mut self.ids, &mut self.scratch_u32);
        for s in 0..n {
            self.slot_of[self.ids[s] as usize] = s as u32;
        }
    }

    /// Calls `f(partner_slot or None for a wall, overlap)` for each contact of slot s.
    fn for_each_overlap(&self, s: usize, mut f: impl FnMut(Option<usize>, f64)) {
        let p = self.pos[s];
        let two_r = 2.0 * self.params.radius;
        let cnt = self.nl.count[s] as usize;
        for &t in &self.nl.list[s * self.nl.stride..s * self.nl.stride + cnt] {
            let d = (p - self.pos[t as usize]).length();
            if d < two_r {
                f(Some(t as usize), two_r - d);
            }
        }
        for_each_wall(
            p,
            self.params.radius,
            self.params.box_side,
            self.params.wall_height,
            |_, delta| f(None, delta),
        );
    }

    fn chunked_sum(&self, f: impl Fn(&World, usize) -> f64 + Sync) -> f64 {
        let n = self.len();
        let parts: Vec<f64> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                (c * CHUNK..((c + 1) * CHUNK).min(n))
                    .map(|s| f(self, s))
                    .sum()
            })
            .collect();
        parts.iter().sum()
    }

    fn chunked_max(&self, f: impl Fn(&World, usize) -> f64 + Sync) -> f64 {
        let n = self.len();
        (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                (c * CHUNK..((c + 1) * CHUNK).min(n))
                    .map(|s| f(self, s))
                    .fold(0.0, f64::max)
            })
            .reduce(|| 0.0, f64::max)
    }
}

/// Calls `f(outward normal into the grain, overlap)` for the floor and each side wall
/// the grain at `p` overlaps. Walls are planes of zero thickness: a grain whose centre
/// is beyond a wall's plane (it left over the top) feels nothing from it. Side walls
/// stop at `wall_height`: above it a grain's centre has cleared the wall (the wall's
/// top edge is not modelled).
#[inline(always)]
fn for_each_wall(p: DVec3, r: f64, side: f64, wall_height: f64, mut f: impl FnMut(DVec3, f64)) {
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

/// Read-only view the force kernel needs.
struct ForceCtx<'a> {
    pos: &'a [DVec3],
    vpred: &'a [DVec3],
    frozen: &'a [bool],
    nl_count: &'a [u32],
    nl_list: &'a [u32],
    stride: usize,
    gg: ContactLaw,
    gw: ContactLaw,
    two_r: f64,
    radius: f64,
    side: f64,
    wall_height: f64,
    inv_mass: f64,
    mass: f64,
    gravity: f64,
    drag: f64,
}

impl ForceCtx<'_> {
    /// Acceleration of slot s: Eq. (1) with the contact forces of Eqs. (2), (4), (5).
    /// With TRACK, also returns the dissipative part of the force (damping and drag).
    #[inline(always)]
    fn acceleration<const TRACK: bool>(&self, s: usize) -> (DVec3, DVec3) {
        let xi = self.pos[s];
        let vi = self.vpred[s];
        let mut f = DVec3::ZERO;
        let mut fd = DVec3::ZERO;
        let cnt = self.nl_count[s] as usize;
        let row = &self.nl_list[s * self.stride..s * self.stride + cnt];
        let (k, c) = (self.gg.hertz, self.gg.damping);
        for &t in row {
            let t = t as usize;
            let d = xi - self.pos[t];
            let d2 = d.length_squared();
            if d2 < self.two_r * self.two_r {
                let dist = d2.sqrt();
                let n = d / dist;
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
        }
        // Eq. (5): floor and walls, the r_j -> infinity limit.
        let gw = self.gw;
        for_each_wall(xi, self.radius, self.side, self.wall_height, |n, delta| {
            let sd = delta.sqrt();
            let damp = gw.damping * sd.sqrt() * vi.dot(n);
            f += n * (gw.hertz * delta * sd - damp);
            if TRACK {
                fd -= n * damp;
            }
        });
        if self.drag > 0.0 {
            let drag = self.drag * self.mass * vi;
            f -= drag;
            if TRACK {
                fd -= drag;
            }
        }
        (f * self.inv_mass - DVec3::new(0.0, 0.0, self.gravity), fd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_grains(v: f64) -> World {
        let p = Params {
            gravity: 0.0,
            ..Params::default()
        };
        let r = p.radius;
        let c = DVec3::new(0.175, 0.175, 0.1);
        World::new(
            p,
            vec![c - DVec3::X * (r + 1e-4), c + DVec3::X * (r + 1e-4)],
            vec![DVec3::X * v / 2.0, -DVec3::X * v / 2.0],
        )
        .unwrap()
    }

    #[test]
    fn ids_survive_resorting() {
        let mut w = two_grains(2.0);
        let before = w.position(0);
        w.run(10);
        assert!(w.position(0).x > before.x);
        assert!(w.position(0).x < w.position(1).x);
    }

    #[test]
    fn momentum_is_conserved_in_a_pair_collision() {
        let mut w = two_grains(10.0);
        w.run(400);
        let p = w.velocity(0) + w.velocity(1);
        // Pair forces are equal and opposite up to rounding of ~1e-16 relative.
        assert!(p.length() < 1e-12, "{p}");
    }

    #[test]
    fn step_check_names_step_limit_and_speed() {
        let mut w = two_grains(40.0);
        let mut p = w.params().clone();
        p.dt = 5e-6;
        w.set_params(p).unwrap();
        let e = w.check_step().unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("5.000e-6") && msg.contains("m/s"), "{msg}");
        assert!(e.limit < 1e-6 && e.speed >= 40.0);
    }
}
