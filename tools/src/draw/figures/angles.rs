//! Figs. 5-6: distributions of the ejection angle, for every ensemble and by timing group.

use super::series::{
    bed_names, hist_series, kind_label, marker_of, reference, setting, vline, SettingKey,
    GROUP_COLORS,
};
use crate::analyse::observables::{theta_e_histogram, Ensemble, Observables};
use crate::draw::paper;
use crate::draw::plot::{Figure, Panel, Series, PALETTE};

pub(super) fn fig5(ens: &[Ensemble]) -> Figure {
    let mut panels = Vec::new();
    let ylab = "P(theta_E) (1/deg)";
    let mut a = Panel {
        title: "(a) beds compared near V_I 25 m/s, theta_I 60 deg".into(),
        x_label: "ejection angle theta_E (deg)".into(),
        y_label: ylab.into(),
        x_range: Some((0.0, 90.0)),
        ..Default::default()
    };
    for (k, e) in reference(ens, 25.0, 60.0).into_iter().enumerate() {
        let h = theta_e_histogram(&e.ejection_angles_deg(None));
        a.series.push(hist_series(
            &setting(e),
            PALETTE[k % 8],
            &e.bed_kind,
            &h,
            false,
        ));
    }
    let ymax = a
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold(0.0, f64::max)
        .max(1e-3);
    a.series.push(vline(
        "paper RP peak ~60 deg",
        paper::THETA_E_RP_DEG,
        (0.0, ymax),
    ));
    a.series.push(vline(
        "paper FCC peak > 80 deg",
        paper::THETA_E_PEAK_FCC_MIN_DEG,
        (0.0, ymax),
    ));
    panels.push(a);
    for (bi, b) in bed_names(ens).iter().enumerate() {
        let sel: Vec<&Ensemble> = ens.iter().filter(|e| e.bed == *b).collect();
        let kind = sel[0].bed_kind.clone();
        let mut p = Panel {
            title: format!(
                "({}) {} bed `{b}`: every ensemble",
                (b'b' + bi as u8) as char,
                kind_label(&kind)
            ),
            x_label: "ejection angle theta_E (deg)".into(),
            y_label: ylab.into(),
            x_range: Some((0.0, 90.0)),
            ..Default::default()
        };
        let key = SettingKey::of(&sel);
        for e in &sel {
            let h = theta_e_histogram(&e.ejection_angles_deg(None));
            p.series.push(key.histogram(e, &h, false));
        }
        p.series.extend(key.legend());
        panels.push(p);
    }
    Figure {
        name: "fig05_ejection_angle_distribution".into(),
        title: "Fig. 5: ejection angle distributions P(theta_E), 5-degree bins".into(),
        columns: panels.len().min(3),
        panels,
    }
}

pub(super) fn fig6(ens: &[Ensemble], o: &Observables) -> Figure {
    let vs = o.scales.velocity_m_s;
    let refs = reference(ens, 25.0, 90.0);
    let mut a = Panel {
        title: "(a) ejection velocities by group".into(),
        x_label: "V_E,xy / sqrt(2 g H)".into(),
        y_label: "V_E,z / sqrt(2 g H)".into(),
        ..Default::default()
    };
    for e in &refs {
        let (m, filled) = marker_of(&e.bed_kind);
        for g in 1..=3u8 {
            let mut s = Series::markers(
                format!("G{g} {}", setting(e)),
                GROUP_COLORS[usize::from(g) - 1],
                m,
                filled,
            );
            s.points = e
                .velocities()
                .filter(|(_, gg)| *gg == g)
                .map(|(v, _)| (v[0].hypot(v[1]) / vs, v[2] / vs))
                .collect();
            a.series.push(s);
        }
    }
    let mut panels = vec![a];
    for (k, e) in refs.iter().enumerate() {
        let mut p = Panel {
            title: format!(
                "({}) P(theta_E^alpha), {}",
                (b'b' + k as u8) as char,
                setting(e)
            ),
            x_label: "ejection angle theta_E (deg)".into(),
            y_label: "P(theta_E^alpha) (1/deg)".into(),
            x_range: Some((0.0, 90.0)),
            ..Default::default()
        };
        for g in 1..=3u8 {
            let h = theta_e_histogram(&e.ejection_angles_deg(Some(g)));
            p.series.push(hist_series(
                &format!("G{g} (n = {})", h.total),
                GROUP_COLORS[usize::from(g) - 1],
                &e.bed_kind,
                &h,
                false,
            ));
        }
        panels.push(p);
    }
    Figure {
        name: "fig06_groups".into(),
        title: "Fig. 6: ejecta by timing group (G1, G2, G3: first, middle, last third of the ejection period)".into(),
        columns: panels.len().min(3),
        panels,
    }
}
