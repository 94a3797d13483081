//! Job files: the schema of `jobs/NAME.toml`, validation with errors that name the
//! file, the field, the value and the allowed range, and the plan (ensembles, shards,
//! impact ids and seeds).
//!
//! A job file is parsed into a private raw form (serde, unknown fields refused), every
//! value is checked, and the result is a [`Job`] with every default resolved. Nothing
//! runs before [`Job::load`] has returned `Ok`. [`Job::plan`] is then a pure function
//! of the job; [`Job::fingerprint`] hashes its normalised form, so comments, layout,
//! key order and `25` against `25.0` do not matter but any value does; [`Job::diff`]
//! names the fields two jobs differ in.
//!
//! The parts: `file` (the raw form, reading, defaults, the normalised form's struct),
//! `validate` (every range of [`ranges`] and the rules across fields), `bed` (bed specs,
//! their model and cache key), `impact_section` (the `[impact]` section and the
//! [`ImpactSettings`] it resolves to), `normal` (fingerprint and diff), `error`, and
//! [`plan`].
//!
//! # Schema
//! | field | type | allowed | default |
//! |---|---|---|---|
//! | `name` | string | 1-64 of `A-Z a-z 0-9 _ -`, starting alphanumeric | required |
//! | `seed` | integer | [0, 2^63) | required |
//! | `impacts_per_ensemble` | integer | [1, 100000] | required |
//! | `shard_size` | integer | [1, 100000] (above `impacts_per_ensemble`: one shard) | required |
//! | `checkpoint_every_s` | float | (0, 86400] s | 60 |
//! | `sample_interval_s` | float | [params.dt, impact.max_time_s] s | 5e-4 |
//! | `capture_height_above_surface_m` | float | (0, 2r] m | r |
//! | `speeds_m_s` | float list | 1-64 distinct values in (0, 100] m/s | required |
//! | `angles_deg` | float list | 1-64 distinct values in (0, 90] deg | required |
//! | `[[bed]]` | tables | 1-16, distinct names | required |
//! | `bed[i].name` | string | 1-32 of `A-Z a-z 0-9 _ -`, starting alphanumeric | required |
//! | `bed[i].kind` | string | `rp`, `fcc`, `file` | required |
//! | `bed[i].grains` | integer | rp only: [one layer, 4000000]; one layer = floor((box/d)^2) | required for rp |
//! | `bed[i].seed` | integer | rp only: [0, 2^63) | 1 |
//! | `bed[i].layers` | integer | fcc only: [1, 200] | required for fcc |
//! | `bed[i].quarter_turns` | integer | fcc only: [0, 3] turns of 90 deg about z | 0 |
//! | `bed[i].box_cm` | float | rp, fcc: [14 r, 200] cm (the incident circle fits) | 35 |
//! | `bed[i].path` | string | file only: an existing file, relative to the job file | required for file |
//! | `impact.max_time_s` | float | (0, 10] s | 0.2 |
//! | `impact.mode` | string | `accelerated`, `reference` | `accelerated` |
//! | `impact.steps_per_contact` | float | accelerated only: [10, 1000] | this splash's default (40) |
//! | `impact.sleep_speed_m_s` | float | accelerated only: (0, 1] m/s | this splash's default (0.05) |
//! | `impact.contact_arithmetic` | string | accelerated only: `f64`, `mixed` (grain-grain contacts in f32, `model::contact::Mixed`) | `f64` |
//! | `[[setting]]` | tables | 0-16, distinct names: each (bed, speed, angle) cell runs once per setting, the same seeds | none |
//! | `setting[i].name` | string | 1-32 of `A-Z a-z 0-9 -`, starting alphanumeric | required |
//! | `setting[i].reference` | bool | the reference mode; with no other override | the `[impact]` mode |
//! | `setting[i].steps_per_contact` | float | [10, 1000] | the mode's |
//! | `setting[i].sleep_speed_m_s` | float | (0, 1] m/s | the mode's |
//! | `setting[i].contact_arithmetic` | string | `f64`, `mixed` | the mode's |
//! | `setting[i].clearance_budgets` | bool | false: rebuilds after half the skin | the mode's |
//! | `setting[i].stop_rule` | string | `reach`, `kinetic-energy`, `time-cap` | the mode's |
//! | `setting[i].reach_energy` | string | `pooled`, `richest` | the mode's |
//! | `setting[i].active_set` | bool | | the mode's |
//! | `setting[i].adaptive_dt` | bool | | the mode's |
//! | `setting[i].run_on` | bool | needs a stop rule: run to the cap past it, recording when the reach rule found the impact spent | false |
//! | `setting[i].multirate_levels` | integer | 1-4, frictionless only: grains whose own contacts are slow take their forces every 2^k steps, k up to this (`world::multirate`) | 0 (off) |
//! | `params.*` | floats | `radius`, `mass`, `k_n`, `restitution`, `gravity`, `wall_height`, `dt`, `skin`: ranges of [`Params::validate`]; `dt` also at most t_c/30 at the fastest speed | [`Params::default`] |
//!
//! | `model.friction` | float | (0, 2]; required in a `[model]` section without `normal` | no section: the paper's frictionless model |
//! | `model.tangential_stiffness_ratio` | float | (0, 2] | 2/7 |
//! | `model.tangential_damping_ratio` | float | [0, 2] | 1 |
//! | `model.normal` | string | `hertz-tsuji`, `hooke` | `hertz-tsuji` (the paper's) |
//! | `model.normal_stiffness` | float | with `hooke`, required: [1, 1e9] N/m | - |
//! | `model.rolling_friction` | float | (0, 1]; all three rolling fields or none, with `friction` | no rolling resistance |
//! | `model.rolling_stiffness` | float | (0, 1e6] N/m | - |
//! | `model.rolling_damping` | float | [0, 10] N s/m | - |
//!
//! The `[model]` section switches on the tangential contact with rotation of
//! [`crate::model::friction`] for grain-grain and grain-wall contacts, and chooses the
//! normal contact law ([`crate::model::contact::NormalModel`]): `hooke` is a linear
//! spring-dashpot of spring constant `normal_stiffness`, its damping set from
//! `params.restitution` exactly. A bed of a job under another law is settled last under
//! that law (its cache key names the law), so the impact starts from its overlaps.
//!
//! `[[setting]]` tables ([`Setting`]) make speed against error a sweep: each is the
//! `[impact]` mode with its overrides, every cell of the sweep runs once per setting as
//! its own ensemble (`rp_v25_a90_s-default`, [`setting_ensemble_id`]) with the seeds of
//! the job without settings, and `splash-tools compare RUN --baseline NAME` pairs them.
//! A job without settings plans, names, seeds and fingerprints as before they existed.
//!
//! `impact.ke_stop_fraction` (the kinetic-energy stop rule's fraction of E_I, (0, 1),
//! default 1e-3) is deprecated: still read, with a warning
//! ([`Job::load_with_warnings`]), for a setting's `stop_rule = "kinetic-energy"`, and
//! left out of the documented schema and of the job as run ([`Job::to_toml`]).
//!
//! The box is a bed property (`bed[i].box_cm`), so `params.box_side` is refused;
//! [`Job::bed_params`] gives the model of one bed with its box.
//!
//! # Example
//! ```
//! let text = r#"
//! name = "tiny"
//! seed = 7
//! impacts_per_ensemble = 4
//! shard_size = 2
//! speeds_m_s = [25]
//! angles_deg = [40, 90]
//! [[bed]]
//! name = "rp"
//! kind = "rp"
//! grains = 300
//! box_cm = 10
//! "#;
//! let job = splash::job::Job::parse(text, std::path::Path::new("tiny.toml")).unwrap();
//! let plan = job.plan();
//! assert_eq!(plan.ensembles[1].shards[1].id, "rp_v25_a90/shard-001");
//! assert_eq!(plan.shard_count(), 4);
//! ```

