//! Figs. 2-4: restitution, ejected number and mean ejection angle against the incident
//! angle and speed, with the fitted and the paper's laws.

use super::series::{curve, distinct, hline, kind_label, series_by, versus_panels};
use crate::observables::Observables;
use crate::paper;
use crate::plot::{Figure, Legend, Line, Panel, PALETTE, PAPER};

pub(super) fn fig2(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let (mut a, b) = versus_panels(
        st,
        ["(a) e_R versus theta_I", "(b) e_R versus V_I"],
        "mean restitution e_R = mean |V_R| / V_I",
        |s| s.e_r_mean.map(|m| (m, s.e_r_std)),
    );
    for s in &mut a.series {
        s.line = Line::None;
    }
    // Fits, one per (bed, V_I), in the series' colours.
    let speeds = distinct(st, |s| s.speed_m_s);
    for b in &o.beds {
        for f in b.restitution_by_speed.iter().filter_map(|f| f.done()) {
            let v = f.speed_m_s.unwrap_or(0.0);
            let k = speeds.iter().position(|&x| x == v).unwrap_or(0);
            let (av, bv) = (f.a.value, f.b.value);
            a.series.push(curve(
                &format!(
                    "fit {} {v} m/s: {av:.2} - {bv:.2} sin th",
                    kind_label(&b.bed_kind)
                ),
                PALETTE[k % PALETTE.len()],
                Line::Solid,
                (0.0, 90.0),
                |t| av - bv * t.to_radians().sin(),
            ));
        }
    }
    a.series.push(curve(
        &format!(
            "paper RP 25 m/s: {} - {} sin th",
            paper::RESTITUTION_A,
            paper::RESTITUTION_B
        ),
        PAPER,
        Line::Dashed,
        (0.0, 90.0),
        |t| paper::RESTITUTION_A - paper::RESTITUTION_B * t.to_radians().sin(),
    ));
    Figure {
        name: "fig02_restitution".into(),
        title: "Fig. 2: mean restitution of the incident grain (error bars: standard deviation)"
            .into(),
        panels: vec![a, b],
        columns: 2,
    }
}

pub(super) fn fig3(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let mut p = Panel {
        title: "n / (1 - e_R^2) versus V_I (error bars: standard deviation)".into(),
        x_label: "incident speed V_I (m/s)".into(),
        y_label: "mean ejected number / (1 - e_R^2)".into(),
        legend: Legend::UpperLeft,
        ..Default::default()
    };
    p.series = series_by(
        st,
        |s| s.angle_deg,
        "theta_I",
        "deg",
        |s| s.speed_m_s,
        |s| {
            let e = s.e_r_mean?;
            let f = 1.0 - e * e;
            (f > 0.0).then(|| (s.n_mean / f, s.n_std.map(|x| x / f)))
        },
    );
    for s in &mut p.series {
        s.line = Line::None;
    }
    let vmax = st.iter().map(|s| s.speed_m_s).fold(0.0, f64::max).max(40.0);
    let sqrt_gd = (o.physics.gravity_m_s2 * o.physics.diameter_m()).sqrt();
    for (k, b) in o.beds.iter().enumerate() {
        if let Some(f) = b.ejection_number.done() {
            let (n0, z) = (f.n0.value, f.zeta.value);
            p.series.push(curve(
                &format!("fit {}: n0 {n0:.1}, zeta {z:.1}", kind_label(&b.bed_kind)),
                PALETTE[(k + 4) % PALETTE.len()],
                Line::Solid,
                (0.0, vmax),
                |v| n0 * (v / (z * sqrt_gd) - 1.0),
            ));
        }
    }
    let mut kinds: Vec<String> = o.beds.iter().map(|b| b.bed_kind.clone()).collect();
    kinds.retain(|k| k == "rp" || k == "fcc");
    if kinds.is_empty() {
        kinds = vec!["rp".into(), "fcc".into()];
    }
    kinds.dedup();
    for k in kinds {
        if let Some((n0, z)) = paper::ejection_law(&k) {
            p.series.push(curve(
                &format!("paper {}: n0 {n0}, zeta {z}", kind_label(&k)),
                PAPER,
                Line::Dashed,
                (0.0, vmax),
                |v| n0 * (v / (z * sqrt_gd) - 1.0),
            ));
        }
    }
    Figure {
        name: "fig03_ejection_number".into(),
        title: "Fig. 3: ejected number renormalised by 1 - e_R^2; lines: Eq. (8)".into(),
        panels: vec![p],
        columns: 1,
    }
}

pub(super) fn fig4(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let (mut a, mut b) = versus_panels(
        st,
        [
            "(a) mean theta_E versus theta_I",
            "(b) mean theta_E versus V_I",
        ],
        "mean ejection angle theta_E (deg)",
        |s| s.theta_e_mean_deg.map(|m| (m, s.theta_e_std_deg)),
    );
    let vmax = st.iter().map(|s| s.speed_m_s).fold(0.0, f64::max) * 1.1 + 1.0;
    a.y_range = Some((0.0, 95.0));
    b.y_range = Some((0.0, 95.0));
    b.x_range = Some((0.0, vmax));
    let paper_line = |xmax| hline("paper RP: about 60 deg", paper::THETA_E_RP_DEG, (0.0, xmax));
    a.series.push(paper_line(95.0));
    b.series.push(paper_line(vmax));
    Figure {
        name: "fig04_ejection_angle_mean".into(),
        title: "Fig. 4: mean ejection angle (error bars: standard deviation over splashes)".into(),
        panels: vec![a, b],
        columns: 2,
    }
}
