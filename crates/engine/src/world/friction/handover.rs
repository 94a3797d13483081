//! The two copies of a grain-grain spring across status changes. Each grain keeps its
//! own copy of a contact's spring (its partner keeps -xi, see `spin::Spring`), and both
//! advance it by the same relative motion while both are active. A sleeping grain does
//! not step, so its copy stands still while an active partner's advances; were the
//! stale copy used on waking, the pair's tangential forces would not be equal and
//! opposite. So:
//! - a grain put to sleep hands its copies to its sleeping partners (theirs were stale
//!   and it held the advanced ones);
//! - a woken grain takes its copies from its active partners (xi negated, the rolling
//!   displacement as it is), keeps those of partners that slept or wake with it (the
//!   later sleeper handed them over), and drops those of partners it no longer
//!   touches (a spring lives only while its contact does).

use super::spin::{RollRow, Spin, SpinSlot, Spring, FLOOR_ID, NO_ROLLS, SPRINGS_PER_GRAIN};
use crate::world::status::Status;
use crate::world::World;
use glam::DVec3;

impl World {
    /// Brings the spring copies of the grains in `changed` (id, from, to) back into
    /// agreement after their status changes, lists already patched (see the module).
    pub(in crate::world) fn hand_over_springs(&mut self, changed: &[(usize, Status, Status)]) {
        if self.friction.is_none() {
            return;
        }
        for &(id, _, to) in changed {
            if to == Status::Asleep {
                self.hand_to_sleepers(id);
            }
        }
        let mut woken: Vec<u32> = changed
            .iter()
            .filter(|c| c.2 == Status::Active)
            .map(|c| c.0 as u32)
            .collect();
        woken.sort_unstable();
        for &id in &woken {
            self.take_from_active(id as usize, &woken);
        }
    }

    /// Grain `id`, just asleep: its sleeping partners get its copies, negated.
    fn hand_to_sleepers(&mut self, id: usize) {
        let g = &self.grains;
        let s = g.slot(id);
        let own: SpinSlot = self.spin.slots[s];
        for (k, spring) in own.springs[..own.count as usize].iter().enumerate() {
            if spring.partner >= FLOOR_ID {
                continue;
            }
            let p = g.slot(spring.partner as usize);
            if g.status[p] == Status::Asleep {
                let mirrored = Spring {
                    partner: id as u32,
                    xi: -spring.xi,
                    ..*spring
                };
                let roll = self.spin.roll(s, k);
                put_spring(&mut self.spin, p, mirrored, roll);
            }
        }
    }

    /// Grain `id`, just woken (with the grains `woken`, sorted): its springs rebuilt
    /// from its active partners' copies and its own still-touching ones.
    fn take_from_active(&mut self, id: usize, woken: &[u32]) {
        let g = &self.grains;
        let s = g.slot(id);
        let two_r2 = (2.0 * self.params.radius).powi(2);
        let touching = |t: usize| g.pos[s].distance_squared(g.pos[t]) < two_r2;
        let stayed_active =
            |t: usize| g.status[t] == Status::Active && woken.binary_search(&g.ids[t]).is_err();
        let own = self.spin.slots[s];
        let mut row = Row {
            slot: SpinSlot { count: 0, ..own },
            rolls: NO_ROLLS,
        };
        for (k, spring) in own.springs[..own.count as usize].iter().enumerate() {
            let keep = spring.partner >= FLOOR_ID || {
                let p = g.slot(spring.partner as usize);
                !stayed_active(p) && touching(p)
            };
            if keep {
                row.push(*spring, self.spin.roll(s, k));
            }
        }
        for &t in self.lists.row(s) {
            let t = t as usize;
            if !stayed_active(t) || !touching(t) {
                continue;
            }
            let theirs = &self.spin.slots[t];
            if let Some(k) = theirs.springs[..theirs.count as usize]
                .iter()
                .position(|sp| sp.partner == id as u32)
            {
                let mirrored = Spring {
                    partner: g.ids[t],
                    xi: -theirs.springs[k].xi,
                    ..theirs.springs[k]
                };
                row.push(mirrored, self.spin.roll(t, k));
            }
        }
        self.spin.slots[s] = row.slot;
        if let Some(rolls) = self.spin.rolls.get_mut(s) {
            *rolls = row.rolls;
        }
    }
}

/// A slot's springs with their rolling displacements, as they are rebuilt.
struct Row {
    slot: SpinSlot,
    rolls: RollRow,
}

impl Row {
    /// Appends a spring and its rolling displacement; a full row drops them (as the
    /// kernel's `keep`).
    fn push(&mut self, spring: Spring, roll: DVec3) {
        let n = self.slot.count as usize;
        if n < SPRINGS_PER_GRAIN {
            self.slot.springs[n] = spring;
            self.rolls[n] = roll;
            self.slot.count += 1;
        }
    }
}

