//! Atomic file replacement: a temporary file beside the target, written, fsynced,
//! renamed over the target, then the directory fsynced so the rename is durable.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use thiserror::Error;

/// The step of an atomic write that failed, and why.
#[derive(Debug, Error)]
#[error("cannot {op}")]
pub struct WriteError {
    pub op: &'static str,
    #[source]
    pub source: io::Error,
}

/// This machine's host name (`unknown` when it cannot be read).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// A fresh temporary name for `path`: a hidden sibling unique to this host, process
/// and call, so neither two processes (array tasks on different nodes of a shared file
/// system may have the same pid) nor two threads writing the same file share one.
pub fn temp_path(path: &Path) -> io::Result<PathBuf> {
    /// Distinguishes the temporaries of one process.
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "path has no file name"))?;
    let host: String = host_name()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Ok(path.with_file_name(format!(
        ".{}.tmp-{host}-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )))
}

/// Writes `bytes` to `path` atomically (see [`write_atomic_with`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes)).map_err(|f| f.source)
}

/// Writes the file `write` produces to `path` so that readers (and a crash at any
/// moment) see either the old file or the whole new one. The temporary file is removed
/// and the old file left untouched when any step before the rename fails.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&File>) -> io::Result<()>,
) -> Result<(), WriteError> {
    let fail = |op| move |source| WriteError { op, source };
    let tmp = temp_path(path).map_err(fail("name a temporary file"))?;
    let file = File::create(&tmp).map_err(fail("create the temporary file"))?;
    let written = (|| {
        let mut w = BufWriter::new(&file);
        write(&mut w).map_err(fail("write"))?;
        w.flush().map_err(fail("write"))?;
        drop(w);
        file.sync_all().map_err(fail("sync"))?;
        drop(file);
        fs::rename(&tmp, path).map_err(fail("rename the temporary file onto"))
    })();
    if written.is_err() {
        // Best effort: the original error is the one worth reporting.
        let _ = fs::remove_file(&tmp);
    }
    written?;
    sync_dir(path).map_err(fail("sync the directory of"))
}

/// The directory holding `path` (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Fsyncs the directory holding `path`, so a rename into it (or a removal from it)
/// survives a crash.
#[cfg(unix)]
pub fn sync_dir(path: &Path) -> io::Result<()> {
    File::open(parent_dir(path))?.sync_all()
}

/// Directories cannot be opened for fsync on other platforms; the rename is still atomic.
#[cfg(not(unix))]
pub fn sync_dir(_path: &Path) -> io::Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("splash-atomic-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.json");
        write_atomic(&path, b"old").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        let failed = write_atomic_with(&path, |_| Err(io::Error::other("refused")));
        assert_eq!(failed.unwrap_err().op, "write");
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        assert_ne!(temp_path(&path).unwrap(), temp_path(&path).unwrap());
        fs::remove_dir_all(&dir).unwrap();
    }
}
