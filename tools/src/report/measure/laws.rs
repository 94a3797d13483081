//! The laws fitted to a claim's ensembles as a reading reads them: e_R = A - B sin
//! theta_I (paper, Eq. 7), the ejection law (Eq. 8) and E_E = r E_b (Fig. 10a), each
//! with chi^2/dof of the ensembles' means about the fit.

use super::compare::speed_of;
use super::{stats_of, LawOn, MeanSpeed, Measured, Reading, View};
use crate::analyse::observables::{self, Ensemble, Fit};
use crate::analyse::stats::{self, chi2_per_dof, fit_two_regressors};
use crate::report::claims::Observable;

/// e_R = A - B sin theta_I over the impacts of `sel`, with chi^2/dof of the ensembles'
/// means about the line.
pub fn restitution(v: &View, sel: &[&Ensemble], o: Observable) -> Result<Measured, String> {
    let f = match observables::restitution_fit(sel, None) {
        Fit::Done(f) => f,
        Fit::NotFitted { not_fitted } => return Err(not_fitted),
    };
    let (mut res, mut se) = (Vec::new(), Vec::new());
    for e in sel {
        let s = stats_of(v, e);
        if let (Some(m), Some(sem)) = (s.e_r_mean, s.e_r_sem) {
            res.push(m - (f.a.value - f.b.value * e.angle_deg.to_radians().sin()));
            se.push(sem);
        }
    }
    let p = if o == Observable::RestitutionA {
        f.a
    } else {
        f.b
    };
    let mut m = Measured::of(
        p.value,
        p.stderr,
        format!("{} impacts at {} angles", f.impacts, f.angles),
    );
    m.chi2_dof = chi2_per_dof(&res, &se, 2);
    Ok(m)
}

/// One ensemble's point of Eq. (8): V_I, n, its error, 1 - e_R^2 and its error.
fn law_point(v: &View, e: &Ensemble) -> Option<[f64; 5]> {
    let s = stats_of(v, e);
    let (er, se_e) = (s.e_r_mean?, s.e_r_sem.unwrap_or(0.0));
    let f = 1.0 - er * er;
    (f > 0.0).then(|| {
        [
            e.speed_m_s,
            s.n_mean,
            s.n_sem.unwrap_or(0.0),
            f,
            2.0 * er * se_e,
        ]
    })
}

/// Eq. (8) fitted: n0, zeta, chi^2/dof, ensembles, speeds.
pub struct LawFitted {
    pub n0: f64,
    pub zeta: f64,
    pub chi2_dof: Option<f64>,
    pub ensembles: usize,
    pub speeds: usize,
}

/// (n0, zeta) of Eq. (8) fitted as `r` reads it, with chi^2/dof.
pub(super) fn ejection_law(
    v: &View,
    sel: &[&Ensemble],
    o: Observable,
    r: &Reading,
) -> Result<Measured, String> {
    let f = ejection_fit(v, sel, r)?;
    let primary = *r == Reading::primary(o);
    // The bootstrap error over impacts, for the report's own reading only.
    let stderr = primary
        .then(|| observables::law_and_energy_fits(sel, &v.physics, f.speeds).0)
        .and_then(|b| {
            let b = b.done()?.clone();
            if o == Observable::EjectionN0 {
                b.n0.stderr
            } else {
                b.zeta.stderr
            }
        });
    let mut m = Measured::of(
        if o == Observable::EjectionN0 {
            f.n0
        } else {
            f.zeta
        },
        stderr,
        format!("{} ensembles, {} speeds", f.ensembles, f.speeds),
    );
    m.chi2_dof = f.chi2_dof;
    Ok(m)
}

