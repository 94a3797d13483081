//! The contact model as small sub-models, each pure and unit-tested, whose functions
//! are the ones the force kernel calls (one copy of each formula):
//!
//! | sub-model   | type                                 | what it gives                       |
//! |-------------|--------------------------------------|-------------------------------------|
//! | geometry    | [`Contact`]                          | normal, overlap, relative velocity, computed once per contact |
//! | normal      | [`NormalLaw`]: [`HertzTsuji`], [`Hooke`] | the normal force and its dissipative part |
//! | tangential  | [`Tangential`]: [`NoTangential`], [`Mindlin`] | the tangential force and its history |
//! | arithmetic  | [`Quad`]; [`Mixed`]                  | four contacts' roots at once; in f32 as a setting |
//! | rolling     | [`SdsRolling`] (an option of the tangential law) | the rolling torque and its history |
//!
//! A normal law is chosen per world by [`NormalModel`] (the paper's Hertz + Tsuji law
//! is the default); the force pass is generic over the laws and compiled once per
//! combination, so the paper's instance carries no branch for the others. A new
//! normal law is its own file plus its registration here: a [`NormalModel`] variant,
//! its [`Laws`] variant and its arm of [`with_laws`](crate::with_laws). Rolling
//! resistance rides with the frictional model (`FrictionModel::rolling`), its pass a
//! zero-sized no-rolling one when off, so a frictional world without it runs the
//! frictional loop alone.

pub mod hertz;
pub mod hooke;
pub mod mindlin;
pub mod mixed;
pub mod rolling;

pub use hertz::HertzTsuji;
pub use hooke::Hooke;
pub use mindlin::Mindlin;
pub use mixed::{Arithmetic, Mixed};
pub use rolling::SdsRolling;

use super::{ParamError, Params};
use crate::store::{CodecError, Decoder, Encoder};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// One contact as grain i sees it, computed once and handed to every sub-model:
/// the unit normal from the partner to i, the overlap and the relative velocity of
/// the centres v_i - v_j (a wall's velocity is zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub n: DVec3,
    pub delta: f64,
    pub v: DVec3,
}

impl Contact {
    /// Two spheres of diameter `two_r` whose centres are `d` = x_i - x_j apart (closer
    /// than `two_r`), with relative velocity `v` = v_i - v_j.
    #[inline(always)]
    pub fn pair(d: DVec3, two_r: f64, v: DVec3) -> Contact {
        let dist = d.length();
        // One division, not three (DVec3 / f64 divides each component).
        let n = d * (1.0 / dist);
        Contact {
            n,
            delta: two_r - dist,
            v,
        }
    }

    /// A grain moving at `v` overlapping a plane by `delta`, the plane's normal `n`
    /// pointing into the grain.
    #[inline(always)]
    pub fn wall(n: DVec3, delta: f64, v: DVec3) -> Contact {
        Contact { n, delta, v }
    }

    /// The normal relative velocity (positive when separating).
    #[inline(always)]
    pub fn normal_speed(&self) -> f64 {
        self.v.dot(self.n)
    }
}

/// The geometry of four grain-grain contacts taken together, and their normal law's
/// roots: per lane the inverse centre distance and the overlap. Lanes past the last
/// contact hold whatever the caller passed in; they are computed and never read.
#[derive(Clone, Copy, Debug)]
pub struct Quad<R> {
    pub inv_dist: [f64; 4],
    pub delta: [f64; 4],
    pub roots: [R; 4],
}

impl<R: Copy> Quad<R> {
    /// [`Contact::pair`] for four contacts, lane by lane in plain loops over fixed
    /// arrays so that they compile to vector square roots and divisions (the pass's
    /// costliest arithmetic, a dependent chain when taken one contact at a time); each
    /// lane is the same IEEE operation as the scalar code: bit for bit.
    #[inline(always)]
    pub fn f64<N: NormalLaw<Roots = R>>(d2: &[f64; 4], two_r: f64) -> Quad<R> {
        let mut dist = [0.0; 4];
        let mut inv_dist = [0.0; 4];
        let mut delta = [0.0; 4];
        for l in 0..4 {
            dist[l] = d2[l].sqrt();
        }
        for l in 0..4 {
            inv_dist[l] = 1.0 / dist[l];
        }
        for l in 0..4 {
            delta[l] = two_r - dist[l];
        }
        Quad {
            inv_dist,
            delta,
            roots: N::roots(delta),
        }
    }

    /// Lane `l` as a [`Contact`] of centre offset `d` (x_i - x_j, whose squared length
    /// was the lane's `d2`) and relative velocity `v`.
    #[inline(always)]
    pub fn contact(&self, l: usize, d: DVec3, v: DVec3) -> Contact {
        Contact {
            n: d * self.inv_dist[l],
            delta: self.delta[l],
            v,
        }
    }
}

