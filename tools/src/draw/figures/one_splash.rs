//! A picture of one splash from its log: the ejected grains' trajectories seen from the
//! side (x-z) and from above (x-y), and their heights over time, coloured by timing group
//! (G1-G3: thirds of the period from first contact to last ejection, paper Sect. 3.3).
//! The incident grain's path is black: free flight from its logged start to the first
//! contact (the launch state and t_c are in the record), then its logged samples up to
//! the time view's end (1.5 times the last ejection's time, or past the rebound). The
//! side and time views draw the mean surface and z_th; the time view marks the first
//! contact, the group boundaries, the last ejection and, where the box kept the rebound
//! in, the incident grain's second landing ([`crate::analyse::landing`]). A circle marks each ejected
//! grain where it crossed z_th.
//!
//! The box's walls (`[0, side]^2`, from the job meta) are drawn in the side and top
//! views and its floor (z = 0) in the side view, where they fall in the window (the side
//! view's title gives the floor's depth when it does not); a view widens to the box's
//! side when a drawn path reaches towards it, so an incident grain turned back by a wall
//! is seen meeting the wall.
//!
//! Only grains above the capture height are logged, so each trajectory starts just
//! below z_th; between samples (the job's `sample_interval_s`) it is drawn straight.

use std::collections::HashMap;

use plotters::style::RGBColor;
use splash_format::record::{ImpactRecord, TrajectoryFrame};

use super::series::GROUP_COLORS;
use crate::draw::plot::{Figure, Line, Marker, Panel, Series};
use crate::read::job::Physics;
use splash_format::log::Container;

/// Metres to centimetres, the pictures' length unit.
const CM: f64 = 100.0;
/// Width over height of a panel's plotting area (plot.rs's 640 x 480 panel less its
/// margins, caption and tick-label areas): ranges in this ratio give both axes about the
/// same scale, so a trajectory's shape is true.
const ASPECT: f64 = 1.43;
/// Points of the incident grain's free flight from launch to first contact.
const FLIGHT_POINTS: usize = 24;
const INCIDENT: RGBColor = RGBColor(0, 0, 0);
const SURFACE: RGBColor = RGBColor(150, 105, 45);
const THRESHOLD: RGBColor = RGBColor(110, 110, 110);
const LANDING: RGBColor = RGBColor(170, 0, 170);
const WALL: RGBColor = RGBColor(80, 110, 160);
/// How far beyond the box's walls (cm) a view may reach, so a wall is not on the
/// window's edge.
const WALL_MARGIN_CM: f64 = 0.5;
/// A path this close to a wall (cm; two grain radii of the paper's 1 cm grains) is
/// drawn with the wall.
const WALL_NEAR_CM: f64 = 1.0;

/// A path in time: (t in s, position in m), in time order.
type Path = Vec<(f64, [f64; 3])>;

/// One ejected grain's logged path.
struct Track {
    /// 1, 2 or 3.
    group: u8,
    points: Path,
    /// When (s) and where it crossed z_th.
    crossing: (f64, [f64; 3]),
}

/// What the picture draws of one impact.
struct Scene {
    tracks: Vec<Track>,
    incident: Path,
    /// First contact, the G1/G2 and G2/G3 boundaries, and the last ejection (s).
    boundaries: Option<[f64; 4]>,
    counts: [usize; 3],
    /// The incident grain's first contact (s).
    contact: Option<f64>,
    /// When the incident grain landed again (s).
    lands_again: Option<f64>,
    /// The collision point (x_c, y_c) (m).
    collision: [f64; 2],
    surface: f64,
    z_th: f64,
    /// The time view's end (s).
    t_end: f64,
    /// The box, when the job meta gives it (not for a bed read from a file).
    container: Option<Container>,
}

/// The incident grain's free flight from launch to `t_contact` (s), sampled.
fn free_flight(record: &ImpactRecord, gravity: f64, t_contact: f64) -> Path {
    let s = &record.setup;
    (0..=FLIGHT_POINTS)
        .map(|i| {
            let t = t_contact * i as f64 / FLIGHT_POINTS as f64;
            let p = [
                s.start_position[0] + s.start_velocity[0] * t,
                s.start_position[1] + s.start_velocity[1] * t,
                s.start_position[2] + s.start_velocity[2] * t - 0.5 * gravity * t * t,
            ];
            (t, p)
        })
        .collect()
}

