//! The tangential part of the contact law, an option beyond the paper (which neglects
//! grain rotation, Sect. 2): a linear-history spring of Mindlin stiffness with viscous
//! damping and a Coulomb limit (Mindlin 1949 for the stiffness; Cundall & Strack 1979
//! for the incremental history spring), the stiffness of LAMMPS `pair granular ...
//! tangential mindlin`.
//!
//! For a contact of overlap delta, contact radius a = sqrt(R* delta) and normal force
//! F_n (Eq. 2 + Eq. 4), with xi the tangential displacement accumulated while the
//! contact sticks and v_t the tangential velocity of the contact point:
//!
//! ```text
//! F_t = -k_t xi - eta_t v_t,   |F_t| <= mu |F_n|            (Coulomb)
//! k_t = kappa * 3/2 K delta^{1/2}                           (Mindlin: 8 G* a)
//! eta_t = x_t * C delta^{1/4}                               (Eq. 4's eta_n, scaled)
//! ```
//!
//! kappa is the ratio of the tangential to the normal contact stiffness dF_n/d delta
//! (Mindlin's 8 G* a against Hertz's 2 E* a: 2 (1 - nu) / (2 - nu), 0.82-0.89 for
//! nu = 0.2-0.3); x_t scales the normal damping coefficient of Eq. (4) (LAMMPS's
//! `xgammat`). When |F_t| would exceed the Coulomb limit the contact slides: F_t is
//! scaled back onto the limit and xi set to the displacement that gives it.
//! Grains rotate as solid spheres, I = 2/5 m r^2.

use super::{ContactLaw, ParamError, Params};
use crate::store::{CodecError, Decoder, Encoder};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The tangential-contact option: its coefficients as a job's `[model]` section gives
/// them. Absent (`None` wherever a model is optional), the paper's frictionless model
/// runs, bit for bit as without the option.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionModel {
    /// Coulomb coefficient mu of sliding friction, grain-grain and grain-wall.
    pub friction: f64,
    /// kappa = k_t / k_n, tangential over normal contact stiffness.
    pub tangential_stiffness_ratio: f64,
    /// x_t = eta_t / eta_n, tangential over normal damping coefficient.
    pub tangential_damping_ratio: f64,
}

/// Coulomb coefficients allowed: (0, 2] (a section with mu = 0 would be the
/// frictionless model by a slower path; leave the section out instead).
pub const FRICTION_RANGE: (f64, f64) = (0.0, 2.0);
/// kappa allowed: (0, 2] (kappa = 2 puts the stick oscillation at 2.6 times the normal
/// contact frequency, still resolved by the step of 30 steps per contact).
pub const STIFFNESS_RATIO_RANGE: (f64, f64) = (0.0, 2.0);
/// x_t allowed: [0, 2].
pub const DAMPING_RATIO_RANGE: (f64, f64) = (0.0, 2.0);

impl FrictionModel {
    /// kappa when a section does not give it: 2/7, which makes the stick oscillation
    /// of a solid sphere (effective mass 2/7 m) as fast as the normal one, the usual DEM
    /// choice (Schaefer, Dippel & Wolf 1996), near Mindlin's elastic value.
    pub const DEFAULT_STIFFNESS_RATIO: f64 = 2.0 / 7.0;
    /// x_t when a section does not give it: the normal damping coefficient.
    pub const DEFAULT_DAMPING_RATIO: f64 = 1.0;

    /// Coulomb coefficient `mu` with the default kappa and x_t.
    pub fn with_friction(mu: f64) -> FrictionModel {
        FrictionModel {
            friction: mu,
            tangential_stiffness_ratio: Self::DEFAULT_STIFFNESS_RATIO,
            tangential_damping_ratio: Self::DEFAULT_DAMPING_RATIO,
        }
    }

    /// Checks every coefficient's range; the first bad one is reported.
    pub fn validate(&self) -> Result<(), ParamError> {
        let open_closed = |field, value: f64, (lo, hi): (f64, f64), allowed| {
            if value > lo && value <= hi {
                Ok(())
            } else {
                Err(ParamError {
                    field,
                    value,
                    allowed,
                })
            }
        };
        open_closed("friction", self.friction, FRICTION_RANGE, "(0, 2]")?;
        open_closed(
            "tangential_stiffness_ratio",
            self.tangential_stiffness_ratio,
            STIFFNESS_RATIO_RANGE,
            "(0, 2]",
        )?;
        let x = self.tangential_damping_ratio;
        if !(x >= DAMPING_RATIO_RANGE.0 && x <= DAMPING_RATIO_RANGE.1) {
            return Err(ParamError {
                field: "tangential_damping_ratio",
                value: x,
                allowed: "[0, 2]",
            });
        }
        Ok(())
    }

