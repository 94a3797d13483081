//! Hard-case physics checks of the engine against analytic Hertz results.
//!
//! `splash validate` runs [`run_all`] at full size; `cargo test` runs the same cases at
//! [`Size::Quick`]. Each case reports measured, expected, tolerance and pass.
//!
//! The cases, each family in a file of its own: head-on collisions and the step
//! convergence (`head_on`), a grazing grain (`grazing`), a resting column (`column`),
//! an impact's energy budget (`energy`), the refusal of a coarse step (`step`), friction
//! and rolling resistance (`friction`, `rolling`), the linear spring (`hooke`), mixed
//! precision (`mixed`) and multirate stepping (`multirate`).

mod column;
mod energy;
pub mod friction;
mod grazing;
mod head_on;
pub mod hooke;
pub mod mixed;
pub mod multirate;
pub mod rolling;
mod step;

pub use column::{column_cases, resting_column};
pub use energy::{energy_budget, energy_cases};
pub use grazing::{grazing, grazing_cases};
pub use head_on::{
    convergence_cases, head_on_cases, Collision, HeadOn, Partner, ENERGY_STEPS_PER_CONTACT,
};
pub use step::step_refusal_cases;

use crate::model::contact::Arithmetic;
use crate::world::{Multirate, World};
use serde::Serialize;

/// How a case's world takes its steps: the grain-grain contacts' arithmetic and the
/// multirate classes. The default is the paper's engine (f64, one rate).
#[derive(Clone, Copy, Debug, Default)]
pub struct Stepping {
    pub arithmetic: Arithmetic,
    pub multirate: Option<Multirate>,
}

impl Stepping {
    /// Sets `w` to step this way.
    fn apply(&self, w: &mut World) {
        w.set_contact_arithmetic(self.arithmetic);
        w.set_multirate(self.multirate)
            .expect("valid multirate settings, frictionless");
    }
}

/// How a case compares its measurement with the expected value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// |measured - expected| <= tolerance.
    Within,
    /// |measured - expected| <= tolerance * |expected|.
    WithinRelative,
    /// measured <= expected + tolerance.
    AtMost,
    /// measured >= expected - tolerance.
    AtLeast,
}

/// One validated case.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    pub name: String,
    pub measured: f64,
    pub expected: f64,
    pub tolerance: f64,
    pub check: Check,
    pub pass: bool,
    /// Unit or remark, for the table.
    pub note: String,
}

impl Case {
    pub fn new(
        name: impl Into<String>,
        measured: f64,
        expected: f64,
        tolerance: f64,
        check: Check,
        note: impl Into<String>,
    ) -> Case {
        let pass = measured.is_finite()
            && match check {
                Check::Within => (measured - expected).abs() <= tolerance,
                Check::WithinRelative => (measured - expected).abs() <= tolerance * expected.abs(),
                Check::AtMost => measured <= expected + tolerance,
                Check::AtLeast => measured >= expected - tolerance,
            };
        Case {
            name: name.into(),
            measured,
            expected,
            tolerance,
            check,
            pass,
            note: note.into(),
        }
    }
}

/// Problem sizes: `Full` for `splash validate`, `Quick` for `cargo test`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    Quick,
    Full,
}

/// Every case at the given size.
pub fn run_all(size: Size) -> Vec<Case> {
    let mut cases = head_on_cases();
    cases.extend(convergence_cases());
    cases.extend(grazing_cases());
    cases.extend(column_cases(size));
    cases.extend(energy_cases(size));
    cases.extend(step_refusal_cases());
    cases.extend(friction::cases(size));
    cases.extend(hooke::cases());
    cases.extend(mixed::cases(size));
    cases.extend(multirate::cases(size));
    cases.extend(rolling::cases(size));
    cases
}

/// The human table.
pub fn table(cases: &[Case]) -> String {
    let mut s = format!(
        "{:<78} {:>13} {:>13} {:>10} {:>5}\n",
        "case", "measured", "expected", "tolerance", "pass"
    );
    for c in cases {
        let tol = match c.check {
            Check::Within => format!("±{:.1e}", c.tolerance),
            Check::WithinRelative => format!("±{:.1}%", 100.0 * c.tolerance),
            Check::AtMost => format!("<= +{:.0e}", c.tolerance),
            Check::AtLeast => format!(">= -{:.0e}", c.tolerance),
        };
        s += &format!(
            "{:<78} {:>13.6e} {:>13.6e} {:>10} {:>5}\n",
            c.name,
            c.measured,
            c.expected,
            tol,
            if c.pass { "ok" } else { "FAIL" }
        );
    }
    s
}
