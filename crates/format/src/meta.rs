//! The job metadata every shard log carries (in every impact's meta payload and in the
//! `splash.job` metadata record, [`crate::log`]): the normalised job, its fingerprint,
//! the model settings its mode resolves to, the build that wrote the log and, where the
//! job has them, the tangential-contact option and the setting.
//!
//! One struct, [`JobMeta`], is both sides, so that its keys cannot drift: the run layer
//! writes a `JobMeta<Value, Value>` (the job and the option as their JSON values,
//! `splash::runner::job_meta`), the tools read a `JobMeta` with the parts of the job they
//! use typed ([`Job`]).
//!
//! Reading is tolerant, as a reader of old and new logs must be: keys the types do not
//! model are ignored, and an absent key, or one of another type than modelled, reads as
//! `None` (an empty list for a list). The one thing every reader needs, the grain's
//! mass and radius and gravity, is asked for with [`JobMeta::grain`], which names the
//! log and the field it lacks.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;

/// A shard log's job metadata. `J` is the normalised job and `M` the tangential-contact
/// option: typed ([`Job`], [`Model`]) where the tools read them, JSON values where the
/// run layer writes them. Fields the writer leaves `None` are not written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(
    default,
    bound(deserialize = "J: DeserializeOwned + Default, M: DeserializeOwned + Default")
)]
pub struct JobMeta<J = Job, M = Model> {
    /// The normalised job (every default written out).
    #[serde(deserialize_with = "lenient_or_default")]
    pub job: J,
    /// The job's fingerprint (32 hex digits).
    #[serde(deserialize_with = "lenient", skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
    /// The model settings the mode resolves to (the setting's, for a job with
    /// `[[setting]]` tables): kept as JSON, which the tools show as it is.
    #[serde(deserialize_with = "lenient", skip_serializing_if = "Option::is_none")]
    pub acceleration: Option<Value>,
    /// The version of the build that wrote the log.
    #[serde(deserialize_with = "lenient", skip_serializing_if = "Option::is_none")]
    pub splash_version: Option<String>,
    /// The commit that build was made from.
    #[serde(deserialize_with = "lenient", skip_serializing_if = "Option::is_none")]
    pub splash_commit: Option<String>,
    /// The build's commit under the key early logs gave it (read, never written).
    #[serde(
        rename = "commit",
        deserialize_with = "lenient",
        skip_serializing_if = "Option::is_none"
    )]
    pub early_commit: Option<String>,
    /// The tangential-contact option, when on (a frictionless log has none).
    #[serde(deserialize_with = "lenient", skip_serializing_if = "Option::is_none")]
    pub model: Option<M>,
    /// The `[[setting]]` the log's ensemble ran, for a job with settings.
    #[serde(deserialize_with = "lenient", skip_serializing_if = "Option::is_none")]
    pub setting: Option<String>,
}

/// The parts of the normalised job the tools read.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct Job {
    #[serde(deserialize_with = "lenient")]
    pub name: Option<String>,
    #[serde(deserialize_with = "lenient_or_default")]
    pub params: Params,
    #[serde(deserialize_with = "lenient_or_default")]
    pub bed: Vec<Bed>,
    /// The `[[setting]]` tables, in the file's order (none for most jobs).
    #[serde(deserialize_with = "lenient_or_default")]
    pub setting: Vec<Setting>,
    #[serde(deserialize_with = "lenient_or_default")]
    pub impact: ImpactSection,
    /// The `[model]` section.
    #[serde(deserialize_with = "lenient")]
    pub model: Option<Model>,
    #[serde(deserialize_with = "lenient_or_default")]
    pub speeds_m_s: Vec<f64>,
    #[serde(deserialize_with = "lenient_or_default")]
    pub angles_deg: Vec<f64>,
    #[serde(deserialize_with = "lenient")]
    pub impacts_per_ensemble: Option<u64>,
    #[serde(deserialize_with = "lenient")]
    pub sample_interval_s: Option<f64>,
    #[serde(deserialize_with = "lenient")]
    pub capture_height_above_surface_m: Option<f64>,
}

