//! Multirate stepping (`world::multirate`, three classes above the base, 40 steps per
//! contact) on the hard cases: the head-on restitution of both pairings and the 40 m/s
//! impact's energy budget, held to the bounds the single-rate step is held to. At the
//! default step a slow head-on collision (0.1 and 1 m/s) runs in class 1, its contact
//! taken every 2 steps, so the restitution case checks the weighted impulses; the
//! impact's bed rests at its static overlaps in the slower classes while the strike
//! runs in class 0 (on the quick bed a third of the grain-steps skip their gather), so
//! the budget checks the pairs across classes. Measured on 2026-12-24 (quick size):
//! e within 5.6e-4 of 0.9 in every case, the budget 6.9e-4 of E0 (single-rate's is
//! 2.5e-4 at this step).

use super::{energy_budget, Case, Check, HeadOn, Partner, Size, Stepping};
use crate::model::contact::Arithmetic;
use crate::model::Params;
use crate::world::Multirate;

/// The multirate settings of these cases.
pub const CASE_RATES: Multirate = Multirate {
    levels: 3,
    steps_per_contact: 40.0,
};

/// The cases' stepping: f64 contacts, [`CASE_RATES`].
const RATES: Stepping = Stepping {
    arithmetic: Arithmetic::F64,
    multirate: Some(CASE_RATES),
};

/// The cases: restitution per pairing and speed within the 0.002 of the single-rate
/// case, and the impact's energy budget within its 1e-3 of E0.
pub fn cases(size: Size) -> Vec<Case> {
    let p = Params::default();
    let mut out = Vec::new();
    for partner in [Partner::Grain, Partner::Wall] {
        for v in [0.1, 1.0, 10.0, 40.0] {
            let c = HeadOn {
                stepping: RATES,
                ..HeadOn::new(partner, v, p.dt)
            }
            .run();
            out.push(Case::new(
                format!("multirate: restitution {} {v} m/s", partner.label()),
                c.restitution,
                p.restitution,
                0.002,
                Check::Within,
                "e at the default step, 3 levels",
            ));
        }
    }
    let (worst, e0) = energy_budget(size, p.dt, RATES);
    out.push(Case::new(
        format!(
            "multirate: energy budget, 40 m/s impact on a small bed, dt {:.2e}",
            p.dt
        ),
        worst,
        0.0,
        1e-3,
        Check::AtMost,
        format!("E0 = {e0:.4e} J, taken at synchronisation points; single-rate's is the energy budget case"),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_multirate_cases_pass_at_the_quick_size() {
        let cases = cases(Size::Quick);
        assert!(!cases.is_empty());
        for c in &cases {
            assert!(c.pass, "{c:?}");
        }
    }
}
