//! One impact (paper, Sect. 2.4): launch the incident grain, detect ejection and
//! rebound, record trajectories, and stop on the stop rule.
//!
//! The world steps; the observers look at it around each step, in this order
//! ([`ImpactRun::advance`]):
//! - the recorder (`recorder.rs`) samples the logged grains before the step;
//! - the step size is set (`step.rs`: fixed, or adaptive to the fastest live contact),
//!   and the world steps;
//! - the detector (`detector.rs`) times the first contact, the rebound and the
//!   ejections, and captures the grains to log;
//! - the active set (`active_set.rs`) wakes the sleepers that moving grains reach;
//! - every check interval (`check.rs`), one survey of the active grains finds the
//!   departures and the grains that fall asleep, the [`Audit`] (when enabled) takes its
//!   checks, and the stop rule decides.
//!
//! Each observer keeps its state in its own part of the impact's state file
//! (`state.rs`, [`IMPACT_STATE`]).

mod active_set;
mod audit;
mod check;
mod detector;
mod error;
mod launch;
/// What an impact records: the format crate's types.
pub use splash_format::record;
mod recorder;
mod saved;
mod shortcuts;
mod state;
mod step;
mod summary;

pub use audit::Audit;
pub use error::ImpactError;
pub use launch::{check_launch_fits, ejection_threshold, launch, INCIDENT_CIRCLE_D};
pub use record::timing_groups;
pub use shortcuts::{records_match, ReachEnergy, Shortcuts, StopRuleKind};
pub use state::IMPACT_STATE;
pub use summary::{summarize, ImpactSummary};

use crate::bed::Bed;
use crate::model::contact::NormalModel;
use crate::model::friction::FrictionModel;
use crate::world::{Status, World};
use active_set::ActiveSet;
use check::{Decision, Reach, StopCheck, Survey};
use detector::Detector;
use glam::DVec3;
pub use record::ReachWatch;
use record::{ImpactCost, ImpactRecord, ImpactSetup, StopRule, TrajectoryFrame};
use recorder::Recorder;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use step::Tally;

/// What to simulate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactOptions {
    pub bed_name: String,
    /// V_I (m/s).
    pub speed: f64,
    /// theta_I (deg) above the horizontal.
    pub angle_deg: f64,
    pub impact_index: u32,
    /// Seed of this impact's random stream (derived by the job plan from the job seed
    /// and the impact's identity).
    pub seed: u64,
    /// Grains are logged once their centre rises this far above the surface (m).
    pub capture_height_above_surface: f64,
    /// Trajectory sampling interval (s).
    pub sample_interval: f64,
    /// Hard time cap (s).
    pub max_time: f64,
    /// Under the kinetic-energy stop rule ([`StopRuleKind::KineticEnergy`]), the
    /// impact may end once the kinetic energy of the moving grains is below this
    /// fraction of E_I (and no grain can still reach z_th ballistically).
    pub ke_stop_fraction: f64,
    /// Check the stop rule and the active set this often (s).
    pub check_interval: f64,
    /// Serialized as `acceleration`, the name logs and states hold.
    #[serde(rename = "acceleration")]
    pub shortcuts: Shortcuts,
    /// The tangential contact with rotation (None: the paper's frictionless model,
    /// and then absent from logs and states, which read as before the option).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<FrictionModel>,
    /// The normal contact law (the paper's Hertz + Tsuji law, and then absent from
    /// logs and states, which read as before the choice). A state of another law
    /// names it, so a resume under another law is refused as one of other options.
    #[serde(default, skip_serializing_if = "NormalModel::is_paper")]
    pub normal: NormalModel,
}

impl ImpactOptions {
    pub fn new(speed: f64, angle_deg: f64, seed: u64) -> ImpactOptions {
        ImpactOptions {
            bed_name: "bed".into(),
            speed,
            angle_deg,
            impact_index: 0,
            seed,
            capture_height_above_surface: 0.005,
            sample_interval: 5e-4,
            max_time: 0.2,
            ke_stop_fraction: 1e-3,
            check_interval: 5e-5,
            shortcuts: Shortcuts::default_mode(),
            model: None,
            normal: NormalModel::HertzTsuji,
        }
    }

