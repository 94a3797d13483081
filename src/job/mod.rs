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
//! | `bed[i].box_cm` | float | rp, fcc: [14 r, 200] cm (the incident circle fits) | 35 |
//! | `bed[i].path` | string | file only: an existing file, relative to the job file | required for file |
//! | `impact.max_time_s` | float | (0, 10] s | 0.2 |
//! | `impact.ke_stop_fraction` | float | (0, 1) | 1e-3 |
//! | `impact.mode` | string | `accelerated`, `reference` | `accelerated` |
//! | `impact.steps_per_contact` | float | accelerated only: [10, 1000] | this splash's default (40) |
//! | `impact.sleep_speed_m_s` | float | accelerated only: (0, 1] m/s | this splash's default (0.02) |
//! | `params.*` | floats | `radius`, `mass`, `k_n`, `restitution`, `gravity`, `wall_height`, `dt`, `skin`: ranges of [`Params::validate`]; `dt` also at most t_c/30 at the fastest speed | [`Params::default`] |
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

mod location;
pub mod plan;
pub mod ranges;

pub use plan::{
    ensemble_id, impact_seed, name_hash, splitmix64, Ensemble, ImpactId, Plan, PlanError,
    PlannedImpact, Shard, ShardRef,
};

use crate::model::Params;
use ranges::{num, End, IntRange, OutOfRange, Range};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// Version tag of the normalised form the fingerprint hashes.
const FINGERPRINT_VERSION: &str = "splash-job-v1";

const MAX_LIST: usize = 64;
const MAX_BEDS: usize = 16;
const DEFAULT_BOX_CM: f64 = 35.0;
const DEFAULT_RP_SEED: u64 = 1;
const DEFAULT_CHECKPOINT_EVERY_S: f64 = 60.0;
const DEFAULT_SAMPLE_INTERVAL_S: f64 = 5e-4;
const DEFAULT_MAX_TIME_S: f64 = 0.2;
const DEFAULT_KE_STOP_FRACTION: f64 = 1e-3;
/// Steps per fastest contact that `params.dt` must allow (the world's own refusal).
const STEPS_PER_CONTACT: f64 = 30.0;

// ----------------------------------------------------------------------------------
// The file as written (raw), and its normalised form (the same struct, every default
// filled in): serialised for the fingerprint, the diff and `to_toml`.

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JobFile {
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
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BedFile {
    name: String,
    kind: BedKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    grains: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    layers: Option<u32>,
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
}

/// Overrides of [`Params`], named as its fields are (see `src/model.rs`); the box is a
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

// ----------------------------------------------------------------------------------
// The validated job.

/// How a bed is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BedKind {
    /// Random packing: poured and settled (`bed::pour_rp`).
    Rp,
    /// Close-packed layers relaxed under gravity (`bed::build_fcc`).
    Fcc,
    /// Read from a bed file.
    File,
}

impl BedKind {
    pub fn as_str(self) -> &'static str {
        match self {
            BedKind::Rp => "rp",
            BedKind::Fcc => "fcc",
            BedKind::File => "file",
        }
    }
}

/// One bed spec of the job, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct BedSpec {
    /// Unique within the job; enters ensemble ids and impact seeds.
    pub name: String,
    pub source: BedSource,
}

/// What a bed is made from, with every default resolved.
#[derive(Clone, Debug, PartialEq)]
pub enum BedSource {
    /// `grains` poured with seed `seed` into a box of side `box_cm`.
    Rp { grains: u32, box_cm: f64, seed: u64 },
    /// `layers` close-packed layers in a box of side `box_cm`.
    Fcc { layers: u32, box_cm: f64 },
    /// A bed file, `path` as written in the job (relative to the job file's folder;
    /// [`Job::bed_file_path`] resolves it). The box comes from the file.
    File { path: String },
}

impl BedSpec {
    pub fn kind(&self) -> BedKind {
        match self.source {
            BedSource::Rp { .. } => BedKind::Rp,
            BedSource::Fcc { .. } => BedKind::Fcc,
            BedSource::File { .. } => BedKind::File,
        }
    }

