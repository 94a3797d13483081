//! The fits of one bed across its ensembles: the restitution law (paper, Eq. 7), the
//! ejection-number law (Eq. 8) and the energy ratio E_E = r E_b (Fig. 10a) with
//! bootstrap errors, and the pooled ejection velocities.

use serde::Serialize;

use super::ensemble::{core, energies, Ensemble};
use super::{theta_e_histogram, BOOTSTRAP_REPLICATES, BOOTSTRAP_SEED};
use crate::analyse::impact::ImpactAnalysis;
use crate::analyse::stats::{
    self, fit_gaussian, fit_lognormal, GaussianFit, Histogram, LogNormalFit,
};
use crate::read::job::Physics;

/// A fitted parameter with its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Param {
    pub value: f64,
    pub stderr: Option<f64>,
}

/// e_R = a - b sin(theta_I) (paper, Eq. 7) over the impacts of one bed at one V_I (or all
/// V_I when `speed_m_s` is `None`).
#[derive(Clone, Debug, Serialize)]
pub struct RestitutionFit {
    pub speed_m_s: Option<f64>,
    pub a: Param,
    pub b: Param,
    pub impacts: usize,
    pub angles: usize,
    pub rms_residual: f64,
    pub method: &'static str,
}

/// n = n0 (1 - e_R^2) (V_I / (zeta sqrt(g d)) - 1) (paper, Eq. 8): with
/// y = mean(n) / (1 - mean(e_R)^2) it is the line y = n0 / (zeta sqrt(g d)) V_I - n0.
#[derive(Clone, Debug, Serialize)]
pub struct EjectionLawFit {
    pub n0: Param,
    pub zeta: Param,
    pub ensembles: usize,
    pub speeds: usize,
    pub bootstrap_replicates_used: usize,
    pub method: &'static str,
}

/// E_E = r E_b through the origin over the ensembles (paper, Fig. 10a).
#[derive(Clone, Debug, Serialize)]
pub struct EnergyRatioFit {
    /// With the paper's E_E.
    pub r: Param,
    /// With the exact sums.
    pub r_exact: Param,
    /// With the exact sums and the ejecta's rotational energy (the friction option).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r_total: Option<Param>,
    pub ensembles: usize,
    pub bootstrap_replicates_used: usize,
    pub method: &'static str,
}

/// A fit that could not be made, and why.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Fit<T> {
    Done(T),
    NotFitted { not_fitted: String },
}

impl<T> Fit<T> {
    pub fn done(&self) -> Option<&T> {
        match self {
            Fit::Done(t) => Some(t),
            Fit::NotFitted { .. } => None,
        }
    }
    fn no(why: impl Into<String>) -> Fit<T> {
        Fit::NotFitted {
            not_fitted: why.into(),
        }
    }
}

/// Pooled fits of one bed's ejecta over all its ensembles (for the splash function).
#[derive(Clone, Debug, Serialize)]
pub struct PooledVelocities {
    pub samples: usize,
    /// In m/s (not normalised).
    pub vx_gaussian_m_s: Option<GaussianFit>,
    pub vy_gaussian_m_s: Option<GaussianFit>,
    /// ln of V_E,z in m/s.
    pub vz_lognormal_m_s: Option<LogNormalFit>,
    pub theta_e_mean_deg: Option<f64>,
    pub theta_e_std_deg: Option<f64>,
    pub theta_e_histogram: Histogram,
}

/// The fits of one bed across its ensembles.
#[derive(Clone, Debug, Serialize)]
pub struct BedFits {
    pub bed: String,
    pub bed_kind: String,
    pub restitution_by_speed: Vec<Fit<RestitutionFit>>,
    pub restitution_all_speeds: Fit<RestitutionFit>,
    pub ejection_number: Fit<EjectionLawFit>,
    pub energy_ratio: Fit<EnergyRatioFit>,
    pub pooled: PooledVelocities,
}