fn by_time(path: &mut Path) {
    path.sort_by(|a, b| a.0.total_cmp(&b.0));
}

fn scene(
    record: &ImpactRecord,
    frames: &[TrajectoryFrame],
    p: &Physics,
    container: Option<Container>,
) -> Scene {
    let gravity = p.gravity_m_s2;
    let groups = splash_format::record::timing_groups(record);
    let mut counts = [0; 3];
    let mut slot: HashMap<u32, usize> = HashMap::new();
    let mut tracks: Vec<Track> = Vec::new();
    for (c, g) in record.ejections.iter().zip(&groups) {
        counts[*g] += 1;
        slot.insert(c.grain, tracks.len());
        tracks.push(Track {
            group: *g as u8 + 1,
            points: vec![(c.time, c.position)],
            crossing: (c.time, c.position),
        });
    }
    let incident_grain = record.setup.incident_grain;
    let contact = record.impact_time;
    let mut incident = contact.map_or_else(Vec::new, |t| free_flight(record, gravity, t));
    for f in frames {
        for (g, p) in f.grains.iter().zip(&f.positions) {
            if let Some(&k) = slot.get(g) {
                tracks[k].points.push((f.time, *p));
            } else if *g == incident_grain && contact.is_none_or(|t| f.time > t) {
                incident.push((f.time, *p));
            }
        }
    }
    if let Some(r) = record.rebound {
        incident.push((r.time, r.position));
    }
    tracks.iter_mut().for_each(|t| by_time(&mut t.points));
    let t0 = contact.unwrap_or(0.0);
    let last = record.ejections.iter().map(|e| e.time).fold(t0, f64::max);
    let span = last - t0;
    let boundaries =
        (!record.ejections.is_empty()).then(|| [t0, t0 + span / 3.0, t0 + 2.0 * span / 3.0, last]);
    let rebound = record.rebound.map_or(0.0, |r| r.time);
    let t_end = record
        .end_time
        .min((1.5 * last).max(2.0 * t0).max(1.2 * rebound));
    // The rebound is fast and may cross the box several times: its path ends with the
    // time view, while the slower ejecta are drawn to the end of the log.
    by_time(&mut incident);
    incident.retain(|(t, _)| *t <= t_end);
    Scene {
        tracks,
        incident,
        boundaries,
        counts,
        contact,
        lands_again: crate::analyse::landing::incident_lands_again(record, frames, p),
        collision: record.setup.collision_point,
        surface: record.setup.surface,
        z_th: record.setup.z_th,
        t_end,
        container,
    }
}

/// A rectangle of a panel, in its axes' units.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Window {
    x: (f64, f64),
    y: (f64, f64),
}

impl Window {
    /// The bounding box of the finite points, or `None` when there are none.
    fn around(points: impl Iterator<Item = (f64, f64)>) -> Option<Window> {
        let mut w: Option<Window> = None;
        for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
            let b = w.get_or_insert(Window {
                x: (x, x),
                y: (y, y),
            });
            b.x = (b.x.0.min(x), b.x.1.max(x));
            b.y = (b.y.0.min(y), b.y.1.max(y));
        }
        w
    }

    /// Widened by `pad` of each span (at least `min_pad`), then to the panel's aspect
    /// ratio: x about its centre; y upward only when `keep_bottom` (the bed's side).
    fn framed(self, pad: f64, min_pad: f64, keep_bottom: bool) -> Window {
        let grow = |(lo, hi): (f64, f64)| {
            let p = ((hi - lo) * pad).max(min_pad);
            (lo - p, hi + p)
        };
        let (mut x, mut y) = (grow(self.x), grow(self.y));
        let (w, h) = (x.1 - x.0, y.1 - y.0);
        if w < h * ASPECT {
            let c = 0.5 * (x.0 + x.1);
            x = (c - 0.5 * h * ASPECT, c + 0.5 * h * ASPECT);
        } else if keep_bottom {
            y.1 = y.0 + w / ASPECT;
        } else {
            let c = 0.5 * (y.0 + y.1);
            y = (c - 0.5 * w / ASPECT, c + 0.5 * w / ASPECT);
        }
        Window { x, y }
    }
}

