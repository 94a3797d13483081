//! The multirate force pass: per active slot, the contacts that tick at this boundary
//! with their weights, the slot's measure over its whole list, and the half kick; and
//! the measure alone (after the lists or the statuses changed). The frictionless loop
//! of `forces::kernel` with a tick filter and weights (friction is refused with rates).

use super::{Criterion, Measure, MAX_LEVELS};
use crate::model::contact::{Contact, NormalLaw};
use crate::world::chunks::ChunkBody;
use crate::world::forces::for_each_wall;
use crate::world::forces::kernel::{Gather, FILTER_CAP};
use crate::world::CHUNK;
use glam::DVec3;

/// The read-only view of one multirate force pass.
pub(super) struct RateCtx<'a, N> {
    pub(super) gather: Gather<'a>,
    pub(super) gg: N,
    pub(super) gw: N,
    pub(super) inv_mass: f64,
    pub(super) mass: f64,
    pub(super) gravity: DVec3,
    pub(super) drag: f64,
    /// Class by active slot.
    pub(super) rate: &'a [u8],
    /// Classes up to this one tick at this boundary.
    pub(super) level: u32,
    pub(super) crit: Criterion,
    /// dt / 2.
    pub(super) half: f64,
    /// Whether the dissipative work is taken.
    pub(super) track: bool,
    /// Whether the pass applies the second half kick (else it only evaluates).
    pub(super) kick: bool,
}

/// One chunk's results.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct RateOut {
    /// The dissipative work of the half kick.
    pub(super) work: f64,
    /// The squared live bound over the slots that gathered.
    pub(super) bound2: f64,
    /// The same over the slots of each class that ticked.
    pub(super) class_bound2: [f64; MAX_LEVELS as usize + 1],
    /// Slots that gathered.
    pub(super) gathered: u64,
}

/// What the forces on one slot come to.
struct SlotOut {
    acc: DVec3,
    fdiss: DVec3,
    /// The measure taken (`Measure::NONE`: the slot did not gather).
    measure: Measure,
    /// Its squared fastest relative speed (0 when it did not gather).
    m2: f64,
}

/// Slot s's largest overlap with the floor or a wall, calling `f(normal, overlap)` on
/// each of its wall contacts.
#[inline(always)]
fn walls(g: &Gather, s: usize, mut f: impl FnMut(DVec3, f64)) -> f64 {
    let mut most = 0.0_f64;
    for_each_wall(g.pos[s], g.radius, g.side, g.wall_height, |n, delta| {
        most = most.max(delta);
        f(n, delta);
    });
    most
}

