//! Per-shard checkpoints: which impacts of a shard are done, versioned and checksummed.
//!
//! A checkpoint is a small file next to the shard's log (`shard-003.ckpt`):
//!
//! ```text
//! splash-checkpoint 1\n
//! crc32=8 hex digits of the body len=body length in bytes\n
//! body: one JSON object (Checkpoint)
//! ```
//!
//! It is written after every impact, once the impact is in the shard's `.partial` log
//! and that log is fsynced, so a checkpoint never claims more than the log holds. It is
//! replaced atomically (temporary file, fsync, rename, fsync of the directory). Reading
//! checks the magic, the version, the length and the CRC-32: a truncated or damaged
//! file is an error naming it, never a fresh start.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::store::write_atomic;

/// First line of every checkpoint file.
pub const MAGIC: &str = "splash-checkpoint";
/// The checkpoint format this code writes and reads.
pub const VERSION: u32 = 1;

/// The figures of one finished impact that the end-of-sweep table needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactDone {
    /// Index of the impact in its ensemble.
    pub index: u32,
    pub seed: u64,
    /// Restitution coefficient of the rebound, `None` when the grain was trapped.
    pub e_r: Option<f64>,
    pub n_ejected: usize,
    pub theta_e_mean_deg: Option<f64>,
    /// What the impact cost on the machine that ran it (`ImpactCost`): wall seconds
    /// over every process that ran it, and CPU seconds where one process ran it from
    /// its start. Absent in checkpoints written before the fields existed; kept from
    /// the last checkpoint when a resume rebuilds the list from the log (the log does
    /// not carry costs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_seconds: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// The CPU seconds after the impact's last ejection (`ImpactCost`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tail_cpu_seconds: Option<f64>,
}

impl ImpactDone {
    /// Takes the costs of the same impact (index and seed) from `earlier`, where this
    /// entry has none.
    pub fn keep_costs(done: &mut [ImpactDone], earlier: Option<&Checkpoint>) {
        let Some(earlier) = earlier else { return };
        for d in done.iter_mut() {
            let same = earlier
                .done
                .iter()
                .find(|e| e.index == d.index && e.seed == d.seed);
            if let Some(e) = same {
                d.wall_seconds = d.wall_seconds.or(e.wall_seconds);
                d.cpu_seconds = d.cpu_seconds.or(e.cpu_seconds);
                d.tail_cpu_seconds = d.tail_cpu_seconds.or(e.tail_cpu_seconds);
            }
        }
    }
}

/// What a checkpoint records about one shard.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Fingerprint of the job the shard belongs to.
    pub job_fingerprint: String,
    /// `rp_v25_a90/shard-003`.
    pub shard: String,
    /// Impacts in the shard.
    pub impacts_total: u32,
    /// Impacts complete in the shard's log, in shard order.
    pub done: Vec<ImpactDone>,
    /// The log is finished and under its final name.
    pub finished: bool,
}

/// Why a checkpoint could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{}: {op}: {source}", path.display())]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// Truncated, damaged, or of another format version.
    #[error("{}: damaged checkpoint: {reason}", path.display())]
    Corrupt { path: PathBuf, reason: String },
}

impl Checkpoint {
    /// The file's bytes: header lines and JSON body.
    pub fn encode(&self) -> Vec<u8> {
        let body = serde_json::to_vec(self).expect("a checkpoint serialises");
        let mut out = format!(
            "{MAGIC} {VERSION}\ncrc32={:08x} len={}\n",
            crc32fast::hash(&body),
            body.len()
        )
        .into_bytes();
        out.extend_from_slice(&body);
        out
    }