/// The part of segment a-b inside `w` (Liang-Barsky); an end inside is returned as is.
fn clip_segment(a: (f64, f64), b: (f64, f64), w: &Window) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - w.x.0),
        (dx, w.x.1 - a.0),
        (-dy, a.1 - w.y.0),
        (dy, w.y.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
            continue;
        }
        let r = q / p;
        if p < 0.0 {
            if r > t1 {
                return None;
            }
            t0 = t0.max(r);
        } else {
            if r < t0 {
                return None;
            }
            t1 = t1.min(r);
        }
    }
    // A cut end is clamped to the window: rounding must not put it a hair outside,
    // where the plot would drop it.
    let at = |t: f64| match t {
        0.0 => a,
        1.0 => b,
        _ => (
            (a.0 + t * dx).clamp(w.x.0, w.x.1),
            (a.1 + t * dy).clamp(w.y.0, w.y.1),
        ),
    };
    Some((at(t0), at(t1)))
}

/// The pieces of a polyline inside `w`: it is cut where it leaves the window and where
/// a point is not finite.
fn clip_polyline(points: &[(f64, f64)], w: &Window) -> Vec<Vec<(f64, f64)>> {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let mut pieces = Vec::new();
    let mut piece: Vec<(f64, f64)> = Vec::new();
    for pair in points.windows(2) {
        let seg = (finite(&pair[0]) && finite(&pair[1]))
            .then(|| clip_segment(pair[0], pair[1], w))
            .flatten();
        match seg {
            Some((p, q)) => {
                if piece.last() != Some(&p) {
                    if piece.len() > 1 {
                        pieces.push(std::mem::take(&mut piece));
                    }
                    piece = vec![p];
                }
                piece.push(q);
            }
            None => {
                if piece.len() > 1 {
                    pieces.push(std::mem::take(&mut piece));
                }
                piece.clear();
            }
        }
    }
    if piece.len() > 1 {
        pieces.push(piece);
    }
    pieces
}

/// Solid lines of `color` for the pieces of `points` inside `w`; the first carries `label`.
fn lines(label: &str, color: RGBColor, points: &[(f64, f64)], w: &Window) -> Vec<Series> {
    clip_polyline(points, w)
        .into_iter()
        .enumerate()
        .map(|(i, piece)| {
            let mut s = Series::line(if i == 0 { label } else { "" }, color, Line::Solid);
            s.points = piece;
            s
        })
        .collect()
}

/// A dashed line from `a` to `b`.
fn dashed(label: &str, color: RGBColor, a: (f64, f64), b: (f64, f64)) -> Series {
    let mut s = Series::line(label, color, Line::Dashed);
    s.points = vec![a, b];
    s
}

/// The ejected grains' lines, the crossing markers (one series per group, labelled when
/// `labelled`) and the incident grain's path, each point projected by `xy`.
fn trajectories(
    sc: &Scene,
    w: &Window,
    labelled: bool,
    xy: impl Fn(f64, [f64; 3]) -> (f64, f64),
) -> Vec<Series> {
    let project =
        |path: &Path| -> Vec<(f64, f64)> { path.iter().map(|(t, p)| xy(*t, *p)).collect() };
    let mut out: Vec<Series> = sc
        .tracks
        .iter()
        .flat_map(|t| {
            lines(
                "",
                GROUP_COLORS[usize::from(t.group) - 1],
                &project(&t.points),
                w,
            )
        })
        .collect();
    let label = |text: String| if labelled { text } else { String::new() };
    out.extend(lines(
        &label("incident grain".into()),
        INCIDENT,
        &project(&sc.incident),
        w,
    ));
    for g in 1..=3u8 {
        let mut m = Series::markers(
            label(format!("G{g}: {} ejected", sc.counts[usize::from(g) - 1])),
            GROUP_COLORS[usize::from(g) - 1],
            Marker::Circle,
            true,
        );
        m.points = sc
            .tracks
            .iter()
            .filter(|t| t.group == g)
            .map(|t| xy(t.crossing.0, t.crossing.1))
            .collect();
        if !m.points.is_empty() {
            out.push(m);
        }
    }
    out
}

impl Scene {
    /// The points the spatial views frame: every ejected grain's path and the incident
    /// grain's up to its first contact (its rebound may leave the box).
    fn focus(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        let contact = self.contact.unwrap_or(f64::INFINITY);
        self.tracks
            .iter()
            .flat_map(|t| t.points.iter())
            .chain(self.incident.iter().filter(move |(t, _)| *t <= contact))
            .map(|(_, p)| *p)
    }

    /// Every drawn point: the ejecta's paths and the incident grain's to the time view's
    /// end (its rebound included).
    fn drawn(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        self.tracks
            .iter()
            .flat_map(|t| t.points.iter())
            .chain(self.incident.iter())
            .map(|(_, p)| *p)
    }

