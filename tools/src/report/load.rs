//! Reading a run's logs into analysed impacts grouped by ensemble, optionally with
//! ejection recomputed at another threshold height.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use splash_format::log::LoggedImpact;
use splash_format::meta::JobMeta;
use splash_format::record::ImpactRecord;

use crate::analyse::impact::{analyze_logged, ImpactAnalysis};
use crate::analyse::landing::first_splash;
use crate::analyse::observables::{self, Ensemble};
use crate::analyse::rethreshold::{rethreshold, Agreement};
use crate::read::job::{bed_kind, job_meta, Physics};
use crate::read::logs::{for_each_impact, ShardInfo, ShardState, Source};
use crate::BadInput;

/// What to load.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub salvage: bool,
    /// Recompute ejection at this height (m) above the surface from the trajectories.
    pub z_th_above_surface: Option<f64>,
    /// Count only the ejecta of each impact's first splash, those before the incident
    /// grain lands again ([`crate::analyse::landing::first_splash`]).
    pub first_splash_only: bool,
}

/// Which impact an analysis is of: its ensemble (bed, V_I and theta_I by their bits)
/// and its index there.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ImpactKey {
    bed: String,
    speed_bits: u64,
    angle_bits: u64,
    index: u32,
}

impl ImpactKey {
    pub fn of(a: &ImpactAnalysis) -> Self {
        ImpactKey {
            bed: a.bed.clone(),
            speed_bits: a.speed_m_s.to_bits(),
            angle_bits: a.angle_deg.to_bits(),
            index: a.impact_index,
        }
    }
}

/// What `first_splash_only` left out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SecondSplash {
    pub ejecta: usize,
    pub impacts: usize,
}

/// One bed's heights over its impacts, medians of the records' (m).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BedHeights {
    pub bed: String,
    /// The mean surface around the collision.
    pub surface_m: f64,
    /// z_th and the capture height above that surface.
    pub threshold_above_surface_m: f64,
    pub capture_above_surface_m: f64,
}

/// Everything read from the logs.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub source: String,
    pub shards: Vec<ShardInfo>,
    pub physics: Physics,
    pub ensembles: Vec<Ensemble>,
    /// The threshold height above the surface the observables use (m).
    pub threshold_height_m: f64,
    /// Whether ejection was recomputed from the trajectories.
    pub rethresholded: bool,
    /// The recomputation at the runner's own height against the logged events (only
    /// when re-thresholding).
    pub check: Option<Agreement>,
    /// Impacts whose first trajectory sample was already above the new threshold and
    /// could not be resolved (see `rethreshold`).
    pub unresolved: usize,
    pub extrapolated: usize,
    /// With `first_splash_only`: the ejecta left out (those after the incident grain's
    /// second landing) and the impacts they were in.
    pub second_splash: Option<SecondSplash>,
    pub job_fingerprint: Option<String>,
    /// The job meta of the first log read (every log of a run carries the same job).
    pub job_meta: Option<JobMeta>,
    /// Each build that wrote some of the logs, as `VERSION commit COMMIT`, sorted: a
    /// sweep stopped and resumed by another build has more than one.
    pub builds: Vec<String>,
    /// The run directory, when the logs came from one.
    pub run_dir: Option<PathBuf>,
    /// Each bed's heights, as logged (before any re-threshold).
    pub bed_heights: Vec<BedHeights>,
    pub read_seconds: f64,
    /// The log file each impact was read from.
    pub files: HashMap<ImpactKey, PathBuf>,
}

impl Loaded {
    pub fn impacts(&self) -> usize {
        self.ensembles.iter().map(|e| e.impacts.len()).sum()
    }
    /// Impacts the plan expects in all shards, where every shard knows its plan (run
    /// directories); None for loose logs.
    pub fn planned(&self) -> Option<usize> {
        self.shards
            .iter()
            .map(|s| s.planned.map(|p| p as usize))
            .sum()
    }
    /// "partial: N of M planned impacts" while the run holds fewer impacts than its
    /// plan: every document and figure made from such a run says so.
    pub fn partial_label(&self) -> Option<String> {
        let (have, planned) = (self.impacts(), self.planned()?);
        (have < planned).then(|| format!("partial: {have} of {planned} planned impacts"))
    }
    pub fn bytes(&self) -> u64 {
        self.shards.iter().map(|s| s.bytes).sum()
    }
    /// The log file impact `a` was read from.
    pub fn file_of(&self, a: &ImpactAnalysis) -> Option<&Path> {
        self.files.get(&ImpactKey::of(a)).map(PathBuf::as_path)
    }
}

