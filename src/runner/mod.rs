//! The sweep runner: runs a job's shards in parallel, logs each shard to one MCAP file,
//! checkpoints after every impact, resumes, and stops cleanly on a signal.
//!
//! [`run`] does, in order: open (or create) the run directory, refusing one that holds
//! another job ([`crate::rundir`]); lock its share, refusing one that another
//! invocation runs ([`lock`]); check every checkpoint of the shards to run, refusing a
//! damaged one ([`crate::checkpoint`]); prepare each bed once per bed spec, cached under
//! `beds/` by [`Job::bed_key`]; run the shards in a rayon pool of `threads` threads,
//! each thread taking the next shard in run order (breadth-first across ensembles,
//! [`SweepPlan::run_order`]), impacts one after another inside a shard; write the
//! manifest, which records how the invocation ended whatever the path
//! ([`crate::rundir::InvocationState`]).
//!
//! # Granularity of resuming
//! An impact in flight saves its whole state ([`crate::impact::ImpactRun::save`]:
//! world, detector, frames so far) to `SHARD.impact-state` every `checkpoint_every_s`
//! wall seconds and when a signal comes, so a kill loses at most that much of it; a
//! resume continues it bit for bit. After each impact the shard's `.partial` log holds
//! it in a chunk of its own, the log is fsynced, the shard's checkpoint is replaced
//! atomically, and only then is the impact's state file removed (a state left behind
//! by a kill between those steps belongs to an earlier impact and is discarded). A
//! damaged state file stops the shard with an error naming it; it is never silently
//! replaced by a fresh start. A bed preparation saves its state the same way
//! (`beds/KEY.prep-state`) and resumes from it. A shard resumes with
//! [`crate::log::ShardWriter::resume`] from the complete impacts of its `.partial` log,
//! so nothing is lost or logged twice; payloads depend only on the job, so a resumed
//! shard is message for message the shard an
//! uninterrupted run writes.
//!
//! # Example
//! ```no_run
//! use splash::runner::{run, RunOptions};
//! let job = splash::job::Job::load(std::path::Path::new("jobs/smoke.toml")).unwrap();
//! let report = run(&job, &RunOptions::new("runs/smoke")).unwrap();
//! assert!(report.interrupted.is_none());
//! ```

mod beds;
mod error;
pub mod lock;
pub mod progress;
mod settings;
mod shard;

pub mod signals;
pub mod slurm;
pub mod status;

pub use error::{chain, RunError};
pub use settings::SETTINGS_FILE;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde_json::{json, Value};

use crate::checkpoint::Checkpoint;
use crate::job::{sort_into_run_order, Job, ShardRef, SweepPlan};
use crate::meta::JobMeta;
use crate::rundir::{self, Invocation, InvocationState, Manifest, RunDir};
use crate::store;
use crate::world;
use progress::{Progress, Workload};
use signals::Stop;

/// How to run a job.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The run directory.
    pub dir: PathBuf,
    /// Threads of the pool the shards (and the worlds inside them) run on.
    pub threads: usize,
    /// Run only array task `(index, count)`'s share of the shards.
    pub array_task: Option<(u32, u32)>,
    /// Set by signal handlers; checked before every impact.
    pub stop: Stop,
}

impl RunOptions {
    /// Every shard, on all cores, no signal handling.
    pub fn new(dir: impl Into<PathBuf>) -> RunOptions {
        RunOptions {
            dir: dir.into(),
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            array_task: None,
            stop: Stop::never(),
        }
    }
}

/// What a run did.
#[derive(Debug)]
pub struct RunReport {
    pub dir: PathBuf,
    /// Shards of this invocation's share, and how many were already finished.
    pub shards: usize,
    pub shards_skipped: usize,
    /// Impacts this invocation ran.
    pub impacts_run: usize,
    /// Shards that failed, with their errors (the others ran on).
    pub failures: Vec<(String, String)>,
    /// The signal that stopped the run, if one did.
    pub interrupted: Option<i32>,
    pub wall_seconds: f64,
}

/// The job metadata every shard log carries: the normalised job, its fingerprint, the
/// model settings its mode resolves to, the code version and the commit it was built
/// from (`build.rs`), and the tangential-contact option when on (a frictionless log
/// reads as before it). Nothing machine-dependent. Its keys are
/// [`JobMeta`]'s, the type the tools read it with.
pub fn job_meta(job: &Job) -> JobMeta<Value, Value> {
    JobMeta {
        job: job.to_json(),
        fingerprint: Some(job.fingerprint()),
        acceleration: Some(json!(job.impact.shortcuts())),
        splash_version: Some(env!("CARGO_PKG_VERSION").into()),
        splash_commit: Some(env!("SPLASH_COMMIT").into()),
        early_commit: None,
        model: job.model.as_ref().map(|m| json!(m)),
        setting: None,
    }
}