/// What a normal law gives for one contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalForce {
    /// The force on i along n, elastic and dissipative (positive = repulsive).
    pub total: f64,
    /// The dissipative part, subtracted in `total`: the damping force along -n.
    pub damping: f64,
    /// The factors the law's tangential companion scales by at this overlap: the
    /// normal contact stiffness dF/d delta and the damping coefficient, each over its
    /// constant (see [`NormalLaw::tangential_constants`]).
    pub scales: [f64; 2],
}

/// A normal contact law for one pairing (grain-grain or grain-wall), its constants
/// folded so the kernel does no parameter arithmetic per contact.
pub trait NormalLaw: Copy + Send + Sync + PartialEq + std::fmt::Debug + 'static {
    /// What the law computes from the overlap alone (the paper's law: delta^{1/2} and
    /// delta^{1/4}), kept apart from the rest of the force so that the kernel takes it
    /// for four contacts at once ([`Quad`]).
    type Roots: Copy + Default;

    /// The roots of four overlaps, lane by lane (they compile to vector roots, each
    /// lane bit for bit the scalar root).
    fn roots(delta: [f64; 4]) -> [Self::Roots; 4];

    /// The roots of four overlaps taken in f32 (the [`Mixed`] arithmetic).
    fn roots_f32(delta: [f32; 4]) -> [Self::Roots; 4];

    /// The geometry and roots of four grain-grain contacts whose squared centre
    /// distances are `d2`, for spheres of diameter `two_r`: [`Quad::f64`] (the
    /// [`Contact::pair`] arithmetic); [`Mixed`] takes it in f32.
    #[inline(always)]
    fn quad(d2: &[f64; 4], two_r: f64) -> Quad<Self::Roots> {
        Quad::f64::<Self>(d2, two_r)
    }

    /// The force for overlap `delta` > 0, its [`Self::roots`], and normal relative
    /// velocity `v_n` (positive when separating).
    fn force_from(&self, delta: f64, roots: Self::Roots, v_n: f64) -> NormalForce;

    /// The force for overlap `delta` > 0 and normal relative velocity `v_n`
    /// (positive when separating).
    #[inline(always)]
    fn force(&self, delta: f64, v_n: f64) -> NormalForce {
        self.force_from(delta, Self::roots([delta; 4])[0], v_n)
    }

    /// The constants of a tangential law whose stiffness and damping coefficient are
    /// `stiffness_ratio` and `damping_ratio` times this law's normal contact stiffness
    /// dF/d delta and damping coefficient; a contact multiplies them by its
    /// [`NormalForce::scales`].
    fn tangential_constants(&self, stiffness_ratio: f64, damping_ratio: f64) -> [f64; 2];

    /// The elastic energy stored at overlap `delta` (J).
    fn elastic_energy(&self, delta: f64) -> f64;

    /// The elastic force at overlap `delta` (N), the damping left out.
    fn elastic_force(&self, delta: f64) -> f64;

    /// The duration of a head-on collision at approach speed `v`, without damping (s):
    /// what the step limit divides.
    fn contact_time(&self, v: f64) -> f64;

    /// The same law with its dissipative force switched off.
    fn undamped(self) -> Self;
}

/// The normal law a world runs, as a job's `[model]` section names it (`normal`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case", deny_unknown_fields)]
pub enum NormalModel {
    /// The paper's Hertz elastic force with Tsuji's damping, Eqs. (2), (4), (5), of
    /// the parameters' k_n and restitution.
    #[default]
    HertzTsuji,
    /// The linear spring-dashpot ([`Hooke`]) of spring constant `stiffness` (N/m), its
    /// damping from the parameters' restitution.
    Hooke { stiffness: f64 },
}

/// Spring constants allowed for the Hooke law (N/m): [1, 1e9].
pub const HOOKE_STIFFNESS_RANGE: (f64, f64) = (1.0, 1e9);

