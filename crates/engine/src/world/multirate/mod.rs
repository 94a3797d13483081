//! Multirate stepping (an option, off in a new or restored world): a grain whose own
//! contacts are slow takes its contact forces every 2^k base steps, k its *class*
//! (0 up to [`Multirate::levels`]), as an impulse (Verlet-I / r-RESPA) integrator does.
//!
//! # The scheme
//! Every active grain still drifts and kicks at the base step h (the kick-drift pass is
//! unchanged); what a class saves is the force pass. A pair of grains of classes k_i
//! and k_j *ticks* at the finer of the two, k = min(k_i, k_j), at the boundaries n that
//! 2^k divides (n counted from the last synchronisation point, so every class ticks
//! at a synchronisation point, every 2^levels base steps). When it ticks, both grains
//! take its force F with the weight 2^k, so the step's two half kicks give each the
//! impulse 2^k h F: the same number with opposite signs, as the pair's force is
//! antisymmetric bit for bit (it is a function of the differences x_i - x_j,
//! v_i - v_j). Total momentum is therefore conserved to the rounding of each grain's
//! sum, as in the single-rate step. A pair with a sleeper ticks at the active grain's
//! class (the sleeper is an obstacle, as in the single-rate step); the floor and walls
//! at the grain's own class; gravity and the preparation drag every base step. A grain
//! none of whose pairs ticks (and which does not tick itself) skips its gather: its
//! acceleration is gravity's.
//!
//! # Classes
//! A grain's class comes from the longest step its own contacts allow, measured in
//! every pass in which it gathers, over its whole neighbour list (not only the pairs
//! that tick): the contact duration at twice (the margin) the larger of its fastest
//! relative speed to a listed grain (its own speed near the floor or a wall, as the
//! live bound counts it) and the speed whose head-on collision reaches its largest
//! overlap (for the Hertz law v^2 = 4 K delta^{5/2} / (5 m*), the inverse of
//! `hertz_max_overlap`: a contact resting at a deep overlap is as stiff as a fast
//! one), divided by the same steps per contact as the base step; and no longer than
//! half the skin over its own speed, so that it gathers at least twice while it
//! crosses the skin towards a wall. The class is the largest k with 2^k h within that
//! step. Classes are reassigned both ways only at a synchronisation point (the step
//! after one starts a block); in between a grain is only promoted (to a finer class),
//! at the next pass, as soon as its measure asks for it. That catches every
//! speed-up: a pair's relative velocity changes only when one of its grains takes an
//! impulse (gravity changes no relative velocity), and a grain that takes one gathers
//! and measures again at its next tick at the latest; one impulse changes a velocity
//! by about 1/steps-per-contact of a contact's change, well inside the margin. A pair
//! can also appear: after every list rebuild every active grain is measured before
//! the pass (and promoted), so a grain flying into the lists is classed before it
//! touches (while every grain is in class 0 that waits for the block's end, as no
//! class can be finer). A woken or added grain starts in class 0: its pairs tick
//! every step, so its partners measure at once, and a wake lists no other new pair.
//!
//! # Interactions
//! - The adaptive base step follows the live bound as before (the pass takes it from
//!   the grains that gather; a class that does not tick keeps the bound it had at its
//!   last tick). It may shrink at any step but grows only at a synchronisation point,
//!   so that a block's impulses use the step they were weighted with (a shrink inside
//!   a block over-weights the impulses given at its start by at most the shrink).
//! - An impact's checks (sleep, departures, audit, stop rule) wait for a
//!   synchronisation point (`World::at_sync`): only there are the velocities of every
//!   pair those of the same instant, so that the energy books close.
//! - Damping is evaluated at the predicted velocity v + h/2 a as before, a being the
//!   weighted acceleration: for a pair ticking every 2^k steps that prediction is first
//!   order in the pair's own step; its work is booked exactly as the kick applies it,
//!   so the energy budget still closes.
//! - The friction option is refused: its tangential springs and spins would need rates
//!   of their own.
//! - Inside a block whose grains are all in class 0 no class can change before the
//!   block ends, so the single-rate pass runs (the same forces: every weight is 1).
//!
//! # What it buys
//! Little in an impact (docs/measurements.md, "Multirate stepping"): the Hertz contact
//! lasts t_c ~ v^(-1/5), so a class with twice the step needs approaches 32 times
//! slower than the one the base step follows, and the grains an impact keeps awake are
//! nearly all in class 0 while the wave runs. A bed integrated whole at a fixed step
//! (`splash bench --multirate`) gains 1.45x.

