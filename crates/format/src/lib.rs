//! Splash's files, readable without the simulator: [`store`] (atomic writes, the framed
//! format, the exact codec of saved states), [`record`] (what one impact recorded),
//! [`log`] (the MCAP shard logs, their writer and reader), [`meta`] (the job metadata
//! each log carries, written and read as one type), [`checkpoint`] (a shard's progress)
//! and [`rundir`] (the run directory's paths and manifest). The tools depend on this
//! crate alone, so cargo refuses a tool that reaches into the engine.

pub mod checkpoint;
pub mod log;
pub mod meta;
pub mod record;
pub mod rundir;
pub mod store;
