//! The job file as written: its raw form (serde, unknown fields refused), reading it,
//! resolving its defaults, and writing a job back into the same form with every
//! default filled in (the normalised form [`super::normal`] hashes).

use serde::{Deserialize, Serialize};
use std::path::Path;

use super::error::toml_error;
use super::validate::Check;
use super::{BedSource, BedSpec, BedSpecKind, ImpactMode, ImpactSection, Job, JobError, Setting};
use crate::model::contact::{Arithmetic, NormalModel, SdsRolling};
use crate::model::friction::FrictionModel;
use crate::model::Params;

const DEFAULT_BOX_CM: f64 = 35.0;
const DEFAULT_RP_SEED: u64 = 1;
const DEFAULT_CHECKPOINT_EVERY_S: f64 = 60.0;
const DEFAULT_SAMPLE_INTERVAL_S: f64 = 5e-4;
const DEFAULT_MAX_TIME_S: f64 = 0.2;
const DEFAULT_KE_STOP_FRACTION: f64 = 1e-3;

// ----------------------------------------------------------------------------------
// The file as written (raw), and its normalised form (the same struct, every default
// filled in): serialised for the fingerprint, the diff and `to_toml`.

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct JobFile {
    name: String,
    seed: u64,
    impacts_per_ensemble: u32,
    shard_size: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    checkpoint_every_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sample_interval_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    capture_height_above_surface_m: Option<f64>,
    speeds_m_s: Vec<f64>,
    angles_deg: Vec<f64>,
    bed: Vec<BedFile>,
    #[serde(default)]
    impact: ImpactFile,
    #[serde(default)]
    params: ParamsFile,
    // Absent for the paper's frictionless model, so that a job without it keeps the
    // fingerprint it had before the section existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    model: Option<ModelFile>,
    // Absent without settings, so that such a job keeps its fingerprint.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    setting: Vec<Setting>,
}

impl JobFile {
    /// A warning for each deprecated field the file sets, naming the file.
    fn deprecations(&self, source: &Path) -> Vec<String> {
        let ke = self.impact.ke_stop_fraction.map(|_| {
            format!(
                "{}: field `impact.ke_stop_fraction` is deprecated and will be refused: \
                 neither mode reads it (only a setting's `stop_rule = \"kinetic-energy\"` \
                 does); remove it to use the default 1e-3",
                source.display()
            )
        });
        ke.into_iter().collect()
    }

    /// The form `to_toml` writes: the normalised form less `impact.ke_stop_fraction`
    /// at its default (deprecated, so a job as run does not spell it; the fingerprint
    /// still hashes it, as it always did).
    pub(super) fn without_default_ke(mut self) -> JobFile {
        if self.impact.ke_stop_fraction == Some(DEFAULT_KE_STOP_FRACTION) {
            self.impact.ke_stop_fraction = None;
        }
        self
    }
}

/// The `[model]` section: the tangential-contact option (`model::friction`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    friction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tangential_stiffness_ratio: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tangential_damping_ratio: Option<f64>,
    /// The normal law: "hertz-tsuji" (the paper's, the default) or "hooke".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    normal: Option<String>,
    /// The Hooke law's spring constant (N/m); required with `normal = "hooke"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    normal_stiffness: Option<f64>,
    /// Rolling resistance (`model::contact::rolling`): mu_roll, k_roll (N/m) and
    /// gamma_roll (N s/m), all three or none, with `friction`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rolling_friction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rolling_stiffness: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rolling_damping: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BedFile {
    name: String,
    kind: BedSpecKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    grains: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    layers: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    quarter_turns: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    box_cm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    path: Option<String>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImpactFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    max_time_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ke_stop_fraction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mode: Option<ImpactMode>,
    // The two pins of the accelerated mode. Never filled in by normalising: unset, they
    // mean "this splash's default" (recorded in the run directory's mode.json), and a
    // job without them keeps the fingerprint it had before they existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    steps_per_contact: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sleep_speed_m_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    contact_arithmetic: Option<Arithmetic>,
}

/// Overrides of [`Params`], named as its fields are (see `crates/engine/src/model.rs`); the box is a
/// bed property, so `box_side` is not among them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamsFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mass: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    k_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    restitution: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gravity: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    wall_height: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    skin: Option<f64>,
}

impl Job {
    /// Reads, parses and validates a job file; also checks that every `kind = "file"`
    /// bed's file exists. Nothing should run unless this returns `Ok`.
    pub fn load(path: &Path) -> Result<Job, JobError> {
        Job::load_with_warnings(path).map(|(job, _)| job)
    }

