//! One invocation at a time on each share of a run directory: [`RunLock`].
//!
//! Two `splash run`s on the same shards would run every impact twice, rewrite each
//! other's checkpoints and record the wrong invocation in the manifest. So a run of the
//! whole job holds `locks/run.lock` exclusively, and an array task holds it shared (the
//! tasks run side by side) and its own `locks/task-I-of-N.lock` exclusively. They are
//! `flock(2)` locks: the kernel drops them when the process ends, however it ends, so a
//! kill leaves none behind; on NFS a Linux client passes them to the server (unless
//! mounted with `local_lock`), so nodes see each other's. A file system without locks
//! runs unlocked, with a note saying so.

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::RunError;
use crate::rundir::{utc_now, RunDir};
use crate::store;

/// The locks an invocation holds until it is dropped.
#[derive(Debug)]
pub struct RunLock {
    _files: Vec<File>,
    /// Why the share runs unlocked, when the file system has no locks.
    pub unlocked: Option<String>,
}

#[derive(Clone, Copy)]
enum Kind {
    Shared,
    Exclusive,
}

/// Takes the locks of the share `array_task` (`None`: the whole job) of `dir`, or
/// refuses with [`RunError::InUse`] naming who holds them. Nothing in `dir` but
/// `locks/` is touched.
pub fn acquire(dir: &RunDir, array_task: Option<(u32, u32)>) -> Result<RunLock, RunError> {
    let locks = dir.root.join("locks");
    std::fs::create_dir_all(&locks)
        .map_err(RunError::io(format!("cannot create {}", locks.display())))?;
    let holder = format!(
        "pid {} on {}, since {}",
        std::process::id(),
        store::host_name(),
        utc_now()
    );
    let run = run_lock_path(dir);
    let mut files = Vec::new();
    let wanted = match array_task {
        None => vec![(run, Kind::Exclusive, format!("`splash run` ({holder})"))],
        Some((i, n)) => vec![
            (run, Kind::Shared, "array tasks of this job".into()),
            (
                task_lock_path(dir, i, n),
                Kind::Exclusive,
                format!("array task {i} of {n} ({holder})"),
            ),
        ],
    };
    for (path, kind, who) in wanted {
        match lock(&path, kind, &who)? {
            Some(f) => files.push(f),
            None => {
                return Ok(RunLock {
                    _files: files,
                    unlocked: Some(format!(
                        "{}: this file system has no locks; nothing stops a second \
                         `splash run` on the same shards",
                        path.display()
                    )),
                })
            }
        }
    }
    Ok(RunLock {
        _files: files,
        unlocked: None,
    })
}

/// Who is running in `dir` now, as far as its lock tells.
#[derive(Debug, PartialEq, Eq)]
pub enum InUse {
    /// The holder of `locks/run.lock`, as it wrote itself.
    By(String),
    /// The lock is held, but its holder, on this host, names a pid that no longer
    /// exists (a process that inherited the lock's file lives on): no `splash run`.
    Gone(String),
    /// No process holds it.
    Free,
    /// No lock file (a run directory made before runs locked) or no locks on its file
    /// system.
    Unknown,
}

/// Probes `locks/run.lock` of `dir` with an exclusive lock held for a moment (which
/// [`acquire`] waits out), changing nothing.
pub fn in_use(dir: &RunDir) -> InUse {
    let Ok(mut f) = File::open(run_lock_path(dir)) else {
        return InUse::Unknown;
    };
    match try_flock(&f, libc::LOCK_EX) {
        Ok(()) => InUse::Free,
        Err(e) if e.raw_os_error() == Some(libc::EWOULDBLOCK) => {
            let holder = read_holder(&mut f);
            if holder_is_gone(&holder, &store::host_name()) {
                InUse::Gone(holder)
            } else {
                InUse::By(holder)
            }
        }
        Err(_) => InUse::Unknown,
    }
}

/// Whether `holder` (as [`acquire`] writes it: "... (pid N on HOST, since ...)") names
/// a process of `host` that no longer exists. A holder on another host cannot be
/// checked from here and counts as alive.
fn holder_is_gone(holder: &str, host: &str) -> bool {
    let Some(rest) = holder.split("(pid ").nth(1) else {
        return false;
    };
    let mut words = rest.split_whitespace();
    let pid = words.next().and_then(|p| p.parse::<libc::pid_t>().ok());
    let on_host =
        words.next() == Some("on") && words.next().map(|h| h.trim_end_matches(',')) == Some(host);
    match pid {
        // SAFETY: signal 0 only asks whether the process exists; nothing is sent.
        Some(pid) if on_host && pid > 0 => {
            let alive = unsafe { libc::kill(pid, 0) } == 0;
            !alive && io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
        }
        _ => false,
    }
}

/// How long [`lock`] tries again while a lock is held: long enough for an [`in_use`]
/// probe to end, short enough that a refusal comes at once.
const PATIENCE: Duration = Duration::from_millis(250);