    /// Box side in m for built beds; `None` for bed files (the file says).
    pub fn box_side_m(&self) -> Option<f64> {
        match self.source {
            BedSource::Rp { box_cm, .. } | BedSource::Fcc { box_cm, .. } => Some(box_cm / 100.0),
            BedSource::File { .. } => None,
        }
    }
}

/// Which settings the impact simulation runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImpactMode {
    /// The impact engine's measured speed-ups (its defaults).
    Accelerated,
    /// Every grain integrated at the fixed step, no shortcuts: the reference the
    /// accelerated settings are measured against.
    Reference,
}

/// Options of one impact simulation, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpactOptions {
    /// Hard cap on simulated time after launch, in s.
    pub max_time_s: f64,
    /// Stop once the disturbed kinetic energy is below this fraction of E_I (and no
    /// grain can still reach z_th).
    pub ke_stop_fraction: f64,
    pub mode: ImpactMode,
    /// Accelerated mode only: the adaptive step's steps per contact of the fastest live
    /// approach, pinned (None: this splash's default, `Shortcuts::default_mode`).
    pub steps_per_contact: Option<f64>,
    /// Accelerated mode only: the active set's sleep speed in m/s, pinned (None: the
    /// default).
    pub sleep_speed_m_s: Option<f64>,
}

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
    pub impact: ImpactOptions,
    /// The model with the job's overrides. `box_side` here is `Params::default()`'s
    /// and means nothing: the box is per bed ([`Job::bed_params`]).
    pub params: Params,
    /// The file the job was read from (not part of the fingerprint).
    pub source: PathBuf,
}

// ----------------------------------------------------------------------------------
// Errors.

/// Why a job file was refused. Every variant names the file; the display is the
/// whole message a user needs (`splash run` exits 2 on any of them).
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The file could not be read.
    #[error("{}: cannot read the job file: {source}", file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax, an unknown field, a wrong type or a missing field.
    #[error("{0}")]
    Toml(Box<TomlError>),
    /// A value outside its allowed range.
    #[error("{}: field `{field}` = {value} is outside the allowed range {allowed}", file.display())]
    OutOfRange {
        file: PathBuf,
        field: String,
        value: String,
        allowed: String,
    },
    /// A value that is in range but inconsistent (a field the bed kind does not use, a
    /// repeated speed, a missing bed file).
    #[error("{}: field `{field}`: {message}", file.display())]
    Invalid {
        file: PathBuf,
        field: String,
        message: String,
    },
}

/// An error from the TOML reader (syntax, unknown field, wrong type, missing field),
/// placed in the file: ``FILE:LINE:COL: field `bed[0].grain`: MESSAGE`` and the line.
#[derive(Debug)]
pub struct TomlError {
    pub file: PathBuf,
    /// 1-based line and column; `None` for a field missing from the top level.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Dotted path of the field or table, where the text shows it.
    pub field: Option<String>,
    /// toml's message (it names unknown and missing keys and the expected type).
    pub message: String,
    /// The offending line, as `    7 | foo = 1`.
    pub snippet: Option<String>,
}

impl fmt::Display for TomlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let (Some(l), Some(c)) = (self.line, self.column) {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            if self.message.starts_with("missing field") {
                write!(f, "in `{field}`: ")?;
            } else {
                write!(f, "field `{field}`: ")?;
            }
        }
        write!(f, "{}", self.message)?;
        if let Some(snip) = &self.snippet {
            write!(f, "\n{snip}")?;
        }
        Ok(())
    }
}

impl JobError {
    /// The job file the error is about.
    pub fn file(&self) -> &Path {
        match self {
            JobError::Toml(t) => &t.file,
            JobError::Read { file, .. }
            | JobError::OutOfRange { file, .. }
            | JobError::Invalid { file, .. } => file,
        }
    }

