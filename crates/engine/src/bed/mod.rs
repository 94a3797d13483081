//! Beds: RP pour and FCC lattice builders, settling, surface height, bed files.

pub mod file;
pub mod lammps;
#[cfg(test)]
pub(crate) mod test_support;

use crate::model::friction::FrictionModel;
use crate::model::{ParamError, Params};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// How a bed was built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BedKind {
    /// Random packing: poured from random non-overlapping positions and settled.
    Rp,
    /// Close-packed (FCC) layers relaxed under gravity.
    Fcc,
    /// Read from another code's file (for example a LAMMPS data file).
    Imported,
}

/// A prepared bed: the model it was settled with and every grain's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Bed {
    pub kind: BedKind,
    /// The parameters the bed was settled with (box size, radius, mass, stiffness).
    pub params: Params,
    /// Seed of the random pour (0 for lattices and imports).
    pub seed: u64,
    pub positions: Vec<DVec3>,
    pub velocities: Vec<DVec3>,
    /// Free-form provenance: how it was built, how settling stopped.
    pub notes: String,
    /// The spins and tangential springs of a bed settled with the friction option
    /// (None: the paper's frictionless model), so that it is loaded as it was held.
    pub friction: Option<FrictionState>,
}

use crate::store::{CodecError, Decoder, Encoder, StateKind};
use crate::world::{FrictionState, World, WorldSnapshot};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;
use thiserror::Error;

/// How preparing a bed went: the settling criterion and the state it ended in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleReport {
    /// Stages run, with their stiffness, step, steps taken and why each stopped.
    pub stages: Vec<StageReport>,
    /// The kinetic-energy criterion the last stage stopped on: rms speed (m/s).
    pub rms_speed_stop: f64,
    /// Largest grain speed of the saved state (m/s).
    pub max_speed: f64,
    /// Rms grain speed of the saved state (m/s).
    pub rms_speed: f64,
    /// Largest speed after `hold_time` s of the real model with no preparation drag:
    /// how far the bed creeps once left alone.
    pub max_speed_after_hold: f64,
    pub hold_time: f64,
    pub simulated_time: f64,
    pub wall_seconds: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    pub k_n: f64,
    pub restitution: f64,
    pub dt: f64,
    pub drag: f64,
    pub steps: u64,
    /// "criterion" when the rms-speed criterion was met, "cap" at the step cap.
    pub stopped_by: String,
    pub rms_speed: f64,
}

/// A bed that settling failed to bring to rest by the last stage's step cap. It
/// carries the bed as it ended, so a caller may still save and inspect it.
#[derive(Clone, Debug)]
pub struct SettleError {
    pub stage: usize,
    pub rms_speed: f64,
    pub target: f64,
    pub unsettled: Box<Prepared>,
}

impl fmt::Display for SettleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "bed did not settle: stage {} ended at rms speed {:.3e} m/s, above the target {:.3e} m/s",
            self.stage, self.rms_speed, self.target
        )
    }
}

impl std::error::Error for SettleError {}

/// Why a saved preparation cannot be continued.
#[derive(Debug, Error)]
pub enum PrepError {
    #[error("the saved preparation is of another bed ({saved}), this one is {identity}")]
    OtherBed { saved: String, identity: String },
    #[error("the saved preparation is at stage {stage} with {reports} reports, the plan has {stages} stages")]
    Stage {
        stage: usize,
        reports: usize,
        stages: usize,
    },
    #[error(transparent)]
    Payload(#[from] CodecError),
    /// The saved world does not decode or restore.
    #[error("{0}")]
    World(String),
}

impl PrepError {
    fn world(e: impl fmt::Display) -> PrepError {
        PrepError::World(e.to_string())
    }
}

/// A bed and the report of its preparation.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub bed: Bed,
    pub report: SettleReport,
}

/// Drag rate (1/s) of the last settling stage.
const FINAL_DRAG: f64 = 300.0;

/// Default settling criterion: rms grain speed (m/s) under the final drag.
/// Measured floor of the creep under that drag: 5.3e-4 m/s on the 32,768-grain RP bed
/// after 0.5 s (400,000 steps), 5e-4 reached on 2,000 grains; the criterion sits
/// above the floor so settling ends on it.
pub const RMS_SPEED_STOP: f64 = 1e-3;

