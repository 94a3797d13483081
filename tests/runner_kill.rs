//! Nothing lost, nothing twice: a smoke sweep killed with SIGKILL at random moments and
//! resumed each time ends with exactly the logs of an uninterrupted run, message for
//! message; SIGTERM stops it within 5 s with exit 3, and it resumes; a second run of
//! a run in progress is refused.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::OnceLock;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};

use crate::common::{self, final_logs, signal, smoke_job, splash_run, temp_dir};

/// The smoke job with 8 impacts per ensemble in shards of 3 (an uneven last shard):
/// 16 impacts in 6 shards.
fn job_file(dir: &Path) -> PathBuf {
    let edits = [
        ("impacts_per_ensemble = 4", "impacts_per_ensemble = 8"),
        ("shard_size = 2", "shard_size = 3"),
    ];
    smoke_job(dir, "kill", &edits)
}

fn spawn(job: &Path, dir: &Path) -> Child {
    splash_run(job, dir).stderr(Stdio::piped()).spawn().unwrap()
}

/// The uninterrupted run, once for the tests of this file, and its wall time.
fn baseline_timed() -> &'static (PathBuf, f64) {
    static DIR: OnceLock<(PathBuf, f64)> = OnceLock::new();
    DIR.get_or_init(|| {
        let t = temp_dir("baseline");
        let job = job_file(&t);
        let dir = t.join("run");
        let started = Instant::now();
        let out = spawn(&job, &dir).wait_with_output().unwrap();
        let wall = started.elapsed().as_secs_f64();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(final_logs(&dir).len(), 6);
        (dir, wall)
    })
}

fn baseline() -> &'static PathBuf {
    &baseline_timed().0
}

/// The logs of `dir` equal the baseline's: same files, every message (topic, log time,
/// payload bytes) and every impact record.
fn assert_same_as_baseline(dir: &Path) {
    common::assert_same_logs(baseline(), dir);
}

