//! One impact (paper, Sect. 2.4): launch the incident grain, detect ejection and
//! rebound, record trajectories, and stop on the stop rule.
//!
//! The world steps; the observers here (detector, recorder, stop rule, and in the
//! accelerated modes the active-set policy and the adaptive step) look at it between
//! steps.

pub mod record;

use crate::bed::{surface_height, Bed};
use crate::model::Params;
use crate::world::{Status, World};
use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use record::{Crossing, ImpactCost, ImpactRecord, ImpactSetup, StopRule, TrajectoryFrame};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Radius of the incident circle in grain diameters (paper: 3 d).
pub const INCIDENT_CIRCLE_D: f64 = 3.0;

/// The shortcuts an impact takes against the reference integration (every grain at a
/// fixed fine step to the time cap): which grains are integrated, how the step adapts,
/// when the impact may end. Serialized in run directories, logs and states; the logs
/// name it `acceleration`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shortcuts {
    /// Sleeping grains (not integrated until a contact wakes them).
    pub active_set: bool,
    /// A grain sleeps when its speed stays below this (m/s) at every check for
    /// `sleep_window` seconds and its mean acceleration over that window stays below
    /// `sleep_accel`; an active grain faster than this wakes the sleepers it touches.
    pub sleep_speed: f64,
    /// Largest mean acceleration over the window (m/s^2): |v(t) - v(t - window)| /
    /// window. A mean, not the instantaneous value: a grain resting in a packing
    /// rings at its contacts' frequency (~1.4e4 rad/s at the static overlap), so its
    /// instantaneous acceleration is far above g for speeds of 1 mm/s, while a grain in
    /// flight (mean g) or being pushed keeps a large mean.
    pub sleep_accel: f64,
    /// Length of the quiet window (s): longer than a contact's ringing period (0.45 ms).
    pub sleep_window: f64,
    /// Time step following the fastest live contact (else the fixed `dt` of Params).
    pub adaptive_dt: bool,
    /// Steps per contact of the fastest possible approach when adaptive.
    pub steps_per_contact: f64,
    /// Largest adaptive step (s).
    pub dt_max: f64,
    /// Stop early by the stop rule (else run to the time cap).
    pub early_stop: bool,
    /// Grains farther than this (m) (horizontally) from the collision point are held
    /// fixed for the whole impact, as a wall would be (domain truncation); None keeps
    /// the whole bed live.
    pub freeze_radius: Option<f64>,
}

impl Shortcuts {
    /// The default accelerated setting.
    pub fn default_mode() -> Shortcuts {
        Shortcuts {
            active_set: true,
            sleep_speed: 0.02,
            sleep_accel: 5.0,
            sleep_window: 1e-3,
            adaptive_dt: true,
            // 40, not the 50 of sessions 1-5: on the 9.4k ensemble (30 pairs per angle)
            // every difference stays inside two reference standard errors and the paired
            // differences to 50 are within noise, for 1.25x less work; the hard cases
            // close their energy budgets to 6.6e-4 (FCC 90 deg) and 5.1e-4 (RP 10 deg)
            // of E_I against the 1e-3 required (35 reached 9.8e-4: too close).
            steps_per_contact: 40.0,
            dt_max: 2e-6,
            early_stop: true,
            freeze_radius: None,
        }
    }
    /// The reference: every grain integrated, fixed step t_c/100 of a 40 m/s
    /// grain-grain contact, run to the time cap.
    pub fn reference() -> Shortcuts {
        Shortcuts {
            active_set: false,
            sleep_speed: 0.0,
            sleep_accel: 0.0,
            sleep_window: 0.0,
            adaptive_dt: false,
            steps_per_contact: 100.0,
            dt_max: 0.0,
            early_stop: false,
            freeze_radius: None,
        }
    }
}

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
    /// The impact may end once the kinetic energy of the moving grains is below this
    /// fraction of E_I (and no grain can still reach z_th).
    pub ke_stop_fraction: f64,
    /// Check the stop rule and the active set this often (s).
    pub check_interval: f64,
    pub acceleration: Shortcuts,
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
            acceleration: Shortcuts::default_mode(),
        }
    }
}

