//! Throughput of the impact phase: one grain at 25 m/s straight down onto the centre
//! of a settled bed, every grain integrated, fixed dt 5e-7 s, skin 1 mm: the scene of
//! `scripts/lammps/in.impact` (`scripts/bench-vs-lammps.sh`), so the two codes can be
//! compared directly.
//! With a friction model the same scene runs the frictional force pass, its springs
//! starting unstretched on the bed's contacts: what the option costs per grain-step.
//! With multirate levels the same scene steps with rates (`world::multirate`, the
//! classes resolving their contacts with 40 steps each, the accelerated mode's).

use super::median;
use crate::bed::Bed;
use crate::clock::process_cpu_seconds;
use crate::model::contact::Arithmetic;
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::world::{in_pool, Multirate, MultirateError, PoolError, StageTimes, World};
use glam::DVec3;
use serde::Serialize;
use std::time::Instant;

/// One measured row: the median of `repeats` timings.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    pub grains: usize,
    pub threads: usize,
    pub steps: u64,
    pub repeats: usize,
    /// The Coulomb coefficient of the friction option, when on.
    pub friction: Option<f64>,
    /// The arithmetic of grain-grain contacts.
    pub arithmetic: Arithmetic,
    /// Multirate stepping's slowest class (0: off).
    pub multirate: u32,
    /// Grain force evaluations over grain-steps in the median timing (1 single-rate).
    pub gathered: f64,
    /// Median wall seconds of one timing of `steps` steps.
    pub wall_s: f64,
    /// The process's CPU seconds in the timing of median wall time: on one thread,
    /// what a loaded machine's time slicing leaves out of the wall time.
    pub cpu_s: Option<f64>,
    pub grain_steps_per_s: f64,
    /// Neighbour-list builds during the median timing.
    pub list_builds: u64,
    /// The median timing's wall seconds in each stage of the step
    /// (`world::StageTimes`): kick-drift, neighbour rebuild, force-kick.
    pub kick_drift_s: f64,
    pub rebuild_s: f64,
    pub force_kick_s: f64,
}

/// What a bench row runs the scene with.
#[derive(Clone, Copy, Debug)]
pub struct SceneOptions {
    pub friction: Option<FrictionModel>,
    pub arithmetic: Arithmetic,
    /// Multirate stepping's slowest class (0: off).
    pub multirate: u32,
}

/// The multirate settings of a bench row of `levels` (None for 0).
fn bench_rates(levels: u32) -> Option<Multirate> {
    (levels > 0).then_some(Multirate {
        levels,
        steps_per_contact: 40.0,
    })
}

/// The impact scene on `bed`: the incident grain 1 mm above contact with the top grain,
/// over the box centre, moving at 25 m/s straight down; with a friction model, the
/// frictional contact; with multirate levels, rates.
pub fn impact_scene(bed: &Bed, scene: SceneOptions) -> Result<World, MultirateError> {
    let SceneOptions {
        friction,
        arithmetic,
        multirate,
    } = scene;
    let params = Params {
        dt: 5e-7,
        skin: 1e-3,
        ..bed.params.clone()
    };
    let mut world = World::new(
        params.clone(),
        bed.positions.clone(),
        bed.velocities.clone(),
    )
    .expect("bed parameters are valid");
    world
        .set_friction(friction)
        .expect("the friction model is validated by the caller");
    world.set_contact_arithmetic(arithmetic);
    let top = bed.positions.iter().map(|p| p.z).fold(0.0, f64::max);
    let c = 0.5 * params.box_side;
    world.add_grain(
        DVec3::new(c, c, top + 2.0 * params.radius + 1e-3),
        DVec3::new(0.0, 0.0, -25.0),
    );
    world.set_multirate(bench_rates(multirate))?;
    Ok(world)
}