mod bed;
mod error;
mod file;
mod impact_section;
mod location;
mod normal;
pub mod plan;
pub mod ranges;
mod setting;
mod validate;

pub use bed::{BedSource, BedSpec, BedSpecKind};
pub use error::{JobError, TomlError};
pub use impact_section::{ImpactMode, ImpactSection, ImpactSettings};
pub use plan::{
    ensemble_id, impact_seed, name_hash, setting_ensemble_id, sort_into_run_order, splitmix64,
    ImpactId, PlanError, PlannedEnsemble, PlannedImpact, PlannedSetting, Shard, ShardRef,
    SweepPlan,
};
pub use setting::{Setting, StopRuleName, MAX_SETTINGS, MAX_SETTING_NAME};

use crate::model::contact::NormalModel;
use crate::model::friction::FrictionModel;
use crate::model::Params;
use std::fmt;
use std::path::PathBuf;

/// A validated job. Obtain one from [`Job::load`] or [`Job::parse`]; its fields are
/// public for reading (and for tests that vary one), and [`Job::validate`] re-checks
/// a job built or changed by hand.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// Job name: the run directory's default name.
    pub name: String,
    /// Job seed: every random stream of the sweep derives from it ([`impact_seed`]).
    pub seed: u64,
    pub impacts_per_ensemble: u32,
    /// Impacts per shard (one log file, one unit of work for an array task).
    pub shard_size: u32,
    /// Wall seconds between checkpoints.
    pub checkpoint_every_s: f64,
    /// Trajectory sampling interval, in s of simulated time.
    pub sample_interval_s: f64,
    /// Grains whose centre rises this far above the mean surface are logged, in m.
    pub capture_height_above_surface_m: f64,
    /// Incident speeds V_I in m/s, in the file's order.
    pub speeds_m_s: Vec<f64>,
    /// Incident angles theta_I above the horizontal in degrees, in the file's order.
    pub angles_deg: Vec<f64>,
    /// Bed specs, in the file's order.
    pub beds: Vec<BedSpec>,
    pub impact: ImpactSection,
    /// The model with the job's overrides. `box_side` here is `Params::default()`'s
    /// and means nothing: the box is per bed ([`Job::bed_params`]).
    pub params: Params,
    /// The `[model]` section: the tangential contact with rotation (None: the
    /// paper's frictionless model).
    pub model: Option<FrictionModel>,
    /// The `[model]` section's normal contact law (default: the paper's).
    pub normal: NormalModel,
    /// The `[[setting]]` tables, in the file's order (none: every ensemble runs the
    /// `[impact]` mode, as before settings existed).
    pub settings: Vec<Setting>,
    /// The file the job was read from (not part of the fingerprint).
    pub source: PathBuf,
}

