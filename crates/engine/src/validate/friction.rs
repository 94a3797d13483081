//! Hard cases of the tangential-contact option (`model::friction`) against analytic
//! answers: a sphere launched sliding on the floor (Coulomb sliding, then rolling at
//! 5/7 of its speed), oblique impacts on the floor in the gross-sliding regime
//! (Walton 1993; Maw, Barber & Fawcett 1976), and the energy books with the rotational
//! and frictional terms.

pub mod rest;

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

/// What one oblique impact on the floor did.
#[derive(Clone, Copy, Debug)]
pub struct Oblique {
    /// Normal restitution -v_z' / v_z.
    pub normal_restitution: f64,
    /// Tangential restitution of the centre, v_x' / v_x.
    pub tangential_restitution: f64,
    /// Rebound spin r omega_y' over the incident normal speed.
    pub spin: f64,
    /// Tangential restitution of the contact point, (v_x' - r omega_y') / v_x.
    pub contact_restitution: f64,
    /// |E_0 - (kinetic + rotational + elastic + dissipated)| / E_0 after the rebound.
    pub energy_error: f64,
}

/// A grain without spin and without gravity hitting the floor at `speed`, `angle_deg`
/// above the horizontal, with friction coefficient `mu`.
pub fn oblique_impact(mu: f64, speed: f64, angle_deg: f64) -> Oblique {
    let params = Params {
        gravity: 0.0,
        ..Params::default()
    };
    let r = params.radius;
    let (s, c) = angle_deg.to_radians().sin_cos();
    let v = DVec3::new(speed * c, 0.0, -speed * s);
    let start = DVec3::new(0.1, 0.5 * params.box_side, r + 2.0 * params.dt * speed * s);
    let mut w = World::new(params.clone(), vec![start], vec![v]).expect("valid");
    w.set_friction(Some(FrictionModel::with_friction(mu)))
        .expect("valid friction");
    w.track_energy(true);
    let e0 = 0.5 * params.mass * speed * speed;
    let t_c = params.grain_wall().hertz_contact_time(speed * s);
    let mut left = false;
    for _ in 0..((20.0 * t_c / params.dt) as u64 + 100) {
        w.step();
        if w.position(0).z > r + 1e-9 && w.velocity(0).z > 0.0 {
            left = true;
            break;
        }
    }
    let (v1, w1) = (w.velocity(0), w.angular_velocity(0));
    let books = w.energy();
    let closing = books.kinetic
        + w.rotational_energy()
        + books.elastic
        + w.tangential_elastic_energy()
        + books.dissipated;
    Oblique {
        normal_restitution: if left { v1.z / (speed * s) } else { f64::NAN },
        tangential_restitution: v1.x / v.x,
        spin: r * w1.y / (speed * s),
        contact_restitution: (v1.x - r * w1.y) / v.x,
        energy_error: (closing - e0).abs() / e0,
    }
}

/// v_n / v_t of an impact `angle_deg` above the horizontal.
fn s_over_t(angle_deg: f64) -> f64 {
    angle_deg.to_radians().tan()
}

/// Oblique impacts on the floor at 5 m/s. Where the contact slides throughout
/// (tan psi > 7/2 mu (1 + e), psi the incidence angle from the normal) the Coulomb
/// impulse theory (Walton 1993; the gross-slip branch of Maw, Barber & Fawcett 1976)
/// is exact: the tangential impulse is mu times the normal one, m (1 + e) v_n, so
/// v_t' = v_t - mu (1 + e) v_n and r omega' = 5/2 mu (1 + e) v_n. Below it the contact
/// sticks before it ends; the outcome then depends on the tangential stiffness (MBF's
/// chi), and what holds whatever it is: the Coulomb bound on the tangential impulse,
/// and the spin that angular momentum about the contact point gives.
pub fn oblique_cases() -> Vec<Case> {
    let (mu, speed) = (0.3, 5.0);
    let mut out = Vec::new();
    for angle in [5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 70.0] {
        let m = oblique_impact(mu, speed, angle);
        let e = m.normal_restitution;
        let tan_psi = 1.0 / f64::tan(f64::to_radians(angle));
        let name = |what: &str| format!("oblique impact {angle} deg: {what}");
        // The normal law is the paper's, untouched by the tangential force: e = 0.9
        // to the step's accuracy (head-on cases: 1e-3).
        out.push(Case::new(
            name("normal restitution"),
            e,
            0.9,
            2e-3,
            Check::Within,
            "",
        ));
        if tan_psi > 3.5 * mu * (1.0 + e) {
            // Gross slip: the friction force is mu F_n at every step but the first
            // few of the contact, where the spring builds up (~1% of the impulse).
            out.push(Case::new(
                name("v_t'/v_t (sliding)"),
                m.tangential_restitution,
                1.0 - mu * (1.0 + e) / tan_psi,
                1e-2,
                Check::Within,
                "1 - mu (1 + e) / tan psi",
            ));
            out.push(Case::new(
                name("r omega'/v_n (sliding)"),
                m.spin,
                2.5 * mu * (1.0 + e),
                1e-2,
                Check::WithinRelative,
                "5/2 mu (1 + e)",
            ));
        } else {
            // Coulomb bounds the tangential impulse at every step, so over the
            // contact: |v_t - v_t'| <= mu (1 + e) v_n (relative to rounding).
            out.push(Case::new(
                name("tangential impulse / mu normal impulse (sticks)"),
                (1.0 - m.tangential_restitution) * tan_psi / (mu * (1.0 + e)),
                1.0,
                1e-9,
                Check::AtMost,
                "Coulomb: |J_t| <= mu J_n",
            ));
        }
        // Angular momentum about the contact point: the normal force passes through the
        // centre, so r omega' = 5/2 (v_t - v_t') whatever the contact did (to rounding).
        out.push(Case::new(
            name("r omega' / (5/2 (v_t - v_t'))"),
            m.spin * s_over_t(angle) / (2.5 * (1.0 - m.tangential_restitution)),
            1.0,
            1e-9,
            Check::Within,
            "I omega' = r J_t",
        ));
        // The books hold the kinetic, rotational, elastic (normal and tangential)
        // energies and the dissipated work (damping, slip, and the spring energy the
        // Mindlin stiffness gains or loses as the overlap changes); they close to the
        // step's error, which stays below 2e-3 of E_0 at 5 m/s.
        out.push(Case::new(
            name("energy not booked / E_0"),
            m.energy_error,
            0.0,
            2e-3,
            Check::AtMost,
            "kinetic + rotational + elastic + dissipated",
        ));
    }
    out
}

/// All cases of the option.
pub fn cases(_size: Size) -> Vec<Case> {
    let mut out = rolling_cases();
    out.extend(oblique_cases());
    out.extend(rest::cases(_size));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sliding_sphere_rolls_at_five_sevenths() {
        let cases = rolling_cases();
        assert!(!cases.is_empty());
        for c in cases {
            assert!(c.pass, "{c:?}");
        }
    }

    #[test]
    fn oblique_impacts_follow_the_coulomb_impulse_theory() {
        let cases = oblique_cases();
        assert!(!cases.is_empty());
        for c in cases {
            assert!(c.pass, "{c:?}");
        }
    }
}