/// The job metadata of the shard logs of ensemble `e` of `plan`, as the log holds it:
/// [`job_meta`], with the setting's name under `setting` and its model settings as
/// `acceleration` where the job has `[[setting]]` tables (a job without is
/// [`job_meta`] alone).
pub fn ensemble_meta(job_meta: &JobMeta<Value, Value>, plan: &SweepPlan, e: usize) -> Value {
    let mut meta = job_meta.clone();
    if let Some(s) = plan.setting_of(e) {
        meta.acceleration = Some(json!(s.shortcuts));
        meta.setting = Some(s.name.clone());
    }
    meta.to_value()
}

/// Runs `job` (its share, with `opts.array_task`) in `opts.dir`. Errors before any
/// impact runs (a changed job, a damaged checkpoint, an unwritable directory) are
/// returned; failures of single shards are reported in [`RunReport::failures`]. Once
/// the run directory is open, its manifest records how this invocation ended.
pub fn run(job: &Job, opts: &RunOptions) -> Result<RunReport, RunError> {
    let started = Instant::now();
    let plan = job.plan();
    let mut share: Vec<ShardRef> = match opts.array_task {
        Some((i, n)) => plan.for_array_task(i, n)?,
        None => plan.shards().map(|(r, _)| r).collect(),
    };
    sort_into_run_order(&mut share);
    if opts.threads == 0 {
        return Err(RunError::NoThreads);
    }
    let dir = rundir::open_for(&opts.dir, job, &plan.impact.shortcuts)?;
    // Before the manifest, which records this invocation in place of the last.
    let lock = lock::acquire(&dir, opts.array_task)?;
    settings::pin(&dir, &plan)?;
    let mut manifest = new_manifest(job, &plan, opts);
    manifest.write(&dir)?;
    let outcome = run_share(job, opts, &plan, &share, &dir, lock.unlocked.as_deref());
    let statuses = status::collect(&dir, &manifest);
    let inv = &mut manifest.last_invocation;
    inv.impacts_done = statuses.iter().map(|e| e.impacts_done as usize).sum();
    let mut outcome = match outcome {
        Err(e) => {
            let state = if e.is_bad_input() {
                InvocationState::Refused
            } else {
                InvocationState::Failed
            };
            inv.end(state, Some(chain(&e)));
            // The error returned says more than a failed write of its record would.
            let _ = manifest.write(&dir);
            return Err(e);
        }
        Ok(o) => o,
    };
    inv.impact_wall_seconds = outcome.impact_wall_seconds;
    let interrupted = opts.stop.requested();
    let state = match (interrupted, outcome.failures.is_empty()) {
        (Some(sig), _) => InvocationState::Interrupted(signals::signal_name(sig)),
        (None, true) => InvocationState::Complete,
        (None, false) => InvocationState::Failed,
    };
    inv.end(state, None);
    if let Err(e) = manifest.write(&dir) {
        outcome.failures.push(("manifest".into(), chain(&e)));
    }
    Ok(RunReport {
        dir: dir.root.clone(),
        shards: share.len(),
        shards_skipped: outcome.shards_skipped,
        impacts_run: outcome.impacts_run,
        failures: outcome.failures,
        interrupted,
        wall_seconds: started.elapsed().as_secs_f64(),
    })
}

/// The manifest of this invocation as it starts: `running`.
fn new_manifest(job: &Job, plan: &SweepPlan, opts: &RunOptions) -> Manifest {
    let started_utc = rundir::utc_now();
    Manifest {
        format: rundir::MANIFEST_FORMAT.into(),
        version: rundir::MANIFEST_VERSION,
        job: job.name.clone(),
        fingerprint: plan.fingerprint.clone(),
        splash_version: env!("CARGO_PKG_VERSION").into(),
        beds: job
            .beds
            .iter()
            .map(|b| (b.name.clone(), job.bed_key(b)))
            .collect(),
        layout: rundir::layout_of(plan),
        last_invocation: Invocation {
            host: store::host_name(),
            pid: std::process::id(),
            threads: opts.threads,
            array_task: opts.array_task,
            started_utc: started_utc.clone(),
            updated_utc: started_utc,
            state: InvocationState::Running.to_string(),
            error: None,
            impacts_done: 0,
            impacts_total: plan.impact_count(),
            impact_wall_seconds: 0.0,
        },
    }
}

/// What running a share did, for the report and the manifest.
struct Outcome {
    shards_skipped: usize,
    impacts_run: usize,
    impact_wall_seconds: f64,
    failures: Vec<(String, String)>,
}

