//! The horizontal direction of the ejecta: each ensemble's mean V_x and V_y over
//! sqrt(2 g H) and the share of ejecta moving towards +y, with standard errors over
//! impacts, and a drift named where a mean is more than [`DRIFT_SE`] standard errors
//! from 0. The incident grain comes in along +x, so a mean V_x at oblique angles is the
//! splash's forward throw; at theta_I = 90 degrees both means are 0 for a bed with the
//! mirrors x -> -x and y -> -y.
//!
//! Standard errors are over impacts, not ejecta: the ejecta of one splash share its
//! collision point and move together. For a pooled mean m = sum S_i / sum n_i over
//! impacts i (S_i: the sum of impact i's values, n_i its ejecta) the error is
//! sqrt(k / (k - 1) sum (S_i - m n_i)^2) / sum n_i over k impacts (the ratio estimator's
//! linearisation, Cochran 1977, Sect. 6.3).

use std::fmt::Write as _;

use serde::Serialize;

use crate::analyse::observables::{Ensemble, Observables};

/// A mean this many standard errors from 0 is called a drift.
pub const DRIFT_SE: f64 = 3.0;

/// A pooled mean with its standard error over impacts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pooled {
    pub mean: f64,
    pub stderr: Option<f64>,
}

impl Pooled {
    /// The pooled mean of `per_impact` (each impact's values) with its error over
    /// impacts; `None` without values.
    pub fn of(per_impact: &[Vec<f64>]) -> Option<Pooled> {
        let n: usize = per_impact.iter().map(Vec::len).sum();
        if n == 0 {
            return None;
        }
        let total: f64 = per_impact.iter().flatten().sum();
        let mean = total / n as f64;
        let k = per_impact.len();
        let stderr = (k > 1).then(|| {
            let ss: f64 = per_impact
                .iter()
                .map(|v| (v.iter().sum::<f64>() - mean * v.len() as f64).powi(2))
                .sum();
            (k as f64 / (k - 1) as f64 * ss).sqrt() / n as f64
        });
        Some(Pooled { mean, stderr })
    }

    /// How many standard errors the mean lies from `x`.
    pub fn sigmas_from(&self, x: f64) -> Option<f64> {
        self.stderr
            .filter(|e| *e > 0.0)
            .map(|e| (self.mean - x) / e)
    }

    /// Whether the mean lies more than [`DRIFT_SE`] standard errors from `x`.
    pub fn departs_from(&self, x: f64) -> bool {
        self.sigmas_from(x).is_some_and(|z| z.abs() > DRIFT_SE)
    }
}

/// One ensemble's horizontal ejection directions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Directions {
    pub ensemble: String,
    pub bed_kind: String,
    pub speed_m_s: f64,
    pub angle_deg: f64,
    pub ejecta: usize,
    pub impacts: usize,
    /// Mean V_x and V_y over sqrt(2 g H).
    pub vx_norm: Option<Pooled>,
    pub vy_norm: Option<Pooled>,
    /// The share of ejecta with v_y > 0.
    pub share_vy_positive: Option<Pooled>,
}

impl Directions {
    pub fn of(e: &Ensemble, velocity_scale: f64) -> Directions {
        let per_impact = |f: &dyn Fn([f64; 3]) -> f64| -> Vec<Vec<f64>> {
            e.impacts
                .iter()
                .map(|a| a.ejecta.iter().map(|j| f(j.velocity_m_s)).collect())
                .collect()
        };
        Directions {
            ensemble: e.id(),
            bed_kind: e.bed_kind.clone(),
            speed_m_s: e.speed_m_s,
            angle_deg: e.angle_deg,
            ejecta: e.impacts.iter().map(|a| a.ejecta.len()).sum(),
            impacts: e.impacts.len(),
            vx_norm: Pooled::of(&per_impact(&|v| v[0] / velocity_scale)),
            vy_norm: Pooled::of(&per_impact(&|v| v[1] / velocity_scale)),
            share_vy_positive: Pooled::of(&per_impact(&|v| f64::from(u8::from(v[1] > 0.0)))),
        }
    }

