//! The paper's observables per ensemble (bed, V_I, theta_I) and the fits across
//! ensembles, from per-impact analyses.
//!
//! Conventions (`docs/model.md`, "Observables, as splash-tools computes them"):
//! - e_R = |V_R| / V_I per impact; trapped impacts (no rebound) are left out of every
//!   e_R statistic and counted (`trapped`); E_b uses the mean over the others.
//! - mean n counts every impact, trapped or not.
//! - theta_E mean: the ensemble average of each splash's mean (splashes without ejecta
//!   left out), as the paper's Fig. 4 ("ensemble averages of the mean ejection angle for
//!   each splash"); the pooled mean over all grains is given too. The mean speed
//!   components of Fig. 7 are averaged the same way.
//! - E_b = E_I (1 - mean(e_R)^2) (paper, Sect. 3.1).
//! - E_E (paper) = m mean(n) mean(|V_E|)^2 / 2 (paper, Sect. 3.5), mean |V_E| pooled over
//!   the ensemble's ejecta; E_E exact = the mean over impacts of the sum of m |V_E|^2 / 2.
//!   Group energies E_E^alpha use the group's mean count per impact and pooled mean speed;
//!   shares E_R^alpha = E_E^alpha / sum_beta E_E^beta (paper, Fig. 10 caption).
//! - Velocities are normalised by sqrt(2 g H) and energies by m g H, H the threshold's
//!   height above the surface (2r for the runner's own threshold), `docs/model.md`'s reading of
//!   the paper's z_th in Figs. 7-10.
//!
//! Uncertainties: the e_R = A - B sin(theta_I) fit (paper, Eq. 7) is least squares over
//! the impacts, with standard errors from its covariance; the ejection-number law
//! (paper, Eq. 8) and E_E = r E_b are least squares over the ensembles' means, with
//! standard errors from a bootstrap over impacts within each ensemble (fixed seed
//! [`BOOTSTRAP_SEED`], [`BOOTSTRAP_REPLICATES`] replicates), as is G1's energy share
//! of each ensemble; the means of e_R, n, theta_E and |V_E| carry their standard errors
//! over impacts (splashes); distribution fits are maximum likelihood with errors from the
//! Fisher information (see [`crate::analyse::stats`]).

mod ensemble;
mod ensemble_stats;
mod fits;
mod groups;

pub use ensemble::{ensembles, Ensemble};
pub use ensemble_stats::{ensemble_stats, EnsembleStats, LateEjections, LATE_AFTER_S};
pub use fits::{
    bed_fits, law_and_energy_fits, restitution_fit, BedFits, EjectionLawFit, EnergyRatioFit, Fit,
    Param, PooledVelocities, RestitutionFit,
};
pub use groups::{equal_count_groups, g1_share_equal_counts, GroupStats};

use serde::Serialize;

use crate::analyse::stats::Histogram;
use crate::read::job::Physics;

pub const BOOTSTRAP_SEED: u64 = 20_240_501;
pub const BOOTSTRAP_REPLICATES: usize = 500;
/// Fewest G1 samples for a power-law tail fit, and fewest in its tail: the
/// maximum-likelihood exponent's error is (alpha - 1)/sqrt(n_tail), about 30 % at 10.
pub const POWER_LAW_MIN_TAIL: usize = 10;

/// Width of the bins of P(theta_E) (deg): the resolution of its peak.
pub const THETA_E_BIN_DEG: f64 = 5.0;

/// P(theta_E) over 0-90 degrees in bins of [`THETA_E_BIN_DEG`].
pub fn theta_e_histogram(thetas_deg: &[f64]) -> Histogram {
    Histogram::new(thetas_deg, 0.0, 90.0, (90.0 / THETA_E_BIN_DEG) as usize)
}

/// Normalisation of velocities (m/s) and energies (J) for a threshold H above the
/// surface.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Scales {
    pub threshold_height_m: f64,
    /// sqrt(2 g H).
    pub velocity_m_s: f64,
    /// m g H.
    pub energy_j: f64,
}

