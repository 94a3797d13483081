//! Figs. 4-6: the mean ejection angle of each case and its trends, the peak of
//! P(theta_E), and the timing groups' angles.

use super::{
    angle, change, levels, levels_text, measured, speed, verdict_count, verdict_sign, yes_no, Pair,
    Rows,
};
use crate::observables::{theta_e_histogram, BedFits, Ensemble, EnsembleStats, THETA_E_BIN_DEG};
use crate::paper;
use crate::report::markdown::fmt_opt;
use crate::stats::mean;

/// The ensemble's mean theta_E (the mean of its splashes' means) with its error.
fn theta(s: &EnsembleStats) -> Option<(f64, Option<f64>)> {
    Some((s.theta_e_mean_deg?, s.theta_e_sem_deg))
}

/// Figs. 4-6 for one bed.
pub(super) fn angle_rows(
    rows: &mut Rows,
    b: &BedFits,
    e: &[&EnsembleStats],
    ens: &[Ensemble],
    lift: f64,
) {
    let mine: Vec<&Ensemble> = ens.iter().filter(|x| x.bed == b.bed).collect();
    surface_angle_row(rows, &b.bed, e, &mine, lift);
    match b.bed_kind.as_str() {
        "rp" => {
            mean_angle_rows_rp(rows, &b.bed, e);
            pooled_peak_row(rows, b);
            peaks_by_angle_row_rp(rows, &b.bed, &mine);
        }
        "fcc" => {
            mean_angle_rows_fcc(rows, &b.bed, e);
            pooled_peak_row(rows, b);
        }
        _ => {}
    }
    group_rows(rows, b, &mine);
}

/// A grain's theta_E (deg) with its v_z raised ballistically by `lift` = 2 g z_th: the
/// angle it would have had at the surface in free flight.
fn surface_angle_deg(v: [f64; 3], lift: f64) -> f64 {
    let vz = (v[2] * v[2] + lift).sqrt();
    vz.atan2(v[0].hypot(v[1])).to_degrees()
}

/// Fig. 4, a diagnostic of where V_E is read: the mean theta_E (of the splashes' means,
/// over the ensembles) with each crossing's v_z raised ballistically to the surface,
/// beside the mean at the crossing. The paper does not say where it reads V_E.
fn surface_angle_row(
    rows: &mut Rows,
    bed: &str,
    e: &[&EnsembleStats],
    mine: &[&Ensemble],
    lift: f64,
) {
    let per_ensemble: Vec<f64> = mine
        .iter()
        .filter_map(|x| mean(&x.splash_means(|j| surface_angle_deg(j.velocity_m_s, lift))))
        .collect();
    let at_crossing = mean(
        &e.iter()
            .filter_map(|s| s.theta_e_mean_deg)
            .collect::<Vec<_>>(),
    );
    let raised = mean(&per_ensemble);
    rows.qual(
        "Fig. 4",
        "mean theta_E (deg) with each crossing's v_z raised ballistically to the surface, sqrt(v_z^2 + 2 g z_th), mean over ensembles (where V_E is read)".into(),
        bed,
        (raised, None),
        if bed.contains("fcc") { "higher than RP" } else { "about 60" },
        match (raised, at_crossing) {
            (Some(r), Some(c)) => format!("a diagnostic: {c:.1} deg at the crossing, {r:.1} at the surface"),
            _ => "not measured".into(),
        },
    );
}

/// Fig. 4, RP: each case's mean theta_E against the paper's 60 degrees, and its change
/// with V_I and with theta_I, of which the paper sees none.
fn mean_angle_rows_rp(rows: &mut Rows, bed: &str, e: &[&EnsembleStats]) {
    for s in e {
        rows.num_said(
            "Fig. 4",
            &format!(
                "mean theta_E (deg), V_I = {} m/s, theta_I = {} deg",
                s.speed_m_s, s.angle_deg
            ),
            bed,
            (s.theta_e_mean_deg, s.theta_e_sem_deg),
            paper::THETA_E_RP_DEG,
            "about 60".into(),
        );
    }
    for (key, what, unit) in [
        (speed as fn(&EnsembleStats) -> f64, "V_I", "m/s"),
        (angle, "theta_I", "deg"),
    ] {
        let l = levels(e, key, theta);
        if let Some((c, se)) = change(&l) {
            rows.num_said(
                "Fig. 4",
                &format!(
                    "change of mean theta_E (deg) from the lowest {what} to the highest; by {what} ({unit}), mean over the others: {}",
                    levels_text(&l, 1)
                ),
                bed,
                (Some(c), se),
                0.0,
                "0 (constant)".into(),
            );
        }
    }
}

/// Fig. 4, FCC: its mean theta_E falls with V_I.
fn mean_angle_rows_fcc(rows: &mut Rows, bed: &str, e: &[&EnsembleStats]) {
    let l = levels(e, speed, theta);
    if let Some((c, se)) = change(&l) {
        rows.qual(
            "Fig. 4",
            format!(
                "change of mean theta_E (deg) from the lowest V_I to the highest; by V_I (m/s), mean over angles: {}",
                levels_text(&l, 1)
            ),
            bed,
            (Some(c), se),
            "falling with V_I",
            verdict_sign(Some(c), se, -1.0),
        );
    }
}

