//! Splash: a DEM reproduction of a grain splashing into a granular bed.
//!
//! Modules follow the data flow (see README, "Architecture"):
//! [`model`] (the contact law and parameters) -> [`world`] (state, neighbour search,
//! the time step) -> [`mod@bed`] (bed preparation and bed files) -> [`impact`] (one
//! splash: launch, detection, stop rule) -> [`log`] (MCAP shard logs). [`job`] holds the
//! job files and the sweep plan, [`runner`] runs it; [`validate`] the hard-case physics checks and
//! [`mod@bench`] the throughput scene.

pub mod bed;
pub mod bench;
pub mod crosscheck;
pub mod impact;
pub mod job;
pub mod log;
pub mod model;
pub mod runner;
pub mod snapshot;
pub mod speed_vs_error;
pub mod validate;
pub mod world;
