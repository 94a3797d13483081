//! Pieces every figure uses: the bed's marker and label, one series per (bed, fixed
//! setting), sampled curves, histograms as series, and the ensemble nearest a setting.

use plotters::style::RGBColor;

use crate::analyse::observables::{Ensemble, EnsembleStats};
use crate::analyse::stats::Histogram;
use crate::draw::plot::{Line, Marker, Panel, Series, PALETTE, PAPER};

/// Reads one observable of an ensemble.
pub(super) type Getter = fn(&EnsembleStats) -> Option<f64>;

pub(super) fn marker_of(kind: &str) -> (Marker, bool) {
    match kind {
        "rp" => (Marker::Circle, true),
        "fcc" => (Marker::Square, false),
        _ => (Marker::Triangle, true),
    }
}

pub(super) fn kind_label(kind: &str) -> String {
    match kind {
        "rp" => "RP".into(),
        "fcc" => "FCC".into(),
        k => k.to_string(),
    }
}

/// Distinct values of `f` over the ensembles (or their statistics), sorted.
pub(super) fn distinct<T>(items: &[T], f: impl Fn(&T) -> f64) -> Vec<f64> {
    let mut v: Vec<f64> = items.iter().map(f).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The available value nearest `want`.
pub(super) fn nearest(values: &[f64], want: f64) -> Option<f64> {
    values
        .iter()
        .copied()
        .min_by(|a, b| (a - want).abs().total_cmp(&(b - want).abs()))
}

pub(super) fn beds(stats: &[EnsembleStats]) -> Vec<(String, String)> {
    let mut b: Vec<(String, String)> = stats
        .iter()
        .map(|s| (s.bed.clone(), s.bed_kind.clone()))
        .collect();
    b.dedup();
    b
}

/// One series per (bed, fixed value), points (x(s), y(s)) with error bars.
#[allow(clippy::type_complexity)]
pub(super) fn series_by(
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

/// Where a curve is sampled: evenly in x, or evenly in log x (for log axes).
#[derive(Clone, Copy)]
pub(super) enum Span {
    Linear(f64, f64),
    Log(f64, f64),
}

/// A pair of bounds spans linearly.
impl From<(f64, f64)> for Span {
    fn from((lo, hi): (f64, f64)) -> Span {
        Span::Linear(lo, hi)
    }
}

impl Span {
    /// The i-th of n + 1 sample points.
    fn at(self, i: usize, n: usize) -> f64 {
        match self {
            Span::Linear(lo, hi) => lo + (hi - lo) * i as f64 / n as f64,
            Span::Log(lo, hi) => {
                let (a, b) = (lo.ln(), hi.ln());
                (a + (b - a) * i as f64 / n as f64).exp()
            }
        }
    }

    /// Whether a value can be drawn: finite, and on a log span positive.
    fn keeps(self, y: f64) -> bool {
        match self {
            Span::Linear(..) => y.is_finite(),
            Span::Log(..) => y.is_finite() && y > 0.0,
        }
    }
}

/// `f` sampled at 121 points over `span`, where it can be drawn.
pub(super) fn curve(
    label: &str,
    color: RGBColor,
    line: Line,
    span: impl Into<Span>,
    f: impl Fn(f64) -> f64,
) -> Series {
    let span = span.into();
    let mut s = Series::line(label, color, line);
    let n = 120;
    s.points = (0..=n)
        .map(|i| {
            let x = span.at(i, n);
            (x, f(x))
        })
        .filter(|p| span.keeps(p.1))
        .collect();
    s
}

/// The two panels most figures have: an observable versus theta_I, one series per
/// (bed, V_I), and versus V_I, one series per (bed, theta_I).
pub(super) fn versus_panels(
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

pub(super) fn hline(label: &str, y: f64, xs: (f64, f64)) -> Series {
    let mut s = Series::line(label, PAPER, Line::Dashed);
    s.points = vec![(xs.0, y), (xs.1, y)];
    s
}

pub(super) fn vline(label: &str, x: f64, ys: (f64, f64)) -> Series {
    let mut s = Series::line(label, PAPER, Line::Dashed);
    s.points = vec![(x, ys.0), (x, ys.1)];
    s
}

pub(super) fn hist_series(
    label: &str,
    color: RGBColor,
    kind: &str,
    h: &Histogram,
    log_y: bool,
) -> Series {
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

/// Markers of the speeds, slowest first, in a panel of one bed's ensembles.
const SPEED_MARKERS: [Marker; 3] = [Marker::Circle, Marker::Square, Marker::Triangle];

/// Grey of the legend's speed markers, which stand for every angle.
const KEY_GREY: RGBColor = RGBColor(110, 110, 110);

/// One bed's ensembles told apart by setting: colour by theta_I, marker by V_I, and a
/// legend of a row per angle and a row per speed (7 rows for the paper's 4 x 3 cases,
/// not 12).
pub(super) struct SettingKey {
    speeds: Vec<f64>,
    angles: Vec<f64>,
    /// The bed's marker fill ([`marker_of`]), for the speeds' rows.
    filled: bool,
}

impl SettingKey {
    /// The key of `sel`, the ensembles of one bed.
    pub(super) fn of(sel: &[&Ensemble]) -> SettingKey {
        SettingKey {
            speeds: distinct(sel, |e| e.speed_m_s),
            angles: distinct(sel, |e| e.angle_deg),
            filled: sel.first().is_some_and(|e| marker_of(&e.bed_kind).1),
        }
    }

    /// Histogram `h` of ensemble `e` as a series in its setting's style, unlabelled (the
    /// key's rows name it); `log_y` as in [`hist_series`].
    pub(super) fn histogram(&self, e: &Ensemble, h: &Histogram, log_y: bool) -> Series {
        let color = PALETTE[rank(&self.angles, e.angle_deg) % PALETTE.len()];
        let mut s = hist_series("", color, &e.bed_kind, h, log_y);
        s.marker = SPEED_MARKERS[rank(&self.speeds, e.speed_m_s) % SPEED_MARKERS.len()];
        s
    }

    /// The legend's rows, as series without points: a line per angle, a marker per speed.
    pub(super) fn legend(&self) -> Vec<Series> {
        let angles = self.angles.iter().enumerate().map(|(i, a)| {
            Series::line(
                format!("theta_I {a} deg"),
                PALETTE[i % PALETTE.len()],
                Line::Solid,
            )
        });
        let speeds = self.speeds.iter().enumerate().map(|(i, v)| {
            Series::markers(
                format!("V_I {v} m/s"),
                KEY_GREY,
                SPEED_MARKERS[i % SPEED_MARKERS.len()],
                self.filled,
            )
        });
        angles.chain(speeds).collect()
    }
}

/// The position of `x` in the sorted distinct values `v`.
fn rank(v: &[f64], x: f64) -> usize {
    v.iter().position(|&y| y == x).unwrap_or(0)
}

/// The beds' names in the order of the ensembles (which come grouped by bed).
pub(super) fn bed_names(ens: &[Ensemble]) -> Vec<&str> {
    let mut names: Vec<&str> = ens.iter().map(|e| e.bed.as_str()).collect();
    names.dedup();
    names
}

/// For each bed, the ensemble nearest (V_I, theta_I) = (v, th), nearest speed first.
pub(super) fn reference(ens: &[Ensemble], v: f64, th: f64) -> Vec<&Ensemble> {
    bed_names(ens)
        .iter()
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

pub(super) fn setting(e: &Ensemble) -> String {
    format!(
        "{} V_I {} m/s, theta_I {} deg",
        kind_label(&e.bed_kind),
        e.speed_m_s,
        e.angle_deg
    )
}

/// Colours of the timing groups G1, G2, G3.
pub(super) const GROUP_COLORS: [RGBColor; 3] = [PALETTE[1], PALETTE[0], PALETTE[2]];

pub(super) fn sym_range(x: &[f64]) -> f64 {
    let mut a: Vec<f64> = x.iter().map(|v| v.abs()).collect();
    a.sort_by(f64::total_cmp);
    let q = a
        .get(((a.len() as f64 * 0.995) as usize).min(a.len().saturating_sub(1)))
        .copied()
        .unwrap_or(1.0);
    (q * 1.1).max(0.1)
}

pub(super) fn positive_range(x: &[f64]) -> (f64, f64) {
    let p: Vec<f64> = x.iter().copied().filter(|v| *v > 0.0).collect();
    let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = p.iter().copied().fold(0.0, f64::max);
    if !lo.is_finite() || hi <= lo {
        (0.01, 10.0)
    } else {
        (lo * 0.9, hi * 1.1)
    }
}

pub(super) fn comp(e: &Ensemble, k: usize, vs: f64, group: Option<u8>) -> Vec<f64> {
    e.velocities()
        .filter(|(_, g)| group.is_none_or(|w| *g == w))
        .map(|(v, _)| v[k] / vs)
        .collect()
}

/// The span of `x` over the ensembles `keep` selects: where a law fitted to them was
/// measured, and so where its line is drawn. `None` when none is selected.
pub(super) fn measured(
    st: &[EnsembleStats],
    keep: impl Fn(&EnsembleStats) -> bool,
    x: impl Fn(&EnsembleStats) -> f64,
) -> Option<(f64, f64)> {
    let xs: Vec<f64> = st.iter().filter(|s| keep(s)).map(x).collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    lo.is_finite().then_some((lo, hi))
}

/// The zero line of a residuals panel (data minus law), across its x range or, without
/// one, its points' x span.
pub(super) fn zero_line(p: &Panel) -> Series {
    let xs = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0));
    let lo = xs.clone().fold(f64::INFINITY, f64::min);
    let hi = xs.fold(f64::NEG_INFINITY, f64::max);
    let mut s = Series::line("", PAPER, Line::Solid);
    s.points = match p.x_range {
        Some((a, b)) => vec![(a, 0.0), (b, 0.0)],
        None if lo.is_finite() => vec![(lo, 0.0), (hi, 0.0)],
        None => Vec::new(),
    };
    s
}
