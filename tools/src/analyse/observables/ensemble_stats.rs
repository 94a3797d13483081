//! Everything reported for one ensemble ([`EnsembleStats`]): e_R, n, theta_E, the
//! energies, the normalised speeds and their fits, and the late ejections.

use serde::Serialize;
use splash_format::record::StopRule;

use super::ensemble::{core, energies, mean_of, Ensemble};
use super::groups::{g1_share_of, g1_share_stderr, group_stats, normalised_component, GroupStats};
use super::{theta_e_histogram, Scales, POWER_LAW_MIN_TAIL};
use crate::analyse::impact::{Ejecta, ImpactAnalysis, FAR_FROM_COLLISION_M};
use crate::analyse::stats::{
    self, fit_gaussian, fit_lognormal, fit_power_law_tail, GaussianFit, LogNormalFit, Moments,
    PowerLawFit,
};
use crate::read::job::Physics;

/// Everything reported for one ensemble.
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleStats {
    pub id: String,
    pub bed: String,
    pub bed_kind: String,
    pub speed_m_s: f64,
    pub angle_deg: f64,
    pub impacts: usize,
    /// Impacts whose incident grain never rose back through the threshold.
    pub trapped: usize,
    pub stopped_settled: usize,
    pub stopped_time_cap: usize,
    pub e_r_mean: Option<f64>,
    pub e_r_std: Option<f64>,
    pub e_r_sem: Option<f64>,
    pub n_mean: f64,
    pub n_std: Option<f64>,
    pub n_sem: Option<f64>,
    pub ejected_total: usize,
    pub theta_e_mean_deg: Option<f64>,
    pub theta_e_std_deg: Option<f64>,
    /// theta_e_std_deg / sqrt(splashes with ejecta): the error of the ensemble's mean.
    pub theta_e_sem_deg: Option<f64>,
    pub theta_e_pooled_mean_deg: Option<f64>,
    /// Centre of the fullest 5-degree bin of P(theta_E).
    pub theta_e_peak_deg: Option<f64>,
    pub e_i_j: f64,
    pub e_b_j: Option<f64>,
    pub e_e_j: f64,
    pub e_e_exact_j: f64,
    /// Mean over impacts of the ejecta's rotational energy (J), with the friction
    /// option, and its share of their whole kinetic energy, E_rot / (E_E exact + E_rot).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_e_rotational_j: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_share: Option<f64>,
    /// E_b, E_E and E_E exact divided by m g H.
    pub e_b_norm: Option<f64>,
    pub e_e_norm: f64,
    pub e_e_exact_norm: f64,
    /// Ensemble averages of each splash's mean |V_E|, |V_E,x|, |V_E,y|, |V_E,z| over
    /// sqrt(2 g H) (paper, Fig. 7).
    pub speed_norm_mean: Option<f64>,
    pub vx_abs_norm_mean: Option<f64>,
    pub vy_abs_norm_mean: Option<f64>,
    pub vz_abs_norm_mean: Option<f64>,
    /// The error of `speed_norm_mean`: the splashes' spread / sqrt(splashes with ejecta).
    pub speed_norm_sem: Option<f64>,
    pub g1_energy_share: Option<f64>,
    /// Bootstrap error of `g1_energy_share` over the ensemble's impacts
    /// ([`BOOTSTRAP_REPLICATES`](super::BOOTSTRAP_REPLICATES) replicates, seed
    /// [`BOOTSTRAP_SEED`](super::BOOTSTRAP_SEED)).
    pub g1_energy_share_sem: Option<f64>,
    pub g2_energy_share: Option<f64>,
    pub g3_energy_share: Option<f64>,
    pub g1_energy_share_exact: Option<f64>,
    pub g2_energy_share_exact: Option<f64>,
    pub g3_energy_share_exact: Option<f64>,
    /// Ejecta that crossed z_th more than [`FAR_FROM_COLLISION_M`] from the collision
    /// (the box's edges), the median of their crossing times (s since launch), and G1's
    /// share of the paper's E_E with them left out and the groups drawn again.
    pub ejected_far: usize,
    pub far_time_median_s: Option<f64>,
    pub g1_energy_share_near: Option<f64>,
    pub late: LateEjections,
    pub groups: Vec<GroupStats>,
    /// Normalised V_E,x and V_E,y: Gaussian; V_E,z: log-normal (paper, Fig. 8).
    pub vx_norm_gaussian: Option<GaussianFit>,
    pub vy_norm_gaussian: Option<GaussianFit>,
    pub vz_norm_lognormal: Option<LogNormalFit>,
    /// Power-law tail of G1's normalised V_E,z (paper, Fig. 9).
    pub g1_vz_norm_power_law: Option<PowerLawFit>,
}

