//! The comparison of a run's observables with the paper's values (MODEL.md,
//! "Observables and the paper's numbers"): one row per observable and bed, with our value
//! and its standard error, the paper's value or words, and a verdict in standard errors
//! wherever the paper gives a number or a direction.

mod angles;
mod energy;
mod laws;
mod velocities;

use serde::Serialize;

use crate::observables::{EnsembleStats, Observables, Param};

/// One row of the comparison with the paper.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub figure: &'static str,
    pub observable: String,
    pub bed: String,
    pub ours: Option<f64>,
    pub ours_stderr: Option<f64>,
    /// The paper's value, or its words where it gives no number.
    pub paper: String,
    pub paper_value: Option<f64>,
    pub verdict: String,
}

/// The comparison table (MODEL.md, "Observables and the paper's numbers").
pub fn compare(o: &Observables, ens: &[crate::observables::Ensemble]) -> Vec<Comparison> {
    let mut rows = Rows::default();
    for b in &o.beds {
        laws::restitution_rows(&mut rows, b);
        laws::ejection_law_rows(&mut rows, b);
        energy::energy_ratio_rows(&mut rows, b);
    }
    // FCC against RP on the settings both beds have.
    for r in &beds_of(o, "rp") {
        for f in &beds_of(o, "fcc") {
            let pairs = common_settings(o, r, f);
            if !pairs.is_empty() {
                let names = format!("{r} / {f}");
                laws::bed_pair_rows(&mut rows, o, &names, &pairs);
                angles::bed_pair_rows(&mut rows, &names, &pairs);
                velocities::bed_pair_rows(&mut rows, &names, &pairs);
            }
        }
    }
    for b in &o.beds {
        let e = ens_of(o, &b.bed);
        // Raising a crossing's v_z to the surface adds 2 g z_th to v_z^2.
        let lift = 2.0 * o.physics.gravity_m_s2 * o.scales.threshold_height_m;
        angles::angle_rows(&mut rows, b, &e, ens, lift);
        velocities::velocity_rows(&mut rows, b, &e, ens);
        energy::energy_share_rows(&mut rows, b, &e);
    }
    rows.0
}

/// A verdict on `ours` against the paper's number: within two standard errors or not.
fn verdict_num(ours: Option<f64>, se: Option<f64>, paper: f64) -> String {
    match (ours, se) {
        (None, _) => "not measured".into(),
        (Some(o), Some(s)) if s > 0.0 => {
            let z = (o - paper) / s;
            if z.abs() <= 2.0 {
                format!("agrees ({z:+.1} standard errors)")
            } else {
                format!("differs by {z:+.1} standard errors")
            }
        }
        (Some(o), _) if paper != 0.0 => format!(
            "{:+.0} % from the paper (no error)",
            (o / paper - 1.0) * 100.0
        ),
        (Some(o), _) => format!("{o:+.3} from the paper (no error)"),
    }
}

/// A verdict on a change the paper says has the sign of `sign` (+1 grows, -1 falls):
/// "yes" when it is more than two standard errors that way.
fn verdict_sign(change: Option<f64>, se: Option<f64>, sign: f64) -> String {
    match (change, se) {
        (None, _) => "not measured".into(),
        (Some(c), Some(s)) if s > 0.0 => {
            let z = c / s;
            format!("{} ({z:+.1} standard errors)", yes_no(z * sign > 2.0))
        }
        (Some(c), _) => format!("{} (no error)", yes_no(c * sign > 0.0)),
    }
}

/// A verdict on a count of ensembles that bear a statement out.
fn verdict_count(ok: usize, of: usize, detail: &str) -> String {
    if of == 0 {
        "not measured".into()
    } else {
        format!("{} ({ok} of {of}{detail})", yes_no(ok == of))
    }
}

fn yes_no(ok: bool) -> String {
    if ok {
        "yes".into()
    } else {
        "no".into()
    }
}

/// The verdict on a value, or "not measured" where there is none.
fn measured(x: Option<f64>, verdict: impl FnOnce(f64) -> String) -> String {
    x.map_or("not measured".into(), verdict)
}

fn beds_of(o: &Observables, kind: &str) -> Vec<String> {
    o.beds
        .iter()
        .filter(|b| b.bed_kind == kind)
        .map(|b| b.bed.clone())
        .collect()
}

fn ens_of<'a>(o: &'a Observables, bed: &str) -> Vec<&'a EnsembleStats> {
    o.ensembles.iter().filter(|e| e.bed == bed).collect()
}

/// An RP ensemble and the FCC ensemble of the same (V_I, theta_I).
type Pair<'a> = (&'a EnsembleStats, &'a EnsembleStats);

fn common_settings<'a>(o: &'a Observables, r: &str, f: &str) -> Vec<Pair<'a>> {
    ens_of(o, r)
        .into_iter()
        .filter_map(|a| {
            ens_of(o, f)
                .into_iter()
                .find(|b| b.speed_m_s == a.speed_m_s && b.angle_deg == a.angle_deg)
                .map(|b| (a, b))
        })
        .collect()
}

fn param(p: &Param) -> (Option<f64>, Option<f64>) {
    (Some(p.value), p.stderr)
}

/// A difference a - b with the error of independent estimates.
fn difference(a: (f64, Option<f64>), b: (f64, Option<f64>)) -> (f64, Option<f64>) {
    let se = match (a.1, b.1) {
        (Some(x), Some(y)) => Some(x.hypot(y)),
        _ => None,
    };
    (a.0 - b.0, se)
}

