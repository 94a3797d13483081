//! An ensemble, the impacts of one (bed, V_I, theta_I), the grouping of analyses into
//! ensembles, and the core means over a set of impacts that the ensemble statistics and
//! the bootstrap of the fits share.

use std::collections::BTreeMap;

use crate::analyse::impact::{Ejecta, ImpactAnalysis};
use crate::analyse::stats;

/// The impacts of one (bed, V_I, theta_I).
#[derive(Clone, Debug)]
pub struct Ensemble {
    pub bed: String,
    pub bed_kind: String,
    pub speed_m_s: f64,
    pub angle_deg: f64,
    pub impacts: Vec<ImpactAnalysis>,
}

impl Ensemble {
    pub fn id(&self) -> String {
        format!("{}_v{}_a{}", self.bed, self.speed_m_s, self.angle_deg)
    }
    /// Every ejecta's theta_E (deg), of `group` (1, 2, 3) or of all.
    pub fn ejection_angles_deg(&self, group: Option<u8>) -> Vec<f64> {
        self.impacts
            .iter()
            .flat_map(|a| a.ejecta.iter())
            .filter(|x| group.is_none_or(|g| x.group == g))
            .map(|x| x.theta_e_deg)
            .collect()
    }
    /// Every ejecta's velocity (m/s) with its group (1, 2, 3).
    pub fn velocities(&self) -> impl Iterator<Item = ([f64; 3], u8)> + '_ {
        self.impacts
            .iter()
            .flat_map(|a| a.ejecta.iter().map(|e| (e.velocity_m_s, e.group)))
    }
    /// Each splash's mean of `f` over its ejecta, splashes without ejecta left out:
    /// the per-impact values whose mean and standard error an ensemble reports.
    pub fn splash_means(&self, f: impl Fn(&Ejecta) -> f64) -> Vec<f64> {
        self.impacts
            .iter()
            .filter(|a| !a.ejecta.is_empty())
            .map(|a| a.ejecta.iter().map(&f).sum::<f64>() / a.ejecta.len() as f64)
            .collect()
    }
}

/// Groups analyses by (bed, V_I, theta_I), sorted by bed, speed, angle.
pub fn ensembles(analyses: Vec<ImpactAnalysis>, kind: impl Fn(&str) -> String) -> Vec<Ensemble> {
    let mut map: BTreeMap<(String, u64, u64), Vec<ImpactAnalysis>> = BTreeMap::new();
    for a in analyses {
        // f64 keys by their bits: the speeds and angles are the job's exact values.
        map.entry((a.bed.clone(), a.speed_m_s.to_bits(), a.angle_deg.to_bits()))
            .or_default()
            .push(a);
    }
    let mut out: Vec<Ensemble> = map
        .into_iter()
        .map(|((bed, v, th), mut impacts)| {
            impacts.sort_by_key(|a| a.impact_index);
            Ensemble {
                bed_kind: kind(&bed),
                bed,
                speed_m_s: f64::from_bits(v),
                angle_deg: f64::from_bits(th),
                impacts,
            }
        })
        .collect();
    out.sort_by(|a, b| {
        a.bed
            .cmp(&b.bed)
            .then(a.speed_m_s.total_cmp(&b.speed_m_s))
            .then(a.angle_deg.total_cmp(&b.angle_deg))
    });
    out
}

pub(super) fn mean_of<T>(items: &[T], f: impl Fn(&T) -> Option<f64>) -> Option<f64> {
    let v: Vec<f64> = items.iter().filter_map(f).collect();
    stats::mean(&v)
}

/// Means that the bootstrap recomputes on resampled impacts.
#[derive(Clone, Copy, Debug)]
pub(super) struct Core {
    pub(super) e_r_mean: Option<f64>,
    pub(super) n_mean: f64,
    pub(super) speed_mean: Option<f64>,
}

pub(super) fn core(impacts: &[&ImpactAnalysis]) -> Core {
    let e: Vec<f64> = impacts.iter().filter_map(|a| a.e_r).collect();
    let n = impacts.iter().map(|a| a.ejecta.len()).sum::<usize>();
    let speed_sum: f64 = impacts
        .iter()
        .flat_map(|a| a.ejecta.iter().map(|e| e.speed_m_s))
        .sum();
    Core {
        e_r_mean: stats::mean(&e),
        n_mean: n as f64 / impacts.len().max(1) as f64,
        speed_mean: (n > 0).then(|| speed_sum / n as f64),
    }
}

/// The paper's E_b and E_E of an ensemble from its core means.
pub(super) fn energies(c: &Core, speed: f64, mass: f64) -> (Option<f64>, Option<f64>) {
    let e_i = 0.5 * mass * speed * speed;
    let e_b = c.e_r_mean.map(|e| e_i * (1.0 - e * e));
    let e_e = c.speed_mean.map(|s| 0.5 * mass * c.n_mean * s * s);
    (e_b, e_e)
}
