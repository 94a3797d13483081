//! `splash-tools report RUN_DIR`: the observables of every ensemble, the fits, the
//! paper's values beside ours, and the figures.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use serde_json::{json, Value};

use crate::data::{bed_kind, for_each_impact, Physics, ShardInfo, ShardState, Source};
use crate::impact::{analyze, ImpactAnalysis};
use crate::observables::{self, Ensemble, EnsembleStats, Observables, Param, Scales};
use crate::paper;
use crate::rethreshold::{rethreshold, Agreement};
use crate::BadInput;

/// What to load.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub salvage: bool,
    /// Recompute ejection at this height (m) above the surface from the trajectories.
    pub z_th_above_surface: Option<f64>,
}

/// Everything read from the logs.
#[derive(Clone, Debug)]
pub struct Loaded {
    pub source: String,
    pub shards: Vec<ShardInfo>,
    pub physics: Physics,
    pub ensembles: Vec<Ensemble>,
    /// The threshold height above the surface the observables use (m).
    pub threshold_height_m: f64,
    /// Whether ejection was recomputed from the trajectories.
    pub rethresholded: bool,
    /// The recomputation at the runner's own height against the logged events (only
    /// when re-thresholding).
    pub check: Option<Agreement>,
    /// Impacts whose first trajectory sample was already above the new threshold and
    /// could not be resolved (see `rethreshold`).
    pub unresolved: usize,
    pub extrapolated: usize,
    pub job_fingerprint: Option<String>,
    pub read_seconds: f64,
}

impl Loaded {
    pub fn impacts(&self) -> usize {
        self.ensembles.iter().map(|e| e.impacts.len()).sum()
    }
    pub fn bytes(&self) -> u64 {
        self.shards.iter().map(|s| s.bytes).sum()
    }
}

/// Reads the logs of `source` and analyses every impact.
pub fn load(source: &Source, opts: &LoadOptions) -> Result<Loaded, BadInput> {
    let started = Instant::now();
    let mut physics: Option<Physics> = None;
    let mut kinds: HashMap<String, String> = HashMap::new();
    let mut analyses: Vec<ImpactAnalysis> = Vec::new();
    let mut check = opts.z_th_above_surface.map(|_| Agreement::default());
    let mut heights: Vec<f64> = Vec::new();
    let mut unresolved = 0;
    let mut extrapolated = 0;
    let mut fingerprint = None;
    let (shards, _) = for_each_impact(source, opts.salvage, |path, li| {
        let p = Physics::from_job_meta(&li.job_meta).ok_or_else(|| {
            BadInput(format!(
                "{}: the job meta lacks params.mass/radius/gravity",
                path.display()
            ))
        })?;
        match physics {
            None => physics = Some(p),
            Some(q) if q != p => {
                return Err(BadInput(format!(
                    "{}: grain parameters {p:?} differ from the other logs' {q:?}; report runs of one model together",
                    path.display()
                )))
            }
            _ => {}
        }
        if fingerprint.is_none() {
            fingerprint = li.job_meta["fingerprint"].as_str().map(str::to_string);
        }
        let s = &li.record.setup;
        kinds
            .entry(s.bed.clone())
            .or_insert_with(|| bed_kind(&li.job_meta, &s.bed));
        let own = s.z_th - s.surface;
        let record = match opts.z_th_above_surface {
            None => {
                heights.push(own);
                li.record.clone()
            }
            Some(h) => {
                let capture = s.capture_height - s.surface;
                // 1e-12 m: rounding of the surface subtraction, far below any height.
                if h < capture - 1e-12 {
                    return Err(BadInput(format!(
                        "{}: --z-th-above-surface {h} m is below the capture height of impact {} ({capture} m above the surface): grains below it are not logged; allowed range [{capture}, inf) m",
                        path.display(),
                        s.impact_index
                    )));
                }
                heights.push(h);
                let g = p.gravity_m_s2;
                let at_own = rethreshold(&li.record, &li.frames, own, g);
                if let Some(c) = check.as_mut() {
                    c.add(&li.record, &at_own);
                }
                let re = if (h - own).abs() < 1e-12 {
                    at_own
                } else {
                    rethreshold(&li.record, &li.frames, h, g)
                };
                unresolved += re.unresolved;
                extrapolated += re
                    .ejections
                    .iter()
                    .filter(|r| r.method == crate::rethreshold::Method::Extrapolated)
                    .count();
                re.record
            }
        };
        analyses.push(analyze(&record, p.mass_kg));
        Ok(())
    })?;
    let physics = physics.ok_or_else(|| {
        BadInput(format!(
            "{}: no complete impact in the logs ({} shard files read)",
            source.describe(),
            shards
                .iter()
                .filter(|s| s.state != ShardState::Missing)
                .count()
        ))
    })?;
    heights.sort_by(f64::total_cmp);
    let h = heights[heights.len() / 2];
    let ensembles = observables::ensembles(analyses, |b| {
        kinds.get(b).cloned().unwrap_or_else(|| "file".into())
    });
    Ok(Loaded {
        source: source.describe(),
        shards,
        physics,
        ensembles,
        threshold_height_m: h,
        rethresholded: opts.z_th_above_surface.is_some(),
        check,
        unresolved,
        extrapolated,
        job_fingerprint: fingerprint,
        read_seconds: started.elapsed().as_secs_f64(),
    })
}

