//! The allowed range of every bounded value a job file (or a command-line flag that
//! sets the same setting) takes, and the one check that refuses a value outside it.
//!
//! A refusal is an [`OutOfRange`] naming the field, the value as a user wrote it and the
//! allowed range with its unit: ``field `speeds_m_s[0]` = 150 is outside the allowed
//! range (0, 100] m/s``. The job validator adds the file in front; a command line can
//! name its flag as the field.
//!
//! ```
//! use splash::job::ranges::SPEED_M_S;
//! assert!(SPEED_M_S.check("speeds_m_s[0]", 25.0).is_ok());
//! let e = SPEED_M_S.check("speeds_m_s[0]", 150.0).unwrap_err();
//! assert_eq!(
//!     e.to_string(),
//!     "field `speeds_m_s[0]` = 150 is outside the allowed range (0, 100] m/s"
//! );
//! ```

use crate::model::contact::rolling;
use crate::model::friction;

/// One end of an interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum End {
    /// The end itself is outside.
    Open(f64),
    /// The end itself is inside.
    Closed(f64),
}

/// An interval of floats with its unit (empty for a plain number).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: End,
    pub hi: End,
    pub unit: &'static str,
}

/// An inclusive interval of integers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IntRange {
    pub lo: u64,
    pub hi: u64,
}

/// A value outside its allowed range: the field (a dotted job field or a flag), the
/// value as written, and the range with its unit and, where one helps, its reason.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("field `{field}` = {value} is outside the allowed range {allowed}")]
pub struct OutOfRange {
    pub field: String,
    pub value: String,
    pub allowed: String,
}

/// Incident speed V_I (`speeds_m_s`, `--speed`).
pub const SPEED_M_S: Range = Range::new(End::Open(0.0), End::Closed(100.0), "m/s");
/// Incident angle theta_I above the horizontal (`angles_deg`, `--angle`).
pub const ANGLE_DEG: Range = Range::new(End::Open(0.0), End::Closed(90.0), "deg");
/// Wall seconds between checkpoints (`checkpoint_every_s`).
pub const CHECKPOINT_EVERY_S: Range = Range::new(End::Open(0.0), End::Closed(86_400.0), "s");
/// Simulated-time cap of one impact (`impact.max_time_s`).
pub const MAX_TIME_S: Range = Range::new(End::Open(0.0), End::Closed(10.0), "s");
/// Kinetic-energy fraction of E_I below which an impact may stop
/// (`impact.ke_stop_fraction`).
pub const KE_STOP_FRACTION: Range = Range::new(End::Open(0.0), End::Open(1.0), "");
/// Steps per contact of the fastest live approach, the adaptive step's resolution
/// (`impact.steps_per_contact`, `--steps-per-contact`).
pub const STEPS_PER_CONTACT: Range = Range::new(End::Closed(10.0), End::Closed(1000.0), "");
/// Sleep speed of the active set (`impact.sleep_speed_m_s`, `--sleep-speed`).
pub const SLEEP_SPEED_M_S: Range = Range::new(End::Open(0.0), End::Closed(1.0), "m/s");
/// Coulomb coefficient of the friction option (`model.friction`).
pub const FRICTION: Range = Range::new(
    End::Open(friction::FRICTION_RANGE.0),
    End::Closed(friction::FRICTION_RANGE.1),
    "",
);
/// Spring constant of the Hooke normal law (`model.normal_stiffness`).
pub const HOOKE_STIFFNESS: Range = Range::new(
    End::Closed(crate::model::contact::HOOKE_STIFFNESS_RANGE.0),
    End::Closed(crate::model::contact::HOOKE_STIFFNESS_RANGE.1),
    "N/m",
);
/// Tangential over normal contact stiffness (`model.tangential_stiffness_ratio`).
pub const TANGENTIAL_STIFFNESS_RATIO: Range = Range::new(
    End::Open(friction::STIFFNESS_RATIO_RANGE.0),
    End::Closed(friction::STIFFNESS_RATIO_RANGE.1),
    "",
);
/// Tangential over normal damping coefficient (`model.tangential_damping_ratio`).
pub const TANGENTIAL_DAMPING_RATIO: Range = Range::new(
    End::Closed(friction::DAMPING_RATIO_RANGE.0),
    End::Closed(friction::DAMPING_RATIO_RANGE.1),
    "",
);
/// Rolling resistance's slider coefficient mu_roll (`model.rolling_friction`).
pub const ROLLING_FRICTION: Range = Range::new(
    End::Open(rolling::ROLLING_FRICTION_RANGE.0),
    End::Closed(rolling::ROLLING_FRICTION_RANGE.1),
    "",
);
/// Rolling spring constant k_roll (`model.rolling_stiffness`).
pub const ROLLING_STIFFNESS: Range = Range::new(
    End::Open(rolling::ROLLING_STIFFNESS_RANGE.0),
    End::Closed(rolling::ROLLING_STIFFNESS_RANGE.1),
    "N/m",
);
/// Rolling damping coefficient gamma_roll (`model.rolling_damping`).
pub const ROLLING_DAMPING: Range = Range::new(
    End::Closed(rolling::ROLLING_DAMPING_RANGE.0),
    End::Closed(rolling::ROLLING_DAMPING_RANGE.1),
    "N s/m",
);
/// Largest side of a built bed's box in cm (`bed[i].box_cm`); the smallest depends on
/// the grain radius.
pub const MAX_BOX_CM: f64 = 200.0;

