//! The bottom layer for files: everything that reaches the disk durably goes through
//! here, and nothing here knows the model, the engine or the runner.
//!
//! - [`atomic`]: replacing a file so that a reader (and a crash at any moment) sees
//!   the old file or the whole new one; the host name used in temporary names.
//! - [`frame`]: the 32-byte framed format (magic, version, lengths, CRC-32, zstd)
//!   shared by bed files and state files.
//! - [`codec`]: the exact little-endian [`Encoder`] and [`Decoder`] of state payloads.
//! - [`state`]: state files, the saved state of a computation in progress.

pub mod atomic;
pub mod codec;
pub mod frame;
pub mod state;

pub use atomic::{
    host_name, parent_dir, sync_dir, temp_path, write_atomic, write_atomic_with, WriteError,
};
pub use codec::{CodecError, Decoder, Encoder};
pub use state::{read_state, write_state, StateFileError, StateKind};
