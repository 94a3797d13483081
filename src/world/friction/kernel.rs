//! The force-kick pass of the tangential-contact option: the normal law of Eqs. (2),
//! (4), (5) as the frictionless kernel takes it, plus per contact the tangential
//! spring with its Coulomb limit (`model::friction`) and the torque it exerts; the
//! half kick of the angular velocity; the springs advanced and stored by partner id.
//!
//! A separate pass, chosen once per pass (`forces::World::force_kick`), so that the
//! frictionless kernel carries no per-contact branch for the option.

use super::spin::{floor_or_wall_id, Spin, SpinSlot, Spring, SPRINGS_PER_GRAIN};
use crate::model::friction::{carry_into_plane, moment_of_inertia, FrictionModel, TangentialLaw};
use crate::model::ContactLaw;
use crate::world::cpu::{compiled_for_v3, Isa};
use crate::world::forces::for_each_wall;
use crate::world::{World, CHUNK, SERIAL_BELOW};
use glam::DVec3;
use rayon::prelude::*;

/// Read-only view of the frictional force kernel.
pub(in crate::world) struct FrictionCtx<'a> {
    pos: &'a [DVec3],
    vpred: &'a [DVec3],
    omega_pred: &'a [DVec3],
    mid: &'a [[DVec3; 2]],
    ids: &'a [u32],
    n_active: usize,
    nl_count: &'a [u32],
    nl_list: &'a [u32],
    stride: usize,
    gg: ContactLaw,
    gw: ContactLaw,
    tgg: TangentialLaw,
    tgw: TangentialLaw,
    radius: f64,
    side: f64,
    wall_height: f64,
    mass: f64,
    inv_mass: f64,
    inv_inertia: f64,
    gravity: f64,
    drag: f64,
    /// The step the springs advance by (0 in an evaluation that does not step).
    dt: f64,
}

/// What the forces on one slot come to.
pub(in crate::world) struct SlotForces {
    pub(in crate::world) acc: DVec3,
    pub(in crate::world) fdiss: DVec3,
    pub(in crate::world) alpha: DVec3,
    pub(in crate::world) tdiss: DVec3,
    /// Tangential spring energy lost this step (J; zero in an evaluation).
    pub(in crate::world) spring_loss: f64,
}

/// The running sums over one slot's contacts.
#[derive(Default)]
struct Sums {
    f: DVec3,
    fd: DVec3,
    torque: DVec3,
    td: DVec3,
    /// Spring energy lost by slip and stiffening (J).
    loss: f64,
}

impl World {
    /// The frictional kernel's view, its springs advancing by `dt`.
    pub(in crate::world) fn friction_ctx(&self, model: &FrictionModel, dt: f64) -> FrictionCtx<'_> {
        let (g, p, f) = (&self.grains, &self.params, &self.forces);
        FrictionCtx {
            pos: &g.pos,
            vpred: &g.vpred,
            omega_pred: &g.spin.omega_pred,
            mid: &g.spin.mid,
            ids: &g.ids,
            n_active: g.n_active,
            nl_count: &self.lists.count,
            nl_list: &self.lists.list,
            stride: self.lists.stride,
            gg: f.grain_grain,
            gw: f.grain_wall,
            tgg: model.law(&f.grain_grain),
            tgw: model.law(&f.grain_wall),
            radius: p.radius,
            side: p.box_side,
            wall_height: p.wall_height,
            mass: p.mass,
            inv_mass: 1.0 / p.mass,
            inv_inertia: 1.0 / moment_of_inertia(p),
            gravity: p.gravity,
            drag: f.drag,
            dt,
        }
    }

    /// The force-kick pass with the tangential contact (see `forces::force_kick`):
    /// accelerations, angular accelerations, with `kick` the half kicks and the
    /// springs advanced by dt; the dissipative work booked when tracked.
    pub(in crate::world) fn force_kick_frictional(
        &mut self,
        model: FrictionModel,
        dt: f64,
        kick: bool,
    ) {
        let na = self.grains.n_active;
        let half = 0.5 * dt;
        let track = self.books.track_energy;
        if !kick {
            // An evaluation that does not step takes the spins as they stand.
            let spin = &mut self.grains.spin;
            for (wp, slot) in spin.omega_pred.iter_mut().zip(&spin.slots) {
                *wp = slot.omega;
            }
        }
        let inertia = moment_of_inertia(&self.params);
        let mut work = std::mem::take(&mut self.scratch.chunks.work);
        work.resize(na.div_ceil(CHUNK), 0.0);
        let mut slots = std::mem::take(&mut self.grains.spin.slots);
        let mut acc = std::mem::take(&mut self.grains.acc);
        let mut vel = std::mem::take(&mut self.grains.vel);
        let mut fdiss = std::mem::take(&mut self.grains.fdiss);
        {
            let ctx = self.friction_ctx(&model, if kick { dt } else { 0.0 });
            let pass = FrictionKick {
                half,
                inertia,
                track,
                kick,
            };
            let v3 = self.isa == Isa::V3;
            let body = |c: usize,
                        acc: &mut [DVec3],
                        vel: &mut [DVec3],
                        fdiss: &mut [DVec3],
                        slots: &mut [SpinSlot]| {
                let chunk = ChunkOut {
                    acc,
                    vel,
                    fdiss,
                    slots,
                };
                ctx.kick_chunk_dispatch(v3, pass, c, chunk)
            };
            if na <= SERIAL_BELOW {
                let it = acc[..na]
                    .chunks_mut(CHUNK)
                    .zip(vel[..na].chunks_mut(CHUNK))
                    .zip(fdiss[..na].chunks_mut(CHUNK))
                    .zip(slots[..na].chunks_mut(CHUNK));
                for (c, (((a, v), fd), sl)) in it.enumerate() {
                    work[c] = body(c, a, v, fd, sl);
                }
            } else {
                acc[..na]
                    .par_chunks_mut(CHUNK)
                    .zip(vel[..na].par_chunks_mut(CHUNK))
                    .zip(fdiss[..na].par_chunks_mut(CHUNK))
                    .zip(slots[..na].par_chunks_mut(CHUNK))
                    .zip(work.par_iter_mut())
                    .enumerate()
                    .for_each(|(c, ((((a, v), fd), sl), w))| *w = body(c, a, v, fd, sl));
            }
        }
        self.grains.acc = acc;
        self.grains.vel = vel;
        self.grains.fdiss = fdiss;
        self.grains.spin.slots = slots;
        if track && kick {
            self.books.dissipated -= work.iter().sum::<f64>();
        }
        self.scratch.chunks.work = work;
        if self.bound.track {
            // The frictionless pass takes it on the way; the max is exact in any order,
            // so a pass of its own gives the same bits.
            self.bound.bound2 = self.bound2_pass();
        }
        if kick {
            self.books.counters.grain_steps += na as u64;
        }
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
        } = &mut self.grains.spin;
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

