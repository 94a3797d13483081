//! `splash-tools replay FILE.mcap`: the impacts of one shard log, with their parameters,
//! rebound, ejected grains (with timing groups) and stop rule.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use serde_json::{json, Value};
use splash_format::log::LoggedImpact;
use splash_format::meta::JobMeta;
use splash_format::record::ImpactRecord;

use crate::analyse::impact::{analyze_logged, ImpactAnalysis};
use crate::read::job::{job_meta, Physics};
use crate::read::shard::{read_impacts, select};
use crate::BadInput;

/// What `replay` was asked for.
#[derive(Clone, Debug, Default)]
pub struct ReplayOptions {
    /// Only the impact with this index in its ensemble.
    pub impact: Option<u32>,
    pub json: bool,
    /// Read the complete impacts before damage instead of refusing the file.
    pub salvage: bool,
    /// Include the trajectory frames in the JSON dump.
    pub frames: bool,
}

/// What `replay` produced: the text for stdout, a warning for stderr, and how fast the
/// file was read.
#[derive(Clone, Debug)]
pub struct ReplayOutput {
    pub stdout: String,
    pub warning: Option<String>,
    pub impacts: usize,
    pub bytes: u64,
    pub read_seconds: f64,
}

/// Reads `path` and renders the listing or the JSON dump.
pub fn replay(path: &Path, opts: &ReplayOptions) -> Result<ReplayOutput, BadInput> {
    let bytes = std::fs::metadata(path)
        .map_err(|e| BadInput(format!("{}: {e}", path.display())))?
        .len();
    let started = Instant::now();
    let (impacts, warning) = read_impacts(path, opts.salvage)?;
    let analyses = analyze_all(path, &impacts)?;
    let read_seconds = started.elapsed().as_secs_f64();
    let selected = select(path, &impacts, opts.impact)?;
    let stdout = if opts.json {
        render_json(path, bytes, &impacts, &analyses, &selected, &warning, opts)
    } else {
        render_listing(path, bytes, &impacts, &analyses, &selected)
    };
    Ok(ReplayOutput {
        stdout,
        warning,
        impacts: impacts.len(),
        bytes,
        read_seconds,
    })
}

/// Analyses every impact with the grain parameters of the first one's job meta.
fn analyze_all(path: &Path, impacts: &[LoggedImpact]) -> Result<Vec<ImpactAnalysis>, BadInput> {
    let Some(first) = impacts.first() else {
        return Ok(Vec::new());
    };
    let p = Physics::of_log(path, &job_meta(path, first)?)?;
    Ok(impacts
        .iter()
        .map(|i| analyze_logged(&i.record, &i.frames, &p))
        .collect())
}

/// The JSON dump: the one selected impact, or the file with all its impacts.
fn render_json(
    path: &Path,
    bytes: u64,
    impacts: &[LoggedImpact],
    analyses: &[ImpactAnalysis],
    selected: &[usize],
    warning: &Option<String>,
    opts: &ReplayOptions,
) -> String {
    let docs: Vec<Value> = selected
        .iter()
        .map(|&i| impact_json(i, &impacts[i], &analyses[i], opts.frames))
        .collect();
    let doc = if opts.impact.is_some() {
        docs.into_iter().next().unwrap_or(Value::Null)
    } else {
        json!({
            "file": path,
            "bytes": bytes,
            "impacts": docs,
            "damage": warning,
            "job": impacts.first().map(|i| i.job_meta.clone()),
        })
    };
    let mut s = serde_json::to_string_pretty(&doc).expect("JSON serialises");
    s.push('\n');
    s
}

/// The text listing: a header line for the file, then each selected impact.
fn render_listing(
    path: &Path,
    bytes: u64,
    impacts: &[LoggedImpact],
    analyses: &[ImpactAnalysis],
    selected: &[usize],
) -> String {
    let mut s = String::new();
    let job = impacts
        .first()
        .and_then(|i| JobMeta::from_log(path, &i.job_meta).ok())
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "{}: {} impacts, {bytes} bytes; job {} ({}), splash {}",
        path.display(),
        impacts.len(),
        job.job.name.as_deref().unwrap_or("?"),
        job.fingerprint.as_deref().unwrap_or("?"),
        job.splash_version.as_deref().unwrap_or("?"),
    );
    for &i in selected {
        listing(&mut s, i, &impacts[i], &analyses[i]);
    }
    s
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

