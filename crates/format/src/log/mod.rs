//! MCAP logs of impacts: one zstd-compressed, indexed MCAP file per shard. This module is
//! the only place that knows the log format; the runner writes through [`ShardWriter`] and
//! the tools read through [`read_shard`].
//!
//! # Channels
//!
//! | topic | encoding | schema | one message per |
//! |---|---|---|---|
//! | `/impact/meta` | json | jsonschema `splash.ImpactMeta` | impact, at its window start |
//! | `/impact/events` | json | jsonschema `splash.ImpactEvent` | ejection / rebound, at the crossing |
//! | `/impact/trajectories` | protobuf | `foxglove.PointCloud` | trajectory frame |
//! | `/viewer/grains` | protobuf | `foxglove.SceneUpdate` | trajectory frame |
//!
//! Trajectories pack x, y, z, vx, vy, vz (FLOAT64) and the grain id (UINT32) little-endian
//! in 52-byte points in frame `bed`, so positions and velocities are bit-exact and a generic
//! reader decodes them from the embedded schema. JSON floats are written shortest
//! round-trip and read back exactly (see `json.rs` for why that needs care).
//!
//! # Time
//!
//! Impact `slot` of a shard (its position in the shard, from 0) plays in its own window of
//! log time: `log_time_ns = slot * WINDOW_NS + round(t * 1e9)` with `t` the simulated time
//! since launch and [`WINDOW_NS`] = 10 s. The mapping is in every meta payload and in the
//! file's `splash.time_mapping` Metadata record. Log times, like payloads, depend only on the
//! inputs, so two runs of one job give the same messages byte for byte (and, with
//! single-threaded compression, the same file).
//!
//! # Durability
//!
//! A shard is written under `<final>.partial` and renamed onto its final name only once it
//! is finished and fsynced, so a file under a final name is always complete. Each impact is
//! closed into its own chunk and flushed to the OS, so a killed writer leaves a `.partial`
//! whose complete impacts [`read_shard_salvage`] recovers and [`ShardWriter::resume`]
//! continues from.
//!
//! # Example
//!
//! ```no_run
//! # fn demo(record: &splash_format::record::ImpactRecord,
//! #         frames: &[splash_format::record::TrajectoryFrame]) -> Result<(), splash_format::log::LogError> {
//! use splash_format::log::{read_shard, ShardWriter};
//! let path = std::path::Path::new("run/shard-000.mcap");
//! let mut w = ShardWriter::create(path, &serde_json::json!({"job": "quick", "version": "0.5.0"}))?;
//! w.write_impact(record, frames, 1e-3)?;
//! w.finish()?;
//! let impacts = read_shard(path)?;
//! assert_eq!(&impacts[0].record, record);
//! # Ok(()) }
//! ```

mod json;
mod layout;
mod payload;
mod reader;
mod scan;
mod writer;

use std::path::{Path, PathBuf};

pub use payload::{
    Container, METADATA_JOB, METADATA_TIME_MAPPING, TOPIC_EVENTS, TOPIC_META, TOPIC_TRAJECTORIES,
    TOPIC_VIEWER, WINDOW_NS,
};
pub use reader::{messages, read_shard, read_shard_salvage, LoggedImpact, MessageDigest};
pub use writer::{partial_path, ShardOptions, ShardWriter};

/// Everything that can go wrong writing or reading a shard. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The operating system refused a file operation.
    #[error("{path}: {op}: {source}")]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed (usually an I/O error underneath).
    #[error("{path}: writing MCAP: {source}")]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    /// The file is truncated or damaged: everything before byte `offset` is intact, the
    /// record starting there is not.
    #[error("{path}: damaged at byte {offset}: {reason}")]
    Corrupt {
        path: PathBuf,
        offset: u64,
        reason: String,
    },
    /// The data handed to the writer cannot be logged faithfully.
    #[error("{path}: cannot log impact: {reason}")]
    Input { path: PathBuf, reason: String },
}

/// What is wrong with one payload, or why one cannot be encoded: the reason a
/// [`LogError`] gives. Positions are byte offsets into the payload.
#[derive(Debug, thiserror::Error)]
pub(crate) enum PayloadError {
    /// A JSON syntax error (`what` says which).
    #[error("{what} at payload byte {at}")]
    Json { what: &'static str, at: usize },
    #[error("expected '{c}' at payload byte {at}")]
    Expected { c: char, at: usize },
    #[error("bad string at payload byte {at}: {err}")]
    BadString { at: usize, err: serde_json::Error },
    #[error("bad number at payload byte {at}")]
    NumberBytes { at: usize },
    #[error("bad number '{token}' at payload byte {at}")]
    BadNumber { token: String, at: usize },
    #[error("number '{token}' out of range at payload byte {at}")]
    OutOfRange { token: String, at: usize },
    /// Well-formed JSON that is not the payload's type.
    #[error("{0}")]
    Shape(serde_json::Error),
    /// A protobuf message that did not encode.
    #[error("{0}")]
    Encode(String),
    #[error("bad PointCloud: {0}")]
    PointCloud(<foxglove::messages::PointCloud as foxglove::Decode>::Error),
    #[error("PointCloud fields are not the x,y,z,vx,vy,vz,grain layout")]
    CloudLayout,
    #[error("PointCloud data of {len} bytes is not a whole number of {stride}-byte points")]
    CloudSize { len: usize, stride: usize },
    #[error("bad SceneUpdate: {0}")]
    SceneUpdate(<foxglove::messages::SceneUpdate as foxglove::Decode>::Error),
    #[error("meta field {name} = {value} is not finite")]
    NonFiniteMeta { name: &'static str, value: f64 },
    #[error("meta holds a non-finite collision point, start state, impact or frame time")]
    NonFiniteMetaArrays,
}

impl LogError {
    /// Byte offset of the damage, for [`LogError::Corrupt`].
    pub fn offset(&self) -> Option<u64> {
        match self {
            LogError::Corrupt { offset, .. } => Some(*offset),
            _ => None,
        }
    }

    pub fn io(path: &Path, op: &'static str, source: std::io::Error) -> Self {
        LogError::Io {
            path: path.to_path_buf(),
            op,
            source,
        }
    }
}
