//! The shortcuts an impact takes against the reference integration.

use crate::model::contact::Arithmetic;
use crate::world::Multirate;
use serde::{Deserialize, Serialize};

/// Whether a recorded settings object is ours once retired fields are dropped (the
/// format crate's, where the log reader compares job metadata).
pub use splash_format::record::records_match;

/// The shortcuts an impact takes against the reference integration (every grain at a
/// fixed fine step to the time cap): which grains are integrated, how the step adapts,
/// when the impact may end. Serialized in run directories, logs and states; the logs
/// name it `acceleration`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shortcuts {
    /// Sleeping grains (not integrated until a contact wakes them).
    pub active_set: bool,
    /// A grain sleeps when its speed stays below this (m/s) at every check for
    /// `sleep_window` seconds and its mean acceleration over that window stays below
    /// `sleep_accel`; an active grain faster than this wakes the sleepers it touches.
    pub sleep_speed: f64,
    /// Largest mean acceleration over the window (m/s^2): |v(t) - v(t - window)| /
    /// window. A mean, not the instantaneous value: a grain resting in a packing
    /// rings at its contacts' frequency (~1.4e4 rad/s at the static overlap), so its
    /// instantaneous acceleration is far above g for speeds of 1 mm/s, while a grain in
    /// flight (mean g) or being pushed keeps a large mean.
    pub sleep_accel: f64,
    /// Length of the quiet window (s): longer than a contact's ringing period (0.45 ms).
    pub sleep_window: f64,
    /// Time step following the fastest live contact (else the fixed `dt` of Params).
    pub adaptive_dt: bool,
    /// Steps per contact of the fastest possible approach when adaptive.
    pub steps_per_contact: f64,
    /// Largest adaptive step (s).
    pub dt_max: f64,
    /// Stop early by the stop rule (else run to the time cap).
    pub early_stop: bool,
    /// Which stop rule (when `early_stop`). Records made before the field existed
    /// read as [`StopRuleKind::KineticEnergy`], the rule they ran with; a mode without
    /// early stop keeps that value, so its records read as before.
    #[serde(default, skip_serializing_if = "StopRuleKind::is_kinetic_energy")]
    pub stop_rule: StopRuleKind,
    /// A grain with no neighbour within the list cutoff at a list build may move half
    /// its clearance before the next build, not only half the skin (see
    /// `world::neighbours::budget`): the same contacts, far fewer rebuilds of the
    /// whole bed's lists while a grain flies, other bits. Records made before the
    /// field existed read as false, the rule they ran with.
    #[serde(default, skip_serializing_if = "is_false")]
    pub clearance_budgets: bool,
    /// The energy the reach rule lets a grain in contact rise on (see `impact::check`).
    /// Records made before the field existed read as [`ReachEnergy::Pooled`], the rule
    /// they ran with.
    #[serde(default, skip_serializing_if = "ReachEnergy::is_pooled")]
    pub reach_energy: ReachEnergy,
    /// The arithmetic of grain-grain contacts (`model::contact::Mixed`). Records made
    /// before the field existed read as f64, the arithmetic they ran with.
    #[serde(default, skip_serializing_if = "Arithmetic::is_f64")]
    pub contact_arithmetic: Arithmetic,
    /// Run on to the time cap past the stop rule, with the reach rule watched at every
    /// check: the record notes when it first found the impact spent, and the ejections
    /// after that are those the rule would have missed (a job's `run_on` setting).
    /// Records made before the field existed read as false, the rule they ran with.
    #[serde(default, skip_serializing_if = "is_false")]
    pub run_on: bool,
    /// Multirate stepping (`world::multirate`): grains whose own contacts are slow take
    /// their contact forces every 2^k steps, k up to this (0: off, every grain every
    /// step). Frictionless only. Records made before the field existed read as 0, the
    /// rule they ran with.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub multirate_levels: u32,
}

/// What kinetic energy the reach rule lets a grain in contact rise on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReachEnergy {
    /// Its own and all of its Verlet neighbours', pooled.
    #[default]
    Pooled,
    /// Its own and its richest neighbour's: what one collision can hand it whole.
    Richest,
}

impl ReachEnergy {
    fn is_pooled(&self) -> bool {
        *self == ReachEnergy::Pooled
    }
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

/// The rules that can end an impact before the time cap (see `impact::check`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopRuleKind {
    /// Once no grain can reach z_th ballistically and the moving grains' kinetic energy
    /// is below `ke_stop_fraction` E_I. The ringing frictionless bed keeps its energy
    /// above that, so in practice an impact runs to the cap.
    #[default]
    KineticEnergy,
    /// Once no grain can reach z_th, neither in flight nor with all the kinetic energy
    /// of its neighbourhood; while only grains in flight still could (they may land
    /// and splash), the bed in contact sleeps.
    Reach,
}

impl StopRuleKind {
    fn is_kinetic_energy(&self) -> bool {
        *self == StopRuleKind::KineticEnergy
    }
}

impl Shortcuts {
    /// The default accelerated setting.
    pub fn default_mode() -> Shortcuts {
        Shortcuts {
            active_set: true,
            // 5 cm/s: on the 9.4k ensemble with the reach rule (30 pairs per angle)
            // every difference from the reference stays inside two reference standard
            // errors (benches/results/README.md), at a quarter less work than 2 cm/s.
            sleep_speed: 0.05,
            sleep_accel: 5.0,
            sleep_window: 1e-3,
            adaptive_dt: true,
            // 40: on the 9.4k ensemble (30 pairs per angle) every difference from the
            // reference stays inside two reference standard errors, and the paired
            // differences to 50 are within noise; the hard cases close their energy
            // budgets to 6.6e-4 (FCC 90 deg) and 5.1e-4 (RP 10 deg) of E_I against the
            // 1e-3 required (35 reaches 9.8e-4: too close).
            steps_per_contact: 40.0,
            dt_max: 2e-6,
            early_stop: true,
            stop_rule: StopRuleKind::Reach,
            clearance_budgets: true,
            reach_energy: ReachEnergy::Pooled,
            contact_arithmetic: Arithmetic::F64,
            run_on: false,
            multirate_levels: 0,
        }
    }

    /// The multirate settings these shortcuts ask for (None: single-rate): the
    /// classes resolve their contacts with the base step's steps per contact.
    pub fn multirate(&self) -> Option<Multirate> {
        (self.multirate_levels > 0).then_some(Multirate {
            levels: self.multirate_levels,
            steps_per_contact: self.steps_per_contact,
        })
    }

    /// The reference: every grain integrated, fixed step t_c/100 of a 40 m/s
    /// grain-grain contact, run to the time cap.
    pub fn reference() -> Shortcuts {
        Shortcuts {
            active_set: false,
            sleep_speed: 0.0,
            sleep_accel: 0.0,
            sleep_window: 0.0,
            adaptive_dt: false,
            steps_per_contact: 100.0,
            dt_max: 0.0,
            early_stop: false,
            stop_rule: StopRuleKind::KineticEnergy,
            clearance_budgets: false,
            reach_energy: ReachEnergy::Pooled,
            contact_arithmetic: Arithmetic::F64,
            run_on: false,
            multirate_levels: 0,
        }
    }
}
