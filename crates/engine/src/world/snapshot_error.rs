//! Why a world snapshot was refused: a leaf below every part that reads itself from
//! a snapshot.

use crate::model::ParamError;
use crate::store::CodecError;
use thiserror::Error;

/// Why a world snapshot was refused.
#[derive(Debug, Error)]
pub enum SnapshotError {
    /// The payload ended early or held a malformed value.
    #[error(transparent)]
    Payload(#[from] CodecError),
    #[error(transparent)]
    Params(#[from] ParamError),
    #[error("world snapshot of {n} grains has arrays of lengths {lens:?}")]
    ArrayLengths { n: usize, lens: [usize; 6] },
    #[error("world snapshot: grain id {0} repeated or out of range")]
    GrainId(u32),
    #[error("world snapshot: unknown grain status")]
    UnknownStatus,
    #[error("world snapshot: a grid of other than 4 numbers")]
    GridSize,
    #[error("world snapshot: neighbour lists: {0}")]
    Lists(&'static str),
    /// A world builds its lists at once, so every snapshot it writes says they are built.
    #[error("world snapshot: neighbour lists marked as not built")]
    ListsNotBuilt,
    #[error("world snapshot: spins and tangential springs: {0}")]
    Spin(&'static str),
    #[error("world snapshot: a normal contact law of an unknown tag")]
    UnknownLaw,
    #[error("world snapshot: multirate state: {0}")]
    Multirate(&'static str),
}
