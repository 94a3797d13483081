//! The per-slot state of the tangential-contact option: each grain's angular
//! velocity and acceleration, and the tangential springs of its contacts keyed by the
//! partner's grain id (a wall by its own id), so they survive the slot re-ordering of
//! a list rebuild, a wake or a sleep, and a state file.

use crate::store::{Decoder, Encoder};
use crate::world::grains::PerSlot;
use crate::world::snapshot_error::SnapshotError;
use glam::DVec3;

/// Springs one grain can hold: 12 touching equal spheres at most (the kissing number)
/// plus the floor and two walls at a corner.
pub(in crate::world) const SPRINGS_PER_GRAIN: usize = 16;

/// The partner id of the floor; the side walls follow it (`floor_or_wall_id`).
pub(in crate::world) const FLOOR_ID: u32 = u32::MAX - 4;

/// The partner id of the plane whose inward normal is `n` (exactly one of +z, +x, -x,
/// +y, -y, as `forces::for_each_wall` gives them).
#[inline(always)]
pub(in crate::world) fn floor_or_wall_id(n: DVec3) -> u32 {
    FLOOR_ID
        + if n.z > 0.0 {
            0
        } else if n.x > 0.0 {
            1
        } else if n.x < 0.0 {
            2
        } else if n.y > 0.0 {
            3
        } else {
            4
        }
}

/// A contact's tangential displacement xi as grain i keeps it (its partner keeps -xi),
/// with the stiffness k_t it had at its last step (its energy is 1/2 k_t xi^2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(in crate::world) struct Spring {
    pub(in crate::world) partner: u32,
    pub(in crate::world) xi: DVec3,
    pub(in crate::world) stiffness: f64,
}

/// The rolling displacements xi_r (`model::contact::rolling`) of a slot's contacts,
/// in the order of its springs (its partner keeps the same). Kept apart from the
/// slots ([`Spin::rolls`]) so that without rolling resistance a slot is as small as
/// before the option existed: the force pass walks the slots, and a wider stride
/// costs a frictional pass about a tenth of its time.
pub(in crate::world) type RollRow = [DVec3; SPRINGS_PER_GRAIN];

/// A row of rolling displacements with nothing kept.
pub(in crate::world) const NO_ROLLS: RollRow = [DVec3::ZERO; SPRINGS_PER_GRAIN];

/// What one slot holds besides the translational state. Springs past `count` are not
/// state (the pass leaves them as they were), so equality ignores them.
#[derive(Clone, Copy, Debug, Default)]
pub(in crate::world) struct SpinSlot {
    /// Angular velocity omega (rad/s).
    pub(in crate::world) omega: DVec3,
    /// Angular acceleration tau / I at the last force evaluation.
    pub(in crate::world) alpha: DVec3,
    /// The dissipative part of the torque over I at the last force evaluation (for the
    /// energy books, as `Grains::fdiss`).
    pub(in crate::world) tdiss: DVec3,
    pub(in crate::world) count: u32,
    pub(in crate::world) springs: [Spring; SPRINGS_PER_GRAIN],
}

impl PartialEq for SpinSlot {
    fn eq(&self, other: &SpinSlot) -> bool {
        let n = self.count as usize;
        self.omega == other.omega
            && self.alpha == other.alpha
            && self.tdiss == other.tdiss
            && self.count == other.count
            && self.springs[..n] == other.springs[..n]
    }
}

impl SpinSlot {
    /// The spring kept for `partner` and its place in the row, or an unstretched one
    /// (a new contact) and `None`.
    #[inline(always)]
    pub(in crate::world) fn spring(&self, partner: u32) -> (Spring, Option<usize>) {
        match self.springs[..self.count as usize]
            .iter()
            .position(|s| s.partner == partner)
        {
            Some(k) => (self.springs[k], Some(k)),
            None => (
                Spring {
                    partner,
                    ..Spring::default()
                },
                None,
            ),
        }
    }
}