/// Times `steps` steps of the impact scene on `threads` threads after `warmup` steps,
/// `repeats` times from the same start; reports the median. All of it runs inside one
/// pool of `threads` workers.
pub fn bench_impact(
    bed: &Bed,
    scene: SceneOptions,
    threads: usize,
    steps: u64,
    warmup: u64,
    repeats: usize,
) -> Result<Result<BenchRow, MultirateError>, PoolError> {
    in_pool(threads, || {
        let mut start = impact_scene(bed, scene)?;
        start.run(warmup);
        let gathers = |w: &World| w.multirate_gathers().unwrap_or(w.counters().grain_steps);
        let mut timings: Vec<(f64, Option<f64>, u64, StageTimes, u64)> = (0..repeats.max(1))
            .map(|_| {
                let mut w = start.clone();
                let builds0 = w.counters().list_builds;
                let stages0 = w.stage_times();
                let gathers0 = gathers(&w);
                let (t, cpu0) = (Instant::now(), process_cpu_seconds());
                w.run(steps);
                (
                    t.elapsed().as_secs_f64(),
                    process_cpu_seconds().zip(cpu0).map(|(a, b)| a - b),
                    w.counters().list_builds - builds0,
                    w.stage_times().since(&stages0),
                    gathers(&w) - gathers0,
                )
            })
            .collect();
        timings.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (wall_s, cpu_s, list_builds, stages, gathered) = timings[timings.len() / 2];
        let grains = start.len();
        Ok(BenchRow {
            grains,
            threads,
            steps,
            repeats: timings.len(),
            friction: scene.friction.map(|m| m.friction),
            arithmetic: scene.arithmetic,
            multirate: scene.multirate,
            gathered: gathered as f64 / (grains as f64 * steps as f64),
            wall_s,
            cpu_s,
            grain_steps_per_s: grains as f64 * steps as f64 / wall_s,
            list_builds,
            kick_drift_s: stages.kick_drift.as_secs_f64(),
            rebuild_s: stages.rebuild.as_secs_f64(),
            force_kick_s: stages.force_kick.as_secs_f64(),
        })
    })
}

/// The human table, with the median timing's split by stage (seconds).
pub fn table(rows: &[BenchRow]) -> String {
    let header = format!(
        "{:>8} {:>8} {:>8} {:>8} {:>6} {:>6} {:>5} {:>8} {:>10} {:>8} {:>18} {:>8} {:>11} {:>8} {:>11}\n",
        "grains",
        "threads",
        "steps",
        "repeats",
        "mu",
        "arith",
        "rates",
        "gathered",
        "median s",
        "cpu s",
        "grain-steps/s",
        "rebuilds",
        "kick-drift",
        "rebuild",
        "force-kick"
    );
    with_lines(header, rows, |r| {
        format!(
            "{:>8} {:>8} {:>8} {:>8} {:>6} {:>6} {:>5} {:>8.3} {:>10.3} {:>8} {:>18.3e} {:>8} {:>11.3} {:>8.3} {:>11.3}\n",
            r.grains,
            r.threads,
            r.steps,
            r.repeats,
            r.friction.map_or("-".to_string(), |mu| format!("{mu}")),
            if r.arithmetic.is_f64() { "f64" } else { "mixed" },
            r.multirate,
            r.gathered,
            r.wall_s,
            r.cpu_s.map_or("-".to_string(), |c| format!("{c:.3}")),
            r.grain_steps_per_s,
            r.list_builds,
            r.kick_drift_s,
            r.rebuild_s,
            r.force_kick_s
        )
    })
}

/// `header` followed by the line of each row.
fn with_lines<R>(header: String, rows: &[R], line: impl Fn(&R) -> String) -> String {
    rows.iter().fold(header, |s, r| s + &line(r))
}

