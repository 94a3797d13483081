//! `splash-tools`: replays Splash's MCAP shard logs and computes everything the paper
//! reports from the logs alone (DESIGN.md: the tools read logs, never the simulator's
//! memory).
//!
//! The modules are layers, each using only those above it in this table (the import
//! graph is checked by `scripts/import-graph.py`):
//!
//! | module | owns |
//! |---|---|
//! | [`read`] | finding the shard logs (a run directory's manifest, or named files) and reading them, a shard or an impact at a time; what the tools take from a log's job meta |
//! | [`analyse`] | one impact (ejecta, timing groups, energies, the second landing, rotation, ejection at another threshold), the per-ensemble observables and fits, the statistics, the distribution forms tested, the azimuths |
//! | [`draw`] | the paper's figures and the picture of one splash (PNG, SVG), the plotting layer, the paper's values the figures mark |
//! | [`report`] | `splash-tools report`: the set-up, observables, fits and the paper's claims evaluated, as Markdown and JSON |
//! | [`export`] | for other programs: CSV tables, ParaView series, `replay`'s listing and JSON, the splash function |
//! | [`compare`] | `splash-tools compare`: two runs pair by pair, and the settings of one run against a baseline |

pub mod read;

pub mod analyse;

pub mod draw;

pub mod report;

pub mod export;

pub mod compare;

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