/// The settings of one frictional force-kick pass.
#[derive(Clone, Copy)]
struct FrictionKick {
    /// dt / 2.
    half: f64,
    /// The grains' moment of inertia (kg m^2).
    inertia: f64,
    /// Whether the dissipative work is taken.
    track: bool,
    /// Whether the pass applies the half kicks and keeps the springs.
    kick: bool,
}

/// One chunk's slices of the arrays a frictional force-kick pass writes.
struct ChunkOut<'a> {
    acc: &'a mut [DVec3],
    vel: &'a mut [DVec3],
    fdiss: &'a mut [DVec3],
    slots: &'a mut [SpinSlot],
}

impl FrictionCtx<'_> {
    /// [`Self::kick_chunk`] in the compilation `v3` picks ([`Isa`]).
    #[inline(always)]
    fn kick_chunk_dispatch(&self, v3: bool, pass: FrictionKick, c: usize, out: ChunkOut) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if v3 {
            // SAFETY: v3 says the CPU has every feature kick_chunk_v3 is compiled for.
            return unsafe { self.kick_chunk_v3(pass, c, out) };
        }
        let _ = v3;
        self.kick_chunk(pass, c, out)
    }

    compiled_for_v3! {
        /// [`Self::kick_chunk`] compiled for x86-64-v3.
        unsafe fn kick_chunk_v3(&self, pass: FrictionKick, c: usize, out: ChunkOut) -> f64 = kick_chunk
    }

    /// The frictional force-kick pass over chunk `c` of the active slots (`out` holds
    /// that chunk's slices): accelerations and angular accelerations, the half kicks
    /// and springs when kicking. Returns the chunk's dissipative work.
    #[inline(always)]
    fn kick_chunk(&self, pass: FrictionKick, c: usize, out: ChunkOut) -> f64 {
        let FrictionKick {
            half,
            inertia,
            track,
            kick,
        } = pass;
        let ChunkOut {
            acc,
            vel,
            fdiss,
            slots,
        } = out;
        let mut w = 0.0;
        for k in 0..acc.len() {
            let s = c * CHUNK + k;
            let out = self.slot_forces(s, &mut slots[k], kick);
            if kick {
                let v_new = vel[k] + half * out.acc;
                let w_new = slots[k].omega + half * out.alpha;
                if track {
                    w -= out.spring_loss;
                    w += 0.5 * half * out.fdiss.dot(vel[k] + v_new);
                    w += 0.5 * half * inertia * out.tdiss.dot(slots[k].omega + w_new);
                }
                vel[k] = v_new;
                slots[k].omega = w_new;
            }
            acc[k] = out.acc;
            fdiss[k] = out.fdiss;
            slots[k].alpha = out.alpha;
            slots[k].tdiss = out.tdiss;
        }
        w
    }

    /// The forces and torques on slot `s`, whose spin slot is `own`; with `store`,
    /// its springs advanced and kept (contacts that ended are dropped).
    #[inline(always)]
    pub(in crate::world) fn slot_forces(
        &self,
        s: usize,
        own: &mut SpinSlot,
        store: bool,
    ) -> SlotForces {
        let xi = self.pos[s];
        let vi = self.vpred[s];
        let wi = self.omega_pred[s];
        let [mi, wmi] = self.mid[s];
        let mut sums = Sums::default();
        let mut kept = [Spring::default(); SPRINGS_PER_GRAIN];
        let mut nkept = 0usize;
        let two_r = 2.0 * self.radius;
        let row = &self.nl_list[s * self.stride..s * self.stride + self.nl_count[s] as usize];
        for &t in row {
            let t = t as usize;
            let d = xi - self.pos[t];
            let d2 = d.length_squared();
            if d2 >= two_r * two_r {
                continue;
            }
            let dist = d2.sqrt();
            let n = d * (1.0 / dist);
            let partner = self.ids[t];
            let spring = own.spring(partner);
            let [mt, wt] = self.mid[t];
            let contact = Contact {
                n,
                delta: two_r - dist,
                v: vi - self.vpred[t],
                w: wi + self.omega_pred[t],
                v_mid: mi - mt,
                w_mid: wmi + wt,
            };
            // A grain-grain spring is held by both grains; an asleep partner does not
            // step, so the active one books the whole of the energy the spring loses.
            let share = if t < self.n_active { 0.5 } else { 1.0 };
            let kept_spring = self.contact(&contact, &self.gg, &self.tgg, spring, share, &mut sums);
            keep(&mut kept, &mut nkept, kept_spring);
        }
        for_each_wall(xi, self.radius, self.side, self.wall_height, |n, delta| {
            let partner = floor_or_wall_id(n);
            let spring = own.spring(partner);
            let contact = Contact {
                n,
                delta,
                v: vi,
                w: wi,
                v_mid: mi,
                w_mid: wmi,
            };
            let kept_spring = self.contact(&contact, &self.gw, &self.tgw, spring, 1.0, &mut sums);
            keep(&mut kept, &mut nkept, kept_spring);
        });
        if self.drag > 0.0 {
            let drag = self.drag * self.mass * vi;
            sums.f -= drag;
            sums.fd -= drag;
        }
        if store {
            own.springs = kept;
            own.count = nkept as u32;
        }
        SlotForces {
            acc: sums.f * self.inv_mass - DVec3::new(0.0, 0.0, self.gravity),
            fdiss: sums.fd,
            alpha: sums.torque * self.inv_inertia,
            tdiss: sums.td * self.inv_inertia,
            spring_loss: if store { sums.loss } else { 0.0 },
        }
    }

    /// Adds one contact's normal force (Eq. 2 + Eq. 4, or Eq. 5 at a wall), tangential
    /// force and torque to `sums`, and `share` of the spring energy the step lost
    /// (slip, and the Mindlin stiffness following the overlap); returns the spring to
    /// keep.
    #[inline(always)]
    fn contact(
        &self,
        c: &Contact,
        normal: &ContactLaw,
        tangential: &TangentialLaw,
        spring: Spring,
        share: f64,
        sums: &mut Sums,
    ) -> Spring {
        let n = c.n;
        let sd = c.delta.sqrt();
        let qd = sd.sqrt();
        let damp = normal.damping * qd * c.v.dot(n);
        let f_n = normal.hertz * c.delta * sd - damp;
        sums.f += n * f_n;
        sums.fd -= n * damp;
        // The contact point lies r from each centre along -n (from i) and +n (from j):
        // its relative velocity is v_i - v_j + n x r (omega_i + omega_j).
        let v_c = c.v + self.radius * n.cross(c.w);
        let v_t = v_c - v_c.dot(n) * n;
        let m_c = c.v_mid + self.radius * n.cross(c.w_mid);
        let advance = self.dt * (m_c - m_c.dot(n) * n);
        let step = tangential.step(carry_into_plane(spring.xi, n), advance, v_t, sd, qd, f_n);
        sums.f += step.force;
        sums.fd += step.dissipative;
        // Torque of F_t at the contact point -r n: -r n x F_t = r F_t x n.
        sums.torque += self.radius * step.force.cross(n);
        sums.td += self.radius * step.dissipative.cross(n);
        // The spring energy 1/2 k xi^2 changes with k at fixed xi (the carrying keeps
        // |xi|) and through the slip; the spring force's own work is in the kicks.
        let stiffening = 0.5 * (spring.stiffness - step.stiffness) * spring.xi.length_squared();
        sums.loss += share * (stiffening + step.slip_loss);
        Spring {
            partner: spring.partner,
            xi: step.spring,
            stiffness: step.stiffness,
        }
    }
}

/// One contact as grain i sees it: normal n from the partner to i, overlap, relative
/// predicted velocity v_i - v_j, and the sum of the predicted angular velocities (a
/// wall's are zero).
struct Contact {
    n: DVec3,
    delta: f64,
    v: DVec3,
    w: DVec3,
    /// The same two at mid-step (see `Spin::mid`).
    v_mid: DVec3,
    w_mid: DVec3,
}

/// Appends a spring to a row; a row already full drops it (a grain has at most
/// [`SPRINGS_PER_GRAIN`] contacts, see there).
#[inline(always)]
fn keep(kept: &mut [Spring; SPRINGS_PER_GRAIN], n: &mut usize, spring: Spring) {
    if *n < SPRINGS_PER_GRAIN {
        kept[*n] = spring;
        *n += 1;
    }
}