/// One row of the comparison with the paper.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub figure: &'static str,
    pub observable: String,
    pub bed: String,
    pub ours: Option<f64>,
    pub ours_stderr: Option<f64>,
    /// The paper's value, or its words where it gives no number.
    pub paper: String,
    pub paper_value: Option<f64>,
    pub verdict: String,
}

fn verdict_num(ours: Option<f64>, se: Option<f64>, paper: f64) -> String {
    match (ours, se) {
        (None, _) => "not measured".into(),
        (Some(o), Some(s)) if s > 0.0 => {
            let z = (o - paper) / s;
            if z.abs() <= 2.0 {
                format!("agrees ({z:+.1} standard errors)")
            } else {
                format!("differs by {z:+.1} standard errors")
            }
        }
        (Some(o), _) => format!(
            "{:+.0} % from the paper (no error)",
            (o / paper - 1.0) * 100.0
        ),
    }
}

fn yes_no(ok: bool) -> String {
    if ok {
        "yes".into()
    } else {
        "no".into()
    }
}

fn beds_of(o: &Observables, kind: &str) -> Vec<String> {
    o.beds
        .iter()
        .filter(|b| b.bed_kind == kind)
        .map(|b| b.bed.clone())
        .collect()
}

fn ens_of<'a>(o: &'a Observables, bed: &str) -> Vec<&'a EnsembleStats> {
    o.ensembles.iter().filter(|e| e.bed == bed).collect()
}

fn param(p: &Param) -> (Option<f64>, Option<f64>) {
    (Some(p.value), p.stderr)
}

