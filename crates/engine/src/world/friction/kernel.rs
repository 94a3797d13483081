//! What the tangential-contact option adds to the force pass (`forces::kernel`, which
//! takes the normal law as without the option): per contact the tangential spring with
//! its Coulomb limit (`model::contact::Mindlin`) and the torque it exerts, and the
//! rolling torque when rolling resistance is on (`rolling`); the half kick of the
//! angular velocity; the springs advanced and stored by partner id.

use super::rolling::{NoRolling, RollContact, RollSums, RollingPass, SdsPass};
use super::spin::{floor_or_wall_id, Spin, SpinSlot, Spring, SPRINGS_PER_GRAIN};
use crate::model::contact::mindlin::carry_into_plane;
use crate::model::contact::{Contact, Mindlin, NormalForce, NormalLaw};
use crate::model::friction::{moment_of_inertia, FrictionModel};
use crate::world::forces::kernel::{
    evaluate_slots, force_kick_pass, ForceCtx, KickArrays, KickPass, TangentialPass,
};
use crate::world::World;
use glam::DVec3;

/// The tangential law's pass: its laws of both pairings, the rolling law `R`, and what
/// it reads of the other slots.
pub(in crate::world) struct MindlinPass<'a, R> {
    omega_pred: &'a [DVec3],
    mid: &'a [[DVec3; 2]],
    ids: &'a [u32],
    n_active: usize,
    gg: Mindlin,
    gw: Mindlin,
    radius: f64,
    inertia: f64,
    inv_inertia: f64,
    /// The step the springs advance by (0 in an evaluation that does not step).
    dt: f64,
    rolling: R,
}

/// The running sums over one slot's contacts besides the force, with the rolling
/// displacements kept in a row `W` (`RollingPass::Row`).
pub(in crate::world) struct MindlinSums<W> {
    /// The slot's own predicted and mid-step spins and mid-step velocity.
    wi: DVec3,
    mi: DVec3,
    wmi: DVec3,
    torque: DVec3,
    td: DVec3,
    /// Spring energy lost by slip and stiffening (J).
    loss: f64,
    kept: [Spring; SPRINGS_PER_GRAIN],
    kept_rolls: W,
    nkept: usize,
}

/// What the torques on one slot come to.
#[derive(Clone, Copy)]
pub(in crate::world) struct SpinForces {
    pub(in crate::world) alpha: DVec3,
    pub(in crate::world) tdiss: DVec3,
    /// Tangential spring energy lost this step (J; zero in an evaluation).
    pub(in crate::world) spring_loss: f64,
}

