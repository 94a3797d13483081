//! Grain state, container, neighbour search and the time step.
//!
//! State is kept as structure-of-arrays in "slots"; slots are re-ordered at every
//! neighbour-list rebuild (active grains first, each group sorted by grid cell for cache
//! locality) and a woken grain swaps into the slot after the active ones, so callers
//! address grains by their stable id (`0..len()`, the order they were given in), never
//! by slot.
//!
//! # Active set
//! A grain is [`Status::Active`] (integrated), [`Status::Asleep`] (held fixed at rest: it
//! acts on its neighbours like an obstacle and costs nothing), or [`Status::Gone`] (left
//! the scene). Only the active prefix of the slots is stepped, so a step costs what the
//! disturbed region costs, not what the bed costs. Who sleeps and wakes is the caller's
//! policy (see `impact`); the world supplies the state it needs. A wake or a sleep costs
//! a row (the lists are patched, not rebuilt: the splash wakes and sleeps grains a few at
//! a time, thousands of times an impact); a departure rebuilds.
//!
//! # The step
//! Velocity Verlet with the damping force evaluated at a *predicted* velocity
//! `v(t) + dt a(t)`, which is second-order accurate in the velocity where the usual
//! half-step velocity (as LAMMPS's `fix nve` uses) is only first-order: the error in the
//! restitution coefficient then falls as dt^2 (checked by `validate`).
//!
//! 1. kick-drift pass (per grain): `v += dt/2 a; x += dt v; v_pred = v + dt/2 a`,
//!    tracking the largest displacement since the last list build;
//! 2. rebuild the Verlet list if some grain moved more than its budget (half the skin;
//!    more for a grain far from all others with the clearance option, `neighbours::budget`);
//! 3. force-kick pass (per grain, gather over a full neighbour list): `a = F/m - g e_z`,
//!    `v += dt/2 a`; while the live bound is tracked, it is taken on the way (see
//!    [`World::live_approach_speed_bound`]).
//!
//! Each pass writes only its own grain's entries and sums forces in list order, so the
//! result is bit-identical on any number of threads. Reductions (energies, maxima) are
//! taken per fixed-size chunk and combined serially in chunk order, for the same reason.
//!
//! # Stages and parts
//! Each stage is a module and each part of the state a type, which also writes and
//! reads itself in a snapshot:
//!
//! | stage          | module         | part it owns                                   |
//! |----------------|----------------|------------------------------------------------|
//! | grain state    | `grains`       | positions, velocities, ..., statuses, id map   |
//! | neighbours     | `neighbours`   | cell grid, Verlet lists, wake and sleep patches|
//! | forces         | `forces`       | the contact laws and drag; the force-kick pass |
//! | friction option| `friction`     | spins and tangential springs (by grain id); the frictional force-kick pass |
//! | integration    | `integration`  | the kick-drift pass, chunked reductions        |
//! | book-keeping   | `books`        | clock, counters, energy accounts               |
//! | step limit     | `step_limit`   | the approach-speed bounds                      |
//! | multirate option| `multirate`   | grain classes, the weighted force-kick pass    |
//! | active set     | `active_set`   | status changes (energy, patches, woken grains) |
//! | stop rule view | `reach`        | each active grain's neighbourhood and its energy |
//! | snapshot       | `snapshot`     | [`WorldSnapshot`]: the parts in file order     |

mod active_set;
mod books;
mod chunks;
mod cpu;
mod forces;
mod friction;
mod grains;
mod integration;
mod multirate;
mod neighbours;
mod pool;
mod reach;
mod snapshot;
mod snapshot_error;
mod stages;
mod status;
mod step_limit;
#[cfg(test)]
mod tests;

pub use books::{Counters, Energy};
pub use friction::{BadFrictionState, FrictionState, HeldSpring};
pub use multirate::{Multirate, MultirateError, MAX_LEVELS};
pub use neighbours::Contact;
pub use pool::{in_pool, PoolError};
pub use reach::Neighbourhood;
pub use snapshot::{SnapshotError, WorldSnapshot};
pub use stages::StageTimes;
pub use status::Status;
pub use step_limit::{StepTooLarge, MIN_STEPS_PER_CONTACT};

