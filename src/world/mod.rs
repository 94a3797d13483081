//! Grain state, container, neighbour search and the time step.
//!
//! State is kept as structure-of-arrays in "slots"; slots are re-ordered at every
//! neighbour-list rebuild (active grains first, each group sorted by grid cell for cache
//! locality) and a woken grain swaps into the slot after the active ones, so callers
//! address grains by their stable id (`0..len()`, the order they were given in), never
//! by slot.
//!
//! # Active set
//! A grain is [`Status::Active`] (integrated), [`Status::Asleep`] (held fixed at rest: it
//! acts on its neighbours like an obstacle and costs nothing), or [`Status::Gone`] (left
//! the scene). Only the active prefix of the slots is stepped, so a step costs what the
//! disturbed region costs, not what the bed costs. Who sleeps and wakes is the caller's
//! policy (see `impact`); the world supplies the state it needs. A wake or a sleep costs
//! a row (the lists are patched, not rebuilt: the splash wakes and sleeps grains a few at
//! a time, thousands of times an impact); a departure rebuilds.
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
//!    `v += dt/2 a`; while the live bound is tracked, it is taken on the way (see
//!    [`World::live_approach_speed_bound`]).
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

/// Contacts filtered per batch in the force kernel (neighbour lists are longer than
/// this only in pathological packings; longer rows are handled in batches).
const FILTER_CAP: usize = 32;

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

/// A time step too large for the fastest contact the scene can produce.
#[derive(Clone, Debug, PartialEq)]
pub struct StepTooLarge {
    pub dt: f64,
    pub limit: f64,
    /// Approach speed bound that set the limit (m/s).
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

/// What a grain is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// Integrated every step.
    Active = 0,
    /// Held fixed at rest; a fixed obstacle to its neighbours.
    Asleep = 1,
    /// Left the scene; takes part in nothing.
    Gone = 2,
}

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
    /// Sum over steps of the number of integrated (active) grains.
    pub grain_steps: u64,
}

/// Uniform cell grid over the box (edge >= the list cutoff), with grains outside the
/// box clamped into the edge cells. Clamping is monotonic and never separates
/// neighbouring cells, so a search of the 27 surrounding cells stays complete.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Grid {
    ncx: usize,
    ncz: usize,
    edge: f64,
    zmin: f64,
}

impl Default for Grid {
    fn default() -> Grid {
        Grid {
            ncx: 1,
            ncz: 1,
            edge: 1.0,
            zmin: 0.0,
        }
    }
}

impl Grid {
    fn new(side: f64, cutoff: f64, zmin: f64, zmax: f64) -> Grid {
        let ncx = ((side / cutoff).floor() as usize).max(1);
        let edge = side / ncx as f64;
        let ncz = ((((zmax - zmin) / edge).floor() as usize) + 1).max(1);
        Grid {
            ncx,
            ncz,
            edge,
            zmin,
        }
    }
    fn cells(&self) -> usize {
        self.ncx * self.ncx * self.ncz
    }
    #[inline]
    fn coords(&self, p: DVec3) -> (usize, usize, usize) {
        let cx = ((p.x / self.edge).floor().max(0.0) as usize).min(self.ncx - 1);
        let cy = ((p.y / self.edge).floor().max(0.0) as usize).min(self.ncx - 1);
        let cz = (((p.z - self.zmin) / self.edge).floor().max(0.0) as usize).min(self.ncz - 1);
        (cx, cy, cz)
    }
    #[inline]
    fn index(&self, p: DVec3) -> usize {
        let (cx, cy, cz) = self.coords(p);
        (cz * self.ncx + cy) * self.ncx + cx
    }
    /// Calls `f(start, end)` for the ranges of `cell_start` covering the 27 cells
    /// around `p` (the x-neighbours of one row are contiguous).
    #[inline]
    fn for_each_near(&self, p: DVec3, cell_start: &[u32], mut f: impl FnMut(usize, usize)) {
        let (cx, cy, cz) = self.coords(p);
        let n = self.ncx;
        for z in cz.saturating_sub(1)..=(cz + 1).min(self.ncz - 1) {
            for y in cy.saturating_sub(1)..=(cy + 1).min(n - 1) {
                let base = (z * n + y) * n;
                let lo = base + cx.saturating_sub(1);
                let hi = base + (cx + 1).min(n - 1);
                f(cell_start[lo] as usize, cell_start[hi + 1] as usize);
            }
        }
    }
}

/// Cell grid plus full Verlet lists (fixed slots per grain) for the active grains.
///
/// Every list is what a search at the *build positions* (`anchor`) gives. A full build
/// re-sorts the slots and takes the current positions as build positions; a wake or a
/// sleep ([`World::set_statuses`]) only moves the grain across the end of the active
/// prefix, keeping its build position (a sleeper moved less than half the skin from it,
/// and moves no more), so the skin criterion stays valid.
#[derive(Clone, Debug, Default)]
struct NeighbourList {
    stride: usize,
    count: Vec<u32>,
    list: Vec<u32>,
    /// Build position of every live slot: where it stood when the rows naming it were
    /// searched. The skin criterion measures the active grains' moves from here.
    anchor: Vec<DVec3>,
    /// The grid of the last build; `cell_start`/`members` index the live slots by cell.
    grid: Grid,
    cell_start: Vec<u32>,
    members: Vec<u32>,
    /// Where each live slot stands in `members` (so a slot swap patches it in O(1)).
    member_of: Vec<u32>,
    /// Sleeping grains in each active row (the wake scan reads only rows that have some).
    sleepers: Vec<u32>,
    // Scratch: sort keys, the permutation, one row, the rows a wake touches.
    key: Vec<u32>,
    order: Vec<u32>,
    row: Vec<u32>,
    touched: Vec<u32>,
}

impl NeighbourList {
    /// Counts each active row's sleeping grains: the live slots past the active prefix.
    fn count_sleepers(&mut self, n_active: usize) {
        let (list, count, stride) = (&self.list, &self.count, self.stride);
        self.sleepers.clear();
        self.sleepers.extend((0..n_active).map(|s| {
            list[s * stride..s * stride + count[s] as usize]
                .iter()
                .filter(|&&t| t as usize >= n_active)
                .count() as u32
        }));
    }
}

/// The simulated world: grains in a roofless box with floor z = 0 and walls at
/// x, y = 0 and x, y = `box_side`, up to `wall_height`.
#[derive(Clone, Debug)]
pub struct World {
    params: Params,
    gg: ContactLaw,
    gw: ContactLaw,
    /// Artificial drag rate gamma (1/s) (force -gamma m v) used only while preparing beds.
    drag: f64,
    track_energy: bool,
    /// Whether each force pass also takes the live approach-speed bound (see
    /// [`World::live_approach_speed_bound`]), and its square from the last pass.
    track_bound: bool,
    bound2: f64,
    pos: Vec<DVec3>,
    vel: Vec<DVec3>,
    acc: Vec<DVec3>,
    vpred: Vec<DVec3>,
    /// Dissipative force (Eq. 4/5 damping plus preparation drag) on each grain at the
    /// last force evaluation; kept only while energy is tracked.
    fdiss: Vec<DVec3>,
    status: Vec<Status>,
    /// Slots `0..n_active` are the active grains.
    n_active: usize,
    ids: Vec<u32>,
    slot_of: Vec<u32>,
    nl: NeighbourList,
    list_valid: bool,
    time: f64,
    counters: Counters,
    dissipated: f64,
    removed: f64,
    chunk_scratch: Vec<f64>,
    chunk_work: Vec<f64>,
    chunk_bound: Vec<f64>,
    // Permutation scratch, kept to stay allocation-free in the step.
    scratch_v3: Vec<DVec3>,
    scratch_status: Vec<Status>,
    scratch_u32: Vec<u32>,
}

