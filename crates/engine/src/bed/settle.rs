//! Settling: the stages a bed settles in (a pour's stiffness ramp, a lattice's one
//! stage), one stage run to its criterion, and what settling reports.

use std::fmt;

use serde::{Deserialize, Serialize};

use super::Bed;
use crate::model::contact::NormalModel;
use crate::model::friction::FrictionModel;
use crate::model::{ParamError, Params};
use crate::world::World;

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

/// Steps per contact of a settling stage under a law other than the paper's, at the
/// fastest approach settling sees (1 m/s: a fall of 5 cm).
const SETTLING_STEPS_PER_CONTACT: f64 = 50.0;

/// One settling stage: the normal law and the model's stiffness and restitution, the
/// step, the drag rate (1/s), and the rms-speed criterion (m/s) it stops on after at
/// least `min_steps`, or at `max_steps`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Stage {
    /// The paper's in the stiffness ramp; the bed's own law in the stage that ends a
    /// preparation under another one.
    pub(super) normal: NormalModel,
    pub(super) k_n: f64,
    pub(super) restitution: f64,
    pub(super) dt: f64,
    pub(super) drag: f64,
    pub(super) rms_stop: f64,
    pub(super) min_steps: u64,
    pub(super) max_steps: u64,
}

impl Stage {
    /// The last stage of every plan: the real model under the final drag until the
    /// criterion `rms_stop` (at the real step; a plan sets its own).
    pub(super) fn last(real: &Params, rms_stop: f64) -> Stage {
        Stage {
            normal: NormalModel::HertzTsuji,
            k_n: real.k_n,
            restitution: real.restitution,
            dt: real.dt,
            drag: FINAL_DRAG,
            rms_stop,
            min_steps: 2_000,
            max_steps: 400_000,
        }
    }

    /// This stage under the normal law `normal` (unchanged for the paper's), its step
    /// no longer than that law's contact over [`SETTLING_STEPS_PER_CONTACT`].
    pub(super) fn under(self, normal: NormalModel, real: &Params) -> Stage {
        if normal.is_paper() {
            return self;
        }
        let contact = normal.laws(real).contact_time(1.0);
        Stage {
            normal,
            dt: self.dt.min(contact / SETTLING_STEPS_PER_CONTACT),
            ..self
        }
    }
}

/// Steps between looks at the criterion (and at the preparation's checkpoint hook).
pub const SETTLE_CHECK_EVERY: u64 = 500;

/// One settling stage, from `done` steps already taken: run until the rms speed falls
/// below `stop` (checked every [`SETTLE_CHECK_EVERY`] steps, after at least
/// `min_steps`) or `max_steps` pass. `hook` is called at every check with the steps
/// taken; `None` when it asked to stop.
pub(super) fn settle_stage(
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

/// The stiffness ramp: soft pour at k_n = 1e6 up to the real k_n in x10^{1/4} stages
/// (switching straight to 1e9 would release the stored elastic energy a thousandfold),
/// each stage's step following the contact time, dt ~ k_n^{-2/5}.
pub(super) fn ramp_plan(real: &Params, rms_stop: f64, pour: bool) -> Vec<Stage> {
    let mut plan = Vec::new();
    let k0 = 1.0e6_f64;
    let dt0 = 2.0e-5;
    if pour {
        // Pour: soft and lossy (e = 0.5), light drag (terminal speed g / 5 = 2 m/s).
        plan.push(Stage {
            normal: NormalModel::HertzTsuji,
            k_n: k0,
            restitution: 0.5,
            dt: dt0,
            drag: 5.0,
            rms_stop: 1e-2,
            min_steps: 20_000,
            max_steps: 200_000,
        });
    }
    let stages = ((real.k_n / k0).log10() * 4.0).round() as i32;
    for s in 1..=stages {
        let k = k0 * 10f64.powf(s as f64 / 4.0);
        let dt = (dt0 * (k / k0).powf(-0.4)).max(real.dt);
        // Each stage only has to absorb the elastic energy the stiffening releases;
        // the creep of a frictionless packing keeps rms speeds near 1 mm/s at this
        // drag, so the stage criterion sits above it.
        plan.push(Stage {
            normal: NormalModel::HertzTsuji,
            k_n: k.min(real.k_n),
            restitution: real.restitution,
            dt,
            drag: 100.0,
            rms_stop: 3e-3,
            min_steps: 2_000,
            max_steps: 20_000,
        });
    }
    // Real model, strong drag, until the criterion. A frictionless packing creeps
    // (measured: rms speed ~1 mm/s persists for 0.2 s at drag 10-100 /s, 1.5e-4 m/s at
    // 300 /s, with energy conserved to 1e-13 undamped), so the drag is hard.
    let dt_final = (dt0 * (real.k_n / k0).powf(-0.4)).max(real.dt);
    plan.push(Stage {
        dt: dt_final,
        ..Stage::last(real, rms_stop)
    });
    plan
}

/// The notes' mention of the friction option (nothing without it).
pub(super) fn friction_note(friction: Option<FrictionModel>) -> String {
    friction.map_or(String::new(), |m| {
        format!(
            ", with friction {} (tangential stiffness ratio {}, damping ratio {})",
            m.friction, m.tangential_stiffness_ratio, m.tangential_damping_ratio
        )
    })
}

/// The notes' mention of a normal law other than the paper's (nothing for the paper's).
pub(super) fn normal_note(normal: NormalModel) -> String {
    match normal {
        NormalModel::HertzTsuji => String::new(),
        NormalModel::Hooke { stiffness } => {
            format!(", settled last under the Hooke law (k = {stiffness:e} N/m)")
        }
    }
}

/// A preparation's fresh world, with the friction option when it prepares with one.
pub(super) fn with_friction(
    world: Result<World, ParamError>,
    friction: Option<FrictionModel>,
) -> World {
    let mut world = world.expect("the job validated the bed's parameters");
    if friction.is_some() {
        world
            .set_friction(friction)
            .expect("the job validated the friction model");
    }
    world
}