mod kernel;
#[cfg(test)]
mod tests;

use super::chunks::for_each_chunk;
use super::forces::kernel::Gather;
use super::forces::Forces;
use super::snapshot_error::SnapshotError;
use super::{World, CHUNK};
use crate::model::contact::Laws;
use crate::model::Params;
use crate::store::{Decoder, Encoder};
use kernel::{MeasurePass, RateCtx, RateOut};
use thiserror::Error;

/// The most classes above the base one.
pub const MAX_LEVELS: u32 = 4;

/// The factor on a grain's measured speed before its contact duration is taken: its
/// approach may double before it gathers again and still get the steps per contact
/// (t_c falls as v^(-1/5), so the margin costs 13 % of the step).
const SPEED_MARGIN: f64 = 2.0;

/// The multirate option's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Multirate {
    /// The slowest class: its grains take their contacts every 2^levels base steps
    /// (1 to [`MAX_LEVELS`]).
    pub levels: u32,
    /// Steps of its own a grain's fastest contact must get (the base step's rule).
    pub steps_per_contact: f64,
}

/// A multirate setting refused.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum MultirateError {
    #[error("multirate levels = {0} is outside its allowed range [1, {MAX_LEVELS}]")]
    Levels(u32),
    #[error("multirate steps per contact = {0} is outside its allowed range [10, 1000]")]
    StepsPerContact(f64),
    #[error(
        "multirate stepping is not available with the friction option (its tangential \
         springs and spins would need rates of their own)"
    )]
    Friction,
}

impl Multirate {
    pub fn validate(&self) -> Result<(), MultirateError> {
        if !(1..=MAX_LEVELS).contains(&self.levels) {
            return Err(MultirateError::Levels(self.levels));
        }
        if !(10.0..=1000.0).contains(&self.steps_per_contact) {
            return Err(MultirateError::StepsPerContact(self.steps_per_contact));
        }
        Ok(())
    }
}

/// The multirate state: each grain's class and last measure (by grain id, so that
/// slot moves need not carry them), where the block stands, and the live bound each
/// class had at its last tick.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Rates {
    config: Multirate,
    /// Class by grain id.
    class: Vec<u8>,
    /// Each grain's measure when it last gathered.
    measure: Vec<Measure>,
    /// Boundaries since the last synchronisation point (0 right after one).
    since_sync: u32,
    /// The squared live bound of each class's grains at its last tick.
    class_bound2: [f64; MAX_LEVELS as usize + 1],
    /// The lists or the statuses changed since the last pass: every grain is measured
    /// before the next.
    recheck: bool,
    /// Gathers done (grain force evaluations), for the measurements.
    gathers: u64,
}

/// Working memory of the multirate pass (no state between calls).
#[derive(Clone, Debug, Default)]
pub(super) struct RateScratch {
    /// Class by slot, for the pass.
    rate: Vec<u8>,
    /// Measure by slot from the pass (`need2` negative: not measured).
    measure: Vec<Measure>,
    out: Vec<RateOut>,
}

/// What a grain's pass measured: the squared speed its contacts are resolved for
/// (the margin in it) and its own squared speed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Measure {
    pub(super) need2: f64,
    pub(super) speed2: f64,
}

impl Measure {
    /// A grain not yet measured: class 0 (no class admits it).
    const UNKNOWN: Measure = Measure {
        need2: f64::INFINITY,
        speed2: f64::INFINITY,
    };
    /// Not measured in this pass.
    const NONE: Measure = Measure {
        need2: -1.0,
        speed2: -1.0,
    };
}