    /// The dotted field path, where known.
    pub fn field(&self) -> Option<&str> {
        match self {
            JobError::Read { .. } => None,
            JobError::Toml(t) => t.field.as_deref(),
            JobError::OutOfRange { field, .. } | JobError::Invalid { field, .. } => Some(field),
        }
    }
}

/// `x` rounded down to 3 significant digits (for limits derived from the model, so
/// that the limit shown is the limit checked).
fn round_down_3(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let e = x.log10().floor() as i32 - 2;
    let mut mantissa = (x / 10f64.powi(e)).floor() as i64;
    loop {
        let v: f64 = format!("{mantissa}e{e}").parse().expect("a number");
        if v <= x || mantissa == 0 {
            return v;
        }
        mantissa -= 1;
    }
}

/// Range checks against one file.
struct Check<'a> {
    file: &'a Path,
}

impl Check<'_> {
    /// Places a refusal of [`ranges`] in this file.
    fn in_file(&self, e: OutOfRange) -> JobError {
        JobError::OutOfRange {
            file: self.file.to_path_buf(),
            field: e.field,
            value: e.value,
            allowed: e.allowed,
        }
    }

    fn range(&self, range: &Range, field: &str, value: f64) -> Result<(), JobError> {
        self.range_because(range, field, value, "")
    }

    fn range_because(
        &self,
        range: &Range,
        field: &str,
        value: f64,
        why: &str,
    ) -> Result<(), JobError> {
        range
            .check_because(field, value, why)
            .map_err(|e| self.in_file(e))
    }

    fn int(&self, range: &IntRange, field: &str, value: u64, why: &str) -> Result<(), JobError> {
        range
            .check_because(field, value, why)
            .map_err(|e| self.in_file(e))
    }

    fn invalid(&self, field: impl Into<String>, message: impl Into<String>) -> JobError {
        JobError::Invalid {
            file: self.file.to_path_buf(),
            field: field.into(),
            message: message.into(),
        }
    }

    fn name(&self, field: &str, value: &str, max: usize) -> Result<(), JobError> {
        let ok = !value.is_empty()
            && value.len() <= max
            && value.starts_with(|c: char| c.is_ascii_alphanumeric())
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if ok {
            Ok(())
        } else {
            Err(self.invalid(
                field,
                format!(
                    "{value:?} is not a valid name: use 1 to {max} characters from A-Z, a-z, \
                     0-9, '_' and '-', starting with a letter or digit (it names files)"
                ),
            ))
        }
    }

    /// A non-empty list of distinct values in `range`.
    fn list(&self, field: &str, values: &[f64], range: &Range) -> Result<(), JobError> {
        if values.is_empty() || values.len() > MAX_LIST {
            return Err(self.invalid(
                field,
                format!(
                    "has {} entries; give between 1 and {MAX_LIST}",
                    values.len()
                ),
            ));
        }
        for (i, &v) in values.iter().enumerate() {
            self.range(range, &format!("{field}[{i}]"), v)?;
            if let Some(j) = values[..i].iter().position(|&w| w == v) {
                return Err(self.invalid(
                    format!("{field}[{i}]"),
                    format!(
                        "{} repeats `{field}[{j}]`: each value must appear once",
                        num(v)
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn toml_error(file: &Path, text: &str, e: &toml::de::Error) -> JobError {
    let mut message = e.message().trim_end().to_string();
    let (mut line, mut column, mut field, mut snippet) = (None, None, None, None);
    if let Some(span) = e.span() {
        let ctx = location::context(text, span.clone());
        let root_missing = message.starts_with("missing field") && ctx.table.is_empty();
        if !root_missing {
            let (l, c, t) = location::line_col(text, span.start);
            line = Some(l);
            column = Some(c);
            snippet = Some(format!("{l:>5} | {t}"));
            field = if ctx.on_header {
                Some(ctx.table.clone()).filter(|t| !t.is_empty())
            } else {
                ctx.field
            };
        }
        if message.starts_with("unknown field `box_side`") && ctx.table == "params" {
            message += " (the box is set per bed: `box_cm` in each [[bed]])";
        }
    }
    JobError::Toml(Box::new(TomlError {
        file: file.to_path_buf(),
        line,
        column,
        field,
        message,
        snippet,
    }))
}

// ----------------------------------------------------------------------------------
// Loading and validation.

impl Job {
    /// Reads, parses and validates a job file; also checks that every `kind = "file"`
    /// bed's file exists. Nothing should run unless this returns `Ok`.
    pub fn load(path: &Path) -> Result<Job, JobError> {
        let text = std::fs::read_to_string(path).map_err(|source| JobError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        let job = Job::parse(&text, path)?;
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
            }
        }
        Ok(job)
    }

    /// Parses and validates job text; `source` names the file in errors and anchors
    /// relative bed paths. Does not touch the file system.
    pub fn parse(text: &str, source: &Path) -> Result<Job, JobError> {
        let raw: JobFile = toml::from_str(text).map_err(|e| toml_error(source, text, &e))?;
        let job = Job::from_raw(raw, source)?;
        job.validate()?;
        Ok(job)
    }

    /// Resolves defaults and checks what only the raw form shows (a field the bed kind
    /// does not use).
    fn from_raw(raw: JobFile, source: &Path) -> Result<Job, JobError> {
        let c = Check { file: source };
        let d = Params::default();
        let p = raw.params;
        let params = Params {
            radius: p.radius.unwrap_or(d.radius),
            mass: p.mass.unwrap_or(d.mass),
            k_n: p.k_n.unwrap_or(d.k_n),
            restitution: p.restitution.unwrap_or(d.restitution),
            gravity: p.gravity.unwrap_or(d.gravity),
            box_side: d.box_side,
            wall_height: p.wall_height.unwrap_or(d.wall_height),
            dt: p.dt.unwrap_or(d.dt),
            skin: p.skin.unwrap_or(d.skin),
        };
        let mut beds = Vec::with_capacity(raw.bed.len());
        for (i, b) in raw.bed.into_iter().enumerate() {
            let f = |name: &str| format!("bed[{i}].{name}");
            let kind = b.kind.as_str();
            let unused = |name: &str, used_by: &str| {
                c.invalid(
                    f(name),
                    format!("is not used by kind = \"{kind}\" ({used_by}); remove it"),
                )
            };
            let required = |name: &str| {
                c.invalid(
                    f(name),
                    format!("is required for kind = \"{kind}\" but missing"),
                )
            };
            let source = match b.kind {
                BedKind::Rp => {
                    if b.layers.is_some() {
                        return Err(unused("layers", "an rp bed is sized by `grains`"));
                    }
                    if b.path.is_some() {
                        return Err(unused(
                            "path",
                            "an rp bed is poured; kind = \"file\" reads one",
                        ));
                    }
                    BedSource::Rp {
                        grains: b.grains.ok_or_else(|| required("grains"))?,
                        box_cm: b.box_cm.unwrap_or(DEFAULT_BOX_CM),
                        seed: b.seed.unwrap_or(DEFAULT_RP_SEED),
                    }
                }
                BedKind::Fcc => {
                    if b.grains.is_some() {
                        return Err(unused("grains", "an fcc bed is sized by `layers`"));
                    }
                    if b.seed.is_some() {
                        return Err(unused("seed", "an fcc lattice has nothing random"));
                    }
                    if b.path.is_some() {
                        return Err(unused(
                            "path",
                            "an fcc bed is built; kind = \"file\" reads one",
                        ));
                    }
                    BedSource::Fcc {
                        layers: b.layers.ok_or_else(|| required("layers"))?,
                        box_cm: b.box_cm.unwrap_or(DEFAULT_BOX_CM),
                    }
                }
                BedKind::File => {
                    for (name, set) in [
                        ("grains", b.grains.is_some()),
                        ("layers", b.layers.is_some()),
                        ("seed", b.seed.is_some()),
                        ("box_cm", b.box_cm.is_some()),
                    ] {
                        if set {
                            return Err(unused(name, "a bed file carries its own grains and box"));
                        }
                    }
                    BedSource::File {
                        path: b.path.ok_or_else(|| required("path"))?,
                    }
                }
            };
            beds.push(BedSpec {
                name: b.name,
                source,
            });
        }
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
            impact: ImpactOptions {
                max_time_s: raw.impact.max_time_s.unwrap_or(DEFAULT_MAX_TIME_S),
                ke_stop_fraction: raw
                    .impact
                    .ke_stop_fraction
                    .unwrap_or(DEFAULT_KE_STOP_FRACTION),
                mode: raw.impact.mode.unwrap_or(ImpactMode::Accelerated),
                steps_per_contact: raw.impact.steps_per_contact,
                sleep_speed_m_s: raw.impact.sleep_speed_m_s,
            },
            params,
            source: source.to_path_buf(),
        })
    }

    /// Checks every value's range and the cross-field rules; the first failure is
    /// returned, naming `self.source`, the field, the value and the allowed range.
    pub fn validate(&self) -> Result<(), JobError> {
        let c = Check { file: &self.source };
        c.name("name", &self.name, 64)?;
        c.int(&ranges::SEED, "seed", self.seed, "")?;
        c.int(
            &ranges::IMPACTS_PER_ENSEMBLE,
            "impacts_per_ensemble",
            self.impacts_per_ensemble.into(),
            "",
        )?;
        c.int(
            &ranges::SHARD_SIZE,
            "shard_size",
            self.shard_size.into(),
            "",
        )?;
        c.range(
            &ranges::CHECKPOINT_EVERY_S,
            "checkpoint_every_s",
            self.checkpoint_every_s,
        )?;

        // The model first: other ranges depend on r and dt.
        let p = &self.params;
        p.validate().map_err(|e| JobError::OutOfRange {
            file: self.source.clone(),
            field: format!("params.{}", e.field),
            value: num(e.value),
            allowed: e.allowed.to_string(),
        })?;

        c.list("speeds_m_s", &self.speeds_m_s, &ranges::SPEED_M_S)?;
        c.list("angles_deg", &self.angles_deg, &ranges::ANGLE_DEG)?;

        // The step must resolve the fastest contact the sweep makes (the world
        // refuses it later, but only after a bed was prepared).
        let v_max = self.speeds_m_s.iter().copied().fold(0.0, f64::max);
        let t_c = p.grain_grain().hertz_contact_time(v_max);
        let dt_max = round_down_3(t_c / STEPS_PER_CONTACT);
        c.range_because(
            &Range::new(End::Open(0.0), End::Closed(dt_max), "s"),
            "params.dt",
            p.dt,
            &format!(
                "at most 1/{STEPS_PER_CONTACT} of the {} s grain-grain contact at the fastest speed, {} m/s",
                num(round_down_3(t_c)),
                num(v_max)
            ),
        )?;

        c.range(
            &ranges::MAX_TIME_S,
            "impact.max_time_s",
            self.impact.max_time_s,
        )?;
        c.range(
            &ranges::KE_STOP_FRACTION,
            "impact.ke_stop_fraction",
            self.impact.ke_stop_fraction,
        )?;
        // The accelerated mode's pins (the settings `splash speed-vs-error` measures).
        let pins = [
            ("impact.steps_per_contact", self.impact.steps_per_contact),
            ("impact.sleep_speed_m_s", self.impact.sleep_speed_m_s),
        ];
        for (field, pin) in pins {
            if pin.is_some() && self.impact.mode == ImpactMode::Reference {
                return Err(c.invalid(
                    field,
                    "pins a setting of the accelerated mode; the reference mode has none \
                     (every grain integrated at a fixed step): remove it or set \
                     impact.mode = \"accelerated\"",
                ));
            }
        }
        if let Some(n) = self.impact.steps_per_contact {
            c.range(&ranges::STEPS_PER_CONTACT, "impact.steps_per_contact", n)?;
        }
        if let Some(v) = self.impact.sleep_speed_m_s {
            c.range(&ranges::SLEEP_SPEED_M_S, "impact.sleep_speed_m_s", v)?;
        }
        c.range_because(
            &Range::new(End::Closed(p.dt), End::Closed(self.impact.max_time_s), "s"),
            "sample_interval_s",
            self.sample_interval_s,
            "from params.dt to impact.max_time_s",
        )?;
        c.range_because(
            &Range::new(End::Open(0.0), End::Closed(2.0 * p.radius), "m"),
            "capture_height_above_surface_m",
            self.capture_height_above_surface_m,
            "at most the paper's threshold 2r above the surface, so every ejected grain is logged",
        )?;

        if self.beds.is_empty() || self.beds.len() > MAX_BEDS {
            return Err(c.invalid(
                "bed",
                format!(
                    "has {} entries; give between 1 and {MAX_BEDS} [[bed]] tables",
                    self.beds.len()
                ),
            ));
        }
        for (i, bed) in self.beds.iter().enumerate() {
            let f = |name: &str| format!("bed[{i}].{name}");
            c.name(&f("name"), &bed.name, 32)?;
            if let Some(j) = self.beds[..i].iter().position(|b| b.name == bed.name) {
                return Err(c.invalid(
                    f("name"),
                    format!(
                        "{:?} repeats `bed[{j}].name`: bed names must be distinct",
                        bed.name
                    ),
                ));
            }
            let d_cm = 2.0 * p.radius * 100.0;
            match &bed.source {
                BedSource::Rp {
                    grains,
                    box_cm,
                    seed,
                } => {
                    self.check_box(&c, i, *box_cm)?;
                    let layer = (((box_cm / d_cm).powi(2) + 1e-9).floor() as u64).max(1);
                    c.int(
                        &IntRange::new(layer, ranges::MAX_RP_GRAINS),
                        &f("grains"),
                        (*grains).into(),
                        &format!(
                            "at least one layer of grains, (box / d)^2, in the {} cm box",
                            num(*box_cm)
                        ),
                    )?;
                    c.int(&ranges::SEED, &f("seed"), *seed, "")?;
                }
                BedSource::Fcc { layers, box_cm } => {
                    self.check_box(&c, i, *box_cm)?;
                    c.int(&ranges::FCC_LAYERS, &f("layers"), (*layers).into(), "")?;
                }
                BedSource::File { path } => {
                    if path.trim().is_empty() {
                        return Err(c.invalid(f("path"), "is empty; name a bed file"));
                    }
                }
            }
        }
        self.check_launches(&c)
    }

    /// A built bed's box must hold the incident circle (radius 3 grain diameters,
    /// paper Sect. 2.4) with a grain radius to spare on each side: 14 r.
    fn check_box(&self, c: &Check, i: usize, box_cm: f64) -> Result<(), JobError> {
        // Rounded to 1e-9 cm so that 14 x 0.005 m reads as the 7 cm it means.
        let lo = (14.0 * self.params.radius * 100.0 * 1e9).round() / 1e9;
        c.range_because(
            &Range::new(End::Closed(lo), End::Closed(ranges::MAX_BOX_CM), "cm"),
            &format!("bed[{i}].box_cm"),
            box_cm,
            "the incident circle, radius 3 grain diameters, must fit with a grain radius to spare",
        )?;
        let bp = self.bed_params_for(box_cm / 100.0);
        bp.validate().map_err(|e| JobError::OutOfRange {
            file: self.source.clone(),
            field: format!("bed[{i}].box_cm (params.{})", e.field),
            value: num(e.value),
            allowed: e.allowed.to_string(),
        })
    }

    /// Every launch of the sweep must start inside its bed's box (checked last, so
    /// the other errors of a job come first).
    fn check_launches(&self, c: &Check) -> Result<(), JobError> {
        for (i, bed) in self.beds.iter().enumerate() {
            let Some(side) = bed.box_side_m() else {
                continue;
            };
            let bp = self.bed_params_for(side);
            for &v in &self.speeds_m_s {
                for &a in &self.angles_deg {
                    crate::impact::check_launch_fits(&bp, v, a)
                        .map_err(|m| c.invalid(format!("bed[{i}].box_cm"), m))?;
                }
            }
        }
        Ok(())
    }

    fn bed_params_for(&self, box_side: f64) -> Params {
        Params {
            box_side,
            ..self.params.clone()
        }
    }

    /// The model of bed `bed` (the job's params with the bed's box); `None` for a bed
    /// file, whose box is in the file.
    pub fn bed_params(&self, bed: &BedSpec) -> Option<Params> {
        bed.box_side_m().map(|b| self.bed_params_for(b))
    }

    /// The file a `kind = "file"` bed reads: its path, relative paths taken from the
    /// job file's folder.
    pub fn bed_file_path(&self, bed: &BedSpec) -> Option<PathBuf> {
        match &bed.source {
            BedSource::File { path } => {
                let p = Path::new(path);
                Some(if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    self.source.parent().unwrap_or(Path::new("")).join(p)
                })
            }
            _ => None,
        }
    }

    /// A key for caching a built bed: `rp-` or `fcc-` and 16 hex digits of a hash of
    /// the bed's spec (without its name) and the model it is built with, so two jobs
    /// asking for the same bed share it and any change to it gives a new key. For a
    /// bed file: `file-` and a hash of its path as written.
    pub fn bed_key(&self, bed: &BedSpec) -> String {
        let mut s = String::new();
        match &bed.source {
            BedSource::Rp {
                grains,
                box_cm,
                seed,
            } => s += &format!("rp grains={grains} box_cm={box_cm:?} seed={seed}"),
            BedSource::Fcc { layers, box_cm } => {
                s += &format!("fcc layers={layers} box_cm={box_cm:?}")
            }
            BedSource::File { path } => s += &format!("file path={path}"),
        }
        if let Some(p) = self.bed_params(bed) {
            s += &serde_json::to_string(&p).expect("params serialise");
        }
        let h = fnv1a128(s.as_bytes());
        format!("{}-{:016x}", bed.kind().as_str(), (h >> 64) as u64)
    }

    // ------------------------------------------------------------------------------
    // Normalised form, fingerprint, diff.

    fn to_file(&self) -> JobFile {
        let p = &self.params;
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
            bed: self
                .beds
                .iter()
                .map(|b| {
                    let mut f = BedFile {
                        name: b.name.clone(),
                        kind: b.kind(),
                        grains: None,
                        layers: None,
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
                        BedSource::Fcc { layers, box_cm } => {
                            f.layers = Some(*layers);
                            f.box_cm = Some(*box_cm);
                        }
                        BedSource::File { path } => f.path = Some(path.clone()),
                    }
                    f
                })
                .collect(),
            impact: ImpactFile {
                max_time_s: Some(self.impact.max_time_s),
                ke_stop_fraction: Some(self.impact.ke_stop_fraction),
                mode: Some(self.impact.mode),
                steps_per_contact: self.impact.steps_per_contact,
                sleep_speed_m_s: self.impact.sleep_speed_m_s,
            },
            params: ParamsFile {
                radius: Some(p.radius),
                mass: Some(p.mass),
                k_n: Some(p.k_n),
                restitution: Some(p.restitution),
                gravity: Some(p.gravity),
                wall_height: Some(p.wall_height),
                dt: Some(p.dt),
                skin: Some(p.skin),
            },
        }
    }

    /// The normalised job as JSON: every field, every default filled in, the names of
    /// the job file. What the fingerprint hashes and what a log's metadata can carry.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self.to_file()).expect("a job serialises")
    }

    /// The normalised job as TOML (every default written out). Parsing it gives a job
    /// with the same fingerprint.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.to_file()).expect("a job serialises")
    }

    /// 32 hex digits (FNV-1a 128) of the normalised job: equal for files that differ
    /// only in comments, layout, key order, number spelling (`25` or `25.0`) or in
    /// spelling out a default; different for any change of value. Not a security
    /// hash: it detects edits, not forgeries.
    pub fn fingerprint(&self) -> String {
        let canonical = format!(
            "{FINGERPRINT_VERSION}\n{}",
            serde_json::to_string(&self.to_file()).expect("a job serialises")
        );
        format!("{:032x}", fnv1a128(canonical.as_bytes()))
    }

    /// The fields in which `other` differs from `self`, one line each, as
    /// `` `field`: old -> new `` (`` `bed[1].grains`: 32768 -> 2000 ``); empty when the
    /// fingerprints agree. For refusing a changed job against an existing run.
    pub fn diff(&self, other: &Job) -> Vec<String> {
        let mut out = Vec::new();
        diff_values("", &self.to_json(), &other.to_json(), &mut out);
        out
    }

    /// The plan: ensembles, shards, impact ids and seeds (see [`plan`]). A pure
    /// function of the job.
    pub fn plan(&self) -> Plan {
        let beds: Vec<&str> = self.beds.iter().map(|b| b.name.as_str()).collect();
        plan::build(
            &self.name,
            self.fingerprint(),
            self.seed,
            &beds,
            &self.speeds_m_s,
            &self.angles_deg,
            self.impacts_per_ensemble,
            self.shard_size,
        )
    }
}