/// Options of the random-packed pour.
#[derive(Clone, Debug)]
pub struct PourOptions {
    pub grains: usize,
    /// The model to settle with (its `box_side` is the container's).
    pub params: Params,
    pub seed: u64,
    /// Packing fraction of the random non-overlapping start (random sequential
    /// addition jams near 0.38; 0.30 fills quickly).
    pub start_fraction: f64,
    /// Settled when the rms grain speed is below this (m/s).
    pub rms_speed_stop: f64,
    /// Seconds of undamped real-model motion after settling, to report the creep.
    pub hold_time: f64,
    /// The friction option to pour with (None: the paper's frictionless model).
    pub friction: Option<FrictionModel>,
}

impl Default for PourOptions {
    fn default() -> Self {
        PourOptions {
            grains: 32_768,
            params: Params::default(),
            seed: 1,
            start_fraction: 0.30,
            rms_speed_stop: RMS_SPEED_STOP,
            hold_time: 2e-3,
            friction: None,
        }
    }
}

/// Options of the FCC lattice bed.
#[derive(Clone, Debug)]
pub struct FccOptions {
    pub layers: usize,
    /// Quarter turns of the lattice about the vertical axis through the box centre,
    /// counter-clockwise seen from above (0 to 3; see [`turn_quarters`]).
    pub quarter_turns: u32,
    /// The model to settle with (its `box_side` is the container's).
    pub params: Params,
    pub rms_speed_stop: f64,
    pub hold_time: f64,
    /// The friction option to relax with (None: the paper's frictionless model).
    pub friction: Option<FrictionModel>,
}

impl Default for FccOptions {
    fn default() -> Self {
        FccOptions {
            layers: 24,
            quarter_turns: 0,
            params: Params::default(),
            rms_speed_stop: RMS_SPEED_STOP,
            hold_time: 2e-3,
            friction: None,
        }
    }
}

