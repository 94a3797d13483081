//! The three timing groups of an ensemble's ejecta (paper, Fig. 10): each group's
//! figures ([`GroupStats`]) and G1's share of the ejected energy, pooled, with its
//! bootstrap error, without the far ejecta and with equal-count groups.

use serde::Serialize;

use super::ensemble::{mean_of, Ensemble};
use super::{BOOTSTRAP_REPLICATES, BOOTSTRAP_SEED};
use crate::analyse::impact::{Ejecta, ImpactAnalysis};
use crate::analyse::stats::{self, fit_gaussian, fit_lognormal, GaussianFit, LogNormalFit};

/// Per-group figures of one ensemble.
#[derive(Clone, Debug, Serialize)]
pub struct GroupStats {
    pub group: u8,
    pub n_mean: f64,
    pub theta_e_mean_deg: Option<f64>,
    pub speed_mean_m_s: Option<f64>,
    /// m mean(n^alpha) mean(|V^alpha|)^2 / 2 (J).
    pub energy_paper_j: f64,
    /// Mean over impacts of the group's sum of m |V|^2 / 2 (J).
    pub energy_exact_j: f64,
    pub energy_share: Option<f64>,
    pub energy_share_exact: Option<f64>,
    /// Fits of the group's normalised velocity components.
    pub vx_norm_gaussian: Option<GaussianFit>,
    pub vy_norm_gaussian: Option<GaussianFit>,
    pub vz_norm_lognormal: Option<LogNormalFit>,
}

/// G1's share of the paper's E_E (paper, Fig. 10 caption) from per-impact sums: each
/// group's count and speed sum, `[(count, speed sum); 3]` per impact.
pub(super) fn g1_share_of(per_impact: &[[(usize, f64); 3]], picks: &[usize]) -> Option<f64> {
    let mut sums = [(0usize, 0.0f64); 3];
    for &i in picks {
        for (acc, (n, s)) in sums.iter_mut().zip(per_impact[i]) {
            acc.0 += n;
            acc.1 += s;
        }
    }
    // E^alpha = m mean(n^alpha) mean(|V^alpha|)^2 / 2 = m S^2 / (2 N N_impacts) for a
    // group of N ejecta with speed sum S; m and N_impacts cancel in the share.
    let energy = |(n, s): (usize, f64)| if n > 0 { s * s / n as f64 } else { 0.0 };
    let total: f64 = sums.iter().map(|&g| energy(g)).sum();
    (total > 0.0).then(|| energy(sums[0]) / total)
}

/// Each impact's (count, speed sum) of its ejecta in G1, G2 and G3.
pub(super) fn group_sums(e: &Ensemble) -> Vec<[(usize, f64); 3]> {
    e.impacts
        .iter()
        .map(|a| {
            let mut g = [(0usize, 0.0f64); 3];
            for x in &a.ejecta {
                let k = usize::from(x.group) - 1;
                g[k].0 += 1;
                g[k].1 += x.speed_m_s;
            }
            g
        })
        .collect()
}

/// The timing group (1, 2, 3) of each of an impact's ejecta when the groups hold equal
/// numbers (the k-th of n ejecta by crossing time is in group 1 + floor(3k / n)), the
/// reading of the groups that the paper's n^alpha ≈ n / 3 (Sect. 3.5) implies.
pub fn equal_count_groups(a: &ImpactAnalysis) -> Vec<u8> {
    let n = a.ejecta.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| a.ejecta[i].time_s.total_cmp(&a.ejecta[j].time_s));
    let mut g = vec![0u8; n];
    for (rank, &i) in order.iter().enumerate() {
        g[i] = 1 + (3 * rank / n) as u8;
    }
    g
}

/// G1's share of the paper's E_E over the ensemble with equal-count groups
/// ([`equal_count_groups`]), pooled as the reported share is.
pub fn g1_share_equal_counts(e: &Ensemble) -> Option<f64> {
    let per_impact: Vec<[(usize, f64); 3]> = e
        .impacts
        .iter()
        .map(|a| {
            let mut g = [(0usize, 0.0f64); 3];
            for (x, k) in a.ejecta.iter().zip(equal_count_groups(a)) {
                let k = usize::from(k) - 1;
                g[k].0 += 1;
                g[k].1 += x.speed_m_s;
            }
            g
        })
        .collect();
    let all: Vec<usize> = (0..per_impact.len()).collect();
    g1_share_of(&per_impact, &all)
}

/// Bootstrap standard error of G1's energy share over the ensemble's impacts.
pub(super) fn g1_share_stderr(e: &Ensemble) -> Option<f64> {
    let per_impact = group_sums(e);
    let (se, _) = stats::bootstrap_stderr(
        &[per_impact.len()],
        BOOTSTRAP_REPLICATES,
        BOOTSTRAP_SEED,
        |picks| g1_share_of(&per_impact, &picks[0]),
    );
    se
}

/// Velocity component `k` of every ejected grain (of `group`, or all) divided by `vs`.
pub(super) fn normalised_component(e: &Ensemble, k: usize, group: Option<u8>, vs: f64) -> Vec<f64> {
    e.velocities()
        .filter(|(_, g)| group.is_none_or(|want| *g == want))
        .map(|(v, _)| v[k] / vs)
        .collect()
}

/// The three timing groups' figures, with each group's share of the ejected energy.
pub(super) fn group_stats(e: &Ensemble, m: f64, vs: f64) -> Vec<GroupStats> {
    let mut groups: Vec<GroupStats> = (1..=3u8).map(|g| one_group(e, g, m, vs)).collect();
    let tp: f64 = groups.iter().map(|g| g.energy_paper_j).sum();
    let te: f64 = groups.iter().map(|g| g.energy_exact_j).sum();
    for g in &mut groups {
        g.energy_share = (tp > 0.0).then(|| g.energy_paper_j / tp);
        g.energy_share_exact = (te > 0.0).then(|| g.energy_exact_j / te);
    }
    groups
}

/// Group `g`'s figures; the energy shares are filled in by [`group_stats`].
fn one_group(e: &Ensemble, g: u8, m: f64, vs: f64) -> GroupStats {
    let impacts = e.impacts.len() as f64;
    let of_group = |f: fn(&Ejecta) -> f64| -> Vec<f64> {
        e.impacts
            .iter()
            .flat_map(|a| a.ejecta.iter().filter(|x| x.group == g).map(f))
            .collect()
    };
    let speeds = of_group(|x| x.speed_m_s);
    let angles = of_group(|x| x.theta_e_deg);
    let n_mean = speeds.len() as f64 / impacts;
    let speed_mean = stats::mean(&speeds);
    let norm = |k: usize| normalised_component(e, k, Some(g), vs);
    GroupStats {
        group: g,
        n_mean,
        theta_e_mean_deg: stats::mean(&angles),
        speed_mean_m_s: speed_mean,
        energy_paper_j: speed_mean.map_or(0.0, |s| 0.5 * m * n_mean * s * s),
        energy_exact_j: mean_of(&e.impacts, |a| {
            Some(a.groups[usize::from(g) - 1].energy_exact_j)
        })
        .unwrap_or(0.0),
        energy_share: None,
        energy_share_exact: None,
        vx_norm_gaussian: fit_gaussian(&norm(0)),
        vy_norm_gaussian: fit_gaussian(&norm(1)),
        vz_norm_lognormal: fit_lognormal(&norm(2)),
    }
}
