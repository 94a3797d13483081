//! Speed against error: the same ensemble (same seeds) in the reference mode and in
//! each accelerated setting, with the difference of every observable from the
//! reference beside the reference's standard error.
//!
//! Resumable: every finished impact is appended (and fsynced) as one JSON line to
//! `DIR/results.jsonl`; a re-run skips what is there.

use super::median;
use crate::bed::Bed;
use crate::clock::process_cpu_seconds;
use crate::impact::record::{ImpactRecord, StopRule};
use crate::impact::{summarize, ImpactOptions, ImpactRun, ImpactSummary, ReachWatch, Shortcuts};
use crate::impact::{ReachEnergy, StopRuleKind};
use crate::model::contact::Arithmetic;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One named setting.
#[derive(Clone, Debug)]
pub struct Setting {
    pub name: &'static str,
    pub shortcuts: Shortcuts,
    /// Run on to the cap past the stop rule (counting what it misses).
    pub run_on: bool,
}

/// A setting that stops by its rule.
fn setting(name: &'static str, shortcuts: Shortcuts) -> Setting {
    Setting {
        name,
        shortcuts,
        run_on: false,
    }
}

/// The settings compared: the reference, the default (and the default run on past its
/// stop, to count the ejections it misses), and each lever on its own. The levers are
/// measured around the previous default (half-skin rebuilds, the default's settings
/// with [`Shortcuts::clearance_budgets`] off), those of the active set and the step
/// around the kinetic-energy stop (that default's step with a 2 cm/s sleep and
/// [`StopRuleKind::KineticEnergy`]), which runs to the cap: their differences are of
/// the whole 0.2 s.
pub fn settings() -> Vec<Setting> {
    let half_skin = || Shortcuts {
        clearance_budgets: false,
        ..Shortcuts::default_mode()
    };
    let richest = || Shortcuts {
        reach_energy: ReachEnergy::Richest,
        ..Shortcuts::default_mode()
    };
    let ke = || Shortcuts {
        stop_rule: StopRuleKind::KineticEnergy,
        sleep_speed: 0.02,
        ..half_skin()
    };
    vec![
        setting("reference", Shortcuts::reference()),
        setting("default", Shortcuts::default_mode()),
        Setting {
            run_on: true,
            ..setting("default run on", Shortcuts::default_mode())
        },
        // The default with grain-grain contacts in f32 (`model::contact::Mixed`).
        setting(
            "mixed contacts",
            Shortcuts {
                contact_arithmetic: Arithmetic::Mixed,
                ..Shortcuts::default_mode()
            },
        ),
        // The default of c382dda to d2377eb: every grain rebuilds the lists after half
        // the skin, a grain in flight far from the bed too.
        setting("half-skin rebuilds", half_skin()),
        Setting {
            run_on: true,
            ..setting("half-skin rebuilds run on", half_skin())
        },
        // The reach rule at the kinetic-energy stop's sleep speed: what the default's
        // coarser sleep buys on top of the rule.
        setting(
            "reach at sleep 2 cm/s",
            Shortcuts {
                sleep_speed: 0.02,
                ..half_skin()
            },
        ),
        // Twice the default's sleep speed: half the work on the paper's 32k beds, where
        // the impact's wave wakes a third of the bed at 5 cm/s, but n +8.2 (0.7) at 90
        // deg on the 9.4k ensemble, outside two reference standard errors: a sleeping
        // grain is a fixed obstacle, and more of them reflect more of the wave upward.
        setting(
            "reach at sleep 10 cm/s",
            Shortcuts {
                sleep_speed: 0.1,
                ..half_skin()
            },
        ),
        // The reach rule on the energy one collision can hand a grain (its own and its
        // richest neighbour's) instead of its whole neighbourhood's: the bed in contact
        // is found quiet, and sleeps, earlier. A fifth to a quarter less work on the
        // 9.4k ensemble and no missed ejection, but the G1 share +0.025 at 90 deg,
        // outside two reference standard errors: the sleeping bed, a fixed obstacle,
        // brings later ejections.
        setting("reach on the richest neighbour", richest()),
        Setting {
            run_on: true,
            ..setting("reach on the richest neighbour run on", richest())
        },
        setting("kinetic-energy stop", ke()),
        setting(
            "no active set",
            Shortcuts {
                active_set: false,
                ..ke()
            },
        ),
        setting(
            "sleep 1 cm/s",
            Shortcuts {
                sleep_speed: 0.01,
                ..ke()
            },
        ),
        setting(
            "sleep 5 cm/s",
            Shortcuts {
                sleep_speed: 0.05,
                ..ke()
            },
        ),
        // A fixed step is the reference's (impact::ImpactRun's params: t_c/100 of a
        // 40 m/s contact, 2.44e-7 s for the paper's grains), with the active set and the
        // early stop kept: the adaptive step's share of a difference, alone.
        setting(
            "fixed reference dt",
            Shortcuts {
                adaptive_dt: false,
                ..ke()
            },
        ),
        // The adaptive step's resolution both ways from the default's 40: finer to see
        // whether a difference shrinks with the step, coarser as a speed lever (the
        // scheme's restitution error is below 3e-4 at 30 steps per contact).
        setting(
            "100 steps per contact",
            Shortcuts {
                steps_per_contact: 100.0,
                ..ke()
            },
        ),
        setting(
            "35 steps per contact",
            Shortcuts {
                steps_per_contact: 35.0,
                ..ke()
            },
        ),
        // Finer than the default by a quarter: whether the paired differences to the
        // default stay within noise.
        setting(
            "50 steps per contact",
            Shortcuts {
                steps_per_contact: 50.0,
                ..ke()
            },
        ),
    ]
}

