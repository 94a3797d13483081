//! The readings of the paper's open choices: the threshold's height, the form and
//! weighting of Eq. (8), the timing groups, the mean |V_E|; the report's own reading
//! of each observable and the others that move it.

use serde::Serialize;

use crate::report::claims::{Claim, Observable};

/// Which form of Eq. (8) is fitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LawOn {
    /// The line n / (1 - e_R^2) = n0 V_I / (zeta sqrt(g d)) - n0, Fig. 3's axes.
    Rescaled,
    /// n = n0 (1 - e_R^2)(V_I / (zeta sqrt(g d)) - 1) as written.
    AsWritten,
}

/// How the timing groups are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Groups {
    /// Thirds of the period from the impact to the last ejection (Sect. 3.3).
    TimeThirds,
    /// Thirds of each splash's ejecta by crossing time (n^alpha ≈ n / 3, Sect. 3.5).
    EqualCounts,
}

/// Which mean |V_E| an ensemble has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MeanSpeed {
    /// The mean of each splash's mean (Fig. 7's "mean ejection speed for each splash").
    SplashMeans,
    /// The mean over all the ensemble's ejecta.
    Pooled,
}

/// One reading of the paper's open choices.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Reading {
    /// Index of the [`View`](super::View) (threshold height) read.
    pub height: usize,
    pub law_on: LawOn,
    pub weighted: bool,
    /// Eq. (8) on the claim's `figure_angles_deg` only.
    pub figure_angles: bool,
    pub groups: Groups,
    pub mean_speed: MeanSpeed,
}

impl Reading {
    /// The report's own reading of an observable (`docs/model.md`).
    pub fn primary(o: Observable) -> Reading {
        Reading {
            height: 0,
            law_on: LawOn::Rescaled,
            weighted: false,
            figure_angles: false,
            groups: Groups::TimeThirds,
            // The paper's E_E = m n |V_E|^2 / 2 with the ensemble's pooled mean; Fig. 7
            // averages each splash's mean.
            mean_speed: if o == Observable::EnergyRatio {
                MeanSpeed::Pooled
            } else {
                MeanSpeed::SplashMeans
            },
        }
    }
}

/// The readings other than the primary that move `claim`'s observable, one choice
/// changed at a time, with their names. `heights` are the views' heights (m).
pub fn other_readings(claim: &Claim, heights: &[f64]) -> Vec<(String, Reading)> {
    use Observable as O;
    let o = claim.observable;
    let p = Reading::primary(o);
    let mut v = Vec::new();
    if !matches!(o, O::VolumeFraction | O::SurfaceHeightD) {
        for (k, h) in heights.iter().enumerate().skip(1) {
            v.push((
                format!("z_th {:.1} cm above the surface", h * 100.0),
                Reading { height: k, ..p },
            ));
        }
    }
    if matches!(o, O::EjectionN0 | O::EjectionZeta) {
        v.push((
            "Eq. (8) on n as written".into(),
            Reading {
                law_on: LawOn::AsWritten,
                ..p
            },
        ));
        v.push((
            "n / (1 - e_R^2) weighted by 1/SE^2".into(),
            Reading {
                weighted: true,
                ..p
            },
        ));
        v.push((
            "n as written, weighted by 1/SE^2".into(),
            Reading {
                law_on: LawOn::AsWritten,
                weighted: true,
                ..p
            },
        ));
        if !claim.figure_angles_deg.is_empty() {
            v.push((
                format!("the figure's angles only {:?} deg", claim.figure_angles_deg),
                Reading {
                    figure_angles: true,
                    ..p
                },
            ));
            v.push((
                "n as written, the figure's angles only".into(),
                Reading {
                    law_on: LawOn::AsWritten,
                    figure_angles: true,
                    ..p
                },
            ));
        }
    }
    if matches!(
        o,
        O::G1ShareMin | O::ThetaEPeakG1 | O::ThetaEPeakG2 | O::ThetaEPeakG12MinusG3
    ) {
        v.push((
            "equal-count groups".into(),
            Reading {
                groups: Groups::EqualCounts,
                ..p
            },
        ));
    }
    if matches!(
        o,
        O::EnergyRatio | O::SpeedChangeWithAngle | O::SpeedChangeWithSpeed
    ) {
        let other = match p.mean_speed {
            MeanSpeed::Pooled => ("mean |V_E| of the splashes' means", MeanSpeed::SplashMeans),
            MeanSpeed::SplashMeans => ("mean |V_E| pooled over ejecta", MeanSpeed::Pooled),
        };
        v.push((
            other.0.into(),
            Reading {
                mean_speed: other.1,
                ..p
            },
        ));
    }
    v
}
