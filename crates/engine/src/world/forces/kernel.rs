//! The one force pass: per active slot, the normal law over the slot's contacts
//! (grain pairs from its neighbour list, the floor and walls), what the tangential law
//! adds to each ([`TangentialPass`]), drag and gravity; then the half kick. Generic over
//! both laws and compiled once per combination, so the paper's instance (no tangential
//! law, a zero-sized [`NoTangential`]) is the frictionless loop alone.

use super::for_each_wall;
use crate::model::contact::{Contact, NoTangential, NormalForce, NormalLaw};
use crate::world::chunks::{for_each_chunk, ChunkBody};
use crate::world::cpu::Isa;
use crate::world::neighbours::NeighbourList;
use crate::world::{Params, CHUNK};
use glam::DVec3;

/// Contacts filtered per batch in the force kernel (neighbour lists are longer than
/// this only in pathological packings; longer rows are handled in batches).
pub(in crate::world) const FILTER_CAP: usize = 32;
const _: () = assert!(FILTER_CAP % 4 == 0, "contacts are taken four at a time");

/// What a tangential law adds to the force pass: per contact a force (and whatever it
/// keeps), per slot what it integrates besides the centre (a spin) and the history it
/// stores. Every method is inlined into the pass; the zero-sized [`NoTangential`]'s do
/// nothing, so its pass is the frictionless loop.
pub(in crate::world) trait TangentialPass: Sync {
    /// The state the law keeps per slot, read and written by the slot's own pass.
    type Slot: Send;
    /// What the law keeps per slot in an array of its own beside `Slot` (an option's
    /// history that would widen every slot: rolling resistance's displacements), or
    /// `()`.
    type Beside: Send;
    /// Running sums over one slot's contacts.
    type Sums;
    /// What the law's sums come to for one slot.
    type Out: Copy;
    /// Whether the pass keeps the dissipative force even when energy is not tracked.
    const KEEPS_DISSIPATION: bool;

    /// The sums of slot `s`, empty.
    fn begin(&self, s: usize) -> Self::Sums;

    /// Adds to `f` (and `fd`, its dissipative part) the law's force in grain-grain
    /// contact `c` of slots `s` and `t`, whose normal force is `normal`.
    fn pair(
        &self,
        sums: &mut Self::Sums,
        own: &Self::Slot,
        beside: &Self::Beside,
        t: usize,
        c: &Contact,
        normal: &NormalForce,
        f: &mut DVec3,
        fd: &mut DVec3,
    );

    /// As [`Self::pair`] for a contact with the floor or a wall.
    fn wall(
        &self,
        sums: &mut Self::Sums,
        own: &Self::Slot,
        beside: &Self::Beside,
        c: &Contact,
        normal: &NormalForce,
        f: &mut DVec3,
        fd: &mut DVec3,
    );

    /// The sums' result; with `store`, the history they advanced kept in `own` and
    /// `beside`.
    fn finish(
        &self,
        sums: Self::Sums,
        own: &mut Self::Slot,
        beside: &mut Self::Beside,
        store: bool,
    ) -> Self::Out;

    /// Adds to `work` the slot's dissipative work in the half kick by `half`, of which
    /// `translational` is the centre's (called before [`Self::kick`]).
    fn book(
        &self,
        work: &mut f64,
        own: &Self::Slot,
        out: &Self::Out,
        half: f64,
        translational: f64,
    );

    /// The half kick of what the law integrates.
    fn kick(&self, own: &mut Self::Slot, out: &Self::Out, half: f64);

    /// Keeps what a force evaluation leaves in the slot (the angular accelerations).
    fn keep(&self, own: &mut Self::Slot, out: &Self::Out);
}

impl TangentialPass for NoTangential {
    type Slot = ();
    type Beside = ();
    type Sums = ();
    type Out = ();
    const KEEPS_DISSIPATION: bool = false;