/// The paper's launch (Sect. 2.4) on a bed: collision point uniform in the incident
/// circle, z_b, t_c and the start position by the paper's formulas; z_th from
/// [`ejection_threshold`].
pub fn launch(bed: &Bed, opts: &ImpactOptions, incident_grain: u32) -> ImpactSetup {
    let p = &bed.params;
    let (r, d, g) = (p.radius, p.diameter(), p.gravity);
    let centre = 0.5 * p.box_side;
    let radius = INCIDENT_CIRCLE_D * d;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    // Uniform in the disc: radius sqrt(u) R, angle uniform.
    let (u, phi): (f64, f64) = (rng.gen(), rng.gen_range(0.0..std::f64::consts::TAU));
    let (xc, yc) = (
        centre + radius * u.sqrt() * phi.cos(),
        centre + radius * u.sqrt() * phi.sin(),
    );
    // z_b: the top of the highest grain inside the incident circle (box centre).
    let z_b = bed
        .positions
        .iter()
        .filter(|q| (q.x - centre).hypot(q.y - centre) <= radius)
        .map(|q| q.z + r)
        .fold(f64::NEG_INFINITY, f64::max);
    let (surface, z_th) = ejection_threshold(bed, xc, yc);
    let th = opts.angle_deg.to_radians();
    let (v, s, c) = (opts.speed, th.sin(), th.cos());
    // t_c: flight time over which gravity drops the grain 2r (paper, Sect. 2.4).
    let t_c = (-v * s + (v * v * s * s + 4.0 * g * r).sqrt()) / g;
    ImpactSetup {
        bed: opts.bed_name.clone(),
        speed: v,
        angle_deg: opts.angle_deg,
        impact_index: opts.impact_index,
        seed: opts.seed,
        collision_point: [xc, yc],
        z_b,
        z_th,
        surface,
        capture_height: surface + opts.capture_height_above_surface,
        t_c,
        start_position: [xc - t_c * v * c, yc, z_b + 2.0 * r],
        start_velocity: [v * c, 0.0, -v * s],
        incident_grain,
    }
}

/// Refuses an impact whose start position can fall outside the box: the horizontal
/// run-up t_c V_I cos(theta_I) plus the incident circle must fit in half the box.
pub fn check_launch_fits(p: &Params, speed: f64, angle_deg: f64) -> Result<(), String> {
    let th = angle_deg.to_radians();
    let (v, s) = (speed, th.sin());
    let t_c = (-v * s + (v * v * s * s + 4.0 * p.gravity * p.radius).sqrt()) / p.gravity;
    let reach = t_c * v * th.cos() + INCIDENT_CIRCLE_D * p.diameter();
    let room = 0.5 * p.box_side - p.radius;
    if reach > room {
        Err(format!(
            "V_I = {speed} m/s at theta_I = {angle_deg} deg starts up to {:.1} cm from the box centre, \
             outside a {:.1} cm box (room {:.1} cm): use a larger box or a steeper angle",
            reach * 100.0,
            p.box_side * 100.0,
            room * 100.0
        ))
    } else {
        Ok(())
    }
}

/// The ejection threshold at collision point (x_c, y_c): z_th = s + 2r, where s is the
/// mean surface height around the contact point, [`surface_height`] over the columns
/// whose centres lie within the incident-circle radius (3 d) of (x_c, y_c).
/// Returns (s, z_th).
pub fn ejection_threshold(bed: &Bed, xc: f64, yc: f64) -> (f64, f64) {
    let p = &bed.params;
    let radius = INCIDENT_CIRCLE_D * p.diameter();
    let s = surface_height(&bed.positions, p.radius, p.box_side, |x, y| {
        (x - xc).hypot(y - yc) <= radius
    });
    (s, s + 2.0 * p.radius)
}

/// Upward crossing of height h inside a step, from the state (x, v, a) at the start of
/// the step: the exact time for constant acceleration (free flight is exact).
fn crossing(x0: DVec3, v0: DVec3, a0: DVec3, dt: f64, h: f64) -> (f64, DVec3, DVec3) {
    // Solve x0.z + v0.z t + a0.z t^2 / 2 = h for the first root in [0, dt].
    let (c, b, a) = (x0.z - h, v0.z, 0.5 * a0.z);
    let t = if a.abs() < 1e-300 {
        -c / b
    } else {
        let disc = (b * b - 4.0 * a * c).max(0.0);
        // The numerically stable root nearer zero.
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        let (r1, r2) = (q / a, c / q);
        let ok = |t: f64| t.is_finite() && t >= -1e-12 * dt && t <= dt * (1.0 + 1e-9);
        match (ok(r1), ok(r2)) {
            (true, true) => r1.min(r2),
            (true, false) => r1,
            (false, true) => r2,
            _ => -c / b,
        }
    }
    .clamp(0.0, dt);
    (t, x0 + v0 * t + 0.5 * a0 * t * t, v0 + a0 * t)
}

