//! Figs. 7-9: the ejection speed and its components, the forms of the velocity
//! distributions, and G1's power-law tail.

use super::{
    angle, change, levels, levels_text, measured, speed, verdict_count, verdict_sign, yes_no, Pair,
    Rows,
};
use crate::observables::{BedFits, Ensemble, EnsembleStats};
use crate::stats::{
    fit_gaussian, lilliefors_critical_5pc, mean, PowerLawFit, LILLIEFORS_MIN_SAMPLES,
};

/// The ensemble's mean |V_E| / sqrt(2 g H) (the mean of its splashes' means), with its error.
fn speed_norm(s: &EnsembleStats) -> Option<(f64, Option<f64>)> {
    Some((s.speed_norm_mean?, s.speed_norm_sem))
}

/// Figs. 7-9 for one bed.
pub(super) fn velocity_rows(rows: &mut Rows, b: &BedFits, e: &[&EnsembleStats], ens: &[Ensemble]) {
    speed_rows(rows, &b.bed, e);
    form_rows(rows, &b.bed, e, ens);
    group_rows(rows, &b.bed, e);
}

/// Fig. 7: the vertical component dominates; the speed grows with V_I and is flat in
/// theta_I.
fn speed_rows(rows: &mut Rows, bed: &str, e: &[&EnsembleStats]) {
    let frac: Vec<f64> = e
        .iter()
        .filter_map(|s| Some(s.vz_abs_norm_mean? / s.speed_norm_mean?))
        .collect();
    let hmax: Vec<f64> = e
        .iter()
        .filter_map(|s| Some(s.vz_abs_norm_mean? / s.vx_abs_norm_mean?.max(s.vy_abs_norm_mean?)))
        .collect();
    rows.qual(
        "Fig. 7",
        "mean |V_z| / mean |V| (mean over ensembles)".into(),
        bed,
        (mean(&frac), None),
        "the vertical component dominates",
        measured(mean(&hmax), |h| {
            format!(
                "{} (|V_z| is {h:.1} x the larger horizontal mean)",
                yes_no(h > 1.0)
            )
        }),
    );
    let by_speed = levels(e, speed, speed_norm);
    if let Some((c, se)) = change(&by_speed) {
        rows.qual(
            "Fig. 7",
            format!(
                "change of mean |V_E| / sqrt(2gH) from the lowest V_I to the highest; by V_I (m/s), mean over angles: {}",
                levels_text(&by_speed, 2)
            ),
            bed,
            (Some(c), se),
            "grows with V_I",
            verdict_sign(Some(c), se, 1.0),
        );
    }
    let by_angle = levels(e, angle, speed_norm);
    if let Some((c, se)) = change(&by_angle) {
        rows.num_said(
            "Fig. 7",
            &format!(
                "change of mean |V_E| / sqrt(2gH) from the lowest theta_I to the highest; by theta_I (deg), mean over speeds: {}",
                levels_text(&by_angle, 2)
            ),
            bed,
            (Some(c), se),
            0.0,
            "0 (flat in theta_I)".into(),
        );
    }
}

/// How many of `fits` (KS distance, samples) pass the Lilliefors test at 5 %, of those
/// large enough for it, with the largest distance.
fn lilliefors(fits: &[(f64, usize)]) -> (usize, usize, Option<f64>) {
    let tested: Vec<&(f64, usize)> = fits
        .iter()
        .filter(|(_, n)| *n >= LILLIEFORS_MIN_SAMPLES)
        .collect();
    let pass = tested
        .iter()
        .filter(|(d, n)| *d <= lilliefors_critical_5pc(*n))
        .count();
    let worst = tested
        .iter()
        .map(|(d, _)| *d)
        .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))));
    (pass, tested.len(), worst)
}

/// A row on whether a component has the paper's form in every ensemble (Lilliefors at 5 %).
fn form_row(
    rows: &mut Rows,
    figure: &'static str,
    what: &str,
    bed: &str,
    fits: &[(f64, usize)],
    paper: &str,
) {
    let (pass, of, worst) = lilliefors(fits);
    let detail = worst.map_or(String::new(), |w| {
        format!(" ensembles; largest KS distance {w:.3}")
    });
    rows.qual(
        figure,
        format!("{what}: ensembles of {LILLIEFORS_MIN_SAMPLES} ejecta or more whose KS distance is below the 5 % Lilliefors value 0.886 / sqrt(n)"),
        bed,
        (Some(pass as f64), None),
        paper,
        verdict_count(pass, of, &detail),
    );
}

