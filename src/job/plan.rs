//! The plan: what a job runs, as a pure function of the job.
//!
//! Plan order (fixed, the order shards are listed and split across array tasks):
//! ensembles are beds in the job file's order, then speeds in the file's order, then
//! angles in the file's order, then the `[[setting]]` tables in the file's order
//! (settings vary fastest; a job without settings has one ensemble per angle). Each ensemble holds
//! `impacts_per_ensemble` impacts, indices 0.., cut into shards of `shard_size`
//! contiguous indices (the last may be shorter).
//!
//! Run order ([`SweepPlan::run_order`], the order a process takes its shards in):
//! breadth-first across ensembles, shard 0 of every ensemble in plan order, then shard 1
//! of every ensemble, and so on, so that a sweep stopped at any point holds about the
//! same number of impacts in every ensemble.
//!
//! Seeds: every impact's seed is [`impact_seed`] of (job seed, bed name, speed bits,
//! angle bits, impact index), so it does not depend on the shard size, on the shard an
//! impact falls in, on the order of the lists, on which array task runs it, or on the
//! setting: every setting runs the same impacts, which pair by seed.

use serde::Serialize;
use std::fmt;

use super::ImpactSettings;
use crate::impact::{ImpactOptions, Shortcuts};
use std::hash::{Hash, Hasher};
use std::ops::Range;

/// SplitMix64's output function (Steele, Lea and Flood 2014): a bijective 64-bit mixer
/// with full avalanche. Stable: it is written out here, not taken from a library.
pub const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a 64 over the bytes: a stable hash of a name (std's `DefaultHasher` is not
/// stable across Rust releases, so it must never feed a seed).
pub const fn name_hash(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

/// Domain tag of the per-impact stream ("SPLASH", stream 1): a later stream derived
/// from the job seed for another purpose takes another tag, so the two never coincide.
pub const IMPACT_STREAM: u64 = 0x5350_4C41_5348_0001;

/// The seed of one impact:
/// `h = splitmix64(job_seed ^ IMPACT_STREAM)`, then `h = splitmix64(h ^ w)` for w in
/// (FNV-1a 64 of the bed name's UTF-8 bytes, speed.to_bits(), angle_deg.to_bits(),
/// index), in that order. `25` and `25.0` in a job file are the same f64, so the same
/// seed. This function is pinned by a test: changing it changes every result.
pub fn impact_seed(job_seed: u64, bed: &str, speed: f64, angle_deg: f64, index: u32) -> u64 {
    let mut h = splitmix64(job_seed ^ IMPACT_STREAM);
    for w in [
        name_hash(bed.as_bytes()),
        speed.to_bits(),
        angle_deg.to_bits(),
        u64::from(index),
    ] {
        h = splitmix64(h ^ w);
    }
    h
}

/// Id of an ensemble (the run directory's folder name; the format crate's).
pub use splash_format::rundir::ensemble_id;

/// Id of the ensemble of (bed, speed, angle) under a named setting:
/// `{ensemble_id}_s-{setting}` (`rp_v25_a90_s-default`). A setting's name holds no `_`,
/// so the id parses from the right, and distinct cells give distinct ids.
pub fn setting_ensemble_id(bed: &str, speed: f64, angle_deg: f64, setting: &str) -> String {
    format!("{}_s-{setting}", ensemble_id(bed, speed, angle_deg))
}

/// The identity of one impact. Equality and hashing compare the floats' bits (a
/// validated job holds no NaN, and its speeds and angles are positive).
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct ImpactId {
    /// Name of the bed spec.
    pub bed: String,
    /// Incident speed V_I in m/s.
    pub speed: f64,
    /// Incident angle theta_I above the horizontal in degrees.
    pub angle_deg: f64,
    /// Index of the impact inside its ensemble, 0-based.
    pub index: u32,
    /// The `[[setting]]` it runs under (None in a job without settings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setting: Option<String>,
}

impl ImpactId {
    /// The id of the ensemble this impact belongs to.
    pub fn ensemble_id(&self) -> String {
        match &self.setting {
            None => ensemble_id(&self.bed, self.speed, self.angle_deg),
            Some(s) => setting_ensemble_id(&self.bed, self.speed, self.angle_deg, s),
        }
    }

    /// This impact's seed under job seed `job_seed` ([`impact_seed`]): the same under
    /// every setting.
    pub fn seed(&self, job_seed: u64) -> u64 {
        impact_seed(job_seed, &self.bed, self.speed, self.angle_deg, self.index)
    }
}

impl PartialEq for ImpactId {
    fn eq(&self, o: &Self) -> bool {
        self.bed == o.bed
            && self.speed.to_bits() == o.speed.to_bits()
            && self.angle_deg.to_bits() == o.angle_deg.to_bits()
            && self.index == o.index
            && self.setting == o.setting
    }
}

impl Eq for ImpactId {}

impl Hash for ImpactId {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.bed.hash(state);
        self.speed.to_bits().hash(state);
        self.angle_deg.to_bits().hash(state);
        self.index.hash(state);
        self.setting.hash(state);
    }
}

/// `rp_v25_a90/impact-007` (at least three digits).
impl fmt::Display for ImpactId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/impact-{:03}", self.ensemble_id(), self.index)
    }
}

