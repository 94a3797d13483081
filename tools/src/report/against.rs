//! The report's sections on the paper's claims: the verdicts in scope, the claims not
//! compared and not comparable, and the one-screen summary `results/README.md` opens
//! with.

use std::fmt::Write as _;

use super::evaluate::{any_comparable, ClaimResult, Evaluation, Outcome};

/// The distinct reasons claims are not comparable, in the claims' order.
fn reasons(results: &[ClaimResult]) -> String {
    let mut seen: Vec<&str> = Vec::new();
    for r in results {
        if let Outcome::NotComparable { reason } = &r.outcome {
            if !seen.contains(&reason.as_str()) {
                seen.push(reason);
            }
        }
    }
    seen.join("; ")
}

/// Decimals for a value of this size and error: two significant digits of the error,
/// or three of the value without one.
pub(super) fn digits(x: f64, err: f64) -> usize {
    let (scale, sig) = if err > 0.0 {
        (err, 2.0)
    } else {
        (x.abs(), 3.0)
    };
    if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
        return 3;
    }
    (sig - 1.0 - scale.log10().floor()).clamp(0.0, 6.0) as usize
}

/// "0.91 ± 0.02", to two significant digits of the error (or three decimals without).
pub fn number(x: f64, err: Option<f64>) -> String {
    let d = digits(x, err.unwrap_or(0.0));
    match err {
        Some(e) => format!("{x:.d$} ± {e:.d$}"),
        None => format!("{x:.d$}"),
    }
}

/// "49.0 ± 0.8 (stat) ± 10.0 (sys)".
pub fn ours_text(e: &Evaluation) -> String {
    let m = &e.ours;
    let d = digits(m.value, e.band.half_width());
    let mut s = format!("{:.d$}", m.value);
    if let Some(se) = m.stderr {
        let _ = write!(s, " ± {se:.d$} (stat)");
    }
    if !e.readings.is_empty() {
        let _ = write!(s, " ± {:.d$} (sys)", e.band.systematic);
    }
    if m.resolution > 0.0 {
        let _ = write!(s, " ± {:.d$} (bins)", m.resolution);
    }
    s
}

fn readings_text(e: &Evaluation) -> String {
    let d = digits(e.ours.value, e.band.half_width());
    let parts: Vec<String> = e
        .readings
        .iter()
        .map(|r| match (r.value, &r.not_measured) {
            (Some(v), _) => format!("{}: {v:.d$}", r.reading),
            (None, Some(why)) => format!("{}: not measured ({why})", r.reading),
            (None, None) => format!("{}: -", r.reading),
        })
        .collect();
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join("; ")
    }
}

pub(super) fn verdict_text(e: &Evaluation) -> String {
    let mut s = match e.verdict {
        super::verdict::Verdict::Differs { by, widths } => {
            let d = digits(by, e.band.half_width());
            format!("differs by {by:+.d$} ({widths:.1} x the band)")
        }
        ref v => v.text(),
    };
    if e.verdict.differs() && !e.readings.is_empty() {
        if let Some((name, v)) = &e.closest {
            let d = digits(*v, e.band.half_width());
            let _ = write!(s, "; closest: {name} ({v:.d$})");
        }
    }
    s
}

/// "## Against the paper": the claims evaluated in their scope, then those not
/// compared and those not comparable. A run that matches none of the paper's set-up
/// gets one line instead.
pub fn markdown(s: &mut String, results: &[ClaimResult]) {
    if !any_comparable(results) {
        let why = reasons(results);
        let _ = writeln!(
            s,
            "\n## The paper's claims\n\nNone of the paper's {} claims (`tools/claims.toml`) is comparable with this run: {why}. \
             The fits and figures above are this run's own.",
            results.len()
        );
        return;
    }
    let _ = writeln!(s, "\n## Against the paper\n");
    let _ = writeln!(
        s,
        "Each claim of Tanabe et al. that `tools/claims.toml` lists, measured only in its own scope (the paper's bed, speeds and angles) and only on a bed of this run that matches the paper's. \
         Ours is the report's own reading (`docs/model.md`) with one standard error (stat) and the systematic spread (sys): the largest distance of another reading of what the paper leaves open (the threshold's height, the fit of Eq. (8), the timing groups, the mean |V_E|) from ours; every reading is listed. \
         A claim **agrees** when the paper's value lies within 2 stat ⊕ 2 stat_paper ⊕ sys ⊕ the bins' resolution ⊕ the paper's own precision (the band; ⊕ adds in quadrature) of ours, where stat_paper, the standard error of a value the paper estimated from its own ensembles (`[paper] impacts_per_ensemble` of the claims file: 100 impacts), is ours scaled to them (the paper gives none; a bound or a sign has none); otherwise it **differs** by (ours - the paper's), in units of the band, and the reading closest to the paper is named. \
         A sign claim is undecided while the change lies inside the band. chi^2/dof is that of the fitted law with the ensembles' standard errors.\n"
    );
    let _ = writeln!(
        s,
        "| claim | where | scope | ours | paper | verdict | chi^2/dof | readings |\n|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        if let Some(e) = r.evaluation() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                r.claim.id,
                r.claim.where_,
                r.scope,
                ours_text(e),
                r.paper,
                verdict_text(e),
                e.ours.chi2_dof.map_or("-".into(), |c| format!("{c:.1}")),
                readings_text(e),
            );
        }
    }
    other_outcomes(s, results);
}