/// Every checkpoint of the share, which must be readable and of this job before
/// anything runs: a damaged one is reported, never replaced by a fresh start.
fn read_checkpoints(
    plan: &SweepPlan,
    share: &[ShardRef],
    dir: &RunDir,
) -> Result<BTreeMap<ShardRef, Option<Checkpoint>>, RunError> {
    let mut checkpoints = BTreeMap::new();
    for &r in share {
        let shard = plan.shard(r);
        let path = dir.shard_checkpoint(&shard.id);
        let c = Checkpoint::read(&path).map_err(|error| RunError::DamagedCheckpoint {
            error,
            log: dir.shard_log(&shard.id),
        })?;
        if let Some(c) = &c {
            if c.job_fingerprint != plan.fingerprint || c.shard != shard.id {
                return Err(RunError::ForeignCheckpoint {
                    path,
                    found_shard: c.shard.clone(),
                    found_job: c.job_fingerprint.clone(),
                    shard: shard.id.clone(),
                    job: plan.fingerprint.clone(),
                });
            }
        }
        checkpoints.insert(r, c);
    }
    Ok(checkpoints)
}

/// Impacts of the share, and how many of them are done (finished shards whole, the
/// others as their checkpoints say).
fn impact_counts(
    plan: &SweepPlan,
    share: &[ShardRef],
    todo: &[ShardRef],
    checkpoints: &BTreeMap<ShardRef, Option<Checkpoint>>,
) -> (usize, usize) {
    let total = share.iter().map(|&r| plan.shard(r).impacts.len()).sum();
    let done = share
        .iter()
        .map(|r| {
            if todo.contains(r) {
                checkpoints
                    .get(r)
                    .and_then(|c| c.as_ref())
                    .map_or(0, |c| c.done.len())
            } else {
                plan.shard(*r).impacts.len()
            }
        })
        .sum();
    (total, done)
}

/// The impacts of `share` left per ensemble (the shards in `todo` less what their
/// checkpoints hold) and the wall seconds of those the checkpoints time.
fn workload(
    plan: &SweepPlan,
    share: &[ShardRef],
    todo: &[ShardRef],
    checkpoints: &BTreeMap<ShardRef, Option<Checkpoint>>,
) -> Workload {
    let mut w = Workload::new(plan.ensembles.len());
    for r in share {
        let shard = plan.shard(*r);
        let done = checkpoints.get(r).and_then(|c| c.as_ref());
        for wall in done
            .iter()
            .flat_map(|c| c.done.iter().filter_map(|d| d.wall_seconds))
        {
            w.add_timed(shard.ensemble, wall, false);
        }
        if todo.contains(r) {
            let n = done.map_or(0, |c| c.done.len());
            w.add_left(shard.ensemble, shard.impacts.len().saturating_sub(n));
        }
    }
    w
}

/// Runs the shards of `share` not yet finished, in a pool of `opts.threads`.
fn run_share(
    job: &Job,
    opts: &RunOptions,
    plan: &SweepPlan,
    share: &[ShardRef],
    dir: &RunDir,
    unlocked: Option<&str>,
) -> Result<Outcome, RunError> {
    let checkpoints = read_checkpoints(plan, share, dir)?;
    let todo: Vec<ShardRef> = share
        .iter()
        .copied()
        .filter(|r| !dir.shard_log(&plan.shard(*r).id).exists())
        .collect();
    let skipped = share.len() - todo.len();
    // Finished shards whose checkpoint missed the last word (killed after the rename).
    for r in share.iter().filter(|r| !todo.contains(r)) {
        let c = checkpoints.get(r).cloned().flatten();
        if !c.as_ref().is_some_and(|c| c.finished) {
            shard::finished_checkpoint(dir, job, plan, *r, c.as_ref())?;
        }
    }
    let (impacts_total, impacts_done) = impact_counts(plan, share, &todo, &checkpoints);
    let workload = workload(plan, share, &todo, &checkpoints);
    let progress = Progress::new(impacts_total, impacts_done, workload, opts.threads);
    progress.line(&format!(
        "job {} in {}: {} of {} shards to run ({} finished), {} of {} impacts left, {} threads",
        job.name,
        dir.root.display(),
        todo.len(),
        share.len(),
        skipped,
        impacts_total - impacts_done,
        impacts_total,
        opts.threads
    ));
    if let Some(why) = unlocked {
        progress.line(why);
    }
    let ctx = Ctx {
        job,
        plan,
        dir,
        meta: job_meta(job),
        stop: &opts.stop,
        progress: &progress,
        wall: Mutex::new((0, 0.0)),
    };
    let results = world::in_pool(opts.threads, || run_shards(&ctx, &todo))
        .map_err(RunError::step("cannot start the thread pool".into()))??;
    progress.finish();
    let failures = results
        .iter()
        .filter_map(|(r, res)| {
            res.as_ref()
                .err()
                .map(|e| (plan.shard(*r).id.clone(), chain(e)))
        })
        .collect();
    let (impacts_run, wall) = *ctx.wall.lock().expect("wall lock");
    Ok(Outcome {
        shards_skipped: skipped,
        impacts_run,
        impact_wall_seconds: wall,
        failures,
    })
}