/// How a grain's speeds and overlap become its measure (see the module doc).
#[derive(Clone, Copy)]
pub(super) struct Criterion {
    /// 4 K / (5 m*) of the grain-grain Hertz law (0 for a law whose contact time does
    /// not depend on the overlap).
    overlap_speed2: f64,
}

impl Criterion {
    fn new(forces: &Forces) -> Criterion {
        let overlap_speed2 = match forces.laws {
            Laws::HertzTsuji(gg, _) => 4.0 * gg.hertz / (5.0 * gg.reduced_mass),
            Laws::Hooke(..) => 0.0,
        };
        Criterion { overlap_speed2 }
    }

    /// The measure of a grain whose squared fastest relative speed is `m2`, largest
    /// overlap `delta` and own squared speed `speed2`.
    #[inline(always)]
    pub(super) fn measure(&self, m2: f64, delta: f64, speed2: f64) -> Measure {
        let delta2 = if delta > 0.0 {
            self.overlap_speed2 * delta * delta * delta.sqrt()
        } else {
            0.0
        };
        Measure {
            need2: SPEED_MARGIN * SPEED_MARGIN * m2.max(delta2),
            speed2,
        }
    }
}

/// The squared speeds up to which each class admits a grain at base step `h`: its
/// contacts (the contact duration at that speed over the steps per contact reaches
/// 2^k h) and its travel (half the skin in 2^k h).
#[derive(Clone, Copy, Debug)]
struct Thresholds {
    levels: u32,
    contact2: [f64; MAX_LEVELS as usize + 1],
    travel2: [f64; MAX_LEVELS as usize + 1],
}

impl Thresholds {
    fn new(forces: &Forces, params: &Params, config: &Multirate, h: f64) -> Thresholds {
        let mut t = Thresholds {
            levels: config.levels,
            contact2: [0.0; MAX_LEVELS as usize + 1],
            travel2: [0.0; MAX_LEVELS as usize + 1],
        };
        for k in 0..=config.levels as usize {
            let step = f64::from(1u32 << k) * h;
            let duration = step * config.steps_per_contact;
            t.contact2[k] = match forces.laws {
                // t_c(v) = t_c(1) v^(-1/5) (hertz_contact_time), so v = (t_c(1)/T)^5.
                Laws::HertzTsuji(gg, _) => (gg.hertz_contact_time(1.0) / duration).powi(10),
                Laws::Hooke(..) if forces.contact_time(1.0) >= duration => f64::INFINITY,
                Laws::Hooke(..) => -1.0,
            };
            let travel = 0.5 * params.skin / step;
            t.travel2[k] = travel * travel;
        }
        t
    }

    /// The largest class that admits a grain of measure `m`.
    fn class(&self, m: &Measure) -> u8 {
        let mut k = 0;
        while k < self.levels as usize
            && m.need2 <= self.contact2[k + 1]
            && m.speed2 <= self.travel2[k + 1]
        {
            k += 1;
        }
        k as u8
    }
}

impl Rates {
    fn new(config: Multirate, n: usize) -> Rates {
        Rates {
            config,
            class: vec![0; n],
            measure: vec![Measure::UNKNOWN; n],
            since_sync: 0,
            class_bound2: [0.0; MAX_LEVELS as usize + 1],
            recheck: true,
            gathers: 0,
        }
    }

    /// A grain added or woken: class 0 until it is measured.
    fn start_grain(&mut self, id: usize) {
        if id >= self.class.len() {
            self.class.resize(id + 1, 0);
            self.measure.resize(id + 1, Measure::UNKNOWN);
        }
        self.class[id] = 0;
        self.measure[id] = Measure::UNKNOWN;
    }

    /// Each active slot's class for the coming pass, from its measure and the
    /// classes' thresholds: either way at a block's start, else only finer.
    fn assign(&mut self, ids: &[u32], thresholds: &Thresholds, rate: &mut Vec<u8>) {
        let start = self.since_sync == 0;
        rate.clear();
        for &id in ids {
            let id = id as usize;
            let want = thresholds.class(&self.measure[id]);
            let c = if start {
                want
            } else {
                self.class[id].min(want)
            };
            self.class[id] = c;
            rate.push(c);
        }
    }

