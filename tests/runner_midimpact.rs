//! Mid-impact checkpoints: a sweep whose impacts save their state every few steps,
//! killed with SIGKILL while an impact is half done and resumed from that state, ends
//! with exactly the logs of an uninterrupted run; SIGTERM saves the impact in flight
//! and exits 3.

use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};

use crate::common::{self, signal, smoke_job, splash_run, temp_dir};

/// The smoke job with impacts four times longer (20 ms cap) that save their state
/// every 1 ms of wall time, i.e. every look at the clock (256 steps): every kill after
/// the first save lands on a saved impact.
fn job_file(dir: &Path) -> PathBuf {
    let edits = [
        ("checkpoint_every_s = 1\n", "checkpoint_every_s = 0.001\n"),
        ("max_time_s = 0.005 ", "max_time_s = 0.02 "),
    ];
    smoke_job(dir, "midimpact", &edits)
}

fn spawn(job: &Path, dir: &Path, stderr: &Path) -> Child {
    splash_run(job, dir)
        .stderr(std::fs::File::create(stderr).unwrap())
        .spawn()
        .unwrap()
}

/// Whether an impact state under `dir` was written after `since`.
fn saved_since(dir: &Path, since: std::time::SystemTime) -> bool {
    states(dir).iter().any(|p| {
        std::fs::metadata(p)
            .and_then(|m| m.modified())
            .is_ok_and(|m| m > since)
    })
}

/// Impact state files under the run directory.
fn states(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd {
        let p = e.unwrap().path();
        if p.is_dir() {
            for f in std::fs::read_dir(&p).unwrap() {
                let f = f.unwrap().path();
                if f.to_string_lossy().ends_with(".impact-state") {
                    out.push(f);
                }
            }
        }
    }
    out
}

/// The uninterrupted run, once for the tests of this file.
fn baseline() -> &'static PathBuf {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let t = temp_dir("midimpact-base");
        let job = job_file(&t);
        let base = t.join("base");
        let log = t.join("stderr.txt");
        let ok = spawn(&job, &base, &log).wait().unwrap();
        assert!(ok.success(), "{}", std::fs::read_to_string(&log).unwrap());
        assert!(
            states(&base).is_empty(),
            "a finished run leaves no impact state"
        );
        // An impact run from its start by one process has both costs. A thread
        // cannot use more CPU than the wall time; its CPU clock runs on past the wall
        // clock only while the finished impact's frames are gathered (0.5 s is far more).
        let costs = common::checkpoint_costs(&base);
        assert!(!costs.is_empty());
        for (wall, cpu) in costs {
            let (wall, cpu) = (wall.unwrap(), cpu.unwrap());
            assert!(cpu > 0.0 && cpu <= wall + 0.5, "cpu {cpu} wall {wall}");
        }
        base
    })
}

fn sigterm(child: &Child) {
    signal("-TERM", &child.id().to_string());
}

#[test]
fn sigterm_during_bed_preparation_saves_it_and_the_resumed_bed_is_the_same() {
    let base = baseline();
    let t = temp_dir("midprep");
    let job = job_file(&t);
    let dir = t.join("run");
    let log = t.join("stderr.txt");
    let prep_state = |d: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(d.join("beds"))
            .map(|rd| {
                rd.map(|e| e.unwrap().path())
                    .filter(|p| p.to_string_lossy().ends_with(".prep-state"))
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut child = spawn(&job, &dir, &log);
    let since = Instant::now();
    while prep_state(&dir).is_empty() && since.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    sigterm(&child);
    let status = child.wait().unwrap();
    let err = std::fs::read_to_string(&log).unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    assert!(err.contains("preparation saved to"), "{err}");
    assert_eq!(prep_state(&dir).len(), 1, "{err}");
    let out = spawn(&job, &dir, &log).wait().unwrap();
    let err = std::fs::read_to_string(&log).unwrap();
    assert!(
        out.success() && err.contains("resuming from its saved state"),
        "{err}"
    );
    assert!(
        prep_state(&dir).is_empty(),
        "a cached bed leaves no preparation state"
    );
    for e in std::fs::read_dir(base.join("beds")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "bed") {
            let mine = dir.join("beds").join(p.file_name().unwrap());
            assert!(
                std::fs::read(&p).unwrap() == std::fs::read(&mine).unwrap(),
                "{}",
                mine.display()
            );
        }
    }
    common::assert_same_logs(base, &dir);
}

#[test]
fn kills_mid_impact_resume_from_the_saved_state_bit_for_bit() {
    let base = baseline();
    let t = temp_dir("midimpact");
    let job = job_file(&t);
    let log = t.join("stderr.txt");

    let dir = t.join("run");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20261213);
    let (mut kills, mut resumed, mut attempts) = (0, 0, 0);
    while kills < 6 && attempts < 40 {
        attempts += 1;
        let started = std::time::SystemTime::now();
        let mut child = spawn(&job, &dir, &log);
        // Wait for this run to save an impact, then kill at a random moment soon after.
        let since = Instant::now();
        while !saved_since(&dir, started) && since.elapsed() < Duration::from_secs(60) {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(rng.gen_range(0..40)));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        let status = child.wait().unwrap();
        let err = std::fs::read_to_string(&log).unwrap();
        resumed += err.matches("resuming impact").count();
        // Whatever the moment, every state file left is whole.
        for s in states(&dir) {
            splash::store::read_state(&s, splash::impact::IMPACT_STATE)
                .unwrap_or_else(|e| panic!("after a kill: {e}"));
        }
        if status.success() {
            break;
        }
    }
    assert!(kills >= 6, "only {kills} kills landed");
    let out = spawn(&job, &dir, &log).wait().unwrap();
    let err = std::fs::read_to_string(&log).unwrap();
    resumed += err.matches("resuming impact").count();
    assert!(out.success(), "{err}");
    // At least most kills landed inside a saved impact (a kill just after an impact
    // finished, before the next saved, resumes at an impact boundary instead).
    assert!(
        resumed >= 3,
        "{resumed} resumes from a saved impact in {kills} kills"
    );
    assert!(
        states(&dir).is_empty(),
        "a finished run leaves no impact state"
    );
    common::assert_same_logs(base, &dir);
    // A resumed impact keeps its wall seconds (saved with its state) and has no CPU
    // seconds (the killed process's are lost). A kill between an impact's log write
    // and its checkpoint loses that impact's costs: at most one per kill.
    let costs = common::checkpoint_costs(&dir);
    assert!(
        costs.iter().any(|c| c.0.is_some() && c.1.is_none()),
        "{costs:?}"
    );
    assert!(
        costs.iter().filter(|c| c.0.is_none()).count() <= kills,
        "{costs:?}"
    );

    // SIGTERM mid-impact: the impact in flight is saved, exit 3 within 5 s.
    std::fs::remove_dir_all(&dir).unwrap();
    let child = spawn(&job, &dir, &log);
    let since = Instant::now();
    while states(&dir).is_empty() && since.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    let sent = Instant::now();
    sigterm(&child);
    let mut child = child;
    let status = child.wait().unwrap();
    let took = sent.elapsed();
    let err = std::fs::read_to_string(&log).unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    // A deadline, not a timing: the saved state is small, and a pre-empted task has
    // SLURM's 120 s (as in runner_kill.rs).
    assert!(took < Duration::from_secs(5), "took {took:?}");
    assert!(err.contains("saved at t ="), "{err}");
    let out = spawn(&job, &dir, &log).wait().unwrap();
    let err = std::fs::read_to_string(&log).unwrap();
    assert!(out.success() && err.contains("resuming impact"), "{err}");
    common::assert_same_logs(base, &dir);
}