    /// E_I of a grain of mass `mass` (kg) at V_I (J).
    fn incident_energy(&self, mass: f64) -> f64 {
        0.5 * mass * self.speed * self.speed
    }
}

/// One impact in progress: [`ImpactRun::advance`] takes one step; [`ImpactRun::save`]
/// captures everything (world, detector, frames so far) so that
/// [`ImpactRun::resume`] continues bit for bit, however often it is interrupted.
pub struct ImpactRun<'b> {
    bed: &'b Bed,
    opts: ImpactOptions,
    setup: ImpactSetup,
    world: World,
    detector: Detector,
    active_set: ActiveSet,
    recorder: Recorder,
    stop: StopCheck,
    /// The last check's reach (kept to reuse its memory).
    reach: Reach,
    /// When the reach rule would have acted, in an impact that runs on past it
    /// ([`Shortcuts::run_on`]).
    watch: Option<ReachWatch>,
    /// Whether the impact runs on to the cap past its stop rule ([`Shortcuts::run_on`]).
    run_on: bool,
    tally: Tally,
    /// Where the work after the last ejection starts (the cost's tail).
    tail: TailMark,
    audit: Option<Audit>,
    /// Prints a line at every check (`SPLASH_DEBUG` set).
    debug: bool,
}

/// Where the work after an impact's last ejection starts, as this process saw it: the
/// grain-steps so far and this thread's CPU seconds when it found the last ejection (or
/// started the impact). Unknown for a resumed impact until it finds an ejection: what
/// ran before the resume is not saved.
#[derive(Clone, Copy, Debug)]
struct TailMark {
    /// Ejections found by then.
    ejections: usize,
    /// Grain-steps and CPU seconds then.
    at: Option<(f64, Option<f64>)>,
}

impl TailMark {
    /// At the start of a new impact.
    fn start() -> TailMark {
        TailMark::at(0, 0.0)
    }

    /// At the `ejections`-th ejection, after `work` grain-steps.
    fn at(ejections: usize, work: f64) -> TailMark {
        TailMark {
            ejections,
            at: Some((work, crate::clock::thread_cpu_seconds())),
        }
    }

    /// Unknown, with `ejections` found before a resume.
    fn unknown(ejections: usize) -> TailMark {
        TailMark {
            ejections,
            at: None,
        }
    }

    /// The grain-steps and CPU seconds since the mark, `work` grain-steps in all.
    fn since(&self, work: f64) -> (Option<f64>, Option<f64>) {
        match self.at {
            Some((w, cpu)) => (
                Some(work - w),
                cpu.zip(crate::clock::thread_cpu_seconds())
                    .map(|(a, b)| b - a),
            ),
            None => (None, None),
        }
    }
}

/// Runs one impact on `bed`. Returns the record, the trajectory frames of the logged
/// grains (every grain whose centre rose above the capture height, and the incident
/// grain), and the machine-dependent cost.
pub fn run_impact(
    bed: &Bed,
    opts: &ImpactOptions,
) -> (ImpactRecord, Vec<TrajectoryFrame>, ImpactCost) {
    let mut run = ImpactRun::new(bed, opts);
    let rule = run.run_to_end();
    run.finish(rule)
}

/// Switches the friction option on, with the springs and spins of a bed settled with
/// it, so that the bed starts held as it settled.
fn load_friction(world: &mut World, model: FrictionModel, bed: &Bed) {
    match &bed.friction {
        Some(state) => world
            .set_friction_state(model, state)
            .expect("a bed's friction state was checked when it was read"),
        None => world
            .set_friction(Some(model))
            .expect("the job validated the friction model"),
    }
}

