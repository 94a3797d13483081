//! The seam between the step and the back-end that runs its stages: kick-drift,
//! neighbour rebuild and force-kick are the [`Stages`] of a back-end, and today's is
//! [`Cpu`], the passes on the CPU chunked on rayon's pool (`chunks`). Another back-end
//! (GPU, SIMD) is another implementation, not an edit of every pass. Each stage's wall
//! time is counted ([`StageTimes`], as rapier's pipeline counters), for `splash bench`
//! and the impact's `SPLASH_DEBUG` lines.

use super::World;
use std::time::{Duration, Instant};

/// The stages of a step, as a back-end runs them on a world.
pub(super) trait Stages {
    /// Half kick, drift, velocity prediction; returns the largest squared move since
    /// the last list build, scaled to its budget.
    fn kick_drift(&self, world: &mut World, dt: f64) -> f64;
    /// Re-orders the slots and rebuilds the neighbour lists.
    fn rebuild(&self, world: &mut World);
    /// Forces, accelerations and (with `kick`) the second half kick.
    fn force_kick(&self, world: &mut World, dt: f64, kick: bool);
}

/// The CPU back-end: the passes of `integration`, `neighbours` and `forces`.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Cpu;

impl Stages for Cpu {
    fn kick_drift(&self, world: &mut World, dt: f64) -> f64 {
        world.kick_drift(dt)
    }
    fn rebuild(&self, world: &mut World) {
        world.rebuild_lists();
    }
    fn force_kick(&self, world: &mut World, dt: f64, kick: bool) {
        world.force_kick(dt, kick);
    }
}

/// Wall time spent in each stage since the world was made or restored (a restored
/// world starts from zero: the times are not part of its state).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    pub kick_drift: Duration,
    pub rebuild: Duration,
    pub force_kick: Duration,
}

impl StageTimes {
    /// The three stages' sum.
    pub fn total(&self) -> Duration {
        self.kick_drift + self.rebuild + self.force_kick
    }

    /// What was spent between `earlier` and these.
    pub fn since(&self, earlier: &StageTimes) -> StageTimes {
        StageTimes {
            kick_drift: self.kick_drift - earlier.kick_drift,
            rebuild: self.rebuild - earlier.rebuild,
            force_kick: self.force_kick - earlier.force_kick,
        }
    }

    /// "kick-drift A s (a %), rebuild B s (b %), force-kick C s (c %)".
    pub fn split(&self) -> String {
        let total = self.total().as_secs_f64().max(f64::MIN_POSITIVE);
        let part = |name: &str, d: Duration| {
            let s = d.as_secs_f64();
            format!("{name} {s:.3} s ({:.0} %)", 100.0 * s / total)
        };
        [
            part("kick-drift", self.kick_drift),
            part("rebuild", self.rebuild),
            part("force-kick", self.force_kick),
        ]
        .join(", ")
    }
}

/// Adds the wall time of `f` to `into`.
#[inline(always)]
pub(super) fn timed<R>(into: &mut Duration, f: impl FnOnce() -> R) -> R {
    let t = Instant::now();
    let r = f();
    *into += t.elapsed();
    r
}