impl Job {
    /// The plan: ensembles, shards, impact ids and seeds, and the impact settings every
    /// impact shares (see [`plan`]). A pure function of the job.
    pub fn plan(&self) -> SweepPlan {
        let beds: Vec<&str> = self.beds.iter().map(|b| b.name.as_str()).collect();
        let settings: Vec<PlannedSetting> = self
            .settings
            .iter()
            .map(|s| PlannedSetting {
                name: s.name.clone(),
                shortcuts: s.shortcuts(&self.impact),
            })
            .collect();
        plan::build(
            &self.name,
            self.fingerprint(),
            self.seed,
            &beds,
            &self.speeds_m_s,
            &self.angles_deg,
            &settings,
            self.impacts_per_ensemble,
            self.shard_size,
            ImpactSettings::of(self),
        )
    }
}

impl fmt::Display for Job {
    /// One line: name, sweep size and fingerprint.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "job {}: {} beds x {} speeds x {} angles{} x {} impacts ({} per shard), fingerprint {}",
            self.name,
            self.beds.len(),
            self.speeds_m_s.len(),
            self.angles_deg.len(),
            match self.settings.len() {
                0 => String::new(),
                n => format!(" x {n} settings"),
            },
            self.impacts_per_ensemble,
            self.shard_size,
            self.fingerprint()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    const MINIMAL: &str = r#"
name = "t"
seed = 3
impacts_per_ensemble = 10
shard_size = 4
speeds_m_s = [10, 25.0]
angles_deg = [90]
[[bed]]
name = "rp"
kind = "rp"
grains = 500
box_cm = 10
"#;

    fn job(text: &str) -> Result<Job, JobError> {
        Job::parse(text, Path::new("x.toml"))
    }

