//! Cross-validation against LAMMPS GRANULAR on the same scene, trajectory by trajectory
//! (driven by `scripts/crosscheck-lammps.sh`).
//!
//! Both codes start from one exported state and write the same traces, so every
//! observable is computed by one function from either code's output:
//!
//! 1. [`prepare`] places the incident grain by the paper's launch ([`impact::launch`](crate::impact::launch),
//!    or at a given collision point) and writes the exact initial state, bed plus
//!    incident grain with velocities, as a LAMMPS data file (`initial.data`, read back
//!    bit for bit by both codes), with `setup.json` and `setup.env` (the LAMMPS
//!    variables, among them the Tsuji input that gives LAMMPS exactly Splash's alpha).
//! 2. [`run_splash`] integrates every grain at the fixed step (no active set, no early
//!    stop) and writes `splash/`: `incident.txt` (every step: step, x, y, z, vx, vy, vz
//!    of the incident grain), `probe.txt` (every `every` steps: step, total kinetic
//!    energy, bed grains above z_th) and `above.txt` (every `every` steps: the LAMMPS
//!    ids of the bed grains above z_th). `scripts/crosscheck-lammps.in` writes the same
//!    into `lammps/` (the last as a LAMMPS dump).
//! 3. [`compare`] prints the two side by side at chosen times and, over several impacts,
//!    the ensemble means with standard errors.
//!
//! Definitions, the same for both codes:
//! - "above the surface": a bed grain whose centre is above z_th
//!   ([`impact::ejection_threshold`](crate::impact::ejection_threshold) at the collision point);
//! - ejected count: bed grains seen above z_th in at least one sample (every `every`
//!   steps; a grain can be missed only if its whole excursion above z_th is shorter
//!   than a sample interval, i.e. an apex less than g (every dt)^2 / 8 above z_th);
//! - e_R: |v|/V_I at the incident grain's first upward crossing of z_th after its first
//!   contact (the first step whose velocity change is not free fall), solved inside the
//!   step from the step's start state with free-fall acceleration (exact once it flies).
//!   An impact whose incident grain has not crossed by the end of the run has no e_R.

mod ensemble;
mod metrics;
mod report;
mod setup;
mod side_by_side;
mod trace_run;
mod traces;

pub use ensemble::{ensemble, format_ensemble, mean_se, EnsembleRow};
pub use metrics::{metrics, ImpactMetrics};
pub use report::{compare, format_report, ImpactReport, Report};
pub use setup::{
    lammps_tsuji_alpha, lammps_tsuji_input, place, prepare, read_setup, write_impact_folder,
    CrossSetup, PrepareOptions,
};
pub use side_by_side::{format_rows, side_by_side, Row};
pub use trace_run::{load, run_splash, write_traces};
pub use traces::{read_traces, Code, Traces};

use std::path::PathBuf;

/// Why a cross-check step failed. Every variant names the option or the file.
#[derive(Debug, thiserror::Error)]
pub enum CrossError {
    /// An option outside its range, a launch or collision point outside the box, a step
    /// the engine refuses, a time off the probe grid.
    #[error("{0}")]
    Refused(String),
    /// A file of an impact folder that does not read as its format says (named, with
    /// the line), or traces that do not match the set-up.
    #[error("{0}")]
    Malformed(String),
    /// A file or folder that could not be created, read or written.
    #[error("{op} {}", path.display())]
    Io {
        op: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// `setup.json` that does not parse (or a set-up that does not serialize).
    #[error("{op} {}", path.display())]
    Json {
        op: &'static str,
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// The bed's or the set-up's model parameters.
    #[error("{what}")]
    Params {
        what: &'static str,
        #[source]
        source: crate::model::ParamError,
    },
    #[error(transparent)]
    Lammps(#[from] crate::bed::lammps::LammpsError),
}

impl CrossError {
    fn io(op: &'static str, path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> CrossError {
        let path = path.into();
        move |source| CrossError::Io { op, path, source }
    }
}

/// A cross-check step's result.
pub type Result<T, E = CrossError> = std::result::Result<T, E>;

/// Subfolder of an impact folder holding Splash's traces.
pub const SPLASH_DIR: &str = "splash";
/// Subfolder of an impact folder holding LAMMPS's traces.
pub const LAMMPS_DIR: &str = "lammps";
