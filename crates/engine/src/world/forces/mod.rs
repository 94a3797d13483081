//! Forces: the contact laws in force (`model::contact`) for grain pairs and for the
//! floor and walls, and the one force-kick pass (`kernel`) that gathers them over each
//! active grain's neighbour list and turns them into accelerations and the step's
//! second half kick, generic over the normal and tangential laws.

pub(super) mod kernel;

use super::snapshot_error::SnapshotError;
use super::World;
use crate::model::contact::{Laws, NoTangential, NormalLaw, NormalModel};
use crate::model::Params;
use crate::store::{Decoder, Encoder};
use glam::DVec3;
use kernel::{force_kick_pass, ForceCtx, Gather, KickArrays, KickPass};

/// The forces in effect: the normal laws of both pairings and the preparation drag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Forces {
    /// The normal law chosen, and its laws for the two pairings.
    pub(super) normal: NormalModel,
    pub(super) laws: Laws,
    /// Artificial drag rate gamma (1/s) (force -gamma m v) used only while preparing beds.
    pub(super) drag: f64,
    /// The tilt of gravity from -z towards +x (rad), a validation scene's slope (see
    /// [`World::set_slope`]; zero otherwise).
    pub(super) slope: f64,
}

/// What [`Forces`] are made of besides the parameters: the normal law, whether its
/// damping (Eq. 4 for the paper's) is on, and the drag. A snapshot stores this, not
/// the derived laws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ForceSettings {
    pub(super) normal: NormalModel,
    pub(super) damped: bool,
    pub(super) drag: f64,
}

impl Forces {
    /// The laws of `params`, damped or not, with the given drag.
    pub(super) fn new(params: &Params, settings: ForceSettings) -> Forces {
        let laws = settings.normal.laws(params);
        Forces {
            normal: settings.normal,
            laws: if settings.damped {
                laws
            } else {
                laws.undamped()
            },
            drag: settings.drag,
            slope: 0.0,
        }
    }

    /// What gravity g subtracts from f / m: (0, 0, g), or tilted by the slope.
    pub(super) fn gravity(&self, g: f64) -> DVec3 {
        if self.slope == 0.0 {
            DVec3::new(0.0, 0.0, g)
        } else {
            let (s, c) = self.slope.sin_cos();
            DVec3::new(-g * s, 0.0, g * c)
        }
    }

    /// The settings these forces were made of, for `params` (damped when the laws are
    /// the damped laws of `params`).
    pub(super) fn settings(&self, params: &Params) -> ForceSettings {
        ForceSettings {
            normal: self.normal,
            damped: self.laws == self.normal.laws(params),
            drag: self.drag,
        }
    }

    /// The duration of a head-on grain-grain collision at approach speed `v`, undamped.
    pub(super) fn contact_time(&self, v: f64) -> f64 {
        self.laws.contact_time(v)
    }
}

impl ForceSettings {
    /// Writes the damping and the drag (the normal law is written where the snapshot
    /// names it, at its end).
    pub(super) fn encode(&self, e: &mut Encoder) {
        e.bool(self.damped);
        e.f64(self.drag);
    }

    /// Reads what [`ForceSettings::encode`] wrote, for the paper's normal law (the
    /// snapshot sets another one it names).
    pub(super) fn decode(d: &mut Decoder) -> Result<ForceSettings, SnapshotError> {
        Ok(ForceSettings {
            normal: NormalModel::HertzTsuji,
            damped: d.bool()?,
            drag: d.f64()?,
        })
    }
}

/// Calls `f(outward normal into the grain, overlap)` for the floor and each side wall
/// the grain at `p` overlaps. Walls are planes of zero thickness: a grain whose centre
/// is beyond a wall's plane (it left over the top) feels nothing from it. Side walls
/// stop at `wall_height`: above it a grain's centre has cleared the wall (the wall's
/// top edge is not modelled).
#[inline(always)]
pub(super) fn for_each_wall(
    p: DVec3,
    r: f64,
    side: f64,
    wall_height: f64,
    mut f: impl FnMut(DVec3, f64),
) {
    if p.z < r && p.z >= 0.0 {
        f(DVec3::Z, r - p.z);
    }
    if p.z < wall_height {
        if p.x < r && p.x >= 0.0 {
            f(DVec3::X, r - p.x);
        }
        if p.x > side - r && p.x <= side {
            f(DVec3::NEG_X, p.x - (side - r));
        }
        if p.y < r && p.y >= 0.0 {
            f(DVec3::Y, r - p.y);
        }
        if p.y > side - r && p.y <= side {
            f(DVec3::NEG_Y, p.y - (side - r));
        }
    }
}

