//! Fig. 10: the ejected energy against the energy the bed took, and the timing groups'
//! shares of it.

use super::{measured, param, verdict_count, yes_no, Rows};
use crate::observables::{BedFits, EnsembleStats};
use crate::paper;
use crate::report::markdown::fmt_opt;
use crate::stats::mean;

/// Fig. 10a: E_E = r E_b, with the paper's E_E and with the exact sums.
pub(super) fn energy_ratio_rows(rows: &mut Rows, b: &BedFits) {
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

/// Figs. 10b,c: the groups' mean shares, and the ensembles where G1 holds more than 80 %
/// of the ejected energy (within two standard errors).
pub(super) fn energy_share_rows(rows: &mut Rows, b: &BedFits, e: &[&EnsembleStats]) {
    let share_mean = |f: fn(&EnsembleStats) -> Option<f64>| {
        mean(&e.iter().filter_map(|s| f(s)).collect::<Vec<_>>())
    };
    let (g1, g2, g3) = (
        share_mean(|s| s.g1_energy_share),
        share_mean(|s| s.g2_energy_share),
        share_mean(|s| s.g3_energy_share),
    );
    let min = paper::G1_ENERGY_SHARE_MIN;
    rows.qual(
        "Fig. 10b,c",
        format!(
            "G1 energy share (paper's E_E), mean over ensembles (G2 {}, G3 {})",
            fmt_opt(g2, 2),
            fmt_opt(g3, 2)
        ),
        &b.bed,
        (g1, None),
        "more than 0.8",
        measured(g1, |m| yes_no(m > min)),
    );
    let shares: Vec<(&EnsembleStats, f64, Option<f64>)> = e
        .iter()
        .filter_map(|s| Some((*s, s.g1_energy_share?, s.g1_energy_share_sem)))
        .collect();
    let below: Vec<String> = shares
        .iter()
        .filter(|(_, g, se)| match se {
            Some(se) => g + 2.0 * se < min,
            None => *g < min,
        })
        .map(|(s, g, se)| {
            let pm = se.map_or(String::new(), |se| format!(" ± {se:.2}"));
            format!("{}/{}: {g:.2}{pm}", s.speed_m_s, s.angle_deg)
        })
        .collect();
    let detail = if below.is_empty() {
        String::new()
    } else {
        format!(
            "; below by more than two standard errors: {}",
            below.join(", ")
        )
    };
    rows.qual(
        "Fig. 10b,c",
        "ensembles whose G1 energy share (paper's E_E, bootstrap errors) is above 0.8 or within two standard errors of it".into(),
        &b.bed,
        (Some((shares.len() - below.len()) as f64), None),
        "more than 0.8",
        verdict_count(shares.len() - below.len(), shares.len(), &detail),
    );
}