/// One impact of the plan: its id and its seed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct PlannedImpact {
    pub id: ImpactId,
    pub seed: u64,
}

/// A shard: contiguous impacts of one ensemble, run together and logged to one file.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Shard {
    /// `rp_v25_a90/shard-003`: the ensemble's folder and the shard's file stem.
    pub id: String,
    /// Index of the ensemble in [`SweepPlan::ensembles`].
    pub ensemble: usize,
    /// Index of the shard inside its ensemble.
    pub index: u32,
    /// The impacts, in index order.
    pub impacts: Vec<PlannedImpact>,
}

impl Shard {
    /// Impact indices [first, end) of this shard.
    pub fn range(&self) -> Range<u32> {
        let first = self.impacts.first().map_or(0, |i| i.id.index);
        first..first + self.impacts.len() as u32
    }

    /// The file stem inside the ensemble's folder: `shard-003`.
    pub fn file_stem(&self) -> &str {
        self.id.rsplit('/').next().unwrap_or(&self.id)
    }
}

/// One (bed, speed, angle) cell of the sweep, or (bed, speed, angle, setting) in a
/// job with settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedEnsemble {
    /// `rp_v25_a90` ([`ensemble_id`]), `rp_v25_a90_s-default` with a setting
    /// ([`setting_ensemble_id`]): the ensemble's folder name.
    pub id: String,
    /// Name of the bed spec, and its index in the job's beds.
    pub bed: String,
    pub bed_index: usize,
    /// Incident speed V_I in m/s and angle theta_I in degrees.
    pub speed: f64,
    pub angle_deg: f64,
    /// Number of impacts in the ensemble.
    pub impacts: u32,
    pub shards: Vec<Shard>,
    /// Index of its setting in [`SweepPlan::settings`] (None without settings).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub setting: Option<usize>,
}

/// A `[[setting]]` as planned: its name and what it means in this splash.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlannedSetting {
    pub name: String,
    /// The job's mode with the setting's overrides ([`super::Setting::shortcuts`]).
    pub shortcuts: Shortcuts,
}

/// A shard's place in the plan: `plan.ensembles[ensemble].shards[shard]`. Its `Ord` is
/// plan order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct ShardRef {
    pub ensemble: usize,
    pub shard: usize,
}

/// Sorts `shards` into run order (module docs): by shard index inside the ensemble,
/// then by ensemble.
pub fn sort_into_run_order(shards: &mut [ShardRef]) {
    shards.sort_unstable_by_key(|r| (r.shard, r.ensemble));
}

/// A bad `--shard-index I --shard-count N` pair.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PlanError {
    #[error("--shard-count 0 is outside the allowed range [1, inf)")]
    NoTasks,
    #[error("--shard-index {index} is outside the allowed range [0, {}] for --shard-count {count} (indices start at 0; SLURM: use $SLURM_ARRAY_TASK_ID with --array=0-{})", count - 1, count - 1)]
    IndexOutOfRange { index: u32, count: u32 },
}

/// Everything a job runs, in the fixed order of the module docs, with the impact
/// settings every impact shares.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepPlan {
    /// The job's name and fingerprint ([`crate::job::Job::fingerprint`]).
    pub job: String,
    pub fingerprint: String,
    pub ensembles: Vec<PlannedEnsemble>,
    /// The resolved settings of every impact ([`SweepPlan::impact_options`]); with
    /// `[[setting]]` tables, each setting's shortcuts replace `impact.shortcuts`.
    pub impact: ImpactSettings,
    /// The `[[setting]]` tables, in the file's order (empty without).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub settings: Vec<PlannedSetting>,
}

impl SweepPlan {
    /// The complete engine options of one planned impact: the shared settings, with
    /// the shortcuts of the impact's setting where it has one.
    pub fn impact_options(&self, planned: &PlannedImpact) -> ImpactOptions {
        let mut o = self.impact.options_for(planned);
        if let Some(name) = &planned.id.setting {
            o.shortcuts = self.setting_named(name).shortcuts.clone();
        }
        o
    }

