//! `splash-tools compare RUN --baseline NAME`: speed against error within one run of a
//! job with `[[setting]]` tables. Every setting ran the same impacts (the same seeds),
//! so each setting's impacts pair with the baseline's by cell and index; per setting
//! and cell it gives the speed-up (median CPU seconds, from the checkpoints, and
//! median work in grain-steps, from the records) and the paired differences of e_R, n,
//! theta_E and the G1 energy share, each with the baseline's standard error and the
//! standard error of the paired difference (the delete-one jackknife of [`paired`]:
//! the observables are [`paired`]'s, the tools' one definition), and, for a setting run
//! on past its stop rule, the ejections after the reach rule found the impact spent:
//! those the rule misses.
//!
//! [`paired`]: crate::compare::paired

pub mod load;

use serde::Serialize;

use crate::compare::paired::{self, Row, OBSERVABLES};
use crate::BadInput;
pub use load::{SettingImpact, SettingsRun};

/// The observables of the table, by their names in [`OBSERVABLES`], with the column
/// heading and the decimals they are shown with.
const COLUMNS: [(&str, &str, usize); 4] = [
    ("e_R", "d e_R", 4),
    ("n (ejected grains per impact)", "d n", 1),
    ("theta_E (deg, pooled over ejecta)", "d theta_E (deg)", 2),
    ("G1 share of the translational energy", "d G1 share", 3),
];

/// Ejections a run-on setting's stop rule would have missed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Missed {
    /// Impacts of the setting that recorded the watch (all of a run-on setting's).
    pub impacts: usize,
    /// Of them, those the reach rule found spent before the cap (at the cap's last
    /// check every impact is: no grain can reach z_th in no time left).
    pub spent: usize,
    /// Their ejections, and those after the rule found the impact spent.
    pub ejections: usize,
    pub after_spent: usize,
}

/// One line of the table: one setting in one cell against the baseline.
#[derive(Clone, Debug, Serialize)]
pub struct Line {
    pub setting: String,
    /// The cell, `rp_v25_a90`.
    pub ensemble: String,
    pub angle_deg: f64,
    /// Impacts paired with the baseline's.
    pub pairs: usize,
    /// Median CPU seconds per impact of the setting, over the pairs timed in both.
    pub cpu_s_per_impact: Option<f64>,
    /// Median baseline CPU seconds over those pairs / the setting's.
    pub speedup_cpu: Option<f64>,
    /// The same ratio of median grain-steps, over every pair.
    pub speedup_work: Option<f64>,
    /// e_R, n, theta_E, G1 share: `a` the baseline, `b` the setting, `difference` b - a.
    pub observables: Vec<Row>,
    pub missed: Option<Missed>,
}

/// The comparison of a run's settings against one of them.
#[derive(Clone, Debug, Serialize)]
pub struct SettingsComparison {
    pub run: String,
    pub baseline: String,
    pub partial: Option<String>,
    pub lines: Vec<Line>,
}

/// Every setting of `run` (the baseline too: a check that it pairs with itself) in every
/// cell, against `baseline`. A baseline the run does not hold is bad input, naming the
/// settings it does; a pair of impacts whose seeds differ is bad input.
pub fn compare(run: &SettingsRun, baseline: &str) -> Result<SettingsComparison, BadInput> {
    if !run.settings.iter().any(|s| s == baseline) {
        return Err(BadInput(format!(
            "{}: --baseline {baseline:?} is not a setting of the run; its settings: {}",
            run.source,
            run.settings.join(", ")
        )));
    }
    let mut lines = Vec::new();
    for setting in &run.settings {
        for cell in &run.cells {
            let key = |s: &str| (cell.clone(), s.to_string());
            let (Some(base), Some(ours)) = (
                run.ensembles.get(&key(baseline)),
                run.ensembles.get(&key(setting)),
            ) else {
                continue;
            };
            let pairs = pairs_of(run, cell, setting, base, ours)?;
            if pairs.is_empty() {
                continue;
            }
            lines.push(line(setting, cell, &pairs, run.physics.mass_kg));
        }
    }
    Ok(SettingsComparison {
        run: run.source.clone(),
        baseline: baseline.to_string(),
        partial: run.partial.clone(),
        lines,
    })
}

