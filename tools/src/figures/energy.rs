//! Fig. 10: ejected energy against the energy the bed takes, and the timing groups'
//! shares of it.

use super::series::{
    beds, curve, distinct, hline, kind_label, marker_of, nearest, Getter, GROUP_COLORS,
};
use crate::observables::{EnsembleStats, Observables};
use crate::paper;
use crate::plot::{Figure, Legend, Line, Marker, Panel, Series, PALETTE, PAPER};

pub(super) fn fig10(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let a = energy_panel(o);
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
    b.series.push(hline(
        "paper: G1 > 0.8",
        paper::G1_ENERGY_SHARE_MIN,
        (0.0, 95.0),
    ));
    let mut c = shares_panel(
        st,
        &first_rp,
        "(c) versus V_I",
        "incident speed V_I (m/s)",
        &tsel,
        false,
    );
    let vmax = speeds.last().copied().unwrap_or(40.0) * 1.1 + 1.0;
    c.x_range = Some((0.0, vmax));
    c.series.push(hline(
        "paper: G1 > 0.8",
        paper::G1_ENERGY_SHARE_MIN,
        (0.0, vmax),
    ));
    Figure {
        name: "fig10_energy".into(),
        title: format!(
            "Fig. 10: ejected energy (m g H = {:.3e} J) and the groups' shares (paper's E_E; bed `{first_rp}`)",
            o.scales.energy_j
        ),
        panels: vec![a, b, c],
        columns: 3,
    }
}

/// Panel (a): E_E against E_b per bed, with the fitted and the paper's E_E = r E_b.
fn energy_panel(o: &Observables) -> Panel {
    let st = &o.ensembles;
    let mut a = Panel {
        title: "(a) E_E versus E_b".into(),
        x_label: "E_b / (m g H)".into(),
        y_label: "E_E / (m g H)".into(),
        legend: Legend::UpperLeft,
        ..Default::default()
    };
    let mut xmax: f64 = 0.0;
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
                xmax = xmax.max(b);
            }
        }
        a.series.push(s);
        a.series.push(sx);
    }
    let xmax = xmax.max(1.0) * 1.05;
    for (k, b) in o.beds.iter().enumerate() {
        if let Some(f) = b.energy_ratio.done() {
            let r = f.r.value;
            a.series.push(curve(
                &format!("fit {}: r = {r:.3}", kind_label(&b.bed_kind)),
                PALETTE[k],
                Line::Solid,
                (0.0, xmax),
                |x| r * x,
            ));
        }
    }
    a.series.push(curve(
        &format!("paper: r = {}", paper::ENERGY_RATIO_R),
        PAPER,
        Line::Dashed,
        (0.0, xmax),
        |x| paper::ENERGY_RATIO_R * x,
    ));
    a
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
        y_range: Some((0.0, 1.6)),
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