    /// The setting of ensemble `e`, if the job has settings.
    pub fn setting_of(&self, e: usize) -> Option<&PlannedSetting> {
        self.ensembles[e].setting.map(|s| &self.settings[s])
    }

    /// The shortcuts the impacts of ensemble `e` run with.
    pub fn shortcuts_of(&self, e: usize) -> &Shortcuts {
        self.setting_of(e)
            .map_or(&self.impact.shortcuts, |s| &s.shortcuts)
    }

    fn setting_named(&self, name: &str) -> &PlannedSetting {
        self.settings
            .iter()
            .find(|s| s.name == name)
            .expect("a planned impact's setting is in its plan")
    }

    /// The shard `r` points at.
    pub fn shard(&self, r: ShardRef) -> &Shard {
        &self.ensembles[r.ensemble].shards[r.shard]
    }

    /// Every shard in plan order.
    pub fn shards(&self) -> impl Iterator<Item = (ShardRef, &Shard)> {
        self.ensembles.iter().enumerate().flat_map(|(e, ens)| {
            ens.shards.iter().enumerate().map(move |(s, shard)| {
                (
                    ShardRef {
                        ensemble: e,
                        shard: s,
                    },
                    shard,
                )
            })
        })
    }

    /// Every shard in run order (module docs): what one process without an array task
    /// runs, in the order its threads take them.
    pub fn run_order(&self) -> Vec<ShardRef> {
        let mut order: Vec<ShardRef> = self.shards().map(|(r, _)| r).collect();
        sort_into_run_order(&mut order);
        order
    }

    /// Every impact in plan order.
    pub fn impacts(&self) -> impl Iterator<Item = &PlannedImpact> {
        self.shards().flat_map(|(_, s)| s.impacts.iter())
    }

    pub fn shard_count(&self) -> usize {
        self.ensembles.iter().map(|e| e.shards.len()).sum()
    }

    pub fn impact_count(&self) -> usize {
        self.ensembles.iter().map(|e| e.impacts as usize).sum()
    }

    /// The shard with this id (`rp_v25_a90/shard-003`).
    pub fn find_shard(&self, id: &str) -> Option<ShardRef> {
        self.shards().find(|(_, s)| s.id == id).map(|(r, _)| r)
    }

    /// The shards array task `index` of `count` runs (SLURM: `$SLURM_ARRAY_TASK_ID`
    /// of an array `--array=0-(count-1)`): round-robin over the plan order, shard k
    /// going to task k mod count. Round-robin rather than blocks because ensembles
    /// differ in cost (40 m/s against 10 m/s, RP against FCC) and an ensemble's shards
    /// are adjacent in plan order, so blocks would hand one task all the dear shards.
    /// Over the tasks 0..count the lists are disjoint and cover every shard once; a task
    /// beyond the shard count gets an empty list. The list is in plan order; the runner
    /// takes it in run order ([`sort_into_run_order`]).
    pub fn for_array_task(&self, index: u32, count: u32) -> Result<Vec<ShardRef>, PlanError> {
        if count == 0 {
            return Err(PlanError::NoTasks);
        }
        if index >= count {
            return Err(PlanError::IndexOutOfRange { index, count });
        }
        Ok(self
            .shards()
            .enumerate()
            .filter(|(k, _)| *k as u64 % u64::from(count) == u64::from(index))
            .map(|(_, (r, _))| r)
            .collect())
    }
}

/// Builds the plan of ensembles and shards (see the module docs for the order).
pub(crate) fn build(
    job_name: &str,
    fingerprint: String,
    job_seed: u64,
    beds: &[&str],
    speeds: &[f64],
    angles: &[f64],
    settings: &[PlannedSetting],
    impacts: u32,
    shard_size: u32,
    impact: ImpactSettings,
) -> SweepPlan {
    // Without settings, one ensemble per cell under no setting.
    let cells: Vec<Option<usize>> = match settings.len() {
        0 => vec![None],
        n => (0..n).map(Some).collect(),
    };
    let mut ensembles = Vec::new();
    for (bed_index, &bed) in beds.iter().enumerate() {
        for &speed in speeds {
            for &angle_deg in angles {
                for &setting in &cells {
                    let cell = ImpactId {
                        bed: bed.to_string(),
                        speed,
                        angle_deg,
                        index: 0,
                        setting: setting.map(|s| settings[s].name.clone()),
                    };
                    let ensemble = ensembles.len();
                    ensembles.push(PlannedEnsemble {
                        id: cell.ensemble_id(),
                        bed: bed.to_string(),
                        bed_index,
                        speed,
                        angle_deg,
                        impacts,
                        shards: shards_of(&cell, ensemble, job_seed, impacts, shard_size),
                        setting,
                    });
                }
            }
        }
    }
    SweepPlan {
        job: job_name.to_string(),
        fingerprint,
        ensembles,
        impact,
        settings: settings.to_vec(),
    }
}

