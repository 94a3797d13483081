//! The Hooke normal law (`model::contact::hooke`) against its analytic answers: a
//! contact is a damped harmonic oscillator, so a head-on collision lasts pi / omega_d
//! and returns e times the approach speed whatever the speed.

use super::{Case, Check, HeadOn, Partner};
use crate::model::contact::{Hooke, NormalModel};
use crate::model::Params;

/// The spring constant of the cases (N/m): a 40 m/s grain-grain contact then overlaps
/// 2.8e-4 m and lasts 2.2e-5 s, the scales of the paper's Hertz law at that speed.
pub const STIFFNESS: f64 = 1e6;

/// Steps per damped contact the cases run at.
pub const STEPS_PER_CONTACT: f64 = 200.0;

/// Restitution and contact time at 0.1 to 40 m/s against both partners.
pub fn cases() -> Vec<Case> {
    let p = Params::default();
    let normal = NormalModel::Hooke {
        stiffness: STIFFNESS,
    };
    let mut out = Vec::new();
    for (partner, m_j) in [(Partner::Grain, p.mass), (Partner::Wall, f64::INFINITY)] {
        let law = Hooke::new(&p, STIFFNESS, m_j);
        let t_c = law.damped_contact_time();
        let dt = t_c / STEPS_PER_CONTACT;
        let mut e_range = (f64::INFINITY, f64::NEG_INFINITY);
        for v in [0.1, 1.0, 10.0, 40.0] {
            let label = format!("Hooke {} {v} m/s", partner.label());
            let c = HeadOn {
                normal,
                ..HeadOn::new(partner, v, dt)
            }
            .run();
            e_range = (e_range.0.min(c.restitution), e_range.1.max(c.restitution));
            // The dashpot's force jumps by c v at the contact's start and end, inside a
            // step: an error of at most zeta omega_0 dt = 0.034 pi / 200 ~ 5e-4 in e
            // (measured 1.3e-5 on 2026-12-24: the two jumps' errors nearly cancel).
            out.push(Case::new(
                format!("restitution {label}"),
                c.restitution,
                p.restitution,
                1e-3,
                Check::Within,
                "e set exactly from exp(-pi zeta / sqrt(1 - zeta^2))",
            ));
            // Crossings interpolated linearly inside a step of t_c / 200: 1e-3 of t_c.
            out.push(Case::new(
                format!("contact time {label}"),
                c.contact_time,
                t_c,
                1e-3,
                Check::WithinRelative,
                "s, pi / omega_d",
            ));
        }
        // The law is linear and the start's phase inside a step the same at every
        // speed (the gap scales with v), so e is the same to rounding.
        out.push(Case::new(
            format!(
                "restitution spread over 0.1-40 m/s, Hooke {}",
                partner.label()
            ),
            e_range.1 - e_range.0,
            0.0,
            1e-9,
            Check::Within,
            "e independent of speed",
        ));
    }
    out
}
