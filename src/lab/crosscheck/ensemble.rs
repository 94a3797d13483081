//! Ensemble means with standard errors over several impacts.

use super::ImpactMetrics;
use serde::Serialize;
use std::fmt::Write as _;

/// Mean and standard error of the mean of a sample.
pub fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// One observable compared over an ensemble of impacts.
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleRow {
    pub quantity: String,
    /// Impacts entering the row.
    pub n: usize,
    pub splash_mean: f64,
    pub splash_se: f64,
    pub lammps_mean: f64,
    pub lammps_se: f64,
    /// splash - lammps.
    pub diff: f64,
    /// sqrt(se_splash^2 + se_lammps^2): the two ensembles taken as independent.
    pub se_combined: f64,
    /// Standard error of the per-impact differences (the impacts are paired).
    pub se_paired: f64,
    /// |diff| <= 2 se_combined.
    pub within_2se: bool,
}

fn ensemble_row(quantity: String, pairs: &[(f64, f64)]) -> EnsembleRow {
    let a: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let b: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    let d: Vec<f64> = pairs.iter().map(|p| p.0 - p.1).collect();
    let (ma, sa) = mean_se(&a);
    let (mb, sb) = mean_se(&b);
    let (_, sd) = mean_se(&d);
    let sc = (sa * sa + sb * sb).sqrt();
    EnsembleRow {
        quantity,
        n: pairs.len(),
        splash_mean: ma,
        splash_se: sa,
        lammps_mean: mb,
        lammps_se: sb,
        diff: ma - mb,
        se_combined: sc,
        se_paired: sd,
        within_2se: (ma - mb).abs() <= 2.0 * sc || ma == mb,
    }
}

/// Ensemble rows over impacts `(splash, lammps)` metrics: e_R (impacts where both codes'
/// incident grains crossed), rebound count, ejected count, kinetic energy at `ke_times`.
pub fn ensemble(
    impacts: &[(ImpactMetrics, ImpactMetrics)],
    ke_times: &[f64],
    dt: f64,
) -> Vec<EnsembleRow> {
    let mut rows = Vec::new();
    let both: Vec<(f64, f64)> = impacts
        .iter()
        .filter_map(|(s, l)| Some((s.e_r?, l.e_r?)))
        .collect();
    rows.push(ensemble_row("e_R (both rebounded)".into(), &both));
    let crossed: Vec<(f64, f64)> = impacts
        .iter()
        .map(|(s, l)| (s.e_r.is_some() as u8 as f64, l.e_r.is_some() as u8 as f64))
        .collect();
    rows.push(ensemble_row("rebounded (fraction)".into(), &crossed));
    let ej: Vec<(f64, f64)> = impacts
        .iter()
        .map(|(s, l)| (s.n_ejected as f64, l.n_ejected as f64))
        .collect();
    rows.push(ensemble_row("ejected count".into(), &ej));
    for &t in ke_times {
        let at = |m: &ImpactMetrics| {
            m.ke.iter()
                .find(|(tt, _)| (tt - t).abs() < 0.5 * dt)
                .map(|p| p.1)
        };
        let ke: Vec<(f64, f64)> = impacts
            .iter()
            .filter_map(|(s, l)| Some((at(s)?, at(l)?)))
            .collect();
        if ke.len() == impacts.len() {
            rows.push(ensemble_row(format!("KE at {:.1} ms (J)", t * 1e3), &ke));
        }
    }
    rows
}

/// The ensemble table as text.
pub fn format_ensemble(rows: &[EnsembleRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<24} {:>3} {:>24} {:>24} {:>11} {:>10} {:>10} {:>9}",
        "quantity",
        "n",
        "splash mean +- se",
        "lammps mean +- se",
        "diff",
        "se(comb)",
        "se(pair)",
        "verdict"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:<24} {:>3} {:>12.5e} +- {:<8.2e} {:>12.5e} +- {:<8.2e} {:>11.3e} {:>10.2e} {:>10.2e} {:>9}",
            r.quantity,
            r.n,
            r.splash_mean,
            r.splash_se,
            r.lammps_mean,
            r.lammps_se,
            r.diff,
            r.se_combined,
            r.se_paired,
            if r.within_2se { "<2 se" } else { "OUTSIDE" }
        );
    }
    out
}