/// Fig. 8: V_x and V_y Gaussian, V_z log-normal, and log-normal closer to V_z than a
/// Gaussian.
fn form_rows(rows: &mut Rows, bed: &str, e: &[&EnsembleStats], ens: &[Ensemble]) {
    let g = |f: fn(&EnsembleStats) -> Option<crate::stats::GaussianFit>| -> Vec<(f64, usize)> {
        e.iter()
            .filter_map(|s| f(s))
            .map(|g| (g.ks_distance, g.samples))
            .collect()
    };
    form_row(
        rows,
        "Fig. 8",
        "V_x Gaussian",
        bed,
        &g(|s| s.vx_norm_gaussian),
        "Gaussian",
    );
    form_row(
        rows,
        "Fig. 8",
        "V_y Gaussian",
        bed,
        &g(|s| s.vy_norm_gaussian),
        "Gaussian",
    );
    let z: Vec<(f64, usize)> = e
        .iter()
        .filter_map(|s| s.vz_norm_lognormal.map(|f| (f.ks_distance, f.samples)))
        .collect();
    form_row(rows, "Fig. 8", "V_z log-normal", bed, &z, "log-normal");
    // The KS distance does not depend on the velocity scale, so the Gaussian is fitted
    // to V_z in m/s.
    let closer: Vec<bool> = e
        .iter()
        .filter_map(|s| {
            let ln = s.vz_norm_lognormal?;
            let x = ens.iter().find(|x| x.id() == s.id)?;
            let vz: Vec<f64> = x.velocities().map(|(v, _)| v[2]).collect();
            Some(ln.ks_distance < fit_gaussian(&vz)?.ks_distance)
        })
        .collect();
    let ok = closer.iter().filter(|c| **c).count();
    rows.qual(
        "Fig. 8",
        "V_z: ensembles where the log-normal fit is closer (KS distance) than a Gaussian".into(),
        bed,
        (Some(ok as f64), None),
        "log-normal",
        verdict_count(ok, closer.len(), " ensembles"),
    );
}

/// Fig. 9: G1's V_z has a power-law tail; G2's and G3's are log-normal.
fn group_rows(rows: &mut Rows, bed: &str, e: &[&EnsembleStats]) {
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
        bed,
        (best.map(|t| t.alpha), best.map(|t| t.alpha_stderr)),
        "power-law tail (no exponent given)",
        best.map_or("not fitted (too few G1 ejecta)".into(), |t| {
            format!(
                "a tail from x_min {:.2}, fitted in {} of {} ensembles",
                t.x_min,
                tails.len(),
                e.len()
            )
        }),
    );
    for g in [2u8, 3] {
        let fits: Vec<(f64, usize)> = e
            .iter()
            .filter_map(|s| s.groups.get(usize::from(g) - 1)?.vz_norm_lognormal)
            .map(|f| (f.ks_distance, f.samples))
            .collect();
        form_row(
            rows,
            "Fig. 9",
            &format!("G{g} V_z log-normal"),
            bed,
            &fits,
            "log-normal",
        );
    }
}

/// Fig. 8: FCC's V_x and V_y narrower than RP's on every setting both beds have.
pub(super) fn bed_pair_rows(rows: &mut Rows, names: &str, pairs: &[Pair]) {
    let sig = |s: &EnsembleStats| Some((s.vx_norm_gaussian?, s.vy_norm_gaussian?));
    let narrower: Vec<bool> = pairs
        .iter()
        .filter_map(|(r, f)| {
            let ((rx, ry), (fx, fy)) = (sig(r)?, sig(f)?);
            let below = |a: crate::stats::GaussianFit, b: crate::stats::GaussianFit| {
                b.sigma - a.sigma > 2.0 * a.sigma_stderr.hypot(b.sigma_stderr)
            };
            Some(below(fx, rx) && below(fy, ry))
        })
        .collect();
    let ratio: Vec<f64> = pairs
        .iter()
        .filter_map(|(r, f)| Some(f.vx_norm_gaussian?.sigma / r.vx_norm_gaussian?.sigma))
        .collect();
    let ok = narrower.iter().filter(|n| **n).count();
    rows.qual(
        "Fig. 8",
        "sigma of V_x, FCC / RP (mean over common settings); settings where both sigma_x and sigma_y are smaller on FCC by more than two standard errors".into(),
        names,
        (mean(&ratio), None),
        "FCC x, y narrower",
        verdict_count(ok, narrower.len(), " settings"),
    );
}
