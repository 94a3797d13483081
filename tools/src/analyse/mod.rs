//! Everything computed from the logged records and trajectories: one impact, the
//! observables of an ensemble and the fits across ensembles, and the statistics they
//! rest on.
//!
//! | module | owns |
//! |---|---|
//! | [`impact`] | one impact: ejecta, timing groups G1-G3, energies (paper's and exact) |
//! | [`rethreshold`] | ejection recomputed from the trajectories at another height, with error estimates |
//! | [`landing`] | the incident grain coming down again after its rebound, from the trajectories |
//! | [`rotation`] | the ejecta's rotational energy from the logged spins (the friction option) |
//! | [`stats`] | moments, least squares, maximum-likelihood distribution fits, power-law tails, bootstrap |
//! | [`observables`] | per-ensemble observables and the fits across ensembles |
//! | [`azimuth`] | the ejecta's horizontal directions: mean V_x, V_y and the share towards +y per ensemble, drifts |
//! | [`tails`] | the paper's distribution forms tested: G1's V_z tail by likelihood ratios (Vuong), the Gaussian and log-normal forms by KS distances |

pub mod azimuth;
pub mod impact;
pub mod landing;
pub mod observables;
pub mod rethreshold;
pub mod rotation;
pub mod stats;
pub mod tails;
