//! Figs. 2-4: restitution, ejected number and mean ejection angle against the incident
//! angle and speed, with the fitted and the paper's laws.

use super::series::{
    curve, distinct, hline, kind_label, marker_of, measured, series_by, versus_panels, zero_line,
};
use crate::analyse::observables::{EnsembleStats, Observables};
use crate::draw::paper;
use crate::draw::plot::{Figure, Line, Panel, Series, PALETTE, PAPER};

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
    let mut r = Panel {
        title: "(c) residuals of the fits in (a) (error bars: standard error)".into(),
        x_label: "incident angle theta_I (deg)".into(),
        y_label: "e_R - (a - b sin theta_I)".into(),
        x_range: Some((0.0, 95.0)),
        ..Default::default()
    };
    // Fits, one per (bed, V_I), in the series' colours, over the angles they were fitted to.
    let speeds = distinct(st, |s| s.speed_m_s);
    for b in &o.beds {
        let (m, filled) = marker_of(&b.bed_kind);
        for f in b.restitution_by_speed.iter().filter_map(|f| f.done()) {
            let v = f.speed_m_s.unwrap_or(0.0);
            let color = PALETTE[speeds.iter().position(|&x| x == v).unwrap_or(0) % PALETTE.len()];
            let (av, bv) = (f.a.value, f.b.value);
            let law = |t: f64| av - bv * t.to_radians().sin();
            let this = |s: &EnsembleStats| s.bed == b.bed && s.speed_m_s == v;
            let Some(span) = measured(st, this, |s| s.angle_deg) else {
                continue;
            };
            let kind = kind_label(&b.bed_kind);
            a.series.push(curve(
                &format!("fit {kind} {v} m/s: {av:.2} - {bv:.2} sin th"),
                color,
                Line::Solid,
                span,
                law,
            ));
            let mut res = Series::markers(format!("{kind} {v} m/s"), color, m, filled);
            let mut errs = Vec::new();
            for s in st.iter().filter(|s| this(s)) {
                if let Some(e) = s.e_r_mean {
                    res.points.push((s.angle_deg, e - law(s.angle_deg)));
                    errs.push(s.e_r_sem.unwrap_or(0.0));
                }
            }
            res.y_err = Some(errs);
            r.series.push(res);
        }
    }
    r.series.push(zero_line(&r));
    if let Some(span) = measured(st, |s| s.bed_kind == "rp", |s| s.angle_deg) {
        a.series.push(curve(
            &format!(
                "paper RP 25 m/s: {} - {} sin th",
                paper::RESTITUTION_A,
                paper::RESTITUTION_B
            ),
            PAPER,
            Line::Dashed,
            span,
            |t| paper::RESTITUTION_A - paper::RESTITUTION_B * t.to_radians().sin(),
        ));
    }
    Figure {
        name: "fig02_restitution".into(),
        title: "Fig. 2: mean restitution of the incident grain (error bars in (a), (b): standard deviation); lines over the fitted angles".into(),
        panels: vec![a, b, r],
        columns: 3,
    }
}