    /// Writes the coefficients as their exact bits.
    pub fn encode(&self, e: &mut Encoder) {
        e.f64(self.friction);
        e.f64(self.tangential_stiffness_ratio);
        e.f64(self.tangential_damping_ratio);
    }

    /// Reads what [`FrictionModel::encode`] wrote.
    pub fn decode(d: &mut Decoder) -> Result<FrictionModel, CodecError> {
        Ok(FrictionModel {
            friction: d.f64()?,
            tangential_stiffness_ratio: d.f64()?,
            tangential_damping_ratio: d.f64()?,
        })
    }

    /// The tangential law that goes with the normal law `normal` of one pairing.
    pub fn law(&self, normal: &ContactLaw) -> TangentialLaw {
        TangentialLaw {
            stiffness: self.tangential_stiffness_ratio * 1.5 * normal.hertz,
            damping: self.tangential_damping_ratio * normal.damping,
            friction: self.friction,
        }
    }
}

/// The moment of inertia of a solid sphere of the grains of `params`: 2/5 m r^2.
pub fn moment_of_inertia(params: &Params) -> f64 {
    0.4 * params.mass * params.radius * params.radius
}

/// The tangential law of one pairing with its constants folded, so the kernel does no
/// parameter arithmetic per contact: k_t = `stiffness` delta^{1/2} and
/// eta_t = `damping` delta^{1/4}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentialLaw {
    /// kappa * 3/2 K (N/m^1.5).
    pub stiffness: f64,
    /// x_t * C (N s/m^1.25).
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

impl TangentialLaw {
    /// One contact step: `carried` is xi carried into this step's tangent plane,
    /// `advance` the step's tangential displacement v_t dt, `v_t` the tangential
    /// velocity of the contact point, `sd` = delta^{1/2}, `qd` = delta^{1/4} and `f_n`
    /// the normal force. The spring and the damping together are capped at the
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
        sd: f64,
        qd: f64,
        f_n: f64,
    ) -> TangentialStep {
        let trial = carried + advance;
        let k_t = self.stiffness * sd;
        let damping = -(self.damping * qd) * v_t;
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
    fn coefficients_out_of_range_are_named() {
        let m = FrictionModel::with_friction(0.0);
        let e = m.validate().unwrap_err();
        assert_eq!((e.field, e.allowed), ("friction", "(0, 2]"));
        let m = FrictionModel {
            tangential_damping_ratio: -1.0,
            ..FrictionModel::with_friction(0.5)
        };
        assert_eq!(m.validate().unwrap_err().field, "tangential_damping_ratio");
        FrictionModel::with_friction(0.5).validate().unwrap();
    }

    #[test]
    fn sliding_force_sits_on_the_coulomb_limit_and_the_spring_gives_it() {
        let law = TangentialLaw {
            stiffness: 1e6,
            damping: 2.0,
            friction: 0.5,
        };
        let (trial, v_t) = (DVec3::new(1e-3, 0.0, 0.0), DVec3::new(0.3, 0.0, 0.0));
        let s = law.step(trial / 2.0, trial / 2.0, v_t, 0.01, 0.1, 10.0);
        // |F_t| = mu F_n to rounding (a few ulps of 5 N), held by the spring alone.
        assert!((s.force.length() - 5.0).abs() < 1e-12);
        assert!((-s.stiffness * s.spring - s.force).length() < 1e-12);
        assert_eq!(s.dissipative, s.force);
        // Carried 5e-4 with k = 1e4 N/m: 1.25e-3 J; kept 5e-4 (5 N / 1e4 N/m): the
        // same, so the slip released nothing (to rounding of 1e-3 J terms).
        assert!(s.slip_loss.abs() < 1e-15, "{}", s.slip_loss);
        // Sticking: the spring as advanced, plus the damping.
        let stick = law.step(trial * 1e-3, DVec3::ZERO, v_t, 0.01, 0.1, 10.0);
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