use crate::model::contact::{Arithmetic, Laws, NormalModel};
use crate::model::friction::FrictionModel;
use crate::model::{HertzTsuji, ParamError, Params};
use books::Books;
use cpu::Isa;
use forces::{ForceSettings, Forces};
use friction::spin::{Spin, SpinScratch};
use glam::DVec3;
use grains::Grains;
use integration::ChunkResults;
use multirate::{RateScratch, Rates};
use neighbours::{Clearance, ListScratch, NeighbourList};
use stages::{timed, Cpu, Stages};
use step_limit::LiveBound;

/// Grains per parallel work item. Fixed (not derived from the thread count) so that
/// chunked reductions are bit-identical whatever the thread count.
const CHUNK: usize = 512;

/// Worlds this small step serially: rayon's per-pass overhead (~10 us) would dominate.
/// The serial path runs the same per-chunk code, so the bits are the same.
const SERIAL_BELOW: usize = 2 * CHUNK;

/// The simulated world: grains in a roofless box with floor z = 0 and walls at
/// x, y = 0 and x, y = `box_side`, up to `wall_height`.
#[derive(Clone, Debug)]
pub struct World {
    /// Material, container and integration settings.
    params: Params,
    /// The contact laws in force and the preparation drag.
    forces: Forces,
    /// The tangential contact with rotation, when on (see `friction`).
    friction: Option<FrictionModel>,
    /// Clock, work counters, energy accounts.
    books: Books,
    /// Per-slot grain state and the id map.
    grains: Grains,
    /// The friction option's spins and tangential springs by slot (empty when off).
    spin: Spin,
    /// Cell grid and Verlet lists of the active grains.
    lists: NeighbourList,
    /// The live approach-speed bound, when tracked.
    bound: LiveBound,
    /// The multirate option's state, when on (see `multirate`).
    rates: Option<Rates>,
    /// The compilation the passes run in (the same bits in each).
    isa: Isa,
    /// The arithmetic of grain-grain contacts: f64 in a new or restored world, mixed
    /// where the impact's settings say so.
    arithmetic: Arithmetic,
    /// The back-end that runs the stages of a step.
    stages: Cpu,
    /// Wall time per stage (not part of the state).
    times: StageTimes,
    scratch: Scratch,
}

/// Working memory of the passes, kept so that a step allocates nothing; it carries no
/// state from one call to the next.
#[derive(Clone, Debug, Default)]
struct Scratch {
    chunks: ChunkResults,
    list: ListScratch,
    spin: SpinScratch,
    rates: RateScratch,
}