/// Random non-overlapping positions in the box at packing fraction `fraction`
/// (random sequential addition on a cell grid).
pub fn random_positions(n: usize, side: f64, r: f64, fraction: f64, seed: u64) -> Vec<DVec3> {
    let volume = n as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let height = volume / (fraction * side * side) + 2.0 * r;
    let d = 2.0 * r;
    let nc = (side / d).floor() as usize;
    let nz = (height / d).ceil() as usize + 1;
    let edge = side / nc as f64;
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); nc * nc * nz];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<DVec3> = Vec::with_capacity(n);
    let cell = |p: DVec3| {
        let cx = ((p.x / edge) as usize).min(nc - 1);
        let cy = ((p.y / edge) as usize).min(nc - 1);
        let cz = (((p.z - r) / edge) as usize).min(nz - 1);
        (cx, cy, cz)
    };
    while out.len() < n {
        let p = DVec3::new(
            rng.gen_range(r..side - r),
            rng.gen_range(r..side - r),
            rng.gen_range(r..height),
        );
        let (cx, cy, cz) = cell(p);
        let mut free = true;
        'search: for z in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
            for y in cy.saturating_sub(1)..=(cy + 1).min(nc - 1) {
                for x in cx.saturating_sub(1)..=(cx + 1).min(nc - 1) {
                    for &j in &cells[(z * nc + y) * nc + x] {
                        if (out[j as usize] - p).length_squared() < d * d {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if free {
            cells[(cz * nc + cy) * nc + cx].push(out.len() as u32);
            out.push(p);
        }
    }
    out
}

/// Steps between looks at the criterion (and at the preparation's checkpoint hook).
pub const SETTLE_CHECK_EVERY: u64 = 500;

/// One settling stage, from `done` steps already taken: run until the rms speed falls
/// below `stop` (checked every [`SETTLE_CHECK_EVERY`] steps, after at least
/// `min_steps`) or `max_steps` pass. `hook` is called at every check with the steps
/// taken; `None` when it asked to stop.
fn settle_stage(
    world: &mut World,
    stop: f64,
    min_steps: u64,
    max_steps: u64,
    done: u64,
    hook: &mut dyn FnMut(&World, u64) -> bool,
) -> Option<(u64, bool, f64)> {
    let n = world.len().max(1) as f64;
    let m = world.params().mass;
    let mut steps = done;
    loop {
        world.run(SETTLE_CHECK_EVERY);
        steps += SETTLE_CHECK_EVERY;
        let rms = (2.0 * world.kinetic_energy() / (m * n)).sqrt();
        if steps >= min_steps && rms < stop {
            return Some((steps, true, rms));
        }
        if steps >= max_steps {
            return Some((steps, false, rms));
        }
        if hook(world, steps) {
            return None;
        }
    }
}

/// Where a preparation stands: the stage running, the steps it has taken, and the
/// reports of the stages done.
#[derive(Clone, Debug, PartialEq)]
pub struct PrepPoint {
    pub stage: usize,
    pub steps_in_stage: u64,
    pub reports: Vec<StageReport>,
}

/// Kind of the state file a bed preparation in progress is saved to.
pub const BED_PREP_STATE: StateKind = StateKind {
    name: "bed preparation",
    magic: *b"\x89SPLPRP\n",
    // 3: the world carries the live bound its force pass took.
    version: 3,
};

/// How a preparation is checkpointed: the state to continue from, and a hook called
/// every [`SETTLE_CHECK_EVERY`] steps with a function producing the state payload;
/// the hook saves it when it likes and returns true to stop (after saving).
#[derive(Default)]
pub struct PrepControl<'a> {
    pub resume: Option<&'a [u8]>,
    pub hook: Option<PrepHook<'a>>,
}

/// Called with a function producing the state payload; returns true to stop.
pub type PrepHook<'a> = &'a mut dyn FnMut(&dyn Fn() -> Vec<u8>) -> bool;

/// A preparation that ended or stopped.
// One per bed preparation: the size of the variants does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum PrepOutcome {
    Done(Result<Prepared, SettleError>),
    /// The hook asked to stop; the state it saved continues the preparation.
    Stopped,
}

fn encode_prep(identity: &str, point: &PrepPoint, world: &World, wall: f64) -> Vec<u8> {
    let mut e = Encoder::default();
    e.str(identity);
    e.u64(point.stage as u64);
    e.u64(point.steps_in_stage);
    // Binary, not JSON: serde_json's float parsing may miss by one ulp.
    e.len(point.reports.len());
    for r in &point.reports {
        for v in [r.k_n, r.restitution, r.dt, r.drag, r.rms_speed] {
            e.f64(v);
        }
        e.u64(r.steps);
        e.str(&r.stopped_by);
    }
    e.f64(wall);
    world.snapshot().encode(&mut e);
    e.buf
}

fn decode_prep(identity: &str, payload: &[u8]) -> Result<(PrepPoint, World, f64), PrepError> {
    let mut d = Decoder::new(payload);
    let saved = d.str()?;
    if saved != identity {
        return Err(PrepError::OtherBed {
            saved,
            identity: identity.to_string(),
        });
    }
    let stage = d.u64()? as usize;
    let steps_in_stage = d.u64()?;
    let nr = d.len(48)?;
    let mut reports = Vec::with_capacity(nr);
    for _ in 0..nr {
        let [k_n, restitution, dt, drag, rms_speed] =
            [d.f64()?, d.f64()?, d.f64()?, d.f64()?, d.f64()?];
        reports.push(StageReport {
            k_n,
            restitution,
            dt,
            drag,
            rms_speed,
            steps: d.u64()?,
            stopped_by: d.str()?,
        });
    }
    let wall = d.f64()?;
    let snapshot = WorldSnapshot::decode(&mut d).map_err(PrepError::world)?;
    let world = World::restore(snapshot).map_err(PrepError::world)?;
    d.finish()?;
    Ok((
        PrepPoint {
            stage,
            steps_in_stage,
            reports,
        },
        world,
        wall,
    ))
}

/// The stage plan shared by both beds, run on `world` (already holding the grains
/// with the stiffness of the first stage) from `point`. Returns the stage reports, or
/// `None` when the hook stopped it.
fn run_stages(
    world: &mut World,
    plan: &[(f64, f64, f64, f64, f64, u64, u64)],
    mut point: PrepPoint,
    save: &mut dyn FnMut(&World, &PrepPoint) -> bool,
) -> Option<Vec<StageReport>> {
    for (i, &(k_n, e, dt, drag, stop, min_steps, max_steps)) in
        plan.iter().enumerate().skip(point.stage)
    {
        if point.steps_in_stage == 0 {
            let params = Params {
                k_n,
                restitution: e,
                dt,
                ..world.params().clone()
            };
            world
                .set_params(params)
                .expect("stage parameters are valid");
            world.set_drag(drag);
        }
        let done = point.steps_in_stage;
        let mut hook = |w: &World, steps: u64| {
            let here = PrepPoint {
                stage: i,
                steps_in_stage: steps,
                reports: point.reports.clone(),
            };
            save(w, &here)
        };
        let (steps, met, rms) = settle_stage(world, stop, min_steps, max_steps, done, &mut hook)?;
        if std::env::var_os("SPLASH_DEBUG").is_some() {
            eprintln!("stage {i}: k {k_n:.2e} dt {dt:.2e} steps {steps} met {met} rms {rms:.3e} vmax {:.3e} ke {:.3e}", world.max_speed(), world.kinetic_energy());
        }
        point.reports.push(StageReport {
            k_n,
            restitution: e,
            dt,
            drag,
            steps,
            stopped_by: if met { "criterion" } else { "cap" }.into(),
            rms_speed: rms,
        });
        point.stage = i + 1;
        point.steps_in_stage = 0;
    }
    Some(point.reports)
}

/// Refuses a saved point past a plan of `stages` stages or without a report of each
/// stage done.
fn check_point(point: &PrepPoint, stages: usize) -> Result<(), PrepError> {
    if point.stage > stages || point.reports.len() != point.stage {
        return Err(PrepError::Stage {
            stage: point.stage,
            reports: point.reports.len(),
            stages,
        });
    }
    Ok(())
}

/// Reads a state saved by [`pour_rp_with`] as it would resume it (the bed it is of,
/// the stage it stands at, the world), without running on.
pub fn check_pour_state(opts: &PourOptions, payload: &[u8]) -> Result<(), PrepError> {
    let plan = ramp_plan(&opts.params, opts.rms_speed_stop, true);
    let (point, _, _) = decode_prep(&format!("{opts:?}"), payload)?;
    check_point(&point, plan.len())
}

/// Runs `plan` on the world `fresh` builds, or on the saved one, with checkpoints.
fn run_prep(
    identity: &str,
    plan: &[(f64, f64, f64, f64, f64, u64, u64)],
    fresh: impl FnOnce() -> World,
    ctl: &mut PrepControl,
) -> Result<Option<(World, Vec<StageReport>, f64)>, PrepError> {
    let started = std::time::Instant::now();
    let (point, mut world, wall_before) = match ctl.resume {
        Some(payload) => decode_prep(identity, payload)?,
        None => (
            PrepPoint {
                stage: 0,
                steps_in_stage: 0,
                reports: Vec::new(),
            },
            fresh(),
            0.0,
        ),
    };
    check_point(&point, plan.len())?;
    let mut save = |w: &World, p: &PrepPoint| match ctl.hook.as_mut() {
        Some(hook) => {
            let wall = wall_before + started.elapsed().as_secs_f64();
            hook(&|| encode_prep(identity, p, w, wall))
        }
        None => false,
    };
    Ok(
        run_stages(&mut world, plan, point, &mut save).map(|reports| {
            (
                world,
                reports,
                wall_before + started.elapsed().as_secs_f64(),
            )
        }),
    )
}

/// Ok if the last stage stopped on its criterion; otherwise the error carrying the bed.
fn settled_or_error(prepared: Prepared) -> Result<Prepared, SettleError> {
    match prepared.report.stages.last() {
        Some(last) if last.stopped_by != "criterion" => Err(SettleError {
            stage: prepared.report.stages.len() - 1,
            rms_speed: last.rms_speed,
            target: prepared.report.rms_speed_stop,
            unsettled: Box::new(prepared),
        }),
        _ => Ok(prepared),
    }
}

/// The stiffness ramp: soft pour at k_n = 1e6 up to the real k_n in x10^{1/4} stages
/// (switching straight to 1e9 would release the stored elastic energy a thousandfold),
/// each stage's step following the contact time, dt ~ k_n^{-2/5}.
fn ramp_plan(real: &Params, rms_stop: f64, pour: bool) -> Vec<(f64, f64, f64, f64, f64, u64, u64)> {
    let mut plan = Vec::new();
    let k0 = 1.0e6_f64;
    let dt0 = 2.0e-5;
    if pour {
        // Pour: soft and lossy (e = 0.5), light drag (terminal speed g / 5 = 2 m/s).
        plan.push((k0, 0.5, dt0, 5.0, 1e-2, 20_000, 200_000));
    }
    let stages = ((real.k_n / k0).log10() * 4.0).round() as i32;
    for s in 1..=stages {
        let k = k0 * 10f64.powf(s as f64 / 4.0);
        let dt = (dt0 * (k / k0).powf(-0.4)).max(real.dt);
        // Each stage only has to absorb the elastic energy the stiffening releases;
        // the creep of a frictionless packing keeps rms speeds near 1 mm/s at this
        // drag, so the stage criterion sits above it.
        plan.push((
            k.min(real.k_n),
            real.restitution,
            dt,
            100.0,
            3e-3,
            2_000,
            20_000,
        ));
    }
    // Real model, strong drag, until the criterion. A frictionless packing creeps
    // (measured: rms speed ~1 mm/s persists for 0.2 s at drag 10-100 /s, 1.5e-4 m/s at
    // 300 /s, with energy conserved to 1e-13 undamped), so the drag is hard.
    let dt_final = (dt0 * (real.k_n / k0).powf(-0.4)).max(real.dt);
    plan.push((
        real.k_n,
        real.restitution,
        dt_final,
        FINAL_DRAG,
        rms_stop,
        2_000,
        400_000,
    ));
    plan
}

/// What a preparation makes of its settled world: the bed's identity, the real model
/// it is held with, and the criterion it settled on.
struct Recipe<'a> {
    kind: BedKind,
    seed: u64,
    real: &'a Params,
    rms_stop: f64,
    hold_time: f64,
    notes: String,
}

