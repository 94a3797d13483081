//! The paper's numbers the figures draw as reference marks. RP bed unless the name says
//! FCC. The claims file (`tools/claims.toml`, [`crate::report::claims`]) is where the
//! report's verdicts take them from; a unit test holds these constants to it.

/// Fig. 2: e_R = A - B sin(theta_I) at V_I = 25 m/s, RP bed (paper, Eq. 7).
pub const RESTITUTION_A: f64 = 0.86;
pub const RESTITUTION_B: f64 = 0.60;
/// The speed of the paper's e_R fit (m/s).
pub const RESTITUTION_FIT_SPEED_M_S: f64 = 25.0;

/// Fig. 3: (n0, zeta) of the ejection-number law (paper, Eq. 8).
pub const EJECTION_N0_RP: f64 = 43.0;
pub const EJECTION_ZETA_RP: f64 = 26.0;
pub const EJECTION_N0_FCC: f64 = 18.0;
pub const EJECTION_ZETA_FCC: f64 = 28.0;

/// Fig. 4 and 5: RP mean ejection angle and peak of P(theta_E) near 60 degrees; FCC's
/// peak above 80 degrees.
pub const THETA_E_RP_DEG: f64 = 60.0;
pub const THETA_E_PEAK_FCC_MIN_DEG: f64 = 80.0;

/// Fig. 10a: E_E = r E_b.
pub const ENERGY_RATIO_R: f64 = 0.12;

/// Fig. 10b, c: G1 holds more than this share of the ejected kinetic energy.
pub const G1_ENERGY_SHARE_MIN: f64 = 0.8;

/// (n0, zeta) for a bed kind.
pub fn ejection_law(kind: &str) -> Option<(f64, f64)> {
    match kind {
        "rp" => Some((EJECTION_N0_RP, EJECTION_ZETA_RP)),
        "fcc" => Some((EJECTION_N0_FCC, EJECTION_ZETA_FCC)),
        _ => None,
    }
}
