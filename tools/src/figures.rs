//! The paper's Figs. 2-10 from the observables, as PNG and SVG.
//!
//! The paper draws each figure at chosen settings (for example Fig. 2a at V_I = 25 m/s,
//! Fig. 7b at theta_I = 10 degrees). A run may not hold those settings, so every figure
//! draws what the run has: the "versus theta_I" panels draw one series per (bed, V_I),
//! the "versus V_I" panels one per (bed, theta_I), and the distribution figures use, for
//! each bed, the ensemble nearest the paper's setting (named in the panel title). RP is
//! drawn with filled circles and FCC with open squares, as in the paper; the paper's
//! values are dashed grey.

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use crate::observables::{Ensemble, EnsembleStats, Observables};
use crate::paper;
use crate::plot::{self, Figure, Legend, Line, Marker, Panel, Series, PALETTE, PAPER};
use crate::stats::{self, Histogram};

/// Reads one observable of an ensemble.
type Getter = fn(&EnsembleStats) -> Option<f64>;

fn marker_of(kind: &str) -> (Marker, bool) {
    match kind {
        "rp" => (Marker::Circle, true),
        "fcc" => (Marker::Square, false),
        _ => (Marker::Triangle, true),
    }
}

fn kind_label(kind: &str) -> String {
    match kind {
        "rp" => "RP".into(),
        "fcc" => "FCC".into(),
        k => k.to_string(),
    }
}

