//! The sweep runner: runs a job's shards in parallel, logs each shard to one MCAP file,
//! checkpoints after every impact, resumes, and stops cleanly on a signal.
//!
//! [`run`] does, in order: open (or create) the run directory, refusing one that holds
//! another job ([`crate::rundir`]); check every checkpoint of the shards to run, refusing a
//! damaged one ([`checkpoint`]); prepare each bed once per bed spec, cached under
//! `beds/` by [`Job::bed_key`]; run the shards in a rayon pool of `threads` threads,
//! impacts one after another inside a shard; write the manifest.
//!
//! # Granularity of resuming
//! An impact in flight saves its whole state ([`impact::ImpactRun::save`]: world,
//! detector, frames so far) to `SHARD.impact-state` every `checkpoint_every_s` wall
//! seconds and when a signal comes, so a kill loses at most that much of it; a resume
//! continues it bit for bit. After each impact the shard's `.partial` log holds it in
//! a chunk of its own, the log is fsynced, the shard's checkpoint is replaced
//! atomically, and only then is the impact's state file removed (a state left behind
//! by a kill between those steps belongs to an earlier impact and is discarded). A
//! damaged state file stops the shard with an error naming it; it is never silently
//! replaced by a fresh start. Bed preparation is not checkpointed yet: a kill during
//! it redoes it. A shard resumes with [`ShardWriter::resume`] from the complete
//! impacts of its `.partial` log, so nothing is lost or logged twice; payloads depend
//! only on the job, so a resumed shard is message for message the shard an
//! uninterrupted run writes.
//!
//! # Example
//! ```no_run
//! use splash::runner::{run, RunOptions};
//! let job = splash::job::Job::load(std::path::Path::new("jobs/smoke.toml")).unwrap();
//! let report = run(&job, &RunOptions::new("runs/smoke")).unwrap();
//! assert!(report.interrupted.is_none());
//! ```

pub mod checkpoint;
pub(crate) mod fsutil;
pub mod progress;

pub mod signals;
pub mod slurm;
pub mod status;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::bed::{self, Bed, FccOptions, PourOptions};
use crate::impact::{self, record::ImpactCost, Shortcuts};
use crate::job::{BedSource, ImpactMode, Job, Plan, PlannedImpact, ShardRef};
use crate::log::{Container, ShardOptions, ShardWriter};
use crate::rundir::{self, Invocation, Layout, Manifest, RunDir};
use crate::snapshot::{read_state, write_state};
use checkpoint::{Checkpoint, ImpactDone};
use progress::Progress;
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
/// model settings its mode resolves to, the code version. Nothing machine-dependent.
pub fn job_meta(job: &Job) -> Value {
    json!({
        "job": job.to_json(),
        "fingerprint": job.fingerprint(),
        "acceleration": mode_settings(job),
        "splash_version": env!("CARGO_PKG_VERSION"),
    })
}

/// What the job's mode (accelerated or reference) means in this splash: the model
/// settings every impact of the job runs with (recorded in the run directory and in
/// each shard log, since the job file names only the mode).
pub fn mode_settings(job: &Job) -> Shortcuts {
    match job.impact.mode {
        ImpactMode::Accelerated => {
            let mut a = Shortcuts::default_mode();
            if let Some(n) = job.impact.steps_per_contact {
                a.steps_per_contact = n;
            }
            if let Some(v) = job.impact.sleep_speed_m_s {
                a.sleep_speed = v;
            }
            a
        }
        ImpactMode::Reference => Shortcuts::reference(),
    }
}

/// The engine options of one planned impact of `job` on bed spec `bed_name`.
pub fn impact_options(job: &Job, planned: &PlannedImpact) -> impact::ImpactOptions {
    let id = &planned.id;
    let mut o = impact::ImpactOptions::new(id.speed, id.angle_deg, planned.seed);
    o.bed_name = id.bed.clone();
    o.impact_index = id.index;
    o.capture_height_above_surface = job.capture_height_above_surface_m;
    o.sample_interval = job.sample_interval_s;
    o.max_time = job.impact.max_time_s;
    o.ke_stop_fraction = job.impact.ke_stop_fraction;
    o.acceleration = mode_settings(job);
    o
}

