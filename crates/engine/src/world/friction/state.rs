//! A frictional world's spins and springs by grain id ([`FrictionState`]): what a bed
//! keeps of a frictional packing, so that the bed is loaded held by the springs that
//! held it when it settled (without them its grains would slide until new springs
//! carried the load).

use super::spin::{SpinSlot, Spring, FLOOR_ID, SPRINGS_PER_GRAIN};
use crate::model::friction::FrictionModel;
use crate::world::World;
use glam::DVec3;
use thiserror::Error;

/// The spins and tangential springs of every grain, by grain id.
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionState {
    /// The option the springs were built with.
    pub model: FrictionModel,
    /// Angular velocity (rad/s) by grain id.
    pub omega: Vec<DVec3>,
    /// Every grain's springs, grains in ascending id order.
    pub springs: Vec<HeldSpring>,
}

/// One grain's copy of one contact's spring (its partner keeps `-xi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldSpring {
    pub grain: u32,
    /// The partner's grain id, or [`FrictionState::FLOOR`] and the four ids after it
    /// for the floor and the walls at x = 0, x = side, y = 0, y = side.
    pub partner: u32,
    /// Tangential displacement (m).
    pub xi: DVec3,
    /// Tangential stiffness k_t at its last step (N/m).
    pub stiffness: f64,
}

/// Why a [`FrictionState`] does not fit a world of its grain count.
#[derive(Debug, Error, PartialEq)]
#[error("friction state: {0}")]
pub struct BadFrictionState(pub &'static str);

impl FrictionState {
    /// The partner id of the floor (the side walls follow it).
    pub const FLOOR: u32 = FLOOR_ID;

    /// Checks that the state fits `grains` grains: one spin each, springs in grain
    /// order, at most 16 a grain, partners other grains or the walls, all finite.
    pub fn check(&self, grains: usize) -> Result<(), BadFrictionState> {
        if self.omega.len() != grains {
            return Err(BadFrictionState("spins of other than the grain count"));
        }
        if !self.omega.iter().all(|w| w.is_finite()) {
            return Err(BadFrictionState("a non-finite spin"));
        }
        let mut per_grain = vec![0usize; grains];
        let mut last = 0u32;
        for s in &self.springs {
            let partner_ok = s.partner >= FLOOR_ID || (s.partner as usize) < grains;
            if (s.grain as usize) >= grains || !partner_ok || s.partner == s.grain {
                return Err(BadFrictionState(
                    "a spring of a grain or partner not in the bed",
                ));
            }
            if s.grain < last {
                return Err(BadFrictionState("springs not in grain order"));
            }
            last = s.grain;
            per_grain[s.grain as usize] += 1;
            if per_grain[s.grain as usize] > SPRINGS_PER_GRAIN {
                return Err(BadFrictionState("more springs than a grain holds"));
            }
            if !(s.xi.is_finite() && s.stiffness.is_finite()) {
                return Err(BadFrictionState("a non-finite spring"));
            }
        }
        Ok(())
    }
}

impl World {
    /// The spins and springs by grain id; `None` without the option.
    pub fn friction_state(&self) -> Option<FrictionState> {
        let model = self.friction?;
        let g = &self.grains;
        let slot_of = |id: usize| &self.spin.slots[g.slot(id)];
        let omega = (0..g.len()).map(|id| slot_of(id).omega).collect();
        let springs = (0..g.len())
            .flat_map(|id| {
                let slot = slot_of(id);
                slot.springs[..slot.count as usize]
                    .iter()
                    .map(move |s| HeldSpring {
                        grain: id as u32,
                        partner: s.partner,
                        xi: s.xi,
                        stiffness: s.stiffness,
                    })
            })
            .collect();
        Some(FrictionState {
            model,
            omega,
            springs,
        })
    }

    /// Switches the option on with `model` (see [`World::set_friction`]) and the spins
    /// and springs of `state` (which another model may have built: a spring beyond
    /// `model`'s Coulomb limit slides at the first step); forces are evaluated at once.
    pub fn set_friction_state(
        &mut self,
        model: FrictionModel,
        state: &FrictionState,
    ) -> Result<(), BadFrictionState> {
        state.check(self.len())?;
        self.set_friction(Some(model))
            .map_err(|_| BadFrictionState("coefficients out of range"))?;
        for (id, &omega) in state.omega.iter().enumerate() {
            let s = self.slot(id);
            self.spin.slots[s] = SpinSlot {
                omega,
                ..SpinSlot::default()
            };
        }
        for h in &state.springs {
            let s = self.slot(h.grain as usize);
            let slot = &mut self.spin.slots[s];
            slot.springs[slot.count as usize] = Spring {
                partner: h.partner,
                xi: h.xi,
                stiffness: h.stiffness,
            };
            // A bed keeps no rolling displacement: its rolling springs start
            // unstretched (`SpinSlot::default`'s rolls).
            slot.count += 1;
        }
        self.refresh_forces();
        Ok(())
    }
}