/// The shards of the ensemble of `cell` (its index ignored), the `ensemble`-th of the
/// plan: `impacts` impacts cut into shards of `shard_size` contiguous indices.
fn shards_of(
    cell: &ImpactId,
    ensemble: usize,
    job_seed: u64,
    impacts: u32,
    shard_size: u32,
) -> Vec<Shard> {
    let size = shard_size.max(1);
    let ensemble_id = cell.ensemble_id();
    (0..impacts.div_ceil(size))
        .map(|s| {
            let first = s * size;
            let end = (first + size).min(impacts);
            Shard {
                id: format!("{ensemble_id}/shard-{s:03}"),
                ensemble,
                index: s,
                impacts: (first..end)
                    .map(|index| {
                        let id = ImpactId {
                            index,
                            ..cell.clone()
                        };
                        PlannedImpact {
                            seed: id.seed(job_seed),
                            id,
                        }
                    })
                    .collect(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // The reference generator's first outputs from state 0 (state += golden;
        // output = mix(state)): splitmix64(k * golden) for k = 0, 1, 2.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn fnv1a_matches_published_vectors() {
        assert_eq!(name_hash(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(name_hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(name_hash(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn ids_read_well() {
        assert_eq!(ensemble_id("rp", 25.0, 90.0), "rp_v25_a90");
        assert_eq!(ensemble_id("rp", 2.5, 10.0), "rp_v2.5_a10");
        let id = ImpactId {
            bed: "fcc".into(),
            speed: 40.0,
            angle_deg: 60.0,
            index: 7,
            setting: None,
        };
        assert_eq!(id.to_string(), "fcc_v40_a60/impact-007");
    }

    fn settings() -> ImpactSettings {
        ImpactSettings {
            capture_height_above_surface_m: 0.005,
            sample_interval_s: 5e-4,
            max_time_s: 0.2,
            ke_stop_fraction: 1e-3,
            shortcuts: crate::impact::Shortcuts::reference(),
            model: None,
            normal: Default::default(),
        }
    }

    #[test]
    fn run_order_is_breadth_first_and_holds_every_shard_once() {
        // 2 beds x 1 speed x 2 angles = 4 ensembles of 4 shards; shortened to 4, 1, 3
        // and 2 shards so that the ensembles differ in shard count.
        let mut p = build(
            "j",
            String::new(),
            1,
            &["rp", "fcc"],
            &[25.0],
            &[40.0, 90.0],
            &[],
            10,
            3,
            settings(),
        );
        for (e, keep) in [4, 1, 3, 2].into_iter().enumerate() {
            p.ensembles[e].shards.truncate(keep);
        }
        let order: Vec<(usize, usize)> = p
            .run_order()
            .iter()
            .map(|r| (r.ensemble, r.shard))
            .collect();
        let want = [
            (0, 0),
            (1, 0),
            (2, 0),
            (3, 0),
            (0, 1),
            (2, 1),
            (3, 1),
            (0, 2),
            (2, 2),
            (0, 3),
        ];
        assert_eq!(order, want);
        let mut plan_order: Vec<ShardRef> = p.shards().map(|(r, _)| r).collect();
        let mut sorted = p.run_order();
        sorted.sort();
        plan_order.sort();
        assert_eq!(sorted, plan_order, "every shard exactly once");
        // Any prefix holds per-ensemble counts that differ by at most one shard among
        // the ensembles that still have shards left.
        for k in 0..=order.len() {
            let mut counts = [0usize; 4];
            for &(e, _) in &order[..k] {
                counts[e] += 1;
            }
            let open: Vec<usize> = (0..4)
                .filter(|&e| counts[e] < p.ensembles[e].shards.len())
                .map(|e| counts[e])
                .collect();
            if let (Some(lo), Some(hi)) = (open.iter().min(), counts.iter().max()) {
                assert!(hi - lo <= 1, "prefix {k}: {counts:?}");
            }
        }
    }

    #[test]
    fn array_task_arguments_are_checked() {
        let p = build(
            "j",
            String::new(),
            1,
            &["rp"],
            &[10.0],
            &[90.0],
            &[],
            10,
            3,
            settings(),
        );
        assert_eq!(p.for_array_task(0, 0), Err(PlanError::NoTasks));
        let e = p.for_array_task(3, 3).unwrap_err();
        assert!(e.to_string().contains("allowed range [0, 2]"), "{e}");
        assert!(p.for_array_task(9, 10).unwrap().is_empty());
    }
}
