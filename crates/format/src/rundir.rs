//! The run directory's format: the paths inside it, the manifest and its layout. The
//! run layer (`splash::rundir`) opens one for a job and refuses another job in it.
//!
//! ```text
//! RUN_DIR/
//!   job.toml              the job as run (normalised: every default written out)
//!   job.fingerprint       Job::fingerprint of it
//!   mode.json             the model settings of the job's mode as this run resolved them
//!   manifest.json         the plan's layout, the beds, and the last invocation
//!   beds/KEY.bed          one prepared bed per bed spec (Job::bed_key), KEY.json its report
//!   locks/run.lock        flock of the invocation running the whole job (its pid in it),
//!                         shared by array tasks (runner::lock)
//!   locks/task-I-of-N.lock  flock of array task I of N
//!   ENSEMBLE/shard-NNN.mcap           a finished shard log
//!   ENSEMBLE/shard-NNN.mcap.partial   a shard log being written (or interrupted)
//!   ENSEMBLE/shard-NNN.ckpt           the shard's checkpoint
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::store::write_atomic;

pub const JOB_FILE: &str = "job.toml";
pub const FINGERPRINT_FILE: &str = "job.fingerprint";
pub const MANIFEST_FILE: &str = "manifest.json";
pub const MODE_FILE: &str = "mode.json";
pub const MANIFEST_FORMAT: &str = "splash.manifest";
pub const MANIFEST_VERSION: u32 = 1;

/// Id of an ensemble: `{bed}_v{speed}_a{angle}`, numbers in Rust's shortest
/// round-trip decimal form (`rp_v25_a90`, `rp_v2.5_a10`). Distinct (bed, speed, angle)
/// give distinct ids: numbers hold no `_`, so the id parses from the right.
pub fn ensemble_id(bed: &str, speed: f64, angle_deg: f64) -> String {
    format!("{bed}_v{speed}_a{angle_deg}")
}

/// The checkpoint beside a shard log, final (`shard-003.mcap`) or partial
/// (`shard-003.mcap.partial`): `shard-003.ckpt`, as [`RunDir::shard_checkpoint`] names it.
pub fn checkpoint_beside(log: &Path) -> PathBuf {
    let name = log.to_string_lossy();
    let final_name = name.strip_suffix(".partial").unwrap_or(&name);
    Path::new(final_name).with_extension("ckpt")
}

/// Why a run directory cannot be opened, checked or written. Each message names the
/// file and says what to do; the display is the whole of it.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// A file of the run directory cannot be read, written or created.
    #[error("{context}: {cause}")]
    Io {
        context: String,
        cause: std::io::Error,
    },
    /// A JSON file of the run directory (manifest, model settings) does not parse.
    #[error("{context}: {cause}")]
    Damaged {
        context: String,
        cause: serde_json::Error,
    },
    /// A manifest of another format or version.
    #[error(
        "{}: manifest format {format} version {version}, this splash reads \
         {MANIFEST_FORMAT} version {MANIFEST_VERSION}",
        path.display()
    )]
    ManifestVersion {
        path: PathBuf,
        format: String,
        version: u32,
    },
}

/// `context` for an I/O error.
fn io(context: String) -> impl FnOnce(std::io::Error) -> RunDirError {
    move |cause| RunDirError::Io { context, cause }
}

/// Paths inside one run directory.
#[derive(Clone, Debug)]
pub struct RunDir {
    pub root: PathBuf,
}

impl RunDir {
    pub fn new(root: impl Into<PathBuf>) -> RunDir {
        RunDir { root: root.into() }
    }

    pub fn job_file(&self) -> PathBuf {
        self.root.join(JOB_FILE)
    }

    pub fn manifest_file(&self) -> PathBuf {
        self.root.join(MANIFEST_FILE)
    }

    pub fn bed_file(&self, key: &str) -> PathBuf {
        self.root.join("beds").join(format!("{key}.bed"))
    }

    /// The final name of a shard's log: `RUN_DIR/rp_v25_a90/shard-003.mcap`.
    pub fn shard_log(&self, shard_id: &str) -> PathBuf {
        self.root.join(format!("{shard_id}.mcap"))
    }

    /// The shard's checkpoint: `RUN_DIR/rp_v25_a90/shard-003.ckpt`.
    pub fn shard_checkpoint(&self, shard_id: &str) -> PathBuf {
        self.root.join(format!("{shard_id}.ckpt"))
    }

    /// The state of the shard's impact in progress, saved every `checkpoint_every_s`
    /// and on a signal: `RUN_DIR/rp_v25_a90/shard-003.impact-state`.
    pub fn impact_state(&self, shard_id: &str) -> PathBuf {
        self.root.join(format!("{shard_id}.impact-state"))
    }

    /// The state of a bed preparation in progress: `RUN_DIR/beds/KEY.prep-state`.
    pub fn bed_prep_state(&self, key: &str) -> PathBuf {
        self.root.join("beds").join(format!("{key}.prep-state"))
    }
}