/// Runs `plan` (see [`run_prep`]) and finishes the bed by `recipe`.
fn prepare(
    identity: &str,
    plan: &[(f64, f64, f64, f64, f64, u64, u64)],
    fresh: impl FnOnce() -> World,
    ctl: &mut PrepControl,
    recipe: Recipe,
) -> Result<PrepOutcome, PrepError> {
    let Some((world, stages, wall)) = run_prep(identity, plan, fresh, ctl)? else {
        return Ok(PrepOutcome::Stopped);
    };
    Ok(PrepOutcome::Done(settled_or_error(finish(
        world, stages, wall, recipe,
    ))))
}

/// Finishes a prepared world: hold without drag to measure creep, build the report.
fn finish(
    mut world: World,
    stages: Vec<StageReport>,
    wall_before: f64,
    recipe: Recipe,
) -> Prepared {
    let Recipe {
        kind,
        seed,
        real,
        rms_stop,
        hold_time,
        notes,
    } = recipe;
    let started = std::time::Instant::now();
    world.set_params(real.clone()).expect("valid");
    world.set_drag(0.0);
    let n = world.len().max(1) as f64;
    let rms = (2.0 * world.kinetic_energy() / (real.mass * n)).sqrt();
    let max_speed = world.max_speed();
    let bed = Bed {
        kind,
        params: real.clone(),
        seed,
        positions: world.positions(),
        velocities: world.velocities(),
        notes,
        friction: world.friction_state(),
    };
    let t_settled = world.time();
    world.run((hold_time / real.dt) as u64);
    let report = SettleReport {
        stages,
        rms_speed_stop: rms_stop,
        max_speed,
        rms_speed: rms,
        max_speed_after_hold: world.max_speed(),
        hold_time,
        simulated_time: t_settled,
        wall_seconds: wall_before + started.elapsed().as_secs_f64(),
    };
    Prepared { bed, report }
}

