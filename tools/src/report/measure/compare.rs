//! Comparisons of the ensembles' statistics: the least over ensembles, the least over
//! settings both beds have, the change from the lowest level of a setting to the highest,
//! with the errors of differences and ratios.

use super::{stats_of, MeanSpeed, Measured, View};
use crate::analyse::observables::{Ensemble, EnsembleStats};
use crate::analyse::stats::{self, mean};

pub(super) fn theta(s: &EnsembleStats) -> Option<(f64, Option<f64>)> {
    Some((s.theta_e_mean_deg?, s.theta_e_sem_deg))
}

/// An ensemble's mean |V_E| / sqrt(2 g H), as `how` reads it, with its error.
pub(super) fn speed_of<'a>(
    v: &'a View<'a>,
    how: MeanSpeed,
) -> impl Fn(&EnsembleStats) -> Option<(f64, Option<f64>)> + 'a {
    move |s| match how {
        MeanSpeed::SplashMeans => Some((s.speed_norm_mean?, s.speed_norm_sem)),
        MeanSpeed::Pooled => {
            let e = v.ensembles.iter().find(|e| e.id() == s.id)?;
            let x: Vec<f64> = e
                .impacts
                .iter()
                .flat_map(|a| a.ejecta.iter().map(|j| j.speed_m_s / v.scales.velocity_m_s))
                .collect();
            let m = stats::Moments::of(&x)?;
            Some((m.mean, m.sem))
        }
    }
}

pub(super) fn difference(
    a: f64,
    sa: Option<f64>,
    b: f64,
    sb: Option<f64>,
) -> Option<(f64, Option<f64>)> {
    Some((a - b, sa.zip(sb).map(|(x, y)| x.hypot(y))))
}

pub(super) fn ratio(
    a: f64,
    sa: Option<f64>,
    b: f64,
    sb: Option<f64>,
) -> Option<(f64, Option<f64>)> {
    (b != 0.0).then(|| {
        let q = a / b;
        let se = sa
            .zip(sb)
            .filter(|_| a != 0.0)
            .map(|(x, y)| q.abs() * (x / a).hypot(y / b));
        (q, se)
    })
}

/// The least of `f` over the ensembles, with its error.
pub(super) fn least(
    v: &View,
    sel: &[&Ensemble],
    f: impl Fn(&EnsembleStats) -> Option<(f64, Option<f64>)>,
) -> Result<Measured, String> {
    let (id, (x, se)) = sel
        .iter()
        .filter_map(|e| {
            let s = stats_of(v, e);
            Some((s.id.clone(), f(s)?))
        })
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .ok_or("not measured in any ensemble of the scope")?;
    Ok(Measured::of(
        x,
        se,
        format!("least of {} ensembles: {id}", sel.len()),
    ))
}

/// The least of `f(rp, fcc)` over the settings both beds have.
pub(super) fn least_of_pairs(
    v: &View,
    a: &[&Ensemble],
    b: &[&Ensemble],
    f: impl Fn(&EnsembleStats, &EnsembleStats) -> Option<(f64, Option<f64>)>,
) -> Result<Measured, String> {
    let (setting, (x, se)) = a
        .iter()
        .filter_map(|x| {
            let y = b
                .iter()
                .find(|y| y.speed_m_s == x.speed_m_s && y.angle_deg == x.angle_deg)?;
            let r = f(stats_of(v, x), stats_of(v, y))?;
            Some((format!("{} m/s, {} deg", x.speed_m_s, x.angle_deg), r))
        })
        .min_by(|p, q| p.1 .0.total_cmp(&q.1 .0))
        .ok_or("no setting that both beds have")?;
    Ok(Measured::of(
        x,
        se,
        format!("least over the settings both beds have: {setting}"),
    ))
}

/// The change of `f` from the lowest level of `key` to the highest, each level the mean
/// over its ensembles.
pub(super) fn change(
    v: &View,
    sel: &[&Ensemble],
    key: fn(&Ensemble) -> f64,
    f: impl Fn(&EnsembleStats) -> Option<(f64, Option<f64>)>,
) -> Result<Measured, String> {
    let mut at: Vec<f64> = sel.iter().map(|e| key(e)).collect();
    at.sort_by(f64::total_cmp);
    at.dedup();
    let level = |x: f64| -> Option<(f64, Option<f64>)> {
        let vals: Vec<(f64, Option<f64>)> = sel
            .iter()
            .filter(|e| key(e) == x)
            .filter_map(|e| f(stats_of(v, e)))
            .collect();
        let k = vals.len() as f64;
        let m = mean(&vals.iter().map(|p| p.0).collect::<Vec<_>>())?;
        let se = vals
            .iter()
            .map(|p| p.1.map(|s| s * s))
            .sum::<Option<f64>>()
            .map(|s2| s2.sqrt() / k);
        Some((m, se))
    };
    let (lo, hi) = (
        *at.first().ok_or("no ensemble")?,
        *at.last().unwrap_or(&0.0),
    );
    if at.len() < 2 {
        return Err("needs two levels".into());
    }
    let (a, b) = (
        level(lo).ok_or("not measured")?,
        level(hi).ok_or("not measured")?,
    );
    let (d, se) = difference(b.0, b.1, a.0, a.1).expect("a difference");
    Ok(Measured::of(
        d,
        se,
        format!("{lo} to {hi}: {:.3} to {:.3}", a.0, b.0),
    ))
}
