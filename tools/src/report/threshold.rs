//! The run re-read at other thresholds. The paper does not define the surface its z_th
//! is 2r above (`docs/model.md`), and the count moves with the height, so the report
//! reads ejection again at 3r and 4r above the surface ([`other_heights_m`]), from the
//! trajectories ([`crate::analyse::rethreshold`]): each claim's systematic band spans the three
//! heights, and the table here gives n0, zeta and r at each.

use std::fmt::Write as _;

use serde::Serialize;

use super::load::Loaded;
use super::markdown::pm;
use super::{observables_of, LoadOptions};
use crate::analyse::observables::{EjectionLawFit, EnergyRatioFit, Fit, Observables};
use crate::read::job::Physics;
use crate::read::logs::Source;
use crate::BadInput;

/// Heights of z_th above the surface (m) the run is re-read at, beside the logged 2r:
/// 3r and 4r (1.5 and 2 cm for the paper's grains).
pub fn other_heights_m(p: &Physics) -> [f64; 2] {
    [3.0 * p.radius_m, 4.0 * p.radius_m]
}

/// One bed's law and r at one threshold height.
#[derive(Clone, Debug, Serialize)]
pub struct ThresholdRow {
    pub bed: String,
    pub height_above_surface_m: f64,
    pub ejection_number: Fit<EjectionLawFit>,
    pub energy_ratio: Fit<EnergyRatioFit>,
}

/// The run re-read at each of [`other_heights_m`]; none for a report re-read at a
/// height of its own (`load.z_th_above_surface`): the report at the logged height has them.
pub fn reread(
    source: &Source,
    load: &LoadOptions,
    p: &Physics,
) -> Result<Vec<(f64, Loaded, Observables)>, BadInput> {
    if load.z_th_above_surface.is_some() {
        return Ok(Vec::new());
    }
    other_heights_m(p)
        .into_iter()
        .map(|h| {
            let at = LoadOptions {
                z_th_above_surface: Some(h),
                ..load.clone()
            };
            let (l, o) = observables_of(source, &at)?;
            Ok((h, l, o))
        })
        .collect()
}

/// The rows of the report's own observables `o` (at `height`) and of each re-read, by
/// bed and height; none without re-reads.
pub fn sensitivity(
    o: &Observables,
    height: f64,
    others: &[(f64, Loaded, Observables)],
) -> Vec<ThresholdRow> {
    if others.is_empty() {
        return Vec::new();
    }
    let mut rows = rows_of(o, height);
    for (h, _, oh) in others {
        rows.extend(rows_of(oh, *h));
    }
    rows.sort_by(|a, b| {
        (&a.bed, a.height_above_surface_m)
            .partial_cmp(&(&b.bed, b.height_above_surface_m))
            .expect("heights are finite")
    });
    rows
}

fn rows_of(o: &Observables, height: f64) -> Vec<ThresholdRow> {
    o.beds
        .iter()
        .map(|b| ThresholdRow {
            bed: b.bed.clone(),
            height_above_surface_m: height,
            ejection_number: b.ejection_number.clone(),
            energy_ratio: b.energy_ratio.clone(),
        })
        .collect()
}

/// The report's section; empty without rows.
pub fn markdown(rows: &[ThresholdRow]) -> String {
    let mut s = String::new();
    if rows.is_empty() {
        return s;
    }
    let _ = writeln!(s, "\n## The ejection law at other thresholds\n");
    let _ = writeln!(
        s,
        "n0, zeta and r (the paper's E_E) with z_th at other heights above the surface, each from the trajectories re-read there; \
         standard errors by the bootstrap of the fits above.\n"
    );
    let _ = writeln!(
        s,
        "| bed | z_th above the surface (cm) | n0 | zeta | r |\n|---|---|---|---|---|"
    );
    for r in rows {
        let law = r.ejection_number.done();
        let ratio = r.energy_ratio.done();
        let _ = writeln!(
            s,
            "| {} | {:.1} | {} | {} | {} |",
            r.bed,
            100.0 * r.height_above_surface_m,
            pm(law.map(|f| f.n0.value), law.and_then(|f| f.n0.stderr), 1),
            pm(
                law.map(|f| f.zeta.value),
                law.and_then(|f| f.zeta.stderr),
                1
            ),
            pm(ratio.map(|f| f.r.value), ratio.and_then(|f| f.r.stderr), 3),
        );
    }
    s
}
