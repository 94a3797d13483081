//! The run directory of a job: [`open_for`] creates it or opens the one that holds the
//! job, refusing another job or other model settings; [`layout_of`] is the plan's layout
//! as the manifest records it. The paths and files are the format crate's
//! ([`splash_format::rundir`], re-exported here).

use std::path::{Path, PathBuf};

pub use splash_format::rundir::*;

use crate::impact::Shortcuts;
use crate::job::{Job, JobError, Shard, SweepPlan};
use crate::store::write_atomic;

/// Why a run directory cannot be opened for a job. Each message names the file and says
/// what to do; the display is the whole of it.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The directory's files cannot be read, written or parsed.
    #[error(transparent)]
    RunDir(#[from] RunDirError),
    /// `job.toml` of the run directory does not read back as a job.
    #[error("{} holds a job that cannot be read back: {error}", path.display())]
    UnreadableJob { path: PathBuf, error: Box<JobError> },
    /// The directory holds another job.
    #[error(
        "{} was run with another job ({}); the job file {} differs in:\n  {}\n\
         Run the changed job in a new directory (--dir), or restore the job file.",
        root.display(),
        job_file.display(),
        new_job_file.display(),
        changes.join("\n  ")
    )]
    OtherJob {
        root: PathBuf,
        job_file: PathBuf,
        new_job_file: PathBuf,
        changes: Vec<String>,
    },
    /// The directory has a job but no record of the model settings it ran with.
    #[error(
        "{} has no {MODE_FILE}: it was started by a splash from before the model \
         settings were recorded, so which settings its impacts ran with cannot be \
         checked. Finish it with the splash that started it, or run the job in a new \
         directory (--dir).",
        root.display()
    )]
    NoModeFile { root: PathBuf },
    /// The directory's impacts ran with other model settings for the job's mode.
    #[error(
        "{}: its impacts ran with other model settings than this splash's for the job's \
         mode ({}):\n  {}\nFinish it with the splash that started it, or run the job in \
         a new directory (--dir).",
        root.display(),
        mode_file.display(),
        changes.join("\n  ")
    )]
    OtherMode {
        root: PathBuf,
        mode_file: PathBuf,
        changes: Vec<String>,
    },
}

/// `context` for an I/O error.
fn io(context: String) -> impl FnOnce(std::io::Error) -> OpenError {
    move |cause| OpenError::RunDir(RunDirError::Io { context, cause })
}

/// Creates the directory for `job` or opens the one that holds it. A directory
/// that holds another job (any field changed) is refused, naming the fields, and so
/// is one whose impacts ran with other model settings (`mode`: what the job's mode,
/// accelerated or reference, resolves to in this splash). The job file names only
/// the mode, so a splash whose default mode changed would otherwise mix two models in
/// one ensemble on resume.
pub fn open_for(root: &Path, job: &Job, mode: &Shortcuts) -> Result<RunDir, OpenError> {
    let dir = RunDir::new(root);
    let mode_file = root.join(MODE_FILE);
    let fingerprint = job.fingerprint();
    let job_file = dir.job_file();
    if job_file.exists() {
        let text = std::fs::read_to_string(&job_file).map_err(io(format!(
            "{}: cannot read the job as run",
            job_file.display()
        )))?;
        let recorded = std::fs::read_to_string(root.join(FINGERPRINT_FILE))
            .unwrap_or_default()
            .trim()
            .to_string();
        if recorded != fingerprint {
            // Read the job as run against the new job's file, so that relative bed
            // paths resolve the same way.
            let old = Job::parse(&text, &job.source).map_err(|e| OpenError::UnreadableJob {
                path: job_file.clone(),
                error: Box::new(e),
            })?;
            let changes = old.diff(job);
            if !changes.is_empty() || old.fingerprint() != fingerprint {
                return Err(OpenError::OtherJob {
                    root: root.to_path_buf(),
                    job_file,
                    new_job_file: job.source.clone(),
                    changes,
                });
            }
        }
        check_mode(root, &mode_file, mode)?;
    } else {
        std::fs::create_dir_all(root).map_err(io(format!(
            "cannot create the run directory {}",
            root.display()
        )))?;
        // Before the job file: a directory with a job file always has its mode.
        let mut text = serde_json::to_string_pretty(mode).expect("settings serialise");
        text.push('\n');
        write_atomic(&mode_file, text.as_bytes())
            .map_err(io(format!("cannot write {}", mode_file.display())))?;
        write_atomic(&job_file, job.to_toml().as_bytes())
            .map_err(io(format!("cannot write {}", job_file.display())))?;
    }
    write_atomic(
        &root.join(FINGERPRINT_FILE),
        format!("{fingerprint}\n").as_bytes(),
    )
    .map_err(io(format!(
        "cannot write in the run directory {}",
        root.display()
    )))?;
    Ok(dir)
}

/// Refuses a run directory whose recorded model settings differ from `mode`, naming
/// each changed field, or that has none (made by a splash from before they were kept).
fn check_mode(root: &Path, mode_file: &Path, mode: &Shortcuts) -> Result<(), OpenError> {
    let text = match std::fs::read_to_string(mode_file) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(OpenError::NoModeFile {
                root: root.to_path_buf(),
            })
        }
        Err(e) => return Err(io(format!("cannot read {}", mode_file.display()))(e)),
    };
    let recorded: Shortcuts = serde_json::from_str(&text).map_err(|cause| {
        OpenError::RunDir(RunDirError::Damaged {
            context: format!("{}: damaged model settings", mode_file.display()),
            cause,
        })
    })?;
    if &recorded == mode {
        return Ok(());
    }
    let (old, new) = (
        serde_json::to_value(&recorded).expect("settings serialise"),
        serde_json::to_value(mode).expect("settings serialise"),
    );
    let changes: Vec<String> = new
        .as_object()
        .expect("settings are an object")
        .iter()
        .filter(|(k, v)| old.get(k.as_str()) != Some(v))
        .map(|(k, v)| {
            // A field the run's splash did not have reads as its default.
            let was = old
                .get(k.as_str())
                .map_or("absent".into(), |w| w.to_string());
            format!("{k}: {was} in the run, {v} in this splash")
        })
        .collect();
    Err(OpenError::OtherMode {
        root: root.to_path_buf(),
        mode_file: mode_file.to_path_buf(),
        changes,
    })
}

/// The plan's layout as the manifest records it.
pub fn layout_of(plan: &SweepPlan) -> Layout {
    Layout {
        ensembles: plan
            .ensembles
            .iter()
            .map(|e| EnsembleLayout {
                id: e.id.clone(),
                bed: e.bed.clone(),
                speed: e.speed,
                angle_deg: e.angle_deg,
                impacts: e.impacts,
                shards: e.shards.iter().map(shard_layout).collect(),
            })
            .collect(),
    }
}

fn shard_layout(s: &Shard) -> ShardLayout {
    let r = s.range();
    ShardLayout {
        id: s.id.clone(),
        first: r.start,
        end: r.end,
    }
}