/// The claims without a verdict: not measured, not compared, not comparable.
fn other_outcomes(s: &mut String, results: &[ClaimResult]) {
    let mut not_compared = Vec::new();
    let mut not_comparable = Vec::new();
    for r in results {
        match &r.outcome {
            Outcome::Evaluated(_) => {}
            Outcome::NotMeasured { reason } => not_compared.push(format!(
                "- {} ({}): not measured: {reason}.",
                r.claim.id, r.claim.where_
            )),
            Outcome::NotCompared { reason, ours } => not_compared.push(format!(
                "- {} ({}, {}): \"{}\": {reason}{}.",
                r.claim.id,
                r.claim.where_,
                r.scope,
                r.claim.says,
                ours.as_ref().map_or(String::new(), |m| format!(
                    "; ours: {:.3}{} ({})",
                    m.value,
                    m.stderr.map_or(String::new(), |e| format!(" ± {e:.3}")),
                    m.detail
                ))
            )),
            Outcome::NotComparable { reason } => {
                not_comparable.push(format!("- {} ({}): {reason}.", r.claim.id, r.scope))
            }
        }
    }
    if !not_compared.is_empty() {
        let _ = writeln!(s, "\n### Not compared\n\n{}", not_compared.join("\n"));
    }
    if !not_comparable.is_empty() {
        let _ = writeln!(s, "\n### Not comparable\n\n{}", not_comparable.join("\n"));
    }
}

/// The one-screen summary: per claim evaluated, ours ± stat ± sys, the paper's, the
/// verdict; then how many claims were not compared or not comparable. A partial run's
/// label (`partial: N of M planned impacts`) comes first, where a reader cannot miss it.
pub fn summary(results: &[ClaimResult], source: &str, partial: Option<&str>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## Summary: the paper's claims against this run\n");
    if let Some(label) = partial {
        let _ = writeln!(s, "**This summary is {label}.** The run continues.\n");
    }
    if !any_comparable(results) {
        let why = reasons(results);
        let _ = writeln!(
            s,
            "No claim of the paper is comparable with `{source}`: {why}."
        );
        return s;
    }
    let agree = results
        .iter()
        .filter_map(ClaimResult::evaluation)
        .filter(|e| !e.verdict.differs())
        .count();
    let evaluated = results.iter().filter(|r| r.evaluation().is_some()).count();
    let _ = writeln!(
        s,
        "From `{source}` (report.md, \"Against the paper\", has every reading): {evaluated} claims evaluated, {} differ; {} not compared or not measured, {} not comparable with this run.\n",
        evaluated - agree,
        results.iter().filter(|r| r.comparable() && r.evaluation().is_none()).count(),
        results.iter().filter(|r| !r.comparable()).count(),
    );
    let _ = writeln!(
        s,
        "| claim | where | ours ± stat ± sys | paper | verdict |\n|---|---|---|---|---|"
    );
    for r in results {
        if let Some(e) = r.evaluation() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                r.claim.id,
                r.claim.where_,
                ours_text(e),
                r.paper,
                verdict_text(e)
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two significant digits of the band: 0.8 -> 2 decimals, 0.012 -> 3, 12 -> 0; three of
    /// a value without one.
    #[test]
    fn values_carry_two_significant_digits_of_their_band() {
        assert_eq!(digits(49.0, 0.8), 2);
        assert_eq!(digits(0.9, 0.012), 3);
        assert_eq!(digits(60.0, 12.0), 0);
        assert_eq!(digits(0.0, 0.0), 3);
        assert_eq!(digits(43.2, 0.0), 1);
        assert_eq!(digits(0.127, 0.0), 3);
    }
}
