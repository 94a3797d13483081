//! A full disk: the run fails with a clear error naming the file, every checkpoint
//! and finished log left behind stays readable, and once there is room the same
//! command resumes to logs byte-identical to a run that never failed. Needs root (it
//! mounts a small tmpfs), so it is ignored unless asked for (`--ignored`); `.ci/run`
//! runs it as root.

use std::path::Path;
use std::process::Command;

use crate::common::{self, final_logs, temp_dir};

fn splash_run(dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_splash"))
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/smoke.toml"))
        .arg("--dir")
        .arg(dir)
        .args(["--threads", "2"])
        .output()
        .unwrap()
}

fn mount(args: &[&str]) -> bool {
    Command::new("mount")
        .args(args)
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
#[ignore = "needs root to mount a small tmpfs; .ci/run runs it as root"]
fn a_full_disk_fails_cleanly_and_resumes_to_the_same_logs() {
    let t = temp_dir("disk-full");
    let small = t.join("small");
    std::fs::create_dir_all(&small).unwrap();
    // 80 kB holds the job, the bed and about one shard of the smoke job.
    if !mount(&[
        "-t",
        "tmpfs",
        "-o",
        "size=80k",
        "tmpfs",
        small.to_str().unwrap(),
    ]) {
        panic!("cannot mount a tmpfs: this test needs root");
    }
    let dir = small.join("run");
    let out = splash_run(&dir);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let checks = || {
        assert_eq!(out.status.code(), Some(1), "{err}");
        // The message names the file it could not write, inside the run directory.
        assert!(
            err.contains("No space left on device") && err.contains(dir.to_str().unwrap()),
            "{err}"
        );
        // Whatever was left under a final name is whole.
        for p in final_logs(&dir) {
            splash::log::read_shard(&p).unwrap_or_else(|e| panic!("{e}"));
        }
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                for f in std::fs::read_dir(&p).unwrap() {
                    let f = f.unwrap().path();
                    if f.extension().is_some_and(|x| x == "ckpt") {
                        splash::checkpoint::Checkpoint::read(&f).unwrap_or_else(|e| panic!("{e}"));
                    }
                }
            }
        }
        // Room again: the same command resumes.
        assert!(mount(&["-o", "remount,size=20m", small.to_str().unwrap()]));
        let again = splash_run(&dir);
        assert!(
            again.status.success(),
            "{}",
            String::from_utf8_lossy(&again.stderr)
        );
        let base = t.join("base");
        assert!(splash_run(&base).status.success());
        common::assert_same_logs(&base, &dir);
    };
    let result = std::panic::catch_unwind(checks);
    let _ = Command::new("umount").arg(&small).status();
    if let Err(e) = result {
        std::panic::resume_unwind(e);
    }
}