/// The comparison table (MODEL.md, "Observables and the paper's numbers").
pub fn compare(o: &Observables, ens: &[Ensemble]) -> Vec<Comparison> {
    let mut rows = Vec::new();
    let mut num = |figure: &'static str,
                   obs: &str,
                   bed: &str,
                   (ours, se): (Option<f64>, Option<f64>),
                   paper: f64| {
        rows.push(Comparison {
            figure,
            observable: obs.to_string(),
            bed: bed.to_string(),
            ours,
            ours_stderr: se,
            paper: format!("{paper}"),
            paper_value: Some(paper),
            verdict: verdict_num(ours, se, paper),
        });
    };
    let rp = beds_of(o, "rp");
    let fcc = beds_of(o, "fcc");
    for b in &o.beds {
        // Fig. 2: the fit at the speed nearest 25 m/s.
        let fits: Vec<_> = b
            .restitution_by_speed
            .iter()
            .filter_map(|f| f.done())
            .collect();
        let near = fits.iter().min_by(|x, y| {
            let d = |f: &&&observables::RestitutionFit| {
                (f.speed_m_s.unwrap_or(0.0) - paper::RESTITUTION_FIT_SPEED_M_S).abs()
            };
            d(x).total_cmp(&d(y))
        });
        if b.bed_kind == "rp" {
            match near {
                Some(f) => {
                    let v = f.speed_m_s.unwrap_or(0.0);
                    num(
                        "Fig. 2",
                        &format!("e_R = A - B sin theta_I: A (V_I = {v} m/s)"),
                        &b.bed,
                        param(&f.a),
                        paper::RESTITUTION_A,
                    );
                    num(
                        "Fig. 2",
                        &format!("e_R = A - B sin theta_I: B (V_I = {v} m/s)"),
                        &b.bed,
                        param(&f.b),
                        paper::RESTITUTION_B,
                    );
                }
                None => {
                    num(
                        "Fig. 2",
                        "e_R = A - B sin theta_I: A (needs two angles)",
                        &b.bed,
                        (None, None),
                        paper::RESTITUTION_A,
                    );
                }
            }
        }
        // Fig. 3.
        if let Some((n0, zeta)) = paper::ejection_law(&b.bed_kind) {
            match b.ejection_number.done() {
                Some(f) => {
                    num("Fig. 3", "ejection law n0", &b.bed, param(&f.n0), n0);
                    num("Fig. 3", "ejection law zeta", &b.bed, param(&f.zeta), zeta);
                }
                None => num(
                    "Fig. 3",
                    "ejection law n0, zeta (needs two speeds)",
                    &b.bed,
                    (None, None),
                    n0,
                ),
            }
        }
        // Fig. 10a.
        if let Some(f) = b.energy_ratio.done() {
            num(
                "Fig. 10a",
                "E_E = r E_b: r (paper's E_E)",
                &b.bed,
                param(&f.r),
                paper::ENERGY_RATIO_R,
            );
            num(
                "Fig. 10a",
                "E_E = r E_b: r (exact sums)",
                &b.bed,
                param(&f.r_exact),
                paper::ENERGY_RATIO_R,
            );
        }
    }
    let mut qual = |figure: &'static str,
                    obs: String,
                    bed: String,
                    ours: Option<f64>,
                    paper: &str,
                    verdict: String| {
        rows.push(Comparison {
            figure,
            observable: obs,
            bed,
            ours,
            ours_stderr: None,
            paper: paper.to_string(),
            paper_value: None,
            verdict,
        });
    };
    // FCC above RP, and RP ejecting more than twice FCC, on the settings both beds have.
    for r in &rp {
        for f in &fcc {
            let pairs: Vec<(&EnsembleStats, &EnsembleStats)> = ens_of(o, r)
                .into_iter()
                .filter_map(|a| {
                    ens_of(o, f)
                        .into_iter()
                        .find(|b| b.speed_m_s == a.speed_m_s && b.angle_deg == a.angle_deg)
                        .map(|b| (a, b))
                })
                .collect();
            if pairs.is_empty() {
                continue;
            }
            let above = pairs
                .iter()
                .filter(|(a, b)| matches!((a.e_r_mean, b.e_r_mean), (Some(x), Some(y)) if y > x))
                .count();
            qual(
                "Fig. 2",
                "FCC e_R above RP: settings where it is".into(),
                format!("{r} / {f}"),
                Some(above as f64),
                "FCC above RP",
                format!("{} of {} settings", above, pairs.len()),
            );
            let ratios: Vec<f64> = pairs
                .iter()
                .filter(|(_, b)| b.n_mean > 0.0)
                .map(|(a, b)| a.n_mean / b.n_mean)
                .collect();
            let m = crate::stats::mean(&ratios);
            qual(
                "Fig. 3",
                "mean n RP / FCC (mean over common settings)".into(),
                format!("{r} / {f}"),
                m,
                "more than 2",
                m.map_or("not measured".into(), |m| yes_no(m > 2.0)),
            );
        }
    }
    for b in &o.beds {
        let e = ens_of(o, &b.bed);
        let kind = b.bed_kind.as_str();
        let th: Vec<f64> = e.iter().filter_map(|s| s.theta_e_mean_deg).collect();
        let m = crate::stats::mean(&th);
        if kind == "rp" {
            qual(
                "Fig. 4",
                "mean theta_E (deg), mean over ensembles".into(),
                b.bed.clone(),
                m,
                "about 60, constant",
                m.map_or("not measured".into(), |m| {
                    format!("{:+.1} deg from 60", m - paper::THETA_E_RP_DEG)
                }),
            );
        }
        let peak = b.pooled.theta_e_histogram.peak();
        match kind {
            "rp" => qual(
                "Fig. 5",
                "peak of P(theta_E) (deg), all ensembles".into(),
                b.bed.clone(),
                peak,
                "about 60",
                peak.map_or("not measured".into(), |p| {
                    format!("{:+.1} deg from 60", p - paper::THETA_E_RP_DEG)
                }),
            ),
            "fcc" => qual(
                "Fig. 5",
                "peak of P(theta_E) (deg), all ensembles".into(),
                b.bed.clone(),
                peak,
                "above 80",
                peak.map_or("not measured".into(), |p| {
                    yes_no(p > paper::THETA_E_PEAK_FCC_MIN_DEG)
                }),
            ),
            _ => {}
        }
        // Fig. 6: group angles, pooled.
        let sel: Vec<&Ensemble> = ens.iter().filter(|x| x.bed == b.bed).collect();
        let gm = |g: u8| {
            let v: Vec<f64> = sel
                .iter()
                .flat_map(|x| x.impacts.iter().flat_map(|a| a.ejecta.iter()))
                .filter(|x| x.group == g)
                .map(|x| x.theta_e_deg)
                .collect();
            crate::stats::mean(&v)
        };
        let (g1, g2, g3) = (gm(1), gm(2), gm(3));
        let ok = matches!((g1, g2, g3), (Some(a), Some(b), Some(c)) if a > c && b > c);
        qual(
            "Fig. 6",
            format!(
                "mean theta_E of G1 / G2 / G3 (deg): {} / {} / {}",
                fmt_opt(g1, 1),
                fmt_opt(g2, 1),
                fmt_opt(g3, 1)
            ),
            b.bed.clone(),
            g3,
            "G1, G2 above G3",
            if g3.is_some() {
                yes_no(ok)
            } else {
                "not measured".into()
            },
        );
        // Fig. 7: the vertical component dominates.
        let frac: Vec<f64> = e
            .iter()
            .filter_map(|s| Some(s.vz_abs_norm_mean? / s.speed_norm_mean?))
            .collect();
        let f = crate::stats::mean(&frac);
        let hmax: Vec<f64> = e
            .iter()
            .filter_map(|s| {
                Some(s.vz_abs_norm_mean? / s.vx_abs_norm_mean?.max(s.vy_abs_norm_mean?))
            })
            .collect();
        let hm = crate::stats::mean(&hmax);
        qual(
            "Fig. 7",
            "mean |V_z| / mean |V| (mean over ensembles)".into(),
            b.bed.clone(),
            f,
            "the vertical component dominates",
            hm.map_or("not measured".into(), |h| {
                format!(
                    "|V_z| is {h:.1} x the larger horizontal mean: {}",
                    yes_no(h > 1.0)
                )
            }),
        );
        // Fig. 8: forms of the pooled distributions (KS distances, normalised units).
        let ks: Vec<String> = e
            .iter()
            .filter_map(|s| {
                Some(format!(
                    "{}/{}: x {:.2}, y {:.2}, z {:.2}",
                    s.speed_m_s,
                    s.angle_deg,
                    s.vx_norm_gaussian?.ks_distance,
                    s.vy_norm_gaussian?.ks_distance,
                    s.vz_norm_lognormal?.ks_distance
                ))
            })
            .collect();
        let sig: Vec<f64> = e
            .iter()
            .filter_map(|s| s.vx_norm_gaussian.map(|g| g.sigma))
            .collect();
        qual(
            "Fig. 8",
            format!(
                "sigma of V_x / sqrt(2gH), mean over ensembles; KS distances (V_I/theta_I): {}",
                ks.join("; ")
            ),
            b.bed.clone(),
            crate::stats::mean(&sig),
            "x, y Gaussian; z log-normal; FCC x, y narrower",
            "see the KS distances (0 = perfect)".into(),
        );
        // Fig. 9: G1's tail.
        let tails: Vec<&crate::stats::PowerLawFit> = e
            .iter()
            .filter_map(|s| s.g1_vz_norm_power_law.as_ref())
            .collect();
        let best = tails.iter().max_by_key(|t| t.samples);
        qual(
            "Fig. 9",
            format!(
                "G1 V_z power-law exponent alpha (largest G1 sample{})",
                best.map_or(String::new(), |t| format!(
                    ", {} of {} in the tail",
                    t.tail_samples, t.samples
                ))
            ),
            b.bed.clone(),
            best.map(|t| t.alpha),
            "power-law tail (no exponent given)",
            best.map_or("not fitted (too few G1 ejecta)".into(), |t| {
                format!("alpha {:.2} +- {:.2}", t.alpha, t.alpha_stderr)
            }),
        );
        if kind == "rp" || kind == "fcc" {
            let shares: Vec<f64> = e.iter().filter_map(|s| s.g1_energy_share).collect();
            let mn = shares.iter().copied().fold(f64::INFINITY, f64::min);
            let m = crate::stats::mean(&shares);
            qual(
                "Fig. 10b,c",
                "G1 energy share (paper's E_E), mean over ensembles".into(),
                b.bed.clone(),
                m,
                "more than 0.8",
                m.map_or("not measured".into(), |m| {
                    format!(
                        "{} (lowest ensemble {mn:.2})",
                        yes_no(m > paper::G1_ENERGY_SHARE_MIN)
                    )
                }),
            );
        }
    }
    rows
}