impl World {
    /// The frictional kernel's view for the normal laws `[gg, gw]` and the rolling law
    /// `rolling`, its springs advancing by `dt`.
    pub(in crate::world) fn mindlin_pass<N: NormalLaw, R>(
        &self,
        model: &FrictionModel,
        [gg, gw]: [N; 2],
        dt: f64,
        rolling: R,
    ) -> MindlinPass<'_, R> {
        let (g, p) = (&self.grains, &self.params);
        let inertia = moment_of_inertia(p);
        MindlinPass {
            omega_pred: &self.spin.omega_pred,
            mid: &self.spin.mid,
            ids: &g.ids,
            n_active: g.n_active,
            gg: model.law(&gg),
            gw: model.law(&gw),
            radius: p.radius,
            inertia,
            inv_inertia: 1.0 / inertia,
            dt,
            rolling,
        }
    }

    /// The force-kick pass with the tangential contact (see `forces::force_kick`):
    /// with `kick` the springs advance by dt.
    pub(in crate::world) fn force_kick_frictional<N: NormalLaw>(
        &mut self,
        model: FrictionModel,
        laws: [N; 2],
        dt: f64,
        pass: KickPass,
        out: &mut Vec<(f64, f64)>,
    ) {
        let na = self.grains.n_active;
        if !pass.kick {
            // An evaluation that does not step takes the spins as they stand.
            let spin = &mut self.spin;
            for (wp, slot) in spin.omega_pred.iter_mut().zip(&spin.slots) {
                *wp = slot.omega;
            }
        }
        let mut slots = std::mem::take(&mut self.spin.slots);
        let mut rolls = std::mem::take(&mut self.spin.rolls);
        let mut acc = std::mem::take(&mut self.grains.acc);
        let mut vel = std::mem::take(&mut self.grains.vel);
        let mut fdiss = std::mem::take(&mut self.grains.fdiss);
        {
            let step = if pass.kick { dt } else { 0.0 };
            let [gg, gw] = laws;
            match model.rolling {
                None => {
                    let arrays = KickArrays {
                        acc: &mut acc[..na],
                        vel: &mut vel[..na],
                        fdiss: &mut fdiss[..na],
                        slots: &mut slots[..na],
                        // Zero-sized: no memory.
                        beside: &mut vec![(); na],
                    };
                    let tangential = self.mindlin_pass(&model, laws, step, NoRolling);
                    let ctx = self.force_ctx(gg, gw, tangential);
                    force_kick_pass(self.isa, &ctx, pass, arrays, out);
                }
                Some(r) => {
                    let arrays = KickArrays {
                        acc: &mut acc[..na],
                        vel: &mut vel[..na],
                        fdiss: &mut fdiss[..na],
                        slots: &mut slots[..na],
                        beside: &mut rolls[..na],
                    };
                    let rolling = SdsPass::new(r, self.params.radius);
                    let ctx =
                        self.force_ctx(gg, gw, self.mindlin_pass(&model, laws, step, rolling));
                    force_kick_pass(self.isa, &ctx, pass, arrays, out);
                }
            }
        }
        self.grains.acc = acc;
        self.grains.vel = vel;
        self.grains.fdiss = fdiss;
        self.spin.slots = slots;
        self.spin.rolls = rolls;
    }

    /// The half kick and the prediction of the angular velocities (the rotational
    /// share of `integration::kick_drift`), with the dissipative work of the kick when
    /// tracked.
    pub(in crate::world) fn kick_spins(&mut self, dt: f64) {
        let na = self.grains.n_active;
        let half = 0.5 * dt;
        let inertia = moment_of_inertia(&self.params);
        let (vel, acc) = (&self.grains.vel, &self.grains.acc);
        let Spin {
            omega_pred,
            mid,
            slots,
            ..
        } = &mut self.spin;
        let mut work = 0.0;
        for (s, (slot, wp)) in slots[..na]
            .iter_mut()
            .zip(omega_pred[..na].iter_mut())
            .enumerate()
        {
            let w = slot.omega + half * slot.alpha;
            if self.books.track_energy {
                work += 0.5 * half * inertia * slot.tdiss.dot(slot.omega + w);
            }
            slot.omega = w;
            *wp = w + half * slot.alpha;
            // The drift velocity `integration::kick_drift` takes, by the same expression.
            mid[s] = [vel[s] + half * acc[s], w];
        }
        self.books.dissipated -= work;
    }
}