    /// Keeps the measures the pass took (slot order) by grain id.
    fn take_measures(&mut self, ids: &[u32], measures: &[Measure]) {
        for (&id, m) in ids.iter().zip(measures) {
            if m.need2 >= 0.0 {
                self.measure[id as usize] = *m;
            }
        }
    }

    pub(super) fn encode(&self, e: &mut Encoder) {
        e.u32(self.config.levels);
        e.f64(self.config.steps_per_contact);
        e.u32(self.since_sync);
        e.f64s(&self.class_bound2);
        e.bool(self.recheck);
        e.u64(self.gathers);
        e.bytes(&self.class);
        e.f64s(&self.measure.iter().map(|m| m.need2).collect::<Vec<_>>());
        e.f64s(&self.measure.iter().map(|m| m.speed2).collect::<Vec<_>>());
    }

    /// Reads what [`Rates::encode`] wrote for a world of `n` grains.
    pub(super) fn decode(d: &mut Decoder, n: usize) -> Result<Rates, SnapshotError> {
        let config = Multirate {
            levels: d.u32()?,
            steps_per_contact: d.f64()?,
        };
        let bad = |why| Err(SnapshotError::Multirate(why));
        if config.validate().is_err() {
            return bad("settings out of range");
        }
        let since_sync = d.u32()?;
        let bounds = d.f64s()?;
        let recheck = d.bool()?;
        let gathers = d.u64()?;
        let class = d.bytes()?;
        let need2 = d.f64s()?;
        let speed2 = d.f64s()?;
        if since_sync >= 1 << config.levels {
            return bad("block position past the block");
        }
        if class.len() != n || need2.len() != n || speed2.len() != n {
            return bad("arrays of another length than the grains");
        }
        if class.iter().any(|&c| u32::from(c) > config.levels) {
            return bad("a class above the levels");
        }
        let Ok(class_bound2) = bounds.try_into() else {
            return bad("bounds of another number than the classes");
        };
        Ok(Rates {
            config,
            class,
            measure: need2
                .into_iter()
                .zip(speed2)
                .map(|(need2, speed2)| Measure { need2, speed2 })
                .collect(),
            since_sync,
            class_bound2,
            recheck,
            gathers,
        })
    }
}

impl World {
    /// Switches multirate stepping on (see the module doc) or off; forces are evaluated
    /// at once, a synchronisation point (off in a single-rate world changes nothing).
    /// Refused with the friction option.
    pub fn set_multirate(&mut self, config: Option<Multirate>) -> Result<(), MultirateError> {
        if config.is_none() && self.rates.is_none() {
            return Ok(());
        }
        if let Some(c) = &config {
            c.validate()?;
            if self.friction.is_some() {
                return Err(MultirateError::Friction);
            }
        }
        self.rates = config.map(|c| Rates::new(c, self.grains.len()));
        self.refresh_forces();
        Ok(())
    }

    /// The multirate settings in force (None: single-rate).
    pub fn multirate(&self) -> Option<Multirate> {
        self.rates.as_ref().map(|r| r.config)
    }

    /// Whether the last force evaluation was a synchronisation point, where every
    /// pair's velocities are of the same instant (always, single-rate).
    pub fn at_sync(&self) -> bool {
        self.rates.as_ref().is_none_or(|r| r.since_sync == 0)
    }

    /// The class of grain `id` (None single-rate; meaningful for active grains).
    pub fn multirate_class(&self, id: usize) -> Option<u32> {
        self.rates.as_ref().map(|r| u32::from(r.class[id]))
    }

    /// Active grains by class (empty single-rate).
    pub fn class_counts(&self) -> Vec<usize> {
        let Some(r) = &self.rates else {
            return Vec::new();
        };
        let mut out = vec![0; r.config.levels as usize + 1];
        for &id in &self.grains.ids[..self.grains.n_active] {
            out[r.class[id as usize] as usize] += 1;
        }
        out
    }

