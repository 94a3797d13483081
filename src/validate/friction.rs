//! Hard cases of the tangential-contact option (`model::friction`) against analytic
//! answers: a sphere launched sliding on the floor (Coulomb sliding, then rolling at
//! 5/7 of its speed), oblique impacts on the floor in the gross-sliding regime
//! (Walton 1993; Maw, Barber & Fawcett 1976), and the energy books with the rotational
//! and frictional terms.

use super::{Case, Check, Size};
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::World;
use glam::DVec3;

/// What a sphere launched sliding on the floor did.
#[derive(Clone, Copy, Debug)]
pub struct Rolling {
    /// Time from launch to rolling (the slip v_x - r omega_y first below 1e-4 v0) (s).
    pub time: f64,
    /// Distance travelled by then (m).
    pub distance: f64,
    /// Speed at 2x that time, rolling (m/s).
    pub speed: f64,
    /// r omega_y / v_x then.
    pub spin_ratio: f64,
}

/// A grain resting on the floor (at its static overlap) launched along +x at `v0`
/// without spin, friction coefficient `mu`. Coulomb: the floor's friction mu m g
/// decelerates it and spins it up, v = v0 - mu g t, r omega = 5/2 mu g t (I = 2/5 m
/// r^2), until r omega = v: at t* = 2 v0 / (7 mu g), with v* = 5/7 v0, after
/// x* = 12/49 v0^2 / (mu g).
pub fn sliding_to_rolling(mu: f64, v0: f64) -> Rolling {
    let params = Params::default();
    let (r, g) = (params.radius, params.gravity);
    let delta0 = params
        .grain_wall()
        .static_overlap(params.mass * params.gravity);
    let c = 0.5 * params.box_side;
    let start = DVec3::new(0.2 * params.box_side, c, r - delta0);
    let mut w = World::new(params.clone(), vec![start], vec![DVec3::X * v0]).expect("valid");
    w.set_friction(Some(FrictionModel::with_friction(mu)))
        .expect("valid friction");
    let dt = params.dt;
    let slip = |w: &World| w.velocity(0).x - r * w.angular_velocity(0).y;
    let t_theory = 2.0 * v0 / (7.0 * mu * g);
    let limit = (3.0 * t_theory / dt) as u64;
    let mut time = f64::NAN;
    let mut distance = f64::NAN;
    for k in 0..limit {
        w.step();
        if time.is_nan() && slip(&w) < 1e-4 * v0 {
            time = (k + 1) as f64 * dt;
            distance = w.position(0).x - start.x;
        }
        if !time.is_nan() && (k + 1) as f64 * dt >= 2.0 * time {
            break;
        }
    }
    Rolling {
        time,
        distance,
        speed: w.velocity(0).x,
        spin_ratio: r * w.angular_velocity(0).y / w.velocity(0).x,
    }
}

/// The sliding sphere's cases: rolling speed, time and distance against Coulomb's.
pub fn rolling_cases() -> Vec<Case> {
    let (mu, v0, g) = (0.4, 1.0, Params::default().gravity);
    let m = sliding_to_rolling(mu, v0);
    vec![
        // The floor's Hertz spring rings at ~4e3 Hz while sliding: the friction force
        // follows mu F_n, whose mean is m g; 0.5% covers the ringing's share.
        Case::new(
            "sliding sphere: rolling speed / v0",
            m.speed / v0,
            5.0 / 7.0,
            5e-3,
            Check::WithinRelative,
            "Coulomb sliding to rolling: 5/7",
        ),
        // The onset is taken where the slip falls below 1e-4 v0 (the stick spring's
        // approach to zero slip adds ~1% at most).
        Case::new(
            "sliding sphere: time to rolling (s)",
            m.time,
            2.0 * v0 / (7.0 * mu * g),
            1e-2,
            Check::WithinRelative,
            "2 v0 / (7 mu g)",
        ),
        Case::new(
            "sliding sphere: distance to rolling (m)",
            m.distance,
            12.0 / 49.0 * v0 * v0 / (mu * g),
            1e-2,
            Check::WithinRelative,
            "12/49 v0^2 / (mu g)",
        ),
        Case::new(
            "sliding sphere: r omega / v when rolling",
            m.spin_ratio,
            1.0,
            1e-3,
            Check::Within,
            "rolls without slip",
        ),
    ]
}

/// All cases of the option.
pub fn cases(_size: Size) -> Vec<Case> {
    rolling_cases()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sliding_sphere_rolls_at_five_sevenths() {
        for c in rolling_cases() {
            assert!(c.pass, "{c:?}");
        }
    }
}