    /// [`Job::load`], with a warning for each deprecated field the file sets (what a
    /// command prints before it runs the job).
    pub fn load_with_warnings(path: &Path) -> Result<(Job, Vec<String>), JobError> {
        let text = std::fs::read_to_string(path).map_err(|source| JobError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        let (job, warnings) = Job::parse_with_warnings(&text, path)?;
        for (i, bed) in job.beds.iter().enumerate() {
            if let Some(p) = job.bed_file_path(bed) {
                if !p.is_file() {
                    return Err(Check { file: path }.invalid(
                        format!("bed[{i}].path"),
                        format!(
                            "{} is not a file (a relative path is taken from the job file's folder)",
                            p.display()
                        ),
                    ));
                }
                job.check_file_bed_launches(&Check { file: path }, i, &p)?;
            }
        }
        Ok((job, warnings))
    }

    /// Parses and validates job text; `source` names the file in errors and anchors
    /// relative bed paths. Does not touch the file system.
    pub fn parse(text: &str, source: &Path) -> Result<Job, JobError> {
        Job::parse_with_warnings(text, source).map(|(job, _)| job)
    }

    /// [`Job::parse`], with a warning for each deprecated field the text sets.
    pub fn parse_with_warnings(text: &str, source: &Path) -> Result<(Job, Vec<String>), JobError> {
        let raw: JobFile = toml::from_str(text).map_err(|e| toml_error(source, text, &e))?;
        let warnings = raw.deprecations(source);
        let job = Job::from_raw(raw, source)?;
        job.validate()?;
        Ok((job, warnings))
    }

    /// Resolves defaults and checks what only the raw form shows (a field the bed kind
    /// does not use).
    fn from_raw(raw: JobFile, source: &Path) -> Result<Job, JobError> {
        let c = Check { file: source };
        let params = raw.params.resolve();
        let (model, normal) = match raw.model {
            Some(m) => m.resolve(&c)?,
            None => (None, NormalModel::HertzTsuji),
        };
        let beds = raw
            .bed
            .into_iter()
            .enumerate()
            .map(|(i, b)| b.resolve(i, &c))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Job {
            name: raw.name,
            seed: raw.seed,
            impacts_per_ensemble: raw.impacts_per_ensemble,
            shard_size: raw.shard_size,
            checkpoint_every_s: raw.checkpoint_every_s.unwrap_or(DEFAULT_CHECKPOINT_EVERY_S),
            sample_interval_s: raw.sample_interval_s.unwrap_or(DEFAULT_SAMPLE_INTERVAL_S),
            capture_height_above_surface_m: raw
                .capture_height_above_surface_m
                .unwrap_or(params.radius),
            speeds_m_s: raw.speeds_m_s,
            angles_deg: raw.angles_deg,
            beds,
            impact: raw.impact.resolve(),
            params,
            model,
            normal,
            settings: raw.setting,
            source: source.to_path_buf(),
        })
    }

    /// The job in the file's form with every default filled in: the normalised form.
    pub(super) fn to_file(&self) -> JobFile {
        JobFile {
            name: self.name.clone(),
            seed: self.seed,
            impacts_per_ensemble: self.impacts_per_ensemble,
            shard_size: self.shard_size,
            checkpoint_every_s: Some(self.checkpoint_every_s),
            sample_interval_s: Some(self.sample_interval_s),
            capture_height_above_surface_m: Some(self.capture_height_above_surface_m),
            speeds_m_s: self.speeds_m_s.clone(),
            angles_deg: self.angles_deg.clone(),
            bed: self.beds.iter().map(BedFile::of).collect(),
            impact: ImpactFile::of(&self.impact),
            params: ParamsFile::of(&self.params),
            model: ModelFile::of(self.model.as_ref(), &self.normal),
            setting: self.settings.clone(),
        }
    }
}

impl ParamsFile {
    /// The model: [`Params::default`] with the overrides (its box means nothing; the
    /// box is per bed).
    fn resolve(self) -> Params {
        let d = Params::default();
        Params {
            radius: self.radius.unwrap_or(d.radius),
            mass: self.mass.unwrap_or(d.mass),
            k_n: self.k_n.unwrap_or(d.k_n),
            restitution: self.restitution.unwrap_or(d.restitution),
            gravity: self.gravity.unwrap_or(d.gravity),
            box_side: d.box_side,
            wall_height: self.wall_height.unwrap_or(d.wall_height),
            dt: self.dt.unwrap_or(d.dt),
            skin: self.skin.unwrap_or(d.skin),
        }
    }

    fn of(p: &Params) -> ParamsFile {
        ParamsFile {
            radius: Some(p.radius),
            mass: Some(p.mass),
            k_n: Some(p.k_n),
            restitution: Some(p.restitution),
            gravity: Some(p.gravity),
            wall_height: Some(p.wall_height),
            dt: Some(p.dt),
            skin: Some(p.skin),
        }
    }
}

