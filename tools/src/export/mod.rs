//! The logs, and the fits made from them, in the forms other programs read.
//!
//! | module | owns |
//! |---|---|
//! | [`tables`] | `splash-tools export`: every impact and ejected grain as CSV tables (zstd) |
//! | [`vtk`] | `splash-tools export-vtk`: one impact's frames as a ParaView time series (VTK XML) |
//! | [`replay`] | `splash-tools replay`: one file's impacts as a listing or as JSON |
//! | [`splash_function`] | `splash-tools splash-function`: the fitted splash function as JSON, for a saltation model |

pub mod replay;
pub mod splash_function;
pub mod tables;
pub mod vtk;