/// Eq. (8) fitted to the ensembles `sel` as `r` reads it.
pub fn ejection_fit(v: &View, sel: &[&Ensemble], r: &Reading) -> Result<LawFitted, String> {
    let mut speeds: Vec<f64> = sel.iter().map(|e| e.speed_m_s).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    if speeds.len() < 2 {
        return Err("not fitted: needs two speeds".into());
    }
    let pts: Vec<[f64; 5]> = sel.iter().filter_map(|e| law_point(v, e)).collect();
    // y, its error, and the two regressors of y = c1 x1 + c2 x2.
    let rows: Vec<(f64, f64, f64, f64)> = pts
        .iter()
        .map(|&[vi, n, se_n, f, se_f]| match r.law_on {
            LawOn::Rescaled => (n / f, (se_n / f).hypot(n * se_f / (f * f)), vi, 1.0),
            LawOn::AsWritten => (n, se_n, f * vi, f),
        })
        .collect();
    let w: Vec<f64> = rows
        .iter()
        .map(|r2| if r.weighted { 1.0 / (r2.1 * r2.1) } else { 1.0 })
        .collect();
    if w.iter().any(|x| !x.is_finite()) {
        return Err("an ensemble's mean n has no error to weight by".into());
    }
    let col =
        |k: usize| -> Vec<f64> { rows.iter().map(|r2| [r2.0, r2.1, r2.2, r2.3][k]).collect() };
    let [c1, c2] = fit_two_regressors(&col(2), &col(3), &col(0), &w)
        .ok_or("the ensembles' means do not determine the law")?;
    let sqrt_gd = (v.physics.gravity_m_s2 * v.physics.diameter_m()).sqrt();
    let n0 = -c2;
    let zeta = n0 / (c1 * sqrt_gd);
    let residuals: Vec<f64> = rows.iter().map(|r2| r2.0 - c1 * r2.2 - c2 * r2.3).collect();
    Ok(LawFitted {
        n0,
        zeta,
        chi2_dof: chi2_per_dof(&residuals, &col(1), 2),
        ensembles: rows.len(),
        speeds: speeds.len(),
    })
}

/// r of E_E = r E_b over `sel` (least squares through the origin), E_E with the mean
/// |V_E| `how` reads; chi^2/dof with each ensemble's errors of E_E and E_b.
pub fn energy_ratio(v: &View, sel: &[&Ensemble], how: MeanSpeed) -> Result<Measured, String> {
    if sel.len() < 2 {
        return Err("not fitted: needs two ensembles".into());
    }
    let m = v.physics.mass_kg;
    let speed = speed_of(v, how);
    let mut pts = Vec::new();
    for e in sel {
        let s = stats_of(v, e);
        let (Some(er), Some((vn, se_vn))) = (s.e_r_mean, speed(s)) else {
            continue;
        };
        let e_i = 0.5 * m * e.speed_m_s * e.speed_m_s;
        let e_b = e_i * (1.0 - er * er);
        let u = vn * v.scales.velocity_m_s;
        let e_e = 0.5 * m * s.n_mean * u * u;
        let rel = (s.n_sem.unwrap_or(0.0) / s.n_mean.max(1e-300))
            .hypot(2.0 * se_vn.unwrap_or(0.0) / vn.max(1e-300));
        let se_b = e_i * 2.0 * er * s.e_r_sem.unwrap_or(0.0);
        pts.push((e_b, e_e, e_e * rel, se_b));
    }
    let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let (r, _) = stats::fit_proportional(&x, &y).ok_or("no ensemble with a rebound")?;
    let res: Vec<f64> = pts.iter().map(|p| p.1 - r * p.0).collect();
    let se: Vec<f64> = pts.iter().map(|p| p.2.hypot(r * p.3)).collect();
    // The bootstrap error over impacts for the paper's formula with the pooled mean.
    let stderr = (how == MeanSpeed::Pooled)
        .then(|| observables::law_and_energy_fits(sel, &v.physics, 2).1)
        .and_then(|f| f.done().and_then(|f| f.r.stderr));
    let mut out = Measured::of(r, stderr, format!("{} ensembles", pts.len()));
    out.chi2_dof = chi2_per_dof(&res, &se, 1);
    Ok(out)
}
