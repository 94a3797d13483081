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
    /// Multirate stepping's slowest class ([`Shortcuts::multirate_levels`]): 1 to 4,
    /// frictionless only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multirate_levels: Option<u32>,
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
            ("multirate_levels", self.multirate_levels.is_some()),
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
        // The pins `[impact]` can also set go through its one resolution, the
        // setting's value before the section's.
        let mut s = ImpactSection {
            mode: ImpactMode::Accelerated,
            steps_per_contact: self.steps_per_contact.or(impact.steps_per_contact),
            sleep_speed_m_s: self.sleep_speed_m_s.or(impact.sleep_speed_m_s),
            contact_arithmetic: self.contact_arithmetic.or(impact.contact_arithmetic),
            ..impact.clone()
        }
        .shortcuts();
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
        if let Some(k) = self.multirate_levels {
            s.multirate_levels = k;
        }
        s
    }

    /// Checks `setting[i]`: its name, its overrides' ranges, that the reference
    /// takes none, a run-on has a stop rule to run past and multirate stepping no
    /// friction (`frictional`: the job's model has the friction option).
    pub(super) fn check(
        &self,
        c: &Check,
        i: usize,
        impact: &ImpactSection,
        frictional: bool,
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
        if let Some(k) = self.multirate_levels {
            let why = "the slowest class steps at 2^k base steps";
            c.int(
                &ranges::MULTIRATE_LEVELS,
                &f("multirate_levels"),
                k.into(),
                why,
            )?;
            if frictional {
                return Err(c.invalid(
                    f("multirate_levels"),
                    "multirate stepping is frictionless only: the job's [model] has the \
                     friction option, whose tangential springs and spins would need \
                     rates of their own",
                ));
            }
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
    frictional: bool,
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
        s.check(c, i, impact, frictional)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::Job;
    use std::path::Path;

    const BASE: &str = r#"
name = "t"
seed = 3
impacts_per_ensemble = 3
shard_size = 2
speeds_m_s = [25]
angles_deg = [40, 90]
[[bed]]
name = "rp"
kind = "rp"
grains = 500
box_cm = 10
"#;

    const SETTINGS: &str = r#"
[[setting]]
name = "reference"
reference = true
[[setting]]
name = "fast-run-on"
steps_per_contact = 35
sleep_speed_m_s = 0.1
contact_arithmetic = "mixed"
clearance_budgets = false
stop_rule = "kinetic-energy"
reach_energy = "richest"
run_on = true
"#;

    fn job(text: &str) -> Result<Job, JobError> {
        Job::parse(text, Path::new("x.toml"))
    }

    #[test]
    fn settings_are_one_more_dimension_of_the_plan_with_the_same_seeds() {
        let plain = job(BASE).unwrap().plan();
        let j = job(&format!("{BASE}{SETTINGS}")).unwrap();
        let plan = j.plan();
        let ids: Vec<&str> = plan.ensembles.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "rp_v25_a40_s-reference",
                "rp_v25_a40_s-fast-run-on",
                "rp_v25_a90_s-reference",
                "rp_v25_a90_s-fast-run-on"
            ]
        );
        assert_eq!(
            plan.ensembles[1].shards[1].id,
            "rp_v25_a40_s-fast-run-on/shard-001"
        );
        assert_eq!(plan.shard_count(), 2 * plain.shard_count());
        // Every setting runs the impacts of the job without settings, seed for seed.
        for e in &plan.ensembles {
            let cell = plain
                .ensembles
                .iter()
                .find(|p| p.angle_deg == e.angle_deg)
                .unwrap();
            let seeds = |x: &crate::job::PlannedEnsemble| -> Vec<u64> {
                x.shards
                    .iter()
                    .flat_map(|s| s.impacts.iter().map(|i| i.seed))
                    .collect()
            };
            assert_eq!(seeds(e), seeds(cell), "{}", e.id);
        }
        // Each ensemble's impacts run with its setting's shortcuts.
        let first = |e: usize| &plan.ensembles[e].shards[0].impacts[0];
        assert_eq!(
            plan.impact_options(first(0)).shortcuts,
            Shortcuts::reference()
        );
        let fast = plan.impact_options(first(1)).shortcuts;
        let want = Shortcuts {
            steps_per_contact: 35.0,
            sleep_speed: 0.1,
            contact_arithmetic: Arithmetic::Mixed,
            clearance_budgets: false,
            stop_rule: StopRuleKind::KineticEnergy,
            reach_energy: ReachEnergy::Richest,
            run_on: true,
            ..Shortcuts::default_mode()
        };
        assert_eq!(fast, want);
        assert_eq!(plan.shortcuts_of(1), &want);
        // Its impact ids name the setting; the engine's bed name stays the bed's.
        assert_eq!(
            first(1).id.to_string(),
            "rp_v25_a40_s-fast-run-on/impact-000"
        );
        assert_eq!(plan.impact_options(first(1)).bed_name, "rp");
        // The settings are part of the job: fingerprint, normalised form and diff.
        assert_ne!(j.fingerprint(), job(BASE).unwrap().fingerprint());
        assert_eq!(job(&j.to_toml()).unwrap(), j);
    }

    #[test]
    fn a_setting_overrides_the_pins_of_impact_and_keeps_the_others() {
        let pins = "[impact]\nsteps_per_contact = 40\nsleep_speed_m_s = 0.05\n";
        let settings = "[[setting]]\nname = \"pinned\"\n\
                        [[setting]]\nname = \"finer\"\nsteps_per_contact = 50\n";
        let plan = job(&format!("{BASE}{pins}{settings}")).unwrap().plan();
        let pinned = Shortcuts {
            steps_per_contact: 40.0,
            sleep_speed: 0.05,
            ..Shortcuts::default_mode()
        };
        assert_eq!(plan.shortcuts_of(0), &pinned);
        let finer = Shortcuts {
            steps_per_contact: 50.0,
            ..pinned
        };
        assert_eq!(plan.shortcuts_of(1), &finer);
    }

    /// The message of the error `extra` appended to BASE gives.
    fn refusal(extra: &str) -> String {
        job(&format!("{BASE}{extra}")).unwrap_err().to_string()
    }

    #[test]
    fn bad_settings_are_refused_naming_the_field_and_the_range() {
        let two = "[[setting]]\nname = \"a\"\n[[setting]]\nname = \"b\"\n";
        let e = refusal(&format!("{two}sleep_speed_m_s = 0\n"));
        assert!(
            e.contains("x.toml")
                && e.contains("`setting[1].sleep_speed_m_s` = 0")
                && e.contains("(0, 1] m/s"),
            "{e}"
        );
        let e = refusal(&format!("{two}steps_per_contact = 5\n"));
        assert!(
            e.contains("`setting[1].steps_per_contact`") && e.contains("[10, 1000]"),
            "{e}"
        );
        let e = refusal("[[setting]]\nname = \"ref\"\nreference = true\nsleep_speed_m_s = 0.02\n");
        assert!(
            e.contains("`setting[0].sleep_speed_m_s`") && e.contains("reference"),
            "{e}"
        );
        let e = refusal("[[setting]]\nname = \"a_b\"\n");
        assert!(e.contains("`setting[0].name`") && e.contains("'-'"), "{e}");
        let e = refusal("[[setting]]\nname = \"a\"\n[[setting]]\nname = \"a\"\n");
        assert!(
            e.contains("`setting[1].name`") && e.contains("repeats"),
            "{e}"
        );
        let e = refusal("[[setting]]\nname = \"a\"\nstop_rule = \"time-cap\"\nrun_on = true\n");
        assert!(e.contains("`setting[0].run_on`"), "{e}");
        let e = refusal("[[setting]]\nname = \"a\"\nsleep_speed = 0.1\n");
        assert!(e.contains("sleep_speed"), "{e}");
        let e = refusal("[[setting]]\nname = \"a\"\nstop_rule = \"never\"\n");
        assert!(e.contains("setting") && e.contains("never"), "{e}");
    }

    #[test]
    fn multirate_is_a_setting_in_range_and_frictionless_only() {
        let text = "[[setting]]\nname = \"mr\"\nmultirate_levels = 3\n";
        let plan = job(&format!("{BASE}{text}")).unwrap().plan();
        assert_eq!(plan.shortcuts_of(0).multirate_levels, 3);
        let e = refusal("[[setting]]\nname = \"a\"\nmultirate_levels = 5\n");
        assert!(
            e.contains("`setting[0].multirate_levels` = 5") && e.contains("[1, 4]"),
            "{e}"
        );
        let e = refusal(&format!("[model]\nfriction = 0.3\n{text}"));
        assert!(
            e.contains("`setting[0].multirate_levels`") && e.contains("friction"),
            "{e}"
        );
        // The default's shortcuts do not spell it, so their records read as before.
        let json = serde_json::to_string(&Shortcuts::default_mode()).unwrap();
        assert!(!json.contains("multirate"), "{json}");
    }

    #[test]
    fn ke_stop_fraction_is_read_with_a_deprecation_warning_and_not_written_back() {
        let text = format!("{BASE}[impact]\nke_stop_fraction = 1e-3\n");
        let (j, warnings) = Job::parse_with_warnings(&text, Path::new("x.toml")).unwrap();
        assert_eq!(warnings.len(), 1);
        assert!(
            warnings[0].starts_with("x.toml: field `impact.ke_stop_fraction` is deprecated"),
            "{warnings:?}"
        );
        assert!(Job::parse_with_warnings(BASE, Path::new("x.toml"))
            .unwrap()
            .1
            .is_empty());
        // At its default it is the job without it, and the job as run does not spell it.
        assert_eq!(j.fingerprint(), job(BASE).unwrap().fingerprint());
        assert!(!j.to_toml().contains("ke_stop_fraction"));
        // Another value is still read (the kinetic-energy stop rule uses it) and kept.
        let other = job(&text.replace("1e-3", "2e-3")).unwrap();
        assert_eq!(other.impact.ke_stop_fraction, 2e-3);
        assert_eq!(job(&other.to_toml()).unwrap(), other);
    }
}
