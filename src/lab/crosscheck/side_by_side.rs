//! The two codes' traces side by side at chosen probe times.

use super::{CrossError, Result};
use super::{CrossSetup, Traces};
use glam::DVec3;
use serde::Serialize;
use std::fmt::Write as _;

/// One row of the side-by-side table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub time: f64,
    pub quantity: String,
    pub splash: f64,
    pub lammps: f64,
    pub abs_diff: f64,
    /// The difference over the row's scale (see `scale`).
    pub rel_diff: f64,
    /// V_I for velocities, r for positions, the value for energies and counts.
    pub scale: f64,
}

fn digits(rel: f64) -> String {
    if rel == 0.0 {
        "exact".into()
    } else {
        format!("{:.1}", -rel.log10())
    }
}

/// The side-by-side rows at `times` (s), which must be probe steps.
pub fn side_by_side(setup: &CrossSetup, s: &Traces, l: &Traces, times: &[f64]) -> Result<Vec<Row>> {
    let dt = setup.dt();
    let r = setup.params.radius;
    let mut rows = Vec::new();
    for &time in times {
        let step = (time / dt).round() as u64;
        let inc = |t: &Traces, code: &str| {
            t.incident
                .iter()
                .find(|e| e.0 == step)
                .map(|e| e.1)
                .ok_or_else(|| {
                    CrossError::Refused(format!("{code} trace has no step {step} (t = {time} s)"))
                })
        };
        let probe = |t: &Traces, code: &str| {
            t.probes
                .iter()
                .find(|e| e.0 == step)
                .copied()
                .ok_or_else(|| {
                    CrossError::Refused(format!(
                        "{code} has no probe at step {step} (t = {time} s): probes are every {} steps",
                        setup.every
                    ))
                })
        };
        let (a, b) = (inc(s, "splash")?, inc(l, "lammps")?);
        let (pa, pb) = (probe(s, "splash")?, probe(l, "lammps")?);
        let names = [
            "x (m)", "y (m)", "z (m)", "vx (m/s)", "vy (m/s)", "vz (m/s)",
        ];
        for k in 0..6 {
            let scale = if k < 3 { r } else { setup.speed };
            rows.push(Row {
                time,
                quantity: format!("incident {}", names[k]),
                splash: a[k],
                lammps: b[k],
                abs_diff: (a[k] - b[k]).abs(),
                rel_diff: (a[k] - b[k]).abs() / scale,
                scale,
            });
        }
        let sa = DVec3::new(a[3], a[4], a[5]).length();
        let sb = DVec3::new(b[3], b[4], b[5]).length();
        rows.push(Row {
            time,
            quantity: "incident |v| (m/s)".into(),
            splash: sa,
            lammps: sb,
            abs_diff: (sa - sb).abs(),
            rel_diff: (sa - sb).abs() / sa.abs().max(sb.abs()).max(f64::MIN_POSITIVE),
            scale: sa.abs().max(sb.abs()),
        });
        let scale = pa.1.abs().max(pb.1.abs()).max(f64::MIN_POSITIVE);
        rows.push(Row {
            time,
            quantity: "kinetic energy (J)".into(),
            splash: pa.1,
            lammps: pb.1,
            abs_diff: (pa.1 - pb.1).abs(),
            rel_diff: (pa.1 - pb.1).abs() / scale,
            scale,
        });
        let (na, nb) = (pa.2 as f64, pb.2 as f64);
        rows.push(Row {
            time,
            quantity: "bed grains above z_th".into(),
            splash: na,
            lammps: nb,
            abs_diff: (na - nb).abs(),
            rel_diff: (na - nb).abs() / na.max(nb).max(1.0),
            scale: na.max(nb).max(1.0),
        });
    }
    Ok(rows)
}

/// The side-by-side table as text.
pub fn format_rows(rows: &[Row]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>8}  {:<24} {:>24} {:>24} {:>10} {:>10} {:>7}",
        "t (ms)", "quantity", "splash", "lammps", "|diff|", "diff/scale", "digits"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:>8.3}  {:<24} {:>24.16e} {:>24.16e} {:>10.2e} {:>10.2e} {:>7}",
            r.time * 1e3,
            r.quantity,
            r.splash,
            r.lammps,
            r.abs_diff,
            r.rel_diff,
            digits(r.rel_diff)
        );
    }
    out
}