/// Errors that mean "bad input" (exit 2) rather than "the run failed" (exit 1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Runs `job` (its share, with `opts.array_task`) in `opts.dir`. Errors before any
/// impact runs (a changed job, a damaged checkpoint, an unwritable directory) are
/// returned; failures of single shards are reported in [`RunReport::failures`].
pub fn run(job: &Job, opts: &RunOptions) -> Result<RunReport> {
    let started = Instant::now();
    let started_utc = rundir::utc_now();
    let plan = job.plan();
    let share: Vec<ShardRef> = match opts.array_task {
        Some((i, n)) => plan
            .for_array_task(i, n)
            .map_err(|e| BadInput(e.to_string()))?,
        None => plan.shards().map(|(r, _)| r).collect(),
    };
    if opts.threads == 0 {
        return Err(BadInput("--threads 0 is outside the allowed range [1, inf)".into()).into());
    }
    let dir = RunDir::open_for(&opts.dir, job, &mode_settings(job))
        .map_err(|e| BadInput(format!("{e:#}")))?;
    let keys: Vec<(String, String)> = job
        .beds
        .iter()
        .map(|b| (b.name.clone(), job.bed_key(b)))
        .collect();
    let mut manifest = Manifest {
        format: rundir::MANIFEST_FORMAT.into(),
        version: rundir::MANIFEST_VERSION,
        job: job.name.clone(),
        fingerprint: job.fingerprint(),
        splash_version: env!("CARGO_PKG_VERSION").into(),
        beds: keys.clone(),
        layout: Layout::of(&plan),
        last_invocation: Invocation {
            host: rundir::host_name(),
            pid: std::process::id(),
            threads: opts.threads,
            array_task: opts.array_task,
            started_utc: started_utc.clone(),
            updated_utc: started_utc,
            state: "running".into(),
            impacts_done: 0,
            impacts_total: plan.impact_count(),
            impact_wall_seconds: 0.0,
        },
    };
    manifest
        .write(&dir)
        .map_err(|e| BadInput(format!("{e:#}")))?;

    // Every checkpoint of the share must be readable and of this job before anything
    // runs: a damaged one is reported, never replaced by a fresh start.
    let mut checkpoints = BTreeMap::new();
    for &r in &share {
        let shard = plan.shard(r);
        let path = dir.shard_checkpoint(&shard.id);
        let c = Checkpoint::read(&path).map_err(|e| {
            BadInput(format!(
                "{e}\nThe shard's log is untouched. Move the checkpoint away to rebuild it from the log ({}.partial or .mcap), then re-run.",
                dir.shard_log(&shard.id).display()
            ))
        })?;
        if let Some(c) = &c {
            if c.job_fingerprint != plan.fingerprint || c.shard != shard.id {
                return Err(BadInput(format!(
                    "{}: checkpoint of shard {} of job {}, not of shard {} of this job ({})",
                    path.display(),
                    c.shard,
                    c.job_fingerprint,
                    shard.id,
                    plan.fingerprint
                ))
                .into());
            }
        }
        checkpoints.insert(r, c);
    }

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .thread_name(|i| format!("splash-{i}"))
        .build()
        .context("cannot start the thread pool")?;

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
            finished_checkpoint(&dir, job, &plan, *r)?;
        }
    }
    let impacts_total: usize = share.iter().map(|&r| plan.shard(r).impacts.len()).sum();
    let impacts_done: usize = share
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
    let progress = Progress::new(impacts_total, impacts_done);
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

    let ctx = Ctx {
        job,
        plan: &plan,
        dir: &dir,
        meta: job_meta(job),
        stop: &opts.stop,
        progress: &progress,
        wall: Mutex::new((0, 0.0)),
    };
    let results: Vec<(ShardRef, Result<ShardEnd>)> = pool.install(|| {
        let Some(beds) = prepare_beds(&ctx, &todo)? else {
            return Ok(Vec::new());
        };
        Ok::<_, anyhow::Error>(
            todo.par_iter()
                .map(|&r| {
                    let shard = plan.shard(r);
                    let bed = &beds[&plan.ensembles[shard.ensemble].bed_index];
                    (r, run_shard(&ctx, r, bed))
                })
                .collect(),
        )
    })?;
    progress.finish();

    let mut failures = Vec::new();
    for (r, res) in &results {
        if let Err(e) = res {
            let id = plan.shard(*r).id.clone();
            failures.push((id, format!("{e:#}")));
        }
    }
    let interrupted = opts.stop.requested();
    let (impacts_run, wall) = *ctx.wall.lock().expect("wall lock");
    let statuses = status::collect(&dir, &manifest);
    manifest.last_invocation.updated_utc = rundir::utc_now();
    manifest.last_invocation.impacts_done = statuses.iter().map(|e| e.impacts_done as usize).sum();
    manifest.last_invocation.impact_wall_seconds = wall;
    manifest.last_invocation.state = match (interrupted, failures.is_empty()) {
        (Some(sig), _) => format!("interrupted by {}", signals::signal_name(sig)),
        (None, true) => "complete".into(),
        (None, false) => "failed".into(),
    };
    if let Err(e) = manifest.write(&dir) {
        failures.push(("manifest".into(), format!("{e:#}")));
    }
    Ok(RunReport {
        dir: dir.root.clone(),
        shards: share.len(),
        shards_skipped: skipped,
        impacts_run,
        failures,
        interrupted,
        wall_seconds: started.elapsed().as_secs_f64(),
    })
}