fn listing(s: &mut String, slot: usize, li: &LoggedImpact, a: &ImpactAnalysis) {
    setup_lines(s, slot, &li.record);
    rebound_line(s, &li.record, a);
    stop_line(s, li);
    ejecta_lines(s, a);
}

/// The impact's identity, launch geometry and first contact.
fn setup_lines(s: &mut String, slot: usize, r: &ImpactRecord) {
    let st = &r.setup;
    let _ = writeln!(
        s,
        "\nimpact {} (slot {slot}): bed {}, V_I {} m/s, theta_I {} deg, seed {}",
        st.impact_index, st.bed, st.speed, st.angle_deg, st.seed
    );
    let _ = writeln!(
        s,
        "  collision point ({:.3}, {:.3}) cm; z_b {:.3} cm, surface {:.3} cm, z_th {:.3} cm; first contact {}",
        st.collision_point[0] * 100.0,
        st.collision_point[1] * 100.0,
        st.z_b * 100.0,
        st.surface * 100.0,
        st.z_th * 100.0,
        r.impact_time
            .map_or_else(|| "never".into(), |t| format!("at {:.4} ms", t * 1e3))
    );
}

fn rebound_line(s: &mut String, r: &ImpactRecord, a: &ImpactAnalysis) {
    let Some(c) = r.rebound else {
        let _ = writeln!(s, "  rebound: none (trapped: never rose back through z_th)");
        return;
    };
    let _ = writeln!(
        s,
        "  rebound: grain {} at {:.4} ms, V_R = ({:.3}, {:.3}, {:.3}) m/s, e_R = {:.4}",
        c.grain,
        c.time * 1e3,
        c.velocity[0],
        c.velocity[1],
        c.velocity[2],
        a.e_r.unwrap_or(f64::NAN)
    );
}

/// How the impact ended, and what was logged of it.
fn stop_line(s: &mut String, li: &LoggedImpact) {
    let r = &li.record;
    let _ = writeln!(
        s,
        "  stop rule: {} at {:.3} ms after {} steps (mean {:.0} active grains); {} grains left the box; {} frames every {} ms",
        match r.stop_rule {
            splash_format::record::StopRule::Settled => "settled",
            splash_format::record::StopRule::TimeCap => "time cap",
        },
        r.end_time * 1e3,
        r.steps,
        r.mean_active_grains,
        r.grains_left,
        li.frames.len(),
        li.sample_interval * 1e3
    );
}

/// The ejection summary and a row per ejected grain.
fn ejecta_lines(s: &mut String, a: &ImpactAnalysis) {
    let g = &a.groups;
    let _ = writeln!(
        s,
        "  ejected {}: G1 {}, G2 {}, G3 {}; mean theta_E {} deg; E_E paper {:.3e} J, exact {:.3e} J; E_R^alpha (paper) {} / {} / {}",
        a.ejecta.len(),
        g[0].count,
        g[1].count,
        g[2].count,
        opt(a.theta_e_mean_deg, 1),
        a.energy_paper_j,
        a.energy_exact_j,
        opt(g[0].energy_share, 3),
        opt(g[1].energy_share, 3),
        opt(g[2].energy_share, 3),
    );
    if a.ejecta.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "    {:>7} {:>10} {:>8} {:>8} {:>8} {:>9} {:>5}",
        "grain", "t (ms)", "V_x", "V_y", "V_z (m/s)", "th_E(deg)", "group"
    );
    for e in &a.ejecta {
        let _ = writeln!(
            s,
            "    {:>7} {:>10.4} {:>8.3} {:>8.3} {:>8.3} {:>9.1} {:>5}",
            e.grain,
            e.time_s * 1e3,
            e.velocity_m_s[0],
            e.velocity_m_s[1],
            e.velocity_m_s[2],
            e.theta_e_deg,
            format!("G{}", e.group)
        );
    }
}

fn impact_json(slot: usize, li: &LoggedImpact, a: &ImpactAnalysis, frames: bool) -> Value {
    let mut v = json!({
        "slot": slot,
        "setup": li.record.setup,
        "analysis": a,
        "mean_active_grains": li.record.mean_active_grains,
        "sample_interval_s": li.sample_interval,
        "frames": li.frames.len(),
    });
    // Only an impact run on past its stop rule has it (the others print as before).
    if let Some(w) = li.record.run_on {
        v["run_on"] = json!(w);
    }
    if frames {
        v["trajectories"] = serde_json::to_value(&li.frames).expect("frames serialise");
    }
    v
}
