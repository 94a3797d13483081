//! Per-grain state, structure-of-arrays by slot, and the map between stable grain ids
//! and slots.

use super::snapshot_error::SnapshotError;
use super::status::Status;
use crate::store::{Decoder, Encoder};
use glam::DVec3;

/// State kept by slot outside [`Grains`] (a contact law's history, see
/// `friction::spin`), moved as the slots move.
pub(super) trait PerSlot {
    /// Slots `a` and `b` trade what they hold.
    fn swap(&mut self, a: usize, b: usize);
    /// Slot k gets what slot `order[k]` held.
    fn permute(&mut self, order: &[u32]);
    /// A slot appended, holding a grain at rest.
    fn push(&mut self);
}

/// The state of every grain, by slot. Slots `0..n_active` are the active grains; the
/// neighbour-list build orders the rest (asleep, then gone).
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Grains {
    pub(super) pos: Vec<DVec3>,
    pub(super) vel: Vec<DVec3>,
    /// Acceleration at the last force evaluation (zero for grains not active).
    pub(super) acc: Vec<DVec3>,
    /// Predicted velocity v + dt/2 a at which the damping force is evaluated.
    pub(super) vpred: Vec<DVec3>,
    /// Dissipative force (Eq. 4/5 damping plus preparation drag) on each grain at the
    /// last force evaluation; kept only while energy is tracked.
    pub(super) fdiss: Vec<DVec3>,
    pub(super) status: Vec<Status>,
    pub(super) n_active: usize,
    /// The grain id in each slot, and the slot of each grain id.
    pub(super) ids: Vec<u32>,
    pub(super) slot_of: Vec<u32>,
}

/// Working memory of [`Grains::permute`], kept to stay allocation-free in the step.
#[derive(Clone, Debug, Default)]
pub(super) struct PermuteScratch {
    v3: Vec<DVec3>,
    status: Vec<Status>,
    ids: Vec<u32>,
}

impl Grains {
    /// Grains at `positions` with `velocities`, ids in the given order, all active.
    pub(super) fn new(positions: Vec<DVec3>, velocities: Vec<DVec3>) -> Grains {
        let n = positions.len();
        Grains {
            acc: vec![DVec3::ZERO; n],
            vpred: velocities.clone(),
            fdiss: vec![DVec3::ZERO; n],
            pos: positions,
            vel: velocities,
            status: vec![Status::Active; n],
            n_active: n,
            ids: (0..n as u32).collect(),
            slot_of: (0..n as u32).collect(),
        }
    }

    /// Appends an active grain in the last slot (and one to `extra`); returns its id.
    pub(super) fn push(
        &mut self,
        position: DVec3,
        velocity: DVec3,
        extra: &mut dyn PerSlot,
    ) -> usize {
        let id = self.pos.len();
        self.pos.push(position);
        self.vel.push(velocity);
        self.vpred.push(velocity);
        self.acc.push(DVec3::ZERO);
        self.fdiss.push(DVec3::ZERO);
        self.status.push(Status::Active);
        self.ids.push(id as u32);
        self.slot_of.push(id as u32);
        extra.push();
        id
    }

    pub(super) fn len(&self) -> usize {
        self.pos.len()
    }

    #[inline]
    pub(super) fn slot(&self, id: usize) -> usize {
        self.slot_of[id] as usize
    }

    /// The per-slot vector arrays, each moved the same way by [`Grains::swap`] and
    /// [`Grains::permute`].
    fn vector_arrays(&mut self) -> [&mut Vec<DVec3>; 5] {
        [
            &mut self.pos,
            &mut self.vel,
            &mut self.acc,
            &mut self.vpred,
            &mut self.fdiss,
        ]
    }

    /// Swaps everything two slots hold (state and id, and `extra`'s).
    pub(super) fn swap(&mut self, a: usize, b: usize, extra: &mut dyn PerSlot) {
        for arr in self.vector_arrays() {
            arr.swap(a, b);
        }
        self.status.swap(a, b);
        extra.swap(a, b);
        self.ids.swap(a, b);
        self.slot_of[self.ids[a] as usize] = a as u32;
        self.slot_of[self.ids[b] as usize] = b as u32;
    }

    /// Permutes every per-slot array so slot k holds what slot `order[k]` held. Only
    /// the span between the first and the last slot that moves is copied: a list
    /// build re-sorts the few active grains at the front and leaves most of the
    /// sleepers behind them in place. `extra` is permuted too.
    pub(super) fn permute(
        &mut self,
        order: &[u32],
        scratch: &mut PermuteScratch,
        extra: &mut dyn PerSlot,
    ) {
        let moves = |(k, &o): (usize, &u32)| o as usize != k;
        let Some(lo) = order.iter().enumerate().position(moves) else {
            return;
        };
        let hi = order.len() - order.iter().enumerate().rev().position(moves).unwrap_or(0);
        extra.permute(order);
        let order = &order[lo..hi];
        for arr in self.vector_arrays() {
            gather(&mut arr[lo..hi], order, lo, &mut scratch.v3);
        }
        gather(&mut self.status[lo..hi], order, lo, &mut scratch.status);
        gather(&mut self.ids[lo..hi], order, lo, &mut scratch.ids);
        for s in lo..hi {
            self.slot_of[self.ids[s] as usize] = s as u32;
        }
    }

