//! Progress on stderr: indicatif bars when stderr is a terminal (one for the sweep, one
//! per running shard), plain timestamped lines otherwise (logs of batch jobs).
//!
//! The ETA prices each impact left at its own ensemble's mean wall time, from the
//! checkpoints and the impacts this invocation finishes, over the wall seconds of work
//! the threads get done per second. One rate over all impacts would not do: ensembles
//! differ by 20x in cost and the breadth-first order runs them in turn, so such a rate
//! swings by 2x through a sweep.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::rundir::utc_now;

/// Where progress goes.
pub struct Progress {
    bars: Option<Bars>,
    total: usize,
    threads: usize,
    state: Mutex<Counts>,
}

struct Bars {
    multi: MultiProgress,
    sweep: ProgressBar,
}

struct Counts {
    /// Impacts done, counting those of earlier invocations.
    done: usize,
    /// Impacts done by this invocation (for the rate).
    done_here: usize,
    /// The wall seconds of those impacts, summed over the threads.
    work_here_s: f64,
    /// When the first shard started, after its bed was ready: the clock of the work
    /// per second (preparing a bed is not impact work).
    shards_started: Option<Instant>,
    workload: Workload,
}

/// The impacts left per ensemble and what each ensemble's impacts took.
#[derive(Clone, Debug, Default)]
pub struct Workload {
    ensembles: Vec<EnsembleLoad>,
}

#[derive(Clone, Copy, Debug, Default)]
struct EnsembleLoad {
    left: usize,
    /// Wall seconds of the impacts with a recorded wall time, and their number.
    wall_s: f64,
    timed: usize,
}

impl Workload {
    /// For `ensembles` ensembles, nothing left yet.
    pub fn new(ensembles: usize) -> Workload {
        Workload {
            ensembles: vec![EnsembleLoad::default(); ensembles],
        }
    }

    /// `n` impacts of ensemble `e` are left.
    pub fn add_left(&mut self, e: usize, n: usize) {
        self.ensembles[e].left += n;
    }

    /// An impact of ensemble `e` took `wall_s` (done before, or done now when
    /// `just_done`, which takes it from those left).
    pub fn add_timed(&mut self, e: usize, wall_s: f64, just_done: bool) {
        let l = &mut self.ensembles[e];
        l.wall_s += wall_s;
        l.timed += 1;
        if just_done {
            l.left = l.left.saturating_sub(1);
        }
    }

    /// Wall seconds of work left: each ensemble's impacts at its mean, or at the mean
    /// over all timed impacts where it has none; `None` before any impact is timed.
    pub fn seconds_left(&self) -> Option<f64> {
        let (wall, timed) = self
            .ensembles
            .iter()
            .fold((0.0, 0), |(w, n), l| (w + l.wall_s, n + l.timed));
        let overall = (timed > 0).then(|| wall / timed as f64)?;
        Some(
            self.ensembles
                .iter()
                .map(|l| {
                    let mean = if l.timed > 0 {
                        l.wall_s / l.timed as f64
                    } else {
                        overall
                    };
                    l.left as f64 * mean
                })
                .sum(),
        )
    }
}

/// A running shard's bar (a no-op in plain mode), and its ensemble.
pub struct ShardBar {
    bar: Option<ProgressBar>,
    ensemble: usize,
}

