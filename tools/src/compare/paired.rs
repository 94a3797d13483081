//! `splash-tools compare A B`: two runs of the same impacts under two models (the
//! friction option against the paper's model, say), impact by impact. Impacts pair by
//! ensemble and index and must share their seed (the same aim point and incident
//! velocity); each observable is given for both runs and as the paired difference B - A
//! with its standard error.
//!
//! Every observable of an ensemble is a ratio of sums over its impacts, sum num / sum
//! den (a mean when den = 1; a pooled mean or an energy share otherwise), so one
//! estimator serves them all: the delete-one jackknife over pairs. For a mean it is the
//! usual standard error s / sqrt(m); for the difference it keeps the pairing, which
//! cancels what the two runs of an impact share.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::analyse::impact::ImpactAnalysis;
use crate::report::Loaded;
use crate::BadInput;

/// One impact's contribution (num, den) to an observable, given E_I (J).
pub(crate) type Term = fn(&ImpactAnalysis, f64) -> (f64, f64);

/// The observables compared, by name.
pub(crate) const OBSERVABLES: [(&str, Term); 10] = [
    // |V_R| / V_I over the impacts whose incident grain rebounded.
    ("e_R", |a, _| a.e_r.map_or((0.0, 0.0), |e| (e, 1.0))),
    ("n (ejected grains per impact)", |a, _| {
        (a.ejecta.len() as f64, 1.0)
    }),
    ("theta_E (deg, pooled over ejecta)", |a, _| {
        (
            a.ejecta.iter().map(|e| e.theta_e_deg).sum(),
            a.ejecta.len() as f64,
        )
    }),
    // E_E / E_I, E_E as the paper sums it (m n mean|V_E|^2 / 2). Not the paper's r
    // (E_E / E_b, Sect. 3.5), whose E_b needs an ensemble's mean e_R: this ratio is
    // defined impact by impact, so it pairs.
    ("E_E / E_I, paper's E_E", |a, e_i| {
        (a.energy_paper_j / e_i, 1.0)
    }),
    ("E_E / E_I, translational (sum m V_E^2 / 2)", |a, e_i| {
        (a.energy_exact_j / e_i, 1.0)
    }),
    ("E_E / E_I, translational + rotational", |a, e_i| {
        (total_energy(a) / e_i, 1.0)
    }),
    ("rotational share of the ejecta's energy", |a, _| {
        (a.energy_rotational_j.unwrap_or(0.0), total_energy(a))
    }),
    ("G1 share of the translational energy", |a, _| {
        group_share(a, 0)
    }),
    ("G2 share of the translational energy", |a, _| {
        group_share(a, 1)
    }),
    ("G3 share of the translational energy", |a, _| {
        group_share(a, 2)
    }),
];

fn total_energy(a: &ImpactAnalysis) -> f64 {
    a.energy_exact_j + a.energy_rotational_j.unwrap_or(0.0)
}

fn group_share(a: &ImpactAnalysis, g: usize) -> (f64, f64) {
    (a.groups[g].energy_exact_j, a.energy_exact_j)
}

/// A value with its standard error; `None` parts where the sums are empty.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    pub stderr: Option<f64>,
}

/// One observable of one ensemble in both runs.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub observable: &'static str,
    pub a: Option<Estimate>,
    pub b: Option<Estimate>,
    /// B - A over the same pairs.
    pub difference: Option<Estimate>,
}

impl Row {
    /// The difference in its standard errors, where both are defined and the error is
    /// not zero.
    pub fn z(&self) -> Option<f64> {
        let d = self.difference?;
        d.stderr.filter(|s| *s > 0.0).map(|s| d.value / s)
    }
}

/// The comparison of one ensemble.
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleComparison {
    pub ensemble: String,
    pub pairs: usize,
    pub rows: Vec<Row>,
}

/// Both runs, impact by impact.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub a: String,
    pub b: String,
    /// "partial: N of M planned impacts" of each run, if it is short of its plan.
    pub a_partial: Option<String>,
    pub b_partial: Option<String>,
    pub ensembles: Vec<EnsembleComparison>,
    /// Impacts in one run without a counterpart in the other.
    pub unpaired: usize,
}

