//! What a run directory holds: per shard finished / partial / left, read without
//! touching anything, the per-ensemble table of results, and what the impacts cost and
//! the rest will.

use serde::Serialize;

use crate::checkpoint::{Checkpoint, ImpactDone};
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
    /// Finished impacts whose checkpoint entry holds the CPU seconds of the thread that
    /// ran them (not those resumed from a saved state, nor those checkpointed before
    /// costs were recorded), and those seconds' sum.
    pub impacts_costed: usize,
    pub cpu_seconds: f64,
    /// Of the costed impacts those whose entry also holds the CPU seconds after their
    /// last ejection: both sums over them.
    pub tail_cpu: TailCpu,
    pub shards: Vec<ShardStatus>,
}

impl EnsembleStatus {
    /// Mean CPU seconds per impact, over the impacts that have them.
    pub fn cpu_seconds_per_impact(&self) -> Option<f64> {
        (self.impacts_costed > 0).then(|| self.cpu_seconds / self.impacts_costed as f64)
    }
}

/// The CPU seconds after the impacts' last ejections, against all of theirs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TailCpu {
    pub impacts: usize,
    pub cpu_seconds: f64,
    pub tail_cpu_seconds: f64,
}

impl TailCpu {
    /// Sums the entries that have both costs.
    fn of<'a>(done: impl Iterator<Item = &'a ImpactDone>) -> TailCpu {
        done.fold(TailCpu::default(), |t, d| {
            match (d.cpu_seconds, d.tail_cpu_seconds) {
                (Some(all), Some(tail)) => TailCpu {
                    impacts: t.impacts + 1,
                    cpu_seconds: t.cpu_seconds + all,
                    tail_cpu_seconds: t.tail_cpu_seconds + tail,
                },
                _ => t,
            }
        })
    }

    fn add(self, o: TailCpu) -> TailCpu {
        TailCpu {
            impacts: self.impacts + o.impacts,
            cpu_seconds: self.cpu_seconds + o.cpu_seconds,
            tail_cpu_seconds: self.tail_cpu_seconds + o.tail_cpu_seconds,
        }
    }
}

/// What the finished impacts cost, and the estimate for the rest at each ensemble's own
/// mean CPU seconds per impact (ensembles differ by 20x in cost, so one mean would not do).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CostEstimate {
    pub impacts_costed: usize,
    pub cpu_hours_costed: f64,
    pub impacts_left: u32,
    /// Core-hours for the impacts left in the ensembles that have costs.
    pub cpu_hours_left: f64,
    /// Impacts left in ensembles with no costed impact yet: not in `cpu_hours_left`.
    pub impacts_left_unestimated: u32,
    /// The CPU after the last ejections, over every ensemble.
    pub tail: TailCpu,
}

pub fn cost_estimate(ensembles: &[EnsembleStatus]) -> CostEstimate {
    let mut c = CostEstimate {
        impacts_costed: 0,
        cpu_hours_costed: 0.0,
        impacts_left: 0,
        cpu_hours_left: 0.0,
        impacts_left_unestimated: 0,
        tail: TailCpu::default(),
    };
    for e in ensembles {
        let left = e.impacts.saturating_sub(e.impacts_done);
        c.impacts_costed += e.impacts_costed;
        c.cpu_hours_costed += e.cpu_seconds / 3600.0;
        c.impacts_left += left;
        c.tail = c.tail.add(e.tail_cpu);
        match e.cpu_seconds_per_impact() {
            Some(s) => c.cpu_hours_left += f64::from(left) * s / 3600.0,
            None => c.impacts_left_unestimated += left,
        }
    }
    c
}

