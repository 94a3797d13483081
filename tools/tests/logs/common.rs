//! What every group of tests shares: the smoke run, made once, and the ways to run
//! splash-tools on it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use splash::log::read_shard;
use splash_tools::read::job::Physics;

pub const TOOLS: &str = env!("CARGO_BIN_EXE_splash-tools");

pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("splash-tools-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The smoke run directory, made once.
pub fn smoke() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let job_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../jobs/smoke.toml");
        let job = splash::job::Job::load(&job_path).expect("jobs/smoke.toml loads");
        let dir = tmp("smoke");
        let mut opts = splash::runner::RunOptions::new(&dir);
        opts.threads = 2;
        let report = splash::runner::run(&job, &opts).expect("the smoke job runs");
        assert!(report.failures.is_empty() && report.interrupted.is_none());
        dir
    })
}

pub fn shards(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir() && e.file_name() != "beds")
        .flat_map(|e| {
            std::fs::read_dir(e.path())
                .unwrap()
                .flatten()
                .map(|f| f.path())
        })
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    v.sort();
    v
}

pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(TOOLS)
        .args(args)
        .output()
        .expect("splash-tools runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The grain of the log `path`'s impact `li`, from its typed job meta.
pub fn physics_of(path: &Path, li: &splash::log::LoggedImpact) -> Physics {
    Physics::of_log(path, &splash_tools::read::job::job_meta(path, li).unwrap()).unwrap()
}

/// `splash-tools COMMAND RUN_DIR --out OUT`, which must succeed.
pub fn run_into(command: &str, run_dir: &Path, out: &Path) {
    let (code, _, err) = run(&[
        command,
        run_dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
}

/// `splash-tools report RUN_DIR --out OUT`, which must succeed.
pub fn report_into(run_dir: &Path, out: &Path) {
    run_into("report", run_dir, out);
}

/// The files of figure `n` under `out` ending in `ext` (`figNN_*.ext`).
pub fn figure_files(out: &Path, n: u32, ext: &str) -> Vec<PathBuf> {
    std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            name.starts_with(&format!("fig{n:02}_")) && name.ends_with(ext)
        })
        .collect()
}

/// The impact of the smoke run with the most ejected grains, and its shard.
pub fn busiest_impact() -> (PathBuf, splash::log::LoggedImpact) {
    shards(smoke())
        .into_iter()
        .flat_map(|f| {
            read_shard(&f)
                .unwrap()
                .into_iter()
                .map(move |li| (f.clone(), li))
        })
        .max_by_key(|(_, li)| li.record.ejections.len())
        .unwrap()
}

/// Runs the job `toml` (written to a file named `name`.toml) in a fresh run directory
/// on one thread.
pub fn run_job(name: &str, toml: &str) -> PathBuf {
    let dir = tmp(name);
    let job_path = dir.join(format!("{name}.toml"));
    std::fs::write(&job_path, toml).unwrap();
    let job = splash::job::Job::load(&job_path).expect("the test job loads");
    let run_dir = dir.join("run");
    let mut opts = splash::runner::RunOptions::new(&run_dir);
    opts.threads = 1;
    let report = splash::runner::run(&job, &opts).expect("the test job runs");
    assert!(report.failures.is_empty() && report.interrupted.is_none());
    run_dir
}