/// The spin state of every slot; empty when the option is off, so that it costs the
/// frictionless model nothing but an emptiness test per re-ordering.
#[derive(Clone, Debug, Default, PartialEq)]
pub(in crate::world) struct Spin {
    /// Predicted angular velocity omega + dt/2 alpha at which the contact-point
    /// velocity is taken (as the translational v_pred; see `world`). Apart from
    /// `slots` because every force evaluation reads the partners' while it writes
    /// its own slots.
    pub(in crate::world) omega_pred: Vec<DVec3>,
    /// The mid-step velocity v + dt/2 a and angular velocity of the step in progress
    /// (the step's drift velocity), by which the springs advance: xi += dt v_t(t + dt/2),
    /// as the positions do, so a sticking contact is as time-reversible as the drift.
    pub(in crate::world) mid: Vec<[DVec3; 2]>,
    pub(in crate::world) slots: Vec<SpinSlot>,
    /// Each slot's rolling displacements, in the order of its springs; empty without
    /// rolling resistance.
    pub(in crate::world) rolls: Vec<RollRow>,
}

/// Working memory of [`Spin::permute`].
#[derive(Clone, Debug, Default)]
pub(in crate::world) struct SpinScratch {
    v3: Vec<DVec3>,
    mid: Vec<[DVec3; 2]>,
    slots: Vec<SpinSlot>,
    rolls: Vec<RollRow>,
}

/// A [`Spin`] with the working memory of its re-ordering: what the slot moves of
/// `Grains` and the lists move along.
pub(in crate::world) struct SpinMoves<'a> {
    spin: &'a mut Spin,
    scratch: &'a mut SpinScratch,
}

impl PerSlot for SpinMoves<'_> {
    fn swap(&mut self, a: usize, b: usize) {
        self.spin.swap(a, b);
    }
    fn permute(&mut self, order: &[u32]) {
        self.spin.permute(order, self.scratch);
    }
    fn push(&mut self) {
        self.spin.push();
    }
}

impl Spin {
    /// `n` grains at rest with no springs, with room for rolling displacements when
    /// `rolling`.
    pub(in crate::world) fn at_rest(n: usize, rolling: bool) -> Spin {
        Spin {
            omega_pred: vec![DVec3::ZERO; n],
            mid: vec![[DVec3::ZERO; 2]; n],
            slots: vec![SpinSlot::default(); n],
            rolls: if rolling { vec![NO_ROLLS; n] } else { vec![] },
        }
    }

    /// The rolling displacement slot `s` keeps at place `k` of its row (zero without
    /// rolling resistance).
    pub(in crate::world) fn roll(&self, s: usize, k: usize) -> DVec3 {
        self.rolls.get(s).map_or(DVec3::ZERO, |row| row[k])
    }

    pub(in crate::world) fn is_on(&self) -> bool {
        !self.slots.is_empty()
    }

    /// The spin state and the working memory its re-ordering uses, as the slots'
    /// re-ordering takes them ([`PerSlot`]).
    pub(in crate::world) fn moves<'a>(&'a mut self, scratch: &'a mut SpinScratch) -> SpinMoves<'a> {
        SpinMoves {
            spin: self,
            scratch,
        }
    }

    fn push(&mut self) {
        if self.is_on() {
            self.omega_pred.push(DVec3::ZERO);
            self.mid.push([DVec3::ZERO; 2]);
            self.slots.push(SpinSlot::default());
            if !self.rolls.is_empty() {
                self.rolls.push(NO_ROLLS);
            }
        }
    }

    fn swap(&mut self, a: usize, b: usize) {
        if self.is_on() {
            self.omega_pred.swap(a, b);
            self.mid.swap(a, b);
            self.slots.swap(a, b);
            if !self.rolls.is_empty() {
                self.rolls.swap(a, b);
            }
        }
    }

    /// Slot k gets what slot `order[k]` held (as `Grains::permute`).
    fn permute(&mut self, order: &[u32], scratch: &mut SpinScratch) {
        if !self.is_on() {
            return;
        }
        scratch.v3.clear();
        scratch
            .v3
            .extend(order.iter().map(|&o| self.omega_pred[o as usize]));
        std::mem::swap(&mut self.omega_pred, &mut scratch.v3);
        scratch.mid.clear();
        scratch
            .mid
            .extend(order.iter().map(|&o| self.mid[o as usize]));
        std::mem::swap(&mut self.mid, &mut scratch.mid);
        scratch.slots.clear();
        scratch
            .slots
            .extend(order.iter().map(|&o| self.slots[o as usize]));
        std::mem::swap(&mut self.slots, &mut scratch.slots);
        if !self.rolls.is_empty() {
            scratch.rolls.clear();
            scratch
                .rolls
                .extend(order.iter().map(|&o| self.rolls[o as usize]));
            std::mem::swap(&mut self.rolls, &mut scratch.rolls);
        }
    }

