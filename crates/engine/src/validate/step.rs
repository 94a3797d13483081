//! The refusal of a step too coarse for the fastest contact a scene can make.

use super::{Case, Check};
use crate::model::Params;
use crate::world::{World, MIN_STEPS_PER_CONTACT};
use glam::DVec3;

/// A 40 m/s grain in a scene stepped at 5e-6 s must be refused before it runs.
pub fn step_refusal_cases() -> Vec<Case> {
    let params = Params {
        dt: 5e-6,
        ..Params::default()
    };
    let w = World::new(
        params,
        vec![DVec3::new(0.1, 0.1, 0.1), DVec3::new(0.2, 0.1, 0.1)],
        vec![DVec3::new(40.0, 0.0, 0.0), DVec3::ZERO],
    )
    .expect("valid");
    let (refused, limit) = match w.check_step() {
        Err(e) => {
            let msg = e.to_string();
            let names_all = msg.contains("dt = 5.000e-6") && msg.contains("m/s");
            (names_all, e.limit)
        }
        Ok(()) => (false, f64::NAN),
    };
    let mut c = Case::new(
        "step 5e-6 s refused for a 40 m/s scene (limit found)",
        limit,
        Params::default().grain_grain().hertz_contact_time(40.0) / MIN_STEPS_PER_CONTACT,
        0.2,
        Check::WithinRelative,
        "s; message names step, limit and speed",
    );
    c.pass &= refused;
    vec![c]
}