/// How far below z_th (in radii) the detector keeps a grain's previous state. A grain
/// deeper than that cannot reach z_th within a step (a step moves a grain by
/// |v| dt, below 0.02 r at 40 m/s and the largest adaptive step), so the detector reads and
/// writes the state of the few grains near the threshold, not of the whole active set.
const DETECTOR_BAND_RADII: f64 = 2.0;

/// Per-grain state the observers keep between steps, indexed by grain id.
struct Observers {
    /// State at the end of step `prev_step[id]` (kept only while the grain is within
    /// the detector's band below z_th, or above it).
    prev_pos: Vec<DVec3>,
    prev_vel: Vec<DVec3>,
    prev_acc: Vec<DVec3>,
    prev_step: Vec<u64>,
    ejected: Vec<bool>,
    captured: Vec<bool>,
    /// Checks in a row a grain has been slower than the sleep speed.
    quiet_checks: Vec<u32>,
    /// Its velocity at the first of them (for the window's mean acceleration).
    quiet_since: Vec<DVec3>,
}

/// The checks of a hard case (issue: energy budget, overlaps, tunnelling), taken at
/// every stop-rule check when [`ImpactRun::enable_audit`] is on.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Audit {
    /// Largest |E(t) - E(0)| / E_I seen, E = kinetic + potential + elastic + dissipated
    /// work + energy removed (sleeping and departed grains).
    pub energy_error_max: f64,
    /// Largest grain-grain or grain-wall overlap seen, over r.
    pub max_overlap_over_r: f64,
    /// Grains found below the floor or outside a side wall below its top.
    pub tunnelled: u32,
    pub checks: u64,
    /// E(0) (J).
    #[serde(rename = "energy_start_j")]
    e0: f64,
}

/// Kind of the state file an impact in progress is saved to.
pub const IMPACT_STATE: crate::store::StateKind = crate::store::StateKind {
    name: "impact",
    magic: *b"\x89SPLIMP\n",
    // 4: the world carries the live bound its force pass took.
    version: 4,
};

/// One impact in progress: [`ImpactRun::advance`] takes one step; [`ImpactRun::save`]
/// captures everything (world, detector, frames so far) so that
/// [`ImpactRun::resume`] continues bit for bit, however often it is interrupted.
pub struct ImpactRun<'b> {
    bed: &'b Bed,
    opts: ImpactOptions,
    setup: ImpactSetup,
    world: World,
    frozen_out: Vec<bool>,
    obs: Observers,
    impact_time: Option<f64>,
    rebound: Option<Crossing>,
    ejections: Vec<Crossing>,
    frames: Vec<TrajectoryFrame>,
    next_sample: f64,
    next_check: f64,
    grains_left: u32,
    active_sum: f64,
    steps: u64,
    /// Wall seconds spent in earlier sessions of this impact (before a resume).
    wall_before: f64,
    /// The world's list-build counter when this process took the impact up.
    list_builds_before: u64,
    started: Instant,
    debug: bool,
    audit: Option<Audit>,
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

/// Grains held fixed for the whole impact: those beyond the freeze radius.
fn frozen_out(bed: &Bed, acc: &Shortcuts, collision_point: [f64; 2]) -> Vec<bool> {
    let n_bed = bed.positions.len();
    match acc.freeze_radius {
        Some(rf) => {
            let [xc, yc] = collision_point;
            (0..=n_bed)
                .map(|i| i < n_bed && (bed.positions[i].x - xc).hypot(bed.positions[i].y - yc) > rf)
                .collect()
        }
        None => vec![false; n_bed + 1],
    }
}