/// RP bed: grains at random non-overlapping positions fall under gravity and settle
/// (paper, Sect. 2.3).
pub fn pour_rp(opts: &PourOptions) -> Result<Prepared, SettleError> {
    match pour_rp_with(opts, &mut PrepControl::default()) {
        Ok(PrepOutcome::Done(r)) => r,
        _ => unreachable!("an unhooked preparation neither stops nor resumes"),
    }
}

/// [`pour_rp`] with checkpoints: continues from `ctl.resume` and stops when its hook
/// says so. A saved state of other options is an error.
pub fn pour_rp_with(opts: &PourOptions, ctl: &mut PrepControl) -> Result<PrepOutcome, PrepError> {
    let real = opts.params.clone();
    let plan = ramp_plan(&real, opts.rms_speed_stop, true);
    let fresh = || {
        let pos = random_positions(
            opts.grains,
            real.box_side,
            real.radius,
            opts.start_fraction,
            opts.seed,
        );
        let first = Params {
            k_n: plan[0].0,
            restitution: plan[0].1,
            dt: plan[0].2,
            ..real.clone()
        };
        let n = pos.len();
        with_friction(World::new(first, pos, vec![DVec3::ZERO; n]), opts.friction)
    };
    let recipe = Recipe {
        kind: BedKind::Rp,
        seed: opts.seed,
        real: &real,
        rms_stop: opts.rms_speed_stop,
        hold_time: opts.hold_time,
        notes: format!(
            "RP pour of {} grains, seed {}, start fraction {}{}",
            opts.grains,
            opts.seed,
            opts.start_fraction,
            friction_note(opts.friction)
        ),
    };
    prepare(&format!("{opts:?}"), &plan, fresh, ctl, recipe)
}