    /// Rebuilds `slot_of` from `ids`.
    pub(super) fn index_ids(&mut self) {
        self.slot_of.resize(self.ids.len(), 0);
        for (s, &id) in self.ids.iter().enumerate() {
            self.slot_of[id as usize] = s as u32;
        }
    }

    /// The lengths of the per-slot state arrays (all equal to the grain count).
    fn lens(&self) -> [usize; 6] {
        [
            self.status.len(),
            self.pos.len(),
            self.vel.len(),
            self.acc.len(),
            self.vpred.len(),
            self.fdiss.len(),
        ]
    }

    pub(super) fn encode(&self, e: &mut Encoder) {
        e.len(self.n_active);
        e.u32s(&self.ids);
        let status: Vec<u8> = self.status.iter().map(|&s| s as u8).collect();
        e.bytes(&status);
        for v in [&self.pos, &self.vel, &self.acc, &self.vpred, &self.fdiss] {
            e.vec3s(v);
        }
    }

    /// Reads what [`Grains::encode`] wrote and refuses arrays of unequal lengths,
    /// repeated or out-of-range ids and unknown statuses.
    pub(super) fn decode(d: &mut Decoder) -> Result<Grains, SnapshotError> {
        let n_active = d.u64()? as usize;
        let ids = d.u32s()?;
        let status = d.bytes()?;
        let mut g = Grains {
            n_active,
            ids,
            pos: d.vec3s()?,
            vel: d.vec3s()?,
            acc: d.vec3s()?,
            vpred: d.vec3s()?,
            fdiss: d.vec3s()?,
            ..Grains::default()
        };
        let n = g.ids.len();
        let lens = [
            status.len(),
            g.pos.len(),
            g.vel.len(),
            g.acc.len(),
            g.vpred.len(),
            g.fdiss.len(),
        ];
        if lens.iter().any(|&l| l != n) || g.n_active > n {
            return Err(SnapshotError::ArrayLengths { n, lens });
        }
        let mut seen = vec![false; n];
        for &id in &g.ids {
            if id as usize >= n || std::mem::replace(&mut seen[id as usize], true) {
                return Err(SnapshotError::GrainId(id));
            }
        }
        g.status = status
            .iter()
            .map(|&b| Status::from_byte(b))
            .collect::<Option<_>>()
            .ok_or(SnapshotError::UnknownStatus)?;
        g.index_ids();
        Ok(g)
    }

    /// The array-lengths error naming these grains' arrays.
    pub(super) fn lengths_error(&self) -> SnapshotError {
        SnapshotError::ArrayLengths {
            n: self.ids.len(),
            lens: self.lens(),
        }
    }
}

/// `span[k] = old span[order[k] - lo]`: the permutation of the slots from `lo` on,
/// which maps the span onto itself (no slot moves across its ends).
fn gather<T: Copy>(span: &mut [T], order: &[u32], lo: usize, buf: &mut Vec<T>) {
    buf.clear();
    buf.extend_from_slice(span);
    for (x, &o) in span.iter_mut().zip(order) {
        *x = buf[o as usize - lo];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    impl PerSlot for () {
        fn swap(&mut self, _: usize, _: usize) {}
        fn permute(&mut self, _: &[u32]) {}
        fn push(&mut self) {}
    }

    /// Six grains told apart by every array they hold.
    fn grains() -> Grains {
        let at = |k: usize| DVec3::new(k as f64, 0.5 * k as f64, -(k as f64));
        let mut g = Grains::new(
            (0..6).map(at).collect(),
            (0..6).map(|k| at(k) * 2.0).collect(),
        );
        for k in 0..6 {
            g.acc[k] = at(k) * 3.0;
            g.vpred[k] = at(k) * 4.0;
            g.fdiss[k] = at(k) * 5.0;
            g.status[k] = [Status::Active, Status::Asleep, Status::Gone][k % 3];
        }
        g
    }

    /// A permutation that moves a middle span only (and one that moves nothing) gives
    /// every array what a gather of the whole arrays gives.
    #[test]
    fn permute_of_a_span_is_the_whole_gather() {
        for order in [
            [0u32, 1, 2, 3, 4, 5],
            [0, 3, 1, 2, 4, 5],
            [5, 4, 3, 2, 1, 0],
        ] {
            let before = grains();
            let mut g = grains();
            g.permute(&order, &mut PermuteScratch::default(), &mut ());
            for (k, &o) in order.iter().enumerate() {
                let o = o as usize;
                assert_eq!(g.pos[k], before.pos[o]);
                assert_eq!(g.vel[k], before.vel[o]);
                assert_eq!(g.acc[k], before.acc[o]);
                assert_eq!(g.vpred[k], before.vpred[o]);
                assert_eq!(g.fdiss[k], before.fdiss[o]);
                assert_eq!(g.status[k], before.status[o]);
                assert_eq!(g.ids[k], before.ids[o]);
                assert_eq!(g.slot(g.ids[k] as usize), k);
            }
        }
    }
}
