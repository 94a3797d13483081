//! Splash: a DEM reproduction of a grain splashing into a granular bed.
//!
//! Modules follow the data flow (see README, "Architecture"), on top of [`store`] (the
//! files: atomic writes, the framed format, the exact codec of saved states) and
//! [`clock`] (CPU clocks, for costs):
//! [`model`] (the contact law and parameters) -> [`world`] (state, neighbour search,
//! the time step) -> [`mod@bed`] (bed preparation and bed files) -> [`impact`] (one
//! splash: launch, detection, stop rule) -> [`log`] (MCAP shard logs). [`job`] holds the
//! job files and the sweep plan, [`runner`] runs it ([`rundir`] is the run directory's format); [`validate`] the hard-case physics checks and
//! [`lab`] the harnesses that measure the engine.

pub mod bed;
pub mod clock;
pub mod impact;
pub mod job;
pub mod lab;
pub mod log;
pub mod model;
pub mod rundir;
pub mod runner;
pub mod store;
pub mod validate;
pub mod world;