impl Scales {
    pub fn new(p: &Physics, h: f64) -> Scales {
        Scales {
            threshold_height_m: h,
            velocity_m_s: (2.0 * p.gravity_m_s2 * h).sqrt(),
            energy_j: p.mass_kg * p.gravity_m_s2 * h,
        }
    }
}

/// All the observables of a data set.
#[derive(Clone, Debug, Serialize)]
pub struct Observables {
    pub physics: Physics,
    pub scales: Scales,
    pub ensembles: Vec<EnsembleStats>,
    pub beds: Vec<BedFits>,
}

pub fn observables(ens: &[Ensemble], p: &Physics, sc: &Scales) -> Observables {
    let stats: Vec<EnsembleStats> = ens.iter().map(|e| ensemble_stats(e, p, sc)).collect();
    let mut beds: Vec<String> = ens.iter().map(|e| e.bed.clone()).collect();
    beds.dedup();
    let beds = beds
        .iter()
        .map(|b| {
            let sel: Vec<&Ensemble> = ens.iter().filter(|e| &e.bed == b).collect();
            bed_fits(b, &sel, p)
        })
        .collect();
    Observables {
        physics: *p,
        scales: *sc,
        ensembles: stats,
        beds,
    }
}

/// Hand-made analyses for the tests of this module and of the report.
#[cfg(test)]
pub(crate) mod test_support {
    use super::*;
    use crate::analyse::impact::{Ejecta, GroupSummary, ImpactAnalysis};
    use splash_format::record::StopRule;

    pub(crate) const P: Physics = Physics {
        mass_kg: 1e-4,
        radius_m: 0.005,
        gravity_m_s2: 10.0,
    };

