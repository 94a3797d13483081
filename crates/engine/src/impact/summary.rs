//! What `splash impact` prints of one record: e_R, the ejections and their timing
//! groups, the cost.

use crate::impact::record::{timing_groups, ImpactCost, ImpactRecord, StopRule};
use glam::DVec3;
use serde::Serialize;

/// Summary figures of one record (what `splash impact` prints).
#[derive(Clone, Debug, Serialize)]
pub struct ImpactSummary {
    pub e_r: Option<f64>,
    pub n_ejected: usize,
    pub theta_e_mean_deg: Option<f64>,
    /// Kinetic energy of the ejected grains at ejection (J) (exact sum).
    pub e_e: f64,
    /// E_b = E_I (1 - e_R^2) (J).
    pub e_b: Option<f64>,
    pub group_counts: [usize; 3],
    /// Share of the ejected kinetic energy (exact sums) in G1, G2, G3.
    pub group_energy_shares: [f64; 3],
    pub impact_time: Option<f64>,
    pub simulated_time: f64,
    pub steps: u64,
    pub wall_seconds: f64,
    pub list_builds: u64,
    pub mean_active_grains: f64,
    pub stop_rule: StopRule,
    pub grains_left: u32,
    pub z_th: f64,
}

/// The summary of `record` with its `cost`, for grains of mass `mass` (kg).
pub fn summarize(record: &ImpactRecord, cost: &ImpactCost, mass: f64) -> ImpactSummary {
    let v_i = record.setup.speed;
    let e_i = 0.5 * mass * v_i * v_i;
    let e_r = record
        .rebound
        .map(|r| DVec3::from(r.velocity).length() / v_i);
    let angle = |v: DVec3| (v.truncate().length() / v.length()).acos().to_degrees();
    let n = record.ejections.len();
    let theta = (n > 0).then(|| {
        record
            .ejections
            .iter()
            .map(|e| angle(DVec3::from(e.velocity)))
            .sum::<f64>()
            / n as f64
    });
    let groups = timing_groups(record);
    let mut counts = [0usize; 3];
    let mut energy = [0.0f64; 3];
    for (e, &gi) in record.ejections.iter().zip(&groups) {
        counts[gi] += 1;
        energy[gi] += 0.5 * mass * DVec3::from(e.velocity).length_squared();
    }
    let e_e: f64 = energy.iter().sum();
    ImpactSummary {
        e_r,
        n_ejected: n,
        theta_e_mean_deg: theta,
        e_e,
        e_b: e_r.map(|e| e_i * (1.0 - e * e)),
        group_counts: counts,
        group_energy_shares: energy.map(|x| if e_e > 0.0 { x / e_e } else { 0.0 }),
        impact_time: record.impact_time,
        simulated_time: record.end_time,
        steps: record.steps,
        wall_seconds: cost.wall_seconds,
        list_builds: cost.list_builds,
        mean_active_grains: record.mean_active_grains,
        stop_rule: record.stop_rule,
        grains_left: record.grains_left,
        z_th: record.setup.z_th,
    }
}
