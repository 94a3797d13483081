//! The Markdown report.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::causes::Difference;
use super::evaluate::ClaimResult;
use super::load::Loaded;
use super::measure::View;
use super::setup::Setup;
use crate::analyse::impact::FAR_FROM_COLLISION_M;
use crate::analyse::observables::{Fit, Observables, BOOTSTRAP_SEED, LATE_AFTER_S};
use crate::analyse::rethreshold::Agreement;
use crate::analyse::stats::GaussianFit;
use crate::read::logs::ShardState;

pub(super) fn fmt_opt(x: Option<f64>, d: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.d$}"))
}

pub(super) fn pm(x: Option<f64>, e: Option<f64>, d: usize) -> String {
    match (x, e) {
        (Some(x), Some(e)) => format!("{x:.d$} ± {e:.d$}"),
        (Some(x), None) => format!("{x:.d$}"),
        _ => "-".into(),
    }
}

/// What the report sets against the paper, and the set-up it states first.
pub struct PaperSections<'a> {
    pub setup: &'a Setup,
    pub claims: &'a [ClaimResult],
    pub differences: &'a [Difference],
    /// The report's own reading, for the fits' goodness.
    pub view: &'a View<'a>,
}

/// The Markdown report.
pub fn markdown(l: &Loaded, o: &Observables, p: &PaperSections, figures: &[PathBuf]) -> String {
    let mut s = String::new();
    summary(&mut s, l);
    super::setup::markdown(&mut s, p.setup);
    units(&mut s, l, o);
    if let Some(c) = &l.check {
        rethreshold_check(&mut s, l, c);
    }
    ensembles_table(&mut s, o);
    velocities_table(&mut s, o);
    far_table(&mut s, o);
    late_table(&mut s, o);
    fits_table(&mut s, o, p.view);
    super::against::markdown(&mut s, p.claims);
    super::causes::markdown(&mut s, p.claims, p.differences);
    figure_links(&mut s, figures);
    s.push_str(&crate::analyse::tails::report_sections(&l.ensembles, o));
    s
}

/// The title, what was read, and the state of every shard that is not complete.
fn summary(s: &mut String, l: &Loaded) {
    let _ = writeln!(s, "# Splash report: {}\n", l.source);
    if let Some(label) = l.partial_label() {
        let _ = writeln!(
            s,
            "**This report is {label}.** Its numbers and figures are those of the impacts run so far; the run continues.\n"
        );
    }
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
    if let Some(left) = l.second_splash {
        let _ = writeln!(
            s,
            "\n**First splashes only** (`--first-splash-only`): the {} ejecta that crossed z_th after the incident grain landed again, in {} impacts, are left out of every number and figure.",
            left.ejecta, left.impacts
        );
    }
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
            // One line for all of them (below): a sweep's first hours leave hundreds.
            ShardState::Missing => {}
        }
    }
    not_written(s, l);
}

/// The shards not written yet, in one line: how many, the impacts they plan, and how
/// many in each ensemble (the shard's folder).
fn not_written(s: &mut String, l: &Loaded) {
    let missing: Vec<_> = l
        .shards
        .iter()
        .filter(|x| x.state == ShardState::Missing)
        .collect();
    if missing.is_empty() {
        return;
    }
    let planned: u64 = missing.iter().map(|x| x.planned.unwrap_or(0) as u64).sum();
    let mut by_ensemble: Vec<(String, usize)> = Vec::new();
    for sh in &missing {
        let folder = sh.path.parent().and_then(|p| p.file_name());
        let name = folder.map_or("?".into(), |f| f.to_string_lossy().into_owned());
        match by_ensemble.last_mut() {
            Some((last, n)) if *last == name => *n += 1,
            _ => by_ensemble.push((name, 1)),
        }
    }
    let each: Vec<String> = by_ensemble
        .iter()
        .map(|(name, n)| format!("{name} {n}"))
        .collect();
    let shards = match missing.len() {
        1 => "1 shard".to_string(),
        n => format!("{n} shards"),
    };
    let _ = writeln!(
        s,
        "- Not written yet: {shards} ({planned} impacts planned); by ensemble: {}.",
        each.join(", ")
    );
}