/// Reads the logs of `source` and analyses every impact.
pub fn load(source: &Source, opts: &LoadOptions) -> Result<Loaded, BadInput> {
    let started = Instant::now();
    let mut reading = Reading::new(opts);
    let (shards, _) = for_each_impact(source, opts.salvage, |path, li| reading.add(path, &li))?;
    let physics = reading.physics.ok_or_else(|| {
        BadInput(format!(
            "{}: no complete impact in the logs ({} shard files read)",
            source.describe(),
            shards
                .iter()
                .filter(|s| s.state != ShardState::Missing)
                .count()
        ))
    })?;
    let mut heights = reading.heights;
    heights.sort_by(f64::total_cmp);
    let h = heights[heights.len() / 2];
    let kinds = reading.kinds;
    let files = reading.files;
    let bed_heights = medians(reading.bed_heights);
    let ensembles = observables::ensembles(reading.analyses, |b| {
        kinds.get(b).cloned().unwrap_or_else(|| "file".into())
    });
    Ok(Loaded {
        source: source.describe(),
        shards,
        physics,
        ensembles,
        threshold_height_m: h,
        rethresholded: opts.z_th_above_surface.is_some(),
        check: reading.check,
        unresolved: reading.unresolved,
        extrapolated: reading.extrapolated,
        second_splash: reading.second_splash,
        job_fingerprint: reading.fingerprint,
        job_meta: reading.job_meta,
        builds: reading.builds.into_iter().collect(),
        run_dir: match source {
            Source::RunDir(d) => Some(d.clone()),
            Source::Files(_) => None,
        },
        bed_heights,
        read_seconds: started.elapsed().as_secs_f64(),
        files,
    })
}

/// Each bed's median heights from its impacts' (surface, z_th, capture height).
fn medians(by_bed: std::collections::BTreeMap<String, Vec<[f64; 3]>>) -> Vec<BedHeights> {
    by_bed
        .into_iter()
        .map(|(bed, v)| {
            let med = |k: usize| {
                let mut x: Vec<f64> = v.iter().map(|h| h[k]).collect();
                crate::analyse::stats::median(&mut x).unwrap_or(f64::NAN)
            };
            BedHeights {
                bed,
                surface_m: med(0),
                threshold_above_surface_m: med(1),
                capture_above_surface_m: med(2),
            }
        })
        .collect()
}

/// What `load` gathers impact by impact.
struct Reading<'o> {
    opts: &'o LoadOptions,
    physics: Option<Physics>,
    kinds: HashMap<String, String>,
    analyses: Vec<ImpactAnalysis>,
    check: Option<Agreement>,
    heights: Vec<f64>,
    unresolved: usize,
    extrapolated: usize,
    second_splash: Option<SecondSplash>,
    fingerprint: Option<String>,
    job_meta: Option<JobMeta>,
    builds: std::collections::BTreeSet<String>,
    bed_heights: std::collections::BTreeMap<String, Vec<[f64; 3]>>,
    files: HashMap<ImpactKey, PathBuf>,
    /// The `[[setting]]` of the first log read that names one.
    setting: Option<String>,
}

impl<'o> Reading<'o> {
    fn new(opts: &'o LoadOptions) -> Self {
        Reading {
            opts,
            physics: None,
            kinds: HashMap::new(),
            analyses: Vec::new(),
            check: opts.z_th_above_surface.map(|_| Agreement::default()),
            heights: Vec::new(),
            unresolved: 0,
            extrapolated: 0,
            second_splash: opts.first_splash_only.then(SecondSplash::default),
            fingerprint: None,
            job_meta: None,
            builds: Default::default(),
            bed_heights: Default::default(),
            files: HashMap::new(),
            setting: None,
        }
    }

