//! Fig. 11 (not in the paper): the azimuth of the ejecta's horizontal velocity,
//! atan2(V_y, V_x), per bed (RP beside FCC) at theta_I = 90 degrees and at the bed's
//! lowest angle, one series per speed. A bed symmetric under y -> -y is symmetric about
//! 0 and 180 degrees; at 90 degrees one symmetric under x -> -x too, and the incident
//! grain gives no direction.

use super::series::{bed_names, distinct, hist_series, hline, kind_label, nearest};
use crate::analyse::observables::Ensemble;
use crate::analyse::stats::Histogram;
use crate::draw::plot::{Figure, Panel, PALETTE};

/// 15-degree bins over [-180, 180).
const BINS: usize = 24;

/// The azimuths (deg, in [-180, 180)) of `e`'s ejecta.
fn azimuths(e: &Ensemble) -> Vec<f64> {
    e.velocities()
        .map(|(v, _)| v[1].atan2(v[0]).to_degrees())
        .map(|a| if a >= 180.0 { a - 360.0 } else { a })
        .collect()
}

/// One panel: bed `bed`'s ensembles at the angle nearest `angle`, one series per speed.
fn panel(ens: &[Ensemble], bed: &str, angle: f64) -> Option<Panel> {
    let sel: Vec<&Ensemble> = ens.iter().filter(|e| e.bed == bed).collect();
    let th = nearest(&distinct(&sel, |e| e.angle_deg), angle)?;
    let kind = kind_label(&sel.first()?.bed_kind);
    let mut p = Panel {
        title: format!("{kind} bed `{bed}`, theta_I = {th} deg"),
        x_label: "azimuth of (V_x, V_y) (deg; incident grain along +x)".into(),
        y_label: "probability density (1/deg)".into(),
        x_range: Some((-180.0, 180.0)),
        ..Default::default()
    };
    let speeds = distinct(&sel, |e| e.speed_m_s);
    for e in sel.iter().filter(|e| e.angle_deg == th) {
        let k = speeds.iter().position(|&v| v == e.speed_m_s).unwrap_or(0);
        let x = azimuths(e);
        let h = Histogram::new(&x, -180.0, 180.0, BINS);
        let label = format!("V_I {} m/s (n = {})", e.speed_m_s, x.len());
        p.series.push(hist_series(
            &label,
            PALETTE[k % PALETTE.len()],
            &e.bed_kind,
            &h,
            false,
        ));
    }
    p.series
        .push(hline("isotropic: 1/360", 1.0 / 360.0, (-180.0, 180.0)));
    // Densities start at 0.
    let top = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .fold(0.0, f64::max);
    p.y_range = Some((0.0, top * 1.06));
    Some(p)
}

pub(super) fn fig11(ens: &[Ensemble]) -> Figure {
    // RP beside FCC, RP first.
    let mut names = bed_names(ens);
    names.sort_by_key(|b| ens.iter().find(|e| e.bed == *b).map(|e| e.bed_kind != "rp"));
    let lowest = distinct(ens, |e| e.angle_deg)
        .first()
        .copied()
        .unwrap_or(90.0);
    let mut angles = vec![90.0];
    if lowest < 90.0 {
        angles.push(lowest);
    }
    let panels: Vec<Panel> = angles
        .iter()
        .flat_map(|&a| names.iter().filter_map(move |b| panel(ens, b, a)))
        .collect();
    Figure {
        name: "fig11_ejection_azimuth".into(),
        title: "Fig. 11: azimuth of the ejection velocity, atan2(V_y, V_x), 15-degree bins".into(),
        columns: names.len().max(1),
        panels,
    }
}
