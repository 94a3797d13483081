//! The peaks of P(theta_E) pooled over a claim's ensembles, of one timing group or all,
//! and their span across the incident angles.

use super::{Groups, Measured};
use crate::analyse::impact::ImpactAnalysis;
use crate::analyse::observables::{
    equal_count_groups, theta_e_histogram, Ensemble, THETA_E_BIN_DEG,
};

/// The group of each ejecta of `a` as `g` draws them.
fn groups_of(a: &ImpactAnalysis, g: Groups) -> Vec<u8> {
    match g {
        Groups::TimeThirds => a.ejecta.iter().map(|x| x.group).collect(),
        Groups::EqualCounts => equal_count_groups(a),
    }
}

/// The peak of P(theta_E) pooled over `sel`, of one group or all.
pub(super) fn peak(sel: &[&Ensemble], group: Option<u8>, g: Groups) -> Result<Measured, String> {
    let th: Vec<f64> = sel
        .iter()
        .flat_map(|e| &e.impacts)
        .flat_map(|a| {
            a.ejecta
                .iter()
                .zip(groups_of(a, g))
                .filter(|(_, k)| group.is_none_or(|want| *k == want))
                .map(|(x, _)| x.theta_e_deg)
                .collect::<Vec<_>>()
        })
        .collect();
    let p = theta_e_histogram(&th).peak().ok_or("no ejecta")?;
    let mut m = Measured::of(
        p,
        None,
        format!("{} ejecta in {THETA_E_BIN_DEG}-degree bins", th.len()),
    );
    m.resolution = THETA_E_BIN_DEG / 2.0;
    Ok(m)
}

/// The span of the peaks of P(theta_E) of each angle.
pub(super) fn peak_span(sel: &[&Ensemble]) -> Result<Measured, String> {
    let mut angles: Vec<f64> = sel.iter().map(|e| e.angle_deg).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup();
    let peaks: Vec<(f64, f64)> = angles
        .iter()
        .filter_map(|&a| {
            let of: Vec<&Ensemble> = sel.iter().copied().filter(|e| e.angle_deg == a).collect();
            Some((a, peak(&of, None, Groups::TimeThirds).ok()?.value))
        })
        .collect();
    if peaks.len() < 2 {
        return Err("needs two angles".into());
    }
    let lo = peaks.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let hi = peaks.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let text: Vec<String> = peaks.iter().map(|(a, p)| format!("{a}: {p}")).collect();
    let mut m = Measured::of(
        hi - lo,
        None,
        format!("peaks by theta_I: {}", text.join(", ")),
    );
    m.resolution = THETA_E_BIN_DEG / std::f64::consts::SQRT_2;
    Ok(m)
}