impl Job {
    /// The bed named `name`.
    pub fn bed(&self, name: &str) -> Option<&Bed> {
        self.bed.iter().find(|b| b.name.as_deref() == Some(name))
    }
}

/// The job's `[params]`, the model's parameters (SI units).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct Params {
    /// Grain mass, kg.
    #[serde(deserialize_with = "lenient")]
    pub mass: Option<f64>,
    /// Grain radius, m.
    #[serde(deserialize_with = "lenient")]
    pub radius: Option<f64>,
    /// Gravity, m/s^2.
    #[serde(deserialize_with = "lenient")]
    pub gravity: Option<f64>,
    /// Normal stiffness k_n, kg/(m s^2).
    #[serde(deserialize_with = "lenient")]
    pub k_n: Option<f64>,
    /// Coefficient of restitution e.
    #[serde(deserialize_with = "lenient")]
    pub restitution: Option<f64>,
    /// Time step, s.
    #[serde(deserialize_with = "lenient")]
    pub dt: Option<f64>,
    /// Height of the box's walls, m.
    #[serde(deserialize_with = "lenient")]
    pub wall_height: Option<f64>,
    /// Verlet skin, m.
    #[serde(deserialize_with = "lenient")]
    pub skin: Option<f64>,
}

/// One `[[bed]]` of the job.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct Bed {
    #[serde(deserialize_with = "lenient")]
    pub name: Option<String>,
    /// `rp`, `fcc` or `file`.
    #[serde(deserialize_with = "lenient")]
    pub kind: Option<String>,
    /// Side of the box floor, cm (beds from files have theirs in the file).
    #[serde(deserialize_with = "lenient")]
    pub box_cm: Option<f64>,
    #[serde(deserialize_with = "lenient")]
    pub grains: Option<u64>,
    #[serde(deserialize_with = "lenient")]
    pub layers: Option<u64>,
    #[serde(deserialize_with = "lenient")]
    pub quarter_turns: Option<u64>,
    #[serde(deserialize_with = "lenient")]
    pub seed: Option<u64>,
    /// The bed file, for a bed read from one.
    #[serde(deserialize_with = "lenient")]
    pub path: Option<String>,
}

/// One `[[setting]]` of the job.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct Setting {
    #[serde(deserialize_with = "lenient")]
    pub name: Option<String>,
}

/// The job's `[impact]` section.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct ImpactSection {
    /// `accelerated` or `reference`.
    #[serde(deserialize_with = "lenient")]
    pub mode: Option<String>,
    /// The cap on simulated time per impact, s.
    #[serde(deserialize_with = "lenient")]
    pub max_time_s: Option<f64>,
}

/// A contact model's coefficients: the job's `[model]` section, and the meta's
/// tangential-contact option (its first three fields).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
pub struct Model {
    /// Coulomb coefficient mu.
    #[serde(deserialize_with = "lenient")]
    pub friction: Option<f64>,
    /// k_t / k_n.
    #[serde(deserialize_with = "lenient")]
    pub tangential_stiffness_ratio: Option<f64>,
    /// eta_t / eta_n.
    #[serde(deserialize_with = "lenient")]
    pub tangential_damping_ratio: Option<f64>,
    /// The normal law (`hertz-tsuji`, `hooke`).
    #[serde(deserialize_with = "lenient")]
    pub normal: Option<String>,
    /// The Hooke law's stiffness, N/m.
    #[serde(deserialize_with = "lenient")]
    pub normal_stiffness: Option<f64>,
    /// mu_roll.
    #[serde(deserialize_with = "lenient")]
    pub rolling_friction: Option<f64>,
    /// k_roll, N/m.
    #[serde(deserialize_with = "lenient")]
    pub rolling_stiffness: Option<f64>,
    /// gamma_roll, N s/m.
    #[serde(deserialize_with = "lenient")]
    pub rolling_damping: Option<f64>,
}

/// The grain and gravity a log was written for (`job.params`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grain {
    /// kg.
    pub mass: f64,
    /// m.
    pub radius: f64,
    /// m/s^2.
    pub gravity: f64,
}