    #[inline(always)]
    fn begin(&self, _: usize) {}
    #[inline(always)]
    fn pair(
        &self,
        _: &mut (),
        _: &(),
        _: &(),
        _: usize,
        _: &Contact,
        _: &NormalForce,
        _: &mut DVec3,
        _: &mut DVec3,
    ) {
    }
    #[inline(always)]
    fn wall(
        &self,
        _: &mut (),
        _: &(),
        _: &(),
        _: &Contact,
        _: &NormalForce,
        _: &mut DVec3,
        _: &mut DVec3,
    ) {
    }
    #[inline(always)]
    fn finish(&self, _: (), _: &mut (), _: &mut (), _: bool) {}
    #[inline(always)]
    fn book(&self, work: &mut f64, _: &(), _: &(), _: f64, translational: f64) {
        *work += translational;
    }
    #[inline(always)]
    fn kick(&self, _: &mut (), _: &(), _: f64) {}
    #[inline(always)]
    fn keep(&self, _: &mut (), _: &()) {}
}

/// The neighbour lists and container as the kernel reads them, with the positions and
/// the predicted velocities.
#[derive(Clone, Copy)]
pub(in crate::world) struct Gather<'a> {
    pub(in crate::world) pos: &'a [DVec3],
    pub(in crate::world) vpred: &'a [DVec3],
    nl_count: &'a [u32],
    nl_list: &'a [u32],
    stride: usize,
    pub(in crate::world) radius: f64,
    /// r + skin: within this of the floor or a wall a grain's own speed is live.
    near: f64,
    pub(in crate::world) side: f64,
    pub(in crate::world) wall_height: f64,
}

impl<'a> Gather<'a> {
    pub(in crate::world) fn new(
        pos: &'a [DVec3],
        vpred: &'a [DVec3],
        nl: &'a NeighbourList,
        params: &Params,
    ) -> Gather<'a> {
        Gather {
            pos,
            vpred,
            nl_count: &nl.count,
            nl_list: &nl.list,
            stride: nl.stride,
            radius: params.radius,
            near: params.radius + params.skin,
            side: params.box_side,
            wall_height: params.wall_height,
        }
    }

    #[inline(always)]
    pub(in crate::world) fn row(&self, s: usize) -> &'a [u32] {
        &self.nl_list[s * self.stride..s * self.stride + self.nl_count[s] as usize]
    }

    /// The squared speed slot s adds to the live bound on its own, near the floor or
    /// a wall (see [`World::live_approach_speed_bound`](crate::world::World)).
    #[inline(always)]
    pub(in crate::world) fn own_bound2(&self, s: usize) -> f64 {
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
    pub(in crate::world) fn bound2(&self, s: usize) -> f64 {
        let vi = self.vpred[s];
        self.row(s).iter().fold(self.own_bound2(s), |m2, &t| {
            m2.max((vi - self.vpred[t as usize]).length_squared())
        })
    }
}

/// The read-only view of one force pass: the lists, the normal law of each pairing
/// and the tangential law's pass.
pub(in crate::world) struct ForceCtx<'a, N, T> {
    pub(in crate::world) gather: Gather<'a>,
    pub(in crate::world) gg: N,
    pub(in crate::world) gw: N,
    pub(in crate::world) tangential: T,
    pub(in crate::world) inv_mass: f64,
    pub(in crate::world) mass: f64,
    /// What gravity subtracts from f / m: (0, 0, g), or tilted ([`World::set_slope`](crate::world::World::set_slope)).
    pub(in crate::world) gravity: DVec3,
    pub(in crate::world) drag: f64,
}

/// What the forces on one slot come to.
pub(in crate::world) struct SlotForces<O> {
    pub(in crate::world) acc: DVec3,
    /// The dissipative part of the force (damping and drag), when taken.
    pub(in crate::world) fdiss: DVec3,
    /// The tangential law's result.
    pub(in crate::world) extra: O,
    /// The slot's share of the squared live bound, when taken (else 0).
    pub(in crate::world) bound2: f64,
}