#[test]
fn sigkill_at_random_moments_loses_nothing_and_logs_nothing_twice() {
    let full = baseline_timed().1;
    let t = temp_dir("kill");
    let job = job_file(&t);
    let dir = t.join("run");
    // A fixed seed, so a failure can be replayed (override with SPLASH_KILL_SEED).
    let seed: u64 = std::env::var("SPLASH_KILL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20261213);
    eprintln!("kill moments drawn with seed {seed}; an uninterrupted run takes {full:.2} s");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut kills, mut attempts, mut completions) = (0, 0, 0);
    while kills < 10 && attempts < 80 {
        attempts += 1;
        // Moments spread over an uninterrupted run's length (bed preparation included
        // while the bed is not cached yet).
        let delay = rng.gen_range(0.03..0.9) * full;
        let mut child = spawn(&job, &dir);
        std::thread::sleep(Duration::from_secs_f64(delay));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        let status = child.wait().unwrap();
        // Never an incomplete file under a final name; checkpoints always readable.
        for p in final_logs(&dir) {
            splash::log::read_shard(&p)
                .unwrap_or_else(|e| panic!("after a kill at {delay:.2} s: {e}"));
        }
        let done = std::fs::read_dir(&dir)
            .map(|_| final_logs(&dir).len())
            .unwrap_or(0);
        eprintln!("attempt {attempts}: kill at {delay:.2} s, {status}, {done} shards finished");
        if status.success() {
            // The run finished between kills: check it, then start a fresh one so
            // every kill lands on a live runner.
            assert_same_as_baseline(&dir);
            completions += 1;
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
    eprintln!("{kills} kills in {attempts} attempts, {completions} runs completed between kills");
    assert!(
        kills >= 10,
        "only {kills} kills landed while the runner ran"
    );
    resume_to_completion(&job, &dir);
}

/// A run of `job` in a fresh `dir` that holds the baseline's bed, once it has finished
/// its first impact, and the thread that gathers its stderr.
fn spawn_until_first_impact(job: &Path, dir: &Path) -> (Child, JoinHandle<String>) {
    // Copy the cached bed so the run is among impacts at once.
    let beds = baseline().join("beds");
    std::fs::create_dir_all(dir.join("beds")).unwrap();
    for e in std::fs::read_dir(&beds).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join("beds").join(p.file_name().unwrap())).unwrap();
    }
    let mut child = spawn(job, dir);
    // Wait for the first impact's line, so the run is among impacts however fast the
    // engine is (a fixed delay let the whole run finish first once impacts got faster).
    let (tx, rx) = std::sync::mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr).lines() {
            let line = line.unwrap();
            if line.contains(" done in ") {
                let _ = tx.send(());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    rx.recv_timeout(Duration::from_secs(120))
        .expect("the runner finished no impact within 120 s");
    (child, reader)
}

#[test]
fn sigterm_checkpoints_and_exits_3_within_5_s_then_resumes() {
    let t = temp_dir("term");
    let job = job_file(&t);
    let dir = t.join("run");
    let (mut child, reader) = spawn_until_first_impact(&job, &dir);
    let sent = Instant::now();
    signal("-TERM", &child.id().to_string());
    let status = child.wait().unwrap();
    let took = sent.elapsed();
    let err = reader.join().unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    // The step loop reads the signal flag every step and this bed's state saves in
    // milliseconds; SLURM's warning comes 120 s before the kill, so 5 s is a deadline
    // with margin for a loaded machine, not a timing.
    assert!(took < Duration::from_secs(5), "exit took {took:?}");
    assert!(err.contains("SIGTERM") && err.contains("resume"), "{err}");
    resume_to_completion(&job, &dir);
    // The impacts done before the signal are read back from the logs on resume, which
    // carry no costs: the checkpoints keep theirs (SIGTERM leaves no window between a
    // log write and its checkpoint, so none is lost).
    let costs = common::checkpoint_costs(&dir);
    assert_eq!(costs.len(), 16);
    assert!(costs.iter().all(|c| c.0.is_some()), "{costs:?}");
}

/// A second `splash run` on a run in progress is refused (exit 2, naming the first by
/// its pid) and leaves the manifest to the first; `splash status` names the run while
/// it holds the directory, and says so when it was killed without a word.
#[test]
fn a_second_run_of_a_run_in_progress_is_refused() {
    let t = temp_dir("twice");
    // Long enough that the first run is among impacts whatever the engine's speed;
    // it is stopped once the second is refused.
    let long = [("impacts_per_ensemble = 4", "impacts_per_ensemble = 400")];
    let job = smoke_job(&t, "twice", &long);
    let dir = t.join("run");
    let (mut child, reader) = spawn_until_first_impact(&job, &dir);
    let second = splash_run(&job, &dir).output().unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{err}");
    let holder = format!("in use by `splash run` (pid {} on", child.id());
    assert!(err.contains("run.lock") && err.contains(&holder), "{err}");
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    assert_eq!(manifest["last_invocation"]["pid"], child.id());
    let status = || {
        let out = common::splash().arg("status").arg(&dir).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let now = status();
    assert!(
        now.contains(&format!("in use now by `splash run` (pid {}", child.id())),
        "{now}"
    );
    // Killed without a word (SIGKILL), the run still reads `running` in the manifest;
    // status reads the lock and calls it stopped.
    child.kill().unwrap();
    child.wait().unwrap();
    reader.join().unwrap();
    let after = status();
    assert!(
        after.contains("last invocation: stopped (no process holds the lock)"),
        "{after}"
    );
    assert!(after.contains("it ended without a word"), "{after}");
    assert!(
        !after.contains("running") && !after.contains("in use now"),
        "{after}"
    );
}

/// Runs `job` in `dir` to its end; its logs equal the uninterrupted run's.
fn resume_to_completion(job: &Path, dir: &Path) {
    let out = spawn(job, dir).wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same_as_baseline(dir);
}