/// Distinct values of `f` over the ensembles, sorted.
fn distinct(stats: &[EnsembleStats], f: impl Fn(&EnsembleStats) -> f64) -> Vec<f64> {
    let mut v: Vec<f64> = stats.iter().map(f).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The available value nearest `want`.
fn nearest(values: &[f64], want: f64) -> Option<f64> {
    values
        .iter()
        .copied()
        .min_by(|a, b| (a - want).abs().total_cmp(&(b - want).abs()))
}

fn beds(stats: &[EnsembleStats]) -> Vec<(String, String)> {
    let mut b: Vec<(String, String)> = stats
        .iter()
        .map(|s| (s.bed.clone(), s.bed_kind.clone()))
        .collect();
    b.dedup();
    b
}

/// One series per (bed, fixed value), points (x(s), y(s)) with error bars.
#[allow(clippy::type_complexity)]
fn series_by(
    stats: &[EnsembleStats],
    fixed: impl Fn(&EnsembleStats) -> f64,
    fixed_name: &str,
    fixed_unit: &str,
    x: impl Fn(&EnsembleStats) -> f64,
    y: impl Fn(&EnsembleStats) -> Option<(f64, Option<f64>)>,
) -> Vec<Series> {
    let mut out = Vec::new();
    let values = distinct(stats, &fixed);
    for (bed, kind) in beds(stats) {
        for (k, &v) in values.iter().enumerate() {
            let mut sel: Vec<&EnsembleStats> = stats
                .iter()
                .filter(|s| s.bed == bed && fixed(s) == v)
                .collect();
            sel.sort_by(|a, b| x(a).total_cmp(&x(b)));
            let (m, filled) = marker_of(&kind);
            let mut s = Series::markers(
                format!("{} {fixed_name} = {v} {fixed_unit}", kind_label(&kind)),
                PALETTE[k % PALETTE.len()],
                m,
                filled,
            );
            s.line = Line::Solid;
            let mut errs = Vec::new();
            for e in sel {
                if let Some((yv, err)) = y(e) {
                    s.points.push((x(e), yv));
                    errs.push(err.unwrap_or(0.0));
                }
            }
            if !s.points.is_empty() {
                s.y_err = Some(errs);
                out.push(s);
            }
        }
    }
    out
}

fn curve(
    label: &str,
    color: RGBColor,
    line: Line,
    xs: (f64, f64),
    f: impl Fn(f64) -> f64,
) -> Series {
    let mut s = Series::line(label, color, line);
    let n = 120;
    s.points = (0..=n)
        .map(|i| {
            let x = xs.0 + (xs.1 - xs.0) * i as f64 / n as f64;
            (x, f(x))
        })
        .filter(|p| p.1.is_finite())
        .collect();
    s
}

fn log_curve(
    label: &str,
    color: RGBColor,
    line: Line,
    xs: (f64, f64),
    f: impl Fn(f64) -> f64,
) -> Series {
    let mut s = Series::line(label, color, line);
    let n = 120;
    let (a, b) = (xs.0.ln(), xs.1.ln());
    s.points = (0..=n)
        .map(|i| {
            let x = (a + (b - a) * i as f64 / n as f64).exp();
            (x, f(x))
        })
        .filter(|p| p.1.is_finite() && p.1 > 0.0)
        .collect();
    s
}

/// The two panels most figures have: an observable versus theta_I, one series per
/// (bed, V_I), and versus V_I, one series per (bed, theta_I).
fn versus_panels(
    st: &[EnsembleStats],
    titles: [&str; 2],
    y_label: &str,
    y: impl Fn(&EnsembleStats) -> Option<(f64, Option<f64>)> + Copy,
) -> (Panel, Panel) {
    let mut a = Panel {
        title: titles[0].into(),
        x_label: "incident angle theta_I (deg)".into(),
        y_label: y_label.into(),
        x_range: Some((0.0, 95.0)),
        ..Default::default()
    };
    a.series = series_by(st, |s| s.speed_m_s, "V_I", "m/s", |s| s.angle_deg, y);
    let mut b = Panel {
        title: titles[1].into(),
        x_label: "incident speed V_I (m/s)".into(),
        y_label: y_label.into(),
        ..Default::default()
    };
    b.series = series_by(st, |s| s.angle_deg, "theta_I", "deg", |s| s.speed_m_s, y);
    (a, b)
}

fn fig2(o: &Observables) -> Figure {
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

fn fig3(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let mut p = Panel {
        title: "n / (1 - e_R^2) versus V_I".into(),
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

fn hline(label: &str, y: f64, xs: (f64, f64)) -> Series {
    let mut s = Series::line(label, PAPER, Line::Dashed);
    s.points = vec![(xs.0, y), (xs.1, y)];
    s
}

fn vline(label: &str, x: f64, ys: (f64, f64)) -> Series {
    let mut s = Series::line(label, PAPER, Line::Dashed);
    s.points = vec![(x, ys.0), (x, ys.1)];
    s
}

fn fig4(o: &Observables) -> Figure {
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

fn hist_series(label: &str, color: RGBColor, kind: &str, h: &Histogram, log_y: bool) -> Series {
    let (m, filled) = marker_of(kind);
    let mut s = Series::markers(label, color, m, filled);
    s.line = Line::Solid;
    s.points = h
        .centres()
        .into_iter()
        .zip(&h.density)
        .filter(|(_, d)| !log_y || **d > 0.0)
        .map(|(x, &d)| (x, d))
        .collect();
    s
}

fn thetas(e: &Ensemble, group: Option<u8>) -> Vec<f64> {
    e.impacts
        .iter()
        .flat_map(|a| a.ejecta.iter())
        .filter(|x| group.is_none_or(|g| x.group == g))
        .map(|x| x.theta_e_deg)
        .collect()
}

/// For each bed, the ensemble nearest (V_I, theta_I) = (v, th), nearest speed first.
fn reference(ens: &[Ensemble], v: f64, th: f64) -> Vec<&Ensemble> {
    let mut beds: Vec<&str> = ens.iter().map(|e| e.bed.as_str()).collect();
    beds.dedup();
    beds.iter()
        .filter_map(|b| {
            let sel: Vec<&Ensemble> = ens.iter().filter(|e| e.bed == *b).collect();
            let speeds: Vec<f64> = sel.iter().map(|e| e.speed_m_s).collect();
            let vv = nearest(&speeds, v)?;
            let angles: Vec<f64> = sel
                .iter()
                .filter(|e| e.speed_m_s == vv)
                .map(|e| e.angle_deg)
                .collect();
            let tt = nearest(&angles, th)?;
            sel.into_iter()
                .find(|e| e.speed_m_s == vv && e.angle_deg == tt)
        })
        .collect()
}

fn setting(e: &Ensemble) -> String {
    format!(
        "{} V_I {} m/s, theta_I {} deg",
        kind_label(&e.bed_kind),
        e.speed_m_s,
        e.angle_deg
    )
}

fn fig5(ens: &[Ensemble]) -> Figure {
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
        let h = Histogram::new(&thetas(e, None), 0.0, 90.0, 18);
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
    let mut bed_names: Vec<&str> = ens.iter().map(|e| e.bed.as_str()).collect();
    bed_names.dedup();
    for (bi, b) in bed_names.iter().enumerate() {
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
        for (k, e) in sel.iter().enumerate() {
            let h = Histogram::new(&thetas(e, None), 0.0, 90.0, 18);
            p.series.push(hist_series(
                &format!(
                    "V_I {} m/s, theta_I {} deg (n = {})",
                    e.speed_m_s, e.angle_deg, h.total
                ),
                PALETTE[k % 8],
                &kind,
                &h,
                false,
            ));
        }
        panels.push(p);
    }
    Figure {
        name: "fig05_ejection_angle_distribution".into(),
        title: "Fig. 5: ejection angle distributions P(theta_E), 5-degree bins".into(),
        columns: panels.len().min(3),
        panels,
    }
}

const GROUP_COLORS: [RGBColor; 3] = [PALETTE[1], PALETTE[0], PALETTE[2]];

fn fig6(ens: &[Ensemble], o: &Observables) -> Figure {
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
            let h = Histogram::new(&thetas(e, Some(g)), 0.0, 90.0, 18);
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

fn fig7(o: &Observables) -> Figure {
    let st = &o.ensembles;
    let comps: [(&str, Getter); 4] = [
        ("|V_E|", |s| s.speed_norm_mean),
        ("|V_E,x|", |s| s.vx_abs_norm_mean),
        ("|V_E,y|", |s| s.vy_abs_norm_mean),
        ("|V_E,z|", |s| s.vz_abs_norm_mean),
    ];
    let speeds = distinct(st, |s| s.speed_m_s);
    let angles = distinct(st, |s| s.angle_deg);
    let v_ref = nearest(&speeds, 25.0).unwrap_or(25.0);
    let th_ref = nearest(&angles, 10.0).unwrap_or(10.0);
    let mut a = Panel {
        title: format!("(a) versus theta_I at V_I = {v_ref} m/s"),
        x_label: "incident angle theta_I (deg)".into(),
        y_label: "mean speed / sqrt(2 g H)".into(),
        x_range: Some((0.0, 95.0)),
        ..Default::default()
    };
    let mut b = Panel {
        title: format!("(b) versus V_I at theta_I = {th_ref} deg"),
        x_label: "incident speed V_I (m/s)".into(),
        y_label: "mean speed / sqrt(2 g H)".into(),
        ..Default::default()
    };
    for (bed, kind) in beds(st) {
        let (m, filled) = marker_of(&kind);
        for (k, (name, f)) in comps.iter().enumerate() {
            for (panel, fixed_ok, x) in [
                (
                    &mut a,
                    Box::new(|s: &EnsembleStats| s.speed_m_s == v_ref)
                        as Box<dyn Fn(&EnsembleStats) -> bool>,
                    (|s: &EnsembleStats| s.angle_deg) as fn(&EnsembleStats) -> f64,
                ),
                (
                    &mut b,
                    Box::new(|s: &EnsembleStats| s.angle_deg == th_ref),
                    |s: &EnsembleStats| s.speed_m_s,
                ),
            ] {
                let mut s = Series::markers(
                    format!("{} {name}", kind_label(&kind)),
                    PALETTE[k],
                    m,
                    filled,
                );
                s.line = Line::Solid;
                let mut sel: Vec<&EnsembleStats> =
                    st.iter().filter(|s| s.bed == bed && fixed_ok(s)).collect();
                sel.sort_by(|p, q| x(p).total_cmp(&x(q)));
                s.points = sel.iter().filter_map(|e| f(e).map(|y| (x(e), y))).collect();
                if !s.points.is_empty() {
                    panel.series.push(s);
                }
            }
        }
    }
    Figure {
        name: "fig07_ejection_speed_mean".into(),
        title: format!(
            "Fig. 7: mean ejection speed and components over sqrt(2 g H) = {:.3} m/s",
            o.scales.velocity_m_s
        ),
        panels: vec![a, b],
        columns: 2,
    }
}

fn sym_range(x: &[f64]) -> f64 {
    let mut a: Vec<f64> = x.iter().map(|v| v.abs()).collect();
    a.sort_by(f64::total_cmp);
    let q = a
        .get(((a.len() as f64 * 0.995) as usize).min(a.len().saturating_sub(1)))
        .copied()
        .unwrap_or(1.0);
    (q * 1.1).max(0.1)
}

fn positive_range(x: &[f64]) -> (f64, f64) {
    let p: Vec<f64> = x.iter().copied().filter(|v| *v > 0.0).collect();
    let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = p.iter().copied().fold(0.0, f64::max);
    if !lo.is_finite() || hi <= lo {
        (0.01, 10.0)
    } else {
        (lo * 0.9, hi * 1.1)
    }
}

fn comp(e: &Ensemble, k: usize, vs: f64, group: Option<u8>) -> Vec<f64> {
    e.velocities()
        .filter(|(_, g)| group.is_none_or(|w| *g == w))
        .map(|(v, _)| v[k] / vs)
        .collect()
}

fn fig8(ens: &[Ensemble], o: &Observables) -> Figure {
    let vs = o.scales.velocity_m_s;
    let mut panels = Vec::new();
    let refs = reference(ens, 25.0, 90.0);
    let mut bed_names: Vec<&str> = ens.iter().map(|e| e.bed.as_str()).collect();
    bed_names.dedup();
    for b in bed_names {
        let sel: Vec<&Ensemble> = ens.iter().filter(|e| e.bed == b).collect();
        let kind = sel[0].bed_kind.clone();
        let r = refs.iter().find(|e| e.bed == b).copied();
        for (k, name) in ["V_E,x", "V_E,y", "V_E,z"].iter().enumerate() {
            let all: Vec<f64> = sel.iter().flat_map(|e| comp(e, k, vs, None)).collect();
            let mut p = Panel {
                title: format!("{} bed `{b}`: P({name} / sqrt(2 g H))", kind_label(&kind)),
                x_label: format!("{name} / sqrt(2 g H)"),
                y_label: "probability density".into(),
                y_log: true,
                x_log: k == 2,
                legend: if k == 2 {
                    Legend::LowerLeft
                } else {
                    Legend::UpperRight
                },
                headroom: if k == 2 { 0.0 } else { 30.0 },
                ..Default::default()
            };
            let (lo, hi) = if k == 2 {
                positive_range(&all)
            } else {
                let w = sym_range(&all);
                (-w, w)
            };
            p.x_range = Some((lo, hi));
            for (i, e) in sel.iter().enumerate() {
                let x = comp(e, k, vs, None);
                let h = if k == 2 {
                    Histogram::log_bins(&x, lo, hi, 16)
                } else {
                    Histogram::new(&x, lo, hi, 24)
                };
                p.series.push(hist_series(
                    &format!("V_I {} m/s, theta_I {} deg", e.speed_m_s, e.angle_deg),
                    PALETTE[i % 8],
                    &kind,
                    &h,
                    true,
                ));
            }
            if let Some(r) = r {
                let x = comp(r, k, vs, None);
                let label = format!("fit, V_I {} m/s, theta_I {} deg", r.speed_m_s, r.angle_deg);
                if k < 2 {
                    if let Some(g) = stats::fit_gaussian(&x) {
                        p.series.push(curve(
                            &format!("Gaussian {label}: mean {:.2}, sigma {:.2}", g.mean, g.sigma),
                            RGBColor(0, 0, 0),
                            Line::Dashed,
                            (lo, hi),
                            |v| g.pdf(v),
                        ));
                    }
                } else if let Some(l) = stats::fit_lognormal(&x) {
                    p.series.push(log_curve(
                        &format!("log-normal {label}: mu {:.2}, sigma {:.2}", l.mu, l.sigma),
                        RGBColor(0, 0, 0),
                        Line::Dashed,
                        (lo, hi),
                        |v| l.pdf(v),
                    ));
                }
            }
            panels.push(p);
        }
    }
    Figure {
        name: "fig08_ejection_velocity_distribution".into(),
        title:
            "Fig. 8: ejection velocity distributions; x, y Gaussian, z log-normal (dashed: fits)"
                .into(),
        panels,
        columns: 3,
    }
}

fn fig9(ens: &[Ensemble], o: &Observables) -> Figure {
    let vs = o.scales.velocity_m_s;
    // The paper's Fig. 9 is the RP bed at V_I = 25 m/s, theta_I = 10 and 90 degrees.
    let rp: Vec<Ensemble> = {
        let any_rp = ens.iter().any(|e| e.bed_kind == "rp");
        let first = ens.first().map(|e| e.bed.clone()).unwrap_or_default();
        ens.iter()
            .filter(|e| {
                if any_rp {
                    e.bed_kind == "rp"
                } else {
                    e.bed == first
                }
            })
            .cloned()
            .collect()
    };
    let mut picks: Vec<&Ensemble> = Vec::new();
    for th in [10.0, 90.0] {
        if let Some(e) = reference(&rp, 25.0, th).into_iter().next() {
            if !picks
                .iter()
                .any(|p| p.angle_deg == e.angle_deg && p.speed_m_s == e.speed_m_s)
            {
                picks.push(e);
            }
        }
    }
    let mut panels = Vec::new();
    for (k, name) in ["V_E,x", "V_E,y"].iter().enumerate() {
        let all: Vec<f64> = picks.iter().flat_map(|e| comp(e, k, vs, None)).collect();
        let w = sym_range(&all);
        let mut p = Panel {
            title: format!("P({name}^alpha / sqrt(2 g H))"),
            x_label: format!("{name} / sqrt(2 g H)"),
            y_label: "probability density".into(),
            y_log: true,
            x_range: Some((-w, w)),
            headroom: 30.0,
            ..Default::default()
        };
        for (i, e) in picks.iter().enumerate() {
            for g in 1..=3u8 {
                let h = Histogram::new(&comp(e, k, vs, Some(g)), -w, w, 16);
                let mut s = hist_series(
                    &format!("G{g}, theta_I {} deg", e.angle_deg),
                    GROUP_COLORS[usize::from(g) - 1],
                    if i == 0 { "fcc" } else { "rp" },
                    &h,
                    true,
                );
                s.filled = i > 0;
                p.series.push(s);
            }
        }
        panels.push(p);
    }
    for e in &picks {
        let all = comp(e, 2, vs, None);
        let (lo, hi) = positive_range(&all);
        let mut p = Panel {
            title: format!("P(V_E,z^alpha / sqrt(2 g H)), {}", setting(e)),
            x_label: "V_E,z / sqrt(2 g H)".into(),
            y_label: "probability density".into(),
            x_log: true,
            y_log: true,
            x_range: Some((lo, hi)),
            legend: Legend::LowerLeft,
            ..Default::default()
        };
        for g in 1..=3u8 {
            let x = comp(e, 2, vs, Some(g));
            let h = Histogram::log_bins(&x, lo, hi, 14);
            let color = GROUP_COLORS[usize::from(g) - 1];
            p.series.push(hist_series(
                &format!("G{g} (n = {})", x.len()),
                color,
                &e.bed_kind,
                &h,
                true,
            ));
            if let Some(l) = stats::fit_lognormal(&x) {
                p.series.push(log_curve(
                    &format!("G{g} log-normal: mu {:.2}, sigma {:.2}", l.mu, l.sigma),
                    color,
                    Line::Dashed,
                    (lo, hi),
                    |v| l.pdf(v),
                ));
            }
            if g == 1 {
                if let Some(pl) =
                    stats::fit_power_law_tail(&x, crate::observables::POWER_LAW_MIN_TAIL)
                {
                    p.series.push(log_curve(
                        &format!(
                            "G1 power-law tail: alpha {:.2} +- {:.2} above {:.2}",
                            pl.alpha, pl.alpha_stderr, pl.x_min
                        ),
                        RGBColor(0, 0, 0),
                        Line::Solid,
                        (pl.x_min, hi),
                        |v| pl.pdf(v),
                    ));
                }
            }
        }
        panels.push(p);
    }
    Figure {
        name: "fig09_velocity_by_group".into(),
        title: "Fig. 9: ejection velocity by timing group (open: smaller theta_I); G1's V_z tail: power law".into(),
        panels,
        columns: 2,
    }
}

fn fig10(o: &Observables) -> Figure {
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
    let shares: [(u8, Getter); 3] = [
        (1, |s| s.g1_energy_share),
        (2, |s| s.g2_energy_share),
        (3, |s| s.g3_energy_share),
    ];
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
    let mk = |title: &str, xl: &str, fixed: &[f64], is_speed: bool| {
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
                        s.bed == first_rp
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
    };
    let mut b = mk(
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
    let mut c = mk("(c) versus V_I", "incident speed V_I (m/s)", &tsel, false);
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

/// Every figure of the report.
pub fn figures(ens: &[Ensemble], o: &Observables) -> Vec<Figure> {
    vec![
        fig2(o),
        fig3(o),
        fig4(o),
        fig5(ens),
        fig6(ens, o),
        fig7(o),
        fig8(ens, o),
        fig9(ens, o),
        fig10(o),
    ]
}

/// Draws every figure under `dir` (created if needed); returns the files written.
pub fn write_all(ens: &[Ensemble], o: &Observables, dir: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    let mut out = Vec::new();
    for f in figures(ens, o) {
        out.extend(plot::write(&f, dir)?);
    }
    Ok(out)
}
