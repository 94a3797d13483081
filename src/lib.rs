//! Splash: a DEM reproduction of a grain splashing into a granular bed.
//!
//! Modules follow the data flow (see README, "Architecture"):
//! [`model`] (the contact law and parameters) -> [`world`] (state, neighbour search,
//! the time step) -> [`bed`] (bed preparation and bed files) -> [`validate`]
//! (hard-case physics checks) and [`bench`] (throughput).

pub mod bed;
pub mod bench;
pub mod impact;
pub mod model;
pub mod validate;
pub mod world;