/// (baseline, setting) impacts of the same index, which must share their seed.
fn pairs_of<'r>(
    run: &SettingsRun,
    cell: &str,
    setting: &str,
    base: &'r load::Ensemble,
    ours: &'r load::Ensemble,
) -> Result<Vec<(&'r SettingImpact, &'r SettingImpact)>, BadInput> {
    let mut pairs = Vec::new();
    for (index, b) in base {
        let Some(s) = ours.get(index) else { continue };
        if s.analysis.seed != b.analysis.seed {
            return Err(BadInput(format!(
                "{}: impact {index} of {cell} has seed {} under {setting} and {} under the \
                 baseline: the settings did not run the same impacts",
                run.source, s.analysis.seed, b.analysis.seed
            )));
        }
        pairs.push((b, s));
    }
    Ok(pairs)
}

fn median(xs: impl Iterator<Item = f64>) -> Option<f64> {
    crate::analyse::stats::median(&mut xs.collect::<Vec<_>>())
}

/// The line of `setting` in `cell` from its pairs (baseline, setting).
fn line(setting: &str, cell: &str, pairs: &[(&SettingImpact, &SettingImpact)], mass: f64) -> Line {
    let timed: Vec<_> = pairs
        .iter()
        .filter_map(|(b, s)| Some((b.cpu_seconds?, s.cpu_seconds?)))
        .collect();
    let cpu = median(timed.iter().map(|t| t.1));
    let cpu_base = median(timed.iter().map(|t| t.0));
    let work = median(pairs.iter().map(|p| p.1.grain_steps));
    let work_base = median(pairs.iter().map(|p| p.0.grain_steps));
    let analyses: Vec<_> = pairs
        .iter()
        .map(|(b, s)| (&b.analysis, &s.analysis))
        .collect();
    let observables = COLUMNS
        .iter()
        .map(|(name, ..)| {
            let (name, term) = *OBSERVABLES
                .iter()
                .find(|(n, _)| n == name)
                .expect("every column is an observable of `paired`");
            paired::row(name, term, &analyses, mass, mass)
        })
        .collect();
    Line {
        setting: setting.to_string(),
        ensemble: cell.to_string(),
        angle_deg: pairs[0].1.analysis.angle_deg,
        pairs: pairs.len(),
        cpu_s_per_impact: cpu,
        speedup_cpu: cpu_base.zip(cpu).map(|(b, s)| b / s),
        speedup_work: work_base.zip(work).map(|(b, s)| b / s),
        observables,
        missed: missed(pairs.iter().map(|p| p.1)),
    }
}

/// The ejections after the reach rule found the impact spent, over the impacts that
/// recorded the watch (`None` if none did: the setting did not run on).
fn missed<'a>(impacts: impl Iterator<Item = &'a SettingImpact>) -> Option<Missed> {
    let mut m = Missed {
        impacts: 0,
        spent: 0,
        ejections: 0,
        after_spent: 0,
    };
    for i in impacts {
        let Some(watch) = i.run_on else { continue };
        m.impacts += 1;
        m.ejections += i.analysis.ejecta.len();
        if let Some(t) = watch.spent_s {
            m.spent += usize::from(t < i.analysis.end_time_s);
            m.after_spent += i.analysis.ejecta.iter().filter(|e| e.time_s > t).count();
        }
    }
    (m.impacts > 0).then_some(m)
}

/// A difference with the baseline's standard error and the paired one:
/// `+0.0012 (0.0273; 0.0004)`, starred beyond two baseline standard errors, `?` while
/// the baseline's is undefined; `-` without pairs that define the observable.
fn cell_text(r: &Row, decimals: usize) -> String {
    let Some(d) = r.difference else {
        return "-".into();
    };
    let se = |e: Option<f64>| e.map_or("-".into(), |e| format!("{e:.decimals$}"));
    let base_se = r.a.and_then(|a| a.stderr);
    let mark = match base_se {
        None => " ?",
        Some(se) if d.value.abs() > 2.0 * se => " *",
        Some(_) => "",
    };
    format!(
        "{:+.decimals$} ({}; {}){mark}",
        d.value,
        se(base_se),
        se(d.stderr)
    )
}