    /// Grain force evaluations done so far (None single-rate, where each step gathers
    /// every active grain).
    pub fn multirate_gathers(&self) -> Option<u64> {
        self.rates.as_ref().map(|r| r.gathers)
    }

    /// The multirate part of status changes: a woken grain starts in class 0 (its
    /// pairs then tick every step, so its partners gather and measure; the lists gain
    /// no other pair, so nothing else needs measuring).
    pub(super) fn rates_after_statuses(&mut self, woken: impl Iterator<Item = usize>) {
        if let Some(r) = self.rates.as_mut() {
            woken.for_each(|id| r.start_grain(id));
        }
    }

    /// The multirate part of an added grain or a list rebuild.
    pub(super) fn rates_after_lists(&mut self) {
        let n = self.grains.len();
        if let Some(r) = self.rates.as_mut() {
            if r.class.len() < n {
                r.start_grain(n - 1);
            }
            // New pairs may be listed.
            r.recheck = true;
        }
    }

    /// The force pass with rates (see the module doc); without `kick` a
    /// synchronisation point where every pair is evaluated, nothing kicked.
    pub(super) fn force_kick_multirate(&mut self, dt: f64, kick: bool) {
        let mut rates = self.rates.take().expect("multirate is on");
        let mut scratch = std::mem::take(&mut self.scratch.rates);
        let levels = rates.config.levels;
        if !kick {
            rates.since_sync = 0;
            rates.recheck = true;
        }
        let boundary = if kick {
            rates.since_sync + 1
        } else {
            1 << levels
        };
        let level = boundary.trailing_zeros().min(levels);
        let na = self.grains.n_active;
        // Inside a block with every grain in class 0 no class can change before the
        // block ends: the single-rate pass gives the same forces (weights 1), and the
        // measures wait for the synchronisation pass (a pending re-measure for the
        // next block's start).
        let ids = &self.grains.ids[..na];
        let all_fine = rates.since_sync != 0 && ids.iter().all(|&id| rates.class[id as usize] == 0);
        if all_fine && level < levels {
            self.rates = Some(rates);
            self.scratch.rates = scratch;
            return self.force_kick_fine(dt, kick, level);
        }
        let crit = Criterion::new(&self.forces);
        if rates.recheck {
            self.measure_all(&crit, &mut scratch.measure);
            rates.take_measures(&self.grains.ids[..na], &scratch.measure);
            rates.recheck = false;
        }
        let thresholds = Thresholds::new(&self.forces, &self.params, &rates.config, dt);
        rates.assign(&self.grains.ids[..na], &thresholds, &mut scratch.rate);
        scratch.measure.resize(na, Measure::NONE);
        scratch.out.resize(na.div_ceil(CHUNK), RateOut::default());
        let track = self.books.track_energy;
        crate::with_kernel_laws!(self.forces.laws, self.arithmetic, |gg, gw| {
            let ctx = RateCtx {
                gather: Gather::new(
                    &self.grains.pos,
                    &self.grains.vpred,
                    &self.lists,
                    &self.params,
                ),
                gg,
                gw,
                inv_mass: 1.0 / self.params.mass,
                mass: self.params.mass,
                gravity: self.forces.gravity(self.params.gravity),
                drag: self.forces.drag,
                rate: &scratch.rate,
                level,
                crit,
                half: 0.5 * dt,
                track,
                kick,
            };
            let parts = (
                &mut self.grains.acc[..na],
                &mut self.grains.vel[..na],
                &mut self.grains.fdiss[..na],
                &mut scratch.measure[..na],
            );
            for_each_chunk(self.isa, na, parts, &mut scratch.out, &ctx);
        });
        rates.take_measures(&self.grains.ids[..na], &scratch.measure);
        let mut bound2 = 0.0_f64;
        let mut class_max = [0.0_f64; MAX_LEVELS as usize + 1];
        let mut work = 0.0;
        for o in &scratch.out {
            bound2 = bound2.max(o.bound2);
            for (m, &b) in class_max.iter_mut().zip(&o.class_bound2) {
                *m = m.max(b);
            }
            work += o.work;
            rates.gathers += o.gathered;
        }
        for k in 0..=levels as usize {
            if k as u32 <= level {
                rates.class_bound2[k] = class_max[k];
            } else {
                bound2 = bound2.max(rates.class_bound2[k]);
            }
        }
        if self.bound.track {
            self.bound.bound2 = bound2;
        }
        if kick {
            if track {
                // The work is negative: energy leaves through the dissipative forces.
                self.books.dissipated -= work;
            }
            self.books.counters.grain_steps += na as u64;
            rates.since_sync = boundary % (1 << levels);
        }
        self.rates = Some(rates);
        self.scratch.rates = scratch;
    }

