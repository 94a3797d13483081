//! `splash-tools splash-function RUN_DIR --out FILE.json`: the fitted splash function, for a
//! saltation model. The schema is documented in docs/commands.md ("splash-tools") and versioned
//! by `format` / `version`.

use serde_json::{json, Value};

use crate::analyse::observables::{EnsembleStats, Fit, Observables, Param};
use crate::report::Loaded;

/// Format tag and version of the file; bump the version when a field changes meaning.
pub const FORMAT: &str = "splash.splash_function";
pub const VERSION: u32 = 1;

fn param(p: &Param) -> Value {
    json!({"value": p.value, "stderr": p.stderr})
}

fn fit_or_null<T>(f: &Fit<T>, body: impl Fn(&T) -> Value) -> Value {
    match f {
        Fit::Done(t) => body(t),
        Fit::NotFitted { not_fitted } => json!({"not_fitted": not_fitted}),
    }
}

/// Scale a fit of normalised velocities back to m/s.
fn ensemble_entry(e: &EnsembleStats, vs: f64) -> Value {
    let gauss = |g: &Option<crate::analyse::stats::GaussianFit>| {
        g.map(|g| {
            json!({"mean_m_s": g.mean * vs, "mean_stderr_m_s": g.mean_stderr * vs,
                   "sigma_m_s": g.sigma * vs, "sigma_stderr_m_s": g.sigma_stderr * vs, "samples": g.samples})
        })
    };
    let ln = |l: &Option<crate::analyse::stats::LogNormalFit>| {
        l.map(|l| {
            json!({"mu_ln_m_s": l.mu + vs.ln(), "mu_stderr": l.mu_stderr,
                   "sigma_ln": l.sigma, "sigma_stderr": l.sigma_stderr, "samples": l.samples})
        })
    };
    json!({
        "speed_m_s": e.speed_m_s,
        "angle_deg": e.angle_deg,
        "impacts": e.impacts,
        "trapped": e.trapped,
        "e_r_mean": e.e_r_mean,
        "e_r_std": e.e_r_std,
        "n_mean": e.n_mean,
        "n_std": e.n_std,
        "theta_e_mean_deg": e.theta_e_mean_deg,
        "theta_e_std_deg": e.theta_e_std_deg,
        "vx": gauss(&e.vx_norm_gaussian),
        "vy": gauss(&e.vy_norm_gaussian),
        "vz": ln(&e.vz_norm_lognormal),
        "energy_shares": {
            "g1": e.g1_energy_share, "g2": e.g2_energy_share, "g3": e.g3_energy_share,
            "g1_exact": e.g1_energy_share_exact, "g2_exact": e.g2_energy_share_exact, "g3_exact": e.g3_energy_share_exact,
        },
    })
}

/// The splash-function document.
pub fn document(l: &Loaded, o: &Observables) -> Value {
    let vs = o.scales.velocity_m_s;
    let beds: Vec<Value> = o
        .beds
        .iter()
        .map(|b| {
            let ens: Vec<&EnsembleStats> = o.ensembles.iter().filter(|e| e.bed == b.bed).collect();
            let shares = |f: fn(&EnsembleStats) -> Option<f64>| {
                crate::analyse::stats::mean(&ens.iter().filter_map(|e| f(e)).collect::<Vec<_>>())
            };
            let p = &b.pooled;
            json!({
                "bed": b.bed,
                "kind": b.bed_kind,
                "restitution": {
                    "law": "e_R(theta_I) = a - b sin(theta_I)",
                    "all_speeds": fit_or_null(&b.restitution_all_speeds, |f| json!({"a": param(&f.a), "b": param(&f.b), "impacts": f.impacts})),
                    "by_speed": b.restitution_by_speed.iter().map(|f| fit_or_null(f, |f| json!({"speed_m_s": f.speed_m_s, "a": param(&f.a), "b": param(&f.b), "impacts": f.impacts}))).collect::<Vec<_>>(),
                },
                "ejection_number": {
                    "law": "n(V_I, theta_I) = n0 (1 - e_R(theta_I)^2) (V_I / (zeta sqrt(g d)) - 1)",
                    "fit": fit_or_null(&b.ejection_number, |f| json!({"n0": param(&f.n0), "zeta": param(&f.zeta), "ensembles": f.ensembles})),
                },
                "energy": {
                    "law": "E_E = r E_b, E_b = E_I (1 - e_R^2)",
                    "fit": fit_or_null(&b.energy_ratio, |f| json!({"r": param(&f.r), "r_exact": param(&f.r_exact)})),
                },
                "ejection_velocity": {
                    "samples": p.samples,
                    "vx": p.vx_gaussian_m_s.map(|g| json!({"law": "gaussian", "mean_m_s": g.mean, "mean_stderr_m_s": g.mean_stderr, "sigma_m_s": g.sigma, "sigma_stderr_m_s": g.sigma_stderr})),
                    "vy": p.vy_gaussian_m_s.map(|g| json!({"law": "gaussian", "mean_m_s": g.mean, "mean_stderr_m_s": g.mean_stderr, "sigma_m_s": g.sigma, "sigma_stderr_m_s": g.sigma_stderr})),
                    "vz": p.vz_lognormal_m_s.map(|g| json!({"law": "lognormal", "mu_ln_m_s": g.mu, "mu_stderr": g.mu_stderr, "sigma_ln": g.sigma, "sigma_stderr": g.sigma_stderr})),
                },
                "ejection_angle": {
                    "mean_deg": p.theta_e_mean_deg,
                    "std_deg": p.theta_e_std_deg,
                    "bin_edges_deg": p.theta_e_histogram.edges,
                    "density_per_deg": p.theta_e_histogram.density,
                },
                "energy_shares": {
                    "definition": "E_R^alpha = E_E^alpha / sum_beta E_E^beta, E_E^alpha = m mean(n^alpha) mean(|V_E^alpha|)^2 / 2; mean over ensembles",
                    "g1": shares(|e| e.g1_energy_share),
                    "g2": shares(|e| e.g2_energy_share),
                    "g3": shares(|e| e.g3_energy_share),
                    "g1_exact": shares(|e| e.g1_energy_share_exact),
                    "g2_exact": shares(|e| e.g2_energy_share_exact),
                    "g3_exact": shares(|e| e.g3_energy_share_exact),
                },
                "ensembles": ens.iter().map(|e| ensemble_entry(e, vs)).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "format": FORMAT,
        "version": VERSION,
        "source": l.source,
        "job_fingerprint": l.job_fingerprint,
        // What was run, as the report's first section states it.
        "setup": crate::report::Setup::of(l),
        "impacts": l.impacts(),
        "threshold_height_above_surface_m": l.threshold_height_m,
        // Whether the ejecta after the incident grain's second landing were left out.
        "first_splash_only": l.second_splash.is_some(),
        "grain": {
            "mass_kg": o.physics.mass_kg,
            "diameter_m": o.physics.diameter_m(),
            "gravity_m_s2": o.physics.gravity_m_s2,
        },
        "uncertainties": "stderr: standard errors; e_R fits from the least-squares covariance over impacts, n0/zeta/r from a seeded bootstrap over impacts, distribution parameters from the Fisher information",
        "beds": beds,
    })
}