/// Pairs the impacts of `a` and `b` and compares every ensemble both hold. A pair whose
/// seeds differ is bad input: the runs are not of the same impacts.
pub fn compare(a: &Loaded, b: &Loaded) -> Result<Comparison, BadInput> {
    let index = |l: &Loaded| -> BTreeMap<(String, u32), ImpactAnalysis> {
        l.ensembles
            .iter()
            .flat_map(|e| {
                e.impacts
                    .iter()
                    .map(move |i| ((e.id(), i.impact_index), i.clone()))
            })
            .collect()
    };
    let (ia, ib) = (index(a), index(b));
    let mut by_ensemble: BTreeMap<String, Vec<(&ImpactAnalysis, &ImpactAnalysis)>> =
        BTreeMap::new();
    for (key, x) in &ia {
        let Some(y) = ib.get(key) else { continue };
        if x.seed != y.seed {
            return Err(BadInput(format!(
                "{} and {}: impact {} of {} has seed {} in one and {} in the other; compare runs of the same job seed, beds' names, speeds and angles",
                a.source, b.source, key.1, key.0, x.seed, y.seed
            )));
        }
        by_ensemble.entry(key.0.clone()).or_default().push((x, y));
    }
    let paired: usize = by_ensemble.values().map(Vec::len).sum();
    let (m_a, m_b) = (a.physics.mass_kg, b.physics.mass_kg);
    let ensembles = by_ensemble
        .into_iter()
        .map(|(ensemble, pairs)| EnsembleComparison {
            rows: OBSERVABLES
                .iter()
                .map(|&(name, term)| row(name, term, &pairs, m_a, m_b))
                .collect(),
            pairs: pairs.len(),
            ensemble,
        })
        .collect();
    Ok(Comparison {
        a: a.source.clone(),
        b: b.source.clone(),
        a_partial: a.partial_label(),
        b_partial: b.partial_label(),
        ensembles,
        unpaired: ia.len() + ib.len() - 2 * paired,
    })
}

/// E_I = m V_I^2 / 2 (J) of an impact of grain mass `m` (kg).
fn incident_energy(m: f64, a: &ImpactAnalysis) -> f64 {
    0.5 * m * a.speed_m_s * a.speed_m_s
}

/// One observable over the pairs (A, B) of impacts: each run's estimate and B - A,
/// with their jackknife standard errors; `m_a` and `m_b` are the runs' grain masses.
pub(crate) fn row(
    observable: &'static str,
    term: Term,
    pairs: &[(&ImpactAnalysis, &ImpactAnalysis)],
    m_a: f64,
    m_b: f64,
) -> Row {
    let ta: Vec<(f64, f64)> = pairs
        .iter()
        .map(|(x, _)| term(x, incident_energy(m_a, x)))
        .collect();
    let tb: Vec<(f64, f64)> = pairs
        .iter()
        .map(|(_, y)| term(y, incident_energy(m_b, y)))
        .collect();
    let m = pairs.len();
    Row {
        observable,
        a: jackknife(m, |skip| ratio(&ta, skip)),
        b: jackknife(m, |skip| ratio(&tb, skip)),
        difference: jackknife(m, |skip| Some(ratio(&tb, skip)? - ratio(&ta, skip)?)),
    }
}

/// sum num / sum den over the terms, leaving out term `skip` if any; `None` when the
/// denominator's sum is zero.
fn ratio(terms: &[(f64, f64)], skip: Option<usize>) -> Option<f64> {
    let (num, den) = terms
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .fold((0.0, 0.0), |(n, d), (_, t)| (n + t.0, d + t.1));
    (den != 0.0).then(|| num / den)
}

/// The statistic `stat(None)` over all `m` pairs, with its delete-one jackknife
/// standard error sqrt((k-1)/k sum (stat(i) - mean)^2) over the k pairs whose removal
/// leaves it defined (Efron & Tibshirani 1993, Eq. 11.5); no error with fewer than 2.
fn jackknife(m: usize, stat: impl Fn(Option<usize>) -> Option<f64>) -> Option<Estimate> {
    let value = stat(None)?;
    let leave_one_out: Vec<f64> = (0..m).filter_map(|i| stat(Some(i))).collect();
    let k = leave_one_out.len() as f64;
    let stderr = (leave_one_out.len() >= 2).then(|| {
        let mean = leave_one_out.iter().sum::<f64>() / k;
        let ss: f64 = leave_one_out.iter().map(|s| (s - mean).powi(2)).sum();
        ((k - 1.0) / k * ss).sqrt()
    });
    Some(Estimate { value, stderr })
}

/// What `compare` writes and prints.
pub struct CompareOutput {
    pub comparison: Comparison,
    pub markdown: String,
    pub json: String,
    pub files: Vec<std::path::PathBuf>,
}