/// e_R = A - B sin theta_I (paper, Eq. 7) over the impacts of `ens`, labelled with
/// `speed` (None: all speeds).
pub fn restitution_fit(ens: &[&Ensemble], speed: Option<f64>) -> Fit<RestitutionFit> {
    let mut x = Vec::new();
    let mut y = Vec::new();
    let mut angles: Vec<u64> = Vec::new();
    for e in ens {
        for a in &e.impacts {
            if let Some(er) = a.e_r {
                x.push(e.angle_deg.to_radians().sin());
                y.push(er);
            }
        }
        angles.push(e.angle_deg.to_bits());
    }
    angles.sort_unstable();
    angles.dedup();
    if angles.len() < 2 {
        return Fit::no("needs two angles");
    }
    match stats::fit_line(&x, &y) {
        None => Fit::no("needs rebounds at two angles"),
        Some(f) => Fit::Done(RestitutionFit {
            speed_m_s: speed,
            a: Param {
                value: f.intercept,
                stderr: f.intercept_stderr,
            },
            b: Param {
                value: -f.slope,
                stderr: f.slope_stderr,
            },
            impacts: f.points,
            angles: angles.len(),
            rms_residual: f.rms_residual,
            method:
                "least squares over impacts (trapped left out); standard errors from the covariance",
        }),
    }
}

/// Fits of the ejection law and the energy ratio on a set of ensembles whose impacts are
/// chosen by `picks` (all of them, or a bootstrap resample).
/// The ejection-number law (n0, zeta) and r with the paper's E_E, the exact sums and
/// (with the friction option) the exact sums plus the ejecta's rotational energy.
type LawFits = (Option<(f64, f64)>, Option<f64>, Option<f64>, Option<f64>);

fn law_fits(ens: &[&Ensemble], picks: Option<&[Vec<usize>]>, p: &Physics) -> LawFits {
    let sqrt_gd = (p.gravity_m_s2 * p.diameter_m()).sqrt();
    let (mut vs, mut ys, mut eb, mut ee, mut eex) = (vec![], vec![], vec![], vec![], vec![]);
    let mut etot = vec![];
    let mut rotating = false;
    for (k, e) in ens.iter().enumerate() {
        let chosen: Vec<&ImpactAnalysis> = match picks {
            Some(p) => p[k].iter().map(|&i| &e.impacts[i]).collect(),
            None => e.impacts.iter().collect(),
        };
        let c = core(&chosen);
        let (b, ej) = energies(&c, e.speed_m_s, p.mass_kg);
        if let Some(er) = c.e_r_mean {
            let f = 1.0 - er * er;
            if f > 0.0 {
                vs.push(e.speed_m_s);
                ys.push(c.n_mean / f);
            }
        }
        if let Some(b) = b {
            eb.push(b);
            ee.push(ej.unwrap_or(0.0));
            let exact = stats::mean(&chosen.iter().map(|a| a.energy_exact_j).collect::<Vec<_>>());
            eex.push(exact.unwrap_or(0.0));
            let rot: Vec<f64> = chosen
                .iter()
                .filter_map(|a| a.energy_rotational_j)
                .collect();
            rotating |= !rot.is_empty();
            etot.push(exact.unwrap_or(0.0) + stats::mean(&rot).unwrap_or(0.0));
        }
    }
    let law = stats::fit_line(&vs, &ys).and_then(|f| {
        let n0 = -f.intercept;
        let zeta = n0 / (f.slope * sqrt_gd);
        (n0.is_finite() && zeta.is_finite()).then_some((n0, zeta))
    });
    let r = stats::fit_proportional(&eb, &ee).map(|x| x.0);
    let r_exact = stats::fit_proportional(&eb, &eex).map(|x| x.0);
    let r_total = if rotating {
        stats::fit_proportional(&eb, &etot).map(|x| x.0)
    } else {
        None
    };
    (law, r, r_exact, r_total)
}

/// The fits of one bed's ensembles: the restitution law per speed and over all speeds,
/// the ejection law, the energy ratio and the pooled ejection velocities.
pub fn bed_fits(bed: &str, ens: &[&Ensemble], p: &Physics) -> BedFits {
    let mut speeds: Vec<f64> = ens.iter().map(|e| e.speed_m_s).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let (ejection_number, energy_ratio) = law_and_energy_fits(ens, p, speeds.len());
    BedFits {
        bed: bed.to_string(),
        bed_kind: ens.first().map(|e| e.bed_kind.clone()).unwrap_or_default(),
        restitution_by_speed: restitution_by_speed(ens, &speeds),
        restitution_all_speeds: restitution_fit(ens, None),
        ejection_number,
        energy_ratio,
        pooled: pooled_velocities(ens),
    }
}

/// e_R = A - B sin theta_I fitted at each of `speeds` on that speed's ensembles alone.
fn restitution_by_speed(ens: &[&Ensemble], speeds: &[f64]) -> Vec<Fit<RestitutionFit>> {
    speeds
        .iter()
        .map(|&v| {
            let sel: Vec<&Ensemble> = ens.iter().copied().filter(|e| e.speed_m_s == v).collect();
            match restitution_fit(&sel, Some(v)) {
                Fit::NotFitted { not_fitted } => Fit::no(format!("V_I = {v} m/s: {not_fitted}")),
                f => f,
            }
        })
        .collect()
}

