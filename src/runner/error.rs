//! Why a run was refused or failed: [`RunError`]. Its display is the whole message a
//! user needs; [`RunError::is_bad_input`] tells a refusal before anything ran (the
//! command line's exit 2) from a failure of a run that had started (exit 1).

use std::error::Error;
use std::path::PathBuf;

use crate::checkpoint::CheckpointError;
use crate::job::PlanError;
use crate::log::LogError;
use crate::rundir::{OpenError, RunDirError};

/// Why [`super::run`] returned without a report.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A bad `--shard-index` / `--shard-count` pair.
    #[error(transparent)]
    ArrayTask(#[from] PlanError),
    /// No threads to run on.
    #[error("--threads 0 is outside the allowed range [1, inf)")]
    NoThreads,
    /// The run directory holds another job or other model settings.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// A file of the run directory cannot be read or written.
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// A checkpoint of the share cannot be read; it is never replaced by a fresh start.
    #[error(
        "{error}\nThe shard's log is untouched. Move the checkpoint away to rebuild it from \
         the log ({}.partial or .mcap), then re-run.",
        log.display()
    )]
    DamagedCheckpoint {
        error: CheckpointError,
        /// The shard's log, under its final name.
        log: PathBuf,
    },
    /// A checkpoint of another shard or another job.
    #[error(
        "{}: checkpoint of shard {found_shard} of job {found_job}, not of shard {shard} of \
         this job ({job})",
        path.display()
    )]
    ForeignCheckpoint {
        path: PathBuf,
        found_shard: String,
        found_job: String,
        shard: String,
        job: String,
    },
    /// A saved state (of an impact or a bed preparation) that cannot be resumed.
    #[error("{reason}\nNothing was changed. Move {} away to {redo}, then re-run.", path.display())]
    UnusableState {
        path: PathBuf,
        reason: String,
        /// What moving it away does: `prepare bed `rp` from its start`.
        redo: String,
    },
    /// A file or folder of the run cannot be read, written or created.
    #[error("{context}: {cause}")]
    Io {
        context: String,
        cause: std::io::Error,
    },
    /// A step of the run (preparing or reading a bed, saving a state) failed.
    #[error("{context}: {}", chain(cause.as_ref()))]
    Step {
        context: String,
        cause: Box<dyn Error + Send + Sync>,
    },
    /// A shard log cannot be read, resumed or written.
    #[error(transparent)]
    Log(#[from] LogError),
    /// A checkpoint cannot be written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// Another invocation runs the same shards ([`super::lock`]).
    #[error(
        "{}: the run directory is in use by {holder}. Nothing was changed; re-run when \
         it has ended (or stop it first: SIGTERM checkpoints and exits).",
        path.display()
    )]
    InUse { path: PathBuf, holder: String },
    /// A shard's `.partial` log disagrees with the plan.
    #[error("{0}")]
    Mismatch(String),
    /// The run directory's `settings.json` records another meaning of a setting, or
    /// cannot be read.
    #[error("{0}")]
    OtherSettings(String),
}

impl RunError {
    /// Refused before anything ran, for input the user must change (a bad flag, a
    /// changed job, a damaged checkpoint): the command line exits 2. Every other error
    /// is a failure of a run that had started: exit 1.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            RunError::ArrayTask(_)
                | RunError::NoThreads
                | RunError::Open(_)
                | RunError::RunDir(_)
                | RunError::DamagedCheckpoint { .. }
                | RunError::ForeignCheckpoint { .. }
                | RunError::InUse { .. }
                | RunError::OtherSettings(_)
        )
    }

    /// An I/O failure with what was being done.
    pub(super) fn io(context: String) -> impl FnOnce(std::io::Error) -> RunError {
        move |cause| RunError::Io { context, cause }
    }

    /// A failed step with what was being done.
    pub(super) fn step<E: Error + Send + Sync + 'static>(
        context: String,
    ) -> impl FnOnce(E) -> RunError {
        move |cause| RunError::Step {
            context,
            cause: Box::new(cause),
        }
    }
}

/// `e` and its causes, joined by `: ` (the form a failed shard is reported in).
pub fn chain(e: &(dyn Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        out += ": ";
        out += &c.to_string();
        cause = c.source();
    }
    out
}