impl<'b> ImpactRun<'b> {
    /// The impact at its start: bed at rest, incident grain at its start position.
    pub fn new(bed: &'b Bed, opts: &ImpactOptions) -> ImpactRun<'b> {
        let started = Instant::now();
        let acc_opts = &opts.acceleration;
        let n_bed = bed.positions.len();
        let incident = n_bed;
        let setup = launch(bed, opts, incident as u32);
        let params = Self::params(bed, acc_opts);
        let mut world = World::new(params, bed.positions.clone(), bed.velocities.clone())
            .expect("bed parameters are valid");
        if acc_opts.active_set {
            // A settled bed starts asleep; contacts wake what the splash reaches.
            let all: Vec<(usize, Status)> = (0..n_bed).map(|i| (i, Status::Asleep)).collect();
            world.set_statuses(&all);
        }
        world.add_grain(
            DVec3::from(setup.start_position),
            DVec3::from(setup.start_velocity),
        );
        let frozen_out = frozen_out(bed, acc_opts, setup.collision_point);
        if acc_opts.freeze_radius.is_some() && !acc_opts.active_set {
            let out: Vec<(usize, Status)> = (0..n_bed)
                .filter(|&i| frozen_out[i])
                .map(|i| (i, Status::Asleep))
                .collect();
            world.set_statuses(&out);
        }
        if acc_opts.adaptive_dt {
            // The adaptive step reads the live bound every step: the force pass takes it.
            world.track_live_bound(true);
        }
        let g = world.params().gravity;
        let n = world.len();
        let mut obs = Observers {
            prev_pos: world.positions(),
            prev_vel: world.velocities(),
            prev_acc: vec![DVec3::new(0.0, 0.0, -g); n],
            prev_step: vec![0; n],
            ejected: vec![false; n],
            captured: vec![false; n],
            quiet_checks: vec![0; n],
            quiet_since: vec![DVec3::ZERO; n],
        };
        obs.captured[incident] = true;
        let list_builds_before = world.counters().list_builds;
        ImpactRun {
            bed,
            opts: opts.clone(),
            setup,
            world,
            frozen_out,
            obs,
            impact_time: None,
            rebound: None,
            ejections: Vec::new(),
            frames: Vec::new(),
            next_sample: 0.0,
            next_check: opts.check_interval,
            grains_left: 0,
            active_sum: 0.0,
            steps: 0,
            wall_before: 0.0,
            list_builds_before,
            started,
            debug: std::env::var_os("SPLASH_DEBUG").is_some(),
            audit: None,
        }
    }

    /// Tracks the energy budget, the largest overlap and tunnelling from now on
    /// (costs an energy sum per check). Call before the first step.
    pub fn enable_audit(&mut self) {
        self.world.track_energy(true);
        self.audit = Some(Audit {
            e0: self.world.energy().total(),
            ..Audit::default()
        });
    }

    /// The audit so far, when enabled.
    pub fn audit(&self) -> Option<&Audit> {
        self.audit.as_ref()
    }

    /// The world's parameters for this mode: the bed's, with the reference step when
    /// the step is fixed.
    fn params(bed: &Bed, acc: &Shortcuts) -> Params {
        let p = &bed.params;
        let reference_dt = p.grain_grain().hertz_contact_time(40.0) / 100.0;
        Params {
            dt: if acc.adaptive_dt { p.dt } else { reference_dt },
            ..p.clone()
        }
    }

    /// Simulated time so far (s).
    pub fn time(&self) -> f64 {
        self.world.time()
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Takes one step and runs the observers; `Some(rule)` when the impact is over.
    pub fn advance(&mut self) -> Option<StopRule> {
        let acc_opts = &self.opts.acceleration;
        let incident = self.bed.positions.len();
        let world = &mut self.world;
        let obs = &mut self.obs;
        let (g, m) = (world.params().gravity, world.params().mass);
        let e_i = 0.5 * m * self.opts.speed * self.opts.speed;
        if world.time() >= self.next_sample - 1e-15 {
            self.frames.push(frame(world, &obs.captured));
            self.next_sample += self.opts.sample_interval;
        }
        if acc_opts.adaptive_dt {
            let v = world.live_approach_speed_bound().max(1e-3);
            let dt = (world.grain_grain_law().hertz_contact_time(v) / acc_opts.steps_per_contact)
                .min(acc_opts.dt_max);
            world.set_dt(dt);
        }
        let dt = world.params().dt;
        world.step();
        self.steps += 1;
        self.active_sum += world.active_len() as f64;
        let now = world.time();
        let t0 = now - dt;
        let z_th = self.setup.z_th;
        let capture_height = self.setup.capture_height;
        let gravity_only = DVec3::new(0.0, 0.0, -g);
        let (impact_time, rebound, ejections) = (
            &mut self.impact_time,
            &mut self.rebound,
            &mut self.ejections,
        );
        // Detector: first contact, rebound, ejections; capture for the log.
        let step = self.steps;
        let z_band = z_th - DETECTOR_BAND_RADII * world.params().radius;
        world.for_each_active(|id, x, v, a| {
            if x.z > capture_height {
                obs.captured[id] = true;
            }
            if x.z < z_band && id != incident {
                return;
            }
            let (x0, v0, a0) = if obs.prev_step[id] + 1 == step {
                (obs.prev_pos[id], obs.prev_vel[id], obs.prev_acc[id])
            } else {
                // Rose more than the band in one step (see DETECTOR_BAND_RADII): undo
                // the step's drift; the start's acceleration is taken as the end's.
                let v_half = v - 0.5 * dt * a;
                (x - dt * v_half, v_half - 0.5 * dt * a, a)
            };
            obs.prev_pos[id] = x;
            obs.prev_vel[id] = v;
            obs.prev_acc[id] = a;
            obs.prev_step[id] = step;
            if id == incident {
                if impact_time.is_none() && (a - gravity_only).length() > 1e-9 {
                    *impact_time = Some(now);
                }
                if impact_time.is_some() && rebound.is_none() && x0.z < z_th && x.z >= z_th {
                    let (t, xc, vc) = crossing(x0, v0, a0, dt, z_th);
                    *rebound = Some(cross(id, t0 + t, xc, vc));
                }
            } else if !obs.ejected[id] && x0.z < z_th && x.z >= z_th {
                obs.ejected[id] = true;
                let (t, xc, vc) = crossing(x0, v0, a0, dt, z_th);
                ejections.push(cross(id, t0 + t, xc, vc));
            }
        });
        if acc_opts.active_set {
            wake_sleepers(world, obs, acc_opts, &self.frozen_out, step);
        }
        if world.time() < self.next_check {
            return None;
        }
        self.next_check += self.opts.check_interval;
        // Grains out over a wall's top leave the scene.
        let side = world.params().box_side;
        let mut changes = Vec::new();
        let mut ke = 0.0;
        let mut can_reach = false;
        let hit = self.impact_time.is_some();
        let check_interval = self.opts.check_interval;
        let wall_top = world.params().wall_height;
        let mut tunnelled = 0u32;
        world.for_each_active(|id, x, v, _| {
            if x.z < 0.0 {
                tunnelled += 1;
            }
            if x.x < 0.0 || x.x > side || x.y < 0.0 || x.y > side {
                // Out over a wall's top is leaving; out below it is tunnelling.
                if x.z < wall_top {
                    tunnelled += 1;
                }
                changes.push((id, Status::Gone));
                return;
            }
            ke += 0.5 * m * v.length_squared();
            if x.z + v.z.max(0.0).powi(2) / (2.0 * g) >= z_th {
                can_reach = true;
            }
            // The incident grain may sleep only after it has hit.
            if acc_opts.active_set && (id != incident || hit) {
                let q = &mut obs.quiet_checks[id];
                if v.length() >= acc_opts.sleep_speed {
                    *q = 0;
                } else if *q == 0 {
                    *q = 1;
                    obs.quiet_since[id] = v;
                } else {
                    *q += 1;
                    let span = (*q - 1) as f64 * check_interval;
                    if span >= acc_opts.sleep_window {
                        if (v - obs.quiet_since[id]).length() < acc_opts.sleep_accel * span {
                            changes.push((id, Status::Asleep));
                        } else {
                            // Slow but accelerating: start a new window here.
                            *q = 1;
                            obs.quiet_since[id] = v;
                        }
                    }
                }
            }
        });
        if let Some(a) = self.audit.as_mut() {
            let r = world.params().radius;
            let e = world.energy().total();
            a.energy_error_max = a.energy_error_max.max((e - a.e0).abs() / e_i);
            let worst = world
                .contacts()
                .iter()
                .map(|c| c.overlap)
                .fold(0.0, f64::max);
            a.max_overlap_over_r = a.max_overlap_over_r.max(worst / r);
            a.tunnelled += tunnelled;
            a.checks += 1;
        }
        self.grains_left += changes.iter().filter(|c| c.1 == Status::Gone).count() as u32;
        for &(id, st) in &changes {
            if st == Status::Asleep {
                obs.quiet_checks[id] = 0;
            }
        }
        world.set_statuses(&changes);
        if self.debug {
            eprintln!(
                "t {:.4} active {} ke/E_I {:.2e} can_reach {} dt {:.2e}",
                world.time(),
                world.active_len(),
                ke / e_i,
                can_reach,
                world.params().dt
            );
        }
        if acc_opts.early_stop && hit && !can_reach && ke < self.opts.ke_stop_fraction * e_i {
            return Some(StopRule::Settled);
        }
        if world.time() >= self.opts.max_time {
            return Some(StopRule::TimeCap);
        }
        None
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
    pub fn finish(
        mut self,
        stop_rule: StopRule,
    ) -> (ImpactRecord, Vec<TrajectoryFrame>, ImpactCost) {
        self.frames.push(frame(&self.world, &self.obs.captured));
        let record = ImpactRecord {
            setup: self.setup,
            impact_time: self.impact_time,
            rebound: self.rebound,
            ejections: self.ejections,
            stop_rule,
            end_time: self.world.time(),
            steps: self.steps,
            mean_active_grains: self.active_sum / self.steps.max(1) as f64,
            grains_left: self.grains_left,
        };
        let cost = ImpactCost {
            wall_seconds: self.wall_before + self.started.elapsed().as_secs_f64(),
            list_builds: self.world.counters().list_builds - self.list_builds_before,
        };
        (record, self.frames, cost)
    }

    /// Everything needed to continue this impact exactly (see [`ImpactRun::resume`]):
    /// the payload of an [`IMPACT_STATE`] file.
    pub fn save(&self) -> Vec<u8> {
        let mut e = crate::store::Encoder::default();
        e.str(&serde_json::to_string(&self.opts).expect("options serialize"));
        self.world.snapshot().encode(&mut e);
        let o = &self.obs;
        for v in [&o.prev_pos, &o.prev_vel, &o.prev_acc] {
            e.vec3s(v);
        }
        e.len(o.prev_step.len());
        for &k in &o.prev_step {
            e.u64(k);
        }
        e.bools(&o.ejected);
        e.bools(&o.captured);
        e.u32s(&o.quiet_checks);
        e.vec3s(&o.quiet_since);
        e.opt_f64(self.impact_time);
        e.bool(self.rebound.is_some());
        if let Some(c) = &self.rebound {
            encode_crossing(&mut e, c);
        }
        e.len(self.ejections.len());
        for c in &self.ejections {
            encode_crossing(&mut e, c);
        }
        e.len(self.frames.len());
        for f in &self.frames {
            e.f64(f.time);
            e.u32s(&f.grains);
            for q in [&f.positions, &f.velocities] {
                e.len(q.len());
                for p in q.iter() {
                    e.vec3(DVec3::from(*p));
                }
            }
        }
        e.f64(self.next_sample);
        e.f64(self.next_check);
        e.u32(self.grains_left);
        e.f64(self.active_sum);
        e.u64(self.steps);
        e.f64(self.wall_before + self.started.elapsed().as_secs_f64());
        e.bool(self.audit.is_some());
        let a = self.audit.clone().unwrap_or_default();
        for v in [a.energy_error_max, a.max_overlap_over_r, a.e0] {
            e.f64(v);
        }
        e.u32(a.tunnelled);
        e.u64(a.checks);
        e.buf
    }

    /// The impact index a saved state belongs to (to tell a spent state from the
    /// next impact's).
    pub fn saved_impact_index(payload: &[u8]) -> Result<u32, String> {
        let opts = crate::store::Decoder::new(payload).str()?;
        let v: serde_json::Value =
            serde_json::from_str(&opts).map_err(|e| format!("saved options: {e}"))?;
        v.get("impact_index")
            .and_then(|i| i.as_u64())
            .and_then(|i| u32::try_from(i).ok())
            .ok_or_else(|| "saved options carry no impact_index".to_string())
    }

    /// Continues an impact saved by [`ImpactRun::save`] on the same bed with the same
    /// options; a state of other options or a damaged payload is an error.
    pub fn resume(
        bed: &'b Bed,
        opts: &ImpactOptions,
        payload: &[u8],
    ) -> Result<ImpactRun<'b>, String> {
        let started = Instant::now();
        let mut d = crate::store::Decoder::new(payload);
        let saved_opts = d.str()?;
        let ours = serde_json::to_string(opts).expect("options serialize");
        if saved_opts != ours {
            return Err(format!(
                "the saved impact has other options ({saved_opts}), this one has {ours}"
            ));
        }
        let snap = crate::world::WorldSnapshot::decode(&mut d)?;
        let expect = Self::params(bed, &opts.acceleration);
        let p = &snap.params;
        if (Params {
            dt: expect.dt,
            ..p.clone()
        }) != expect
        {
            return Err("the saved impact's world has other parameters than its bed".into());
        }
        let world = World::restore(snap)?;
        let n = bed.positions.len() + 1;
        if world.len() != n {
            return Err(format!(
                "the saved impact has {} grains, bed and incident grain {n}",
                world.len()
            ));
        }
        let obs = Observers {
            prev_pos: d.vec3s()?,
            prev_vel: d.vec3s()?,
            prev_acc: d.vec3s()?,
            prev_step: {
                let k = d.len(8)?;
                (0..k).map(|_| d.u64()).collect::<Result<_, _>>()?
            },
            ejected: d.bools()?,
            captured: d.bools()?,
            quiet_checks: d.u32s()?,
            quiet_since: d.vec3s()?,
        };
        let lens = [
            obs.prev_pos.len(),
            obs.prev_vel.len(),
            obs.prev_acc.len(),
            obs.prev_step.len(),
            obs.ejected.len(),
            obs.captured.len(),
            obs.quiet_checks.len(),
            obs.quiet_since.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(format!("observer arrays of lengths {lens:?}, expected {n}"));
        }
        let impact_time = d.opt_f64()?;
        let rebound = if d.bool()? {
            Some(decode_crossing(&mut d)?)
        } else {
            None
        };
        let ne = d.len(8)?;
        let ejections = (0..ne)
            .map(|_| decode_crossing(&mut d))
            .collect::<Result<Vec<_>, _>>()?;
        let nf = d.len(8)?;
        let mut frames = Vec::with_capacity(nf);
        for _ in 0..nf {
            let time = d.f64()?;
            let grains = d.u32s()?;
            let mut q = [Vec::new(), Vec::new()];
            for v in q.iter_mut() {
                let k = d.len(24)?;
                *v = (0..k)
                    .map(|_| d.vec3().map(|x| x.to_array()))
                    .collect::<Result<_, _>>()?;
            }
            let [positions, velocities] = q;
            if positions.len() != grains.len() || velocities.len() != grains.len() {
                return Err("a saved frame's arrays differ in length".into());
            }
            frames.push(TrajectoryFrame {
                time,
                grains,
                positions,
                velocities,
            });
        }
        let run = ImpactRun {
            bed,
            opts: opts.clone(),
            setup: launch(bed, opts, (n - 1) as u32),
            frozen_out: frozen_out(
                bed,
                &opts.acceleration,
                launch(bed, opts, (n - 1) as u32).collision_point,
            ),
            world,
            obs,
            impact_time,
            rebound,
            ejections,
            frames,
            next_sample: d.f64()?,
            next_check: d.f64()?,
            grains_left: d.u32()?,
            active_sum: d.f64()?,
            steps: d.u64()?,
            wall_before: d.f64()?,
            list_builds_before: 0,
            started,
            debug: std::env::var_os("SPLASH_DEBUG").is_some(),
            audit: None,
        };
        let mut run = run;
        let audited = d.bool()?;
        let a = Audit {
            energy_error_max: d.f64()?,
            max_overlap_over_r: d.f64()?,
            e0: d.f64()?,
            tunnelled: d.u32()?,
            checks: d.u64()?,
        };
        run.audit = audited.then_some(a);
        run.list_builds_before = run.world.counters().list_builds;
        d.finish()?;
        Ok(run)
    }
}

fn encode_crossing(e: &mut crate::store::Encoder, c: &Crossing) {
    e.u32(c.grain);
    e.f64(c.time);
    e.vec3(DVec3::from(c.position));
    e.vec3(DVec3::from(c.velocity));
}

fn decode_crossing(d: &mut crate::store::Decoder) -> Result<Crossing, String> {
    Ok(Crossing {
        grain: d.u32()?,
        time: d.f64()?,
        position: d.vec3()?.to_array(),
        velocity: d.vec3()?.to_array(),
    })
}

fn cross(id: usize, time: f64, x: DVec3, v: DVec3) -> Crossing {
    Crossing {
        grain: id as u32,
        time,
        position: x.to_array(),
        velocity: v.to_array(),
    }
}

/// The logged grains' states now.
fn frame(world: &World, captured: &[bool]) -> TrajectoryFrame {
    let mut f = TrajectoryFrame {
        time: world.time(),
        ..Default::default()
    };
    for (id, &c) in captured.iter().enumerate() {
        if c && world.status(id) != Status::Gone {
            f.grains.push(id as u32);
            f.positions.push(world.position(id).to_array());
            f.velocities.push(world.velocity(id).to_array());
        }
    }
    f
}

/// Wakes every sleeper that an active grain moving faster than the sleep speed touches
/// or could touch by the next step (gap below two steps' travel). Slow grains resting
/// on sleepers leave them asleep, as a slow contact with a fixed obstacle.
fn wake_sleepers(
    world: &mut World,
    obs: &mut Observers,
    acc: &Shortcuts,
    frozen_out: &[bool],
    step: u64,
) {
    let dt = world.params().dt;
    let mut wake = Vec::new();
    world.for_each_sleeping_neighbour(acc.sleep_speed, |s, gap, v| {
        if gap < 2.0 * v * dt && !frozen_out[s] {
            wake.push((s, Status::Active));
        }
    });
    if wake.is_empty() {
        return;
    }
    wake.sort_unstable_by_key(|w| w.0);
    wake.dedup_by_key(|w| w.0);
    world.set_statuses(&wake);
    for &(id, _) in &wake {
        obs.prev_pos[id] = world.position(id);
        obs.prev_vel[id] = DVec3::ZERO;
        obs.prev_acc[id] = world.acceleration(id);
        obs.prev_step[id] = step;
        obs.quiet_checks[id] = 0;
    }
}

/// Summary figures of one record (what `splash impact` prints).
#[derive(Clone, Debug, Serialize)]
pub struct ImpactSummary {
    pub e_r: Option<f64>,
    pub n_ejected: usize,
    pub theta_e_mean_deg: Option<f64>,
    /// Kinetic energy of the ejected grains at ejection (J) (exact sum).
    pub e_e: f64,
    /// E_b = E_I (1 - e_R^2) (J).
    pub e_b: Option<f64>,
    pub group_counts: [usize; 3],
    /// Share of the ejected kinetic energy (exact sums) in G1, G2, G3.
    pub group_energy_shares: [f64; 3],
    pub impact_time: Option<f64>,
    pub simulated_time: f64,
    pub steps: u64,
    pub wall_seconds: f64,
    pub list_builds: u64,
    pub mean_active_grains: f64,
    pub stop_rule: StopRule,
    pub grains_left: u32,
    pub z_th: f64,
}

/// Timing group (0, 1, 2 for G1, G2, G3) of each ejection: thirds of the ejection
/// period, from the impact to the last ejection (paper, Sect. 3).
pub fn timing_groups(record: &ImpactRecord) -> Vec<usize> {
    let t0 = record.impact_time.unwrap_or(0.0);
    let t1 = record.ejections.iter().map(|e| e.time).fold(t0, f64::max);
    let span = (t1 - t0).max(f64::MIN_POSITIVE);
    record
        .ejections
        .iter()
        .map(|e| (((e.time - t0) / span * 3.0).floor() as usize).min(2))
        .collect()
}

pub fn summarize(record: &ImpactRecord, cost: &ImpactCost, mass: f64) -> ImpactSummary {
    let v_i = record.setup.speed;
    let e_i = 0.5 * mass * v_i * v_i;
    let e_r = record
        .rebound
        .map(|r| DVec3::from(r.velocity).length() / v_i);
    let angle = |v: DVec3| (v.truncate().length() / v.length()).acos().to_degrees();
    let n = record.ejections.len();
    let theta = (n > 0).then(|| {
        record
            .ejections
            .iter()
            .map(|e| angle(DVec3::from(e.velocity)))
            .sum::<f64>()
            / n as f64
    });
    let groups = timing_groups(record);
    let mut counts = [0usize; 3];
    let mut energy = [0.0f64; 3];
    for (e, &gi) in record.ejections.iter().zip(&groups) {
        counts[gi] += 1;
        energy[gi] += 0.5 * mass * DVec3::from(e.velocity).length_squared();
    }
    let e_e: f64 = energy.iter().sum();
    ImpactSummary {
        e_r,
        n_ejected: n,
        theta_e_mean_deg: theta,
        e_e,
        e_b: e_r.map(|e| e_i * (1.0 - e * e)),
        group_counts: counts,
        group_energy_shares: energy.map(|x| if e_e > 0.0 { x / e_e } else { 0.0 }),
        impact_time: record.impact_time,
        simulated_time: record.end_time,
        steps: record.steps,
        wall_seconds: cost.wall_seconds,
        list_builds: cost.list_builds,
        mean_active_grains: record.mean_active_grains,
        stop_rule: record.stop_rule,
        grains_left: record.grains_left,
        z_th: record.setup.z_th,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_is_exact_in_free_flight() {
        let g = DVec3::new(0.0, 0.0, -10.0);
        let (x0, v0) = (DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 2.0));
        let dt = 1e-3;
        let h = 1.5e-3;
        let (t, x, v) = crossing(x0, v0, g, dt, h);
        // Analytic: 2t - 5t^2 = h.
        let exact = (2.0 - (4.0 - 20.0 * h).sqrt()) / 10.0;
        assert!((t - exact).abs() < 1e-15);
        assert!((x.z - h).abs() < 1e-15 && (v.z - (2.0 - 10.0 * exact)).abs() < 1e-14);
    }
}
