//! `splash-tools`: replays Splash's MCAP shard logs and computes everything the paper
//! reports from the logs alone (DESIGN.md: the tools read logs, never the simulator's
//! memory).
//!
//! | module | owns |
//! |---|---|
//! | [`data`] | finding shards (run directory manifest or named files), reading them one at a time, job constants |
//! | [`impact`] | one impact: ejecta, timing groups G1-G3, energies (paper's and exact) |
//! | [`rethreshold`] | ejection recomputed from the trajectories at another height, with error estimates |
//! | [`landing`] | the incident grain coming down again after its rebound, from the trajectories |
//! | [`rotation`] | the ejecta's rotational energy from the logged spins (the friction option) |
//! | [`stats`] | moments, least squares, maximum-likelihood distribution fits, power-law tails, bootstrap |
//! | [`observables`] | per-ensemble observables and the fits across ensembles |
//! | [`paper`] | the paper's values the figures mark (held to `tools/claims.toml`) |
//! | [`figures`] | Figs. 2-10 and the picture of one splash, as PNG and SVG |
//! | [`picture`] | `splash-tools picture` and the report's typical splash of each ensemble |
//! | [`paired`] | `splash-tools compare A B`: two runs of the same impacts, pair by pair, with paired standard errors |
//! | [`compare`] | `splash-tools compare RUN --baseline NAME`: speed against error, the settings of one run paired with one of them |
//! | [`report`] | `splash-tools report`: Markdown and JSON |
//! | [`azimuth`] | the ejecta's horizontal directions: mean V_x, V_y and the share towards +y per ensemble, drifts |
//! | [`tails`] | the paper's distribution forms tested: G1's V_z tail by likelihood ratios (Vuong), the Gaussian and log-normal forms by KS distances |
//! | [`splash_function`] | `splash-tools splash-function`: the fitted splash function as JSON |
//! | [`replay`] | `splash-tools replay`: one file's impacts |
//! | [`export`] | `splash-tools export`: every impact and ejected grain as CSV tables (zstd) |
//! | [`vtk`] | `splash-tools export-vtk`: one impact's frames as a ParaView time series (VTK XML) |

pub mod azimuth;
pub mod compare;
pub mod data;
pub mod export;
pub mod figures;
pub mod impact;
pub mod landing;
pub mod observables;
pub mod paired;
pub mod paper;
pub mod picture;
pub mod plot;
pub mod replay;
pub mod report;
pub mod rethreshold;
pub mod rotation;
pub mod splash_function;
pub mod stats;
pub mod tails;
pub mod vtk;

/// An error of the input (a missing or damaged file, a bad argument): exit code 2.
/// Every message names the file it is about.
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

impl From<splash_format::meta::MetaError> for BadInput {
    fn from(e: splash_format::meta::MetaError) -> BadInput {
        BadInput(e.to_string())
    }
}

/// Why a command failed: its input (exit 2) or writing its output (exit 1). Every
/// message names the file it is about.
#[derive(Debug, thiserror::Error)]
pub enum ToolError {
    #[error("{0}")]
    Input(#[from] BadInput),
    #[error("{0}")]
    Output(String),
}

impl ToolError {
    /// Writing or creating `path` failed with `e`.
    pub fn write(path: &std::path::Path, e: impl std::fmt::Display) -> ToolError {
        ToolError::Output(format!("{}: cannot write: {e}", path.display()))
    }
}
