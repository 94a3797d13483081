//! Mixed-precision contacts (`model::contact::Mixed`) against the f64 arithmetic on
//! the scenes where the answer is known: head-on collisions (restitution, and energy
//! kept without damping) and the 40 m/s impact's energy budget. Each f32 operation
//! rounds to 2^-24 relative, so a contact's force is off by ~1e-7 of itself; over a
//! collision of 100-200 steps those errors add up to well under 1e-6 in e (measured
//! at most 5.3e-8 in e and in the energy ratio on 2026-12-24).

use super::{energy_budget, Case, Check, HeadOn, Partner, Size, Stepping};
use crate::model::contact::Arithmetic;
use crate::model::Params;

/// The cases: per speed, e and the undamped energy ratio of a grain-grain collision
/// against f64's; the impact's energy budget against the bound f64 is held to.
pub fn cases(size: Size) -> Vec<Case> {
    let p = Params::default();
    let mut out = Vec::new();
    for v in [0.1, 1.0, 10.0, 40.0] {
        let run = |arithmetic, damped| {
            let stepping = Stepping {
                arithmetic,
                ..Stepping::default()
            };
            HeadOn {
                damped,
                stepping,
                ..HeadOn::new(Partner::Grain, v, p.dt)
            }
            .run()
        };
        let (e64, e32) = (run(Arithmetic::F64, true), run(Arithmetic::Mixed, true));
        out.push(Case::new(
            format!("mixed contacts: restitution grain-grain {v} m/s, minus f64's"),
            e32.restitution - e64.restitution,
            0.0,
            1e-6,
            Check::Within,
            format!("f64's e = {:.6}", e64.restitution),
        ));
        let (k64, k32) = (run(Arithmetic::F64, false), run(Arithmetic::Mixed, false));
        out.push(Case::new(
            format!("mixed contacts: undamped KE after / before, grain-grain {v} m/s, minus f64's"),
            k32.energy_ratio - k64.energy_ratio,
            0.0,
            1e-6,
            Check::Within,
            format!("f64's ratio = {:.6}", k64.energy_ratio),
        ));
    }
    // The budget of `energy_cases` at the default step, mixed: held to the same 1e-3
    // as f64 (whose drift is velocity Verlet's O(dt^2) inside damped contacts, far
    // above f32's roundings).
    let mixed = Stepping {
        arithmetic: Arithmetic::Mixed,
        ..Stepping::default()
    };
    let (worst, e0) = energy_budget(size, p.dt, mixed);
    out.push(Case::new(
        format!(
            "mixed contacts: energy budget, 40 m/s impact on a small bed, dt {:.2e}",
            p.dt
        ),
        worst,
        0.0,
        1e-3,
        Check::AtMost,
        format!("E0 = {e0:.4e} J; f64's is the energy budget case at this step"),
    ));
    out
}