/// Replaces the spring slot `s` keeps for `spring.partner` and its rolling
/// displacement, or adds them.
fn put_spring(spin: &mut Spin, s: usize, spring: Spring, roll: DVec3) {
    let slot = &mut spin.slots[s];
    let n = slot.count as usize;
    let k = match slot.springs[..n]
        .iter()
        .position(|x| x.partner == spring.partner)
    {
        Some(k) => k,
        None if n < SPRINGS_PER_GRAIN => {
            slot.count += 1;
            n
        }
        None => return,
    };
    slot.springs[k] = spring;
    if let Some(rolls) = spin.rolls.get_mut(s) {
        rolls[k] = roll;
    }
}

#[cfg(test)]
mod tests {
    use crate::model::friction::FrictionModel;
    use crate::model::Params;
    use crate::world::{Status, World};
    use glam::DVec3;

    /// Grain 0 resting on grain 1, grain 1 on the floor, both at their static
    /// overlaps (Eq. 2: m g = K delta^{3/2}), with friction: a lasting contact.
    fn pair() -> World {
        let p = Params {
            box_side: 0.1,
            ..Params::default()
        };
        let r = p.radius;
        let probe = World::new(p.clone(), vec![], vec![]).unwrap();
        let weight = p.mass * p.gravity;
        let rest = |hertz: f64, load: f64| (load / hertz).powf(2.0 / 3.0);
        let floor = rest(probe.grain_wall_law().hertz, 2.0 * weight);
        let on_top = rest(probe.grain_grain_law().hertz, weight);
        let z1 = r - floor;
        let pos = vec![
            DVec3::new(0.05, 0.05, z1 + 2.0 * r - on_top),
            DVec3::new(0.05, 0.05, z1),
        ];
        let mut w = World::new(p, pos, vec![DVec3::ZERO; 2]).unwrap();
        w.set_friction(Some(FrictionModel::with_friction(0.5)))
            .unwrap();
        w
    }

    /// Grain `of`'s spring for `partner`, xi.
    fn xi(w: &World, of: u32, partner: u32) -> Option<DVec3> {
        let st = w.friction_state().unwrap();
        st.springs
            .iter()
            .find(|s| s.grain == of && s.partner == partner)
            .map(|s| s.xi)
    }

    /// Grain 0 slides along y over grain 1 for `steps` steps.
    fn slide(w: &mut World, steps: u64) {
        w.set_velocity(0, DVec3::new(0.0, 0.02, 0.0));
        w.run(steps);
    }

    #[test]
    fn a_woken_grain_takes_the_advanced_copy_of_its_active_partner() {
        let mut w = pair();
        w.run(10);
        w.set_statuses(&[(1, Status::Asleep)]);
        slide(&mut w, 200);
        let advanced = xi(&w, 0, 1).unwrap();
        let stale = xi(&w, 1, 0).unwrap();
        // The sleeper's copy stood still while the active one's advanced 200 steps.
        assert!(
            (advanced + stale).length() > 0.1 * advanced.length(),
            "{advanced} {stale}"
        );
        w.set_statuses(&[(1, Status::Active)]);
        assert_eq!(xi(&w, 1, 0), Some(-advanced));
        assert_eq!(xi(&w, 0, 1), Some(advanced));
    }

    #[test]
    fn a_grain_put_to_sleep_hands_its_copies_to_its_sleeping_partners() {
        let mut w = pair();
        w.run(10);
        w.set_statuses(&[(1, Status::Asleep)]);
        slide(&mut w, 200);
        w.set_statuses(&[(0, Status::Asleep)]);
        let held = xi(&w, 0, 1).unwrap();
        assert_eq!(xi(&w, 1, 0), Some(-held));
        // Woken together, both keep the copies they agree on.
        w.set_statuses(&[(0, Status::Active), (1, Status::Active)]);
        assert_eq!(xi(&w, 1, 0), Some(-held));
    }

    #[test]
    fn a_woken_grain_drops_the_springs_of_partners_it_no_longer_touches() {
        let mut w = pair();
        w.run(10);
        w.set_statuses(&[(0, Status::Asleep)]);
        assert!(xi(&w, 0, 1).is_some());
        // Grain 1 leaves while grain 0 sleeps: its own copy ends with the contact,
        // grain 0's stale one must not come back.
        w.set_velocity(1, DVec3::new(1.0, 0.0, 0.0));
        w.run(200);
        assert_eq!(xi(&w, 1, 0), None);
        w.set_statuses(&[(0, Status::Active)]);
        assert_eq!(xi(&w, 0, 1), None);
    }
}