/// The notes' mention of the friction option (nothing without it).
fn turn_note(quarter_turns: u32) -> String {
    match quarter_turns % 4 {
        0 => String::new(),
        q => format!(", turned {} deg about z", 90 * q),
    }
}

fn friction_note(friction: Option<FrictionModel>) -> String {
    friction.map_or(String::new(), |m| {
        format!(
            ", with friction {} (tangential stiffness ratio {}, damping ratio {})",
            m.friction, m.tangential_stiffness_ratio, m.tangential_damping_ratio
        )
    })
}

/// A preparation's fresh world, with the friction option when it prepares with one.
fn with_friction(world: Result<World, ParamError>, friction: Option<FrictionModel>) -> World {
    let mut world = world.expect("the job validated the bed's parameters");
    if friction.is_some() {
        world
            .set_friction(friction)
            .expect("the job validated the friction model");
    }
    world
}

/// Close-packed layers (ABC stacking, (111) planes horizontal) filling the box floor:
/// rows along x at spacing d, rows d sqrt(3)/2 apart, layers d sqrt(2/3) apart.
pub fn fcc_positions(layers: usize, side: f64, r: f64) -> Vec<DVec3> {
    let d = 2.0 * r;
    let row = d * 3f64.sqrt() / 2.0;
    // Rounding slack so a grain exactly touching the far wall is kept.
    let last = side - r + 1e-9 * d;
    let layer = d * (2.0f64 / 3.0).sqrt();
    let mut out = Vec::new();
    for l in 0..layers {
        // A, B, C layers shift by (d/2, row/3) each.
        let shift = (l % 3) as f64;
        let (sx, sy) = (shift * d / 2.0, shift * row / 3.0);
        let z = r + l as f64 * layer;
        let mut j = 0;
        loop {
            let y = r + sy + j as f64 * row;
            if y > last {
                break;
            }
            let x0 = r + (sx + if j % 2 == 1 { d / 2.0 } else { 0.0 }) % d;
            let mut i = 0;
            loop {
                let x = x0 + i as f64 * d;
                if x > last {
                    break;
                }
                out.push(DVec3::new(x, y, z));
                i += 1;
            }
            j += 1;
        }
    }
    out
}

/// `positions` turned `quarter_turns` times by 90 degrees about the vertical axis
/// through the centre of a square box of side `side`, counter-clockwise seen from above:
/// (x, y) -> (side - y, x) per turn. A quarter turn maps the box onto itself, so a
/// turned lattice is the same bed with its close-packed rows and its ABC stacking
/// shift (along +y unturned, [`fcc_positions`]) pointing another way.
pub fn turn_quarters(positions: &mut [DVec3], quarter_turns: u32, side: f64) {
    for p in positions.iter_mut() {
        for _ in 0..quarter_turns % 4 {
            *p = DVec3::new(side - p.y, p.x, p.z);
        }
    }
}

/// FCC bed: lattice positions relaxed under gravity with the real model (paper,
/// Sect. 2.3). The lattice starts at contact, so no stiffness ramp is needed.
pub fn build_fcc(opts: &FccOptions) -> Result<Prepared, SettleError> {
    match build_fcc_with(opts, &mut PrepControl::default()) {
        Ok(PrepOutcome::Done(r)) => r,
        _ => unreachable!("an unhooked preparation neither stops nor resumes"),
    }
}

/// [`build_fcc`] with checkpoints (see [`pour_rp_with`]).
pub fn build_fcc_with(opts: &FccOptions, ctl: &mut PrepControl) -> Result<PrepOutcome, PrepError> {
    let real = opts.params.clone();
    let dt = 1.0e-6_f64.max(real.dt);
    let plan = vec![(
        real.k_n,
        real.restitution,
        dt,
        FINAL_DRAG,
        opts.rms_speed_stop,
        2_000,
        400_000,
    )];
    let fresh = || {
        let mut pos = fcc_positions(opts.layers, real.box_side, real.radius);
        turn_quarters(&mut pos, opts.quarter_turns, real.box_side);
        let n = pos.len();
        let world = World::new(Params { dt, ..real.clone() }, pos, vec![DVec3::ZERO; n]);
        with_friction(world, opts.friction)
    };
    let recipe = Recipe {
        kind: BedKind::Fcc,
        seed: 0,
        real: &real,
        rms_stop: opts.rms_speed_stop,
        hold_time: opts.hold_time,
        notes: format!(
            "FCC, {} close-packed layers, ABC stacking{}{}",
            opts.layers,
            turn_note(opts.quarter_turns),
            friction_note(opts.friction)
        ),
    };
    prepare(&format!("{opts:?}"), &plan, fresh, ctl, recipe)
}

