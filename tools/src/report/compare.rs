//! The comparison of a run's observables with the paper's values (MODEL.md,
//! "Observables and the paper's numbers").

use serde::Serialize;

use super::markdown::fmt_opt;
use crate::observables::{self, BedFits, Ensemble, EnsembleStats, Observables, Param};
use crate::paper;
use crate::stats::{mean, PowerLawFit};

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

/// The verdict on a value, or "not measured" where there is none.
fn measured(x: Option<f64>, verdict: impl FnOnce(f64) -> String) -> String {
    x.map_or("not measured".into(), verdict)
}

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
        (Some(o), _) => format!(
            "{:+.0} % from the paper (no error)",
            (o / paper - 1.0) * 100.0
        ),
    }
}

fn yes_no(ok: bool) -> String {
    if ok {
        "yes".into()
    } else {
        "no".into()
    }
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

fn param(p: &Param) -> (Option<f64>, Option<f64>) {
    (Some(p.value), p.stderr)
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
        self.0.push(Comparison {
            figure,
            observable: obs.to_string(),
            bed: bed.to_string(),
            ours,
            ours_stderr: se,
            paper: format!("{paper}"),
            paper_value: Some(paper),
            verdict: verdict_num(ours, se, paper),
        });
    }

    /// A row against one of the paper's statements (it gives no number).
    fn qual(
        &mut self,
        figure: &'static str,
        obs: String,
        bed: String,
        ours: Option<f64>,
        paper: &str,
        verdict: String,
    ) {
        self.0.push(Comparison {
            figure,
            observable: obs,
            bed,
            ours,
            ours_stderr: None,
            paper: paper.to_string(),
            paper_value: None,
            verdict,
        });
    }
}

/// The comparison table (MODEL.md, "Observables and the paper's numbers").
pub fn compare(o: &Observables, ens: &[Ensemble]) -> Vec<Comparison> {
    let mut rows = Rows::default();
    for b in &o.beds {
        restitution_rows(&mut rows, b);
        ejection_law_rows(&mut rows, b);
        energy_ratio_rows(&mut rows, b);
    }
    // FCC above RP, and RP ejecting more than twice FCC, on the settings both beds have.
    for r in &beds_of(o, "rp") {
        for f in &beds_of(o, "fcc") {
            bed_pair_rows(&mut rows, o, r, f);
        }
    }
    for b in &o.beds {
        let e = ens_of(o, &b.bed);
        angle_rows(&mut rows, b, &e, ens);
        velocity_rows(&mut rows, b, &e);
        energy_share_rows(&mut rows, b, &e);
    }
    rows.0
}

/// Fig. 2: the fit at the speed nearest 25 m/s.
fn restitution_rows(rows: &mut Rows, b: &BedFits) {
    let fits: Vec<_> = b
        .restitution_by_speed
        .iter()
        .filter_map(|f| f.done())
        .collect();
    let near = fits.iter().min_by(|x, y| {
        let d = |f: &&&observables::RestitutionFit| {
            (f.speed_m_s.unwrap_or(0.0) - paper::RESTITUTION_FIT_SPEED_M_S).abs()
        };
        d(x).total_cmp(&d(y))
    });
    if b.bed_kind == "rp" {
        match near {
            Some(f) => {
                let v = f.speed_m_s.unwrap_or(0.0);
                rows.num(
                    "Fig. 2",
                    &format!("e_R = A - B sin theta_I: A (V_I = {v} m/s)"),
                    &b.bed,
                    param(&f.a),
                    paper::RESTITUTION_A,
                );
                rows.num(
                    "Fig. 2",
                    &format!("e_R = A - B sin theta_I: B (V_I = {v} m/s)"),
                    &b.bed,
                    param(&f.b),
                    paper::RESTITUTION_B,
                );
            }
            None => {
                rows.num(
                    "Fig. 2",
                    "e_R = A - B sin theta_I: A (needs two angles)",
                    &b.bed,
                    (None, None),
                    paper::RESTITUTION_A,
                );
            }
        }
    }
}

/// Fig. 3: the ejection-number law.
fn ejection_law_rows(rows: &mut Rows, b: &BedFits) {
    if let Some((n0, zeta)) = paper::ejection_law(&b.bed_kind) {
        match b.ejection_number.done() {
            Some(f) => {
                rows.num("Fig. 3", "ejection law n0", &b.bed, param(&f.n0), n0);
                rows.num("Fig. 3", "ejection law zeta", &b.bed, param(&f.zeta), zeta);
            }
            None => rows.num(
                "Fig. 3",
                "ejection law n0, zeta (needs two speeds)",
                &b.bed,
                (None, None),
                n0,
            ),
        }
    }
}

