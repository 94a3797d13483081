//! Three spheres stacked in a vertical plane: two on the floor, touching, and a third
//! resting on both. Frictionless, the top sphere wedges the base apart and falls; with
//! friction the stack stands if mu is above the critical value of its statics.
//!
//! Statics (rigid spheres, weight W each; the classic stack of three logs). The line
//! from a base centre to the top centre is 60 degrees above the horizontal, so each
//! top contact has normal u = (1/2, sqrt3/2) (left base) and tangent
//! tau = (-sqrt3/2, 1/2); let N be its normal and F its friction force on the top
//! sphere (F > 0 resists the top's sliding down), P and Q the floor's normal and
//! friction force on a base sphere (Q > 0 pointing inward), and the base spheres'
//! mutual contact open (the top pushes them apart; a compressive force there would only
//! raise the friction needed).
//! - Top sphere, vertical: 2 (sqrt3/2 N + 1/2 F) = W. Its horizontal force and torque
//!   balance by symmetry (the two friction torques are mirror images).
//! - Base sphere, torque about its centre: both friction forces act at distance r and
//!   the normal forces pass through the centre, so r Q - r F (u x tau = 1) = 0: Q = F.
//! - Base sphere, horizontal: -N/2 + sqrt3/2 F + Q = 0, so F (1 + sqrt3/2) = N/2:
//!   F / N = 1 / (2 + sqrt3) = 2 - sqrt3 = tan 15 deg = 0.268.
//! - Then N = W/2, F = Q = (2 - sqrt3) W/2, and the base's vertical balance gives
//!   P = W + sqrt3/2 N + F/2 = 3W/2, so Q / P = (2 - sqrt3)/3 = 0.089.
//!
//! The statics is determinate, so every equilibrium needs F/N = 2 - sqrt3 at the top
//! contacts: with one mu for grain-grain and grain-floor contacts the stack stands for
//! mu >= 2 - sqrt3 and cannot for mu below it.

use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::World;
use glam::DVec3;

/// The critical friction coefficient of the stack: 2 - sqrt 3 (see the module).
pub fn critical_friction() -> f64 {
    2.0 - 3f64.sqrt()
}

/// What a stack did over its hold.
#[derive(Clone, Copy, Debug)]
pub struct Stack {
    /// The top sphere's fall from its placement (m).
    pub top_fall: f64,
    /// The largest distance any sphere moved from its placement (m).
    pub max_displacement: f64,
    /// The largest sphere speed over the second half of the hold (m/s).
    pub late_speed: f64,
}

/// The paper's grain (`Params::default()`), three spheres placed touching without
/// overlap at the middle of the box (no side wall within reach), with friction `mu`,
/// held for `hold` seconds.
pub fn stack(mu: f64, hold: f64) -> Stack {
    let params = Params::default();
    let (r, c) = (params.radius, 0.5 * params.box_side);
    let start = vec![
        DVec3::new(c - r, c, r),
        DVec3::new(c + r, c, r),
        DVec3::new(c, c, r + 3f64.sqrt() * r),
    ];
    let n = start.len();
    let mut w = World::new(params.clone(), start.clone(), vec![DVec3::ZERO; n]).expect("valid");
    w.set_friction(Some(FrictionModel::with_friction(mu)))
        .expect("valid friction");
    let steps = (hold / params.dt) as u64;
    let every = 100;
    let mut late_speed = 0.0_f64;
    for k in 0..steps / every {
        w.run(every);
        if 2 * (k + 1) * every > steps {
            late_speed = late_speed.max(w.max_speed());
        }
    }
    let max_displacement = (0..n)
        .map(|i| (w.position(i) - start[i]).length())
        .fold(0.0, f64::max);
    Stack {
        top_fall: start[2].z - w.position(2).z,
        max_displacement,
        late_speed,
    }
}

/// The elastic settlement of a standing stack (m): the floor's static overlap under a
/// base sphere (3/2 W), a top contact's (W/2) and the top contact's tangential spring
/// stretch F / k_t at F = (2 - sqrt3) W/2 (k_t of `model::friction` at that overlap).
/// Every sphere's displacement at rest is a sum of these projected on its motion.
pub fn elastic_settlement(mu: f64) -> f64 {
    let p = Params::default();
    let weight = p.mass * p.gravity;
    let floor = p.grain_wall().static_overlap(1.5 * weight);
    let top = p.grain_grain().static_overlap(0.5 * weight);
    let law = FrictionModel::with_friction(mu).law(&p.grain_grain());
    let stretch = critical_friction() * 0.5 * weight / (law.stiffness * top.sqrt());
    floor + top + stretch
}