impl<'b> ImpactRun<'b> {
    /// The impact at its start: bed at rest, incident grain at its start position.
    pub fn new(bed: &'b Bed, opts: &ImpactOptions) -> ImpactRun<'b> {
        let started = Instant::now();
        let shortcuts = &opts.shortcuts;
        let setup = launch(bed, opts, bed.positions.len() as u32);
        let params = step::world_params(bed, shortcuts);
        let mut world = World::new(params, bed.positions.clone(), bed.velocities.clone())
            .expect("bed parameters are valid");
        if !opts.normal.is_paper() {
            // The bed settled under the paper's law; it settles to this one's overlaps
            // from the first step.
            world
                .set_normal_model(opts.normal)
                .expect("the job validated the normal law");
        }
        if let Some(model) = opts.model {
            load_friction(&mut world, model, bed);
        }
        world
            .set_multirate(shortcuts.multirate())
            .expect("the job refused multirate stepping with friction and out of range");
        if shortcuts.active_set {
            ActiveSet::put_bed_to_sleep(&mut world);
        }
        world.add_grain(
            DVec3::from(setup.start_position),
            DVec3::from(setup.start_velocity),
        );
        if shortcuts.adaptive_dt {
            // The adaptive step reads the live bound every step: the force pass takes it.
            world.track_live_bound(true);
        }
        ImpactRun::assemble(bed, opts, world, started)
    }

    /// The impact on `world` (the bed and the incident grain) with its observers at
    /// their start; this process took it up at `started`.
    fn assemble(
        bed: &'b Bed,
        opts: &ImpactOptions,
        mut world: World,
        started: Instant,
    ) -> ImpactRun<'b> {
        // A restored world has the option off; its budgets follow from its lists.
        world.set_clearance_budgets(opts.shortcuts.clearance_budgets);
        world.set_contact_arithmetic(opts.shortcuts.contact_arithmetic);
        let setup = launch(bed, opts, bed.positions.len() as u32);
        ImpactRun {
            bed,
            opts: opts.clone(),
            detector: Detector::new(&world, &setup),
            active_set: ActiveSet::new(&opts.shortcuts, opts.check_interval, world.len()),
            recorder: Recorder::new(opts.sample_interval, opts.model.is_some()),
            stop: StopCheck::new(opts),
            reach: Reach::default(),
            watch: opts.shortcuts.run_on.then(ReachWatch::default),
            run_on: opts.shortcuts.run_on,
            tally: Tally::new(&world, started),
            tail: TailMark::start(),
            audit: None,
            debug: std::env::var_os("SPLASH_DEBUG").is_some(),
            setup,
            world,
        }
    }

    /// Tracks the energy budget, the largest overlap and tunnelling from now on
    /// (costs an energy sum per check). Call before the first step.
    pub fn enable_audit(&mut self) {
        self.world.track_energy(true);
        self.audit = Some(Audit::start(&self.world));
    }

    /// The audit so far, when enabled.
    pub fn audit(&self) -> Option<&Audit> {
        self.audit.as_ref()
    }

    /// Simulated time so far (s).
    pub fn time(&self) -> f64 {
        self.world.time()
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.tally.steps
    }

    /// Takes one step and runs the observers; `Some(rule)` when the impact is over.
    pub fn advance(&mut self) -> Option<StopRule> {
        self.recorder
            .before_step(&self.world, self.detector.captured());
        if self.opts.shortcuts.adaptive_dt {
            step::adapt_step(&mut self.world, &self.opts.shortcuts);
        }
        let step = self.tally.step(&mut self.world);
        self.detector.after_step(&self.world, &step);
        let ejections = self.detector.crossings.ejections.len();
        if ejections != self.tail.ejections {
            self.tail = TailMark::at(ejections, self.tally.active_sum);
        }
        if self.active_set.enabled() {
            let woken = self.active_set.after_step(&mut self.world);
            let ids = woken.iter().map(|w| w.0);
            self.detector.restart(&self.world, ids, step.index);
        }
        // With rates, only a synchronisation point has every velocity of one instant.
        if !self.world.at_sync() || !self.stop.due(&self.world) {
            return None;
        }
        self.check()
    }

    /// The work of a check: the survey, the audit, departures and sleepers, the stop
    /// rule.
    fn check(&mut self) -> Option<StopRule> {
        let hit = self.detector.hit();
        let incident = self.bed.positions.len();
        let survey = Survey::take(
            &self.world,
            &mut self.active_set,
            self.setup.z_th,
            incident,
            hit,
        );
        let e_i = self.opts.incident_energy(self.world.params().mass);
        if let Some(a) = self.audit.as_mut() {
            a.after_check(&self.world, &survey, e_i);
        }
        self.tally.grains_left += survey.departures();
        self.active_set.slept(&survey.changes);
        self.world.set_statuses(&survey.changes);
        let reach = self.stop.wants_reach(hit) || (hit && self.watch.is_some());
        if reach {
            self.take_reach();
            let now = self.world.time();
            if let Some(w) = self.watch.as_mut() {
                check::note(w, &self.reach, now);
            }
        }
        if self.debug {
            self.print_check(&survey, reach, e_i);
        }
        let reach = reach.then_some(&self.reach);
        match self.stop.decide(&self.world, &survey, reach, hit, e_i) {
            Decision::Continue => None,
            Decision::SleepBed => {
                self.sleep_bed();
                None
            }
            Decision::Stop(StopRule::Settled) if self.run_on => None,
            Decision::Stop(rule) => Some(rule),
        }
    }