impl Progress {
    /// `total` impacts in this invocation's share, `done` of them already finished, the
    /// `workload` left, run on `threads` threads.
    pub fn new(total: usize, done: usize, workload: Workload, threads: usize) -> Progress {
        let bars = std::io::stderr().is_terminal().then(|| {
            let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
            let sweep = multi.add(ProgressBar::new(total as u64));
            sweep.set_style(
                ProgressStyle::with_template(
                    "sweep  [{bar:30}] {pos}/{len} impacts  {per_sec}  {msg}",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            sweep.set_position(done as u64);
            sweep.reset_eta();
            sweep.enable_steady_tick(Duration::from_secs(1));
            Bars { multi, sweep }
        });
        Progress {
            bars,
            total,
            threads,
            state: Mutex::new(Counts {
                done,
                done_here: 0,
                work_here_s: 0.0,
                shards_started: None,
                workload,
            }),
        }
    }

    /// A message line (above the bars in a terminal).
    pub fn line(&self, msg: &str) {
        match &self.bars {
            Some(b) => b.multi.suspend(|| eprintln!("splash: {msg}")),
            None => eprintln!("{} splash: {msg}", utc_now()),
        }
    }

    /// A bar for shard `id` of ensemble `ensemble` with `total` impacts, `done` of them
    /// finished.
    pub fn shard(&self, id: &str, ensemble: usize, total: usize, done: usize) -> ShardBar {
        self.state
            .lock()
            .expect("progress lock")
            .shards_started
            .get_or_insert_with(Instant::now);
        match &self.bars {
            Some(b) => {
                let bar = b
                    .multi
                    .add(ProgressBar::new(total as u64).with_prefix(id.to_string()));
                bar.set_style(
                    ProgressStyle::with_template("  {prefix:24} [{bar:20}] {pos}/{len}  {msg}")
                        .expect("a valid template")
                        .progress_chars("=> "),
                );
                bar.set_position(done as u64);
                ShardBar {
                    bar: Some(bar),
                    ensemble,
                }
            }
            None => ShardBar {
                bar: None,
                ensemble,
            },
        }
    }

    /// One impact of `shard` finished (`k` of `n` in the shard).
    pub fn impact_done(&self, bar: &ShardBar, shard: &str, k: usize, n: usize, wall: f64) {
        let (done, rate, eta) = {
            let mut c = self.state.lock().expect("progress lock");
            c.done += 1;
            c.done_here += 1;
            c.work_here_s += wall;
            c.workload.add_timed(bar.ensemble, wall, true);
            // Work done per second since the first shard started: the threads kept busy,
            // at most all of them (an impact resumed from a saved state brings the wall
            // time of the processes before).
            let working = c
                .shards_started
                .map_or(0.0, |t| t.elapsed().as_secs_f64())
                .max(1e-9);
            let busy = (c.work_here_s / working).min(self.threads as f64);
            let eta = c.workload.seconds_left().map(|w| w / busy.max(1e-9));
            let rate = c.done_here as f64 / working;
            (c.done, rate, eta.unwrap_or(f64::NAN))
        };
        if let Some(b) = &bar.bar {
            b.set_position(k as u64);
            b.set_message(format!("last impact {wall:.1} s"));
        }
        match &self.bars {
            Some(b) => {
                b.sweep.set_position(done as u64);
                b.sweep.set_message(format!("ETA {}", human_seconds(eta)));
            }
            None => {
                eprintln!(
                    "{} splash: {shard} impact {k}/{n} done in {wall:.2} s; {done}/{} impacts, {rate:.2} impacts/s, ETA {}",
                    utc_now(),
                    self.total,
                    human_seconds(eta)
                );
            }
        }
    }

    /// The shard's bar is done with.
    pub fn shard_finished(&self, bar: ShardBar) {
        if let Some(b) = bar.bar {
            b.finish_and_clear();
            if let Some(bars) = &self.bars {
                bars.multi.remove(&b);
            }
        }
    }

    /// Clears the bars (before the summary table).
    pub fn finish(&self) {
        if let Some(b) = &self.bars {
            b.sweep.finish_and_clear();
        }
    }
}

/// `42 s`, `3.5 min`, `2.1 h`.
pub fn human_seconds(s: f64) -> String {
    if !s.is_finite() {
        "-".into()
    } else if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_work_left_prices_each_ensemble_at_its_own_mean() {
        let mut w = Workload::new(3);
        assert_eq!(w.seconds_left(), None);
        w.add_left(0, 10);
        w.add_left(1, 10);
        w.add_left(2, 4);
        // Ensemble 0 costs 2 s an impact, ensemble 1 40 s; ensemble 2 has no time yet
        // and is priced at the mean of the three timed impacts, (2 + 2 + 40) / 3.
        w.add_timed(0, 2.0, false);
        w.add_timed(0, 2.0, true);
        w.add_timed(1, 40.0, true);
        let left = 9.0 * 2.0 + 9.0 * 40.0 + 4.0 * 44.0 / 3.0;
        // Sums of a few exact binary fractions and one division: rounding only.
        assert!((w.seconds_left().unwrap() - left).abs() < 1e-9);
    }
}