    /// The drifts found: "+y", "-x" and so on. V_x only at theta_I = 90 degrees, where
    /// the incident grain gives the splash no forward direction.
    pub fn drifts(&self) -> Vec<String> {
        let mut out = Vec::new();
        let sign = |m: f64| if m > 0.0 { "+" } else { "-" };
        if self.angle_deg == 90.0 {
            if let Some(p) = self.vx_norm.filter(|p| p.departs_from(0.0)) {
                out.push(format!("{}x", sign(p.mean)));
            }
        }
        if let Some(p) = self.vy_norm.filter(|p| p.departs_from(0.0)) {
            out.push(format!("{}y", sign(p.mean)));
        }
        out
    }
}

/// Every ensemble's directions.
pub fn directions(ens: &[Ensemble], o: &Observables) -> Vec<Directions> {
    ens.iter()
        .map(|e| Directions::of(e, o.scales.velocity_m_s))
        .collect()
}

/// `mean ± stderr` to 3 decimals, signed when `signed`.
fn pm(p: Option<Pooled>, signed: bool) -> String {
    let Some(Pooled { mean, stderr }) = p else {
        return "-".into();
    };
    let m = if signed {
        format!("{mean:+.3}")
    } else {
        format!("{mean:.3}")
    };
    match stderr {
        Some(e) => format!("{m} ± {e:.3}"),
        None => m,
    }
}

/// Fewer impacts than this give a rough standard error, and the section says so.
const FEW_IMPACTS: usize = 10;