/// Fig. 10a: E_E = r E_b.
fn energy_ratio_rows(rows: &mut Rows, b: &BedFits) {
    if let Some(f) = b.energy_ratio.done() {
        rows.num(
            "Fig. 10a",
            "E_E = r E_b: r (paper's E_E)",
            &b.bed,
            param(&f.r),
            paper::ENERGY_RATIO_R,
        );
        rows.num(
            "Fig. 10a",
            "E_E = r E_b: r (exact sums)",
            &b.bed,
            param(&f.r_exact),
            paper::ENERGY_RATIO_R,
        );
    }
}

/// Figs. 2 and 3 on the settings an RP bed `r` and an FCC bed `f` both have.
fn bed_pair_rows(rows: &mut Rows, o: &Observables, r: &str, f: &str) {
    let pairs: Vec<(&EnsembleStats, &EnsembleStats)> = ens_of(o, r)
        .into_iter()
        .filter_map(|a| {
            ens_of(o, f)
                .into_iter()
                .find(|b| b.speed_m_s == a.speed_m_s && b.angle_deg == a.angle_deg)
                .map(|b| (a, b))
        })
        .collect();
    if pairs.is_empty() {
        return;
    }
    let above = pairs
        .iter()
        .filter(|(a, b)| matches!((a.e_r_mean, b.e_r_mean), (Some(x), Some(y)) if y > x))
        .count();
    rows.qual(
        "Fig. 2",
        "FCC e_R above RP: settings where it is".into(),
        format!("{r} / {f}"),
        Some(above as f64),
        "FCC above RP",
        format!("{} of {} settings", above, pairs.len()),
    );
    let ratios: Vec<f64> = pairs
        .iter()
        .filter(|(_, b)| b.n_mean > 0.0)
        .map(|(a, b)| a.n_mean / b.n_mean)
        .collect();
    let m = mean(&ratios);
    rows.qual(
        "Fig. 3",
        "mean n RP / FCC (mean over common settings)".into(),
        format!("{r} / {f}"),
        m,
        "more than 2",
        measured(m, |m| yes_no(m > 2.0)),
    );
}

/// Figs. 4-6: the mean and peak ejection angle, and the groups' angles.
fn angle_rows(rows: &mut Rows, b: &BedFits, e: &[&EnsembleStats], ens: &[Ensemble]) {
    let kind = b.bed_kind.as_str();
    let th: Vec<f64> = e.iter().filter_map(|s| s.theta_e_mean_deg).collect();
    let m = mean(&th);
    if kind == "rp" {
        rows.qual(
            "Fig. 4",
            "mean theta_E (deg), mean over ensembles".into(),
            b.bed.clone(),
            m,
            "about 60, constant",
            measured(m, |m| {
                format!("{:+.1} deg from 60", m - paper::THETA_E_RP_DEG)
            }),
        );
    }
    let peak = b.pooled.theta_e_histogram.peak();
    match kind {
        "rp" => rows.qual(
            "Fig. 5",
            "peak of P(theta_E) (deg), all ensembles".into(),
            b.bed.clone(),
            peak,
            "about 60",
            measured(peak, |p| {
                format!("{:+.1} deg from 60", p - paper::THETA_E_RP_DEG)
            }),
        ),
        "fcc" => rows.qual(
            "Fig. 5",
            "peak of P(theta_E) (deg), all ensembles".into(),
            b.bed.clone(),
            peak,
            "above 80",
            measured(peak, |p| yes_no(p > paper::THETA_E_PEAK_FCC_MIN_DEG)),
        ),
        _ => {}
    }
    // Fig. 6: group angles, pooled.
    let sel: Vec<&Ensemble> = ens.iter().filter(|x| x.bed == b.bed).collect();
    let gm = |g: u8| {
        let v: Vec<f64> = sel
            .iter()
            .flat_map(|x| x.impacts.iter().flat_map(|a| a.ejecta.iter()))
            .filter(|x| x.group == g)
            .map(|x| x.theta_e_deg)
            .collect();
        mean(&v)
    };
    let (g1, g2, g3) = (gm(1), gm(2), gm(3));
    let ok = matches!((g1, g2, g3), (Some(a), Some(b), Some(c)) if a > c && b > c);
    rows.qual(
        "Fig. 6",
        format!(
            "mean theta_E of G1 / G2 / G3 (deg): {} / {} / {}",
            fmt_opt(g1, 1),
            fmt_opt(g2, 1),
            fmt_opt(g3, 1)
        ),
        b.bed.clone(),
        g3,
        "G1, G2 above G3",
        if g3.is_some() {
            yes_no(ok)
        } else {
            "not measured".into()
        },
    );
}

