//! Material and geometry parameters, and the one normal-contact law of the paper.
//!
//! The paper (Sect. 2.2) uses a Hertz elastic force, Eq. (2), plus a Tsuji-form
//! dissipative force, Eq. (4), between grains, and the same law in the plain-wall limit
//! r_j -> infinity at the floor and walls, Eq. (5). Everything here is pure: no state,
//! no files. [`ContactLaw`] holds the constants of one pairing (grain-grain or
//! grain-wall) so the force kernel does no parameter arithmetic per contact.

pub mod friction;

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
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(ParamError {
                field: "restitution",
                value: self.restitution,
                allowed: "(0, 1]",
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
    pub fn grain_grain(&self) -> ContactLaw {
        ContactLaw::new(self, self.radius, self.mass)
    }

    /// The law between a grain and the floor or a wall: Eq. (5), the r_j -> infinity
    /// limit of Eqs. (2) and (4), so R* = r and m* = m.
    pub fn grain_wall(&self) -> ContactLaw {
        ContactLaw::new(self, f64::INFINITY, f64::INFINITY)
    }
}

/// The normal-contact law for one pairing, with its constants folded:
/// force magnitude along n (positive = repulsive) is
/// `F = K delta^{3/2} - C delta^{1/4} v_n` where v_n = (v_i - v_j).n is the normal
/// relative velocity (positive when separating),
/// K = k_n sqrt(R*) (Eq. 2) and C = alpha sqrt(m* k_n sqrt(R*)) (Eq. 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// Hertz constant K = k_n sqrt(R*) (N/m^1.5).
    pub hertz: f64,
    /// Damping constant C = alpha sqrt(m* K) (N s/m^1.25).
    pub damping: f64,
    /// Reduced radius R* (m).
    pub reduced_radius: f64,
    /// Reduced mass m* (kg).
    pub reduced_mass: f64,
}

/// Reduced value x_i x_j / (x_i + x_j), with the plain-wall limit x_j -> infinity = x_i.
fn reduced(a: f64, b: f64) -> f64 {
    if b.is_infinite() {
        a
    } else {
        a * b / (a + b)
    }
}

impl ContactLaw {
    /// The law between a grain of `params` (radius r, mass m) and a partner of radius
    /// `r_j` and mass `m_j`; `f64::INFINITY` for both is the plain wall of Eq. (5).
    pub fn new(params: &Params, r_j: f64, m_j: f64) -> Self {
        let reduced_radius = reduced(params.radius, r_j);
        let reduced_mass = reduced(params.mass, m_j);
        let hertz = params.k_n * reduced_radius.sqrt();
        ContactLaw {
            hertz,
            damping: params.alpha() * (reduced_mass * hertz).sqrt(),
            reduced_radius,
            reduced_mass,
        }
    }

    /// The same law with the dissipative force of Eq. (4) switched off.
    pub fn undamped(mut self) -> Self {
        self.damping = 0.0;
        self
    }

    /// Force magnitude along the normal for overlap `delta` > 0 and normal relative
    /// velocity `v_n` (positive when separating): Eq. (2) + Eq. (4).
    /// The force kernel in `world` inlines the same expression.
    #[inline(always)]
    pub fn force(&self, delta: f64, v_n: f64) -> f64 {
        let sqrt_delta = delta.sqrt();
        self.hertz * delta * sqrt_delta - self.damping * sqrt_delta.sqrt() * v_n
    }

    /// Elastic energy stored in a contact of overlap delta: the integral of Eq. (2),
    /// (2/5) K delta^{5/2}.
    pub fn elastic_energy(&self, delta: f64) -> f64 {
        0.4 * self.hertz * delta * delta * delta.sqrt()
    }

    /// Maximum overlap of an undamped head-on collision at approach speed v:
    /// (5 m* v^2 / (4 K))^{2/5} (energy balance of Eq. 2).
    pub fn hertz_max_overlap(&self, v: f64) -> f64 {
        (5.0 * self.reduced_mass * v * v / (4.0 * self.hertz)).powf(0.4)
    }

    /// Duration of an undamped head-on Hertz collision at approach speed v:
    /// HERTZ_TIME_FACTOR * max overlap / v.
    pub fn hertz_contact_time(&self, v: f64) -> f64 {
        HERTZ_TIME_FACTOR * self.hertz_max_overlap(v) / v
    }

    /// Static overlap under a compressive load `force`: K delta^{3/2} = F.
    pub fn static_overlap(&self, force: f64) -> f64 {
        (force / self.hertz).powf(2.0 / 3.0)
    }
}