/// Fig. 5: the peak of P(theta_E) over all the bed's ejecta, near 60 degrees on RP (to
/// the resolution of the bins) and above 80 on FCC.
fn pooled_peak_row(rows: &mut Rows, b: &BedFits) {
    let peak = b.pooled.theta_e_histogram.peak();
    let rp = b.bed_kind == "rp";
    let verdict = measured(peak, |p| {
        if rp {
            let off = p - paper::THETA_E_RP_DEG;
            format!(
                "{} ({off:+.1} deg from 60; one bin is {THETA_E_BIN_DEG})",
                yes_no(off.abs() <= THETA_E_BIN_DEG)
            )
        } else {
            yes_no(p > paper::THETA_E_PEAK_FCC_MIN_DEG)
        }
    });
    rows.qual(
        "Fig. 5",
        format!("peak of P(theta_E) (deg, {THETA_E_BIN_DEG}-degree bins), all ensembles"),
        &b.bed,
        (peak, None),
        if rp { "about 60" } else { "above 80" },
        verdict,
    );
}

/// Fig. 5, RP: the peak of P(theta_E) of each theta_I, pooled over speeds, the same at
/// every theta_I to the resolution of the bins.
fn peaks_by_angle_row_rp(rows: &mut Rows, bed: &str, mine: &[&Ensemble]) {
    let mut angles: Vec<f64> = mine.iter().map(|x| x.angle_deg).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup();
    let peaks: Vec<(f64, f64)> = angles
        .iter()
        .filter_map(|&a| {
            let th: Vec<f64> = mine
                .iter()
                .filter(|x| x.angle_deg == a)
                .flat_map(|x| x.ejection_angles_deg(None))
                .collect();
            Some((a, theta_e_histogram(&th).peak()?))
        })
        .collect();
    if peaks.len() > 1 {
        let (lo, hi) = peaks
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (_, p)| {
                (l.min(*p), h.max(*p))
            });
        let text: Vec<String> = peaks.iter().map(|(a, p)| format!("{a}: {p}")).collect();
        rows.qual(
            "Fig. 5",
            format!(
                "peak of P(theta_E) (deg) by theta_I (deg), pooled over speeds: {}",
                text.join(", ")
            ),
            bed,
            (Some(hi - lo), None),
            "independent of theta_I",
            format!(
                "{} (the peaks span {:.0} deg; one bin is {THETA_E_BIN_DEG})",
                yes_no(hi - lo <= THETA_E_BIN_DEG),
                hi - lo
            ),
        );
    }
}

/// Fig. 6: G1 and G2 leave at higher angles than G3; on FCC their P(theta_E) peaks near
/// 90 degrees.
fn group_rows(rows: &mut Rows, b: &BedFits, mine: &[&Ensemble]) {
    let of_group = |g: u8| -> Vec<f64> {
        mine.iter()
            .flat_map(|x| x.ejection_angles_deg(Some(g)))
            .collect()
    };
    let (t1, t2, t3) = (of_group(1), of_group(2), of_group(3));
    let (g1, g2, g3) = (mean(&t1), mean(&t2), mean(&t3));
    let ok = matches!((g1, g2, g3), (Some(a), Some(b), Some(c)) if a > c && b > c);
    rows.qual(
        "Fig. 6",
        format!(
            "mean theta_E of G1 / G2 / G3 (deg): {} / {} / {}",
            fmt_opt(g1, 1),
            fmt_opt(g2, 1),
            fmt_opt(g3, 1)
        ),
        &b.bed,
        (g3, None),
        "G1, G2 above G3",
        if g3.is_some() {
            yes_no(ok)
        } else {
            "not measured".into()
        },
    );
    if b.bed_kind == "fcc" {
        let (p1, p2) = (theta_e_histogram(&t1).peak(), theta_e_histogram(&t2).peak());
        let high = |p: Option<f64>| p.is_some_and(|p| p > paper::THETA_E_PEAK_FCC_MIN_DEG);
        rows.qual(
            "Fig. 6",
            format!(
                "peak of P(theta_E) of G1 / G2 (deg, {THETA_E_BIN_DEG}-degree bins): {} / {}",
                fmt_opt(p1, 1),
                fmt_opt(p2, 1)
            ),
            &b.bed,
            (p1, None),
            "near 90",
            match (p1, p2) {
                (Some(_), Some(_)) => format!(
                    "{} (above 80: G1 {}, G2 {})",
                    yes_no(high(p1) && high(p2)),
                    yes_no(high(p1)),
                    yes_no(high(p2))
                ),
                _ => "not measured".into(),
            },
        );
    }
}

/// Fig. 4: FCC's mean theta_E above RP's on every setting both beds have.
pub(super) fn bed_pair_rows(rows: &mut Rows, names: &str, pairs: &[Pair]) {
    let diffs: Vec<(f64, Option<f64>)> = pairs
        .iter()
        .filter_map(|(r, f)| {
            let (r, f) = (theta(r)?, theta(f)?);
            Some(super::difference(f, r))
        })
        .collect();
    let above = diffs
        .iter()
        .filter(|(d, se)| se.map_or(*d > 0.0, |se| *d > 2.0 * se))
        .count();
    let m = mean(&diffs.iter().map(|(d, _)| *d).collect::<Vec<_>>());
    rows.qual(
        "Fig. 4",
        "mean theta_E of FCC - RP (deg), mean over common settings".into(),
        names,
        (m, None),
        "FCC higher",
        verdict_count(
            above,
            diffs.len(),
            " settings above by more than two standard errors",
        ),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grain crossing horizontally at 1 m/s had v_z^2 = 2 g z_th at the surface; with
    /// 2 g z_th = 1 m^2/s^2 it left at 45 degrees. No lift leaves the angle as it is.
    #[test]
    fn raising_to_the_surface_adds_two_g_z_th_to_vz_squared() {
        assert!((surface_angle_deg([1.0, 0.0, 0.0], 1.0) - 45.0).abs() < 1e-12);
        assert!((surface_angle_deg([0.6, 0.8, 1.0], 0.0) - 45.0).abs() < 1e-12);
        assert!(surface_angle_deg([0.3, 0.0, 0.4], 0.2) > surface_angle_deg([0.3, 0.0, 0.4], 0.0));
    }
}