/// Mean surface height (m): the mean, over square columns of side d whose centres
/// satisfy `inside(x, y)`, of the top (z + r) of each column's highest grain; empty
/// columns are skipped. Columns are aligned on the box origin. This is the one
/// definition of "surface height" the project uses (impact threshold z_th included).
pub fn surface_height(
    positions: &[DVec3],
    r: f64,
    side: f64,
    inside: impl Fn(f64, f64) -> bool,
) -> f64 {
    let d = 2.0 * r;
    let nc = (side / d).ceil() as usize;
    let mut top = vec![f64::NEG_INFINITY; nc * nc];
    for p in positions {
        if p.x < 0.0 || p.y < 0.0 || p.x >= side || p.y >= side {
            continue;
        }
        let (cx, cy) = ((p.x / d) as usize, (p.y / d) as usize);
        let t = &mut top[cy * nc + cx];
        *t = t.max(p.z + r);
    }
    let (mut sum, mut count) = (0.0, 0usize);
    for cy in 0..nc {
        for cx in 0..nc {
            let (x, y) = ((cx as f64 + 0.5) * d, (cy as f64 + 0.5) * d);
            let t = top[cy * nc + cx];
            if inside(x, y) && t.is_finite() {
                sum += t;
                count += 1;
            }
        }
    }
    if count == 0 {
        0.0
    } else {
        sum / count as f64
    }
}

/// Figures of a bed for the `bed` command.
#[derive(Clone, Debug, Serialize)]
pub struct BedStats {
    pub grains: usize,
    /// Volume fraction in the interior: 2 d from the walls and floor, 2 d below the
    /// mean surface, by counting grain centres.
    pub volume_fraction: f64,
    /// Mean surface height over the floor, 2 d from the walls, in grain diameters.
    pub surface_height_d: f64,
    pub max_speed: f64,
}

