//! The script `splash slurm` prints, run as a job array: its tasks' run directory holds
//! exactly the impact records and MCAP message streams of one `splash run` in one
//! process, also when tasks are stopped mid-run and run again.
//!
//! - `script_tasks_as_processes_...` (always): the script's array tasks run by `bash`
//!   with the SLURM variables set, a fake `scontrol` on PATH; SIGUSR1 to one task's
//!   shell (what `--signal=B:USR1` and `scancel --batch` do) and SIGTERM to another
//!   task's process group (what `scancel` and the time limit do).
//! - `real_slurm_...` (ignored unless asked for, `--ignored`): brings up the single-node cluster of `scripts/slurm-local.sh` (and tears
//!   it down again if it started it), `sbatch`es the printed scripts of `jobs/smoke.toml`
//!   and of `tests/jobs/slurm/preempt.toml`, and pre-empts two running tasks of the
//!   latter: `scancel --batch --signal=USR1` (the script requeues its task) and
//!   `scontrol requeue` (SLURM stops it with SIGTERM and requeues it). Needs root and
//!   `slurm-wlm` (`.ci/run` installs it).

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use splash::checkpoint::Checkpoint;
use splash::job::Job;
use splash::rundir::RunDir;

use crate::common::{assert_same_logs, signal, temp_dir};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn splash() -> Command {
    Command::new(env!("CARGO_BIN_EXE_splash"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn preempt_job() -> PathBuf {
    root().join("tests/jobs/slurm/preempt.toml")
}

/// `splash run JOB --dir DIR --threads 2`, in one process; its wall seconds.
fn plain_run(job: &Path, dir: &Path) -> f64 {
    let t = Instant::now();
    let o = splash()
        .arg("run")
        .arg(job)
        .arg("--dir")
        .arg(dir)
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    t.elapsed().as_secs_f64()
}

/// The uninterrupted one-process run of the pre-emption job, shared by both tests.
fn preempt_baseline() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = temp_dir("slurm-baseline").join("run");
        let s = plain_run(&preempt_job(), &dir);
        eprintln!("one-process run of {}: {s:.1} s", preempt_job().display());
        dir
    })
}