/// Names of the settings, for the CLI's `--settings` check.
pub fn setting_names() -> Vec<&'static str> {
    settings().iter().map(|s| s.name).collect()
}

/// One finished impact of one setting.
///
/// Rows of older files lack the cost fields after `wall_seconds` (serde reads a missing
/// `Option` as `None`): their observables still count, their cost does not.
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
    /// CPU seconds of the whole process during this impact (all threads): the cost a
    /// cluster bills, and far less disturbed than wall time by other work on the node.
    pub cpu_seconds: Option<f64>,
    /// Worker threads the impact ran on.
    pub threads: Option<usize>,
    pub steps: Option<u64>,
    pub mean_active_grains: Option<f64>,
    /// Neighbour-list builds (the skin, a departure; wakes and sleeps patch the lists).
    pub list_builds: Option<u64>,
    /// Simulated time at the end (s).
    pub simulated_time: Option<f64>,
    pub stop_rule: Option<StopRule>,
    /// Time of the last ejection (s since launch): how close it came to the cap.
    pub last_ejection_s: Option<f64>,
    /// When the reach rule (watched in every setting) first found that no grain could
    /// still reach z_th (s); `None` if it never did, or in rows made before the watch.
    pub reach_spent_s: Option<f64>,
    /// When it first found that no grain in contact could (s).
    pub reach_bed_quiet_s: Option<f64>,
    /// Ejections after `reach_spent_s`: what the reach rule would have missed in this
    /// setting's run (0 where it ran on to the cap without being spent).
    pub ejections_after_spent: Option<usize>,
}

impl Row {
    /// Grains integrated over the impact (steps x mean active grains): the work done,
    /// independent of the machine and its load.
    pub fn grain_steps(&self) -> Option<f64> {
        Some(self.steps? as f64 * self.mean_active_grains?)
    }
}

fn row(
    setting: &str,
    angle: f64,
    index: u32,
    record: &ImpactRecord,
    s: &ImpactSummary,
    cpu_seconds: Option<f64>,
    threads: usize,
    watch: ReachWatch,
) -> Row {
    let after = |t: f64| record.ejections.iter().filter(|e| e.time > t).count();
    Row {
        setting: setting.into(),
        angle_deg: angle,
        index,
        e_r: s.e_r,
        n_ejected: s.n_ejected,
        theta_e_mean_deg: s.theta_e_mean_deg,
        g1_energy_share: s.group_energy_shares[0],
        wall_seconds: s.wall_seconds,
        cpu_seconds,
        threads: Some(threads),
        steps: Some(s.steps),
        mean_active_grains: Some(s.mean_active_grains),
        list_builds: Some(s.list_builds),
        simulated_time: Some(s.simulated_time),
        stop_rule: Some(s.stop_rule),
        last_ejection_s: record.ejections.iter().map(|e| e.time).reduce(f64::max),
        reach_spent_s: watch.spent_s,
        reach_bed_quiet_s: watch.bed_quiet_s,
        ejections_after_spent: Some(watch.spent_s.map_or(0, after)),
    }
}