    /// An analysis with chosen e_R and n vertical ejecta of speed 1 m/s, all in G1.
    pub(crate) fn fake(speed: f64, angle: f64, idx: u32, e_r: f64, n: usize) -> ImpactAnalysis {
        let ejecta: Vec<Ejecta> = (0..n)
            .map(|k| Ejecta {
                grain: k as u32,
                time_s: 1e-3,
                position_m: [0.0; 3],
                from_collision_m: 0.0,
                velocity_m_s: [0.0, 0.0, 1.0],
                speed_m_s: 1.0,
                theta_e_deg: 90.0,
                group: 1,
            })
            .collect();
        let mut groups: [GroupSummary; 3] = Default::default();
        groups[0] = crate::analyse::impact::summarize_group(
            &ejecta.iter().map(|e| e.velocity_m_s).collect::<Vec<_>>(),
            P.mass_kg,
        );
        crate::analyse::impact::set_shares(&mut groups);
        ImpactAnalysis {
            bed: "rp".into(),
            speed_m_s: speed,
            angle_deg: angle,
            impact_index: idx,
            seed: 0,
            surface_m: 0.1,
            z_th_m: 0.11,
            impact_time_s: Some(0.0),
            e_r: Some(e_r),
            rebound: None,
            energy_paper_j: groups[0].energy_paper_j,
            energy_exact_j: groups[0].energy_exact_j,
            energy_rotational_j: None,
            incident_lands_again_s: None,
            theta_e_mean_deg: (n > 0).then_some(90.0),
            ejection_period_s: None,
            groups_near: groups.clone(),
            groups,
            ejected_far: 0,
            ejecta,
            stop_rule: StopRule::Settled,
            end_time_s: 0.01,
            steps: 1,
            grains_left: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::groups::{g1_share_of, group_sums};
    use super::test_support::{fake, P};
    use super::*;
    use crate::analyse::impact::analyze;
    use splash_format::record::ImpactRecord;

    #[test]
    fn ejection_law_is_recovered_from_exact_ensemble_means() {
        // n = n0 (1 - e^2)(V / (zeta sqrt(g d)) - 1) with (1 - e^2) = 0.5 and speeds
        // V = k zeta sqrt(g d), where the law gives whole counts 20 (k - 1).
        let (n0, zeta) = (40.0, 20.0);
        let sqrt_gd = (10.0f64 * 0.01).sqrt();
        let e_r = 0.5f64.sqrt(); // 1 - e^2 = 0.5
        let mut analyses = Vec::new();
        let mut idx = 0;
        for &k in &[2.0, 3.0, 5.0] {
            // V / (zeta sqrt(gd)) - 1 = k - 1 -> n = 40 * 0.5 * (k - 1) = 20 (k - 1).
            let v = k * zeta * sqrt_gd;
            let n = (n0 * 0.5 * (k - 1.0)) as usize;
            for _ in 0..3 {
                analyses.push(fake(v, 90.0, idx, e_r, n));
                idx += 1;
            }
        }
        let ens = ensembles(analyses, |_| "rp".into());
        let refs: Vec<&Ensemble> = ens.iter().collect();
        let f = bed_fits("rp", &refs, &P);
        let law = f.ejection_number.done().expect("fitted");
        // Exact data: rounding only (the sqrt(0.5)^2 round trip is ~1e-16 relative).
        assert!((law.n0.value - n0).abs() < 1e-9, "n0 {}", law.n0.value);
        assert!(
            (law.zeta.value - zeta).abs() < 1e-9,
            "zeta {}",
            law.zeta.value
        );
        // Every impact of an ensemble is the same, so the bootstrap spread is zero.
        assert!(law.n0.stderr.unwrap() < 1e-9);
        // r: E_E = m n 1^2 / 2, E_b = m V^2 / 2 * 0.5: r = sum(xy)/sum(x^2).
        let r = f.energy_ratio.done().unwrap();
        let (xs, ys): (Vec<f64>, Vec<f64>) = [2.0f64, 3.0, 5.0]
            .iter()
            .map(|k| {
                let v = k * zeta * sqrt_gd;
                (0.25 * P.mass_kg * v * v, 0.5 * P.mass_kg * 20.0 * (k - 1.0))
            })
            .unzip();
        let want = xs.iter().zip(&ys).map(|(x, y)| x * y).sum::<f64>()
            / xs.iter().map(|x| x * x).sum::<f64>();
        assert!((r.r.value - want).abs() < 1e-12 * want);
        // One angle only: no restitution fit, and the reason says so.
        assert!(f.restitution_all_speeds.done().is_none());
    }

    #[test]
    fn ejection_law_with_noise_is_recovered_within_bootstrap_errors() {
        use rand::{Rng, SeedableRng};
        // Counts drawn as Poisson-like (sum of Bernoullis) around the law; 60 impacts per
        // ensemble at four speeds. The bootstrap error is checked to cover the truth at
        // 4 sigma (a false failure has ~1e-4 chance for a Gaussian estimator).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (n0, zeta) = (43.0, 26.0);
        let sqrt_gd = 0.1f64.sqrt();
        let e_r = 0.6;
        let mut analyses = Vec::new();
        let mut idx = 0;
        for &v in &[10.0, 25.0, 40.0, 55.0] {
            let mean_n = n0 * (1.0 - e_r * e_r) * (v / (zeta * sqrt_gd) - 1.0);
            for _ in 0..60 {
                let n = (0..200)
                    .filter(|_| rng.gen::<f64>() < mean_n / 200.0)
                    .count();
                analyses.push(fake(v, 60.0, idx, e_r, n));
                idx += 1;
            }
        }
        let ens = ensembles(analyses, |_| "rp".into());
        let refs: Vec<&Ensemble> = ens.iter().collect();
        let law = bed_fits("rp", &refs, &P).ejection_number;
        let law = law.done().unwrap();
        let (s0, sz) = (law.n0.stderr.unwrap(), law.zeta.stderr.unwrap());
        assert!(
            (law.n0.value - n0).abs() < 4.0 * s0,
            "n0 {} +- {s0}",
            law.n0.value
        );
        assert!(
            (law.zeta.value - zeta).abs() < 4.0 * sz,
            "zeta {} +- {sz}",
            law.zeta.value
        );
        assert!(s0 > 0.0 && s0 < 10.0);
    }

    #[test]
    fn restitution_law_recovered_from_impacts() {
        let (a, b) = (0.86, 0.60);
        let mut analyses = Vec::new();
        let mut idx = 0;
        for &th in &[10.0f64, 40.0, 60.0, 90.0] {
            for k in 0..5 {
                // Symmetric offsets around the law, so the fit is exact in the mean.
                let off = (k as f64 - 2.0) * 0.01;
                analyses.push(fake(25.0, th, idx, a - b * th.to_radians().sin() + off, 0));
                idx += 1;
            }
        }
        let ens = ensembles(analyses, |_| "rp".into());
        let refs: Vec<&Ensemble> = ens.iter().collect();
        let f = bed_fits("rp", &refs, &P);
        let r = f.restitution_by_speed[0].done().unwrap();
        assert!((r.a.value - a).abs() < 1e-12 && (r.b.value - b).abs() < 1e-12);
        assert!(r.a.stderr.unwrap() > 0.0);
        // One speed: the ejection law cannot be fitted, and says why.
        assert!(f.ejection_number.done().is_none());
    }

    #[test]
    fn hand_made_ensemble_shares_follow_the_paper_definition() {
        // Two copies of the hand-made impact of impact.rs: per group the mean count is
        // the impact's and the pooled mean speed is the impact's, so the shares equal
        // the single impact's: 9 : 0.5 : 2 (paper) and 10 : 0.5 : 2 (exact).
        let r = crate::analyse::impact::tests_support::hand_made();
        let mut b = r.clone();
        b.setup.impact_index = 1;
        let an = vec![analyze(&r, P.mass_kg), analyze(&b, P.mass_kg)];
        let ens = ensembles(an, |_| "rp".into());
        let sc = Scales::new(&P, 0.01);
        let s = ensemble_stats(&ens[0], &P, &sc);
        assert!((s.g1_energy_share.unwrap() - 9.0 / 11.5).abs() < 1e-12);
        assert!((s.g2_energy_share.unwrap() - 0.5 / 11.5).abs() < 1e-12);
        assert!((s.g1_energy_share_exact.unwrap() - 0.8).abs() < 1e-12);
        assert_eq!(s.e_r_mean, Some(0.5));
        assert_eq!(s.n_mean, 5.0);
        // E_b = E_I (1 - 0.25) with E_I = m 10^2 / 2.
        assert!((s.e_b_j.unwrap() - 0.75 * 0.5 * P.mass_kg * 100.0).abs() < 1e-15);
        // Fig. 7 scale sqrt(2 g H) = sqrt(0.2).
        assert!((sc.velocity_m_s - 0.2f64.sqrt()).abs() < 1e-15);
        // Identical impacts: every bootstrap replicate gives the same share.
        assert!(s.g1_energy_share_sem.unwrap() < 1e-12);
    }

    /// Without far ejecta the near-only share is the reported share (the same pooling);
    /// an ejection moved to the box's edge is counted apart and the groups of its
    /// impact are drawn again without it.
    #[test]
    fn far_ejecta_are_counted_apart_and_the_near_share_regroups() {
        let r = crate::analyse::impact::tests_support::hand_made();
        let mut b = r.clone();
        b.setup.impact_index = 1;
        let both = |b: &ImpactRecord| {
            let an = vec![analyze(&r, P.mass_kg), analyze(b, P.mass_kg)];
            let ens = ensembles(an, |_| "rp".into());
            ensemble_stats(&ens[0], &P, &Scales::new(&P, 0.01))
        };
        let s = both(&b);
        assert_eq!((s.ejected_far, s.far_time_median_s), (0, None));
        assert!((s.g1_energy_share_near.unwrap() - s.g1_energy_share.unwrap()).abs() < 1e-12);
        // Impact 1's last ejection (7 ms) crosses 20 cm from the collision.
        b.ejections[4].position[0] = 0.2;
        let s = both(&b);
        assert_eq!((s.ejected_far, s.far_time_median_s), (1, Some(7e-3)));
        // Impact 1 without it: period [1, 6.9] ms, G1 {2, 4}, G2 {1}, G3 {sqrt 2} m/s.
        // Pooled with impact 0: G1 4 ejecta of mean speed 3, G2 2 of 1, G3 3 of sqrt 2,
        // so E = m/2 (N/2) mean^2 gives 9 : 0.5 : 1.5.
        assert!((s.g1_energy_share_near.unwrap() - 9.0 / 11.0).abs() < 1e-12);
        // The reported share keeps every ejection, the far one too.
        assert!((s.g1_energy_share.unwrap() - 9.0 / 11.5).abs() < 1e-12);
    }

    /// Late ejections are counted from the first contact (1 ms in the hand-made impact),
    /// not from launch.
    #[test]
    fn late_ejections_are_timed_from_the_first_contact() {
        let mut r = crate::analyse::impact::tests_support::hand_made();
        r.ejections[3].time = 0.0705; // 69.5 ms after contact: late once
        r.ejections[4].time = 0.0815; // 80.5 ms after contact: late twice
        let mut early = r.clone();
        early.setup.impact_index = 1;
        early.ejections[4].time = 0.0805; // 79.5 ms after contact
        let an = vec![analyze(&r, P.mass_kg), analyze(&early, P.mass_kg)];
        let ens = ensembles(an, |_| "rp".into());
        let late = ensemble_stats(&ens[0], &P, &Scales::new(&P, 0.01)).late;
        assert_eq!(late.counts, [4, 1]);
        assert!((late.latest_s.unwrap() - 0.0805).abs() < 1e-15);
        // Speeds of the four late ones: sqrt 2 each.
        assert!((late.speed_median_m_s.unwrap() - 2f64.sqrt()).abs() < 1e-15);
    }

    /// The ejecta after the incident grain came down again are counted in the impacts
    /// where it did, and only after its landing.
    #[test]
    fn ejecta_after_the_incident_grain_lands_again_are_counted() {
        let r = crate::analyse::impact::tests_support::hand_made();
        let mut landed = analyze(&r, P.mass_kg);
        // Between the ejections at 4 and 6.9 ms: those at 6.9 and 7 ms follow it.
        landed.incident_lands_again_s = Some(0.005);
        let mut other = analyze(&r, P.mass_kg);
        other.impact_index = 1;
        let ens = ensembles(vec![landed, other], |_| "rp".into());
        let late = ensemble_stats(&ens[0], &P, &Scales::new(&P, 0.01)).late;
        assert_eq!(
            (late.incident_lands_again, late.after_incident_lands),
            (1, 2)
        );
    }

    /// The bootstrap's share formula, on all impacts once, is the share the ensemble
    /// reports; impacts that differ give the share an error.
    #[test]
    fn g1_share_from_group_sums_is_the_reported_share_and_has_an_error() {
        let r = crate::analyse::impact::tests_support::hand_made();
        let mut an = Vec::new();
        for k in 0..8 {
            let mut b = r.clone();
            b.setup.impact_index = k;
            let mut a = analyze(&b, P.mass_kg);
            // Every other impact loses its G1 ejecta.
            if k % 2 == 1 {
                a.ejecta.retain(|x| x.group != 1);
            }
            an.push(a);
        }
        let ens = ensembles(an, |_| "rp".into());
        let s = ensemble_stats(&ens[0], &P, &Scales::new(&P, 0.01));
        let per_impact = group_sums(&ens[0]);
        let all: Vec<usize> = (0..8).collect();
        let direct = g1_share_of(&per_impact, &all).unwrap();
        assert!((direct - s.g1_energy_share.unwrap()).abs() < 1e-12);
        // Half the impacts carry G1: resampling moves the share by several per cent.
        assert!(s.g1_energy_share_sem.unwrap() > 0.01);
    }
}