    /// Stops slot `s` (put to sleep or gone): returns its rotational kinetic energy for
    /// the books, with moment of inertia `inertia`. Its springs stay: the partners
    /// that stay active keep theirs.
    pub(in crate::world) fn stop(&mut self, s: usize, inertia: f64) -> f64 {
        let slot = &mut self.slots[s];
        let e = 0.5 * inertia * slot.omega.length_squared();
        slot.omega = DVec3::ZERO;
        slot.alpha = DVec3::ZERO;
        slot.tdiss = DVec3::ZERO;
        self.omega_pred[s] = DVec3::ZERO;
        self.mid[s] = [DVec3::ZERO; 2];
        e
    }

    pub(in crate::world) fn encode(&self, e: &mut Encoder) {
        e.vec3s(&self.omega_pred);
        for [v, w] in &self.mid {
            e.vec3(*v);
            e.vec3(*w);
        }
        e.len(self.slots.len());
        for slot in &self.slots {
            e.vec3(slot.omega);
            e.vec3(slot.alpha);
            e.vec3(slot.tdiss);
            e.u32(slot.count);
            for s in &slot.springs[..slot.count as usize] {
                e.u32(s.partner);
                e.vec3(s.xi);
                e.f64(s.stiffness);
            }
        }
    }

    /// Reads what [`Spin::encode`] wrote for `n` grains, refusing other lengths and
    /// rows longer than [`SPRINGS_PER_GRAIN`].
    pub(in crate::world) fn decode(d: &mut Decoder, n: usize) -> Result<Spin, SnapshotError> {
        let omega_pred = d.vec3s()?;
        let mid = (0..omega_pred.len())
            .map(|_| Ok([d.vec3()?, d.vec3()?]))
            .collect::<Result<Vec<_>, SnapshotError>>()?;
        let k = d.len(76)?;
        if omega_pred.len() != n || k != n {
            return Err(SnapshotError::Spin("arrays of other than the grain count"));
        }
        let mut slots = Vec::with_capacity(n);
        for _ in 0..n {
            let mut slot = SpinSlot {
                omega: d.vec3()?,
                alpha: d.vec3()?,
                tdiss: d.vec3()?,
                count: d.u32()?,
                ..SpinSlot::default()
            };
            if slot.count as usize > SPRINGS_PER_GRAIN {
                return Err(SnapshotError::Spin("more springs than a grain holds"));
            }
            for s in &mut slot.springs[..slot.count as usize] {
                *s = Spring {
                    partner: d.u32()?,
                    xi: d.vec3()?,
                    stiffness: d.f64()?,
                };
            }
            slots.push(slot);
        }
        Ok(Spin {
            omega_pred,
            mid,
            slots,
            rolls: vec![],
        })
    }

    /// Writes every spring's rolling displacement, slots and springs in the order
    /// [`Spin::encode`] wrote them (a state file's last part with rolling resistance,
    /// so a state without it keeps its bytes).
    pub(in crate::world) fn encode_rolls(&self, e: &mut Encoder) {
        for (slot, row) in self.slots.iter().zip(&self.rolls) {
            for roll in &row[..slot.count as usize] {
                e.vec3(*roll);
            }
        }
    }

    /// Reads what [`Spin::encode_rolls`] wrote.
    pub(in crate::world) fn decode_rolls(&mut self, d: &mut Decoder) -> Result<(), SnapshotError> {
        self.rolls = vec![NO_ROLLS; self.slots.len()];
        for (slot, row) in self.slots.iter().zip(&mut self.rolls) {
            for roll in &mut row[..slot.count as usize] {
                *roll = d.vec3()?;
            }
        }
        Ok(())
    }
}