type ShardResults = Vec<(ShardRef, Result<ShardEnd, RunError>)>;

/// Prepares the beds `todo` needs, then runs its shards on every thread of the pool,
/// each thread taking the next shard of `todo` as it becomes free, so shards start in
/// the order of `todo` (run order). A thread's own broadcast job cannot be stolen, so
/// no shard starts nested inside another's world step. The results are in the order of
/// `todo`; empty when a signal stopped a bed preparation.
fn run_shards(ctx: &Ctx, todo: &[ShardRef]) -> Result<ShardResults, RunError> {
    let Some(beds) = beds::prepare_beds(ctx, todo)? else {
        return Ok(Vec::new());
    };
    let next = AtomicUsize::new(0);
    let mut results: Vec<(usize, ShardRef, Result<ShardEnd, RunError>)> = rayon::broadcast(|_| {
        let mut taken = Vec::new();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let Some(&r) = todo.get(k) else {
                return taken;
            };
            let shard = ctx.plan.shard(r);
            let bed = &beds[&ctx.plan.ensembles[shard.ensemble].bed_index];
            taken.push((k, r, shard::run_shard(ctx, r, bed)));
        }
    })
    .into_iter()
    .flatten()
    .collect();
    results.sort_unstable_by_key(|(k, ..)| *k);
    Ok(results.into_iter().map(|(_, r, res)| (r, res)).collect())
}

struct Ctx<'a> {
    job: &'a Job,
    plan: &'a SweepPlan,
    dir: &'a RunDir,
    meta: JobMeta<Value, Value>,
    stop: &'a Stop,
    progress: &'a Progress,
    /// Impacts run by this invocation and their summed wall seconds.
    wall: Mutex<(usize, f64)>,
}

/// How a shard's turn ended.
enum ShardEnd {
    Finished,
    Stopped,
}

/// Removes a state file whose work is safely elsewhere (absent is fine).
fn remove_spent(path: &Path) -> Result<(), RunError> {
    match std::fs::remove_file(path) {
        Ok(()) => fsync_dir_of(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(RunError::io(format!("cannot remove {}", path.display()))(e)),
    }
}

fn fsync_dir_of(path: &Path) -> Result<(), RunError> {
    store::sync_dir(path).map_err(RunError::io(format!(
        "cannot fsync the folder of {}",
        path.display()
    )))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    const JOB: &str = r#"
name = "meta"
seed = 3
impacts_per_ensemble = 2
shard_size = 2
speeds_m_s = [25.0]
angles_deg = [90.0]
[[bed]]
name = "rp"
kind = "rp"
grains = 500
box_cm = 10
[params]
mass = 2e-4
[model]
friction = 0.5
[[setting]]
name = "reference"
reference = true
[[setting]]
name = "default"
"#;

    /// What the runner writes, the tools read back typed: one struct is both sides.
    #[test]
    fn the_meta_written_reads_back_as_the_tools_read_it() {
        let job = Job::parse(JOB, Path::new("meta.toml")).unwrap();
        let plan = job.plan();
        let log = Path::new("rp_v25_a90_s-default/shard-000.mcap");
        let e = (0..plan.ensembles.len())
            .find(|&e| plan.setting_of(e).is_some_and(|s| s.name == "default"))
            .unwrap();
        let written = ensemble_meta(&job_meta(&job), &plan, e);
        let m = JobMeta::from_log(log, &written).unwrap();
        let g = m.grain(log).unwrap();
        assert_eq!(
            (g.mass, g.radius, g.gravity),
            (2e-4, job.params.radius, job.params.gravity)
        );
        assert_eq!(m.job.name.as_deref(), Some("meta"));
        assert_eq!(m.job.bed("rp").unwrap().box_cm, Some(10.0));
        assert_eq!(m.job.params.wall_height, Some(job.params.wall_height));
        assert_eq!(m.fingerprint, Some(job.fingerprint()));
        assert_eq!(m.setting.as_deref(), Some("default"));
        let names: Vec<_> = m.job.setting.iter().map(|s| s.name.clone()).collect();
        assert_eq!(names, [Some("reference".into()), Some("default".into())]);
        assert_eq!(m.model.as_ref().and_then(|o| o.friction), Some(0.5));
        assert_eq!(
            m.acceleration,
            Some(json!(plan.setting_of(e).unwrap().shortcuts))
        );
        assert_eq!(
            m.build(),
            format!(
                "{} commit {}",
                env!("CARGO_PKG_VERSION"),
                env!("SPLASH_COMMIT")
            )
        );
    }
}
