//! Figs. 2 and 3: the restitution law and the ejection-number law.

use super::{difference, measured, param, verdict_count, verdict_sign, yes_no, Pair, Rows};
use crate::observables::{BedFits, Observables, Param, RestitutionFit};
use crate::paper;
use crate::stats::mean;

/// One parameter of a restitution fit.
type ParamOf = fn(&RestitutionFit) -> Param;

/// The fits of e_R = A - B sin theta_I at each speed, lowest first.
fn fits_by_speed(b: &BedFits) -> Vec<&RestitutionFit> {
    let mut f: Vec<&RestitutionFit> = b
        .restitution_by_speed
        .iter()
        .filter_map(|f| f.done())
        .filter(|f| f.speed_m_s.is_some())
        .collect();
    f.sort_by(|x, y| {
        x.speed_m_s
            .unwrap_or(0.0)
            .total_cmp(&y.speed_m_s.unwrap_or(0.0))
    });
    f
}

/// The fit at the speed nearest the paper's 25 m/s.
fn fit_near_paper(b: &BedFits) -> Option<&RestitutionFit> {
    let d =
        |f: &RestitutionFit| (f.speed_m_s.unwrap_or(0.0) - paper::RESTITUTION_FIT_SPEED_M_S).abs();
    fits_by_speed(b)
        .into_iter()
        .min_by(|x, y| d(x).total_cmp(&d(y)))
}

/// Fig. 2: A and B at the speed nearest 25 m/s (against the paper's RP values; FCC's
/// stand beside them, the paper gives RP's only), and their change with V_I, which the
/// paper finds none of.
pub(super) fn restitution_rows(rows: &mut Rows, b: &BedFits) {
    let Some(f) = fit_near_paper(b) else {
        rows.num(
            "Fig. 2",
            "e_R = A - B sin theta_I: A (needs two angles)",
            &b.bed,
            (None, None),
            paper::RESTITUTION_A,
        );
        return;
    };
    let v = f.speed_m_s.unwrap_or(0.0);
    let a_obs = format!("e_R = A - B sin theta_I: A (V_I = {v} m/s)");
    let b_obs = format!("e_R = A - B sin theta_I: B (V_I = {v} m/s)");
    if b.bed_kind == "rp" {
        rows.num("Fig. 2", &a_obs, &b.bed, param(&f.a), paper::RESTITUTION_A);
        rows.num("Fig. 2", &b_obs, &b.bed, param(&f.b), paper::RESTITUTION_B);
    } else {
        let words = "no value (RP's only; FCC above RP)";
        let none = "not compared (the paper gives RP's values only)".to_string();
        rows.qual("Fig. 2", a_obs, &b.bed, param(&f.a), words, none.clone());
        rows.qual("Fig. 2", b_obs, &b.bed, param(&f.b), words, none);
    }
    let fits = fits_by_speed(b);
    if let [lo, .., hi] = fits.as_slice() {
        let params: [(&str, ParamOf); 2] = [("A", |f| f.a), ("B", |f| f.b)];
        for (name, p) in params {
            let by_speed: Vec<String> = fits
                .iter()
                .map(|f| format!("{}: {:.3}", f.speed_m_s.unwrap_or(0.0), p(f).value))
                .collect();
            let (d, se) = difference((p(hi).value, p(hi).stderr), (p(lo).value, p(lo).stderr));
            rows.num_said(
                "Fig. 2",
                &format!(
                    "change of {name} from V_I = {} to {} m/s ({name} by V_I: {})",
                    lo.speed_m_s.unwrap_or(0.0),
                    hi.speed_m_s.unwrap_or(0.0),
                    by_speed.join(", ")
                ),
                &b.bed,
                (Some(d), se),
                0.0,
                "0 (independent of V_I)".into(),
            );
        }
    }
}

/// Fig. 3: the ejection-number law.
pub(super) fn ejection_law_rows(rows: &mut Rows, b: &BedFits) {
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

/// Figs. 2 and 3 on the settings an RP and an FCC bed both have: FCC's e_R above RP's,
/// and RP ejecting more than twice as many grains.
pub(super) fn bed_pair_rows(rows: &mut Rows, o: &Observables, names: &str, pairs: &[Pair]) {
    let above = pairs
        .iter()
        .filter(
            |(r, f)| match (r.e_r_mean, r.e_r_sem, f.e_r_mean, f.e_r_sem) {
                (Some(x), Some(sx), Some(y), Some(sy)) => y - x > 2.0 * sx.hypot(sy),
                _ => false,
            },
        )
        .count();
    rows.qual(
        "Fig. 2",
        "FCC e_R above RP's by more than two standard errors: settings where it is".into(),
        names,
        (Some(above as f64), None),
        "FCC above RP",
        verdict_count(above, pairs.len(), " settings"),
    );
    let (rp, fcc) = (pairs[0].0.bed.as_str(), pairs[0].1.bed.as_str());
    let fit = |bed: &str| {
        o.beds
            .iter()
            .find(|b| b.bed == bed)
            .and_then(fit_near_paper)
    };
    if let (Some(r), Some(f)) = (fit(rp), fit(fcc)) {
        let (d, se) = difference((f.a.value, f.a.stderr), (r.a.value, r.a.stderr));
        rows.qual(
            "Fig. 2",
            format!(
                "A of FCC - A of RP (V_I = {} m/s)",
                f.speed_m_s.unwrap_or(0.0)
            ),
            names,
            (Some(d), se),
            "FCC above RP",
            verdict_sign(Some(d), se, 1.0),
        );
    }
    let ratios: Vec<f64> = pairs
        .iter()
        .filter(|(_, b)| b.n_mean > 0.0)
        .map(|(a, b)| a.n_mean / b.n_mean)
        .collect();
    let m = mean(&ratios);
    rows.qual(
        "Fig. 3",
        "mean n RP / FCC (mean over common settings)".into(),
        names,
        (m, None),
        "more than 2",
        measured(m, |m| yes_no(m > 2.0)),
    );
}
