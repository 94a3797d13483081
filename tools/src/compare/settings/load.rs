//! Reading a run of a job with `[[setting]]` tables: every impact's analysis (the
//! tools' one definition, [`analyze_logged`]), its setting (the shard log's job meta),
//! its work (grain-steps, from the record) and its CPU seconds (the shard's checkpoint).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use splash_format::checkpoint::Checkpoint;
use splash_format::log::LoggedImpact;
use splash_format::record::ReachWatch;

use crate::analyse::impact::{analyze_logged, ImpactAnalysis};
use crate::read::job::{job_meta, Physics};
use crate::read::logs::{for_each_impact, Source};
use crate::BadInput;

/// One impact of one setting.
#[derive(Clone, Debug)]
pub struct SettingImpact {
    pub analysis: ImpactAnalysis,
    /// CPU seconds of the thread that ran it from its start (the checkpoint's), where
    /// one did.
    pub cpu_seconds: Option<f64>,
    /// Steps x mean grains integrated per step: the work, free of the machine's load.
    pub grain_steps: f64,
    /// When the reach rule would have acted, in an impact run on past it.
    pub run_on: Option<ReachWatch>,
}

/// The impacts of one (bed, speed, angle) cell under one setting, by index.
pub type Ensemble = BTreeMap<u32, SettingImpact>;

/// Everything read from a run of settings.
#[derive(Clone, Debug)]
pub struct SettingsRun {
    pub source: String,
    pub physics: Physics,
    /// Setting names in the job file's order.
    pub settings: Vec<String>,
    /// Cells (`rp_v25_a90`) in plan order.
    pub cells: Vec<String>,
    /// (cell, setting) -> its impacts.
    pub ensembles: BTreeMap<(String, String), Ensemble>,
    /// "partial: N of M planned impacts" while the run is short of its plan.
    pub partial: Option<String>,
}

/// Reads the run directory `dir`; a log without a setting in its job meta is refused
/// (a run of a job without `[[setting]]` tables has nothing to compare within it).
pub fn load(dir: &Path, salvage: bool) -> Result<SettingsRun, BadInput> {
    let source = Source::RunDir(dir.to_path_buf());
    let mut reading = Reading::default();
    let (shards, _) = for_each_impact(&source, salvage, |path, li| reading.add(path, li))?;
    let physics = reading.physics.ok_or_else(|| {
        BadInput(format!(
            "{}: no complete impact in the run's logs",
            dir.display()
        ))
    })?;
    let have: usize = shards.iter().map(|s| s.impacts).sum();
    let planned: Option<usize> = shards.iter().map(|s| s.planned.map(|p| p as usize)).sum();
    let partial = planned
        .filter(|&p| have < p)
        .map(|p| format!("partial: {have} of {p} planned impacts"));
    Ok(SettingsRun {
        source: source.describe(),
        physics,
        settings: reading.settings,
        cells: reading.cells,
        ensembles: reading.ensembles,
        partial,
    })
}

/// What `load` gathers impact by impact.
#[derive(Default)]
struct Reading {
    physics: Option<Physics>,
    settings: Vec<String>,
    cells: Vec<String>,
    ensembles: BTreeMap<(String, String), Ensemble>,
    /// The checkpoint of the last log read, and that log.
    checkpoint: Option<(PathBuf, Option<Checkpoint>)>,
}

impl Reading {
    fn add(&mut self, path: &Path, li: LoggedImpact) -> Result<(), BadInput> {
        let meta = job_meta(path, &li)?;
        let Some(setting) = meta.setting.clone() else {
            return Err(BadInput(format!(
                "{}: a log of a job without [[setting]] tables; compare two runs of the \
                 same impacts as `splash-tools compare A B`",
                path.display()
            )));
        };
        if self.settings.is_empty() {
            self.settings = job_settings(&meta.job);
        }
        if !self.settings.contains(&setting) {
            self.settings.push(setting.clone());
        }
        let p = Physics::of_log(path, &meta)?;
        match self.physics {
            None => self.physics = Some(p),
            Some(q) if q != p => {
                return Err(BadInput(format!(
                    "{}: grain parameters {p:?} differ from the other logs' {q:?}",
                    path.display()
                )))
            }
            _ => {}
        }
        let r = &li.record;
        let s = &r.setup;
        let cell = splash_format::rundir::ensemble_id(&s.bed, s.speed, s.angle_deg);
        if !self.cells.contains(&cell) {
            self.cells.push(cell.clone());
        }
        let impact = SettingImpact {
            analysis: analyze_logged(r, &li.frames, &p),
            cpu_seconds: self.cpu_seconds(path, s.impact_index, s.seed),
            grain_steps: r.steps as f64 * r.mean_active_grains,
            run_on: r.run_on,
        };
        self.ensembles
            .entry((cell, setting))
            .or_default()
            .insert(s.impact_index, impact);
        Ok(())
    }

    /// The CPU seconds the checkpoint beside `log` gives impact `index` of `seed`. A log
    /// without a readable checkpoint has none: costs are not part of the data.
    fn cpu_seconds(&mut self, log: &Path, index: u32, seed: u64) -> Option<f64> {
        if self.checkpoint.as_ref().is_none_or(|(p, _)| p != log) {
            let ckpt = Checkpoint::read(&splash_format::rundir::checkpoint_beside(log))
                .ok()
                .flatten();
            self.checkpoint = Some((log.to_path_buf(), ckpt));
        }
        let (_, ckpt) = self.checkpoint.as_ref()?;
        ckpt.as_ref()?
            .done
            .iter()
            .find(|d| d.index == index && d.seed == seed)?
            .cpu_seconds
    }
}

/// The setting names of the normalised job in a log's meta, in the file's order.
fn job_settings(job: &splash_format::meta::Job) -> Vec<String> {
    job.setting.iter().filter_map(|s| s.name.clone()).collect()
}