/// Logging overhead, one impact measured three ways from the same seed.
#[derive(Clone, Debug, Serialize)]
pub struct LoggingRow {
    pub impact: usize,
    /// Wall seconds with trajectories sampled only at the start and the end.
    pub bare_s: f64,
    /// Sampled every `sample_interval_s` (what the runner does), not written.
    pub sampled_s: f64,
    /// Sampled and written to an MCAP shard (zstd chunk, flush, fsync).
    pub logged_s: f64,
    /// Bytes the impact added to the shard.
    pub bytes: u64,
    pub frames: usize,
    pub logged_grains: usize,
}

/// Runs `impacts` impacts of `base` (seeds 1, 2, ...) on `bed` in the three ways of
/// [`LoggingRow`], interleaved so that drift of a noisy machine hits all three alike.
pub fn logging_overhead(
    bed: &Bed,
    base: &crate::impact::ImpactOptions,
    impacts: usize,
    scratch: &std::path::Path,
) -> Result<Vec<LoggingRow>, crate::log::LogError> {
    use crate::impact::run_impact;
    let shard = scratch.join("bench-logging.mcap");
    let mut writer =
        crate::log::ShardWriter::create(&shard, &serde_json::json!({"bench": "logging"}))?;
    let partial = writer.partial_path().to_path_buf();
    let mut rows = Vec::new();
    for k in 0..impacts {
        let opts = crate::impact::ImpactOptions {
            seed: 1 + k as u64,
            impact_index: k as u32,
            ..base.clone()
        };
        let bare_opts = crate::impact::ImpactOptions {
            sample_interval: 10.0 * opts.max_time,
            ..opts.clone()
        };
        let t = Instant::now();
        let _ = run_impact(bed, &bare_opts);
        let bare_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let _ = run_impact(bed, &opts);
        let sampled_s = t.elapsed().as_secs_f64();
        let before = std::fs::metadata(&partial).map(|m| m.len()).unwrap_or(0);
        let t = Instant::now();
        let (record, frames, _) = run_impact(bed, &opts);
        writer.write_impact(&record, &frames, opts.sample_interval)?;
        std::fs::File::open(&partial)
            .and_then(|f| f.sync_all())
            .map_err(|e| crate::log::LogError::io(&partial, "fsync", e))?;
        let logged_s = t.elapsed().as_secs_f64();
        let after = std::fs::metadata(&partial).map(|m| m.len()).unwrap_or(0);
        rows.push(LoggingRow {
            impact: k,
            bare_s,
            sampled_s,
            logged_s,
            bytes: after - before,
            frames: frames.len(),
            logged_grains: frames.last().map_or(0, |f| f.grains.len()),
        });
    }
    writer.finish()?;
    let _ = std::fs::remove_file(&shard);
    Ok(rows)
}

/// The human table of [`logging_overhead`]: every impact, then the medians of the
/// per-impact overheads (paired, so the machine's drift between impacts cancels).
pub fn logging_table(rows: &[LoggingRow]) -> String {
    let header = format!(
        "{:>6} {:>9} {:>10} {:>9} {:>10} {:>7} {:>7}\n",
        "impact", "bare s", "sampled s", "logged s", "bytes", "frames", "grains"
    );
    let mut s = with_lines(header, rows, |r| {
        format!(
            "{:>6} {:>9.3} {:>10.3} {:>9.3} {:>10} {:>7} {:>7}\n",
            r.impact, r.bare_s, r.sampled_s, r.logged_s, r.bytes, r.frames, r.logged_grains
        )
    });
    let rel = |f: fn(&LoggingRow) -> f64| {
        median(
            &mut rows
                .iter()
                .map(|r| 100.0 * (f(r) / r.bare_s - 1.0))
                .collect::<Vec<_>>(),
        )
    };
    s += &format!(
        "median overhead vs bare: sampling {:+.2} %, sampling + writing {:+.2} %; median {:.0} bytes per impact\n",
        rel(|r| r.sampled_s),
        rel(|r| r.logged_s),
        median(&mut rows.iter().map(|r| r.bytes as f64).collect::<Vec<_>>())
    );
    s
}