struct Ctx<'a> {
    job: &'a Job,
    plan: &'a Plan,
    dir: &'a RunDir,
    meta: Value,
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

/// Loads or prepares (and caches) the beds the shards `todo` need, keyed by bed index;
/// `None` when a signal stopped a preparation.
fn prepare_beds(ctx: &Ctx, todo: &[ShardRef]) -> Result<Option<BTreeMap<usize, Bed>>> {
    let mut needed: Vec<usize> = todo
        .iter()
        .map(|&r| ctx.plan.ensembles[ctx.plan.shard(r).ensemble].bed_index)
        .collect();
    needed.sort_unstable();
    needed.dedup();
    needed
        .par_iter()
        .map(|&i| Ok(prepare_bed(ctx, i)?.map(|b| (i, b))))
        .collect::<Result<Option<BTreeMap<_, _>>>>()
}

/// The bed of bed spec `index`, or `None` when a signal stopped its preparation.
fn prepare_bed(ctx: &Ctx, index: usize) -> Result<Option<Bed>> {
    let job = ctx.job;
    let spec = &job.beds[index];
    let key = job.bed_key(spec);
    let path = ctx.dir.bed_file(&key);
    if path.exists() {
        return bed::file::read_bed(&path).map(Some).with_context(|| {
            format!(
                "cached bed {} of bed `{}` cannot be read; move it away to prepare it again",
                path.display(),
                spec.name
            )
        });
    }
    if ctx.stop.requested().is_some() {
        return Ok(None);
    }
    let started = Instant::now();
    // Checkpoints of the preparation: its state every `checkpoint_every_s` and on a
    // signal, resumed from on the next run.
    let state_path = ctx.dir.bed_prep_state(&key);
    let moved = |e: &dyn std::fmt::Display| {
        anyhow::anyhow!(
            "{e}\nNothing was changed. Move {} away to prepare bed `{}` from its start, then re-run.",
            state_path.display(),
            spec.name
        )
    };
    let saved = read_state(&state_path, bed::BED_PREP_STATE).map_err(|e| moved(&e))?;
    let beds_dir = path.parent().expect("bed files live in beds/");
    std::fs::create_dir_all(beds_dir)
        .with_context(|| format!("cannot create {}", beds_dir.display()))?;
    let every = std::time::Duration::from_secs_f64(job.checkpoint_every_s);
    let mut last_save = Instant::now();
    let mut save_error = None;
    let mut hook = |save: &dyn Fn() -> Vec<u8>| {
        let stopping = ctx.stop.requested().is_some();
        if stopping || last_save.elapsed() >= every {
            if let Err(e) = write_state(&state_path, bed::BED_PREP_STATE, &save()) {
                save_error = Some(e);
                return true;
            }
            last_save = Instant::now();
        }
        stopping
    };
    let mut ctl = bed::PrepControl {
        resume: saved.as_deref(),
        hook: Some(&mut hook),
    };
    let resuming = if saved.is_some() {
        ", resuming from its saved state"
    } else {
        ""
    };
    // A built bed's preparation, or a file bed read as it is.
    let outcome = match &spec.source {
        BedSource::Rp { grains, seed, .. } => {
            ctx.progress.line(&format!(
                "preparing bed `{}`: RP pour of {grains} grains{resuming}",
                spec.name
            ));
            Some(bed::pour_rp_with(
                &PourOptions {
                    grains: *grains as usize,
                    params: job.bed_params(spec).expect("built beds have params"),
                    seed: *seed,
                    ..PourOptions::default()
                },
                &mut ctl,
            ))
        }
        BedSource::Fcc { layers, .. } => {
            ctx.progress.line(&format!(
                "preparing bed `{}`: {layers} FCC layers{resuming}",
                spec.name
            ));
            Some(bed::build_fcc_with(
                &FccOptions {
                    layers: *layers as usize,
                    params: job.bed_params(spec).expect("built beds have params"),
                    ..FccOptions::default()
                },
                &mut ctl,
            ))
        }
        BedSource::File { .. } => None,
    };
    let (b, report) = match outcome {
        Some(o) => match o.map_err(|e| moved(&format!("{}: {e}", state_path.display())))? {
            bed::PrepOutcome::Done(r) => {
                let p = r.with_context(|| format!("preparing bed `{}`", spec.name))?;
                (p.bed, Some(p.report))
            }
            bed::PrepOutcome::Stopped => {
                return stopped_preparing(ctx, spec, &state_path, save_error)
            }
        },
        None => {
            let src = job.bed_file_path(spec).expect("file beds have a path");
            let b = bed::file::read_bed(&src)
                .with_context(|| format!("reading bed `{}`", spec.name))?;
            (b, None)
        }
    };
    if let Some(r) = &report {
        let text = serde_json::to_string_pretty(&json!({
            "bed": spec.name, "key": key, "stats": b.stats(), "settling": r
        }))?;
        fsutil::write_atomic(&path.with_extension("json"), text.as_bytes())
            .with_context(|| format!("cannot write the report of bed `{}`", spec.name))?;
    }
    // A temporary unique to this process, then a rename: array tasks preparing the same
    // bed at once each write a whole file.
    let tmp = fsutil::temp_path(&path);
    bed::file::write_bed(&tmp, &b).with_context(|| format!("cannot cache bed `{}`", spec.name))?;
    std::fs::rename(&tmp, &path)
        .and_then(|()| fsutil::sync_dir(&path))
        .with_context(|| format!("cannot cache bed `{}` at {}", spec.name, path.display()))?;
    // The bed is cached: its preparation state is spent.
    remove_spent(&state_path)?;
    ctx.progress.line(&format!(
        "bed `{}` ready ({} grains, {:.1} s): {}",
        spec.name,
        b.positions.len(),
        started.elapsed().as_secs_f64(),
        path.display()
    ));
    Ok(Some(b))
}