    /// The window of a spatial view around `focus` (points in cm), widened along each
    /// horizontal axis in `axes` (0: x, 1: y of the window, with `coord` their
    /// coordinate index) over the drawn paths, kept to the box and `WALL_MARGIN_CM`
    /// beyond: a path that reaches a wall brings the wall into view.
    fn reach(&self, mut w: Window, axes: &[(usize, usize)]) -> Window {
        let Some(c) = self.container else {
            return w;
        };
        let side = c.side * CM;
        let (lo, hi) = (-WALL_MARGIN_CM, side + WALL_MARGIN_CM);
        for &(axis, coord) in axes {
            let span = if axis == 0 { &mut w.x } else { &mut w.y };
            for p in self.drawn() {
                let v = (p[coord] * CM).clamp(lo, hi);
                if v.is_finite() {
                    *span = (span.0.min(v), span.1.max(v));
                }
            }
            // A path that touches a wall (its centre a radius or so from it) shows
            // the wall with the margin beyond it.
            if span.0 < WALL_NEAR_CM {
                span.0 = lo;
            }
            if span.1 > side - WALL_NEAR_CM {
                span.1 = hi;
            }
        }
        w
    }

    /// The box's walls (and, in the side view, its floor) as lines, each point
    /// projected by `xy`, clipped to `w`.
    fn walls(&self, w: &Window, side_view: bool) -> Vec<Series> {
        let Some(c) = self.container else {
            return Vec::new();
        };
        let (s, h) = (c.side * CM, c.wall_height * CM);
        let mut out = Vec::new();
        if side_view {
            out.extend(lines("box walls", WALL, &[(0.0, h), (0.0, 0.0)], w));
            out.extend(lines("", WALL, &[(s, 0.0), (s, h)], w));
            out.extend(lines("box floor", WALL, &[(0.0, 0.0), (s, 0.0)], w));
        } else {
            let outline = [(0.0, 0.0), (s, 0.0), (s, s), (0.0, s), (0.0, 0.0)];
            out.extend(lines("box walls", WALL, &outline, w));
        }
        // One legend row per label: a wall cut into pieces keeps the label on its first.
        let mut seen = Vec::new();
        for l in &mut out {
            if seen.contains(&l.label) {
                l.label.clear();
            } else {
                seen.push(l.label.clone());
            }
        }
        out
    }

    /// The surface and z_th as horizontal dashed lines across `w` (heights in cm).
    fn levels(&self, w: &Window) -> Vec<Series> {
        [
            ("surface", SURFACE, self.surface),
            ("z_th", THRESHOLD, self.z_th),
        ]
        .into_iter()
        .map(|(label, color, z)| dashed(label, color, (w.x.0, z * CM), (w.x.1, z * CM)))
        .collect()
    }
}

fn panel(title: &str, x_label: &str, y_label: &str, w: Window, series: Vec<Series>) -> Panel {
    Panel {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        x_range: Some(w.x),
        y_range: Some(w.y),
        series,
        ..Default::default()
    }
}

/// Side view: x-z, looking along +y.
fn side_view(sc: &Scene) -> Panel {
    // Half a centimetre of bed under the collision point.
    let bottom = (sc.collision[0] * CM, sc.surface * CM - 0.5);
    let w = Window::around(sc.focus().map(|p| (p[0] * CM, p[2] * CM)).chain([bottom]))
        .expect("the window holds the bottom point");
    let w = sc.reach(w, &[(0, 0)]).framed(0.05, 0.5, true);
    let mut series = sc.walls(&w, true);
    series.extend(trajectories(sc, &w, true, |_, p| (p[0] * CM, p[2] * CM)));
    series.extend(sc.levels(&w));
    // The floor lies a bed's depth below the splash; the title says where when the
    // window does not reach it.
    let title = match sc.container {
        Some(_) if w.y.0 > 0.0 => format!(
            "side view (x-z); the floor, z = 0, is {:.1} cm below the surface",
            sc.surface * CM
        ),
        _ => "side view (x-z)".into(),
    };
    panel(&title, "x (cm)", "z (cm)", w, series)
}

