//! Throughput of the impact phase: one grain at 25 m/s straight down onto the centre
//! of a settled bed, every grain integrated, fixed dt 5e-7 s, skin 1 mm: the scene of
//! `../shared/peers/lammps/in.impact`, so the two codes can be compared directly.

use crate::bed::Bed;
use crate::model::Params;
use crate::world::World;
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
    /// Median wall seconds of one timing of `steps` steps.
    pub wall_s: f64,
    pub grain_steps_per_s: f64,
    /// Neighbour-list builds during the median timing.
    pub list_builds: u64,
}

/// The impact scene on `bed`: the incident grain 1 mm above contact with the top grain,
/// over the box centre, moving at 25 m/s straight down.
pub fn impact_scene(bed: &Bed) -> World {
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
    let top = bed.positions.iter().map(|p| p.z).fold(0.0, f64::max);
    let c = 0.5 * params.box_side;
    world.add_grain(
        DVec3::new(c, c, top + 2.0 * params.radius + 1e-3),
        DVec3::new(0.0, 0.0, -25.0),
    );
    world
}

/// Times `steps` steps of the impact scene on `threads` threads after `warmup` steps,
/// `repeats` times from the same start; reports the median.
pub fn bench_impact(
    bed: &Bed,
    threads: usize,
    steps: u64,
    warmup: u64,
    repeats: usize,
) -> BenchRow {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let mut start = impact_scene(bed);
    pool.install(|| start.run(warmup));
    let mut timings: Vec<(f64, u64)> = (0..repeats.max(1))
        .map(|_| {
            let mut w = start.clone();
            let builds0 = w.counters().list_builds;
            let t = Instant::now();
            pool.install(|| w.run(steps));
            (
                t.elapsed().as_secs_f64(),
                w.counters().list_builds - builds0,
            )
        })
        .collect();
    timings.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (wall_s, list_builds) = timings[timings.len() / 2];
    let grains = start.len();
    BenchRow {
        grains,
        threads,
        steps,
        repeats: timings.len(),
        wall_s,
        grain_steps_per_s: grains as f64 * steps as f64 / wall_s,
        list_builds,
    }
}

/// The human table.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = format!(
        "{:>8} {:>8} {:>8} {:>8} {:>10} {:>18} {:>8}\n",
        "grains", "threads", "steps", "repeats", "median s", "grain-steps/s", "rebuilds"
    );
    for r in rows {
        s += &format!(
            "{:>8} {:>8} {:>8} {:>8} {:>10.3} {:>18.3e} {:>8}\n",
            r.grains, r.threads, r.steps, r.repeats, r.wall_s, r.grain_steps_per_s, r.list_builds
        );
    }
    s
}