impl NormalModel {
    /// The name a log or a state file gives the law.
    pub fn name(&self) -> &'static str {
        match self {
            NormalModel::HertzTsuji => "hertz-tsuji",
            NormalModel::Hooke { .. } => "hooke",
        }
    }

    /// Checks the law's coefficients.
    pub fn validate(&self) -> Result<(), ParamError> {
        match *self {
            NormalModel::HertzTsuji => Ok(()),
            NormalModel::Hooke { stiffness } => {
                let (lo, hi) = HOOKE_STIFFNESS_RANGE;
                if stiffness >= lo && stiffness <= hi {
                    Ok(())
                } else {
                    Err(ParamError {
                        field: "normal_stiffness",
                        value: stiffness,
                        allowed: "[1, 1e9]",
                    })
                }
            }
        }
    }

    /// The laws of both pairings for `params`.
    pub fn laws(&self, params: &Params) -> Laws {
        match *self {
            NormalModel::HertzTsuji => Laws::HertzTsuji(params.grain_grain(), params.grain_wall()),
            NormalModel::Hooke { stiffness } => Laws::Hooke(
                Hooke::new(params, stiffness, params.mass),
                Hooke::new(params, stiffness, f64::INFINITY),
            ),
        }
    }

    /// Writes the law (a tag and its coefficients' exact bits).
    pub fn encode(&self, e: &mut Encoder) {
        match *self {
            NormalModel::HertzTsuji => e.u32(0),
            NormalModel::Hooke { stiffness } => {
                e.u32(1);
                e.f64(stiffness);
            }
        }
    }

    /// Reads what [`NormalModel::encode`] wrote; `None` for a tag no law has.
    pub fn decode(d: &mut Decoder) -> Result<Option<NormalModel>, CodecError> {
        Ok(match d.u32()? {
            0 => Some(NormalModel::HertzTsuji),
            1 => Some(NormalModel::Hooke {
                stiffness: d.f64()?,
            }),
            _ => None,
        })
    }

    /// Whether this is the paper's law (what a job, a log or a state leaves unnamed).
    pub fn is_paper(&self) -> bool {
        *self == NormalModel::HertzTsuji
    }
}

/// The normal laws of a world's two pairings (grain-grain, grain-wall), of one kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Laws {
    HertzTsuji(HertzTsuji, HertzTsuji),
    Hooke(Hooke, Hooke),
}

impl Laws {
    /// Both laws with their dissipative force switched off.
    pub fn undamped(self) -> Laws {
        crate::with_laws!(self, |gg, gw| (gg.undamped(), gw.undamped()).into())
    }

    /// The duration of an undamped head-on grain-grain collision at approach speed `v`.
    pub fn contact_time(&self, v: f64) -> f64 {
        crate::with_laws!(self, |gg, _gw| gg.contact_time(v))
    }
}

impl From<(HertzTsuji, HertzTsuji)> for Laws {
    fn from((gg, gw): (HertzTsuji, HertzTsuji)) -> Laws {
        Laws::HertzTsuji(gg, gw)
    }
}

impl From<(Hooke, Hooke)> for Laws {
    fn from((gg, gw): (Hooke, Hooke)) -> Laws {
        Laws::Hooke(gg, gw)
    }
}

/// `$body` with `$gg` and `$gw` bound to the grain-grain and grain-wall laws of
/// `$laws` (a [`Laws`]), compiled once per kind of law: the one dispatch from a world's
/// choice of law to the code generic over [`NormalLaw`].
#[macro_export]
macro_rules! with_laws {
    ($laws:expr, |$gg:ident, $gw:ident| $body:expr) => {
        match $laws {
            $crate::model::contact::Laws::HertzTsuji($gg, $gw) => $body,
            $crate::model::contact::Laws::Hooke($gg, $gw) => $body,
        }
    };
}

/// As [`with_laws!`](crate::with_laws), with the laws in the [`Arithmetic`] `$arith`
/// names (each wrapped in [`Mixed`] for the mixed one): the dispatch of the force pass,
/// compiled once per kind of law and arithmetic.
#[macro_export]
macro_rules! with_kernel_laws {
    ($laws:expr, $arith:expr, |$gg:ident, $gw:ident| $body:expr) => {
        $crate::with_laws!($laws, |gg, gw| match $arith {
            $crate::model::contact::Arithmetic::F64 => {
                let ($gg, $gw) = (gg, gw);
                $body
            }
            $crate::model::contact::Arithmetic::Mixed => {
                let ($gg, $gw) = (
                    $crate::model::contact::Mixed(gg),
                    $crate::model::contact::Mixed(gw),
                );
                $body
            }
        })
    };
}

/// The tangential law of a contact: none (the paper, which neglects grain rotation,
/// Sect. 2) or a history spring ([`Mindlin`]). The history a law needs (a spring per
/// contact) is kept by the world's state of that law, keyed by grain id.
pub trait Tangential: Copy + Send + Sync + 'static {
    /// Whether the law exerts a torque, so that grains carry spins.
    const ROTATES: bool;
}

/// No tangential force: the paper's model. Zero-sized, so the force pass compiled
/// for it is the frictionless loop alone.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoTangential;

impl Tangential for NoTangential {
    const ROTATES: bool = false;
}

impl Tangential for Mindlin {
    const ROTATES: bool = true;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_geometry_points_from_the_partner() {
        let c = Contact::pair(
            DVec3::new(0.0, 0.0, 0.009),
            0.01,
            DVec3::new(0.0, 0.0, -2.0),
        );
        assert_eq!(c.n, DVec3::Z);
        // 0.01 - 0.009 in floating point: within an ulp of 1e-3.
        assert!((c.delta - 1e-3).abs() < 1e-15);
        assert_eq!(c.normal_speed(), -2.0);
    }
}
