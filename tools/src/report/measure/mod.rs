//! What the run gives for one claim's observable under one reading of the choices the
//! paper leaves open: the threshold's height, how Eq. (8) is fitted, which ejecta are
//! G1, which mean |V_E|.
//!
//! [`measure`] picks the ensembles of a claim's scope and dispatches on its observable:
//! the readings are in `reading`, the comparisons of ensembles' statistics (least,
//! change, FCC against RP) in `compare`, the fitted laws (Eqs. 7, 8, E_E = r E_b) in
//! `laws`, the peaks of P(theta_E) in `peaks`.

mod compare;
mod laws;
mod peaks;
mod reading;

pub use laws::{ejection_fit, energy_ratio, restitution, LawFitted};
pub use reading::{other_readings, Groups, LawOn, MeanSpeed, Reading};

use serde::{Deserialize, Serialize};

use super::claims::{Claim, Observable};
use super::setup::Setup;
use crate::analyse::observables::{
    g1_share_equal_counts, Ensemble, EnsembleStats, Scales, THETA_E_BIN_DEG,
};
use crate::read::job::Physics;
use compare::{change, difference, least, least_of_pairs, ratio, speed_of, theta};
use laws::ejection_law;
use peaks::{peak, peak_span};

/// The run's ensembles and their statistics with ejection read at one threshold height.
pub struct View<'a> {
    pub height_m: f64,
    pub ensembles: &'a [Ensemble],
    pub stats: &'a [EnsembleStats],
    pub physics: Physics,
    pub scales: Scales,
}

/// What the run gives under one reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    pub value: f64,
    /// One standard error (statistical), where there is one.
    pub stderr: Option<f64>,
    /// Half the measurement's resolution (a peak's bin).
    pub resolution: f64,
    /// Goodness of a fitted law, chi^2 per degree of freedom with the ensembles' errors.
    pub chi2_dof: Option<f64>,
    /// What was measured, in a few words ("lowest of 4 ensembles: rp_v25_a10").
    pub detail: String,
}

impl Measured {
    fn of(value: f64, stderr: Option<f64>, detail: impl Into<String>) -> Measured {
        Measured {
            value,
            stderr,
            resolution: 0.0,
            chi2_dof: None,
            detail: detail.into(),
        }
    }
}

/// The ensembles of `bed` at the claim's speeds and angles (or `angles`).
fn select<'a>(v: &View<'a>, bed: &str, speeds: &[f64], angles: &[f64]) -> Vec<&'a Ensemble> {
    let near = |xs: &[f64], x: f64| xs.iter().any(|y| (y - x).abs() < 1e-9);
    v.ensembles
        .iter()
        .filter(|e| e.bed == bed && near(speeds, e.speed_m_s) && near(angles, e.angle_deg))
        .collect()
}

fn stats_of<'a>(v: &View<'a>, e: &Ensemble) -> &'a EnsembleStats {
    let id = e.id();
    v.stats
        .iter()
        .find(|s| s.id == id)
        .expect("every ensemble has its statistics")
}