/// The plan's layout as the manifest records it, so `splash status` needs only the
/// run directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    pub ensembles: Vec<EnsembleLayout>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnsembleLayout {
    pub id: String,
    pub bed: String,
    pub speed: f64,
    pub angle_deg: f64,
    pub impacts: u32,
    pub shards: Vec<ShardLayout>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardLayout {
    /// `rp_v25_a90/shard-003`.
    pub id: String,
    /// Impact indices [first, end).
    pub first: u32,
    pub end: u32,
}

/// `manifest.json`: what the run is and what its last invocation did. Machine facts
/// (host, times, threads) live here and never in the logs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    pub job: String,
    pub fingerprint: String,
    pub splash_version: String,
    /// Bed name -> cache key (file `beds/KEY.bed`).
    pub beds: Vec<(String, String)>,
    pub layout: Layout,
    /// The invocation that wrote this manifest last.
    pub last_invocation: Invocation,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Invocation {
    pub host: String,
    pub pid: u32,
    pub threads: usize,
    /// `--shard-index`, `--shard-count`.
    pub array_task: Option<(u32, u32)>,
    pub started_utc: String,
    pub updated_utc: String,
    /// How the invocation ended, or `running` ([`InvocationState`]).
    pub state: String,
    /// Why it was refused or failed, when it was (the whole message).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Impacts done in the whole run directory when this was written.
    pub impacts_done: usize,
    pub impacts_total: usize,
    /// Wall seconds of the impacts this invocation ran, summed over shards.
    pub impact_wall_seconds: f64,
}

/// What an invocation is doing or how it ended, as the manifest's `state` says it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InvocationState {
    /// Running now, or killed without a chance to say (SIGKILL, a crash).
    Running,
    /// Its share is complete.
    Complete,
    /// A shard failed, or the run failed after it had started.
    Failed,
    /// Stopped by this signal, every finished impact checkpointed.
    Interrupted(&'static str),
    /// Refused before anything ran: bad input (a damaged checkpoint, another job).
    Refused,
}

impl std::fmt::Display for InvocationState {
    /// `running`, `complete`, `failed`, `interrupted by SIGTERM`, `refused (bad input)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InvocationState::Running => write!(f, "running"),
            InvocationState::Complete => write!(f, "complete"),
            InvocationState::Failed => write!(f, "failed"),
            InvocationState::Interrupted(signal) => write!(f, "interrupted by {signal}"),
            InvocationState::Refused => write!(f, "refused (bad input)"),
        }
    }
}

impl Invocation {
    /// Records how the invocation ended, and why where it was refused or failed.
    pub fn end(&mut self, state: InvocationState, error: Option<String>) {
        self.state = state.to_string();
        self.error = error;
        self.updated_utc = utc_now();
    }

    /// The lines `splash status` shows: the state, host, pid and times, and the error
    /// of a refused or failed invocation.
    pub fn describe(&self) -> String {
        let mut out = format!(
            "last invocation: {} on {} (pid {}), started {}, updated {}",
            self.state, self.host, self.pid, self.started_utc, self.updated_utc
        );
        if let Some(e) = &self.error {
            out += &format!("\n  {}", e.replace('\n', "\n  "));
        }
        out
    }
}

impl Manifest {
    pub fn write(&self, dir: &RunDir) -> Result<(), RunDirError> {
        let path = dir.manifest_file();
        let mut text = serde_json::to_string_pretty(self).expect("a manifest serialises");
        text.push('\n');
        write_atomic(&path, text.as_bytes()).map_err(io(format!("cannot write {}", path.display())))
    }

    pub fn read(dir: &RunDir) -> Result<Manifest, RunDirError> {
        let path = dir.manifest_file();
        let text = std::fs::read_to_string(&path).map_err(io(format!(
            "{}: not a run directory (no readable {MANIFEST_FILE})",
            dir.root.display()
        )))?;
        let m: Manifest = serde_json::from_str(&text).map_err(|cause| RunDirError::Damaged {
            context: format!("{}: damaged manifest", path.display()),
            cause,
        })?;
        if m.format != MANIFEST_FORMAT || m.version != MANIFEST_VERSION {
            return Err(RunDirError::ManifestVersion {
                path,
                format: m.format,
                version: m.version,
            });
        }
        Ok(m)
    }
}

/// Now as `2024-05-01T12:34:56Z` (UTC), without a date crate.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checkpoint_beside_a_final_or_partial_log_is_the_shards() {
        let dir = RunDir::new("/runs/paper");
        let id = "rp_v25_a90/shard-003";
        let log = dir.shard_log(id);
        assert_eq!(checkpoint_beside(&log), dir.shard_checkpoint(id));
        let partial = crate::log::partial_path(&log);
        assert_eq!(checkpoint_beside(&partial), dir.shard_checkpoint(id));
    }
}
