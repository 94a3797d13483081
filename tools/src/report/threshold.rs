//! The ejection law and r re-read at other thresholds. The paper does not define the
//! surface its z_th is 2r above (MODEL.md), and the count moves with the height, so the
//! report gives n0, zeta and r at the logged height and at [`OTHER_HEIGHTS_M`], each
//! from the trajectories re-read there ([`crate::rethreshold`]).

use std::fmt::Write as _;

use serde::Serialize;

use super::markdown::pm;
use super::{observables_of, LoadOptions};
use crate::data::Source;
use crate::observables::{EjectionLawFit, EnergyRatioFit, Fit, Observables};
use crate::BadInput;

/// Heights of z_th above the surface (m) the law is re-read at, beside the logged 2r.
pub const OTHER_HEIGHTS_M: [f64; 2] = [0.015, 0.02];

/// One bed's law and r at one threshold height.
#[derive(Clone, Debug, Serialize)]
pub struct ThresholdRow {
    pub bed: String,
    pub height_above_surface_m: f64,
    pub ejection_number: Fit<EjectionLawFit>,
    pub energy_ratio: Fit<EnergyRatioFit>,
}

/// The rows of `o` (the report's own, at `height`) and of `source` re-read at each of
/// [`OTHER_HEIGHTS_M`], by bed and height. None for a report re-read at a height of its
/// own (`load.z_th_above_surface`): the report at the logged height has them.
pub fn sensitivity(
    source: &Source,
    load: &LoadOptions,
    o: &Observables,
    height: f64,
) -> Result<Vec<ThresholdRow>, BadInput> {
    if load.z_th_above_surface.is_some() {
        return Ok(Vec::new());
    }
    let mut rows = rows_of(o, height);
    for h in OTHER_HEIGHTS_M {
        let at = LoadOptions {
            z_th_above_surface: Some(h),
            ..load.clone()
        };
        rows.extend(rows_of(&observables_of(source, &at)?.1, h));
    }
    rows.sort_by(|a, b| {
        (&a.bed, a.height_above_surface_m)
            .partial_cmp(&(&b.bed, b.height_above_surface_m))
            .expect("heights are finite")
    });
    Ok(rows)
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