/// Bounds (s after the first contact) past which an ejection counts as late.
pub const LATE_AFTER_S: [f64; 2] = [0.06, 0.08];

/// The ensemble's late ejections, which stretch the period the timing groups divide
/// into thirds (paper, Fig. 10b,c): how many cross z_th later than each of
/// [`LATE_AFTER_S`] after the first contact, the latest crossing (s after it), and
/// the median speed of those later than the first bound (m/s); and the impacts whose
/// incident grain landed again ([`crate::analyse::landing`]) with the ejecta that
/// crossed after it, a second splash counted in the first.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LateEjections {
    pub after_s: [f64; 2],
    pub counts: [usize; 2],
    pub latest_s: Option<f64>,
    pub speed_median_m_s: Option<f64>,
    pub incident_lands_again: usize,
    pub after_incident_lands: usize,
}

fn late_ejections(e: &Ensemble) -> LateEjections {
    let since_contact: Vec<(f64, f64)> = e
        .impacts
        .iter()
        .flat_map(|a| {
            let t0 = a.impact_time_s.unwrap_or(0.0);
            a.ejecta.iter().map(move |x| (x.time_s - t0, x.speed_m_s))
        })
        .collect();
    let mut late_speeds: Vec<f64> = since_contact
        .iter()
        .filter(|(t, _)| *t > LATE_AFTER_S[0])
        .map(|x| x.1)
        .collect();
    let landed = || {
        e.impacts
            .iter()
            .filter_map(|a| a.incident_lands_again_s.map(|t| (a, t)))
    };
    LateEjections {
        after_s: LATE_AFTER_S,
        counts: LATE_AFTER_S.map(|b| since_contact.iter().filter(|(t, _)| *t > b).count()),
        latest_s: since_contact.iter().map(|x| x.0).reduce(f64::max),
        speed_median_m_s: stats::median(&mut late_speeds),
        incident_lands_again: landed().count(),
        after_incident_lands: landed()
            .map(|(a, t)| a.ejecta.iter().filter(|x| x.time_s > t).count())
            .sum(),
    }
}

pub fn ensemble_stats(e: &Ensemble, p: &Physics, sc: &Scales) -> EnsembleStats {
    let m = p.mass_kg;
    let refs: Vec<&ImpactAnalysis> = e.impacts.iter().collect();
    let c = core(&refs);
    let e_r: Vec<f64> = e.impacts.iter().filter_map(|a| a.e_r).collect();
    let er = Moments::of(&e_r);
    let n: Vec<f64> = e.impacts.iter().map(|a| a.ejecta.len() as f64).collect();
    let nm = Moments::of(&n).expect("an ensemble has impacts");
    let (theta_means, thetas) = ejection_angles(e);
    let theta = Moments::of(&theta_means);
    let speed = Moments::of(&splash_means(e, None, sc.velocity_m_s));
    let (e_b, e_e) = energies(&c, e.speed_m_s, m);
    let e_e = e_e.unwrap_or(0.0);
    let e_e_exact = mean_of(&e.impacts, |a| Some(a.energy_exact_j)).unwrap_or(0.0);
    let e_e_rot = mean_of(&e.impacts, |a| a.energy_rotational_j);
    let vs = sc.velocity_m_s;
    let comp_mean = |k: Option<usize>| component_norm_mean(e, k, vs);
    let norm = |k: usize, group: Option<u8>| normalised_component(e, k, group, vs);
    let groups = group_stats(e, m, vs);
    let share = |k: usize| groups[k].energy_share;
    let share_x = |k: usize| groups[k].energy_share_exact;
    EnsembleStats {
        id: e.id(),
        bed: e.bed.clone(),
        bed_kind: e.bed_kind.clone(),
        speed_m_s: e.speed_m_s,
        angle_deg: e.angle_deg,
        impacts: e.impacts.len(),
        trapped: e.impacts.iter().filter(|a| a.e_r.is_none()).count(),
        stopped_settled: stopped_by(e, StopRule::Settled),
        stopped_time_cap: stopped_by(e, StopRule::TimeCap),
        e_r_mean: er.map(|x| x.mean),
        e_r_std: er.and_then(|x| x.std),
        e_r_sem: er.and_then(|x| x.sem),
        n_mean: nm.mean,
        n_std: nm.std,
        n_sem: nm.sem,
        ejected_total: thetas.len(),
        theta_e_mean_deg: theta.map(|t| t.mean),
        theta_e_std_deg: theta.and_then(|t| t.std),
        theta_e_sem_deg: theta.and_then(|t| t.sem),
        theta_e_pooled_mean_deg: stats::mean(&thetas),
        theta_e_peak_deg: theta_e_histogram(&thetas).peak(),
        e_i_j: 0.5 * m * e.speed_m_s * e.speed_m_s,
        e_b_j: e_b,
        e_e_j: e_e,
        e_e_exact_j: e_e_exact,
        e_e_rotational_j: e_e_rot,
        rotational_share: e_e_rot
            .filter(|r| e_e_exact + r > 0.0)
            .map(|r| r / (e_e_exact + r)),
        e_b_norm: e_b.map(|x| x / sc.energy_j),
        e_e_norm: e_e / sc.energy_j,
        e_e_exact_norm: e_e_exact / sc.energy_j,
        speed_norm_mean: speed.map(|s| s.mean),
        vx_abs_norm_mean: comp_mean(Some(0)),
        vy_abs_norm_mean: comp_mean(Some(1)),
        vz_abs_norm_mean: comp_mean(Some(2)),
        speed_norm_sem: speed.and_then(|s| s.sem),
        g1_energy_share: share(0),
        g1_energy_share_sem: g1_share_stderr(e),
        g2_energy_share: share(1),
        g3_energy_share: share(2),
        g1_energy_share_exact: share_x(0),
        g2_energy_share_exact: share_x(1),
        g3_energy_share_exact: share_x(2),
        ejected_far: e.impacts.iter().map(|a| a.ejected_far).sum(),
        far_time_median_s: far_time_median(e),
        g1_energy_share_near: g1_share_near(e),
        late: late_ejections(e),
        vx_norm_gaussian: fit_gaussian(&norm(0, None)),
        vy_norm_gaussian: fit_gaussian(&norm(1, None)),
        vz_norm_lognormal: fit_lognormal(&norm(2, None)),
        g1_vz_norm_power_law: fit_power_law_tail(&norm(2, Some(1)), POWER_LAW_MIN_TAIL),
        groups,
    }
}