    /// Parses bytes written by [`Checkpoint::encode`]; `path` only names the file in
    /// errors.
    pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        let corrupt = |reason: String| CheckpointError::Corrupt {
            path: path.to_path_buf(),
            reason,
        };
        let mut lines = bytes.splitn(3, |&b| b == b'\n');
        let magic = lines.next().unwrap_or_default();
        let magic = std::str::from_utf8(magic).map_err(|_| corrupt("no header".into()))?;
        let version = magic
            .strip_prefix(MAGIC)
            .map(str::trim)
            .ok_or_else(|| corrupt(format!("not a checkpoint (first line {magic:?})")))?;
        if version != VERSION.to_string() {
            return Err(corrupt(format!(
                "format version {version}, this splash reads version {VERSION}"
            )));
        }
        let sums = lines
            .next()
            .and_then(|l| std::str::from_utf8(l).ok())
            .ok_or_else(|| corrupt("truncated: no checksum line".into()))?;
        let (crc, len) =
            parse_sums(sums).ok_or_else(|| corrupt(format!("bad checksum line {sums:?}")))?;
        let body = lines.next().unwrap_or_default();
        if body.len() != len {
            return Err(corrupt(format!(
                "truncated or extended: body is {} bytes, header says {len}",
                body.len()
            )));
        }
        let actual = crc32fast::hash(body);
        if actual != crc {
            return Err(corrupt(format!(
                "checksum mismatch: crc32 {actual:08x}, header says {crc:08x}"
            )));
        }
        serde_json::from_slice(body).map_err(|e| corrupt(format!("bad body: {e}")))
    }

    /// Reads the checkpoint at `path`; `Ok(None)` when there is none.
    pub fn read(path: &Path) -> Result<Option<Checkpoint>, CheckpointError> {
        match std::fs::read(path) {
            Ok(bytes) => Checkpoint::decode(path, &bytes).map(Some),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(CheckpointError::Io {
                path: path.to_path_buf(),
                op: "read",
                source,
            }),
        }
    }

    /// Replaces the checkpoint at `path` atomically; on failure the old one is intact.
    pub fn write(&self, path: &Path) -> Result<(), CheckpointError> {
        write_atomic(path, &self.encode()).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            op: "write checkpoint",
            source,
        })
    }
}

fn parse_sums(line: &str) -> Option<(u32, usize)> {
    let mut parts = line.split(' ');
    let crc = u32::from_str_radix(parts.next()?.strip_prefix("crc32=")?, 16).ok()?;
    let len = parts.next()?.strip_prefix("len=")?.parse().ok()?;
    parts.next().is_none().then_some((crc, len))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        Checkpoint {
            job_fingerprint: "ab".repeat(16),
            shard: "rp_v25_a90/shard-001".into(),
            impacts_total: 2,
            done: vec![ImpactDone {
                index: 2,
                seed: 99,
                e_r: Some(0.5),
                n_ejected: 3,
                theta_e_mean_deg: None,
                wall_seconds: Some(20.5),
                cpu_seconds: Some(20.25),
                tail_cpu_seconds: Some(4.5),
            }],
            finished: false,
        }
    }

    #[test]
    fn a_checkpoint_without_costs_reads_and_a_resume_keeps_the_costs_it_had() {
        let old = r#"{"job_fingerprint":"ab","shard":"s","impacts_total":2,"done":[{"index":2,"seed":99,"e_r":0.5,"n_ejected":3,"theta_e_mean_deg":null}],"finished":false}"#;
        let read: Checkpoint = serde_json::from_str(old).unwrap();
        assert_eq!(read.done[0].wall_seconds, None);
        // Rebuilt from the log (no costs): the same impact's costs come back; another
        // seed at the same index is another impact and gets none.
        let earlier = sample();
        let mut rebuilt = read.done.clone();
        ImpactDone::keep_costs(&mut rebuilt, Some(&earlier));
        assert_eq!(rebuilt[0], earlier.done[0]);
        let mut other = read.done.clone();
        other[0].seed = 100;
        ImpactDone::keep_costs(&mut other, Some(&earlier));
        assert_eq!((other[0].wall_seconds, other[0].cpu_seconds), (None, None));
    }

    #[test]
    fn round_trips() {
        let c = sample();
        let p = Path::new("x.ckpt");
        assert_eq!(Checkpoint::decode(p, &c.encode()).unwrap(), c);
    }

    #[test]
    fn every_truncation_and_every_flipped_byte_is_detected() {
        let bytes = sample().encode();
        let p = Path::new("x.ckpt");
        for n in 0..bytes.len() {
            assert!(
                Checkpoint::decode(p, &bytes[..n]).is_err(),
                "truncated to {n}"
            );
        }
        for k in 0..bytes.len() {
            let mut b = bytes.clone();
            b[k] ^= 0x01;
            assert!(Checkpoint::decode(p, &b).is_err(), "byte {k} flipped");
        }
    }
}