    #[test]
    fn defaults_are_resolved() {
        let j = job(MINIMAL).unwrap();
        assert_eq!(j.checkpoint_every_s, 60.0);
        assert_eq!(j.capture_height_above_surface_m, j.params.radius);
        assert_eq!(j.impact.mode, ImpactMode::Accelerated);
        assert_eq!(j.params, Params::default());
        assert_eq!(j.bed_params(&j.beds[0]).unwrap().box_side, 0.1);
        assert_eq!(j.speeds_m_s, vec![10.0, 25.0]);
    }

    #[test]
    fn normalised_toml_round_trips() {
        let j = job(MINIMAL).unwrap();
        let again = job(&j.to_toml()).unwrap();
        assert_eq!(j.fingerprint(), again.fingerprint());
        assert_eq!(j, again);
    }

    #[test]
    fn a_job_without_pins_keeps_its_fingerprint() {
        // The fingerprint existing run directories record for MINIMAL: a change of the
        // normalised form that altered it would make every one of them refuse its own
        // job on resume.
        assert_eq!(
            job(MINIMAL).unwrap().fingerprint(),
            "b9434556d9bec63c90e03f02c0f8feeb"
        );
    }

    #[test]
    fn pins_of_the_accelerated_mode_are_read_and_change_the_fingerprint() {
        let pinned = format!("{MINIMAL}[impact]\nsteps_per_contact = 50\nsleep_speed_m_s = 0.05\n");
        let j = job(&pinned).unwrap();
        assert_eq!(j.impact.steps_per_contact, Some(50.0));
        assert_eq!(j.impact.sleep_speed_m_s, Some(0.05));
        assert_ne!(j.fingerprint(), job(MINIMAL).unwrap().fingerprint());
        let again = job(&j.to_toml()).unwrap();
        assert_eq!(j, again);
        assert_eq!(
            job(MINIMAL).unwrap().diff(&j),
            vec![
                "`impact.sleep_speed_m_s`: (absent) -> 0.05".to_string(),
                "`impact.steps_per_contact`: (absent) -> 50".to_string(),
            ]
        );
    }

    #[test]
    fn diff_names_changed_fields() {
        let a = job(MINIMAL).unwrap();
        let mut b = a.clone();
        b.shard_size = 5;
        b.speeds_m_s.push(40.0);
        b.params.dt = 4e-7;
        let d = a.diff(&b);
        assert_eq!(
            d,
            vec![
                "`params.dt`: 5e-7 -> 4e-7".to_string(),
                "`shard_size`: 4 -> 5".to_string(),
                "`speeds_m_s`: [10, 25] -> [10, 25, 40]".to_string(),
            ]
        );
        assert!(a.diff(&a).is_empty());
    }

    #[test]
    fn a_model_section_is_read_with_its_defaults_and_changes_the_fingerprint() {
        let frictional = format!("{MINIMAL}[model]\nfriction = 0.5\n");
        let j = job(&frictional).unwrap();
        assert_eq!(j.model, Some(FrictionModel::with_friction(0.5)));
        assert_eq!(job(MINIMAL).unwrap().model, None);
        assert_eq!(job(&j.to_toml()).unwrap(), j);
        assert_eq!(ImpactSettings::of(&j).model, j.model);
        assert_eq!(
            job(MINIMAL).unwrap().diff(&j),
            vec![
                "`model`: (absent) -> {friction = 0.5, tangential_damping_ratio = 1, \
                 tangential_stiffness_ratio = 0.2857142857142857}"
                    .to_string()
            ]
        );
        let mut other = j.clone();
        other.model = Some(FrictionModel::with_friction(0.3));
        assert_eq!(
            j.diff(&other),
            vec!["`model.friction`: 0.5 -> 0.3".to_string()]
        );
    }