impl ModelFile {
    /// The friction option with its defaults, and the normal law. `friction` is
    /// required unless the section names a normal law (a section with neither would
    /// be the paper's model by the frictional path), and the ratios need it.
    fn resolve(self, c: &Check) -> Result<(Option<FrictionModel>, NormalModel), JobError> {
        let normal = self.normal_law(c)?;
        let rolling = self.rolling(c)?;
        let ratios =
            self.tangential_stiffness_ratio.is_some() || self.tangential_damping_ratio.is_some();
        if self.friction.is_none() && (self.normal.is_none() || ratios) {
            return Err(c.invalid(
                "model.friction",
                "is required in a [model] section without `normal`, and with the \
                 tangential ratios (the Coulomb coefficient, in (0, 2]); leave the section \
                 out for the paper's frictionless model",
            ));
        }
        let friction = self.friction.map(|friction| FrictionModel {
            friction,
            tangential_stiffness_ratio: self
                .tangential_stiffness_ratio
                .unwrap_or(FrictionModel::DEFAULT_STIFFNESS_RATIO),
            tangential_damping_ratio: self
                .tangential_damping_ratio
                .unwrap_or(FrictionModel::DEFAULT_DAMPING_RATIO),
            rolling,
        });
        Ok((friction, normal))
    }

    /// The rolling law the section names: all three coefficients, with `friction`
    /// (rolling resistance is an option of the frictional model), or none.
    fn rolling(&self, c: &Check) -> Result<Option<SdsRolling>, JobError> {
        let given = [
            ("model.rolling_friction", self.rolling_friction),
            ("model.rolling_stiffness", self.rolling_stiffness),
            ("model.rolling_damping", self.rolling_damping),
        ];
        let Some((first, _)) = given.iter().find(|(_, v)| v.is_some()) else {
            return Ok(None);
        };
        if self.friction.is_none() {
            return Err(c.invalid(
                *first,
                "needs `friction` (rolling resistance is an option of the frictional \
                 model: give the Coulomb coefficient, in (0, 2])",
            ));
        }
        if let Some((missing, _)) = given.iter().find(|(_, v)| v.is_none()) {
            return Err(c.invalid(
                *missing,
                "is required with the other rolling coefficients (rolling_friction in \
                 (0, 1], rolling_stiffness in (0, 1e6] N/m, rolling_damping in [0, 10] N s/m)",
            ));
        }
        Ok(Some(SdsRolling {
            friction: self.rolling_friction.unwrap_or_default(),
            stiffness: self.rolling_stiffness.unwrap_or_default(),
            damping: self.rolling_damping.unwrap_or_default(),
        }))
    }

    /// The normal law the section names (the paper's when it names none).
    fn normal_law(&self, c: &Check) -> Result<NormalModel, JobError> {
        match (self.normal.as_deref(), self.normal_stiffness) {
            (None | Some("hertz-tsuji"), None) => Ok(NormalModel::HertzTsuji),
            (Some("hooke"), Some(stiffness)) => Ok(NormalModel::Hooke { stiffness }),
            (Some("hooke"), None) => Err(c.invalid(
                "model.normal_stiffness",
                "is required with normal = \"hooke\" (the spring constant in N/m, in [1, 1e9])",
            )),
            (None | Some("hertz-tsuji"), Some(_)) => Err(c.invalid(
                "model.normal_stiffness",
                "belongs to normal = \"hooke\" (the paper's law takes k_n from [params])",
            )),
            (Some(_), _) => Err(c.invalid(
                "model.normal",
                "must be \"hertz-tsuji\" (the paper's, the default) or \"hooke\"",
            )),
        }
    }

    /// The section of a friction option and a normal law; none for the paper's model.
    fn of(m: Option<&FrictionModel>, normal: &NormalModel) -> Option<ModelFile> {
        let mut file = ModelFile::default();
        if let Some(m) = m {
            file.friction = Some(m.friction);
            file.tangential_stiffness_ratio = Some(m.tangential_stiffness_ratio);
            file.tangential_damping_ratio = Some(m.tangential_damping_ratio);
            if let Some(r) = &m.rolling {
                file.rolling_friction = Some(r.friction);
                file.rolling_stiffness = Some(r.stiffness);
                file.rolling_damping = Some(r.damping);
            }
        }
        if let NormalModel::Hooke { stiffness } = *normal {
            file.normal = Some("hooke".to_string());
            file.normal_stiffness = Some(stiffness);
        }
        (file != ModelFile::default()).then_some(file)
    }
}