/// Top view: x-y, looking down.
fn top_view(sc: &Scene) -> Panel {
    let centre = (sc.collision[0] * CM, sc.collision[1] * CM);
    let w = Window::around(sc.focus().map(|p| (p[0] * CM, p[1] * CM)).chain([centre]))
        .expect("the window holds the collision point");
    let w = sc.reach(w, &[(0, 0), (1, 1)]).framed(0.05, 0.5, false);
    let mut series = sc.walls(&w, false);
    series.extend(trajectories(sc, &w, false, |_, p| (p[0] * CM, p[1] * CM)));
    panel("top view (x-y)", "x (cm)", "y (cm)", w, series)
}

/// Height over time, with the first contact, the group boundaries, the last ejection
/// and the incident grain's second landing marked.
fn time_view(sc: &Scene) -> Panel {
    let t_end = sc.t_end * 1e3;
    let heights = sc
        .tracks
        .iter()
        .flat_map(|t| t.points.iter())
        .chain(sc.incident.iter())
        .filter(|(t, _)| *t <= sc.t_end)
        .map(|(_, p)| (0.0, p[2] * CM));
    let bottom = (t_end, sc.surface * CM - 0.5);
    let mut w = Window::around(heights.chain([bottom])).expect("the window holds the bottom point");
    w.x = (0.0, t_end);
    w.y.1 += 0.08 * (w.y.1 - w.y.0);
    let mut series = trajectories(sc, &w, false, |t, p| (t * 1e3, p[2] * CM));
    series.extend(sc.levels(&w));
    let (lo, hi) = w.y;
    let mark = |label: &str, color, t: f64| dashed(label, color, (t * 1e3, lo), (t * 1e3, hi));
    if let Some(t0) = sc.contact {
        series.push(mark("first contact", INCIDENT, t0));
    }
    if let Some([_, t1, t2, t3]) = sc.boundaries {
        series.push(mark("G1 | G2 | G3 boundaries", THRESHOLD, t1));
        series.push(mark("", THRESHOLD, t2));
        series.push(mark("last ejection", GROUP_COLORS[2], t3));
    }
    if let Some(t) = sc.lands_again.filter(|t| *t <= sc.t_end) {
        series.push(mark("incident grain lands again", LANDING, t));
    }
    panel(
        "height over time",
        "t since launch (ms)",
        "z (cm)",
        w,
        series,
    )
}

/// The picture of the impact `record` with its logged `frames` (the grain and gravity
/// `p` for the incident grain's free flight and second landing) in the box `container`
/// (`None`: no walls drawn), named `name` and titled `title`.
pub fn figure(
    record: &ImpactRecord,
    frames: &[TrajectoryFrame],
    p: &Physics,
    container: Option<Container>,
    name: &str,
    title: &str,
) -> Figure {
    let sc = scene(record, frames, p, container);
    Figure {
        name: name.into(),
        title: title.into(),
        panels: vec![side_view(&sc), top_view(&sc), time_view(&sc)],
        columns: 3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: Window = Window {
        x: (0.0, 1.0),
        y: (0.0, 1.0),
    };

    #[test]
    fn a_polyline_is_cut_where_it_leaves_the_window() {
        let pts = [
            (0.5, 0.5),
            (1.5, 0.5),
            (1.5, 0.8),
            (0.5, 0.8),
            (f64::NAN, 0.0),
            (0.2, 0.2),
            (0.3, 0.3),
        ];
        let pieces = clip_polyline(&pts, &UNIT);
        assert_eq!(
            pieces,
            vec![
                vec![(0.5, 0.5), (1.0, 0.5)],
                vec![(1.0, 0.8), (0.5, 0.8)],
                vec![(0.2, 0.2), (0.3, 0.3)],
            ]
        );
        assert!(clip_polyline(&[(2.0, 2.0), (3.0, 3.0)], &UNIT).is_empty());
    }

    #[test]
    fn a_framed_window_has_the_panels_aspect_and_keeps_its_bottom() {
        let w = Window {
            x: (0.0, 1.0),
            y: (0.0, 10.0),
        }
        .framed(0.0, 0.0, true);
        assert_eq!(w.y, (0.0, 10.0));
        assert!(((w.x.1 - w.x.0) / (w.y.1 - w.y.0) - ASPECT).abs() < 1e-12);
        let w = Window {
            x: (0.0, 10.0),
            y: (2.0, 3.0),
        }
        .framed(0.0, 0.0, true);
        assert_eq!(w.y.0, 2.0);
        assert!(((w.x.1 - w.x.0) / (w.y.1 - w.y.0) - ASPECT).abs() < 1e-12);
    }
}
