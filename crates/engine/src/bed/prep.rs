//! Running a preparation: its stages from a fresh world or a saved state, the state
//! saved at the checkpoints its control asks for (so that a preparation stopped by a
//! signal continues bit for bit), and the bed it finishes.

use std::fmt;

use thiserror::Error;

use super::settle::{settle_stage, Prepared, SettleError, SettleReport, Stage, StageReport};
use super::{Bed, BedKind};
use crate::model::Params;
use crate::store::{CodecError, Decoder, Encoder, StateKind};
use crate::world::{World, WorldSnapshot};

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
/// every [`SETTLE_CHECK_EVERY`](super::SETTLE_CHECK_EVERY) steps with a function
/// producing the state payload; the hook saves it when it likes and returns true to
/// stop (after saving).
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

pub(super) fn encode_prep(identity: &str, point: &PrepPoint, world: &World, wall: f64) -> Vec<u8> {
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

pub(super) fn decode_prep(
    identity: &str,
    payload: &[u8],
) -> Result<(PrepPoint, World, f64), PrepError> {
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

/// Refuses a saved point past a plan of `stages` stages or without a report of each
/// stage done.
pub(super) fn check_point(point: &PrepPoint, stages: usize) -> Result<(), PrepError> {
    if point.stage > stages || point.reports.len() != point.stage {
        return Err(PrepError::Stage {
            stage: point.stage,
            reports: point.reports.len(),
            stages,
        });
    }
    Ok(())
}

/// Runs `plan` on the world `fresh` builds, or on the saved one, with checkpoints.
pub(super) fn run_prep(
    identity: &str,
    plan: &[Stage],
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

/// The stage plan shared by both beds, run on `world` (already holding the grains
/// with the stiffness of the first stage) from `point`. Returns the stage reports, or
/// `None` when the hook stopped it.
fn run_stages(
    world: &mut World,
    plan: &[Stage],
    mut point: PrepPoint,
    save: &mut dyn FnMut(&World, &PrepPoint) -> bool,
) -> Option<Vec<StageReport>> {
    for (i, stage) in plan.iter().enumerate().skip(point.stage) {
        let Stage {
            normal,
            k_n,
            restitution: e,
            dt,
            drag,
            rms_stop: stop,
            min_steps,
            max_steps,
        } = *stage;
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
            if world.normal_model() != normal {
                world
                    .set_normal_model(normal)
                    .expect("the job validated the normal law");
            }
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

/// What a preparation makes of its settled world: the bed's identity, the real model
/// it is held with, and the criterion it settled on.
pub(super) struct Recipe<'a> {
    pub(super) kind: BedKind,
    pub(super) seed: u64,
    pub(super) real: &'a Params,
    pub(super) rms_stop: f64,
    pub(super) hold_time: f64,
    pub(super) notes: String,
}

/// Runs `plan` (see [`run_prep`]) and finishes the bed by `recipe`.
pub(super) fn prepare(
    identity: &str,
    plan: &[Stage],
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
