//! One shard's turn: resume its `.partial` log, run its impacts one after another
//! (each resumable from its saved state), checkpoint after each, finish the log.

use std::path::Path;
use std::time::Instant;

use super::error::RunError;
use super::{remove_spent, Ctx, ShardEnd};
use crate::bed::Bed;
use crate::checkpoint::{Checkpoint, ImpactDone};
use crate::clock;
use crate::impact::{self, record::ImpactCost, record::ImpactRecord, record::TrajectoryFrame};
use crate::job::{Job, PlannedImpact, ShardRef, SweepPlan};
use crate::log::{Container, LoggedImpact, ShardOptions, ShardWriter};
use crate::rundir::RunDir;
use crate::store::{read_state, write_state};

/// Steps between looks at the signal flag and the checkpoint clock inside an impact:
/// small enough that a 32,768-grain impact answers a signal well inside the grace
/// period (256 steps of it take about 0.5 s on 2 cores), large enough to cost nothing.
const STEPS_PER_LOOK: u64 = 256;

/// A finished impact: its record, trajectory frames and cost.
type Finished = (ImpactRecord, Vec<TrajectoryFrame>, ImpactCost);

fn shard_options(bed: &Bed) -> ShardOptions {
    ShardOptions {
        container: Some(Container {
            side: bed.params.box_side,
            wall_height: bed.params.wall_height,
        }),
    }
}

/// The checkpoint entry of `planned`, with its cost where it was just run (a record
/// read back from a log has none).
fn done_of(
    planned: &PlannedImpact,
    s: &impact::ImpactSummary,
    cost: Option<&ImpactCost>,
) -> ImpactDone {
    ImpactDone {
        index: planned.id.index,
        seed: planned.seed,
        e_r: s.e_r,
        n_ejected: s.n_ejected,
        theta_e_mean_deg: s.theta_e_mean_deg,
        wall_seconds: cost.map(|c| c.wall_seconds),
        cpu_seconds: cost.and_then(|c| c.cpu_seconds),
        tail_cpu_seconds: cost.and_then(|c| c.tail_cpu_seconds),
    }
}

/// Fsyncs a file by path (the shard's `.partial` log after an impact), so that a
/// checkpoint written after it never claims more than the disk holds.
fn fsync_path(path: &Path) -> Result<(), RunError> {
    std::fs::File::open(path)
        .and_then(|f| f.sync_all())
        .map_err(RunError::io(format!("{}: fsync", path.display())))
}