impl World {
    /// Tilts gravity by `angle` (rad) from -z towards +x, so that the floor is a slope
    /// of that angle rising towards -x: a validation scene's (the energy books keep the
    /// vertical potential, and a snapshot does not keep the tilt). Forces are evaluated
    /// at once.
    pub fn set_slope(&mut self, angle: f64) {
        self.forces.slope = angle;
        self.refresh_forces();
    }

    /// The read-only view of a force pass with the normal laws `gg` and `gw` and the
    /// tangential law's pass `tangential`.
    pub(super) fn force_ctx<N, T>(&self, gg: N, gw: N, tangential: T) -> ForceCtx<'_, N, T> {
        ForceCtx {
            gather: self.gather(),
            gg,
            gw,
            tangential,
            inv_mass: 1.0 / self.params.mass,
            mass: self.params.mass,
            gravity: self.forces.gravity(self.params.gravity),
            drag: self.forces.drag,
        }
    }

    /// The lists and container as the kernel reads them.
    pub(super) fn gather(&self) -> Gather<'_> {
        Gather::new(
            &self.grains.pos,
            &self.grains.vpred,
            &self.lists,
            &self.params,
        )
    }

    /// Pass 2 over the active grains: forces at (x, v_pred), accelerations, and (if
    /// `kick`) the second half kick; with the friction option also the torques, the
    /// spins' half kick and the springs (`friction`).
    pub(super) fn force_kick(&mut self, dt: f64, kick: bool) {
        if self.rates.is_some() {
            // Frictionless: the friction option is refused with rates.
            return self.force_kick_multirate(dt, kick);
        }
        let pass = KickPass {
            half: 0.5 * dt,
            track: self.books.track_energy,
            bound: self.bound.track,
            kick,
        };
        let mut out = std::mem::take(&mut self.scratch.chunks.kick);
        match self.friction {
            None => crate::with_kernel_laws!(self.forces.laws, self.arithmetic, |gg, gw| {
                let na = self.grains.n_active;
                let ctx = ForceCtx {
                    gather: Gather::new(
                        &self.grains.pos,
                        &self.grains.vpred,
                        &self.lists,
                        &self.params,
                    ),
                    gg,
                    gw,
                    tangential: NoTangential,
                    inv_mass: 1.0 / self.params.mass,
                    mass: self.params.mass,
                    gravity: self.forces.gravity(self.params.gravity),
                    drag: self.forces.drag,
                };
                let arrays = KickArrays {
                    acc: &mut self.grains.acc[..na],
                    vel: &mut self.grains.vel[..na],
                    fdiss: &mut self.grains.fdiss[..na],
                    // Zero-sized: no memory.
                    slots: &mut vec![(); na],
                    beside: &mut vec![(); na],
                };
                force_kick_pass(self.isa, &ctx, pass, arrays, &mut out);
            }),
            Some(model) => crate::with_kernel_laws!(self.forces.laws, self.arithmetic, |gg, gw| {
                self.force_kick_frictional(model, [gg, gw], dt, pass, &mut out)
            }),
        }
        if pass.bound {
            self.bound.bound2 = out.iter().fold(0.0, |a, &(_, b)| a.max(b));
        }
        if pass.track && kick {
            // The work is negative: energy leaves through the dissipative forces.
            self.books.dissipated -= out.iter().map(|&(w, _)| w).sum::<f64>();
        }
        self.scratch.chunks.kick = out;
        if kick {
            self.books.counters.grain_steps += self.grains.n_active as u64;
        }
    }
}

impl World {
    /// The elastic force each plane exerts on the grains of the scene, summed over its
    /// contacts: the normal law's elastic force along the plane's normal (Eq. 5 without
    /// its damping for the paper's) plus, with the friction option, the tangential spring's -k_t xi as
    /// the last step left it. Index 0 is the floor, 1 to 4 the walls at x = 0,
    /// x = side, y = 0 and y = side. The damping terms are left out: they vanish at
    /// rest, where this is read (a diagnostic pass over every grain, not the kernel's).
    pub fn plane_elastic_forces(&self) -> [DVec3; 5] {
        use super::friction::spin::{floor_or_wall_id, FLOOR_ID};
        use super::status::Status;
        let (g, p) = (&self.grains, &self.params);
        let laws = self.forces.laws;
        let elastic = |delta: f64| crate::with_laws!(laws, |_gg, gw| gw.elastic_force(delta));
        let mut out = [DVec3::ZERO; 5];
        for s in 0..g.len() {
            if g.status[s] == Status::Gone {
                continue;
            }
            for_each_wall(g.pos[s], p.radius, p.box_side, p.wall_height, |n, delta| {
                let id = floor_or_wall_id(n);
                let plane = (id - FLOOR_ID) as usize;
                out[plane] += n * elastic(delta);
                if let Some(slot) = self.spin.slots.get(s) {
                    let (spring, _) = slot.spring(id);
                    out[plane] -= spring.stiffness * spring.xi;
                }
            });
        }
        out
    }
}
