//! Mixed-precision contacts: a normal law whose grain-grain geometry and roots run in
//! f32 on the pair's f64 offset, a setting measured against the reference (positions,
//! velocities and force sums stay f64).
//!
//! The overlap is not taken as 2r - |d| in f32, which would cancel 2r's leading digits
//! (a 1e-5 m overlap of a 1e-2 m diameter would keep 3 of f32's 7); it is the f64
//! difference 4r^2 - |d|^2 over 2r + |d|, where only the denominator is f32's:
//! delta = (4r^2 - d^2) / (2r + d) exactly, so each lane's relative error is a few f32
//! roundings (~1e-7), the inverse distance's too. Grain-wall contacts (a few per grain
//! near the floor) keep the f64 law. The f32 operations are IEEE-rounded, so the bits
//! are the same on every x86-64 CPU (an approximate reciprocal square root, whose bits
//! differ between vendors, would break a resume on another node).

use super::{NormalForce, NormalLaw, Quad};
use serde::{Deserialize, Serialize};

/// The arithmetic of grain-grain contacts, a setting of the impact (the logs and
/// states name it; absent means f64).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Arithmetic {
    /// f64 throughout: the reference's arithmetic.
    #[default]
    F64,
    /// Geometry and roots in f32 ([`Mixed`]).
    Mixed,
}

impl Arithmetic {
    /// Whether this is f64 (what a record leaves unnamed).
    pub fn is_f64(&self) -> bool {
        *self == Arithmetic::F64
    }
}

/// The law `L` with its grain-grain contacts in f32 arithmetic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixed<L>(pub L);

impl<L: NormalLaw> NormalLaw for Mixed<L> {
    type Roots = L::Roots;

    #[inline(always)]
    fn roots(delta: [f64; 4]) -> [L::Roots; 4] {
        L::roots(delta)
    }

    #[inline(always)]
    fn roots_f32(delta: [f32; 4]) -> [L::Roots; 4] {
        L::roots_f32(delta)
    }

    /// The four contacts in f32 (see the module's doc).
    #[inline(always)]
    fn quad(d2: &[f64; 4], two_r: f64) -> Quad<L::Roots> {
        let reach2 = two_r * two_r;
        let mut dist = [0.0f32; 4];
        let mut inv_dist = [0.0; 4];
        let mut delta32 = [0.0f32; 4];
        let mut delta = [0.0; 4];
        for l in 0..4 {
            dist[l] = (d2[l] as f32).sqrt();
        }
        for l in 0..4 {
            inv_dist[l] = (1.0 / dist[l]) as f64;
        }
        for l in 0..4 {
            delta32[l] = ((reach2 - d2[l]) as f32) / (two_r as f32 + dist[l]);
            delta[l] = delta32[l] as f64;
        }
        Quad {
            inv_dist,
            delta,
            roots: L::roots_f32(delta32),
        }
    }

    #[inline(always)]
    fn force_from(&self, delta: f64, roots: L::Roots, v_n: f64) -> NormalForce {
        self.0.force_from(delta, roots, v_n)
    }

    fn tangential_constants(&self, stiffness_ratio: f64, damping_ratio: f64) -> [f64; 2] {
        self.0.tangential_constants(stiffness_ratio, damping_ratio)
    }

    fn elastic_energy(&self, delta: f64) -> f64 {
        self.0.elastic_energy(delta)
    }

    fn elastic_force(&self, delta: f64) -> f64 {
        self.0.elastic_force(delta)
    }

    fn contact_time(&self, v: f64) -> f64 {
        self.0.contact_time(v)
    }

    fn undamped(self) -> Self {
        Mixed(self.0.undamped())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::contact::HertzTsuji;
    use crate::model::Params;
    use glam::DVec3;

    /// Four contacts of 1 cm grains: overlaps from 1e-7 m (a resting contact's is
    /// ~1e-6) to 3e-4 m (a 40 m/s collision's).
    fn offsets() -> [DVec3; 4] {
        let dir = DVec3::new(0.3, -0.5, 0.8).normalize();
        [1e-7, 1e-6, 3e-5, 3e-4].map(|delta| dir * (0.01 - delta))
    }

    #[test]
    fn mixed_contacts_are_within_f32_roundings_of_the_f64_ones() {
        let law = Params::default().grain_grain();
        let d = offsets();
        let d2 = d.map(|d| d.length_squared());
        let exact = HertzTsuji::quad(&d2, 0.01);
        let mixed = Mixed::<HertzTsuji>::quad(&d2, 0.01);
        for l in 0..4 {
            let v = DVec3::new(0.1, 2.0, -1.0);
            let (ce, cm) = (exact.contact(l, d[l], v), mixed.contact(l, d[l], v));
            // A few f32 roundings (2^-24 = 6e-8 each) on the overlap and the normal: the
            // catastrophic cancellation of 2r - |d| in f32 would give ~1e-2 at 1e-7 m.
            assert!((cm.delta - ce.delta).abs() < 4e-7 * ce.delta, "lane {l}");
            assert!((cm.n - ce.n).length() < 4e-7, "lane {l}");
            let fe = law.force_from(ce.delta, exact.roots[l], ce.normal_speed());
            let fm = Mixed(law).force_from(cm.delta, mixed.roots[l], cm.normal_speed());
            // delta^{3/2} compounds the overlap's error 1.5 times, the roots add theirs.
            assert!(
                (fm.total - fe.total).abs() < 1e-6 * fe.total.abs(),
                "lane {l}"
            );
        }
    }

    #[test]
    fn the_f64_quad_is_the_scalar_contact_bit_for_bit() {
        let law = Params::default().grain_grain();
        let d = offsets();
        let quad = HertzTsuji::quad(&d.map(|d| d.length_squared()), 0.01);
        for (l, &d) in d.iter().enumerate() {
            let v = DVec3::new(0.1, 2.0, -1.0);
            let scalar = crate::model::contact::Contact::pair(d, 0.01, v);
            assert_eq!(quad.contact(l, d, v), scalar);
            assert_eq!(
                law.force_from(scalar.delta, quad.roots[l], scalar.normal_speed()),
                law.force(scalar.delta, scalar.normal_speed())
            );
        }
    }
}