impl<N: NormalLaw, T: TangentialPass> ForceCtx<'_, N, T> {
    /// The forces on slot s: Eq. (1) with the contact forces of the normal law (the
    /// paper's: Eqs. 2, 4, 5) and the tangential law, drag and gravity. With TRACK the
    /// dissipative part of the force; with BOUND slot s's share of the squared live
    /// bound; with `store` the tangential history advanced into `own` and `beside`.
    #[inline(always)]
    pub(in crate::world) fn slot<const TRACK: bool, const BOUND: bool>(
        &self,
        s: usize,
        own: &mut T::Slot,
        beside: &mut T::Beside,
        store: bool,
    ) -> SlotForces<T::Out> {
        let g = &self.gather;
        let xi = g.pos[s];
        let vi = g.vpred[s];
        let mut f = DVec3::ZERO;
        let mut fd = DVec3::ZERO;
        let mut sums = self.tangential.begin(s);
        let mut m2 = if BOUND { g.own_bound2(s) } else { 0.0 };
        let two_r = 2.0 * g.radius;
        let reach2 = two_r * two_r;
        // Two phases: a branch-free filter keeps the list entries in contact (about
        // half of them, in no predictable pattern), then the force loop runs over those
        // alone. Contacts keep their list order, so the sum is the same as one loop's.
        let mut hits = [0u32; FILTER_CAP];
        let mut hit_d2 = [0.0f64; FILTER_CAP];
        let mut nhit = 0usize;
        for chunk in g.row(s).chunks(FILTER_CAP) {
            for &t in chunk {
                let d2 = (xi - g.pos[t as usize]).length_squared();
                if BOUND {
                    m2 = m2.max((vi - g.vpred[t as usize]).length_squared());
                }
                hits[nhit] = t;
                hit_d2[nhit] = d2;
                nhit += (d2 < reach2) as usize;
            }
            // The contacts four at a time: their geometry and roots as one batch (see
            // `Quad`), then each contact's force in list order.
            for q in (0..nhit).step_by(4) {
                let d2 = hit_d2[q..q + 4]
                    .try_into()
                    .expect("FILTER_CAP is a multiple of 4");
                let quad = N::quad(d2, two_r);
                for (l, &t) in hits[q..nhit.min(q + 4)].iter().enumerate() {
                    let t = t as usize;
                    let c = quad.contact(l, xi - g.pos[t], vi - g.vpred[t]);
                    let normal = self.gg.force_from(c.delta, quad.roots[l], c.normal_speed());
                    f += c.n * normal.total;
                    if TRACK {
                        fd -= c.n * normal.damping;
                    }
                    self.tangential
                        .pair(&mut sums, own, beside, t, &c, &normal, &mut f, &mut fd);
                }
            }
            nhit = 0;
        }
        for_each_wall(xi, g.radius, g.side, g.wall_height, |n, delta| {
            let c = Contact::wall(n, delta, vi);
            let normal = self.gw.force(delta, c.normal_speed());
            f += n * normal.total;
            if TRACK {
                fd -= n * normal.damping;
            }
            self.tangential
                .wall(&mut sums, own, beside, &c, &normal, &mut f, &mut fd);
        });
        if self.drag > 0.0 {
            let drag = self.drag * self.mass * vi;
            f -= drag;
            if TRACK {
                fd -= drag;
            }
        }
        SlotForces {
            acc: f * self.inv_mass - self.gravity,
            fdiss: fd,
            extra: self.tangential.finish(sums, own, beside, store),
            bound2: m2,
        }
    }

    /// [`Self::slot`] with the flags as values.
    #[inline(always)]
    fn slot_with(
        &self,
        track: bool,
        bound: bool,
        s: usize,
        own: &mut T::Slot,
        beside: &mut T::Beside,
        store: bool,
    ) -> SlotForces<T::Out> {
        match (track, bound) {
            (true, true) => self.slot::<true, true>(s, own, beside, store),
            (true, false) => self.slot::<true, false>(s, own, beside, store),
            (false, true) => self.slot::<false, true>(s, own, beside, store),
            (false, false) => self.slot::<false, false>(s, own, beside, store),
        }
    }
}

/// The settings of one force-kick pass.
#[derive(Clone, Copy)]
pub(in crate::world) struct KickPass {
    /// dt / 2.
    pub(in crate::world) half: f64,
    /// Whether the dissipative work is taken.
    pub(in crate::world) track: bool,
    /// Whether the live bound is taken on the way.
    pub(in crate::world) bound: bool,
    /// Whether the pass applies the second half kick and keeps the tangential history
    /// (else it only evaluates).
    pub(in crate::world) kick: bool,
}

/// The force-kick pass of one force context, chunk by chunk.
struct KickBody<'c, 'a, N, T> {
    ctx: &'c ForceCtx<'a, N, T>,
    pass: KickPass,
}