impl CostEstimate {
    /// One line for `splash status`.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "cost: {} impacts with recorded CPU time took {:.2} core-hours",
            self.impacts_costed, self.cpu_hours_costed
        );
        if self.tail.impacts > 0 {
            s += &format!(
                " ({:.1} % of the CPU of {} of them after their last ejection)",
                100.0 * self.tail.tail_cpu_seconds / self.tail.cpu_seconds.max(f64::MIN_POSITIVE),
                self.tail.impacts
            );
        }
        if self.impacts_left > 0 && self.impacts_left == self.impacts_left_unestimated {
            s += &format!(
                "; no estimate for the {} left until an impact has finished",
                self.impacts_left
            );
        } else if self.impacts_left > 0 {
            s += &format!(
                "; the {} left take about {:.1} core-hours more at each ensemble's mean",
                self.impacts_left - self.impacts_left_unestimated,
                self.cpu_hours_left
            );
            if self.impacts_left_unestimated > 0 {
                s += &format!(
                    " ({} more in ensembles with no recorded cost yet)",
                    self.impacts_left_unestimated
                );
            }
        }
        s
    }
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
            let costs: Vec<f64> = done.iter().filter_map(|d| d.cpu_seconds).collect();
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
                impacts_costed: costs.len(),
                cpu_seconds: costs.iter().sum(),
                tail_cpu: TailCpu::of(done.iter().copied()),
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
        "{:w$}  {:>9}  {:>8}  {:>8}  {:>12}  {:>14}  {:>12}  {:>21}\n",
        "ensemble",
        "impacts",
        "mean e_R",
        "rebounds",
        "mean ejected",
        "mean theta_E",
        "CPU s/impact",
        "shards done/part/left"
    );
    for e in ensembles {
        out += &format!(
            "{:w$}  {:>9}  {:>8}  {:>8}  {:>12}  {:>14}  {:>12}  {:>21}\n",
            e.id,
            format!("{}/{}", e.impacts_done, e.impacts),
            opt(e.e_r_mean, 3),
            // e_R is the mean over the impacts whose grain rebounded; trapped ones
            // have none, so say how many it is over.
            format!("{}/{}", e.rebounds, e.impacts_done),
            opt(e.n_ejected_mean, 2),
            e.theta_e_mean_deg
                .map_or_else(|| "-".into(), |t| format!("{t:.1} deg")),
            opt(e.cpu_seconds_per_impact(), 1),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn ensemble(impacts: u32, done: u32, costed: usize, cpu: f64) -> EnsembleStatus {
        EnsembleStatus {
            id: "e".into(),
            impacts,
            impacts_done: done,
            shards_finished: 0,
            shards_partial: 0,
            shards_left: 0,
            shards_damaged: 0,
            e_r_mean: None,
            rebounds: 0,
            n_ejected_mean: None,
            theta_e_mean_deg: None,
            impacts_costed: costed,
            cpu_seconds: cpu,
            tail_cpu: TailCpu::default(),
            shards: Vec::new(),
        }
    }

    /// The share after the last ejection is taken over the impacts that have both
    /// costs, pooled over ensembles (a CPU-weighted share, not a mean of shares).
    #[test]
    fn the_tail_share_pools_the_impacts_with_both_costs() {
        let done = |cpu: Option<f64>, tail: Option<f64>| ImpactDone {
            index: 0,
            seed: 0,
            e_r: None,
            n_ejected: 0,
            theta_e_mean_deg: None,
            wall_seconds: None,
            cpu_seconds: cpu,
            tail_cpu_seconds: tail,
        };
        let a = [done(Some(10.0), Some(1.0)), done(Some(5.0), None)];
        let b = [done(Some(30.0), Some(3.0)), done(None, None)];
        let mut e = [ensemble(2, 2, 2, 15.0), ensemble(2, 2, 1, 30.0)];
        e[0].tail_cpu = TailCpu::of(a.iter());
        e[1].tail_cpu = TailCpu::of(b.iter());
        let c = cost_estimate(&e);
        assert_eq!(c.tail.impacts, 2);
        // (1 + 3) / (10 + 30): the impact without a tail cost counts in neither sum.
        assert!(c
            .describe()
            .contains("(10.0 % of the CPU of 2 of them after their last ejection)"));
    }

    /// Each ensemble's impacts left are priced at its own mean; an ensemble without
    /// costs is counted apart, not priced at another's.
    #[test]
    fn the_estimate_prices_each_ensemble_at_its_own_mean() {
        let c = cost_estimate(&[
            ensemble(100, 50, 10, 36.0),    // 3.6 s each, 50 left: 180 s
            ensemble(100, 40, 20, 1440.0),  // 72 s each, 60 left: 4,320 s
            ensemble(100, 10, 0, 0.0),      // 90 left, no cost yet
            ensemble(100, 100, 100, 360.0), // finished
        ]);
        assert_eq!(c.impacts_costed, 130);
        // Sums and quotients of a few exact values: rounding only.
        assert!((c.cpu_hours_costed - (36.0 + 1440.0 + 360.0) / 3600.0).abs() < 1e-12);
        assert_eq!(c.impacts_left, 200);
        assert!((c.cpu_hours_left - 4500.0 / 3600.0).abs() < 1e-12);
        assert_eq!(c.impacts_left_unestimated, 90);
        assert!(c
            .describe()
            .contains("the 110 left take about 1.2 core-hours more"));
        assert!(c
            .describe()
            .contains("(90 more in ensembles with no recorded cost yet)"));
    }

    /// Before any impact has a cost, the line says there is no estimate yet rather
    /// than pricing "the 0 left" at 0.0 core-hours.
    #[test]
    fn with_nothing_costed_the_estimate_waits() {
        let line = cost_estimate(&[ensemble(4, 0, 0, 0.0), ensemble(4, 0, 0, 0.0)]).describe();
        assert_eq!(
            line,
            "cost: 0 impacts with recorded CPU time took 0.00 core-hours; no estimate for \
             the 8 left until an impact has finished"
        );
    }
}
