//! The bed specs of a job: how each bed is made, its model and its cache key.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::normal::fnv1a128;
use super::Job;
use crate::model::Params;

/// How a bed is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BedSpecKind {
    /// Random packing: poured and settled (`bed::pour_rp`).
    Rp,
    /// Close-packed layers relaxed under gravity (`bed::build_fcc`).
    Fcc,
    /// Read from a bed file.
    File,
}

impl BedSpecKind {
    pub fn as_str(self) -> &'static str {
        match self {
            BedSpecKind::Rp => "rp",
            BedSpecKind::Fcc => "fcc",
            BedSpecKind::File => "file",
        }
    }
}

/// One bed spec of the job, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct BedSpec {
    /// Unique within the job; enters ensemble ids and impact seeds.
    pub name: String,
    pub source: BedSource,
}

/// What a bed is made from, with every default resolved.
#[derive(Clone, Debug, PartialEq)]
pub enum BedSource {
    /// `grains` poured with seed `seed` into a box of side `box_cm`.
    Rp { grains: u32, box_cm: f64, seed: u64 },
    /// `layers` close-packed layers in a box of side `box_cm`, turned `quarter_turns`
    /// times by 90 degrees about the vertical axis (`bed::turn_quarters`).
    Fcc {
        layers: u32,
        box_cm: f64,
        quarter_turns: u32,
    },
    /// A bed file, `path` as written in the job (relative to the job file's folder;
    /// [`Job::bed_file_path`] resolves it). The box comes from the file.
    File { path: String },
}

impl BedSpec {
    pub fn kind(&self) -> BedSpecKind {
        match self.source {
            BedSource::Rp { .. } => BedSpecKind::Rp,
            BedSource::Fcc { .. } => BedSpecKind::Fcc,
            BedSource::File { .. } => BedSpecKind::File,
        }
    }

    /// Box side in m for built beds; `None` for bed files (the file says).
    pub fn box_side_m(&self) -> Option<f64> {
        match self.source {
            BedSource::Rp { box_cm, .. } | BedSource::Fcc { box_cm, .. } => Some(box_cm / 100.0),
            BedSource::File { .. } => None,
        }
    }
}

impl Job {
    pub(super) fn bed_params_for(&self, box_side: f64) -> Params {
        Params {
            box_side,
            ..self.params.clone()
        }
    }

    /// The model of bed `bed` (the job's params with the bed's box); `None` for a bed
    /// file, whose box is in the file.
    pub fn bed_params(&self, bed: &BedSpec) -> Option<Params> {
        bed.box_side_m().map(|b| self.bed_params_for(b))
    }

    /// The file a `kind = "file"` bed reads: its path, relative paths taken from the
    /// job file's folder.
    pub fn bed_file_path(&self, bed: &BedSpec) -> Option<PathBuf> {
        match &bed.source {
            BedSource::File { path } => {
                let p = Path::new(path);
                Some(if p.is_absolute() {
                    p.to_path_buf()
                } else {
                    self.source.parent().unwrap_or(Path::new("")).join(p)
                })
            }
            _ => None,
        }
    }

    /// A key for caching a built bed: `rp-` or `fcc-` and 16 hex digits of a hash of
    /// the bed's spec (without its name) and the model it is built with (the friction
    /// option and a normal law other than the paper's included: the bed is settled
    /// with them), so two jobs
    /// asking for the same bed share it and any change to it gives a new key. For a
    /// bed file: `file-` and a hash of its path as written.
    pub fn bed_key(&self, bed: &BedSpec) -> String {
        let mut s = String::new();
        match &bed.source {
            BedSource::Rp {
                grains,
                box_cm,
                seed,
            } => s += &format!("rp grains={grains} box_cm={box_cm:?} seed={seed}"),
            BedSource::Fcc {
                layers,
                box_cm,
                quarter_turns,
            } => {
                s += &format!("fcc layers={layers} box_cm={box_cm:?}");
                // Only when turned, so that an unturned bed keeps the key it always had.
                if *quarter_turns != 0 {
                    s += &format!(" quarter_turns={quarter_turns}");
                }
            }
            BedSource::File { path } => s += &format!("file path={path}"),
        }
        if let Some(p) = self.bed_params(bed) {
            s += &serde_json::to_string(&p).expect("params serialise");
            // Only when on, so that a frictionless bed's key does not depend on the option.
            if let Some(m) = &self.model {
                s += &serde_json::to_string(m).expect("the friction model serialises");
            }
            // Likewise the normal law: a bed of another law is settled under it.
            if !self.normal.is_paper() {
                s += &serde_json::to_string(&self.normal).expect("the normal law serialises");
            }
        }
        let h = fnv1a128(s.as_bytes());
        format!("{}-{:016x}", bed.kind().as_str(), (h >> 64) as u64)
    }
}
