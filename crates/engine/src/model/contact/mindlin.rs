//! The tangential history spring of the friction option (`model::friction` has its
//! coefficients and the formulas): a linear-history spring of Mindlin stiffness with
//! viscous damping and a Coulomb limit, as LAMMPS's `tangential mindlin`.

use glam::DVec3;

/// The tangential law of one pairing with its constants folded, so the kernel does no
/// parameter arithmetic per contact: k_t = `stiffness` s_k and eta_t = `damping` s_c,
/// with (s_k, s_c) the normal law's [`NormalForce::scales`](super::NormalForce) (for
/// Hertz + Tsuji delta^{1/2} and delta^{1/4}).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mindlin {
    /// kappa times the normal law's stiffness constant (Hertz: kappa * 3/2 K, N/m^1.5).
    pub stiffness: f64,
    /// x_t times the normal law's damping constant (Hertz: x_t * C, N s/m^1.25).
    pub damping: f64,
    /// mu.
    pub friction: f64,
}

/// A contact's tangential force and its history after one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentialStep {
    /// F_t on grain i.
    pub force: DVec3,
    /// The tangential displacement xi to keep.
    pub spring: DVec3,
    /// k_t of this step (the spring's energy is 1/2 k_t xi^2).
    pub stiffness: f64,
    /// The part of F_t whose work is dissipated: the damping -eta_t v_t while the
    /// contact sticks, all of F_t while it slides.
    pub dissipative: DVec3,
    /// The spring energy the slip released, 1/2 k_t (|xi_carried|^2 - |xi|^2) (J;
    /// zero while the contact sticks).
    pub slip_loss: f64,
}

impl Mindlin {
    /// One contact step: `carried` is xi carried into this step's tangent plane,
    /// `advance` the step's tangential displacement v_t dt, `v_t` the tangential
    /// velocity of the contact point, `scales` the normal law's (see [`Mindlin`]) and
    /// `f_n` the normal force. The spring and the damping together are capped at the
    /// Coulomb limit mu |F_n|, as LAMMPS's `mindlin` caps them; on the limit the
    /// contact slides, all of F_t works against the slip, and xi is reset to the
    /// displacement whose spring alone gives the capped force (LAMMPS keeps the damping's
    /// share in xi too; the forces agree while a contact slides, and xi here stays a
    /// spring whose energy 1/2 k_t xi^2 the books can hold).
    #[inline(always)]
    pub fn step(
        &self,
        carried: DVec3,
        advance: DVec3,
        v_t: DVec3,
        [sk, sc]: [f64; 2],
        f_n: f64,
    ) -> TangentialStep {
        let trial = carried + advance;
        let k_t = self.stiffness * sk;
        let damping = -(self.damping * sc) * v_t;
        let force = -k_t * trial + damping;
        let limit = self.friction * f_n.abs();
        let f2 = force.length_squared();
        if f2 <= limit * limit {
            return TangentialStep {
                force,
                spring: trial,
                stiffness: k_t,
                dissipative: damping,
                slip_loss: 0.0,
            };
        }
        let capped = force * (limit / f2.sqrt());
        let spring = -capped / k_t;
        TangentialStep {
            force: capped,
            spring,
            stiffness: k_t,
            dissipative: capped,
            // The spring gave up what it held beyond the limit's spring.
            slip_loss: 0.5 * k_t * (carried.length_squared() - spring.length_squared()),
        }
    }
}

/// xi carried into the tangent plane of normal `n`: its normal part removed and its
/// length kept (the contact frame rotates with the pair; LAMMPS's `rotate_rescale`).
#[inline(always)]
pub fn carry_into_plane(spring: DVec3, n: DVec3) -> DVec3 {
    let l2 = spring.length_squared();
    if l2 == 0.0 {
        return spring;
    }
    let t = spring - spring.dot(n) * n;
    let t2 = t.length_squared();
    if t2 == 0.0 {
        DVec3::ZERO
    } else {
        t * (l2 / t2).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sliding_force_sits_on_the_coulomb_limit_and_the_spring_gives_it() {
        let law = Mindlin {
            stiffness: 1e6,
            damping: 2.0,
            friction: 0.5,
        };
        let (trial, v_t) = (DVec3::new(1e-3, 0.0, 0.0), DVec3::new(0.3, 0.0, 0.0));
        let s = law.step(trial / 2.0, trial / 2.0, v_t, [0.01, 0.1], 10.0);
        // |F_t| = mu F_n to rounding (a few ulps of 5 N), held by the spring alone.
        assert!((s.force.length() - 5.0).abs() < 1e-12);
        assert!((-s.stiffness * s.spring - s.force).length() < 1e-12);
        assert_eq!(s.dissipative, s.force);
        // Carried 5e-4 with k = 1e4 N/m: 1.25e-3 J; kept 5e-4 (5 N / 1e4 N/m): the
        // same, so the slip released nothing (to rounding of 1e-3 J terms).
        assert!(s.slip_loss.abs() < 1e-15, "{}", s.slip_loss);
        // Sticking: the spring as advanced, plus the damping.
        let stick = law.step(trial * 1e-3, DVec3::ZERO, v_t, [0.01, 0.1], 10.0);
        assert_eq!(stick.spring, trial * 1e-3);
        assert_eq!(stick.dissipative, -0.2 * v_t);
    }

    #[test]
    fn carrying_keeps_the_length_and_leaves_the_plane_tangent() {
        let n = DVec3::new(0.0, 0.6, 0.8);
        let xi = DVec3::new(1.0, 1.0, 0.0);
        let t = carry_into_plane(xi, n);
        assert!(t.dot(n).abs() < 1e-15);
        assert!((t.length() - xi.length()).abs() < 1e-15);
    }
}
