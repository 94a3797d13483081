//! What the tools take from a log's job meta ([`splash_format::meta::JobMeta`], typed):
//! the grain and gravity, what a bed is, the box it sat in.

use std::path::Path;

use serde::Serialize;
use splash_format::log::{Container, LoggedImpact};
use splash_format::meta::{self, JobMeta};

use crate::BadInput;

/// Grain and gravity constants, read from the job meta every shard carries.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Physics {
    pub mass_kg: f64,
    pub radius_m: f64,
    pub gravity_m_s2: f64,
}

impl Physics {
    pub fn diameter_m(&self) -> f64 {
        2.0 * self.radius_m
    }

    /// The grain and gravity of the log at `path` (`job.params` of its job meta `meta`),
    /// or the error naming the log and the field its meta lacks.
    pub fn of_log(path: &Path, meta: &JobMeta) -> Result<Physics, BadInput> {
        let g = meta.grain(path)?;
        Ok(Physics {
            mass_kg: g.mass,
            radius_m: g.radius,
            gravity_m_s2: g.gravity,
        })
    }
}

/// The job meta of the log at `path`, typed.
pub fn job_meta(path: &Path, li: &LoggedImpact) -> Result<JobMeta, BadInput> {
    Ok(JobMeta::from_log(path, &li.job_meta)?)
}

/// What a bed is, for telling RP from FCC in tables and figures.
pub fn bed_kind(job: &meta::Job, bed: &str) -> String {
    let kind = job
        .bed(bed)
        .and_then(|b| b.kind.clone())
        .unwrap_or_else(|| "file".into());
    if kind == "rp" || kind == "fcc" {
        return kind;
    }
    // A bed from a file: its name is the only hint.
    let lower = bed.to_ascii_lowercase();
    if lower.contains("fcc") {
        "fcc".into()
    } else if lower.contains("rp") || lower.contains("random") {
        "rp".into()
    } else {
        kind
    }
}

/// The roofless box bed `bed` sat in, from the job meta: the bed's `box_cm` and the
/// job's `params.wall_height`. `None` for a bed read from a file (its box is in the
/// bed file, which the job meta does not carry).
pub fn container(job: &meta::Job, bed: &str) -> Option<Container> {
    Some(Container {
        side: job.bed(bed)?.box_cm? / 100.0,
        wall_height: job.params.wall_height?,
    })
}
