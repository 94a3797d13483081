//! `splash-tools report RUN_DIR`: the run's set-up, the observables of every ensemble,
//! the fits, the paper's claims (`tools/claims.toml`) evaluated where the run matches
//! their set-up, and the figures.

mod against;
pub mod causes;
pub mod claims;
pub mod evaluate;
mod load;
mod markdown;
pub mod measure;
pub mod pictures;
pub mod related;
pub mod setup;
pub mod threshold;
pub mod verdict;

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

pub use against::summary;
pub use causes::{differences, Difference};
pub use claims::{Claims, ClaimsError};
pub use evaluate::{evaluate, ClaimResult};
pub use load::{load, BedHeights, ImpactKey, LoadOptions, Loaded, SecondSplash};
pub use markdown::{markdown, PaperSections};
pub use measure::View;
pub use setup::Setup;

use crate::analyse::observables::{self, Observables, Scales};
use crate::read::logs::Source;
use crate::{BadInput, ToolError};

/// The `--json` document.
pub fn json_doc(l: &Loaded, o: &Observables, p: &PaperSections, figures: &[PathBuf]) -> Value {
    json!({
        "setup": p.setup,
        "claims": p.claims,
        "differences": p.differences,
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
        "first_splash_only": l.second_splash.map(|s| json!({"ejecta_left_out": s.ejecta, "impacts": s.impacts})),
        "physics": o.physics,
        "scales": o.scales,
        "bootstrap": {"seed": observables::BOOTSTRAP_SEED, "replicates": observables::BOOTSTRAP_REPLICATES},
        "ensembles": o.ensembles,
        "beds": o.beds,
        "figures": figures,
        "distributions": crate::analyse::tails::report_json(&l.ensembles, o),
    })
}

/// The report's own reading and each re-read at another height, as views.
pub fn views<'a>(
    l: &'a Loaded,
    o: &'a Observables,
    others: &'a [(f64, Loaded, Observables)],
) -> Vec<View<'a>> {
    std::iter::once((l.threshold_height_m, l, o))
        .chain(others.iter().map(|(h, l, o)| (*h, l, o)))
        .map(|(h, l, o)| View {
            height_m: h,
            ensembles: &l.ensembles,
            stats: &o.ensembles,
            physics: l.physics,
            scales: o.scales,
        })
        .collect()
}

/// Options of `splash-tools report`.
#[derive(Clone, Debug, Default)]
pub struct ReportOptions {
    pub load: LoadOptions,
    pub out: Option<PathBuf>,
    pub json: bool,
    /// A claims file to evaluate instead of the carried `tools/claims.toml`.
    pub claims: Option<PathBuf>,
    /// Other runs that measure causes: run directories or their reports' report.json
    /// ([`related::Related`]).
    pub related: Vec<PathBuf>,
}

/// The claims file `opts` names, or the carried one.
fn claims_of(opts: &ReportOptions) -> Result<Claims, BadInput> {
    let Some(p) = &opts.claims else {
        return Ok(Claims::carried());
    };
    let text = std::fs::read_to_string(p)
        .map_err(|e| BadInput(format!("{}: cannot read the claims file: {e}", p.display())))?;
    Claims::parse(&text).map_err(|e| BadInput(format!("{}: {e}", p.display())))
}

/// Each related run: a run directory read at its logged threshold, or a report.json.
fn related_of(opts: &ReportOptions) -> Result<Vec<related::Related>, BadInput> {
    opts.related
        .iter()
        .map(|p| related::Related::read(p, opts.load.salvage))
        .collect()
}

/// What the report produced.
pub struct ReportOutput {
    pub stdout: String,
    pub files: Vec<PathBuf>,
    pub loaded: Loaded,
}

/// The file beside report.md that holds the one-screen summary of the claims.
pub const SUMMARY_FILE: &str = "summary.md";

/// Loads, analyses and compares; writes the figures, both documents and the summary
/// under `opts.out`.
pub fn report(source: &Source, opts: &ReportOptions) -> Result<ReportOutput, ToolError> {
    let (loaded, o) = observables_of(source, &opts.load).map_err(ToolError::Input)?;
    let others =
        threshold::reread(source, &opts.load, &loaded.physics).map_err(ToolError::Input)?;
    let thresholds = threshold::sensitivity(&o, loaded.threshold_height_m, &others);
    let views = views(&loaded, &o, &others);
    let setup = Setup::of(&loaded);
    let claims = claims_of(opts).map_err(ToolError::Input)?;
    let related = related_of(opts).map_err(ToolError::Input)?;
    let results = evaluate(&claims, &setup, &views);
    let diffs = differences(&results, &setup, &views[0], &claims.paper, &related);
    let sections = PaperSections {
        setup: &setup,
        claims: &results,
        differences: &diffs,
        view: &views[0],
    };
    let mut files = Vec::new();
    let mut drawn = Vec::new();
    if let Some(dir) = &opts.out {
        let label = loaded.partial_label();
        files = crate::draw::figures::write_all(&loaded.ensembles, &o, dir, label.as_deref())?;
        drawn = pictures::report_pictures(&loaded, dir)?;
    }
    let mut md = markdown(&loaded, &o, &sections, &files);
    md.push_str(&threshold::markdown(&thresholds));
    md.push_str(&pictures::markdown(&drawn));
    let mut doc = json_doc(&loaded, &o, &sections, &files);
    doc["thresholds"] = serde_json::to_value(&thresholds).expect("rows serialise");
    doc["pictures"] = serde_json::to_value(&drawn).expect("pictures serialise");
    doc["partial"] = serde_json::json!(loaded.partial_label().map(|_| serde_json::json!({
        "impacts": loaded.impacts(),
        "planned": loaded.planned(),
    })));
    files.extend(drawn.into_iter().flat_map(|p| p.files));
    let mut json_text = serde_json::to_string_pretty(&doc).expect("JSON serialises");
    json_text.push('\n');
    let summary_text = summary(&results, &loaded.source, loaded.partial_label().as_deref());
    if let Some(dir) = &opts.out {
        for (name, text) in [
            ("report.md", &md),
            ("report.json", &json_text),
            (SUMMARY_FILE, &summary_text),
        ] {
            let p = dir.join(name);
            splash_format::store::write_atomic(&p, text.as_bytes())
                .map_err(|e| ToolError::write(&p, e))?;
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
    p.join(splash_format::rundir::MANIFEST_FILE).exists()
}