const LAW_METHOD: &str = "least squares over the ensembles' means; standard errors from a bootstrap over impacts within each ensemble";

/// The ejection law (paper, Eq. 8) and the energy ratio E_E = r E_b (Fig. 10a) over
/// the ensembles of `speeds` distinct incident speeds, each with bootstrap errors.
pub fn law_and_energy_fits(
    ens: &[&Ensemble],
    p: &Physics,
    speeds: usize,
) -> (Fit<EjectionLawFit>, Fit<EnergyRatioFit>) {
    let (law, r, r_exact, r_total) = law_fits(ens, None, p);
    let (errs, used) = law_fit_stderrs(ens, p, r_total.is_some());
    let ejection_number = match law {
        _ if speeds < 2 => Fit::no("needs two speeds"),
        None => Fit::no("the ensembles' means do not determine a line"),
        Some((n0, zeta)) => Fit::Done(EjectionLawFit {
            n0: Param {
                value: n0,
                stderr: errs[0],
            },
            zeta: Param {
                value: zeta,
                stderr: errs[1],
            },
            ensembles: ens.len(),
            speeds,
            bootstrap_replicates_used: used[0].min(used[1]),
            method: LAW_METHOD,
        }),
    };
    let energy_ratio = match (r, r_exact) {
        _ if ens.len() < 2 => Fit::no("needs two ensembles"),
        (Some(r), Some(rx)) => Fit::Done(EnergyRatioFit {
            r: Param {
                value: r,
                stderr: errs[2],
            },
            r_exact: Param {
                value: rx,
                stderr: errs[3],
            },
            r_total: r_total.map(|value| Param {
                value,
                stderr: errs.get(4).copied().flatten(),
            }),
            ensembles: ens.len(),
            bootstrap_replicates_used: used[2..].iter().copied().min().unwrap_or(0),
            method: LAW_METHOD,
        }),
        _ => Fit::no("needs an ensemble with a rebound"),
    };
    (ejection_number, energy_ratio)
}

/// Bootstrap standard errors of [`law_fits`] over impacts within each ensemble, with the
/// replicates each used: n0, zeta, r, r_exact and, `with_rotation`, r_total.
fn law_fit_stderrs(
    ens: &[&Ensemble],
    p: &Physics,
    with_rotation: bool,
) -> (Vec<Option<f64>>, Vec<usize>) {
    let sizes: Vec<usize> = ens.iter().map(|e| e.impacts.len()).collect();
    let outputs = if with_rotation { 5 } else { 4 };
    stats::bootstrap_stderrs(
        &sizes,
        BOOTSTRAP_REPLICATES,
        BOOTSTRAP_SEED,
        outputs,
        |picks| {
            let (l, r, rx, rt) = law_fits(ens, Some(picks), p);
            let (n0, z) = l.unwrap_or((f64::NAN, f64::NAN));
            let mut v = vec![n0, z, r.unwrap_or(f64::NAN), rx.unwrap_or(f64::NAN)];
            // Only with rotation, so that a frictionless run draws what it drew before.
            if with_rotation {
                v.push(rt.unwrap_or(f64::NAN));
            }
            Some(v)
        },
    )
}

/// Every ejected grain's velocity over the ensembles: the forms of V_x, V_y and V_z
/// and the distribution of theta_E.
fn pooled_velocities(ens: &[&Ensemble]) -> PooledVelocities {
    let all_v: Vec<[f64; 3]> = ens
        .iter()
        .flat_map(|e| e.velocities().map(|x| x.0))
        .collect();
    let comp = |k: usize| all_v.iter().map(|v| v[k]).collect::<Vec<f64>>();
    let thetas: Vec<f64> = all_v
        .iter()
        .map(|v| crate::analyse::impact::ejection_angle_deg(*v))
        .collect();
    PooledVelocities {
        samples: all_v.len(),
        vx_gaussian_m_s: fit_gaussian(&comp(0)),
        vy_gaussian_m_s: fit_gaussian(&comp(1)),
        vz_lognormal_m_s: fit_lognormal(&comp(2)),
        theta_e_mean_deg: stats::mean(&thetas),
        theta_e_std_deg: stats::std_dev(&thetas),
        theta_e_histogram: theta_e_histogram(&thetas),
    }
}