/// t_c v / delta_max for the Hertz law: 2 * int_0^1 dx / sqrt(1 - x^{5/2})
/// = 2 sqrt(pi) Gamma(7/5) / Gamma(9/10).
pub const HERTZ_TIME_FACTOR: f64 = 2.943_275_184_324_706;

/// alpha of Eq. (4) from the closed form of Antypov and Elliott (2011) for the damped
/// Hertz law with m* as in Eq. (4): alpha = sqrt(5) (-ln e) / sqrt(pi^2 + ln^2 e).
/// An approximation (it linearises the delta^{1/4} damping); [`alpha_for_restitution`]
/// refines it by solving the collision ODE.
pub fn alpha_antypov(e: f64) -> f64 {
    let l = e.ln();
    5.0_f64.sqrt() * (-l) / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Restitution coefficient of the damped Hertz law with damping constant alpha, from
/// the dimensionless collision ODE x'' = -x^{3/2} - alpha x^{1/4} x', x(0)=0, x'(0)=1
/// (Eqs. 2 and 4 with delta and t scaled out; the law is scale-free, so e does not
/// depend on speed, masses or radii). Classic RK4 with 40 000 steps per unit time and
/// the exit crossing interpolated: accurate to ~1e-9.
pub fn restitution_for_alpha(alpha: f64) -> f64 {
    let acc = |x: f64, v: f64| {
        if x <= 0.0 {
            0.0
        } else {
            let s = x.sqrt();
            -x * s - alpha * s.sqrt() * v
        }
    };
    let h = 2.5e-5;
    let (mut x, mut v) = (0.0_f64, 1.0_f64);
    loop {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && vn < 0.0 {
            // Exit speed at the crossing: interpolate v linearly in x inside the step.
            let f = x / (x - xn);
            return -(v + f * (vn - v));
        }
        x = xn;
        v = vn;
    }
}

/// alpha of Eq. (4) giving restitution `e`, solved from the collision ODE by a secant
/// iteration started at the Antypov-Elliott closed form. e = 1 gives alpha = 0.
/// For e = 0.9: alpha = 0.07495 (the closed form gives 0.07497).
pub fn alpha_for_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut a0, mut a1) = (alpha_antypov(e), alpha_antypov(e) * 1.01);
    let (mut f0, mut f1) = (restitution_for_alpha(a0) - e, restitution_for_alpha(a1) - e);
    for _ in 0..30 {
        if f1 == f0 || f1.abs() < 1e-12 {
            break;
        }
        let a2 = (a1 - f1 * (a1 - a0) / (f1 - f0)).max(0.5 * a1);
        a0 = a1;
        f0 = f1;
        a1 = a2;
        f1 = restitution_for_alpha(a1) - e;
    }
    a1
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
    fn alpha_reproduces_restitution_and_matches_closed_form() {
        let alpha = alpha_for_restitution(0.9);
        // The ODE solve is accurate to ~1e-9; the secant stops at 1e-12 in e.
        assert!((restitution_for_alpha(alpha) - 0.9).abs() < 1e-8);
        // LAMMPS's peer README quotes 0.07495 (ODE) and 0.07497 (closed form).
        assert!((alpha - 0.07495).abs() < 5e-5, "alpha = {alpha}");
        assert!((alpha_antypov(0.9) - 0.07497).abs() < 5e-5);
    }

    #[test]
    fn wall_is_the_infinite_radius_limit() {
        let p = Params::default();
        let w = p.grain_wall();
        let big = ContactLaw::new(&p, 1e12, 1e12);
        assert!((w.hertz - big.hertz).abs() / w.hertz < 1e-9);
        assert!((w.damping - big.damping).abs() / w.damping < 1e-9);
        assert_eq!(w.reduced_radius, p.radius);
        assert!((p.grain_grain().reduced_mass - p.mass / 2.0).abs() < 1e-18);
    }

    #[test]
    fn scales_match_model_md() {
        // MODEL.md's table: 40 m/s grain-grain, max overlap 3.3e-4 m, contact 2.4e-5 s.
        let gg = Params::default().grain_grain();
        assert!((gg.hertz_max_overlap(40.0) - 3.3e-4).abs() < 0.05e-4);
        assert!((gg.hertz_contact_time(40.0) - 2.4e-5).abs() < 0.05e-5);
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
        assert!(p.validate().unwrap_err().to_string().contains("(0, 1]"));
    }
}
