//! The beds a run needs: each read from its cache under `beds/` (keyed by
//! [`Job::bed_key`](crate::job::Job::bed_key)), or read from its file, or built (RP
//! pour or FCC lattice) with its preparation state saved to `beds/KEY.prep-state`
//! every `checkpoint_every_s` and on a signal, resumed from a saved one, and cached
//! with its settling report.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use serde_json::json;

use super::{remove_spent, Ctx, RunError};
use crate::bed::{self, Bed, FccOptions, PourOptions};
use crate::job::{BedSource, BedSpec, ShardRef};
use crate::store::{self, read_state, write_state};

/// Loads or prepares (and caches) the beds the shards `todo` need, keyed by bed index;
/// `None` when a signal stopped a preparation.
pub(super) fn prepare_beds(
    ctx: &Ctx,
    todo: &[ShardRef],
) -> Result<Option<BTreeMap<usize, Bed>>, RunError> {
    let mut needed: Vec<usize> = todo
        .iter()
        .map(|&r| ctx.plan.ensembles[ctx.plan.shard(r).ensemble].bed_index)
        .collect();
    needed.sort_unstable();
    needed.dedup();
    needed
        .par_iter()
        .map(|&i| Ok(prepare_bed(ctx, i)?.map(|b| (i, b))))
        .collect::<Result<Option<BTreeMap<_, _>>, RunError>>()
}

/// The bed of bed spec `index`, or `None` when a signal stopped its preparation.
fn prepare_bed(ctx: &Ctx, index: usize) -> Result<Option<Bed>, RunError> {
    let spec = &ctx.job.beds[index];
    let key = ctx.job.bed_key(spec);
    let path = ctx.dir.bed_file(&key);
    if path.exists() {
        return bed::file::read_bed(&path)
            .map(Some)
            .map_err(RunError::step(format!(
                "cached bed {} of bed `{}` cannot be read; move it away to prepare it again",
                path.display(),
                spec.name
            )));
    }
    if ctx.stop.requested().is_some() {
        return Ok(None);
    }
    let started = Instant::now();
    let beds_dir = path.parent().expect("bed files live in beds/");
    std::fs::create_dir_all(beds_dir).map_err(RunError::io(format!(
        "cannot create {}",
        beds_dir.display()
    )))?;
    let Some((b, report)) = build_or_read(ctx, spec, &key)? else {
        return Ok(None);
    };
    if let Some(r) = &report {
        let text = serde_json::to_string_pretty(&json!({
            "bed": spec.name, "key": key, "stats": b.stats(), "settling": r
        }))
        .expect("a bed report serialises");
        store::write_atomic(&path.with_extension("json"), text.as_bytes()).map_err(
            RunError::io(format!("cannot write the report of bed `{}`", spec.name)),
        )?;
    }
    // Written atomically under a temporary unique to this host and process: array tasks
    // preparing the same bed at once each write a whole file.
    bed::file::write_bed(&path, &b)
        .map_err(RunError::step(format!("cannot cache bed `{}`", spec.name)))?;
    // The bed is cached: its preparation state is spent.
    remove_spent(&ctx.dir.bed_prep_state(&key))?;
    ctx.progress.line(&format!(
        "bed `{}` ready ({} grains, {:.1} s): {}",
        spec.name,
        b.positions.len(),
        started.elapsed().as_secs_f64(),
        path.display()
    ));
    Ok(Some(b))
}

/// A built bed (with its settling report) or a file bed read as it is; `None` when a
/// signal stopped the preparation, its state saved.
fn build_or_read(
    ctx: &Ctx,
    spec: &BedSpec,
    key: &str,
) -> Result<Option<(Bed, Option<bed::SettleReport>)>, RunError> {
    if let BedSource::File { .. } = spec.source {
        let src = ctx.job.bed_file_path(spec).expect("file beds have a path");
        let b = bed::file::read_bed(&src)
            .map_err(RunError::step(format!("reading bed `{}`", spec.name)))?;
        return Ok(Some((b, None)));
    }
    let Some(p) = build_bed(ctx, spec, key)? else {
        return Ok(None);
    };
    Ok(Some((p.bed, Some(p.report))))
}

/// Builds an RP or FCC bed, saving the preparation's state every
/// `checkpoint_every_s` and on a signal, and resuming from a saved one.
fn build_bed(ctx: &Ctx, spec: &BedSpec, key: &str) -> Result<Option<bed::Prepared>, RunError> {
    let state_path = ctx.dir.bed_prep_state(key);
    let unusable = |reason: String| RunError::UnusableState {
        path: state_path.clone(),
        reason,
        redo: format!("prepare bed `{}` from its start", spec.name),
    };
    let saved =
        read_state(&state_path, bed::BED_PREP_STATE).map_err(|e| unusable(e.to_string()))?;
    let every = std::time::Duration::from_secs_f64(ctx.job.checkpoint_every_s);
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
    let outcome = start_preparation(ctx, spec, saved.is_some(), &mut ctl)
        .map_err(|e| unusable(format!("{}: {e}", state_path.display())))?;
    match outcome {
        bed::PrepOutcome::Done(r) => r
            .map(Some)
            .map_err(RunError::step(format!("preparing bed `{}`", spec.name))),
        bed::PrepOutcome::Stopped => stopped_preparing(ctx, spec, &state_path, save_error),
    }
}

/// Runs the preparation of a built bed (RP pour or FCC lattice) under `ctl`.
fn start_preparation(
    ctx: &Ctx,
    spec: &BedSpec,
    resuming: bool,
    ctl: &mut bed::PrepControl,
) -> Result<bed::PrepOutcome, bed::PrepError> {
    let resuming = if resuming {
        ", resuming from its saved state"
    } else {
        ""
    };
    let params = ctx.job.bed_params(spec).expect("built beds have params");
    let what = match &spec.source {
        BedSource::Rp { grains, .. } => format!("RP pour of {grains} grains"),
        BedSource::Fcc { layers, .. } => format!("{layers} FCC layers"),
        BedSource::File { .. } => unreachable!("a file bed is read, not prepared"),
    };
    ctx.progress
        .line(&format!("preparing bed `{}`: {what}{resuming}", spec.name));
    match &spec.source {
        BedSource::Rp { grains, seed, .. } => {
            let opts = PourOptions {
                grains: *grains as usize,
                params,
                seed: *seed,
                friction: ctx.job.model,
                normal: ctx.job.normal,
                ..PourOptions::default()
            };
            bed::pour_rp_with(&opts, ctl)
        }
        BedSource::Fcc {
            layers,
            quarter_turns,
            ..
        } => {
            let opts = FccOptions {
                layers: *layers as usize,
                quarter_turns: *quarter_turns,
                params,
                friction: ctx.job.model,
                normal: ctx.job.normal,
                ..FccOptions::default()
            };
            bed::build_fcc_with(&opts, ctl)
        }
        BedSource::File { .. } => unreachable!("a file bed is read, not prepared"),
    }
}

/// A preparation stopped by a signal (its state saved), or by a failed save.
fn stopped_preparing(
    ctx: &Ctx,
    spec: &BedSpec,
    state_path: &Path,
    save_error: Option<store::StateFileError>,
) -> Result<Option<bed::Prepared>, RunError> {
    if let Some(e) = save_error {
        return Err(RunError::step(format!(
            "saving the preparation of bed `{}`",
            spec.name
        ))(e));
    }
    ctx.progress.line(&format!(
        "bed `{}`: preparation saved to {}",
        spec.name,
        state_path.display()
    ));
    Ok(None)
}
