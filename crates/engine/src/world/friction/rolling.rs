//! What rolling resistance (`model::contact::rolling`) adds to the frictional force
//! pass: per contact the rolling torque and the rolling displacement kept with the
//! contact's tangential spring. The pass is generic over it; without the option it is
//! the zero-sized [`NoRolling`], whose contact does nothing and whose row of kept
//! displacements is `()`, so the frictional pass compiled for it is the one without
//! rolling, bit for bit, and never touches `Spin::rolls`.

use crate::model::contact::mindlin::carry_into_plane;
use crate::model::contact::rolling::{rolling_torque, rolling_velocity};
use crate::model::contact::SdsRolling;
use crate::world::friction::spin::{RollRow, NO_ROLLS};
use glam::DVec3;

/// One contact as the rolling law sees it.
pub(in crate::world) struct RollContact {
    /// The unit normal from the partner to grain i.
    pub(in crate::world) n: DVec3,
    /// omega_i - omega_j at the predicted spins (the damping's) and at mid-step (by
    /// which the rolling displacement advances, as the tangential spring does).
    pub(in crate::world) dw: DVec3,
    pub(in crate::world) dw_mid: DVec3,
    /// The normal force, damping included (the slider's limit, as LAMMPS's Fncrit).
    pub(in crate::world) f_n: f64,
    /// Whether the partner is the floor or a wall (R_eff = r) rather than a grain
    /// (R_eff = r / 2).
    pub(in crate::world) wall: bool,
}

/// The running sums of one slot the rolling law adds to.
pub(in crate::world) struct RollSums<'s> {
    pub(in crate::world) torque: &'s mut DVec3,
    /// The dissipative part of the torque.
    pub(in crate::world) td: &'s mut DVec3,
    /// Spring energy lost by the slider (J).
    pub(in crate::world) loss: &'s mut f64,
}

/// The rolling law of a frictional pass.
pub(in crate::world) trait RollingPass: Copy + Send + Sync {
    /// The rolling displacements a slot keeps, in the order of its springs
    /// (`Spin::rolls`' rows; `()` without rolling resistance).
    type Row: Copy + Send;
    /// A row with nothing kept yet.
    const EMPTY: Self::Row;

    /// The displacement `row` keeps at place `k` (`None`: a new contact, unstretched).
    fn kept(row: &Self::Row, k: Option<usize>) -> DVec3;

    /// Puts `roll` at place `k` of `row`.
    fn keep(row: &mut Self::Row, k: usize, roll: DVec3);

    /// Adds the torque of contact `c` on grain i to `sums` (with `share` of the spring
    /// energy lost), the rolling displacement `roll` kept from the last step advancing
    /// by `dt`; returns the displacement to keep.
    fn contact(
        &self,
        c: &RollContact,
        roll: DVec3,
        dt: f64,
        share: f64,
        sums: RollSums<'_>,
    ) -> DVec3;
}

/// No rolling resistance: grains roll freely.
#[derive(Clone, Copy)]
pub(in crate::world) struct NoRolling;

impl RollingPass for NoRolling {
    type Row = ();
    const EMPTY: () = ();

    #[inline(always)]
    fn kept(_: &(), _: Option<usize>) -> DVec3 {
        DVec3::ZERO
    }

    #[inline(always)]
    fn keep(_: &mut (), _: usize, _: DVec3) {}

    #[inline(always)]
    fn contact(&self, _: &RollContact, roll: DVec3, _: f64, _: f64, _: RollSums<'_>) -> DVec3 {
        roll
    }
}

/// The SDS rolling law with the effective radii of both pairings.
#[derive(Clone, Copy)]
pub(in crate::world) struct SdsPass {
    law: SdsRolling,
    /// R_eff between two grains of radius r (r / 2) and against a plane (r).
    reff_pair: f64,
    reff_wall: f64,
}

impl SdsPass {
    pub(in crate::world) fn new(law: SdsRolling, radius: f64) -> SdsPass {
        SdsPass {
            law,
            reff_pair: 0.5 * radius,
            reff_wall: radius,
        }
    }
}

impl RollingPass for SdsPass {
    type Row = RollRow;
    const EMPTY: RollRow = NO_ROLLS;

    #[inline(always)]
    fn kept(row: &RollRow, k: Option<usize>) -> DVec3 {
        k.map_or(DVec3::ZERO, |k| row[k])
    }

    #[inline(always)]
    fn keep(row: &mut RollRow, k: usize, roll: DVec3) {
        row[k] = roll;
    }

    #[inline(always)]
    fn contact(
        &self,
        c: &RollContact,
        roll: DVec3,
        dt: f64,
        share: f64,
        sums: RollSums<'_>,
    ) -> DVec3 {
        let reff = if c.wall {
            self.reff_wall
        } else {
            self.reff_pair
        };
        let v_r = rolling_velocity(reff, c.dw, c.n);
        let advance = dt * rolling_velocity(reff, c.dw_mid, c.n);
        let carried = carry_into_plane(roll, c.n);
        let step = self.law.step(carried, advance, v_r, c.f_n);
        *sums.torque += rolling_torque(reff, c.n, step.force);
        *sums.td += rolling_torque(reff, c.n, step.dissipative);
        *sums.loss += share * step.slip_loss;
        step.spring
    }
}