/// What one invocation runs: which settings and angles, how many impacts.
#[derive(Clone, Debug)]
pub struct Plan<'a> {
    pub speed: f64,
    pub angles: &'a [f64],
    /// Impacts `first_impact..impacts` of each angle.
    pub first_impact: u32,
    pub impacts: u32,
    pub max_time: f64,
    pub seed: u64,
    /// Setting names to run (all when empty).
    pub only: &'a [String],
}

/// What every row of a results folder shares, pinned in `DIR/ensemble.json` by the first
/// run: a row is found again by (setting, angle, index) alone, so a run of another bed,
/// speed, cap or seed into the same folder would skip impacts it never ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ensemble {
    /// CRC-32 of the bed file's bytes.
    pub bed_crc32: u32,
    pub speed_m_s: f64,
    pub max_time_s: f64,
    pub seed: u64,
    /// What each setting's name meant when its rows were run (an older folder has none:
    /// its rows are taken to be of this splash's settings). A row is
    /// found by its setting's name, so a splash whose `default` (or any setting) means
    /// something else would otherwise add rows of another model under the same name.
    #[serde(default)]
    pub settings: BTreeMap<String, Shortcuts>,
}

impl Ensemble {
    /// The ensemble with every setting of this splash.
    pub fn with_these_settings(
        bed_crc32: u32,
        speed_m_s: f64,
        max_time_s: f64,
        seed: u64,
    ) -> Ensemble {
        Ensemble {
            bed_crc32,
            speed_m_s,
            max_time_s,
            seed,
            settings: settings()
                .into_iter()
                .map(|s| (s.name.to_string(), s.shortcuts))
                .collect(),
        }
    }
}

/// Why a results folder refused a run (or could not be pinned). Every message names the
/// file; a refused run touches nothing.
#[derive(Debug, thiserror::Error)]
pub enum PinError {
    #[error("{}: unreadable: {source}", path.display())]
    Unreadable {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error(
        "{}: this folder holds the ensemble with {field} = {was}, this run asks for {now}; \
         use another --dir (nothing was changed)",
        path.display()
    )]
    OtherEnsemble {
        path: PathBuf,
        field: &'static str,
        was: f64,
        now: f64,
    },
    #[error(
        "{}: the rows of setting '{name}' in this folder ran with {was}, this splash's \
         '{name}' is {now}; use another --dir, or move those rows to another setting's name \
         (nothing was changed)",
        path.display()
    )]
    SettingChanged {
        path: PathBuf,
        name: String,
        was: String,
        now: String,
    },
    /// Reading or writing the folder failed: not the user's input.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl PinError {
    /// Whether the run was refused for its input (another ensemble, a changed setting, an
    /// unreadable pin) rather than failing to read or write the folder.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, PinError::Io { .. })
    }
}

fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> PinError + '_ {
    move |source| PinError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Writes `DIR/ensemble.json` if the folder has none (a folder of older rows is taken to
/// be of this ensemble, and said so on stderr), or refuses a run whose ensemble differs,
/// naming the file and the field, or whose setting of a name the folder has rows of
/// means something else; a refused run touches nothing. Settings it had not pinned yet
/// are added.
pub fn pin_ensemble(dir: &Path, ensemble: &Ensemble) -> Result<(), PinError> {
    let path = dir.join("ensemble.json");
    match std::fs::read_to_string(&path) {
        Ok(text) => {
            let pinned: Ensemble =
                serde_json::from_str(&text).map_err(|source| PinError::Unreadable {
                    path: path.clone(),
                    source,
                })?;
            check_pinned(dir, &path, &pinned, ensemble)?;
            let mut merged = pinned.clone();
            for (name, now) in &ensemble.settings {
                merged.settings.insert(name.clone(), now.clone());
            }
            if merged != pinned {
                write_pin(dir, &merged)?;
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            std::fs::create_dir_all(dir).map_err(io_at(dir))?;
            if dir.join("results.jsonl").exists() {
                eprintln!(
                    "speed-vs-error: {} has rows but no ensemble.json; taking them to be of this \
                     bed, speed, cap and seed, and of this splash's settings",
                    dir.display()
                );
            }
            write_pin(dir, ensemble)
        }
        Err(e) => Err(io_at(&path)(e)),
    }
}

/// Refuses `ensemble` where the pinned one differs in a field, or in the meaning of a
/// setting the folder has rows of (they would be paired with rows of another model).
fn check_pinned(
    dir: &Path,
    path: &Path,
    pinned: &Ensemble,
    ensemble: &Ensemble,
) -> Result<(), PinError> {
    let fields = [
        (
            "bed_crc32",
            pinned.bed_crc32 as f64,
            ensemble.bed_crc32 as f64,
        ),
        ("speed_m_s", pinned.speed_m_s, ensemble.speed_m_s),
        ("max_time_s", pinned.max_time_s, ensemble.max_time_s),
        ("seed", pinned.seed as f64, ensemble.seed as f64),
    ];
    for (field, was, now) in fields {
        if was != now {
            return Err(PinError::OtherEnsemble {
                path: path.to_owned(),
                field,
                was,
                now,
            });
        }
    }
    let rows = read_rows(dir).map_err(io_at(dir))?;
    for (name, now) in &ensemble.settings {
        let Some(was) = pinned.settings.get(name) else {
            continue;
        };
        if was != now && rows.iter().any(|r| &r.setting == name) {
            return Err(PinError::SettingChanged {
                path: path.to_owned(),
                name: name.clone(),
                was: serde_json::to_string(was).expect("settings serialise"),
                now: serde_json::to_string(now).expect("settings serialise"),
            });
        }
    }
    Ok(())
}

fn write_pin(dir: &Path, ensemble: &Ensemble) -> Result<(), PinError> {
    let path = dir.join("ensemble.json");
    let text = serde_json::to_string_pretty(ensemble).expect("ensemble serializes");
    crate::store::write_atomic(&path, (text + "\n").as_bytes()).map_err(io_at(&path))
}

/// Reads the rows already in `DIR/results.jsonl`. A torn line (a kill mid-write, or
/// two processes' lines run together after one was killed) is dropped, with a warning
/// naming it, and its impact is redone.
pub fn read_rows(dir: &Path) -> std::io::Result<Vec<Row>> {
    rows_in(dir, true)
}

/// The rows of `DIR/results.jsonl`; `warn`: say which lines are unreadable.
fn rows_in(dir: &Path, warn: bool) -> std::io::Result<Vec<Row>> {
    let path = dir.join("results.jsonl");
    match std::fs::read_to_string(&path) {
        Ok(text) => Ok(text
            .lines()
            .enumerate()
            .filter_map(|(i, l)| match serde_json::from_str(l) {
                Ok(row) => Some(row),
                Err(e) => {
                    if warn {
                        eprintln!(
                            "speed-vs-error: {} line {}: unreadable ({e}); its impact is redone",
                            path.display(),
                            i + 1
                        );
                    }
                    None
                }
            })
            .collect()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(e),
    }
}

/// Runs (or resumes) the comparison on the current rayon pool; returns every row in
/// the file (including those other processes appended before this one started).
///
/// Several processes may share one folder if they run disjoint angles or settings:
/// each row is appended by a single `write` on an `O_APPEND` file, so lines do not
/// interleave. Two may also run the same setting and angle from both ends (one with
/// `first_impact`): each re-reads the rows before an impact and skips one the other
/// finished. Where they meet, the one that arrives runs the impact the other has in
/// flight, and the two may then keep step to the end; the table counts each impact
/// once, so this costs time, not correctness.
pub fn run(bed: &Bed, dir: &Path, plan: &Plan) -> std::io::Result<Vec<Row>> {
    std::fs::create_dir_all(dir)?;
    let mut rows = read_rows(dir)?;
    let path = dir.join("results.jsonl");
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)?;
    // End a torn last line, so the next row does not run into it and get lost.
    if std::fs::read(&path)?.last().is_some_and(|&b| b != b'\n') {
        file.write_all(b"\n")?;
    }
    let threads = rayon::current_num_threads();
    // Impact-major order: a run stopped early still holds every setting for its first
    // impacts, paired on the same seeds.
    for index in plan.first_impact..plan.impacts {
        for &angle in plan.angles {
            for setting in settings() {
                if !plan.only.is_empty() && !plan.only.iter().any(|n| n == setting.name) {
                    continue;
                }
                let done = |rows: &[Row]| {
                    rows.iter().any(|r| {
                        r.setting == setting.name && r.angle_deg == angle && r.index == index
                    })
                };
                if done(&rows) {
                    continue;
                }
                // Another process sharing the folder (the other end of the same setting
                // and angle, started with --first-impact) may have run it meanwhile.
                rows = rows_in(dir, false)?;
                if done(&rows) {
                    continue;
                }
                // Same seeds in every setting: the same collision points.
                let mut opts = ImpactOptions::new(
                    plan.speed,
                    angle,
                    plan.seed ^ (u64::from(index) << 20) ^ angle.to_bits(),
                );
                opts.impact_index = index;
                opts.max_time = plan.max_time;
                opts.shortcuts = setting.shortcuts.clone();
                let cpu_start = process_cpu_seconds();
                let (record, watch, cost) = run_watched(bed, &opts, setting.run_on);
                let cpu = cpu_start.and_then(|a| Some(process_cpu_seconds()? - a));
                let summary = summarize(&record, &cost, bed.params.mass);
                let r = row(
                    setting.name,
                    angle,
                    index,
                    &record,
                    &summary,
                    cpu,
                    threads,
                    watch,
                );
                eprintln!(
                    "speed-vs-error: {} theta {angle} #{index}: {:.1} s wall, {:.1} s cpu",
                    setting.name,
                    r.wall_seconds,
                    r.cpu_seconds.unwrap_or(f64::NAN)
                );
                let mut line = serde_json::to_string(&r).expect("row serialises");
                line.push('\n');
                file.write_all(line.as_bytes())?;
                file.sync_data()?;
                rows.push(r);
            }
        }
    }
    read_rows(dir)
}

/// Runs one impact with the reach rule watched (and on to the cap, if `run_on`).
fn run_watched(
    bed: &Bed,
    opts: &ImpactOptions,
    run_on: bool,
) -> (ImpactRecord, ReachWatch, crate::impact::record::ImpactCost) {
    let mut run = ImpactRun::new(bed, opts);
    match run_on {
        true => run.run_on(),
        false => run.watch_reach(),
    }
    let rule = run.run_to_end();
    let watch = run.reach_watch().unwrap_or_default();
    let (record, _, cost) = run.finish(rule);
    (record, watch, cost)
}

/// Mean and standard error of the mean (NaN where undefined).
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

/// One observable of one setting against the reference, over the impacts both ran
/// (and where both define it: e_R needs a rebound, theta_E an ejection).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Difference {
    /// Pairs compared.
    pub pairs: usize,
    /// Mean of (setting - reference) over the pairs.
    pub mean: f64,
    /// The reference's standard error over the same impacts: the issue's yardstick.
    pub reference_se: f64,
    /// Standard error of the paired differences: how well the bias itself is known
    /// (same seeds, so far smaller than `reference_se` when the setting is close).
    pub paired_se: f64,
}

impl Difference {
    /// |mean| within two of the reference's standard errors (false while undefined).
    pub fn within_two_se(&self) -> bool {
        self.mean.abs() <= 2.0 * self.reference_se
    }
}

/// One line of the table.
#[derive(Clone, Debug, Serialize)]
pub struct Line {
    pub setting: String,
    pub angle_deg: f64,
    /// Impacts of this setting that the reference also ran.
    pub impacts: usize,
    /// Median CPU seconds per impact over the paired impacts with a CPU time (NaN if none).
    pub cpu_s_per_impact: f64,
    /// Median wall seconds per impact over the same impacts.
    pub wall_s_per_impact: f64,
    /// Median reference CPU seconds over these impacts / this setting's.
    pub speedup_cpu: f64,
    /// The same ratio of grain-steps (steps x mean active grains): the algorithmic
    /// saving, free of machine noise.
    pub speedup_work: f64,
    pub e_r: Difference,
    pub n: Difference,
    pub theta_e_deg: Difference,
    pub g1_share: Difference,
    /// Ejections of the paired impacts, and how many of them came after the reach
    /// rule found no grain could still reach z_th, over the impacts whose rows say
    /// (`None` if none do).
    pub missed: Option<Missed>,
}

/// Ejections the reach rule would have missed, over the impacts that watched it.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Missed {
    pub impacts: usize,
    pub ejections: usize,
    pub after_spent: usize,
}