impl Bed {
    pub fn stats(&self) -> BedStats {
        let p = &self.params;
        let (r, d, side) = (p.radius, p.diameter(), p.box_side);
        let margin = 2.0 * d;
        let surface = surface_height(&self.positions, r, side, |x, y| {
            x > margin && x < side - margin && y > margin && y < side - margin
        });
        // Beds shallower than 6 d: shrink the vertical margin so the region stays
        // positive (the figure is then rough: few centres, layered by the floor).
        let margin_z = if surface > 6.0 * d {
            margin
        } else {
            0.25 * surface
        };
        let (z0, z1) = (margin_z, surface - margin_z);
        let inside = |q: &DVec3| {
            q.x > margin
                && q.x < side - margin
                && q.y > margin
                && q.y < side - margin
                && q.z > z0
                && q.z < z1
        };
        let count = self.positions.iter().filter(|q| inside(q)).count();
        let region = (side - 2.0 * margin).powi(2) * (z1 - z0);
        let grain_volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        BedStats {
            grains: self.positions.len(),
            volume_fraction: if region > 0.0 {
                count as f64 * grain_volume / region
            } else {
                f64::NAN
            },
            surface_height_d: surface / d,
            max_speed: self
                .velocities
                .iter()
                .map(|v| v.length())
                .fold(0.0, f64::max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_positions_do_not_overlap() {
        let r = 0.005;
        let pos = random_positions(500, 0.06, r, 0.3, 3);
        for i in 0..pos.len() {
            for j in 0..i {
                assert!((pos[i] - pos[j]).length() >= 2.0 * r);
            }
        }
    }

    #[test]
    fn fcc_lattice_counts_and_spacing() {
        let pos = fcc_positions(3, 0.05, 0.005);
        // A: rows of 5,4,5,4,5; B (shifted d/2, row/3): 4,5,4,5,4; C: 5,4,5,4.
        assert_eq!(pos.len(), 23 + 22 + 18);
        assert!(pos
            .iter()
            .all(|p| p.x >= 0.005 && p.x <= 0.045 && p.y <= 0.045));
        let min = (0..pos.len())
            .flat_map(|i| (0..i).map(move |j| (i, j)))
            .map(|(i, j)| (pos[i] - pos[j]).length())
            .fold(f64::INFINITY, f64::min);
        // Touching: nearest neighbours at d up to rounding (1e-12 relative).
        assert!((min - 0.01).abs() < 1e-14, "{min}");
    }

    #[test]
    fn a_quarter_turn_keeps_the_lattice_in_the_box_and_turns_its_stacking_shift() {
        let (side, r) = (0.05, 0.005);
        let plain = fcc_positions(2, side, r);
        let mut turned = plain.clone();
        turn_quarters(&mut turned, 1, side);
        assert!(turned
            .iter()
            .all(|p| p.x >= r - 1e-15 && p.x <= side - r + 1e-9 && p.y >= r - 1e-15));
        // Layer B's first grain sits (d/2, row/3) from layer A's unturned (along +x, +y);
        // turned a quarter it is (-row/3, d/2) away: the shift's y part now points to -x.
        let first_of =
            |pos: &[DVec3], z: f64| *pos.iter().find(|p| (p.z - z).abs() < 1e-12).unwrap();
        let layer = 2.0 * r * (2.0f64 / 3.0).sqrt();
        let shift = |pos: &[DVec3]| first_of(pos, r + layer) - first_of(pos, r);
        let (d, row) = (2.0 * r, 2.0 * r * 3f64.sqrt() / 2.0);
        assert!((shift(&plain) - DVec3::new(d / 2.0, row / 3.0, layer)).length() < 1e-15);
        assert!((shift(&turned) - DVec3::new(-row / 3.0, d / 2.0, layer)).length() < 1e-15);
        // Four turns are the identity up to rounding (side - (side - x)).
        let mut round = plain.clone();
        turn_quarters(&mut round, 4, side);
        assert_eq!(round, plain, "4 % 4 = 0 turns");
    }

    #[test]
    fn small_rp_bed_settles_to_a_random_packing() {
        let prepared = pour_rp(&PourOptions {
            grains: 400,
            params: Params {
                box_side: 0.07,
                ..Params::default()
            },
            seed: 11,
            ..PourOptions::default()
        })
        .unwrap();
        let s = prepared.bed.stats();
        // A small box has strong wall ordering; the interior fraction of frictionless
        // random packings is 0.60-0.66.
        assert!(
            s.volume_fraction > 0.55 && s.volume_fraction < 0.70,
            "{s:?}"
        );
        assert!(prepared.report.rms_speed < RMS_SPEED_STOP);
    }

    /// A pour stopped at several of its checks (each time from the state the last
    /// stop saved) ends with exactly the bed of a pour that never stopped.
    #[test]
    fn a_stopped_and_resumed_pour_is_bit_identical() {
        let opts = PourOptions {
            grains: 200,
            params: Params {
                box_side: 0.06,
                ..Params::default()
            },
            seed: 3,
            ..PourOptions::default()
        };
        let want = pour_rp(&opts).unwrap();
        let total_checks: u64 = want
            .report
            .stages
            .iter()
            .map(|r| r.steps / SETTLE_CHECK_EVERY)
            .sum();
        // Stop at checks 1, then 3 more, then 7 more... across stage boundaries.
        let mut state: Option<Vec<u8>> = None;
        let (mut stops, mut gap) = (0, 1);
        let got = loop {
            let mut seen = 0;
            let mut saved = None;
            let mut hook = |save: &dyn Fn() -> Vec<u8>| {
                seen += 1;
                if seen == gap {
                    saved = Some(save());
                    return true;
                }
                false
            };
            let mut ctl = PrepControl {
                resume: state.as_deref(),
                hook: Some(&mut hook),
            };
            match pour_rp_with(&opts, &mut ctl).unwrap() {
                PrepOutcome::Done(r) => break r.unwrap(),
                PrepOutcome::Stopped => {
                    stops += 1;
                    gap = gap * 2 + 1;
                    state = saved;
                }
            }
        };
        assert!(
            stops >= 3 && total_checks > 20,
            "{stops} stops in {total_checks} checks"
        );
        let bits = test_support::bits;
        assert_eq!(bits(&got.bed.positions), bits(&want.bed.positions));
        assert_eq!(bits(&got.bed.velocities), bits(&want.bed.velocities));
        assert_eq!(got.report.stages, want.report.stages);
        // Another bed's state is refused.
        let other = PourOptions {
            seed: 4,
            ..opts.clone()
        };
        let mut ctl = PrepControl {
            resume: state.as_deref(),
            hook: None,
        };
        let err = pour_rp_with(&other, &mut ctl).unwrap_err();
        assert!(err.to_string().contains("another bed"), "{err}");
        // Checked without running on: the last state reads, another bed's or a cut one not.
        let last = state.expect("the pour stopped");
        check_pour_state(&opts, &last).unwrap();
        assert!(check_pour_state(&other, &last).is_err());
        assert!(check_pour_state(&opts, &last[..last.len() - 1]).is_err());
    }
}
