//! Speed against error: the same ensemble (same seeds) in the reference mode and in
//! each accelerated setting, with the difference of every observable from the
//! reference beside the reference's standard error.
//!
//! Resumable: every finished impact is appended (and fsynced) as one JSON line to
//! `DIR/results.jsonl`; a re-run skips what is there.

use crate::bed::Bed;
use crate::impact::{run_impact, summarize, Acceleration, ImpactOptions, ImpactSummary};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// One named setting.
#[derive(Clone, Debug)]
pub struct Setting {
    pub name: &'static str,
    pub acceleration: Acceleration,
}

/// The settings compared: the reference, the default, and each lever on its own.
pub fn settings() -> Vec<Setting> {
    let d = Acceleration::default_mode;
    vec![
        Setting {
            name: "reference",
            acceleration: Acceleration::reference(),
        },
        Setting {
            name: "default",
            acceleration: d(),
        },
        Setting {
            name: "no active set",
            acceleration: Acceleration {
                active_set: false,
                ..d()
            },
        },
        Setting {
            name: "sleep 1 cm/s",
            acceleration: Acceleration {
                sleep_speed: 0.01,
                ..d()
            },
        },
        Setting {
            name: "sleep 5 cm/s",
            acceleration: Acceleration {
                sleep_speed: 0.05,
                ..d()
            },
        },
        Setting {
            name: "fixed dt 5e-7",
            acceleration: Acceleration {
                adaptive_dt: false,
                ..d()
            },
        },
        Setting {
            name: "freeze beyond 8 cm",
            acceleration: Acceleration {
                freeze_radius: Some(0.08),
                ..d()
            },
        },
        Setting {
            name: "freeze beyond 12 cm",
            acceleration: Acceleration {
                freeze_radius: Some(0.12),
                ..d()
            },
        },
    ]
}

/// One finished impact of one setting.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    pub setting: String,
    pub angle_deg: f64,
    pub index: u32,
    pub e_r: Option<f64>,
    pub n_ejected: usize,
    pub theta_e_mean_deg: Option<f64>,
    pub g1_energy_share: f64,
    pub wall_seconds: f64,
}

fn row(setting: &str, angle: f64, index: u32, s: &ImpactSummary) -> Row {
    Row {
        setting: setting.into(),
        angle_deg: angle,
        index,
        e_r: s.e_r,
        n_ejected: s.n_ejected,
        theta_e_mean_deg: s.theta_e_mean_deg,
        g1_energy_share: s.group_energy_shares[0],
        wall_seconds: s.wall_seconds,
    }
}

/// Runs (or resumes) the comparison; returns every row.
pub fn run(
    bed: &Bed,
    dir: &Path,
    speed: f64,
    angles: &[f64],
    impacts: u32,
    max_time: f64,
    seed: u64,
) -> std::io::Result<Vec<Row>> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join("results.jsonl");
    let mut rows: Vec<Row> = match std::fs::read_to_string(&path) {
        // A torn last line (killed mid-write) is dropped and redone.
        Ok(text) => text
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(e),
    };
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)?;
    // Impact-major order: a run stopped early still holds every setting for its first
    // impacts, paired on the same seeds.
    for index in 0..impacts {
        for &angle in angles {
            for setting in settings() {
                let done = rows
                    .iter()
                    .any(|r| r.setting == setting.name && r.angle_deg == angle && r.index == index);
                if done {
                    continue;
                }
                // Same seeds in every setting: the same collision points.
                let mut opts = ImpactOptions::new(
                    speed,
                    angle,
                    seed ^ (u64::from(index) << 20) ^ angle.to_bits(),
                );
                opts.impact_index = index;
                opts.max_time = max_time;
                opts.acceleration = setting.acceleration.clone();
                let (record, _, cost) = run_impact(bed, &opts);
                let r = row(
                    setting.name,
                    angle,
                    index,
                    &summarize(&record, &cost, bed.params.mass),
                );
                eprintln!(
                    "speed-vs-error: {} theta {angle} #{index}: {:.1} s",
                    setting.name, r.wall_seconds
                );
                writeln!(
                    file,
                    "{}",
                    serde_json::to_string(&r).expect("row serialises")
                )?;
                file.sync_data()?;
                rows.push(r);
            }
        }
    }
    Ok(rows)
}

/// Mean and standard error of the present values.
fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        f64::NAN
    };
    (m, (var / n).sqrt())
}

/// One line of the table.
#[derive(Clone, Debug, Serialize)]
pub struct Line {
    pub setting: String,
    pub angle_deg: f64,
    pub impacts: usize,
    pub wall_s_per_impact: f64,
    pub speedup: f64,
    /// (difference from the reference's mean, the reference's standard error)
    pub e_r: (f64, f64),
    pub n: (f64, f64),
    pub theta_e_deg: (f64, f64),
    pub g1_share: (f64, f64),
}

pub fn table(rows: &[Row]) -> Vec<Line> {
    let mut by: BTreeMap<(u64, String), Vec<&Row>> = BTreeMap::new();
    for r in rows {
        by.entry((r.angle_deg.to_bits(), r.setting.clone()))
            .or_default()
            .push(r);
    }
    let mut out = Vec::new();
    for setting in settings() {
        for (&(angle_bits, ref name), rs) in &by {
            if name != setting.name {
                continue;
            }
            let reference = by.get(&(angle_bits, "reference".to_string()));
            let stat = |rs: &[&Row], f: &dyn Fn(&Row) -> Option<f64>| {
                mean_se(&rs.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
            };
            let cmp = |f: &dyn Fn(&Row) -> Option<f64>| {
                let (m, _) = stat(rs, f);
                match reference {
                    Some(refs) => {
                        let (mr, se) = stat(refs, f);
                        (m - mr, se)
                    }
                    None => (f64::NAN, f64::NAN),
                }
            };
            let wall = rs.iter().map(|r| r.wall_seconds).sum::<f64>() / rs.len() as f64;
            let wall_ref = reference
                .map(|r| r.iter().map(|x| x.wall_seconds).sum::<f64>() / r.len() as f64)
                .unwrap_or(f64::NAN);
            out.push(Line {
                setting: name.clone(),
                angle_deg: f64::from_bits(angle_bits),
                impacts: rs.len(),
                wall_s_per_impact: wall,
                speedup: wall_ref / wall,
                e_r: cmp(&|r| r.e_r),
                n: cmp(&|r| Some(r.n_ejected as f64)),
                theta_e_deg: cmp(&|r| r.theta_e_mean_deg),
                g1_share: cmp(&|r| Some(r.g1_energy_share)),
            });
        }
    }
    out
}

pub fn format(lines: &[Line]) -> String {
    let mut s = format!(
        "{:<20} {:>5} {:>4} {:>9} {:>7} {:>18} {:>16} {:>16} {:>16}\n",
        "setting",
        "theta",
        "n",
        "s/impact",
        "speedup",
        "d e_R (se)",
        "d n (se)",
        "d theta_E (se)",
        "d G1 share (se)"
    );
    for l in lines {
        let f = |(d, se): (f64, f64), p: usize| format!("{d:+.p$} ({se:.p$})");
        s += &format!(
            "{:<20} {:>5} {:>4} {:>9.2} {:>7.1} {:>18} {:>16} {:>16} {:>16}\n",
            l.setting,
            l.angle_deg,
            l.impacts,
            l.wall_s_per_impact,
            l.speedup,
            f(l.e_r, 3),
            f(l.n, 1),
            f(l.theta_e_deg, 1),
            f(l.g1_share, 3)
        );
    }
    s
}
