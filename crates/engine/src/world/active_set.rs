//! The active set: which grains are integrated. Status changes move energy to the
//! books, patch the neighbour lists for wakes and sleeps (see `neighbours`), and give
//! woken grains their acceleration.

use super::forces::kernel::evaluate_slots;
use super::neighbours::list_cutoff;
use super::status::Status;
use super::World;
use crate::model::contact::NoTangential;
use glam::DVec3;

/// A status change that took effect: grain id, from, to.
type Move = (usize, Status, Status);

impl World {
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
    /// to `Energy::removed`. Wakes and sleeps patch the neighbour lists in place; a
    /// departure rebuilds them.
    pub fn set_statuses(&mut self, changes: &[(usize, Status)]) {
        if changes.is_empty() {
            return;
        }
        self.forget_tops();
        let (moved, departed) = self.change_statuses(changes);
        let woken = moved.iter().filter(|m| m.2 == Status::Active);
        self.rates_after_statuses(woken.map(|m| m.0));
        // Also after a partial patch: the rebuild sorts by status from any order.
        if departed || !self.patch_lists(&moved) {
            self.rebuild();
        }
        self.hand_over_springs(&moved);
        if moved.iter().any(|m| m.2 == Status::Active) {
            self.evaluate_woken(&moved);
        }
    }

    /// Sets the new statuses in place (slots unchanged) and books the energy they take
    /// out of the scene; returns the changes that took effect and whether a grain left.
    fn change_statuses(&mut self, changes: &[(usize, Status)]) -> (Vec<Move>, bool) {
        let m = self.params.mass;
        let g = self.params.gravity;
        let mut moved = Vec::new();
        let mut departed = false;
        let grains = &mut self.grains;
        for &(id, to) in changes {
            let s = grains.slot(id);
            let from = grains.status[s];
            if from == to || from == Status::Gone {
                continue;
            }
            match to {
                Status::Asleep => {
                    self.books.removed += 0.5 * m * grains.vel[s].length_squared();
                    grains.vel[s] = DVec3::ZERO;
                }
                Status::Gone => {
                    self.books.removed +=
                        0.5 * m * grains.vel[s].length_squared() + m * g * grains.pos[s].z;
                    departed = true;
                }
                Status::Active => {}
            }
            moved.push((id, from, to));
            grains.acc[s] = DVec3::ZERO;
            grains.vpred[s] = grains.vel[s];
            grains.fdiss[s] = DVec3::ZERO;
            grains.status[s] = to;
        }
        for &(id, _, to) in &moved {
            self.stop_spin(self.grains.slot(id), to);
        }
        (moved, departed)
    }

    /// Patches the lists for each wake and sleep in turn; false at the first change
    /// that cannot be patched (the caller rebuilds).
    fn patch_lists(&mut self, moved: &[Move]) -> bool {
        let cutoff = list_cutoff(&self.params);
        let (lists, grains, scratch) = (&mut self.lists, &mut self.grains, &mut self.scratch);
        let spin = &mut self.spin.moves(&mut scratch.spin);
        let list = &mut scratch.list;
        moved.iter().all(|&(id, from, to)| match (from, to) {
            (Status::Asleep, Status::Active) => lists.wake(grains, spin, id, cutoff, list),
            (Status::Active, Status::Asleep) => lists.sleep(grains, spin, id, cutoff, list),
            _ => false,
        })
    }

    /// Woken grains need their acceleration before the next half kick; the others keep
    /// theirs, so the trajectory is not disturbed.
    fn evaluate_woken(&mut self, moved: &[Move]) {
        let woken: Vec<usize> = moved
            .iter()
            .filter(|m| m.2 == Status::Active)
            .map(|&(id, _, _)| self.grains.slot(id))
            .collect();
        if let Some(model) = self.friction {
            return self.evaluate_woken_frictional(model, &woken);
        }
        let updates = crate::with_kernel_laws!(self.forces.laws, self.arithmetic, |gg, gw| {
            evaluate_slots(&self.force_ctx(gg, gw, NoTangential), &woken, |_| ((), ()))
        });
        for (s, out) in updates {
            self.grains.acc[s] = out.acc;
            self.grains.fdiss[s] = out.fdiss;
        }
    }

    /// Calls `f(asleep neighbour id, gap, speed)` for every sleeping grain in the
    /// neighbour list of an active grain moving faster than `min_speed`, with gap =
    /// distance - 2r (negative in contact) and the active grain's speed.
    pub fn for_each_sleeping_neighbour(&self, min_speed: f64, mut f: impl FnMut(usize, f64, f64)) {
        let two_r = 2.0 * self.params.radius;
        let (g, lists) = (&self.grains, &self.lists);
        for s in 0..g.n_active {
            if lists.sleepers[s] == 0 {
                continue;
            }
            let v = g.vel[s].length();
            if v <= min_speed {
                continue;
            }
            for &t in lists.row(s) {
                let t = t as usize;
                if g.status[t] == Status::Asleep {
                    let gap = (g.pos[s] - g.pos[t]).length() - two_r;
                    f(g.ids[t] as usize, gap, v);
                }
            }
        }
    }
}