/// The report's section: the table, the drifts found, and for an FCC bed its lattice's
/// geometry.
pub fn markdown(rows: &[Directions]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Horizontal ejection directions\n\n\
         Mean V_x and V_y of the ejecta over sqrt(2 g H), and the share with v_y > 0, each \
         with its standard error over impacts (the ejecta of one splash move together). The \
         incident grain moves along +x, so at oblique angles a positive mean V_x is the \
         splash's forward throw; at theta_I = 90 deg a bed symmetric under x -> -x and \
         y -> -y has both means 0 and half its ejecta moving towards +y. A mean more than \
         {DRIFT_SE} standard errors from 0 is listed as a drift (V_x only at 90 deg). \
         Figure: `fig11_ejection_azimuth.png`.\n"
    );
    let _ = writeln!(
        s,
        "| ensemble | impacts | ejecta | mean V_x / sqrt(2 g H) | mean V_y / sqrt(2 g H) | share v_y > 0 | drift |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---|");
    for r in rows {
        let d = r.drifts();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.ensemble,
            r.impacts,
            r.ejecta,
            pm(r.vx_norm, true),
            pm(r.vy_norm, true),
            pm(r.share_vy_positive, false),
            if d.is_empty() {
                "none".into()
            } else {
                d.join(", ")
            },
        );
    }
    let drifting: Vec<&Directions> = rows.iter().filter(|r| !r.drifts().is_empty()).collect();
    let at_90: Vec<String> = rows
        .iter()
        .filter(|r| r.angle_deg == 90.0 && !r.drifts().is_empty())
        .map(|r| {
            let z = r.vy_norm.and_then(|p| p.sigmas_from(0.0));
            format!(
                "{} ({}; mean V_y {} standard errors from 0)",
                r.ensemble,
                r.drifts().join(", "),
                z.map_or("-".into(), |z| format!("{z:+.1}"))
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "\n{} of {} ensembles drift; at theta_I = 90 deg: {}.",
        drifting.len(),
        rows.len(),
        if at_90.is_empty() {
            "none".into()
        } else {
            at_90.join("; ")
        }
    );
    if rows.iter().any(|r| r.impacts < FEW_IMPACTS) {
        let _ = writeln!(
            s,
            "\nEnsembles of fewer than {FEW_IMPACTS} impacts have rough standard errors (the \
             impacts' spread is itself poorly known): their drifts are indications only."
        );
    }
    if rows.iter().any(|r| r.bed_kind == "fcc") {
        let _ = writeln!(
            s,
            "\nThe FCC bed's geometry: its close-packed (111) layers are stacked A, B, C, each \
             shifted from the one below by (d/2, d sqrt(3)/6), a third of a row spacing along \
             +y (`fcc_positions` in `crates/engine/src/bed/fcc.rs`). Mirrored in x the shift becomes \
             (-d/2, d sqrt(3)/6), the same shift up to the lattice vector (d, 0), so the \
             stacking keeps the mirror x -> -x; mirrored in y it becomes (d/2, -d sqrt(3)/6), \
             the other stacking, A, C, B: the lattice breaks the mirror y -> -y. A drift along \
             y in an FCC bed, and none along x at 90 deg, is what that geometry allows. That \
             the stacking causes the drift is tested by the same bed turned 90 degrees \
             about z (`quarter_turns = 1`, `jobs/fcc-turned.toml`): the drift must then \
             turn with the lattice, to x."
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pooled_error_is_over_impacts() {
        // Two impacts whose ejecta agree within each: the error comes from the impacts'
        // difference alone. Values 1, 1 and 3, 3: mean 2, S - m n = -2, +2, so
        // sqrt(2 * 8) / 4 = 1.
        let p = Pooled::of(&[vec![1.0, 1.0], vec![3.0, 3.0]]).unwrap();
        assert_eq!(p.mean, 2.0);
        assert!((p.stderr.unwrap() - 1.0).abs() < 1e-12);
        // Unequal counts weight each ejectum once: (1 + 3 + 3 + 3) / 4 = 2.5.
        let p = Pooled::of(&[vec![1.0], vec![3.0, 3.0, 3.0]]).unwrap();
        assert_eq!(p.mean, 2.5);
        // One impact: no error over impacts.
        assert_eq!(Pooled::of(&[vec![1.0, 2.0]]).unwrap().stderr, None);
        assert_eq!(Pooled::of(&[vec![], vec![]]), None);
    }

    #[test]
    fn a_drift_is_more_than_three_standard_errors() {
        let p = Pooled {
            mean: 0.31,
            stderr: Some(0.1),
        };
        assert!(p.departs_from(0.0));
        let q = Pooled {
            mean: -0.29,
            stderr: Some(0.1),
        };
        assert!(!q.departs_from(0.0));
        assert!((q.sigmas_from(0.0).unwrap() + 2.9).abs() < 1e-12);
    }

    #[test]
    fn the_error_over_impacts_matches_the_spread_of_independent_impacts() {
        // 200 repeats of 50 impacts of 1 to 20 ejecta whose values are an impact offset
        // (sd 1) plus noise (sd 1): the spread of the pooled mean over the repeats matches
        // the estimated error within 20 % (an sd from 200 repeats has a 5 % error, the
        // error estimate from 50 impacts some 10 %).
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let normal = |rng: &mut rand_chacha::ChaCha8Rng| {
            let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
            let u2: f64 = rng.gen();
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let mut means = Vec::new();
        let mut errors = Vec::new();
        for _ in 0..200 {
            let sample: Vec<Vec<f64>> = (0..50)
                .map(|_| {
                    let offset = normal(&mut rng);
                    let n = rng.gen_range(1..=20);
                    (0..n).map(|_| offset + normal(&mut rng)).collect()
                })
                .collect();
            let p = Pooled::of(&sample).unwrap();
            means.push(p.mean);
            errors.push(p.stderr.unwrap());
        }
        let spread = crate::analyse::stats::std_dev(&means).unwrap();
        let estimated = crate::analyse::stats::mean(&errors).unwrap();
        assert!(
            (spread / estimated - 1.0).abs() < 0.2,
            "spread {spread}, estimated {estimated}"
        );
    }
}
