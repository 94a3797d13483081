//! Rolling resistance, an option of the friction model beyond the paper: the
//! spring-dashpot-slider (SDS) rolling law of LAMMPS's `pair granular ... rolling sds
//! k_roll gamma_roll mu_roll` (LAMMPS `src/GRANULAR/gran_sub_mod_rolling_kernel.h`,
//! `gran_rolling_sds`; the rolling velocity and torque from `granular_model.cpp`,
//! after Wang et al., Particuology 23 (2015) 49, Eq. 31).
//!
//! For a contact of unit normal n (from the partner to grain i), effective radius
//! R_eff = r_i r_j / (r_i + r_j) (r / 2 between two grains, r against a plane) and
//! angular velocities omega_i, omega_j (a plane's are zero):
//!
//! ```text
//! v_r = R_eff (omega_i - omega_j) x n                   rolling velocity
//! F_r = -k_roll xi_r - gamma_roll v_r,  |F_r| <= mu_roll |F_n|   (the slider)
//! tau_i = R_eff n x F_r,  tau_j = -tau_i                rolling torque
//! ```
//!
//! xi_r, the rolling displacement, accumulates v_r dt while the contact sticks in
//! rolling and is carried into the contact's tangent plane as the tangential spring
//! is. On the slider's limit the torque is mu_roll |F_n| R_eff, the constant resisting
//! torque of a rolling sphere, and xi_r is reset to the displacement whose spring alone
//! gives it (as the tangential spring, `Mindlin::step`; LAMMPS keeps the damping's share
//! in xi_r too, which changes nothing while the contact rolls). The coefficients are
//! absolute, as LAMMPS's: the rolling spring does not follow the overlap.
//!
//! xi_r is the same vector in both grains' view of a contact (swapping i and j flips
//! both n and omega_i - omega_j), so each grain keeps the same copy, where the
//! tangential spring's copies are opposite.

use super::mindlin::{Mindlin, TangentialStep};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The SDS rolling law's coefficients, as a job's `[model]` section gives them
/// (`rolling_friction`, `rolling_stiffness`, `rolling_damping`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SdsRolling {
    /// mu_roll, the slider's coefficient: the rolling torque is at most mu_roll |F_n| R_eff.
    pub friction: f64,
    /// k_roll (N/m): F_r per metre of rolling displacement.
    pub stiffness: f64,
    /// gamma_roll (N s/m): F_r per m/s of rolling velocity.
    pub damping: f64,
}

/// mu_roll allowed: (0, 1] (measured rolling coefficients of glass and sand grains are
/// 1e-3 to 0.1).
pub const ROLLING_FRICTION_RANGE: (f64, f64) = (0.0, 1.0);
/// k_roll allowed: (0, 1e6] N/m. The rolling spring of a grain on a plane oscillates at
/// omega = sqrt(k R_eff^2 / I) = sqrt(2.5 k / m); at 1e6 N/m and the paper's 0.1 g that
/// is 20 steps per period at the adaptive step's largest, 2e-6 s.
pub const ROLLING_STIFFNESS_RANGE: (f64, f64) = (0.0, 1e6);
/// gamma_roll allowed: [0, 10] N s/m (the damping's explicit update is stable while
/// gamma R_eff^2 dt / I < 2; at 10 N s/m, 0.1 g and 2e-6 s it is 0.5).
pub const ROLLING_DAMPING_RANGE: (f64, f64) = (0.0, 10.0);

impl SdsRolling {
    /// One contact step of the slider, with `carried` the rolling displacement carried
    /// into this step's tangent plane, `advance` the step's v_r dt, `v_r` the rolling
    /// velocity the damping takes and `f_n` the normal force: the same spring, dashpot
    /// and Coulomb-like cap as the tangential spring's (one copy of the formula), with
    /// constant coefficients. Its `force` is F_r, its `spring` xi_r.
    #[inline(always)]
    pub fn step(&self, carried: DVec3, advance: DVec3, v_r: DVec3, f_n: f64) -> TangentialStep {
        let slider = Mindlin {
            stiffness: self.stiffness,
            damping: self.damping,
            friction: self.friction,
        };
        slider.step(carried, advance, v_r, [1.0, 1.0], f_n)
    }
}

/// The rolling velocity v_r = R_eff (omega_i - omega_j) x n of a contact of normal `n`,
/// where `dw` = omega_i - omega_j.
#[inline(always)]
pub fn rolling_velocity(reff: f64, dw: DVec3, n: DVec3) -> DVec3 {
    reff * dw.cross(n)
}

/// The torque R_eff n x F_r of the rolling force `f_r` on grain i (its partner gets the
/// opposite).
#[inline(always)]
pub fn rolling_torque(reff: f64, n: DVec3, f_r: DVec3) -> DVec3 {
    reff * n.cross(f_r)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: SdsRolling = SdsRolling {
        friction: 0.1,
        stiffness: 1e4,
        damping: 0.5,
    };

    #[test]
    fn a_rolling_sphere_feels_the_torque_that_opposes_its_spin() {
        // A sphere on the floor (n = +z, R_eff = r) spinning about +y rolls along +x:
        // v_r = r omega_y (y x z) = r omega_y x-hat, and the torque opposes omega_y.
        let (r, n, w) = (0.005, DVec3::Z, DVec3::new(0.0, 10.0, 0.0));
        let v_r = rolling_velocity(r, w, n);
        assert_eq!(v_r, DVec3::new(0.05, 0.0, 0.0));
        // Far past the spring's reach: the slider's limit, mu_roll F_n, against v_r.
        let s = LAW.step(DVec3::new(1.0, 0.0, 0.0), DVec3::ZERO, v_r, 2e-3);
        // |F_r| = 0.1 * 2e-3 N to rounding of a few ulps.
        assert!((s.force.length() - 2e-4).abs() < 1e-18, "{}", s.force);
        let tau = rolling_torque(r, n, s.force);
        // tau = r mu_roll F_n = 1e-6 N m about -y.
        assert!(
            (tau - DVec3::new(0.0, -1e-6, 0.0)).length() < 1e-20,
            "{tau}"
        );
        // The spring alone holds the capped force: xi_r = -F_r / k_roll.
        assert!((s.spring + s.force / LAW.stiffness).length() < 1e-20);
    }

    #[test]
    fn a_sticking_contact_is_a_spring_and_a_dashpot() {
        let (xi, v_r) = (DVec3::new(1e-9, 0.0, 0.0), DVec3::new(0.0, 1e-6, 0.0));
        let s = LAW.step(xi, v_r * 1e-6, v_r, 1.0);
        assert_eq!(s.spring, xi + v_r * 1e-6);
        assert_eq!(s.force, -LAW.stiffness * s.spring - LAW.damping * v_r);
        assert_eq!(s.slip_loss, 0.0);
    }

    #[test]
    fn swapping_the_grains_keeps_the_rolling_velocity_and_flips_the_torque() {
        let (wi, wj) = (DVec3::new(1.0, 2.0, 3.0), DVec3::new(-2.0, 0.5, 1.0));
        let n = DVec3::new(0.0, 0.6, 0.8);
        let vi = rolling_velocity(0.0025, wi - wj, n);
        let vj = rolling_velocity(0.0025, wj - wi, -n);
        assert_eq!(vi, vj);
        let f = DVec3::new(0.3, -0.1, 0.2);
        assert_eq!(rolling_torque(0.0025, n, f), -rolling_torque(0.0025, -n, f));
    }
}
