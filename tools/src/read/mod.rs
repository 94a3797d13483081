//! Finding and reading the logs: the tools' only way in, so that everything after
//! starts from what a shard log holds.
//!
//! | module | owns |
//! |---|---|
//! | [`logs`] | a run directory's shards (through its manifest) or MCAP files named on the command line, read one shard at a time, with salvage |
//! | [`shard`] | one shard log read whole, or one impact of it (`replay`, `picture`, `export-vtk`, the report's pictures) |
//! | [`job`] | what the tools take from a log's job meta: the grain and gravity, a bed's kind, its container |

pub mod job;
pub mod logs;
pub mod shard;