impl<R: RollingPass> TangentialPass for MindlinPass<'_, R> {
    type Slot = SpinSlot;
    type Beside = R::Row;
    type Sums = MindlinSums<R::Row>;
    type Out = SpinForces;
    const KEEPS_DISSIPATION: bool = true;

    #[inline(always)]
    fn begin(&self, s: usize) -> Self::Sums {
        let [mi, wmi] = self.mid[s];
        MindlinSums {
            wi: self.omega_pred[s],
            mi,
            wmi,
            torque: DVec3::ZERO,
            td: DVec3::ZERO,
            loss: 0.0,
            kept: [Spring::default(); SPRINGS_PER_GRAIN],
            kept_rolls: R::EMPTY,
            nkept: 0,
        }
    }

    #[inline(always)]
    fn pair(
        &self,
        sums: &mut Self::Sums,
        own: &SpinSlot,
        beside: &R::Row,
        t: usize,
        c: &Contact,
        normal: &NormalForce,
        f: &mut DVec3,
        fd: &mut DVec3,
    ) {
        let [mt, wt] = self.mid[t];
        let wp = self.omega_pred[t];
        let motion = Motion {
            w: sums.wi + wp,
            v_mid: sums.mi - mt,
            w_mid: sums.wmi + wt,
            dw: sums.wi - wp,
            dw_mid: sums.wmi - wt,
            wall: false,
        };
        // A grain-grain spring is held by both grains; an asleep partner does not
        // step, so the active one books the whole of the energy the spring loses.
        let share = if t < self.n_active { 0.5 } else { 1.0 };
        let spring = self.held(own, beside, self.ids[t]);
        let kept = self.contact(c, &motion, normal, &self.gg, spring, share, sums, f, fd);
        keep::<R>(sums, kept);
    }

    #[inline(always)]
    fn wall(
        &self,
        sums: &mut Self::Sums,
        own: &SpinSlot,
        beside: &R::Row,
        c: &Contact,
        normal: &NormalForce,
        f: &mut DVec3,
        fd: &mut DVec3,
    ) {
        let motion = Motion {
            w: sums.wi,
            v_mid: sums.mi,
            w_mid: sums.wmi,
            dw: sums.wi,
            dw_mid: sums.wmi,
            wall: true,
        };
        let spring = self.held(own, beside, floor_or_wall_id(c.n));
        let kept = self.contact(c, &motion, normal, &self.gw, spring, 1.0, sums, f, fd);
        keep::<R>(sums, kept);
    }

    #[inline(always)]
    fn finish(
        &self,
        sums: Self::Sums,
        own: &mut SpinSlot,
        beside: &mut R::Row,
        store: bool,
    ) -> SpinForces {
        if store {
            // Only the springs in use: the rest of the row is never read (`spring`
            // searches the first `count`), and writing it would cost the pass a row's
            // cache lines per slot and step.
            let n = sums.nkept;
            own.springs[..n].copy_from_slice(&sums.kept[..n]);
            *beside = sums.kept_rolls;
            own.count = n as u32;
        }
        SpinForces {
            alpha: sums.torque * self.inv_inertia,
            tdiss: sums.td * self.inv_inertia,
            spring_loss: if store { sums.loss } else { 0.0 },
        }
    }

    #[inline(always)]
    fn book(
        &self,
        work: &mut f64,
        own: &SpinSlot,
        out: &SpinForces,
        half: f64,
        translational: f64,
    ) {
        let w_new = own.omega + half * out.alpha;
        *work -= out.spring_loss;
        *work += translational;
        *work += 0.5 * half * self.inertia * out.tdiss.dot(own.omega + w_new);
    }

    #[inline(always)]
    fn kick(&self, own: &mut SpinSlot, out: &SpinForces, half: f64) {
        own.omega += half * out.alpha;
    }

    #[inline(always)]
    fn keep(&self, own: &mut SpinSlot, out: &SpinForces) {
        own.alpha = out.alpha;
        own.tdiss = out.tdiss;
    }
}

/// The rotation of a contact as grain i sees it: the sum of the predicted angular
/// velocities (a wall's are zero), and the relative velocity and the sum of the
/// angular velocities at mid-step (see `Spin::mid`); the differences of the angular
/// velocities omega_i - omega_j the rolling law takes, and whether the partner is a
/// plane.
struct Motion {
    w: DVec3,
    v_mid: DVec3,
    w_mid: DVec3,
    dw: DVec3,
    dw_mid: DVec3,
    wall: bool,
}

/// A contact's tangential spring with its rolling displacement, as kept from the last
/// step (`roll` is zero without rolling resistance).
#[derive(Clone, Copy)]
struct Held {
    spring: Spring,
    roll: DVec3,
}