    /// Takes the reach of every active grain into `self.reach`.
    fn take_reach(&mut self) {
        let ejected = self.detector.ejected();
        let incident = self.bed.positions.len();
        let rebounded = self.detector.crossings.rebound.is_some();
        let spent = |id: usize| ejected[id] || (id == incident && rebounded);
        let eligible = |id: usize| !spent(id);
        let into = std::mem::take(&mut self.reach);
        let (z_th, max_time) = (self.setup.z_th, self.stop.max_time());
        let energy = self.opts.shortcuts.reach_energy;
        self.reach = Reach::take(&self.world, z_th, max_time, energy, eligible, into);
    }

    /// Puts the grains in contact to sleep (only grains in flight can still eject; they
    /// wake what they land on). Without an active set nothing can sleep.
    fn sleep_bed(&mut self) {
        if !self.active_set.enabled() || self.reach.resting.is_empty() {
            return;
        }
        let changes: Vec<(usize, Status)> = self
            .reach
            .resting
            .iter()
            .map(|&id| (id, Status::Asleep))
            .collect();
        self.active_set.slept(&changes);
        self.world.set_statuses(&changes);
    }

    /// One line about a check on stderr.
    fn print_check(&self, survey: &Survey, reach: bool, e_i: f64) {
        let w = &self.world;
        let (bed, flight) = match reach {
            true => (self.reach.bed, self.reach.flight),
            false => (true, true),
        };
        let rates = match w.multirate_gathers() {
            Some(g) => format!(" classes {:?} gathers {g}", w.class_counts()),
            None => String::new(),
        };
        eprintln!(
            "t {:.4} active {} ke/E_I {:.2e} can_reach {} bed {} flight {} dt {:.2e} stages: {}{rates}",
            w.time(),
            w.active_len(),
            survey.ke / e_i,
            survey.can_reach,
            bed,
            flight,
            w.params().dt,
            w.stage_times().split()
        );
    }

    /// Steps until the impact is over; the rule that ended it.
    pub fn run_to_end(&mut self) -> StopRule {
        loop {
            if let Some(rule) = self.advance() {
                return rule;
            }
        }
    }