    /// Refuses the logs of a second setting: the settings of a job ran the same
    /// impacts, and one ensemble of two settings' would count each impact twice.
    fn one_setting(&mut self, path: &Path, meta: &JobMeta) -> Result<(), BadInput> {
        let Some(s) = meta.setting.as_deref() else {
            return Ok(());
        };
        match &self.setting {
            None => self.setting = Some(s.to_string()),
            Some(first) if first != s => {
                return Err(BadInput(format!(
                    "{}: a log of setting `{s}` among logs of setting `{first}`: the settings \
                     ran the same impacts; compare them with `splash-tools compare RUN_DIR \
                     --baseline NAME`, or report one setting's logs (RUN_DIR/*_s-NAME/*.mcap)",
                    path.display()
                )))
            }
            Some(_) => {}
        }
        Ok(())
    }

    /// Analyses one impact, at the logged threshold or the requested one.
    fn add(&mut self, path: &Path, li: &LoggedImpact) -> Result<(), BadInput> {
        let meta = job_meta(path, li)?;
        self.one_setting(path, &meta)?;
        let p = self.physics_of(path, &meta)?;
        if self.fingerprint.is_none() {
            self.fingerprint.clone_from(&meta.fingerprint);
        }
        self.builds.insert(meta.build());
        let s = &li.record.setup;
        self.bed_heights.entry(s.bed.clone()).or_default().push([
            s.surface,
            s.z_th - s.surface,
            s.capture_height - s.surface,
        ]);
        self.kinds
            .entry(s.bed.clone())
            .or_insert_with(|| bed_kind(&meta.job, &s.bed));
        if self.job_meta.is_none() {
            self.job_meta = Some(meta);
        }
        let own = s.z_th - s.surface;
        let record = match self.opts.z_th_above_surface {
            None => {
                self.heights.push(own);
                li.record.clone()
            }
            Some(h) => self.rethresholded(path, li, own, h, p.gravity_m_s2)?,
        };
        let record = match self.second_splash.as_mut() {
            None => record,
            Some(left) => {
                let (first, n) = first_splash(&record, &li.frames, &p);
                left.ejecta += n;
                left.impacts += usize::from(n > 0);
                first
            }
        };
        let analysis = analyze_logged(&record, &li.frames, &p);
        self.files
            .insert(ImpactKey::of(&analysis), path.to_path_buf());
        self.analyses.push(analysis);
        Ok(())
    }

    /// The grain parameters of `li`'s job, which every log must share.
    fn physics_of(&mut self, path: &Path, meta: &JobMeta) -> Result<Physics, BadInput> {
        let p = Physics::of_log(path, meta)?;
        match self.physics {
            None => self.physics = Some(p),
            Some(q) if q != p => {
                return Err(BadInput(format!(
                    "{}: grain parameters {p:?} differ from the other logs' {q:?}; report runs of one model together",
                    path.display()
                )))
            }
            _ => {}
        }
        Ok(p)
    }

    /// `li`'s record with ejection recomputed at `h` above the surface; checks the
    /// recomputation at the logged height `own` against the logged events.
    fn rethresholded(
        &mut self,
        path: &Path,
        li: &LoggedImpact,
        own: f64,
        h: f64,
        g: f64,
    ) -> Result<ImpactRecord, BadInput> {
        let s = &li.record.setup;
        let capture = s.capture_height - s.surface;
        // 1e-12 m: rounding of the surface subtraction, far below any height.
        if h < capture - 1e-12 {
            return Err(BadInput(format!(
                "{}: --z-th-above-surface {h} m is below the capture height of impact {} ({capture} m above the surface): grains below it are not logged; allowed range [{capture}, inf) m",
                path.display(),
                s.impact_index
            )));
        }
        self.heights.push(h);
        let at_own = rethreshold(&li.record, &li.frames, own, g);
        if let Some(c) = self.check.as_mut() {
            c.add(&li.record, &at_own);
        }
        let re = if (h - own).abs() < 1e-12 {
            at_own
        } else {
            rethreshold(&li.record, &li.frames, h, g)
        };
        self.unresolved += re.unresolved;
        self.extrapolated += re
            .ejections
            .iter()
            .filter(|r| r.method == crate::analyse::rethreshold::Method::Extrapolated)
            .count();
        Ok(re.record)
    }
}