impl World {
    /// A world holding grains at `positions` with `velocities` (same length), ids in
    /// the given order, all active. Forces are evaluated at once, so the state is ready
    /// to step.
    pub fn new(
        params: Params,
        positions: Vec<DVec3>,
        velocities: Vec<DVec3>,
    ) -> Result<World, ParamError> {
        params.validate()?;
        assert_eq!(positions.len(), velocities.len());
        let settings = ForceSettings {
            normal: NormalModel::HertzTsuji,
            damped: true,
            drag: 0.0,
        };
        let mut w = World {
            forces: Forces::new(&params, settings),
            friction: None,
            params,
            books: Books::default(),
            grains: Grains::new(positions, velocities),
            spin: Spin::default(),
            lists: NeighbourList::new(),
            bound: LiveBound::default(),
            rates: None,
            isa: Isa::detect(),
            arithmetic: Arithmetic::F64,
            stages: Cpu,
            times: StageTimes::default(),
            scratch: Scratch::default(),
        };
        w.refresh_forces();
        Ok(w)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Number of grains (every status).
    pub fn len(&self) -> usize {
        self.grains.len()
    }
    pub fn is_empty(&self) -> bool {
        self.grains.len() == 0
    }
    /// Number of active (integrated) grains.
    pub fn active_len(&self) -> usize {
        self.grains.n_active
    }
    pub fn time(&self) -> f64 {
        self.books.time
    }
    pub fn counters(&self) -> Counters {
        self.books.counters
    }
    /// Wall time spent in each stage of the steps (see [`StageTimes`]).
    pub fn stage_times(&self) -> StageTimes {
        self.times
    }
    /// The grain-grain law of the paper's model (panics in a world of another normal
    /// law: see [`World::normal_model`]).
    pub fn grain_grain_law(&self) -> HertzTsuji {
        self.hertz_laws().0
    }
    /// The grain-wall law of the paper's model (as [`World::grain_grain_law`]).
    pub fn grain_wall_law(&self) -> HertzTsuji {
        self.hertz_laws().1
    }
    fn hertz_laws(&self) -> (HertzTsuji, HertzTsuji) {
        match self.forces.laws {
            Laws::HertzTsuji(gg, gw) => (gg, gw),
            _ => panic!(
                "the world runs the {} normal law",
                self.forces.normal.name()
            ),
        }
    }
    /// The normal contact law in force.
    pub fn normal_model(&self) -> NormalModel {
        self.forces.normal
    }
    /// Switches the normal contact law (damped; the drag kept). Forces are evaluated
    /// at once.
    pub fn set_normal_model(&mut self, normal: NormalModel) -> Result<(), ParamError> {
        normal.validate()?;
        let settings = ForceSettings {
            normal,
            damped: true,
            drag: self.forces.drag,
        };
        self.forces = Forces::new(&self.params, settings);
        self.refresh_forces();
        Ok(())
    }
    /// The duration of an undamped head-on grain-grain collision at approach speed
    /// `v` under the normal law in force (what the step limit divides).
    pub fn contact_time(&self, v: f64) -> f64 {
        self.forces.contact_time(v)
    }

    /// Adds an active grain; returns its id.
    pub fn add_grain(&mut self, position: DVec3, velocity: DVec3) -> usize {
        let id = self.grains.push(
            position,
            velocity,
            &mut self.spin.moves(&mut self.scratch.spin),
        );
        self.refresh_forces();
        id
    }

    fn slot(&self, id: usize) -> usize {
        self.grains.slot(id)
    }
    pub fn position(&self, id: usize) -> DVec3 {
        self.grains.pos[self.slot(id)]
    }
    pub fn velocity(&self, id: usize) -> DVec3 {
        self.grains.vel[self.slot(id)]
    }
    /// Acceleration at the current state (zero for grains not active).
    pub fn acceleration(&self, id: usize) -> DVec3 {
        self.grains.acc[self.slot(id)]
    }
    /// Position, velocity and acceleration of grain `id` when it is active.
    pub fn active_state(&self, id: usize) -> Option<(DVec3, DVec3, DVec3)> {
        let (g, s) = (&self.grains, self.slot(id));
        (s < g.n_active).then(|| (g.pos[s], g.vel[s], g.acc[s]))
    }
    pub fn status(&self, id: usize) -> Status {
        self.grains.status[self.slot(id)]
    }
    pub fn set_velocity(&mut self, id: usize, v: DVec3) {
        let s = self.slot(id);
        self.grains.vel[s] = v;
        self.refresh_forces();
    }

    /// Positions indexed by grain id.
    pub fn positions(&self) -> Vec<DVec3> {
        (0..self.len()).map(|id| self.position(id)).collect()
    }
    /// Velocities indexed by grain id.
    pub fn velocities(&self) -> Vec<DVec3> {
        (0..self.len()).map(|id| self.velocity(id)).collect()
    }
    /// Calls `f(id, position, velocity, acceleration)` for every active grain, in slot
    /// order.
    pub fn for_each_active(&self, mut f: impl FnMut(usize, DVec3, DVec3, DVec3)) {
        let g = &self.grains;
        for s in 0..g.n_active {
            f(g.ids[s] as usize, g.pos[s], g.vel[s], g.acc[s]);
        }
    }

    /// Switches the dissipative force of Eq. (4)/(5) off (undamped Hertz) or back on.
    pub fn set_damping(&mut self, on: bool) {
        let settings = ForceSettings {
            damped: on,
            ..self.forces.settings(&self.params)
        };
        self.forces = Forces::new(&self.params, settings);
        self.refresh_forces();
    }

    /// Replaces the parameters (stiffness ramp during bed preparation, another step);
    /// the damping is on afterwards.
    pub fn set_params(&mut self, params: Params) -> Result<(), ParamError> {
        params.validate()?;
        let settings = ForceSettings {
            damped: true,
            ..self.forces.settings(&self.params)
        };
        self.forces = Forces::new(&params, settings);
        self.params = params;
        self.refresh_forces();
        Ok(())
    }

    /// Changes only the time step, between steps, without re-evaluating forces (the
    /// stored accelerations stay valid): for adaptive stepping.
    pub fn set_dt(&mut self, dt: f64) {
        assert!(dt.is_finite() && dt > 0.0, "dt must be positive");
        self.params.dt = dt;
    }

    /// Artificial drag -gamma m v on every grain (bed preparation only; 0 = off).
    pub fn set_drag(&mut self, gamma: f64) {
        self.forces.drag = gamma;
        self.refresh_forces();
    }

    /// The arithmetic of grain-grain contacts from the next force evaluation on
    /// ([`Mixed`](crate::model::contact::Mixed): other bits, measured as a setting).
    pub fn set_contact_arithmetic(&mut self, arithmetic: Arithmetic) {
        self.arithmetic = arithmetic;
    }

    /// The clearance option (see `neighbours::budget`): a grain with no neighbour
    /// within the list cutoff at a build may move half its clearance before the next,
    /// not only half the skin. The lists stay complete; the rebuilds, and so the slot
    /// order and the bits, change. Off in a new or restored world.
    pub fn set_clearance_budgets(&mut self, on: bool) {
        let c = on.then_some(Clearance {
            skin: self.params.skin,
            contact: 2.0 * self.params.radius,
        });
        self.lists.set_clearance(c, self.grains.n_active);
    }

    /// Advances `n` steps.
    pub fn run(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Advances one time step (see the module docs): kick-drift, a list rebuild once
    /// some grain has moved its budget (half the skin; see `neighbours::budget`),
    /// force-kick, the clock.
    pub fn step(&mut self) {
        let dt = self.params.dt;
        let stages = self.stages;
        let mut times = self.times;
        let max_disp2 = timed(&mut times.kick_drift, || stages.kick_drift(self, dt));
        if 4.0 * max_disp2 > self.params.skin * self.params.skin {
            timed(&mut times.rebuild, || stages.rebuild(self));
        }
        timed(&mut times.force_kick, || stages.force_kick(self, dt, true));
        self.times = times;
        self.books.time += dt;
        self.books.counters.steps += 1;
    }

    /// Recomputes accelerations at the current state without moving anything (after
    /// an external change to the state or the parameters).
    fn refresh_forces(&mut self) {
        self.rebuild();
        let g = &mut self.grains;
        for s in 0..g.len() {
            g.vpred[s] = g.vel[s];
        }
        let (stages, dt) = (self.stages, self.params.dt);
        stages.force_kick(self, dt, false);
    }

    /// Rebuilds the neighbour list now (for benchmarks; the step rebuilds on its own
    /// when a grain has moved half the skin).
    pub fn rebuild_neighbour_list(&mut self) {
        self.rebuild();
    }

    /// Re-orders the slots and rebuilds the lists by the back-end, timed.
    fn rebuild(&mut self) {
        let stages = self.stages;
        let mut spent = self.times.rebuild;
        timed(&mut spent, || stages.rebuild(self));
        self.times.rebuild = spent;
    }

    /// Re-orders the slots (active first, then asleep, then gone; each group by cell)
    /// and rebuilds the active grains' neighbour lists (the CPU back-end's stage).
    fn rebuild_lists(&mut self) {
        self.books.counters.list_builds += 1;
        self.forget_tops();
        let spin = &mut self.spin.moves(&mut self.scratch.spin);
        let (params, isa) = (&self.params, self.isa);
        self.lists
            .rebuild(&mut self.grains, spin, params, &mut self.scratch.list, isa);
        self.rates_after_lists();
    }
}