/// Writes the finished checkpoint of a shard whose log is already under its final name,
/// keeping the costs that its last checkpoint, `earlier`, lists.
pub(super) fn finished_checkpoint(
    dir: &RunDir,
    job: &Job,
    plan: &SweepPlan,
    r: ShardRef,
    earlier: Option<&Checkpoint>,
) -> Result<(), RunError> {
    let shard = plan.shard(r);
    let log = dir.shard_log(&shard.id);
    let impacts = crate::log::read_shard(&log)?;
    let mass = job
        .bed_params(&job.beds[plan.ensembles[shard.ensemble].bed_index])
        .map_or(job.params.mass, |p| p.mass);
    let mut done: Vec<ImpactDone> = shard
        .impacts
        .iter()
        .zip(&impacts)
        .map(|(p, i)| {
            let s = impact::summarize(&i.record, &ImpactCost::default(), mass);
            done_of(p, &s, None)
        })
        .collect();
    ImpactDone::keep_costs(&mut done, earlier);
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

/// The impacts recovered from a shard's `.partial` log, checked against the plan, as
/// the checkpoint lists them.
fn recovered_done(
    writer: &ShardWriter,
    planned: &[PlannedImpact],
    recovered: &[LoggedImpact],
    mass: f64,
) -> Result<Vec<ImpactDone>, RunError> {
    if recovered.len() > planned.len() {
        return Err(RunError::Mismatch(format!(
            "{}: holds {} impacts, the shard has {}",
            writer.partial_path().display(),
            recovered.len(),
            planned.len()
        )));
    }
    let mut done = Vec::with_capacity(planned.len());
    for (planned, got) in planned.iter().zip(recovered) {
        let s = &got.record.setup;
        if s.impact_index != planned.id.index || s.seed != planned.seed {
            return Err(RunError::Mismatch(format!(
                "{}: slot {} holds impact {} (seed {}), the plan says impact {} (seed {})",
                writer.partial_path().display(),
                done.len(),
                s.impact_index,
                s.seed,
                planned.id.index,
                planned.seed
            )));
        }
        let s = impact::summarize(&got.record, &ImpactCost::default(), mass);
        done.push(done_of(planned, &s, None));
    }
    Ok(done)
}

/// Runs shard `r` on `bed` from where its `.partial` log ends.
pub(super) fn run_shard(ctx: &Ctx, r: ShardRef, bed: &Bed) -> Result<ShardEnd, RunError> {
    let shard = ctx.plan.shard(r);
    if ctx.stop.requested().is_some() {
        return Ok(ShardEnd::Stopped);
    }
    let (mut writer, mut ckpt) = open_shard(ctx, r, bed)?;
    let ckpt_path = ctx.dir.shard_checkpoint(&shard.id);
    let n = shard.impacts.len();
    let bar = ctx
        .progress
        .shard(&shard.id, shard.ensemble, n, ckpt.done.len());
    for planned in &shard.impacts[ckpt.done.len()..] {
        if ctx.stop.requested().is_some() {
            ctx.progress.shard_finished(bar);
            return Ok(ShardEnd::Stopped);
        }
        let opts = ctx.plan.impact_options(planned);
        let Some(finished) = run_one_impact(ctx, &shard.id, planned, bed, &opts)? else {
            ctx.progress.shard_finished(bar);
            return Ok(ShardEnd::Stopped);
        };
        let wall = finished.2.wall_seconds;
        record_impact(
            ctx,
            &mut writer,
            &mut ckpt,
            planned,
            finished,
            bed.params.mass,
        )?;
        ctx.progress
            .impact_done(&bar, &shard.id, ckpt.done.len(), n, wall);
    }
    writer.finish()?;
    ckpt.finished = true;
    ckpt.write(&ckpt_path)?;
    ctx.progress.shard_finished(bar);
    Ok(ShardEnd::Finished)
}

/// Opens shard `r` to go on: its `.partial` log resumed after its last complete
/// impact, and a checkpoint that lists exactly those impacts (with the costs its last
/// checkpoint recorded), written once the log is on disk.
fn open_shard(ctx: &Ctx, r: ShardRef, bed: &Bed) -> Result<(ShardWriter, Checkpoint), RunError> {
    let shard = ctx.plan.shard(r);
    let log = ctx.dir.shard_log(&shard.id);
    let ckpt_path = ctx.dir.shard_checkpoint(&shard.id);
    let folder = log.parent().expect("shard logs live in ensemble folders");
    std::fs::create_dir_all(folder)
        .map_err(RunError::io(format!("cannot create {}", folder.display())))?;
    let previous = Checkpoint::read(&ckpt_path)?;
    let meta = super::ensemble_meta(&ctx.meta, ctx.plan, shard.ensemble);
    let (writer, recovered) = ShardWriter::resume(&log, &meta, &shard_options(bed))?;
    let mut done = recovered_done(&writer, &shard.impacts, &recovered, bed.params.mass)?;
    ImpactDone::keep_costs(&mut done, previous.as_ref());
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
    let ckpt = Checkpoint {
        job_fingerprint: ctx.plan.fingerprint.clone(),
        shard: shard.id.clone(),
        impacts_total: shard.impacts.len() as u32,
        done,
        finished: false,
    };
    fsync_path(writer.partial_path())?;
    ckpt.write(&ckpt_path)?;
    Ok((writer, ckpt))
}

/// Puts a finished impact on disk in the order a crash at any point survives: the log
/// (fsynced), then the checkpoint that lists it, then the removal of its spent state.
fn record_impact(
    ctx: &Ctx,
    writer: &mut ShardWriter,
    ckpt: &mut Checkpoint,
    planned: &PlannedImpact,
    (record, frames, cost): Finished,
    mass: f64,
) -> Result<(), RunError> {
    writer.write_impact(&record, &frames, ctx.plan.impact.sample_interval_s)?;
    fsync_path(writer.partial_path())?;
    let s = impact::summarize(&record, &cost, mass);
    ckpt.done.push(done_of(planned, &s, Some(&cost)));
    ckpt.write(&ctx.dir.shard_checkpoint(&ckpt.shard))?;
    // The impact is in the log and the checkpoint: its state file is spent.
    remove_spent(&ctx.dir.impact_state(&ckpt.shard))?;
    let mut w = ctx.wall.lock().expect("wall lock");
    w.0 += 1;
    w.1 += cost.wall_seconds;
    Ok(())
}

/// The saved state of `planned` in `state_path`, resumed; `None` when there is none or
/// it belongs to an earlier impact (then it is removed).
fn resume_saved<'b>(
    ctx: &Ctx,
    shard_id: &str,
    planned: &PlannedImpact,
    bed: &'b Bed,
    opts: &impact::ImpactOptions,
) -> Result<Option<impact::ImpactRun<'b>>, RunError> {
    use impact::{ImpactRun, IMPACT_STATE};
    let state_path = ctx.dir.impact_state(shard_id);
    let unusable = |reason: String| RunError::UnusableState {
        path: state_path.clone(),
        reason,
        redo: format!(
            "redo impact {} of shard {shard_id} from its start",
            planned.id.index
        ),
    };
    let Some(payload) =
        read_state(&state_path, IMPACT_STATE).map_err(|e| unusable(e.to_string()))?
    else {
        return Ok(None);
    };
    let saved = ImpactRun::saved_impact_index(&payload).map_err(|e| unusable(e.to_string()))?;
    if saved < planned.id.index {
        // Left by an impact that finished after its last save.
        remove_spent(&state_path)?;
        return Ok(None);
    }
    if saved > planned.id.index {
        return Err(unusable(format!(
            "{}: holds impact {saved}, but the shard's next impact is {}",
            state_path.display(),
            planned.id.index
        )));
    }
    let r = ImpactRun::resume(bed, opts, &payload)
        .map_err(|e| unusable(format!("{}: {e}", state_path.display())))?;
    ctx.progress.line(&format!(
        "{shard_id}: resuming impact {} at t = {:.4} s ({} steps done)",
        planned.id.index,
        r.time(),
        r.steps()
    ));
    Ok(Some(r))
}

/// Runs (or resumes from its state file) one impact of a shard, saving its state every
/// `checkpoint_every_s` wall seconds. `None` when a signal stopped it, after saving.
fn run_one_impact(
    ctx: &Ctx,
    shard_id: &str,
    planned: &PlannedImpact,
    bed: &Bed,
    opts: &impact::ImpactOptions,
) -> Result<Option<Finished>, RunError> {
    let state_path = ctx.dir.impact_state(shard_id);
    let cpu_start = clock::thread_cpu_seconds();
    let (mut run, resumed) = match resume_saved(ctx, shard_id, planned, bed, opts)? {
        Some(r) => (r, true),
        None => (impact::ImpactRun::new(bed, opts), false),
    };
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
            write_state(&state_path, impact::IMPACT_STATE, &run.save()).map_err(RunError::step(
                format!("saving impact {} of shard {shard_id}", planned.id.index),
            ))?;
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
    let (record, frames, mut cost) = run.finish(rule);
    if !resumed {
        cost.cpu_seconds = cpu_start.and_then(|a| Some(clock::thread_cpu_seconds()? - a));
    }
    Ok(Some((record, frames, cost)))
}