impl Missed {
    /// Of the setting's rows among `rows`, those that watched the reach rule.
    fn of(rows: &[&Row]) -> Option<Missed> {
        let watched: Vec<(usize, usize)> = rows
            .iter()
            .filter_map(|r| Some((r.n_ejected, r.ejections_after_spent?)))
            .collect();
        (!watched.is_empty()).then(|| Missed {
            impacts: watched.len(),
            ejections: watched.iter().map(|w| w.0).sum(),
            after_spent: watched.iter().map(|w| w.1).sum(),
        })
    }
}

fn difference(pairs: &[(&Row, &Row)], f: &dyn Fn(&Row) -> Option<f64>) -> Difference {
    let both: Vec<(f64, f64)> = pairs
        .iter()
        .filter_map(|(s, r)| Some((f(s)?, f(r)?)))
        .collect();
    let refs: Vec<f64> = both.iter().map(|b| b.1).collect();
    let diffs: Vec<f64> = both.iter().map(|b| b.0 - b.1).collect();
    let (mean, paired_se) = mean_se(&diffs);
    Difference {
        pairs: both.len(),
        mean,
        reference_se: mean_se(&refs).1,
        paired_se,
    }
}

/// The table: one line per (setting, angle) that has impacts paired with the reference.
pub fn table(rows: &[Row]) -> Vec<Line> {
    table_against(rows, "reference")
}