/// Figs. 7-9: the vertical component, the distributions' forms and G1's tail.
fn velocity_rows(rows: &mut Rows, b: &BedFits, e: &[&EnsembleStats]) {
    let frac: Vec<f64> = e
        .iter()
        .filter_map(|s| Some(s.vz_abs_norm_mean? / s.speed_norm_mean?))
        .collect();
    let f = mean(&frac);
    let hmax: Vec<f64> = e
        .iter()
        .filter_map(|s| Some(s.vz_abs_norm_mean? / s.vx_abs_norm_mean?.max(s.vy_abs_norm_mean?)))
        .collect();
    let hm = mean(&hmax);
    rows.qual(
        "Fig. 7",
        "mean |V_z| / mean |V| (mean over ensembles)".into(),
        b.bed.clone(),
        f,
        "the vertical component dominates",
        measured(hm, |h| {
            format!(
                "|V_z| is {h:.1} x the larger horizontal mean: {}",
                yes_no(h > 1.0)
            )
        }),
    );
    // Fig. 8: forms of the pooled distributions (KS distances, normalised units).
    let ks: Vec<String> = e
        .iter()
        .filter_map(|s| {
            Some(format!(
                "{}/{}: x {:.2}, y {:.2}, z {:.2}",
                s.speed_m_s,
                s.angle_deg,
                s.vx_norm_gaussian?.ks_distance,
                s.vy_norm_gaussian?.ks_distance,
                s.vz_norm_lognormal?.ks_distance
            ))
        })
        .collect();
    let sig: Vec<f64> = e
        .iter()
        .filter_map(|s| s.vx_norm_gaussian.map(|g| g.sigma))
        .collect();
    rows.qual(
        "Fig. 8",
        format!(
            "sigma of V_x / sqrt(2gH), mean over ensembles; KS distances (V_I/theta_I): {}",
            ks.join("; ")
        ),
        b.bed.clone(),
        mean(&sig),
        "x, y Gaussian; z log-normal; FCC x, y narrower",
        "see the KS distances (0 = perfect)".into(),
    );
    // Fig. 9: G1's tail.
    let tails: Vec<&PowerLawFit> = e
        .iter()
        .filter_map(|s| s.g1_vz_norm_power_law.as_ref())
        .collect();
    let best = tails.iter().max_by_key(|t| t.samples);
    rows.qual(
        "Fig. 9",
        format!(
            "G1 V_z power-law exponent alpha (largest G1 sample{})",
            best.map_or(String::new(), |t| format!(
                ", {} of {} in the tail",
                t.tail_samples, t.samples
            ))
        ),
        b.bed.clone(),
        best.map(|t| t.alpha),
        "power-law tail (no exponent given)",
        best.map_or("not fitted (too few G1 ejecta)".into(), |t| {
            format!("alpha {:.2} +- {:.2}", t.alpha, t.alpha_stderr)
        }),
    );
}

/// Figs. 10b,c: G1's energy share.
fn energy_share_rows(rows: &mut Rows, b: &BedFits, e: &[&EnsembleStats]) {
    let kind = b.bed_kind.as_str();
    if kind == "rp" || kind == "fcc" {
        let shares: Vec<f64> = e.iter().filter_map(|s| s.g1_energy_share).collect();
        let mn = shares.iter().copied().fold(f64::INFINITY, f64::min);
        let m = mean(&shares);
        rows.qual(
            "Fig. 10b,c",
            "G1 energy share (paper's E_E), mean over ensembles".into(),
            b.bed.clone(),
            m,
            "more than 0.8",
            measured(m, |m| {
                format!(
                    "{} (lowest ensemble {mn:.2})",
                    yes_no(m > paper::G1_ENERGY_SHARE_MIN)
                )
            }),
        );
    }
}
