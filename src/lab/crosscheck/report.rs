//! `splash crosscheck compare`'s report over impact folders.

use super::{
    ensemble, format_ensemble, format_rows, metrics, read_setup, read_traces, side_by_side, Code,
    CrossError, CrossSetup, EnsembleRow, ImpactMetrics, Result, Row,
};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// What `splash crosscheck compare` reports.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub impacts: Vec<ImpactReport>,
    pub ensemble: Vec<EnsembleRow>,
    /// The largest row `rel_diff` of the incident grain's state and the kinetic energy
    /// over every impact and probe time, and whether it is within the tolerance.
    pub max_rel_diff: f64,
    pub max_count_diff: f64,
    pub pass: bool,
}

/// One impact of a [`Report`].
#[derive(Clone, Debug, Serialize)]
pub struct ImpactReport {
    pub dir: PathBuf,
    pub setup: CrossSetup,
    pub rows: Vec<Row>,
    pub splash: ImpactMetrics,
    pub lammps: ImpactMetrics,
}

/// Compares both codes over impact folders. `tolerance` bounds every row's relative
/// difference (incident grain state over r and V_I, kinetic energy over its value) and
/// `count_tolerance` the difference in grains above z_th, at `times`.
pub fn compare(
    dirs: &[PathBuf],
    times: &[f64],
    ke_times: &[f64],
    tolerance: f64,
    count_tolerance: f64,
) -> Result<Report> {
    if dirs.is_empty() {
        return Err(CrossError::Refused("no impact folders given".into()));
    }
    let mut impacts = Vec::new();
    let (mut max_rel, mut max_count) = (0.0f64, 0.0f64);
    let mut dt = 0.0;
    for dir in dirs {
        let setup = read_setup(dir)?;
        dt = setup.dt();
        let s = read_traces(dir, Code::Splash)?;
        let l = read_traces(dir, Code::Lammps)?;
        let end = setup.steps as f64 * setup.dt();
        let ts: Vec<f64> = times
            .iter()
            .copied()
            .filter(|&t| t <= end * (1.0 + 1e-12))
            .collect();
        let rows = side_by_side(&setup, &s, &l, &ts)?;
        for r in &rows {
            if r.quantity.starts_with("bed grains") {
                max_count = max_count.max(r.abs_diff);
            } else {
                max_rel = max_rel.max(r.rel_diff);
            }
        }
        impacts.push(ImpactReport {
            dir: dir.clone(),
            splash: metrics(&setup, &s),
            lammps: metrics(&setup, &l),
            setup,
            rows,
        });
    }
    let pairs: Vec<(ImpactMetrics, ImpactMetrics)> = impacts
        .iter()
        .map(|i| (i.splash.clone(), i.lammps.clone()))
        .collect();
    let ensemble = if impacts.len() > 1 {
        ensemble(&pairs, ke_times, dt)
    } else {
        Vec::new()
    };
    Ok(Report {
        pass: max_rel <= tolerance && max_count <= count_tolerance,
        impacts,
        ensemble,
        max_rel_diff: max_rel,
        max_count_diff: max_count,
    })
}

/// The report as text: each impact's side-by-side table and metrics, then the ensemble.
pub fn format_report(r: &Report, tolerance: f64, count_tolerance: f64) -> String {
    let mut out = String::new();
    let opt = |x: Option<f64>, scale: f64| {
        x.map(|v| format!("{:.6}", v * scale))
            .unwrap_or_else(|| "-".into())
    };
    for i in &r.impacts {
        let s = &i.setup;
        let _ = writeln!(
            out,
            "== {}: V_I {} m/s, theta_I {} deg, seed {}, collision point ({:.5}, {:.5}) m, z_th {:.5} m, \
             {} bed grains, dt {:e} s, {} steps",
            i.dir.display(),
            s.speed,
            s.angle_deg,
            s.seed,
            s.collision_point[0],
            s.collision_point[1],
            s.z_th,
            s.bed_grains,
            s.dt(),
            s.steps
        );
        out += &format_rows(&i.rows);
        for (name, m) in [("splash", &i.splash), ("lammps", &i.lammps)] {
            let _ = writeln!(
                out,
                "{name}: first contact {} ms, rebound {} ms, e_R {}, ejected {}",
                opt(m.first_contact_time, 1e3),
                opt(m.rebound_time, 1e3),
                opt(m.e_r, 1.0),
                m.n_ejected
            );
        }
    }
    if !r.ensemble.is_empty() {
        let _ = writeln!(out, "== ensemble of {} impacts", r.impacts.len());
        out += &format_ensemble(&r.ensemble);
    }
    let _ = writeln!(
        out,
        "largest relative difference {:.2e} (tolerance {tolerance:.1e}), largest count difference {} \
         (tolerance {count_tolerance}): {}",
        r.max_rel_diff,
        r.max_count_diff,
        if r.pass { "PASS" } else { "FAIL" }
    );
    out
}