impl<R: RollingPass> MindlinPass<'_, R> {
    /// What `own` and its rolling row `rolls` keep of its contact with `partner`
    /// (unstretched for a new one).
    #[inline(always)]
    fn held(&self, own: &SpinSlot, rolls: &R::Row, partner: u32) -> Held {
        let (spring, k) = own.spring(partner);
        Held {
            spring,
            roll: R::kept(rolls, k),
        }
    }

    /// Adds one contact's tangential force and torque and its rolling torque (the
    /// normal force `normal` is already in `f`), and `share` of the spring energy the
    /// step lost (slip, and the Mindlin stiffness following the overlap); returns the
    /// spring to keep.
    #[inline(always)]
    fn contact(
        &self,
        c: &Contact,
        m: &Motion,
        normal: &NormalForce,
        law: &Mindlin,
        held: Held,
        share: f64,
        sums: &mut MindlinSums<R::Row>,
        f: &mut DVec3,
        fd: &mut DVec3,
    ) -> Held {
        let (spring, n) = (held.spring, c.n);
        // The contact point lies r from each centre along -n (from i) and +n (from j):
        // its relative velocity is v_i - v_j + n x r (omega_i + omega_j).
        let v_c = c.v + self.radius * n.cross(m.w);
        let v_t = v_c - v_c.dot(n) * n;
        let m_c = m.v_mid + self.radius * n.cross(m.w_mid);
        let advance = self.dt * (m_c - m_c.dot(n) * n);
        let carried = carry_into_plane(spring.xi, n);
        let step = law.step(carried, advance, v_t, normal.scales, normal.total);
        *f += step.force;
        *fd += step.dissipative;
        // Torque of F_t at the contact point -r n: -r n x F_t = r F_t x n.
        sums.torque += self.radius * step.force.cross(n);
        sums.td += self.radius * step.dissipative.cross(n);
        // The spring energy 1/2 k xi^2 changes with k at fixed xi (the carrying keeps
        // |xi|) and through the slip; the spring force's own work is in the kicks.
        let stiffening = 0.5 * (spring.stiffness - step.stiffness) * spring.xi.length_squared();
        sums.loss += share * (stiffening + step.slip_loss);
        let rolling = RollContact {
            n,
            dw: m.dw,
            dw_mid: m.dw_mid,
            f_n: normal.total,
            wall: m.wall,
        };
        let roll_sums = RollSums {
            torque: &mut sums.torque,
            td: &mut sums.td,
            loss: &mut sums.loss,
        };
        let roll = self
            .rolling
            .contact(&rolling, held.roll, self.dt, share, roll_sums);
        Held {
            spring: Spring {
                partner: spring.partner,
                xi: step.spring,
                stiffness: step.stiffness,
            },
            roll,
        }
    }
}

/// Appends a spring to the row being built; a row already full drops it (a grain has
/// at most [`SPRINGS_PER_GRAIN`] contacts, see there).
#[inline(always)]
fn keep<R: RollingPass>(sums: &mut MindlinSums<R::Row>, held: Held) {
    if sums.nkept < SPRINGS_PER_GRAIN {
        sums.kept[sums.nkept] = held.spring;
        R::keep(&mut sums.kept_rolls, sums.nkept, held.roll);
        sums.nkept += 1;
    }
}

/// The forces on `slots` with the option on, evaluated, not stepped (see
/// `active_set::evaluate_woken`): springs are read, not advanced.
pub(in crate::world) fn evaluate(w: &mut World, model: FrictionModel, slots: &[usize]) {
    let updates =
        crate::with_kernel_laws!(w.forces.laws, w.arithmetic, |gg, gw| match model.rolling {
            None => {
                let tangential = w.mindlin_pass(&model, [gg, gw], 0.0, NoRolling);
                let ctx: ForceCtx<'_, _, _> = w.force_ctx(gg, gw, tangential);
                evaluate_slots(&ctx, slots, |s| (w.spin.slots[s], ()))
            }
            Some(r) => {
                let rolling = SdsPass::new(r, w.params.radius);
                let ctx = w.force_ctx(gg, gw, w.mindlin_pass(&model, [gg, gw], 0.0, rolling));
                evaluate_slots(&ctx, slots, |s| (w.spin.slots[s], w.spin.rolls[s]))
            }
        });
    for (s, out) in updates {
        w.grains.acc[s] = out.acc;
        w.grains.fdiss[s] = out.fdiss;
        let slot = &mut w.spin.slots[s];
        slot.alpha = out.extra.alpha;
        slot.tdiss = out.extra.tdiss;
    }
}