/// Loads both runs, compares them and, with `out`, writes compare.md and compare.json
/// there.
pub fn compare_runs(
    a: &crate::read::logs::Source,
    b: &crate::read::logs::Source,
    opts: &crate::report::LoadOptions,
    out: Option<&std::path::Path>,
) -> Result<CompareOutput, crate::ToolError> {
    use crate::ToolError;
    let load = |s| crate::report::load(s, opts).map_err(ToolError::Input);
    let comparison = compare(&load(a)?, &load(b)?)?;
    let markdown = markdown(&comparison);
    let mut json = serde_json::to_string_pretty(&comparison).expect("JSON serialises");
    json.push('\n');
    let mut files = Vec::new();
    if let Some(dir) = out {
        let output = |p: &std::path::Path| {
            let p = p.to_path_buf();
            move |e: std::io::Error| ToolError::write(&p, e)
        };
        std::fs::create_dir_all(dir).map_err(output(dir))?;
        for (name, text) in [("compare.md", &markdown), ("compare.json", &json)] {
            let p = dir.join(name);
            splash_format::store::write_atomic(&p, text.as_bytes()).map_err(output(&p))?;
            files.push(p);
        }
    }
    Ok(CompareOutput {
        comparison,
        markdown,
        json,
        files,
    })
}

/// The comparison as Markdown: a table per ensemble.
pub fn markdown(c: &Comparison) -> String {
    let mut s = String::from("# Two runs of the same impacts, pair by pair\n\n");
    s.push_str(&format!("- A: `{}`", c.a));
    s.push_str(
        &c.a_partial
            .as_ref()
            .map_or(String::new(), |p| format!(" ({p})")),
    );
    s.push_str(&format!("\n- B: `{}`", c.b));
    s.push_str(
        &c.b_partial
            .as_ref()
            .map_or(String::new(), |p| format!(" ({p})")),
    );
    s.push_str(&format!(
        "\n- Impacts pair by ensemble and index, with the same seed in both; {} impacts have no counterpart and are left out.\n",
        c.unpaired
    ));
    s.push_str("- Each value is a ratio of sums over the ensemble's impacts with its jackknife standard error; B - A is over the same pairs, and z is B - A in its standard errors.\n");
    for e in &c.ensembles {
        s.push_str(&format!("\n## {} ({} pairs)\n\n", e.ensemble, e.pairs));
        s.push_str("| observable | A | B | B - A | z |\n|---|---:|---:|---:|---:|\n");
        for r in &e.rows {
            let z = r.z().map_or("-".into(), |z| format!("{z:+.1}"));
            s.push_str(&format!(
                "| {} | {} | {} | {} | {z} |\n",
                r.observable,
                cell(r.a),
                cell(r.b),
                cell(r.difference)
            ));
        }
    }
    s
}

fn cell(e: Option<Estimate>) -> String {
    match e {
        None => "-".into(),
        Some(Estimate { value, stderr }) => match stderr {
            Some(se) => format!("{value:.4} ± {se:.4}"),
            None => format!("{value:.4}"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jackknife_of_a_mean_is_its_standard_error() {
        let terms: Vec<(f64, f64)> = [1.0, 4.0, 2.0, 7.0].iter().map(|&x| (x, 1.0)).collect();
        let e = jackknife(terms.len(), |skip| ratio(&terms, skip)).unwrap();
        // mean 3.5; sample variance (6.25 + 0.25 + 2.25 + 12.25) / 3 = 7, so s/sqrt(4).
        assert_eq!(e.value, 3.5);
        assert!((e.stderr.unwrap() - (7.0f64 / 4.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_ratio_leaves_out_what_has_no_denominator() {
        // Two impacts with 2 and 0 ejecta: the pooled mean is the first's, and leaving
        // it out leaves nothing to average.
        let terms = [(100.0, 2.0), (0.0, 0.0)];
        assert_eq!(ratio(&terms, None), Some(50.0));
        assert_eq!(ratio(&terms, Some(0)), None);
        let e = jackknife(2, |skip| ratio(&terms, skip)).unwrap();
        assert_eq!((e.value, e.stderr), (50.0, None));
    }

    #[test]
    fn pairing_cancels_what_both_runs_of_an_impact_share() {
        // B = A + 1 impact by impact: the difference is exactly 1, with no spread,
        // while each run alone has the spread of A.
        let a: Vec<(f64, f64)> = [3.0, 9.0, 5.0].iter().map(|&x| (x, 1.0)).collect();
        let b: Vec<(f64, f64)> = a.iter().map(|t| (t.0 + 1.0, 1.0)).collect();
        let d = jackknife(3, |s| Some(ratio(&b, s)? - ratio(&a, s)?)).unwrap();
        assert!(
            (d.value - 1.0).abs() < 1e-12 && d.stderr.unwrap() < 1e-12,
            "{d:?}"
        );
        assert!(jackknife(3, |s| ratio(&a, s)).unwrap().stderr.unwrap() > 1.0);
    }
}