/// The median crossing time of the ensemble's ejecta far from the collision.
fn far_time_median(e: &Ensemble) -> Option<f64> {
    let mut t: Vec<f64> = e
        .impacts
        .iter()
        .flat_map(|a| &a.ejecta)
        .filter(|x| x.from_collision_m > FAR_FROM_COLLISION_M)
        .map(|x| x.time_s)
        .collect();
    stats::median(&mut t)
}

/// G1's share of the paper's E_E over the ensemble from each impact's groups without
/// its far ejecta, pooled as [`g1_share_of`] pools the reported share.
fn g1_share_near(e: &Ensemble) -> Option<f64> {
    let per_impact: Vec<[(usize, f64); 3]> = e
        .impacts
        .iter()
        .map(|a| {
            a.groups_near
                .each_ref()
                .map(|g| (g.count, g.count as f64 * g.speed_mean_m_s.unwrap_or(0.0)))
        })
        .collect();
    let all: Vec<usize> = (0..per_impact.len()).collect();
    g1_share_of(&per_impact, &all)
}

/// Each splash's mean ejection angle, and every ejected grain's angle (deg).
fn ejection_angles(e: &Ensemble) -> (Vec<f64>, Vec<f64>) {
    let theta_means: Vec<f64> = e
        .impacts
        .iter()
        .filter_map(|a| a.theta_e_mean_deg)
        .collect();
    (theta_means, e.ejection_angles_deg(None))
}

/// How many of the ensemble's impacts ended by `rule`.
fn stopped_by(e: &Ensemble, rule: StopRule) -> usize {
    e.impacts.iter().filter(|a| a.stop_rule == rule).count()
}

/// Each splash's mean |V_E,k| (or |V_E| for `None`) divided by `vs`, splashes without
/// ejecta left out.
fn splash_means(e: &Ensemble, k: Option<usize>, vs: f64) -> Vec<f64> {
    let speed = |x: &Ejecta| match k {
        Some(k) => x.velocity_m_s[k].abs(),
        None => x.speed_m_s,
    };
    e.splash_means(speed).into_iter().map(|m| m / vs).collect()
}

/// Mean over the splashes of [`splash_means`].
fn component_norm_mean(e: &Ensemble, k: Option<usize>, vs: f64) -> Option<f64> {
    stats::mean(&splash_means(e, k, vs))
}
