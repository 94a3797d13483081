//! A picture of one splash ([`crate::draw::figures::one_splash`]): `splash-tools picture
//! FILE.mcap --impact K --out FILE.png|svg` for any impact, its title, and which impact
//! is an ensemble's typical one, the one whose ejected number n is closest to the
//! ensemble's mean n (ties go to the lowest index): a splash of that setting as it
//! usually goes, not its largest or its emptiest. The report draws those
//! (`report::pictures`).

use std::path::Path;

use crate::analyse::impact::{analyze, ImpactAnalysis};
use crate::analyse::observables::Ensemble;
use crate::draw::figures::one_splash;
use crate::draw::plot;
use crate::read::job::{container, job_meta, Physics};
use crate::read::shard::read_one_impact;
use crate::{BadInput, ToolError};

/// The picture's title: the impact, its setting, its ejecta by group and its rebound.
pub fn title(a: &ImpactAnalysis) -> String {
    let g = &a.groups;
    let rebound = a
        .e_r
        .map_or_else(|| "trapped".into(), |e| format!("e_R {e:.2}"));
    format!(
        "One splash: {} bed, V_I {} m/s, theta_I {} deg, impact {}: n = {} (G1 {}, G2 {}, G3 {}), {rebound}",
        a.bed,
        a.speed_m_s,
        a.angle_deg,
        a.impact_index,
        a.ejecta.len(),
        g[0].count,
        g[1].count,
        g[2].count
    )
}

/// Draws impact `k` of the shard at `path` to `out` (PNG or SVG by its extension);
/// returns the damage warning when salvaging.
pub fn picture(
    path: &Path,
    k: u32,
    salvage: bool,
    out: &Path,
) -> Result<Option<String>, ToolError> {
    if !out.extension().is_some_and(|e| e == "png" || e == "svg") {
        return Err(BadInput(format!(
            "--out {}: the file name must end in .png or .svg",
            out.display()
        ))
        .into());
    }
    let (li, warning) = read_one_impact(path, k, salvage)?;
    let meta = job_meta(path, &li)?;
    let p = Physics::of_log(path, &meta)?;
    let a = analyze(&li.record, p.mass_kg);
    let stem = out.file_stem().map(|s| s.to_string_lossy().to_string());
    let container = container(&meta.job, &li.record.setup.bed);
    let f = one_splash::figure(
        &li.record,
        &li.frames,
        &p,
        container,
        stem.as_deref().unwrap_or("splash"),
        &title(&a),
    );
    plot::write_to(&f, out)?;
    Ok(warning)
}

/// The position of the count closest to the counts' mean, and that mean; ties go to the
/// first. `None` for no counts.
fn closest_to_mean(counts: &[usize]) -> Option<(usize, f64)> {
    if counts.is_empty() {
        return None;
    }
    let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
    let distance = |n: usize| (n as f64 - mean).abs();
    let best = (0..counts.len())
        .reduce(|best, i| {
            if distance(counts[i]) < distance(counts[best]) {
                i
            } else {
                best
            }
        })
        .expect("counts is not empty");
    Some((best, mean))
}

/// The impact of `e` whose ejected number is closest to the ensemble's mean, and that
/// mean; ties go to the lowest index (the impacts come sorted by index).
pub fn typical(e: &Ensemble) -> Option<(&ImpactAnalysis, f64)> {
    let counts: Vec<usize> = e.impacts.iter().map(|a| a.ejecta.len()).collect();
    closest_to_mean(&counts).map(|(i, mean)| (&e.impacts[i], mean))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_typical_impact_is_the_one_closest_to_the_mean_n_and_the_first_on_a_tie() {
        assert_eq!(closest_to_mean(&[52, 54, 69, 70, 83]), Some((2, 65.6)));
        // Mean 5: 3 and 7 are as close; the first wins.
        assert_eq!(closest_to_mean(&[3, 7]), Some((0, 5.0)));
        assert_eq!(closest_to_mean(&[0]), Some((0, 0.0)));
        assert_eq!(closest_to_mean(&[]), None);
    }
}