fn opt(x: Option<f64>, decimals: usize) -> String {
    x.map_or("-".into(), |x| format!("{x:.decimals$}"))
}

/// The table as Markdown, with its legend.
pub fn markdown(c: &SettingsComparison) -> String {
    let b = &c.baseline;
    let mut s = format!("# Speed against error: `{}` against `{b}`\n\n", c.run);
    if let Some(p) = &c.partial {
        s += &format!("- The run is {p}.\n");
    }
    s += &format!(
        "- Impacts pair with `{b}`'s by cell and index (the same seed). Each difference is \
         setting - {b}, a ratio of sums over the pairs (e_R over the rebounds, theta_E \
         pooled over the ejecta, the G1 share of the summed translational energy), with \
         ({b}'s standard error; the paired difference's), delete-one jackknife; * marks \
         |difference| > 2 {b} standard errors, ? an undefined one.\n\
         - Speed-ups are ratios of medians: CPU seconds (the checkpoints', over the pairs \
         timed in both) and work (grain-steps, steps x mean grains integrated).\n\
         - Missed (run-on settings): ejections after the reach rule found the impact spent, \
         of all ejections (impacts it found spent before the cap / impacts).\n\n"
    );
    s += "| setting | ensemble | pairs | cpu s/impact | speed-up (cpu) | speed-up (work) |";
    for (_, head, _) in COLUMNS {
        s += &format!(" {head} |");
    }
    s += " missed |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for l in &c.lines {
        s += &format!(
            "| {} | {} | {} | {} | {} | {} |",
            l.setting,
            l.ensemble,
            l.pairs,
            opt(l.cpu_s_per_impact, 1),
            opt(l.speedup_cpu, 2),
            opt(l.speedup_work, 2)
        );
        for (r, (_, _, decimals)) in l.observables.iter().zip(COLUMNS) {
            s += &format!(" {} |", cell_text(r, decimals));
        }
        let missed = l.missed.map_or("-".into(), |m| {
            format!(
                "{} of {} ({}/{})",
                m.after_spent, m.ejections, m.spent, m.impacts
            )
        });
        s += &format!(" {missed} |\n");
    }
    s
}

/// The table as CSV, one line per setting and cell, every number in full.
pub fn csv(c: &SettingsComparison) -> String {
    let mut s =
        String::from("setting,ensemble,angle_deg,pairs,cpu_s_per_impact,speedup_cpu,speedup_work");
    for name in ["e_r", "n", "theta_e_deg", "g1_share"] {
        s += &format!(",d_{name},baseline_se_{name},paired_se_{name}");
    }
    s += ",missed_impacts,missed_spent,missed_ejections,missed_after_spent\n";
    let num = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
    for l in &c.lines {
        s += &format!(
            "{},{},{},{},{},{},{}",
            l.setting,
            l.ensemble,
            l.angle_deg,
            l.pairs,
            num(l.cpu_s_per_impact),
            num(l.speedup_cpu),
            num(l.speedup_work)
        );
        for r in &l.observables {
            let d = r.difference;
            s += &format!(
                ",{},{},{}",
                num(d.map(|d| d.value)),
                num(r.a.and_then(|a| a.stderr)),
                num(d.and_then(|d| d.stderr))
            );
        }
        let m = l.missed;
        let count =
            |f: fn(&Missed) -> usize| m.as_ref().map_or(String::new(), |m| f(m).to_string());
        s += &format!(
            ",{},{},{},{}\n",
            count(|m| m.impacts),
            count(|m| m.spent),
            count(|m| m.ejections),
            count(|m| m.after_spent)
        );
    }
    s
}