/// The same table against another setting (`--baseline`): on the paper's bed, where the
/// reference costs 40 core-minutes an impact, the truncations are paired with the default.
/// In the lines, "reference" then means the baseline.
pub fn table_against(rows: &[Row], baseline: &str) -> Vec<Line> {
    let reference = |angle: f64, index: u32| {
        rows.iter()
            .find(|r| r.setting == baseline && r.angle_deg == angle && r.index == index)
    };
    let mut angles: Vec<f64> = rows.iter().map(|r| r.angle_deg).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup();
    let mut out = Vec::new();
    for setting in settings() {
        for &angle in &angles {
            // Each impact once: two processes sharing a folder can both run the impact
            // the other has in flight when they meet (the rows are bit-identical but for
            // their times), and a duplicate would count twice in every mean and error.
            let mut seen = std::collections::BTreeSet::new();
            let pairs: Vec<(&Row, &Row)> = rows
                .iter()
                .filter(|r| r.setting == setting.name && r.angle_deg == angle)
                .filter(|r| seen.insert(r.index))
                .filter_map(|r| Some((r, reference(angle, r.index)?)))
                .collect();
            if pairs.is_empty() {
                continue;
            }
            let timed: Vec<(&Row, &Row)> = pairs
                .iter()
                .copied()
                .filter(|(s, r)| s.cpu_seconds.is_some() && r.cpu_seconds.is_some())
                .collect();
            let med = |f: &dyn Fn(&Row) -> Option<f64>, which: usize| {
                median(
                    &mut timed
                        .iter()
                        .filter_map(|p| f(if which == 0 { p.0 } else { p.1 }))
                        .collect::<Vec<_>>(),
                )
            };
            let cpu = med(&|r| r.cpu_seconds, 0);
            out.push(Line {
                setting: setting.name.into(),
                angle_deg: angle,
                impacts: pairs.len(),
                cpu_s_per_impact: cpu,
                wall_s_per_impact: med(&|r| Some(r.wall_seconds), 0),
                speedup_cpu: med(&|r| r.cpu_seconds, 1) / cpu,
                speedup_work: med(&|r| r.grain_steps(), 1) / med(&|r| r.grain_steps(), 0),
                e_r: difference(&pairs, &|r| r.e_r),
                n: difference(&pairs, &|r| Some(r.n_ejected as f64)),
                theta_e_deg: difference(&pairs, &|r| r.theta_e_mean_deg),
                g1_share: difference(&pairs, &|r| Some(r.g1_energy_share)),
                missed: Missed::of(&pairs.iter().map(|p| p.0).collect::<Vec<_>>()),
            });
        }
    }
    out
}