pub(super) fn fig3(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let mut p = Panel {
        title: "(a) n / (1 - e_R^2) versus V_I (error bars: standard deviation)".into(),
        x_label: "incident speed V_I (m/s)".into(),
        y_label: "mean ejected number / (1 - e_R^2)".into(),
        ..Default::default()
    };
    // y = n / (1 - e_R^2) with its standard deviation and standard error.
    let renormalised = |s: &EnsembleStats| {
        let e = s.e_r_mean?;
        let f = 1.0 - e * e;
        (f > 0.0).then(|| (s.n_mean / f, s.n_std.map(|x| x / f), s.n_sem.map(|x| x / f)))
    };
    p.series = series_by(
        st,
        |s| s.angle_deg,
        "theta_I",
        "deg",
        |s| s.speed_m_s,
        |s| renormalised(s).map(|(y, sd, _)| (y, sd)),
    );
    for s in &mut p.series {
        s.line = Line::None;
    }
    let mut r = Panel {
        title: "(b) residuals of the fits (error bars: standard error)".into(),
        x_label: "incident speed V_I (m/s)".into(),
        y_label: "n / (1 - e_R^2) - Eq. (8)".into(),
        ..Default::default()
    };
    let angles = distinct(st, |s| s.angle_deg);
    let sqrt_gd = (o.physics.gravity_m_s2 * o.physics.diameter_m()).sqrt();
    for (k, b) in o.beds.iter().enumerate() {
        let Some(f) = b.ejection_number.done() else {
            continue;
        };
        let (n0, z) = (f.n0.value, f.zeta.value);
        let law = |v: f64| n0 * (v / (z * sqrt_gd) - 1.0);
        let this = |s: &EnsembleStats| s.bed == b.bed;
        let Some(span) = measured(st, this, |s| s.speed_m_s) else {
            continue;
        };
        let kind = kind_label(&b.bed_kind);
        p.series.push(curve(
            &format!("fit {kind}: n0 {n0:.1}, zeta {z:.1}"),
            PALETTE[(k + 4) % PALETTE.len()],
            Line::Solid,
            span,
            law,
        ));
        let (m, filled) = marker_of(&b.bed_kind);
        for (j, &th) in angles.iter().enumerate() {
            let mut res = Series::markers(
                format!("{kind} theta_I = {th} deg"),
                PALETTE[j % PALETTE.len()],
                m,
                filled,
            );
            let mut errs = Vec::new();
            for s in st.iter().filter(|s| this(s) && s.angle_deg == th) {
                if let Some((y, _, se)) = renormalised(s) {
                    res.points.push((s.speed_m_s, y - law(s.speed_m_s)));
                    errs.push(se.unwrap_or(0.0));
                }
            }
            res.y_err = Some(errs);
            if !res.points.is_empty() {
                r.series.push(res);
            }
        }
    }
    r.series.push(zero_line(&r));
    let mut kinds: Vec<String> = o.beds.iter().map(|b| b.bed_kind.clone()).collect();
    kinds.retain(|k| k == "rp" || k == "fcc");
    kinds.dedup();
    for k in kinds {
        let span = measured(st, |s| s.bed_kind == k, |s| s.speed_m_s);
        // Dashed in the colour of the bed's fit, so the two beds' laws tell apart.
        let colour = o
            .beds
            .iter()
            .position(|b| b.bed_kind == k)
            .map_or(PAPER, |i| PALETTE[(i + 4) % PALETTE.len()]);
        if let (Some((n0, z)), Some(span)) = (paper::ejection_law(&k), span) {
            p.series.push(curve(
                &format!("paper {}: n0 {n0}, zeta {z}", kind_label(&k)),
                colour,
                Line::Dashed,
                span,
                |v| n0 * (v / (z * sqrt_gd) - 1.0),
            ));
        }
    }
    Figure {
        name: "fig03_ejection_number".into(),
        title: "Fig. 3: ejected number renormalised by 1 - e_R^2; lines: Eq. (8) over the fitted speeds".into(),
        panels: vec![p, r],
        columns: 2,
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
    // The paper's value is the RP bed's, drawn over the RP settings measured.
    let rp = |s: &EnsembleStats| s.bed_kind == "rp";
    let paper_line = |xs| hline("paper RP: about 60 deg", paper::THETA_E_RP_DEG, xs);
    if let Some(span) = measured(st, rp, |s| s.angle_deg) {
        a.series.push(paper_line(span));
    }
    if let Some(span) = measured(st, rp, |s| s.speed_m_s) {
        b.series.push(paper_line(span));
    }
    Figure {
        name: "fig04_ejection_angle_mean".into(),
        title: "Fig. 4: mean ejection angle (error bars: standard deviation over splashes)".into(),
        panels: vec![a, b],
        columns: 2,
    }
}
