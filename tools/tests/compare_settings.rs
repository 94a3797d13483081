//! `splash-tools compare RUN --baseline NAME` on a job with `[[setting]]` tables, run
//! by the runner in two invocations (the second resumes the first's run directory):
//! a setting paired with an identical one differs by exactly nothing, and a run-on
//! setting's missed ejections are those its records put after the reach rule's spent
//! time.

use std::path::{Path, PathBuf};
use std::process::Command;

use splash_tools::compare::settings;

const TOOLS: &str = env!("CARGO_BIN_EXE_splash-tools");

/// 300 grains in a 10 cm box, 5 m/s head-on (slow enough that the reach rule ends some
/// impacts before the 0.2 s cap), 3 impacts per setting in shards of 2.
const JOB: &str = r#"
name = "settings"
seed = 5
impacts_per_ensemble = 3
shard_size = 2
speeds_m_s = [5]
angles_deg = [90]
[[bed]]
name = "rp"
kind = "rp"
grains = 300
box_cm = 10
[impact]
max_time_s = 0.2
[[setting]]
name = "base"
[[setting]]
name = "same"
[[setting]]
name = "run-on"
run_on = true
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("splash-tools-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The job run in two invocations: array task 0 of 2, then the whole job, which runs
/// only what the first left.
fn run_in_two_parts() -> PathBuf {
    let dir = tmp("settings");
    let job_path = dir.join("settings.toml");
    std::fs::write(&job_path, JOB).unwrap();
    let job = splash::job::Job::load(&job_path).unwrap();
    let run_dir = dir.join("run");
    let mut opts = splash::runner::RunOptions::new(&run_dir);
    opts.threads = 1;
    opts.array_task = Some((0, 2));
    let first = splash::runner::run(&job, &opts).unwrap();
    assert!(first.failures.is_empty(), "{:?}", first.failures);
    opts.array_task = None;
    let second = splash::runner::run(&job, &opts).unwrap();
    assert!(second.failures.is_empty(), "{:?}", second.failures);
    // 3 settings x 2 shards; the first invocation finished 3 of them.
    assert_eq!((second.shards, second.shards_skipped), (6, 3));
    assert!(run_dir.join("settings.json").is_file());
    run_dir
}

fn tools(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(TOOLS).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The ejections after the reach rule's spent time, and all ejections, of the run-on
/// setting, read straight from its logs.
fn missed_in_logs(run_dir: &Path) -> (usize, usize) {
    let ens = run_dir.join("rp_v5_a90_s-run-on");
    let (mut after, mut all) = (0, 0);
    for shard in ["shard-000.mcap", "shard-001.mcap"] {
        let path = ens.join(shard);
        for li in splash::log::read_shard(&path).unwrap() {
            let meta = splash::meta::JobMeta::from_log(&path, &li.job_meta).unwrap();
            assert_eq!(meta.setting.as_deref(), Some("run-on"));
            let pins: splash::impact::Shortcuts =
                serde_json::from_value(meta.acceleration.unwrap()).unwrap();
            assert!(pins.run_on);
            let names: Vec<_> = meta.job.setting.iter().map(|s| s.name.as_deref()).collect();
            assert_eq!(names, [Some("base"), Some("same"), Some("run-on")]);
            let watch = li.record.run_on.expect("a run-on impact records the watch");
            all += li.record.ejections.len();
            if let Some(t) = watch.spent_s {
                after += li.record.ejections.iter().filter(|e| e.time > t).count();
            }
        }
    }
    (after, all)
}

#[test]
fn compare_pairs_the_settings_of_a_resumed_run() {
    let run_dir = run_in_two_parts();
    let run = settings::load::load(&run_dir, false).unwrap();
    assert_eq!(run.settings, ["base", "same", "run-on"]);
    let c = settings::compare(&run, "base").unwrap();
    assert_eq!(c.lines.len(), 3);
    assert_eq!(c.partial, None);
    // The same impacts under the same model: bit-identical records, so every
    // difference and its paired error are exactly 0 and the work is exactly the same.
    // (`base` against itself checks the table's form; `same` is the test.)
    for name in ["base", "same"] {
        let l = c.lines.iter().find(|l| l.setting == name).unwrap();
        assert_eq!(l.pairs, 3);
        assert_eq!(l.speedup_work, Some(1.0));
        let differences: Vec<_> = l.observables.iter().filter_map(|r| r.difference).collect();
        assert!(!differences.is_empty(), "{name}: no difference is defined");
        for d in differences {
            assert_eq!(d.value, 0.0, "{name}");
            assert_eq!(d.stderr, Some(0.0), "{name}");
        }
        assert!(l.missed.is_none());
    }
    // Run on past the stop, the run-on impacts do the work of the base's and more
    // (the same steps up to its stop, then on to the cap), and count as missed the
    // ejections their records put after the spent time.
    let on = c.lines.iter().find(|l| l.setting == "run-on").unwrap();
    assert!(on.speedup_work.unwrap() <= 1.0, "{on:?}");
    let m = on.missed.unwrap();
    assert_eq!(m.impacts, 3);
    assert_eq!((m.after_spent, m.ejections), missed_in_logs(&run_dir));
    // The table as the command prints it, and as CSV.
    let (code, md, err) = tools(&["compare", run_dir.to_str().unwrap(), "--baseline", "base"]);
    assert_eq!(code, 0, "{err}");
    assert!(md.contains("| same | rp_v5_a90 | 3 |"), "{md}");
    assert!(
        md.contains(&format!("{} of {} (", m.after_spent, m.ejections)),
        "{md}"
    );
    let (code, csv, _) = tools(&[
        "compare",
        run_dir.to_str().unwrap(),
        "--baseline",
        "base",
        "--csv",
    ]);
    assert_eq!(code, 0);
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(
        csv.lines()
            .nth(2)
            .unwrap()
            .starts_with("same,rp_v5_a90,90,3,"),
        "{csv}"
    );
    // A baseline the run does not hold is refused, naming the settings it does.
    let (code, _, err) = tools(&[
        "compare",
        run_dir.to_str().unwrap(),
        "--baseline",
        "reference",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("base, same, run-on"), "{err}");
    // `report` refuses to pool the settings' impacts (each would count once per
    // setting) and points to `compare`.
    let (code, _, err) = tools(&["report", run_dir.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--baseline NAME"), "{err}");
}
