//! In-place list patches for a wake or a sleep: the grain crosses the end of the
//! active prefix by trading slots with its neighbour there, and only the rows that
//! name either of the two are renamed. The splash wakes and sleeps grains a few at a
//! time, thousands of times an impact; a rebuild each time would cost the bed.

use super::{ListScratch, NeighbourList};
use crate::world::grains::{Grains, PerSlot};
use crate::world::status::Status;
use glam::DVec3;

impl NeighbourList {
    /// Moves the woken grain `id` (status already `Active`, slot still past the active
    /// prefix) to the first slot after the active ones, without a rebuild: its row is
    /// searched at the build positions (`anchor`: sleepers have not moved since they
    /// slept), so it is the row a build would have given it, and the rows already
    /// naming it stay right; only the grain it trades slots with is renamed. Returns
    /// false, changing nothing, if the row would overflow the stride (the caller
    /// rebuilds).
    pub(in crate::world) fn wake(
        &mut self,
        grains: &mut Grains,
        extra: &mut dyn PerSlot,
        id: usize,
        cutoff: f64,
        scratch: &mut ListScratch,
    ) -> bool {
        let s = grains.slot(id);
        let q = grains.n_active;
        debug_assert!(s >= q && grains.status[s] == Status::Active);
        let p = self.anchor[s];
        if !self.search_row(s, cutoff, &mut scratch.row) {
            return false;
        }
        let touched = &mut scratch.touched;
        touched.clear();
        self.rows_near(p, q, cutoff, touched);
        // Rows naming the woken grain lose a sleeper.
        for &t in touched.iter() {
            let t = t as usize;
            if self.row(t).contains(&(s as u32)) {
                self.sleepers[t] -= 1;
            }
        }
        let row = &mut scratch.row;
        if s != q {
            self.rows_near(self.anchor[q], q, cutoff, touched);
            touched.sort_unstable();
            touched.dedup();
            for e in row.iter_mut() {
                if *e == q as u32 {
                    *e = s as u32;
                }
            }
            self.swap_slots(grains, extra, [s, q], touched);
        }
        grains.n_active = q + 1;
        let stride = self.stride;
        self.count.resize(q + 1, 0);
        self.count[q] = row.len() as u32;
        self.list.resize((q + 1) * stride, 0);
        self.list[q * stride..q * stride + row.len()].copy_from_slice(row);
        self.sleepers.resize(q + 1, 0);
        self.sleepers[q] = row.iter().filter(|&&t| t as usize > q).count() as u32;
        self.drift_scale[q] = self.drift_scale_of(q);
        true
    }

    /// Fills `row` with the live slots within the cutoff of slot `s` at the build
    /// positions; false if they are more than the stride holds.
    fn search_row(&self, s: usize, cutoff: f64, row: &mut Vec<u32>) -> bool {
        let cut2 = cutoff * cutoff;
        let (anchor, members) = (&self.anchor, &self.members);
        let p = anchor[s];
        row.clear();
        self.grid.for_each_near(p, &self.cell_start, |a, b| {
            for &t in &members[a..b] {
                if t as usize != s && (anchor[t as usize] - p).length_squared() < cut2 {
                    row.push(t);
                }
            }
        });
        row.len() <= self.stride
    }

    /// Moves the grain `id` put to sleep (status already `Asleep`, slot still in the
    /// active prefix) to the first slot after the active ones, without a rebuild: it
    /// keeps its build position (its anchor), so the rows naming it stay right (it
    /// moved less than half the skin from there, and moves no more); its own row is
    /// dropped and the last active grain, which takes its slot, brings its row along.
    /// Returns false, changing nothing, for a grain on a budget wider than half the
    /// skin (it may have moved farther; the caller rebuilds).
    pub(in crate::world) fn sleep(
        &mut self,
        grains: &mut Grains,
        extra: &mut dyn PerSlot,
        id: usize,
        cutoff: f64,
        scratch: &mut ListScratch,
    ) -> bool {
        let u = grains.slot(id);
        let l = grains.n_active - 1;
        debug_assert!(u <= l && grains.status[u] == Status::Asleep);
        if !self.on_half_skin(u) {
            return false;
        }
        let touched = &mut scratch.touched;
        touched.clear();
        self.rows_near(self.anchor[u], l + 1, cutoff, touched);
        // Rows naming the new sleeper gain one (its own row is about to go).
        for &t in touched.iter() {
            let t = t as usize;
            if t != u && self.row(t).contains(&(u as u32)) {
                self.sleepers[t] += 1;
            }
        }
        let stride = self.stride;
        if u != l {
            self.rows_near(self.anchor[l], l + 1, cutoff, touched);
            touched.sort_unstable();
            touched.dedup();
            // Leave the dropped row alone; rename in every other row naming u or l.
            touched.retain(|&t| t as usize != u);
            self.swap_slots(grains, extra, [u, l], touched);
            self.list
                .copy_within(l * stride..(l + 1) * stride, u * stride);
            self.count[u] = self.count[l];
            self.sleepers[u] = self.sleepers[l];
        }
        grains.n_active = l;
        self.count.truncate(l);
        self.sleepers.truncate(l);
        self.list.truncate(l * stride);
        true
    }

    /// Collects into `touched` the active rows (slots below `n_active`) that may name
    /// a grain whose build position is `p`: those within a hair more than the cutoff of
    /// it at their own build positions, so that no row is missed by rounding (a
    /// candidate that does not name the grain is left as it is).
    fn rows_near(&self, p: DVec3, n_active: usize, cutoff: f64, touched: &mut Vec<u32>) {
        let reach2 = cutoff * cutoff * (1.0 + 1e-9);
        let (anchor, members) = (&self.anchor, &self.members);
        self.grid.for_each_near(p, &self.cell_start, |a, b| {
            for &t in &members[a..b] {
                if (t as usize) < n_active && (anchor[t as usize] - p).length_squared() < reach2 {
                    touched.push(t);
                }
            }
        });
    }

    /// Swaps everything two live slots hold (state, id, build position, grid entry) and
    /// renames them in the rows `touched` (the rows themselves stay).
    fn swap_slots(
        &mut self,
        grains: &mut Grains,
        extra: &mut dyn PerSlot,
        [a, b]: [usize; 2],
        touched: &[u32],
    ) {
        let (a32, b32) = (a as u32, b as u32);
        for &t in touched {
            let t = t as usize;
            let row = t * self.stride..t * self.stride + self.count[t] as usize;
            for e in &mut self.list[row] {
                if *e == a32 {
                    *e = b32;
                } else if *e == b32 {
                    *e = a32;
                }
            }
        }
        let (ma, mb) = (self.member_of[a], self.member_of[b]);
        self.members[ma as usize] = b32;
        self.members[mb as usize] = a32;
        self.member_of.swap(a, b);
        self.anchor.swap(a, b);
        self.drift_scale.swap(a, b);
        grains.swap(a, b, extra);
    }
}
