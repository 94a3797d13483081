//! Progress on stderr: indicatif bars when stderr is a terminal (one for the sweep, one
//! per running shard), plain timestamped lines otherwise (logs of batch jobs).

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::rundir::utc_now;

/// Where progress goes.
pub struct Progress {
    bars: Option<Bars>,
    started: Instant,
    total: usize,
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
}

/// A running shard's bar (a no-op in plain mode).
pub struct ShardBar {
    bar: Option<ProgressBar>,
}

impl Progress {
    /// `total` impacts in this invocation's share, `done` of them already finished.
    pub fn new(total: usize, done: usize) -> Progress {
        let bars = std::io::stderr().is_terminal().then(|| {
            let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
            let sweep = multi.add(ProgressBar::new(total as u64));
            sweep.set_style(
                ProgressStyle::with_template(
                    "sweep  [{bar:30}] {pos}/{len} impacts  {per_sec}  ETA {eta}  {msg}",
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
            started: Instant::now(),
            total,
            state: Mutex::new(Counts { done, done_here: 0 }),
        }
    }

    /// A message line (above the bars in a terminal).
    pub fn line(&self, msg: &str) {
        match &self.bars {
            Some(b) => b.multi.suspend(|| eprintln!("splash: {msg}")),
            None => eprintln!("{} splash: {msg}", utc_now()),
        }
    }

    /// A bar for shard `id` with `total` impacts, `done` of them finished.
    pub fn shard(&self, id: &str, total: usize, done: usize) -> ShardBar {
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
                ShardBar { bar: Some(bar) }
            }
            None => ShardBar { bar: None },
        }
    }

    /// One impact of `shard` finished (`k` of `n` in the shard).
    pub fn impact_done(&self, bar: &ShardBar, shard: &str, k: usize, n: usize, wall: f64) {
        let (done, done_here) = {
            let mut c = self.state.lock().expect("progress lock");
            c.done += 1;
            c.done_here += 1;
            (c.done, c.done_here)
        };
        if let Some(b) = &bar.bar {
            b.set_position(k as u64);
            b.set_message(format!("last impact {wall:.1} s"));
        }
        match &self.bars {
            Some(b) => b.sweep.set_position(done as u64),
            None => {
                let elapsed = self.started.elapsed().as_secs_f64();
                let rate = done_here as f64 / elapsed.max(1e-9);
                let eta = (self.total - done.min(self.total)) as f64 / rate.max(1e-9);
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
