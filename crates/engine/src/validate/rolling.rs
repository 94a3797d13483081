//! Rolling resistance (`model::contact::rolling`) against its analytic answers: a
//! sphere rolling on the floor stops after the distance the slider's torque sets, and a
//! sphere on a slope stays put below the rolling angle and rolls above it.
//!
//! On a plane (R_eff = r) whose normal load is F_n, a sphere rolling without slip
//! meets the slider's constant torque mu_r F_n r. The floor's friction F makes
//! m a = F and I alpha = -r F - mu_r F_n r with a = r alpha, I = 2/5 m r^2, so
//! 7/5 m a = -mu_r F_n: its rolling energy 7/10 m v^2 is spent over
//! d = 7 v0^2 / (10 mu_r g), in t = 7 v0 / (5 mu_r g). On a slope of angle theta
//! (F_n = m g cos theta, the pull m g sin theta) the torque that holds a sphere at
//! rest is r m g sin theta, at most mu_r m g cos theta r: it stays put while
//! tan theta <= mu_r and above rolls with a = 5/7 g (sin theta - mu_r cos theta).

use super::{Case, Check, Size};
use crate::model::contact::SdsRolling;
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::World;
use glam::DVec3;

/// The cases' rolling law: mu_r = 0.1, and a rolling spring whose oscillation on the
/// floor (omega = sqrt(2.5 k / m) = 1.6e4 rad/s) the step of 5e-7 s resolves in 800
/// steps, damped well below critical (gamma_c ~ 1.3 N s/m).
pub const LAW: SdsRolling = SdsRolling {
    friction: 0.1,
    stiffness: 1e4,
    damping: 0.5,
};

/// The cases' Coulomb coefficient: well above the floor friction rolling needs
/// (5/7 mu_r on the floor, 2/7 tan theta on a slope).
pub const MU: f64 = 0.5;

/// The cases' frictional model with rolling resistance.
pub fn model() -> FrictionModel {
    FrictionModel {
        rolling: Some(LAW),
        ..FrictionModel::with_friction(MU)
    }
}

/// One grain resting on the floor at its static overlap under the load `load` (N),
/// with velocity `v` and spin `omega`, with rolling resistance.
fn on_the_floor(params: Params, load: f64, v: DVec3, omega: DVec3) -> World {
    let r = params.radius;
    let delta0 = params.grain_wall().static_overlap(load);
    let c = 0.5 * params.box_side;
    let start = DVec3::new(0.3 * params.box_side, c, r - delta0);
    let mut w = World::new(params, vec![start], vec![v]).expect("valid");
    w.set_friction(Some(model())).expect("valid friction");
    w.set_angular_velocity(0, omega);
    w
}

/// What a sphere rolling on the floor did until it stopped.
#[derive(Clone, Copy, Debug)]
pub struct Stop {
    /// The distance rolled to the turning point (m).
    pub distance: f64,
    /// The time to it (s).
    pub time: f64,
    /// |E_0 - (kinetic + rotational + elastic + dissipated)| / E_0 there.
    pub energy_error: f64,
}

/// A grain rolling without slip along +x at `v0` on the floor (omega_y = v0 / r),
/// stepped until its centre turns back.
pub fn rolling_to_a_stop(v0: f64) -> Stop {
    let p = Params::default();
    let (r, g) = (p.radius, p.gravity);
    let (dt, weight) = (p.dt, p.mass * g);
    let mut w = on_the_floor(p, weight, DVec3::X * v0, DVec3::Y * (v0 / r));
    w.track_energy(true);
    let energy = |w: &World| {
        let b = w.energy();
        b.kinetic + w.rotational_energy() + b.elastic + w.tangential_elastic_energy()
    };
    let e0 = energy(&w);
    let x0 = w.position(0).x;
    let limit = (2.0 * 7.0 * v0 / (5.0 * LAW.friction * g) / dt) as u64;
    let mut steps = 0;
    while steps < limit && w.velocity(0).x > 0.0 {
        w.step();
        steps += 1;
    }
    let books = w.energy();
    Stop {
        distance: w.position(0).x - x0,
        time: steps as f64 * dt,
        energy_error: (energy(&w) + books.dissipated - e0).abs() / e0,
    }
}