/// Seeds (`seed`, `bed[i].seed`): what a TOML integer holds.
pub const SEED: IntRange = IntRange::new(0, i64::MAX as u64);
/// Impacts of one ensemble (`impacts_per_ensemble`).
pub const IMPACTS_PER_ENSEMBLE: IntRange = IntRange::new(1, 100_000);
/// Impacts of one shard (`shard_size`).
pub const SHARD_SIZE: IntRange = IntRange::new(1, 100_000);
/// Close-packed layers of an FCC bed (`bed[i].layers`).
pub const FCC_LAYERS: IntRange = IntRange::new(1, 200);
/// Multirate stepping's slowest class (`setting[i].multirate_levels`): the engine's
/// `world::MAX_LEVELS` at most.
pub const MULTIRATE_LEVELS: IntRange = IntRange::new(1, crate::world::MAX_LEVELS as u64);
/// Quarter turns of an FCC lattice about the vertical axis (`bed[i].quarter_turns`).
pub const FCC_QUARTER_TURNS: IntRange = IntRange::new(0, 3);
/// Most grains of an RP bed (`bed[i].grains`); the fewest is one layer of its box.
pub const MAX_RP_GRAINS: u64 = 4_000_000;

impl Range {
    pub const fn new(lo: End, hi: End, unit: &'static str) -> Range {
        Range { lo, hi, unit }
    }

    /// Whether `value` is inside (NaN never is).
    pub fn contains(&self, value: f64) -> bool {
        let above = match self.lo {
            End::Open(a) => value > a,
            End::Closed(a) => value >= a,
        };
        let below = match self.hi {
            End::Open(b) => value < b,
            End::Closed(b) => value <= b,
        };
        above && below
    }

    /// The range as the messages show it: `(0, 100] m/s`.
    pub fn allowed(&self) -> String {
        let lo = match self.lo {
            End::Open(a) => format!("({}, ", num(a)),
            End::Closed(a) => format!("[{}, ", num(a)),
        };
        let hi = match self.hi {
            End::Open(b) => format!("{})", num(b)),
            End::Closed(b) => format!("{}]", num(b)),
        };
        if self.unit.is_empty() {
            lo + &hi
        } else {
            format!("{lo}{hi} {}", self.unit)
        }
    }

    /// Refuses `value` outside the range, naming `field`.
    pub fn check(&self, field: &str, value: f64) -> Result<(), OutOfRange> {
        self.check_because(field, value, "")
    }

    /// As [`Range::check`], the refusal also saying why the range is what it is
    /// (`why`, shown in parentheses after the range; empty for none).
    pub fn check_because(&self, field: &str, value: f64, why: &str) -> Result<(), OutOfRange> {
        if self.contains(value) {
            return Ok(());
        }
        Err(OutOfRange {
            field: field.to_string(),
            value: num(value),
            allowed: with_reason(self.allowed(), why),
        })
    }
}

impl IntRange {
    pub const fn new(lo: u64, hi: u64) -> IntRange {
        IntRange { lo, hi }
    }

    pub fn contains(&self, value: u64) -> bool {
        (self.lo..=self.hi).contains(&value)
    }

    /// The range as the messages show it: `[1, 100000]`.
    pub fn allowed(&self) -> String {
        format!("[{}, {}]", self.lo, self.hi)
    }

    /// Refuses `value` outside the range, naming `field`.
    pub fn check(&self, field: &str, value: u64) -> Result<(), OutOfRange> {
        self.check_because(field, value, "")
    }

    /// As [`IntRange::check`], with the reason for the range (empty for none).
    pub fn check_because(&self, field: &str, value: u64, why: &str) -> Result<(), OutOfRange> {
        if self.contains(value) {
            return Ok(());
        }
        Err(OutOfRange {
            field: field.to_string(),
            value: value.to_string(),
            allowed: with_reason(self.allowed(), why),
        })
    }
}

fn with_reason(allowed: String, why: &str) -> String {
    if why.is_empty() {
        allowed
    } else {
        format!("{allowed} ({why})")
    }
}

/// A number as a user wrote it: integers plainly, small and large values in
/// exponent form (`5e-7`), others in shortest decimal form.
pub fn num(v: f64) -> String {
    if v.is_finite() && v == v.trunc() && v.abs() < 1e15 {
        format!("{v}")
    } else if v.is_finite() && v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e15) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_written() {
        assert_eq!(num(-5.0), "-5");
        assert_eq!(num(5e-7), "5e-7");
        assert_eq!(num(0.2), "0.2");
        assert_eq!(num(1.5), "1.5");
        assert_eq!(num(f64::NAN), "NaN");
    }

    #[test]
    fn ranges_read_as_the_messages_show_them() {
        assert_eq!(SPEED_M_S.allowed(), "(0, 100] m/s");
        assert_eq!(KE_STOP_FRACTION.allowed(), "(0, 1)");
        assert_eq!(STEPS_PER_CONTACT.allowed(), "[10, 1000]");
        assert!(!SPEED_M_S.contains(f64::NAN));
        let e = IMPACTS_PER_ENSEMBLE
            .check_because("impacts_per_ensemble", 0, "why")
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "field `impacts_per_ensemble` = 0 is outside the allowed range [1, 100000] (why)"
        );
    }
}
