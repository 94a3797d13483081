//! Material and geometry parameters, and the contact sub-models (`contact`).
//!
//! The paper (Sect. 2.2) uses a Hertz elastic force, Eq. (2), plus a Tsuji-form
//! dissipative force, Eq. (4), between grains, and the same law in the plain-wall limit
//! r_j -> infinity at the floor and walls, Eq. (5) ([`contact::HertzTsuji`]).
//! Everything here is pure: no state, no files.

pub mod contact;
pub mod friction;

pub use contact::hertz::{alpha_antypov, alpha_for_restitution, restitution_for_alpha};

/// Smallest restitution coefficient accepted. The damped Hertz law of Eq. (4) cannot
/// give much less: e = 0.002 needs alpha = 2, and from alpha of about 2.1 the grains
/// never separate, so the alpha of a smaller e is not defined (e = 0.01 is alpha = 1.85).
pub const MIN_RESTITUTION: f64 = 0.01;
pub use contact::HertzTsuji;

use crate::store::{CodecError, Decoder, Encoder};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The model's parameters. `Params::default()` is the paper's Table 1 plus the
/// restitution coefficient of Sect. 2.2 and the integration settings we use.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Grain radius r (m) (Table 1: 0.5 cm).
    pub radius: f64,
    /// Grain mass m (kg) (Table 1: 0.1 g).
    pub mass: f64,
    /// Stiffness k_n of Eq. (2) (kg/(m s^2)) (Table 1 calls it Young's modulus: 1e9).
    pub k_n: f64,
    /// Normal restitution coefficient e that fixes alpha of Eq. (4) (Sect. 2.2: 0.9).
    pub restitution: f64,
    /// Gravity g (m/s^2) along -z (Table 1: 10).
    pub gravity: f64,
    /// Side of the square box floor (m) (Table 1: 35 cm).
    pub box_side: f64,
    /// Height of the four side walls (m): the container is a roofless 35 cm cube.
    /// A grain whose centre is above this height feels no side wall.
    pub wall_height: f64,
    /// Integration time step (s). 5e-7 s resolves a 40 m/s grain-grain contact
    /// (2.4e-5 s) in ~49 steps, as LAMMPS's reference runs do.
    pub dt: f64,
    /// Verlet-list skin (m): the list holds pairs closer than 2r + skin.
    pub skin: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            radius: 0.005,
            mass: 1.0e-4,
            k_n: 1.0e9,
            restitution: 0.9,
            gravity: 10.0,
            box_side: 0.35,
            wall_height: 0.35,
            dt: 5.0e-7,
            skin: 1.0e-3,
        }
    }
}

/// A parameter outside its allowed range: names the field, the value and the range.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("parameter `{field}` = {value} is outside its allowed range {allowed}")]
pub struct ParamError {
    pub field: &'static str,
    pub value: f64,
    pub allowed: &'static str,
}

impl Params {
    /// Writes every field, in declaration order, as its exact bits.
    pub fn encode(&self, e: &mut Encoder) {
        for v in [
            self.radius,
            self.mass,
            self.k_n,
            self.restitution,
            self.gravity,
            self.box_side,
            self.wall_height,
            self.dt,
            self.skin,
        ] {
            e.f64(v);
        }
    }

    /// Reads what [`Params::encode`] wrote.
    pub fn decode(d: &mut Decoder) -> Result<Params, CodecError> {
        Ok(Params {
            radius: d.f64()?,
            mass: d.f64()?,
            k_n: d.f64()?,
            restitution: d.f64()?,
            gravity: d.f64()?,
            box_side: d.f64()?,
            wall_height: d.f64()?,
            dt: d.f64()?,
            skin: d.f64()?,
        })
    }

    /// Checks every field's range; the first bad one is reported.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = |field: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ParamError {
                    field,
                    value,
                    allowed: "(0, inf)",
                })
            }
        };
        positive("radius", self.radius)?;
        positive("mass", self.mass)?;
        positive("k_n", self.k_n)?;
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(ParamError {
                field: "gravity",
                value: self.gravity,
                allowed: "[0, inf)",
            });
        }
        positive("dt", self.dt)?;
        positive("skin", self.skin)?;
        positive("wall_height", self.wall_height)?;
        if !(self.restitution >= MIN_RESTITUTION && self.restitution <= 1.0) {
            return Err(ParamError {
                field: "restitution",
                value: self.restitution,
                allowed: "[0.01, 1]",
            });
        }
        if !(self.box_side.is_finite() && self.box_side > 2.0 * self.radius) {
            return Err(ParamError {
                field: "box_side",
                value: self.box_side,
                allowed: "(2 * radius, inf)",
            });
        }
        Ok(())
    }

    /// Grain diameter d = 2r.
    pub fn diameter(&self) -> f64 {
        2.0 * self.radius
    }

    /// alpha of Eq. (4) for this restitution coefficient (see [`alpha_for_restitution`]),
    /// solved once per distinct e and cached (the ODE solve takes milliseconds).
    pub fn alpha(&self) -> f64 {
        static CACHE: std::sync::Mutex<Vec<(u64, f64)>> = std::sync::Mutex::new(Vec::new());
        let key = self.restitution.to_bits();
        let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(&(_, a)) = cache.iter().find(|(k, _)| *k == key) {
            return a;
        }
        let a = alpha_for_restitution(self.restitution);
        cache.push((key, a));
        a
    }

    /// The law between two grains of this material.
    pub fn grain_grain(&self) -> HertzTsuji {
        HertzTsuji::new(self, self.radius, self.mass)
    }

    /// The law between a grain and the floor or a wall: Eq. (5), the r_j -> infinity
    /// limit of Eqs. (2) and (4), so R* = r and m* = m.
    pub fn grain_wall(&self) -> HertzTsuji {
        HertzTsuji::new(self, f64::INFINITY, f64::INFINITY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_round_trip_exactly() {
        let mut e = Encoder::default();
        Params::default().encode(&mut e);
        let mut d = Decoder::new(&e.buf);
        assert_eq!(Params::decode(&mut d).unwrap(), Params::default());
        d.finish().unwrap();
    }

    #[test]
    fn bad_params_are_named() {
        let p = Params {
            radius: -1.0,
            ..Params::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, "radius");
        let p = Params {
            restitution: 1.5,
            ..Params::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("[0.01, 1]"));
        // Below the law's reach: its alpha is not defined (solving it never ended).
        let p = Params {
            restitution: 1e-300,
            ..Params::default()
        };
        assert_eq!(p.validate().unwrap_err().field, "restitution");
    }
}