impl fmt::Display for Job {
    /// One line: name, sweep size and fingerprint.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "job {}: {} beds x {} speeds x {} angles x {} impacts ({} per shard), fingerprint {}",
            self.name,
            self.beds.len(),
            self.speeds_m_s.len(),
            self.angles_deg.len(),
            self.impacts_per_ensemble,
            self.shard_size,
            self.fingerprint()
        )
    }
}

/// FNV-1a 128 (stable, written out here).
fn fnv1a128(bytes: &[u8]) -> u128 {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for &b in bytes {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013B);
    }
    h
}

fn render(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Null => "(absent)".into(),
        Value::Number(n) => match n.as_f64() {
            Some(f) if !n.is_u64() && !n.is_i64() => num(f),
            _ => n.to_string(),
        },
        Value::String(s) => format!("{s:?}"),
        Value::Bool(b) => b.to_string(),
        Value::Array(a) => format!("[{}]", a.iter().map(render).collect::<Vec<_>>().join(", ")),
        Value::Object(o) => format!(
            "{{{}}}",
            o.iter()
                .map(|(k, v)| format!("{k} = {}", render(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn diff_values(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value;
    if a == b {
        return;
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            // Sorted, whatever serde_json's map order (it depends on a crate feature).
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                diff_values(
                    &p,
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    out,
                );
            }
        }
        (Value::Array(x), Value::Array(y)) if x.iter().chain(y).any(Value::is_object) => {
            for i in 0..x.len().max(y.len()) {
                diff_values(
                    &format!("{path}[{i}]"),
                    x.get(i).unwrap_or(&Value::Null),
                    y.get(i).unwrap_or(&Value::Null),
                    out,
                );
            }
        }
        _ => out.push(format!("`{path}`: {} -> {}", render(a), render(b))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn numbers_read_as_written() {
        assert_eq!(round_down_3(8.930702400394243e-7), 8.93e-7);
        assert_eq!(round_down_3(2.679e-5), 2.67e-5);
        assert_eq!(num(round_down_3(123456.0)), "123000");
    }

    #[test]
    fn a_job_without_pins_keeps_its_fingerprint() {
        // The value the engine of session 6 (commit 3b66edf) wrote into a run directory
        // for MINIMAL: a change of the normalised form that altered it would make every
        // existing run directory refuse its own job on resume.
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
    fn bed_key_ignores_the_name_and_follows_the_model() {
        let a = job(MINIMAL).unwrap();
        let mut b = a.clone();
        b.beds[0].name = "other".into();
        assert_eq!(a.bed_key(&a.beds[0]), b.bed_key(&b.beds[0]));
        b.params.k_n = 2e9;
        assert_ne!(a.bed_key(&a.beds[0]), b.bed_key(&b.beds[0]));
        assert!(a.bed_key(&a.beds[0]).starts_with("rp-"));
    }
}