/// Why a log's job metadata cannot be read. The display names the log.
#[derive(Debug, thiserror::Error)]
pub enum MetaError {
    /// The metadata is not a JSON object.
    #[error("{}: the job meta is not a JSON object", path.display())]
    NotAnObject { path: PathBuf },
    /// A field a reader needs is absent, or not of its type.
    #[error("{}: the job meta lacks `{field}` (or it is not a {kind})", path.display())]
    Missing {
        path: PathBuf,
        /// Its path in the metadata, as `job.params.mass`.
        field: &'static str,
        /// What it should be: `number`, `string`.
        kind: &'static str,
    },
}

impl JobMeta {
    /// The job metadata of the log at `path`, as its reader gave it
    /// ([`crate::log::LoggedImpact::job_meta`]).
    pub fn from_log(path: &Path, meta: &Value) -> Result<JobMeta, MetaError> {
        if !meta.is_object() {
            return Err(MetaError::NotAnObject { path: path.into() });
        }
        Ok(JobMeta::deserialize(meta).expect("every field is lenient: an object reads"))
    }

    /// The grain and gravity of the log at `path` (this meta's log), or the error
    /// naming the first of them the meta lacks.
    pub fn grain(&self, path: &Path) -> Result<Grain, MetaError> {
        let p = &self.job.params;
        let need = |v: Option<f64>, field| {
            v.ok_or_else(|| MetaError::Missing {
                path: path.into(),
                field,
                kind: "number",
            })
        };
        Ok(Grain {
            mass: need(p.mass, "job.params.mass")?,
            radius: need(p.radius, "job.params.radius")?,
            gravity: need(p.gravity, "job.params.gravity")?,
        })
    }

    /// `VERSION commit COMMIT` of the build that wrote the log, `?` for what the meta
    /// does not record.
    pub fn build(&self) -> String {
        format!(
            "{} commit {}",
            self.splash_version.as_deref().unwrap_or("?"),
            self.splash_commit.as_deref().unwrap_or("?")
        )
    }
}

impl JobMeta<Value, Value> {
    /// The metadata as the log holds it.
    pub fn to_value(&self) -> Value {
        serde_json::to_value(self).expect("JSON values serialise")
    }
}

/// A field of another type than modelled reads as absent, as it did for the tools'
/// untyped reading.
fn lenient<'de, D: Deserializer<'de>, T: DeserializeOwned>(d: D) -> Result<Option<T>, D::Error> {
    Ok(serde_json::from_value(Value::deserialize(d)?).ok())
}

