//! Figs. 7-9: mean ejection speeds and the distributions of the velocity components,
//! with Gaussian, log-normal and power-law fits.

use plotters::style::RGBColor;

use super::series::{
    bed_names, beds, comp, curve, distinct, hist_series, kind_label, marker_of, nearest,
    positive_range, reference, setting, sym_range, zero_line, Getter, SettingKey, Span,
    GROUP_COLORS,
};
use crate::analyse::observables::{Ensemble, EnsembleStats, Observables};
use crate::analyse::stats::{self, Histogram};
use crate::draw::plot::{Figure, Line, Marker, Panel, Series, PALETTE};

pub(super) fn fig7(o: &Observables) -> Figure {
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

pub(super) fn fig8(ens: &[Ensemble], o: &Observables) -> Figure {
    let vs = o.scales.velocity_m_s;
    let mut panels = Vec::new();
    let mut residuals = Vec::new();
    let refs = reference(ens, 25.0, 90.0);
    for b in bed_names(ens) {
        let sel: Vec<&Ensemble> = ens.iter().filter(|e| e.bed == b).collect();
        let kind = sel[0].bed_kind.clone();
        let r = refs.iter().find(|e| e.bed == b).copied();
        let key = SettingKey::of(&sel);
        for (k, name) in ["V_E,x", "V_E,y", "V_E,z"].iter().enumerate() {
            let all: Vec<f64> = sel.iter().flat_map(|e| comp(e, k, vs, None)).collect();
            let mut p = Panel {
                title: format!("{} bed `{b}`: P({name} / sqrt(2 g H))", kind_label(&kind)),
                x_label: format!("{name} / sqrt(2 g H)"),
                y_label: "probability density".into(),
                y_log: true,
                x_log: k == 2,
                ..Default::default()
            };
            let (lo, hi) = if k == 2 {
                positive_range(&all)
            } else {
                let w = sym_range(&all);
                (-w, w)
            };
            p.x_range = Some((lo, hi));
            for e in &sel {
                let x = comp(e, k, vs, None);
                let h = if k == 2 {
                    Histogram::log_bins(&x, lo, hi, 16)
                } else {
                    Histogram::new(&x, lo, hi, 24)
                };
                p.series.push(key.histogram(e, &h, true));
            }
            if let Some(r) = r {
                p.series.extend(component_fit(r, k, vs, (lo, hi)));
            }
            p.series.extend(key.legend());
            panels.push(p);
            if let Some(r) = r {
                residuals.push(fit_residuals(r, k, vs, (lo, hi), name));
            }
        }
    }
    // The residuals row under each bed's row of distributions.
    let per_bed = 3;
    let mut ordered = Vec::new();
    for (row, res) in panels.chunks(per_bed).zip(residuals.chunks(per_bed)) {
        ordered.extend(row.iter().cloned());
        ordered.extend(res.iter().cloned());
    }
    if ordered.len() == panels.len() + residuals.len() {
        panels = ordered;
    }
    Figure {
        name: "fig08_ejection_velocity_distribution".into(),
        title:
            "Fig. 8: ejection velocity distributions; x, y Gaussian, z log-normal (dashed: fits; under each row, the fits' residuals)"
                .into(),
        panels,
        columns: 3,
    }
}

/// The fit of component k (Gaussian for x and y, log-normal for z) to the reference
/// ensemble `r`, drawn over its sample's span inside the panel's `(lo, hi)`.
fn component_fit(r: &Ensemble, k: usize, vs: f64, (lo, hi): (f64, f64)) -> Option<Series> {
    let x = comp(r, k, vs, None);
    let (lo, hi) = sample_span(&x, (lo, hi))?;
    let label = format!("{} m/s, {} deg", r.speed_m_s, r.angle_deg);
    let black = RGBColor(0, 0, 0);
    if k < 2 {
        let g = stats::fit_gaussian(&x)?;
        let label = format!("Gaussian {label}: mean {:.2}, sigma {:.2}", g.mean, g.sigma);
        Some(curve(&label, black, Line::Dashed, (lo, hi), |v| g.pdf(v)))
    } else {
        let l = stats::fit_lognormal(&x)?;
        let label = format!("log-normal {label}: mu {:.2}, sigma {:.2}", l.mu, l.sigma);
        Some(curve(&label, black, Line::Dashed, Span::Log(lo, hi), |v| {
            l.pdf(v)
        }))
    }
}

/// Fewest expected samples in a bin for its residual: below it the Pearson residual
/// is dominated by the count's discreteness.
const MIN_EXPECTED: f64 = 5.0;

/// The Pearson residuals (observed - expected) / sqrt(expected) of the reference
/// ensemble `r`'s histogram of component k against the law fitted to it (the bins of
/// the distribution panel, those expecting at least [`MIN_EXPECTED`] samples).
fn fit_residuals(r: &Ensemble, k: usize, vs: f64, (lo, hi): (f64, f64), name: &str) -> Panel {
    let x = comp(r, k, vs, None);
    let (h, cdf): (Histogram, Box<dyn Fn(f64) -> f64>) = if k < 2 {
        let h = Histogram::new(&x, lo, hi, 24);
        match stats::fit_gaussian(&x) {
            Some(g) => (
                h,
                Box::new(move |v| stats::normal_cdf((v - g.mean) / g.sigma)),
            ),
            None => (h, Box::new(|_| f64::NAN)),
        }
    } else {
        let h = Histogram::log_bins(&x, lo, hi, 16);
        match stats::fit_lognormal(&x) {
            Some(l) => (
                h,
                Box::new(move |v: f64| stats::normal_cdf((v.ln() - l.mu) / l.sigma)),
            ),
            None => (h, Box::new(|_| f64::NAN)),
        }
    };
    let form = if k < 2 { "Gaussian" } else { "log-normal" };
    let mut p = Panel {
        title: format!("residuals of the {form} fit, {}", setting(r)),
        x_label: format!("{name} / sqrt(2 g H)"),
        y_label: "(observed - expected) / sqrt(expected)".into(),
        x_log: k == 2,
        x_range: Some((lo, hi)),
        ..Default::default()
    };
    let (m, filled) = marker_of(&r.bed_kind);
    let mut s = Series::markers("", RGBColor(0, 0, 0), m, filled);
    s.points = pearson(&h, 1.0, k == 2, cdf);
    p.series.push(s);
    p.series.push(zero_line(&p));
    p
}

/// Pearson residuals of `h`'s bins against the law with CDF `cdf` holding `share` of
/// the sample, at the bins' centres (geometric on `log` bins; bins expecting fewer
/// than [`MIN_EXPECTED`] samples left out).
fn pearson(h: &Histogram, share: f64, log: bool, cdf: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let n = h.total as f64 * share;
    h.counts
        .iter()
        .enumerate()
        .filter_map(|(i, &c)| {
            let expected = n * (cdf(h.edges[i + 1]) - cdf(h.edges[i]));
            (expected >= MIN_EXPECTED).then(|| {
                let (a, b) = (h.edges[i], h.edges[i + 1]);
                let centre = if log { (a * b).sqrt() } else { 0.5 * (a + b) };
                (centre, (c as f64 - expected) / expected.sqrt())
            })
        })
        .collect()
}

/// The residuals of [`vertical_by_group`]'s fits: each group's log-normal, and G1's
/// power law on the bins above its x_min.
fn vertical_residuals(e: &Ensemble, vs: f64) -> Panel {
    let all = comp(e, 2, vs, None);
    let (lo, hi) = positive_range(&all);
    let mut p = Panel {
        title: format!("residuals of the V_z fits, {}", setting(e)),
        x_label: "V_E,z / sqrt(2 g H)".into(),
        y_label: "(observed - expected) / sqrt(expected)".into(),
        x_log: true,
        x_range: Some((lo, hi)),
        ..Default::default()
    };
    for g in 1..=3u8 {
        let x = comp(e, 2, vs, Some(g));
        let h = Histogram::log_bins(&x, lo, hi, 14);
        let color = GROUP_COLORS[usize::from(g) - 1];
        let (m, filled) = marker_of(&e.bed_kind);
        if let Some(l) = stats::fit_lognormal(&x) {
            let mut s = Series::markers(format!("G{g} log-normal"), color, m, filled);
            s.points = pearson(&h, 1.0, true, |v| {
                stats::normal_cdf((v.ln() - l.mu) / l.sigma)
            });
            p.series.push(s);
        }
        let tail = (g == 1)
            .then(|| stats::fit_power_law_tail(&x, crate::analyse::observables::POWER_LAW_MIN_TAIL))
            .flatten();
        if let Some(pl) = tail {
            let share = pl.tail_samples as f64 / pl.samples as f64;
            // NaN below x_min, where the law says nothing: a bin that starts there is
            // left out.
            let cdf = |v: f64| {
                if v < pl.x_min {
                    f64::NAN
                } else {
                    1.0 - (v / pl.x_min).powf(1.0 - pl.alpha)
                }
            };
            let mut s = Series::markers("G1 power law", RGBColor(0, 0, 0), Marker::Triangle, false);
            s.points = pearson(&h, share, true, cdf);
            p.series.push(s);
        }
    }
    p.series.push(zero_line(&p));
    p
}

/// The span of the finite values of `x` (positive ones when `within` starts above 0)
/// inside `within`: where a law fitted to `x` was measured.
fn sample_span(x: &[f64], within: (f64, f64)) -> Option<(f64, f64)> {
    let (lo, hi) = x
        .iter()
        .copied()
        .filter(|v| v.is_finite() && (within.0 <= 0.0 || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = (lo.max(within.0), hi.min(within.1));
    (lo < hi).then_some((lo, hi))
}

pub(super) fn fig9(ens: &[Ensemble], o: &Observables) -> Figure {
    let vs = o.scales.velocity_m_s;
    let rp = fig9_bed(ens);
    let picks = fig9_picks(&rp);
    let mut panels: Vec<Panel> = ["V_E,x", "V_E,y"]
        .iter()
        .enumerate()
        .map(|(k, name)| horizontal_by_group(&picks, k, name, vs))
        .collect();
    for e in &picks {
        panels.push(vertical_by_group(e, vs));
        panels.push(vertical_residuals(e, vs));
    }
    Figure {
        name: "fig09_velocity_by_group".into(),
        title: "Fig. 9: ejection velocity by timing group (open: smaller theta_I); G1's V_z tail: power law; each V_z panel with its fits' residuals".into(),
        panels,
        columns: 2,
    }
}

/// The paper's Fig. 9 is the RP bed: the RP ensembles, or the first bed's if there is no
/// RP bed.
fn fig9_bed(ens: &[Ensemble]) -> Vec<Ensemble> {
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
}

/// The ensembles nearest V_I = 25 m/s at theta_I = 10 and 90 degrees, each once.
fn fig9_picks(rp: &[Ensemble]) -> Vec<&Ensemble> {
    let mut picks: Vec<&Ensemble> = Vec::new();
    for th in [10.0, 90.0] {
        if let Some(e) = reference(rp, 25.0, th).into_iter().next() {
            if !picks
                .iter()
                .any(|p| p.angle_deg == e.angle_deg && p.speed_m_s == e.speed_m_s)
            {
                picks.push(e);
            }
        }
    }
    picks
}

/// P(V_E,k^alpha) for k = x (0) or y (1), by group, for each picked ensemble (open
/// markers: the first, the smaller theta_I).
fn horizontal_by_group(picks: &[&Ensemble], k: usize, name: &str, vs: f64) -> Panel {
    let all: Vec<f64> = picks.iter().flat_map(|e| comp(e, k, vs, None)).collect();
    let w = sym_range(&all);
    let mut p = Panel {
        title: format!("P({name}^alpha / sqrt(2 g H))"),
        x_label: format!("{name} / sqrt(2 g H)"),
        y_label: "probability density".into(),
        y_log: true,
        x_range: Some((-w, w)),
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
    p
}

/// P(V_E,z^alpha) of one ensemble by group, with log-normal fits and G1's power-law tail.
fn vertical_by_group(e: &Ensemble, vs: f64) -> Panel {
    let all = comp(e, 2, vs, None);
    let (lo, hi) = positive_range(&all);
    let mut p = Panel {
        title: format!("P(V_E,z^alpha / sqrt(2 g H)), {}", setting(e)),
        x_label: "V_E,z / sqrt(2 g H)".into(),
        y_label: "probability density".into(),
        x_log: true,
        y_log: true,
        x_range: Some((lo, hi)),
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
        let span = sample_span(&x, (lo, hi));
        if let (Some(l), Some((a, b))) = (stats::fit_lognormal(&x), span) {
            p.series.push(curve(
                &format!("G{g} log-normal: mu {:.2}, sigma {:.2}", l.mu, l.sigma),
                color,
                Line::Dashed,
                Span::Log(a, b),
                |v| l.pdf(v),
            ));
        }
        let tail = (g == 1)
            .then(|| stats::fit_power_law_tail(&x, crate::analyse::observables::POWER_LAW_MIN_TAIL))
            .flatten();
        if let (Some(pl), Some((_, b))) = (tail, span) {
            p.series.push(curve(
                &format!(
                    "G1 power-law tail: alpha {:.2} +- {:.2} above {:.2}",
                    pl.alpha, pl.alpha_stderr, pl.x_min
                ),
                RGBColor(0, 0, 0),
                Line::Solid,
                Span::Log(pl.x_min, b),
                |v| pl.pdf(v),
            ));
        }
    }
    p
}