/// Measures `claim` on the run's beds `beds` (one, or RP and FCC) under `r`.
pub fn measure(
    claim: &Claim,
    beds: &[&str],
    setup: &Setup,
    views: &[View],
    r: &Reading,
) -> Result<Measured, String> {
    use Observable as O;
    let v = &views[r.height];
    let angles = if r.figure_angles {
        &claim.figure_angles_deg
    } else {
        &claim.angles_deg
    };
    let sel = select(v, beds[0], &claim.speeds_m_s, angles);
    let pair = || beds.get(1).map(|b| select(v, b, &claim.speeds_m_s, angles));
    match claim.observable {
        O::VolumeFraction | O::SurfaceHeightD => bed_fact(claim.observable, beds[0], setup),
        O::RestitutionA | O::RestitutionB => restitution(v, &sel, claim.observable),
        O::RestitutionChangeWithSpeed => {
            change(v, &sel, |e| e.speed_m_s, |s| Some((s.e_r_mean?, s.e_r_sem)))
        }
        O::RestitutionFccMinusRp => least_of_pairs(v, &sel, &pair().unwrap_or_default(), |a, b| {
            difference(b.e_r_mean?, b.e_r_sem, a.e_r_mean?, a.e_r_sem)
        }),
        O::EjectionN0 | O::EjectionZeta => ejection_law(v, &sel, claim.observable, r),
        O::EjectionNumberRpOverFcc => {
            least_of_pairs(v, &sel, &pair().unwrap_or_default(), |a, b| {
                ratio(a.n_mean, a.n_sem, b.n_mean, b.n_sem)
            })
        }
        O::ThetaEChangeWithAngle => change(v, &sel, |e| e.angle_deg, theta),
        O::ThetaEChangeWithSpeed => change(v, &sel, |e| e.speed_m_s, theta),
        O::ThetaEFccMinusRp => least_of_pairs(v, &sel, &pair().unwrap_or_default(), |a, b| {
            let (x, y) = (theta(b)?, theta(a)?);
            difference(x.0, x.1, y.0, y.1)
        }),
        O::ThetaEPeak => peak(&sel, None, r.groups),
        O::ThetaEPeakG1 => peak(&sel, Some(1), r.groups),
        O::ThetaEPeakG2 => peak(&sel, Some(2), r.groups),
        O::ThetaEPeakG12MinusG3 => {
            let (p1, p2, p3) = (
                peak(&sel, Some(1), r.groups)?,
                peak(&sel, Some(2), r.groups)?,
                peak(&sel, Some(3), r.groups)?,
            );
            let mut m = Measured::of(
                p1.value.min(p2.value) - p3.value,
                None,
                format!(
                    "peaks G1 {} / G2 {} / G3 {} deg",
                    p1.value, p2.value, p3.value
                ),
            );
            m.resolution = THETA_E_BIN_DEG / std::f64::consts::SQRT_2;
            Ok(m)
        }
        O::ThetaEPeakSpan => peak_span(&sel),
        O::VzShareMin => least(v, &sel, |s| {
            Some((s.vz_abs_norm_mean? / s.speed_norm_mean?, None))
        }),
        O::SpeedChangeWithAngle => change(v, &sel, |e| e.angle_deg, speed_of(v, r.mean_speed)),
        O::SpeedChangeWithSpeed => change(v, &sel, |e| e.speed_m_s, speed_of(v, r.mean_speed)),
        O::SigmaVxFccOverRp | O::SigmaVyFccOverRp => {
            let k = usize::from(claim.observable == O::SigmaVyFccOverRp);
            let sigma = move |s: &EnsembleStats| {
                let g = (if k == 0 {
                    s.vx_norm_gaussian
                } else {
                    s.vy_norm_gaussian
                })?;
                Some((g.sigma, Some(g.sigma_stderr)))
            };
            let pairs = pair().unwrap_or_default();
            // The largest FCC / RP ratio: "at most 1" must hold on every setting.
            let m = least_of_pairs(v, &sel, &pairs, |a, b| {
                let (x, y) = (sigma(b)?, sigma(a)?);
                ratio(x.0, x.1, y.0, y.1).map(|(q, se)| (-q, se))
            })?;
            Ok(Measured {
                value: -m.value,
                detail: m.detail.replace("least", "largest"),
                ..m
            })
        }
        O::EnergyRatio => energy_ratio(v, &sel, r.mean_speed),
        O::G1ShareMin => match r.groups {
            Groups::TimeThirds => least(v, &sel, |s| {
                Some((s.g1_energy_share?, s.g1_energy_share_sem))
            }),
            Groups::EqualCounts => {
                let (e, x) = sel
                    .iter()
                    .filter_map(|e| Some((e, g1_share_equal_counts(e)?)))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .ok_or("no ensemble with ejecta")?;
                Ok(Measured::of(x, None, format!("least: {}", e.id())))
            }
        },
        O::VelocityForms | O::G1TailForm => {
            Err("a form, tested in the distribution sections".into())
        }
    }
}

fn bed_fact(o: Observable, bed: &str, setup: &Setup) -> Result<Measured, String> {
    let b = setup.bed(bed).ok_or("the bed is not in the job meta")?;
    let (x, what) = match o {
        Observable::VolumeFraction => (b.volume_fraction, "the bed file's volume fraction"),
        _ => (b.surface_height_d, "the bed file's mean surface height (d)"),
    };
    let x = x.ok_or("the bed's statistics are not recorded (loose logs, not a run directory)")?;
    Ok(Measured::of(x, None, what))
}
