//! One shard log read whole, with salvage on request, or one impact of it: what
//! `replay` lists and `picture`, `export-vtk` and the report's pictures draw from.

use std::path::Path;

use splash_format::log::{read_shard, read_shard_salvage, LoggedImpact};

use crate::BadInput;

/// The impacts of the shard and, when salvaging a damaged file, the warning about the damage.
pub(crate) fn read_impacts(
    path: &Path,
    salvage: bool,
) -> Result<(Vec<LoggedImpact>, Option<String>), BadInput> {
    if salvage {
        let (impacts, err) = read_shard_salvage(path);
        if impacts.is_empty() {
            if let Some(e) = err {
                return Err(BadInput(format!("{e}; no complete impact precedes it")));
            }
        }
        Ok((
            impacts,
            err.map(|e| format!("{e}; read the impacts before the damage (--salvage)")),
        ))
    } else {
        let impacts = read_shard(path).map_err(|e| {
            BadInput(match e.offset() {
                Some(_) => format!("{e} (--salvage reads every complete impact before the damage)"),
                None => e.to_string(),
            })
        })?;
        Ok((impacts, None))
    }
}

/// Impact `k` of the shard at `path`, and the damage warning when salvaging (as
/// `replay --impact K` reads it).
pub(crate) fn read_one_impact(
    path: &Path,
    k: u32,
    salvage: bool,
) -> Result<(LoggedImpact, Option<String>), BadInput> {
    let (mut impacts, warning) = read_impacts(path, salvage)?;
    let slot = select(path, &impacts, Some(k))?[0];
    Ok((impacts.swap_remove(slot), warning))
}

/// The slots to show: all, or the one holding impact index `wanted`.
pub(crate) fn select(
    path: &Path,
    impacts: &[LoggedImpact],
    wanted: Option<u32>,
) -> Result<Vec<usize>, BadInput> {
    let Some(k) = wanted else {
        return Ok((0..impacts.len()).collect());
    };
    let i = impacts
        .iter()
        .position(|i| i.record.setup.impact_index == k)
        .ok_or_else(|| {
            let have: Vec<String> = impacts
                .iter()
                .map(|i| i.record.setup.impact_index.to_string())
                .collect();
            BadInput(format!(
                "{}: no impact {k}; the file holds impacts [{}]",
                path.display(),
                have.join(", ")
            ))
        })?;
    Ok(vec![i])
}
