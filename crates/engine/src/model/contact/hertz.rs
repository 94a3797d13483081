//! The paper's normal law (Sect. 2.2): a Hertz elastic force, Eq. (2), plus a
//! Tsuji-form dissipative force, Eq. (4), between grains, and the same law in the
//! plain-wall limit r_j -> infinity at the floor and walls, Eq. (5); and alpha of
//! Eq. (4) from the restitution coefficient.

use super::{NormalForce, NormalLaw};
use crate::model::Params;

/// The Hertz + Tsuji law for one pairing, with its constants folded:
/// force magnitude along n (positive = repulsive) is
/// `F = K delta^{3/2} - C delta^{1/4} v_n` where v_n = (v_i - v_j).n is the normal
/// relative velocity (positive when separating),
/// K = k_n sqrt(R*) (Eq. 2) and C = alpha sqrt(m* k_n sqrt(R*)) (Eq. 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzTsuji {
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
pub(crate) fn reduced(a: f64, b: f64) -> f64 {
    if b.is_infinite() {
        a
    } else {
        a * b / (a + b)
    }
}

impl HertzTsuji {
    /// The law between a grain of `params` (radius r, mass m) and a partner of radius
    /// `r_j` and mass `m_j`; `f64::INFINITY` for both is the plain wall of Eq. (5).
    pub fn new(params: &Params, r_j: f64, m_j: f64) -> Self {
        let reduced_radius = reduced(params.radius, r_j);
        let reduced_mass = reduced(params.mass, m_j);
        let hertz = params.k_n * reduced_radius.sqrt();
        HertzTsuji {
            hertz,
            damping: params.alpha() * (reduced_mass * hertz).sqrt(),
            reduced_radius,
            reduced_mass,
        }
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

impl NormalLaw for HertzTsuji {
    /// delta^{1/2} and delta^{1/4}.
    type Roots = [f64; 2];

    #[inline(always)]
    fn roots(delta: [f64; 4]) -> [[f64; 2]; 4] {
        // Lane by lane in plain loops, so that they compile to vector square roots.
        let mut sd = [0.0; 4];
        let mut qd = [0.0; 4];
        for l in 0..4 {
            sd[l] = delta[l].sqrt();
        }
        for l in 0..4 {
            qd[l] = sd[l].sqrt();
        }
        [
            [sd[0], qd[0]],
            [sd[1], qd[1]],
            [sd[2], qd[2]],
            [sd[3], qd[3]],
        ]
    }

    #[inline(always)]
    fn roots_f32(delta: [f32; 4]) -> [[f64; 2]; 4] {
        let mut sd = [0.0f32; 4];
        let mut qd = [0.0f32; 4];
        for l in 0..4 {
            sd[l] = delta[l].sqrt();
        }
        for l in 0..4 {
            qd[l] = sd[l].sqrt();
        }
        [0, 1, 2, 3].map(|l| [sd[l] as f64, qd[l] as f64])
    }

    /// Eq. (2) + Eq. (4) (Eq. 5 at a wall); the scales delta^{1/2} and delta^{1/4}.
    #[inline(always)]
    fn force_from(&self, delta: f64, [sd, qd]: [f64; 2], v_n: f64) -> NormalForce {
        let damping = self.damping * qd * v_n;
        NormalForce {
            total: self.hertz * delta * sd - damping,
            damping,
            scales: [sd, qd],
        }
    }

    /// The Hertz contact stiffness is 3/2 K delta^{1/2}, the damping coefficient
    /// C delta^{1/4}.
    fn tangential_constants(&self, stiffness_ratio: f64, damping_ratio: f64) -> [f64; 2] {
        [
            stiffness_ratio * 1.5 * self.hertz,
            damping_ratio * self.damping,
        ]
    }

    /// The integral of Eq. (2), (2/5) K delta^{5/2}.
    fn elastic_energy(&self, delta: f64) -> f64 {
        0.4 * self.hertz * delta * delta * delta.sqrt()
    }

    fn elastic_force(&self, delta: f64) -> f64 {
        self.hertz * delta * delta.sqrt()
    }

    fn contact_time(&self, v: f64) -> f64 {
        self.hertz_contact_time(v)
    }

    fn undamped(mut self) -> Self {
        self.damping = 0.0;
        self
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
/// A contact that has not ended after [`STICKING_TIME`] never does (an overdamped law:
/// the overlap decays as t^-4) and gives e = 0.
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
    for _ in 0..(STICKING_TIME / h) as u64 {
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
    0.0
}

/// Dimensionless time after which a contact of the collision ODE is taken to stick:
/// the slowest contact that separates (alpha = 2, e = 0.002) ends by 13.
pub const STICKING_TIME: f64 = 50.0;

/// alpha of Eq. (4) giving restitution `e`, solved from the collision ODE by a secant
/// iteration started at the Antypov-Elliott closed form. e = 1 gives alpha = 0.
/// For e = 0.9: alpha = 0.07495, as the closed form gives (0.0749495).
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
    fn alpha_reproduces_restitution_and_matches_closed_form() {
        let alpha = alpha_for_restitution(0.9);
        // The ODE solve is accurate to ~1e-9; the secant stops at 1e-12 in e.
        assert!((restitution_for_alpha(alpha) - 0.9).abs() < 1e-8);
        // At e = 0.9 the ODE's alpha and the closed form sqrt(5) (-ln e) / sqrt(pi^2 +
        // ln^2 e) = 0.0749495 agree to a few 1e-7 (an RK4 solve of the ODE at alpha =
        // 0.07495 gives e = 0.8999994).
        assert!((alpha - 0.07495).abs() < 1e-6, "alpha = {alpha}");
        assert!((alpha_antypov(0.9) - 0.0749495).abs() < 1e-7);
    }

    #[test]
    fn an_overdamped_contact_sticks_instead_of_running_forever() {
        assert_eq!(restitution_for_alpha(3.0), 0.0);
        // Below the smallest e the law gives, the secant ends (on an alpha that sticks).
        assert!(alpha_for_restitution(1e-300).is_finite());
        let e = restitution_for_alpha(alpha_for_restitution(crate::model::MIN_RESTITUTION));
        assert!((e - crate::model::MIN_RESTITUTION).abs() < 1e-8, "{e}");
    }

    #[test]
    fn wall_is_the_infinite_radius_limit() {
        let p = Params::default();
        let w = p.grain_wall();
        let big = HertzTsuji::new(&p, 1e12, 1e12);
        // A partner of radius R = 1e12 m leaves an O(r / R) = 5e-15 relative difference
        // and one of mass 1e12 kg an O(m / M) = 1e-16 one: 1e-9 leaves room for both.
        assert!((w.hertz - big.hertz).abs() / w.hertz < 1e-9);
        assert!((w.damping - big.damping).abs() / w.damping < 1e-9);
        assert_eq!(w.reduced_radius, p.radius);
        // m m / (m + m) against m / 2: an ulp of 5e-5 kg is 6.8e-21.
        assert!((p.grain_grain().reduced_mass - p.mass / 2.0).abs() < 1e-18);
    }

    #[test]
    fn scales_match_the_model_doc() {
        // A 40 m/s grain-grain contact: max overlap 3.3e-4 m, contact 2.4e-5 s.
        let gg = Params::default().grain_grain();
        assert!((gg.hertz_max_overlap(40.0) - 3.3e-4).abs() < 0.05e-4);
        assert!((gg.contact_time(40.0) - 2.4e-5).abs() < 0.05e-5);
    }

    #[test]
    fn force_is_eq_2_plus_eq_4_and_energy_its_integral() {
        let law = Params::default().grain_grain();
        let (delta, v_n) = (1e-4, -3.0);
        let f = law.force(delta, v_n);
        let expect = law.hertz * delta.powf(1.5) - law.damping * delta.powf(0.25) * v_n;
        // powf and the kernel's square roots differ by an ulp or two of ~30 N.
        assert!((f.total - expect).abs() < 1e-12 * expect.abs());
        assert_eq!(f.damping, law.damping * f.scales[1] * v_n);
        // dE/d delta = elastic force, by a central difference (error ~h^2 E''' ~ 1e-9).
        let h = 1e-9;
        let de = (law.elastic_energy(delta + h) - law.elastic_energy(delta - h)) / (2.0 * h);
        assert!((de - law.elastic_force(delta)).abs() < 1e-6 * law.elastic_force(delta));
        assert_eq!(law.undamped().force(delta, v_n).damping, 0.0);
    }
}