fn fmt_opt(x: Option<f64>, d: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.d$}"))
}

fn pm(x: Option<f64>, e: Option<f64>, d: usize) -> String {
    match (x, e) {
        (Some(x), Some(e)) => format!("{x:.d$} ± {e:.d$}"),
        (Some(x), None) => format!("{x:.d$}"),
        _ => "-".into(),
    }
}

/// The Markdown report.
pub fn markdown(l: &Loaded, o: &Observables, cmp: &[Comparison], figures: &[PathBuf]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Splash report: {}\n", l.source);
    let _ = writeln!(
        s,
        "{} impacts in {} ensembles from {} shard logs ({:.1} MB, read in {:.2} s); job fingerprint {}.",
        l.impacts(),
        l.ensembles.len(),
        l.shards.iter().filter(|x| x.state != ShardState::Missing).count(),
        l.bytes() as f64 / 1e6,
        l.read_seconds,
        l.job_fingerprint.as_deref().unwrap_or("?")
    );
    for sh in &l.shards {
        match sh.state {
            ShardState::Complete => {}
            ShardState::Partial => {
                let _ = writeln!(
                    s,
                    "- {}: partial log, {} complete impacts{} read.",
                    sh.path.display(),
                    sh.impacts,
                    sh.planned.map_or(String::new(), |p| format!(" of {p}"))
                );
            }
            ShardState::Salvaged => {
                let _ = writeln!(
                    s,
                    "- {}: damaged, {} impacts before the damage read: {}",
                    sh.path.display(),
                    sh.impacts,
                    sh.damage.as_deref().unwrap_or("")
                );
            }
            ShardState::Missing => {
                let _ = writeln!(
                    s,
                    "- {}: not written yet ({} impacts planned).",
                    sh.path.display(),
                    sh.planned.unwrap_or(0)
                );
            }
        }
    }
    let p = &o.physics;
    let _ = writeln!(
        s,
        "\nGrain: m = {} kg, d = {} m, g = {} m/s^2. Ejection threshold H = {:.4} m above the surface ({}). \
         Velocities are normalised by sqrt(2 g H) = {:.4} m/s and energies by m g H = {:.4e} J (MODEL.md's reading of the paper's z_th).",
        p.mass_kg,
        p.diameter_m(),
        p.gravity_m_s2,
        l.threshold_height_m,
        if l.rethresholded { "recomputed from the logged trajectories" } else { "the runner's, from the logged events" },
        o.scales.velocity_m_s,
        o.scales.energy_j
    );
    let _ = writeln!(s, "\nTrapped impacts (the incident grain never rose back through the threshold) are left out of e_R and E_b and counted in the `trapped` column; the mean n counts every impact. \
        E_E (paper) = m mean(n) mean(|V_E|)^2 / 2; E_E (exact) = the mean of each impact's sum of m |V_E|^2 / 2. Shares E_R^alpha use the paper's E_E^alpha; the exact-sum shares follow in brackets.");
    if let Some(c) = &l.check {
        let _ = writeln!(s, "\n## Re-threshold check at the runner's own height\n");
        let _ = writeln!(s, "Ejection recomputed from the trajectories at the runner's threshold, against the logged events ({} impacts): \
            {} of {} logged ejections found (missed: {}, extra: {}); {} extrapolated from a first sample above the threshold; {} unresolved.",
            c.impacts, c.matched, c.logged, c.missed.len(), c.extra.len(), c.extrapolated, c.unresolved);
        let _ = writeln!(
            s,
            "\n| | largest difference | largest error estimate |\n|---|---|---|"
        );
        let _ = writeln!(
            s,
            "| crossing time, interpolated (s) | {:.3e} | {:.3e} |",
            c.max_time_diff_s, c.max_time_error_s
        );
        let _ = writeln!(
            s,
            "| crossing velocity, interpolated (m/s) | {:.3e} | {:.3e} |",
            c.max_velocity_diff_m_s, c.max_velocity_error_m_s
        );
        let _ = writeln!(
            s,
            "| crossing time, extrapolated (s) | {:.3e} | not bounded |",
            c.max_time_diff_extrapolated_s
        );
        let _ = writeln!(
            s,
            "| crossing velocity, extrapolated (m/s) | {:.3e} | not bounded |",
            c.max_velocity_diff_extrapolated_m_s
        );
        let _ = writeln!(
            s,
            "| rebound time (s) / velocity (m/s) | {:.3e} / {:.3e} | ({} of {} rebounds found) |",
            c.rebound_max_time_diff_s,
            c.rebound_max_velocity_diff_m_s,
            c.rebounds_matched,
            c.rebounds_logged
        );
        let _ = writeln!(
            s,
            "| free-flight crossings ({}): time (s) / velocity (m/s) | {:.3e} / {:.3e} | 0 (rounding) |",
            c.free_flight, c.free_flight_max_time_diff_s, c.free_flight_max_velocity_diff_m_s
        );
        let _ = writeln!(
            s,
            "\n{} interpolated crossings differ from the logged ones by more than their estimate. \
             The estimate is the velocity change that gravity does not explain over the sampling \
             interval (contacts), and the height error it can cause over the interval divided by \
             the rising speed; in free flight it is zero and the cubic interpolation is exact.",
            c.outside_estimate
        );
        if l.unresolved + l.extrapolated > 0 {
            let _ = writeln!(
                s,
                "\nAt H = {} m: {} crossings extrapolated, {} grains unresolved.",
                l.threshold_height_m, l.extrapolated, l.unresolved
            );
        }
    }
    let _ = writeln!(s, "\n## Ensembles\n");
    let _ = writeln!(s, "| ensemble | bed | V_I (m/s) | theta_I (deg) | impacts | trapped | e_R | n | theta_E (deg) | E_b/mgH | E_E/mgH (paper) | E_E/mgH (exact) | G1 / G2 / G3 energy share |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for e in &o.ensembles {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {} / {} / {} ({} / {} / {}) |",
            e.id, e.bed_kind, e.speed_m_s, e.angle_deg, e.impacts, e.trapped,
            pm(e.e_r_mean, e.e_r_std, 3),
            pm(Some(e.n_mean), e.n_std, 1),
            pm(e.theta_e_mean_deg, e.theta_e_std_deg, 1),
            fmt_opt(e.e_b_norm, 1), e.e_e_norm, e.e_e_exact_norm,
            fmt_opt(e.g1_energy_share, 2), fmt_opt(e.g2_energy_share, 2), fmt_opt(e.g3_energy_share, 2),
            fmt_opt(e.g1_energy_share_exact, 2), fmt_opt(e.g2_energy_share_exact, 2), fmt_opt(e.g3_energy_share_exact, 2),
        );
    }
    let _ = writeln!(
        s,
        "\n(± : standard deviation over impacts; for theta_E over the splashes' means.)\n"
    );
    let _ = writeln!(s, "### Ejection velocities (normalised by sqrt(2 g H); fits by maximum likelihood ± standard errors)\n");
    let _ = writeln!(s, "| ensemble | ejecta | mean abs V (V_x / V_y / V_z / speed) | V_x Gaussian mean, sigma | V_y Gaussian mean, sigma | V_z log-normal mu, sigma | G1 V_z power-law alpha (x_min, tail) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for e in &o.ensembles {
        let g = |f: &Option<crate::stats::GaussianFit>| {
            f.map_or("-".into(), |f| {
                format!(
                    "{} , {}",
                    pm(Some(f.mean), Some(f.mean_stderr), 3),
                    pm(Some(f.sigma), Some(f.sigma_stderr), 3)
                )
            })
        };
        let ln = e.vz_norm_lognormal.map_or("-".into(), |f| {
            format!(
                "{} , {}",
                pm(Some(f.mu), Some(f.mu_stderr), 3),
                pm(Some(f.sigma), Some(f.sigma_stderr), 3)
            )
        });
        let pl = e.g1_vz_norm_power_law.map_or("-".into(), |f| {
            format!(
                "{} ({:.2}, {} of {})",
                pm(Some(f.alpha), Some(f.alpha_stderr), 2),
                f.x_min,
                f.tail_samples,
                f.samples
            )
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} / {} / {} / {} | {} | {} | {} | {} |",
            e.id,
            e.ejected_total,
            fmt_opt(e.vx_abs_norm_mean, 2),
            fmt_opt(e.vy_abs_norm_mean, 2),
            fmt_opt(e.vz_abs_norm_mean, 2),
            fmt_opt(e.speed_norm_mean, 2),
            g(&e.vx_norm_gaussian),
            g(&e.vy_norm_gaussian),
            ln,
            pl
        );
    }
    let _ = writeln!(s, "\n## Fits across ensembles\n");
    let _ = writeln!(s, "| bed | fit | value | how |\n|---|---|---|---|");
    for b in &o.beds {
        for f in &b.restitution_by_speed {
            match f {
                observables::Fit::Done(f) => {
                    let _ = writeln!(s, "| {} | e_R = a - b sin theta_I at V_I = {} m/s | a = {}, b = {} ({} impacts, {} angles) | {} |", b.bed,
                        fmt_opt(f.speed_m_s, 0), pm(Some(f.a.value), f.a.stderr, 3), pm(Some(f.b.value), f.b.stderr, 3), f.impacts, f.angles, f.method);
                }
                observables::Fit::NotFitted { not_fitted } => {
                    let _ = writeln!(
                        s,
                        "| {} | e_R = a - b sin theta_I | not fitted: {not_fitted} | |",
                        b.bed
                    );
                }
            }
        }
        match &b.ejection_number {
            observables::Fit::Done(f) => {
                let _ = writeln!(s, "| {} | n = n0 (1 - e_R^2)(V_I/(zeta sqrt(g d)) - 1) | n0 = {}, zeta = {} ({} ensembles, {} speeds) | {} ({} replicates, seed {}) |", b.bed,
                    pm(Some(f.n0.value), f.n0.stderr, 1), pm(Some(f.zeta.value), f.zeta.stderr, 1), f.ensembles, f.speeds, f.method, f.bootstrap_replicates_used, observables::BOOTSTRAP_SEED);
            }
            observables::Fit::NotFitted { not_fitted } => {
                let _ = writeln!(
                    s,
                    "| {} | ejection-number law | not fitted: {not_fitted} | |",
                    b.bed
                );
            }
        }
        match &b.energy_ratio {
            observables::Fit::Done(f) => {
                let _ = writeln!(s, "| {} | E_E = r E_b | r = {} (paper's E_E), {} (exact sums) | {} ({} replicates) |", b.bed,
                    pm(Some(f.r.value), f.r.stderr, 3), pm(Some(f.r_exact.value), f.r_exact.stderr, 3), f.method, f.bootstrap_replicates_used);
            }
            observables::Fit::NotFitted { not_fitted } => {
                let _ = writeln!(
                    s,
                    "| {} | E_E = r E_b | not fitted: {not_fitted} | |",
                    b.bed
                );
            }
        }
    }
    let _ = writeln!(s, "\n## Against the paper (MODEL.md)\n");
    let _ = writeln!(
        s,
        "| figure | observable | bed | this run | paper | verdict |\n|---|---|---|---|---|---|"
    );
    for c in cmp {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            c.figure,
            c.observable,
            c.bed,
            pm(c.ours, c.ours_stderr, 3),
            c.paper,
            c.verdict
        );
    }
    if !figures.is_empty() {
        let _ = writeln!(s, "\n## Figures\n");
        for f in figures
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
        {
            let name = f
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            let _ = writeln!(s, "![{name}]({name})");
        }
    }
    s
}