    /// The record, frames and cost of a finished impact.
    pub fn finish(self, stop_rule: StopRule) -> (ImpactRecord, Vec<TrajectoryFrame>, ImpactCost) {
        let (tail_grain_steps, tail_cpu_seconds) = self.tail.since(self.tally.active_sum);
        let cost = ImpactCost {
            wall_seconds: self.tally.wall_seconds(),
            list_builds: self.tally.list_builds(&self.world),
            cpu_seconds: None,
            tail_grain_steps,
            tail_cpu_seconds,
        };
        let frames = self.recorder.finish(&self.world, self.detector.captured());
        let found = self.detector.crossings;
        let record = ImpactRecord {
            setup: self.setup,
            impact_time: found.impact_time,
            rebound: found.rebound,
            ejections: found.ejections,
            stop_rule,
            end_time: self.world.time(),
            steps: self.tally.steps,
            mean_active_grains: self.tally.active_sum / self.tally.steps.max(1) as f64,
            grains_left: self.tally.grains_left,
            run_on: self.watch,
        };
        (record, frames, cost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bed::BedKind;
    use crate::model::Params;
    use crate::world::{FrictionState, HeldSpring};

    /// Two bed grains, one on the other on the floor, with springs a frictional
    /// settling could have left.
    fn held_pair() -> Bed {
        let params = Params {
            box_side: 0.1,
            ..Params::default()
        };
        let r = params.radius;
        let positions = vec![DVec3::new(0.05, 0.05, r), DVec3::new(0.05, 0.05, 3.0 * r)];
        let spring = |grain, partner, x| HeldSpring {
            grain,
            partner,
            xi: DVec3::new(x, 0.0, 0.0),
            stiffness: 3.0e4,
        };
        let springs = vec![
            spring(0, 1, 1e-8),
            spring(0, FrictionState::FLOOR, -2e-8),
            spring(1, 0, -1e-8),
        ];
        Bed {
            kind: BedKind::Imported,
            params,
            seed: 0,
            velocities: vec![DVec3::ZERO; 2],
            positions,
            notes: String::new(),
            friction: Some(FrictionState {
                model: FrictionModel::with_friction(0.5),
                omega: vec![DVec3::ZERO; 2],
                springs,
            }),
        }
    }

    #[test]
    fn a_frictional_impact_starts_with_the_bed_springs() {
        let bed = held_pair();
        let mut opts = ImpactOptions::new(25.0, 90.0, 0);
        opts.model = Some(FrictionModel::with_friction(0.3));
        let run = ImpactRun::new(&bed, &opts);
        let state = run.world.friction_state().unwrap();
        assert_eq!(state.model, FrictionModel::with_friction(0.3));
        let bed_springs = &bed.friction.as_ref().unwrap().springs;
        assert_eq!(
            &state.springs, bed_springs,
            "the incident grain holds none yet"
        );
        // The frictionless model ignores them.
        let plain = ImpactRun::new(&bed, &ImpactOptions::new(25.0, 90.0, 0));
        assert!(plain.world.friction_state().is_none());
    }

    #[test]
    fn a_multirate_state_resumes_exactly_and_only_with_rates() {
        let mut bed = held_pair();
        bed.friction = None;
        let mut opts = ImpactOptions::new(25.0, 90.0, 0);
        opts.shortcuts.multirate_levels = 3;
        let mut run = ImpactRun::new(&bed, &opts);
        assert_eq!(run.world.multirate().map(|m| m.levels), Some(3));
        for _ in 0..301 {
            run.advance();
        }
        let saved = run.save();
        let mut resumed = ImpactRun::resume(&bed, &opts, &saved).unwrap();
        assert_eq!(resumed.world.snapshot(), run.world.snapshot());
        for _ in 0..200 {
            run.advance();
            resumed.advance();
        }
        assert_eq!(resumed.world.snapshot(), run.world.snapshot());
        let single = ImpactOptions::new(25.0, 90.0, 0);
        assert!(matches!(
            ImpactRun::resume(&bed, &single, &saved),
            Err(ImpactError::OtherOptions { .. })
        ));
    }

    #[test]
    fn a_state_with_rolling_resistance_resumes_exactly_and_only_with_it() {
        let mut bed = held_pair();
        // The upper grain spinning, so that its contact rolls and stretches its
        // rolling spring (the snapshots compared hold the rolling displacements).
        bed.friction.as_mut().unwrap().omega[1] = DVec3::new(0.0, 50.0, 0.0);
        let mut opts = ImpactOptions::new(25.0, 90.0, 0);
        opts.model = Some(FrictionModel {
            rolling: Some(crate::model::contact::SdsRolling {
                friction: 0.1,
                stiffness: 1e4,
                damping: 0.5,
            }),
            ..FrictionModel::with_friction(0.3)
        });
        let mut run = ImpactRun::new(&bed, &opts);
        for _ in 0..200 {
            run.advance();
        }
        let saved = run.save();
        let text = String::from_utf8_lossy(&saved);
        assert!(text.contains("\"rolling\":{\"friction\":0.1,\"stiffness\":10000.0"));
        let resumed = ImpactRun::resume(&bed, &opts, &saved).unwrap();
        assert_eq!(resumed.world.snapshot(), run.world.snapshot());
        // Under other laws a resume is refused as one of other options.
        let mut other = opts.clone();
        other.model = Some(FrictionModel::with_friction(0.3));
        assert!(matches!(
            ImpactRun::resume(&bed, &other, &saved),
            Err(ImpactError::OtherOptions { .. })
        ));
        let plain_state = ImpactRun::new(&bed, &other).save();
        assert!(matches!(
            ImpactRun::resume(&bed, &opts, &plain_state),
            Err(ImpactError::OtherOptions { .. })
        ));
    }
}