/// A preparation stopped by a signal (its state saved), or by a failed save.
fn stopped_preparing(
    ctx: &Ctx,
    spec: &crate::job::BedSpec,
    state_path: &Path,
    save_error: Option<crate::snapshot::StateFileError>,
) -> Result<Option<Bed>> {
    if let Some(e) = save_error {
        return Err(
            anyhow::Error::new(e).context(format!("saving the preparation of bed `{}`", spec.name))
        );
    }
    ctx.progress.line(&format!(
        "bed `{}`: preparation saved to {}",
        spec.name,
        state_path.display()
    ));
    Ok(None)
}

fn shard_options(bed: &Bed) -> ShardOptions {
    ShardOptions {
        container: Some(Container {
            side: bed.params.box_side,
            wall_height: bed.params.wall_height,
        }),
    }
}

fn done_of(planned: &PlannedImpact, s: &impact::ImpactSummary) -> ImpactDone {
    ImpactDone {
        index: planned.id.index,
        seed: planned.seed,
        e_r: s.e_r,
        n_ejected: s.n_ejected,
        theta_e_mean_deg: s.theta_e_mean_deg,
    }
}

/// Steps between looks at the signal flag and the checkpoint clock inside an impact:
/// small enough that a 32,768-grain impact answers a signal well inside the grace
/// period (256 steps of it take about 0.5 s on 2 cores), large enough to cost nothing.
const STEPS_PER_LOOK: u64 = 256;