/// The `--json` document.
pub fn json_doc(l: &Loaded, o: &Observables, cmp: &[Comparison], figures: &[PathBuf]) -> Value {
    json!({
        "source": l.source,
        "job_fingerprint": l.job_fingerprint,
        "impacts": l.impacts(),
        "bytes": l.bytes(),
        "read_seconds": l.read_seconds,
        "shards": l.shards,
        "threshold_height_above_surface_m": l.threshold_height_m,
        "rethresholded": l.rethresholded,
        "rethreshold_check": l.check,
        "rethreshold_extrapolated": l.extrapolated,
        "rethreshold_unresolved": l.unresolved,
        "physics": o.physics,
        "scales": o.scales,
        "bootstrap": {"seed": observables::BOOTSTRAP_SEED, "replicates": observables::BOOTSTRAP_REPLICATES},
        "ensembles": o.ensembles,
        "beds": o.beds,
        "paper_comparison": cmp,
        "figures": figures,
    })
}

/// Options of `splash-tools report`.
#[derive(Clone, Debug, Default)]
pub struct ReportOptions {
    pub load: LoadOptions,
    pub out: Option<PathBuf>,
    pub json: bool,
}

/// What the report produced.
pub struct ReportOutput {
    pub stdout: String,
    pub files: Vec<PathBuf>,
    pub loaded: Loaded,
}