/// Locks `path` and writes `who` in it, refusing when another holds it for longer than
/// [`PATIENCE`]; `None` where the file system has no locks.
fn lock(path: &Path, kind: Kind, who: &str) -> Result<Option<File>, RunError> {
    let io_err = |what: &str| RunError::io(format!("{what} {}", path.display()));
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(io_err("cannot open the lock"))?;
    let op = match kind {
        Kind::Shared => libc::LOCK_SH,
        Kind::Exclusive => libc::LOCK_EX,
    };
    let since = Instant::now();
    while let Err(e) = try_flock(&f, op) {
        match e.raw_os_error() {
            Some(libc::EWOULDBLOCK) if since.elapsed() < PATIENCE => {
                std::thread::sleep(Duration::from_millis(50))
            }
            Some(libc::EWOULDBLOCK) => {
                return Err(RunError::InUse {
                    path: path.to_path_buf(),
                    holder: read_holder(&mut f),
                })
            }
            Some(libc::ENOLCK | libc::ENOSYS | libc::EOPNOTSUPP) => return Ok(None),
            _ => return Err(io_err("cannot lock")(e)),
        }
    }
    write_holder(&mut f, who).map_err(io_err("cannot write the lock"))?;
    Ok(Some(f))
}

/// `flock(op | LOCK_NB)` on `f`; the lock lasts as long as `f` is open.
fn try_flock(f: &File, op: libc::c_int) -> io::Result<()> {
    // SAFETY: flock on a descriptor `f` owns; no memory is passed.
    if unsafe { libc::flock(f.as_raw_fd(), op | libc::LOCK_NB) } == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Who holds the lock, as its holder wrote it.
fn read_holder(f: &mut File) -> String {
    let mut s = String::new();
    match f.read_to_string(&mut s) {
        Ok(_) if !s.trim().is_empty() => s.trim().to_string(),
        _ => "another `splash run`".into(),
    }
}

fn write_holder(f: &mut File, who: &str) -> io::Result<()> {
    f.set_len(0)?;
    f.rewind()?;
    writeln!(f, "{who}")
}

fn run_lock_path(dir: &RunDir) -> PathBuf {
    dir.root.join("locks").join("run.lock")
}

/// The lock file of array task `i` of `n`.
pub fn task_lock_path(dir: &RunDir, i: u32, n: u32) -> PathBuf {
    dir.root.join("locks").join(format!("task-{i}-of-{n}.lock"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh, empty run directory under the system temp dir, unique to `name` and
    /// this process.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("splash-lock-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// flock locks belong to the open file, so a second acquire in the same process
    /// conflicts like a second process would.
    #[test]
    fn a_share_in_use_is_refused_and_freed_when_its_holder_ends() {
        let dir = RunDir::new(scratch("share"));
        let whole = acquire(&dir, None).unwrap();
        assert!(whole.unlocked.is_none());
        let e = acquire(&dir, None).unwrap_err();
        assert!(e.is_bad_input());
        let msg = e.to_string();
        assert!(
            msg.contains("run.lock") && msg.contains("`splash run` (pid"),
            "{msg}"
        );
        assert!(matches!(
            acquire(&dir, Some((0, 2))),
            Err(RunError::InUse { .. })
        ));
        drop(whole);
        let t0 = acquire(&dir, Some((0, 2))).unwrap();
        let _t1 = acquire(&dir, Some((1, 2))).unwrap();
        let msg = acquire(&dir, Some((0, 2))).unwrap_err().to_string();
        assert!(
            msg.contains("task-0-of-2.lock") && msg.contains("array task 0 of 2"),
            "{msg}"
        );
        let msg = acquire(&dir, None).unwrap_err().to_string();
        assert!(msg.contains("array tasks of this job"), "{msg}");
        drop(t0);
        assert!(acquire(&dir, Some((0, 2))).is_ok());
        assert!(task_lock_path(&dir, 0, 2).exists());
    }

    /// The probe names the holder, sees a lock released, and a run that starts while
    /// it probes waits it out instead of being refused.
    #[test]
    fn the_probe_names_the_holder_and_never_refuses_a_run() {
        let dir = RunDir::new(scratch("probe"));
        assert_eq!(in_use(&dir), InUse::Unknown);
        let run = acquire(&dir, None).unwrap();
        let InUse::By(holder) = in_use(&dir) else {
            panic!("a held lock is not seen")
        };
        assert!(holder.starts_with("`splash run` (pid "), "{holder}");
        drop(run);
        assert_eq!(in_use(&dir), InUse::Free);
        // A probe's hold, made long: 0.1 s against the run's patience of 0.25 s.
        let probe = File::open(run_lock_path(&dir)).unwrap();
        try_flock(&probe, libc::LOCK_EX).unwrap();
        let release = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(100));
            drop(probe)
        });
        assert!(acquire(&dir, None).is_ok());
        release.join().unwrap();
    }

    /// A holder of this host whose pid has exited is gone; a live one, one of another
    /// host and an unparsable one are not.
    #[test]
    fn a_holder_whose_pid_is_gone_is_told_apart() {
        let host = store::host_name();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let said = |pid: u32, host: &str| format!("`splash run` (pid {pid} on {host}, since now)");
        assert!(holder_is_gone(&said(dead, &host), &host));
        assert!(!holder_is_gone(&said(std::process::id(), &host), &host));
        assert!(!holder_is_gone(&said(dead, "another-node"), &host));
        assert!(!holder_is_gone("another `splash run`", &host));
    }
}
