//! The paper's Figs. 2-10 from the observables, Fig. 11 (the ejecta's azimuths, which the
//! paper does not show), as PNG and SVG, and
//! [`one_splash`], the picture of one impact from its logged trajectories.
//!
//! The paper draws each figure at chosen settings (for example Fig. 2a at V_I = 25 m/s,
//! Fig. 7b at theta_I = 10 degrees). A run may not hold those settings, so every figure
//! draws what the run has: the "versus theta_I" panels draw one series per (bed, V_I),
//! the "versus V_I" panels one per (bed, theta_I), and the distribution figures use, for
//! each bed, the ensemble nearest the paper's setting (named in the panel title). RP is
//! drawn with filled circles and FCC with open squares, as in the paper; the paper's
//! values are dashed grey.

mod angles;
mod azimuth;
mod energy;
mod laws;
pub mod one_splash;
mod series;
mod velocities;

use std::path::{Path, PathBuf};

use crate::analyse::observables::{Ensemble, Observables};
use crate::draw::plot::{self, Figure};
use crate::ToolError;

/// Every figure of the report.
pub fn figures(ens: &[Ensemble], o: &Observables) -> Vec<Figure> {
    vec![
        laws::fig2(o),
        laws::fig3(o),
        laws::fig4(o),
        angles::fig5(ens),
        angles::fig6(ens, o),
        velocities::fig7(o),
        velocities::fig8(ens, o),
        velocities::fig9(ens, o),
        energy::fig10(o),
        azimuth::fig11(ens),
    ]
}

/// Draws every figure under `dir` (created if needed); returns the files written.
/// `label` (a partial run's "partial: N of M planned impacts") is added to every title.
pub fn write_all(
    ens: &[Ensemble],
    o: &Observables,
    dir: &Path,
    label: Option<&str>,
) -> Result<Vec<PathBuf>, ToolError> {
    std::fs::create_dir_all(dir).map_err(|e| ToolError::write(dir, e))?;
    let mut out = Vec::new();
    for mut f in figures(ens, o) {
        if let Some(label) = label {
            f.title = format!("{} ({label})", f.title);
        }
        out.extend(plot::write(&f, dir)?);
    }
    Ok(out)
}