/// Errors writing the report's files (exit 1), apart from bad input (exit 2).
#[derive(Debug)]
pub enum ReportError {
    Input(BadInput),
    Output(String),
}

pub fn report(source: &Source, opts: &ReportOptions) -> Result<ReportOutput, ReportError> {
    let loaded = load(source, &opts.load).map_err(ReportError::Input)?;
    let sc = Scales::new(&loaded.physics, loaded.threshold_height_m);
    let o = observables::observables(&loaded.ensembles, &loaded.physics, &sc);
    let cmp = compare(&o, &loaded.ensembles);
    let mut files = Vec::new();
    if let Some(dir) = &opts.out {
        files =
            crate::figures::write_all(&loaded.ensembles, &o, dir).map_err(ReportError::Output)?;
    }
    let md = markdown(&loaded, &o, &cmp, &files);
    let doc = json_doc(&loaded, &o, &cmp, &files);
    let mut json_text = serde_json::to_string_pretty(&doc).expect("JSON serialises");
    json_text.push('\n');
    if let Some(dir) = &opts.out {
        for (name, text) in [("report.md", &md), ("report.json", &json_text)] {
            let p = dir.join(name);
            std::fs::write(&p, text)
                .map_err(|e| ReportError::Output(format!("{}: cannot write: {e}", p.display())))?;
            files.push(p);
        }
    }
    Ok(ReportOutput {
        stdout: if opts.json { json_text } else { md },
        files,
        loaded,
    })
}

/// Convenience for tests and the splash function: load and compute.
pub fn observables_of(
    source: &Source,
    opts: &LoadOptions,
) -> Result<(Loaded, Observables), BadInput> {
    let loaded = load(source, opts)?;
    let sc = Scales::new(&loaded.physics, loaded.threshold_height_m);
    let o = observables::observables(&loaded.ensembles, &loaded.physics, &sc);
    Ok((loaded, o))
}

/// Whether `p` looks like a run directory (has a manifest).
pub fn is_run_dir(p: &Path) -> bool {
    p.join(splash::rundir::MANIFEST_FILE).exists()
}
