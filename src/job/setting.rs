//! Named settings (`[[setting]]` tables): one more dimension of the plan, so that the
//! same impacts (the same seeds) run under several model settings, each its own
//! ensemble, and `splash-tools compare RUN --baseline NAME` pairs them.
//!
//! A setting is the job's `[impact]` mode with the setting's overrides; `reference =
//! true` makes it the reference mode (every grain at the fixed step to the cap), which
//! takes no override. Every override is optional, and an absent one means the mode's
//! value in this splash (recorded per setting in the run directory's `settings.json`).

use serde::{Deserialize, Serialize};

use super::ranges;
use super::validate::Check;
use super::{ImpactMode, ImpactSection, JobError};
use crate::impact::{ReachEnergy, Shortcuts, StopRuleKind};
use crate::model::contact::Arithmetic;

/// Most `[[setting]]` tables a job may have.
pub const MAX_SETTINGS: usize = 16;
/// Longest setting name.
pub const MAX_SETTING_NAME: usize = 32;

/// How an impact of a setting may end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopRuleName {
    /// Once no grain can still reach z_th ([`StopRuleKind::Reach`], the default's).
    Reach,
    /// Once the disturbed kinetic energy is below 1e-3 E_I and no grain can reach z_th
    /// ballistically ([`StopRuleKind::KineticEnergy`]).
    KineticEnergy,
    /// At the time cap only (no early stop).
    TimeCap,
}

/// One `[[setting]]` table as written (and as the normalised form keeps it: an
/// override left out means this splash's value of the mode, so none is filled in).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setting {
    /// 1-32 of `A-Z a-z 0-9 -`, starting alphanumeric: it ends the ensemble id after
    /// `_s-` (`rp_v25_a90_s-default`), which holds no `_` so that the id parses from
    /// the right.
    pub name: String,
    /// The reference mode instead of the job's `[impact]` mode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_per_contact: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sleep_speed_m_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_arithmetic: Option<Arithmetic>,
    /// False: every grain rebuilds the neighbour lists after half the skin
    /// ([`Shortcuts::clearance_budgets`] off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_budgets: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_rule: Option<StopRuleName>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach_energy: Option<ReachEnergy>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub active_set: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive_dt: Option<bool>,
    /// Run on to the cap past the stop rule, recording when the reach rule found the
    /// impact spent ([`Shortcuts::run_on`]): compare counts the ejections after it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_on: Option<bool>,
}

impl Setting {
    /// Whether the setting runs the reference mode.
    pub fn is_reference(&self, impact: &ImpactSection) -> bool {
        self.reference
            .unwrap_or(impact.mode == ImpactMode::Reference)
    }

    /// The overrides of the accelerated mode the table sets, by field name.
    fn accelerated_overrides(&self) -> impl Iterator<Item = &'static str> + '_ {
        [
            ("steps_per_contact", self.steps_per_contact.is_some()),
            ("sleep_speed_m_s", self.sleep_speed_m_s.is_some()),
            ("contact_arithmetic", self.contact_arithmetic.is_some()),
            ("clearance_budgets", self.clearance_budgets.is_some()),
            ("stop_rule", self.stop_rule.is_some()),
            ("reach_energy", self.reach_energy.is_some()),
            ("active_set", self.active_set.is_some()),
            ("adaptive_dt", self.adaptive_dt.is_some()),
            ("run_on", self.run_on.is_some()),
        ]
        .into_iter()
        .filter(|(_, set)| *set)
        .map(|(name, _)| name)
    }

    /// What the setting means in this splash: the job's mode (with its `[impact]`
    /// pins) or the reference, with the setting's overrides.
    pub fn shortcuts(&self, impact: &ImpactSection) -> Shortcuts {
        if self.is_reference(impact) {
            return Shortcuts::reference();
        }
        let mut s = ImpactSection {
            mode: ImpactMode::Accelerated,
            ..impact.clone()
        }
        .shortcuts();
        if let Some(n) = self.steps_per_contact {
            s.steps_per_contact = n;
        }
        if let Some(v) = self.sleep_speed_m_s {
            s.sleep_speed = v;
        }
        if let Some(a) = self.contact_arithmetic {
            s.contact_arithmetic = a;
        }
        if let Some(b) = self.clearance_budgets {
            s.clearance_budgets = b;
        }
        match self.stop_rule {
            Some(StopRuleName::Reach) => (s.early_stop, s.stop_rule) = (true, StopRuleKind::Reach),
            Some(StopRuleName::KineticEnergy) => {
                (s.early_stop, s.stop_rule) = (true, StopRuleKind::KineticEnergy)
            }
            Some(StopRuleName::TimeCap) => s.early_stop = false,
            None => {}
        }
        if let Some(e) = self.reach_energy {
            s.reach_energy = e;
        }
        if let Some(b) = self.active_set {
            s.active_set = b;
        }
        if let Some(b) = self.adaptive_dt {
            s.adaptive_dt = b;
        }
        if let Some(b) = self.run_on {
            s.run_on = b;
        }
        s
    }

    /// Checks `setting[i]`: its name, its overrides' ranges, and that the reference
    /// takes none and a run-on has a stop rule to run past.
    pub(super) fn check(
        &self,
        c: &Check,
        i: usize,
        impact: &ImpactSection,
    ) -> Result<(), JobError> {
        let f = |name: &str| format!("setting[{i}].{name}");
        c.setting_name(&f("name"), &self.name)?;
        if self.is_reference(impact) {
            if let Some(field) = self.accelerated_overrides().next() {
                return Err(c.invalid(
                    f(field),
                    "overrides the accelerated mode, but this setting runs the reference \
                     (`reference = true`, or `impact.mode = \"reference\"` without \
                     `reference = false`), which has none: every grain at the fixed step \
                     to the cap",
                ));
            }
            return Ok(());
        }
        if let Some(n) = self.steps_per_contact {
            c.range(&ranges::STEPS_PER_CONTACT, &f("steps_per_contact"), n)?;
        }
        if let Some(v) = self.sleep_speed_m_s {
            c.range(&ranges::SLEEP_SPEED_M_S, &f("sleep_speed_m_s"), v)?;
        }
        let s = self.shortcuts(impact);
        if s.run_on && !s.early_stop {
            return Err(c.invalid(
                f("run_on"),
                "needs a stop rule to run past (`stop_rule` = \"reach\" or \
                 \"kinetic-energy\"); this setting already runs to the cap",
            ));
        }
        Ok(())
    }
}

/// Checks the `[[setting]]` tables: their count, distinct names, each table.
pub(super) fn check_all(
    c: &Check,
    settings: &[Setting],
    impact: &ImpactSection,
) -> Result<(), JobError> {
    if settings.len() > MAX_SETTINGS {
        return Err(c.invalid(
            "setting",
            format!(
                "has {} entries; give at most {MAX_SETTINGS} [[setting]] tables",
                settings.len()
            ),
        ));
    }
    for (i, s) in settings.iter().enumerate() {
        s.check(c, i, impact)?;
        if let Some(j) = settings[..i].iter().position(|t| t.name == s.name) {
            return Err(c.invalid(
                format!("setting[{i}].name"),
                format!(
                    "{:?} repeats `setting[{j}].name`: setting names must be distinct",
                    s.name
                ),
            ));
        }
    }
    Ok(())
}
