//! `splash run` on small copies of `jobs/smoke.toml`: shard-size invariance, refusals,
//! damaged checkpoints, `status` and `slurm`.

use crate::common::{self, smoke_job, splash, temp_dir};

use std::path::{Path, PathBuf};
use std::process::Output;

fn run(job: &Path, dir: &Path, extra: &[&str]) -> Output {
    splash()
        .arg("run")
        .arg(job)
        .arg("--dir")
        .arg(dir)
        .args(extra)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every impact record of ensemble folder `ens` in `dir`, in shard order.
fn records(dir: &Path, ens: &str) -> Vec<splash::impact::record::ImpactRecord> {
    let mut logs: Vec<PathBuf> = std::fs::read_dir(dir.join(ens))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    logs.sort();
    logs.iter()
        .flat_map(|p| splash::log::read_shard(p).unwrap())
        .map(|i| i.record)
        .collect()
}

#[test]
fn one_shard_and_four_shards_give_the_same_impact_records() {
    let t = temp_dir("shards");
    let one = smoke_job(
        &t,
        "one",
        &[
            ("shard_size = 2", "shard_size = 4"),
            ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
        ],
    );
    let four = smoke_job(
        &t,
        "four",
        &[
            ("shard_size = 2", "shard_size = 1"),
            ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
        ],
    );
    let a = run(&one, &t.join("one"), &["--threads", "1"]);
    assert!(a.status.success(), "{}", stderr(&a));
    let b = run(&four, &t.join("four"), &["--threads", "2"]);
    assert!(b.status.success(), "{}", stderr(&b));
    assert_eq!(
        std::fs::read_dir(t.join("four/rp_v25_a90"))
            .unwrap()
            .count(),
        8
    );
    let (ra, rb) = (
        records(&t.join("one"), "rp_v25_a90"),
        records(&t.join("four"), "rp_v25_a90"),
    );
    assert_eq!(ra.len(), 4);
    assert_eq!(ra, rb);
    // The summary table and the pointer to the report tool.
    let out = String::from_utf8_lossy(&a.stdout);
    assert!(out.contains("rp_v25_a90") && out.contains("4/4"), "{out}");
    assert!(out.contains("splash-tools report"), "{out}");

    // status reads the directory; slurm prints a job array over the shards.
    let s = splash()
        .arg("status")
        .arg(t.join("four"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(s.status.success(), "{}", stderr(&s));
    let doc: serde_json::Value = serde_json::from_slice(&s.stdout).unwrap();
    assert_eq!(doc["impacts_done"], 4);
    assert_eq!(doc["complete"], true);
    assert_eq!(doc["ensembles"][0]["shards_finished"], 4);
    // Every impact ran in one go, so every one has its CPU seconds.
    assert_eq!(doc["cost"]["impacts_costed"], 4);
    assert!(doc["cost"]["cpu_hours_costed"].as_f64().unwrap() > 0.0);
    assert_eq!(doc["cost"]["impacts_left"], 0);
    let s = splash().arg("slurm").arg(&four).output().unwrap();
    assert!(s.status.success(), "{}", stderr(&s));
    let script = String::from_utf8_lossy(&s.stdout);
    for want in [
        "#SBATCH --array=0-3",
        "#SBATCH --requeue",
        "#SBATCH --signal=B:USR1@120",
        "scontrol requeue \"$SLURM_JOB_ID\"",
        "--shard-index \"$SLURM_ARRAY_TASK_ID\" --shard-count 4",
    ] {
        assert!(script.contains(want), "script lacks {want:?}:\n{script}");
    }
}

#[test]
fn array_tasks_split_the_shards_and_refuse_a_bad_index() {
    let t = temp_dir("array");
    let job = smoke_job(
        &t,
        "job",
        &[("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]")],
    );
    let dir = t.join("run");
    let o = run(&job, &dir, &["--shard-index", "2", "--shard-count", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shard-index 2"), "{}", stderr(&o));
    assert!(!dir.exists());
    let o = run(&job, &dir, &["--shard-index", "1", "--shard-count", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dir.join("rp_v25_a90/shard-000.mcap").exists());
    assert!(dir.join("rp_v25_a90/shard-001.mcap").exists());
    let o = run(&job, &dir, &["--shard-index", "0", "--shard-count", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("rp_v25_a90/shard-000.mcap").exists());
}

/// One ensemble of `jobs/smoke.toml` (90 deg, 2 impacts, one shard) run to the end in
/// `t/run`: the job file and the run directory.
fn one_ensemble_run(t: &Path) -> (PathBuf, PathBuf) {
    let job = smoke_job(
        t,
        "job",
        &[
            ("impacts_per_ensemble = 4", "impacts_per_ensemble = 2"),
            ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
        ],
    );
    let dir = t.join("run");
    let o = run(&job, &dir, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    (job, dir)
}

#[test]
fn a_changed_job_is_refused_naming_the_field_and_a_damaged_checkpoint_is_reported() {
    let t = temp_dir("changed");
    let (_, dir) = one_ensemble_run(&t);

    let changed = smoke_job(
        &t,
        "job",
        &[
            ("impacts_per_ensemble = 4", "impacts_per_ensemble = 2"),
            ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
            ("seed = 42", "seed = 43"),
        ],
    );
    let o = run(&changed, &dir, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("`seed`: 42 -> 43"), "{}", stderr(&o));

    // Restore the job; damage the checkpoint: reported, exit 2, file left as it was.
    let job = smoke_job(
        &t,
        "job",
        &[
            ("impacts_per_ensemble = 4", "impacts_per_ensemble = 2"),
            ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
        ],
    );
    let ckpt = dir.join("rp_v25_a90/shard-000.ckpt");
    let good = std::fs::read(&ckpt).unwrap();
    for damaged in [
        {
            let mut b = good.clone();
            let n = b.len();
            b[n - 5] ^= 0x20;
            b
        },
        good[..good.len() - 7].to_vec(),
    ] {
        std::fs::write(&ckpt, &damaged).unwrap();
        let o = run(&job, &dir, &[]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("damaged checkpoint") && e.contains("shard-000.ckpt"),
            "{e}"
        );
        assert_eq!(
            std::fs::read(&ckpt).unwrap(),
            damaged,
            "the checkpoint was replaced"
        );
        let s = splash().arg("status").arg(&dir).output().unwrap();
        assert_eq!(s.status.code(), Some(1));
    }
    std::fs::write(&ckpt, &good).unwrap();
    let o = run(&job, &dir, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The job file names only the mode; what the mode means (steps per contact, sleep
/// speed, ...) is this splash's. A run directory records it, and one whose impacts ran
/// with other settings (a splash whose default changed) is refused naming the field,
/// so an ensemble never mixes two models; the shard logs carry the settings too.
#[test]
fn a_run_started_with_other_model_settings_is_refused_naming_the_field() {
    let t = temp_dir("mode");
    let (job, dir) = one_ensemble_run(&t);
    let mode_file = dir.join("mode.json");
    let recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&mode_file).unwrap()).unwrap();
    let spc = recorded["steps_per_contact"].as_f64().unwrap();
    assert_eq!(
        spc,
        splash::impact::Shortcuts::default_mode().steps_per_contact
    );
    let log = dir.join("rp_v25_a90/shard-000.mcap");
    let logged = splash::log::read_shard(&log).unwrap();
    let meta = splash::meta::JobMeta::from_log(&log, &logged[0].job_meta).unwrap();
    assert_eq!(meta.acceleration.as_ref(), Some(&recorded));

    let ckpt = dir.join("rp_v25_a90/shard-000.ckpt");
    let before = std::fs::read(&ckpt).unwrap();
    let mut other = recorded.clone();
    other["steps_per_contact"] = serde_json::json!(spc + 10.0);
    std::fs::write(&mode_file, serde_json::to_string(&other).unwrap()).unwrap();
    let o = run(&job, &dir, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "steps_per_contact: {:?} in the run, {spc:?} in this splash",
            spc + 10.0
        )),
        "{e}"
    );
    // Made by a splash from before the reach rule: its settings have no `stop_rule`
    // (they read as the kinetic-energy rule they ran with); refused, naming the setting.
    let mut before_reach = recorded.clone();
    before_reach.as_object_mut().unwrap().remove("stop_rule");
    std::fs::write(&mode_file, serde_json::to_string(&before_reach).unwrap()).unwrap();
    let o = run(&job, &dir, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("stop_rule: absent in the run, \"reach\" in this splash"),
        "{e}"
    );
    // Made by a splash from before the settings were kept: cannot be checked, refused.
    std::fs::remove_file(&mode_file).unwrap();
    let o = run(&job, &dir, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("has no mode.json"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&ckpt).unwrap(),
        before,
        "a refused run touched a checkpoint"
    );
}

/// A job may pin the accelerated mode's two measured levers; the run directory and the
/// shard logs record the settings the impacts ran with, pins applied.
#[test]
fn pins_in_the_job_file_are_what_the_impacts_run_with() {
    let t = temp_dir("pins");
    let job = smoke_job(
        &t,
        "job",
        &[
            ("impacts_per_ensemble = 4", "impacts_per_ensemble = 2"),
            ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
            (
                "mode = \"accelerated\"",
                "mode = \"accelerated\"\nsteps_per_contact = 55\nsleep_speed_m_s = 0.035",
            ),
        ],
    );
    let dir = t.join("run");
    let o = run(&job, &dir, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let recorded: splash::impact::Shortcuts =
        serde_json::from_str(&std::fs::read_to_string(dir.join("mode.json")).unwrap()).unwrap();
    let mut want = splash::impact::Shortcuts::default_mode();
    want.steps_per_contact = 55.0;
    want.sleep_speed = 0.035;
    assert_eq!(recorded, want);
    let log = dir.join("rp_v25_a90/shard-000.mcap");
    let logged = splash::log::read_shard(&log).unwrap();
    let meta = splash::meta::JobMeta::from_log(&log, &logged[0].job_meta).unwrap();
    assert_eq!(
        meta.acceleration,
        Some(serde_json::to_value(&want).unwrap())
    );
}

#[test]
fn a_bad_job_exits_2_and_creates_nothing() {
    let t = temp_dir("bad");
    for (name, edit, want) in [
        (
            "range",
            ("impacts_per_ensemble = 4", "impacts_per_ensemble = 0"),
            "impacts_per_ensemble",
        ),
        ("unknown", ("seed = 42", "seed = 42\nsead = 1"), "sead"),
        ("type", ("seed = 42", "seed = \"x\""), "seed"),
    ] {
        let job = smoke_job(&t, name, &[edit]);
        let dir = t.join(format!("run-{name}"));
        let o = run(&job, &dir, &[]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{name}: {}", stderr(&o));
        assert!(!dir.exists(), "{name}: the run dir was created");
    }
    // A run directory that cannot be created: a clear error, exit 2.
    let job = smoke_job(&t, "ok", &[]);
    std::fs::write(t.join("file"), b"x").unwrap();
    let o = run(&job, &t.join("file/run"), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot create the run directory"),
        "{}",
        stderr(&o)
    );
}

/// The shard of each "SHARD impact K/N done" line of the runner's plain progress on
/// stderr whose impact ends its shard (K = N), in the order the lines came.
fn shards_finished_in(line: &str) -> Option<String> {
    let (_, rest) = line.split_once(" splash: ")?;
    let (shard, rest) = rest.split_once(" impact ")?;
    let (k, rest) = rest.split_once('/')?;
    let (n, _) = rest.split_once(" done in ")?;
    (k == n).then(|| shard.to_string())
}

/// A sweep stopped early holds about as many shards of every ensemble: one thread takes
/// the shards breadth-first (shard 0 of every ensemble, then shard 1, ...), so after
/// SIGTERM the finished shards are a prefix of that order and the ensembles' counts
/// differ by at most one shard. Resumed, it finishes every shard.
#[test]
fn a_sweep_stopped_early_holds_every_ensemble_within_one_shard() {
    use std::io::BufRead;
    let t = temp_dir("breadth");
    let job = smoke_job(
        &t,
        "job",
        &[
            ("impacts_per_ensemble = 4", "impacts_per_ensemble = 3"),
            ("shard_size = 2", "shard_size = 1"),
            (
                "angles_deg = [40.0, 90.0]",
                "angles_deg = [40.0, 60.0, 90.0]",
            ),
        ],
    );
    let plan = splash::job::Job::load(&job).unwrap().plan();
    let order: Vec<String> = plan
        .run_order()
        .iter()
        .map(|&r| plan.shard(r).id.clone())
        .collect();
    assert_eq!(order.len(), 9);
    let dir = t.join("run");
    let mut child = splash()
        .arg("run")
        .arg(&job)
        .arg("--dir")
        .arg(&dir)
        .args(["--threads", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut finished = Vec::new();
    for line in lines {
        if let Some(shard) = shards_finished_in(&line.unwrap()) {
            finished.push(shard);
            if finished.len() == 4 {
                common::signal("-TERM", &child.id().to_string());
            }
        }
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(3), "stopped by SIGTERM: {finished:?}");
    assert_eq!(finished[..], order[..finished.len()], "not in run order");
    let mut counts = std::collections::BTreeMap::new();
    for e in &plan.ensembles {
        let done = (0..e.shards.len())
            .filter(|s| dir.join(format!("{}/shard-{s:03}.mcap", e.id)).exists())
            .count();
        counts.insert(e.id.clone(), done);
    }
    let (lo, hi) = (
        counts.values().min().unwrap(),
        counts.values().max().unwrap(),
    );
    assert!(*lo >= 1 && hi - lo <= 1, "per-ensemble shards: {counts:?}");
    assert_eq!(counts.values().sum::<usize>(), finished.len());
    assert!(finished.len() < 9, "the run ended before the signal");
    let o = run(&job, &dir, &["--threads", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for id in &order {
        assert!(dir.join(format!("{id}.mcap")).exists(), "{id} missing");
    }
}