/// One chunk's slices of the arrays a force-kick pass writes: accelerations,
/// velocities, dissipative forces and the tangential law's slots and what it keeps
/// beside them.
type KickParts<'s, S, B> = (
    &'s mut [DVec3],
    &'s mut [DVec3],
    &'s mut [DVec3],
    &'s mut [S],
    &'s mut [B],
);

impl<'s, N: NormalLaw, T: TangentialPass> ChunkBody<KickParts<'s, T::Slot, T::Beside>>
    for KickBody<'_, '_, N, T>
{
    /// The chunk's dissipative work and squared live bound.
    type Out = (f64, f64);

    /// Accelerations, dissipative forces when kept, and the half kick. With tracking,
    /// the work of the dissipative force in each half kick is taken exactly as the
    /// kick applies it: dt/2 F_d . (v_before + v_after) / 2. (The first half kick's
    /// share is taken in `kick_drift`.)
    #[inline(always)]
    fn chunk(
        &self,
        c: usize,
        (acc, vel, fdiss, slots, beside): KickParts<'s, T::Slot, T::Beside>,
    ) -> (f64, f64) {
        let KickPass {
            half,
            track,
            bound,
            kick,
        } = self.pass;
        let (ctx, law) = (self.ctx, &self.ctx.tangential);
        let keep_fd = track || T::KEEPS_DISSIPATION;
        let mut work = 0.0;
        let mut bound2 = 0.0_f64;
        for k in 0..acc.len() {
            let s = c * CHUNK + k;
            let out = ctx.slot_with(keep_fd, bound, s, &mut slots[k], &mut beside[k], kick);
            bound2 = bound2.max(out.bound2);
            if kick {
                let v_new = vel[k] + half * out.acc;
                if track {
                    let translational = 0.5 * half * out.fdiss.dot(vel[k] + v_new);
                    law.book(&mut work, &slots[k], &out.extra, half, translational);
                }
                vel[k] = v_new;
                law.kick(&mut slots[k], &out.extra, half);
            }
            if keep_fd {
                fdiss[k] = out.fdiss;
            }
            acc[k] = out.acc;
            law.keep(&mut slots[k], &out.extra);
        }
        (work, bound2)
    }
}

/// The arrays a force-kick pass writes, over the active slots.
pub(in crate::world) struct KickArrays<'s, S, B> {
    pub(in crate::world) acc: &'s mut [DVec3],
    pub(in crate::world) vel: &'s mut [DVec3],
    pub(in crate::world) fdiss: &'s mut [DVec3],
    pub(in crate::world) slots: &'s mut [S],
    pub(in crate::world) beside: &'s mut [B],
}

/// Runs the force-kick pass over the active slots, each chunk's (work, squared bound)
/// into `out`.
pub(in crate::world) fn force_kick_pass<N: NormalLaw, T: TangentialPass>(
    isa: Isa,
    ctx: &ForceCtx<'_, N, T>,
    pass: KickPass,
    arrays: KickArrays<'_, T::Slot, T::Beside>,
    out: &mut Vec<(f64, f64)>,
) {
    let n = arrays.acc.len();
    out.resize(n.div_ceil(CHUNK), (0.0, 0.0));
    let parts = (
        arrays.acc,
        arrays.vel,
        arrays.fdiss,
        arrays.slots,
        arrays.beside,
    );
    for_each_chunk(isa, n, parts, out, &KickBody { ctx, pass });
}

/// The forces on `slots` alone, evaluated, not stepped (the tangential history is read,
/// not advanced): each slot's acceleration and dissipative force, and what the
/// tangential law keeps, handed to `put`.
pub(in crate::world) fn evaluate_slots<N: NormalLaw, T: TangentialPass>(
    ctx: &ForceCtx<'_, N, T>,
    slots: &[usize],
    own: impl Fn(usize) -> (T::Slot, T::Beside),
) -> Vec<(usize, SlotForces<T::Out>)> {
    slots
        .iter()
        .map(|&s| {
            let (mut row, mut beside) = own(s);
            // Their rows add nothing new to the live bound: each pair with an active
            // grain is in that grain's row, and a sleeper was at rest.
            (s, ctx.slot::<true, false>(s, &mut row, &mut beside, false))
        })
        .collect()
}