/// The grain, the threshold and the units of the normalised values.
fn units(s: &mut String, l: &Loaded, o: &Observables) {
    let p = &o.physics;
    let _ = writeln!(
        s,
        "\nGrain: m = {} kg, d = {} m, g = {} m/s^2. Ejection threshold H = {:.4} m above the surface ({}). \
         Velocities are normalised by sqrt(2 g H) = {:.4} m/s and energies by m g H = {:.4e} J (`docs/model.md`'s reading of the paper's z_th).",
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
}

/// Ejection recomputed at the runner's own height against the logged events.
fn rethreshold_check(s: &mut String, l: &Loaded, c: &Agreement) {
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

fn ensembles_table(s: &mut String, o: &Observables) {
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
    rotation_table(s, o);
    let _ = writeln!(
        s,
        "\n(± : standard deviation over impacts; for theta_E over the splashes' means.)\n"
    );
    let _ = writeln!(s, "### Ejection velocities (normalised by sqrt(2 g H); fits by maximum likelihood ± standard errors)\n");
    let _ = writeln!(s, "| ensemble | ejecta | mean abs V (V_x / V_y / V_z / speed) | V_x Gaussian mean, sigma | V_y Gaussian mean, sigma | V_z log-normal mu, sigma | G1 V_z power-law alpha (x_min, tail) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
}

fn velocities_table(s: &mut String, o: &Observables) {
    for e in &o.ensembles {
        let g = |f: &Option<GaussianFit>| {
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
}

/// The late ejections per ensemble, which stretch the timing groups' period.
fn late_table(s: &mut String, o: &Observables) {
    let ms = LATE_AFTER_S.map(|t| t * 1e3);
    let _ = writeln!(s, "\n### Late ejections\n");
    let _ = writeln!(
        s,
        "Ejecta that cross z_th more than {} and {} ms after the first contact, the latest crossing, and how fast those after {} ms rise: \
         each late ejection stretches the period whose thirds are the timing groups. \
         The last two columns give the impacts whose incident grain landed again inside the record (fell through z_th, or bounced less than a radius above it) after a flight at least a grain diameter above z_th \
         (kept in by the box's walls) and the ejecta that crossed after it: a second splash, counted in the first.\n",
        ms[0], ms[1], ms[0]
    );
    let _ = writeln!(
        s,
        "| ensemble | ejecta | after {} ms | after {} ms | latest (ms) | median speed after {} ms (m/s) | incident grain lands again (impacts) | ejecta after it lands |\n|---|---|---|---|---|---|---|---|",
        ms[0], ms[1], ms[0]
    );
    for e in &o.ensembles {
        let l = &e.late;
        let pct = |k: usize| 100.0 * l.counts[k] as f64 / e.ejected_total.max(1) as f64;
        let _ = writeln!(
            s,
            "| {} | {} | {} ({:.2} %) | {} ({:.2} %) | {} | {} | {} of {} | {} ({:.2} %) |",
            e.id,
            e.ejected_total,
            l.counts[0],
            pct(0),
            l.counts[1],
            pct(1),
            fmt_opt(l.latest_s.map(|t| t * 1e3), 0),
            fmt_opt(l.speed_median_m_s, 2),
            l.incident_lands_again,
            e.impacts,
            l.after_incident_lands,
            100.0 * l.after_incident_lands as f64 / e.ejected_total.max(1) as f64,
        );
    }
}

/// The ejecta far from the collision (the box's edges) per ensemble, and G1's energy
/// share with and without them.
fn far_table(s: &mut String, o: &Observables) {
    let cm = FAR_FROM_COLLISION_M * 100.0;
    let _ = writeln!(s, "\n### Ejections far from the collision\n");
    let _ = writeln!(
        s,
        "Ejecta that cross z_th more than {cm} cm (horizontally) from the collision point, the median of their crossing times, \
         and G1's share of E_E (the paper's) with all ejecta and without those, the timing groups drawn again over the ejecta kept.\n"
    );
    let _ = writeln!(s, "| ensemble | ejecta | beyond {cm} cm | their median crossing (ms) | G1 share | G1 share without them |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for e in &o.ensembles {
        let frac = e.ejected_far as f64 / e.ejected_total.max(1) as f64;
        let _ = writeln!(
            s,
            "| {} | {} | {} ({:.1} %) | {} | {} | {} |",
            e.id,
            e.ejected_total,
            e.ejected_far,
            100.0 * frac,
            fmt_opt(e.far_time_median_s.map(|t| t * 1e3), 0),
            fmt_opt(e.g1_energy_share, 3),
            fmt_opt(e.g1_energy_share_near, 3),
        );
    }
}

/// Each bed's laws fitted to whatever speeds and angles it has, with chi^2/dof of the
/// ensembles' means about the law (their standard errors).
fn fits_table(s: &mut String, o: &Observables, v: &View) {
    use super::claims::Observable as O;
    use super::measure::{ejection_fit, energy_ratio, restitution, MeanSpeed, Reading};
    let _ = writeln!(s, "\n## Fits across ensembles\n");
    let _ = writeln!(s, "Each law fitted to the speeds and angles this run has (two of each at least). chi^2/dof: the ensembles' means about the fitted law, with their standard errors over impacts.\n");
    let _ = writeln!(
        s,
        "| bed | fit | value | chi^2/dof | how |\n|---|---|---|---|---|"
    );
    let chi = |x: Option<f64>| x.map_or("-".into(), |c| format!("{c:.1}"));
    for b in &o.beds {
        let mine: Vec<&crate::analyse::observables::Ensemble> =
            v.ensembles.iter().filter(|e| e.bed == b.bed).collect();
        for f in &b.restitution_by_speed {
            fit_row(s, &b.bed, "e_R = a - b sin theta_I", f, |f| {
                let at: Vec<&crate::analyse::observables::Ensemble> = mine
                    .iter()
                    .copied()
                    .filter(|e| Some(e.speed_m_s) == f.speed_m_s)
                    .collect();
                let c = restitution(v, &at, O::RestitutionA)
                    .ok()
                    .and_then(|m| m.chi2_dof);
                format!("| {} | e_R = a - b sin theta_I at V_I = {} m/s | a = {}, b = {} ({} impacts, {} angles) | {} | {} |", b.bed,
                fmt_opt(f.speed_m_s, 0), pm(Some(f.a.value), f.a.stderr, 3), pm(Some(f.b.value), f.b.stderr, 3), f.impacts, f.angles, chi(c), f.method)
            });
        }
        fit_row(s, &b.bed, "ejection-number law", &b.ejection_number, |f| {
            let c = ejection_fit(v, &mine, &Reading::primary(O::EjectionN0))
                .ok()
                .and_then(|l| l.chi2_dof);
            format!("| {} | n = n0 (1 - e_R^2)(V_I/(zeta sqrt(g d)) - 1) | n0 = {}, zeta = {} ({} ensembles, {} speeds) | {} | {} ({} replicates, seed {}) |", b.bed,
            pm(Some(f.n0.value), f.n0.stderr, 1), pm(Some(f.zeta.value), f.zeta.stderr, 1), f.ensembles, f.speeds, chi(c), f.method, f.bootstrap_replicates_used, BOOTSTRAP_SEED)
        });
        fit_row(s, &b.bed, "E_E = r E_b", &b.energy_ratio, |f| {
            let c = energy_ratio(v, &mine, MeanSpeed::Pooled)
                .ok()
                .and_then(|m| m.chi2_dof);
            // With the friction option: r of the translational and rotational energy.
            let total = f.r_total.as_ref().map_or(String::new(), |t| {
                format!(
                    ", {} (exact, with rotation)",
                    pm(Some(t.value), t.stderr, 3)
                )
            });
            format!(
                "| {} | E_E = r E_b | r = {} (paper's E_E), {} (exact sums){total} | {} | {} ({} replicates) |",
                b.bed,
                pm(Some(f.r.value), f.r.stderr, 3),
                pm(Some(f.r_exact.value), f.r_exact.stderr, 3),
                chi(c),
                f.method,
                f.bootstrap_replicates_used
            )
        });
    }
}

/// One row of the fits table: the fit's own row, or the law and why it was not fitted.
fn fit_row<T>(s: &mut String, bed: &str, law: &str, fit: &Fit<T>, done: impl Fn(&T) -> String) {
    let _ = match fit {
        Fit::Done(f) => writeln!(s, "{}", done(f)),
        Fit::NotFitted { not_fitted } => {
            writeln!(s, "| {bed} | {law} | not fitted: {not_fitted} | | |")
        }
    };
}

fn figure_links(s: &mut String, figures: &[PathBuf]) {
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
}

/// With the friction option: the ejecta's rotational energy and its share of their
/// kinetic energy, per ensemble (nothing for a frictionless run).
fn rotation_table(s: &mut String, o: &Observables) {
    if o.ensembles.iter().all(|e| e.rotational_share.is_none()) {
        return;
    }
    let _ = writeln!(s, "\n### Rotation of the ejecta (friction option)\n");
    let _ = writeln!(s, "| ensemble | E_rot (J) | E_rot / (E_E exact + E_rot) |");
    let _ = writeln!(s, "|---|---|---|");
    for e in &o.ensembles {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            e.id,
            e.e_e_rotational_j
                .map_or("-".into(), |x| format!("{x:.3e}")),
            fmt_opt(e.rotational_share, 3),
        );
    }
}