impl<N: NormalLaw> RateCtx<'_, N> {
    /// The class at which slot s's pair with slot t ticks: the finer of the two (a
    /// sleeper, beyond the active slots, takes the active grain's).
    #[inline(always)]
    fn pair_class(&self, ks: u8, t: usize) -> u8 {
        match self.rate.get(t) {
            Some(&kt) => ks.min(kt),
            None => ks,
        }
    }

    /// The forces on slot s at this boundary: the normal law (Eqs. 2, 4, 5 for the
    /// paper's) over the pairs that tick, each weighted 2^k by its class k, the floor
    /// and walls weighted by the slot's own class when it ticks, drag and gravity.
    #[inline(always)]
    fn slot(&self, s: usize) -> SlotOut {
        let g = &self.gather;
        let ks = self.rate[s];
        let own = u32::from(ks) <= self.level;
        let row = g.row(s);
        let xi = g.pos[s];
        let vi = g.vpred[s];
        let mut f = DVec3::ZERO;
        let mut fd = DVec3::ZERO;
        if self.drag > 0.0 {
            let drag = self.drag * self.mass * vi;
            f -= drag;
            fd -= drag;
        }
        let ticks = |t: &u32| u32::from(self.pair_class(ks, *t as usize)) <= self.level;
        if !own && !row.iter().any(ticks) {
            return SlotOut {
                acc: f * self.inv_mass - self.gravity,
                fdiss: fd,
                measure: Measure::NONE,
                m2: 0.0,
            };
        }
        let mut m2 = g.own_bound2(s);
        let mut d2min = f64::INFINITY;
        let two_r = 2.0 * g.radius;
        let reach2 = two_r * two_r;
        // As `forces::kernel`: a branch-free filter keeps the contacts that tick, then
        // the force loop runs over those in list order.
        let mut hits = [0u32; FILTER_CAP];
        let mut hit_d2 = [0.0f64; FILTER_CAP];
        let mut hit_w = [0.0f64; FILTER_CAP];
        let mut nhit = 0usize;
        for chunk in row.chunks(FILTER_CAP) {
            for &t in chunk {
                let tu = t as usize;
                let d2 = (xi - g.pos[tu]).length_squared();
                m2 = m2.max((vi - g.vpred[tu]).length_squared());
                d2min = d2min.min(d2);
                let k = self.pair_class(ks, tu);
                hits[nhit] = t;
                hit_d2[nhit] = d2;
                hit_w[nhit] = f64::from(1u32 << k);
                nhit += (d2 < reach2 && u32::from(k) <= self.level) as usize;
            }
            for q in (0..nhit).step_by(4) {
                let d2 = hit_d2[q..q + 4]
                    .try_into()
                    .expect("FILTER_CAP is a multiple of 4");
                let quad = N::quad(d2, two_r);
                for (l, &t) in hits[q..nhit.min(q + 4)].iter().enumerate() {
                    let t = t as usize;
                    let w = hit_w[q + l];
                    let c = quad.contact(l, xi - g.pos[t], vi - g.vpred[t]);
                    let normal = self.gg.force_from(c.delta, quad.roots[l], c.normal_speed());
                    f += c.n * (w * normal.total);
                    fd -= c.n * (w * normal.damping);
                }
            }
            nhit = 0;
        }
        let w_own = f64::from(1u32 << ks);
        let wall_delta = walls(g, s, |n, delta| {
            if own {
                let c = Contact::wall(n, delta, vi);
                let normal = self.gw.force(delta, c.normal_speed());
                f += n * (w_own * normal.total);
                fd -= n * (w_own * normal.damping);
            }
        });
        let delta = wall_delta.max(two_r - d2min.sqrt());
        SlotOut {
            acc: f * self.inv_mass - self.gravity,
            fdiss: fd,
            measure: self.crit.measure(m2, delta, vi.length_squared()),
            m2,
        }
    }
}

/// One chunk's accelerations, velocities, dissipative forces and measures.
type RateParts<'s> = (
    &'s mut [DVec3],
    &'s mut [DVec3],
    &'s mut [DVec3],
    &'s mut [Measure],
);

impl<'s, N: NormalLaw> ChunkBody<RateParts<'s>> for RateCtx<'_, N> {
    type Out = RateOut;

    /// Accelerations, dissipative forces when tracked, measures and the half kick
    /// (its dissipative work taken as `forces::kernel` takes it).
    #[inline(always)]
    fn chunk(&self, c: usize, (acc, vel, fdiss, measures): RateParts<'s>) -> RateOut {
        let mut out = RateOut::default();
        for k in 0..acc.len() {
            let s = c * CHUNK + k;
            let o = self.slot(s);
            if o.measure.need2 >= 0.0 {
                out.gathered += 1;
                out.bound2 = out.bound2.max(o.m2);
                let ks = self.rate[s];
                if u32::from(ks) <= self.level {
                    let b = &mut out.class_bound2[ks as usize];
                    *b = b.max(o.m2);
                }
            }
            if self.kick {
                let v_new = vel[k] + self.half * o.acc;
                if self.track {
                    out.work += 0.5 * self.half * o.fdiss.dot(vel[k] + v_new);
                }
                vel[k] = v_new;
            }
            if self.track {
                fdiss[k] = o.fdiss;
            }
            acc[k] = o.acc;
            measures[k] = o.measure;
        }
        out
    }
}

/// The measure alone, every active slot over its whole list.
pub(super) struct MeasurePass<'a> {
    pub(super) gather: Gather<'a>,
    pub(super) crit: Criterion,
}

impl<'s> ChunkBody<&'s mut [Measure]> for MeasurePass<'_> {
    type Out = ();

    #[inline(always)]
    fn chunk(&self, c: usize, measures: &'s mut [Measure]) {
        let g = &self.gather;
        let two_r = 2.0 * g.radius;
        for (k, m) in measures.iter_mut().enumerate() {
            let s = c * CHUNK + k;
            let xi = g.pos[s];
            let d2min = g
                .row(s)
                .iter()
                .map(|&t| (xi - g.pos[t as usize]).length_squared())
                .fold(f64::INFINITY, f64::min);
            let delta = walls(g, s, |_, _| {}).max(two_r - d2min.sqrt());
            *m = self
                .crit
                .measure(g.bound2(s), delta, g.vpred[s].length_squared());
        }
    }
}
