//! The tangential part of the contact law, an option beyond the paper (which neglects
//! grain rotation, Sect. 2.1): a linear-history spring of Mindlin stiffness with viscous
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
//! scaled back onto the limit and xi set to the displacement that gives it
//! (`contact::Mindlin`). Grains rotate as solid spheres, I = 2/5 m r^2.

use super::contact::rolling::{
    ROLLING_DAMPING_RANGE, ROLLING_FRICTION_RANGE, ROLLING_STIFFNESS_RANGE,
};
use super::contact::{Mindlin, NormalLaw, SdsRolling};
use super::{ParamError, Params};
use crate::store::{CodecError, Decoder, Encoder};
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
    /// Rolling resistance ([`SdsRolling`]); absent, grains roll freely, and logs and
    /// states read as before the option.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling: Option<SdsRolling>,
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
            rolling: None,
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
        match &self.rolling {
            Some(r) => validate_rolling(r),
            None => Ok(()),
        }
    }

    /// Writes the coefficients as their exact bits (the rolling law's are written
    /// apart, [`FrictionModel::encode_rolling`], so a state without it keeps its bytes).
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
            rolling: None,
        })
    }

    /// Writes the rolling law's coefficients, when on.
    pub fn encode_rolling(&self, e: &mut Encoder) {
        if let Some(r) = &self.rolling {
            for x in [r.friction, r.stiffness, r.damping] {
                e.f64(x);
            }
        }
    }

    /// Reads what [`FrictionModel::encode_rolling`] wrote into `self.rolling`.
    pub fn decode_rolling(&mut self, d: &mut Decoder) -> Result<(), CodecError> {
        self.rolling = Some(SdsRolling {
            friction: d.f64()?,
            stiffness: d.f64()?,
            damping: d.f64()?,
        });
        Ok(())
    }

    /// The tangential law that goes with the normal law `normal` of one pairing: its
    /// stiffness and damping the normal law's times kappa and x_t.
    pub fn law(&self, normal: &impl NormalLaw) -> Mindlin {
        let [stiffness, damping] = normal.tangential_constants(
            self.tangential_stiffness_ratio,
            self.tangential_damping_ratio,
        );
        Mindlin {
            stiffness,
            damping,
            friction: self.friction,
        }
    }
}

/// Checks the rolling law's coefficients against their ranges.
fn validate_rolling(r: &SdsRolling) -> Result<(), ParamError> {
    let checks = [
        (
            "rolling_friction",
            r.friction,
            ROLLING_FRICTION_RANGE,
            false,
            "(0, 1]",
        ),
        (
            "rolling_stiffness",
            r.stiffness,
            ROLLING_STIFFNESS_RANGE,
            false,
            "(0, 1e6] N/m",
        ),
        (
            "rolling_damping",
            r.damping,
            ROLLING_DAMPING_RANGE,
            true,
            "[0, 10] N s/m",
        ),
    ];
    for (field, value, (lo, hi), closed_lo, allowed) in checks {
        let above = if closed_lo { value >= lo } else { value > lo };
        if !(above && value <= hi) {
            return Err(ParamError {
                field,
                value,
                allowed,
            });
        }
    }
    Ok(())
}

/// The moment of inertia of a solid sphere of the grains of `params`: 2/5 m r^2.
pub fn moment_of_inertia(params: &Params) -> f64 {
    0.4 * params.mass * params.radius * params.radius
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
        let rolling = |friction, stiffness, damping| FrictionModel {
            rolling: Some(SdsRolling {
                friction,
                stiffness,
                damping,
            }),
            ..FrictionModel::with_friction(0.5)
        };
        rolling(0.1, 1e4, 0.0).validate().unwrap();
        let field = |m: FrictionModel| m.validate().unwrap_err().field;
        assert_eq!(field(rolling(0.0, 1e4, 0.1)), "rolling_friction");
        assert_eq!(field(rolling(0.1, 2e6, 0.1)), "rolling_stiffness");
        assert_eq!(field(rolling(0.1, 1e4, f64::NAN)), "rolling_damping");
    }
}
