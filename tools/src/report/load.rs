//! Reading a run's logs into analysed impacts grouped by ensemble, optionally with
//! ejection recomputed at another threshold height.

use std::collections::HashMap;
use std::time::Instant;

use crate::data::{bed_kind, for_each_impact, Physics, ShardInfo, ShardState, Source};
use crate::impact::{analyze, ImpactAnalysis};
use crate::observables::{self, Ensemble};
use crate::rethreshold::{rethreshold, Agreement};
use crate::BadInput;

/// What to load.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub salvage: bool,
    /// Recompute ejection at this height (m) above the surface from the trajectories.
    pub z_th_above_surface: Option<f64>,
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
    pub job_fingerprint: Option<String>,
    pub read_seconds: f64,
}

impl Loaded {
    pub fn impacts(&self) -> usize {
        self.ensembles.iter().map(|e| e.impacts.len()).sum()
    }
    pub fn bytes(&self) -> u64 {
        self.shards.iter().map(|s| s.bytes).sum()
    }
}

/// Reads the logs of `source` and analyses every impact.
pub fn load(source: &Source, opts: &LoadOptions) -> Result<Loaded, BadInput> {
    let started = Instant::now();
    let mut physics: Option<Physics> = None;
    let mut kinds: HashMap<String, String> = HashMap::new();
    let mut analyses: Vec<ImpactAnalysis> = Vec::new();
    let mut check = opts.z_th_above_surface.map(|_| Agreement::default());
    let mut heights: Vec<f64> = Vec::new();
    let mut unresolved = 0;
    let mut extrapolated = 0;
    let mut fingerprint = None;
    let (shards, _) = for_each_impact(source, opts.salvage, |path, li| {
        let p = Physics::from_job_meta(&li.job_meta).ok_or_else(|| {
            BadInput(format!(
                "{}: the job meta lacks params.mass/radius/gravity",
                path.display()
            ))
        })?;
        match physics {
            None => physics = Some(p),
            Some(q) if q != p => {
                return Err(BadInput(format!(
                    "{}: grain parameters {p:?} differ from the other logs' {q:?}; report runs of one model together",
                    path.display()
                )))
            }
            _ => {}
        }
        if fingerprint.is_none() {
            fingerprint = li.job_meta["fingerprint"].as_str().map(str::to_string);
        }
        let s = &li.record.setup;
        kinds
            .entry(s.bed.clone())
            .or_insert_with(|| bed_kind(&li.job_meta, &s.bed));
        let own = s.z_th - s.surface;
        let record = match opts.z_th_above_surface {
            None => {
                heights.push(own);
                li.record.clone()
            }
            Some(h) => {
                let capture = s.capture_height - s.surface;
                // 1e-12 m: rounding of the surface subtraction, far below any height.
                if h < capture - 1e-12 {
                    return Err(BadInput(format!(
                        "{}: --z-th-above-surface {h} m is below the capture height of impact {} ({capture} m above the surface): grains below it are not logged; allowed range [{capture}, inf) m",
                        path.display(),
                        s.impact_index
                    )));
                }
                heights.push(h);
                let g = p.gravity_m_s2;
                let at_own = rethreshold(&li.record, &li.frames, own, g);
                if let Some(c) = check.as_mut() {
                    c.add(&li.record, &at_own);
                }
                let re = if (h - own).abs() < 1e-12 {
                    at_own
                } else {
                    rethreshold(&li.record, &li.frames, h, g)
                };
                unresolved += re.unresolved;
                extrapolated += re
                    .ejections
                    .iter()
                    .filter(|r| r.method == crate::rethreshold::Method::Extrapolated)
                    .count();
                re.record
            }
        };
        analyses.push(analyze(&record, p.mass_kg));
        Ok(())
    })?;
    let physics = physics.ok_or_else(|| {
        BadInput(format!(
            "{}: no complete impact in the logs ({} shard files read)",
            source.describe(),
            shards
                .iter()
                .filter(|s| s.state != ShardState::Missing)
                .count()
        ))
    })?;
    heights.sort_by(f64::total_cmp);
    let h = heights[heights.len() / 2];
    let ensembles = observables::ensembles(analyses, |b| {
        kinds.get(b).cloned().unwrap_or_else(|| "file".into())
    });
    Ok(Loaded {
        source: source.describe(),
        shards,
        physics,
        ensembles,
        threshold_height_m: h,
        rethresholded: opts.z_th_above_surface.is_some(),
        check,
        unresolved,
        extrapolated,
        job_fingerprint: fingerprint,
        read_seconds: started.elapsed().as_secs_f64(),
    })
}
