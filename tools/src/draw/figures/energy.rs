//! Fig. 10: ejected energy against the energy the bed takes, and the timing groups'
//! shares of it.

use super::series::{
    beds, curve, distinct, hline, kind_label, marker_of, measured, nearest, zero_line, Getter,
    GROUP_COLORS,
};
use crate::analyse::observables::{EnsembleStats, Observables};
use crate::draw::paper;
use crate::draw::plot::{Figure, Line, Marker, Panel, Series, PALETTE, PAPER};

pub(super) fn fig10(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let (a, residuals) = energy_panels(o);
    let speeds = distinct(st, |s| s.speed_m_s);
    let angles = distinct(st, |s| s.angle_deg);
    let pick = |vals: &[f64], wants: [f64; 2]| {
        let mut v: Vec<f64> = wants.iter().filter_map(|w| nearest(vals, *w)).collect();
        v.dedup();
        v
    };
    let vsel = pick(&speeds, [10.0, 25.0]);
    let tsel = pick(&angles, [10.0, 90.0]);
    let first_rp = st
        .iter()
        .find(|s| s.bed_kind == "rp")
        .or(st.first())
        .map(|s| s.bed.clone())
        .unwrap_or_default();
    let mut b = shares_panel(
        st,
        &first_rp,
        "(b) versus theta_I",
        "incident angle theta_I (deg)",
        &vsel,
        true,
    );
    b.x_range = Some((0.0, 95.0));
    let on_bed = |s: &EnsembleStats| s.bed == first_rp;
    if let Some(span) = measured(st, on_bed, |s| s.angle_deg) {
        b.series
            .push(hline("paper: G1 > 0.8", paper::G1_ENERGY_SHARE_MIN, span));
    }
    let mut c = shares_panel(
        st,
        &first_rp,
        "(c) versus V_I",
        "incident speed V_I (m/s)",
        &tsel,
        false,
    );
    if let Some(span) = measured(st, on_bed, |s| s.speed_m_s) {
        c.series
            .push(hline("paper: G1 > 0.8", paper::G1_ENERGY_SHARE_MIN, span));
    }
    Figure {
        name: "fig10_energy".into(),
        title: format!(
            "Fig. 10: ejected energy (m g H = {:.3e} J) and the groups' shares (paper's E_E; bed `{first_rp}`)",
            o.scales.energy_j
        ),
        panels: vec![a, residuals, b, c],
        columns: 2,
    }
}

/// Panel (a): E_E against E_b per bed, with the fitted and the paper's E_E = r E_b over
/// the E_b measured; and the fits' residuals.
fn energy_panels(o: &Observables) -> (Panel, Panel) {
    let st = &o.ensembles;
    let mut a = Panel {
        title: "(a) E_E versus E_b".into(),
        x_label: "E_b / (m g H)".into(),
        y_label: "E_E / (m g H)".into(),
        ..Default::default()
    };
    let mut res = Panel {
        title: "(a') residuals of the fits of r (paper's E_E; no error bars)".into(),
        x_label: "E_b / (m g H)".into(),
        y_label: "E_E - r E_b (units of m g H)".into(),
        ..Default::default()
    };
    for (k, (bed, kind)) in beds(st).into_iter().enumerate() {
        let (m, filled) = marker_of(&kind);
        let mut s = Series::markers(
            format!("{} (paper's E_E)", kind_label(&kind)),
            PALETTE[k],
            m,
            filled,
        );
        let mut sx = Series::markers(
            format!("{} (exact sums)", kind_label(&kind)),
            PALETTE[k + 2],
            Marker::Triangle,
            false,
        );
        for e in st.iter().filter(|e| e.bed == bed) {
            if let Some(b) = e.e_b_norm {
                s.points.push((b, e.e_e_norm));
                sx.points.push((b, e.e_e_exact_norm));
            }
        }
        a.series.push(s);
        a.series.push(sx);
    }
    let e_b = |s: &EnsembleStats| s.e_b_norm.unwrap_or(f64::NAN);
    for (k, b) in o.beds.iter().enumerate() {
        let this = |s: &EnsembleStats| s.bed == b.bed && s.e_b_norm.is_some();
        let (Some(f), Some(span)) = (b.energy_ratio.done(), measured(st, this, e_b)) else {
            continue;
        };
        let r = f.r.value;
        let kind = kind_label(&b.bed_kind);
        a.series.push(curve(
            &format!("fit {kind}: r = {r:.3}"),
            PALETTE[k],
            Line::Solid,
            span,
            |x| r * x,
        ));
        let (m, filled) = marker_of(&b.bed_kind);
        let mut s = Series::markers(format!("{kind}, r = {r:.3}"), PALETTE[k], m, filled);
        s.points = st
            .iter()
            .filter(|s| this(s))
            .map(|s| (e_b(s), s.e_e_norm - r * e_b(s)))
            .collect();
        res.series.push(s);
    }
    res.series.push(zero_line(&res));
    if let Some(span) = measured(st, |s| s.e_b_norm.is_some(), e_b) {
        a.series.push(curve(
            &format!("paper: r = {}", paper::ENERGY_RATIO_R),
            PAPER,
            Line::Dashed,
            span,
            |x| paper::ENERGY_RATIO_R * x,
        ));
    }
    (a, res)
}

/// Panels (b) and (c): the groups' energy shares on bed `bed` against theta_I (one
/// series per group and fixed V_I, `is_speed`) or against V_I (per fixed theta_I).
fn shares_panel(
    st: &[EnsembleStats],
    bed: &str,
    title: &str,
    xl: &str,
    fixed: &[f64],
    is_speed: bool,
) -> Panel {
    let shares: [(u8, Getter); 3] = [
        (1, |s| s.g1_energy_share),
        (2, |s| s.g2_energy_share),
        (3, |s| s.g3_energy_share),
    ];
    let mut p = Panel {
        title: title.into(),
        x_label: xl.into(),
        y_label: "energy share E_R^alpha".into(),
        // A share lies in [0, 1].
        y_range: Some((0.0, 1.0)),
        ..Default::default()
    };
    for (i, &fv) in fixed.iter().enumerate() {
        for (g, f) in shares {
            let mut s = Series::markers(
                format!(
                    "G{g}, {} {fv} {}",
                    if is_speed { "V_I" } else { "theta_I" },
                    if is_speed { "m/s" } else { "deg" }
                ),
                GROUP_COLORS[usize::from(g) - 1],
                if i == 0 {
                    Marker::Circle
                } else {
                    Marker::Square
                },
                i > 0 || fixed.len() == 1,
            );
            s.line = Line::Solid;
            let mut sel: Vec<&EnsembleStats> = st
                .iter()
                .filter(|s| {
                    s.bed == bed
                        && if is_speed {
                            s.speed_m_s == fv
                        } else {
                            s.angle_deg == fv
                        }
                })
                .collect();
            let x = |s: &EnsembleStats| if is_speed { s.angle_deg } else { s.speed_m_s };
            sel.sort_by(|p, q| x(p).total_cmp(&x(q)));
            s.points = sel.iter().filter_map(|e| f(e).map(|y| (x(e), y))).collect();
            p.series.push(s);
        }
    }
    p
}