/// Runs (or resumes from its state file) one impact of a shard, saving its state every
/// `checkpoint_every_s` wall seconds. `None` when a signal stopped it, after saving.
fn run_one_impact(
    ctx: &Ctx,
    shard_id: &str,
    planned: &PlannedImpact,
    bed: &Bed,
    opts: &impact::ImpactOptions,
) -> Result<
    Option<(
        impact::record::ImpactRecord,
        Vec<impact::record::TrajectoryFrame>,
        ImpactCost,
    )>,
> {
    use impact::{ImpactRun, IMPACT_STATE};
    let state_path = ctx.dir.impact_state(shard_id);
    let moved = |e: &dyn std::fmt::Display| {
        anyhow::anyhow!(
            "{e}\nNothing was changed. Move {} away to redo impact {} of shard {shard_id} from its start, then re-run.",
            state_path.display(),
            planned.id.index
        )
    };
    let mut run = None;
    if let Some(payload) = read_state(&state_path, IMPACT_STATE).map_err(|e| moved(&e))? {
        let saved = ImpactRun::saved_impact_index(&payload).map_err(|e| moved(&e))?;
        if saved < planned.id.index {
            // Left by an impact that finished after its last save.
            remove_spent(&state_path)?;
        } else if saved > planned.id.index {
            return Err(moved(&format!(
                "{}: holds impact {saved}, but the shard's next impact is {}",
                state_path.display(),
                planned.id.index
            )));
        } else {
            let r = ImpactRun::resume(bed, opts, &payload)
                .map_err(|e| moved(&format!("{}: {e}", state_path.display())))?;
            ctx.progress.line(&format!(
                "{shard_id}: resuming impact {} at t = {:.4} s ({} steps done)",
                planned.id.index,
                r.time(),
                r.steps()
            ));
            run = Some(r);
        }
    }
    let mut run = run.unwrap_or_else(|| ImpactRun::new(bed, opts));
    let every = std::time::Duration::from_secs_f64(ctx.job.checkpoint_every_s);
    let mut last_save = Instant::now();
    let rule = loop {
        if let Some(rule) = run.advance() {
            break rule;
        }
        if run.steps() % STEPS_PER_LOOK != 0 {
            continue;
        }
        let stopping = ctx.stop.requested().is_some();
        if stopping || last_save.elapsed() >= every {
            write_state(&state_path, IMPACT_STATE, &run.save()).with_context(|| {
                format!("saving impact {} of shard {shard_id}", planned.id.index)
            })?;
            last_save = Instant::now();
        }
        if stopping {
            ctx.progress.line(&format!(
                "{shard_id}: impact {} saved at t = {:.4} s",
                planned.id.index,
                run.time()
            ));
            return Ok(None);
        }
    };
    Ok(Some(run.finish(rule)))
}

/// Removes a state file whose work is safely elsewhere (absent is fine).
fn remove_spent(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => fsync_dir_of(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e).with_context(|| format!("cannot remove {}", path.display())),
    }
}

fn fsync_dir_of(path: &Path) -> Result<()> {
    fsutil::sync_dir(path).with_context(|| format!("cannot fsync the folder of {}", path.display()))
}

/// Writes the finished checkpoint of a shard whose log is already under its final name.
fn finished_checkpoint(dir: &RunDir, job: &Job, plan: &Plan, r: ShardRef) -> Result<()> {
    let shard = plan.shard(r);
    let log = dir.shard_log(&shard.id);
    let impacts = crate::log::read_shard(&log)?;
    let mass = job
        .bed_params(&job.beds[plan.ensembles[shard.ensemble].bed_index])
        .map_or(job.params.mass, |p| p.mass);
    let done = shard
        .impacts
        .iter()
        .zip(&impacts)
        .map(|(p, i)| {
            done_of(
                p,
                &impact::summarize(&i.record, &ImpactCost::default(), mass),
            )
        })
        .collect();
    Checkpoint {
        job_fingerprint: plan.fingerprint.clone(),
        shard: shard.id.clone(),
        impacts_total: shard.impacts.len() as u32,
        done,
        finished: true,
    }
    .write(&dir.shard_checkpoint(&shard.id))?;
    Ok(())
}