/// One level of a setting (a speed or an angle): the mean of its ensembles' values and
/// the error of that mean, sqrt(sum se^2) / k over its k ensembles (independent impacts).
#[derive(Clone, Copy, Debug)]
struct Level {
    at: f64,
    value: f64,
    stderr: Option<f64>,
}

/// The levels of the setting `key`, lowest first, of the value `val` (with its error).
fn levels(
    e: &[&EnsembleStats],
    key: fn(&EnsembleStats) -> f64,
    val: impl Fn(&EnsembleStats) -> Option<(f64, Option<f64>)>,
) -> Vec<Level> {
    let mut at: Vec<f64> = e.iter().map(|s| key(s)).collect();
    at.sort_by(f64::total_cmp);
    at.dedup();
    at.into_iter()
        .filter_map(|x| {
            let v: Vec<(f64, Option<f64>)> = e
                .iter()
                .filter(|s| key(s) == x)
                .filter_map(|s| val(s))
                .collect();
            if v.is_empty() {
                return None;
            }
            let k = v.len() as f64;
            let se = v
                .iter()
                .map(|(_, s)| s.map(|s| s * s))
                .sum::<Option<f64>>()
                .map(|s2| s2.sqrt() / k);
            Some(Level {
                at: x,
                value: v.iter().map(|(m, _)| m).sum::<f64>() / k,
                stderr: se,
            })
        })
        .collect()
}

/// The change from the lowest level to the highest, with its error.
fn change(levels: &[Level]) -> Option<(f64, Option<f64>)> {
    let (a, b) = (levels.first()?, levels.last()?);
    (levels.len() > 1).then(|| difference((b.value, b.stderr), (a.value, a.stderr)))
}

/// "10: 53.1 ± 0.6, 25: 55.8 ± 0.3" for the row's observable.
fn levels_text(levels: &[Level], d: usize) -> String {
    levels
        .iter()
        .map(|l| match l.stderr {
            Some(s) => format!("{}: {:.d$} ± {s:.d$}", l.at, l.value),
            None => format!("{}: {:.d$}", l.at, l.value),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn speed(s: &EnsembleStats) -> f64 {
    s.speed_m_s
}

fn angle(s: &EnsembleStats) -> f64 {
    s.angle_deg
}

/// The rows of the comparison, in the order they are added.
#[derive(Default)]
struct Rows(Vec<Comparison>);

impl Rows {
    /// A row against one of the paper's numbers, with a verdict in standard errors.
    fn num(
        &mut self,
        figure: &'static str,
        obs: &str,
        bed: &str,
        (ours, se): (Option<f64>, Option<f64>),
        paper: f64,
    ) {
        self.num_said(figure, obs, bed, (ours, se), paper, format!("{paper}"));
    }

    /// As [`Rows::num`], with the paper's words for its number ("0 (constant)").
    fn num_said(
        &mut self,
        figure: &'static str,
        obs: &str,
        bed: &str,
        (ours, se): (Option<f64>, Option<f64>),
        paper: f64,
        words: String,
    ) {
        self.0.push(Comparison {
            figure,
            observable: obs.to_string(),
            bed: bed.to_string(),
            ours,
            ours_stderr: se,
            paper: words,
            paper_value: Some(paper),
            verdict: verdict_num(ours, se, paper),
        });
    }

    /// A row against one of the paper's statements (it gives no number).
    fn qual(
        &mut self,
        figure: &'static str,
        obs: String,
        bed: &str,
        (ours, se): (Option<f64>, Option<f64>),
        paper: &str,
        verdict: String,
    ) {
        self.0.push(Comparison {
            figure,
            observable: obs,
            bed: bed.to_string(),
            ours,
            ours_stderr: se,
            paper: paper.to_string(),
            paper_value: None,
            verdict,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two standard errors is the line between agreeing and differing, both ways.
    #[test]
    fn verdicts_draw_the_line_at_two_standard_errors() {
        assert!(verdict_num(Some(1.19), Some(0.1), 1.0).starts_with("agrees"));
        assert!(verdict_num(Some(1.21), Some(0.1), 1.0).starts_with("differs by +2.1"));
        assert!(verdict_num(Some(0.79), Some(0.1), 1.0).starts_with("differs by -2.1"));
        assert_eq!(
            verdict_sign(Some(-0.3), Some(0.1), -1.0),
            "yes (-3.0 standard errors)"
        );
        assert_eq!(
            verdict_sign(Some(-0.1), Some(0.1), -1.0),
            "no (-1.0 standard errors)"
        );
        assert_eq!(
            verdict_sign(Some(0.3), Some(0.1), -1.0),
            "no (+3.0 standard errors)"
        );
        assert_eq!(verdict_count(3, 4, ""), "no (3 of 4)");
        assert_eq!(verdict_count(0, 0, ""), "not measured");
    }

    /// A level's error is that of the mean of independent estimates; the change from the
    /// lowest level to the highest adds the two in quadrature.
    #[test]
    fn levels_average_ensembles_and_their_errors() {
        let l = [
            Level {
                at: 10.0,
                value: 50.0,
                stderr: Some(0.3),
            },
            Level {
                at: 40.0,
                value: 54.0,
                stderr: Some(0.4),
            },
        ];
        let (c, se) = change(&l).unwrap();
        assert_eq!(c, 4.0);
        assert!((se.unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(levels_text(&l, 1), "10: 50.0 ± 0.3, 40: 54.0 ± 0.4");
        assert!(change(&l[..1]).is_none());
    }
}