/// What a grain on a slope did.
#[derive(Clone, Copy, Debug)]
pub struct Slope {
    /// How far it moved down the slope by the later time (m).
    pub moved: f64,
    /// Its mean acceleration down the slope between the two times, from the velocities
    /// then (m/s^2).
    pub acceleration: f64,
}

/// A grain resting on a slope of `angle` (rad), from rest, watched at `times` (s).
pub fn on_a_slope(angle: f64, [t1, t2]: [f64; 2]) -> Slope {
    let p = Params::default();
    let load = p.mass * p.gravity * angle.cos();
    let dt = p.dt;
    let mut w = on_the_floor(p, load, DVec3::ZERO, DVec3::ZERO);
    w.set_slope(angle);
    let x0 = w.position(0).x;
    let n1 = (t1 / dt).round() as u64;
    let n2 = (t2 / dt).round() as u64;
    w.run(n1);
    let v1 = w.velocity(0).x;
    w.run(n2 - n1);
    Slope {
        moved: w.position(0).x - x0,
        acceleration: (w.velocity(0).x - v1) / ((n2 - n1) as f64 * dt),
    }
}

/// The rolling sphere's and the slope's cases.
pub fn cases(_size: Size) -> Vec<Case> {
    let g = Params::default().gravity;
    let mu_r = LAW.friction;
    let v0 = 0.1;
    let stop = rolling_to_a_stop(v0);
    // The torque is on its limit from the first steps (the rolling spring reaches
    // mu_r F_n / k = 1e-8 m after 1e-7 s) to the turning point, whose detection is
    // one step late (dt / t = 4e-6); the normal load is m g throughout (the grain starts
    // at its static overlap). 1e-5 is twice that step and the loading's share
    // (measured 2026-12-24: distance 4e-7 off, time to the step).
    let mut out = vec![
        Case::new(
            "rolling sphere: distance to a stop (m)",
            stop.distance,
            7.0 * v0 * v0 / (10.0 * mu_r * g),
            1e-5,
            Check::WithinRelative,
            "7 v0^2 / (10 mu_r g)",
        ),
        Case::new(
            "rolling sphere: time to a stop (s)",
            stop.time,
            7.0 * v0 / (5.0 * mu_r * g),
            1e-5,
            Check::WithinRelative,
            "7 v0 / (5 mu_r g)",
        ),
        // The books take the rolling spring's energy and the slider's work as they
        // take the tangential spring's; what is left is velocity Verlet's error on a
        // contact at rest in the normal direction and the rounding of 280 000 steps'
        // sums (measured 3.9e-12 of E_0 on 2026-12-24).
        Case::new(
            "rolling sphere: energy not booked / E_0",
            stop.energy_error,
            0.0,
            1e-9,
            Check::AtMost,
            "kinetic + rotational + elastic + dissipated",
        ),
    ];
    let times = [0.01, 0.05];
    let below = on_a_slope((0.5 * mu_r).atan(), times);
    // Held, the grain moves only by its springs' stretch: m g sin theta over the
    // tangential and rolling stiffnesses, ~1e-8 m. Rolling freely it would go
    // 5/14 g sin theta t^2 = 4.4e-4 m in 0.05 s; 1e-6 m is 100 times the stretch.
    out.push(Case::new(
        "slope below the rolling angle (tan = mu_r / 2): moved in 0.05 s (m)",
        below.moved.abs(),
        0.0,
        1e-6,
        Check::AtMost,
        "held by the rolling spring",
    ));
    let above = (2.0 * mu_r).atan();
    // Taken from the velocities at 0.01 s and 0.05 s: the rolling spring's loading
    // (~1e-4 s, in which the grain gains ~1e-4 m/s more than the slider's torque would
    // let it) is over and its oscillation damped out by then; the normal load is
    // steady (the grain starts at its static overlap under m g cos theta). Measured
    // 4e-11 off on 2026-12-24; 1e-6 leaves the oscillation's remnant room.
    out.push(Case::new(
        "slope above the rolling angle (tan = 2 mu_r): acceleration (m/s^2)",
        on_a_slope(above, times).acceleration,
        5.0 / 7.0 * g * (above.sin() - mu_r * above.cos()),
        1e-6,
        Check::WithinRelative,
        "5/7 g (sin - mu_r cos)",
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rolling_sphere_stops_where_the_rolling_torque_says() {
        let cases = cases(Size::Quick);
        assert!(!cases.is_empty());
        for c in cases {
            assert!(c.pass, "{c:?}");
        }
    }
}