    /// The pass of a boundary `level` inside a block whose grains are all in class 0:
    /// the single-rate force pass, the class bounds of the classes that tick taken
    /// from it (the others are empty).
    fn force_kick_fine(&mut self, dt: f64, kick: bool, level: u32) {
        let mut rates = self.rates.take().expect("multirate is on");
        self.force_kick(dt, kick);
        for k in 0..=level as usize {
            rates.class_bound2[k] = if k == 0 { self.bound.bound2 } else { 0.0 };
        }
        rates.gathers += self.grains.n_active as u64;
        if kick {
            rates.since_sync += 1;
        }
        self.rates = Some(rates);
    }

    /// Every active slot's measure by a pass of its own (after the lists changed),
    /// into `measures` (slot order).
    fn measure_all(&self, crit: &Criterion, measures: &mut Vec<Measure>) {
        let na = self.grains.n_active;
        measures.clear();
        measures.resize(na, Measure::NONE);
        let body = MeasurePass {
            gather: self.gather(),
            crit: *crit,
        };
        let mut out = vec![(); na.div_ceil(CHUNK)];
        for_each_chunk(self.isa, na, &mut measures[..], &mut out, &body);
    }
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn a_class_is_the_largest_power_of_two_whose_step_resolves_the_measure() {
        let p = Params::default();
        let forces = Forces::new(
            &p,
            crate::world::forces::ForceSettings {
                normal: crate::model::contact::NormalModel::HertzTsuji,
                damped: true,
                drag: 0.0,
            },
        );
        let config = Multirate {
            levels: 3,
            steps_per_contact: 40.0,
        };
        let gg = p.grain_grain();
        // The base step of a 20 m/s approach.
        let h = gg.hertz_contact_time(20.0) / 40.0;
        let t = Thresholds::new(&forces, &p, &config, h);
        let at = |v: f64| Measure {
            need2: v * v,
            speed2: 0.0,
        };
        // Class k admits speeds whose contact lasts 40 * 2^k h: 20 m/s / 32^k.
        assert_eq!(t.class(&at(20.0)), 0);
        assert_eq!(t.class(&at(20.0 / 32.0 * 1.01)), 0);
        assert_eq!(t.class(&at(20.0 / 32.0 * 0.99)), 1);
        assert_eq!(t.class(&at(20.0 / 1024.0 * 0.99)), 2);
        assert_eq!(t.class(&at(0.0)), 3);
        assert_eq!(t.class(&Measure::UNKNOWN), 0);
        // Travel: half the 1 mm skin in 8 h at rest-contacts' speed.
        let fast = Measure {
            need2: 0.0,
            speed2: (0.5e-3 / (8.0 * h) * 1.01).powi(2),
        };
        assert_eq!(t.class(&fast), 2);
    }

    #[test]
    fn settings_out_of_range_are_refused() {
        let ok = Multirate {
            levels: 3,
            steps_per_contact: 40.0,
        };
        assert!(ok.validate().is_ok());
        for bad in [
            Multirate { levels: 0, ..ok },
            Multirate { levels: 5, ..ok },
            Multirate {
                steps_per_contact: 5.0,
                ..ok
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }
}
