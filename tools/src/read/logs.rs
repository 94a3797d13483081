//! Finding and reading the logs: a run directory (through its manifest) or MCAP files
//! named on the command line, one shard at a time so that trajectories never all sit in
//! memory at once.

use std::path::{Path, PathBuf};

use serde::Serialize;
use splash_format::log::{read_shard, read_shard_salvage, LogError, LoggedImpact};
use splash_format::rundir::{Manifest, RunDir};

use crate::BadInput;

/// How a shard was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShardState {
    /// A finished log, read whole.
    Complete,
    /// A `.partial` log (a run in progress or interrupted): its complete impacts.
    Partial,
    /// A damaged finished log read with salvage: the impacts before the damage.
    Salvaged,
    /// Neither the log nor its `.partial` exists yet.
    Missing,
}

/// One shard file as read.
#[derive(Clone, Debug, Serialize)]
pub struct ShardInfo {
    pub path: PathBuf,
    pub state: ShardState,
    pub bytes: u64,
    pub impacts: usize,
    /// Impacts the plan expects in this shard (run directories only).
    pub planned: Option<u32>,
    /// The damage met (partial and salvaged logs).
    pub damage: Option<String>,
}

/// Where the logs come from.
#[derive(Clone, Debug)]
pub enum Source {
    RunDir(PathBuf),
    Files(Vec<PathBuf>),
}

impl Source {
    /// A single directory argument is a run directory; otherwise every argument must be
    /// an MCAP file.
    pub fn from_args(paths: &[PathBuf]) -> Result<Source, BadInput> {
        match paths {
            [] => Err(BadInput("no run directory or MCAP file given".into())),
            [one] if one.is_dir() => Ok(Source::RunDir(one.clone())),
            many => {
                for p in many {
                    if p.is_dir() {
                        return Err(BadInput(format!(
                            "{}: a directory among several inputs; give one run directory, or MCAP files",
                            p.display()
                        )));
                    }
                    if !p.exists() {
                        return Err(BadInput(format!("{}: no such file", p.display())));
                    }
                }
                Ok(Source::Files(many.to_vec()))
            }
        }
    }

    pub fn describe(&self) -> String {
        match self {
            Source::RunDir(d) => d.display().to_string(),
            Source::Files(f) => f
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        }
    }
}

/// A shard to read: its final path, and what the plan expects of it.
struct Planned {
    path: PathBuf,
    impacts: Option<u32>,
}

fn planned_shards(source: &Source) -> Result<(Vec<Planned>, Option<Manifest>), BadInput> {
    match source {
        Source::Files(files) => Ok((
            files
                .iter()
                .map(|p| Planned {
                    path: p.clone(),
                    impacts: None,
                })
                .collect(),
            None,
        )),
        Source::RunDir(dir) => {
            let rd = RunDir::new(dir);
            let manifest = Manifest::read(&rd).map_err(|e| BadInput(e.to_string()))?;
            let shards = manifest
                .layout
                .ensembles
                .iter()
                .flat_map(|e| &e.shards)
                .map(|s| Planned {
                    path: rd.shard_log(&s.id),
                    impacts: Some(s.end - s.first),
                })
                .collect();
            Ok((shards, Some(manifest)))
        }
    }
}

/// The file of planned shard `p` and whether it is a `.partial` log: its final name,
/// else its `.partial`; `None` for a run directory's shard with neither (not started),
/// an error for a named file that does not exist.
fn locate(p: &Planned, source: &Source) -> Result<Option<(PathBuf, bool)>, BadInput> {
    if p.path.exists() {
        let named_partial = p.path.extension().is_some_and(|e| e == "partial");
        return Ok(Some((p.path.clone(), named_partial)));
    }
    let partial = splash_format::log::partial_path(&p.path);
    if partial.exists() {
        Ok(Some((partial, true)))
    } else if matches!(source, Source::Files(_)) {
        Err(BadInput(format!("{}: no such file", p.path.display())))
    } else {
        Ok(None)
    }
}

/// The impacts of the log at `path`, its state and, where it was salvaged, the damage.
/// A `.partial` log, or any log with `salvage`, gives its impacts before the first
/// damage; a finished log read without `salvage` must be whole.
fn read_impacts(
    path: &Path,
    is_partial: bool,
    salvage: bool,
) -> Result<(Vec<LoggedImpact>, ShardState, Option<String>), BadInput> {
    if !(is_partial || salvage) {
        let impacts = read_shard(path).map_err(|e| {
            BadInput(match e.offset() {
                Some(_) => {
                    format!("{e} (run with --salvage to read the impacts before the damage)")
                }
                None => e.to_string(),
            })
        })?;
        return Ok((impacts, ShardState::Complete, None));
    }
    let (impacts, err) = read_shard_salvage(path);
    if let Some(e @ LogError::Io { .. }) = &err {
        return Err(BadInput(e.to_string()));
    }
    let state = if is_partial {
        ShardState::Partial
    } else if err.is_some() {
        ShardState::Salvaged
    } else {
        ShardState::Complete
    };
    Ok((impacts, state, err.map(|e| e.to_string())))
}

/// Reads every shard of `source` in turn and hands each impact to `visit`. A finished
/// log that is damaged is an error (bad input, naming the file and the byte offset)
/// unless `salvage`, which reads its impacts before the damage. A run directory's
/// `.partial` logs are always read for their complete impacts (that is their normal
/// state while a run is going or was interrupted); a named `.partial` file is read the
/// same way. An error from `visit` stops the reading and is returned.
pub fn for_each_impact<F>(
    source: &Source,
    salvage: bool,
    mut visit: F,
) -> Result<(Vec<ShardInfo>, Option<Manifest>), BadInput>
where
    F: FnMut(&Path, LoggedImpact) -> Result<(), BadInput>,
{
    let (planned, manifest) = planned_shards(source)?;
    let mut infos = Vec::new();
    for p in planned {
        let Some((path, is_partial)) = locate(&p, source)? else {
            infos.push(ShardInfo {
                path: p.path.clone(),
                state: ShardState::Missing,
                bytes: 0,
                impacts: 0,
                planned: p.impacts,
                damage: None,
            });
            continue;
        };
        let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let (impacts, state, damage) = read_impacts(&path, is_partial, salvage)?;
        infos.push(ShardInfo {
            path: path.clone(),
            state,
            bytes,
            impacts: impacts.len(),
            planned: p.impacts,
            damage,
        });
        for imp in impacts {
            visit(&path, imp)?;
        }
    }
    Ok((infos, manifest))
}