    #[test]
    fn a_model_section_chooses_the_normal_law_and_names_bad_values() {
        let hooke = format!("{MINIMAL}[model]\nnormal = \"hooke\"\nnormal_stiffness = 1e6\n");
        let j = job(&hooke).unwrap();
        assert_eq!(j.normal, NormalModel::Hooke { stiffness: 1e6 });
        assert_eq!(j.model, None);
        assert_eq!(job(&j.to_toml()).unwrap(), j);
        let opts = ImpactSettings::of(&j);
        assert_eq!(opts.normal, j.normal);
        assert_ne!(job(MINIMAL).unwrap().fingerprint(), j.fingerprint());
        // The paper's jobs name no law, so their fingerprints and logs are as before.
        assert_eq!(job(MINIMAL).unwrap().normal, NormalModel::HertzTsuji);
        let err = |extra: &str| {
            job(&format!("{MINIMAL}[model]\n{extra}"))
                .unwrap_err()
                .to_string()
        };
        assert!(err("normal = \"hooke\"\n").contains("model.normal_stiffness"));
        assert!(err("normal = \"linear\"\n").contains("model.normal"));
        assert!(
            err("normal = \"hooke\"\nnormal_stiffness = 0.5\n").contains("model.normal_stiffness")
        );
        assert!(err("normal_stiffness = 1e6\n").contains("model.normal_stiffness"));
    }

    #[test]
    fn rolling_resistance_needs_friction_and_all_three_coefficients() {
        let rolling = "rolling_friction = 0.1\nrolling_stiffness = 1e4\nrolling_damping = 0.5\n";
        let j = job(&format!("{MINIMAL}[model]\nfriction = 0.5\n{rolling}")).unwrap();
        let expected = crate::model::contact::SdsRolling {
            friction: 0.1,
            stiffness: 1e4,
            damping: 0.5,
        };
        assert_eq!(j.model.unwrap().rolling, Some(expected));
        assert_eq!(job(&j.to_toml()).unwrap(), j);
        let plain = job(&format!("{MINIMAL}[model]\nfriction = 0.5\n")).unwrap();
        assert_ne!(plain.fingerprint(), j.fingerprint());
        assert_eq!(ImpactSettings::of(&j).model, j.model);
        let err = |extra: &str| {
            job(&format!("{MINIMAL}[model]\n{extra}"))
                .unwrap_err()
                .to_string()
        };
        // Without friction (absent, or the Hooke law alone): the rolling field is named.
        let alone = err(rolling);
        assert!(alone.contains("model.rolling_friction") && alone.contains("friction"));
        let hooke = "normal = \"hooke\"\nnormal_stiffness = 1e6\n";
        assert!(err(&format!("{hooke}{rolling}")).contains("model.rolling_friction"));
        assert!(
            err("friction = 0.5\nrolling_friction = 0.1\nrolling_damping = 0.5\n")
                .contains("model.rolling_stiffness")
        );
        let out = err(&format!(
            "friction = 0.5\n{}",
            rolling.replace("1e4", "1e7")
        ));
        assert!(out.contains("model.rolling_stiffness") && out.contains("(0, 1000000] N/m"));
    }

    #[test]
    fn bed_key_ignores_the_name_and_follows_the_model() {
        let a = job(MINIMAL).unwrap();
        let mut b = a.clone();
        b.beds[0].name = "other".into();
        assert_eq!(a.bed_key(&a.beds[0]), b.bed_key(&b.beds[0]));
        b.params.k_n = 2e9;
        assert_ne!(a.bed_key(&a.beds[0]), b.bed_key(&b.beds[0]));
        assert!(a.bed_key(&a.beds[0]).starts_with("rp-"));
        let mut frictional = a.clone();
        frictional.model = Some(FrictionModel::with_friction(0.5));
        assert_ne!(
            a.bed_key(&a.beds[0]),
            frictional.bed_key(&frictional.beds[0])
        );
        let mut hooke = a.clone();
        hooke.normal = crate::model::contact::NormalModel::Hooke { stiffness: 1e6 };
        assert_ne!(a.bed_key(&a.beds[0]), hooke.bed_key(&hooke.beds[0]));
    }

    /// The keys of the paper's beds name the beds cached in run directories: a change
    /// to how keys are made would prepare those beds again (each is about an hour).
    #[test]
    fn the_paper_beds_keep_their_keys() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/paper.toml");
        let j = Job::load(&path).unwrap();
        let keys: Vec<String> = j.beds.iter().map(|b| j.bed_key(b)).collect();
        assert_eq!(keys, ["rp-8cae3764ab0949be", "fcc-3af722f4ee752f17"]);
    }
}
