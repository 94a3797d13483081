//! The report's picture of each ensemble's typical impact ([`crate::draw::picture::typical`]), drawn
//! at the report's own threshold reading, and their Markdown section.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use splash_format::record::ImpactRecord;

use super::Loaded;
use crate::analyse::impact::ImpactAnalysis;
use crate::analyse::observables::Ensemble;
use crate::analyse::rethreshold::rethreshold;
use crate::draw::figures::one_splash;
use crate::draw::picture::{title, typical};
use crate::draw::plot;
use crate::read::job::{container, job_meta};
use crate::read::shard::read_one_impact;
use crate::{BadInput, ToolError};

/// One picture of the report: which impact, why, and the files.
#[derive(Clone, Debug, Serialize)]
pub struct ReportPicture {
    pub ensemble: String,
    pub impact_index: u32,
    pub n: usize,
    pub n_mean: f64,
    pub impacts: usize,
    /// The log it was drawn from.
    pub log: PathBuf,
    pub files: Vec<PathBuf>,
    pub caption: String,
}

fn caption(e: &Ensemble, a: &ImpactAnalysis, n_mean: f64) -> String {
    format!(
        "{}: impact {} of {} (n = {}). Its ejected number is the closest to the ensemble's mean n = {n_mean:.2}, so it shows how a splash of this setting usually goes rather than its largest or emptiest one. Left: seen from the side; middle: from above; right: height over time with the first contact, the group boundaries (thirds of the period to the last ejection) and the last ejection marked. Ejected grains are coloured by timing group (circles: their crossing of z_th), the incident grain is black; the box's walls and floor are blue-grey where they fall in a view.",
        e.id(),
        a.impact_index,
        e.impacts.len(),
        a.ejecta.len()
    )
}

/// The record to draw: the logged one, or with ejection recomputed at the report's
/// threshold height when the report re-thresholds, and its first splash alone when the
/// report reads first splashes only.
fn record_at(loaded: &Loaded, li: &splash_format::log::LoggedImpact) -> ImpactRecord {
    let p = &loaded.physics;
    let record = if loaded.rethresholded {
        rethreshold(
            &li.record,
            &li.frames,
            loaded.threshold_height_m,
            p.gravity_m_s2,
        )
        .record
    } else {
        li.record.clone()
    };
    match loaded.second_splash {
        Some(_) => crate::analyse::landing::first_splash(&record, &li.frames, p).0,
        None => record,
    }
}

/// Draws each ensemble's typical impact as `dir/splash_<ensemble>.png` and `.svg`,
/// reading its trajectories back from the log it came from.
pub fn report_pictures(loaded: &Loaded, dir: &Path) -> Result<Vec<ReportPicture>, ToolError> {
    let mut out = Vec::new();
    for e in &loaded.ensembles {
        let Some((a, n_mean)) = typical(e) else {
            continue;
        };
        let log = loaded.file_of(a).ok_or_else(|| {
            BadInput(format!(
                "{}: impact {} has no log file",
                e.id(),
                a.impact_index
            ))
        })?;
        // The impact was read whole once already; salvage also reads a `.partial` log.
        let (li, _) = read_one_impact(log, a.impact_index, true)?;
        let record = record_at(loaded, &li);
        let name = format!("splash_{}", e.id());
        let container = container(&job_meta(log, &li)?.job, &record.setup.bed);
        let f = one_splash::figure(
            &record,
            &li.frames,
            &loaded.physics,
            container,
            &name,
            &title(a),
        );
        let files = plot::write(&f, dir)?;
        out.push(ReportPicture {
            ensemble: e.id(),
            impact_index: a.impact_index,
            n: a.ejecta.len(),
            n_mean,
            impacts: e.impacts.len(),
            log: log.to_path_buf(),
            files,
            caption: caption(e, a, n_mean),
        });
    }
    Ok(out)
}

/// The report's Markdown section of the pictures.
pub fn markdown(pictures: &[ReportPicture]) -> String {
    let mut s = String::new();
    if pictures.is_empty() {
        return s;
    }
    let _ = writeln!(s, "\n## One splash per ensemble\n");
    for p in pictures {
        let Some(png) = p
            .files
            .iter()
            .find(|f| f.extension().is_some_and(|e| e == "png"))
        else {
            continue;
        };
        let name = png
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let _ = writeln!(s, "![{name}]({name})\n\n{}\n", p.caption);
    }
    s
}