impl ImpactFile {
    /// The section with its defaults; the accelerated mode's pins stay unset when
    /// unset (they mean "this splash's default").
    fn resolve(self) -> ImpactSection {
        ImpactSection {
            max_time_s: self.max_time_s.unwrap_or(DEFAULT_MAX_TIME_S),
            ke_stop_fraction: self.ke_stop_fraction.unwrap_or(DEFAULT_KE_STOP_FRACTION),
            mode: self.mode.unwrap_or(ImpactMode::Accelerated),
            steps_per_contact: self.steps_per_contact,
            sleep_speed_m_s: self.sleep_speed_m_s,
            contact_arithmetic: self.contact_arithmetic,
        }
    }

    fn of(s: &ImpactSection) -> ImpactFile {
        ImpactFile {
            max_time_s: Some(s.max_time_s),
            ke_stop_fraction: Some(s.ke_stop_fraction),
            mode: Some(s.mode),
            steps_per_contact: s.steps_per_contact,
            sleep_speed_m_s: s.sleep_speed_m_s,
            contact_arithmetic: s.contact_arithmetic,
        }
    }
}

impl BedFile {
    /// Bed `bed[i]` with its defaults, refusing a field its kind does not use and a
    /// missing one it needs.
    fn resolve(self, i: usize, c: &Check) -> Result<BedSpec, JobError> {
        let kind = self.kind.as_str();
        let unused = |name: &str, used_by: &str| {
            c.invalid(
                format!("bed[{i}].{name}"),
                format!("is not used by kind = \"{kind}\" ({used_by}); remove it"),
            )
        };
        let required = |name: &str| {
            c.invalid(
                format!("bed[{i}].{name}"),
                format!("is required for kind = \"{kind}\" but missing"),
            )
        };
        let source = match self.kind {
            BedSpecKind::Rp => {
                if self.layers.is_some() {
                    return Err(unused("layers", "an rp bed is sized by `grains`"));
                }
                if self.quarter_turns.is_some() {
                    return Err(unused("quarter_turns", "only a lattice has an orientation"));
                }
                if self.path.is_some() {
                    return Err(unused(
                        "path",
                        "an rp bed is poured; kind = \"file\" reads one",
                    ));
                }
                BedSource::Rp {
                    grains: self.grains.ok_or_else(|| required("grains"))?,
                    box_cm: self.box_cm.unwrap_or(DEFAULT_BOX_CM),
                    seed: self.seed.unwrap_or(DEFAULT_RP_SEED),
                }
            }
            BedSpecKind::Fcc => {
                if self.grains.is_some() {
                    return Err(unused("grains", "an fcc bed is sized by `layers`"));
                }
                if self.seed.is_some() {
                    return Err(unused("seed", "an fcc lattice has nothing random"));
                }
                if self.path.is_some() {
                    return Err(unused(
                        "path",
                        "an fcc bed is built; kind = \"file\" reads one",
                    ));
                }
                BedSource::Fcc {
                    layers: self.layers.ok_or_else(|| required("layers"))?,
                    box_cm: self.box_cm.unwrap_or(DEFAULT_BOX_CM),
                    quarter_turns: self.quarter_turns.unwrap_or(0),
                }
            }
            BedSpecKind::File => {
                for (name, set) in [
                    ("grains", self.grains.is_some()),
                    ("layers", self.layers.is_some()),
                    ("quarter_turns", self.quarter_turns.is_some()),
                    ("seed", self.seed.is_some()),
                    ("box_cm", self.box_cm.is_some()),
                ] {
                    if set {
                        return Err(unused(name, "a bed file carries its own grains and box"));
                    }
                }
                BedSource::File {
                    path: self.path.ok_or_else(|| required("path"))?,
                }
            }
        };
        Ok(BedSpec {
            name: self.name,
            source,
        })
    }

    /// Bed `b` as the normalised form writes it: every field its kind uses.
    fn of(b: &BedSpec) -> BedFile {
        let mut f = BedFile {
            name: b.name.clone(),
            kind: b.kind(),
            grains: None,
            layers: None,
            quarter_turns: None,
            box_cm: None,
            seed: None,
            path: None,
        };
        match &b.source {
            BedSource::Rp {
                grains,
                box_cm,
                seed,
            } => {
                f.grains = Some(*grains);
                f.box_cm = Some(*box_cm);
                f.seed = Some(*seed);
            }
            BedSource::Fcc {
                layers,
                box_cm,
                quarter_turns,
            } => {
                f.layers = Some(*layers);
                f.box_cm = Some(*box_cm);
                // Written only when turned: an unturned job keeps its fingerprint.
                f.quarter_turns = (*quarter_turns != 0).then_some(*quarter_turns);
            }
            BedSource::File { path } => f.path = Some(path.clone()),
        }
        f
    }
}