/// [`lenient`], with the default for a field of another type.
fn lenient_or_default<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: DeserializeOwned + Default,
{
    Ok(lenient(d)?.unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn path() -> &'static Path {
        Path::new("runs/x/rp_v25_a90/shard-000.mcap")
    }

    /// A meta as the run layer writes one (the keys of `splash::runner::job_meta`).
    fn written() -> Value {
        JobMeta::<Value, Value> {
            job: json!({
                "name": "quick",
                "params": {"mass": 1e-4, "radius": 0.005, "gravity": 10.0, "wall_height": 0.35},
                "bed": [{"name": "rp", "kind": "rp", "grains": 2000, "box_cm": 12.0, "seed": 1}],
                "impact": {"mode": "accelerated", "max_time_s": 0.06},
                "setting": [{"name": "reference", "reference": true}, {"name": "default"}],
                "speeds_m_s": [10.0, 25.0],
                "angles_deg": [40.0, 90.0],
                "impacts_per_ensemble": 4,
            }),
            fingerprint: Some("04141b96d96dc27120718237edf31ed6".into()),
            acceleration: Some(json!({"stop_rule": "reach"})),
            splash_version: Some("0.5.0".into()),
            splash_commit: Some("fe4f8b58e494".into()),
            early_commit: None,
            model: Some(json!({"friction": 0.5, "tangential_stiffness_ratio": 0.3,
                               "tangential_damping_ratio": 1.0})),
            setting: Some("default".into()),
        }
        .to_value()
    }

    #[test]
    fn a_written_meta_reads_back_typed() {
        let v = written();
        let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        // What the writer writes: `None` fields are left out, not written as null.
        assert_eq!(
            keys,
            [
                "acceleration",
                "fingerprint",
                "job",
                "model",
                "setting",
                "splash_commit",
                "splash_version"
            ]
        );
        let m = JobMeta::from_log(path(), &v).unwrap();
        assert_eq!(m.job.name.as_deref(), Some("quick"));
        assert_eq!(
            m.grain(path()).unwrap(),
            Grain {
                mass: 1e-4,
                radius: 0.005,
                gravity: 10.0
            }
        );
        assert_eq!(m.job.params.wall_height, Some(0.35));
        let bed = m.job.bed("rp").unwrap();
        assert_eq!(
            (bed.kind.as_deref(), bed.box_cm, bed.grains),
            (Some("rp"), Some(12.0), Some(2000))
        );
        let settings: Vec<_> = m.job.setting.iter().map(|s| s.name.as_deref()).collect();
        assert_eq!(settings, [Some("reference"), Some("default")]);
        assert_eq!(m.job.impact.mode.as_deref(), Some("accelerated"));
        assert_eq!(m.job.speeds_m_s, [10.0, 25.0]);
        assert_eq!(m.job.impacts_per_ensemble, Some(4));
        assert_eq!(m.model.as_ref().and_then(|o| o.friction), Some(0.5));
        assert_eq!(m.setting.as_deref(), Some("default"));
        assert_eq!(m.acceleration, Some(json!({"stop_rule": "reach"})));
        assert_eq!(m.build(), "0.5.0 commit fe4f8b58e494");
    }

    #[test]
    fn a_meta_without_the_grain_mass_is_an_error_naming_the_log_and_the_field() {
        let mut v = written();
        v["job"]["params"].as_object_mut().unwrap().remove("mass");
        let m = JobMeta::from_log(path(), &v).unwrap();
        let e = m.grain(path()).unwrap_err();
        assert!(
            matches!(
                e,
                MetaError::Missing {
                    field: "job.params.mass",
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "runs/x/rp_v25_a90/shard-000.mcap: the job meta lacks `job.params.mass` \
             (or it is not a number)"
        );
        // A mistyped one is the same error, its field named.
        let mut v = written();
        v["job"]["params"]["gravity"] = json!("ten");
        let e = JobMeta::from_log(path(), &v)
            .unwrap()
            .grain(path())
            .unwrap_err();
        assert!(e.to_string().contains("`job.params.gravity`"), "{e}");
    }

    #[test]
    fn keys_it_does_not_model_and_keys_of_other_types_are_read_past() {
        let mut v = written();
        v["job"]["params"]["a_newer_key"] = json!({"nested": [1, 2]});
        v["job"]["bed"][0]["grains"] = json!("many");
        v["job"]["speeds_m_s"] = json!("fast");
        v["a_newer_top_level_key"] = json!(3);
        v["splash_version"] = json!(5);
        let m = JobMeta::from_log(path(), &v).unwrap();
        assert_eq!(m.grain(path()).unwrap().mass, 1e-4);
        assert_eq!(m.job.bed("rp").unwrap().grains, None);
        assert_eq!(m.job.bed("rp").unwrap().box_cm, Some(12.0));
        assert!(m.job.speeds_m_s.is_empty());
        assert_eq!(m.splash_version, None);
        assert_eq!(m.build(), "? commit fe4f8b58e494");
    }

    #[test]
    fn an_early_log_reads_with_what_it_has() {
        let v = json!({"job": {"params": {"mass": 1e-4, "radius": 0.005, "gravity": 10.0}},
                       "commit": "abc"});
        let m = JobMeta::from_log(path(), &v).unwrap();
        assert_eq!(m.early_commit.as_deref(), Some("abc"));
        assert_eq!((m.fingerprint, m.setting, m.model), (None, None, None));
        assert!(m.job.bed.is_empty() && m.job.setting.is_empty());
        let e = JobMeta::from_log(path(), &json!([1])).unwrap_err();
        assert!(matches!(e, MetaError::NotAnObject { .. }), "{e:?}");
    }
}
