//! Splash's DEM engine. Modules follow the data flow, on top of the format crate's
//! [`store`] (re-exported: the codec of saved states) and [`clock`] (CPU clocks, for
//! costs): [`model`] (the contact laws and parameters) -> [`world`] (state, neighbour
//! search, the time step) -> [`mod@bed`] (bed preparation and bed files) -> [`impact`]
//! (one splash: launch, detection, stop rule; its record is the format crate's).
//! [`validate`] holds the hard-case physics checks.

pub use splash_format::store;

pub mod bed;
pub mod clock;
pub mod impact;
pub mod model;
pub mod validate;
pub mod world;
