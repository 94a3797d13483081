//! Splash: a DEM reproduction of a grain splashing into a granular bed.
//!
//! The layers are crates: `splash-format` (the files: stores, records, shard logs,
//! checkpoints, the run directory's format), `splash-engine` (the model, the world and
//! its step, beds, one impact, the physics checks) and this one, the run layer: [`job`]
//! (job files and the sweep plan), [`runner`] (runs a plan, checkpointed; SLURM array
//! tasks), [`rundir`] (a job's run directory) and [`lab`] (the harnesses that measure
//! the engine). The layers below are re-exported under their module names, so one path
//! (`splash::world`, `splash::log`) names each part.

pub use splash_engine::{bed, clock, impact, model, validate, world};
pub use splash_format::{checkpoint, log, meta, record, store};

pub mod job;
pub mod lab;
pub mod rundir;
pub mod runner;