/// The table as text (Markdown, so it pastes into the README as it is).
pub fn format(lines: &[Line]) -> String {
    format_against(lines, "reference")
}

/// [`format()`] for a table made by [`table_against`] against `baseline`.
pub fn format_against(lines: &[Line], baseline: &str) -> String {
    let mut s = String::from(
        "| setting | theta_I | impacts | cpu s/impact | wall s/impact | speed-up (cpu) | speed-up (work) | d e_R | d n | d theta_E (deg) | d G1 share | missed |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for l in lines {
        // difference (reference se; paired se), starred when outside two reference se,
        // "?" while the reference's se is undefined (fewer than two pairs).
        let f = |d: &Difference, p: usize| {
            let star = if d.reference_se.is_nan() {
                " ?"
            } else if d.within_two_se() {
                ""
            } else {
                " *"
            };
            format!(
                "{:+.p$} ({:.p$}; {:.p$}){star}",
                d.mean, d.reference_se, d.paired_se
            )
        };
        let missed = l.missed.map_or("-".to_string(), |m| {
            format!(
                "{} of {} ({} impacts)",
                m.after_spent, m.ejections, m.impacts
            )
        });
        s += &format!(
            "| {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.2} | {} | {} | {} | {} | {missed} |\n",
            l.setting,
            l.angle_deg,
            l.impacts,
            l.cpu_s_per_impact,
            l.wall_s_per_impact,
            l.speedup_cpu,
            l.speedup_work,
            f(&l.e_r, 4),
            f(&l.n, 1),
            f(&l.theta_e_deg, 2),
            f(&l.g1_share, 3)
        );
    }
    s += &format!(
        "\nEach difference: mean(setting - {baseline}) over the paired impacts ({baseline}'s standard error; \
         standard error of the paired differences); * marks |difference| > 2 {baseline} standard errors, \
         ? an undefined standard error. Missed: ejections after the reach rule found that no grain \
         could still reach z_th, of all ejections, over the impacts that watched it (- where none did). \
         Costs are medians over the impacts both ran with a CPU time; speed-ups are ratios of those medians.\n"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(setting: &str, index: u32, e_r: f64, n: usize, cpu: f64, steps: u64) -> Row {
        Row {
            setting: setting.into(),
            angle_deg: 90.0,
            index,
            e_r: Some(e_r),
            n_ejected: n,
            theta_e_mean_deg: None,
            g1_energy_share: 0.5,
            wall_seconds: cpu,
            cpu_seconds: Some(cpu),
            threads: Some(1),
            steps: Some(steps),
            mean_active_grains: Some(100.0),
            list_builds: Some(10),
            simulated_time: Some(0.2),
            stop_rule: Some(StopRule::TimeCap),
            last_ejection_s: Some(0.05),
            reach_spent_s: None,
            reach_bed_quiet_s: None,
            ejections_after_spent: None,
        }
    }

    #[test]
    fn missed_ejections_are_summed_over_the_rows_that_watched() {
        let mut watched = r("default", 0, 0.3, 10, 1.0, 10);
        watched.ejections_after_spent = Some(2);
        let mut clean = r("default", 1, 0.3, 7, 1.0, 10);
        clean.ejections_after_spent = Some(0);
        let unwatched = r("default", 2, 0.3, 5, 1.0, 10);
        let m = Missed::of(&[&watched, &clean, &unwatched]).unwrap();
        assert_eq!((m.impacts, m.ejections, m.after_spent), (2, 17, 2));
        assert!(Missed::of(&[&unwatched]).is_none());
    }

    /// The line of `setting` in a table.
    fn line_of<'a>(lines: &'a [Line], setting: &str) -> &'a Line {
        lines.iter().find(|l| l.setting == setting).unwrap()
    }

    #[test]
    fn differences_are_paired_on_the_impacts_both_ran() {
        let rows = vec![
            r("reference", 0, 0.30, 10, 100.0, 1000),
            r("reference", 1, 0.50, 20, 120.0, 1000),
            r("reference", 2, 0.70, 30, 110.0, 1000),
            // default ran impacts 0 and 1 only, each 0.01 above the reference.
            r("default", 0, 0.31, 10, 10.0, 100),
            r("default", 1, 0.51, 22, 12.0, 200),
        ];
        let lines = table(&rows);
        let d = line_of(&lines, "default");
        assert_eq!(d.impacts, 2);
        // Exact arithmetic on two pairs: differences 0.01, 0.01 -> mean 0.01, paired se
        // 0; the reference over the same impacts (0.3, 0.5) has se 0.1. Tolerance: f64
        // rounding of a few operations.
        assert!((d.e_r.mean - 0.01).abs() < 1e-12, "{:?}", d.e_r);
        assert!(d.e_r.paired_se.abs() < 1e-12, "{:?}", d.e_r);
        assert!((d.e_r.reference_se - 0.1).abs() < 1e-12, "{:?}", d.e_r);
        assert!(d.e_r.within_two_se());
        // n: differences 0 and 2 -> mean 1, paired se 1; reference (10, 20) se 5.
        assert!((d.n.mean - 1.0).abs() < 1e-12 && (d.n.paired_se - 1.0).abs() < 1e-12);
        // Medians of two: cpu 11 against the reference's 110; work 150 vs 1000 grain-steps x100.
        assert!((d.cpu_s_per_impact - 11.0).abs() < 1e-12);
        assert!((d.speedup_cpu - 10.0).abs() < 1e-12);
        assert!((d.speedup_work - 1000.0 / 150.0).abs() < 1e-12);
        // theta_E is undefined in every row: no pairs, NaN, not within.
        assert_eq!(d.theta_e_deg.pairs, 0);
        assert!(!d.theta_e_deg.within_two_se());
        let text = format(&lines);
        assert!(text.contains("| default | 90 | 2 |"), "{text}");
    }

    #[test]
    fn an_impact_run_twice_counts_once() {
        let rows = vec![
            r("reference", 0, 0.30, 10, 100.0, 1000),
            r("reference", 1, 0.32, 12, 100.0, 1000),
            r("default", 0, 0.31, 11, 10.0, 100),
            r("default", 1, 0.33, 13, 10.0, 100),
            r("default", 1, 0.33, 13, 11.0, 100),
        ];
        let lines = table(&rows);
        let d = line_of(&lines, "default");
        // Two impacts, each n one above its reference: mean 1, paired se 0 (exact).
        assert_eq!((d.impacts, d.n.mean, d.n.paired_se), (2, 1.0, 0.0));
    }

    #[test]
    fn a_difference_beyond_two_reference_errors_is_starred() {
        let rows = vec![
            r("reference", 0, 0.30, 10, 100.0, 1000),
            r("reference", 1, 0.32, 10, 100.0, 1000),
            r("default", 0, 0.40, 10, 10.0, 100),
            r("default", 1, 0.42, 10, 10.0, 100),
        ];
        let lines = table(&rows);
        let d = line_of(&lines, "default");
        // Reference se 0.01, difference 0.1: far outside.
        assert!(!d.e_r.within_two_se());
        assert!(format(&lines).contains(" *"));
    }

    #[test]
    fn another_setting_can_be_the_baseline() {
        let rows = vec![
            r("default", 0, 0.30, 10, 100.0, 1000),
            r("default", 1, 0.50, 20, 120.0, 1000),
            r("35 steps per contact", 0, 0.30, 14, 10.0, 100),
            r("35 steps per contact", 1, 0.50, 26, 12.0, 100),
        ];
        // No reference rows: nothing to compare.
        assert!(table(&rows).is_empty());
        let lines = table_against(&rows, "default");
        let f = line_of(&lines, "35 steps per contact");
        // n: differences 4 and 6 -> mean 5 (exact in f64).
        assert_eq!((f.impacts, f.n.mean), (2, 5.0));
    }

    #[test]
    fn rows_written_before_the_cost_fields_still_parse() {
        let old = r#"{"setting":"reference","angle_deg":10.0,"index":0,"e_r":0.89,"n_ejected":18,"theta_e_mean_deg":54.7,"g1_energy_share":0.83,"wall_seconds":528.1}"#;
        let row: Row = serde_json::from_str(old).unwrap();
        assert_eq!(row.cpu_seconds, None);
        assert_eq!(row.grain_steps(), None);
    }
}