impl World {
    /// A world holding grains at `positions` with `velocities` (same length), ids in
    /// the given order, all active. Forces are evaluated at once, so the state is ready
    /// to step.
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
            track_bound: false,
            bound2: 0.0,
            acc: vec![DVec3::ZERO; n],
            vpred: velocities.clone(),
            fdiss: vec![DVec3::ZERO; n],
            pos: positions,
            vel: velocities,
            status: vec![Status::Active; n],
            n_active: n,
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
            removed: 0.0,
            chunk_scratch: Vec::new(),
            chunk_work: Vec::new(),
            chunk_bound: Vec::new(),
            scratch_v3: Vec::new(),
            scratch_status: Vec::new(),
            scratch_u32: Vec::new(),
        };
        w.refresh_forces();
        Ok(w)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Number of grains (every status).
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// Number of active (integrated) grains.
    pub fn active_len(&self) -> usize {
        self.n_active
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

    /// Adds an active grain; returns its id.
    pub fn add_grain(&mut self, position: DVec3, velocity: DVec3) -> usize {
        let id = self.pos.len();
        self.pos.push(position);
        self.vel.push(velocity);
        self.vpred.push(velocity);
        self.acc.push(DVec3::ZERO);
        self.fdiss.push(DVec3::ZERO);
        self.status.push(Status::Active);
        self.ids.push(id as u32);
        self.slot_of.push(id as u32);
        self.refresh_forces();
        id
    }

    /// Centre distance within which two grains share a neighbour-list entry: contact
    /// (2r) plus the skin.
    fn list_cutoff(&self) -> f64 {
        2.0 * self.params.radius + self.params.skin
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
    /// Shortcuts at the current state (zero for grains not active).
    pub fn acceleration(&self, id: usize) -> DVec3 {
        self.acc[self.slot(id)]
    }
    pub fn status(&self, id: usize) -> Status {
        self.status[self.slot(id)]
    }
    pub fn set_velocity(&mut self, id: usize, v: DVec3) {
        let s = self.slot(id);
        self.vel[s] = v;
        self.refresh_forces();
    }
    /// Holds a grain fixed at rest (an obstacle), or releases it.
    pub fn set_frozen(&mut self, id: usize, frozen: bool) {
        let to = if frozen {
            Status::Asleep
        } else {
            Status::Active
        };
        self.set_statuses(&[(id, to)]);
    }

    /// Changes the status of several grains at once. A grain put to sleep stops at rest
    /// (its kinetic energy goes to `Energy::removed`); a woken grain starts at rest with
    /// its acceleration evaluated at once; a gone grain's kinetic and potential energy go
    /// to `Energy::removed`. Wakes and sleeps patch the neighbour lists in place (see
    /// `World::wake_in_place`, `World::sleep_in_place`); a departure rebuilds them.
    pub fn set_statuses(&mut self, changes: &[(usize, Status)]) {
        if changes.is_empty() {
            return;
        }
        let m = self.params.mass;
        let g = self.params.gravity;
        let mut moved = Vec::new();
        let mut departed = false;
        for &(id, to) in changes {
            let s = self.slot(id);
            let from = self.status[s];
            if from == to || from == Status::Gone {
                continue;
            }
            match to {
                Status::Asleep => {
                    self.removed += 0.5 * m * self.vel[s].length_squared();
                    self.vel[s] = DVec3::ZERO;
                }
                Status::Gone => {
                    self.removed += 0.5 * m * self.vel[s].length_squared() + m * g * self.pos[s].z;
                    departed = true;
                }
                Status::Active => {}
            }
            moved.push((id, from, to));
            self.acc[s] = DVec3::ZERO;
            self.vpred[s] = self.vel[s];
            self.fdiss[s] = DVec3::ZERO;
            self.status[s] = to;
        }
        let patched = !departed
            && self.list_valid
            && moved.iter().all(|&(id, from, to)| match (from, to) {
                (Status::Asleep, Status::Active) => self.wake_in_place(id),
                (Status::Active, Status::Asleep) => {
                    self.sleep_in_place(id);
                    true
                }
                _ => false,
            });
        if !patched {
            // Also after a partial patch: the rebuild sorts by status from any order.
            self.rebuild();
        }
        if moved.iter().any(|m| m.2 == Status::Active) {
            // Woken grains need their acceleration before the next half kick; the
            // others keep theirs, so the trajectory is not disturbed.
            let ctx = self.force_ctx();
            let updates: Vec<(usize, DVec3, DVec3)> = moved
                .iter()
                .filter(|m| m.2 == Status::Active)
                .map(|&(id, _, _)| {
                    let s = self.slot_of[id] as usize;
                    // Their rows add nothing new to the live bound: each pair with an
                    // active grain is in that grain's row, and a sleeper was at rest.
                    let (a, fd, _) = ctx.acceleration::<true, false>(s);
                    (s, a, fd)
                })
                .collect();
            for (s, a, fd) in updates {
                self.acc[s] = a;
                self.fdiss[s] = fd;
            }
        }
    }

    /// Collects into `nl.touched` the active rows (slots below `n_active`) that may name
    /// a grain whose build position is `p`: those within a hair more than the cutoff of
    /// it at their own build positions, so that no row is missed by rounding (a
    /// candidate that does not name the grain is left as it is).
    fn collect_rows_near(&mut self, p: DVec3, n_active: usize) {
        let cutoff = self.list_cutoff();
        let reach2 = cutoff * cutoff * (1.0 + 1e-9);
        let nl = &mut self.nl;
        let (anchor, members) = (&nl.anchor, &nl.members);
        nl.grid.for_each_near(p, &nl.cell_start, |a, b| {
            for &t in &members[a..b] {
                if (t as usize) < n_active && (anchor[t as usize] - p).length_squared() < reach2 {
                    nl.touched.push(t);
                }
            }
        });
    }

    /// Swaps everything two live slots hold (state, id, build position, grid entry) and
    /// renames them in the rows collected in `nl.touched` (the rows themselves stay).
    fn swap_slots(&mut self, a: usize, b: usize) {
        let nl = &mut self.nl;
        let (a32, b32) = (a as u32, b as u32);
        for &t in &nl.touched {
            let t = t as usize;
            for e in &mut nl.list[t * nl.stride..t * nl.stride + nl.count[t] as usize] {
                if *e == a32 {
                    *e = b32;
                } else if *e == b32 {
                    *e = a32;
                }
            }
        }
        let (ma, mb) = (nl.member_of[a], nl.member_of[b]);
        nl.members[ma as usize] = b32;
        nl.members[mb as usize] = a32;
        nl.member_of.swap(a, b);
        nl.anchor.swap(a, b);
        for arr in [
            &mut self.pos,
            &mut self.vel,
            &mut self.acc,
            &mut self.vpred,
            &mut self.fdiss,
        ] {
            arr.swap(a, b);
        }
        self.status.swap(a, b);
        self.ids.swap(a, b);
        self.slot_of[self.ids[a] as usize] = a32;
        self.slot_of[self.ids[b] as usize] = b32;
    }

    /// Moves the woken grain `id` (status already `Active`, slot still past the active
    /// prefix) to the first slot after the active ones, without a rebuild: its row is
    /// searched at the build positions (`nl.anchor`: sleepers have not moved since they
    /// slept), so it is the row a build would have given it, and the rows already naming
    /// it stay right; only the grain it trades slots with is renamed. Returns false,
    /// changing nothing, if the row would overflow the stride (the caller rebuilds).
    fn wake_in_place(&mut self, id: usize) -> bool {
        let s = self.slot(id);
        let q = self.n_active;
        debug_assert!(s >= q && self.status[s] == Status::Active);
        let cutoff = self.list_cutoff();
        let cut2 = cutoff * cutoff;
        let nl = &mut self.nl;
        let (anchor, members) = (&nl.anchor, &nl.members);
        let p = anchor[s];
        nl.row.clear();
        nl.grid.for_each_near(p, &nl.cell_start, |a, b| {
            for &t in &members[a..b] {
                if t as usize != s && (anchor[t as usize] - p).length_squared() < cut2 {
                    nl.row.push(t);
                }
            }
        });
        if nl.row.len() > nl.stride {
            return false;
        }
        nl.touched.clear();
        self.collect_rows_near(p, q);
        // Rows naming the woken grain lose a sleeper.
        let nl = &mut self.nl;
        for &t in &nl.touched {
            let t = t as usize;
            if nl.list[t * nl.stride..t * nl.stride + nl.count[t] as usize].contains(&(s as u32)) {
                nl.sleepers[t] -= 1;
            }
        }
        if s != q {
            self.collect_rows_near(self.nl.anchor[q], q);
            let nl = &mut self.nl;
            nl.touched.sort_unstable();
            nl.touched.dedup();
            for e in nl.row.iter_mut() {
                if *e == q as u32 {
                    *e = s as u32;
                }
            }
            self.swap_slots(s, q);
        }
        let nl = &mut self.nl;
        self.n_active = q + 1;
        nl.count.resize(q + 1, 0);
        nl.count[q] = nl.row.len() as u32;
        nl.list.resize((q + 1) * nl.stride, 0);
        nl.list[q * nl.stride..q * nl.stride + nl.row.len()].copy_from_slice(&nl.row);
        nl.sleepers.resize(q + 1, 0);
        nl.sleepers[q] = nl.row.iter().filter(|&&t| t as usize > q).count() as u32;
        true
    }

    /// Moves the grain `id` put to sleep (status already `Asleep`, slot still in the
    /// active prefix) to the first slot after the active ones, without a rebuild: it
    /// keeps its build position (its anchor), so the rows naming it stay right (it moved
    /// less than half the skin from there, and moves no more); its own row is dropped and
    /// the last active grain, which takes its slot, brings its row along.
    fn sleep_in_place(&mut self, id: usize) {
        let u = self.slot(id);
        let l = self.n_active - 1;
        debug_assert!(u <= l && self.status[u] == Status::Asleep);
        self.nl.touched.clear();
        self.collect_rows_near(self.nl.anchor[u], l + 1);
        // Rows naming the new sleeper gain one (its own row is about to go).
        let nl = &mut self.nl;
        for &t in &nl.touched {
            let t = t as usize;
            if t != u
                && nl.list[t * nl.stride..t * nl.stride + nl.count[t] as usize]
                    .contains(&(u as u32))
            {
                nl.sleepers[t] += 1;
            }
        }
        if u != l {
            self.collect_rows_near(self.nl.anchor[l], l + 1);
            let nl = &mut self.nl;
            nl.touched.sort_unstable();
            nl.touched.dedup();
            // Leave the dropped row alone; rename in every other row naming u or l.
            nl.touched.retain(|&t| t as usize != u);
            self.swap_slots(u, l);
            let nl = &mut self.nl;
            let stride = nl.stride;
            nl.list
                .copy_within(l * stride..(l + 1) * stride, u * stride);
            nl.count[u] = nl.count[l];
            nl.sleepers[u] = nl.sleepers[l];
        }
        let nl = &mut self.nl;
        self.n_active = l;
        nl.count.truncate(l);
        nl.sleepers.truncate(l);
        nl.list.truncate(l * nl.stride);
    }

    /// Positions indexed by grain id.
    pub fn positions(&self) -> Vec<DVec3> {
        (0..self.len()).map(|id| self.position(id)).collect()
    }
    /// Velocities indexed by grain id.
    pub fn velocities(&self) -> Vec<DVec3> {
        (0..self.len()).map(|id| self.velocity(id)).collect()
    }
    /// Calls `f(id, position, velocity, acceleration)` for every active grain, in slot
    /// order.
    pub fn for_each_active(&self, mut f: impl FnMut(usize, DVec3, DVec3, DVec3)) {
        for s in 0..self.n_active {
            f(self.ids[s] as usize, self.pos[s], self.vel[s], self.acc[s]);
        }
    }
    /// Calls `f(asleep neighbour id, gap, speed)` for every sleeping grain in the
    /// neighbour list of an active grain moving faster than `min_speed`, with gap =
    /// distance - 2r (negative in contact) and the active grain's speed.
    pub fn for_each_sleeping_neighbour(&self, min_speed: f64, mut f: impl FnMut(usize, f64, f64)) {
        let two_r = 2.0 * self.params.radius;
        for s in 0..self.n_active {
            if self.nl.sleepers[s] == 0 {
                continue;
            }
            let v = self.vel[s].length();
            if v <= min_speed {
                continue;
            }
            let cnt = self.nl.count[s] as usize;
            for &t in &self.nl.list[s * self.nl.stride..s * self.nl.stride + cnt] {
                let t = t as usize;
                if self.status[t] == Status::Asleep {
                    let gap = (self.pos[s] - self.pos[t]).length() - two_r;
                    f(self.ids[t] as usize, gap, v);
                }
            }
        }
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
        self.gg = params.grain_grain();
        self.gw = params.grain_wall();
        self.params = params;
        self.refresh_forces();
        Ok(())
    }

    /// Changes only the time step, between steps, without re-evaluating forces (the
    /// stored accelerations stay valid): for adaptive stepping.
    pub fn set_dt(&mut self, dt: f64) {
        assert!(dt.is_finite() && dt > 0.0, "dt must be positive");
        self.params.dt = dt;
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
        self.removed = 0.0;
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

    /// Full energy bookkeeping at the current state (a diagnostic: it searches every
    /// contact, sleeping grains' included, on a fresh grid).
    pub fn energy(&self) -> Energy {
        let m = self.params.mass;
        let g = self.params.gravity;
        let mut elastic = 0.0;
        self.for_each_contact_slots(|_, partner, delta| {
            elastic += match partner {
                Some(_) => self.gg.elastic_energy(delta),
                None => self.gw.elastic_energy(delta),
            };
        });
        let potential = (0..self.len())
            .filter(|&s| self.status[s] != Status::Gone)
            .map(|s| self.pos[s].z)
            .sum::<f64>();
        Energy {
            kinetic: self.kinetic_energy(),
            potential: m * g * potential,
            elastic,
            dissipated: self.dissipated,
            removed: self.removed,
        }
    }

    /// Every current contact (grain-grain pairs once, lower id first).
    pub fn contacts(&self) -> Vec<Contact> {
        let mut out = Vec::new();
        self.for_each_contact_slots(|s, partner, overlap| {
            let (a, b) = (self.ids[s] as usize, partner.map(|t| self.ids[t] as usize));
            let (grain, partner) = match b {
                Some(b) if b < a => (b, Some(a)),
                _ => (a, b),
            };
            out.push(Contact {
                grain,
                partner,
                overlap,
            });
        });
        out.sort_by_key(|c| (c.grain, c.partner));
        out
    }

    /// Calls `f(slot, partner slot or None for a wall, overlap)` once per contact of
    /// the grains in the scene, on a fresh grid (diagnostics only: allocates).
    fn for_each_contact_slots(&self, mut f: impl FnMut(usize, Option<usize>, f64)) {
        let live: Vec<usize> = (0..self.len())
            .filter(|&s| self.status[s] != Status::Gone)
            .collect();
        if live.is_empty() {
            return;
        }
        let (zmin, zmax) = live
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &s| {
                (a.min(self.pos[s].z), b.max(self.pos[s].z))
            });
        let two_r = 2.0 * self.params.radius;
        let grid = Grid::new(self.params.box_side, two_r, zmin, zmax);
        let mut start = vec![0u32; grid.cells() + 1];
        for &s in &live {
            start[grid.index(self.pos[s]) + 1] += 1;
        }
        for c in 0..grid.cells() {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut members = vec![0u32; live.len()];
        for &s in &live {
            let c = grid.index(self.pos[s]);
            members[fill[c] as usize] = s as u32;
            fill[c] += 1;
        }
        for &s in &live {
            let p = self.pos[s];
            grid.for_each_near(p, &start, |a, b| {
                for &t in &members[a..b] {
                    let t = t as usize;
                    if t > s {
                        let d = (p - self.pos[t]).length();
                        if d < two_r {
                            f(s, Some(t), two_r - d);
                        }
                    }
                }
            });
            for_each_wall(
                p,
                self.params.radius,
                self.params.box_side,
                self.params.wall_height,
                |_, delta| f(s, None, delta),
            );
        }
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
        if self.track_bound {
            self.bound2
        } else {
            self.bound2_pass()
        }
        .sqrt()
    }

    /// The squared live bound by a pass of its own (what the force pass takes on the
    /// way); the max is exact in any order, so the two give the same bits.
    fn bound2_pass(&self) -> f64 {
        let ctx = self.force_ctx();
        self.chunked_max(|_, s| ctx.bound2(s))
    }

    /// Has every force pass take the live bound on the way (see
    /// [`World::live_approach_speed_bound`]); takes it now.
    pub fn track_live_bound(&mut self, on: bool) {
        self.track_bound = on;
        self.bound2 = self.bound2_pass();
    }

    /// Upper bound on the approach speed of any contact the scene can produce now:
    /// the two largest grain speeds added (a head-on meeting), plus what gravity can
    /// add by a fall from the highest grain to the floor.
    pub fn approach_speed_bound(&self) -> f64 {
        let (mut s1, mut s2) = (0.0_f64, 0.0_f64);
        let mut zmax = 0.0_f64;
        for s in 0..self.n_active {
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

    /// The read-only view the force kernel needs.
    fn force_ctx(&self) -> ForceCtx<'_> {
        ForceCtx::new(
            &self.pos,
            &self.vpred,
            &self.nl,
            &self.params,
            self.gg,
            self.gw,
            self.drag,
        )
    }

    /// Pass 1 over the active grains: half kick, drift, velocity prediction. Returns
    /// the largest squared displacement since the last list build.
    fn kick_drift(&mut self, dt: f64) -> f64 {
        let na = self.n_active;
        let nchunks = na.div_ceil(CHUNK);
        self.chunk_scratch.resize(nchunks, 0.0);
        self.chunk_work.resize(nchunks, 0.0);
        let half = 0.5 * dt;
        let anchor = &self.nl.anchor;
        let fdiss = &self.fdiss;
        let list_valid = self.list_valid;
        let track = self.track_energy;
        let body = |c: usize,
                    pos: &mut [DVec3],
                    vel: &mut [DVec3],
                    vpred: &mut [DVec3],
                    acc: &[DVec3]|
         -> (f64, f64) {
            let mut m = 0.0_f64;
            let mut work = 0.0;
            for k in 0..pos.len() {
                let v = vel[k] + half * acc[k];
                if track {
                    // This half kick's share of the dissipative work (see force_kick).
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
        let (pos, vel, vpred, acc) = (
            &mut self.pos[..na],
            &mut self.vel[..na],
            &mut self.vpred[..na],
            &self.acc[..na],
        );
        if na <= SERIAL_BELOW {
            for (c, (((((pos, vel), vpred), acc), out), wk)) in pos
                .chunks_mut(CHUNK)
                .zip(vel.chunks_mut(CHUNK))
                .zip(vpred.chunks_mut(CHUNK))
                .zip(acc.chunks(CHUNK))
                .zip(self.chunk_scratch.iter_mut())
                .zip(self.chunk_work.iter_mut())
                .enumerate()
            {
                (*out, *wk) = body(c, pos, vel, vpred, acc);
            }
        } else {
            pos.par_chunks_mut(CHUNK)
                .zip(vel.par_chunks_mut(CHUNK))
                .zip(vpred.par_chunks_mut(CHUNK))
                .zip(acc.par_chunks(CHUNK))
                .zip(self.chunk_scratch.par_iter_mut())
                .zip(self.chunk_work.par_iter_mut())
                .enumerate()
                .for_each(|(c, (((((pos, vel), vpred), acc), out), wk))| {
                    (*out, *wk) = body(c, pos, vel, vpred, acc);
                });
        }
        if track {
            self.dissipated -= self.chunk_work.iter().sum::<f64>();
        }
        self.chunk_scratch.iter().fold(0.0, |a, &b| a.max(b))
    }

    /// Pass 2 over the active grains: forces at (x, v_pred), accelerations, and (if
    /// `kick`) the second half kick.
    fn force_kick(&mut self, dt: f64, kick: bool) {
        let na = self.n_active;
        self.chunk_scratch.resize(na.div_ceil(CHUNK), 0.0);
        self.chunk_bound.resize(na.div_ceil(CHUNK), 0.0);
        // Built from the fields (not `force_ctx`) so the arrays written below stay
        // borrowable.
        let ctx = ForceCtx::new(
            &self.pos,
            &self.vpred,
            &self.nl,
            &self.params,
            self.gg,
            self.gw,
            self.drag,
        );
        let half = 0.5 * dt;
        let track = self.track_energy;
        let bound = self.track_bound;
        // With tracking, the work of the dissipative force in each half kick is taken
        // exactly as the kick applies it: dt/2 F_d . (v_before + v_after) / 2. (The
        // first half kick's share is taken in `kick_drift`.)
        let body =
            |c: usize, acc: &mut [DVec3], vel: &mut [DVec3], fdiss: &mut [DVec3]| -> (f64, f64) {
                let mut work = 0.0;
                let mut bound2 = 0.0_f64;
                for k in 0..acc.len() {
                    let s = c * CHUNK + k;
                    if track {
                        let (a, fd, b2) = if bound {
                            ctx.acceleration::<true, true>(s)
                        } else {
                            ctx.acceleration::<true, false>(s)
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
                            ctx.acceleration::<false, true>(s)
                        } else {
                            ctx.acceleration::<false, false>(s)
                        };
                        bound2 = bound2.max(b2);
                        acc[k] = a;
                        if kick {
                            vel[k] += half * a;
                        }
                    }
                }
                (work, bound2)
            };
        let (acc, vel, fdiss) = (
            &mut self.acc[..na],
            &mut self.vel[..na],
            &mut self.fdiss[..na],
        );
        if na <= SERIAL_BELOW {
            for (c, ((((acc, vel), fdiss), out), b2)) in acc
                .chunks_mut(CHUNK)
                .zip(vel.chunks_mut(CHUNK))
                .zip(fdiss.chunks_mut(CHUNK))
                .zip(self.chunk_scratch.iter_mut())
                .zip(self.chunk_bound.iter_mut())
                .enumerate()
            {
                (*out, *b2) = body(c, acc, vel, fdiss);
            }
        } else {
            acc.par_chunks_mut(CHUNK)
                .zip(vel.par_chunks_mut(CHUNK))
                .zip(fdiss.par_chunks_mut(CHUNK))
                .zip(self.chunk_scratch.par_iter_mut())
                .zip(self.chunk_bound.par_iter_mut())
                .enumerate()
                .for_each(|(c, ((((acc, vel), fdiss), out), b2))| {
                    (*out, *b2) = body(c, acc, vel, fdiss);
                });
        }
        if bound {
            self.bound2 = self.chunk_bound.iter().fold(0.0, |a, &b| a.max(b));
        }
        if track && kick {
            // The work is negative: energy leaves through the dissipative forces.
            self.dissipated -= self.chunk_scratch.iter().sum::<f64>();
        }
        if kick {
            self.counters.grain_steps += na as u64;
        }
    }

    /// Rebuilds the neighbour list now (for benchmarks; the step rebuilds on its own
    /// when a grain has moved half the skin).
    pub fn rebuild_neighbour_list(&mut self) {
        self.rebuild();
    }

    /// Re-orders the slots (active first, then asleep, then gone; each group by cell)
    /// and rebuilds the active grains' neighbour lists.
    fn rebuild(&mut self) {
        let n = self.len();
        self.counters.list_builds += 1;
        let cutoff = self.list_cutoff();
        let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in 0..n {
            if self.status[s] != Status::Gone {
                zmin = zmin.min(self.pos[s].z);
                zmax = zmax.max(self.pos[s].z);
            }
        }
        if zmin > zmax {
            (zmin, zmax) = (0.0, 0.0);
        }
        let grid = Grid::new(self.params.box_side, cutoff, zmin, zmax);
        let nc = grid.cells();
        // Counting sort by (status, cell); gone grains share one last bucket.
        let nl = &mut self.nl;
        nl.key.resize(n, 0);
        nl.cell_start.clear();
        nl.cell_start.resize(2 * nc + 2, 0);
        for s in 0..n {
            let k = match self.status[s] {
                Status::Active => grid.index(self.pos[s]),
                Status::Asleep => nc + grid.index(self.pos[s]),
                Status::Gone => 2 * nc,
            };
            nl.key[s] = k as u32;
            nl.cell_start[k + 1] += 1;
        }
        for k in 0..2 * nc + 1 {
            nl.cell_start[k + 1] += nl.cell_start[k];
        }
        nl.order.resize(n, 0);
        {
            let mut fill = std::mem::take(&mut self.scratch_u32);
            fill.clear();
            fill.extend_from_slice(&nl.cell_start[..2 * nc + 1]);
            for s in 0..n {
                let k = nl.key[s] as usize;
                nl.order[fill[k] as usize] = s as u32;
                fill[k] += 1;
            }
            self.scratch_u32 = fill;
        }
        let n_active = nl.cell_start[nc] as usize;
        let n_live = nl.cell_start[2 * nc] as usize;
        self.apply_order();
        self.n_active = n_active;
        // The grid's members: live slots by cell (active before asleep within a cell).
        let nl = &mut self.nl;
        nl.cell_start.clear();
        nl.cell_start.resize(nc + 1, 0);
        for s in 0..n_live {
            let c = grid.index(self.pos[s]);
            nl.key[s] = c as u32;
            nl.cell_start[c + 1] += 1;
        }
        for c in 0..nc {
            nl.cell_start[c + 1] += nl.cell_start[c];
        }
        nl.members.resize(n_live, 0);
        {
            let mut fill = std::mem::take(&mut self.scratch_u32);
            fill.clear();
            fill.extend_from_slice(&nl.cell_start[..nc]);
            for s in 0..n_live {
                let c = nl.key[s] as usize;
                nl.members[fill[c] as usize] = s as u32;
                fill[c] += 1;
            }
            self.scratch_u32 = fill;
        }
        nl.member_of.resize(n_live, 0);
        for (i, &s) in nl.members.iter().enumerate() {
            nl.member_of[s as usize] = i as u32;
        }
        nl.grid = grid;
        // Neighbour lists of the active grains, in parallel (each writes only its row).
        loop {
            let stride = nl.stride;
            nl.count.resize(n_active, 0);
            nl.list.resize(n_active * stride, 0);
            let pos = &self.pos;
            let (cell_start, members) = (&nl.cell_start, &nl.members);
            let cut2 = cutoff * cutoff;
            let build = |c: usize, rows: &mut [u32], counts: &mut [u32]| -> usize {
                let mut worst = 0usize;
                for k in 0..counts.len() {
                    let s = c * CHUNK + k;
                    let p = pos[s];
                    let row = &mut rows[k * stride..(k + 1) * stride];
                    let mut cnt = 0usize;
                    grid.for_each_near(p, cell_start, |a, b| {
                        for &t in &members[a..b] {
                            if t as usize != s && (pos[t as usize] - p).length_squared() < cut2 {
                                if cnt < stride {
                                    row[cnt] = t;
                                }
                                cnt += 1;
                            }
                        }
                    });
                    counts[k] = cnt.min(stride) as u32;
                    worst = worst.max(cnt);
                }
                worst
            };
            let overflow = nl
                .list
                .par_chunks_mut(stride * CHUNK)
                .zip(nl.count.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, (rows, counts))| build(c, rows, counts))
                .max()
                .unwrap_or(0);
            if overflow <= stride {
                break;
            }
            nl.stride = overflow.next_multiple_of(4);
        }
        nl.count_sleepers(n_active);
        nl.anchor.clear();
        nl.anchor.extend_from_slice(&self.pos[..n_live]);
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
        self.scratch_status.clear();
        self.scratch_status
            .extend(order.iter().map(|&o| self.status[o as usize]));
        std::mem::swap(&mut self.status, &mut self.scratch_status);
        self.scratch_u32.clear();
        self.scratch_u32
            .extend(order.iter().map(|&o| self.ids[o as usize]));
        std::mem::swap(&mut self.ids, &mut self.scratch_u32);
        for s in 0..n {
            self.slot_of[self.ids[s] as usize] = s as u32;
        }
    }

    fn chunked_sum(&self, f: impl Fn(&World, usize) -> f64 + Sync) -> f64 {
        let n = self.n_active;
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
        let n = self.n_active;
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

/// The whole dynamical state of a [`World`], taken between steps: restoring it with
/// [`World::restore`] continues the run bit for bit (same slot order, same neighbour
/// lists, same accelerations), so a killed run resumed from a snapshot equals one that
/// never stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldSnapshot {
    pub params: Params,
    /// The contact laws (damping may have been switched off).
    damped: bool,
    drag: f64,
    track_energy: bool,
    time: f64,
    counters: Counters,
    dissipated: f64,
    removed: f64,
    list_valid: bool,
    n_active: usize,
    /// Per slot, in slot order.
    ids: Vec<u32>,
    status: Vec<u8>,
    pos: Vec<DVec3>,
    vel: Vec<DVec3>,
    acc: Vec<DVec3>,
    vpred: Vec<DVec3>,
    fdiss: Vec<DVec3>,
    /// Positions of the active slots at the last list build.
    anchor: Vec<DVec3>,
    /// The neighbour lists and cell grid as they stand (after in-place wakes they are
    /// not what a fresh build would give, so they are kept, not rebuilt).
    stride: usize,
    count: Vec<u32>,
    list: Vec<u32>,
    grid: [f64; 4],
    cell_start: Vec<u32>,
    members: Vec<u32>,
    /// The live bound as the last force pass took it (a snapshot after a sleep cannot
    /// recompute it: the sleeper's predicted velocity has since been zeroed).
    track_bound: bool,
    bound2: f64,
}

impl WorldSnapshot {
    pub fn encode(&self, e: &mut crate::store::Encoder) {
        self.params.encode(e);
        e.bool(self.damped);
        e.f64(self.drag);
        e.bool(self.track_energy);
        e.f64(self.time);
        e.u64(self.counters.steps);
        e.u64(self.counters.list_builds);
        e.u64(self.counters.grain_steps);
        e.f64(self.dissipated);
        e.f64(self.removed);
        e.bool(self.list_valid);
        e.len(self.n_active);
        e.u32s(&self.ids);
        e.bytes(&self.status);
        for v in [
            &self.pos,
            &self.vel,
            &self.acc,
            &self.vpred,
            &self.fdiss,
            &self.anchor,
        ] {
            e.vec3s(v);
        }
        e.len(self.stride);
        e.u32s(&self.count);
        e.u32s(&self.list);
        e.f64s(&self.grid);
        e.u32s(&self.cell_start);
        e.u32s(&self.members);
        e.bool(self.track_bound);
        e.f64(self.bound2);
    }

    pub fn decode(d: &mut crate::store::Decoder) -> Result<WorldSnapshot, String> {
        let s = WorldSnapshot {
            params: Params::decode(d)?,
            damped: d.bool()?,
            drag: d.f64()?,
            track_energy: d.bool()?,
            time: d.f64()?,
            counters: Counters {
                steps: d.u64()?,
                list_builds: d.u64()?,
                grain_steps: d.u64()?,
            },
            dissipated: d.f64()?,
            removed: d.f64()?,
            list_valid: d.bool()?,
            n_active: d.u64()? as usize,
            ids: d.u32s()?,
            status: d.bytes()?,
            pos: d.vec3s()?,
            vel: d.vec3s()?,
            acc: d.vec3s()?,
            vpred: d.vec3s()?,
            fdiss: d.vec3s()?,
            anchor: d.vec3s()?,
            stride: d.u64()? as usize,
            count: d.u32s()?,
            list: d.u32s()?,
            grid: d
                .f64s()?
                .try_into()
                .map_err(|_| "world snapshot: a grid of other than 4 numbers".to_string())?,
            cell_start: d.u32s()?,
            members: d.u32s()?,
            track_bound: d.bool()?,
            bound2: d.f64()?,
        };
        let n = s.ids.len();
        let lens = [
            s.status.len(),
            s.pos.len(),
            s.vel.len(),
            s.acc.len(),
            s.vpred.len(),
            s.fdiss.len(),
        ];
        if lens.iter().any(|&l| l != n) || s.n_active > n || s.anchor.len() > n {
            return Err(format!(
                "world snapshot of {n} grains has arrays of lengths {lens:?}"
            ));
        }
        let mut seen = vec![false; n];
        for &id in &s.ids {
            if id as usize >= n || std::mem::replace(&mut seen[id as usize], true) {
                return Err(format!(
                    "world snapshot: grain id {id} repeated or out of range"
                ));
            }
        }
        if s.status.iter().any(|&b| b > 2) {
            return Err("world snapshot: unknown grain status".into());
        }
        s.check_lists()?;
        Ok(s)
    }
}

impl WorldSnapshot {
    /// Refuses lists that would index out of range (the file's CRC guards against
    /// damage; this guards the kernel against a state it could not have written).
    fn check_lists(&self) -> Result<(), String> {
        let n = self.ids.len();
        let bad = |what: &str| Err(format!("world snapshot: neighbour lists: {what}"));
        if self.anchor.len() != self.members.len()
            || self.n_active > self.members.len()
            || self.count.len() != self.n_active
            || self.stride == 0
            || self.list.len() != self.n_active * self.stride
        {
            return bad("array lengths disagree with the active grains");
        }
        if self.count.iter().any(|&c| c as usize > self.stride) {
            return bad("a row longer than the stride");
        }
        if self.list.iter().any(|&t| t as usize >= n)
            || self.members.iter().any(|&t| t as usize >= n)
        {
            return bad("a slot out of range");
        }
        let [ncx, ncz, edge, _] = self.grid;
        let cells = ncx * ncx * ncz;
        if !(ncx >= 1.0 && ncz >= 1.0 && edge > 0.0 && cells.is_finite())
            || self.cell_start.len() as f64 != cells + 1.0
            || self.cell_start.windows(2).any(|w| w[0] > w[1])
            || self.cell_start.last().map(|&c| c as usize) != Some(self.members.len())
        {
            return bad("the cell grid is inconsistent");
        }
        Ok(())
    }
}

impl World {
    /// The state now (see [`WorldSnapshot`]).
    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            params: self.params.clone(),
            damped: self.gg == self.params.grain_grain(),
            drag: self.drag,
            track_energy: self.track_energy,
            time: self.time,
            counters: self.counters,
            dissipated: self.dissipated,
            removed: self.removed,
            list_valid: self.list_valid,
            n_active: self.n_active,
            ids: self.ids.clone(),
            status: self.status.iter().map(|&s| s as u8).collect(),
            pos: self.pos.clone(),
            vel: self.vel.clone(),
            acc: self.acc.clone(),
            vpred: self.vpred.clone(),
            fdiss: self.fdiss.clone(),
            anchor: self.nl.anchor.clone(),
            stride: self.nl.stride,
            count: self.nl.count.clone(),
            list: self.nl.list.clone(),
            grid: [
                self.nl.grid.ncx as f64,
                self.nl.grid.ncz as f64,
                self.nl.grid.edge,
                self.nl.grid.zmin,
            ],
            cell_start: self.nl.cell_start.clone(),
            members: self.nl.members.clone(),
            track_bound: self.track_bound,
            bound2: self.bound2,
        }
    }

    /// The world a snapshot was taken of, lists and slot order included, so it steps
    /// on exactly as the world it was taken of would have.
    pub fn restore(s: WorldSnapshot) -> Result<World, String> {
        s.params.validate().map_err(|e| e.to_string())?;
        s.check_lists()?;
        let n = s.ids.len();
        let status = |b: u8| match b {
            0 => Status::Active,
            1 => Status::Asleep,
            _ => Status::Gone,
        };
        let mut slot_of = vec![0u32; n];
        for (slot, &id) in s.ids.iter().enumerate() {
            slot_of[id as usize] = slot as u32;
        }
        let mut member_of = vec![0u32; n];
        for (i, &t) in s.members.iter().enumerate() {
            member_of[t as usize] = i as u32;
        }
        member_of.truncate(s.members.len());
        let mut gg = s.params.grain_grain();
        let mut gw = s.params.grain_wall();
        if !s.damped {
            gg = gg.undamped();
            gw = gw.undamped();
        }
        let [ncx, ncz, edge, zmin] = s.grid;
        let mut w = World {
            gg,
            gw,
            params: s.params,
            drag: s.drag,
            track_energy: s.track_energy,
            track_bound: s.track_bound,
            bound2: s.bound2,
            pos: s.pos,
            vel: s.vel,
            acc: s.acc,
            vpred: s.vpred,
            fdiss: s.fdiss,
            status: s.status.iter().map(|&b| status(b)).collect(),
            n_active: s.n_active,
            ids: s.ids,
            slot_of,
            nl: NeighbourList {
                stride: s.stride,
                count: s.count,
                list: s.list,
                anchor: s.anchor,
                grid: Grid {
                    ncx: ncx as usize,
                    ncz: ncz as usize,
                    edge,
                    zmin,
                },
                cell_start: s.cell_start,
                members: s.members,
                member_of,
                ..Default::default()
            },
            list_valid: s.list_valid,
            time: s.time,
            counters: s.counters,
            dissipated: s.dissipated,
            removed: s.removed,
            chunk_scratch: Vec::new(),
            chunk_work: Vec::new(),
            chunk_bound: Vec::new(),
            scratch_v3: Vec::new(),
            scratch_status: Vec::new(),
            scratch_u32: Vec::new(),
        };
        w.nl.count_sleepers(w.n_active);
        Ok(w)
    }
}

/// Read-only view the force kernel needs.
struct ForceCtx<'a> {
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
        gg: ContactLaw,
        gw: ContactLaw,
        drag: f64,
    ) -> ForceCtx<'a> {
        ForceCtx {
            pos,
            vpred,
            nl_count: &nl.count,
            nl_list: &nl.list,
            stride: nl.stride,
            gg,
            gw,
            two_r: 2.0 * params.radius,
            radius: params.radius,
            near: params.radius + params.skin,
            side: params.box_side,
            wall_height: params.wall_height,
            inv_mass: 1.0 / params.mass,
            mass: params.mass,
            gravity: params.gravity,
            drag,
        }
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
    fn bound2(&self, s: usize) -> f64 {
        let vi = self.vpred[s];
        let row = &self.nl_list[s * self.stride..s * self.stride + self.nl_count[s] as usize];
        row.iter().fold(self.own_bound2(s), |m2, &t| {
            m2.max((vi - self.vpred[t as usize]).length_squared())
        })
    }

    /// Shortcuts of slot s: Eq. (1) with the contact forces of Eqs. (2), (4), (5).
    /// With TRACK, also returns the dissipative part of the force (damping and drag);
    /// with BOUND, slot s's share of the squared live bound (else 0).
    #[inline(always)]
    fn acceleration<const TRACK: bool, const BOUND: bool>(&self, s: usize) -> (DVec3, DVec3, f64) {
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
        (
            f * self.inv_mass - DVec3::new(0.0, 0.0, self.gravity),
            fd,
            m2,
        )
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

    /// A crowded box of grains flying at a few m/s in every direction, some asleep,
    /// energy tracked: every code path a snapshot must carry.
    fn busy_world() -> World {
        let p = Params {
            box_side: 0.06,
            ..Params::default()
        };
        let pos = crate::bed::random_positions(300, p.box_side, p.radius, 0.35, 7);
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut unit = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let vel = pos
            .iter()
            .map(|_| DVec3::new(unit(), unit(), unit()) * 6.0)
            .collect();
        let mut w = World::new(p, pos, vel).unwrap();
        w.track_energy(true);
        w.track_live_bound(true);
        w.set_statuses(&[
            (3, Status::Asleep),
            (50, Status::Asleep),
            (200, Status::Gone),
        ]);
        w
    }

    fn bits(w: &World) -> Vec<u64> {
        let mut out: Vec<u64> = (0..w.len())
            .flat_map(|id| {
                let (x, v, a) = (w.position(id), w.velocity(id), w.acceleration(id));
                [x, v, a]
                    .into_iter()
                    .flat_map(|q| q.to_array().map(f64::to_bits))
            })
            .collect();
        let e = w.energy();
        out.extend([
            w.time().to_bits(),
            e.dissipated.to_bits(),
            e.removed.to_bits(),
        ]);
        out
    }

    /// Steps `w` up to absolute step `to`, waking grains 3 and 50 (asleep in
    /// [`busy_world`]) at steps 400 and 1500 and putting grain 7 to sleep at 900: these
    /// patch the lists in place.
    /// Steps to `to` with the impact's adaptive step (so the live bound shapes the
    /// trajectory), waking and sleeping a few grains on the way.
    fn run_with_wakes(w: &mut World, to: u64) {
        while w.counters().steps < to {
            match w.counters().steps {
                400 => w.set_statuses(&[(3, Status::Active)]),
                900 => w.set_statuses(&[(7, Status::Asleep)]),
                1500 => w.set_statuses(&[(50, Status::Active)]),
                _ => {}
            }
            let v = w.live_approach_speed_bound().max(1e-3);
            w.set_dt((w.grain_grain_law().hertz_contact_time(v) / MIN_STEPS_PER_CONTACT).min(2e-6));
            w.step();
        }
    }

    /// The same bound from the step's end velocities (what the bound was before the
    /// force pass took it on the way).
    fn end_velocity_bound(w: &World) -> f64 {
        let (r, near, side) = (
            w.params.radius,
            w.params.radius + w.params.skin,
            w.params.box_side,
        );
        let mut m2 = 0.0_f64;
        for s in 0..w.n_active {
            let (x, v) = (w.pos[s], w.vel[s]);
            if x.z < near
                || (x.z < w.params.wall_height + r
                    && (x.x < near || x.y < near || side - x.x < near || side - x.y < near))
            {
                m2 = m2.max(v.length_squared());
            }
            for &t in &w.nl.list[s * w.nl.stride..s * w.nl.stride + w.nl.count[s] as usize] {
                m2 = m2.max((v - w.vel[t as usize]).length_squared());
            }
        }
        m2.sqrt()
    }

    #[test]
    fn the_force_pass_takes_the_live_bound_a_pass_of_its_own_gives() {
        let mut w = busy_world();
        let mut worst = 0.0_f64;
        for step in 0..1200 {
            if step == 400 {
                w.set_statuses(&[(3, Status::Active)]);
            }
            run_with_wakes(&mut w, step + 1);
            // Bit for bit: the max is exact in any order.
            assert_eq!(w.bound2.to_bits(), w.bound2_pass().to_bits(), "step {step}");
            let end = end_velocity_bound(&w);
            worst = worst.max((w.live_approach_speed_bound() - end).abs() / end);
        }
        // v_pred and the end velocity differ by dt/2 times the change in acceleration
        // over a step; with at least 30 steps per contact a step changes a contact's
        // relative velocity by at most about pi/30 of it (a half period of a stiff
        // spring over 30 steps), so the two bounds differ by less than pi/60 = 5.2 %.
        assert!(
            worst < 0.053,
            "predicted and end-velocity bounds differ by {worst}"
        );
        assert!(worst > 0.0, "the two bounds cannot be the same number");
    }

    /// Every active row names exactly the live grains within the cutoff of the row's
    /// grain at the build positions, every sleeper is within half the skin of its build
    /// position, and every contact of an active grain is in its row.
    fn assert_lists_are_a_build(w: &World) {
        let cutoff = w.list_cutoff();
        let built = |t: usize| w.nl.anchor[t];
        for t in w.n_active..w.nl.members.len() {
            assert_eq!(w.status[t], Status::Asleep);
            assert!((w.pos[t] - built(t)).length() <= 0.5 * w.params.skin);
        }
        for s in 0..w.n_active {
            let row = &w.nl.list[s * w.nl.stride..s * w.nl.stride + w.nl.count[s] as usize];
            let mut got: Vec<u32> = row.iter().map(|&t| w.ids[t as usize]).collect();
            got.sort_unstable();
            let want: Vec<u32> = (0..w.len())
                .filter(|&t| {
                    t != s
                        && w.status[t] != Status::Gone
                        && (built(t) - built(s)).length_squared() < cutoff * cutoff
                })
                .map(|t| w.ids[t])
                .collect::<std::collections::BTreeSet<_>>()
                .into_iter()
                .collect();
            assert_eq!(got, want, "row of grain {}", w.ids[s]);
            let asleep = row
                .iter()
                .filter(|&&t| w.status[t as usize] == Status::Asleep);
            assert_eq!(
                w.nl.sleepers[s] as usize,
                asleep.count(),
                "sleepers of {}",
                w.ids[s]
            );
        }
        for c in w.contacts() {
            let Some(b) = c.partner else { continue };
            for (a, b) in [(c.grain, b), (b, c.grain)] {
                let s = w.slot(a);
                if s < w.n_active {
                    let row = &w.nl.list[s * w.nl.stride..][..w.nl.count[s] as usize];
                    assert!(
                        row.contains(&(w.slot(b) as u32)),
                        "contact {a}-{b} not listed"
                    );
                }
            }
        }
    }

    #[test]
    fn wakes_patch_the_lists_in_place_into_what_a_build_gives() {
        let mut w = busy_world();
        let sleepers: Vec<(usize, Status)> = (0..300)
            .filter(|&i| i % 3 == 0 && i != 200)
            .map(|i| (i, Status::Asleep))
            .collect();
        w.set_statuses(&sleepers);
        w.run(40);
        let builds = w.counters().list_builds;
        // One at a time, then a batch; a wake can swap with a sleeper in its own row.
        w.set_statuses(&[(3, Status::Active)]);
        assert_lists_are_a_build(&w);
        w.set_statuses(&[
            (30, Status::Active),
            (60, Status::Active),
            (93, Status::Active),
        ]);
        assert_lists_are_a_build(&w);
        // The woken grain's slot partner (the first sleeper) is in its own row.
        let q = w.n_active;
        let cutoff = w.list_cutoff();
        let beside = (q + 1..w.len())
            .find(|&t| w.status[t] == Status::Asleep && (w.pos[t] - w.pos[q]).length() < cutoff)
            .expect("a sleeper beside the first sleeper");
        w.set_statuses(&[(w.ids[beside] as usize, Status::Active)]);
        assert_lists_are_a_build(&w);
        assert_eq!(w.counters().list_builds, builds, "a wake must not rebuild");
        for id in [3, 30, 60, 93] {
            assert_eq!(w.status(id), Status::Active);
        }
        // Sleeps: the last active grain, one in the middle, a batch mixing both kinds.
        let last = w.ids[w.n_active - 1] as usize;
        w.set_statuses(&[(last, Status::Asleep)]);
        assert_lists_are_a_build(&w);
        let mid = w.ids[w.n_active / 2] as usize;
        w.set_statuses(&[(mid, Status::Asleep)]);
        assert_lists_are_a_build(&w);
        w.set_statuses(&[
            (1, Status::Asleep),
            (3, Status::Asleep),
            (9, Status::Active),
        ]);
        assert_lists_are_a_build(&w);
        assert_eq!(w.counters().list_builds, builds, "a sleep must not rebuild");
        // The skin criterion still holds: keep stepping, waking and putting to sleep,
        // sleepers waking again from where they fell asleep.
        for k in 0..20 {
            w.run(25);
            w.set_statuses(&[(6 + 9 * k, Status::Active), (2 + 3 * k, Status::Asleep)]);
            assert_lists_are_a_build(&w);
            w.run(5);
            w.set_statuses(&[(2 + 3 * k, Status::Active)]);
            assert_lists_are_a_build(&w);
        }
    }

    #[test]
    fn a_restored_snapshot_continues_bit_for_bit() {
        let total = 3000;
        let mut straight = busy_world();
        run_with_wakes(&mut straight, total);
        let builds = straight.counters().list_builds;
        assert!(builds > 5, "the scene must rebuild its lists ({builds})");
        // Cut at the start, mid-way between list builds, after a wake or a sleep, late.
        for cut in [0, 401, 777, 901, 2001] {
            let mut w = busy_world();
            run_with_wakes(&mut w, cut);
            let mut e = crate::store::Encoder::default();
            w.snapshot().encode(&mut e);
            drop(w);
            let mut d = crate::store::Decoder::new(&e.buf);
            let snap = WorldSnapshot::decode(&mut d).unwrap();
            d.finish().unwrap();
            let mut resumed = World::restore(snap).unwrap();
            run_with_wakes(&mut resumed, total);
            assert_eq!(bits(&resumed), bits(&straight), "cut at step {cut}");
            assert_eq!(resumed.counters(), straight.counters(), "cut at step {cut}");
        }
    }
}
