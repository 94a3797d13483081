//! The manifest's record of the last invocation says how it ended, by any path: a
//! resume refused for a damaged checkpoint leaves it `refused (bad input)` with the
//! reason, never `running` with a dead pid, and `splash status` shows that.

use crate::common::{smoke_job, splash, temp_dir};
use std::path::{Path, PathBuf};
use std::process::Output;

/// `jobs/smoke.toml` cut to one ensemble of two impacts, written to `dir/job.toml`.
fn small_job(dir: &Path) -> PathBuf {
    let edits = [
        ("impacts_per_ensemble = 4", "impacts_per_ensemble = 2"),
        ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
    ];
    smoke_job(dir, "job", &edits)
}

fn run(job: &Path, dir: &Path) -> Output {
    splash()
        .arg("run")
        .arg(job)
        .arg("--dir")
        .arg(dir)
        .output()
        .unwrap()
}

fn last_invocation(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["last_invocation"].clone()
}

#[test]
fn a_refused_resume_of_a_damaged_checkpoint_is_recorded_as_refused() {
    let t = temp_dir("refused");
    let job = small_job(&t);
    let dir = t.join("run");
    let o = run(&job, &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let inv = last_invocation(&dir);
    assert_eq!(inv["state"], "complete");
    assert!(inv.get("error").is_none(), "{inv}");

    let ckpt = dir.join("rp_v25_a90/shard-000.ckpt");
    let good = std::fs::read(&ckpt).unwrap();
    std::fs::write(&ckpt, &good[..good.len() - 7]).unwrap();
    let o = run(&job, &dir);
    assert_eq!(o.status.code(), Some(2));
    let inv = last_invocation(&dir);
    assert_eq!(inv["state"], "refused (bad input)", "{inv}");
    let error = inv["error"].as_str().unwrap_or_default();
    assert!(
        error.contains("damaged checkpoint") && error.contains("shard-000.ckpt"),
        "{inv}"
    );

    let s = splash().arg("status").arg(&dir).output().unwrap();
    let text = String::from_utf8_lossy(&s.stdout);
    assert!(
        text.contains("last invocation: refused (bad input)"),
        "{text}"
    );
    assert!(!text.contains("last invocation: running"), "{text}");

    std::fs::write(&ckpt, &good).unwrap();
    let o = run(&job, &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(last_invocation(&dir)["state"], "complete");
}
