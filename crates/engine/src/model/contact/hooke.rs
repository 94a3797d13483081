//! A linear spring-dashpot normal law (Hooke; Cundall & Strack 1979), the law much of
//! the DEM splash literature uses, and LAMMPS's `pair granular ... hooke`: for overlap
//! delta and normal relative velocity v_n (positive when separating),
//!
//! ```text
//! F = k delta - c v_n,   c = 2 zeta sqrt(m* k),   zeta = -ln e / sqrt(pi^2 + ln^2 e)
//! ```
//!
//! A contact is a damped harmonic oscillator of reduced mass m*: omega_0 = sqrt(k / m*),
//! omega_d = omega_0 sqrt(1 - zeta^2). It lasts pi / omega_d and returns the approach
//! speed times exp(-pi zeta / sqrt(1 - zeta^2)) = e at any speed, so the damping is set
//! from the restitution coefficient exactly (the force is not clamped at zero, as the
//! Hertz + Tsuji law's is not: the contact ends where the overlap does).

use super::hertz::reduced;
use super::{NormalForce, NormalLaw};
use crate::model::Params;

/// The Hooke law for one pairing, with its constants folded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hooke {
    /// Spring constant k (N/m).
    pub stiffness: f64,
    /// Dashpot constant c (N s/m).
    pub damping: f64,
    /// Reduced mass m* (kg).
    pub reduced_mass: f64,
}

/// The damping ratio zeta whose restitution coefficient is `e`: the root of
/// e = exp(-pi zeta / sqrt(1 - zeta^2)).
pub fn damping_ratio(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// The restitution coefficient of damping ratio `zeta` < 1:
/// exp(-pi zeta / sqrt(1 - zeta^2)).
pub fn restitution(zeta: f64) -> f64 {
    (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp()
}

impl Hooke {
    /// The law of spring constant `stiffness` between a grain of `params` (mass m,
    /// its restitution e) and a partner of mass `m_j` (`f64::INFINITY`: a wall).
    pub fn new(params: &Params, stiffness: f64, m_j: f64) -> Hooke {
        let reduced_mass = reduced(params.mass, m_j);
        let zeta = damping_ratio(params.restitution);
        Hooke {
            stiffness,
            damping: 2.0 * zeta * (reduced_mass * stiffness).sqrt(),
            reduced_mass,
        }
    }

    /// omega_0 = sqrt(k / m*) (rad/s).
    pub fn natural_frequency(&self) -> f64 {
        (self.stiffness / self.reduced_mass).sqrt()
    }

    /// The damping ratio zeta = c / (2 sqrt(m* k)).
    pub fn zeta(&self) -> f64 {
        self.damping / (2.0 * (self.reduced_mass * self.stiffness).sqrt())
    }

    /// The duration of a contact with the damping on, pi / omega_d.
    pub fn damped_contact_time(&self) -> f64 {
        let z = self.zeta();
        std::f64::consts::PI / (self.natural_frequency() * (1.0 - z * z).sqrt())
    }
}

impl NormalLaw for Hooke {
    /// A linear law takes no roots.
    type Roots = ();

    #[inline(always)]
    fn roots(_: [f64; 4]) -> [(); 4] {
        [(); 4]
    }

    #[inline(always)]
    fn roots_f32(_: [f32; 4]) -> [(); 4] {
        [(); 4]
    }

    /// F = k delta - c v_n; the scales are 1 (stiffness and damping do not depend on
    /// the overlap).
    #[inline(always)]
    fn force_from(&self, delta: f64, _: (), v_n: f64) -> NormalForce {
        let damping = self.damping * v_n;
        NormalForce {
            total: self.stiffness * delta - damping,
            damping,
            scales: [1.0, 1.0],
        }
    }

    fn tangential_constants(&self, stiffness_ratio: f64, damping_ratio: f64) -> [f64; 2] {
        [
            stiffness_ratio * self.stiffness,
            damping_ratio * self.damping,
        ]
    }

    fn elastic_energy(&self, delta: f64) -> f64 {
        0.5 * self.stiffness * delta * delta
    }

    fn elastic_force(&self, delta: f64) -> f64 {
        self.stiffness * delta
    }

    /// pi / omega_0, whatever the speed.
    fn contact_time(&self, _v: f64) -> f64 {
        std::f64::consts::PI / self.natural_frequency()
    }

    fn undamped(mut self) -> Self {
        self.damping = 0.0;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_ratio_inverts_the_restitution() {
        for e in [0.1, 0.5, 0.9, 0.999] {
            // Two transcendental evaluations: a few ulps.
            assert!((restitution(damping_ratio(e)) - e).abs() < 1e-14, "e = {e}");
        }
        assert_eq!(damping_ratio(1.0), 0.0);
    }

    #[test]
    fn constants_fold_the_reduced_mass() {
        let p = Params::default();
        let (gg, gw) = (
            Hooke::new(&p, 1e5, p.mass),
            Hooke::new(&p, 1e5, f64::INFINITY),
        );
        // m m / (m + m) rounds to within an ulp of m / 2.
        assert!((gg.reduced_mass - p.mass / 2.0).abs() < 1e-18);
        assert_eq!(gw.reduced_mass, p.mass);
        // zeta from the folded constants is the one e gives, to rounding.
        assert!((gg.zeta() - damping_ratio(0.9)).abs() < 1e-15);
        assert!(gg.damped_contact_time() > gg.contact_time(1.0));
        let f = gg.force(1e-4, -2.0);
        assert_eq!(f.total, 1e5 * 1e-4 + gg.damping * 2.0);
    }
}
