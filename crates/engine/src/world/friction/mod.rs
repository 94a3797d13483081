//! The tangential-contact option in the world (`model::friction` has its law): grain
//! spins and the contacts' tangential springs (`spin`), the frictional force-kick
//! pass (`kernel`), the spring copies across sleeps and wakes (`handover`), the state
//! a bed keeps (`state`), and what the rest of the world asks of them: switching the option
//! on, status changes, energies, the snapshot part.
//!
//! The option is chosen once per pass: `forces::World::force_kick` and
//! `integration::World::kick_drift` each test it once and hand the pass to this
//! module, so the frictionless kernels are the ones without the option, bit for bit.

mod handover;
mod kernel;
mod rolling;
pub(super) mod spin;
mod state;

pub use state::{BadFrictionState, FrictionState, HeldSpring};

use super::status::Status;
use super::World;
use crate::model::friction::{moment_of_inertia, FrictionModel};
use crate::model::ParamError;
use glam::DVec3;
use spin::Spin;

impl World {
    /// Switches the tangential contact with rotation on (`Some`: every grain starts
    /// without spin and without springs) or off (the paper's model). Forces are
    /// evaluated at once.
    pub fn set_friction(&mut self, model: Option<FrictionModel>) -> Result<(), ParamError> {
        if let Some(m) = &model {
            m.validate()?;
            if self.rates.is_some() {
                return Err(ParamError {
                    field: "friction",
                    value: m.friction,
                    allowed: "none while multirate stepping is on",
                });
            }
        }
        self.friction = model;
        self.spin = match model {
            Some(m) => Spin::at_rest(self.grains.len(), m.rolling.is_some()),
            None => Spin::default(),
        };
        self.refresh_forces();
        Ok(())
    }

    /// The tangential-contact option in force (None: the paper's frictionless model).
    pub fn friction(&self) -> Option<FrictionModel> {
        self.friction
    }

    /// Angular velocity of grain `id` (zero without the option).
    pub fn angular_velocity(&self, id: usize) -> DVec3 {
        let slots = &self.spin.slots;
        slots.get(self.slot(id)).map_or(DVec3::ZERO, |s| s.omega)
    }

    /// Sets the angular velocity of grain `id` (the option must be on).
    pub fn set_angular_velocity(&mut self, id: usize, omega: DVec3) {
        assert!(self.friction.is_some(), "spins need the friction option");
        let s = self.slot(id);
        self.spin.slots[s].omega = omega;
        self.refresh_forces();
    }

    /// Rotational kinetic energy of the active grains, 1/2 I omega^2 (0 without the
    /// option).
    pub fn rotational_energy(&self) -> f64 {
        let inertia = moment_of_inertia(&self.params);
        let slots = &self.spin.slots;
        let na = self.grains.n_active.min(slots.len());
        0.5 * inertia
            * slots[..na]
                .iter()
                .map(|s| s.omega.length_squared())
                .sum::<f64>()
    }

    /// Elastic energy of the tangential springs, 1/2 k_t xi^2 per contact, and of the
    /// rolling springs, 1/2 k_roll xi_r^2 (a grain-grain spring is held by both grains:
    /// each active holder books half).
    pub fn tangential_elastic_energy(&self) -> f64 {
        let g = &self.grains;
        let k_roll = self.friction.and_then(|m| m.rolling).map(|r| r.stiffness);
        let mut e = 0.0;
        for (s, slot) in self.spin.slots.iter().take(g.n_active).enumerate() {
            for (k, spring) in slot.springs[..slot.count as usize].iter().enumerate() {
                let both_active = spring.partner < spin::FLOOR_ID
                    && g.status[g.slot(spring.partner as usize)] == Status::Active;
                let share = if both_active { 0.25 } else { 0.5 };
                e += share * spring.stiffness * spring.xi.length_squared();
                if let Some(stiffness) = k_roll {
                    e += share * stiffness * self.spin.roll(s, k).length_squared();
                }
            }
        }
        e
    }

    /// Stops the spin of slot `s` on a change to `to` (asleep or gone): its rotational
    /// energy goes to the removed account, as the translational energy does.
    pub(super) fn stop_spin(&mut self, s: usize, to: Status) {
        if self.friction.is_some() && to != Status::Active {
            let inertia = moment_of_inertia(&self.params);
            self.books.removed += self.spin.stop(s, inertia);
        }
    }

    /// The accelerations of woken slots with the option on (see
    /// `active_set::evaluate_woken`): springs are read, not advanced.
    pub(super) fn evaluate_woken_frictional(&mut self, model: FrictionModel, slots: &[usize]) {
        kernel::evaluate(self, model, slots);
    }
}
