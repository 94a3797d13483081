//! Helpers shared by the integration tests (`use crate::common::{...}` in each module).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;

/// A fresh, empty directory `$TMPDIR/splash-test-PID-NAME`. Every integration test runs
/// in one process, and a second taker of a name would delete the first one's files, so
/// a name may be taken once: a second call with it panics.
pub fn temp_dir(name: &str) -> PathBuf {
    static TAKEN: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());
    let fresh = TAKEN.lock().unwrap().insert(name.to_string());
    assert!(
        fresh,
        "temp_dir({name:?}) is taken twice in this test process"
    );
    let d = std::env::temp_dir().join(format!("splash-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The `splash` binary under test.
pub fn splash() -> Command {
    Command::new(env!("CARGO_BIN_EXE_splash"))
}

/// `jobs/smoke.toml` with text replacements, written to `dir/NAME.toml`. Each
/// replacement must apply, so that a changed smoke job cannot leave a test running
/// the unedited one.
pub fn smoke_job(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/smoke.toml"))
            .unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "smoke.toml lacks {from:?}");
        text = text.replace(from, to);
    }
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// `splash run JOB --dir DIR --threads 2` with stdout discarded; the caller routes stderr.
pub fn splash_run(job: &Path, dir: &Path) -> Command {
    let mut c = splash();
    c.arg("run")
        .arg(job)
        .arg("--dir")
        .arg(dir)
        .args(["--threads", "2"])
        .stdout(Stdio::null());
    c
}

/// Every final-named shard log under `dir` (`ENSEMBLE/shard-NNN.mcap`), sorted.
pub fn final_logs(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            for f in std::fs::read_dir(&p).unwrap() {
                let f = f.unwrap().path();
                if f.extension().is_some_and(|x| x == "mcap") {
                    out.push(f);
                }
            }
        }
    }
    out.sort();
    out
}

/// The logs of `dir` equal those of `base`: the same files, every message (topic, log
/// time, payload bytes) and every impact record; no `.partial` log left in `dir`.
pub fn assert_same_logs(base: &Path, dir: &Path) {
    let (a, b) = (final_logs(base), final_logs(dir));
    let names = |v: &[PathBuf]| -> Vec<PathBuf> {
        v.iter()
            .map(|p| {
                p.strip_prefix(p.parent().unwrap().parent().unwrap())
                    .unwrap()
                    .to_path_buf()
            })
            .collect()
    };
    assert_eq!(names(&a), names(&b));
    for (x, y) in a.iter().zip(&b) {
        let (mx, my) = (
            splash::log::messages(x).unwrap(),
            splash::log::messages(y).unwrap(),
        );
        assert_eq!(mx.len(), my.len(), "{}", y.display());
        for (k, (p, q)) in mx.iter().zip(&my).enumerate() {
            assert_eq!(p, q, "{} message {k} differs", y.display());
        }
        let rx: Vec<_> = splash::log::read_shard(x).unwrap();
        let ry: Vec<_> = splash::log::read_shard(y).unwrap();
        assert_eq!(rx, ry, "{}", y.display());
    }
    for p in &b {
        assert!(
            !splash::log::partial_path(p).exists(),
            "{} left behind",
            splash::log::partial_path(p).display()
        );
    }
}

/// Sends `sig` (`-TERM`, `-USR1`, ...) to `target` (a pid, or `-PGID` for a group).
pub fn signal(sig: &str, target: &str) {
    let ok = Command::new("kill")
        .args([sig, "--", target])
        .status()
        .unwrap();
    assert!(ok.success(), "kill {sig} {target}");
}

/// 300 grains poured (frictionless) into a 6 cm box, about 7 d deep: seconds to
/// prepare. The bed of the small-impact tests.
pub fn small_bed() -> splash::bed::Bed {
    small_bed_with(None)
}

/// [`small_bed`] poured with the friction option `friction`.
pub fn small_bed_with(
    friction: Option<splash::model::friction::FrictionModel>,
) -> splash::bed::Bed {
    splash::bed::pour_rp(&splash::bed::PourOptions {
        grains: 300,
        params: splash::model::Params {
            box_side: 0.06,
            ..Default::default()
        },
        seed: 5,
        friction,
        ..splash::bed::PourOptions::default()
    })
    .unwrap()
    .bed
}

/// One impact of `opts` on `bed` that writes its state to `path`, drops itself and
/// resumes from the file at each step count of `cuts` (in order; the cuts past its end
/// are skipped), run to its stop rule: the record and the trajectory frames.
pub fn run_with_resumes(
    bed: &splash::bed::Bed,
    opts: &splash::impact::ImpactOptions,
    cuts: &[u64],
    path: &Path,
) -> (
    splash::impact::record::ImpactRecord,
    Vec<splash::impact::record::TrajectoryFrame>,
) {
    use splash::impact::{ImpactRun, IMPACT_STATE};
    use splash::store::{read_state, write_state};
    let mut run = ImpactRun::new(bed, opts);
    let mut rule = None;
    for &cut in cuts {
        while run.steps() < cut && rule.is_none() {
            rule = run.advance();
        }
        if rule.is_some() {
            break;
        }
        write_state(path, IMPACT_STATE, &run.save()).unwrap();
        drop(run);
        let payload = read_state(path, IMPACT_STATE).unwrap().unwrap();
        run = ImpactRun::resume(bed, opts, &payload).unwrap();
    }
    let rule = loop {
        if let Some(r) = rule.or_else(|| run.advance()) {
            break r;
        }
    };
    let (record, frames, _) = run.finish(rule);
    (record, frames)
}

/// Every checkpoint entry under the run directory: (wall seconds, CPU seconds).
pub fn checkpoint_costs(dir: &Path) -> Vec<(Option<f64>, Option<f64>)> {
    let mut out = Vec::new();
    for log in final_logs(dir) {
        let ckpt = splash::rundir::checkpoint_beside(&log);
        let ckpt = splash::checkpoint::Checkpoint::read(&ckpt)
            .unwrap()
            .unwrap();
        out.extend(ckpt.done.iter().map(|d| (d.wall_seconds, d.cpu_seconds)));
    }
    out
}