/// `splash slurm JOB --dir DIR --cpus-per-task 1 --time 00:10:00`, written to `out`.
fn write_script(job: &Path, dir: &Path, out: &Path) -> String {
    let o = splash()
        .arg("slurm")
        .arg(job)
        .arg("--dir")
        .arg(dir)
        .args(["--cpus-per-task", "1", "--time", "00:10:00"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    std::fs::write(out, &text).unwrap();
    text
}

/// Impacts done, impacts in all, and whether every shard is finished, for array task
/// `task` of `tasks`, from its shards' checkpoints.
fn task_progress(job: &Job, dir: &Path, task: u32, tasks: u32) -> (usize, usize, bool) {
    let plan = job.plan();
    let rd = RunDir::new(dir);
    let (mut done, mut total, mut finished) = (0, 0, true);
    for r in plan.for_array_task(task, tasks).unwrap() {
        let shard = plan.shard(r);
        total += shard.impacts.len();
        // A checkpoint is replaced by rename: a read sees the old or the new one.
        match Checkpoint::read(&rd.shard_checkpoint(&shard.id)) {
            Ok(Some(c)) => {
                done += c.done.len();
                finished &= c.finished;
            }
            _ => finished = false,
        }
    }
    (done, total, finished)
}

/// Waits until task `task` has at least one impact done and is not finished; panics
/// after `limit` or if the task finished first.
fn wait_mid_run(job: &Job, dir: &Path, task: u32, tasks: u32, limit: Duration) -> usize {
    let t = Instant::now();
    loop {
        let (done, total, finished) = task_progress(job, dir, task, tasks);
        assert!(
            !finished,
            "task {task} finished ({done}/{total}) before it could be stopped mid-run"
        );
        if done >= 1 {
            return done;
        }
        assert!(
            t.elapsed() < limit,
            "task {task} did not finish an impact within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(25));
    }
}

/// The "K of M impacts left" of the runner's first line in `text`, every time it appears.
fn impacts_left(text: &str) -> Vec<(usize, usize)> {
    text.lines()
        .filter_map(|l| {
            let (_, rest) = l.split_once("finished), ")?;
            let (k, rest) = rest.split_once(" of ")?;
            let m = rest.split_once(" impacts left")?.0;
            Some((k.parse().ok()?, m.parse().ok()?))
        })
        .collect()
}

// ---------------------------------------------------------------------------------
// Without SLURM: the script's array tasks as processes.

/// A directory with a fake `scontrol` that appends its arguments to `scontrol.log`.
fn fake_scontrol(t: &Path) -> PathBuf {
    let bin = t.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let p = bin.join("scontrol");
    std::fs::write(
        &p,
        format!(
            "#!/bin/sh\necho \"$@\" >> '{}'\n",
            t.join("scontrol.log").display()
        ),
    )
    .unwrap();
    Command::new("chmod").arg("+x").arg(&p).status().unwrap();
    bin
}

/// `bash SCRIPT` as array task `task` of array job 700 (job id 700 + task), in its own
/// process group, stdout and stderr to `t/task-TASK-RUN.out`.
fn spawn_task(t: &Path, script: &Path, task: u32, run: u32, bin: &Path) -> (Child, PathBuf) {
    let out = t.join(format!("task-{task}-{run}.out"));
    let f = std::fs::File::create(&out).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let child = Command::new("bash")
        .arg(script)
        .current_dir(t)
        .env("PATH", path)
        .env("SLURM_ARRAY_JOB_ID", "700")
        .env("SLURM_ARRAY_TASK_ID", task.to_string())
        .env("SLURM_JOB_ID", (700 + task).to_string())
        .env("SLURM_CPUS_PER_TASK", "1")
        .env("SLURM_RESTART_COUNT", run.to_string())
        .stdout(f.try_clone().unwrap())
        .stderr(f)
        .process_group(0)
        .spawn()
        .unwrap();
    (child, out)
}

#[test]
fn script_tasks_as_processes_match_one_process_and_requeue_only_after_sigusr1() {
    let t = temp_dir("slurm-script");
    let bin = fake_scontrol(&t);
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();

    // The smoke job: 4 tasks, one after another, like a 1-core node.
    let smoke = root().join("jobs/smoke.toml");
    let s = plain_run(&smoke, &t.join("plain-smoke"));
    eprintln!("one-process smoke run: {s:.1} s");
    let script = t.join("smoke.sbatch");
    let text = write_script(&smoke, &t.join("array-smoke"), &script);
    assert!(text.contains("#SBATCH --array=0-3"), "{text}");
    let started = Instant::now();
    for task in 0..4 {
        let (mut c, out) = spawn_task(&t, &script, task, 0, &bin);
        let st = c.wait().unwrap();
        assert!(st.success(), "task {task}: {st}\n{}", read(&out));
    }
    eprintln!(
        "smoke as 4 script tasks: {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert_same_logs(&t.join("plain-smoke"), &t.join("array-smoke"));
    assert_eq!(
        read(&t.join("scontrol.log")),
        "",
        "requeued without a signal"
    );

    // The pre-emption job: task 0 gets SIGUSR1 in its shell, task 1 SIGTERM in its
    // whole process group, each after its first impact; both are then run again.
    let job_path = preempt_job();
    let job = Job::load(&job_path).unwrap();
    let dir = t.join("array-preempt");
    let script = t.join("preempt.sbatch");
    write_script(&job_path, &dir, &script);
    let base = preempt_baseline();

    let (mut c, out) = spawn_task(&t, &script, 0, 0, &bin);
    wait_mid_run(&job, &dir, 0, 4, Duration::from_secs(60));
    signal("-USR1", &c.id().to_string());
    let st = c.wait().unwrap();
    let log = read(&out);
    assert_eq!(st.code(), Some(0), "{log}");
    assert!(log.contains("stopped by SIGUSR1"), "{log}");
    assert!(log.contains("requeueing task 700_0"), "{log}");
    assert_eq!(read(&t.join("scontrol.log")), "requeue 700\n");
    let (done, total, finished) = task_progress(&job, &dir, 0, 4);
    assert!(!finished && done < total, "{done}/{total}");

    let (mut c, out) = spawn_task(&t, &script, 1, 0, &bin);
    wait_mid_run(&job, &dir, 1, 4, Duration::from_secs(60));
    signal("-TERM", &format!("-{}", c.id()));
    let st = c.wait().unwrap();
    let log = read(&out);
    assert_eq!(st.code(), Some(3), "{log}");
    assert!(log.contains("stopped by SIGTERM"), "{log}");
    assert!(!log.contains("requeueing"), "{log}");
    assert_eq!(read(&t.join("scontrol.log")), "requeue 700\n");

    // Run again (what SLURM does after the requeue), tasks 2 and 3 beside them.
    let runs: Vec<_> = (0..4)
        .map(|task| spawn_task(&t, &script, task, u32::from(task < 2), &bin))
        .collect();
    for (task, (mut c, out)) in runs.into_iter().enumerate() {
        let st = c.wait().unwrap();
        let log = read(&out);
        assert!(st.success(), "task {task}: {st}\n{log}");
        if task < 2 {
            let left = impacts_left(&log);
            assert!(
                matches!(left[..], [(k, 8)] if k > 0 && k < 8),
                "task {task} did not resume: {left:?}\n{log}"
            );
        }
    }
    assert_eq!(read(&t.join("scontrol.log")), "requeue 700\n");
    assert_same_logs(base, &dir);
}

// ---------------------------------------------------------------------------------
// On a real SLURM.

/// Tears the cluster down when dropped, if this test brought it up.
struct Cluster {
    started_here: bool,
}

impl Cluster {
    fn up() -> Cluster {
        let o = Command::new(root().join("scripts/slurm-local.sh"))
            .arg("up")
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&o.stdout);
        eprint!("{out}{}", stderr(&o));
        assert!(
            o.status.success(),
            "scripts/slurm-local.sh up failed:\n{out}{}",
            stderr(&o)
        );
        Cluster {
            started_here: !out.contains("already up"),
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if self.started_here {
            let o = Command::new(root().join("scripts/slurm-local.sh"))
                .arg("down")
                .output();
            if let Ok(o) = o {
                eprint!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
            }
        }
    }
}

fn cmd(program: &str, args: &[&str]) -> String {
    let o = Command::new(program).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "{program} {}: {}\n{}",
        args.join(" "),
        o.status,
        stderr(&o)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `sbatch --parsable SCRIPT` in `cwd`: the array's job id.
fn sbatch(script: &Path, cwd: &Path) -> String {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .arg(script)
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(o.status.success(), "sbatch: {}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    out.trim().split(';').next().unwrap().to_string()
}

/// Waits until nothing of array `jid` is queued or running (bounded by `limit`).
fn wait_array(jid: &str, limit: Duration) -> f64 {
    let t = Instant::now();
    loop {
        let q = cmd("squeue", &["-h", "-j", jid, "-o", "%i %T %r"]);
        if q.trim().is_empty() {
            return t.elapsed().as_secs_f64();
        }
        if t.elapsed() > limit {
            let _ = Command::new("scancel").arg(jid).status();
            panic!(
                "array {jid} not done within {limit:?}:\n{q}\n{}",
                cmd("scontrol", &["show", "job", jid])
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// `KEY=VALUE` fields of `scontrol -o show job JID_TASK`.
fn task_fields(jid: &str, task: u32) -> std::collections::BTreeMap<String, String> {
    let id = format!("{jid}_{task}");
    cmd("scontrol", &["-o", "show", "job", &id])
        .split_whitespace()
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Every task of array `jid` (tasks 0..n) completed with exit 0; their restart counts.
fn assert_completed(jid: &str, n: u32) -> Vec<u32> {
    (0..n)
        .map(|task| {
            let f = task_fields(jid, task);
            assert_eq!(f["JobState"], "COMPLETED", "task {task}: {f:?}");
            assert_eq!(f["ExitCode"], "0:0", "task {task}: {f:?}");
            f["Restarts"].parse().unwrap()
        })
        .collect()
}

#[test]
#[ignore = "needs a single-node SLURM (root, slurm-wlm, scripts/slurm-local.sh up); .ci/run runs it"]
fn real_slurm_array_matches_one_process_and_survives_preemption() {
    let test_started = Instant::now();
    let _cluster = Cluster::up();
    eprint!("{}", cmd("sbatch", &["--version"]));
    let t = temp_dir("slurm-cluster");
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();

    // 1. The smoke job as an array of 4 tasks, against one process.
    let smoke = root().join("jobs/smoke.toml");
    let s = plain_run(&smoke, &t.join("plain-smoke"));
    eprintln!("one-process smoke run: {s:.1} s");
    let script = t.join("smoke.sbatch");
    write_script(&smoke, &t.join("slurm-smoke"), &script);
    let jid = sbatch(&script, &t);
    let took = wait_array(&jid, Duration::from_secs(120));
    eprintln!("sbatch array {jid} (smoke, 4 tasks): {took:.1} s from submission to done");
    assert_eq!(assert_completed(&jid, 4), [0, 0, 0, 0]);
    assert_same_logs(&t.join("plain-smoke"), &t.join("slurm-smoke"));

    // 2. The pre-emption job; tasks 0 and 1 stopped after their first impact.
    let job_path = preempt_job();
    let job = Job::load(&job_path).unwrap();
    let base = preempt_baseline();
    let dir = t.join("slurm-preempt");
    let script = t.join("preempt.sbatch");
    write_script(&job_path, &dir, &script);
    let submitted = Instant::now();
    let jid = sbatch(&script, &t);
    let done = wait_mid_run(&job, &dir, 0, 4, Duration::from_secs(60));
    eprintln!(
        "task {jid}_0 at {done} impacts ({:.1} s): scancel --batch --signal=USR1",
        submitted.elapsed().as_secs_f64()
    );
    // SLURM 22.05 delivers the signal at once but answers "Job can not be altered now",
    // and scancel retries every 5 s for about 20 s (reaching the task again once it runs
    // again): stopped here as soon as the script says it requeues the task.
    let out0 = t.join(format!("splash-preempt-{jid}_0.out"));
    let mut scancel = Command::new("scancel")
        .args(["--batch", "--signal=USR1", &format!("{jid}_0")])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !read(&out0).contains("requeueing task") {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "task {jid}_0 did not stop on SIGUSR1 within 30 s:\n{}",
            read(&out0)
        );
        std::thread::sleep(Duration::from_millis(25));
    }
    if scancel.try_wait().unwrap().is_none() {
        scancel.kill().unwrap();
    }
    let o = scancel.wait_with_output().unwrap();
    eprintln!(
        "task {jid}_0 stopped and requeued itself {:.1} s after the scancel ({}): {}",
        t0.elapsed().as_secs_f64(),
        o.status,
        stderr(&o).trim()
    );
    let done = wait_mid_run(&job, &dir, 1, 4, Duration::from_secs(60));
    eprintln!(
        "task {jid}_1 at {done} impacts ({:.1} s): scontrol requeue",
        submitted.elapsed().as_secs_f64()
    );
    cmd("scontrol", &["requeue", &format!("{jid}_1")]);
    let took = wait_array(&jid, Duration::from_secs(150));
    eprintln!(
        "sbatch array {jid} (pre-emption job, 4 tasks, 2 pre-empted): {:.1} s from submission to done",
        submitted.elapsed().as_secs_f64().max(took)
    );
    let restarts = assert_completed(&jid, 4);
    eprintln!("restarts per task: {restarts:?}");
    assert_eq!(restarts, [1, 1, 0, 0]);
    for task in 0..2u32 {
        let log = read(&t.join(format!("splash-preempt-{jid}_{task}.out")));
        let (sig, how) = if task == 0 {
            ("stopped by SIGUSR1", "requeueing task")
        } else {
            ("stopped by SIGTERM", "DUE TO JOB REQUEUE")
        };
        assert!(
            log.contains(sig) && log.contains(how),
            "task {task}:\n{log}"
        );
        // The first run started with all 8 impacts left, a later one resumed.
        let left = impacts_left(&log);
        assert_eq!(left.first(), Some(&(8, 8)), "task {task}:\n{log}");
        assert!(
            left.iter().skip(1).any(|&(k, _)| k > 0 && k < 8),
            "task {task} did not resume mid-shard: {left:?}\n{log}"
        );
    }
    assert_same_logs(base, &dir);
    eprintln!(
        "SLURM test done in {:.1} s",
        test_started.elapsed().as_secs_f64()
    );
}