/// Fsyncs a file by path (the shard's `.partial` log after an impact), so that a
/// checkpoint written after it never claims more than the disk holds.
fn fsync_path(path: &Path) -> Result<()> {
    std::fs::File::open(path)
        .and_then(|f| f.sync_all())
        .with_context(|| format!("{}: fsync", path.display()))
}

fn run_shard(ctx: &Ctx, r: ShardRef, bed: &Bed) -> Result<ShardEnd> {
    let shard = ctx.plan.shard(r);
    let log = ctx.dir.shard_log(&shard.id);
    let ckpt_path = ctx.dir.shard_checkpoint(&shard.id);
    if ctx.stop.requested().is_some() {
        return Ok(ShardEnd::Stopped);
    }
    let folder = log.parent().expect("shard logs live in ensemble folders");
    std::fs::create_dir_all(folder)
        .with_context(|| format!("cannot create {}", folder.display()))?;
    let previous = Checkpoint::read(&ckpt_path)?;
    let (mut writer, recovered) = ShardWriter::resume(&log, &ctx.meta, &shard_options(bed))?;
    if recovered.len() > shard.impacts.len() {
        bail!(
            "{}: holds {} impacts, the shard has {}",
            writer.partial_path().display(),
            recovered.len(),
            shard.impacts.len()
        );
    }
    let mass = bed.params.mass;
    let mut done = Vec::with_capacity(shard.impacts.len());
    for (planned, got) in shard.impacts.iter().zip(&recovered) {
        let s = &got.record.setup;
        if s.impact_index != planned.id.index || s.seed != planned.seed {
            bail!(
                "{}: slot {} holds impact {} (seed {}), the plan says impact {} (seed {})",
                writer.partial_path().display(),
                done.len(),
                s.impact_index,
                s.seed,
                planned.id.index,
                planned.seed
            );
        }
        done.push(done_of(
            planned,
            &impact::summarize(&got.record, &ImpactCost::default(), mass),
        ));
    }
    if let Some(p) = &previous {
        if p.done.len() > recovered.len() {
            ctx.progress.line(&format!(
                "{}: checkpoint lists {} impacts, the partial log holds {} complete; redoing the rest",
                shard.id,
                p.done.len(),
                recovered.len()
            ));
        }
    }
    let mut ckpt = Checkpoint {
        job_fingerprint: ctx.plan.fingerprint.clone(),
        shard: shard.id.clone(),
        impacts_total: shard.impacts.len() as u32,
        done,
        finished: false,
    };
    fsync_path(writer.partial_path())?;
    ckpt.write(&ckpt_path)?;
    let n = shard.impacts.len();
    let bar = ctx.progress.shard(&shard.id, n, ckpt.done.len());
    for planned in &shard.impacts[recovered.len()..] {
        if ctx.stop.requested().is_some() {
            ctx.progress.shard_finished(bar);
            return Ok(ShardEnd::Stopped);
        }
        let opts = impact_options(ctx.job, planned);
        let Some((record, frames, cost)) = run_one_impact(ctx, &shard.id, planned, bed, &opts)?
        else {
            ctx.progress.shard_finished(bar);
            return Ok(ShardEnd::Stopped);
        };
        writer.write_impact(&record, &frames, ctx.job.sample_interval_s)?;
        fsync_path(writer.partial_path())?;
        ckpt.done
            .push(done_of(planned, &impact::summarize(&record, &cost, mass)));
        ckpt.write(&ckpt_path)?;
        // The impact is in the log and the checkpoint: its state file is spent.
        remove_spent(&ctx.dir.impact_state(&shard.id))?;
        {
            let mut w = ctx.wall.lock().expect("wall lock");
            w.0 += 1;
            w.1 += cost.wall_seconds;
        }
        ctx.progress
            .impact_done(&bar, &shard.id, ckpt.done.len(), n, cost.wall_seconds);
    }
    writer.finish()?;
    ckpt.finished = true;
    ckpt.write(&ckpt_path)?;
    ctx.progress.shard_finished(bar);
    Ok(ShardEnd::Finished)
}
