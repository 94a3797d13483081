//! What a run directory holds: per shard finished / partial / left, read without
//! touching anything, and the per-ensemble table of results.

use serde::Serialize;

use super::checkpoint::{Checkpoint, ImpactDone};
use crate::log::partial_path;
use crate::rundir::{Manifest, RunDir};

/// State of one shard on disk.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShardState {
    /// The log is under its final name.
    Finished,
    /// A `.partial` log or a checkpoint exists: running now or interrupted.
    Partial,
    /// Nothing written yet.
    Left,
    /// The checkpoint cannot be read.
    Damaged,
}

#[derive(Clone, Debug, Serialize)]
pub struct ShardStatus {
    pub id: String,
    pub state: ShardState,
    pub impacts: u32,
    /// Impacts done according to the checkpoint.
    pub impacts_done: u32,
    /// Seconds since the checkpoint was last written (a running shard writes it after
    /// every impact).
    pub checkpoint_age_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    #[serde(skip)]
    pub done: Vec<ImpactDone>,
}

#[derive(Clone, Debug, Serialize)]
pub struct EnsembleStatus {
    pub id: String,
    pub impacts: u32,
    pub impacts_done: u32,
    pub shards_finished: usize,
    pub shards_partial: usize,
    pub shards_left: usize,
    pub shards_damaged: usize,
    /// Mean e_R over the impacts that rebounded.
    pub e_r_mean: Option<f64>,
    /// Impacts that rebounded (crossed z_th).
    pub rebounds: usize,
    pub n_ejected_mean: Option<f64>,
    /// Mean ejection angle over every ejected grain of the finished impacts.
    pub theta_e_mean_deg: Option<f64>,
    pub shards: Vec<ShardStatus>,
}

/// Status of every shard in the run directory, from the manifest's layout, the logs'
/// names and the checkpoints. Reads only.
pub fn collect(dir: &RunDir, manifest: &Manifest) -> Vec<EnsembleStatus> {
    manifest
        .layout
        .ensembles
        .iter()
        .map(|e| {
            let shards: Vec<ShardStatus> = e
                .shards
                .iter()
                .map(|s| shard_status(dir, &s.id, s.end - s.first))
                .collect();
            let done: Vec<&ImpactDone> = shards.iter().flat_map(|s| &s.done).collect();
            let count = |st: ShardState| shards.iter().filter(|s| s.state == st).count();
            let rebounds: Vec<f64> = done.iter().filter_map(|d| d.e_r).collect();
            let ejected: usize = done.iter().map(|d| d.n_ejected).sum();
            let theta_sum: f64 = done
                .iter()
                .filter_map(|d| d.theta_e_mean_deg.map(|t| t * d.n_ejected as f64))
                .sum();
            EnsembleStatus {
                id: e.id.clone(),
                impacts: e.impacts,
                impacts_done: done.len() as u32,
                shards_finished: count(ShardState::Finished),
                shards_partial: count(ShardState::Partial),
                shards_left: count(ShardState::Left),
                shards_damaged: count(ShardState::Damaged),
                e_r_mean: mean(&rebounds),
                rebounds: rebounds.len(),
                n_ejected_mean: (!done.is_empty()).then(|| ejected as f64 / done.len() as f64),
                theta_e_mean_deg: (ejected > 0).then(|| theta_sum / ejected as f64),
                shards,
            }
        })
        .collect()
}

fn mean(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| x.iter().sum::<f64>() / x.len() as f64)
}

fn shard_status(dir: &RunDir, id: &str, impacts: u32) -> ShardStatus {
    let log = dir.shard_log(id);
    let ckpt_path = dir.shard_checkpoint(id);
    let age = std::fs::metadata(&ckpt_path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .map(|d| d.as_secs_f64());
    let mut st = ShardStatus {
        id: id.to_string(),
        state: ShardState::Left,
        impacts,
        impacts_done: 0,
        checkpoint_age_s: age,
        error: None,
        done: Vec::new(),
    };
    match Checkpoint::read(&ckpt_path) {
        Ok(Some(c)) => {
            st.impacts_done = c.done.len() as u32;
            st.done = c.done;
        }
        Ok(None) => {}
        Err(e) => {
            st.state = ShardState::Damaged;
            st.error = Some(e.to_string());
            return st;
        }
    }
    st.state = if log.exists() {
        ShardState::Finished
    } else if partial_path(&log).exists() || st.impacts_done > 0 {
        ShardState::Partial
    } else {
        ShardState::Left
    };
    st
}

/// The per-ensemble table printed at the end of a sweep and by `splash status`.
pub fn table(ensembles: &[EnsembleStatus]) -> String {
    let opt = |x: Option<f64>, p: usize| x.map_or_else(|| "-".into(), |v| format!("{v:.p$}"));
    let w = ensembles
        .iter()
        .map(|e| e.id.len())
        .max()
        .unwrap_or(8)
        .max(8);
    let mut out = format!(
        "{:w$}  {:>9}  {:>8}  {:>8}  {:>12}  {:>14}  {:>21}\n",
        "ensemble",
        "impacts",
        "mean e_R",
        "rebounds",
        "mean ejected",
        "mean theta_E",
        "shards done/part/left"
    );
    for e in ensembles {
        out += &format!(
            "{:w$}  {:>9}  {:>8}  {:>8}  {:>12}  {:>14}  {:>21}\n",
            e.id,
            format!("{}/{}", e.impacts_done, e.impacts),
            opt(e.e_r_mean, 3),
            // e_R is the mean over the impacts whose grain rebounded; trapped ones
            // have none, so say how many it is over.
            format!("{}/{}", e.rebounds, e.impacts_done),
            opt(e.n_ejected_mean, 2),
            e.theta_e_mean_deg
                .map_or_else(|| "-".into(), |t| format!("{t:.1} deg")),
            format!(
                "{}/{}/{}{}",
                e.shards_finished,
                e.shards_partial,
                e.shards_left,
                if e.shards_damaged > 0 {
                    format!(" ({} damaged)", e.shards_damaged)
                } else {
                    String::new()
                }
            ),
        );
    }
    out
}
